"""Orchestrator: ``simulate(scenario)`` couples the powertrain and the thermal layer.

Scenario in, result out, no global state (the FASTSim trace is cached by
:func:`evtms.model.powertrain.drive_trace` because it does not depend on the
thermal state).
"""
from __future__ import annotations

import contextlib
import dataclasses
import functools
import hashlib
import importlib.util
import os
import tempfile
import warnings
import zipfile
from importlib import metadata
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from evtms.core.jit import cache_dir, closure_hash
from evtms.core.parameters import ParameterError
from evtms.model.cycles import cycle_file_digest
from evtms.model.powertrain import METERS_PER_MILE, DriveTrace, drive_trace, range_meters, road_load_conditions
from evtms.model import cosim
from evtms.model.parameter_sets import parameter_set
from evtms.model.vehicles import DEFAULT_SET, ThermalSet, thermal_set_for
from evtms.model.scenario import Scenario

__all__ = ["SimulationResult", "VehicleWarning", "simulate", "simulate_many", "thermal_config_for", "trace_for", "shortfall_message", "flat_summary", "COMFORT_WARNING_SECONDS"]

#: A run whose cabin spends longer than this outside its comfort band (after the grace period) is reported
#: by :func:`shortfall_message`; shorter excursions are transients of the controller, not a capacity shortfall.
COMFORT_WARNING_SECONDS = 60.0


class VehicleWarning(UserWarning):
    """A vehicle runs with a thermal set that is not its own (:func:`evtms.model.vehicles.thermal_set_for`)."""


@dataclasses.dataclass(frozen=True)
class SimulationResult:
    """Result of one simulation.

    Attributes
    ----------
    scenario : Scenario
        The input.
    summary : dict
        Scalar results (JSON-serialisable); see the README for the keys.
    columns : dict of numpy.ndarray
        The 1 Hz time series, one array per quantity, names with units.
    timeseries : pandas.DataFrame
        The same columns as a DataFrame (built on first access).
    """

    scenario: Scenario
    summary: dict[str, Any]
    columns: dict[str, np.ndarray] = dataclasses.field(repr=False)

    @functools.cached_property
    def timeseries(self):
        """1 Hz time series as a :class:`pandas.DataFrame`, one column per quantity."""
        import pandas as pd

        return pd.DataFrame(self.columns, copy=False)


def thermal_config_for(scenario: Scenario, thermal: Any = None) -> tuple[cosim.ThermalConfig, ThermalSet, str | None]:
    """The thermal configuration of a run: the scenario's thermal set with ``thermal`` applied.

    Parameters
    ----------
    scenario : Scenario
        Its ``vehicle`` and ``thermal_set`` pick the set (:func:`evtms.model.vehicles.thermal_set_for`).
    thermal : ThermalConfig, mapping or str, optional
        ``None`` or ``"estimates"``: the set as it is; ``"paper-calibrated"``: the fit to the paper
        (the Model 3 SR set only); a mapping: overrides of the set's values
        (:meth:`evtms.model.cosim.ThermalConfig.with_overrides`); a :class:`~evtms.model.cosim.ThermalConfig`:
        a complete configuration that replaces the set.

    Returns
    -------
    tuple
        ``(config, thermal_set, warning)``; ``warning`` (one line or ``None``) names a set the vehicle
        does not own (:func:`evtms.model.vehicles.thermal_set_for`).
    """
    ts, warning = thermal_set_for(scenario.vehicle, scenario.thermal_set)
    if isinstance(thermal, cosim.ThermalConfig):
        return thermal, ts, warning
    if thermal is None or thermal == "estimates":
        return ts.config, ts, warning
    if isinstance(thermal, str):
        if ts.name != DEFAULT_SET:
            parameter_set(thermal)  # an unknown name is named first
            raise ParameterError(f"--parameters {thermal}: a fit of the {DEFAULT_SET} thermal set; vehicle "
                                 f"{scenario.vehicle!r} runs with thermal set {ts.name!r}")
        return parameter_set(thermal), ts, warning
    return ts.config.with_overrides(thermal), ts, warning


def trace_for(scenario: Scenario, *, temp_tyre_celsius: float | None = None,
              energy_capacity_joules: float | None = None) -> DriveTrace:
    """The FASTSim drive trace of a scenario, cached in memory and on disk.

    The trace does not depend on the thermal state; it depends on the
    weather through the road load (air density of the ambient and altitude,
    tyres at the ambient, :func:`evtms.model.powertrain.road_load_conditions`).
    It is stored in ``<cache_dir()>/traces`` under a key made of the vehicle
    (its name, or the content hash of its YAML file), the cycle (and the content hash of its data file), repeats,
    duration, air density and rolling-resistance factor, the pack energy, the FASTSim version
    and the hash of the evtms sources the powertrain reaches through its imports
    (:func:`evtms.core.jit.closure_hash`; an edit of the thermal model keeps the traces), so a
    later process neither runs nor imports FASTSim for it.

    Parameters
    ----------
    temp_tyre_celsius : float, optional
        Tyre temperature of the rolling-resistance correction, if not the
        scenario's ambient (used to separate drag from rolling resistance in
        :mod:`evtms.studies.range_loss`).
    energy_capacity_joules : float, optional
        Pack energy of the run's thermal set (default: that of the scenario's set,
        :func:`thermal_config_for`).
    """
    if energy_capacity_joules is None:
        energy_capacity_joules = thermal_config_for(scenario)[0].pack.energy_capacity_joules
    repeats = 1 if scenario.cycle == "parked" else scenario.repeats
    vehicle = scenario.vehicle
    path = Path(vehicle)
    ident = hashlib.sha256(path.read_bytes()).hexdigest() if path.suffix in (".yaml", ".yml") and path.is_file() \
        else vehicle
    density, factor_rr = road_load_conditions(float(scenario.temp_amb), float(scenario.altitude_meters),
                                              temp_tyre_celsius)
    return _cached_trace(vehicle, ident, scenario.cycle, repeats, scenario.duration_seconds, density, factor_rr,
                         float(energy_capacity_joules))


_TRACE_FLOATS = ("energy_capacity_joules", "soc_min", "soc_max", "battery_efficiency",
                 "air_density_kilograms_per_cubic_meter", "factor_rolling_resistance", "energy_drag_joules",
                 "energy_rolling_resistance_joules")


@functools.lru_cache(maxsize=64)
def _cached_trace(vehicle: str, ident: str, cycle: str, repeats: int, duration: float | None, density: float,
                  factor_rr: float, energy: float) -> DriveTrace:
    key = (f"{ident}|{cycle}|{cycle_file_digest(cycle)}|{repeats}|{duration}|{density!r}|{factor_rr!r}|{energy!r}|"
           f"fastsim{_version('fastsim')}|{closure_hash('evtms.model.powertrain')}")
    file = cache_dir() / "traces" / f"{hashlib.sha256(key.encode()).hexdigest()[:24]}.npz"
    try:
        with open(file, "rb") as fh, np.load(fh) as z:  # our handle: closed also when np.load fails
            arrays = {k: z[k] for k in z.files if k not in _TRACE_FLOATS}
            floats = {k: float(z[k]) for k in _TRACE_FLOATS}
        for a in arrays.values():
            a.setflags(write=False)
        return DriveTrace(**arrays, **floats, vehicle=vehicle)
    except (OSError, KeyError, ValueError, TypeError, EOFError, zipfile.BadZipFile):  # absent or corrupt: rebuilt
        pass
    trace = drive_trace(vehicle, cycle, repeats, duration, air_density_kilograms_per_cubic_meter=density,
                        factor_rolling_resistance=factor_rr, energy_capacity_joules=energy)
    data = {f.name: getattr(trace, f.name) for f in dataclasses.fields(trace) if f.name != "vehicle"}
    try:
        file.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=file.parent, suffix=".npz.tmp")
    except OSError:
        return trace  # an unwritable cache only costs the FASTSim run next time
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, file)
    except OSError:  # a full disk: no half-written trace left behind
        with contextlib.suppress(OSError):
            os.unlink(tmp)
    return trace


def _version(package: str) -> str:
    """The installed version of ``package``: from the one ``<package>-<version>.dist-info`` folder beside it (the
    name pip gives it), else from its metadata (``importlib.metadata`` scans every distribution on the path and
    parses the file, 10-20 ms of a warm ``evtms simulate``).  Part of the drive-trace key only: a differently
    spelled version would only mean one FASTSim run more."""
    spec = importlib.util.find_spec(package)
    if spec is not None and spec.origin:
        found = list(Path(spec.origin).parent.parent.glob(f"{package}-*.dist-info"))
        if len(found) == 1:
            return found[0].name[len(package) + 1:-len(".dist-info")]
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:  # pragma: no cover
        return "unknown"


def shortfall_message(summary: dict[str, Any]) -> str | None:
    """One line describing where conditioning or the pack's power fell short or the battery ran empty, or ``None``.

    Reported: cabin outside its comfort band for more than
    :data:`COMFORT_WARNING_SECONDS` after the grace period (with the unmet
    kelvin-hours, the capacity-limited time and the backup-heater energy),
    a pack too cold (or too empty) to deliver the drive's power at its
    cut-off voltage, and a drive that empties the battery.
    """
    parts = []
    outside = summary.get("time_cabin_outside_band_seconds") or 0.0
    if outside > COMFORT_WARNING_SECONDS:
        parts.append(f"conditioning fell short: cabin outside its comfort band for {outside:.0f} s "
                     f"({summary['unmet_cabin_kelvin_hours']:.2f} K h unmet, final "
                     f"{summary['temp_final_celsius']['cabin']:.1f} °C), capacity limited for "
                     f"{summary['capacity_limited_seconds']:.0f} s, backup heater "
                     f"{summary['energy_backup_heater_joules'] / 3.6e6:.2f} kWh")
    limited = summary.get("time_discharge_limited_seconds") or 0.0
    if limited > 0.0:
        parts.append(f"power fell short: the pack could not deliver the drive's power for {limited:.0f} s "
                     f"({summary['energy_discharge_unmet_joules'] / 3.6e3:.3g} Wh short at its cut-off voltage; "
                     f"the car would not follow the cycle there, battery {summary['temp_final_celsius']['battery']:.1f} "
                     f"°C at the end)")
    if summary.get("depleted"):
        parts.append(f"battery ran empty after {summary['time_depleted_seconds']:.0f} s "
                     f"({summary['range_miles']:.1f} mi)")
    return "; ".join(parts) if parts else None


def _finite_or_none(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def simulate(scenario: Scenario, *, thermal: Any = None) -> SimulationResult:
    """Run one scenario.

    Parameters
    ----------
    scenario : Scenario
        What to simulate.
    thermal : ThermalConfig, mapping or str, optional
        Overrides of the scenario's thermal set (:func:`thermal_config_for`), or the name of a
        parameter set: ``"estimates"`` (the set's values) or ``"paper-calibrated"`` (the fit to
        the paper's numbers, :mod:`evtms.studies.calibration`; Model 3 SR only).  A vehicle
        without a thermal set of its own issues a :class:`VehicleWarning` naming the set used.

    Returns
    -------
    SimulationResult
        ``.summary`` (dict) and ``.timeseries`` (DataFrame).
    """
    if not isinstance(scenario, Scenario):
        raise ParameterError("simulate: expected an evtms.Scenario")
    config, tset, warning, trace = _setup(scenario, thermal)
    th = cosim.run(trace, scenario, config)
    t = th.totals
    summary = _summary(scenario, trace, tset, warning, th.summary, t["energy_traction_joules"], t["energy_tms_joules"],
                       t["energy_battery_chemical_joules"], t["energy_battery_chemical_no_tms_joules"], t["soc_last"],
                       int(t["index_empty"]), int(t["index_empty_no_tms"]))
    return SimulationResult(scenario=scenario, summary=summary, columns=_columns(trace, th.timeseries))


def _setup(scenario: Scenario, thermal: Any) -> tuple[cosim.ThermalConfig, ThermalSet, str | None, DriveTrace]:
    """Configuration, thermal set, its warning (issued here) and drive trace of one run."""
    config, tset, warning = thermal_config_for(scenario, thermal)
    if warning:
        warnings.warn(warning, VehicleWarning, stacklevel=3)
    trace = trace_for(scenario, energy_capacity_joules=config.pack.energy_capacity_joules)
    return config, tset, warning, trace


def _summary(scenario: Scenario, trace: DriveTrace, tset: ThermalSet, warning: str | None, thermal_summary: dict,
             e_trac: float, e_tms: float, e_chem: float, e_chem_no: float, soc_last: float, index_empty: int,
             index_empty_no: int) -> dict[str, Any]:
    """A run's summary from its thermal summary, energies and the first steps below the SOC window (-1: none)."""
    depleted = index_empty >= 0
    range_no = float(trace.distance_meters[index_empty_no]) if index_empty_no >= 0 else range_meters(trace, e_chem_no)
    range_with = float(trace.distance_meters[index_empty]) if depleted else range_meters(trace, e_chem)
    summary: dict[str, Any] = {
        "range_miles": _finite_or_none(range_with / METERS_PER_MILE),
        "range_no_tms_miles": _finite_or_none(range_no / METERS_PER_MILE),
        "range_reduction_percent": _finite_or_none(100.0 * (1.0 - range_with / range_no))
        if np.isfinite(range_no) else None,
        "distance_meters": float(trace.distance_meters[-1]),
        "duration_seconds": float(trace.time_seconds[-1] - trace.time_seconds[0]),
        "energy_traction_joules": e_trac,
        "energy_tms_joules": e_tms,
        "energy_battery_chemical_joules": e_chem,
        "energy_battery_chemical_no_tms_joules": e_chem_no,
        "energy_drag_joules": trace.energy_drag_joules,
        "energy_rolling_resistance_joules": trace.energy_rolling_resistance_joules,
        "air_density_kilograms_per_cubic_meter": trace.air_density_kilograms_per_cubic_meter,
        "factor_rolling_resistance": trace.factor_rolling_resistance,
        "soc_final": float(max(soc_last, trace.soc_min)),
        "depleted": bool(depleted),
        "time_depleted_seconds": float(trace.time_seconds[index_empty] - trace.time_seconds[0]) if depleted else None,
    }
    summary.update(thermal_summary)
    summary["thermal_set"] = {**tset.describe(), "warning": warning}
    summary["scenario"] = scenario.resolved()
    return summary


def _columns(trace: DriveTrace, ts: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The time-series columns of a run: the trace's, then the thermal layer's (SOC within its window)."""
    return {
        "time_seconds": trace.time_seconds,
        "speed_meters_per_second": trace.speed_meters_per_second,
        "distance_meters": trace.distance_meters,
        "pwr_battery_traction_watts": trace.pwr_battery_watts,
        "pwr_motor_in_watts": trace.pwr_motor_in_watts,
        "pwr_motor_out_watts": trace.pwr_motor_out_watts,
        "pwr_motor_heat_watts": trace.pwr_motor_heat_watts,
        **{k: v for k, v in ts.items() if k != "soc"},
        "soc": np.maximum(ts["soc"], trace.soc_min),
    }


def simulate_many(scenarios: Sequence[Scenario], thermal: Any = None, timeseries: bool = False, *,
                  threads: int | None = None) -> list[SimulationResult]:
    """Run many scenarios in compiled batches, parallel across the cores.

    The same results as ``[simulate(s, thermal=thermal) for s in scenarios]`` (the summaries to round-off,
    1e-12 relative): the drive traces and the loop's arguments are prepared in Python, then every group
    of scenarios that share constants (thermal set and overrides, shell absorptivity, window
    transmittance, battery policy, humid air) runs the time loop, the column integrals and the summary's
    reductions in compiled code that releases the interpreter lock; the groups' runs are dealt out to the
    threads in shares, one compiled call per share (:func:`evtms.model.cosim.run_many`).

    Parameters
    ----------
    scenarios : sequence of Scenario
        What to simulate.
    thermal : ThermalConfig, mapping or str, or a list of them, optional
        As for :func:`simulate`: one for every scenario, or a list with one per scenario (an uncertainty
        campaign's parameter samples).
    timeseries : bool
        Also return the time series (``columns``); without them the results carry summaries only
        (``columns`` empty) and the batch's buffer is freed on return.
    threads : int, optional
        Threads running the compiled calls (default: the cores this process may use; 1 runs in the
        calling thread).

    Returns
    -------
    list of SimulationResult
        In the order of ``scenarios``.
    """
    scenarios = list(scenarios)
    for s in scenarios:
        if not isinstance(s, Scenario):
            raise ParameterError("simulate_many: expected a sequence of evtms.Scenario")
    if isinstance(thermal, (list, tuple)):
        if len(thermal) != len(scenarios):
            raise ParameterError(f"simulate_many: {len(thermal)} thermal configurations for {len(scenarios)} "
                                 "scenarios")
        thermals = list(thermal)
    else:
        thermals = [thermal] * len(scenarios)
    setups = [_setup(s, t) for s, t in zip(scenarios, thermals)]
    batch = cosim.run_many([(trace, s, config) for s, (config, _, _, trace) in zip(scenarios, setups)],
                           timeseries=timeseries, threads=threads)
    results = []
    for s, (_, tset, warning, trace), b in zip(scenarios, setups, batch):
        t = b.totals
        summary = _summary(s, trace, tset, warning, b.summary, t["energy_traction_joules"], t["energy_tms_joules"],
                           t["energy_battery_chemical_joules"], t["energy_battery_chemical_no_tms_joules"],
                           t["soc_last"], int(t["index_empty"]), int(t["index_empty_no_tms"]))
        results.append(SimulationResult(scenario=s, summary=summary,
                                        columns=_columns(trace, b.timeseries) if timeseries else {}))
    return results


def flat_summary(summary: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """A summary as one flat record: nested keys joined with ``"."``, the ``scenario`` and ``thermal_set`` left out.

    Column naming, shared by ``simulate``, ``sweep`` and ``optimize`` outputs: a column that holds a
    summary value is named by its summary key, nested keys joined with a dot
    (``pwr_tms_avg_watts.total``, ``load_cabin_avg_watts.shell``, the path of the value in
    ``evtms simulate --json``).

    Parameters
    ----------
    summary : mapping
        ``SimulationResult.summary``.
    prefix : str
        Put in front of every key (e.g. ``"s0."``).

    Examples
    --------
    >>> flat_summary({"range_miles": 300.0, "pwr_tms_avg_watts": {"ptc": 1.0, "total": 2.0}})
    {'range_miles': 300.0, 'pwr_tms_avg_watts.ptc': 1.0, 'pwr_tms_avg_watts.total': 2.0}
    """
    out: dict[str, Any] = {}
    for key, value in summary.items():
        if key in ("scenario", "thermal_set"):  # inputs: what was run, not what came out
            continue
        if isinstance(value, Mapping):
            out.update(flat_summary(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out
