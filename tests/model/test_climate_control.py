"""All-weather climate control: mode from demand, honest capacity, dynamics, battery policy, shortfall reporting.

Each test states the physical expectation it checks; the ambient edges (-30 and 45 °C, no sun and
full sun) are covered, not only the paper's two operating points.
"""
import subprocess
import sys

import numpy as np
import pytest

import evtms
from evtms.components.control import MODE_COOLING, MODE_HEATING, MODE_IDLE, MODE_VENTILATION, ControlParameters
from evtms.model.cosim import ThermalConfig
from evtms.components.heat_pump import CompressorParameters, HeatPumpParameters
from evtms.components.refrigerant import default_table

NO_SUN = dict(solar_direct_watts_per_square_meter=0.0, solar_diffuse_watts_per_square_meter=0.0)
CTL = ControlParameters()


def _sim(**kw):
    return evtms.simulate(evtms.Scenario(**kw))


@pytest.mark.parametrize("season", ["summer", "winter", "neutral"])
def test_mild_day_needs_little_conditioning(season):
    """22 °C without sun under any preset: cabin ends at 25 ± 1.5 °C, mean TMS power < 50 W, range loss < 1 %."""
    s = _sim(season=season, temp_amb_celsius=22.0, **NO_SUN).summary
    assert abs(s["temp_final_celsius"]["cabin"] - 25.0) <= 1.5
    assert s["pwr_tms_avg_watts"]["total"] < 50.0
    assert s["range_reduction_percent"] < 1.0
    assert s["capacity_limited_seconds"] == 0.0
    assert s["cabin_mode_seconds"]["cooling"] == 0.0


def test_summer_preset_in_the_cold_heats():
    """The season presets conditions only: at -10 °C the summer preset heats the cabin to its set point."""
    r = _sim(season="summer", temp_amb_celsius=-10.0)
    s = r.summary
    assert s["cabin_mode_seconds"]["heating"] > 0.9 * s["duration_seconds"]
    assert s["cabin_mode_seconds"]["cooling"] == 0.0
    assert abs(s["temp_final_celsius"]["cabin"] - 25.0) <= CTL.temp_cabin_comfort_band_kelvin
    assert s["pwr_tms_avg_watts"]["ptc"] > 0.0  # paper policy heats the pack from -10 °C


def test_winter_preset_in_the_heat_cools():
    """The winter preset at 35 °C with 800 W/m² direct sun cools the cabin to its set point."""
    s = _sim(season="winter", temp_amb_celsius=35.0, solar_direct_watts_per_square_meter=800.0).summary
    assert s["cabin_mode_seconds"]["cooling"] > 0.9 * s["duration_seconds"]
    assert s["cabin_mode_seconds"]["heating"] == 0.0
    assert abs(s["temp_final_celsius"]["cabin"] - 25.0) <= CTL.temp_cabin_comfort_band_kelvin
    assert s["pwr_tms_avg_watts"]["ptc"] == 0.0


def test_mode_changes_during_a_run():
    """A cold morning under strong sun: the controller starts heating, then stops heating and cools or ventilates."""
    ts = _sim(season="neutral", temp_amb_celsius=14.0, solar_direct_watts_per_square_meter=1000.0).timeseries
    mode = ts["cabin_mode"].to_numpy()
    first_heat = np.flatnonzero(mode == MODE_HEATING)
    assert first_heat.size and first_heat[0] < 60
    later = mode[first_heat[0] + 600:]
    assert np.isin(later, (MODE_COOLING, MODE_VENTILATION)).any()


def test_idle_hvac_draws_no_fan_power():
    """Below the mode-on demand the HVAC idles: no supply air; with every flow zero no fan or pump draws power."""
    from evtms.components.cabin import cabin_climate_command, climate_state_initial
    from evtms.components.heat_pump import fan_and_pump_power_watts

    cfg = ThermalConfig()
    ctl, cc = cfg.control.constants(), cfg.cabin.constants(cfg.fluids)
    t = ctl.temp_cabin_setpoint_kelvin
    for demand in (0.0, 0.5 * ctl.pwr_cabin_mode_on_watts, -0.5 * ctl.pwr_cabin_mode_on_watts):
        cmd = cabin_climate_command(climate_state_initial(), demand, t, t - 10.0, np.nan, np.nan, 1.0, ctl, cc)
        assert cmd.mode == MODE_IDLE and cmd.mass_flow_supply_kgps == 0.0 and cmd.q_request_watts == 0.0
    assert fan_and_pump_power_watts(cfg.heat_pump.constants(cfg.fluids), 0.0, 0.0, 0.0, 0.0, 0.0) == (0.0, 0.0)
    # in a run, idle steps with the coolant loops at rest draw no fan power
    ts = _sim(season="neutral", cycle="parked", duration_seconds=600.0, occupants=0).timeseries
    idle = ((ts["cabin_mode"] == MODE_IDLE) & (ts["mass_flow_battery_coolant_kilograms_per_second"] == 0.0)
            & (ts["mass_flow_motor_coolant_kilograms_per_second"] == 0.0))
    assert idle.sum() >= 1
    assert (ts.loc[idle, "pwr_fans_watts"] == 0.0).all() and (ts.loc[idle, "pwr_pumps_watts"] == 0.0).all()


def test_economizer_ventilates_instead_of_cooling():
    """Cabin warmer than the set point with cool outside air: outside air, no compressor."""
    from evtms.components.cabin import cabin_climate_command, climate_state_initial

    cfg = ThermalConfig()
    ctl, cc = cfg.control.constants(), cfg.cabin.constants(cfg.fluids)
    t = ctl.temp_cabin_setpoint_kelvin
    start = climate_state_initial()
    cmd = cabin_climate_command(start, -500.0, t + 1.0, t - 8.0, np.nan, np.nan, 1.0, ctl, cc)
    assert cmd.mode == MODE_VENTILATION and cmd.temp_supply_k == t - 8.0
    assert cmd.q_request_watts == pytest.approx(-500.0)
    # priced: outside air wins when its blower needs less than the heat pump, loses when it needs more
    assert cabin_climate_command(start, -500.0, t + 1.0, t - 8.0, 100.0, 20.0, 1.0, ctl, cc).mode == MODE_VENTILATION
    assert cabin_climate_command(start, -500.0, t + 1.0, t - 8.0, 100.0, 150.0, 1.0, ctl, cc).mode == MODE_COOLING
    cmd = cabin_climate_command(start, -500.0, t + 1.0, t + 5.0, np.nan, np.nan, 1.0, ctl, cc)
    assert cmd.mode == MODE_COOLING


def test_cold_extreme_backup_heat_and_shortfall_reported():
    """-30 °C: outdoor air colder than the lowest evaporating temperature (suction-pressure floor), so the backup
    heater carries the cabin; any shortfall is reported."""
    r = _sim(season="neutral", temp_amb_celsius=-30.0)
    s, ts = r.summary, r.timeseries
    hp = HeatPumpParameters()
    assert -30.0 < default_table().t_sat_c(hp.pressure_evap_min_pascal)
    assert s["pwr_tms_avg_watts"]["compressor"] == 0.0  # air source outside the envelope, no WHR: no cycle
    assert s["energy_backup_heater_joules"] > 0.0
    assert ts["pwr_backup_heater_watts"].max() <= CTL.pwr_backup_heater_rated_watts + 1e-9
    assert s["capacity_limited_seconds"] > 0.0
    reached = abs(s["temp_final_celsius"]["cabin"] - 25.0) <= CTL.temp_cabin_comfort_band_kelvin
    short = s["time_cabin_outside_band_seconds"] > 0.0 and s["unmet_cabin_kelvin_hours"] > 0.0
    assert reached or short
    assert short  # with a 5 kW backup heater the cabin does not reach 25 °C within the hour at -30 °C


def test_cli_warns_on_shortfall_in_one_line():
    p = subprocess.run([sys.executable, "-m", "evtms", "simulate", "--t-amb", "-30", "--json"],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("evtms simulate: warning: conditioning fell short")
    q = subprocess.run([sys.executable, "-m", "evtms", "simulate", "--t-amb", "22", "--json"],
                       capture_output=True, text=True)
    assert q.returncode == 0 and q.stderr == ""


def test_range_loss_monotone_away_from_mild():
    """Range loss against one reference (the same drive at 24 °C without TMS) grows monotonically from the mildest
    ambient down to -30 °C and up to 45 °C (no sun).  (The loss against the no-TMS drive at the same ambient,
    ``range_reduction_percent``, need not: in the cold the TMS also saves what the passive pack loses in resistance
    and refused regeneration.)"""
    temps = [-30.0, -20.0, -10.0, 0.0, 10.0, 20.0, 25.0, 35.0, 45.0]
    ref = _sim(season="off", temp_amb_celsius=24.0).summary["range_miles"]
    loss = {t: 100.0 * (1.0 - _sim(season="neutral", temp_amb_celsius=t, **NO_SUN).summary["range_miles"] / ref)
            for t in temps}
    mild = min(loss, key=loss.get)
    assert 15.0 <= mild <= 25.0
    cold = [loss[t] for t in temps if t <= mild]
    hot = [loss[t] for t in temps if t >= mild]
    assert all(a > b for a, b in zip(cold, cold[1:])), loss
    assert all(a < b for a, b in zip(hot, hot[1:])), loss


def test_hot_extreme_cooling_limit_reported():
    """45 °C with full sun: the cooling capacity is at its limit and the summary says so."""
    s = _sim(season="summer", temp_amb_celsius=45.0, solar_direct_watts_per_square_meter=1000.0).summary
    assert s["capacity_limited_seconds"] > 600.0
    assert s["cabin_mode_seconds"]["cooling"] > 0.9 * s["duration_seconds"]


def test_compressor_speed_is_rate_limited():
    """After a cold soak the compressor starts at its minimum speed and ramps up at its rate limit instead of
    jumping to full speed."""
    ts = _sim(season="winter").timeseries
    n = ts["speed_compressor_rpm"].to_numpy()
    dt = np.diff(ts["time_seconds"].to_numpy())
    comp = CompressorParameters()
    ramp = comp.speed_ramp_rpm_per_second
    base = np.maximum(n[:-1], comp.speed_min_rpm)
    assert np.all(n[1:] <= base + ramp * dt + 1e-6)
    assert comp.speed_min_rpm <= n[1] <= comp.speed_min_rpm + ramp + 1e-6


def test_ram_air_replaces_fan_power():
    """Ram air from vehicle speed feeds the outdoor exchanger: without it the fans draw more."""
    base = _sim(season="summer").summary["pwr_tms_avg_watts"]["fans"]
    no_ram = evtms.simulate(evtms.Scenario(season="summer"),
                            thermal={"heat_pump": {"ram_air_velocity_ratio": 0.0}}).summary["pwr_tms_avg_watts"]["fans"]
    assert no_ram > base > 0.0


def test_battery_policies():
    """Paper policy heats the pack to 20 °C from any start below it; cold-only only below 5 °C, to 10 °C."""
    mild = {p: _sim(season="neutral", temp_amb_celsius=10.0, battery_policy=p).summary for p in ("paper", "cold-only")}
    assert mild["paper"]["pwr_tms_avg_watts"]["ptc"] > 0.0
    assert mild["cold-only"]["pwr_tms_avg_watts"]["ptc"] == 0.0
    cold = {p: _sim(season="winter", battery_policy=p).summary for p in ("paper", "cold-only")}
    assert 0.0 < cold["cold-only"]["pwr_tms_avg_watts"]["ptc"] < cold["paper"]["pwr_tms_avg_watts"]["ptc"]
    assert cold["cold-only"]["range_miles"] > cold["paper"]["range_miles"]
    assert cold["paper"]["temp_final_celsius"]["battery"] >= CTL.temp_ptc_restart_celsius - 0.5
    assert cold["cold-only"]["temp_final_celsius"]["battery"] >= CTL.temp_ptc_cold_restart_celsius - 0.5
    with pytest.raises(evtms.ParameterError, match="Scenario.battery_policy"):
        evtms.Scenario(battery_policy="always")


def test_thermal_management_is_its_own_choice():
    """Thermal management off at the winter preset: no TMS power, passive nodes; on by default except season off."""
    assert evtms.Scenario().thermal_management_on
    assert not evtms.Scenario(season="off").thermal_management_on
    assert evtms.Scenario(season="off", thermal_management="on").thermal_management_on
    s = _sim(season="winter", thermal_management="off").summary
    assert s["energy_tms_joules"] == 0.0 and s["range_reduction_percent"] == 0.0
    assert s["time_to_setpoint_seconds"] is None


def test_whr_needs_heating_not_the_winter_label():
    """WHR acts while the heat pump heats, under any preset; in cooling it stays inactive."""
    on = _sim(season="neutral", temp_amb_celsius=-5.0, whr="S2", q_whr_watts=400.0).summary
    assert on["whr_active_seconds"] > 0.0
    hot = _sim(season="summer", whr="S2", q_whr_watts=400.0).summary
    assert hot["whr_active_seconds"] == 0.0


def test_energy_balance_closes_at_the_edges():
    """Cabin air node: stored energy equals the integral of its recorded heat flows at -30, 45 °C and full sun."""
    cfg = ThermalConfig()
    capacitance = cfg.cabin.constants(cfg.fluids).capacitance_air_joules_per_kelvin
    for kw in (dict(temp_amb_celsius=-30.0), dict(temp_amb_celsius=45.0, solar_direct_watts_per_square_meter=1200.0)):
        ts = _sim(season="neutral", **kw).timeseries
        dt = np.diff(ts["time_seconds"].to_numpy())
        flows = sum(ts[c].to_numpy() for c in ("load_shell_watts", "load_interior_mass_watts", "load_occupants_watts",
                                                "load_ventilation_watts", "load_electronics_watts",
                                                "load_supply_air_watts"))
        t = ts["temp_cabin_celsius"].to_numpy()
        stored = capacitance * (t[-1] - t[0])
        assert np.sum(flows[1:] * dt) == pytest.approx(stored, rel=1e-6, abs=1.0)
