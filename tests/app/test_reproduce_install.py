"""`evtms reproduce` installs its figures and executed notebooks as every other output: links and modes kept."""
import os
import stat

from evtms.app.reproduce import _install


def test_install_keeps_a_symlink_and_replaces_its_target(tmp_path):
    src = tmp_path / "new.png"
    src.write_bytes(b"\x89PNG new")
    real = tmp_path / "store" / "fig.png"
    real.parent.mkdir()
    real.write_bytes(b"old")
    link = tmp_path / "figures" / "fig.png"
    link.parent.mkdir()
    link.symlink_to(real)
    _install(src, link)
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert real.read_bytes() == b"\x89PNG new"
    assert not [p for p in real.parent.iterdir() if p.name.endswith(".tmp")]


def test_install_keeps_the_replaced_files_mode(tmp_path):
    src = tmp_path / "new.ipynb"
    src.write_bytes(b"{}")
    for mode in (0o600, 0o640):
        dst = tmp_path / f"run_{mode:o}.ipynb"
        dst.write_bytes(b"old")
        dst.chmod(mode)
        _install(src, dst)
        assert stat.S_IMODE(dst.stat().st_mode) == mode
        assert dst.read_bytes() == b"{}"


def test_install_of_a_new_file_uses_the_umask(tmp_path):
    src = tmp_path / "a"
    src.write_bytes(b"x")
    old = os.umask(0o027)
    try:
        _install(src, tmp_path / "sub" / "b")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "sub" / "b").stat().st_mode) == 0o640
