"""The one compilation setting of the model's compiled functions, and evtms's on-disk cache folder.

Every function of the time loop is compiled with numba in nopython mode
and cached on disk: the first process compiles (about 20-30 s for the
whole loop on a quiet machine), later processes load the machine code
from the cache.  The compiled functions are the model; they are callable
from Python and from tests.

**One compile per machine.**  numba keys a cached function by its own
source file only, not by the functions it calls from other modules, and
it files the cache under a hash of the source file's folder, so every
checkout or virtual environment would compile again.  evtms therefore
gives its functions a cache of its own (:class:`_ContentCache`):

* the folder is ``<cache_dir()>/numba-<COMPILE_KEY>/<layer>/``, where
  :data:`COMPILE_KEY` hashes every evtms source file (by its path inside the
  package and its bytes), the numba, llvmlite, NumPy and Python versions and
  the CPU; nothing of the checkout's location enters it, so every checkout
  and environment with the same sources and versions shares one compiled
  copy, and an edit anywhere in the package compiles afresh;
* every index (``.nbi``) and data (``.nbc``) file starts with a header and
  the SHA-256 of its content; a file is unpickled only when it is owned by
  the user, not writable by group or others, and its digest matches.  An
  empty, truncated or bit-flipped file is removed and the function is
  compiled and stored again, with one warning line on standard error;
* writes are flushed, fsynced and renamed into place;
* a cached function loads with numba's runtime (NRT) only: numba's typing and lowering
  registries, whose first loading takes about 0.4 s, are loaded before numba compiles
  (numba itself loads them before every cache lookup).

**The cache folder** (:func:`cache_dir`) is ``$EVTMS_CACHE_DIR``, else
``$XDG_CACHE_HOME/evtms`` (absolute values only, the XDG rule) or
``~/.cache/evtms`` (the password database's home when ``$HOME`` is empty
or relative).  It is used only when it is a folder owned by the user that
neither group nor others can write (nor replace: its parents are not
writable by others unless sticky) and that the user can write.  A read-only
folder that holds the current compiled code is used read-only (one warning
line; nothing new is stored).  Otherwise (someone else's or a shared
folder, ``XDG_CACHE_HOME`` naming a file, a read-only folder without the
current compiled code) the process uses a private temporary cache folder,
removed when it exits and handed to its child processes
(``EVTMS_CACHE_DIR``), and prints one warning line naming the reason.
numba never writes next to the sources (``__pycache__``).

:func:`cache_info` and :func:`clear_cache` are ``evtms cache --info`` and
``evtms cache --clear``.
"""
from __future__ import annotations

import ast
import atexit
import contextlib
import functools
import errno
import hashlib
import json
import os
import pathlib
import pickle
import shutil
import stat
import sys
import tempfile

from evtms.core.imports import numba_probes_skipped
from evtms.core.limits import GIBIBYTE, ensure_address_space
from evtms.core.paths import PACKAGE_DIR, xdg_dir

with numba_probes_skipped():  # the command line's processes: numba's SciPy version check is skipped
    import llvmlite
    import llvmlite.binding
    import numba
    import numba.core.caching
    import numba.core.datamodel.models
    import numba.core.imputils
    import numba.core.typing.templates
    import numba.extending
    import numpy
    from numba.core import cgutils, types
    from numba.core.compiler_lock import global_compiler_lock
    from numba.core.runtime import _nrt_python, nrtdynmod, rtsys

__all__ = ["njit", "compiled_overload", "cache_dir", "configured_cache_dir", "SOURCE_HASH", "COMPILE_KEY",
           "import_closure", "closure_hash", "borrowed", "by_reference", "store_row", "Reference", "referenced_type",
           "UNCOUNTED",
           "numba_cache_dir", "cache_info", "clear_cache"]

#: Variable naming the cache folder (also set for child processes when a private temporary one is in use).
CACHE_DIR_ENV = "EVTMS_CACHE_DIR"


def _warn(message: str) -> None:
    """One warning line on standard error (never a traceback, once per message and process)."""
    if message in _WARNED:
        return
    _WARNED.add(message)
    print(f"evtms: warning: {message}", file=sys.stderr, flush=True)


_WARNED: set[str] = set()


# --------------------------------------------------------------------------------------------- cache folder
def configured_cache_dir() -> pathlib.Path:
    """The cache folder as configured (``$EVTMS_CACHE_DIR``, ``$XDG_CACHE_HOME/evtms``, ``~/.cache/evtms``).

    Not checked and not created; :func:`cache_dir` is the folder evtms actually uses.
    """
    d = os.environ.get(CACHE_DIR_ENV)
    if d:
        return pathlib.Path(os.path.abspath(d))
    return pathlib.Path(xdg_dir("XDG_CACHE_HOME", ".cache")) / "evtms"


def _unsafe_reason(path: pathlib.Path, writable: bool = True) -> str | None:
    """Why ``path`` (an existing folder) must not hold machine code evtms loads (and, if ``writable``, stores),
    or ``None`` if it may."""
    uid = os.getuid()
    st = os.lstat(path)
    if stat.S_ISLNK(st.st_mode):
        st = os.stat(path)
    if not stat.S_ISDIR(st.st_mode):
        return "not a folder"
    if st.st_uid != uid:
        return f"owned by uid {st.st_uid}, not by this user (uid {uid})"
    if st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        return f"writable by group or others (mode {stat.S_IMODE(st.st_mode):03o})"
    for parent in path.resolve().parents:  # a parent others may write could have the folder replaced
        pst = os.stat(parent)
        if pst.st_uid not in (uid, 0) or (pst.st_mode & (stat.S_IWGRP | stat.S_IWOTH)
                                          and not pst.st_mode & stat.S_ISVTX):
            return f"inside {parent}, which others can write"
    if writable and not os.access(path, os.W_OK | os.X_OK):
        return _NOT_WRITABLE
    return None


_NOT_WRITABLE = "not writable"


def _checked(path: pathlib.Path) -> str | None:
    """Create ``path`` (mode 700) if needed; ``None`` if evtms may use it, else the reason it may not."""
    try:
        if not path.exists():
            path.mkdir(mode=0o700, parents=True, exist_ok=True)
        reason = _unsafe_reason(path)
        if reason is None:
            tempfile.TemporaryFile(dir=path).close()  # writable in fact (a read-only mount passes os.access as root)
        return reason
    except PermissionError:
        return _NOT_WRITABLE
    except OSError as exc:
        return _NOT_WRITABLE if exc.errno == errno.EROFS else (exc.strerror or str(exc))


_TEMPORARY: dict[str, pathlib.Path] = {}


def _private_temporary(configured: pathlib.Path, reason: str) -> pathlib.Path:
    key = str(configured)
    if key not in _TEMPORARY:
        tmp = pathlib.Path(tempfile.mkdtemp(prefix="evtms-cache-"))
        atexit.register(shutil.rmtree, tmp, ignore_errors=True)
        _TEMPORARY[key] = tmp
        os.environ[CACHE_DIR_ENV] = str(tmp)  # child processes (notebook kernels, workers) share it
        _warn(f"cache folder {configured} is {reason}; using a private temporary cache {tmp} (compiled code is "
              "not kept after this run)")
    return _TEMPORARY[key]


def cache_dir() -> pathlib.Path:
    """Folder of evtms's on-disk caches (compiled code, drive traces, refrigerant tables), checked.

    The configured folder (:func:`configured_cache_dir`, created with mode 700) when it is safe and
    writable, else a private temporary folder (see the module docstring).
    """
    configured = configured_cache_dir()
    key = str(configured)
    if key in _TEMPORARY:
        return _TEMPORARY[key]
    if key in _CHECKED and configured.is_dir():
        return configured
    reason = _checked(configured)
    if reason == _NOT_WRITABLE and (configured / f"numba-{COMPILE_KEY}").is_dir() \
            and _unsafe_reason(configured, writable=False) is None:
        # a read-only warm cache: load its compiled code rather than compile everything again
        _warn(f"cache folder {configured} is read-only; its compiled code is loaded, nothing new is stored")
        _READ_ONLY.add(key)
        reason = None
    if reason is not None:
        return _private_temporary(configured, reason)
    _CHECKED.add(key)
    return configured


_CHECKED: set[str] = set()
#: Configured folders used read-only (safe, warm, not writable).
_READ_ONLY: set[str] = set()


# --------------------------------------------------------------------------------------------- keys
def _source_hash(root: pathlib.Path = PACKAGE_DIR) -> str:
    """Hash of the numba version and every ``*.py`` file below ``root`` (its path inside ``root`` and its bytes)."""
    h = hashlib.sha256(numba.__version__.encode())
    for p in sorted(root.rglob("*.py")):
        h.update(p.relative_to(root).as_posix().encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


#: Hash of evtms's source files (and the numba version): part of the key of every on-disk cache.
SOURCE_HASH = _source_hash()


def _module_file(module: str) -> pathlib.Path | None:
    rel = pathlib.Path(*module.split(".")[1:])
    for path in (PACKAGE_DIR / rel).with_suffix(".py"), PACKAGE_DIR / rel / "__init__.py":
        if path.is_file():
            return path
    return None


def _imported_names(tree: ast.AST) -> list[str]:
    """Every evtms module name a module's syntax tree imports: ``import``, ``from ... import`` (the module
    and each imported name, which may be a module of a package) and :func:`evtms.core.imports.lazy_module`
    of a string literal."""
    names = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "evtms":
            names.append(node.module)
            names.extend(f"{node.module}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            names.extend(a.name for a in node.names if a.name.split(".")[0] == "evtms")
        elif _lazy_module_literal(node).split(".")[0] == "evtms":
            names.append(_lazy_module_literal(node))
    return names


def _lazy_module_literal(node: ast.AST) -> str:
    """The module name of a ``lazy_module("...")`` call with a string literal, else ``""``."""
    if not (isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant)):
        return ""
    func = node.func.id if isinstance(node.func, ast.Name) else getattr(node.func, "attr", None)
    value = node.args[0].value
    return value if func == "lazy_module" and isinstance(value, str) else ""


def _parsed_closure(module: str) -> list[str]:
    seen: set[str] = set()
    todo = [module]
    while todo:
        name = todo.pop()
        if name in seen or _module_file(name) is None:
            continue
        seen.add(name)
        parts = name.split(".")
        todo.extend(".".join(parts[:k]) for k in range(1, len(parts)))  # the packages run their __init__
        todo.extend(_imported_names(ast.parse(_module_file(name).read_bytes())))
    return sorted(seen)


def _closures_file() -> pathlib.Path:
    """Where :func:`import_closure` keeps the closures of the current sources (``closures/<sources hash>.json``)."""
    hashed = SOURCE_HASH if PACKAGE_DIR == _HASHED_DIR else _source_hash(PACKAGE_DIR)
    return cache_dir() / "closures" / f"{hashed}.json"


_HASHED_DIR = PACKAGE_DIR


def import_closure(module: str) -> list[str]:
    """``module`` and every evtms module it reaches through its evtms imports (transitively, with the
    packages they sit in), sorted: the sources whose code can enter what ``module`` computes.

    Parsing the sources takes about 0.1 s, so the closures are kept in the cache folder under
    the hash of every evtms source file (:data:`SOURCE_HASH`): an edit anywhere finds them again
    from the sources, and an unreadable or unwritable file only costs the parse.
    """
    file = _closures_file()
    known: dict = {}
    with contextlib.suppress(OSError, ValueError, _CorruptEntry):
        loaded = json.loads(_read_verified(str(file)))
        known = loaded if isinstance(loaded, dict) else {}
    closure = known.get(module)
    if isinstance(closure, list) and all(isinstance(n, str) and _module_file(n) for n in closure):
        return list(closure)
    closure = _parsed_closure(module)
    with contextlib.suppress(OSError):
        file.parent.mkdir(mode=0o700, exist_ok=True)
        _write_verified(str(file), json.dumps({**known, module: closure}, sort_keys=True).encode())
    return closure


@functools.lru_cache(maxsize=None)
def closure_hash(module: str) -> str:
    """Hash of the source files of :func:`import_closure` ``(module)`` (paths inside the package and bytes):
    the key of a cache of what ``module`` computes, which an edit elsewhere in the package leaves valid."""
    h = hashlib.sha256()
    for name in import_closure(module):
        path = _module_file(name)
        h.update(path.relative_to(PACKAGE_DIR).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def _cpu() -> str:
    name = numba.config.CPU_NAME or llvmlite.binding.get_host_cpu_name()
    features = numba.config.CPU_FEATURES or llvmlite.binding.get_host_cpu_features().flatten()
    return f"{name}|{features}"


def _compile_key() -> str:
    parts = [SOURCE_HASH, f"numba {numba.__version__}", f"llvmlite {llvmlite.__version__}",
             f"numpy {numpy.__version__}", f"{sys.implementation.cache_tag}{getattr(sys, 'abiflags', '')}",
             sys.version, _cpu()]
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:16]


#: Key of the compiled code: evtms's sources, numba/llvmlite/NumPy/Python versions and the CPU; not the path.
COMPILE_KEY = _compile_key()


def numba_cache_dir() -> pathlib.Path:
    """Folder of the compiled code of the current sources and versions (``<cache_dir()>/numba-<COMPILE_KEY>``)."""
    return cache_dir() / f"numba-{COMPILE_KEY}"


# --------------------------------------------------------------------------------------------- numba cache
#: Address space (``ulimit -v``) compiling the model needs: a cold ``evtms simulate --season winter`` peaked at
#: 1.14 GiB (``VmPeak``) and LLVM aborted it ("Allocation failed") at a limit of 0.95 GiB; a warm one peaks at 0.5 GiB.
COMPILE_ADDRESS_SPACE_BYTES = int(1.2 * GIBIBYTE)

_MAGIC = b"evtms-numba-cache-1\n"


class _CorruptEntry(Exception):
    """A cache file that must not be unpickled (wrong header or digest, foreign owner, open mode)."""


def _read_verified(path: str) -> bytes:
    """The payload of a cache file written by :func:`_write_verified`; raises ``_CorruptEntry`` when it is not one."""
    with open(path, "rb") as f:
        st = os.fstat(f.fileno())
        if st.st_uid != os.getuid() or st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
            raise _CorruptEntry(f"{path}: not owned by this user or writable by others")
        blob = f.read()
    head = len(_MAGIC) + 32
    if len(blob) < head or not blob.startswith(_MAGIC):
        raise _CorruptEntry(f"{path}: empty, truncated or not written by evtms")
    payload = blob[head:]
    if hashlib.sha256(payload).digest() != blob[len(_MAGIC):head]:
        raise _CorruptEntry(f"{path}: checksum mismatch")
    return payload


def _write_verified(path: str, payload: bytes) -> None:
    """Write header, digest and payload to a temporary file, fsync it and rename it to ``path``."""
    fd, tmp = tempfile.mkstemp(dir=os.path.dirname(path), prefix=os.path.basename(path) + ".", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(_MAGIC + hashlib.sha256(payload).digest() + payload)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


class _CheckedIndexDataCacheFile(numba.core.caching.IndexDataCacheFile):
    """numba's index/data files with a verified header: nothing is unpickled unless its digest matches."""

    def _load_index(self):
        try:
            payload = _read_verified(self._index_path)
        except FileNotFoundError:
            return {}
        version, stamp, overloads = pickle.loads(payload)
        if version != self._version or stamp != self._source_stamp:
            return {}
        return overloads

    def _save_index(self, overloads):
        _write_verified(self._index_path, self._dump((self._version, self._source_stamp, overloads)))

    def _load_data(self, name):
        return pickle.loads(_read_verified(self._data_path(name)))

    def _save_data(self, name, data):
        _write_verified(self._data_path(name), self._dump(data))

    def remove_all(self) -> None:
        """Remove the index and every data file of this function (a corrupt entry)."""
        folder = pathlib.Path(self._cache_path)
        stem = self._index_name[:-len(".nbi")]
        for p in [folder / self._index_name, *folder.glob(f"{stem}.*.nbc")]:
            with contextlib.suppress(OSError):
                p.unlink()


class _ContentLocator(numba.core.caching._SourceFileBackedLocatorMixin, numba.core.caching._CacheLocator):
    """Files an evtms function under ``numba-<COMPILE_KEY>/<folder of its module inside the package>``."""

    def __init__(self, py_func, py_file):
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        rel = pathlib.Path(os.path.abspath(py_file)).relative_to(PACKAGE_DIR).parent
        self._cache_path = str(numba_cache_dir().joinpath(*rel.parts) if rel.parts else numba_cache_dir())

    def ensure_cache_path(self):
        path = pathlib.Path(self._cache_path)
        path.mkdir(mode=0o700, parents=True, exist_ok=True)
        reason = _unsafe_reason(path)
        if reason is not None:
            raise PermissionError(f"compiled-code folder {path} is {reason}")

    def get_cache_path(self):
        return self._cache_path

    @classmethod
    def from_function(cls, py_func, py_file):
        try:
            pathlib.Path(os.path.abspath(py_file)).relative_to(PACKAGE_DIR)
        except ValueError:
            return None  # not an evtms function: numba's own error names it
        return cls(py_func, py_file)


class _ContentImpl(numba.core.caching.CompileResultCacheImpl):
    _locator_classes = [_ContentLocator]


class _ContentCache(numba.core.caching.FunctionCache):
    """numba's per-function cache, filed by content (:class:`_ContentLocator`), with verified files.

    A corrupt entry is removed and rebuilt with one warning line; a folder that cannot be
    written costs the save (the code is compiled again next time), never the run.
    """

    _impl_class = _ContentImpl

    def __init__(self, py_func):
        super().__init__(py_func)
        self._cache_file = _CheckedIndexDataCacheFile(cache_path=self._cache_path,
                                                      filename_base=self._impl.filename_base,
                                                      source_stamp=self._impl.locator.get_source_stamp())

    def _check_folder(self) -> bool:
        try:
            self._impl.locator.ensure_cache_path()
            return True
        except OSError as exc:
            _warn(f"compiled code not cached: {exc}")
            return False

    def load_overload(self, sig, target_context):
        # numba compiles after a miss, and LLVM aborts the process when it runs out of address space (so does
        # OpenBLAS, with SIGINT, when the first dispatch imports SciPy): check before either, once the index
        # shows a miss is certain, else after the lookup
        if not os.path.exists(self._cache_file._index_path):
            self._check_address_space()
        overload = self._load_checked(sig, target_context)
        if overload is None:
            self._check_address_space()
            _ready_to_compile(target_context)
        return overload

    def _check_address_space(self) -> None:
        ensure_address_space(COMPILE_ADDRESS_SPACE_BYTES, f"compiling {self._py_func.__qualname__}",
                             " (once compiled, later runs load the code from the cache and need less)")

    def _load_checked(self, sig, target_context):
        _initialize_runtime(target_context)  # the runtime (NRT) cached code links against; numba's registries wait
        if not self._enabled or not os.path.isdir(self._cache_path):
            return None
        try:
            reason = _unsafe_reason(pathlib.Path(self._cache_path), writable=False)
            if reason is not None:
                _warn(f"compiled code not loaded: folder {self._cache_path} is {reason}")
                return None
            with numba_probes_skipped():  # the code's environments import their modules (numba.np.arraymath)
                return self._load_overload(sig, target_context)
        except FileNotFoundError:
            return None
        except Exception as exc:  # noqa: BLE001 - any unreadable entry is rebuilt, never a traceback
            self._cache_file.remove_all()
            _warn(f"corrupt compiled-code cache entry for {self._py_func.__qualname__} removed and rebuilt "
                  f"({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''})")
            return None

    def save_overload(self, sig, data):
        if str(configured_cache_dir()) in _READ_ONLY:
            return  # said once, by cache_dir()
        if not self._enabled or not self._impl.check_cachable(data) or not self._check_folder():
            return
        try:
            self._cache_file.save(self._index_key(sig, data.codegen), self._impl.reduce(data))
        except _CorruptEntry:  # the index went bad: start it afresh
            self._cache_file.remove_all()
            with contextlib.suppress(OSError):
                self._cache_file.save(self._index_key(sig, data.codegen), self._impl.reduce(data))
        except OSError as exc:  # a full disk or a folder turned read-only: no half-written entry is left
            _warn(f"compiled code not cached: {exc.strerror or exc}")


class _DeferredCache:
    """A dispatcher's :class:`_ContentCache`, made when the dispatcher first uses it.

    Making one (its folder, the source stamp) costs about 0.4 ms per function at import, and a process whose
    calls load their code from the cache uses the caches of those called from Python only (their callees'
    code comes with theirs): two of the model's hundred in ``evtms simulate``.
    """

    __slots__ = ("_py_func", "_made")

    def __init__(self, py_func):
        self._py_func = py_func
        self._made = None

    def _cache(self) -> _ContentCache:
        if self._made is None:
            self._made = _ContentCache(self._py_func)
        return self._made

    def __getattr__(self, name):
        return getattr(self._cache(), name)

    def __setattr__(self, name, value):  # e.g. a test patching load_overload: on the cache itself
        if name in _DeferredCache.__slots__:
            object.__setattr__(self, name, value)
        else:
            setattr(self._cache(), name, value)

    def __delattr__(self, name):
        delattr(self._cache(), name)


def _initialize_runtime(target_context) -> None:
    """numba's runtime (NRT), as ``rtsys.initialize`` sets it up, with its compiled library from the cache.

    ``rtsys.initialize`` compiles the runtime's LLVM functions in every process (about 0.05 s of a 1.2 s
    ``evtms simulate``); here the library is compiled once per cache folder (:func:`numba_cache_dir`: numba,
    llvmlite, the CPU) with object caching, kept as ``runtime-nrt.bin`` (verified like every entry) and loaded
    as numba loads a cached function's library.  The C helpers are registered with LLVM as numba registers them.
    With numba's ``NRT_STATS`` on, or if anything here fails, numba's own ``rtsys.initialize`` runs.
    """
    if rtsys._init:
        return
    with global_compiler_lock:
        if rtsys._init:
            return
        if numba.config.NRT_STATS:
            rtsys.initialize(target_context)
            return
        try:
            library = _runtime_library(target_context)
        except Exception:  # noqa: BLE001 - numba's own way, which compiles it
            rtsys.initialize(target_context)
            return
        rtsys._library = library
        rtsys._init = True


def _runtime_library(target_context):
    for py_name, address in _nrt_python.c_helpers.items():  # what rtsys.initialize registers
        llvmlite.binding.add_symbol(py_name if py_name.startswith("_") else "NRT_" + py_name, address)
    path = numba_cache_dir() / "runtime-nrt.bin"
    with contextlib.suppress(FileNotFoundError):
        try:
            return target_context.codegen().unserialize_library(pickle.loads(_read_verified(str(path))))
        except FileNotFoundError:
            raise
        except Exception:  # noqa: BLE001 - an unreadable entry is rebuilt
            with contextlib.suppress(OSError):
                path.unlink()
    ir_module, library = nrtdynmod.create_nrt_module(target_context)
    library.add_ir_module(ir_module)
    library.enable_object_caching()
    library.finalize()
    if str(configured_cache_dir()) not in _READ_ONLY:
        try:
            path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
            _write_verified(str(path), pickle.dumps(library.serialize_using_object_code()))
        except Exception:  # noqa: BLE001 - not kept: the next process compiles it again
            pass
    return library


def _ready_to_compile(target_context) -> None:
    """Load numba's typing and lowering registries before it compiles (what numba does before every cache
    lookup; a cached function does not need them).  The first call imports numba's implementations (about
    0.4 s), and in the command line's processes none of :data:`evtms.core.imports.NUMBA_PROBES`."""
    with numba_probes_skipped():
        target_context.refresh()


# --------------------------------------------------------------------------------------------- decorators
#: The compilation setting of every compiled function (caching is evtms's own, :class:`_ContentCache`):
#: NumPy's error model, a float division by zero gives inf or NaN (IEEE 754) instead of raising, so divisions
#: carry no zero check and no exception path (the model divides only by quantities it keeps non-zero, and
#: its results are the same either way: tests/model/test_regression.py).  Of LLVM's fast-math flags only the
#: three that keep NaN and infinity semantics and the order of sums: ``contract`` (a multiply and an add may
#: become one fused multiply-add, rounded once), ``arcp`` (``x / y`` may become ``x * (1 / y)``) and ``nsz`` (the
#: sign of a zero may be ignored).  They change results by round-off only (the regressions hold to 1e-9) and
#: made the loop 4-5 % faster (the fastest of four alternating runs, winter and summer).  ``nnan``, ``ninf``,
#: ``reassoc`` and ``afn`` stay off: the model relies on NaN and infinity, and sums in step order.
_OPTIONS: dict = {"error_model": "numpy", "fastmath": {"contract", "arcp", "nsz"}}


def njit(fn=None, *, reference_counts: bool = True, **kw):
    """``numba.njit`` with evtms's content-keyed on-disk cache (decorator, with or without arguments).

    ``reference_counts=False`` compiles the function without numba's runtime: it counts no references to
    the arrays it receives (they are borrowed from its caller for the call).  It may not allocate an array
    (numba refuses to compile that) and must not return one (it would return it uncounted:
    :data:`UNCOUNTED` lists these functions, and a test checks every compiled signature's return type).
    For the small functions of the time loop that are called, not inlined, once or more per step: each
    call otherwise increments and decrements the owner of every array among its arguments (the
    refrigerant and battery tables).
    """
    cache = kw.pop("cache", True)
    opts = {**_OPTIONS, **kw}
    if not reference_counts:
        opts["_nrt"] = False

    def decorate(f):
        dispatcher = numba.njit(**opts)(f)
        if cache:
            dispatcher._cache = _DeferredCache(dispatcher.py_func)  # what Dispatcher.enable_caching does
        if not reference_counts:
            UNCOUNTED.append(dispatcher)
        return dispatcher

    return decorate if fn is None else decorate(fn)


#: The functions compiled with ``njit(reference_counts=False)``, in the order they were defined.
UNCOUNTED: list = []


def compiled_overload(python_fn):
    """``numba.extending.overload(python_fn)`` with the same setting: the decorated function receives the
    argument types and returns the implementation compiled code calls for them (static dispatch by type),
    inlined into its callers (whose cached code contains it)."""
    return numba.extending.overload(python_fn, jit_options=dict(_OPTIONS), inline="always")


def _without_reference_counts(context, builder, ty, value):
    """``value`` of type ``ty`` with every array member's owner (meminfo and parent object) set to null."""
    if isinstance(ty, types.Array):
        ary = context.make_array(ty)(context, builder, value=value)
        ary.meminfo = cgutils.get_null_value(ary.meminfo.type)
        ary.parent = cgutils.get_null_value(ary.parent.type)
        return ary._getvalue()
    if isinstance(ty, types.BaseTuple):
        for k, member in enumerate(ty.types):
            item = _without_reference_counts(context, builder, member, builder.extract_value(value, k))
            value = builder.insert_value(value, item, k)
    return value


@numba.extending.intrinsic
def borrowed(typingctx, value):
    """``value`` (an array, or a tuple or named tuple holding arrays, nested) with its arrays as borrowed views.

    Compiled code counts references to every array it passes to a function that is not inlined: an atomic
    increment and decrement of the array's owner per array and call.  A borrowed view has no owner, so those
    counts cost a null test.  The views share the arrays' data and are valid while the arrays they borrow
    from are alive: use them only within the call that received ``value`` (they must not be returned or
    stored).  The type is unchanged, so callers compile the same code for either.
    """
    def codegen(context, builder, signature, args):
        return _without_reference_counts(context, builder, signature.args[0], args[0])

    return value(value), codegen


# --------------------------------------------------------------------------------------------- references
class Reference(types.Type):
    """Compiled type of :func:`by_reference`: the address of a (named) tuple of ``value_type`` in a caller's frame.

    A call passes it as one pointer; numba passes a tuple as every scalar and array field it holds, each
    copied on every call (the heat pump's circuit is about 140 machine words).  Its fields are read as
    those of the tuple (``ref.field``); a field that is itself a named tuple is read as a reference to it.
    """

    def __init__(self, value_type):
        self.value_type = value_type
        super().__init__(name=f"Reference({value_type})")

    @property
    def key(self):
        return self.value_type


@numba.extending.register_model(Reference)
class _ReferenceModel(numba.core.datamodel.models.PrimitiveModel):
    def __init__(self, dmm, fe_type):
        super().__init__(dmm, fe_type, dmm.lookup(fe_type.value_type).get_data_type().as_pointer())


def _field_type(ty: types.Type) -> types.Type:
    """What reading a field of type ``ty`` through a reference gives: a reference to a named tuple, else ``ty``."""
    return Reference(ty) if isinstance(ty, types.BaseNamedTuple) else ty


def referenced_type(ty: types.Type) -> types.Type:
    """The type a :class:`Reference` refers to (``ty`` itself when it is not a reference), for overloads that
    choose an implementation by type."""
    return ty.value_type if isinstance(ty, Reference) else ty


@numba.extending.infer_getattr
class _ReferenceAttributes(numba.core.typing.templates.AttributeTemplate):
    key = Reference

    def generic_resolve(self, ty, attr):
        fields = getattr(ty.value_type, "fields", ())
        if attr in fields:
            return _field_type(ty.value_type.types[fields.index(attr)])
        return None


@numba.extending.lower_getattr_generic(Reference)
def _reference_getattr(context, builder, ty, value, attr):
    index = ty.value_type.fields.index(attr)
    member = ty.value_type.types[index]
    pointer = cgutils.gep_inbounds(builder, value, 0, index)
    if isinstance(member, types.BaseNamedTuple):
        return pointer
    loaded = context.data_model_manager.lookup(member).load_from_data_pointer(builder, pointer)
    return numba.core.imputils.impl_ret_borrowed(context, builder, member, loaded)


@numba.extending.intrinsic
def by_reference(typingctx, value):
    """A reference to ``value`` (a named tuple of constants), passed on to the functions it is given to as one
    pointer instead of a copy of every field; a reference is returned as it is.

    The tuple is stored once in the frame of the function that calls ``by_reference``: use the reference only
    within that call (it must not be returned or stored), like :func:`borrowed`.  The fields read the same
    through the reference as from the tuple, so the functions that receive it are written as for the tuple.
    """
    if isinstance(value, Reference):
        return value(value), lambda context, builder, signature, args: args[0]
    if not isinstance(value, types.BaseNamedTuple):
        return None

    def codegen(context, builder, signature, args):
        model = context.data_model_manager.lookup(signature.args[0])
        slot = cgutils.alloca_once(builder, model.get_data_type())
        builder.store(model.as_data(builder, args[0]), slot)
        return slot

    return Reference(value)(value), codegen


@numba.extending.intrinsic
def store_row(typingctx, out, i, record):
    """``out[i, k] = record[k]`` for every field ``k`` of the (named) tuple of floats ``record``, as one
    straight run of stores (a loop over the fields indexes the tuple through a jump table).  ``out`` is a
    2-D float64 array with at least ``len(record)`` columns; ``i`` is not checked against its rows."""
    if not (isinstance(out, types.Array) and out.ndim == 2 and out.dtype == types.float64
            and isinstance(i, types.Integer) and isinstance(record, types.BaseTuple)
            and all(t == types.float64 for t in record.types)):
        return None

    def codegen(context, builder, signature, args):
        array_type = signature.args[0]
        array = context.make_array(array_type)(context, builder, args[0])
        shape = cgutils.unpack_tuple(builder, array.shape)
        strides = cgutils.unpack_tuple(builder, array.strides)
        row = context.cast(builder, args[1], signature.args[1], types.intp)
        for k in range(len(signature.args[2])):
            pointer = cgutils.get_item_pointer2(context, builder, array.data, shape, strides, array_type.layout,
                                                [row, context.get_constant(types.intp, k)])
            builder.store(builder.extract_value(args[2], k), pointer)
        return context.get_dummy_value()

    return types.none(out, i, record), codegen


# --------------------------------------------------------------------------------------------- evtms cache
def _size(path: pathlib.Path) -> tuple[int, int]:
    """(bytes, files) below ``path``."""
    total = files = 0
    for root, _, names in os.walk(path):
        for n in names:
            with contextlib.suppress(OSError):
                total += os.lstat(os.path.join(root, n)).st_size
                files += 1
    return total, files


def cache_info() -> dict:
    """What the cache folder holds: its location and, per kind of entry, size and count.

    ``compiled``: one row per ``numba-<key>`` folder (``current`` marks the current sources and
    versions); ``traces``: the FASTSim drive traces; ``tables``: the R134a property tables.
    """
    root = cache_dir()
    compiled = []
    for d in sorted(root.glob("numba-*")):
        if d.is_dir():
            size, files = _size(d)
            compiled.append({"key": d.name[len("numba-"):], "bytes": size, "files": files,
                             "current": d.name == f"numba-{COMPILE_KEY}"})
    traces = root / "traces"
    t_size, t_files = _size(traces) if traces.is_dir() else (0, 0)
    tables = [p for p in root.glob("*.npz") if p.is_file()]
    return {"location": str(root), "configured": str(configured_cache_dir()), "compile_key": COMPILE_KEY,
            "compiled": compiled, "traces": {"bytes": t_size, "files": t_files},
            "tables": {"bytes": sum(p.stat().st_size for p in tables), "files": len(tables)}}


def clear_cache(everything: bool = False) -> dict:
    """Prune the cache folder; returns ``{"bytes": freed, "entries": removed folders/files}``.

    By default: the compiled code of other sources or versions (every ``numba-<key>`` but the
    current one), the drive traces (rebuilt by one FASTSim run each when next needed; their key
    cannot tell which sources made them), the import closures of :func:`import_closure` (parsed
    again when next needed) and leftover temporary files.  ``everything``: also the
    current compiled code and the refrigerant tables, i.e. everything evtms put there.
    """
    root = cache_dir()
    targets = [d for d in root.glob("numba-*") if d.is_dir() and (everything or d.name != f"numba-{COMPILE_KEY}")]
    targets += [root / name for name in ("traces", "closures") if (root / name).is_dir()]
    targets += list(root.glob("*.npz.tmp")) + list(root.glob("tmp*.tmp"))
    if everything:
        targets += [p for p in root.glob("*.npz") if p.is_file()]
    freed = 0
    for t in targets:
        if t.is_dir() and not t.is_symlink():
            freed += _size(t)[0]
            shutil.rmtree(t, ignore_errors=True)
        else:
            with contextlib.suppress(OSError):
                freed += t.lstat().st_size
                t.unlink()
    return {"bytes": freed, "entries": len(targets)}
