"""Global sensitivity and uncertainty campaigns over the estimated thermal parameters.

Three campaigns, each over the plausible ranges declared beside the
parameters (:func:`evtms.studies.uncertainty.uncertain_inputs`, uniform within each
range):

* ``morris``: Morris elementary-effect screening of every uncertain input
  (SALib, ``num_levels`` 4); μ*, its bootstrap confidence interval and σ;
* ``sobol``: Saltelli/Sobol' sampling of the inputs that Morris finds
  influential (the others at their estimates); first-order and total
  indices with their 95 % bootstrap confidence intervals;
* ``mc``: plain Monte Carlo over *all* uncertain inputs; median and 90 %
  interval of each headline number (:func:`intervals`) and, per paper
  number, inside or outside.

One sample point runs four simulations (summer, winter S0, and winter S1
and S2 at the paper's optimum parameters) and yields :data:`OUTPUTS`; the
points of a batch run their simulations together in compiled batches
(:func:`evaluate_many`, one batch per worker).

A campaign lives in one directory: ``campaign.json`` (method, seed, sample
size, the inputs with their ranges, the package versions), ``samples.csv``
(one row per point, written before any run) and ``results.csv`` (appended
chunk by chunk, so an interrupted campaign resumes where it stopped).  The
runs go through :func:`evtms.model.parallel.Executor` (``serial``, ``processes``
or ``dask``; ``--scheduler ADDRESS`` for a running Dask cluster).  Sample sizes and seed:
:class:`GSAConfig`.  :func:`run_all` writes to the folder it is given, by default
``<evtms.core.paths.user_data_dir()>/uncertainty``; the repository's stored campaigns are
:data:`DATA_DIR` (``data/uncertainty`` of a checkout)::

    evtms gsa all --out-dir data/uncertainty --workers 2      # the stored campaigns, ~13-20 min
    evtms gsa sobol --sobol-n 2048 --scheduler tcp://host:8786  # grow Sobol' on Dask (in the user folder)
"""
from __future__ import annotations

import dataclasses
import io
import json
import math
import sys
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np
import pandas as pd

from evtms.core import paper
from evtms.core.campaign import CampaignLog, package_versions, read_json, read_rows, replace_files, replace_text
from evtms.core.parameters import ParameterError, ParameterSet, param
from evtms.core.paths import DATA_DIR as REPOSITORY_DATA_DIR
from evtms.core.paths import user_data_dir
from evtms.studies.uncertainty import UncertainInput, thermal_mapping, uncertain_inputs
from evtms.model.cosim import ThermalConfig
from evtms.model.parallel import Executor, ParallelConfig, with_batch
from evtms.model.parameter_sets import parameter_set
from evtms.model.scenario import Scenario
from evtms.model.simulation import simulate, simulate_many

__all__ = [
    "OUTPUTS", "NEEDS", "SENSITIVITY_OUTPUTS", "DATA_DIR", "CAMPAIGNS", "GSAConfig", "default_out_dir", "evaluate",
    "evaluate_many",
    "outputs_of", "paper_scenarios", "problem", "run_campaign", "load_campaign", "morris_indices",
    "read_morris_indices", "select_influential", "sobol_indices", "intervals", "check_order", "run_all",
]

#: The repository's stored campaigns (``data/uncertainty`` of a checkout; what the notebooks read).
DATA_DIR = REPOSITORY_DATA_DIR / "uncertainty"
#: The campaigns, in the order :func:`run_all` runs them (Sobol' needs Morris's selection).
CAMPAIGNS = ("morris", "sobol", "mc")

#: Output name → (label, paper number it is compared with, factor from the paper's unit to ours).
OUTPUTS: dict[str, tuple[str, str | None, float]] = {
    "range_reduction_summer_percent": ("summer range reduction (%)", "range_reduction_summer_percent", 1.0),
    "range_reduction_winter_percent": ("winter range reduction (%)", "range_reduction_winter_percent", 1.0),
    "range_reduction_summer_miles": ("summer range reduction (mi)", "range_reduction_summer_min_miles", 1.0),
    "range_reduction_winter_miles": ("winter range reduction (mi)", "range_reduction_winter_min_miles", 1.0),
    "pwr_tms_summer_watts": ("summer mean TMS power (W)", "pwr_tms_summer_min_watts", 1.0),
    "compressor_share_summer_percent": ("summer compressor share (%)", "compressor_share_summer_min", 100.0),
    "pwr_tms_winter_watts": ("winter mean TMS power (W)", None, 1.0),
    "ptc_share_winter_percent": ("winter PTC share (%)", "ptc_share_winter_min", 100.0),
    "shell_share_winter_percent": ("winter shell share of cabin load (%)", "shell_share_winter_min", 100.0),
    "pwr_heat_pump_s0_watts": ("winter heat pump, S0 (W)", "pwr_heat_pump_s0_watts", 1.0),
    "pwr_heat_pump_s1_watts": ("winter heat pump, S1 at paper optimum (W)", "pwr_heat_pump_s1_watts", 1.0),
    "pwr_heat_pump_s2_watts": ("winter heat pump, S2 at paper optimum (W)", "pwr_heat_pump_s2_watts", 1.0),
    "savings_s1_percent": ("S1 heat-pump saving (%)", "savings_s1_percent", 1.0),
    "savings_s2_percent": ("S2 heat-pump saving (%)", "savings_s2_percent", 1.0),
}

#: The outputs of the sensitivity analysis (Morris and Sobol).
SENSITIVITY_OUTPUTS = ("range_reduction_summer_percent", "range_reduction_winter_percent",
                       "compressor_share_summer_percent", "ptc_share_winter_percent", "pwr_heat_pump_s0_watts",
                       "savings_s1_percent", "savings_s2_percent")

#: Points per worker in one batch sent to the workers (a batch's rows are written when it is back).
CHUNK = 16
_STORED = "evtms choice (the stored campaigns in data/uncertainty)"


@dataclasses.dataclass(frozen=True)
class GSAConfig(ParameterSet):
    """Sample sizes, seed and Sobol' input selection of the campaigns (defaults: the stored ones)."""

    morris_trajectories: int = param(40, unit="", bounds=(2, 100000), integer=True, flag="--morris-trajectories",
                                     metavar="N", help="Morris trajectories (inputs + 1 points each)",
                                     source=_STORED)
    sobol_n: int = param(1024, unit="", bounds=(2, 2**20), integer=True, flag="--sobol-n", metavar="N",
                         help="Saltelli base sample N (N x (inputs + 2) points); a larger N grows a stored campaign",
                         source=_STORED)
    mc_n: int = param(2000, unit="", bounds=(2, 10**7), integer=True, flag="--mc-n", metavar="N",
                      help="Monte Carlo points; a larger number grows a stored campaign",
                      source=_STORED)
    seed: int = param(20250513, unit="", bounds=(0, 2**32 - 1), integer=True, flag="--seed", metavar="N",
                      help="seed of the three samplers", source=_STORED)
    max_sobol_inputs: int = param(16, unit="", bounds=(1, 1000), integer=True, flag="--max-sobol-inputs",
                                  metavar="N", help="most inputs Morris passes on to Sobol'", source=_STORED)
    threshold: float = param(0.1, unit="", bounds=(0.0, 1.0), flag="--threshold", metavar="X",
                             help="Morris mu* (relative to the largest of an output) an input needs to enter Sobol'",
                             source=_STORED)


def default_out_dir() -> Path:
    """Where :func:`run_all` writes unless told otherwise: ``<user_data_dir()>/uncertainty``."""
    return user_data_dir() / "uncertainty"


def paper_scenarios():
    """The four scenarios of one sample point: summer, winter S0, S1 and S2 at the paper's optimum."""
    return {
        "summer": Scenario(season="summer"),
        "s0": Scenario(season="winter"),
        "s1": Scenario(season="winter", whr="S1", temp_whr_on_celsius=paper.value("temp_whr_on_s1_celsius"),
                       temp_whr_off_celsius=paper.value("temp_whr_off_s1_celsius")),
        "s2": Scenario(season="winter", whr="S2", q_whr_watts=paper.value("q_whr_s2_watts")),
    }


def _share(part: float, total: float) -> float:
    return 100.0 * part / total if total else math.nan


#: Runs each output needs (of :func:`paper_scenarios`).
NEEDS: dict[str, tuple[str, ...]] = {
    **{k: ("summer",) for k in ("range_reduction_summer_percent", "range_reduction_summer_miles",
                                "pwr_tms_summer_watts", "compressor_share_summer_percent")},
    **{k: ("s0",) for k in ("range_reduction_winter_percent", "range_reduction_winter_miles", "pwr_tms_winter_watts",
                            "ptc_share_winter_percent", "shell_share_winter_percent", "pwr_heat_pump_s0_watts")},
    "pwr_heat_pump_s1_watts": ("s1",), "pwr_heat_pump_s2_watts": ("s2",),
    "savings_s1_percent": ("s0", "s1"), "savings_s2_percent": ("s0", "s2"),
}


def outputs_of(summer: Mapping | None, s0: Mapping | None, s1: Mapping | None, s2: Mapping | None) -> dict[str, float]:
    """:data:`OUTPUTS` from the summaries of the four runs of one point (a run left out: its outputs are NaN)."""
    out = dict.fromkeys(OUTPUTS, math.nan)

    def miles(s):
        return s["range_no_tms_miles"] - s["range_miles"]

    def nan(x):
        return math.nan if x is None else float(x)

    if summer is not None:
        ps = summer["pwr_tms_avg_watts"]
        out.update(range_reduction_summer_percent=nan(summer["range_reduction_percent"]),
                   range_reduction_summer_miles=miles(summer), pwr_tms_summer_watts=ps["total"],
                   compressor_share_summer_percent=_share(ps["compressor"], ps["total"]))
    if s0 is not None:
        pw, lw = s0["pwr_tms_avg_watts"], s0["load_cabin_avg_watts"]
        out.update(range_reduction_winter_percent=nan(s0["range_reduction_percent"]),
                   range_reduction_winter_miles=miles(s0), pwr_tms_winter_watts=pw["total"],
                   ptc_share_winter_percent=_share(pw["ptc"], pw["total"]),
                   shell_share_winter_percent=_share(lw["shell"], lw["total"]),
                   pwr_heat_pump_s0_watts=s0["pwr_heat_pump_avg_watts"])
    for name, s in (("s1", s1), ("s2", s2)):
        if s is not None:
            hp = s["pwr_heat_pump_avg_watts"]
            out[f"pwr_heat_pump_{name}_watts"] = hp
            if s0 is not None:
                hp0 = s0["pwr_heat_pump_avg_watts"]
                out[f"savings_{name}_percent"] = _share(hp0 - hp, hp0)
    return out


def _config_of(thermal: Any) -> ThermalConfig:
    """The configuration of a parameter set: a name, a :class:`ThermalConfig` or overrides of the estimates."""
    if isinstance(thermal, str):
        return parameter_set(thermal)
    return thermal if isinstance(thermal, ThermalConfig) else ThermalConfig.from_mapping(thermal)


def _needed(outputs: Sequence[str] | None) -> set[str]:
    return {run for out in (OUTPUTS if outputs is None else outputs) for run in NEEDS[out]}


def evaluate(thermal: Any = None, outputs: Sequence[str] | None = None) -> dict[str, float]:
    """:data:`OUTPUTS` of one parameter set (four simulations, or only those ``outputs`` need).

    Parameters
    ----------
    thermal : mapping, ThermalConfig or str, optional
        Thermal parameters (overrides of the estimates; ``None``: the estimates), or the name of a
        parameter set (:data:`evtms.studies.calibration.PARAMETER_SETS`).
    outputs : sequence of str, optional
        Outputs wanted (default: all); the others come back NaN.
    """
    config = _config_of(thermal)
    needed = _needed(outputs)
    runs = {k: simulate(s, thermal=config).summary if k in needed else None for k, s in paper_scenarios().items()}
    return outputs_of(runs["summer"], runs["s0"], runs["s1"], runs["s2"])


def evaluate_many(thermals: Sequence[Any], outputs: Sequence[str] | None = None, *,
                  threads: int | None = None) -> list[dict[str, float]]:
    """``[evaluate(t, outputs) for t in thermals]``, the simulations of all points in one compiled batch.

    The runs of every point (:func:`evtms.model.simulation.simulate_many`, each with the point's
    configuration) give the summaries :func:`evaluate` gets from one run at a time (to round-off).

    Parameters
    ----------
    thermals : sequence of mapping, ThermalConfig or str
        One parameter set per point (as for :func:`evaluate`).
    outputs : sequence of str, optional
        Outputs wanted (default: all); the others come back NaN.
    threads : int, optional
        Threads of the batch (:func:`evtms.model.simulation.simulate_many`; default every core).
    """
    configs = [_config_of(t) for t in thermals]
    needed = _needed(outputs)
    scenarios = {k: s for k, s in paper_scenarios().items() if k in needed}
    runs = [(i, k) for i in range(len(configs)) for k in scenarios]
    results = simulate_many([scenarios[k] for _, k in runs], thermal=[configs[i] for i, _ in runs],
                            threads=threads)
    points: list[dict[str, Any]] = [dict.fromkeys(("summer", "s0", "s1", "s2")) for _ in configs]
    for (i, k), r in zip(runs, results):
        points[i][k] = r.summary
    return [outputs_of(p["summer"], p["s0"], p["s1"], p["s2"]) for p in points]


def _evaluate_point(item: tuple[int, dict]) -> dict[str, float]:
    """Worker function: ``(index, overrides)`` → one results row."""
    index, mapping = item
    try:
        row = evaluate(mapping)
    except ParameterError:  # a point whose combination the model rejects (none are known)
        row = {k: math.nan for k in OUTPUTS}
    return {"index": index, **row}


def _evaluate_points(items: Sequence[tuple[int, dict]], threads: int | None = None) -> list[dict[str, float]]:
    """The batch form of :func:`_evaluate_point`: the rows of many points from one compiled batch
    (:func:`evaluate_many`); a batch the model rejects runs point by point, so only its rejected points
    are NaN."""
    try:
        rows = evaluate_many([mapping for _, mapping in items], threads=threads)
    except ParameterError:
        return [_evaluate_point(item) for item in items]
    return [{"index": index, **row} for (index, _), row in zip(items, rows)]


with_batch(_evaluate_point, _evaluate_points)


# --------------------------------------------------------------------------- sampling


def problem(inputs: Sequence[UncertainInput]) -> dict:
    """The SALib problem of ``inputs`` (names ``section.name``, bounds the plausible ranges)."""
    return {"num_vars": len(inputs), "names": [u.key for u in inputs], "bounds": [[u.low, u.high] for u in inputs]}


def _sample(method: str, inputs: Sequence[UncertainInput], size: int, seed: int) -> np.ndarray:
    prob = problem(inputs)
    if method == "morris":
        from SALib.sample import morris

        x = morris.sample(prob, size, num_levels=4, seed=seed)
    elif method == "sobol":
        from SALib.sample import sobol

        x = sobol.sample(prob, size, calc_second_order=False, scramble=True, seed=seed)
    elif method == "mc":
        rng = np.random.default_rng(seed)
        lo = np.array([u.low for u in inputs])
        hi = np.array([u.high for u in inputs])
        x = lo + (hi - lo) * rng.random((size, len(inputs)))
    else:
        raise ParameterError(f"unknown campaign method {method!r}; allowed: morris, sobol, mc")
    return np.asarray(x, dtype=float)


def _versions() -> dict[str, str]:
    return package_versions(("evtms", "SALib", "numpy", "fastsim"))


#: Flag of each design quantity of a campaign (a resume with another value is refused, naming it).
_DESIGN_FLAGS = {"method": "the campaign (morris, sobol, mc)", "seed": "--seed",
                 "size": "--morris-trajectories / --sobol-n / --mc-n",
                 "inputs": "the same inputs (--threshold, --max-sobol-inputs)"}
_SIZE_FLAGS = {"morris": "--morris-trajectories", "sobol": "--sobol-n", "mc": "--mc-n"}


def _index_key(row: dict) -> int:
    x = float(row["index"])
    if not x.is_integer() or x < 0:
        raise ValueError(row["index"])
    return int(x)


def _check_request(method: str, out: Path, size: Any, seed: Any, chunk: Any, limit: Any) -> None:
    """One-line errors for the arguments of :func:`run_campaign`, before anything is created."""
    if method not in CAMPAIGNS:
        raise ParameterError(f"unknown campaign method {method!r}; allowed: {', '.join(CAMPAIGNS)}")

    def whole(name, x, lo, hi=None):
        ok = isinstance(x, (int, np.integer)) and not isinstance(x, bool) and x >= lo and (hi is None or x <= hi)
        if not ok:
            top = "" if hi is None else f", at most {hi}"
            raise ParameterError(f"{name}: expected a whole number of at least {lo}{top}, got {x!r}")

    whole(_SIZE_FLAGS[method], size, 2)
    whole("--seed", seed, 0, 2**32 - 1)
    whole("chunk", chunk, 1)
    if limit is not None:
        whole("limit", limit, 0)
    existing = out.absolute()
    try:
        while not existing.exists() and existing != existing.parent:
            existing = existing.parent
        is_file = existing.exists() and not existing.is_dir()
    except OSError as exc:  # e.g. a name too long
        raise ParameterError(f"{out}: not a usable campaign folder ({exc.strerror})") from None
    if is_file:
        raise ParameterError(f"{out}: {existing} is a file; expected a campaign folder")


def _read_meta(meta_file: Path) -> dict | None:
    """``campaign.json`` checked (``None`` when missing), or a one-line :class:`ParameterError` saying what is wrong."""
    if not meta_file.exists():
        return None
    meta = read_json(meta_file, "campaign description")
    if not isinstance(meta, dict):
        kind = "null" if meta is None else type(meta).__name__
        raise ParameterError(f"{meta_file}: the campaign description is a JSON {kind}, not an object; "
                             f"use another directory")

    def bad(what: str) -> ParameterError:
        return ParameterError(f"{meta_file}: the campaign description {what}; use another directory")

    if meta.get("method") not in CAMPAIGNS:
        raise bad(f"has no known 'method' ({', '.join(CAMPAIGNS)})")
    for k in ("size", "seed", "points"):
        v = meta.get(k)
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise bad(f"has no whole number {k!r}")
    entries = meta.get("inputs")
    fields = ("input", "default", "low", "high", "unit")
    if not isinstance(entries, list) or not entries or not all(
            isinstance(d, dict) and all(f in d for f in fields) and isinstance(d["input"], str)
            and "." in d["input"] for d in entries):
        raise bad(f"has no list of 'inputs' (each with {', '.join(fields)})")
    return meta


def _read_samples(samples_file: Path, columns: Sequence[str], points: int) -> pd.DataFrame:
    """``samples.csv``: ``points`` rows indexed 0.. of finite ``columns``, or a one-line :class:`ParameterError`."""
    def bad(what: str) -> ParameterError:
        return ParameterError(f"{samples_file}: {what}; use another directory")

    try:
        samples = pd.read_csv(samples_file, index_col="index")
    except FileNotFoundError:
        raise bad("missing beside campaign.json") from None
    except (ValueError, pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise bad(f"not a sample table ({str(exc).splitlines()[0] if str(exc) else type(exc).__name__})") from None
    missing = [c for c in columns if c not in samples.columns]
    if missing:
        raise bad(f"has no column {missing[0]}")
    samples = samples[list(columns)]
    if len(samples) != points or not samples.index.equals(pd.RangeIndex(points)):
        raise bad(f"holds {len(samples)} points, not the {points} (indexed 0 to {points - 1}) of campaign.json")
    try:
        values = samples.to_numpy(dtype=float)
    except (TypeError, ValueError):
        raise bad("holds values that are not numbers") from None
    if not np.all(np.isfinite(values)):
        raise bad("holds empty or non-finite values")
    return samples.astype(float)


def _design_mismatch(out: Path, old: Mapping, design: Mapping) -> ParameterError:
    for k in ("method", "seed", "inputs", "size"):
        if old.get(k) != design[k]:
            if k == "inputs":
                what = f"other inputs ({len(old.get('inputs') or [])}, not {len(design['inputs'])})"
                hint = _DESIGN_FLAGS[k]
            else:
                what = f"{k} {old.get(k)}, not {design[k]}"
                flag = _SIZE_FLAGS.get(design["method"]) if k == "size" else _DESIGN_FLAGS[k]
                hint = f"{flag} {old.get(k)}" if k in ("seed", "size") else f"evtms gsa {old.get(k)}"
            return ParameterError(f"{out}: holds a different campaign ({what}); resume it with {hint} "
                                  f"or use another directory")
    return ParameterError(f"{out}: holds a different campaign; use another directory")  # pragma: no cover


def run_campaign(method: str, out_dir: str | Path, *, size: int, seed: int = GSAConfig.seed,
                 inputs: Sequence[UncertainInput] | None = None, backend: str = "processes",
                 workers: int | None = None, dask_address: str | None = None, progress: bool = False,
                 chunk: int | None = None, limit: int | None = None, extra: Mapping | None = None) -> Path:
    """Run (or resume) one campaign and return its directory.

    ``results.csv`` is a campaign log (:class:`evtms.core.campaign.CampaignLog`): the call holds
    ``results.csv.lock`` throughout (a second campaign on the folder is refused in one line), an
    incomplete last row of a killed run is discarded, every row is appended whole, and
    ``campaign.json`` and ``samples.csv`` are replaced whole (never rewritten in place).

    Parameters
    ----------
    method : {"morris", "sobol", "mc"}
        Sampling design.
    out_dir : path
        Campaign directory (created).  If it already holds a campaign with
        the same design, seed and inputs, the rows already in ``results.csv``
        are kept and only the missing points run; a Sobol' or Monte Carlo
        campaign asked for a larger ``size`` grows (its stored sample is the
        start of the larger one).  Another design is refused, naming the flag.
    size : int
        Morris: trajectories; Sobol: base sample N (N·(D+2) points); MC: points (at least 2).
    seed : int
        Seed of the sampler.
    inputs : sequence of UncertainInput, optional
        Inputs to vary (default: all uncertain inputs); the others stay at their estimates.
    backend, workers, dask_address
        Where the runs go (:class:`evtms.model.parallel.Executor`).
    progress : bool
        Show a progress bar over the points.
    chunk : int, optional
        Points per batch sent to the workers (each row is written as soon as its batch is back; an
        interruption loses the batch that runs).  Default: :data:`CHUNK` per worker.
    limit : int, optional
        Stop after this many new points (for tests); the campaign stays resumable.
    extra : mapping, optional
        More metadata for ``campaign.json`` (e.g. how the inputs were selected).
    """
    out = Path(out_dir)
    if chunk is None:
        chunk = 1 if backend == "serial" else CHUNK * ParallelConfig(backend=backend, workers=workers).worker_count
    _check_request(method, out, size, seed, chunk, limit)
    inputs = tuple(uncertain_inputs() if inputs is None else inputs)
    if not inputs:
        raise ParameterError(f"{method}: no inputs to vary")
    out.mkdir(parents=True, exist_ok=True)
    meta = {"method": method, "size": int(size), "seed": int(seed),
            "distribution": "uniform over each plausible range",
            "inputs": [{"input": u.key, "default": u.default, "low": u.low, "high": u.high, "unit": u.unit}
                       for u in inputs],
            "scenarios": {k: s.resolved() for k, s in paper_scenarios().items()},
            "outputs": list(OUTPUTS), **(dict(extra) if extra else {})}
    meta_file, samples_file, results_file = out / "campaign.json", out / "samples.csv", out / "results.csv"
    design = {k: meta[k] for k in ("method", "size", "seed", "inputs")}
    columns = ["index", *OUTPUTS]
    with CampaignLog(results_file, _index_key, float_format="%.10g") as log:
        old = _read_meta(meta_file)
        if old is None and log.rows:  # rows whose sample points are unknown: never counted as done
            raise ParameterError(f"{results_file}: results without the campaign.json they belong to; "
                                 f"use another directory")
        if old is not None and not samples_file.is_file():
            raise ParameterError(f"{out}: campaign.json without samples.csv; use another directory")
        if old is not None and {k: old.get(k) for k in ("method", "seed", "inputs")} != \
                {k: design[k] for k in ("method", "seed", "inputs")}:
            raise _design_mismatch(out, old, design)
        if old is not None:
            x = _read_samples(samples_file, [u.key for u in inputs], old["points"]).to_numpy()
            same = {k: old.get(k) for k in design if k != "size"} == {k: v for k, v in design.items() if k != "size"}
            if same and method in ("sobol", "mc") and size > old["size"]:
                # a larger Saltelli (Sobol' sequence) or Monte Carlo sample starts with the smaller one: grow it
                frame = pd.DataFrame(_sample(method, inputs, size, seed), columns=[u.key for u in inputs])
                frame.index.name = "index"
                text = frame.to_csv(float_format="%.10g")
                head = pd.read_csv(io.StringIO(text), index_col="index").to_numpy()[:len(x)]
                if not np.array_equal(head, x):
                    raise ParameterError(f"{out}: the stored sample is not the start of the larger one")
                x = pd.read_csv(io.StringIO(text), index_col="index").to_numpy()
                old.update(size=int(size), points=int(len(x)), status="running")
                replace_files({samples_file: text, meta_file: json.dumps(old, indent=1, default=float) + "\n"})
            elif {k: old.get(k) for k in design} != design:
                raise _design_mismatch(out, old, design)
        else:
            x = _sample(method, inputs, size, seed)
            frame = pd.DataFrame(x, columns=[u.key for u in inputs])
            frame.index.name = "index"
            text = frame.to_csv(float_format="%.10g")
            x = pd.read_csv(io.StringIO(text), index_col="index").to_numpy()  # the stored (rounded) values run
            # the samples first: a campaign.json always has its samples beside it
            replace_text(samples_file, text)
            replace_text(meta_file, json.dumps({**meta, "points": int(len(x)), "versions": _versions(),
                                                "status": "running"}, indent=1, default=float) + "\n")
        if log.header and log.header != columns:
            raise ParameterError(f"{results_file}: its columns are not this version's outputs; use another directory")
        done = {k for k in log.keys if k < len(x)}
        todo = [i for i in range(len(x)) if i not in done]
        if limit is not None:
            todo = todo[:limit]
        bar = None
        if progress and todo:
            from tqdm.auto import tqdm

            bar = tqdm(total=len(x), initial=len(done), desc=f"{method} campaign")
        try:
            with Executor(backend, workers, dask_address) as executor:
                for start in range(0, len(todo), chunk):
                    part = todo[start:start + chunk]
                    rows = executor.map(_evaluate_point, [(i, thermal_mapping(x[i], inputs)) for i in part])
                    for r in rows:
                        log.append({"index": int(r["index"]), **{k: float(r[k]) for k in OUTPUTS}})
                    if bar is not None:
                        bar.update(len(part))
        finally:
            if bar is not None:
                bar.close()
        complete = all(i in log.keys for i in range(len(x)))
        stored = read_json(meta_file, "campaign description")
        if complete and stored.get("status") != "complete":
            stored["status"] = "complete"
            replace_text(meta_file, json.dumps(stored, indent=1, default=float) + "\n")
    return out


def load_campaign(path: str | Path) -> tuple[dict, pd.DataFrame, pd.DataFrame]:
    """``(metadata, samples, results)`` of a stored campaign, results sorted by point index."""
    path = Path(path)
    meta = _read_meta(path / "campaign.json")
    if meta is None:
        raise ParameterError(f"{path}: no campaign here (campaign.json missing)")
    samples = _read_samples(path / "samples.csv", [d["input"] for d in meta["inputs"]], meta["points"])
    header, lines, _, _ = read_rows(path / "results.csv", _index_key)  # a running campaign's last row may be cut
    if not header:
        header = (",".join(["index", *OUTPUTS]) + "\n").encode()
    results = pd.read_csv(io.BytesIO(header + b"".join(lines)), index_col="index").sort_index()
    missing = [c for c in OUTPUTS if c not in results.columns]
    if missing:
        raise ParameterError(f"{path / 'results.csv'}: has no column {missing[0]}; use another directory")
    try:
        results = results[list(OUTPUTS)].astype(float)  # a column of whole numbers is read as integers
    except (TypeError, ValueError):
        raise ParameterError(f"{path / 'results.csv'}: holds values that are not numbers; "
                             f"use another directory") from None
    return meta, samples, results


# --------------------------------------------------------------------------- analysis


def _inputs_of(meta: Mapping) -> list[UncertainInput]:
    return [UncertainInput(*(d["input"].split(".", 1)), d["default"], d["low"], d["high"], d["unit"], "")
            for d in meta["inputs"]]


def _complete(meta, samples, results) -> None:
    if len(results) != len(samples) or not results.index.equals(samples.index):
        raise ParameterError(f"campaign {meta['method']}: {len(results)} of {len(samples)} points have run; "
                             "resume it first")


def morris_indices(path: str | Path, outputs: Sequence[str] = SENSITIVITY_OUTPUTS, seed: int = 1) -> pd.DataFrame:
    """Morris μ*, its 95 % confidence half-width, μ and σ per (output, input).

    μ* is also given normalised by the largest μ* of its output (``mu_star_relative``).
    """
    from SALib.analyze import morris

    meta, samples, results = load_campaign(path)
    _complete(meta, samples, results)
    prob = problem(_inputs_of(meta))
    frames = []
    for out in outputs:
        y = results[out].to_numpy(dtype=float)
        if not np.all(np.isfinite(y)):
            raise ParameterError(f"morris: output {out} has non-finite values")
        r = morris.analyze(prob, samples.to_numpy(), y, num_levels=4, conf_level=0.95, num_resamples=1000,
                           seed=seed)
        df = pd.DataFrame({"input": prob["names"], "mu_star": r["mu_star"], "mu_star_conf": r["mu_star_conf"],
                           "mu": r["mu"], "sigma": r["sigma"]})
        df["mu_star_relative"] = df["mu_star"] / df["mu_star"].max() if df["mu_star"].max() > 0 else 0.0
        df.insert(0, "output", out)
        frames.append(df)
    return pd.concat(frames, ignore_index=True)


def read_morris_indices(path: str | Path) -> pd.DataFrame:
    """``morris_indices.csv`` (of :func:`run_all`), or a one-line :class:`ParameterError` saying what is wrong."""
    def bad(what: str) -> ParameterError:
        return ParameterError(f"{path}: {what}; rerun the morris campaign")

    try:
        df = pd.read_csv(path)
    except (ValueError, pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise bad(f"not a Morris index table ({reason})") from None
    for c in ("output", "input", "mu_star_relative"):
        if c not in df.columns:
            raise bad(f"has no column {c}")
    rel = pd.to_numeric(df["mu_star_relative"], errors="coerce")
    if df.empty or not np.all(np.isfinite(rel)):
        raise bad("holds no rows or non-finite mu_star_relative")
    return df.assign(mu_star_relative=rel.astype(float), input=df["input"].astype(str))


def select_influential(morris: pd.DataFrame, threshold: float = GSAConfig.threshold,
                       max_inputs: int = GSAConfig.max_sobol_inputs) -> list[str]:
    """Inputs whose μ* reaches ``threshold`` × the largest μ* of some output, most influential first.

    Ranked by their largest relative μ* over the outputs; at most ``max_inputs``.
    """
    best = morris.groupby("input")["mu_star_relative"].max().sort_values(ascending=False)
    return list(best[best >= threshold].index[:max_inputs])


def sobol_indices(path: str | Path, outputs: Sequence[str] = SENSITIVITY_OUTPUTS, seed: int = 1) -> pd.DataFrame:
    """Sobol' first-order (S1) and total (ST) indices with 95 % confidence half-widths per (output, input)."""
    from SALib.analyze import sobol

    meta, samples, results = load_campaign(path)
    _complete(meta, samples, results)
    prob = problem(_inputs_of(meta))
    frames = []
    for out in outputs:
        y = results[out].to_numpy(dtype=float)
        if not np.all(np.isfinite(y)):
            raise ParameterError(f"sobol: output {out} has non-finite values")
        if np.ptp(y) == 0.0:
            r = {k: np.zeros(prob["num_vars"]) for k in ("S1", "S1_conf", "ST", "ST_conf")}
        else:
            r = sobol.analyze(prob, y, calc_second_order=False, conf_level=0.95, num_resamples=1000, seed=seed)
        df = pd.DataFrame({"input": prob["names"], "S1": r["S1"], "S1_conf": r["S1_conf"], "ST": r["ST"],
                           "ST_conf": r["ST_conf"]})
        df.insert(0, "output", out)
        frames.append(df)
    return pd.concat(frames, ignore_index=True)


def _paper_statement(name: str | None, factor: float):
    if name is None:
        return None, math.nan, ""
    pv = paper.get(name)
    return pv, pv.value * factor, pv.relation


def intervals(results: pd.DataFrame, level: float = 0.90) -> pd.DataFrame:
    """Median and central ``level`` interval of every output, with the paper's number and inside/outside.

    A paper value stated as ``=`` or ``≈`` is *inside* when it lies within the
    interval; a bound (``>``/``<``) is *inside* when part of the interval
    satisfies it.  ``fraction_meeting`` is the share of the sample points that
    meet the paper's statement (for ``=``/``≈``: within ±5 % of the value).
    """
    lo_q, hi_q = (1.0 - level) / 2.0, 1.0 - (1.0 - level) / 2.0
    rows = []
    for out, (label, name, factor) in OUTPUTS.items():
        y = results[out].to_numpy(dtype=float)
        y = y[np.isfinite(y)]
        med, lo, hi = (float(np.quantile(y, q)) for q in (0.5, lo_q, hi_q))
        pv, value, rel = _paper_statement(name, factor)
        if pv is None:
            inside, frac, text = "", math.nan, ""
        else:
            text = f"{'' if rel == '=' else rel + ' '}{value:g}"
            if rel == ">":
                ok, frac = hi > value, float(np.mean(y > value))
            elif rel == "<":
                ok, frac = lo < value, float(np.mean(y < value))
            else:
                ok, frac = lo <= value <= hi, float(np.mean(np.abs(y - value) <= 0.05 * abs(value)))
            inside = "inside" if ok else "outside"
        rows.append({"output": out, "quantity": label, "median": med, "low": lo, "high": hi, "paper": text,
                     "paper_value": value, "paper_relation": rel, "paper_in_interval": inside,
                     "fraction_meeting": frac})
    return pd.DataFrame(rows).set_index("output")


# --------------------------------------------------------------------------- stored campaigns


def check_order(out_dir: str | Path, only: Sequence[str] = CAMPAIGNS) -> None:
    """Refuse (one line) Sobol' without a Morris screening in ``out_dir`` or before it in ``only``; nothing is created."""
    unknown = [c for c in only if c not in CAMPAIGNS]
    if unknown:
        raise ParameterError(f"unknown campaign {unknown[0]!r}; allowed: {', '.join(CAMPAIGNS)}")
    out = Path(out_dir)
    if "sobol" in only and "morris" not in only and not (out / "morris_indices.csv").is_file():
        raise ParameterError(f"sobol: no Morris screening in {out} (run the morris campaign there first)")


def run_all(out_dir: str | Path | None = None, config: GSAConfig | None = None, *,
            only: Sequence[str] = CAMPAIGNS, log: Callable[[str], None] = print, **run_kw) -> dict[str, Path]:
    """Morris, then Sobol on the inputs Morris selects, then Monte Carlo; returns the campaign directories.

    Writes the campaigns and ``morris_indices.csv``, ``sobol_indices.csv`` and ``intervals.csv`` to
    ``out_dir`` (default: :func:`default_out_dir`); ``config``: sizes and seed (default: the stored
    campaigns'); ``run_kw``: :func:`run_campaign`'s ``backend``, ``workers``, ``dask_address``, ``progress``.
    """
    import time

    config = GSAConfig() if config is None else config
    out = default_out_dir() if out_dir is None else Path(out_dir)
    check_order(out, only)
    paths = {}
    if "morris" in only:
        t0 = time.perf_counter()
        paths["morris"] = run_campaign("morris", out / "morris", size=config.morris_trajectories, seed=config.seed,
                                       **run_kw)
        replace_text(out / "morris_indices.csv", morris_indices(paths["morris"]).to_csv(index=False, float_format="%.6g"))
        log(f"morris: done in {time.perf_counter() - t0:.0f} s")
    if "sobol" in only:
        t0 = time.perf_counter()
        indices = out / "morris_indices.csv"
        if not indices.is_file():
            raise ParameterError(f"sobol: no Morris screening in {out} (run the morris campaign there first)")
        chosen = select_influential(read_morris_indices(indices), config.threshold, config.max_sobol_inputs)
        by_key = {u.key: u for u in uncertain_inputs()}
        unknown = [k for k in chosen if k not in by_key]
        if unknown:
            raise ParameterError(f"{indices}: names {unknown[0]}, not an uncertain input of this version; "
                                 f"rerun the morris campaign")
        if not chosen:
            raise ParameterError(f"{indices}: no input reaches --threshold {config.threshold:g}; lower it")
        inputs = [by_key[k] for k in chosen]
        extra = {"selection": f"inputs whose Morris mu* reaches {config.threshold:g} x the largest mu* of one of the "
                              f"sensitivity outputs, at most {config.max_sobol_inputs}; the others at their estimates",
                 "second_order": False}
        paths["sobol"] = run_campaign("sobol", out / "sobol", size=config.sobol_n, seed=config.seed, inputs=inputs,
                                      extra=extra, **run_kw)
        replace_text(out / "sobol_indices.csv", sobol_indices(paths["sobol"]).to_csv(index=False, float_format="%.6g"))
        log(f"sobol: {len(inputs)} inputs, done in {time.perf_counter() - t0:.0f} s")
    if "mc" in only:
        t0 = time.perf_counter()
        paths["mc"] = run_campaign("mc", out / "mc", size=config.mc_n, seed=config.seed, **run_kw)
        replace_text(out / "intervals.csv", intervals(load_campaign(paths["mc"])[2]).to_csv(float_format="%.6g"))
        log(f"mc: done in {time.perf_counter() - t0:.0f} s")
    return paths


if __name__ == "__main__":  # pragma: no cover
    print("the campaigns run with: evtms gsa {morris,sobol,mc,all} (see evtms gsa --help)", file=sys.stderr)
    sys.exit(2)
