"""Summaries of the validation notebook (evtms.studies.validation): TESPy parity and the parked car, on made-up frames."""
import numpy as np
import pandas as pd
import pytest

from evtms.components.cabin import h_exterior_watts_per_square_meter_kelvin
from evtms.core import paper
from evtms.studies import validation


def _parity(n=4):
    duty = np.linspace(1500.0, 4500.0, n)
    df = pd.DataFrame({"q_supply_watts": duty})
    for stem, _ in validation.PARITY_QUANTITIES:
        df[f"{stem}_tespy"] = np.linspace(1.0, 2.0, n)
        df[f"{stem}_evtms"] = df[f"{stem}_tespy"] * (1.0 + 1e-12)
    df["temp_cond_celsius_tespy"] = 40.0
    df["temp_cond_celsius_evtms"] = 40.0 + duty / 1000.0  # 1.5 … 4.5 K warmer, growing with the duty
    return df


def test_parity_summary_reads_the_condenser_gap():
    s = validation.parity_summary(_parity())["value"]
    assert s["operating points"] == 4
    assert s["largest relative difference, bookkeeping quantities"] == pytest.approx(1e-12, rel=1e-3)
    assert s["condensing temperature, evtms − TESPy, mean (K)"] == pytest.approx(3.0)
    assert s["condensing temperature, largest |evtms − TESPy| (K)"] == pytest.approx(4.5)
    assert s["condensing temperature, largest relative difference in kelvin"] == pytest.approx(4.5 / 313.15)
    assert s["correlation of the difference with the heat duty"] == pytest.approx(1.0)


def test_parked_summary_start_end_and_paper():
    parked = pd.DataFrame({"temp_cabin_celsius": [25.5, 40.0, 52.0], "temp_shell_celsius": [25.0, 45.0, 50.0],
                           "temp_interior_celsius": [25.5, 50.0, 60.0], "temp_amb_celsius": [24.0, 27.0, 30.0]})
    boundary = pd.DataFrame({"solar_direct_watts_per_square_meter": [500.0, 700.0, 650.0]})
    t = validation.parked_summary(parked, boundary)
    assert list(t.columns) == ["paper", "evtms"]
    assert t.loc["cabin air, end (°C)", "evtms"] == 52.0
    assert t.loc["cabin air, end (°C)", "paper"] == str(paper.get("temp_cabin_parked_end_celsius"))
    assert t.loc["cabin air, end − paper's end (K)", "evtms"] == pytest.approx(
        52.0 - paper.value("temp_cabin_parked_end_celsius"))
    assert t.loc["ambient, start (°C)", "evtms"] == 24.0 and t.loc["shell, end (°C)", "paper"] == ""
    assert t.loc["peak direct irradiance on the horizontal (W/m²)", "evtms"] == 700.0
    assert t.loc["exterior convection at standstill (W/(m² K))", "evtms"] == pytest.approx(
        h_exterior_watts_per_square_meter_kelvin(0.0))
