"""Parametric sensitivity analysis (paper Fig. 6): directions, near-linearity, backends, input errors."""
import numpy as np
import pandas as pd
import pytest

from evtms.model.cosim import TMS_POWER_COMPONENTS

import evtms
from evtms.core import paper
from evtms.studies.sensitivity import (
    PAPER_SWEEPS,
    linearity_table,
    paper_sensitivity_comparison,
    r_squared,
    run_paper_sweeps,
    sweep,
)

#: Near-linearity threshold for range and TMS power over the paper's ranges.
#: The paper calls the effects near-linear; our heat pump and blower reach
#: their limits at the hot end (42.5–45 °C, 4–5 occupants), which bends the
#: summer curves slightly (measured R² ≈ 0.96–0.99). 0.95 accepts that
#: saturation but fails for a non-monotonic or step-like response, whose
#: R² over these ranges falls well below 0.9.
R_SQUARED_MIN = 0.95


@pytest.fixture(scope="module")
def results():
    """The full Fig. 6 sweep set (42 distinct runs, a few seconds serially)."""
    return run_paper_sweeps(quick=False, backend="serial", progress=False)


def _strictly_monotonic(df, column="range_miles"):
    p = df.attrs["parameter"]
    y = df.sort_values(p)[column].to_numpy(float)
    return np.diff(y)


@pytest.mark.parametrize("key", ["summer_temp_amb", "summer_transmittance", "summer_absorptivity",
                                 "summer_occupants"])
def test_summer_range_decreases(results, key):
    assert (_strictly_monotonic(results[key]) < 0).all(), results[key][[results[key].attrs["parameter"],
                                                                         "range_miles"]]
    # more cabin heat, more TMS power
    assert (_strictly_monotonic(results[key], "pwr_tms_avg_watts.total") > 0).all()


def test_winter_range_increases_with_ambient(results):
    assert (_strictly_monotonic(results["winter_temp_amb"]) > 0).all()
    assert (_strictly_monotonic(results["winter_temp_amb"], "pwr_tms_avg_watts.total") < 0).all()


def test_winter_passengers_change_range_little(results):
    """Paper: +2 passengers in winter change the range by only about 0.4 %."""
    cmp = paper_sensitivity_comparison(results)
    change = cmp.loc["winter: range +2 passengers, 1→3 (%)", "evtms"]
    assert -1.0 < change < 0.0


def test_ambient_dominates_summer(results):
    """Paper: τ_w and α_sh matter less than ambient temperature; ranking ambient > τ_w > α_sh."""
    span = {k: np.ptp(results[k]["range_miles"]) for k in
            ("summer_temp_amb", "summer_transmittance", "summer_absorptivity")}
    assert span["summer_temp_amb"] > span["summer_transmittance"] > span["summer_absorptivity"] > 0


def test_near_linear(results):
    lin = linearity_table(results)
    assert list(lin.index) == list(PAPER_SWEEPS)
    assert (lin["r_squared_range"] >= R_SQUARED_MIN).all(), lin["r_squared_range"]
    assert (lin["r_squared_tms_power"] >= R_SQUARED_MIN).all(), lin["r_squared_tms_power"]


def test_r_squared_detects_nonlinearity():
    x = np.linspace(0, 1, 9)
    assert r_squared(x, 3 * x + 1) == pytest.approx(1.0)
    assert r_squared(x, np.where(x < 0.5, 0.0, 1.0)) < 0.9  # step
    assert r_squared(x, (x - 0.5) ** 2) < 0.1  # non-monotonic
    assert np.isnan(r_squared([0, 1], [0, 1]))


def test_frame_layout_and_comparison(results):
    df = results["summer_occupants"]
    assert list(df["occupants"]) == [1, 2, 3, 4, 5]
    # one naming with simulate: the summary keys, nested ones joined with a dot
    assert list(df.columns) == ["occupants", "range_miles", "range_no_tms_miles", "range_reduction_percent",
                                *(f"pwr_tms_avg_watts.{c}" for c in (*TMS_POWER_COMPONENTS, "total")),
                                *(f"load_cabin_avg_watts.{t}" for t in ("shell", "interior_mass", "occupants",
                                                                        "ventilation", "electronics", "fresh_air",
                                                                        "total")),
                                "pwr_heat_pump_avg_watts", "soc_final", "depleted", "capacity_limited_seconds",
                                "energy_backup_heater_joules", "time_cabin_outside_band_seconds",
                                "unmet_cabin_kelvin_hours", "time_battery_outside_window_seconds",
                                "energy_battery_loss_joules", "energy_regen_refused_joules",
                                "energy_discharge_unmet_joules", "time_discharge_limited_seconds"]
    parts = df[[f"pwr_tms_avg_watts.{c}" for c in TMS_POWER_COMPONENTS]].sum(axis=1)
    np.testing.assert_allclose(parts, df["pwr_tms_avg_watts.total"], rtol=1e-9)
    # Eq. (11): occupants' metabolic heat, 150 W driver + 100 W per passenger
    np.testing.assert_allclose(df["load_cabin_avg_watts.occupants"], 150 + 100 * (df["occupants"] - 1))
    cmp = paper_sensitivity_comparison(results)
    assert cmp["evtms"].notna().all()
    assert cmp.loc["winter: range 0→−10 °C (mi)", "evtms"] < 0
    # the paper's statements come from evtms.core.paper, as stated
    row = cmp.loc["summer: range 30→40 °C (%)"]
    assert row["paper"] == str(paper.get("summer_range_30_to_40_percent")) == "< -8 %"
    assert row["paper_value"] == paper.value("summer_range_30_to_40_percent")
    assert cmp.loc["summer: range 30→35 °C (%)", "paper_value"] == 0.5 * paper.value("summer_range_30_to_40_percent")


def test_quick_sweeps_cover_the_paper_statements():
    for spec in PAPER_SWEEPS.values():
        assert len(spec.quick_values) == 3
        assert set(spec.quick_values) <= set(spec.values)


def test_processes_equal_serial():
    values = [0.2, 0.5, 0.8]
    base = evtms.Scenario(season="summer", temp_amb_celsius=30.0)
    serial = sweep("transmittance", values, base, backend="serial", progress=False)
    parallel = sweep("transmittance", values, base, backend="processes", workers=2, progress=False)
    pd.testing.assert_frame_equal(serial, parallel, check_exact=True)
    assert list(serial["transmittance"]) == values


@pytest.mark.parametrize("parameter, values, expected", [
    ("colour", [0.5], "allowed: temp_amb_celsius"),
    ("transmittance", [0.5, 1.5], "Scenario.transmittance = 1.5 is outside the allowed range [0, 1]"),
    ("temp_amb_celsius", [-60.0], "outside the allowed range [-40, 55]"),
    ("occupants", [2.5], "expected a whole number in [0, 5] persons, got 2.5"),
    ("occupants", [None], "expected a whole number"),
    ("occupants", [10**400], "= 1e+400 is outside the allowed range [0, 5]"),
    ("occupants", [], "no values"),
    ("absorptivity", 0.5, "expected a sequence"),
])
def test_bad_input_raises_one_line(parameter, values, expected):
    with pytest.raises(evtms.ParameterError) as err:
        sweep(parameter, values, backend="serial", progress=False)
    msg = str(err.value)
    assert expected in msg
    assert "\n" not in msg
