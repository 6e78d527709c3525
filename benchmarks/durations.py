"""Durations of the commands README's quick start and the Makefile state, measured on this machine.

Usage: ``.venv/bin/python benchmarks/durations.py [--include-reproduce] [--include-full-reproduce]
[--install-seconds S] [--make-test-seconds S | --make-test-log FILE] [--json]``

Measured, each as a whole process of this checkout (``python -m evtms``), with the load average
before each command:

* the first process after a source change: ``evtms simulate --season winter --json`` with an empty
  private cache (``XDG_CACHE_HOME`` a new temporary folder, ``EVTMS_CACHE_DIR`` and
  ``NUMBA_CACHE_DIR`` unset), so that it compiles the model with numba and builds the drive trace
  and the R134a table; then a second process on that cache (loads the compiled code);
* the quick-start commands with the user's warm cache, ``evtms --help`` and ``evtms --version``;
* ``evtms optimize --whr S1 --t-amb -5`` at its default budget (the paper's 50 x 40);
* ``evtms reproduce --quick`` (and the quick start's ``--only 00``) only with ``--include-reproduce``,
  and ``evtms reproduce`` at full budgets (what ``make reproduce`` runs; outputs to a temporary
  folder) only with ``--include-full-reproduce``: they take minutes.

Not run here: the install (``make install``) and ``make test``; give their durations with
``--install-seconds`` and ``--make-test-seconds`` (or ``--make-test-log``, a saved pytest output whose
last line reads ``... passed ... in 250.31s``), else they are listed as not measured.
"""
from __future__ import annotations

import argparse
import json
import re
import shutil
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _measure  # noqa: E402  (the benchmarks' own helpers, next to this file)

#: What README and the Makefile state for each measured command (checked by hand against the text).
STATED = {
    "first process (compile, trace, table)": "README: 20.3 s at load 0.9 (103 s at load 2-3.6 on an earlier machine)",
    "second process (loads the compiled code)": "README: 0.2 s at load 0.7 (7 s at load 3-4 earlier)",
    "evtms --version": "README: 0.03 s (0.1-0.2 s earlier)",
    "evtms optimize --whr S1 --t-amb -5": "README: 0.9 s at load 0.7 (48-49 s at load 3.9-6.4 earlier)",
    "evtms reproduce --quick": "README: 38 s at load 0.7; 157 s on two quiet cores of an earlier machine, 251-439 s at load 2.0-7.6",
    "evtms reproduce (make reproduce)": "README: 1.4 min, Makefile: 1.5 min on two quiet cores (25-35 min at load 2-5 on an earlier machine)",
    "install (make install)": "README: 2.4 min on a fresh clone (pip cache cold); Makefile: typically 2 minutes",
    "make test": "README: 3.9 min (4.4 min with the install, caches warm); 19-21.6 min on an earlier machine",
}


def _evtms(*args: str) -> list[str]:
    return [sys.executable, "-m", "evtms", *args]


def _pytest_seconds(path: str) -> float:
    text = Path(path).read_text(encoding="utf-8", errors="replace")
    found = re.findall(r"\bin ([0-9]+(?:\.[0-9]+)?)s\b", text)
    if not found:
        raise SystemExit(f"{path}: no pytest summary line ('... in 123.45s') found")
    return float(found[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--include-reproduce", action="store_true",
                    help="also time `evtms reproduce --quick` and `--quick --only 00` (minutes)")
    ap.add_argument("--include-full-reproduce", action="store_true",
                    help="also time `evtms reproduce` at full budgets into a temporary folder (many minutes)")
    ap.add_argument("--no-compile", action="store_true", help="skip the first-compile measurement (1-3 min)")
    ap.add_argument("--no-optimize", action="store_true", help="skip the 50 x 40 GA")
    ap.add_argument("--install-seconds", type=float, help="measured duration of `make install` on a fresh checkout")
    ap.add_argument("--make-test-seconds", type=float, help="measured duration of `make test`")
    ap.add_argument("--make-test-log", help="saved output of `make test` (its pytest summary line is read)")
    ap.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    args = ap.parse_args()

    rows: list[dict] = []
    tmp = Path(tempfile.mkdtemp(prefix="evtms-durations-"))

    def measure(name: str, cmd: list[str], env: dict | None = None) -> None:
        before = _measure.load()
        print(f"[durations] {name} (load {before[0]})", file=sys.stderr, flush=True)
        t = _measure.wall(cmd, env)
        rows.append({"command": name, "seconds": t, "load_before": before, "load_after": _measure.load(),
                     "stated": STATED.get(name, "")})

    def given(name: str, seconds: float | None, how: str) -> None:
        rows.append({"command": name, "seconds": seconds, "load_before": None, "load_after": None,
                     "stated": STATED.get(name, ""), "note": how})

    start = _measure.load()
    if not args.no_compile:
        cold = _measure.child_env(XDG_CACHE_HOME=str(tmp / "cache"))
        for k in ("EVTMS_CACHE_DIR", "NUMBA_CACHE_DIR"):
            cold.pop(k, None)
        winter = _evtms("simulate", "--season", "winter", "--json")
        measure("first process (compile, trace, table)", winter, cold)
        measure("second process (loads the compiled code)", winter, cold)
    _measure.wall(_evtms("simulate", "--season", "winter", "--json"))  # the user's cache is warm
    quick_start = [
        ("evtms --version", _evtms("--version")),
        ("evtms --help", _evtms("--help")),
        ("evtms simulate --season off --json", _evtms("simulate", "--season", "off", "--json")),
        ("evtms simulate --season summer --json", _evtms("simulate", "--season", "summer", "--json")),
        ("evtms simulate --t-amb -10 --battery-policy cold-only",
         _evtms("simulate", "--t-amb", "-10", "--battery-policy", "cold-only")),
        ("evtms simulate --season winter --whr S1 --t-on 63.2 --t-off 11.4 --timeseries CSV",
         _evtms("simulate", "--season", "winter", "--whr", "S1", "--t-on", "63.2", "--t-off", "11.4",
                "--timeseries", str(tmp / "s1.csv"))),
        ("evtms sweep t-amb --values 25,30,35,40,45 --season summer",
         _evtms("sweep", "t-amb", "--values", "25,30,35,40,45", "--season", "summer")),
    ]
    for name, cmd in quick_start:
        measure(name, cmd)
    if not args.no_optimize:
        measure("evtms optimize --whr S1 --t-amb -5", _evtms("optimize", "--whr", "S1", "--t-amb", "-5"))
    if args.include_reproduce:
        measure("evtms reproduce --quick --only 00", _evtms("reproduce", "--quick", "--only", "00",
                                                            "--out", str(tmp / "only00")))
        measure("evtms reproduce --quick", _evtms("reproduce", "--quick", "--out", str(tmp / "quick")))
    else:
        given("evtms reproduce --quick", None, "not run (--include-reproduce)")
    if args.include_full_reproduce:
        measure("evtms reproduce (make reproduce)", _evtms("reproduce", "--out", str(tmp / "full")))
    else:
        given("evtms reproduce (make reproduce)", None, "not run (--include-full-reproduce)")
    given("install (make install)", args.install_seconds,
          "given (--install-seconds)" if args.install_seconds is not None else "not measured (--install-seconds)")
    if args.make_test_log:
        given("make test", _pytest_seconds(args.make_test_log), f"pytest summary of {args.make_test_log}")
    else:
        given("make test", args.make_test_seconds, "given (--make-test-seconds)" if args.make_test_seconds is not None
              else "not measured (--make-test-seconds or --make-test-log)")

    shutil.rmtree(tmp, ignore_errors=True)  # the private compile cache and the scratch outputs
    res = {"machine": _measure.machine(), "load_start": start, "load_end": _measure.load(), "durations": rows}
    if args.json:
        json.dump(res, sys.stdout, indent=1)
        print()
        return
    m = res["machine"]
    print(f"machine: {m['nproc']} cores, {m['cpu_model']}, Python {m['python']}")
    print(f"load average (1, 5, 15 min): start {res['load_start']}, end {res['load_end']}")
    w = max(len(r["command"]) for r in rows)
    print(f"   {'command':{w}s}  {'seconds':>8s}  {'load (1 min) before':>19s}  stated / note")
    for r in rows:
        sec = "-" if r["seconds"] is None else f"{r['seconds']:.1f}"
        ld = "-" if r["load_before"] is None else f"{r['load_before'][0]:.2f}"
        note = "; ".join(x for x in (r["stated"], r.get("note", "")) if x)
        print(f"   {r['command']:{w}s}  {sec:>8s}  {ld:>19s}  {note}")


if __name__ == "__main__":
    main()
