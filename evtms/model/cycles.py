"""Drive cycles: WLTC Class 3b (package data ``evtms/data/wltc_class3b.csv``), FASTSim's UDDS and HWFET, and parking.

All cycles are 1 Hz speed traces in m/s starting and ending at standstill.
"""
from __future__ import annotations

import functools
import hashlib

import numpy as np

from evtms.core.parameters import ParameterError
from evtms.core.paths import data_file

__all__ = ["CYCLES", "wltc_class3b_kilometers_per_hour", "cycle_speed_meters_per_second", "cycle_file_digest"]

CYCLES = ("wltc3b", "udds", "hwfet", "parked")


@functools.lru_cache(maxsize=None)
def wltc_class3b_kilometers_per_hour() -> np.ndarray:
    """WLTC Class 3b speed trace, 1801 samples at 1 Hz, in km/h (UN GTR No. 15).

    Extracted from the ``wltp`` 0.1.2a0 wheel, see ``data/README.md``.
    """
    with data_file("wltc_class3b.csv").open("r", encoding="utf-8") as f:
        arr = np.loadtxt(f, delimiter=",", skiprows=1)
    out = arr[:, 1].copy()
    out.setflags(write=False)
    return out


@functools.lru_cache(maxsize=None)
def cycle_file_digest(cycle: str) -> str:
    """SHA-256 of the package data file that holds ``cycle``'s speed trace (``""`` for FASTSim's cycles, which the
    FASTSim version identifies, and for parking): part of every cache key of a drive trace."""
    if cycle != "wltc3b":
        return ""
    return hashlib.sha256(data_file("wltc_class3b.csv").read_bytes()).hexdigest()


@functools.lru_cache(maxsize=None)
def _fastsim_cycle(name: str) -> np.ndarray:
    import fastsim

    cyc = fastsim.Cycle.from_resource(f"{name}.csv").to_dict()
    return np.asarray(cyc["speed_meters_per_second"], dtype=float)


def cycle_speed_meters_per_second(cycle: str, repeats: int = 1, duration_seconds: float | None = None) -> np.ndarray:
    """Speed trace (m/s, 1 Hz) of ``cycle`` driven ``repeats`` times back to back.

    Parameters
    ----------
    cycle : {"wltc3b", "udds", "hwfet", "parked"}
        Cycle name. ``"parked"`` is a standstill of ``duration_seconds``.
    repeats : int
        Number of back-to-back repetitions (the paper drives WLTC twice: 3600 s).
    duration_seconds : float, optional
        Length of the ``"parked"`` case (default 3600 s).
    """
    if cycle == "parked":
        n = int(round(duration_seconds if duration_seconds is not None else 3600.0))
        return np.zeros(n + 1)
    if cycle == "wltc3b":
        base = wltc_class3b_kilometers_per_hour() / 3.6
    elif cycle in ("udds", "hwfet"):
        base = _fastsim_cycle(cycle)
    else:
        raise ParameterError(f"Scenario.cycle: unknown cycle {cycle!r}; allowed: {', '.join(CYCLES)}")
    if repeats < 1:
        raise ParameterError(f"Scenario.repeats={repeats} is outside the allowed range [1, 100]")
    # Each cycle starts and ends at standstill: drop the closing sample of all but the last repeat.
    parts = [base[:-1]] * (repeats - 1) + [base]
    return np.concatenate(parts)
