"""Core layer: what every other layer builds on; imports nothing else from evtms.

Modules, in import order (a module imports only from the ones above it):
"""
__all__ = [
    "version",     # the package version
    "parameters",  # param(): declared parameters with units, bounds, sources; ParameterSet, ParameterError
    "paths",       # where packaged data, notebooks, figures and user outputs live
    "limits",      # the process limits a run needs (open files, address space), checked before the work
    "imports",     # lazy_module(): imports deferred to first use; numba's optional probes kept out of the CLI
    "jit",         # the one numba compilation setting and the on-disk cache folders
    "interpolation",  # linear table interpolation for compiled code, numpy.interp's result without allocating
    "buffers",     # RecycledArrays: arrays handed out again once nothing outside the pool holds them
    "paper",       # every number the paper states, once, with its place in the paper
    "campaign",    # campaign files: append-only CSV log under an exclusive lock, files replaced whole
]
