"""The model reproduces its frozen reference runs (tests/model/data/regression.npz) to 1e-9 relative.

The reference was recorded from the pure-Python model before the time loop
was compiled (see tests/model/data/make_regression.py); any change of a summary
value or a time-series sample beyond round-off fails here.
"""
import json
import pathlib

import numpy as np
import pytest

import evtms

RTOL = 1e-9
DATA = np.load(pathlib.Path(__file__).parent / "data" / "regression.npz")
REF = json.loads(str(DATA["summaries_json"]))


def _compare(path, ref, got):
    if isinstance(ref, dict):
        assert isinstance(got, dict), path
        for k, v in ref.items():
            if k == "scenario":
                continue
            assert k in got, f"{path}.{k} missing"
            _compare(f"{path}.{k}", v, got[k])
    elif isinstance(ref, (int, float)) and not isinstance(ref, bool) and ref is not None:
        assert got is not None, path
        assert got == pytest.approx(ref, rel=RTOL, abs=1e-12), path
    else:
        assert got == ref, path


@pytest.fixture(scope="module", params=sorted(REF["cases"]))
def case(request):
    name = request.param
    return name, evtms.simulate(evtms.Scenario(**REF["cases"][name]))


def test_summary_matches_reference(case):
    name, r = case
    _compare(name, REF["summaries"][name], r.summary)


def test_timeseries_matches_reference(case):
    name, r = case
    cols = [k.split("/", 1)[1] for k in DATA.files if k.startswith(name + "/")]
    assert cols, name
    for col in cols:
        ref = DATA[f"{name}/{col}"]
        assert col in r.timeseries.columns, f"{name}: column {col} missing"
        got = r.timeseries[col].to_numpy(dtype=float)
        scale = float(np.nanmax(np.abs(ref))) if np.isfinite(ref).any() else 0.0
        np.testing.assert_allclose(got, ref, rtol=RTOL, atol=RTOL * scale + 1e-12, equal_nan=True,
                                   err_msg=f"{name}/{col}")
