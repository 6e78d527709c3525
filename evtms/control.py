"""Control elements shared by the cabin, battery, motor and heat-pump loops.

* :func:`pid_update` - a discrete positional PID: output limits,
  anti-windup by conditional integration (the integrator is frozen while
  the output is saturated and the error would drive it further into
  saturation, and the integral is kept inside the output range),
  derivative on the measurement (no kick on set-point steps) with an
  optional first-order filter, direct or reverse action.  :class:`PID`
  wraps it for Python use.
* :func:`hysteresis` - a two-threshold on/off switch, used for the battery
  PTC heater and the S1 waste-heat-recovery valve.
* :class:`ControlParameters` - set points, actuator ranges and gains of
  the thermal management system.

Direct action: the output rises when the measurement is *below* the set
point (heating).  Reverse action: the output rises when the measurement is
*above* the set point (cooling, e.g. supply-air flow of the evaporator).

Both are compiled (:mod:`evtms._jit`) and allocate nothing per call; the
PID keeps its state in a small float array (:func:`pid_state`).
"""
from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np

from evtms._jit import njit
from evtms.fluids import KELVIN
from evtms.parameters import ParameterSet, param

__all__ = ["ControlParameters", "ControlConstants", "PID", "PIDGains", "pid_gains", "pid_state", "pid_update",
           "hysteresis"]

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


@njit
def pid_state(gains, integral=0.0, measurement=math.nan):
    """Fresh PID state: ``[integral, derivative, last measurement (NaN = none), output]``."""
    out = min(max(gains.bias + integral, gains.output_min), gains.output_max)
    state = np.empty(4)
    state[_INTEGRAL] = integral
    state[_DERIVATIVE] = 0.0
    state[_LAST] = measurement
    state[_OUTPUT] = out
    return state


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


@dataclasses.dataclass(frozen=True)
class ControlParameters(ParameterSet):
    """Set points, actuator ranges and controller gains of the TMS."""

    temp_cabin_setpoint_celsius: float = param(25.0, unit="°C", bounds=(15.0, 30.0),
                                               source="paper: cabin set point 25 °C")
    temp_battery_setpoint_celsius: float = param(25.0, unit="°C", bounds=(10.0, 40.0),
                                                 source="paper: battery optimum ~25 °C")
    temp_ptc_target_celsius: float = param(20.0, unit="°C", bounds=(0.0, 30.0),
                                           source="paper: PTC preheats the pack to 20 °C")
    temp_ptc_restart_celsius: float = param(17.0, unit="°C", bounds=(-40.0, 30.0),
                                            source="engineering estimate: 3 K hysteresis before the PTC restarts")
    pwr_ptc_rated_watts: float = param(5000.0, unit="W", bounds=(0.0, 20000.0),
                                       source="high-voltage coolant heaters of EVs are rated 5–7 kW "
                                              "(e.g. Eberspächer HVH 5–7 kW); lower end chosen")
    temp_supply_cooling_celsius: float = param(12.0, unit="°C", bounds=(0.0, 20.0),
                                               source="engineering estimate: evaporator discharge air 10–13 °C")
    temp_supply_heating_celsius: float = param(50.0, unit="°C", bounds=(30.0, 70.0),
                                               source="engineering estimate: heating discharge air 45–55 °C")
    mass_flow_supply_min_kilograms_per_second: float = param(
        0.02, unit="kg/s", bounds=(0.0, 0.1), source="engineering estimate: lowest blower stage (~60 m3/h)")
    mass_flow_supply_max_kilograms_per_second: float = param(
        0.16, unit="kg/s", bounds=(0.02, 0.5), source="blower rated flow of HeatPumpParameters (~480 m3/h)")
    gain_cabin_kilograms_per_second_kelvin: float = param(
        0.04, unit="kg/(s K)", bounds=(0.0, 1.0), source="tuned for a critically damped cabin-air response")
    gain_cabin_integral_kilograms_per_second2_kelvin: float = param(
        0.0015, unit="kg/(s2 K)", bounds=(0.0, 1.0), source="tuned: integral time ~27 s")
    mass_flow_battery_coolant_max_kilograms_per_second: float = param(
        0.25, unit="kg/s", bounds=(0.0, 2.0), source="battery pump rated flow of HeatPumpParameters (~14 L/min)")
    temp_chiller_supply_celsius: float = param(15.0, unit="°C", bounds=(0.0, 25.0),
                                               source="engineering estimate: chiller coolant supply 15 °C")
    gain_battery_kilograms_per_second_kelvin: float = param(
        0.1, unit="kg/(s K)", bounds=(0.0, 10.0), source="tuned: full flow 2.5 K above set point")
    gain_battery_integral_kilograms_per_second2_kelvin: float = param(
        2e-4, unit="kg/(s2 K)", bounds=(0.0, 1.0), source="tuned: slow integral, pack time constant ~10 min")
    mass_flow_motor_coolant_whr_kilograms_per_second: float = param(
        0.15, unit="kg/s", bounds=(0.01, 2.0), source="engineering estimate: ~8 L/min through the WHR exchanger")


    def constants(self) -> "ControlConstants":
        """Set points in kelvin and the two PID gain sets, for the compiled time loop."""
        k = KELVIN
        return ControlConstants(
            temp_cabin_setpoint_kelvin=self.temp_cabin_setpoint_celsius + k,
            temp_battery_setpoint_kelvin=self.temp_battery_setpoint_celsius + k,
            temp_ptc_target_kelvin=self.temp_ptc_target_celsius + k,
            temp_ptc_restart_kelvin=self.temp_ptc_restart_celsius + k,
            pwr_ptc_rated_watts=self.pwr_ptc_rated_watts,
            temp_supply_cooling_kelvin=self.temp_supply_cooling_celsius + k,
            temp_supply_heating_kelvin=self.temp_supply_heating_celsius + k,
            temp_chiller_supply_kelvin=self.temp_chiller_supply_celsius + k,
            mass_flow_battery_coolant_max_kilograms_per_second=self.mass_flow_battery_coolant_max_kilograms_per_second,
            mass_flow_motor_coolant_whr_kilograms_per_second=self.mass_flow_motor_coolant_whr_kilograms_per_second,
            pid_cabin_heating=pid_gains(self.gain_cabin_kilograms_per_second_kelvin,
                                        self.gain_cabin_integral_kilograms_per_second2_kelvin, 0.0,
                                        self.mass_flow_supply_min_kilograms_per_second,
                                        self.mass_flow_supply_max_kilograms_per_second, reverse=False),
            pid_cabin_cooling=pid_gains(self.gain_cabin_kilograms_per_second_kelvin,
                                        self.gain_cabin_integral_kilograms_per_second2_kelvin, 0.0,
                                        self.mass_flow_supply_min_kilograms_per_second,
                                        self.mass_flow_supply_max_kilograms_per_second, reverse=True),
            pid_battery=pid_gains(self.gain_battery_kilograms_per_second_kelvin,
                                  self.gain_battery_integral_kilograms_per_second2_kelvin, 0.0, 0.0,
                                  self.mass_flow_battery_coolant_max_kilograms_per_second, reverse=True),
        )


class ControlConstants(NamedTuple):
    """:class:`ControlParameters` for the compiled loop (kelvin, W, kg/s, PID gains)."""

    temp_cabin_setpoint_kelvin: float
    temp_battery_setpoint_kelvin: float
    temp_ptc_target_kelvin: float
    temp_ptc_restart_kelvin: float
    pwr_ptc_rated_watts: float
    temp_supply_cooling_kelvin: float
    temp_supply_heating_kelvin: float
    temp_chiller_supply_kelvin: float
    mass_flow_battery_coolant_max_kilograms_per_second: float
    mass_flow_motor_coolant_whr_kilograms_per_second: float
    pid_cabin_heating: PIDGains  # direct action: colder cabin -> more warm air
    pid_cabin_cooling: PIDGains  # reverse action: hotter cabin -> more cold air
    pid_battery: PIDGains  # reverse action: hotter pack -> more chiller flow
