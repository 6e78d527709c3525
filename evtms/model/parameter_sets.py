"""Named thermal parameter sets: ``"estimates"`` (the declared defaults) and ``"paper-calibrated"``.

``"paper-calibrated"`` is the fit of the uncertain inputs to the paper's reported numbers
(:mod:`evtms.studies.calibration`), stored as ``paper_calibrated.json`` in the package's data:
the changed values, the residual of every target, the optimiser settings and the seed.  It is
never the default: select it with ``evtms.simulate(scenario, thermal="paper-calibrated")`` or
``evtms simulate --parameters paper-calibrated``.
"""
from __future__ import annotations

import functools
import json
import math

from evtms.core.parameters import ParameterError
from evtms.core.paths import data_file
from evtms.model.cosim import ThermalConfig

__all__ = ["PARAMETER_SETS", "CALIBRATED_FILE_NAME", "load_calibration", "read_calibration", "calibrated_mapping", "parameter_set"]

#: Names of the thermal parameter sets: the default estimates and the fit to the paper.
PARAMETER_SETS = ("estimates", "paper-calibrated")

#: File name of the paper-calibrated set in the package's data.
CALIBRATED_FILE_NAME = "paper_calibrated.json"


@functools.lru_cache(maxsize=1)
def load_calibration() -> dict:
    """The stored calibration record (``paper_calibrated.json`` of the package's data), checked (:func:`read_calibration`)."""
    return read_calibration(data_file(CALIBRATED_FILE_NAME))


def read_calibration(path) -> dict:
    """A calibration record: a JSON object whose ``parameters`` map section → {name: finite number}.

    Raises
    ------
    evtms.ParameterError
        One line naming the file and what is wrong: missing, unreadable, empty, not JSON, or of the wrong shape.
    """
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ParameterError(f"paper-calibrated parameters not found ({path}): the package data is incomplete; "
                             "reinstall evtms") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ParameterError(f"{path}: cannot read the paper-calibrated parameters "
                             f"({getattr(exc, 'strerror', None) or exc})") from None
    try:
        record = json.loads(text)
    except ValueError as exc:
        what = "empty" if not text.strip() else f"not valid JSON ({str(exc).splitlines()[0]})"
        raise ParameterError(f"{path}: the paper-calibrated parameters are {what}; reinstall evtms or rerun "
                             f"'evtms calibrate'") from None
    if not isinstance(record, dict):
        raise ParameterError(f"{path}: expected a JSON object, got a JSON "
                             f"{'null' if record is None else type(record).__name__}")
    params = record.get("parameters")
    if not isinstance(params, dict):
        raise ParameterError(f"{path}: 'parameters' is {'missing' if params is None else 'not an object'}; "
                             "expected section -> {name: value}")
    for section, values in params.items():
        if not isinstance(values, dict):
            raise ParameterError(f"{path}: 'parameters' of {section!r} is not an object of name -> value")
        for name, v in values.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ParameterError(f"{path}: parameter {section}.{name} = {v!r} is not a finite number")
    return record


def calibrated_mapping() -> dict[str, dict[str, float]]:
    """Overrides ``{section: {name: value}}`` of :class:`~evtms.model.cosim.ThermalConfig` in the paper-calibrated set."""
    return {s: dict(v) for s, v in load_calibration()["parameters"].items()}


def parameter_set(name: str) -> ThermalConfig:
    """The :class:`~evtms.model.cosim.ThermalConfig` called ``name`` (one of :data:`PARAMETER_SETS`)."""
    if name == "estimates":
        return ThermalConfig()
    if name == "paper-calibrated":
        return _calibrated_config()
    raise ParameterError(f"unknown parameter set {name!r}; allowed: {', '.join(PARAMETER_SETS)}")


@functools.lru_cache(maxsize=1)
def _calibrated_config() -> ThermalConfig:
    try:
        return ThermalConfig.from_mapping(calibrated_mapping())
    except ParameterError as exc:  # an unknown name or a value outside its bounds: name the file
        raise ParameterError(f"{data_file(CALIBRATED_FILE_NAME)}: {exc}; reinstall evtms or rerun "
                             f"'evtms calibrate'") from None
