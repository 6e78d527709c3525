"""evtms: EV vehicle/thermal-management co-simulation (FASTSim 3 + reduced-order thermal models + R134a heat pump).

Quick start::

    import evtms
    result = evtms.simulate(evtms.Scenario(season="off"))
    result.summary["range_miles"]
"""
from evtms.core.parameters import ParameterError
from evtms.core.version import __version__
from evtms.model.scenario import Scenario
from evtms.model.simulation import SimulationResult, simulate

__all__ = ["ParameterError", "Scenario", "SimulationResult", "simulate", "__version__"]
