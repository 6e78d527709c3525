"""Humid air in the coupled loop: latent load, condensate, anti-fog fresh air, coil frost, per-step weather,
start states and the parked car.

Invariants: the cabin's water and heat balances close; condensate carries the latent heat; dry air (the
default) leaves every humid-air column at zero; frost needs a surface below 0 °C and air above its frost
point; a parked car relaxes to a constant ambient.
"""
import numpy as np
import pytest

import evtms
from evtms.components.cabin import CabinParameters
from evtms.components.humid_air import HumidAirParameters
from evtms.core.parameters import ParameterError, cached_constants
from evtms.model import cosim
from evtms.model.simulation import trace_for

HUMID = HumidAirParameters().constants()
CABIN = CabinParameters().constants()
MASS_AIR = CABIN.capacitance_air_joules_per_kelvin / CABIN.specific_heat_air_joules_per_kilogram_kelvin
HUMID_COLUMNS = ("pwr_defrost_watts", "load_fresh_air_watts", "humidity_ratio_cabin_kilograms_per_kilogram",
                 "load_cabin_latent_watts", "mass_flow_condensate_kilograms_per_second", "mass_frost_kilograms",
                 "fog_risk")


@pytest.fixture(scope="module")
def humid_runs():
    cases = {
        "summer_humid": dict(season="summer", relative_humidity_percent=60.0, occupants=3),
        "winter_frost": dict(season="winter", temp_amb_celsius=1.0, relative_humidity_percent=90.0),
        "winter_fog": dict(season="winter", temp_amb_celsius=-5.0, relative_humidity_percent=80.0, occupants=5),
        "winter_dry_cold": dict(season="winter", temp_amb_celsius=-20.0, relative_humidity_percent=5.0),
        "mild_10": dict(season="winter", temp_amb_celsius=10.0, relative_humidity_percent=95.0),
    }
    return {k: evtms.simulate(evtms.Scenario(**v)) for k, v in cases.items()}


def _dt(ts):
    t = ts["time_seconds"].to_numpy()
    return np.diff(t, prepend=t[0])


def test_dry_air_is_the_default_and_leaves_humid_columns_zero(winter_run, summer_run):
    for run in (winter_run, summer_run):
        assert run.summary["humid_air"] is False
        for c in HUMID_COLUMNS:
            assert np.all(run.timeseries[c].to_numpy() == 0.0), c
        assert run.summary["load_cabin_latent_avg_watts"] == 0.0
        assert run.summary["energy_defrost_joules"] == 0.0
        assert run.summary["pwr_tms_avg_watts"]["defrost"] == 0.0


@pytest.mark.parametrize("case", ["summer_humid", "winter_frost", "winter_fog"])
def test_cabin_water_balance_closes(humid_runs, case):
    """M (W_end - W_0) = sum dt [(x m_sup + m_inf)(W_amb - W_prev) + n m_occ - m_c] (explicit steps, no clipping
    at saturation in these cases)."""
    ts = humid_runs[case].timeseries
    occupants = humid_runs[case].scenario.occupants
    w = ts["humidity_ratio_cabin_kilograms_per_kilogram"].to_numpy()
    scen = humid_runs[case].scenario
    w_amb = cosim.humidity_ratio_series(ts["temp_amb_celsius"].to_numpy(), scen.relative_humidity_percent,
                                        scen.pressure_pascals)
    m_inf = occupants * CABIN.conductance_vent_per_person_watts_per_kelvin / \
        CABIN.specific_heat_air_joules_per_kilogram_kelvin
    m_fresh = ts["fraction_fresh_air"].to_numpy() * ts["mass_flow_supply_air_kilograms_per_second"].to_numpy() + m_inf
    dt = _dt(ts)
    flow = m_fresh[1:] * (w_amb[1:] - w[:-1]) + occupants * HUMID.moisture_per_occupant \
        - ts["mass_flow_condensate_kilograms_per_second"].to_numpy()[1:]
    assert MASS_AIR * (w[-1] - w[0]) == pytest.approx(float(np.dot(flow, dt[1:])), rel=1e-9, abs=1e-12)


def test_condensate_carries_the_latent_heat(humid_runs):
    """The latent load is the condensate's heat of vaporisation at the air temperature (ASHRAE Eq. 32)."""
    run = humid_runs["summer_humid"]
    ts = run.timeseries
    dt = _dt(ts)
    m_c = ts["mass_flow_condensate_kilograms_per_second"].to_numpy()
    latent = float(np.dot(ts["load_cabin_latent_watts"].to_numpy(), dt))
    expected = float(np.dot(m_c * (HUMID.latent_heat_vaporisation + HUMID.specific_heat_vapour
                                   * ts["temp_cabin_celsius"].shift(1).bfill().to_numpy()), dt))
    assert latent > 1e5, "a humid summer drive condenses water on the evaporator"
    assert latent == pytest.approx(expected, rel=2e-3)
    assert run.summary["mass_condensate_kilograms"] == pytest.approx(float(np.dot(m_c, dt)))
    # the cabin is dried below the ambient's humidity and stays below saturation
    w = ts["humidity_ratio_cabin_kilograms_per_kilogram"].to_numpy()
    w_amb = cosim.humidity_ratio_series(ts["temp_amb_celsius"].to_numpy()[:1], 60.0, 101325.0)[0]
    assert w[-1] < w_amb


def test_latent_load_costs_compressor_power(summer_run, humid_runs):
    """The same summer drive in humid air: the evaporator also condenses water, so the compressor works more;
    the occupants' sensible heat is their total heat less the latent heat of their moisture."""
    dry, humid = summer_run.summary, humid_runs["summer_humid"].summary
    assert humid["pwr_tms_avg_watts"]["compressor"] > dry["pwr_tms_avg_watts"]["compressor"]
    latent_per_person = HUMID.moisture_per_occupant * HUMID.latent_heat_vaporisation
    ts = humid_runs["summer_humid"].timeseries
    assert ts["load_occupants_watts"].iloc[-1] == pytest.approx(
        CABIN.pwr_driver_watts + 2 * CABIN.pwr_passenger_watts - 3 * latent_per_person)


@pytest.mark.parametrize("case", ["summer_humid", "winter_frost", "winter_fog"])
def test_cabin_air_heat_balance_closes_with_fresh_air(humid_runs, case):
    ts = humid_runs[case].timeseries
    terms = [f"load_{t}_watts" for t in cosim.CABIN_LOAD_TERMS] + ["load_supply_air_watts"]
    q = sum(ts[c].to_numpy() for c in terms)
    dt = _dt(ts)
    stored = CABIN.capacitance_air_joules_per_kelvin * (ts["temp_cabin_celsius"].iloc[-1]
                                                        - ts["temp_cabin_celsius"].iloc[0])
    gross = float(np.dot(sum(np.abs(ts[c].to_numpy()) for c in terms)[1:], dt[1:]))
    assert abs(float(np.dot(q[1:], dt[1:])) - stored) <= 1e-9 * gross + 1e-3


def test_anti_fog_fresh_air_in_heating(humid_runs):
    """Five people in a -5 °C humid winter: recirculation would fog the glass, so part of the supply is fresh air;
    that fresh air is a (negative) load on the cabin and the glass stays clear."""
    run = humid_runs["winter_fog"]
    ts = run.timeseries
    heating = ts["cabin_mode"].to_numpy() == 1
    x = ts["fraction_fresh_air"].to_numpy()
    assert heating.any() and x[heating].max() > 0.05
    fresh = ts["load_fresh_air_watts"].to_numpy()[heating & (x > 0)]
    assert np.all(fresh <= 0.0) and np.mean(fresh < 0.0) > 0.99  # zero only while the cabin is still at ambient
    assert run.summary["load_cabin_avg_watts"]["fresh_air"] < 0.0
    assert run.summary["time_fog_risk_seconds"] == 0.0


def test_frost_needs_a_cold_surface_and_humid_air(humid_runs):
    frost = humid_runs["winter_frost"].summary
    assert frost["defrost_cycles"] >= 1
    # each defrost melts at least the trigger mass of frost (its latent heat of fusion)
    assert frost["energy_defrost_joules"] >= frost["defrost_cycles"] * HUMID.mass_frost_defrost * \
        HUMID.latent_heat_fusion * 0.999
    assert frost["pwr_tms_avg_watts"]["defrost"] > 0.0
    dry_cold = humid_runs["winter_dry_cold"]
    assert dry_cold.timeseries["mass_frost_kilograms"].max() < 0.2 * HUMID.mass_frost_defrost
    assert dry_cold.summary["defrost_cycles"] == 0


def test_per_step_weather_and_start_state():
    """Constant weather arrays give the scalar run exactly; a start state other than the soak is used."""
    scen = evtms.Scenario(season="winter")
    trace = trace_for(scen)
    n = trace.time_seconds.shape[0]
    base = cosim.run(trace, scen)
    arrays = cosim.run(trace, scen, weather={"temp_amb_celsius": np.full(n, -5.0),
                                             "solar_diffuse_watts_per_square_meter": np.full(n, 200.0)})
    assert np.array_equal(base.timeseries["pwr_tms_watts"], arrays.timeseries["pwr_tms_watts"])
    warm = cosim.initial_state_soaked(25.0)._replace(temp_battery_kelvin=20.0 + 273.15)
    started = cosim.run(trace, scen, initial=warm)
    assert started.timeseries["temp_cabin_celsius"][0] == pytest.approx(25.0)
    assert started.summary["pwr_tms_avg_watts"]["total"] < base.summary["pwr_tms_avg_watts"]["total"]
    # a cold front through the drive: the ambient column follows the weather
    ramp = np.linspace(5.0, -5.0, n)
    cold = cosim.run(trace, scen, weather={"temp_amb_celsius": ramp})
    assert np.allclose(cold.timeseries["temp_amb_celsius"], ramp)
    with pytest.raises(ParameterError, match="unknown key"):
        cosim.run(trace, scen, weather={"temp_ambient": ramp})
    with pytest.raises(ParameterError, match="not finite"):
        cosim.run(trace, scen, weather={"temp_amb_celsius": np.full(n, np.nan)})


def test_parked_car_relaxes_to_a_constant_ambient_and_warms_in_the_sun():
    cfg = cosim.ThermalConfig()
    consts = cached_constants(cfg, 0.5, 0.5, "paper", True)
    parked = consts.cabin._replace(pwr_electronics_watts=0.0)
    hot = cosim.InitialState(45 + 273.15, 50 + 273.15, 40 + 273.15, 35 + 273.15, 80 + 273.15, 30 + 273.15, 0.01, 0.1)
    t = np.arange(0.0, 3 * 86400.0 + 1, 300.0)
    n = t.shape[0]
    end = cosim.park(hot, t, np.full(n, 10.0), np.zeros(n), np.zeros(n), np.full(n, 0.005), 101325.0, True, consts,
                     parked)
    for k in ("temp_cabin_kelvin", "temp_shell_kelvin", "temp_interior_kelvin", "temp_motor_kelvin",
              "temp_battery_coolant_kelvin"):
        assert getattr(end, k) == pytest.approx(10 + 273.15, abs=0.3), k
    assert end.temp_battery_kelvin == pytest.approx(10 + 273.15, abs=1.5)  # the pack's time constant is a day
    assert end.mass_frost_kilograms == 0.1
    assert end.humidity_ratio_cabin_kilograms_per_kilogram <= 0.01
    sunny = cosim.park(end, t[:37], np.full(37, 10.0), np.full(37, 700.0), np.full(37, 100.0), np.full(37, 0.005),
                       101325.0, True, consts, parked)
    assert sunny.temp_cabin_kelvin > 10 + 273.15 + 5.0


def test_relative_humidity_bounds():
    with pytest.raises(ParameterError, match="relative_humidity_percent"):
        evtms.Scenario(relative_humidity_percent=101.0)
    with pytest.raises(ParameterError, match="relative_humidity_percent"):
        evtms.Scenario(relative_humidity_percent=-1.0)


@pytest.mark.parametrize("t_amb", [-40.0, 50.0])
def test_humid_edges_run_and_stay_physical(t_amb):
    run = evtms.simulate(evtms.Scenario(season="winter" if t_amb < 0 else "summer", temp_amb_celsius=t_amb,
                                        relative_humidity_percent=100.0))
    ts = run.timeseries
    w = ts["humidity_ratio_cabin_kilograms_per_kilogram"].to_numpy()
    assert np.all(np.isfinite(w)) and np.all(w >= 0.0)
    assert np.all(ts["load_cabin_latent_watts"].to_numpy() >= 0.0)
    assert np.isfinite(run.summary["range_reduction_percent"])
