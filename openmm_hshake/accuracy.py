"""Observed order of accuracy of scheme + solver combinations.

The global error at a fixed end time is measured against a reference run of
the same scene with a much smaller time step, and the observed order is the
slope of log(error) against log(δt).  Used by the tests and by
``benchmarks/bench_order.py``.
"""

from __future__ import annotations

import numpy as np

from . import dynamics

__all__ = ["integrate", "observed_orders"]


def integrate(x0, force_fn, mobility, constraints, t_end, n_steps, scheme, solver,
              tolerance=1e-14, max_iterations=10000):
    """Positions after ``n_steps`` equal steps from 0 to ``t_end``."""
    x = np.array(x0, dtype=float)
    dt = t_end / n_steps
    for _ in range(n_steps):
        x, _ = dynamics.step(x, force_fn, mobility, constraints, dt, scheme=scheme,
                             solver=solver, tolerance=tolerance,
                             max_iterations=max_iterations)
    return x


def observed_orders(x0, force_fn, mobility, constraints, t_end, step_counts, combos,
                    reference_steps=None, tolerance=1e-14):
    """RMS end-point errors and observed orders for each (scheme, solver).

    Parameters
    ----------
    step_counts : sequence of int
        Numbers of steps, increasing (δt = t_end / k).
    combos : sequence of (scheme, solver)
    reference_steps : int, optional
        Steps of the reference run (RK4 with projected stages plus the final
        correction, the most accurate combination); default 16× the largest
        of ``step_counts``.

    Returns
    -------
    dict
        ``{(scheme, solver): (errors, orders)}`` with ``errors`` of shape
        ``(len(step_counts),)`` and ``orders`` the successive slopes.
    """
    ref_steps = reference_steps or 16 * max(step_counts)
    ref = integrate(x0, force_fn, mobility, constraints, t_end, ref_steps, "rk4",
                    "direct_correction", tolerance)
    out = {}
    ks = np.asarray(step_counts, dtype=float)
    for scheme, solver in combos:
        errs = np.array([
            np.sqrt(np.mean((integrate(x0, force_fn, mobility, constraints, t_end, k, scheme,
                                       solver, tolerance) - ref) ** 2))
            for k in step_counts])
        orders = np.log(errs[:-1] / errs[1:]) / np.log(ks[1:] / ks[:-1])
        out[(scheme, solver)] = (errs, orders)
    return out
