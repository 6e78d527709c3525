"""Campaign files never lose, duplicate or corrupt a row; campaign commands fail in one line.

The campaign log (:mod:`evtms.core.campaign`) under concurrent writers, a torn last row, failing
writes and a second campaign design; the map and GSA campaigns on it (their per-cell work replaced
by a fake row, so nothing here simulates); the rule written only after its evaluation; and the bad
flags and data files of the campaign commands, each one line with exit status 2.
"""
import errno
import hashlib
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

import numpy as np
import pandas as pd
import pytest

import evtms
from evtms.app import cli
from evtms.core import campaign
from evtms.core.parameters import ParameterError
from evtms.model import parameter_sets, whr
from evtms.studies import gsa, uncertainty, whr_map
from evtms.studies.optimize import GAConfig

REPO = Path(evtms.__file__).resolve().parent.parent
TINY = GAConfig(population=2, generations=0, seed=3)


def _key(row):
    return int(row["k"])


def _tmp_files(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith((".tmp", ".lock")))


# --------------------------------------------------------------------------- the log itself
def _writer(path: str, keys: list[int], marker: str, go, out) -> None:
    """Append every missing key, retrying while another writer holds the file; report overlaps of holders."""
    go.wait(30)
    overlaps = 0
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline:
        try:
            with campaign.CampaignLog(path, _key) as log:
                try:  # nobody else may hold the file now
                    fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
                    os.close(fd)
                except FileExistsError:
                    overlaps += 1
                for k in keys:
                    if k not in log.keys:
                        log.append({"k": k, "pid": os.getpid(), "x": k / 7.0, "note": "a, \"quoted\" field"})
                        time.sleep(0.001)
                with_marker = Path(marker)
                with_marker.unlink(missing_ok=True)
            break
        except ParameterError as exc:
            assert "another campaign" in str(exc)
            time.sleep(random.uniform(0.001, 0.01))
    out.put(overlaps)


def test_concurrent_writers_keep_every_row_once(tmp_path):
    path = tmp_path / "log.csv"
    keys = list(range(40))
    ctx = multiprocessing.get_context("fork")
    out, go = ctx.Queue(), ctx.Event()
    procs = [ctx.Process(target=_writer, args=(str(path), random.Random(i).sample(keys, len(keys)),
                                               str(tmp_path / "holder"), go, out)) for i in range(6)]
    for p in procs:
        p.start()
    go.set()  # all at once
    for p in procs:
        p.join(90)
        assert p.exitcode == 0
    assert sum(out.get(timeout=5) for _ in procs) == 0  # never two holders at once
    df = pd.read_csv(path)
    assert sorted(df["k"]) == keys  # every row, once
    assert df["note"].eq('a, "quoted" field').all() and np.allclose(df["x"], df["k"] / 7.0)
    assert _tmp_files(tmp_path) == []


def test_the_lock_is_refused_while_held_and_free_when_its_holder_dies(tmp_path):
    path = tmp_path / "log.csv"
    ctx = multiprocessing.get_context("fork")
    ready = ctx.Event()

    def hold():
        with campaign.CampaignLock(path):
            ready.set()
            time.sleep(60)

    child = ctx.Process(target=hold)
    child.start()
    try:
        assert ready.wait(20)
        with pytest.raises(ParameterError, match=rf"another campaign \(pid {child.pid}\) is writing it"):
            campaign.CampaignLog(path, _key).__enter__()
    finally:
        os.kill(child.pid, signal.SIGKILL)  # no clean-up: the kernel drops the lock
        child.join(10)
    with campaign.CampaignLog(path, _key) as log:
        assert log.lock.held and (tmp_path / "log.csv.lock").read_text().strip() == str(os.getpid())
    assert not (tmp_path / "log.csv.lock").exists()


def test_a_lock_file_nobody_holds_is_taken_whatever_pid_it_names(tmp_path):
    path = tmp_path / "log.csv"
    (tmp_path / "log.csv.lock").write_text(str(os.getppid()))  # a live, unrelated process
    with campaign.CampaignLock(path) as lock:
        assert lock.held


def test_a_forked_worker_does_not_keep_the_lock(tmp_path):
    path = tmp_path / "log.csv"
    lock = campaign.CampaignLock(path).acquire()
    pid = os.fork()
    if pid == 0:  # a pool worker forked while the campaign holds the lock
        time.sleep(30)
        os._exit(0)
    try:
        lock.release()
        with campaign.CampaignLock(path) as again:  # taken at once, while the forked worker lives
            assert again.held
    finally:
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)


def test_a_cut_last_row_is_discarded_on_resume(tmp_path, capsys):
    path = tmp_path / "log.csv"
    path.write_bytes(b"k,x\n0,1.5\n1,2.5\n2,3")  # killed in the middle of the third row
    with campaign.CampaignLog(path, _key) as log:
        assert log.keys == {0, 1}
        assert path.read_bytes() == b"k,x\n0,1.5\n1,2.5\n"
        log.append({"k": 2, "x": 3.5})
    assert "discarded an incomplete last row" in capsys.readouterr().err
    assert path.read_bytes() == b"k,x\n0,1.5\n1,2.5\n2,3.5\n"


def test_a_glued_row_and_repeats_are_dropped_but_a_foreign_file_is_never(tmp_path):
    path = tmp_path / "log.csv"
    path.write_bytes(b"k,x\n0,1\n1,2\n1,9\n2,3,4\n3,4\n")  # a repeat and a row glued onto a cut one
    with campaign.CampaignLog(path, _key) as log:
        assert log.keys == {0, 1, 3} and log.rows[1]["x"] == "2"
    foreign = b"k,x\n0;1\n1;2\n2;3\n"
    path.write_bytes(foreign)
    with pytest.raises(ParameterError, match="3 rows do not match its header"):
        campaign.CampaignLog(path, _key).__enter__()
    assert path.read_bytes() == foreign and _tmp_files(tmp_path) == []


def test_a_failing_append_leaves_only_whole_rows(tmp_path, monkeypatch):
    path = tmp_path / "log.csv"
    real = os.write
    with campaign.CampaignLog(path, _key) as log:
        log.append({"k": 0, "x": 1.0})

        def half(fd, data):  # the disk fills in the middle of the row
            return real(fd, data[:len(data) // 2]) if fd == log._fd else real(fd, data)

        monkeypatch.setattr(os, "write", half)
        with pytest.raises(OSError) as exc:
            log.append({"k": 1, "x": 2.0})
        assert exc.value.errno == errno.ENOSPC
        monkeypatch.setattr(os, "write", real)
        assert path.read_bytes() == b"k,x\n0,1\n" and log.keys == {0}
        assert log.append({"k": 0, "x": 5.0}) is False  # a repeated key is never written
    assert path.read_bytes() == b"k,x\n0,1\n"


def test_a_failed_rewrite_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    path = tmp_path / "log.csv"
    path.write_bytes(b"k,x\n2,1\n1,2\n")
    os.chmod(path, 0o640)
    with campaign.CampaignLog(path, _key) as log:
        def full(fd):
            raise OSError(errno.ENOSPC, "No space left on device")

        monkeypatch.setattr(campaign.os, "fsync", full)
        with pytest.raises(OSError):
            log.reorder(lambda r: int(r["k"]))
        monkeypatch.undo()
    assert path.read_bytes() == b"k,x\n2,1\n1,2\n" and _tmp_files(tmp_path) == []
    with campaign.CampaignLog(path, _key) as log:
        assert log.reorder(lambda r: int(r["k"])) and not log.reorder(lambda r: int(r["k"]))
    assert path.read_bytes() == b"k,x\n1,2\n2,1\n" and (os.stat(path).st_mode & 0o777) == 0o640


def test_check_design_names_the_flag():
    campaign.check_design("f.csv", {"seed": ["0"]}, {"seed": 0}, {"seed": "--seed"})
    with pytest.raises(ParameterError, match="seed 0, not 1; resume it with --seed 0"):
        campaign.check_design("f.csv", {"seed": ["0"]}, {"seed": 1}, {"seed": "--seed"})
    with pytest.raises(ParameterError, match="mixes seed 0, 1"):
        campaign.check_design("f.csv", {"seed": ["0", "1"]}, {"seed": 0}, {"seed": "--seed"})


# --------------------------------------------------------------------------- the WHR map campaign
def _fake_cells(log, todo, n_cells, config, objective, scheduler_address, workers, progress):
    """Stands in for the Dask part of :func:`whr_map.run_campaign`: one made-up row per cell."""
    for cell in todo:
        row = dict(zip(whr_map._CELL_KEYS, cell))
        row.update(seed=config.seed, population=config.population, generations=config.generations,
                   objective=objective, pid=os.getpid(), value=float(hash(cell) % 1000))
        with open(f"{log.path}.computed", "a") as f:  # every computation, whoever keeps its row
            f.write(f"{cell}\n")
        log.append(row)
        time.sleep(0.01)


def _map_writer(path: str, cells: list, go, out) -> None:
    go.wait(30)
    done = False
    for _ in range(2000):
        try:
            whr_map.run_campaign(path, cells, TINY, progress=False)
            done = True
            break
        except ParameterError as exc:
            assert "another campaign" in str(exc)
            time.sleep(random.uniform(0.001, 0.01))
    out.put(done)


def test_map_campaigns_side_by_side_never_duplicate_a_cell(tmp_path, monkeypatch):
    monkeypatch.setattr(whr_map, "_run_cells", _fake_cells)
    path = tmp_path / "map.csv"
    cells = whr_map.campaign_cells((-5.0, 0.0), ("wltc3b", "udds"), ("cold1", "cold2"))
    ctx = multiprocessing.get_context("fork")
    out, go = ctx.Queue(), ctx.Event()
    procs = [ctx.Process(target=_map_writer, args=(str(path), random.Random(i).sample(cells, len(cells)), go, out))
             for i in range(5)]
    for p in procs:
        p.start()
    go.set()  # all at once
    for p in procs:
        p.join(120)
        assert p.exitcode == 0
    assert all(out.get(timeout=5) for _ in procs)
    df = pd.read_csv(path)
    assert len(df) == len(cells) == len(df.drop_duplicates(list(whr_map._CELL_KEYS)))
    computed = (tmp_path / "map.csv.computed").read_text().splitlines()
    assert len(computed) == len(set(computed)) == len(cells)  # no cell computed twice
    assert _tmp_files(tmp_path) == []


def test_map_resume_refuses_another_seed_and_repeated_ambients(tmp_path, monkeypatch):
    monkeypatch.setattr(whr_map, "_run_cells", _fake_cells)
    path = tmp_path / "map.csv"
    whr_map.run_campaign(path, [("S1", -5, "udds", "cold1")], TINY, progress=False)
    assert json.loads(whr_map.design_file(path).read_text())["seed"] == TINY.seed
    with pytest.raises(ParameterError, match=f"seed {TINY.seed}, not 4; resume it with --seed {TINY.seed}"):
        whr_map.run_campaign(path, [("S1", -5.0, "udds", "cold2")], TINY.replace(seed=4), progress=False)
    with pytest.raises(ParameterError, match="--population 2"):
        whr_map.run_campaign(path, [("S1", -5.0, "udds", "cold2")], TINY.replace(population=4), progress=False)
    with pytest.raises(ParameterError, match="is given twice"):
        whr_map.run_campaign(path, [("S1", -5.0, "udds", "cold2"), ("S1", -5, "udds", "cold2")], TINY,
                             progress=False)
    # -5 stored, -5.0 asked for: one cell, not run again; -0 and 0 likewise
    df = whr_map.run_campaign(path, [("S1", -5.0, "udds", "cold1"), ("S2", -0.0, "udds", "cold1")], TINY,
                              progress=False)
    df = whr_map.run_campaign(path, [("S1", -5.0, "udds", "cold1"), ("S2", 0, "udds", "cold1")], TINY,
                              progress=False)
    assert len(df) == 2 and sorted(df["strategy"]) == ["S1", "S2"]
    assert whr_map.unique_cells([("S1", 1e-7, "udds", "cold1")]) == [("S1", 1e-7, "udds", "cold1")]


def test_the_shipped_map_loads_and_a_no_op_run_leaves_it_byte_for_byte(tmp_path, monkeypatch):
    def never(*a, **k):
        raise AssertionError("nothing to compute")

    monkeypatch.setattr(whr_map, "_run_cells", never)
    path = tmp_path / whr_map.MAP_FILE.name
    shutil.copy(whr_map.MAP_FILE, path)
    before = path.read_bytes()
    df = whr_map.run_campaign(path, progress=False)
    pd.testing.assert_frame_equal(df, pd.read_csv(whr_map.MAP_FILE))
    assert path.read_bytes() == before and len(df) == len(whr_map.campaign_cells())
    design = json.loads(whr_map.design_file(path).read_text())
    assert design["seed"] == int(df["seed"].iloc[0]) and design["versions"] == "not recorded"
    # a shuffled copy is sorted by a rename; a cut last row of a killed run is dropped first
    lines = before.splitlines(keepends=True)
    body = lines[1:]
    random.Random(0).shuffle(body)
    path.write_bytes(lines[0] + b"".join(body) + body[0][:40])
    df2 = whr_map.run_campaign(path, progress=False)
    assert path.read_bytes() == before
    pd.testing.assert_frame_equal(df2, df)
    assert _tmp_files(tmp_path) == []


def _limit_file_size(limit):
    import resource

    return lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))


@pytest.mark.parametrize("shuffled", [False, True], ids=["sorted", "shuffled"])
def test_map_under_a_file_size_limit_never_cuts_the_campaign(tmp_path, shuffled):
    """``ulimit -f 16``: a run with nothing to compute must not truncate the map (a shuffled copy needs a rewrite)."""
    path = tmp_path / whr_map.MAP_FILE.name
    lines = whr_map.MAP_FILE.read_bytes().splitlines(keepends=True)
    body = lines[1:]
    if shuffled:
        random.Random(1).shuffle(body)
    path.write_bytes(lines[0] + b"".join(body))
    before = path.read_bytes()
    assert len(before) > 16 * 1024
    run = subprocess.run([sys.executable, "-m", "evtms", "map", "--part", "campaign", "--out-dir", str(tmp_path)],
                         capture_output=True, text=True, preexec_fn=_limit_file_size(16 * 1024),
                         env={**os.environ, "PYTHONPATH": str(REPO)}, timeout=300)
    assert path.read_bytes() == before  # the rewrite failed before its rename, or was not needed
    assert (run.returncode != 0) if shuffled else (run.returncode == 0), run.stderr
    assert _tmp_files(tmp_path) == []


# --------------------------------------------------------------------------- the GSA campaigns
def _fake_point(item):
    index, mapping = item
    return {"index": index, **{k: float(index) + 0.25 for k in gsa.OUTPUTS}}


@pytest.fixture
def fake_gsa(monkeypatch):
    monkeypatch.setattr(gsa, "_evaluate_point", _fake_point)
    return uncertainty.uncertain_inputs()[:2]


def test_gsa_resume_discards_a_cut_row_and_never_glues_onto_it(tmp_path, fake_gsa):
    out = tmp_path / "mc"
    gsa.run_campaign("mc", out, size=6, seed=1, inputs=fake_gsa, backend="serial", limit=3)
    results = out / "results.csv"
    data = results.read_bytes()
    results.write_bytes(data[:-7])  # SIGKILL in the middle of the third row
    gsa.run_campaign("mc", out, size=6, seed=1, inputs=fake_gsa, backend="serial")
    meta, samples, res = gsa.load_campaign(out)
    assert list(res.index) == list(range(6)) and np.allclose(res.to_numpy(), np.arange(6)[:, None] + 0.25)
    assert meta["status"] == "complete"
    assert _tmp_files(out) == []


def test_gsa_refuses_a_second_writer_and_another_seed(tmp_path, fake_gsa):
    out = tmp_path / "mc"
    gsa.run_campaign("mc", out, size=4, seed=1, inputs=fake_gsa, backend="serial", limit=1)
    with campaign.CampaignLock(out / "results.csv"):
        with pytest.raises(ParameterError, match="another campaign"):
            gsa.run_campaign("mc", out, size=4, seed=1, inputs=fake_gsa, backend="serial")
    with pytest.raises(ParameterError, match="seed 1, not 2\\); resume it with --seed 1"):
        gsa.run_campaign("mc", out, size=4, seed=2, inputs=fake_gsa, backend="serial")
    assert len(pd.read_csv(out / "results.csv")) == 1


@pytest.mark.parametrize("kwargs,fragment", [
    ({"size": 0}, "--mc-n: expected a whole number of at least 2, got 0"),
    ({"size": -1}, "--mc-n: expected a whole number of at least 2"),
    ({"size": 4, "seed": -1}, "--seed: expected a whole number of at least 0"),
    ({"size": 4, "chunk": 0}, "chunk: expected a whole number of at least 1"),
])
def test_gsa_arguments_are_checked_before_anything_is_created(tmp_path, fake_gsa, kwargs, fragment):
    with pytest.raises(ParameterError, match=fragment):
        gsa.run_campaign("mc", tmp_path / "mc", inputs=fake_gsa, backend="serial", **kwargs)
    assert not (tmp_path / "mc").exists()
    (tmp_path / "file").write_text("x")
    with pytest.raises(ParameterError, match="is a file"):
        gsa.run_campaign("mc", tmp_path / "file" / "mc", size=4, inputs=fake_gsa, backend="serial")


# --------------------------------------------------------------------------- the rule
def _stored_evaluation(*args, **kwargs):
    return pd.read_csv(whr_map.RULE_EVALUATION_FILE)


def test_the_rule_is_written_only_after_its_evaluation_and_with_it(tmp_path, monkeypatch):
    rule_file, ev_file = tmp_path / "whr_rule.json", tmp_path / whr_map.RULE_EVALUATION_FILE.name
    rule_file.write_text("old rule")
    ev_file.write_text("old evaluation")
    campaign_df = pd.read_csv(whr_map.MAP_FILE)

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(whr_map, "evaluate_rules", interrupted)
    with pytest.raises(KeyboardInterrupt):
        whr_map.write_rule(campaign_df, data_dir=tmp_path)
    assert rule_file.read_text() == "old rule" and ev_file.read_text() == "old evaluation"
    with pytest.raises(ParameterError, match="no S1 cell at -5 °C on wltc3b with 2 laps"):
        whr_map.write_rule(campaign_df[campaign_df["temp_amb_celsius"] != -5.0], data_dir=tmp_path)
    mixed = campaign_df.assign(seed=np.arange(len(campaign_df)) % 2)
    with pytest.raises(ParameterError, match="mixes seed 0, 1"):
        whr_map.write_rule(mixed, data_dir=tmp_path)
    assert rule_file.read_text() == "old rule" and ev_file.read_text() == "old evaluation"
    monkeypatch.setattr(whr_map, "evaluate_rules", _stored_evaluation)
    rule, _ = whr_map.write_rule(campaign_df, data_dir=tmp_path)
    assert whr.load_rule(rule_file) == rule and len(pd.read_csv(ev_file)) == len(_stored_evaluation())
    assert _tmp_files(tmp_path) == []


def test_a_rule_beside_an_evaluation_not_its_own_is_refused(tmp_path, monkeypatch):
    """The rule stores its evaluation's SHA-256 and the evaluation is renamed first: a fit killed between the
    two renames (new evaluation, old rule) leaves a pair that is refused in one line, not read as one."""
    for name in (whr_map.GRID_S1_FILE, whr_map.GRID_S2_FILE, whr_map.GA_SEEDS_FILE, whr_map.GA_PATH_FILE,
                 whr_map.MAP_FILE, whr_map.HEAT_PUMP_OBJECTIVE_FILE, whr_map.LONG_DRIVES_FILE):
        shutil.copy(name, tmp_path / name.name)
    monkeypatch.setattr(whr_map, "evaluate_rules", _stored_evaluation)
    rule, _ = whr_map.write_rule(pd.read_csv(whr_map.MAP_FILE), data_dir=tmp_path)
    ev_file = tmp_path / whr_map.RULE_EVALUATION_FILE.name
    assert rule["evaluation_sha256"] == hashlib.sha256(ev_file.read_bytes()).hexdigest()
    assert whr_map.load_stored(tmp_path).rule == rule
    ev_file.write_text(ev_file.read_text().replace("S1", "S2", 1))  # a later fit's table beside this rule
    with pytest.raises(ParameterError, match="is not the evaluation of the WHR rule"):
        whr_map.load_stored(tmp_path)
    # the shipped pair belongs together
    assert whr.load_rule()["evaluation_sha256"] == hashlib.sha256(whr_map.RULE_EVALUATION_FILE.read_bytes()).hexdigest()


# --------------------------------------------------------------------------- one line, exit 2
def _one_line(capsys, argv, fragment):
    try:
        code = cli.main(argv)
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err and fragment in err, err


@pytest.mark.parametrize("argv,fragment", [
    (["gsa", "morris", "--morris-trajectories", "0"], "--morris-trajectories: 0 is outside the allowed range"),
    (["gsa", "mc", "--mc-n", "0"], "--mc-n: 0 is outside the allowed range"),
    (["gsa", "mc", "--mc-n", "-1"], "--mc-n: -1 is outside the allowed range"),
    (["gsa", "mc", "--workers", "0"], "--workers: 0 is outside the allowed range"),
    (["gsa", "mc", "--seed", "-1"], "--seed: -1 is outside the allowed range"),
    (["gsa", "mc", "--out-dir", "{file}"], "is a file; expected a folder"),
    (["gsa", "sobol", "--out-dir", "{here}", "--backend", "serial"], "sobol: no Morris screening in"),
    (["calibrate", "--max-inputs", "0"], "--max-inputs: 0 is outside the allowed range"),
    (["calibrate", "--workers", "0"], "--workers: 0 is outside the allowed range"),
    (["calibrate", "--popsize", "0"], "--popsize: 0 is outside the allowed range"),
    (["calibrate", "--out", "/nonexistent/x.json"], "--out: folder '/nonexistent' of '/nonexistent/x.json' does not"),
    (["map", "--part", "campaign", "--ambients", "-5,-5.0", "--out-dir", "{here}"], "--ambients: -5 is given twice"),
    (["map", "--ambients", "-10,0", "--out-dir", "{here}"], "needs -5 (its reference)"),
    (["simulate", "--season", "winter", "--whr", "S1", "--t-on", "auto"], "--t-off is missing"),
    (["simulate", "--season", "winter", "--whr", "S1", "--t-off", "auto"], "--t-on is missing"),
])
def test_campaign_commands_fail_in_one_line(tmp_path, capsys, argv, fragment):
    here = tmp_path / "out"
    here.mkdir()
    (tmp_path / "file").write_text("x")
    argv = [a.format(here=here, file=tmp_path / "file") for a in argv]
    _one_line(capsys, argv, fragment.format(here=here))
    assert list(here.iterdir()) == []


def test_sobol_before_morris_creates_nothing(tmp_path, capsys):
    _one_line(capsys, ["gsa", "sobol", "--out-dir", str(tmp_path / "new")], "sobol: no Morris screening in")
    assert list(tmp_path.iterdir()) == []


def test_rule_part_without_the_reference_ambient_writes_nothing(tmp_path, capsys):
    df = pd.read_csv(whr_map.MAP_FILE)
    df[df["temp_amb_celsius"] != -5.0].to_csv(tmp_path / whr_map.MAP_FILE.name, index=False)
    before = sorted(p.name for p in tmp_path.iterdir())
    _one_line(capsys, ["map", "--part", "rule", "--out-dir", str(tmp_path)], "no S1 cell at -5 °C")
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_scenario_auto_needs_both_s1_thresholds():
    with pytest.raises(ParameterError, match="needs both Scenario.temp_whr_on_celsius and Scenario.temp_whr_off_celsius.*; Scenario.temp_whr_off_celsius is missing"):
        evtms.Scenario(season="winter", whr="S1", temp_whr_on_celsius="auto")
    with pytest.raises(ParameterError, match="needs both Scenario.temp_whr_on_celsius and Scenario.temp_whr_off_celsius.*; Scenario.temp_whr_on_celsius is missing"):
        evtms.Scenario(season="winter", whr="S1", temp_whr_off_celsius="auto")
    both = evtms.Scenario(season="winter", whr="S1", temp_whr_on_celsius="auto", temp_whr_off_celsius="auto")
    assert both.whr == "S0" or both.temp_whr_on_celsius - both.temp_whr_off_celsius >= whr.HYSTERESIS_MIN_KELVIN


_RULE = json.loads(whr.RULE_FILE.read_text())


@pytest.mark.parametrize("text,fragment", [
    ("{}", "'coefficients' is missing"),
    ("[]", "a JSON list, not an object"),
    ("null", "a JSON null, not an object"),
    ("", "the WHR rule is empty"),
    ('{"form": "linear", "coeff', "not valid JSON"),
    (json.dumps({**_RULE, "coefficients": {**_RULE["coefficients"], "q_whr_watts": [1.0, 2.0]}}),
     "'coefficients' of q_whr_watts: expected 4 finite numbers"),
    (json.dumps({**_RULE, "coefficients": {**_RULE["coefficients"], "temp_whr_on_celsius": [1, 2, float("nan"), 3]}}),
     "'coefficients' of temp_whr_on_celsius: expected 4 finite numbers"),
    (json.dumps({**_RULE, "cycles": []}), "'cycles' is missing, empty or not an object"),
    (json.dumps({**_RULE, "temp_amb_range_celsius": [10, -20]}), "'temp_amb_range_celsius'"),
])
def test_a_rule_file_of_the_wrong_shape_is_one_line(tmp_path, monkeypatch, capsys, text, fragment):
    bad = tmp_path / "whr_rule.json"
    bad.write_text(text)
    monkeypatch.setattr(whr, "RULE_FILE", bad)
    _one_line(capsys, ["simulate", "--season", "winter", "--whr", "S2", "--q-whr", "auto"], f"{bad}: ")
    with pytest.raises(ParameterError, match=fragment):
        whr.load_rule(bad)


@pytest.mark.parametrize("text,fragment", [
    ('{"parameters": {"cabin": {"mass', "not valid JSON"),
    ("", "are empty"),
    ('{"objective": 1.0}', "'parameters' is missing"),
    ('{"parameters": [1, 2]}', "'parameters' is not an object"),
    ("[]", "expected a JSON object, got a JSON list"),
    ('{"parameters": {"cabin": {"mass_interior_kilograms": "heavy"}}}', "cabin.mass_interior_kilograms = 'heavy'"),
])
def test_a_calibration_file_of_the_wrong_shape_is_one_line(tmp_path, monkeypatch, capsys, text, fragment):
    bad = tmp_path / "paper_calibrated.json"
    bad.write_text(text)
    monkeypatch.setattr(parameter_sets, "data_file", lambda name: bad)
    parameter_sets.load_calibration.cache_clear()
    parameter_sets._calibrated_config.cache_clear()
    try:
        _one_line(capsys, ["simulate", "--parameters", "paper-calibrated", "--cycle", "udds", "--repeats", "1"],
                  f"{bad}: ")
        with pytest.raises(ParameterError, match=fragment):
            parameter_sets.read_calibration(bad)
    finally:
        monkeypatch.undo()
        parameter_sets.load_calibration.cache_clear()
        parameter_sets._calibrated_config.cache_clear()
    assert parameter_sets.load_calibration()["parameters"]


def test_gsa_interrupted_is_one_line_and_resumes_to_every_point_once(tmp_path, monkeypatch, capsys):
    def interrupted_at_3(item):
        if item[0] == 3:
            raise KeyboardInterrupt
        return _fake_point(item)

    monkeypatch.setattr(gsa, "_evaluate_point", interrupted_at_3)
    argv = ["gsa", "mc", "--mc-n", "5", "--backend", "serial", "--out-dir", str(tmp_path)]
    assert cli.main(argv) == 130
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "interrupted by SIGINT" in err
    assert _tmp_files(tmp_path / "mc") == []
    monkeypatch.setattr(gsa, "_evaluate_point", _fake_point)
    assert cli.main(argv) == 0
    capsys.readouterr()
    _, samples, results = gsa.load_campaign(tmp_path / "mc")
    assert list(results.index) == list(samples.index) == list(range(5))
    with campaign.CampaignLock(tmp_path / "mc" / "results.csv"):  # a second campaign on the folder
        _one_line(capsys, argv, "another campaign")


# --------------------------------------------------------------------------- more rows
def test_every_name_of_a_campaign_file_takes_one_lock(tmp_path):
    (tmp_path / "real").mkdir()
    (tmp_path / "via").symlink_to(tmp_path / "real")
    with campaign.CampaignLock(tmp_path / "real" / "log.csv") as lock:
        assert lock.file == tmp_path / "real" / "log.csv.lock"
        with pytest.raises(ParameterError, match="another campaign"):
            campaign.CampaignLock(tmp_path / "via" / "log.csv").acquire()
    with campaign.CampaignLock(tmp_path / "via" / "log.csv") as lock:  # free again once released
        assert lock.file == tmp_path / "real" / "log.csv.lock"


def test_a_design_beside_a_removed_map_binds_nothing(tmp_path, monkeypatch):
    monkeypatch.setattr(whr_map, "_run_cells", _fake_cells)
    path = tmp_path / "map.csv"
    whr_map.run_campaign(path, [("S1", -5, "udds", "cold1")], TINY, progress=False)
    path.unlink()  # a fresh start; the design file stays
    df = whr_map.run_campaign(path, [("S1", -5, "udds", "cold1")], TINY.replace(seed=4), progress=False)
    assert list(df["seed"]) == [4] and json.loads(whr_map.design_file(path).read_text())["seed"] == 4
    with pytest.raises(ParameterError, match="seed 4, not 3"):
        whr_map.run_campaign(path, [("S1", -5, "udds", "cold2")], TINY, progress=False)


def test_gsa_results_without_their_design_never_count_as_done(tmp_path, fake_gsa):
    out = tmp_path / "mc"
    gsa.run_campaign("mc", out, size=4, seed=1, inputs=fake_gsa, backend="serial", limit=2)
    (out / "campaign.json").unlink()
    before = (out / "results.csv").read_bytes()
    with pytest.raises(ParameterError, match="results without the campaign.json they belong to"):
        gsa.run_campaign("mc", out, size=4, seed=2, inputs=fake_gsa, backend="serial")
    assert (out / "results.csv").read_bytes() == before


def test_gsa_outputs_of_whole_numbers_are_analysed_as_floats(tmp_path, monkeypatch, fake_gsa):
    """``%.10g`` writes 3.0 as 3: the analysis must not see an integer column (SALib refuses one)."""
    monkeypatch.setattr(gsa, "_evaluate_point", lambda item: {"index": item[0], **dict.fromkeys(gsa.OUTPUTS,
                                                                                                 float(item[0]))})
    out = tmp_path / "morris"
    gsa.run_campaign("morris", out, size=2, seed=1, inputs=fake_gsa, backend="serial")
    _, _, results = gsa.load_campaign(out)
    assert all(dtype.kind == "f" for dtype in results.dtypes)
    assert len(gsa.morris_indices(out)) == len(gsa.SENSITIVITY_OUTPUTS) * len(fake_gsa)


def test_gsa_batches_are_a_few_points_per_worker(tmp_path, monkeypatch, fake_gsa):
    sizes = []

    class Recording(gsa.Executor):
        def map(self, fn, items, **kw):
            items = list(items)
            sizes.append(len(items))
            return [fn(it) for it in items]

    monkeypatch.setattr(gsa, "Executor", Recording)
    n = 5 * gsa.CHUNK
    gsa.run_campaign("mc", tmp_path / "mc", size=n, seed=1, inputs=fake_gsa, backend="processes", workers=2)
    assert sum(sizes) == n and max(sizes) == gsa.CHUNK * 2 < n  # an interruption loses at most one batch
