"""From offline WHR optima to a deployable map (the paper's contribution 5).

Three parts, each stored under ``data/`` of the repository (:data:`MAP_FILE` and the other
``*_FILE`` constants) with the command that regenerates it (``evtms map``; its writers
:func:`write_verification`, :func:`run_campaign` and :func:`write_rule` default to
:func:`evtms.core.paths.user_data_dir`; the rule the package reads is ``whr_rule.json`` of the
package data):

1. **GA versus exhaustive search** at the paper's −5 °C case: the S1
   objective on the full feasible grid of (T_on, T_off) (paper, "Constraints":
   T_amb + ΔT_min ≤ T_on ≤ T_ref, T_amb ≤ T_off ≤ T_on − ΔT_min), the S2
   objective on a dense scan of Q_whr, and the GA (paper budget) for several
   seeds against the grid's best (:func:`s1_grid`, :func:`s2_scan`,
   :func:`ga_seeds`, :func:`verification_table`).
2. **The campaign**: the GA optimum of S1 and S2 in every cell of ambient ×
   cycle × trip, one GA per Dask task, rows appended to a CSV as cells finish so
   an interrupted campaign resumes (:func:`run_campaign`).  Trips: cold start
   with 1, 2 or 4 laps, and ``warm``: the periodic state of a 6 h drive, scored over whole
   hysteresis cycles (:class:`evtms.studies.steady_state.PeriodicSummary`; the stored map's warm
   cells were scored by the older :class:`WarmSummary` window, which credits recovery with heat
   the motor banked while preconditioning); and 8 × WLTC cold-start drives (:data:`LONG_DRIVE_CELLS`).
3. **The rule**: a low-order regression (:data:`RULE_FORMS`; linear shipped) of
   the optimal parameters of the cold-start cells in ambient, lap mean speed and
   ln(trip duration) (:func:`fit_rule`),
   used by ``Scenario(..., temp_whr_on_celsius="auto")``
   (:func:`rule_parameters`), with its leave-one-condition-out energy penalty and
   that of simple calibration rules (:func:`evaluate_rules`); the cells where the rule did worse
   than S0 there are stored in the rule file (:func:`fallback_cells`), and a drive next to one of
   them runs S0 (:func:`evtms.model.whr.rule_choice`).

Objective: the paper's J(θ), the mean heat-pump power without the battery PTC
(``pwr_heat_pump_avg_watts``: compressor + fans + pumps) over the drive (or the
scored part of a warm drive), for the −5 °C verification; the campaign adds the
comfort penalty λ_c × ``unmet_cabin_kelvin_hours`` (:data:`MAP_OBJECTIVE`,
:data:`evtms.studies.optimize.COMFORT_PENALTY_WATTS_PER_KELVIN_HOUR`).  The paper's
"hard constraints" are the motor limit (the bound T_on ≤ T_ref) and the cabin at
its set point, which J alone does not enforce; the penalty makes sure an optimum
never buys power with comfort (with the shipped controller, J alone leaves no
S1 optimum more than 15 s longer outside the comfort band than S0,
``data/whr_map_heat_pump_objective.csv``).  At −5 °C no grid point leaves the
comfort band, so both objectives agree there.  Every grid point and cell stores
its comfort outcome (``time_cabin_outside_band_seconds``,
``unmet_cabin_kelvin_hours``) next to J.
"""
from __future__ import annotations

import dataclasses
import gzip
import hashlib
import io
import json
import math
import os
import time
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np
import pandas as pd

from evtms.core import paper
from evtms.core.campaign import CampaignLock, CampaignLog, check_design, package_versions, read_json, read_rows, replace_files, replace_text
from evtms.model.cosim import HEAT_PUMP_POWER_COMPONENTS, comfort_excess_kelvin, kelvin_hours, tms_power_averages
from evtms.core.parameters import ParameterError
from evtms.core.paths import DATA_DIR, user_data_dir
from evtms.model.parallel import Executor, map_parallel, summary_of
from evtms.model.scenario import Scenario
from evtms.model.simulation import simulate, trace_for
from evtms.model.whr import (GENE_NAMES, HYSTERESIS_MIN_KELVIN, RULE_FILE, RULE_FILE_NAME, RULE_FORMS, STRATEGIES,
                             check_rule_evaluation, gene_bounds, load_rule, predict, project, rule_design)
from evtms.studies.optimize import OBJECTIVES, GAConfig, optimize_whr, winter_scenario
from evtms.studies.steady_state import PERIODIC_DRIVE_SECONDS, PeriodicSummary
from evtms.components.control import ControlParameters

__all__ = [
    "MAP_AMBIENTS_CELSIUS", "MAP_CYCLES", "MAP_TRIPS", "MAP_OBJECTIVE", "PRECONDITIONING_SECONDS", "RULE_FORM",
    "GRID_S1_FILE", "GRID_S2_FILE", "LONG_DRIVES_FILE", "LONG_DRIVE_CELLS", "GA_SEEDS_FILE", "GA_PATH_FILE", "MAP_FILE", "RULE_EVALUATION_FILE",
    "WarmSummary", "grid_row", "cycle_features", "trip_scenario", "s1_grid", "s2_scan", "ga_seeds",
    "near_optimal_band", "verification_table", "campaign_cells", "run_campaign", "fit_rule",
    "evaluate_rules", "load_grid", "paper_point_on_grid", "rule_summary",
    "HEAT_PUMP_OBJECTIVE_FILE", "TRIP_ORDER", "StoredResults", "load_stored", "stored_overview", "grid_step",
    "verification_summary", "ga_rerun", "savings_table", "comfort_objective_table", "optimum_ranges", "t_on_peaks",
    "optimum_counts", "with_long_drives", "trip_means", "steady_state_means", "warm_start_table", "reference_cell",
    "rule_coefficients", "FALLBACK_RULES", "fallback_cells", "unique_cells", "ambient_key", "design_file", "read_campaign",
    "check_rule_inputs",
]

#: Ambient temperatures of the map (°C): −20 … 10 °C in 5 K steps.
MAP_AMBIENTS_CELSIUS = tuple(float(t) for t in range(-20, 11, 5))
#: Drive cycles of the map.
MAP_CYCLES = ("wltc3b", "udds", "hwfet")
#: Trips of the map: cold start with 1, 2 or 4 laps; ``warm`` = the periodic state of a long drive.
MAP_TRIPS = ("cold1", "cold2", "cold4", "warm")
#: :class:`WarmSummary` drives whole laps for at least this long before and again while it is scored (s):
#: one WLTC (1800 s), two UDDS, three HWFET.
PRECONDITIONING_SECONDS = 1800.0
#: Objective of the campaign: heat-pump power, the backup heater covering its shortfall and the comfort penalty
#: (the paper's "cabin at set point" as a penalty; :data:`evtms.studies.optimize.OBJECTIVES`).
MAP_OBJECTIVE = "pwr_heat_pump_comfort_watts"

GRID_S1_FILE = DATA_DIR / "whr_grid_s1.csv.gz"
GRID_S2_FILE = DATA_DIR / "whr_grid_s2.csv"
GA_SEEDS_FILE = DATA_DIR / "whr_ga_seeds.csv"
GA_PATH_FILE = DATA_DIR / "whr_ga_path.csv"
#: Long drives (the check that the drive has reached a periodic state): 8 × WLTC from a cold start, every map ambient, S1 and S2.
LONG_DRIVES_FILE = DATA_DIR / "whr_long_drives.csv"
#: Cells of the long-drive campaign.
LONG_DRIVE_CELLS = tuple((s, t, "wltc3b", "cold8") for t in MAP_AMBIENTS_CELSIUS for s in STRATEGIES)
MAP_FILE = DATA_DIR / "whr_map.csv"
RULE_EVALUATION_FILE = DATA_DIR / "whr_rule_evaluation.csv"

#: Summary quantities kept per simulation in the grids and rule evaluations.
_ROW_KEYS = ("pwr_heat_pump_avg_watts", "range_miles", "whr_active_seconds", "time_cabin_outside_band_seconds",
             "unmet_cabin_kelvin_hours", "energy_backup_heater_joules")


# One simulation ------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class WarmSummary:
    """Summary of the part of a drive after ``preconditioning_seconds`` (a warm start without a cold soak).

    Not a steady state for S1: the scored part starts with the heat the motor
    banked while preconditioning and holds part of a hysteresis cycle (which
    lasts several laps), so its saving depends on where the window falls.  The
    map's ``warm`` trips use :class:`evtms.studies.steady_state.PeriodicSummary`.

    The cosimulation starts cold-soaked, so a warm start is made by driving:
    the scenario's first laps (at least ``preconditioning_seconds``) bring
    cabin, battery, coolant and motor to their operating temperatures under the
    same strategy, and only the rest of the drive is scored.  A picklable
    callable: Scenario → summary dict with the keys the GA scores.

    The range at the warm consumption is ``range_no_tms_miles`` ×
    E_traction / (E_traction + E_TMS) over the scored part (the battery's
    efficiency is treated as the same for both energies).
    """

    preconditioning_seconds: float

    def __call__(self, scenario: Scenario) -> dict[str, Any]:
        r = simulate(scenario)
        c = r.columns
        t = np.asarray(c["time_seconds"], dtype=float)
        dt = np.diff(t, prepend=t[0])
        t0 = t[0] + self.preconditioning_seconds
        w = t > t0 + 1e-9
        span = float(np.sum(dt[w])) or 1.0

        def avg(name):
            return float(np.sum(np.asarray(c[name])[w] * dt[w]) / span)

        pwr = tms_power_averages(avg)
        e_trac = float(np.sum(np.asarray(c["pwr_battery_traction_watts"])[w] * dt[w]))
        e_tms = pwr["total"] * span
        s = r.summary
        cab = np.asarray(c["temp_cabin_celsius"])
        excess = comfort_excess_kelvin(cab, ControlParameters())
        start = int(np.argmax(w))
        return {
            "pwr_tms_avg_watts": pwr,
            "pwr_heat_pump_avg_watts": sum(pwr[k] for k in HEAT_PUMP_POWER_COMPONENTS),
            "range_miles": float(s["range_no_tms_miles"] * e_trac / (e_trac + e_tms)),
            "range_no_tms_miles": s["range_no_tms_miles"],
            "whr_active_seconds": float(np.sum(np.asarray(c["whr_active"])[w] * dt[w])),
            "time_cabin_outside_band_seconds": float(np.sum(dt[w & (excess > 0.0)])),
            "unmet_cabin_kelvin_hours": kelvin_hours(excess[w], dt[w]),
            "energy_backup_heater_joules": pwr["backup_heater"] * span,
            "duration_seconds": span,
            "temp_start_celsius": {"cabin": float(cab[start]), "battery": float(c["temp_battery_celsius"][start]),
                                   "motor": float(c["temp_motor_celsius"][start])},
        }


def grid_row(args: tuple[Scenario, Any]) -> dict[str, float]:
    """The scored quantities of one simulation (picklable; ``args`` = (scenario, evaluate or None))."""
    scenario, evaluate = args
    s = (evaluate or summary_of)(scenario)
    out = {k: (np.nan if s.get(k) is None else float(s[k])) for k in _ROW_KEYS}
    out["pwr_tms_avg_watts.total"] = float(s["pwr_tms_avg_watts"]["total"])
    out["pwr_tms_avg_watts.backup_heater"] = float(s["pwr_tms_avg_watts"]["backup_heater"])
    return out


def cycle_features(cycle: str) -> dict[str, float]:
    """Duration (s), distance (m) and mean speed (m/s) of one lap of ``cycle`` (from its FASTSim trace)."""
    tr = trace_for(Scenario(season="winter", cycle=cycle, repeats=1))
    duration = float(tr.time_seconds[-1] - tr.time_seconds[0])
    distance = float(tr.distance_meters[-1])
    return {"lap_duration_seconds": duration, "lap_distance_meters": distance,
            "speed_mean_meters_per_second": distance / duration}


def _laps_for(seconds: float, lap_seconds: float) -> int:
    return max(1, int(math.ceil(seconds / lap_seconds - 1e-9)))


def trip_scenario(trip: str, cycle: str) -> tuple[int, Any, float]:
    """Laps to simulate, the evaluation function and the duration (s) of a map trip.

    ``warm``: a drive of :data:`evtms.studies.steady_state.PERIODIC_DRIVE_SECONDS` scored over its
    periodic state (:class:`~evtms.studies.steady_state.PeriodicSummary`: whole hysteresis cycles, or
    whole laps when the strategy does not cycle); the duration returned is the drive's.
    """
    if trip not in MAP_TRIPS and not (trip.startswith("cold") and trip[len("cold"):].isdigit()
                                      and int(trip[len("cold"):]) >= 1):
        raise ParameterError(f"trip: unknown trip {trip!r}; allowed: {', '.join(MAP_TRIPS)} or cold<N>")
    lap = cycle_features(cycle)["lap_duration_seconds"]
    if trip == "warm":
        n = _laps_for(PERIODIC_DRIVE_SECONDS, lap)
        return n, PeriodicSummary(), n * lap
    n = int(trip[len("cold"):])
    return n, None, n * lap


# 1. GA versus exhaustive search -----------------------------------------------------
def _s1_points(temp_amb_celsius: float, step_kelvin: float) -> list[tuple[float, float]]:
    (on_lo, on_hi), (off_lo, _) = gene_bounds("S1", temp_amb_celsius)
    n_on = int(math.floor((on_hi - on_lo) / step_kelvin + 1e-9))
    points = []
    for i in range(n_on + 1):
        t_on = round(on_lo + i * step_kelvin, 6)
        n_off = int(math.floor((t_on - HYSTERESIS_MIN_KELVIN - off_lo) / step_kelvin + 1e-9))
        points.extend((t_on, round(off_lo + j * step_kelvin, 6)) for j in range(n_off + 1))
    return points


def _run_grid(strategy, points, temp_amb, cycle, repeats, evaluate, backend, workers, progress, description):
    items = [(winter_scenario(strategy, p, temp_amb, cycle, repeats), evaluate) for p in points]
    rows = map_parallel(grid_row, items, backend=backend, workers=workers, progress=progress,
                        description=description)
    df = pd.DataFrame([{**dict(zip(GENE_NAMES[strategy], p)), **r} for p, r in zip(points, rows)])
    base = grid_row((winter_scenario("S0", (), temp_amb, cycle, repeats), evaluate))
    df.attrs.update(temp_amb_celsius=float(temp_amb), cycle=cycle, repeats=repeats,
                    pwr_heat_pump_s0_watts=base["pwr_heat_pump_avg_watts"], range_s0_miles=base["range_miles"])
    df["savings_heat_pump_percent"] = 100.0 * (1.0 - df["pwr_heat_pump_avg_watts"] / base["pwr_heat_pump_avg_watts"])
    return df


def s1_grid(temp_amb_celsius: float = paper.value("temp_amb_winter_celsius"), step_kelvin: float = 0.5, *,
            cycle: str = "wltc3b", repeats: int = 2, backend: str = "processes", workers: int | None = None,
            progress: bool = False) -> pd.DataFrame:
    """J(T_on, T_off) of S1 on the full feasible grid (paper, "Constraints").

    Parameters
    ----------
    temp_amb_celsius : float
        Ambient (°C); paper: −5 °C.
    step_kelvin : float
        Grid step of both thresholds (K); T_on from T_amb + ΔT_min to T_ref,
        T_off from T_amb to T_on − ΔT_min.

    Returns
    -------
    pandas.DataFrame
        One row per feasible point: the thresholds, ``pwr_heat_pump_avg_watts``
        (J), ``pwr_tms_avg_watts.total``, range, WHR time, comfort outcome,
        backup-heater energy and ``savings_heat_pump_percent`` versus S0
        (``attrs["pwr_heat_pump_s0_watts"]``).
    """
    points = _s1_points(temp_amb_celsius, step_kelvin)
    df = _run_grid("S1", points, temp_amb_celsius, cycle, repeats, None, backend, workers, progress, "S1 grid")
    df.attrs["step_kelvin"] = float(step_kelvin)
    return df


def s2_scan(temp_amb_celsius: float = paper.value("temp_amb_winter_celsius"), step_watts: float = 5.0, *,
            cycle: str = "wltc3b", repeats: int = 2, backend: str = "processes", workers: int | None = None,
            progress: bool = False) -> pd.DataFrame:
    """J(Q_whr) of S2 on a uniform scan of ``Scenario.bounds("q_whr_watts")`` (columns as :func:`s1_grid`)."""
    lo, hi = gene_bounds("S2", temp_amb_celsius)[0]
    n = int(math.floor((hi - lo) / step_watts + 1e-9))
    points = [(round(lo + i * step_watts, 6),) for i in range(n + 1)]
    df = _run_grid("S2", points, temp_amb_celsius, cycle, repeats, None, backend, workers, progress, "S2 scan")
    df.attrs["step_watts"] = float(step_watts)
    return df


def ga_seeds(strategy: str, seeds: Sequence[int], temp_amb_celsius: float = paper.value("temp_amb_winter_celsius"),
             config: GAConfig = GAConfig(), *, backend: str = "processes", workers: int | None = None,
             cycle: str = "wltc3b", repeats: int = 2) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The GA at ``config`` (default: the paper's budget) for several seeds.

    Returns
    -------
    (pandas.DataFrame, pandas.DataFrame)
        One row per seed (:meth:`WHRResult.row` without the wall time, plus
        ``seed``), and the simulated genes of every generation of every seed
        (``seed``, ``generation``, the simulated genes, ``objective_watts``).
    """
    rows, paths = [], []
    with Executor(backend, workers) as ex:
        for seed in seeds:
            res = optimize_whr(strategy, temp_amb_celsius, config.replace(seed=int(seed)), executor=ex,
                               progress=False, cycle=cycle, repeats=repeats)
            row = res.row()
            row.pop("wall_time_seconds")
            rows.append({"seed": int(seed), "population": config.population, "generations": config.generations,
                         **row})
            ev = res.evaluations
            cols = [f"{n}_simulated" for n in GENE_NAMES[strategy]]
            p = ev[["generation", *cols, "objective_watts"]].rename(columns=dict(zip(cols, GENE_NAMES[strategy])))
            p.insert(0, "seed", int(seed))
            p.insert(0, "strategy", strategy)
            paths.append(p)
    return pd.DataFrame(rows), pd.concat(paths, ignore_index=True)


def near_optimal_band(grid: pd.DataFrame, tolerance_percent: float = 0.5) -> dict[str, float]:
    """Extent of the gene values whose J is within ``tolerance_percent`` of the grid's best.

    Returns
    -------
    dict
        ``objective_best_watts``, ``points_near_optimal`` and, per gene,
        ``<gene>_min`` / ``<gene>_max`` over the near-optimal points.
    """
    j = grid["pwr_heat_pump_avg_watts"]
    best = float(j.min())
    near = grid[j <= best * (1.0 + tolerance_percent / 100.0)]
    out: dict[str, float] = {"objective_best_watts": best, "points_near_optimal": int(len(near)),
                             "tolerance_percent": float(tolerance_percent)}
    for g in (c for c in ("temp_whr_on_celsius", "temp_whr_off_celsius", "q_whr_watts") if c in grid):
        out[f"{g}_min"] = float(near[g].min())
        out[f"{g}_max"] = float(near[g].max())
    return out


def _nearest_on_grid(grid: pd.DataFrame, genes: dict[str, float]) -> pd.Series:
    names = [g for g in genes if g in grid]
    d = sum((grid[n] - genes[n]) ** 2 for n in names)
    return grid.loc[d.idxmin()]


def verification_table(grid: pd.DataFrame, seeds: pd.DataFrame, strategy: str) -> pd.DataFrame:
    """GA best per seed against the grid's best: objective gap (%) and parameter gap.

    Returns
    -------
    pandas.DataFrame
        One row per seed (and a first row ``seed = "grid"``): genes,
        ``pwr_heat_pump_avg_watts``, ``objective_gap_percent`` = 100 (J_GA − J_grid) / J_grid
        (negative: the GA found a point between grid nodes that beats them),
        and ``<gene>_gap`` = GA − grid.
    """
    names = GENE_NAMES[strategy]
    best = grid.loc[grid["pwr_heat_pump_avg_watts"].idxmin()]
    j_grid = float(best["pwr_heat_pump_avg_watts"])
    rows = [{"seed": "grid", **{n: float(best[n]) for n in names}, "pwr_heat_pump_avg_watts": j_grid,
             "objective_gap_percent": 0.0, **{f"{n}_gap": 0.0 for n in names}}]
    for _, r in seeds.iterrows():
        j = float(r["pwr_heat_pump_best_watts"])
        rows.append({"seed": str(int(r["seed"])), **{n: float(r[n]) for n in names}, "pwr_heat_pump_avg_watts": j,
                     "objective_gap_percent": 100.0 * (j - j_grid) / j_grid,
                     **{f"{n}_gap": float(r[n]) - float(best[n]) for n in names}})
    return pd.DataFrame(rows)


def paper_point_on_grid(grid: pd.DataFrame, strategy: str) -> dict[str, float]:
    """J at the grid node nearest the paper's −5 °C optimum (63.2 / 11.4 °C, 402.6 W) and its gap to the best (%)."""
    genes = ({"temp_whr_on_celsius": paper.value("temp_whr_on_s1_celsius"),
              "temp_whr_off_celsius": paper.value("temp_whr_off_s1_celsius")} if strategy == "S1"
             else {"q_whr_watts": paper.value("q_whr_s2_watts")})
    node = _nearest_on_grid(grid, genes)
    best = float(grid["pwr_heat_pump_avg_watts"].min())
    j = float(node["pwr_heat_pump_avg_watts"])
    return {**{f"{k}_paper": v for k, v in genes.items()}, **{k: float(node[k]) for k in genes},
            "pwr_heat_pump_avg_watts": j, "objective_gap_percent": 100.0 * (j - best) / best,
            "savings_heat_pump_percent": float(node["savings_heat_pump_percent"])}


def write_verification(step_kelvin: float = 0.5, step_watts: float = 5.0, seeds: Sequence[int] = range(5),
                       config: GAConfig = GAConfig(), *, backend: str = "processes", workers: int | None = 2,
                       progress: bool = False, data_dir: Path | None = None) -> dict[str, Path]:
    """Compute and store part 1 (grids, GA seeds, GA paths) under ``data_dir`` (default: the user folder).

    Returns the files written.
    """
    t_amb = paper.value("temp_amb_winter_celsius")
    data_dir = user_data_dir() if data_dir is None else Path(data_dir)
    g1 = s1_grid(t_amb, step_kelvin, backend=backend, workers=workers, progress=progress)
    g2 = s2_scan(t_amb, step_watts, backend=backend, workers=workers, progress=progress)
    seed_rows, path_rows = [], []
    for strategy in STRATEGIES:
        rows, paths = ga_seeds(strategy, seeds, t_amb, config, backend=backend, workers=workers)
        seed_rows.append(rows)
        path_rows.append(paths)
    files = {"s1": data_dir / GRID_S1_FILE.name, "s2": data_dir / GRID_S2_FILE.name,
             "seeds": data_dir / GA_SEEDS_FILE.name, "path": data_dir / GA_PATH_FILE.name}
    texts: dict[Path, str | bytes] = {}
    for df, key in ((g1, "s1"), (g2, "s2")):
        s0 = pd.DataFrame([{"pwr_heat_pump_s0_watts": df.attrs["pwr_heat_pump_s0_watts"],
                            "range_s0_miles": df.attrs["range_s0_miles"]}])
        out = df.assign(pwr_heat_pump_s0_watts=s0.iloc[0, 0], range_s0_miles=s0.iloc[0, 1])
        text = out.to_csv(index=False, float_format="%.6g")
        texts[files[key]] = gzip.compress(text.encode("utf-8"), mtime=0) if files[key].suffix == ".gz" else text
    texts[files["seeds"]] = pd.concat(seed_rows, ignore_index=True).to_csv(index=False, float_format="%.6g")
    path = pd.concat(path_rows, ignore_index=True)
    path = path.drop_duplicates(["strategy", "seed", "generation", "temp_whr_on_celsius", "temp_whr_off_celsius",
                                 "q_whr_watts"] if "q_whr_watts" in path else None)
    texts[files["path"]] = path.to_csv(index=False, float_format="%.6g")
    replace_files(texts)  # the four files together, each replaced whole
    return files


def load_grid(strategy: str, data_dir: Path = DATA_DIR) -> pd.DataFrame:
    """A stored grid (``attrs`` restored: ``pwr_heat_pump_s0_watts``, ``range_s0_miles``)."""
    f = Path(data_dir) / (GRID_S1_FILE.name if strategy == "S1" else GRID_S2_FILE.name)
    df = pd.read_csv(f)
    df.attrs["pwr_heat_pump_s0_watts"] = float(df.pop("pwr_heat_pump_s0_watts").iloc[0])
    df.attrs["range_s0_miles"] = float(df.pop("range_s0_miles").iloc[0])
    return df


# 2. The campaign ---------------------------------------------------------------------
_CELL_KEYS = ("strategy", "temp_amb_celsius", "cycle", "trip")


def campaign_cells(ambients: Iterable[float] = MAP_AMBIENTS_CELSIUS, cycles: Iterable[str] = MAP_CYCLES,
                   trips: Iterable[str] = MAP_TRIPS, strategies: Iterable[str] = STRATEGIES) -> list[tuple]:
    """Every (strategy, ambient, cycle, trip) cell of a campaign, in a fixed order."""
    return [(s, float(t), c, trip) for t in ambients for c in cycles for trip in trips for s in strategies]


def _comfort(summary: dict, prefix: str) -> dict[str, float]:
    return {f"time_cabin_outside_band_{prefix}_seconds": float(summary.get("time_cabin_outside_band_seconds") or 0.0),
            f"unmet_cabin_{prefix}_kelvin_hours": float(summary.get("unmet_cabin_kelvin_hours") or 0.0),
            f"energy_backup_heater_{prefix}_joules": float(summary.get("energy_backup_heater_joules") or 0.0)}


def campaign_cell(cell: tuple, config: GAConfig = GAConfig(), objective: str = MAP_OBJECTIVE) -> dict[str, Any]:
    """Optimise one cell serially (a Dask task): its row of the map."""
    strategy, t_amb, cycle, trip = cell
    repeats, evaluate, scored = trip_scenario(trip, cycle)
    feats = cycle_features(cycle)
    t0 = time.perf_counter()
    res = optimize_whr(strategy, t_amb, config, objective=objective, backend="serial", progress=False, cycle=cycle,
                       repeats=repeats, evaluate=evaluate or summary_of)
    row = dict(zip(_CELL_KEYS, cell))
    row.update(repeats=repeats, trip_duration_seconds=scored, start="warm" if trip == "warm" else "cold",
               speed_mean_meters_per_second=feats["speed_mean_meters_per_second"],
               lap_duration_seconds=feats["lap_duration_seconds"], seed=config.seed,
               population=config.population, generations=config.generations, objective=objective,
               objective_s0_watts=res.baseline_objective_watts, objective_best_watts=res.best_objective_watts)
    r = res.row()
    r.pop("strategy")
    r.pop("temp_amb_celsius")
    r.pop("wall_time_seconds")
    row.update(r)
    row.update(_comfort(res.baseline_summary, "s0"))
    row.update(_comfort(res.best_summary, "best"))
    start = res.baseline_summary.get("temp_start_celsius")
    for k in ("cabin", "battery", "motor"):
        row[f"temp_{k}_start_celsius"] = float(start[k]) if start else float(t_amb)
    row["wall_time_seconds"] = time.perf_counter() - t0
    return row


def ambient_key(temp_amb_celsius: Any) -> float:
    """An ambient as the campaign file stores it (six significant digits, ``-0`` as ``0``): ``-5`` and ``-5.0`` agree."""
    return float(f"{float(temp_amb_celsius):.6g}") + 0.0


def _cell_key(cell: Sequence) -> tuple:
    strategy, t_amb, cycle, trip = cell
    return (str(strategy), ambient_key(t_amb), str(cycle), str(trip))


def _row_key(row: dict) -> tuple:
    return _cell_key([row[k] for k in _CELL_KEYS])


def unique_cells(cells: Iterable[Sequence], what: str = "cells") -> list[tuple]:
    """``cells`` as tuples, or :class:`ParameterError` naming the first cell given twice (ambients normalised)."""
    out, seen = [], {}
    for c in cells:
        c = tuple(c)
        if len(c) != len(_CELL_KEYS):
            raise ParameterError(f"{what}: expected (strategy, ambient, cycle, trip), got {c!r}")
        k = _cell_key(c)
        if k in seen:
            raise ParameterError(f"{what}: {k[0]} {k[1]:g} °C {k[2]} {k[3]} is given twice "
                                 f"(ambients {seen[k]!r} and {c[1]!r})")
        seen[k] = c[1]
        out.append(c)
    return out


#: Flag of each design quantity a campaign file holds (a resume with another value is refused).
_DESIGN_FLAGS = {"objective": "--objective", "seed": "--seed", "population": "--population",
                 "generations": "--generations"}


def design_file(path: str | os.PathLike) -> Path:
    """The design of a campaign file (``<name>.campaign.json`` beside it: objective, seed, budget, versions)."""
    path = Path(path)
    return path.with_name(path.stem + ".campaign.json")


def _check_design(log, config: GAConfig, objective: str) -> dict:
    """Refuse a resume with another objective, seed or budget than the file's; the design to store."""
    wanted = {"objective": objective, "seed": int(config.seed), "population": int(config.population),
              "generations": int(config.generations)}
    meta_file = design_file(log.path)
    stored = read_json(meta_file, "campaign design")
    if stored is not None and not isinstance(stored, dict):
        raise ParameterError(f"{meta_file}: the campaign design is not a JSON object")
    from_rows = {k: sorted({r[k] for r in log.rows}) for k in wanted if log.rows and k in log.header}
    check_design(log.path, from_rows, wanted, _DESIGN_FLAGS)
    if log.rows:  # a design left beside a removed or emptied file binds nothing
        check_design(meta_file, stored or {}, wanted, _DESIGN_FLAGS)
    if log.rows and stored is not None and "versions" in stored:
        versions = stored["versions"]
    else:  # a new campaign, or rows made before their design was recorded
        versions = "not recorded" if log.rows else package_versions()
    return {**wanted, "versions": versions}


def read_campaign(path: str | os.PathLike, *, finished: bool = False) -> pd.DataFrame:
    """The complete rows of a campaign file (an incomplete last row, e.g. of a running campaign, left out).

    ``finished``: refuse (one line, :class:`ParameterError`) while a campaign writes the file, so a
    rule is never fitted on a campaign still running (the lock is taken while the file is read; in a
    folder where no lock can be created, no campaign can write either).
    """
    if finished:
        try:
            with CampaignLock(path):
                return read_campaign(path)
        except ParameterError as exc:
            if "another campaign" in str(exc) or os.access(Path(path).parent, os.W_OK):
                raise
    header, lines, _, _ = read_rows(path, _row_key)
    if not header:
        return pd.DataFrame(columns=list(_CELL_KEYS))
    return pd.read_csv(io.BytesIO(header + b"".join(lines)))


def _run_cells(log, todo: list, n_cells: int, config: GAConfig, objective: str,
               scheduler_address: str | None, workers: int | None, progress: bool) -> None:
    ex = Executor("dask", workers, scheduler_address)

    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=n_cells, initial=n_cells - len(todo), desc="WHR map", unit="cell")
    try:
        client = ex._dask_client()
        futures = [client.submit(campaign_cell, c, config, objective, pure=False) for c in todo]
        for fut in ex.completed(futures):
            row = fut.result()
            log.append(row)
            if bar is not None:
                bar.set_postfix_str(f"{row['strategy']} {row['temp_amb_celsius']:g} C {row['cycle']} {row['trip']}")
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
        ex.close()


def run_campaign(path: str | os.PathLike | None = None, cells: Sequence[tuple] | None = None,
                 config: GAConfig = GAConfig(), *, objective: str = MAP_OBJECTIVE,
                 scheduler_address: str | None = None, workers: int | None = 2,
                 progress: bool = True) -> pd.DataFrame:
    """Run the GA in every cell not yet in ``path``, one Dask task per cell, appending rows as cells finish.

    The file is a campaign log (:class:`evtms.core.campaign.CampaignLog`): this call holds
    ``<path>.lock`` throughout (also with nothing to compute), discards an incomplete last row left by
    a killed run, appends each row whole, and replaces the file whole when it sorts it.  The design
    (objective, seed, GA budget, versions) is stored in :func:`design_file`.

    Parameters
    ----------
    path : path, optional
        CSV of the map (default: ``whr_map.csv`` in the user folder); rows already there are kept and
        their cells skipped (an interrupted campaign resumes).  Sorted by cell at the end.
    cells : sequence of (strategy, ambient, cycle, trip), optional
        Default :func:`campaign_cells` (2 × 7 × 3 × 4 = 168 GAs); no cell twice (:func:`unique_cells`).
    config : GAConfig
        Budget (default: the paper's 50 × 40).
    objective : str
        GA objective (:data:`evtms.studies.optimize.OBJECTIVES`); default :data:`MAP_OBJECTIVE`.
    scheduler_address : str, optional
        A running ``dask.distributed`` scheduler; ``None`` starts a ``LocalCluster`` of ``workers``.
    progress : bool
        tqdm bar over the cells.

    Returns
    -------
    pandas.DataFrame
        The whole map (old and new rows), ``attrs["wall_time_seconds"]`` of this call.

    Raises
    ------
    evtms.ParameterError
        A cell given twice, another live campaign holds ``<path>.lock``, or ``path`` holds a campaign
        with another objective, seed or GA budget.
    """
    path = user_data_dir() / MAP_FILE.name if path is None else Path(path)
    cells = unique_cells(campaign_cells() if cells is None else cells)
    if objective not in OBJECTIVES:
        raise ParameterError(f"objective: unknown {objective!r}; allowed: {', '.join(OBJECTIVES)}")
    t0 = time.perf_counter()
    path.parent.mkdir(parents=True, exist_ok=True)
    with CampaignLog(path, _row_key) as log:
        design = _check_design(log, config, objective)
        todo = [c for c in cells if _cell_key(c) not in log.keys]
        if todo or log.rows:
            meta_file = design_file(path)
            if read_json(meta_file, "campaign design") != design:
                replace_text(meta_file, json.dumps(design, indent=1, sort_keys=True) + "\n")
        if todo:
            _run_cells(log, todo, len(cells), config, objective, scheduler_address, workers, progress)
        ambients = sorted({ambient_key(r["temp_amb_celsius"]) for r in log.rows})
        order = {_cell_key(c): i for i, c in enumerate(campaign_cells(ambients, MAP_CYCLES, MAP_TRIPS))}
        log.reorder(lambda r: (order.get(_row_key(r), 10**9), ambient_key(r["temp_amb_celsius"]), r["cycle"],
                               r["trip"], r["strategy"]))
        text = log.text()
    df = pd.read_csv(io.StringIO(text)) if text else pd.DataFrame(columns=list(_CELL_KEYS))
    df.attrs["wall_time_seconds"] = time.perf_counter() - t0
    return df


# 3. The rule ---------------------------------------------------------------------------
def fit_rule(map_df: pd.DataFrame, form: str = "linear") -> dict[str, Any]:
    """Least-squares rule per gene from the cold-start cells of the map.

    ``linear``: θ = c0 + c1 T_amb + c2 v_mean + c3 ln(t_trip); ``quadratic`` adds
    c4 T_amb² + c5 T_amb ln(t_trip) (:data:`RULE_FORMS`).

    Returns
    -------
    dict
        ``form``, ``features`` (after the intercept), ``coefficients``: gene → list;
        ``cycles``: cycle → lap duration (s) and mean speed (m/s);
        ``cells``: number of cells fitted per strategy; the fitted ambient range.
    """
    cold = map_df[map_df["start"] == "cold"]
    coef: dict[str, list[float]] = {}
    cells: dict[str, int] = {}
    for strategy in STRATEGIES:
        sub = cold[cold["strategy"] == strategy]
        if sub.empty:
            continue
        X = rule_design(sub["temp_amb_celsius"], sub["speed_mean_meters_per_second"], sub["trip_duration_seconds"], form)
        for g in GENE_NAMES[strategy]:
            c, *_ = np.linalg.lstsq(X, sub[g].to_numpy(dtype=float), rcond=None)
            coef[g] = [float(x) for x in c]
        cells[strategy] = int(len(sub))
    cyc = (cold.groupby("cycle")[["lap_duration_seconds", "speed_mean_meters_per_second"]].first()
           .to_dict(orient="index"))
    trips = cold.groupby("cycle")["trip_duration_seconds"]
    return {"form": form, "features": list(RULE_FORMS[form]), "coefficients": coef, "cells": cells,
            "cycles": {k: {kk: float(vv) for kk, vv in v.items()} for k, v in cyc.items()},
            "temp_amb_range_celsius": [float(cold["temp_amb_celsius"].min()), float(cold["temp_amb_celsius"].max())],
            "trip_duration_range_seconds": {k: [float(v.min()), float(v.max())] for k, v in trips},
            "grid": {"temp_amb_celsius": sorted(float(t) for t in set(cold["temp_amb_celsius"])),
                     "trip_duration_seconds": {k: sorted(float(d) for d in set(v)) for k, v in trips}},
            "objective": str(cold["objective"].iloc[0]) if "objective" in cold else "pwr_heat_pump_avg_watts"}


#: Rules of :func:`evaluate_rules` whose saving decides the fallback cells: the rule left out and the rule fitted on all.
FALLBACK_RULES = ("rule_loo", "rule")


def fallback_cells(evaluation: pd.DataFrame, lap_seconds: dict[str, float], rules: Sequence[str] = FALLBACK_RULES,
                   threshold_percent: float = 0.0) -> dict[str, list[dict[str, Any]]]:
    """The cells where the rule does worse than S0 (saving below ``threshold_percent`` for any of ``rules``).

    Stored in the rule file (``fallback``) by :func:`write_rule`; a drive next to one of them runs S0
    (:func:`evtms.model.whr.fallback_cell`).  ``lap_seconds``: cycle → lap duration (s), as in the rule's
    ``cycles``.

    Returns
    -------
    dict
        strategy → list of ``{"cycle", "temp_amb_celsius", "trip", "trip_duration_seconds",
        "savings_heat_pump_percent"}`` (the lowest saving of ``rules`` in the cell), in cell order.
    """
    ev = evaluation[evaluation["rule"].isin(list(rules))]
    worst = ev.groupby(["strategy", "cycle", "temp_amb_celsius", "trip"], sort=False)["savings_heat_pump_percent"].min()
    out: dict[str, list[dict[str, Any]]] = {s: [] for s in STRATEGIES}
    for (strategy, cycle, t, trip), saving in worst.items():
        if saving < threshold_percent:
            laps = int(trip[len("cold"):])
            out[strategy].append({"cycle": cycle, "temp_amb_celsius": float(t), "trip": trip,
                                  "trip_duration_seconds": laps * float(lap_seconds[cycle]),
                                  "savings_heat_pump_percent": round(float(saving), 4)})
    return out


def _simple_rules(row, fixed: dict[str, dict[str, float]]) -> dict[str, dict[str, float]]:
    t = float(row.temp_amb_celsius)
    s = row.strategy
    out = {"fixed_minus5": fixed[s]}
    if s == "S1":
        out["always_on"] = {"temp_whr_on_celsius": t + HYSTERESIS_MIN_KELVIN, "temp_whr_off_celsius": t}
        out["paper"] = {"temp_whr_on_celsius": paper.value("temp_whr_on_s1_celsius"),
                        "temp_whr_off_celsius": paper.value("temp_whr_off_s1_celsius")}
    else:
        out["always_on"] = {"q_whr_watts": gene_bounds("S2", t)[0][1]}
        out["paper"] = {"q_whr_watts": paper.value("q_whr_s2_watts")}
    return {k: dict(zip(GENE_NAMES[s], project(s, [v[g] for g in GENE_NAMES[s]], t))) for k, v in out.items()}


def evaluate_rules(map_df: pd.DataFrame, form: str = "linear", *, backend: str = "processes",
                   workers: int | None = 2, progress: bool = False) -> pd.DataFrame:
    """Energy penalty of deployable rules in every cold-start cell of the map.

    Rules: ``rule_loo`` (:func:`fit_rule` of ``form`` refitted without the cell's
    condition — ambient × cycle × trip — and applied to it), ``rule`` (fitted on all
    cells), ``rule_<other form>_loo`` (the other forms, left out the same way), ``fixed_minus5`` (the cell optimum at −5 °C, WLTC, 2 laps, for every
    cell), ``always_on`` (S1: T_on = T_amb + ΔT_min, T_off = T_amb, recovery from
    the first heat; S2: the largest Q_whr) and ``paper`` (63.2 / 11.4 °C, 402.6 W).

    Returns
    -------
    pandas.DataFrame
        One row per cell and rule: the genes, ``pwr_heat_pump_avg_watts``,
        ``penalty_heat_pump_watts`` = J(rule) − J(cell optimum),
        ``penalty_heat_pump_percent`` (of the optimum), ``penalty_heat_pump_watt_hours``
        over the trip and ``savings_heat_pump_percent`` versus S0 simulated with the current
        model (not the map's stored S0, which may predate it).
    """
    cold = map_df[map_df["start"] == "cold"].reset_index(drop=True)
    full = fit_rule(cold, form)
    t_ref = paper.value("temp_amb_winter_celsius")
    fixed = {}
    for s in STRATEGIES:
        ref = cold[(cold.strategy == s) & (cold.temp_amb_celsius == t_ref) & (cold.cycle == "wltc3b")
                   & (cold.repeats == 2)]
        fixed[s] = {g: float(ref.iloc[0][g]) for g in GENE_NAMES[s]}
    cases = []
    for row in cold.itertuples():
        cond = (cold.temp_amb_celsius == row.temp_amb_celsius) & (cold.cycle == row.cycle) & (cold.trip == row.trip)
        feats = (row.temp_amb_celsius, row.speed_mean_meters_per_second, row.trip_duration_seconds)
        rules = {"rule_loo": predict(fit_rule(cold[~cond], form), row.strategy, *feats),
                 "rule": predict(full, row.strategy, *feats)}
        for other in RULE_FORMS:
            if other != form:
                rules[f"rule_{other}_loo"] = predict(fit_rule(cold[~cond], other), row.strategy, *feats)
        rules.update(_simple_rules(row, fixed))
        for name, genes in rules.items():
            cases.append((row, name, genes))
    items = [(winter_scenario(r.strategy, [g[n] for n in GENE_NAMES[r.strategy]], r.temp_amb_celsius, r.cycle, r.repeats),
              None) for r, _, g in cases]
    s0_keys = sorted({(float(r.temp_amb_celsius), r.cycle, int(r.repeats)) for r in cold.itertuples()})
    items += [(winter_scenario("S0", (), t, c, n), None) for t, c, n in s0_keys]
    results = map_parallel(grid_row, items, backend=backend, workers=workers, progress=progress,
                           description="rules")
    s0_now = {k: res["pwr_heat_pump_avg_watts"] for k, res in zip(s0_keys, results[len(cases):])}
    results = results[:len(cases)]
    rows = []
    objective = OBJECTIVES[str(cold["objective"].iloc[0]) if "objective" in cold else "pwr_heat_pump_avg_watts"]
    for (r, name, genes), res in zip(cases, results):
        j = res["pwr_heat_pump_avg_watts"]
        pen = j - r.pwr_heat_pump_best_watts
        j_obj = objective({**res, "pwr_tms_avg_watts": {"total": res["pwr_tms_avg_watts.total"],
                                                        "backup_heater": res["pwr_tms_avg_watts.backup_heater"]}})
        j_obj_best = getattr(r, "objective_best_watts", r.pwr_heat_pump_best_watts)
        rows.append({"strategy": r.strategy, "temp_amb_celsius": r.temp_amb_celsius, "cycle": r.cycle,
                     "trip": r.trip, "rule": name,
                     **{g: genes.get(g, np.nan) for g in ("temp_whr_on_celsius", "temp_whr_off_celsius",
                                                          "q_whr_watts")},
                     "pwr_heat_pump_avg_watts": j, "pwr_heat_pump_best_watts": r.pwr_heat_pump_best_watts,
                     "penalty_heat_pump_watts": pen,
                     "penalty_heat_pump_percent": 100.0 * pen / r.pwr_heat_pump_best_watts,
                     "penalty_heat_pump_watt_hours": pen * r.trip_duration_seconds / 3600.0,
                     "savings_heat_pump_percent": 100.0 * (1.0 - j / s0_now[(float(r.temp_amb_celsius), r.cycle,
                                                                             int(r.repeats))]),
                     "savings_best_heat_pump_percent": r.savings_heat_pump_percent,
                     "penalty_objective_watts": j_obj - j_obj_best,
                     "penalty_objective_percent": 100.0 * (j_obj - j_obj_best) / j_obj_best,
                     "unmet_cabin_kelvin_hours": res["unmet_cabin_kelvin_hours"],
                     "unmet_cabin_extra_kelvin_hours": res["unmet_cabin_kelvin_hours"]
                     - getattr(r, "unmet_cabin_best_kelvin_hours", 0.0),
                     "time_cabin_outside_band_seconds": res["time_cabin_outside_band_seconds"]})
    return pd.DataFrame(rows)


def rule_summary(evaluation: pd.DataFrame) -> pd.DataFrame:
    """Mean and worst energy penalty per strategy and rule (W, %, Wh per trip), and the mean savings kept."""
    g = evaluation.groupby(["strategy", "rule"])
    out = pd.DataFrame({
        "penalty_mean_watts": g["penalty_heat_pump_watts"].mean(),
        "penalty_max_watts": g["penalty_heat_pump_watts"].max(),
        "penalty_mean_percent": g["penalty_heat_pump_percent"].mean(),
        "penalty_max_percent": g["penalty_heat_pump_percent"].max(),
        "penalty_total_watt_hours": g["penalty_heat_pump_watt_hours"].sum(),
        "savings_mean_heat_pump_percent": g["savings_heat_pump_percent"].mean(),
        "savings_best_mean_heat_pump_percent": g["savings_best_heat_pump_percent"].mean(),
        "penalty_objective_mean_percent": g["penalty_objective_percent"].mean(),
        "unmet_cabin_extra_max_kelvin_hours": g["unmet_cabin_extra_kelvin_hours"].max(),
    })
    return out.reset_index()


#: Form of the shipped rule: on the stored map the linear form loses less heat-pump energy left out
#: (summed over the cells, and in the worst cell) than the quadratic one, whose mean percentage is lower (notebook 07).
RULE_FORM = "linear"


def check_rule_inputs(map_df: pd.DataFrame, source: str = "the campaign") -> None:
    """Refuse (one line) a map the rule cannot be fitted and evaluated on, before anything runs or is written.

    The map needs the cell columns, cold-start cells of S1 and S2 at the paper's −5 °C on WLTC 3b with
    2 laps (the reference of the ``fixed_minus5`` rule), and one objective, seed and GA budget.
    """
    need = {*_CELL_KEYS, "start", "repeats", "speed_mean_meters_per_second", "trip_duration_seconds",
            "lap_duration_seconds", "pwr_heat_pump_best_watts", "savings_heat_pump_percent", "population",
            "generations", *(g for s in STRATEGIES for g in GENE_NAMES[s])}
    missing = sorted(need - set(map_df.columns))
    if missing:
        raise ParameterError(f"--part rule: {source} lacks the column(s) {', '.join(missing)}")
    for name in ("objective", "seed", "population", "generations"):
        if name in map_df and map_df[name].nunique(dropna=False) > 1:
            raise ParameterError(f"--part rule: {source} mixes {name} "
                                 f"{', '.join(str(v) for v in sorted(set(map_df[name].astype(str))))}; "
                                 f"fit on one campaign")
    cold = map_df[map_df["start"] == "cold"]
    t_ref = paper.value("temp_amb_winter_celsius")
    for s in STRATEGIES:
        ref = cold[(cold.strategy == s) & (cold.temp_amb_celsius == t_ref) & (cold.cycle == "wltc3b")
                   & (cold.repeats == 2)]
        if ref.empty:
            raise ParameterError(f"--part rule: {source} has no {s} cell at {t_ref:g} °C on wltc3b with 2 laps "
                                 f"(the reference of the fixed rule); run --part campaign with {t_ref:g} in --ambients")
        if not np.all(np.isfinite(ref[list(GENE_NAMES[s])].to_numpy(dtype=float))):
            raise ParameterError(f"--part rule: {source}: the {s} cell at {t_ref:g} °C on wltc3b has no optimum")


def write_rule(map_df: pd.DataFrame, form: str = RULE_FORM, *, backend: str = "processes", workers: int | None = 2,
               progress: bool = False, data_dir: Path | None = None,
               rule_file: Path | None = None) -> tuple[dict, pd.DataFrame]:
    """Fit the rule of ``form`` on the map's cold-start cells, evaluate it, the other forms and the simple rules, store.

    The rule file carries the cells where the rule did worse than S0 (:func:`fallback_cells` of the
    evaluation), so a re-fit regenerates the places where ``auto`` falls back to S0.

    The evaluation goes to ``data_dir`` (default: the user folder), the rule to ``rule_file`` (default:
    ``data_dir/whr_rule.json``; in a checkout, ``evtms/data/whr_rule.json`` is the rule the package reads).
    The map is checked first (:func:`check_rule_inputs`); both files are written only once the
    evaluation has finished, and renamed into place together (:func:`evtms.core.campaign.replace_files`),
    so an interrupted or failed run leaves the old rule beside its own evaluation.  The rule stores the
    SHA-256 of its evaluation table, which is renamed first: a process killed between the two renames
    leaves a pair that :func:`load_stored` refuses (:func:`evtms.model.whr.check_rule_evaluation`).
    """
    check_rule_inputs(map_df)
    rule = fit_rule(map_df, form)
    rule["campaign"] = {"population": int(map_df["population"].iloc[0]),
                        "generations": int(map_df["generations"].iloc[0])}
    data_dir = user_data_dir() if data_dir is None else Path(data_dir)
    rule_file = data_dir / RULE_FILE_NAME if rule_file is None else Path(rule_file)
    ev = evaluate_rules(map_df, form, backend=backend, workers=workers, progress=progress)
    rule["fallback"] = fallback_cells(ev, {c: v["lap_duration_seconds"] for c, v in rule["cycles"].items()})
    rule["fallback_rules"] = list(FALLBACK_RULES)
    table = ev.to_csv(index=False, float_format="%.6g").encode("utf-8")
    rule["evaluation_sha256"] = hashlib.sha256(table).hexdigest()  # the pair is versioned: the table first
    replace_files({data_dir / RULE_EVALUATION_FILE.name: table,
                   rule_file: json.dumps(rule, indent=2, sort_keys=True) + "\n"})
    return rule, ev


# 4. Tables of the stored results (notebook 07) -----------------------------------------------------
#: The same campaign as :data:`MAP_FILE` with the paper's objective alone (no comfort penalty).
HEAT_PUMP_OBJECTIVE_FILE = DATA_DIR / "whr_map_heat_pump_objective.csv"
#: Trips in the order of their length, the long drives (``cold8``) before the warm trips.
TRIP_ORDER = ("cold1", "cold2", "cold4", "cold8", "warm")


@dataclasses.dataclass(frozen=True)
class StoredResults:
    """Every stored result of the WHR map (:func:`load_stored`).

    Attributes
    ----------
    grids : dict
        ``"S1"``, ``"S2"`` → :func:`load_grid`.
    seeds, ga_path : pandas.DataFrame
        The GA at the paper's budget for several seeds at −5 °C, and the genes it simulated.
    campaign, heat_pump_objective, long_drives : pandas.DataFrame
        The map (comfort-penalised objective), the same campaign with the
        paper's objective alone, and the 8 × WLTC cold-start drives.
    rule : dict
        The rule the package ships and reads (:func:`evtms.model.whr.load_rule`).
    evaluation : pandas.DataFrame
        The rules' penalties in every cold-start cell (:func:`evaluate_rules`).
    """

    grids: dict
    seeds: pd.DataFrame
    ga_path: pd.DataFrame
    campaign: pd.DataFrame
    heat_pump_objective: pd.DataFrame
    long_drives: pd.DataFrame
    rule: dict
    evaluation: pd.DataFrame


def load_stored(data_dir: Path = DATA_DIR) -> StoredResults:
    """Read every stored result of the WHR map from ``data_dir`` (what ``evtms map`` writes).

    The rule is ``data_dir``'s own ``whr_rule.json`` when there is one, else the package's; it must be the
    rule of the evaluation table beside it (:func:`evtms.model.whr.check_rule_evaluation`).
    """
    data_dir = Path(data_dir)
    rule_path = data_dir / RULE_FILE_NAME if (data_dir / RULE_FILE_NAME).is_file() else RULE_FILE
    rule = load_rule(rule_path)
    evaluation_path = data_dir / RULE_EVALUATION_FILE.name
    table = evaluation_path.read_bytes()
    check_rule_evaluation(rule, table, rule_path, evaluation_path)
    return StoredResults(
        grids={s: load_grid(s, data_dir) for s in STRATEGIES},
        seeds=pd.read_csv(data_dir / GA_SEEDS_FILE.name),
        ga_path=pd.read_csv(data_dir / GA_PATH_FILE.name),
        campaign=pd.read_csv(data_dir / MAP_FILE.name),
        heat_pump_objective=pd.read_csv(data_dir / HEAT_PUMP_OBJECTIVE_FILE.name),
        long_drives=pd.read_csv(data_dir / LONG_DRIVES_FILE.name),
        rule=rule,
        evaluation=pd.read_csv(io.BytesIO(table)))


def _budget(df: pd.DataFrame) -> tuple[int, int]:
    """(population, generations) stored with GA rows, else the paper's budget."""
    default = GAConfig()
    return (int(df["population"].iloc[0]) if "population" in df else default.population,
            int(df["generations"].iloc[0]) if "generations" in df else default.generations)


def stored_overview(st: StoredResults) -> pd.DataFrame:
    """Size of each stored result: grid points, seeds, campaign cells and their GA budget (one column ``value``)."""
    pop, gen = _budget(st.campaign)
    rows = {"S1 grid points": len(st.grids["S1"]), "S2 scan points": len(st.grids["S2"]),
            "GA seeds per strategy": int(st.seeds["seed"].nunique()), "campaign cells": len(st.campaign),
            "campaign GA budget": f"{pop} × {gen}", "long-drive cells": len(st.long_drives),
            "rule evaluations": len(st.evaluation)}
    return pd.Series(rows, name="value").to_frame()


def grid_step(grid: pd.DataFrame, column: str) -> float:
    """The smallest positive spacing of ``column`` in a grid (K or W)."""
    d = grid[column].diff().abs()
    return float(d[d > 0].min())


def verification_summary(st: StoredResults, tolerance_percent: float = 0.5) -> pd.DataFrame:
    """The GA against exhaustive search at −5 °C, and the paper's optimum on the same grids.

    Returns
    -------
    pandas.DataFrame
        Indexed by quantity, one column per strategy: grid size and step,
        the grid's best genes, J and saving against S0, the GA budget and
        seeds, the largest objective and gene gap of the GA seeds to the grid's
        best, the near-optimal band (points within ``tolerance_percent`` of the
        best and their gene range), the paper's optimum, the grid node
        nearest it, its J gap and saving, and the largest time any grid point
        leaves the cabin outside its comfort band.
    """
    out = {}
    pop, gen = _budget(st.seeds)
    for s in STRATEGIES:
        grid, seeds = st.grids[s], st.seeds[st.seeds["strategy"] == s]
        table = verification_table(grid, seeds, s)
        band = near_optimal_band(grid, tolerance_percent)
        paper_node = paper_point_on_grid(grid, s)
        ga = table.iloc[1:]
        col = {"grid points": len(grid), "GA population": pop, "GA generations": gen, "seeds": len(ga),
               "J of S0 [W]": grid.attrs["pwr_heat_pump_s0_watts"],
               "J grid best [W]": float(table["pwr_heat_pump_avg_watts"].iloc[0]),
               "saving grid best [%]": float(grid["savings_heat_pump_percent"].max()),
               "largest |GA gap| [%]": float(ga["objective_gap_percent"].abs().max()),
               f"points within {tolerance_percent:g} %": band["points_near_optimal"]}
        for g in GENE_NAMES[s]:
            col[f"{g} step"] = grid_step(grid, g)
            col[f"{g} grid best"] = float(table[g].iloc[0])
            col[f"{g} GA, lowest seed"] = float(ga[g].min())
            col[f"{g} GA, highest seed"] = float(ga[g].max())
            col[f"{g} near-optimal low"] = band[f"{g}_min"]
            col[f"{g} near-optimal high"] = band[f"{g}_max"]
            col[f"{g} paper"] = paper_node[f"{g}_paper"]
            col[f"{g} grid node nearest paper"] = paper_node[g]
        col["J gap at paper's optimum [%]"] = paper_node["objective_gap_percent"]
        col["saving at paper's optimum [%]"] = paper_node["savings_heat_pump_percent"]
        col["largest time outside comfort band [s]"] = float(grid["time_cabin_outside_band_seconds"].max())
        out[s] = col
    order = list(dict.fromkeys(k for s in STRATEGIES for k in out[s] if k.split(" ")[0] in
                               {g for names in GENE_NAMES.values() for g in names}))
    rest = [k for k in out[STRATEGIES[0]] if k not in order]
    tail = rest.index("J gap at paper's optimum [%]")
    return pd.DataFrame(out, dtype=float).reindex(rest[:tail] + order + rest[tail:])


def ga_rerun(st: StoredResults, strategy: str = "S1", seed: int = 0) -> pd.DataFrame:
    """Run the stored GA of ``strategy`` and ``seed`` at −5 °C again and compare with the stored result.

    Returns
    -------
    pandas.DataFrame
        Indexed by quantity (objective and genes): ``stored``, ``again`` and
        ``same`` (to 1e-5 relative).
    """
    stored = st.seeds[(st.seeds["strategy"] == strategy) & (st.seeds["seed"] == seed)].iloc[0]
    pop, gen = _budget(st.seeds)
    again = optimize_whr(strategy, paper.value("temp_amb_winter_celsius"),
                         GAConfig(population=pop, generations=gen, seed=seed), progress=False)
    names = ["pwr_heat_pump_best_watts", *GENE_NAMES[strategy]]
    out = pd.DataFrame({"stored": [float(stored[k]) for k in names],
                        "again": [again.best_objective_watts, *(float(again.best_genes[g]) for g in names[1:])]},
                       index=names)
    out["same"] = np.isclose(out["stored"], out["again"], rtol=1e-5)
    return out


def savings_table(campaign: pd.DataFrame, cycle: str = "wltc3b",
                  value: str = "savings_heat_pump_percent") -> pd.DataFrame:
    """``value`` at each cell's optimum on ``cycle``: rows (strategy, trip), columns the ambients."""
    return campaign[campaign["cycle"] == cycle].pivot_table(index=["strategy", "trip"], columns="temp_amb_celsius",
                                                            values=value)


def comfort_objective_table(campaign: pd.DataFrame, heat_pump_objective: pd.DataFrame,
                            extra_seconds: float = 60.0) -> pd.DataFrame:
    """What the comfort penalty changes: the S1 optima of the paper's J alone against those of the map.

    Returns
    -------
    pandas.DataFrame
        One column ``value`` indexed by quantity: S1 cells, cells where the
        optimum of J alone spends more than ``extra_seconds`` longer outside
        the comfort band than S0, the largest such extra time, the largest
        unmet K h of those optima and of S0, the largest extra time of the
        map's optima, and the largest saving (percentage points) that the
        penalty gives up against J alone in any cell.
    """
    hp1 = heat_pump_objective[heat_pump_objective["strategy"] == "S1"]
    s1 = campaign[campaign["strategy"] == "S1"]
    extra = hp1["time_cabin_outside_band_best_seconds"] - hp1["time_cabin_outside_band_s0_seconds"]
    both = s1.merge(hp1, on=["temp_amb_celsius", "cycle", "trip"], suffixes=("", "_hp"))
    rows = {
        "S1 cells": len(hp1),
        f"J alone: cells > {extra_seconds:g} s longer outside band than S0": int((extra > extra_seconds).sum()),
        "J alone: largest extra time outside the band [s]": float(extra.max()),
        "J alone: largest unmet cabin [K h]": float(hp1["unmet_cabin_best_kelvin_hours"].max()),
        "S0: largest unmet cabin [K h]": float(hp1["unmet_cabin_s0_kelvin_hours"].max()),
        "map: largest extra time outside the band [s]": float(
            (s1["time_cabin_outside_band_best_seconds"] - s1["time_cabin_outside_band_s0_seconds"]).max()),
        "map: largest saving lost to the penalty [points]": float(
            (both["savings_heat_pump_percent_hp"] - both["savings_heat_pump_percent"]).max()),
    }
    return pd.Series(rows, name="value").to_frame()


def optimum_ranges(campaign: pd.DataFrame) -> pd.DataFrame:
    """Range of each optimal gene and of the saving, per strategy and trip (min, mean, max over ambients and cycles)."""
    cols = [g for g in ("temp_whr_on_celsius", "temp_whr_off_celsius", "q_whr_watts", "savings_heat_pump_percent")
            if g in campaign]
    out = campaign.groupby(["strategy", "trip"])[cols].agg(["min", "mean", "max"])
    return out.dropna(axis=1, how="all")


def t_on_peaks(campaign: pd.DataFrame, band_celsius: tuple[float, float] = (-10.0, 0.0)) -> pd.DataFrame:
    """Where T_on of the S1 optimum peaks against the ambient, per cycle and trip.

    Returns
    -------
    pandas.DataFrame
        Indexed by (cycle, trip): ``ambient of peak [°C]``, ``peak T_on [°C]``,
        ``T_on at warmest ambient [°C]``, ``peak in band`` (the peak lies in
        ``band_celsius``) and ``lower at warmest`` (T_on at the warmest
        ambient lies below the peak).
    """
    s1 = campaign[campaign["strategy"] == "S1"]
    peak = s1.loc[s1.groupby(["cycle", "trip"])["temp_whr_on_celsius"].idxmax()].set_index(["cycle", "trip"])
    warmest = s1[s1["temp_amb_celsius"] == s1["temp_amb_celsius"].max()].set_index(["cycle", "trip"])
    out = pd.DataFrame({"ambient of peak [°C]": peak["temp_amb_celsius"],
                        "peak T_on [°C]": peak["temp_whr_on_celsius"],
                        "T_on at warmest ambient [°C]": warmest["temp_whr_on_celsius"].reindex(peak.index)})
    out["peak in band"] = out["ambient of peak [°C]"].between(*band_celsius)
    out["lower at warmest"] = out["T_on at warmest ambient [°C]"] < out["peak T_on [°C]"]
    return out


def optimum_counts(campaign: pd.DataFrame) -> pd.DataFrame:
    """How often the optima sit at a bound, and how often S1 beats S2.

    Returns
    -------
    pandas.DataFrame
        Indexed by statement: ``cells`` meeting it, ``of`` (cells considered)
        and, for the S2 cells that lose power, the ``coldest ambient [°C]``
        among them.
    """
    s1, s2 = campaign[campaign["strategy"] == "S1"], campaign[campaign["strategy"] == "S2"]
    both = campaign.pivot_table(index=["temp_amb_celsius", "cycle", "trip"], columns="strategy",
                                values="savings_heat_pump_percent")
    negative = s2[s2["savings_heat_pump_percent"] < 0]
    rows = {
        "S1: T_off at its lower bound T_amb": (int(np.isclose(s1["temp_whr_off_celsius"], s1["temp_amb_celsius"],
                                                              atol=0.05).sum()), len(s1), np.nan),
        "S2: Q_whr at its upper bound": (int(np.isclose(s2["q_whr_watts"], paper.value("q_whr_max_watts")).sum()),
                                         len(s2), np.nan),
        "S2: negative saving": (len(negative), len(s2),
                                float(negative["temp_amb_celsius"].min()) if len(negative) else np.nan),
        "S1 saves more than S2": (int((both["S1"] > both["S2"]).sum()), len(both), np.nan),
    }
    return pd.DataFrame.from_dict(rows, orient="index", columns=["cells", "of", "coldest ambient [°C]"])


def with_long_drives(st: StoredResults, cycle: str = "wltc3b") -> pd.DataFrame:
    """The map's cells on ``cycle`` together with the long drives (8 laps from a cold start)."""
    return pd.concat([st.campaign[st.campaign["cycle"] == cycle], st.long_drives], ignore_index=True)


def trip_means(df: pd.DataFrame, values: Sequence[str] = ("savings_heat_pump_percent", "range_gain_percent")
               ) -> pd.DataFrame:
    """Mean of ``values`` over the cells of each strategy and trip; rows the trips (:data:`TRIP_ORDER`), columns
    (quantity, strategy)."""
    means = df.groupby(["strategy", "trip"])[list(values)].mean().unstack("strategy")
    return means.reindex([t for t in TRIP_ORDER if t in means.index])


def steady_state_means(st: StoredResults) -> pd.DataFrame:
    """:func:`trip_means` over every cycle of the map, and on WLTC 3b with the long drives; columns (scope, quantity,
    strategy)."""
    out = pd.concat({"all cycles": trip_means(st.campaign), "WLTC 3b": trip_means(with_long_drives(st))},
                    axis=1, names=["scope"])
    return out.reindex([t for t in TRIP_ORDER if t in out.index])


def warm_start_table(campaign: pd.DataFrame) -> pd.DataFrame:
    """Start temperatures of the scored part of the warm trips (lowest and highest over the cells, °C)."""
    w = campaign[campaign["trip"] == "warm"]
    cols = {"cabin": "temp_cabin_start_celsius", "battery": "temp_battery_start_celsius",
            "motor": "temp_motor_start_celsius"}
    return pd.DataFrame({"lowest": {k: float(w[c].min()) for k, c in cols.items()},
                         "highest": {k: float(w[c].max()) for k, c in cols.items()}}).rename_axis("node")


def reference_cell(campaign: pd.DataFrame) -> pd.DataFrame:
    """The map's cells at the paper's case (−5 °C, 2 × WLTC 3b cold start) beside the paper's savings."""
    t = paper.value("temp_amb_winter_celsius")
    cells = campaign[(campaign["temp_amb_celsius"] == t) & (campaign["cycle"] == "wltc3b")
                     & (campaign["trip"] == "cold2")].set_index("strategy")
    return pd.DataFrame({"saving [%]": cells["savings_heat_pump_percent"],
                         "paper saving [%]": [paper.value(f"savings_{s.lower()}_percent") for s in cells.index]})


def rule_coefficients(rule: dict) -> pd.DataFrame:
    """The fitted rule's coefficients: one row per gene, columns intercept and the features."""
    return pd.DataFrame(rule["coefficients"], index=["intercept", *rule["features"]]).T
