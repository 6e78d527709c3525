"""Linear interpolation in a table, for compiled code: one value at a time, without allocating.

:func:`interp_linear` gives the same result as ``numpy.interp(x, xp, fp)`` (and numba's implementation of it)
for a scalar ``x`` and strictly increasing ``xp``, bit for bit: the same bracket, the same slope and the same
formula, clamped to ``fp[0]`` and ``fp[-1]`` outside the table.  ``numpy.interp`` in compiled code wraps the
scalar in an array and allocates its result, which per time step costs more than the interpolation.
:func:`search_sorted_right` is ``numpy.searchsorted(a, x, side="right")`` for a scalar: the compiled code then
needs none of numba's NumPy implementations (whose module a process loading the cached code would import).
"""
import math

from evtms.core.jit import njit

__all__ = ["interp_linear", "search_sorted_right"]


@njit(reference_counts=False, fastmath=False)  # no fused multiply-add: NumPy's rounding
def interp_linear(x, xp, fp):
    """``numpy.interp(x, xp, fp)`` for a float ``x`` and strictly increasing ``xp`` (same length as ``fp``).

    Parameters
    ----------
    x : float
        Where to interpolate; NaN gives NaN (a one-point table gives its value everywhere).
    xp, fp : numpy.ndarray
        The table: strictly increasing abscissae and their values.

    Returns
    -------
    float
        ``fp[0]`` below the table, ``fp[-1]`` above it and at its last point, ``fp[j]`` at a point ``xp[j]``,
        else ``fp[j] + slope (x - xp[j])`` on the bracket ``xp[j] <= x < xp[j + 1]`` (from its upper end when
        that is NaN, as NumPy does).
    """
    n = xp.shape[0]
    if n == 1:
        return fp[0]
    if math.isnan(x):
        return x
    if x < xp[0]:
        return fp[0]
    if x >= xp[n - 1]:
        return fp[n - 1]
    lo, hi = 0, n - 1  # xp[lo] <= x < xp[hi]
    while hi - lo > 1:
        mid = (lo + hi) >> 1
        if xp[mid] <= x:
            lo = mid
        else:
            hi = mid
    if xp[lo] == x:
        return fp[lo]
    slope = (fp[lo + 1] - fp[lo]) / (xp[lo + 1] - xp[lo])
    value = slope * (x - xp[lo]) + fp[lo]
    if math.isnan(value):
        value = slope * (x - xp[lo + 1]) + fp[lo + 1]
        if math.isnan(value) and fp[lo] == fp[lo + 1]:
            value = fp[lo]
    return value


@njit(reference_counts=False)
def search_sorted_right(a, x):
    """``numpy.searchsorted(a, x, side="right")`` for a float ``x`` and a sorted ``a`` without NaN.

    Returns
    -------
    int
        How many elements of ``a`` are at most ``x`` (all of them for a NaN ``x``, which NumPy sorts last).
    """
    n = a.shape[0]
    if math.isnan(x):
        return n
    lo, hi = 0, n
    while lo < hi:
        mid = (lo + hi) >> 1
        if a[mid] <= x:
            lo = mid + 1
        else:
            hi = mid
    return lo
