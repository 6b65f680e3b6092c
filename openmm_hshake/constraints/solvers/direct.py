"""The direct method (Kutteh 2004, Sec. II, Eqs. 5–6): constraint forces in the velocities.

``direct`` applies no position correction: the predictor uses the projected
velocities of :func:`projected_velocities`, and the constraints drift.
``direct_correction`` follows it by the Appendix's drift correction, the
HSHAKE iteration (:mod:`.gauss_seidel`) on the direct-method positions.
"""

from __future__ import annotations

import numpy as np

from ..._linalg import serial_blas
from ...errors import ConstraintGeometryError
from .base import block_matrix, jacobian_dense, scatter_to_particles

__all__ = ["projected_velocities"]


def projected_velocities(x, forces, constraints, mobility):
    """Velocities of the direct method, Sec. II (Eqs. 5–6).

    U = μ(F + F^c) with constraint forces F^c = −Σ_k λ_k ∇σ_k, where
    A λ = b, A = ∇σ·μ·∇σ and b_k = ∇σ_k·μF, so that dσ/dt = 0.  This is the
    mobility-metric projection U = (I − μG(GᵀμG)⁻¹Gᵀ) μF.

    Returns
    -------
    U : (n, 3) ndarray
    n_products : int
        Mobility products used (the dense μ on P_c counts as |P_c|).
    """
    u0 = mobility.apply(x, forces)
    cs = constraints
    if len(cs) == 0:
        return u0, 1
    n = len(x)
    c = cs.constrained_particles
    grad = cs.gradients(x)
    jac = jacobian_dense(cs, grad, c, n)
    mu_cc = block_matrix(mobility, x, c)
    try:
        with serial_blas():
            a = jac @ mu_cc @ jac.T
            b = jac @ u0[c].reshape(-1)
            lam = np.linalg.solve(a, b)
    except np.linalg.LinAlgError as exc:
        raise ConstraintGeometryError(
            f"direct method: A = ∇σ·μ·∇σ is singular ({exc}); the constraint set is "
            "redundant or its geometry degenerate") from exc
    fc = -scatter_to_particles(lam[:, None, None] * grad, cs.indices, n)
    return u0 + mobility.apply(x, fc), 2 + len(c)
