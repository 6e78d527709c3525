"""One validation mechanism: every declared field is type- and range-checked at construction."""
import dataclasses

import pytest

import evtms
from evtms.components.battery import PackParameters
from evtms.components.heat_pump import HeatPumpParameters
from evtms.studies.optimize import GAConfig
from evtms.model.parallel import ParallelConfig
from evtms.core.parameters import ParameterError, cached_constants, format_number, parse_text


@pytest.mark.parametrize("kwargs,needle", [
    (dict(repeats=None), "Scenario.repeats: expected a whole number in [1, 100] laps, got None"),
    (dict(occupants=None), "Scenario.occupants: expected a whole number in [0, 5] persons, got None"),
    (dict(occupants=10**400), "Scenario.occupants = 1e+400 is outside the allowed range [0, 5]"),
    (dict(occupants=True), "expected a whole number"),
    (dict(occupants=1.5), "expected a whole number"),
    (dict(temp_amb_celsius="35"), "Scenario.temp_amb_celsius: expected a number in [-40, 55] °C"),
    (dict(temp_amb_celsius=float("nan")), "outside the allowed range [-40, 55]"),
    (dict(absorptivity=None), "Scenario.absorptivity"),
    (dict(season=None), "Scenario.season: expected one of neutral, summer, winter, off, got None"),
    (dict(cycle="nedc"), "allowed: wltc3b, udds, hwfet, parked"),
    (dict(vehicle=""), "Scenario.vehicle"),
    (dict(vehicle=3), "Scenario.vehicle"),
])
def test_scenario_rejects_bad_fields_in_one_line(kwargs, needle):
    with pytest.raises(ParameterError) as err:
        evtms.Scenario(**kwargs)
    assert needle in str(err.value)
    assert "\n" not in str(err.value)


def test_scenario_values_are_normalised():
    s = evtms.Scenario(season="winter", occupants=2.0, repeats=1.0, absorptivity=1)
    assert type(s.occupants) is int and type(s.repeats) is int and type(s.absorptivity) is float
    assert s == evtms.Scenario(season="winter", occupants=2, repeats=1, absorptivity=0.5).replace(absorptivity=1.0)
    assert hash(s) == hash(evtms.Scenario(season="winter", occupants=2, repeats=1, absorptivity=1.0))


def test_scenario_public_fields_unchanged():
    names = [f.name for f in dataclasses.fields(evtms.Scenario)]
    assert names == ["season", "thermal_management", "battery_policy", "temp_amb_celsius", "solar_direct_watts_per_square_meter",
                     "solar_diffuse_watts_per_square_meter", "occupants", "absorptivity", "transmittance", "cycle",
                     "repeats", "duration_seconds", "vehicle", "whr", "temp_whr_on_celsius", "temp_whr_off_celsius",
                     "q_whr_watts", "altitude_meters", "relative_humidity_percent", "thermal_set"]
    s = evtms.Scenario(season="summer")
    assert (s.temp_amb, s.solar_direct, s.solar_diffuse) == (35.0, 800.0, 0.0)
    assert s.resolved()["temp_amb_celsius"] == 35.0


def test_integer_annotation_implies_whole_numbers():
    with pytest.raises(ParameterError, match="PackParameters.cells_total: expected a whole number"):
        PackParameters(cells_total=2976.5)
    assert type(PackParameters(cells_total=2976.0).cells_total) is int


def test_parallel_config():
    with pytest.raises(ParameterError, match=r"ParallelConfig.workers = 300 .* \[1, 256\]"):
        ParallelConfig(workers=300)
    with pytest.raises(ParameterError, match="allowed: serial, processes, dask"):
        ParallelConfig(backend="threads")
    assert ParallelConfig().workers is None


def test_parse_text_messages_leave_the_flag_to_argparse():
    f = GAConfig.field("seed")
    assert parse_text(f, "7") == 7
    with pytest.raises(ParameterError) as err:
        parse_text(f, "4294967296")
    assert str(err.value) == "4294967296 is outside the allowed range [0, 4294967295]"
    with pytest.raises(ParameterError, match="expected a whole number in \\[0, 4294967295\\], got 'x'"):
        parse_text(f, "x")


@pytest.mark.parametrize("x,text", [(4294967295, "4294967295"), (2.0**32 - 1, "4294967295"), (10**400, "1e+400"),
                                    (-123456789 * 10**30, "-1.23456e+38"), (1e308, "1e+308"), (0.1, "0.1"),
                                    (-40.0, "-40"), (1e-6, "1e-06")])
def test_numbers_in_messages_are_short(x, text):
    assert format_number(x) == text


def test_cached_constants_one_record_per_equal_parameter_set():
    a = cached_constants(HeatPumpParameters())
    assert cached_constants(HeatPumpParameters()) is a  # equal values share one record
    changed = cached_constants(HeatPumpParameters(ua_chiller_watts_per_kelvin=650.0))
    assert changed is not a and changed.ua_chiller_watts_per_kelvin == 650.0
    assert a == HeatPumpParameters().constants()


def test_unknown_keyword_and_path_values():
    """An unknown keyword is a one-line ParameterError naming it (not a TypeError); a path is accepted for a text
    field (the vehicle, the thermal set)."""
    import pathlib

    with pytest.raises(evtms.ParameterError, match=r"^Scenario: unknown parameter\(s\) occupant; known: "):
        evtms.Scenario(occupant=2)
    assert evtms.Scenario(vehicle=pathlib.Path("model3-sr")).vehicle == "model3-sr"


def test_home_and_xdg_folders_are_absolute(monkeypatch):
    """An empty HOME and a relative XDG folder are not used (the XDG rule: relative paths are ignored)."""
    from evtms.core import jit, paths

    monkeypatch.setenv("HOME", "")
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/cache")
    monkeypatch.setenv("XDG_DATA_HOME", "relative/data")
    monkeypatch.delenv("EVTMS_CACHE_DIR", raising=False)
    assert jit.cache_dir().is_absolute() and paths.user_data_dir().is_absolute()
    monkeypatch.setenv("XDG_CACHE_HOME", "/tmp/xdg-cache")
    assert str(jit.cache_dir()) == "/tmp/xdg-cache/evtms"
