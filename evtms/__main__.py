"""``python -m evtms`` and the ``evtms`` console script.

``evtms --version`` and ``evtms --help`` (or no arguments) are answered here, without importing
the command line's modules (and with them numba, NumPy, pandas, SciPy and FASTSim); every other
command goes to :func:`evtms.app.cli.main`, in a process where numba's start-up does not import
SciPy or cffi (:func:`evtms.core.imports.skip_numba_probes`; the commands that need SciPy import it
as usual).  :data:`COMMANDS` is the table of the top-level help, the same as the one
:func:`evtms.app.cli.build_parser` builds (a test compares the two).

A process (:func:`console`, what the console script and ``python -m evtms`` run) imports the libraries
with the cyclic garbage collector paused, then freezes what they created (:func:`gc.freeze`): the
collections of the run no longer scan the libraries' objects.  The short commands of
:data:`QUICK_EXIT_COMMANDS` end without the interpreter's teardown of those objects once their output is
flushed and the exit handlers have run (:func:`end_process`).
"""
import argparse
import atexit
import gc
import importlib
import os
import sys
import threading

from evtms.core.imports import skip_numba_probes
from evtms.core.limits import LIBRARIES_ADDRESS_SPACE_BYTES, ensure_address_space
from evtms.core.version import __version__

__all__ = ["main", "console", "end_process", "COMMANDS", "QUICK_EXIT_COMMANDS", "top_level_parser"]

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


#: Commands whose process ends without the interpreter's teardown (freeing every module and object one by one,
#: about a fifth of a warm ``evtms simulate`` process): short, in one process and one thread, and every
#: file they write closed (:func:`evtms.app.outputs.write_output`) before the command returns.
QUICK_EXIT_COMMANDS = frozenset({"simulate", "vehicles", "paramdoc", "cache"})


def top_level_parser() -> argparse.ArgumentParser:
    """The top level of the ``evtms`` parser (commands without their flags): what ``evtms --help`` prints."""
    p = argparse.ArgumentParser(prog="evtms", description=DESCRIPTION, epilog=EPILOG,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=f"evtms {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    for name, summary in COMMANDS:
        sub.add_parser(name, help=summary)
    return p


def main(argv=None, *, process: bool = False) -> int:
    """Entry point of the command line; returns the exit status (``process``: see :func:`console`)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv in ([], ["-h"], ["--help"], ["--version"]):
        top_level_parser().parse_args(argv or ["--help"])  # prints; exits 0
        return 0
    try:  # the command's own errors are the command line's (evtms.app.cli.main)
        ensure_address_space(LIBRARIES_ADDRESS_SPACE_BYTES, "loading the model's libraries (NumPy, numba, FASTSim)")
        skip_numba_probes()
        if process:
            gc.disable()
        try:
            cli = importlib.import_module("evtms.app.cli")
        finally:
            if process:
                gc.freeze()
                gc.enable()
    except MemoryError as exc:
        print(f"evtms: error: {str(exc) or 'out of memory while loading the libraries (ulimit -v)'}", file=sys.stderr)
        return 2
    return cli.main(argv)


def console() -> None:
    """The ``evtms`` process: :func:`main`, then :func:`end_process`."""
    argv = sys.argv[1:]
    end_process(main(argv, process=True), argv[0] if argv else None)


def end_process(code: int, command: str | None) -> None:
    """End the process with status ``code``: for a command of :data:`QUICK_EXIT_COMMANDS` run in one thread, run
    the exit handlers, flush standard output and error and leave without the interpreter's teardown; otherwise
    (or if the flush fails) as ``sys.exit`` does."""
    if command in QUICK_EXIT_COMMANDS and threading.active_count() == 1:
        atexit._run_exitfuncs()
        try:
            for stream in (sys.stdout, sys.stderr):
                if stream is not None and not stream.closed:
                    stream.flush()
        except (OSError, ValueError):  # e.g. a closed pipe: the interpreter's own exit reports it as before
            sys.exit(code)
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":
    console()
