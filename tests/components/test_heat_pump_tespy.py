"""Cycle parity of evtms.components.refrigerant.cycle_point against an independent TESPy cycle."""
import itertools

import pytest

from evtms.components.refrigerant import cycle_point
from evtms.studies.validation import TespyCycle, max_relative_errors, tespy_parity

T_EVAP = (-25.0, -15.0, -5.0, 5.0, 15.0)
T_COND = (25.0, 35.0, 48.0, 60.0)


@pytest.fixture(scope="module")
def tespy_cycle():
    return TespyCycle()


@pytest.mark.parametrize("t_evap, t_cond", list(itertools.product(T_EVAP, T_COND)))
def test_cycle_point_matches_tespy(tespy_cycle, t_evap, t_cond):
    eta = 0.65
    ours = cycle_point(t_evap, t_cond, superheat_k=5.0, subcool_k=5.0, eta_is=eta)
    ref = tespy_cycle.solve(ours["p_evap_pa"], ours["p_cond_pa"], 5.0, 5.0, eta, 3000.0)
    assert ours["cop_heating"] == pytest.approx(ref["cop_heating"], rel=5e-3)
    assert ours["cop_cooling"] == pytest.approx(ref["cop_cooling"], rel=5e-3)
    assert ours["w_comp_j_per_kg"] == pytest.approx(ref["w_comp_j_per_kg"], rel=5e-3)
    assert ours["h_discharge_j_per_kg"] == pytest.approx(ref["h_discharge_j_per_kg"], rel=5e-3)
    # mass flow for the same 3 kW condenser duty
    assert 3000.0 / ours["q_cond_j_per_kg"] == pytest.approx(ref["mass_flow_kilograms_per_second"], rel=5e-3)


def test_parity_table_and_condenser_model():
    df = tespy_parity(n_points=6)
    assert len(df) == 6
    err = max_relative_errors(df)
    for stem in ("mass_flow_kilograms_per_second", "h_discharge_kilojoules_per_kilogram",
                 "pwr_compressor_watts", "cop_heating"):
        assert err[stem] < 5e-3, stem
    # lumped constant-temperature condenser vs zone-wise UA condenser: within 5 % (kelvin)
    assert err["temp_cond_celsius"] < 0.05
    # the lumped model never predicts a lower condensing temperature than the zone-wise one
    assert (df["temp_cond_celsius_evtms"] >= df["temp_cond_celsius_tespy"] - 0.05).all()
