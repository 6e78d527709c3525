"""``python -m evtms`` and the ``evtms`` console script.

``evtms --version`` and ``evtms --help`` (or no arguments) are answered here, without importing
the command line's modules (and with them numba, NumPy, pandas, SciPy and FASTSim); every other
command goes to :func:`evtms.app.cli.main`, in a process where numba's start-up does not import
SciPy or cffi (:func:`evtms.core.imports.skip_numba_probes`; the commands that need SciPy import it
as usual).  :data:`COMMANDS` is the table of the top-level help, the same as the one
:func:`evtms.app.cli.build_parser` builds (a test compares the two).
"""
import argparse
import importlib
import sys

from evtms.core.imports import skip_numba_probes
from evtms.core.limits import LIBRARIES_ADDRESS_SPACE_BYTES, ensure_address_space
from evtms.core.version import __version__

__all__ = ["main", "COMMANDS", "top_level_parser"]

DESCRIPTION = "EV vehicle/thermal-management co-simulation (Zhao, Mohebi & Wang 2025)."
EPILOG = "run 'evtms COMMAND --help' for the flags of a command"

#: (command, one-line summary) in the order of ``evtms --help``.
COMMANDS = (
    ("simulate", "run one scenario and print its summary"),
    ("sweep", "single-factor sensitivity sweep of one scenario flag"),
    ("optimize", "genetic-algorithm tuning of a winter WHR strategy (DEAP eaSimple)"),
    ("map", "WHR map: GA vs exhaustive search at -5 C, optima over ambient x cycle x trip, rule"),
    ("gsa", "global sensitivity and uncertainty campaigns: Morris, Sobol', Monte Carlo"),
    ("calibrate", "fit the estimated thermal parameters to the paper's numbers"),
    ("year", "a year of trips, parking and preconditioning in a typical-year climate"),
    ("vehicles", "list the vehicles and their thermal architectures"),
    ("paramdoc", "print the parameter document generated from the declarations"),
    ("reproduce", "run the numbered notebooks with papermill"),
    ("cache", "show or prune the on-disk cache: compiled code, drive traces, refrigerant tables"),
)


def top_level_parser() -> argparse.ArgumentParser:
    """The top level of the ``evtms`` parser (commands without their flags): what ``evtms --help`` prints."""
    p = argparse.ArgumentParser(prog="evtms", description=DESCRIPTION, epilog=EPILOG,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=f"evtms {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    for name, summary in COMMANDS:
        sub.add_parser(name, help=summary)
    return p


def main(argv=None) -> int:
    """Entry point of the ``evtms`` console script."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv in ([], ["-h"], ["--help"], ["--version"]):
        top_level_parser().parse_args(argv or ["--help"])  # prints; exits 0
        return 0
    try:  # the command's own errors are the command line's (evtms.app.cli.main)
        ensure_address_space(LIBRARIES_ADDRESS_SPACE_BYTES, "loading the model's libraries (NumPy, numba, FASTSim)")
        skip_numba_probes()
        cli = importlib.import_module("evtms.app.cli")
    except MemoryError as exc:
        print(f"evtms: error: {str(exc) or 'out of memory while loading the libraries (ulimit -v)'}", file=sys.stderr)
        return 2
    return cli.main(argv)


if __name__ == "__main__":
    sys.exit(main())
