"""Humid air: psychrometrics, the latent loads of the cabin, evaporator dehumidification, anti-fog, coil frost.

The working fluid on the air side of the cabin and of the outdoor heat
exchanger is moist air: dry air plus water vapour, treated as an ideal-gas
mixture with the enhancement factor of real moist air.  Temperatures are in
°C throughout this module (the psychrometric literature's convention),
humidity ratios in kg of water per kg of dry air, pressures in Pa, flows in
kg of dry air per second.

Psychrometrics (compiled, plain floats)
---------------------------------------
* Saturation vapour pressure over liquid water and over ice: Hyland & Wexler
  (1983), ASHRAE Handbook Fundamentals (2017) ch. 1, Eqs. (5) (ice,
  -100...0 °C) and (6) (water, 0...200 °C).  :func:`pressure_saturation_pascals`
  uses ice below the triple point (0.01 °C), water above, as ASHRAE and
  CoolProp's humid-air module do; the two curves meet there.
* Enhancement factor of moist air (the real gas's saturation mole fraction
  exceeds ``p_ws / p`` by 0.3-0.6 %): Buck (1981), J. Appl. Meteorol. 20:1527,
  in the temperature-dependent form of the Buck Research CR-1A manual (1996)
  (also ITU-R P.453-14, Eq. 9),
  ``f = 1 + 1e-4 [A + P (B + C t^2)]`` (P in hPa, t in °C), water
  A, B, C = 7.2, 0.0320, 5.9e-6, ice 2.2, 0.0383, 6.4e-6.
* Humidity ratio ``W = 0.621945 x_w / (1 - x_w)`` with the vapour mole
  fraction ``x_w = RH f p_ws / p`` (ASHRAE 2017 ch. 1, Eqs. 20, 22 and 24;
  relative humidity is the ratio of the vapour mole fraction to its
  saturation value at the same T and p).
* Dew point (frost point below the triple point): the temperature at which
  the air's vapour mole fraction is the saturation one, ``f p_ws(t_d) = x_w p``,
  solved by Newton's method on ``ln p_ws``.
* Specific enthalpy per kg dry air ``h = c_pa t + W (h_fg,0 + c_pv t)``
  (ASHRAE 2017 ch. 1, Eq. 32; reference: dry air and liquid water at 0 °C)
  and the humid specific heat ``c_pa + W c_pv``.

Processes (compiled, the building blocks of the loop)
-----------------------------------------------------
* :func:`evaporator_dehumidification`: the bypass-factor / apparatus-dew-point
  model of a cooling coil (Carrier's method; Stoecker & Jones 1982,
  *Refrigeration and Air Conditioning*, 2nd ed., ch. 3; ASHRAE Handbook HVAC
  Systems and Equipment ch. 23).
* :func:`cabin_moisture_balance_step`: the cabin air's water balance over one
  explicit step.
* :func:`anti_fog_fresh_air_fraction`: the smallest fresh-air share of the
  supply air that keeps the windshield's inner surface above the cabin dew point.
* :func:`outdoor_coil_frost`: frost deposition on the outdoor heat exchanger
  in heating, the conduction resistance of the frost layer, and the energy of
  a defrost cycle.

The reference path (CoolProp's ``HAPropsSI``, Herrmann, Kretzschmar & Gatley
2009, ASHRAE RP-1485) is used by the tests only.
"""
from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

from evtms.core.jit import njit
from evtms.core.parameters import ParameterSet, param
from evtms.components.fluids import KELVIN, FluidParameters

__all__ = [
    "RATIO_MOLAR_MASS_WATER_AIR",
    "TEMP_TRIPLE_POINT_CELSIUS",
    "HumidAirParameters",
    "HumidAirConstants",
    "pressure_saturation_water_pascals",
    "pressure_saturation_ice_pascals",
    "pressure_saturation_pascals",
    "enhancement_factor",
    "humidity_ratio_kilograms_per_kilogram",
    "humidity_ratio_saturation_kilograms_per_kilogram",
    "relative_humidity",
    "temp_dew_point_celsius",
    "enthalpy_moist_air_joules_per_kilogram",
    "specific_heat_humid_joules_per_kilogram_kelvin",
    "temp_from_enthalpy_celsius",
    "EvaporatorAir",
    "evaporator_dehumidification",
    "cabin_moisture_balance_step",
    "AntiFog",
    "frost_conductance_factor",
    "temp_windshield_inner_celsius",
    "anti_fog_fresh_air_fraction",
    "CoilFrost",
    "outdoor_coil_frost",
]

#: Molar mass of water over that of dry air, 18.015268 / 28.966 (ASHRAE 2017 ch. 1, Eq. 22).
RATIO_MOLAR_MASS_WATER_AIR = 0.621945

#: Triple point of water, °C: saturation is over ice below, over liquid water above.
TEMP_TRIPLE_POINT_CELSIUS = 0.01

# Hyland & Wexler (1983), ASHRAE 2017 ch. 1 Eq. (5): ln p_ws over ice, T in K, p in Pa.
_C1, _C2, _C3, _C4 = -5.6745359e3, 6.3925247, -9.6778430e-3, 6.2215701e-7
_C5, _C6, _C7 = 2.0747825e-9, -9.4840240e-13, 4.1635019
# Eq. (6): over liquid water.
_C8, _C9, _C10, _C11 = -5.8002206e3, 1.3914993, -4.8640239e-2, 4.1764768e-5
_C12, _C13 = -1.4452093e-8, 6.5459673

_EST = "engineering estimate"


@dataclasses.dataclass(frozen=True)
class HumidAirParameters(ParameterSet):
    """Moist air, occupants' moisture, coil bypass factors, windshield film coefficients and coil frost."""

    mass_flow_moisture_per_occupant_kilograms_per_second: float = param(
        1.5e-5, plausible=(1.2e-5, 1.85e-5), unit="kg/s", bounds=(0.0, 1.0e-4),
        source="ASHRAE Handbook Fundamentals 2017, ch. 18, Table 1: latent heat of seated adults 30 W (theater) to "
               "45 W (very light work), / 2.43 MJ/kg at 30 C skin = 44-67 g/h; 1.5e-5 kg/s = 54 g/h (~37 W); "
               "plausible range: theater to light-work rows of the table")
    latent_heat_vaporisation_joules_per_kilogram: float = param(
        2.501e6, unit="J/kg", bounds=(2.4e6, 2.6e6),
        source="ASHRAE Handbook Fundamentals 2017, ch. 1, Eq. 32 (enthalpy of saturated vapour at 0 C over liquid "
               "water at 0 C; IAPWS-95 gives 2500.9 kJ/kg at 0.01 C)")
    specific_heat_vapour_joules_per_kilogram_kelvin: float = param(
        1860.0, unit="J/(kg K)", bounds=(1700.0, 2100.0),
        source="ASHRAE Handbook Fundamentals 2017, ch. 1, Eq. 32 (water vapour at low pressure, -40...60 C)")
    specific_heat_water_joules_per_kilogram_kelvin: float = param(
        4186.0, unit="J/(kg K)", bounds=(4000.0, 4300.0),
        source="liquid water 0-40 C, 4.217-4.179 kJ/(kg K) (Incropera et al. 2007, Table A.6); enthalpy of the "
               "condensate")
    latent_heat_fusion_joules_per_kilogram: float = param(
        333.4e3, unit="J/kg", bounds=(300.0e3, 350.0e3),
        source="ASHRAE Handbook Fundamentals 2017, ch. 1, Table 3: enthalpy of ice at 0 C, -333.4 kJ/kg relative "
               "to liquid water")
    specific_heat_ice_joules_per_kilogram_kelvin: float = param(
        2040.0, unit="J/(kg K)", bounds=(1800.0, 2200.0),
        source="ice at 273 K (Incropera et al. 2007, Table A.3)")
    bypass_factor_evaporator: float = param(
        0.1, plausible=(0.05, 0.25), unit="-", bounds=(0.0, 0.9),
        source=f"{_EST}: bypass factor = exp(-NTU) of the air side of a coil at uniform surface temperature "
               "(Stoecker & Jones 1982); the HVAC evaporator core's ~2.5 NTU (HeatPumpParameters) gives "
               "0.08; plausible range: 1.4-3 NTU, and the 0.05-0.3 of finned cooling coils (ASHRAE Handbook HVAC "
               "Systems and Equipment 2016, ch. 23)")
    bypass_factor_outdoor_coil: float = param(
        0.3, plausible=(0.15, 0.45), unit="-", bounds=(0.0, 0.9),
        source=f"{_EST}: exp(-NTU) with the front-end heat exchanger's ~1.2 NTU at design air flow "
               "(HeatPumpParameters); plausible range: 0.8-1.9 NTU")
    heat_transfer_windshield_inside_watts_per_square_meter_kelvin: float = param(
        8.3, plausible=(6.0, 20.0), unit="W/(m2 K)", bounds=(1.0, 100.0),
        source="ASHRAE Handbook Fundamentals 2017, ch. 26, Table 10: still air, vertical surface, horizontal heat "
               "flow, emissivity 0.9, 8.29 W/(m2 K) (convection and radiation); plausible range: inclined glass "
               "in still air to defroster-vent air blowing on the glass")
    heat_transfer_windshield_outside_watts_per_square_meter_kelvin: float = param(
        34.0, plausible=(15.0, 80.0), unit="W/(m2 K)", bounds=(1.0, 300.0),
        source="ASHRAE Handbook Fundamentals 2017, ch. 26, Table 10: moving air 6.7 m/s (24 km/h), winter, "
               "34.0 W/(m2 K); plausible range: slow traffic to motorway speed (forced convection, "
               "Incropera et al. 2007, Eq. 7.38 for a 1 m plate at 3-30 m/s)")
    conductance_windshield_glass_watts_per_square_meter_kelvin: float = param(
        150.0, plausible=(100.0, 250.0), unit="W/(m2 K)", bounds=(10.0, 2000.0),
        source="laminated windshield 2.1 + 0.76 + 2.1 mm: glass 1.4 W/(m K) (Incropera et al. 2007, Table A.3), "
               "PVB interlayer ~0.2 W/(m K): 1 / (4.2e-3/1.4 + 0.76e-3/0.2) = 147 W/(m2 K); plausible range: "
               "4-6 mm laminates, acoustic interlayers")
    margin_anti_fog_kelvin: float = param(
        2.0, plausible=(0.5, 4.0), unit="K", bounds=(0.0, 10.0),
        source=f"{_EST}: automatic climate controls keep the windshield's inner surface a few K above the cabin "
               "dew point (humidity/glass-temperature sensor margin); plausible range: 0.5-4 K")
    density_frost_kilograms_per_cubic_meter: float = param(
        170.0, plausible=(60.0, 400.0), unit="kg/m3", bounds=(10.0, 917.0),
        source="Hayashi et al. (1977), J. Heat Transfer 99:239, rho_f = 650 exp(0.227 t_s): 166 kg/m3 at "
               "a surface of -6 C; plausible range: surfaces of -10 to -2 C and aged, densified frost")
    conductivity_frost_watts_per_meter_kelvin: float = param(
        0.18, plausible=(0.07, 0.5), unit="W/(m K)", bounds=(0.01, 2.3),
        source="Yonko & Sepsy (1967), ASHRAE Trans. 73, k_f = 0.02422 + 7.214e-4 rho + 1.1797e-6 rho^2: "
               "0.181 W/(m K) at 170 kg/m3; plausible range: the same correlation over 60-400 kg/m3")
    area_air_side_outdoor_coil_square_meters: float = param(
        5.0, plausible=(3.0, 8.0), unit="m2", bounds=(0.1, 50.0),
        source=f"{_EST}: louvred-fin front-end heat exchanger 0.6 x 0.4 m face, 16 mm deep (3.8 L), "
               "1000-1500 m2/m3 air-side area density; plausible range: core size not published")
    thickness_frost_defrost_meters: float = param(
        3.0e-4, plausible=(1.5e-4, 5.0e-4), unit="m", bounds=(1.0e-5, 5.0e-3),
        source=f"{_EST}: defrost when the frost fills half of the ~1.2 mm fin gap of an automotive louvred-fin "
               "exchanger (0.3 mm on each fin face); plausible range: 25-80 % of the gap")
    mass_outdoor_coil_kilograms: float = param(
        3.0, plausible=(2.0, 5.0), unit="kg", bounds=(0.1, 50.0),
        source=f"{_EST}: aluminium front-end heat exchanger of a compact car with refrigerant hold-up, 2-4 kg; "
               "plausible range: core size not published")
    specific_heat_coil_joules_per_kilogram_kelvin: float = param(
        903.0, unit="J/(kg K)", bounds=(300.0, 2000.0),
        source="aluminium at 300 K (Incropera et al. 2007, Table A.1)")
    pwr_defrost_watts: float = param(
        3000.0, plausible=(1500.0, 5000.0), unit="W", bounds=(100.0, 20000.0),
        source=f"{_EST}: heat a reverse-cycle defrost delivers to the coil, about the heat pump's full heating "
               "capacity (2-4 kW for a compact car's R134a heat pump); the loop charges it to the TMS at COP 1, "
               "which bounds the electrical cost from above; plausible range: 1.5-5 kW")
    temp_defrost_termination_celsius: float = param(
        10.0, plausible=(5.0, 18.0), unit="degC", bounds=(0.0, 40.0),
        source=f"{_EST}: reverse-cycle defrost ends when the coil reaches ~10 C (residential heat pumps terminate "
               "at 10-18 C coil temperature); plausible range: 5-18 C")

    def constants(self, fluids: FluidParameters | None = None) -> "HumidAirConstants":
        """Constants for the compiled functions, computed once (fluids: default :class:`FluidParameters`)."""
        fluids = fluids or FluidParameters()
        return HumidAirConstants(
            specific_heat_air=fluids.specific_heat_air_joules_per_kilogram_kelvin,
            specific_heat_vapour=self.specific_heat_vapour_joules_per_kilogram_kelvin,
            specific_heat_water=self.specific_heat_water_joules_per_kilogram_kelvin,
            specific_heat_ice=self.specific_heat_ice_joules_per_kilogram_kelvin,
            latent_heat_vaporisation=self.latent_heat_vaporisation_joules_per_kilogram,
            latent_heat_fusion=self.latent_heat_fusion_joules_per_kilogram,
            moisture_per_occupant=self.mass_flow_moisture_per_occupant_kilograms_per_second,
            bypass_factor_evaporator=self.bypass_factor_evaporator,
            bypass_factor_outdoor_coil=self.bypass_factor_outdoor_coil,
            heat_transfer_windshield_inside=self.heat_transfer_windshield_inside_watts_per_square_meter_kelvin,
            heat_transfer_windshield_outside=self.heat_transfer_windshield_outside_watts_per_square_meter_kelvin,
            conductance_windshield_glass=self.conductance_windshield_glass_watts_per_square_meter_kelvin,
            margin_anti_fog=self.margin_anti_fog_kelvin,
            density_frost=self.density_frost_kilograms_per_cubic_meter,
            conductivity_frost=self.conductivity_frost_watts_per_meter_kelvin,
            area_outdoor_coil=self.area_air_side_outdoor_coil_square_meters,
            mass_frost_defrost=(self.density_frost_kilograms_per_cubic_meter
                                * self.area_air_side_outdoor_coil_square_meters
                                * self.thickness_frost_defrost_meters),
            capacitance_outdoor_coil=self.mass_outdoor_coil_kilograms
            * self.specific_heat_coil_joules_per_kilogram_kelvin,
            temp_defrost_termination=self.temp_defrost_termination_celsius,
            pwr_defrost=self.pwr_defrost_watts,
        )


class HumidAirConstants(NamedTuple):
    """Constants of the compiled humid-air functions (SI, temperatures in °C)."""

    specific_heat_air: float  # c_pa of dry air, J/(kg K) (FluidParameters)
    specific_heat_vapour: float  # c_pv, J/(kg K)
    specific_heat_water: float  # liquid condensate, J/(kg K)
    specific_heat_ice: float  # J/(kg K)
    latent_heat_vaporisation: float  # h_fg at 0 C, J/kg
    latent_heat_fusion: float  # h_if at 0 C, J/kg
    moisture_per_occupant: float  # kg/s
    bypass_factor_evaporator: float
    bypass_factor_outdoor_coil: float
    heat_transfer_windshield_inside: float  # W/(m2 K)
    heat_transfer_windshield_outside: float  # W/(m2 K)
    conductance_windshield_glass: float  # W/(m2 K)
    margin_anti_fog: float  # K
    density_frost: float  # kg/m3
    conductivity_frost: float  # W/(m K)
    area_outdoor_coil: float  # air-side area, m2
    mass_frost_defrost: float  # frost mass that triggers a defrost, kg
    capacitance_outdoor_coil: float  # m c of the coil, J/K
    temp_defrost_termination: float  # C
    pwr_defrost: float  # heat delivered to the coil while a defrost runs, W


# ----------------------------------------------------------------------------------------------------------------
# Psychrometrics
# ----------------------------------------------------------------------------------------------------------------

@njit
def pressure_saturation_water_pascals(temp_celsius):
    """Saturation pressure of water vapour over liquid water (also supercooled), Pa.

    Hyland & Wexler (1983), ASHRAE Handbook Fundamentals 2017 ch. 1, Eq. (6)
    (stated range 0...200 °C; below 0 °C it is the supercooled-water curve).
    """
    t = temp_celsius + KELVIN
    return math.exp(_C8 / t + _C9 + t * (_C10 + t * (_C11 + t * _C12)) + _C13 * math.log(t))


@njit
def pressure_saturation_ice_pascals(temp_celsius):
    """Saturation pressure of water vapour over ice, Pa.

    Hyland & Wexler (1983), ASHRAE Handbook Fundamentals 2017 ch. 1, Eq. (5) (-100...0 °C).
    """
    t = temp_celsius + KELVIN
    return math.exp(_C1 / t + _C2 + t * (_C3 + t * (_C4 + t * (_C5 + t * _C6))) + _C7 * math.log(t))


@njit
def pressure_saturation_pascals(temp_celsius):
    """Saturation vapour pressure, Pa: over ice below the triple point (0.01 °C), over liquid water above."""
    if temp_celsius < TEMP_TRIPLE_POINT_CELSIUS:
        return pressure_saturation_ice_pascals(temp_celsius)
    return pressure_saturation_water_pascals(temp_celsius)


@njit
def enhancement_factor(temp_celsius, pressure_pascals):
    """Enhancement factor of moist air, ``f = x_ws p / p_ws`` (1.003-1.006 near 1 atm).

    Buck (1981), J. Appl. Meteorol. 20:1527, temperature-dependent form of the
    Buck Research CR-1A manual (1996): ``f = 1 + 1e-4 [A + P (B + C t^2)]``,
    P in hPa, over water (A, B, C = 7.2, 0.0320, 5.9e-6) above the triple
    point and over ice (2.2, 0.0383, 6.4e-6) below.
    """
    p_hpa = 0.01 * pressure_pascals
    tt = temp_celsius * temp_celsius
    if temp_celsius < TEMP_TRIPLE_POINT_CELSIUS:
        return 1.0 + 1e-4 * (2.2 + p_hpa * (0.0383 + 6.4e-6 * tt))
    return 1.0 + 1e-4 * (7.2 + p_hpa * (0.0320 + 5.9e-6 * tt))


@njit
def _mole_fraction_saturation(temp_celsius, pressure_pascals):
    return enhancement_factor(temp_celsius, pressure_pascals) * pressure_saturation_pascals(temp_celsius) \
        / pressure_pascals


@njit
def humidity_ratio_kilograms_per_kilogram(temp_celsius, relative_humidity, pressure_pascals):
    """Humidity ratio W (kg water per kg dry air) of air at T, relative humidity (0...1) and pressure.

    ``x_w = RH f p_ws / p``, ``W = 0.621945 x_w / (1 - x_w)`` (ASHRAE 2017 ch. 1,
    Eqs. 20-24 with the enhancement factor).  Relative humidity is over ice below
    the triple point.  Returns ``inf`` where the vapour alone would exceed the
    pressure (boiling; not an operating state).
    """
    x_w = relative_humidity * _mole_fraction_saturation(temp_celsius, pressure_pascals)
    if x_w >= 1.0:
        return math.inf
    return RATIO_MOLAR_MASS_WATER_AIR * x_w / (1.0 - x_w)


@njit
def humidity_ratio_saturation_kilograms_per_kilogram(temp_celsius, pressure_pascals):
    """Humidity ratio of saturated air (over ice below the triple point), kg/kg."""
    return humidity_ratio_kilograms_per_kilogram(temp_celsius, 1.0, pressure_pascals)


@njit
def relative_humidity(temp_celsius, humidity_ratio, pressure_pascals):
    """Relative humidity (0...1, above 1 if supersaturated) of air at T, W and p: ``x_w / x_ws``."""
    x_w = humidity_ratio / (RATIO_MOLAR_MASS_WATER_AIR + humidity_ratio)
    return x_w / _mole_fraction_saturation(temp_celsius, pressure_pascals)


@njit
def temp_dew_point_celsius(humidity_ratio, pressure_pascals):
    """Dew point of air of humidity ratio W at pressure p, °C; the frost point (over ice) below 0.01 °C.

    Solves ``f(t_d, p) p_ws(t_d) = x_w p`` by Newton's method on ``ln p_ws``
    (the slope of ``ln f`` is neglected in the step, not in the residual), to
    1e-9 K.  ``-inf`` for dry air.
    """
    if humidity_ratio <= 0.0:
        return -math.inf
    x_w = humidity_ratio / (RATIO_MOLAR_MASS_WATER_AIR + humidity_ratio)
    p_w = x_w * pressure_pascals
    ice = p_w < enhancement_factor(TEMP_TRIPLE_POINT_CELSIUS, pressure_pascals) \
        * pressure_saturation_water_pascals(TEMP_TRIPLE_POINT_CELSIUS)
    # start: Magnus form over water / ice (Alduchov & Eskridge 1996)
    g = math.log(p_w / 611.2)
    if ice:
        t = 272.62 * g / (22.46 - g)
    else:
        t = 243.12 * g / (17.62 - g)
    for _ in range(50):
        tk = t + KELVIN
        if ice:
            ln_p = _C1 / tk + _C2 + tk * (_C3 + tk * (_C4 + tk * (_C5 + tk * _C6))) + _C7 * math.log(tk)
            slope = -_C1 / (tk * tk) + _C3 + tk * (2.0 * _C4 + tk * (3.0 * _C5 + tk * 4.0 * _C6)) + _C7 / tk
            p_hpa = 0.01 * pressure_pascals
            f = 1.0 + 1e-4 * (2.2 + p_hpa * (0.0383 + 6.4e-6 * t * t))
        else:
            ln_p = _C8 / tk + _C9 + tk * (_C10 + tk * (_C11 + tk * _C12)) + _C13 * math.log(tk)
            slope = -_C8 / (tk * tk) + _C10 + tk * (2.0 * _C11 + tk * 3.0 * _C12) + _C13 / tk
            p_hpa = 0.01 * pressure_pascals
            f = 1.0 + 1e-4 * (7.2 + p_hpa * (0.0320 + 5.9e-6 * t * t))
        step = (ln_p + math.log(f) - math.log(p_w)) / slope
        t -= step
        if abs(step) < 1e-9:
            break
    return t


@njit
def enthalpy_moist_air_joules_per_kilogram(temp_celsius, humidity_ratio, const):
    """Specific enthalpy of moist air per kg dry air, ``c_pa t + W (h_fg,0 + c_pv t)``, J/kg.

    ASHRAE 2017 ch. 1, Eq. (32); zero for dry air at 0 °C, vapour referred to
    liquid water at 0 °C (the reference of CoolProp's ``HAPropsSI``).
    """
    return const.specific_heat_air * temp_celsius + humidity_ratio * (
        const.latent_heat_vaporisation + const.specific_heat_vapour * temp_celsius)


@njit
def specific_heat_humid_joules_per_kilogram_kelvin(humidity_ratio, const):
    """Humid specific heat per kg dry air at constant W, ``c_pa + W c_pv``, J/(kg K)."""
    return const.specific_heat_air + humidity_ratio * const.specific_heat_vapour


@njit
def temp_from_enthalpy_celsius(enthalpy_joules_per_kilogram, humidity_ratio, const):
    """Temperature of moist air of enthalpy h (per kg dry air) and humidity ratio W, °C (inverse of Eq. 32)."""
    return (enthalpy_joules_per_kilogram - humidity_ratio * const.latent_heat_vaporisation) / (
        const.specific_heat_air + humidity_ratio * const.specific_heat_vapour)


@njit
def _enthalpy_condensate(temp_celsius, const):
    """Enthalpy of the condensate at the coil surface, J/kg (liquid water at 0 °C = 0): water, or frost below 0 °C."""
    if temp_celsius < 0.0:
        return -const.latent_heat_fusion + const.specific_heat_ice * temp_celsius
    return const.specific_heat_water * temp_celsius


@njit(reference_counts=False)
def _temp_saturated_at_enthalpy_celsius(enthalpy_joules_per_kilogram, temp_start_celsius, pressure_pascals, const):
    """Temperature of saturated air of enthalpy h, °C (Newton's method from a state below it, to 1e-9 K)."""
    t = temp_start_celsius
    for _ in range(50):
        w = humidity_ratio_saturation_kilograms_per_kilogram(t, pressure_pascals)
        g = enthalpy_moist_air_joules_per_kilogram(t, w, const) - enthalpy_joules_per_kilogram
        w2 = humidity_ratio_saturation_kilograms_per_kilogram(t + 1e-3, pressure_pascals)
        slope = (enthalpy_moist_air_joules_per_kilogram(t + 1e-3, w2, const)
                 - enthalpy_moist_air_joules_per_kilogram(t, w, const)) / 1e-3
        step = g / slope
        t -= step
        if abs(step) < 1e-9:
            break
    return t


# ----------------------------------------------------------------------------------------------------------------
# Processes
# ----------------------------------------------------------------------------------------------------------------

class EvaporatorAir(NamedTuple):
    """Result of :func:`evaporator_dehumidification` (°C, kg/kg, W, kg/s)."""

    temp_out_celsius: float
    humidity_ratio_out: float
    q_sensible_watts: float  # m (c_pa + W_out c_pv)(t_in - t_out)
    q_latent_watts: float  # m (W_in - W_out)(h_fg,0 + c_pv t_in)
    mass_flow_condensate_kilograms_per_second: float  # m (W_in - W_out), water (or frost below 0 C) left on the coil
    q_coil_watts: float  # heat to the refrigerant: sensible + latent - condensate enthalpy flow


@njit(reference_counts=False)
def evaporator_dehumidification(temp_in_celsius, humidity_ratio_in, temp_surface_celsius,
                                mass_flow_air_kilograms_per_second, bypass_factor, pressure_pascals, const):
    """Air leaving a cooling coil by the bypass-factor / apparatus-dew-point model.

    A fraction ``BF`` of the air passes the coil unchanged; the rest leaves in
    equilibrium with the coil surface at the apparatus dew point ``t_s``
    (saturated at ``t_s`` if the surface is below the air's dew point; at
    ``t_s`` with its own humidity otherwise).  The outlet is the adiabatic mix
    of the two streams, in enthalpy and humidity ratio (Stoecker & Jones 1982;
    ASHRAE Handbook HVAC Systems and Equipment, ch. 23).  Where that mix would
    be supersaturated (humid inlet, surface far below its dew point: the chord
    to the apparatus dew point crosses the convex saturation curve), the
    outlet is saturated air of the same enthalpy and the excess water is
    condensate, as EnergyPlus's DX cooling-coil model does (``CalcDoe2DXCoil``:
    a saturation error is corrected at constant outlet enthalpy).  With a
    uniform surface temperature, ``BF = exp(-NTU_air)`` (Lewis number 1:
    the same for heat and mass).

    Parameters
    ----------
    temp_in_celsius, humidity_ratio_in : float
        Air entering the coil, °C and kg/kg.
    temp_surface_celsius : float
        Coil surface (apparatus dew point), °C.  Below 0 °C the water leaves
        the air as frost.
    mass_flow_air_kilograms_per_second : float
        Dry-air mass flow, kg/s (>= 0).
    bypass_factor : float
        Share of the air that bypasses the coil, 0...1.
    pressure_pascals : float
        Air pressure, Pa.
    const : HumidAirConstants

    Returns
    -------
    EvaporatorAir
        Outlet state; sensible and latent heat removed from the air (their sum
        is ``m (h_in - h_out)`` to round-off); the condensate flow
        ``m (W_in - W_out)`` (0 when the surface is at or above the inlet dew
        point; the coil never adds water); and the heat to the refrigerant
        ``m (h_in - h_out) - m_c h_c(t_s)`` (steady-flow energy balance of the
        coil: air in = air out + condensate out + refrigerant duty).

    Notes
    -----
    Assumptions: steady flow; uniform surface temperature; the condensate
    leaves at the surface temperature (liquid water, or ice below 0 °C); no
    re-evaporation of retained water (a coil that was wet and turns dry does
    not humidify the air here).
    """
    w_s = humidity_ratio_saturation_kilograms_per_kilogram(temp_surface_celsius, pressure_pascals)
    if w_s < humidity_ratio_in:  # wet coil
        w_contact = w_s
        w_out = bypass_factor * humidity_ratio_in + (1.0 - bypass_factor) * w_s
        if w_out > humidity_ratio_in:  # round-off guard: the coil never adds water
            w_out = humidity_ratio_in
    else:  # dry coil: sensible cooling only
        w_contact = humidity_ratio_in
        w_out = humidity_ratio_in
    h_in = enthalpy_moist_air_joules_per_kilogram(temp_in_celsius, humidity_ratio_in, const)
    h_contact = enthalpy_moist_air_joules_per_kilogram(temp_surface_celsius, w_contact, const)
    h_out = bypass_factor * h_in + (1.0 - bypass_factor) * h_contact
    t_out = temp_from_enthalpy_celsius(h_out, w_out, const)
    if w_out > humidity_ratio_saturation_kilograms_per_kilogram(t_out, pressure_pascals):
        t_out = _temp_saturated_at_enthalpy_celsius(h_out, t_out, pressure_pascals, const)
        w_out = humidity_ratio_saturation_kilograms_per_kilogram(t_out, pressure_pascals)
    m = mass_flow_air_kilograms_per_second
    q_sensible = m * specific_heat_humid_joules_per_kilogram_kelvin(w_out, const) * (temp_in_celsius - t_out)
    q_latent = m * (humidity_ratio_in - w_out) * (const.latent_heat_vaporisation
                                                  + const.specific_heat_vapour * temp_in_celsius)
    m_c = m * (humidity_ratio_in - w_out)
    q_coil = m * (h_in - h_out) - m_c * _enthalpy_condensate(temp_surface_celsius, const)
    return EvaporatorAir(t_out, w_out, q_sensible, q_latent, m_c, q_coil)


@njit
def cabin_moisture_balance_step(humidity_ratio_cabin, humidity_ratio_ambient, fraction_fresh_air,
                                mass_flow_supply_kilograms_per_second, mass_flow_condensate_kilograms_per_second,
                                mass_flow_infiltration_kilograms_per_second, occupants, mass_air_cabin_kilograms,
                                dt_seconds, const):
    """Humidity ratio of the cabin air after one explicit step of its water balance.

    ``M dW/dt = (x m_sup + m_inf)(W_amb - W) + n m_occ - m_c``: the supply air
    is a mix of fresh air (share ``x``, at the ambient humidity) and return
    air (at the cabin humidity), dried at the evaporator by the condensate
    flow ``m_c``; the infiltration / per-person fresh air enters at ambient
    humidity; as much air leaves the cabin as enters, at the cabin humidity;
    each occupant releases ``m_occ``.  The recirculated share cancels.

    Parameters
    ----------
    humidity_ratio_cabin, humidity_ratio_ambient : float
        Cabin and ambient humidity ratios at the start of the step, kg/kg.
    fraction_fresh_air : float
        Fresh-air share of the supply air, 0...1.
    mass_flow_supply_kilograms_per_second : float
        HVAC supply air (dry-air basis), kg/s.
    mass_flow_condensate_kilograms_per_second : float
        Water removed from the supply air at the evaporator
        (:func:`evaporator_dehumidification`), kg/s.
    mass_flow_infiltration_kilograms_per_second : float
        Leakage and per-person fresh air outside the HVAC unit, kg/s.
    occupants : int
        Number of people on board.
    mass_air_cabin_kilograms : float
        Dry air in the cabin, kg.
    dt_seconds : float
        Step, s.  Explicit (forward Euler): stable and non-oscillating for
        ``dt (x m_sup + m_inf) < M`` (about 30 s at 0.1 kg/s of fresh air in
        3.3 kg of cabin air).
    const : HumidAirConstants

    Returns
    -------
    float
        Cabin humidity ratio at the end of the step.  Water is conserved
        exactly: ``M (W_1 - W_0) = dt`` (water in - water out).
    """
    m_fresh = fraction_fresh_air * mass_flow_supply_kilograms_per_second + mass_flow_infiltration_kilograms_per_second
    water_in = m_fresh * humidity_ratio_ambient + occupants * const.moisture_per_occupant
    water_out = m_fresh * humidity_ratio_cabin + mass_flow_condensate_kilograms_per_second
    return humidity_ratio_cabin + dt_seconds * (water_in - water_out) / mass_air_cabin_kilograms


class AntiFog(NamedTuple):
    """Result of :func:`anti_fog_fresh_air_fraction`."""

    fraction_fresh_air: float  # smallest fresh-air share of the supply that keeps the glass clear, 0...1
    feasible: bool  # False: even full fresh air leaves the cabin dew point above the limit (fraction = 1)
    temp_windshield_inner_celsius: float
    humidity_ratio_limit: float  # saturation at (glass - margin), kg/kg
    humidity_ratio_cabin: float  # steady cabin humidity ratio at the returned fraction, kg/kg


@njit
def temp_windshield_inner_celsius(temp_cabin_celsius, temp_amb_celsius, const):
    """Inner-surface temperature of the windshield, °C: two film resistances and the glass in series.

    ``t_g = t_cab - (t_cab - t_amb) U / h_i`` with
    ``1/U = 1/h_i + 1/G_glass + 1/h_o`` (one-dimensional, steady; no sun on the
    glass, no long-wave exchange with the sky beyond the film coefficients).
    """
    u = 1.0 / (1.0 / const.heat_transfer_windshield_inside + 1.0 / const.conductance_windshield_glass
               + 1.0 / const.heat_transfer_windshield_outside)
    return temp_cabin_celsius - (temp_cabin_celsius - temp_amb_celsius) * u / const.heat_transfer_windshield_inside


@njit
def anti_fog_fresh_air_fraction(temp_cabin_celsius, temp_amb_celsius, humidity_ratio_ambient, pressure_pascals,
                                occupants, mass_flow_supply_kilograms_per_second,
                                mass_flow_infiltration_kilograms_per_second, const):
    """Smallest fresh-air share of the supply air that keeps the windshield clear (anti-fog), heating mode.

    The cabin's steady humidity ratio with fresh-air share ``x`` and no
    dehumidification is ``W = W_amb + n m_occ / (x m_sup + m_inf)``
    (:func:`cabin_moisture_balance_step` at dW/dt = 0; the cabin's moisture
    time constant, ``M / (x m_sup)`` ~ 0.5-2 min, is short against a drive).
    The glass stays clear while the cabin dew point is at least the margin
    below the inner-surface temperature (:func:`temp_windshield_inner_celsius`),
    i.e. ``W <= W_lim = W_s(t_g - margin)`` (over ice below 0.01 °C).  Hence
    ``x = (n m_occ / (W_lim - W_amb) - m_inf) / m_sup``, clipped to [0, 1].

    Parameters
    ----------
    temp_cabin_celsius, temp_amb_celsius : float
        Cabin and ambient air, °C.
    humidity_ratio_ambient : float
        Ambient humidity ratio, kg/kg.
    pressure_pascals : float
        Air pressure, Pa.
    occupants : int
        People on board.
    mass_flow_supply_kilograms_per_second : float
        HVAC supply air, kg/s.
    mass_flow_infiltration_kilograms_per_second : float
        Leakage and per-person fresh air outside the HVAC unit, kg/s.
    const : HumidAirConstants

    Returns
    -------
    AntiFog
        ``fraction_fresh_air`` 0 when full recirculation keeps the glass clear;
        1 with ``feasible=False`` when even full fresh air cannot (the ambient
        air itself, or ambient plus the occupants' moisture, is too humid for
        the glass temperature): the caller must report that case (e.g. by
        dehumidifying at the evaporator), it is not hidden here.
    """
    t_g = temp_windshield_inner_celsius(temp_cabin_celsius, temp_amb_celsius, const)
    w_lim = humidity_ratio_saturation_kilograms_per_kilogram(t_g - const.margin_anti_fog, pressure_pascals)
    moisture = occupants * const.moisture_per_occupant
    margin_w = w_lim - humidity_ratio_ambient
    m_sup = mass_flow_supply_kilograms_per_second
    m_inf = mass_flow_infiltration_kilograms_per_second
    if margin_w <= 0.0:
        x = 1.0
        feasible = False
    else:
        needed = moisture / margin_w - m_inf  # fresh air through the HVAC unit, kg/s
        if needed <= 0.0:
            x = 0.0
            feasible = True
        elif needed <= m_sup:
            x = needed / m_sup
            feasible = True
        else:
            x = 1.0
            feasible = False
    m_fresh = x * m_sup + m_inf
    w_cab = humidity_ratio_ambient + moisture / m_fresh if m_fresh > 0.0 else (
        humidity_ratio_ambient if moisture <= 0.0 else math.inf)
    return AntiFog(x, feasible, t_g, w_lim, w_cab)


class CoilFrost(NamedTuple):
    """Result of :func:`outdoor_coil_frost`."""

    frosting: bool  # surface below 0 C and below the air's frost point
    mass_flow_frost_kilograms_per_second: float  # deposition rate (0 when not frosting)
    mass_frost_kilograms: float  # frost on the coil at the end of the step (0 after a defrost)
    factor_conductance: float  # UA_frosted / UA_clean at the end of the step (before the defrost reset), 0...1
    defrost: bool  # the frost reached the defrost mass in this step
    energy_defrost_joules: float  # heat of the defrost cycle triggered in this step (0 if none)


@njit
def frost_conductance_factor(mass_frost_kilograms, ua_clean_watts_per_kelvin, const):
    """``UA_frosted / UA_clean`` of the outdoor coil with ``mass_frost_kilograms`` of frost on it.

    A uniform layer of density ``rho_f`` on the air-side area ``A``, thickness
    ``delta = m_f / (rho_f A)``, conductivity ``k_f``, in series with the clean coil:
    ``UA / UA_clean = 1 / (1 + UA_clean delta / (k_f A))`` (see :func:`outdoor_coil_frost`).
    """
    area = const.area_outdoor_coil
    return 1.0 / (1.0 + ua_clean_watts_per_kelvin * mass_frost_kilograms
                  / (const.density_frost * const.conductivity_frost * area * area))


@njit(reference_counts=False)
def outdoor_coil_frost(temp_air_celsius, humidity_ratio_air, temp_surface_celsius, mass_flow_air_kilograms_per_second,
                       mass_frost_kilograms, ua_clean_watts_per_kelvin, pressure_pascals, dt_seconds, const):
    """Frost on the outdoor heat exchanger in heating (it is the evaporator) and its defrost cycle.

    * **Deposition**: the coil frosts when its surface is below 0 °C and below
      the air's frost point; the rate is the water removal of
      :func:`evaporator_dehumidification` with the outdoor coil's bypass
      factor and the surface saturated over ice (Lewis analogy),
      ``m_f' = m (1 - BF_o) (W_air - W_s,ice(t_s))`` unless the outlet would be
      supersaturated.
    * **Degradation**: the frost is a uniform layer of constant density
      ``rho_f`` on the air-side area ``A``, thickness ``delta = m_f / (rho_f A)``,
      conductivity ``k_f`` (Yonko & Sepsy 1967), in series with the clean
      coil: ``UA / UA_clean = 1 / (1 + UA_clean delta / (k_f A))``.  Only the
      conduction resistance is modelled, not the blockage of the air passages
      (it understates the loss of capacity before a defrost; the defrost
      trigger bounds the layer).
    * **Defrost**: when the frost reaches the layer thickness of the defrost
      trigger, ``m_f >= rho_f A delta_max``, a reverse-cycle defrost melts it and
      heats the coil: ``E = m_f (c_ice (0 - t_s) + h_if) + (m c)_coil max(0, t_term - t_s)``
      (melt water drains; the heat lost to the air during the defrost is not
      included).  The frost mass returns to 0.

    A published-in-spirit quasi-steady model: frost growth by mass transfer to
    a saturated-over-ice surface as in the frost-growth models reviewed by
    Iragorry, Tao & Jia (2004), HVAC&R Research 10:393, with a constant frost
    density (Hayashi et al. 1977) instead of a densifying layer.  Frost is
    neither sublimated nor melted by the air when the coil is not frosting.

    Parameters
    ----------
    temp_air_celsius, humidity_ratio_air : float
        Air entering the coil, °C and kg/kg.
    temp_surface_celsius : float
        Coil surface, °C (about the evaporating temperature plus the refrigerant film's drop).
    mass_flow_air_kilograms_per_second : float
        Dry-air flow through the coil, kg/s.
    mass_frost_kilograms : float
        Frost on the coil at the start of the step, kg.
    ua_clean_watts_per_kelvin : float
        Conductance of the clean coil, W/K.
    pressure_pascals : float
        Air pressure, Pa.
    dt_seconds : float
        Step, s.
    const : HumidAirConstants

    Returns
    -------
    CoilFrost
    """
    rate = 0.0
    frosting = False
    if temp_surface_celsius < 0.0:
        w_s = humidity_ratio_saturation_kilograms_per_kilogram(temp_surface_celsius, pressure_pascals)
        if humidity_ratio_air > w_s:
            frosting = True
            rate = evaporator_dehumidification(temp_air_celsius, humidity_ratio_air, temp_surface_celsius,
                                               mass_flow_air_kilograms_per_second, const.bypass_factor_outdoor_coil,
                                               pressure_pascals, const).mass_flow_condensate_kilograms_per_second
    mass = mass_frost_kilograms + rate * dt_seconds
    factor = frost_conductance_factor(mass, ua_clean_watts_per_kelvin, const)
    defrost = mass >= const.mass_frost_defrost and mass > 0.0
    energy = 0.0
    if defrost:
        t_s = temp_surface_celsius if temp_surface_celsius < 0.0 else 0.0
        lift = const.temp_defrost_termination - temp_surface_celsius
        energy = mass * (const.specific_heat_ice * (0.0 - t_s) + const.latent_heat_fusion) \
            + const.capacitance_outdoor_coil * (lift if lift > 0.0 else 0.0)
        mass = 0.0
    return CoilFrost(frosting, rate, mass, factor, defrost, energy)
