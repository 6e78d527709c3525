"""Bad input and faults of the campaign commands (``map``, ``gsa``, ``calibrate``, ``sweep``), one row per failure.

Every row checks the promise of the command line: exit status 2 (130/143 for a signal), exactly one
line on standard error naming the flag or file and what is wrong, no traceback, and nothing created
or changed in the folder it was given.  The campaign rows replace the per-point and per-cell work
by a made-up row (``_fake_point``, ``_fake_cells``), so nothing here simulates; the fault rows run
several writers on one campaign, kill one in the middle of a row, and interrupt one with SIGINT and
SIGTERM, then check that every point is in the file exactly once.
"""
import json
import multiprocessing
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

import evtms
from evtms.app import cli
from evtms.core import campaign
from evtms.core.parameters import ParameterError
from evtms.model import parameter_sets, whr
from evtms.studies import gsa, sensitivity, uncertainty, whr_map
from evtms.studies.optimize import GAConfig

REPO = Path(evtms.__file__).resolve().parent.parent
TINY = GAConfig(population=2, generations=0, seed=3)


def _fake_point(item):
    index, mapping = item
    return {"index": index, **{k: index + 0.25 for k in gsa.OUTPUTS}}


def _snapshot(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.read_bytes() if p.is_file() else None for p in sorted(folder.rglob("*"))}


def _one_line(capsys, argv, fragment, status=2):
    try:
        code = cli.main(argv)
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    err = capsys.readouterr().err
    assert code == status, err
    assert err.count("\n") == 1 and "Traceback" not in err and fragment in err, err
    return err


@pytest.fixture
def fake_gsa(monkeypatch):
    monkeypatch.setattr(gsa, "_evaluate_point", _fake_point)


@pytest.fixture(scope="module")
def gsa_folder(tmp_path_factory):
    """A finished small Monte Carlo and Morris campaign (made-up outputs) to spoil one file of."""
    out = tmp_path_factory.mktemp("gsa")
    real = gsa._evaluate_point
    gsa._evaluate_point = _fake_point
    try:
        gsa.run_all(out, gsa.GSAConfig(morris_trajectories=2, mc_n=4), only=("morris", "mc"), backend="serial",
                    log=lambda m: None)
    finally:
        gsa._evaluate_point = real
    return out


# --------------------------------------------------------------------------- flags, before any work
@pytest.mark.parametrize("argv,fragment", [
    (["gsa", "morris", "--morris-trajectories", "0"], "--morris-trajectories: 0 is outside the allowed range"),
    (["gsa", "mc", "--mc-n", "0"], "--mc-n: 0 is outside the allowed range"),
    (["gsa", "mc", "--mc-n", "-1"], "--mc-n: -1 is outside the allowed range"),
    (["gsa", "mc", "--mc-n", "2.5"], "--mc-n"),
    (["gsa", "mc", "--workers", "0"], "--workers: 0 is outside the allowed range"),
    (["gsa", "mc", "--seed", "-1"], "--seed: -1 is outside the allowed range"),
    (["gsa", "mc", "--out-dir", "{file}"], "is a file; expected a folder"),
    (["gsa", "mc", "--out-dir", "{file}/sub"], "is a file, so"),
    (["gsa", "sobol", "--out-dir", "{here}/new"], "sobol: no Morris screening in"),
    (["gsa", "sobol", "mc"], "unrecognized arguments"),
    (["calibrate", "--max-inputs", "0"], "--max-inputs: 0 is outside the allowed range"),
    (["calibrate", "--workers", "0"], "--workers: 0 is outside the allowed range"),
    (["calibrate", "--popsize", "0"], "--popsize: 0 is outside the allowed range"),
    (["calibrate", "--out", "/nonexistent/x.json"], "--out: folder '/nonexistent' of '/nonexistent/x.json' does not"),
    (["calibrate", "--out", "{here}"], "is a folder; expected a file path"),
    (["map", "--part", "campaign", "--ambients", "-5,-5.0", "--out-dir", "{here}"], "--ambients: -5 is given twice"),
    (["map", "--part", "campaign", "--ambients", "-0,0", "--out-dir", "{here}"], "--ambients: 0 is given twice"),
    (["map", "--ambients", "-10,0", "--out-dir", "{here}"], "needs -5 (its reference)"),
    (["map", "--part", "rule", "--out-dir", "{here}/new"], "--part rule: no campaign results in"),
    (["simulate", "--season", "winter", "--whr", "S1", "--t-on", "auto"], "needs both --t-on and --t-off"),
    (["simulate", "--season", "winter", "--whr", "S1", "--t-off", "auto"], "needs both --t-on and --t-off"),
    (["sweep", "t-amb", "--values", "-10,10", "--season", "winter", "--whr", "S1", "--t-on", "50", "--t-off", "-8"],
     "--values: at t-amb 10: --t-off = -8 is outside the allowed range [10, 47]"),
    (["sweep", "t-amb", "--values", "10", "--season", "winter", "--whr", "S1", "--t-on", "50", "--t-off", "-8"],
     "--t-off = -8 is outside the allowed range [10, 47]"),
])
def test_campaign_flags_fail_in_one_line_and_create_nothing(tmp_path, capsys, argv, fragment):
    here = tmp_path / "out"
    here.mkdir()
    (tmp_path / "file").write_text("x")
    argv = [a.format(here=here, file=tmp_path / "file") for a in argv]
    before = _snapshot(tmp_path)
    _one_line(capsys, argv, fragment)
    assert _snapshot(tmp_path) == before


def test_sweep_checks_each_swept_ambient_as_simulate_does(tmp_path, monkeypatch, capsys):
    """-8 °C is a valid T_off at -10 °C (the same simulate runs): the sweep must reach its runs."""
    seen = []

    def fake_sweep(field, values, base, **kw):
        seen.append((field, list(values), base.temp_whr_off_celsius))
        return pd.DataFrame({field: values, "range_miles": 1.0, "time_cabin_outside_band_seconds": 0.0,
                             "depleted": False, "time_discharge_limited_seconds": 0.0})

    monkeypatch.setattr(sensitivity, "sweep", fake_sweep)
    argv = ["sweep", "t-amb", "--values", "-10,-20", "--season", "winter", "--whr", "S1", "--t-on", "50",
            "--t-off", "-8", "--backend", "serial"]
    assert cli.main(argv) == 0, capsys.readouterr().err
    assert seen == [("temp_amb_celsius", [-10.0, -20.0], -8.0)]
    capsys.readouterr()
    # the season's default ambient (-5 °C) would refuse -8; the swept ones decide
    _one_line(capsys, ["simulate", "--season", "winter", "--whr", "S1", "--t-on", "50", "--t-off", "-8"],
              "--t-off = -8 is outside the allowed range [-5, 47]")


# --------------------------------------------------------------------------- the WHR map campaign file
def _shipped_copy(folder: Path) -> Path:
    folder.mkdir(exist_ok=True)
    path = folder / whr_map.MAP_FILE.name
    shutil.copy(whr_map.MAP_FILE, path)
    return path


@pytest.mark.parametrize("flags,fragment", [
    (["--seed", "1"], "holds a campaign with seed 0, not 1; resume it with --seed 0 or use another --out-dir"),
    (["--population", "10"], "holds a campaign with population 50, not 10; resume it with --population 50"),
    (["--generations", "3"], "holds a campaign with generations 40, not 3"),
    (["--objective", "pwr_heat_pump_avg_watts"], "resume it with --objective pwr_heat_pump_comfort_watts"),
])
def test_map_resume_with_another_design_is_refused_and_changes_nothing(tmp_path, capsys, flags, fragment):
    path = _shipped_copy(tmp_path / "m")
    before = _snapshot(tmp_path)
    _one_line(capsys, ["map", "--part", "campaign", "--out-dir", str(path.parent), *flags], fragment)
    assert _snapshot(tmp_path) == before


def test_map_with_nothing_to_compute_takes_the_lock(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(whr_map, "_run_cells", lambda *a, **k: pytest.fail("nothing to compute"))
    path = _shipped_copy(tmp_path / "m")
    before = path.read_bytes()
    with campaign.CampaignLock(path):  # a live campaign on the file
        _one_line(capsys, ["map", "--part", "campaign", "--out-dir", str(path.parent)],
                  f"another campaign (pid {os.getpid()}) is writing it")
    assert path.read_bytes() == before
    assert cli.main(["map", "--part", "campaign", "--out-dir", str(path.parent)]) == 0
    assert path.read_bytes() == before and not Path(f"{path}.lock").exists()


def test_a_campaign_reached_through_a_link_takes_the_same_lock(tmp_path):
    real = tmp_path / "real"
    real.mkdir()
    (tmp_path / "link").symlink_to(real)
    with campaign.CampaignLog(real / "log.csv", lambda r: int(r["k"])) as log:
        log.append({"k": 1})
        with pytest.raises(ParameterError, match="another campaign"):
            campaign.CampaignLog(tmp_path / "link" / "log.csv", lambda r: int(r["k"])).__enter__()
        (real / "file.csv").symlink_to(real / "log.csv")
        with pytest.raises(ParameterError, match="another campaign"):
            campaign.CampaignLock(real / "file.csv").acquire()


def test_rule_part_without_the_reference_cells_writes_nothing(tmp_path, capsys):
    df = pd.read_csv(whr_map.MAP_FILE)
    df[df["temp_amb_celsius"] != -5.0].to_csv(tmp_path / whr_map.MAP_FILE.name, index=False)
    (tmp_path / "whr_rule.json").write_text("old rule")
    before = _snapshot(tmp_path)
    _one_line(capsys, ["map", "--part", "rule", "--out-dir", str(tmp_path)], "has no S1 cell at -5 °C")
    assert _snapshot(tmp_path) == before


# --------------------------------------------------------------------------- GSA campaign files of the wrong shape
@pytest.mark.parametrize("rel,text,fragment", [
    ("mc/campaign.json", "[]", "campaign.json: the campaign description is a JSON list, not an object"),
    ("mc/campaign.json", "null", "campaign.json: the campaign description is a JSON null, not an object"),
    ("mc/campaign.json", "{}", "campaign.json: the campaign description has no known 'method'"),
    ("mc/campaign.json", '{"method": "mc", "si', "campaign.json: the campaign description is not valid JSON"),
    ("mc/campaign.json", None, "results.csv: results without the campaign.json they belong to"),
    ("mc/samples.csv", "", "samples.csv: not a sample table"),
    ("mc/samples.csv", None, "campaign.json without samples.csv"),
    ("mc/samples.csv", "index,a\n0,1\n", "samples.csv: has no column"),
    ("mc/results.csv", "\x00garbage\n1\n2\n", "results.csv: 2 rows do not match its header"),
])
def test_gsa_campaign_files_of_the_wrong_shape_are_one_line(tmp_path, gsa_folder, fake_gsa, capsys, rel, text,
                                                           fragment):
    out = tmp_path / "g"
    shutil.copytree(gsa_folder, out)
    if text is None:
        (out / rel).unlink()
    else:
        (out / rel).write_text(text)
    before = _snapshot(out)
    _one_line(capsys, ["gsa", "mc", "--mc-n", "4", "--backend", "serial", "--out-dir", str(out)], fragment)
    assert _snapshot(out) == before


def test_a_cut_sample_table_is_never_taken_for_a_smaller_campaign(tmp_path, gsa_folder, fake_gsa, capsys):
    out = tmp_path / "g"
    shutil.copytree(gsa_folder, out)
    samples = out / "mc" / "samples.csv"
    lines = samples.read_bytes().splitlines(keepends=True)
    samples.write_bytes(b"".join(lines[:3]))  # 2 of 4 points
    _one_line(capsys, ["gsa", "mc", "--mc-n", "4", "--backend", "serial", "--out-dir", str(out)],
              "samples.csv: holds 2 points, not the 4")
    with pytest.raises(ParameterError, match="holds 2 points, not the 4"):
        gsa.load_campaign(out / "mc")


@pytest.mark.parametrize("text,fragment", [
    ("", "morris_indices.csv: not a Morris index table"),
    ("a,b\n1,2\n", "morris_indices.csv: has no column output"),
    ('"unterminated\n', "morris_indices.csv: not a Morris index table"),
    ("output,input,mu_star_relative\nx,cabin.nosuch,1.0\n", "names cabin.nosuch, not an uncertain input"),
    ("output,input,mu_star_relative\nx,cabin.a,nan\n", "non-finite mu_star_relative"),
])
def test_sobol_reads_a_morris_screening_of_the_wrong_shape_in_one_line(tmp_path, gsa_folder, fake_gsa, capsys, text,
                                                                      fragment):
    out = tmp_path / "g"
    shutil.copytree(gsa_folder, out)
    (out / "morris_indices.csv").write_text(text)
    before = _snapshot(out)
    _one_line(capsys, ["gsa", "sobol", "--sobol-n", "2", "--backend", "serial", "--out-dir", str(out)], fragment)
    assert _snapshot(out) == before


@pytest.mark.parametrize("text,fragment", [
    ("{}", "morris/campaign.json: the campaign description has no known 'method'"),
    ("[]", "morris/campaign.json: the campaign description is a JSON list"),
])
def test_calibrate_reads_a_screening_of_the_wrong_shape_in_one_line(tmp_path, gsa_folder, capsys, text, fragment):
    out = tmp_path / "g"
    shutil.copytree(gsa_folder, out)
    (out / "morris" / "campaign.json").write_text(text)
    _one_line(capsys, ["calibrate", "--gsa-dir", str(out), "--backend", "serial", "--out", str(tmp_path / "c.json")],
              fragment)
    assert not (tmp_path / "c.json").exists()


# --------------------------------------------------------------------------- data files the simulations read
@pytest.mark.parametrize("text,fragment", [
    ('{"parameters": {"nosuch": {"a": 1}}}', "unknown section(s) nosuch"),
    ('{"parameters": {"cabin": {"nosuch": 1}}}', "CabinParameters: unknown parameter(s) nosuch"),
    ('{"parameters": {"cabin": {"mass_interior_kilograms": -1e9}}}', "is outside the allowed range"),
    ("null", "expected a JSON object, got a JSON null"),
])
def test_a_calibration_file_naming_a_wrong_parameter_names_the_file(tmp_path, monkeypatch, capsys, text, fragment):
    bad = tmp_path / "paper_calibrated.json"
    bad.write_text(text)
    monkeypatch.setattr(parameter_sets, "data_file", lambda name: bad)
    parameter_sets.load_calibration.cache_clear()
    parameter_sets._calibrated_config.cache_clear()
    try:
        err = _one_line(capsys, ["simulate", "--parameters", "paper-calibrated", "--cycle", "udds", "--repeats", "1"],
                        fragment)
        assert f"{bad}: " in err
    finally:
        monkeypatch.undo()
        parameter_sets.load_calibration.cache_clear()
        parameter_sets._calibrated_config.cache_clear()


def test_a_rule_without_a_strategys_genes_names_the_file(tmp_path, monkeypatch, capsys):
    rule = json.loads(whr.RULE_FILE.read_text())
    rule["coefficients"].pop("temp_whr_on_celsius")
    bad = tmp_path / "whr_rule.json"
    bad.write_text(json.dumps(rule))
    monkeypatch.setattr(whr, "RULE_FILE", bad)
    _one_line(capsys, ["simulate", "--season", "winter", "--whr", "S1", "--t-on", "auto", "--t-off", "auto"],
              f"{bad} has no coefficients for --whr S1 (temp_whr_on_celsius)")


# --------------------------------------------------------------------------- faults: writers, SIGKILL, signals
def _gsa_writer(out: str, size: int, go, results) -> None:
    gsa._evaluate_point = _counted_point
    go.wait(30)
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline:
        try:
            gsa.run_campaign("mc", out, size=size, seed=5, inputs=uncertainty.uncertain_inputs()[:2],
                             backend="serial")
            results.put("done")
            return
        except ParameterError as exc:
            assert "another campaign" in str(exc), exc
            time.sleep(random.uniform(0.001, 0.01))
    results.put("timed out")


def _counted_point(item):
    with open(os.environ["EVTMS_TEST_COUNT"], "a") as f:  # every evaluation, whoever keeps its row
        f.write(f"{item[0]}\n")
    time.sleep(0.002)
    return _fake_point(item)


def test_gsa_writers_side_by_side_keep_every_point_once(tmp_path, monkeypatch):
    out, count = tmp_path / "mc", tmp_path / "evaluated"
    monkeypatch.setenv("EVTMS_TEST_COUNT", str(count))
    ctx = multiprocessing.get_context("fork")
    results, go = ctx.Queue(), ctx.Event()
    procs = [ctx.Process(target=_gsa_writer, args=(str(out), 30, go, results)) for _ in range(5)]
    for p in procs:
        p.start()
    go.set()  # all at once
    for p in procs:
        p.join(90)
        assert p.exitcode == 0
    assert [results.get(timeout=5) for _ in procs] == ["done"] * len(procs)
    _, samples, res = gsa.load_campaign(out)
    assert list(res.index) == list(samples.index) == list(range(30))
    assert sorted(int(i) for i in count.read_text().split()) == list(range(30))  # none evaluated twice
    assert sorted(p.name for p in out.iterdir()) == ["campaign.json", "results.csv", "samples.csv"]


_CHILD = """
import os, signal, sys, time
from evtms.app import cli
from evtms.studies import gsa, whr_map
mode = os.environ["EVTMS_TEST_MODE"]

def point(item):
    time.sleep(0.05)
    return {"index": item[0], **{k: item[0] + 0.25 for k in gsa.OUTPUTS}}

def cells(log, todo, n_cells, config, objective, scheduler_address, workers, progress):
    for cell in todo:
        time.sleep(0.05)
        log.append({**dict(zip(whr_map._CELL_KEYS, cell)), "seed": config.seed, "population": config.population,
                    "generations": config.generations, "objective": objective, "value": 1.5})

gsa._evaluate_point = point
whr_map._run_cells = cells
if mode == "kill-mid-row":  # the fourth row is cut after half its bytes, then the process dies
    real, rows = os.write, []

    def write(fd, data):
        if data.endswith(b"\\n") and fd not in (1, 2):
            rows.append(fd)
            if len(rows) == 4:
                real(fd, data[:len(data) // 2])
                os.kill(os.getpid(), signal.SIGKILL)
        return real(fd, data)

    os.write = write
sys.exit(cli.main(sys.argv[1:]))
"""


def _child(argv, mode, **kw):
    env = {**os.environ, "PYTHONPATH": str(REPO), "EVTMS_TEST_MODE": mode}
    return subprocess.Popen([sys.executable, "-c", _CHILD, *argv], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)


def _rows(path: Path) -> int:
    return max(0, path.read_bytes().count(b"\n") - 1) if path.exists() else 0


@pytest.mark.parametrize("command", ["gsa", "map"])
def test_sigkill_in_the_middle_of_a_row_loses_and_repeats_nothing(tmp_path, monkeypatch, command):
    if command == "gsa":
        argv = ["gsa", "mc", "--mc-n", "8", "--backend", "serial", "--out-dir", str(tmp_path)]
        log = tmp_path / "mc" / "results.csv"
    else:
        argv = ["map", "--part", "campaign", "--ambients", "-5", "--population", "2", "--generations", "0",
                "--out-dir", str(tmp_path)]
        log = tmp_path / whr_map.MAP_FILE.name
    p = _child(argv, "kill-mid-row")
    _, err = p.communicate(timeout=300)
    assert p.returncode == -signal.SIGKILL, err
    assert not log.read_bytes().endswith(b"\n")  # the cut row is there
    p = _child(argv, "resume")
    _, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    assert "discarded an incomplete last row" in err
    if command == "gsa":
        _, samples, res = gsa.load_campaign(tmp_path / "mc")
        assert list(res.index) == list(samples.index) == list(range(8))
    else:
        df = pd.read_csv(log)
        assert len(df) == len(whr_map.campaign_cells((-5.0,))) == len(df.drop_duplicates(list(whr_map._CELL_KEYS)))
    assert not [q.name for q in tmp_path.rglob("*") if q.name.endswith((".tmp", ".lock"))]


@pytest.mark.parametrize("sig,status,name", [(signal.SIGINT, 130, "SIGINT"), (signal.SIGTERM, 143, "SIGTERM")])
def test_an_interrupted_gsa_campaign_is_one_line_and_resumes_to_every_point_once(tmp_path, sig, status, name):
    argv = ["gsa", "mc", "--mc-n", "200", "--backend", "serial", "--out-dir", str(tmp_path)]
    log = tmp_path / "mc" / "results.csv"
    p = _child(argv, "slow")
    deadline = time.monotonic() + 120
    while _rows(log) < 3 and time.monotonic() < deadline and p.poll() is None:
        time.sleep(0.05)
    p.send_signal(sig)
    _, err = p.communicate(timeout=60)
    assert p.returncode == status, err
    assert err.count("\n") == 1 and f"interrupted by {name}" in err and "Traceback" not in err, err
    kept = _rows(log)
    assert 3 <= kept < 200  # the rows written before the signal stay
    assert not [q.name for q in tmp_path.rglob("*") if q.name.endswith((".tmp", ".lock"))]
    _, _, res = gsa.load_campaign(tmp_path / "mc")
    assert list(res.index) == list(range(kept))


@pytest.mark.parametrize("command,name,kind", [
    ("map", whr_map.MAP_FILE.name, "folder"), ("map", whr_map.MAP_FILE.name, "fifo"),
    ("map", "whr_map.campaign.json", "folder"), ("gsa", "mc/results.csv", "fifo"), ("gsa", "mc/campaign.json", "fifo"),
])
def test_a_campaign_file_that_is_no_regular_file_is_one_line_not_a_hang(tmp_path, capsys, fake_gsa, monkeypatch,
                                                                        command, name, kind):
    monkeypatch.setattr(whr_map, "_run_cells", lambda *a, **k: pytest.fail("nothing may run"))
    target = tmp_path / name
    target.parent.mkdir(exist_ok=True)
    if name.endswith(".campaign.json"):
        shutil.copy(whr_map.MAP_FILE, tmp_path / whr_map.MAP_FILE.name)
    if kind == "folder":
        target.mkdir()
    else:
        os.mkfifo(target)  # reading it would block for ever
    argv = (["map", "--part", "campaign", "--ambients", "-5", "--out-dir", str(tmp_path)] if command == "map" else
            ["gsa", "mc", "--mc-n", "4", "--backend", "serial", "--out-dir", str(tmp_path)])
    before = _snapshot(tmp_path) if kind == "folder" else None
    _one_line(capsys, argv, f"{target}: is {'a folder' if kind == 'folder' else 'not a regular file'}; expected")
    if before is not None:
        assert _snapshot(tmp_path) == before


def test_the_rule_is_never_fitted_on_a_campaign_still_running(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(whr_map, "evaluate_rules", lambda *a, **k: pytest.fail("nothing may be evaluated"))
    path = _shipped_copy(tmp_path)
    before = _snapshot(tmp_path)
    with campaign.CampaignLock(path):  # the campaign is still writing
        _one_line(capsys, ["map", "--part", "rule", "--out-dir", str(tmp_path)], "another campaign")
    assert _snapshot(tmp_path) == before


def _open_file_limit(soft: int, hard: int):
    import resource

    return lambda: resource.setrlimit(resource.RLIMIT_NOFILE, (soft, hard))


@pytest.mark.parametrize("argv", [
    ["optimize", "--whr", "S1", "--population", "2", "--generations", "0", "--backend", "dask"],
    ["optimize", "--whr", "S1", "--population", "2", "--generations", "0", "--backend", "processes", "--workers", "2"],
    ["map", "--part", "campaign", "--ambients", "5", "--population", "2", "--generations", "0"],
    ["gsa", "morris", "--backend", "dask"],
    ["sweep", "t-amb", "--values", "0,5", "--season", "winter", "--workers", "2"],
])
def test_too_few_open_files_is_one_line_before_any_work(tmp_path, argv):
    """Below the open-file limit a Dask cluster logs "Too many open files" without end: refused up front."""
    out = tmp_path / "out"
    if argv[0] in ("map", "gsa"):
        argv = [*argv, "--out-dir", str(out)]
    proc = subprocess.run([sys.executable, "-m", "evtms", *argv], capture_output=True, text=True, timeout=120,
                          preexec_fn=_open_file_limit(16, 16), cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert proc.stderr.count("\n") == 1 and "open files" in proc.stderr and "ulimit -n" in proc.stderr, proc.stderr
    assert ("--backend serial" in proc.stderr) == (argv[0] != "map")  # map has no serial backend
    assert not out.exists() and proc.stdout == ""


def test_a_low_soft_open_file_limit_is_raised_to_what_the_pool_needs(tmp_path):
    code = ("import resource; from evtms.model import parallel as p; "
            "need = p.open_files_needed('dask', 2); p.check_limits('dask', 2); "
            "soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE); print(need, soft, hard)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                          preexec_fn=_open_file_limit(16, 4096), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    need, soft, hard = map(int, proc.stdout.split())
    assert soft == need > 16 and hard == 4096


def _address_space_limit(limit_bytes: int):
    import resource

    return lambda: resource.setrlimit(resource.RLIMIT_AS, (limit_bytes, limit_bytes))


@pytest.mark.parametrize("kibibytes, argv, fragment", [
    (1_000_000, ["optimize", "--whr", "S1", "--population", "2", "--generations", "0", "--backend", "dask"],
     "a local Dask cluster of 2 workers needs about"),
    (1_000_000, ["simulate", "--season", "winter"], "compiling"),
    (500_000, ["simulate", "--season", "winter"], "loading the model's libraries"),
    (300_000, ["sweep", "t-amb", "--values", "0,5"], "loading the model's libraries"),
])
def test_too_little_address_space_is_one_line_not_an_abort(tmp_path, kibibytes, argv, fragment):
    """``ulimit -v`` below what the libraries, a Dask cluster or LLVM's compile need: one line, exit 2
    (before: a MemoryError traceback, OpenBLAS's SIGINT, a thread that cannot start, or LLVM's SIGABRT).
    An empty cache folder makes the compile happen."""
    env = {**os.environ, "EVTMS_CACHE_DIR": str(tmp_path / "cache")}
    proc = subprocess.run([sys.executable, "-m", "evtms", *argv], capture_output=True, text=True, timeout=300,
                          preexec_fn=_address_space_limit(kibibytes * 1024), cwd=tmp_path, env=env)
    assert proc.returncode == 2, proc.stderr[-2000:]
    lines = [ln for ln in proc.stderr.splitlines() if "cache folder" not in ln]
    assert len(lines) == 1 and "out of memory" in lines[0] and "ulimit -v" in lines[0] and fragment in lines[0], \
        proc.stderr


@pytest.mark.parametrize("argv, fragment", [
    (["year", "--weather", "greensboro", "--vehicle", "2020 Chevrolet Bolt EV thrml.yaml", "--parameters",
      "paper-calibrated"], "--parameters paper-calibrated: a fit of the model3-sr thermal set"),
    (["optimize", "--whr", "S1", "--parameters", "fitted"], "--parameters: invalid choice: 'fitted'"),
])
def test_parameters_on_every_simulating_command_is_checked_before_work(capsys, argv, fragment):
    _one_line(capsys, argv, fragment)
