"""Figure helpers: labels from the parameter declarations, panel letters, what the figures draw."""
import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402

from evtms.app import plotting  # noqa: E402
from evtms.model.cosim import SECTIONS  # noqa: E402


def _declared_keys():
    return [f"{section}.{f}" for section, cls in SECTIONS.items() for f in cls.__dataclass_fields__
            if cls.field(f).metadata.get("unit")]


@pytest.mark.parametrize("key", ["heat_pump.mass_flow_motor_pump_rated_kilograms_per_second",
                                 "battery.temp_charge_zero_celsius", "cabin.h_air_shell_watts_per_square_meter_kelvin"])
def test_input_label_is_words_with_the_declared_unit(key):
    label = plotting.input_label(key)
    assert "_" not in label and "." not in label.split(":")[0]
    assert label.endswith("]") and "[" in label
    section, name = key.split(".", 1)
    unit = SECTIONS[section].field(name).metadata["unit"]
    assert label.rsplit("[", 1)[1][:-1] == plotting._UNIT_TEXT.get(unit, unit)


def test_every_declared_parameter_gets_a_label_without_code_words():
    for key in _declared_keys():
        label = plotting.input_label(key)
        words = label.split(":", 1)[1].rsplit("[", 1)[0]
        assert "_" not in label, key
        for unit_word in ("watts", "kelvin", "celsius", "kilograms", "seconds", "meters", "joules"):
            assert unit_word not in words.split(), (key, label)


def test_unknown_key_keeps_its_short_name():
    assert plotting.input_label("nowhere.some_thing_watts") == "nowhere: some thing"


def _toy_sobol():
    inputs = ["cabin.h_air_shell_watts_per_square_meter_kelvin", "motor.mass_motor_kilograms"]
    rows = [{"input": i, "output": o, "S1": s, "ST": s + 0.05, "S1_conf": 0.02, "ST_conf": c}
            for i, s, c in zip(inputs, (0.6, 0.0), (0.03, 0.1)) for o in ("a", "b")]
    return pd.DataFrame(rows)


def test_sobol_table_rows_are_labelled_and_insignificant_cells_grey():
    fig, axes = plotting.plot_sobol(_toy_sobol(), {"a": "output a (%)", "b": "output b (W)"})
    ax = axes[0]
    labels = [t.get_text() for t in ax.get_yticklabels()]
    assert labels == [plotting.input_label("cabin.h_air_shell_watts_per_square_meter_kelvin"),
                      plotting.input_label("motor.mass_motor_kilograms")]
    # motor: S_T = 0.05 with a 0.1 half-width includes zero -> grey; cabin: significant -> dark
    bold = [t for t in ax.texts if t.get_fontweight() == "bold"]
    colors = {round(t.get_position()[1]): t.get_color() for t in bold}
    assert colors[1] == "0.6" and colors[0] != "0.6"
    plt.close(fig)


def test_rule_penalty_has_panel_letters_and_separate_value_and_marker():
    ev = pd.DataFrame([{"strategy": s, "rule": r, "penalty_heat_pump_percent": 0.0, "temp_amb_celsius": t,
                        "cycle": "wltc3b", "trip": "cold1"}
                       for s in ("S1", "S2") for r in ("rule_loo", "always_on") for t in (-5.0, 5.0)])
    fig, axes = plotting.plot_rule_penalty(ev, form="linear")
    for ax, letter in zip(axes, "AB"):
        assert letter in [t.get_text() for t in ax.texts]
        value = [t for t in ax.texts if t.get_text() == "0.0"]
        marker_x = ax.collections[0].get_offsets()[:, 0]
        assert len(value) == 2
        # the written mean and the worst-cell marker are at different x, so a zero never hides under a marker
        assert np.all(np.abs(np.array([v.xy[0] for v in value]) - marker_x) > 0.2)
    plt.close(fig)


def test_save_writes_a_300_dpi_png_and_a_pdf_and_under_quick_a_draft_png_only(tmp_path, monkeypatch):
    from PIL import Image

    from evtms.core import paths

    monkeypatch.delenv(paths.STAGING_ENV, raising=False)
    monkeypatch.delenv(paths.QUICK_FIGURES_ENV, raising=False)
    fig, ax = plt.subplots(figsize=(2.0, 1.5))
    ax.plot([0, 1], [0, 1])
    plotting.save(fig, tmp_path / "full", "f")
    monkeypatch.setenv(paths.QUICK_FIGURES_ENV, "1")
    plotting.save(fig, tmp_path / "quick", "f")
    plt.close(fig)
    assert (tmp_path / "full" / "f.pdf").read_bytes().startswith(b"%PDF")
    assert sorted(p.name for p in (tmp_path / "quick").iterdir()) == ["f.png"]
    widths = {}
    for d in ("full", "quick"):
        with Image.open(tmp_path / d / "f.png") as image:
            widths[d] = image.width
    # bbox_inches="tight" trims a few pixels, so the sizes scale with the resolution to within them
    assert widths["full"] == pytest.approx(widths["quick"] * plotting.DPI / plotting.QUICK_DPI, abs=10)
