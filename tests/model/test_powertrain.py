"""FASTSim 3 powertrain: configuration, energy bookkeeping and the no-TMS range."""
import numpy as np
import pytest

import evtms
from evtms.core import paper
from evtms.core.parameters import ParameterError
from evtms.model.powertrain import (METERS_PER_MILE, PackParameters, drive_trace, load_vehicle, max_repeats,
                                    range_meters, road_load_conditions)

PAPER_RANGE_NO_TMS_MILES = paper.value("range_no_tms_miles")


def _fastsim_chemical_joules(tr):
    """Chemical energy of a trace by FASTSim's own state of charge (its constant battery efficiency)."""
    return float(tr.soc[0] - tr.soc[-1]) * tr.energy_capacity_joules


def test_no_tms_range_within_eight_percent_of_paper():
    # The paper's vehicle parameters (Table S1) are not published; ours come from FASTSim's file (-3.1 %
    # on terminal energy), and evtms counts the battery's chemical energy (-2.6 % more): 8 % band.  The
    # paper's no-TMS range does not depend on the weather; ours is compared at the tyres' 25 C reference.
    r = evtms.simulate(evtms.Scenario(season="off", temp_amb_celsius=25.0)).summary["range_no_tms_miles"]
    assert 0.92 * PAPER_RANGE_NO_TMS_MILES <= r <= 1.08 * PAPER_RANGE_NO_TMS_MILES


def test_pack_configuration():
    p = PackParameters()
    assert p.cells_total == 2976 == p.cells_per_brick * p.bricks_in_series
    assert p.voltage_pack_nominal_volts == pytest.approx(355.2)
    d = load_vehicle().to_dict()
    assert d["pt_type"]["BEV"]["res"]["energy_capacity_joules"] == pytest.approx(60e3 * 3600)
    with pytest.raises(ParameterError, match="cells_total"):
        PackParameters(cells_total=3000)


def test_trace_energy_bookkeeping():
    tr = drive_trace()
    assert len(tr.time_seconds) == 3601
    # Eq. 18: motor heat equals |P_in − P_out| and is never negative.
    np.testing.assert_allclose(tr.pwr_motor_heat_watts, np.abs(tr.pwr_motor_in_watts - tr.pwr_motor_out_watts), atol=1e-6)
    assert tr.pwr_motor_heat_watts.min() >= 0
    # Distance is the integral of speed (trapezoid or backward rectangle within 0.5 %).
    assert tr.distance_meters[-1] == pytest.approx(np.sum(tr.speed_meters_per_second), rel=5e-3)
    # Regeneration happens: battery power takes both signs.
    assert tr.pwr_battery_watts.min() < -5e3 and tr.pwr_battery_watts.max() > 20e3
    # SOC drop equals battery energy over capacity within battery losses (≤ 3 %).
    e = np.dot(tr.pwr_battery_watts, tr.dt_seconds)
    assert (tr.soc[0] - tr.soc[-1]) * tr.energy_capacity_joules == pytest.approx(e, rel=0.03)


def test_range_is_usable_energy_over_chemical_energy_per_distance():
    tr = drive_trace()
    e = _fastsim_chemical_joules(tr)
    assert range_meters(tr, e) == pytest.approx(tr.energy_usable_joules * tr.distance_meters[-1] / e, rel=1e-12)
    assert range_meters(tr, 2.0 * e) == pytest.approx(0.5 * range_meters(tr, e), rel=1e-12)
    assert range_meters(tr, 0.0) == float("inf")
    assert np.isnan(range_meters(drive_trace(cycle="parked", repeats=1, duration_seconds=60.0), e))


def test_trace_is_cached_and_read_only():
    assert drive_trace() is drive_trace()
    with pytest.raises(ValueError):
        drive_trace().speed_meters_per_second[0] = 1.0


def test_other_fastsim_vehicle_runs():
    tr = drive_trace("2020 Chevrolet Bolt EV thrml.yaml", "udds", 1)
    assert tr.distance_meters[-1] > 11000
    assert 100 < range_meters(tr, _fastsim_chemical_joules(tr)) / METERS_PER_MILE < 500


def test_bad_vehicle():
    with pytest.raises(ParameterError, match="Scenario.vehicle"):
        load_vehicle("no such car")
    with pytest.raises(ParameterError, match="not a battery-electric"):
        load_vehicle("2016_TOYOTA_Prius_Two.yaml")


def test_vehicle_from_yaml_path(tmp_path):
    import fastsim

    path = tmp_path / "leaf.yaml"
    fastsim.Vehicle.from_resource("2016 Nissan Leaf 30 kWh thrml.yaml").to_file(str(path))
    tr = drive_trace(str(path), "udds", 1)
    ref = drive_trace("2016 Nissan Leaf 30 kWh thrml.yaml", "udds", 1)
    np.testing.assert_array_equal(tr.pwr_battery_watts, ref.pwr_battery_watts)
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: broken\n")
    with pytest.raises(ParameterError, match="Scenario.vehicle: cannot read"):
        load_vehicle(str(bad))


def test_repeats_limit_is_where_fastsim_stops():
    """21 WLTC 3b laps are the most the usable energy lasts: FASTSim follows 21 and fails on the 22nd."""
    from evtms.model.powertrain import _drive_trace, _vehicle_key, max_repeats

    assert max_repeats("model3-sr", "wltc3b") == 21
    assert drive_trace("model3-sr", "wltc3b", 21).soc[-1] >= 0.05
    with pytest.raises(RuntimeError, match="failed|solver"):
        _drive_trace("model3-sr", _vehicle_key("model3-sr"), "wltc3b", 22, None, *road_load_conditions())
    with pytest.raises(ParameterError, match=r"Scenario.repeats=22 .* allowed range \[1, 21\]"):
        drive_trace("model3-sr", "wltc3b", 22)


def test_repeats_limit_follows_the_road_load_of_the_ambient():
    """Cold air and tyres need more energy per lap: fewer laps at -5 C, and the error names the ambient's road load."""
    density, factor = road_load_conditions(-5.0)
    cold = max_repeats("model3-sr", "wltc3b", air_density_kilograms_per_cubic_meter=density,
                       factor_rolling_resistance=factor)
    assert cold < max_repeats("model3-sr", "wltc3b")
    with pytest.raises(ParameterError, match=rf"at this ambient's road load .* allowed range \[1, {cold}\]"):
        evtms.simulate(evtms.Scenario(season="winter", repeats=cold + 1))


def _winter_lap_limit():
    density, factor = road_load_conditions(-5.0)
    return max_repeats("model3-sr", "wltc3b", air_density_kilograms_per_cubic_meter=density,
                       factor_rolling_resistance=factor)


def test_tms_energy_beyond_the_soc_window_does_not_crash():
    """With TMS on, the most winter laps FASTSim drives need more than the usable energy: the run completes and
    reports the depletion."""
    s = evtms.simulate(evtms.Scenario(season="winter", repeats=_winter_lap_limit())).summary
    assert s["depleted"] is True
    assert s["soc_final"] == pytest.approx(0.05)
    assert s["range_miles"] < s["range_no_tms_miles"]


def test_fastsim_captures_no_backtraces_unless_asked():
    """evtms.model sets RUST_LIB_BACKTRACE=0 when unset (FASTSim would otherwise capture a native backtrace for
    each error value it handles within a drive when RUST_BACKTRACE is set) and keeps a value the user chose."""
    import os
    import subprocess
    import sys

    code = "import os, evtms.model; print(os.environ['RUST_LIB_BACKTRACE'])"
    env = {k: v for k, v in os.environ.items() if k != "RUST_LIB_BACKTRACE"}
    env["RUST_BACKTRACE"] = "1"
    unset = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    chosen = subprocess.run([sys.executable, "-c", code], env={**env, "RUST_LIB_BACKTRACE": "1"},
                            capture_output=True, text=True, check=True)
    assert (unset.stdout.strip(), chosen.stdout.strip()) == ("0", "1")
