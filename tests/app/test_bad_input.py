"""Bad input, one row per failure: command, expected exit status and message fragment.

Every row runs ``python -m evtms`` in a subprocess in an empty folder and
checks the promise of the command line: the expected exit status, exactly
one line on standard error containing the fragment, no traceback, nothing
on standard output, and no file left behind. The signal rows start a run
that writes a large ``--timeseries`` and send SIGTERM / SIGINT once its
temporary file exists.
"""
import re
import signal
import subprocess
import sys
import time

import pytest

VEHICLE = "2022 Tesla Model 3 RWD thrml.yaml"
LONG_NAME = "x" * 300 + ".csv"

#: Vehicle files: FASTSim's Model 3 with one field changed (regex → replacement).
VEHICLE_EDITS = {
    "nan.yaml": (r"drag_coef: 0\.23", "drag_coef: .nan"),
    "cap0.yaml": (r"energy_capacity_joules: .*", "energy_capacity_joules: 0"),
    "capneg.yaml": (r"energy_capacity_joules: .*", "energy_capacity_joules: -5"),
    "motor1k.yaml": (r"pwr_out_max_watts: 239000\.0", "pwr_out_max_watts: 1000"),
    "motor10k.yaml": (r"pwr_out_max_watts: 239000\.0", "pwr_out_max_watts: 10000"),
    "inf_mass.yaml": (r"\nmass_kilograms: 1752\.0", "\nmass_kilograms: .inf"),
}

# (id, argv, exit status, fragment); {inputs} is the folder with the vehicle files, {here} the run folder
ROWS = [
    # 1. vehicle fields checked before FASTSim sees them
    ("vehicle-nan-drag", ["simulate", "--vehicle", "{inputs}/nan.yaml", "--cycle", "udds", "--repeats", "1"], 2,
     "chassis.drag_coef = nan is outside the allowed range [0.05, 2]"),
    ("vehicle-capacity-0", ["simulate", "--vehicle", "{inputs}/cap0.yaml", "--cycle", "udds", "--repeats", "1"], 2,
     "energy_capacity_joules = 0.0 is outside the allowed range"),
    ("vehicle-capacity-negative", ["simulate", "--vehicle", "{inputs}/capneg.yaml", "--cycle", "udds"], 2,
     "energy_capacity_joules = -5.0 is outside the allowed range"),
    ("vehicle-motor-1kW", ["simulate", "--vehicle", "{inputs}/motor1k.yaml", "--cycle", "udds", "--repeats", "1"], 2,
     "pt_type.BEV.em.pwr_out_max_watts = 1000.0 is outside the allowed range"),
    ("vehicle-mass-inf", ["simulate", "--vehicle", "{inputs}/inf_mass.yaml", "--cycle", "udds", "--repeats", "1"], 2,
     "mass_kilograms = inf is outside the allowed range"),
    ("parked-duration-fraction", ["simulate", "--cycle", "parked", "--duration", "100.5"], 2,
     "--duration 100.5: the drive steps in whole seconds"),
    # 2. laps FASTSim cannot complete, and a vehicle that cannot follow the cycle
    ("vehicle-cannot-follow", ["simulate", "--vehicle", "{inputs}/motor10k.yaml", "--cycle", "udds",
                               "--repeats", "1"], 2, "cannot follow --cycle udds"),
    ("repeats-wltc-22", ["simulate", "--repeats", "22"], 2,
     "--repeats 22 is more than vehicle 'model3-sr' can drive on --cycle wltc3b"),
    ("repeats-udds-100", ["simulate", "--cycle", "udds", "--repeats", "100"], 2, "allowed range [1, 49]"),
    ("repeats-hwfet-100", ["simulate", "--cycle", "hwfet", "--repeats", "100", "--season", "winter"], 2,
     "at this ambient's road load (air 1.32 kg/m3, rolling resistance x1.32)"),  # 29 laps at -5 C (34 at 25 C)
    ("repeats-sweep-worker", ["sweep", "t-amb", "--values", "30,40", "--season", "summer", "--cycle", "udds",
                              "--repeats", "100", "--backend", "processes", "--workers", "2"], 2, "--repeats 100"),
    # 3. output paths checked before the run
    ("timeseries-proc", ["simulate", "--timeseries", "/proc/x.csv"], 2, "--timeseries: cannot create files in folder"),
    ("timeseries-folder", ["simulate", "--timeseries", "{here}"], 2, "--timeseries: '{here}' is a folder"),
    ("timeseries-long-name", ["simulate", "--timeseries", LONG_NAME], 2, "--timeseries: a file name of 304 characters"),
    ("timeseries-empty", ["simulate", "--timeseries", ""], 2, "--timeseries: expected a path"),
    ("csv-proc", ["sweep", "t-amb", "--values", "30,40", "--backend", "serial", "--csv", "/proc/x.csv"], 2, "--csv"),
    ("history-folder", ["optimize", "--whr", "S2", "--population", "4", "--generations", "1", "--backend",
                        "serial", "--history", "{here}"], 2, "--history: '{here}' is a folder"),
    ("out-proc", ["reproduce", "--quick", "--only", "00", "--out", "/proc/nope"], 2,
     "--out: cannot create files in folder '/proc'"),
    ("out-file", ["reproduce", "--quick", "--only", "00", "--out", "{inputs}/nan.yaml"], 2, "--out: "),
    ("gsa-out-dir-proc", ["gsa", "mc", "--out-dir", "/proc/nope"], 2,
     "--out-dir: cannot create files in folder '/proc'"),
    ("calibrate-out-folder", ["calibrate", "--out", "{here}"], 2, "--out: '{here}' is a folder"),
    ("paramdoc-out-proc", ["paramdoc", "--out", "/proc/x.md"], 2, "--out: cannot create files in folder '/proc'"),
    # 4. campaign settings checked against their declarations
    ("gsa-morris-1", ["gsa", "morris", "--morris-trajectories", "1"], 2,
     "argument --morris-trajectories: 1 is outside the allowed range [2, 100000]"),
    ("gsa-threshold", ["gsa", "all", "--threshold", "2"], 2,
     "argument --threshold: 2 is outside the allowed range [0, 1]"),
    ("gsa-campaign", ["gsa", "sobol2"], 2, "argument CAMPAIGN: invalid choice"),
    ("gsa-sobol-without-morris", ["gsa", "sobol", "--out-dir", "{inputs}", "--backend", "serial"], 2,
     "sobol: no Morris screening in"),
    ("calibrate-popsize-0", ["calibrate", "--popsize", "0"], 2, "argument --popsize: 0 is outside the allowed range"),
    ("calibrate-no-screening", ["calibrate", "--gsa-dir", "{here}", "--out", "{here}/c.json"], 2,
     "calibration: no Morris campaign in"),
    # 5. thermal sets: unknown, missing, a strategy the car's architecture cannot run, a fit of another car
    ("thermal-set-unknown", ["simulate", "--thermal-set", "nope"], 2,
     "--thermal-set: unknown thermal set 'nope'; allowed: model3-sr"),
    ("thermal-set-missing", ["simulate", "--thermal-set", "{here}/x.toml"], 2, "x.toml: no such file"),
    ("thermal-set-not-toml", ["simulate", "--thermal-set", "{inputs}/nan.yaml"], 2, "unknown thermal set"),
    ("whr-leaf", ["simulate", "--vehicle", "2016 Nissan Leaf 30 kWh thrml.yaml", "--whr", "S2", "--q-whr", "300"], 2,
     "has no heat pump (resistive cabin heat), so there is no motor waste heat to recover; use --whr S0"),
    ("whr-zoe-auto", ["simulate", "--vehicle", "2022_Renault_Zoe_ZE50_R135.yaml", "--whr", "S1", "--t-on", "auto",
                      "--t-off", "auto"], 2, "(thermal set 'zoe-ze50') has no motor-coolant evaporator"),
    ("calibrated-bolt", ["simulate", "--vehicle", "2020 Chevrolet Bolt EV thrml.yaml", "--parameters",
                         "paper-calibrated", "--cycle", "udds", "--repeats", "1"], 2,
     "--parameters paper-calibrated: a fit of the model3-sr thermal set"),
    # 6. an output that fails while it is written: one line, no traceback
    ("timeseries-dev-full", ["simulate", "--cycle", "udds", "--repeats", "1", "--timeseries", "/dev/full"], 2,
     "/dev/full: cannot write the output (No space left on device)"),
]


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    """Folder with the edited vehicle files."""
    import fastsim

    folder = tmp_path_factory.mktemp("inputs")
    text = fastsim.Vehicle.from_resource(VEHICLE).to_yaml()
    for name, (pattern, replacement) in VEHICLE_EDITS.items():
        edited, n = re.subn(pattern, replacement, text, count=1)
        assert n == 1, name
        (folder / name).write_text(edited)
    return folder


def _run(argv, cwd):
    return subprocess.run([sys.executable, "-m", "evtms", *argv], capture_output=True, text=True, cwd=cwd)


@pytest.mark.parametrize("argv,status,fragment", [r[1:] for r in ROWS], ids=[r[0] for r in ROWS])
def test_bad_input(tmp_path, inputs, argv, status, fragment):
    fill = dict(inputs=str(inputs), here=str(tmp_path))
    argv = [a.format(**fill) for a in argv]
    p = _run(argv, tmp_path)
    lines = p.stderr.strip().splitlines()
    assert p.returncode == status, p.stderr[-2000:]
    assert len(lines) == 1, p.stderr[-2000:]
    assert fragment.format(**fill) in lines[0]
    assert lines[0].startswith(f"evtms {argv[0]}: error: ")
    assert "Traceback" not in p.stderr
    assert p.stdout == ""
    assert list(tmp_path.iterdir()) == []  # nothing written, nothing half-written


# --------------------------------------------------------------------------- #
# 6. signals during the write of a large --timeseries
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("sig,status,name", [(signal.SIGTERM, 143, "SIGTERM"), (signal.SIGINT, 130, "SIGINT")],
                         ids=["SIGTERM", "SIGINT"])
def test_signal_during_write_cleans_up(tmp_path, sig, status, name):
    """Signal once the temporary file exists: exit 143/130, one line, no temporary or partial file."""
    # a parked day: 86401 rows, so the CSV write takes long enough to be interrupted
    argv = ["simulate", "--cycle", "parked", "--duration", "86400", "--timeseries", "day.csv"]
    p = subprocess.Popen([sys.executable, "-m", "evtms", *argv], cwd=tmp_path,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        while p.poll() is None and not any(f.name.startswith(".day.csv.") for f in tmp_path.iterdir()):
            time.sleep(0.002)
        assert p.poll() is None, "the run ended before its temporary file was seen"
        p.send_signal(sig)
        out, err = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == status, err[-2000:]
    assert err.strip().splitlines() == [f"evtms simulate: interrupted by {name}; no partial output left behind"]
    assert out == ""
    assert list(tmp_path.iterdir()) == []


def test_file_size_limit_keeps_the_old_output(tmp_path):
    """``ulimit -f``: the time series cannot be written whole; one line, exit 2, the previous file unchanged and no
    temporary file left."""
    import resource

    old = tmp_path / "ts.csv"
    old.write_text("previous\n")

    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (16384, 16384))

    p = subprocess.run([sys.executable, "-m", "evtms", "simulate", "--cycle", "udds", "--repeats", "1",
                        "--timeseries", str(old)], capture_output=True, text=True, cwd=tmp_path, preexec_fn=limit)
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1, p.stderr[-2000:]
    assert "cannot write the output (File too large); the previous file is unchanged" in lines[0]
    assert old.read_text() == "previous\n" and sorted(x.name for x in tmp_path.iterdir()) == ["ts.csv"]


def test_sweep_checks_s1_limits_at_each_swept_ambient(tmp_path):
    """S1 thresholds are checked at the swept ambient, not the season's: T_off = -8 C is valid at -10 C."""
    p = _run(["sweep", "t-amb", "--values", "-10", "--season", "winter", "--whr", "S1", "--t-on", "50", "--t-off",
              "-8", "--cycle", "udds", "--repeats", "1", "--backend", "serial", "--json"], tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    assert '"temp_amb_celsius":-10' in p.stdout.replace(" ", "").replace(".0", "")
