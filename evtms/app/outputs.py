"""Output files of the command line: checked before any work starts, never left half-written.

* :func:`check_output_path` / :func:`check_output_dir` raise
  :class:`~evtms.core.parameters.ParameterError` (one line naming the flag) for a
  path that cannot be written: empty, a folder where a file is expected (or
  the reverse), a missing or unwritable folder (``/proc``), a file name
  longer than the file system allows. They try to create a file in the
  folder, which is the only test that also holds for root and for read-only
  or virtual file systems.
* :func:`write_output` writes a regular file through a temporary file in
  the same folder and renames it into place. A new file gets the usual mode
  (``0666`` minus the umask), a replaced file keeps its mode; a symbolic
  link is kept and its target replaced. Special files (FIFO, character
  device, ``/dev/stdout``) are written directly, and ``-`` means standard
  output (:func:`reserve_stdout` then sends the summary to standard error).
* :func:`install_signal_handlers` turns SIGTERM into an exception so that the
  temporary file is removed on SIGTERM as on SIGINT; :func:`interrupted`
  gives the one-line message and exit status (130 SIGINT, 143 SIGTERM).
"""
from __future__ import annotations

import contextlib
import os
import signal
import stat
import sys
import tempfile
from typing import Callable, TextIO

from evtms.core.campaign import block_signals, current_umask, restore_signals
from evtms.core.parameters import ParameterError

__all__ = [
    "STDOUT",
    "Terminated",
    "check_output_path",
    "check_output_dir",
    "write_output",
    "reserve_stdout",
    "release_stdout",
    "install_signal_handlers",
    "interrupted",
]

STDOUT = "-"
"""Path that means standard output."""

_TMP_PREFIX_CHARS = 64  # temporary names stay short even for long target names
_DIRECT_PREFIXES = ("/dev/", "/proc/")  # written in place, never renamed over


class Terminated(BaseException):
    """Raised by the SIGTERM handler (a ``BaseException``, like ``KeyboardInterrupt``)."""


def _fail(flag: str, what: str) -> ParameterError:
    return ParameterError(f"{flag}: {what}")


def _name_max(folder: str) -> int:
    try:
        return int(os.pathconf(folder, "PC_NAME_MAX"))
    except (OSError, ValueError):
        return 255


def _probe(folder: str, flag: str, shown: str) -> None:
    """Create and remove a file in ``folder``, or raise naming ``flag``."""
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=".evtms-probe-", suffix=".tmp")
    except OSError as exc:
        raise _fail(flag, f"cannot create files in folder {folder!r} of {shown!r} ({exc.strerror})") from None
    os.close(fd)
    os.unlink(tmp)


def _check_names(path: str, folder: str, flag: str) -> None:
    limit = _name_max(folder)
    for part in path.split(os.sep):
        n = len(os.fsencode(part))
        if n > limit:
            raise _fail(flag, f"a file name of {n} characters is longer than the {limit} allowed in folder {folder!r}")


def _stat(path: str, flag: str):
    try:
        return os.stat(path)
    except FileNotFoundError:
        return None
    except OSError as exc:  # ENAMETOOLONG, ENOTDIR, ELOOP, EACCES
        raise _fail(flag, f"cannot write {path[:80]!r} ({exc.strerror})") from None


def _is_special(path: str, st) -> bool:
    """Written in place: FIFOs, devices, and anything under /dev or /proc (e.g. /dev/stdout)."""
    return (st is not None and not stat.S_ISREG(st.st_mode)) or os.path.abspath(path).startswith(_DIRECT_PREFIXES)


def check_output_path(path: str | os.PathLike | None, flag: str) -> str | None:
    """Check that an output file can be written; return the path (``None`` if not given).

    ``-`` (standard output) is accepted. Raises :class:`ParameterError` with
    one line naming ``flag``.
    """
    if path is None:
        return None
    path = os.fspath(path)
    if path == STDOUT:
        return path
    if not path.strip():
        raise _fail(flag, f"expected a file path or '-' for standard output, got {path!r}")
    if "\0" in path:
        raise _fail(flag, "the path contains a NUL character")
    if path.endswith(os.sep):
        raise _fail(flag, f"{path!r} names a folder; expected a file path")
    given_folder = os.path.dirname(os.path.abspath(path))
    if os.path.isdir(given_folder):
        _check_names(os.path.basename(path), given_folder, flag)
    st = _stat(path, flag)
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise _fail(flag, f"{path!r} is a folder; expected a file path")
    if st is not None and _is_special(path, st):
        return path
    target = os.path.realpath(path)
    folder = os.path.dirname(target) or "."
    if not os.path.isdir(folder):
        raise _fail(flag, f"folder {os.path.dirname(path) or '.'!r} of {path!r} does not exist")
    _check_names(os.path.basename(target), folder, flag)
    _probe(folder, flag, path)
    return path


def check_output_dir(path: str | os.PathLike | None, flag: str) -> str | None:
    """Check that an output folder exists and is writable, or can be created; return it."""
    if path is None:
        return None
    path = os.fspath(path)
    if not path.strip():
        raise _fail(flag, f"expected a folder path, got {path!r}")
    if path == STDOUT:
        raise _fail(flag, "'-' (standard output) is not a folder; expected a folder path")
    if "\0" in path:
        raise _fail(flag, "the path contains a NUL character")
    full = os.path.abspath(path)
    existing = full
    while not os.path.lexists(existing):
        existing = os.path.dirname(existing)
    st = _stat(existing, flag)
    if st is None:  # dangling symbolic link
        raise _fail(flag, f"{existing!r} is a broken symbolic link")
    if not stat.S_ISDIR(st.st_mode):
        what = f"{path!r} is a file" if existing == full else f"{existing!r} is a file, so {path!r} cannot be created"
        raise _fail(flag, f"{what}; expected a folder")
    _check_names(os.path.relpath(full, existing), existing, flag)
    _probe(existing, flag, path)
    return path


def write_output(path: str | os.PathLike, write: Callable[[TextIO], None], binary: bool = False) -> None:
    """Write an output file with ``write(text_file)`` (a binary file with ``binary``), never leaving a
    half-written file.

    ``-`` writes to standard output; special files are written directly;
    regular files go through a temporary file and an atomic rename (through
    symbolic links: the link stays, its target is replaced). The final file
    has the mode the replaced file had, or ``0666 & ~umask`` if new.
    """
    path = os.fspath(path)
    if path == STDOUT:
        stream = _RESERVED[-1] if _RESERVED else sys.stdout
        write(stream)
        stream.flush()
        return
    st = _stat(path, "output")
    if _is_special(path, st):
        try:
            with (open(path, "wb") if binary else open(path, "w", newline="")) as f:
                write(f)
        except OSError as exc:  # /dev/full, a closed pipe's device, an I/O error
            raise ParameterError(f"{path}: cannot write the output ({exc.strerror or exc})") from None
        return
    target = os.path.realpath(path)
    folder, name = os.path.split(target)
    tmp = None
    try:
        # a signal inside mkstemp (file created, name not yet returned) would leave the file behind: hold
        # SIGINT/SIGTERM until the name is known, so the cleanup below sees it
        blocked = block_signals()
        try:
            fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{name[:_TMP_PREFIX_CHARS]}.", suffix=".tmp")
        finally:
            restore_signals(blocked)
        with (os.fdopen(fd, "wb") if binary else os.fdopen(fd, "w", newline="")) as f:
            if st is None:
                os.fchmod(f.fileno(), 0o666 & ~current_umask())
            else:
                os.fchmod(f.fileno(), stat.S_IMODE(st.st_mode))
                if (st.st_uid, st.st_gid) != (os.getuid(), os.getgid()):
                    with contextlib.suppress(OSError):
                        os.fchown(f.fileno(), st.st_uid, st.st_gid)
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, target)
        tmp = None
    except OSError as exc:  # full disk, file-size limit, I/O error: the old file stays as it was
        raise ParameterError(f"{path}: cannot write the output ({exc.strerror or exc}); "
                             f"{'the previous file is unchanged' if st is not None else 'nothing was written'}") \
            from None
    finally:
        if tmp is not None:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)


#: Command-line attributes that hold output file paths.
OUTPUT_ARGS = ("timeseries", "csv", "history")
_STDOUT_PATHS = ("/dev/stdout", "/dev/fd/1", "/proc/self/fd/1")
_RESERVED: list[TextIO] = []  # the real standard output while it carries an output file


def _is_stdout(path) -> bool:
    return isinstance(path, str) and (path == STDOUT or os.path.abspath(path) in _STDOUT_PATHS)


def reserve_stdout(args) -> None:
    """If an output file of ``args`` is standard output, print everything else to standard error.

    Until :func:`release_stdout`, ``sys.stdout`` is standard error, and
    :func:`write_output` writes ``-`` to the real standard output.
    """
    if any(_is_stdout(getattr(args, name, None)) for name in OUTPUT_ARGS):
        _RESERVED.append(sys.stdout)
        sys.stdout = sys.stderr


def release_stdout() -> None:
    """Undo :func:`reserve_stdout`."""
    if _RESERVED:
        sys.stdout = _RESERVED.pop()


_MAIN_PID: list[int] = []


def _raise_terminated(signum, frame):  # noqa: ARG001 - signal handler signature
    if os.getpid() not in _MAIN_PID:  # a forked worker (process pool) dies the default way, silently
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        os.kill(os.getpid(), signal.SIGTERM)
        return
    raise Terminated()


def install_signal_handlers() -> None:
    """SIGTERM raises :class:`Terminated` in this process (SIGINT raises ``KeyboardInterrupt``).

    Forked worker processes inherit the handler but keep the default SIGTERM
    behaviour, so that a pool can still terminate them.
    """
    _MAIN_PID[:] = [os.getpid()]
    signal.signal(signal.SIGTERM, _raise_terminated)
    signal.signal(signal.SIGINT, signal.default_int_handler)


def interrupted(command: str, exc: BaseException) -> int:
    """Print the one-line message of an interrupted command; return its exit status (130 or 143)."""
    name, status = ("SIGTERM", 143) if isinstance(exc, Terminated) else ("SIGINT", 130)
    with contextlib.suppress(Exception):
        print(f"evtms {command}: interrupted by {name}; no partial output left behind", file=sys.stderr, flush=True)
    return status
