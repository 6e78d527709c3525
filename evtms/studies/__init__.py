"""Studies layer: questions asked of the model; each returns tables (imports core, components, model).

Modules, in import order (a module imports only from lower layers and from the ones above it):
"""
__all__ = [
    "validation",   # heat-pump checks against TESPy and the paper's validation points
    "uncertainty",  # uncertain inputs: the declared plausible ranges of estimated parameters
    "sensitivity",  # one-at-a-time sweeps of the paper's sensitivity figure
    "range_loss",   # range loss split into road load, battery and thermal-management causes
    "all_weather",  # range and TMS power from -30 to 45 degC, beside FASTSim 3's thermal model
    "vehicles",     # the cars FASTSim ships: evtms beside FASTSim 3's own thermal model, per car and ambient
    "steady_state", # periodic steady state of long drives: WHR savings per hysteresis cycle, stored motor heat
    "optimize",     # GA optimisation of the WHR strategies (DEAP)
    "whr_map",      # WHR map over ambient, cycle and trip; the fitted rule
    "gsa",          # Morris, Sobol' and Monte Carlo campaigns over the uncertain inputs
    "calibration",  # calibration of the uncertain inputs to the paper's numbers
    "year",         # a year of trips, parking and preconditioning in a typical-year climate
]
