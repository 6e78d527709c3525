"""Imports deferred to first use, and the optional imports numba's start-up is kept from in the command line.

**Lazy modules.**  ``gsa = lazy_module("evtms.studies.gsa")`` at module level stands for the
module and imports it when an attribute is first read, so a module that needs another one only
for some of its work (the command line: each command its own study) does not pay for importing it
otherwise.  The layer rule (``tests/test_layers.py``) reads such a call as an import of that module:
it sits at module level, names its module in a string literal and points down the layers like
any other import.

**numba's optional probes.**  When numba is imported, and when its first compiled function is
dispatched (it loads its typing and lowering registries then), it probes optional features by
importing their libraries: SciPy (its version check, and ``scipy.linalg.cython_blas`` for
``np.dot``, ``np.linalg`` and ``@`` on arrays) and cffi (cffi functions called from compiled
code); its configuration imports PyYAML to read a ``.numba_config.yaml`` of the working folder.
evtms's compiled code uses none of them, and in a warm ``evtms simulate`` process the probes
cost about 0.55 s (``-X importtime``: SciPy's linear algebra 0.35 s, cffi and pycparser 0.15 s,
PyYAML 0.05 s).
:func:`skip_numba_probes` (called by evtms's command line only, never by ``import evtms``) makes
those modules unimportable while numba is imported, loads compiled code and loads its registries
(:func:`numba_probes_skipped`; PyYAML only when there is no numba configuration file), then
restores :data:`sys.modules`: later imports of SciPy (the calibration's optimiser), cffi and
PyYAML work as usual.  What stays different in such a process: numba's
``numba.np.arraymath._HAVE_BLAS`` is ``False``, so ``np.convolve`` and ``np.correlate`` in
compiled code would take numba's own loop rather than BLAS (``np.dot``, ``np.linalg`` and ``@``
would still compile, importing SciPy when typed), numba skips its check of the SciPy version, and
cffi objects are not recognised as compiled-code arguments.  evtms's compiled functions call none
of these (``tests/model/test_compiled_core.py`` checks their sources), so they compile and
compute the same with or without the probes.
"""
from __future__ import annotations

import contextlib
import importlib
import os
import sys
from typing import Iterator

__all__ = ["lazy_module", "unimportable", "NUMBA_PROBES", "NUMBA_CONFIG_FILE", "skip_numba_probes",
           "numba_probes_skipped"]


class _LazyModule:
    """Stands for module ``name``: reading, setting or deleting an attribute imports the module and acts on it."""

    __slots__ = ("_lazy_name",)

    def __init__(self, name: str):
        object.__setattr__(self, "_lazy_name", name)

    def _module(self):
        return importlib.import_module(self._lazy_name)

    def __getattr__(self, attr: str):
        return getattr(self._module(), attr)

    def __setattr__(self, attr: str, value) -> None:
        setattr(self._module(), attr, value)

    def __delattr__(self, attr: str) -> None:
        delattr(self._module(), attr)

    def __dir__(self):
        return dir(self._module())

    def __repr__(self) -> str:
        return f"<lazy module {self._lazy_name!r}>"


def lazy_module(name: str):
    """Module ``name``, imported when one of its attributes is first used.

    Parameters
    ----------
    name : str
        Absolute module name, a string literal (the layer rule reads it).

    Returns
    -------
    object
        A stand-in whose attributes are the module's: reading one imports the module (once; later
        reads look it up in :data:`sys.modules`), setting one sets the module's.
    """
    if not isinstance(name, str) or not name or name.startswith("."):
        raise ValueError(f"lazy_module: expected an absolute module name, got {name!r}")
    return _LazyModule(name)


@contextlib.contextmanager
def unimportable(*names: str) -> Iterator[None]:
    """While the block runs, ``import`` of each of ``names`` not yet imported raises :class:`ImportError` at once.

    A ``None`` entry in :data:`sys.modules` stops an import of the module (and of its submodules)
    before anything is loaded, without importing its parent package; the entries are removed when
    the block ends, so the modules import normally afterwards.  Modules already imported stay as
    they are.
    """
    added = [n for n in names if n not in sys.modules]
    for n in added:
        sys.modules[n] = None
    try:
        yield
    finally:
        for n in added:
            if n in sys.modules and sys.modules[n] is None:
                del sys.modules[n]


#: The modules numba imports only to probe optional features evtms's compiled code does not use:
#: SciPy (version check; BLAS and LAPACK through its Cython bindings) and cffi.
NUMBA_PROBES = ("scipy", "scipy.linalg.cython_blas", "scipy.linalg.cython_lapack", "cffi")
#: numba's configuration file, read from the working folder with PyYAML (which numba imports for it, 0.05 s).
NUMBA_CONFIG_FILE = ".numba_config.yaml"

_SKIP = {"probes": False}


def skip_numba_probes() -> None:
    """From now on, keep numba's import and registry loading in this process from importing :data:`NUMBA_PROBES`.

    Called by evtms's command line (:mod:`evtms.__main__`) before anything imports numba; see
    the module docstring for what this changes (nothing evtms computes).
    """
    _SKIP["probes"] = True


@contextlib.contextmanager
def numba_probes_skipped() -> Iterator[None]:
    """Around ``import numba`` and numba's registry loading: :data:`NUMBA_PROBES` unimportable when
    :func:`skip_numba_probes` was called in this process, else nothing."""
    if not _SKIP["probes"]:
        yield
        return
    no_config = not os.path.isfile(NUMBA_CONFIG_FILE)  # without one, numba's configuration needs no PyYAML
    with unimportable(*NUMBA_PROBES, *(("yaml",) if no_config else ())):
        yield
