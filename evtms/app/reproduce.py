"""Run the numbered notebooks with papermill (``evtms reproduce``).

Each notebook is executed in a temporary folder; its executed copy and its figures are moved
into ``<out>/papermill_runs`` and ``<out>/figures`` only when every cell has run, so a failure
leaves nothing half-written there.  The executed copy is normalised before it is written, so
that re-running an unchanged checkout reproduces the committed files byte for byte:

* the injected parameters cell gets the fixed id ``injected-parameters``;
* papermill's and nbclient's per-cell timing metadata (start/end times, durations) and the
  notebook-level start/end time, duration and input/output paths are removed;
* cell durations go to ``<out>/papermill_runs/<name>.timing.txt`` (ignored by git) instead.

``--quick`` runs the notebooks at small budgets into :data:`evtms.core.paths.QUICK_OUT_DIR` (never into the
repository's committed folders), saves each figure as a draft PNG only
(:data:`evtms.core.paths.QUICK_FIGURES_ENV`, :func:`evtms.app.plotting.save`) and runs two notebooks at once
on a machine with two cores or more (``jobs``), the longest of the last run first.

Long cells send their progress bars to the terminal of ``evtms reproduce``, never into the
executed notebook, and draw none when that is not a terminal (:func:`progress_to_terminal`).
"""
from __future__ import annotations

import contextlib
import os
import re
import shutil
import sys
import tempfile
from pathlib import Path

from evtms.core.parameters import ParameterError
from evtms.core.paths import (IN_CHECKOUT, NOTEBOOK_DIR, PACKAGE_DIR, QUICK_FIGURES_ENV, QUICK_OUT_DIR, REPO_ROOT,
                              STAGING_ENV)
from evtms.app.outputs import Terminated, install_signal_handlers, write_output

__all__ = ["REPO_ROOT", "NOTEBOOK_DIR", "NotebookError", "numbered_notebooks", "normalize_executed",
           "run_notebook", "reproduce", "default_jobs", "progress_to_terminal"]

_NUMBERED = re.compile(r"^(\d\d)_.+\.ipynb$")
_ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")
_PROGRESS_ENV = "EVTMS_PROGRESS_TO_TERMINAL"
#: notebook-level papermill metadata kept in executed copies (the rest is run-specific)
_PAPERMILL_KEEP = ("default_parameters", "parameters", "version")
INJECTED_CELL_ID = "injected-parameters"


class NotebookError(ParameterError):
    """A notebook failed under ``evtms reproduce``.

    The message is one line naming the notebook, the cell and the exception, and the path of the
    log file with the full traceback.  It derives from :class:`~evtms.core.parameters.ParameterError`
    so that the command line prints it as that one line.
    """


def numbered_notebooks() -> dict[str, Path]:
    """``{"00": path, ...}`` for every ``notebooks/NN_*.ipynb``."""
    out = {}
    for p in sorted(NOTEBOOK_DIR.glob("*.ipynb")):
        m = _NUMBERED.match(p.name)
        if m:
            out[m.group(1)] = p
    return out


@contextlib.contextmanager
def progress_to_terminal():
    """Send progress bars to a terminal only; yields whether to draw them (``with progress_to_terminal() as bar:``).

    The value is ``True`` only when the stream the bars would go to is a terminal: a script or a
    Python prompt in a terminal draws them; Jupyter, papermill and ``evtms reproduce`` do not (ipykernel
    captures the kernel's own stderr, so it is never a terminal there, and ``evtms reproduce`` shows
    papermill's bar over the cells instead), nor do log files, tests and continuous integration.
    Inside ``evtms reproduce`` stderr goes to the kernel's own stderr, not into the notebook, and
    ``tqdm.auto`` draws text bars, not widgets.
    """
    if os.environ.get(_PROGRESS_ENV) and sys.__stderr__ is not None:
        import tqdm.auto
        import tqdm.std

        # text bars: tqdm.auto would draw a widget into the notebook, not on the terminal
        widget, tqdm.auto.tqdm = tqdm.auto.tqdm, tqdm.std.tqdm
        try:
            with contextlib.redirect_stderr(sys.__stderr__):
                yield _is_terminal(sys.__stderr__)
        finally:
            tqdm.auto.tqdm = widget
    else:
        yield _is_terminal(sys.stderr)


def _is_terminal(stream) -> bool:
    try:
        return bool(stream is not None and stream.isatty())
    except (AttributeError, ValueError):  # a closed or file-less stream
        return False


def normalize_executed(nb) -> list[tuple[int, float, str]]:
    """Strip run-specific metadata and progress-bar output from an executed notebook (in place); return the cell timings.

    Returns ``(cell index, seconds, first source line)`` per code cell.
    """
    meta = nb.metadata.get("papermill", {})
    nb.metadata["papermill"] = {k: meta[k] for k in _PAPERMILL_KEEP if k in meta}
    nb.metadata.pop("widgets", None)  # the state of progress-bar widgets: random ids, not part of the result
    timings = []
    for i, cell in enumerate(nb.cells):
        md = cell.get("metadata", {})
        pm = md.pop("papermill", {})
        md.pop("execution", None)
        tags = md.get("tags")
        if tags == []:
            del md["tags"]
        if tags and "injected-parameters" in tags:
            cell["id"] = INJECTED_CELL_ID
        if cell.get("cell_type") == "code":
            # progress bars (carriage-return stderr streams) carry rates and times: not part of the result
            # and so do widget progress bars (tqdm.auto with ipywidgets installed)
            cell["outputs"] = [o for o in cell.get("outputs", [])
                               if not (o.get("output_type") == "stream" and o.get("name") == "stderr"
                                       and "\r" in "".join(o.get("text", "")))
                               and not _is_widget(o)]
        if cell.get("cell_type") == "code" and pm.get("duration") is not None:
            first = next((line for line in cell.source.splitlines() if line.strip()), "")
            timings.append((i, float(pm["duration"]), first[:60]))
    return timings


def _is_widget(output) -> bool:
    """A display of a Jupyter widget (e.g. a tqdm progress bar drawn with ipywidgets)."""
    return output.get("output_type") == "display_data" and \
        "application/vnd.jupyter.widget-view+json" in output.get("data", {})


@contextlib.contextmanager
def _environment(**values):
    old = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _install(src: Path, dst: Path) -> None:
    """Copy ``src`` to ``dst`` as every output is written (:func:`evtms.app.outputs.write_output`): through a
    temporary file renamed into place, a symbolic link kept (its target replaced), the replaced file's mode kept."""
    dst.parent.mkdir(parents=True, exist_ok=True)

    def copy(f):
        with open(src, "rb") as s:
            shutil.copyfileobj(s, f)
    write_output(dst, copy, binary=True)


def _figures_parameter(figs: Path) -> str:
    """``"figures"`` for the repository's own folder (no machine path in the executed copy)."""
    figs = figs.resolve()
    try:
        return str(figs.relative_to(REPO_ROOT))
    except ValueError:
        return str(figs)


def run_notebook(path: Path, out: Path, quick: bool = False, progress: bool = True) -> Path:
    """Execute one notebook; on success its copy is ``out/papermill_runs/<name>``, figures in ``out/figures``.

    The notebook receives the parameters ``quick`` and ``figures_dir``.  Raises
    :class:`NotebookError` (one line; traceback in a log file) if a cell fails; then nothing
    is written below ``out``.
    """
    path = Path(path)
    out = Path(out)
    runs, figs = out / "papermill_runs", out / "figures"
    work = Path(tempfile.mkdtemp(prefix=f"evtms-{path.stem}-"))
    try:
        return _run_in(work, path, runs, figs, quick, progress)
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _run_in(work: Path, path: Path, runs: Path, figs: Path, quick: bool, progress: bool) -> Path:
    """:func:`run_notebook` in the temporary folder ``work`` (removed by the caller, whatever happens)."""
    import nbformat
    import papermill as pm
    from traitlets.config import Config

    staged_nb, staged_figs = work / path.name, work / "figures"
    staged_figs.mkdir()
    # IPC transport: the kernel and papermill talk over local sockets, not unencrypted TCP
    # (which is what makes ipykernel warn once per notebook); the sockets live in the temporary
    # folder, not in the kernel's working folder (notebooks/, read-only in a read-only checkout)
    config = Config({"KernelManager": {"transport": "ipc", "ip": str(work / "kernel-ipc")}})
    kernel_env = {STAGING_ENV: str(staged_figs), _PROGRESS_ENV: "1"}
    if quick:
        kernel_env[QUICK_FIGURES_ENV] = "1"
    try:
        with _environment(**kernel_env):
            pm.execute_notebook(
                str(path), str(staged_nb),
                parameters={"quick": bool(quick), "figures_dir": _figures_parameter(figs)},
                kernel_name="python3", cwd=str(path.parent), progress_bar=progress, config=config,
            )
    except pm.PapermillExecutionError as exc:
        # the log outlives the working folder: a folder of its own, named in the message
        log = Path(tempfile.mkdtemp(prefix=f"evtms-{path.stem}-log-")) / f"{path.stem}.log"
        with open(log, "w") as f:
            f.write(f"{path.name}: cell {exc.cell_index} (In [{exc.exec_count}])\n\n{exc.source}\n\n"
                    + _ANSI.sub("", "\n".join(exc.traceback)) + "\n")
        evalue = str(exc.evalue).splitlines()[0] if str(exc.evalue) else ""
        raise NotebookError(f"{path.name} failed in cell {exc.cell_index} (In [{exc.exec_count}]): "
                            f"{exc.ename}: {evalue}; traceback in {log}") from None
    nb = nbformat.read(staged_nb, as_version=4)
    timings = normalize_executed(nb)
    nbformat.write(nb, staged_nb)
    timing = work / f"{path.stem}.timing.txt"
    timing.write_text(f"# {path.name} ({'quick' if quick else 'full'}): seconds per code cell\n"
                      + "".join(f"{sec:9.1f}  cell {i:2d}  {src}\n" for i, sec, src in timings)
                      + f"{sum(t[1] for t in timings):9.1f}  total\n")
    for fig in sorted(staged_figs.iterdir()):
        _install(fig, figs / fig.name)
    _install(timing, runs / timing.name)
    target = runs / path.name
    _install(staged_nb, target)
    return target


def default_jobs(quick: bool) -> int:
    """Notebooks run at once by default: two under ``--quick`` where this process may use two cores or more, else one.

    The full run stays one notebook at a time (its long campaigns use every core themselves).
    """
    if not quick:
        return 1
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        cores = os.cpu_count() or 1
    return 2 if cores >= 2 else 1


def _last_seconds(runs: Path, path: Path) -> float:
    """Total cell seconds of ``path``'s last run recorded in ``runs`` (0 when there is none)."""
    try:
        last = (runs / f"{path.stem}.timing.txt").read_text().splitlines()[-1].split()
        return float(last[0]) if last[-1] == "total" else 0.0
    except (OSError, IndexError, ValueError):
        return 0.0


def reproduce(quick: bool = False, only: list[str] | None = None, out: str | Path | None = None,
              jobs: int | None = None) -> list[Path]:
    """Run the numbered notebooks (all, or ``only``) and return the executed copies (in notebook order).

    Parameters
    ----------
    quick : bool
        Small budgets and draft figures; the default ``out`` is then :data:`evtms.core.paths.QUICK_OUT_DIR`,
        and the repository itself is refused (its committed outputs are those of the full run).
    only : list of str, optional
        Notebook numbers to run.
    out : str or Path, optional
        Output root (``out/papermill_runs``, ``out/figures``); default: the repository (full run).
    jobs : int, optional
        Notebooks run at once, each in its own kernel (default :func:`default_jobs`); with more than
        one, the longest of the last run in ``out`` start first and papermill's progress bar is not drawn.

    The notebooks are those of a checkout of the repository: an installed package without one raises
    :class:`~evtms.core.parameters.ParameterError` (one line) before anything runs.
    """
    if not IN_CHECKOUT:
        raise ParameterError(f"no notebooks to run: this evtms ({PACKAGE_DIR}) is installed, not a checkout of the "
                             "repository; reproduce runs in a checkout (make reproduce there)")
    if out is not None and not str(out).strip():
        raise ParameterError("--out: empty folder name; give a folder or leave --out out (default: the repository)")
    if jobs is not None and (isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1):
        raise ParameterError(f"--jobs: {jobs!r} is not a whole number of notebooks at once (1 or more)")
    books = numbered_notebooks()
    if only is not None:
        if any(not str(o).strip() for o in only):
            raise ParameterError(f"--only: empty notebook number; available: {', '.join(books)}")
        wanted = [str(o).strip().zfill(2) for o in only]
        missing = [o for o in wanted if o not in books]
        if missing:
            raise ParameterError(f"--only: no notebook {', '.join(missing)}; available: {', '.join(books)}")
        books = {k: books[k] for k in wanted}
    if out is None:
        out = QUICK_OUT_DIR if quick else REPO_ROOT
    out = Path(out)
    if quick and out.resolve() == REPO_ROOT.resolve():
        raise ParameterError(f"--out: {out} is the repository, whose figures/ and papermill_runs/ are the full run's; "
                             f"quick outputs go elsewhere (default {QUICK_OUT_DIR})")
    jobs = min(default_jobs(quick) if jobs is None else jobs, len(books)) or 1
    mode = "quick" if quick else "full"
    if jobs == 1:
        done = []
        for path in books.values():
            print(f"[evtms reproduce] {path.name} ({mode})", flush=True)
            done.append(run_notebook(path, out, quick=quick))
        return done
    order = sorted(books.values(), key=lambda p: -_last_seconds(out / "papermill_runs", p))
    print(f"[evtms reproduce] {len(order)} notebooks ({mode}), {jobs} at once", flush=True)
    done = _run_parallel(order, out, quick, jobs)
    return [done[p] for p in books.values()]


def _worker(path: Path, out: Path, quick: bool, results) -> None:
    """One notebook in a process of its own; puts ``(path, executed copy or None, error line or None)``."""
    install_signal_handlers()  # SIGTERM stops the kernel and removes the working folder, as in a serial run
    try:
        results.put((str(path), str(run_notebook(path, out, quick=quick, progress=False)), None))
    except (Terminated, KeyboardInterrupt):
        results.put((str(path), None, None))
    except Exception as exc:  # reported by the parent as one line
        results.put((str(path), None, " ".join(str(exc).split()) if isinstance(exc, ParameterError)
                     else f"{path.name}: {type(exc).__name__}: {' '.join(str(exc).split())}"))


def _run_parallel(order: list[Path], out: Path, quick: bool, jobs: int) -> dict[Path, Path]:
    """Run ``order`` with at most ``jobs`` notebooks at once (a process and a kernel each); stop all at the first failure.

    Interrupted (SIGINT, SIGTERM) or failed, the running notebooks are stopped (SIGTERM: each stops its kernel
    and removes its working folder) before the exception propagates; finished notebooks stay installed.
    """
    import multiprocessing
    import queue

    ctx = multiprocessing.get_context("spawn")  # fresh interpreters: each sets its own kernel environment
    results = ctx.Queue()
    pending, running, done = list(order), {}, {}
    mode = "quick" if quick else "full"
    try:
        while pending or running:
            while pending and len(running) < jobs:
                path = pending.pop(0)
                proc = ctx.Process(target=_worker, args=(path, out, quick, results), name=f"evtms-{path.stem}")
                proc.start()
                running[str(path)] = (path, proc)
            try:
                name, target, error = results.get(timeout=1.0)
            except queue.Empty:
                for key, (path, proc) in list(running.items()):
                    if not proc.is_alive() and proc.exitcode != 0:
                        raise NotebookError(f"{path.name}: its process ended with exit code {proc.exitcode}")
                continue
            path, proc = running.pop(name)
            proc.join()
            if error is not None or target is None:
                raise NotebookError(error or f"{path.name}: stopped")
            done[path] = Path(target)
            print(f"[evtms reproduce] {path.name} ({mode}) done", flush=True)
    finally:
        for path, proc in running.values():
            if proc.is_alive():
                proc.terminate()
        for path, proc in running.values():
            proc.join()
    return done
