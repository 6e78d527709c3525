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

import functools
from typing import Any

import numpy as np

from evtms.model.cycles import cycle_speed_meters_per_second
from evtms.components.fluids import KELVIN
from evtms.components.battery import PackParameters
from evtms.components.control import ControlParameters
from evtms.model.powertrain import METERS_PER_MILE

__all__ = ["THERMAL_RESOURCE", "fastsim_thermal_inputs", "thermal_vehicle_parameters",
           "fastsim_thermal_summary"]

#: The FASTSim vehicle file with its thermal models on.
THERMAL_RESOURCE = "2022 Tesla Model 3 RWD thrml.yaml"
_HVAC = "veh.hvac.LumpedCabinAndRES.history."
_CABIN = "veh.cabin.LumpedCabin.history."
_RES = "veh.pt_type.BEV.res."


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


# All-weather comparison (notebook 06) ---------------------------------------------------------------


def thermal_vehicle_parameters() -> dict[str, Any]:
    """The thermal parameters of FASTSim's Model 3 file that set its HVAC energy, in SI units.

    Read from :data:`THERMAL_RESOURCE`, so that the notebook quotes what
    FASTSim actually uses: the HVAC's fixed fraction of the ideal (Carnot)
    COP, cabin and battery set points and dead bands, the heat sources, the
    capacity limits, and the lumped cabin and battery conductances and heat
    capacities.

    Returns
    -------
    dict
        Flat ``name → value`` (temperatures in °C, powers in W, conductances
        in W/K or W/(m² K), heat capacities in J/K, lengths in m).
    """
    import fastsim

    d = fastsim.Vehicle.from_resource(THERMAL_RESOURCE).to_dict()
    hvac = d["hvac"]["LumpedCabinAndRES"]
    cab = d["cabin"]["LumpedCabin"]
    res = d["pt_type"]["BEV"]["res"]
    thr = res["thrml"]["RESLumpedThermal"]
    return {
        "frac_of_ideal_cop": float(hvac["frac_of_ideal_cop"]),
        "cabin_heat_source": str(hvac["cabin_heat_source"]),
        "res_heat_source": str(hvac["res_heat_source"]),
        "res_cooling_source": str(hvac["res_cooling_source"]),
        "temp_cabin_setpoint_celsius": float(hvac["te_set_cab_kelvin"]) - KELVIN,
        "temp_cabin_deadband_kelvin": float(hvac["te_deadband_cab_kelvin"]),
        "temp_battery_setpoint_celsius": float(hvac["te_set_res_kelvin"]) - KELVIN,
        "temp_battery_deadband_kelvin": float(hvac["te_deadband_res_kelvin"]),
        "pwr_thermal_max_watts": float(hvac["pwr_thrml_max_watts"]),
        "pwr_aux_cabin_hvac_max_watts": float(hvac["pwr_aux_for_hvac_cab_max_watts"]),
        "pwr_aux_battery_hvac_max_watts": float(hvac["pwr_aux_for_hvac_res_max_watts"]),
        "gain_cabin_watts_per_kelvin": float(hvac["p_cabin_watts_per_kelvin"]),
        "cabin_htc_shell_watts_per_square_meter_kelvin":
            float(cab["cab_shell_htc_to_amb_watts_per_square_meter_kelvin"]),
        "cabin_htc_stopped_watts_per_square_meter_kelvin":
            float(cab["cab_htc_to_amb_stop_watts_per_square_meter_kelvin"]),
        "cabin_heat_capacity_joules_per_kelvin": float(cab["heat_capacitance_joules_per_kelvin"]),
        "cabin_length_meters": float(cab["length_meters"]),
        "cabin_width_meters": float(cab["width_meters"]),
        "battery_heat_capacity_joules_per_kelvin": float(thr["heat_capacitance_joules_per_kelvin"]),
        "battery_conductance_to_ambient_watts_per_kelvin": float(thr["conductance_to_amb_watts_per_kelvin"]),
        "battery_conductance_to_cabin_watts_per_kelvin": float(thr["conductance_to_cab_watts_per_kelvin"]),
        "energy_capacity_joules": float(res["energy_capacity_joules"]),
        "battery_efficiency": float(res["eff_interp"]["Constant"]) if "Constant" in res["eff_interp"] else float("nan"),
    }


def _thermal_cycle(speed: np.ndarray, temp_amb_kelvin: float, pwr_solar_load_watts: float):
    import fastsim

    n = len(speed)
    return fastsim.Cycle.from_dict({
        "time_seconds": np.arange(n, dtype=float).tolist(),
        "speed_meters_per_second": np.asarray(speed, dtype=float).tolist(),
        "init_elev_meters": 0.0, "dist_meters": [], "grade": [], "elev_meters": [], "pwr_max_chrg_watts": [],
        "temp_amb_air_kelvin": [float(temp_amb_kelvin)] * n,
        "pwr_solar_load_watts": [float(pwr_solar_load_watts)] * n,
        "grade_interp": 0.0, "elev_interp": 0.0,
    })


def _soc_run(d: dict, cyc) -> "tuple[Any, np.ndarray]":
    import fastsim

    sd = fastsim.SimDrive(fastsim.Vehicle.from_dict(d), cyc)
    sd.run()
    df = sd.to_dataframe()
    return df, df[_RES + "history.soc"].to_numpy(dtype=float)


@functools.lru_cache(maxsize=64)
def _reference_soc(cycle: str, repeats: int, energy_capacity_joules: float, temp_amb_kelvin: float) -> np.ndarray:
    """State of charge of the thermal file with cabin, HVAC and battery thermal models off (cached per process)."""
    import fastsim

    d = fastsim.Vehicle.from_resource(THERMAL_RESOURCE).to_dict()
    d["hvac"] = "None"
    d["cabin"] = "None"
    res = d["pt_type"]["BEV"]["res"]
    res["thrml"] = "None"
    res["energy_capacity_joules"] = float(energy_capacity_joules)
    cyc = _thermal_cycle(cycle_speed_meters_per_second(cycle, repeats, None), temp_amb_kelvin, 0.0)
    soc = _soc_run(d, cyc)[1]
    soc.setflags(write=False)
    return soc


def fastsim_thermal_summary(temp_amb_celsius: float, cycle: str = "wltc3b", repeats: int = 2,
                            pwr_solar_load_watts: float = 0.0, *,
                            temp_cabin_setpoint_celsius: float | None = None,
                            energy_capacity_joules: float | None = None) -> dict[str, Any]:
    """FASTSim 3 with its own thermal models on, summarised like :func:`evtms.simulate`.

    The car is FASTSim's :data:`THERMAL_RESOURCE` (lumped cabin,
    lumped battery thermal model, cabin-and-battery HVAC) cold-soaked at the
    ambient; the reference is the same file with the cabin, HVAC and battery
    thermal models switched off on the same cycle and ambient (FASTSim's
    battery efficiency is a constant, so the thermal models change the
    energy only through the HVAC's auxiliary power).  Range and state of
    charge are FASTSim's own: the range is the usable energy
    ``E (SOC_max − SOC_min)`` divided by the state-of-charge energy per
    distance, as in :func:`evtms.model.powertrain.range_meters`.

    Parameters
    ----------
    temp_amb_celsius : float
        Ambient temperature; cabin and pack start at it.
    cycle, repeats
        Drive cycle and laps (default 2×WLTC Class 3b, 3600 s).
    pwr_solar_load_watts : float
        Solar heat load on the cabin, passed in FASTSim's cycle field
        ``pwr_solar_load_watts``.  FASTSim 3.1.0's ``LumpedCabin`` does not
        read this field (its heat balance has HVAC, ambient and battery
        terms only), so it leaves the result unchanged.
    temp_cabin_setpoint_celsius : float, optional
        Replaces the file's cabin set point (22 °C).
    energy_capacity_joules : float, optional
        Pack energy (default: the paper's 60 kWh pack of
        :class:`evtms.components.battery.PackParameters`, as in evtms; the file's is
        54 kWh).  The range reduction does not depend on it.

    Returns
    -------
    dict
        Keys named like the evtms summary: ``pwr_tms_avg_watts``
        (``cabin``, ``battery``, ``total``: the HVAC's electrical power for
        the cabin and the pack; FASTSim has no separate fans, pumps or PTC),
        ``range_miles``, ``range_no_tms_miles``, ``range_reduction_percent``,
        ``soc_final``, ``temp_final_celsius`` (cabin, battery),
        ``temp_cabin_setpoint_celsius``, ``time_cabin_outside_band_seconds``
        and ``unmet_cabin_kelvin_hours`` (against FASTSim's own set point,
        with evtms's comfort band and grace period of
        :class:`evtms.components.control.ControlParameters`),
        ``time_battery_outside_window_seconds`` (evtms's 15–35 °C window),
        ``heat_hvac_avg_watts`` (cabin, battery: mean thermal power the HVAC
        delivers, positive heating), ``cop_effective`` (heat moved per
        electrical energy while the HVAC runs), ``trace_met`` and
        ``distance_meters``.
    """
    import fastsim

    t_amb = float(temp_amb_celsius) + KELVIN
    capacity = float(PackParameters().energy_capacity_joules if energy_capacity_joules is None
                     else energy_capacity_joules)
    d = fastsim.Vehicle.from_resource(THERMAL_RESOURCE).to_dict()
    res = d["pt_type"]["BEV"]["res"]
    res["energy_capacity_joules"] = capacity
    soc_window = float(res["max_soc"]) - float(res["min_soc"])
    hvac = d["hvac"]["LumpedCabinAndRES"]
    if temp_cabin_setpoint_celsius is not None:
        hvac["te_set_cab_kelvin"] = float(temp_cabin_setpoint_celsius) + KELVIN
    setpoint = float(hvac["te_set_cab_kelvin"]) - KELVIN
    for state in (res["thrml"]["RESLumpedThermal"]["state"], d["cabin"]["LumpedCabin"]["state"]):
        state["temperature_kelvin"] = t_amb
        state["temp_prev_kelvin"] = t_amb
    speed = cycle_speed_meters_per_second(cycle, repeats, None)
    cyc = _thermal_cycle(speed, t_amb, pwr_solar_load_watts)

    df, soc = _soc_run(d, cyc)
    soc_off = _reference_soc(cycle, int(repeats), capacity, t_amb)

    time_s = df["veh.history.time_seconds"].to_numpy(dtype=float)
    dt = np.diff(time_s, prepend=time_s[0])
    dur = float(time_s[-1] - time_s[0]) or 1.0
    dist = float(df["veh.history.dist_meters"].iloc[-1])
    p_cab = df[_HVAC + "pwr_aux_for_cab_hvac_watts"].to_numpy(dtype=float)
    p_res = df[_HVAC + "pwr_aux_for_res_hvac_watts"].to_numpy(dtype=float)
    q_cab = df[_HVAC + "pwr_thrml_hvac_to_cabin_watts"].to_numpy(dtype=float)
    q_res = df[_HVAC + "pwr_thrml_hvac_to_res_watts"].to_numpy(dtype=float)
    cab = df[_CABIN + "temperature_kelvin"].to_numpy(dtype=float) - KELVIN
    bat = df[_RES + "thrml.RESLumpedThermal.history.temperature_kelvin"].to_numpy(dtype=float) - KELVIN

    def rng(s):
        used = float(s[0] - s[-1])
        return soc_window * dist / used / METERS_PER_MILE if used > 0.0 else float("inf")

    range_on, range_off = rng(soc), rng(soc_off)
    ctl = ControlParameters()
    graced = time_s >= time_s[0] + ctl.time_comfort_grace_seconds
    excess = np.maximum(np.abs(cab - setpoint) - ctl.temp_cabin_comfort_band_kelvin, 0.0)
    outside = (bat < ctl.temp_battery_window_min_celsius) | (bat > ctl.temp_battery_window_max_celsius)
    p_hvac = p_cab + p_res
    running = p_hvac > 0.0
    e_el = float(np.sum(p_hvac[running] * dt[running]))
    e_th = float(np.sum((np.abs(q_cab) + np.abs(q_res))[running] * dt[running]))
    return {
        "pwr_tms_avg_watts": {"cabin": float(np.sum(p_cab * dt) / dur), "battery": float(np.sum(p_res * dt) / dur),
                              "total": float(np.sum(p_hvac * dt) / dur)},
        "heat_hvac_avg_watts": {"cabin": float(np.sum(q_cab * dt) / dur), "battery": float(np.sum(q_res * dt) / dur)},
        "cop_effective": e_th / e_el if e_el > 0.0 else float("nan"),
        "range_miles": range_on,
        "range_no_tms_miles": range_off,
        "range_reduction_percent": 100.0 * (1.0 - range_on / range_off),
        "soc_final": float(soc[-1]),
        "temp_final_celsius": {"cabin": float(cab[-1]), "battery": float(bat[-1])},
        "temp_cabin_setpoint_celsius": setpoint,
        "time_cabin_outside_band_seconds": float(np.sum(dt[graced & (excess > 0.0)])),
        "unmet_cabin_kelvin_hours": float(np.sum(excess[graced] * dt[graced]) / 3600.0),
        "time_battery_outside_window_seconds": float(np.sum(dt[outside])),
        "trace_met": bool(df["veh.history.cyc_met_overall"].iloc[-1]) if "veh.history.cyc_met_overall" in df else True,
        "distance_meters": dist,
        "duration_seconds": dur,
    }
