"""Physical invariants of the R134a heat pump (evtms.components.refrigerant, evtms.components.heat_pump)."""
import random

import pytest

from evtms.components.fluids import FluidParameters
from evtms.components.heat_pump import (CompressorParameters, HeatPumpParameters, compressor_efficiencies, cooling_step,
                             heating_step, solve_steady)
from evtms.core.parameters import ParameterError
from evtms.components.refrigerant import P_CRITICAL_PASCAL, P_TRIPLE_PASCAL, cycle_point, default_table

K = 273.15
MOTOR = dict(temp_motor_coolant_celsius=40.0, mass_flow_motor_coolant_kilograms_per_second=0.12)


def _grid():
    for te in (-35.0, -20.0, -5.0, 5.0, 20.0):
        for tc in (25.0, 40.0, 55.0, 70.0):
            yield te, tc


def _heating_cases():
    yield dict(q_supply_watts=3000.0, temp_air_in_celsius=15.0, mass_flow_air_kilograms_per_second=0.12,
               temp_amb_celsius=-5.0, source="air")
    yield dict(q_supply_watts=2000.0, temp_air_in_celsius=-10.0, mass_flow_air_kilograms_per_second=0.1,
               temp_amb_celsius=-10.0, source="air")
    yield dict(q_supply_watts=3000.0, temp_air_in_celsius=15.0, mass_flow_air_kilograms_per_second=0.12,
               temp_amb_celsius=-5.0, source="motor", **MOTOR)
    yield dict(q_supply_watts=3000.0, temp_air_in_celsius=15.0, mass_flow_air_kilograms_per_second=0.12,
               temp_amb_celsius=-5.0, source="dual", q_whr_watts=400.0, **MOTOR)
    yield dict(q_supply_watts=9000.0, temp_air_in_celsius=-5.0, mass_flow_air_kilograms_per_second=0.12,
               temp_amb_celsius=-15.0, source="air")  # compressor-speed limited


def _cooling_cases():
    yield dict(q_cabin_watts=2500.0, temp_air_in_celsius=30.0, mass_flow_air_kilograms_per_second=0.12,
               q_chiller_watts=1500.0, temp_battery_coolant_celsius=30.0,
               mass_flow_battery_coolant_kilograms_per_second=0.15, temp_amb_celsius=35.0)
    yield dict(q_cabin_watts=1500.0, temp_air_in_celsius=25.0, mass_flow_air_kilograms_per_second=0.1,
               q_chiller_watts=0.0, temp_battery_coolant_celsius=25.0,
               mass_flow_battery_coolant_kilograms_per_second=0.15, temp_amb_celsius=40.0)
    yield dict(q_cabin_watts=6000.0, temp_air_in_celsius=35.0, mass_flow_air_kilograms_per_second=0.12,
               q_chiller_watts=3000.0, temp_battery_coolant_celsius=35.0,
               mass_flow_battery_coolant_kilograms_per_second=0.15, temp_amb_celsius=40.0)  # limited


def _q_evap_total(s):
    return s.q_evap_air_watts + s.q_evap_motor_watts + s.q_evap_battery_watts + s.q_evap_cabin_watts


# --------------------------------------------------------------------------- cycle
@pytest.mark.parametrize("te, tc", list(_grid()))
def test_cycle_energy_balance_carnot_and_pressures(te, tc):
    c = cycle_point(te, tc)
    assert c["q_cond_j_per_kg"] == pytest.approx(c["q_evap_j_per_kg"] + c["w_comp_j_per_kg"], rel=5e-3)
    assert c["cop_heating"] == pytest.approx(c["cop_cooling"] + 1.0, rel=1e-9)
    assert c["cop_heating"] < (tc + K) / (tc - te)
    assert c["cop_cooling"] < (te + K) / (tc - te)
    for p in (c["p_evap_pa"], c["p_cond_pa"]):
        assert P_TRIPLE_PASCAL < p < P_CRITICAL_PASCAL
    assert c["p_cond_pa"] > c["p_evap_pa"]
    assert c["t_discharge_c"] > tc
    assert c["h_discharge_j_per_kg"] > c["h_discharge_isentropic_j_per_kg"] > c["h_suction_j_per_kg"]


def test_cycle_efficiency_raises_work():
    lo, hi = cycle_point(-5, 45, eta_is=0.5), cycle_point(-5, 45, eta_is=0.8)
    assert lo["w_comp_j_per_kg"] == pytest.approx(hi["w_comp_j_per_kg"] * 0.8 / 0.5, rel=1e-9)


def test_table_matches_exact():
    tab = default_table()
    rng = random.Random(7)
    worst = 0.0
    for _ in range(400):
        te = rng.uniform(-39.0, 29.0)
        tc = rng.uniform(max(te + 3.0, 1.0), 79.0)
        eta = rng.uniform(0.4, 0.8)
        c = cycle_point(te, tc, eta_is=eta)
        p = tab.point(te, tc, eta)
        for key in ("q_evap_j_per_kg", "q_cond_j_per_kg", "w_comp_j_per_kg"):
            worst = max(worst, abs(getattr(p, key) / c[key] - 1.0))
    assert worst < 2e-3


def test_cycle_bad_inputs():
    with pytest.raises(ParameterError, match="t_cond_c"):
        cycle_point(20.0, 10.0)
    with pytest.raises(ParameterError, match="t_evap_c"):
        cycle_point(-150.0, 10.0)
    with pytest.raises(ParameterError, match="t_cond_c"):
        cycle_point(0.0, 120.0)
    with pytest.raises(ParameterError, match="eta_is"):
        cycle_point(0.0, 40.0, eta_is=1.5)
    with pytest.raises(ParameterError, match="superheat_k"):
        cycle_point(0.0, 40.0, superheat_k=-1.0)


# --------------------------------------------------------------------------- steps
@pytest.mark.parametrize("case", list(_heating_cases()))
def test_heating_invariants(case):
    s = heating_step(**case)
    assert s.q_cond_watts == pytest.approx(_q_evap_total(s) + s.pwr_compressor_watts, rel=5e-3)
    assert 0.0 < s.cop < (s.temp_cond_celsius + K) / (s.temp_cond_celsius - s.temp_evap_celsius)
    assert P_TRIPLE_PASCAL < s.p_evap_pa < s.p_cond_pa < P_CRITICAL_PASCAL
    assert s.speed_rpm <= CompressorParameters().speed_max_rpm * 1.001
    assert s.q_cond_watts <= case["q_supply_watts"] * (1 + 1e-9)
    if not s.limited:
        assert s.q_cond_watts == pytest.approx(case["q_supply_watts"], rel=1e-9)
    # condensing temperature from the cabin-condenser balance, Eq. (25)
    c_air = case["mass_flow_air_kilograms_per_second"] * FluidParameters().specific_heat_air_joules_per_kilogram_kelvin
    t_out = case["temp_air_in_celsius"] + s.q_cond_watts / c_air
    assert s.temp_cond_celsius > t_out
    # the outdoor evaporator must be colder than the ambient air it takes heat from
    if s.q_evap_air_watts > 1.0:
        assert s.temp_evap_celsius < case["temp_amb_celsius"]
    ex = heating_step(**case, exact=True)
    assert s.pwr_compressor_watts == pytest.approx(ex.pwr_compressor_watts, rel=1e-2)


@pytest.mark.parametrize("case", list(_cooling_cases()))
def test_cooling_invariants(case):
    s = cooling_step(**case)
    assert s.q_cond_watts == pytest.approx(_q_evap_total(s) + s.pwr_compressor_watts, rel=5e-3)
    assert 0.0 < s.cop < (s.temp_evap_celsius + K) / (s.temp_cond_celsius - s.temp_evap_celsius)
    assert P_TRIPLE_PASCAL < s.p_evap_pa < s.p_cond_pa < P_CRITICAL_PASCAL
    assert s.temp_cond_celsius > case["temp_amb_celsius"]
    assert s.temp_evap_celsius < case["temp_air_in_celsius"]
    assert s.speed_rpm <= CompressorParameters().speed_max_rpm * 1.001
    if not s.limited:
        assert s.q_evap_cabin_watts == pytest.approx(case["q_cabin_watts"], rel=1e-9)
        assert s.q_evap_battery_watts == pytest.approx(case["q_chiller_watts"], rel=1e-9)
    ex = cooling_step(**case, exact=True)
    assert s.pwr_compressor_watts == pytest.approx(ex.pwr_compressor_watts, rel=1e-2)


def test_limited_flags_and_caps():
    s = heating_step(9000.0, -5.0, 0.12, -15.0, "air")
    assert s.limited
    assert s.q_cond_watts < 9000.0
    assert s.speed_rpm == pytest.approx(CompressorParameters().speed_max_rpm, rel=2e-3)
    c = cooling_step(6000.0, 35.0, 0.12, 3000.0, 35.0, 0.15, 40.0)
    assert c.limited and c.q_evap_cabin_watts < 6000.0 and c.q_evap_battery_watts < 3000.0
    # both duties are scaled by the same factor
    assert c.q_evap_cabin_watts / 6000.0 == pytest.approx(c.q_evap_battery_watts / 3000.0, rel=1e-9)


def test_pressures_follow_heat_exchanger_balances():
    base = heating_step(3000.0, 15.0, 0.12, -5.0, "air")
    warm = heating_step(3000.0, 15.0, 0.12, 5.0, "air")
    more = heating_step(4000.0, 15.0, 0.12, -5.0, "air")
    assert warm.p_evap_pa > base.p_evap_pa
    assert warm.pwr_compressor_watts < base.pwr_compressor_watts
    assert more.p_cond_pa > base.p_cond_pa
    assert base.p_evap_pa != pytest.approx(2e5, rel=0.02) or base.p_cond_pa != pytest.approx(14e5, rel=0.02)
    hot = cooling_step(2500.0, 30.0, 0.12, 1500.0, 30.0, 0.15, 40.0)
    mild = cooling_step(2500.0, 30.0, 0.12, 1500.0, 30.0, 0.15, 30.0)
    assert hot.p_cond_pa > mild.p_cond_pa
    assert hot.pwr_compressor_watts > mild.pwr_compressor_watts


def test_cooling_suction_set_by_more_demanding_evaporator():
    cab_only = cooling_step(2500.0, 30.0, 0.12, 0.0, 30.0, 0.15, 35.0)
    both = cooling_step(2500.0, 30.0, 0.12, 4000.0, 15.0, 0.15, 35.0)
    assert both.temp_evap_celsius < cab_only.temp_evap_celsius
    hp = HeatPumpParameters()
    import math
    c = 0.15 * FluidParameters().specific_heat_coolant_joules_per_kilogram_kelvin
    t_chiller = 15.0 - 4000.0 / ((1 - math.exp(-hp.ua_chiller_watts_per_kelvin / c)) * c)
    assert both.temp_evap_celsius == pytest.approx(t_chiller, abs=1e-6)


def test_waste_heat_recovery_raises_evaporating_temperature():
    air = heating_step(3000.0, 15.0, 0.12, -5.0, "air")
    motor = heating_step(3000.0, 15.0, 0.12, -5.0, "motor", **MOTOR)
    dual = heating_step(3000.0, 15.0, 0.12, -5.0, "dual", q_whr_watts=400.0, **MOTOR)
    for s in (air, motor, dual):
        assert s.q_cond_watts == pytest.approx(3000.0, rel=1e-9)
    assert motor.temp_evap_celsius > dual.temp_evap_celsius > air.temp_evap_celsius
    assert motor.pressure_ratio < dual.pressure_ratio < air.pressure_ratio
    assert motor.pwr_compressor_watts < dual.pwr_compressor_watts < air.pwr_compressor_watts
    assert motor.q_evap_air_watts == 0.0 and air.q_evap_motor_watts == 0.0
    assert dual.q_evap_motor_watts == pytest.approx(400.0, rel=1e-2)
    assert dual.q_evap_air_watts > 0.0
    # S1 switches the outdoor fan off
    assert motor.pwr_fans_watts < air.pwr_fans_watts


def test_dual_monotone_in_whr_setpoint():
    prev = None
    for q_whr in (0.0, 200.0, 400.0, 700.0):
        s = heating_step(3000.0, 15.0, 0.12, -5.0, "dual", q_whr_watts=q_whr, **MOTOR)
        if prev is not None:
            assert s.temp_evap_celsius > prev.temp_evap_celsius
            assert s.pwr_compressor_watts < prev.pwr_compressor_watts
        prev = s
    air = heating_step(3000.0, 15.0, 0.12, -5.0, "air")
    zero = heating_step(3000.0, 15.0, 0.12, -5.0, "dual", q_whr_watts=0.0, **MOTOR)
    assert zero.pwr_compressor_watts == pytest.approx(air.pwr_compressor_watts, rel=1e-6)


def test_zero_demand_is_off():
    for s in (heating_step(0.0, 15.0, 0.12, -5.0, "air"),
              heating_step(0.0, 15.0, 0.12, -5.0, "motor", **MOTOR),
              cooling_step(0.0, 30.0, 0.12, 0.0, 30.0, 0.15, 35.0)):
        assert s.pwr_compressor_watts == 0.0
        assert s.pwr_fans_watts == 0.0 and s.pwr_pumps_watts == 0.0
        assert s.mass_flow_kilograms_per_second == 0.0 and s.q_cond_watts == 0.0
        assert not s.limited


def test_solve_steady_dispatch():
    a = solve_steady("heating", q_supply_watts=2000.0, temp_air_in_celsius=10.0,
                     mass_flow_air_kilograms_per_second=0.1, temp_amb_celsius=0.0, source="air")
    assert a == heating_step(2000.0, 10.0, 0.1, 0.0, "air")
    with pytest.raises(ParameterError, match="mode"):
        solve_steady("defrost")


def test_step_bad_inputs():
    with pytest.raises(ParameterError, match="q_supply_watts"):
        heating_step(-10.0, 15.0, 0.12, -5.0)
    with pytest.raises(ParameterError, match="q_supply_watts"):
        heating_step(float("nan"), 15.0, 0.12, -5.0)
    with pytest.raises(ParameterError, match="source"):
        heating_step(1000.0, 15.0, 0.12, -5.0, source="solar")
    with pytest.raises(ParameterError, match="temp_motor_coolant_celsius"):
        heating_step(1000.0, 15.0, 0.12, -5.0, source="motor")
    with pytest.raises(ParameterError, match="mass_flow_air_kilograms_per_second"):
        heating_step(1000.0, 15.0, 0.0, -5.0)
    with pytest.raises(ParameterError, match="q_chiller_watts"):
        cooling_step(1000.0, 30.0, 0.12, -1.0, 30.0, 0.15, 35.0)
    with pytest.raises(ParameterError, match="temp_amb_celsius"):
        cooling_step(1000.0, 30.0, 0.12, 0.0, 30.0, 0.15, 95.0)


def test_parameter_sets_validate():
    with pytest.raises(ParameterError, match="ua_chiller_watts_per_kelvin"):
        HeatPumpParameters(ua_chiller_watts_per_kelvin=-5.0)
    with pytest.raises(ParameterError, match="speed_max_rpm"):
        CompressorParameters(speed_max_rpm=500.0)
    with pytest.raises(ParameterError, match="unknown"):
        HeatPumpParameters.from_mapping({"ua_bogus": 1.0})
    for cls in (HeatPumpParameters, CompressorParameters):
        for row in cls.describe():
            assert row["source"], row["name"]


def test_compressor_efficiency_map_is_physical():
    comp = CompressorParameters()
    for pr in (1.5, 3.0, 5.0, 8.0, 12.0):
        for n in (0.0, 800.0, 3000.0, 6000.0, 8600.0):
            e, v = compressor_efficiencies(pr, n, comp)
            assert comp.eta_is_min <= e <= comp.eta_is_max
            assert comp.eta_vol_min <= v <= comp.eta_vol_max
    assert compressor_efficiencies(3.0, 4500.0)[0] > compressor_efficiencies(8.0, 4500.0)[0]


def test_table_path_is_fast():
    import timeit
    heating_step(3000.0, 15.0, 0.12, -5.0, "air")
    n = 2000
    t = timeit.timeit(lambda: heating_step(3000.0, 15.0, 0.12, -5.0, "air"), number=n) / n
    assert t < 200e-6  # generous bound for shared CI machines; typical ~12 us


@pytest.mark.parametrize("step,case", [(heating_step, c) for c in _heating_cases()]
                         + [(cooling_step, c) for c in _cooling_cases()])
def test_warm_start_agrees_with_cold_start(step, case):
    """A nearby solution as the guess (its compressor power and speed start the iterations) converges to the
    cold-started state within the solver tolerance."""
    cold = step(**case)
    warm = step(**case, guess=cold)
    assert warm.limited == cold.limited
    assert warm.q_cond_watts == pytest.approx(cold.q_cond_watts, rel=1e-3)
    assert warm.pwr_compressor_watts == pytest.approx(cold.pwr_compressor_watts, rel=1e-3)
    assert warm.temp_evap_celsius == pytest.approx(cold.temp_evap_celsius, abs=0.05)


def test_solver_constants_carry_every_parameter_by_name():
    """HeatPumpConstants holds each HeatPumpParameters value under the parameter's own name."""
    hp = HeatPumpParameters(ua_chiller_watts_per_kelvin=640.0, superheat_kelvin=4.0)
    hpc = hp.constants()
    for name, value in hp.values().items():
        if name in ("cabin_heating_source", "motor_heat_recovery"):  # architecture: a flag for the solver
            continue
        assert getattr(hpc, name) == value, name
    assert hpc.heating_by_heat_pump == 1.0
    assert HeatPumpParameters(cabin_heating_source="resistive",
                              motor_heat_recovery="none").constants().heating_by_heat_pump == 0.0
    fl = FluidParameters()
    assert hpc.specific_heat_air_joules_per_kilogram_kelvin == fl.specific_heat_air_joules_per_kilogram_kelvin


def test_the_cabin_exchanger_step_given_its_air_side_conductance_is_the_step_that_computes_it():
    """The co-simulation computes the core's air side ``g`` once a step, for the solver and the exchanger mass: the
    step given ``g`` is the step that computes it, and a different ``g`` moves it (the argument is used)."""
    from evtms.components.heat_pump import air_side_conductance, cabin_exchanger_step
    from evtms.core.parameters import cached_constants
    hpc = cached_constants(HeatPumpParameters())
    ua = hpc.ua_cabin_condenser_watts_per_kelvin
    for m_air, q_src, cap in [(0.05, 2500.0, 2000.0), (0.12, 800.0, float("inf")), (0.2, -1500.0, float("inf"))]:
        g = air_side_conductance(ua, hpc.ua_cabin_refrigerant_film_watts_per_kelvin,
                                 m_air * hpc.specific_heat_air_joules_per_kilogram_kelvin)
        computed = cabin_exchanger_step(3e4, q_src, 500.0, m_air, 1.0, ua, cap, hpc)
        assert cabin_exchanger_step(3e4, q_src, 500.0, m_air, 1.0, ua, cap, hpc, g) == computed
        assert cabin_exchanger_step(3e4, q_src, 500.0, m_air, 1.0, ua, cap, hpc, 0.5 * g) != computed
