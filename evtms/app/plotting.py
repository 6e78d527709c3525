"""Figure helpers: each function returns ``(fig, ax)`` or ``(fig, axes)``.

Every figure uses one style (:func:`apply_style`, applied when a figure is made, not on import:
seaborn ``whitegrid`` theme, paper context, panel letters in bold like the paper's, units in brackets).  Notebooks save the figures with :func:`save`:
a 300 dpi PNG and a vector PDF of each, both byte-for-byte reproducible.
"""
from __future__ import annotations

import os
import tempfile
import textwrap
from pathlib import Path

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import FuncFormatter, MaxNLocator

from evtms.core import paper, paths
from evtms.components.heat_pump import ENVELOPE_LIMITS
from evtms.core.parameters import ParameterError
from evtms.model.cosim import SECTIONS, CABIN_LOAD_TERMS, HEAT_PUMP_POWER_COMPONENTS, TMS_POWER_COMPONENTS
from evtms.studies import validation
from evtms.studies.range_loss import CAUSES as RANGE_LOSS_CAUSES
from evtms.studies.all_weather import FASTSIM_COLUMNS, FASTSIM_VARIANTS, SUN_LABELS

__all__ = ["save", "scratch_figures_dir", "apply_style", "panel_letter", "number", "plot_powertrain", "plot_range_bars", "PAPER_COLORS",
           "plot_morris", "plot_sobol", "plot_intervals", "plot_calibration_residuals", "short_input_name",
           "input_label",
           "plot_tespy_parity", "plot_range_loss_split", "plot_vehicle_comparison"]

PAPER_COLORS = {
    "cabin": "#1f77b4",
    "battery": "#d62728",
    "motor": "#2ca02c",
    "compressor": "#1f77b4",
    "fans": "#ff7f0e",
    "pumps": "#2ca02c",
    "ptc": "#d62728",
    "backup_heater": "#9467bd",
    "defrost": "#17becf",
}

#: Legend/axis names of the TMS components.
COMPONENT_LABELS = {"compressor": "compressor", "fans": "fans", "pumps": "pumps", "ptc": "battery PTC heater",
                    "backup_heater": "cabin backup heater", "defrost": "outdoor-coil defrost"}

#: Raster resolution of the PNG copies.
DPI = 300

#: Raster resolution of the draft PNG that ``evtms reproduce --quick`` saves instead (no PDF).
QUICK_DPI = 100

#: Metadata that would change on every run (creation date) is left out of the PDF copies.
_PDF_METADATA = {"CreationDate": None, "ModDate": None}


def apply_style() -> None:
    """The evtms figure style: seaborn whitegrid theme, TrueType fonts in vector output."""
    import seaborn as sns

    sns.set_theme(context="paper", style="whitegrid", font_scale=1.15)
    matplotlib.rcParams.update({
        "pdf.fonttype": 42,
        "svg.hashsalt": "evtms",
        "axes.titlesize": "medium",
        "axes.titleweight": "normal",
        "legend.frameon": True,
        "legend.framealpha": 0.9,
        "figure.dpi": 100,
        "savefig.dpi": DPI,
    })


def _subplots(*args, **kwargs):
    """``plt.subplots`` in the evtms style (:func:`apply_style`, applied when the first figure is made)."""
    apply_style()
    return plt.subplots(*args, **kwargs)


def panel_letter(ax, letter: str, x: float = -0.02, y: float = 1.02) -> None:
    """Bold panel letter ("A", "B", …) at the top left of ``ax``, as in the paper's figures."""
    ax.text(x, y, letter, transform=ax.transAxes, fontsize="x-large", fontweight="bold", ha="right", va="bottom")


_scratch_figures: Path | None = None


def scratch_figures_dir() -> Path:
    """Where figures go when a notebook's ``figures_dir`` is ``None``: a folder of this run only.

    Made once per process in the system's temporary directory (:func:`tempfile.mkdtemp`, readable by
    this user only), so two users or two runs never write into each other's figures; its path is
    printed when it is made.
    """
    global _scratch_figures
    if _scratch_figures is None or not _scratch_figures.is_dir():
        _scratch_figures = Path(tempfile.mkdtemp(prefix="evtms-figures-"))
        print(f"figures of this run: {_scratch_figures}")
    return _scratch_figures


def save(fig, figures_dir: str | Path | None, name: str) -> None:
    """Save ``fig`` as ``name.png`` (300 dpi) and ``name.pdf`` in :func:`evtms.core.paths.figures_dir` of ``figures_dir``.

    ``None`` (a notebook run by hand) means :func:`scratch_figures_dir`, a private folder of this run
    (``evtms reproduce`` stages its figures elsewhere). Under ``evtms reproduce --quick``
    (:data:`evtms.core.paths.QUICK_FIGURES_ENV` set) only a draft ``name.png`` at :data:`QUICK_DPI` is saved.
    Returns nothing, so a notebook cell that ends with ``save(...)`` shows no output.
    """
    if (figures_dir is None or str(figures_dir) == "") and not os.environ.get(paths.STAGING_ENV):
        figures_dir = scratch_figures_dir()
    folder = paths.figures_dir(figures_dir)
    if os.environ.get(paths.QUICK_FIGURES_ENV):
        fig.savefig(folder / f"{name}.png", dpi=QUICK_DPI, bbox_inches="tight", metadata={"Software": None})
        return
    fig.savefig(folder / f"{name}.png", dpi=DPI, bbox_inches="tight", metadata={"Software": None})
    fig.savefig(folder / f"{name}.pdf", bbox_inches="tight", metadata=_PDF_METADATA)

_SYMBOLS = {"τ_w": r"$\tau_w$", "α_sh": r"$\alpha_{sh}$"}


def _units_in_brackets(label: str) -> str:
    """``"ambient temperature (°C)"`` → ``"ambient temperature [°C]"`` (a trailing unit in parentheses)."""
    label = str(label)
    for plain, math in _SYMBOLS.items():
        label = label.replace(plain, math)
    if label.endswith(")") and "(" in label:
        head, _, unit = label[:-1].rpartition("(")
        return f"{head.rstrip()} [{unit}]"
    return label


def number(value: float, spec: str = "g") -> str:
    """``value`` formatted with ``spec`` and a typographic minus sign (for titles and labels)."""
    return format(value, spec).replace("-", "\u2212")


def _finish(fig):
    fig.tight_layout()
    return fig


def plot_powertrain(timeseries, title: str = "Tesla Model 3 SR on 2×WLTC Class 3b (FASTSim 3)"):
    """Speed, battery power, motor input/output and motor heat over the cycle (four stacked panels A–D).

    C shows the motor's electrical input (line) over its mechanical output (filled): their gap is the loss.
    D shows that loss, the motor heat of Eq. 18 that waste-heat recovery draws on, on its own axis in kW
    with its cycle mean marked (on C's ±40 kW axis it would be a flat line near zero).
    """
    t = np.asarray(timeseries["time_seconds"])
    fig, axes = _subplots(4, 1, figsize=(9, 8.6), sharex=True, gridspec_kw={"height_ratios": [1, 1, 1.2, 0.9]})
    axes[0].plot(t, np.asarray(timeseries["speed_meters_per_second"]) * 3.6, color="k", lw=0.8)
    axes[0].set_ylabel("speed [km/h]")
    axes[1].plot(t, np.asarray(timeseries["pwr_battery_traction_watts"]) / 1e3, color=PAPER_COLORS["battery"], lw=0.6)
    axes[1].axhline(0, color="0.5", lw=0.5)
    axes[1].set_ylabel("battery power [kW]")
    p_out = np.asarray(timeseries["pwr_motor_out_watts"]) / 1e3
    axes[2].fill_between(t, 0.0, p_out, color="#ff7f0e", alpha=0.45, lw=0, label="mechanical output $P_{mot,out}$")
    axes[2].plot(t, np.asarray(timeseries["pwr_motor_in_watts"]) / 1e3, lw=0.6, color="#1f4e9c",
                 label="electrical input $P_{mot,in}$")
    axes[2].axhline(0, color="0.5", lw=0.5)
    axes[2].set_ylabel("motor power [kW]")
    # legend above the axes, so that it covers none of the 30–45 kW peaks
    axes[2].legend(loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=2, fontsize="small", frameon=False,
                   borderaxespad=0.1)
    heat = np.asarray(timeseries["pwr_motor_heat_watts"]) / 1e3
    axes[3].fill_between(t, 0.0, heat, color=PAPER_COLORS["motor"], alpha=0.35, lw=0)
    axes[3].plot(t, heat, lw=0.6, color=PAPER_COLORS["motor"])
    mean = float(np.mean(heat)) if len(heat) else 0.0
    axes[3].axhline(mean, color="k", lw=0.9, ls="--")
    axes[3].text(0.995, 0.96, f"mean {number(mean * 1e3, '.0f')} W", transform=axes[3].transAxes, ha="right",
                 va="top", fontsize="small", bbox={"boxstyle": "round", "fc": "white", "ec": "0.7"})
    axes[3].set_ylim(bottom=0.0)
    axes[3].set_ylabel("motor heat\n$Q_{mot}$ (Eq. 18) [kW]")
    axes[3].set_xlabel("time [s]")
    axes[0].set_title(title)
    for ax, letter in zip(axes, "ABCD"):
        panel_letter(ax, letter)
        ax.set_xlim(t[0], t[-1])
    return _finish(fig), axes


def plot_range_bars(values: dict[str, float], reference: dict[str, float] | None = None,
                    ylabel: str = "driving range [mi]", title: str = "", letter: str = ""):
    """Bar chart of ranges (evtms) with optional paper values as hatched bars next to them."""
    labels = list(values)
    x = np.arange(len(labels))
    fig, ax = _subplots(figsize=(2.0 + 1.5 * len(labels), 4))
    w = 0.38 if reference else 0.6
    bars = ax.bar(x - (w / 2 if reference else 0), [values[k] for k in labels], w, label="evtms", color="#4c72b0")
    for b in bars:
        ax.annotate(f"{b.get_height():.1f}", (b.get_x() + b.get_width() / 2, b.get_height()),
                    ha="center", va="bottom")
    top = max(values.values())
    if reference:
        ref = [reference.get(k, np.nan) for k in labels]
        rb = ax.bar(x + w / 2, ref, w, label="paper", color="white", edgecolor="#dd8452", hatch="//")
        for b, v in zip(rb, ref):
            if np.isfinite(v):
                ax.annotate(f"{v:.1f}", (b.get_x() + b.get_width() / 2, v), ha="center", va="bottom")
        top = max(top, np.nanmax(ref))
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=2)
    ax.set_ylim(0, 1.12 * top)
    ax.set_xticks(x, labels)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    if letter:
        panel_letter(ax, letter)
    return _finish(fig), ax


def plot_temperatures(timeseries, title: str = "", ax=None, letter: str = "",
                      setpoint_cabin_celsius: float = 25.0, limit_motor_celsius: float = 75.0):
    """Cabin, battery and motor temperatures over time with the set-point lines (paper Fig. 3)."""
    if ax is None:
        fig, ax = _subplots(figsize=(8, 4.2))
    else:
        fig = ax.figure
    t = np.asarray(timeseries["time_seconds"])
    ax.plot(t, timeseries["temp_cabin_celsius"], color=PAPER_COLORS["cabin"], label="cabin air")
    ax.plot(t, timeseries["temp_battery_celsius"], color=PAPER_COLORS["battery"], label="battery")
    ax.plot(t, timeseries["temp_motor_celsius"], color=PAPER_COLORS["motor"], label="motor")
    if "temp_amb_celsius" in timeseries:
        ax.plot(t, timeseries["temp_amb_celsius"], color="0.4", ls="--", lw=0.8, label="ambient")
    ax.axhline(setpoint_cabin_celsius, color=PAPER_COLORS["cabin"], ls=":", lw=1.0,
               label=f"cabin set point {setpoint_cabin_celsius:g} °C")
    ax.axhline(limit_motor_celsius, color=PAPER_COLORS["motor"], ls=":", lw=1.0,
               label=f"motor set point {limit_motor_celsius:g} °C")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("temperature [°C]")
    ax.set_xlim(t[0], t[-1])
    ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5))
    if title:
        ax.set_title(title)
    if letter:
        panel_letter(ax, letter)
    return _finish(fig), ax


CABIN_LOAD_LABELS = {"shell": "cabin shell", "interior_mass": "interior mass", "occupants": "occupants",
                     "ventilation": "ventilation", "electronics": "electronics", "fresh_air": "anti-fog fresh air"}

#: Terms that are zero in dry air (the paper's): left out of a figure where they are zero throughout.
_HUMID_ONLY_TERMS = ("fresh_air", "defrost")


def _terms_shown(terms, *values_by_term: dict) -> list:
    """``terms`` without the humid-air-only ones that are exactly zero in every given mapping."""
    return [k for k in terms if k not in _HUMID_ONLY_TERMS
            or any(np.any(np.asarray(v.get(k, 0.0), dtype=float) != 0.0) for v in values_by_term)]


def cabin_load_shares(loads: dict, sign: float = 1.0) -> dict:
    """Each Eq. (11) term as a percentage of the net cabin load (the terms sum to 100 %).

    ``sign`` = −1 for winter (heating load); terms that offset the load come out negative.
    """
    total = sign * loads["total"]
    return {k: 100.0 * sign * loads[k] / total for k in CABIN_LOAD_TERMS}


def plot_cabin_loads(loads_summer: dict, loads_winter: dict):
    """Cabin thermal load terms (A, C) and their shares of the net load (B, D) (paper Fig. 4).

    ``loads_*`` are the ``load_cabin_avg_watts`` summary dicts (positive = heating the cabin air).
    Summer terms are shown as cooling load (heat into the air), winter terms as heating load (heat
    the HVAC must supply, i.e. with the signs reversed, as in the paper).  The share panels give
    each term as a percentage of the net load, so terms that offset it (e.g. occupants in winter)
    are negative and the bars sum to 100 %.
    """
    fig, axes = _subplots(2, 2, figsize=(11, 7.5), gridspec_kw={"width_ratios": [1.15, 1]})
    terms = _terms_shown(CABIN_LOAD_TERMS, loads_summer, loads_winter)
    colors = dict(zip(terms, sns_palette(len(terms))))
    names = [CABIN_LOAD_LABELS[k] for k in terms]
    for row, (name, loads, sign, kind) in enumerate((("summer", loads_summer, 1.0, "cooling"),
                                                      ("winter", loads_winter, -1.0, "heating"))):
        vals = np.array([sign * loads[k] for k in terms])
        ax = axes[row, 0]
        bars = ax.bar(names, vals, color=[colors[k] for k in terms])
        span = vals.max() - min(vals.min(), 0.0)
        for b, v in zip(bars, vals):
            ax.annotate(f"{number(v, '.0f')} W", (b.get_x() + b.get_width() / 2, v), ha="center",
                        va="bottom" if v >= 0 else "top", xytext=(0, 2 if v >= 0 else -2), textcoords="offset points")
        ax.set_ylim(min(vals.min(), 0.0) - 0.12 * span, vals.max() + 0.12 * span)
        ax.axhline(0, color="0.3", lw=0.6)
        ax.set_ylabel(f"mean {kind} load [W]")
        ax.set_title(f"{name}: {kind} load by term (net {sign * loads['total']:.0f} W)")
        ax.tick_params(axis="x", rotation=20)
        panel_letter(ax, "AC"[row])
        ax = axes[row, 1]
        shares = cabin_load_shares(loads, sign)
        y = np.arange(len(terms))[::-1]
        sv = np.array([shares[k] for k in terms])
        ax.barh(y, sv, color=[colors[k] for k in terms], height=0.6)
        for yi, v in zip(y, sv):
            ax.annotate(f"{number(v, '.1f')} %", (v, yi), va="center", ha="left" if v >= 0 else "right",
                        xytext=(3 if v >= 0 else -3, 0), textcoords="offset points")
        ax.set_yticks(y, names)
        ax.axvline(0, color="0.3", lw=0.6)
        lo, hi = min(sv.min(), 0.0), max(sv.max(), 0.0)
        ax.set_xlim(lo - 0.25 * (hi - lo) if lo < 0 else 0.0, hi + 0.22 * (hi - lo))
        ax.set_xlabel(f"share of the net {kind} load [%]")
        ax.set_title(f"{name}: shares (sum 100 %)")
        panel_letter(ax, "BD"[row])
    return _finish(fig), axes


def sns_palette(n: int):
    """Seaborn's muted palette."""
    import seaborn as sns

    return sns.color_palette("muted", n)


def _stacked_bars(ax, x, values_by_component: dict, width: float, label_prefix: str = "",
                  skip_empty: bool = False, alpha: float = 1.0, name_thin: bool = False) -> np.ndarray:
    """Stack one bar series per component at positions ``x``; return the totals.

    ``skip_empty`` leaves out of the legend (and the plot) components below 1 % of the largest bar;
    ``name_thin`` writes the largest value of a component too thin to see (below 4 % of the largest
    bar) into its legend entry.
    """
    bottom = np.zeros(len(x))
    largest = max(float(np.max(np.sum([np.asarray(v, dtype=float) for v in values_by_component.values()], axis=0))),
                  1.0)
    for comp, vals in values_by_component.items():
        vals = np.asarray(vals, dtype=float)
        if comp in _HUMID_ONLY_TERMS and not np.any(vals != 0.0):
            continue
        if not skip_empty or np.any(vals > 0.01 * largest):
            label = f"{label_prefix}{COMPONENT_LABELS[comp]}"
            if name_thin and np.max(vals) < 0.04 * largest:
                label += f" (≤ {number(np.max(vals), '.0f')} W)"
            ax.bar(x, vals, width, bottom=bottom, label=label, color=PAPER_COLORS[comp], alpha=alpha)
        bottom += vals
    return bottom


def plot_tms_power(power_by_case: dict[str, dict], ax=None, title: str = "Mean TMS power by component",
                   letter: str = "A"):
    """Stacked bars of the mean TMS power by component (paper Fig. 5A).

    ``power_by_case`` maps a case label to its ``pwr_tms_avg_watts`` summary dict.
    """
    if ax is None:
        fig, ax = _subplots(figsize=(6.4, 4.5))
    else:
        fig = ax.figure
    labels = list(power_by_case)
    x = np.arange(len(labels))
    bottom = _stacked_bars(ax, x, {c: [power_by_case[k].get(c, 0.0) for k in labels] for c in TMS_POWER_COMPONENTS}, 0.55,
                           skip_empty=True)
    for i, total in enumerate(bottom):
        ax.annotate(f"{total:.0f} W", (i, total), ha="center", va="bottom")
    ax.set_xticks(x, labels)
    ax.set_xlim(-0.6, len(labels) - 0.4)
    ax.set_ylim(0, 1.15 * bottom.max())
    ax.set_ylabel("mean power over the cycle [W]")
    ax.set_title(title)
    ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5))
    if letter:
        panel_letter(ax, letter)
    return _finish(fig), ax


def plot_parked_validation(df, paper_start_celsius: float = 25.5, paper_end_celsius: float = 50.0):
    """Parked car in the sun: cabin air, shell and interior temperatures (A) and irradiance (B) (Fig. 2B analogue).

    ``df`` is the output of :func:`evtms.model.parked.simulate_parked_car`. The
    paper's reported start (25.5 °C) and end (~50 °C) cabin-air values are
    marked; the measured series is not available.
    """
    hours = (np.asarray(df["time_seconds"]) / 3600.0)
    fig, (ax, ax2) = _subplots(2, 1, figsize=(8, 6.5), sharex=True, gridspec_kw={"height_ratios": [3, 1.3]})
    ax.plot(hours, df["temp_cabin_celsius"], color=PAPER_COLORS["cabin"], label="cabin air (evtms)")
    ax.plot(hours, df["temp_shell_celsius"], color="0.35", label="shell (evtms)")
    ax.plot(hours, df["temp_interior_celsius"], color="#8c564b", label="interior mass (evtms)")
    ax.plot(hours, df["temp_amb_celsius"], color="0.5", ls="--", lw=0.9, label="ambient (stated profile)")
    ax.scatter([hours[0], hours[-1]], [paper_start_celsius, paper_end_celsius], marker="D", s=60, color="#d62728",
               zorder=5, clip_on=False, label="paper: reported start / end of cabin air")
    ax.set_ylabel("temperature [°C]")
    ax.legend(loc="upper left")
    ax.set_title("Parked car in the sun, 9:45–13:15 (clear-sky boundary, TMS off)")
    ax2.plot(hours, df["solar_direct_watts_per_square_meter"], label="direct (beam, horizontal)")
    ax2.plot(hours, df["solar_diffuse_watts_per_square_meter"], label="diffuse (horizontal)")
    ax2.set_ylabel("irradiance [W/m²]")
    ax2.set_xlabel("time after 9:45 local time [h]")
    ax2.set_xlim(hours[0], hours[-1])
    ax2.legend(loc="center right")
    panel_letter(ax, "A")
    panel_letter(ax2, "B")
    return _finish(fig), (ax, ax2)


#: Columns of an :func:`evtms.studies.sensitivity.sweep` frame read by the sensitivity plots (one place to rename).
SWEEP_COLUMNS = {
    "range": "range_miles",
    "load_total": "load_cabin_avg_watts.total",
    "load_shell": "load_cabin_avg_watts.shell",
    **{f"pwr_{c}": f"pwr_tms_avg_watts.{c}" for c in TMS_POWER_COMPONENTS + ("total",)},
}


def plot_sensitivity(df, parameter: str | None = None, title: str = "", label: str | None = None,
                     axes=None, panels: str | None = None):
    """One single-factor sweep as two panels, like a row of the paper's Fig. 6.

    Left: mean TMS power by component (stacked bars) with the total and the
    shell cabin thermal load (lines; summer as cooling load, winter as heating
    load). Right: driving range, with the change from the first to the last value.

    Parameters
    ----------
    df : pandas.DataFrame
        Output of :func:`evtms.studies.sensitivity.sweep` (one row per value).
    parameter : str, optional
        Swept column (default ``df.attrs["parameter"]`` or the first column).
    title : str
        Prefix of both panel titles.
    label : str, optional
        x-axis label (default ``df.attrs["label"]`` or ``parameter``).
    axes : pair of matplotlib Axes, optional
        Draw into these instead of a new figure.
    panels : str, optional
        Panel letters such as ``"A & B"`` (default ``df.attrs["panels"]``).

    Returns
    -------
    fig, axes
    """
    col = SWEEP_COLUMNS
    parameter = parameter or df.attrs.get("parameter", df.columns[0])
    label = _units_in_brackets(label or df.attrs.get("label", parameter))
    panels = panels if panels is not None else df.attrs.get("panels", "")
    if axes is None:
        fig, axes = _subplots(1, 2, figsize=(11, 3.8))
    fig = axes[0].figure
    d = df.sort_values(parameter)
    x = d[parameter].to_numpy(float)
    width = 0.6 * (np.min(np.diff(x)) if x.size > 1 else 1.0)
    ax = axes[0]
    _stacked_bars(ax, x, {c: d[col[f"pwr_{c}"]].to_numpy(float) for c in TMS_POWER_COMPONENTS}, width,
                  label_prefix="TMS: ", skip_empty=True, alpha=0.85, name_thin=True)
    load_total = d[col["load_total"]].to_numpy(float)
    sign = 1.0 if load_total.mean() >= 0 else -1.0
    kind = "cooling" if sign > 0 else "heating"
    ax.plot(x, sign * load_total, "k-o", ms=4, label=f"cabin {kind} load, total")
    ax.plot(x, sign * d[col["load_shell"]].to_numpy(float), "k--s", ms=3, lw=1, label=f"cabin {kind} load, shell")
    ax.set_xlabel(label)
    ax.set_ylabel("mean power, load [W]")
    ax.legend(loc="upper left", ncol=2, fontsize="small")
    letters = [p.strip() for p in panels.split("&")] if panels else ["", ""]
    letters += [""] * (2 - len(letters))
    ax.set_title(f"{title + ': ' if title else ''}TMS power and cabin load")
    if letters[0]:
        panel_letter(ax, letters[0])
    ax = axes[1]
    r = d[col["range"]].to_numpy(float)
    ax.plot(x, r, "-o", color="#4c72b0", ms=5, label="range with TMS")
    delta = r[-1] - r[0]
    # the change written in the corner the curve leaves free: top right when it falls, bottom right when it rises
    ax.text(0.97, 0.93 if delta <= 0 else 0.07, f"{number(x[0])} → {number(x[-1])}: {number(delta, '+.1f')} mi "
                        f"({number(100 * delta / r[0], '+.1f')} %)",
            transform=ax.transAxes, ha="right", va="top" if delta <= 0 else "bottom",
            bbox=dict(boxstyle="round,pad=0.3", fc="white", ec="0.7"))
    ax.set_xlabel(label)
    ax.set_ylabel("driving range [mi]")
    ax.set_title(f"{title + ': ' if title else ''}driving range")
    if letters[1]:
        panel_letter(ax, letters[1])
    # one tick format on both panels: the same locator, shortest decimals, typographic minus
    for a in axes:
        a.xaxis.set_major_locator(MaxNLocator(nbins=6, steps=[1, 2, 2.5, 5, 10],
                                              integer=bool(np.allclose(x, np.round(x)))))
        a.xaxis.set_major_formatter(FuncFormatter(lambda v, _: number(round(v, 6) + 0.0, "g")))
        a.set_xlim(x[0] - 0.7 * width, x[-1] + 0.7 * width)
    return _finish(fig), axes


def plot_sensitivity_grid(results: dict, season: str | None = None, title: str = ""):
    """Several sweeps, one row each (panel pairs of the paper's Fig. 6).

    All range panels share one y-scale, so effects of different size on the range look different in
    size; each power panel has its own scale (a shared one would leave the small sweeps' bars unreadable).

    Parameters
    ----------
    results : dict of str to pandas.DataFrame
        Output of :func:`evtms.studies.sensitivity.run_paper_sweeps`.
    season : {"summer", "winter"}, optional
        Only the sweeps whose ``attrs["season"]`` matches (default: all).
    title : str
        Figure title.

    Returns
    -------
    fig, axes
        ``axes`` has shape (number of sweeps, 2).
    """
    keys = [k for k, df in results.items() if season is None or df.attrs.get("season") == season]
    if not keys:
        raise ValueError(f"no sweeps for season {season!r}")
    fig, axes = _subplots(len(keys), 2, figsize=(11, 3.5 * len(keys)), squeeze=False)
    col = SWEEP_COLUMNS
    for row, key in enumerate(keys):
        df = results[key]
        plot_sensitivity(df, axes=axes[row], title=df.attrs.get("season", ""))
        top = max(df[col["pwr_total"]].max(), abs(df[col["load_total"]]).max())
        axes[row, 0].set_ylim(0, 1.45 * top)
    frames = [results[k] for k in keys]
    for ax in axes[:, 1]:
        ax.sharey(axes[0, 1])
    lo = min(f[col["range"]].min() for f in frames)
    hi = max(f[col["range"]].max() for f in frames)
    pad = 0.08 * (hi - lo)
    axes[0, 1].set_ylim(lo - pad, hi + 2.5 * pad)
    for ax in axes[:, 1]:
        ax.yaxis.set_tick_params(labelleft=True)
    for ax in axes[:, 0]:
        ax.yaxis.set_tick_params(labelleft=True)
    if title:
        fig.suptitle(title, fontsize="large")
    return _finish(fig), axes


# Waste-heat recovery (paper Fig. 7) ---------------------------------------------


def plot_whr_energy(power_by_case: dict[str, dict], reference_watts: dict[str, float] | None = None,
                    ax=None, title: str = "Heat-pump power without battery PTC"):
    """Stacked heat-pump power by component for S0 and the optimal S1/S2, with savings (paper Fig. 7A).

    ``power_by_case`` maps a label (first = baseline) to its ``pwr_tms_avg_watts``
    summary dict; the PTC is left out as in the paper. ``reference_watts``
    (label → W) draws the paper's totals as markers.
    """
    if ax is None:
        fig, ax = _subplots(figsize=(7.4, 4.6))
    else:
        fig = ax.figure
    labels = list(power_by_case)
    x = np.arange(len(labels))
    bottom = _stacked_bars(ax, x, {c: [power_by_case[k].get(c, 0.0) for k in labels] for c in HEAT_PUMP_POWER_COMPONENTS},
                           0.55)
    for i, total in enumerate(bottom):
        text = f"{total:.0f} W"
        if i > 0:
            text += f"\n{number(-100.0 * (1.0 - total / bottom[0]), '+.1f')} %"
        ax.annotate(text, (i, total), ha="center", va="bottom")
    top = bottom.max()
    if reference_watts:
        ref = [reference_watts.get(k, np.nan) for k in labels]
        ax.scatter(x + 0.36, ref, marker="D", color="k", zorder=5, label="paper total")
        top = max(top, np.nanmax(ref))
    ax.set_xticks(x, labels)
    ax.set_xlim(-0.6, len(labels) - 0.3)
    ax.set_ylim(0, 1.22 * top)
    ax.set_ylabel("mean power over the cycle [W]")
    ax.set_title(title)
    ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5))
    panel_letter(ax, "A")
    return _finish(fig), ax


def plot_whr_range(range_by_case: dict[str, float], reference_gain_percent: dict[str, float] | None = None,
                   ax=None, title: str = "Driving range with WHR"):
    """Range for S0 and the optimal S1/S2 on a zero-based axis, gains versus the first case (paper Fig. 7B)."""
    if ax is None:
        fig, ax = _subplots(figsize=(6.0, 4.4))
    else:
        fig = ax.figure
    labels = list(range_by_case)
    vals = np.array([range_by_case[k] for k in labels])
    bars = ax.bar(labels, vals, color=["0.6"] + ["#4c72b0"] * (len(labels) - 1), width=0.55)
    for i, (b, v) in enumerate(zip(bars, vals)):
        text = f"{v:.1f} mi"
        if i > 0:
            text += f"\n{v - vals[0]:+.1f} mi ({100.0 * (v / vals[0] - 1.0):+.1f} %)"
            if reference_gain_percent and labels[i] in reference_gain_percent:
                text += f"\npaper {reference_gain_percent[labels[i]]:+.1f} %"
        ax.annotate(text, (b.get_x() + b.get_width() / 2, v), ha="center", va="bottom")
    ax.set_ylim(0, 1.3 * vals.max())
    ax.set_ylabel("driving range [mi]")
    ax.set_title(title)
    panel_letter(ax, "B")
    return _finish(fig), ax


def plot_s2_sweep(sweep, best_q_watts: float | None = None, reference_q_watts: float | None = None,
                  ax=None, title: str = "S2: heat-pump power versus recovery heat",
                  bounds_watts: tuple[float, float] | None = None):
    """Mean heat-pump power versus Q_whr with the GA optimum and the paper's optimum (paper Fig. 7C).

    ``sweep`` is the DataFrame of :func:`evtms.studies.optimize.s2_sweep`.
    """
    if ax is None:
        fig, ax = _subplots(figsize=(6.6, 4.2))
    else:
        fig = ax.figure
    q = np.asarray(sweep["q_whr_watts"])
    p = np.asarray(sweep["pwr_heat_pump_avg_watts"])
    ax.plot(q, p, "o-", color=PAPER_COLORS["compressor"], ms=4, label="S2 (evtms)")
    if "pwr_heat_pump_s0_watts" in sweep.attrs:
        ax.axhline(sweep.attrs["pwr_heat_pump_s0_watts"], color="0.4", ls="--", lw=0.9, label="S0 (no recovery)")
    if best_q_watts is not None:
        at_bound = bounds_watts is not None and np.isclose(best_q_watts, bounds_watts[1])
        ax.axvline(best_q_watts, color="#d62728", lw=1.0,
                   label=f"GA optimum {best_q_watts:.0f} W" + (" (upper bound)" if at_bound else ""))
        ax.scatter([best_q_watts], [np.interp(best_q_watts, q, p)], marker="*", s=160, color="#d62728", zorder=5,
                   clip_on=False)
    if reference_q_watts is not None:
        ax.axvline(reference_q_watts, color="k", ls=":", lw=1.0, label=f"paper optimum {reference_q_watts:g} W")
    ax.set_xlabel("recovery heat $Q_{whr}$ [W]")
    ax.set_ylabel("mean heat-pump power [W]")
    ax.set_title(title)
    ax.legend(loc="upper right")
    panel_letter(ax, "C")
    return _finish(fig), ax


def _pad_limits(ax, lo: float, hi: float, frac: float = 0.08) -> None:
    span = hi - lo
    ax.set_ylim(lo - frac * span, hi + frac * span)


#: Style of a search bound in the WHR figures: a wide light-grey line under the series, unlike any series.
_BOUND_STYLE = {"color": "0.45", "lw": 2.4, "alpha": 0.35, "zorder": 1, "solid_capstyle": "butt"}


def plot_best_parameters(best, title: str = "Best WHR parameters versus ambient", note: str = ""):
    """Optimal T_on/T_off (S1), Q_whr (S2) and the heat-pump power they save versus ambient (paper Fig. 7D).

    ``best`` is the DataFrame of :func:`evtms.studies.optimize.optimize_over_ambients`; the parameter bounds
    are drawn as wide light-grey lines and the axes extend beyond them, so optima on a bound stay visible.
    D3 shows the heat-pump power saved against S0 (on the power itself S2 and S0 would coincide), the
    S2 points with their values.  Ticks are at the ambients of the campaign.
    ``note`` is printed under the panels (e.g. the GA budget).
    """
    fig, axes = _subplots(1, 3, figsize=(13, 4.3))
    s1 = best[best["strategy"] == "S1"].sort_values("temp_amb_celsius")
    s2 = best[best["strategy"] == "S2"].sort_values("temp_amb_celsius")
    ax = axes[0]
    amb = s1["temp_amb_celsius"].to_numpy(float)
    if len(amb):
        ax.plot(amb, amb, **_BOUND_STYLE, label="bounds: $T_{off} \\geq T_{amb}$, "
                f"$T_{{on}} \\leq$ {number(paper.value('temp_whr_max_celsius'))} °C")
    ax.plot(s1["temp_amb_celsius"], s1["temp_whr_on_celsius"], "o-", color="#d62728", label="$T_{on}$", clip_on=False)
    ax.plot(s1["temp_amb_celsius"], s1["temp_whr_off_celsius"], "s-", color="#1f77b4", label="$T_{off}$",
            clip_on=False)
    if len(amb):
        lo = min(amb.min(), s1["temp_whr_off_celsius"].min())
        t_max = paper.value("temp_whr_max_celsius")
        hi = max(t_max, s1["temp_whr_on_celsius"].max())
        ax.axhline(t_max, **_BOUND_STYLE)
        _pad_limits(ax, lo, hi)
        ax.set_ylim(top=hi + 0.45 * (hi - lo))
    ax.set_ylabel("S1 threshold [°C]")
    ax.set_title("S1 thresholds")
    ax.legend(loc="upper center", ncol=2, fontsize="small")
    ax = axes[1]
    ax.plot(s2["temp_amb_celsius"], s2["q_whr_watts"], "o-", color=PAPER_COLORS["motor"], label="$Q_{whr}$",
            clip_on=False)
    if "q_whr_bounds_watts" in best.attrs:
        qlo, qhi = best.attrs["q_whr_bounds_watts"]
        for b in (qlo, qhi):
            ax.axhline(b, **_BOUND_STYLE)
        ax.plot([], [], **_BOUND_STYLE, label=f"bounds {number(qlo, 'g')}–{number(qhi, 'g')} W")
        _pad_limits(ax, qlo, qhi)
        if len(s2) and (s2["q_whr_watts"] >= qhi - 0.02 * (qhi - qlo)).all():
            ax.text(0.5, 0.5, "every optimum at the upper bound:\nthe heat-pump power falls with $Q_{whr}$\n"
                    "all the way to it (Fig. 7C)", transform=ax.transAxes, ha="center", va="center",
                    fontsize="small", color="0.25")
    ax.set_ylabel("S2 recovery heat $Q_{whr}$ [W]")
    ax.set_title("S2 recovery heat")
    ax.legend(loc="lower right", fontsize="small")
    ax = axes[2]
    ax.axhline(0.0, color="k", lw=0.9, ls="--", label="S0 (no recovery)")
    for name, df, color in (("S1", s1, "#d62728"), ("S2", s2, PAPER_COLORS["motor"])):
        saved = df["pwr_heat_pump_s0_watts"] - df["pwr_heat_pump_best_watts"]
        ax.plot(df["temp_amb_celsius"], saved, "o-", color=color, label=f"{name} optimum", clip_on=False)
        if name == "S2":
            for t, v in zip(df["temp_amb_celsius"], saved):
                ax.annotate(f"{number(v, '.0f')} W", (t, v), textcoords="offset points", xytext=(0, 6),
                            ha="center", fontsize="x-small", color=color)
    ax.set_ylabel("heat-pump power saved\nagainst S0 [W]")
    ax.set_title("Heat-pump power saved")
    ax.legend(loc="upper right", fontsize="small")
    ambients = np.sort(best["temp_amb_celsius"].unique())
    for ax, letter in zip(axes, ("D1", "D2", "D3")):
        ax.set_xlabel("ambient temperature [°C]")
        if len(ambients):
            ax.set_xticks(ambients, [number(t, "g") for t in ambients])
        panel_letter(ax, letter)
    fig.suptitle(title)
    fig.tight_layout()
    if note:
        fig.text(0.5, -0.01, note, ha="center", va="top", fontsize="small", wrap=True)
    return fig, axes


def plot_ga_convergence(generations_by_case: dict, title: str = "GA convergence"):
    """Minimum and mean penalised objective per generation, one panel per case.

    ``generations_by_case`` maps a label to ``WHRResult.generations``.
    """
    n = len(generations_by_case)
    fig, axes = _subplots(1, n, figsize=(4.8 * n, 3.8), squeeze=False)
    axes = axes[0]
    for i, (ax, (label, gen)) in enumerate(zip(axes, generations_by_case.items())):
        best = np.asarray(gen["penalised_objective_min_watts"])
        mean = np.asarray(gen["penalised_objective_mean_watts"])
        ax.plot(gen.index, best, color=f"C{i}", lw=1.8, label="best")
        ax.plot(gen.index, mean, color=f"C{i}", ls="--", lw=1.0, label="population mean")
        top = mean[1:].max() if len(mean) > 1 else mean.max()  # generation 0 holds the penalised outliers
        span = max(top - best.min(), 1.0)
        ax.set_ylim(best.min() - 0.05 * span, top + 0.05 * span)
        ax.set_xlabel("generation")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_title(label)
        ax.legend(loc="upper right")
        panel_letter(ax, "AB"[i] if n <= 2 else chr(65 + i))
    axes[0].set_ylabel("penalised mean heat-pump power $\\hat J$ [W]")
    fig.suptitle(title)
    return _finish(fig), axes


# All-weather assessment (notebook 06) ------------------------------------------------------------
#: Line styles of the all-weather figures: colour = model / battery policy, line style = sun case.
ALL_WEATHER_STYLES = {
    ("evtms", "paper"): dict(color="#4c72b0", marker="o"),
    ("evtms", "cold-only"): dict(color="#dd8452", marker="o"),
    ("FASTSim", "as shipped"): dict(color="k", marker="s"),
    ("FASTSim", "evtms set point"): dict(color="0.55", marker="D"),
}
_SUN_LINESTYLES = {"none": "-", "paper": "--"}
_PAPER_MARK = dict(color="#c44e52", zorder=8, clip_on=False)


def _aw_sorted(df, **where):
    mask = np.ones(len(df), dtype=bool)
    for col, val in where.items():
        mask &= (df[col] == val).to_numpy()
    return df[mask].sort_values("temp_amb_celsius")


def _aw_line(ax, df, column, scale, label, style, linestyle, **kw):
    x = df["temp_amb_celsius"].to_numpy(float)
    y = df[column].to_numpy(float) * scale
    ok = np.isfinite(y)
    if not ok.any():
        return None
    (line,) = ax.plot(x[ok], y[ok], ls=linestyle, ms=4, lw=1.4, label=label, clip_on=False,
                      markerfacecolor=style["color"] if linestyle == "-" else "white", **style, **kw)
    return line


def _aw_axes(ax, ambients):
    lo, hi = float(np.min(ambients)), float(np.max(ambients))
    pad = 0.03 * (hi - lo)
    ax.set_xlim(lo - pad, hi + pad)
    ax.set_xlabel("ambient temperature [°C]")
    ax.xaxis.set_major_locator(MaxNLocator(nbins=9, steps=[1, 2, 5, 10]))


def _heat_pump_limit(ax, limit_celsius, x_min):
    """Shade the ambients below the air-source heat pump's limit (a legend entry)."""
    if limit_celsius is None or x_min >= limit_celsius:
        return
    ax.axvspan(x_min - 10.0, limit_celsius, color="0.85", alpha=0.5, lw=0, zorder=0,
               label=f"evtms: no air-source heating (below {number(limit_celsius, '.1f')} °C)")


def _aw_series(ax, evtms, fastsim, column, scale, sun_cases=("none", "paper"), policies=("paper", "cold-only"),
               fastsim_column=None, variants=None):
    variants = tuple(FASTSIM_VARIANTS) if variants is None else variants

    for pol in policies:
        for sun in sun_cases:
            _aw_line(ax, _aw_sorted(evtms, battery_policy=pol, sun=sun), column, scale,
                     f"evtms, {pol} battery policy, {SUN_LABELS[sun]}", ALL_WEATHER_STYLES[("evtms", pol)],
                     _SUN_LINESTYLES[sun])
    if fastsim is not None:
        for variant in variants:
            for sun in sun_cases:
                d = _aw_sorted(fastsim, variant=variant, sun=sun)
                d = d[d["status"] == "ok"]
                _aw_line(ax, d, fastsim_column or column, scale, f"FASTSim 3 thermal, {variant}, {SUN_LABELS[sun]}",
                         ALL_WEATHER_STYLES[("FASTSim", variant)], _SUN_LINESTYLES[sun])


def plot_all_weather(evtms, fastsim=None, reference=None, heat_pump_limit_celsius: float | None = None,
                     title: str = "Thermal management across the year: 2×WLTC Class 3b, cold soak"):
    """Mean TMS power (A) and range reduction (B) versus ambient, evtms and FASTSim 3, with the paper's points.

    Parameters
    ----------
    evtms : pandas.DataFrame
        :attr:`evtms.studies.all_weather.AllWeather.evtms`: colour = battery
        policy, solid = no sun, dashed = the paper's sun.
    fastsim : pandas.DataFrame, optional
        :attr:`evtms.studies.all_weather.AllWeather.fastsim`; rows with status
        ``"missing"`` are not drawn.
    reference : pandas.DataFrame, optional
        :attr:`evtms.studies.all_weather.AllWeather.reference`: evtms at the paper's
        summer and winter presets, drawn as open diamonds.
    heat_pump_limit_celsius : float, optional
        Ambient below which the air-source heat pump is off (shaded).
    title : str
        Figure title.

    Notes
    -----
    The paper's operating points (from :mod:`evtms.core.paper`) are marked in
    red: in B the stated reductions (12.25 %, 25.43 %) with the abstract's
    bands (12–16 %, 25–31 %) as bars; in A the summer bound (> 1200 W) and
    the winter total implied by the heat pump's 772.9 W and the PTC's
    share of more than 65 %, both as lower bounds (▲).
    """
    from matplotlib.legend_handler import HandlerTuple
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    fig, axes = _subplots(1, 2, figsize=(12.5, 5.0))
    amb = evtms["temp_amb_celsius"].to_numpy(float)
    t_s, t_w = paper.value("temp_amb_summer_celsius"), paper.value("temp_amb_winter_celsius")
    # the paper's points and evtms at the paper's presets sit at the same ambients: dodge them apart
    dodge = 0.012 * (max(float(amb.max()), t_s) - min(float(amb.min()), t_w)) if len(amb) else 1.0
    for ax, column, scale, ylabel, letter in (
            (axes[0], "pwr_tms_avg_watts.total", 1e-3, "mean TMS power [kW]", "A"),
            (axes[1], "range_reduction_percent", 1.0, "range reduction by the TMS [%]", "B")):
        _heat_pump_limit(ax, heat_pump_limit_celsius, float(amb.min()))
        for t in (t_s, t_w):
            ax.axvline(t, color=_PAPER_MARK["color"], ls=":", lw=0.9, zorder=1)
        _aw_series(ax, evtms, fastsim, column, scale)
        if reference is not None:
            for pol in ("paper", "cold-only"):
                r = reference[reference["battery_policy"] == pol]
                ax.scatter(r["temp_amb_celsius"] - dodge, r[column] * scale, marker="D", s=46, facecolor="white",
                           edgecolor=ALL_WEATHER_STYLES[("evtms", pol)]["color"], lw=1.6, zorder=7)
        _aw_axes(ax, np.r_[amb, t_s, t_w])  # the paper's points are always inside
        ax.set_ylabel(ylabel)
        ax.set_ylim(bottom=0.0)
        panel_letter(ax, letter)
    # A: the paper's power statements are lower bounds
    hp, ptc = paper.value("pwr_heat_pump_s0_watts"), paper.value("ptc_share_winter_min")
    winter_implied = hp / (1.0 - ptc)
    axes[0].scatter([t_s + dodge], [paper.value("pwr_tms_summer_min_watts") * 1e-3], marker="^", s=70, **_PAPER_MARK)
    axes[0].scatter([t_w + dodge], [winter_implied * 1e-3], marker="^", s=70, facecolor="white",
                    edgecolor=_PAPER_MARK["color"], lw=1.6, zorder=9, clip_on=False)
    axes[0].set_title("Mean TMS electrical power")
    # B: the stated reductions and the abstract's bands
    for season, t in (("summer", t_s), ("winter", t_w)):
        v = paper.value(f"range_reduction_{season}_percent")
        lo = paper.value(f"range_reduction_{season}_band_low_percent")
        hi = paper.value(f"range_reduction_{season}_band_high_percent")
        axes[1].errorbar([t + dodge], [v], yerr=[[v - lo], [hi - v]], fmt="*", ms=12, capsize=4, lw=1.3,
                         color=_PAPER_MARK["color"], zorder=9, clip_on=False)
    axes[1].set_title("Range reduction relative to the same car without TMS")
    for ax in axes:
        ax.set_ylim(0.0, ax.get_ylim()[1] * 1.04)
        for name, t in (("summer", t_s), ("winter", t_w)):
            ax.text(t + 0.6 + dodge, 0.985, f"paper {name} ({number(t, 'g')} °C)", transform=ax.get_xaxis_transform(),
                    rotation=90, ha="left", va="top", fontsize="small", color=_PAPER_MARK["color"])
    # one legend, factored: colour = model and policy, line = sun, markers = the paper's statements
    series = [("evtms, paper battery policy", ("evtms", "paper")),
              ("evtms, cold-only battery policy", ("evtms", "cold-only"))]
    if fastsim is not None:
        series += [(f"FASTSim 3 thermal, {v}", ("FASTSim", v)) for v in FASTSIM_VARIANTS
                   if ("FASTSim", v) in ALL_WEATHER_STYLES]
    handles = [Line2D([], [], ls="-", lw=1.4, ms=4, **ALL_WEATHER_STYLES[key]) for _, key in series]
    labels = [name for name, _ in series]
    handles += [Line2D([], [], color="0.3", ls="-", marker="o", ms=4, lw=1.4),
                Line2D([], [], color="0.3", ls="--", marker="o", ms=4, lw=1.4, markerfacecolor="white")]
    labels += [f"solid, filled: {SUN_LABELS['none']}", f"dashed, open: {SUN_LABELS['paper']}"]
    if reference is not None:
        handles.append(tuple(Line2D([], [], marker="D", ls="", ms=7, markerfacecolor="white", mew=1.6,
                                    markeredgecolor=ALL_WEATHER_STYLES[("evtms", p)]["color"])
                             for p in ("paper", "cold-only")))
        labels.append("evtms at the paper's presets (winter: 200 W/m² diffuse)")
    handles.append((Line2D([], [], marker="^", ls="", ms=8, color=_PAPER_MARK["color"]),
                    Line2D([], [], marker="^", ls="", ms=8, markerfacecolor="white", mew=1.6,
                           markeredgecolor=_PAPER_MARK["color"])))
    labels.append(f"paper, lower bounds: summer TMS {paper.get('pwr_tms_summer_min_watts')}, winter "
                  f"≥ {number(winter_implied / 1e3, '.2f')} kW ({hp:g} W heat pump, PTC "
                  f"{paper.get('ptc_share_winter_min').percent()})")
    handles.append(Line2D([], [], marker="*", ls="-", ms=11, color=_PAPER_MARK["color"]))
    labels.append("paper: stated range reduction, abstract band")
    if heat_pump_limit_celsius is not None and float(amb.min()) < heat_pump_limit_celsius:
        handles.append(Patch(color="0.85", alpha=0.5, lw=0))
        labels.append(f"evtms: no air-source heating (below {number(heat_pump_limit_celsius, '.1f')} °C)")
    fig.suptitle(title, y=1.0)
    fig.tight_layout()
    fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.02), ncol=2, fontsize="small",
               handler_map={tuple: HandlerTuple(ndivide=None, pad=0.3)})
    return fig, axes


def _unique_legend(axes):
    handles, labels = [], []
    for ax in np.atleast_1d(axes).ravel():
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels and not lab.startswith("_"):
                handles.append(h)
                labels.append(lab)
    return handles, labels


def plot_all_weather_comfort(evtms, fastsim=None, heat_pump_limit_celsius: float | None = None,
                             battery_window_celsius: tuple[float, float] | None = None,
                             fastsim_battery_band_celsius: tuple[float, float] | None = None,
                             title: str = "What the TMS delivers: cabin comfort, backup heat, battery temperature"):
    """Comfort and shortfall versus ambient (panels C–F).

    C: cabin kelvin-hours beyond the comfort band; D: time outside the band
    (both after the grace period, FASTSim against its own set point);
    E: energy of the cabin backup heater (evtms; FASTSim's heat pump has no
    low-temperature limit and no backup heater); F: battery temperature at
    the end of the drive (no sun; the sun moves it by less than 0.3 K), with
    the operating window ``battery_window_celsius`` shaded and FASTSim's
    battery dead band ``fastsim_battery_band_celsius`` dotted.  The cabin
    panels show the paper battery policy only: the policy changes the pack,
    not the cabin.
    """
    fig, axes = _subplots(2, 2, figsize=(12.5, 8.4))
    amb = evtms["temp_amb_celsius"].to_numpy(float)
    panels = (
        (axes[0, 0], "unmet_cabin_kelvin_hours", 1.0, "unmet cabin comfort [K h]", "C",
         "Cabin temperature beyond set point ± band"),
        (axes[0, 1], "time_cabin_outside_band_seconds", 1 / 60, "time cabin outside band [min]", "D",
         "Time the cabin is outside the band"),
        (axes[1, 0], "energy_backup_heater_joules", 1 / 3.6e6, "backup-heater energy [kWh]", "E",
         "Cabin backup heater (evtms)"),
    )
    for ax, column, scale, ylabel, letter, sub in panels:
        _heat_pump_limit(ax, heat_pump_limit_celsius, float(amb.min()))
        fs = fastsim if column in fastsim_columns() else None
        _aw_series(ax, evtms, fs, column, scale, policies=("paper",))
        ax.set_ylabel(ylabel)
        ax.set_ylim(bottom=0.0)
    ax = axes[1, 1]
    _heat_pump_limit(ax, heat_pump_limit_celsius, float(amb.min()))
    if battery_window_celsius is not None:
        lo, hi = battery_window_celsius
        ax.axhspan(lo, hi, color="#55a868", alpha=0.12, lw=0, zorder=0,
                   label=f"battery operating window {number(lo, 'g')}–{number(hi, 'g')} °C")
    if fastsim_battery_band_celsius is not None:
        for i, b in enumerate(fastsim_battery_band_celsius):
            ax.axhline(b, color="k", ls=":", lw=0.9,
                       label=f"FASTSim battery dead band {number(fastsim_battery_band_celsius[0], 'g')}–"
                             f"{number(fastsim_battery_band_celsius[1], 'g')} °C" if i == 0 else None)
    ax.plot(amb, amb, color="0.6", lw=0.8, ls="-.", label="ambient (start temperature)")
    _aw_series(ax, evtms, fastsim, "temp_final_celsius.battery", 1.0, sun_cases=("none",),
               policies=("paper", "cold-only"), variants=("as shipped",))
    ax.set_ylabel("battery temperature at the end [°C]")
    panels += ((ax, None, None, None, "F", "Battery temperature after 3600 s, no sun"),)
    for ax, _, _, _, letter, sub in panels:
        _aw_axes(ax, amb)
        ax.set_title(sub)
        panel_letter(ax, letter)
    handles, labels = _unique_legend(axes)
    fig.suptitle(title, y=1.0)
    fig.tight_layout()
    fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.01), ncol=2, fontsize="small")
    return fig, axes


def fastsim_columns() -> tuple:
    """Columns of the all-weather FASTSim frame (what the comfort panels can draw for FASTSim)."""
    return tuple(FASTSIM_COLUMNS)


#: Colours of the cabin modes (evtms.components.control).
CABIN_MODE_COLORS = {"heating": "#c44e52", "cooling": "#4c72b0", "ventilation": "#55a868", "idle": "0.75"}


def plot_all_weather_breakdown(evtms, battery_policy: str = "paper",
                               heat_pump_limit_celsius: float | None = None,
                               title: str = "TMS power by component and cabin mode versus ambient"):
    """Mean TMS power by component (G: no sun, H: paper sun) and the time in each cabin mode (I, J).

    The power panels stack the components of ``battery_policy``; the
    other policy's total is drawn as a dashed line, so the gap is what the
    battery policy changes (the PTC).
    """
    other = "cold-only" if battery_policy == "paper" else "paper"
    fig, axes = _subplots(2, 2, figsize=(12.5, 8.4), sharex=True)
    amb = evtms["temp_amb_celsius"].to_numpy(float)
    top = float(np.nanmax(evtms["pwr_tms_avg_watts.total"])) * 1e-3
    for col, sun in enumerate(("none", "paper")):
        d = _aw_sorted(evtms, battery_policy=battery_policy, sun=sun)
        x = d["temp_amb_celsius"].to_numpy(float)
        ax = axes[0, col]
        _heat_pump_limit(ax, heat_pump_limit_celsius, float(amb.min()))
        base = np.zeros(len(x))
        for comp in TMS_POWER_COMPONENTS:
            v = d[f"pwr_tms_avg_watts.{comp}"].to_numpy(float) * 1e-3
            if np.any(v > 5e-4):
                ax.fill_between(x, base, base + v, color=PAPER_COLORS[comp], alpha=0.85, lw=0,
                                label=COMPONENT_LABELS[comp])
            base = base + v
        ax.plot(x, base, color="k", lw=1.0, label=f"total, {battery_policy} battery policy")
        o = _aw_sorted(evtms, battery_policy=other, sun=sun)
        ax.plot(o["temp_amb_celsius"], o["pwr_tms_avg_watts.total"] * 1e-3, color="k", ls="--", lw=1.2,
                label=f"total, {other} battery policy")
        ax.set_ylim(0.0, 1.05 * top)
        ax.set_ylabel("mean TMS power [kW]")
        ax.set_title(f"TMS power by component, {SUN_LABELS[sun]}")
        panel_letter(ax, "GH"[col])
        ax = axes[1, col]
        modes = ("heating", "ventilation", "cooling", "idle")
        width = 0.8 * (np.min(np.diff(x)) if len(x) > 1 else 5.0)
        base = np.zeros(len(x))
        for m in modes:
            v = d[f"cabin_mode_seconds.{m}"].to_numpy(float)
            share = 100.0 * v / d[[f"cabin_mode_seconds.{k}" for k in modes]].sum(axis=1).to_numpy(float)
            ax.bar(x, share, width, bottom=base, color=CABIN_MODE_COLORS[m], label=f"cabin {m}")
            base = base + share
        ax.set_ylim(0.0, 100.0)
        ax.set_ylabel("share of the drive [%]")
        ax.set_title(f"Cabin mode chosen by the controller, {SUN_LABELS[sun]}")
        panel_letter(ax, "IJ"[col])
        _aw_axes(ax, amb)
        ax.set_xlim(x.min() - width, x.max() + width)
    handles, labels = _unique_legend(axes[0])
    axes[0, 0].legend(handles, labels, loc="upper right", fontsize="small")
    handles, labels = _unique_legend(axes[1])
    fig.suptitle(title, y=1.0)
    fig.tight_layout()
    fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.01), ncol=4, fontsize="small")
    return fig, axes


#: Colours and legend names of the causes of :func:`evtms.studies.range_loss.range_loss_split`.
RANGE_LOSS_COLORS = {"aerodynamic_drag": "#8c564b", "rolling_resistance": "#e377c2", "battery_losses": "#bcbd22",
                     "regeneration_limit": "#17becf", "discharge_limit": "#7f7f7f",
                     "cabin_and_heat_pump": PAPER_COLORS["compressor"], "pack_heater": PAPER_COLORS["ptc"],
                     "pumps": PAPER_COLORS["pumps"]}
RANGE_LOSS_LABELS = {"aerodynamic_drag": "air density (drag)", "rolling_resistance": "tyres (rolling resistance)",
                     "battery_losses": "battery resistance", "regeneration_limit": "regeneration refused",
                     "discharge_limit": "discharge limit", "cabin_and_heat_pump": "cabin: heat pump, fans, backup",
                     "pack_heater": "battery PTC heater", "pumps": "pumps"}


def plot_range_loss_split(tables: dict, reference_celsius: float,
                          title: str = "Range loss against the same drive at {ref:g} °C without TMS, by cause"):
    """Range loss by cause against ambient, one panel per battery policy (stacked bars, black dots: the total).

    Parameters
    ----------
    tables : dict
        Battery policy → :func:`evtms.studies.range_loss.range_loss_table`.
    reference_celsius : float
        Ambient of the reference drive (for the title).
    """
    fig, axes = _subplots(1, len(tables), figsize=(6.4 * len(tables), 4.8), sharey=True, squeeze=False)
    axes = axes[0]
    for k, (policy, table) in enumerate(tables.items()):
        ax = axes[k]
        d = table.sort_values("temp_amb_celsius")
        x = d["temp_amb_celsius"].to_numpy(float)
        width = 0.8 * (np.min(np.diff(x)) if len(x) > 1 else 5.0)
        up = np.zeros(len(x))
        down = np.zeros(len(x))
        for cause in RANGE_LOSS_CAUSES:
            v = d[cause].to_numpy(float)
            if not np.any(np.abs(v) > 0.05):
                continue
            pos, neg = np.maximum(v, 0.0), np.minimum(v, 0.0)
            ax.bar(x, pos, width, bottom=up, color=RANGE_LOSS_COLORS[cause], label=RANGE_LOSS_LABELS[cause])
            ax.bar(x, neg, width, bottom=down, color=RANGE_LOSS_COLORS[cause])
            up, down = up + pos, down + neg
        ax.plot(x, d["range_loss_percent"], "o", color="k", ms=4, label="total range loss", zorder=5)
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_xlabel("ambient temperature [°C]")
        ax.set_xticks(x[::2] if len(x) > 8 else x)
        ax.set_title(f"{policy} battery policy, no sun, 2×WLTC")
        panel_letter(ax, "ABCD"[k])
    axes[0].set_ylabel("range loss [% of the reference range]")
    handles, labels = _unique_legend(axes)
    fig.suptitle(title.format(ref=reference_celsius), y=1.0)
    fig.tight_layout()
    fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.01), ncol=5, fontsize="small")
    return fig, axes


# --------------------------------------------------------------------------- uncertainty (notebook 08)

#: Words of the full-word units that end parameter names (``_watts_per_square_meter_kelvin``, ``_celsius`` …).
_UNIT_WORDS = frozenset({"watts", "watt", "per", "square", "cubic", "meter", "meters", "kelvin", "celsius",
                         "kilogram", "kilograms", "second", "seconds", "second2", "joules", "joule", "kilojoules",
                         "mole", "ohms", "ohm", "pascal", "rpm", "volts", "hour", "hours", "percent", "liters"})


def short_input_name(key: str) -> str:
    """``heat_pump.ua_cabin_condenser_watts_per_kelvin`` → ``heat_pump.ua_cabin_condenser`` (unit words dropped)."""
    section, name = key.split(".", 1)
    words = name.split("_")
    while len(words) > 1 and words[-1] in _UNIT_WORDS:
        words.pop()
    return f"{section}.{'_'.join(words)}"


#: Unit strings of the parameter declarations as figure labels show them.
_UNIT_TEXT = {"C": "°C", "degC": "°C", "-": "–", "m2": "m²", "m3/rev": "m³/rev", "W/(m2 K)": "W/(m² K)",
              "m2 K/W": "m² K/W", "kg/(s2 K)": "kg/(s² K)", "ohm": "Ω"}

#: Words for the abbreviations in parameter names.
_NAME_WORDS = {"temp": "temperature", "pwr": "power", "ua": "UA", "h": "heat-transfer coeff.", "hx": "exchanger",
               "whr": "WHR",
               "ptc": "PTC", "evap": "evaporating", "cond": "condensing", "amb": "ambient", "eta": "η",
               "is": "isentropic", "vol": "volumetric", "max": "max.", "min": "min.", "c": "C"}


def input_label(key: str) -> str:
    """``heat_pump.ua_cabin_condenser_watts_per_kelvin`` → ``heat pump: UA cabin condenser [W/K]``.

    The name in words (the unit words dropped, abbreviations spelled out) with the unit of its declaration
    (``SECTIONS[section].field(name).metadata["unit"]``); keys that are not a declared parameter keep their
    short name.
    """
    section, name = key.split(".", 1)
    short = short_input_name(key).split(".", 1)[1]
    words = " ".join(_NAME_WORDS.get(w, w) for w in short.split("_"))
    try:
        meta = SECTIONS[section].field(name).metadata
        unit = meta.get("unit") if meta.get("kind", "number") == "number" else None
    except (KeyError, ParameterError):
        unit = None
    label = f"{section.replace('_', ' ')}: {words}"
    return f"{label} [{_UNIT_TEXT.get(unit, unit)}]" if unit else label


def plot_morris(morris, outputs: dict[str, str], top: int = 8, title: str = "Morris screening"):
    """Morris μ* (bars, with their 95 % confidence) and σ (diamonds) of the ``top`` inputs, one panel per output.

    ``morris`` is the frame of :func:`evtms.studies.gsa.morris_indices`; ``outputs`` maps output → panel title
    (with its unit in brackets, which is also the unit of μ* and σ).
    """
    n = len(outputs)
    cols = 2
    rows = int(np.ceil(n / cols))
    fig, axes = _subplots(rows, cols, figsize=(12.5, 2.9 * rows), squeeze=False)
    for k, (ax, (out, label)) in enumerate(zip(axes.flat, outputs.items())):
        df = morris[morris["output"] == out].sort_values("mu_star", ascending=False).head(top)
        y = np.arange(len(df))
        ax.barh(y, df["mu_star"], 0.6, xerr=df["mu_star_conf"], color="#1f77b4", label="μ* (95 % CI)",
                error_kw={"elinewidth": 0.8, "capsize": 2})
        ax.plot(df["sigma"], y, "D", color="0.15", ms=4, label="σ")
        ax.set_yticks(y, [input_label(i) for i in df["input"]], fontsize=7.5)
        ax.invert_yaxis()
        unit = label[label.rfind("(") + 1:label.rfind(")")] if "(" in label else "–"
        ax.set_xlabel(f"μ*, σ [{unit}]")
        ax.set_title(_units_in_brackets(label))
        panel_letter(ax, chr(ord("A") + k))
        if k == 0:
            ax.legend(loc="lower right", fontsize="small")
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    fig.suptitle(title)
    return _finish(fig), axes


def plot_sobol(sobol, outputs: dict[str, str], title: str = "Sobol' indices"):
    """Total Sobol' index of every input (rows) for every output (columns) as a shaded table.

    Each cell is shaded by the total index :math:`S_T` and gives :math:`S_T` (bold) over the first-order
    index :math:`S_1`; grey text marks a total index whose 95 % confidence interval includes zero.
    ``sobol`` is the frame of :func:`evtms.studies.gsa.sobol_indices`; inputs are ordered by their largest
    total index over the outputs, and named in words with the unit of their declaration (:func:`input_label`).

    Returns
    -------
    (matplotlib.figure.Figure, numpy.ndarray of one Axes)
    """
    outs = [o for o in outputs if o in set(sobol["output"])]
    order = sobol.groupby("input")["ST"].max().sort_values(ascending=False).index.tolist()
    table = sobol.set_index(["input", "output"])
    st = np.array([[table.loc[(i, o), "ST"] for o in outs] for i in order], dtype=float)
    s1 = np.array([[table.loc[(i, o), "S1"] for o in outs] for i in order], dtype=float)
    conf = np.array([[table.loc[(i, o), "ST_conf"] for o in outs] for i in order], dtype=float)
    fig, ax = _subplots(figsize=(0.8 * len(outs) + 4.4, 0.36 * len(order) + 1.9))
    ax.grid(False)
    im = ax.imshow(np.clip(st, 0.0, 1.0), cmap="Blues", vmin=0.0, vmax=1.0, aspect="auto")
    for r in range(len(order)):
        for c in range(len(outs)):
            dark = st[r, c] > 0.55
            significant = st[r, c] - conf[r, c] > 0.0
            color = "white" if dark else ("0.1" if significant else "0.6")
            ax.text(c, r - 0.14, number(round(st[r, c], 2) + 0.0, ".2f"), ha="center", va="center", fontsize=7.5,
                    fontweight="bold", color=color)
            ax.text(c, r + 0.22, number(round(s1[r, c], 2) + 0.0, ".2f"), ha="center", va="center", fontsize=6.5,
                    color=color)
    ax.set_xticks(np.arange(len(outs)), [textwrap.fill(_units_in_brackets(outputs[o]), 11) for o in outs],
                  fontsize=7.5, rotation=0)
    ax.xaxis.tick_top()
    ax.set_yticks(np.arange(len(order)), [input_label(i) for i in order], fontsize=8)
    ax.set_xticks(np.arange(len(outs) + 1) - 0.5, minor=True)
    ax.set_yticks(np.arange(len(order) + 1) - 0.5, minor=True)
    ax.grid(which="minor", color="white", lw=1.0)
    ax.tick_params(which="minor", length=0)
    bar = fig.colorbar(im, ax=ax, fraction=0.04, pad=0.02)
    bar.set_label("total index $S_T$ [–]")
    ax.set_title(title + "\nbold: total $S_T$, below: first order $S_1$; grey: 95 % interval of $S_T$ includes 0",
                 fontsize="small")
    return _finish(fig), np.array([ax])


def plot_intervals(table, estimates: dict[str, float] | None = None, calibrated: dict[str, float] | None = None,
                   title: str = "Headline numbers: median and 90 % interval over the plausible ranges"):
    """One small panel per output: the 90 % interval and median, the paper's number (bounds as arrows).

    ``table`` is the frame of :func:`evtms.studies.gsa.intervals`; ``estimates`` and ``calibrated`` (output →
    value) add the default estimates and the paper-calibrated set as markers.
    """
    rows = [r for r in table.itertuples()]
    cols = 4
    nrows = int(np.ceil(len(rows) / cols))
    fig, axes = _subplots(nrows, cols, figsize=(3.6 * cols, 1.45 * nrows + 0.6), squeeze=False)
    for k, (ax, r) in enumerate(zip(axes.flat, rows)):
        ax.plot([r.low, r.high], [0, 0], color="#1f77b4", lw=6, solid_capstyle="butt", alpha=0.5,
                label="90 % interval")
        ax.plot([r.median], [0], "|", color="#1f77b4", ms=16, mew=2, label="median")
        xs = [r.low, r.high]
        if estimates is not None:
            ax.plot([estimates[r.Index]], [0.45], "v", color="0.3", ms=6, label="estimates")
            xs.append(estimates[r.Index])
        if calibrated is not None:
            ax.plot([calibrated[r.Index]], [-0.45], "^", color="#2ca02c", ms=6, label="paper-calibrated")
            xs.append(calibrated[r.Index])
        if np.isfinite(r.paper_value):
            marker = {">": "$\u2192$", "<": "$\u2190$"}.get(r.paper_relation, "D")
            ax.plot([r.paper_value], [0], linestyle="none", marker=marker, color="#d62728",
                    ms=12 if marker != "D" else 5, label="paper (value, or bound →)")
            xs.append(r.paper_value)
            verdict = r.paper_in_interval
        else:
            verdict = "no paper number"
        lo, hi = min(xs), max(xs)
        pad = 0.12 * (hi - lo or abs(hi) or 1.0)
        ax.set_xlim(lo - pad, hi + pad)
        ax.set_ylim(-1, 1)
        ax.set_yticks([])
        ax.grid(axis="y", visible=False)
        ax.set_title(f"{_units_in_brackets(r.quantity)}\n" + (f"paper {r.paper}: {verdict}" if r.paper else verdict),
                     fontsize="small")
        ax.tick_params(axis="x", labelsize="small")
    for ax in list(axes.flat)[len(rows):]:
        ax.set_visible(False)
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize="small", bbox_to_anchor=(0.5, -0.01))
    fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    return fig, axes


def plot_calibration_residuals(table, title: str = "Calibration to the paper: residual per target"):
    """Relative residual of each target for the estimates and the paper-calibrated set (bars, in %).

    ``table`` is the frame of :func:`evtms.studies.calibration.residual_table`; a met bound has no bar and is
    marked "bound met".
    """
    fig, ax = _subplots(figsize=(9, 0.5 * len(table) + 1.6))
    y = np.arange(len(table))
    for offset, column, color, label in ((-0.2, "residual_estimates_percent", "0.6", "estimates"),
                                         (0.2, "residual_calibrated_percent", "#2ca02c", "paper-calibrated")):
        values = table[column].to_numpy(float)
        ax.barh(y + offset, values, 0.4, color=color, label=label)
        for yi, v in zip(y, values):
            if v == 0.0:
                ax.text(0.5, yi + offset, "bound met", va="center", fontsize="x-small", color=color)
    ax.axvline(0, color="0.2", lw=0.8)
    for b in (-5, 5):
        ax.axvline(b, color="0.6", ls="--", lw=0.7)
    ax.set_yticks(y, [f"{_units_in_brackets(q)}: paper {p}" for q, p in zip(table["quantity"], table["paper"])],
                  fontsize="small")
    ax.invert_yaxis()
    ax.set_xlabel("residual (model − paper) / |paper| [%]  (a bound counts only when violated; dashed: ±5 %)")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, fontsize="small")
    ax.set_title(title)
    return _finish(fig), ax


# WHR map (notebook 07) ---------------------------------------------------------------
TRIP_LABELS = {"cold1": "cold start, 1 lap", "cold2": "cold start, 2 laps", "cold4": "cold start, 4 laps",
               "cold8": "cold start, 8 laps", "warm": "warm (after preconditioning)"}
CYCLE_LABELS = {"wltc3b": "WLTC 3b", "udds": "UDDS", "hwfet": "HWFET"}
_TRIP_STYLE = {"cold1": ("o", ":"), "cold2": ("s", "-"), "cold4": ("^", "--"), "cold8": ("v", (0, (5, 1))),
               "warm": ("D", "-.")}


def plot_s1_landscape(grid, ga_path=None, ga_best=None, paper_point=None, tolerance_percent: float = 0.5,
                      ax=None, title: str = "S1: heat-pump saving on the feasible grid"):
    """Heat map of the S1 saving over (T_on, T_off) with the GA's simulated genes, optima and the paper's point.

    Parameters
    ----------
    grid : pandas.DataFrame
        :func:`evtms.studies.whr_map.s1_grid` (``temp_whr_on_celsius``, ``temp_whr_off_celsius``,
        ``pwr_heat_pump_avg_watts``, ``savings_heat_pump_percent``).
    ga_path : pandas.DataFrame, optional
        Simulated genes of one GA run (``generation``, the genes), drawn as dots shaded by generation.
    ga_best : sequence of (T_on, T_off), optional
        The GA's best point per seed (stars).
    paper_point : (T_on, T_off), optional
        The paper's optimum (63.2 / 11.4 °C at −5 °C).
    tolerance_percent : float
        The contour encloses the points within this share of the grid's best J.
    """
    if ax is None:
        fig, ax = _subplots(figsize=(7.4, 5.6))
    else:
        fig = ax.figure
    on = np.sort(grid["temp_whr_on_celsius"].unique())
    off = np.sort(grid["temp_whr_off_celsius"].unique())
    z = grid.pivot(index="temp_whr_off_celsius", columns="temp_whr_on_celsius",
                   values="savings_heat_pump_percent").reindex(index=off, columns=on).to_numpy()
    j = grid.pivot(index="temp_whr_off_celsius", columns="temp_whr_on_celsius",
                   values="pwr_heat_pump_avg_watts").reindex(index=off, columns=on).to_numpy()
    mesh = ax.pcolormesh(on, off, z, shading="nearest", cmap="viridis", rasterized=True)
    fig.colorbar(mesh, ax=ax, label="heat-pump saving versus S0 [%]")
    best = np.nanmin(j)
    near = np.where(np.isfinite(j), (j <= best * (1 + tolerance_percent / 100.0)).astype(float), np.nan)
    ax.contour(on, off, near, levels=[0.5], colors="w", linewidths=1.4)
    ax.plot([], [], color="w", lw=1.4, label=f"within {tolerance_percent:g} % of the best J")
    if ga_path is not None and len(ga_path):
        ax.scatter(ga_path["temp_whr_on_celsius"], ga_path["temp_whr_off_celsius"], c=ga_path["generation"],
                   cmap="Greys", vmin=-0.3 * ga_path["generation"].max(), s=5, lw=0, alpha=0.8,
                   label="GA simulated genes, seed 0 (darker: later generation)", rasterized=True)
    i = int(np.nanargmin(grid["pwr_heat_pump_avg_watts"].to_numpy()))
    g = grid.iloc[i]
    ax.scatter([g["temp_whr_on_celsius"]], [g["temp_whr_off_celsius"]], marker="X", s=110, color="#ff7f0e",
               edgecolor="k", zorder=6, label="grid optimum", clip_on=False)
    if ga_best is not None:
        pts = np.asarray(list(ga_best), dtype=float)
        ax.scatter(pts[:, 0], pts[:, 1], marker="*", s=170, facecolor="none", edgecolor="#d62728", lw=1.4,
                   zorder=7, label="GA optimum, each seed", clip_on=False)
    if paper_point is not None:
        ax.scatter([paper_point[0]], [paper_point[1]], marker="P", s=120, color="#e377c2", edgecolor="k",
                   zorder=7, label=f"paper optimum {paper_point[0]:g} / {paper_point[1]:g} °C")
    ax.set_xlabel("$T_{on}$ [°C]")
    ax.set_ylabel("$T_{off}$ [°C]")
    ax.set_title(title)
    leg = ax.legend(loc="upper left", fontsize="small", facecolor="0.78", framealpha=1.0)
    leg.get_frame().set_edgecolor("0.5")
    return _finish(fig), ax


def plot_whr_map(map_df, title: str = "Optimal WHR parameters over ambient, cycle and trip"):
    """Optima versus ambient: rows T_on, T_off (S1), Q_whr (S2) and the S1 saving; one column per cycle; one line per trip."""
    cycles = [c for c in CYCLE_LABELS if c in set(map_df["cycle"])]
    rows = (("S1", "temp_whr_on_celsius", "S1 $T_{on}$ [°C]"), ("S1", "temp_whr_off_celsius", "S1 $T_{off}$ [°C]"),
            ("S2", "q_whr_watts", "S2 $Q_{whr}$ [W]"), ("S1", "savings_heat_pump_percent", "S1 saving [%]"),
            ("S2", "savings_heat_pump_percent", "S2 saving [%]"))
    fig, axes = _subplots(len(rows), len(cycles), figsize=(4.3 * len(cycles), 2.5 * len(rows)), sharex=True,
                             sharey="row", squeeze=False)
    for j, cyc in enumerate(cycles):
        for i, (strategy, col, label) in enumerate(rows):
            ax = axes[i, j]
            for k, (trip, (marker, ls)) in enumerate(_TRIP_STYLE.items()):
                d = map_df[(map_df.cycle == cyc) & (map_df.strategy == strategy) & (map_df.trip == trip)]
                d = d.sort_values("temp_amb_celsius")
                if len(d):
                    ax.plot(d["temp_amb_celsius"], d[col], marker=marker, ls=ls, ms=4, color=f"C{k}",
                            label=TRIP_LABELS[trip], clip_on=False)
            if col == "temp_whr_off_celsius":
                amb = np.sort(map_df["temp_amb_celsius"].unique())
                ax.plot(amb, amb, **_BOUND_STYLE,
                        label="search bound ($T_{off} \\geq T_{amb}$; $Q_{whr}$ 100–700 W)")
            if col == "q_whr_watts":
                qlo, qhi = paper.value("q_whr_min_watts"), paper.value("q_whr_max_watts")
                for q in (qlo, qhi):
                    ax.axhline(q, **_BOUND_STYLE)
                ax.text(0.02, (qhi - qlo) * 0.06 + qhi, f"upper bound {number(qhi, '.0f')} W", fontsize="x-small",
                        color="0.3", transform=ax.get_yaxis_transform(), va="bottom")
                ax.text(0.02, qlo + (qhi - qlo) * 0.03, f"lower bound {number(qlo, '.0f')} W", fontsize="x-small",
                        color="0.3", transform=ax.get_yaxis_transform(), va="bottom")
                at_bound = (map_df[(map_df.cycle == cyc) & (map_df.strategy == "S2")]["q_whr_watts"]
                            >= qhi - 0.02 * (qhi - qlo)).mean()
                ax.text(0.5, 0.45, f"{number(100 * at_bound, '.0f')} % of the optima at the upper bound:\n"
                        "the heat-pump power falls with $Q_{whr}$\nall the way to it",
                        transform=ax.transAxes, ha="center", va="center", fontsize="x-small", color="0.25")
                _pad_limits(ax, qlo, qhi)
                ax.set_ylim(top=qhi + 0.22 * (qhi - qlo))
            if col == "savings_heat_pump_percent" and strategy == "S2":
                dd = map_df[(map_df.cycle == cyc) & (map_df.strategy == strategy)]
                big = dd[dd["savings_heat_pump_percent"] > 5.0].nlargest(1, "savings_heat_pump_percent")
                for _, r in big.iterrows():
                    ax.annotate(f"{number(r['pwr_heat_pump_s0_watts'], '.0f')} → "
                                f"{number(r['pwr_heat_pump_best_watts'], '.0f')} W",
                                (r["temp_amb_celsius"], r["savings_heat_pump_percent"]), textcoords="offset points",
                                xytext=(-6, 0), ha="right", va="center", fontsize="x-small", color="0.25",
                                bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "none", "alpha": 0.8})
            if i == 0:
                ax.set_title(CYCLE_LABELS[cyc])
            if j == 0:
                ax.set_ylabel(label)
            if i == len(rows) - 1:
                ax.set_xlabel("ambient temperature [°C]")
            panel_letter(ax, chr(ord("A") + i * len(cycles) + j), y=1.0)
    handles, labels = axes[1, 0].get_legend_handles_labels()
    extra_h, extra_l = axes[2, 0].get_legend_handles_labels()
    for h, l in zip(extra_h, extra_l):
        if l not in labels:
            handles.append(h)
            labels.append(l)
    fig.legend(handles, labels, loc="lower center", ncol=3, bbox_to_anchor=(0.5, -0.005), fontsize="small")
    fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    return fig, axes


RULE_LABELS = {"rule_loo": "shipped rule,\nleave-one-out", "rule": "shipped rule,\nall cells",
               "rule_linear_loo": "linear rule,\nleave-one-out", "rule_quadratic_loo": "quadratic rule,\nleave-one-out",
               "fixed_minus5": "fixed −5 °C\noptimum", "always_on": "always on", "paper": "paper's −5 °C\noptimum"}


def plot_rule_penalty(evaluation, form: str | None = None,
                      title: str = "Energy lost by a deployable rule instead of each cell's optimum"):
    """Penalty in heat-pump power (% of the cell optimum) per rule: mean bar, worst cell as a marker; S1 (A), S2 (B).

    The mean is written inside the bar's slot, left of the worst-cell marker (drawn at the slot's right
    edge), so that neither hides the other, also when both are zero.
    ``form`` names the shipped rule's form in the labels (e.g. ``"quadratic"``).
    """
    from matplotlib.legend_handler import HandlerTuple
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    labels = dict(RULE_LABELS)
    if form:
        labels["rule_loo"] = f"shipped\n({form}),\nleave-one-out"
        labels["rule"] = f"shipped\n({form}),\nall cells"
    strategies = [s for s in ("S1", "S2") if s in set(evaluation["strategy"])]
    fig, axes = _subplots(len(strategies), 1, figsize=(7.5, 3.6 * len(strategies)), squeeze=False)
    for k, (ax, s) in enumerate(zip(axes[:, 0], strategies)):
        d = evaluation[evaluation.strategy == s]
        names = [r for r in labels if r in set(d["rule"])]
        mean = [d[d.rule == r]["penalty_heat_pump_percent"].mean() for r in names]
        worst = [d[d.rule == r]["penalty_heat_pump_percent"].max() for r in names]
        x = np.arange(len(names))
        colors = [f"C{i}" for i in range(len(names))]
        ax.bar(x, mean, 0.7, color=colors, alpha=0.85)
        ax.scatter(x + 0.27, worst, marker="v", s=36, color="k", zorder=5)
        top = max(max(worst), max(mean), 0.1)
        for xi, m in zip(x, mean):
            ax.annotate(number(round(m, 1) + 0.0, ".1f"), (xi - 0.08, max(m, 0.0)), textcoords="offset points",
                        xytext=(0, 2), ha="center", va="bottom", fontsize="small")
        ax.set_xticks(x, [labels[r] for r in names], fontsize="small")
        ax.set_ylim(min(0.0, min(mean)) - 0.03 * top, 1.4 * top)
        ax.axhline(0.0, color="0.3", lw=0.8)
        ax.set_ylabel("heat-pump power above\nthe cell optimum [%]")
        ax.set_title(f"{s} ({d[['temp_amb_celsius', 'cycle', 'trip']].drop_duplicates().shape[0]} cold-start cells)")
        ax.legend([tuple(Patch(color=c, alpha=0.85) for c in colors), Line2D([], [], marker="v", color="k", ls="")],
                  ["mean over cells (value written)", "worst cell"], loc="upper left", fontsize="small", ncol=2,
                  handler_map={tuple: HandlerTuple(ndivide=None, pad=0)})
        panel_letter(ax, "AB"[k])
    fig.suptitle(title)
    return _finish(fig), axes[:, 0]


def plot_steady_state(map_df, title: str = "WHR saving: cold start versus warm (steady) driving",
                      legend_title: str | None = "line: mean over the three cycles; band: their range"):
    """Heat-pump saving (A, B) and range gain (C, D) at each cell's optimum versus ambient, S1 and S2, one line per trip.

    With several cycles in ``map_df`` the line is their mean and the band their range.
    """
    fig, axes = _subplots(2, 2, figsize=(11, 7.4), sharex=True)
    for j, s in enumerate(("S1", "S2")):
        for i, (col, label) in enumerate((("savings_heat_pump_percent", "heat-pump saving [%]"),
                                          ("range_gain_percent", "range gain [%]"))):
            ax = axes[i, j]
            for k, (trip, (marker, ls)) in enumerate(_TRIP_STYLE.items()):
                d = map_df[(map_df.strategy == s) & (map_df.trip == trip)]
                if not len(d):
                    continue
                g = d.groupby("temp_amb_celsius")[col]
                ax.plot(g.mean().index, g.mean().to_numpy(), marker=marker, ls=ls, color=f"C{k}",
                        label=TRIP_LABELS[trip])
                ax.fill_between(g.min().index, g.min().to_numpy(), g.max().to_numpy(), color=f"C{k}", alpha=0.12,
                                lw=0)
            ax.set_ylabel(f"{s} {label}")
            if i == 1:
                ax.set_xlabel("ambient temperature [°C]")
            panel_letter(ax, "ABCD"[2 * i + j])
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 5), fontsize="small",
               bbox_to_anchor=(0.5, 0.0), title=legend_title, title_fontsize="small")
    return fig, axes


def relabel_panel(ax, letter: str) -> None:
    """Replace the bold panel letter a plotting function drew on ``ax`` by ``letter``."""
    for t in list(ax.texts):
        if t.get_fontweight() == "bold" and len(t.get_text()) <= 2:
            t.remove()
    panel_letter(ax, letter)


def plot_tespy_parity(df, band_kelvin: float = 5.0):
    """Parity of the heat-pump model with TESPy (cf. the paper's Fig. 2C-F), six panels in two rows.

    Top row, the independent check: condensing temperature against TESPy's moving-boundary condenser
    (A, with a ±``band_kelvin`` band) and its difference in kelvin against the heat duty (B), both coloured
    by the ambient (the evaporator source); open markers are capacity-limited points (compressor at an
    envelope limit, less heat delivered than asked).  evtms' condensing temperature follows from the duty and
    the air inlet alone (Eq. 25), so points that differ only in ambient share one evtms value (the rows of
    points in A); TESPy's condenser also sees the discharge superheat, which grows with the lift.
    The other panels (C-F: mass flow, discharge enthalpy, compressor power, COP) are bookkeeping
    checks: both sides evaluate the same CoolProp states, so they agree to round-off (the legend gives the
    largest relative difference); a tolerance band would be meaningless there and is not drawn.

    Returns
    -------
    (matplotlib.figure.Figure, numpy.ndarray of Axes)
    """
    errs = validation.max_relative_errors(df)
    labels = dict(validation.PARITY_QUANTITIES)
    fig, axes = _subplots(2, 3, figsize=(12.5, 7.6))
    flat = axes.ravel()
    ambients = sorted(set(df["temp_amb_celsius"])) if len(df) else []
    limited = df["limited"].to_numpy(dtype=bool) if "limited" in df else np.zeros(len(df), bool)

    def limits(ax, x, y):
        lo = float(min(x.min(), y.min())) if len(x) else 0.0
        hi = float(max(x.max(), y.max())) if len(x) else 1.0
        pad = 0.06 * (hi - lo if hi > lo else 1.0)
        line = np.linspace(lo - pad, hi + pad, 2)
        ax.set_xlim(line[0], line[1])
        ax.set_ylim(line[0], line[1])
        return line

    def by_ambient(ax, x, y, legend=True):
        for k, t_amb in enumerate(ambients):
            m = (df["temp_amb_celsius"] == t_amb).to_numpy()
            for lim, face in ((False, f"C{k}"), (True, "none")):
                mm = m & (limited == lim)
                if mm.any():
                    ax.plot(x[mm], y[mm], "o", ms=5, mec=f"C{k}", mfc=face, ls="",
                            label=(f"ambient {number(t_amb)} °C" + (", capacity-limited" if lim else ""))
                            if legend else None)

    x = df["temp_cond_celsius_tespy"].to_numpy(dtype=float)
    y = df["temp_cond_celsius_evtms"].to_numpy(dtype=float)
    dt = validation.temp_cond_difference_kelvin(df)
    ax = flat[0]
    line = limits(ax, x, y)
    ax.fill_between(line, line - band_kelvin, line + band_kelvin, color="0.88", label=f"±{band_kelvin:g} K")
    ax.plot(line, line, "k-", lw=0.8, label="1:1")
    by_ambient(ax, x, y)
    ax.set_xlabel(f"TESPy: {labels['temp_cond_celsius']}")
    ax.set_ylabel(f"evtms: {labels['temp_cond_celsius']}")
    ax.legend(loc="upper left", fontsize="x-small")
    ax.set_title("independent check: condenser model")
    ax = flat[1]
    ax.axhline(0, color="k", lw=0.8)
    by_ambient(ax, df["q_supply_watts"].to_numpy(dtype=float) / 1e3, dt.to_numpy(dtype=float), legend=False)
    ax.set_xlabel("requested heat [kW]")
    ax.set_ylabel("$T_{cond}$ evtms − TESPy [K]")
    ax.set_title("condensing-temperature difference")
    if len(dt):
        ax.text(0.03, 0.97, f"max {number(dt.abs().max(), '.1f')} K, mean {number(dt.mean(), '+.1f')} K",
                transform=ax.transAxes, ha="left", va="top", fontsize="small",
                bbox={"boxstyle": "round", "fc": "white", "ec": "0.7"})
    for ax, stem in zip(flat[2:], validation.BOOKKEEPING_QUANTITIES):
        scale = 1e3 if stem.startswith("mass_flow") else 1.0
        x = df[f"{stem}_tespy"].to_numpy(dtype=float) * scale
        y = df[f"{stem}_evtms"].to_numpy(dtype=float) * scale
        line = limits(ax, x, y)
        ax.plot(line, line, "k-", lw=0.8, label="1:1")
        ax.plot(x, y, "o", ms=4, color="C0", label=f"max rel. diff. {errs[stem]:.0e}".replace("e-", "e−"))
        ax.set_xlabel(f"TESPy: {labels[stem]}")
        ax.set_ylabel(f"evtms: {labels[stem]}")
        ax.legend(loc="upper left", fontsize="small")
        ax.set_title("bookkeeping check (round-off)")
    for ax, letter in zip(flat, "ABCDEF"):
        panel_letter(ax, letter)
    fig.suptitle("R134a heat pump against TESPy. A–B: evtms single-zone condenser vs TESPy moving-boundary "
                 "condenser (same UA); C–F: same CoolProp states on both sides", fontsize="medium")
    fig.tight_layout()
    return fig, axes


def plot_s2_scan(scan, best_q_watts: float, reference_q_watts: float, bounds_watts: tuple[float, float],
                 title: str, letter: str = "B"):
    """The S2 scan of the WHR map's verification (:func:`plot_s2_sweep` without markers, the scan's step in the legend)."""
    fig, ax = plot_s2_sweep(scan, best_q_watts=best_q_watts, reference_q_watts=reference_q_watts,
                            bounds_watts=bounds_watts, title=title)
    ax.lines[0].set_marker("")
    ax.lines[0].set_label(f"S2, {scan.q_whr_watts.diff().iloc[1]:g} W scan")
    ax.legend(loc="upper right")
    relabel_panel(ax, letter)
    return fig, ax


def plot_heat_pump_envelope(table: dict, title: str = "Heat-pump operating envelope (R134a, heating)"):
    """Heating capacity and COP against the source temperature at the compressor's minimum and maximum speed.

    ``table`` is :func:`evtms.components.heat_pump.envelope_table`; where a
    limit other than the speed sets the largest duty (suction pressure,
    pressure ratio, discharge temperature) the points are marked, and the
    source temperature below which no cycle runs is drawn as a line.
    """
    t = np.asarray(table["temp_source_celsius"])
    fig, (ax_q, ax_c) = _subplots(1, 2, figsize=(10, 4))
    markers = {1: "v", 2: "s", 3: "^", 5: "o"}
    for speed, style in (("max", "-"), ("min", "--")):
        q = np.asarray(table[f"q_heating_{speed}_speed_watts"]) / 1e3
        cop = np.asarray(table[f"cop_{speed}_speed"])
        lim = np.asarray(table[f"limit_{speed}_speed"])
        ax_q.plot(t, q, style, color="C0", label=f"{speed}imum speed")
        ax_c.plot(t, cop, style, color="C1", label=f"{speed}imum speed")
        for code, m in markers.items():
            sel = lim == code
            if sel.any():
                ax_q.plot(t[sel], q[sel], m, color="C3", ms=4, ls="none",
                          label=f"{ENVELOPE_LIMITS[code]} limit ({speed})")
                ax_c.plot(t[sel], cop[sel], m, color="C3", ms=4, ls="none")
        none = t[lim == 4]
        if none.size:
            for ax in (ax_q, ax_c):
                ax.axvline(none.max(), color="0.5", lw=0.8, ls=":")
    ax_q.set_xlabel("source temperature [°C]")
    ax_q.set_ylabel("heating capacity [kW]")
    ax_c.set_xlabel("source temperature [°C]")
    ax_c.set_ylabel("COP [-]")
    ax_q.legend(fontsize="small", loc="center right")
    ax_c.legend(fontsize="small", loc="upper left")
    panel_letter(ax_q, "A")
    panel_letter(ax_c, "B")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def plot_vehicle_comparison(df, title: str = "The cars FASTSim ships: 2×WLTC Class 3b, cold soak, no sun"):
    """Range reduction (A) and mean TMS power (B) versus ambient per car: evtms solid, FASTSim 3 thermal dashed.

    Parameters
    ----------
    df : pandas.DataFrame
        From :func:`evtms.studies.vehicles.vehicle_comparison`: one colour per
        car (in the order of its rows), solid = evtms
        (``range_reduction_percent``, ``pwr_tms_avg_watts.total``), dashed
        with open markers = FASTSim's own thermal model
        (``fastsim.range_reduction_percent``, ``fastsim.pwr_tms_avg_watts.total``,
        the HVAC's electrical power).  A car without FASTSim thermal models
        (NaN) has no dashed line.
    title : str
        Figure title.

    Returns
    -------
    tuple
        ``(fig, axes)``.
    """
    fig, axes = _subplots(1, 2, figsize=(12.5, 5.0))
    cars = list(dict.fromkeys(df["vehicle"]))
    colors = dict(zip(cars, sns_palette(max(len(cars), 1))))
    markers = dict(zip(cars, "osD^vP*X"))
    for ax, column, scale, ylabel, letter, panel in (
            (axes[0], "range_reduction_percent", 1.0, "range reduction by the TMS [%]", "A",
             "Range reduction relative to the same car without TMS"),
            (axes[1], "pwr_tms_avg_watts.total", 1e-3, "mean TMS power [kW]", "B", "Mean TMS electrical power")):
        for car in cars:
            d = df[df["vehicle"] == car].sort_values("temp_amb_celsius")
            label = str(d["label"].iloc[0]) if "label" in d else str(car)
            style = dict(color=colors[car], marker=markers[car])
            _aw_line(ax, d, column, scale, f"{label}, evtms", style, "-")
            _aw_line(ax, d, f"fastsim.{column}", scale, f"{label}, FASTSim 3 thermal", style, "--")
        _aw_axes(ax, df["temp_amb_celsius"].to_numpy(float))
        ax.set_ylabel(ylabel)
        ax.set_ylim(bottom=0.0)
        ax.set_title(panel)
        panel_letter(ax, letter)
    handles, labels = _unique_legend(axes)
    fig.suptitle(title, y=1.0)
    fig.tight_layout()
    fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.02), ncol=max(len(cars), 1),
               fontsize="small")
    return fig, axes


_MONTHS = "JFMAMJJASOND"


def plot_year_monthly(monthly, variant: str = "S0", title: str = "A typical year per climate"):
    """Monthly energy per distance (A), range reduction (B), cabin latent load (C) and defrost energy (D), one line
    per climate, from :func:`evtms.studies.year.year_campaign`'s monthly table (rows of ``variant``)."""
    d = monthly[monthly["variant"] == variant]
    climates = list(dict.fromkeys(d["climate"]))
    colors = dict(zip(climates, sns_palette(max(len(climates), 1))))
    fig, axes = _subplots(2, 2, figsize=(11.0, 7.0), sharex=True)
    panels = (("energy_kwh_per_100km", 1.0, "pack energy [kWh/100 km]", "Energy per distance", "A"),
              ("range_reduction_percent", 1.0, "range reduction by the TMS [%]", "Range reduction", "B"),
              ("load_cabin_latent_avg_watts", 1.0, "latent load while driving [W]", "Cabin latent load", "C"),
              ("energy_defrost_kwh", 1.0, "defrost energy [kWh per month]", "Outdoor-coil defrost", "D"))
    for ax, (column, scale, ylabel, panel, letter) in zip(axes.flat, panels):
        for c in climates:
            m = d[d["climate"] == c].sort_values("month")
            ax.plot(m["month"], m[column] * scale, marker="o", color=colors[c], label=c)
        ax.set_ylabel(ylabel)
        ax.set_title(panel)
        ax.set_ylim(bottom=0.0)
        ax.set_xticks(range(1, 13), list(_MONTHS))
        panel_letter(ax, letter)
    for ax in axes[1]:
        ax.set_xlabel("month")
    axes[0, 0].legend(fontsize="small")
    fig.suptitle(title, y=1.0)
    fig.tight_layout()
    return fig, axes


def plot_year_variants(annual, title: str = "What pays where: a year per climate and choice"):
    """Annual pack energy per distance (A) and range reduction (B) per climate (groups) and variant (bars), from
    :func:`evtms.studies.year.year_campaign`'s annual table; the preconditioning's grid energy is printed on its bar."""
    climates = list(dict.fromkeys(annual["climate"]))
    variants = list(dict.fromkeys(annual["variant"]))
    colors = dict(zip(variants, sns_palette(max(len(variants), 1))))
    fig, axes = _subplots(1, 2, figsize=(12.0, 4.8))
    width = 0.8 / max(len(variants), 1)
    for ax, column, ylabel, panel, letter in (
            (axes[0], "energy_kwh_per_100km", "pack energy [kWh/100 km]", "Annual energy per distance", "A"),
            (axes[1], "range_reduction_percent", "range reduction by the TMS [%]", "Annual range reduction", "B")):
        for k, v in enumerate(variants):
            rows = annual[annual["variant"] == v].set_index("climate").reindex(climates)
            x = np.arange(len(climates)) + (k - (len(variants) - 1) / 2) * width
            bars = ax.bar(x, rows[column].to_numpy(float), width, color=colors[v], label=v)
            if column == "energy_kwh_per_100km" and "energy_precondition_grid_kwh" in rows:
                for b, grid in zip(bars, rows["energy_precondition_grid_kwh"].to_numpy(float)):
                    if grid > 0:
                        ax.annotate(f"+{grid:.0f} kWh grid", (b.get_x() + b.get_width() / 2, b.get_height()),
                                    ha="center", va="bottom", fontsize="x-small", rotation=90)
        ax.set_xticks(range(len(climates)), climates)
        ax.set_ylabel(ylabel)
        ax.set_title(panel)
        ax.set_ylim(0.0, 1.3 * float(np.nanmax(annual[column].to_numpy(float))))  # room for the grid labels
        panel_letter(ax, letter)
    axes[1].legend(fontsize="small", ncol=2)
    fig.suptitle(title, y=1.0)
    fig.tight_layout()
    return fig, axes
