"""Start-up: ``evtms --version`` and ``evtms --help`` answer without importing the model's heavy dependencies,
and ``evtms simulate`` imports the model only: no study, pandas, SciPy or cffi (numba's probes are skipped)."""
import json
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
    assert scripts == {"evtms": "evtms.__main__:console"}


def test_the_package_names_load_on_first_use():
    assert set(evtms.__all__) <= set(dir(evtms))
    for name in evtms.__all__:
        assert getattr(evtms, name) is not None
    assert evtms.simulate.__module__ == "evtms.model.simulation" and evtms.Scenario.__name__ == "Scenario"
    with pytest.raises(AttributeError, match="no attribute 'simulat'"):
        evtms.simulat  # noqa: B018


#: Imported by no warm ``evtms simulate`` process: the studies and their libraries, and numba's optional probes.
NOT_FOR_SIMULATE = ("evtms.studies", "pandas", "scipy", "cffi", "pycparser", "yaml", "fastsim", "CoolProp")

#: Runs ``python -m evtms ARGS`` in the process, then prints what it imported and whether SciPy imports after it.
_REPORTING = """
import atexit, json, runpy, sys
def report():
    blas = getattr(sys.modules.get("numba.np.arraymath"), "_HAVE_BLAS", None)
    names = sorted(sys.modules)
    import scipy.linalg.cython_blas, cffi  # numba's probes are unimportable only while numba starts
    print("IMPORTED " + json.dumps({"modules": names, "have_blas": blas, "scipy_after": "scipy.linalg" in sys.modules}),
          file=sys.stderr)
atexit.register(report)
sys.argv = ["evtms", *sys.argv[1:]]
runpy.run_module("evtms", run_name="__main__", alter_sys=True)
"""


def _reporting(*args: str, **env: str) -> tuple[dict, subprocess.CompletedProcess]:
    proc = subprocess.run([sys.executable, "-c", _REPORTING, *args], capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(REPO_ROOT), **env}, timeout=900)
    lines = [line for line in proc.stderr.splitlines() if line.startswith("IMPORTED ")]
    assert proc.returncode == 0 and lines, proc.stderr[-3000:]
    return json.loads(lines[-1].removeprefix("IMPORTED ")), proc


def _heavy(modules: list[str], names=NOT_FOR_SIMULATE) -> list[str]:
    return [m for m in modules if any(m == n or m.startswith(n + ".") for n in names)]


def test_simulate_imports_the_model_only_and_computes_the_same(winter_run):
    """A warm ``evtms simulate`` imports no study, pandas, SciPy or cffi, and prints the in-process summary."""
    report, proc = _reporting("simulate", "--season", "winter", "--json")
    assert "evtms.model.cosim" in report["modules"]  # the measurement sees the model
    assert _heavy(report["modules"]) == []
    # the cached code allocates nothing and calls none of numba's NumPy implementations: their modules stay unloaded
    assert _heavy(report["modules"], ("numba.np.arraymath", "numba.np.arrayobj", "numba.np.linalg")) == []
    assert report["have_blas"] in (None, False)  # numba's BLAS probe did not run, or ran without SciPy
    assert report["scipy_after"]  # and SciPy imports normally afterwards in the same process
    assert json.loads(proc.stdout) == json.loads(json.dumps(winter_run.summary))


_COMPILE_ONE = """
import json, sys
from evtms.core.imports import skip_numba_probes
if sys.argv[1] == "skip":
    skip_numba_probes()
from evtms.components.fluids import effectiveness
value = effectiveness(120.0, 400.0)
blas = getattr(sys.modules.get("numba.np.arraymath"), "_HAVE_BLAS", None)
probes = [m for m in ("scipy", "cffi") if m in sys.modules]
import scipy.linalg.cython_blas, cffi
print(json.dumps({"value": value, "have_blas": blas, "probes": probes, "hits": sum(effectiveness.stats.cache_hits.values()),
                  "scipy_after": "scipy.linalg" in sys.modules}))
"""


def test_a_compile_without_the_probes_works_and_scipy_imports_after(tmp_path):
    """From an empty cache, a process that skips numba's probes compiles (numba's registries load without
    SciPy or cffi: no BLAS for numba there), stores the code, and imports SciPy afterwards; a later process
    loads that code and computes the same as a process that compiled with the probes."""
    from evtms.components.fluids import effectiveness

    def run(mode: str, cache) -> dict:
        out = subprocess.run([sys.executable, "-c", _COMPILE_ONE, mode], capture_output=True, text=True, check=True,
                             env={**os.environ, "PYTHONPATH": str(REPO_ROOT), "EVTMS_CACHE_DIR": str(cache)},
                             timeout=600).stdout
        return json.loads(out)

    compiled = run("skip", tmp_path / "skip")
    assert compiled["probes"] == [] and compiled["have_blas"] is False and compiled["hits"] == 0
    assert compiled["scipy_after"]
    assert list((tmp_path / "skip").rglob("*.nbi"))  # stored
    loaded = run("skip", tmp_path / "skip")
    assert loaded["hits"] == 1 and loaded["probes"] == []
    with_probes = run("probe", tmp_path / "probe")
    assert with_probes["hits"] == 0 and with_probes["have_blas"] is True
    assert compiled["value"] == loaded["value"] == with_probes["value"] == effectiveness(120.0, 400.0)


@pytest.mark.slow
def test_simulate_compiles_the_whole_model_without_the_probes(tmp_path):
    """``evtms simulate`` from an empty cache (the whole model compiled with numba's probes skipped; FASTSim and
    CoolProp build the trace and the table) prints the summary of a process that compiled it with them."""
    report, proc = _reporting("simulate", "--season", "winter", "--json", EVTMS_CACHE_DIR=str(tmp_path / "cli"))
    assert _heavy(report["modules"], ("scipy", "cffi", "pycparser")) == [], _heavy(report["modules"])
    assert report["have_blas"] is False and report["scipy_after"]
    code = "import json, evtms; print(json.dumps(evtms.simulate(evtms.Scenario(season='winter')).summary))"
    plain = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=900,
                           env={**os.environ, "PYTHONPATH": str(REPO_ROOT),
                                "EVTMS_CACHE_DIR": str(tmp_path / "plain")}).stdout
    assert json.loads(proc.stdout) == json.loads(plain)


@pytest.mark.parametrize("command", [None, *(name for name, _ in entry.COMMANDS)])
def test_the_parser_of_one_command_is_the_full_parsers(command, monkeypatch):
    """``evtms COMMAND`` builds only that command's flags: its help and the top-level help are the full parser's."""
    monkeypatch.setenv("COLUMNS", "100")
    full, one = cli.build_parser(), cli.build_parser(command)
    assert one.format_help() == full.format_help()
    subs = [next(a for a in p._actions if a.dest == "command").choices for p in (full, one)]
    assert list(subs[0]) == list(subs[1])
    for name in subs[0] if command is None else [command]:
        assert subs[1][name].format_help() == subs[0][name].format_help(), name
    if command is not None:
        assert all(len(subs[1][name]._actions) == 1 for name in subs[1] if name != command)  # -h only
