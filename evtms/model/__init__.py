"""Model layer: the vehicle put together and run (imports core and components).

Modules, in import order (a module imports only from lower layers and from the ones above it):
"""
import os as _os

#: FASTSim 3 (Rust) captures a native stack backtrace for each error value it makes, including the ones it makes
#: and handles itself within a drive, whenever ``RUST_BACKTRACE`` asks for backtraces; each capture walks the
#: whole stack, so a drive then costs ten to fifty times its ~17 ms, more the deeper the caller (a Jupyter
#: kernel).  ``RUST_LIB_BACKTRACE=0`` turns those captures off and keeps panic backtraces; it is set only
#: when unset, before any FASTSim run of this process or of the processes it starts.
_os.environ.setdefault("RUST_LIB_BACKTRACE", "0")

__all__ = [
    "cycles",           # drive cycles: WLTC Class 3b, UDDS, HWFET, parking
    "climate",          # typical-year weather (TMY2/TMY3/EPW), interpolated to the step; sun on the car by heading
    "powertrain",       # FASTSim 3 vehicle and its drive trace, range from chemical energy
    "cosim",            # ThermalConfig and the compiled coupled loop of component calls
    "parameter_sets",   # named thermal parameter sets: estimates, paper-calibrated
    "vehicles",         # each car's thermal architecture and values, as data (evtms/data/vehicles)
    "whr",              # WHR strategies: decision variables, constraints, the fitted rule's lookup
    "scenario",         # Scenario: one validated simulation case
    "simulation",       # simulate(): scenario in, SimulationResult (time series + summary) out
    "parallel",         # one map over scenarios: serial, process pool or Dask
    "parked",           # a parked car's cabin in the sun (no thermal management)
    "fastsim_thermal",  # FASTSim 3's own thermal model of a car that has one, as a second opinion
]
