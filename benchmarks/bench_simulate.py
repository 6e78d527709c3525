"""Speed of the compiled core, measured side by side in one process.

Usage: ``make bench`` or ``.venv/bin/python benchmarks/bench_simulate.py [--runs N] [--no-ga]``.

1. Warm runs (the FASTSim drive trace, the refrigerant table and the
   compiled loop are built during warm-up and cached, as in a GA): median
   and minimum wall time of ``evtms.simulate`` for winter S0/S1/S2, summer
   and off.
2. The same car with FASTSim 3's own thermal model (cabin, HVAC and
   battery thermal on, ``2022 Tesla Model 3 RWD thrml.yaml``, 2 x WLTC,
   -5 degC, cold soak), interleaved with evtms runs so that both see the
   same machine load; the ratio evtms / FASTSim is the figure of merit.
3. Table path vs the exact CoolProp path (same compiled solver).
4. Whole processes (warm compile cache): ``evtms simulate --season winter
   --json`` wall time and peak memory, and ``evtms optimize --whr S1
   --t-amb -5`` (paper budget 50 x 40) wall time.
"""
from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import time

import evtms
from evtms.model.fastsim_thermal import fastsim_thermal_inputs

CASES = {
    "winter S0": evtms.Scenario(season="winter"),
    "winter S1": evtms.Scenario(season="winter", whr="S1", temp_whr_on_celsius=63.2, temp_whr_off_celsius=11.4),
    "winter S2": evtms.Scenario(season="winter", whr="S2", q_whr_watts=402.6),
    "summer": evtms.Scenario(season="summer"),
    "off": evtms.Scenario(season="off"),
}


def _time(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def _fastsim_thermal_run() -> None:
    import fastsim

    veh, cyc = fastsim_thermal_inputs(-5.0)
    fastsim.SimDrive(veh, cyc).run()


def _process(cmd: list[str]) -> tuple[float, float]:
    """Wall time (s) and peak resident memory (MB) of one child process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return wall, max(peak, before) / 1024.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=30, help="timed runs per case (default 30)")
    ap.add_argument("--no-ga", action="store_true", help="skip the GA process timing")
    args = ap.parse_args()

    print(f"1. warm evtms.simulate, {args.runs} runs after warm-up")
    print(f"   {'case':12s} {'median ms':>10s} {'min ms':>10s}")
    medians = {}
    for name, sc in CASES.items():
        evtms.simulate(sc)
        times = [_time(lambda: evtms.simulate(sc)) for _ in range(args.runs)]
        medians[name] = statistics.median(times)
        print(f"   {name:12s} {1e3 * medians[name]:10.2f} {1e3 * min(times):10.2f}")

    print("\n2. FASTSim 3 thermal model of the same car (-5 degC, 2 x WLTC, cold soak), interleaved")
    _fastsim_thermal_run()
    fs, ev_w, ev_s = [], [], []
    for _ in range(max(5, args.runs // 3)):
        fs.append(_time(_fastsim_thermal_run))
        ev_w.append(_time(lambda: evtms.simulate(CASES["winter S0"])))
        ev_s.append(_time(lambda: evtms.simulate(CASES["summer"])))
    f = statistics.median(fs)
    w, s = statistics.median(ev_w), statistics.median(ev_s)
    print(f"   FASTSim thermal median {1e3 * f:8.1f} ms")
    print(f"   evtms winter S0 median {1e3 * w:8.2f} ms   ratio {w / f:.3f}")
    print(f"   evtms summer    median {1e3 * s:8.2f} ms   ratio {s / f:.3f}")

    print("\n3. table path vs exact CoolProp path (TMS energy)")
    for name in ("winter S0", "summer"):
        sc = CASES[name]
        fast = evtms.simulate(sc).summary["energy_tms_joules"]
        evtms.simulate(sc, thermal={"exact": True})
        t_exact = _time(lambda: evtms.simulate(sc, thermal={"exact": True}))
        exact = evtms.simulate(sc, thermal={"exact": True}).summary["energy_tms_joules"]
        print(f"   {name:12s} table {fast / 3.6e6:.4f} kWh, exact {exact / 3.6e6:.4f} kWh, "
              f"difference {100 * (fast / exact - 1):+.4f} %, exact run {t_exact:.2f} s")

    exe = os.path.join(os.path.dirname(sys.executable), "evtms")
    print("\n4. whole processes (warm compile cache)")
    _process([exe, "simulate", "--season", "winter", "--json"])
    runs = [_process([exe, "simulate", "--season", "winter", "--json"]) for _ in range(3)]
    print(f"   evtms simulate --season winter --json: {statistics.median(r[0] for r in runs):.2f} s wall, "
          f"peak memory {max(r[1] for r in runs):.0f} MB")
    if not args.no_ga:
        wall, peak = _process([exe, "optimize", "--whr", "S1", "--t-amb", "-5"])
        print(f"   evtms optimize --whr S1 --t-amb -5 (50 x 40): {wall:.2f} s wall, peak memory {peak:.0f} MB")


if __name__ == "__main__":
    main()
