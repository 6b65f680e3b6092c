"""Observed order of accuracy of Euler / RK4 with the HSHAKE correction.

Prints the RMS end-point error against a converged reference and the observed
order (slope) for a flexible 5-bead chain in unbounded fluid (RPY) and for the
paper's rigid rhombic quadrimer sedimenting near a wall (RPYWall).

    python benchmarks/bench_order.py
"""

import json
import time

import numpy as np

from openmm_hshake.studies.accuracy import observed_orders, rpy_chain5
from openmm_hshake.constraints import (AngleConstraint, ConstraintSet, DistanceConstraint,
                                       TorsionConstraint)
from openmm_hshake.mobility import RPYWall

COMBOS = [("euler", "hshake"), ("rk4", "hshake"), ("rk4", "coupled"),
          ("rk4", "direct_correction"), ("rk4_projected", "hshake"), ("euler", "newton")]
STEPS = [10, 20, 40, 80]


def flexible_chain():
    """The 5-bead RPY chain of :func:`openmm_hshake.studies.accuracy.rpy_chain5`, δt = 0.2/μ0."""
    p = rpy_chain5()
    return p.x0, p.force_fn, p.mobility, p.constraints, 0.2 / p.mobility.stokes_mobility


def quadrimer_near_wall():
    d = 2.002
    b, c = np.zeros(3), np.array([d, 0.0, 0.0])
    e = np.array([np.cos(np.pi / 3), np.sin(np.pi / 3), 0.0])
    x = np.array([b + d * e, b, c, c + d * e])
    rot = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], float)  # plane vertical
    tilt = np.array([[np.cos(0.5), 0, np.sin(0.5)], [0, 1, 0], [-np.sin(0.5), 0, np.cos(0.5)]])
    x = x @ rot.T @ tilt.T
    x[:, 2] += 4.0 - x[:, 2].min()
    cs = ConstraintSet([DistanceConstraint(0, 1, d), DistanceConstraint(1, 2, d),
                        DistanceConstraint(2, 3, d), AngleConstraint(0, 1, 2, np.pi / 3),
                        AngleConstraint(1, 2, 3, 2 * np.pi / 3),
                        TorsionConstraint(0, 1, 2, 3, 0.0)])
    f = np.zeros((4, 3))
    f[:, 2] = -1.0
    f[:, 0] = 0.3
    mob = RPYWall(1.0, 1.0)
    return x, (lambda y: f), mob, cs, 1.0 / mob.stokes_mobility


def main():
    for name, scene in [("flexible chain, RPY", flexible_chain),
                        ("rigid quadrimer near wall, RPYWall", quadrimer_near_wall)]:
        x, fn, mob, cs, t_end = scene()
        start = time.perf_counter()
        res = observed_orders(x, fn, mob, cs, t_end, STEPS, COMBOS)
        print(f"\n{name}: end time {t_end:g}, steps {STEPS} "
              f"({time.perf_counter() - start:.1f} s)")
        for (scheme, solver), (errs, orders) in res.items():
            print(f"  {scheme:5s} + {solver:18s} errors "
                  + " ".join(f"{e:9.2e}" for e in errs)
                  + "   orders " + " ".join(f"{o:5.2f}" for o in orders))
            print(json.dumps({"scene": name, "scheme": scheme, "solver": solver,
                              "steps": STEPS, "errors": errs.tolist(),
                              "orders": orders.tolist()}))


if __name__ == "__main__":
    main()
