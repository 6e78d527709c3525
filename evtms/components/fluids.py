"""Fluid properties and relations shared by every heat exchanger, fan and pump.

* :class:`FluidParameters` - the properties of the two working fluids
  besides the refrigerant (air, 50 % ethylene glycol-water coolant),
  declared once and used by the cabin, battery, motor and heat pump;

* :func:`effectiveness` - the effectiveness of a heat exchanger whose other
  side is at a uniform temperature (a condensing or evaporating refrigerant,
  an isothermal battery or motor wall), ``eps = 1 - exp(-UA / C)``.  It is
  the epsilon-NTU form of the LMTD balances of Eqs. (16), (19), (25) and
  (26) (Incropera et al. 2007, Eq. 11.35 with C_r = 0).
* :func:`affinity_power_watts` - fan and pump electrical power by the
  affinity law, ``P = P_rated (flow / flow_rated)**3``.

Both are compiled (:mod:`evtms.core.jit`) and used by the compiled time loop
and by the Python API alike.
"""
from __future__ import annotations

import dataclasses
import math

from evtms.core.jit import njit
from evtms.core.parameters import ParameterSet, param

__all__ = ["KELVIN", "FluidParameters", "effectiveness", "affinity_power_watts"]

#: 0 °C in kelvin.
KELVIN = 273.15


@dataclasses.dataclass(frozen=True)
class FluidParameters(ParameterSet):
    """Properties of air and of the glycol coolant (constant over the operating range)."""

    specific_heat_air_joules_per_kilogram_kelvin: float = param(
        1007.0, unit="J/(kg K)", bounds=(900.0, 1100.0),
        source="dry air at 300 K (Incropera et al. 2007, Table A.4)")
    density_air_kilograms_per_cubic_meter: float = param(
        1.18, unit="kg/m3", bounds=(0.5, 2.0),
        source="dry air at 25 C, 101.325 kPa (Incropera et al. 2007, Table A.4)")
    specific_heat_coolant_joules_per_kilogram_kelvin: float = param(
        3300.0, unit="J/(kg K)", bounds=(1000.0, 5000.0),
        source="50% ethylene glycol-water at 20-40 C, 3.28-3.35 kJ/(kg K) "
               "(ASHRAE Handbook Fundamentals 2017, ch. 31; paper: 50% EG coolant)")


@njit
def effectiveness(ua_watts_per_kelvin, capacity_rate_watts_per_kelvin):
    """Effectiveness ``1 - exp(-UA / C)`` against a uniform-temperature other side.

    Parameters
    ----------
    ua_watts_per_kelvin : float
        Overall conductance UA, W/K.
    capacity_rate_watts_per_kelvin : float
        Capacity rate ``m_dot c`` of the stream, W/K (> 0).
    """
    return 1.0 - math.exp(-ua_watts_per_kelvin / capacity_rate_watts_per_kelvin)


@njit
def affinity_power_watts(pwr_rated_watts, flow, flow_rated):
    """Fan/pump power by the affinity law, ``P_rated * (flow/flow_rated)**3`` (0 for no flow)."""
    if flow <= 0.0:
        return 0.0
    r = flow / flow_rated
    return pwr_rated_watts * r * r * r
