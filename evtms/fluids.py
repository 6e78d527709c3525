"""Relations shared by every heat exchanger, fan and pump of the thermal system.

* :func:`effectiveness` - the effectiveness of a heat exchanger whose other
  side is at a uniform temperature (a condensing or evaporating refrigerant,
  an isothermal battery or motor wall), ``eps = 1 - exp(-UA / C)``.  It is
  the epsilon-NTU form of the LMTD balances of Eqs. (16), (19), (25) and
  (26) (Incropera et al. 2007, Eq. 11.35 with C_r = 0).
* :func:`affinity_power_watts` - fan and pump electrical power by the
  affinity law, ``P = P_rated (flow / flow_rated)**3``.

Both are compiled (:mod:`evtms._jit`) and used by the compiled time loop
and by the Python API alike.
"""
from __future__ import annotations

import math

from evtms._jit import njit

__all__ = ["effectiveness", "affinity_power_watts"]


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
