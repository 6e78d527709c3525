"""Output files (evtms.app.outputs) and the vehicle cache: modes, links, special files, standard output, edits."""
import os
import stat
import subprocess
import sys
import threading

import pytest

from evtms.app import outputs
from evtms.core.parameters import ParameterError
from evtms.model.powertrain import drive_trace

#: A short run with a small time series (61 rows).
PARKED = ["--cycle", "parked", "--duration", "60"]
SHORT = ["simulate", *PARKED]


def _run(*argv, cwd=None, umask=None):
    pre = (lambda: os.umask(umask)) if umask is not None else None
    return subprocess.run([sys.executable, "-m", "evtms", *argv], capture_output=True, text=True, cwd=cwd,
                          preexec_fn=pre)


def _mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


def _write(path, text="a,b\n1,2\n"):
    outputs.write_output(str(path), lambda f: f.write(text))


# --------------------------------------------------------------------------- #
# 4. file modes
# --------------------------------------------------------------------------- #
def test_new_file_gets_the_umask_mode_on_the_cli(tmp_path):
    p = _run(*SHORT, "--timeseries", "ts.csv", cwd=tmp_path, umask=0o027)
    assert p.returncode == 0, p.stderr
    assert _mode(tmp_path / "ts.csv") == 0o640
    assert sorted(f.name for f in tmp_path.iterdir()) == ["ts.csv"]


@pytest.mark.parametrize("umask", [0o022, 0o077, 0o002])
def test_new_file_gets_the_umask_mode(tmp_path, umask):
    old = os.umask(umask)
    try:
        _write(tmp_path / "new.csv")
    finally:
        os.umask(old)
    assert _mode(tmp_path / "new.csv") == 0o666 & ~umask


@pytest.mark.parametrize("mode", [0o644, 0o640, 0o604])
def test_replaced_file_keeps_its_mode(tmp_path, mode):
    target = tmp_path / "ts.csv"
    target.write_text("old\n")
    target.chmod(mode)
    _write(target)
    assert _mode(target) == mode
    assert target.read_text() == "a,b\n1,2\n"


# --------------------------------------------------------------------------- #
# 5. symbolic links, FIFOs, standard output
# --------------------------------------------------------------------------- #
def test_symlink_is_kept_and_its_target_replaced(tmp_path):
    (tmp_path / "real").mkdir()
    target = tmp_path / "real" / "data.csv"
    target.write_text("old\n")
    target.chmod(0o640)
    link = tmp_path / "link.csv"
    link.symlink_to(target)
    p = _run(*SHORT, "--timeseries", str(link), cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert target.read_text().startswith("time_seconds,")
    assert _mode(target) == 0o640
    assert sorted(f.name for f in (tmp_path / "real").iterdir()) == ["data.csv"]


def test_dangling_symlink_creates_its_target(tmp_path):
    link = tmp_path / "link.csv"
    link.symlink_to(tmp_path / "new.csv")
    _write(link)
    assert link.is_symlink() and (tmp_path / "new.csv").read_text() == "a,b\n1,2\n"


def test_fifo_is_written_directly(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got = []
    
    def read():
        with open(fifo) as f:
            got.append(f.read())

    reader = threading.Thread(target=read)
    reader.start()
    _write(fifo)
    reader.join(timeout=30)
    assert got == ["a,b\n1,2\n"]
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert sorted(f.name for f in tmp_path.iterdir()) == ["pipe"]


@pytest.mark.parametrize("path", ["-", "/dev/stdout"])
def test_standard_output(tmp_path, path):
    """The time series goes to standard output, the summary to standard error."""
    p = _run(*SHORT, "--json", "--timeseries", path, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith("time_seconds,speed_meters_per_second,")
    assert len(p.stdout.splitlines()) == 61 + 1
    assert '"range_miles"' in p.stderr
    assert list(tmp_path.iterdir()) == []


def test_sweep_csv_to_standard_output(tmp_path):
    p = _run("sweep", "occupants", "--values", "0,1", *PARKED, "--backend", "serial",
             "--csv", "-", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert p.stdout.splitlines()[0].startswith("occupants,range_miles") and len(p.stdout.splitlines()) == 3


def test_process_pool_workers_keep_default_sigterm(tmp_path):
    """The CLI's SIGTERM handler does not change how a process pool's workers behave: the sweep finishes cleanly."""
    p = _run("sweep", "occupants", "--values", "0,1", *PARKED, "--backend", "processes",
             "--workers", "2", "--csv", "s.csv", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert p.stderr == "" and (tmp_path / "s.csv").read_text().count("\n") == 3


# --------------------------------------------------------------------------- #
# 3. the checks themselves (API)
# --------------------------------------------------------------------------- #
def test_check_output_path_accepts_writable_and_special(tmp_path):
    assert outputs.check_output_path(None, "--csv") is None
    assert outputs.check_output_path("-", "--csv") == "-"
    assert outputs.check_output_path("/dev/null", "--csv") == "/dev/null"
    assert outputs.check_output_path(str(tmp_path / "new.csv"), "--csv") == str(tmp_path / "new.csv")
    assert list(tmp_path.iterdir()) == []  # the probe file is removed


@pytest.mark.parametrize("make,fragment", [
    (lambda d: "", "expected a file path"),
    (lambda d: str(d), "is a folder"),
    (lambda d: str(d) + "/", "names a folder"),
    (lambda d: str(d / "missing" / "x.csv"), "does not exist"),
    (lambda d: str(d / ("y" * 256)), "longer than the 255"),
    (lambda d: "/proc/x.csv", "cannot create files in folder '/proc'"),
])
def test_check_output_path_rejects(tmp_path, make, fragment):
    with pytest.raises(ParameterError, match="^--csv: ") as info:
        outputs.check_output_path(make(tmp_path), "--csv")
    assert fragment in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize("make,fragment", [
    (lambda d: "", "expected a folder path"),
    (lambda d: "-", "is not a folder"),
    (lambda d: str(d / "f.txt"), "is a file"),
    (lambda d: str(d / "f.txt" / "sub"), "is a file, so"),
    (lambda d: "/proc/nope", "cannot create files in folder '/proc'"),
])
def test_check_output_dir_rejects(tmp_path, make, fragment):
    (tmp_path / "f.txt").write_text("x")
    with pytest.raises(ParameterError, match="^--out: ") as info:
        outputs.check_output_dir(make(tmp_path), "--out")
    assert fragment in str(info.value)


def test_check_output_dir_accepts_new_nested_folder(tmp_path):
    assert outputs.check_output_dir(str(tmp_path / "a" / "b"), "--out") == str(tmp_path / "a" / "b")
    assert list(tmp_path.iterdir()) == []


def test_failed_write_leaves_nothing_and_keeps_the_old_file(tmp_path):
    target = tmp_path / "ts.csv"
    target.write_text("old\n")

    def boom(f):
        f.write("half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        outputs.write_output(str(target), boom)
    assert target.read_text() == "old\n"
    assert sorted(f.name for f in tmp_path.iterdir()) == ["ts.csv"]


# --------------------------------------------------------------------------- #
# 13. the vehicle cache follows the file's content
# --------------------------------------------------------------------------- #
def test_edited_vehicle_file_is_simulated_again(tmp_path):
    import fastsim

    path = tmp_path / "car.yaml"
    text = fastsim.Vehicle.from_resource("2022 Tesla Model 3 RWD thrml.yaml").to_yaml()
    path.write_text(text)
    first = drive_trace(str(path), "udds", 1)
    assert drive_trace(str(path), "udds", 1) is first  # unchanged file: cached
    path.write_text(text.replace("drag_coef: 0.23", "drag_coef: 0.46"))
    second = drive_trace(str(path), "udds", 1)
    assert second.pwr_battery_watts.sum() > first.pwr_battery_watts.sum() * 1.05
    path.write_text(text)
    assert drive_trace(str(path), "udds", 1) is first  # same content again: the first result
