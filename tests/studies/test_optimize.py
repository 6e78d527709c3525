"""GA optimisation of the WHR strategies (evtms.studies.optimize, paper Fig. 7).

Small budgets and fixed seeds; serial backend so the tests do not depend on
the number of cores.
"""
import numpy as np
import pandas as pd
import pytest

import evtms
from evtms.studies.optimize import GAConfig, fuzzy_crossover, optimize_whr, penalty, project_on_grid, s2_sweep
from evtms.core import paper
from evtms.model.scenario import Scenario
from evtms.model.whr import HYSTERESIS_MIN_KELVIN, TEMP_MOTOR_REF_CELSIUS, constraint_violations, gene_bounds, project

T_AMB = -5.0
SMALL = GAConfig(population=6, generations=2, seed=3)


@pytest.fixture(scope="module")
def s1_run():
    return optimize_whr("S1", T_AMB, SMALL, backend="serial", progress=False)


def test_same_seed_gives_same_best(s1_run):
    again = optimize_whr("S1", T_AMB, SMALL, backend="serial", progress=False)
    assert again.best_genes == s1_run.best_genes
    assert again.best_objective_watts == s1_run.best_objective_watts
    assert again.evaluations.equals(s1_run.evaluations)


def test_different_seed_explores_different_genes(s1_run):
    other = optimize_whr("S1", T_AMB, SMALL.replace(seed=4), backend="serial", progress=False)
    first = s1_run.evaluations.query("generation == 0")["temp_whr_on_celsius"].to_numpy()
    assert not np.array_equal(first, other.evaluations.query("generation == 0")["temp_whr_on_celsius"].to_numpy())


def test_best_is_feasible_and_not_worse_than_initial_population(s1_run):
    genes = s1_run.best_genes
    g = constraint_violations("S1", [genes["temp_whr_on_celsius"], genes["temp_whr_off_celsius"]], T_AMB)
    assert np.all(g <= 0.0)
    evtms.Scenario(season="winter", temp_amb_celsius=T_AMB, whr="S1", **genes)  # accepted
    initial = s1_run.evaluations.query("generation == 0")["penalised_objective_watts"].min()
    assert s1_run.best_objective_watts <= initial
    assert s1_run.generations["penalised_objective_min_watts"].iloc[-1] <= initial


def test_s1_optimum_beats_s0_on_heat_pump_power(s1_run):
    assert s1_run.best_summary["pwr_heat_pump_avg_watts"] < s1_run.baseline_summary["pwr_heat_pump_avg_watts"]
    assert s1_run.savings_heat_pump_percent > 0.0
    assert s1_run.range_gain_miles > 0.0
    # the battery PTC hardly depends on the WHR strategy: only through the pack's Joule heat, which follows the
    # battery current and so the TMS power (its hysteresis then switches a few seconds apart; measured 0.2 %)
    assert s1_run.best_summary["pwr_tms_avg_watts"]["ptc"] == pytest.approx(
        s1_run.baseline_summary["pwr_tms_avg_watts"]["ptc"], rel=1e-2)


def test_result_bookkeeping(s1_run):
    assert list(s1_run.generations.index) == list(range(SMALL.generations + 1))
    assert s1_run.simulations == s1_run.evaluations["new_simulation"].sum()
    assert s1_run.simulations == s1_run.generations["simulations"].sum()
    assert s1_run.simulations <= SMALL.population * (SMALL.generations + 1)
    assert len(s1_run.evaluations) == s1_run.generations["nevals"].sum()
    assert s1_run.wall_time_seconds > 0.0


def test_penalty_positive_exactly_for_infeasible_genes():
    cfg = GAConfig()
    lo_q, hi_q = Scenario.bounds("q_whr_watts")
    feasible = {"S1": [(T_AMB + HYSTERESIS_MIN_KELVIN, T_AMB), (TEMP_MOTOR_REF_CELSIUS, T_AMB), (60.0, 11.0),
                       (TEMP_MOTOR_REF_CELSIUS, TEMP_MOTOR_REF_CELSIUS - HYSTERESIS_MIN_KELVIN)],
                "S2": [(lo_q,), (hi_q,), (400.0,)]}
    infeasible = {"S1": [(T_AMB + 2.9, T_AMB), (TEMP_MOTOR_REF_CELSIUS + 0.1, 20.0), (30.0, T_AMB - 0.1),
                         (30.0, 28.0)],
                  "S2": [(lo_q - 1.0,), (hi_q + 0.5,)]}
    for strategy, cases in feasible.items():
        for genes in cases:
            assert penalty(strategy, genes, T_AMB, cfg) == 0.0, genes
            assert project_on_grid(strategy, genes, T_AMB, cfg) == pytest.approx(genes)
    for strategy, cases in infeasible.items():
        for genes in cases:
            assert penalty(strategy, genes, T_AMB, cfg) > 0.0, genes
            p = project_on_grid(strategy, genes, T_AMB, cfg)
            assert penalty(strategy, p, T_AMB, cfg) == 0.0, (genes, p)


def test_projection_of_narrow_band_is_simulatable():
    t_on, t_off = project("S1", (30.0, 29.0), T_AMB)
    assert t_on - t_off == pytest.approx(HYSTERESIS_MIN_KELVIN)
    assert (t_on + t_off) / 2 == pytest.approx(29.5, abs=0.1)
    evtms.Scenario(season="winter", temp_amb_celsius=T_AMB, whr="S1", temp_whr_on_celsius=t_on,
                   temp_whr_off_celsius=t_off)


def test_gene_bounds_read_from_scenario():
    assert gene_bounds("S2", T_AMB) == [(paper.value("q_whr_min_watts"), paper.value("q_whr_max_watts"))]
    (on_lo, on_hi), (off_lo, off_hi) = gene_bounds("S1", T_AMB)
    assert (on_lo, on_hi, off_lo) == (T_AMB + HYSTERESIS_MIN_KELVIN, TEMP_MOTOR_REF_CELSIUS, T_AMB)
    assert (HYSTERESIS_MIN_KELVIN, TEMP_MOTOR_REF_CELSIUS) == (paper.value("whr_hysteresis_min_kelvin"),
                                                           paper.value("temp_whr_max_celsius"))


def test_fuzzy_crossover_stays_near_parents():
    import random

    rng = random.Random(1)
    for _ in range(200):
        a, b = [10.0, 50.0], [20.0, 50.0]
        c1, c2 = fuzzy_crossover(list(a), list(b), 0.5, rng)
        for child in (c1, c2):
            assert 5.0 <= child[0] <= 25.0
            assert child[1] == 50.0  # identical genes stay identical


def test_s2_sweep_one_row_per_value():
    q = [100.0, 400.0, 700.0]
    df = s2_sweep(q, T_AMB, backend="serial")
    assert list(df["q_whr_watts"]) == q
    assert len(df) == len(q)
    assert np.all(df["pwr_heat_pump_avg_watts"] > 0)
    np.testing.assert_allclose(df["pwr_tms_avg_watts.compressor"] + df["pwr_tms_avg_watts.fans"]
                               + df["pwr_tms_avg_watts.pumps"], df["pwr_heat_pump_avg_watts"], rtol=1e-9)


@pytest.mark.parametrize("changes", [dict(population=1), dict(population=2.5), dict(cxpb=1.2), dict(mutpb=-0.1),
                                     dict(generations=-1), dict(tournament_size=0), dict(tournament_size=7, population=6),
                                     dict(elites=6, population=6), dict(seed=-1), dict(seed=2**32),
                                     dict(population=None), dict(cxpb="0.7"), dict(population=10**400)])
def test_bad_config_raises_one_line_parameter_error(changes):
    with pytest.raises(evtms.ParameterError) as err:
        GAConfig(**changes)
    assert "\n" not in str(err.value) and "GAConfig" in str(err.value)


@pytest.mark.parametrize("call", [
    lambda: optimize_whr("S3", config=SMALL, progress=False),
    lambda: optimize_whr("S0", config=SMALL, progress=False),
    lambda: optimize_whr("S1", config=SMALL, objective="range", progress=False),
    lambda: optimize_whr("S1", config=SMALL, backend="threads", progress=False),
    lambda: optimize_whr("S1", config={"population": 6}, progress=False),
    lambda: penalty("S1", [30.0], T_AMB),
    lambda: s2_sweep([50.0], T_AMB, backend="serial"),
])
def test_bad_arguments_raise_one_line_parameter_error(call):
    with pytest.raises(evtms.ParameterError) as err:
        call()
    assert "\n" not in str(err.value)


def test_process_backend_matches_serial(s1_run):
    parallel = optimize_whr("S1", T_AMB, SMALL, backend="processes", workers=2, progress=False)
    assert parallel.best_genes == s1_run.best_genes
    assert parallel.simulations == s1_run.simulations


def test_default_config_is_the_paper_budget():
    cfg = GAConfig()
    assert (cfg.population, cfg.generations, cfg.cxpb, cfg.mutpb) == (
        paper.value("ga_population"), paper.value("ga_generations"), paper.value("ga_crossover_probability"),
        paper.value("ga_mutation_probability"))
    # tournament size and elitism follow the population when not given
    assert (cfg.tournament, cfg.elitism) == (3, 2)
    assert (GAConfig(population=2).tournament, GAConfig(population=2).elitism) == (2, 1)


def test_seed_message_names_the_full_range():
    with pytest.raises(evtms.ParameterError, match=r"GAConfig.seed = -1 is outside the allowed range \[0, 4294967295\]"):
        GAConfig(seed=-1)


def test_population_two_runs():
    r = optimize_whr("S2", T_AMB, GAConfig(population=2, generations=1, seed=1), backend="serial", progress=False)
    assert list(r.generations.index) == [0, 1] and r.generations["nevals"].iloc[0] == 2
    assert 100.0 <= r.best_genes["q_whr_watts"] <= 700.0


@pytest.fixture(scope="module")
def tiny_runs():
    """S1, population 4, 2 generations, seed 1, on each backend (the global random state disturbed in between)."""
    import random

    cfg = GAConfig(population=4, generations=2, seed=1)
    out = {}
    for backend in ("serial", "processes", "dask"):
        random.seed(12345)  # the GA must not depend on the module random state
        out[backend] = optimize_whr("S1", T_AMB, cfg, backend=backend, workers=2, progress=False)
    return out


@pytest.mark.parametrize("backend", ["processes", "dask"])
def test_backends_give_identical_logbooks_and_optima(tiny_runs, backend):
    serial, other = tiny_runs["serial"], tiny_runs[backend]
    pd.testing.assert_frame_equal(other.generations, serial.generations, check_exact=True)
    pd.testing.assert_frame_equal(other.evaluations, serial.evaluations, check_exact=True)
    assert other.best_genes == serial.best_genes
    assert other.best_objective_watts == serial.best_objective_watts


def test_one_pool_per_optimisation(monkeypatch):
    from evtms.model import parallel

    started = []
    real = parallel.ProcessPoolExecutor

    def counting(*args, **kwargs):
        started.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(parallel, "ProcessPoolExecutor", counting)
    r = optimize_whr("S1", T_AMB, GAConfig(population=4, generations=3, seed=2), backend="processes", workers=2,
                     progress=False)
    assert (r.generations["simulations"] > 1).sum() >= 2  # several generations used the pool
    assert started == [1]


def test_thermal_parameters_reach_every_simulation_of_the_ga():
    """``thermal`` (``--parameters``) applies to the baseline and to every generation's batch."""
    tiny = GAConfig(population=3, generations=1, seed=2)
    runs = {t: optimize_whr("S2", -5.0, tiny, backend="serial", progress=False, thermal=t)
            for t in (None, "paper-calibrated")}
    cal = runs["paper-calibrated"]
    s0 = evtms.simulate(Scenario(season="winter", whr="S0"), thermal="paper-calibrated").summary
    assert cal.baseline_summary["pwr_heat_pump_avg_watts"] == pytest.approx(s0["pwr_heat_pump_avg_watts"], rel=1e-12)
    best = evtms.simulate(Scenario(season="winter", whr="S2", q_whr_watts=cal.best_genes["q_whr_watts"]),
                          thermal="paper-calibrated").summary
    assert cal.best_summary["pwr_heat_pump_avg_watts"] == pytest.approx(best["pwr_heat_pump_avg_watts"], rel=1e-12)
    assert abs(cal.baseline_summary["pwr_heat_pump_avg_watts"] - runs[None].baseline_summary["pwr_heat_pump_avg_watts"]) > 50.0


def test_thermal_with_a_custom_evaluation_is_refused():
    with pytest.raises(evtms.ParameterError, match="give it to the evaluate function"):
        optimize_whr("S2", -5.0, GAConfig(population=2, generations=0), backend="serial", progress=False,
                     evaluate=lambda s: {}, thermal="paper-calibrated")
