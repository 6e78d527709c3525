"""Coupled co-simulation (evtms.model.cosim via evtms.simulate): physical invariants and paper regressions.

Every coupled run is computed once per module (fixtures below); a 2 x WLTC
run takes ~0.2 s after the drive trace is cached.
"""
import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

import evtms
from evtms.core import paper
from evtms.core.parameters import command_line_message
from evtms.components.battery import BatteryParameters
from evtms.components.cabin import CabinParameters
from evtms.components.control import MODE_COOLING, MODE_HEATING, ControlParameters
from evtms.components.heat_pump import HeatPumpParameters
from evtms.components.motor import MotorParameters
from evtms.model import cosim
from evtms.model.powertrain import METERS_PER_MILE, range_meters
from evtms.model.simulation import trace_for

CABIN = CabinParameters().constants()
BATTERY = BatteryParameters().constants()
MOTOR = MotorParameters().constants()
CONTROL = ControlParameters()

#: Paper's optimal S1 thresholds at -5 °C ("WHR mode definition", GA result).
S1_OPT = dict(temp_whr_on_celsius=paper.value("temp_whr_on_s1_celsius"),
              temp_whr_off_celsius=paper.value("temp_whr_off_s1_celsius"))
#: Paper's optimal S2 recovery heat at -5 °C.
S2_OPT = dict(q_whr_watts=paper.value("q_whr_s2_watts"))

#: Passive case: thermal management off, parked, no sun, nobody on board, no electronics.
PASSIVE = dict(season="off", cycle="parked", occupants=0,
               solar_direct_watts_per_square_meter=0.0, solar_diffuse_watts_per_square_meter=0.0)
NO_ELECTRONICS = {"cabin": {"pwr_electronics_watts": 0.0}}


# --------------------------------------------------------------------------- #
# cached runs
# --------------------------------------------------------------------------- #
@pytest.fixture(scope="module")
def runs():
    """The coupled 2 x WLTC runs used by several tests, by name."""
    scenarios = {
        "summer": evtms.Scenario(season="summer"),
        "winter": evtms.Scenario(season="winter"),
        "winter_s1": evtms.Scenario(season="winter", whr="S1", **S1_OPT),
        "winter_s2": evtms.Scenario(season="winter", whr="S2", **S2_OPT),
        "off": evtms.Scenario(season="off"),
    }
    return {k: evtms.simulate(sc) for k, sc in scenarios.items()}


@pytest.fixture(scope="module")
def passive():
    """Passive parked runs: no sun, and 800 W/m2 sun at several absorptivities/transmittances."""
    out = {"dark": evtms.simulate(evtms.Scenario(**PASSIVE), thermal=NO_ELECTRONICS)}
    for a, t in [(0.2, 0.5), (0.5, 0.5), (0.8, 0.5), (0.5, 0.2), (0.5, 0.8)]:
        sc = evtms.Scenario(**{**PASSIVE, "solar_direct_watts_per_square_meter": 800.0,
                               "absorptivity": a, "transmittance": t})
        out[(a, t)] = evtms.simulate(sc, thermal=NO_ELECTRONICS)
    return out


def _dt(ts: pd.DataFrame) -> np.ndarray:
    """Step lengths: the flow recorded at sample i acts over the step (t[i-1], t[i]]; sample 0 is the initial state."""
    t = ts["time_seconds"].to_numpy()
    return np.diff(t, prepend=t[0])


def _integral(ts: pd.DataFrame, q: np.ndarray) -> float:
    dt = _dt(ts)
    return float(np.dot(q[1:], dt[1:]))


# --------------------------------------------------------------------------- #
# 1. heat-balance closure per node
# --------------------------------------------------------------------------- #
NODES = {
    "cabin_air": (CABIN.capacitance_air_joules_per_kelvin, "temp_cabin_celsius",
                  ["load_shell_watts", "load_interior_mass_watts", "load_occupants_watts",
                   "load_ventilation_watts", "load_electronics_watts", "load_supply_air_watts"], []),
    "shell": (CABIN.capacitance_shell_joules_per_kelvin, "temp_shell_celsius",
              ["q_shell_solar_watts", "q_shell_exterior_watts", "q_shell_radiation_watts",
               "q_shell_convection_watts"], []),
    "interior": (CABIN.capacitance_interior_joules_per_kelvin, "temp_interior_celsius",
                 ["q_interior_solar_watts", "q_interior_convection_watts", "q_interior_radiation_watts"], []),
    "battery": (BATTERY.capacitance, "temp_battery_celsius",
                ["q_battery_generation_watts", "q_battery_air_watts", "q_battery_coolant_watts"], []),
    "motor": (MOTOR.capacitance, "temp_motor_celsius", ["q_motor_generation_watts"], ["q_motor_coolant_watts"]),
}


@pytest.mark.parametrize("case", ["summer", "winter", "winter_s1"])
@pytest.mark.parametrize("node", list(NODES))
def test_node_heat_balance_closes(runs, case, node):
    """C (T_end - T_start) equals the time integral of the node's recorded heat flows within 0.5 %.

    0.5 % is the acceptance limit against the stored energy. Each step is
    energy-consistent by construction, so the residual should be float
    round-off: a second check bounds it by 1e-9 of the gross heat throughput
    ∫Σ|q| dt, which also catches a one-step misalignment between recorded
    flows and temperatures (that shifts the integral by 4e-8 to 2e-4 of it).
    """
    ts = runs[case].timeseries
    cap, temp, plus, minus = NODES[node]
    stored = cap * (ts[temp].iloc[-1] - ts[temp].iloc[0])
    q = sum(ts[c].to_numpy() for c in plus) - sum((ts[c].to_numpy() for c in minus), np.zeros(len(ts)))
    flows = _integral(ts, q)
    assert abs(stored) > 1e3, "the node should change its stored energy over a coupled run"
    assert flows == pytest.approx(stored, rel=5e-3)
    gross = _integral(ts, sum(np.abs(ts[c].to_numpy()) for c in plus + minus))
    assert abs(flows - stored) <= 1e-9 * gross + 1e-3


def test_initial_state_is_ambient(runs):
    """Sample 0 is the initial state: every node at ambient, no heat flow recorded."""
    for case in ("summer", "winter"):
        ts = runs[case].timeseries
        t_amb = ts["temp_amb_celsius"].iloc[0]
        for _, temp, plus, minus in NODES.values():
            assert ts[temp].iloc[0] == pytest.approx(t_amb, abs=1e-12)
            for c in plus + minus:
                assert ts[c].iloc[0] == 0.0


# --------------------------------------------------------------------------- #
# 2. heat pump delivers what the cabin air receives
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("case", ["summer", "winter", "winter_s1"])
def test_heat_pump_cabin_heat_reaches_supply_air_through_the_exchanger_mass(runs, case):
    """Heat pump (and backup heater) heat goes into the cabin-side exchanger mass, which hands it to the supply air.

    Per step: the exchanger's air-side heat is the supply-air heat (1e-9); over the run: what the heat pump put in
    equals what the air received plus what the exchanger still holds, C (T_hx - T_cab) at the end.
    """
    ts = runs[case].timeseries
    heat_pump_mode = ts["cabin_mode"].isin([MODE_HEATING, MODE_COOLING]).to_numpy()
    on = ts["pwr_compressor_watts"].to_numpy() > 0.0
    assert on.sum() > 1000
    q_hp = ts["q_heat_pump_cabin_watts"].to_numpy()
    q_air = ts["q_cabin_exchanger_air_watts"].to_numpy()
    q_sup = ts["load_supply_air_watts"].to_numpy()
    np.testing.assert_allclose(q_sup[heat_pump_mode], q_air[heat_pump_mode], rtol=1e-9, atol=1e-6)
    dt = np.diff(ts["time_seconds"].to_numpy())
    c = HeatPumpParameters().capacitance_cabin_exchanger_joules_per_kelvin
    stored = c * (ts["temp_cabin_exchanger_celsius"].iloc[-1] - ts["temp_cabin_celsius"].iloc[-1])
    assert np.sum((q_hp - q_air)[1:] * dt) == pytest.approx(stored, rel=1e-6, abs=1.0)
    if case == "summer":
        assert np.all(q_hp[on] <= 0.0)
    else:
        assert np.all(q_hp[on] >= 0.0)


def test_heat_pump_first_law_pure_whr(runs):
    """S1 with WHR active: motor loop is the only evaporator source, so Q_cond = Q_whr + W_comp (Eq. 22)."""
    ts = runs["winter_s1"].timeseries
    m = (ts["whr_active"] == 1).to_numpy() & (ts["pwr_compressor_watts"].to_numpy() > 0.0)
    assert m.sum() > 100
    q_cond = ts["q_heat_pump_cabin_watts"].to_numpy()[m]
    rhs = ts["q_whr_watts"].to_numpy()[m] + ts["pwr_compressor_watts"].to_numpy()[m]
    np.testing.assert_allclose(q_cond, rhs, rtol=1e-6, atol=1e-6)


# --------------------------------------------------------------------------- #
# 3. signs of the cabin loads (paper, "Thermal load")
# --------------------------------------------------------------------------- #
def test_summer_load_signs(runs):
    """Summer (35 °C, 800 W/m2): the sun-heated shell heats the 25 °C cabin air; supply air cools it."""
    ts = runs["summer"].timeseries
    loads = runs["summer"].summary["load_cabin_avg_watts"]
    assert ts["load_shell_watts"].mean() > 0.0
    assert loads["shell"] > 0.0
    assert ts["load_supply_air_watts"].mean() < 0.0
    # paper: the shell is the largest share of the load in every season
    parts = {k: v for k, v in loads.items() if k != "total"}
    assert max(parts, key=lambda k: abs(parts[k])) == "shell"


def test_winter_load_signs_and_shell_share(runs):
    """Winter (-5 °C): the shell cools the cabin air and is > 80 % of the heating load (paper); supply air heats."""
    ts = runs["winter"].timeseries
    loads = runs["winter"].summary["load_cabin_avg_watts"]
    assert ts["load_shell_watts"].mean() < 0.0
    assert loads["total"] < 0.0
    share = loads["shell"] / loads["total"]
    assert share > 0.80  # measured 0.825
    assert ts["load_supply_air_watts"].mean() > 0.0
    # over the run the supply air covers the cabin loss plus the air's warm-up from -5 °C to 25 °C
    e_sup = _integral(ts, ts["load_supply_air_watts"].to_numpy())
    e_loss = -loads["total"] * runs["winter"].summary["duration_seconds"]
    warmup = CABIN.capacitance_air_joules_per_kelvin * 30.0
    assert e_sup == pytest.approx(e_loss + warmup, rel=1e-2)


# --------------------------------------------------------------------------- #
# 4. passive cabin
# --------------------------------------------------------------------------- #
def test_passive_parked_stays_at_ambient(passive):
    """No sun, no people, no electronics, TMS off, starting at ambient: nothing moves.

    The battery alone warms by the Bernardi heat of the 250 W base
    auxiliary load (~2 W, < 0.05 K in 1 h), bounded by that heat.
    """
    r = passive["dark"]
    ts = r.timeseries
    t_amb = ts["temp_amb_celsius"].iloc[0]
    for col in ("temp_cabin_celsius", "temp_shell_celsius", "temp_interior_celsius", "temp_motor_celsius"):
        np.testing.assert_allclose(ts[col].to_numpy(), t_amb, atol=1e-9)
    rise = ts["temp_battery_celsius"].to_numpy() - t_amb
    assert rise.min() >= -1e-12
    assert BATTERY.capacitance * rise[-1] <= _integral(ts, ts["q_battery_generation_watts"].to_numpy()) + 1e-6
    assert rise[-1] < 0.1
    assert r.summary["energy_tms_joules"] == 0.0
    assert r.summary["duration_seconds"] == 3600.0


def test_passive_sun_warms_cabin(passive):
    """800 W/m2 on a parked car: the cabin air ends well above ambient and the solar gain heats shell and interior."""
    ts = passive[(0.5, 0.5)].timeseries
    t_amb = ts["temp_amb_celsius"].iloc[0]
    assert ts["temp_cabin_celsius"].iloc[-1] > t_amb + 5.0  # measured +19 K
    assert ts["temp_interior_celsius"].iloc[-1] > ts["temp_cabin_celsius"].iloc[-1]
    assert np.all(np.diff(ts["temp_cabin_celsius"].to_numpy()) >= -1e-9)


@pytest.mark.parametrize("knob", ["absorptivity", "transmittance"])
def test_passive_more_solar_gain_hotter_cabin(passive, knob):
    """Higher shell absorptivity or window transmittance → hotter cabin (Eqs. 2 and 8)."""
    keys = [(0.2, 0.5), (0.5, 0.5), (0.8, 0.5)] if knob == "absorptivity" else [(0.5, 0.2), (0.5, 0.5), (0.5, 0.8)]
    t_end = [passive[k].summary["temp_final_celsius"]["cabin"] for k in keys]
    assert t_end[0] < t_end[1] - 1.0 < t_end[2] - 2.0


# --------------------------------------------------------------------------- #
# 5. winter PTC
# --------------------------------------------------------------------------- #
def test_winter_ptc_preheats_pack(runs):
    """From -5 °C the PTC runs at rated power until the pack first reaches 20 °C, then switches off.

    Energy: C_bat (T(t20) - T0) = E_ptc + E_gen + E_air with E_air < 0, so
    E_ptc >= C_bat ΔT - E_gen (ΔT >= 25 K) and E_ptc <= C_bat ΔT + hA_air (T_max - T_amb) t20.
    """
    ts = runs["winter"].timeseries
    t_bat = ts["temp_battery_celsius"].to_numpy()
    p_ptc = ts["pwr_ptc_watts"].to_numpy()
    target = CONTROL.temp_ptc_target_celsius
    rated = CONTROL.pwr_ptc_rated_watts
    assert t_bat[0] == pytest.approx(-5.0)
    reached = np.flatnonzero(t_bat >= target)
    assert reached.size, "the pack never reaches 20 °C"
    i20 = int(reached[0])
    assert np.all(p_ptc[1:i20 + 1] == rated)
    assert p_ptc[i20 + 1] == 0.0
    # no restart within the run unless the pack falls below the restart threshold
    if t_bat[i20:].min() >= CONTROL.temp_ptc_restart_celsius:
        assert np.all(p_ptc[i20 + 1:] == 0.0)

    dt = _dt(ts)
    sl = slice(1, i20 + 1)
    e_ptc = float(np.dot(p_ptc[sl], dt[sl]))
    e_gen = float(np.dot(ts["q_battery_generation_watts"].to_numpy()[sl], dt[sl]))
    d_t = t_bat[i20] - t_bat[0]
    assert d_t >= 25.0
    assert e_gen >= 0.0
    assert e_ptc >= BATTERY.capacitance * 25.0 - e_gen
    assert e_ptc >= BATTERY.capacitance * d_t - e_gen
    loss_bound = BATTERY.conductance_air * (t_bat[: i20 + 1].max() - (-5.0)) * float(dt[sl].sum())
    t_loop = ts["temp_battery_coolant_celsius"].to_numpy()
    in_loop = BATTERY.capacitance_coolant_loop * (t_loop[i20] - t_loop[0])
    assert e_ptc <= BATTERY.capacitance * d_t + in_loop + loss_bound
    # the PTC heat reaches the pack through the coolant loop: what the pack took plus what the loop holds
    e_cool = float(np.dot(ts["q_battery_coolant_watts"].to_numpy()[sl], dt[sl]))
    assert e_ptc == pytest.approx(e_cool + in_loop, rel=1e-9)
    assert np.all(t_loop[1:i20 + 1] > t_bat[1:i20 + 1])


# --------------------------------------------------------------------------- #
# 6. motor temperature limit
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("case", ["summer", "winter", "winter_s1", "winter_s2"])
def test_motor_stays_below_setpoint(runs, case):
    """The motor loop keeps the motor below its 75 °C control temperature over 2 x WLTC."""
    t_mot = runs[case].timeseries["temp_motor_celsius"].to_numpy()
    assert t_mot.max() < paper.value("temp_motor_max_celsius")
    assert runs[case].summary["temp_motor_max_celsius"] == pytest.approx(t_mot.max())


# --------------------------------------------------------------------------- #
# 7. waste heat recovery
# --------------------------------------------------------------------------- #
def test_whr_s1_saves_heat_pump_power(runs):
    """S1 at the paper's optimum (T_on 63.2, T_off 11.4 °C) lowers the heat-pump power vs S0.

    Paper: -16 % (772.9 → 649.0 W). Our saving (measured -17 %) must lie
    within the paper's saving ± 6 points: the paper's component parameters are
    unpublished, ours are sourced independently.
    """
    p0 = runs["winter"].summary["pwr_heat_pump_avg_watts"]
    p1 = runs["winter_s1"].summary["pwr_heat_pump_avg_watts"]
    assert p1 < p0
    saving = paper.value("savings_s1_percent")
    assert saving - 6.0 <= 100.0 * (1.0 - p1 / p0) <= saving + 6.0
    assert runs["winter_s1"].summary["whr_active_seconds"] > 0.0
    # WHR does not touch the PTC or the cabin
    assert runs["winter_s1"].summary["pwr_tms_avg_watts"]["ptc"] == pytest.approx(
        runs["winter"].summary["pwr_tms_avg_watts"]["ptc"], rel=1e-2)
    assert runs["winter_s1"].summary["range_miles"] > runs["winter"].summary["range_miles"]


def test_whr_s1_raises_evaporating_temperature(runs):
    """While WHR is active the evaporator sits on the warm motor loop, above the S0 air-source evaporator."""
    s0 = runs["winter"].timeseries
    s1 = runs["winter_s1"].timeseries
    m = ((s1["whr_active"] == 1) & (s1["pwr_compressor_watts"] > 0) & (s0["pwr_compressor_watts"] > 0)).to_numpy()
    assert m.sum() > 100
    te1 = s1["temp_evap_celsius"].to_numpy()[m]
    te0 = s0["temp_evap_celsius"].to_numpy()[m]
    assert np.all(np.isfinite(te1)) and np.all(np.isfinite(te0))
    assert np.all(te1 > te0)
    assert te0.max() < -5.0  # air source evaporates below the -5 °C ambient
    # S1 follows the hysteresis: WHR only after the motor reached T_on
    active = s1["whr_active"].to_numpy() == 1
    first = int(np.flatnonzero(active)[0])
    assert s1["temp_motor_celsius"].to_numpy()[first - 1] >= S1_OPT["temp_whr_on_celsius"]
    assert s1["temp_motor_celsius"].to_numpy()[:first - 1].max() < S1_OPT["temp_whr_on_celsius"]


def test_whr_s0_never_active(runs):
    assert runs["winter"].timeseries["whr_active"].sum() == 0
    assert runs["winter"].summary["whr_active_seconds"] == 0.0


@pytest.mark.parametrize("kwargs,flag", [
    (dict(season="winter", whr="S1", temp_whr_on_celsius=-3.0, temp_whr_off_celsius=-5.0), "--t-on"),  # < T_amb+3
    (dict(season="winter", whr="S1", temp_whr_on_celsius=76.0, temp_whr_off_celsius=10.0), "--t-on"),  # > 75
    (dict(season="winter", whr="S1", temp_whr_on_celsius=30.0, temp_whr_off_celsius=28.0), "--t-off"),  # > T_on-3
    (dict(season="winter", whr="S1", temp_whr_on_celsius=30.0, temp_whr_off_celsius=-6.0), "--t-off"),  # < T_amb
    (dict(season="winter", whr="S1", temp_whr_on_celsius=30.0), "--whr S1"),
    (dict(season="winter", whr="S2", q_whr_watts=99.0), "--q-whr"),
    (dict(season="winter", whr="S2", q_whr_watts=701.0), "--q-whr"),
    (dict(season="winter", whr="S2"), "--q-whr"),
    (dict(season="winter", thermal_management="off", whr="S1", **S1_OPT), "--whr"),
    (dict(season="off", whr="S2", q_whr_watts=400.0), "--whr"),
    (dict(season="winter", whr="S0", **S1_OPT), "--t-on"),
    (dict(season="winter", whr="S1", q_whr_watts=400.0, **S1_OPT), "--q-whr"),
])
def test_whr_constraints_rejected(kwargs, flag):
    """Paper, "Constraints": T_on ∈ [T_amb+3, 75], T_off ∈ [T_amb, T_on-3], Q_whr ∈ [100, 700]; WHR needs thermal management.

    The message names the field (``Scenario.temp_whr_on_celsius``); the command line shows its flag."""
    with pytest.raises(evtms.ParameterError) as err:
        evtms.Scenario(**kwargs)
    assert "Scenario." in str(err.value) and " --" not in f" {err.value}"
    assert flag in command_line_message(str(err.value))


@pytest.mark.parametrize("kwargs", [
    dict(season="winter", whr="S1", temp_whr_on_celsius=-2.0, temp_whr_off_celsius=-5.0),  # both limits exact
    dict(season="winter", whr="S1", temp_whr_on_celsius=0.0, temp_whr_off_celsius=-5.0),
    dict(season="winter", whr="S1", temp_whr_on_celsius=75.0, temp_whr_off_celsius=72.0),
    dict(season="winter", whr="S2", q_whr_watts=100.0),
    dict(season="winter", whr="S2", q_whr_watts=700.0),
])
def test_whr_constraints_boundaries_accepted(kwargs):
    """The constraint intervals are closed: their end points are valid (T_amb = -5 °C)."""
    evtms.Scenario(**kwargs)


# --------------------------------------------------------------------------- #
# 8. summary contract
# --------------------------------------------------------------------------- #
TOP_KEYS = ["range_miles", "range_no_tms_miles", "range_reduction_percent", "distance_meters",
            "duration_seconds", "energy_traction_joules", "energy_tms_joules", "pwr_tms_avg_watts",
            "load_cabin_avg_watts", "temp_final_celsius", "temp_cabin_min_celsius", "temp_cabin_max_celsius",
            "time_to_setpoint_seconds", "pwr_heat_pump_avg_watts", "energy_battery_chemical_joules", "depleted",
            "time_depleted_seconds", "capacity_limited_seconds", "energy_backup_heater_joules",
            "time_cabin_outside_band_seconds", "unmet_cabin_kelvin_hours", "time_battery_outside_window_seconds",
            "cabin_mode_seconds"]
NESTED = {
    "pwr_tms_avg_watts": {"compressor", "fans", "pumps", "ptc", "backup_heater", "defrost", "total"},
    "cabin_mode_seconds": {"idle", "heating", "cooling", "ventilation"},
    "load_cabin_avg_watts": {"shell", "interior_mass", "occupants", "ventilation", "electronics", "fresh_air",
                             "total"},
    "temp_final_celsius": {"cabin", "battery", "motor"},
}


@pytest.mark.parametrize("case", ["summer", "winter", "winter_s1", "winter_s2", "off"])
def test_summary_contract(runs, case):
    s = runs[case].summary
    for k in TOP_KEYS:
        assert k in s, k
    for k, sub in NESTED.items():
        assert set(s[k]) == sub, k
    json.dumps(s, allow_nan=False)  # raises on NaN/inf
    pwr = s["pwr_tms_avg_watts"]
    assert pwr["total"] == pytest.approx(pwr["compressor"] + pwr["fans"] + pwr["pumps"] + pwr["ptc"]
                                         + pwr["backup_heater"], rel=1e-12)
    assert s["pwr_heat_pump_avg_watts"] == pytest.approx(pwr["compressor"] + pwr["fans"] + pwr["pumps"],
                                                         rel=1e-12, abs=1e-12)
    loads = s["load_cabin_avg_watts"]
    assert loads["total"] == pytest.approx(sum(v for k, v in loads.items() if k != "total"), rel=1e-12)
    assert s["duration_seconds"] == 3600.0
    assert s["energy_tms_joules"] == pytest.approx(pwr["total"] * s["duration_seconds"], rel=1e-6, abs=1e-6)
    tr = trace_for(runs[case].scenario)
    assert s["range_miles"] * METERS_PER_MILE == pytest.approx(
        range_meters(tr, s["energy_battery_chemical_joules"]), rel=1e-9)
    assert s["energy_battery_chemical_joules"] > s["energy_traction_joules"] + s["energy_tms_joules"]
    assert s["range_reduction_percent"] == pytest.approx(100.0 * (1.0 - s["range_miles"] / s["range_no_tms_miles"]),
                                                         rel=1e-9, abs=1e-9)
    ts = runs[case].timeseries
    assert s["temp_final_celsius"]["cabin"] == ts["temp_cabin_celsius"].iloc[-1]
    assert s["temp_cabin_min_celsius"] <= s["temp_final_celsius"]["cabin"] <= s["temp_cabin_max_celsius"]
    for name in ("pwr_compressor_watts", "pwr_fans_watts", "pwr_pumps_watts", "pwr_ptc_watts",
                 "pwr_backup_heater_watts"):
        assert ts[name].min() >= 0.0, name
    np.testing.assert_allclose(ts["pwr_tms_watts"], ts["pwr_compressor_watts"] + ts["pwr_fans_watts"]
                               + ts["pwr_pumps_watts"] + ts["pwr_ptc_watts"] + ts["pwr_backup_heater_watts"],
                               rtol=1e-12, atol=1e-9)


def test_summary_off_season_has_no_tms(runs):
    s = runs["off"].summary
    assert s["energy_tms_joules"] == 0.0
    assert s["range_reduction_percent"] == 0.0
    assert s["time_to_setpoint_seconds"] is None


@pytest.mark.parametrize("case", ["summer", "winter"])
def test_cabin_reaches_and_holds_setpoint(runs, case):
    """Active seasons: the cabin reaches 25 ± 1 °C and ends there."""
    s = runs[case].summary
    assert s["time_to_setpoint_seconds"] is not None and s["time_to_setpoint_seconds"] < 600.0
    assert s["temp_final_celsius"]["cabin"] == pytest.approx(25.0, abs=0.5)


# --------------------------------------------------------------------------- #
# 9. range reduction vs the paper
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("case,band", [("summer", (12.0, 16.0)), ("winter", (25.0, 31.0))])
def test_range_reduction_in_paper_band(runs, case, band):
    """Paper, "Driving range assessment": 12-16 % summer, 25-31 % winter (2 x WLTC).

    Assert the paper's band widened by 4 percentage points each side, because
    the paper's vehicle/thermal parameters (Tables S1-S3) are unpublished and
    ours are sourced independently, and because evtms models what the paper
    leaves out: the pack loses heat to the underbody air flow, so the PTC
    works harder while driving (+2.1 points in winter), and the backup heater
    covers the heat pump's start-up and the 50 °C supply limit (+1.0 point).
    Measured with the estimates: summer 13.7 %, winter 34.1 %; the
    paper-calibrated set is the one fitted to the paper's values
    (``evtms calibrate``, notebook 08).
    """
    red = runs[case].summary["range_reduction_percent"]
    assert band[0] - 4.0 <= red <= band[1] + 4.0


def test_range_reduction_ordering(runs):
    """Winter costs more range than summer; WHR S1 recovers some of it."""
    s = {k: runs[k].summary["range_reduction_percent"] for k in ("summer", "winter", "winter_s1")}
    assert s["summer"] < s["winter_s1"] < s["winter"]


# --------------------------------------------------------------------------- #
# 10. refrigerant table vs CoolProp
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("season", ["summer", "winter"])
def test_exact_properties_match_table(runs, season):
    """CoolProp at every step vs the default property table: TMS energy within 1 % (measured < 0.01 %)."""
    exact = evtms.simulate(evtms.Scenario(season=season), thermal={"exact": True}).summary
    table = runs[season].summary
    assert exact["energy_tms_joules"] == pytest.approx(table["energy_tms_joules"], rel=1e-2)
    assert exact["range_reduction_percent"] == pytest.approx(table["range_reduction_percent"], abs=0.2)


# --------------------------------------------------------------------------- #
# 11. command line
# --------------------------------------------------------------------------- #
def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "evtms", *args], capture_output=True, text=True, cwd=cwd)


def test_cli_summer_json(runs):
    p = _cli("simulate", "--season", "summer", "--json")
    assert p.returncode == 0, p.stderr
    s = json.loads(p.stdout)
    for k in TOP_KEYS:
        assert k in s, k
    for k, sub in NESTED.items():
        assert set(s[k]) == sub
    # the CLI runs the same model as the API
    assert s["range_reduction_percent"] == pytest.approx(runs["summer"].summary["range_reduction_percent"], rel=1e-9)


def test_cli_parked_timeseries(tmp_path):
    out = tmp_path / "ts.csv"
    p = _cli("simulate", "--cycle", "parked", "--duration", "600", "--season", "off", "--timeseries", str(out))
    assert p.returncode == 0, p.stderr
    df = pd.read_csv(out)
    for col in ("time_seconds", "speed_meters_per_second", "temp_cabin_celsius", "temp_shell_celsius",
                "temp_interior_celsius", "temp_battery_celsius", "temp_motor_celsius"):
        assert col in df.columns, col
    assert df["time_seconds"].iloc[-1] - df["time_seconds"].iloc[0] == 600.0
    assert (df["speed_meters_per_second"] == 0.0).all()
    assert np.isfinite(df["temp_cabin_celsius"]).all()


def test_cli_solar_flags_mirror_scenario():
    """--solar-direct/--absorptivity/--transmittance map onto the Scenario fields."""
    p = _cli("simulate", "--cycle", "parked", "--duration", "600", "--season", "off", "--solar-direct", "800",
             "--absorptivity", "0.8", "--transmittance", "0.2", "--json")
    assert p.returncode == 0, p.stderr
    s = json.loads(p.stdout)
    ref = evtms.simulate(evtms.Scenario(season="off", cycle="parked", duration_seconds=600.0,
                                        solar_direct_watts_per_square_meter=800.0,
                                        absorptivity=0.8, transmittance=0.2)).summary
    assert s["temp_final_celsius"]["cabin"] == pytest.approx(ref["temp_final_celsius"]["cabin"], rel=1e-12)
    assert s["scenario"]["absorptivity"] == 0.8 and s["scenario"]["transmittance"] == 0.2


def test_cli_whr_constraint_error():
    """T_on below T_amb + 3 (-5 + 3 = -2 °C): exit 2, one line naming --t-on, nothing on stdout."""
    p = _cli("simulate", "--whr", "S1", "--season", "winter", "--t-on", "-3", "--t-off", "-5")
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1
    assert "--t-on" in lines[0]
    assert "Traceback" not in p.stderr
    assert p.stdout == ""


# --------------------------------------------------------------------------- #
# 8. paper comparison table
# --------------------------------------------------------------------------- #
def test_paper_table_states_bounds_as_the_paper(runs):
    from evtms.app.report import paper_comparison

    table = paper_comparison(runs["summer"].summary, runs["winter"].summary)
    assert table.loc["summer mean TMS power (W)", "paper"] == "> 1200 W"
    assert table.loc["summer compressor share (%)", "paper"] == "> 60 %"
    assert table.loc["motor maximum, summer (°C)", "paper"] == "< 75 °C"
    assert table.loc["range without TMS (mi)", "paper_value"] == paper.value("range_no_tms_miles")
    assert table.loc["summer compressor share (%)", "paper_value"] == 100 * paper.value("compressor_share_summer_min")
    assert table.loc["winter range reduction (%)", "evtms"] == pytest.approx(
        runs["winter"].summary["range_reduction_percent"], abs=0.05)


@pytest.mark.parametrize("scenario", [
    evtms.Scenario(season="winter"), evtms.Scenario(season="summer"), evtms.Scenario(season="off"),
    evtms.Scenario(season="winter", temp_amb_celsius=1.0, relative_humidity_percent=90.0),
], ids=["winter", "summer", "off", "humid-frost"])
def test_the_compiled_reductions_equal_the_numpy_reference(scenario):
    """The summary's reductions (compiled, step by step) against the NumPy formulation, on one run each."""
    trace = trace_for(scenario)
    cfg = cosim.ThermalConfig()
    _, drive, _ = cosim.prepare(trace, scenario, cfg)
    th = cosim.run(trace, scenario, cfg)
    out = np.array([th.timeseries[c] for c in cosim.COLUMNS])
    red = np.empty(len(cosim.REDUCTIONS))
    ctl = cfg.control
    cosim._reductions(np.ascontiguousarray(out.T), drive.time_seconds, ctl.temp_cabin_setpoint_celsius,
                      ctl.temp_cabin_comfort_band_kelvin,
                      ctl.time_comfort_grace_seconds, ctl.temp_battery_window_min_celsius,
                      ctl.temp_battery_window_max_celsius, red)
    reference = cosim._reductions_numpy(dict(zip(cosim.COLUMNS, out)), drive.time_seconds, ctl)
    assert list(reference) == list(cosim.REDUCTIONS)
    for name, value in zip(cosim.REDUCTIONS, red):
        assert value == pytest.approx(reference[name], rel=1e-12, abs=1e-9), name
    if scenario.relative_humidity_percent:
        assert reference["defrost_cycles"] > 0  # the case exercises the defrost count


def test_a_drive_carries_its_packs_underbody_conductance_computed_once_per_trace_and_pack():
    """The loop reads the pack's underbody conductance (Eq. 15) from the drive: each step's value is the conductance
    at the step's speed (to the round-off of a fused multiply-add); runs of one trace and pack share one read-only
    series, another pack gets its own."""
    from evtms.components.battery import conductance_air_watts_per_kelvin
    scenario = evtms.Scenario(season="winter")
    trace = trace_for(scenario)
    cfg = cosim.ThermalConfig()
    consts, drive, _ = cosim.prepare(trace, scenario, cfg)
    g = drive.conductance_battery_air_watts_per_kelvin
    speed = drive.speed_meters_per_second
    assert g.shape == speed.shape and not g.flags.writeable
    picks = np.flatnonzero(speed > 0.0)[::97].tolist() + [int(np.argmin(speed))]
    assert [float(g[i]) for i in picks] == pytest.approx(
        [conductance_air_watts_per_kelvin(float(speed[i]), consts.battery) for i in picks], rel=1e-15)
    colder = scenario.replace(temp_amb_celsius=3.0)
    assert cosim.prepare(trace, colder, cfg)[1].conductance_battery_air_watts_per_kelvin is g
    other = cfg.with_overrides({"battery": {"ratio_underbody_air_speed": 0.1}})
    g_other = cosim.prepare(trace, scenario, other)[1].conductance_battery_air_watts_per_kelvin
    assert g_other is not g and np.all(g_other[speed > 1.0] < g[speed > 1.0])


@pytest.mark.parametrize("rows", [1, 7, 8, 9, 17, len(cosim.COLUMNS)])
def test_time_integrals_of_every_row_are_the_step_sums_whatever_the_row_count(rows):
    """``sum_i v[i] (t[i] - t[i-1])`` per row (the blocks of eight rows and the rows left over alike), on uneven
    steps; one row summed alone gives the same number as in a block."""
    rng = np.random.default_rng(rows)
    time_s = np.cumsum(rng.uniform(0.5, 2.0, 301))
    values = rng.normal(0.0, 1e3, (rows, time_s.shape[0]))
    got = cosim.time_integrals(values, time_s)
    want = (values[:, 1:] * np.diff(time_s)).sum(axis=1)
    assert got == pytest.approx(want, rel=1e-11, abs=1e-9)
    assert [float(cosim.time_integrals(values[k:k + 1], time_s)[0]) for k in range(rows)] == got.tolist()
