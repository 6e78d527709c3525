"""A year of driving: schedule, parking between trips, charging, preconditioning, the monthly table and `evtms year`."""
import json
import subprocess
import sys

import numpy as np
import pytest

from evtms.core.parameters import ParameterError
from evtms.studies.year import DEFAULT_SCHEDULE, MONTHLY_COLUMNS, Trip, read_schedule, simulate_year


@pytest.fixture(scope="module")
def week():
    """The first week of the Greensboro typical year (1 January 2018 is a Monday)."""
    return simulate_year("greensboro", days=7)


def test_the_default_schedule_drives_two_commutes_a_weekday_and_one_trip_on_saturday(week):
    trips = week.trips
    assert len(trips) == 5 * 2 + 1
    assert list(trips["day_of_year"].value_counts().sort_index()) == [2, 2, 2, 2, 2, 1]
    assert week.summary["trips"] == 11
    assert set(trips["start"].str[-5:]) == {"07:30", "17:30", "10:00"}


def test_the_state_carries_from_trip_to_trip(week):
    trips = week.trips
    # the evening trip starts from the morning's state of charge; each day starts charged
    for day, group in trips.groupby("day_of_year"):
        assert group["soc_start"].iloc[0] == pytest.approx(0.98, abs=0.02)
        for k in range(1, len(group)):
            assert group["soc_start"].iloc[k] == group["soc_end"].iloc[k - 1]
    # after a 9.5 h park the cabin has not fully cooled to the ambient of the morning (parked in the sun)
    # but it is no longer at the set point either
    evening = trips.iloc[1]
    assert evening["temp_cabin_start_celsius"] < 20.0
    assert np.all(trips["energy_battery_chemical_kwh"] > trips["energy_battery_chemical_no_tms_kwh"])


def test_monthly_table_and_summary_agree(week):
    monthly = week.monthly
    assert list(monthly.columns) == list(MONTHLY_COLUMNS)
    assert len(monthly) == 1 and monthly["month"].iloc[0] == 1
    s = week.summary
    assert s["energy_kwh_per_100km"] == pytest.approx(100 * week.trips["energy_battery_chemical_kwh"].sum()
                                                      / week.trips["distance_km"].sum())
    assert s["monthly"][0]["energy_kwh_per_100km"] == pytest.approx(s["energy_kwh_per_100km"])
    p = s["range_reduction_trip_percentiles"]
    assert p["p5"] <= p["p50"] <= p["p95"]
    assert 0.0 < s["tms_share_percent"] < 100.0


def test_preconditioning_takes_grid_energy_and_saves_battery_energy(week):
    pre = simulate_year("greensboro", days=7, precondition=True)
    assert pre.summary["energy_precondition_grid_kwh"] > 0.5
    # the same trips start warm: less of the pack's energy goes to thermal management
    assert pre.summary["energy_tms_kwh"] < week.summary["energy_tms_kwh"]
    assert pre.trips["temp_cabin_start_celsius"].iloc[0] > week.trips["temp_cabin_start_celsius"].iloc[0] + 10


def test_miami_in_july_has_a_latent_load_and_no_frost():
    july = simulate_year("miami", days=2, first_day=196, schedule=(Trip("daily", 13.0, "wltc3b", 1),))
    assert list(july.trips["start"].str[:10]) == ["2018-07-15", "2018-07-16"]
    assert july.summary["load_cabin_latent_avg_watts"] > 20.0
    assert july.summary["energy_defrost_kwh"] == 0.0


def test_the_year_wraps_round():
    turn = simulate_year("sand-point", days=2, first_day=365, schedule=(Trip("daily", 9.0, "wltc3b", 1),))
    assert list(turn.trips["start"].str[:10]) == ["2018-12-31", "2018-01-01"]


def test_schedule_csv_and_errors(tmp_path):
    good = tmp_path / "s.csv"
    good.write_text("days,start,cycle,repeats\nweekday,08:15,udds,2\nsunday,11:00,hwfet,1\n")
    trips = read_schedule(good)
    assert trips == (Trip("weekday", 8.25, "udds", 2), Trip("sunday", 11.0, "hwfet", 1))
    bad = tmp_path / "b.csv"
    for text, match in [("days,start,cycle\nweekday,08:00,udds\n", "missing column"),
                        ("days,start,cycle,repeats\nholiday,08:00,udds,1\n", "row 2: days"),
                        ("days,start,cycle,repeats\nweekday,25:00,udds,1\n", "row 2: start"),
                        ("days,start,cycle,repeats\nweekday,08:00,parked,1\n", "row 2: cycle"),
                        ("days,start,cycle,repeats\nweekday,08:00,udds,x\n", "row 2"),
                        ("days,start,cycle,repeats\n", "no trips")]:
        bad.write_text(text)
        with pytest.raises(ParameterError, match=match):
            read_schedule(bad)
    with pytest.raises(ParameterError, match="cannot read"):
        read_schedule(tmp_path / "missing.csv")
    assert DEFAULT_SCHEDULE[0].runs_on(0) and not DEFAULT_SCHEDULE[0].runs_on(5)


def test_whr_needs_a_heat_pump_car():
    with pytest.raises(ParameterError, match="no motor waste heat|use --whr S0"):
        simulate_year("greensboro", days=1, vehicle="2016 Nissan Leaf 30 kWh thrml.yaml", whr="S1")


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "evtms", "year", *args], capture_output=True, text=True, timeout=900)


def test_cli_year_json_and_one_line_errors(tmp_path):
    out = tmp_path / "monthly.csv"
    r = _cli("--weather", "sand-point", "--days", "2", "--json", "--csv", str(out))
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["climate"] == "sand-point" and len(s["monthly"]) == 1
    assert set(s["monthly"][0]) == set(MONTHLY_COLUMNS)
    assert out.read_text().splitlines()[0].split(",") == list(MONTHLY_COLUMNS)
    for args, flag in [(("--weather", "atlantis"), "--weather"), (("--weather", "miami", "--days", "0"), "--days"),
                       (("--weather", "miami", "--occupants", "9"), "--occupants"),
                       (("--weather", "miami", "--schedule", str(tmp_path / "none.csv")), "schedule"),
                       (("--weather", "miami", "--csv", str(tmp_path / "no" / "m.csv")), "--csv")]:
        r = _cli(*args)
        assert r.returncode == 2, (args, r.stderr)
        assert len(r.stderr.strip().splitlines()) == 1 and flag in r.stderr, r.stderr
        assert "Traceback" not in r.stderr
