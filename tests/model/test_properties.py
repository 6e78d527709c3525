"""Property-based tests (Hypothesis): random valid scenarios and random invalid values.

* Any valid scenario (every ``evtms.Scenario`` field drawn within its bounds,
  short cycles so that one example takes ~50 ms) gives finite results,
  closed energy balances on every thermal node and on the battery, an SOC
  inside the pack's window, and a summary with every contract key.
* Any invalid value raises ``ParameterError`` from the API, and a sampled
  subset gives exit status 2 and one line on the command line.

Examples are derandomised (fixed seed), so CI sees the same cases every run.
"""
import json
import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st

import evtms
from evtms.model.scenario import BATTERY_POLICIES, BOUNDS, FLAGS
from evtms.model.whr import HYSTERESIS_MIN_KELVIN, TEMP_MOTOR_REF_CELSIUS
from evtms.model.simulation import trace_for
from test_cosim import NESTED, NODES, TOP_KEYS, _integral

FAST = settings(derandomize=True, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])


def _within(name):
    lo, hi, _ = BOUNDS[name]
    return st.floats(lo, hi, allow_nan=False)


@st.composite
def valid_scenarios(draw):
    """A random valid scenario on a short cycle (UDDS, HWFET once, or up to 30 min parked)."""
    season, whr = draw(st.sampled_from([("winter", "S1"), ("winter", "S2"), ("summer", "S0"), ("winter", "S0"),
                                        ("off", "S0"), ("neutral", "S1"), ("summer", "S2"), ("neutral", "S0")]))
    fields = dict(
        season=season,
        thermal_management=draw(st.sampled_from([None, "on", "off"])) if season != "winter" else None,
        battery_policy=draw(st.sampled_from(BATTERY_POLICIES)),
        temp_amb_celsius=draw(st.none() | _within("temp_amb_celsius")),
        solar_direct_watts_per_square_meter=draw(st.none() | _within("solar_direct_watts_per_square_meter")),
        solar_diffuse_watts_per_square_meter=draw(st.none() | _within("solar_diffuse_watts_per_square_meter")),
        occupants=draw(st.integers(*BOUNDS["occupants"][:2])),
        absorptivity=draw(_within("absorptivity")),
        transmittance=draw(_within("transmittance")),
    )
    cycle = draw(st.sampled_from(["udds", "hwfet", "parked"]))  # the first is the one shrinking goes to
    fields["cycle"] = cycle
    if cycle == "parked":
        fields["duration_seconds"] = float(draw(st.integers(1, 1800)))  # whole seconds: the time step is 1 s
    else:
        fields["repeats"] = 1
    if whr != "S0" and evtms.Scenario(**fields).thermal_management_on:
        t_amb = evtms.Scenario(**fields).temp_amb
        fields["whr"] = whr
        if whr == "S1":
            t_on = draw(st.floats(t_amb + HYSTERESIS_MIN_KELVIN, TEMP_MOTOR_REF_CELSIUS))
            assume(t_on - HYSTERESIS_MIN_KELVIN >= t_amb)  # (t_amb + 3) - 3 may round below t_amb
            fields["temp_whr_on_celsius"] = t_on
            fields["temp_whr_off_celsius"] = draw(st.floats(t_amb, t_on - HYSTERESIS_MIN_KELVIN))
        elif whr == "S2":
            fields["q_whr_watts"] = draw(_within("q_whr_watts"))
    return evtms.Scenario(**fields)


def _numbers(x):
    """Every number in a (nested) summary."""
    if isinstance(x, dict):
        for v in x.values():
            yield from _numbers(v)
    elif isinstance(x, (int, float)) and not isinstance(x, bool):
        yield x


@settings(FAST, max_examples=150)
@given(valid_scenarios())
def test_valid_scenarios_finite_balanced_and_complete(scenario):
    event(f"{scenario.season} {scenario.whr} {scenario.cycle}")
    result = evtms.simulate(scenario)
    s, ts = result.summary, result.timeseries
    # every contract key, JSON without NaN/inf, and every number finite
    for k in TOP_KEYS:
        assert k in s, k
    for k, sub in NESTED.items():
        assert set(s[k]) == sub, k
    json.dumps(s, allow_nan=False)
    assert all(math.isfinite(v) for v in _numbers(s))
    # the time series is finite; evaporating/condensing temperatures exist only while the compressor runs
    running = ts["pwr_compressor_watts"].to_numpy() > 0.0
    for name in ts:
        values = ts[name].to_numpy(dtype=float)
        if name in ("temp_evap_celsius", "temp_cond_celsius"):
            assert np.isfinite(values[running]).all(), name
        else:
            assert np.isfinite(values).all(), name
    # closed heat balance on every thermal node: stored energy = integral of the node's recorded flows
    for node, (cap, temp, plus, minus) in NODES.items():
        stored = cap * (ts[temp].iloc[-1] - ts[temp].iloc[0])
        q = sum(ts[c].to_numpy() for c in plus) - sum((ts[c].to_numpy() for c in minus), np.zeros(len(ts)))
        gross = _integral(ts, sum(np.abs(ts[c].to_numpy()) for c in plus + minus))
        assert abs(_integral(ts, q) - stored) <= 1e-9 * gross + 1e-3, node
    # electrical balance: battery = traction + the previous step's TMS, within the pack's limits; chemical = battery
    # + losses; TMS = its components; energies are the integrals
    p_bat = ts["pwr_battery_watts"].to_numpy()
    np.testing.assert_allclose(p_bat[1:], ts["pwr_battery_traction_watts"].to_numpy()[1:]
                               + ts["pwr_tms_watts"].to_numpy()[:-1] + ts["pwr_regen_refused_watts"].to_numpy()[1:]
                               - ts["pwr_discharge_unmet_watts"].to_numpy()[1:], rtol=1e-12, atol=1e-6)
    np.testing.assert_allclose(ts["pwr_battery_chemical_watts"], p_bat + ts["pwr_battery_loss_watts"],
                               rtol=1e-12, atol=1e-9)
    assert (ts["pwr_battery_loss_watts"] >= 0.0).all() and (ts["pwr_regen_refused_watts"] >= 0.0).all()
    np.testing.assert_allclose(ts["pwr_tms_watts"], ts["pwr_compressor_watts"] + ts["pwr_fans_watts"]
                               + ts["pwr_pumps_watts"] + ts["pwr_ptc_watts"] + ts["pwr_backup_heater_watts"],
                               rtol=1e-12, atol=1e-9)
    assert s["energy_tms_joules"] == pytest.approx(_integral(ts, ts["pwr_tms_watts"].to_numpy()), rel=1e-9, abs=1e-6)
    assert s["energy_traction_joules"] == pytest.approx(
        _integral(ts, ts["pwr_battery_traction_watts"].to_numpy()), rel=1e-9, abs=1e-6)
    if not scenario.thermal_management_on:
        assert s["energy_tms_joules"] == 0.0
    # state of charge inside the pack's window
    trace = trace_for(scenario)
    soc = ts["soc"].to_numpy()
    assert (soc >= trace.soc_min).all() and (soc <= trace.soc_max + 1e-12).all()
    assert s["soc_final"] == pytest.approx(soc[-1])


# --------------------------------------------------------------------------- #
# invalid values
# --------------------------------------------------------------------------- #
NUMERIC = [n for n in BOUNDS if n not in ("duration_seconds",)]


def _outside(name):
    """Numbers outside the field's bounds, non-finite numbers, and non-integers for integer fields."""
    lo, hi, _ = BOUNDS[name]
    bad = (st.floats(max_value=lo, exclude_max=True, allow_nan=False, allow_infinity=False, min_value=-1e12)
           | st.floats(min_value=hi, exclude_min=True, allow_nan=False, allow_infinity=False, max_value=1e12)
           | st.sampled_from([math.nan, math.inf, -math.inf]))
    if name in ("occupants", "repeats"):
        bad = bad | st.floats(lo, hi).filter(lambda x: x != int(x))
    return bad


@st.composite
def invalid_fields(draw):
    """Scenario keyword arguments with exactly one invalid value (returned with the flag it belongs to)."""
    kind = draw(st.sampled_from(["number", "choice", "s1_on", "s1_off", "duration"]))
    if kind == "number":
        name = draw(st.sampled_from(NUMERIC))
        fields = {name: draw(_outside(name))}
        if name == "q_whr_watts":
            fields.update(season="winter", whr="S2")
        return fields, FLAGS[name]
    if kind == "choice":
        name = draw(st.sampled_from(["season", "cycle", "whr"]))
        text = draw(st.text(st.characters(min_codepoint=33, max_codepoint=0x2FF), min_size=1, max_size=8).filter(lambda t: t not in ("off", "summer", "winter", "S0", "S1",
                                                                                "S2", "wltc3b", "udds", "hwfet",
                                                                                "parked")))
        return {name: text}, FLAGS[name]
    t_amb = draw(st.floats(-40.0, 55.0))
    if kind == "s1_on":  # T_on outside [T_amb + 3, 75]
        t_on = draw(st.floats(-100.0, t_amb + HYSTERESIS_MIN_KELVIN, exclude_max=True)
                    | st.floats(TEMP_MOTOR_REF_CELSIUS, 200.0, exclude_min=True))
        return dict(season="winter", temp_amb_celsius=t_amb, whr="S1", temp_whr_on_celsius=t_on,
                    temp_whr_off_celsius=t_amb), "--t-on"
    if kind == "s1_off":  # valid T_on, T_off outside [T_amb, T_on - 3]
        if t_amb + HYSTERESIS_MIN_KELVIN > TEMP_MOTOR_REF_CELSIUS:
            t_amb = 0.0
        t_on = draw(st.floats(t_amb + HYSTERESIS_MIN_KELVIN, TEMP_MOTOR_REF_CELSIUS))
        assume(t_on - HYSTERESIS_MIN_KELVIN >= t_amb)
        t_off = draw(st.floats(-100.0, t_amb, exclude_max=True)
                     | st.floats(t_on - HYSTERESIS_MIN_KELVIN, 200.0, exclude_min=True))
        return dict(season="winter", temp_amb_celsius=t_amb, whr="S1", temp_whr_on_celsius=t_on,
                    temp_whr_off_celsius=t_off), "--t-off"
    return dict(cycle="parked", duration_seconds=draw(_outside("duration_seconds"))), "--duration"


@settings(FAST, max_examples=300)
@given(invalid_fields())
def test_invalid_values_raise_parameter_error(case):
    fields, flag = case
    with pytest.raises(evtms.ParameterError) as info:
        evtms.Scenario(**fields)
    message = str(info.value)
    # the API names the field (Scenario.<name>), the command line rewrites it to its flag
    fields_of_flag = [name for name, fl in FLAGS.items() if fl == flag]
    assert "\n" not in message
    assert flag in message or any(f"Scenario.{name}" in message for name in fields_of_flag), message


def _cli_value(x) -> str:
    return repr(x) if isinstance(x, float) and math.isfinite(x) else str(x)


@settings(FAST, max_examples=10)
@given(invalid_fields())
def test_invalid_values_exit_2_one_line_on_the_cli(case):
    """A sampled subset through the command line: exit 2, one line naming the flag, no traceback."""
    fields, flag = case
    argv = []
    for name, value in fields.items():
        argv.append(f"{FLAGS[name]}={_cli_value(value)}")
    p = subprocess.run([sys.executable, "-m", "evtms", "simulate", *argv], capture_output=True, text=True)
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2, p.stderr
    assert len(lines) == 1 and flag in lines[0] and "Traceback" not in p.stderr
    assert p.stdout == ""
