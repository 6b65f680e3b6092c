"""Small helpers shared by several test modules (importable: tests/ is on sys.path)."""

import numpy as np


def random_rotation(rng):
    """A uniformly random proper rotation matrix (QR of a Gaussian matrix)."""
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def grand_blocks(m6, n, i, j):
    """The four 3x3 blocks (UF, UT, WF, WT) of target i and source j of a 6n grand matrix."""
    t = slice(3 * i, 3 * i + 3)
    s = slice(3 * j, 3 * j + 3)
    rt = slice(3 * n + 3 * i, 3 * n + 3 * i + 3)
    rs = slice(3 * n + 3 * j, 3 * n + 3 * j + 3)
    return {"UF": m6[t, s], "UT": m6[t, rs], "WF": m6[rt, s], "WT": m6[rt, rs]}


def one_bead_context(expression, integrator, x0=(0.0, 0.0, 0.0), **parameters):
    """A Reference Context of one bead in the external potential ``expression`` (kJ/mol)
    with the given global parameters, at ``x0`` (nm), integrated by ``integrator``."""
    import openmm as mm

    system = mm.System()
    system.addParticle(1.0)
    force = mm.CustomExternalForce(expression)
    for name, value in parameters.items():
        force.addGlobalParameter(name, value)
    force.addParticle(0, [])
    system.addForce(force)
    context = mm.Context(system, integrator, mm.Platform.getPlatformByName("Reference"))
    context.setPositions([list(x0)])
    return context
