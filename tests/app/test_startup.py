"""Start-up: ``evtms --version`` and ``evtms --help`` answer without importing the model's heavy dependencies."""
import os
import re
import subprocess
import sys
import tomllib

import pytest

import evtms
import evtms.__main__ as entry
from evtms.app import cli
from evtms.core.paths import REPO_ROOT

HEAVY = ("numba", "numpy", "pandas", "scipy", "fastsim", "CoolProp", "llvmlite")


def _imported(*args: str) -> tuple[set[str], subprocess.CompletedProcess]:
    """Top-level modules a ``python -X importtime -m evtms ARGS`` process imports, and the process."""
    env = {**os.environ, "PYTHONPATH": str(REPO_ROOT), "COLUMNS": "100"}
    proc = subprocess.run([sys.executable, "-X", "importtime", "-m", "evtms", *args], capture_output=True, text=True,
                          env=env, timeout=60)
    names = {m.group(1).strip().split(".")[0] for m in re.finditer(r"^import time:.*\|\s*(\S+)\s*$", proc.stderr,
                                                                      re.M)}
    return names, proc


@pytest.mark.parametrize("args", [("--version",), ("--help",), ()])
def test_version_and_help_import_none_of_the_heavy_packages(args):
    names, proc = _imported(*args)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "evtms" in names  # the measurement sees our imports at all
    assert not names & set(HEAVY), sorted(names & set(HEAVY))
    if args == ("--version",):
        assert proc.stdout == f"evtms {evtms.__version__}\n"
    else:
        assert proc.stdout.startswith("usage: evtms") and "simulate" in proc.stdout and "cache" in proc.stdout


def test_the_light_help_is_the_full_parsers_help(monkeypatch):
    """The table of commands the fast path prints is the one the command line builds (a new command needs both)."""
    monkeypatch.setenv("COLUMNS", "100")
    assert entry.top_level_parser().format_help() == cli.build_parser().format_help()


def test_other_commands_go_to_the_full_command_line(capsys):
    with pytest.raises(SystemExit) as info:
        entry.main(["simulate", "--t-amb", "-99"])  # the full parser's one-line error
    assert info.value.code == 2 and "evtms simulate: error: argument --t-amb" in capsys.readouterr().err


def test_the_console_script_is_the_light_entry_point():
    scripts = tomllib.loads((REPO_ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts == {"evtms": "evtms.__main__:main"}


def test_the_package_names_load_on_first_use():
    assert set(evtms.__all__) <= set(dir(evtms))
    for name in evtms.__all__:
        assert getattr(evtms, name) is not None
    assert evtms.simulate.__module__ == "evtms.model.simulation" and evtms.Scenario.__name__ == "Scenario"
    with pytest.raises(AttributeError, match="no attribute 'simulat'"):
        evtms.simulat  # noqa: B018
