"""R134a vapour-compression heat pump: compressor map and per-step solver.

Implements the "Heat pump system" section of Zhao, Mohebi & Wang (2025):
compressor Eqs. (21)-(24), condenser Eq. (25), evaporator Eq. (26), and the
operating modes of Figs. 1B/1C:

* summer mixed cooling (:func:`cooling_step`): the refrigerant leaving the
  expansion valve is split by a three-way valve between the cabin
  evaporator and the battery chiller; the outdoor heat exchanger condenses;
* winter heating (:func:`heating_step`): four-way valve reversed, the cabin
  heat exchanger condenses into the supply air; the evaporator side is the
  outdoor heat exchanger (S0, ``source='air'``), the motor-loop heat
  exchanger (S1, ``source='motor'``) or both in parallel at one suction
  pressure with the motor branch limited to ``q_whr_watts``
  (S2, ``source='dual'``).

Evaporating and condensing temperatures (hence pressures) follow from the
heat-exchanger balances at every step; they are not fixed at the 2/14 bar
quoted in the paper for the validation rig.  Each heat exchanger with the
refrigerant at a constant saturation temperature is written in the
effectiveness form of its LMTD balance (Eqs. 25-26),
``Q = eps * C_ext * |T_ext,in - T_sat|`` with ``eps = 1 - exp(-UA/C_ext)``.
Superheat and subcooling are fixed (5 K, paper) and their small sensible
zones are lumped into the same UA.

The compiled solver reads named records only: a :class:`HeatingRequest` or
:class:`CoolingRequest` (the step's inputs), the previous
:class:`HeatPumpState` (warm start) and a :class:`HeatPumpCircuit`
(:class:`HeatPumpConstants`, :class:`CompressorConstants` and the
refrigerant table); it returns a :class:`HeatPumpState`.  Inside,
:class:`HeatingProblem` / :class:`CoolingProblem` hold the heat exchangers
in effectiveness form, and :class:`CycleSolution` (with its
:class:`CompressorPoint`) the cycle at one duty.

Summary of sources
------------------
* Cycle, superheat/subcooling 5 K: paper, "Heat pump system".
* Compressor model form: paper Eqs. (21)-(24) (after its ref. 25); the
  printed Eq. (21) is dimensionally inconsistent and Eqs. (23)-(24) repeat
  a1, a2 - see :class:`CompressorParameters`.
* Compressor size, speed range, efficiency coefficients, UA values, fan and
  pump ratings: engineering estimates for a compact-EV thermal system with
  2-5 kW loads, stated as such in each field's ``source``.
* Air and coolant specific heats: :class:`evtms.components.fluids.FluidParameters`,
  shared with the cabin, battery and motor.
"""
from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np

from evtms.core.jit import compiled_overload, njit
from evtms.components.control import MODE_COOLING, MODE_HEATING
from evtms.components.fluids import FluidParameters, affinity_power_watts, effectiveness
from evtms.core.parameters import ParameterError, ParameterSet, cached_constants, check_range, param
from evtms.components.refrigerant import (CycleTable, ExactProperties, TableArrays, TableProperties, default_table,
                                          discharge_temperature, property_path, raw_properties,
                                          saturation_temperature, saturation_temperature_at_least,
                                          saturation_temperature_at_most)

__all__ = [
    "CompressorParameters",
    "CompressorConstants",
    "HeatPumpParameters",
    "HeatPumpConstants",
    "CABIN_HEATING_SOURCES",
    "MOTOR_HEAT_RECOVERY",
    "HeatPumpCircuit",
    "HeatPumpState",
    "off_state",
    "ExchangerStep",
    "cabin_exchanger_step",
    "HeatingRequest",
    "CoolingRequest",
    "HeatingProblem",
    "CoolingProblem",
    "CompressorPoint",
    "CycleSolution",
    "ThermalRequest",
    "ThermalSystemStep",
    "thermal_system_step",
    "FrontEndAirFlows",
    "front_end_air_flows",
    "fan_and_pump_power_watts",
    "ConditioningPower",
    "conditioning_power_estimate",
    "heating_state",
    "cooling_state",
    "compressor_efficiencies",
    "heating_step",
    "cooling_step",
    "solve_steady",
    "SOURCES",
    "SOURCE_AIR",
    "SOURCE_MOTOR",
    "SOURCE_DUAL",
    "air_side_conductance",
    "envelope_table",
    "ENVELOPE_LIMITS",
]

SOURCES = ("air", "motor", "dual")

_EST = "engineering estimate"
#: Source of the shape coefficients of the efficiency maps (Eqs. 23-24), held fixed under uncertainty.
_SHAPE_23 = f"Eq. (23) form; coefficient {_EST}; held fixed under uncertainty: the map's level is varied through a1"
_SHAPE_24 = f"Eq. (24) form; coefficient {_EST}; held fixed under uncertainty: the map's level is varied through b1"


@dataclasses.dataclass(frozen=True)
class CompressorParameters(ParameterSet):
    """Electric scroll compressor, Eqs. (21)-(24).

    Efficiency correlations (Eqs. 23-24), written in the evident general form
    of the printed equations (which repeat ``a1, a2``)::

        eta_is  = (a1 + a2*PR) + (a3 + a4*PR)*n + (a5 + a6*PR)*n**2
        eta_vol = (b1 + b2*PR) + (b3 + b4*PR)*n + (b5 + b6*PR)*n**2

    with ``PR = p_out/p_in`` and ``n`` the shaft speed in **krpm**
    (rpm/1000), both results clamped to ``[eta_*_min, eta_*_max]``.

    Speed, Eq. (21).  As printed, ``N = m*rho*1e3/(60*eta_vol*V)`` is
    dimensionally inconsistent; the displacement relation implemented is
    ``N[rpm] = 60*m / (rho_suction*eta_vol*V_disp)``.

    The displacement (33 cm3/rev) is in the 27-34 cm3/rev class of
    automotive electric scroll compressors that serve 2-5 kW cabin/battery
    loads; the paper's validation compressor is rated 2000 W cooling
    (Model validation section).  The coefficient values are a stated
    estimate, shaped after typical published scroll behaviour (isentropic
    efficiency peaking ~0.7 at mid speed and falling with pressure ratio;
    volumetric efficiency ~0.85-0.95 falling with pressure ratio); they are
    not a fit to a specific datasheet.
    """

    displacement_cubic_meters: float = param(
        33e-6, plausible=(2.7e-05, 4e-05), unit="m3/rev", bounds=(5e-6, 150e-6),
        source=f"{_EST}: 27-34 cm3/rev automotive electric scroll class"
               "; plausible range: electric scrolls of 27-40 cm3/rev",
    )
    speed_min_rpm: float = param(
        800.0, plausible=(600.0, 1500.0), unit="rpm", bounds=(0.0, 5000.0),
        source=f"{_EST}: inverter-driven scroll minimum speed"
               "; plausible range: inverter minimum speed 600-1500 rpm")
    speed_max_rpm: float = param(
        8600.0, plausible=(7000.0, 10000.0), unit="rpm", bounds=(1000.0, 20000.0),
        source=f"{_EST}: automotive electric scroll maximum speed"
               "; plausible range: maximum speed 7000-10000 rpm")
    speed_ramp_rpm_per_second: float = param(
        500.0, plausible=(200.0, 1000.0), unit="rpm/s", bounds=(1.0, 1e5),
        source=f"{_EST}: inverter speed ramp of electric scroll compressors, a few hundred rpm/s (soft start)"
               "; plausible range: soft-start ramps of 200-1000 rpm/s")
    a1: float = param(
        0.59, plausible=(0.49, 0.69), unit="-",
        source=f"Eq. (23) form; coefficient {_EST}"
               "; plausible range: the level of the isentropic-efficiency map, +-0.1 (peak 0.6-0.8); the shape "
               "coefficients a2-a6 are held")
    a2: float = param(-0.03, unit="-", source=_SHAPE_23)
    a3: float = param(0.08, unit="1/krpm", source=_SHAPE_23)
    a4: float = param(0.001, unit="1/krpm", source=_SHAPE_23)
    a5: float = param(-0.008, unit="1/krpm2", source=_SHAPE_23)
    a6: float = param(0.0, unit="1/krpm2", source=_SHAPE_23)
    b1: float = param(
        0.90, plausible=(0.82, 0.96), unit="-",
        source=f"Eq. (24) form; coefficient {_EST}"
               "; plausible range: the level of the volumetric-efficiency map (0.8-0.95 at mid speed); the shape "
               "coefficients b2-b6 are held")
    b2: float = param(-0.025, unit="-", source=_SHAPE_24)
    b3: float = param(0.015, unit="1/krpm", source=_SHAPE_24)
    b4: float = param(0.001, unit="1/krpm", source=_SHAPE_24)
    b5: float = param(-0.0012, unit="1/krpm2", source=_SHAPE_24)
    b6: float = param(0.0, unit="1/krpm2", source=_SHAPE_24)
    pressure_ratio_min: float = param(
        1.8, plausible=(1.4, 2.2), unit="-", bounds=(1.0, 5.0),
        source=f"{_EST}: minimum pressure ratio of a scroll compressor (lubrication, axial compliance)"
               "; plausible range: scroll minimum pressure ratio 1.4-2.2")
    pressure_ratio_max: float = param(
        10.0, plausible=(8.0, 12.0), unit="-", bounds=(2.0, 30.0),
        source=f"{_EST}: maximum pressure ratio of single-stage scroll compressors (published R134a/R1234yf scroll "
               "envelopes reach pressure ratios of about 8-12 at low suction pressure before vapour injection is "
               "needed)"
               "; plausible range: single-stage scroll envelopes, pressure ratio 8-12")
    temp_discharge_max_celsius: float = param(
        125.0, plausible=(115.0, 135.0), unit="degC", bounds=(60.0, 180.0),
        source=f"{_EST}: discharge-temperature limit of R134a scroll compressors (oil and motor insulation); "
               "compressor application guidelines cap the discharge line at 120-135 degC (e.g. Copeland scroll: "
               "135 degC), automotive electric scrolls typically 120-130 degC"
               "; plausible range: 115-135 degC")
    time_on_min_seconds: float = param(
        60.0, plausible=(30.0, 180.0), unit="s", bounds=(0.0, 1800.0),
        source=f"{_EST}: minimum run time of an on/off-cycling compressor (oil return, anti-short-cycle timer), "
               "1-3 min in heat-pump and air-conditioning controls"
               "; plausible range: minimum run times of 30-180 s")
    time_off_min_seconds: float = param(
        120.0, plausible=(60.0, 300.0), unit="s", bounds=(0.0, 1800.0),
        source=f"{_EST}: anti-short-cycle delay (pressure equalisation before a restart), 1-5 min in "
               "heat-pump and air-conditioning controls; with the minimum run time it bounds the starts to "
               "3600 / time_off_min = 30 per hour"
               "; plausible range: anti-short-cycle delays of 60-300 s")
    cycling_degradation_coefficient: float = param(
        0.25, plausible=(0.1, 0.3), unit="-", bounds=(0.0, 0.9),
        source="AHRI 210/240 part-load factor PLF = 1 - C_D (1 - PLR), default C_D = 0.25 (ASHRAE Handbook, "
               "HVAC Systems and Equipment); applied to the heat delivered while the compressor cycles below its "
               "minimum speed"
               "; plausible range: measured C_D of 0.1-0.3")
    eta_is_min: float = param(
        0.30, plausible=(0.25, 0.4), unit="-", bounds=(0.05, 1.0),
        source=f"{_EST}: physical clamp of Eq. (23)"
               "; plausible range: floor of the efficiency map")
    eta_is_max: float = param(
        0.80, plausible=(0.7, 0.85), unit="-", bounds=(0.05, 1.0),
        source=f"{_EST}: physical clamp of Eq. (23)"
               "; plausible range: best electric scrolls reach 0.7-0.85")
    eta_vol_min: float = param(
        0.50, plausible=(0.4, 0.6), unit="-", bounds=(0.05, 1.0),
        source=f"{_EST}: physical clamp of Eq. (24)"
               "; plausible range: floor of the volumetric map")
    eta_vol_max: float = param(
        0.98, plausible=(0.93, 1.0), unit="-", bounds=(0.05, 1.0),
        source=f"{_EST}: physical clamp of Eq. (24)"
               "; plausible range: ceiling of the volumetric map")

    def constants(self) -> "CompressorConstants":
        """Coefficients and limits as a record for the compiled solver."""
        return CompressorConstants(
            a1=self.a1, a2=self.a2, a3=self.a3, a4=self.a4, a5=self.a5, a6=self.a6,
            b1=self.b1, b2=self.b2, b3=self.b3, b4=self.b4, b5=self.b5, b6=self.b6,
            eta_is_min=self.eta_is_min, eta_is_max=self.eta_is_max,
            eta_vol_min=self.eta_vol_min, eta_vol_max=self.eta_vol_max,
            speed_min_krpm=self.speed_min_rpm * 1e-3,
            rpm_per_volume_flow=60.0 / self.displacement_cubic_meters,
            pressure_ratio_min=self.pressure_ratio_min,
            speed_max_rpm=self.speed_max_rpm,
            speed_ramp_rpm_per_second=self.speed_ramp_rpm_per_second,
            pressure_ratio_max=self.pressure_ratio_max, temp_discharge_max_celsius=self.temp_discharge_max_celsius,
            time_on_min_seconds=self.time_on_min_seconds, time_off_min_seconds=self.time_off_min_seconds,
            cycling_degradation_coefficient=self.cycling_degradation_coefficient)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.speed_max_rpm <= self.speed_min_rpm:
            raise ParameterError("CompressorParameters.speed_max_rpm must exceed speed_min_rpm")
        if self.pressure_ratio_max <= self.pressure_ratio_min:
            raise ParameterError("CompressorParameters.pressure_ratio_max must exceed pressure_ratio_min")
        if self.eta_is_max < self.eta_is_min or self.eta_vol_max < self.eta_vol_min:
            raise ParameterError("CompressorParameters: efficiency clamp maximum below minimum")

    def starts_per_hour_max(self) -> float:
        """Upper bound of compressor starts per hour of running (one more in any window): ``3600 / time_off_min``.

        Every start, for the cabin, the chiller or on/off cycling below the
        minimum speed, follows at least ``time_off_min_seconds`` off
        (:func:`thermal_system_step`).
        """
        return math.inf if self.time_off_min_seconds <= 0.0 else 3600.0 / self.time_off_min_seconds


#: Sources of cabin heat (:attr:`HeatPumpParameters.cabin_heating_source`).
CABIN_HEATING_SOURCES = ("heat-pump", "resistive")
#: Whether the heat pump can draw the motor loop's heat (:attr:`HeatPumpParameters.motor_heat_recovery`).
MOTOR_HEAT_RECOVERY = ("available", "none")
_ARCHITECTURE_FIELDS = ("cabin_heating_source", "motor_heat_recovery")


@dataclasses.dataclass(frozen=True)
class HeatPumpParameters(ParameterSet):
    """Heat exchangers, fans and pumps of the heat pump (Figs. 1B/1C).

    UA values are overall conductances (W/K) of the refrigerant-side
    saturated zone against the external fluid, used in the effectiveness
    form of Eqs. (25)-(26).  Fan and pump electrical power follow the
    affinity law ``P = P_rated * (flow/flow_rated)**3``.

    The outdoor heat exchanger sees at least the fan's design air flow
    ``mass_flow_outdoor_air_kilograms_per_second`` whenever it is in use
    (cooling, S0, S2), and the ram air of the vehicle speed
    (``rho A r v``) when that is more; the fan supplies only what ram air
    does not.  In S1 (``source='motor'``) and when idle the outdoor fan is
    off.

    Summary of sources: superheat/subcooling from the paper ("Heat pump
    system"); all conductances, flows and ratings are engineering estimates
    for a compact EV with 2-5 kW thermal loads; the air and coolant
    specific heats come from :class:`evtms.components.fluids.FluidParameters`.
    """

    ua_cabin_condenser_watts_per_kelvin: float = param(
        250.0, plausible=(150.0, 400.0), unit="W/K", bounds=(1.0, 5000.0),
        source=f"{_EST}: inner condenser, ~2 NTU at 0.12 kg/s air"
               "; plausible range: 1.2-3.3 NTU at 0.12 kg/s air: core size not published")
    ua_cabin_evaporator_watts_per_kelvin: float = param(
        300.0, plausible=(180.0, 480.0), unit="W/K", bounds=(1.0, 5000.0),
        source=f"{_EST}: HVAC evaporator core, ~2.5 NTU at 0.12 kg/s air"
               "; plausible range: 1.5-4 NTU at 0.12 kg/s air: core size not published")
    ua_outdoor_hx_watts_per_kelvin: float = param(
        700.0, plausible=(450.0, 1100.0), unit="W/K", bounds=(1.0, 10000.0),
        source=f"{_EST}: front-end heat exchanger, ~1.2 NTU at design air flow"
               "; plausible range: 0.8-1.8 NTU at design air flow")
    ua_chiller_watts_per_kelvin: float = param(
        600.0, plausible=(350.0, 1000.0), unit="W/K", bounds=(1.0, 10000.0),
        source=f"{_EST}: brazed-plate battery chiller"
               "; plausible range: brazed-plate chillers of 3-6 kW class")
    ua_motor_hx_watts_per_kelvin: float = param(
        400.0, plausible=(250.0, 650.0), unit="W/K", bounds=(1.0, 10000.0),
        source=f"{_EST}: brazed-plate refrigerant/motor-coolant heat exchanger"
               "; plausible range: brazed-plate exchangers of 2-4 kW class")
    superheat_kelvin: float = param(5.0, unit="K", bounds=(0.0, 30.0), source="paper, Heat pump system: superheat 5 K")
    subcool_kelvin: float = param(5.0, unit="K", bounds=(0.0, 30.0), source="paper, Heat pump system: subcooling 5 K")
    pressure_evap_min_pascal: float = param(
        1.0e5, plausible=(0.8e5, 1.4e5), unit="Pa", bounds=(0.3e5, 3.0e5),
        source=f"{_EST}: lowest suction pressure, about atmospheric (R134a saturates at 1.0 bar at -26.4 degC) so a "
               "leak does not draw air and moisture into the circuit and the suction density (capacity) stays "
               "usable; applied to every evaporator branch (air, motor coolant, both)"
               "; plausible range: suction-pressure floors of 0.8-1.4 bar abs")
    temp_evap_max_celsius: float = param(
        25.0, plausible=(20.0, 28.0), unit="degC", bounds=(-40.0, 30.0),
        source=f"{_EST}: compressor envelope / maximum operating pressure of the EEV"
               "; plausible range: envelope / EEV pressure limit")
    temp_cond_min_celsius: float = param(
        5.0, plausible=(2.0, 10.0), unit="degC", bounds=(0.0, 80.0),
        source=f"{_EST}: minimum head pressure held by the EEV"
               "; plausible range: head pressure the EEV holds")
    temp_cond_max_celsius: float = param(
        75.0, plausible=(68.0, 78.0), unit="degC", bounds=(0.0, 80.0),
        source=f"{_EST}: high-pressure limit (~23.6 bar)"
               "; plausible range: high-pressure cut-out 20-25 bar")
    temp_lift_min_kelvin: float = param(
        5.0, plausible=(3.0, 8.0), unit="K", bounds=(1.0, 40.0),
        source=f"{_EST}: minimum saturation-temperature lift"
               "; plausible range: minimum lift of scroll compressors")
    mass_flow_outdoor_air_kilograms_per_second: float = param(
        0.6, plausible=(0.4, 0.9), unit="kg/s", bounds=(0.01, 5.0), source=f"{_EST}: ~1800 m3/h front-end fan flow"
                                                     "; plausible range: front-end fan flow 1200-2700 m3/h")
    ua_cabin_refrigerant_film_watts_per_kelvin: float = param(
        2000.0, plausible=(1000.0, 5000.0), unit="W/K", bounds=(10.0, 50000.0),
        source=f"{_EST}: refrigerant-side (condensing / evaporating film) conductance of the cabin cores, "
               "2-5 kW/(m2 K) two-phase coefficients on ~0.5-1 m2 of tube surface; in series with the core's "
               "air side, the two make up the core's overall UA"
               "; plausible range: 1-5 kW/K")
    capacitance_cabin_exchanger_joules_per_kelvin: float = param(
        3000.0, plausible=(1500.0, 6000.0), unit="J/K", bounds=(1.0, 100000.0),
        source=f"{_EST}: inner condenser and evaporator ~1.5 kg aluminium each (900 J/(kg K), 2.7 kJ/K) plus "
               "refrigerant and housing hold-up; heat reaches the supply air through this mass"
               "; plausible range: 1-3 kg of aluminium per core plus hold-up")
    temp_amb_heat_pump_min_celsius: float = param(
        -40.0, plausible=(-40.0, -15.0), unit="degC", bounds=(-40.0, 10.0),
        source=f"{_EST}: optional low-ambient lock-out of the outdoor (air) evaporator branch, off by default "
               "(-40 degC, the lowest ambient of the model): the operating envelope (suction pressure, pressure "
               "ratio, discharge temperature) limits the cycle continuously; a calibration may set a "
               "manufacturer's lock-out here"
               "; plausible range: lock-outs of R134a heat pumps between -40 (none) and -15 degC")
    area_front_heat_exchanger_square_meters: float = param(
        0.3, plausible=(0.2, 0.4), unit="m2", bounds=(0.0, 2.0),
        source=f"{_EST}: face area of a compact-car front-end module (~0.6 m x 0.5 m)"
               "; plausible range: front-end module face area +-30 %")
    ram_air_velocity_ratio: float = param(
        0.25, plausible=(0.15, 0.35), unit="-", bounds=(0.0, 1.0),
        source=f"{_EST}: core face velocity of a front-end module with the fan off, ~20-30 % of vehicle speed"
               "; plausible range: grille and core losses, 15-35 % of vehicle speed")
    pwr_blower_rated_watts: float = param(
        350.0, plausible=(200.0, 450.0), unit="W", bounds=(0.0, 2000.0),
        source=f"{_EST}: 12 V HVAC blower at full speed"
               "; plausible range: 12 V HVAC blowers of 200-450 W")
    mass_flow_blower_rated_kilograms_per_second: float = param(
        0.16, plausible=(0.12, 0.2), unit="kg/s", bounds=(0.01, 2.0), source=f"{_EST}: ~480 m3/h HVAC blower rated flow"
                                                      "; plausible range: rated flow 360-600 m3/h")
    pwr_outdoor_fan_rated_watts: float = param(
        400.0, plausible=(250.0, 600.0), unit="W", bounds=(0.0, 3000.0),
        source=f"{_EST}: front-end radiator/condenser fan"
               "; plausible range: front-end fans of 250-600 W")
    mass_flow_outdoor_fan_rated_kilograms_per_second: float = param(
        0.8, plausible=(0.6, 1.1), unit="kg/s", bounds=(0.01, 5.0), source=f"{_EST}: front-end fan rated flow"
                                                     "; plausible range: rated flow 1800-3300 m3/h")
    pwr_battery_pump_rated_watts: float = param(
        60.0, plausible=(30.0, 100.0), unit="W", bounds=(0.0, 1000.0),
        source=f"{_EST}: 12 V electric coolant pump"
               "; plausible range: 12 V coolant pumps of 30-100 W")
    mass_flow_battery_pump_rated_kilograms_per_second: float = param(
        0.25, plausible=(0.18, 0.35), unit="kg/s", bounds=(0.01, 5.0), source=f"{_EST}: ~14 L/min glycol"
                                                      "; plausible range: rated flow 10-20 L/min")
    pwr_motor_pump_rated_watts: float = param(
        60.0, plausible=(30.0, 100.0), unit="W", bounds=(0.0, 1000.0),
        source=f"{_EST}: 12 V electric coolant pump"
               "; plausible range: 12 V coolant pumps of 30-100 W")
    mass_flow_motor_pump_rated_kilograms_per_second: float = param(
        0.25, plausible=(0.18, 0.35), unit="kg/s", bounds=(0.01, 5.0), source=f"{_EST}: ~14 L/min glycol"
                                                      "; plausible range: rated flow 10-20 L/min")

    cabin_heating_source: str = param(
        "heat-pump", choices=CABIN_HEATING_SOURCES, unit="-",
        source="Zhao et al. 2025: the heat pump heats the cabin, the backup heater covers what it cannot "
               "(Tesla Model 3); 'resistive': the car has no heat pump, its resistive heater "
               "(ControlParameters.pwr_backup_heater_rated_watts) heats the cabin and the compressor only cools")
    motor_heat_recovery: str = param(
        "available", choices=MOTOR_HEAT_RECOVERY, unit="-",
        source="Zhao et al. 2025: the heat pump can draw the motor loop's heat (WHR strategies S1, S2); 'none': "
               "no motor-coolant evaporator, S1 and S2 are input errors")

    def constants(self, fluids: FluidParameters | None = None) -> "HeatPumpConstants":
        """Every value, by name, as a record for the compiled solver, with the air and coolant properties of
        ``fluids`` (default :class:`evtms.components.fluids.FluidParameters`)."""
        fluids = fluids or FluidParameters()
        table = default_table(self.superheat_kelvin, self.subcool_kelvin)
        return HeatPumpConstants(
            **{k: v for k, v in self.values().items() if k not in _ARCHITECTURE_FIELDS},
            heating_by_heat_pump=1.0 if self.cabin_heating_source == "heat-pump" else 0.0,
            temp_evap_min_celsius=table.t_sat_c(self.pressure_evap_min_pascal),
            specific_heat_air_joules_per_kilogram_kelvin=fluids.specific_heat_air_joules_per_kilogram_kelvin,
            specific_heat_coolant_joules_per_kilogram_kelvin=fluids.specific_heat_coolant_joules_per_kilogram_kelvin,
            mass_flow_ram_air_per_speed=fluids.density_air_kilograms_per_cubic_meter
            * self.area_front_heat_exchanger_square_meters * self.ram_air_velocity_ratio)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.temp_cond_max_celsius <= self.temp_cond_min_celsius:
            raise ParameterError("HeatPumpParameters.temp_cond_max_celsius must exceed temp_cond_min_celsius")
        if self.cabin_heating_source == "resistive" and self.motor_heat_recovery == "available":
            raise ParameterError("HeatPumpParameters: motor_heat_recovery = 'available' needs "
                                 "cabin_heating_source = 'heat-pump' (a resistive car has no heat pump to draw "
                                 "the motor's heat)")


class CompressorConstants(NamedTuple):
    """:class:`CompressorParameters` for the compiled solver (speed minimum in krpm, ``60 / V_disp``)."""

    a1: float
    a2: float
    a3: float
    a4: float
    a5: float
    a6: float
    b1: float
    b2: float
    b3: float
    b4: float
    b5: float
    b6: float
    eta_is_min: float
    eta_is_max: float
    eta_vol_min: float
    eta_vol_max: float
    speed_min_krpm: float
    rpm_per_volume_flow: float  # 60 / V_disp, rpm per (m3/s), Eq. (21)
    pressure_ratio_min: float
    speed_max_rpm: float
    speed_ramp_rpm_per_second: float
    pressure_ratio_max: float
    temp_discharge_max_celsius: float
    time_on_min_seconds: float
    time_off_min_seconds: float
    cycling_degradation_coefficient: float


class HeatPumpConstants(NamedTuple):
    """:class:`HeatPumpParameters` for the compiled solver (same names, same units) and the fluid properties it
    needs."""

    ua_cabin_condenser_watts_per_kelvin: float
    ua_cabin_evaporator_watts_per_kelvin: float
    ua_outdoor_hx_watts_per_kelvin: float
    ua_chiller_watts_per_kelvin: float
    ua_motor_hx_watts_per_kelvin: float
    superheat_kelvin: float
    subcool_kelvin: float
    pressure_evap_min_pascal: float
    temp_evap_max_celsius: float
    temp_cond_min_celsius: float
    temp_cond_max_celsius: float
    temp_lift_min_kelvin: float
    mass_flow_outdoor_air_kilograms_per_second: float
    ua_cabin_refrigerant_film_watts_per_kelvin: float
    capacitance_cabin_exchanger_joules_per_kelvin: float
    temp_amb_heat_pump_min_celsius: float
    area_front_heat_exchanger_square_meters: float
    ram_air_velocity_ratio: float
    pwr_blower_rated_watts: float
    mass_flow_blower_rated_kilograms_per_second: float
    pwr_outdoor_fan_rated_watts: float
    mass_flow_outdoor_fan_rated_kilograms_per_second: float
    pwr_battery_pump_rated_watts: float
    mass_flow_battery_pump_rated_kilograms_per_second: float
    pwr_motor_pump_rated_watts: float
    mass_flow_motor_pump_rated_kilograms_per_second: float
    specific_heat_air_joules_per_kilogram_kelvin: float  # from FluidParameters
    specific_heat_coolant_joules_per_kilogram_kelvin: float  # from FluidParameters
    mass_flow_ram_air_per_speed: float  # rho_air A r, kg/s per m/s of vehicle speed
    temp_evap_min_celsius: float  # saturation temperature at pressure_evap_min_pascal
    heating_by_heat_pump: float  # 1: the heat pump heats the cabin; 0: resistive heating only (cabin_heating_source)


_DEFAULT_HP = HeatPumpParameters()
_DEFAULT_COMP = CompressorParameters()


class HeatPumpState(NamedTuple):
    """Steady state of the heat pump in one time step (SI, W, Pa, degC).

    ``q_cond_watts = q_evap_* sum + pwr_compressor_watts`` (Eq. 25/26 with
    Eq. 22).  ``pwr_fans_watts`` = cabin blower + outdoor-HX fan;
    ``pwr_pumps_watts`` = coolant pumps of the loops the heat pump uses
    (battery loop in cooling, motor loop in S1/S2), both from
    :func:`fan_and_pump_power_watts`.  ``cop`` is the heating COP in heating
    mode and the cooling COP in cooling mode (compressor only).
    ``limited`` is True when the compressor speed or a saturation
    temperature limit capped the delivered heat; the q values are then the
    delivered ones.  A heat pump that is off has NaN temperatures and
    pressures and zeros elsewhere.
    """

    temp_evap_celsius: float
    temp_cond_celsius: float
    p_evap_pa: float
    p_cond_pa: float
    mass_flow_kilograms_per_second: float
    speed_rpm: float
    eta_is: float
    eta_vol: float
    pwr_compressor_watts: float
    q_cond_watts: float
    q_evap_air_watts: float
    q_evap_motor_watts: float
    q_evap_battery_watts: float
    q_evap_cabin_watts: float
    pwr_fans_watts: float
    cop: float
    limited: bool
    pwr_pumps_watts: float = 0.0
    pressure_ratio: float = 0.0
    temp_discharge_celsius: float = math.nan  # compressor outlet, Eq. (22) with eta_is
    time_in_state_seconds: float = math.inf  # since the compressor last started or stopped
    energy_banked_joules: float = 0.0  # on/off cycling: heat (cooling) delivered beyond the request, not yet used
    q_cycling_loss_watts: float = 0.0  # capacity lost to on/off cycling (part-load factor)
    cycling: float = 0.0  # 1 while the compressor cycles at its minimum speed


#: Evaporator source codes of the compiled solver (order of :data:`SOURCES`).
SOURCE_AIR, SOURCE_MOTOR, SOURCE_DUAL = 0, 1, 2


class HeatPumpCircuit(NamedTuple):
    """Constants of the compiled solver: heat exchangers, compressor and refrigerant properties."""

    heat_pump: HeatPumpConstants
    compressor: CompressorConstants
    table: TableArrays  # refrigerant property table (evtms.components.refrigerant.CycleTable.arrays)
    exact: TableProperties | ExactProperties  # refrigerant properties from the table, or CoolProp (property_path)


class HeatingRequest(NamedTuple):
    """Inputs of :func:`heating_state` (Fig. 1C), in the units of :func:`heating_step`."""

    q_supply_watts: float  # heat asked for the cabin supply air
    temp_air_in_celsius: float  # air entering the cabin heat exchanger
    mass_flow_air_kilograms_per_second: float  # supply air through the cabin heat exchanger
    temp_amb_celsius: float  # air at the outdoor heat exchanger
    source: int  # SOURCE_AIR (S0), SOURCE_MOTOR (S1) or SOURCE_DUAL (S2)
    temp_motor_coolant_celsius: float  # motor coolant entering the WHR heat exchanger (S1, S2)
    mass_flow_motor_coolant_kilograms_per_second: float  # motor coolant through it (S1, S2)
    q_whr_watts: float  # S2 set point of the heat drawn from the motor loop
    mass_flow_outdoor_air_kilograms_per_second: float  # fan and ram air through the outdoor heat exchanger
    energy_exchanger_joules: float = 0.0  # heat stored in the cabin-side exchanger mass, C (T_hx - T_air,in)
    dt_s: float = math.inf  # time step of the exchanger mass (inf: steady state)
    q_air_max_watts: float = math.inf  # most heat the supply air may take from the exchanger (supply limit)
    factor_outdoor_conductance: float = 1.0  # UA of the outdoor exchanger over its clean value (frost)
    #: the air side of the cabin condenser at this flow (air_side_conductance), W/K, if the caller has it; NaN: computed
    conductance_exchanger_air_watts_per_kelvin: float = math.nan


class CoolingRequest(NamedTuple):
    """Inputs of :func:`cooling_state` (Fig. 1B), in the units of :func:`cooling_step`."""

    q_cabin_watts: float  # sensible heat to take from the cabin supply air
    temp_air_in_celsius: float  # air entering the cabin evaporator
    mass_flow_air_kilograms_per_second: float
    q_chiller_watts: float  # heat to take from the battery coolant
    temp_battery_coolant_celsius: float  # coolant entering the chiller
    mass_flow_battery_coolant_kilograms_per_second: float
    temp_amb_celsius: float  # air at the outdoor heat exchanger (condenser)
    mass_flow_outdoor_air_kilograms_per_second: float  # fan and ram air through it
    energy_exchanger_joules: float = 0.0  # as in HeatingRequest (negative when the mass is cold)
    dt_s: float = math.inf
    conductance_exchanger_air_watts_per_kelvin: float = math.nan  # as in HeatingRequest, of the cabin evaporator


class HeatingProblem(NamedTuple):
    """What the heating solver solves: its heat exchangers in effectiveness form (Eqs. 25-26), start and limit."""

    temp_air_in_celsius: float
    capacity_rate_air_watts_per_kelvin: float  # m_air c_air through the cabin condenser
    temp_condenser_base_kelvin: float  # T_cond - T_air,in = max(b + q r, b_cap + q r_cap) (exchanger mass, Eq. 25)
    resistance_condenser_kelvin_per_watt: float  # r
    temp_condenser_base_capped_kelvin: float  # b_cap (-inf without a supply limit)
    resistance_condenser_capped_kelvin_per_watt: float  # r_cap
    temp_amb_celsius: float
    conductance_air_source_watts_per_kelvin: float  # eps_o C_o of the outdoor evaporator (0: closed), Eq. (26)
    temp_motor_coolant_celsius: float
    conductance_motor_source_watts_per_kelvin: float  # eps_m C_m of the WHR evaporator (0: closed), Eq. (26)
    q_motor_max_watts: float  # cap of the motor branch: q_whr in S2, infinite in S1
    pwr_compressor_start_watts: float  # compressor power of a nearby solution (warm start), NaN for none
    speed_start_rpm: float  # its speed, NaN for none
    speed_max_rpm: float  # highest speed of this step (compressor limit, speed ramp)


class CoolingProblem(NamedTuple):
    """What the cooling solver solves: both evaporators and the outdoor condenser (Eqs. 25-26), start and limit."""

    q_cabin_watts: float
    temp_cabin_air_in_celsius: float
    temp_evaporator_base_kelvin: float  # T_air,in - T_evap = q r - b for the cabin branch (exchanger mass, Eq. 26)
    resistance_evaporator_kelvin_per_watt: float  # r
    q_chiller_watts: float
    temp_battery_coolant_celsius: float
    capacity_rate_coolant_watts_per_kelvin: float  # m_cool c_cool (1 while the chiller is closed)
    effectiveness_chiller: float  # Eq. (26)
    temp_amb_celsius: float
    conductance_outdoor_watts_per_kelvin: float  # eps_o C_o of the outdoor condenser, Eq. (25)
    pwr_compressor_start_watts: float  # as in HeatingProblem
    speed_start_rpm: float
    speed_max_rpm: float


class CompressorPoint(NamedTuple):
    """The compressor at fixed saturation temperatures, Eqs. (21)-(24) (SI)."""

    p_evap_pa: float
    p_cond_pa: float
    mass_flow_kilograms_per_second: float
    speed_rpm: float  # Eq. (21)
    eta_is: float  # Eq. (23)
    eta_vol: float  # Eq. (24)
    pwr_compressor_watts: float  # Eq. (22)
    q_evap_watts: float  # m (h_suction - h_liquid), refrigerant side of the evaporators


class CycleSolution(NamedTuple):
    """A steady cycle of the heating or the cooling solver for one duty."""

    temp_evap_celsius: float
    temp_cond_celsius: float
    compressor: CompressorPoint
    q_evap_cabin_watts: float  # cooling: duty of the cabin evaporator (0 in heating)
    q_evap_battery_watts: float  # cooling: duty of the chiller (0 in heating)
    feasible: bool  # within the speed, pressure-ratio, discharge- and saturation-temperature limits
    temp_discharge_celsius: float


# --------------------------------------------------------------------------- #
# Component relations
# --------------------------------------------------------------------------- #
@njit
def off_state():
    """The state of a heat pump that does not run: NaN temperatures and pressures, zeros elsewhere."""
    nan = math.nan
    return HeatPumpState(
        temp_evap_celsius=nan, temp_cond_celsius=nan, p_evap_pa=nan, p_cond_pa=nan,
        mass_flow_kilograms_per_second=0.0, speed_rpm=0.0, eta_is=0.0, eta_vol=0.0, pwr_compressor_watts=0.0,
        q_cond_watts=0.0, q_evap_air_watts=0.0, q_evap_motor_watts=0.0, q_evap_battery_watts=0.0,
        q_evap_cabin_watts=0.0, pwr_fans_watts=0.0, cop=0.0, limited=False, pwr_pumps_watts=0.0,
        pressure_ratio=0.0, temp_discharge_celsius=nan, time_in_state_seconds=math.inf, energy_banked_joules=0.0,
        q_cycling_loss_watts=0.0, cycling=0.0)


@njit
def _controlled(hs, heating, q_cond, q_cabin, q_battery, loss, limited, time_in_state, banked, cycling):
    """``hs`` with the delivered heats, the cycling loss, the limit flag and the on/off-cycling state replaced."""
    w = hs.pwr_compressor_watts
    cop = 0.0
    if w > 0.0:
        cop = q_cond / w if heating else (q_cabin + q_battery) / w
    return HeatPumpState(
        temp_evap_celsius=hs.temp_evap_celsius, temp_cond_celsius=hs.temp_cond_celsius, p_evap_pa=hs.p_evap_pa,
        p_cond_pa=hs.p_cond_pa, mass_flow_kilograms_per_second=hs.mass_flow_kilograms_per_second,
        speed_rpm=hs.speed_rpm, eta_is=hs.eta_is, eta_vol=hs.eta_vol, pwr_compressor_watts=w, q_cond_watts=q_cond,
        q_evap_air_watts=hs.q_evap_air_watts, q_evap_motor_watts=hs.q_evap_motor_watts,
        q_evap_battery_watts=q_battery, q_evap_cabin_watts=q_cabin, pwr_fans_watts=hs.pwr_fans_watts, cop=cop,
        limited=limited, pwr_pumps_watts=hs.pwr_pumps_watts, pressure_ratio=hs.pressure_ratio,
        temp_discharge_celsius=hs.temp_discharge_celsius, time_in_state_seconds=time_in_state,
        energy_banked_joules=banked, q_cycling_loss_watts=loss, cycling=cycling)


class ExchangerStep(NamedTuple):
    """Result of :func:`cabin_exchanger_step`."""

    energy_stored_joules: float  # C (T_hx - T_air,in) at the end of the step
    q_to_air_watts: float  # heat handed to the supply air: from the exchanger mass plus the backup heater
    pwr_backup_heater_watts: float  # backup heat delivered (within the supply-air limit)


@njit
def air_side_conductance(ua_overall_watts_per_kelvin, ua_film_watts_per_kelvin, capacity_rate_air_watts_per_kelvin):
    """Conductance ``g = eps_a m c`` between a cabin core's mass and its air (W/K).

    The core's overall conductance (Eqs. 25-26 in effectiveness form,
    ``K = eps(UA) m c``) is the refrigerant film and the air side in
    series, ``1/K = 1/UA_film + 1/g``, so a steady core gives exactly the
    overall relation; ``g`` is at most ``m c`` (effectiveness 1).
    """
    c_air = capacity_rate_air_watts_per_kelvin
    if not c_air > 0.0:
        return 0.0
    k = effectiveness(ua_overall_watts_per_kelvin, c_air) * c_air
    r = 1.0 / k - 1.0 / ua_film_watts_per_kelvin
    if r <= 1.0 / c_air:
        return c_air
    return 1.0 / r


@njit
def _exchanger_line(energy_joules, g, c, dt_s):
    """(b, r) with ``T_hx - T_air,in = b + q r`` at the end of an implicit step of the mass with heat ``q`` in
    (:func:`cabin_exchanger_step` without supply limit); steady state (``b = 0``, ``r = 1/g``) for infinite ``dt``."""
    if math.isinf(dt_s):
        return 0.0, 1.0 / g
    d = c + g * dt_s
    return energy_joules / d, dt_s / d


@njit
def cabin_exchanger_step(energy_stored_joules, q_source_watts, pwr_backup_heater_watts, mass_flow_air_kgps, dt_s,
                         ua_overall_watts_per_kelvin, q_air_max_watts, hpc,
                         conductance_exchanger_air_watts_per_kelvin=math.nan):
    """Thermal mass of the cabin-side exchangers between the refrigerant and the supply air.

    The refrigerant puts ``q_source`` into the exchanger mass ``C`` (the
    inner condenser while heating, the evaporator while cooling); the
    supply air takes ``q_air = g (T_hx - T_in)`` with ``g`` the air side of
    the core's own overall UA (:func:`air_side_conductance`).  With
    ``E = C (T_hx - T_in)`` the step is implicit in ``E``:
    ``E_new = (E + q_source dt) / (1 + g dt / C)``, ``q_air = g E_new / C``,
    so ``E_new - E = (q_source - q_air) dt`` exactly and it is stable at any
    step.  The blend door lets the air take at most ``q_air_max`` (supply-air
    limit); the mass then keeps the rest, ``E_new = E + (q_source - q_air_max) dt``.
    The backup heater (PTC) sits in the air downstream of the core: its heat
    reaches the air directly, within what the limit leaves.  Without air flow
    the mass keeps its heat and the backup heater is off.

    Parameters
    ----------
    energy_stored_joules : float
        Stored heat at the start of the step, J (negative when cold).
    q_source_watts : float
        Heat from the refrigerant, W (negative = cooling).
    pwr_backup_heater_watts : float
        Backup heat asked for, W.
    mass_flow_air_kgps : float
        Supply-air flow, kg/s.
    dt_s : float
        Time step, s.
    ua_overall_watts_per_kelvin : float
        Overall UA of the core in use (condenser while heating, evaporator while cooling).
    q_air_max_watts : float
        Most heat the supply air may take (``inf``: no limit).
    hpc : HeatPumpConstants
    conductance_exchanger_air_watts_per_kelvin : float
        ``g`` of this core at this flow if the caller has it (the co-simulation computes it once a step for the
        heat pump's solver and this step); NaN (default): computed here.

    Returns
    -------
    ExchangerStep
    """
    c = hpc.capacitance_cabin_exchanger_joules_per_kelvin
    if not mass_flow_air_kgps > 0.0:
        return ExchangerStep(energy_stored_joules + q_source_watts * dt_s, 0.0, 0.0)
    g = conductance_exchanger_air_watts_per_kelvin
    if math.isnan(g):
        c_air = mass_flow_air_kgps * hpc.specific_heat_air_joules_per_kilogram_kelvin
        g = air_side_conductance(ua_overall_watts_per_kelvin, hpc.ua_cabin_refrigerant_film_watts_per_kelvin, c_air)
    e_new = (energy_stored_joules + q_source_watts * dt_s) / (1.0 + g * dt_s / c)
    q_air = g * e_new / c
    cap = q_air_max_watts if q_air_max_watts > 0.0 else 0.0
    if q_air > cap:
        q_air = cap
        e_new = energy_stored_joules + (q_source_watts - cap) * dt_s
    p_b = pwr_backup_heater_watts
    if p_b > cap - q_air:
        p_b = max(cap - q_air, 0.0)
    return ExchangerStep(e_new, q_air + p_b, p_b)


@njit
def fan_and_pump_power_watts(hpc, mass_flow_blower, mass_flow_outdoor_air, mass_flow_radiator_air,
                             mass_flow_battery_coolant, mass_flow_motor_coolant):
    """Electrical power of every fan and pump of the thermal system, W (affinity law).

    Parameters
    ----------
    hpc : HeatPumpConstants
    mass_flow_blower : float
        Cabin supply air through the HVAC blower, kg/s.
    mass_flow_outdoor_air : float
        Air through the outdoor heat exchanger (0 when it is idle), kg/s.
    mass_flow_radiator_air : float
        Air through the motor radiator, kg/s (same front-end fan type).
    mass_flow_battery_coolant, mass_flow_motor_coolant : float
        Coolant flows of the battery and motor loops, kg/s.

    Returns
    -------
    tuple of float
        ``(pwr_fans_watts, pwr_pumps_watts)``.
    """
    fans = (affinity_power_watts(hpc.pwr_blower_rated_watts, mass_flow_blower,
                                 hpc.mass_flow_blower_rated_kilograms_per_second)
            + affinity_power_watts(hpc.pwr_outdoor_fan_rated_watts, mass_flow_outdoor_air,
                                   hpc.mass_flow_outdoor_fan_rated_kilograms_per_second)
            + affinity_power_watts(hpc.pwr_outdoor_fan_rated_watts, mass_flow_radiator_air,
                                   hpc.mass_flow_outdoor_fan_rated_kilograms_per_second))
    pumps = (affinity_power_watts(hpc.pwr_battery_pump_rated_watts, mass_flow_battery_coolant,
                                  hpc.mass_flow_battery_pump_rated_kilograms_per_second)
             + affinity_power_watts(hpc.pwr_motor_pump_rated_watts, mass_flow_motor_coolant,
                                    hpc.mass_flow_motor_pump_rated_kilograms_per_second))
    return fans, pumps


@njit
def _efficiencies(cc, pressure_ratio, speed_rpm):
    """(eta_is, eta_vol) of Eqs. (23)-(24), clamped; below the minimum speed evaluated there."""
    pr = pressure_ratio
    x = speed_rpm * 1e-3
    if x < cc.speed_min_krpm:
        x = cc.speed_min_krpm
    e = (cc.a1 + cc.a2 * pr) + ((cc.a3 + cc.a4 * pr) + (cc.a5 + cc.a6 * pr) * x) * x
    e = cc.eta_is_min if e < cc.eta_is_min else (cc.eta_is_max if e > cc.eta_is_max else e)
    v = (cc.b1 + cc.b2 * pr) + ((cc.b3 + cc.b4 * pr) + (cc.b5 + cc.b6 * pr) * x) * x
    v = cc.eta_vol_min if v < cc.eta_vol_min else (cc.eta_vol_max if v > cc.eta_vol_max else v)
    return e, v


@njit
def _power(mass_flow, dh_isentropic, eta_is):
    """Compressor power, Eq. (22): ``m (h_out,s - h_in) / eta_is``."""
    return mass_flow * dh_isentropic / eta_is


def compressor_efficiencies(pressure_ratio: float, speed_rpm: float, comp: CompressorParameters = _DEFAULT_COMP):
    """(eta_is, eta_vol) from Eqs. (23)-(24), speed in rpm (used as krpm).

    Below ``speed_min_rpm`` the compressor is taken to cycle on/off and runs
    at the minimum speed, so the efficiencies are evaluated there.  This is
    the function the solver uses.
    """
    return _efficiencies(cached_constants(comp), float(pressure_ratio), float(speed_rpm))


# --------------------------------------------------------------------------- #
# Solver
# --------------------------------------------------------------------------- #
@njit(inline="always")
def _compressor(circuit, te, tc, q_cond, q_evap, n):
    """Compressor at fixed saturation temperatures, Eqs. (21)-(24).

    Exactly one of ``q_cond`` / ``q_evap`` (W) is finite (the other NaN);
    the speed ``n`` (rpm) is a warm start for the efficiency/speed fixed
    point.  Inlined into the solver loops that call it at every iteration
    (the record of constants is then not copied per call).

    Returns
    -------
    CompressorPoint
    """
    hpc = circuit.heat_pump
    cc = circuit.compressor
    p_e, p_c, h_suc, h_liq, rho, dh = raw_properties(circuit.table, circuit.exact, hpc.superheat_kelvin,
                                                     hpc.subcool_kelvin, te, tc)
    pr = p_c / p_e
    given_cond = not math.isnan(q_cond)
    dq = h_suc - h_liq
    m = 0.0 if given_cond else q_evap / dq  # the evaporator's heat sets the flow; the condenser's: below
    e = 0.0
    v = 0.0
    k = cc.rpm_per_volume_flow / rho  # shaft speed, Eq. (21): N = 60 m / (rho eta_vol V_disp) = k m / eta_vol
    kq = k * q_cond
    for _ in range(8):
        e, v = _efficiencies(cc, pr, n)
        if given_cond:
            # the condenser's heat sets the flow, m = q_cond / (dq + dh / e) = q_cond e / (dq e + dh), and with
            # it N: one division on the iteration's path instead of three (each waits on the one before)
            n_new = kq * e / (v * (dq * e + dh))
        else:
            n_new = k * m / v
        if -0.5 < n_new - n < 0.5:
            n = n_new
            break
        n = n_new
    if given_cond:
        m = q_cond * e / (dq * e + dh)
    return CompressorPoint(p_evap_pa=p_e, p_cond_pa=p_c, mass_flow_kilograms_per_second=m, speed_rpm=n, eta_is=e,
                           eta_vol=v, pwr_compressor_watts=_power(m, dh, e), q_evap_watts=m * dq)


@njit
def _no_compressor_point():
    """A placeholder :class:`CompressorPoint` (zeros) before the first solver iteration."""
    return CompressorPoint(p_evap_pa=0.0, p_cond_pa=0.0, mass_flow_kilograms_per_second=0.0, speed_rpm=0.0,
                           eta_is=0.0, eta_vol=0.0, pwr_compressor_watts=0.0, q_evap_watts=0.0)


@njit
def _source_heat(prob, t):
    """(q_air, q_motor) the parallel evaporators of :class:`HeatingProblem` ``prob`` give at saturation
    temperature ``t`` (Eq. 26; a branch colder than the refrigerant gives nothing, the motor branch is capped)."""
    k_air = prob.conductance_air_source_watts_per_kelvin
    k_mot = prob.conductance_motor_source_watts_per_kelvin
    qa = k_air * (prob.temp_amb_celsius - t) if k_air > 0.0 else 0.0
    if qa < 0.0:
        qa = 0.0
    qm = k_mot * (prob.temp_motor_coolant_celsius - t) if k_mot > 0.0 else 0.0
    if qm < 0.0:
        qm = 0.0
    if qm > prob.q_motor_max_watts:
        qm = prob.q_motor_max_watts
    return qa, qm


@njit(reference_counts=False, inline="always")
def _source_temperature(prob, q_need):
    """Saturation temperature at which the evaporator side of ``prob`` supplies ``q_need``.

    The supply (:func:`_source_heat`) is continuous, piecewise linear and
    non-increasing in the saturation temperature; it is inverted segment by
    segment.  Returns ``+inf`` if ``q_need <= 0``.
    """
    if q_need <= 0.0:
        return math.inf
    t_amb = prob.temp_amb_celsius
    k_air = prob.conductance_air_source_watts_per_kelvin
    t_mot = prob.temp_motor_coolant_celsius
    k_mot = prob.conductance_motor_source_watts_per_kelvin
    q_whr = prob.q_motor_max_watts
    # break points of the piecewise-linear supply (at most three), sorted descending
    p0 = p1 = p2 = -math.inf
    npts = 0
    if k_air > 0.0:
        p0 = t_amb
        npts = 1
    if k_mot > 0.0 and q_whr > 0.0:
        if npts == 0:
            p0 = t_mot
        else:
            p1 = t_mot
        npts += 1
        if q_whr < math.inf:
            if npts == 1:
                p1 = t_mot - q_whr / k_mot
            else:
                p2 = t_mot - q_whr / k_mot
            npts += 1
        elif k_air <= 0.0:
            return t_mot - q_need / k_mot
    if npts == 0:
        return -math.inf
    if p1 > p0:
        p0, p1 = p1, p0
    if p2 > p1:
        p1, p2 = p2, p1
        if p1 > p0:
            p0, p1 = p1, p0
    t_hi = p0
    q_hi = 0.0
    for k in range(1, npts):
        t_lo = p1 if k == 1 else p2
        qa, qm = _source_heat(prob, t_lo)
        q_lo = qa + qm
        if q_lo >= q_need:
            if q_lo == q_hi:
                return t_lo
            return t_hi + (q_need - q_hi) * (t_lo - t_hi) / (q_lo - q_hi)
        t_hi, q_hi = t_lo, q_lo
    # Below the lowest break point the motor branch is at its cap (or absent)
    # and only the air branch still grows.
    if k_air <= 0.0:
        return -math.inf
    return t_hi - (q_need - q_hi) / k_air


@njit(reference_counts=False)
def _heating_core(q, prob, circuit):
    """Steady heating cycle for supply heat ``q`` (W) of :class:`HeatingProblem` ``prob``.

    The warm start of ``prob`` (compressor power and speed of a nearby
    solution), if finite, starts the iterations.

    Returns
    -------
    CycleSolution
    """
    hpc = circuit.heat_pump
    cc = circuit.compressor
    # Eq. (25) through the exchanger mass: T_cond = T_hx(end of step) + q / UA_film, never below the mass
    rise = prob.temp_condenser_base_kelvin + q * prob.resistance_condenser_kelvin_per_watt
    rise_cap = prob.temp_condenser_base_capped_kelvin + q * prob.resistance_condenser_capped_kelvin_per_watt
    tc = (prob.temp_air_in_celsius + (rise if rise > rise_cap else rise_cap)
          + q / hpc.ua_cabin_refrigerant_film_watts_per_kelvin)
    feasible = tc <= hpc.temp_cond_max_celsius
    if not feasible:
        tc = hpc.temp_cond_max_celsius
    if tc < hpc.temp_cond_min_celsius:
        tc = hpc.temp_cond_min_celsius
    t_max = tc - hpc.temp_lift_min_kelvin
    if hpc.temp_evap_max_celsius < t_max:
        t_max = hpc.temp_evap_max_celsius
    t_min = hpc.temp_evap_min_celsius
    # first guess: compressor work ~ 1/3.5 of the heat, or the warm-start work
    w0 = prob.pwr_compressor_start_watts
    w_guess = q / 3.5 if math.isnan(w0) else w0
    te = _source_temperature(prob, q - w_guess)
    te = t_min if te < t_min else (t_max if te > t_max else te)
    n = 3000.0 if math.isnan(prob.speed_start_rpm) else prob.speed_start_rpm
    floor_short = False
    first = True
    point = _no_compressor_point()
    for _ in range(40):
        point = _compressor(circuit, te, tc, q, math.nan, n)
        n = point.speed_rpm
        if first:
            # minimum pressure ratio caps the evaporating pressure, the maximum one floors it (each saturation
            # temperature looked up only where it may bind)
            p_pr = point.p_cond_pa / cc.pressure_ratio_min
            if not saturation_temperature_at_least(circuit.table, circuit.exact, p_pr, t_max):
                t_pr = saturation_temperature(circuit.table, circuit.exact, p_pr)
                if t_pr < t_max:
                    t_max = t_pr
            p_pr = point.p_cond_pa / cc.pressure_ratio_max
            if not saturation_temperature_at_most(circuit.table, circuit.exact, p_pr, t_min):
                t_pr = saturation_temperature(circuit.table, circuit.exact, p_pr)
                if t_pr > t_min:
                    t_min = t_pr
            first = False
        te_new = _source_temperature(prob, point.q_evap_watts)
        floor_short = te_new < t_min
        te_new = t_min if te_new < t_min else (t_max if te_new > t_max else te_new)
        if -2e-3 < te_new - te < 2e-3:
            break
        te = te_new
    t_dis = discharge_temperature(circuit.table, circuit.exact, hpc.superheat_kelvin, hpc.subcool_kelvin, te, tc,
                                  point.eta_is)
    if floor_short or n > prob.speed_max_rpm or t_dis > cc.temp_discharge_max_celsius:
        feasible = False
    return CycleSolution(temp_evap_celsius=te, temp_cond_celsius=tc, compressor=point, q_evap_cabin_watts=0.0,
                         q_evap_battery_watts=0.0, feasible=feasible, temp_discharge_celsius=t_dis)


@njit(reference_counts=False)
def _cooling_core(s, prob, circuit):
    """Steady cooling cycle of :class:`CoolingProblem` ``prob`` with both duties scaled by ``s``.

    Warm start as in :func:`_heating_core`.

    Returns
    -------
    CycleSolution
    """
    hpc = circuit.heat_pump
    cc = circuit.compressor
    qc = s * prob.q_cabin_watts
    qb = s * prob.q_chiller_watts
    te = math.inf
    if qc > 0.0:
        # Eq. (26) through the exchanger mass: T_evap = T_hx(end of step) - q / UA_film, never above the mass
        te = (prob.temp_cabin_air_in_celsius + prob.temp_evaporator_base_kelvin
              - qc * (prob.resistance_evaporator_kelvin_per_watt + 1.0 / hpc.ua_cabin_refrigerant_film_watts_per_kelvin))
    if qb > 0.0:
        t_b = prob.temp_battery_coolant_celsius - qb / (prob.effectiveness_chiller
                                                        * prob.capacity_rate_coolant_watts_per_kelvin)  # Eq. (26)
        if t_b < te:
            te = t_b
    feasible = True
    if te < hpc.temp_evap_min_celsius:
        te = hpc.temp_evap_min_celsius
        feasible = False
    if te > hpc.temp_evap_max_celsius:
        te = hpc.temp_evap_max_celsius             # evaporating-pressure regulation
    q_e = qc + qb
    tc_min = te + hpc.temp_lift_min_kelvin
    if tc_min < hpc.temp_cond_min_celsius:
        tc_min = hpc.temp_cond_min_celsius
    tc_max = hpc.temp_cond_max_celsius
    t_amb = prob.temp_amb_celsius
    k_out = prob.conductance_outdoor_watts_per_kelvin
    # first guess: compressor work ~ 1/4 of the evaporator duty, or the warm-start work
    w0 = prob.pwr_compressor_start_watts
    tc = t_amb + (q_e * 1.25 if math.isnan(w0) else q_e + w0) / k_out
    n = 3000.0 if math.isnan(prob.speed_start_rpm) else prob.speed_start_rpm
    first = True
    over = False
    point = _no_compressor_point()
    for _ in range(40):
        tc = tc_min if tc < tc_min else (tc_max if tc > tc_max else tc)
        point = _compressor(circuit, te, tc, math.nan, q_e, n)
        n = point.speed_rpm
        if first:
            # minimum pressure ratio keeps the condensing pressure up (looked up only where it may bind)
            first = False
            p_pr = point.p_evap_pa * cc.pressure_ratio_max
            if not saturation_temperature_at_least(circuit.table, circuit.exact, p_pr, tc_max):
                t_pr = saturation_temperature(circuit.table, circuit.exact, p_pr)
                if t_pr < tc_max:
                    tc_max = t_pr
            p_pr = point.p_evap_pa * cc.pressure_ratio_min
            if not saturation_temperature_at_most(circuit.table, circuit.exact, p_pr, tc_min):
                t_pr = saturation_temperature(circuit.table, circuit.exact, p_pr)
                if t_pr > tc_min:
                    tc_min = t_pr
                    if tc < tc_min:
                        continue
        tc_new = t_amb + (q_e + point.pwr_compressor_watts) / k_out    # Eq. (25), outdoor condenser
        over = tc_new > tc_max
        tc_new = tc_min if tc_new < tc_min else (tc_max if tc_new > tc_max else tc_new)
        if -2e-3 < tc_new - tc < 2e-3:
            break
        tc = tc_new
    t_dis = discharge_temperature(circuit.table, circuit.exact, hpc.superheat_kelvin, hpc.subcool_kelvin, te, tc,
                                  point.eta_is)
    if over or n > prob.speed_max_rpm or t_dis > cc.temp_discharge_max_celsius:
        feasible = False
    return CycleSolution(temp_evap_celsius=te, temp_cond_celsius=tc, compressor=point, q_evap_cabin_watts=qc,
                         q_evap_battery_watts=qb, feasible=feasible, temp_discharge_celsius=t_dis)


def _cycle(duty, prob, circuit):
    """Steady cycle of ``prob`` at ``duty``: :func:`_heating_core` for a :class:`HeatingProblem` (duty = heat, W),
    :func:`_cooling_core` for a :class:`CoolingProblem` (duty = load scale factor)."""
    core = _heating_core if isinstance(prob, HeatingProblem) else _cooling_core
    return core(duty, prob, circuit)


@compiled_overload(_cycle)
def _cycle_compiled(duty, prob, circuit):
    """:func:`_cycle` in compiled code, the solver chosen by the type of ``prob`` at compile time."""
    if prob.instance_class is HeatingProblem:
        return lambda duty, prob, circuit: _heating_core(duty, prob, circuit)
    if prob.instance_class is CoolingProblem:
        return lambda duty, prob, circuit: _cooling_core(duty, prob, circuit)
    return None


@njit(reference_counts=False)
def _reduce(q_req, prob, circuit, sol_req, q0):
    """Largest feasible duty below ``q_req``.

    Parameters
    ----------
    q_req : float
        Requested duty (:func:`_cycle`).
    prob : HeatingProblem or CoolingProblem
    circuit : HeatPumpCircuit
    sol_req : CycleSolution
        Solution at ``q_req`` (already computed by the caller).
    q0 : float
        Estimate of the limited duty (e.g. from the previous time step),
        tried first when it lies inside ``(0, q_req)``; NaN if none.

    Returns
    -------
    CycleSolution
        The feasible solution at the lower bracket end.

    Notes
    -----
    Safeguarded secant search on the speed excess ``N - N_max`` (aimed
    1 rpm below the maximum so the accepted point is feasible): the secant
    through the last two trials is taken when it falls inside the bracket,
    otherwise regula falsi (Illinois) while the speed is the active limit,
    bisection otherwise (after a probe 0.2 % beside a warm start).  A trial is accepted when feasible and within
    2 rpm of the maximum speed.
    """
    n_max = prob.speed_max_rpm
    n_aim = n_max - 1.0
    lo, hi = 0.0, q_req
    f_lo = -n_max
    f_hi = sol_req.compressor.speed_rpm - n_max
    sol_lo = sol_req
    have_lo = False
    side = 0
    q_prev = math.nan
    f_prev = math.nan
    q_try = q0 if (not math.isnan(q0) and 0.0 < q0 < q_req) else math.nan
    warm = not math.isnan(q_try)
    for it in range(40):
        if math.isnan(q_try):
            if f_hi > 0.0 and f_lo < 0.0:
                q_try = lo + (hi - lo) * (-f_lo) / (f_hi - f_lo)
                q_try = min(max(q_try, lo + 1e-3 * (hi - lo)), hi - 1e-3 * (hi - lo))
            else:
                q_try = 0.5 * (lo + hi)
        sol = _cycle(q_try, prob, circuit)
        n_try = sol.compressor.speed_rpm
        f = n_try - n_max
        if sol.feasible:
            lo, f_lo, sol_lo, have_lo = q_try, f, sol, True
            if side == -1:
                f_hi *= 0.5
            side = -1
            if f > -2.0:
                break
        else:
            hi = q_try
            f_hi = f if f > 0.0 else 0.0
            if side == 1:
                f_lo *= 0.5
            side = 1
        if hi - lo <= 1e-4 * q_req:
            break
        q_cur, f_cur = q_try, n_try - n_aim
        q_try = math.nan
        if f_hi > 0.0 and not math.isnan(q_prev) and f_cur != f_prev:
            q_sec = q_cur - f_cur * (q_cur - q_prev) / (f_cur - f_prev)
            if lo < q_sec < hi:
                q_try = q_sec
        if it == 0 and warm and math.isnan(q_try):
            # a limit other than the speed (envelope): bracket the warm start tightly before bisecting
            q_probe = q_cur * (1.002 if sol.feasible else 0.998)
            if lo < q_probe < hi:
                q_try = q_probe
        q_prev, f_prev = q_cur, f_cur
    if not have_lo:
        sol_lo = _cycle(max(lo, 1e-6 * q_req), prob, circuit)
    return sol_lo


@njit
def _limited_off():
    """The off state, flagged limited: the operating envelope leaves no feasible cycle."""
    hs = off_state()
    return _controlled(hs, True, 0.0, 0.0, 0.0, 0.0, True, hs.time_in_state_seconds, 0.0, 0.0)


@njit
def _speed_max_rpm(cc, speed_limit_rpm):
    """Highest compressor speed of a step: the compressor's maximum or ``speed_limit_rpm`` (speed ramp)."""
    return speed_limit_rpm if speed_limit_rpm < cc.speed_max_rpm else cc.speed_max_rpm


@njit
def _warm(guess):
    """(compressor power W, speed rpm) of ``guess`` as a warm start, or (NaN, NaN)."""
    if not guess.speed_rpm > 0.0 or not guess.pwr_compressor_watts > 0.0:
        return math.nan, math.nan
    return guess.pwr_compressor_watts, guess.speed_rpm


@njit(reference_counts=False, inline="always")
def heating_state(request, guess, speed_limit_rpm, circuit):
    """Compiled heating step (no argument validation): see :func:`heating_step`.

    Parameters
    ----------
    request : HeatingRequest
    guess : HeatPumpState
        The previous step's state, or :func:`off_state` (warm start).
    speed_limit_rpm : float
        The speed the compressor may reach in this step (its speed ramp).
    circuit : HeatPumpCircuit

    Returns
    -------
    HeatPumpState
    """
    q_supply = request.q_supply_watts
    if q_supply == 0.0:
        return off_state()
    hpc = circuit.heat_pump
    source = request.source
    mass_flow_air = request.mass_flow_air_kilograms_per_second
    c_air = mass_flow_air * hpc.specific_heat_air_joules_per_kilogram_kelvin
    k_air = 0.0
    k_mot = 0.0
    t_mot = 0.0
    q_cap = 0.0
    m_cool = 0.0
    m_out = 0.0
    if source != SOURCE_MOTOR:
        m_out = request.mass_flow_outdoor_air_kilograms_per_second
        c_o = m_out * hpc.specific_heat_air_joules_per_kilogram_kelvin
        k_air = effectiveness(hpc.ua_outdoor_hx_watts_per_kelvin * request.factor_outdoor_conductance, c_o) * c_o
    if source != SOURCE_AIR:
        t_mot = request.temp_motor_coolant_celsius
        m_cool = request.mass_flow_motor_coolant_kilograms_per_second
        c_m = m_cool * hpc.specific_heat_coolant_joules_per_kilogram_kelvin
        k_mot = effectiveness(hpc.ua_motor_hx_watts_per_kelvin, c_m) * c_m
        q_cap = request.q_whr_watts if source == SOURCE_DUAL else math.inf
    w0, n0 = _warm(guess)
    c_hx = hpc.capacitance_cabin_exchanger_joules_per_kelvin
    g = request.conductance_exchanger_air_watts_per_kelvin
    if math.isnan(g):
        g = air_side_conductance(hpc.ua_cabin_condenser_watts_per_kelvin,
                                 hpc.ua_cabin_refrigerant_film_watts_per_kelvin, c_air)
    e_hx = request.energy_exchanger_joules
    dt = request.dt_s
    b, r = _exchanger_line(e_hx, g, c_hx, dt)
    b_cap, r_cap = -math.inf, 0.0
    cap = request.q_air_max_watts
    if not math.isinf(dt) and not math.isinf(cap):
        cap = cap if cap > 0.0 else 0.0
        b_cap, r_cap = (e_hx - cap * dt) / c_hx, dt / c_hx
    prob = HeatingProblem(
        temp_air_in_celsius=request.temp_air_in_celsius, capacity_rate_air_watts_per_kelvin=c_air,
        temp_condenser_base_kelvin=b, resistance_condenser_kelvin_per_watt=r,
        temp_condenser_base_capped_kelvin=b_cap, resistance_condenser_capped_kelvin_per_watt=r_cap,
        temp_amb_celsius=request.temp_amb_celsius, conductance_air_source_watts_per_kelvin=k_air,
        temp_motor_coolant_celsius=t_mot, conductance_motor_source_watts_per_kelvin=k_mot, q_motor_max_watts=q_cap,
        pwr_compressor_start_watts=w0, speed_start_rpm=n0,
        speed_max_rpm=_speed_max_rpm(circuit.compressor, speed_limit_rpm))
    qa_floor, qm_floor = _source_heat(prob, hpc.temp_evap_min_celsius)
    if not qa_floor + qm_floor > 0.0:
        return _limited_off()  # every source branch is colder than the lowest evaporating temperature
    sol = _heating_core(q_supply, prob, circuit)
    limited = False
    if not sol.feasible:
        limited = True
        q0 = guess.q_cond_watts if not math.isnan(w0) else math.nan
        sol = _reduce(q_supply, prob, circuit, sol, q0)
        if not sol.feasible:
            return _limited_off()
    pt = sol.compressor
    qe = pt.q_evap_watts
    w = pt.pwr_compressor_watts
    q_del = qe + w
    if source == SOURCE_AIR:
        qa, qm = qe, 0.0
    elif source == SOURCE_MOTOR:
        qa, qm = 0.0, qe
    else:
        qa, qm = _source_heat(prob, sol.temp_evap_celsius)
        tot = qa + qm
        if tot > 0.0:
            qa, qm = qe * qa / tot, qe * qm / tot
        else:
            qa, qm = qe, 0.0
    if qa <= 0.0:
        m_out = 0.0  # the outdoor branch is colder than the refrigerant: closed, its fan off
    fans, pumps = fan_and_pump_power_watts(hpc, mass_flow_air, m_out, 0.0, 0.0, m_cool)
    return HeatPumpState(
        temp_evap_celsius=sol.temp_evap_celsius, temp_cond_celsius=sol.temp_cond_celsius, p_evap_pa=pt.p_evap_pa,
        p_cond_pa=pt.p_cond_pa, mass_flow_kilograms_per_second=pt.mass_flow_kilograms_per_second,
        speed_rpm=pt.speed_rpm, eta_is=pt.eta_is, eta_vol=pt.eta_vol, pwr_compressor_watts=w, q_cond_watts=q_del,
        q_evap_air_watts=qa, q_evap_motor_watts=qm, q_evap_battery_watts=0.0, q_evap_cabin_watts=0.0,
        pwr_fans_watts=fans, cop=q_del / w, limited=limited, pwr_pumps_watts=pumps,
        pressure_ratio=pt.p_cond_pa / pt.p_evap_pa, temp_discharge_celsius=sol.temp_discharge_celsius,
        time_in_state_seconds=math.inf, energy_banked_joules=0.0, q_cycling_loss_watts=0.0, cycling=0.0)


@njit(reference_counts=False, inline="always")
def cooling_state(request, guess, speed_limit_rpm, circuit):
    """Compiled cooling step (no argument validation): see :func:`cooling_step`.

    Parameters
    ----------
    request : CoolingRequest
    guess, speed_limit_rpm, circuit
        As in :func:`heating_state`.

    Returns
    -------
    HeatPumpState
    """
    q_cabin = request.q_cabin_watts
    q_chiller = request.q_chiller_watts
    if q_cabin == 0.0 and q_chiller == 0.0:
        return off_state()
    hpc = circuit.heat_pump
    b_cab = 0.0
    r_cab = 0.0
    m_air = 0.0
    if q_cabin > 0.0:
        m_air = request.mass_flow_air_kilograms_per_second
        k_cab_c = m_air * hpc.specific_heat_air_joules_per_kilogram_kelvin
        g = request.conductance_exchanger_air_watts_per_kelvin
        if math.isnan(g):
            g = air_side_conductance(hpc.ua_cabin_evaporator_watts_per_kelvin,
                                     hpc.ua_cabin_refrigerant_film_watts_per_kelvin, k_cab_c)
        b_cab, r_cab = _exchanger_line(request.energy_exchanger_joules, g,
                                       hpc.capacitance_cabin_exchanger_joules_per_kelvin, request.dt_s)
    k_bat_c = 1.0
    eps_bat = 1.0
    m_bat = 0.0
    if q_chiller > 0.0:
        m_bat = request.mass_flow_battery_coolant_kilograms_per_second
        k_bat_c = m_bat * hpc.specific_heat_coolant_joules_per_kilogram_kelvin
        eps_bat = effectiveness(hpc.ua_chiller_watts_per_kelvin, k_bat_c)
    m_out = request.mass_flow_outdoor_air_kilograms_per_second
    c_o = m_out * hpc.specific_heat_air_joules_per_kilogram_kelvin
    w0, n0 = _warm(guess)
    prob = CoolingProblem(
        q_cabin_watts=q_cabin, temp_cabin_air_in_celsius=request.temp_air_in_celsius,
        temp_evaporator_base_kelvin=b_cab, resistance_evaporator_kelvin_per_watt=r_cab,
        q_chiller_watts=q_chiller, temp_battery_coolant_celsius=request.temp_battery_coolant_celsius,
        capacity_rate_coolant_watts_per_kelvin=k_bat_c, effectiveness_chiller=eps_bat,
        temp_amb_celsius=request.temp_amb_celsius,
        conductance_outdoor_watts_per_kelvin=effectiveness(hpc.ua_outdoor_hx_watts_per_kelvin, c_o) * c_o,
        pwr_compressor_start_watts=w0, speed_start_rpm=n0,
        speed_max_rpm=_speed_max_rpm(circuit.compressor, speed_limit_rpm))
    sol = _cooling_core(1.0, prob, circuit)
    limited = False
    if not sol.feasible:
        limited = True
        s0 = math.nan
        if not math.isnan(w0):
            # scale factor that reproduces the guess's delivered evaporator duty
            s0 = (guess.q_evap_cabin_watts + guess.q_evap_battery_watts) / (q_cabin + q_chiller)
        sol = _reduce(1.0, prob, circuit, sol, s0)
        if not sol.feasible:
            return _limited_off()
    pt = sol.compressor
    qc = sol.q_evap_cabin_watts
    qb = sol.q_evap_battery_watts
    w = pt.pwr_compressor_watts
    q_e = qc + qb
    cop = q_e / w if w > 0.0 else 0.0
    fans, pumps = fan_and_pump_power_watts(hpc, m_air, m_out, 0.0, m_bat if qb > 0.0 else 0.0, 0.0)
    return HeatPumpState(
        temp_evap_celsius=sol.temp_evap_celsius, temp_cond_celsius=sol.temp_cond_celsius, p_evap_pa=pt.p_evap_pa,
        p_cond_pa=pt.p_cond_pa, mass_flow_kilograms_per_second=pt.mass_flow_kilograms_per_second,
        speed_rpm=pt.speed_rpm, eta_is=pt.eta_is, eta_vol=pt.eta_vol, pwr_compressor_watts=w, q_cond_watts=q_e + w,
        q_evap_air_watts=0.0, q_evap_motor_watts=0.0, q_evap_battery_watts=qb, q_evap_cabin_watts=qc,
        pwr_fans_watts=fans, cop=cop, limited=limited, pwr_pumps_watts=pumps,
        pressure_ratio=pt.p_cond_pa / pt.p_evap_pa, temp_discharge_celsius=sol.temp_discharge_celsius,
        time_in_state_seconds=math.inf, energy_banked_joules=0.0, q_cycling_loss_watts=0.0, cycling=0.0)


# --------------------------------------------------------------------------- #
# Python API (validated)
# --------------------------------------------------------------------------- #
def _fast_range(name, x, lo, hi, unit=""):
    if lo <= x <= hi:
        return float(x)
    return check_range(name, x, lo, hi, unit)


def _table_arrays(table: CycleTable | None, hp: HeatPumpParameters):
    if table is None:
        table = default_table(hp.superheat_kelvin, hp.subcool_kelvin)
    elif abs(table.superheat_k - hp.superheat_kelvin) > 1e-9 or abs(table.subcool_k - hp.subcool_kelvin) > 1e-9:
        raise ParameterError("table: superheat/subcooling differ from HeatPumpParameters")
    return table.arrays


def _circuit(hp: HeatPumpParameters, comp: CompressorParameters, table: CycleTable | None, exact: bool,
             fluids: FluidParameters | None) -> HeatPumpCircuit:
    return HeatPumpCircuit(heat_pump=cached_constants(hp, fluids), compressor=cached_constants(comp),
                           table=_table_arrays(table, hp), exact=property_path(bool(exact)))


def _guess(guess) -> HeatPumpState:
    """``guess`` as the compiled solver reads it (floats, a bool ``limited``), or the off state."""
    if guess is None:
        return off_state()
    return HeatPumpState(**{name: float(getattr(guess, name)) for name in HeatPumpState._fields if name != "limited"},
                         limited=bool(guess.limited))


def heating_step(
    q_supply_watts: float,
    temp_air_in_celsius: float,
    mass_flow_air_kilograms_per_second: float,
    temp_amb_celsius: float,
    source: str = "air",
    temp_motor_coolant_celsius: float | None = None,
    mass_flow_motor_coolant_kilograms_per_second: float | None = None,
    q_whr_watts: float = 0.0,
    params: HeatPumpParameters = _DEFAULT_HP,
    comp: CompressorParameters = _DEFAULT_COMP,
    table: CycleTable | None = None,
    exact: bool = False,
    guess: HeatPumpState | None = None,
    fluids: FluidParameters | None = None,
) -> HeatPumpState:
    """Winter heating step (Fig. 1C): cabin heat exchanger condenses into supply air.

    Parameters
    ----------
    q_supply_watts : float
        Heat requested for the cabin supply air, W.
    temp_air_in_celsius : float
        Air temperature entering the cabin heat exchanger, degC.
    mass_flow_air_kilograms_per_second : float
        Supply-air mass flow through the cabin heat exchanger (blower), kg/s.
    temp_amb_celsius : float
        Ambient temperature at the outdoor heat exchanger, degC.
    source : {'air', 'motor', 'dual'}
        Evaporator side: outdoor heat exchanger (S0), motor-loop heat
        exchanger only (S1), or both in parallel at one suction pressure
        with the motor branch capped at ``q_whr_watts`` (S2).
    temp_motor_coolant_celsius, mass_flow_motor_coolant_kilograms_per_second : float
        Motor coolant inlet temperature and flow at the WHR heat exchanger
        (required for 'motor' and 'dual').
    q_whr_watts : float
        S2 set point of heat drawn from the motor loop, W (paper: 100-700 W).
    params, comp : parameter sets
    table : CycleTable, optional
        Property table (default :func:`evtms.components.refrigerant.default_table`).
    exact : bool
        Evaluate refrigerant properties with CoolProp at every iteration.
    fluids : FluidParameters, optional
        Air and coolant properties (default :class:`evtms.components.fluids.FluidParameters`).
    guess : HeatPumpState, optional
        A nearby solution, typically the previous time step's state; its
        compressor power and speed start the iterations (warm start).  The
        converged state agrees with the cold-started one to within the
        solver tolerance.  Ignored unless the heat pump was running
        (positive speed and power).

    Returns
    -------
    HeatPumpState

    Notes
    -----
    Condenser, Eq. (25) with the refrigerant at constant condensing
    temperature: ``eps = 1 - exp(-UA/(m_air c_air))``, supply air leaves at
    ``T_in + Q/(m_air c_air)`` so ``T_cond = T_in + (T_out - T_in)/eps``.
    Evaporator side, Eq. (26): ``Q_air = eps_o C_o (T_amb - T_evap)``,
    ``Q_motor = eps_m C_m (T_coolant - T_evap)`` (capped at ``q_whr`` in S2;
    a branch colder than the refrigerant is closed).  With
    ``Q_cond = Q_evap + W_comp`` (Eq. 22) the evaporating temperature is
    the fixed point ``T_evap = Q_src^-1(Q_cond - W(T_evap))``, a strong
    contraction because W varies slowly with T_evap.  If the compressor
    would exceed its maximum speed, or a saturation-temperature limit is
    reached, the delivered heat is reduced until the limit is met and
    ``limited`` is set.
    """
    hp = params
    q = _fast_range("q_supply_watts", q_supply_watts, 0.0, 50000.0, "W")
    t_in = _fast_range("temp_air_in_celsius", temp_air_in_celsius, -50.0, 60.0, "degC")
    t_amb = _fast_range("temp_amb_celsius", temp_amb_celsius, -50.0, 60.0, "degC")
    if source not in SOURCES:
        raise ParameterError(f"source = {source!r} must be one of {', '.join(SOURCES)}")
    if q == 0.0:
        return off_state()
    m_air = _fast_range("mass_flow_air_kilograms_per_second", mass_flow_air_kilograms_per_second, 1e-4, 5.0, "kg/s")
    t_mot = 0.0
    m_cool = 0.0
    q_whr = 0.0
    if source != "air":
        if temp_motor_coolant_celsius is None or mass_flow_motor_coolant_kilograms_per_second is None:
            raise ParameterError(
                f"temp_motor_coolant_celsius and mass_flow_motor_coolant_kilograms_per_second are required for source={source!r}")
        t_mot = _fast_range("temp_motor_coolant_celsius", temp_motor_coolant_celsius, -50.0, 120.0, "degC")
        m_cool = _fast_range("mass_flow_motor_coolant_kilograms_per_second",
                             mass_flow_motor_coolant_kilograms_per_second, 1e-4, 5.0, "kg/s")
        if source == "dual":
            q_whr = _fast_range("q_whr_watts", q_whr_watts, 0.0, 50000.0, "W")
    request = HeatingRequest(
        q_supply_watts=q, temp_air_in_celsius=t_in, mass_flow_air_kilograms_per_second=m_air, temp_amb_celsius=t_amb,
        source=SOURCES.index(source), temp_motor_coolant_celsius=t_mot,
        mass_flow_motor_coolant_kilograms_per_second=m_cool, q_whr_watts=q_whr,
        mass_flow_outdoor_air_kilograms_per_second=hp.mass_flow_outdoor_air_kilograms_per_second)
    return heating_state(request, _guess(guess), comp.speed_max_rpm, _circuit(hp, comp, table, exact, fluids))


def cooling_step(
    q_cabin_watts: float,
    temp_air_in_celsius: float,
    mass_flow_air_kilograms_per_second: float,
    q_chiller_watts: float,
    temp_battery_coolant_celsius: float,
    mass_flow_battery_coolant_kilograms_per_second: float,
    temp_amb_celsius: float,
    params: HeatPumpParameters = _DEFAULT_HP,
    comp: CompressorParameters = _DEFAULT_COMP,
    table: CycleTable | None = None,
    exact: bool = False,
    guess: HeatPumpState | None = None,
    fluids: FluidParameters | None = None,
) -> HeatPumpState:
    """Summer mixed cooling step (Fig. 1B): cabin evaporator + battery chiller.

    Parameters
    ----------
    q_cabin_watts : float
        Sensible heat to remove from the cabin supply air, W.
    temp_air_in_celsius, mass_flow_air_kilograms_per_second : float
        Air entering the cabin evaporator, degC and kg/s.
    q_chiller_watts : float
        Heat to remove from the battery coolant in the chiller, W.
    temp_battery_coolant_celsius, mass_flow_battery_coolant_kilograms_per_second : float
        Battery coolant entering the chiller, degC and kg/s.
    temp_amb_celsius : float
        Ambient air at the outdoor heat exchanger (condenser), degC.
    params, comp, table, exact, fluids
        As in :func:`heating_step`.
    guess : HeatPumpState, optional
        A nearby solution (previous time step); its compressor power and
        speed start the iterations, as in :func:`heating_step`.

    Returns
    -------
    HeatPumpState

    Notes
    -----
    Both evaporators share one suction pressure; each needs
    ``T_evap = T_in - Q/(eps C)`` (Eq. 26) and the common evaporating
    temperature is the lower of the two; the three-way valve throttles the
    flow to the less demanding branch so each receives its own duty.  The
    outdoor condenser gives ``T_cond = T_amb + Q_cond/(eps_o C_o)`` with
    ``Q_cond = Q_evap + W_comp`` (Eqs. 22, 25), solved by fixed-point
    iteration.  If the compressor speed or a saturation-temperature limit
    is reached, both duties are scaled down by the same factor and
    ``limited`` is set.  Latent (dehumidification) load is not modelled.
    """
    hp = params
    q_cab = _fast_range("q_cabin_watts", q_cabin_watts, 0.0, 50000.0, "W")
    q_ch = _fast_range("q_chiller_watts", q_chiller_watts, 0.0, 50000.0, "W")
    t_amb = _fast_range("temp_amb_celsius", temp_amb_celsius, -50.0, 60.0, "degC")
    if q_cab == 0.0 and q_ch == 0.0:
        return off_state()
    t_cab = _fast_range("temp_air_in_celsius", temp_air_in_celsius, -50.0, 80.0, "degC")
    t_bat = _fast_range("temp_battery_coolant_celsius", temp_battery_coolant_celsius, -50.0, 80.0, "degC")
    m_air = 0.0
    if q_cab > 0.0:
        m_air = _fast_range("mass_flow_air_kilograms_per_second", mass_flow_air_kilograms_per_second, 1e-4, 5.0, "kg/s")
    m_bat = 0.0
    if q_ch > 0.0:
        m_bat = _fast_range("mass_flow_battery_coolant_kilograms_per_second",
                            mass_flow_battery_coolant_kilograms_per_second, 1e-4, 5.0, "kg/s")
    request = CoolingRequest(
        q_cabin_watts=q_cab, temp_air_in_celsius=t_cab, mass_flow_air_kilograms_per_second=m_air, q_chiller_watts=q_ch,
        temp_battery_coolant_celsius=t_bat, mass_flow_battery_coolant_kilograms_per_second=m_bat,
        temp_amb_celsius=t_amb, mass_flow_outdoor_air_kilograms_per_second=hp.mass_flow_outdoor_air_kilograms_per_second)
    return cooling_state(request, _guess(guess), comp.speed_max_rpm, _circuit(hp, comp, table, exact, fluids))


def solve_steady(mode: str, **conditions) -> HeatPumpState:
    """Steady state for ``mode`` = ``'heating'`` or ``'cooling'``.

    Keyword arguments are those of :func:`heating_step` or
    :func:`cooling_step`; this is the interface used by tests and
    :mod:`evtms.studies.validation`.
    """
    if mode == "heating":
        return heating_step(**conditions)
    if mode == "cooling":
        return cooling_step(**conditions)
    raise ParameterError(f"mode = {mode!r} must be 'heating' or 'cooling'")


class ThermalRequest(NamedTuple):
    """Inputs of :func:`thermal_system_step`: what cabin, pack and motor loop ask of the heat pump in one step."""

    mode: int  # cabin climate mode (evtms.components.control.MODE_*)
    q_cabin_request_watts: float  # heat for the cabin supply air: > 0 heating, < 0 cooling
    temp_cabin_celsius: float  # air entering the cabin-side exchanger
    mass_flow_supply_air_kilograms_per_second: float
    q_chiller_request_watts: float  # heat the chiller should take from the pack's coolant loop
    temp_battery_coolant_return_celsius: float  # coolant entering the chiller
    mass_flow_battery_coolant_kilograms_per_second: float
    pwr_ptc_watts: float  # battery coolant PTC heat into the pack's loop
    temp_amb_celsius: float
    source: int  # evaporator side while heating: SOURCE_AIR, SOURCE_MOTOR or SOURCE_DUAL
    temp_motor_coolant_whr_celsius: float  # motor coolant entering the WHR heat exchanger
    mass_flow_motor_coolant_kilograms_per_second: float
    q_whr_set_watts: float  # S2 set point of the heat drawn from the motor loop
    mass_flow_outdoor_air_kilograms_per_second: float  # fan and ram air through the outdoor heat exchanger
    energy_cabin_exchanger_joules: float  # heat stored in the cabin-side exchanger mass, C (T_hx - T_cabin)
    q_supply_air_max_watts: float  # most heat the supply air may carry (supply-temperature limit; inf: none)
    factor_outdoor_conductance: float = 1.0  # outdoor exchanger's UA over its clean value (frost, humid air)
    #: the air side of the cabin-side core the mode uses (condenser heating, evaporator cooling) at the supply flow,
    #: W/K (air_side_conductance), if the caller has it; NaN: the solvers compute it
    conductance_exchanger_air_watts_per_kelvin: float = math.nan


class ThermalSystemStep(NamedTuple):
    """Result of :func:`thermal_system_step`."""

    state: HeatPumpState  # the refrigerant cycle of the step (off state when it does not run) and its cycling state
    q_cabin_watts: float  # heat into the cabin side: heat pump into the exchanger plus backup heater (negative = cooling)
    q_battery_loop_watts: float  # heat into the pack's coolant loop: PTC minus chiller duty
    pwr_backup_heater_watts: float
    uses_outdoor_exchanger: bool
    capacity_limited: bool  # the demand (cabin, chiller) is not met by the heat pump, its banked heat and the backup heater
    q_cabin_credited_watts: float  # q_cabin_watts plus the banked heat of on/off cycling that covers this step


@njit(reference_counts=False, inline="always")
def thermal_system_step(request, previous, dt_s, circuit, pwr_backup_heater_rated_watts):
    """The heat pump, the chiller and the cabin backup heater for one step (Eqs. 21-26).

    Cooling (cabin or chiller) runs :func:`cooling_state`, heating
    :func:`heating_state` with the WHR source, both through the cabin
    exchanger mass.  The compressor starts at its minimum speed and rises
    at most ``speed_ramp_rpm_per_second``; it is either off or at or above
    ``speed_min_rpm``:

    * a duty that needs at least the minimum speed runs continuously;
    * a smaller duty is met on average by on/off cycling at the minimum
      speed: the heat delivered beyond the request is banked
      (``energy_banked_joules``; it is in the exchanger mass and the cabin)
      and the compressor stops, after at least ``time_on_min_seconds``,
      once the bank covers ``time_off_min_seconds`` of the request; it
      restarts when the bank is used up, after at least
      ``time_off_min_seconds`` off.  The cabin's blend door hands the
      supply air only the request (``q_supply_air_max_watts``), so the
      banked heat stays in the exchanger mass until the cabin asks for it;
      a heating or cooling mode held without demand (request 0) stops the
      compressor and keeps its bank; the cabin's bank never exceeds the heat
      (cold) the exchanger mass holds, so the compressor restarts once the
      mass is spent.  Starts are therefore at most
      ``3600 / time_off_min_seconds`` per hour.  While cycling the delivered
      heat carries the part-load factor ``PLF = 1 - C_D (1 - PLR)``
      (AHRI 210/240) with ``PLR`` the request over the minimum-speed duty;
      the difference is ``q_cycling_loss_watts``;
    * outside the operating envelope (suction pressure, pressure ratio,
      discharge temperature, every source branch alike) the heat pump
      delivers the largest feasible duty, or stays off.

    The backup heater (COP 1, up to its rating) covers whatever heating
    demand the heat pump and the banked heat leave (speed, envelope,
    start-up ramp, minimum off time, a chiller-only cycle in heating mode);
    ``capacity_limited`` flags any demand still unmet.  The optional
    ``temp_amb_heat_pump_min_celsius`` lock-out closes the outdoor branch
    below it (off by default).  A heating request above what the supply air
    may carry (``q_supply_air_max_watts``, the supply-temperature limit) is
    cut to it.

    Parameters
    ----------
    request : ThermalRequest
    previous : HeatPumpState
        The previous step's state (speed ramp, warm start, cycling state).
    dt_s : float
        Time step, s.
    circuit : HeatPumpCircuit
    pwr_backup_heater_rated_watts : float
        Rating of the cabin backup heater, W.

    Returns
    -------
    ThermalSystemStep
    """
    comp = circuit.compressor
    hpc = circuit.heat_pump
    mode = request.mode
    q_request = request.q_cabin_request_watts
    if q_request > request.q_supply_air_max_watts:
        # the supply air cannot carry more (supply-temperature limit): heat beyond it would only heat the core
        q_request = request.q_supply_air_max_watts if request.q_supply_air_max_watts > 0.0 else 0.0
    pwr_ptc = request.pwr_ptc_watts
    n_min = comp.speed_min_krpm * 1e3
    was_on = previous.speed_rpm > 0.0
    t_state = previous.time_in_state_seconds + dt_s
    bank = previous.energy_banked_joules
    n_start = previous.speed_rpm if previous.speed_rpm > n_min else n_min
    n_limit = n_start + comp.speed_ramp_rpm_per_second * dt_s
    cooling = mode == MODE_COOLING or request.q_chiller_request_watts > 0.0
    heating = mode == MODE_HEATING and q_request > 0.0
    outdoor = False
    source = request.source
    resistive = False  # a heating step of a car without heat-pump heating
    demand = 0.0
    full = off_state()
    at_min = off_state()
    k = 1.0
    q_cool = 0.0
    m_air = request.mass_flow_supply_air_kilograms_per_second
    if cooling:
        q_cool = -q_request if mode == MODE_COOLING else 0.0
        q_cool = q_cool if q_cool > 0.0 else 0.0
        m_air = m_air if m_air > 0.0 else 1e-3
        m_coolant = request.mass_flow_battery_coolant_kilograms_per_second
        m_coolant = m_coolant if m_coolant > 0.0 else 1e-3
        creq = CoolingRequest(
            q_cabin_watts=q_cool, temp_air_in_celsius=request.temp_cabin_celsius,
            mass_flow_air_kilograms_per_second=m_air, q_chiller_watts=request.q_chiller_request_watts,
            temp_battery_coolant_celsius=request.temp_battery_coolant_return_celsius,
            mass_flow_battery_coolant_kilograms_per_second=m_coolant,
            temp_amb_celsius=request.temp_amb_celsius,
            mass_flow_outdoor_air_kilograms_per_second=request.mass_flow_outdoor_air_kilograms_per_second,
            energy_exchanger_joules=request.energy_cabin_exchanger_joules, dt_s=dt_s,
            conductance_exchanger_air_watts_per_kelvin=request.conductance_exchanger_air_watts_per_kelvin)
        demand = q_cool + request.q_chiller_request_watts
        # the duty asked for, then, below the minimum speed, 1.5 x the minimum speed's share of it (cycling):
        # one call of the solver, so that the compiled step, into which it is inlined, holds it once
        speed_cap = n_limit
        for attempt in range(2):
            state = cooling_state(creq, previous, speed_cap, circuit)
            if attempt == 1:
                at_min = state
                break
            full = state
            if not (full.speed_rpm > 0.0 and full.speed_rpm < n_min):
                break
            k = 1.5 * n_min / full.speed_rpm
            creq = CoolingRequest(
                q_cabin_watts=q_cool * k, temp_air_in_celsius=creq.temp_air_in_celsius,
                mass_flow_air_kilograms_per_second=m_air, q_chiller_watts=request.q_chiller_request_watts * k,
                temp_battery_coolant_celsius=creq.temp_battery_coolant_celsius,
                mass_flow_battery_coolant_kilograms_per_second=m_coolant, temp_amb_celsius=creq.temp_amb_celsius,
                mass_flow_outdoor_air_kilograms_per_second=creq.mass_flow_outdoor_air_kilograms_per_second,
                energy_exchanger_joules=creq.energy_exchanger_joules, dt_s=dt_s,
                conductance_exchanger_air_watts_per_kelvin=creq.conductance_exchanger_air_watts_per_kelvin)
            speed_cap = n_min + 3.0
    elif heating:
        m_air = m_air if m_air > 0.0 else 1e-3
        if request.temp_amb_celsius < hpc.temp_amb_heat_pump_min_celsius:
            if source == SOURCE_DUAL:
                source = SOURCE_MOTOR  # optional lock-out: the outdoor branch closes
            elif source == SOURCE_AIR:
                source = -1
        if hpc.heating_by_heat_pump == 0.0:
            source = -1  # resistive heating only: the compressor does not heat
            resistive = True
        demand = q_request
        if source >= 0:
            hreq = HeatingRequest(
                q_supply_watts=q_request, temp_air_in_celsius=request.temp_cabin_celsius,
                mass_flow_air_kilograms_per_second=m_air, temp_amb_celsius=request.temp_amb_celsius,
                source=source, temp_motor_coolant_celsius=request.temp_motor_coolant_whr_celsius,
                mass_flow_motor_coolant_kilograms_per_second=request.mass_flow_motor_coolant_kilograms_per_second,
                q_whr_watts=request.q_whr_set_watts,
                mass_flow_outdoor_air_kilograms_per_second=request.mass_flow_outdoor_air_kilograms_per_second,
                energy_exchanger_joules=request.energy_cabin_exchanger_joules, dt_s=dt_s,
                q_air_max_watts=request.q_supply_air_max_watts,
                factor_outdoor_conductance=request.factor_outdoor_conductance,
                conductance_exchanger_air_watts_per_kelvin=request.conductance_exchanger_air_watts_per_kelvin)
            speed_cap = n_limit
            for attempt in range(2):  # as for cooling: the duty, then 1.5 x the minimum speed's (one call site)
                state = heating_state(hreq, previous, speed_cap, circuit)
                if attempt == 1:
                    at_min = state
                    break
                full = state
                if not (full.speed_rpm > 0.0 and full.speed_rpm < n_min):
                    break
                k = 1.5 * n_min / full.speed_rpm
                hreq = HeatingRequest(
                    q_supply_watts=q_request * k, temp_air_in_celsius=hreq.temp_air_in_celsius,
                    mass_flow_air_kilograms_per_second=m_air, temp_amb_celsius=hreq.temp_amb_celsius,
                    source=source, temp_motor_coolant_celsius=hreq.temp_motor_coolant_celsius,
                    mass_flow_motor_coolant_kilograms_per_second=hreq.mass_flow_motor_coolant_kilograms_per_second,
                    q_whr_watts=hreq.q_whr_watts,
                    mass_flow_outdoor_air_kilograms_per_second=hreq.mass_flow_outdoor_air_kilograms_per_second,
                    energy_exchanger_joules=hreq.energy_exchanger_joules, dt_s=dt_s,
                    q_air_max_watts=hreq.q_air_max_watts, factor_outdoor_conductance=hreq.factor_outdoor_conductance,
                    conductance_exchanger_air_watts_per_kelvin=hreq.conductance_exchanger_air_watts_per_kelvin)
                speed_cap = n_min + 3.0
    # which cycle can run: continuous at >= minimum speed, cycling at the minimum speed, or none (envelope)
    continuous = full.speed_rpm >= n_min
    cycling = (not continuous) and at_min.speed_rpm >= n_min
    runnable = demand > 0.0 and (continuous or cycling)
    run = full if continuous else at_min
    on = runnable
    if cycling and was_on and t_state >= comp.time_on_min_seconds and bank >= demand * comp.time_off_min_seconds:
        on = False  # enough banked to ride through the minimum off time
    if cycling and not was_on and bank > 0.0:
        on = False  # the banked heat still covers the request
    if not was_on and on and t_state < comp.time_off_min_seconds:
        on = False  # minimum off time
    if on != was_on:
        t_state = 0.0
    # delivered duty, part-load factor while cycling, the bank and the backup heater
    q_hp = 0.0  # heat into the cabin exchanger (heating) or duty taken from cabin and chiller (cooling)
    q_cab_cool = 0.0
    q_bat_cool = 0.0
    loss = 0.0
    hs = run
    if on:
        plf = 1.0
        if cycling:
            q_min = run.q_cond_watts if heating and not cooling else run.q_evap_cabin_watts + run.q_evap_battery_watts
            plr = demand / q_min if q_min > 0.0 else 1.0
            plr = 1.0 if plr > 1.0 else plr
            plf = 1.0 - comp.cycling_degradation_coefficient * (1.0 - plr)
        if cooling:
            q_cab_cool = run.q_evap_cabin_watts * plf
            q_bat_cool = run.q_evap_battery_watts * plf
            q_hp = q_cab_cool + q_bat_cool
            loss = run.q_evap_cabin_watts + run.q_evap_battery_watts - q_hp
            outdoor = True
        else:
            q_hp = run.q_cond_watts * plf
            loss = run.q_cond_watts - q_hp
            outdoor = run.q_evap_air_watts > 0.0
    short = demand - q_hp
    credit = 0.0
    if demand <= 0.0:
        if not (mode == MODE_HEATING or mode == MODE_COOLING):
            bank = 0.0  # a mode held without demand keeps its bank (the heat is still in the exchanger mass)
    elif short < 0.0:
        bank += -short * dt_s
    elif short > 0.0 and bank > 0.0:
        credit = short if short * dt_s < bank else bank / dt_s
        bank -= credit * dt_s
        short -= credit
    if on and not cycling:
        bank = 0.0
    if request.q_chiller_request_watts <= 0.0 and (mode == MODE_HEATING or mode == MODE_COOLING):
        # the cabin's bank is heat (cold) in the exchanger mass: it cannot exceed what the mass holds
        usable = request.energy_cabin_exchanger_joules if mode == MODE_HEATING else \
            -request.energy_cabin_exchanger_joules
        usable = usable if usable > 0.0 else 0.0
        bank = bank if bank < usable else usable
    p_backup = 0.0
    q_cab = 0.0
    q_bat = pwr_ptc
    if cooling:
        q_cab = -q_cab_cool
        q_bat = pwr_ptc - q_bat_cool
        credit = -credit
    else:
        q_cab = q_hp
    if mode == MODE_HEATING and q_request > 0.0:
        heat_short = short if not cooling else q_request
        if heat_short > 1e-6:
            p_backup = heat_short if heat_short < pwr_backup_heater_rated_watts else pwr_backup_heater_rated_watts
            q_cab += p_backup
            short = heat_short - p_backup
    capacity_limited = (mode == MODE_HEATING or mode == MODE_COOLING) and short > 1.0
    if on:
        hs = _controlled(run, not cooling, q_hp if not cooling else run.q_cond_watts, q_cab_cool, q_bat_cool, loss,
                         run.limited and not cycling, t_state, bank, 1.0 if cycling else 0.0)
    else:
        off = off_state()
        hs = _controlled(off, not cooling, 0.0, 0.0, 0.0, 0.0, demand > 0.0 and not runnable and not resistive,
                         t_state, bank,
                         1.0 if cycling else 0.0)
    return ThermalSystemStep(state=hs, q_cabin_watts=q_cab, q_battery_loop_watts=q_bat,
                             pwr_backup_heater_watts=p_backup, uses_outdoor_exchanger=outdoor,
                             capacity_limited=capacity_limited, q_cabin_credited_watts=q_cab + credit)


class FrontEndAirFlows(NamedTuple):
    """Result of :func:`front_end_air_flows` (kg/s)."""

    mass_flow_outdoor_air_kilograms_per_second: float  # through the outdoor heat exchanger while it is in use
    mass_flow_outdoor_fan_kilograms_per_second: float  # the part of it the fan supplies
    mass_flow_radiator_air_kilograms_per_second: float  # through the motor radiator
    mass_flow_radiator_fan_kilograms_per_second: float  # the part of it the fan supplies


@njit
def front_end_air_flows(speed_meters_per_second, mass_flow_radiator_air_kgps, hpc):
    """Air through the front-end module: ram air from vehicle speed, fans for the rest.

    The outdoor exchanger sees at least its rated fan flow and the ram air; its fan supplies only the part ram
    air does not (the caller switches it off while the exchanger is idle); the radiator sees the ramp's flow or
    the ram air, whichever is larger, while its ramp is on (shutters closed otherwise), its fan the remainder.

    Returns
    -------
    FrontEndAirFlows
    """
    m_ram = hpc.mass_flow_ram_air_per_speed * abs(speed_meters_per_second)
    m_rated = hpc.mass_flow_outdoor_air_kilograms_per_second
    m_rad_air = max(mass_flow_radiator_air_kgps, m_ram) if mass_flow_radiator_air_kgps > 0.0 else 0.0
    return FrontEndAirFlows(
        mass_flow_outdoor_air_kilograms_per_second=max(m_rated, m_ram),
        mass_flow_outdoor_fan_kilograms_per_second=max(m_rated - m_ram, 0.0),
        mass_flow_radiator_air_kilograms_per_second=m_rad_air,
        mass_flow_radiator_fan_kilograms_per_second=max(mass_flow_radiator_air_kgps - m_ram, 0.0))


#: Codes of the limit that sets the largest duty in :func:`envelope_table`.
ENVELOPE_LIMITS = ("speed", "suction pressure", "pressure ratio", "discharge temperature", "no cycle",
                   "condensing pressure")


def envelope_table(temp_source_celsius, source: str = "air", temp_air_in_celsius: float = 20.0,
                   mass_flow_air_kilograms_per_second: float = 0.12, q_whr_watts: float = 700.0,
                   mass_flow_motor_coolant_kilograms_per_second: float = 0.1,
                   params: HeatPumpParameters = _DEFAULT_HP, comp: CompressorParameters = _DEFAULT_COMP,
                   fluids: FluidParameters | None = None) -> dict[str, np.ndarray]:
    """Heating capacity and COP of the operating envelope against the source temperature, at the compressor's
    minimum and maximum speed (steady state, Eqs. 21-26).

    For each source temperature (outdoor air for ``source='air'``, motor
    coolant for ``'motor'``, both at that temperature for ``'dual'``) the
    solver delivers the largest feasible duty at each speed limit
    (:func:`heating_state`); the limit that sets it is reported.

    Returns
    -------
    dict of numpy.ndarray
        ``temp_source_celsius``; for ``x`` in ``("min", "max")``:
        ``q_heating_{x}_speed_watts`` (0 where no cycle is feasible),
        ``cop_{x}_speed`` (NaN there), ``temp_evap_{x}_speed_celsius``,
        ``temp_discharge_{x}_speed_celsius``, ``pressure_ratio_{x}_speed``,
        ``limit_{x}_speed`` (index into :data:`ENVELOPE_LIMITS`).
    """
    if source not in SOURCES:
        raise ParameterError(f"source = {source!r} must be one of {', '.join(SOURCES)}")
    temps = np.atleast_1d(np.asarray(temp_source_celsius, dtype=float))
    circuit = _circuit(params, comp, None, False, fluids)
    hpc, cc = circuit.heat_pump, circuit.compressor
    out: dict[str, np.ndarray] = {"temp_source_celsius": temps}
    for label, n_lim in (("min", comp.speed_min_rpm + 3.0), ("max", comp.speed_max_rpm)):
        cols = {k: np.full(temps.shape, np.nan) for k in ("q", "cop", "te", "td", "pr", "lim")}
        for k, t in enumerate(temps):
            req = HeatingRequest(
                q_supply_watts=30000.0, temp_air_in_celsius=float(temp_air_in_celsius),
                mass_flow_air_kilograms_per_second=float(mass_flow_air_kilograms_per_second),
                temp_amb_celsius=float(t), source=SOURCES.index(source), temp_motor_coolant_celsius=float(t),
                mass_flow_motor_coolant_kilograms_per_second=float(mass_flow_motor_coolant_kilograms_per_second),
                q_whr_watts=float(q_whr_watts),
                mass_flow_outdoor_air_kilograms_per_second=params.mass_flow_outdoor_air_kilograms_per_second)
            hs = heating_state(req, off_state(), n_lim, circuit)
            if not hs.speed_rpm > 0.0:
                cols["q"][k], cols["lim"][k] = 0.0, 4
                continue
            cols["q"][k], cols["cop"][k] = hs.q_cond_watts, hs.cop
            cols["te"][k], cols["td"][k], cols["pr"][k] = hs.temp_evap_celsius, hs.temp_discharge_celsius, \
                hs.pressure_ratio
            if hs.temp_discharge_celsius > cc.temp_discharge_max_celsius - 0.5:
                cols["lim"][k] = 3
            elif hs.pressure_ratio > cc.pressure_ratio_max * 0.995:
                cols["lim"][k] = 2
            elif hs.temp_evap_celsius < hpc.temp_evap_min_celsius + 0.05:
                cols["lim"][k] = 1
            elif hs.temp_cond_celsius > hpc.temp_cond_max_celsius - 0.05:
                cols["lim"][k] = 5
            else:
                cols["lim"][k] = 0
        for key, name in (("q", "q_heating_{}_speed_watts"), ("cop", "cop_{}_speed"),
                          ("te", "temp_evap_{}_speed_celsius"), ("td", "temp_discharge_{}_speed_celsius"),
                          ("pr", "pressure_ratio_{}_speed"), ("lim", "limit_{}_speed")):
            out[name.format(label)] = cols[key]
    return out


# --------------------------------------------------------------------------- #
# Electrical power of a cabin duty: heat pump against outside air (economizer)
# --------------------------------------------------------------------------- #
class ConditioningPower(NamedTuple):
    """Result of :func:`conditioning_power_estimate` (W)."""

    pwr_heat_pump_watts: float  # compressor + blower + outdoor-exchanger fan for the duty (steady cycle)
    pwr_ventilation_watts: float  # blower alone, carrying outside air at the ventilation flow
    limited: bool  # the heat pump cannot deliver the whole duty at full speed (the power is the one it reaches)


@njit(reference_counts=False)
def conditioning_power_estimate(q_cabin_watts, temp_cabin_celsius, mass_flow_supply_heat_pump_kgps,
                                mass_flow_supply_ventilation_kgps, temp_amb_celsius, mass_flow_outdoor_air_kgps,
                                mass_flow_outdoor_fan_kgps, circuit):
    """Electrical power of a cabin duty met by the heat pump or by outside air (the economizer decision).

    The heat pump's power is that of a steady cycle at the duty (:func:`heating_state` for ``q > 0``,
    :func:`cooling_state` for ``q < 0``, air source, cabin branch only, no warm start, no speed ramp), plus the
    blower at the heat pump's supply flow and the outdoor-exchanger fan at the part of its flow ram air does not
    supply; ventilation's is the blower at the flow that carries the duty with outside air (affinity law,
    :func:`fan_and_pump_power_watts`).  Costs one solver call (a few microseconds); the cabin controller asks
    for it only when both ways could meet the demand and the mode may change.

    Parameters
    ----------
    q_cabin_watts : float
        Heat for the cabin supply air, W: > 0 heating, < 0 cooling.
    temp_cabin_celsius : float
        Air entering the cabin-side exchanger (recirculated cabin air).
    mass_flow_supply_heat_pump_kgps, mass_flow_supply_ventilation_kgps : float
        Blower flow with the heat pump (supply at its temperature limit) and with outside air, kg/s.
    temp_amb_celsius : float
    mass_flow_outdoor_air_kgps, mass_flow_outdoor_fan_kgps : float
        Air through the outdoor exchanger and the part of it the fan supplies (:func:`front_end_air_flows`).
    circuit : HeatPumpCircuit

    Returns
    -------
    ConditioningPower
    """
    hpc = circuit.heat_pump
    guess = off_state()
    n_max = circuit.compressor.speed_max_rpm
    if q_cabin_watts > 0.0 and hpc.heating_by_heat_pump == 0.0:
        # a car without heat-pump heating: the resistive heater carries the duty at COP 1
        fans_heater, _ = fan_and_pump_power_watts(hpc, mass_flow_supply_heat_pump_kgps, 0.0, 0.0, 0.0, 0.0)
        fans_vent, _ = fan_and_pump_power_watts(hpc, mass_flow_supply_ventilation_kgps, 0.0, 0.0, 0.0, 0.0)
        return ConditioningPower(q_cabin_watts + fans_heater, fans_vent, False)
    if q_cabin_watts > 0.0:
        hs = heating_state(HeatingRequest(
            q_supply_watts=q_cabin_watts, temp_air_in_celsius=temp_cabin_celsius,
            mass_flow_air_kilograms_per_second=mass_flow_supply_heat_pump_kgps, temp_amb_celsius=temp_amb_celsius,
            source=SOURCE_AIR, temp_motor_coolant_celsius=temp_amb_celsius,
            mass_flow_motor_coolant_kilograms_per_second=0.0, q_whr_watts=0.0,
            mass_flow_outdoor_air_kilograms_per_second=mass_flow_outdoor_air_kgps, energy_exchanger_joules=0.0,
            dt_s=math.inf, q_air_max_watts=math.inf, factor_outdoor_conductance=1.0,
            conductance_exchanger_air_watts_per_kelvin=math.nan), guess, n_max, circuit)
    else:
        hs = cooling_state(CoolingRequest(
            q_cabin_watts=-q_cabin_watts, temp_air_in_celsius=temp_cabin_celsius,
            mass_flow_air_kilograms_per_second=mass_flow_supply_heat_pump_kgps, q_chiller_watts=0.0,
            temp_battery_coolant_celsius=temp_cabin_celsius, mass_flow_battery_coolant_kilograms_per_second=0.0,
            temp_amb_celsius=temp_amb_celsius, mass_flow_outdoor_air_kilograms_per_second=mass_flow_outdoor_air_kgps,
            energy_exchanger_joules=0.0, dt_s=math.inf, conductance_exchanger_air_watts_per_kelvin=math.nan), guess,
            n_max, circuit)
    fans_hp, _ = fan_and_pump_power_watts(hpc, mass_flow_supply_heat_pump_kgps, mass_flow_outdoor_fan_kgps,
                                          0.0, 0.0, 0.0)
    fans_vent, _ = fan_and_pump_power_watts(hpc, mass_flow_supply_ventilation_kgps, 0.0, 0.0, 0.0, 0.0)
    return ConditioningPower(hs.pwr_compressor_watts + fans_hp, fans_vent, hs.limited)
