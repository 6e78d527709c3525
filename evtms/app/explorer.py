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
import math
import struct
import time
import warnings
import zlib
from collections import OrderedDict
from typing import Any

import ipywidgets as w
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from evtms.core import paper
from evtms.core.parameters import ParameterError
from evtms.model.cycles import CYCLES
from evtms.model.scenario import BATTERY_POLICIES, BOUNDS, SEASON_DEFAULTS, WHR_STRATEGIES, Scenario
from evtms.model.simulation import shortfall_message, simulate
from evtms.model.vehicles import vehicle_table
from evtms.app.plotting import COMPONENT_LABELS, PAPER_COLORS

__all__ = ["Explorer", "ExplorerFigure", "build_explorer", "vehicle_choices", "PRESETS"]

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
    plot : ExplorerFigure
        The matplotlib figure behind ``figure``, made once and updated in place.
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
        self.plot = ExplorerFigure()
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
        self.figure.value = self.plot.update(result, s0, presets)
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


#: Bar slots of panels B and C: this run, S0 at these conditions (only for S1/S2), then the presets.
_BAR_SLOTS = 2 + len(PRESETS)
#: Temperature axis limits are whole multiples of this step, one step beyond the curves when they are set.
_TEMP_STEP_CELSIUS = 5.0
#: Temperature limits are kept while the curves fit inside and leave at most this much more room.
_TEMP_SLACK_CELSIUS = 20.0
#: Headroom above the tallest bar of panels B (legend) and C (bar labels), as a factor.
_POWER_HEADROOM = 1.45
_RANGE_HEADROOM = 1.2
#: A bar axis' top is kept while the tallest bar with its headroom fits and uses at least 1/this of it;
#: a new top leaves room for bars this much taller.
_BAR_TOP_SLACK = 2.0
_BAR_TOP_GROWTH = 1.1
#: zlib level of the PNG sent to the browser (1: fastest; the image is redrawn on every change).
_PNG_COMPRESS_LEVEL = 1


def _nice_ceiling(value: float) -> float:
    """The smallest of 1, 1.5, 2, 3, 4, 5, 6, 8 times a power of ten that is at least ``value`` (> 0)."""
    exponent = math.floor(math.log10(value))
    for mantissa in (1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0):
        if mantissa * 10.0 ** exponent >= value * (1.0 - 1e-12):
            return mantissa * 10.0 ** exponent
    return 10.0 ** (exponent + 1)


def _temperature_limits(current: tuple[float, float] | None, low: float, high: float) -> tuple[float, float]:
    """Limits of panel A for curves between ``low`` and ``high`` (°C): ``current`` while they fit it with
    at most :data:`_TEMP_SLACK_CELSIUS` to spare, else whole steps one step beyond the curves."""
    if current is not None and current[0] <= low and high <= current[1] \
            and current[1] - current[0] <= high - low + _TEMP_SLACK_CELSIUS:
        return current
    step = _TEMP_STEP_CELSIUS
    return step * (math.floor(low / step) - 1), step * (math.ceil(high / step) + 1)


def _bar_top(current: float | None, needed: float) -> float:
    """Top of a bar axis that must reach ``needed`` (> 0): ``current`` while it fits (see :data:`_BAR_TOP_SLACK`),
    else a round value with room to grow."""
    if current is not None and needed <= current <= _BAR_TOP_SLACK * needed:
        return current
    return _nice_ceiling(_BAR_TOP_GROWTH * needed)


def png_bytes(rgba) -> bytes:
    """A PNG (8-bit RGB, no row filter, zlib level :data:`_PNG_COMPRESS_LEVEL`) of an ``(height, width, 4)`` uint8 array.

    About three times faster than Pillow's encoder on the explorer's figure (which filters every row
    adaptively); the alpha channel is dropped (the figure is opaque).
    """
    rgba = np.asarray(rgba)
    height, width = rgba.shape[:2]
    rows = np.zeros((height, 1 + 3 * width), dtype=np.uint8)  # a leading 0 per row: filter type None
    rows[:, 1:] = rgba[:, :, :3].reshape(height, 3 * width)

    def chunk(tag: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data))

    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)  # 8 bits, truecolour, deflate, no interlace
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header)
            + chunk(b"IDAT", zlib.compress(rows.tobytes(), _PNG_COMPRESS_LEVEL)) + chunk(b"IEND", b""))


class ExplorerFigure:
    """The explorer's figure, made once: each update sets its artists' data and redraws only them.

    Panel A shows the cabin, battery, motor and ambient temperatures against time, panel B the mean TMS
    power by component and panel C the range, each for this run, S0 at these conditions (S1 and S2 only)
    and the paper's presets.  The axes, ticks, titles and legends are drawn into a background only when
    the axis limits or the bars shown change (limits on whole steps, so that most changes keep them);
    otherwise an update copies that background and draws the curves, bars and labels over it.

    Attributes
    ----------
    figure : matplotlib.figure.Figure
        The one figure of the explorer (the same object across updates).
    lines : dict of str to matplotlib.lines.Line2D
        Panel A's curves by node (``cabin``, ``battery``, ``motor``, ``ambient``).
    power_bars : dict of str to list of matplotlib.patches.Rectangle
        Panel B's stacked bars by component, one per bar slot.
    range_bars : list of matplotlib.patches.Rectangle
        Panel C's bars, one per bar slot.
    range_labels : list of matplotlib.text.Annotation
        Panel C's values over the bars.
    no_tms_line : matplotlib.lines.Line2D
        Panel C's range without thermal management of this run.
    names : list of str
        The bars shown, in order (``this run``, ``S0 here`` for S1/S2, then the presets).
    layouts : int
        How many times the background (axes, ticks, legends) has been drawn.
    """

    def __init__(self):
        fig = self.figure = Figure(figsize=(7.6, 6.4), dpi=100)
        FigureCanvasAgg(fig)
        grid = fig.add_gridspec(2, 2, height_ratios=(1.15, 1.0))
        ax_t = self._ax_t = fig.add_subplot(grid[0, :])
        self.lines = {}
        for node in ("cabin", "battery", "motor"):
            self.lines[node], = ax_t.plot([], [], color=PAPER_COLORS[node], label=node, animated=True)
        self.lines["ambient"], = ax_t.plot([], [], color="0.5", ls=":", label="ambient", animated=True)
        ax_t.set_xlabel("time [min]")
        ax_t.set_ylabel("temperature [°C]")
        # above the axes, beside the title: the curves never hide it, whatever the run
        ax_t.legend(loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=4, fontsize="small", frameon=False,
                    borderaxespad=0.1)
        ax_t.grid(alpha=0.3)
        ax_t.set_title("A  temperatures", loc="left", fontsize="medium")

        slots = list(range(_BAR_SLOTS))
        zeros = [0.0] * _BAR_SLOTS
        ax_p = self._ax_p = fig.add_subplot(grid[1, 0])
        self.power_bars = {}
        for comp in _COMPONENTS:
            bars = ax_p.bar(slots, zeros, bottom=zeros, color=PAPER_COLORS[comp], label=COMPONENT_LABELS[comp],
                            width=0.6)
            self.power_bars[comp] = list(bars)
        ax_p.set_ylabel("mean TMS power [W]")
        ax_p.legend(fontsize="x-small", loc="upper right")
        ax_p.grid(alpha=0.3, axis="y")
        ax_p.set_title("B  TMS power by component", loc="left", fontsize="medium")
        ax_p.tick_params(axis="x", labelsize="small")

        ax_r = self._ax_r = fig.add_subplot(grid[1, 1])
        self.range_bars = list(ax_r.bar(slots, zeros, color=["#4c72b0"] + ["#8c8c8c"] * (_BAR_SLOTS - 1), width=0.6))
        self.range_labels = [ax_r.annotate("", (x, 0.0), xytext=(0, 3), textcoords="offset points", ha="center",
                                           va="bottom", fontsize="small", animated=True) for x in slots]
        self.no_tms_line = ax_r.axhline(0.0, color="k", ls="--", lw=1, label="without TMS (this run)", animated=True)
        ax_r.set_ylabel("range [mi]")
        ax_r.legend(fontsize="x-small", loc="upper right")
        ax_r.grid(alpha=0.3, axis="y")
        ax_r.set_title("C  range", loc="left", fontsize="medium")
        ax_r.tick_params(axis="x", labelsize="small")
        for bar in self._bars():
            bar.set_animated(True)
        fig.subplots_adjust(left=0.09, right=0.98, top=0.95, bottom=0.07, hspace=0.32, wspace=0.3)
        self.names: list[str] = []
        self.layouts = 0
        self._layout_key: tuple | None = None
        self._background = None

    def _bars(self):
        for bars in self.power_bars.values():
            yield from bars
        yield from self.range_bars

    def _animated(self):
        yield from self.lines.values()
        for bar in self._bars():
            if bar.get_visible():
                yield bar
        yield from (label for label in self.range_labels if label.get_visible())
        yield self.no_tms_line

    def update(self, result, s0: dict, presets: dict[str, dict]) -> bytes:
        """Show ``result`` (an :class:`evtms.SimulationResult`) beside ``s0`` and ``presets`` (summaries); return the PNG."""
        ts, summary = result.columns, result.summary  # NumPy columns: no DataFrame built per update
        minutes = (ts["time_seconds"] - ts["time_seconds"][0]) / 60.0
        curves = {node: ts[f"temp_{node}_celsius"] for node in ("cabin", "battery", "motor")}
        curves["ambient"] = ts["temp_amb_celsius"]
        cases = {"this run": summary}
        if summary["scenario"]["whr"] != "S0":
            cases["S0 here"] = s0
        for season in PRESETS:
            cases[season] = presets[season]
        names = list(cases)
        power = {comp: [cases[n]["pwr_tms_avg_watts"].get(comp, 0.0) for n in names] for comp in _COMPONENTS}
        totals = [sum(power[comp][i] for comp in _COMPONENTS) for i in range(len(names))]
        ranges = [cases[n]["range_miles"] or 0.0 for n in names]
        no_tms = summary["range_no_tms_miles"] or 0.0

        last = self._layout_key or (None,) * 5
        key = (tuple(names), (0.0, float(minutes[-1]) if len(minutes) > 1 else 1.0),
               _temperature_limits(last[2], min(float(c.min()) for c in curves.values()),
                                   max(float(c.max()) for c in curves.values())),
               _bar_top(last[3], max(max(totals), 1.0) * _POWER_HEADROOM),
               _bar_top(last[4], max(max(ranges), no_tms, 1.0) * _RANGE_HEADROOM))
        if key != self._layout_key:
            self._lay_out(key)

        for node, line in self.lines.items():
            line.set_data(minutes, curves[node])
        for comp in _COMPONENTS:
            bottom = [sum(power[c][i] for c in _COMPONENTS[:_COMPONENTS.index(comp)]) for i in range(len(names))]
            for bar, height, base in zip(self.power_bars[comp], power[comp], bottom):
                bar.set_height(height)
                bar.set_y(base)
        for bar, label, value in zip(self.range_bars, self.range_labels, ranges):
            bar.set_height(value)
            label.xy = (bar.get_x() + 0.5 * bar.get_width(), value)
            label.set_text(f"{value:.0f}")
        self.no_tms_line.set_ydata([no_tms, no_tms])

        canvas = self.figure.canvas
        canvas.restore_region(self._background)
        for artist in self._animated():
            self.figure.draw_artist(artist)
        return self._png()

    def _lay_out(self, key: tuple) -> None:
        """Set the limits and bar slots of ``key`` and draw the background (everything but the data)."""
        names, time_limits, temp_limits, power_top, range_top = key
        self.names = list(names)
        self._ax_t.set_xlim(*time_limits)
        self._ax_t.set_ylim(*temp_limits)
        shown = list(range(len(names)))
        for ax, top in ((self._ax_p, power_top), (self._ax_r, range_top)):
            ax.set_xlim(-0.5, len(names) - 0.5)
            ax.set_xticks(shown, names)
            ax.set_ylim(0.0, top)
        for slot in range(_BAR_SLOTS):
            visible = slot < len(names)
            for bar in [bars[slot] for bars in self.power_bars.values()] + [self.range_bars[slot]]:
                bar.set_visible(visible)
            self.range_labels[slot].set_visible(visible)
        self.figure.canvas.draw()
        self._background = self.figure.canvas.copy_from_bbox(self.figure.bbox)
        self._layout_key = key
        self.layouts += 1

    def _png(self) -> bytes:
        return png_bytes(self.figure.canvas.buffer_rgba())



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
