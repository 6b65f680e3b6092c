"""Flat particles landing on walls, soft to stiff, at time steps from 1e-4 s to 1 s.

A flat rigid dimer (Q = 90°), a flat rigid quadrimer (the rhombus in the
plane of the wall) and a straight 6-bead chain parallel to the wall sediment
under the paper's gravity (F_s = 5.1313e-15 N per bead, D = 1 µm in water,
RPYWall) onto a wall that holds them up by a potential:

* Lennard-Jones walls (:meth:`Scene.add_wall_repulsion`) of range ρ = 50 nm
  and strength 0.1 kT, 1 kT and the README's 25 kJ/mol (≈ 10 kT), zero
  above the gap ρ, stiff below it (72 ε/ρ² at s = ρ);
* a double-layer wall (:meth:`Scene.add_double_layer_wall`),
  B exp(−s/λ_D) with B = 2500 kJ/mol and λ_D = 20 nm, whose stiffness at rest
  is F/λ_D whatever B.

Each case starts just above the wall's reach (LJ: gap ρ + 2 nm; double layer:
two Debye lengths above the predicted rest gap s* = λ_D ln(B/(λ_D F))) and is
integrated by :class:`HSHAKEIntegrator` with its defaults (energy and
displacement checks, sub-steps down to δt/2^20) in an OpenMM Reference
Context, one step at a time.  :func:`run_case` checks after *every* step,
independently of the integrator's own report:

* the positions are finite, every constraint is within tolerance
  (``ConstraintSet.residuals``) and no bead centre is below the wall;
* the potential energy did not rise, neither from the last step nor above
  the lowest energy seen so far, by more than :data:`ENERGY_TOLERANCE`
  (1e-3 kT; overdamped motion under conservative forces only lowers it);
* LJ walls: once every bead is within the range, none leaves it by more than
  :data:`BOUNCE_MARGIN` (a bounce).

A case ends **stable** (no failure; if it reached rest, every bead's gap lies
in the wall's range: 0 < s ≤ ρ (+ :data:`BOUNCE_MARGIN`) for LJ, within one
λ_D of s* for the double layer) or with a **named error** (an
:class:`~openmm_hshake.errors.HSHAKEError`) that left the Context exactly as
before the failing step.  Anything else is a *silent* failure, which the
tests forbid.  Warnings (TimestepWarning, WallOverlapWarning) are recorded,
not failures.

A case runs until it has been at rest (:func:`_at_rest`) for
:data:`REST_STEPS` steps, or for :data:`MAX_STEPS` steps, or up to
:data:`END_TIME` s of simulated time, whichever comes first.

Which of the two outcomes each case had is kept in :data:`RESULTS`
(:func:`outcome_table` lists them; ``pytest -s`` prints a line per case).
``benchmarks/stability_landing.py`` runs the same grid (it imports this
module) and prints the table of ``docs/stability.md``.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
import openmm as mm
import openmm.unit as u
import pytest

import stress_cases as sc
from openmm_hshake import HSHAKEIntegrator, RPYWall, builders, dynamics
from openmm_hshake.errors import HSHAKEError, TimestepWarning, WallOverlapWarning

pytestmark = [pytest.mark.stress]

# -- the grid ------------------------------------------------------------------------

PARTICLES = ("dimer", "quadrimer", "chain6")
#: name -> wall: kind "lj" (strength ε in kJ/mol, range ρ in nm) or "double_layer"
#: (strength B in kJ/mol, Debye length λ_D in nm)
WALLS = {
    "lj_0.1kT": dict(kind="lj", strength=0.1 * sc.KT, length=50.0),
    "lj_1kT": dict(kind="lj", strength=1.0 * sc.KT, length=50.0),
    "lj_readme": dict(kind="lj", strength=25.0, length=50.0),
    "double_layer": dict(kind="double_layer", strength=2500.0, length=20.0),
}
TIMESTEPS = (1e-4, 1e-3, 1e-2, 1e-1, 1.0)  # s

MAX_STEPS = 300
END_TIME = 2.0  # s of simulated time at most
REST_STEPS = 3  # stop after this many consecutive steps at rest
#: rest: over the last max(δt, REST_WINDOW) no bead height changed by more than
#: REST_SPEED · window + REST_JITTER
REST_WINDOW = 0.01  # s
REST_SPEED = 0.01 * sc.MU0 * sc.F_S  # 1 % of the free bead's speed, nm/ps
REST_JITTER = 0.1  # nm
#: the largest rise of the potential energy, in one step or above the lowest so far
ENERGY_TOLERANCE = 1e-3 * sc.KT
#: how far (nm) a bead of a landed particle may rise above an LJ wall's range
BOUNCE_MARGIN = 0.5
LJ_START_ABOVE = 2.0  # nm above the range ρ
DL_START_ABOVE = 2.0  # Debye lengths above the rest gap s*
PLATFORM = "Reference"
EXPECTED_WARNINGS = (TimestepWarning, WallOverlapWarning)

# flat quadrimer: its local x-z plane turned into the plane of the wall
_FLAT_PLANE = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def rest_gap(wall, force=sc.F_S):
    """Predicted gap s* (nm) at which a bead of weight ``force`` (kJ/mol/nm) rests on ``wall``.

    LJ: 12ε/ρ[(ρ/s)¹³ − (ρ/s)⁷] = F, solved by bisection on (ρ/2, ρ);
    double layer: s* = λ_D ln(B/(λ_D F)).
    """
    b, length = wall["strength"], wall["length"]
    if wall["kind"] == "double_layer":
        return length * math.log(b / (length * force))
    lo, hi = 0.5 * length, length  # the force falls from ~1e5 ε/ρ to 0 on (ρ/2, ρ)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        q = length / mid
        if 12.0 * b / length * (q ** 13 - q ** 7) > force:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def start_gap(wall):
    """Gap (nm) of the beads' surfaces above the wall at the start."""
    if wall["kind"] == "double_layer":
        return rest_gap(wall) + DL_START_ABOVE * wall["length"]
    return wall["length"] + LJ_START_ABOVE


def _particle(name):
    if name == "sphere":
        return builders.sphere(sc.DIAMETER), None
    if name == "dimer":
        return builders.rigid_dimer(sc.DIAMETER), builders.orientation_from_axis_angle(
            0.5 * math.pi)
    if name == "quadrimer":
        return builders.rigid_quadrimer(sc.DIAMETER), _FLAT_PLANE
    if name.startswith("chain"):
        n = int(name[len("chain"):])
        return builders.chain(n, sc.DIAMETER, 1.1 * sc.DIAMETER, shape="straight"), None
    raise KeyError(name)


@dataclass
class Landing:
    """One case, built: the Scene, its Context and integrator."""

    particle: str
    wall_name: str
    wall: dict
    dt: float  # s
    scene: object
    context: object
    integrator: object
    constraints: object
    bind_warnings: list


def build_scene(particle, wall, gap):
    """A Scene with the flat ``particle`` at bead-surface gap ``gap`` (nm) above the wall."""
    scene = builders.Scene(bead_radius=0.5 * u.micrometer)
    template, orientation = _particle(particle)
    scene.add(template, center=(0.0, 0.0, sc.RADIUS + gap) * u.nanometer,
              orientation=orientation)
    scene.add_gravity(5.1313e-15 * u.newton)
    if wall["kind"] == "lj":
        scene.add_wall_repulsion(0.0 * u.nanometer, wall["strength"] * u.kilojoule_per_mole,
                                 wall["length"] * u.nanometer)
    else:
        scene.add_double_layer_wall(0.0 * u.nanometer, wall["strength"] * u.kilojoule_per_mole,
                                    wall["length"] * u.nanometer)
    return scene


def mobility():
    """The paper's beads above the wall z = 0: RPYWall, a = 0.5 µm, η = 1e-3 Pa·s."""
    return RPYWall(0.5 * u.micrometer, 1e-3 * u.pascal * u.second, wall_z=0.0 * u.micrometer)


def rest_stiffness(wall, force=sc.F_S):
    """−∂F_wall/∂s (kJ/mol/nm²) at the rest gap.

    LJ: 12ε/ρ²[13(ρ/s)¹⁴ − 7(ρ/s)⁸], 72ε/ρ² at s = ρ; double layer: F/λ_D, whatever B.
    """
    if wall["kind"] == "double_layer":
        return force / wall["length"]
    q = wall["length"] / rest_gap(wall, force)
    return 12.0 * wall["strength"] / wall["length"] ** 2 * (13.0 * q ** 14 - 7.0 * q ** 8)


def make_context(scene, dt, **integrator_kw):
    """Context (Reference) and HSHAKEIntegrator (defaults, Euler) for ``scene``; ``dt`` in s."""
    integrator = HSHAKEIntegrator(dt * u.second, mobility(), **integrator_kw)
    context = mm.Context(scene.system, integrator, mm.Platform.getPlatformByName(PLATFORM))
    context.setPositions(scene.positions)
    integrator.bind(context)
    return context, integrator


def make_case(particle, wall_name, dt, **integrator_kw):
    """Build the case ``particle`` × ``wall_name`` × δt = ``dt`` s; bind warnings recorded.

    ``integrator_kw`` go to :class:`HSHAKEIntegrator` (the grid uses its defaults).
    """
    wall = WALLS[wall_name]
    scene = build_scene(particle, wall, start_gap(wall))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        context, integrator = make_context(scene, dt, **integrator_kw)
    return Landing(particle, wall_name, wall, dt, scene, context, integrator,
                   scene.constraints, list(caught))


def stable_timestep_at_rest(wall_name, particle="dimer"):
    """``integrator.stable_timestep`` (s) with ``particle`` resting at the predicted gap s*."""
    wall = WALLS[wall_name]
    scene = build_scene(particle, wall, rest_gap(wall))
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        context, integrator = make_context(scene, 1e-6)
        return integrator.stable_timestep(context).value_in_unit(u.second)


# -- running a case ------------------------------------------------------------------


@dataclass
class Outcome:
    """What one case did."""

    particle: str
    wall: str
    dt: float  # s
    outcome: str  # "stable" or the name of the error raised
    steps: int
    time: float  # s simulated
    reached_rest: bool
    final_gaps: tuple  # (min, max) bead-surface gap at the end, nm
    rest_gap: float  # predicted, nm
    max_substeps: int
    mean_substeps: float
    max_energy_rise: float  # kJ/mol, largest rise of one step
    wall_time: float  # s
    warnings: tuple  # names of the warnings given
    error_message: str = ""
    failures: list = field(default_factory=list)  # silent failures: must stay empty

    @property
    def silent(self):
        return bool(self.failures)

    @property
    def wall_per_simulated_second(self):
        return self.wall_time / self.time if self.time > 0 else float("nan")

    def describe(self):
        head = (f"{self.particle} on {self.wall} at δt = {self.dt:g} s: {self.outcome} after "
                f"{self.steps} steps ({self.time:.4g} s), rest={self.reached_rest}, gaps "
                f"{self.final_gaps[0]:.3f}–{self.final_gaps[1]:.3f} nm (s* = "
                f"{self.rest_gap:.4g} nm), sub-steps max {self.max_substeps} mean "
                f"{self.mean_substeps:.1f}, largest energy rise of a step "
                f"{self.max_energy_rise / sc.KT:.2g} kT, warnings {self.warnings}")
        if self.error_message:
            head += f"; error: {self.error_message[:300]}"
        if self.failures:
            head += "; SILENT FAILURES: " + " | ".join(self.failures)
        return head


def _state(context, groups):
    state = context.getState(getPositions=True, getEnergy=True, groups=groups)
    x = np.array(state.getPositions(asNumpy=True).value_in_unit(u.nanometer))
    return (x, state.getTime().value_in_unit(u.picosecond), context.getStepCount(),
            state.getPotentialEnergy().value_in_unit(u.kilojoule_per_mole))


def _at_rest(history, dt_ps):
    """At rest: over the last max(δt, REST_WINDOW) every bead height changed by at most
    REST_SPEED · window + REST_JITTER (``history``: list of (time ps, heights))."""
    t_end, z_end = history[-1]
    window = max(dt_ps, REST_WINDOW * sc.PS_PER_S)
    for t, z in reversed(history[:-1]):
        if t_end - t >= window * (1.0 - 1e-9):
            return bool(np.abs(z_end - z).max() <= REST_SPEED * (t_end - t) + REST_JITTER)
    return False


def run_case(particle, wall_name, dt, max_steps=MAX_STEPS, end_time=END_TIME, **integrator_kw):
    """Integrate one case step by step, checking every step; return its :class:`Outcome`."""
    case = make_case(particle, wall_name, dt, **integrator_kw)
    context, integrator, wall = case.context, case.integrator, case.wall
    groups = integrator.getIntegrationForceGroups()
    cs = case.constraints
    tol = integrator.getConstraintTolerance()
    a = sc.RADIUS
    is_lj = wall["kind"] == "lj"
    s_star = rest_gap(wall)
    failures = []
    caught_all = list(case.bind_warnings)
    x, t, count, energy = _state(context, groups)
    e_prev = e_min = energy
    history = [(t, x[:, 2].copy())]
    substeps, max_rise = [], 0.0
    landed = False
    rest_run = 0
    outcome, message = "stable", ""
    dt_ps = dt * sc.PS_PER_S
    n_steps = min(max_steps, max(1, int(round(end_time / dt))))
    start = time.perf_counter()
    for _ in range(n_steps):
        before = (x, t, count)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                integrator.step(1)
            except HSHAKEError as exc:
                outcome, message = type(exc).__name__, str(exc)
            except Exception as exc:  # noqa: BLE001 - recorded, and a test failure
                outcome, message = f"unexplained {type(exc).__name__}", str(exc)
                failures.append(f"{outcome}: {message[:200]}")
        caught_all.extend(caught)
        if outcome != "stable":
            after = _state(context, groups)
            if not (np.array_equal(after[0], before[0]) and after[1] == before[1]
                    and after[2] == before[2]):
                failures.append(f"{outcome} left the Context changed (step count "
                                f"{before[2]} -> {after[2]}, time {before[1]} -> {after[1]} ps)")
            break
        x, t, count, energy = _state(context, groups)
        report = integrator.last_report
        substeps.append(report.n_substeps)
        k = count
        gaps = x[:, 2] - a
        if not np.isfinite(x).all():
            failures.append(f"step {k}: non-finite positions")
            break
        if len(cs) and not cs.residuals(x).max() < tol * (1.0 + 1e-9):
            failures.append(f"step {k}: constraint residual {cs.residuals(x).max():.3g} "
                            f"above the tolerance {tol:g}")
        if (x[:, 2] < 0.0).any():
            failures.append(f"step {k}: a bead centre below the wall (z = {x[:, 2].min():.4g} nm)")
        rise = energy - e_prev
        max_rise = max(max_rise, rise)
        slack = ENERGY_TOLERANCE + 1e-12 * abs(energy)
        if rise > slack:
            failures.append(f"step {k}: the potential energy rose by {rise:.3g} kJ/mol "
                            f"({rise / sc.KT:.3g} kT) in one step")
        if energy - e_min > slack:
            failures.append(f"step {k}: the potential energy is {energy - e_min:.3g} kJ/mol "
                            "above the lowest seen so far")
        e_prev, e_min = energy, min(e_min, energy)
        if is_lj:
            if landed and gaps.max() > wall["length"] + BOUNCE_MARGIN:
                failures.append(f"step {k}: bounce, a bead rose to gap {gaps.max():.4g} nm above "
                                f"the range {wall['length']:g} nm after landing")
            landed = landed or bool(gaps.max() <= wall["length"])
        history.append((t, x[:, 2].copy()))
        if failures:
            break
        rest_run = rest_run + 1 if _at_rest(history, dt_ps) else 0
        if rest_run >= REST_STEPS:
            break
    wall_time = time.perf_counter() - start
    reached_rest = outcome == "stable" and not failures and rest_run >= 1
    gaps = x[:, 2] - a
    if reached_rest:
        if is_lj and not (gaps.min() > 0.0 and gaps.max() <= wall["length"] + BOUNCE_MARGIN):
            failures.append(f"at rest with gaps {gaps.min():.4g}–{gaps.max():.4g} nm, outside "
                            f"(0, {wall['length']:g}] nm")
        if not is_lj and not np.abs(gaps - s_star).max() <= wall["length"]:
            failures.append(f"at rest with gaps {gaps.min():.4g}–{gaps.max():.4g} nm, more than "
                            f"λ_D = {wall['length']:g} nm from s* = {s_star:.4g} nm")
    for w in caught_all:
        if not issubclass(w.category, EXPECTED_WARNINGS):
            failures.append(f"unexpected warning {w.category.__name__}: {w.message}")
    names = tuple(sorted({w.category.__name__ for w in caught_all}))
    return Outcome(particle=particle, wall=wall_name, dt=dt, outcome=outcome,
                   steps=len(substeps), time=(t - history[0][0]) / sc.PS_PER_S,
                   reached_rest=reached_rest, final_gaps=(float(gaps.min()), float(gaps.max())),
                   rest_gap=s_star, max_substeps=max(substeps, default=0),
                   mean_substeps=float(np.mean(substeps)) if substeps else float("nan"),
                   max_energy_rise=max_rise, wall_time=wall_time, warnings=names,
                   error_message=message, failures=failures)


#: every case run by the tests in this session: (particle, wall, δt) -> Outcome
RESULTS = {}


def outcome_table(results=None):
    """The recorded outcomes, one line each."""
    results = RESULTS if results is None else results
    return "\n".join(o.describe() for o in results.values())


# -- the tests -----------------------------------------------------------------------


@pytest.mark.parametrize("dt", TIMESTEPS, ids=lambda dt: f"dt{dt:g}s")
@pytest.mark.parametrize("wall", list(WALLS))
@pytest.mark.parametrize("particle", PARTICLES)
def test_landing_is_stable_or_a_named_error(particle, wall, dt):
    """Stable (energy never rising, no bounce, rest gaps in the wall's range) or a named
    HSHAKEError with the Context unchanged: never a silent failure."""
    result = run_case(particle, wall, dt)
    RESULTS[(particle, wall, dt)] = result
    print(result.describe())
    assert not result.silent, result.describe()
    assert result.outcome == "stable" or result.error_message, result.describe()
    assert result.steps >= 1 or result.outcome != "stable"


def test_a_named_error_is_recorded_with_the_context_unchanged():
    """The other outcome of the grid, provoked: with sub-steps only down to δt/4 the README
    wall refuses the dimer's landing step at δt = 0.01 s (EnergyIncreaseError, or another
    InstabilityError); :func:`run_case` records the error's name and finds the Context at the
    state before the failing step."""
    result = run_case("dimer", "lj_readme", 0.01, step_halving=2)
    assert not result.silent, result.describe()
    assert result.outcome in ("EnergyIncreaseError", "DisplacementLimitError"), result.describe()
    assert "unstable even in sub-steps" in result.error_message
    assert 1 <= result.steps < 10 and not result.reached_rest
    assert result.final_gaps[0] > WALLS["lj_readme"]["length"] - 5.0  # the last good state


def test_predicted_rest_gaps():
    """The rest gaps the landing tests check against: LJ just below ρ, double layer ~212 nm."""
    for name in ("lj_0.1kT", "lj_1kT", "lj_readme"):
        wall = WALLS[name]
        s = rest_gap(wall)
        q = wall["length"] / s
        assert 0.5 * wall["length"] < s < wall["length"]
        assert 12.0 * wall["strength"] / wall["length"] * (q ** 13 - q ** 7) == pytest.approx(
            sc.F_S, rel=1e-9)
    dl = WALLS["double_layer"]
    s = rest_gap(dl)
    assert dl["strength"] * math.exp(-s / dl["length"]) / dl["length"] == pytest.approx(
        sc.F_S, rel=1e-12)
    assert 200.0 < s < 225.0


def test_bead_starting_deep_in_the_readme_wall_is_not_launched(monkeypatch):
    """A bead 20 nm from the README's LJ wall (gap 20 nm < ρ/2: the linear region, force
    ≈ 1e5 ε/ρ; one Euler step of 0.01 s would fling it metres): every accepted sub-step moves
    it by at most the displacement limit, and after one step of 0.01 s it is within a few
    ranges of the wall — or a named error leaves the Context as it was.

    (Measured: the first sub-step, δt/2^17, lifts it to a gap of 189 nm, 3.8 ρ: the
    displacement limit of 0.5 a = 250 nm is what bounds it; the energy check cannot, since
    the wall energy falls by 3.4e5 kJ/mol.  The exact motion would stop at s* < ρ.)
    """
    wall = WALLS["lj_readme"]
    scene = build_scene("sphere", wall, 20.0)
    moves = []
    original = dynamics._step

    def recording_step(x0, *args, **kwargs):
        x1, report, forces = original(x0, *args, **kwargs)
        x0, x1 = np.asarray(x0), np.asarray(x1)
        moves.append((x0[:, 2].copy(), x1 - x0))
        return x1, report, forces

    monkeypatch.setattr(dynamics, "_step", recording_step)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        context, integrator = make_context(scene, 0.01)
        groups = integrator.getIntegrationForceGroups()
        x0, t0, n0, _ = _state(context, groups)
        try:
            integrator.step(1)
        except HSHAKEError:
            x1, t1, n1, _ = _state(context, groups)
            np.testing.assert_array_equal(x1, x0)
            assert (t1, n1) == (t0, n0)
            return
    assert all(issubclass(w.category, EXPECTED_WARNINGS) for w in caught), \
        [str(w.message) for w in caught]
    assert moves, "no sub-step recorded"
    limit = 0.5 * sc.RADIUS  # displacement_limit = 0.5 bead radii
    for z0, d in moves:
        assert np.linalg.norm(d, axis=1).max() <= limit * (1.0 + 1e-12)
        assert (-d[:, 2] <= 0.5 * z0 * (1.0 + 1e-12)).all()  # towards the wall: half the height
    x1, t1, n1, _ = _state(context, groups)
    gap = float(x1[0, 2] - sc.RADIUS)
    assert n1 == n0 + 1 and t1 == pytest.approx(t0 + 0.01 * sc.PS_PER_S, rel=1e-12)
    assert 0.0 < gap <= 5.0 * wall["length"], (gap, integrator.last_report)


def _rest_on_the_readme_wall(particle, dt=1e-4, n_steps=200):
    """``particle`` placed at the predicted rest gap s* of the README wall, ``n_steps`` of
    ``dt`` s: (largest energy rise of a step kJ/mol, lowest and highest gap of the last 150
    steps nm, halved steps)."""
    wall = WALLS["lj_readme"]
    scene = build_scene(particle, wall, rest_gap(wall))
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        context, integrator = make_context(scene, dt)
        groups = integrator.getIntegrationForceGroups()
        energy = _state(context, groups)[3]
        rises, gaps = [], []
        for _ in range(n_steps):
            integrator.step(1)
            x, _, _, e = _state(context, groups)
            rises.append(e - energy)
            energy = e
            gaps.append(x[:, 2] - sc.RADIUS)
    gaps = np.array(gaps[-150:])
    return max(rises), float(gaps.min()), float(gaps.max()), integrator.statistics.halved_steps


def test_single_bead_rests_on_the_readme_wall_without_energy_rise():
    """δt = 1e-4 s is 2.6 × the stable Euler step at rest (3.9e-5 s): a lone bead is
    sub-stepped and sits at s* with no energy rise beyond rounding."""
    rise, low, high, halved = _rest_on_the_readme_wall("sphere")
    s_star = rest_gap(WALLS["lj_readme"])
    assert rise <= 1e-9
    assert halved > 0
    assert s_star - 1e-3 <= low <= high <= s_star + 1e-3


def test_constrained_dimer_rests_on_the_readme_wall_without_jitter():
    """The constraint allowance of the energy check counts only the forces along the bonds
    (dynamics.constraint_slack), so an Euler limit cycle at rest is refused, not let through."""
    rise, low, high, _ = _rest_on_the_readme_wall("dimer")
    assert rise <= 1e-9, f"energy rose by {rise:.3g} kJ/mol in one step"
    assert high - low <= 2e-3, f"gaps {low:.5f}–{high:.5f} nm"


def test_quadrimer_rests_on_the_readme_wall_within_its_constraint_tolerance():
    """The rigid quadrimer has angle and torsion constraints besides its distances.  The
    energy check allows what its constraint tolerance χ = 1e-6 lets the beads move
    (dynamics.constraint_slack: the torsions of the flat rhombus move beads vertically, along
    the forces, by up to about χℓ = 1e-3 nm, work of up to F·χℓ ≈ 3e-6 kJ/mol), and
    nothing beyond that: no Euler limit cycle at rest."""
    rise, low, high, _ = _rest_on_the_readme_wall("quadrimer")
    assert rise <= 3e-6, f"energy rose by {rise:.3g} kJ/mol in one step"
    assert high - low <= 2e-3, f"gaps {low:.5f}–{high:.5f} nm"
