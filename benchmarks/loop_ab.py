"""The compiled loop of two or more source trees against each other, in interleaved processes.

Usage: ``.venv/bin/python benchmarks/loop_ab.py TREE [TREE ...] [--rounds 5] [--blocks 40] [--season winter]``

Each TREE is a folder holding an ``evtms`` package (this checkout, or ``git worktree add /tmp/before <commit>``).
Every round starts one fresh process per tree, in turn, each with the tree first on ``sys.path`` and a compiled
cache of its own (``EVTMS_CACHE_DIR`` under the system's temporary folder, kept between runs so that only the
first round compiles); the process times ``cosim._loop`` on the arguments ``evtms.simulate`` passes it (S0,
2 x WLTC, the season's default weather: winter unless ``--season summer``) in blocks of 20 calls and reports the
fastest and the median block in microseconds per step (CPU time).  A process's memory layout moves its figure by
a few per cent, so compare the fastest blocks over several rounds, not one process.  The first round's
processes, which compile, are not counted.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _measure  # noqa: E402  (the benchmarks' own helpers, next to this file)

#: What each process runs: the loop on simulate's own arguments, in blocks.
_CHILD = r"""
import json, statistics, sys, time
sys.path.insert(0, sys.argv[2])
import _measure
import evtms
from evtms.model import cosim
blocks = int(sys.argv[1])
drive, conditions, consts, out, pid = _measure.loop_arguments(evtms.Scenario(season=sys.argv[3]))
steps = drive.time_seconds.shape[0]
cosim._loop(drive, conditions, consts, out, pid)
per_step = []
for _ in range(blocks):
    start = time.process_time()
    for _ in range(20):
        cosim._loop(drive, conditions, consts, out, pid)
    per_step.append((time.process_time() - start) / 20 / steps * 1e6)
print(json.dumps({"evtms": evtms.__file__, "min": min(per_step), "median": statistics.median(per_step)}))
"""


def _run(tree: Path, blocks: int, season: str) -> dict:
    key = hashlib.sha256(str(tree).encode()).hexdigest()[:12]
    env = _measure.child_env(PYTHONPATH=str(tree),
                             EVTMS_CACHE_DIR=str(Path(tempfile.gettempdir()) / f"evtms-loop-ab-{key}"))
    here = str(Path(__file__).resolve().parent)
    done = subprocess.run([sys.executable, "-c", _CHILD, str(blocks), here, season], env=env, cwd=tree,
                          capture_output=True, text=True, check=True)  # cwd: "-c" puts the working folder first on the path
    result = json.loads(done.stdout.strip().splitlines()[-1])
    if Path(result["evtms"]).resolve().parent.parent != tree:
        raise SystemExit(f"loop_ab: {tree} did not provide the evtms that ran ({result['evtms']})")
    return result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("trees", nargs="+", type=Path, help="folders each holding an evtms package")
    ap.add_argument("--rounds", type=int, default=5, help="counted rounds of one process per tree (default 5)")
    ap.add_argument("--blocks", type=int, default=40, help="blocks of 20 loop calls per process (default 40)")
    ap.add_argument("--season", choices=("winter", "summer"), default="winter",
                    help="the scenario whose loop is timed (default winter)")
    args = ap.parse_args()
    trees = [t.resolve() for t in args.trees]
    for t in trees:
        if not (t / "evtms" / "__init__.py").is_file():
            raise SystemExit(f"loop_ab: {t} holds no evtms package")
    print(f"[loop_ab] compiling or loading each tree once (load {_measure.load()[0]})", file=sys.stderr, flush=True)
    for t in trees:
        _run(t, 1, args.season)
    found: dict[Path, list[dict]] = {t: [] for t in trees}
    load0 = _measure.load()
    for r in range(args.rounds):
        print(f"[loop_ab] round {r + 1} of {args.rounds} (load {_measure.load()[0]})", file=sys.stderr, flush=True)
        for t in trees:
            found[t].append(_run(t, args.blocks, args.season))
    print(f"load average (1, 5, 15 min): start {load0}, end {_measure.load()}")
    print(f"{'tree':<50}  fastest block us/step per process  median of the fastest  median block")
    for t, rows in found.items():
        fastest = sorted(round(x["min"], 3) for x in rows)
        print(f"{str(t):<50}  {' '.join(f'{v:.3f}' for v in fastest)}  {statistics.median(fastest):.3f}"
              f"  {statistics.median(x['median'] for x in rows):.3f}")


if __name__ == "__main__":
    main()
