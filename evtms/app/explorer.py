"""The explorer: an ipywidgets app that runs the compiled model on every change (``make explore`` serves it with Voilà).

:func:`build_explorer` returns the app as one widget (controls on the left, results on the right), so it runs
in a notebook, under Voilà (``notebooks/explorer.ipynb``) and in tests without a browser.  Each change of a
control builds a :class:`evtms.Scenario` and runs :func:`evtms.simulate` (a few tens of milliseconds once the
compiled code and the drive trace of those conditions are cached; a new ambient or cycle costs one FASTSim run
first).  An input the model refuses is shown as the one line of its :class:`evtms.ParameterError`.

Shown: the cabin, battery and motor temperatures against time, the mean TMS power by component
(``pwr_tms_avg_watts``), and the range (``range_miles``) with its loss against the car without thermal
management (``range_reduction_percent``), beside the paper's summer and winter presets (S0, WLTC Class 3b
twice, computed once per vehicle) and beside S0 at the same conditions.
"""
from __future__ import annotations

import html
import io
import time
import warnings
from collections import OrderedDict
from typing import Any

import ipywidgets as w
from matplotlib.figure import Figure

from evtms.core import paper
from evtms.core.parameters import ParameterError
from evtms.model.cycles import CYCLES
from evtms.model.scenario import BATTERY_POLICIES, BOUNDS, SEASON_DEFAULTS, WHR_STRATEGIES, Scenario
from evtms.model.simulation import shortfall_message, simulate
from evtms.model.vehicles import vehicle_table
from evtms.app.plotting import COMPONENT_LABELS, PAPER_COLORS

__all__ = ["Explorer", "build_explorer", "vehicle_choices", "PRESETS"]

#: The paper's reference cases the range is compared with (S0, WLTC Class 3b twice, the season's sun).
PRESETS = ("summer", "winter")

#: TMS components of ``pwr_tms_avg_watts`` in plotting order.
_COMPONENTS = ("compressor", "fans", "pumps", "ptc", "backup_heater")

_CYCLE_LABELS = {"wltc3b": "WLTC Class 3b", "udds": "UDDS", "hwfet": "HWFET", "parked": "parked"}

_WHR_NAMES = {"temp_whr_on_celsius": "T_on", "temp_whr_off_celsius": "T_off", "q_whr_watts": "Q_whr"}
_WHR_UNITS = {"temp_whr_on_celsius": "°C", "temp_whr_off_celsius": "°C", "q_whr_watts": "W"}

#: Simulations kept in memory (a scenario seen again is not run again).
_CACHE_SIZE = 64


def vehicle_choices() -> list[tuple[str, str]]:
    """``(label, vehicle)`` for every vehicle of :func:`evtms.model.vehicles.vehicle_table` with a thermal set of its own."""
    return [(f"{row['thermal_set']}: {row['title']}", row["vehicle"]) for row in vehicle_table()
            if row.get("thermal_set")]


_STYLE = {"description_width": "10em"}
_WIDTH = "30em"


def _slider(name: str, description: str, step: float, value: float, integer: bool = False):
    lo, hi, unit = BOUNDS[name]
    label = f"{description} ({unit.replace('m2', 'm²')})" if unit and unit != "persons" else description
    if integer:
        return w.IntSlider(value=value, min=lo, max=hi, step=step, description=label, continuous_update=False,
                           style=_STYLE, layout=w.Layout(width=_WIDTH))
    return w.FloatSlider(value=value, min=lo, max=hi, step=step, description=label, continuous_update=False,
                         readout_format=".0f", style=_STYLE, layout=w.Layout(width=_WIDTH))


def _mi(value) -> str:
    return "—" if value is None else f"{value:.1f}"


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text if isinstance(exc, ParameterError) else f"{type(exc).__name__}: {text}"


class Explorer:
    """The explorer's widgets, its simulation cache and its update logic (:func:`build_explorer` makes one).

    Attributes
    ----------
    widget : ipywidgets.Widget
        The app's layout.
    controls : dict of str to ipywidgets.Widget
        The inputs by :class:`evtms.Scenario` field (``whr_auto`` for the WHR map's rule).
    range_label, error_label, note_label, timing_label : ipywidgets.HTML
        The range and its comparisons, the model's error line (empty when the inputs are valid), the
        run's notes (shortfalls, the rule's choice) and the time the last update took.
    figure : ipywidgets.Image
        The temperatures, TMS power and range bars of the last valid run (PNG).
    last_summary : dict or None
        ``summary`` of the last valid run.
    timings : dict of str to float
        Seconds of the last update: ``model`` (the :func:`evtms.simulate` calls), ``figure`` and ``total``.
    """

    def __init__(self, vehicles: list[tuple[str, str]] | None = None):
        self._cache: OrderedDict[tuple, Any] = OrderedDict()
        self._presets: dict[str, dict[str, Any]] = {}
        self._hold = False
        self.last_summary: dict[str, Any] | None = None
        self.timings: dict[str, float] = {}
        vehicles = vehicles if vehicles is not None else vehicle_choices()
        winter = SEASON_DEFAULTS["winter"]
        c = self.controls = {
            "vehicle": w.Dropdown(options=vehicles, value=vehicles[0][1], description="vehicle",
                                  style=_STYLE, layout=w.Layout(width=_WIDTH)),
            "cycle": w.Dropdown(options=[(_CYCLE_LABELS.get(k, k), k) for k in CYCLES if k != "parked"],
                                value="wltc3b", description="drive cycle", style=_STYLE,
                                layout=w.Layout(width=_WIDTH)),
            "repeats": w.IntSlider(value=2, min=1, max=10, step=1, description="laps", continuous_update=False,
                                   style=_STYLE, layout=w.Layout(width=_WIDTH)),
            "temp_amb_celsius": _slider("temp_amb_celsius", "ambient", 1.0, winter["temp_amb_celsius"]),
            "solar_direct_watts_per_square_meter": _slider("solar_direct_watts_per_square_meter", "direct sun", 50.0,
                                                           winter["solar_direct_watts_per_square_meter"]),
            "solar_diffuse_watts_per_square_meter": _slider("solar_diffuse_watts_per_square_meter", "diffuse sun",
                                                            50.0, winter["solar_diffuse_watts_per_square_meter"]),
            "occupants": _slider("occupants", "occupants", 1, 1, integer=True),
            "humid_air": w.Checkbox(value=False, description="humid air (off: dry air, as the paper)", indent=False),
            "relative_humidity_percent": _slider("relative_humidity_percent", "humidity", 5.0, 60.0),
            "battery_policy": w.ToggleButtons(options=list(BATTERY_POLICIES), value="paper",
                                              description="battery policy", style={**_STYLE, "button_width": "6em"}),
            "whr": w.ToggleButtons(options=list(WHR_STRATEGIES), value="S0", description="WHR strategy",
                                   style={**_STYLE, "button_width": "4em"}),
            "whr_auto": w.Checkbox(value=False, description="from the WHR map's rule (auto)", indent=False),
            "temp_whr_on_celsius": _slider("temp_whr_on_celsius", "T_on", 1.0, 40.0),
            "temp_whr_off_celsius": _slider("temp_whr_off_celsius", "T_off", 1.0, 30.0),
            "q_whr_watts": _slider("q_whr_watts", "Q_whr", 10.0, 400.0),
        }
        self.preset = w.Dropdown(options=[("(choose to set ambient and sun)", ""),
                                          ("summer: 35 °C, 800 W/m² direct", "summer"),
                                          ("winter: −5 °C, 200 W/m² diffuse", "winter")],
                                 value="", description="paper preset", style=_STYLE, layout=w.Layout(width=_WIDTH))
        self._s1_box = w.VBox([c["temp_whr_on_celsius"], c["temp_whr_off_celsius"]])
        self._s2_box = w.VBox([c["q_whr_watts"]])
        self._auto_box = w.VBox([c["whr_auto"]], layout=w.Layout(margin="0 0 0 10.5em"))
        self.range_label = w.HTML()
        self.range_label.add_class("evtms-range")
        self.error_label = w.HTML()
        self.error_label.add_class("evtms-error")
        self.note_label = w.HTML()
        self.timing_label = w.HTML()
        self.timing_label.add_class("evtms-timing")
        self.figure = w.Image(format="png", layout=w.Layout(width="760px"))
        controls = w.VBox([self.preset, c["vehicle"], c["cycle"], c["repeats"], c["temp_amb_celsius"],
                           c["solar_direct_watts_per_square_meter"], c["solar_diffuse_watts_per_square_meter"],
                           c["occupants"], w.VBox([c["humid_air"]], layout=w.Layout(margin="0 0 0 10.5em")),
                           c["relative_humidity_percent"], c["battery_policy"], c["whr"], self._auto_box, self._s1_box,
                           self._s2_box, self.timing_label], layout=w.Layout(width="31em"))
        results = w.VBox([self.error_label, self.range_label, self.note_label, self.figure])
        self.widget = w.HBox([controls, results])
        self.widget.add_class("evtms-explorer")
        for name, control in c.items():
            control.add_class(f"evtms-{name.replace('_', '-')}")
            control.observe(self._changed, names="value")
        self.preset.observe(self._apply_preset, names="value")
        self._show_whr_parameters()
        self.update()

    # --- inputs -------------------------------------------------------------------------------------------

    def scenario_fields(self) -> dict[str, Any]:
        """The :class:`evtms.Scenario` fields the controls stand for (WHR parameters only for their strategy)."""
        c = self.controls
        fields = {name: c[name].value for name in ("vehicle", "cycle", "repeats", "temp_amb_celsius",
                                                   "solar_direct_watts_per_square_meter",
                                                   "solar_diffuse_watts_per_square_meter", "occupants",
                                                   "battery_policy", "whr")}
        fields["season"] = "neutral"
        fields["relative_humidity_percent"] = c["relative_humidity_percent"].value if c["humid_air"].value else None
        auto = c["whr_auto"].value
        if fields["whr"] == "S1":
            fields["temp_whr_on_celsius"] = "auto" if auto else c["temp_whr_on_celsius"].value
            fields["temp_whr_off_celsius"] = "auto" if auto else c["temp_whr_off_celsius"].value
        elif fields["whr"] == "S2":
            fields["q_whr_watts"] = "auto" if auto else c["q_whr_watts"].value
        return fields

    def _changed(self, change=None) -> None:
        if change is not None and change["owner"] in (self.controls["whr"], self.controls["whr_auto"]):
            self._show_whr_parameters()
        if not self._hold:
            self.update()

    def _show_whr_parameters(self) -> None:
        whr, auto = self.controls["whr"].value, self.controls["whr_auto"].value
        self._auto_box.layout.display = None if whr != "S0" else "none"
        self._s1_box.layout.display = None if whr == "S1" and not auto else "none"
        self._s2_box.layout.display = None if whr == "S2" and not auto else "none"

    def _apply_preset(self, change) -> None:
        season = change["new"]
        if not season:
            return
        self._hold = True
        try:
            for name, value in SEASON_DEFAULTS[season].items():
                self.controls[name].value = value
            self.controls["cycle"].value, self.controls["repeats"].value = "wltc3b", 2
            self.controls["occupants"].value = 1
        finally:
            self._hold = False
        self.preset.value = ""
        self.update()

    # --- model ----------------------------------------------------------------------------------------------

    def _run(self, fields: dict[str, Any]):
        """:func:`evtms.simulate` of ``fields`` (cached); raises what the model raises."""
        key = tuple(sorted(fields.items()))
        if key in self._cache:
            self._cache.move_to_end(key)
            return self._cache[key]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the vehicles offered have their own thermal set
            result = simulate(Scenario(**fields))
        self._cache[key] = result
        if len(self._cache) > _CACHE_SIZE:
            self._cache.popitem(last=False)
        return result

    def preset_summary(self, season: str, vehicle: str) -> dict[str, Any]:
        """``summary`` of the paper's ``season`` preset (S0, WLTC Class 3b twice) for ``vehicle`` (run once)."""
        key = f"{season}:{vehicle}"
        if key not in self._presets:
            self._presets[key] = self._run({"season": season, "vehicle": vehicle}).summary
        return self._presets[key]

    def update(self) -> None:
        """Run the scenario of the controls and show it (or the model's one-line error)."""
        t0 = time.perf_counter()
        fields = self.scenario_fields()
        try:
            result = self._run(fields)
            t_model = time.perf_counter() - t0
            s0_fields = {k: v for k, v in fields.items() if k not in ("temp_whr_on_celsius", "temp_whr_off_celsius",
                                                                      "q_whr_watts")}
            s0_fields["whr"] = "S0"
            t1 = time.perf_counter()
            s0 = self._run(s0_fields).summary if fields["whr"] != "S0" else result.summary
            presets = {season: self.preset_summary(season, fields["vehicle"]) for season in PRESETS}
            t_model += time.perf_counter() - t1
        except Exception as exc:  # shown in the app, one line (the model's ParameterError text)
            self.error_label.value = f"<span style='color:#b00020'><b>input error:</b> {html.escape(_one_line(exc))}</span>"
            self.range_label.value = "<span style='color:#888'>range: — (no valid run)</span>"
            self.note_label.value = ""
            self.last_summary = None
            self.timings = {"model": time.perf_counter() - t0, "figure": 0.0, "total": time.perf_counter() - t0}
            self._show_timing()
            return
        summary = result.summary
        self.error_label.value = ""
        self.last_summary = summary
        self.range_label.value = self._range_html(summary, s0, presets)
        self.note_label.value = self._notes_html(summary)
        t2 = time.perf_counter()
        self.figure.value = self._figure_png(result, s0, presets)
        t_end = time.perf_counter()
        self.timings = {"model": t_model, "figure": t_end - t2, "total": t_end - t0}
        self._show_timing()

    def _show_timing(self) -> None:
        t = self.timings
        self.timing_label.value = (f"<small style='color:#666'>last update: model {1e3 * t['model']:.0f} ms, "
                                   f"figure {1e3 * t['figure']:.0f} ms</small>")

    # --- outputs --------------------------------------------------------------------------------------------

    @staticmethod
    def _range_html(summary: dict, s0: dict, presets: dict[str, dict]) -> str:
        rng = summary["range_miles"]
        whr = summary["scenario"]["whr"]
        parts = [f"<span class='evtms-range-value' style='font-size:140%'><b>range {_mi(rng)} mi</b></span>"
                 f" &nbsp; range loss {_mi(summary['range_reduction_percent'])} % against "
                 f"{_mi(summary['range_no_tms_miles'])} mi without thermal management"]
        if whr != "S0" and rng is not None and s0["range_miles"]:
            gain = rng - s0["range_miles"]
            parts.append(f"{whr} against S0 at these conditions: {gain:+.2f} mi "
                         f"({100.0 * gain / s0['range_miles']:+.2f} %; S0 {s0['range_miles']:.1f} mi)")
        refs = []
        for season in PRESETS:
            p = presets[season]
            paper_loss = paper.value(f"range_reduction_{season}_percent")
            refs.append(f"{season} {_mi(p['range_miles'])} mi, loss {_mi(p['range_reduction_percent'])} % "
                        f"(paper {paper_loss:.2f} %)")
        parts.append("presets (S0, WLTC Class 3b twice): " + "; ".join(refs))
        return "<br>".join(parts)

    @staticmethod
    def _notes_html(summary: dict) -> str:
        notes = []
        short = shortfall_message(summary)
        if short:
            notes.append(short)
        rule = summary["scenario"].get("whr_rule_note")
        if rule:
            notes.append(rule)
        if summary["scenario"].get("whr_parameters_from_rule"):
            sc = summary["scenario"]
            chosen = ", ".join(f"{_WHR_NAMES[k]} = {sc[k] + 0.0:.0f} {_WHR_UNITS[k]}" for k in sc["whr_parameters_from_rule"])
            notes.append(f"the WHR map's rule chose {chosen}")
        return "".join(f"<div style='color:#8a5a00'>note: {html.escape(n)}</div>" for n in notes)

    @staticmethod
    def _figure_png(result, s0: dict, presets: dict[str, dict]) -> bytes:
        ts, summary = result.timeseries, result.summary
        fig = Figure(figsize=(7.6, 6.4), dpi=100)
        grid = fig.add_gridspec(2, 2, height_ratios=(1.15, 1.0))
        ax_t = fig.add_subplot(grid[0, :])
        minutes = (ts["time_seconds"] - ts["time_seconds"][0]) / 60.0
        for node in ("cabin", "battery", "motor"):
            ax_t.plot(minutes, ts[f"temp_{node}_celsius"], color=PAPER_COLORS[node], label=node)
        ax_t.plot(minutes, ts["temp_amb_celsius"], color="0.5", ls=":", label="ambient")
        ax_t.set_xlabel("time [min]")
        ax_t.set_ylabel("temperature [°C]")
        ax_t.legend(loc="best", ncol=4, fontsize="small")
        ax_t.grid(alpha=0.3)
        ax_t.set_title("A  temperatures", loc="left", fontsize="medium")

        ax_p = fig.add_subplot(grid[1, 0])
        power = summary["pwr_tms_avg_watts"]
        cases = {"this run": power}
        if summary["scenario"]["whr"] != "S0":
            cases["S0 here"] = s0["pwr_tms_avg_watts"]
        for season in PRESETS:
            cases[season] = presets[season]["pwr_tms_avg_watts"]
        names = list(cases)
        bottom = [0.0] * len(names)
        for comp in _COMPONENTS:
            vals = [cases[n].get(comp, 0.0) for n in names]
            ax_p.bar(names, vals, bottom=bottom, color=PAPER_COLORS[comp], label=COMPONENT_LABELS[comp], width=0.6)
            bottom = [b + v for b, v in zip(bottom, vals)]
        ax_p.set_ylabel("mean TMS power [W]")
        ax_p.legend(fontsize="x-small", loc="upper right")
        ax_p.set_ylim(0, max(max(bottom), 1.0) * 1.45)
        ax_p.grid(alpha=0.3, axis="y")
        ax_p.set_title("B  TMS power by component", loc="left", fontsize="medium")
        ax_p.tick_params(axis="x", labelsize="small")

        ax_r = fig.add_subplot(grid[1, 1])
        ranges = {"this run": summary["range_miles"]}
        if summary["scenario"]["whr"] != "S0":
            ranges["S0 here"] = s0["range_miles"]
        for season in PRESETS:
            ranges[season] = presets[season]["range_miles"]
        colors = ["#4c72b0"] + ["#8c8c8c"] * (len(ranges) - 1)
        ranges = {k: (v or 0.0) for k, v in ranges.items()}
        no_tms = summary["range_no_tms_miles"] or 0.0
        bars = ax_r.bar(list(ranges), list(ranges.values()), color=colors, width=0.6)
        ax_r.bar_label(bars, fmt="%.0f", fontsize="small")
        ax_r.axhline(no_tms, color="k", ls="--", lw=1, label="without TMS (this run)")
        ax_r.set_ylabel("range [mi]")
        ax_r.set_ylim(0, max(max(ranges.values()), no_tms, 1.0) * 1.2)
        ax_r.legend(fontsize="x-small", loc="upper right")
        ax_r.grid(alpha=0.3, axis="y")
        ax_r.set_title("C  range", loc="left", fontsize="medium")
        ax_r.tick_params(axis="x", labelsize="small")
        fig.subplots_adjust(left=0.09, right=0.98, top=0.95, bottom=0.07, hspace=0.32, wspace=0.3)
        buf = io.BytesIO()
        fig.savefig(buf, format="png")
        return buf.getvalue()


def build_explorer(vehicles: list[tuple[str, str]] | None = None) -> w.Widget:
    """The explorer app as one ipywidgets layout (controls and results); shows the winter preset at start.

    Parameters
    ----------
    vehicles : list of (label, vehicle), optional
        Vehicle choices; default: :func:`vehicle_choices` (the cars with a thermal set of their own).

    Returns
    -------
    ipywidgets.HBox
        The app; its :class:`Explorer` (controls, labels, last summary, timings) is its ``explorer`` attribute.
    """
    app = Explorer(vehicles)
    app.widget.explorer = app
    return app.widget
