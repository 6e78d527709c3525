"""Genetic-algorithm optimisation of the winter motor waste-heat-recovery strategies (paper Fig. 7).

Decision variables (paper, "GA-based optimization setup"):

* S1 (hysteresis on-off recovery): θ = [T_on, T_off] in °C,
* S2 (dual-source recovery): θ = [Q_whr] in W.

Objective: the mean power J(θ) of one simulated drive (2 × WLTC Class 3b,
3600 s). By default J is the heat-pump power without the battery PTC
(summary key ``pwr_heat_pump_avg_watts``), the quantity the paper reports in
its WHR comparison; ``objective="pwr_tms_avg_watts.total"`` optimises the total TMS
power instead. The battery PTC does not depend on the WHR strategy, so both
objectives differ by (nearly) a constant and rank candidates the same way;
both are reported. ``objective="pwr_heat_pump_comfort_watts"`` is the power
of the cabin's heat source, the heat-pump power plus the backup heater that
covers whatever the heat pump cannot deliver (its envelope, speed, minimum
off time), plus λ_c × ``unmet_cabin_kelvin_hours``
(:data:`COMFORT_PENALTY_WATTS_PER_KELVIN_HOUR`).  The backup term keeps an
optimum from lowering the heat-pump power by handing heat to the resistive
heater (a pure-WHR S1 phase with a cold motor loop does exactly that); the
penalty turns the paper's "cabin at set point" hard constraint into a cost
(evtms.studies.whr_map).

Constraints (paper, "Constraints"), with the limits read from
:mod:`evtms.model.scenario`:

* S1: T_on ∈ [T_amb + ΔT_min, T_ref], T_off ∈ [T_amb, T_on − ΔT_min],
* S2: Q_whr ∈ ``Scenario.bounds("q_whr_watts")``.

Penalty Ĵ(θ) = J(P(θ)) + Σ_k λ_k max(0, g_k(θ)), where P is the projection
onto the feasible set. An infeasible gene cannot be simulated (the
:class:`~evtms.Scenario` rejects it), so its nearest feasible point is
simulated and the penalty is added on top. Every simulated point is thus
feasible, and the reported optimum is the best simulated point.

The search is DEAP's ``eaSimple`` (tournament selection, elitism, a hall of
fame, fuzzy recombination, see :func:`fuzzy_crossover`, and bounded Gaussian
mutation), with every random draw taken from the GA's own generator seeded
with ``GAConfig.seed``. The toolbox ``map`` simulates the new genes of each
generation in one batch (:func:`evtms.model.simulation.simulate_many`, compiled, on every core), or one
batch per worker of the :class:`evtms.model.parallel.Executor` that lives for the whole
optimisation; identical genes (on a grid of ``GAConfig.resolution_kelvin`` /
``resolution_watts``) are simulated once.
"""
from __future__ import annotations

import dataclasses
import random
import time
from typing import Any, Callable, Sequence

import numpy as np
import pandas as pd

from evtms.core import paper
from evtms.core.parameters import ParameterError, ParameterSet, check_range, param
from evtms.model.cosim import TMS_POWER_COMPONENTS
from evtms.model.parallel import (BACKENDS, Executor, ParallelConfig, SummaryOf, map_parallel, summaries_of,
                                  summary_of)
from evtms.model.scenario import Scenario
from evtms.model.simulation import flat_summary
from evtms.model.whr import (GENE_NAMES, RESOLUTION_KELVIN, RESOLUTION_WATTS, STRATEGIES, check_strategy,
                             constraint_violations, gene_bounds, project, snap_to_grid)

__all__ = [
    "COMFORT_PENALTY_WATTS_PER_KELVIN_HOUR",
    "GAConfig",
    "WHRResult",
    "OBJECTIVES",
    "penalty",
    "project_on_grid",
    "winter_scenario",
    "fuzzy_crossover",
    "optimize_whr",
    "summaries_of_batch",
    "batch_summaries",
    "s2_sweep",
    "optimize_over_ambients",
]

#: λ_c of the objective ``pwr_heat_pump_comfort_watts`` (W of mean power per K h of unmet cabin comfort):
#: large enough that a strategy which saves heat-pump power by under-heating the cabin never wins
#: (0.01 K h more than the best comfortable point costs 100 W, more than any WHR saving per 0.01 K h).
COMFORT_PENALTY_WATTS_PER_KELVIN_HOUR = 1.0e4


def _comfort_objective(s: dict) -> float:
    return (float(s["pwr_heat_pump_avg_watts"]) + float(s["pwr_tms_avg_watts"]["backup_heater"])
            + COMFORT_PENALTY_WATTS_PER_KELVIN_HOUR * float(s.get("unmet_cabin_kelvin_hours") or 0.0))


#: Objective name → function of a simulation summary returning watts.
OBJECTIVES: dict[str, Callable[[dict], float]] = {
    "pwr_heat_pump_avg_watts": lambda s: float(s["pwr_heat_pump_avg_watts"]),
    "pwr_tms_avg_watts.total": lambda s: float(s["pwr_tms_avg_watts"]["total"]),
    "pwr_heat_pump_comfort_watts": _comfort_objective,
}


_GA = "paper, 'Results and discussions' (GA set-up)"
_EST = "evtms choice (the paper does not state it)"


@dataclasses.dataclass(frozen=True)
class GAConfig(ParameterSet):
    """Settings of the genetic algorithm (defaults: the paper's budget).

    Parameters
    ----------
    population : int
        Individuals per generation (paper: 50).
    generations : int
        Generations after the initial population (paper: 40).
    cxpb, mutpb : float
        Crossover and mutation probability of ``eaSimple`` (paper: 0.7, 0.2).
    tournament_size : int, optional
        Individuals per tournament of the tournament selection; ``None``
        (default) takes ``min(3, population)``, see :attr:`tournament`.
    elites : int, optional
        Best individuals carried unchanged into the next generation (elitism);
        ``None`` (default) takes ``min(2, population - 1)``, see :attr:`elitism`.
    seed : int
        Seed of the GA's own random number generator; the same seed gives the
        same run on every backend.
    fuzzy_width : float
        Width d of the triangular distributions of fuzzy recombination, as a
        fraction of the parents' distance.
    mutation_sigma_fraction : float
        Standard deviation of the Gaussian mutation as a fraction of each gene's range.
    mutation_gene_probability : float
        Probability that each gene of a mutated individual is perturbed.
    penalty_watts_per_kelvin : float
        λ of the temperature constraints (S1), W per K of violation.
    penalty_watts_per_watt : float
        λ of the recovery-heat constraints (S2), W per W of violation.
    resolution_kelvin, resolution_watts : float
        Gene grid: genes are rounded to these steps, and identical genes are
        simulated once.
    """

    population: int = param(int(paper.value("ga_population")), unit="", bounds=(2, 100000), integer=True,
                            flag="--population", metavar="N", help="individuals per generation", source=_GA)
    generations: int = param(int(paper.value("ga_generations")), unit="", bounds=(0, 100000), integer=True,
                             flag="--generations", metavar="N", help="generations after the initial population",
                             source=_GA)
    cxpb: float = param(paper.value("ga_crossover_probability"), unit="", bounds=(0.0, 1.0), source=_GA)
    mutpb: float = param(paper.value("ga_mutation_probability"), unit="", bounds=(0.0, 1.0), source=_GA)
    tournament_size: int | None = param(None, unit="", bounds=(1, 100000), integer=True, optional=True,
                                        source=f"{_EST}: min(3, population)")
    elites: int | None = param(None, unit="", bounds=(0, 99999), integer=True, optional=True,
                               source=f"{_EST}: min(2, population - 1)")
    seed: int = param(0, unit="", bounds=(0, 2**32 - 1), integer=True, flag="--seed", metavar="N",
                      help="seed of the GA's random numbers (same seed, same result on every backend)",
                      source="evtms choice")
    fuzzy_width: float = param(0.5, unit="", bounds=(0.0, 10.0),
                               source=f"{_EST}: Voigt et al. (1995) use d = 0.5")
    mutation_sigma_fraction: float = param(0.1, unit="", bounds=(0.0, 1.0), source=_EST)
    mutation_gene_probability: float = param(0.5, unit="", bounds=(0.0, 1.0), source=_EST)
    penalty_watts_per_kelvin: float = param(20.0, unit="W/K", bounds=(0.0, 1e9),
                                            source=f"{_EST}: larger than any slope of J in T_on, T_off")
    penalty_watts_per_watt: float = param(1.0, unit="W/W", bounds=(0.0, 1e9),
                                          source=f"{_EST}: larger than any slope of J in Q_whr")
    resolution_kelvin: float = param(RESOLUTION_KELVIN, unit="K", bounds=(1e-6, 10.0), source=_EST)
    resolution_watts: float = param(RESOLUTION_WATTS, unit="W", bounds=(1e-6, 100.0), source=_EST)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.tournament_size is not None:
            check_range(f"{self.label('tournament_size')} (at most the population)", self.tournament_size,
                        1, self.population)
        if self.elites is not None:
            check_range(f"{self.label('elites')} (below the population)", self.elites, 0, self.population - 1)

    @property
    def tournament(self) -> int:
        """Tournament size used: ``tournament_size`` or ``min(3, population)``."""
        return min(3, self.population) if self.tournament_size is None else self.tournament_size

    @property
    def elitism(self) -> int:
        """Elites used: ``elites`` or ``min(2, population - 1)``."""
        return min(2, self.population - 1) if self.elites is None else self.elites


def penalty(strategy: str, genes: Sequence[float], temp_amb_celsius: float,
            config: GAConfig = GAConfig()) -> float:
    """Penalty Σ_k λ_k max(0, g_k(θ)) in W (g_k: :func:`evtms.model.whr.constraint_violations`); zero exactly for feasible genes."""
    g = np.clip(constraint_violations(strategy, genes, temp_amb_celsius), 0.0, None)
    lam = config.penalty_watts_per_watt if strategy == "S2" else config.penalty_watts_per_kelvin
    return float(lam * g.sum())


def project_on_grid(strategy: str, genes: Sequence[float], temp_amb_celsius: float,
                    config: GAConfig = GAConfig()) -> tuple[float, ...]:
    """:func:`evtms.model.whr.project` on the gene grid of ``config``."""
    return project(strategy, genes, temp_amb_celsius, resolution_kelvin=config.resolution_kelvin,
                   resolution_watts=config.resolution_watts)


def winter_scenario(strategy: str, genes: Sequence[float], temp_amb_celsius: float, cycle: str,
                    repeats: int) -> Scenario:
    """The winter-preset :class:`~evtms.Scenario` of one strategy and gene at ``temp_amb_celsius``."""
    fields = dict(zip(GENE_NAMES[strategy], genes)) if strategy in GENE_NAMES else {}
    return Scenario(season="winter", temp_amb_celsius=float(temp_amb_celsius), cycle=cycle, repeats=repeats,
                    whr=strategy, **fields)


# Variation operators --------------------------------------------------------
def fuzzy_crossover(ind1: list, ind2: list, width: float = 0.5, rng: Any = random) -> tuple[list, list]:
    """Fuzzy recombination (Voigt, Mühlenbein & Cvetković 1995), in place.

    For each gene, each child draws from a triangular distribution centred on
    one parent's value (either parent with probability 1/2) with half-width
    ``width`` × |x1 − x2|. Identical parents give identical children.

    Parameters
    ----------
    ind1, ind2 : list of float
        Parents; modified in place and returned.
    width : float
        Half-width d of the triangles as a fraction of the parents' distance.
    rng : random.Random-like
        Source of random numbers (DEAP's operators use the module :mod:`random`).
    """
    for i, (a, b) in enumerate(zip(ind1, ind2)):
        spread = width * abs(a - b)
        if spread == 0.0:
            continue
        for child in (ind1, ind2):
            centre = a if rng.random() < 0.5 else b
            child[i] = rng.triangular(centre - spread, centre + spread, centre)
    return ind1, ind2


# Results ------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class WHRResult:
    """Outcome of :func:`optimize_whr`.

    Attributes
    ----------
    strategy : str
        ``"S1"`` or ``"S2"``.
    temp_amb_celsius : float
        Ambient temperature (°C).
    objective : str
        Summary key that was minimised.
    config : GAConfig
        Settings used.
    best_genes : dict
        Optimal gene values by Scenario field name (°C or W).
    best_objective_watts : float
        J at the optimum.
    best_summary, baseline_summary : dict
        Simulation summaries of the optimum and of S0 at the same ambient.
    baseline_objective_watts : float
        J of S0 (no recovery).
    generations : pandas.DataFrame
        Per generation: ``nevals``, ``simulations`` and min/mean/max of the
        penalised objective Ĵ (W).
    evaluations : pandas.DataFrame
        Every fitness evaluation: generation, genes, simulated (projected)
        genes, penalty, J, Ĵ, and whether it needed a new simulation.
    wall_time_seconds : float
        Wall-clock time of the optimisation (baseline included).
    simulations : int
        Coupled simulations run by the GA (baseline excluded).
    """

    strategy: str
    temp_amb_celsius: float
    objective: str
    config: GAConfig
    best_genes: dict[str, float]
    best_objective_watts: float
    best_summary: dict[str, Any]
    baseline_objective_watts: float
    baseline_summary: dict[str, Any]
    generations: pd.DataFrame
    evaluations: pd.DataFrame
    wall_time_seconds: float
    simulations: int

    @property
    def savings_percent(self) -> float:
        """Reduction of the objective versus S0 (%)."""
        return 100.0 * (1.0 - self.best_objective_watts / self.baseline_objective_watts)

    @property
    def savings_heat_pump_percent(self) -> float:
        """Reduction of the heat-pump power without PTC versus S0 (%)."""
        return 100.0 * (1.0 - self.best_summary["pwr_heat_pump_avg_watts"]
                        / self.baseline_summary["pwr_heat_pump_avg_watts"])

    @property
    def savings_tms_percent(self) -> float:
        """Reduction of the total TMS power (PTC included) versus S0 (%)."""
        return 100.0 * (1.0 - self.best_summary["pwr_tms_avg_watts"]["total"]
                        / self.baseline_summary["pwr_tms_avg_watts"]["total"])

    @property
    def range_baseline_miles(self) -> float:
        """Driving range with S0 (miles)."""
        return float(self.baseline_summary["range_miles"])

    @property
    def range_best_miles(self) -> float:
        """Driving range at the optimum (miles)."""
        return float(self.best_summary["range_miles"])

    @property
    def range_gain_miles(self) -> float:
        """Range gained versus S0 (miles)."""
        return self.range_best_miles - self.range_baseline_miles

    @property
    def range_gain_percent(self) -> float:
        """Range gained versus S0 (%)."""
        return 100.0 * self.range_gain_miles / self.range_baseline_miles

    def row(self) -> dict[str, Any]:
        """One flat record of the headline numbers (for tables).

        The genes by their Scenario field; S0-versus-optimum pairs as
        ``<quantity>_s0_<unit>`` / ``<quantity>_best_<unit>`` (e.g.
        ``pwr_heat_pump_s0_watts``), the savings and range gains derived from them.
        """
        s, b = self.best_summary, self.baseline_summary
        out: dict[str, Any] = {"strategy": self.strategy, "temp_amb_celsius": self.temp_amb_celsius}
        for name in ("temp_whr_on_celsius", "temp_whr_off_celsius", "q_whr_watts"):
            out[name] = self.best_genes.get(name, np.nan)
        out.update({
            "pwr_heat_pump_s0_watts": b["pwr_heat_pump_avg_watts"],
            "pwr_heat_pump_best_watts": s["pwr_heat_pump_avg_watts"],
            "savings_heat_pump_percent": self.savings_heat_pump_percent,
            "pwr_tms_s0_watts": b["pwr_tms_avg_watts"]["total"],
            "pwr_tms_best_watts": s["pwr_tms_avg_watts"]["total"],
            "savings_tms_percent": self.savings_tms_percent,
            "range_s0_miles": self.range_baseline_miles,
            "range_best_miles": self.range_best_miles,
            "range_gain_miles": self.range_gain_miles,
            "range_gain_percent": self.range_gain_percent,
            "whr_active_seconds": s["whr_active_seconds"],
            "simulations": self.simulations,
            "wall_time_seconds": self.wall_time_seconds,
        })
        return out


def summaries_of_batch(scenarios: Sequence[Scenario], threads: int | None = None) -> list[dict]:
    """``[summary_of(s) for s in scenarios]`` in compiled batches (:func:`evtms.model.parallel.summaries_of`)."""
    return summaries_of(scenarios, threads=threads)


def batch_summaries(scenarios: Sequence[Scenario], executor: Executor) -> list[dict]:
    """The summaries of many scenarios, in order: one compiled batch in this process (its threads on every
    core) on the serial backend or a single worker, else one batch per worker of ``executor`` (one thread
    each), the scenarios dealt out round-robin (:meth:`evtms.model.parallel.Executor.map`)."""
    return executor.map(summary_of, scenarios)


# DEAP plumbing ----------------------------------------------------------------
def _deap_types():
    """DEAP's fitness and individual classes (module-level by DEAP's design; created once)."""
    from deap import base, creator

    if not hasattr(creator, "EvtmsFitnessMin"):
        creator.create("EvtmsFitnessMin", base.Fitness, weights=(-1.0,))
    if not hasattr(creator, "EvtmsIndividual"):
        creator.create("EvtmsIndividual", list, fitness=creator.EvtmsFitnessMin)
    return creator.EvtmsIndividual


class _Evaluator:
    """Memoised, penalised fitness of one optimisation run (parent-side state only)."""

    def __init__(self, strategy, temp_amb_celsius, config, objective, executor, cycle, repeats, bar,
                 evaluate=summary_of):
        self.strategy = strategy
        self.evaluate = evaluate
        self.temp_amb = float(temp_amb_celsius)
        self.config = config
        self.objective = OBJECTIVES[objective]
        self.executor = executor
        self.cycle = cycle
        self.repeats = repeats
        self.bar = bar
        self.cache: dict[tuple[float, ...], dict] = {}
        self.records: list[dict] = []
        self.generation = 0
        self.simulations_per_generation: list[int] = []

    def simulate_many(self, keys: Sequence[tuple[float, ...]]) -> int:
        new = list(dict.fromkeys(k for k in keys if k not in self.cache))
        if new:
            scenarios = [winter_scenario(self.strategy, k, self.temp_amb, self.cycle, self.repeats) for k in new]
            # an evaluation with a batch form (the model itself, summary_of) runs the generation in compiled batches
            summaries = self.executor.map(self.evaluate, scenarios)
            for key, summary in zip(new, summaries):
                self.cache[key] = summary
        return len(new)

    def fitness(self, individual) -> tuple[float]:
        key = project_on_grid(self.strategy, individual, self.temp_amb, self.config)
        simulated = key not in self.cache
        if simulated:
            self.simulate_many([key])
        summary = self.cache[key]
        j = self.objective(summary)
        pen = penalty(self.strategy, individual, self.temp_amb, self.config)
        rec = {"generation": self.generation}
        for name, g, k in zip(GENE_NAMES[self.strategy], individual, key):
            rec[name] = float(g)
            rec[f"{name}_simulated"] = k
        rec.update(penalty_watts=pen, objective_watts=j, penalised_objective_watts=j + pen,
                   pwr_heat_pump_avg_watts=summary["pwr_heat_pump_avg_watts"],
                   **{"pwr_tms_avg_watts.total": summary["pwr_tms_avg_watts"]["total"]},
                   range_miles=summary["range_miles"], whr_active_seconds=summary["whr_active_seconds"],
                   new_simulation=simulated)
        self.records.append(rec)
        return (j + pen,)

    def map(self, fn, individuals) -> list:
        """Toolbox ``map``: simulate the generation's new genes in parallel, then score each individual."""
        individuals = list(individuals)
        keys = [project_on_grid(self.strategy, ind, self.temp_amb, self.config) for ind in individuals]
        fresh = {k for k in keys if k not in self.cache}
        n_new = self.simulate_many(keys)
        start = len(self.records)
        out = [fn(ind) for ind in individuals]
        for rec, key in zip(self.records[start:], keys):
            rec["new_simulation"] = key in fresh
            fresh.discard(key)
        self.simulations_per_generation.append(n_new)
        self.generation += 1
        if self.bar is not None:
            best = min(r["objective_watts"] for r in self.records)
            self.bar.set_postfix(best=f"{best:.1f} W", simulations=len(self.cache), refresh=False)
            self.bar.update(1)
        return out


def _var_and(population: list, toolbox, rng: random.Random, cxpb: float, mutpb: float) -> list:
    """``deap.algorithms.varAnd`` drawing from ``rng``: clone, mate consecutive pairs, mutate."""
    offspring = [toolbox.clone(ind) for ind in population]
    for i in range(1, len(offspring), 2):
        if rng.random() < cxpb:
            offspring[i - 1], offspring[i] = toolbox.mate(offspring[i - 1], offspring[i])
            del offspring[i - 1].fitness.values, offspring[i].fitness.values
    for i in range(len(offspring)):
        if rng.random() < mutpb:
            offspring[i], = toolbox.mutate(offspring[i])
            del offspring[i].fitness.values
    return offspring


def _sel_tournament(rng: random.Random, individuals: list, k: int, tournsize: int) -> list:
    """``deap.tools.selTournament`` drawing from ``rng``: best of ``tournsize`` random picks, ``k`` times."""
    return [max((rng.choice(individuals) for _ in range(tournsize)), key=lambda ind: ind.fitness)
            for _ in range(k)]


def _ea_simple(population: list, toolbox, rng: random.Random, cxpb: float, mutpb: float, ngen: int,
               stats, halloffame):
    """``deap.algorithms.eaSimple`` with the variation drawing from ``rng`` instead of the module :mod:`random`."""
    from deap import tools

    logbook = tools.Logbook()
    logbook.header = ["gen", "nevals"] + stats.fields

    def evaluate(individuals, gen):
        invalid = [ind for ind in individuals if not ind.fitness.valid]
        for ind, fit in zip(invalid, toolbox.map(toolbox.evaluate, invalid)):
            ind.fitness.values = fit
        halloffame.update(individuals)
        logbook.record(gen=gen, nevals=len(invalid), **stats.compile(individuals))

    evaluate(population, 0)
    for gen in range(1, ngen + 1):
        offspring = _var_and(toolbox.select(population, len(population)), toolbox, rng, cxpb, mutpb)
        evaluate(offspring, gen)
        population[:] = offspring
    return population, logbook


def _check_common(strategy, temp_amb_celsius, config, objective, backend):
    check_strategy(strategy)
    if not isinstance(config, GAConfig):
        raise ParameterError("config: expected an evtms.studies.optimize.GAConfig")
    if objective not in OBJECTIVES:
        raise ParameterError(f"objective: unknown objective {objective!r}; allowed: {', '.join(OBJECTIVES)}")
    if backend not in BACKENDS:
        raise ParameterError(f"{ParallelConfig.label('backend')}: unknown backend {backend!r}; "
                             f"allowed: {', '.join(BACKENDS)}")
    lo, hi = Scenario.bounds("temp_amb_celsius")
    check_range(Scenario.label("temp_amb_celsius"), temp_amb_celsius, lo, hi, "°C")


def optimize_whr(
    strategy: str,
    temp_amb_celsius: float = -5.0,
    config: GAConfig = GAConfig(),
    *,
    objective: str = "pwr_heat_pump_avg_watts",
    backend: str = "processes",
    workers: int | None = None,
    progress: bool = True,
    cycle: str = "wltc3b",
    repeats: int = 2,
    executor: Executor | None = None,
    evaluate: Callable[[Scenario], dict] = summary_of,
    thermal: Any = None,
) -> WHRResult:
    """Optimise the parameters of a WHR strategy with a genetic algorithm.

    Parameters
    ----------
    strategy : {"S1", "S2"}
        S1 genes [T_on, T_off] (°C); S2 gene [Q_whr] (W).
    temp_amb_celsius : float
        Winter ambient temperature (°C); paper: −5 °C.
    config : GAConfig
        Budget and operator settings (default: the paper's 50 × 40, cxpb 0.7, mutpb 0.2).
    objective : {"pwr_heat_pump_avg_watts", "pwr_tms_avg_watts.total"}
        Mean power to minimise: heat pump without the battery PTC (paper's
        WHR comparison, default) or total TMS power. The PTC does not depend
        on the WHR strategy, so both give the same ordering.
    backend : {"processes", "serial", "dask"}
        Where each generation's simulations run (:func:`evtms.model.parallel.map_parallel`).
    workers : int, optional
        Worker processes (default: CPU count).
    progress : bool
        Show a tqdm bar over the generations.
    cycle : str
        Drive cycle; ``repeats`` back to back (paper: 2 × WLTC, 3600 s).
    executor : evtms.model.parallel.Executor, optional
        Pool to run the simulations on (kept open afterwards); by default one
        :class:`~evtms.model.parallel.Executor` of ``backend``/``workers`` is opened
        for the whole optimisation and closed at its end.
    evaluate : callable, optional
        Picklable function Scenario → summary dict scored by ``objective``
        (default :func:`evtms.model.parallel.summary_of`, the whole drive); for a
        warm start, :class:`evtms.studies.steady_state.PeriodicSummary` scores the
        periodic state of a long drive (whole hysteresis cycles; pass
        ``repeats=evtms.studies.steady_state.periodic_laps(cycle)``), which neither
        credits recovery with heat the motor banked before the window nor cuts a
        hysteresis cycle.  An evaluation with a batch form
        (:func:`evtms.model.parallel.with_batch`; both of these have one) runs each generation in
        compiled batches.
    thermal : optional
        The thermal parameters of every drive of the default evaluation (as :func:`evtms.simulate`'s
        ``thermal``: ``"paper-calibrated"``, overrides or a configuration; ``None``: the car's set).
        A custom ``evaluate`` carries its own (e.g. ``PeriodicSummary(thermal=...)``).

    Returns
    -------
    WHRResult

    Notes
    -----
    ``deap.algorithms.eaSimple`` with:

    * initial genes uniform in the box of :func:`gene_bounds` (S1 genes may
      violate T_off ≤ T_on − ΔT_min; the penalty handles them),
    * tournament selection for all but ``config.elitism`` places, which are
      taken by copies of the best individuals; elites are exempt from
      crossover and mutation (elitism), and a ``tools.HallOfFame`` records the best,
    * fuzzy recombination (:func:`fuzzy_crossover`; DEAP has no "fuzzy"
      crossover, so it is implemented here rather than replaced by ``cxBlend``),
    * Gaussian mutation with σ = ``mutation_sigma_fraction`` × gene range,
      then clipping to the box and rounding to the gene grid,
    * fitness Ĵ = J(projection) + penalty (see the module docstring).

    The optimum reported is the best simulated (hence feasible) gene. The
    GA draws every random number (initial genes, tournaments, crossover,
    mutation) from its own ``random.Random(config.seed)``, not from the module
    :mod:`random` that DEAP's operators and Dask use, so serial, process and
    Dask runs give identical logbooks and optima. The loop is DEAP's
    ``eaSimple`` (and ``varAnd``, ``selTournament``) written against that
    generator.
    """
    _check_common(strategy, temp_amb_celsius, config, objective, backend)
    from deap import base, tools

    t_start = time.perf_counter()
    temp_amb = float(temp_amb_celsius)
    bounds = gene_bounds(strategy, temp_amb)
    steps = [config.resolution_watts if strategy == "S2" else config.resolution_kelvin] * len(bounds)
    # baseline in this process first: it builds the cached drive trace and refrigerant table,
    # which forked workers then inherit
    if thermal is not None:
        if evaluate is not summary_of:
            raise ParameterError("optimize_whr: thermal applies to the default evaluation; give it to the evaluate "
                                 "function instead (e.g. PeriodicSummary(thermal=...))")
        evaluate = SummaryOf(thermal)
    baseline = evaluate(winter_scenario("S0", (), temp_amb, cycle, repeats))
    individual_type = _deap_types()

    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=config.generations + 1, desc=f"GA {strategy} at {temp_amb:g} °C", unit="gen")
    evaluator = _Evaluator(strategy, temp_amb, config, objective, executor, cycle, repeats, bar, evaluate)
    rng = random.Random(config.seed)

    def repair(ind):
        for i, ((lo, hi), step) in enumerate(zip(bounds, steps)):
            ind[i] = min(max(snap_to_grid(ind[i], step), lo), hi)
        return ind

    def new_individual():
        return repair(individual_type(rng.uniform(lo, hi) for lo, hi in bounds))

    def mate(a, b):
        if getattr(a, "elite", False) or getattr(b, "elite", False):
            return a, b
        fuzzy_crossover(a, b, config.fuzzy_width, rng)
        return repair(a), repair(b)

    def mutate(ind):
        if getattr(ind, "elite", False):
            return (ind,)
        for i, (lo, hi) in enumerate(bounds):
            if rng.random() < config.mutation_gene_probability:
                ind[i] += rng.gauss(0.0, config.mutation_sigma_fraction * (hi - lo))
        return (repair(ind),)

    def select(individuals, k):
        for ind in individuals:
            ind.elite = False
        elites = [toolbox.clone(e) for e in tools.selBest(individuals, min(config.elitism, k))]
        for e in elites:
            e.elite = True
        return elites + _sel_tournament(rng, individuals, k - len(elites), config.tournament)

    toolbox = base.Toolbox()
    toolbox.register("individual", new_individual)
    toolbox.register("population", tools.initRepeat, list, toolbox.individual)
    toolbox.register("evaluate", evaluator.fitness)
    toolbox.register("mate", mate)
    toolbox.register("mutate", mutate)
    toolbox.register("select", select)
    toolbox.register("map", evaluator.map)

    stats = tools.Statistics(lambda ind: ind.fitness.values[0])
    stats.register("min", np.min)
    stats.register("mean", np.mean)
    stats.register("max", np.max)
    hof = tools.HallOfFame(max(1, config.elitism))

    own_executor = executor is None
    if own_executor:
        executor = Executor(backend, workers)
    evaluator.executor = executor
    try:
        population = toolbox.population(n=config.population)
        _, logbook = _ea_simple(population, toolbox, rng, config.cxpb, config.mutpb, config.generations, stats, hof)
    finally:
        if own_executor:
            executor.close()
        if bar is not None:
            bar.close()

    objective_fn = OBJECTIVES[objective]
    best_key = min(evaluator.cache, key=lambda k: (objective_fn(evaluator.cache[k]), k))
    generations = pd.DataFrame({
        "generation": logbook.select("gen"),
        "nevals": logbook.select("nevals"),
        "penalised_objective_min_watts": logbook.select("min"),
        "penalised_objective_mean_watts": logbook.select("mean"),
        "penalised_objective_max_watts": logbook.select("max"),
        "simulations": evaluator.simulations_per_generation[: len(logbook)],
    })
    return WHRResult(
        strategy=strategy,
        temp_amb_celsius=temp_amb,
        objective=objective,
        config=config,
        best_genes=dict(zip(GENE_NAMES[strategy], best_key)),
        best_objective_watts=objective_fn(evaluator.cache[best_key]),
        best_summary=evaluator.cache[best_key],
        baseline_objective_watts=objective_fn(baseline),
        baseline_summary=baseline,
        generations=generations.set_index("generation"),
        evaluations=pd.DataFrame(evaluator.records),
        wall_time_seconds=time.perf_counter() - t_start,
        simulations=len(evaluator.cache),
    )


def s2_sweep(
    q_values: Sequence[float],
    temp_amb_celsius: float = -5.0,
    *,
    backend: str = "processes",
    workers: int | None = None,
    progress: bool = False,
    cycle: str = "wltc3b",
    repeats: int = 2,
) -> pd.DataFrame:
    """Heat-pump power versus the S2 recovery heat Q_whr (paper Fig. 7C).

    Parameters
    ----------
    q_values : sequence of float
        Recovery heat values (W), each within ``Scenario.bounds("q_whr_watts")``.
    temp_amb_celsius : float
        Ambient temperature (°C).

    Returns
    -------
    pandas.DataFrame
        One row per value: ``q_whr_watts``, ``pwr_heat_pump_avg_watts``, the
        TMS components (``pwr_tms_avg_watts.compressor`` … ``.ptc``, ``.total``),
        ``range_miles`` and ``savings_heat_pump_percent`` versus S0 (whose heat-pump
        power is in ``df.attrs["pwr_heat_pump_s0_watts"]``).
    """
    _check_common("S2", temp_amb_celsius, GAConfig(), "pwr_heat_pump_avg_watts", backend)
    q_values = [float(q) for q in q_values]
    baseline = summary_of(winter_scenario("S0", (), temp_amb_celsius, cycle, repeats))
    scenarios = [winter_scenario("S2", (q,), temp_amb_celsius, cycle, repeats) for q in q_values]
    summaries = map_parallel(summary_of, scenarios, backend=backend, workers=workers, progress=progress,
                             description="S2 sweep")
    rows = []
    hp0 = baseline["pwr_heat_pump_avg_watts"]
    for q, s in zip(q_values, summaries):
        flat = flat_summary(s)
        rows.append({"q_whr_watts": q, "pwr_heat_pump_avg_watts": s["pwr_heat_pump_avg_watts"],
                     **{f"pwr_tms_avg_watts.{c}": flat[f"pwr_tms_avg_watts.{c}"]
                        for c in (*TMS_POWER_COMPONENTS, "total")},
                     "range_miles": s["range_miles"],
                     "savings_heat_pump_percent": 100.0 * (1.0 - s["pwr_heat_pump_avg_watts"] / hp0)})
    df = pd.DataFrame(rows)
    df.attrs["pwr_heat_pump_s0_watts"] = hp0
    df.attrs["temp_amb_celsius"] = float(temp_amb_celsius)
    return df


def optimize_over_ambients(
    temps: Sequence[float],
    strategies: Sequence[str] = STRATEGIES,
    config: GAConfig = GAConfig(),
    **kwargs: Any,
) -> pd.DataFrame:
    """Best WHR parameters at several ambient temperatures (paper Fig. 7D).

    Parameters
    ----------
    temps : sequence of float
        Ambient temperatures (°C).
    strategies : sequence of {"S1", "S2"}
        Strategies to optimise at each ambient.
    config : GAConfig
        GA settings (the same for every run).
    **kwargs
        Passed to :func:`optimize_whr` (objective, backend, workers, progress, cycle, repeats); all
        optimisations share one :class:`~evtms.model.parallel.Executor`.

    Returns
    -------
    pandas.DataFrame
        One row per (ambient, strategy): :meth:`WHRResult.row`;
        ``df.attrs["q_whr_bounds_watts"]`` holds the Q_whr limits.
    """
    for s in strategies:
        check_strategy(s)
    backend, workers = kwargs.pop("backend", "processes"), kwargs.pop("workers", None)
    with Executor(backend, workers) as executor:
        rows = [optimize_whr(s, t, config, executor=executor, **kwargs).row() for t in temps for s in strategies]
    df = pd.DataFrame(rows)
    df.attrs["q_whr_bounds_watts"] = tuple(float(b) for b in Scenario.bounds("q_whr_watts"))
    return df
