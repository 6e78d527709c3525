"""Result tables: the paper-vs-evtms comparison (README table, notebook 03).

Columns that hold summary values are named as :func:`evtms.model.simulation.flat_summary` names them.
"""
from __future__ import annotations

import pandas as pd

from evtms.core import paper

__all__ = ["paper_comparison", "tms_power_for_reduction_watts"]


def tms_power_for_reduction_watts(reduction_fraction: float, pwr_traction_watts: float) -> float:
    """Mean TMS power that gives a range reduction ``r`` at mean traction power ``P``: ``r/(1−r)·P``."""
    return reduction_fraction / (1.0 - reduction_fraction) * pwr_traction_watts


def _percent(name: str) -> paper.PaperValue:
    """A share stated as a fraction, shown in percent (``"> 60 %"``)."""
    v = paper.get(name)
    return v._replace(value=100.0 * v.value, unit="%")


def _band(season: str) -> str:
    lo = paper.value(f"range_reduction_{season}_band_low_percent")
    hi = paper.value(f"range_reduction_{season}_band_high_percent")
    return f"abstract band {lo:g}–{hi:g} %"


def paper_comparison(summer: dict, winter: dict) -> pd.DataFrame:
    """One row per headline number: the paper's statement, its number, evtms, and a note.

    Parameters
    ----------
    summer, winter : dict
        ``SimulationResult.summary`` of the default summer and winter runs.

    Returns
    -------
    pandas.DataFrame
        Indexed by ``quantity``: ``paper`` (as the paper states it, e.g.
        ``"> 1200 W"``, from :mod:`evtms.core.paper`), ``paper_value`` (its number),
        ``evtms`` (rounded to 0.1) and ``note``.
    """
    dur = summer["duration_seconds"]
    p_trac = summer["energy_traction_joules"] / dur
    ps, pw = summer["pwr_tms_avg_watts"], winter["pwr_tms_avg_watts"]
    lw = winter["load_cabin_avg_watts"]
    # share of the net cabin heating load (shell / total), both negative in winter
    shell_share = lw["shell"] / lw["total"] if lw["total"] else float("nan")
    r_summer = paper.get("range_reduction_summer_percent")
    rows = [
        ("range without TMS (mi)", paper.get("range_no_tms_miles"), summer["range_no_tms_miles"],
         "FASTSim Model 3 file + 60 kWh, SOC window 0.05–0.98"),
        ("summer range reduction (%)", r_summer, summer["range_reduction_percent"], _band("summer")),
        ("winter range reduction (%)", paper.get("range_reduction_winter_percent"),
         winter["range_reduction_percent"], _band("winter")),
        ("summer mean TMS power (W)", paper.get("pwr_tms_summer_min_watts"), ps["total"],
         f"{r_summer} at our traction power needs "
         f"{tms_power_for_reduction_watts(r_summer.value / 100.0, p_trac):.0f} W"),
        ("summer compressor share (%)", _percent("compressor_share_summer_min"), 100 * ps["compressor"] / ps["total"],
         "compressor / TMS power"),
        ("winter PTC share of TMS energy (%)", _percent("ptc_share_winter_min"), 100 * pw["ptc"] / pw["total"],
         "PTC / TMS power"),
        ("winter heat pump without PTC, S0 (W)", paper.get("pwr_heat_pump_s0_watts"),
         winter["pwr_heat_pump_avg_watts"], "paper WHR section"),
        ("winter shell share of net cabin heating load (%)", _percent("shell_share_winter_min"), 100 * shell_share,
         "shell / total of Eq. (11) terms"),
        ("time to cabin set point, summer (s)", paper.get("time_to_setpoint_seconds"),
         summer["time_to_setpoint_seconds"], "first time within 1 K of 25 °C"),
        ("time to cabin set point, winter (s)", paper.get("time_to_setpoint_seconds"),
         winter["time_to_setpoint_seconds"], "first time within 1 K of 25 °C"),
        ("summer cabin minimum (°C)", paper.get("temp_cabin_min_summer_celsius"), summer["temp_cabin_min_celsius"],
         "after the first 10 s"),
        ("winter cabin maximum (°C)", paper.get("temp_cabin_max_winter_celsius"), winter["temp_cabin_max_celsius"],
         "after the first 10 s"),
        ("motor maximum, summer (°C)", paper.get("temp_motor_max_celsius"), summer["temp_motor_max_celsius"],
         "motor set point"),
        ("motor maximum, winter (°C)", paper.get("temp_motor_max_celsius"), winter["temp_motor_max_celsius"],
         "motor set point"),
    ]
    df = pd.DataFrame([(q, str(pv), float(pv.value), float(ev), note) for q, pv, ev, note in rows],
                      columns=["quantity", "paper", "paper_value", "evtms", "note"])
    df["evtms"] = df["evtms"].round(1)
    return df.set_index("quantity")
