"""Uncertain inputs, the global-sensitivity campaigns and the paper-calibrated parameter set."""
import dataclasses
import json
import math

import numpy as np
import pandas as pd
import pytest

import evtms
from evtms.core import paper
from evtms.model import parameter_sets
from evtms.studies import calibration, gsa, uncertainty
from evtms.app.cli import main
from evtms.model.cosim import ThermalConfig
from evtms.core.parameters import ParameterError, ParameterSet, param


# --------------------------------------------------------------------------- declarations


def test_plausible_range_is_checked_at_declaration():
    with pytest.raises(ParameterError, match="contain the default"):
        param(1.0, unit="m", source="x", plausible=(2.0, 3.0))
    with pytest.raises(ParameterError, match="outside the allowed range"):
        param(1.0, unit="m", source="x", bounds=(0.0, 2.0), plausible=(0.5, 3.0))
    with pytest.raises(ParameterError, match="non-numeric"):
        param("a", unit="", source="x", plausible=(0.0, 1.0))

    @dataclasses.dataclass(frozen=True)
    class Demo(ParameterSet):
        """Demo."""

        width_meters: float = param(2.0, unit="m", source="estimate; plausible range: why", plausible=(1.0, 3.0))

    assert Demo.plausible("width_meters") == (1.0, 3.0)
    assert Demo.describe()[0]["plausible"] == (1.0, 3.0)


def test_every_estimate_declares_a_range_or_says_it_is_held():
    inputs = uncertainty.uncertain_inputs()
    keys = {u.key for u in inputs}
    assert len(inputs) >= 40 and len(keys) == len(inputs)
    for section, cls in uncertainty._sections():
        for f in dataclasses.fields(cls):
            src = f.metadata.get("source", "")
            if "unit" not in f.metadata or f.metadata.get("kind") != "number":
                continue
            if "engineering estimate" in src.lower():
                key = f"{section}.{f.name}"
                # an estimate is an input, or held fixed, or acts only outside the campaigns' single dry drives
                assert key in keys or "held fixed" in src or not uncertainty._in_single_drives(key), key
            if f"{section}.{f.name}" in keys:
                assert "plausible range: " in src, f"{section}.{f.name}: the reason of its range"
    # paper values stay fixed
    assert "cabin.absorptivity_shell" not in keys and "control.temp_cabin_setpoint_celsius" not in keys
    assert set(uncertainty.held_fixed()).isdisjoint(keys)


@pytest.mark.parametrize("corner", ["low", "high"])
def test_every_corner_of_the_box_is_a_valid_parameter_set(corner):
    inputs = uncertainty.uncertain_inputs()
    config = ThermalConfig.from_mapping(uncertainty.thermal_mapping([getattr(u, corner) for u in inputs]))
    for u in inputs:
        assert getattr(getattr(config, u.section), u.name) == pytest.approx(getattr(u, corner))


def test_thermal_mapping_rejects_a_wrong_length():
    with pytest.raises(ParameterError, match="values for"):
        uncertainty.thermal_mapping([1.0])


# --------------------------------------------------------------------------- campaigns


def test_campaign_resumes_to_the_same_rows(tmp_path):
    inputs = uncertainty.uncertain_inputs()[:3]
    once = gsa.run_campaign("mc", tmp_path / "once", size=3, seed=7, inputs=inputs, backend="serial")
    part = gsa.run_campaign("mc", tmp_path / "resumed", size=3, seed=7, inputs=inputs, backend="serial", limit=1)
    assert json.loads((part / "campaign.json").read_text())["status"] == "running"
    assert len(pd.read_csv(part / "results.csv")) == 1
    gsa.run_campaign("mc", part, size=3, seed=7, inputs=inputs, backend="serial")
    meta, samples, results = gsa.load_campaign(part)
    assert meta["status"] == "complete" and meta["seed"] == 7
    assert [d["input"] for d in meta["inputs"]] == [u.key for u in inputs]
    assert meta["inputs"][0]["low"] == inputs[0].low
    pd.testing.assert_frame_equal(results, gsa.load_campaign(once)[2])
    for u in inputs:  # samples inside the ranges
        assert samples[u.key].between(u.low, u.high).all()
    with pytest.raises(ParameterError, match="different campaign"):
        gsa.run_campaign("mc", part, size=3, seed=8, inputs=inputs, backend="serial")
    with pytest.raises(ParameterError, match="different campaign"):
        gsa.run_campaign("morris", part, size=3, seed=7, inputs=inputs, backend="serial")


def test_a_sobol_sample_grows_from_its_start(tmp_path):
    inputs = uncertainty.uncertain_inputs()[:1]
    small = gsa._sample("sobol", inputs, 4, 3)
    gsa.run_campaign("sobol", tmp_path, size=4, seed=3, inputs=inputs, backend="serial", limit=0)
    gsa.run_campaign("sobol", tmp_path, size=8, seed=3, inputs=inputs, backend="serial", limit=0)
    meta = json.loads((tmp_path / "campaign.json").read_text())
    grown = pd.read_csv(tmp_path / "samples.csv", index_col="index").to_numpy()
    assert meta["size"] == 8 and len(grown) == 8 * (len(inputs) + 2)
    np.testing.assert_allclose(grown[:len(small)], small, rtol=1e-9)


def test_outputs_of_the_estimates_match_the_single_runs(summer_run, winter_run):
    out = gsa.evaluate()
    s = summer_run.summary
    w = winter_run.summary
    assert out["range_reduction_summer_percent"] == pytest.approx(s["range_reduction_percent"])
    pw = w["pwr_tms_avg_watts"]
    assert out["ptc_share_winter_percent"] == pytest.approx(100 * pw["ptc"] / pw["total"])
    assert out["pwr_heat_pump_s0_watts"] == pytest.approx(w["pwr_heat_pump_avg_watts"])
    hp1 = out["pwr_heat_pump_s1_watts"]
    assert out["savings_s1_percent"] == pytest.approx(100 * (1 - hp1 / w["pwr_heat_pump_avg_watts"]))


def test_stored_campaigns_are_complete_and_their_indices_reproduce():
    for name in ("morris", "sobol", "mc"):
        meta, samples, results = gsa.load_campaign(gsa.DATA_DIR / name)
        assert meta["status"] == "complete", name
        assert len(results) == len(samples) and results.notna().all().all(), name
    stored = pd.read_csv(gsa.DATA_DIR / "sobol_indices.csv")
    again = gsa.sobol_indices(gsa.DATA_DIR / "sobol")
    np.testing.assert_allclose(again[["S1", "S1_conf", "ST", "ST_conf"]], stored[["S1", "S1_conf", "ST", "ST_conf"]],
                               rtol=1e-5, atol=1e-6)
    # the Sobol inputs are the ones Morris selects
    chosen = gsa.select_influential(pd.read_csv(gsa.DATA_DIR / "morris_indices.csv"))
    assert [d["input"] for d in gsa.load_campaign(gsa.DATA_DIR / "sobol")[0]["inputs"]] == chosen


def test_intervals_say_inside_or_outside_consistently():
    table = gsa.intervals(gsa.load_campaign(gsa.DATA_DIR / "mc")[2])
    assert (table["low"] <= table["median"]).all() and (table["median"] <= table["high"]).all()
    for out, r in table.iterrows():
        if not r["paper"]:
            continue
        if r["paper_relation"] == ">":
            assert (r["paper_in_interval"] == "inside") == (r["high"] > r["paper_value"]), out
        else:
            assert (r["paper_in_interval"] == "inside") == (r["low"] <= r["paper_value"] <= r["high"]), out
    assert table.loc["range_reduction_summer_percent", "paper_value"] == paper.value("range_reduction_summer_percent")


def test_intervals_of_a_known_sample():
    results = pd.DataFrame({out: np.linspace(0.0, 100.0, 101) for out in gsa.OUTPUTS})
    t = gsa.intervals(results)
    assert t.loc["range_reduction_summer_percent", "low"] == pytest.approx(5.0)
    assert t.loc["range_reduction_summer_percent", "high"] == pytest.approx(95.0)
    assert t.loc["range_reduction_summer_percent", "paper_in_interval"] == "inside"
    assert t.loc["pwr_tms_summer_watts", "paper_in_interval"] == "outside"  # > 1200 W never met by 0..100


# --------------------------------------------------------------------------- calibration


def test_residuals_of_values_and_bounds():
    outs = {t.output: t.value for t in calibration.TARGETS}
    assert all(r == 0.0 for r in calibration.residuals(outs).values())
    outs["pwr_tms_summer_watts"] = 2.0 * paper.value("pwr_tms_summer_min_watts")  # a bound exceeded: no cost
    outs["range_reduction_summer_percent"] = 1.1 * paper.value("range_reduction_summer_percent")
    r = calibration.residuals(outs)
    assert r["pwr_tms_summer_watts"] == 0.0
    assert r["range_reduction_summer_percent"] == pytest.approx(0.1)
    assert calibration.objective(outs) == pytest.approx(0.01)


def test_paper_calibrated_set_stays_in_its_ranges_and_reproduces_its_residuals():
    record = parameter_sets.load_calibration()
    changed = calibration.changed_parameters()
    assert len(changed) == len(record["fitted_inputs"]) > 0
    assert changed["position_in_range"].between(0.0, 1.0).all()
    outs = gsa.evaluate("paper-calibrated")
    for key, value in record["outputs_calibrated"].items():
        assert outs[key] == pytest.approx(value, rel=1e-9, abs=1e-9), key
    res = calibration.residuals(outs)
    for key, value in record["residuals_percent"].items():
        assert 100.0 * res[key] == pytest.approx(value, abs=1e-9), key
    assert calibration.objective(outs) == pytest.approx(record["objective"], rel=1e-9)
    # never the default
    assert evtms.simulate(evtms.Scenario(season="summer")).summary["range_reduction_percent"] == pytest.approx(
        record["outputs_estimates"]["range_reduction_summer_percent"])


def test_named_parameter_sets():
    assert parameter_sets.parameter_set("estimates") == ThermalConfig()
    assert parameter_sets.parameter_set("paper-calibrated") != ThermalConfig()
    with pytest.raises(ParameterError, match="unknown parameter set"):
        evtms.simulate(evtms.Scenario(season="summer"), thermal="paper-fitted")


def test_cli_selects_the_parameter_set(capsys):
    assert main(["simulate", "--season", "summer", "--parameters", "paper-calibrated", "--json"]) == 0
    calibrated = json.loads(capsys.readouterr().out)
    expected = parameter_sets.load_calibration()["outputs_calibrated"]["range_reduction_summer_percent"]
    assert calibrated["range_reduction_percent"] == pytest.approx(expected)
    with pytest.raises(SystemExit) as exc:
        main(["simulate", "--parameters", "nope"])
    assert exc.value.code == 2
    assert "invalid choice" in capsys.readouterr().err


def test_calibration_optimiser_runs_on_a_tiny_budget():
    keys = [u.key for u in uncertainty.uncertain_inputs()[:1]]
    fit = calibration.calibrate(keys, targets=("range_reduction_summer_percent",), popsize=2, maxiter=1,
                                backend="serial")
    section, name = keys[0].split(".", 1)
    u = uncertainty.uncertain_inputs()[0]
    assert u.low <= fit["parameters"][section][name] <= u.high
    assert math.isfinite(fit["objective"])



_POINT = gsa._evaluate_point  # the real evaluation of one point


def _one_point_at_a_time(item):
    """``gsa._evaluate_point`` without its batch form: four ``simulate`` calls per point."""
    return _POINT(item)


def test_a_batch_of_points_gives_the_rows_of_one_point_at_a_time(tmp_path, monkeypatch):
    """A chunk of a campaign in one compiled batch stores the rows of the point-by-point path (1e-9 relative)."""
    inputs = uncertainty.uncertain_inputs()
    batched = gsa.run_campaign("mc", tmp_path / "batched", size=3, seed=11, inputs=inputs, backend="serial", chunk=3)
    monkeypatch.setattr(gsa, "_evaluate_point", _one_point_at_a_time)
    alone = gsa.run_campaign("mc", tmp_path / "alone", size=3, seed=11, inputs=inputs, backend="serial", chunk=3)
    a, b = gsa.load_campaign(batched)[2], gsa.load_campaign(alone)[2]
    assert list(a.index) == list(b.index) == [0, 1, 2]
    np.testing.assert_allclose(a.to_numpy(), b.to_numpy(), rtol=1e-9, atol=1e-9)
    assert (tmp_path / "batched" / "samples.csv").read_bytes() == (tmp_path / "alone" / "samples.csv").read_bytes()


def test_evaluate_many_equals_evaluate_per_point():
    thermals = [None, {"cabin": {"mass_shell_kilograms": 240.0}}]
    outputs = ["savings_s1_percent", "range_reduction_summer_percent"]
    many = gsa.evaluate_many(thermals, outputs, threads=2)
    for t, row in zip(thermals, many):
        one = gsa.evaluate(t, outputs)
        assert set(row) == set(one)
        for k in row:
            assert (math.isnan(row[k]) and math.isnan(one[k])) or row[k] == pytest.approx(one[k], rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("method", ["mc", "morris"])
def test_a_batch_reproduces_rows_of_the_stored_campaigns(method):
    """The first points of a stored campaign, run as one batch, give its stored rows (written to 10 digits)."""
    meta, samples, results = gsa.load_campaign(gsa.DATA_DIR / method)
    by_key = {u.key: u for u in uncertainty.uncertain_inputs()}
    inputs = [by_key[d["input"]] for d in meta["inputs"]]
    items = [(i, uncertainty.thermal_mapping(samples.loc[i, [u.key for u in inputs]].to_numpy(), inputs))
             for i in range(4)]
    rows = gsa._evaluate_points(items, threads=2)
    assert [r["index"] for r in rows] == [0, 1, 2, 3]
    got = np.array([[r[k] for k in gsa.OUTPUTS] for r in rows])
    np.testing.assert_allclose(got, results.loc[range(4), list(gsa.OUTPUTS)].to_numpy(), rtol=1e-9, atol=1e-9)


def test_a_gsa_campaign_on_dask_stores_the_rows_of_the_serial_one(tmp_path):
    """The same Monte Carlo campaign on a local Dask cluster and in this process: the same rows, in the
    same file format (each point's runs batched per worker)."""
    inputs = uncertainty.uncertain_inputs()[:2]
    tables = {}
    for backend in ("serial", "dask"):
        out = gsa.run_campaign("mc", tmp_path / backend, size=4, seed=11, inputs=inputs, backend=backend,
                               workers=2, chunk=4)
        tables[backend] = pd.read_csv(out / "results.csv").sort_values("index").reset_index(drop=True)
    assert len(tables["serial"]) == 4 and list(tables["dask"].columns) == list(tables["serial"].columns)
    pd.testing.assert_frame_equal(tables["dask"], tables["serial"], rtol=1e-9, atol=0.0)
