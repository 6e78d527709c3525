"""Vehicle thermal sets: each car's thermal architecture and its physical values, as data.

A *thermal set* is a TOML file in the package's data (``evtms/data/vehicles/<name>.toml``) or a
path a user gives.  It names its car (``[vehicle]``: title, the FASTSim vehicle resource it belongs
to, its thermal architecture in words and what that rests on) and gives, section by section of
:class:`~evtms.model.cosim.ThermalConfig`, the values that differ from the declared defaults::

    [vehicle]
    name = "leaf-30"
    title = "2016 Nissan Leaf 30 kWh"
    fastsim_resource = "2016 Nissan Leaf 30 kWh thrml.yaml"
    architecture = "resistive cabin heat, passive air-cooled pack"
    source = "..."

    [pack]
    cells_total = { value = 192, source = "..." }
    [battery]
    mass_cell_kilograms = { value = 0.80, source = "engineering estimate: ...", plausible = [0.75, 0.9] }

Every value goes through the declaration of its parameter (:mod:`evtms.core.parameters`: type,
bounds, choices, unit); every entry has a source, and an estimate (a source that says
``estimate``) has a plausible range inside the bounds that contains the value.  A set for any car
but the paper's must give the vehicle-specific entries of :data:`REQUIRED_ENTRIES` (pack, cells,
cabin geometry and glazing, heat sources, ratings); the remaining parameters (fluid and cell
chemistry properties, control set points and gains, the refrigerant circuit's limits) are shared
with the declared defaults.  The declared defaults are the paper's Tesla Model 3 Standard Range:
the ``model3-sr`` set gives no entries.

Selection (:func:`thermal_set_for`): a vehicle picks its own set (``model3-sr`` and every FASTSim
resource a set names); ``thermal_set`` (``--thermal-set NAME|PATH``) overrides it; a vehicle without
a set (a user's YAML, a FASTSim file no set names) runs with the Model 3 SR set scaled to its FASTSim
data (:func:`scaled_thermal_set`: pack energy, test mass, frontal area), with a one-line warning
naming it.  The motor's losses always come from the vehicle's own FASTSim motor map (the drive
trace); a set holds the motor's thermal mass and its loop.
"""
from __future__ import annotations

import dataclasses
import functools
import math
import tomllib
from pathlib import Path
from typing import Any

from evtms.core.parameters import ParameterError, check_value, format_number
from evtms.core.paths import data_file
from evtms.model.cosim import SECTIONS, ThermalConfig
from evtms.model.powertrain import MODEL3_SR, available_vehicles, load_vehicle

__all__ = ["ThermalSet", "SetEntry", "REQUIRED_ENTRIES", "DEFAULT_SET", "thermal_set_names", "load_thermal_set",
           "read_thermal_set", "vehicle_set_name", "vehicle_table", "thermal_set_for", "scaled_thermal_set", "architecture_of",
           "SCALED_PREFIX"]

#: The set of the declared defaults: the paper's Tesla Model 3 Standard Range.
DEFAULT_SET = "model3-sr"
#: Name of a set scaled from :data:`DEFAULT_SET` to a vehicle without its own (followed by the vehicle).
SCALED_PREFIX = "model3-sr scaled to "

#: Entries every set but :data:`DEFAULT_SET` gives: what makes a car's thermal system its own
#: (``section -> names``); the ``liquid`` and ``pouch`` ones apply to liquid packs and pouch cells.
REQUIRED_ENTRIES: dict[str, tuple[str, ...]] = {
    "pack": ("cells_total", "cells_per_brick", "bricks_in_series", "voltage_cell_nominal_volts",
             "energy_capacity_joules"),
    "battery": ("pack_cooling", "format_cell", "height_cell_meters", "mass_cell_kilograms",
                "specific_heat_cell_joules_per_kilogram_kelvin", "resistance_cell_ohms", "area_bottom_square_meters",
                "length_underbody_flow_meters", "resistance_enclosure_square_meter_kelvin_per_watt"),
    "cabin": ("mass_shell_kilograms", "area_shell_sunlit_square_meters", "area_shell_outer_square_meters",
              "area_shell_inner_square_meters", "mass_interior_kilograms", "area_window_sunlit_square_meters",
              "area_interior_square_meters", "volume_cabin_air_cubic_meters"),
    "heat_pump": ("cabin_heating_source", "motor_heat_recovery", "area_front_heat_exchanger_square_meters"),
    "control": ("pwr_backup_heater_rated_watts",),
    "motor": ("mass_motor_kilograms",),
}
_REQUIRED_LIQUID = {"battery": ("contact_fraction_side_area", "h_coolant_watts_per_square_meter_kelvin",
                                "capacitance_coolant_loop_joules_per_kelvin"),
                    "control": ("pwr_ptc_rated_watts",)}
_REQUIRED_POUCH = {"battery": ("width_cell_meters",)}
_REQUIRED_CYLINDRICAL = {"battery": ("diameter_cell_meters",)}
_VEHICLE_KEYS = {"name": True, "title": True, "fastsim_resource": False, "architecture": True, "source": True}


@dataclasses.dataclass(frozen=True)
class SetEntry:
    """One value of a thermal set, with its source and (for an estimate) its plausible range."""

    section: str
    name: str
    value: Any
    source: str
    plausible: tuple[float, float] | None = None


@dataclasses.dataclass(frozen=True)
class ThermalSet:
    """A car's thermal architecture and values (see the module docstring).

    Attributes
    ----------
    name, title : str
        Short name (the file's stem for a shipped set) and the car's name.
    fastsim_resource : str or None
        The FASTSim vehicle resource the set belongs to.
    architecture, source : str
        The thermal architecture in words, and what it rests on.
    entries : tuple of SetEntry
        The values that differ from the declared defaults.
    config : ThermalConfig
        The declared defaults with the entries applied.
    path : str
        Where the set was read from (``""`` for a scaled set).
    """

    name: str
    title: str
    fastsim_resource: str | None
    architecture: str
    source: str
    entries: tuple[SetEntry, ...]
    config: ThermalConfig = dataclasses.field(repr=False)
    path: str = ""

    def describe(self) -> dict[str, Any]:
        """The architecture as a record: heat sources, pack system, cells and pack energy (``evtms vehicles``)."""
        c = self.config
        return {
            "thermal_set": self.name, "title": self.title, "fastsim_resource": self.fastsim_resource,
            "cabin_heating_source": c.heat_pump.cabin_heating_source,
            "motor_heat_recovery": c.heat_pump.motor_heat_recovery,
            "pack_cooling": c.battery.pack_cooling, "format_cell": c.battery.format_cell,
            "cells_total": c.pack.cells_total,
            "cells_layout": f"{c.pack.bricks_in_series}s{c.pack.cells_per_brick}p",
            "energy_capacity_kilowatt_hours": c.pack.energy_capacity_joules / 3.6e6,
            "capacitance_pack_joules_per_kelvin": c.pack.cells_total * c.battery.mass_cell_kilograms
            * c.battery.specific_heat_cell_joules_per_kilogram_kelvin,
            "pwr_backup_heater_rated_watts": c.control.pwr_backup_heater_rated_watts,
            "pwr_ptc_rated_watts": c.control.pwr_ptc_rated_watts if c.battery.pack_cooling == "liquid" else 0.0,
            "architecture": self.architecture,
        }


def _vehicles_dir():
    return data_file("vehicles")


@functools.lru_cache(maxsize=1)
def thermal_set_names() -> tuple[str, ...]:
    """Names of the thermal sets shipped in the package's data, :data:`DEFAULT_SET` first."""
    names = sorted(p.name[:-5] for p in _vehicles_dir().iterdir() if p.name.endswith(".toml"))
    return tuple(sorted(names, key=lambda n: n != DEFAULT_SET))


@functools.lru_cache(maxsize=1)
def _resource_map() -> dict[str, str]:
    """FASTSim resource name -> the shipped set that belongs to it."""
    out = {}
    for name in thermal_set_names():
        res = load_thermal_set(name).fastsim_resource
        if res and name != DEFAULT_SET:  # the paper's car is "model3-sr", not the FASTSim file's 54 kWh pack
            out[res] = name
    return out


def vehicle_set_name(vehicle: str) -> str | None:
    """The shipped thermal set of a vehicle (``model3-sr`` or a FASTSim resource name), or ``None``."""
    if vehicle == MODEL3_SR:
        return DEFAULT_SET
    return _resource_map().get(vehicle)


def load_thermal_set(name_or_path: str) -> ThermalSet:
    """A shipped thermal set by name, or a set file by path (``.toml``), checked (:func:`read_thermal_set`).

    Raises
    ------
    evtms.ParameterError
        One line: an unknown name (listing the shipped ones) or what is wrong with the file.
    """
    if name_or_path in thermal_set_names():
        return _shipped_set(name_or_path)
    path = Path(name_or_path)
    if path.suffix == ".toml":
        return read_thermal_set(path)
    raise ParameterError(f"Scenario.thermal_set: unknown thermal set {name_or_path!r}; allowed: "
                         f"{', '.join(thermal_set_names())} or a path to a .toml file")


@functools.lru_cache(maxsize=None)
def _shipped_set(name: str) -> ThermalSet:
    return read_thermal_set(_vehicles_dir().joinpath(f"{name}.toml"), shipped=True)


def read_thermal_set(path, shipped: bool = False) -> ThermalSet:
    """Read and check a thermal-set file (format in the module docstring).

    Raises
    ------
    evtms.ParameterError
        One line naming the file and the entry: unreadable, not TOML, a missing ``[vehicle]`` key or
        required entry, an unknown section or parameter, a value outside its declaration, an entry
        without a source, an estimate without a plausible range.
    """
    where = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ParameterError(f"Scenario.thermal_set: {where}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ParameterError(f"Scenario.thermal_set: {where}: cannot read it "
                             f"({getattr(exc, 'strerror', None) or exc})") from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"Scenario.thermal_set: {where}: not valid TOML ({str(exc).splitlines()[0]})") from None
    meta = doc.get("vehicle")
    if not isinstance(meta, dict):
        raise ParameterError(f"Scenario.thermal_set: {where}: the [vehicle] table is missing")
    for key, required in _VEHICLE_KEYS.items():
        v = meta.get(key)
        if (required or v is not None) and (not isinstance(v, str) or not v.strip()):
            raise ParameterError(f"Scenario.thermal_set: {where}: [vehicle] {key} must be a non-empty text")
    unknown = sorted(set(meta) - set(_VEHICLE_KEYS))
    if unknown:
        raise ParameterError(f"Scenario.thermal_set: {where}: unknown [vehicle] key(s) {', '.join(unknown)}; "
                             f"known: {', '.join(_VEHICLE_KEYS)}")
    unknown = sorted(set(doc) - set(SECTIONS) - {"vehicle"})
    if unknown:
        raise ParameterError(f"Scenario.thermal_set: {where}: unknown section(s) {', '.join(unknown)}; "
                             f"known: vehicle, {', '.join(SECTIONS)}")
    entries = []
    overrides: dict[str, dict[str, Any]] = {}
    for section, cls in SECTIONS.items():
        table = doc.get(section, {})
        if not isinstance(table, dict):
            raise ParameterError(f"Scenario.thermal_set: {where}: [{section}] must be a table")
        for name, entry in table.items():
            label = f"Scenario.thermal_set: {where}: {section}.{name}"
            try:
                f = cls.field(name)
            except ParameterError:
                raise ParameterError(f"{label} is not a parameter of {cls.__name__}") from None
            entries.append(_entry(label, section, name, f, entry))
            overrides.setdefault(section, {})[name] = entries[-1].value
    name = meta["name"]
    if shipped and name != Path(str(path)).stem:
        raise ParameterError(f"Scenario.thermal_set: {where}: [vehicle] name {name!r} must be the file's name")
    if name != DEFAULT_SET:
        given = {(e.section, e.name) for e in entries}
        missing = [f"{s}.{n}" for s, names in _required(overrides).items() for n in names if (s, n) not in given]
        if missing:
            raise ParameterError(f"Scenario.thermal_set: {where}: missing required entr{'y' if len(missing) == 1 else 'ies'} "
                                 f"{', '.join(missing)} (a car's own values; see evtms.model.vehicles)")
    elif entries:
        raise ParameterError(f"Scenario.thermal_set: {where}: the {DEFAULT_SET} set is the declared defaults and gives "
                             "no entries")
    try:
        config = ThermalConfig().with_overrides(overrides)
        config.battery.constants(pack=config.pack, fluids=config.fluids)  # cross-field checks (cell format)
    except ParameterError as exc:
        raise ParameterError(f"Scenario.thermal_set: {where}: {exc}") from None
    return ThermalSet(name=name, title=meta["title"], fastsim_resource=meta.get("fastsim_resource"),
                      architecture=meta["architecture"], source=meta["source"], entries=tuple(entries),
                      config=config, path=where)


def _required(overrides: dict[str, dict[str, Any]]) -> dict[str, tuple[str, ...]]:
    battery = overrides.get("battery", {})
    out = {s: tuple(n) for s, n in REQUIRED_ENTRIES.items()}
    extra = [_REQUIRED_LIQUID if battery.get("pack_cooling", "liquid") == "liquid" else {},
             _REQUIRED_POUCH if battery.get("format_cell") == "pouch" else _REQUIRED_CYLINDRICAL]
    for more in extra:
        for s, names in more.items():
            out[s] = out.get(s, ()) + names
    return out


def _entry(label: str, section: str, name: str, f: dataclasses.Field, entry: Any) -> SetEntry:
    if not isinstance(entry, dict) or "value" not in entry:
        raise ParameterError(f"{label}: expected {{ value = ..., source = \"...\" }}")
    unknown = sorted(set(entry) - {"value", "source", "plausible", "unit"})
    if unknown:
        raise ParameterError(f"{label}: unknown key(s) {', '.join(unknown)}; known: value, source, plausible, unit")
    source = entry.get("source")
    if not isinstance(source, str) or not source.strip():
        raise ParameterError(f"{label}: every value needs a non-empty source")
    unit = entry.get("unit")
    if unit is not None and unit != f.metadata.get("unit"):
        raise ParameterError(f"{label}: unit {unit!r} differs from the declaration's {f.metadata.get('unit')!r}")
    value = check_value(label, f, entry["value"])
    plausible = entry.get("plausible")
    if plausible is not None:
        if (not isinstance(plausible, list) or len(plausible) != 2
                or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in plausible)):
            raise ParameterError(f"{label}: plausible must be [low, high]")
        lo, hi = float(plausible[0]), float(plausible[1])
        b = f.metadata.get("bounds") or (-math.inf, math.inf)
        if not (b[0] <= lo <= value <= hi <= b[1]) or lo >= hi:
            raise ParameterError(f"{label}: plausible range [{format_number(lo)}, {format_number(hi)}] must "
                                 f"contain the value {format_number(value)} and lie inside the allowed range "
                                 f"[{format_number(b[0])}, {format_number(b[1])}]")
        plausible = (lo, hi)
    elif "estimate" in source.lower():
        raise ParameterError(f"{label}: an estimate needs a plausible range (plausible = [low, high])")
    return SetEntry(section, name, value, source.strip(), plausible)


def architecture_of(vehicle: str, thermal_set: str | None = None) -> ThermalSet:
    """The thermal set a vehicle runs with, without reading its FASTSim file (for input checks).

    A vehicle without a set of its own has the Model 3 SR's architecture (its scaled set).
    """
    if thermal_set is not None:
        return load_thermal_set(thermal_set)
    return load_thermal_set(vehicle_set_name(vehicle) or DEFAULT_SET)


def thermal_set_for(vehicle: str, thermal_set: str | None = None) -> tuple[ThermalSet, str | None]:
    """The thermal set of a run, and a one-line warning where it is not the vehicle's own.

    Parameters
    ----------
    vehicle : str
        ``model3-sr``, a FASTSim resource name or a FASTSim YAML path (:func:`evtms.model.powertrain.load_vehicle`).
    thermal_set : str, optional
        A shipped set's name or a set file's path; default: the vehicle's own set.

    Returns
    -------
    tuple
        ``(ThermalSet, warning)``; ``warning`` is ``None`` for the vehicle's own set or an explicit
        choice, and names the scaled set for a vehicle without one.
    """
    if thermal_set is not None:
        return load_thermal_set(thermal_set), None
    own = vehicle_set_name(vehicle)
    if own is not None:
        return load_thermal_set(own), None
    scaled = scaled_thermal_set(vehicle)
    return scaled, (f"vehicle {vehicle!r} has no thermal set: running with '{scaled.name}' "
                    f"({scaled.architecture}); pass --thermal-set NAME|PATH to choose one")


@functools.lru_cache(maxsize=16)
def scaled_thermal_set(vehicle: str) -> ThermalSet:
    """The Model 3 SR set scaled to a vehicle's FASTSim data.

    * pack: the vehicle's energy with the Model 3's cell (2170, 3.7 V, 96 in series), cells in parallel
      ``round(31 E / E_M3)``; pack floor area and flow length with the cell count;
    * cabin: areas and masses with the frontal-area ratio, volume with its 3/2 power;
    * motor: thermal mass with the test-mass ratio.
    """
    base = load_thermal_set(DEFAULT_SET).config
    d = load_vehicle(vehicle).to_dict()
    ref = load_vehicle(MODEL3_SR).to_dict()
    energy = float(d["pt_type"]["BEV"]["res"]["energy_capacity_joules"])
    r_energy = energy / base.pack.energy_capacity_joules
    r_area = float(d["chassis"]["frontal_area_square_meters"]) / float(ref["chassis"]["frontal_area_square_meters"])
    r_mass = float(d["mass_kilograms"]) / float(ref["mass_kilograms"])
    parallel = max(1, round(base.pack.cells_per_brick * r_energy))
    cells = parallel * base.pack.bricks_in_series
    r_cells = cells / base.pack.cells_total
    cab = base.cabin
    cabin = {n: getattr(cab, n) * r_area for n in (
        "mass_shell_kilograms", "area_shell_sunlit_square_meters", "area_shell_outer_square_meters",
        "area_shell_inner_square_meters", "mass_interior_kilograms", "area_window_sunlit_square_meters",
        "area_interior_square_meters")}
    cabin["volume_cabin_air_cubic_meters"] = cab.volume_cabin_air_cubic_meters * r_area ** 1.5
    overrides = {
        "pack": {"cells_total": cells, "cells_per_brick": parallel, "energy_capacity_joules": energy},
        "battery": {"area_bottom_square_meters": base.battery.area_bottom_square_meters * r_cells,
                    "length_underbody_flow_meters": base.battery.length_underbody_flow_meters * math.sqrt(r_cells)},
        "cabin": cabin,
        "motor": {"mass_motor_kilograms": base.motor.mass_motor_kilograms * r_mass},
    }
    try:
        config = base.with_overrides(overrides)
    except ParameterError as exc:
        raise ParameterError(f"Scenario.vehicle={vehicle!r}: the Model 3 SR thermal set cannot be scaled to it ({exc}); "
                             "give Scenario.thermal_set (a set's name or file)") from None
    how = (f"Model 3 SR architecture scaled to {energy / 3.6e6:.3g} kWh ({cells} cells), "
           f"frontal area x{r_area:.3g}, mass x{r_mass:.3g}")
    entries = tuple(SetEntry(s, n, v, f"scaled from {DEFAULT_SET}") for s, vals in overrides.items()
                    for n, v in vals.items())
    return ThermalSet(name=f"{SCALED_PREFIX}{Path(vehicle).name}", title=Path(vehicle).name, fastsim_resource=None,
                      architecture=how, source="evtms.model.vehicles.scaled_thermal_set", entries=entries,
                      config=config)


def vehicle_table() -> list[dict[str, Any]]:
    """One record per vehicle (``evtms vehicles``): ``model3-sr`` and every FASTSim battery-electric resource,
    each with the thermal set it runs with (:meth:`ThermalSet.describe`) or a note that it has none."""
    import fastsim

    rows = []
    for vehicle in dict.fromkeys([MODEL3_SR, *available_vehicles()]):
        own = vehicle_set_name(vehicle)
        if own is None and "BEV" not in fastsim.Vehicle.from_resource(vehicle).to_dict().get("pt_type", {}):
            continue
        described = load_thermal_set(own).describe() if own else {"thermal_set": None}
        rows.append({"vehicle": vehicle, **described,
                     "note": None if own else "no thermal set: runs with the Model 3 SR set scaled to it "
                                               "(with a warning), or pass --thermal-set"})
    return rows
