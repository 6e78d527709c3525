"""Command line ``evtms``: simulate, sweep, optimize, map, gsa, calibrate, year, vehicles, paramdoc, reproduce and cache.

The flags that set :class:`evtms.Scenario`, :class:`evtms.studies.optimize.GAConfig`,
:class:`evtms.model.parallel.ParallelConfig`, :class:`evtms.studies.gsa.GSAConfig` and
:class:`evtms.studies.calibration.CalibrationConfig` fields, their help, defaults and
error messages are read from the field declarations
(:func:`evtms.core.parameters.param`).  Campaigns (``map``, ``gsa``, ``calibrate``) write
to the user folder :func:`evtms.core.paths.user_data_dir` unless given a folder or file.
Bad input exits with status 2 and one line naming the flag and its allowed range, before
any simulation runs; no traceback, and no partial output file is left behind.

A command imports only what it runs: the studies, pandas and SciPy are loaded on first use
(:func:`evtms.core.imports.lazy_module`), and :func:`main` builds the flags of the command
given (:func:`build_parser`), so ``evtms simulate`` imports none of them.
"""
from __future__ import annotations

import argparse
import dataclasses
import errno
import json
import math
import re
import sys
import warnings
from pathlib import Path

from evtms.app import outputs
from evtms.core import jit, paper
from evtms.core.imports import lazy_module
from evtms.core.version import __version__
from evtms.model.parameter_sets import PARAMETER_SETS
from evtms.model.whr import STRATEGIES
from evtms.core.parameters import (ParameterError, ParameterSet, command_line_message, describe_allowed, field_kind,
                                   format_number, parse_text)
from evtms.model.scenario import AUTO, WHR_AUTO_FIELDS, Scenario
from evtms.app.reproduce import reproduce
from evtms.core.paths import user_data_dir
from evtms.model.parameter_sets import CALIBRATED_FILE_NAME
from evtms.model.whr import RULE_FILE_NAME
from evtms.model.powertrain import check_repeats
from evtms.model.simulation import COMFORT_WARNING_SECONDS
from evtms.model.simulation import shortfall_message
from evtms.model.simulation import VehicleWarning, simulate, thermal_config_for
from evtms.model.vehicles import DEFAULT_SET, thermal_set_names, vehicle_table

# imported when a command first uses them (``evtms simulate`` imports none: no pandas, SciPy or study)
parallel = lazy_module("evtms.model.parallel")
climate = lazy_module("evtms.model.climate")
steady_state = lazy_module("evtms.studies.steady_state")
sensitivity = lazy_module("evtms.studies.sensitivity")
optimize = lazy_module("evtms.studies.optimize")
whr_map = lazy_module("evtms.studies.whr_map")
gsa = lazy_module("evtms.studies.gsa")
calibration = lazy_module("evtms.studies.calibration")
year_study = lazy_module("evtms.studies.year")
paramdoc = lazy_module("evtms.app.paramdoc")

__all__ = ["main", "build_parser", "SWEEP_PARAMETERS"]

#: Boundary conditions ``evtms sweep`` varies: flag without "--" → Scenario field.
SWEEP_PARAMETERS = {Scenario.field(name).metadata["flag"][2:]: name for name in (
    "temp_amb_celsius", "solar_direct_watts_per_square_meter", "solar_diffuse_watts_per_square_meter",
    "occupants", "absorptivity", "transmittance")}

_EXAMPLES = {
    "simulate": """examples:
  evtms simulate --season summer --json
  evtms simulate --season winter --t-amb -10 --occupants 3
  evtms simulate --season winter --whr S1 --t-on 63.2 --t-off 11.4 --timeseries s1.csv
  evtms simulate --season summer --parameters paper-calibrated
  evtms simulate --cycle parked --duration 7200 --solar-direct 800""",
    "sweep": """examples:
  evtms sweep t-amb --values 25,30,35,40,45 --season summer
  evtms sweep t-amb --values -15,-10,-5,0 --season winter --csv winter.csv
  evtms sweep transmittance --values 0.2,0.5,0.8 --season summer --backend serial --json""",
    "optimize": """examples:
  evtms optimize --whr S1 --t-amb -5                # paper budget: 50 x 40
  evtms optimize --whr S2 --population 8 --generations 5 --seed 1 --history ga.csv
  evtms optimize --whr S1 --backend dask --workers 2 --json
  evtms optimize --whr S1 --start periodic          # warm: whole hysteresis cycles of a 6 h drive""",
    "map": """examples:
  evtms map                                         # everything: -5 C verification, campaign, rule (user folder)
  evtms map --part campaign --scheduler tcp://10.0.0.5:8786
  evtms map --part campaign --population 10 --generations 5 --out-dir /tmp/map
  evtms map --part rule --out-dir data --rule-out evtms/data/whr_rule.json   # checkout: refit the shipped rule""",
    "gsa": """examples:
  evtms gsa morris --morris-trajectories 4 --out-dir /tmp/gsa   # a small screening
  evtms gsa all --out-dir data/uncertainty --workers 2          # checkout: resume the stored campaigns
  evtms gsa sobol --sobol-n 2048 --scheduler tcp://10.0.0.5:8786""",
    "calibrate": """examples:
  evtms calibrate --gsa-dir data/uncertainty --out /tmp/calibrated.json --workers 2
  evtms calibrate --gsa-dir data/uncertainty --out evtms/data/paper_calibrated.json   # checkout: the shipped set
  evtms calibrate --popsize 2 --maxiter 1 --subset-maxiter 0 --max-inputs 2 --backend serial --out -""",
    "year": """examples:
  evtms year --weather greensboro
  evtms year --weather miami --json
  evtms year --weather sand-point --whr S2 --precondition on --csv monthly.csv
  evtms year --weather ~/weather/USA_CO_Denver.epw --vehicle bolt-2020 --trips trips.csv""",
    "vehicles": """examples:
  evtms vehicles                                    # the cars, their thermal sets and architectures
  evtms vehicles --json
  evtms simulate --vehicle "2020 Chevrolet Bolt EV thrml.yaml" --t-amb -5
  evtms simulate --vehicle my_car.yaml --thermal-set bolt-2020""",
    "paramdoc": """examples:
  evtms paramdoc --out data/thermal_parameters.md   # checkout: the committed document
  evtms paramdoc | less""",
    "cache": """examples:
  evtms cache                                       # where it is, its size, which entries are current
  evtms cache --clear                               # keep only the current compiled code (and the R134a tables)
  evtms cache --clear --all""",
    "reproduce": """examples:
  evtms reproduce                                   # every notebook, full budgets
  evtms reproduce --quick --only 00 --out /tmp/evtms""",
}


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are a single line and exit status 2.

    Tokens such as ``-15,-10`` or ``-1e3`` are values, never options.
    """

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", argparse.RawDescriptionHelpFormatter)
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(r"^-\.?\d")

    def error(self, message: str):  # noqa: D401 - argparse API
        self.exit(2, f"{self.prog}: error: {message}\n")


def _converter(f: dataclasses.Field):
    """argparse ``type`` of a declared field: parse and validate (argparse names the flag)."""

    def convert(text: str):
        if f.name in WHR_AUTO_FIELDS and text.strip().lower() == AUTO:
            return AUTO
        try:
            return parse_text(f, text)
        except ParameterError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    convert.__name__ = f.metadata["flag"]
    return convert


def _help(f: dataclasses.Field, default, text: str | None = None) -> str:
    meta = f.metadata
    text = text or meta.get("help") or ""
    if field_kind(f) in ("number", "integer") and meta.get("bounds") is not None:
        text += f"; {describe_allowed(f).split(' in ', 1)[1]}"
    if default is not None and "default" not in text:
        shown = format_number(default) if isinstance(default, (int, float)) else default
        text += f" (default: {shown})"
    return text.replace("%", "%%")


def _add_declared(parser: argparse.ArgumentParser, cls: type[ParameterSet], names=None, *, required=(),
                  choices=None, helps=None, **defaults) -> None:
    """Add the flags of the declared fields of ``cls`` (all, or ``names``).

    ``required`` names fields whose flag must be given, ``choices`` narrows
    the choices of a field, ``helps`` replaces help texts and ``defaults``
    overrides declared defaults.
    """
    for f in dataclasses.fields(cls):
        flag = f.metadata.get("flag")
        if not flag or (names is not None and f.name not in names):
            continue
        default = None if f.name in required else defaults.get(f.name, f.default)
        kwargs = dict(dest=f.name, default=default, help=_help(f, default, (helps or {}).get(f.name)),
                      required=f.name in required)
        if field_kind(f) == "choice":
            kwargs["choices"] = (choices or {}).get(f.name, f.metadata["choices"])
        else:
            kwargs.update(type=_converter(f), metavar=f.metadata.get("metavar"))
        parser.add_argument(flag, **kwargs)


def _nonempty(flag: str, what: str = "a path"):
    """argparse ``type`` that rejects an empty value."""

    def convert(text: str) -> str:
        if not text.strip():
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
        return text

    convert.__name__ = flag
    return convert


#: (command, one-line summary) in the order of ``evtms --help`` (:data:`evtms.__main__.COMMANDS` is the same table:
#: a test compares the two helps).
_SUMMARIES = {
    "simulate": "run one scenario and print its summary",
    "sweep": "single-factor sensitivity sweep of one scenario flag",
    "optimize": "genetic-algorithm tuning of a winter WHR strategy (DEAP eaSimple)",
    "map": "WHR map: GA vs exhaustive search at -5 C, optima over ambient x cycle x trip, rule",
    "gsa": "global sensitivity and uncertainty campaigns: Morris, Sobol', Monte Carlo",
    "calibrate": "fit the estimated thermal parameters to the paper's numbers",
    "year": "a year of trips, parking and preconditioning in a typical-year climate",
    "vehicles": "list the vehicles and their thermal architectures",
    "paramdoc": "print the parameter document generated from the declarations",
    "reproduce": "run the numbered notebooks with papermill",
    "cache": "show or prune the on-disk cache: compiled code, drive traces, refrigerant tables",
}


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The ``evtms`` argument parser.

    Parameters
    ----------
    command : str, optional
        Give only this command its flags; the others are listed as in ``evtms --help``, without
        flags (building a command's flags imports the study it runs).  Default: every command's flags.
    """
    p = _Parser(prog="evtms", description="EV vehicle/thermal-management co-simulation (Zhao, Mohebi & Wang 2025).",
                epilog="run 'evtms COMMAND --help' for the flags of a command")
    p.add_argument("--version", action="version", version=f"evtms {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, summary in _SUMMARIES.items():
        if command is None or name == command:
            _FLAGS[name](sub)
        else:
            sub.add_parser(name, help=summary)
    return p


def _command(sub, name: str, description: str) -> argparse.ArgumentParser:
    """The subparser of command ``name``: its summary, description and examples."""
    return sub.add_parser(name, help=_SUMMARIES[name], epilog=_EXAMPLES[name], description=description)


def _simulate_flags(sub) -> None:
    s = _command(sub, "simulate", "Run one coupled vehicle/thermal simulation.")
    _add_declared(s, Scenario)
    _add_parameters(s)
    s.add_argument("--json", action="store_true", help="print the summary as JSON")
    s.add_argument("--timeseries", metavar="PATH", type=_nonempty("--timeseries"), help="write the time series as CSV")


def _sweep_flags(sub) -> None:
    w = _command(sub, "sweep", "Vary one scenario flag, keep the others.")
    w.add_argument("parameter", choices=list(SWEEP_PARAMETERS), metavar="PARAM",
                   help=f"flag to vary, without the leading --: {', '.join(SWEEP_PARAMETERS)}")
    w.add_argument("--values", required=True, metavar="V1,V2,...",
                   help="comma-separated values of PARAM, e.g. 25,30,35 or -15,-10")
    _add_declared(w, Scenario)
    _add_parameters(w)
    _add_declared(w, parallel.ParallelConfig)
    w.add_argument("--csv", metavar="PATH", type=_nonempty("--csv"), help="write the sweep table as CSV")
    w.add_argument("--json", action="store_true", help="print the sweep table as JSON records")


def _optimize_flags(sub) -> None:
    o = _command(sub, "optimize", "Tune S1 [T_on, T_off] or S2 [Q_whr] in winter with the paper's GA.")
    _add_declared(o, Scenario, ("whr", "temp_amb_celsius"), required=("whr",), choices={"whr": STRATEGIES},
                  helps={"whr": "strategy to tune: S1 genes [T_on, T_off], S2 gene [Q_whr]",
                         "temp_amb_celsius": "winter ambient temperature"}, temp_amb_celsius=-5.0)
    o.add_argument("--objective", choices=tuple(optimize.OBJECTIVES), default="pwr_heat_pump_avg_watts",
                   help="mean power to minimise (default: pwr_heat_pump_avg_watts, the heat pump without PTC)")
    o.add_argument("--start", choices=("cold", "periodic"), default="cold",
                   help="cold: 2 x WLTC from a cold soak (the paper's case); periodic: the periodic state of a "
                        "6 h drive, scored over whole hysteresis cycles (evtms.studies.steady_state)")
    _add_declared(o, optimize.GAConfig)
    _add_parameters(o)
    _add_declared(o, parallel.ParallelConfig)
    o.add_argument("--history", metavar="PATH", type=_nonempty("--history"),
                   help="write the per-generation statistics as CSV")
    o.add_argument("--json", action="store_true", help="print the result as JSON")


def _map_flags(sub) -> None:
    m = _command(sub, "map", "Regenerate the WHR map files in --out-dir: verify (S1 grid, S2 scan, GA seeds at -5 C), "
                             "campaign (GA per cell on Dask, resumable), rule (fit and leave-one-out evaluation).")
    m.add_argument("--part", choices=("all", "verify", "campaign", "long", "rule"), default="all",
                   help="what to (re)compute (default: all; long = 8 x WLTC cold-start drives)")
    _add_scheduler(m, "(default: a LocalCluster of --workers)")
    m.add_argument("--workers", metavar="N", type=_positive_int("--workers"), default=2,
                   help="worker processes of the local pool or LocalCluster (default: 2)")
    _add_declared(m, optimize.GAConfig, ("population", "generations", "seed"))
    m.add_argument("--objective", choices=tuple(optimize.OBJECTIVES), default=whr_map.MAP_OBJECTIVE,
                   help=f"GA objective of the campaign (default: {whr_map.MAP_OBJECTIVE}, heat-pump power, the "
                        "backup heater and the unmet-comfort penalty)")
    m.add_argument("--seeds", metavar="N", type=_positive_int("--seeds"), default=5,
                   help="GA seeds compared with the grid at -5 C (default: 5)")
    m.add_argument("--ambients", metavar="C1,C2,...", default=None,
                   help="campaign ambients in C (default: -20,-15,-10,-5,0,5,10)")
    _add_out_dir(m, "the map files", user_data_dir())
    m.add_argument("--rule-out", metavar="PATH", type=_nonempty("--rule-out"), default=None,
                   help=f"the fitted rule (default: OUT_DIR/{RULE_FILE_NAME}; in a checkout, "
                        f"evtms/data/{RULE_FILE_NAME} is the rule --t-on/--t-off/--q-whr auto read)")


def _gsa_flags(sub) -> None:
    g = _add_campaign(sub, "gsa", gsa.GSAConfig,
                      "Run or resume the Morris, Sobol' and Monte Carlo campaigns over the plausible ranges of the "
                      "estimated thermal parameters.")
    g.add_argument("campaign", choices=(*gsa.CAMPAIGNS, "all"), metavar="CAMPAIGN",
                   help=f"campaign to run: {', '.join(gsa.CAMPAIGNS)}, or all three in that order")
    _add_out_dir(g, "the campaigns", gsa.default_out_dir())


def _calibrate_flags(sub) -> None:
    c = _add_campaign(sub, "calibrate", calibration.CalibrationConfig,
                      "Fit the estimated thermal parameters to the paper's numbers inside their plausible ranges "
                      "(SciPy differential evolution).")
    c.add_argument("--gsa-dir", metavar="DIR", type=_nonempty("--gsa-dir"), default=None,
                   help=f"folder of the campaigns whose Morris screening selects the inputs (default: "
                        f"{gsa.default_out_dir()}; in a checkout, data/uncertainty holds the stored ones)")
    c.add_argument("--out", metavar="PATH", type=_nonempty("--out"), default=None,
                   help=f"the calibration record as JSON, - for standard output (default: "
                        f"{user_data_dir() / CALIBRATED_FILE_NAME})")


def _year_flags(sub) -> None:
    y = _command(sub, "year", "Drive the schedule on every day of a typical meteorological year (hourly weather, "
                              "humid air), parked between trips; print the annual summary and the monthly table.")
    y.add_argument("--weather", required=True, metavar="NAME|PATH", type=_nonempty("--weather"),
                   help=f"{', '.join(climate.CLIMATES)}, or an EPW (.epw), TMY3 (.csv) or TMY2 (.tm2) file")
    y.add_argument("--vehicle", default="model3-sr", metavar="NAME", type=_nonempty("--vehicle"),
                   help="as evtms simulate --vehicle (the car's own thermal set)")
    y.add_argument("--schedule", metavar="CSV", default=None, type=_nonempty("--schedule"),
                   help="trips as CSV with columns days (daily, weekday, saturday, sunday), start (HH:MM), cycle, "
                        "repeats (default: weekday commute 07:30 and 17:30, one WLTC each; Saturday 10:00, WLTC twice)")
    y.add_argument("--whr", choices=("S0", "S1", "S2"), default="S0",
                   help="waste-heat recovery; S1/S2 take their genes from the WHR map's rule per trip")
    y.add_argument("--precondition", choices=("on", "off"), default="off",
                   help=f"thermal management on the grid for {year_study.PRECONDITION_SECONDS / 60:g} min before "
                        "the first trip of each day")
    _add_parameters(y)
    y.add_argument("--occupants", type=int, default=1, metavar="N", help="persons on board (0-5, default 1)")
    y.add_argument("--days", type=int, default=365, metavar="N", help="days to drive (1-365, default 365)")
    y.add_argument("--first-day", type=int, default=1, metavar="N",
                   help="day of the year to start on (1 = 1 January, default; the year wraps round)")
    y.add_argument("--json", action="store_true", help="print the summary (with the 12 monthly records) as JSON")
    y.add_argument("--csv", metavar="PATH", default=None, type=_nonempty("--csv"), help="write the monthly table")
    y.add_argument("--trips", metavar="PATH", default=None, type=_nonempty("--trips"),
                   help="write one row per trip")


def _vehicles_flags(sub) -> None:
    v = _command(sub, "vehicles", "The FASTSim battery-electric vehicles, the thermal set each runs with "
                                  "(evtms/data/vehicles) and its architecture.")
    v.add_argument("--json", action="store_true", help="print the list as JSON")


def _paramdoc_flags(sub) -> None:
    d = _command(sub, "paramdoc", "Every declared parameter set as Markdown tables (data/thermal_parameters.md).")
    d.add_argument("--out", metavar="PATH", type=_nonempty("--out"), default="-",
                   help="write the document to PATH (default: standard output)")


def _reproduce_flags(sub) -> None:
    r = _command(sub, "reproduce", "Execute notebooks/NN_*.ipynb into OUT/papermill_runs and OUT/figures.")
    r.add_argument("--quick", action="store_true", help="small budgets (CI)")
    r.add_argument("--only", metavar="NN", action="append", type=_nonempty("--only", "a notebook number such as 00"),
                   help="only notebook NN (repeatable)")
    r.add_argument("--out", metavar="DIR", type=_nonempty("--out"),
                   help="output root (default: the repository; with --quick a temporary folder, evtms-quick)")
    r.add_argument("--jobs", metavar="N", type=int,
                   help="notebooks run at once, each in its own kernel (default: 2 with --quick on two cores, else 1)")


def _cache_flags(sub) -> None:
    k = _command(sub, "cache", "Compiled machine code (numba-KEY: one folder per set of evtms sources, numba, "
                               "NumPy and Python\nversions and CPU, shared by every checkout and environment), "
                               "FASTSim drive traces (traces/) and\nR134a property tables (*.npz), in "
                               "$EVTMS_CACHE_DIR, else $XDG_CACHE_HOME/evtms or ~/.cache/evtms.")
    what = k.add_mutually_exclusive_group()
    what.add_argument("--info", action="store_true", help="show the cache folder and what it holds (the default)")
    what.add_argument("--clear", action="store_true",
                      help="remove the compiled code of other sources or versions and the drive traces")
    k.add_argument("--all", action="store_true", help="with --clear: remove everything, the current compiled code too")
    k.add_argument("--json", action="store_true", help="print --info as JSON")


#: Command -> the function that adds its subparser with its flags.
_FLAGS = {"simulate": _simulate_flags, "sweep": _sweep_flags, "optimize": _optimize_flags, "map": _map_flags,
          "gsa": _gsa_flags, "calibrate": _calibrate_flags, "year": _year_flags, "vehicles": _vehicles_flags,
          "paramdoc": _paramdoc_flags, "reproduce": _reproduce_flags, "cache": _cache_flags}


def _add_parameters(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--parameters", choices=PARAMETER_SETS, default="estimates",
                        help="thermal parameter set: the estimates (default) or the fit to the paper's numbers "
                             f"({CALIBRATED_FILE_NAME} of the package data; Model 3 SR only)")


def _thermal(args, scenario: Scenario):
    """``thermal`` of ``--parameters`` for runs of ``scenario``'s car (``None``: its own set), checked before work."""
    thermal = None if args.parameters == "estimates" else args.parameters
    thermal_config_for(scenario, thermal)
    return thermal


def _add_campaign(sub, name: str, cls: type[ParameterSet], description: str) -> argparse.ArgumentParser:
    """Subcommand ``name`` with the flags of ``cls``, the execution flags and ``--scheduler`` (see :func:`_backend`)."""
    parser = _command(sub, name, description)
    _add_declared(parser, cls)
    _add_declared(parser, parallel.ParallelConfig)
    _add_scheduler(parser, "(implies --backend dask)")
    return parser


def _scheduler_address(text: str) -> str:
    try:
        return parallel.check_scheduler_address(text)
    except ParameterError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix(f"--scheduler {text!r}: ")) from None


def _add_scheduler(parser: argparse.ArgumentParser, default: str) -> None:
    parser.add_argument("--scheduler", metavar="ADDRESS", type=_scheduler_address,
                        help=f"dask.distributed scheduler of an existing cluster {default}")


def _add_out_dir(parser: argparse.ArgumentParser, what: str, default: Path) -> None:
    parser.add_argument("--out-dir", metavar="DIR", type=_nonempty("--out-dir"), default=None,
                        help=f"folder of {what} (default: {default})")


def _folder(given: str | None, default: Path, flag: str) -> Path:
    """The output folder ``given`` (or ``default``), checked (a one-line error naming ``flag``) and created."""
    out = Path(given) if given else default
    outputs.check_output_dir(str(out), flag)
    out.mkdir(parents=True, exist_ok=True)
    return out


#: Unit of a summary value, from the end of its name: (suffix, unit, scale, format); first match wins.
_UNITS = (
    ("_kilograms_per_cubic_meter", "kg/m³", 1.0, ".3f"),
    ("_joules_per_kelvin", "kJ/K", 1e-3, ".0f"),
    ("_kilowatt_hours", "kWh", 1.0, ".1f"),
    ("_kelvin_hours", "K h", 1.0, ".2f"),
    ("_watts", "W", 1.0, ".0f"),
    ("_seconds", "s", 1.0, ".0f"),
    ("_miles", "mi", 1.0, ".1f"),
    ("_percent", "%", 1.0, ".1f"),
    ("_celsius", "°C", 1.0, ".1f"),
    ("_meters", "km", 1e-3, ".2f"),
    ("_kilograms", "kg", 1.0, ".3f"),
)
#: What ``None`` means for the summary values that may be ``None``.
_NONE_MEANS = {
    "range_miles": "unlimited (no net energy drawn)",
    "range_no_tms_miles": "unlimited (no net energy drawn)",
    "range_reduction_percent": "undefined (range without TMS unlimited)",
    "time_depleted_seconds": "not reached (battery not empty)",
    "time_to_setpoint_seconds": "not reached (or thermal management off)",
    "time_cabin_outside_band_seconds": "not applicable (thermal management off)",
    "unmet_cabin_kelvin_hours": "not applicable (thermal management off)",
    "warning": "none",
}


def _human(key: str, value) -> str:
    """``value`` of summary entry ``key`` as a reader wants it: unit from the name, a few digits, no ``None``."""
    if value is None:
        return _NONE_MEANS.get(key, "none")
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, str):
        return value
    if key.startswith("soc"):
        return f"{100.0 * value:.1f} %"
    if isinstance(value, float) and not math.isfinite(value):
        return format_number(value)
    if key.endswith("_joules"):  # energies as a driver reads them: kWh, small ones in Wh
        return f"{value / 3.6e6:.2f} kWh" if abs(value) >= 3.6e6 else f"{value / 3.6e3:.0f} Wh"
    for suffix, unit, scale, fmt in _UNITS:
        if key.endswith(suffix):
            text = f"{value * scale:{fmt}} {unit}"
            if suffix == "_seconds" and abs(value) >= 600:
                text += f" ({value / 60:.0f} min)"
            return text
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def _print_summary(summary: dict) -> None:
    """The summary of ``evtms simulate`` as aligned lines: numbers with units and sensible precision."""
    shown = {k: v for k, v in summary.items() if k != "scenario"}
    width = max(len(k) for k in shown) + 2
    for key, value in shown.items():
        if isinstance(value, dict) and key == "thermal_set":
            print(f"{key:{width}s}{value.get('thermal_set')}: {value.get('title')}")
            for inner, v in value.items():
                if inner not in ("thermal_set", "title"):
                    print(f"{'  ' + inner:{width}s}{_human(inner, v)}")
        elif isinstance(value, dict):
            # a breakdown: the unit is the parent's (pwr_tms_avg_watts: compressor=781 W, ...)
            print(f"{key:{width}s}" + ", ".join(f"{k} {_human(key, v)}" for k, v in value.items()))
        else:
            print(f"{key:{width}s}{_human(key, value)}")
    for name in summary.get("scenario", {}).get("whr_parameters_from_rule", ()):
        print(f"{name:{width}s}{_human(name, summary['scenario'][name])} (from the WHR map's rule)")


def _fields(args, cls: type[ParameterSet]) -> dict:
    names = {f.name for f in dataclasses.fields(cls)}
    return {k: v for k, v in vars(args).items() if k in names}


def _cmd_simulate(args) -> int:
    scenario = Scenario(**_fields(args, Scenario))
    outputs.check_output_path(args.timeseries, "--timeseries")
    result = simulate(scenario, thermal=args.parameters)
    if result.summary["thermal_set"]["warning"]:
        print(f"evtms simulate: warning: {result.summary['thermal_set']['warning']}", file=sys.stderr)
    message = shortfall_message(result.summary)
    if message:
        print(f"evtms simulate: warning: {message}", file=sys.stderr)
    note = result.summary["scenario"].get("whr_rule_note")
    if note:
        print(f"evtms simulate: note: {command_line_message(note)}", file=sys.stderr)
    if args.timeseries:
        outputs.write_output(args.timeseries, lambda f: result.timeseries.to_csv(f, index=False))
    if args.json:
        print(json.dumps(result.summary, indent=2))
    else:
        _print_summary(result.summary)
    return 0


def _sweep_values(field: str, text: str) -> list:
    f = Scenario.field(field)
    values = []
    for item in (v for v in text.split(",") if v.strip()):
        try:
            values.append(parse_text(f, item.strip()))
        except ParameterError as exc:
            raise ParameterError(f"--values: {exc}") from None
    if not values:
        raise ParameterError(f"--values: expected comma-separated values, {describe_allowed(f)} each")
    return values


def _cmd_sweep(args) -> int:
    field = SWEEP_PARAMETERS[args.parameter]
    values = _sweep_values(field, args.values)
    auto = [Scenario.field(n).metadata["flag"] for n in WHR_AUTO_FIELDS if getattr(args, n, None) == AUTO]
    if auto:
        raise ParameterError(f"{'/'.join(auto)} auto: not available in sweep (the rule's values depend on the swept "
                             f"conditions); run evtms simulate per case")
    # every swept value checked as simulate checks it (S1 thresholds depend on the ambient)
    fields, failures = _fields(args, Scenario), []
    for v in values:
        try:
            Scenario(**{**fields, field: v})
        except ParameterError as exc:
            failures.append((v, str(exc)))
    if failures:
        v, message = failures[0]
        if len(failures) < len(values) or len({m for _, m in failures}) > 1:  # the swept value matters
            message = f"--values: at {args.parameter} {format_number(v)}: {message}"
        raise ParameterError(message)
    base = Scenario(**{**fields, field: values[0]})
    run = parallel.ParallelConfig(**_fields(args, parallel.ParallelConfig))
    parallel.check_limits(run.backend, run.workers)
    outputs.check_output_path(args.csv, "--csv")
    check_repeats(base.vehicle, base.cycle, base.repeats)
    warning = thermal_config_for(base, args.parameters)[2]
    if warning:
        print(f"evtms sweep: warning: {warning}", file=sys.stderr)
    df = sensitivity.sweep(field, values, base, backend=run.backend, workers=run.workers, progress=sys.stderr.isatty(),
               thermal=None if args.parameters == "estimates" else args.parameters)
    checks = _sweep_shortfalls(df)
    where = "the JSON records" if args.json else "the CSV" if args.csv else "the table below"
    for what, column, mask in checks:
        print(f"evtms sweep: warning: {what} at {args.parameter} = "
              f"{', '.join(format_number(v) for v in df.loc[mask, field])} (column {column} of {where})",
              file=sys.stderr)
    if args.csv:
        outputs.write_output(args.csv, lambda f: df.to_csv(f, index=False))
    if args.json:
        print(df.to_json(orient="records", indent=2))
    elif not args.csv:
        cols = [field, "range_miles", "range_reduction_percent", "pwr_tms_avg_watts.total",
                "load_cabin_avg_watts.total", *(column for _, column, _ in checks)]
        print(df[[c for c in cols if c in df]].to_string(index=False))
    return 0


def _sweep_shortfalls(df) -> list:
    """``(what went wrong, the column that shows it, rows)`` for each kind of shortfall in a sweep (one warning each)."""
    checks = [
        (f"the cabin stayed outside its comfort band for more than {COMFORT_WARNING_SECONDS:g} s",
         "time_cabin_outside_band_seconds",
         df["time_cabin_outside_band_seconds"].fillna(0.0) > COMFORT_WARNING_SECONDS),
        ("the pack could not deliver the drive's power at its cut-off voltage",
         "time_discharge_limited_seconds", df["time_discharge_limited_seconds"] > 0.0),
        ("the battery ran empty before the end of the drive", "depleted", df["depleted"].astype(bool)),
    ]
    return [(what, column, mask) for what, column, mask in checks if mask.any()]


def _cmd_optimize(args) -> int:
    config = optimize.GAConfig(**_fields(args, optimize.GAConfig))
    run = parallel.ParallelConfig(**_fields(args, parallel.ParallelConfig))
    parallel.check_limits(run.backend, run.workers)
    outputs.check_output_path(args.history, "--history")
    thermal = _thermal(args, Scenario(whr="S0"))
    start = {"thermal": thermal} if args.start == "cold" else {
        "evaluate": steady_state.PeriodicSummary(thermal=thermal), "repeats": steady_state.periodic_laps("wltc3b")}
    result = optimize.optimize_whr(args.whr, args.temp_amb_celsius, config, objective=args.objective,
                          backend=run.backend, workers=run.workers, progress=sys.stderr.isatty(), **start)
    if args.history:
        outputs.write_output(args.history, lambda f: result.generations.to_csv(f, index=True))
    row = {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in result.row().items()}
    if args.json:
        print(json.dumps(row, indent=2, default=float))
    else:
        for k, v in row.items():
            print(f"{k:32s} {v:.6g}" if isinstance(v, float) else f"{k:32s} {v}")
    return 0


def _positive_int(flag: str):
    """argparse ``type``: a whole number of at least 1."""

    def convert(text: str) -> int:
        try:
            x = float(text)
        except ValueError:
            x = math.nan
        if not math.isfinite(x) or x != int(x) or x < 1 or x > 256:
            raise argparse.ArgumentTypeError(f"expected a whole number in [1, 256], got {text!r}")
        return int(x)

    convert.__name__ = flag
    return convert


def _cmd_map(args) -> int:
    ambients = whr_map.MAP_AMBIENTS_CELSIUS
    if args.ambients is not None:
        try:
            ambients = tuple(_sweep_values("temp_amb_celsius", args.ambients))
        except ParameterError as exc:
            raise ParameterError(str(exc).replace("--values", "--ambients", 1)) from None
        keys = [whr_map.ambient_key(t) for t in ambients]
        twice = [t for i, t in enumerate(keys) if t in keys[:i]]
        if twice:
            raise ParameterError(f"--ambients: {format_number(twice[0])} is given twice")
        t_ref = paper.value("temp_amb_winter_celsius")
        if args.part == "all" and t_ref not in ambients:
            raise ParameterError(f"--ambients: --part all fits the rule, which needs {t_ref:g} (its reference); "
                                 f"add it or run --part campaign")
    config = optimize.GAConfig(**_fields(args, optimize.GAConfig))
    parallel.check_limits("dask" if args.part in ("all", "campaign", "long") else "processes", args.workers,
                     args.scheduler, serial_possible=False)
    outputs.check_output_path(args.rule_out, "--rule-out")
    if args.part == "rule":  # reads the campaign there: nothing to create
        out = Path(args.out_dir) if args.out_dir else user_data_dir()
        outputs.check_output_dir(str(out), "--out-dir")
    else:
        out = _folder(args.out_dir, user_data_dir(), "--out-dir")
    tty = sys.stderr.isatty()
    if args.part in ("all", "verify"):
        files = whr_map.write_verification(seeds=range(args.seeds), config=config, workers=args.workers,
                                           progress=tty, data_dir=out)
        print("verification: " + ", ".join(str(p) for p in files.values()))
    if args.part in ("all", "campaign"):
        cells = whr_map.campaign_cells(ambients)
        df = whr_map.run_campaign(out / whr_map.MAP_FILE.name, cells, config, objective=args.objective,
                                  scheduler_address=args.scheduler, workers=args.workers, progress=tty)
        print(f"campaign: {len(df)} cells in {out / whr_map.MAP_FILE.name} "
              f"({df.attrs['wall_time_seconds']:.0f} s wall for this run)")
    if args.part in ("all", "long"):
        df = whr_map.run_campaign(out / whr_map.LONG_DRIVES_FILE.name, whr_map.LONG_DRIVE_CELLS, config,
                                  objective=args.objective, scheduler_address=args.scheduler, workers=args.workers,
                                  progress=tty)
        print(f"long drives: {len(df)} cells in {out / whr_map.LONG_DRIVES_FILE.name} "
              f"({df.attrs['wall_time_seconds']:.0f} s wall for this run)")
    if args.part in ("all", "rule"):
        path = out / whr_map.MAP_FILE.name
        campaign = whr_map.read_campaign(path, finished=True)
        if campaign.empty:
            raise ParameterError(f"--part rule: no campaign results in {path} (run --part campaign first)")
        whr_map.check_rule_inputs(campaign, f"the campaign in {path}")
        _, ev = whr_map.write_rule(campaign, workers=args.workers, progress=tty, data_dir=out,
                                   rule_file=args.rule_out)
        print(whr_map.rule_summary(ev).to_string(index=False, float_format=lambda x: f"{x:.3g}"))
    return 0


def _backend(args) -> dict:
    """``backend``, ``workers`` and ``dask_address`` of the campaign flags (``--scheduler`` implies Dask)."""
    run = parallel.ParallelConfig(**_fields(args, parallel.ParallelConfig))
    out = {"backend": "dask" if args.scheduler else run.backend, "workers": run.workers,
           "dask_address": args.scheduler}
    parallel.check_limits(**out)
    return out


def _cmd_gsa(args) -> int:
    config = gsa.GSAConfig(**_fields(args, gsa.GSAConfig))
    run = _backend(args)
    only = gsa.CAMPAIGNS if args.campaign == "all" else (args.campaign,)
    given = Path(args.out_dir) if args.out_dir else gsa.default_out_dir()
    outputs.check_output_dir(str(given), "--out-dir")
    gsa.check_order(given, only)
    out = _folder(args.out_dir, gsa.default_out_dir(), "--out-dir")
    paths = gsa.run_all(out, config, only=only, progress=sys.stderr.isatty(),
                        log=lambda m: print(f"evtms gsa: {m}", file=sys.stderr), **run)
    for name, path in paths.items():
        print(f"{name}: {path}")
    return 0


def _cmd_calibrate(args) -> int:
    config = calibration.CalibrationConfig(**_fields(args, calibration.CalibrationConfig))
    run = _backend(args)
    target = args.out or str(_folder(None, user_data_dir(), "--out") / CALIBRATED_FILE_NAME)
    outputs.check_output_path(target, "--out")
    record = calibration.run_calibration(config, gsa_dir=args.gsa_dir, **run)
    outputs.write_output(target, lambda f: f.write(json.dumps(record, indent=1, default=float) + "\n"))
    if target != outputs.STDOUT:
        print(f"calibration: {target}")
    return 0


def _cmd_year(args) -> int:
    if not 0 <= args.occupants <= 5:
        raise ParameterError(f"--occupants {args.occupants} is outside the allowed range [0, 5] persons")
    if not 1 <= args.days <= 365:
        raise ParameterError(f"--days {args.days} is outside the allowed range [1, 365] days")
    if not 1 <= args.first_day <= 365:
        raise ParameterError(f"--first-day {args.first_day} is outside the allowed range [1, 365]")
    thermal = _thermal(args, Scenario(vehicle=args.vehicle, whr="S0"))  # the vehicle exists, the set fits it
    try:
        climate.read_typical_year(args.weather)
    except ParameterError as exc:
        raise ParameterError(str(exc) if str(exc).startswith("--weather") else f"--weather: {exc}") from None
    schedule = year_study.read_schedule(args.schedule) if args.schedule else None
    for path, flag in ((args.csv, "--csv"), (args.trips, "--trips")):
        outputs.check_output_path(path, flag)
    bar = None
    if sys.stderr.isatty():
        from tqdm.auto import tqdm
        bar = tqdm(total=args.days, desc=f"year in {args.weather}", unit="day")

    def progress(done, total):
        if bar is not None:
            bar.update(done - bar.n)

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", VehicleWarning)
        result = year_study.simulate_year(args.weather, vehicle=args.vehicle, schedule=schedule, whr=args.whr,
                                          precondition=args.precondition == "on", occupants=args.occupants,
                                          thermal=thermal,
                                          days=args.days, first_day=args.first_day, progress=progress)
    if bar is not None:
        bar.close()
    for message in sorted({str(w.message) for w in caught}):
        print(f"evtms year: warning: {message}", file=sys.stderr)
    if args.csv:
        outputs.write_output(args.csv, lambda f: result.monthly.to_csv(f, index=False))
    if args.trips:
        outputs.write_output(args.trips, lambda f: result.trips.to_csv(f, index=False))
    s = result.summary
    if args.json:
        print(json.dumps(s, indent=2))
        return 0
    print(f"{s['climate']} ({s['site']}), {s['vehicle']} (thermal set {s['thermal_set']}), WHR {s['whr']}, "
          f"preconditioning {'on' if s['precondition'] else 'off'}: {s['trips']} trips, {s['distance_km']:.0f} km")
    print(f"energy {s['energy_kwh_per_100km']:.2f} kWh/100 km; thermal management {s['energy_tms_kwh']:.0f} kWh "
          f"({s['tms_share_percent']:.1f} % of the pack's energy); range reduction {s['range_reduction_percent']:.1f} % "
          f"(trips: median {s['range_reduction_trip_percentiles']['p50']:.1f} %, 5-95 % "
          f"{s['range_reduction_trip_percentiles']['p5']:.1f}-{s['range_reduction_trip_percentiles']['p95']:.1f} %)")
    print(f"defrost {s['energy_defrost_kwh']:.2f} kWh; preconditioning from the grid "
          f"{s['energy_precondition_grid_kwh']:.1f} kWh; cabin latent load {s['load_cabin_latent_avg_watts']:.0f} W "
          f"while driving")
    print(f"\n{'month':>5s} {'T_amb C':>8s} {'kWh/100km':>10s} {'range loss %':>13s} {'latent W':>9s} "
          f"{'defrost kWh':>12s}")
    for r in s["monthly"]:
        print(f"{r['month']:5d} {r['temp_amb_mean_celsius']:8.1f} {r['energy_kwh_per_100km']:10.2f} "
              f"{r['range_reduction_percent']:13.1f} {r['load_cabin_latent_avg_watts']:9.0f} "
              f"{r['energy_defrost_kwh']:12.2f}")
    return 0


def _cmd_vehicles(args) -> int:
    rows = vehicle_table()
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print(f"{'vehicle':38s} {'thermal set':12s} {'cabin heat':10s} {'WHR':9s} {'pack':12s} {'cells':>14s} "
          f"{'kWh':>6s}")
    for r in rows:
        if r["thermal_set"] is None:
            print(f"{r['vehicle']:38s} {'-':12s} {r['note']}")
            continue
        cells = f"{r['cells_total']} {r['cells_layout']}"
        print(f"{r['vehicle']:38s} {r['thermal_set']:12s} {r['cabin_heating_source']:10s} "
              f"{r['motor_heat_recovery']:9s} {r['pack_cooling']:12s} {cells:>14s} "
              f"{r['energy_capacity_kilowatt_hours']:6.3g}")
    print(f"\nthermal sets: {', '.join(thermal_set_names())} (values and sources: data/thermal_parameters.md; "
          f"{DEFAULT_SET} = the declared defaults)")
    return 0


def _cmd_paramdoc(args) -> int:
    outputs.check_output_path(args.out, "--out")
    outputs.write_output(args.out, lambda f: f.write(paramdoc.render()))
    return 0


def _cmd_reproduce(args) -> int:
    outputs.check_output_dir(args.out, "--out")
    reproduce(quick=args.quick, only=args.only, out=args.out, jobs=args.jobs)
    return 0


def _mebibytes(n: int) -> str:
    return f"{n / 2**20:.1f} MiB"


def _cmd_cache(args) -> int:
    if args.all and not args.clear:
        raise ParameterError("--all: only with --clear")
    if args.clear:
        freed = jit.clear_cache(everything=args.all)
        print(f"removed {freed['entries']} entries ({_mebibytes(freed['bytes'])}) from {jit.cache_dir()}")
        return 0
    info = jit.cache_info()
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    current = [c for c in info["compiled"] if c["current"]]
    print(f"cache folder: {info['location']}" + ("" if info["location"] == info["configured"]
                                                else f" (configured {info['configured']} is not usable)"))
    print(f"compiled code: {len(info['compiled'])} version(s), "
          f"{_mebibytes(sum(c['bytes'] for c in info['compiled']))}; current sources (numba-{info['compile_key']}): "
          + (f"{current[0]['files']} files, {_mebibytes(current[0]['bytes'])}" if current else "not compiled yet"))
    print(f"drive traces: {info['traces']['files']} files, {_mebibytes(info['traces']['bytes'])}")
    print(f"refrigerant tables: {info['tables']['files']} files, {_mebibytes(info['tables']['bytes'])}")
    return 0


_COMMANDS = {"simulate": _cmd_simulate, "sweep": _cmd_sweep, "optimize": _cmd_optimize, "map": _cmd_map,
             "gsa": _cmd_gsa, "calibrate": _cmd_calibrate, "vehicles": _cmd_vehicles, "year": _cmd_year,
             "paramdoc": _cmd_paramdoc, "reproduce": _cmd_reproduce, "cache": _cmd_cache}


#: Resource exhaustion reported in one line (``errno`` -> what to do).
_RESOURCE_ERRORS = {errno.ENOSPC: "the disk is full", errno.EFBIG: "a file-size limit was reached (ulimit -f)",
                    errno.EDQUOT: "the disk quota is exhausted", errno.EIO: "an input/output error of the device",
                    errno.EMFILE: "too many open files (ulimit -n)", errno.ENFILE: "the system ran out of open files",
                    errno.ENOMEM: "out of memory", errno.EROFS: "the file system is read-only"}


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``evtms`` console script."""
    outputs.install_signal_handlers()
    warnings.simplefilter("ignore", VehicleWarning)  # the commands print it themselves, once
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(argv[0] if argv and argv[0] in _FLAGS else None)  # only the command's study is imported
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    outputs.reserve_stdout(args)  # an output file on standard output sends the summary to standard error
    try:
        return _COMMANDS[args.command](args)
    except ParameterError as exc:
        # the message names fields as the Python API does (Scenario.temp_whr_off_celsius): show the flags
        print(f"evtms {args.command}: error: {command_line_message(str(exc).splitlines()[0])}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. `evtms simulate --json | head`
        sys.stderr.close()
        return 0
    except MemoryError as exc:
        said = str(exc).splitlines()[0] if str(exc).startswith("out of memory") else ""
        print(f"evtms {args.command}: error: "
              f"{command_line_message(said) or 'out of memory (raise the limit, e.g. ulimit -v, or use fewer --workers)'}",
              file=sys.stderr)
        return 2
    except RuntimeError as exc:
        if "can't start new thread" not in str(exc):
            raise
        print(f"evtms {args.command}: error: cannot start a thread: out of address space or processes (raise "
              f"ulimit -v or ulimit -u, or use fewer --workers)", file=sys.stderr)
        return 2
    except OSError as exc:
        if exc.errno not in _RESOURCE_ERRORS:
            raise
        what = f" ({exc.filename})" if exc.filename else ""
        print(f"evtms {args.command}: error: {exc.strerror or exc}{what}: {_RESOURCE_ERRORS[exc.errno]}",
              file=sys.stderr)
        return 2
    except (KeyboardInterrupt, outputs.Terminated) as exc:  # temporary files are already removed
        return outputs.interrupted(args.command, exc)
    finally:
        outputs.release_stdout()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
