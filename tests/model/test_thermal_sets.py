"""Vehicle thermal sets: the files, the selection, and the physics of each architecture."""
import dataclasses
import json
import subprocess
import sys
import warnings

import numpy as np
import pytest

import evtms
from evtms.core.parameters import ParameterError
from evtms.components.control import MODE_COOLING, MODE_HEATING
from evtms.model.cosim import SECTIONS, ThermalConfig
from evtms.model.simulation import VehicleWarning, thermal_config_for, trace_for
from evtms.model.vehicles import (DEFAULT_SET, REQUIRED_ENTRIES, load_thermal_set, read_thermal_set,
                                  thermal_set_names, vehicle_set_name)

LEAF = "2016 Nissan Leaf 30 kWh thrml.yaml"
BOLT = "2020 Chevrolet Bolt EV thrml.yaml"
ZOE = "2022_Renault_Zoe_ZE50_R135.yaml"
SHIPPED_CARS = {"leaf-30": LEAF, "bolt-2020": BOLT, "zoe-ze50": ZOE}


def _toml_value(v):
    return json.dumps(v) if isinstance(v, str) else repr(v)


def write_set(path, vehicle=None, **sections):
    """A thermal-set file: the Model 3 SR values of the required entries, changed by ``sections``."""
    base = ThermalConfig()
    entries = {s: {n: getattr(getattr(base, s), n) for n in names} for s, names in REQUIRED_ENTRIES.items()}
    entries["battery"].update(diameter_cell_meters=base.battery.diameter_cell_meters,
                              contact_fraction_side_area=base.battery.contact_fraction_side_area,
                              h_coolant_watts_per_square_meter_kelvin=base.battery.h_coolant_watts_per_square_meter_kelvin,
                              capacitance_coolant_loop_joules_per_kelvin=base.battery.capacitance_coolant_loop_joules_per_kelvin)
    entries["control"]["pwr_ptc_rated_watts"] = base.control.pwr_ptc_rated_watts
    for s, values in sections.items():
        for n, v in values.items():
            if v is None:
                entries[s].pop(n, None)
            else:
                entries.setdefault(s, {})[n] = v
    meta = {"name": path.stem, "title": "test car", "architecture": "test", "source": "test"}
    if vehicle:
        meta["fastsim_resource"] = vehicle
    lines = ["[vehicle]", *(f"{k} = {_toml_value(v)}" for k, v in meta.items())]
    for s, values in entries.items():
        lines.append(f"[{s}]")
        for n, v in values.items():
            entry = v if isinstance(v, dict) else {"value": v, "source": "test value"}
            inner = ", ".join(f"{k} = {_toml_value(x) if not isinstance(x, list) else x}" for k, x in entry.items())
            lines.append(f"{n} = {{ {inner} }}")
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


RESISTIVE_PASSIVE = dict(heat_pump={"cabin_heating_source": "resistive", "motor_heat_recovery": "none"},
                         battery={"pack_cooling": "passive-air", "contact_fraction_side_area": None,
                                  "h_coolant_watts_per_square_meter_kelvin": None,
                                  "capacitance_coolant_loop_joules_per_kelvin": None},
                         control={"pwr_backup_heater_rated_watts": 6000.0, "pwr_ptc_rated_watts": None})


@pytest.fixture(scope="module")
def resistive_passive_set(tmp_path_factory):
    return str(write_set(tmp_path_factory.mktemp("sets") / "resistive-passive.toml", **RESISTIVE_PASSIVE))


# the files ---------------------------------------------------------------------------------------------------


def test_the_model3_set_is_the_declared_defaults():
    """The paper's car keeps today's parameters: its set gives no entries and its configuration is the default."""
    ts = load_thermal_set(DEFAULT_SET)
    assert ts.entries == () and ts.config == ThermalConfig()
    assert vehicle_set_name("model3-sr") == DEFAULT_SET
    assert thermal_set_names()[0] == DEFAULT_SET


@pytest.mark.parametrize("name", [n for n in thermal_set_names() if n != DEFAULT_SET])
def test_shipped_sets_are_complete_and_sourced(name):
    """Every value of a shipped set has a source, an estimate has a plausible range containing it, and the pack
    energy is the FASTSim file's."""
    import fastsim

    ts = load_thermal_set(name)
    assert vehicle_set_name(ts.fastsim_resource) == name
    for e in ts.entries:
        assert e.source
        if "estimate" in e.source.lower():
            assert e.plausible is not None and e.plausible[0] <= e.value <= e.plausible[1]
        f = SECTIONS[e.section].field(e.name)
        assert getattr(getattr(ts.config, e.section), e.name) == e.value and f.metadata["unit"] is not None
    res = fastsim.Vehicle.from_resource(ts.fastsim_resource).to_dict()["pt_type"]["BEV"]["res"]
    assert ts.config.pack.energy_capacity_joules == pytest.approx(res["energy_capacity_joules"], rel=1e-9)
    d = ts.describe()
    assert d["cells_total"] == ts.config.pack.cells_total > 0


@pytest.mark.parametrize("change,message", [
    (dict(pack={"cells_total": {"value": 192}}), "missing source"),
    (dict(battery={"mass_cell_kilograms": {"value": 0.8, "source": "engineering estimate: scaled"}}),
     "plausible range"),
    (dict(battery={"mass_cell_kilograms": {"value": 5.0, "source": "x"}}), "outside the allowed range"),
    (dict(battery={"mass_cell_kilograms": {"value": 0.5, "source": "estimate", "plausible": [0.6, 0.7]}}),
     "must contain the value"),
    (dict(cabin={"no_such_parameter": 1.0}), "is not a parameter of CabinParameters"),
    (dict(cabin={"volume_cabin_air_cubic_meters": None}), "missing required entry cabin.volume_cabin_air_cubic_meters"),
    (dict(battery={"format_cell": "pouch"}), "missing required entry battery.width_cell_meters"),
    (dict(battery={"mass_cell_kilograms": {"value": 0.07, "source": "x", "unit": "g"}}), "differs from the declaration"),
    (dict(heat_pump={"cabin_heating_source": "resistive"}), "motor_heat_recovery = 'available' needs"),
    (dict(battery={"pack_cooling": "passive-air", "capacitance_coolant_loop_joules_per_kelvin": None}), None),
])
def test_bad_set_files_give_one_line_errors(tmp_path, change, message):
    """What is wrong with a set file is named in one line with the file and the entry."""
    if message == "missing source":
        change = dict(pack={"cells_total": {"value": 2976, "source": ""}})
        message = "needs a non-empty source"
    path = write_set(tmp_path / "bad.toml", **change)
    if message is None:  # a passive pack needs no coolant-loop entries
        assert read_thermal_set(path).config.battery.pack_cooling == "passive-air"
        return
    with pytest.raises(ParameterError, match=message) as err:
        read_thermal_set(path)
    assert "\n" not in str(err.value) and "bad.toml" in str(err.value)


def test_unreadable_or_unknown_sets(tmp_path):
    (tmp_path / "x.toml").write_text("[vehicle\n", encoding="utf-8")
    with pytest.raises(ParameterError, match="not valid TOML"):
        read_thermal_set(tmp_path / "x.toml")
    with pytest.raises(ParameterError, match="unknown thermal set 'nope'; allowed: model3-sr"):
        evtms.Scenario(thermal_set="nope")
    with pytest.raises(ParameterError, match="no such file"):
        evtms.Scenario(thermal_set=str(tmp_path / "missing.toml"))


# selection -------------------------------------------------------------------------------------------------


def test_a_vehicle_without_a_set_warns_and_names_the_scaled_set(tmp_path):
    """A user's FASTSim file runs with the Model 3 SR set scaled to its pack, with a warning naming it."""
    import fastsim

    path = tmp_path / "my_car.yaml"
    path.write_text(fastsim.Vehicle.from_resource(ZOE).to_yaml(), encoding="utf-8")
    sc = evtms.Scenario(vehicle=str(path), cycle="udds", repeats=1, season="winter")
    with pytest.warns(VehicleWarning, match="'model3-sr scaled to my_car.yaml'"):
        s = evtms.simulate(sc).summary
    assert s["thermal_set"]["thermal_set"] == "model3-sr scaled to my_car.yaml"
    assert s["thermal_set"]["energy_capacity_kilowatt_hours"] == pytest.approx(196.776e6 / 3.6e6)
    assert "has no thermal set" in s["thermal_set"]["warning"]
    # an explicit set: no warning
    with warnings.catch_warnings():
        warnings.simplefilter("error", VehicleWarning)
        explicit = evtms.simulate(dataclasses.replace(sc, thermal_set=DEFAULT_SET)).summary
    assert explicit["thermal_set"]["warning"] is None
    assert explicit["thermal_set"]["energy_capacity_kilowatt_hours"] == 60.0


def test_the_paper_calibration_belongs_to_the_model3(resistive_passive_set):
    sc = evtms.Scenario(thermal_set=resistive_passive_set)
    with pytest.raises(ParameterError, match="a fit of the model3-sr thermal set"):
        thermal_config_for(sc, "paper-calibrated")
    cfg, ts, warning = thermal_config_for(sc, {"control": {"pwr_backup_heater_rated_watts": 4000.0}})
    assert cfg.control.pwr_backup_heater_rated_watts == 4000.0 and cfg.battery.pack_cooling == "passive-air"


def test_whr_needs_a_heat_pump_that_reaches_the_motor(resistive_passive_set):
    for whr in (dict(whr="S2", q_whr_watts=300.0), dict(whr="S1", temp_whr_on_celsius=40.0, temp_whr_off_celsius=10.0),
                dict(whr="S1", temp_whr_on_celsius="auto", temp_whr_off_celsius="auto")):
        with pytest.raises(ParameterError, match=r"Scenario.whr='S\d': .* has no heat pump \(resistive cabin heat\)"):
            evtms.Scenario(season="winter", thermal_set=resistive_passive_set, **whr)


# physics of the architectures ----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def resistive_passive_winter(resistive_passive_set):
    return evtms.simulate(evtms.Scenario(season="winter", thermal_set=resistive_passive_set, cycle="udds"))


def test_resistive_car_heats_its_cabin_resistively(resistive_passive_winter):
    """No compressor while heating; the heater's electrical power is the cabin's heat (COP 1), reported as
    backup_heater; no outdoor fan, and the heat pump is never flagged as limited."""
    r = resistive_passive_winter
    c = r.columns
    heating = c["cabin_mode"] == MODE_HEATING
    assert heating.sum() > 1000
    assert np.all(c["pwr_compressor_watts"][heating] == 0.0)
    assert np.all(c["heat_pump_limited"] == 0.0)
    assert np.allclose(c["q_heat_pump_cabin_watts"][heating], c["pwr_backup_heater_watts"][heating])
    assert r.summary["pwr_tms_avg_watts"]["backup_heater"] > 1000.0
    assert r.summary["pwr_tms_avg_watts"]["compressor"] == 0.0


def test_passive_pack_has_no_loop_and_closes_its_energy_balance(resistive_passive_winter):
    """A passive pack: no PTC, no coolant flow, no pump; C (T_end - T_0) = integral of generation + air."""
    r = resistive_passive_winter
    c = r.columns
    assert r.summary["pwr_tms_avg_watts"]["ptc"] == 0.0
    assert np.all(c["mass_flow_battery_coolant_kilograms_per_second"] == 0.0)
    assert np.all(c["q_battery_coolant_watts"] == 0.0)
    cfg = thermal_config_for(r.scenario)[0]
    cap = cfg.pack.cells_total * cfg.battery.mass_cell_kilograms * cfg.battery.specific_heat_cell_joules_per_kilogram_kelvin
    dt = np.diff(c["time_seconds"])
    heat = np.sum((c["q_battery_generation_watts"] + c["q_battery_air_watts"])[1:] * dt)
    assert cap * (c["temp_battery_celsius"][-1] - c["temp_battery_celsius"][0]) == pytest.approx(heat, rel=1e-9)
    assert c["temp_battery_celsius"][-1] > -5.0  # its losses warm it above the ambient


def test_passive_pack_parked_relaxes_to_ambient(resistive_passive_set):
    """Parked with thermal management off, a passive pack stays at the ambient but for the Joule heat of the
    base auxiliary load (250 W: ~0.01 K in 10 min), which the air under it takes back."""
    r = evtms.simulate(evtms.Scenario(season="off", temp_amb_celsius=-20.0, cycle="parked", duration_seconds=600,
                                      thermal_set=resistive_passive_set))
    c = r.columns
    rise = c["temp_battery_celsius"] + 20.0
    assert np.all(rise >= 0.0) and rise[-1] < 0.02
    assert np.all(c["q_battery_air_watts"][2:] < 0.0) and np.all(c["q_battery_generation_watts"][1:] > 0.0)


def test_resistive_car_still_cools_with_its_compressor(resistive_passive_set):
    r = evtms.simulate(evtms.Scenario(season="summer", thermal_set=resistive_passive_set, cycle="udds"))
    c = r.columns
    cooling = c["cabin_mode"] == MODE_COOLING
    assert cooling.sum() > 600 and c["pwr_compressor_watts"][cooling].mean() > 200.0
    assert r.summary["pwr_tms_avg_watts"]["backup_heater"] == 0.0


@pytest.mark.parametrize("name", [n for n in ("leaf-30", "bolt-2020") if n in thermal_set_names()])
def test_shipped_resistive_cars_at_minus_five(name):
    """Leaf and Bolt at -5 C: the cabin heats resistively (no compressor in heating); the Leaf's passive pack is
    never heated; the Bolt's liquid pack is."""
    r = evtms.simulate(evtms.Scenario(vehicle=SHIPPED_CARS[name], temp_amb_celsius=-5.0, cycle="udds"))
    c = r.columns
    s = r.summary
    heating = c["cabin_mode"] == MODE_HEATING
    assert heating.any() and np.all(c["pwr_compressor_watts"][heating] == 0.0)
    assert s["pwr_tms_avg_watts"]["backup_heater"] > 500.0
    assert s["thermal_set"]["thermal_set"] == name and s["thermal_set"]["warning"] is None
    ts = load_thermal_set(name)
    if ts.config.battery.pack_cooling == "passive-air":
        assert s["pwr_tms_avg_watts"]["ptc"] == 0.0
    else:
        assert s["pwr_tms_avg_watts"]["ptc"] > 0.0
    assert trace_for(r.scenario).energy_capacity_joules == ts.config.pack.energy_capacity_joules


def test_cli_vehicles_and_the_warning_of_a_car_without_a_set(tmp_path):
    import fastsim

    out = subprocess.run([sys.executable, "-m", "evtms", "vehicles", "--json"], capture_output=True, text=True,
                         check=True)
    rows = {r["vehicle"]: r for r in json.loads(out.stdout)}
    assert rows["model3-sr"]["thermal_set"] == DEFAULT_SET and rows["model3-sr"]["cabin_heating_source"] == "heat-pump"
    assert {LEAF, BOLT, ZOE} <= set(rows)
    path = tmp_path / "car.yaml"
    path.write_text(fastsim.Vehicle.from_resource(ZOE).to_yaml(), encoding="utf-8")
    run = subprocess.run([sys.executable, "-m", "evtms", "simulate", "--vehicle", str(path), "--cycle", "udds",
                          "--repeats", "1", "--json"], capture_output=True, text=True)
    assert run.returncode == 0
    lines = [x for x in run.stderr.splitlines() if "thermal set" in x]
    assert len(lines) == 1 and lines[0].startswith("evtms simulate: warning: vehicle") and "Traceback" not in run.stderr
    bad = subprocess.run([sys.executable, "-m", "evtms", "simulate", "--thermal-set", "nope"], capture_output=True,
                         text=True)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "--thermal-set: unknown thermal set" in bad.stderr
