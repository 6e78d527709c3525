"""Messages a reader sees: errors name the field from Python and the flag on the command line, the summary of
``evtms simulate`` has units and no bare ``None``, one sweep warning per kind of shortfall, private figure folders."""
from __future__ import annotations

import os
import re
import stat
import sys

import matplotlib
import pandas as pd
import pytest

matplotlib.use("Agg")

from evtms.app import cli, plotting
from evtms.app.reproduce import progress_to_terminal
from evtms.core import paths
from evtms.core.parameters import ParameterError, command_line_message, command_line_names
from evtms.model.scenario import Scenario
from evtms.model.simulation import COMFORT_WARNING_SECONDS
from evtms.studies.optimize import GAConfig

#: inconsistent or out-of-range scenarios: (fields, field the message must name, flag the command line shows)
BAD = [
    (dict(season="winter", whr="S1", temp_whr_on_celsius=40.0), "Scenario.temp_whr_off_celsius", "--t-off"),
    (dict(season="winter", whr="S1", temp_whr_off_celsius=10.0), "Scenario.temp_whr_on_celsius", "--t-on"),
    (dict(season="winter", whr="S1", temp_whr_on_celsius=30.0, temp_whr_off_celsius=28.0),
     "Scenario.temp_whr_off_celsius", "--t-off"),
    (dict(season="winter", whr="S2"), "Scenario.q_whr_watts", "--q-whr"),
    (dict(season="winter", q_whr_watts=300.0), "Scenario.whr='S2'", "--whr S2"),
    (dict(season="off", whr="S2", q_whr_watts=300.0), "Scenario.thermal_management='on'", "--thermal-management on"),
    (dict(duration_seconds=60.0), "Scenario.cycle='parked'", "--cycle parked"),
    (dict(season="winter", whr="S1", temp_whr_on_celsius="auto"), "Scenario.temp_whr_off_celsius", "--t-off"),
    (dict(transmittance=1.5), "Scenario.transmittance", "--transmittance"),
    (dict(occupants=None), "Scenario.occupants", "--occupants"),
]


@pytest.mark.parametrize("fields, name, flag", BAD)
def test_api_errors_name_the_field_and_the_command_line_the_flag(fields, name, flag):
    with pytest.raises(ParameterError) as err:
        Scenario(**fields)
    text = str(err.value)
    assert name in text and "\n" not in text
    assert not re.search(r"(^|\s)--[a-z]", text), text  # no flag in a Python error
    shown = command_line_message(text)
    assert flag in shown and "Scenario." not in shown, shown


def test_the_example_of_a_missing_threshold():
    with pytest.raises(ParameterError, match=r"Scenario.temp_whr_off_celsius is missing$") as err:
        Scenario(whr="S1", temp_whr_on_celsius=40)
    assert command_line_message(str(err.value)) == "--whr S1 needs both --t-on and --t-off (°C); --t-off is missing"


def test_rewrite_is_exact_on_names():
    names = {"Scenario.whr": "--whr", "Scenario.q_whr_watts": "--q-whr"}
    # a longer name that starts with a known one, a field without a flag and text around stay as they are
    assert command_line_message("Scenario.whr_x, Scenario.whr, Scenario.q_whr_watts=300 and X.whr", names) == \
        "Scenario.whr_x, --whr, --q-whr 300 and X.whr"
    assert command_line_message("Scenario.whr='S1' needs it", names) == "--whr S1 needs it"
    assert command_line_message("nothing to change", {}) == "nothing to change"


def test_every_flag_of_the_declarations_is_known():
    names = command_line_names()
    assert names["Scenario.temp_whr_off_celsius"] == "--t-off"
    assert names["GAConfig.population"] == GAConfig.flags()["population"]
    assert set(Scenario.flags().values()) <= set(names.values())


def test_cli_prints_the_flag(capsys):
    assert cli.main(["simulate", "--season", "winter", "--whr", "S1", "--t-on", "40"]) == 2
    err = capsys.readouterr().err
    assert err == "evtms simulate: error: --whr S1 needs both --t-on and --t-off (°C); --t-off is missing\n"


def test_cli_summary_has_units_and_no_bare_none(capsys, winter_run):
    summary = dict(winter_run.summary)
    summary.update(time_depleted_seconds=None, time_to_setpoint_seconds=None, energy_traction_joules=1.82818e7)
    cli._print_summary(summary)
    out = capsys.readouterr().out
    lines = {line.split()[0]: line for line in out.splitlines() if line and not line.startswith(" ")}
    assert "None" not in out and "e+" not in out and not re.search(r"\bnan\b", out.lower())
    assert lines["energy_traction_joules"].split()[1:] == ["5.08", "kWh"]
    assert lines["energy_backup_heater_joules"].endswith(f"{summary['energy_backup_heater_joules'] / 3.6e3:.0f} Wh")
    assert "not reached" in lines["time_depleted_seconds"]
    assert "not reached" in lines["time_to_setpoint_seconds"]
    assert lines["range_miles"].endswith(f"{summary['range_miles']:.1f} mi")
    assert lines["depleted"].endswith(" no")
    assert "compressor" in lines["pwr_tms_avg_watts"] and lines["pwr_tms_avg_watts"].endswith(" W")
    assert "°C" in lines["temp_final_celsius"]
    assert lines["soc_final"].endswith(" %")
    # aligned: every value starts in the same column
    starts = {len(line) - len(line[len(line.split()[0]):].lstrip()) for line in lines.values()}
    assert len(starts) == 1


def test_sweep_warns_once_per_kind_naming_a_shown_column():
    df = pd.DataFrame({"temp_amb_celsius": [-30.0, -5.0, 40.0, 45.0],
                       "time_cabin_outside_band_seconds": [0.0, None, COMFORT_WARNING_SECONDS + 1, 900.0],
                       "time_discharge_limited_seconds": [12.0, 0.0, 0.0, 0.0],
                       "depleted": [False, False, False, True]})
    checks = cli._sweep_shortfalls(df)
    assert [(column, list(df.loc[mask, "temp_amb_celsius"])) for _, column, mask in checks] == [
        ("time_cabin_outside_band_seconds", [40.0, 45.0]),
        ("time_discharge_limited_seconds", [-30.0]),
        ("depleted", [45.0]),
    ]
    assert all(" or " not in what for what, _, _ in checks)  # one thing per warning
    assert cli._sweep_shortfalls(df.assign(time_cabin_outside_band_seconds=0.0, time_discharge_limited_seconds=0.0,
                                           depleted=False)) == []


def test_default_figure_folder_is_private_to_the_run(tmp_path, monkeypatch, capsys):
    monkeypatch.delenv(paths.STAGING_ENV, raising=False)
    monkeypatch.setattr(plotting, "_scratch_figures", None)
    fig, _ = plotting._subplots()
    plotting.save(fig, None, "probe")
    folder = plotting.scratch_figures_dir()
    assert (folder / "probe.png").is_file() and folder != paths.SCRATCH_FIGURES_DIR
    assert stat.S_IMODE(os.stat(folder).st_mode) == 0o700
    assert str(folder) in capsys.readouterr().out  # said once where the figures went
    monkeypatch.setattr(plotting, "_scratch_figures", None)
    other = plotting.scratch_figures_dir()  # another run: another folder
    assert other != folder
    # under evtms reproduce the staging folder wins
    monkeypatch.setenv(paths.STAGING_ENV, str(tmp_path))
    plotting.save(fig, None, "staged")
    assert (tmp_path / "staged.png").is_file()


def test_progress_only_on_a_terminal(monkeypatch):
    monkeypatch.delenv("EVTMS_PROGRESS_TO_TERMINAL", raising=False)
    with progress_to_terminal() as bar:  # pytest captures stderr: not a terminal
        assert bar is False
    monkeypatch.setenv("EVTMS_PROGRESS_TO_TERMINAL", "1")
    import tqdm.auto
    import tqdm.std
    widget = tqdm.auto.tqdm
    with progress_to_terminal() as bar:
        assert bar == sys.__stderr__.isatty()
        assert tqdm.auto.tqdm is tqdm.std.tqdm  # text bars, never a widget in the notebook
    assert tqdm.auto.tqdm is widget


def test_every_notebook_reads_quick_and_draws_bars_on_a_terminal_only():
    """``quick`` changes a budget in every numbered notebook (beyond its parameters cell); long steps take their
    progress flag from :func:`progress_to_terminal`, never a bare ``progress=True``."""
    import json

    from evtms.app.reproduce import numbered_notebooks

    for path in numbered_notebooks().values():
        cells = [c for c in json.loads(path.read_text())["cells"] if c["cell_type"] == "code"
                 and "parameters" not in c.get("metadata", {}).get("tags", [])]
        code = "\n".join("".join(c["source"]) for c in cells)
        assert re.search(r"\bquick\b", code), f"{path.name}: quick changes nothing"
        assert "progress=True" not in code and "progress=not quick" not in code, path.name
