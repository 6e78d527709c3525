"""Campaign files: an append-only CSV log with one writer at a time, and files replaced whole.

A campaign (``evtms map``, ``evtms gsa``) appends one CSV row per finished cell or point, so an
interrupted campaign resumes where it stopped.  This module keeps that file sound under every
way a run can end (SIGKILL, power loss, a full disk, a file-size limit, a second campaign started
on the same folder):

* **One writer.** :class:`CampaignLock` takes ``<file>.lock`` with ``fcntl.flock`` (exclusive,
  non-blocking).  The kernel holds the lock for the open file, so it is taken atomically, it is
  released when its holder dies however it dies (a lock is stale only when its process is gone),
  and the holder's PID, written into the file once the lock is held, names it in the refusal.
  Every writer holds it, including a run with nothing left to compute.  Worker processes forked
  while the lock is held close their copy (they never hold it).
* **Whole rows.** :meth:`CampaignLog.append` writes one row in one ``write`` to a file opened
  for appending, then ``fsync``; a short or failed write is cut back to the previous end of the
  file.  A row is complete when it ends with a newline and has as many fields as the header.
* **Recovery on open.** :class:`CampaignLog` reads the file under the lock and discards an
  incomplete last row, rows with the wrong number of fields or an unreadable key, and any row
  whose key came before (one line on standard error says what was discarded).  The cleaned file
  replaces the old one whole.
* **Never rewritten in place.** Every rewrite (the cleaned log, a sorted view, metadata, a fitted
  rule) goes through :func:`replace_files`: a temporary file in the same folder, flushed,
  fsynced and renamed over the target, keeping its mode (a symbolic link stays and its target is
  replaced).  Several files given together are renamed one after the other with SIGINT and
  SIGTERM held, so an interruption never leaves a new one beside an old one.
* **One campaign per file.** The design (seed, budget, objective) is stored next to the log
  (:func:`check_design`); a resume with another design is refused in one line naming the flag.
"""
from __future__ import annotations

import contextlib
import csv
import errno
import io
import json
import math
import os
import signal
import stat
import sys
import tempfile
import threading
from pathlib import Path
from typing import Any, Callable, Hashable, Iterable, Mapping, Sequence

from evtms.core.parameters import ParameterError

__all__ = ["CampaignLock", "CampaignLog", "read_rows", "replace_files", "replace_text", "check_design",
           "package_versions", "read_json", "current_umask", "block_signals", "restore_signals"]

_HELD_FDS: set[int] = set()  # descriptors of locks and logs held by this process


def _close_in_child() -> None:
    """A forked worker drops its copies of the lock and log descriptors (the parent keeps the lock)."""
    for fd in list(_HELD_FDS):
        with contextlib.suppress(OSError):
            os.close(fd)
    _HELD_FDS.clear()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_close_in_child)


def _say(message: str) -> None:
    with contextlib.suppress(Exception):
        print(f"evtms: {message}", file=sys.stderr, flush=True)


# --------------------------------------------------------------------------- the lock
class CampaignLock:
    """``<path>.lock`` held with ``fcntl.flock`` while a campaign writes ``path`` (a context manager).

    The lock file sits beside the file ``path`` resolves to (symbolic links followed), so every
    name of one campaign file takes one lock.

    Raises :class:`~evtms.core.parameters.ParameterError` (one line) when another live process
    holds it.  The lock file is removed on release.
    """

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        # beside the file itself: a campaign reached through a symbolic link (of the file or of a folder
        # on the way) takes the same lock as one given the real path
        real = Path(os.path.realpath(self.path))
        self.file = real.with_name(real.name + ".lock")
        self._fd: int | None = None

    @property
    def held(self) -> bool:
        return self._fd is not None

    def acquire(self) -> "CampaignLock":
        if self._fd is not None:
            return self
        import fcntl

        for _ in range(100):
            try:
                fd = os.open(self.file, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o666)
            except OSError as exc:
                raise ParameterError(f"{self.file}: cannot create the campaign lock ({exc.strerror})") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = _read_pid(fd)
                os.close(fd)
                who = f" (pid {holder})" if holder else ""
                raise ParameterError(f"{self.path}: another campaign{who} is writing it; wait for it to finish "
                                     f"or use another folder") from None
            except OSError as exc:  # e.g. ENOLCK: a file system without locks
                os.close(fd)
                raise ParameterError(f"{self.file}: cannot lock ({exc.strerror})") from None
            # the previous holder removes the file on release: the lock counts only on the file still there
            try:
                same = os.path.samestat(os.fstat(fd), os.stat(self.file))
            except FileNotFoundError:
                same = False
            if not same:
                os.close(fd)
                continue
            with contextlib.suppress(OSError):
                os.ftruncate(fd, 0)
                os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
            self._fd = fd
            _HELD_FDS.add(fd)
            return self
        raise ParameterError(f"{self.file}: cannot take the campaign lock")  # pragma: no cover

    def release(self) -> None:
        if self._fd is None:
            return
        with contextlib.suppress(OSError):
            os.unlink(self.file)  # while still held: a waiting process retries on a new file
        _HELD_FDS.discard(self._fd)
        with contextlib.suppress(OSError):
            os.close(self._fd)  # releases the lock
        self._fd = None

    def __enter__(self) -> "CampaignLock":
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


def _read_pid(fd: int) -> int:
    try:
        return int(os.pread(fd, 32, 0).decode("ascii", "replace").strip() or 0)
    except (OSError, ValueError):
        return 0


# --------------------------------------------------------------------------- replacing files whole
def current_umask() -> int:
    """The process's file-mode creation mask (read from /proc where possible: setting it is not thread-safe)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def block_signals():
    """Hold SIGINT and SIGTERM (main thread only) while files are renamed into place; returns the previous mask."""
    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})


def restore_signals(previous) -> None:
    """Undo :func:`block_signals`."""
    if previous is not None:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def _fsync_dir(folder: str) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def replace_files(contents: Mapping[str | os.PathLike, str | bytes]) -> None:
    """Write every file of ``contents`` (path → text) to a temporary file beside it, then rename them all into place.

    Nothing is renamed until every temporary file is written and fsynced; the renames run with
    SIGINT and SIGTERM held.  A failure leaves the old files as they were and no temporary file.
    """
    staged: list[tuple[str, str]] = []
    try:
        for path, data in contents.items():
            target = os.path.realpath(os.fspath(path))
            folder, name = os.path.split(target)
            try:
                st = os.stat(target)
            except FileNotFoundError:
                st = None
            blocked = block_signals()
            try:
                fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{name[:64]}.", suffix=".tmp")
                staged.append((tmp, target))
            finally:
                restore_signals(blocked)
            with os.fdopen(fd, "wb") as f:
                os.fchmod(f.fileno(), stat.S_IMODE(st.st_mode) if st is not None else 0o666 & ~current_umask())
                f.write(data.encode("utf-8") if isinstance(data, str) else data)
                f.flush()
                os.fsync(f.fileno())
        blocked = block_signals()
        try:
            while staged:
                tmp, target = staged[0]
                os.replace(tmp, target)
                staged.pop(0)
                _fsync_dir(os.path.dirname(target))
        finally:
            restore_signals(blocked)
    finally:
        for tmp, _ in staged:
            with contextlib.suppress(OSError):
                os.unlink(tmp)


def replace_text(path: str | os.PathLike, text: str | bytes) -> None:
    """Replace ``path`` whole with ``text`` (:func:`replace_files` of one file)."""
    replace_files({path: text})


# --------------------------------------------------------------------------- the log
def _cell(value: Any, float_format: str) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, float) or (hasattr(value, "dtype") and getattr(value.dtype, "kind", "") == "f"):
        x = float(value)
        return "" if math.isnan(x) else float_format % x
    return str(value)


def _format_line(fields: Sequence[str]) -> bytes:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(fields)
    return buf.getvalue().encode("utf-8")


def _split(line: bytes) -> list[str] | None:
    try:
        text = line.decode("utf-8")
    except UnicodeDecodeError:
        return None
    text = text.removesuffix("\r")
    if text.count('"') % 2:
        return None
    rows = list(csv.reader([text]))
    return rows[0] if len(rows) == 1 else None


def _check_regular(path: str | os.PathLike, what: str) -> None:
    """:class:`ParameterError` when ``path`` exists but is no regular file (a folder, or a FIFO that would block)."""
    st = os.stat(path)  # FileNotFoundError passes to the caller
    if not stat.S_ISREG(st.st_mode):
        kind = "a folder" if stat.S_ISDIR(st.st_mode) else "not a regular file"
        raise ParameterError(f"{path}: is {kind}; expected {what} (move it away or use another folder)")


def read_rows(path: str | os.PathLike, key: Callable[[dict], Hashable]) -> tuple[bytes, list[bytes], list[dict], list[str]]:
    """The complete rows of a campaign log: ``(header line, row lines, rows as dicts, what was discarded)``.

    A row counts when it ends with a newline, has as many fields as the header, its ``key``
    can be read (``key(row)`` does not raise ``ValueError``/``KeyError``/``TypeError``) and no
    row before it has the same key.  A missing or empty file has no header (``b""``).  More
    than one unreadable row (beyond an incomplete last one) is not a torn write but another
    format: :class:`ParameterError`, and nothing is discarded.
    """
    try:
        _check_regular(path, "a campaign CSV")
        data = Path(path).read_bytes()
    except FileNotFoundError:
        return b"", [], [], []
    except OSError as exc:
        raise ParameterError(f"{path}: cannot read the campaign ({exc.strerror or exc})") from None
    if not data:
        return b"", [], [], []
    lines = data.split(b"\n")
    torn = lines.pop()  # after the last newline: b"" for a complete file
    discarded = []
    if not lines:
        return b"", [], [], [f"an incomplete header ({len(torn)} bytes)"]
    header_line = lines[0] + b"\n"
    header = _split(lines[0])
    if not header or len(set(header)) != len(header):
        raise ParameterError(f"{path}: the first line is not a CSV header; move the file away or use another folder")
    kept, rows, seen = [], [], set()
    bad_fields = bad_key = twice = 0
    for line in lines[1:]:
        if not line.strip():
            continue
        fields = _split(line)
        if fields is None or len(fields) != len(header):
            bad_fields += 1
            continue
        row = dict(zip(header, fields))
        try:
            k = key(row)
        except (ValueError, KeyError, TypeError):
            bad_key += 1
            continue
        if k in seen:
            twice += 1
            continue
        seen.add(k)
        kept.append(line + b"\n")
        rows.append(row)
    if bad_fields + bad_key > 1:  # not a torn write: another format, never thrown away
        raise ParameterError(f"{path}: {bad_fields + bad_key} rows do not match its header; move the file away "
                             f"or use another folder")
    if torn:
        discarded.append("an incomplete last row")
    if bad_fields:
        discarded.append(f"{bad_fields} row(s) without {len(header)} fields")
    if bad_key:
        discarded.append(f"{bad_key} row(s) with an unreadable key")
    if twice:
        discarded.append(f"{twice} repeated row(s)")
    return header_line, kept, rows, discarded


class CampaignLog:
    """An append-only CSV campaign file held by this process (a context manager).

    On entry: the lock (:class:`CampaignLock`), the complete rows (:func:`read_rows`; the file is
    replaced whole if anything was discarded), ``keys``, the set of finished keys.

    Parameters
    ----------
    path : path
        The CSV file (created by the first :meth:`append`).
    key : callable
        Row (dict of strings, as read back) → hashable cell key; the same function is applied to
        new rows (after formatting), so a key stored as ``-5`` and one given as ``-5.0`` agree
        when ``key`` normalises them.
    float_format : str
        ``%`` format of float fields.
    """

    def __init__(self, path: str | os.PathLike, key: Callable[[dict], Hashable], *, float_format: str = "%.6g"):
        self.path = Path(path)
        self.key = key
        self.float_format = float_format
        self.lock = CampaignLock(self.path)
        self.header: list[str] = []
        self.lines: list[bytes] = []
        self.rows: list[dict] = []
        self.keys: set = set()
        self._header_line = b""
        self._fd: int | None = None
        self._dropped_columns: set[str] = set()

    def __enter__(self) -> "CampaignLog":
        self.lock.acquire()
        try:
            self._load()
        except BaseException:
            self.lock.release()
            raise
        return self

    def __exit__(self, *exc) -> None:
        if self._fd is not None:
            _HELD_FDS.discard(self._fd)
            with contextlib.suppress(OSError):
                os.close(self._fd)
            self._fd = None
        self.lock.release()

    def _load(self) -> None:
        header_line, lines, rows, discarded = read_rows(self.path, self.key)
        if discarded:
            replace_text(self.path, header_line + b"".join(lines))
            _say(f"{self.path}: discarded {', '.join(discarded)}; their cells run again")
        self._header_line, self.lines, self.rows = header_line, lines, rows
        self.header = _split(header_line.rstrip(b"\n")) if header_line else []
        self.keys = {self.key(r) for r in rows}

    def text(self) -> str:
        """The file as it stands: header and complete rows."""
        return (self._header_line + b"".join(self.lines)).decode("utf-8")

    def append(self, row: Mapping[str, Any]) -> bool:
        """Append one row (one ``write``, then ``fsync``); ``False`` (nothing written) if its key is already there.

        The first row of a new file writes the header with it (its keys, in order).  Fields the
        header lacks are left out (one note on standard error), missing fields are empty.
        """
        header = self.header or [str(k) for k in row]
        fields = [_cell(row.get(c), self.float_format) for c in header]
        record = dict(zip(header, fields))
        k = self.key(record)
        if k in self.keys:
            return False
        extra = {str(c) for c in row} - set(header) - self._dropped_columns
        if extra:
            self._dropped_columns |= extra
            _say(f"{self.path}: its header has no column {', '.join(sorted(extra))}; left out")
        line = _format_line(fields)
        data = line if self.header else _format_line(header) + line
        if self._fd is None:
            self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT | os.O_CLOEXEC, 0o666)
            _HELD_FDS.add(self._fd)
        end = os.fstat(self._fd).st_size
        try:
            n = os.write(self._fd, data)
            if n != len(data):
                raise OSError(errno.ENOSPC, f"{os.strerror(errno.ENOSPC)} (wrote {n} of {len(data)} bytes)",
                              str(self.path))
            os.fsync(self._fd)
        except OSError:
            with contextlib.suppress(OSError):
                os.ftruncate(self._fd, end)  # no partial row stays behind
            raise
        if not self.header:
            self.header = header
            self._header_line = _format_line(header)
        self.lines.append(line)
        self.rows.append(record)
        self.keys.add(k)
        return True

    def reorder(self, sort_key: Callable[[dict], Any]) -> bool:
        """Sort the rows by ``sort_key`` (stable); the file is replaced whole, and only if the order changes."""
        order = sorted(range(len(self.rows)), key=lambda i: sort_key(self.rows[i]))
        if order == list(range(len(self.rows))):
            return False
        self.lines = [self.lines[i] for i in order]
        self.rows = [self.rows[i] for i in order]
        if self._fd is not None:
            _HELD_FDS.discard(self._fd)
            os.close(self._fd)
            self._fd = None
        replace_text(self.path, self._header_line + b"".join(self.lines))
        return True


# --------------------------------------------------------------------------- the design
def check_design(path: str | os.PathLike, stored: Mapping[str, Any], wanted: Mapping[str, Any],
                 flags: Mapping[str, str], elsewhere: str = "--out-dir") -> None:
    """Refuse (one line naming the flag) to resume a campaign ``stored`` with another design ``wanted``.

    ``stored``: name → the value (or list of values, when the file already mixes several) stored
    with the campaign; a name ``stored`` lacks is not compared.
    """
    for name, want in wanted.items():
        if name not in stored:
            continue
        have = stored[name]
        flag = flags.get(name, name)
        if isinstance(have, (list, tuple, set)) and not isinstance(want, (list, tuple)):
            values = sorted({str(v) for v in have})
            if len(values) > 1:
                raise ParameterError(f"{path}: holds a campaign that mixes {name} {', '.join(values)}; "
                                     f"use another {elsewhere}")
            if not values:
                continue
            have = next(iter(have))
        if not _same(have, want):
            raise ParameterError(f"{path}: holds a campaign with {name} {have}, not {want}; resume it with "
                                 f"{flag} {have} or use another {elsewhere}")


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, str) or isinstance(b, str):
        return str(a) == str(b)
    try:
        return float(a) == float(b)
    except (TypeError, ValueError):
        return a == b


def package_versions(packages: Iterable[str] = ("evtms", "numpy", "pandas", "fastsim")) -> dict[str, str]:
    """Installed version of each package (``"unknown"`` when not installed)."""
    from importlib import metadata

    out = {}
    for pkg in packages:
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:  # pragma: no cover
            out[pkg] = "unknown"
    return out


def read_json(path: str | os.PathLike, what: str) -> Any:
    """JSON of ``path`` (``None`` if missing), or :class:`ParameterError` naming the file and what is wrong."""
    try:
        _check_regular(path, f"the {what} (JSON)")
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        return None
    except (OSError, UnicodeDecodeError) as exc:
        raise ParameterError(f"{path}: cannot read the {what} ({getattr(exc, 'strerror', None) or exc})") from None
    try:
        return json.loads(text)
    except ValueError as exc:
        reason = "empty" if not text.strip() else f"not valid JSON ({str(exc).splitlines()[0]})"
        raise ParameterError(f"{path}: the {what} is {reason}") from None
