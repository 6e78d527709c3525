"""Command line: JSON summary, time series file, campaigns, and one-line errors with exit status 2."""
import json
import subprocess
import sys

import pytest

from evtms.core import paper, paths

COMMANDS = ("simulate", "sweep", "optimize", "map", "gsa", "calibrate", "paramdoc", "reproduce")


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "evtms", *args], capture_output=True, text=True, cwd=cwd)


def test_simulate_off_json(tmp_path):
    ts = tmp_path / "ts.csv"
    p = run("simulate", "--season", "off", "--json", "--timeseries", str(ts))
    assert p.returncode == 0, p.stderr
    s = json.loads(p.stdout)
    for key in ("range_miles", "range_no_tms_miles", "range_reduction_percent", "distance_meters",
                "duration_seconds", "energy_traction_joules", "energy_tms_joules"):
        assert key in s
    # Paper 327.99 mi counts terminal energy; evtms counts the battery's chemical energy
    # (FASTSim's loss model, -2.6 %) on FASTSim's own Model 3 file (-3.1 %): 8 % band.
    assert s["range_miles"] == pytest.approx(paper.value("range_no_tms_miles"), rel=0.08)
    assert s["duration_seconds"] == 3600
    header = ts.read_text().splitlines()[0].split(",")
    assert header[:2] == ["time_seconds", "speed_meters_per_second"]
    assert [f.name for f in tmp_path.iterdir()] == ["ts.csv"]


BAD = [
    (["--cycle", "nedc"], "--cycle"),
    (["--season", "spring"], "--season"),
    (["--vehicle", "no-such-car"], "--vehicle"),
    (["--t-amb", "abc"], "--t-amb"),
    (["--t-amb", "60"], "[-40, 55]"),
    (["--t-amb", "-41"], "[-40, 55]"),
    (["--occupants", "-1"], "--occupants"),
    (["--occupants", "1.5"], "--occupants"),
    (["--absorptivity", "1.2"], "[0, 1]"),
    (["--transmittance", "-0.1"], "[0, 1]"),
    (["--repeats", "0"], "--repeats"),
    (["--q-whr", "300"], "--q-whr"),
    (["--occupants", "1e308"], "1e+308 is outside the allowed range [0, 5]"),
    (["--timeseries", ""], "--timeseries"),
    (["--repeats", "nan"], "--repeats"),
]


@pytest.mark.parametrize("args,needle", BAD)
def test_bad_input_one_line_exit_2(tmp_path, args, needle):
    ts = tmp_path / "out.csv"
    p = run("simulate", *args, "--timeseries", str(ts), "--json")
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1, p.stderr
    assert needle in lines[0]
    assert "Traceback" not in p.stderr
    assert p.stdout == ""
    assert list(tmp_path.iterdir()) == []  # nothing half-written


def test_missing_timeseries_folder(tmp_path):
    p = run("simulate", "--timeseries", str(tmp_path / "nope" / "x.csv"))
    assert p.returncode == 2 and "--timeseries" in p.stderr


def test_reproduce_unknown_notebook(tmp_path):
    p = run("reproduce", "--only", "99", "--out", str(tmp_path))
    assert p.returncode == 2 and "--only" in p.stderr


def test_sweep_csv_and_errors(tmp_path):
    out = tmp_path / "sweep.csv"
    p = run("sweep", "t-amb", "--values", "30,40", "--season", "summer", "--backend", "serial", "--csv", str(out))
    assert p.returncode == 0, p.stderr
    lines = out.read_text().splitlines()
    assert lines[0].startswith("temp_amb_celsius,range_miles") and len(lines) == 3
    r30, r40 = (float(line.split(",")[1]) for line in lines[1:])
    assert r40 < r30  # hotter summer, shorter range
    for args, needle in ((["t-amb", "--values", "30,99"], "[-40, 55]"),
                         (["occupants", "--values", "1,x"], "--values"),
                         (["speed", "--values", "1"], "invalid choice")):
        p = run("sweep", *args, "--backend", "serial", "--csv", str(tmp_path / "bad.csv"))
        assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and needle in p.stderr
        assert not (tmp_path / "bad.csv").exists()


def test_optimize_small_budget_and_errors(tmp_path):
    hist = tmp_path / "ga.csv"
    p = run("optimize", "--whr", "S2", "--population", "4", "--generations", "1", "--backend", "serial",
            "--json", "--history", str(hist))
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    assert 100 <= r["q_whr_watts"] <= 700
    assert r["pwr_heat_pump_best_watts"] <= r["pwr_heat_pump_s0_watts"] * 1.001
    lines = hist.read_text().splitlines()
    assert lines[0].split(",")[0] == "generation" and [line.split(",")[0] for line in lines[1:]] == ["0", "1"]
    for args, needle in ((["--whr", "S1", "--population", "1"], "--population"),
                         (["--whr", "S1", "--t-amb", "80"], "--t-amb"),
                         (["--whr", "S0"], "--whr")):
        p = run("optimize", *args, "--backend", "serial")
        assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and needle in p.stderr


def _one_line_error(p, needle):
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    assert needle in lines[0], lines[0]
    return lines[0]


@pytest.mark.parametrize("args,needle", [
    (["optimize", "--whr", "S1", "--seed", "-1"], "argument --seed: -1 is outside the allowed range [0, 4294967295]"),
    (["optimize", "--whr", "S1", "--seed", "5e9"], "[0, 4294967295]"),
    (["optimize", "--whr", "S1", "--workers", "300"], "argument --workers: 300 is outside the allowed range [1, 256]"),
    (["optimize", "--whr", "S1", "--workers", "0"], "[1, 256]"),
    (["sweep", "t-amb", "--values", "1", "--workers", "300"], "[1, 256]"),
    (["optimize", "--whr", "S1", "--history", ""], "--history"),
    (["simulate", "--t-amb", "60"], "argument --t-amb: 60 is outside the allowed range [-40, 55] °C"),
    (["sweep", "t-amb", "--values", ""], "--values"),
])
def test_errors_name_the_flag_once(args, needle):
    line = _one_line_error(run(*args), needle)
    flag = needle.split(":")[0].split()[-1] if needle.startswith("argument") else None
    if flag:
        assert line.count(flag) == 1


def test_sweep_accepts_negative_values(tmp_path):
    out = tmp_path / "w.csv"
    p = run("sweep", "t-amb", "--values", "-15,-10", "--season", "winter", "--backend", "serial", "--csv", str(out))
    assert p.returncode == 0, p.stderr
    lines = out.read_text().splitlines()
    # one naming with simulate: summary keys, nested ones joined with a dot
    assert {"pwr_tms_avg_watts.total", "load_cabin_avg_watts.total"} <= set(lines[0].split(","))
    assert [float(line.split(",")[0]) for line in lines[1:]] == [-15.0, -10.0]


def test_optimize_population_two():
    p = run("optimize", "--whr", "S2", "--population", "2", "--generations", "1", "--backend", "serial", "--json")
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["simulations"] >= 1


def test_help_shows_defaults_examples_and_version():
    from evtms import __version__

    bare = run()
    assert bare.returncode == 0 and all(c in bare.stdout for c in COMMANDS)
    assert run("--version").stdout.strip() == f"evtms {__version__}"
    helps = {c: run(c, "--help").stdout for c in COMMANDS}
    for text in helps.values():
        assert "examples:" in text
    assert "(default: neutral)" in helps["simulate"] and "(default: 2)" in helps["simulate"]
    assert "(default: 50)" in helps["optimize"] and "[0, 4294967295] (default: 0)" in helps["optimize"]
    assert "[T_amb+3, 75]" in helps["simulate"] and "T_on-3]" in helps["simulate"]
    assert "SOLAR_DIRECT_WATTS" not in helps["simulate"] and "--solar-direct W/M2" in helps["simulate"]
    flat = {c: " ".join(text.split()) for c, text in helps.items()}  # argparse wraps the help lines
    assert "[2, 100000] (default: 40)" in flat["gsa"] and "(default: 20250513)" in flat["gsa"]
    assert "[1, 1000] (default: 6)" in flat["calibrate"] and "--gsa-dir DIR" in flat["calibrate"]
    for command in ("map", "gsa", "calibrate"):  # campaigns default to the user folder, never the package
        assert str(paths.user_data_dir()) in flat[command], command


def test_gsa_runs_a_small_campaign_and_reports_a_missing_screening(tmp_path):
    out = tmp_path / "gsa"
    p = run("gsa", "mc", "--mc-n", "2", "--seed", "3", "--backend", "serial", "--out-dir", str(out), cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == f"mc: {out / 'mc'}"
    meta = json.loads((out / "mc" / "campaign.json").read_text())
    assert (meta["method"], meta["size"], meta["seed"], meta["status"]) == ("mc", 2, 3, "complete")
    assert (out / "intervals.csv").read_text().startswith("output,")
    p = run("gsa", "sobol", "--out-dir", str(out), "--backend", "serial", cwd=tmp_path)
    line = _one_line_error(p, "sobol: no Morris screening in")
    assert line.startswith("evtms gsa: error: ")
    assert sorted(f.name for f in out.iterdir()) == ["intervals.csv", "mc"]


def test_calibrate_writes_the_record_on_a_tiny_budget(tmp_path):
    out = tmp_path / "calibrated.json"
    p = run("calibrate", "--popsize", "1", "--maxiter", "1", "--subset-maxiter", "0", "--max-inputs", "1",
            "--backend", "serial", "--gsa-dir", str(paths.DATA_DIR / "uncertainty"), "--out", str(out), cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    record = json.loads(out.read_text())
    assert len(record["fitted_inputs"]) == 1 and record["subsets"] == {}
    assert record["optimizer"]["popsize"] == 1 and record["optimizer"]["seed"] == 2025
    assert set(record["residuals_percent"]) == set(record["targets"])
    assert sorted(f.name for f in tmp_path.iterdir()) == ["calibrated.json"]
    line = _one_line_error(run("calibrate", "--gsa-dir", str(tmp_path), "--out", str(tmp_path / "x.json")),
                           "no Morris campaign in")
    assert "evtms gsa morris" in line and not (tmp_path / "x.json").exists()


def test_every_flag_has_help():
    from evtms.app.cli import build_parser

    parser = build_parser()
    subparsers = next(a for a in parser._actions if a.dest == "command").choices
    for name, sub in subparsers.items():
        for action in sub._actions:
            assert action.help, (name, action.option_strings)


def test_flags_and_messages_come_from_the_declarations():
    import dataclasses

    from evtms.app.cli import build_parser
    from evtms.studies.calibration import CalibrationConfig
    from evtms.studies.gsa import GSAConfig
    from evtms.studies.optimize import GAConfig
    from evtms.model.parallel import ParallelConfig
    from evtms.model.scenario import Scenario

    parser = build_parser()
    subparsers = next(a for a in parser._actions if a.dest == "command").choices
    flags = {s for a in subparsers["simulate"]._actions for s in a.option_strings}
    assert set(Scenario.flags().values()) <= flags
    opt = {s for a in subparsers["optimize"]._actions for s in a.option_strings}
    assert set(GAConfig.flags().values()) | set(ParallelConfig.flags().values()) <= opt
    for command, cls in (("gsa", GSAConfig), ("calibrate", CalibrationConfig)):
        got = {s for a in subparsers[command]._actions for s in a.option_strings}
        assert set(cls.flags().values()) | set(ParallelConfig.flags().values()) <= got, command
        for f in dataclasses.fields(cls):
            assert f.metadata["flag"] and f.metadata["help"] and f.metadata["source"], f.name
    for f in dataclasses.fields(Scenario):
        assert f.metadata["flag"] and f.metadata["help"] and f.metadata["source"], f.name
