"""Control elements shared by the cabin, battery, motor and heat-pump loops.

* :func:`pid_update` - a discrete positional PID: output limits,
  anti-windup by conditional integration (the integrator is frozen while
  the output is saturated and the error would drive it further into
  saturation, and the integral is kept inside the output range),
  derivative on the measurement (no kick on set-point steps) with an
  optional first-order filter, direct or reverse action.  :class:`PID`
  wraps it for Python use; :func:`pid_limit_output` and
  :func:`pid_hold_integral` keep the integral where the plant follows.
* :func:`hysteresis` - a two-threshold on/off switch, used for the battery
  PTC heater and the S1 waste-heat-recovery valve.
* :class:`ControlParameters` - set points, actuator ranges, gains and
  timers of the thermal management system.

Cycling bound.  The cabin climate controller holds every mode for at least
``time_mode_dwell_seconds`` (120 s) and, for the compressor, heating or
cooling for at least ``time_conditioning_on_min_seconds`` (120 s) and off for
at least ``time_conditioning_off_min_seconds`` (180 s) before it starts a
cabin mode again (:func:`evtms.components.cabin.cabin_climate_command`).  With
the defaults a run has at most 30 cabin mode changes and 12 starts of a cabin
heating or cooling mode per hour (plus one of each in any window, the first), at any
ambient and sun (:meth:`ControlParameters.mode_changes_per_hour_max`,
:meth:`ControlParameters.conditioning_starts_per_hour_max`); the compressor's own
anti-short-cycle timers bound its starts, including on/off cycling inside a mode
(:meth:`evtms.components.heat_pump.CompressorParameters.starts_per_hour_max`).

Direct action: the output rises when the measurement is *below* the set
point (heating).  Reverse action: the output rises when the measurement is
*above* the set point (cooling, e.g. supply-air flow of the evaporator).

Both are compiled (:mod:`evtms.core.jit`) and allocate nothing per call; the
PID keeps its state in a small float array (:func:`pid_state`).
"""
from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np

from evtms.core.jit import njit
from evtms.components.fluids import KELVIN
from evtms.core.parameters import ParameterError, ParameterSet, param

__all__ = ["ControlParameters", "ControlConstants", "PID", "PIDGains", "pid_gains", "pid_state", "pid_reset",
           "PID_STATE_SIZE", "pid_update",
           "pid_limit_output", "pid_integral", "pid_hold_integral", "hysteresis", "BATTERY_POLICIES", "MODE_IDLE", "MODE_HEATING", "MODE_COOLING",
           "MODE_VENTILATION"]

# state array layout
_INTEGRAL, _DERIVATIVE, _LAST, _OUTPUT = 0, 1, 2, 3


class PIDGains(NamedTuple):
    """Gains and limits of :func:`pid_update` (output units per unit of error)."""

    kp: float
    ki: float  # 1/s
    kd: float  # s
    output_min: float
    output_max: float
    sign: float  # +1 direct, -1 reverse action
    derivative_filter_seconds: float
    bias: float


def pid_gains(kp, ki=0.0, kd=0.0, output_min=-math.inf, output_max=math.inf, reverse=False,
              derivative_filter_seconds=0.0, bias=0.0) -> PIDGains:
    """Validated :class:`PIDGains` (``output_min <= output_max``)."""
    if output_min > output_max:
        raise ValueError(f"output_min = {output_min} exceeds output_max = {output_max}")
    return PIDGains(float(kp), float(ki), float(kd), float(output_min), float(output_max),
                    -1.0 if reverse else 1.0, float(derivative_filter_seconds), float(bias))


#: Length of a PID state array (:func:`pid_state`).
PID_STATE_SIZE = 4


def pid_state(gains, integral=0.0, measurement=math.nan):
    """Fresh PID state: ``[integral, derivative, last measurement (NaN = none), output]``."""
    state = np.empty(PID_STATE_SIZE)
    pid_reset(gains, state, integral, measurement)
    return state


@njit
def pid_reset(gains, state, integral=0.0, measurement=math.nan):
    """Make ``state`` (:data:`PID_STATE_SIZE` floats, e.g. a row the caller allocated) a fresh PID state, as
    :func:`pid_state` returns it; the time loop allocates nothing."""
    state[_INTEGRAL] = integral
    state[_DERIVATIVE] = 0.0
    state[_LAST] = measurement
    state[_OUTPUT] = min(max(gains.bias + integral, gains.output_min), gains.output_max)


@njit
def pid_update(gains, state, setpoint, measurement, dt):
    """Advance the PID by one step and return its output.

    Parameters
    ----------
    gains : PIDGains
    state : numpy.ndarray
        From :func:`pid_state`; updated in place.
    setpoint, measurement : float
        Set point and measured value.
    dt : float
        Time since the previous update, s (> 0).

    Returns
    -------
    float
        Controller output, within ``[output_min, output_max]``.
    """
    s = gains.sign
    e = s * (setpoint - measurement)
    p = gains.kp * e
    # derivative on measurement
    last = state[_LAST]
    if math.isnan(last) or gains.kd == 0.0:
        d = 0.0
    else:
        raw = -s * gains.kd * (measurement - last) / dt
        if gains.derivative_filter_seconds > 0.0:
            alpha = dt / (gains.derivative_filter_seconds + dt)
            d = state[_DERIVATIVE] + alpha * (raw - state[_DERIVATIVE])
        else:
            d = raw
    state[_DERIVATIVE] = d
    state[_LAST] = measurement

    lo = gains.output_min
    hi = gains.output_max
    bias = gains.bias
    i_old = state[_INTEGRAL]
    i_new = i_old + gains.ki * e * dt
    u = bias + p + i_new + d
    # conditional integration: do not integrate further into saturation
    if (u > hi and e * gains.ki > 0.0) or (u < lo and e * gains.ki < 0.0):
        i_new = i_old
    # keep the integral inside the reachable output range
    if i_new > hi - bias:
        i_new = hi - bias
    elif i_new < lo - bias:
        i_new = lo - bias
    state[_INTEGRAL] = i_new
    u = bias + p + i_new + d
    if u > hi:
        u = hi
    elif u < lo:
        u = lo
    state[_OUTPUT] = u
    return u


@njit
def pid_limit_output(gains, state, setpoint, measurement, output_reached):
    """Back-calculation anti-windup: keep the integral where the output the plant reached is met.

    When an actuator downstream could not deliver the controller output
    (a capacity limit), the integral is pulled back so that
    ``kp e + integral`` does not exceed ``output_reached`` in the direction
    of the error.  Call after :func:`pid_update` with the delivered output.
    """
    e = gains.sign * (setpoint - measurement)
    p = gains.kp * e
    u = gains.bias + p + state[_INTEGRAL]
    if u > output_reached and output_reached >= 0.0:
        state[_INTEGRAL] = max(output_reached - gains.bias - p, 0.0) if e > 0.0 else state[_INTEGRAL]
    elif u < output_reached and output_reached <= 0.0:
        state[_INTEGRAL] = min(output_reached - gains.bias - p, 0.0) if e < 0.0 else state[_INTEGRAL]


@njit
def pid_integral(state):
    """The integral term of a PID state (output units)."""
    return state[_INTEGRAL]


@njit
def pid_hold_integral(state, integral):
    """Put the integral back to ``integral``: conditional integration for a step in which the plant was held
    against the controller's output (e.g. a mode kept by its minimum on time), so that the integral does not
    learn from heat the controller did not ask for."""
    state[_INTEGRAL] = integral


@njit
def hysteresis(on, value, low, high, on_above):
    """Two-threshold switch.

    ``on_above=True`` (e.g. S1 recovery on a warm motor): switches on when
    ``value >= high`` and off when ``value <= low``.  ``on_above=False``
    (e.g. a heater): switches off when ``value >= high`` and on when
    ``value < low``.  Between the thresholds the state is kept.
    """
    if on_above:
        if not on and value >= high:
            return True
        if on and value <= low:
            return False
        return on
    if on and value >= high:
        return False
    if not on and value < low:
        return True
    return on


class PID:
    """Positional PID controller with limits and anti-windup (Python wrapper of :func:`pid_update`).

    Parameters
    ----------
    kp, ki, kd : float
        Proportional gain, integral gain (1/s), derivative gain (s), all in
        output units per unit of error.
    output_min, output_max : float
        Output limits.
    reverse : bool
        ``False`` (direct): error = setpoint - measurement.  ``True``
        (reverse): error = measurement - setpoint.
    derivative_filter_seconds : float
        Time constant of the first-order filter on the derivative term;
        0 disables the filter.
    bias : float
        Constant added to the output (feed-forward / operating point).
    """

    __slots__ = ("gains", "state")

    def __init__(self, kp, ki=0.0, kd=0.0, output_min=-math.inf, output_max=math.inf,
                 reverse=False, derivative_filter_seconds=0.0, bias=0.0):
        self.gains = pid_gains(kp, ki, kd, output_min, output_max, reverse, derivative_filter_seconds, bias)
        self.reset()

    def reset(self, integral=0.0, measurement=None):
        """Clear the controller state.

        Parameters
        ----------
        integral : float
            Initial value of the integral term (output units).
        measurement : float, optional
            Last measurement, to avoid a derivative step on the first update.
        """
        self.state = pid_state(self.gains, float(integral), math.nan if measurement is None else float(measurement))

    @property
    def integral(self) -> float:
        return float(self.state[_INTEGRAL])

    @property
    def output(self) -> float:
        return float(self.state[_OUTPUT])

    def update(self, setpoint, measurement, dt):
        """Compute the new output (see :func:`pid_update`)."""
        return pid_update(self.gains, self.state, float(setpoint), float(measurement), float(dt))


#: Battery thermal policies (``Scenario.battery_policy``) and their codes in the compiled loop.
BATTERY_POLICIES = {"paper": 0, "cold-only": 1}

#: Cabin climate modes (time-series column ``cabin_mode``).
MODE_IDLE, MODE_HEATING, MODE_COOLING, MODE_VENTILATION = 0, 1, 2, 3


@dataclasses.dataclass(frozen=True)
class ControlParameters(ParameterSet):
    """Set points, actuator ranges, capacities and controller gains of the TMS.

    The cabin controller works from demand: a PI controller on the cabin
    air temperature gives the heat to add to (positive) or remove from
    (negative) the cabin air; the mode (heating, cooling, ventilation with
    outside air, idle) follows from that demand and the ambient, and the
    supply-air flow and temperature follow from the heat to deliver
    (:func:`evtms.components.cabin.cabin_climate_command`).  The battery is heated by
    the coolant PTC under the scenario's battery policy and cooled by the
    chiller when it is warmer than its set point plus a band.

    The timers bound the cycling: every mode lasts ``time_mode_dwell_seconds``,
    heating and cooling ``time_conditioning_on_min_seconds`` and the compressor
    stays off ``time_conditioning_off_min_seconds`` between cabin modes, so
    at most :meth:`mode_changes_per_hour_max` (30) mode changes and
    :meth:`conditioning_starts_per_hour_max` (12) starts of a cabin heating or
    cooling mode per hour (the compressor's own on/off cycling inside a mode is
    bounded by its timers, ``CompressorParameters.starts_per_hour_max``).  A
    heating or cooling mode whose demand ended coasts (compressor off) on the
    heat banked in the cabin-side exchanger mass until it is within
    ``temp_exchanger_spent_kelvin`` of the cabin or the cabin is
    ``temp_cabin_dead_band_kelvin`` past the set point against it.  The
    battery chiller starts the compressor on its own 2 K band on the pack
    temperature.
    """

    temp_cabin_setpoint_celsius: float = param(25.0, unit="°C", bounds=(15.0, 30.0),
                                               source="paper: cabin set point 25 °C")
    temp_cabin_comfort_band_kelvin: float = param(
        1.0, unit="K", bounds=(0.1, 5.0),
        source="comfort tolerance for reporting: cabin within ±1 K of the set point")
    time_comfort_grace_seconds: float = param(
        300.0, unit="s", bounds=(0.0, 3600.0),
        source="comfort is reported after the first 5 minutes (warm-up / cool-down allowance)")
    gain_cabin_watts_per_kelvin: float = param(
        1000.0, unit="W/K", bounds=(0.0, 1e5),
        source="the paper's supply-flow PID expressed as heat: 0.04 kg/(s K) x 1007 J/(kg K) x 25 K "
               "(50 °C supply, 25 °C cabin) = 1.0 kW/K")
    gain_cabin_integral_watts_per_kelvin_second: float = param(
        40.0, unit="W/(K s)", bounds=(0.0, 1e4),
        source="likewise 0.0015 kg/(s2 K) x 1007 J/(kg K) x 25 K = 38 W/(K s) (integral time 25 s)")
    pwr_cabin_demand_max_watts: float = param(
        10000.0, unit="W", bounds=(100.0, 50000.0),
        source="limit of the cabin heat demand (PI output), above every installed capacity")
    pwr_cabin_mode_on_watts: float = param(
        150.0, plausible=(50.0, 300.0), unit="W", bounds=(0.0, 5000.0),
        source="engineering estimate: heating or cooling starts above 150 W of demand and ends when the "
               "demand changes sign (hysteresis against mode chatter)"
               "; plausible range: mode hysteresis of 50-300 W")
    temp_cabin_dead_band_kelvin: float = param(
        1.0, plausible=(0.5, 1.5), unit="K", bounds=(0.0, 5.0),
        source="engineering estimate: the compressor starts heating or cooling only when the cabin is 1 K off its "
               "set point (the comfort band), so a cabin inside its comfort band never starts it"
               "; plausible range: dead band 0.5-1.5 K")
    temp_economizer_margin_kelvin: float = param(
        2.0, plausible=(1.0, 4.0), unit="K", bounds=(0.0, 20.0),
        source="engineering estimate: outside air replaces the heat pump when it is at least 2 K cooler "
               "(cooling) or warmer (heating) than the cabin"
               "; plausible range: economizer margin 1-4 K")
    temp_economizer_hysteresis_kelvin: float = param(
        1.0, unit="K", bounds=(0.0, 10.0),
        source="engineering estimate: while ventilating, outside air keeps the cabin until it is less than the margin "
               "minus 1 K on the right side of the cabin (entry at 2 K, exit at 1 K), so a cabin hovering at the "
               "margin does not switch every step; typical 0.5-2 K; held fixed under uncertainty: a controller "
               "setting, not a physical estimate")
    economizer_power_hysteresis_fraction: float = param(
        0.1, unit="-", bounds=(0.0, 0.9),
        source="engineering estimate: outside air replaces the heat pump when its blower needs less than 90 % of the "
               "heat pump's compressor and fan power for the same demand, and gives way above 110 %; typical "
               "5-25 %; held fixed under uncertainty: a controller setting, not a physical estimate")
    temp_exchanger_spent_kelvin: float = param(
        1.0, unit="K", bounds=(0.0, 20.0),
        source="engineering estimate: a heating (cooling) mode whose demand ended keeps coasting on the heat (cold) "
               "banked in the cabin-side exchanger mass until the mass is within 1 K of the cabin air (its bank "
               "spent) or the cabin is a dead band past the set point against it; typical 0.5-3 K; held fixed under "
               "uncertainty: a controller setting, not a physical estimate")
    time_mode_dwell_seconds: float = param(
        120.0, unit="s", bounds=(0.0, 1800.0),
        source="engineering estimate: every climate mode (idle, heating, cooling, ventilation) lasts at least 2 min "
               "before the controller may choose another, so at most 3600 / 120 = 30 mode changes per hour; "
               "typical automotive HVAC mode debounce 60-120 s; held fixed under uncertainty: a controller setting, "
               "not a physical estimate")
    time_conditioning_on_min_seconds: float = param(
        120.0, unit="s", bounds=(0.0, 1800.0),
        source="engineering estimate: once started for the cabin, heating or cooling runs at least 2 min (oil return "
               "and pressure build-up of the compressor); typical minimum run times of compressor anti-short-cycle "
               "controls 1-5 min; held fixed under uncertainty: a controller setting, not a physical estimate")
    time_conditioning_off_min_seconds: float = param(
        180.0, unit="s", bounds=(0.0, 1800.0),
        source="engineering estimate: after heating or cooling ends, the compressor starts a cabin mode again only "
               "after 3 min (pressure equalisation across the compressor before a restart), so with the minimum "
               "on time at most 3600 / (120 + 180) = 12 starts of a cabin mode per hour; typical restart "
               "delays of anti-short-cycle controls 1-5 min; held fixed under uncertainty: a controller setting, "
               "not a physical estimate")
    temp_supply_cooling_celsius: float = param(12.0, plausible=(10.0, 14.0), unit="°C", bounds=(0.0, 20.0),
                                               source="engineering estimate: lowest evaporator discharge air 10–13 °C"
                                                      "; plausible range: evaporator discharge air 10-14 C")
    temp_supply_heating_celsius: float = param(50.0, plausible=(45.0, 55.0), unit="°C", bounds=(30.0, 70.0),
                                               source="engineering estimate: highest heating discharge air 45–55 °C"
                                                      "; plausible range: heating discharge air 45-55 C")
    mass_flow_supply_min_kilograms_per_second: float = param(
        0.02, plausible=(0.015, 0.04), unit="kg/s", bounds=(0.0, 0.1),
        source="engineering estimate: lowest blower stage (~60 m3/h)"
               "; plausible range: lowest blower stage 45-120 m3/h")
    mass_flow_supply_max_kilograms_per_second: float = param(
        0.16, unit="kg/s", bounds=(0.02, 0.5), source="blower rated flow of HeatPumpParameters (~480 m3/h)")
    pwr_backup_heater_rated_watts: float = param(
        5000.0, plausible=(4000.0, 7000.0), unit="W", bounds=(0.0, 20000.0),
        source="high-voltage air PTC heaters of EV HVAC modules are rated 4–7 kW (e.g. Eberspächer, "
               "BorgWarner HV air heaters); COP 1; covers what the heat pump cannot"
               "; plausible range: HV air heaters rated 4-7 kW")
    temp_battery_setpoint_celsius: float = param(25.0, unit="°C", bounds=(10.0, 40.0),
                                                 source="paper: battery optimum ~25 °C")
    temp_battery_chiller_band_kelvin: float = param(
        2.0, plausible=(1.0, 3.0), unit="K", bounds=(0.0, 20.0),
        source="engineering estimate: the chiller starts 2 K above the battery set point and stops at it"
               "; plausible range: chiller hysteresis 1-3 K")
    temp_battery_window_min_celsius: float = param(
        15.0, unit="°C", bounds=(-40.0, 40.0),
        source="Li-ion operating window 15–35 °C (Pesaran 2001, NREL/CP-540-30712), for reporting")
    temp_battery_window_max_celsius: float = param(
        35.0, unit="°C", bounds=(0.0, 60.0),
        source="Li-ion operating window 15–35 °C (Pesaran 2001, NREL/CP-540-30712), for reporting")
    temp_ptc_target_celsius: float = param(20.0, unit="°C", bounds=(0.0, 30.0),
                                           source="paper policy: the PTC preheats the pack to 20 °C")
    temp_ptc_restart_celsius: float = param(
        17.0, plausible=(15.0, 19.0), unit="°C", bounds=(-40.0, 30.0),
        source="paper policy, engineering estimate: 3 K hysteresis before the "
               "PTC restarts"
               "; plausible range: hysteresis of 1-5 K below the paper's 20 C target")
    temp_ptc_cold_target_celsius: float = param(
        10.0, unit="°C", bounds=(-20.0, 30.0),
        source="cold-only policy: heat the pack only to the lower edge of full power and regeneration "
               "(~10 °C; Li-ion power fades below ~10 °C, Pesaran 2001)")
    temp_ptc_cold_restart_celsius: float = param(
        5.0, unit="°C", bounds=(-40.0, 30.0), source="cold-only policy: restart below 5 °C (5 K hysteresis)")
    pwr_ptc_rated_watts: float = param(5000.0, plausible=(5000.0, 7000.0), unit="W", bounds=(0.0, 20000.0),
                                       source="high-voltage coolant heaters of EVs are rated 5–7 kW "
                                              "(e.g. Eberspächer HVH 5–7 kW); lower end chosen"
                                              "; plausible range: HV coolant heaters rated 5-7 kW")
    temp_pump_overrun_kelvin: float = param(
        1.0, plausible=(0.5, 2.0), unit="K", bounds=(0.1, 20.0),
        source="engineering estimate: after the PTC or the chiller stops, the battery pump runs on until the "
               "loop is within 1 K of the pack, so the heat held in the loop reaches the pack"
               "; plausible range: pump overrun until 0.5-2 K")
    mass_flow_battery_coolant_max_kilograms_per_second: float = param(
        0.25, unit="kg/s", bounds=(0.0, 2.0), source="battery pump rated flow of HeatPumpParameters (~14 L/min)")
    temp_chiller_supply_celsius: float = param(15.0, plausible=(10.0, 18.0), unit="°C", bounds=(0.0, 25.0),
                                               source="engineering estimate: chiller coolant supply 15 °C"
                                                      "; plausible range: chiller coolant supply 10-18 C")
    gain_battery_kilograms_per_second_kelvin: float = param(
        0.1, plausible=(0.05, 0.2), unit="kg/(s K)", bounds=(0.0, 10.0), source="tuned: full flow 2.5 K above set point"
                                                         "; plausible range: full flow 1.25-5 K above set point")
    gain_battery_integral_kilograms_per_second2_kelvin: float = param(
        2e-4, plausible=(0.0001, 0.0004), unit="kg/(s2 K)", bounds=(0.0, 1.0),
        source="tuned: slow integral, pack time constant ~10 min"
               "; plausible range: integral time of the pack loop within a factor of 2")
    mass_flow_motor_coolant_whr_kilograms_per_second: float = param(
        0.15, plausible=(0.1, 0.25), unit="kg/s", bounds=(0.01, 2.0),
        source="engineering estimate: ~8 L/min through the WHR exchanger"
               "; plausible range: 5-14 L/min through the WHR exchanger")

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.temp_ptc_restart_celsius >= self.temp_ptc_target_celsius or \
                self.temp_ptc_cold_restart_celsius >= self.temp_ptc_cold_target_celsius:
            raise ParameterError("ControlParameters: a PTC restart temperature must lie below its target")
        if self.temp_battery_window_min_celsius >= self.temp_battery_window_max_celsius:
            raise ParameterError("ControlParameters.temp_battery_window_min_celsius must lie below the maximum")
        if self.mass_flow_supply_min_kilograms_per_second > self.mass_flow_supply_max_kilograms_per_second:
            raise ParameterError("ControlParameters: supply-air minimum flow exceeds the maximum")
        if self.temp_economizer_hysteresis_kelvin > self.temp_economizer_margin_kelvin:
            raise ParameterError("ControlParameters.temp_economizer_hysteresis_kelvin exceeds the economizer margin")

    def mode_changes_per_hour_max(self) -> float:
        """Upper bound of cabin mode changes per hour of running (one more in any window): ``3600 / dwell``."""
        return math.inf if self.time_mode_dwell_seconds <= 0.0 else 3600.0 / self.time_mode_dwell_seconds

    def conditioning_starts_per_hour_max(self) -> float:
        """Upper bound of starts of a cabin heating or cooling mode per hour (one more in any window).

        A start follows at least ``time_conditioning_off_min_seconds`` off and
        is followed by at least ``max(time_conditioning_on_min_seconds,
        time_mode_dwell_seconds)`` on.
        """
        cycle = (max(self.time_conditioning_on_min_seconds, self.time_mode_dwell_seconds)
                 + self.time_conditioning_off_min_seconds)
        return math.inf if cycle <= 0.0 else 3600.0 / cycle

    def constants(self, battery_policy: str = "paper") -> "ControlConstants":
        """Set points in kelvin and the PID gain sets, for the compiled time loop."""
        k = KELVIN
        if battery_policy not in BATTERY_POLICIES:
            raise ParameterError(f"battery_policy = {battery_policy!r}; allowed: {', '.join(BATTERY_POLICIES)}")
        cold = battery_policy == "cold-only"
        return ControlConstants(
            temp_cabin_setpoint_kelvin=self.temp_cabin_setpoint_celsius + k,
            temp_cabin_comfort_band_kelvin=self.temp_cabin_comfort_band_kelvin,
            pwr_cabin_mode_on_watts=self.pwr_cabin_mode_on_watts,
            temp_cabin_dead_band_kelvin=self.temp_cabin_dead_band_kelvin,
            temp_economizer_margin_kelvin=self.temp_economizer_margin_kelvin,
            temp_economizer_hysteresis_kelvin=self.temp_economizer_hysteresis_kelvin,
            economizer_power_hysteresis_fraction=self.economizer_power_hysteresis_fraction,
            temp_exchanger_spent_kelvin=self.temp_exchanger_spent_kelvin,
            time_mode_dwell_seconds=self.time_mode_dwell_seconds,
            time_conditioning_on_min_seconds=self.time_conditioning_on_min_seconds,
            time_conditioning_off_min_seconds=self.time_conditioning_off_min_seconds,
            temp_supply_cooling_kelvin=self.temp_supply_cooling_celsius + k,
            temp_supply_heating_kelvin=self.temp_supply_heating_celsius + k,
            mass_flow_supply_min_kilograms_per_second=self.mass_flow_supply_min_kilograms_per_second,
            mass_flow_supply_max_kilograms_per_second=self.mass_flow_supply_max_kilograms_per_second,
            pwr_backup_heater_rated_watts=self.pwr_backup_heater_rated_watts,
            temp_battery_setpoint_kelvin=self.temp_battery_setpoint_celsius + k,
            temp_battery_chiller_on_kelvin=self.temp_battery_setpoint_celsius + self.temp_battery_chiller_band_kelvin + k,
            temp_ptc_target_kelvin=(self.temp_ptc_cold_target_celsius if cold else self.temp_ptc_target_celsius) + k,
            temp_ptc_restart_kelvin=(self.temp_ptc_cold_restart_celsius if cold else self.temp_ptc_restart_celsius) + k,
            pwr_ptc_rated_watts=self.pwr_ptc_rated_watts,
            temp_chiller_supply_kelvin=self.temp_chiller_supply_celsius + k,
            temp_pump_overrun_kelvin=self.temp_pump_overrun_kelvin,
            mass_flow_battery_coolant_max_kilograms_per_second=self.mass_flow_battery_coolant_max_kilograms_per_second,
            mass_flow_motor_coolant_whr_kilograms_per_second=self.mass_flow_motor_coolant_whr_kilograms_per_second,
            pid_cabin=pid_gains(self.gain_cabin_watts_per_kelvin, self.gain_cabin_integral_watts_per_kelvin_second,
                                0.0, -self.pwr_cabin_demand_max_watts, self.pwr_cabin_demand_max_watts),
            pid_battery=pid_gains(self.gain_battery_kilograms_per_second_kelvin,
                                  self.gain_battery_integral_kilograms_per_second2_kelvin, 0.0, 0.0,
                                  self.mass_flow_battery_coolant_max_kilograms_per_second, reverse=True),
        )


class ControlConstants(NamedTuple):
    """:class:`ControlParameters` for the compiled loop (kelvin, W, kg/s, PID gains), one battery policy applied."""

    temp_cabin_setpoint_kelvin: float
    temp_cabin_comfort_band_kelvin: float
    pwr_cabin_mode_on_watts: float
    temp_cabin_dead_band_kelvin: float
    temp_economizer_margin_kelvin: float
    temp_economizer_hysteresis_kelvin: float
    economizer_power_hysteresis_fraction: float
    temp_exchanger_spent_kelvin: float
    time_mode_dwell_seconds: float
    time_conditioning_on_min_seconds: float
    time_conditioning_off_min_seconds: float
    temp_supply_cooling_kelvin: float
    temp_supply_heating_kelvin: float
    mass_flow_supply_min_kilograms_per_second: float
    mass_flow_supply_max_kilograms_per_second: float
    pwr_backup_heater_rated_watts: float
    temp_battery_setpoint_kelvin: float
    temp_battery_chiller_on_kelvin: float
    temp_ptc_target_kelvin: float
    temp_ptc_restart_kelvin: float
    pwr_ptc_rated_watts: float
    temp_chiller_supply_kelvin: float
    temp_pump_overrun_kelvin: float
    mass_flow_battery_coolant_max_kilograms_per_second: float
    mass_flow_motor_coolant_whr_kilograms_per_second: float
    pid_cabin: PIDGains  # direct action: W of heat to add per K below the set point
    pid_battery: PIDGains  # reverse action: hotter pack -> more chiller flow
