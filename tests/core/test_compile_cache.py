"""The compiled-code cache: keyed by content (one compile per machine), never poisoned, never stale, self-healing.

The subprocess tests compile one small function (a second or two), not the time loop.
"""
import contextlib
import json
import os
import pickle
import shutil
import stat
import subprocess
import sys
import tempfile
import textwrap
from unittest import mock
from pathlib import Path

import pytest

from evtms.app import cli
from evtms.components import humid_air
from evtms.core import jit
from evtms.core.paths import PACKAGE_DIR

FUNCTION = humid_air.pressure_saturation_water_pascals

#: Run in a copy of the package: call one compiled function, report numba's cache statistics.
PROBE = textwrap.dedent("""
    import json, sys
    from evtms.components import humid_air
    from evtms.core import jit
    f = humid_air.pressure_saturation_water_pascals
    value = f(20.0)
    print(json.dumps({"value": value, "hits": sum(f.stats.cache_hits.values()),
                      "misses": sum(f.stats.cache_misses.values()), "path": f.stats.cache_path,
                      "package": str(jit.PACKAGE_DIR)}))
""")


def _copy_package(dest: Path) -> Path:
    """A copy of the package's sources at ``dest`` (what a second clone or environment holds)."""
    shutil.copytree(PACKAGE_DIR, dest / "evtms", ignore=shutil.ignore_patterns("__pycache__"))
    return dest


def _probe(root: Path, env: dict, user=None) -> tuple[dict, str]:
    env = {**{k: v for k, v in os.environ.items() if not k.startswith(("EVTMS_", "NUMBA_"))}, **env,
           "PYTHONPATH": str(root)}
    proc = subprocess.run([*(user or []), sys.executable, "-c", PROBE], cwd=root, env=env, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.splitlines()[-1]), proc.stderr


def _entries(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*") if p.suffix in (".nbi", ".nbc"))


@pytest.fixture
def fresh_cache(tmp_path, monkeypatch):
    """An empty cache folder for this process (the session's cache is left alone)."""
    folder = tmp_path / "cache"
    monkeypatch.setenv("EVTMS_CACHE_DIR", str(folder))
    monkeypatch.setattr(jit, "_CHECKED", set())
    monkeypatch.setattr(jit, "_TEMPORARY", {})
    monkeypatch.setattr(jit, "_WARNED", set())
    monkeypatch.setattr(jit, "_READ_ONLY", set())
    return folder


def test_a_second_copy_of_the_package_loads_the_compiled_code_without_compiling(tmp_path):
    cache = tmp_path / "cache"
    first = _copy_package(tmp_path / "checkout-a")
    second = _copy_package(tmp_path / "elsewhere" / "checkout-b")
    a, _ = _probe(first, {"EVTMS_CACHE_DIR": str(cache)})
    assert (a["hits"], a["misses"]) == (0, 1) and a["package"].startswith(str(first))
    stored = {p: p.read_bytes() for p in _entries(cache)}
    assert stored, "nothing was cached"
    b, _ = _probe(second, {"EVTMS_CACHE_DIR": str(cache)})
    assert (b["hits"], b["misses"]) == (1, 0), "the second copy compiled again"
    assert b["value"] == a["value"] and b["path"] == a["path"]
    assert b["path"] == str(cache / f"numba-{jit.COMPILE_KEY}" / "components")  # no trace of either location
    assert {p: p.read_bytes() for p in _entries(cache)} == stored  # loaded, not rewritten
    assert not [p for p in tmp_path.rglob("*.nb[ic]") if cache not in p.parents]  # nothing next to the sources


def test_the_key_is_the_content_and_an_edited_source_is_a_new_key(tmp_path):
    """Same bytes elsewhere: the same key; one byte changed in any module: a new key (never stale code)."""
    copy = _copy_package(tmp_path / "clone") / "evtms"
    assert jit._source_hash(copy) == jit.SOURCE_HASH
    battery = copy / "components" / "battery.py"
    battery.write_bytes(battery.read_bytes() + b"#")
    assert jit._source_hash(copy) != jit.SOURCE_HASH


def _saved_entry(folder: Path):
    """A fresh cache object of :data:`FUNCTION` with its compiled overload saved below ``folder``."""
    if not FUNCTION.signatures:
        FUNCTION(20.0)
    sig = FUNCTION.signatures[0]
    if FUNCTION.overloads[sig].library._compiled_object is None:
        # loaded from the cache (an earlier process compiled it): compile it afresh to have its object code
        with mock.patch.object(FUNCTION._cache, "load_overload", return_value=None):
            FUNCTION.recompile()
    cache = jit._ContentCache(FUNCTION.py_func)
    cache.save_overload(sig, FUNCTION.overloads[sig])
    return cache, sig


@pytest.mark.parametrize("damage", ["empty", "truncated", "bit-flipped", "not evtms's"])
@pytest.mark.parametrize("kind", [".nbi", ".nbc"])
def test_a_corrupt_entry_is_removed_and_rebuilt_with_one_warning(fresh_cache, capsys, kind, damage):
    cache, sig = _saved_entry(fresh_cache)
    assert cache.load_overload(sig, FUNCTION.targetctx) is not None
    (target,) = [p for p in _entries(fresh_cache) if p.suffix == kind]
    blob = target.read_bytes()
    target.write_bytes({"empty": b"", "truncated": blob[: len(blob) // 2],
                        "bit-flipped": blob[:-7] + bytes([blob[-7] ^ 0x10]) + blob[-6:],
                        "not evtms's": pickle.dumps(("0.68.1", None))}[damage])
    capsys.readouterr()
    fresh = jit._ContentCache(FUNCTION.py_func)
    assert fresh.load_overload(sig, FUNCTION.targetctx) is None  # rebuilt by the caller, no exception
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "corrupt compiled-code cache entry" in err and "Traceback" not in err
    assert not _entries(fresh_cache)  # the entry is gone, not loaded again
    fresh.save_overload(sig, FUNCTION.overloads[sig])
    again = jit._ContentCache(FUNCTION.py_func).load_overload(sig, FUNCTION.targetctx)
    assert again is not None and again.entry_point(20.0) == FUNCTION(20.0)


def _crafted_index(path: Path, marker: Path, *, with_header: bool) -> None:
    """An index file whose unpickling would create ``marker`` (a harmless stand-in for a command)."""

    class Payload:
        def __reduce__(self):
            return (open, (str(marker), "w"))

    payload = pickle.dumps(Payload())
    if with_header:  # a well-formed evtms entry: only the folder's and the file's ownership and mode stop it
        import hashlib
        payload = jit._MAGIC + hashlib.sha256(payload).digest() + payload
    path.write_bytes(payload)


def test_a_crafted_index_in_an_open_folder_is_never_unpickled(fresh_cache, tmp_path, capsys):
    cache, sig = _saved_entry(fresh_cache)
    (index,) = [p for p in _entries(fresh_cache) if p.suffix == ".nbi"]
    marker = tmp_path / "marker"
    # 1. plain pickle (what numba itself writes) in our own folder: refused by the header
    _crafted_index(index, marker, with_header=False)
    assert jit._ContentCache(FUNCTION.py_func).load_overload(sig, FUNCTION.targetctx) is None
    assert not marker.exists()
    # 2. a well-formed file in a folder others can write: the folder is refused before anything is read
    _crafted_index(index, marker, with_header=True)
    folder = index.parent
    folder.chmod(0o777)
    try:
        capsys.readouterr()
        assert jit._ContentCache(FUNCTION.py_func).load_overload(sig, FUNCTION.targetctx) is None
        assert "writable by group or others" in capsys.readouterr().err
        assert not marker.exists() and index.exists()
    finally:
        folder.chmod(0o700)
    # 3. a well-formed file others can write, in our folder: refused
    index.chmod(0o666)
    assert jit._ContentCache(FUNCTION.py_func).load_overload(sig, FUNCTION.targetctx) is None
    assert not marker.exists()


@pytest.mark.skipif(os.getuid() != 0, reason="changing a folder's owner needs root")
def test_a_crafted_index_in_a_foreign_owned_folder_is_never_unpickled(fresh_cache, tmp_path):
    cache, sig = _saved_entry(fresh_cache)
    (index,) = [p for p in _entries(fresh_cache) if p.suffix == ".nbi"]
    marker = tmp_path / "marker"
    _crafted_index(index, marker, with_header=True)
    os.chown(index.parent, 65534, 65534)
    assert jit._ContentCache(FUNCTION.py_func).load_overload(sig, FUNCTION.targetctx) is None
    assert not marker.exists()
    os.chown(index.parent, 0, 0)
    os.chown(index, 65534, 65534)  # our folder, someone else's file
    assert jit._ContentCache(FUNCTION.py_func).load_overload(sig, FUNCTION.targetctx) is None
    assert not marker.exists()


@pytest.mark.parametrize("setup", ["world-writable", "a file", "foreign-owned"])
def test_an_unusable_cache_folder_gives_a_private_temporary_one_with_one_warning(fresh_cache, capsys, setup):
    if setup == "world-writable":
        fresh_cache.mkdir()
        fresh_cache.chmod(0o777)
    elif setup == "a file":
        fresh_cache.write_text("not a folder")
    else:
        if os.getuid() != 0:
            pytest.skip("changing a folder's owner needs root")
        fresh_cache.mkdir(mode=0o700)
        os.chown(fresh_cache, 65534, 65534)
    used = jit.cache_dir()
    assert used != fresh_cache and used.is_dir() and stat.S_IMODE(used.stat().st_mode) == 0o700
    assert jit.cache_dir() == used and jit.numba_cache_dir().parent == used
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(fresh_cache) in err and "private temporary cache" in err
    assert os.environ["EVTMS_CACHE_DIR"] == str(used)  # child processes share it (monkeypatch restores it)
    shutil.rmtree(used)


def test_xdg_cache_home_a_file_never_caches_next_to_the_sources(tmp_path):
    """The stale-code path of old: numba's __pycache__ fallback without the source key. Never taken."""
    root = _copy_package(tmp_path / "checkout")
    not_a_folder = tmp_path / "xdg-is-a-file"
    not_a_folder.write_text("")
    env = {"XDG_CACHE_HOME": str(not_a_folder), "HOME": str(tmp_path / "home")}
    result, err = _probe(root, env)
    assert result["misses"] == 1 and "private temporary cache" in err and err.count("\n") == 1
    assert not list(root.rglob("*.nb[ic]"))
    temporary = Path(result["path"]).parents[1]
    assert not temporary.exists()  # removed at exit


def _run_as_nobody():
    if os.getuid() != 0 or shutil.which("setpriv") is None:
        return None
    user = ["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups"]
    probe = subprocess.run([*user, sys.executable, "-c", "import llvmlite, numba"], capture_output=True, timeout=120)
    if probe.returncode != 0:
        pytest.skip(f"the environment {sys.prefix} is not readable by uid 65534 (a checkout below a private folder)")
    return user


def test_a_read_only_checkout_with_a_read_only_cache_runs_on_a_temporary_cache():
    user = _run_as_nobody()
    if user is None:
        pytest.skip("needs root (to run as another user, for whom the checkout and cache are read-only)")
    if subprocess.run([*user, sys.executable, "-c", "import numba"], capture_output=True).returncode != 0:
        pytest.skip("the interpreter is not usable by another user")
    base = Path(tempfile.mkdtemp(prefix="evtms-read-only-"))  # pytest's folder is private to its user
    try:
        base.chmod(0o755)
        root = _copy_package(base / "checkout")
        cache = base / "cache"  # root's: read-only and foreign for the other user
        cache.mkdir(mode=0o755)
        result, err = _probe(root, {"EVTMS_CACHE_DIR": str(cache), "HOME": str(base)}, user=user)
        assert result["misses"] == 1 and "private temporary cache" in err and "Traceback" not in err
        assert err.count("\n") == 1
        assert not list(root.rglob("*.nb[ic]")) and not list(cache.iterdir())
        assert not Path(result["path"]).parents[1].exists()  # the temporary cache is removed at exit
        version = subprocess.run([*user, sys.executable, "-m", "evtms", "--version"], capture_output=True, text=True,
                                 env={"PYTHONPATH": str(root), "EVTMS_CACHE_DIR": str(cache)}, cwd=base)
        assert version.returncode == 0 and version.stdout.startswith("evtms ") and not version.stderr
    finally:
        shutil.rmtree(base, ignore_errors=True)


def test_a_read_only_warm_cache_is_loaded_not_recompiled():
    user = _run_as_nobody()
    if user is None:
        pytest.skip("needs root (to run as another user, whose own folder can be made read-only)")
    base = Path(tempfile.mkdtemp(prefix="evtms-read-only-"))
    try:
        base.chmod(0o755)
        root = _copy_package(base / "checkout")
        cache = base / "cache"
        cache.mkdir(mode=0o700)
        os.chown(cache, 65534, 65534)
        env = {"EVTMS_CACHE_DIR": str(cache), "HOME": str(base)}
        first, _ = _probe(root, env, user=user)
        assert first["misses"] == 1 and first["path"].startswith(str(cache))
        for p in [cache, *cache.rglob("*")]:
            p.chmod(stat.S_IMODE(p.stat().st_mode) & ~0o222)
        second, err = _probe(root, env, user=user)
        assert (second["hits"], second["misses"]) == (1, 0) and second["path"] == first["path"]
        assert err.count("\n") == 1 and "read-only" in err and "Traceback" not in err
    finally:
        for p in [base, *base.rglob("*")]:
            with contextlib.suppress(OSError):
                p.chmod(0o755 if p.is_dir() else 0o644)
        shutil.rmtree(base, ignore_errors=True)


def test_reproduce_keeps_kernel_files_out_of_the_notebook_folder_and_leaves_no_temporary_folder(tmp_path,
                                                                                                  monkeypatch):
    """Kernel sockets go to the notebook's temporary folder, not notebooks/ (read-only in a read-only checkout);
    that folder is removed afterwards.  The notebook lists its working folder while the kernel runs."""
    import nbformat

    from evtms.app.reproduce import run_notebook

    notebooks, out, tmp = tmp_path / "notebooks", tmp_path / "out", tmp_path / "tmp"
    for folder in (notebooks, tmp):
        folder.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"display_name": "Python 3", "language": "python", "name": "python3"}
    params = nbformat.v4.new_code_cell("quick = False\nfigures_dir = None", id="params")
    params.metadata["tags"] = ["parameters"]
    nb.cells = [params, nbformat.v4.new_code_cell("import os\nprint(sorted(os.listdir('.')))", id="c0")]
    nbformat.write(nb, notebooks / "97_listing.ipynb")
    target = run_notebook(notebooks / "97_listing.ipynb", out, quick=True, progress=False)
    executed = nbformat.read(target, as_version=4)
    listing = "".join(o.get("text", "") for c in executed.cells for o in c.get("outputs", []))
    assert listing.strip() == "['97_listing.ipynb']"  # no kernel-ipc-* sockets beside the notebook
    assert [p.name for p in notebooks.iterdir()] == ["97_listing.ipynb"]
    assert not list(tmp.iterdir())  # the working folder (and its sockets) is gone


def test_cache_command_reports_and_prunes(fresh_cache, capsys):
    current = fresh_cache / f"numba-{jit.COMPILE_KEY}" / "model"
    old = fresh_cache / "numba-0123456789abcdef" / "model"
    for folder in (current, old, fresh_cache / "traces"):
        folder.mkdir(parents=True)
    (current / "x.nbi").write_bytes(b"1" * 1000)
    (old / "x.nbi").write_bytes(b"2" * 3000)
    (fresh_cache / "traces" / "t.npz").write_bytes(b"3" * 500)
    (fresh_cache / "table.npz").write_bytes(b"4" * 200)
    assert cli.main(["cache", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["location"] == str(fresh_cache)
    assert {c["key"]: (c["bytes"], c["current"]) for c in info["compiled"]} == {
        jit.COMPILE_KEY: (1000, True), "0123456789abcdef": (3000, False)}
    assert info["traces"] == {"bytes": 500, "files": 1} and info["tables"] == {"bytes": 200, "files": 1}
    assert cli.main(["cache"]) == 0
    assert "current sources" in capsys.readouterr().out
    assert cli.main(["cache", "--all"]) == 2
    assert capsys.readouterr().err.count("\n") == 1
    assert cli.main(["cache", "--clear"]) == 0
    assert "removed 2 entries" in capsys.readouterr().out
    assert sorted(p.name for p in fresh_cache.iterdir()) == [f"numba-{jit.COMPILE_KEY}", "table.npz"]
    assert cli.main(["cache", "--clear", "--all"]) == 0
    assert not list(fresh_cache.iterdir())


#: Report whether numba's runtime was set up from the cached library, then compile and run a function that
#: allocates, counts references and returns an array (numba's runtime at work).
RUNTIME_PROBE = textwrap.dedent("""
    import json, sys
    import numpy as np
    from evtms.components import humid_air
    from evtms.core import jit
    stored = (jit.numba_cache_dir() / "runtime-nrt.bin").exists()
    value = humid_air.pressure_saturation_water_pascals(20.0)
    from numba.core.runtime import rtsys

    @jit.njit(cache=False)
    def grow(n):
        a = np.zeros(n)
        for i in range(n):
            a[i] = i * 0.5
        return a, [a[i] for i in range(n)][-1]

    a, last = grow(5)
    print(json.dumps({"stored_before": stored, "value": value, "initialized": rtsys._init,
                      "grow": a.tolist(), "last": last, "runtime": rtsys.library.name}))
""")


def test_numbas_runtime_library_is_compiled_once_then_loaded_from_the_cache(tmp_path):
    env = {**{k: v for k, v in os.environ.items() if not k.startswith(("EVTMS_", "NUMBA_"))},
           "EVTMS_CACHE_DIR": str(tmp_path / "cache")}

    def run() -> dict:
        proc = subprocess.run([sys.executable, "-c", RUNTIME_PROBE], env=env, capture_output=True, text=True,
                              timeout=300)
        assert proc.returncode == 0 and "warning" not in proc.stderr, proc.stderr
        return json.loads(proc.stdout.splitlines()[-1])

    first, second = run(), run()
    assert not first["stored_before"] and second["stored_before"]  # compiled and kept by the first process
    for r in (first, second):
        assert r["initialized"] and r["grow"] == [0.0, 0.5, 1.0, 1.5, 2.0] and r["last"] == 2.0
    assert first["value"] == second["value"] == humid_air.pressure_saturation_water_pascals(20.0)
    stored = tmp_path / "cache" / f"numba-{jit.COMPILE_KEY}" / "runtime-nrt.bin"
    stored.write_bytes(b"damaged")  # an unreadable entry: rebuilt, the process unaffected
    third = run()
    assert third["stored_before"] and third["grow"] == first["grow"] and stored.read_bytes().startswith(b"evtms")
