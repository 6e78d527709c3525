"""R134a properties and the simple vapour-compression cycle.

The heat pump of the paper (section "Heat pump system") is a single-stage
R134a cycle: compressor, condenser, electronic expansion valve, evaporator.
This module provides

* :func:`cycle_point` - one exact cycle state evaluated with CoolProp's
  low-level interface (``AbstractState("HEOS", "R134a")``);
* :class:`CycleTable` - the same specific quantities precomputed on a
  (T_evap, T_cond) grid and interpolated bilinearly by compiled lookups
  (:func:`table_raw`, :func:`table_t_sat`), for the per-time-step solver of
  :mod:`evtms.components.heat_pump`;
* :func:`default_table` - the default table, built from CoolProp once and
  cached on disk, so that a tabulated run never imports CoolProp;
* :func:`raw_properties`, :func:`saturation_temperature`, :func:`discharge_temperature` - the
  property evaluations of the heat-pump solver, from the table or (``exact``) from CoolProp at
  every call; the solver is the same source either way, compiled for the path
  (:func:`property_path`) it is given.

Temperatures passed in are saturation temperatures in degrees Celsius; all
returned quantities are SI (Pa, J/kg, kg/m3).  The cycle follows Eqs. (22),
(25) and (26) of the paper: suction state = evaporator outlet at the
evaporating pressure with superheat, discharge state from isentropic
compression corrected with the isentropic efficiency, liquid state =
condenser outlet at the condensing pressure with subcooling, isenthalpic
expansion valve.  Pressure drops in heat exchangers and lines are neglected.

CoolProp is imported on first use only (exact path, table building,
validation).  Each thread has its own ``AbstractState``, so exact runs in
threads do not share state.
"""
from __future__ import annotations

import contextlib
import functools
import hashlib
import math
import os
import tempfile
import threading
import zipfile
from importlib import metadata
from typing import NamedTuple

import numba
import numpy as np

from evtms.core.jit import cache_dir, compiled_overload, njit, referenced_type
from evtms.core.interpolation import search_sorted_right
from evtms.components.fluids import KELVIN
from evtms.core.parameters import ParameterError, check_range

__all__ = [
    "FLUID",
    "T_TRIPLE_CELSIUS",
    "T_CRITICAL_CELSIUS",
    "P_TRIPLE_PASCAL",
    "P_CRITICAL_PASCAL",
    "cycle_point",
    "CyclePoint",
    "CycleTable",
    "TableArrays",
    "default_table",
    "TableProperties",
    "ExactProperties",
    "property_path",
    "raw_properties",
    "saturation_temperature",
    "saturation_temperature_at_least",
    "saturation_temperature_at_most",
    "table_raw",
    "table_t_sat",
    "table_t_sat_at_least",
    "table_t_sat_at_most",
    "table_discharge_temperature",
    "discharge_temperature",
]

FLUID = "R134a"

# Validated input ranges of cycle_point (saturation temperatures, degC).
# The lower limit keeps the suction density above ~0.5 kg/m3, the upper one
# keeps the condenser subcritical with margin for desuperheating.
T_SAT_MIN_CELSIUS = -70.0
T_SAT_MAX_CELSIUS = 95.0

_LOCAL = threading.local()


def _coolprop():
    import CoolProp

    return CoolProp


def _state():
    """This thread's CoolProp ``AbstractState`` for R134a."""
    a = getattr(_LOCAL, "state", None)
    if a is None:
        a = _LOCAL.state = _coolprop().AbstractState("HEOS", FLUID)
    return a


@functools.lru_cache(maxsize=1)
def _fluid_limits():
    cp = _coolprop()
    a = cp.AbstractState("HEOS", FLUID)
    t_tr, t_cr, p_cr = a.Ttriple(), a.T_critical(), a.p_critical()
    a.update(cp.QT_INPUTS, 0.0, t_tr)
    return {"T_TRIPLE_CELSIUS": t_tr - KELVIN, "T_CRITICAL_CELSIUS": t_cr - KELVIN,
            "P_CRITICAL_PASCAL": p_cr, "P_TRIPLE_PASCAL": a.p()}


def __getattr__(name):
    """Triple and critical point constants, read from CoolProp on first access."""
    if name in ("T_TRIPLE_CELSIUS", "T_CRITICAL_CELSIUS", "P_CRITICAL_PASCAL", "P_TRIPLE_PASCAL"):
        return _fluid_limits()[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _suction(a, t_evap_c: float, superheat_k: float):
    """(p_evap, h, s, rho) of the evaporator outlet / compressor inlet."""
    t_e = t_evap_c + KELVIN
    a.update(_coolprop().QT_INPUTS, 1.0, t_e)
    p_e = a.p()
    if superheat_k > 1e-9:
        a.update(_coolprop().PT_INPUTS, p_e, t_e + superheat_k)
    return p_e, a.hmass(), a.smass(), a.rhomass()


def _liquid(a, t_cond_c: float, subcool_k: float):
    """(p_cond, h) of the condenser outlet / valve inlet."""
    t_c = t_cond_c + KELVIN
    a.update(_coolprop().QT_INPUTS, 0.0, t_c)
    p_c = a.p()
    if subcool_k > 1e-9:
        a.update(_coolprop().PT_INPUTS, p_c, t_c - subcool_k)
    return p_c, a.hmass()


def _isentropic_h(a, p_out: float, s_in: float) -> float:
    a.update(_coolprop().PSmass_INPUTS, p_out, s_in)
    return a.hmass()


def _validate(t_evap_c, t_cond_c, superheat_k, subcool_k, eta_is):
    te = check_range("t_evap_c", t_evap_c, T_SAT_MIN_CELSIUS, T_SAT_MAX_CELSIUS - 1.0, "degC")
    tc = check_range("t_cond_c", t_cond_c, T_SAT_MIN_CELSIUS + 1.0, T_SAT_MAX_CELSIUS, "degC")
    if not tc > te:
        raise ParameterError(f"t_cond_c = {t_cond_c} must exceed t_evap_c = {t_evap_c} degC")
    sh = check_range("superheat_k", superheat_k, 0.0, 30.0, "K")
    sc = check_range("subcool_k", subcool_k, 0.0, 30.0, "K")
    if tc - sc < T_SAT_MIN_CELSIUS:
        raise ParameterError(f"subcool_k = {subcool_k} puts the liquid below {T_SAT_MIN_CELSIUS:g} degC")
    eta = check_range("eta_is", eta_is, 0.05, 1.0)
    return te, tc, sh, sc, eta


def cycle_point(
    t_evap_c: float,
    t_cond_c: float,
    superheat_k: float = 5.0,
    subcool_k: float = 5.0,
    eta_is: float = 0.7,
) -> dict:
    """Exact state of the single-stage R134a cycle (CoolProp HEOS).

    Parameters
    ----------
    t_evap_c, t_cond_c : float
        Evaporating and condensing saturation temperatures, degC.
        ``t_cond_c`` must exceed ``t_evap_c``.
    superheat_k : float
        Superheat at the evaporator outlet, K (paper: 5 K).
    subcool_k : float
        Subcooling at the condenser outlet, K (paper: 5 K).
    eta_is : float
        Compressor isentropic efficiency, Eq. (22).

    Returns
    -------
    dict
        ``p_evap_pa, p_cond_pa, pressure_ratio, h_suction_j_per_kg,
        h_discharge_isentropic_j_per_kg, h_discharge_j_per_kg,
        h_liquid_j_per_kg, rho_suction_kg_per_m3, t_discharge_c,
        q_evap_j_per_kg, q_cond_j_per_kg, w_comp_j_per_kg, cop_heating,
        cop_cooling``.  Specific work follows Eq. (22),
        ``w = (h_out,s - h_in) / eta_is``; the valve is isenthalpic, so
        ``q_evap = h_suction - h_liquid`` (Eq. 26) and
        ``q_cond = h_discharge - h_liquid`` (Eq. 25).

    Raises
    ------
    ParameterError
        If an input is outside its valid range.
    """
    te, tc, sh, sc, eta = _validate(t_evap_c, t_cond_c, superheat_k, subcool_k, eta_is)
    a = _state()
    p_e, h_suc, s_suc, rho_suc = _suction(a, te, sh)
    p_c, h_liq = _liquid(a, tc, sc)
    h_is = _isentropic_h(a, p_c, s_suc)
    h_dis = h_suc + (h_is - h_suc) / eta
    a.update(_coolprop().HmassP_INPUTS, h_dis, p_c)
    t_dis = a.T() - KELVIN
    q_e = h_suc - h_liq
    q_c = h_dis - h_liq
    w = h_dis - h_suc
    return {
        "t_evap_c": te,
        "t_cond_c": tc,
        "p_evap_pa": p_e,
        "p_cond_pa": p_c,
        "pressure_ratio": p_c / p_e,
        "h_suction_j_per_kg": h_suc,
        "h_discharge_isentropic_j_per_kg": h_is,
        "h_discharge_j_per_kg": h_dis,
        "h_liquid_j_per_kg": h_liq,
        "rho_suction_kg_per_m3": rho_suc,
        "t_discharge_c": t_dis,
        "q_evap_j_per_kg": q_e,
        "q_cond_j_per_kg": q_c,
        "w_comp_j_per_kg": w,
        "cop_heating": q_c / w,
        "cop_cooling": q_e / w,
    }


class CyclePoint(NamedTuple):
    """Interpolated cycle quantities returned by :meth:`CycleTable.point` (SI)."""

    p_evap_pa: float
    p_cond_pa: float
    h_suction_j_per_kg: float
    h_discharge_j_per_kg: float
    h_liquid_j_per_kg: float
    rho_suction_kg_per_m3: float
    q_evap_j_per_kg: float
    q_cond_j_per_kg: float
    w_comp_j_per_kg: float


class TableArrays(NamedTuple):
    """The arrays of a :class:`CycleTable`, as passed to the compiled lookups.

    1-D quantities depend on one saturation temperature only (suction
    state on the evaporating grid, liquid state on the condensing grid);
    ``dh_isentropic[i, j]`` is the isentropic enthalpy rise of Eq. (22) from
    suction state ``i`` to condensing pressure ``j``; ``sat_lnp`` is
    ``ln p_sat`` on ``sat_t`` (degC, uniform with spacing ``1 / inv_step``) for the inverse saturation lookup
    and ``sat_p`` its ``p_sat`` (:func:`table_t_sat_at_least`);
    ``t_discharge_isentropic[i, j]`` and ``t_discharge_half[i, j]`` (degC)
    are the discharge temperatures at the condensing pressure for
    ``eta_is = 1`` and ``eta_is = 0.5`` (:func:`table_discharge_temperature`).
    """

    t_evap_min_c: float
    t_cond_min_c: float
    inv_step: float
    p_evap: np.ndarray
    h_suction: np.ndarray
    rho_suction: np.ndarray
    p_cond: np.ndarray
    h_liquid: np.ndarray
    dh_isentropic: np.ndarray
    sat_t: np.ndarray
    sat_lnp: np.ndarray
    sat_p: np.ndarray
    t_discharge_isentropic: np.ndarray
    t_discharge_half: np.ndarray


@njit
def _locate(t, t0, inv, n):
    """Cell index and fraction of ``t`` on a uniform grid, clamped to its edges."""
    x = (t - t0) * inv
    if x <= 0.0:
        return 0, 0.0
    i = int(x)
    if i >= n - 1:
        return n - 2, 1.0
    return i, x - i


@njit(inline="always")
def table_raw(tab, t_evap_c, t_cond_c):
    """(p_evap, p_cond, h_suction, h_liquid, rho_suction, dh_isentropic) from the table, SI.

    ``dh_isentropic = h_out,s - h_in`` of Eq. (22); efficiency-free, so the
    caller can iterate on the compressor efficiency without a new lookup.
    Bilinear interpolation; out-of-grid arguments are clamped to the edge.
    """
    i, u = _locate(t_evap_c, tab.t_evap_min_c, tab.inv_step, tab.p_evap.shape[0])
    j, v = _locate(t_cond_c, tab.t_cond_min_c, tab.inv_step, tab.p_cond.shape[0])
    pe, hs, rs = tab.p_evap, tab.h_suction, tab.rho_suction
    pc, hl = tab.p_cond, tab.h_liquid
    d = tab.dh_isentropic
    a0 = d[i, j] + v * (d[i, j + 1] - d[i, j])
    a1 = d[i + 1, j] + v * (d[i + 1, j + 1] - d[i + 1, j])
    return (pe[i] + u * (pe[i + 1] - pe[i]),
            pc[j] + v * (pc[j + 1] - pc[j]),
            hs[i] + u * (hs[i + 1] - hs[i]),
            hl[j] + v * (hl[j + 1] - hl[j]),
            rs[i] + u * (rs[i + 1] - rs[i]),
            a0 + u * (a1 - a0))


@njit
def table_t_sat(tab, p_pa):
    """Saturation temperature (degC) at pressure ``p_pa`` from the table, clamped to it."""
    lnp = math.log(p_pa)
    y = tab.sat_lnp
    t = tab.sat_t
    k = search_sorted_right(y, lnp) - 1
    if k < 0:
        return t[0]
    if k >= y.shape[0] - 1:
        return t[-1]
    return t[k] + (lnp - y[k]) * (t[k + 1] - t[k]) / (y[k + 1] - y[k])


#: Relative margin of :func:`table_t_sat_at_least` / :func:`table_t_sat_at_most` on a pressure: far above the
#: round-off of the bounds and of the lookup's logarithm (1e-16), far below any pressure difference that matters.
_PRESSURE_MARGIN = 1e-12


@njit
def table_t_sat_at_least(tab, p_pa, t_c):
    """True if :func:`table_t_sat` of ``p_pa`` is certainly at least ``t_c`` (degC), found without its logarithm
    and search; False if not known.

    On the cell ``k`` of the (uniform) saturation grid that holds ``t_c``, the lookup interpolates ``ln p``
    linearly, so the pressure whose lookup is exactly ``t_c`` is the weighted geometric mean of the cell's end
    pressures; their arithmetic mean (the chord) is at least that.  ``p_pa`` at or above the chord (with a
    relative margin for round-off) therefore looks up at or above ``t_c``.  Below the grid every lookup is (its
    lowest temperature is above ``t_c``); above it none is.
    """
    x = (t_c - tab.sat_t[0]) * tab.inv_step
    if x < 0.0:
        return True
    if not x < tab.sat_p.shape[0] - 1.0:
        return False
    k = int(x)
    u = x - k
    chord = tab.sat_p[k] + u * (tab.sat_p[k + 1] - tab.sat_p[k])
    return p_pa >= chord * (1.0 + _PRESSURE_MARGIN)


@njit
def table_t_sat_at_most(tab, p_pa, t_c):
    """True if :func:`table_t_sat` of ``p_pa`` is certainly at most ``t_c`` (degC), found without its logarithm
    and search; False if not known.

    The mirror of :func:`table_t_sat_at_least`: the harmonic mean of the cell's end pressures is at most their
    geometric mean, so ``p_pa`` at or below it (less a relative margin) looks up at or below ``t_c``.  Above the
    grid every lookup is; below it none is.
    """
    x = (t_c - tab.sat_t[0]) * tab.inv_step
    if not x >= 0.0:
        return False
    if x >= tab.sat_p.shape[0] - 1.0:
        return True
    k = int(x)
    u = x - k
    harmonic = 1.0 / ((1.0 - u) / tab.sat_p[k] + u / tab.sat_p[k + 1])
    return p_pa <= harmonic * (1.0 - _PRESSURE_MARGIN)


@njit(inline="always")
def table_discharge_temperature(tab, t_evap_c, t_cond_c, eta_is):
    """Compressor discharge temperature (degC) for isentropic efficiency ``eta_is``, from the table.

    The discharge enthalpy is ``h_in + dh_s / eta_is`` (Eq. 22); the
    temperature at the condensing pressure is interpolated linearly in
    enthalpy between the tabulated states for ``eta_is = 1`` and
    ``eta_is = 0.5`` (the secant of ``T(h)`` on the superheated isobar over
    the compressor's range, within ~2 K of CoolProp for ``eta_is`` 0.3-1).
    """
    i, u = _locate(t_evap_c, tab.t_evap_min_c, tab.inv_step, tab.p_evap.shape[0])
    j, v = _locate(t_cond_c, tab.t_cond_min_c, tab.inv_step, tab.p_cond.shape[0])
    a = tab.t_discharge_isentropic
    b = tab.t_discharge_half
    a0 = a[i, j] + v * (a[i, j + 1] - a[i, j])
    a1 = a[i + 1, j] + v * (a[i + 1, j + 1] - a[i + 1, j])
    b0 = b[i, j] + v * (b[i, j + 1] - b[i, j])
    b1 = b[i + 1, j] + v * (b[i + 1, j + 1] - b[i + 1, j])
    t_is = a0 + u * (a1 - a0)
    t_half = b0 + u * (b1 - b0)
    return t_is + (t_half - t_is) * (1.0 / eta_is - 1.0)


class TableProperties(NamedTuple):
    """The solver's refrigerant properties come from the table (:func:`property_path`)."""

    exact: bool


class ExactProperties(NamedTuple):
    """The solver's refrigerant properties come from CoolProp at every call (:func:`property_path`)."""

    exact: bool


def property_path(exact: bool) -> TableProperties | ExactProperties:
    """The ``path`` argument of the solver's property evaluations: the table, or CoolProp when ``exact``.

    The two are of different types, so compiled code picks the evaluation when it is compiled: the
    tabulated solver carries no branch to CoolProp and its lookups inline."""
    return ExactProperties(True) if exact else TableProperties(False)


def discharge_temperature(tab, path, superheat_k, subcool_k, t_evap_c, t_cond_c, eta_is):
    """Solver discharge temperature (degC): :func:`table_discharge_temperature`, or CoolProp on the exact
    ``path`` (:func:`property_path`)."""
    if path.exact:
        return _t_discharge_exact(t_evap_c, t_cond_c, superheat_k, eta_is)
    return table_discharge_temperature(tab, t_evap_c, t_cond_c, eta_is)


def raw_properties(tab, path, superheat_k, subcool_k, t_evap_c, t_cond_c):
    """Solver property evaluation: :func:`table_raw`, or CoolProp on the exact ``path`` (:func:`property_path`)."""
    if path.exact:
        return _raw_exact(t_evap_c, t_cond_c, superheat_k, subcool_k)
    return table_raw(tab, t_evap_c, t_cond_c)


def saturation_temperature(tab, path, p_pa):
    """Solver saturation temperature (degC): :func:`table_t_sat`, or CoolProp on the exact ``path``
    (:func:`property_path`)."""
    if path.exact:
        return _t_sat_exact(p_pa)
    return table_t_sat(tab, p_pa)


def saturation_temperature_at_least(tab, path, p_pa, t_c):
    """True if the solver's saturation temperature at ``p_pa`` (:func:`saturation_temperature`) is certainly at
    least ``t_c`` (degC) without computing it: :func:`table_t_sat_at_least` on the table path, never on the exact
    path (False: compute it)."""
    if path.exact:
        return False
    return table_t_sat_at_least(tab, p_pa, t_c)


def saturation_temperature_at_most(tab, path, p_pa, t_c):
    """True if the solver's saturation temperature at ``p_pa`` is certainly at most ``t_c`` (degC) without
    computing it: :func:`table_t_sat_at_most` on the table path, never on the exact path."""
    if path.exact:
        return False
    return table_t_sat_at_most(tab, p_pa, t_c)


def _is_exact(path) -> bool | None:
    cls = getattr(referenced_type(path), "instance_class", None)
    return True if cls is ExactProperties else False if cls is TableProperties else None


@compiled_overload(discharge_temperature)
def _discharge_temperature_compiled(tab, path, superheat_k, subcool_k, t_evap_c, t_cond_c, eta_is):
    exact = _is_exact(path)
    if exact is None:
        return None
    if exact:
        return lambda tab, path, superheat_k, subcool_k, t_evap_c, t_cond_c, eta_is: _discharge_objmode(
            t_evap_c, t_cond_c, superheat_k, eta_is)
    return lambda tab, path, superheat_k, subcool_k, t_evap_c, t_cond_c, eta_is: table_discharge_temperature(
        tab, t_evap_c, t_cond_c, eta_is)


@compiled_overload(raw_properties)
def _raw_properties_compiled(tab, path, superheat_k, subcool_k, t_evap_c, t_cond_c):
    exact = _is_exact(path)
    if exact is None:
        return None
    if exact:
        return lambda tab, path, superheat_k, subcool_k, t_evap_c, t_cond_c: _raw_objmode(
            t_evap_c, t_cond_c, superheat_k, subcool_k)
    return lambda tab, path, superheat_k, subcool_k, t_evap_c, t_cond_c: table_raw(tab, t_evap_c, t_cond_c)


@compiled_overload(saturation_temperature)
def _saturation_temperature_compiled(tab, path, p_pa):
    exact = _is_exact(path)
    if exact is None:
        return None
    if exact:
        return lambda tab, path, p_pa: _t_sat_objmode(p_pa)
    return lambda tab, path, p_pa: table_t_sat(tab, p_pa)


@compiled_overload(saturation_temperature_at_least)
def _saturation_temperature_at_least_compiled(tab, path, p_pa, t_c):
    exact = _is_exact(path)
    if exact is None:
        return None
    if exact:
        return lambda tab, path, p_pa, t_c: False
    return lambda tab, path, p_pa, t_c: table_t_sat_at_least(tab, p_pa, t_c)


@compiled_overload(saturation_temperature_at_most)
def _saturation_temperature_at_most_compiled(tab, path, p_pa, t_c):
    exact = _is_exact(path)
    if exact is None:
        return None
    if exact:
        return lambda tab, path, p_pa, t_c: False
    return lambda tab, path, p_pa, t_c: table_t_sat_at_most(tab, p_pa, t_c)


@njit
def _discharge_objmode(t_evap_c, t_cond_c, superheat_k, eta_is):
    with numba.objmode(t="float64"):
        t = _t_discharge_exact(t_evap_c, t_cond_c, superheat_k, eta_is)
    return t


@njit
def _raw_objmode(t_evap_c, t_cond_c, superheat_k, subcool_k):
    with numba.objmode(pe="float64", pc="float64", hs="float64", hl="float64", rho="float64", dh="float64"):
        pe, pc, hs, hl, rho, dh = _raw_exact(t_evap_c, t_cond_c, superheat_k, subcool_k)
    return pe, pc, hs, hl, rho, dh


@njit
def _t_sat_objmode(p_pa):
    with numba.objmode(t="float64"):
        t = _t_sat_exact(p_pa)
    return t


#: Version of the on-disk table format; part of the cache key.
_TABLE_FORMAT = 3


class CycleTable:
    """Precomputed R134a cycle quantities on a (T_evap, T_cond) grid.

    Quantities that depend on one saturation temperature only (suction
    enthalpy and density, evaporating pressure; liquid enthalpy, condensing
    pressure) are stored as 1-D arrays; the isentropic enthalpy rise
    ``h_out,s - h_in`` of Eq. (22) is stored on the 2-D grid.  The discharge
    enthalpy for any isentropic efficiency follows as
    ``h_in + (h_out,s - h_in) / eta_is``, so one table serves all
    compressor operating points.

    The arrays are computed with CoolProp once and stored in
    :func:`cache_dir` (keyed by grid, superheat, subcooling and the CoolProp
    version); later processes load them without importing CoolProp.
    Lookups are compiled (:func:`table_raw`, :func:`table_t_sat`);
    out-of-grid arguments are clamped to the grid edge.

    Parameters
    ----------
    t_evap_min_c, t_evap_max_c, t_cond_min_c, t_cond_max_c : float
        Grid limits, degC (default -40...30 and 0...80).
    step_k : float
        Grid spacing, K (default 1 K).
    superheat_k, subcool_k : float
        Superheat and subcooling the table is built for (paper: 5 K each).
    use_cache : bool
        Read and write the on-disk cache (default True).
    """

    def __init__(
        self,
        t_evap_min_c: float = -40.0,
        t_evap_max_c: float = 30.0,
        t_cond_min_c: float = 0.0,
        t_cond_max_c: float = 80.0,
        step_k: float = 1.0,
        superheat_k: float = 5.0,
        subcool_k: float = 5.0,
        use_cache: bool = True,
    ) -> None:
        check_range("step_k", step_k, 0.05, 10.0, "K")
        check_range("t_evap_min_c", t_evap_min_c, T_SAT_MIN_CELSIUS, T_SAT_MAX_CELSIUS, "degC")
        check_range("t_evap_max_c", t_evap_max_c, t_evap_min_c + step_k, T_SAT_MAX_CELSIUS, "degC")
        check_range("t_cond_min_c", t_cond_min_c, T_SAT_MIN_CELSIUS + 1.0, T_SAT_MAX_CELSIUS, "degC")
        check_range("t_cond_max_c", t_cond_max_c, t_cond_min_c + step_k, T_SAT_MAX_CELSIUS, "degC")
        check_range("superheat_k", superheat_k, 0.0, 30.0, "K")
        check_range("subcool_k", subcool_k, 0.0, 30.0, "K")
        self.superheat_k = float(superheat_k)
        self.subcool_k = float(subcool_k)
        self.step_k = float(step_k)
        ne = int(round((t_evap_max_c - t_evap_min_c) / step_k)) + 1
        nc = int(round((t_cond_max_c - t_cond_min_c) / step_k)) + 1
        self.t_evap_c = [t_evap_min_c + i * step_k for i in range(ne)]
        self.t_cond_c = [t_cond_min_c + j * step_k for j in range(nc)]
        self.t_evap_min_c = self.t_evap_c[0]
        self.t_evap_max_c = self.t_evap_c[-1]
        self.t_cond_min_c = self.t_cond_c[0]
        self.t_cond_max_c = self.t_cond_c[-1]
        t_lo = min(self.t_evap_min_c, self.t_cond_min_c)
        t_hi = max(self.t_evap_max_c, self.t_cond_max_c)
        ns = int(round((t_hi - t_lo) / step_k)) + 1
        self._sat_t = [t_lo + k * step_k for k in range(ns)]
        key = (f"r134a-table-v{_TABLE_FORMAT}-{t_evap_min_c:g}-{t_evap_max_c:g}-{t_cond_min_c:g}-{t_cond_max_c:g}"
               f"-{step_k:g}-sh{superheat_k:g}-sc{subcool_k:g}-coolprop{_coolprop_version()}")
        self.cache_path = cache_dir() / f"{hashlib.sha256(key.encode()).hexdigest()[:16]}.npz"
        data = self._load() if use_cache else None
        if data is None:
            data = self._build()
            if use_cache:
                self._save(data)
        (self.p_evap, self.h_suc, self.rho_suc, self.p_cond, self.h_liq, self.dh_is, self._sat_lnp,
         self.t_dis_is, self.t_dis_half) = data
        self.arrays = TableArrays(float(self.t_evap_min_c), float(self.t_cond_min_c), 1.0 / self.step_k,
                                  self.p_evap, self.h_suc, self.rho_suc, self.p_cond, self.h_liq, self.dh_is,
                                  np.asarray(self._sat_t, dtype=float), self._sat_lnp, np.exp(self._sat_lnp),
                                  self.t_dis_is, self.t_dis_half)

    _NAMES = ("p_evap", "h_suction", "rho_suction", "p_cond", "h_liquid", "dh_isentropic", "sat_lnp",
              "t_discharge_isentropic", "t_discharge_half")

    def _build(self):
        a = _state()
        suction = [_suction(a, te, self.superheat_k) for te in self.t_evap_c]
        liquid = [_liquid(a, tc, self.subcool_k) for tc in self.t_cond_c]
        p_cond = np.array([x[0] for x in liquid])
        # dh_is[i, j]: isentropic enthalpy rise from suction state i to p_cond j.
        # Where t_cond <= t_evap this is an (unused) expansion, kept so the
        # interpolation stencil near the diagonal stays well defined.
        dh = np.array([[_isentropic_h(a, pc, s) - h for pc in p_cond] for (_, h, s, _) in suction])
        lnp = []
        for t in self._sat_t:
            a.update(_coolprop().QT_INPUTS, 1.0, t + KELVIN)
            lnp.append(math.log(a.p()))
        # discharge temperatures at eta_is = 1 and 0.5 (only where the condensing pressure is above the suction's)
        t_is = np.zeros_like(dh)
        t_half = np.zeros_like(dh)
        for i, (_, h, _, _) in enumerate(suction):
            for j, pc in enumerate(p_cond):
                d = max(dh[i, j], 0.0)
                t_is[i, j] = _temperature_ph(a, h + d, pc)
                t_half[i, j] = _temperature_ph(a, h + 2.0 * d, pc)
        return (np.array([x[0] for x in suction]), np.array([x[1] for x in suction]),
                np.array([x[3] for x in suction]), p_cond, np.array([x[1] for x in liquid]), dh, np.array(lnp),
                t_is, t_half)

    def _load(self):
        try:
            with open(self.cache_path, "rb") as fh, np.load(fh) as z:  # our handle: closed also when np.load fails
                data = tuple(np.ascontiguousarray(z[k], dtype=float) for k in self._NAMES)
        except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile):  # absent, truncated or corrupt: rebuilt
            return None
        if data[0].shape != (len(self.t_evap_c),) or data[5].shape != (len(self.t_evap_c), len(self.t_cond_c)):
            return None
        return data

    def _save(self, data) -> None:
        try:
            self.cache_path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=self.cache_path.parent, suffix=".npz.tmp")
        except OSError:
            return  # an unwritable cache only costs the rebuild next time
        try:
            with os.fdopen(fd, "wb") as f:
                np.savez(f, **dict(zip(self._NAMES, data)))
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, self.cache_path)
        except OSError:  # a full disk: no half-written table left behind
            with contextlib.suppress(OSError):
                os.unlink(tmp)

    # ------------------------------------------------------------------ #
    def evap_side(self, t_evap_c: float):
        """(p_evap_pa, h_suction_j_per_kg, rho_suction_kg_per_m3) at ``t_evap_c``."""
        r = table_raw(self.arrays, float(t_evap_c), self.t_cond_min_c)
        return r[0], r[2], r[4]

    def point(self, t_evap_c: float, t_cond_c: float, eta_is: float = 0.7) -> CyclePoint:
        """Interpolated cycle quantities at (``t_evap_c``, ``t_cond_c``) for ``eta_is``.

        Same definitions as :func:`cycle_point` (Eq. 22 for the work,
        isenthalpic valve).  No argument validation.
        """
        p_e, p_c, h_suc, h_liq, rho, dh = table_raw(self.arrays, float(t_evap_c), float(t_cond_c))
        w = dh / eta_is
        h_dis = h_suc + w
        return CyclePoint(p_e, p_c, h_suc, h_dis, h_liq, rho, h_suc - h_liq, h_dis - h_liq, w)

    def raw(self, t_evap_c: float, t_cond_c: float):
        """(p_evap, p_cond, h_suction, h_liquid, rho_suction, dh_isentropic), SI (see :func:`table_raw`)."""
        return table_raw(self.arrays, float(t_evap_c), float(t_cond_c))

    def t_sat_c(self, p_pa: float) -> float:
        """Saturation temperature (degC) at pressure ``p_pa``, clamped to the table."""
        return table_t_sat(self.arrays, float(p_pa))

    def contains(self, t_evap_c: float, t_cond_c: float) -> bool:
        """True if the point lies inside the tabulated grid."""
        return (
            self.t_evap_min_c <= t_evap_c <= self.t_evap_max_c
            and self.t_cond_min_c <= t_cond_c <= self.t_cond_max_c
        )


def _coolprop_version() -> str:
    try:
        return metadata.version("CoolProp")
    except metadata.PackageNotFoundError:  # pragma: no cover - CoolProp is a hard dependency
        return "unknown"


@functools.lru_cache(maxsize=4)
def default_table(superheat_k: float = 5.0, subcool_k: float = 5.0) -> CycleTable:
    """Cached :class:`CycleTable` on the default grid (-40...30 degC x 0...80 degC, 1 K)."""
    return CycleTable(superheat_k=superheat_k, subcool_k=subcool_k)


def _raw_exact(t_evap_c: float, t_cond_c: float, superheat_k: float, subcool_k: float):
    """(p_evap, p_cond, h_suction, h_liquid, rho_suction, dh_isentropic) with CoolProp."""
    a = _state()
    p_e, h_suc, s_suc, rho = _suction(a, t_evap_c, superheat_k)
    p_c, h_liq = _liquid(a, t_cond_c, subcool_k)
    return p_e, p_c, h_suc, h_liq, rho, _isentropic_h(a, p_c, s_suc) - h_suc


def _temperature_ph(a, h: float, p: float) -> float:
    """Temperature (degC) at enthalpy ``h`` and pressure ``p`` with CoolProp."""
    a.update(_coolprop().HmassP_INPUTS, h, p)
    return a.T() - KELVIN


def _t_discharge_exact(t_evap_c: float, t_cond_c: float, superheat_k: float, eta_is: float) -> float:
    """Discharge temperature (degC) for ``eta_is`` with CoolProp (Eq. 22)."""
    a = _state()
    p_e, h_suc, s_suc, _ = _suction(a, t_evap_c, superheat_k)
    a.update(_coolprop().QT_INPUTS, 0.0, t_cond_c + KELVIN)
    p_c = a.p()
    h_is = _isentropic_h(a, p_c, s_suc)
    return _temperature_ph(a, h_suc + (h_is - h_suc) / eta_is, p_c)


def _t_sat_exact(p_pa: float) -> float:
    """Saturation temperature (degC) at ``p_pa`` with CoolProp (no validation)."""
    a = _state()
    lim = _fluid_limits()
    p = min(max(p_pa, lim["P_TRIPLE_PASCAL"] * 1.0001), lim["P_CRITICAL_PASCAL"] * 0.999)
    a.update(_coolprop().PQ_INPUTS, p, 1.0)
    return a.T() - KELVIN
