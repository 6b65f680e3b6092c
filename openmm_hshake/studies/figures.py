"""Figures of an ``openmm-hshake run``: the physics of each scene, then the solver.

:func:`plot_run` takes what the ``run`` command has after a run (the frames,
their times in the observable rows, the solver CSV) and draws one figure per
scene with what the paper shows for it:

``dimer-wall``
    side view (x–z) of the dimer at five times, to scale, with the wall;
    its height Z/a and its axis angle Q against time;
``sedimenting-pair``
    side view of both particles at five times; their relative trajectory
    (x separation of the centres against the fall of the pair, as Fig. 2 of
    the paper); R/a and Q of both particles against time;
``chain32``
    the centre-of-mass drift against time (with the drift speed), the
    end-to-end distance |G| against time (Fig. 9) and five shape snapshots
    (x–z, each centred on the chain's x, as Fig. 10);
``friction-chain``
    the normalised friction C (Eq. 63) from the run's mean velocity against
    time, with Eq. 62's value as a line, and a side view of the chain with
    the wall;
``aggregation``
    side and top views of the last frame coloured by cluster, with the rigid
    bonds formed; the number of clusters and the largest cluster against
    time; the histogram of cluster sizes at the start and at the end.

Any other scene gets side views and the centre-of-mass heights against
time.  Beads are circles of the true radius; bonds are drawn only between
beads of the same particle joined by a distance constraint (for the
aggregation scene, the distance constraints formed during the run, from the
``bonds.jsonl`` log).  Every axis label carries its unit.

The solver statistics (iterations, residual) are a separate figure,
:func:`plot_solver`, which :func:`plot_run` writes as ``solver.png`` next to
the scene figure unless told not to.

The figures are :class:`matplotlib.figure.Figure` objects with an Agg canvas,
outside pyplot: nothing global (backend, open-figure count) is touched.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import openmm.unit as u

from .. import analysis
from ..constraints import DistanceConstraint

__all__ = ["plot_run", "plot_solver", "scene_bonds", "clusters_over_time"]

#: Snapshots drawn in the configuration panels.
N_SNAPSHOTS = 5
#: A side view is extended down to the wall when the wall is at most this many
#: data spans (or WALL_VIEW_UM) below the lowest bead; otherwise it is marked
#: with a note instead of drawn, which would shrink the beads to dots.
WALL_VIEW_SPANS = 5.0
WALL_VIEW_UM = 20.0


# --------------------------------------------------------------------------
# helpers: what the scene is


def _figure(figsize):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _radius_um(setup):
    return setup.mobility.radius.value_in_unit(u.micrometer)


def _wall_z_um(setup):
    """Height (µm) of the scene's wall: the mobility's no-slip wall, else a repulsive wall.

    ``None`` when the scene has no wall.
    """
    if getattr(setup.mobility, "has_wall", False):
        return setup.mobility.wall_z.value_in_unit(u.micrometer)
    system = setup.scene.system
    for k in range(system.getNumForces()):
        force = system.getForce(k)
        if force.getName() in ("HSHAKEWallRepulsion", "HSHAKEDoubleLayerWall") \
                and force.getNumParticles():
            z0 = force.getParticleParameters(0)[1][0]  # wall + contact (the radius), nm
            return z0 / 1000.0 - _radius_um(setup)
    return None


def _template_of(setup, idx):
    """The Particle template of the beads ``idx`` (None if they are not one particle)."""
    idx = [int(i) for i in idx]
    for name, members in setup.scene.particles:
        if [int(i) for i in members] == idx:
            try:
                return setup.scene.template(name)
            except KeyError:
                return None
    return None


def _semi_axis_nm(setup, idx):
    """Major semi-axis a (nm) of the particle ``idx``, or None."""
    template = _template_of(setup, idx)
    if template is None:
        return None
    a = template.analytical_properties.get("major_semi_axis")
    return None if a is None else a.value_in_unit(u.nanometer)


def _axis_beads(setup, idx):
    template = _template_of(setup, idx)
    return None if template is None else template.axis_beads


def scene_bonds(setup):
    """Bead pairs (i, j) to draw as bonds: distance constraints inside one particle.

    Parameters
    ----------
    setup : openmm_hshake.studies.scenes.SceneSetup

    Returns
    -------
    list of (int, int)
        The distance constraints of ``setup.scene.constraints`` whose two
        beads belong to the same particle of the scene (``scene.particles``;
        for beads in none, the same group of ``setup.groups``).  Angle and
        torsion constraints are not drawn.
    """
    owner = {}
    for k, (_, idx) in enumerate(setup.scene.particles):
        for i in idx:
            owner.setdefault(int(i), ("particle", k))
    for k, (_, idx) in enumerate(setup.groups.items()):
        for i in idx:
            owner.setdefault(int(i), ("group", k))
    out = []
    for c in setup.scene.constraints:
        if isinstance(c, DistanceConstraint):
            i, j = (int(p) for p in c.particles)
            if owner.get(i) is not None and owner.get(i) == owner.get(j):
                out.append((i, j))
    return out


def _snapshots(n_frames, n=N_SNAPSHOTS):
    return sorted({int(k) for k in np.linspace(0, n_frames - 1, min(n, n_frames)).round()})


def _colours(n):
    from matplotlib import colormaps

    cmap = colormaps["viridis"]
    return [cmap(0.85 * k / max(1, n - 1)) for k in range(n)]


def _draw_beads(ax, x_um, radius_um, colour, bonds=(), axes=(0, 2), alpha=0.35, lw=0.8,
                label=None, face=None):
    """Beads as circles of the true radius in the (axes[0], axes[1]) plane, and their bonds.

    ``colour``: one colour, or one per bead.
    """
    from matplotlib.collections import LineCollection, PatchCollection
    from matplotlib.patches import Circle

    h, v = axes
    circles = [Circle((p[h], p[v]), radius_um) for p in x_um]
    face = colour if face is None else face
    coll = PatchCollection(circles, facecolors=face, edgecolors=colour, linewidths=lw,
                           alpha=alpha, label=label)
    ax.add_collection(coll, autolim=False)
    if len(bonds):
        segs = [[(x_um[i, h], x_um[i, v]), (x_um[j, h], x_um[j, v])] for i, j in bonds]
        ax.add_collection(LineCollection(segs, colors=colour, linewidths=1.6, alpha=0.9),
                          autolim=False)
    return coll


def _limits(points_um, radius_um, margin=0.15):
    lo = points_um.min(axis=0) - radius_um
    hi = points_um.max(axis=0) + radius_um
    pad = margin * max(float(np.max(hi - lo)), 2 * radius_um)
    return lo - pad, hi + pad


def _set_view(ax, lo, hi, wall_um=None, axes=(0, 2)):
    """Equal-aspect limits around [lo, hi]; extended to the wall when it is near."""
    h, v = axes
    x0, x1 = lo[h], hi[h]
    z0, z1 = lo[v], hi[v]
    note = None
    if wall_um is not None and v == 2:
        span = max(x1 - x0, z1 - z0)
        gap = z0 - wall_um
        if gap <= max(WALL_VIEW_SPANS * span, WALL_VIEW_UM):
            depth = 0.06 * max(span, z1 - wall_um)
            z0 = min(z0, wall_um - depth)
            ax.axhspan(z0 - 10 * depth, wall_um, facecolor="0.85", edgecolor="0.55",
                       hatch="///", lw=0, zorder=0)
            ax.axhline(wall_um, color="k", lw=1.2, zorder=1)
            ax.text(0.99, 0.01, "wall", transform=ax.transAxes, ha="right", va="bottom",
                    fontsize=7, color="0.2")
        else:
            note = (f"wall at z = {wall_um:.3g} µm, {gap:.3g} µm below the lowest bead "
                    "(not drawn to scale)")
    ax.set_xlim(x0, x1)
    ax.set_ylim(z0, z1)
    ax.set_aspect("equal", adjustable="box")
    if note:
        ax.text(0.01, 0.01, "↓ " + note, transform=ax.transAxes, fontsize=6.5, va="bottom",
                color="0.25")


def _side_view(ax, frames_um, times, ks, radius_um, bonds, wall_um, groups=None,
               title="side view"):
    """Snapshots ``ks`` in the x–z plane, each group's centre-of-mass path dashed."""
    from matplotlib.lines import Line2D

    colours = _colours(len(ks))
    for colour, k in zip(colours, ks, strict=True):
        _draw_beads(ax, frames_um[k], radius_um, colour, bonds)
    for idx in (groups or {}).values():
        com = frames_um[:, idx].mean(axis=1)
        ax.plot(com[:, 0], com[:, 2], ls="--", lw=0.8, color="0.35", zorder=3)
    sel = frames_um[ks].reshape(-1, 3)
    lo, hi = _limits(sel, radius_um)
    _set_view(ax, lo, hi, wall_um)
    ax.set_xlabel("x (µm)")
    ax.set_ylabel("z (µm)")
    ax.set_title(title, fontsize=9)
    handles = [Line2D([], [], ls="none", marker="o", ms=7, mfc=c, mec=c, alpha=0.6)
               for c in colours]
    ax.legend(handles, [f"t = {times[k]:.3g} s" for k in ks], fontsize=6.5, loc="best")


def _suptitle(fig, setup):
    fig.suptitle(f"{setup.name} ({type(setup.mobility).__name__}): {setup.description}",
                 fontsize=9.5)


def _unwrapped_degrees(q_rad):
    return np.degrees(np.unwrap(np.asarray(q_rad, dtype=float)))


# --------------------------------------------------------------------------
# the scenes


def _plot_dimer_wall(fig, setup, frames_um, times, bonds, wall_um):
    radius = _radius_um(setup)
    name, idx = next(iter(setup.groups.items()))
    idx = np.asarray(idx)
    a_nm = _semi_axis_nm(setup, idx) or 2 * radius * 1000.0
    a_um = a_nm / 1000.0
    base = 0.0 if wall_um is None else wall_um
    grid = fig.add_gridspec(2, 2, width_ratios=(1.3, 1.0))
    ax_view = fig.add_subplot(grid[:, 0])
    ax_z = fig.add_subplot(grid[0, 1])
    ax_q = fig.add_subplot(grid[1, 1])
    _side_view(ax_view, frames_um, times, _snapshots(len(frames_um)), radius, bonds, wall_um,
               {name: idx}, "side view (x–z), to scale; dashed: centre-of-mass path")
    z = (frames_um[:, idx, 2].mean(axis=1) - base) / a_um
    ax_z.plot(times, z, "C0-")
    ax_z.set_ylabel(f"Z/a (a = {a_um:.5g} µm)")
    ax_z.set_title("centre-of-mass height Z above the wall" if wall_um is not None
                   else "centre-of-mass height Z", fontsize=9)
    ax_z.set_xlabel("t (s)")
    ax_z.grid(alpha=0.3)
    q = _unwrapped_degrees(analysis.orientation_angle(
        frames_um * 1000.0, idx, axis_beads=_axis_beads(setup, idx)))
    ax_q.plot(times, q, "C1-")
    ax_q.set_xlabel("t (s)")
    ax_q.set_ylabel("Q (degrees)")
    ax_q.set_title("axis angle Q from the wall normal (+z)", fontsize=9)
    ax_q.grid(alpha=0.3)


def _plot_pair(fig, setup, frames_um, times, bonds, wall_um):
    radius = _radius_um(setup)
    items = list(setup.groups.items())[:2]
    (name_a, ia), (name_b, ib) = items
    ia, ib = np.asarray(ia), np.asarray(ib)
    if frames_um[0, ia, 0].mean() > frames_um[0, ib, 0].mean():
        (name_a, ia), (name_b, ib) = (name_b, ib), (name_a, ia)
    a_nm = _semi_axis_nm(setup, ia) or 2 * radius * 1000.0
    a_um = a_nm / 1000.0
    grid = fig.add_gridspec(2, 3, width_ratios=(1.1, 1.0, 1.0))
    ax_view = fig.add_subplot(grid[:, 0])
    ax_rel = fig.add_subplot(grid[:, 1])
    ax_r = fig.add_subplot(grid[0, 2])
    ax_q = fig.add_subplot(grid[1, 2])
    _side_view(ax_view, frames_um, times, _snapshots(len(frames_um)), radius, bonds, wall_um,
               {name_a: ia, name_b: ib}, "side view (x–z), to scale; dashed: centres")
    com_a = frames_um[:, ia].mean(axis=1)
    com_b = frames_um[:, ib].mean(axis=1)
    dx = com_b[:, 0] - com_a[:, 0]
    dz = com_b[:, 2] - com_a[:, 2]
    fall = 0.5 * (com_a[:, 2] + com_b[:, 2])
    fall = fall - fall[0]
    ax_rel.plot(dx, fall, "C0-")
    ax_rel.plot(dx[:1], fall[:1], "o", color="C0", mfc="none", label="start")
    ax_rel.plot(dx[-1:], fall[-1:], "s", color="C0", label=f"t = {times[-1]:.3g} s")
    ax_rel.set_xlabel(f"{name_b} − {name_a}: x separation of the centres (µm)")
    ax_rel.set_ylabel("height of the pair's centre, z − z(0) (µm)")
    ax_rel.set_title("relative trajectory (as Fig. 2)", fontsize=9)
    ax_rel.text(0.02, 0.02, f"height difference of the centres: max |Δz| = "
                f"{np.abs(dz).max():.2g} µm", transform=ax_rel.transAxes, fontsize=7)
    ax_rel.legend(fontsize=7)
    ax_rel.grid(alpha=0.3)
    r = analysis.pair_separation(frames_um * 1000.0, ia, ib, scale=a_nm)
    ax_r.plot(times, r, "C0-")
    ax_r.set_ylabel(f"R/a (a = {a_um:.5g} µm)")
    ax_r.set_title("centre-of-mass separation", fontsize=9)
    ax_r.set_xlabel("t (s)")
    ax_r.grid(alpha=0.3)
    for n, (name, idx) in enumerate(((name_a, ia), (name_b, ib))):
        q = _unwrapped_degrees(analysis.orientation_angle(
            frames_um * 1000.0, idx, axis_beads=_axis_beads(setup, idx)))
        ax_q.plot(times, q, color=f"C{n + 1}", ls="-" if n == 0 else "--", label=name)
    ax_q.set_xlabel("t (s)")
    ax_q.set_ylabel("Q (degrees)")
    ax_q.set_title("axis angles Q from +z", fontsize=9)
    ax_q.legend(fontsize=7)
    ax_q.grid(alpha=0.3)


def _plot_chain(fig, setup, frames_um, times, bonds, wall_um):
    radius = _radius_um(setup)
    name, idx = next(iter(setup.groups.items()))
    idx = np.asarray(idx)
    ks = _snapshots(len(frames_um))
    grid = fig.add_gridspec(2, len(ks), height_ratios=(1.0, 1.15))
    half = max(1, len(ks) // 2)
    ax_com = fig.add_subplot(grid[0, :half])
    ax_g = fig.add_subplot(grid[0, half:])
    com = frames_um[:, idx].mean(axis=1)
    drift = com - com[0]
    for k, axis in enumerate("xyz"):
        label = f"{axis}"
        if k == 0 and len(times) > 1 and times[-1] > times[0]:
            slope = np.polyfit(times, drift[:, 0], 1)[0]
            label += f" (mean drift speed {slope:.3g} µm/s)"
        ax_com.plot(times, drift[:, k], color=f"C{k}", label=label)
    ax_com.set_xlabel("t (s)")
    ax_com.set_ylabel("centre-of-mass displacement (µm)")
    ax_com.set_title("centre-of-mass drift (force along +x)", fontsize=9)
    ax_com.legend(fontsize=7)
    ax_com.grid(alpha=0.3)
    g = np.linalg.norm(analysis.end_to_end(frames_um * 1000.0, idx), axis=1) / 1000.0
    ax_g.plot(times, g, "k-")
    ax_g.set_xlabel("t (s)")
    ax_g.set_ylabel("end-to-end distance |G| (µm)")
    ax_g.set_title("end-to-end distance (as Fig. 9)", fontsize=9)
    ax_g.grid(alpha=0.3)
    # shape snapshots, each centred on the chain's x (the drift is in the panel above)
    shifted = frames_um.copy()
    shifted[:, :, 0] -= com[:, None, 0]
    sel = shifted[ks][:, idx].reshape(-1, 3)
    lo, hi = _limits(sel, radius, margin=0.05)
    colours = _colours(len(ks))
    for col, (k, colour) in enumerate(zip(ks, colours, strict=True)):
        ax = fig.add_subplot(grid[1, col])
        _draw_beads(ax, shifted[k], radius, colour, bonds, alpha=0.45)
        ax.plot(shifted[k, idx[:1], 0], shifted[k, idx[:1], 2], "k*", ms=6)
        _set_view(ax, lo, hi, wall_um)
        ax.set_xlabel("x − x_com (µm)")
        ax.set_ylabel("z (µm)")
        ax.set_title(f"t = {times[k]:.3g} s" + (" (x–z, to scale; ★ first bead)" if col == 0
                                                  else ""), fontsize=8)
        ax.tick_params(labelsize=7)


def _plot_friction(fig, setup, frames_um, times, bonds, wall_um):
    radius = _radius_um(setup)
    name, idx = next(iter(setup.groups.items()))
    idx = np.asarray(idx)
    n = len(idx)
    force = setup.parameters.get("force_per_bead")
    if force is None:
        from .scenes import SEDIMENTATION_FORCE as force
    f_total = n * force  # a Quantity in N: per particle (analysis.friction_eq63)
    eta = setup.mobility.viscosity
    dia = 2.0 * setup.mobility.radius
    com_x_nm = frames_um[:, idx, 0].mean(axis=1) * 1000.0
    t_ps = np.asarray(times) * 1e12
    grid = fig.add_gridspec(1, 2, width_ratios=(1.4, 1.0))
    ax_c = fig.add_subplot(grid[0, 0])
    ax_view = fig.add_subplot(grid[0, 1])
    eq62 = analysis.friction_eq62(setup.mobility, frames_um[0] * 1000.0)
    if len(times) > 1:
        ok = t_ps[1:] > t_ps[0]
        mean_u = (com_x_nm[1:] - com_x_nm[0]) / (t_ps[1:] - t_ps[0])
        c_mean = np.full(len(mean_u), np.nan)
        good = ok & (mean_u != 0)
        c_mean[good] = analysis.friction_eq63(f_total, mean_u[good], eta, dia)
        ax_c.plot(np.asarray(times)[1:], c_mean, "C0-", lw=1.5,
                  label="Eq. 63 from the mean U_x since t = 0")
        if np.isfinite(c_mean).any():
            last = c_mean[np.isfinite(c_mean)][-1]
            ax_c.set_title(f"friction of the chain: C = {last:.6g} at t = {times[-1]:.3g} s; "
                           f"Eq. 62: {eq62:.6g}", fontsize=9)
    ax_c.axhline(eq62, color="C3", ls="--", lw=1.2, label=f"Eq. 62 (OTR) = {eq62:.6g}")
    ax_c.set_xlabel("t (s)")
    ax_c.set_ylabel("C = N F_s / (3πηD U_x) (dimensionless)")
    ax_c.text(0.01, 0.01, "U_x: mean centre-of-mass velocity since t = 0 (the frames are "
              "float32 DCD positions)", transform=ax_c.transAxes, fontsize=6.5)
    ax_c.legend(fontsize=7)
    ax_c.grid(alpha=0.3)
    _side_view(ax_view, frames_um, times, _snapshots(len(frames_um), 2), radius, bonds,
               wall_um, None, "side view (x–z), to scale")
    height = setup.parameters.get("height")
    if height is not None:
        ax_view.text(0.01, 0.99, f"H = {height.value_in_unit(u.micrometer):.4g} µm, "
                     f"N = {n}", transform=ax_view.transAxes, va="top", fontsize=7)


def _bond_events(log):
    """The events of ``bonds.jsonl`` of the latest run (the file is appended to)."""
    path = Path(log)
    if not path.is_file():
        return None
    events = []
    with open(path) as fh:
        for line in fh:
            line = line.strip()
            if line:
                try:
                    events.append(json.loads(line))
                except json.JSONDecodeError:
                    continue
    start = 0
    for k in range(1, len(events)):  # a new run starts where the step goes back
        if events[k].get("step", 0) < events[k - 1].get("step", 0):
            start = k
    return events[start:]


def clusters_over_time(frames_nm, times_s, contact_nm=None, events=None):
    """Cluster labels of every bead in every frame.

    From the bonding ``events`` of an
    :class:`~openmm_hshake.openmm.AggregationReporter` (their ``time_ps``
    and ``beads``) when given, else from the frames: beads closer than
    ``contact_nm`` (the rule the reporter applies) are in one cluster.

    Returns
    -------
    (n_frames, n_beads) int ndarray
        The smallest bead index of each bead's cluster.
    """
    frames_nm = np.asarray(frames_nm, dtype=float)
    n_frames, n = frames_nm.shape[:2]
    out = np.empty((n_frames, n), dtype=int)
    parent = np.arange(n)

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    def union(i, j):
        ri, rj = find(i), find(j)
        if ri != rj:
            parent[max(ri, rj)] = min(ri, rj)

    if events is not None:
        ordered = sorted(events, key=lambda e: e.get("time_ps", 0.0))
        k = 0
        for f, t in enumerate(np.asarray(times_s, dtype=float) * 1e12):
            while k < len(ordered) and ordered[k].get("time_ps", 0.0) <= t * (1 + 1e-9) + 1e-9:
                p, q = ordered[k]["beads"][:2]
                union(int(p), int(q))
                k += 1
            out[f] = [find(i) for i in range(n)]
        return out
    if contact_nm is None:
        raise ValueError("give the contact distance or the bonding events")
    for f in range(n_frames):
        parent[:] = np.arange(n)
        d = np.linalg.norm(frames_nm[f, :, None] - frames_nm[f, None], axis=-1)
        for i, j in zip(*np.nonzero(np.triu(d < contact_nm, k=1)), strict=True):
            union(int(i), int(j))
        out[f] = [find(i) for i in range(n)]
    return out


def _plot_aggregation(fig, setup, frames_um, times, bonds, wall_um, bonds_log):
    from matplotlib import colormaps

    radius = _radius_um(setup)
    contact = setup.parameters.get("contact_distance")
    contact_nm = None if contact is None else contact.value_in_unit(u.nanometer)
    events = _bond_events(bonds_log) if bonds_log is not None else None
    labels = clusters_over_time(frames_um * 1000.0, times, contact_nm, events)
    source = ("bonds.jsonl" if events is not None else
              f"beads closer than {contact_nm / 1000.0:.3g} µm")
    if events is not None:
        bonds = sorted({tuple(int(v) for v in c[1]) for e in events
                        for c in e.get("constraints", []) if c[0] == "distance"})
    else:
        x = frames_um[-1]
        d = np.linalg.norm(x[:, None] - x[None], axis=-1) * 1000.0
        bonds = [(int(i), int(j)) for i, j in zip(*np.nonzero(np.triu(d < contact_nm, k=1)),
                                                  strict=True)]
    counts = np.array([len(np.unique(row)) for row in labels])
    largest = np.array([np.bincount(np.unique(row, return_inverse=True)[1]).max()
                        for row in labels])
    grid = fig.add_gridspec(2, 2)
    ax_side = fig.add_subplot(grid[0, 0])
    ax_top = fig.add_subplot(grid[0, 1])
    ax_n = fig.add_subplot(grid[1, 0])
    ax_h = fig.add_subplot(grid[1, 1])
    final = labels[-1]
    roots = sorted(set(final.tolist()), key=lambda r: -(final == r).sum())
    cmap = colormaps["tab20"]
    bead_colour = {}
    for c, r in enumerate(roots):
        size = int((final == r).sum())
        colour = cmap(c % 20) if size > 1 else (0.6, 0.6, 0.6, 1.0)
        for i in np.flatnonzero(final == r):
            bead_colour[int(i)] = colour
    x_last = frames_um[-1]
    for ax, axes, title in ((ax_side, (0, 2), f"side view (x–z) at t = {times[-1]:.3g} s"),
                            (ax_top, (0, 1), f"top view (x–y) at t = {times[-1]:.3g} s")):
        _draw_beads(ax, frames_um[0], radius, "0.75", (), axes, alpha=0.5, lw=0.5,
                    face="none")
        colours = [bead_colour[i] for i in range(len(x_last))]
        _draw_beads(ax, x_last, radius, colours, (), axes, alpha=0.7)
        if bonds:
            from matplotlib.collections import LineCollection

            h, v = axes
            segs = [[(x_last[i, h], x_last[i, v]), (x_last[j, h], x_last[j, v])]
                    for i, j in bonds]
            ax.add_collection(LineCollection(segs, colors="k", linewidths=1.2), autolim=False)
        pts = np.vstack([frames_um[0], x_last])
        lo, hi = _limits(pts, radius, margin=0.05)
        _set_view(ax, lo, hi, wall_um if axes == (0, 2) else None, axes)
        ax.set_xlabel("x (µm)")
        ax.set_ylabel("z (µm)" if axes == (0, 2) else "y (µm)")
        ax.set_title(title + "; grey outlines: t = 0", fontsize=8.5)
    ax_top.text(0.01, 0.99, f"colours: clusters (grey: single spheres); black: rigid bonds "
                f"({len(bonds)})", transform=ax_top.transAxes, va="top", fontsize=6.5)
    ax_n.step(times, counts, where="post", color="C0", label="number of clusters")
    ax_n.step(times, largest, where="post", color="C3", label="beads in the largest cluster")
    ax_n.set_xlabel("t (s)")
    ax_n.set_ylabel("clusters (number) / largest cluster (beads)")
    ax_n.set_title(f"aggregation against time (clusters from {source})", fontsize=8.5)
    ax_n.legend(fontsize=7)
    ax_n.grid(alpha=0.3)
    n_beads = labels.shape[1]
    bins = np.arange(1, n_beads + 2)
    for row, label, style in ((labels[0], f"t = {times[0]:.3g} s", dict(color="0.6")),
                              (final, f"t = {times[-1]:.3g} s", dict(color="C0"))):
        sizes = np.bincount(np.unique(row, return_inverse=True)[1])
        hist = np.bincount(sizes, minlength=n_beads + 1)[1:]
        ax_h.bar(bins[:-1] + (0.2 if row is final else -0.2), hist, width=0.4, label=label,
                 **style)
    top = max(2, int(largest.max()) + 1)
    ax_h.set_xlim(0.4, top + 0.6)
    ax_h.set_xticks(range(1, top + 1, max(1, top // 10)))
    ax_h.set_xlabel("cluster size (beads)")
    ax_h.set_ylabel("clusters of that size (number)")
    ax_h.set_title("cluster-size histogram", fontsize=8.5)
    ax_h.legend(fontsize=7)


def _plot_generic(fig, setup, frames_um, times, bonds, wall_um):
    radius = _radius_um(setup)
    grid = fig.add_gridspec(1, 2)
    ax_view = fig.add_subplot(grid[0, 0])
    ax_z = fig.add_subplot(grid[0, 1])
    _side_view(ax_view, frames_um, times, _snapshots(len(frames_um)), radius, bonds, wall_um,
               setup.groups, "side view (x–z), to scale")
    for n, (name, idx) in enumerate(setup.groups.items()):
        com = frames_um[:, np.asarray(idx)].mean(axis=1)
        ax_z.plot(times, com[:, 2], color=f"C{n}", label=name)
    ax_z.set_xlabel("t (s)")
    ax_z.set_ylabel("centre-of-mass height z (µm)")
    if setup.groups:
        ax_z.legend(fontsize=7)
    ax_z.grid(alpha=0.3)


_SCENE_PLOTS = {"dimer-wall": (_plot_dimer_wall, (12, 6)),
                "sedimenting-pair": (_plot_pair, (15, 6)),
                "chain32": (_plot_chain, (15, 7.5)),
                "friction-chain": (_plot_friction, (13, 5)),
                "aggregation": (_plot_aggregation, (12, 9))}


# --------------------------------------------------------------------------
# the solver


#: Column names of the two solver CSVs: :class:`~openmm_hshake.openmm.HSHAKEReporter`'s
#: and the ``run`` command's own (``#step,time_s,iterations,...``).
_SOLVER_ALIASES = {"iterations": ("Iterations", "iterations"),
                   "mean_iterations": ("Mean iterations", "mean_iterations"),
                   "residual": ("Max relative residual", "max_relative_residual")}


def _read_solver_log(solver_log):
    """The columns of a solver CSV as float arrays: ``t_s`` (s), ``iterations``,
    ``mean_iterations``, ``residual`` (those present).

    Reads both :class:`~openmm_hshake.openmm.HSHAKEReporter`'s file (header
    ``#"Step","Time (ps)",...``; ``.gz``/``.bz2`` too) and the ``run``
    command's (header ``#step,time_s,...``).  Cells that are not numbers
    (``None``) are NaN.
    """
    name = str(solver_log)
    if name.endswith(".gz"):
        import gzip as opener
    elif name.endswith(".bz2"):
        import bz2 as opener
    else:
        opener = None
    with (opener.open(name, "rt") if opener else open(name, newline="")) as fh:
        lines = fh.read().splitlines()
    header = None
    rows = []
    for line in lines:
        if not line.strip():
            continue
        if line.startswith("#") or header is None and not line[:1].lstrip("-").isdigit():
            if header is None:
                header = [h.strip() for h in next(csv.reader([line.lstrip("#")]))]
            continue
        rows.append(next(csv.reader([line])))
    if header is None:  # no header at all: the reporter's columns
        header = ["Step", "Time (ps)", "Iterations", "Mean iterations", "Mobility products",
                  "Max relative residual"]
    cols = {}
    for k, column in enumerate(header):
        values = []
        for r in rows:
            try:
                values.append(float(r[k]))
            except (IndexError, ValueError):
                values.append(math.nan)
        cols[column] = np.array(values, dtype=float)
    out = {}
    if "Time (s)" in cols:
        out["t_s"] = cols["Time (s)"]
    elif "time_s" in cols:
        out["t_s"] = cols["time_s"]
    elif "Time (ps)" in cols:
        out["t_s"] = cols["Time (ps)"] * 1e-12
    for key, names in _SOLVER_ALIASES.items():
        for column in names:
            if column in cols:
                out[key] = cols[column]
                break
    return out


def plot_solver(path, solver_log, tolerance=None):
    """The solver statistics of a run: iterations and residual against time.

    Parameters
    ----------
    path : str or path or None
        PNG to write; ``None`` writes nothing.
    solver_log : str or path
        The run's ``solver.csv`` (:class:`~openmm_hshake.openmm.HSHAKEReporter`).
    tolerance : float, optional
        The relative constraint tolerance χ, drawn as a line.

    Returns
    -------
    matplotlib.figure.Figure
    """
    cols = _read_solver_log(solver_log)
    t = cols.get("t_s", np.array([]))
    fig = _figure((11, 4))
    ax_it, ax_res = fig.subplots(1, 2)
    if len(t):
        ax_it.plot(t, cols.get("iterations", np.full(len(t), np.nan)), ".", ms=3,
                   label="iterations of the reported step")
        if "mean_iterations" in cols:
            ax_it.plot(t, cols["mean_iterations"], "-", label="running mean")
        res = cols.get("residual", np.full(len(t), np.nan))
        ax_res.semilogy(t, np.maximum(res, 1e-18), ".-", ms=3, lw=0.6,
                        label="integrator (float64)")
    else:
        for ax in (ax_it, ax_res):
            ax.text(0.5, 0.5, "no solver reports", transform=ax.transAxes, ha="center")
    if tolerance is not None:
        ax_res.axhline(tolerance, color="k", ls="--", lw=0.8, label=f"tolerance χ = {tolerance:g}")
    ax_it.set_xlabel("t (s)")
    ax_it.set_ylabel("constraint-solver iterations (per step)")
    ax_it.set_title("solver iterations", fontsize=9)
    ax_res.set_xlabel("t (s)")
    ax_res.set_ylabel("largest relative constraint residual (dimensionless)")
    ax_res.set_title("constraint residual after each reported step", fontsize=9)
    for ax in (ax_it, ax_res):
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    if path is not None:
        fig.savefig(path, dpi=100)
    return fig


# --------------------------------------------------------------------------
# the run


def plot_run(path, setup, rows, solver_log, frames, *, solver_path="solver.png",
             bonds_log="bonds.jsonl"):
    """The figures of an ``openmm-hshake run``: the scene's physics, and the solver.

    Same inputs as the ``run`` command's plot: ``rows`` are the observable
    rows (only ``rows["time_s"]`` is read), ``frames`` the positions (nm) of
    every frame.

    Parameters
    ----------
    path : str or path or None
        PNG of the scene figure (``summary.png``); ``None`` writes nothing.
    setup : openmm_hshake.studies.scenes.SceneSetup
    rows : dict
        ``time_s`` (n_frames,) in s, and the other observables (unused).
    solver_log : str or path
        The run's ``solver.csv``.
    frames : (n_frames, n_beads, 3) array
        Positions in nm, frame 0 the initial configuration.
    solver_path : str, path or None
        Where the solver figure (:func:`plot_solver`) goes: a bare file name
        is taken next to ``path``; ``None`` skips it.
    bonds_log : str, path or None
        For the aggregation scene, the bonding events of
        :class:`~openmm_hshake.openmm.AggregationReporter`; a bare file name
        is taken next to ``solver_log``.  When it does not exist (or is
        ``None``) clusters come from the contact distance in the frames.

    Returns
    -------
    dict
        ``{"scene": Figure, "solver": Figure or None}``.
    """
    frames = np.asarray(frames, dtype=float)
    if frames.ndim != 3 or frames.shape[-1] != 3 or not len(frames):
        raise ValueError(f"frames must have shape (n_frames, n_beads, 3), got {frames.shape}")
    times = np.asarray(rows["time_s"], dtype=float)
    if len(times) != len(frames):
        raise ValueError(f"{len(times)} times for {len(frames)} frames")
    frames_um = frames / 1000.0
    bonds = scene_bonds(setup)
    wall_um = _wall_z_um(setup)
    plot, size = _SCENE_PLOTS.get(setup.name, (_plot_generic, (12, 5)))
    fig = _figure(size)
    if plot is _plot_aggregation:
        log = None
        if bonds_log is not None:
            log = Path(bonds_log)
            if len(log.parts) == 1 and solver_log is not None:
                log = Path(solver_log).parent / log
        plot(fig, setup, frames_um, times, bonds, wall_um, log)
    else:
        plot(fig, setup, frames_um, times, bonds, wall_um)
    _suptitle(fig, setup)
    if path is not None:
        fig.savefig(path, dpi=100)
    solver = None
    if solver_path is not None and solver_log is not None:
        target = Path(solver_path)
        if len(target.parts) == 1:  # a bare name: next to the scene figure
            target = None if path is None else Path(path).parent / target
        solver = plot_solver(target, solver_log, tolerance=setup.tolerance)
    return {"scene": fig, "solver": solver}
