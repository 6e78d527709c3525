"""All-weather assessment: TMS power, range and comfort from −30 to 45 °C, with FASTSim 3 as a second opinion.

The paper evaluates two operating points (summer 35 °C with 800 W/m² of
direct sun, winter −5 °C) and sweeps the ambient around each (Fig. 6).
This module runs the whole ambient range on 2×WLTC Class 3b:

* evtms (:func:`run_evtms`) at every ambient of :data:`AMBIENTS_CELSIUS`,
  for both battery policies (:data:`evtms.model.scenario.BATTERY_POLICIES`) and
  for the two sun cases of :data:`SUN_CASES` (no sun; the paper's summer
  sun, 800 W/m² direct);
* the paper's two reference cases as evtms presets
  (``Scenario(season="summer" | "winter")``, both policies), to place the
  exact operating points on the curves (:func:`run_reference_cases`);
* FASTSim 3's own thermal Model 3 (:func:`run_fastsim`, via
  :func:`evtms.model.fastsim_thermal.fastsim_thermal_summary`) at the same
  ambients: as shipped (cabin set point 22 °C) and with the cabin set
  point moved to evtms's 25 °C, each without sun and with the solar load
  equivalent to the paper's sun (:func:`solar_load_equivalent_watts`).
  A FASTSim run that fails, or whose sun case is indistinguishable from
  the run without sun (FASTSim 3.1.0's lumped cabin reads no solar load),
  is kept as a row with ``status`` ``"missing"`` and the ``reason``, and
  NaN values.

:func:`run_all_weather` does all of it on one pool of workers
(:class:`evtms.model.parallel.Executor`) and returns an :class:`AllWeather`.

Example
-------
>>> from evtms.studies.all_weather import run_all_weather
>>> aw = run_all_weather(quick=True, backend="serial")  # doctest: +SKIP
>>> aw.evtms[["temp_amb_celsius", "battery_policy", "sun", "range_reduction_percent"]]  # doctest: +SKIP
"""
from __future__ import annotations

import dataclasses
import math
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
import pandas as pd

from evtms.core import paper
from evtms.components.battery import BatteryParameters
from evtms.components.cabin import CabinParameters
from evtms.components.control import ControlParameters
from evtms.components.heat_pump import HeatPumpParameters
from evtms.model.cosim import TMS_POWER_COMPONENTS
from evtms.model.parallel import Executor, map_parallel
from evtms.core.parameters import ParameterError, inclusive_grid
from evtms.model.simulation import flat_summary
from evtms.model.scenario import BATTERY_POLICIES, Scenario
from evtms.model import fastsim_thermal
from evtms.model.simulation import simulate

__all__ = [
    "AMBIENTS_CELSIUS",
    "QUICK_AMBIENTS_CELSIUS",
    "SUN_CASES",
    "SUN_LABELS",
    "FASTSIM_VARIANTS",
    "EVTMS_COLUMNS",
    "FASTSIM_COLUMNS",
    "AllWeather",
    "solar_load_equivalent_watts",
    "all_weather_scenarios",
    "run_evtms",
    "run_reference_cases",
    "run_fastsim",
    "run_all_weather",
    "select",
    "value_at",
    "comparison_table",
    "paper_points",
    "mechanism_table",
    "figure_limits",
    "run_counts",
    "band_check",
    "heating_table",
    "cooling_table",
    "cabin_mode_table",
    "fastsim_status",
    "FASTSIM_PARAMETERS",
    "fastsim_parameter_table",
]


#: Ambients of the full assessment (°C): −30 to 45 °C in 5 K steps.
AMBIENTS_CELSIUS = inclusive_grid(-30.0, 45.0, 5.0)
#: Coarse subset for quick runs: either side of the heat pump's limit, the paper's two points, the
#: mild ambients where the controller ventilates, and the hot end.
QUICK_AMBIENTS_CELSIUS = (-25.0, -20.0, -5.0, 15.0, 20.0, 25.0, 35.0, 45.0)

#: Sun cases: irradiance on the horizontal (W/m²), direct and diffuse.  ``paper`` is the
#: summer reference sun (800 W/m² direct, no diffuse), applied at every ambient.
SUN_CASES: dict[str, dict[str, float]] = {
    "none": {"solar_direct_watts_per_square_meter": 0.0, "solar_diffuse_watts_per_square_meter": 0.0},
    "paper": {"solar_direct_watts_per_square_meter": paper.value("solar_direct_summer_watts_per_square_meter"),
              "solar_diffuse_watts_per_square_meter": 0.0},
}
#: Legend names of the sun cases.
SUN_LABELS = {"none": "no sun",
              "paper": f"{paper.value('solar_direct_summer_watts_per_square_meter'):g} W/m² direct sun"}

#: FASTSim variants: name → cabin set point (°C; ``None`` = the file's own).
FASTSIM_VARIANTS: dict[str, float | None] = {
    "as shipped": None,
    "evtms set point": ControlParameters().temp_cabin_setpoint_celsius,
}

_KEYS = (["range_miles", "range_no_tms_miles", "range_reduction_percent", "soc_final", "depleted"]
         + [f"pwr_tms_avg_watts.{c}" for c in (*TMS_POWER_COMPONENTS, "total")]
         + ["pwr_heat_pump_avg_watts", "load_cabin_avg_watts.total",
            "temp_final_celsius.cabin", "temp_final_celsius.battery", "temp_final_celsius.motor",
            "temp_cabin_min_celsius", "temp_cabin_max_celsius", "time_to_setpoint_seconds",
            "heat_pump_limited_seconds", "capacity_limited_seconds", "energy_backup_heater_joules",
            "time_cabin_outside_band_seconds", "unmet_cabin_kelvin_hours", "time_battery_outside_window_seconds"]
         + [f"cabin_mode_seconds.{m}" for m in ("idle", "heating", "cooling", "ventilation")])

#: Columns of :attr:`AllWeather.evtms` (and :attr:`AllWeather.reference`, which adds ``case``).
EVTMS_COLUMNS = ["temp_amb_celsius", "battery_policy", "sun", "solar_direct_watts_per_square_meter",
                 "solar_diffuse_watts_per_square_meter", *_KEYS, "cop_heat_pump_effective"]

_FASTSIM_KEYS = ["pwr_tms_avg_watts.cabin", "pwr_tms_avg_watts.battery", "pwr_tms_avg_watts.total",
                 "heat_hvac_avg_watts.cabin", "heat_hvac_avg_watts.battery", "cop_effective",
                 "range_miles", "range_no_tms_miles", "range_reduction_percent", "soc_final",
                 "temp_final_celsius.cabin", "temp_final_celsius.battery", "temp_cabin_setpoint_celsius",
                 "time_cabin_outside_band_seconds", "unmet_cabin_kelvin_hours",
                 "time_battery_outside_window_seconds", "trace_met"]
#: Columns of :attr:`AllWeather.fastsim`.
FASTSIM_COLUMNS = ["temp_amb_celsius", "variant", "sun", "pwr_solar_load_watts", "status", "reason",
                   *_FASTSIM_KEYS]


@dataclasses.dataclass(frozen=True)
class AllWeather:
    """Result of :func:`run_all_weather`.

    Attributes
    ----------
    evtms : pandas.DataFrame
        One row per ambient × battery policy × sun case (:data:`EVTMS_COLUMNS`).
    reference : pandas.DataFrame
        The paper's summer and winter presets for both policies (column
        ``case`` ∈ {"summer", "winter"}, then :data:`EVTMS_COLUMNS`).
    fastsim : pandas.DataFrame
        One row per ambient × FASTSim variant × sun case (:data:`FASTSIM_COLUMNS`).
    """

    evtms: pd.DataFrame
    reference: pd.DataFrame
    fastsim: pd.DataFrame


def _checked_grid(ambients, suns) -> list[float]:
    """The ambients as floats; a one-line error for an empty grid or an unknown sun case."""
    ambients = [float(t) for t in ambients]
    if not ambients:
        raise ParameterError("all-weather: no ambients given")
    for s in suns:
        if s not in SUN_CASES:
            raise ParameterError(f"all-weather: unknown sun case {s!r}; allowed: {', '.join(SUN_CASES)}")
    return ambients


def solar_load_equivalent_watts(solar_direct_watts_per_square_meter: float,
                                solar_diffuse_watts_per_square_meter: float = 0.0,
                                transmittance: float | None = None,
                                cabin: CabinParameters | None = None) -> float:
    """Solar heat that the evtms cabin absorbs inside the glazing, as one load on a lumped cabin (W).

    ``α_m τ_w A_w (G_direct + G_diffuse)``: Eq. (8), the sun transmitted
    through the sunlit glazing and absorbed by the interior mass, all of
    which ends up in the cabin air.  The part absorbed by the opaque shell
    (Eq. 2) is left out, because most of it convects back to the ambient
    outside.  With the paper's sun (800 W/m², τ_w = 0.5) this is 1.02 kW.

    Parameters
    ----------
    solar_direct_watts_per_square_meter, solar_diffuse_watts_per_square_meter : float
        Irradiance on the horizontal.
    transmittance : float, optional
        Window transmittance τ_w (default: the :class:`evtms.Scenario` default, 0.5).
    cabin : CabinParameters, optional
        Cabin parameters (default: the evtms defaults).
    """
    cabin = cabin or CabinParameters()
    tau = Scenario().transmittance if transmittance is None else float(transmittance)
    irr = float(solar_direct_watts_per_square_meter) + float(solar_diffuse_watts_per_square_meter)
    return cabin.absorptivity_interior * tau * cabin.area_window_sunlit_square_meters * irr


def all_weather_scenarios(ambients: Iterable[float] = AMBIENTS_CELSIUS,
                          policies: Sequence[str] = BATTERY_POLICIES,
                          suns: Sequence[str] = tuple(SUN_CASES),
                          base: Scenario | None = None) -> list[tuple[str, Scenario]]:
    """``(sun case, Scenario)`` for every ambient × policy × sun case, in that nesting order.

    ``base`` (default ``Scenario(season="neutral")``) supplies every other
    field; its ambient and irradiance are replaced.

    Raises
    ------
    evtms.ParameterError
        An unknown sun case or policy, no ambients, or an ambient outside the Scenario bounds.
    """
    base = Scenario(season="neutral") if base is None else base
    ambients = _checked_grid(ambients, suns)
    out = []
    for t in ambients:
        for pol in policies:
            for s in suns:
                out.append((s, base.replace(temp_amb_celsius=t, battery_policy=pol, **SUN_CASES[s])))
    return out


def _heat_pump_cop(ts: pd.DataFrame) -> float:
    """Heat moved by the vapour-compression cycle per compressor energy, while the compressor runs.

    Cabin: supply-air heat without the backup heater; battery: the chiller
    (the coolant heat without the PTC).  NaN when the compressor never runs.
    """
    dt = np.diff(ts["time_seconds"].to_numpy(float), prepend=ts["time_seconds"].iloc[0])
    p = ts["pwr_compressor_watts"].to_numpy(float)
    q = (np.abs(ts["q_heat_pump_cabin_watts"].to_numpy(float) - ts["pwr_backup_heater_watts"].to_numpy(float))
         + np.abs(ts["q_heat_pump_battery_watts"].to_numpy(float) - ts["pwr_ptc_watts"].to_numpy(float)))
    on = p > 0.0
    e = float(np.sum(p[on] * dt[on]))
    return float(np.sum(q[on] * dt[on]) / e) if e > 0.0 else float("nan")


def _evtms_record(scenario: Scenario) -> dict[str, Any]:
    """Flat summary of one run plus the effective heat-pump COP (top-level, for worker processes)."""
    result = simulate(scenario)
    flat = flat_summary(result.summary)
    rec = {k: flat.get(k) for k in _KEYS}
    rec["cop_heat_pump_effective"] = _heat_pump_cop(result.timeseries)
    return rec


def _evtms_frame(pairs: Sequence[tuple[str, Scenario]], records: Sequence[Mapping]) -> pd.DataFrame:
    rows = []
    for (sun, sc), rec in zip(pairs, records):
        rows.append({"temp_amb_celsius": sc.temp_amb, "battery_policy": sc.battery_policy, "sun": sun,
                     "solar_direct_watts_per_square_meter": sc.solar_direct,
                     "solar_diffuse_watts_per_square_meter": sc.solar_diffuse, **rec})
    df = pd.DataFrame(rows, columns=EVTMS_COLUMNS)
    for col in ("time_to_setpoint_seconds", "time_cabin_outside_band_seconds", "unmet_cabin_kelvin_hours"):
        df[col] = pd.to_numeric(df[col], errors="coerce")
    return df


def run_evtms(ambients: Iterable[float] = AMBIENTS_CELSIUS, *, policies: Sequence[str] = BATTERY_POLICIES,
              suns: Sequence[str] = tuple(SUN_CASES), base: Scenario | None = None,
              backend: str = "processes", workers: int | None = None,
              executor: Executor | None = None, progress: bool = False) -> pd.DataFrame:
    """evtms over the ambients, for each battery policy and sun case.

    Parameters
    ----------
    ambients : iterable of float
        Ambient temperatures (°C).
    policies : sequence of str
        Battery policies (default both, ``"paper"`` and ``"cold-only"``).
    suns : sequence of str
        Keys of :data:`SUN_CASES`.
    base : Scenario, optional
        Other scenario fields (default ``Scenario(season="neutral")``).
    backend, workers
        See :func:`evtms.model.parallel.map_parallel`.
    executor : Executor, optional
        A pool to reuse (then ``backend`` and ``workers`` are ignored).
    progress : bool
        Show a progress bar (stderr).

    Returns
    -------
    pandas.DataFrame
        One row per ambient × policy × sun case, :data:`EVTMS_COLUMNS`:
        the case, the summary values (nested keys joined with a dot, as in
        :func:`evtms.model.simulation.flat_summary`) and ``cop_heat_pump_effective``
        (heat moved by the refrigerant cycle per compressor energy, fans and
        pumps excluded).
    """
    pairs = all_weather_scenarios(ambients, policies, suns, base)
    records = map_parallel(_evtms_record, [sc for _, sc in pairs], backend=backend, workers=workers, executor=executor,
                           progress=progress, description="all-weather, evtms")
    return _evtms_frame(pairs, records)


def run_reference_cases(*, policies: Sequence[str] = BATTERY_POLICIES, backend: str = "processes",
                        workers: int | None = None, executor: Executor | None = None,
                        progress: bool = False) -> pd.DataFrame:
    """The paper's summer and winter reference cases (evtms presets) for each battery policy (``progress``: a bar).

    Returns
    -------
    pandas.DataFrame
        Column ``case`` (``"summer"``, ``"winter"``), then :data:`EVTMS_COLUMNS`;
        ``sun`` is ``"preset"``.
    """
    cases = [(season, Scenario(season=season, battery_policy=pol)) for season in ("summer", "winter")
             for pol in policies]
    records = map_parallel(_evtms_record, [sc for _, sc in cases], backend=backend, workers=workers, executor=executor,
                           progress=progress, description="all-weather, presets")
    df = _evtms_frame([("preset", sc) for _, sc in cases], records)
    df.insert(0, "case", [c for c, _ in cases])
    return df


def _fastsim_task(task: tuple) -> dict[str, Any]:
    """One FASTSim thermal run; a failure is returned as a record with the reason (top-level, for workers)."""
    t_amb, setpoint, solar = task
    try:
        summary = fastsim_thermal.fastsim_thermal_summary(t_amb, pwr_solar_load_watts=solar, temp_cabin_setpoint_celsius=setpoint)
    except Exception as exc:  # FASTSim raises plain exceptions (e.g. a trace it cannot follow)
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        return {"status": "missing", "reason": f"FASTSim failed: {type(exc).__name__}: {first}"[:200]}
    flat = flat_summary(summary)
    rec = {k: flat.get(k) for k in _FASTSIM_KEYS}
    if not all(math.isfinite(float(rec[k])) for k in ("pwr_tms_avg_watts.total", "range_reduction_percent")):
        return {"status": "missing", "reason": "FASTSim returned a non-finite HVAC power or range"}
    return {"status": "ok", "reason": "", **rec}


def run_fastsim(ambients: Iterable[float] = AMBIENTS_CELSIUS, *,
                variants: Mapping[str, float | None] = FASTSIM_VARIANTS,
                suns: Sequence[str] = tuple(SUN_CASES), backend: str = "processes", workers: int | None = None,
                executor: Executor | None = None, progress: bool = False) -> pd.DataFrame:
    """FASTSim 3's own thermal Model 3 over the ambients, per set-point variant and sun case.

    The sun case passes :func:`solar_load_equivalent_watts` of the sun in
    FASTSim's cycle field ``pwr_solar_load_watts``.  A sun run whose result
    equals the run without sun (to 1e-9 relative, in every value) did not
    take the load in: its row is kept with ``status = "missing"`` and the
    reason, like a run that failed.

    Parameters
    ----------
    ambients : iterable of float
        Ambient temperatures (°C).
    variants : mapping of str to float or None
        Name → cabin set point (°C), ``None`` for the file's own (default
        :data:`FASTSIM_VARIANTS`).
    suns : sequence of str
        Keys of :data:`SUN_CASES`.
    backend, workers, executor, progress
        As for :func:`run_evtms`.

    Returns
    -------
    pandas.DataFrame
        One row per ambient × variant × sun case, :data:`FASTSIM_COLUMNS`
        (``status`` ``"ok"`` or ``"missing"``, ``reason``, then the values of
        :func:`evtms.model.fastsim_thermal.fastsim_thermal_summary`, NaN when missing).
    """
    ambients = _checked_grid(ambients, suns)
    loads = {s: solar_load_equivalent_watts(**SUN_CASES[s]) for s in suns}
    cases = [(t, name, s) for t in ambients for name in variants for s in suns]
    tasks = [(t, variants[name], loads[s]) for t, name, s in cases]
    # the run without sun is the check of every sun run: make sure it is there
    extra = sorted({(t, variants[name], 0.0) for t, name, s in cases if loads[s] != 0.0} - set(tasks), key=str)
    records = map_parallel(_fastsim_task, tasks + extra, backend=backend, workers=workers, executor=executor,
                           progress=progress, description="all-weather, FASTSim")
    by_task = dict(zip(tasks + extra, records))
    rows = []
    for (t, name, s), task in zip(cases, tasks):
        rec = dict(by_task[task])
        dark = by_task.get((t, variants[name], 0.0))
        if loads[s] != 0.0 and rec["status"] == "ok" and dark is not None and dark["status"] == "ok" \
                and all(_same(rec[k], dark[k]) for k in _FASTSIM_KEYS):
            rec = {"status": "missing",
                   "reason": f"FASTSim's LumpedCabin ignores pwr_solar_load_watts ({loads[s]:.0f} W gave the "
                             f"result without sun)"}
        rows.append({"temp_amb_celsius": t, "variant": name, "sun": s, "pwr_solar_load_watts": loads[s], **rec})
    df = pd.DataFrame(rows, columns=FASTSIM_COLUMNS)
    df["reason"] = df["reason"].fillna("")
    for k in _FASTSIM_KEYS:
        if k != "trace_met":
            df[k] = pd.to_numeric(df[k], errors="coerce")
    return df


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, bool) or isinstance(b, bool):
        return a == b
    a, b = float(a), float(b)
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return a == b or abs(a - b) <= 1e-9 * max(abs(a), abs(b))


def run_all_weather(quick: bool = False, *, ambients: Iterable[float] | None = None,
                    backend: str = "processes", workers: int | None = None, progress: bool = False) -> AllWeather:
    """evtms (both policies, with and without sun), the paper's presets and FASTSim, on one pool.

    Parameters
    ----------
    quick : bool
        :data:`QUICK_AMBIENTS_CELSIUS` instead of :data:`AMBIENTS_CELSIUS`.
    ambients : iterable of float, optional
        Overrides both grids.
    backend, workers
        See :func:`evtms.model.parallel.map_parallel`.
    progress : bool
        One progress bar per stage (evtms, the paper's presets, FASTSim) on stderr.

    Returns
    -------
    AllWeather
    """
    grid = list(ambients) if ambients is not None else list(QUICK_AMBIENTS_CELSIUS if quick else AMBIENTS_CELSIUS)
    with Executor(backend, workers) as ex:
        evt = run_evtms(grid, executor=ex, progress=progress)
        ref = run_reference_cases(executor=ex, progress=progress)
        fs = run_fastsim(grid, executor=ex, progress=progress)
    return AllWeather(evtms=evt, reference=ref, fastsim=fs)


def select(df: pd.DataFrame, **where: Any) -> pd.DataFrame:
    """Rows of ``df`` whose columns equal the given values, sorted by ambient (``select(df, sun="none")``)."""
    mask = np.ones(len(df), dtype=bool)
    for col, val in where.items():
        mask &= (df[col] == val).to_numpy()
    return df[mask].sort_values("temp_amb_celsius")


def value_at(df: pd.DataFrame, column: str, temp_amb_celsius: float, **where: Any) -> float:
    """``column`` of the one row at ``temp_amb_celsius`` matching ``where`` (NaN if there is none).

    Raises
    ------
    ValueError
        More than one row matches.
    """
    rows = select(df, **where)
    rows = rows[np.isclose(rows["temp_amb_celsius"].to_numpy(float), float(temp_amb_celsius))]
    if len(rows) > 1:
        raise ValueError(f"value_at: {len(rows)} rows match {where} at {temp_amb_celsius} °C")
    return float(rows[column].iloc[0]) if len(rows) else float("nan")


def comparison_table(aw: AllWeather, ambients: Iterable[float] = (-30.0, -20.0, -5.0, 25.0, 35.0, 45.0),
                     sun: str = "none") -> pd.DataFrame:
    """evtms (both policies) next to FASTSim (as shipped and at the evtms set point) at chosen ambients.

    Returns
    -------
    pandas.DataFrame
        Indexed by ambient (°C); columns ``(quantity, model)`` for the mean
        TMS power (W), the range reduction (%), the final cabin and battery
        temperatures (°C) and the cabin's comfort (unmet K h; minutes
        outside the band after the grace period, each model against its own
        set point).  Ambients that were not run are left out; FASTSim cases
        without a result are NaN.
    """
    quantities = {"TMS power [W]": ("pwr_tms_avg_watts.total", 1.0),
                  "range reduction [%]": ("range_reduction_percent", 1.0),
                  "final cabin [°C]": ("temp_final_celsius.cabin", 1.0),
                  "final battery [°C]": ("temp_final_celsius.battery", 1.0),
                  "unmet cabin [K h]": ("unmet_cabin_kelvin_hours", 1.0),
                  "cabin outside band [min]": ("time_cabin_outside_band_seconds", 1.0 / 60.0)}
    models = [(f"evtms, {p}", aw.evtms, {"battery_policy": p, "sun": sun}) for p in BATTERY_POLICIES]
    models += [(f"FASTSim, {v}", aw.fastsim, {"variant": v, "sun": sun}) for v in FASTSIM_VARIANTS]
    rows = {}
    for t in _ran(aw, ambients):
        rows[t] = {(q, m): scale * value_at(df, col, t, **where) for q, (col, scale) in quantities.items()
                   for m, df, where in models}
    out = pd.DataFrame.from_dict(rows, orient="index")
    out.columns = pd.MultiIndex.from_tuples(out.columns, names=["quantity", "model"])
    out.index.name = "ambient [°C]"
    return out


def _ran(aw: AllWeather, ambients: Iterable[float]) -> list[float]:
    """The ``ambients`` (as floats, in the given order) that the evtms runs of ``aw`` cover."""
    ran = set(np.round(aw.evtms["temp_amb_celsius"].to_numpy(float), 6))
    return [float(t) for t in ambients if round(float(t), 6) in ran]


def paper_points(aw: AllWeather) -> pd.DataFrame:
    """The paper's two operating points next to evtms and FASTSim.

    Returns
    -------
    pandas.DataFrame
        Indexed by ``(point, quantity)`` with point ``"summer"`` (35 °C,
        800 W/m² direct) or ``"winter"`` (−5 °C, 200 W/m² diffuse) and
        quantity ``"range reduction [%]"`` or ``"TMS power [W]"``; columns:
        ``paper`` (as stated, from :mod:`evtms.core.paper`), the evtms presets
        for both policies, the evtms curves at the same ambient (no sun and
        with the paper's sun, paper policy) and FASTSim as shipped (no sun;
        NaN where it has no result).
    """
    hp, ptc = paper.value("pwr_heat_pump_s0_watts"), paper.value("ptc_share_winter_min")
    stated = {
        ("summer", "range reduction [%]"): (f"{paper.value('range_reduction_summer_percent'):g} "
                                            f"(band {paper.value('range_reduction_summer_band_low_percent'):g}–"
                                            f"{paper.value('range_reduction_summer_band_high_percent'):g})"),
        ("summer", "TMS power [W]"): str(paper.get("pwr_tms_summer_min_watts")).replace(" W", ""),
        ("winter", "range reduction [%]"): (f"{paper.value('range_reduction_winter_percent'):g} "
                                            f"(band {paper.value('range_reduction_winter_band_low_percent'):g}–"
                                            f"{paper.value('range_reduction_winter_band_high_percent'):g})"),
        ("winter", "TMS power [W]"): f"≥ {hp / (1.0 - ptc):.0f} (implied)",
    }
    columns = {"range reduction [%]": "range_reduction_percent", "TMS power [W]": "pwr_tms_avg_watts.total"}
    ambient = {"summer": paper.value("temp_amb_summer_celsius"), "winter": paper.value("temp_amb_winter_celsius")}
    rows = {}
    for (point, quantity), text in stated.items():
        col, t = columns[quantity], ambient[point]
        row = {"paper": text}
        for pol in BATTERY_POLICIES:
            ref = aw.reference[(aw.reference["case"] == point) & (aw.reference["battery_policy"] == pol)]
            row[f"evtms preset, {pol}"] = float(ref[col].iloc[0]) if len(ref) else float("nan")
        for sun in SUN_CASES:
            row[f"evtms curve, paper policy, {SUN_LABELS[sun]}"] = value_at(aw.evtms, col, t, battery_policy="paper",
                                                                             sun=sun)
        row["FASTSim as shipped, no sun"] = value_at(aw.fastsim, col, t, variant="as shipped", sun="none")
        rows[(point, quantity)] = row
    out = pd.DataFrame.from_dict(rows, orient="index")
    out.index = pd.MultiIndex.from_tuples(out.index, names=["point", "quantity"])
    return out


def mechanism_table(aw: AllWeather, ambients: Iterable[float] = (-30.0, -20.0, -5.0, 35.0, 45.0)) -> pd.DataFrame:
    """Where evtms and FASTSim differ, term by term, without sun (evtms: paper policy; FASTSim as shipped).

    Returns
    -------
    pandas.DataFrame
        Indexed by ambient (°C), for the ambients that were run:

        * ``COP evtms`` — heat moved by the refrigerant cycle per compressor
          energy (``cop_heat_pump_effective``); ``COP FASTSim`` — heat
          delivered per HVAC energy (``cop_effective``);
        * ``cabin W/K evtms`` and ``cabin W/K FASTSim`` — mean cabin heat
          demand per kelvin between ambient and set point (evtms: the
          Eq. (11) load; FASTSim: the HVAC heat to the lumped cabin; both
          include warming or cooling the cabin from its cold soak);
        * ``compressor+backup W evtms`` (the compressor, which also runs the
          chiller, plus the cabin backup heater) and
          ``cabin HVAC W FASTSim``; ``battery PTC W evtms`` and
          ``battery HVAC W FASTSim``; ``fans+pumps W evtms`` (FASTSim has none);
        * ``total W evtms``, ``total W FASTSim``.
    """
    t_set = ControlParameters().temp_cabin_setpoint_celsius
    rows = {}
    for t in _ran(aw, ambients):
        def e(col):
            return value_at(aw.evtms, col, t, battery_policy="paper", sun="none")

        def f(col):
            return value_at(aw.fastsim, col, t, variant="as shipped", sun="none")

        t_set_fs = f("temp_cabin_setpoint_celsius")
        rows[t] = {
            "COP evtms": e("cop_heat_pump_effective"),
            "COP FASTSim": f("cop_effective"),
            "cabin W/K evtms": e("load_cabin_avg_watts.total") / (t - t_set),
            "cabin W/K FASTSim": -f("heat_hvac_avg_watts.cabin") / (t - t_set_fs),
            "compressor+backup W evtms": e("pwr_tms_avg_watts.compressor") + e("pwr_tms_avg_watts.backup_heater"),
            "cabin HVAC W FASTSim": f("pwr_tms_avg_watts.cabin"),
            "battery PTC W evtms": e("pwr_tms_avg_watts.ptc"),
            "battery HVAC W FASTSim": f("pwr_tms_avg_watts.battery"),
            "fans+pumps W evtms": e("pwr_tms_avg_watts.fans") + e("pwr_tms_avg_watts.pumps"),
            "total W evtms": e("pwr_tms_avg_watts.total"),
            "total W FASTSim": f("pwr_tms_avg_watts.total"),
        }
    out = pd.DataFrame.from_dict(rows, orient="index")
    out.index.name = "ambient [°C]"
    return out


# Tables of the notebook's findings --------------------------------------------------------------
def figure_limits() -> dict[str, Any]:
    """The limits the all-weather figures mark, from the parameters that set them.

    Returns
    -------
    dict
        ``heat_pump_limit_celsius`` (the lowest ambient at which the
        air-source heat pump can run: the saturation temperature at its
        suction-pressure floor, or the optional ambient lock-out if higher),
        ``battery_window_celsius`` (evtms's pack window, min and
        max) and ``fastsim_battery_band_celsius`` (FASTSim's pack set point ±
        its dead band).
    """
    ctl, fsp = ControlParameters(), fastsim_thermal.thermal_vehicle_parameters()
    t_set, band = fsp["temp_battery_setpoint_celsius"], fsp["temp_battery_deadband_kelvin"]
    hp = HeatPumpParameters().constants()
    return {"heat_pump_limit_celsius": max(hp.temp_evap_min_celsius, hp.temp_amb_heat_pump_min_celsius),
            "battery_window_celsius": (ctl.temp_battery_window_min_celsius, ctl.temp_battery_window_max_celsius),
            "fastsim_battery_band_celsius": (t_set - band, t_set + band)}


def run_counts(aw: AllWeather) -> pd.DataFrame:
    """How many runs each part of the assessment holds, and how many FASTSim cases have a result.

    Returns
    -------
    pandas.DataFrame
        Indexed by part (``evtms``, ``evtms presets``, ``FASTSim``):
        ``ambients``, ``runs`` and ``with a result``.
    """
    evt, ref, fs = aw.evtms, aw.reference, aw.fastsim
    return pd.DataFrame({
        "ambients": [evt["temp_amb_celsius"].nunique(), 0, fs["temp_amb_celsius"].nunique()],
        "runs": [len(evt), len(ref), len(fs)],
        "with a result": [len(evt), len(ref), int((fs["status"] == "ok").sum())],
    }, index=pd.Index(["evtms", "evtms presets", "FASTSim"], name="part"))


def _position(value: float, low: float, high: float) -> str:
    return "inside" if low <= value <= high else ("below" if value < low else "above")


def band_check(aw: AllWeather) -> pd.DataFrame:
    """The evtms presets against the paper's stated range reduction and the abstract's band.

    Returns
    -------
    pandas.DataFrame
        Indexed by ``(point, battery policy)``: ``range reduction [%]``,
        ``paper [%]``, ``band low [%]``, ``band high [%]``, ``in band``
        (``"inside"``, ``"below"`` or ``"above"``), ``above paper [points]``,
        ``TMS power [W]``, ``paper TMS power`` (as stated, or implied by the
        paper's heat pump and PTC share in winter) and ``PTC [W]``.
    """
    hp, ptc = paper.value("pwr_heat_pump_s0_watts"), paper.value("ptc_share_winter_min")
    stated_tms = {"summer": str(paper.get("pwr_tms_summer_min_watts")), "winter": f"≥ {hp / (1.0 - ptc):.0f} W (implied)"}
    rows = {}
    for _, r in aw.reference.iterrows():
        point = r["case"]
        low = paper.value(f"range_reduction_{point}_band_low_percent")
        high = paper.value(f"range_reduction_{point}_band_high_percent")
        stated = paper.value(f"range_reduction_{point}_percent")
        red = float(r["range_reduction_percent"])
        rows[(point, r["battery_policy"])] = {
            "range reduction [%]": red, "paper [%]": stated, "band low [%]": low, "band high [%]": high,
            "in band": _position(red, low, high), "above paper [points]": red - stated,
            "TMS power [W]": float(r["pwr_tms_avg_watts.total"]), "paper TMS power": stated_tms[point],
            "PTC [W]": float(r["pwr_tms_avg_watts.ptc"])}
    out = pd.DataFrame.from_dict(rows, orient="index")
    out.index = pd.MultiIndex.from_tuples(out.index, names=["point", "battery policy"])
    return out


def _curves(evt: pd.DataFrame, spec: Mapping[str, tuple[str, dict, float]]) -> pd.DataFrame:
    """One column per ``name → (column, where, scale)``: the scaled evtms curve, indexed by ambient."""
    amb = sorted(evt["temp_amb_celsius"].unique())
    out = pd.DataFrame({name: [scale * value_at(evt, col, t, **where) for t in amb]
                        for name, (col, where, scale) in spec.items()}, index=pd.Index(amb, name="ambient [°C]"))
    return out


_PAPER, _COLD = {"battery_policy": "paper", "sun": "none"}, {"battery_policy": "cold-only", "sun": "none"}
_SUN = {"battery_policy": "paper", "sun": "paper"}
_TMS = "pwr_tms_avg_watts.total"


def heating_table(aw: AllWeather, max_ambient_celsius: float = 15.0) -> pd.DataFrame:
    """The heating side without sun: heat pump, backup heater, battery policies, comfort and the sun's saving.

    Rows are the ambients up to ``max_ambient_celsius``.  Columns: TMS power
    and its step from the next warmer ambient, range reduction, PTC power and
    share, the backup heater, the heat pump's effective COP and the time it
    runs at its capacity limit, cabin comfort (unmet K h, minutes outside the
    band after the grace period, final temperature), the pack's final
    temperature and minutes outside its window for both policies, and the
    TMS power that 800 W/m² of direct sun saves (paper policy).
    """
    minutes = 1.0 / 60.0
    spec = {
        "TMS power, paper policy [W]": (_TMS, _PAPER, 1.0),
        "TMS power, cold-only [W]": (_TMS, _COLD, 1.0),
        "range reduction, paper policy [%]": ("range_reduction_percent", _PAPER, 1.0),
        "range reduction, cold-only [%]": ("range_reduction_percent", _COLD, 1.0),
        "PTC, paper policy [W]": ("pwr_tms_avg_watts.ptc", _PAPER, 1.0),
        "PTC, cold-only [W]": ("pwr_tms_avg_watts.ptc", _COLD, 1.0),
        "backup heater [W]": ("pwr_tms_avg_watts.backup_heater", _PAPER, 1.0),
        "backup heater [kWh]": ("energy_backup_heater_joules", _PAPER, 1.0 / 3.6e6),
        "heat-pump COP": ("cop_heat_pump_effective", _PAPER, 1.0),
        "heat pump at capacity [s]": ("capacity_limited_seconds", _PAPER, 1.0),
        "unmet cabin [K h]": ("unmet_cabin_kelvin_hours", _PAPER, 1.0),
        "unmet cabin with sun [K h]": ("unmet_cabin_kelvin_hours", _SUN, 1.0),
        "cabin outside band [min]": ("time_cabin_outside_band_seconds", _PAPER, minutes),
        "final cabin [°C]": ("temp_final_celsius.cabin", _PAPER, 1.0),
        "final battery, paper policy [°C]": ("temp_final_celsius.battery", _PAPER, 1.0),
        "final battery, cold-only [°C]": ("temp_final_celsius.battery", _COLD, 1.0),
        "battery outside window, paper policy [min]": ("time_battery_outside_window_seconds", _PAPER, minutes),
        "battery outside window, cold-only [min]": ("time_battery_outside_window_seconds", _COLD, minutes),
        "TMS power with sun [W]": (_TMS, _SUN, 1.0),
    }
    t = _curves(aw.evtms, spec)
    tms = t["TMS power, paper policy [W]"]
    out = t.loc[t.index <= max_ambient_celsius].copy()
    out.insert(1, "step from next warmer ambient [W]", (tms - tms.shift(-1)).loc[out.index])
    out.insert(6, "PTC gap between policies [W]", out["PTC, paper policy [W]"] - out["PTC, cold-only [W]"])
    out.insert(7, "PTC share, paper policy [%]", 100.0 * out["PTC, paper policy [W]"] / tms.loc[out.index])
    out["backup heater, share of rating [%]"] = (100.0 * out["backup heater [W]"]
                                                 / ControlParameters().pwr_backup_heater_rated_watts)
    out["sun saving [W]"] = out.pop("TMS power with sun [W]").rsub(out["TMS power, paper policy [W]"])
    return out


def cooling_table(aw: AllWeather, min_ambient_celsius: float = 20.0) -> pd.DataFrame:
    """The cooling side, without sun and with the paper's sun (paper policy), at the ambients from ``min_ambient_celsius``.

    Columns: share of the drive in cooling mode, TMS power and range
    reduction, the compressor's and the fans' share of the TMS power, the
    largest TMS-power difference between the battery policies, the pack's
    final temperature, and the cabin's comfort (minutes outside the band,
    unmet K h, final temperature).
    """
    spec = {}
    for label, where in (("no sun", _PAPER), ("sun", _SUN)):
        spec.update({
            f"cooling mode, {label} [% of drive]": ("cabin_mode_seconds.cooling", where, 100.0 / 3600.0),
            f"TMS power, {label} [W]": (_TMS, where, 1.0),
            f"range reduction, {label} [%]": ("range_reduction_percent", where, 1.0),
            f"compressor, {label} [W]": ("pwr_tms_avg_watts.compressor", where, 1.0),
            f"fans, {label} [W]": ("pwr_tms_avg_watts.fans", where, 1.0),
            f"final battery, {label} [°C]": ("temp_final_celsius.battery", where, 1.0),
            f"cabin outside band, {label} [min]": ("time_cabin_outside_band_seconds", where, 1.0 / 60.0),
            f"unmet cabin, {label} [K h]": ("unmet_cabin_kelvin_hours", where, 1.0),
            f"final cabin, {label} [°C]": ("temp_final_celsius.cabin", where, 1.0),
        })
    t = _curves(aw.evtms, spec)
    for label in ("no sun", "sun"):
        for part in ("compressor", "fans"):
            w = t.pop(f"{part}, {label} [W]")
            t[f"{part} share, {label} [%]"] = 100.0 * w / t[f"TMS power, {label} [W]"]
    evt = aw.evtms
    by = evt.set_index(["temp_amb_celsius", "sun", "battery_policy"])[_TMS].unstack("battery_policy")
    gap = (by["paper"] - by["cold-only"]).abs().groupby(level="temp_amb_celsius").max()
    t["largest policy difference [W]"] = gap.reindex(t.index)
    return t.loc[t.index >= min_ambient_celsius]


def cabin_mode_table(aw: AllWeather, battery_policy: str = "paper") -> pd.DataFrame:
    """Share of the drive in each cabin mode (%) and the TMS power, per ambient, without sun and with the paper's sun.

    Columns ``(sun case, quantity)``: the four cabin modes, ``TMS power [W]``, ``range reduction [%]`` and
    ``lowest TMS power`` (True at the ambient of the curve's minimum).
    """
    modes = ("heating", "cooling", "ventilation", "idle")
    parts = {}
    for sun in SUN_CASES:
        where = {"battery_policy": battery_policy, "sun": sun}
        spec = {f"{m} [% of drive]": (f"cabin_mode_seconds.{m}", where, 100.0 / 3600.0) for m in modes}
        spec["TMS power [W]"] = (_TMS, where, 1.0)
        spec["range reduction [%]"] = ("range_reduction_percent", where, 1.0)
        t = _curves(aw.evtms, spec)
        t["lowest TMS power"] = t["TMS power [W]"] == t["TMS power [W]"].min()
        parts[SUN_LABELS[sun]] = t
    return pd.concat(parts, axis=1, names=["sun", "quantity"])


def fastsim_status(aw: AllWeather) -> pd.DataFrame:
    """FASTSim cases by sun case, status and reason, with the solar load passed (W)."""
    fs = aw.fastsim
    g = fs.groupby(["sun", "status", "reason"], sort=False)
    out = pd.DataFrame({"cases": g.size(), "solar load passed [W]": g["pwr_solar_load_watts"].first(),
                        "ambients": g["temp_amb_celsius"].agg(lambda s: f"{s.min():g} to {s.max():g} °C")})
    return out


#: Parameters of FASTSim's thermal Model 3 that the comparison quotes.
FASTSIM_PARAMETERS = ("frac_of_ideal_cop", "cabin_heat_source", "res_heat_source", "temp_cabin_setpoint_celsius",
                      "temp_cabin_deadband_kelvin", "temp_battery_setpoint_celsius", "temp_battery_deadband_kelvin",
                      "pwr_aux_cabin_hvac_max_watts", "pwr_aux_battery_hvac_max_watts",
                      "cabin_heat_capacity_joules_per_kelvin", "cabin_length_meters", "cabin_width_meters",
                      "cabin_htc_shell_watts_per_square_meter_kelvin", "battery_heat_capacity_joules_per_kelvin",
                      "battery_conductance_to_ambient_watts_per_kelvin")


def fastsim_parameter_table() -> pd.DataFrame:
    """FASTSim's thermal parameters (:data:`FASTSIM_PARAMETERS`) beside evtms's counterpart where there is one.

    Returns
    -------
    pandas.DataFrame
        Indexed by FASTSim's parameter name: ``FASTSim`` (the value in
        :data:`evtms.model.fastsim_thermal.THERMAL_RESOURCE`) and ``evtms``
        (None where evtms has no single counterpart).  Two derived rows
        follow: the cabin's flat-plate area (length × width) and the
        battery's conductance to the ambient in evtms (air film × pack floor).
    """
    fsp = fastsim_thermal.thermal_vehicle_parameters()
    ctl, bat, fig = ControlParameters(), BatteryParameters(), figure_limits()
    evtms_side = {
        "temp_cabin_setpoint_celsius": ctl.temp_cabin_setpoint_celsius,
        "temp_cabin_deadband_kelvin": ctl.temp_cabin_comfort_band_kelvin,
        "temp_battery_setpoint_celsius": paper.value("temp_ptc_target_celsius"),
        "temp_battery_deadband_kelvin": None,
        "pwr_aux_cabin_hvac_max_watts": ctl.pwr_backup_heater_rated_watts,
        "battery_conductance_to_ambient_watts_per_kelvin":
            bat.h_air_watts_per_square_meter_kelvin * bat.area_bottom_square_meters,
    }
    rows = {k: {"FASTSim": fsp[k], "evtms": evtms_side.get(k)} for k in FASTSIM_PARAMETERS}
    rows["cabin plate area [m²]"] = {"FASTSim": fsp["cabin_length_meters"] * fsp["cabin_width_meters"], "evtms": None}
    rows["heat pump lowest ambient [°C]"] = {"FASTSim": None, "evtms": fig["heat_pump_limit_celsius"]}
    out = pd.DataFrame.from_dict(rows, orient="index")
    out.index.name = fastsim_thermal.THERMAL_RESOURCE
    return out
