"""Shared measuring tools of the benchmark scripts: machine, load, child processes and their own peak memory."""
from __future__ import annotations

import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent

# Code a fresh interpreter runs first: at exit it writes its own peak resident set (kB) to stderr.
# The peak is the high-water mark of the process's own address space, ``VmHWM`` of /proc/self/status.
# ``getrusage(RUSAGE_SELF).ru_maxrss`` is not used where /proc is there: on Linux it survives execve,
# so a child started by fork (or vfork) + exec from a large parent reports at least the parent's
# resident set at fork (a child of a 250 MB benchmark process then reports 250 MB for
# ``import numpy``), as RUSAGE_CHILDREN of the parent does.
_AT_EXIT = (
    "import atexit, resource, sys\n"
    "def _peak_kb():\n"
    "    try:\n"
    "        with open('/proc/self/status') as f:\n"
    "            return int(next(l for l in f if l.startswith('VmHWM:')).split()[1])\n"
    "    except (OSError, StopIteration, ValueError):\n"
    "        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss\n"
    "atexit.register(lambda: sys.stderr.write('\\nEVTMS_PEAK_KB %d\\n' % _peak_kb()))\n"
)
# The same, then the module runs as ``python -m <module> args`` would.
_SELF_PEAK = _AT_EXIT + (
    "import runpy\n"
    "mod, sys.argv = sys.argv[1], sys.argv[1:]\n"
    "runpy.run_module(mod, run_name='__main__', alter_sys=True)\n"
)


def machine() -> dict:
    """Cores, CPU model, Python and the versions that set the speed."""
    model = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    versions = {}
    for name in ("numpy", "numba", "fastsim", "CoolProp"):
        try:
            from importlib.metadata import version

            versions[name] = version(name)
        except Exception:  # not installed
            versions[name] = None
    return {"nproc": os.cpu_count(), "cpu_model": model, "python": platform.python_version(),
            "platform": platform.platform(), "versions": versions}


def load() -> list[float]:
    """1, 5 and 15 minute load averages."""
    return [round(x, 2) for x in os.getloadavg()]


def child_env(**extra: str) -> dict:
    """The environment of a child process: this checkout first on the path."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), *filter(None, [env.get("PYTHONPATH")])])
    env.update(extra)
    return env


def wall(cmd: list[str], env: dict | None = None, timeout: float | None = None) -> float:
    """Wall time (s) of one child process; its output is discarded, a failure raises."""
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env or child_env(),
                   timeout=timeout, cwd=REPO)
    return time.perf_counter() - t0


def median_wall(cmd: list[str], runs: int, warm: bool = True, env: dict | None = None) -> dict:
    """Median, minimum and maximum wall time of ``runs`` processes (after one untimed run when ``warm``)."""
    if warm:
        wall(cmd, env)
    times = [wall(cmd, env) for _ in range(runs)]
    return {"median_seconds": statistics.median(times), "min_seconds": min(times), "max_seconds": max(times),
            "runs": runs}


def peak_memory_mb(args: list[str], env: dict | None = None) -> float:
    """Peak resident memory (MB) of a fresh ``python -m <module> ...`` or ``python -c <code>`` process, read
    by the process itself at exit (its own high-water mark, see ``_AT_EXIT``)."""
    if args[0] == "-c":
        cmd = [sys.executable, "-c", _AT_EXIT + args[1]]
    else:
        cmd = [sys.executable, "-c", _SELF_PEAK, *args]
    p = subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                       env=env or child_env(), cwd=REPO)
    line = [x for x in p.stderr.splitlines() if x.startswith("EVTMS_PEAK_KB ")][-1]
    return int(line.split()[1]) / 1024.0


def gnu_time_peak_mb(cmd: list[str], env: dict | None = None) -> float | None:
    """Peak resident memory (MB) of ``cmd`` from ``/usr/bin/time -v`` (None where it is missing)."""
    if not Path("/usr/bin/time").is_file():
        return None
    p = subprocess.run(["/usr/bin/time", "-v", *cmd], check=True, stdout=subprocess.DEVNULL,
                       stderr=subprocess.PIPE, text=True, env=env or child_env(), cwd=REPO)
    for line in p.stderr.splitlines():
        if "Maximum resident set size" in line:
            return int(line.rsplit(":", 1)[1]) / 1024.0
    return None


def loop_arguments(scenario) -> tuple:
    """``(drive, conditions, constants, out, pid)``: the arguments ``evtms.simulate(scenario)`` passes the compiled
    loop ``cosim._loop``, taken from its call of ``cosim._run_one``."""
    from evtms import simulate
    from evtms.model import cosim

    captured = {}
    original_run = cosim._run_one

    def capture_run(*args):
        captured["run"] = args
        return original_run(*args)

    cosim._run_one = capture_run
    try:
        simulate(scenario)
    finally:
        cosim._run_one = original_run
    if set(captured) != {"run"}:
        raise SystemExit("bench: evtms.simulate no longer calls cosim._run_one from Python; update "
                         "loop_arguments() to take the arguments of the compiled loop it calls")
    drive, conditions, consts = captured["run"][:3]
    out, pid = captured["run"][9:11]
    return drive, conditions, consts, out, pid
