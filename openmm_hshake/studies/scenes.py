"""Named scenes of the paper (Kutteh 2004, Sec. IV), ready to simulate.

Each scene function returns a :class:`SceneSetup`: the builders' scene (an
OpenMM System, Topology and positions), the mobility model and the paper's
integration settings.  Physical parameters are the paper's: spheres of
D = 1 µm in water (η = 1e-3 Pa·s), gravity F_s = 5.1313e-15 N per sphere.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import openmm.unit as u

from .. import builders, hydro

__all__ = ["SceneSetup", "SCENES", "make_scene", "all_scene_names", "describe", "DIAMETER",
           "VISCOSITY", "SEDIMENTATION_FORCE"]

DIAMETER = 1.0 * u.micrometer
VISCOSITY = 1.0e-3 * u.pascal * u.second
SEDIMENTATION_FORCE = 5.1313e-15 * u.newton
TEMPERATURE = 300.0 * u.kelvin


@dataclass
class SceneSetup:
    """A scene with the paper's settings.

    Attributes
    ----------
    name : str
    description : str
    scene : openmm_hshake.builders.Scene
    mobility : MobilityModel
    timestep : openmm.unit.Quantity
    scheme : str
    tolerance : float
    n_steps : int
        The paper's run length.
    groups : dict
        Named bead index groups (particles) for the analysis.
    parameters : dict
        Scene-specific physical parameters as Quantities (e.g. the friction
        chain's height H and length L); empty for most scenes.
    """

    name: str
    description: str
    scene: object
    mobility: object
    timestep: object
    scheme: str
    tolerance: float
    n_steps: int
    groups: dict = field(default_factory=dict)
    parameters: dict = field(default_factory=dict)


def _mobility(kind, platform, wall_z=0.0):
    cls = hydro.get_model(kind).cls
    radius = 0.5 * DIAMETER
    if cls.has_wall:
        return cls(radius, VISCOSITY, wall_z=wall_z, platform=platform)
    return cls(radius, VISCOSITY, platform=platform)


def chain32(mobility="rpy", platform=None, seed=2004, n_beads=32):
    """Sec. IV C: a 32-sphere chain pushed along +x from a random configuration.

    31 distance constraints at 1.4 D, Lennard-Jones 6-12 between non-bonded
    beads with σ = D and ε = k_B T (300 K), F_s along +x on every sphere,
    δt = 0.01 s, Euler, χ = 1e-6, 4300 steps.
    """
    particle = builders.chain(n_beads, DIAMETER, 1.4 * DIAMETER, shape="random", seed=seed,
                              lennard_jones=dict(sigma=DIAMETER, epsilon=TEMPERATURE))
    scene = builders.Scene(particle.bead_radius)
    height = 0.0 if mobility != "rpy_wall" else 20 * DIAMETER.value_in_unit(u.nanometer)
    idx = scene.add(particle, center=(0.0, 0.0, height))
    scene.add_gravity(SEDIMENTATION_FORCE, direction=(1.0, 0.0, 0.0))
    return SceneSetup("chain32", chain32.__doc__.strip().splitlines()[0], scene,
                      _mobility(mobility, platform), 0.01 * u.second, "euler", 1e-6, 4300,
                      {"chain": idx})


def sedimenting_pair(mobility="rpy", platform=None, separation=3.0, particle="rsd"):
    """Sec. IV A: two rigid dimers (or quadrimers) sedimenting side by side.

    Axes vertical (Q = 0), centre-of-mass separation R = ``separation`` · a
    with a the major semi-axis, gravity −ẑ, δt = 0.005 s, Euler.
    """
    template = (builders.rigid_dimer(DIAMETER) if particle == "rsd"
                else builders.rigid_quadrimer(DIAMETER))
    a = template.analytical_properties["major_semi_axis"]
    scene = builders.Scene(template.bead_radius)
    groups = {}
    height = 0.0 if mobility != "rpy_wall" else 2000 * a.value_in_unit(u.nanometer)
    for placement in builders.pair_placements(template, separation * a, height=height):
        groups[placement["name"]] = scene.add(template, **placement)
    scene.add_gravity(SEDIMENTATION_FORCE)
    return SceneSetup("sedimenting-pair", sedimenting_pair.__doc__.strip().splitlines()[0],
                      scene, _mobility(mobility, platform), 0.005 * u.second, "euler", 1e-6,
                      2000, groups)


def dimer_wall(mobility="rpy_wall", platform=None, tilt_deg=4.0):
    """Sec. IV B: a rigid dimer sedimenting towards a wall tilted by J.

    Start at Z/a = 10.36 with axis angle Q = 135°, gravity tilted by J,
    δt = 0.01 s, Euler, with a short-ranged repulsive wall.
    """
    template = builders.rigid_dimer(DIAMETER)
    a = template.analytical_properties["major_semi_axis"].value_in_unit(u.nanometer)
    scene = builders.Scene(template.bead_radius)
    idx = scene.add(template, center=(0.0, 0.0, 10.36 * a),
                    orientation=135.0 * u.degree)
    scene.add_gravity(SEDIMENTATION_FORCE,
                      direction=builders.tilted_gravity_direction(tilt_deg * u.degree))
    scene.add_wall_repulsion(0.0, 10.0 * TEMPERATURE, 0.05 * DIAMETER)
    return SceneSetup("dimer-wall", dimer_wall.__doc__.strip().splitlines()[0], scene,
                      _mobility(mobility, platform), 0.01 * u.second, "euler", 1e-6, 3000,
                      {"dimer": idx})


def friction_chain(mobility="rpy_wall", platform=None, n_beads=5, height_over_length=10.0,
                   height=None):
    """Sec. IV D (Table V): a straight chain pushed parallel to a distant wall.

    N spheres at centre spacing 1.1 D along x, N − 1 distance constraints,
    F_s x̂ on every sphere, centre line at height H = 10 L above the wall
    (L = N D + 0.1 D (N − 1)), RK4, δt = 1e-4 s, χ = 1e-10.  The normalised
    friction C = N F_s / (3πηD U_x) (Eq. 63) from the run's mean U_x is to
    be compared with Eq. 62 (:func:`openmm_hshake.analysis.friction_eq62`).

    Parameters
    ----------
    mobility : {"rpy_wall", "rpy", "free_draining"}
        Default ``"rpy_wall"`` (wall at z = 0); ``"rpy"`` drops the wall.
    platform : {"reference", "cpu"} or None
        Kernel platform of the mobility.
    n_beads : int
        N (Table V: 5 … 100).
    height_over_length : float
        H / L; 10 for Table V.  Ignored when ``height`` is given.
    height : openmm.unit.Quantity or None
        Height H of the chain's centre line above the wall; e.g.
        (0.5 + 1e-6) D for Table IV.
    """
    bond = 1.1 * DIAMETER
    particle = builders.chain(n_beads, DIAMETER, bond, shape="straight")
    length = n_beads * DIAMETER + 0.1 * DIAMETER * (n_beads - 1)
    if height is None:
        height = height_over_length * length
    scene = builders.Scene(particle.bead_radius)
    idx = scene.add(particle, center=(0.0, 0.0, height.value_in_unit(u.nanometer)))
    scene.add_gravity(SEDIMENTATION_FORCE, direction=(1.0, 0.0, 0.0))
    return SceneSetup("friction-chain", friction_chain.__doc__.strip().splitlines()[0], scene,
                      _mobility(mobility, platform), 1e-4 * u.second, "rk4", 1e-10, 100,
                      {"chain": idx},
                      {"n_beads": n_beads, "bond_length": bond, "length": length,
                       "height": height, "force_per_bead": SEDIMENTATION_FORCE})


def aggregation(mobility="rpy_wall", platform=None, n_spheres=36, seed=7,
                contact_factor=1.15):
    """Type-(2) run: free spheres sedimenting onto a wall bond rigidly on contact.

    ``n_spheres`` spheres start at random non-overlapping positions 1.5 D to
    12 D above the wall in a 4 D × 4 D patch; gravity −ẑ, a soft repulsive
    wall (k_B T over 0.3 D, so that δt = 0.01 s stays stable), WCA contact repulsion (σ = D, ε = k_B T); two beads of
    different clusters closer than ``contact_factor`` · D bond rigidly
    (:class:`openmm_hshake.openmm.aggregation.AggregationReporter`).  Euler,
    δt = 0.01 s.
    """
    rng = np.random.default_rng(seed)
    d = DIAMETER.value_in_unit(u.nanometer)
    points = []
    while len(points) < n_spheres:
        p = np.array([rng.uniform(0, 4 * d), rng.uniform(0, 4 * d), rng.uniform(1.5 * d, 12 * d)])
        if all(np.linalg.norm(p - q) > 1.3 * d for q in points):
            points.append(p)
    wca = dict(sigma=DIAMETER, epsilon=TEMPERATURE, cutoff=2 ** (1 / 6) * DIAMETER)
    template = builders.sphere(DIAMETER, lennard_jones=wca)
    scene = builders.Scene(template.bead_radius)
    for p in points:
        scene.add(template, center=tuple(p))
    groups = {"suspension": list(range(n_spheres))}
    scene.add_gravity(SEDIMENTATION_FORCE)
    scene.add_wall_repulsion(0.0, 1.0 * TEMPERATURE, 0.3 * DIAMETER)  # soft: stable at δt
    return SceneSetup("aggregation", aggregation.__doc__.strip().splitlines()[0], scene,
                      _mobility(mobility, platform), 0.01 * u.second, "euler", 1e-6, 1500,
                      groups, {"contact_distance": contact_factor * DIAMETER})


SCENES = {"chain32": chain32, "sedimenting-pair": sedimenting_pair, "dimer-wall": dimer_wall,
          "friction-chain": friction_chain, "aggregation": aggregation}


def make_scene(name, **kwargs):
    """Build the named scene; ``kwargs`` go to its function."""
    try:
        fn = SCENES[name]
    except KeyError:
        raise ValueError(f"unknown scene {name!r}; choose one of {sorted(SCENES)}") from None
    return fn(**kwargs)


def all_scene_names():
    """Every scene name ``error-vs-time`` accepts, in the order :func:`describe` lists them.

    The OpenMM scenes of :data:`SCENES` (which ``run`` and ``sweep`` accept
    too), then the problems of :data:`openmm_hshake.studies.accuracy.PROBLEMS`
    that are not OpenMM scenes (``rpy-chain5``).
    """
    from .accuracy import PROBLEMS

    return list(SCENES) + [name for name in PROBLEMS if name not in SCENES]


def describe():
    """One line per scene of :func:`all_scene_names`: name -> first line of its docstring.

    The problems that are not OpenMM scenes (``error-vs-time`` only) say so.
    """
    from .accuracy import PROBLEMS

    out = {name: fn.__doc__.strip().splitlines()[0] for name, fn in SCENES.items()}
    for name in all_scene_names():
        if name not in out:
            out[name] = (PROBLEMS[name].__doc__.strip().splitlines()[0]
                         + " [error-vs-time only]")
    return out

