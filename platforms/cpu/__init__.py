"""The ``cpu`` platform: numba-compiled kernels, parallel over cores.

Implements the kernel protocol of :mod:`openmm_hshake.platforms.protocol` with
the same results as the ``reference`` platform (to rounding), but

* ``mobility_apply`` is matrix-free: memory is O(n · threads), so n = 10⁴
  beads and more work;
* the torque-free product evaluates each unordered pair once (M_ji = M_ij^T)
  in a vectorised, branch-free inner loop.

The kernels are compiled on first use and cached on disk (``cache=True``).
"""

from __future__ import annotations

import math
from contextlib import contextmanager

import numba
import numpy as np

from . import mobility as _k
from .constraints import (constraint_gradients, constraint_singularities, constraint_values,
                          hshake_dense_iterations, stage_one_sweep)

PLATFORM_NAME = "cpu"

__all__ = ["mobility_apply", "mobility_matrix", "mobility_pair_blocks", "constraint_values",
           "constraint_gradients", "constraint_singularities", "stage_one_sweep",
           "hshake_dense_iterations", "PLATFORM_NAME"]


# Below this many pair evaluations a product runs on the calling thread only:
# waking the thread pool costs more than the work (and, on a loaded machine,
# a parallel region waits for its slowest thread to be scheduled).
SERIAL_PAIRS = 1 << 16


@contextmanager
def _threads_for(pairs):
    """Limit numba to one thread for small jobs; yields the chunk count."""
    current = numba.get_num_threads()
    if pairs >= SERIAL_PAIRS or current == 1:
        yield current
        return
    numba.set_num_threads(1)
    try:
        yield 1
    finally:
        numba.set_num_threads(current)


def _prefactors(a, eta):
    """1/(6πηa), 1/(8πηa²), 1/(8πηa³): the UF, WF/UT and WT prefactors."""
    return (1.0 / (6.0 * math.pi * eta * a), 1.0 / (8.0 * math.pi * eta * a * a),
            1.0 / (8.0 * math.pi * eta * a**3))


def mobility_matrix(x, a, eta, model, rotation=False):
    code = _k.MODEL_CODES[model]
    pos, b = _k.prepare(x, a, code)
    puf, pwf, pwt = _prefactors(a, eta)
    return _k.matrix(pos, b, code, bool(rotation), puf, pwf, pwt)


def mobility_apply(x, a, eta, model, forces, torques=None):
    code = _k.MODEL_CODES[model]
    n = len(x)
    puf, pwf, pwt = _prefactors(a, eta)
    f = np.asarray(forces, dtype=np.float64).reshape(n, 3)
    if code == 0:  # free draining: no pair sum at all
        u = puf * f
        if torques is None:
            return u, None
        return u, pwt * np.asarray(torques, dtype=np.float64).reshape(n, 3)
    pos, b = _k.prepare(x, a, code)
    damped = code == 2
    rot = torques is not None
    d = np.empty((9, n))
    d[:3] = pos
    d[3:6] = f.T
    if rot:
        d[6:] = np.asarray(torques, dtype=np.float64).reshape(n, 3).T
    else:
        d[6:] = 0.0
    if damped:
        d[3:] *= b
    with _threads_for(n * n * (4 if rot else 1) // 2) as nchunk:
        acc = np.zeros((nchunk, 6, n))
        _k.apply_pairs(d, damped, rot, puf, pwf, pwt, acc)
    out = acc.sum(axis=0)
    if damped:
        out *= b
    if not rot:
        return np.ascontiguousarray(puf * out[:3].T), None
    return np.ascontiguousarray(out[:3].T), np.ascontiguousarray(out[3:].T)


def mobility_pair_blocks(x, a, eta, model, i, j):
    code = _k.MODEL_CODES[model]
    pos, b = _k.prepare(x, a, code)
    puf, _, _ = _prefactors(a, eta)
    ii = np.ascontiguousarray(i, dtype=np.int64)
    jj = np.ascontiguousarray(j, dtype=np.int64)
    return _k.pair_blocks(pos, b, code, puf, ii, jj)
