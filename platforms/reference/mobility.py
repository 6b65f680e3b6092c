"""Reference (numpy) mobility kernels: RPY, Rotne–Prager–Blake, free draining.

Dense matrices assembled from the pair blocks of
:mod:`openmm_hshake.hydro.blocks`, written for readability: every other
platform is tested against these functions.
"""

from __future__ import annotations

import numpy as np

from openmm_hshake.hydro.blocks import grand_blocks

__all__ = ["mobility_matrix", "mobility_apply", "mobility_pair_blocks"]


def _all_pairs(n):
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    return i.ravel(), j.ravel()


def _assemble(blocks, n):
    """(n*n, 3, 3) row-major blocks -> dense (3n, 3n), particle-major."""
    return blocks.reshape(n, n, 3, 3).transpose(0, 2, 1, 3).reshape(3 * n, 3 * n)


def mobility_matrix(x, a, eta, model, rotation=False):
    n = len(x)
    i, j = _all_pairs(n)
    uf, wf, wt = grand_blocks(x, i, j, a, eta, model)
    UF = _assemble(uf, n)
    if not rotation:
        return UF
    WF = _assemble(wf, n)
    WT = _assemble(wt, n)
    # M_UT,ij = (M_WF,ji)^T, i.e. the big UT block is WF transposed
    return np.block([[UF, WF.T], [WF, WT]])


def mobility_apply(x, a, eta, model, forces, torques=None):
    n = len(x)
    f = np.asarray(forces, dtype=float).reshape(3 * n)
    if torques is None:
        u = mobility_matrix(x, a, eta, model, rotation=False) @ f
        return u.reshape(n, 3), None
    t = np.asarray(torques, dtype=float).reshape(3 * n)
    m = mobility_matrix(x, a, eta, model, rotation=True)
    v = m @ np.concatenate([f, t])
    return v[: 3 * n].reshape(n, 3), v[3 * n:].reshape(n, 3)


def mobility_pair_blocks(x, a, eta, model, i, j):
    uf, _, _ = grand_blocks(x, i, j, a, eta, model)
    return uf
