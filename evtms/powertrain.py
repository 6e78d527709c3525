"""Powertrain: FASTSim 3 vehicle on a drive cycle, and range from battery energy.

The vehicle is NREL FASTSim 3.1.0's ``2022 Tesla Model 3 RWD thrml.yaml``
configured as the paper's Model 3 Standard Range (60 kWh pack of 2976 cells
of type 2170, 3.7 V nominal, 31 cells per brick, 96 bricks in series).
FASTSim's own cabin, HVAC and battery-thermal models are switched off: the
thermal layer of evtms sits outside FASTSim and its electrical power is
added to the traction battery power afterwards (FASTSim 3.1.0 has no
per-step auxiliary-load override).

What sets the no-TMS range (all physical parameters, none tuned on range):

* road load from the FASTSim file: drag coefficient 0.23, frontal area
  2.22 m², rolling resistance 0.007, test mass 1752 kg, wheel inertia;
* drive efficiency from the FASTSim file: motor efficiency curve
  (0.84–0.95), transmission 0.98, constant battery efficiency;
* a constant base auxiliary (low-voltage) load of 250 W from the file;
* the pack: 60 kWh nominal (paper) with FASTSim's usable SOC window
  0.05–0.98.
"""
from __future__ import annotations

import dataclasses
import functools
from pathlib import Path

import numpy as np

from evtms.battery import PackParameters
from evtms.cycles import cycle_speed_meters_per_second
from evtms.parameters import ParameterError

__all__ = [
    "MODEL3_SR",
    "PackParameters",
    "DriveTrace",
    "available_vehicles",
    "load_vehicle",
    "drive_trace",
    "range_meters",
    "METERS_PER_MILE",
]

METERS_PER_MILE = 1609.344
MODEL3_SR = "model3-sr"
"""Name of the default vehicle: the paper's Tesla Model 3 Standard Range."""
_MODEL3_RESOURCE = "2022 Tesla Model 3 RWD thrml.yaml"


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


def load_vehicle(vehicle: str = MODEL3_SR, pack: PackParameters | None = None):
    """Build a FASTSim ``Vehicle`` with its thermal models switched off.

    Parameters
    ----------
    vehicle : str
        ``"model3-sr"`` (the paper's Model 3 Standard Range, default), the
        name of a vehicle file shipped with FASTSim (see
        :func:`available_vehicles`) or a path to a FASTSim YAML file.
    pack : PackParameters, optional
        Pack of the Model 3 SR (only used for ``"model3-sr"``).
    """
    import fastsim

    names = [str(p) for p in fastsim.Vehicle.list_resources()]
    if vehicle == MODEL3_SR:
        veh = fastsim.Vehicle.from_resource(_MODEL3_RESOURCE)
    elif vehicle in names:
        veh = fastsim.Vehicle.from_resource(vehicle)
    elif Path(vehicle).suffix in (".yaml", ".yml") and Path(vehicle).is_file():
        try:
            veh = fastsim.Vehicle.from_file(str(vehicle))
        except Exception as exc:  # FASTSim raises plain exceptions on bad files
            raise ParameterError(f"--vehicle: cannot read {vehicle!r} as a FASTSim vehicle ({exc})".splitlines()[0]) from None
    else:
        raise ParameterError(
            f"--vehicle: unknown vehicle {vehicle!r}; allowed: {MODEL3_SR}, a FASTSim resource "
            f"({'; '.join(names)}) or a path to a .yaml file"
        )
    d = veh.to_dict()
    if "BEV" not in d.get("pt_type", {}):
        raise ParameterError(f"--vehicle: {vehicle!r} is not a battery-electric vehicle (BEV)")
    d = _strip_thermal(d)
    if vehicle == MODEL3_SR:
        pack = pack or PackParameters()
        d["pt_type"]["BEV"]["res"]["energy_capacity_joules"] = float(pack.energy_capacity_joules)
    return fastsim.Vehicle.from_dict(d)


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


@functools.lru_cache(maxsize=32)
def drive_trace(
    vehicle: str = MODEL3_SR, cycle: str = "wltc3b", repeats: int = 2, duration_seconds: float | None = None
) -> DriveTrace:
    """Run FASTSim on a cycle and return the 1 Hz powertrain trace (cached).

    The trace does not depend on the thermal state, so it is computed once
    per (vehicle, cycle, repeats, duration) and reused, e.g. by every
    evaluation of a genetic-algorithm run.
    """
    import fastsim

    speed = cycle_speed_meters_per_second(cycle, repeats, duration_seconds)
    veh = load_vehicle(vehicle)
    vd = veh.to_dict()
    res = vd["pt_type"]["BEV"]["res"]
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
        sd = fastsim.SimDrive(veh, _build_cycle(speed))
        sd.run()
        df = sd.to_dataframe()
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
    )


def range_meters(trace: DriveTrace, pwr_tms_watts: np.ndarray | float | None = None) -> float:
    """Driving range from usable battery energy and energy per distance over the cycle.

    ``range = E_usable / ((E_traction + E_TMS) / distance)``, where the
    energies are the integrals of the battery power (FASTSim) and of the
    TMS electrical power over the cycle. Returns NaN for a cycle without
    distance (parked).

    Parameters
    ----------
    trace : DriveTrace
        Powertrain trace.
    pwr_tms_watts : array or float, optional
        TMS electrical power per sample (added to battery power).
    """
    dist = float(trace.distance_meters[-1])
    if dist <= 0.0:
        return float("nan")
    dt = trace.dt_seconds
    energy = float(np.dot(trace.pwr_battery_watts, dt))
    if pwr_tms_watts is not None:
        energy += float(np.dot(np.broadcast_to(pwr_tms_watts, dt.shape), dt))
    if energy <= 0.0:
        return float("inf")
    return trace.energy_usable_joules * dist / energy
