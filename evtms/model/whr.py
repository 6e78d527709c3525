"""Motor waste-heat recovery (WHR): the strategies' decision variables, their constraints and the fitted rule.

Decision variables (paper, "GA-based optimization setup"): S1 (hysteresis on-off recovery)
θ = [T_on, T_off] in °C; S2 (dual-source recovery) θ = [Q_whr] in W.  Constraints (paper,
"Constraints"): T_amb + ΔT_min ≤ T_on ≤ T_ref, T_amb ≤ T_off ≤ T_on − ΔT_min,
Q_min ≤ Q_whr ≤ Q_max.  They are written here once: :class:`evtms.Scenario` checks a case
against them, the GA (:mod:`evtms.studies.optimize`) penalises and projects onto them.

The rule (``whr_rule.json`` of the package's data, fitted to the WHR map by
:mod:`evtms.studies.whr_map`) gives θ for a cold-start drive from the ambient, the cycle's mean
speed and the trip duration; :func:`rule_parameters` is its lookup, used by ``"auto"`` WHR
parameters of a :class:`~evtms.Scenario`.
"""
from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from evtms.core import paper
from evtms.core.parameters import ParameterError
from evtms.core.paths import data_file

__all__ = [
    "STRATEGIES", "GENE_NAMES", "TEMP_MOTOR_REF_CELSIUS", "HYSTERESIS_MIN_KELVIN", "Q_WHR_BOUNDS_WATTS",
    "RESOLUTION_KELVIN", "RESOLUTION_WATTS", "check_strategy", "check_genes", "s1_bounds", "gene_bounds",
    "constraint_violations", "snap_to_grid", "project", "RULE_FEATURES", "RULE_FORMS", "RULE_FILE_NAME", "RULE_FILE", "rule_design",
    "predict", "load_rule", "rule_parameters",
]

#: Strategies that have decision variables.
STRATEGIES = ("S1", "S2")

#: Gene names per strategy (Scenario field names).
GENE_NAMES = {
    "S1": ("temp_whr_on_celsius", "temp_whr_off_celsius"),
    "S2": ("q_whr_watts",),
}

#: Maximum motor control temperature, upper limit of T_on (paper, "Constraints").
TEMP_MOTOR_REF_CELSIUS = paper.value("temp_whr_max_celsius")
#: Minimum hysteresis T_on − T_off (paper, "Constraints").
HYSTERESIS_MIN_KELVIN = paper.value("whr_hysteresis_min_kelvin")
#: Recovery heat range of S2 (W), paper "Constraints".
Q_WHR_BOUNDS_WATTS = (paper.value("q_whr_min_watts"), paper.value("q_whr_max_watts"))

#: Default gene grid of the projection (the GA's resolution; the rule's output is projected on it).
RESOLUTION_KELVIN = 0.1
RESOLUTION_WATTS = 1.0


def check_strategy(strategy: str) -> str:
    """``strategy`` if it has decision variables, else :class:`ParameterError`."""
    if strategy not in STRATEGIES:
        raise ParameterError(f"strategy: unknown WHR strategy {strategy!r}; allowed: {', '.join(STRATEGIES)}")
    return strategy


def check_genes(strategy: str, genes: Sequence[float]) -> list[float]:
    """The genes as floats, or :class:`ParameterError` when their number or finiteness is wrong."""
    n = len(GENE_NAMES[strategy])
    try:
        values = [float(g) for g in genes]
    except (TypeError, ValueError):
        raise ParameterError(f"genes: expected {n} number(s) for {strategy}, got {genes!r}") from None
    if len(values) != n or not all(math.isfinite(v) for v in values):
        raise ParameterError(f"genes: expected {n} finite number(s) for {strategy} "
                             f"({', '.join(GENE_NAMES[strategy])}), got {genes!r}")
    return values


def s1_bounds(temp_amb_celsius: float, temp_whr_on_celsius: float | None = None) -> list[tuple[float, float]]:
    """Limits of T_on and T_off (°C): [T_amb + ΔT_min, T_ref] and [T_amb, T_on − ΔT_min].

    Without ``temp_whr_on_celsius`` the T_off limit is the box bound T_ref − ΔT_min.
    """
    t_amb = float(temp_amb_celsius)
    if t_amb + HYSTERESIS_MIN_KELVIN > TEMP_MOTOR_REF_CELSIUS:
        raise ParameterError(f"temp_amb_celsius = {t_amb:g} leaves no S1 thresholds below "
                             f"{TEMP_MOTOR_REF_CELSIUS:g} °C")
    t_on = TEMP_MOTOR_REF_CELSIUS if temp_whr_on_celsius is None else float(temp_whr_on_celsius)
    return [(t_amb + HYSTERESIS_MIN_KELVIN, TEMP_MOTOR_REF_CELSIUS), (t_amb, t_on - HYSTERESIS_MIN_KELVIN)]


def gene_bounds(strategy: str, temp_amb_celsius: float) -> list[tuple[float, float]]:
    """Box bounds of each gene (the search box; S1 adds T_off ≤ T_on − ΔT_min).

    Parameters
    ----------
    strategy : {"S1", "S2"}
    temp_amb_celsius : float
        Ambient temperature in °C.

    Returns
    -------
    list of (low, high)
        S1: T_on ∈ [T_amb + ΔT_min, T_ref], T_off ∈ [T_amb, T_ref − ΔT_min] (°C);
        S2: Q_whr ∈ :data:`Q_WHR_BOUNDS_WATTS` (W).
    """
    check_strategy(strategy)
    if strategy == "S2":
        return [tuple(float(b) for b in Q_WHR_BOUNDS_WATTS)]
    return s1_bounds(temp_amb_celsius)


def constraint_violations(strategy: str, genes: Sequence[float], temp_amb_celsius: float) -> np.ndarray:
    """Constraint functions g_k(θ); a gene is feasible when all are ≤ 0.

    Returns
    -------
    numpy.ndarray
        S1 (K): ``[T_amb + ΔT_min − T_on, T_on − T_ref, T_amb − T_off, T_off − (T_on − ΔT_min)]``;
        S2 (W): ``[Q_min − Q_whr, Q_whr − Q_max]``.
    """
    check_strategy(strategy)
    values = check_genes(strategy, genes)
    if strategy == "S2":
        lo, hi = Q_WHR_BOUNDS_WATTS
        (q,) = values
        return np.array([lo - q, q - hi], dtype=float)
    t_on, t_off = values
    (on_lo, on_hi), (off_lo, off_hi) = s1_bounds(temp_amb_celsius, t_on)
    return np.array([on_lo - t_on, t_on - on_hi, off_lo - t_off, t_off - off_hi], dtype=float)


def snap_to_grid(value: float, step: float) -> float:
    """``value`` rounded to a multiple of ``step`` (to 1e-9, so equal genes compare equal)."""
    return round(round(value / step) * step, 9)


def project(strategy: str, genes: Sequence[float], temp_amb_celsius: float, *,
            resolution_kelvin: float = RESOLUTION_KELVIN, resolution_watts: float = RESOLUTION_WATTS
            ) -> tuple[float, ...]:
    """Nearest feasible gene on the gene grid (the point that is simulated).

    The gene is rounded to the grid and clipped to the box of
    :func:`gene_bounds`; for S1, a band narrower than ΔT_min is widened
    symmetrically about its centre (the Euclidean projection onto
    T_on − T_off = ΔT_min) and shifted back inside the box if needed.
    """
    values = check_genes(check_strategy(strategy), genes)
    bounds = gene_bounds(strategy, temp_amb_celsius)
    if strategy == "S2":
        lo, hi = bounds[0]
        return (min(max(snap_to_grid(values[0], resolution_watts), lo), hi),)
    step = resolution_kelvin
    (on_lo, on_hi), (off_lo, off_hi) = bounds
    t_on = min(max(snap_to_grid(values[0], step), on_lo), on_hi)
    t_off = min(max(snap_to_grid(values[1], step), off_lo), off_hi)
    if t_off > t_on - HYSTERESIS_MIN_KELVIN:
        mid = 0.5 * (t_on + t_off)
        t_on = min(max(snap_to_grid(mid + 0.5 * HYSTERESIS_MIN_KELVIN, step), on_lo), on_hi)
        t_off = min(max(t_on - HYSTERESIS_MIN_KELVIN, off_lo), off_hi)
    # same expressions as the Scenario's checks, so rounding cannot make the point infeasible
    t_off = max(min(t_off, t_on - HYSTERESIS_MIN_KELVIN), float(temp_amb_celsius))
    return (t_on, t_off)


# The rule -----------------------------------------------------------------------------
#: Features of the rule, in order (besides the intercept).
RULE_FEATURES = ("temp_amb_celsius", "speed_mean_meters_per_second", "log_trip_duration_seconds")
#: Rule forms: name → feature names after the intercept (``temp_amb_celsius_squared`` = T_amb², ``…_times_…`` products).
RULE_FORMS = {
    "linear": RULE_FEATURES,
    "quadratic": (*RULE_FEATURES, "temp_amb_celsius_squared", "temp_amb_celsius_times_log_trip_duration_seconds"),
}
#: File name of the fitted rule in the package's data.
RULE_FILE_NAME = "whr_rule.json"
#: The rule :func:`load_rule` reads by default.
RULE_FILE = data_file(RULE_FILE_NAME)


def rule_design(temp_amb, speed, trip_seconds, form: str = "linear") -> np.ndarray:
    """Design matrix of the rule: 1, T_amb, v_mean, ln(t_trip) (and T_amb², T_amb ln(t_trip) for ``quadratic``)."""
    t = np.atleast_1d(np.asarray(temp_amb, dtype=float))
    v = np.broadcast_to(np.asarray(speed, dtype=float), t.shape)
    d = np.log(np.broadcast_to(np.asarray(trip_seconds, dtype=float), t.shape))
    cols = [np.ones_like(t), t, v, d]
    if form == "quadratic":
        cols += [t ** 2, t * d]
    elif form != "linear":
        raise ParameterError(f"rule form: unknown {form!r}; allowed: {', '.join(RULE_FORMS)}")
    return np.column_stack(cols)


def predict(rule: dict[str, Any], strategy: str, temp_amb_celsius: float, speed_mean_meters_per_second: float,
            trip_duration_seconds: float) -> dict[str, float]:
    """The rule's genes for a condition, projected onto the feasible set (:func:`project`)."""
    X = rule_design(temp_amb_celsius, speed_mean_meters_per_second, trip_duration_seconds,
                    rule.get("form", "linear"))[0]
    raw = [float(X @ np.asarray(rule["coefficients"][g])) for g in GENE_NAMES[strategy]]
    return dict(zip(GENE_NAMES[strategy], project(strategy, raw, temp_amb_celsius)))


def load_rule(path: str | os.PathLike | None = None) -> dict[str, Any]:
    """The stored rule (default: the package's ``whr_rule.json``), or :class:`ParameterError` naming the command that makes it."""
    path = RULE_FILE if path is None else Path(path)
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        raise ParameterError(f"auto WHR parameters need the fitted rule {path} (made by 'evtms map')") from None


def rule_parameters(strategy: str, temp_amb_celsius: float, cycle: str, repeats: int,
                    rule: dict[str, Any] | None = None) -> dict[str, float]:
    """WHR parameters for a cold-start drive of ``repeats`` laps of ``cycle`` at ``temp_amb_celsius`` from the rule.

    Raises
    ------
    evtms.ParameterError
        ``cycle`` is not in the map (e.g. ``parked``), or the rule file is missing.
    """
    rule = load_rule() if rule is None else rule
    if strategy not in STRATEGIES:
        raise ParameterError(f"auto WHR parameters apply to --whr S1 or S2, not {strategy}")
    feats = rule["cycles"].get(cycle)
    if feats is None:
        raise ParameterError(f"auto WHR parameters: --cycle {cycle} is not in the WHR map; "
                             f"allowed: {', '.join(sorted(rule['cycles']))}")
    return predict(rule, strategy, temp_amb_celsius, feats["speed_mean_meters_per_second"],
                   repeats * feats["lap_duration_seconds"])
