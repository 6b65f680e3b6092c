"""One overdamped step: predictor (Euler or RK4) followed by the constraint solve.

The equation of motion is the Stokesian one with torque-free spheres,
dr/dt = μ(r)·F(r) (Kutteh 2004, Eq. 3 with T = 0).  A step is

1. the unconstrained predictor r'(t0 + δt): Euler (Eq. 9) or the classic
   four-stage Runge–Kutta (Eqs. 10–11), re-evaluating μ and F at each stage;
   with ``solver="direct"`` or ``"direct_correction"`` each stage's velocity
   is the direct method's projected velocity (Sec. II);
2. the correction of Eq. (12), with μ and ∇σ at t0 (:func:`hshake.solve`).

Warnings
--------
The correction uses the mobility and gradients at t0 only, so the combination
RK4 + correction is not fourth order in general: the order actually achieved
is measured and reported in ``docs/accuracy.md``.  With
``solver="direct_correction"`` every RK4 stage is projected onto the
constraint manifold's tangent space, which restores the higher order.
"""

from __future__ import annotations

import time

import numpy as np

from . import hshake
from .errors import NonFiniteForceError
from .results import StepReport

__all__ = ["SCHEMES", "step", "predict"]

SCHEMES = ("euler", "rk4")


def _check_forces(forces, where):
    forces = np.asarray(forces, dtype=np.float64)
    bad = ~np.isfinite(forces).all(axis=1)
    if bad.any():
        idx = np.flatnonzero(bad)
        raise NonFiniteForceError(
            f"non-finite force on particle(s) {idx[:10].tolist()} at {where}", idx)
    return forces


def predict(x0, force_fn, mobility, dt, scheme="euler", constraints=None, projected=False,
            forces0=None):
    """Unconstrained (or direct-method) predictor r'(t0 + δt).

    Parameters
    ----------
    x0 : (n, 3) ndarray
    force_fn : callable
        ``force_fn(x) -> (n, 3)`` forces at positions x.
    mobility : MobilityModel
    dt : float
    scheme : {"euler", "rk4"}
    constraints : ConstraintSet, optional
        Needed when ``projected`` is true.
    projected : bool
        Use the direct method's constrained velocities at every stage.
    forces0 : (n, 3) ndarray, optional
        Forces at x0, if already known.

    Returns
    -------
    x_pred : (n, 3) ndarray
    n_forces : int
        Force evaluations made (counting ``forces0`` as one).
    n_products : int
        Mobility products made.
    """
    counts = {"forces": 0, "products": 0}

    def velocity(x, f=None, where="t0"):
        if f is None:
            f = force_fn(x)
        counts["forces"] += 1
        f = _check_forces(f, where)
        if projected:
            u, p = hshake.projected_velocities(x, f, constraints, mobility)
        else:
            u, p = mobility.apply(x, f), 1
        counts["products"] += p
        return u

    k1 = velocity(x0, forces0)
    if scheme == "euler":
        x_pred = x0 + dt * k1  # Eq. (9)
    elif scheme == "rk4":
        # Eqs. (10)-(11): classic Runge–Kutta, μ and F re-evaluated at each stage
        k2 = velocity(x0 + 0.5 * dt * k1, where="RK4 stage 2")
        k3 = velocity(x0 + 0.5 * dt * k2, where="RK4 stage 3")
        k4 = velocity(x0 + dt * k3, where="RK4 stage 4")
        x_pred = x0 + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    else:
        raise ValueError(f"unknown scheme {scheme!r}; choose one of {SCHEMES}")
    return x_pred, counts["forces"], counts["products"]


def step(x0, force_fn, mobility, constraints, dt, scheme="euler", solver="hshake",
         tolerance=1e-6, max_iterations=1000, platform=None, forces0=None):
    """Advance positions by one time step.

    Parameters
    ----------
    x0 : (n, 3) ndarray
        Positions at t0 (float64; not modified).
    force_fn : callable
        ``force_fn(x) -> (n, 3)`` non-constraint forces.
    mobility : MobilityModel
    constraints : ConstraintSet
    dt : float
    scheme : {"euler", "rk4"}
    solver : str
        One of :data:`openmm_hshake.hshake.SOLVERS`.
    tolerance, max_iterations, platform
        Passed to :func:`openmm_hshake.hshake.solve`.
    forces0 : (n, 3) ndarray, optional
        Forces at x0 if already computed.

    Returns
    -------
    x : (n, 3) ndarray
        Positions at t0 + δt.
    report : StepReport
    """
    start = time.perf_counter()
    x0 = np.asarray(x0, dtype=np.float64)
    projected = solver in ("direct", "direct_correction")
    x_pred, n_forces, n_products = predict(x0, force_fn, mobility, dt, scheme,
                                           constraints, projected, forces0)
    x, result = hshake.solve(x_pred, x0, constraints, mobility, dt, solver=solver,
                             tolerance=tolerance, max_iterations=max_iterations,
                             platform=platform)
    report = StepReport(scheme=scheme, solve=result, n_force_evaluations=n_forces,
                        n_mobility_products=n_products + result.n_mobility_products,
                        wall_time=time.perf_counter() - start)
    return x, report
