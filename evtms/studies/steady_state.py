"""Periodic steady state of a long drive: WHR savings per hysteresis cycle and the motor's stored heat.

A warm-start saving is only meaningful in a state that repeats.  S1 (hysteresis
recovery) settles into a limit cycle: the motor warms up to T_on with the
recovery off, the recovery then drains it to T_off, and the next start finds
the motor, the cabin and the pack as before.  The cycle lasts several laps and
is not locked to the lap, so a window of whole laps holds part of a cycle: it
either credits the recovery with heat the motor banked before the window
(ΔE = C_motor ΔT_motor over the window, the motor's stored heat) or charges it
with heat banked for after.  This module scores a drive over whole hysteresis
cycles instead:

* :func:`periodic_window`: from one recovery start to the start ``cycles``
  cycles later (the last ones of the drive); a drive without a repeating cycle
  (S0, S2, an S1 that never starts or never stops) gets a window of whole laps at
  its end (:data:`LAP_WINDOW_SECONDS`).
* :func:`window_balance`: mean powers over the window, and the motor's energy
  balance over it, E_generation − E_coolant = C_motor (T_end − T_start), with
  the share of the recovered heat that came out of the motor's store.
* :class:`PeriodicSummary`: a picklable Scenario → summary callable with the
  keys the GA scores (the ``warm`` trips of :mod:`evtms.studies.whr_map`,
  ``evaluate=`` of :func:`evtms.studies.optimize.optimize_whr`).
* :func:`periodic_saving`: the strategy against S0, both in their periodic
  state on the same long drive, overall and per cycle.
* :func:`warm_start_savings` re-scores the stored warm optima of the WHR map;
  ``python -m evtms.studies.steady_state`` prints the warm-start numbers of the README.
"""
from __future__ import annotations

import argparse
import dataclasses
import math
from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd

from evtms.core import paper
from evtms.core.parameters import ParameterError
from evtms.core.paths import DATA_DIR
from evtms.components.control import ControlParameters
from evtms.components.motor import MotorParameters
from evtms.model.cosim import HEAT_PUMP_POWER_COMPONENTS, comfort_excess_kelvin, kelvin_hours, tms_power_averages
from evtms.model.parallel import map_parallel
from evtms.model.powertrain import max_repeats, road_load_conditions
from evtms.model.scenario import Scenario
from evtms.model.simulation import simulate, simulate_many, trace_for
from evtms.model.whr import GENE_NAMES

__all__ = [
    "PERIODIC_DRIVE_SECONDS", "PERIODIC_CYCLES", "LAP_WINDOW_SECONDS", "CYCLE_AGREEMENT_POINTS",
    "BATCH_DRIVES", "lap_seconds", "periodic_laps", "recovery_starts", "Window", "periodic_window", "window_balance",
    "PeriodicSummary", "periodic_saving", "warm_start_savings", "warm_start_means", "main",
]

#: Length of the drive a periodic state is sought in (s): 6 h, at least three S1 cycles of about
#: 4000–7000 s after the first start on every map cycle (12 WLTC, 16 UDDS, 29 HWFET laps).
PERIODIC_DRIVE_SECONDS = 6.0 * 3600.0
#: Whole hysteresis cycles in the scored window.
PERIODIC_CYCLES = 2
#: Window of whole laps at the end of a drive without a repeating hysteresis cycle (s, at least).
LAP_WINDOW_SECONDS = 7200.0
#: Two consecutive cycles' savings agree within this many percentage points (tested on WLTC, UDDS and HWFET).
CYCLE_AGREEMENT_POINTS = 3.0
#: Drives of one compiled batch of :meth:`PeriodicSummary.batch`: one per thread of a two-core machine.  The batch
#: keeps every drive's time series (about 11 MB for 6 h); batches of 4 and 8 ran slower per core than one drive at
#: a time on two cores (``make bench``), batches of 2 as fast.
BATCH_DRIVES = 2


def lap_seconds(cycle: str) -> float:
    """Duration of one lap of ``cycle`` (s, from its FASTSim trace)."""
    tr = trace_for(Scenario(season="winter", cycle=cycle, repeats=1))
    return float(tr.time_seconds[-1] - tr.time_seconds[0])


def periodic_laps(cycle: str, seconds: float = PERIODIC_DRIVE_SECONDS) -> int:
    """Whole laps of ``cycle`` that last at least ``seconds``."""
    return max(1, int(math.ceil(seconds / lap_seconds(cycle) - 1e-9)))


def recovery_starts(whr_active: np.ndarray) -> np.ndarray:
    """Indices of the steps where recovery starts (off at the step before, on at this one)."""
    a = np.asarray(whr_active, dtype=float) > 0.5
    return np.flatnonzero(a[1:] & ~a[:-1]) + 1


@dataclasses.dataclass(frozen=True)
class Window:
    """A scored part of a drive: the states at indices ``start`` and ``end``, the steps ``start + 1 … end``.

    Attributes
    ----------
    start, end : int
        Indices of the time series.
    kind : {"hysteresis cycles", "laps"}
        Whole recovery cycles (start to start) or whole laps at the end of the drive.
    count : int
        Number of cycles or laps.
    boundaries : tuple of int
        ``start``, the indices between the cycles (or laps), ``end``.
    """

    start: int
    end: int
    kind: str
    count: int
    boundaries: tuple


def periodic_window(columns: Mapping[str, np.ndarray], lap_duration_seconds: float, cycles: int = PERIODIC_CYCLES,
                    lap_window_seconds: float = LAP_WINDOW_SECONDS) -> Window:
    """The last ``cycles`` whole hysteresis cycles of a drive, else its last whole laps.

    A hysteresis cycle runs from one recovery start to the next with a stop in
    between; the window is the last ``cycles`` of them, so the motor is at T_on
    at both ends.  A drive with fewer (S0, S2, or S1 whose recovery never starts
    or never stops) gets its last whole laps covering at least
    ``lap_window_seconds`` (all laps but the first if the drive is shorter).
    """
    t = np.asarray(columns["time_seconds"], dtype=float)
    active = np.asarray(columns["whr_active"], dtype=float) > 0.5
    starts = recovery_starts(active)
    if cycles >= 1 and len(starts) >= cycles + 1:
        b = starts[-(cycles + 1):]
        if all((~active[b[k]:b[k + 1]]).any() for k in range(cycles)):
            return Window(int(b[0]) - 1, int(b[-1]) - 1, "hysteresis cycles", cycles,
                          tuple(int(x) - 1 for x in b))
    total = t[-1] - t[0]
    n_laps = max(1, int(round(total / lap_duration_seconds)))
    k = min(max(1, int(math.ceil(lap_window_seconds / lap_duration_seconds - 1e-9))), max(1, n_laps - 1))
    times = t[-1] - lap_duration_seconds * np.arange(k, -1, -1)
    idx = tuple(int(np.clip(np.searchsorted(t, x - 1e-6), 0, len(t) - 1)) for x in times)
    return Window(idx[0], idx[-1], "laps", k, idx)


def window_balance(columns: Mapping[str, np.ndarray], window: Window,
                   motor: MotorParameters | None = None) -> dict[str, Any]:
    """Mean powers over a window and the motor's energy balance over it.

    Returns
    -------
    dict
        ``duration_seconds``; ``pwr_tms_avg_watts`` (per component and total)
        and ``pwr_heat_pump_avg_watts``; ``energy_traction_joules``; the motor's
        ``energy_motor_generation_joules``, ``energy_motor_coolant_joules``,
        ``energy_whr_joules`` and ``energy_motor_stored_joules`` = C_motor
        (T_end − T_start); ``motor_balance_residual_joules`` = generation −
        coolant − stored (round-off when the balance closes);
        ``whr_from_store_fraction`` = −stored / recovered (the share of the
        recovered heat drawn from heat the motor held at the window's start);
        ``temp_start_celsius`` / ``temp_end_celsius`` of cabin, battery, motor.
    """
    m = MotorParameters() if motor is None else motor
    cap = m.mass_motor_kilograms * m.specific_heat_motor_joules_per_kilogram_kelvin
    t = np.asarray(columns["time_seconds"], dtype=float)
    s = slice(window.start + 1, window.end + 1)
    dt = np.diff(t)[window.start:window.end]
    span = float(np.sum(dt)) or 1.0

    def energy(name):
        return float(np.sum(np.asarray(columns[name], dtype=float)[s] * dt))

    pwr = tms_power_averages(lambda name: energy(name) / span)
    t_mot = np.asarray(columns["temp_motor_celsius"], dtype=float)
    stored = cap * float(t_mot[window.end] - t_mot[window.start])
    gen, cool, whr = (energy(n) for n in ("q_motor_generation_watts", "q_motor_coolant_watts", "q_whr_watts"))

    def temps(i):
        return {"cabin": float(columns["temp_cabin_celsius"][i]), "battery": float(columns["temp_battery_celsius"][i]),
                "motor": float(t_mot[i])}

    return {"duration_seconds": span, "pwr_tms_avg_watts": pwr,
            "pwr_heat_pump_avg_watts": sum(pwr[k] for k in HEAT_PUMP_POWER_COMPONENTS),
            "energy_traction_joules": energy("pwr_battery_traction_watts"),
            "energy_motor_generation_joules": gen, "energy_motor_coolant_joules": cool, "energy_whr_joules": whr,
            "energy_motor_stored_joules": stored, "motor_balance_residual_joules": gen - cool - stored,
            "whr_from_store_fraction": (-stored / whr) if whr > 0.0 else 0.0,
            "whr_active_seconds": energy("whr_active"),
            "temp_start_celsius": temps(window.start), "temp_end_celsius": temps(window.end)}


@dataclasses.dataclass(frozen=True)
class PeriodicSummary:
    """Summary of a drive's periodic state (:func:`periodic_window`): a picklable Scenario → summary dict.

    The keys are those the GA and the WHR map score (``pwr_heat_pump_avg_watts``,
    ``pwr_tms_avg_watts``, ``range_miles``, ``whr_active_seconds``, comfort,
    backup heat, ``duration_seconds``, ``temp_start_celsius``) over the window,
    and ``periodic``: the window (kind, cycles or laps, start and end times,
    the heat-pump power of each cycle, the laps driven) and the motor's energy balance
    (:func:`window_balance`).  With ``extend``, a drive whose recovery cycles too slowly
    for ``cycles`` whole cycles is driven again as far as the pack allows
    (:func:`evtms.model.powertrain.max_repeats`) before falling back to whole laps.  The range at the window's consumption is
    ``range_no_tms_miles`` × E_traction / (E_traction + E_TMS).  The scenario
    should be long (:func:`periodic_laps`); a short one is scored on its last laps.
    """

    cycles: int = PERIODIC_CYCLES
    lap_window_seconds: float = LAP_WINDOW_SECONDS
    extend: bool = True
    #: The thermal parameters of the drives (as :func:`evtms.simulate`'s ``thermal``; ``None``: the car's set).
    thermal: Any = None

    def __call__(self, scenario: Scenario) -> dict[str, Any]:
        r = simulate(scenario, thermal=self.thermal)
        lap, win = self._window(scenario, r.columns)
        longer = self._longer(scenario, r.columns, win)
        if longer is not None:
            scenario, r = longer, simulate(longer, thermal=self.thermal)
            win = periodic_window(r.columns, lap, self.cycles, self.lap_window_seconds)
        return self._score(scenario, r, win)

    def batch(self, scenarios: Sequence[Scenario], threads: int | None = None) -> list[dict[str, Any]]:
        """``[self(s) for s in scenarios]``, the drives in compiled batches of :data:`BATCH_DRIVES`
        (:func:`evtms.model.simulation.simulate_many`; the drives to extend in a second batch)."""
        scenarios = list(scenarios)
        out: list[dict[str, Any]] = []
        for start in range(0, len(scenarios), BATCH_DRIVES):
            part = scenarios[start:start + BATCH_DRIVES]
            rows: list[dict[str, Any] | None] = [None] * len(part)
            longer: dict[int, tuple[Scenario, float]] = {}
            runs = simulate_many(part, thermal=self.thermal, timeseries=True, threads=threads)
            for j, (sc, r) in enumerate(zip(part, runs)):
                lap, win = self._window(sc, r.columns)
                extended = self._longer(sc, r.columns, win)
                if extended is None:
                    rows[j] = self._score(sc, r, win)
                else:
                    longer[j] = (extended, lap)
            again = simulate_many([sc for sc, _ in longer.values()], thermal=self.thermal, timeseries=True,
                                 threads=threads)
            for (j, (sc, lap)), r in zip(longer.items(), again):
                rows[j] = self._score(sc, r, periodic_window(r.columns, lap, self.cycles, self.lap_window_seconds))
            out.extend(rows)  # type: ignore[arg-type]
        return out

    def _window(self, scenario: Scenario, columns: Mapping[str, np.ndarray]) -> tuple[float, Window]:
        """The lap duration (s) of a drive and its periodic window."""
        t = np.asarray(columns["time_seconds"], dtype=float)
        lap = (t[-1] - t[0]) / scenario.repeats
        return lap, periodic_window(columns, lap, self.cycles, self.lap_window_seconds)

    def _longer(self, scenario: Scenario, columns: Mapping[str, np.ndarray], win: Window) -> Scenario | None:
        """The drive as far as the pack allows, when its recovery cycles too slowly for whole cycles (else ``None``)."""
        if self.extend and win.kind == "laps" and _cycling(columns["whr_active"]):
            density, factor_rr = road_load_conditions(scenario.temp_amb, scenario.altitude_meters)
            longest = max_repeats(scenario.vehicle, scenario.cycle, air_density_kilograms_per_cubic_meter=density,
                                  factor_rolling_resistance=factor_rr)
            if longest > scenario.repeats:
                return dataclasses.replace(scenario, repeats=longest)
        return None

    def _score(self, scenario: Scenario, r, win: Window) -> dict[str, Any]:
        """The summary of a drive's periodic window."""
        c = r.columns
        t = np.asarray(c["time_seconds"], dtype=float)
        bal = window_balance(c, win)
        parts = [window_balance(c, Window(a, b, win.kind, 1, (a, b)))["pwr_heat_pump_avg_watts"]
                 for a, b in zip(win.boundaries[:-1], win.boundaries[1:])]
        dt = np.diff(t)[win.start:win.end]
        excess = comfort_excess_kelvin(np.asarray(c["temp_cabin_celsius"])[win.start + 1:win.end + 1],
                                       ControlParameters())
        e_trac = bal["energy_traction_joules"]
        e_tms = bal["pwr_tms_avg_watts"]["total"] * bal["duration_seconds"]
        s = r.summary
        return {
            "pwr_tms_avg_watts": bal["pwr_tms_avg_watts"],
            "pwr_heat_pump_avg_watts": bal["pwr_heat_pump_avg_watts"],
            "range_miles": float(s["range_no_tms_miles"] * e_trac / (e_trac + e_tms)),
            "range_no_tms_miles": s["range_no_tms_miles"],
            "whr_active_seconds": bal["whr_active_seconds"],
            "time_cabin_outside_band_seconds": float(np.sum(dt[excess > 0.0])),
            "unmet_cabin_kelvin_hours": kelvin_hours(excess, dt),
            "energy_backup_heater_joules": bal["pwr_tms_avg_watts"]["backup_heater"] * bal["duration_seconds"],
            "duration_seconds": bal["duration_seconds"],
            "temp_start_celsius": bal["temp_start_celsius"],
            "depleted": bool(s.get("depleted", False)),
            "periodic": {
                "window": win.kind, "count": win.count, "laps": scenario.repeats,
                "start_seconds": float(t[win.start]), "end_seconds": float(t[win.end]),
                "pwr_heat_pump_per_part_watts": parts,
                **{k: bal[k] for k in ("energy_motor_generation_joules", "energy_motor_coolant_joules",
                                       "energy_whr_joules", "energy_motor_stored_joules",
                                       "motor_balance_residual_joules", "whr_from_store_fraction",
                                       "temp_end_celsius")},
            },
        }


def _cycling(whr_active) -> bool:
    """True when recovery starts and later stops (a hysteresis cycle, however slow)."""
    a = np.asarray(whr_active, dtype=float) > 0.5
    starts = recovery_starts(a)
    return bool(starts.size) and bool((~a[starts[0]:]).any())


def _long(scenario: Scenario, drive_seconds: float) -> Scenario:
    return dataclasses.replace(scenario, repeats=periodic_laps(scenario.cycle, drive_seconds))


def _s0(scenario: Scenario) -> Scenario:
    return dataclasses.replace(scenario, whr="S0", temp_whr_on_celsius=None, temp_whr_off_celsius=None,
                               q_whr_watts=None)


def _compare(whr: dict, s0: dict) -> dict[str, Any]:
    hp0 = s0["pwr_heat_pump_avg_watts"]
    return {"pwr_heat_pump_s0_watts": hp0, "pwr_heat_pump_watts": whr["pwr_heat_pump_avg_watts"],
            "savings_heat_pump_percent": 100.0 * (1.0 - whr["pwr_heat_pump_avg_watts"] / hp0),
            "savings_per_cycle_percent": [100.0 * (1.0 - p / hp0) for p in whr["periodic"]["pwr_heat_pump_per_part_watts"]],
            "range_gain_percent": 100.0 * (whr["range_miles"] / s0["range_miles"] - 1.0),
            "window": whr["periodic"]["window"], "count": whr["periodic"]["count"], "laps": whr["periodic"]["laps"],
            "period_seconds": (whr["periodic"]["end_seconds"] - whr["periodic"]["start_seconds"])
            / max(1, whr["periodic"]["count"]),
            "whr_from_store_fraction": whr["periodic"]["whr_from_store_fraction"],
            "energy_motor_stored_joules": whr["periodic"]["energy_motor_stored_joules"],
            "unmet_cabin_kelvin_hours": whr["unmet_cabin_kelvin_hours"],
            "depleted": whr["depleted"] or s0["depleted"]}


def periodic_saving(scenario: Scenario, *, cycles: int = PERIODIC_CYCLES,
                    drive_seconds: float = PERIODIC_DRIVE_SECONDS) -> dict[str, Any]:
    """Heat-pump saving and range gain of ``scenario``'s WHR strategy against S0, both in their periodic state.

    Both run the scenario's conditions for ``drive_seconds`` of whole laps
    from a cold start (:func:`periodic_laps`) and are scored by
    :class:`PeriodicSummary`: the strategy over its last ``cycles`` whole
    hysteresis cycles, S0 over its last whole laps (its state repeats every lap).

    Returns
    -------
    dict
        ``savings_heat_pump_percent`` (over the window), ``savings_per_cycle_percent``
        (each cycle against S0), ``range_gain_percent``, the heat-pump powers,
        ``window``/``count``/``period_seconds``, the motor's stored heat over the
        window and the share of the recovered heat it supplied, the unmet cabin
        comfort, and ``depleted`` (either drive emptied the battery: not a steady state).
    """
    if scenario.whr == "S0":
        raise ParameterError("periodic saving: the scenario needs --whr S1 or S2")
    ps = PeriodicSummary(cycles)
    long = _long(scenario, drive_seconds)
    return _compare(ps(long), ps(_s0(long)))


def _genes(row) -> dict[str, float]:
    return {g: float(getattr(row, g)) for g in GENE_NAMES[row.strategy]}


def warm_start_savings(campaign: pd.DataFrame, *, cycles: int = PERIODIC_CYCLES,
                       drive_seconds: float = PERIODIC_DRIVE_SECONDS, extra: Sequence[tuple] = (),
                       backend: str = "processes", workers: int | None = 2) -> pd.DataFrame:
    """The warm-trip optima of a WHR map re-scored in their periodic state (:func:`periodic_saving`).

    Parameters
    ----------
    campaign : pandas.DataFrame
        The map (``data/whr_map.csv``): its ``warm`` rows give the genes.
    extra : sequence of (label, strategy, ambient, cycle, genes dict)
        Further cases, e.g. the paper's 63.2 / 11.4 °C.

    Returns
    -------
    pandas.DataFrame
        One row per case: ``case`` (``"map warm optimum"`` or the label), strategy, ambient, cycle,
        genes, the saving stored in the map (``savings_window_percent``, its preconditioning window) and
        the keys of :func:`periodic_saving` (per-cycle savings as their min and max).
    """
    warm = campaign[campaign["trip"] == "warm"]
    cases = [("map warm optimum", r.strategy, float(r.temp_amb_celsius), r.cycle, _genes(r),
              float(r.savings_heat_pump_percent), float(r.range_gain_percent)) for r in warm.itertuples()]
    cases += [(label, s, float(t), c, dict(g), np.nan, np.nan) for label, s, t, c, g in extra]
    laps = {c: periodic_laps(c, drive_seconds) for c in {x[3] for x in cases}}
    runs = {}
    for _, s, t, c, g, _, _ in cases:
        runs.setdefault(("S0", t, c), Scenario(season="winter", temp_amb_celsius=t, cycle=c, repeats=laps[c]))
        runs.setdefault((s, t, c, tuple(sorted(g.items()))),
                        Scenario(season="winter", temp_amb_celsius=t, cycle=c, repeats=laps[c], whr=s, **g))
    keys = list(runs)
    out = dict(zip(keys, map_parallel(PeriodicSummary(cycles), [runs[k] for k in keys], backend=backend,
                                      workers=workers, description="periodic")))
    rows = []
    for label, s, t, c, g, saving_window, range_window in cases:
        res = _compare(out[(s, t, c, tuple(sorted(g.items())))], out[("S0", t, c)])
        per = res.pop("savings_per_cycle_percent")
        rows.append({"case": label, "strategy": s, "temp_amb_celsius": t, "cycle": c, **g,
                     "savings_window_percent": saving_window, "range_gain_window_percent": range_window, **res,
                     "savings_cycle_min_percent": min(per), "savings_cycle_max_percent": max(per)})
    return pd.DataFrame(rows)


def warm_start_means(table: pd.DataFrame) -> pd.DataFrame:
    """Mean periodic and window savings and range gains of the map's warm optima, per strategy and cycle (and all)."""
    m = table[table["case"] == "map warm optimum"]
    cols = ["savings_heat_pump_percent", "range_gain_percent", "savings_window_percent", "range_gain_window_percent",
            "whr_from_store_fraction"]
    per = m.groupby(["strategy", "cycle"])[cols].mean()
    allc = m.groupby("strategy")[cols].mean()
    allc.index = pd.MultiIndex.from_tuples([(s, "all") for s in allc.index], names=["strategy", "cycle"])
    return pd.concat([per, allc]).sort_index()


def main(argv: Sequence[str] | None = None) -> int:
    """Print the warm-start savings of the stored WHR map in their periodic state (the README's numbers)."""
    p = argparse.ArgumentParser(prog="python -m evtms.studies.steady_state", description=main.__doc__)
    p.add_argument("--map", default=str(DATA_DIR / "whr_map.csv"), help="the WHR map CSV (default: data/whr_map.csv)")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", default=None, help="also write the per-case table to this CSV")
    args = p.parse_args(argv)
    t_amb = paper.value("temp_amb_winter_celsius")
    extra = [("paper optimum", "S1", t_amb, "wltc3b", {"temp_whr_on_celsius": paper.value("temp_whr_on_s1_celsius"),
                                                       "temp_whr_off_celsius": paper.value("temp_whr_off_s1_celsius")})]
    table = warm_start_savings(pd.read_csv(args.map), extra=extra, workers=args.workers)
    if args.out:
        table.to_csv(args.out, index=False, float_format="%.6g")
    with pd.option_context("display.width", 200, "display.max_columns", 30):
        print(warm_start_means(table).round(2).to_string())
        print(table[table["case"] != "map warm optimum"].round(2).to_string(index=False))
        print(table[["strategy", "temp_amb_celsius", "cycle", "savings_window_percent", "savings_heat_pump_percent",
                     "savings_cycle_min_percent", "savings_cycle_max_percent", "window", "count",
                     "whr_from_store_fraction"]].round(2).to_string(index=False))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
