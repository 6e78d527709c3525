"""Pack heat: the reversible term signed with the current, underbody convection from the vehicle speed (Eqs. 12-15)."""
import numpy as np
import pytest

from evtms.components.battery import (BatteryParameters, PackParameters, battery_heat_generation_watts, battery_step,
                                      battery_step_at_conductance, conductance_air_series,
                                      conductance_air_watts_per_kelvin)
from evtms.components.fluids import KELVIN as K

PARAMS = BatteryParameters()
CONST = PARAMS.constants()
AREA = PARAMS.area_bottom_square_meters
KMH = 1.0 / 3.6


R_CELL = CONST.resistance_cell
_NOMINAL_WATTS_PER_AMP = PackParameters().cells_total * PackParameters().voltage_cell_nominal_volts


def _amps(pwr_watts):
    """Cell current of a pack power at the nominal voltage (the paper's Eq. 14)."""
    return pwr_watts / _NOMINAL_WATTS_PER_AMP


def _joule_watts(pwr_watts, const=CONST):
    i = _amps(pwr_watts)
    return const.number_cells * i * i * const.resistance_cell


def _reversible_watts(pwr_watts, temp_k, const=CONST):
    return battery_heat_generation_watts(_amps(pwr_watts), R_CELL, temp_k, const) - _joule_watts(pwr_watts, const)


# ---------------------------------------------------------------- reversible heat
@pytest.mark.parametrize("temp_celsius", [-40.0, 25.0, 50.0])
@pytest.mark.parametrize("pwr_watts", [2000.0, 5000.0, 30000.0, 150000.0])
def test_reversible_heat_heats_on_discharge_and_cools_on_regeneration(temp_celsius, pwr_watts):
    """dU/dT < 0 (the declared NCA/NMC value): -I T dU/dT > 0 on discharge, < 0 on charge, same size."""
    t = K + temp_celsius
    assert CONST.entropy_coefficient < 0.0
    discharge, regen = _reversible_watts(pwr_watts, t), _reversible_watts(-pwr_watts, t)
    i = _amps(pwr_watts)
    assert discharge == pytest.approx(-CONST.number_cells * i * t * CONST.entropy_coefficient, rel=1e-12)
    assert discharge > 0.0 > regen
    assert regen == pytest.approx(-discharge, rel=1e-12)
    # the Joule part heats in both directions, so charging is the cooler direction
    assert battery_heat_generation_watts(_amps(-pwr_watts), R_CELL, t, CONST) < battery_heat_generation_watts(_amps(pwr_watts), R_CELL, t, CONST)


def test_reversible_heat_follows_the_sign_of_the_entropy_coefficient():
    t = K + 25.0
    positive = PARAMS.replace(entropy_coefficient_volts_per_kelvin=1e-4).constants()
    zero = PARAMS.replace(entropy_coefficient_volts_per_kelvin=0.0).constants()
    assert _reversible_watts(5000.0, t, positive) < 0.0 < _reversible_watts(-5000.0, t, positive)
    assert battery_heat_generation_watts(_amps(5000.0), R_CELL, t, zero) == battery_heat_generation_watts(_amps(-5000.0), R_CELL, t, zero)
    assert battery_heat_generation_watts(_amps(5000.0), R_CELL, t, zero) == pytest.approx(_joule_watts(5000.0), rel=1e-12)


def test_slow_regeneration_cools_the_pack_fast_regeneration_heats_it():
    """Below |I| = T |dU/dT| / R the entropic cooling of a charge beats its Joule heat (13 kW at 25 °C)."""
    t = K + 25.0
    i_cross = t * abs(CONST.entropy_coefficient) / CONST.resistance_cell  # A per cell
    p_cross = i_cross * _NOMINAL_WATTS_PER_AMP
    assert 10e3 < p_cross < 16e3
    assert battery_heat_generation_watts(_amps(-0.5 * p_cross), R_CELL, t, CONST) < 0.0
    assert battery_heat_generation_watts(_amps(-p_cross), R_CELL, t, CONST) == pytest.approx(0.0, abs=1e-9)
    assert battery_heat_generation_watts(_amps(-2.0 * p_cross), R_CELL, t, CONST) > 0.0
    assert battery_heat_generation_watts(_amps(0.5 * p_cross), R_CELL, t, CONST) > 0.0


def test_a_charge_discharge_cycle_leaves_only_the_joule_heat():
    """Reversibility: equal charge and discharge at one temperature generate 2 I^2 R, nothing of first order in I."""
    t = K + 10.0
    for p in (1000.0, 20000.0):
        cycle = battery_heat_generation_watts(_amps(p), R_CELL, t, CONST) + battery_heat_generation_watts(_amps(-p), R_CELL, t, CONST)
        assert cycle == pytest.approx(2.0 * _joule_watts(p), rel=1e-12)


# ---------------------------------------------------------------- underbody convection
def test_underbody_conductance_is_the_parked_value_at_rest_and_rises_with_speed():
    speeds = np.array([0.0, 1.0, 5.0, 20.0, 50.0, 90.0, 130.0, 200.0]) * KMH
    g = np.array([conductance_air_watts_per_kelvin(v, CONST) for v in speeds])
    assert g[0] == CONST.conductance_air == PARAMS.h_air_watts_per_square_meter_kelvin * AREA
    assert np.all(np.diff(g) > 0.0)
    # driving at 50-130 km/h: clearly above natural convection, below the enclosure's cap
    cap = (CONST.conductance_air ** 3 + (AREA / PARAMS.resistance_enclosure_square_meter_kelvin_per_watt) ** 3) ** (1 / 3)
    h = g / AREA
    assert np.all(g < cap)
    assert 1.3 * PARAMS.h_air_watts_per_square_meter_kelvin < h[4] < h[6] < cap / AREA
    # reversing: the magnitude of the speed counts
    assert conductance_air_watts_per_kelvin(-50.0 * KMH, CONST) == g[4]


def test_underbody_conductance_hand_value_without_enclosure():
    """R'' = 0: Churchill-Usagi (n = 3) of natural convection and the turbulent flat plate, by hand at 100 km/h."""
    p = PARAMS.replace(resistance_enclosure_square_meter_kelvin_per_watt=0.0)
    v = 100.0 * KMH
    re = p.ratio_underbody_air_speed * v * p.length_underbody_flow_meters / p.kinematic_viscosity_air_square_meters_per_second
    assert re > 5e5  # turbulent
    h_f = (0.037 * re ** 0.8 * p.prandtl_air ** (1 / 3) * p.thermal_conductivity_air_watts_per_meter_kelvin
           / p.length_underbody_flow_meters)
    assert 30.0 < h_f < 70.0  # ~2e6 Reynolds over 2.1 m of underbody air
    h = (p.h_air_watts_per_square_meter_kelvin ** 3 + h_f ** 3) ** (1 / 3)
    assert conductance_air_watts_per_kelvin(v, p.constants()) == pytest.approx(h * AREA, rel=1e-12)


def test_a_series_of_underbody_conductances_is_the_conductance_of_each_speed_and_steps_the_pack_the_same():
    """The co-simulation's per-drive series (:func:`conductance_air_series`) and the step that takes a conductance
    give the numbers of the speed-based calls (to round-off: each compiled caller may fuse its multiply-adds
    differently, 1 ulp)."""
    speeds = np.array([0.0, -3.0, 0.4, 7.5, 19.0, 36.1, 0.0])
    series = np.full(speeds.shape[0], np.nan)
    conductance_air_series(speeds, CONST, series)
    assert series.tolist() == pytest.approx([conductance_air_watts_per_kelvin(v, CONST) for v in speeds], rel=1e-15)
    assert series[0] == series[-1] == CONST.conductance_air and series[3] > series[2] > series[0]
    for v, g in zip(speeds, series):
        by_speed = battery_step(K + 10.0, _amps(20e3), R_CELL, K - 7.0, v, 0.1, K + 15.0, 1.0, CONST)
        by_conductance = battery_step_at_conductance(K + 10.0, _amps(20e3), R_CELL, K - 7.0, g, 0.1, K + 15.0, 1.0,
                                                     CONST)
        assert by_conductance == pytest.approx(by_speed, rel=1e-14, abs=1e-12)


def test_underbody_conductance_degenerate_cases():
    still_air = PARAMS.replace(ratio_underbody_air_speed=0.0).constants()
    assert conductance_air_watts_per_kelvin(30.0, still_air) == pytest.approx(still_air.conductance_air, rel=1e-12)
    no_floor = PARAMS.replace(area_bottom_square_meters=0.0).constants()
    assert conductance_air_watts_per_kelvin(30.0, no_floor) == 0.0
    no_natural = PARAMS.replace(h_air_watts_per_square_meter_kelvin=0.0).constants()
    assert conductance_air_watts_per_kelvin(0.0, no_natural) == 0.0 < conductance_air_watts_per_kelvin(1.0, no_natural)


# ---------------------------------------------------------------- the step
def test_step_uses_the_speed_for_the_air_path_and_closes_the_balance():
    rng = np.random.default_rng(3)
    t, t_loop = K + 30.0, K + 15.0
    for _ in range(2000):
        p = float(rng.uniform(-60e3, 120e3))
        v = float(rng.uniform(0.0, 130.0 * KMH))
        m = float(rng.choice([0.0, 0.05, 0.3]))
        t_amb = K - 40.0 if rng.random() < 0.5 else K + 50.0
        r = battery_step(t, _amps(p), R_CELL, t_amb, v, m, t_loop, 1.0, CONST)
        assert r.q_air_watts == pytest.approx(conductance_air_watts_per_kelvin(v, CONST) * (t_amb - t), rel=1e-12)
        assert r.q_generation_watts == battery_heat_generation_watts(_amps(p), R_CELL, t, CONST)
        assert CONST.capacitance * (r.temp_battery_kelvin - t) == pytest.approx(
            r.q_generation_watts + r.q_air_watts + r.q_coolant_watts, rel=1e-9, abs=1e-6)  # C T eps ~ 1e-8 W
        t = r.temp_battery_kelvin


@pytest.mark.parametrize("t_amb_celsius", [-40.0, 50.0])
@pytest.mark.parametrize("speed_kmh", [0.0, 50.0, 130.0])
def test_pack_without_current_relaxes_to_ambient(t_amb_celsius, speed_kmh):
    """No current, no coolant: monotone approach to ambient without overshoot, faster when driving."""
    t_amb = K + t_amb_celsius
    v = speed_kmh * KMH
    t = K + 20.0
    g = conductance_air_watts_per_kelvin(v, CONST)
    tau = CONST.capacitance / g  # s
    steps = int(5.0 * tau / 10.0)
    gap = abs(t - t_amb)
    for _ in range(steps):
        r = battery_step(t, _amps(0.0), R_CELL, t_amb, v, 0.0, K, 10.0, CONST)
        assert r.q_generation_watts == 0.0 and r.q_coolant_watts == 0.0
        assert abs(r.temp_battery_kelvin - t_amb) < gap + 1e-12  # moves towards ambient
        assert (r.temp_battery_kelvin - t_amb) * (t - t_amb) >= 0.0  # never crosses it
        gap, t = abs(r.temp_battery_kelvin - t_amb), r.temp_battery_kelvin
    assert gap < 0.01 * abs(20.0 - t_amb_celsius)  # e^-5 of the start
    assert (g > CONST.conductance_air) == (speed_kmh > 0.0)  # tau 3.1 h parked, ~2 h at 50-130 km/h


# ---------------------------------------------------------------- in the coupled loop
@pytest.mark.parametrize("case", ["winter_run", "summer_run"])
def test_cosim_passes_signed_current_and_speed_to_the_pack(case, request):
    """Every step's pack heat is Eq. (13) of the equivalent circuit's signed current and resistance, and Eq. (15)
    at that step's speed; the current is the one that delivers the step's terminal power."""
    ts = request.getfixturevalue(case).timeseries
    demand = ts["pwr_battery_traction_watts"].to_numpy()[1:] + ts["pwr_tms_watts"].to_numpy()[:-1]
    p = ts["pwr_battery_watts"].to_numpy()[1:]
    np.testing.assert_allclose(p, demand + ts["pwr_regen_refused_watts"].to_numpy()[1:]
                               - ts["pwr_discharge_unmet_watts"].to_numpy()[1:], rtol=1e-12, atol=1e-6)
    pack = PackParameters()
    i_cell = ts["current_battery_amps"].to_numpy()[1:] / pack.cells_per_brick
    r_cell = ts["resistance_battery_ohms"].to_numpy()[1:] * pack.cells_per_brick / pack.bricks_in_series
    np.testing.assert_allclose(ts["voltage_battery_volts"].to_numpy()[1:] * ts["current_battery_amps"].to_numpy()[1:],
                               p, rtol=1e-9, atol=1e-6)
    t_prev = ts["temp_battery_celsius"].to_numpy()[:-1] + K
    t_amb = ts["temp_amb_celsius"].to_numpy()[1:] + K
    v = ts["speed_meters_per_second"].to_numpy()[1:]
    q_gen = ts["q_battery_generation_watts"].to_numpy()[1:]
    q_air = ts["q_battery_air_watts"].to_numpy()[1:]
    expected_gen = np.array([battery_heat_generation_watts(a, r, b, CONST) for a, r, b in zip(i_cell, r_cell, t_prev)])
    expected_air = np.array([conductance_air_watts_per_kelvin(a, CONST) for a in v]) * (t_amb - t_prev)
    np.testing.assert_allclose(q_gen, expected_gen, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(q_air, expected_air, rtol=1e-9, atol=1e-9)
    # the Joule part of the pack heat is the loss the equivalent circuit charges to the state of charge
    joule = CONST.number_cells * i_cell ** 2 * r_cell
    np.testing.assert_allclose(joule, ts["pwr_battery_loss_watts"].to_numpy()[1:], rtol=1e-9, atol=1e-9)
    # gentle regeneration cools the pack, driving and stops heat it
    assert np.any((p < 0.0) & (q_gen < 0.0)) and np.all(q_gen[p > 0.0] > 0.0)
