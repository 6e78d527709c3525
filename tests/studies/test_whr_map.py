"""WHR map (evtms.studies.whr_map): exhaustive grids, GA-vs-grid table, warm start, resumable campaign, rule and ``auto``.

Tiny grids and budgets; the serial backend except for the campaign, which
runs against a LocalCluster started separately (as a remote scheduler).
"""
import json

import numpy as np
import pandas as pd
import pytest

import evtms
from evtms.app import cli
from evtms.core import paper
from evtms.studies import steady_state, whr_map
from evtms.model import whr
from evtms.model.whr import HYSTERESIS_MIN_KELVIN, TEMP_MOTOR_REF_CELSIUS, constraint_violations
from evtms.studies.optimize import GAConfig

T_AMB = paper.value("temp_amb_winter_celsius")


def test_s1_grid_points_cover_the_feasible_set_exactly():
    step = 5.0
    pts = whr_map._s1_points(T_AMB, step)
    assert all(np.all(constraint_violations("S1", p, T_AMB) <= 1e-9) for p in pts)
    on = sorted({p[0] for p in pts})
    assert on[0] == T_AMB + HYSTERESIS_MIN_KELVIN and on[-1] <= TEMP_MOTOR_REF_CELSIUS < on[-1] + step
    # every T_on carries T_off = T_amb, T_amb + step, ... up to T_on - hysteresis
    for t_on in on:
        offs = [p[1] for p in pts if p[0] == t_on]
        assert offs[0] == T_AMB and offs[-1] <= t_on - HYSTERESIS_MIN_KELVIN < offs[-1] + step
    assert len(pts) == len(set(pts))


def test_s1_grid_and_s2_scan_run_and_report_savings():
    g = whr_map.s1_grid(T_AMB, 25.0, backend="serial", cycle="hwfet", repeats=1)
    assert len(g) == len(whr_map._s1_points(T_AMB, 25.0))
    s0 = g.attrs["pwr_heat_pump_s0_watts"]
    np.testing.assert_allclose(g["savings_heat_pump_percent"], 100 * (1 - g["pwr_heat_pump_avg_watts"] / s0))
    s2 = whr_map.s2_scan(T_AMB, 300.0, backend="serial", cycle="hwfet", repeats=1)
    assert list(s2["q_whr_watts"]) == [100.0, 400.0, 700.0]


def _toy_grid():
    on, off = np.meshgrid(np.arange(0.0, 10.0), np.arange(0.0, 10.0))
    j = 100.0 + (on - 6.0) ** 2 + 0.001 * off
    return pd.DataFrame({"temp_whr_on_celsius": on.ravel(), "temp_whr_off_celsius": off.ravel(),
                         "pwr_heat_pump_avg_watts": j.ravel()})


def test_near_optimal_band_and_verification_table():
    g = _toy_grid()
    band = whr_map.near_optimal_band(g, tolerance_percent=0.5)  # within 0.5 W of 100 W: T_on = 6, every T_off
    assert band["temp_whr_on_celsius_min"] == band["temp_whr_on_celsius_max"] == 6.0
    assert (band["temp_whr_off_celsius_min"], band["temp_whr_off_celsius_max"]) == (0.0, 9.0)
    seeds = pd.DataFrame({"seed": [0, 1], "temp_whr_on_celsius": [6.0, 7.0], "temp_whr_off_celsius": [0.0, 2.0],
                          "pwr_heat_pump_best_watts": [100.0, 101.002]})
    t = whr_map.verification_table(g, seeds, "S1")
    assert list(t["seed"]) == ["grid", "0", "1"]
    np.testing.assert_allclose(t["objective_gap_percent"], [0.0, 0.0, 1.002], atol=1e-9)
    assert list(t["temp_whr_on_celsius_gap"]) == [0.0, 0.0, 1.0]


def test_stored_verification_meets_the_target():
    """The stored GA runs (paper budget, five seeds) are within 0.5 % of the exhaustive optimum at -5 °C."""
    seeds = pd.read_csv(whr_map.GA_SEEDS_FILE)
    for s in ("S1", "S2"):
        g = whr_map.load_grid(s)
        t = whr_map.verification_table(g, seeds[seeds.strategy == s], s)
        assert len(t) >= 4
        assert t["objective_gap_percent"].max() <= 0.5
        assert (seeds[seeds.strategy == s]["population"].unique() == paper.value("ga_population")).all() \
            if "population" in seeds else True


def test_warm_summary_scores_only_after_the_preconditioning_drive():
    sc = evtms.Scenario(season="winter", cycle="hwfet", repeats=2)
    full = evtms.simulate(sc).summary
    whole = whr_map.WarmSummary(0.0)(sc)
    assert whole["pwr_heat_pump_avg_watts"] == pytest.approx(full["pwr_heat_pump_avg_watts"], rel=1e-12)
    lap = whr_map.cycle_features("hwfet")["lap_duration_seconds"]
    warm = whr_map.WarmSummary(lap)(sc)
    assert warm["duration_seconds"] == pytest.approx(full["duration_seconds"] - lap)
    assert warm["temp_start_celsius"]["cabin"] > T_AMB + 20.0  # cabin already heated when scoring starts
    # the cold first lap needs more heat-pump power than the warm second one
    assert warm["pwr_heat_pump_avg_watts"] < full["pwr_heat_pump_avg_watts"]


def test_trip_scenario_laps():
    assert whr_map.trip_scenario("cold4", "udds")[:1] == (4,)
    n, ev, drive = whr_map.trip_scenario("warm", "hwfet")
    lap = whr_map.cycle_features("hwfet")["lap_duration_seconds"]
    # a warm trip is the periodic state of a long drive, scored over whole hysteresis cycles
    assert drive == pytest.approx(n * lap) and drive >= steady_state.PERIODIC_DRIVE_SECONDS > drive - lap
    assert isinstance(ev, steady_state.PeriodicSummary) and ev.cycles == steady_state.PERIODIC_CYCLES
    with pytest.raises(evtms.ParameterError, match="trip"):
        whr_map.trip_scenario("lukewarm", "udds")


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    # threads in this process (numba already loaded); the campaign still talks to it by its address only
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=":0") as c:
        yield c


def test_campaign_runs_on_a_scheduler_address_and_resumes(cluster, tmp_path):
    path = tmp_path / "map.csv"
    tiny = GAConfig(population=2, generations=0, seed=1)
    first = [("S2", -5.0, "hwfet", "cold1")]
    df = whr_map.run_campaign(path, first, tiny, scheduler_address=cluster.scheduler_address, progress=False)
    assert len(df) == 1 and df.loc[0, "population"] == 2
    # mark the finished cell: a resumed campaign must keep it and compute only the new one
    df.loc[0, "simulations"] = -1
    df.to_csv(path, index=False)
    both = first + [("S1", -5.0, "hwfet", "cold1")]
    df2 = whr_map.run_campaign(path, both, tiny, scheduler_address=cluster.scheduler_address, progress=False)
    assert len(df2) == 2
    assert df2.set_index("strategy").loc["S2", "simulations"] == -1
    s1 = df2.set_index("strategy").loc["S1"]
    assert s1["temp_whr_off_celsius"] <= s1["temp_whr_on_celsius"] - HYSTERESIS_MIN_KELVIN


def _toy_map():
    rows = []
    feats = {"wltc3b": (12.9, 1800.0), "udds": (8.8, 1369.0), "hwfet": (21.6, 765.0)}
    for t in (-20.0, -10.0, 0.0, 10.0):
        for c, (v, lap) in feats.items():
            for n in (1, 2, 4):
                d = n * lap
                rows.append({"strategy": "S1", "start": "cold", "temp_amb_celsius": t, "cycle": c, "trip": f"cold{n}",
                             "speed_mean_meters_per_second": v, "lap_duration_seconds": lap,
                             "trip_duration_seconds": d,
                             "temp_whr_on_celsius": 50.0 + 0.2 * t + 0.5 * v + 1.0 * np.log(d),
                             "temp_whr_off_celsius": t + 1.0, "q_whr_watts": np.nan})
                rows.append({**rows[-1], "strategy": "S2", "temp_whr_on_celsius": np.nan,
                             "temp_whr_off_celsius": np.nan, "q_whr_watts": 400.0 - 10.0 * t})
    return pd.DataFrame(rows)


def test_rule_recovers_a_linear_map_and_projects_onto_the_constraints():
    rule = whr_map.fit_rule(_toy_map())
    np.testing.assert_allclose(rule["coefficients"]["temp_whr_on_celsius"], [50.0, 0.2, 0.5, 1.0], atol=1e-8)
    got = whr.rule_parameters("S1", -10.0, "udds", 2, rule)
    assert got["temp_whr_on_celsius"] == pytest.approx(50.0 - 2.0 + 4.4 + np.log(2738.0), abs=0.06)
    # outside the fitted range the rule is evaluated at its edge (no extrapolation), then projected
    assert whr.rule_parameters("S2", -40.0, "udds", 2, rule) == whr.rule_parameters("S2", -20.0, "udds", 2, rule)
    assert whr.rule_parameters("S2", -20.0, "udds", 2, rule)["q_whr_watts"] == pytest.approx(600.0)
    with pytest.raises(evtms.ParameterError, match="parked"):
        whr.rule_parameters("S1", -5.0, "parked", 1, rule)


@pytest.fixture
def toy_rule(tmp_path, monkeypatch):
    f = tmp_path / "rule.json"
    f.write_text(json.dumps(whr_map.fit_rule(_toy_map())))
    monkeypatch.setattr(whr, "RULE_FILE", f)
    return whr.load_rule()


def test_scenario_auto_takes_the_rule_and_reports_it(toy_rule):
    sc = evtms.Scenario(season="winter", whr="S1", temp_whr_on_celsius="auto", temp_whr_off_celsius="auto",
                        cycle="udds", repeats=2)
    want = whr.rule_parameters("S1", T_AMB, "udds", 2, toy_rule)
    assert sc.temp_whr_on_celsius == want["temp_whr_on_celsius"]
    assert sc.temp_whr_off_celsius == want["temp_whr_off_celsius"]
    r = sc.resolved()
    assert r["whr_parameters_from_rule"] == ["temp_whr_on_celsius", "temp_whr_off_celsius"]
    # one threshold given, the other from the rule
    sc2 = evtms.Scenario(season="winter", whr="S1", temp_whr_on_celsius=30.0, temp_whr_off_celsius="auto",
                         cycle="udds", repeats=2)
    assert sc2.temp_whr_on_celsius == 30.0 and sc2.resolved()["whr_parameters_from_rule"] == ["temp_whr_off_celsius"]
    assert "whr_parameters_from_rule" not in evtms.Scenario(season="winter").resolved()


def test_cli_auto_prints_the_chosen_values(toy_rule, capsys):
    code = cli.main(["simulate", "--season", "winter", "--whr", "S2", "--q-whr", "auto", "--cycle", "hwfet",
                     "--repeats", "1", "--json"])
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    want = whr.rule_parameters("S2", T_AMB, "hwfet", 1, toy_rule)["q_whr_watts"]
    assert summary["scenario"]["q_whr_watts"] == want
    assert summary["scenario"]["whr_parameters_from_rule"] == ["q_whr_watts"]
    assert cli.main(["simulate", "--season", "winter", "--whr", "S2", "--q-whr", "auto", "--cycle", "hwfet",
                     "--repeats", "1"]) == 0
    assert "q_whr_watts" in capsys.readouterr().out.split("from the WHR map's rule")[0].splitlines()[-1]


@pytest.mark.parametrize("argv, message", [
    (["--whr", "S0", "--t-on", "auto"], "--t-on/--t-off apply to --whr S1 only"),
    (["--whr", "S1", "--q-whr", "auto", "--t-on", "50", "--t-off", "10"], "--q-whr applies to --whr S2 only"),
    (["--whr", "S1", "--t-on", "auto", "--t-off", "auto", "--cycle", "parked"], "not in the WHR map"),
    (["--whr", "S1", "--t-on", "autox", "--t-off", "auto"], "--t-on"),
])
def test_cli_auto_errors_are_one_line(toy_rule, capsys, argv, message):
    with pytest.raises(SystemExit) if "autox" in argv else _nullcontext():
        code = cli.main(["simulate", "--season", "winter", *argv])
        assert code == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_auto_without_a_rule_file_names_the_command(tmp_path, monkeypatch):
    monkeypatch.setattr(whr, "RULE_FILE", tmp_path / "missing.json")
    with pytest.raises(evtms.ParameterError, match="evtms map"):
        evtms.Scenario(season="winter", whr="S2", q_whr_watts="auto")


class _nullcontext:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def test_comfort_objective_adds_the_unmet_cabin_penalty():
    from evtms.studies.optimize import COMFORT_PENALTY_WATTS_PER_KELVIN_HOUR, OBJECTIVES

    f = OBJECTIVES[whr_map.MAP_OBJECTIVE]
    backup = {"pwr_tms_avg_watts": {"backup_heater": 0.0}}
    assert f({"pwr_heat_pump_avg_watts": 800.0, "unmet_cabin_kelvin_hours": None, **backup}) == 800.0
    assert f({"pwr_heat_pump_avg_watts": 800.0, "unmet_cabin_kelvin_hours": 0.01, **backup}) == pytest.approx(
        800.0 + 0.01 * COMFORT_PENALTY_WATTS_PER_KELVIN_HOUR)
    # heat handed to the backup heater costs as much as heat-pump power
    assert f({"pwr_heat_pump_avg_watts": 800.0, "unmet_cabin_kelvin_hours": 0.0,
              "pwr_tms_avg_watts": {"backup_heater": 150.0}}) == pytest.approx(950.0)


def test_stored_map_is_complete_and_the_shipped_rule_is_its_fit():
    df = pd.read_csv(whr_map.MAP_FILE)
    got = {(r.strategy, float(r.temp_amb_celsius), r.cycle, r.trip) for r in df.itertuples()}
    assert got == set(whr_map.campaign_cells())
    assert set(df["objective"]) == {whr_map.MAP_OBJECTIVE}
    assert set(df["population"]) == {paper.value("ga_population")}
    assert set(df["generations"]) == {paper.value("ga_generations")}
    feasible = df[df.strategy == "S1"]
    assert (feasible.temp_whr_off_celsius >= feasible.temp_amb_celsius - 1e-9).all()
    assert (feasible.temp_whr_on_celsius - feasible.temp_whr_off_celsius >= HYSTERESIS_MIN_KELVIN - 1e-9).all()
    shipped = whr.load_rule()
    fitted = whr_map.fit_rule(df)
    for gene, c in fitted["coefficients"].items():
        np.testing.assert_allclose(shipped["coefficients"][gene], c, rtol=1e-9, atol=1e-9)
    # with the comfort penalty no optimum under-heats the cabin noticeably more than S0
    extra = df.unmet_cabin_best_kelvin_hours - df.unmet_cabin_s0_kelvin_hours
    assert extra.max() < 0.01


def test_stored_long_drives_and_trip_parsing():
    df = pd.read_csv(whr_map.LONG_DRIVES_FILE)
    got = {(r.strategy, float(r.temp_amb_celsius), r.cycle, r.trip) for r in df.itertuples()}
    assert got == set(whr_map.LONG_DRIVE_CELLS)
    assert set(df["repeats"]) == {8}
    assert whr_map.trip_scenario("cold8", "wltc3b")[0] == 8
    with pytest.raises(evtms.ParameterError):
        whr_map.trip_scenario("cold0", "wltc3b")


def test_campaign_lock_refuses_a_second_writer_and_takes_over_a_stale_one(tmp_path):
    import multiprocessing
    import os
    import signal

    from evtms.core.campaign import CampaignLock

    path = tmp_path / "map.csv"
    lock = tmp_path / "map.csv.lock"
    ctx = multiprocessing.get_context("fork")
    ready = ctx.Event()

    def hold():
        with CampaignLock(path):
            ready.set()
            signal.pause()

    writer = ctx.Process(target=hold)  # a live campaign holds the file
    writer.start()
    try:
        assert ready.wait(20)
        with pytest.raises(evtms.ParameterError, match=f"another campaign \\(pid {writer.pid}\\)"):
            whr_map.run_campaign(path, [("S2", -5.0, "hwfet", "cold1")], GAConfig(population=2, generations=0),
                                 progress=False)
    finally:
        os.kill(writer.pid, signal.SIGKILL)  # its writer is gone: the lock file it leaves is stale
        writer.join(10)
    assert lock.exists()
    with CampaignLock(path) as held:
        assert lock.read_text().strip() == str(os.getpid()) and held.held
    assert not lock.exists()


def test_sweep_refuses_auto_in_one_line(capsys):
    code = cli.main(["sweep", "t-amb", "--values", "-10,-5", "--season", "winter", "--whr", "S2", "--q-whr", "auto"])
    err = capsys.readouterr().err
    assert code == 2 and "not available in sweep" in err and err.count("\n") == 1


# Tables of the stored results (notebook 07) ---------------------------------------------------
def _toy_campaign():
    """S1 and S2 at three ambients, two cycles and two trips; T_on peaks at 0 °C on WLTC only."""
    rows = []
    for t in (-10.0, 0.0, 10.0):
        for c in ("wltc3b", "udds"):
            for trip, gain in (("cold1", 1.0), ("warm", 3.0)):
                t_on = 40.0 - abs(t) if c == "wltc3b" else 40.0 - t
                rows.append({"strategy": "S1", "temp_amb_celsius": t, "cycle": c, "trip": trip,
                             "temp_whr_on_celsius": t_on, "temp_whr_off_celsius": t if trip == "cold1" else t + 5.0,
                             "q_whr_watts": np.nan, "savings_heat_pump_percent": 10.0 * gain,
                             "range_gain_percent": gain, "time_cabin_outside_band_best_seconds": 10.0,
                             "time_cabin_outside_band_s0_seconds": 10.0, "unmet_cabin_best_kelvin_hours": 0.0,
                             "unmet_cabin_s0_kelvin_hours": 0.0, "temp_cabin_start_celsius": 25.0,
                             "temp_battery_start_celsius": 18.0 + t / 10.0, "temp_motor_start_celsius": 50.0 + t})
                rows.append({**rows[-1], "strategy": "S2", "temp_whr_on_celsius": np.nan,
                             "temp_whr_off_celsius": np.nan, "q_whr_watts": 700.0 if t < 10.0 else 650.0,
                             "savings_heat_pump_percent": 1.0 - t / 5.0, "range_gain_percent": 0.1})
    return pd.DataFrame(rows)


def test_optimum_counts_and_t_on_peaks():
    df = _toy_campaign()
    counts = whr_map.optimum_counts(df)
    assert tuple(counts.loc["S1: T_off at its lower bound T_amb", ["cells", "of"]]) == (6, 12)
    assert tuple(counts.loc["S2: Q_whr at its upper bound", ["cells", "of"]]) == (8, 12)
    assert counts.loc["S2: negative saving", "cells"] == 4  # 10 °C: 1 − 2 < 0
    assert counts.loc["S2: negative saving", "coldest ambient [°C]"] == 10.0
    assert tuple(counts.loc["S1 saves more than S2", ["cells", "of"]]) == (12, 12)
    peaks = whr_map.t_on_peaks(df)
    assert peaks.loc[("wltc3b", "cold1"), "ambient of peak [°C]"] == 0.0
    assert peaks.loc[("udds", "warm"), "ambient of peak [°C]"] == -10.0
    assert peaks["peak in band"].tolist() == [True] * 4  # −10 and 0 °C both lie in the band
    assert peaks.loc[("wltc3b", "cold1"), "lower at warmest"]
    assert (peaks["T_on at warmest ambient [°C]"] <= peaks["peak T_on [°C]"]).all()
    ranges = whr_map.optimum_ranges(df)
    assert ranges.loc[("S1", "cold1"), ("temp_whr_on_celsius", "max")] == 50.0
    assert ("q_whr_watts", "min") in ranges.columns and ranges.loc[("S2", "warm"), ("q_whr_watts", "min")] == 650.0


def test_trip_means_order_and_steady_state_scopes():
    df = _toy_campaign()
    means = whr_map.trip_means(df)
    assert list(means.index) == ["cold1", "warm"]
    assert means.loc["warm", ("range_gain_percent", "S1")] == 3.0
    long = df[(df.cycle == "wltc3b") & (df.trip == "cold1")].assign(trip="cold8", range_gain_percent=2.0)
    st = whr_map.StoredResults(grids={}, seeds=pd.DataFrame(), ga_path=pd.DataFrame(), campaign=df,
                               heat_pump_objective=df, long_drives=long, rule={}, evaluation=pd.DataFrame())
    both = whr_map.steady_state_means(st)
    assert list(both.index) == ["cold1", "cold8", "warm"]  # the long drives between the cold and warm trips
    assert np.isnan(both.loc["cold8", ("all cycles", "range_gain_percent", "S1")])
    assert both.loc["cold8", ("WLTC 3b", "range_gain_percent", "S1")] == 2.0
    assert set(whr_map.with_long_drives(st)["cycle"]) == {"wltc3b"}
    warm = whr_map.warm_start_table(df)
    assert warm.loc["motor", "lowest"] == 40.0 and warm.loc["motor", "highest"] == 60.0
    table = whr_map.savings_table(df, cycle="udds")
    assert list(table.columns) == [-10.0, 0.0, 10.0] and table.loc[("S1", "warm"), 0.0] == 30.0


def test_comfort_objective_table_compares_the_two_campaigns():
    df = _toy_campaign()
    alone = df.copy()
    worse = (alone.strategy == "S1") & (alone.temp_amb_celsius == -10.0)
    alone.loc[worse, "time_cabin_outside_band_best_seconds"] += 120.0
    alone.loc[alone.strategy == "S1", "savings_heat_pump_percent"] += 0.5
    t = whr_map.comfort_objective_table(df, alone)["value"]
    assert t["S1 cells"] == 12
    assert t["J alone: cells > 60 s longer outside band than S0"] == worse.sum() == 4
    assert t["J alone: largest extra time outside the band [s]"] == 120.0
    assert t["map: largest extra time outside the band [s]"] == 0.0
    assert t["map: largest saving lost to the penalty [points]"] == pytest.approx(0.5)


def test_stored_results_tables():
    st = whr_map.load_stored()
    overview = whr_map.stored_overview(st)["value"]
    assert overview["campaign cells"] == len(whr_map.campaign_cells())
    assert overview["long-drive cells"] == len(whr_map.LONG_DRIVE_CELLS)
    v = whr_map.verification_summary(st)
    assert list(v.columns) == ["S1", "S2"]
    assert (v.loc["largest |GA gap| [%]"] < 0.5).all()  # the target of the verification
    assert v.loc["temp_whr_on_celsius step", "S1"] == 0.5 and v.loc["q_whr_watts step", "S2"] == 5.0
    for s in ("S1", "S2"):  # the grid's best lies in its own near-optimal band
        for g in whr.GENE_NAMES[s]:
            assert v.loc[f"{g} near-optimal low", s] <= v.loc[f"{g} grid best", s] <= v.loc[f"{g} near-optimal high", s]
    assert v.loc["J gap at paper's optimum [%]"].min() >= 0.0
    ref = whr_map.reference_cell(st.campaign)
    assert list(ref.index) == ["S1", "S2"] and ref.loc["S1", "paper saving [%]"] == paper.value("savings_s1_percent")
    coef = whr_map.rule_coefficients(st.rule)
    assert list(coef.columns) == ["intercept", *st.rule["features"]]
    assert set(coef.index) == set(st.rule["coefficients"])


def _summary_alone(scenario):
    """``summary_of`` without its batch form: one ``simulate`` call per scenario."""
    return evtms.simulate(scenario).summary


def test_a_map_cell_in_batches_gives_the_row_of_one_run_at_a_time(monkeypatch):
    """A cold cell whose GA generations run in compiled batches gives the row of the run-by-run path (1e-9)."""
    cell, tiny = ("S1", -10.0, "hwfet", "cold1"), GAConfig(population=4, generations=1, seed=2)
    batched = whr_map.campaign_cell(cell, tiny)
    monkeypatch.setattr(whr_map, "summary_of", _summary_alone)
    alone = whr_map.campaign_cell(cell, tiny)
    assert set(batched) == set(alone)
    for k, v in batched.items():
        if k == "wall_time_seconds" or k.endswith("wall_time_seconds"):
            continue
        if isinstance(v, float):
            assert v == pytest.approx(alone[k], rel=1e-9, abs=1e-9, nan_ok=True), k
        else:
            assert v == alone[k], k


def test_periodic_summaries_in_batches_equal_one_drive_at_a_time():
    """The warm trips' scoring of a batch of long drives equals that of one drive at a time (1e-9 relative)."""
    laps = steady_state.periodic_laps("wltc3b")
    scenarios = [evtms.Scenario(season="winter", temp_amb_celsius=-10.0, cycle="wltc3b", repeats=laps, whr="S1",
                                temp_whr_on_celsius=on, temp_whr_off_celsius=-5.0) for on in (20.0, 45.0)]
    scenarios.append(evtms.Scenario(season="winter", temp_amb_celsius=-10.0, cycle="wltc3b", repeats=laps))
    ev, longer = steady_state.PeriodicSummary(), steady_state.PeriodicSummary(cycles=50)  # 50 cycles: driven further
    pairs = [(ev, sc, b) for sc, b in zip(scenarios, ev.batch(scenarios, threads=2))]
    pairs += [(longer, sc, b) for sc, b in zip(scenarios[:1], longer.batch(scenarios[:1], threads=2))]
    assert pairs[-1][2]["periodic"]["laps"] > laps
    for e, sc, b in pairs:
        one = e(sc)
        flat_b, flat_one = pd.json_normalize(b).iloc[0].to_dict(), pd.json_normalize(one).iloc[0].to_dict()
        assert set(flat_b) == set(flat_one)
        for k, v in flat_b.items():
            if isinstance(v, str):
                assert v == flat_one[k], k
            else:
                np.testing.assert_allclose(v, flat_one[k], rtol=1e-9, atol=1e-9, err_msg=k)
