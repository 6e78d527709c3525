"""Coupled thermal co-simulation: cabin, battery, motor loop and heat pump over a drive trace.

One explicit 1 s loop couples the components (paper, "Model description");
each step is a sequence of component calls, every one of which owns its
equations and its control:

1. cabin (:mod:`evtms.components.cabin`, :mod:`evtms.components.control`): a PI controller on the
   cabin air gives the heat demand; :func:`evtms.components.cabin.cabin_climate_command`
   turns it into a mode (heating, cooling, ventilation, idle; with its dwell
   and minimum on/off times), a supply-air flow and the heat the supply air
   should carry (Eq. 10), at any ambient; when outside air and the heat pump
   could both serve the demand (:func:`evtms.components.cabin.economizer_question`)
   the orchestrator prices the heat pump
   (:func:`evtms.components.heat_pump.conditioning_power_estimate`) for the
   cabin's choice; the command's blend door (``q_supply_max_watts``) bounds what the
   exchanger mass hands the supply air, and the mass's banked heat
   (``E / C``) keeps a heating or cooling mode coasting on it;
2. battery (:func:`evtms.components.battery.battery_coolant_command`): the coolant PTC
   under the scenario's battery policy, the chiller with its PID on the
   coolant flow (Eq. 16), or the pump overrun, all on the pack's coolant loop;
3. motor (:mod:`evtms.components.motor`): the radiator ramp near the 75 °C set point
   (Eqs. 17-20) and the WHR branch (S1 hysteresis on T_on/T_off, S2
   regulated Q_whr) while the heat pump heats;
4. heat pump (:func:`evtms.components.heat_pump.thermal_system_step`, Eqs. 21-26) with
   its speed ramp, the chiller and the cabin backup heater, fed with ram air
   and fans (:func:`evtms.components.heat_pump.front_end_air_flows`); the *delivered*
   heats are applied to the nodes;
5. node updates: cabin-side exchanger mass, cabin (supply temperature that
   carries the exchanger's heat), pack and its coolant loop, motor;
6. fans and pumps (:func:`evtms.components.heat_pump.fan_and_pump_power_watts`, the one
   place they are computed) and the TMS electrical power, which the next
   step adds to the battery power (Eqs. 13-14); the orchestrator uses it
   for SOC and range.

The loop is compiled with numba (:mod:`evtms.core.jit`); it writes one
:class:`StepRecord` per step, whose field names are the time-series
columns.  Every node update is energy-consistent: its stored energy equals
the time integral of the heat flows recorded for it.
"""
from __future__ import annotations

import collections
import dataclasses
import math
import os
import threading
from concurrent.futures import ThreadPoolExecutor, wait
from typing import Any, Callable, NamedTuple

import numpy as np

from evtms.core.buffers import RecycledArrays
from evtms.core.jit import borrowed, by_reference, njit, store_row
from evtms.components.battery import (BatteryConstants, BatteryParameters, PackParameters, battery_coolant_command,
                                      battery_electrical, battery_step, battery_step_at_conductance,
                                      conductance_air_series, coolant_loop_step)
from evtms.components.cabin import (CabinConstants, CabinParameters, cabin_climate_command, cabin_step,
                                    climate_state_initial, economizer_question, supply_air_temperature)
from evtms.components.control import (MODE_COOLING, MODE_HEATING, MODE_IDLE, MODE_VENTILATION, PID_STATE_SIZE,
                                      ControlConstants, ControlParameters, pid_hold_integral, pid_integral,
                                      pid_limit_output, pid_reset, pid_update)
from evtms.components.fluids import KELVIN, FluidParameters
from evtms.components.heat_pump import (SOURCE_AIR, SOURCE_DUAL, SOURCE_MOTOR, CompressorParameters, HeatPumpCircuit,
                                        HeatPumpParameters, ThermalRequest, air_side_conductance, cabin_exchanger_step,
                                        conditioning_power_estimate, fan_and_pump_power_watts, front_end_air_flows,
                                        off_state, thermal_system_step)
from evtms.components.motor import (MotorConstants, MotorParameters, motor_cooling_command, motor_parked_step,
                                    motor_step, waste_heat_command)
from evtms.core.parameters import ParameterError, cached_constants
from evtms.components.refrigerant import default_table, property_path
from evtms.components.humid_air import (HumidAirConstants, HumidAirParameters, anti_fog_fresh_air_fraction,
                                        cabin_moisture_balance_step, evaporator_dehumidification,
                                        frost_conductance_factor, humidity_ratio_kilograms_per_kilogram,
                                        humidity_ratio_saturation_kilograms_per_kilogram,
                                        outdoor_coil_frost, temp_windshield_inner_celsius)

__all__ = ["ThermalConfig", "SECTIONS", "ThermalConstants", "DriveInputs", "RunConditions", "InitialState",
           "ThermalResult", "StepRecord", "NodeTemperatures", "COLUMNS", "WEATHER_KEYS", "initial_state_soaked",
           "final_state", "park", "TMS_POWER_COMPONENTS", "HEAT_PUMP_POWER_COMPONENTS", "CABIN_LOAD_TERMS",
           "run", "prepare", "run_many", "BatchRun", "REDUCTIONS", "RUN_TOTALS", "summary_from_reductions",
           "time_integrals", "tms_power_averages", "comfort_excess_kelvin", "kelvin_hours"]

#: Components of the TMS electrical power, ``summary["pwr_tms_avg_watts"]`` (with their ``total``).
TMS_POWER_COMPONENTS = ("compressor", "fans", "pumps", "ptc", "backup_heater", "defrost")
#: The part of the TMS power the paper calls heat-pump power (``summary["pwr_heat_pump_avg_watts"]``): no PTC, no backup heater.
HEAT_PUMP_POWER_COMPONENTS = ("compressor", "fans", "pumps")
#: Terms of the cabin air's heat balance, Eqs. (1) and (7)-(11), ``summary["load_cabin_avg_watts"]`` (with their ``total``).
CABIN_LOAD_TERMS = ("shell", "interior_mass", "occupants", "ventilation", "electronics", "fresh_air")

#: Strategy codes of the compiled loop.
_STRATEGIES = {"S0": 0, "S1": 1, "S2": 2}


@dataclasses.dataclass(frozen=True)
class ThermalConfig:
    """All thermal parameter sets of one run (defaults: the paper's Model 3)."""

    fluids: FluidParameters = dataclasses.field(default_factory=FluidParameters)
    cabin: CabinParameters = dataclasses.field(default_factory=CabinParameters)
    battery: BatteryParameters = dataclasses.field(default_factory=BatteryParameters)
    pack: PackParameters = dataclasses.field(default_factory=PackParameters)
    motor: MotorParameters = dataclasses.field(default_factory=MotorParameters)
    heat_pump: HeatPumpParameters = dataclasses.field(default_factory=HeatPumpParameters)
    compressor: CompressorParameters = dataclasses.field(default_factory=CompressorParameters)
    control: ControlParameters = dataclasses.field(default_factory=ControlParameters)
    humid_air: HumidAirParameters = dataclasses.field(default_factory=HumidAirParameters)
    exact: bool = False
    """Evaluate refrigerant properties with CoolProp each step (reference path) instead of the table."""

    @classmethod
    def from_mapping(cls, mapping: dict[str, Any] | None = None) -> "ThermalConfig":
        """Build from ``{"cabin": {...}, "control": {...}, "exact": bool}``; unknown keys are rejected."""
        if not mapping:
            return _DEFAULT_CONFIG
        return _DEFAULT_CONFIG.with_overrides(mapping)

    def with_overrides(self, mapping: dict[str, Any] | None = None) -> "ThermalConfig":
        """This configuration with some values changed: ``{"cabin": {...}, "control": {...}, "exact": bool}``.

        A section given as a parameter set replaces this one's; a mapping changes only the values it
        names (validated, unknown sections and names rejected).
        """
        if not mapping:
            return self
        mapping = dict(mapping)
        unknown = set(mapping) - set(SECTIONS) - {"exact"}
        if unknown:
            raise ParameterError(f"ThermalConfig: unknown section(s) {', '.join(sorted(unknown))}; "
                                 f"known: {', '.join(sorted(SECTIONS))}, exact")
        kw: dict[str, Any] = {}
        for k, t in SECTIONS.items():
            v = mapping.get(k)
            if v is not None:
                if isinstance(v, t):
                    kw[k] = v
                elif not isinstance(v, dict):
                    raise ParameterError(f"ThermalConfig: section {k!r} must be a mapping of name -> value, "
                                         f"got {type(v).__name__}")
                else:
                    kw[k] = getattr(self, k).replace(**v) if v else getattr(self, k)
        if "exact" in mapping:
            kw["exact"] = bool(mapping["exact"])
        return dataclasses.replace(self, **kw)

    def constants(self, absorptivity_shell: float, transmittance_window: float,
                  battery_policy: str, humid: bool = False) -> "ThermalConstants":
        """Constants of every component for a run with the scenario's shell absorptivity (Eq. 2), window
        transmittance (Eq. 8) and battery policy; read them through
        :func:`evtms.core.parameters.cached_constants` (they do not change between runs).

        With ``humid`` the occupants' heat of Eq. (11) is taken as their total (sensible and latent)
        metabolic heat, as the paper's 150 W / 100 W are: the latent part, the moisture they release
        times the heat of vaporisation, enters the cabin as water vapour (the humid-air balance of
        :mod:`evtms.components.humid_air`), so the sensible part is what heats the air."""
        cabin = self.cabin.replace(absorptivity_shell=absorptivity_shell, transmittance_window=transmittance_window)
        hp = self.heat_pump
        fl = self.fluids
        circuit = HeatPumpCircuit(heat_pump=hp.constants(fl), compressor=self.compressor.constants(),
                                  table=default_table(hp.superheat_kelvin, hp.subcool_kelvin).arrays,
                                  exact=property_path(self.exact))
        humid_air = self.humid_air.constants(fl)
        cabin_constants = cabin.constants(fl)
        if humid:
            latent = humid_air.moisture_per_occupant * humid_air.latent_heat_vaporisation
            cabin_constants = cabin_constants._replace(
                pwr_driver_watts=max(cabin_constants.pwr_driver_watts - latent, 0.0),
                pwr_passenger_watts=max(cabin_constants.pwr_passenger_watts - latent, 0.0))
        return ThermalConstants(cabin=cabin_constants, battery=self.battery.constants(pack=self.pack, fluids=fl),
                                motor=self.motor.constants(fl), control=self.control.constants(battery_policy),
                                circuit=circuit, humid_air=humid_air)


#: The parameter sets of a :class:`ThermalConfig`, by section name.
SECTIONS = {"fluids": FluidParameters, "cabin": CabinParameters, "battery": BatteryParameters,
            "pack": PackParameters, "motor": MotorParameters, "heat_pump": HeatPumpParameters,
            "compressor": CompressorParameters, "control": ControlParameters, "humid_air": HumidAirParameters}

_DEFAULT_CONFIG = ThermalConfig()


@dataclasses.dataclass(frozen=True)
class ThermalResult:
    """Output of the thermal layer: TMS electrical power, summary entries, time series."""

    pwr_tms_watts: np.ndarray
    summary: dict[str, Any]
    timeseries: dict[str, np.ndarray]
    soc_no_tms: np.ndarray  # the same drive without thermal management (passive_battery_run); read-only, shared by
    pwr_battery_chemical_no_tms_watts: np.ndarray  # the runs with the same reference (_reference_key)
    integrals: dict[str, float] = dataclasses.field(default_factory=dict)  # time integral of each column (J for W)
    totals: dict[str, float] = dataclasses.field(default_factory=dict)  # RUN_TOTALS with the TMS and chemical energy


class ThermalConstants(NamedTuple):
    """Constants of every component for one run (:meth:`ThermalConfig.constants`)."""

    cabin: CabinConstants
    battery: BatteryConstants
    motor: MotorConstants
    control: ControlConstants
    circuit: HeatPumpCircuit  # heat pump, compressor and refrigerant properties
    humid_air: HumidAirConstants


class DriveInputs(NamedTuple):
    """The drive trace and the weather as the compiled loop reads them (one sample per step)."""

    time_seconds: np.ndarray
    speed_meters_per_second: np.ndarray
    pwr_battery_traction_watts: np.ndarray  # battery power of the drive, without the TMS
    pwr_motor_heat_watts: np.ndarray  # Eq. (18)
    temp_amb_celsius: np.ndarray
    solar_direct_watts_per_square_meter: np.ndarray  # on the horizontal (Eqs. 2 and 8)
    solar_diffuse_watts_per_square_meter: np.ndarray
    humidity_ratio_amb_kilograms_per_kilogram: np.ndarray  # read only when RunConditions.humid_air
    conductance_battery_air_watts_per_kelvin: np.ndarray  # pack to underbody air, Eq. (15): from the speed


#: Weather arrays :func:`run` takes per step (``weather=``), the :class:`DriveInputs` fields of the same names.
WEATHER_KEYS = ("temp_amb_celsius", "solar_direct_watts_per_square_meter", "solar_diffuse_watts_per_square_meter",
                "humidity_ratio_amb_kilograms_per_kilogram")


class InitialState(NamedTuple):
    """The state a run starts from (K, kg/kg, kg): cold-soaked at the ambient
    (:func:`initial_state_soaked`), or what a previous trip and its parking left (:func:`final_state`)."""

    temp_cabin_kelvin: float
    temp_shell_kelvin: float
    temp_interior_kelvin: float
    temp_battery_kelvin: float
    temp_motor_kelvin: float
    temp_battery_coolant_kelvin: float
    humidity_ratio_cabin_kilograms_per_kilogram: float
    mass_frost_kilograms: float  # frost on the outdoor heat exchanger


def initial_state_soaked(temp_amb_celsius: float, humidity_ratio_kilograms_per_kilogram: float = 0.0
                         ) -> InitialState:
    """Every node at the ambient, cabin air at the ambient humidity, a clean outdoor coil."""
    t = float(temp_amb_celsius) + KELVIN
    return InitialState(t, t, t, t, t, t, float(humidity_ratio_kilograms_per_kilogram), 0.0)


class RunConditions(NamedTuple):
    """Boundary conditions and WHR strategy of one run, from the scenario (the weather is per step, in
    :class:`DriveInputs`)."""

    initial: InitialState
    humid_air: bool  # moist air: latent loads, anti-fog fresh air, outdoor-coil frost (else dry air, the paper's)
    pressure_pascals: float  # air pressure of the humid-air relations
    occupants: int
    thermal_management_on: bool
    whr_strategy: int  # 0 S0, 1 S1, 2 S2
    temp_whr_on_kelvin: float  # S1: WHR switches on at this motor temperature
    temp_whr_off_kelvin: float  # S1: and off at this one
    q_whr_set_watts: float  # S2 set point of the heat drawn from the motor loop
    energy_capacity_joules: float  # pack energy: the state of charge is the fraction of it stored
    soc_initial: float  # state of charge at the start of the drive


class StepRecord(NamedTuple):
    """One time step of the coupled run; the field names are the time-series columns (SI, °C)."""

    temp_amb_celsius: float
    temp_cabin_celsius: float
    temp_shell_celsius: float
    temp_interior_celsius: float
    temp_battery_celsius: float
    temp_motor_celsius: float
    load_shell_watts: float  # Eq. (5), into the cabin air
    load_interior_mass_watts: float  # Eq. (9)
    load_occupants_watts: float  # Eq. (11)
    load_ventilation_watts: float  # Eq. (11)
    load_electronics_watts: float  # Eq. (11)
    load_supply_air_watts: float  # Eq. (10)
    q_shell_solar_watts: float  # Eq. (2)
    q_shell_exterior_watts: float  # Eq. (3)
    q_shell_radiation_watts: float  # Eq. (4)
    q_shell_convection_watts: float  # -Eq. (5)
    q_interior_solar_watts: float  # Eq. (8)
    q_interior_convection_watts: float  # -Eq. (9)
    q_interior_radiation_watts: float  # -Eq. (4)
    q_battery_generation_watts: float  # Eqs. (13)-(14)
    q_battery_air_watts: float  # Eq. (15)
    q_battery_coolant_watts: float  # Eq. (16)
    pwr_battery_watts: float  # battery terminal power: traction, auxiliaries and the TMS, within the pack's limits
    pwr_battery_loss_watts: float  # N I^2 R of the equivalent circuit (= the Joule part of Eqs. 13-14)
    pwr_battery_chemical_watts: float  # terminal + loss: the rate the state of charge loses energy
    pwr_regen_refused_watts: float  # regeneration the cold (or limited) pack refuses, to the friction brakes
    pwr_discharge_unmet_watts: float  # power asked beyond the pack's discharge limit
    soc: float  # state of charge at the end of the step
    voltage_battery_volts: float  # pack terminal voltage
    current_battery_amps: float  # pack current, positive on discharge
    resistance_battery_ohms: float  # pack resistance (cells in series / in parallel) at its temperature and SOC
    q_motor_generation_watts: float  # Eq. (18)
    q_motor_coolant_watts: float  # Eq. (19)
    q_motor_radiator_watts: float  # Eq. (20)
    q_whr_watts: float  # heat recovered from the motor loop
    mass_flow_supply_air_kilograms_per_second: float
    mass_flow_battery_coolant_kilograms_per_second: float
    mass_flow_motor_coolant_kilograms_per_second: float
    pwr_compressor_watts: float  # Eq. (22)
    pwr_fans_watts: float
    pwr_pumps_watts: float
    pwr_ptc_watts: float  # battery coolant PTC
    pwr_backup_heater_watts: float  # cabin air PTC (COP 1)
    pwr_tms_watts: float
    temp_evap_celsius: float
    temp_cond_celsius: float
    speed_compressor_rpm: float  # Eq. (21)
    temp_supply_celsius: float  # supply air into the cabin
    q_heat_pump_cabin_watts: float  # heat delivered to the cabin supply air (heat pump + backup; negative = cooling)
    q_heat_pump_battery_watts: float  # heat into the pack's coolant loop (PTC minus chiller duty)
    temp_battery_coolant_celsius: float  # pack coolant loop (coolant, plates, chiller, PTC core)
    q_cabin_exchanger_air_watts: float  # heat the cabin-side exchanger mass hands to the supply air
    temp_cabin_exchanger_celsius: float  # cabin-side exchanger mass, T_cab + E / C
    cabin_mode: float  # 0 idle, 1 heating, 2 cooling, 3 ventilation (evtms.components.control.MODE_*)
    whr_active: float  # 1 while WHR is active
    heat_pump_limited: float  # 1 while the heat pump is at a capacity limit (speed ramp, envelope)
    capacity_limited: float  # 1 while the demand is not met (heat pump, banked heat, backup heater or blower limit)
    pwr_defrost_watts: float  # outdoor-coil defrost, charged at COP 1 (humid air)
    load_fresh_air_watts: float  # anti-fog fresh air in the supply, x m c (T_amb - T_cab) (humid air)
    humidity_ratio_cabin_kilograms_per_kilogram: float  # cabin air (humid air; 0 with dry air)
    load_cabin_latent_watts: float  # latent heat the cabin evaporator takes from the air (humid air)
    mass_flow_condensate_kilograms_per_second: float  # water condensed on the cabin evaporator
    fraction_fresh_air: float  # fresh-air share of the supply air (1 in ventilation, anti-fog share in heating)
    mass_frost_kilograms: float  # frost on the outdoor heat exchanger
    fog_risk: float  # 1 while the cabin dew point is at or above the windshield's inner surface


#: Time-series columns written by :func:`run`, in order.
COLUMNS = StepRecord._fields


#: Temperature columns that stay NaN while the heat pump is off.
_REFRIGERANT_COLUMNS = ("temp_evap_celsius", "temp_cond_celsius")

#: The temperatures of a step without time advance (°C): every temperature column of :class:`StepRecord` but the
#: refrigerant's, by the same names.
NodeTemperatures = NamedTuple("NodeTemperatures", [(name, float) for name in COLUMNS
                                                   if name.startswith("temp_") and name not in _REFRIGERANT_COLUMNS])

#: Column of each field of NodeTemperatures, and of the refrigerant temperatures.
_NODE_COLUMNS = tuple(COLUMNS.index(name) for name in NodeTemperatures._fields)
_TEMP_EVAP, _TEMP_COND = (COLUMNS.index(name) for name in _REFRIGERANT_COLUMNS)
_SOC, _VOLTAGE = COLUMNS.index("soc"), COLUMNS.index("voltage_battery_volts")
_C_TMS = COLUMNS.index("pwr_tms_watts")
_HUMIDITY, _FROST = (COLUMNS.index("humidity_ratio_cabin_kilograms_per_kilogram"),
                     COLUMNS.index("mass_frost_kilograms"))


@njit
def _store_initial(out, i, temps, soc, voltage_open_circuit_volts, humidity_ratio_cabin, mass_frost):
    """The state of a step without time advance: node temperatures (:class:`NodeTemperatures`), state of
    charge, open-circuit voltage, cabin humidity and coil frost, no flows, heat pump off."""
    out[i, :] = 0.0
    for k in range(len(temps)):
        out[i, _NODE_COLUMNS[k]] = temps[k]
    out[i, _TEMP_EVAP] = math.nan
    out[i, _TEMP_COND] = math.nan
    out[i, _SOC] = soc
    out[i, _VOLTAGE] = voltage_open_circuit_volts
    out[i, _HUMIDITY] = humidity_ratio_cabin
    out[i, _FROST] = mass_frost


@njit
def _loop(drive, conditions, consts, out, pid):
    """The coupled time loop (see the module docstring); fills ``out[step, column]``.

    Parameters
    ----------
    drive : DriveInputs
    conditions : RunConditions
    consts : ThermalConstants
    out : numpy.ndarray
        ``(steps, len(COLUMNS))``, C-ordered: a step's record is one contiguous row.
    pid : numpy.ndarray
        ``(2, PID_STATE_SIZE)``: room for the cabin's and the pack's PID states (the loop allocates nothing).
    """
    # the arrays of the arguments outlive the call: views of them without reference counts
    drive, consts, out, pid = borrowed(drive), borrowed(consts), borrowed(out), borrowed(pid)
    consts = by_reference(consts)  # the constants go to every component as one pointer, not copied per call
    cc, bc, mc, ctl, circuit = consts.cabin, consts.battery, consts.motor, consts.control, consts.circuit
    hac = consts.humid_air
    hpc = circuit.heat_pump
    time_s = drive.time_seconds
    speed = drive.speed_meters_per_second
    p_bat_trac = drive.pwr_battery_traction_watts
    q_mot_gen = drive.pwr_motor_heat_watts
    amb = drive.temp_amb_celsius
    sun_dir = drive.solar_direct_watts_per_square_meter
    sun_dif = drive.solar_diffuse_watts_per_square_meter
    w_amb_series = drive.humidity_ratio_amb_kilograms_per_kilogram
    g_bat_air = drive.conductance_battery_air_watts_per_kelvin
    occupants = conditions.occupants
    active = conditions.thermal_management_on
    whr = conditions.whr_strategy
    humid = conditions.humid_air
    p_air = conditions.pressure_pascals
    c_hx = hpc.capacitance_cabin_exchanger_joules_per_kelvin
    # humid air: cabin air mass and the occupants' fresh air (Eq. 11) as dry-air flows
    mass_air_cabin = cc.capacitance_air_joules_per_kelvin / cc.specific_heat_air_joules_per_kilogram_kelvin
    m_inf = (occupants * cc.conductance_vent_per_person_watts_per_kelvin
             / cc.specific_heat_air_joules_per_kilogram_kelvin) if occupants > 0 else 0.0
    pid_cab, pid_bat = pid[0], pid[1]
    pid_reset(ctl.pid_cabin, pid_cab)
    pid_reset(ctl.pid_battery, pid_bat)
    init = conditions.initial
    t_sh, t_m, t_cab = init.temp_shell_kelvin, init.temp_interior_kelvin, init.temp_cabin_kelvin
    t_bat, t_mot = init.temp_battery_kelvin, init.temp_motor_kelvin
    w_cab = init.humidity_ratio_cabin_kilograms_per_kilogram
    m_frost = init.mass_frost_kilograms
    frost_factor = frost_conductance_factor(m_frost, hpc.ua_outdoor_hx_watts_per_kelvin, hac)
    defrost_owed = 0.0  # heat a triggered defrost still has to deliver to the coil, J
    ptc_on = active and t_bat < ctl.temp_ptc_target_kelvin
    chiller_on = False
    whr_on = False
    climate = climate_state_initial()
    mode = MODE_IDLE
    t_loop = init.temp_battery_coolant_kelvin  # pack coolant loop
    e_hx = 0.0  # heat stored in the cabin-side exchangers, J
    q_whr_prev = 0.0
    p_tms_prev = 0.0
    soc = conditions.soc_initial
    e_cap = conditions.energy_capacity_joules
    hs = off_state()
    for i in range(time_s.shape[0]):
        dt = time_s[i] - time_s[i - 1] if i > 0 else 0.0
        t_amb_c = amb[i]
        t_amb = t_amb_c + KELVIN
        i_dir = sun_dir[i]
        i_dif = sun_dif[i]
        w_amb = w_amb_series[i] if humid else 0.0
        if dt <= 0.0:
            _store_initial(out, i, NodeTemperatures(
                temp_amb_celsius=t_amb_c, temp_cabin_celsius=t_cab - KELVIN, temp_shell_celsius=t_sh - KELVIN,
                temp_interior_celsius=t_m - KELVIN, temp_battery_celsius=t_bat - KELVIN,
                temp_motor_celsius=t_mot - KELVIN, temp_supply_celsius=t_cab - KELVIN,
                temp_battery_coolant_celsius=t_loop - KELVIN,
                temp_cabin_exchanger_celsius=t_cab - KELVIN + e_hx / c_hx),
                soc, battery_electrical(0.0, t_bat, soc, bc).voltage_terminal_volts, w_cab, m_frost)
            continue
        # 1. cabin: heat demand -> climate mode, supply-air flow and temperature
        m_sup = q_req = q_sup_max = 0.0
        supply_limited = held = False
        if active:
            integral_cab = pid_integral(pid_cab)
            demand = pid_update(ctl.pid_cabin, pid_cab, ctl.temp_cabin_setpoint_kelvin, t_cab, dt)
            # the economizer compares powers only when outside air and the heat pump could both serve the demand
            p_hp = p_vent = math.nan
            hx_excess = e_hx / c_hx  # exchanger mass minus cabin air, K (its banked heat)
            eq = economizer_question(climate, demand, t_cab, t_amb, ctl, cc, hx_excess)
            if eq.open:
                air0 = front_end_air_flows(speed[i], 0.0, hpc)
                est = conditioning_power_estimate(
                    eq.q_heat_pump_watts, t_cab - KELVIN, eq.mass_flow_supply_heat_pump_kgps,
                    eq.mass_flow_supply_ventilation_kgps, t_amb_c, air0.mass_flow_outdoor_air_kilograms_per_second,
                    air0.mass_flow_outdoor_fan_kilograms_per_second, circuit)
                p_hp, p_vent = est.pwr_heat_pump_watts, est.pwr_ventilation_watts
            cmd = cabin_climate_command(climate, demand, t_cab, t_amb, p_hp, p_vent, dt, ctl, cc, hx_excess)
            climate, mode, held = cmd.state, cmd.mode, cmd.held
            if held:
                pid_hold_integral(pid_cab, integral_cab)  # a held mode does not act on the demand
            m_sup, q_req, supply_limited = cmd.mass_flow_supply_kgps, cmd.q_request_watts, cmd.supply_limited
            q_sup_max = cmd.q_supply_max_watts  # the blend door: heat the exchanger mass may hand to the air
        heating = mode == MODE_HEATING
        #    humid air: the supply's fresh-air share (all of it in ventilation; in heating the least that keeps
        #    the windshield above the cabin dew point, instead of full recirculation)
        x_fresh = 1.0 if mode == MODE_VENTILATION else 0.0
        if humid and heating and m_sup > 0.0:
            x_fresh = anti_fog_fresh_air_fraction(t_cab - KELVIN, t_amb_c, w_amb, p_air, occupants, m_sup, m_inf,
                                                  hac).fraction_fresh_air
        # 2. battery: PTC (battery policy), chiller or pump overrun on the pack's coolant loop
        m_bat = q_chiller_req = p_ptc = 0.0
        t_chiller_return = t_loop
        if active:
            bcmd = battery_coolant_command(ptc_on, chiller_on, heating, t_bat, t_loop, pid_bat, dt, ctl, bc)
            ptc_on, chiller_on, p_ptc = bcmd.ptc_on, bcmd.chiller_on, bcmd.pwr_ptc_watts
            m_bat, q_chiller_req, t_chiller_return = (bcmd.mass_flow_coolant_kgps, bcmd.q_chiller_request_watts,
                                                      bcmd.temp_coolant_return_k)
        # 3. motor loop: radiator ramp and the WHR branch (while the heat pump heats)
        m_mot = m_rad_cmd = 0.0
        source = SOURCE_AIR
        t_cool_whr = t_mot
        if active:
            m_mot, m_rad_cmd = motor_cooling_command(t_mot, mc)
            wcmd = waste_heat_command(whr, whr_on, heating, t_mot, conditions.temp_whr_on_kelvin,
                                      conditions.temp_whr_off_kelvin, q_whr_prev, m_mot,
                                      ctl.mass_flow_motor_coolant_whr_kilograms_per_second, mc)
            whr_on, m_mot, t_cool_whr = wcmd.whr_on, wcmd.mass_flow_coolant_kgps, wcmd.temp_coolant_whr_k
            if wcmd.recovering:
                source = SOURCE_MOTOR if whr == 1 else SOURCE_DUAL
        # 4. heat pump (speed ramp), chiller and backup heater; front-end air from ram air and fans; the air side of
        #    the cabin-side core in use (its own UA), which the solver and the exchanger mass of step 5 share
        air = front_end_air_flows(speed[i], m_rad_cmd, hpc)
        ua_core = hpc.ua_cabin_evaporator_watts_per_kelvin if mode == MODE_COOLING else \
            hpc.ua_cabin_condenser_watts_per_kelvin
        g_core = math.nan
        if m_sup > 0.0:
            g_core = air_side_conductance(ua_core, hpc.ua_cabin_refrigerant_film_watts_per_kelvin,
                                          m_sup * hpc.specific_heat_air_joules_per_kilogram_kelvin)
        request = ThermalRequest(
            mode=mode, q_cabin_request_watts=q_req, temp_cabin_celsius=t_cab - KELVIN,
            mass_flow_supply_air_kilograms_per_second=m_sup, q_chiller_request_watts=q_chiller_req,
            temp_battery_coolant_return_celsius=t_chiller_return - KELVIN,
            mass_flow_battery_coolant_kilograms_per_second=m_bat, pwr_ptc_watts=p_ptc, temp_amb_celsius=t_amb_c,
            source=source, temp_motor_coolant_whr_celsius=t_cool_whr - KELVIN,
            mass_flow_motor_coolant_kilograms_per_second=m_mot, q_whr_set_watts=conditions.q_whr_set_watts,
            mass_flow_outdoor_air_kilograms_per_second=air.mass_flow_outdoor_air_kilograms_per_second,
            energy_cabin_exchanger_joules=e_hx, q_supply_air_max_watts=q_sup_max,
            factor_outdoor_conductance=frost_factor, conductance_exchanger_air_watts_per_kelvin=g_core)
        ts_ = thermal_system_step(request, hs, dt, circuit, ctl.pwr_backup_heater_rated_watts)
        hs, q_bat_del = ts_.state, ts_.q_battery_loop_watts
        m_outdoor_fan = air.mass_flow_outdoor_fan_kilograms_per_second if ts_.uses_outdoor_exchanger else 0.0
        # 5. nodes: exchanger mass (the core in use) -> supply air (backup heater downstream, within the
        #    supply limit) -> cabin, pack and its coolant loop, motor
        q_refrigerant = ts_.q_cabin_watts - ts_.pwr_backup_heater_watts
        #    humid air: the cabin evaporator, below the return air's dew point, condenses water; the heat of
        #    condensation goes into the exchanger mass (the refrigerant then has to take it too)
        q_latent = m_cond = q_condensation = 0.0
        if humid and mode == MODE_COOLING and m_sup > 0.0:
            ev = evaporator_dehumidification(t_cab - KELVIN, w_cab, t_cab - KELVIN + e_hx / c_hx, m_sup,
                                             hac.bypass_factor_evaporator, p_air, hac)
            q_latent, m_cond = ev.q_latent_watts, ev.mass_flow_condensate_kilograms_per_second
            q_condensation = ev.q_coil_watts - ev.q_sensible_watts  # latent heat less the condensate's enthalpy
        rx = cabin_exchanger_step(e_hx, q_refrigerant + q_condensation, ts_.pwr_backup_heater_watts, m_sup, dt,
                                  ua_core, q_sup_max, hpc, g_core)
        p_backup = rx.pwr_backup_heater_watts
        q_cab_del = q_refrigerant + p_backup
        capacity_limited = supply_limited or ts_.capacity_limited
        # the cabin PI's integral follows what the heat pump, its banked heat (on/off cycling) and the backup
        # heater deliver (idle delivers nothing; a mode held by its timers leaves the integral where it was)
        if mode != MODE_VENTILATION and not held:
            pid_limit_output(ctl.pid_cabin, pid_cab, ctl.temp_cabin_setpoint_kelvin, t_cab,
                             ts_.q_cabin_credited_watts - ts_.pwr_backup_heater_watts + p_backup)
        t_sup = supply_air_temperature(mode, rx.q_to_air_watts, m_sup, t_sh, t_m, t_cab, t_amb, occupants, dt, cc)
        #    anti-fog fresh air enters the exchanger at the ambient instead of the cabin temperature: the supply
        #    air is colder by x (T_cab - T_amb) (the exchanger's heat is taken as for return air)
        load_fresh = 0.0
        if heating and x_fresh > 0.0:
            t_sup -= x_fresh * (t_cab - t_amb)
            load_fresh = m_sup * cc.specific_heat_air_joules_per_kilogram_kelvin * x_fresh * (t_amb - t_cab)
        rc = cabin_step(t_sh, t_m, t_cab, t_amb, speed[i], i_dir, i_dif, occupants, m_sup, t_sup, dt, cc)
        #    the pack's equivalent circuit at its temperature and state of charge of the step's start sets the
        #    current, losses and limits of the step (traction, auxiliaries and the previous step's TMS power), and
        #    that current heats the pack (Eqs. 13-14)
        be = battery_electrical(p_bat_trac[i] + p_tms_prev, t_bat, soc, bc)
        q_mot = motor_heat_accepted_watts(q_mot_gen[i], p_bat_trac[i] + p_tms_prev, be.pwr_terminal_watts)
        rb = battery_step_at_conductance(t_bat, be.current_cell_amps, be.resistance_cell_ohms, t_amb, g_bat_air[i],
                                         m_bat, t_loop, dt, bc)
        soc -= be.pwr_chemical_watts * dt / e_cap
        t_loop = coolant_loop_step(t_loop, q_bat_del, rb.q_coolant_watts, dt, bc)
        rm = motor_step(t_mot, q_mot, t_amb, m_mot, air.mass_flow_radiator_air_kilograms_per_second,
                        hs.q_evap_motor_watts, dt, mc)
        e_hx = rx.energy_stored_joules
        t_sh, t_m, t_cab = rc.temp_shell_kelvin, rc.temp_interior_kelvin, rc.temp_cabin_kelvin
        t_bat, t_mot, q_whr_prev = rb.temp_battery_kelvin, rm.temp_motor_kelvin, rm.q_whr_watts
        #    humid air: the cabin's water balance; frost on the outdoor coil while it is the evaporator, and
        #    the defrost its growth triggers; fog risk on the windshield
        p_defrost = 0.0
        fog = 0.0
        if humid:
            w_cab = cabin_moisture_balance_step(w_cab, w_amb, x_fresh, m_sup, m_cond, m_inf, occupants,
                                                mass_air_cabin, dt, hac)
            w_sat = humidity_ratio_saturation_kilograms_per_kilogram(t_cab - KELVIN, p_air)
            if w_cab > w_sat:
                w_cab = w_sat  # beyond saturation the water condenses on the cabin's surfaces
            t_glass = temp_windshield_inner_celsius(t_cab - KELVIN, t_amb_c, hac)
            if w_cab >= humidity_ratio_saturation_kilograms_per_kilogram(t_glass, p_air):
                fog = 1.0
            if heating and ts_.uses_outdoor_exchanger and hs.speed_rpm > 0.0:
                fr = outdoor_coil_frost(t_amb_c, w_amb, hs.temp_evap_celsius,
                                        air.mass_flow_outdoor_air_kilograms_per_second, m_frost,
                                        hpc.ua_outdoor_hx_watts_per_kelvin, p_air, dt, hac)
                m_frost = fr.mass_frost_kilograms
                defrost_owed += fr.energy_defrost_joules
                frost_factor = frost_conductance_factor(m_frost, hpc.ua_outdoor_hx_watts_per_kelvin, hac)
            if defrost_owed > 0.0:
                p_defrost = defrost_owed / dt if defrost_owed < hac.pwr_defrost * dt else hac.pwr_defrost
                defrost_owed -= p_defrost * dt
        # 6. electrical power, which the next step adds to the battery power (Eqs. 13-14)
        p_fans, p_pumps = fan_and_pump_power_watts(hpc, m_sup, m_outdoor_fan,
                                                   air.mass_flow_radiator_fan_kilograms_per_second, m_bat, m_mot)
        p_tms_prev = hs.pwr_compressor_watts + p_fans + p_pumps + p_ptc + p_backup + p_defrost
        whr_active = 1.0 if source != SOURCE_AIR else 0.0
        hp_limited = 1.0 if hs.limited else 0.0
        cap_limited = 1.0 if capacity_limited else 0.0
        store_row(out, i, StepRecord(  # the record's fields are the columns, in order
            temp_amb_celsius=t_amb_c, temp_cabin_celsius=t_cab - KELVIN, temp_shell_celsius=t_sh - KELVIN,
            temp_interior_celsius=t_m - KELVIN, temp_battery_celsius=t_bat - KELVIN,
            temp_motor_celsius=t_mot - KELVIN,
            load_shell_watts=rc.load_shell_watts, load_interior_mass_watts=rc.load_interior_mass_watts,
            load_occupants_watts=rc.load_occupants_watts, load_ventilation_watts=rc.load_ventilation_watts,
            load_electronics_watts=rc.load_electronics_watts,
            load_supply_air_watts=rc.load_supply_air_watts - load_fresh,
            q_shell_solar_watts=rc.q_shell_solar_watts, q_shell_exterior_watts=rc.q_shell_exterior_watts,
            q_shell_radiation_watts=rc.q_shell_radiation_watts, q_shell_convection_watts=rc.q_shell_convection_watts,
            q_interior_solar_watts=rc.q_interior_solar_watts,
            q_interior_convection_watts=rc.q_interior_convection_watts,
            q_interior_radiation_watts=rc.q_interior_radiation_watts,
            q_battery_generation_watts=rb.q_generation_watts, q_battery_air_watts=rb.q_air_watts,
            q_battery_coolant_watts=rb.q_coolant_watts,
            pwr_battery_watts=be.pwr_terminal_watts, pwr_battery_loss_watts=be.pwr_loss_watts,
            pwr_battery_chemical_watts=be.pwr_chemical_watts, pwr_regen_refused_watts=be.pwr_regen_refused_watts,
            pwr_discharge_unmet_watts=be.pwr_discharge_unmet_watts, soc=soc,
            voltage_battery_volts=be.voltage_terminal_volts, current_battery_amps=be.current_pack_amps,
            resistance_battery_ohms=be.resistance_cell_ohms * bc.cells_in_series / bc.cells_in_parallel,
            q_motor_generation_watts=q_mot, q_motor_coolant_watts=rm.q_to_coolant_watts,
            q_motor_radiator_watts=rm.q_radiator_watts, q_whr_watts=rm.q_whr_watts,
            mass_flow_supply_air_kilograms_per_second=m_sup, mass_flow_battery_coolant_kilograms_per_second=m_bat,
            mass_flow_motor_coolant_kilograms_per_second=m_mot,
            pwr_compressor_watts=hs.pwr_compressor_watts, pwr_fans_watts=p_fans, pwr_pumps_watts=p_pumps,
            pwr_ptc_watts=p_ptc, pwr_backup_heater_watts=p_backup, pwr_tms_watts=p_tms_prev,
            temp_evap_celsius=hs.temp_evap_celsius, temp_cond_celsius=hs.temp_cond_celsius,
            speed_compressor_rpm=hs.speed_rpm, temp_supply_celsius=t_sup - KELVIN,
            q_heat_pump_cabin_watts=q_cab_del, q_heat_pump_battery_watts=q_bat_del,
            temp_battery_coolant_celsius=t_loop - KELVIN, q_cabin_exchanger_air_watts=rx.q_to_air_watts,
            temp_cabin_exchanger_celsius=t_cab - KELVIN + e_hx / c_hx,
            cabin_mode=float(mode), whr_active=whr_active, heat_pump_limited=hp_limited,
            capacity_limited=cap_limited, pwr_defrost_watts=p_defrost, load_fresh_air_watts=load_fresh,
            humidity_ratio_cabin_kilograms_per_kilogram=w_cab, load_cabin_latent_watts=q_latent,
            mass_flow_condensate_kilograms_per_second=m_cond, fraction_fresh_air=x_fresh,
            mass_frost_kilograms=m_frost, fog_risk=fog))


@njit
def motor_heat_accepted_watts(q_motor_watts, pwr_demand_watts, pwr_terminal_watts):
    """Motor heat of a step whose regeneration the pack partly refused (Eq. 18).

    The friction brakes take the refused part, so the motor regenerates less;
    its loss is scaled by the accepted share of the charge power,
    ``P_terminal / P_demand`` (a first-order estimate: the motor's
    efficiency at the lower torque is taken unchanged).  Unchanged in any
    other step.
    """
    if pwr_demand_watts < 0.0 and pwr_terminal_watts > pwr_demand_watts:
        return q_motor_watts * pwr_terminal_watts / pwr_demand_watts
    return q_motor_watts


@njit
def passive_battery_run(drive, conditions, bc, out):
    """The pack of a drive without thermal management: its temperature, state of charge and energies.

    The same equations as :func:`_loop` with thermal management off (equivalent
    circuit, Eqs. 12-15 without coolant flow), for the reference range of a
    run (``range_no_tms_miles``): the pack starts where the run starts
    (``conditions.initial``) and exchanges heat only with the ambient of each step and its own losses.

    Parameters
    ----------
    drive : DriveInputs
    conditions : RunConditions
    bc : BatteryConstants
    out : numpy.ndarray
        ``(2, steps)``, filled with the state of charge and the chemical power (W) of each step.
    """
    drive, bc, out = borrowed(drive), borrowed(bc), borrowed(out)
    time_s = drive.time_seconds
    n = time_s.shape[0]
    t_bat = conditions.initial.temp_battery_kelvin
    soc = conditions.soc_initial
    for i in range(n):
        dt = time_s[i] - time_s[i - 1] if i > 0 else 0.0
        t_amb = drive.temp_amb_celsius[i] + KELVIN
        if dt <= 0.0:
            out[0, i] = soc
            out[1, i] = 0.0
            continue
        be = battery_electrical(drive.pwr_battery_traction_watts[i], t_bat, soc, bc)
        rb = battery_step_at_conductance(t_bat, be.current_cell_amps, be.resistance_cell_ohms, t_amb,
                                         drive.conductance_battery_air_watts_per_kelvin[i], 0.0, t_bat, dt, bc)
        soc -= be.pwr_chemical_watts * dt / conditions.energy_capacity_joules
        t_bat = rb.temp_battery_kelvin
        out[0, i] = soc
        out[1, i] = be.pwr_chemical_watts
    return out


@njit
def park(initial, time_seconds, temp_amb_celsius, solar_direct, solar_diffuse, humidity_ratio_amb, pressure_pascals,
         humid, consts, cabin_parked):
    """A parked car between trips: thermal management off, nobody inside, nodes relaxing to the weather.

    The same component equations as :func:`_loop` with no supply air, no coolant flow and no current
    (cabin Eqs. 1-11 with ``cabin_parked``, the cabin constants with the electronics off; the pack's
    Eq. 15, its coolant loop taking the pack's temperature (the coolant and cold plates sit in the pack, a few
    per cent of its heat capacity); the drive unit's natural convection, :func:`evtms.components.motor.motor_parked_step`,
    which Eqs. 17-20 lack without coolant flow), integrated in steps of at
    most 1 s between the weather samples ``time_seconds`` (values held over each interval).  The
    cabin's humidity does not change (no people, no ventilation), bounded by saturation at the cabin
    temperature; frost on the outdoor coil stays.

    Returns
    -------
    InitialState
        The state at the last sample.
    """
    bc, mc = consts.battery, consts.motor
    t_sh, t_m, t_cab = initial.temp_shell_kelvin, initial.temp_interior_kelvin, initial.temp_cabin_kelvin
    t_bat, t_mot, t_loop = initial.temp_battery_kelvin, initial.temp_motor_kelvin, initial.temp_battery_coolant_kelvin
    w_cab = initial.humidity_ratio_cabin_kilograms_per_kilogram
    for i in range(1, time_seconds.shape[0]):
        span = time_seconds[i] - time_seconds[i - 1]
        if span <= 0.0:
            continue
        n_sub = int(math.ceil(span - 1e-9))
        dt = span / n_sub
        t_amb = temp_amb_celsius[i - 1] + KELVIN
        for _ in range(n_sub):
            rc = cabin_step(t_sh, t_m, t_cab, t_amb, 0.0, solar_direct[i - 1], solar_diffuse[i - 1], 0, 0.0, t_cab,
                            dt, cabin_parked)
            t_sh, t_m, t_cab = rc.temp_shell_kelvin, rc.temp_interior_kelvin, rc.temp_cabin_kelvin
            t_bat = battery_step(t_bat, 0.0, 0.0, t_amb, 0.0, 0.0, t_loop, dt, bc).temp_battery_kelvin
            t_mot = motor_parked_step(t_mot, t_amb, dt, mc)
        t_loop = t_bat  # without flow the loop's coolant and cold plates sit in the pack and take its temperature
        if humid:
            w_sat = humidity_ratio_saturation_kilograms_per_kilogram(t_cab - KELVIN, pressure_pascals)
            if w_cab > w_sat:
                w_cab = w_sat
    return InitialState(t_cab, t_sh, t_m, t_bat, t_mot, t_loop, w_cab, initial.mass_frost_kilograms)


#: The arrays of the runs' time series, handed out again once the result that held one is gone (a fresh one
#: would first be paged in again): up to 8 arrays, 64 MiB (a 2 x WLTC run's is 1.9 MB).
_OUTPUTS = RecycledArrays(max_bytes=64 * 2**20, max_arrays=8)


def _series(value, n: int, name: str) -> np.ndarray:
    if isinstance(value, float):  # the scenario's constant: filled, checked once
        a, finite = np.full(n, value), math.isfinite(value)
    else:
        a = np.ascontiguousarray(np.broadcast_to(np.asarray(value, dtype=float), (n,)), dtype=float)
        finite = bool(np.all(np.isfinite(a)))
    if not finite:
        raise ParameterError(f"weather: {name} has values that are not finite")
    return a


def run(trace, scenario, thermal: ThermalConfig | dict | None = None, *, weather: dict | None = None,
        initial: InitialState | None = None, soc_initial: float | None = None) -> ThermalResult:
    """Run the thermal layer over a drive trace.

    Parameters
    ----------
    trace : evtms.model.powertrain.DriveTrace
        1 Hz powertrain trace (speed, battery power, motor heat).
    scenario : evtms.Scenario
        Season, boundary conditions and WHR strategy.  Its ambient, sun and relative humidity hold for the
        whole run unless ``weather`` gives them per step.
    thermal : ThermalConfig or mapping, optional
        Parameter overrides.
    weather : mapping of str to array_like, optional
        Any of :data:`WEATHER_KEYS`, one value per trace sample (or a scalar); what it leaves out comes
        from the scenario.  A humidity ratio makes the run humid even if the scenario has no relative
        humidity.
    initial : InitialState, optional
        Where the run starts (default: cold-soaked at the first step's ambient and humidity).
    soc_initial : float, optional
        State of charge at the start (default: the top of the trace's window).

    Returns
    -------
    ThermalResult
    """
    cfg = thermal if isinstance(thermal, ThermalConfig) else ThermalConfig.from_mapping(thermal)
    consts, drive, conditions = prepare(trace, scenario, cfg, weather=weather, initial=initial,
                                        soc_initial=soc_initial)
    time_s = drive.time_seconds
    out = _OUTPUTS.empty((time_s.shape[0], _N_COLUMNS))  # a step's record is contiguous (written in one stream)
    pid = np.empty((2, PID_STATE_SIZE))
    integrals, red, totals = np.empty(_N_COLUMNS), np.empty(_N_REDUCTIONS), np.empty(len(RUN_TOTALS))
    key = _reference_key(trace, scenario, weather, consts, conditions)
    known = _REFERENCES.get(key)
    passive = np.empty((2, time_s.shape[0] if known is None else 0))  # with a known reference: not written
    ctl = cfg.control
    _run_one(drive, conditions, consts, float(trace.soc_min), ctl.temp_cabin_setpoint_celsius,
             ctl.temp_cabin_comfort_band_kelvin, ctl.time_comfort_grace_seconds, ctl.temp_battery_window_min_celsius,
             ctl.temp_battery_window_max_celsius, out, pid, passive, integrals, red, totals, known is None)
    if known is None:
        passive.flags.writeable = False  # shared by the results of every run with this reference
        _REFERENCES.put(key, _Reference(trace, consts.battery, passive, totals[1], totals[4]))
    else:
        passive = known.series
        totals[1], totals[4] = known.energy_chemical_joules, known.index_empty
    integral = dict(zip(COLUMNS, integrals.tolist()))
    summary = summary_from_reductions(dict(zip(REDUCTIONS, red.tolist())), integral, time_s,
                                      scenario.thermal_management_on, conditions.humid_air)
    return ThermalResult(pwr_tms_watts=out[:, _C_TMS], summary=summary, timeseries=dict(zip(COLUMNS, out.T)),
                         soc_no_tms=passive[0], pwr_battery_chemical_no_tms_watts=passive[1], integrals=integral,
                         totals=_totals(totals, integral))


class _Reference(NamedTuple):
    """A drive's reference without thermal management (:func:`passive_battery_run`) and what it pins: the trace
    and the battery constants whose identities its key holds."""

    trace: Any
    battery: Any
    series: np.ndarray  # (2, steps): state of charge, chemical power (W); read-only
    energy_chemical_joules: float
    index_empty: float  # first step below the window's bottom, -1: none


class _LastFew:
    """The last few entries put, by key (thread-safe): the references without thermal management by
    :func:`_reference_key` (a GA's generations, a sweep of controls and the S0 run beside an S1/S2 run share
    theirs: only the drive, the ambient, the pack and its start set it), and the drives' underbody conductances
    (:func:`_battery_air_conductances`)."""

    def __init__(self, size: int = 16):
        self.size, self.items, self.lock = size, collections.OrderedDict(), threading.Lock()

    def get(self, key) -> _Reference | None:
        if key is None:
            return None
        with self.lock:
            found = self.items.get(key)
            if found is not None:
                self.items.move_to_end(key)
            return found

    def put(self, key, reference: _Reference) -> None:
        if key is None:
            return
        with self.lock:
            self.items[key] = reference
            while len(self.items) > self.size:
                self.items.popitem(last=False)


_REFERENCES = _LastFew()
_CONDUCTANCES = _LastFew()


def _battery_air_conductances(trace, speed: np.ndarray, battery: BatteryConstants) -> np.ndarray:
    """The pack's underbody conductance of each step of ``trace`` (read-only, W/K;
    :func:`evtms.components.battery.conductance_air_series`), computed once per trace and pack constants and kept
    (:data:`_CONDUCTANCES` pins both, so their identities in its key are not reused while an entry lives)."""
    key = (id(trace), id(battery))
    hit = _CONDUCTANCES.get(key)
    if hit is not None and hit[2].shape == speed.shape:
        return hit[2]
    series = np.empty(speed.shape[0])
    conductance_air_series(speed, battery, series)
    series.flags.writeable = False
    _CONDUCTANCES.put(key, (trace, battery, series))
    return series


def _reference_key(trace, scenario, weather: dict | None, consts: ThermalConstants, conditions: RunConditions):
    """What a run's reference without thermal management depends on (:func:`passive_battery_run`: the trace's
    time, speed and traction power, the ambient, the battery constants, the pack's start temperature, state of
    charge and energy), or None where the ambient varies per step (``weather``: not cached).  Identities stand
    for the trace and the constants; the cache pins both, so an identity is not reused while its entry lives."""
    if weather and "temp_amb_celsius" in weather:
        return None
    return (id(trace), float(scenario.temp_amb), id(consts.battery), conditions.initial.temp_battery_kelvin,
            conditions.soc_initial, conditions.energy_capacity_joules)


def _totals(row: np.ndarray, integral: dict[str, float]) -> dict[str, float]:
    """A run's :data:`RUN_TOTALS` with ``energy_tms_joules`` and ``energy_battery_chemical_joules``."""
    totals = dict(zip(RUN_TOTALS, row.tolist()))
    totals["energy_tms_joules"] = integral["pwr_tms_watts"]
    totals["energy_battery_chemical_joules"] = integral["pwr_battery_chemical_watts"]
    return totals


def prepare(trace, scenario, cfg: ThermalConfig, *, weather: dict | None = None, initial: InitialState | None = None,
            soc_initial: float | None = None) -> tuple[ThermalConstants, DriveInputs, RunConditions]:
    """The arguments of the compiled loop for one run (see :func:`run` for the parameters):
    ``(constants, drive inputs, run conditions)``; equal configurations and scenario constants share one
    constants record."""
    weather = dict(weather or {})
    unknown = set(weather) - set(WEATHER_KEYS)
    if unknown:
        raise ParameterError(f"weather: unknown key(s) {', '.join(sorted(unknown))}; known: {', '.join(WEATHER_KEYS)}")
    humid = scenario.relative_humidity_percent is not None or "humidity_ratio_amb_kilograms_per_kilogram" in weather
    consts = cached_constants(cfg, float(scenario.absorptivity), float(scenario.transmittance),
                              scenario.battery_policy, humid)
    time_s = np.ascontiguousarray(trace.time_seconds, dtype=float)
    n = time_s.shape[0]
    pressure = float(scenario.pressure_pascals)
    temp_amb = _series(weather.get("temp_amb_celsius", float(scenario.temp_amb)), n, "temp_amb_celsius")
    if "humidity_ratio_amb_kilograms_per_kilogram" in weather:
        w_amb = _series(weather["humidity_ratio_amb_kilograms_per_kilogram"], n,
                        "humidity_ratio_amb_kilograms_per_kilogram")
    elif humid:
        w_amb = humidity_ratio_series(temp_amb, float(scenario.relative_humidity_percent), pressure)
    else:
        w_amb = np.zeros(n)
    speed = np.ascontiguousarray(trace.speed_meters_per_second, dtype=float)
    drive = DriveInputs(
        time_seconds=time_s,
        speed_meters_per_second=speed,
        pwr_battery_traction_watts=np.ascontiguousarray(trace.pwr_battery_watts, dtype=float),
        pwr_motor_heat_watts=np.ascontiguousarray(trace.pwr_motor_heat_watts, dtype=float),
        temp_amb_celsius=temp_amb,
        solar_direct_watts_per_square_meter=_series(
            weather.get("solar_direct_watts_per_square_meter", float(scenario.solar_direct)), n,
            "solar_direct_watts_per_square_meter"),
        solar_diffuse_watts_per_square_meter=_series(
            weather.get("solar_diffuse_watts_per_square_meter", float(scenario.solar_diffuse)), n,
            "solar_diffuse_watts_per_square_meter"),
        humidity_ratio_amb_kilograms_per_kilogram=w_amb,
        conductance_battery_air_watts_per_kelvin=_battery_air_conductances(trace, speed, consts.battery))
    if initial is None:
        initial = initial_state_soaked(temp_amb[0], w_amb[0])
    conditions = RunConditions(
        initial=InitialState(*(float(v) for v in initial)), humid_air=bool(humid), pressure_pascals=pressure,
        occupants=int(scenario.occupants),
        thermal_management_on=bool(scenario.thermal_management_on), whr_strategy=_STRATEGIES[scenario.whr],
        temp_whr_on_kelvin=(scenario.temp_whr_on_celsius or 0.0) + KELVIN,
        temp_whr_off_kelvin=(scenario.temp_whr_off_celsius or 0.0) + KELVIN,
        q_whr_set_watts=float(scenario.q_whr_watts or 0.0),
        energy_capacity_joules=float(trace.energy_capacity_joules),
        soc_initial=float(trace.soc_max if soc_initial is None else soc_initial))
    return consts, drive, conditions


def humidity_ratio_series(temp_amb_celsius: np.ndarray, relative_humidity_percent: float,
                          pressure_pascals: float) -> np.ndarray:
    """Ambient humidity ratio of each step at a constant relative humidity (kg/kg)."""
    temps, index = np.unique(np.asarray(temp_amb_celsius, dtype=float), return_inverse=True)
    values = np.array([humidity_ratio_kilograms_per_kilogram(float(t), relative_humidity_percent / 100.0,
                                                             pressure_pascals) for t in temps])
    return np.ascontiguousarray(values[index.reshape(-1)])


def final_state(timeseries: dict[str, np.ndarray]) -> InitialState:
    """The state a run ended in, as the :class:`InitialState` of the next one (the exchanger mass and the
    controllers start afresh)."""
    def last(name, offset=KELVIN):
        return float(timeseries[name][-1]) + offset
    return InitialState(
        temp_cabin_kelvin=last("temp_cabin_celsius"), temp_shell_kelvin=last("temp_shell_celsius"),
        temp_interior_kelvin=last("temp_interior_celsius"), temp_battery_kelvin=last("temp_battery_celsius"),
        temp_motor_kelvin=last("temp_motor_celsius"),
        temp_battery_coolant_kelvin=last("temp_battery_coolant_celsius"),
        humidity_ratio_cabin_kilograms_per_kilogram=last("humidity_ratio_cabin_kilograms_per_kilogram", 0.0),
        mass_frost_kilograms=last("mass_frost_kilograms", 0.0))


@njit
def time_integrals(values, time_s):
    """Time integral of each row of ``values`` over the sample times, ``sum_i v[i] (t[i] - t[i-1])``.

    The value at a sample holds over the step that ends there (the loop's
    explicit steps); the first sample carries no time.  Each row is summed in
    step order (all rows of a step at once, :func:`_integrate_columns` of the transpose).
    """
    out = np.zeros(values.shape[0])
    _integrate_columns(values.T, time_s, out)
    return out


@njit
def _time_integral(values, time_s):
    """:func:`time_integrals` of one series (1-D ``values``), the same sum."""
    acc = 0.0
    for i in range(1, time_s.shape[0]):
        acc += values[i] * (time_s[i] - time_s[i - 1])
    return acc


@njit
def _integrate_columns(out, time_s, result):
    """:func:`time_integrals` of each column of ``out[step, column]`` into ``result`` (no allocation): each column
    summed in step order, all columns of a step at once (a step's row is contiguous, so the sums of neighbouring
    columns run side by side in vector registers)."""
    rows, columns = time_s.shape[0], out.shape[1]
    for k in range(columns):
        result[k] = 0.0
    for i in range(1, rows):
        dt = time_s[i] - time_s[i - 1]
        for k in range(columns):
            result[k] += out[i, k] * dt


_MODES = {"idle": MODE_IDLE, "heating": MODE_HEATING, "cooling": MODE_COOLING, "ventilation": MODE_VENTILATION}


def tms_power_averages(avg: Callable[[str], float]) -> dict[str, float]:
    """Mean TMS power per component and their ``total`` (W), from ``avg(column) -> mean of the column``."""
    pwr = {c: avg(f"pwr_{c}_watts") for c in TMS_POWER_COMPONENTS}
    pwr["total"] = sum(pwr.values())
    return pwr


def comfort_excess_kelvin(temp_cabin_celsius: np.ndarray, ctl: ControlParameters) -> np.ndarray:
    """How far the cabin air is outside set point ± comfort band (K; 0 inside the band)."""
    return np.maximum(np.abs(temp_cabin_celsius - ctl.temp_cabin_setpoint_celsius)
                      - ctl.temp_cabin_comfort_band_kelvin, 0.0)


def kelvin_hours(excess_kelvin: np.ndarray, dt_seconds: np.ndarray) -> float:
    """Time integral of a temperature excess, in K h (``unmet_cabin_kelvin_hours``)."""
    return float(np.sum(excess_kelvin * dt_seconds) / 3600.0)


#: What a summary reads from a run's time series besides the column integrals (:func:`_reductions`), in order.
REDUCTIONS = ("temp_final_cabin_celsius", "temp_final_battery_celsius", "temp_final_motor_celsius",
              "temp_cabin_min_celsius", "temp_cabin_max_celsius", "temp_motor_max_celsius", "index_setpoint",
              "time_regen_limited_seconds", "time_discharge_limited_seconds", "time_cabin_outside_band_seconds",
              "unmet_cabin_kelvin_hours", "time_battery_outside_window_seconds", "cabin_mode_idle_seconds",
              "cabin_mode_heating_seconds", "cabin_mode_cooling_seconds", "cabin_mode_ventilation_seconds",
              "defrost_cycles")
_C = {name: COLUMNS.index(name) for name in ("temp_cabin_celsius", "temp_battery_celsius", "temp_motor_celsius",
                                              "pwr_regen_refused_watts", "pwr_discharge_unmet_watts", "cabin_mode",
                                              "pwr_defrost_watts")}
_CAB, _BAT, _MOT = _C["temp_cabin_celsius"], _C["temp_battery_celsius"], _C["temp_motor_celsius"]
_REGEN, _UNMET, _MODE, _DEFROST = (_C["pwr_regen_refused_watts"], _C["pwr_discharge_unmet_watts"], _C["cabin_mode"],
                                   _C["pwr_defrost_watts"])
_N_COLUMNS = len(COLUMNS)
_N_REDUCTIONS = len(REDUCTIONS)


def _reductions_numpy(ts: dict[str, np.ndarray], time_s, ctl: ControlParameters) -> dict[str, float]:
    """:data:`REDUCTIONS` of one run's time series in NumPy: the reference the compiled :func:`_reductions`
    (which :func:`run` and :func:`run_many` use) is tested against."""
    dt = np.diff(time_s, prepend=time_s[0])
    cab = ts["temp_cabin_celsius"]
    bat = ts["temp_battery_celsius"]
    after = time_s >= time_s[0] + 10.0
    near = np.flatnonzero(np.abs(cab - ctl.temp_cabin_setpoint_celsius) <= ctl.temp_cabin_comfort_band_kelvin)
    # comfort after the grace period: time outside set point +- band, and the kelvin-hours beyond the band
    graced = time_s >= time_s[0] + ctl.time_comfort_grace_seconds
    excess = comfort_excess_kelvin(cab, ctl)
    outside_window = (bat < ctl.temp_battery_window_min_celsius) | (bat > ctl.temp_battery_window_max_celsius)
    mode = ts["cabin_mode"]
    defrost = ts["pwr_defrost_watts"] > 0.0
    red = {
        "temp_final_cabin_celsius": float(cab[-1]), "temp_final_battery_celsius": float(bat[-1]),
        "temp_final_motor_celsius": float(ts["temp_motor_celsius"][-1]),
        "temp_cabin_min_celsius": float(np.min(cab[after])) if after.any() else float(cab.min()),
        "temp_cabin_max_celsius": float(np.max(cab[after])) if after.any() else float(cab.max()),
        "temp_motor_max_celsius": float(np.max(ts["temp_motor_celsius"])),
        "index_setpoint": float(near[0]) if near.size else -1.0,
        "time_regen_limited_seconds": float(np.sum(dt[ts["pwr_regen_refused_watts"] > 0.0])),
        "time_discharge_limited_seconds": float(np.sum(dt[ts["pwr_discharge_unmet_watts"] > 0.0])),
        "time_cabin_outside_band_seconds": float(np.sum(dt[graced & (excess > 0.0)])),
        "unmet_cabin_kelvin_hours": kelvin_hours(excess[graced], dt[graced]),
        "time_battery_outside_window_seconds": float(np.sum(dt[outside_window])),
        **{f"cabin_mode_{k}_seconds": float(np.sum(dt[mode == v])) for k, v in _MODES.items()},
        "defrost_cycles": float(np.count_nonzero(np.diff(defrost.astype(np.int8)) > 0) + defrost[0]),
    }
    return red


@njit
def _reductions(out, time_s, setpoint_celsius, band_kelvin, grace_seconds, window_min_celsius, window_max_celsius,
                red):
    """:data:`REDUCTIONS` of one run's time series ``out[step, column]`` into ``red`` (the compiled twin of
    :func:`_reductions_numpy`: the same sums, in step order)."""
    n = time_s.shape[0]
    t0 = time_s[0]
    red[:] = 0.0
    red[0] = out[n - 1, _CAB]
    red[1] = out[n - 1, _BAT]
    red[2] = out[n - 1, _MOT]
    cab_min = math.inf
    cab_max = -math.inf
    any_after = False
    mot_max = -math.inf
    near = -1
    defrost_prev = False
    for i in range(n):
        dt = time_s[i] - time_s[i - 1] if i > 0 else 0.0
        cab = out[i, _CAB]
        bat = out[i, _BAT]
        if time_s[i] >= t0 + 10.0:
            any_after = True
            cab_min = min(cab_min, cab)
            cab_max = max(cab_max, cab)
        mot_max = max(mot_max, out[i, _MOT])
        if near < 0 and abs(cab - setpoint_celsius) <= band_kelvin:
            near = i
        if out[i, _REGEN] > 0.0:
            red[7] += dt
        if out[i, _UNMET] > 0.0:
            red[8] += dt
        if time_s[i] >= t0 + grace_seconds:
            excess = max(abs(cab - setpoint_celsius) - band_kelvin, 0.0)
            if excess > 0.0:
                red[9] += dt
            red[10] += excess * dt
        if bat < window_min_celsius or bat > window_max_celsius:
            red[11] += dt
        mode = out[i, _MODE]
        if mode == MODE_IDLE:
            red[12] += dt
        elif mode == MODE_HEATING:
            red[13] += dt
        elif mode == MODE_COOLING:
            red[14] += dt
        elif mode == MODE_VENTILATION:
            red[15] += dt
        defrost = out[i, _DEFROST] > 0.0
        if defrost and (i == 0 or not defrost_prev):
            red[16] += 1.0
        defrost_prev = defrost
    if not any_after:
        for i in range(n):
            cab_min = min(cab_min, out[i, _CAB])
            cab_max = max(cab_max, out[i, _CAB])
    red[3] = cab_min
    red[4] = cab_max
    red[5] = mot_max
    red[6] = float(near)
    red[10] /= 3600.0


def summary_from_reductions(red: dict[str, float], integral: dict[str, float], time_s, active: bool,
                            humid: bool = False) -> dict[str, Any]:
    """The thermal layer's summary entries from a run's :data:`REDUCTIONS` and column integrals."""
    duration = float(time_s[-1] - time_s[0]) or 1.0

    def avg(name):
        return integral[name] / duration

    pwr = tms_power_averages(avg)
    loads = {t: avg(f"load_{t}_watts") for t in CABIN_LOAD_TERMS}
    loads["total"] = sum(loads.values())
    near = int(red["index_setpoint"])
    return {
        "pwr_tms_avg_watts": pwr,
        "pwr_heat_pump_avg_watts": sum(pwr[c] for c in HEAT_PUMP_POWER_COMPONENTS),
        "load_cabin_avg_watts": loads,
        "temp_final_celsius": {"cabin": red["temp_final_cabin_celsius"], "battery": red["temp_final_battery_celsius"],
                               "motor": red["temp_final_motor_celsius"]},
        "temp_cabin_min_celsius": red["temp_cabin_min_celsius"],
        "temp_cabin_max_celsius": red["temp_cabin_max_celsius"],
        "temp_motor_max_celsius": red["temp_motor_max_celsius"],
        "time_to_setpoint_seconds": float(time_s[near] - time_s[0]) if (active and near >= 0) else None,
        "whr_active_seconds": integral["whr_active"],
        "heat_pump_limited_seconds": integral["heat_pump_limited"],
        "capacity_limited_seconds": integral["capacity_limited"],
        "energy_backup_heater_joules": integral["pwr_backup_heater_watts"],
        "energy_battery_loss_joules": integral["pwr_battery_loss_watts"],
        "energy_regen_refused_joules": integral["pwr_regen_refused_watts"],
        "energy_discharge_unmet_joules": integral["pwr_discharge_unmet_watts"],
        "time_regen_limited_seconds": red["time_regen_limited_seconds"],
        "time_discharge_limited_seconds": red["time_discharge_limited_seconds"],
        "time_cabin_outside_band_seconds": red["time_cabin_outside_band_seconds"] if active else None,
        "unmet_cabin_kelvin_hours": red["unmet_cabin_kelvin_hours"] if active else None,
        "time_battery_outside_window_seconds": red["time_battery_outside_window_seconds"],
        "cabin_mode_seconds": {k: red[f"cabin_mode_{k}_seconds"] for k in _MODES},
        "humid_air": bool(humid),
        "load_cabin_latent_avg_watts": avg("load_cabin_latent_watts"),
        "mass_condensate_kilograms": integral["mass_flow_condensate_kilograms_per_second"],
        "energy_defrost_joules": integral["pwr_defrost_watts"],
        "defrost_cycles": int(red["defrost_cycles"]),
        "time_fog_risk_seconds": integral["fog_risk"],
    }


#: What :func:`run_many` computes per run besides the reductions: traction energy, chemical energy without the
#: TMS, the last state of charge, the first step below the window's bottom with and without the TMS (-1: none).
RUN_TOTALS = ("energy_traction_joules", "energy_battery_chemical_no_tms_joules", "soc_last", "index_empty",
              "index_empty_no_tms")


@njit(nogil=True)
def _loop_many(runs, offsets, lengths, drive_at, reference, time_s, speed, p_trac, q_mot, amb, sun_dir, sun_dif, w_amb,
               g_bat_air, initial, flags, values, soc_min,
               setpoint_celsius, band_kelvin, grace_seconds, window_min_celsius, window_max_celsius, consts, out,
               work, integrals, red, totals):
    """:func:`_loop` over the runs ``runs`` of a batch sharing ``consts``, without the interpreter lock (so
    threads run disjoint ``runs`` of one batch on several cores at once).

    Run ``j`` has ``lengths[j]`` steps, its drive samples ``drive_at[j]:drive_at[j] + lengths[j]`` of the
    concatenated drive arrays (runs with the same drive share them); its
    :class:`RunConditions` are ``initial[j]`` (:class:`InitialState`), ``flags[j]`` (humid, occupants,
    thermal management, WHR strategy) and ``values[j]`` (pressure, WHR on/off temperatures, S2 set point,
    pack energy, initial state of charge).  Its time series go to ``out[offsets[j] * C : (offsets[j] + lengths[j])
    * C]`` (C-ordered ``(steps, len(COLUMNS))``; the run's own place in a buffer of the whole batch, or 0 in a
    thread's scratch buffer when the time series are not kept), its column integrals to ``integrals[j]``, its
    :data:`REDUCTIONS` to ``red[j]`` and its :data:`RUN_TOTALS` to ``totals[j]`` (the reference without thermal
    management only where ``reference[j]``, see :func:`_run_one`); ``work`` (the calling thread's, at least
    ``2 * steps + 2 * PID_STATE_SIZE`` of the longest run) holds each run's reference without thermal management
    and PID states.
    """
    for j in runs:
        n = lengths[j]
        a = drive_at[j]
        b = a + n
        drive = DriveInputs(time_s[a:b], speed[a:b], p_trac[a:b], q_mot[a:b], amb[a:b], sun_dir[a:b], sun_dif[a:b],
                            w_amb[a:b], g_bat_air[a:b])
        ini = initial[j]
        conditions = RunConditions(
            InitialState(ini[0], ini[1], ini[2], ini[3], ini[4], ini[5], ini[6], ini[7]), flags[j, 0] != 0,
            values[j, 0], flags[j, 1], flags[j, 2] != 0, flags[j, 3], values[j, 1], values[j, 2], values[j, 3],
            values[j, 4], values[j, 5])
        o = out[offsets[j] * _N_COLUMNS:(offsets[j] + n) * _N_COLUMNS].reshape((n, _N_COLUMNS))
        pid = work[2 * n:2 * n + 2 * PID_STATE_SIZE].reshape((2, PID_STATE_SIZE))
        _run_one(drive, conditions, consts, soc_min[j], setpoint_celsius, band_kelvin, grace_seconds,
                 window_min_celsius, window_max_celsius, o, pid, work[:2 * n].reshape((2, n)), integrals[j], red[j],
                 totals[j], reference[j])


@njit(nogil=True)
def _run_one(drive, conditions, consts, soc_min, setpoint_celsius, band_kelvin, grace_seconds, window_min_celsius,
             window_max_celsius, out, pid, passive, integrals, red, totals, reference):
    """One run in compiled code: :func:`_loop` into ``out`` (its PID states in ``pid``), its column integrals
    into ``integrals``, its :data:`REDUCTIONS` into ``red``, with ``reference`` the reference without thermal
    management (:func:`passive_battery_run`) into ``passive``, and the run's :data:`RUN_TOTALS` into ``totals``
    (``soc_min``: the bottom of the pack's window; without ``reference`` the caller has the reference's
    ``totals[1]`` and ``totals[4]`` from an earlier run and they are left as they are).  :func:`run` and
    :func:`_loop_many` call it; it allocates nothing, so the cached code needs none of numba's NumPy
    implementations.
    """
    n = drive.time_seconds.shape[0]
    _loop(drive, conditions, consts, out, pid)
    _integrate_columns(out, drive.time_seconds, integrals)
    _reductions(out, drive.time_seconds, setpoint_celsius, band_kelvin, grace_seconds, window_min_celsius,
                window_max_celsius, red)
    totals[0] = _time_integral(drive.pwr_battery_traction_watts, drive.time_seconds)
    totals[2] = out[n - 1, _SOC]
    totals[3] = -1.0
    for i in range(n):
        if out[i, _SOC] < soc_min:
            totals[3] = i
            break
    if reference:
        passive_battery_run(drive, conditions, consts.battery, passive)
        totals[1] = _time_integral(passive[1], drive.time_seconds)
        totals[4] = -1.0
        for i in range(n):
            if passive[0, i] < soc_min:
                totals[4] = i
                break


_HELPERS: list[tuple[int, ThreadPoolExecutor]] = []  # (its threads, the pool): one at most


def _helper_pool(workers: int) -> ThreadPoolExecutor:
    """The threads that help the calling thread through a batch's shares: kept between batches (a thread
    started while another computes may wait milliseconds for a core on a small machine), grown on demand."""
    if _HELPERS and _HELPERS[0][0] >= workers:
        return _HELPERS[0][1]
    if _HELPERS:
        _HELPERS.pop()[1].shutdown(wait=False)
    _HELPERS.append((workers, ThreadPoolExecutor(max_workers=max(1, workers), thread_name_prefix="evtms-batch")))
    return _HELPERS[0][1]


os.register_at_fork(after_in_child=_HELPERS.clear)  # a forked worker has none of its parent's threads


def _default_threads() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not on Linux
        return os.cpu_count() or 1


class BatchRun(NamedTuple):
    """One run of :func:`run_many`: its thermal summary entries, its :data:`RUN_TOTALS` (with
    ``energy_tms_joules`` and ``energy_battery_chemical_joules``) and, if asked for, its time series
    (columns of :data:`COLUMNS`)."""

    summary: dict[str, Any]
    totals: dict[str, float]
    timeseries: dict[str, np.ndarray] | None


def run_many(runs, *, timeseries: bool = False, threads: int | None = None) -> list[BatchRun]:
    """The thermal layer of many runs in compiled batches, parallel across cores.

    Parameters
    ----------
    runs : sequence of (trace, scenario, ThermalConfig)
        As :func:`run` takes them (the scenario's weather, a cold-soaked start, the top of the trace's window).
        Runs that share constants (configuration, shell absorptivity, window transmittance, battery policy,
        humid air) form one group; each group is dealt out to the threads in shares, one compiled call
        (:func:`_loop_many`) per share, and the threads take the shares of every group, longest first.  Runs
        with the same reference without thermal management (the same drive, ambient, battery constants and pack
        start, :func:`_reference_key`) compute it once, or not at all when an earlier run did.
    timeseries : bool
        Also return each run's time series (views of its group's buffer); without them every thread reuses
        one scratch buffer of the longest run.
    threads : int, optional
        Threads running the compiled calls (default: the cores this process may use; 1 runs them in the
        calling thread).

    Returns
    -------
    list of BatchRun
        In the order of ``runs``; the summaries equal :func:`run`'s (sums in step order, so to round-off).
    """
    prepared = [(prepare(trace, scenario, cfg), scenario, cfg) for trace, scenario, cfg in runs]
    if not prepared:
        return []
    members_of: dict[int, list[int]] = {}
    for k, ((consts, _, _), _, _) in enumerate(prepared):
        members_of.setdefault(id(consts), []).append(k)  # one constants record per equal key (cached_constants)
    n_threads = max(1, min(int(threads or _default_threads()), len(prepared)))
    longest = max(p[0][1].time_seconds.shape[0] for p in prepared)
    groups = [_BatchGroup(members, [prepared[k] for k in members], [runs[k][0] for k in members], timeseries)
              for members in members_of.values()]
    tasks = []  # (steps, group, share of the group's runs)
    for g in groups:
        order = np.argsort(-g.lengths, kind="stable")  # longest first, dealt round-robin
        for t in range(min(n_threads, len(order))):
            share = np.ascontiguousarray(order[t::n_threads], dtype=np.int64)
            tasks.append((int(g.lengths[share].sum()), g, share))
    tasks.sort(key=lambda task: -task[0])
    local = threading.local()

    def work(group: _BatchGroup, share: np.ndarray) -> None:
        buffers = getattr(local, "buffers", None)
        if buffers is None:  # this thread's: its runs' references and PID states, and time series not kept
            buffers = local.buffers = (np.empty(2 * longest + 2 * PID_STATE_SIZE),
                                       None if timeseries else np.empty(_N_COLUMNS * longest))
        group.run(share, group.out if timeseries else buffers[1], buffers[0])

    pending = collections.deque(tasks)

    def drain() -> None:  # take the longest share left until none is
        while True:
            try:
                _, g, share = pending.popleft()
            except IndexError:
                return
            work(g, share)

    helpers = [_helper_pool(n_threads - 1).submit(drain) for _ in range(n_threads - 1)]
    try:
        drain()  # the calling thread takes shares too
    finally:
        wait(helpers)  # no helper still writes into the batch's buffers when this returns or raises
    for f in helpers:
        f.result()
    results: list[BatchRun | None] = [None] * len(prepared)
    for g in groups:
        g.share_references()
        for row, k in enumerate(g.members):
            results[k] = g.result(row)
    return results  # type: ignore[return-value]


def _series_key(a: np.ndarray):
    """What tells a drive series from another: its value and length when it is constant (the weather of a
    scenario without a weather series), else the array itself."""
    if a.shape[0] and a[0] == a[-1] and bool(np.all(a == a[0])):
        return float(a[0]), a.shape[0]
    return id(a)


def _distinct_drives(drives: list[DriveInputs]) -> tuple[np.ndarray, list[np.ndarray]]:
    """Each distinct drive of a batch once (a GA's runs share one): the start of each run's drive in the
    concatenated arrays, and the arrays (one per :class:`DriveInputs` field)."""
    at = np.empty(len(drives), dtype=np.int64)
    first: dict[tuple, int] = {}
    kept: list[DriveInputs] = []
    end = 0
    for j, drive in enumerate(drives):
        key = tuple(_series_key(a) for a in drive)
        if key not in first:
            first[key] = end
            kept.append(drive)
            end += drive.time_seconds.shape[0]
        at[j] = first[key]
    return at, [np.concatenate([d[f] for d in kept]) for f in range(len(DriveInputs._fields))]


class _BatchGroup:
    """The runs of a batch that share constants, packed as :func:`_loop_many` reads them."""

    def __init__(self, members, items, traces, timeseries: bool):
        self.members = members
        self.items = items
        # the reference without thermal management: computed once per distinct key (the first run with it), or
        # known from an earlier run (_REFERENCES)
        self.reference = np.ones(len(items), dtype=np.bool_)
        self.source: dict[int, int] = {}
        self.known: dict[int, _Reference] = {}
        first: dict[Any, int] = {}
        for row, (trace, ((consts_row, _, cond), scenario, _)) in enumerate(zip(traces, items)):
            key = _reference_key(trace, scenario, None, consts_row, cond)
            hit = _REFERENCES.get(key)
            if hit is not None:
                self.known[row] = hit
            elif key in first:
                self.source[row] = first[key]
            else:
                first[key] = row
                continue
            self.reference[row] = False
        consts = items[0][0][0]
        ctl = items[0][2].control
        self.lengths = np.array([p[0][1].time_seconds.shape[0] for p in items], dtype=np.int64)
        self.starts = np.zeros(len(items) + 1, dtype=np.int64)
        np.cumsum(self.lengths, out=self.starts[1:])
        self.drive_at, cat = _distinct_drives([p[0][1] for p in items])
        conds = [p[0][2] for p in items]
        initial = np.array([tuple(c.initial) for c in conds], dtype=float)
        flags = np.array([(int(c.humid_air), c.occupants, int(c.thermal_management_on), c.whr_strategy)
                          for c in conds], dtype=np.int64)
        values = np.array([(c.pressure_pascals, c.temp_whr_on_kelvin, c.temp_whr_off_kelvin, c.q_whr_set_watts,
                            c.energy_capacity_joules, c.soc_initial) for c in conds], dtype=float)
        self.head = (*cat, initial, flags, values, np.array([t.soc_min for t in traces], dtype=float),
                     float(ctl.temp_cabin_setpoint_celsius), float(ctl.temp_cabin_comfort_band_kelvin),
                     float(ctl.time_comfort_grace_seconds), float(ctl.temp_battery_window_min_celsius),
                     float(ctl.temp_battery_window_max_celsius), consts)
        self.integrals = np.empty((len(items), _N_COLUMNS))
        self.red = np.empty((len(items), _N_REDUCTIONS))
        self.totals = np.empty((len(items), len(RUN_TOTALS)))
        if timeseries:  # one buffer of the group, each run in its place
            self.out = np.empty(_N_COLUMNS * int(self.starts[-1]))
            self.offsets = np.ascontiguousarray(self.starts[:-1])
        else:  # each run at the start of its thread's scratch buffer
            self.out = None
            self.offsets = np.zeros(len(items), dtype=np.int64)

    def run(self, share: np.ndarray, out: np.ndarray, work: np.ndarray) -> None:
        _loop_many(share, self.offsets, self.lengths, self.drive_at, self.reference, *self.head, out, work,
                   self.integrals, self.red, self.totals)

    def share_references(self) -> None:
        """After every share ran: the runs that did not compute their reference take it from the run that did
        or from the cache."""
        for row, src in self.source.items():
            self.totals[row, 1], self.totals[row, 4] = self.totals[src, 1], self.totals[src, 4]
        for row, known in self.known.items():
            self.totals[row, 1], self.totals[row, 4] = known.energy_chemical_joules, known.index_empty

    def result(self, row: int) -> BatchRun:
        (_, drive, cond), scenario, _ = self.items[row]
        integral = dict(zip(COLUMNS, self.integrals[row].tolist()))
        summary = summary_from_reductions(dict(zip(REDUCTIONS, self.red[row].tolist())), integral,
                                          drive.time_seconds, scenario.thermal_management_on, cond.humid_air)
        ts = None
        if self.out is not None:
            a, b = int(self.starts[row]), int(self.starts[row + 1])
            ts = dict(zip(COLUMNS, self.out[a * _N_COLUMNS:b * _N_COLUMNS].reshape((b - a, _N_COLUMNS)).T))
        return BatchRun(summary=summary, totals=_totals(self.totals[row], integral), timeseries=ts)
