"""Speed of evtms, each figure compared like with like and labelled with what it compares.

Usage: ``make bench`` or ``.venv/bin/python benchmarks/bench_simulate.py [--runs N] [--pairs N] [--json]``
(``--help`` for the budgets; the defaults finish in a few minutes on two cores).

1. **Warm runs**: ``evtms.simulate`` with the FASTSim drive trace, the R134a table and the compiled
   loop cached (as in a GA), median and minimum per case.
2. **Against FASTSim 3's thermal models** (the same car: ``2022 Tesla Model 3 RWD thrml.yaml``,
   2 x WLTC, -5 degC, cabin and pack cold-soaked, built as in :mod:`evtms.model.fastsim_thermal`).
   FASTSim re-simulates the whole vehicle on every run, while evtms runs its thermal layer on a
   cached powertrain trace.  So the like-with-like figure is evtms' warm winter S0 run against
   FASTSim's *thermal increment*: the same FASTSim run with its thermal models (HVAC, lumped cabin,
   lumped pack) on minus off, paired (on, off and evtms in one round, the order shuffled per round)
   and interleaved, the median of the paired differences.  The ratio to the full FASTSim thermal run
   (powertrain and thermal together) is given too, labelled as such.  Vehicle and cycle objects are
   built once, outside the timing, as evtms' trace is.  Each program's page faults per run are counted, and
   the ratio is measured again in fresh processes (``--fastsim-processes``, default 3): it moves with a
   process's memory layout, FASTSim's increment most.
3. **Per step**: the compiled time loop (``evtms.model.cosim._loop``) alone, on the very arguments
   ``simulate`` passes it, in microseconds per time step, against the whole ``simulate``; the rest
   is the wrapper (trace lookup, argument preparation, the integrals, reductions and summary), whose
   share is printed.  The run's reference without thermal management is cached (the same drive,
   ambient and pack, as in a GA or a sweep of controls); ``simulate`` with it computed again (as for
   a new drive, ambient or pack) is timed beside it.
4. **Peak memory per process**: each measurement a fresh process that reads its own peak resident
   set at exit (``VmHWM``; not ``ru_maxrss``, which on Linux keeps the resident set of the large
   parent it was forked from, nor the parent's RUSAGE_CHILDREN, which includes it too),
   cross-checked with ``/usr/bin/time -v`` (a small parent) where present.
5. **Campaign throughput**, simulations per second per core (one process, serial): a GA generation
   (:func:`evtms.studies.optimize.optimize_whr`), a Monte Carlo chunk of the uncertainty campaign
   (:func:`evtms.studies.gsa.run_campaign`, four simulations per point) and WHR map cells
   (:func:`evtms.studies.whr_map.campaign_cell`, one small GA per cell; ``--map-cells 4`` adds a warm
   cell, 6 h drives), at small budgets.  The GSA chunk and the map cells run two ways: in
   compiled batches (:func:`evtms.simulate_many`, the campaigns' path; the CPU time of its threads summed)
   and one simulation at a time (the evaluation without its batch form), in ``--campaign-rounds``
   interleaved rounds after a warm-up round, so the two compare on the same load; the fastest round is
   reported (the one other processes inflated least), the median CPU time beside it in ``--json``.  Both
   run on one core (the process pinned to it: a batch then runs on one thread) and on every core.
   ``--workers N`` adds the GA on a pool of N processes (throughput divided by N, pool start-up included).
6. **Process start-up** (warm caches): ``evtms simulate --season winter --json`` and ``evtms --version``
   processes (run as ``python -m evtms``, what the console script calls) against a bare
   ``python -c "import numpy"`` process, medians of several in interleaved rounds, and the ratio of each to
   the numpy process.  Like with like: bytecode is present for evtms as for numpy (the package is
   byte-compiled first and the processes run with ``PYTHONDONTWRITEBYTECODE`` unset).
7. **Batches** (``--only many``): ``evtms.simulate_many`` of a GA-like batch (winter S1 and S2 genes) on one
   thread and on every core, against a loop of ``evtms.simulate`` over the same scenarios (interleaved
   rounds; wall time, the figure a campaign sees, with the CPU time beside it).
8. Optional (``--only exact``): the tabulated refrigerant path against the exact CoolProp path.
9. Optional (``--only year``): a simulated year (``evtms year --weather greensboro``), in-process and as a process.
10. Optional (``--only explorer``): the explorer's redraw (:class:`evtms.app.explorer.Explorer`, no browser), the
    median over control changes of the time from setting a control to the new PNG, split into the model's
    part (the ``evtms.simulate`` calls of the run and its S0 reference) and the rest (figure, labels), each
    change a scenario not seen before on a cached drive trace; and the same for ambient changes, whose new
    road load may need a FASTSim run.

Times in 1-3 and 5 are CPU time of the benchmark process (``time.process_time``; every run is
single-threaded), which other processes on a shared machine inflate far less than wall time (they
still do, through shared caches and hyper-threads); wall-time medians are printed beside them.  The
load average is printed at the start and the end: compare figures only between runs on a similar
load.  ``--json`` writes the figures as one JSON object to stdout.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import random
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _measure  # noqa: E402  (the benchmarks' own helpers, next to this file)

import evtms  # noqa: E402
from evtms.model import cosim  # noqa: E402
from evtms.studies.year import simulate_year  # noqa: E402

CASES = {
    "winter S0": evtms.Scenario(season="winter"),
    "winter S1": evtms.Scenario(season="winter", whr="S1", temp_whr_on_celsius=63.2, temp_whr_off_celsius=11.4),
    "winter S2": evtms.Scenario(season="winter", whr="S2", q_whr_watts=402.6),
    "summer": evtms.Scenario(season="summer"),
    "off": evtms.Scenario(season="off"),
}
REFERENCE = "winter S0"


def _time(fn) -> tuple[float, float]:
    """CPU time of this process and wall time (s) of one call."""
    c0, t0 = time.process_time(), time.perf_counter()
    fn()
    return time.process_time() - c0, time.perf_counter() - t0


def _cpu(times: list[tuple[float, float]]) -> list[float]:
    return [c for c, _ in times]


def _stats(times: list[tuple[float, float]]) -> dict:
    """CPU-time statistics (ms) of ``(cpu, wall)`` samples, with the wall-time median and minimum."""
    cpu, wall = [c for c, _ in times], [w for _, w in times]
    q = statistics.quantiles(cpu, n=4) if len(cpu) >= 2 else [cpu[0]] * 3
    return {"median_ms": 1e3 * statistics.median(cpu), "min_ms": 1e3 * min(cpu),
            "q1_ms": 1e3 * q[0], "q3_ms": 1e3 * q[2], "runs": len(cpu),
            "wall_median_ms": 1e3 * statistics.median(wall), "wall_min_ms": 1e3 * min(wall)}


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


# 1 ---------------------------------------------------------------------------------------------
def warm_runs(runs: int) -> dict:
    out = {}
    for name, sc in CASES.items():
        evtms.simulate(sc)
        out[name] = _stats([_time(lambda: evtms.simulate(sc)) for _ in range(runs)])
    return out


# 2 ---------------------------------------------------------------------------------------------
def _fastsim_pair(temp_amb_celsius: float = -5.0):
    """FASTSim vehicles with the thermal models on and off, and the cycle, as fastsim_thermal builds them."""
    import fastsim

    from evtms.components.fluids import KELVIN
    from evtms.model import fastsim_thermal as ft
    from evtms.model.cycles import cycle_speed_meters_per_second

    t = float(temp_amb_celsius) + KELVIN
    on_dict = ft._vehicle_dict(ft.THERMAL_RESOURCE)
    ft._cold_soak(on_dict, t)
    # the reference evtms' FASTSim summary compares against: HVAC, cabin and pack thermal models off
    off_dict = ft._reference_dict(on_dict, t)
    cyc = ft._thermal_cycle(cycle_speed_meters_per_second("wltc3b", 2, None), t, 0.0)
    return fastsim.Vehicle.from_dict(on_dict), fastsim.Vehicle.from_dict(off_dict), cyc, off_dict


def against_fastsim(pairs: int, seed: int = 0) -> dict:
    import fastsim

    von, voff, cyc, off_dict = _fastsim_pair()
    sc = CASES[REFERENCE]

    def fs(v):
        return lambda: fastsim.SimDrive(v, cyc).run()

    jobs = {"fastsim_on": fs(von), "fastsim_off": fs(voff), "evtms": lambda: evtms.simulate(sc)}
    for fn in jobs.values():  # warm-up
        fn()
    rng = random.Random(seed)
    t = {k: [] for k in jobs}
    faults = {k: [] for k in jobs}  # minor page faults of each run (memory the run touches afresh)
    for _ in range(pairs):
        order = list(jobs)
        rng.shuffle(order)
        for k in order:
            f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
            t[k].append(_time(jobs[k]))
            faults[k].append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0)
    inc = [(a[0] - b[0], a[1] - b[1]) for a, b in zip(t["fastsim_on"], t["fastsim_off"])]
    ev, on = _cpu(t["evtms"]), _cpu(t["fastsim_on"])
    ratio_inc = [e / d[0] if d[0] > 0 else float("inf") for e, d in zip(ev, inc)]
    ratio_full = [e / f for e, f in zip(ev, on)]
    m_inc = statistics.median(_cpu(inc))
    lo, hi = _median_interval(_cpu(inc))
    m_ev = statistics.median(ev)
    return {
        "case": "2022 Tesla Model 3 RWD thrml.yaml, 2 x WLTC 3b, -5 degC, cold soak; evtms: " + REFERENCE,
        "thermal_off": {"hvac": off_dict["hvac"], "cabin": off_dict["cabin"],
                        "battery_thermal": off_dict["pt_type"]["BEV"]["res"]["thrml"]},
        "pairs": pairs,
        "fastsim_thermal_on": _stats(t["fastsim_on"]),
        "fastsim_thermal_off": _stats(t["fastsim_off"]),
        "fastsim_thermal_increment": _stats(inc),
        "evtms": _stats(t["evtms"]),
        "fastsim_thermal_increment_median_95_interval_ms": [1e3 * lo, 1e3 * hi],
        "ratio_evtms_to_fastsim_thermal_increment": m_ev / m_inc if m_inc > 0 else None,
        "ratio_evtms_to_fastsim_thermal_increment_95_interval": [m_ev / hi if hi > 0 else None,
                                                                 m_ev / lo if lo > 0 else None],
        "ratio_evtms_to_fastsim_thermal_increment_paired_median": statistics.median(ratio_inc)
        if m_inc > 0 else None,
        "ratio_evtms_to_full_fastsim_thermal_run": statistics.median(ratio_full),
        "increment_share_of_full_run": m_inc / statistics.median(on),
        "page_faults_median": {k: statistics.median(v) for k, v in faults.items()},
    }


def against_fastsim_processes(pairs: int, processes: int) -> dict:
    """:func:`against_fastsim` here and in ``processes - 1`` fresh processes: the ratio moves with each process's
    memory layout (FASTSim's increment most), so it is stated over several."""
    res = against_fastsim(pairs)
    ratios = [res["ratio_evtms_to_fastsim_thermal_increment"]]
    for _ in range(processes - 1):
        done = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--only", "fastsim", "--json",
                               "--pairs", str(pairs), "--fastsim-processes", "1"], env=_measure.child_env(),
                              capture_output=True, text=True, check=True)
        ratios.append(json.loads(done.stdout)["fastsim"]["ratio_evtms_to_fastsim_thermal_increment"])
    res["ratio_per_process"] = ratios
    return res


def _median_interval(x: list[float]) -> tuple[float, float]:
    """Distribution-free 95 % interval of the median: order statistics n/2 -+ 0.98 sqrt(n)."""
    x, n = sorted(x), len(x)
    k = 0.98 * n ** 0.5
    return x[max(0, int(n / 2 - k))], x[min(n - 1, int(n / 2 + k))]


# 3 ---------------------------------------------------------------------------------------------
def per_step(runs: int) -> dict:
    """The compiled loop alone (on the arguments simulate gives it) against the whole simulate."""
    sc = CASES[REFERENCE]
    drive, conditions, consts, out, pid = _measure.loop_arguments(sc)
    # its own buffer: simulate passes an empty one when the reference is cached
    passive_args = (drive, conditions, consts.battery, np.empty((2, drive.time_seconds.shape[0])))
    original_loop, original_passive = cosim._loop, cosim.passive_battery_run
    steps = int(drive.time_seconds.shape[0])
    loop_t, passive_t, sim_t, fresh_t = [], [], [], []

    def fresh():  # the reference without thermal management computed again, as for a new drive or ambient
        cosim._REFERENCES.items.clear()
        evtms.simulate(sc)

    for _ in range(runs):  # interleaved, so that the load affects all alike
        loop_t.append(_time(lambda: original_loop(drive, conditions, consts, out, pid)))
        passive_t.append(_time(lambda: original_passive(*passive_args)))
        sim_t.append(_time(lambda: evtms.simulate(sc)))
        fresh_t.append(_time(fresh))
    lm, pm, sm, fm = (statistics.median(_cpu(x)) for x in (loop_t, passive_t, sim_t, fresh_t))
    return {
        "case": REFERENCE, "steps": steps, "columns": int(out.shape[0]),
        "loop": _stats(loop_t), "loop_us_per_step": 1e6 * lm / steps, "loop_min_us_per_step": 1e6 * min(_cpu(loop_t)) / steps,
        "passive_reference": _stats(passive_t),
        "simulate": _stats(sim_t), "simulate_us_per_step": 1e6 * sm / steps,
        "simulate_over_loop": sm / lm,
        "wrapper_share": 1.0 - lm / sm,
        "simulate_reference_computed": _stats(fresh_t),
        "simulate_reference_computed_over_loop": fm / lm,
    }


# 4 ---------------------------------------------------------------------------------------------
def memory() -> dict:
    py = sys.executable
    cases = {
        'python -c "import numpy"': (["-c", "import numpy"], [py, "-c", "import numpy"]),
        "evtms --version": (["evtms", "--version"], [py, "-m", "evtms", "--version"]),
        "evtms simulate --season winter --json": (["evtms", "simulate", "--season", "winter", "--json"],
                                                  [py, "-m", "evtms", "simulate", "--season", "winter", "--json"]),
        "evtms optimize --whr S1 --population 10 --generations 3": (
            ["evtms", "optimize", "--whr", "S1", "--population", "10", "--generations", "3"],
            [py, "-m", "evtms", "optimize", "--whr", "S1", "--population", "10", "--generations", "3"]),
    }
    out = {}
    for name, (args, cmd) in cases.items():
        out[name] = {"self_peak_mb": _measure.peak_memory_mb(args), "gnu_time_peak_mb": _measure.gnu_time_peak_mb(cmd)}
    return out


# 5 ---------------------------------------------------------------------------------------------
def campaigns(ga_population: int, ga_generations: int, gsa_points: int, map_cells: int, workers: int,
              rounds: int = 3) -> dict:
    from evtms.studies.optimize import GAConfig, optimize_whr

    out = {}
    cfg = GAConfig(population=ga_population, generations=ga_generations)
    c0, t0 = time.process_time(), time.perf_counter()
    res = optimize_whr("S1", -5.0, cfg, backend="serial", progress=False)
    out["GA S1 -5 degC, serial"] = _throughput(
        f"{ga_population} x {ga_generations} (distinct genes simulated once)", res.simulations + 1, c0, t0)
    if workers > 1:
        t0 = time.perf_counter()
        res = optimize_whr("S1", -5.0, cfg, backend="processes", workers=workers, progress=False)
        w = time.perf_counter() - t0
        out[f"GA S1 -5 degC, {workers} worker processes"] = {
            "budget": f"{ga_population} x {ga_generations}", "simulations": res.simulations + 1, "wall_seconds": w,
            "cores": workers, "cpu_seconds": None, "simulations_per_second_per_core": (res.simulations + 1) / w / workers,
            "simulations_per_wall_second": (res.simulations + 1) / w, "note": "pool start-up included, wall time"}

    for cores in sorted({1, len(os.sched_getaffinity(0))}):
        with _on_cores(cores):
            out.update(_batched_campaigns(ga_population, ga_generations, gsa_points, map_cells, rounds, cores))
    return out


@contextlib.contextmanager
def _on_cores(n: int):
    """This thread (and the threads it starts: a batch's) on its first ``n`` cores."""
    allowed = os.sched_getaffinity(0)
    os.sched_setaffinity(0, sorted(allowed)[:n])
    try:
        yield
    finally:
        os.sched_setaffinity(0, allowed)


def _batched_campaigns(ga_population: int, ga_generations: int, gsa_points: int, map_cells: int, rounds: int,
                       cores: int) -> dict:
    """The GSA chunk and the map cells in batches and one at a time, on ``cores`` cores."""
    from evtms.studies import gsa, steady_state, whr_map
    from evtms.studies.optimize import GAConfig

    out = {}
    where = f"serial, {cores} core{'s' if cores > 1 else ''}"
    point = gsa._evaluate_point
    gsa_paths = {"one point at a time": _without_batch(point), "in batches": point}
    with tempfile.TemporaryDirectory(prefix="evtms-bench-gsa-") as tmp:
        for s in gsa.paper_scenarios().values():  # traces cached, as in a running campaign
            evtms.simulate(s)
        times: dict = {k: [] for k in gsa_paths}
        for r in range(rounds + 1):  # interleaved rounds; the first warms the caches and is not counted
            for name, fn in gsa_paths.items():
                gsa._evaluate_point = fn
                try:
                    c0, t0 = time.process_time(), time.perf_counter()
                    gsa.run_campaign("mc", Path(tmp) / f"{name}-{r}".replace(" ", "-"), size=gsa_points,
                                     backend="serial", chunk=gsa_points)
                    if r:
                        times[name].append((time.process_time() - c0, time.perf_counter() - t0))
                finally:
                    gsa._evaluate_point = point
        for name, t in times.items():
            out[f"GSA Monte Carlo chunk, {where}, {name}"] = _rounds_throughput(
                f"{gsa_points} points x 4 scenarios (summer, S0, S1, S2), new parameters per point",
                4 * gsa_points, t, cores)

    cells = [("S1", -10.0, "udds", "cold2"), ("S2", 0.0, "hwfet", "cold4"), ("S1", -15.0, "wltc3b", "cold1"),
             ("S1", -5.0, "udds", "warm")]
    cells = cells[:max(1, map_cells)]
    map_cfg = GAConfig(population=ga_population, generations=max(1, ga_generations - 1))
    for cell in cells:  # the drive traces of the cells, cached as after a campaign's first cell
        evtms.simulate(evtms.Scenario(season="winter", temp_amb_celsius=cell[1], cycle=cell[2],
                                      repeats=whr_map.trip_scenario(cell[3], cell[2])[0]))
    summary, periodic = whr_map.summary_of, steady_state.PeriodicSummary.batch
    times, sims, hours = {"one run at a time": [], "in batches": []}, 0, 0.0
    for r in range(rounds + 1):  # as for the GSA
        for name in times:
            if name != "in batches":  # the evaluations without their batch forms
                whr_map.summary_of = _without_batch(summary)
                del steady_state.PeriodicSummary.batch
            try:
                c0, t0 = time.process_time(), time.perf_counter()
                rows = [whr_map.campaign_cell(c, map_cfg) for c in cells]
                if r:
                    times[name].append((time.process_time() - c0, time.perf_counter() - t0))
            finally:
                whr_map.summary_of, steady_state.PeriodicSummary.batch = summary, periodic
            sims = sum(int(row["simulations"]) + 1 for row in rows)
            hours = sum((int(row["simulations"]) + 1) * row["trip_duration_seconds"] for row in rows) / 3600.0
    for name, t in times.items():
        key = f"WHR map cells, {where}, {name}"
        out[key] = _rounds_throughput(f"{len(cells)} cells {', '.join('/'.join(map(str, c)) for c in cells)}, "
                                      f"GA {map_cfg.population} x {map_cfg.generations} each", sims, t, cores)
        out[key]["driven_hours_per_cpu_second"] = hours / out[key]["cpu_seconds"]
    return out


def _rounds_throughput(budget: str, simulations: int, times: list[tuple[float, float]], cores: int) -> dict:
    """Throughput of the fastest of several rounds ``(cpu, wall)`` (the one other load inflated least), with the
    median CPU time beside it."""
    cpu, wall = min(c for c, _ in times), min(w for _, w in times)
    return {"budget": f"{budget}; fastest of {len(times)} interleaved rounds", "simulations": simulations,
            "cpu_seconds": cpu, "cpu_seconds_median": statistics.median(c for c, _ in times), "wall_seconds": wall,
            "cores": cores, "simulations_per_second_per_core": simulations / cpu,
            "simulations_per_wall_second": simulations / wall}


def _without_batch(fn):
    """``fn`` without its batch form: an executor maps it one item at a time."""
    return lambda item: fn(item)


def _throughput(budget: str, simulations: int, cpu0: float, wall0: float) -> dict:
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    return {"budget": budget, "simulations": simulations, "cpu_seconds": cpu, "wall_seconds": wall, "cores": 1,
            "simulations_per_second_per_core": simulations / cpu,
            "simulations_per_wall_second": simulations / wall}


# 6 ---------------------------------------------------------------------------------------------
#: The start-up processes, each against a bare ``import numpy`` process.
STARTUP = {
    'python -c "import numpy"': ["-c", "import numpy"],
    "evtms --version": ["-m", "evtms", "--version"],
    "evtms simulate --season winter --json": ["-m", "evtms", "simulate", "--season", "winter", "--json"],
}
STARTUP_BASE = 'python -c "import numpy"'


def startup(runs: int) -> dict:
    """Median wall time of ``runs`` processes of each :data:`STARTUP` command, in interleaved rounds (one process
    of each per round, so all see the same load), with warm caches and bytecode present for every module: evtms's
    package is byte-compiled first (``compileall``) and the processes run with ``PYTHONDONTWRITEBYTECODE`` unset,
    after one untimed process each, as on a user's machine (the variable would make every process compile evtms's
    sources again, about 0.5 s)."""
    env = _measure.child_env()
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    package = Path(evtms.__file__).resolve().parent
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(package)], check=True, env=env,
                   stdout=subprocess.DEVNULL)
    cmds = {name: [sys.executable, *args] for name, args in STARTUP.items()}
    load_start = _measure.load()
    for cmd in cmds.values():
        _measure.wall(cmd, env)  # warm: caches, bytecode of whatever compileall did not reach
    times: dict[str, list[float]] = {name: [] for name in cmds}
    for _ in range(runs):
        for name, cmd in cmds.items():
            times[name].append(_measure.wall(cmd, env))
    base = statistics.median(times[STARTUP_BASE])
    out = {name: {"median_seconds": statistics.median(t), "min_seconds": min(t), "max_seconds": max(t), "runs": runs,
                  "ratio_to_numpy_import": statistics.median(t) / base} for name, t in times.items()}
    out["conditions"] = {"bytecode": "present for every module (compileall of evtms; PYTHONDONTWRITEBYTECODE unset)",
                         "rounds": "interleaved, one process of each command per round",
                         "load_start": load_start, "load_end": _measure.load()}
    return out


# 7 ---------------------------------------------------------------------------------------------
def batches(size: int, rounds: int = 3) -> dict:
    """simulate_many of a GA-like batch on 1 and all threads against a loop of simulate calls."""
    half = size // 2
    scenarios = ([evtms.Scenario(season="winter", whr="S1", temp_whr_on_celsius=30.0 + 0.8 * i,
                                 temp_whr_off_celsius=5.0 + 0.2 * i) for i in range(half)]
                 + [evtms.Scenario(season="winter", whr="S2", q_whr_watts=100.0 + 550.0 * i / max(1, size - half))
                    for i in range(size - half)])
    threads = _measure.machine()["nproc"]
    evtms.simulate(scenarios[0])
    evtms.simulate_many(scenarios[:2])  # compiled code and traces loaded
    runs = {"loop of simulate": lambda: [evtms.simulate(x) for x in scenarios],
            "simulate_many, 1 thread": lambda: evtms.simulate_many(scenarios, threads=1),
            f"simulate_many, {threads} threads": lambda: evtms.simulate_many(scenarios, threads=threads)}
    times: dict = {k: [] for k in runs}
    for _ in range(rounds):
        for k, fn in runs.items():
            times[k].append(_time(fn))
    out: dict = {"batch": size, "rounds": rounds, "runs": {}}
    base = statistics.median(w for _, w in times["loop of simulate"])
    for k, t in times.items():
        wall = statistics.median(w for _, w in t)
        cpu = statistics.median(c for c, _ in t)
        out["runs"][k] = {"wall_seconds": wall, "cpu_seconds": cpu, "simulations_per_wall_second": size / wall,
                          "simulations_per_cpu_second": size / cpu, "throughput_over_loop": base / wall}
    return out


# optional --------------------------------------------------------------------------------------
def exact_path() -> dict:
    """The tabulated refrigerant path against the exact CoolProp path (same compiled solver)."""
    out = {}
    for name in (REFERENCE, "summer"):
        sc = CASES[name]
        fast = evtms.simulate(sc).summary["energy_tms_joules"]
        evtms.simulate(sc, thermal={"exact": True})
        cpu, wall = _time(lambda: evtms.simulate(sc, thermal={"exact": True}))
        exact = evtms.simulate(sc, thermal={"exact": True}).summary["energy_tms_joules"]
        out[name] = {"energy_tms_table_joules": fast, "energy_tms_exact_joules": exact,
                     "difference_percent": 100.0 * (fast / exact - 1.0), "exact_run_cpu_seconds": cpu,
                     "exact_run_wall_seconds": wall}
    return out


def year() -> dict:
    """A simulated year (Greensboro, Model 3 SR, S0, the default schedule): in-process with warm caches, and as a
    whole ``evtms year --json`` process (its drive traces cached by the in-process runs)."""
    first_cpu, first_wall = _time(lambda: simulate_year("greensboro"))  # builds the missing drive traces
    cpu, wall = _time(lambda: simulate_year("greensboro"))
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "evtms", "year", "--weather", "greensboro", "--json"], check=True,
                   capture_output=True)
    process_wall = time.perf_counter() - t0
    return {"first_cpu_seconds": first_cpu, "first_wall_seconds": first_wall, "warm_cpu_seconds": cpu,
            "warm_wall_seconds": wall, "process_wall_seconds": process_wall}


def explorer(changes: int) -> dict:
    """Redraw times of the explorer after control changes (model and total, medians), warm caches."""
    from evtms.app.explorer import Explorer

    app = Explorer()  # compiled code, the start scenario, the presets and the figure's first layout
    c = app.controls
    c["whr"].value = "S2"
    c["whr"].value = "S0"  # the S0/S2 bar layouts drawn once
    figure = app.plot.figure
    steps = []  # (control, value): scenarios not seen before, on the start's drive trace
    for i in range(changes):
        steps.append(("occupants", 1 + (i + 1) % 5) if i % 3 == 0 else
                     ("solar_diffuse_watts_per_square_meter", 150.0 + 25.0 * i) if i % 3 == 1 else
                     ("battery_policy", ("cold-only", "paper")[(i // 3) % 2]))
    ambient = [-5.0 - 1.0 * (i + 1) for i in range(changes)]

    def run(controls: list[tuple[str, object]]) -> dict:
        model, total, callback = [], [], []
        layouts = app.plot.layouts
        for name, value in controls:
            t0 = time.perf_counter()
            c[name].value = value
            callback.append(time.perf_counter() - t0)
            model.append(app.timings["model"])
            total.append(app.timings["total"])
        return {"changes": len(controls), "model_median_ms": 1e3 * statistics.median(model),
                "total_median_ms": 1e3 * statistics.median(total), "total_max_ms": 1e3 * max(total),
                "callback_median_ms": 1e3 * statistics.median(callback),
                "figure_median_ms": 1e3 * statistics.median(t - m for t, m in zip(total, model)),
                "layouts": app.plot.layouts - layouts}

    out = {"controls": run(steps)}
    c["occupants"].value, c["battery_policy"].value = 1, "paper"
    out["ambient"] = run([("temp_amb_celsius", t) for t in ambient])
    out["same_figure"] = app.plot.figure is figure
    return out


# report ----------------------------------------------------------------------------------------
def _table(rows: list[tuple], head: tuple) -> list[str]:
    w = [max(len(str(x)) for x in col) for col in zip(head, *rows)]
    fmt = lambda r: "   " + "  ".join(str(x).ljust(w[i]) if i == 0 else str(x).rjust(w[i]) for i, x in enumerate(r))
    return [fmt(head), "   " + "  ".join("-" * n for n in w), *map(fmt, rows)]


def report(res: dict) -> str:
    m = res["machine"]
    lines = [f"machine: {m['nproc']} cores, {m['cpu_model']}, Python {m['python']}, "
             + ", ".join(f"{k} {v}" for k, v in m["versions"].items()),
             f"load average (1, 5, 15 min): start {res['load_start']}, end {res['load_end']}"]
    if "warm" in res:
        lines += ["", "1. warm evtms.simulate (trace, refrigerant table and compiled loop cached)"]
        lines += _table([(k, f"{v['median_ms']:.2f}", f"{v['min_ms']:.2f}", f"{v['wall_median_ms']:.2f}", v["runs"])
                         for k, v in res["warm"].items()], ("case", "median ms", "min ms", "wall median ms", "runs"))
    if "fastsim" in res:
        f = res["fastsim"]
        lines += ["", f"2. evtms against FASTSim 3's thermal models ({f['case']}; {f['pairs']} interleaved rounds)"]
        rows = [("FASTSim, thermal models on (powertrain + thermal)", f["fastsim_thermal_on"]),
                ("FASTSim, thermal models off (powertrain only)", f["fastsim_thermal_off"]),
                ("FASTSim thermal increment (on - off, paired)", f["fastsim_thermal_increment"]),
                (f"evtms {REFERENCE} warm run (thermal layer on a cached trace)", f["evtms"])]
        lines += _table([(k, f"{v['median_ms']:.1f}", f"{v['q1_ms']:.1f} - {v['q3_ms']:.1f}", f"{v['min_ms']:.1f}",
                          f"{v['wall_median_ms']:.1f}") for k, v in rows],
                        ("run", "median ms", "quartiles ms", "min ms", "wall median ms"))
        r, (rlo, rhi) = f["ratio_evtms_to_fastsim_thermal_increment"], f["ratio_evtms_to_fastsim_thermal_increment_95_interval"]
        ilo, ihi = f["fastsim_thermal_increment_median_95_interval_ms"]
        lines += [f"   median increment {f['fastsim_thermal_increment']['median_ms']:.1f} ms, "
                  f"95 % interval {ilo:.1f} - {ihi:.1f} ms",
                  (f"   like with like: evtms / FASTSim thermal increment = {r:.3f} (medians; "
                   + (f"{rlo:.2f} - {rhi:.2f}" if rlo and rhi else f"from {rlo:.2f}, no upper bound")
                   + " over the increment's interval)") if r else
                  "   like with like: the median increment is not above the noise (ratio not defined)",
                  f"   evtms / full FASTSim thermal run (powertrain + thermal, unlike work) = "
                  f"{f['ratio_evtms_to_full_fastsim_thermal_run']:.3f}",
                  f"   the thermal increment is {100 * f['increment_share_of_full_run']:.0f} % of FASTSim's full run",
                  "   page faults per run (median): " + ", ".join(
                      f"{k.replace('_', ' ')} {v:.0f}" for k, v in f["page_faults_median"].items())]
        per = [r for r in f.get("ratio_per_process", []) if r]
        if len(per) > 1:
            lines += [f"   the ratio in {len(per)} processes (each its own memory layout): "
                      + ", ".join(f"{r:.3f}" for r in per) + f"; median {statistics.median(per):.3f}"]
    if "per_step" in res:
        p = res["per_step"]
        lines += ["", f"3. per step ({p['case']}, {p['steps']} steps, {p['columns']} stored columns)",
                  f"   compiled loop cosim._loop    {p['loop']['median_ms']:7.2f} ms  "
                  f"{p['loop_us_per_step']:.2f} us/step (min {p['loop_min_us_per_step']:.2f})",
                  f"   passive no-TMS reference     {p['passive_reference']['median_ms']:7.2f} ms",
                  f"   whole evtms.simulate         {p['simulate']['median_ms']:7.2f} ms  "
                  f"{p['simulate_us_per_step']:.2f} us/step (its no-TMS reference cached, as in a GA)",
                  f"   simulate / loop = {p['simulate_over_loop']:.2f}; wrapper share {100 * p['wrapper_share']:.0f} %",
                  f"   with the reference computed  {p['simulate_reference_computed']['median_ms']:7.2f} ms  "
                  f"simulate / loop = {p['simulate_reference_computed_over_loop']:.2f} (a new drive, ambient or pack)"]
    if "memory" in res:
        lines += ["", "4. peak resident memory, one fresh process per figure (its own VmHWM at exit)"]
        lines += _table([(k, f"{v['self_peak_mb']:.0f}", "-" if v["gnu_time_peak_mb"] is None else
                          f"{v['gnu_time_peak_mb']:.0f}") for k, v in res["memory"].items()],
                        ("process", "MB (self)", "MB (/usr/bin/time -v)"))
    if "campaigns" in res:
        lines += ["", "5. campaign throughput (simulations per second per core)"]
        lines += _table([(k, v["simulations"], "-" if v["cpu_seconds"] is None else f"{v['cpu_seconds']:.2f}",
                          f"{v['wall_seconds']:.2f}", f"{v['simulations_per_second_per_core']:.1f}",
                          f"{v['simulations_per_wall_second']:.1f}") for k, v in res["campaigns"].items()],
                        ("campaign", "simulations", "CPU s", "wall s", "sim/s per core (CPU)", "sim/s (wall)"))
        lines += [f"   {k}: {v['budget']}" for k, v in res["campaigns"].items()]
    if "startup" in res:
        st = res["startup"]
        c = st["conditions"]
        lines += ["", f"6. process start-up, warm caches, bytecode {c['bytecode']}; median of {st[STARTUP_BASE]['runs']} "
                      f"processes each, {c['rounds']} (load {c['load_start']} to {c['load_end']})"]
        lines += _table([(k, f"{st[k]['median_seconds']:.2f}", f"{st[k]['min_seconds']:.2f}",
                          f"{st[k]['ratio_to_numpy_import']:.1f}") for k in STARTUP],
                        ("process", "median s", "min s", "x numpy import"))
        lines += [f"   {k} / {STARTUP_BASE} = {st[k]['ratio_to_numpy_import']:.2f}" for k in STARTUP if k != STARTUP_BASE]
    if "many" in res:
        b = res["many"]
        lines += ["", f"7. batches: {b['batch']} GA-like winter scenarios (S1, S2), median of {b['rounds']} interleaved rounds"]
        lines += _table([(k, f"{v['wall_seconds']:.2f}", f"{v['cpu_seconds']:.2f}",
                          f"{v['simulations_per_wall_second']:.1f}", f"{v['simulations_per_cpu_second']:.1f}",
                          f"{v['throughput_over_loop']:.2f}") for k, v in b["runs"].items()],
                        ("run", "wall s", "CPU s", "sim/s (wall)", "sim/s per CPU s", "x loop (wall)"))
    if "exact" in res:
        lines += ["", "8. tabulated against exact CoolProp path (TMS energy)"]
        lines += [f"   {k:10s} difference {v['difference_percent']:+.4f} %, exact run {v['exact_run_cpu_seconds']:.2f} s CPU"
                  for k, v in res["exact"].items()]
    if "year" in res:
        y = res["year"]
        lines += ["", "9. a simulated year (Greensboro, S0, 574 trips, humid air, parking)",
                  f"   first in this process (builds missing traces) {y['first_cpu_seconds']:.1f} s CPU, "
                  f"{y['first_wall_seconds']:.1f} s wall; warm {y['warm_cpu_seconds']:.1f} s CPU, "
                  f"{y['warm_wall_seconds']:.1f} s wall; whole `evtms year --json` process {y['process_wall_seconds']:.1f} s wall"]
    if "explorer" in res:
        e = res["explorer"]
        lines += ["", "10. explorer redraw after a control change (no browser; medians; model = the simulate calls)"]
        lines += _table([(k, v["changes"], f"{v['model_median_ms']:.0f}", f"{v['figure_median_ms']:.0f}",
                          f"{v['total_median_ms']:.0f}", f"{v['total_max_ms']:.0f}", v["layouts"])
                         for k, v in ((k, e[k]) for k in ("controls", "ambient"))],
                        ("changes of", "n", "model ms", "figure+labels ms", "total ms", "max total ms",
                         "axes redrawn"))
        lines += [f"   the same matplotlib figure throughout: {e['same_figure']}"]
    return "\n".join(lines)


SECTIONS = ("warm", "fastsim", "per_step", "memory", "campaigns", "startup", "many")
OPTIONAL = ("exact", "year", "explorer")  # run only when named in --only


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=30, help="timed warm runs per case and for the loop (default 30)")
    ap.add_argument("--pairs", type=int, default=40, help="interleaved rounds against FASTSim (default 40)")
    ap.add_argument("--processes", type=int, default=5, help="processes per start-up figure (default 5)")
    ap.add_argument("--fastsim-processes", type=int, default=3,
                    help="processes that each measure the ratio to FASTSim's thermal increment (default 3)")
    ap.add_argument("--ga", type=int, nargs=2, default=(10, 3), metavar=("POPULATION", "GENERATIONS"),
                    help="GA budget of the throughput figures (default 10 3)")
    ap.add_argument("--gsa-points", type=int, default=8, help="Monte Carlo points (default 8: 32 simulations)")
    ap.add_argument("--map-cells", type=int, default=2,
                    help="WHR map cells, 1 to 4 (default 2; the fourth is a warm cell of 6 h drives)")
    ap.add_argument("--campaign-rounds", type=int, default=3,
                    help="interleaved rounds of the GSA chunk and the map cells, each path (default 3; the fastest "
                         "is reported)")
    ap.add_argument("--batch", type=int, default=32, help="scenarios of the simulate_many batch (default 32)")
    ap.add_argument("--changes", type=int, default=10, help="control changes of the explorer figure (default 10)")
    ap.add_argument("--workers", type=int, default=1, help="also run the GA on a pool of this many processes")
    ap.add_argument("--only", nargs="+", choices=SECTIONS + OPTIONAL, default=SECTIONS,
                    help="sections to run (default all but 'exact', the tabulated against the exact CoolProp path)")
    ap.add_argument("--json", action="store_true", help="print the figures as one JSON object instead of the table")
    args = ap.parse_args()

    res: dict = {"machine": _measure.machine(), "load_start": _measure.load()}
    t0 = time.perf_counter()
    steps = {
        "warm": lambda: warm_runs(args.runs),
        "fastsim": lambda: against_fastsim_processes(args.pairs, args.fastsim_processes),
        "per_step": lambda: per_step(args.runs),
        "memory": memory,
        "campaigns": lambda: campaigns(args.ga[0], args.ga[1], args.gsa_points, args.map_cells, args.workers,
                                       args.campaign_rounds),
        "startup": lambda: startup(args.processes),
        "many": lambda: batches(args.batch),
        "exact": exact_path,
        "year": year,
        "explorer": lambda: explorer(args.changes),
    }
    for name in SECTIONS + OPTIONAL:
        if name in args.only:
            _log(f"[bench] {name} (load {_measure.load()[0]})")
            res[name] = steps[name]()
    res["load_end"] = _measure.load()
    res["wall_seconds"] = time.perf_counter() - t0
    if args.json:
        json.dump(res, sys.stdout, indent=1, default=str)
        print()
    else:
        print(report(res))
        print(f"\n(bench wall time {res['wall_seconds']:.0f} s)")


if __name__ == "__main__":
    main()
