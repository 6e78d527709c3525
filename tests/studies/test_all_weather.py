"""All-weather assessment (evtms.studies.all_weather): frames, both policies, FASTSim rows, physical signs."""
import math

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from evtms.studies import all_weather as aw_mod  # noqa: E402
from evtms.studies.all_weather import (EVTMS_COLUMNS, FASTSIM_COLUMNS, SUN_CASES, comparison_table,  # noqa: E402
                               mechanism_table, paper_points, run_all_weather, run_fastsim,
                               solar_load_equivalent_watts, value_at)
from evtms.core.parameters import ParameterError  # noqa: E402
from evtms.model.scenario import BATTERY_POLICIES  # noqa: E402

#: One ambient below the heat pump's limit (backup heater), one at the paper's winter point.
AMBIENTS = (-25.0, -5.0)


@pytest.fixture(scope="module")
def aw():
    return run_all_weather(ambients=AMBIENTS, backend="serial")


def test_columns_and_cases(aw):
    assert list(aw.evtms.columns) == EVTMS_COLUMNS
    assert list(aw.fastsim.columns) == FASTSIM_COLUMNS
    assert list(aw.reference.columns) == ["case", *EVTMS_COLUMNS]
    assert len(aw.evtms) == len(AMBIENTS) * len(BATTERY_POLICIES) * len(SUN_CASES)
    for t in AMBIENTS:
        for sun in SUN_CASES:
            got = set(aw.evtms[(aw.evtms["temp_amb_celsius"] == t) & (aw.evtms["sun"] == sun)]["battery_policy"])
            assert got == set(BATTERY_POLICIES)
    assert sorted(set(aw.reference["case"])) == ["summer", "winter"]


def test_evtms_signs_and_policies(aw):
    evt = aw.evtms
    assert (evt["range_reduction_percent"] >= 0.0).all()
    assert np.isfinite(evt[["pwr_tms_avg_watts.total", "range_reduction_percent",
                            "temp_final_celsius.cabin", "temp_final_celsius.battery"]].to_numpy(float)).all()
    for t in AMBIENTS:
        for sun in SUN_CASES:
            paper_ptc = value_at(evt, "pwr_tms_avg_watts.ptc", t, battery_policy="paper", sun=sun)
            cold_ptc = value_at(evt, "pwr_tms_avg_watts.ptc", t, battery_policy="cold-only", sun=sun)
            assert cold_ptc <= paper_ptc + 1e-9
    # below the heat pump's limit the backup heater, not the compressor, heats the cabin
    assert value_at(evt, "pwr_tms_avg_watts.compressor", -25.0, battery_policy="paper", sun="none") == 0.0
    assert value_at(evt, "energy_backup_heater_joules", -25.0, battery_policy="paper", sun="none") > 0.0
    # above it the heat pump carries the cabin; the backup heater only tops up the first seconds at full speed
    assert value_at(evt, "energy_backup_heater_joules", -5.0, battery_policy="paper", sun="none") < \
        0.01 * 3600.0 * value_at(evt, "pwr_tms_avg_watts.total", -5.0, battery_policy="paper", sun="none")


def test_fastsim_rows(aw):
    fs = aw.fastsim
    ok = fs[fs["status"] == "ok"]
    missing = fs[fs["status"] == "missing"]
    assert len(ok) + len(missing) == len(fs)
    assert len(ok[ok["sun"] == "none"]) == len(AMBIENTS) * len(aw_mod.FASTSIM_VARIANTS)
    values = ["pwr_tms_avg_watts.total", "range_miles", "range_no_tms_miles", "range_reduction_percent",
              "temp_final_celsius.cabin", "temp_final_celsius.battery"]
    assert np.isfinite(ok[values].to_numpy(float)).all()
    assert (ok["range_reduction_percent"] >= 0.0).all()
    assert (missing["reason"].str.len() > 0).all()
    assert missing[values].isna().all().all()
    # the same car: FASTSim's own reference without thermal models is evtms's no-TMS range
    no_tms = aw.evtms["range_no_tms_miles"].iloc[0]
    assert np.allclose(ok["range_no_tms_miles"], no_tms, rtol=1e-6)


def test_fastsim_failure_is_recorded(monkeypatch):
    import evtms.model.fastsim_thermal as fst

    real = fst.fastsim_thermal_summary

    def flaky(temp_amb_celsius, **kw):
        if temp_amb_celsius < -20.0:
            raise RuntimeError("trace miss\nsecond line")
        return real(temp_amb_celsius, **kw)

    monkeypatch.setattr(fst, "fastsim_thermal_summary", flaky)
    df = run_fastsim((-25.0, -5.0), variants={"as shipped": None}, suns=("none",), backend="serial")
    bad = df[df["temp_amb_celsius"] == -25.0].iloc[0]
    assert bad["status"] == "missing" and bad["reason"] == "FASTSim failed: RuntimeError: trace miss"
    assert math.isnan(bad["pwr_tms_avg_watts.total"])
    assert df[df["temp_amb_celsius"] == -5.0].iloc[0]["status"] == "ok"


def test_tables_and_inputs(aw):
    assert solar_load_equivalent_watts(800.0) == pytest.approx(0.8 * 0.5 * 3.2 * 800.0)
    table = comparison_table(aw, ambients=(-5.0, 35.0))
    assert list(table.index) == [-5.0]  # 35 °C was not run
    assert paper_points(aw).shape[0] == 4
    assert list(mechanism_table(aw).index) == [-5.0]
    with pytest.raises(ParameterError):
        run_fastsim((), backend="serial")
    with pytest.raises(ParameterError):
        aw_mod.all_weather_scenarios((0.0,), suns=("noon",))
    with pytest.raises(ValueError):
        value_at(aw.evtms, "range_miles", -5.0)  # four rows match


def test_figures(aw):
    import matplotlib.pyplot as plt

    from evtms.app import plotting

    for fig, _ in (plotting.plot_all_weather(aw.evtms, aw.fastsim, aw.reference, heat_pump_limit_celsius=-20.0),
                   plotting.plot_all_weather_comfort(aw.evtms, aw.fastsim, heat_pump_limit_celsius=-20.0,
                                                     battery_window_celsius=(15.0, 35.0),
                                                     fastsim_battery_band_celsius=(7.0, 37.0)),
                   plotting.plot_all_weather_breakdown(aw.evtms, heat_pump_limit_celsius=-20.0)):
        assert fig.axes
        plt.close(fig)
