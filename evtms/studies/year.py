"""A year of driving in a typical-year climate: trips on a schedule, parking between them, preconditioning.

Each trip is one coupled run (:func:`evtms.model.cosim.run`) on the hourly
weather of a typical meteorological year (:mod:`evtms.model.climate`:
ambient, humidity, pressure and the sun on the horizontal, interpolated to
the time step), with humid air on.  Between trips the car is parked
(:func:`evtms.model.cosim.park`): the cabin, pack, coolant loop and motor
carry their state and relax to the weather, sun on the parked car by day,
night cooling by night.  The 365 days run in sequence from 1 January.

Stated simplifications
----------------------
* **Powertrain**: the road load of a trip is taken at the ambient at
  departure rounded to the nearest kelvin (air density 0.35 %/K, tyres
  0.8 %/K: within 0.2 % and 0.4 % of the rounded value), at the site's
  altitude, so a year needs one FASTSim run per rounded ambient and trip
  length, cached on disk.  The thermal models see the weather of every step.
* **Charging**: the car is charged overnight, so the first trip of a day
  starts at the top of the pack's window; later trips of the day continue
  from where the previous one ended.  Parking does not change the state of
  charge (no self-discharge, no sentry or standby loads).
* **Cabin air while parked**: it keeps its humidity (bounded by saturation
  at the cabin temperature); at departure the doors open, so a trip starts
  with the cabin air at the ambient humidity ratio (bounded the same way).
* **Preconditioning** (``precondition=True``): while plugged in at home,
  the thermal management runs for ``PRECONDITION_SECONDS`` before the first
  trip of each day with the car standing; its energy comes from the grid
  (reported apart) and the trip starts from the conditioned state at a full
  pack.
* **Range loss of a trip**: ``1 - E_no_TMS / E_with_TMS`` of the pack's
  chemical energy for the same trip from the same state (range in
  proportion to energy per distance; :func:`evtms.model.cosim.passive_battery_run`
  gives the reference without thermal management).
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pandas as pd

from evtms.components.fluids import KELVIN
from evtms.components.humid_air import humidity_ratio_kilograms_per_kilogram, \
    humidity_ratio_saturation_kilograms_per_kilogram
from evtms.core.parameters import ParameterError, cached_constants
from evtms.model import climate, cosim
from evtms.model.cycles import CYCLES
from evtms.model.parallel import map_parallel
from evtms.model.scenario import Scenario
from evtms.model.simulation import thermal_config_for, trace_for

__all__ = ["Trip", "DEFAULT_SCHEDULE", "PRECONDITION_SECONDS", "DAY_TYPES", "read_schedule", "simulate_year",
           "YearResult", "MONTHLY_COLUMNS", "VARIANTS", "year_campaign"]

#: Day types of a schedule: every day, Monday-Friday, Saturday, Sunday.
DAY_TYPES = ("daily", "weekday", "saturday", "sunday")

#: How long the thermal management runs while plugged in before the first trip of a day (s): scheduled
#: departure preconditioning in current EVs runs on the order of 15-30 min before departure (engineering
#: estimate from manufacturers' owner's manuals: "about 30 minutes" for Tesla's scheduled departure).
PRECONDITION_SECONDS = 1200.0

#: Columns of the monthly table, in order.
MONTHLY_COLUMNS = ("month", "temp_amb_mean_celsius", "energy_kwh_per_100km", "range_reduction_percent",
                   "load_cabin_latent_avg_watts", "energy_defrost_kwh", "energy_tms_kwh", "energy_precondition_grid_kwh",
                   "distance_km", "trips")

_KWH = 3.6e6


@dataclasses.dataclass(frozen=True)
class Trip:
    """One trip of a daily schedule: which days, when, which cycle and how many laps."""

    days: str  # one of DAY_TYPES
    start_hours: float  # local standard time of departure, decimal hours
    cycle: str = "wltc3b"
    repeats: int = 1

    def __post_init__(self):
        if self.days not in DAY_TYPES:
            raise ParameterError(f"schedule: days {self.days!r}; allowed: {', '.join(DAY_TYPES)}")
        if not (0.0 <= self.start_hours < 24.0):
            raise ParameterError(f"schedule: start {self.start_hours!r} h is outside [0, 24) h")
        if self.cycle not in CYCLES or self.cycle == "parked":
            raise ParameterError(f"schedule: cycle {self.cycle!r}; allowed: "
                                 f"{', '.join(c for c in CYCLES if c != 'parked')}")
        if not (1 <= int(self.repeats) <= 20) or int(self.repeats) != self.repeats:
            raise ParameterError(f"schedule: repeats {self.repeats!r} is outside [1, 20] laps")

    def runs_on(self, weekday: int) -> bool:
        """Whether the trip is driven on a day (``weekday`` 0 Monday ... 6 Sunday)."""
        return (self.days == "daily" or (self.days == "weekday" and weekday < 5)
                or (self.days == "saturday" and weekday == 5) or (self.days == "sunday" and weekday == 6))


#: The default schedule: a weekday commute (out at 07:30, back at 17:30, one WLTC each, 23 km and 30 min)
#: and a Saturday trip at 10:00 (WLTC twice, the paper's drive).  The U.S. mean one-way commute is about
#: 27 min and 20 km (U.S. Census Bureau, American Community Survey 2019; FHWA NHTS 2017).
DEFAULT_SCHEDULE: tuple[Trip, ...] = (
    Trip("weekday", 7.5, "wltc3b", 1),
    Trip("weekday", 17.5, "wltc3b", 1),
    Trip("saturday", 10.0, "wltc3b", 2),
)


def _parse_time(text: str) -> float:
    text = str(text).strip()
    if ":" in text:
        hh, mm = text.split(":", 1)
        return int(hh) + int(mm) / 60.0
    return float(text)


def read_schedule(path) -> tuple[Trip, ...]:
    """A schedule from a CSV file with columns ``days`` (daily, weekday, saturday, sunday), ``start``
    (``HH:MM`` local standard time), ``cycle`` and ``repeats``; one row per trip.

    Raises
    ------
    evtms.ParameterError
        A missing file or column, or a row with a bad value (one line naming the row).
    """
    try:
        table = pd.read_csv(path, dtype=str, skipinitialspace=True)
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise ParameterError(f"schedule {path}: cannot read it as CSV ({exc.__class__.__name__})") from None
    missing = [c for c in ("days", "start", "cycle", "repeats") if c not in table.columns]
    if missing:
        raise ParameterError(f"schedule {path}: missing column(s) {', '.join(missing)} "
                             "(need days, start, cycle, repeats)")
    trips = []
    for k, row in table.iterrows():
        try:
            start, repeats = _parse_time(row["start"]), int(str(row["repeats"]).strip())
        except (ValueError, TypeError):
            raise ParameterError(f"schedule {path}, row {k + 2}: start must be HH:MM and repeats an integer") from None
        try:
            trips.append(Trip(str(row["days"]).strip(), start, str(row["cycle"]).strip(), repeats))
        except ParameterError as exc:
            raise ParameterError(f"schedule {path}, row {k + 2}: {str(exc).removeprefix('schedule: ')}") from None
    if not trips:
        raise ParameterError(f"schedule {path}: no trips")
    return tuple(sorted(trips, key=lambda t: t.start_hours))


@dataclasses.dataclass
class YearResult:
    """Result of :func:`simulate_year`: ``summary`` (dict), ``trips`` and ``monthly`` (DataFrames)."""

    summary: dict[str, Any]
    trips: pd.DataFrame
    monthly: pd.DataFrame


def _humidity_ratio_year(year: pd.DataFrame) -> np.ndarray:
    t = year["temp_amb_celsius"].to_numpy(float)
    rh = year["relative_humidity_percent"].to_numpy(float) / 100.0
    p = year["pressure_pascal"].to_numpy(float)
    return np.array([humidity_ratio_kilograms_per_kilogram(float(a), float(b), float(c)) for a, b, c in zip(t, rh, p)])


#: Step of the year's weather grid, s: the sun's position and the hourly records are evaluated every 5 min
#: for the whole year and interpolated linearly in between (parking holds each 5-min value: the cabin's and
#: the pack's time constants are tens of minutes to hours).
WEATHER_GRID_SECONDS = 300.0

_GRID_KEYS = (*cosim.WEATHER_KEYS,)


class _YearWeather:
    """The typical year's weather on a 5-min grid (:func:`evtms.model.climate.drive_weather` for the whole
    year at once, with the humidity ratio), read by seconds from 1 January 00:00 local standard time."""

    def __init__(self, year: pd.DataFrame):
        site = climate.site_of(year)
        self.origin = pd.Timestamp(climate.REFERENCE_YEAR, 1, 1, tz=site.tz)
        wx = climate.drive_weather(year, self.origin, climate.SECONDS_PER_YEAR, WEATHER_GRID_SECONDS)
        self.time_seconds = wx["time_seconds"]
        nodes = (year.index - self.origin).total_seconds().to_numpy()
        wx["humidity_ratio_amb_kilograms_per_kilogram"] = np.interp(self.time_seconds, nodes,
                                                                    _humidity_ratio_year(year),
                                                                    period=climate.SECONDS_PER_YEAR)
        self.grid = {k: wx[k] for k in _GRID_KEYS}

    def seconds(self, when: pd.Timestamp) -> float:
        return (when - self.origin).total_seconds()

    def at(self, t0_seconds: float, times: np.ndarray) -> dict[str, np.ndarray]:
        """The weather at ``t0 + times`` (s), each key of :data:`evtms.model.cosim.WEATHER_KEYS`."""
        t = np.mod(t0_seconds + np.asarray(times, dtype=float), climate.SECONDS_PER_YEAR)  # the year is periodic
        return {k: np.interp(t, self.time_seconds, v) for k, v in self.grid.items()}

    def span(self, t0_seconds: float, t1_seconds: float) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Sample times (s from ``t0``) and weather over ``[t0, t1]``: the grid's points in between and both ends."""
        step = WEATHER_GRID_SECONDS
        inner = np.arange(math.floor(t0_seconds / step) + 1, math.ceil(t1_seconds / step)) * step
        times = np.concatenate(([t0_seconds], inner[(inner > t0_seconds) & (inner < t1_seconds)], [t1_seconds]))
        return times - t0_seconds, self.at(0.0, times)


_GRIDS: dict[tuple, "_YearWeather"] = {}


def _year_weather(year: pd.DataFrame) -> "_YearWeather":
    """The year's weather grid, built once per process for each distinct typical year (keyed by its content)."""
    key = (year.attrs.get("climate"), int(pd.util.hash_pandas_object(year, index=True).sum()))
    if key not in _GRIDS:
        if len(_GRIDS) >= 4:
            _GRIDS.pop(next(iter(_GRIDS)))
        _GRIDS[key] = _YearWeather(year)
    return _GRIDS[key]


def _departure_humidity(state: cosim.InitialState, w_amb: float, pressure: float) -> cosim.InitialState:
    w_sat = humidity_ratio_saturation_kilograms_per_kilogram(state.temp_cabin_kelvin - KELVIN, pressure)
    return state._replace(humidity_ratio_cabin_kilograms_per_kilogram=min(w_amb, w_sat))


def _trip_scenario(base: Scenario, trip: Trip, temp_amb_celsius: float) -> Scenario:
    return base.replace(temp_amb_celsius=float(round(temp_amb_celsius)), cycle=trip.cycle, repeats=int(trip.repeats))


def simulate_year(weather, *, vehicle: str = "model3-sr", schedule: Sequence[Trip] | None = None,
                  whr: str = "S0", precondition: bool = False, occupants: int = 1,
                  battery_policy: str = "paper", thermal=None, days: int = 365, first_day: int = 1,
                  progress: Callable[[int, int], None] | None = None) -> YearResult:
    """Drive a year (or its first ``days``) in a typical-year climate.

    Parameters
    ----------
    weather : str or path
        ``greensboro``, ``sand-point``, ``miami`` or an EPW/TMY3/TMY2 file (:func:`evtms.model.climate.read_typical_year`).
    vehicle : str
        As :class:`evtms.Scenario` ``vehicle`` (its own thermal set).
    schedule : sequence of Trip, optional
        Default :data:`DEFAULT_SCHEDULE`.
    whr : {"S0", "S1", "S2"}
        Waste-heat recovery; S1 and S2 take their genes from the WHR map's deployable rule at each trip's
        ambient and length (``"auto"``, :func:`evtms.model.whr.rule_choice`).
    precondition : bool
        Thermal management on the grid before the first trip of each day (:data:`PRECONDITION_SECONDS`).
    occupants, battery_policy
        As :class:`evtms.Scenario`.
    thermal : optional
        Overrides of the vehicle's thermal set (as :func:`evtms.simulate`).
    days : int
        Days to drive (1-365), from ``first_day``.
    first_day : int
        Day of the year the run starts on (1 = 1 January, ... 365 = 31 December); the typical year wraps
        round from 31 December to 1 January.
    progress : callable, optional
        ``progress(done_days, days)`` after each day.

    Returns
    -------
    YearResult
    """
    if not (1 <= int(days) <= 365):
        raise ParameterError(f"days = {days!r} is outside [1, 365]")
    if not (1 <= int(first_day) <= 365):
        raise ParameterError(f"first_day = {first_day!r} is outside [1, 365]")
    schedule = tuple(sorted(schedule or DEFAULT_SCHEDULE, key=lambda t: t.start_hours))
    genes = {} if whr == "S0" else ({"temp_whr_on_celsius": "auto", "temp_whr_off_celsius": "auto"} if whr == "S1"
                                    else {"q_whr_watts": "auto"})
    year = climate.read_typical_year(weather)
    site = climate.site_of(year)
    lo, hi = Scenario.field("altitude_meters").metadata["bounds"]
    altitude = min(max(float(site.altitude_meters), lo), hi)
    base = Scenario(vehicle=vehicle, occupants=occupants, battery_policy=battery_policy, whr="S0", season="neutral",
                    thermal_management="on", altitude_meters=altitude)
    if whr != "S0":
        Scenario(vehicle=vehicle, whr=whr, season="winter", **genes)  # the architecture allows it (one-line error)
    grid = _year_weather(year)
    config, tset, warning = thermal_config_for(base, thermal)
    tz = site.tz
    day0 = pd.Timestamp(climate.REFERENCE_YEAR, 1, 1, tz=tz)
    rows: list[dict[str, Any]] = []
    state: cosim.InitialState | None = None
    t_last: pd.Timestamp | None = None
    soc = math.nan
    for d in range(int(days)):
        day_index = (int(first_day) - 1 + d) % 365
        day = day0 + pd.Timedelta(days=day_index)
        first_today = True
        for trip in schedule:
            if not trip.runs_on(day.weekday()):
                continue
            start = day + pd.Timedelta(hours=trip.start_hours)
            t_start = grid.seconds(start)
            temp_departure = float(grid.at(t_start, np.zeros(1))["temp_amb_celsius"][0])
            scen = _trip_scenario(base, trip, temp_departure)
            if whr != "S0":
                scen = scen.replace(whr=whr, **genes)
            trace = trace_for(scen, energy_capacity_joules=config.pack.energy_capacity_joules)
            duration = float(trace.time_seconds[-1] - trace.time_seconds[0])
            t = trace.time_seconds
            wx = grid.at(t_start, t - t[0])
            temp_mean = float(np.mean(wx["temp_amb_celsius"]))
            pressure = float(scen.pressure_pascals)
            # parking since the last trip (or a cold soak before the first one)
            if state is None:
                state = cosim.initial_state_soaked(wx["temp_amb_celsius"][0],
                                                   wx["humidity_ratio_amb_kilograms_per_kilogram"][0])
            else:
                state = _park(grid, state, t_last, t_start, config, scen, pressure)
            energy_grid = 0.0
            if first_today:
                soc = float(trace.soc_max)
                if precondition:
                    state, energy_grid = _precondition(grid, state, t_start, config, scen, trace)
            state = _departure_humidity(state, float(wx["humidity_ratio_amb_kilograms_per_kilogram"][0]), pressure)
            th = cosim.run(trace, scen, config, weather=wx, initial=state, soc_initial=soc)
            ts = th.timeseries
            e_chem, e_tms = (float(x) for x in cosim.time_integrals(
                np.vstack((ts["pwr_battery_chemical_watts"], ts["pwr_tms_watts"])), t))
            e_no = float(cosim.time_integrals(th.pwr_battery_chemical_no_tms_watts[None, :], t)[0])
            s = th.summary
            rows.append({
                "month": int(start.month), "day_of_year": day_index + 1, "start": start.strftime("%Y-%m-%d %H:%M"),
                "cycle": trip.cycle, "repeats": int(trip.repeats),
                "temp_amb_mean_celsius": temp_mean,
                "distance_km": float(trace.distance_meters[-1]) / 1e3,
                "duration_seconds": duration,
                "energy_battery_chemical_kwh": e_chem / _KWH,
                "energy_battery_chemical_no_tms_kwh": e_no / _KWH,
                "energy_tms_kwh": e_tms / _KWH,
                "energy_precondition_grid_kwh": energy_grid / _KWH,
                "range_reduction_percent": 100.0 * (1.0 - e_no / e_chem) if e_chem > 0 else math.nan,
                "load_cabin_latent_avg_watts": s["load_cabin_latent_avg_watts"],
                "energy_defrost_kwh": s["energy_defrost_joules"] / _KWH,
                "defrost_cycles": s["defrost_cycles"],
                "time_fog_risk_seconds": s["time_fog_risk_seconds"],
                "capacity_limited_seconds": s["capacity_limited_seconds"],
                "unmet_cabin_kelvin_hours": s["unmet_cabin_kelvin_hours"],
                "temp_cabin_start_celsius": state.temp_cabin_kelvin - KELVIN,
                "temp_battery_start_celsius": state.temp_battery_kelvin - KELVIN,
                "soc_start": soc,
                "soc_end": float(ts["soc"][-1]),
                "whr": scen.whr,
            })
            soc = float(ts["soc"][-1])
            state = cosim.final_state(ts)
            t_last = t_start + duration
            first_today = False
        if progress is not None:
            progress(d + 1, int(days))
    trips = pd.DataFrame(rows)
    if trips.empty:
        raise ParameterError("schedule: no trip falls on the simulated days")
    monthly = _monthly(trips, year)
    summary = _year_summary(trips, monthly, year, vehicle, tset.name, warning, whr, precondition, schedule)
    return YearResult(summary=summary, trips=trips, monthly=monthly)


def _park(grid, state, t_from, t_to, config, scenario, pressure) -> cosim.InitialState:
    if t_to <= t_from:
        return state
    times, wx = grid.span(t_from, t_to)
    consts = cached_constants(config, float(scenario.absorptivity), float(scenario.transmittance),
                              scenario.battery_policy, True)
    cabin_parked = consts.cabin._replace(pwr_electronics_watts=0.0)
    return cosim.park(cosim.InitialState(*(float(v) for v in state)), np.ascontiguousarray(times),
                      np.ascontiguousarray(wx["temp_amb_celsius"]),
                      np.ascontiguousarray(wx["solar_direct_watts_per_square_meter"]),
                      np.ascontiguousarray(wx["solar_diffuse_watts_per_square_meter"]),
                      np.ascontiguousarray(wx["humidity_ratio_amb_kilograms_per_kilogram"]), pressure, True, consts,
                      cabin_parked)


def _precondition(grid, state, t_start, config, scenario, trace_drive):
    """Thermal management on the grid for PRECONDITION_SECONDS before ``t_start``, the car standing, nobody in it."""
    times = np.arange(int(PRECONDITION_SECONDS) + 1, dtype=float)
    wx = grid.at(t_start - PRECONDITION_SECONDS, times)
    n = times.shape[0]
    standing = _Standing(time_seconds=times, speed_meters_per_second=np.zeros(n),
                         pwr_battery_watts=np.zeros(n), pwr_motor_heat_watts=np.zeros(n),
                         energy_capacity_joules=trace_drive.energy_capacity_joules, soc_max=trace_drive.soc_max,
                         soc_min=trace_drive.soc_min)
    th = cosim.run(standing, scenario.replace(occupants=0, whr="S0", temp_whr_on_celsius=None,
                                              temp_whr_off_celsius=None, q_whr_watts=None),
                   config, weather=wx, initial=state)
    energy = float(cosim.time_integrals(th.timeseries["pwr_tms_watts"][None, :], times)[0])
    return cosim.final_state(th.timeseries), energy


@dataclasses.dataclass(frozen=True)
class _Standing:
    """A drive trace of a car standing still with no traction or auxiliary load (preconditioning)."""

    time_seconds: np.ndarray
    speed_meters_per_second: np.ndarray
    pwr_battery_watts: np.ndarray
    pwr_motor_heat_watts: np.ndarray
    energy_capacity_joules: float
    soc_max: float
    soc_min: float  # the bottom of the pack's window, as the drive's


def _aggregate(group: pd.DataFrame) -> dict[str, float]:
    dist = float(group["distance_km"].sum())
    e = float(group["energy_battery_chemical_kwh"].sum())
    e_no = float(group["energy_battery_chemical_no_tms_kwh"].sum())
    dur = group["duration_seconds"].to_numpy(float)
    return {
        "energy_kwh_per_100km": 100.0 * e / dist if dist > 0 else math.nan,
        "range_reduction_percent": 100.0 * (1.0 - e_no / e) if e > 0 else math.nan,
        "load_cabin_latent_avg_watts": float(np.sum(group["load_cabin_latent_avg_watts"].to_numpy(float) * dur)
                                             / dur.sum()) if dur.sum() > 0 else 0.0,
        "energy_defrost_kwh": float(group["energy_defrost_kwh"].sum()),
        "energy_tms_kwh": float(group["energy_tms_kwh"].sum()),
        "energy_precondition_grid_kwh": float(group["energy_precondition_grid_kwh"].sum()),
        "distance_km": dist,
        "trips": int(len(group)),
    }


def _monthly(trips: pd.DataFrame, year: pd.DataFrame) -> pd.DataFrame:
    means = climate.monthly_means(year)["temp_amb_celsius"]
    rows = []
    for month in range(1, 13):
        group = trips[trips["month"] == month]
        if group.empty:
            continue
        rows.append({"month": month, "temp_amb_mean_celsius": float(means.loc[month]), **_aggregate(group)})
    return pd.DataFrame(rows, columns=list(MONTHLY_COLUMNS))


def _year_summary(trips, monthly, year, vehicle, set_name, warning, whr, precondition, schedule) -> dict[str, Any]:
    total = _aggregate(trips)
    loss = trips["range_reduction_percent"].to_numpy(float)
    return {
        "climate": year.attrs.get("climate"),
        "site": climate.site_of(year).name,
        "vehicle": vehicle,
        "thermal_set": set_name,
        "vehicle_warning": warning,
        "whr": whr,
        "precondition": bool(precondition),
        "schedule": [dataclasses.asdict(t) for t in schedule],
        "trips": int(len(trips)),
        "distance_km": total["distance_km"],
        "energy_kwh_per_100km": total["energy_kwh_per_100km"],
        "energy_tms_kwh": total["energy_tms_kwh"],
        "tms_share_percent": 100.0 * total["energy_tms_kwh"] / float(trips["energy_battery_chemical_kwh"].sum()),
        "range_reduction_percent": total["range_reduction_percent"],
        "range_reduction_trip_percentiles": {f"p{q}": float(np.percentile(loss, q)) for q in (5, 25, 50, 75, 95)},
        "energy_defrost_kwh": total["energy_defrost_kwh"],
        "energy_precondition_grid_kwh": total["energy_precondition_grid_kwh"],
        "load_cabin_latent_avg_watts": total["load_cabin_latent_avg_watts"],
        "time_fog_risk_seconds": float(trips["time_fog_risk_seconds"].sum()),
        "capacity_limited_seconds": float(trips["capacity_limited_seconds"].sum()),
        "monthly": [{k: (int(v) if k in ("month", "trips") else float(v)) for k, v in r.items()}
                    for r in monthly.to_dict("records")],
    }


#: What a year campaign compares, by name: keyword arguments of :func:`simulate_year` beside the climate.
VARIANTS: dict[str, dict[str, Any]] = {
    "S0": {},
    "S1 (rule)": {"whr": "S1"},
    "S2 (rule)": {"whr": "S2"},
    "S0, cold-only PTC": {"battery_policy": "cold-only"},
    "S0, preconditioned": {"precondition": True},
}


def _year_job(job) -> tuple[dict[str, Any], pd.DataFrame]:
    """One year of a campaign (a top-level function: it runs in worker processes)."""
    c, v, vehicle, days, first_day = job
    r = simulate_year(c, vehicle=vehicle, days=days, first_day=first_day, **VARIANTS[v])
    annual = {"climate": c, "variant": v, "vehicle": vehicle,
              **{k: val for k, val in r.summary.items()
                 if k != "vehicle" and (isinstance(val, (int, float, str, bool)) or val is None)}}
    return annual, r.monthly.assign(climate=c, variant=v, vehicle=vehicle)


def year_campaign(climates: Sequence[str], variants: Sequence[str] = ("S0",), *,
                  vehicles: Sequence[str] = ("model3-sr",), days: int = 365, first_day: int = 1,
                  backend: str = "processes", workers: int | None = None, dask_address: str | None = None,
                  progress: bool = False) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Years for every climate, vehicle and variant (:data:`VARIANTS`): the annual summaries and the monthly tables.

    The years run in parallel (:func:`evtms.model.parallel.map_parallel`: ``serial``, ``processes`` or ``dask``).

    Returns
    -------
    tuple of pandas.DataFrame
        ``(annual, monthly)``: one row per climate, vehicle and variant (``climate``, ``variant``, ``vehicle`` and
        the scalar keys of :func:`simulate_year`'s summary), and the monthly tables stacked with the same three
        columns.
    """
    unknown = [v for v in variants if v not in VARIANTS]
    if unknown:
        raise ParameterError(f"year campaign: unknown variant(s) {', '.join(unknown)}; known: {', '.join(VARIANTS)}")
    for c in climates:
        climate.read_typical_year(c)  # every climate readable before any work
    jobs = [(c, v, car, int(days), int(first_day)) for c in climates for car in vehicles for v in variants]
    results = map_parallel(_year_job, jobs, backend=backend, workers=workers, dask_address=dask_address,
                           progress=progress, description="years")
    return (pd.DataFrame([a for a, _ in results]),
            pd.concat([m for _, m in results], ignore_index=True))
