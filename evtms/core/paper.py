"""Every number quoted from Zhao, Mohebi & Wang (2025), once, with where it is stated.

The paper (*A Model-Based EV Driving Range Assessment with Genetic-Algorithm-
Optimized Motor Waste Heat Recovery Strategies*, Energy Use 1:100005,
doi:10.59717/ijp.energy-use.2025.100005) is the reference that evtms is
measured against.  Report tables, the sensitivity and WHR comparisons, the
notebooks and the tests read the numbers from here; nothing else types them.

Each entry is a :class:`PaperValue`: the number, its unit, how the paper
states it (``"="`` a value, ``">"``/``"<"`` a bound, ``"≈"`` approximate) and
the figure or section that states it.  ``str(value)`` gives the paper's form,
e.g. ``"> 1200 W"``.

Use :func:`value` for the bare number: ``paper.value("range_no_tms_miles")``.
"""
from __future__ import annotations

from typing import NamedTuple

__all__ = ["PaperValue", "NUMBERS", "value", "get", "comparison"]


class PaperValue(NamedTuple):
    """One number stated in the paper."""

    value: float
    unit: str
    relation: str
    where: str

    def __str__(self) -> str:
        rel = "" if self.relation == "=" else f"{self.relation} "
        unit = f" {self.unit}" if self.unit and self.unit != "-" else ""
        return f"{rel}{self.value:g}{unit}"

    def percent(self) -> str:
        """A share (unit ``"-"``) in the paper's form as a percentage, e.g. ``"> 60 %"``."""
        rel = "" if self.relation == "=" else f"{self.relation} "
        return f"{rel}{100.0 * self.value:g} %"


_RANGE = "System power and driving range"
_FIG6 = "Parametric sensitivity analysis (Fig. 6)"
_WHR = "Results and discussions (Fig. 7)"
_GA = "GA-based optimization setup"

#: All numbers quoted from the paper, keyed by a name with units.
NUMBERS: dict[str, PaperValue] = {
    # --- range and TMS power, Figs. 4-5 ---
    "range_no_tms_miles": PaperValue(327.99, "mi", "=", _RANGE),
    "range_reduction_summer_percent": PaperValue(12.25, "%", "=", _RANGE),
    "range_reduction_winter_percent": PaperValue(25.43, "%", "=", _RANGE),
    "range_reduction_summer_band_low_percent": PaperValue(12.0, "%", "=", "Abstract: 12–16 % in summer"),
    "range_reduction_summer_band_high_percent": PaperValue(16.0, "%", "=", "Abstract: 12–16 % in summer"),
    "range_reduction_winter_band_low_percent": PaperValue(25.0, "%", "=", "Abstract: 25–31 % in winter"),
    "range_reduction_winter_band_high_percent": PaperValue(31.0, "%", "=", "Abstract: 25–31 % in winter"),
    "range_reduction_summer_min_miles": PaperValue(40.0, "mi", ">", f"{_RANGE}: over 40 miles in summer"),
    "range_reduction_winter_min_miles": PaperValue(80.0, "mi", ">", f"{_RANGE}: over 80 miles in winter"),
    "pwr_tms_summer_min_watts": PaperValue(1200.0, "W", ">", f"{_RANGE}: summer TMS power exceeds 1200 W"),
    "compressor_share_summer_min": PaperValue(0.60, "-", ">", f"{_RANGE}: compressor more than 60 %"),
    "ptc_share_winter_min": PaperValue(0.65, "-", ">", f"{_RANGE}: PTC more than 65 % of winter TMS"),
    "shell_share_winter_min": PaperValue(0.80, "-", ">", "Cabin thermal load (Fig. 4): shell exceeds 80 % in winter"),
    # --- thermal dynamics, Fig. 3 ---
    "time_to_setpoint_seconds": PaperValue(120.0, "s", "≈", "Thermal dynamics (Fig. 3): set point about 2 minutes after the start"),
    "temp_cabin_min_summer_celsius": PaperValue(23.0, "°C", "≈", "Thermal dynamics (Fig. 3): dips to about 23 °C"),
    "temp_cabin_max_winter_celsius": PaperValue(26.0, "°C", ">", "Thermal dynamics (Fig. 3): initially exceeds 26 °C"),
    "temp_motor_max_celsius": PaperValue(75.0, "°C", "<", "Electric motor: set point 75 °C; Fig. 3 stays well within it"),
    # --- model validation, Fig. 2 ---
    "temp_cabin_parked_start_celsius": PaperValue(25.5, "°C", "=", "Model validation (Fig. 2B): parked car, cabin air at 9:45"),
    "temp_cabin_parked_end_celsius": PaperValue(50.0, "°C", "≈", "Model validation (Fig. 2B): about 50 °C at 13:15"),
    "heat_pump_validation_points": PaperValue(89, "-", "=", "Model validation (Fig. 2C–H): 89 laboratory runs"),
    "heat_pump_validation_capacity_watts": PaperValue(2000.0, "W", "=", "Model validation: Midea 31CC rig, rated cooling capacity"),
    # --- component parameters stated in the text ---
    "pwr_driver_watts": PaperValue(150.0, "W", "=", "Cabin thermal load: driver metabolic heat 150 W"),
    "pwr_passenger_watts": PaperValue(100.0, "W", "=", "Cabin thermal load: passenger metabolic heat 100 W"),
    "pwr_electronics_watts": PaperValue(150.0, "W", "=", "Cabin thermal load: electronic devices 150 W"),
    "flow_fresh_air_per_person_liters_per_second": PaperValue(3.6, "L/s", "=", "Cabin thermal load: fresh air 3.6 L/s per person"),
    "absorptivity_shell": PaperValue(0.5, "-", "=", "Cabin shell, Eq. (2): grey vehicle, alpha_sh = 0.5"),
    "cells_total": PaperValue(2976, "-", "=", "Battery package: 2976 cells of type 2170"),
    "cells_per_brick": PaperValue(31, "-", "=", "Battery package: 31 cells form a brick"),
    "voltage_cell_nominal_volts": PaperValue(3.7, "V", "=", "Battery package: nominal cell voltage 3.7 V"),
    "energy_pack_kilowatt_hours": PaperValue(60.0, "kWh", "=", "Battery package: total capacity 60 kWh"),
    "diameter_cell_millimeters": PaperValue(21.0, "mm", "=", "Battery package: 2170 cell diameter 21 mm"),
    "height_cell_millimeters": PaperValue(70.0, "mm", "=", "Battery package: 2170 cell height 70 mm"),
    "contact_fraction_side_area": PaperValue(1.0 / 6.0, "-", "=", "Battery, Eq. (16): 1/6 of each cell side area on the coolant plate"),
    "temp_battery_setpoint_celsius": PaperValue(25.0, "°C", "≈", "Battery: optimal operating temperature around 25 °C"),
    # --- operating conditions ---
    "temp_amb_summer_celsius": PaperValue(35.0, "°C", "=", "Driving range assessment: summer 35 °C"),
    "solar_direct_summer_watts_per_square_meter": PaperValue(800.0, "W/m²", "=", f"{_FIG6}: summer reference 800 W/m² direct"),
    "temp_amb_winter_celsius": PaperValue(-5.0, "°C", "=", "Driving range assessment: winter −5 °C"),
    "solar_diffuse_winter_watts_per_square_meter": PaperValue(200.0, "W/m²", "=", f"{_FIG6}: winter reference 200 W/m² diffuse, no direct"),
    "temp_cabin_setpoint_celsius": PaperValue(25.0, "°C", "=", "Cabin air: set point 25 °C"),
    "temp_ptc_target_celsius": PaperValue(20.0, "°C", "=", "Winter: PTC preheats the pack to 20 °C"),
    # --- sensitivity, Fig. 6 ---
    "summer_tms_per_5_kelvin_watts": PaperValue(250.0, "W", "≈", f"{_FIG6}: every 5 °C increase adds about 250 W"),
    "summer_range_30_to_40_percent": PaperValue(-8.0, "%", "<", f"{_FIG6}: 30→40 °C decreases range by over 8 %"),
    "summer_range_30_to_40_miles": PaperValue(-25.0, "mi", "≈", f"{_FIG6}: about 25 miles"),
    "summer_range_transmittance_percent": PaperValue(-1.42, "%", "=", f"{_FIG6}: τ_w 0.2→0.8 only 1.42 %"),
    "summer_range_transmittance_miles": PaperValue(-4.0, "mi", "≈", f"{_FIG6}: about 4 miles"),
    "summer_tms_two_passengers_watts": PaperValue(100.0, "W", "≈", f"{_FIG6}: two more passengers about 100 W"),
    "summer_range_two_passengers_miles": PaperValue(-5.0, "mi", "≈", f"{_FIG6}: about 5 miles"),
    "winter_tms_0_to_minus_10_watts": PaperValue(700.0, "W", "≈", f"{_FIG6}: 0→−10 °C about 700 W"),
    "winter_range_0_to_minus_10_miles": PaperValue(-36.0, "mi", "≈", f"{_FIG6}: about 36 miles"),
    "winter_range_per_minus_5_kelvin_percent": PaperValue(-8.0, "%", "<", f"{_FIG6}: more than 8 % per −5 °C"),
    "winter_range_two_passengers_percent": PaperValue(-0.4, "%", "≈", f"{_FIG6}: only about 0.4 %"),
    # --- WHR optimisation, Fig. 7 ---
    "pwr_heat_pump_s0_watts": PaperValue(772.9, "W", "=", f"{_WHR}: S0 heat pump without PTC"),
    "pwr_heat_pump_s1_watts": PaperValue(649.0, "W", "=", f"{_WHR}: S1 at its optimum"),
    "pwr_heat_pump_s2_watts": PaperValue(704.3, "W", "=", f"{_WHR}: S2 at its optimum"),
    "savings_s1_percent": PaperValue(16.0, "%", "≈", f"{_WHR}: S1 saves about 16 %"),
    "savings_s2_percent": PaperValue(9.0, "%", "≈", f"{_WHR}: S2 saves about 9 %"),
    "range_gain_s1_percent": PaperValue(1.8, "%", "=", f"{_WHR}: S1 range +1.8 %"),
    "range_gain_s2_percent": PaperValue(1.0, "%", "=", f"{_WHR}: S2 range +1.0 %"),
    "range_gain_s1_miles": PaperValue(4.5, "mi", "≈", f"{_WHR}: about 4.5 miles"),
    "range_gain_s2_miles": PaperValue(2.5, "mi", "≈", f"{_WHR}: about 2.5 miles"),
    "temp_whr_on_s1_celsius": PaperValue(63.2, "°C", "=", f"{_WHR}: optimal T_on of S1 at −5 °C"),
    "temp_whr_off_s1_celsius": PaperValue(11.4, "°C", "=", f"{_WHR}: optimal T_off of S1 at −5 °C"),
    "q_whr_s2_watts": PaperValue(402.6, "W", "=", f"{_WHR}: optimal Q_whr of S2 at −5 °C"),
    # --- GA set-up ---
    "ga_population": PaperValue(50, "-", "=", "Results and discussions: population 50"),
    "ga_generations": PaperValue(40, "-", "=", "Results and discussions: 40 generations"),
    "ga_crossover_probability": PaperValue(0.7, "-", "=", "Results and discussions: crossover 70 %"),
    "ga_mutation_probability": PaperValue(0.2, "-", "=", "Results and discussions: mutation 20 %"),
    "ga_runtime_seconds": PaperValue(8000.0, "s", "≈", "Results and discussions: about 8000 s per optimisation"),
    "whr_hysteresis_min_kelvin": PaperValue(3.0, "K", "=", f"{_GA}: T_on at least 3 °C above T_off"),
    "temp_whr_max_celsius": PaperValue(75.0, "°C", "=", f"{_GA}: T_on below the 75 °C motor limit"),
    "q_whr_min_watts": PaperValue(100.0, "W", "=", f"{_GA}: Q_whr lower limit 100 W"),
    "q_whr_max_watts": PaperValue(700.0, "W", "=", f"{_GA}: Q_whr upper limit 700 W (mean motor heat)"),
    "pwr_motor_heat_avg_watts": PaperValue(694.0, "W", "=", "WHR mode definition: average motor heat of one run"),
    "pwr_motor_heat_peak_min_watts": PaperValue(2000.0, "W", ">", "WHR mode definition: motor heat peaks over 2000 W"),
}


def get(name: str) -> PaperValue:
    """The :class:`PaperValue` called ``name`` (``KeyError`` names the known keys)."""
    try:
        return NUMBERS[name]
    except KeyError:
        raise KeyError(f"evtms.core.paper: unknown number {name!r}; known: {', '.join(sorted(NUMBERS))}") from None


def value(name: str) -> float:
    """The bare number called ``name``."""
    return get(name).value


def comparison(rows):
    """``(quantity, paper value or None, evtms number)`` rows → a pandas DataFrame indexed by ``quantity``.

    Column ``paper`` holds the paper's statement as it reads (``"> 1200 W"``;
    empty where the paper states nothing), ``evtms`` the number as a float.
    """
    import pandas as pd  # only for tables; the model imports this module without pandas

    df = pd.DataFrame([(q, "" if p is None else str(p), float(e)) for q, p, e in rows],
                      columns=["quantity", "paper", "evtms"])
    return df.set_index("quantity")
