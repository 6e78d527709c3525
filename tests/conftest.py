"""Shared fixtures and markers of the test suite (tests mirror the package: core/, components/, model/, studies/, app/).

``make test`` runs everything; ``make test-fast`` skips the tests marked ``slow`` (notebooks in quick
mode, the installed-wheel check, campaign runs: each takes tens of seconds or more).
"""
import pytest

import evtms


@pytest.fixture(scope="session")
def summer_run() -> evtms.SimulationResult:
    """The paper's summer reference case (2 × WLTC, 35 °C, 800 W/m² direct)."""
    return evtms.simulate(evtms.Scenario(season="summer"))


@pytest.fixture(scope="session")
def winter_run() -> evtms.SimulationResult:
    """The paper's winter reference case (2 × WLTC, −5 °C, 200 W/m² diffuse, S0)."""
    return evtms.simulate(evtms.Scenario(season="winter"))
