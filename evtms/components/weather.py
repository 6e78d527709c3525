"""Boundary conditions for the parked-car validation case (Fig. 2B).

The measured irradiance and air temperature of the parked-car test in Spain
used by Zhao et al. (2025) are not published, so the boundary conditions are
rebuilt from physical models with stated inputs:

* **Site and date**: Valencia, Spain (39.47 N, 0.38 W, 15 m), 15 July 2019,
  9:45-13:15 local time (CEST, UTC+2, tz ``Europe/Madrid``).  The paper
  gives only "a summer day in Spain"; mid-July is the climatological peak
  of clear-sky days on the Spanish Mediterranean coast.
* **Solar**: pvlib clear-sky model of Ineichen & Perez (2002) with the
  monthly Linke turbidity climatology shipped with pvlib (Remund et al.
  2003; 4.65 for this site in July).  The cabin model of Eqs. (2) and (8)
  takes one direct and one diffuse irradiance; both are taken on the
  horizontal plane: ``I_dir = DNI cos(zenith)`` and ``I_diff = DHI``.  The
  sunlit areas of :class:`evtms.components.cabin.CabinParameters` are plan-view areas
  to match.  Irradiance on the vertical faces of the car is not modelled.
* **Air temperature**: half-cosine rise from the July mean daily minimum
  (21 C, at sunrise, ~06:45 CEST) to the July mean daily maximum (31 C, at
  15:00 CEST) of the Valencia airport climate normals (AEMET standard
  climatological values, rounded).  Over 9:45-13:15 this gives about
  24 -> 30 C.
"""
from __future__ import annotations

import calendar
import math

import numpy as np
import pandas as pd

__all__ = [
    "VALENCIA_LATITUDE_DEGREES",
    "VALENCIA_LONGITUDE_DEGREES",
    "VALENCIA_ALTITUDE_METERS",
    "ambient_temperature_celsius",
    "parked_car_boundary",
]

VALENCIA_LATITUDE_DEGREES = 39.47
VALENCIA_LONGITUDE_DEGREES = -0.38
VALENCIA_ALTITUDE_METERS = 15.0


def ambient_temperature_celsius(hours_local, temp_min_celsius=21.0, temp_max_celsius=31.0,
                                hour_min=6.75, hour_max=15.0):
    """Daily air-temperature profile, half-cosine between minimum and maximum.

    Parameters
    ----------
    hours_local : float or array_like
        Local clock time in decimal hours.
    temp_min_celsius, temp_max_celsius : float
        Daily minimum and maximum (default: Valencia July normals, rounded).
    hour_min, hour_max : float
        Clock times of minimum (sunrise) and maximum.

    Returns
    -------
    numpy.ndarray
        Air temperature, C.  Between ``hour_min`` and ``hour_max`` the
        profile is ``Tmin + (Tmax - Tmin) (1 - cos(pi x)) / 2`` with
        ``x = (h - hour_min) / (hour_max - hour_min)``; after the maximum it
        falls back symmetrically over the remaining hours of the day.
    """
    h = np.asarray(hours_local, dtype=float)
    rise = np.clip((h - hour_min) / (hour_max - hour_min), 0.0, 1.0)
    fall = np.clip((h - hour_max) / (24.0 + hour_min - hour_max), 0.0, 1.0)
    frac = np.where(h <= hour_max, (1.0 - np.cos(math.pi * rise)) / 2.0, (1.0 + np.cos(math.pi * fall)) / 2.0)
    return temp_min_celsius + (temp_max_celsius - temp_min_celsius) * frac


def linke_turbidity(day_of_year, year, latitude, longitude):
    """Linke turbidity on the given days: pvlib's monthly climatology interpolated between mid-months.

    The same interpolation as ``pvlib.clearsky.lookup_linke_turbidity(..., interp_turbidity=True)``,
    on day-of-year numbers instead of a ``DatetimeIndex``.
    """
    import pvlib

    mid_month = pd.DatetimeIndex([pd.Timestamp(year, m, 15, tz="UTC") for m in range(1, 13)])
    monthly = pvlib.clearsky.lookup_linke_turbidity(mid_month, latitude, longitude,
                                                    interp_turbidity=False).to_numpy()
    mdays = np.array(calendar.mdays[1:], dtype=float)
    ydays = 365
    if calendar.isleap(year):
        mdays[1] += 1
        ydays = 366
    middles = np.concatenate([[-calendar.mdays[-1] / 2.0], np.cumsum(mdays) - mdays / 2.0,
                              [ydays + calendar.mdays[1] / 2.0]])
    return np.interp(np.asarray(day_of_year, dtype=float), middles,
                     np.concatenate([[monthly[-1]], monthly, [monthly[0]]]))


def parked_car_boundary(date="2019-07-15", start="09:45", end="13:15", step_seconds=1.0,
                        latitude=VALENCIA_LATITUDE_DEGREES, longitude=VALENCIA_LONGITUDE_DEGREES,
                        altitude=VALENCIA_ALTITUDE_METERS, timezone="Europe/Madrid"):
    """Clear-sky boundary conditions for the parked-car test.

    Parameters
    ----------
    date, start, end : str
        Day and local clock window (default 2019-07-15, 09:45-13:15).
    step_seconds : float
        Sampling interval, s.  Irradiance is computed every 60 s and
        interpolated linearly to the requested step (the clear-sky curve is
        smooth, the error is far below 0.1 W/m2).
    latitude, longitude, altitude, timezone
        Site (default Valencia).

    Returns
    -------
    pandas.DataFrame
        Columns ``time_seconds`` (from the start), ``clock`` (tz-aware
        timestamps), ``temp_amb_celsius``,
        ``solar_direct_watts_per_square_meter`` (beam on horizontal),
        ``solar_diffuse_watts_per_square_meter`` (diffuse horizontal).
    """
    import pvlib

    t0 = pd.Timestamp(f"{date} {start}", tz=timezone)
    t1 = pd.Timestamp(f"{date} {end}", tz=timezone)
    duration = (t1 - t0).total_seconds()
    coarse = pd.date_range(t0, t1, freq="60s")
    loc = pvlib.location.Location(latitude, longitude, tz=timezone, altitude=altitude)
    # Linke turbidity and extraterrestrial irradiance from the UTC day of year, computed here with
    # ``DatetimeIndex.day_of_year``: pvlib's own lookups call the deprecated ``dayofyear``.
    doy = coarse.tz_convert("UTC").day_of_year.to_numpy()
    cs = loc.get_clearsky(coarse, model="ineichen",
                          linke_turbidity=pd.Series(linke_turbidity(doy, t0.year, latitude, longitude), index=coarse),
                          dni_extra=pvlib.irradiance.get_extra_radiation(doy))
    zen = loc.get_solarposition(coarse)["apparent_zenith"].to_numpy()
    beam_h = cs["dni"].to_numpy() * np.clip(np.cos(np.radians(zen)), 0.0, None)
    diff_h = cs["dhi"].to_numpy()
    tc = (coarse - t0).total_seconds().to_numpy()

    n = int(round(duration / step_seconds)) + 1
    ts = np.arange(n) * step_seconds
    clock = t0 + pd.to_timedelta(ts, unit="s")
    hours = ts / 3600.0 + t0.hour + t0.minute / 60.0 + t0.second / 3600.0
    return pd.DataFrame(
        {
            "time_seconds": ts,
            "clock": clock,
            "temp_amb_celsius": ambient_temperature_celsius(hours),
            "solar_direct_watts_per_square_meter": np.interp(ts, tc, beam_h),
            "solar_diffuse_watts_per_square_meter": np.interp(ts, tc, diff_h),
        }
    )
