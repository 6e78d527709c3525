"""The process limits a run needs (``ulimit -n``, ``ulimit -v``), checked before the work that needs them.

Below some limits evtms's parts do not fail cleanly: a Dask cluster short of file descriptors logs
"Too many open files" without end and makes no progress, LLVM short of address space while it
compiles aborts the process (``Allocation failed``, SIGABRT), and a Dask worker short of address space
cannot start its threads ("Nanny failed to start").  So the work that needs a limit first raises the
soft limit to what it needs when the hard limit allows, and otherwise stops with one line naming the
limit, what needs it and how much (:class:`LimitError`, a :class:`ParameterError`, or
:class:`MemoryError` for address space, so the command line reports it as it reports running out of
memory).
"""
from __future__ import annotations

from evtms.core.parameters import ParameterError

__all__ = ["ensure_open_files", "ensure_address_space", "address_space_limit_bytes", "GIBIBYTE",
           "LIBRARIES_ADDRESS_SPACE_BYTES"]

GIBIBYTE = 1024 ** 3

#: Address space (``ulimit -v``) a command that simulates needs to load its libraries and run with warm caches:
#: ``evtms simulate --season winter`` ran at ``ulimit -v 600000`` (0.57 GiB) and failed at 500000 (MemoryError
#: while importing; below that OpenBLAS cannot start its threads and stops the process with SIGINT).
LIBRARIES_ADDRESS_SPACE_BYTES = 600_000 * 1024


def _raise_soft(kind: int, needed: int) -> tuple[int, int] | None:
    """Raise limit ``kind``'s soft value to ``needed`` when the hard one allows; ``None`` if it now suffices,
    else the ``(soft, hard)`` pair that does not."""
    import resource

    soft, hard = resource.getrlimit(kind)
    if needed <= 0 or soft == resource.RLIM_INFINITY or soft >= needed:
        return None
    if hard == resource.RLIM_INFINITY or hard >= needed:
        resource.setrlimit(kind, (needed, hard))
        return None
    return soft, hard


def ensure_open_files(needed: int, what: str, remedy: str = "") -> None:
    """``ulimit -n``: at least ``needed`` open files for ``what``, raised if the hard limit allows, else
    a one-line :class:`ParameterError` ending in ``remedy`` (e.g. "or use fewer workers")."""
    try:
        import resource
    except ImportError:  # pragma: no cover - not POSIX
        return
    short = _raise_soft(resource.RLIMIT_NOFILE, needed)
    if short is not None:
        raise ParameterError(f"open files: {what} needs at least {needed} open files, but this process may open "
                             f"{short[0]} (hard limit {short[1]}; ulimit -n): raise the limit{remedy}")


def address_space_limit_bytes() -> float:
    """This process's address-space limit (``ulimit -v``) in bytes; ``inf`` when unlimited."""
    try:
        import resource
    except ImportError:  # pragma: no cover - not POSIX
        return float("inf")
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    return float("inf") if soft == resource.RLIM_INFINITY else float(soft)


def ensure_address_space(needed_bytes: int, what: str, remedy: str = "") -> None:
    """``ulimit -v``: at least ``needed_bytes`` of virtual address space for ``what``, raised if the hard limit
    allows, else a one-line :class:`MemoryError` ending in ``remedy``."""
    try:
        import resource
    except ImportError:  # pragma: no cover - not POSIX
        return
    short = _raise_soft(resource.RLIMIT_AS, int(needed_bytes))
    if short is not None:
        raise MemoryError(f"out of memory: {what} needs about {needed_bytes / GIBIBYTE:.1f} GiB of address space, "
                          f"but this process may use {short[0] / GIBIBYTE:.2f} GiB (ulimit -v): raise the limit"
                          f"{remedy}")
