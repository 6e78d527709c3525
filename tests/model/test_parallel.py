"""The parallel map gives the same results on every backend, in input order."""
import pytest

import evtms
from evtms.model.parallel import map_parallel, summary_of


@pytest.fixture(scope="module")
def scenarios():
    return [evtms.Scenario(season="winter", temp_amb_celsius=t, cycle="udds", repeats=1) for t in (-10.0, 0.0, 5.0)]


def _ranges(results):
    return [r["range_miles"] for r in results]


def test_backends_agree(scenarios):
    serial = _ranges(map_parallel(summary_of, scenarios, backend="serial"))
    assert serial == sorted(serial)  # warmer winter, longer range: order is kept
    assert _ranges(map_parallel(summary_of, scenarios, backend="processes", workers=2)) == serial
    assert _ranges(map_parallel(summary_of, scenarios, backend="dask", workers=2)) == serial


def test_bad_backend_and_workers(scenarios):
    with pytest.raises(evtms.ParameterError, match="ParallelConfig.backend"):
        map_parallel(summary_of, scenarios, backend="threads")
    with pytest.raises(evtms.ParameterError, match="ParallelConfig.workers"):
        map_parallel(summary_of, scenarios, workers=0)
