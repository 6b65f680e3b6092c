"""Order of accuracy of the schemes, measured against a converged reference run.

The paper's RK4 + HSHAKE takes the correction with μ and ∇σ at t0 only, so
its global error is first order whatever the predictor; RK4 with each stage
projected on the constraint tangent space (solver "direct_correction") keeps
fourth order.  See docs/accuracy.md.
"""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
from bench_order import flexible_chain, quadrimer_near_wall  # noqa: E402

from openmm_hshake.studies.accuracy import observed_orders  # noqa: E402


@pytest.mark.parametrize("scene", [flexible_chain, quadrimer_near_wall],
                         ids=["flexible_chain", "quadrimer_wall"])
def test_observed_orders(scene):
    x, fn, mob, cs, t_end = scene()
    res = observed_orders(x, fn, mob, cs, t_end, [8, 16, 32],
                          [("euler", "hshake"), ("rk4", "hshake"),
                           ("rk4_projected", "hshake")], reference_steps=256)
    _, euler = res[("euler", "hshake")]
    _, rk4 = res[("rk4", "hshake")]
    _, projected = res[("rk4_projected", "hshake")]
    assert np.all(np.abs(euler - 1.0) < 0.1)
    assert np.all(np.abs(rk4 - 1.0) < 0.1)  # first order: the t0 correction dominates
    assert projected[0] > 3.7
