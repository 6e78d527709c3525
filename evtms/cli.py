"""Command line: ``evtms simulate`` and ``evtms reproduce``.

Bad input exits with status 2 and one line naming the flag and its
allowed range; no traceback, and no partial output file is left behind.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys

from evtms import outputs
from evtms.cycles import CYCLES
from evtms.parameters import ParameterError
from evtms.scenario import BOUNDS, SEASONS, WHR_STRATEGIES, FLAGS

__all__ = ["main", "build_parser"]

#: Sweepable flags (without "--") → Scenario field.
_SWEEP_FLAGS = {flag[2:]: name for name, flag in FLAGS.items() if name in BOUNDS and name not in ("repeats", "duration_seconds", "q_whr_watts")}


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are a single line and exit status 2."""

    def error(self, message: str):  # noqa: D401 - argparse API
        self.exit(2, f"{self.prog}: error: {message}\n")


def _number(name: str, integer: bool = False):
    lo, hi, unit = BOUNDS.get(name, (None, None, ""))
    flag = FLAGS[name]

    def convert(text: str):
        try:
            x = float(text)
        except ValueError:
            rng = f" in [{lo:g}, {hi:g}] {unit}".rstrip() if lo is not None else ""
            raise argparse.ArgumentTypeError(f"{flag}: expected a number{rng}, got {text!r}") from None
        if not math.isfinite(x):
            raise argparse.ArgumentTypeError(f"{flag}: expected a finite number, got {text!r}")
        if integer:
            if x != int(x):
                raise argparse.ArgumentTypeError(f"{flag}: expected a whole number, got {text!r}")
            return int(x)
        return x

    convert.__name__ = flag
    return convert


def _add_scenario_flags(s: argparse.ArgumentParser) -> None:
    """Flags that set the fields of :class:`evtms.Scenario`."""
    s.add_argument("--season", choices=SEASONS, default="off", help="off = thermal management off")
    s.add_argument("--t-amb", dest="temp_amb_celsius", type=_number("temp_amb_celsius"), help="ambient °C [-40, 55]")
    s.add_argument("--solar-direct", dest="solar_direct_watts_per_square_meter",
                   type=_number("solar_direct_watts_per_square_meter"), help="direct irradiance W/m2")
    s.add_argument("--solar-diffuse", dest="solar_diffuse_watts_per_square_meter",
                   type=_number("solar_diffuse_watts_per_square_meter"), help="diffuse irradiance W/m2")
    s.add_argument("--occupants", type=_number("occupants", integer=True), default=1, help="persons incl. driver")
    s.add_argument("--absorptivity", type=_number("absorptivity"), default=0.5, help="shell absorptivity [0, 1]")
    s.add_argument("--transmittance", type=_number("transmittance"), default=0.5, help="window transmittance [0, 1]")
    s.add_argument("--cycle", choices=CYCLES, default="wltc3b")
    s.add_argument("--repeats", type=_number("repeats", integer=True), default=2)
    s.add_argument("--duration", dest="duration_seconds", type=_number("duration_seconds"),
                   help="length of --cycle parked in s")
    s.add_argument("--vehicle", default="model3-sr", help="model3-sr, a FASTSim vehicle resource, or a YAML path")
    s.add_argument("--whr", choices=WHR_STRATEGIES, default="S0", help="winter waste-heat recovery strategy")
    s.add_argument("--t-on", dest="temp_whr_on_celsius", type=_number("temp_whr_on_celsius"), help="S1 T_on °C")
    s.add_argument("--t-off", dest="temp_whr_off_celsius", type=_number("temp_whr_off_celsius"), help="S1 T_off °C")
    s.add_argument("--q-whr", dest="q_whr_watts", type=_number("q_whr_watts"), help="S2 Q_whr W [100, 700]")


def build_parser() -> argparse.ArgumentParser:
    """The ``evtms`` argument parser."""
    p = _Parser(prog="evtms", description="EV vehicle/thermal-management co-simulation.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    s = sub.add_parser("simulate", help="run one scenario")
    _add_scenario_flags(s)
    s.add_argument("--json", action="store_true", help="print the summary as JSON")
    s.add_argument("--timeseries", metavar="PATH", help="write the time series as CSV")

    w = sub.add_parser("sweep", help="single-factor sensitivity sweep of one scenario flag")
    w.add_argument("parameter", choices=sorted(_SWEEP_FLAGS), help="flag to vary (without the leading --)")
    w.add_argument("--values", required=True, help="comma-separated values, e.g. 25,30,35,40")
    _add_scenario_flags(w)
    w.add_argument("--backend", choices=("serial", "processes", "dask"), default="processes")
    w.add_argument("--workers", type=int, help="worker processes (default: all cores)")
    w.add_argument("--csv", metavar="PATH", help="write the sweep table as CSV")
    w.add_argument("--json", action="store_true", help="print the sweep table as JSON records")

    o = sub.add_parser("optimize", help="genetic-algorithm tuning of a winter WHR strategy (DEAP eaSimple)")
    o.add_argument("--whr", choices=("S1", "S2"), required=True, help="S1: [T_on, T_off]; S2: [Q_whr]")
    o.add_argument("--t-amb", dest="temp_amb_celsius", type=_number("temp_amb_celsius"), default=-5.0,
                   help="ambient °C [-40, 55] (default -5)")
    o.add_argument("--population", type=int, default=50, help="individuals per generation (paper: 50)")
    o.add_argument("--generations", type=int, default=40, help="generations (paper: 40)")
    o.add_argument("--seed", type=int, default=0)
    o.add_argument("--objective", choices=("pwr_heat_pump_avg_watts", "pwr_tms_avg_watts"),
                   default="pwr_heat_pump_avg_watts", help="mean power to minimise (default: heat pump without PTC)")
    o.add_argument("--backend", choices=("serial", "processes", "dask"), default="processes")
    o.add_argument("--workers", type=int, help="worker processes (default: all cores)")
    o.add_argument("--history", metavar="PATH", help="write the per-generation statistics as CSV")
    o.add_argument("--json", action="store_true", help="print the result as JSON")

    r = sub.add_parser("reproduce", help="run the numbered notebooks with papermill")
    r.add_argument("--quick", action="store_true", help="small budgets (CI)")
    r.add_argument("--only", metavar="NN", action="append", help="only notebook NN (repeatable)")
    r.add_argument("--out", metavar="DIR", help="output root (default: the repository)")
    return p


def _print_summary(summary: dict) -> None:
    for key, value in summary.items():
        if key == "scenario":
            continue
        if isinstance(value, dict):
            inner = ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in value.items())
            print(f"{key:32s} {inner}")
        elif isinstance(value, float):
            print(f"{key:32s} {value:.6g}")
        else:
            print(f"{key:32s} {value}")


def _cmd_simulate(args) -> int:
    import warnings

    warnings.filterwarnings("ignore")
    from evtms.scenario import Scenario
    from evtms.simulation import simulate

    fields = {k: v for k, v in vars(args).items() if k not in ("command", "json", "timeseries")}
    scenario = Scenario(**fields)
    outputs.check_output_path(args.timeseries, "--timeseries")
    result = simulate(scenario)
    if args.timeseries:
        outputs.write_output(args.timeseries, lambda f: result.timeseries.to_csv(f, index=False))
    if args.json:
        print(json.dumps(result.summary, indent=2))
    else:
        _print_summary(result.summary)
    return 0


def _cmd_sweep(args) -> int:
    import warnings

    warnings.filterwarnings("ignore")
    from evtms.scenario import Scenario
    from evtms.powertrain import check_repeats
    from evtms.sensitivity import sweep

    field = _SWEEP_FLAGS[args.parameter]
    convert = _number(field, integer=field == "occupants")
    try:
        values = [convert(v) for v in args.values.split(",") if v.strip()]
    except argparse.ArgumentTypeError as exc:
        raise ParameterError(f"--values: {exc}") from None
    skip = ("command", "json", "csv", "parameter", "values", "backend", "workers")
    fields = {k: v for k, v in vars(args).items() if k not in skip}
    base = Scenario(**fields)
    outputs.check_output_path(args.csv, "--csv")
    check_repeats(base.vehicle, base.cycle, base.repeats)
    df = sweep(field, values, base, backend=args.backend, workers=args.workers, progress=sys.stderr.isatty())
    if args.csv:
        outputs.write_output(args.csv, lambda f: df.to_csv(f, index=False))
    if args.json:
        print(df.to_json(orient="records", indent=2))
    elif not args.csv:
        cols = [field, "range_miles", "range_reduction_percent", "pwr_total_watts", "load_total_watts"]
        print(df[[c for c in cols if c in df]].to_string(index=False))
    return 0


def _cmd_optimize(args) -> int:
    import warnings

    warnings.filterwarnings("ignore")
    from evtms.optimize import GAConfig, optimize_whr

    from evtms.parameters import check_range

    lo, hi, unit = BOUNDS["temp_amb_celsius"]
    check_range("--t-amb", args.temp_amb_celsius, lo, hi, unit)
    check_range("--population", args.population, 2, 100000)
    check_range("--generations", args.generations, 1, 100000)
    config = GAConfig(population=args.population, generations=args.generations, seed=args.seed)
    outputs.check_output_path(args.history, "--history")
    result = optimize_whr(args.whr, args.temp_amb_celsius, config, objective=args.objective,
                          backend=args.backend, workers=args.workers, progress=sys.stderr.isatty())
    if args.history:
        outputs.write_output(args.history, lambda f: result.generations.to_csv(f, index=False))
    row = {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in result.row().items()}
    if args.json:
        print(json.dumps(row, indent=2, default=float))
    else:
        for k, v in row.items():
            print(f"{k:28s} {v:.6g}" if isinstance(v, float) else f"{k:28s} {v}")
    return 0


def _cmd_reproduce(args) -> int:
    from evtms.reproduce import reproduce

    outputs.check_output_dir(args.out, "--out")
    reproduce(quick=args.quick, only=args.only, out=args.out)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``evtms`` console script."""
    outputs.install_signal_handlers()
    parser = build_parser()
    args = parser.parse_args(argv)
    outputs.reserve_stdout(args)  # an output file on standard output sends the summary to standard error
    try:
        if args.command == "simulate":
            return _cmd_simulate(args)
        if args.command == "sweep":
            return _cmd_sweep(args)
        if args.command == "optimize":
            return _cmd_optimize(args)
        return _cmd_reproduce(args)
    except ParameterError as exc:
        print(f"evtms {args.command}: error: {str(exc).splitlines()[0]}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. `evtms simulate --json | head`
        sys.stderr.close()
        return 0
    except (KeyboardInterrupt, outputs.Terminated) as exc:  # temporary files are already removed
        return outputs.interrupted(args.command, exc)
    finally:
        outputs.release_stdout()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
