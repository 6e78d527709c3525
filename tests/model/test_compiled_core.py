"""The compiled core: caches, the CoolProp-free fast path, the exact path in threads, component control as used,
and no BLAS, LAPACK or cffi in compiled code."""
import ast
import concurrent.futures
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import evtms
from evtms.components.motor import MotorParameters, motor_cooling_command
from evtms.components.refrigerant import (CycleTable, cycle_point, default_table, table_t_sat, table_t_sat_at_least,
                                          table_t_sat_at_most)
from evtms.core.paths import PACKAGE_DIR


def test_table_cache_round_trip(tmp_path, monkeypatch):
    """A table read back from the disk cache equals a fresh CoolProp build, bit for bit."""
    monkeypatch.setenv("EVTMS_CACHE_DIR", str(tmp_path))
    built = CycleTable(step_k=2.0)
    assert built.cache_path.is_file() and built.cache_path.parent == tmp_path
    loaded = CycleTable(step_k=2.0)
    fresh = CycleTable(step_k=2.0, use_cache=False)
    for a, b, c in zip(built.arrays, loaded.arrays, fresh.arrays):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
        np.testing.assert_array_equal(np.asarray(a), np.asarray(c))


def test_table_against_coolprop():
    """The cached default table still agrees with CoolProp (interpolation error < 0.2 % on the grid interior)."""
    tab = default_table()
    for te, tc in [(-30.0, 20.0), (-5.5, 40.2), (0.3, 55.7), (10.0, 70.0)]:
        c = cycle_point(te, tc)
        p = tab.point(te, tc, 0.7)
        assert p.q_evap_j_per_kg == pytest.approx(c["q_evap_j_per_kg"], rel=2e-3)
        assert p.w_comp_j_per_kg == pytest.approx(c["w_comp_j_per_kg"], rel=2e-3)
        assert p.p_cond_pa == pytest.approx(c["p_cond_pa"], rel=2e-3)


_TAB = default_table().arrays


@settings(max_examples=3000, deadline=None)
@given(p=st.floats(1e3, 6e6), t=st.floats(-80.0, 110.0), near=st.booleans())
def test_a_saturation_bound_says_yes_only_where_the_lookup_agrees(p, t, near):
    """``table_t_sat_at_least`` / ``_at_most`` (the solver skips the lookup where they hold) never claim what the
    lookup itself contradicts, on and off the grid and right at the boundary (``near``: the pressure whose
    lookup is ``t``, moved by a few units in the last place)."""
    if near:
        t = float(np.clip(t, _TAB.sat_t[0], _TAB.sat_t[-1]))
        x = (t - _TAB.sat_t[0]) * _TAB.inv_step
        k = min(int(x), _TAB.sat_t.shape[0] - 2)
        lnp = _TAB.sat_lnp[k] + (x - k) * (_TAB.sat_lnp[k + 1] - _TAB.sat_lnp[k])
        p = float(np.exp(lnp)) * (1.0 + (p % 7.0 - 3.0) * 2.2e-16)
    got = table_t_sat(_TAB, p)
    if table_t_sat_at_least(_TAB, p, t):
        assert got >= t
    if table_t_sat_at_most(_TAB, p, t):
        assert got <= t


def test_the_saturation_bounds_hold_for_most_pressures_away_from_the_boundary():
    """The bounds are not vacuous: a pressure 0.1 % beside the one that looks up ``t`` is decided inside the grid,
    and beyond the grid the clamped lookup decides it."""
    for t in np.linspace(_TAB.sat_t[0] + 0.3, _TAB.sat_t[-1] - 0.3, 97):
        p = 10.0 ** np.interp(t, _TAB.sat_t, _TAB.sat_lnp / np.log(10.0))
        assert table_t_sat_at_least(_TAB, p * 1.001, t) and not table_t_sat_at_least(_TAB, p * 0.999, t)
        assert table_t_sat_at_most(_TAB, p * 0.999, t) and not table_t_sat_at_most(_TAB, p * 1.001, t)
    assert table_t_sat_at_least(_TAB, 1.0, _TAB.sat_t[0] - 1.0) and not table_t_sat_at_most(_TAB, 1.0, -200.0)
    assert table_t_sat_at_most(_TAB, 1e9, _TAB.sat_t[-1] + 1.0) and not table_t_sat_at_least(_TAB, 1e9, 200.0)
    assert not table_t_sat_at_least(_TAB, np.nan, 0.0) and not table_t_sat_at_most(_TAB, 1e5, np.nan)


def test_fast_path_does_not_import_coolprop():
    """import evtms + a tabulated run never imports CoolProp (nor FASTSim once the trace is cached)."""
    evtms.simulate(evtms.Scenario(season="winter", cycle="udds", repeats=1))  # fills the disk caches
    code = ("import sys, evtms; evtms.simulate(evtms.Scenario(season='winter', cycle='udds', repeats=1)); "
            "print('CoolProp' in sys.modules, 'fastsim' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["False", "False"]


def test_exact_path_is_thread_safe():
    """Four threaded exact-CoolProp runs give the TMS energy of a serial exact run (one AbstractState per thread)."""
    sc = evtms.Scenario(season="winter", cycle="udds", repeats=1)
    ref = evtms.simulate(sc, thermal={"exact": True}).summary["energy_tms_joules"]
    with concurrent.futures.ThreadPoolExecutor(4) as ex:
        got = list(ex.map(lambda _: evtms.simulate(sc, thermal={"exact": True}).summary["energy_tms_joules"],
                          range(4)))
    assert got == [ref] * 4
    table = evtms.simulate(sc).summary["energy_tms_joules"]
    assert table == pytest.approx(ref, rel=1e-3) and table != ref  # same solver, different property source


def test_coupled_run_uses_the_motor_ramp():
    """The motor coolant and radiator flows of a coupled run are motor_cooling_command of the previous motor
    temperature (WHR off), so the ramp that is documented is the one that runs."""
    r = evtms.simulate(evtms.Scenario(season="summer", cycle="hwfet", repeats=4, temp_amb_celsius=45.0))
    ts = r.timeseries
    const = MotorParameters().constants()
    t_prev = ts["temp_motor_celsius"].to_numpy()[:-1] + 273.15
    expected = np.array([motor_cooling_command(t, const)[0] for t in t_prev])
    np.testing.assert_allclose(ts["mass_flow_motor_coolant_kilograms_per_second"].to_numpy()[1:], expected,
                               rtol=1e-12, atol=0.0)
    assert expected.max() > 0.0, "the run must reach the ramp band for the test to mean something"
    assert ts["temp_motor_celsius"].max() < 75.0 + 1e-6


#: Array operations numba may compile with SciPy's BLAS or LAPACK (``numba.np.linalg``; ``np.convolve`` and
#: ``np.correlate`` through ``numba.np.arraymath._HAVE_BLAS``), and cffi: evtms's command line skips numba's probes
#: of them (:mod:`evtms.core.imports`), which is the same computation only while compiled code uses none.
_PROBED = {"dot", "vdot", "matmul", "inner", "outer", "kron", "tensordot", "einsum", "linalg", "convolve",
           "correlate", "cov", "corrcoef", "polyfit", "lstsq", "cffi", "ffi"}


def _compiled_functions(tree):
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef):
            names = {getattr(d.func if isinstance(d, ast.Call) else d, "id", None) for d in node.decorator_list}
            if names & {"njit", "compiled_overload"}:
                yield node


def _probed_uses(tree) -> tuple[int, list[str]]:
    """(compiled functions, ``line function: name`` of each use of :data:`_PROBED` or ``@`` in them)."""
    found, uses = 0, []
    for fn in _compiled_functions(tree):
        found += 1
        for node in ast.walk(fn):
            name = node.attr if isinstance(node, ast.Attribute) else getattr(node, "id", None)
            if name in _PROBED or isinstance(node, ast.BinOp) and isinstance(node.op, ast.MatMult):
                uses.append(f"{node.lineno} {fn.name}: {name or '@'}")
    return found, uses


def test_compiled_code_uses_no_blas_lapack_or_cffi():
    """No compiled function (nor an implementation a compiled overload returns) calls what numba routes to
    BLAS, LAPACK or cffi, nor multiplies matrices with ``@``."""
    found, bad = 0, []
    for path in sorted(PACKAGE_DIR.rglob("*.py")):
        n, uses = _probed_uses(ast.parse(path.read_text(encoding="utf-8")))
        found += n
        bad += [f"{path.relative_to(PACKAGE_DIR)}:{u}" for u in uses]
    assert found > 50  # the scan sees the model's compiled functions
    assert not bad, bad
    probe = ast.parse("@njit(nogil=True)\ndef f(a, b):\n    return np.dot(a, b) + (a @ b).sum()\n"
                      "def g(a, b):\n    return np.dot(a, b)\n")
    assert _probed_uses(probe) == (1, ["3 f: dot", "3 f: @"])  # and would report a use
