"""Lumped motor thermal model with coolant loop and radiator, Eqs. (17)-(20).

* Motor: one lumped mass heated by its losses ``Q_mot = P_in - P_out``
  (Eq. 18) and cooled only by the coolant (the paper neglects the contact
  with ambient air), Eq. (17).
* Coolant: massless 50 % ethylene-glycol loop.  Flow path: motor water
  jacket -> waste-heat-recovery (WHR) exchanger (refrigerant evaporator,
  heat extraction ``q_whr`` imposed by the heat pump) -> radiator -> pump ->
  motor.  The loop is solved in quasi-steady state each step.
* Motor jacket, Eq. (19): isothermal wall, LMTD = epsilon-NTU with
  ``eps_m = 1 - exp(-hA_mot / (m_dot c))``.
* Radiator, Eq. (20): cross-flow, both fluids unmixed, epsilon-NTU with
  ``NTU = UA / C_min``, ``Cr = C_min / C_max`` and
  ``eps = 1 - exp[(1/Cr) NTU^0.22 (exp(-Cr NTU^0.78) - 1)]``
  (Incropera et al. 2007, Eq. 11.32); ``UA`` is held constant (air-side
  coefficient not scaled with fan flow).  Ram air is not modelled; add it
  to the fan flow if needed.

Control (:func:`motor_cooling_command`, the ramp every coupled run uses):
the pump and the radiator fan are off (zero flow; the motor only warms up)
until the motor is within ``control_band_kelvin`` (3 K) of its 75 C set
point; over that band both flows rise linearly to their maxima, reached at
the set point, so the motor stays below it.  When WHR is active the caller
runs the pump at least at the WHR flow even when the motor is cold
(:func:`motor_jacket_outlet_kelvin` gives the coolant temperature the WHR
exchanger then sees).

All functions are compiled (:mod:`evtms.core.jit`) and take plain floats.

Closed loop, per step (``C = m_dot c``, ``a = eps_m``, ``b = eps_rad C_min / C``):

    T_out = T_in + a (T_mot - T_in)
    T_w   = T_out - q_whr / C
    T_in  = T_w - b (T_w - T_amb)

which gives ``T_in = [(1-b)(a T_mot - q_whr/C) + b T_amb] / (a + b - a b)``.
"""
from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

from evtms.core.jit import njit
from evtms.components.control import hysteresis
from evtms.components.fluids import FluidParameters, effectiveness
from evtms.core.parameters import ParameterSet, param

__all__ = [
    "MotorParameters",
    "MotorConstants",
    "MotorStep",
    "motor_jacket_outlet_kelvin",
    "motor_parked_step",
    "motor_heat_generation_watts",
    "radiator_effectiveness",
    "motor_step",
    "motor_cooling_command",
    "motor_coolant_available_heat",
    "WasteHeatCommand",
    "waste_heat_command",
]


@dataclasses.dataclass(frozen=True)
class MotorParameters(ParameterSet):
    """Parameters of the motor thermal model (Eqs. 17-20)."""

    mass_motor_kilograms: float = param(
        60.0, plausible=(40.0, 90.0), unit="kg", bounds=(1.0, 500.0),
        source="engineering estimate: stator, rotor and housing of the ~200 kW Model 3 rear PMSRM "
               "(complete drive unit with gearbox and inverter ~90 kg)"
               "; plausible range: thermally coupled share of the drive unit; covers the heat capacity's uncertainty "
               "(specific heat held)")
    specific_heat_motor_joules_per_kilogram_kelvin: float = param(
        600.0, unit="J/(kg K)", bounds=(200.0, 2000.0),
        source="mass-weighted mix: electrical steel 460, copper 385, aluminium housing 900 J/(kg K) "
               "(Incropera et al. 2007, Table A.1), ~40% Al")
    conductance_jacket_watts_per_kelvin: float = param(
        250.0, plausible=(125.0, 500.0), unit="W/K", bounds=(1.0, 10000.0),
        source="engineering estimate: water jacket h ~1500 W/(m2 K) x 0.17 m2 wetted area (h_mot,cool A_mot,cool, Eq. "
               "19)"
               "; plausible range: jacket h and wetted area each uncertain by ~40 %")
    conductance_radiator_watts_per_kelvin: float = param(
        600.0, plausible=(400.0, 900.0), unit="W/K", bounds=(1.0, 20000.0),
        source="engineering estimate: compact automotive radiator rejecting ~20 kW at 50 K ITD with fan (UA, Eq. 20)"
               "; plausible range: radiator size class +-40 %")
    temp_setpoint_kelvin: float = param(
        348.15, unit="K", bounds=(273.15, 423.15), source="Zhao et al. 2025: motor set point 75 C")
    control_band_kelvin: float = param(
        3.0, plausible=(1.0, 6.0), unit="K", bounds=(0.1, 50.0),
        source="engineering estimate: radiator fan and pump ramp over the last 3 K below the 75 C set point, "
               "so the motor stays below it"
               "; plausible range: ramp width of a fan/pump controller, 1-6 K")
    mass_flow_coolant_max_kilograms_per_second: float = param(
        0.2, plausible=(0.12, 0.3), unit="kg/s", bounds=(0.0, 2.0),
        source="engineering estimate: ~11 L/min of 50% EG, typical drive-unit loop"
               "; plausible range: 7-17 L/min drive-unit loops")
    mass_flow_radiator_air_max_kilograms_per_second: float = param(
        0.6, plausible=(0.4, 0.9), unit="kg/s", bounds=(0.0, 5.0),
        source="engineering estimate: radiator fan ~0.5 m3/s"
               "; plausible range: radiator fan 0.35-0.75 m3/s")
    conductance_parked_watts_per_kelvin: float = param(
        8.0, plausible=(3.0, 20.0), unit="W/K", bounds=(0.0, 200.0),
        source="engineering estimate: natural convection and radiation from the drive unit's ~1 m2 housing and its "
               "coolant loop to still air, 5-10 W/(m2 K) (Incropera et al. 2007, ch. 9); used only while the car is "
               "parked (the paper's Eqs. 17-20 have no path to the air without coolant flow); plausible range: "
               "0.5-2 m2 at 4-10 W/(m2 K)")

    def constants(self, fluids: FluidParameters | None = None) -> "MotorConstants":
        """Derived constants for the step functions, computed once (fluids: default :class:`FluidParameters`)."""
        fluids = fluids or FluidParameters()
        return MotorConstants(
            capacitance=self.mass_motor_kilograms * self.specific_heat_motor_joules_per_kilogram_kelvin,
            conductance_jacket=self.conductance_jacket_watts_per_kelvin,
            conductance_radiator=self.conductance_radiator_watts_per_kelvin,
            specific_heat_coolant=fluids.specific_heat_coolant_joules_per_kilogram_kelvin,
            specific_heat_air=fluids.specific_heat_air_joules_per_kilogram_kelvin,
            temp_setpoint=self.temp_setpoint_kelvin,
            control_band=self.control_band_kelvin,
            mass_flow_coolant_max=self.mass_flow_coolant_max_kilograms_per_second,
            mass_flow_air_max=self.mass_flow_radiator_air_max_kilograms_per_second,
            conductance_parked=self.conductance_parked_watts_per_kelvin,
        )


class MotorStep(NamedTuple):
    """Result of :func:`motor_step` (K and W)."""

    temp_motor_kelvin: float
    q_to_coolant_watts: float  # Eq. (19), motor -> coolant
    q_radiator_watts: float  # Eq. (20), coolant -> air
    q_whr_watts: float  # recovered by the refrigerant
    temp_coolant_out_motor_kelvin: float


class MotorConstants(NamedTuple):
    """Derived motor constants (SI)."""

    capacitance: float  # m_mot c_mot, J/K
    conductance_jacket: float  # h_mot,cool A_mot,cool, W/K
    conductance_radiator: float  # h_rad,air A_rad, W/K
    specific_heat_coolant: float
    specific_heat_air: float
    temp_setpoint: float
    control_band: float
    mass_flow_coolant_max: float
    mass_flow_air_max: float
    conductance_parked: float  # drive unit to still air while parked, W/K


@njit
def motor_heat_generation_watts(pwr_motor_in_watts, pwr_motor_out_watts):
    """Motor losses, Eq. (18): ``Q_mot = P_in - P_out``.

    With signed powers (electrical input and mechanical output, both
    negative in regeneration) the difference is the loss in either
    direction; negative results from inconsistent inputs are clipped to 0.
    """
    q = pwr_motor_in_watts - pwr_motor_out_watts
    return q if q > 0.0 else 0.0


@njit
def radiator_effectiveness(c_coolant_w_per_k, c_air_w_per_k, ua_w_per_k):
    """Cross-flow (both unmixed) effectiveness and ``C_min``, Eq. (20).

    Returns
    -------
    tuple of float
        ``(eps, c_min)``; ``(0, 0)`` when either stream has no flow.
    """
    if c_coolant_w_per_k <= 0.0 or c_air_w_per_k <= 0.0:
        return 0.0, 0.0
    if c_coolant_w_per_k < c_air_w_per_k:
        c_min, c_max = c_coolant_w_per_k, c_air_w_per_k
    else:
        c_min, c_max = c_air_w_per_k, c_coolant_w_per_k
    ntu = ua_w_per_k / c_min
    cr = c_min / c_max
    if cr < 1e-9:
        return 1.0 - math.exp(-ntu), c_min
    eps = 1.0 - math.exp((ntu ** 0.22) * (math.exp(-cr * ntu ** 0.78) - 1.0) / cr)
    return eps, c_min


@njit
def motor_step(temp_motor_k, q_motor_watts, temp_amb_k, mass_flow_coolant_kgps,
               mass_flow_radiator_air_kgps, q_whr_watts, dt_s, const):
    """Advance the motor temperature by one step, Eqs. (17)-(20).

    Parameters
    ----------
    temp_motor_k : float
        Motor temperature at the start of the step, K.
    q_motor_watts : float
        Motor losses, W (Eq. 18).
    temp_amb_k : float
        Air temperature at the radiator inlet, K.
    mass_flow_coolant_kgps : float
        Coolant flow, kg/s (0 = pump off: no heat leaves the motor).
    mass_flow_radiator_air_kgps : float
        Radiator air flow, kg/s (0 = fan off: no radiator heat).
    q_whr_watts : float
        Heat extracted by the refrigerant in the WHR exchanger, W (>= 0;
        ignored without coolant flow).  Limit it with
        :func:`motor_coolant_available_heat`.
    dt_s : float
        Time step, s.
    const : MotorConstants

    Returns
    -------
    MotorStep
        ``(temp_motor_kelvin, q_to_coolant_watts, q_radiator_watts,
        q_whr_watts, temp_coolant_out_motor_kelvin)``: heat from the motor
        into the coolant, heat rejected by the radiator to the air, heat
        actually recovered, and the coolant temperature leaving the motor
        jacket (the WHR exchanger inlet).  ``q_to_coolant = q_whr +
        q_radiator`` and ``C (T_new - T) = (q_motor - q_to_coolant) dt``.
    """
    cap, g_jacket, ua_rad = const.capacitance, const.conductance_jacket, const.conductance_radiator
    cp_c, cp_a = const.specific_heat_coolant, const.specific_heat_air
    if mass_flow_coolant_kgps <= 0.0:
        t_new = temp_motor_k + q_motor_watts * dt_s / cap
        return MotorStep(t_new, 0.0, 0.0, 0.0, temp_motor_k)
    c = mass_flow_coolant_kgps * cp_c
    a = effectiveness(g_jacket, c)
    q_whr = q_whr_watts if q_whr_watts > 0.0 else 0.0
    c_air = mass_flow_radiator_air_kgps * cp_a
    if c_air > 0.0:
        eps_r, c_min = radiator_effectiveness(c, c_air, ua_rad)
        b = eps_r * c_min / c
    else:
        b = 0.0
    t_in = ((1.0 - b) * (a * temp_motor_k - q_whr / c) + b * temp_amb_k) / (a + b - a * b)
    q_coolant = c * a * (temp_motor_k - t_in)
    t_out = t_in + q_coolant / c
    t_w = t_out - q_whr / c
    q_rad = c * b * (t_w - temp_amb_k)
    t_new = temp_motor_k + (q_motor_watts - q_coolant) * dt_s / cap
    return MotorStep(t_new, q_coolant, q_rad, q_whr, t_out)


@njit
def motor_parked_step(temp_motor_k, temp_amb_k, dt_s, const):
    """Motor temperature after ``dt_s`` of a parked car: the drive unit relaxes to the air by natural convection,
    ``C dT/dt = -UA_parked (T - T_amb)``, integrated exactly over the step (stable at any step)."""
    return temp_amb_k + (temp_motor_k - temp_amb_k) * math.exp(-const.conductance_parked * dt_s / const.capacitance)


@njit
def motor_cooling_command(temp_motor_k, const):
    """Coolant and radiator-air flows of the motor loop (set-point ramp).

    Off (zero flows) until the motor is within ``control_band`` of
    ``temp_setpoint`` (75 C); over that band both flows rise linearly with
    ``(T - (T_set - band)) / band`` and reach their maxima at the set point.

    Returns
    -------
    tuple of float
        ``(mass_flow_coolant_kgps, mass_flow_radiator_air_kgps)``.
    """
    start = const.temp_setpoint - const.control_band
    if not temp_motor_k > start:
        return 0.0, 0.0
    x = (temp_motor_k - start) / const.control_band
    if x > 1.0:
        x = 1.0
    return x * const.mass_flow_coolant_max, x * const.mass_flow_air_max


@njit
def motor_jacket_outlet_kelvin(temp_motor_k, q_whr_watts, mass_flow_coolant_kgps, const):
    """Coolant temperature leaving the motor jacket while the WHR exchanger takes ``q_whr``.

    With the radiator bypassed, the massless loop (jacket effectiveness
    ``a``, Eq. 19) in steady state gives ``T_out = T_mot - q_whr (1/a - 1) / C``
    with ``C = m_dot c``.  The co-simulation evaluates it with the previous
    step's recovered heat (the loop has no mass to carry the state).
    """
    c = mass_flow_coolant_kgps * const.specific_heat_coolant
    a = effectiveness(const.conductance_jacket, c)
    return temp_motor_k - q_whr_watts * (1.0 / a - 1.0) / c


@njit
def motor_coolant_available_heat(temp_motor_k, temp_refrigerant_k, mass_flow_coolant_kgps,
                                 effectiveness_whr, const):
    """Largest heat the WHR exchanger can take from the motor loop (steady).

    With the radiator bypassed (fan off), the motor jacket (effectiveness
    ``a``) and the WHR exchanger (effectiveness ``e`` on the coolant side,
    refrigerant at ``T_r``) are in series on one massless loop, so

        q_max = m_dot c (T_mot - T_r) / (1/e + 1/a - 1).

    Parameters
    ----------
    temp_motor_k : float
        Motor temperature, K.
    temp_refrigerant_k : float
        Evaporating refrigerant temperature, K.
    mass_flow_coolant_kgps : float
        Coolant flow, kg/s.
    effectiveness_whr : float
        Coolant-side effectiveness of the WHR exchanger, (0, 1].
    const : MotorConstants

    Returns
    -------
    float
        Recoverable heat, W (0 if the motor is not warmer than the refrigerant
        or there is no flow).
    """
    if mass_flow_coolant_kgps <= 0.0 or effectiveness_whr <= 0.0 or temp_motor_k <= temp_refrigerant_k:
        return 0.0
    c = mass_flow_coolant_kgps * const.specific_heat_coolant
    a = effectiveness(const.conductance_jacket, c)
    return c * (temp_motor_k - temp_refrigerant_k) / (1.0 / effectiveness_whr + 1.0 / a - 1.0)


class WasteHeatCommand(NamedTuple):
    """Result of :func:`waste_heat_command`."""

    whr_on: bool  # the strategy's switch state (S1 hysteresis, S2 always)
    recovering: bool  # recovery feeds the heat pump this step
    mass_flow_coolant_kgps: float
    temp_coolant_whr_k: float  # coolant entering the WHR exchanger


@njit
def waste_heat_command(strategy, whr_on, cabin_heating, temp_motor_k, temp_on_k, temp_off_k, q_whr_prev_watts,
                       mass_flow_coolant_kgps, mass_flow_whr_kgps, const):
    """Motor waste-heat recovery for one step (paper, "WHR mode definition").

    S1 (``strategy`` 1) switches on at ``T_on`` and off at ``T_off``
    (:func:`evtms.components.control.hysteresis`); S2 (2) is always on; S0 (0) never.
    Recovery feeds the heat pump only while it heats the cabin; the motor
    pump then runs at least at ``mass_flow_whr_kgps`` and the exchanger sees
    the jacket outlet temperature with the previous step's recovered heat
    (:func:`motor_jacket_outlet_kelvin`).

    Returns
    -------
    WasteHeatCommand
    """
    if strategy == 1:
        whr_on = hysteresis(whr_on, temp_motor_k, temp_off_k, temp_on_k, True)
    elif strategy == 2:
        whr_on = True
    if not (cabin_heating and whr_on):
        return WasteHeatCommand(whr_on, False, mass_flow_coolant_kgps, temp_motor_k)
    m = max(mass_flow_coolant_kgps, mass_flow_whr_kgps)
    return WasteHeatCommand(whr_on, True, m, motor_jacket_outlet_kelvin(temp_motor_k, q_whr_prev_watts, m, const))
