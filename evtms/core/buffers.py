"""Arrays handed out again once nothing outside the pool refers to them.

A run's time series are views of one ``(columns, steps)`` array (about 1.9 MB for two WLTC cycles).  A fresh
array of that size comes from memory the C library may just have returned to the system, so the run first
touches every page of it again (about 460 page faults, 0.4-0.5 ms on a two-core virtual machine, a third of
a warm run).  :class:`RecycledArrays` keeps a few such arrays and hands one out again once the result that
held it is gone: a result's columns are views whose ``base`` is the array, so the pool's own references are
the only ones left exactly when no column, result or view of it survives (CPython counts references
deterministically).  An array still referred to anywhere is never handed out.
"""
from __future__ import annotations

import sys
import threading

import numpy as np

__all__ = ["RecycledArrays"]


def _unheld_count() -> int:
    """What ``sys.getrefcount(kept[k])`` reads for an array only the list ``kept`` holds (2 on CPython 3.11-3.13:
    the list and the call's argument), measured the way :meth:`RecycledArrays.empty` reads it."""
    kept = [np.empty(1)]
    return sys.getrefcount(kept[0])


_UNHELD = _unheld_count()


class RecycledArrays:
    """A pool of uninitialised float arrays, like :func:`numpy.empty`, that reuses those no one holds.

    Parameters
    ----------
    max_bytes : int
        The most the pool keeps (arrays beyond it are allocated fresh and not kept).
    max_arrays : int
        The most arrays it keeps.
    """

    def __init__(self, max_bytes: int, max_arrays: int):
        self.max_bytes = int(max_bytes)
        self.max_arrays = int(max_arrays)
        self._kept: list[np.ndarray] = []
        self._lock = threading.Lock()

    def empty(self, shape: tuple[int, ...]) -> np.ndarray:
        """An array of ``shape`` (float64, C order, contents undefined) no one else refers to."""
        shape = tuple(int(n) for n in shape)
        nbytes = 8 * int(np.prod(shape))
        with self._lock:
            spare = -1
            for k in range(len(self._kept)):
                if sys.getrefcount(self._kept[k]) == _UNHELD:  # no one but the pool's list holds it
                    if self._kept[k].shape == shape:
                        return self._kept[k]
                    spare = k
            if nbytes > self.max_bytes:
                return np.empty(shape)
            if spare >= 0 and (len(self._kept) >= self.max_arrays
                               or self.kept_bytes() + nbytes > self.max_bytes):
                del self._kept[spare]  # an unused array of another shape makes room
            a = np.empty(shape)
            if len(self._kept) < self.max_arrays and self.kept_bytes() + nbytes <= self.max_bytes:
                self._kept.append(a)
            return a

    def kept_bytes(self) -> int:
        """Bytes of the arrays the pool keeps."""
        return sum(a.nbytes for a in self._kept)

    def clear(self) -> None:
        """Forget every kept array (those still in use stay valid for their holders)."""
        with self._lock:
            self._kept.clear()
