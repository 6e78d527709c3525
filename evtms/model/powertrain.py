"""Powertrain: FASTSim 3 vehicle on a drive cycle in the weather, and range from battery energy.

The vehicle is NREL FASTSim 3.1.0's ``2022 Tesla Model 3 RWD thrml.yaml``
configured as the paper's Model 3 Standard Range (60 kWh pack of 2976 cells
of type 2170, 3.7 V nominal, 31 cells per brick, 96 bricks in series).
FASTSim's own cabin, HVAC and battery-thermal models are switched off: the
thermal layer of evtms sits outside FASTSim and its electrical power is
added to the traction battery power afterwards (FASTSim 3.1.0 has no
per-step auxiliary-load override).

What sets the energy of a drive (all physical parameters, none tuned on range):

* road load from the FASTSim file: drag coefficient 0.23, frontal area
  2.22 m², rolling resistance 0.007, test mass 1752 kg, wheel inertia;
  the weather enters through the air density of the ambient and altitude
  and the ISO 28580 temperature correction of the tyres
  (:mod:`evtms.components.road`): FASTSim runs with its drag coefficient
  scaled to the ambient density and its rolling-resistance coefficient
  scaled to the ambient, so the motor's operating points, losses and
  regeneration follow the changed road load (one FASTSim run per
  vehicle, cycle, ambient and altitude, cached);
* drive efficiency from the FASTSim file: motor efficiency curve
  (0.84–0.95), transmission 0.98;
* a constant base auxiliary (low-voltage) load of 250 W from the file;
* the pack: 60 kWh nominal (paper) with FASTSim's usable SOC window
  0.05–0.98.  The battery's own losses, its power limits and its state of
  charge come from the equivalent circuit of the thermal layer
  (:func:`evtms.components.battery.battery_electrical`), which knows the
  pack temperature; FASTSim's constant battery efficiency is not used for
  range (it only sets :func:`max_repeats`, FASTSim's own lap limit).
"""
from __future__ import annotations

import dataclasses
import functools
import hashlib
import math
import re
from pathlib import Path

import numpy as np

from evtms.components.battery import PackParameters
from evtms.components.road import (ROAD_LOAD, air_density_kilograms_per_cubic_meter, drag_coefficient_factor,
                                   rolling_resistance_factor)
from evtms.model.cycles import cycle_speed_meters_per_second
from evtms.core.parameters import ParameterError

__all__ = [
    "MODEL3_SR",
    "PackParameters",
    "DriveTrace",
    "available_vehicles",
    "load_vehicle",
    "drive_trace",
    "range_meters",
    "road_load_conditions",
    "TEMP_ROAD_REFERENCE_CELSIUS",
    "max_repeats",
    "check_repeats",
    "check_vehicle",
    "METERS_PER_MILE",
]

METERS_PER_MILE = 1609.344
MODEL3_SR = "model3-sr"
"""Name of the default vehicle: the paper's Tesla Model 3 Standard Range."""
_MODEL3_RESOURCE = "2022 Tesla Model 3 RWD thrml.yaml"
#: Ambient of a drive trace requested without one (the ISO 28580 reference of the tyres), °C.
TEMP_ROAD_REFERENCE_CELSIUS = ROAD_LOAD.temp_rolling_reference_celsius


@dataclasses.dataclass(frozen=True)
class DriveTrace:
    """1 Hz powertrain result of one vehicle on one cycle (read-only arrays).

    Attributes
    ----------
    time_seconds, speed_meters_per_second, distance_meters : ndarray
        Time, achieved speed and cumulative distance.
    pwr_battery_watts : ndarray
        Traction battery electrical output, signed (positive = discharge),
        including FASTSim's base auxiliary load and excluding the TMS.
    pwr_motor_in_watts, pwr_motor_out_watts : ndarray
        Motor electrical input and mechanical output (negative in regeneration).
    pwr_motor_heat_watts : ndarray
        Motor heat Q_mot = |P_in − P_out| (Eq. 18), always ≥ 0.
    soc : ndarray
        State of charge from FASTSim without TMS load.
    energy_capacity_joules, soc_min, soc_max : float
        Pack energy and usable SOC window.
    vehicle : str
        Vehicle name or path.
    battery_efficiency : float
        FASTSim's (constant) battery efficiency, for reference only: evtms
        computes the battery's losses with its equivalent circuit.
    air_density_kilograms_per_cubic_meter : float
        Air density of the drag force (:mod:`evtms.components.road`).
    factor_rolling_resistance : float
        Factor on the vehicle file's rolling-resistance coefficient (tyre temperature correction).
    energy_drag_joules, energy_rolling_resistance_joules : float
        Aerodynamic and rolling-resistance energy at the wheels over the drive (FASTSim), J.
    """

    time_seconds: np.ndarray
    speed_meters_per_second: np.ndarray
    distance_meters: np.ndarray
    pwr_battery_watts: np.ndarray
    pwr_motor_in_watts: np.ndarray
    pwr_motor_out_watts: np.ndarray
    pwr_motor_heat_watts: np.ndarray
    soc: np.ndarray
    energy_capacity_joules: float
    soc_min: float
    soc_max: float
    vehicle: str
    battery_efficiency: float = 1.0
    air_density_kilograms_per_cubic_meter: float = 1.2
    factor_rolling_resistance: float = 1.0
    energy_drag_joules: float = 0.0
    energy_rolling_resistance_joules: float = 0.0

    @property
    def energy_usable_joules(self) -> float:
        """Usable battery energy: capacity × (SOC_max − SOC_min)."""
        return self.energy_capacity_joules * (self.soc_max - self.soc_min)

    @property
    def dt_seconds(self) -> np.ndarray:
        """Step lengths; element i is the length of the step ending at sample i (element 0 is 0)."""
        return np.diff(self.time_seconds, prepend=self.time_seconds[0])


def available_vehicles() -> list[str]:
    """Vehicle names accepted by :func:`load_vehicle` (besides a path to a YAML file)."""
    import fastsim

    return [MODEL3_SR] + [str(p) for p in fastsim.Vehicle.list_resources()]


def _strip_thermal(d: dict) -> dict:
    """Switch FASTSim's own cabin, HVAC and battery-thermal models off."""
    d = dict(d)
    if "hvac" in d:
        d["hvac"] = "None"
    if "cabin" in d:
        d["cabin"] = "None"
    pt = d.get("pt_type", {})
    if "BEV" in pt and isinstance(pt["BEV"].get("res"), dict) and "thrml" in pt["BEV"]["res"]:
        res = pt["BEV"]["res"]
        res["thrml"] = "None"
        eff = res.get("eff_interp")
        if isinstance(eff, dict) and "Constant" not in eff:
            # A temperature-dependent efficiency table needs FASTSim's battery-thermal model;
            # without it, use the table's median efficiency as a constant.
            inner = next(iter(eff.values()))
            values = np.asarray(inner["data"]["values"]["data"], dtype=float).ravel()
            res["eff_interp"] = {"Constant": float(np.median(values))}
    return d


def _read_vehicle_file(vehicle: str) -> str:
    """Text of a vehicle YAML file (one read, so the cache key and the loaded vehicle agree)."""
    try:
        return Path(vehicle).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ParameterError(f"Scenario.vehicle: cannot read {vehicle!r} ({exc.__class__.__name__})") from None


def _vehicle_key(vehicle: str) -> tuple[str, str | None]:
    """Cache key of a vehicle: its name, plus the SHA-256 of the file's content for a YAML path.

    Keying by content (not by path) means that editing a vehicle file between
    two runs in one process is seen by the second run.
    """
    if vehicle != MODEL3_SR and Path(vehicle).suffix in (".yaml", ".yml") and Path(vehicle).is_file():
        return vehicle, hashlib.sha256(_read_vehicle_file(vehicle).encode("utf-8")).hexdigest()
    return vehicle, None


def load_vehicle(vehicle: str = MODEL3_SR, energy_capacity_joules: float | None = None):
    """Build a FASTSim ``Vehicle`` with its thermal models switched off.

    Every numeric field that the powertrain uses is checked (finite, in a
    physically sensible range, see :func:`check_vehicle`) before FASTSim
    simulates anything with it.

    Parameters
    ----------
    vehicle : str
        ``"model3-sr"`` (the paper's Model 3 Standard Range, default), the
        name of a vehicle file shipped with FASTSim (see
        :func:`available_vehicles`) or a path to a FASTSim YAML file.
    energy_capacity_joules : float, optional
        Pack energy, J (the thermal set's :class:`~evtms.components.battery.PackParameters`); default: the
        file's, and the paper's 60 kWh for ``"model3-sr"``.
    """
    import fastsim

    names = [str(p) for p in fastsim.Vehicle.list_resources()]
    if vehicle == MODEL3_SR:
        veh = fastsim.Vehicle.from_resource(_MODEL3_RESOURCE)
    elif vehicle in names:
        veh = fastsim.Vehicle.from_resource(vehicle)
    elif Path(vehicle).suffix in (".yaml", ".yml") and Path(vehicle).is_file():
        text = _read_vehicle_file(vehicle)
        try:
            veh = fastsim.Vehicle.from_yaml(text)
        except Exception as exc:  # FASTSim raises plain exceptions on bad files
            raise ParameterError(f"Scenario.vehicle: cannot read {vehicle!r} as a FASTSim vehicle ({exc})".splitlines()[0]) from None
    else:
        raise ParameterError(
            f"Scenario.vehicle: unknown vehicle {vehicle!r}; allowed: {MODEL3_SR}, a FASTSim resource "
            f"({'; '.join(names)}) or a path to a .yaml file"
        )
    d = veh.to_dict()
    if "BEV" not in d.get("pt_type", {}):
        raise ParameterError(f"Scenario.vehicle: {vehicle!r} is not a battery-electric vehicle (BEV)")
    d = _strip_thermal(d)
    if energy_capacity_joules is None and vehicle == MODEL3_SR:
        energy_capacity_joules = PackParameters().energy_capacity_joules
    if energy_capacity_joules is not None:
        d["pt_type"]["BEV"]["res"]["energy_capacity_joules"] = float(energy_capacity_joules)
    check_vehicle(d, vehicle)
    try:
        return fastsim.Vehicle.from_dict(d)
    except Exception as exc:  # FASTSim rejects inconsistent files with plain exceptions
        raise ParameterError(f"Scenario.vehicle: {vehicle!r} is not a valid FASTSim vehicle ({exc})".splitlines()[0]) from None


#: Numeric vehicle fields the powertrain uses: dotted path → (low, high, unit, required).
#: Inclusive ranges that every road vehicle meets; FASTSim itself checks none of them
#: (a NaN drag coefficient crashes it, a zero capacity fails inside the solver).
VEHICLE_FIELDS: dict[str, tuple[float, float, str, bool]] = {
    "mass_kilograms": (100.0, 60000.0, "kg", False),
    "pwr_aux_base_watts": (0.0, 50000.0, "W", True),
    "chassis.drag_coef": (0.05, 2.0, "", True),
    "chassis.frontal_area_square_meters": (0.3, 20.0, "m2", True),
    "chassis.wheel_rr_coef": (0.0, 0.1, "", True),
    "chassis.wheel_inertia_kilogram_square_meters": (0.0, 100.0, "kg m2", True),
    "chassis.num_wheels": (2.0, 64.0, "", True),
    "chassis.wheel_radius_meters": (0.1, 2.0, "m", True),
    "chassis.cg_height_meters": (-5.0, 5.0, "m", True),
    "chassis.wheel_fric_coef": (0.05, 2.0, "", True),
    "chassis.drive_axle_weight_frac": (0.0, 1.0, "", True),
    "chassis.wheel_base_meters": (0.5, 30.0, "m", True),
    "chassis.mass_kilograms": (0.0, 60000.0, "kg", False),
    "chassis.glider_mass_kilograms": (0.0, 60000.0, "kg", False),
    "chassis.cargo_mass_kilograms": (0.0, 60000.0, "kg", False),
    "pt_type.BEV.mass_kilograms": (0.0, 60000.0, "kg", False),
    "pt_type.BEV.res.energy_capacity_joules": (1e6, 1e10, "J", True),
    "pt_type.BEV.res.pwr_out_max_watts": (1e4, 1e7, "W", True),
    "pt_type.BEV.res.min_soc": (0.0, 0.99, "", True),
    "pt_type.BEV.res.max_soc": (0.01, 1.0, "", True),
    "pt_type.BEV.res.mass_kilograms": (0.0, 60000.0, "kg", False),
    "pt_type.BEV.res.specific_energy_joules_per_kilogram": (1e3, 1e8, "J/kg", False),
    "pt_type.BEV.res.eff_interp": (0.5, 1.0, "", True),
    "pt_type.BEV.em.pwr_out_max_watts": (1e4, 5e6, "W", True),
    "pt_type.BEV.em.mass_kilograms": (0.0, 10000.0, "kg", False),
    "pt_type.BEV.em.specific_pwr_watts_per_kilogram": (1.0, 1e5, "W/kg", False),
    "pt_type.BEV.em.eff_interp_achieved": (0.1, 1.0, "", True),
    "pt_type.BEV.em.eff_interp_at_max_input": (0.1, 1.0, "", False),
    "pt_type.BEV.transmission.eff_interp": (0.5, 1.0, "", True),
    "pt_type.BEV.transmission.mass_kilograms": (0.0, 10000.0, "kg", False),
}


def _interp_values(x) -> list:
    """The efficiency values of a FASTSim interpolator: a number, ``{"Constant": x}`` or a table."""
    if not isinstance(x, dict):
        return [x]
    if "Constant" in x:
        return [x["Constant"]]
    out = []
    for key, value in x.items():
        if key == "values" and isinstance(value, dict) and "data" in value:
            out.extend(np.asarray(value["data"], dtype=object).ravel().tolist())
        elif isinstance(value, dict):
            out.extend(_interp_values(value))
    return out


def _non_finite(x, path: str):
    """First (path, value) below ``x`` that is a non-finite number (the run state and history are skipped)."""
    if isinstance(x, bool):
        return None
    if isinstance(x, float) and not math.isfinite(x):
        return path, x
    items = x.items() if isinstance(x, dict) else enumerate(x) if isinstance(x, list) else ()
    for key, value in items:
        if key in ("state", "history"):
            continue
        sub = f"{path}.{key}" if isinstance(key, str) else f"{path}[{key}]"
        found = _non_finite(value, sub.lstrip("."))
        if found:
            return found
    return None


def check_vehicle(d: dict, vehicle: str) -> None:
    """Check the numeric fields of a FASTSim BEV dict that the powertrain uses.

    Raises :class:`ParameterError` with one line naming ``Scenario.vehicle``, the
    field (dotted path in the FASTSim file) and its allowed range.
    """
    for path, (lo, hi, unit, required) in VEHICLE_FIELDS.items():
        node = d
        for part in path.split("."):
            node = node.get(part) if isinstance(node, dict) else None
        if node is None:
            if required:
                raise ParameterError(f"Scenario.vehicle={vehicle!r}: {path} is missing; allowed range [{lo:g}, {hi:g}] {unit}".rstrip())
            continue
        values = _interp_values(node) if path.endswith(("eff_interp", "eff_interp_achieved", "eff_interp_at_max_input")) else [node]
        for value in values:
            ok = isinstance(value, (int, float)) and not isinstance(value, bool) and lo <= value <= hi
            if not ok:
                u = f" {unit}" if unit else ""
                raise ParameterError(
                    f"Scenario.vehicle={vehicle!r}: {path} = {value!r} is outside the allowed range [{lo:g}, {hi:g}]{u}"
                )
    found = _non_finite(d, "")
    if found:
        raise ParameterError(f"Scenario.vehicle={vehicle!r}: {found[0]} = {found[1]} is not a finite number")
    res = d["pt_type"]["BEV"]["res"]
    if res["max_soc"] - res["min_soc"] < 0.01:
        raise ParameterError(
            f"Scenario.vehicle={vehicle!r}: pt_type.BEV.res.min_soc = {res['min_soc']} must be at least 0.01 below "
            f"max_soc = {res['max_soc']}"
        )


def _build_cycle(speed: np.ndarray):
    import fastsim

    n = len(speed)
    return fastsim.Cycle.from_dict(
        {
            "time_seconds": np.arange(n, dtype=float).tolist(),
            "speed_meters_per_second": np.asarray(speed, dtype=float).tolist(),
            "init_elev_meters": 0.0,
            "dist_meters": [],
            "grade": [],
            "elev_meters": [],
            "pwr_max_chrg_watts": [],
            "temp_amb_air_kelvin": [],
            "pwr_solar_load_watts": [],
            "grade_interp": 0.0,
            "elev_interp": 0.0,
        }
    )


def road_load_conditions(temp_amb_celsius: float = TEMP_ROAD_REFERENCE_CELSIUS, altitude_meters: float = 0.0,
                         temp_tyre_celsius: float | None = None) -> tuple[float, float]:
    """Air density and rolling-resistance factor of a drive (:mod:`evtms.components.road`).

    Parameters
    ----------
    temp_amb_celsius : float
        Ambient air temperature, °C (sets the air density).
    altitude_meters : float
        Altitude above sea level, m (standard-atmosphere pressure).
    temp_tyre_celsius : float, optional
        Temperature of the tyres' rolling-resistance correction (default: the ambient).

    Returns
    -------
    tuple of float
        ``(air_density_kilograms_per_cubic_meter, factor_rolling_resistance)``.
    """
    tyre = temp_amb_celsius if temp_tyre_celsius is None else temp_tyre_celsius
    return (air_density_kilograms_per_cubic_meter(temp_amb_celsius, altitude_meters),
            rolling_resistance_factor(tyre))


def drive_trace(
    vehicle: str = MODEL3_SR, cycle: str = "wltc3b", repeats: int = 2, duration_seconds: float | None = None,
    *, air_density_kilograms_per_cubic_meter: float | None = None, factor_rolling_resistance: float = 1.0,
    energy_capacity_joules: float | None = None,
) -> DriveTrace:
    """Run FASTSim on a cycle and return the 1 Hz powertrain trace (cached).

    The trace does not depend on the thermal state, so it is computed once
    per (vehicle content, cycle, repeats, duration, road load) and reused, e.g. by every
    evaluation of a genetic-algorithm run. A vehicle file is keyed by its
    content, so an edited file is simulated afresh.

    Parameters
    ----------
    air_density_kilograms_per_cubic_meter : float, optional
        Air density of the drag force (default: that of
        :data:`TEMP_ROAD_REFERENCE_CELSIUS` at sea level); FASTSim runs with its
        drag coefficient scaled by the ratio to its own constant density
        (:func:`evtms.components.road.drag_coefficient_factor`).
    factor_rolling_resistance : float
        Factor on the file's rolling-resistance coefficient
        (:func:`road_load_conditions` gives both for an ambient).
    energy_capacity_joules : float, optional
        Pack energy (the thermal set's pack, :func:`load_vehicle`); default: the file's (the paper's for
        ``"model3-sr"``).

    Raises :class:`ParameterError` (one line) if the vehicle cannot follow
    the cycle, or if ``repeats`` laps need more than the usable battery
    energy (see :func:`max_repeats`); FASTSim is never left to fail.
    """
    if air_density_kilograms_per_cubic_meter is None:
        air_density_kilograms_per_cubic_meter = road_load_conditions()[0]
    key = _vehicle_key(vehicle)
    road = dict(air_density_kilograms_per_cubic_meter=float(air_density_kilograms_per_cubic_meter),
                factor_rolling_resistance=float(factor_rolling_resistance),
                energy_capacity_joules=None if energy_capacity_joules is None else float(energy_capacity_joules))
    if cycle != "parked" and repeats > 1:
        check_repeats(vehicle, cycle, repeats, **road)
    try:
        return _drive_trace(vehicle, key, cycle, repeats, duration_seconds, road["air_density_kilograms_per_cubic_meter"],
                            road["factor_rolling_resistance"], road["energy_capacity_joules"])
    except RuntimeError as exc:  # FASTSim's solver could not follow the speed trace
        raise ParameterError(_follow_error(vehicle, cycle, repeats, str(exc))) from None


def check_repeats(vehicle: str = MODEL3_SR, cycle: str = "wltc3b", repeats: int = 2, **road: float) -> None:
    """Raise :class:`ParameterError` unless ``vehicle`` can drive ``repeats`` laps of ``cycle``.

    Checks the vehicle file, that the vehicle follows one lap, and the lap
    limit of :func:`max_repeats` at the road load ``road`` (the keywords of
    :func:`drive_trace`; default: the 25 °C reference); cheap after the first
    call (one cached one-lap FASTSim run). Use it before a sweep or
    optimisation so that the error comes before any work starts.
    """
    if cycle == "parked":
        load_vehicle(vehicle, road.get("energy_capacity_joules"))
        return
    limit = max_repeats(vehicle, cycle, **road)
    if repeats > limit:
        lap = drive_trace(vehicle, cycle, 1, **road)
        allowed = f"allowed range [1, {limit}]" if limit else "not even one lap"
        where = ""
        if road.get("air_density_kilograms_per_cubic_meter") is not None:
            where = (f" at this ambient's road load (air {lap.air_density_kilograms_per_cubic_meter:.3g} kg/m3, "
                     f"rolling resistance x{lap.factor_rolling_resistance:.3g})")
        raise ParameterError(
            f"Scenario.repeats={repeats} is more than vehicle {vehicle!r} can drive on Scenario.cycle={cycle}{where}: "
            f"{_lap_energy_joules(lap) / 3.6e6:.3g} kWh per lap from {lap.energy_usable_joules / 3.6e6:.3g} kWh "
            f"usable (SOC {lap.soc_min:g}-{lap.soc_max:g}); {allowed}"
        )


def _follow_error(vehicle: str, cycle: str, repeats: int, text: str) -> str:
    """One line for a FASTSim run that failed to follow the cycle."""
    step = re.search(r"time step: (\d+)", text)
    prescribed = re.search(r"prescribed speed: ([-\d.e+]+) mph", text)
    achieved = re.search(r"achieved speed: ([-\d.e+]+) mph", text)
    where = f" at t = {step.group(1)} s" if step else ""
    if prescribed and achieved:
        where += (f" (reaches {float(achieved.group(1)) * 1.609344:.3g} of the prescribed "
                  f"{float(prescribed.group(1)) * 1.609344:.3g} km/h)")
    laps = f" Scenario.repeats={repeats}" if repeats > 1 else ""
    return f"Scenario.vehicle={vehicle!r} cannot follow Scenario.cycle={cycle}{laps}: FASTSim fails{where}"


def _lap_energy_joules(lap: DriveTrace) -> float:
    """Chemical battery energy of one lap, from FASTSim's SOC (battery losses included)."""
    return float(lap.soc[0] - lap.soc[-1]) * lap.energy_capacity_joules


def max_repeats(vehicle: str = MODEL3_SR, cycle: str = "wltc3b", **road: float) -> int:
    """Most back-to-back laps of ``cycle`` the usable battery energy lasts (FASTSim, without TMS).

    ``floor(E_usable / E_lap)`` with ``E_lap`` the SOC drop of one lap (cached
    one-lap FASTSim run) times the capacity; for the Model 3 SR this is 21 WLTC
    3b, 49 UDDS and 34 HWFET laps at the 25 °C reference road load, exactly where FASTSim's own run stops
    meeting the trace (fewer in the cold: ``road`` takes the road-load keywords
    of :func:`drive_trace`). Raises :class:`ParameterError` if the vehicle cannot
    follow one lap.
    """
    lap = drive_trace(vehicle, cycle, 1, **road)
    energy = _lap_energy_joules(lap)
    if energy <= 0.0:  # a lap that recharges the battery (downhill) never depletes it
        return 10**9
    return max(0, int(lap.energy_usable_joules // energy))


@functools.lru_cache(maxsize=64)
def _drive_trace(vehicle: str, vehicle_key: tuple, cycle: str, repeats: int, duration_seconds: float | None,
                 air_density: float, factor_rr: float, energy_capacity_joules: float | None = None) -> DriveTrace:
    """:func:`drive_trace` for one vehicle content (``vehicle_key``, from :func:`_vehicle_key`) and road load."""
    import fastsim

    speed = cycle_speed_meters_per_second(cycle, repeats, duration_seconds)
    veh = load_vehicle(vehicle, energy_capacity_joules)
    vd = veh.to_dict()
    res = vd["pt_type"]["BEV"]["res"]
    energy_drag = energy_rr = 0.0
    if cycle == "parked":
        # FASTSim needs motion to be meaningful; a parked car only draws its base auxiliary load.
        n = len(speed)
        zeros = np.zeros(n)
        aux = float(vd.get("pwr_aux_base_watts", 0.0) or 0.0)
        pwr_bat = np.full(n, aux)
        pwr_bat[0] = 0.0
        e = np.cumsum(pwr_bat)
        soc = res["max_soc"] - e / res["energy_capacity_joules"]
        arrays = dict(
            time_seconds=np.arange(n, dtype=float),
            speed_meters_per_second=zeros,
            distance_meters=zeros.copy(),
            pwr_battery_watts=pwr_bat,
            pwr_motor_in_watts=zeros.copy(),
            pwr_motor_out_watts=zeros.copy(),
            pwr_motor_heat_watts=zeros.copy(),
            soc=soc,
        )
    else:
        # the weather's road load: FASTSim's constant air density turned into the ambient one through the drag
        # coefficient, and the tyres' rolling-resistance coefficient at the ambient
        vd["chassis"]["drag_coef"] = float(vd["chassis"]["drag_coef"]) * drag_coefficient_factor(air_density)
        vd["chassis"]["wheel_rr_coef"] = float(vd["chassis"]["wheel_rr_coef"]) * factor_rr
        sd = fastsim.SimDrive(fastsim.Vehicle.from_dict(vd), _build_cycle(speed))
        sd.run()
        df = sd.to_dataframe()
        energy_drag = float(df["veh.history.energy_drag_joules"].iloc[-1])
        energy_rr = float(df["veh.history.energy_rr_joules"].iloc[-1])
        em = "veh.pt_type.BEV.em.history."
        rs = "veh.pt_type.BEV.res.history."
        p_in = df[em + "pwr_elec_prop_in_watts"].to_numpy() - df[em + "pwr_elec_dyn_brake_watts"].to_numpy()
        p_out = df[em + "pwr_mech_prop_out_watts"].to_numpy() - df[em + "pwr_mech_dyn_brake_watts"].to_numpy()
        arrays = dict(
            time_seconds=df["veh.history.time_seconds"].to_numpy(dtype=float),
            speed_meters_per_second=df["veh.history.speed_ach_meters_per_second"].to_numpy(dtype=float),
            distance_meters=df["veh.history.dist_meters"].to_numpy(dtype=float),
            pwr_battery_watts=df[rs + "pwr_out_electrical_watts"].to_numpy(dtype=float),
            pwr_motor_in_watts=p_in,
            pwr_motor_out_watts=p_out,
            pwr_motor_heat_watts=df[em + "pwr_loss_watts"].to_numpy(dtype=float),
            soc=df[rs + "soc"].to_numpy(dtype=float),
        )
    for a in arrays.values():
        a.setflags(write=False)
    return DriveTrace(
        **arrays,
        energy_capacity_joules=float(res["energy_capacity_joules"]),
        soc_min=float(res["min_soc"]),
        soc_max=float(res["max_soc"]),
        vehicle=vehicle,
        battery_efficiency=_battery_efficiency(res, arrays),
        air_density_kilograms_per_cubic_meter=air_density,
        factor_rolling_resistance=factor_rr,
        energy_drag_joules=energy_drag,
        energy_rolling_resistance_joules=energy_rr,
    )


def _battery_efficiency(res: dict, arrays: dict) -> float:
    """The constant battery efficiency of a FASTSim pack (see :func:`_strip_thermal`).

    Other efficiency models are represented by the constant that reproduces
    FASTSim's state-of-charge drop over the trace.
    """
    eff = res.get("eff_interp")
    if isinstance(eff, dict) and "Constant" in eff:
        return float(eff["Constant"])
    p = arrays["pwr_battery_watts"]
    dt = np.diff(arrays["time_seconds"], prepend=arrays["time_seconds"][0])
    chem = float((arrays["soc"][0] - arrays["soc"][-1]) * res["energy_capacity_joules"])
    e_dis = float(np.sum(np.where(p > 0.0, p, 0.0) * dt))
    e_chg = float(np.sum(np.where(p < 0.0, p, 0.0) * dt))
    if e_dis <= 0.0 or chem <= 0.0:
        return 1.0
    # chem = e_dis / eta + e_chg * eta  ->  e_chg eta^2 - chem eta + e_dis = 0
    if e_chg == 0.0:
        return min(1.0, e_dis / chem)
    disc = chem * chem - 4.0 * e_chg * e_dis
    return min(1.0, float((chem - np.sqrt(disc)) / (2.0 * e_chg)))


def range_meters(trace: DriveTrace, energy_battery_chemical_joules: float) -> float:
    """Driving range from usable battery energy and chemical energy per distance over the cycle.

    ``range = E_usable / (E_chemical / distance)``, where ``E_chemical`` is
    the energy the state of charge loses over the drive (terminal energy
    plus the battery's own losses, :func:`evtms.components.battery.battery_electrical`).
    Returns NaN for a cycle without distance (parked) and infinity for a
    drive that charges the battery.
    """
    dist = float(trace.distance_meters[-1])
    if dist <= 0.0:
        return float("nan")
    if energy_battery_chemical_joules <= 0.0:
        return float("inf")
    return trace.energy_usable_joules * dist / energy_battery_chemical_joules
