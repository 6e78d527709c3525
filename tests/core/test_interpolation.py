"""interp_linear: numpy.interp's value for one float, bit for bit; search_sorted_right: numpy.searchsorted's index; borrowed arrays: the same data, no owner;
references: the fields of the tuple they refer to, passed as one pointer; store_row: a record into one row; functions without reference counts: no
allocation, no array or reference returned."""
import math
from typing import NamedTuple

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from numba.core import types as numba_types

import evtms

from evtms.components.battery import OCV_CELL_TABLE, RESISTANCE_SOC_FACTOR_TABLE
from evtms.core.interpolation import interp_linear, search_sorted_right
from evtms.core.jit import UNCOUNTED, Reference, borrowed, by_reference, njit, referenced_type, store_row

TABLES = {"ocv": OCV_CELL_TABLE, "resistance factor": RESISTANCE_SOC_FACTOR_TABLE}


def _same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == b


@pytest.mark.parametrize("name", TABLES)
def test_the_battery_tables_at_every_point_midpoint_and_outside(name):
    xp = np.array([x for x, _ in TABLES[name]])
    fp = np.array([y for _, y in TABLES[name]])
    xs = np.concatenate([xp, (xp[1:] + xp[:-1]) / 2, [-1.0, -1e-12, 1.0 + 1e-12, 2.0, np.nextafter(1.0, 0.0)]])
    for x in xs:
        assert _same(interp_linear(float(x), xp, fp), float(np.interp(x, xp, fp))), x


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=1, max_size=12, unique=True),
       st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=12, max_size=12),
       st.one_of(st.floats(-2e6, 2e6, allow_nan=False), st.just(math.nan)))
def test_any_increasing_table_and_point_gives_numpys_value(xs, ys, x):
    xp = np.array(sorted(xs))
    fp = np.array(ys[: len(xp)])
    assert _same(interp_linear(x, xp, fp), float(np.interp(x, xp, fp)))


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=1, max_size=12),
       st.one_of(st.floats(-2e6, 2e6, allow_nan=False), st.just(math.nan), st.just(math.inf), st.just(-math.inf)))
def test_search_sorted_right_is_numpys_index_with_ties_and_outside(xs, x):
    a = np.array(sorted(xs + xs[:2]))  # with repeated values
    assert search_sorted_right(a, x) == int(np.searchsorted(a, x, side="right"))
    for v in a:  # at every point of the table
        assert search_sorted_right(a, float(v)) == int(np.searchsorted(a, v, side="right"))


def test_a_point_of_the_table_gives_its_value_even_next_to_an_infinite_one():
    xp, fp = np.array([0.0, 1.0, 2.0]), np.array([1.0, np.inf, 3.0])
    for x in (0.0, 0.5, 1.0, 1.5, 2.0):
        assert _same(interp_linear(x, xp, fp), float(np.interp(x, xp, fp))), x


class _Inner(NamedTuple):
    scale: float
    values: np.ndarray


class _Outer(NamedTuple):
    inner: _Inner
    offsets: np.ndarray
    count: int


@njit(cache=False)
def _weighted(o):
    b = borrowed(o)
    total = 0.0
    for k in range(b.inner.values.shape[0]):
        total += b.inner.scale * b.inner.values[k] + b.offsets[k]
    b.offsets[0] = -1.0  # the view writes into the borrowed array
    return total + b.count


def test_borrowed_views_read_and_write_the_arrays_they_borrow_and_keep_the_other_members():
    values, offsets = np.arange(5.0), np.ones(5)
    o = _Outer(_Inner(2.0, values), offsets, 3)
    assert _weighted(o) == 2.0 * values.sum() + 5.0 + 3
    assert offsets[0] == -1.0 and offsets[1] == 1.0


@njit(cache=False)
def _reference_sum(r):
    total = 0.0
    for k in range(r.inner.values.shape[0]):
        total += r.inner.scale * r.inner.values[k] + r.offsets[k]
    r.offsets[1] = -2.0  # an array field is the tuple's array
    return total + r.count


@njit(cache=False)
def _by_reference(o):
    r = by_reference(o)
    return _reference_sum(by_reference(r)), r.inner.scale, r.count  # a reference of a reference is itself


def test_a_reference_reads_the_fields_of_its_tuple_nested_ones_included():
    values, offsets = np.arange(4.0), np.full(4, 0.5)
    o = _Outer(_Inner(1.5, values), offsets, 7)
    total, scale, count = _by_reference(o)
    assert total == 1.5 * values.sum() + 2.0 + 7 and (scale, count) == (1.5, 7)
    assert offsets[1] == -2.0 and offsets[0] == 0.5
    (ty,) = _by_reference.signatures[0]
    (arg,) = _reference_sum.signatures[0]
    assert arg == Reference(ty) and arg != ty  # one pointer, its type distinct from the tuple's
    assert referenced_type(arg) == ty and referenced_type(ty) == ty


class _Record(NamedTuple):
    a: float
    b: float
    c: float


@njit(cache=False)
def _store_rows(out, values):
    for i in range(values.shape[0]):
        store_row(out, i, _Record(values[i, 0], values[i, 1], values[i, 2]))


@njit(cache=False)
def _store_mixed(out):
    store_row(out, 0, (1.0, 2))


def test_store_row_writes_each_field_into_its_column_of_one_row_only():
    out = np.full((3, 4), -9.0)  # a column more than the record has fields: left alone
    values = np.array([[1.0, 2.0, 3.0], [4.0, math.nan, -math.inf]])
    _store_rows(out, values)
    np.testing.assert_array_equal(out[:2, :3], values)
    assert (out[:, 3] == -9.0).all() and (out[2] == -9.0).all()
    with pytest.raises(Exception, match="store_row"):  # only tuples of floats
        _store_mixed(out)


def test_a_function_without_reference_counts_may_not_allocate():
    @njit(reference_counts=False, cache=False)
    def allocates(n):
        return np.zeros(n).sum()

    with pytest.raises(Exception, match="zeros"):
        allocates(3)


def _holds_an_array(ty) -> bool:
    if isinstance(ty, numba_types.Array):
        return True
    return isinstance(ty, numba_types.BaseTuple) and any(_holds_an_array(t) for t in ty.types)


def _holds_a_reference(ty) -> bool:
    if isinstance(ty, Reference):
        return True
    return isinstance(ty, numba_types.BaseTuple) and any(_holds_a_reference(t) for t in ty.types)


def _compiled_signatures(dispatcher) -> set:
    """The signatures a dispatcher compiled in this process or, from its cache index, in an earlier one (a caller
    loaded from the cache does not compile its callees here)."""
    index = getattr(dispatcher._cache, "_cache_file", None)  # none for a function compiled without a cache
    return set(dispatcher.signatures) | ({key[0] for key in index._load_index()} if index else set())


def test_no_function_without_reference_counts_returns_an_array():
    """Such a function would hand its caller an array without counting the reference the caller then drops."""
    for season, extra in (("winter", {}), ("summer", {}), ("winter", {"relative_humidity_percent": 90.0,
                                                                      "temp_amb_celsius": 1.0})):
        evtms.simulate(evtms.Scenario(season=season, **extra))
    compiled = {d: _compiled_signatures(d) for d in UNCOUNTED}
    compiled = {d: sigs for d, sigs in compiled.items() if sigs}
    assert len(compiled) >= 10  # the loop's functions ran, here or in the process that stored their code
    for dispatcher, signatures in compiled.items():
        for sig in signatures:
            dispatcher.compile(sig)  # from the cache where it is there
            return_type = dispatcher.overloads[tuple(sig)].signature.return_type
            assert not _holds_an_array(return_type), dispatcher.py_func.__qualname__
            assert not _holds_a_reference(return_type), dispatcher.py_func.__qualname__  # it would outlive its frame
