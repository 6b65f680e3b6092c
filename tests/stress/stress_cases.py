"""Stiff and extreme scenes for the stress tests and ``benchmarks/stability_search.py``.

Every case is a :class:`Problem`: start positions, a force function, a
mobility, the constraints and the checks that tell a correct run from a
wrong one.  :func:`run_trial` integrates a problem for a few steps with
:func:`openmm_hshake.dynamics.advance` and checks, at *every* step and
independently of the solver's own report:

* the positions are finite;
* every constraint is within tolerance (recomputed with
  :meth:`ConstraintSet.residuals`);
* no bead centre is below the wall (wall mobilities);
* the case's physical invariant (rigid motion of a rigid cluster, the
  second-part flow of the free beads, the centroid of a symmetric pair);
* for cases with a potential energy, that the energy does not rise
  (overdamped dynamics is a gradient flow: a rising energy means the
  explicit step is unstable).

A trial ends in success, in a *clear* failure (an :class:`HSHAKEError`:
ConvergenceError, ConstraintGeometryError, WallPenetrationError,
NonFiniteForceError, ...) or in a *silent* failure (a NaN, a violated
constraint, a bead below the wall, a broken invariant, an energy rise, or an
exception that is not a package error).  The stress tests demand that
silent failures never happen, except the energy rise of stiff forces beyond
the explicit stability limit, which no constraint solver can see.

Physical units: the paper's beads, D = 1 µm in water (η = 1e-3 Pa·s), the
sedimentation force F_s = 5.1313e-15 N per bead, in OpenMM's MD units
(nm, ps, kJ/mol).  A free bead under F_s moves 0.544 D per second.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field

import numpy as np
import openmm.unit as u

from openmm_hshake import builders, dynamics, units
from openmm_hshake.constraints import geometry
from openmm_hshake.constraints import (AngleConstraint, ConstraintSet, DistanceConstraint,
                                       TorsionConstraint)
from openmm_hshake.errors import ConvergenceError, HSHAKEError
from openmm_hshake.mobility import RPY, RPYWall

__all__ = ["DIAMETER", "RADIUS", "VISCOSITY", "F_S", "KT", "PS_PER_S", "Problem", "Trial",
           "run_trial", "CASES", "make", "stokes_dt", "openmm_context", "context_state"]

DIAMETER = 1000.0  # nm
RADIUS = 0.5 * DIAMETER
VISCOSITY = float(units.to_md(1e-3 * u.pascal * u.second, units.VISCOSITY))
F_S = float(units.to_md(5.1313e-15 * u.newton, units.FORCE))  # kJ/mol/nm
KT = float(units.thermal_energy(300.0 * u.kelvin).value_in_unit(units.ENERGY))
PS_PER_S = 1e12
MU0 = 1.0 / (6.0 * math.pi * VISCOSITY * RADIUS)


def stokes_dt(fraction, force=F_S):
    """δt (ps) in which a free bead under ``force`` moves ``fraction`` · D."""
    return fraction * DIAMETER / (MU0 * force)


def rpy(platform=None):
    return RPY(RADIUS, VISCOSITY, platform=platform)


def rpy_wall(platform=None):
    return RPYWall(RADIUS, VISCOSITY, wall_z=0.0, platform=platform)


@dataclass
class Problem:
    """One stress scene.

    Attributes
    ----------
    name, description : str
    x0 : (n, 3) ndarray
        Start positions (nm).
    forces : callable
        ``forces(x) -> (n, 3)`` in kJ/mol/nm.
    mobility : MobilityModel
    constraints : ConstraintSet
    scheme : str
    tolerance : float
    energy : callable or None
        Potential energy whose forces are ``forces`` (for the gradient-flow
        check), or None.
    invariant : callable or None
        ``invariant(problem, x_prev, x_new, dt, report) -> str or None``: a
        message when the step broke the case's physics.
    dt_start : float
        A δt (ps) that the search starts from.
    max_iterations : int
    """

    name: str
    description: str
    x0: np.ndarray
    forces: object
    mobility: object
    constraints: ConstraintSet
    scheme: str = "euler"
    tolerance: float = 1e-6
    energy: object = None
    invariant: object = None
    dt_start: float = field(default_factory=lambda: stokes_dt(0.01))
    max_iterations: int = 1000
    constant_forces: np.ndarray | None = None

    def __post_init__(self):
        if isinstance(self.forces, _Constant):
            self.constant_forces = self.forces.array

    @property
    def n(self):
        return len(self.x0)


@dataclass
class Trial:
    """Outcome of :func:`run_trial`."""

    ok: bool
    steps: int
    failure: dict | None
    nit_mean: float
    nit_max: int
    max_disp: float  # largest bead displacement in one step, in D
    halved_steps: int
    wall_time: float
    iterations: list = field(default_factory=list)

    @property
    def silent(self):
        """A failure that is not a package error: the thing that must never happen."""
        return self.failure is not None and not self.failure["clear"]

    def describe(self):
        if self.ok:
            return f"ok ({self.steps} steps, {self.nit_mean:.1f} it/step)"
        f = self.failure
        return f"{f['kind']} at step {f['step']}: {f['message']}"


def _energy_slack(e_prev, e_new, scale):
    return e_new - e_prev > 1e-9 * (abs(e_prev) + scale)


def run_trial(problem, dt, n_steps, solver="hshake", max_halvings=0, max_iterations=None):
    """Integrate ``problem`` for ``n_steps`` steps of ``dt`` (ps), checking every step."""
    cs = problem.constraints
    tol = problem.tolerance
    max_iterations = problem.max_iterations if max_iterations is None else max_iterations
    x = np.array(problem.x0, dtype=np.float64, copy=True)
    its, halved, max_disp = [], 0, 0.0
    start = time.perf_counter()
    e_prev = problem.energy(x) if problem.energy is not None else None
    failure = None
    k = 0
    for k in range(n_steps):
        try:
            x_new, report = dynamics.advance(
                x, problem.forces, problem.mobility, cs, dt, max_halvings=max_halvings,
                scheme=problem.scheme, solver=solver, tolerance=tol,
                max_iterations=max_iterations)
        except HSHAKEError as exc:
            kind = type(exc).__name__
            if isinstance(exc, ConvergenceError) and exc.result is not None:
                kind += " (diverged)" if exc.result.status == 5 else " (iteration limit)"
            failure = dict(kind=kind, message=str(exc), clear=True, step=k)
            break
        except Exception as exc:  # noqa: BLE001 - recorded, and a test failure
            failure = dict(kind=f"unclear {type(exc).__name__}", message=str(exc),
                           clear=False, step=k)
            break
        its.append(report.solve.nit)
        halved += int(report.halvings > 0)
        message = None
        if not np.isfinite(x_new).all():
            message = ("NaN", "non-finite positions returned without an exception")
        elif len(cs) and not cs.residuals(x_new).max() < tol * (1.0 + 1e-9):
            message = ("residual above tolerance",
                       f"relative residual {cs.residuals(x_new).max():.3e} returned as success")
        elif problem.mobility.has_wall and (x_new[:, 2] < 0.0).any():
            message = ("below the wall", f"bead at z = {x_new[:, 2].min():.4g} nm returned")
        elif problem.invariant is not None:
            broken = problem.invariant(problem, x, x_new, dt, report)
            if broken:
                message = ("invariant broken", broken)
        if message is None and problem.energy is not None:
            e_new = problem.energy(x_new)
            if _energy_slack(e_prev, e_new, KT):
                message = ("energy rise",
                           f"potential energy rose by {(e_new - e_prev) / KT:.3g} kT in one step")
            e_prev = e_new
        max_disp = max(max_disp, float(np.linalg.norm(x_new - x, axis=1).max()) / DIAMETER)
        if message is not None:
            failure = dict(kind=message[0], message=message[1], clear=False, step=k)
            break
        x = x_new
    ok = failure is None
    return Trial(ok=ok, steps=(n_steps if ok else k), failure=failure,
                 nit_mean=float(np.mean(its)) if its else float("nan"),
                 nit_max=int(max(its)) if its else 0, max_disp=max_disp,
                 halved_steps=halved, wall_time=time.perf_counter() - start,
                 iterations=its)


# ---------------------------------------------------------------------------
# helpers


def _random_unit_forces(rng, n, magnitude=F_S):
    """Random forces whose largest per-bead magnitude is ``magnitude``."""
    g = rng.normal(size=(n, 3))
    return magnitude * g / np.linalg.norm(g, axis=1).max()


class _Constant:
    """A constant force field (its array is kept for :func:`openmm_context`)."""

    def __init__(self, f):
        self.array = np.array(f, dtype=np.float64)
        self.array.setflags(write=False)

    def __call__(self, x):
        return self.array


def _constant(f):
    return _Constant(f)


def _linear_energy(f):
    return lambda x: -float(np.sum(f * x))


def _pair_distances(x):
    diff = x[:, None, :] - x[None, :, :]
    return np.sqrt(np.einsum("ijk,ijk->ij", diff, diff))


# ---------------------------------------------------------------------------
# the cases


def wall_chain(gap, n=8, platform=None):
    """Table IV: a straight chain parallel to the wall, bead centres at H = (0.5 + gap) D.

    Spacing 1.1 D, n − 1 distance constraints, F_s along x on every bead, RK4,
    χ = 1e-10 (Sec. IV D).  Without lubrication the Rotne–Prager–Blake
    mobility moves the rear beads towards the wall (U_z ≈ −7 % U_x), into the
    damped overlap region z < a, never below the wall.
    """
    x = np.zeros((n, 3))
    x[:, 0] = (np.arange(n) - 0.5 * (n - 1)) * 1.1 * DIAMETER
    x[:, 2] = (0.5 + gap) * DIAMETER
    cs = ConstraintSet([DistanceConstraint(i, i + 1, 1.1 * DIAMETER) for i in range(n - 1)])
    f = np.zeros((n, 3))
    f[:, 0] = F_S
    return Problem(f"wall_chain_gap_{gap:g}",
                   f"{n}-bead chain parallel to the wall at gap {gap:g} D (Table IV), F_s along x, RK4",
                   x, _constant(f), rpy_wall(platform), cs, scheme="rk4", tolerance=1e-10,
                   energy=None, dt_start=stokes_dt(0.01))


def wall_dimer_pushed(gap, platform=None):
    """A dimer lying on the wall at gap ``gap`` D, pushed into it (45°) and along it; Euler."""
    d = builders.GAP_FACTOR * DIAMETER
    x = np.array([[-0.5 * d, 0.0, 0.0], [0.5 * d, 0.0, 0.0]])
    x[:, 2] = (0.5 + gap) * DIAMETER
    cs = ConstraintSet([DistanceConstraint(0, 1, d)])
    f = np.tile(F_S * np.array([1.0, 0.0, -1.0]) / math.sqrt(2.0), (2, 1))
    return Problem(f"wall_dimer_pushed_gap_{gap:g}",
                   f"dimer on the wall at gap {gap:g} D, F_s at 45 degrees into the wall, Euler",
                   x, _constant(f), rpy_wall(platform), cs, energy=_linear_energy(f))


def _centroid_fixed(problem, x_prev, x_new, dt, report=None):
    c0, c1 = x_prev.mean(axis=0), x_new.mean(axis=0)
    if np.linalg.norm(c1 - c0) > 1e-9 * DIAMETER:
        return f"centroid of the symmetric pair moved by {np.linalg.norm(c1 - c0) / DIAMETER:.3g} D"
    return None


def pair(separation, constrained, platform=None):
    """Two beads at centre distance ``separation`` (in D).

    Free: pushed towards each other by ±F_s; by symmetry the centroid must
    not move, and the RPY overlap forms let the beads pass into overlap
    smoothly.  Constrained: a distance constraint at that separation, forces
    F_s x̂ and F_s ŷ (the pair translates and turns).
    """
    r = separation * DIAMETER
    x = np.array([[-0.5 * r, 0.0, 0.0], [0.5 * r, 0.0, 0.0]])
    if constrained:
        cs = ConstraintSet([DistanceConstraint(0, 1, r)])
        f = np.array([[F_S, 0.0, 0.0], [0.0, F_S, 0.0]])
        invariant = None
        label = "constrained"
    else:
        cs = ConstraintSet([], 2)
        f = np.array([[F_S, 0.0, 0.0], [-F_S, 0.0, 0.0]])
        invariant = _centroid_fixed
        label = "free"
    kind = "overlapping" if separation < 1.0 else "near contact"
    return Problem(f"pair_{label}_r_{separation:g}D",
                   f"two {kind} beads, centre distance {separation:g} D, {label}, RPY",
                   x, _constant(f), rpy(platform), cs, energy=_linear_energy(f),
                   invariant=invariant)


def long_chain(n, platform=None, seed=4):
    """A random self-avoiding chain of n beads (bond 1.1 D), random forces of size F_s."""
    particle = builders.chain(n, DIAMETER, 1.1 * DIAMETER, shape="random", seed=seed)
    x = np.array(particle.coordinates)
    f = _random_unit_forces(np.random.default_rng(n), n)
    return Problem(f"chain_{n}", f"random {n}-bead chain, {n - 1} distances, random forces F_s",
                   x, _constant(f), rpy(platform), particle.constraints,
                   energy=_linear_energy(f))


def random_force_chain(n=16, platform=None):
    """A 16-bead random chain under random forces: the large-step case."""
    problem = long_chain(n, platform, seed=3)
    problem.name = "large_step_chain_16"
    problem.description = ("random 16-bead chain, random forces F_s; δt set by the "
                           "displacement per step")
    return problem


def _lj(x, pairs, sigma, epsilon):
    """Lennard-Jones energy and forces over ``pairs`` (m, 2)."""
    i, j = pairs[:, 0], pairs[:, 1]
    rij = x[i] - x[j]
    r2 = np.einsum("ij,ij->i", rij, rij)
    s6 = (sigma * sigma / r2) ** 3
    energy = float(np.sum(4.0 * epsilon * (s6 * s6 - s6)))
    fmag = 24.0 * epsilon * (2.0 * s6 * s6 - s6) / r2  # F_i = fmag · r_ij
    f = np.zeros_like(x)
    np.add.at(f, i, fmag[:, None] * rij)
    np.add.at(f, j, -fmag[:, None] * rij)
    return energy, f


def lj_contacts(epsilon_kt=100.0, n=8, platform=None):
    """Two parallel chains in stiff Lennard-Jones contact, pressed together.

    Chains of n beads (bond 1.1 D) along x, 1.0 σ apart in y (σ = D: the
    zero of the LJ energy, force 24 ε/σ), LJ 6-12 with ε = ``epsilon_kt`` kT
    between all non-bonded beads, ±10 F_s pushing the chains together.
    """
    x = np.zeros((2 * n, 3))
    x[:n, 0] = x[n:, 0] = (np.arange(n) - 0.5 * (n - 1)) * 1.1 * DIAMETER
    x[:n, 1], x[n:, 1] = -0.5 * DIAMETER, 0.5 * DIAMETER
    cons = [DistanceConstraint(i, i + 1, 1.1 * DIAMETER) for i in range(n - 1)]
    cons += [DistanceConstraint(n + i, n + i + 1, 1.1 * DIAMETER) for i in range(n - 1)]
    cs = ConstraintSet(cons)
    bonded = {(c.particles[0], c.particles[1]) for c in cons}
    pairs = np.array([(i, j) for i in range(2 * n) for j in range(i + 1, 2 * n)
                      if (i, j) not in bonded], dtype=np.int64)
    eps = epsilon_kt * KT
    push = np.zeros((2 * n, 3))
    push[:n, 1], push[n:, 1] = 10.0 * F_S, -10.0 * F_S

    def forces(y):
        return _lj(y, pairs, DIAMETER, eps)[1] + push

    def energy(y):
        return _lj(y, pairs, DIAMETER, eps)[0] - float(np.sum(push * y))

    f0 = float(np.linalg.norm(forces(x), axis=1).max())
    return Problem(f"lj_contacts_eps_{epsilon_kt:g}kT",
                   f"two {n}-bead chains in LJ contact (ε = {epsilon_kt:g} kT, r = σ), pressed "
                   "by ±10 F_s", x, forces, rpy(platform), cs, energy=energy,
                   dt_start=stokes_dt(1e-3, f0))


def near_straight_angle(angle_deg, platform=None):
    """Three beads (bonds 1.1 D) with distance and angle constraints at ``angle_deg``."""
    alpha = math.radians(angle_deg)
    bond = 1.1 * DIAMETER
    x = np.array([[-bond, 0.0, 0.0], [0.0, 0.0, 0.0],
                  [bond * math.cos(math.pi - alpha), bond * math.sin(math.pi - alpha), 0.0]])
    cs = ConstraintSet([DistanceConstraint(0, 1, bond), DistanceConstraint(1, 2, bond),
                        AngleConstraint(0, 1, 2, alpha)])
    f = _random_unit_forces(np.random.default_rng(2), 3)
    return Problem(f"angle_{angle_deg:g}deg",
                   f"rigid trimer, angle constraint at {angle_deg:g} degrees, random forces F_s",
                   x, _constant(f), rpy(platform), cs, energy=_linear_energy(f),
                   dt_start=stokes_dt(1e-4))


def torsion_near_linear(bond_angle_deg, platform=None):
    """Four beads, three distances (1.1 D) and a torsion of 60°; bond angle a-b-c given.

    The bond angle is free (no angle constraint): at 179° or 1° the torsion's
    gradient, ∝ 1/sin(bond angle), is 57 times its size at 90°, and a step
    that straightens the bond angle makes the dihedral undefined.
    """
    theta = math.radians(bond_angle_deg)
    bond = 1.1 * DIAMETER
    b = np.zeros(3)
    c = np.array([bond, 0.0, 0.0])
    a = b + bond * np.array([math.cos(theta), math.sin(theta), 0.0])
    tau = math.radians(60.0)
    side = math.radians(110.0)  # bond angle b-c-d
    d = c + bond * np.array([-math.cos(side), math.sin(side) * math.cos(tau),
                             math.sin(side) * math.sin(tau)])
    x = np.array([a, b, c, d])
    beta = geometry.dihedral(x, 0, 1, 2, 3)
    cs = ConstraintSet([DistanceConstraint(0, 1, bond), DistanceConstraint(1, 2, bond),
                        DistanceConstraint(2, 3, bond), TorsionConstraint(0, 1, 2, 3, beta)])
    f = _random_unit_forces(np.random.default_rng(1), 4)
    return Problem(f"torsion_bond_angle_{bond_angle_deg:g}deg",
                   f"4 beads, torsion constraint with bond angle {bond_angle_deg:g} degrees "
                   "(free), random forces F_s", x, _constant(f), rpy(platform), cs,
                   energy=_linear_energy(f), dt_start=stokes_dt(1e-4))


@functools.lru_cache(maxsize=None)
def _cluster_template(n, seed):
    rng = np.random.default_rng(seed)
    pts = [np.zeros(3)]
    while len(pts) < n:
        c = rng.normal(size=3) * 2.0 * DIAMETER
        dist = np.linalg.norm(np.array(pts) - c, axis=1)
        if dist.min() >= 1.05 * DIAMETER and dist.min() < 1.3 * DIAMETER:
            pts.append(c)
    return builders.rigid_cluster(np.array(pts), DIAMETER)


def _moves_rigidly(problem, x_prev, x_new, dt, report=None):
    change = np.abs(_pair_distances(x_new) - problem.pair_distances0).max() / DIAMETER
    if change > 1e-4:
        return f"a pair distance of the rigid cluster changed by {change:.3g} D"
    return None


def rigid_cluster(n=50, platform=None, seed=7):
    """A compact random cluster of n beads made rigid by a Z-matrix (3n − 6 constraints)."""
    particle = _cluster_template(n, seed)
    x = np.array(particle.coordinates)
    f = _random_unit_forces(np.random.default_rng(3), n)
    problem = Problem(f"rigid_cluster_{n}",
                      f"rigid cluster of {n} beads, Z-matrix of {len(particle.constraints)} "
                      "constraints, random forces F_s", x, _constant(f), rpy(platform),
                      particle.constraints, energy=None, invariant=_moves_rigidly)
    problem.pair_distances0 = _pair_distances(x)
    return problem


def _second_part_flow(problem, x_prev, x_new, dt, report=None):
    """The whole displacement is δt μ(x0)(F + λ ∇σ(x0)) for one λ (Euler, one constraint)."""
    if problem.scheme != "euler" or (report is not None and report.n_substeps > 1):
        return None  # the RK4 predictor, or halved sub-steps, are not one μ(x0)F step
    mob, cs = problem.mobility, problem.constraints
    grad = cs.gradients(x_prev)
    g = np.zeros_like(x_prev)
    for s in range(2):
        g[cs.indices[0, s]] += grad[0, s]
    base = mob.apply(x_prev, problem.forces(x_prev))
    flow = mob.apply(x_prev, g)
    rest = (x_new - x_prev) / dt - base
    lam = float(np.sum(rest * flow) / np.sum(flow * flow))
    err = np.linalg.norm(rest - lam * flow, axis=1)
    free = cs.unconstrained_particles(len(x_prev))
    scale = np.abs(lam) * np.linalg.norm(flow, axis=1).max() + 1e-300
    worst = float(err[free].max() / scale)
    if worst > 1e-8:
        return (f"the free beads do not follow the flow of the constraint force "
                f"(relative error {worst:.3g})")
    return None


def free_beads_around_dimer(n_free=1000, platform=None):
    """One constrained dimer at the centre of n_free force-free beads (jittered lattice).

    Only the dimer is forced (it turns and sinks); the free beads move only
    by hydrodynamic interaction: through the predictor and the second part
    of HSHAKE (Eqs. 23, 51), one mobility product on all beads per step.
    """
    rng = np.random.default_rng(11)
    g = np.arange(-6, 7) * 1.5 * DIAMETER
    lattice = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    lattice += rng.uniform(-0.2, 0.2, size=lattice.shape) * DIAMETER
    r = np.linalg.norm(lattice, axis=1)
    keep = lattice[r > 2.2 * DIAMETER]
    keep = keep[np.argsort(np.linalg.norm(keep, axis=1), kind="stable")[:n_free]]
    bond = 1.1 * DIAMETER
    x = np.vstack([[[-0.5 * bond, 0.0, 0.0], [0.5 * bond, 0.0, 0.0]], keep])
    cs = ConstraintSet([DistanceConstraint(0, 1, bond)], len(x))
    f = np.zeros_like(x)
    f[0] = F_S * np.array([0.0, 5.0, -1.0])
    f[1] = F_S * np.array([0.0, -5.0, -1.0])
    return Problem(f"free_{n_free}_around_dimer",
                   f"{n_free} force-free beads around one constrained dimer (torque and "
                   "gravity on the dimer)", x, _constant(f), rpy(platform), cs,
                   energy=None, invariant=_second_part_flow, dt_start=stokes_dt(0.01))


#: name -> (factory, kwargs) of every case, in the order of docs/stability.md
CASES = {
    "wall_chain_gap_1e-06": (wall_chain, dict(gap=1e-6)),
    "wall_chain_gap_0.001": (wall_chain, dict(gap=1e-3)),
    "wall_dimer_pushed_gap_1e-06": (wall_dimer_pushed, dict(gap=1e-6)),
    "pair_free_r_1.0001D": (pair, dict(separation=1.0001, constrained=False)),
    "pair_constrained_r_1.0001D": (pair, dict(separation=1.0001, constrained=True)),
    "pair_free_r_0.75D": (pair, dict(separation=0.75, constrained=False)),
    "pair_constrained_r_0.75D": (pair, dict(separation=0.75, constrained=True)),
    "chain_256": (long_chain, dict(n=256)),
    "chain_1000": (long_chain, dict(n=1000)),
    "large_step_chain_16": (random_force_chain, dict()),
    "lj_contacts_eps_100kT": (lj_contacts, dict(epsilon_kt=100.0)),
    "angle_179deg": (near_straight_angle, dict(angle_deg=179.0)),
    "angle_179.9deg": (near_straight_angle, dict(angle_deg=179.9)),
    "torsion_bond_angle_179deg": (torsion_near_linear, dict(bond_angle_deg=179.0)),
    "torsion_bond_angle_1deg": (torsion_near_linear, dict(bond_angle_deg=1.0)),
    "rigid_cluster_50": (rigid_cluster, dict(n=50)),
    "free_1000_around_dimer": (free_beads_around_dimer, dict(n_free=1000)),
}


def make(name, platform=None):
    """Build the case called ``name`` (a key of :data:`CASES`)."""
    factory, kwargs = CASES[name]
    problem = factory(platform=platform, **kwargs)
    assert problem.name == name, (problem.name, name)
    return problem


# ---------------------------------------------------------------------------
# the same problems inside OpenMM


def openmm_context(problem, dt, platform="Reference", **integrator_kw):
    """A Context with an HSHAKEIntegrator for a constant-force ``problem``.

    Distance constraints go to ``System.addConstraint``, angles and torsions
    to the carrier forces; the constant forces to a CustomExternalForce.
    ``dt`` in ps.  Returns (context, integrator).  The integrator runs as
    release 0.1.0 did (no sub-steps, no energy or displacement checks) unless
    ``integrator_kw`` asks otherwise: these cases test how a raw step fails.
    """
    for key, value in (("step_halving", 0), ("energy_tolerance", None),
                       ("displacement_limit", None)):
        integrator_kw.setdefault(key, value)
    import openmm as mm

    from openmm_hshake.constraints import add_angle_constraint, add_torsion_constraint
    from openmm_hshake.integrator import HSHAKEIntegrator

    if problem.constant_forces is None:
        raise ValueError(f"{problem.name} has no constant force field")
    system = mm.System()
    for _ in range(problem.n):
        system.addParticle(1.0)
    for c in problem.constraints:
        if c.kind == "distance":
            system.addConstraint(*c.particles, c.target)
        elif c.kind == "angle":
            add_angle_constraint(system, *c.particles, c.target)
        else:
            add_torsion_constraint(system, *c.particles, c.target)
    push = mm.CustomExternalForce("-(fx*x + fy*y + fz*z)")
    for name in ("fx", "fy", "fz"):
        push.addPerParticleParameter(name)
    for i, f in enumerate(problem.constant_forces):
        push.addParticle(i, [float(v) for v in f])
    system.addForce(push)
    integrator = HSHAKEIntegrator(dt, problem.mobility, scheme=problem.scheme,
                                  tolerance=problem.tolerance, **integrator_kw)
    context = mm.Context(system, integrator, mm.Platform.getPlatformByName(platform))
    context.setPositions(problem.x0)
    integrator.bind(context)
    return context, integrator


def context_state(context):
    """(positions (n, 3) nm, time ps, step count) of a Context."""
    import openmm.unit as unit

    state = context.getState(getPositions=True)
    x = np.array(state.getPositions(asNumpy=True).value_in_unit(unit.nanometer))
    return x, state.getTime().value_in_unit(unit.picosecond), context.getStepCount()
