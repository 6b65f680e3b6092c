"""Result objects for constraint solves and integration steps.

Field names follow :class:`scipy.optimize.OptimizeResult` where a counterpart
exists (``success``, ``status``, ``message``, ``nit``), with
``n_mobility_products`` in the role of ``nfev``.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field, fields, replace

import numpy as np

__all__ = ["SolveStatus", "ConstraintSolveResult", "StepReport", "RunningStatistics",
           "StableStepEstimate"]


class SolveStatus(enum.IntEnum):
    """Outcome of a constraint solve; compares equal to the integers of release 0.1.0.

    The values never change meaning (they are part of the public results).
    """

    CONVERGED = 0
    NOT_CONVERGED = 1  # the iteration limit was reached
    SINGULAR = 2
    NON_FINITE = 3
    NOTHING_TO_SOLVE = 4
    DIVERGED = 5
    DRIFTED = 6  # the uncorrected "direct" method, beyond tolerance

    @property
    def success(self):
        """Whether every constraint ends within tolerance."""
        return self in (SolveStatus.CONVERGED, SolveStatus.NOTHING_TO_SOLVE)


# status -> message, as scipy's solvers keep them
_STATUS_MESSAGES = {
    SolveStatus.CONVERGED: "converged: every constraint is within tolerance",
    SolveStatus.NOT_CONVERGED: "maximum number of iterations reached",
    SolveStatus.SINGULAR: "singular constraint geometry",
    SolveStatus.NON_FINITE: "non-finite positions during the solve",
    SolveStatus.NOTHING_TO_SOLVE: "no constraints: nothing to solve",
    SolveStatus.DIVERGED: "diverged: the residual ran away (the time step is too long for "
                          "the correction)",
    SolveStatus.DRIFTED: "not corrected: the direct method applies no correction, and the "
                         "constraints have drifted beyond tolerance",
}


class _Printable:
    def __repr__(self):
        parts = []
        for f in fields(self):
            value = getattr(self, f.name)
            text = f"array(shape={value.shape})" if isinstance(value, np.ndarray) \
                else repr(value)
            if f.metadata.get("unit"):
                text += f" {f.metadata['unit']}"
            parts.append(f"{f.name:>22}: " + text.replace("\n", "\n" + " " * 24))
        return f"{type(self).__name__}(\n" + "\n".join(parts) + "\n)"


@dataclass(frozen=True, repr=False)
class ConstraintSolveResult(_Printable):
    """Diagnostics of one constraint solve.

    Attributes
    ----------
    success : bool
        Whether every constraint ended within tolerance.
    status : SolveStatus
        An :class:`enum.IntEnum`, equal to the integers of 0.1.0:
        0 converged, 1 iteration limit, 2 singular geometry, 3 non-finite,
        4 nothing to solve, 5 diverged, 6 drifted beyond tolerance under the
        uncorrected ``"direct"`` method (which does not raise).
    message : str
    solver : str
        One of :data:`openmm_hshake.constraints.solvers.SOLVERS`.
    nit : int
        Iterations (for HSHAKE: stage I + stage II cycles).
    residual : float
        Largest relative violation |σ_k| / scale_k at the end.
    worst_constraint : int
        Index of the constraint holding ``residual`` (-1 if none).
    worst_particles : tuple of int
        Its particles.
    n_mobility_products : int
        Matrix-free mobility products used: one for the second part (when
        there are unconstrained particles), one per stage II when more than
        :data:`~openmm_hshake.constraints.solvers.base.STAGE_TWO_DENSE_LIMIT`
        particles are constrained
        (below it stage II uses the dense μ on P_c), one per Krylov
        iteration of the matrix-free Newton solver.
    n_block_evaluations : int
        Evaluations of mobility blocks: one, either the local 3×3 blocks of
        stage I or the dense μ on the constrained particles P_c (up to
        that limit of them), which serves stage I, stage II and the
        coupled and Newton solvers alike.
    krylov_iterations : int
        Krylov (GMRES) iterations of the matrix-free Newton solver; each is
        one mobility product, already counted in ``n_mobility_products``.
    multipliers : ndarray
        The accumulated undetermined parameters γ_k (Eq. 31).
    """

    success: bool
    status: int
    message: str
    solver: str
    nit: int
    residual: float
    worst_constraint: int
    worst_particles: tuple = ()
    n_mobility_products: int = 0
    n_block_evaluations: int = 0
    krylov_iterations: int = 0
    multipliers: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @classmethod
    def make(cls, status, **kw):
        status = SolveStatus(status)
        return cls(success=status.success, status=status, message=_STATUS_MESSAGES[status],
                   **kw)


@dataclass(frozen=True, repr=False)
class StepReport(_Printable):
    """Diagnostics of one integration step.

    Attributes
    ----------
    scheme : str
        ``"euler"``, ``"rk4"`` or ``"rk4_projected"``.
    solve : ConstraintSolveResult
        The constraint correction at the end of the step.
    n_force_evaluations : int
        Force evaluations (1 for Euler, 4 for RK4).
    n_mobility_products : int
        Mobility products of predictor and correction together.
    wall_time : float
        Seconds spent in the step.
    kernel_calls : dict
        Mobility kernel calls (``apply``, ``pair_blocks``, ``matrix``) and
        stage I sweeps (``stage_one_sweep``) made by the step: what the scene
        needed, and nothing else.
    n_substeps : int
        1, or the number of sub-steps when automatic step halving split the
        step (:func:`openmm_hshake.dynamics.advance`).
    halvings : int
        How many times the step was halved (0: never): the smallest
        sub-step is δt/2^halvings.
    timestep : float
        The time the step advanced, ps (the sum over its sub-steps).
    energy : float
        Potential energy of the integration force groups at the end, kJ/mol
        (NaN when the energy check is off).
    max_displacement : float
        Largest displacement of a bead in the step's last sub-step, nm.
    error_estimate : float
        Largest local error estimate of an embedded pair over the beads, nm
        (NaN for a scheme without one).
    substep_reasons : tuple of str
        The errors that made the step use sub-steps (or, for an adaptive
        step, refuse tries): ``"EnergyIncreaseError"``,
        ``"DisplacementLimitError"``, ``"ConvergenceError"``,
        ``"WallPenetrationError"``, ``"ConstraintGeometryError"``,
        ``"error_estimate"``.
    rejections : int
        Tries an adaptive step refused before the accepted one.
    final_halvings : int
        How many times the step's last sub-step was halved: the depth that
        the end of the step needed (the integrator starts the next step
        there).
    """

    scheme: str
    solve: ConstraintSolveResult
    n_force_evaluations: int
    n_mobility_products: int
    wall_time: float = field(metadata={"unit": "s"})
    kernel_calls: dict = field(default_factory=dict)
    n_substeps: int = 1
    halvings: int = 0
    timestep: float = field(default=float("nan"), metadata={"unit": "ps"})
    energy: float = field(default=float("nan"), metadata={"unit": "kJ/mol"})
    max_displacement: float = field(default=float("nan"), metadata={"unit": "nm"})
    error_estimate: float = field(default=float("nan"), metadata={"unit": "nm"})
    substep_reasons: tuple = ()
    rejections: int = 0
    final_halvings: int = 0

    def merged(self, earlier, wall_time):
        """This report combined with the one of an earlier sub-step."""
        calls = {k: self.kernel_calls.get(k, 0) + earlier.kernel_calls.get(k, 0)
                 for k in set(self.kernel_calls) | set(earlier.kernel_calls)}
        solve = replace(self.solve, nit=self.solve.nit + earlier.solve.nit,
                        residual=max(self.solve.residual, earlier.solve.residual),
                        n_mobility_products=(self.solve.n_mobility_products
                                             + earlier.solve.n_mobility_products))
        return replace(self, solve=solve,
                       n_force_evaluations=self.n_force_evaluations + earlier.n_force_evaluations,
                       n_mobility_products=self.n_mobility_products + earlier.n_mobility_products,
                       wall_time=wall_time, kernel_calls=calls,
                       n_substeps=self.n_substeps + earlier.n_substeps,
                       halvings=max(self.halvings, earlier.halvings) + 1,
                       final_halvings=self.final_halvings + 1,
                       timestep=self.timestep + earlier.timestep,
                       max_displacement=max(self.max_displacement, earlier.max_displacement),
                       error_estimate=max(self.error_estimate, earlier.error_estimate),
                       substep_reasons=tuple(sorted(set(self.substep_reasons)
                                                    | set(earlier.substep_reasons))))

    @property
    def nit(self):
        return self.solve.nit

    @property
    def residual(self):
        return self.solve.residual


class RunningStatistics:
    """Running averages over steps, like the paper's Tables II and III."""

    def __init__(self):
        self.reset()

    def reset(self):
        self.n_steps = 0
        self.total_iterations = 0
        self.max_iterations = 0
        self.total_mobility_products = 0
        self.total_force_evaluations = 0
        self.max_residual = 0.0
        self.total_wall_time = 0.0
        self.halved_steps = 0
        self.total_substeps = 0
        self.max_halvings = 0
        self.rejections = 0
        self.substep_reasons = {}
        self.total_time_ps = 0.0
        self.min_timestep_ps = float("inf")
        self.max_timestep_ps = 0.0

    def __setstate__(self, state):  # a pickle of release 0.1.0 lacks the newer counters
        self.reset()
        self.__dict__.update(state)

    def add(self, report):
        self.n_steps += 1
        self.total_iterations += report.solve.nit
        self.max_iterations = max(self.max_iterations, report.solve.nit)
        self.total_mobility_products += report.n_mobility_products
        self.total_force_evaluations += report.n_force_evaluations
        self.max_residual = max(self.max_residual, report.solve.residual)
        self.total_wall_time += report.wall_time
        self.halved_steps += int(report.halvings > 0)
        self.total_substeps += report.n_substeps
        self.max_halvings = max(self.max_halvings, report.halvings)
        self.rejections += report.rejections
        for reason in report.substep_reasons:
            self.substep_reasons[reason] = self.substep_reasons.get(reason, 0) + 1
        dt = report.timestep
        if dt == dt:  # not NaN
            self.total_time_ps += dt
            self.min_timestep_ps = min(self.min_timestep_ps, dt)
            self.max_timestep_ps = max(self.max_timestep_ps, dt)

    @property
    def mean_iterations(self):
        """Mean constraint iterations per step."""
        return self.total_iterations / self.n_steps if self.n_steps else 0.0

    @property
    def mean_mobility_products(self):
        return self.total_mobility_products / self.n_steps if self.n_steps else 0.0

    def as_dict(self):
        return {
            "n_steps": self.n_steps,
            "mean_iterations": self.mean_iterations,
            "max_iterations": self.max_iterations,
            "mean_mobility_products": self.mean_mobility_products,
            "total_force_evaluations": self.total_force_evaluations,
            "max_residual": self.max_residual,
            "total_wall_time": self.total_wall_time,
            "halved_steps": self.halved_steps,
            "total_substeps": self.total_substeps,
            "max_halvings": self.max_halvings,
            "rejections": self.rejections,
            "substep_reasons": dict(self.substep_reasons),
            "total_time_ps": self.total_time_ps,
            "min_timestep_ps": self.min_timestep_ps if self.n_steps else float("nan"),
            "max_timestep_ps": self.max_timestep_ps if self.n_steps else float("nan"),
        }

    def __repr__(self):
        return f"RunningStatistics({self.as_dict()})"


@dataclass(frozen=True, repr=False)
class StableStepEstimate(_Printable):
    """The largest stable explicit step at some positions (:func:`~openmm_hshake.dynamics.estimate_stable_timestep`).

    Attributes
    ----------
    timestep : float
        The estimate, ps (``inf`` when no force is stiff there).
    stiffness : float
        λ, the largest eigenvalue of μ·(−∂F/∂x) found, 1/ps.
    scheme : str
        The scheme the estimate is for.
    stability_limit : float
        The scheme's stability interval on the negative real axis (2 for Euler):
        ``timestep = stability_limit / stiffness``.
    nit : int
        Power iterations (each two force evaluations and one mobility product).
    converged : bool
        Whether λ settled to 2 %.
    """

    timestep: float
    stiffness: float
    scheme: str
    stability_limit: float
    nit: int
    converged: bool

    @property
    def seconds(self):
        """:attr:`timestep` in seconds."""
        return self.timestep * 1e-12
