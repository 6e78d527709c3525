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

The rule never extrapolates silently (:func:`rule_choice`): an ambient or a trip
duration outside the cells it was fitted to is clamped to their range, T_on is
kept below the temperature the motor reaches (:func:`temp_whr_on_reachable_celsius`:
the radiator's ramp holds the motor near its start), and where the rule's own
leave-one-condition-out evaluation did worse than S0 (the ``fallback`` cells stored in
the rule file by :func:`evtms.studies.whr_map.write_rule`) the scenario runs S0
instead; each of these is stated in the scenario's ``whr_rule_note``.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from evtms.core import paper
from evtms.components.motor import MotorParameters
from evtms.core.parameters import ParameterError
from evtms.core.paths import data_file

__all__ = [
    "STRATEGIES", "GENE_NAMES", "TEMP_MOTOR_REF_CELSIUS", "HYSTERESIS_MIN_KELVIN", "Q_WHR_BOUNDS_WATTS",
    "RESOLUTION_KELVIN", "RESOLUTION_WATTS", "check_strategy", "check_genes", "s1_bounds", "gene_bounds",
    "constraint_violations", "check_rule_evaluation", "snap_to_grid", "project", "RULE_FEATURES", "RULE_FORMS", "RULE_FILE_NAME", "RULE_FILE", "rule_design",
    "predict", "load_rule", "check_rule", "rule_parameters", "REACHABLE_MARGIN_KELVIN", "temp_whr_on_reachable_celsius",
    "RuleChoice", "rule_domain", "fallback_cell", "rule_choice",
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


#: Margin (K) kept between the rule's T_on and the start of the radiator's ramp: the ramp
#: (MotorParameters ``temp_setpoint_kelvin`` − ``control_band_kelvin``, 72 °C) holds the motor within a
#: fraction of a kelvin above its start on every map drive (≤ 72.3 °C on 8 × WLTC), so a T_on above
#: the start is reached late or never.  1 K: engineering choice, larger than that overshoot.
REACHABLE_MARGIN_KELVIN = 1.0


def temp_whr_on_reachable_celsius(motor: MotorParameters | None = None) -> float:
    """Highest T_on the rule sets (°C): the radiator ramp's start minus :data:`REACHABLE_MARGIN_KELVIN`.

    Below the ramp's start the radiator is off and the motor warms up; above
    it the radiator's pump and fan (:func:`evtms.components.motor.motor_cooling_command`)
    reject the motor's heat, so the motor settles just above the start.
    """
    m = MotorParameters() if motor is None else motor
    return m.temp_setpoint_kelvin - m.control_band_kelvin - 273.15 - REACHABLE_MARGIN_KELVIN


def predict(rule: dict[str, Any], strategy: str, temp_amb_celsius: float, speed_mean_meters_per_second: float,
            trip_duration_seconds: float, *, temp_amb_feasible_celsius: float | None = None) -> dict[str, float]:
    """The rule's genes for a condition, projected onto the feasible set (:func:`project`).

    S1: T_on is kept at or below :func:`temp_whr_on_reachable_celsius` (T_off then
    at most ΔT_min below it), so the rule never asks for a temperature the motor does not reach.
    ``temp_amb_feasible_celsius`` (default ``temp_amb_celsius``): the ambient of the constraints,
    when the rule is evaluated at a clamped ambient.
    """
    t_feasible = temp_amb_celsius if temp_amb_feasible_celsius is None else temp_amb_feasible_celsius
    X = rule_design(temp_amb_celsius, speed_mean_meters_per_second, trip_duration_seconds,
                    rule.get("form", "linear"))[0]
    raw = [float(X @ np.asarray(rule["coefficients"][g])) for g in GENE_NAMES[strategy]]
    if strategy == "S1":
        ceiling = temp_whr_on_reachable_celsius()
        raw[0] = min(raw[0], ceiling)
        raw[1] = min(raw[1], raw[0] - HYSTERESIS_MIN_KELVIN)
    return dict(zip(GENE_NAMES[strategy], project(strategy, raw, t_feasible)))


def load_rule(path: str | os.PathLike | None = None) -> dict[str, Any]:
    """The stored rule (default: the package's ``whr_rule.json``), checked (:func:`check_rule`).

    Raises
    ------
    evtms.ParameterError
        One line: the file is missing (naming the command that makes it), unreadable, not JSON,
        or of the wrong shape (naming the file and what is wrong).
    """
    path = RULE_FILE if path is None else Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ParameterError(f"auto WHR parameters need the fitted rule {path} (made by 'evtms map')") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ParameterError(f"{path}: cannot read the WHR rule ({getattr(exc, 'strerror', None) or exc})") from None
    try:
        rule = json.loads(text)
    except ValueError as exc:
        what = "empty" if not text.strip() else f"not valid JSON ({str(exc).splitlines()[0]})"
        raise ParameterError(f"{path}: the WHR rule is {what}; refit it with 'evtms map --part rule'") from None
    return check_rule(rule, path)


def _finite_numbers(x: Any, n: int | None = None) -> bool:
    return (isinstance(x, list) and (n is None or len(x) == n)
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in x))


def check_rule(rule: Any, path: str | os.PathLike = "rule") -> dict[str, Any]:
    """``rule`` if it has the shape :func:`rule_choice` reads, else :class:`ParameterError` naming ``path`` and the fault.

    A JSON object with ``form`` (optional, one of :data:`RULE_FORMS`), ``coefficients`` (gene → one
    finite number per design column, the genes of at least one strategy), ``cycles`` (cycle →
    ``lap_duration_seconds`` > 0 and ``speed_mean_meters_per_second`` ≥ 0), ``temp_amb_range_celsius``
    (low ≤ high) and, optionally, ``trip_duration_range_seconds``, ``grid``, ``fallback`` and
    ``evaluation_sha256`` (:func:`check_rule_evaluation`).
    """
    def bad(what: str) -> ParameterError:
        return ParameterError(f"{path}: {what}; refit it with 'evtms map --part rule'")

    if not isinstance(rule, dict):
        raise bad(f"the WHR rule is a JSON {type(rule).__name__ if rule is not None else 'null'}, not an object")
    form = rule.get("form", "linear")
    if form not in RULE_FORMS:
        raise bad(f"unknown rule form {form!r}; allowed: {', '.join(RULE_FORMS)}")
    n = 1 + len(RULE_FORMS[form])
    coef = rule.get("coefficients")
    if not isinstance(coef, dict):
        raise bad("'coefficients' is missing or not an object")
    genes = {g for names in GENE_NAMES.values() for g in names}
    for g, c in coef.items():
        if g not in genes:
            raise bad(f"'coefficients' has an unknown gene {g!r}")
        if not _finite_numbers(c, n):
            raise bad(f"'coefficients' of {g}: expected {n} finite numbers ({form} form), got {c!r:.60}")
    if not any(all(g in coef for g in GENE_NAMES[s]) for s in STRATEGIES):
        raise bad(f"'coefficients' holds no strategy's genes ({'; '.join(', '.join(v) for v in GENE_NAMES.values())})")
    cycles = rule.get("cycles")
    if not isinstance(cycles, dict) or not cycles:
        raise bad("'cycles' is missing, empty or not an object")
    for c, f in cycles.items():
        ok = (isinstance(f, dict) and _finite_numbers([f.get("lap_duration_seconds"), f.get("speed_mean_meters_per_second")])
              and f["lap_duration_seconds"] > 0 and f["speed_mean_meters_per_second"] >= 0)
        if not ok:
            raise bad(f"'cycles' of {c}: expected lap_duration_seconds > 0 and speed_mean_meters_per_second >= 0")
    t = rule.get("temp_amb_range_celsius")
    if not _finite_numbers(t, 2) or t[0] > t[1]:
        raise bad("'temp_amb_range_celsius': expected [low, high] with low <= high")
    trips = rule.get("trip_duration_range_seconds", {})
    if not isinstance(trips, dict) or not all(_finite_numbers(v, 2) and 0 < v[0] <= v[1] for v in trips.values()):
        raise bad("'trip_duration_range_seconds': expected cycle -> [low, high] with 0 < low <= high")
    grid = rule.get("grid", {})
    if not isinstance(grid, dict) or not _finite_numbers(grid.get("temp_amb_celsius", [])) \
            or not isinstance(grid.get("trip_duration_seconds", {}), dict) \
            or not all(_finite_numbers(v) for v in grid.get("trip_duration_seconds", {}).values()):
        raise bad("'grid': expected temp_amb_celsius [numbers] and trip_duration_seconds cycle -> [numbers]")
    digest = rule.get("evaluation_sha256", "0" * 64)
    if not (isinstance(digest, str) and len(digest) == 64 and all(c in "0123456789abcdef" for c in digest)):
        raise bad("'evaluation_sha256': expected the SHA-256 of the rule's evaluation as 64 hexadecimal digits")
    fallback = rule.get("fallback", {})
    keys = ("temp_amb_celsius", "trip_duration_seconds", "savings_heat_pump_percent")
    if not isinstance(fallback, dict) or not all(
            isinstance(cells, list) and all(isinstance(c, dict) and isinstance(c.get("cycle"), str)
                                            and _finite_numbers([c.get(k) for k in keys]) for c in cells)
            for cells in fallback.values()):
        raise bad("'fallback': expected strategy -> [cells with cycle, temp_amb_celsius, trip_duration_seconds, "
                  "savings_heat_pump_percent]")
    return rule


def check_rule_evaluation(rule: dict[str, Any], evaluation: bytes, rule_path: str | os.PathLike = "the rule",
                          evaluation_path: str | os.PathLike = "the evaluation") -> None:
    """Check that ``evaluation`` (the bytes of a rule-evaluation table) is the one ``rule`` was fitted with.

    A fit stores the SHA-256 of its evaluation table in the rule (``evaluation_sha256``) and renames the
    table into place before the rule, so an interruption between the two renames leaves a pair that this
    check refuses in one line.  A rule without the digest (written before it was stored) is not checked.
    """
    digest = rule.get("evaluation_sha256")
    if digest is not None and hashlib.sha256(evaluation).hexdigest() != digest:
        raise ParameterError(f"{evaluation_path} is not the evaluation of the WHR rule {rule_path} (a fit "
                             "interrupted between the two files?); refit it with 'evtms map --part rule'")


@dataclasses.dataclass(frozen=True)
class RuleChoice:
    """What the rule decides for one drive (:func:`rule_choice`).

    Attributes
    ----------
    strategy : str
        The strategy to run: the one asked for, or ``"S0"`` where the rule falls back.
    genes : dict
        The rule's genes (empty on a fallback to S0).
    notes : tuple of str
        One sentence per clamp or fallback (empty when the drive lies inside the fitted domain).
    """

    strategy: str
    genes: dict
    notes: tuple = ()

    @property
    def note(self) -> str:
        """The notes joined into one line ('' if none)."""
        return "; ".join(self.notes)


def rule_domain(rule: dict[str, Any], cycle: str) -> dict[str, tuple[float, float]]:
    """Fitted range of the ambient (°C) and of the trip duration on ``cycle`` (s).

    A rule file without ``trip_duration_range_seconds`` (fitted before it was stored) gets
    the map's cold-start trips, 1 to 4 laps.
    """
    lo, hi = rule["temp_amb_range_celsius"]
    trips = rule.get("trip_duration_range_seconds", {}).get(cycle)
    if trips is None:
        lap = rule["cycles"][cycle]["lap_duration_seconds"]
        trips = (lap, 4.0 * lap)
    return {"temp_amb_celsius": (float(lo), float(hi)), "trip_duration_seconds": (float(trips[0]), float(trips[1]))}


def _bracket(values: Sequence[float], x: float) -> set[float]:
    v = sorted(float(a) for a in values)
    below = [a for a in v if a <= x + 1e-9]
    above = [a for a in v if a >= x - 1e-9]
    return {a for a in ((below[-1] if below else None), (above[0] if above else None)) if a is not None}


def fallback_cell(rule: dict[str, Any], strategy: str, cycle: str, temp_amb_celsius: float,
                  trip_duration_seconds: float) -> dict[str, Any] | None:
    """The fallback cell of the rule file whose neighbourhood holds the drive, or ``None``.

    The fallback cells are the map cells where the rule's leave-one-condition-out
    evaluation did worse than S0.  A drive between map cells falls back when any
    of the (up to four) cells bracketing its ambient and trip duration on its cycle
    is a fallback cell (the rule is not trusted next to a cell where it did harm).
    """
    cells = [c for c in rule.get("fallback", {}).get(strategy, []) if c["cycle"] == cycle]
    if not cells:
        return None
    grid = rule.get("grid", {})
    ambients = grid.get("temp_amb_celsius") or sorted({c["temp_amb_celsius"] for c in cells})
    durations = grid.get("trip_duration_seconds", {}).get(cycle) or sorted({c["trip_duration_seconds"] for c in cells})
    near_t = _bracket(ambients, temp_amb_celsius)
    near_d = _bracket(durations, trip_duration_seconds)
    hits = [c for c in cells if any(math.isclose(c["temp_amb_celsius"], t, abs_tol=1e-6) for t in near_t)
            and any(math.isclose(c["trip_duration_seconds"], d, rel_tol=1e-6) for d in near_d)]
    return min(hits, key=lambda c: c["savings_heat_pump_percent"]) if hits else None


def rule_choice(strategy: str, temp_amb_celsius: float, cycle: str, repeats: int,
                rule: dict[str, Any] | None = None, *, fallback: bool = True) -> RuleChoice:
    """The rule's decision for a cold-start drive of ``repeats`` laps of ``cycle`` at ``temp_amb_celsius``.

    The ambient and the trip duration are clamped to the fitted domain
    (:func:`rule_domain`), T_on to what the motor reaches (:func:`predict`),
    and, with ``fallback``, a drive next to a cell where the rule did worse
    than S0 (:func:`fallback_cell`) runs S0.  Every clamp and fallback is a note.

    Raises
    ------
    evtms.ParameterError
        ``strategy`` has no genes, ``cycle`` is not in the map (e.g. ``parked``), or the rule file is missing.
    """
    source = f"{RULE_FILE}" if rule is None else "the rule"
    rule = load_rule() if rule is None else rule
    if strategy not in STRATEGIES:
        raise ParameterError(f"auto WHR parameters apply to Scenario.whr S1 or S2, not {strategy}")
    missing = [g for g in GENE_NAMES[strategy] if g not in rule["coefficients"]]
    if missing:
        raise ParameterError(f"auto WHR parameters: {source} has no coefficients for Scenario.whr={strategy} "
                             f"({', '.join(missing)}); refit it with 'evtms map --part rule'")
    feats = rule["cycles"].get(cycle)
    if feats is None:
        raise ParameterError(f"auto WHR parameters: Scenario.cycle={cycle} is not in the WHR map; "
                             f"allowed: {', '.join(sorted(rule['cycles']))}")
    dom = rule_domain(rule, cycle)
    notes = []
    t_amb = float(temp_amb_celsius)
    t_lo, t_hi = dom["temp_amb_celsius"]
    t_rule = min(max(t_amb, t_lo), t_hi)
    if t_rule != t_amb:
        notes.append(f"ambient {t_amb:g} °C outside the rule's fitted {t_lo:g}…{t_hi:g} °C: rule evaluated at "
                     f"{t_rule:g} °C")
    d = repeats * feats["lap_duration_seconds"]
    d_lo, d_hi = dom["trip_duration_seconds"]
    d_rule = min(max(d, d_lo), d_hi)
    if d_rule != d:
        lap = feats["lap_duration_seconds"]
        notes.append(f"trip of {repeats} laps ({d:g} s) outside the rule's fitted {d_lo / lap:g}…{d_hi / lap:g} laps "
                     f"of {cycle}: rule evaluated at {d_rule / lap:g} laps")
    if fallback:
        cell = fallback_cell(rule, strategy, cycle, t_rule, d_rule)
        if cell is not None:
            notes.append(f"the rule did worse than S0 next to this drive ({cycle}, {cell['temp_amb_celsius']:g} °C, "
                         f"{cell['trip_duration_seconds'] / feats['lap_duration_seconds']:g} laps: "
                         f"{cell['savings_heat_pump_percent']:+.2f} % saving left out): running S0")
            return RuleChoice("S0", {}, tuple(notes))
    genes = predict(rule, strategy, t_rule, feats["speed_mean_meters_per_second"], d_rule,
                    temp_amb_feasible_celsius=t_amb)
    raw_on = None
    if strategy == "S1":
        X = rule_design(t_rule, feats["speed_mean_meters_per_second"], d_rule, rule.get("form", "linear"))[0]
        raw_on = float(X @ np.asarray(rule["coefficients"]["temp_whr_on_celsius"]))
        ceiling = temp_whr_on_reachable_celsius()
        if raw_on > ceiling:
            notes.append(f"rule's T_on {raw_on:.1f} °C above what the motor reaches: held at {ceiling:g} °C")
    return RuleChoice(strategy, genes, tuple(notes))


def rule_parameters(strategy: str, temp_amb_celsius: float, cycle: str, repeats: int,
                    rule: dict[str, Any] | None = None) -> dict[str, float]:
    """The rule's genes for a drive, with the fitted domain's clamps (:func:`rule_choice` without the S0 fallback)."""
    return rule_choice(strategy, temp_amb_celsius, cycle, repeats, rule, fallback=False).genes
