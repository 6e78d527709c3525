"""Calibration to the paper as an inverse problem, and the named thermal parameter sets.

The estimated thermal parameters (:func:`evtms.studies.uncertainty.uncertain_inputs`)
are fitted, inside their plausible ranges, to the paper's reported numbers
(:data:`TARGETS`).  Each target contributes a relative residual

* ``=``/``≈`` values: ``r = (model − paper) / |paper|``;
* bounds (``> x``): ``r = min(0, (model − x) / |x|)`` (``< x``: ``max(0, ...)``),
  so a bound costs only when it is violated;

and the objective is ``Σ wᵢ rᵢ²`` with the weights of :data:`TARGETS`
(documented there).  The optimiser is SciPy's differential evolution over
the inputs that matter for the targets (Morris screening, stored in
``data/uncertainty``), the others at their estimates.

The result ships as the named parameter set ``"paper-calibrated"``
(``paper_calibrated.json`` of the package data, ``evtms/data/``: the changed
values, the residual of every target, optimiser settings and seed).  It is never
the default: select it with ``evtms.simulate(scenario, thermal="paper-calibrated")`` or
``evtms simulate --parameters paper-calibrated``.  ``"estimates"`` names the
default set.

:func:`run_calibration` redoes the fit and returns the record (``evtms calibrate``
writes it; a few minutes on 2 cores; settings :class:`CalibrationConfig`).
"""
from __future__ import annotations

import dataclasses
import math
import sys
import time
from pathlib import Path
from typing import Any, Mapping, NamedTuple, Sequence

import numpy as np
import pandas as pd

from evtms.core import paper
from evtms.core.parameters import ParameterError, ParameterSet, param
from evtms.model.parameter_sets import calibrated_mapping, load_calibration
from evtms.model.parallel import Executor
from evtms.model.scenario import Scenario
from evtms.model.simulation import simulate_many
from evtms.studies.gsa import DATA_DIR as GSA_DIR
from evtms.studies.gsa import default_out_dir as gsa_out_dir
from evtms.studies.gsa import OUTPUTS
from evtms.studies.gsa import evaluate, evaluate_many
from evtms.studies.gsa import morris_indices as morris
from evtms.studies.gsa import select_influential
from evtms.studies.uncertainty import thermal_mapping
from evtms.studies.uncertainty import uncertain_inputs

__all__ = ["Target", "TARGETS", "CalibrationConfig", "residuals", "objective", "residual_table",
           "calibrate", "calibration_inputs", "run_calibration", "SUBSETS", "subset_table", "s2_optimum",
           "changed_parameters"]


_STORED = "evtms choice (the stored paper-calibrated set)"


class Target(NamedTuple):
    """One paper number the calibration aims at."""

    output: str
    """Key of :data:`evtms.studies.gsa.OUTPUTS`."""
    paper_name: str
    """Key of :data:`evtms.core.paper.NUMBERS`."""
    factor: float
    """Paper unit → output unit (shares: 100)."""
    weight: float

    @property
    def value(self) -> float:
        """The paper's number in the output's unit."""
        return paper.value(self.paper_name) * self.factor

    @property
    def relation(self) -> str:
        return paper.get(self.paper_name).relation


#: Calibration targets with their weights.  Every target weighs 1 (relative residuals, so a 10 % miss counts the
#: same everywhere), except the S1 and S2 heat-pump powers, which weigh 0.5 each: with S0 they state one result
#: (the savings of WHR) twice, as powers and as shares, and together they weigh as much as S0.  The no-TMS range
#: (powertrain only) and the S2 optimum location are reported by :func:`residual_table`, not fitted.
TARGETS: tuple[Target, ...] = (
    Target("range_reduction_summer_percent", "range_reduction_summer_percent", 1.0, 1.0),
    Target("range_reduction_winter_percent", "range_reduction_winter_percent", 1.0, 1.0),
    Target("pwr_tms_summer_watts", "pwr_tms_summer_min_watts", 1.0, 1.0),
    Target("compressor_share_summer_percent", "compressor_share_summer_min", 100.0, 1.0),
    Target("ptc_share_winter_percent", "ptc_share_winter_min", 100.0, 1.0),
    Target("shell_share_winter_percent", "shell_share_winter_min", 100.0, 1.0),
    Target("pwr_heat_pump_s0_watts", "pwr_heat_pump_s0_watts", 1.0, 1.0),
    Target("pwr_heat_pump_s1_watts", "pwr_heat_pump_s1_watts", 1.0, 0.5),
    Target("pwr_heat_pump_s2_watts", "pwr_heat_pump_s2_watts", 1.0, 0.5),
)


@dataclasses.dataclass(frozen=True)
class CalibrationConfig(ParameterSet):
    """Settings of the calibration (defaults: the stored paper-calibrated set's)."""

    popsize: int = param(6, unit="", bounds=(1, 1000), integer=True, flag="--popsize", metavar="N",
                         help="differential evolution population per fitted input", source=_STORED)
    maxiter: int = param(20, unit="", bounds=(1, 100000), integer=True, flag="--maxiter", metavar="N",
                         help="differential evolution generations of the fit to all targets", source=_STORED)
    seed: int = param(2025, unit="", bounds=(0, 2**32 - 1), integer=True, flag="--seed", metavar="N",
                      help="seed of differential evolution", source=_STORED)
    max_inputs: int = param(14, unit="", bounds=(1, 1000), integer=True, flag="--max-inputs", metavar="N",
                            help="most inputs fitted (those the Morris screening ranks first)", source=_STORED)
    subset_maxiter: int = param(10, unit="", bounds=(0, 100000), integer=True, flag="--subset-maxiter", metavar="N",
                                help="generations of each subset fit (SUBSETS); 0 skips them", source=_STORED)


def residuals(outputs: Mapping[str, float], targets: Sequence[Target] = TARGETS) -> dict[str, float]:
    """Relative residual of every target (see the module docstring); NaN outputs give NaN."""
    out = {}
    for t in targets:
        y, v = float(outputs[t.output]), t.value
        r = (y - v) / abs(v)
        if t.relation == ">":
            r = min(0.0, r)
        elif t.relation == "<":
            r = max(0.0, r)
        out[t.output] = r
    return out


def objective(outputs: Mapping[str, float], targets: Sequence[Target] = TARGETS) -> float:
    """``Σ wᵢ rᵢ²`` (infinite if an output is not finite)."""
    r = residuals(outputs, targets)
    total = sum(t.weight * r[t.output] ** 2 for t in targets)
    return total if math.isfinite(total) else math.inf


# --------------------------------------------------------------------------- the fit


def _inputs(keys: Sequence[str]):
    by_key = {u.key: u for u in uncertain_inputs()}
    unknown = [k for k in keys if k not in by_key]
    if unknown:
        raise ParameterError(f"calibration: not an uncertain input: {', '.join(unknown)}")
    return [by_key[k] for k in keys]


def _point_mapping(unit_point: Sequence[float], keys: tuple[str, ...]) -> dict:
    inputs = _inputs(keys)
    values = [u.low + float(np.clip(z, 0.0, 1.0)) * (u.high - u.low) for u, z in zip(inputs, unit_point)]
    return thermal_mapping(values, inputs)


def _cost(unit_point: np.ndarray, keys: tuple[str, ...], target_names: tuple[str, ...]) -> float:
    """Objective of a point in the unit cube of ``keys`` (picklable worker function)."""
    targets = [t for t in TARGETS if t.output in target_names]
    try:
        return objective(evaluate(_point_mapping(unit_point, keys), outputs=target_names), targets)
    except ParameterError:
        return math.inf


@dataclasses.dataclass(frozen=True)
class _Cost:
    """:func:`_cost` of ``keys`` and ``target_names`` as a picklable callable with a batch form: the points
    of a population run their simulations in one compiled batch (:func:`evtms.studies.gsa.evaluate_many`)."""

    keys: tuple[str, ...]
    target_names: tuple[str, ...]

    def __call__(self, unit_point: np.ndarray) -> float:
        return _cost(unit_point, self.keys, self.target_names)

    def batch(self, unit_points: Sequence[np.ndarray], threads: int | None = None) -> list[float]:
        """``[self(p) for p in unit_points]``; a batch the model rejects runs point by point."""
        targets = [t for t in TARGETS if t.output in self.target_names]
        try:
            outputs = evaluate_many([_point_mapping(p, self.keys) for p in unit_points], outputs=self.target_names,
                                    threads=threads)
        except ParameterError:
            return [self(p) for p in unit_points]
        return [objective(o, targets) for o in outputs]


class _ExecutorMap:
    """SciPy's ``workers``: ``map(func, population)`` over an :class:`evtms.model.parallel.Executor`, where
    ``func`` is SciPy's wrapper of ``cost`` (passed without extra arguments), so ``cost`` and its batch form
    are mapped."""

    def __init__(self, executor, cost: _Cost):
        self.executor = executor
        self.cost = cost

    def __call__(self, func, iterable):
        return self.executor.map(self.cost, list(iterable))


def calibration_inputs(morris_indices: pd.DataFrame | None = None, threshold: float = 0.1,
                       max_inputs: int = CalibrationConfig.max_inputs, *, gsa_dir: str | Path = GSA_DIR) -> list[str]:
    """Inputs that matter for the calibration targets: Morris μ* ≥ ``threshold`` × the largest of some target.

    ``morris_indices`` default: those of the Morris campaign in ``gsa_dir`` (default: the repository's stored one).
    """
    if morris_indices is None:
        campaign = Path(gsa_dir) / "morris"
        if not (campaign / "campaign.json").is_file():
            raise ParameterError(f"calibration: no Morris campaign in {campaign} (run: evtms gsa morris --out-dir "
                                 f"{Path(gsa_dir)})")
        morris_indices = morris(campaign, outputs=[t.output for t in TARGETS])
    mi = morris_indices[morris_indices["output"].isin([t.output for t in TARGETS])]
    return select_influential(mi, threshold, max_inputs)


def calibrate(keys: Sequence[str], *, targets: Sequence[str] | None = None, seed: int = CalibrationConfig.seed,
              popsize: int = CalibrationConfig.popsize, maxiter: int = CalibrationConfig.maxiter,
              backend: str = "processes", workers: int | None = None, dask_address: str | None = None) -> dict:
    """Fit ``keys`` inside their plausible ranges (differential evolution, then no polish).

    Parameters
    ----------
    keys : sequence of str
        Inputs to fit (``section.name``); the others stay at their estimates.
    targets : sequence of str, optional
        Outputs of :data:`TARGETS` to fit (default: all).
    seed, popsize, maxiter
        Settings of :func:`scipy.optimize.differential_evolution` (population ``popsize`` × len(keys)).

    Returns
    -------
    dict
        ``parameters`` ({section: {name: value}}), ``objective``, ``evaluations`` and the settings.
    """
    from scipy.optimize import differential_evolution

    keys = tuple(keys)
    names = tuple(t.output for t in TARGETS) if targets is None else tuple(targets)
    cost = _Cost(keys, names)
    with Executor(backend, workers, dask_address) as executor:
        res = differential_evolution(cost, [(0.0, 1.0)] * len(keys), seed=seed,
                                     popsize=popsize, maxiter=maxiter, tol=1e-4, polish=False, init="sobol",
                                     updating="deferred", workers=_ExecutorMap(executor, cost))
    mapping = _point_mapping(res.x, keys)
    return {"parameters": mapping, "objective": float(res.fun), "evaluations": int(res.nfev),
            "optimizer": {"method": "scipy.optimize.differential_evolution", "seed": seed, "popsize": popsize,
                          "maxiter": maxiter, "tol": 1e-4, "polish": False, "init": "sobol"},
            "fitted_inputs": list(keys), "targets": list(names)}


def changed_parameters(mapping: Mapping[str, Mapping[str, float]] | None = None) -> pd.DataFrame:
    """Every value the calibration changed: estimate, calibrated value, change, and position in the range.

    ``position_in_range`` is 0 at the low end of the plausible range and 1 at the high end;
    ``change_percent`` is relative to the estimate.
    """
    mapping = calibrated_mapping() if mapping is None else mapping
    by_key = {u.key: u for u in uncertain_inputs()}
    rows = []
    for section, values in mapping.items():
        for name, v in values.items():
            u = by_key[f"{section}.{name}"]
            rows.append({"parameter": u.key, "unit": u.unit, "estimate": u.default, "calibrated": v,
                         "change_percent": 100.0 * (v - u.default) / abs(u.default) if u.default else math.nan,
                         "low": u.low, "high": u.high, "position_in_range": (v - u.low) / (u.high - u.low)})
    return pd.DataFrame(rows).set_index("parameter")


def residual_table(estimates: Mapping[str, float], calibrated: Mapping[str, float]) -> pd.DataFrame:
    """Per target: the paper's statement, the estimates' and the calibrated value, and both residuals.

    ``met`` says whether the calibrated set meets the target (a bound: satisfied; a value: within 5 %).
    """
    r0, r1 = residuals(estimates), residuals(calibrated)
    rows = []
    for t in TARGETS:
        rows.append({"target": t.output, "quantity": OUTPUTS[t.output][0], "paper": str(paper.get(t.paper_name))
                     if t.factor == 1.0 else paper.get(t.paper_name).percent(),
                     "paper_value": t.value, "weight": t.weight, "estimates": float(estimates[t.output]),
                     "calibrated": float(calibrated[t.output]), "residual_estimates_percent": 100.0 * r0[t.output],
                     "residual_calibrated_percent": 100.0 * r1[t.output],
                     "met": bool(abs(r1[t.output]) <= 0.05)})
    return pd.DataFrame(rows).set_index("target")


def run_calibration(config: CalibrationConfig | None = None, *, gsa_dir: str | Path | None = None,
                    backend: str = "processes", workers: int | None = None, dask_address: str | None = None,
                    log=lambda message: print(message, file=sys.stderr)) -> dict:
    """Select the inputs (Morris in ``gsa_dir``), fit them to every target and to each of :data:`SUBSETS`.

    ``gsa_dir`` default: where :func:`evtms.studies.gsa.run_all` writes by default (the user folder); the
    repository's stored campaigns are :data:`evtms.studies.gsa.DATA_DIR`.

    Returns the record ``paper_calibrated.json`` holds: the fit (:func:`calibrate`), the weights, the
    outputs of the estimates and of the calibrated set, the residuals, the subset fits and the wall time.
    ``backend``, ``workers``, ``dask_address``: :class:`evtms.model.parallel.Executor`; ``log`` gets the progress lines.
    """
    config = CalibrationConfig() if config is None else config
    run = {"backend": backend, "workers": workers, "dask_address": dask_address}
    t0 = time.perf_counter()
    keys = calibration_inputs(max_inputs=config.max_inputs, gsa_dir=gsa_out_dir() if gsa_dir is None else gsa_dir)
    fit = calibrate(keys, seed=config.seed, popsize=config.popsize, maxiter=config.maxiter, **run)
    est, cal = evaluate_many([None, fit["parameters"]])
    table = residual_table(est, cal)
    subsets = {}
    for name, outs in (SUBSETS.items() if config.subset_maxiter else ()):
        sub = calibrate(keys, targets=outs, seed=config.seed, popsize=config.popsize, maxiter=config.subset_maxiter,
                        **run)
        res = residuals(evaluate(sub["parameters"], outputs=outs), [t for t in TARGETS if t.output in outs])
        subsets[name] = {"targets": list(outs), "objective": sub["objective"], "evaluations": sub["evaluations"],
                         "residuals_percent": {k: 100.0 * v for k, v in res.items()}}
        log(f"subset {name}: {subsets[name]['residuals_percent']}")
    log(table.to_string())
    log(f"calibration: {fit['evaluations']} evaluations in {time.perf_counter() - t0:.0f} s")
    return {**fit, "weights": {t.output: t.weight for t in TARGETS},
            "residual_definition": "relative: (model - paper)/|paper|; a bound counts only when violated",
            "outputs_calibrated": cal, "outputs_estimates": est,
            "residuals_percent": table["residual_calibrated_percent"].to_dict(), "subsets": subsets,
            "wall_seconds": round(time.perf_counter() - t0)}


#: Subsets of targets fitted on their own, to show which paper numbers can hold together (name → outputs).
SUBSETS: dict[str, tuple[str, ...]] = {
    "summer reduction alone": ("range_reduction_summer_percent",),
    "summer TMS power alone": ("pwr_tms_summer_watts",),
    "summer reduction + TMS power": ("range_reduction_summer_percent", "pwr_tms_summer_watts"),
    "winter reduction alone": ("range_reduction_winter_percent",),
    "winter reduction + S0 heat pump": ("range_reduction_winter_percent", "pwr_heat_pump_s0_watts"),
    "winter reduction + S0 heat pump + PTC share": ("range_reduction_winter_percent", "pwr_heat_pump_s0_watts",
                                                    "ptc_share_winter_percent"),
    "S0, S1 and S2 heat pump": ("pwr_heat_pump_s0_watts", "pwr_heat_pump_s1_watts", "pwr_heat_pump_s2_watts"),
}


def subset_table(record: Mapping | None = None) -> pd.DataFrame:
    """Residuals (%) of the subset fits stored with the calibration: one row per subset and target."""
    record = load_calibration() if record is None else record
    rows = []
    for name, fit in record.get("subsets", {}).items():
        for target, r in fit["residuals_percent"].items():
            rows.append({"subset": name, "target": target, "residual_percent": r,
                         "met": bool(abs(r) <= 5.0)})
    return pd.DataFrame(rows)


def s2_optimum(thermal: Any = None, q_values: Sequence[float] | None = None) -> pd.DataFrame:
    """Mean heat-pump power of S2 over a grid of Q_whr (the paper's bounds), for ``thermal``.

    The paper's optimum is an interior one near :func:`evtms.core.paper.value` ``("q_whr_s2_watts")``.
    """
    if q_values is None:
        q_values = np.linspace(paper.value("q_whr_min_watts"), paper.value("q_whr_max_watts"), 13)
    runs = simulate_many([Scenario(season="winter", whr="S2", q_whr_watts=float(q)) for q in q_values], thermal)
    rows = [{"q_whr_watts": float(q), "pwr_heat_pump_avg_watts": r.summary["pwr_heat_pump_avg_watts"]}
            for q, r in zip(q_values, runs)]
    return pd.DataFrame(rows)


if __name__ == "__main__":  # pragma: no cover
    print("the calibration runs with: evtms calibrate (see evtms calibrate --help)", file=sys.stderr)
    sys.exit(2)
