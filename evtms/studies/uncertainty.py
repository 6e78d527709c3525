"""Uncertain inputs: the estimated thermal parameters and their plausible ranges.

The paper's Tables S1-S3 are unpublished, so many thermal parameters are
engineering estimates.  Each of them declares, beside its value, a plausible
range and its reason (``param(..., plausible=(low, high))``, the reason in
its ``source``); parameters from the paper, from measurements or from
handbooks declare none and are held fixed.  :func:`uncertain_inputs` lists
the declared ranges, :func:`thermal_mapping` turns one sampled point into the
overrides of :class:`evtms.model.cosim.ThermalConfig`.

The global sensitivity campaigns (Morris screening, Sobol indices) and the
Monte Carlo intervals live in :mod:`evtms.studies.gsa`; the calibration to the paper's
numbers in :mod:`evtms.studies.calibration`.
"""
from __future__ import annotations

import dataclasses
from typing import Any, Mapping, NamedTuple, Sequence

import numpy as np
from evtms.core.parameters import ParameterError
from evtms.core.parameters import ParameterSet
from evtms.model.cosim import ThermalConfig

__all__ = ["UncertainInput", "uncertain_inputs", "uncertain_inputs_table", "thermal_mapping", "held_fixed",
           "NOT_IN_SINGLE_DRIVES"]

#: Estimated parameters that a single drive in dry air (what the uncertainty campaigns simulate, the paper's
#: presets) does not use, so they are not inputs of the campaigns: the humid-air section (latent loads, anti-fog,
#: coil frost: ``relative_humidity_percent`` is None there) and the drive unit's cooling while parked (between
#: the trips of a year).  ``section.`` matches a whole section.
NOT_IN_SINGLE_DRIVES = ("humid_air.", "motor.conductance_parked_watts_per_kelvin")


def _in_single_drives(key: str) -> bool:
    return not any(key == k or (k.endswith(".") and key.startswith(k)) for k in NOT_IN_SINGLE_DRIVES)


class UncertainInput(NamedTuple):
    """One estimated parameter with its plausible range."""

    section: str
    """Section of :class:`evtms.model.cosim.ThermalConfig` (``"cabin"``, ``"heat_pump"``, ...)."""
    name: str
    """Field name in that section."""
    default: float
    low: float
    high: float
    unit: str
    source: str
    """The declaration's source text, which ends with the reason of the range."""

    @property
    def key(self) -> str:
        """``section.name``, the column name of the input in campaign tables."""
        return f"{self.section}.{self.name}"


def _sections():
    for f in dataclasses.fields(ThermalConfig):
        factory = f.default_factory
        if isinstance(factory, type) and issubclass(factory, ParameterSet):
            yield f.name, factory


def uncertain_inputs() -> tuple[UncertainInput, ...]:
    """Every thermal parameter that declares a plausible range and acts in a single dry drive
    (:data:`NOT_IN_SINGLE_DRIVES` are left out), in declaration order.

    Returns
    -------
    tuple of UncertainInput
        ``section``, ``name``, ``default``, ``low``, ``high``, ``unit`` and
        ``source`` of each estimated parameter.
    """
    out = []
    for section, cls in _sections():
        for f in dataclasses.fields(cls):
            rng = f.metadata.get("plausible")
            if rng is not None and _in_single_drives(f"{section}.{f.name}"):
                out.append(UncertainInput(section, f.name, float(f.default), rng[0], rng[1], f.metadata["unit"],
                                          f.metadata["source"]))
    return tuple(out)


def held_fixed() -> list[str]:
    """``section.name`` of every numeric thermal parameter held fixed (no plausible range declared)."""
    out = []
    for section, cls in _sections():
        for f in dataclasses.fields(cls):
            if "unit" in f.metadata and f.metadata.get("kind") == "number" and f.metadata.get("plausible") is None:
                out.append(f"{section}.{f.name}")
    return out


def uncertain_inputs_table():
    """The uncertain inputs as a :class:`pandas.DataFrame` indexed by ``section.name``."""
    import pandas as pd

    rows = [{"input": u.key, "default": u.default, "low": u.low, "high": u.high, "unit": u.unit,
             "reason": u.source.rsplit("plausible range: ", 1)[-1]} for u in uncertain_inputs()]
    return pd.DataFrame(rows).set_index("input")


def thermal_mapping(values: Sequence[float] | np.ndarray | Mapping[str, float],
                    inputs: Sequence[UncertainInput] | None = None) -> dict[str, dict[str, float]]:
    """Overrides ``{"section": {"name": value}}`` of one sampled point.

    Parameters
    ----------
    values : sequence of float or mapping
        One value per input (in the order of ``inputs``), or ``{"section.name": value}``.
    inputs : sequence of UncertainInput, optional
        The inputs the values belong to (default: :func:`uncertain_inputs`).

    Returns
    -------
    dict
        Suitable for ``evtms.simulate(scenario, thermal=...)``.
    """
    inputs = uncertain_inputs() if inputs is None else inputs
    if isinstance(values, Mapping):
        items: list[tuple[str, Any]] = list(values.items())
    else:
        values = list(values)
        if len(values) != len(inputs):
            raise ParameterError(f"thermal_mapping: {len(values)} values for {len(inputs)} inputs")
        items = [(u.key, v) for u, v in zip(inputs, values)]
    out: dict[str, dict[str, float]] = {}
    for key, v in items:
        section, name = key.split(".", 1)
        out.setdefault(section, {})[name] = float(v)
    return out
