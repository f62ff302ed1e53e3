"""A numba pitfall the engine must keep clear of (numba 0.68): writes through arrays unpacked
from a tuple inside a parallel kernel are lost.

Found while the force sweep was written (docs/decisions.md, session 12). Measured again in
session 13: unpacking the tuple in the parallel kernel itself loses the writes too; indexing
it (``t[0][i] = ...``) or passing the arrays as arguments of the parallel kernel keeps them.
The engine does the latter: its non-parallel drivers (``integrate._forces``) take the fields
of the named tuples of :mod:`vibroseed.engine.arrays` and pass the arrays one by one to the
parallel kernels, which pass them one by one to their inlined helpers.
"""

import numpy as np
import pytest
from numba import njit, prange

from vibroseed.metering.suction_plate import SuctionPlateArrays

N = 64


@njit(inline="always")
def _write_unpacked(i, t):
    a, b = t
    a[i] = 1.0
    b[i] = 2.0


@njit(parallel=True)
def _inlined_helper_unpacks(t, n):
    for i in prange(n):
        _write_unpacked(i, t)


@njit(parallel=True)
def _kernel_unpacks(t, n):
    a, b = t
    for i in prange(n):
        a[i] = 1.0
        b[i] = 2.0


@njit(inline="always")
def _write(i, a, b):
    a[i] = 1.0
    b[i] = 2.0


@njit(parallel=True)
def _arrays_as_arguments(a, b, n):
    for i in prange(n):
        _write(i, a, b)


@njit
def _driver_takes_fields(sx, n):
    """The engine's pattern: a serial driver reads a named tuple's fields and passes them on."""
    _arrays_as_arguments(sx.ext_force, sx.ext_torque, n)


@njit
def _driver_unpacks(t, n):
    a, b = t
    _arrays_as_arguments(a, b, n)


def _written(a, b):
    return bool(np.all(a == 1.0) and np.all(b == 2.0))


def test_the_engine_pattern_keeps_every_write():
    a, b = np.zeros(N), np.zeros(N)
    _arrays_as_arguments(a, b, N)
    assert _written(a, b)
    t = (np.zeros(N), np.zeros(N))
    _driver_unpacks(t, N)
    assert _written(*t)
    sx = SuctionPlateArrays(*(np.zeros(N) for _ in SuctionPlateArrays._fields))
    _driver_takes_fields(sx, N)
    assert _written(sx.ext_force, sx.ext_torque)
    assert not np.any(sx.params) and not np.any(sx.plate_xi)  # the other fields untouched


@pytest.mark.xfail(
    strict=True,
    reason="numba 0.68 loses writes through arrays unpacked from a tuple inside "
    "a parallel kernel; if this passes, numba fixed it: update this file and engine/arrays.py",
)
@pytest.mark.parametrize("kernel", [_inlined_helper_unpacks, _kernel_unpacks], ids=["inlined-helper", "kernel"])
def test_pitfall_writes_through_an_unpacked_tuple_in_a_parallel_kernel(kernel):
    t = (np.zeros(N), np.zeros(N))
    kernel(t, N)
    assert _written(*t)
