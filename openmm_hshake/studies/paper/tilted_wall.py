"""One rigid particle sedimenting along a wall inclined by J (Kutteh 2004, Sec. IV B).

Figs. 5-8 and Table III: a J sweep classified into the three regimes, with
the critical angles bracketed, and the drift angle of the isolated particle.
``openmm-hshake reproduce tilted-wall-rsd`` / ``tilted-wall-rsq``.
"""

from __future__ import annotations

import math
import time

import numpy as np
import openmm.unit as u

from ... import builders
from .. import scenes
from ...errors import HSHAKEError
from .common import (D_NM, Reproduction, Table, _Angle, _interp, _Model, _mobility, _mobility_name,
                     _model_label, _pct, _plt, _projection, _save, _say, _settings, _step,
                     _template)
from .data import PAPER_TILTED_WALL

__all__ = ["tilted_wall_run", "drift_angle", "tilted_wall"]


# ==========================================================================
# Sec. IV B: one rigid particle sedimenting along a wall inclined by J
# ==========================================================================
#: Range of the repulsive wall (Scene.add_wall_repulsion) and its strength, as in
#: scenes.dimer_wall: 10 k_B T over a gap of 0.05 D.
WALL_RANGE_D = 0.05
WALL_STRENGTH_KT = 10.0
#: A run "hits the wall" once the lowest bead surface is this close (in D): twice the
#: repulsion's range, so that the classification never depends on the repulsion.
HIT_GAP_D = 0.1


def _gravity_along_wall(tilt_deg):
    """Gravity at J to the wall plane z = 0: (−cos J, 0, −sin J), "downhill" along −x.

    The paper's J is the angle between the wall and gravity, so the component
    normal to the wall is sin J (:func:`builders.tilted_gravity_direction`).
    With downhill along −x, the axis angle Q of the builders
    (from the wall normal +z, positive towards +x) is positive towards
    *uphill*: the convention under which the RSQ of the paper turns from
    60° to about 130° (the Q axis of its Fig. 7 spans 60°-140°); see
    ``docs/reproduction.md``.
    """
    return builders.tilted_gravity_direction(tilt_deg * u.degree)


def _wall_model(particle, tilt_deg, z0_a=None, q0_deg=None, mobility="rpy_wall"):
    template = _template(particle)
    paper = PAPER_TILTED_WALL[particle]
    a = template.analytical_properties["major_semi_axis"].value_in_unit(u.nanometer)
    z0 = paper["Z0"] if z0_a is None else z0_a
    q0 = paper["Q0"] if q0_deg is None else q0_deg
    scene = builders.Scene(template.bead_radius)
    idx = scene.add(template, center=(0.0, 0.0, z0 * a), orientation=q0 * u.degree)
    scene.add_gravity(scenes.SEDIMENTATION_FORCE, direction=_gravity_along_wall(tilt_deg))
    scene.add_wall_repulsion(0.0, WALL_STRENGTH_KT * scenes.TEMPERATURE,
                             WALL_RANGE_D * scenes.DIAMETER)
    return _Model.from_scene(scene, _mobility(mobility)), a, idx, template.axis_beads


def _aitken(z):
    """Limit of a sequence z1, z2, z3 converging geometrically (None if it does not)."""
    d1, d2 = z[1] - z[0], z[2] - z[1]
    if d1 == 0.0:
        return float(z[2]), 0.0
    ratio = d2 / d1
    if not 0.0 <= ratio < 1.0:
        return None, ratio
    return float(z[2] + d2 * ratio / (1.0 - ratio)), ratio


def tilted_wall_run(particle="rsd", tilt_deg=4.0, dt_s=1.0, t_max=4000.0,
                    scheme="rk4_projected", tolerance=1e-6, z_leave=40.0, record_dt=10.0,
                    z0_a=None, q0_deg=None, mirror=False, mobility="rpy_wall"):
    """One particle sedimenting along a wall inclined by J (Sec. IV B), classified.

    Mobility RPYWall (Rotne–Prager–Blake, no lubrication), a repulsive wall
    of 10 k_B T over 0.05 D (never reached before the run stops), gravity
    F_s per sphere at ``tilt_deg`` to the wall.  Near the wall (gap below
    0.5 D) the step drops to δt/10.

    Regimes
    -------
    ``"hits"``
        The lowest bead surface comes within :data:`HIT_GAP_D` = 0.1 D of the
        wall (twice the repulsion's range): contact in the paper's sense.
    ``"leaves"``
        Z/a passes ``z_leave``, or at ``t_max`` the height is not converging
        (Aitken's Δ² over the last three thirds of the run gives no finite
        limit below ``z_leave``).
    ``"glides"``
        The height converges to a finite limit (reported as ``Z_ss``); the
        run stops early once Z/a changes by less than 1e-7 in 200 s.

    Parameters
    ----------
    mirror : bool
        Start from the mirror image of the paper's orientation, Q0 → −Q0
        (equivalently: gravity's component along the wall reversed).  The
        paper's sign convention for Q is not recoverable from its text.
    mobility : {"rpy_wall", "lubricated_rpy_wall"}
        The lubricated model is solved with ``"newton"`` (its stiff bond
        squeeze mode makes HSHAKE's decoupled iteration diverge), RPYWall
        with ``"hshake"``.

    Returns
    -------
    dict
        ``t``, ``Z`` (centre of mass height / a), ``S`` (distance travelled
        along the wall / a, downhill), ``Q`` (axis angle from the wall normal,
        degrees, unwrapped, positive towards uphill), ``gap`` (lowest bead
        surface / a), ``frames`` (positions in nm at the recorded times),
        ``regime``, ``Z_ss``, ``V_z``, ``V_par`` (a/s, at the end),
        ``iterations``, ``reason``.
    """
    if q0_deg is None:
        q0_deg = PAPER_TILTED_WALL[particle]["Q0"]
    if mirror:
        q0_deg = -q0_deg
    model, a, idx, axis = _wall_model(particle, tilt_deg, z0_a, q0_deg, mobility)
    solver = "newton" if mobility.startswith("lubricated") else "hshake"
    angle = _Angle(idx, axis)
    radius = 0.5 * D_NM
    contact = HIT_GAP_D * D_NM
    x = model.x0.copy()
    rec = {"t": [], "Z": [], "S": [], "Q": [], "gap": [], "frames": []}

    def record(x, t):
        rec["frames"].append(x.copy())
        com = x[idx].mean(axis=0)
        rec["t"].append(t)
        rec["Z"].append(float(com[2]) / a)
        rec["S"].append(-float(com[0]) / a)  # downhill is −x
        rec["Q"].append(angle(x))
        rec["gap"].append(float(x[idx, 2].min() - radius) / a)

    record(x, 0.0)
    t, next_record, iterations = 0.0, record_dt, []
    regime, reason = None, "t_max"
    gap_min = rec["gap"][0]
    start = time.perf_counter()
    while t < t_max - 1e-9:
        gap_nm = float(x[:, 2].min()) - radius
        h = dt_s if gap_nm > 0.5 * D_NM else 0.1 * dt_s
        h = min(h, t_max - t)
        try:
            x_new, rep = _step(model, x, h, scheme, solver, tolerance)
        except HSHAKEError as exc:
            if gap_nm < 0.5 * D_NM:
                regime, reason = "hits", f"step failed at the wall ({type(exc).__name__})"
                record(x, t)
                break
            raise
        x = x_new
        t += h
        iterations.append(rep.solve.nit)
        gap_nm = float(x[:, 2].min()) - radius
        gap_min = min(gap_min, gap_nm / a)
        if gap_nm < contact:
            regime, reason = "hits", f"gap below {HIT_GAP_D:g} D"
            record(x, t)
            break
        if t >= next_record - 1e-9:
            record(x, t)
            next_record += record_dt
            z = rec["Z"]
            if z[-1] >= z_leave:
                regime, reason = "leaves", f"Z/a reached {z_leave:g}"
                break
            lag = int(round(200.0 / record_dt))
            if len(z) > lag and t > 0.25 * t_max and abs(z[-1] - z[-1 - lag]) < 1e-7:
                regime, reason = "glides", "Z/a steady to 1e-7 over 200 s"
                break
    out = {k: np.array(v) for k, v in rec.items()}
    z_ss, ratio = None, None
    if regime is None:
        tt, zz = out["t"], out["Z"]
        z3 = [_interp(tt, zz, f * tt[-1]) for f in (1.0 / 3.0, 2.0 / 3.0, 1.0)]
        z_ss, ratio = _aitken(z3)
        if z_ss is None or z_ss >= z_leave:
            regime = "leaves" if z3[2] > z3[1] else "hits"
            reason = (f"height not converging at t_max (Δ² ratio {ratio:.3g})" if z_ss is None
                      else f"extrapolated height {z_ss:.3g} a beyond {z_leave:g} a")
        elif (z_ss * a - (out["Z"][-1] - out["gap"][-1]) * a) <= contact:
            regime, reason = "hits", "extrapolated height below contact"
        else:
            regime, reason = "glides", f"height converging (Δ² ratio {ratio:.3g})"
    if regime == "glides" and z_ss is None:
        z_ss = float(out["Z"][-1])
    tt = out["t"]
    k = max(0, len(tt) - 1 - int(round(100.0 / record_dt)))
    span = tt[-1] - tt[k]
    v_z = (out["Z"][-1] - out["Z"][k]) / span if span > 0 else 0.0
    v_par = (out["S"][-1] - out["S"][k]) / span if span > 0 else 0.0
    out.update(regime=regime, reason=reason, Z_ss=z_ss, aitken_ratio=ratio, V_z=v_z,
               V_par=v_par, iterations=np.array(iterations), tilt_deg=tilt_deg,
               particle=particle, dt_s=dt_s, a_nm=a, wall_time_s=time.perf_counter() - start,
               mobility=mobility, scheme=scheme,
               mirror=mirror, Q0=q0_deg, gap_min=gap_min,
               t_end=float(tt[-1]), Q_end=float(out["Q"][-1]), Z_end=float(out["Z"][-1]))
    return out


def _wall_iterations(particle, tilt_deg, run, samples=5, steps=200, dt_s=0.01,
                     mobility="rpy_wall"):
    """HSHAKE iterations per step of the paper's setting (Euler, δt = 0.01 s, χ = 1e-6).

    Short Euler segments of ``steps`` steps, started from ``samples`` evenly
    spaced recorded states of ``run`` (:func:`tilted_wall_run`), are
    averaged: an estimate of Table III's average over the whole run.
    """
    model, a, idx, axis = _wall_model(particle, tilt_deg, mobility=mobility)
    frames = run["frames"]
    picks = np.unique(np.linspace(0, len(frames) - 1, samples + 1)[:-1].astype(int))
    its = []
    for k in picks:
        y = frames[k].copy()
        for _ in range(steps):
            if float(y[:, 2].min()) - 0.5 * D_NM < HIT_GAP_D * D_NM:
                break
            try:
                y, rep = _step(model, y, dt_s, "euler")
            except HSHAKEError:
                break
            its.append(rep.solve.nit)
    return float(np.mean(its)) if its else None


def drift_angle(particle="rsd", q_deg=None, mobility=None):
    """Sedimentation drift angle θ(Q) of an isolated particle, in degrees.

    Gravity along +x on every bead; Q is the axis angle from +z (positive
    towards +x).  θ = atan2(U_z, U_x) of the centre-of-mass velocity of the
    exact constrained (rigid-body) motion (:func:`_projection`): the angle by
    which the particle drifts off the direction of gravity, positive towards
    +z.  Far from a wall, a particle sedimenting at J to the wall leaves it
    when θ > J.

    Returns
    -------
    q_deg, theta_deg : ndarray
    """
    mobility = mobility or _mobility("rpy")
    template = _template(particle)
    q_deg = np.linspace(0.0, 180.0, 181) if q_deg is None else np.atleast_1d(q_deg)
    theta = []
    for q in q_deg:
        x = template.placed_coordinates((0.0, 0.0, 0.0), math.radians(q))
        f = np.zeros_like(x)
        f[:, 0] = 1.0
        vel, _ = _projection(mobility, x, f, template.constraints)
        v = vel.mean(axis=0)
        theta.append(math.degrees(math.atan2(v[2], v[0])))
    return np.asarray(q_deg, dtype=float), np.array(theta)


def _exact_dimer_drift():
    """Largest drift angle of the RSD with the exact two-sphere hydrodynamics.

    From :class:`~openmm_hshake.hydro.LubricatedRPY`, which is exact for an
    isolated pair (the bond at s' = 2.002 is inside its pair cut-off).  Returns (r, θ_max) with r = μ∥/μ⊥ the ratio of the axial to
    the transverse mobility of the dimer, θ_max = atan((r − 1)/(2√r)).
    """
    template = _template("rsd")
    x = template.placed_coordinates((0.0, 0.0, 0.0), 0.0)
    m = _mobility("lubricated_rpy").matrix(x)
    axial = float(m[2::3, 2::3].sum()) / 4.0  # both beads pushed along the axis (z)
    transverse = float(m[0::3, 0::3].sum()) / 4.0
    r = axial / transverse
    return r, math.degrees(math.atan((r - 1.0) / (2.0 * math.sqrt(r))))


def _bracket(results, lower, upper):
    """Largest tilt with regime in ``lower`` and smallest larger tilt in ``upper``."""
    tilts = sorted(results)
    lo = [j for j in tilts if results[j] in lower]
    hi = [j for j in tilts if results[j] in upper and (not lo or j > max(lo))]
    if not lo or not hi:
        return None
    return (max(lo), min(hi))


def tilted_wall(particle="rsd", quick=False, output=None, progress=None, mobility="rpy_wall"):
    """Reproduce Sec. IV B for the RSD or RSQ (Figs. 5-8, Table III).

    A sweep over the paper's tilts J (RPYWall, ``rk4_projected``, δt = 2 s,
    checked against 1 s; quick: a subset, shorter runs), each run classified into the
    three regimes; J1 and J2 bracketed by bisection between the sweep's
    neighbours (full only); iterations per step of the paper's setting
    (Euler, δt = 0.01 s) sampled along each run; the drift angle of the
    isolated particle, which sets J1.
    """
    particle = particle.lower()
    paper = PAPER_TILTED_WALL[particle]
    result = Reproduction(f"tilted-wall-{particle}", f"Sec. IV B: one {particle.upper()} "
                          "sedimenting along a wall inclined by J", quick)
    start = time.perf_counter()
    dt = 2.0
    t_max = (1500.0 if quick else (4000.0 if particle == "rsd" else 3000.0))
    tol = 1e-6
    mob = _mobility(mobility)
    settings = _settings(mob, "rk4_projected", dt, "hshake", tol,
                         **{"wall": f"repulsion {WALL_STRENGTH_KT:g} kT over {WALL_RANGE_D:g} D",
                            "t_max": f"{t_max:g} s",
                            "start": f"Z/a = {paper['Z0']}, Q = {paper['Q0']}°"})
    if quick:
        tilts = (2.5, 5.0, 7.0) if particle == "rsd" else (1.0, 4.0, 5.0)
    else:
        tilts = paper["tilts"] + paper["extra_tilts"]
    runs = {}
    for j in tilts:
        _say(progress, f"tilted wall {particle}: J = {j:g}°")
        runs[j] = tilted_wall_run(particle, j, dt, t_max, mobility=mobility)
    regimes = {j: r["regime"] for j, r in runs.items()}
    j1 = _bracket(regimes, {"leaves"}, {"glides", "hits"})
    j2 = _bracket(regimes, {"leaves", "glides"}, {"hits"})
    refined = {}
    if not quick:
        for name, br, lower in (("J1", j1, {"leaves"}), ("J2", j2, {"leaves", "glides"})):
            if br is None:
                continue
            lo, hi = br
            for _ in range(4):
                mid = round(0.5 * (lo + hi), 4)
                _say(progress, f"tilted wall {particle}: bisection for {name}, J = {mid:g}°")
                r = tilted_wall_run(particle, mid, dt, t_max, mobility=mobility)
                runs[mid] = r
                if r["regime"] in lower:
                    lo = mid
                else:
                    hi = mid
            refined[name] = (lo, hi)
    regimes = {j: r["regime"] for j, r in runs.items()}
    mirrored = {}
    if not quick:
        for j in tilts:
            _say(progress, f"tilted wall {particle}: mirrored start, J = {j:g}°")
            mirrored[j] = tilted_wall_run(particle, j, dt, t_max, mirror=True,
                                          mobility=mobility)
    j_check = 5.0 if particle == "rsd" else 4.0
    if j_check not in runs:
        j_check = sorted(runs)[len(runs) // 2]
    base = runs[j_check]
    t_check = min(base["t_end"], 1000.0)
    check = tilted_wall_run(particle, j_check, 0.5 * dt, t_check, mobility=mobility)
    z_base = _interp(base["t"], base["Z"], t_check)
    dz = abs(check["Z_end"] - z_base) / z_base
    dq = abs(check["Q_end"] - _interp(base["t"], base["Q"], t_check))
    its = {}
    for j in sorted(runs):
        if j in paper["iterations_table_iii"] or (quick and j in tilts):
            _say(progress, f"tilted wall {particle}: Euler iterations at J = {j:g}°")
            its[j] = _wall_iterations(particle, j, runs[j], samples=3 if quick else 5,
                                      steps=100 if quick else 200, mobility=mobility)
    rows = []
    for j in sorted(runs):
        r = runs[j]
        p_its = paper["iterations_table_iii"].get(j)
        m = mirrored.get(j)
        rows.append([j, r["regime"], "hits" if j in paper["hits"] else
                     ("–" if j not in paper["tilts"] else "leaves or glides"),
                     None if m is None else m["regime"],
                     None if m is None else m["gap_min"],
                     None if m is None else m["Z_ss"],
                     r["t_end"], r["Z_end"], r["Z_ss"], r["Q_end"], r["gap_min"],
                     r["V_z"], r["V_par"], float(np.mean(r["iterations"])), its.get(j), p_its,
                     _pct(its.get(j), p_its), r["reason"]])
    result.tables.append(Table(
        "sweep", f"{particle.upper()} near a wall inclined by J: regimes",
        ["J deg", "regime", "paper", "mirrored start", "its min gap/a", "its Z_ss/a",
         "t_end s", "Z/a end", "Z_ss/a", "Q end deg", "min gap/a",
         "V_z a/s", "V_par a/s", "iterations rk4_projected", "iterations Euler δt=0.01 s",
         "paper (Table III)", "diff %", "why"], rows, settings,
        ["Q: axis angle from the wall normal, positive uphill; Z: centre-of-mass height; "
         "gap: lowest bead surface to the wall",
         f"start Q = {paper['Q0']}°; mirrored start: Q = −{paper['Q0']}° (full runs only)",
         "paper column: the runs its captions mark as touching the wall (J = "
         + ", ".join(f"{h:g}°" for h in paper["hits"]) + "); the text gives no J1",
         "iterations Euler: the paper's setting (Euler, δt = 0.01 s, HSHAKE, χ = 1e-6) in short "
         "segments sampled along the run"]))
    drift_model = _mobility("rpy") if mobility == "rpy_wall" else _mobility("lubricated_rpy")
    q, theta = drift_angle(particle, mobility=drift_model)
    k = int(np.argmax(theta))
    r_ex, th_ex = _exact_dimer_drift()
    crit_rows = [["J1 (leaves | glides)", j1, refined.get("J1"), None,
                  f"drift angle of the isolated particle, RPY: max θ = {theta[k]:.4g}° at "
                  f"Q = {q[k]:g}°"],
                 ["J2 (glides | hits)", j2, refined.get("J2"), paper["J2_bracket"], "–"]]
    if particle == "rsd":
        crit_rows[0][4] += (f"; exact two-sphere hydrodynamics (s' = 2.002): r = μ∥/μ⊥ = "
                            f"{r_ex:.5g}, max θ = {th_ex:.4g}°")
    result.tables.append(Table(
        "critical_angles", f"{particle.upper()}: critical tilts",
        ["", "bracket from the sweep", "bisected", "paper", "note"], crit_rows, settings))
    result.check(f"δt = {dt:g} s vs {0.5 * dt:g} s at J = {j_check:g}°: relative Z/a at "
                 f"t = {t_check:g} s",
                 dz, 1e-3, "the time step's error is negligible")
    result.check("three regimes found", len(set(regimes.values())), 3,
                 "leaves, glides and hits all occur in the sweep", "==")
    result.summary = {
        "mobility": _mobility_name(mob), "scheme": "rk4_projected", "timestep_s": dt,
        "tolerance": tol,
        "t_max_s": t_max, "regimes": regimes, "J1_bracket": refined.get("J1", j1),
        "J2_bracket": refined.get("J2", j2), "paper_J2_bracket": paper["J2_bracket"],
        "glide_heights": {j: r["Z_ss"] for j, r in runs.items() if r["regime"] == "glides"},
        "drift_angle_max_deg": float(theta[k]), "drift_angle_max_at_Q": float(q[k]),
        "euler_iterations": its,
        "dt_check": {"dZ_rel": dz, "dQ_deg": dq, "J": j_check, "t": t_check}}
    if particle == "rsd":
        result.summary["exact_dimer_drift_angle_max_deg"] = th_ex
    result.summary["regimes_mirrored_start"] = {j: r["regime"] for j, r in mirrored.items()}
    result.data.update(runs=runs, mirrored=mirrored, drift=(q, theta))
    _plot_wall(result, particle, runs, (q, theta), output, mob, drift_model)
    result.wall_time_s = time.perf_counter() - start
    return result


def _plot_wall(result, particle, runs, drift, output, mobility, drift_mobility):
    """The J sweep (Figs. 5-8) and the drift angle, titled with the mobilities that ran.

    Returns the figures.
    """
    if output is None:
        return []
    plt = _plt()
    fig, axes = plt.subplots(2, 2, figsize=(11, 8))
    colors = {"leaves": "C0", "glides": "C2", "hits": "C3"}
    styles = ["-", "--", "-.", ":"]
    for n, j in enumerate(sorted(runs)):
        r = runs[j]
        kw = dict(color=colors.get(r["regime"], "k"), ls=styles[n % 4], lw=1.0,
                  label=f"J = {j:g}° ({r['regime']})")
        axes[0, 0].plot(r["Z"], -r["S"], **kw)
        axes[0, 1].plot(np.abs(r["Q"]), -r["S"], **kw)
        t = r["t"]
        if len(t) > 2:
            vz = np.gradient(r["Z"], t)
            vp = np.gradient(r["S"], t)
            axes[1, 0].plot(vz, -r["S"], **kw)
            axes[1, 1].plot(vp, -r["S"], **kw)
    axes[0, 0].set_xlabel("Z/a (height above the wall)")
    axes[0, 0].set_ylabel("−S/a (distance along the wall)")
    axes[0, 0].set_xscale("log")
    schemes = sorted({str(r.get("scheme", "rk4_projected")) for r in runs.values()})
    axes[0, 0].set_title(f"{particle.upper()}, {_model_label(mobility)}, {', '.join(schemes)} "
                         f"(as Fig. {5 if particle == 'rsd' else 7})", fontsize=10)
    axes[0, 0].legend(fontsize=6)
    axes[0, 1].set_xlabel("|Q| (degrees from the wall normal)")
    axes[1, 0].set_xlabel("V_z (a/s)")
    axes[1, 0].set_ylabel("−S/a")
    axes[1, 1].set_xlabel("V_par (a/s)")
    axes[1, 0].set_title(f"velocities (as Fig. {6 if particle == 'rsd' else 8})", fontsize=10)
    fig.tight_layout()
    _save(fig, result, output, f"tilted_wall_{particle}.png")
    figures = [fig]

    q, theta = drift
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(q, theta)
    ax.axhline(0, color="k", lw=0.5)
    for j in sorted(runs):
        ax.axhline(j, color=colors.get(runs[j]["regime"], "k"), lw=0.6, ls=":")
    ax.set_xlabel("axis angle from +z, towards the direction of gravity (degrees)")
    ax.set_ylabel("drift angle θ towards +z (degrees)")
    ax.set_title(f"isolated {particle.upper()} ({_model_label(drift_mobility)}): drift off "
                 "gravity; dotted: tilts J", fontsize=9)
    fig.tight_layout()
    _save(fig, result, output, f"drift_angle_{particle}.png")
    figures.append(fig)
    return figures
