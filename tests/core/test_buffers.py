"""RecycledArrays: an array is handed out again only once nothing outside the pool refers to it."""
import numpy as np

from evtms.core.buffers import RecycledArrays


def test_an_array_is_reused_only_when_no_view_result_or_name_holds_it():
    pool = RecycledArrays(max_bytes=1 << 20, max_arrays=4)
    a = pool.empty((3, 10))
    assert a.shape == (3, 10) and a.dtype == np.float64 and a.flags.c_contiguous
    assert pool.empty((3, 10)) is not a  # held by a name
    address = a.__array_interface__["data"][0]
    columns = dict(zip("xyz", a))  # a result's columns: views of it
    del a
    assert all(pool.empty((3, 10)).__array_interface__["data"][0] != address for _ in range(3))
    kept = columns["y"]
    del columns
    assert pool.empty((3, 10)).__array_interface__["data"][0] != address  # one column still holds it
    del kept
    b = pool.empty((3, 10))
    assert b.__array_interface__["data"][0] == address  # no one holds it: handed out again


def test_the_pool_keeps_no_more_than_its_bounds_and_frees_unused_arrays_of_other_shapes():
    pool = RecycledArrays(max_bytes=1000, max_arrays=2)
    big = pool.empty((200,))  # 1600 bytes: beyond the pool, not kept
    assert pool.kept_bytes() == 0 and big.shape == (200,)
    held = [pool.empty((10,)), pool.empty((10,))]
    assert pool.kept_bytes() == 160
    third = pool.empty((10,))  # both kept arrays are held: a fresh one, not kept
    assert pool.kept_bytes() == 160 and all(third is not h for h in held)
    del held, third
    other = pool.empty((20,))  # an unused (10,) array makes room
    assert pool.kept_bytes() == 80 + 160 and other.shape == (20,)
    pool.clear()
    assert pool.kept_bytes() == 0
