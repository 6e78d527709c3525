"""Figure helpers: each function returns ``(fig, ax)`` or ``(fig, axes)``.

Notebooks call these and save the figures with :func:`save`.
"""
from __future__ import annotations

from pathlib import Path


import matplotlib.pyplot as plt
import numpy as np

__all__ = ["save", "plot_powertrain", "plot_range_bars", "PAPER_COLORS"]

PAPER_COLORS = {
    "cabin": "#1f77b4",
    "battery": "#d62728",
    "motor": "#2ca02c",
    "compressor": "#1f77b4",
    "fans": "#ff7f0e",
    "pumps": "#2ca02c",
    "ptc": "#d62728",
}


def save(fig, figures_dir: str | Path, name: str, dpi: int = 130) -> Path:
    """Save ``fig`` as ``figures_dir/name.png`` and return the path."""
    figures_dir = Path(figures_dir)
    figures_dir.mkdir(parents=True, exist_ok=True)
    path = figures_dir / f"{name}.png"
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    return path


def plot_powertrain(timeseries, title: str = "Tesla Model 3 SR on 2×WLTC Class 3b (FASTSim 3)"):
    """Speed, battery power and motor power/heat over the cycle (three stacked panels)."""
    t = np.asarray(timeseries["time_seconds"])
    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    axes[0].plot(t, np.asarray(timeseries["speed_meters_per_second"]) * 3.6, color="k", lw=0.8)
    axes[0].set_ylabel("speed (km/h)")
    axes[1].plot(t, np.asarray(timeseries["pwr_battery_traction_watts"]) / 1e3, color=PAPER_COLORS["battery"], lw=0.6)
    axes[1].axhline(0, color="0.5", lw=0.5)
    axes[1].set_ylabel("battery power (kW)")
    axes[2].plot(t, np.asarray(timeseries["pwr_motor_in_watts"]) / 1e3, lw=0.6, label="electrical input $P_{mot,in}$")
    axes[2].plot(t, np.asarray(timeseries["pwr_motor_out_watts"]) / 1e3, lw=0.6, label="mechanical output $P_{mot,out}$")
    axes[2].plot(t, np.asarray(timeseries["pwr_motor_heat_watts"]) / 1e3, lw=0.8, color="k",
                 label="heat $Q_{mot}$ (Eq. 18)")
    axes[2].set_ylabel("motor power (kW)")
    axes[2].set_xlabel("time (s)")
    axes[2].legend(loc="upper left", fontsize=8, ncol=3)
    axes[0].set_title(title)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig, axes


def plot_range_bars(values: dict[str, float], reference: dict[str, float] | None = None,
                    ylabel: str = "range (miles)", title: str = ""):
    """Bar chart of ranges (evtms) with optional paper values as hatched bars next to them."""
    labels = list(values)
    x = np.arange(len(labels))
    fig, ax = plt.subplots(figsize=(1.6 + 1.4 * len(labels), 4))
    w = 0.38 if reference else 0.6
    bars = ax.bar(x - (w / 2 if reference else 0), [values[k] for k in labels], w, label="evtms", color="#4c72b0")
    for b in bars:
        ax.annotate(f"{b.get_height():.1f}", (b.get_x() + b.get_width() / 2, b.get_height()),
                    ha="center", va="bottom", fontsize=9)
    if reference:
        ref = [reference.get(k, np.nan) for k in labels]
        rb = ax.bar(x + w / 2, ref, w, label="paper", color="white", edgecolor="#dd8452", hatch="//")
        for b, v in zip(rb, ref):
            if np.isfinite(v):
                ax.annotate(f"{v:.1f}", (b.get_x() + b.get_width() / 2, v), ha="center", va="bottom", fontsize=9)
        ax.legend()
    ax.set_xticks(x, labels)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    return fig, ax


def plot_temperatures(timeseries, title: str = "", ax=None):
    """Cabin, battery and motor temperatures over time (paper Fig. 3 style)."""
    if ax is None:
        fig, ax = plt.subplots(figsize=(8, 4.2))
    else:
        fig = ax.figure
    t = np.asarray(timeseries["time_seconds"])
    ax.plot(t, timeseries["temp_cabin_celsius"], color=PAPER_COLORS["cabin"], label="cabin air")
    ax.plot(t, timeseries["temp_battery_celsius"], color=PAPER_COLORS["battery"], label="battery")
    ax.plot(t, timeseries["temp_motor_celsius"], color=PAPER_COLORS["motor"], label="motor")
    if "temp_amb_celsius" in timeseries:
        ax.plot(t, timeseries["temp_amb_celsius"], color="0.4", ls="--", lw=0.8, label="ambient")
    ax.axhline(25.0, color="0.6", ls=":", lw=0.8)
    ax.axhline(75.0, color=PAPER_COLORS["motor"], ls=":", lw=0.8)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("temperature (°C)")
    ax.set_xlim(t[0], t[-1])
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    if title:
        ax.set_title(title)
    fig.tight_layout()
    return fig, ax


CABIN_LOAD_TERMS = ("shell", "interior_mass", "occupants", "ventilation", "electronics")
CABIN_LOAD_LABELS = {"shell": "cabin shell", "interior_mass": "interior mass", "occupants": "occupants",
                     "ventilation": "ventilation", "electronics": "electronics"}


def plot_cabin_loads(loads_summer: dict, loads_winter: dict):
    """Cabin thermal load terms, values and shares (paper Fig. 4A–D).

    ``loads_*`` are the ``load_cabin_avg_watts`` summary dicts (positive = heating
    the cabin air). As in the paper, summer loads are shown as cooling loads
    (heat into the air) and the winter signs are reversed (heat the HVAC must supply).
    """
    fig, axes = plt.subplots(2, 2, figsize=(10, 7.5))
    colors = sns_palette(len(CABIN_LOAD_TERMS))
    for row, (name, loads, sign) in enumerate((("summer", loads_summer, 1.0), ("winter", loads_winter, -1.0))):
        vals = np.array([sign * loads[k] for k in CABIN_LOAD_TERMS])
        ax = axes[row, 0]
        bars = ax.bar([CABIN_LOAD_LABELS[k] for k in CABIN_LOAD_TERMS], vals, color=colors)
        for b, v in zip(bars, vals):
            ax.annotate(f"{v:.0f} W", (b.get_x() + b.get_width() / 2, max(v, 0)), ha="center", va="bottom", fontsize=8)
        ax.axhline(0, color="0.3", lw=0.6)
        ax.set_ylabel("mean load (W)" + (" (sign reversed)" if sign < 0 else ""))
        ax.set_title(f"({'AC'[row]}) {name}: values")
        ax.tick_params(axis="x", rotation=25)
        ax.grid(axis="y", alpha=0.3)
        ax = axes[row, 1]
        pos = np.clip(vals, 0, None)
        total = pos.sum()
        if total > 0:
            wedges, *_ = ax.pie(pos, colors=colors, autopct=lambda p: f"{p:.1f}%" if p > 1.5 else "",
                                startangle=90, counterclock=False, pctdistance=0.75)
            ax.legend(wedges, [CABIN_LOAD_LABELS[k] for k in CABIN_LOAD_TERMS], fontsize=7, loc="center left",
                      bbox_to_anchor=(0.95, 0.5))
        ax.set_title(f"({'BD'[row]}) {name}: share of the load")
    fig.tight_layout()
    return fig, axes


def sns_palette(n: int):
    """Seaborn's muted palette (falls back to matplotlib's cycle)."""
    try:
        import seaborn as sns

        return sns.color_palette("muted", n)
    except ImportError:  # pragma: no cover
        return [f"C{i}" for i in range(n)]


TMS_COMPONENTS = ("compressor", "fans", "pumps", "ptc")


def _stacked_bars(ax, x, values_by_component: dict, width: float, label_prefix: str = "",
                  skip_empty: bool = False, alpha: float = 1.0) -> np.ndarray:
    """Stack one bar series per component at positions ``x``; return the totals."""
    bottom = np.zeros(len(x))
    for comp, vals in values_by_component.items():
        vals = np.asarray(vals, dtype=float)
        if not skip_empty or np.any(vals > 0.5):
            ax.bar(x, vals, width, bottom=bottom, label=f"{label_prefix}{comp}", color=PAPER_COLORS[comp],
                   alpha=alpha)
        bottom += vals
    return bottom


def plot_tms_power(power_by_case: dict[str, dict], ax=None, title: str = "Mean TMS power by component"):
    """Stacked bars of the mean TMS power by component (paper Fig. 5A).

    ``power_by_case`` maps a case label to its ``pwr_tms_avg_watts`` summary dict.
    """
    if ax is None:
        fig, ax = plt.subplots(figsize=(6, 4.5))
    else:
        fig = ax.figure
    labels = list(power_by_case)
    x = np.arange(len(labels))
    bottom = _stacked_bars(ax, x, {c: [power_by_case[k].get(c, 0.0) for k in labels] for c in TMS_COMPONENTS}, 0.55)
    for i, total in enumerate(bottom):
        ax.annotate(f"{total:.0f} W", (i, total), ha="center", va="bottom", fontsize=9)
    ax.set_xticks(x, labels)
    ax.set_ylabel("mean power over the cycle (W)")
    ax.set_title(title)
    ax.legend(fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    return fig, ax


def plot_parked_validation(df, paper_start_celsius: float = 25.5, paper_end_celsius: float = 50.0):
    """Parked car in the sun: cabin air, shell and interior temperatures (paper Fig. 2B analogue).

    ``df`` is the output of :func:`evtms.parked.simulate_parked_car`. The
    paper's reported start (25.5 °C) and end (~50 °C) cabin-air values are
    marked; the measured series is not available.
    """
    hours = (np.asarray(df["time_seconds"]) / 3600.0)
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True, gridspec_kw={"height_ratios": [3, 1.3]})
    ax.plot(hours, df["temp_cabin_celsius"], color=PAPER_COLORS["cabin"], label="cabin air (evtms)")
    ax.plot(hours, df["temp_shell_celsius"], color="0.35", label="shell (evtms)")
    ax.plot(hours, df["temp_interior_celsius"], color="#8c564b", label="interior mass (evtms)")
    ax.plot(hours, df["temp_amb_celsius"], color="0.5", ls="--", lw=0.9, label="ambient (stated profile)")
    ax.scatter([hours[0], hours[-1]], [paper_start_celsius, paper_end_celsius], marker="D", s=60, color="#d62728",
               zorder=5, label="paper: reported start / end of cabin air")
    ax.set_ylabel("temperature (°C)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title("Parked car in the sun, 9:45–13:15 (clear-sky boundary, TMS off)")
    ax2.plot(hours, df["solar_direct_watts_per_square_meter"], label="direct (beam, horizontal)")
    ax2.plot(hours, df["solar_diffuse_watts_per_square_meter"], label="diffuse (horizontal)")
    ax2.set_ylabel("irradiance (W/m²)")
    ax2.set_xlabel("hours after 9:45 local time")
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=8)
    fig.tight_layout()
    return fig, (ax, ax2)


def plot_sensitivity(df, parameter: str | None = None, title: str = "", label: str | None = None,
                     axes=None, panels: str | None = None):
    """One single-factor sweep as two panels, like a row of the paper's Fig. 6.

    Left: mean TMS power by component (stacked bars) with the total and the
    shell cabin thermal load (lines; summer as cooling load, winter as heating
    load, i.e. sign reversed). Right: driving range.

    Parameters
    ----------
    df : pandas.DataFrame
        Output of :func:`evtms.sensitivity.sweep` (one row per value).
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
    parameter = parameter or df.attrs.get("parameter", df.columns[0])
    label = label or df.attrs.get("label", parameter)
    panels = panels if panels is not None else df.attrs.get("panels", "")
    if axes is None:
        fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    fig = axes[0].figure
    d = df.sort_values(parameter)
    x = d[parameter].to_numpy(float)
    width = 0.6 * (np.min(np.diff(x)) if x.size > 1 else 1.0)
    ax = axes[0]
    bottom = _stacked_bars(ax, x, {c: d[f"pwr_tms_avg_watts.{c}"].to_numpy(float) for c in TMS_COMPONENTS}, width,
                           label_prefix="TMS ", skip_empty=True, alpha=0.85)
    sign = 1.0 if d["load_cabin_avg_watts.total"].mean() >= 0 else -1.0
    kind = "cooling" if sign > 0 else "heating"
    ax.plot(x, sign * d["load_cabin_avg_watts.total"], "k-o", ms=4, label=f"cabin {kind} load, total")
    ax.plot(x, sign * d["load_cabin_avg_watts.shell"], "k--s", ms=3, lw=1, label=f"cabin {kind} load, shell")
    ax.set_xlabel(label)
    ax.set_ylabel("mean power / load (W)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", ncol=2)
    ax.set_ylim(0, 1.3 * max(bottom.max(), np.max(sign * d["load_cabin_avg_watts.total"])))
    letters = [p.strip() for p in panels.split("&")] if panels else ["", ""]
    letters += [""] * (2 - len(letters))
    pre = [f"({l}) " if l else "" for l in letters]
    ax.set_title(f"{pre[0]}{title + ': ' if title else ''}TMS power and cabin load", fontsize=10)
    ax = axes[1]
    r = d["range_miles"].to_numpy(float)
    ax.plot(x, r, "-o", color="#4c72b0", ms=5, label="range with TMS")
    for xi, ri in zip(x, r):
        ax.annotate(f"{ri:.0f}", (xi, ri), textcoords="offset points", xytext=(0, 5), ha="center", fontsize=7)
    ax.set_xlabel(label)
    ax.set_ylabel("driving range (miles)")
    span = max(r.max() - r.min(), 5.0)
    ax.set_ylim(r.min() - 0.25 * span, r.max() + 0.35 * span)
    ax.grid(alpha=0.3)
    ax.set_title(f"{pre[1]}{title + ': ' if title else ''}driving range", fontsize=10)
    if np.allclose(x, np.round(x)):
        from matplotlib.ticker import MaxNLocator

        for a in axes:
            a.xaxis.set_major_locator(MaxNLocator(integer=True))
    fig.tight_layout()
    return fig, axes


def plot_sensitivity_grid(results: dict, season: str | None = None, title: str = ""):
    """Several sweeps, one row each (panel pairs of the paper's Fig. 6).

    Parameters
    ----------
    results : dict of str to pandas.DataFrame
        Output of :func:`evtms.sensitivity.run_paper_sweeps`.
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
    fig, axes = plt.subplots(len(keys), 2, figsize=(11, 3.6 * len(keys)), squeeze=False)
    for row, key in enumerate(keys):
        df = results[key]
        plot_sensitivity(df, axes=axes[row], title=df.attrs.get("season", ""))
    if title:
        fig.suptitle(title, fontsize=12)
    fig.tight_layout()
    return fig, axes


# Waste-heat recovery (paper Fig. 7) ---------------------------------------------
HEAT_PUMP_COMPONENTS = ("compressor", "fans", "pumps")


def plot_whr_energy(power_by_case: dict[str, dict], reference_watts: dict[str, float] | None = None,
                    ax=None, title: str = "(A) Heat-pump power without battery PTC"):
    """Stacked heat-pump power by component for S0 and the optimal S1/S2, with savings (paper Fig. 7A).

    ``power_by_case`` maps a label (first = baseline) to its ``pwr_tms_avg_watts``
    summary dict; the PTC is left out as in the paper. ``reference_watts``
    (label → W) draws the paper's totals as markers.
    """
    if ax is None:
        fig, ax = plt.subplots(figsize=(6.2, 4.6))
    else:
        fig = ax.figure
    labels = list(power_by_case)
    x = np.arange(len(labels))
    bottom = _stacked_bars(ax, x, {c: [power_by_case[k].get(c, 0.0) for k in labels] for c in HEAT_PUMP_COMPONENTS},
                           0.55)
    for i, total in enumerate(bottom):
        text = f"{total:.0f} W"
        if i > 0:
            text += f"\n{-100.0 * (1.0 - total / bottom[0]):+.1f} %"
        ax.annotate(text, (i, total), ha="center", va="bottom", fontsize=9)
    if reference_watts:
        ref = [reference_watts.get(k, np.nan) for k in labels]
        ax.scatter(x + 0.36, ref, marker="D", color="k", zorder=5, label="paper total")
    ax.set_xticks(x, labels)
    ax.set_ylim(0, 1.22 * max(bottom.max(), np.nanmax(list((reference_watts or {0: 0}).values()))))
    ax.set_ylabel("mean power over the cycle (W)")
    ax.set_title(title)
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    return fig, ax


def plot_whr_range(range_by_case: dict[str, float], reference_gain_percent: dict[str, float] | None = None,
                   ax=None, title: str = "(B) Driving range with WHR"):
    """Range for S0 and the optimal S1/S2 with the gain versus the first case (paper Fig. 7B)."""
    if ax is None:
        fig, ax = plt.subplots(figsize=(5.6, 4.4))
    else:
        fig = ax.figure
    labels = list(range_by_case)
    vals = np.array([range_by_case[k] for k in labels])
    bars = ax.bar(labels, vals, color=["0.6"] + ["#4c72b0"] * (len(labels) - 1), width=0.55)
    for i, (b, v) in enumerate(zip(bars, vals)):
        text = f"{v:.1f} mi"
        if i > 0:
            text += f"\n+{v - vals[0]:.1f} mi ({100.0 * (v / vals[0] - 1.0):+.1f} %)"
            if reference_gain_percent and labels[i] in reference_gain_percent:
                text += f"\npaper {reference_gain_percent[labels[i]]:+.1f} %"
        ax.annotate(text, (b.get_x() + b.get_width() / 2, v), ha="center", va="bottom", fontsize=8)
    lo = vals.min()
    ax.set_ylim(lo - 0.06 * lo, vals.max() + 0.05 * lo)
    ax.set_ylabel("range (miles)")
    ax.set_title(title)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    return fig, ax


def plot_s2_sweep(sweep, best_q_watts: float | None = None, reference_q_watts: float | None = None,
                  ax=None, title: str = "(C) S2: heat-pump power versus recovery heat"):
    """Mean heat-pump power versus Q_whr with the optimum marked (paper Fig. 7C).

    ``sweep`` is the DataFrame of :func:`evtms.optimize.s2_sweep`.
    """
    if ax is None:
        fig, ax = plt.subplots(figsize=(6.2, 4.2))
    else:
        fig = ax.figure
    q = np.asarray(sweep["q_whr_watts"])
    p = np.asarray(sweep["pwr_heat_pump_avg_watts"])
    ax.plot(q, p, "o-", color=PAPER_COLORS["compressor"], ms=4, label="S2 (evtms)")
    if "pwr_heat_pump_s0_watts" in sweep.attrs:
        ax.axhline(sweep.attrs["pwr_heat_pump_s0_watts"], color="0.4", ls="--", lw=0.9, label="S0 (no recovery)")
    if best_q_watts is not None:
        ax.axvline(best_q_watts, color="#d62728", lw=1.0)
        ax.scatter([best_q_watts], [np.interp(best_q_watts, q, p)], marker="*", s=160, color="#d62728", zorder=5,
                   label=f"GA optimum {best_q_watts:.0f} W")
    if reference_q_watts is not None:
        ax.axvline(reference_q_watts, color="k", ls=":", lw=1.0, label=f"paper optimum {reference_q_watts:.1f} W")
    ax.set_xlabel("recovery heat $Q_{whr}$ (W)")
    ax.set_ylabel("mean heat-pump power (W)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig, ax


def plot_best_parameters(best, title: str = "(D) Best WHR parameters versus ambient"):
    """Optimal T_on/T_off (S1), Q_whr (S2) and heat-pump power versus ambient (paper Fig. 7D).

    ``best`` is the DataFrame of :func:`evtms.optimize.optimize_over_ambients`.
    """
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    s1 = best[best["strategy"] == "S1"].sort_values("temp_amb_celsius")
    s2 = best[best["strategy"] == "S2"].sort_values("temp_amb_celsius")
    ax = axes[0]
    ax.plot(s1["temp_amb_celsius"], s1["temp_whr_on_celsius"], "o-", color="#d62728", label="$T_{on}$")
    ax.plot(s1["temp_amb_celsius"], s1["temp_whr_off_celsius"], "s-", color="#1f77b4", label="$T_{off}$")
    ax.set_ylabel("S1 threshold (°C)")
    ax.set_title("S1 thresholds")
    ax = axes[1]
    ax.plot(s2["temp_amb_celsius"], s2["q_whr_watts"], "o-", color=PAPER_COLORS["motor"], label="$Q_{whr}$")
    if "q_whr_bounds_watts" in best.attrs:
        ax.set_ylim(*best.attrs["q_whr_bounds_watts"])
    ax.set_ylabel("S2 recovery heat (W)")
    ax.set_title("S2 recovery heat")
    ax = axes[2]
    ref = best.drop_duplicates("temp_amb_celsius").sort_values("temp_amb_celsius")
    ax.plot(ref["temp_amb_celsius"], ref["pwr_heat_pump_s0_watts"], "k--o", ms=4, label="S0")
    for name, df, color in (("S1", s1, "#d62728"), ("S2", s2, PAPER_COLORS["motor"])):
        ax.plot(df["temp_amb_celsius"], df["pwr_heat_pump_best_watts"], "o-", color=color, label=f"{name} optimum")
    ax.set_ylabel("mean heat-pump power (W)")
    ax.set_title("Heat-pump power")
    for ax in axes:
        ax.set_xlabel("ambient temperature (°C)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    return fig, axes


def plot_ga_convergence(generations_by_case: dict, title: str = "GA convergence"):
    """Minimum and mean penalised objective per generation, one panel per case.

    ``generations_by_case`` maps a label to ``WHRResult.generations``.
    """
    n = len(generations_by_case)
    fig, axes = plt.subplots(1, n, figsize=(4.6 * n, 3.8), squeeze=False)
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
        ax.set_title(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_ylabel("penalised mean heat-pump power $\\hat J$ (W)")
    fig.suptitle(title)
    fig.tight_layout()
    return fig, axes
