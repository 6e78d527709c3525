"""Map ``simulate`` over many scenarios: serially, on local processes, or on a Dask cluster.

Each scenario is independent (scenario in, result out, no global state), so
sweeps and genetic-algorithm generations parallelise trivially. One
:class:`Executor` holds one process pool (or one Dask client and cluster)
for a whole sweep or optimisation; its workers build their FASTSim trace and
refrigerant table once and reuse them (both are cached per process).

A function with a batch form (:func:`with_batch`: ``fn.batch(items, threads)``, the results of
``[fn(item) for item in items]``, e.g. through :func:`evtms.model.simulation.simulate_many`) is
mapped in batches: one call in this process on every core, or one batch per worker process or
Dask task (one thread each), so each task carries many simulations, not one.
"""
from __future__ import annotations

import dataclasses
import os
import re
from concurrent.futures import ProcessPoolExecutor
from typing import Any, Callable, Iterable, Sequence

from evtms.core.limits import ensure_address_space, ensure_open_files
from evtms.core.parameters import ParameterError, ParameterSet, param
from evtms.model.simulation import simulate, simulate_many

__all__ = ["BACKENDS", "ParallelConfig", "Executor", "map_parallel", "summary_of", "summaries_of", "with_batch",
           "SummaryOf", "check_scheduler_address", "SCHEDULER_CONNECT_TIMEOUT_SECONDS", "WORKERS_LOST_TIMEOUT_SECONDS",
           "open_files_needed", "check_limits", "DASK_ADDRESS_SPACE_BYTES"]

#: How long connecting to a Dask scheduler may take before ``--scheduler`` is reported unreachable, s.
SCHEDULER_CONNECT_TIMEOUT_SECONDS = 15.0
#: How long a running map waits while the cluster has no worker at all before it stops with an error, s.
WORKERS_LOST_TIMEOUT_SECONDS = 120.0
#: How often a running Dask map checks that the cluster still has workers, s.
_WATCH_SECONDS = 5.0

_ADDRESS = re.compile(r"^(?:(tcp|tls|ws|wss|ucx)://)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9._-]+)(?::(\d{1,5}))?/?$")


def check_scheduler_address(address: str) -> str:
    """A Dask scheduler address (``tcp://HOST:PORT``, ``tls://…``, ``HOST:PORT``), stripped; else one-line error."""
    if isinstance(address, str) and re.match(r"^inproc://\S+$", address.strip()):
        return address.strip()  # a scheduler in this process (tests, notebooks)
    m = _ADDRESS.match(address.strip()) if isinstance(address, str) else None
    if m is None or m.group(3) is None or not 0 < int(m.group(3)) < 65536:
        raise ParameterError(f"--scheduler {address!r}: expected the address of a Dask scheduler, "
                             "tcp://HOST:PORT (e.g. tcp://10.0.0.5:8786)")
    return address.strip()

BACKENDS = ("serial", "processes", "dask")


def open_files_needed(backend: str, workers: int, *, local: bool = True) -> int:
    """File descriptors this process needs open at once to run ``workers`` workers on ``backend``.

    Measured with ``ulimit -n`` on ``evtms optimize --backend dask``: a local Dask cluster of 2 workers
    failed at 40 descriptors and ran at 48, of 4 workers failed at 48 and ran at 64, of 8 failed at 96
    (its nanny and worker sockets, pipes and the scheduler's listener); a process pool of 2 ran at 20.
    The figures returned keep a margin of about 1.5 over those (a client of a remote scheduler
    holds a few connections only).
    """
    if backend == "dask":
        return 64 + 16 * workers if local else 64
    if backend == "processes":
        return 32 + 4 * workers
    return 0


#: Address space (``ulimit -v``) a local Dask cluster's processes need each: ``evtms optimize --backend dask``
#: ran at ``ulimit -v 1300000`` (1.24 GiB) and failed at 1000000 (0.95 GiB): "Nanny failed to start", a worker
#: could not start its threads.
DASK_ADDRESS_SPACE_BYTES = 1_300_000 * 1024


def check_limits(backend: str, workers: int | None = None, dask_address: str | None = None, *,
                 serial_possible: bool = True) -> None:
    """The open files (:func:`open_files_needed`) and, for a local Dask cluster, the address space
    (:data:`DASK_ADDRESS_SPACE_BYTES`) of ``workers`` workers on ``backend``, raised when the hard limits
    allow, else one line (:mod:`evtms.core.limits`); commands call it before any work, :class:`Executor`
    before it starts a pool."""
    n = ParallelConfig(backend=backend, workers=workers).worker_count
    what = {"processes": f"a process pool of {n} workers",
            "dask": f"a Dask client of {dask_address}" if dask_address else f"a local Dask cluster of {n} workers"}
    remedy = (f", use fewer {ParallelConfig.label('workers')} or {ParallelConfig.setting('backend', 'serial')}"
              if serial_possible else f" or use fewer {ParallelConfig.label('workers')}")
    ensure_open_files(open_files_needed(backend, n, local=not dask_address), what.get(backend, ""), remedy)
    if backend == "dask" and not dask_address:
        ensure_address_space(DASK_ADDRESS_SPACE_BYTES, what["dask"],
                             f" or {ParallelConfig.setting('backend', 'serial')}" if serial_possible else "")


@dataclasses.dataclass(frozen=True)
class ParallelConfig(ParameterSet):
    """Where the simulations of a sweep or optimisation run.

    Parameters
    ----------
    backend : {"serial", "processes", "dask"}
        ``processes``: a local process pool; ``dask``: a Dask distributed
        cluster (a local one unless an address is given).
    workers : int, optional
        Worker processes (default: CPU count).
    """

    backend: str = param("processes", unit="", choices=BACKENDS, flag="--backend",
                         help="where the simulations run: in this process, a local process pool, or Dask",
                         source="evtms choice")
    workers: int | None = param(None, unit="", bounds=(1, 256), integer=True, optional=True, flag="--workers",
                                metavar="N", help="worker processes (default: all cores)", source="evtms choice")

    @property
    def worker_count(self) -> int:
        """Workers used: ``workers`` or the CPU count."""
        return self.workers or os.cpu_count() or 1


def summary_of(scenario, thermal: Any = None) -> dict:
    """``simulate(scenario).summary`` (picklable top-level function for workers)."""
    return simulate(scenario, thermal=thermal).summary


def summaries_of(scenarios: Sequence[Any], threads: int | None = None, thermal: Any = None) -> list[dict]:
    """``[summary_of(s, thermal) for s in scenarios]`` in compiled batches
    (:func:`evtms.model.simulation.simulate_many`; the batch form of :func:`summary_of`)."""
    return [r.summary for r in simulate_many(scenarios, thermal=thermal, threads=threads)]


def with_batch(fn: Callable[[Any], Any], batch: Callable[..., list]) -> Callable[[Any], Any]:
    """Give ``fn`` its batch form: ``batch(items, threads)`` returns ``[fn(item) for item in items]``.

    :meth:`Executor.map` then sends batches, not single items (``threads`` is ``None`` for the call in
    this process, which may use every core, and 1 on a worker, where the workers share the cores).
    Returns ``fn``.
    """
    fn.batch = batch
    return fn


with_batch(summary_of, summaries_of)


@dataclasses.dataclass(frozen=True)
class SummaryOf:
    """:func:`summary_of` with the thermal parameters fixed (picklable), with its batch form."""

    #: As :func:`evtms.simulate`'s ``thermal`` (``None``: the car's own set).
    thermal: Any = None

    def __call__(self, scenario) -> dict:
        return summary_of(scenario, self.thermal)

    def batch(self, scenarios: Sequence[Any], threads: int | None = None) -> list[dict]:
        """``[self(s) for s in scenarios]`` in compiled batches (:func:`summaries_of`)."""
        return summaries_of(scenarios, threads=threads, thermal=self.thermal)


def _call(args):
    fn, item = args
    return fn(item)


def _call_batch(args):
    """A worker's batch: ``fn.batch(items)`` on one thread."""
    fn, items = args
    return fn.batch(items, threads=1)


class Executor:
    """One pool of workers for many maps (a context manager).

    The process pool or Dask cluster starts at the first :meth:`map` that
    has more than one item and lives until :meth:`close`, so a genetic
    algorithm pays for it once, not once per generation.

    Parameters
    ----------
    backend : {"serial", "processes", "dask"}
        See :class:`ParallelConfig`.
    workers : int, optional
        Worker processes (default: CPU count).
    dask_address : str, optional
        Address of a running Dask scheduler (``dask`` backend); ``None``
        starts a local cluster.
    """

    def __init__(self, backend: str = "processes", workers: int | None = None, dask_address: str | None = None):
        self.config = ParallelConfig(backend=backend, workers=workers)
        self.dask_address = dask_address
        self._pool: ProcessPoolExecutor | None = None
        self._client = None
        self._cluster = None

    def __enter__(self) -> "Executor":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Shut the pool (or the Dask client and cluster) down."""
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None
        if self._client is not None:
            self._client.close()
            self._client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None

    def _serial(self, n_items: int) -> bool:
        backend = self.config.backend
        return backend == "serial" or n_items <= 1 or (backend == "processes" and self.config.worker_count == 1)

    def _dask_client(self):
        if self._client is None:
            try:
                from distributed import Client, LocalCluster
            except ImportError:  # pragma: no cover - dask is in the pinned environment
                raise ParameterError("--backend dask needs the 'dask[distributed]' package") from None
            check_limits("dask", self.config.worker_count, self.dask_address)
            if self.dask_address:
                address = check_scheduler_address(self.dask_address)
                try:
                    self._client = Client(address, timeout=SCHEDULER_CONNECT_TIMEOUT_SECONDS)
                except Exception as exc:  # refused, timed out, not a Dask scheduler (a web server's reply), ...
                    raise ParameterError(
                        f"--scheduler {address}: no Dask scheduler answered within "
                        f"{SCHEDULER_CONNECT_TIMEOUT_SECONDS:g} s ({type(exc).__name__}); is it running there?") from None
            else:
                self._cluster = LocalCluster(n_workers=self.config.worker_count, threads_per_worker=1,
                                             processes=True, dashboard_address=":0")
                self._client = Client(self._cluster)
        return self._client

    def completed(self, futures):
        """Yield Dask futures as they finish; stop with one line if the cluster has had no worker for
        :data:`WORKERS_LOST_TIMEOUT_SECONDS` (a lost cluster would otherwise wait for ever)."""
        from distributed import wait

        client = self._dask_client()
        pending = set(futures)
        total = len(pending)
        without = 0.0
        while pending:
            try:
                done, pending = wait(pending, timeout=_WATCH_SECONDS, return_when="FIRST_COMPLETED")
            except TimeoutError:
                done = set()
            for f in done:
                yield f
            if done or not pending:
                without = 0.0
                continue
            if client.scheduler_info().get("workers"):
                without = 0.0
                continue
            without += _WATCH_SECONDS
            if without >= WORKERS_LOST_TIMEOUT_SECONDS:
                client.cancel(list(pending))
                where = self.dask_address or "the local cluster"
                raise ParameterError(f"Dask: {where} has had no worker for {WORKERS_LOST_TIMEOUT_SECONDS:g} s; "
                                     f"{total - len(pending)} of {total} tasks finished (finished rows are kept)")

    def map(self, fn: Callable[[Any], Any], items: Sequence[Any] | Iterable[Any], *, progress: bool = False,
            description: str = "") -> list:
        """Apply ``fn`` (a picklable top-level function) to every item; results in input order.

        A function with a batch form (:func:`with_batch`; also a callable object with a ``batch`` method)
        runs in batches: in this process one call of ``fn.batch(items, threads=None)``, on workers the
        items dealt out round-robin, one batch per worker.
        """
        items = list(items)
        if callable(getattr(fn, "batch", None)) and items:
            return self._map_batches(fn, items, progress, description)
        bar = None
        if progress:
            from tqdm.auto import tqdm

            bar = tqdm(total=len(items), desc=description or "simulations", leave=False)
        try:
            if self._serial(len(items)):
                out = []
                for it in items:
                    out.append(fn(it))
                    if bar is not None:
                        bar.update(1)
                return out
            if self.config.backend == "processes":
                n = self.config.worker_count
                if self._pool is None:
                    check_limits("processes", n)
                    self._pool = ProcessPoolExecutor(max_workers=n)
                out = []
                chunk = max(1, len(items) // (4 * n))
                for r in self._pool.map(_call, [(fn, it) for it in items], chunksize=chunk):
                    out.append(r)
                    if bar is not None:
                        bar.update(1)
                return out
            client = self._dask_client()
            futures = client.map(fn, items, pure=False)
            for _ in self.completed(futures):
                if bar is not None:
                    bar.update(1)
            return list(client.gather(futures))
        finally:
            if bar is not None:
                bar.close()

    def _map_batches(self, fn, items: list, progress: bool, description: str) -> list:
        n = self.config.worker_count
        if self.config.backend == "serial" or n == 1 or len(items) == 1:
            n = 1
        batches = [items[k::n] for k in range(min(n, len(items)))]  # round-robin: long and short runs mixed
        bar = None
        if progress:
            from tqdm.auto import tqdm

            bar = tqdm(total=len(items), desc=description or "simulations", leave=False)
        try:
            if len(batches) == 1:
                parts = [fn.batch(items, threads=None)]
            elif self.config.backend == "processes":
                if self._pool is None:
                    check_limits("processes", n)
                    self._pool = ProcessPoolExecutor(max_workers=n)
                parts = list(self._pool.map(_call_batch, [(fn, b) for b in batches]))
            else:
                client = self._dask_client()
                futures = client.map(_call_batch, [(fn, b) for b in batches], pure=False)
                for _ in self.completed(futures):
                    pass
                parts = list(client.gather(futures))
            out: list = [None] * len(items)
            for k, part in enumerate(parts):
                if len(part) != len(batches[k]):
                    raise ValueError(f"{fn!r}: its batch form returned {len(part)} results for {len(batches[k])} items")
                out[k::n] = part
            if bar is not None:
                bar.update(len(items))
            return out
        finally:
            if bar is not None:
                bar.close()


def map_parallel(
    fn: Callable[[Any], Any],
    items: Sequence[Any] | Iterable[Any],
    *,
    backend: str = "processes",
    workers: int | None = None,
    dask_address: str | None = None,
    progress: bool = False,
    description: str = "",
    executor: Executor | None = None,
) -> list:
    """Apply ``fn`` to every item and return the results in order (on ``executor``, or one :class:`Executor` for the call).

    Parameters
    ----------
    fn : callable
        A picklable top-level function (e.g. :func:`summary_of`).
    items : sequence
        Inputs (e.g. :class:`evtms.Scenario` objects).
    backend : {"serial", "processes", "dask"}
        ``processes`` uses a local process pool; ``dask`` submits to a Dask
        distributed cluster at ``dask_address`` (or a local one if ``None``).
    workers : int, optional
        Worker processes for ``processes`` and a local Dask cluster (default: CPU count).
    progress : bool
        Show a tqdm progress bar.
    executor : Executor, optional
        An open executor to run on (several maps share its workers); ``backend``, ``workers`` and
        ``dask_address`` are then not used.
    """
    if executor is not None:
        return executor.map(fn, items, progress=progress, description=description)
    with Executor(backend, workers, dask_address) as own:
        return own.map(fn, items, progress=progress, description=description)
