"""Every numbered notebook runs under papermill in quick mode and writes its figures (draft PNGs only).

Adding ``notebooks/NN_*.ipynb`` without an entry in ``EXPECTED`` fails
``test_every_notebook_has_a_test``.
"""
import json

import pytest

from evtms.app.reproduce import numbered_notebooks, run_notebook

#: notebook number → figures (file stems) it must write.
EXPECTED = {
    "00": ["00_powertrain_trace", "00_range_no_tms"],
    "01": ["01_parked_car_validation", "01_heat_pump_tespy_parity"],
    "02": ["02_temperatures_summer", "02_temperatures_winter"],
    "03": ["03_cabin_loads", "03_tms_power", "03_range"],
    "04": ["04_sensitivity_summer", "04_sensitivity_winter"],
    "05": ["05_whr_energy", "05_whr_range", "05_s2_sweep", "05_best_parameters", "05_ga_convergence"],
    "06": ["06_all_weather", "06_all_weather_comfort", "06_all_weather_breakdown", "06_heat_pump_envelope"],
    "08": ["08_morris", "08_sobol", "08_intervals", "08_calibration_residuals"],
    "07": ["07_s1_landscape", "07_s2_scan", "07_whr_map", "07_steady_state", "07_rule_penalty"],
    "09": ["09_vehicles"],
    "10": ["10_real_year_monthly", "10_real_year_variants"],
}


def test_every_notebook_has_a_test():
    assert sorted(numbered_notebooks()) == sorted(EXPECTED)


def test_source_notebooks_are_clean_and_parameterised():
    for path in numbered_notebooks().values():
        nb = json.loads(path.read_text())
        tagged = [c for c in nb["cells"] if "parameters" in c.get("metadata", {}).get("tags", [])]
        assert len(tagged) == 1, f"{path.name}: needs exactly one cell tagged 'parameters'"
        for c in nb["cells"]:
            if c["cell_type"] == "code":
                assert not c.get("outputs"), f"{path.name}: source notebook has outputs"
                assert c.get("execution_count") is None, f"{path.name}: source notebook was executed"


@pytest.mark.slow
@pytest.mark.parametrize("number", sorted(EXPECTED))
def test_notebook_runs_quick(number, tmp_path):
    books = numbered_notebooks()
    assert number in books, f"notebook {number} is missing"
    out = run_notebook(books[number], tmp_path, quick=True, progress=False)
    assert out.exists()
    for stem in EXPECTED[number]:
        assert (tmp_path / "figures" / f"{stem}.png").stat().st_size > 5000
        assert not (tmp_path / "figures" / f"{stem}.pdf").exists()  # quick: no PDF (the full run writes it)
    nb = json.loads(out.read_text())
    for cell in nb["cells"]:
        for output in cell.get("outputs", []):
            text = "".join(output.get("text", "")) + "".join(output.get("data", {}).get("text/plain", ""))
            assert "PosixPath" not in text, f"{number}: a cell shows a path object"
            assert output.get("name") != "stderr", f"{number}: stderr in the executed notebook: {text[:200]}"
