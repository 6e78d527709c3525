"""Parked-car cabin warm-up, the validation case of Fig. 2B.

The cabin model (Eqs. 1-11) runs alone: vehicle parked (speed 0), doors and
windows closed, thermal management off (no supply air), nobody inside
(occupants 0, hence no fresh-air ventilation), electronics off.  Infiltration
through door seals is not modelled, as in the paper's equation set.  The
three nodes start at the same temperature (25.5 C, the initial cabin air
temperature of the test).
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from evtms.core import paper
from evtms.components.cabin import CabinParameters, cabin_step
from evtms.components.fluids import KELVIN
from evtms.components.weather import parked_car_boundary

__all__ = ["simulate_parked_car"]



def simulate_parked_car(boundary: pd.DataFrame | None = None, cabin_params: CabinParameters | None = None,
                        temp_initial_celsius: float = paper.value("temp_cabin_parked_start_celsius")
                        ) -> pd.DataFrame:
    """Simulate the cabin of a parked car in the sun.

    Parameters
    ----------
    boundary : pandas.DataFrame, optional
        Columns ``time_seconds``, ``temp_amb_celsius``,
        ``solar_direct_watts_per_square_meter``,
        ``solar_diffuse_watts_per_square_meter`` and optionally ``clock``,
        on a uniform time grid.  Default :func:`evtms.components.weather.parked_car_boundary`
        (Valencia, 2019-07-15, 9:45-13:15, 1 s).
    cabin_params : CabinParameters, optional
        Cabin parameters; the electronics heat is set to zero (car off).
    temp_initial_celsius : float
        Initial temperature of shell, interior mass and air, C.

    Returns
    -------
    pandas.DataFrame
        The boundary columns plus ``temp_cabin_celsius``,
        ``temp_shell_celsius``, ``temp_interior_celsius``.
    """
    if boundary is None:
        boundary = parked_car_boundary()
    params = (cabin_params or CabinParameters()).replace(pwr_electronics_watts=0.0)
    const = params.constants()

    t = boundary["time_seconds"].to_numpy(dtype=float)
    t_amb = (boundary["temp_amb_celsius"].to_numpy(dtype=float) + KELVIN).tolist()
    i_dir = boundary["solar_direct_watts_per_square_meter"].to_numpy(dtype=float).tolist()
    i_dif = boundary["solar_diffuse_watts_per_square_meter"].to_numpy(dtype=float).tolist()
    n = len(t)
    dts = np.diff(t).tolist()

    t_sh = t_m = t_cab = temp_initial_celsius + KELVIN
    out_sh = [t_sh] * n
    out_m = [t_m] * n
    out_cab = [t_cab] * n
    step = cabin_step
    for i in range(n - 1):
        r = step(t_sh, t_m, t_cab, t_amb[i], 0.0, i_dir[i], i_dif[i], 0, 0.0, t_cab, dts[i], const)
        t_sh, t_m, t_cab = r.temp_shell_kelvin, r.temp_interior_kelvin, r.temp_cabin_kelvin
        out_sh[i + 1] = t_sh
        out_m[i + 1] = t_m
        out_cab[i + 1] = t_cab

    result = pd.DataFrame({"time_seconds": t})
    if "clock" in boundary:
        result["clock"] = boundary["clock"].reset_index(drop=True)
    else:
        result["clock"] = t / 3600.0
    result["temp_amb_celsius"] = boundary["temp_amb_celsius"].to_numpy(dtype=float)
    result["solar_direct_watts_per_square_meter"] = np.asarray(i_dir)
    result["solar_diffuse_watts_per_square_meter"] = np.asarray(i_dif)
    result["temp_cabin_celsius"] = np.asarray(out_cab) - KELVIN
    result["temp_shell_celsius"] = np.asarray(out_sh) - KELVIN
    result["temp_interior_celsius"] = np.asarray(out_m) - KELVIN
    return result
