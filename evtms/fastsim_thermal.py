"""FASTSim 3's own thermal model of the same car, as a reference to compare against.

FASTSim 3 ships the Model 3 with a lumped cabin, a lumped battery thermal
model and a cabin+battery HVAC (``2022 Tesla Model 3 RWD thrml.yaml``:
``LumpedCabin``, ``RESLumpedThermal``, ``LumpedCabinAndRES`` with a heat
pump of a fixed fraction of the ideal COP).  evtms switches these off and
couples its own models to the FASTSim powertrain; this module runs them
switched on, on the same cycle and ambient with a cold soak (cabin and pack
start at ambient), so that both can be compared (speed in ``make bench``,
physics in the all-weather notebook).
"""
from __future__ import annotations

from typing import Any

import numpy as np

from evtms.cycles import cycle_speed_meters_per_second
from evtms.fluids import KELVIN

__all__ = ["THERMAL_RESOURCE", "fastsim_thermal_inputs", "run_fastsim_thermal"]

#: The FASTSim vehicle file with its thermal models on.
THERMAL_RESOURCE = "2022 Tesla Model 3 RWD thrml.yaml"
_HVAC = "veh.hvac.LumpedCabinAndRES.history."


def fastsim_thermal_inputs(temp_amb_celsius: float, cycle: str = "wltc3b", repeats: int = 2,
                           pwr_solar_load_watts: float = 0.0):
    """FASTSim ``Vehicle`` and ``Cycle`` of a cold-soaked thermal run (cabin and pack at ambient).

    Returns
    -------
    tuple
        ``(vehicle, cycle)``, ready for ``fastsim.SimDrive(vehicle, cycle)``.
    """
    import fastsim

    t = float(temp_amb_celsius) + KELVIN
    d = fastsim.Vehicle.from_resource(THERMAL_RESOURCE).to_dict()
    for state in (d["pt_type"]["BEV"]["res"]["thrml"]["RESLumpedThermal"]["state"],
                  d["cabin"]["LumpedCabin"]["state"]):
        state["temperature_kelvin"] = t
        state["temp_prev_kelvin"] = t
    speed = cycle_speed_meters_per_second(cycle, repeats, None)
    n = len(speed)
    cyc = {
        "time_seconds": np.arange(n, dtype=float).tolist(),
        "speed_meters_per_second": np.asarray(speed, dtype=float).tolist(),
        "init_elev_meters": 0.0, "dist_meters": [], "grade": [], "elev_meters": [], "pwr_max_chrg_watts": [],
        "temp_amb_air_kelvin": [t] * n,
        "pwr_solar_load_watts": [float(pwr_solar_load_watts)] * n,
        "grade_interp": 0.0, "elev_interp": 0.0,
    }
    return fastsim.Vehicle.from_dict(d), fastsim.Cycle.from_dict(cyc)


def run_fastsim_thermal(temp_amb_celsius: float, cycle: str = "wltc3b", repeats: int = 2,
                        pwr_solar_load_watts: float = 0.0) -> dict[str, Any]:
    """Run FASTSim 3 with its cabin, battery-thermal and HVAC models on.

    Returns
    -------
    dict
        ``pwr_hvac_avg_watts`` (auxiliary power of the cabin and battery
        HVAC, W), ``temp_final_celsius`` (cabin, battery), ``soc_final``,
        ``distance_meters``, ``energy_battery_joules`` (at the terminals) and
        ``duration_seconds``.
    """
    import fastsim

    veh, cyc = fastsim_thermal_inputs(temp_amb_celsius, cycle, repeats, pwr_solar_load_watts)
    sd = fastsim.SimDrive(veh, cyc)
    sd.run()
    df = sd.to_dataframe()
    time_s = df["veh.history.time_seconds"].to_numpy(dtype=float)
    dt = np.diff(time_s, prepend=time_s[0])
    hvac = df[_HVAC + "pwr_aux_for_cab_hvac_watts"].to_numpy() + df[_HVAC + "pwr_aux_for_res_hvac_watts"].to_numpy()
    dur = float(time_s[-1] - time_s[0]) or 1.0
    return {
        "pwr_hvac_avg_watts": float(np.sum(hvac * dt) / dur),
        "temp_final_celsius": {
            "cabin": float(df["veh.cabin.LumpedCabin.history.temperature_kelvin"].iloc[-1]) - KELVIN,
            "battery": float(df["veh.pt_type.BEV.res.thrml.RESLumpedThermal.history.temperature_kelvin"].iloc[-1])
            - KELVIN,
        },
        "soc_final": float(df["veh.pt_type.BEV.res.history.soc"].iloc[-1]),
        "distance_meters": float(df["veh.history.dist_meters"].iloc[-1]),
        "energy_battery_joules": float(np.sum(df["veh.pt_type.BEV.res.history.pwr_out_electrical_watts"].to_numpy()
                                              * dt)),
        "duration_seconds": dur,
    }
