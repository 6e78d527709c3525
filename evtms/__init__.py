"""evtms: EV vehicle/thermal-management co-simulation (FASTSim 3 + reduced-order thermal models + R134a heat pump).

Quick start::

    import evtms
    result = evtms.simulate(evtms.Scenario(season="off"))
    result.summary["range_miles"]

The names below are loaded on first use (PEP 562), so ``import evtms`` and ``evtms --version``
do not import numba, NumPy or pandas.
"""
import importlib

from evtms.core.version import __version__

__all__ = ["ParameterError", "Scenario", "SimulationResult", "simulate", "simulate_many", "__version__"]

#: Public name → module defining it (loaded on first access).
_LAZY = {
    "ParameterError": "evtms.core.parameters",
    "Scenario": "evtms.model.scenario",
    "SimulationResult": "evtms.model.simulation",
    "simulate": "evtms.model.simulation",
    "simulate_many": "evtms.model.simulation",
}


def __getattr__(name: str):
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'evtms' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
