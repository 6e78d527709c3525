"""evtms.core.paper holds the paper's numbers once; the declared defaults that the paper states agree with it."""
import pytest

from evtms.core import paper
from evtms.components.battery import BatteryParameters, PackParameters
from evtms.components.cabin import CabinParameters
from evtms.model.cosim import ThermalConfig
from evtms.studies.optimize import GAConfig
from evtms.model.scenario import SEASON_DEFAULTS, Scenario
from evtms.model.whr import HYSTERESIS_MIN_KELVIN, TEMP_MOTOR_REF_CELSIUS


def test_str_gives_the_paper_form():
    assert str(paper.get("pwr_tms_summer_min_watts")) == "> 1200 W"
    assert str(paper.get("temp_motor_max_celsius")) == "< 75 °C"
    assert str(paper.get("range_no_tms_miles")) == "327.99 mi"
    with pytest.raises(KeyError, match="known:"):
        paper.get("no_such_number")


def _control():
    return ThermalConfig().control  # ControlParameters, wherever it is defined


@pytest.mark.parametrize("declared,name,scale", [
    (lambda: CabinParameters().pwr_driver_watts, "pwr_driver_watts", 1.0),
    (lambda: CabinParameters().pwr_passenger_watts, "pwr_passenger_watts", 1.0),
    (lambda: CabinParameters().pwr_electronics_watts, "pwr_electronics_watts", 1.0),
    (lambda: CabinParameters().flow_fresh_air_per_person_cubic_meters_per_second,
     "flow_fresh_air_per_person_liters_per_second", 1e-3),
    (lambda: CabinParameters().absorptivity_shell, "absorptivity_shell", 1.0),
    (lambda: Scenario().absorptivity, "absorptivity_shell", 1.0),
    (lambda: PackParameters().cells_total, "cells_total", 1.0),
    (lambda: PackParameters().cells_per_brick, "cells_per_brick", 1.0),
    (lambda: PackParameters().voltage_cell_nominal_volts, "voltage_cell_nominal_volts", 1.0),
    (lambda: PackParameters().energy_capacity_joules, "energy_pack_kilowatt_hours", 3.6e6),
    (lambda: BatteryParameters().diameter_cell_meters, "diameter_cell_millimeters", 1e-3),
    (lambda: BatteryParameters().height_cell_meters, "height_cell_millimeters", 1e-3),
    (lambda: BatteryParameters().contact_fraction_side_area, "contact_fraction_side_area", 1.0),
    (lambda: _control().temp_cabin_setpoint_celsius, "temp_cabin_setpoint_celsius", 1.0),
    (lambda: _control().temp_battery_setpoint_celsius, "temp_battery_setpoint_celsius", 1.0),
    (lambda: _control().temp_ptc_target_celsius, "temp_ptc_target_celsius", 1.0),
    (lambda: SEASON_DEFAULTS["summer"]["temp_amb_celsius"], "temp_amb_summer_celsius", 1.0),
    (lambda: SEASON_DEFAULTS["winter"]["solar_diffuse_watts_per_square_meter"],
     "solar_diffuse_winter_watts_per_square_meter", 1.0),
    (lambda: TEMP_MOTOR_REF_CELSIUS, "temp_whr_max_celsius", 1.0),
    (lambda: HYSTERESIS_MIN_KELVIN, "whr_hysteresis_min_kelvin", 1.0),
    (lambda: Scenario.bounds("q_whr_watts")[1], "q_whr_max_watts", 1.0),
    (lambda: GAConfig().population, "ga_population", 1.0),
])
def test_declared_defaults_agree_with_the_paper(declared, name, scale):
    assert declared() == pytest.approx(paper.value(name) * scale, rel=1e-12)
