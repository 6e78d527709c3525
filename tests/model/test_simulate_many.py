"""evtms.simulate_many: the same summaries (and time series) as a loop of evtms.simulate, batch by batch."""
import math

import numpy as np
import pytest

import evtms
from evtms import Scenario
from evtms.model import cosim
from evtms.model.simulation import trace_for

RTOL = 1e-9

#: A mixed batch: seasons, WHR strategies, edge ambients, occupants, sun, humid air, thermal management off,
#: another vehicle with its own thermal set (its own constants: a group of its own), a short parked run.
BATCH = [
    Scenario(season="winter", whr="S0", repeats=1),
    Scenario(season="winter", whr="S1", temp_whr_on_celsius=40.0, temp_whr_off_celsius=10.0, repeats=1),
    Scenario(season="winter", whr="S2", q_whr_watts=400.0, repeats=1),
    Scenario(season="winter", temp_amb_celsius=-40.0, repeats=1),
    Scenario(season="summer", temp_amb_celsius=50.0, repeats=1),
    Scenario(season="summer", solar_direct_watts_per_square_meter=0.0, solar_diffuse_watts_per_square_meter=0.0, occupants=1, repeats=1),
    Scenario(season="off", repeats=1),
    Scenario(season="winter", temp_amb_celsius=2.0, relative_humidity_percent=90.0, repeats=1),
    Scenario(season="winter", thermal_management="off", battery_policy="cold-only", repeats=1),
    Scenario(season="winter", vehicle="2020 Chevrolet Bolt EV thrml.yaml", repeats=1),
]


def _compare(path, ref, got):
    if isinstance(ref, dict):
        assert set(ref) == set(got), path
        for k in ref:
            _compare(f"{path}.{k}", ref[k], got[k])
    elif isinstance(ref, float):
        assert isinstance(got, float), path
        assert got == pytest.approx(ref, rel=RTOL, abs=1e-12, nan_ok=True), path
    else:
        assert got == ref, path


@pytest.fixture(scope="module")
def singles():
    return [evtms.simulate(s) for s in BATCH]


@pytest.fixture(scope="module")
def batch():
    return evtms.simulate_many(BATCH, timeseries=True, threads=2)


def test_summaries_equal_simulate(singles, batch):
    assert len(batch) == len(BATCH)
    for s, one, many in zip(BATCH, singles, batch):
        assert many.scenario is s  # in input order
        _compare(repr(s), one.summary, many.summary)


def test_timeseries_equal_simulate(singles, batch):
    for one, many in zip(singles, batch):
        assert list(one.columns) == list(many.columns)
        for name, col in one.columns.items():
            np.testing.assert_array_equal(many.columns[name], col, err_msg=name)


def test_energy_closes_in_the_batch(batch):
    """The batch's own integrals: TMS energy = sum of its components' energies (Eqs. 13-14), and the
    chemical energy exceeds the terminal energy by the (non-negative) battery losses."""
    for r in batch:
        s = r.summary
        pwr = s["pwr_tms_avg_watts"]
        assert pwr["total"] == pytest.approx(sum(pwr[c] for c in cosim.TMS_POWER_COMPONENTS), rel=1e-12)
        assert s["energy_tms_joules"] == pytest.approx(pwr["total"] * s["duration_seconds"], rel=1e-9)
        assert s["energy_battery_loss_joules"] >= 0.0
        assert sum(s["cabin_mode_seconds"].values()) == pytest.approx(s["duration_seconds"], rel=1e-12)


def test_thread_count_does_not_change_results(batch):
    one_thread = evtms.simulate_many(BATCH[:4], threads=1)
    for a, b in zip(one_thread, batch[:4]):
        _compare("threads", b.summary, a.summary)
        assert a.columns == {}  # summaries only


def test_overrides_apply_to_every_scenario():
    """A thermal override reaches every run of the batch: a backup heater of 0 W leaves none of its energy."""
    runs = evtms.simulate_many(BATCH[3:4] + BATCH[0:1], thermal={"control": {"pwr_backup_heater_rated_watts": 0.0}})
    for s, r in zip(BATCH[3:4] + BATCH[0:1], runs):
        assert r.summary["energy_backup_heater_joules"] == 0.0
        _compare("override", evtms.simulate(s, thermal={"control": {"pwr_backup_heater_rated_watts": 0.0}}).summary,
                 r.summary)


def test_one_thermal_configuration_per_scenario():
    """A list of overrides, one per scenario (the parameter samples of an uncertainty campaign): each run
    gets its own, groups of equal constants or not."""
    thermals = [{"control": {"temp_cabin_setpoint_celsius": 26.0}}, None,
                {"control": {"temp_cabin_setpoint_celsius": 20.0}}, None]
    scenarios = [BATCH[5], BATCH[0], BATCH[5], BATCH[4]]
    runs = evtms.simulate_many(scenarios, thermal=thermals, threads=2)
    for s, t, r in zip(scenarios, thermals, runs):
        _compare("per-scenario", evtms.simulate(s, thermal=t).summary, r.summary)
    # a cooler set point in summer: more compressor power, and the comfort figures follow the set point
    assert runs[2].summary["pwr_tms_avg_watts"]["compressor"] > runs[0].summary["pwr_tms_avg_watts"]["compressor"]
    with pytest.raises(evtms.ParameterError):
        evtms.simulate_many(scenarios, thermal=thermals[:2])


def test_depleted_drive_matches_simulate():
    """A drive that empties the pack: the first step below the window's bottom, with and without the TMS."""
    s = Scenario(season="winter", temp_amb_celsius=-20.0, cycle="wltc3b", repeats=17)
    one = evtms.simulate(s).summary
    many = evtms.simulate_many([s])[0].summary
    _compare("depleted", one, many)
    assert many["depleted"] and many["time_depleted_seconds"] is not None
    assert math.isfinite(many["range_miles"])


def test_rejects_non_scenarios():
    with pytest.raises(evtms.ParameterError):
        evtms.simulate_many([{"season": "winter"}])


def test_empty_batch():
    assert evtms.simulate_many([]) == []


def _summaries_without_cached_references(scenarios):
    cosim._REFERENCES.items.clear()
    out = []
    for s in scenarios:
        cosim._REFERENCES.items.clear()  # every run computes its own reference without thermal management
        out.append(evtms.simulate(s).summary)
    return out


#: Runs sharing a drive, ambient and pack start (one reference without thermal management) and runs that do not.
SHARED = [Scenario(season="winter", whr="S1", temp_whr_on_celsius=30.0 + 2.0 * i, temp_whr_off_celsius=5.0 + i,
                   repeats=1) for i in range(3)] + [
    Scenario(season="winter", whr="S2", q_whr_watts=300.0, repeats=1),
    Scenario(season="winter", whr="S2", q_whr_watts=300.0, temp_amb_celsius=-12.0, repeats=1),
    Scenario(season="winter", whr="S0", repeats=2)]


def test_a_shared_reference_gives_the_summaries_of_runs_computing_their_own():
    """The reference without thermal management is computed once per drive, ambient and pack start (in a batch, and
    across simulate calls): the summaries equal those of runs that each computed it."""
    reference = _summaries_without_cached_references(SHARED)
    cosim._REFERENCES.items.clear()
    batch = [r.summary for r in evtms.simulate_many(SHARED, threads=2)]  # computed once per key in the batch
    cached = [evtms.simulate(s).summary for s in SHARED]  # from the cache
    again = [r.summary for r in evtms.simulate_many(SHARED, threads=1)]  # the batch from the cache
    for ref, *others in zip(reference, batch, cached, again):
        for other in others:
            assert other == ref
    assert len({s["range_no_tms_miles"] for s in reference}) == 3  # three keys: the ambients and the repeats


def test_the_cached_reference_is_read_only_and_shared_only_by_equal_keys():
    trace = trace_for(SHARED[0])
    cfg = cosim.ThermalConfig()
    cosim._REFERENCES.items.clear()
    a, b = (cosim.run(trace, s, cfg) for s in SHARED[:2])
    assert np.shares_memory(a.soc_no_tms, b.soc_no_tms) and not a.soc_no_tms.flags.writeable
    warm = cosim.run(trace, SHARED[0], cfg, initial=cosim.initial_state_soaked(-2.0, 0.0))  # another pack start
    assert not np.shares_memory(warm.soc_no_tms, a.soc_no_tms)
    weather = cosim.run(trace, SHARED[0], cfg, weather={"temp_amb_celsius": -5.0})  # per-step ambient: not cached
    assert not np.shares_memory(weather.soc_no_tms, a.soc_no_tms)
    np.testing.assert_array_equal(weather.soc_no_tms, a.soc_no_tms)  # the same ambient, given per step


def test_a_batch_holds_each_distinct_drive_once_and_every_run_reads_its_own():
    cfg = cosim.ThermalConfig()
    weather = {"temp_amb_celsius": np.linspace(-8.0, -2.0, trace_for(SHARED[0]).time_seconds.shape[0])}
    drives = [cosim.prepare(trace_for(s), s, cfg)[1] for s in SHARED]
    drives.append(cosim.prepare(trace_for(SHARED[0]), SHARED[0], cfg, weather=weather)[1])  # a weather series
    at, arrays = cosim._distinct_drives(drives)
    # the first four share a drive (-5 degC), then -12 degC, two repeats and the series: four distinct
    assert len(set(at.tolist())) == 4 and len(set(at[:4].tolist())) == 1
    assert arrays[0].shape[0] == sum(drives[k].time_seconds.shape[0] for k in (0, 4, 5, 6))
    for j, drive in enumerate(drives):
        n = drive.time_seconds.shape[0]
        for field, a in zip(drive, arrays):
            np.testing.assert_array_equal(a[at[j]:at[j] + n], field)
