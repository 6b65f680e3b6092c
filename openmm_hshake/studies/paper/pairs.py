"""Two rigid particles sedimenting side by side (Kutteh 2004, Sec. IV A).

Figs. 2-4 and Table II: trajectories, periods, the critical separation R_c by
bisection, the bounded case above a wall and the paper's own setting.
``openmm-hshake reproduce pair-rsd`` / ``pair-rsq`` run
:func:`sedimenting_pair_study` (the scene alone is
:func:`openmm_hshake.studies.scenes.sedimenting_pair`).
"""

from __future__ import annotations

import time

import numpy as np
import openmm.unit as u

from ... import builders
from .. import scenes
from .common import (D_NM, Reproduction, Table, _Angle, _crossing_time, _interp, _Model, _mobility,
                     _model_label, _pct, _plt, _save, _say, _settings, _step, _template)
from .data import PAPER_PAIRS

__all__ = ["pair_trajectory", "classify_pair", "critical_separation", "sedimenting_pair_study"]


# ==========================================================================
# Sec. IV A: a pair of rigid particles sedimenting side by side
# ==========================================================================
def _pair_model(particle, separation, mobility_kind="rpy", height_a=0.0):
    """Two copies of the RSD/RSQ side by side, axes vertical, at height ``height_a`` · a."""
    template = _template(particle)
    a = template.analytical_properties["major_semi_axis"].value_in_unit(u.nanometer)
    scene = builders.Scene(template.bead_radius)
    groups = []
    for placement in builders.pair_placements(template, separation * a, height=height_a * a):
        groups.append(scene.add(template, **placement))
    scene.add_gravity(scenes.SEDIMENTATION_FORCE)
    model = _Model.from_scene(scene, _mobility(mobility_kind))
    return model, a, groups, template.axis_beads


def pair_trajectory(particle="rsd", separation=3.0, dt_s=0.5, t_end=None, scheme="rk4_projected",
                    solver=None, tolerance=1e-6, mobility="rpy", height_a=0.0,
                    stop_q=None, r_bound=None, min_gap_a=None, record_every=1):
    """Integrate a sedimenting pair (Sec. IV A) and record R/a, Q and Z/a.

    Parameters
    ----------
    particle : {"rsd", "rsq"}
    separation : float
        [R/a](t0).
    dt_s : float
        Time step in s.
    t_end : float, optional
        Stop at this time (s).
    scheme, solver, tolerance
        Of :func:`openmm_hshake.dynamics.step`.  ``solver=None``: ``"hshake"``,
        or ``"newton"`` for the lubricated mobilities (with the exact
        near-contact hydrodynamics the squeeze mode of a bond is ~200 times
        less mobile than the far-field couplings, and HSHAKE's decoupled
        iteration diverges).
    mobility : {"rpy", "rpy_wall", "lubricated_rpy", "lubricated_rpy_wall"}
        ``"rpy_wall"`` puts a wall at z = 0 below the pair; ``"lubricated_rpy"``
        adds the exact two-sphere hydrodynamics of the bonded beads
        (:class:`~openmm_hshake.hydro.LubricatedRPY`).
    height_a : float
        Initial height of the centres of mass, in a (the bounded case: 2000).
    stop_q : float, optional
        Stop once |Q| (unwrapped, degrees) of the left particle reaches it:
        90 is the first maximum of R, 180 a full period.
    r_bound : float, optional
        Stop once R/a exceeds it ("separating").
    min_gap_a : float, optional
        Stop once the lowest bead surface is this close (in a) to the wall.
    record_every : int

    Returns
    -------
    dict
        ``t`` (s), ``R`` (R/a), ``Q`` (deg, unwrapped, left particle), ``Z``
        (left centre of mass z / a), ``iterations`` (per step), ``reason``
        (why it stopped), ``wall_time_s``, ``a_nm``.
    """
    if solver is None:
        solver = "newton" if mobility.startswith("lubricated") else "hshake"
    model, a, (left, right), axis = _pair_model(particle, separation, mobility, height_a)
    angle = _Angle(left, axis)
    radius = 0.5 * D_NM
    x = model.x0.copy()
    rec = {"t": [], "R": [], "Q": [], "Z": []}

    def separation(x):
        return float(np.linalg.norm(x[right].mean(0) - x[left].mean(0))) / a

    def record(t, r, q):
        rec["t"].append(t)
        rec["R"].append(r)
        rec["Q"].append(q)
        rec["Z"].append(float(x[left, 2].mean()) / a)

    record(0.0, separation(x), angle(x))
    iterations = []
    reason = "t_end"
    start = time.perf_counter()
    k = 0
    n_max = int(round(t_end / dt_s)) if t_end is not None else 10**9
    while k < n_max:
        x, rep = _step(model, x, dt_s, scheme, solver, tolerance)
        iterations.append(rep.solve.nit)
        k += 1
        t = k * dt_s
        q = angle(x)
        r = separation(x)
        done = None
        if stop_q is not None and abs(q) >= stop_q:
            done = f"|Q| reached {stop_q:g}°"
        elif r_bound is not None and r >= r_bound:
            done = f"R/a reached {r_bound:g}"
        elif min_gap_a is not None and (x[:, 2].min() - radius) / a <= min_gap_a:
            done = f"gap to the wall below {min_gap_a:g} a"
        if k % record_every == 0 or done:
            record(t, r, q)
        if done:
            reason = done
            break
    out = {key: np.array(v) for key, v in rec.items()}
    out.update(iterations=np.array(iterations), reason=reason, a_nm=a, dt_s=dt_s,
               scheme=scheme, solver=solver, tolerance=tolerance, mobility=mobility,
               separation=separation, particle=particle,
               wall_time_s=time.perf_counter() - start)
    return out


def _pair_periods(traj):
    """Half and full period of a periodic pair trajectory: Q crossing 90° and 180°."""
    t, q, z = traj["t"], np.abs(traj["Q"]), traj["Z"]
    out = {"R_max": float(traj["R"].max())}
    for name, level in (("half", 90.0), ("full", 180.0)):
        tc = _crossing_time(t, q, level)
        out[f"T_{name}"] = tc
        out[f"W_{name}"] = None if tc is None else float(z[0] - _interp(t, z, tc))
    return out


def classify_pair(particle, separation, r_bound=40.0, dt_s=0.5, scheme="rk4_projected",
                  t_max=20000.0, mobility="rpy"):
    """Periodic (R has a maximum: |Q| reaches 90°) or separating (R/a passes ``r_bound``).

    By the symmetry of the side-by-side pair, R is stationary exactly when the
    axes are horizontal (|Q| = 90°); a pair whose R/a passes ``r_bound`` with
    |Q| < 90° counts as separating.

    Returns
    -------
    dict
        ``periodic`` (bool or None if undecided at ``t_max``), ``R_max``
        (periodic) or ``Q_at_bound`` (separating), ``t`` and the run.
    """
    traj = pair_trajectory(particle, separation, dt_s, t_end=t_max, scheme=scheme,
                           stop_q=90.0, r_bound=r_bound, record_every=50, mobility=mobility)
    if traj["reason"].startswith("|Q|"):
        periodic = True
    elif traj["reason"].startswith("R/a"):
        periodic = False
    else:
        periodic = None
    return {"separation": separation, "periodic": periodic, "R_bound": r_bound,
            "R_max": float(traj["R"].max()) if periodic else None,
            "Q_at_bound": float(abs(traj["Q"][-1])) if periodic is False else None,
            "t": float(traj["t"][-1]), "steps": len(traj["iterations"]),
            "wall_time_s": traj["wall_time_s"]}


def critical_separation(particle, r_bound=40.0, lo=3.0, hi=8.0, tol=0.01, dt_s=0.5,
                        progress=None, mobility="rpy"):
    """Bisection for R_c/a between a periodic ``lo`` and a separating ``hi``.

    Returns
    -------
    dict
        ``bracket`` (lo, hi), ``estimate`` (the midpoint), ``extrapolated``
        1/(1/R_c − 1/R_bound) (see Notes) and ``runs``.

    Notes
    -----
    Far apart, the rotation rate falls like 1/R² while the drift is
    independent of R, so that 1/R0 − 1/R_max is the same for every
    periodic start: 1/R_c∞.  A pair counted periodic by the bound has
    R_max < R_bound, so the bisection finds R_c(bound) with
    1/R_c(bound) = 1/R_c∞ + 1/R_bound, and R_c∞ = 1/(1/R_c(bound) − 1/R_bound).
    """
    runs = []
    for r0 in (lo, hi):
        c = classify_pair(particle, r0, r_bound, dt_s, mobility=mobility)
        runs.append(c)
        _say(progress, f"  R/a = {r0:.4f}: {'periodic' if c['periodic'] else 'separating'}")
    if not (runs[0]["periodic"] and runs[1]["periodic"] is False):
        return {"bracket": None, "estimate": None, "extrapolated": None, "runs": runs,
                "R_bound": r_bound}
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        c = classify_pair(particle, mid, r_bound, dt_s, mobility=mobility)
        runs.append(c)
        _say(progress, f"  R/a = {mid:.4f}: {'periodic' if c['periodic'] else 'separating'}")
        if c["periodic"]:
            lo = mid
        else:
            hi = mid
    est = 0.5 * (lo + hi)
    return {"bracket": (lo, hi), "estimate": est, "R_bound": r_bound,
            "extrapolated": 1.0 / (1.0 / est - 1.0 / r_bound), "runs": runs}


def _extrema(traj):
    """Times, heights and R of the maxima (|Q| = 90° + 180° k) and minima (|Q| = 180° k) of R."""
    t, q, z, r = traj["t"], np.abs(traj["Q"]), traj["Z"], traj["R"]
    out = []
    level = 90.0
    while level <= q.max():
        tc = _crossing_time(t, q, level)
        kind = "R_max" if int(round(level / 90.0)) % 2 == 1 else "R_min"
        out.append({"kind": kind, "Q": level, "t": tc, "Z": _interp(t, z, tc),
                    "R": _interp(t, r, tc)})
        level += 90.0
    return out


def sedimenting_pair_study(particle="rsd", quick=False, output=None, progress=None):
    """Reproduce Sec. IV A for a pair of RSD or RSQ (Figs. 2-4, Table II).

    * trajectories from [R/a](t0) = 3 and 3.5 (RPY, ``rk4_projected``,
      δt = 0.5 s), one full period each, with a δt check at R/a = 3;
    * the critical separation R_c by bisection, with the outcome bound
      R/a = 20, 40, 80 (quick: 20, coarse);
    * the bounded case from Z/a = 2000 above a wall (RPYWall) until the pair
      is within 2 a of it (quick: from Z/a = 800);
    * the paper's own setting, Euler, δt = 0.005 s, HSHAKE, χ = 1e-6, for one
      period at R/a = 3 (quick: 1000 steps), for the iterations per step.
    """
    particle = particle.lower()
    paper = PAPER_PAIRS[particle]
    result = Reproduction(f"pair-{particle}", f"Sec. IV A: a pair of {particle.upper()} "
                          "sedimenting side by side", quick)
    start = time.perf_counter()
    dt, tol, scheme = (2.0 if quick else 1.0), 1e-6, "rk4_projected"
    rpy = _mobility("rpy")
    settings = _settings(rpy, scheme, dt, "hshake", tol)

    # -- trajectories and periods
    trajs = {}
    starts = (3.0,) if quick else (3.0, 3.5)
    for r0 in starts:
        _say(progress, f"pair {particle}: trajectory from R/a = {r0:g}")
        # to the second maximum of R (|Q| = 270°): 1.5 periods
        trajs[r0] = pair_trajectory(particle, r0, dt, stop_q=270.0, t_end=50000.0)
    check_dt = (1.0,) if quick else (0.5, 0.25)
    dt_runs = {}
    for d in check_dt:
        _say(progress, f"pair {particle}: R/a = 3 with δt = {d:g} s")
        dt_runs[d] = pair_trajectory(particle, 3.0, d, stop_q=180.0, t_end=50000.0,
                                     record_every=max(1, int(round(dt / d))))
    rows = []
    periods = {}
    for r0, tr in trajs.items():
        p = _pair_periods(tr)
        periods[r0] = p
        rows.append([r0, dt, p["R_max"], p["T_half"], p["W_half"], p["T_full"], p["W_full"],
                     p["W_full"] / p["T_full"], float(np.mean(tr["iterations"])),
                     tr["wall_time_s"]])
    for d, tr in dt_runs.items():
        p = _pair_periods(tr)
        periods[("dt", d)] = p
        rows.append([3.0, d, p["R_max"], p["T_half"], p["W_half"], p["T_full"], p["W_full"],
                     p["W_full"] / p["T_full"], float(np.mean(tr["iterations"])),
                     tr["wall_time_s"]])
    p3 = periods[3.0]
    result.tables.append(Table(
        "periods", f"{particle.upper()} pair in unbounded fluid: periods of the motion",
        ["R/a(t0)", "δt s", "R_max/a", "T_half s (Q: 0→90°)", "W_half/a", "T s (Q: 0→180°)",
         "W/a", "mean fall speed a/s", "iterations/step", "wall s"], rows, settings,
        [f"paper (Fig. 4, unbounded, R/a = 3): W_u = {paper['W_u']} a, T_u = {paper['T_u']} s, "
         f"W_u/T_u = {paper['W_u'] / paper['T_u']:.4g} a/s"
         if paper["W_u"] else "the paper gives no period for the RSQ pair",
         "T and W: time and fall (centre of mass, in a) until the axes have turned by 180°, "
         "when the pair is back at R/a(t0) (a full period); T_half, W_half: until the first "
         "maximum of R (axes horizontal)"]))
    dt_dev = {}
    for d, tr in dt_runs.items():
        p = periods[("dt", d)]
        dt_dev[d] = {"T": abs(p["T_full"] - p3["T_full"]) / p3["T_full"],
                     "W": abs(p["W_full"] - p3["W_full"]) / p3["W_full"],
                     "R_max": abs(p["R_max"] - p3["R_max"]) / p3["R_max"]}
    ref = min(dt_runs)
    result.check(f"period at δt = {dt:g} s vs δt = {ref:g} s", dt_dev[ref]["T"],
                 1e-3 if not quick else 1e-2, "the large time step's error is negligible")
    r_back = _interp(trajs[3.0]["t"], trajs[3.0]["R"], p3["T_full"])
    result.check("R/a = 3 is periodic: |R/a − 3| when Q has turned by 180°", abs(r_back - 3.0),
                 1e-2, "the pair is back at its start separation after one period")
    summary = {"mobility": "RPY", "scheme": scheme, "timestep_s": dt, "tolerance": tol,
               "R_max_3": p3["R_max"], "T_full_3": p3["T_full"], "W_full_3": p3["W_full"],
               "T_half_3": p3["T_half"], "W_half_3": p3["W_half"],
               "dt_check": {str(k): v for k, v in dt_dev.items()}}
    if paper["T_u"]:
        summary.update(
            T_full_vs_paper_pct=_pct(p3["T_full"], paper["T_u"]),
            W_full_vs_paper_pct=_pct(p3["W_full"], paper["W_u"]),
            T_half_vs_paper_pct=_pct(p3["T_half"], paper["T_u"]),
            W_half_vs_paper_pct=_pct(p3["W_half"], paper["W_u"]))

    # -- far-field estimate of R_c from the periodic runs: 1/R0 − 1/R_max = 1/R_c
    rc_far = {r0: 1.0 / (1.0 / r0 - 1.0 / p["R_max"]) for r0, p in periods.items()
              if not isinstance(r0, tuple)}

    # -- critical separation
    bounds = (20.0,) if quick else (20.0, 40.0, 80.0)
    rc_rows, rc = [], {}
    for b in bounds:
        _say(progress, f"pair {particle}: bisection for R_c, bound R/a = {b:g}")
        res = critical_separation(particle, b, lo=3.0, hi=8.0, tol=0.5 if quick else 0.01,
                                  dt_s=dt, progress=progress)
        rc[b] = res
        if res["bracket"] is None:
            rc_rows.append([b, None, None, None, None, None, len(res["runs"])])
            continue
        lo, hi = res["bracket"]
        rc_rows.append([b, lo, hi, res["estimate"], res["extrapolated"],
                        _pct(res["extrapolated"], paper["R_c"]), len(res["runs"])])
    result.tables.append(Table(
        "critical_separation", f"{particle.upper()} pair: critical separation R_c/a",
        ["R/a bound", "periodic at", "separating at", "R_c(bound)", "R_c extrapolated",
         "vs paper %", "runs"], rc_rows, settings,
        [f"paper: R_c/a ≈ {paper['R_c']}",
         "periodic: |Q| reaches 90° (R has a maximum) before R/a reaches the bound; "
         "separating: R/a reaches the bound first",
         "extrapolated: 1/(1/R_c(bound) − 1/bound), the far-field law 1/R0 − 1/R_max = 1/R_c",
         "far-field estimate from the periodic trajectories, 1/(1/R0 − 1/R_max): "
         + ", ".join(f"R/a(t0) = {k:g}: {v:.4g}" for k, v in rc_far.items())]))
    result.check("R/a = 3 is periodic", int(bool(rc[bounds[0]]["runs"][0]["periodic"])), 1,
                 "classified by the bisection's first run", "==")
    result.check("R/a = 8 separates", int(rc[bounds[0]]["runs"][1]["periodic"] is False), 1,
                 "classified by the bisection's second run", "==")
    summary["R_c"] = {b: {"bracket": r["bracket"], "extrapolated": r["extrapolated"]}
                      for b, r in rc.items()}
    summary["R_c_far_field"] = rc_far
    summary["R_c_paper"] = paper["R_c"]

    # -- diagnostic: the exact two-sphere hydrodynamics inside each particle
    if not quick:
        _say(progress, f"pair {particle}: RPY + exact near-contact pairs (diagnostic)")
        nf = pair_trajectory(particle, 3.0, dt, stop_q=180.0, t_end=50000.0,
                             mobility="lubricated_rpy")
        pn = _pair_periods(nf)
        nf_rc = critical_separation(particle, 40.0, lo=3.0, hi=8.0, tol=0.02, dt_s=dt,
                                    progress=progress, mobility="lubricated_rpy")
        nf_far = 1.0 / (1.0 / 3.0 - 1.0 / pn["R_max"])
        result.tables.append(Table(
            "near_field_diagnostic", f"{particle.upper()} pair: RPY against RPY with the exact "
            "two-sphere hydrodynamics of the bonded beads",
            ["mobility", "R_max/a (R/a(t0) = 3)", "T_half s", "T s", "W/a",
             "R_c far-field estimate", "R_c(40) bracket", "R_c extrapolated"],
            [["RPY", p3["R_max"], p3["T_half"], p3["T_full"], p3["W_full"], rc_far[3.0],
              rc[40.0]["bracket"] if 40.0 in rc else None,
              rc[40.0]["extrapolated"] if 40.0 in rc else None],
             ["RPY + exact near-contact pairs", pn["R_max"], pn["T_half"], pn["T_full"],
              pn["W_full"], nf_far, nf_rc["bracket"], nf_rc["extrapolated"]]],
            _settings(rpy, scheme, dt, "hshake (RPY) / newton (near field)", tol),
            ["near field: LubricatedRPY, the force–torque resistance of each bead pair closer "
             "than the pair cut-off corrected by the exact two-sphere one (the bonds are at "
             "s' = 2.002)",
             "R_c(40): bisection with the bound R/a = 40, tolerance 0.02"]))
        summary["near_field"] = {"R_max_3": pn["R_max"], "T_full_3": pn["T_full"],
                                 "T_half_3": pn["T_half"], "R_c_far_field": nf_far,
                                 "R_c_bracket_40": nf_rc["bracket"],
                                 "R_c_extrapolated_40": nf_rc["extrapolated"]}

    # -- bounded case (Fig. 4): from Z/a = 2000 above a wall
    z0 = 800.0 if quick else 2000.0
    _say(progress, f"pair {particle}: bounded case from Z/a = {z0:g} (RPYWall)")
    wall_traj = pair_trajectory(particle, 3.0, dt, t_end=100000.0, mobility="rpy_wall",
                                height_a=z0, min_gap_a=2.0)
    ext = _extrema(wall_traj)
    unb = _extrema(trajs[3.0])
    ext_rows = []
    maxima = [e for e in ext if e["kind"] == "R_max"]
    unb_max = [e for e in unb if e["kind"] == "R_max"]
    t_u = unb_max[1]["t"] - unb_max[0]["t"] if len(unb_max) > 1 else p3["T_full"]
    w_u = unb_max[0]["Z"] - unb_max[1]["Z"] if len(unb_max) > 1 else p3["W_full"]
    for k, e in enumerate(maxima):
        prev = maxima[k - 1] if k else None
        t_b = e["t"] - prev["t"] if prev else None
        w_b = prev["Z"] - e["Z"] if prev else None
        ext_rows.append([k + 1, e["t"], e["Z"], e["R"], t_b, w_b,
                         None if t_b is None else t_b - t_u,
                         None if w_b is None else w_u - w_b])
    result.tables.append(Table(
        "bounded", f"{particle.upper()} pair, R/a(t0) = 3, from Z/a = {z0:g} above a wall: "
        "maxima of R", ["occurrence", "t s", "Z/a", "R_max/a", "T_b s", "W_b/a",
                        "T_b − T_u s", "W_u − W_b (a)"], ext_rows,
        _settings(_mobility("rpy_wall"), scheme, dt, "hshake", tol),
        [f"unbounded (RPY) period between maxima: T_u = {t_u:.6g} s, W_u = {w_u:.6g} a",
         f"run stopped: {wall_traj['reason']} at t = {wall_traj['t'][-1]:.6g} s, "
         f"Z/a = {wall_traj['Z'][-1]:.6g}",
         "paper (Fig. 4): the wall decreases W and increases T (9 maxima before impact)"]))
    summary["bounded"] = {"Z0_a": z0, "maxima": len(maxima), "T_u": t_u, "W_u": w_u,
                          "T_b": [r[4] for r in ext_rows[1:]],
                          "W_b": [r[5] for r in ext_rows[1:]]}

    # -- the paper's own setting: Euler, δt = 0.005 s, HSHAKE
    _say(progress, f"pair {particle}: the paper's setting (Euler, δt = 0.005 s)")
    euler = pair_trajectory(particle, 3.0, 0.005, scheme="euler",
                            t_end=5.0 if quick else 50000.0, stop_q=None if quick else 180.0,
                            record_every=100)
    pe = _pair_periods(euler)
    its = float(np.mean(euler["iterations"]))
    paper_its = paper["iterations_table_ii"][0]
    result.tables.append(Table(
        "paper_setting", f"{particle.upper()} pair, R/a(t0) = 3, the paper's setting",
        ["scheme", "δt s", "steps", "iterations/step", "paper (Table II)", "diff %",
         "T s", "W/a", "R_max/a", "T vs rk4_projected %", "wall s"],
        [["euler", 0.005, len(euler["iterations"]), its, paper_its, _pct(its, paper_its),
          pe["T_full"], pe["W_full"], pe["R_max"],
          _pct(pe["T_full"], p3["T_full"]) if pe["T_full"] else None, euler["wall_time_s"]]],
        _settings(rpy, "euler", 0.005, "hshake", tol),
        ["quick: 1000 steps only (no period)" if quick else "one full period (Q: 0→180°)"]))
    summary["euler_iterations"] = its
    summary["euler_T_full"] = pe["T_full"]
    summary["paper_iterations"] = paper_its
    result.summary = summary
    result.data.update(trajectories=trajs, dt_runs=dt_runs, bounded=wall_traj, rc=rc,
                       euler=euler)
    _plot_pair(result, particle, trajs, wall_traj, ext, rc, output, dt)
    result.wall_time_s = time.perf_counter() - start
    return result


def _plot_pair(result, particle, trajs, wall_traj, ext, rc, output, dt):
    """Figs. 2-4, titled with the mobilities and schemes that ran; returns the figures."""
    if output is None:
        return []

    def ran(runs, key, default):
        return ", ".join(sorted({str(r.get(key, default)) for r in runs}))

    models = ", ".join(sorted({_model_label(r.get("mobility", "rpy")) for r in trajs.values()}))
    plt = _plt()
    fig, axes = plt.subplots(2, 2, figsize=(11, 8))
    ax = axes[0, 0]
    for r0, tr in trajs.items():
        ax.plot(tr["t"], tr["R"], label=f"R/a(t0) = {r0:g}")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("R/a")
    ax.set_title(f"{particle.upper()} pair, {models}, "
                 f"{ran(trajs.values(), 'scheme', 'rk4_projected')}, δt = {dt:g} s", fontsize=10)
    ax.legend(fontsize=8)
    ax = axes[0, 1]
    for r0, tr in trajs.items():
        ax.plot(tr["t"], np.abs(tr["Q"]), label=f"R/a(t0) = {r0:g}")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("|Q| (degrees, unwrapped)")
    ax.set_yticks(np.arange(0, 271, 45))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax = axes[1, 0]
    top = ax.twiny()
    for n, (r0, tr) in enumerate(trajs.items()):
        ax.plot(tr["R"], tr["Z"] - tr["Z"][0], color=f"C{n}", label=f"R/a, R/a(t0) = {r0:g}")
        top.plot(np.abs(tr["Q"]), tr["Z"] - tr["Z"][0], color=f"C{n}", ls=":",
                 label=f"|Q|, R/a(t0) = {r0:g}")
    ax.set_xlabel("R/a (solid)")
    top.set_xlabel("|Q| in degrees (dotted)")
    ax.set_ylabel("Z/a (fall from the start)")
    ax.text(0.02, 0.02, f"as Fig. {2 if particle == 'rsd' else 3} of the paper",
            transform=ax.transAxes, fontsize=8)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = top.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=7, loc="center right")
    ax = axes[1, 1]
    for n, (b, res) in enumerate(rc.items()):
        for run in res["runs"]:
            if run["periodic"]:
                ax.plot(run["separation"], run["R_max"], "o", color=f"C{n}", mfc="none")
            elif run["periodic"] is False:
                ax.plot(run["separation"], b, "x", color=f"C{n}")
        ax.plot([], [], "o", color=f"C{n}", mfc="none",
                label=f"bound {b:g}: periodic (R_max/a)")
        ax.plot([], [], "x", color=f"C{n}", label=f"bound {b:g}: separating (at the bound)")
        if res.get("extrapolated"):
            r0 = np.linspace(3.0, 0.999 * res["extrapolated"], 100)
            if n == len(rc) - 1:
                ax.plot(r0, 1.0 / (1.0 / r0 - 1.0 / res["extrapolated"]), "k:", lw=0.8,
                        label=f"1/(1/R0 − 1/R_c), R_c = {res['extrapolated']:.4g}")
    ax.set_yscale("log")
    ax.set_ylim(top=2.0 * max(rc))
    ax.set_xlabel("R/a(t0)")
    ax.set_ylabel("R_max/a")
    ax.set_title("bisection for R_c", fontsize=10)
    ax.legend(fontsize=6)
    fig.tight_layout()
    _save(fig, result, output, f"pair_{particle}.png")
    figures = [fig]

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    ax1.plot(wall_traj["R"], wall_traj["Z"], lw=0.8)
    ax1.set_xlabel("R/a")
    ax1.set_ylabel("Z/a (height above the wall)")
    ax1.set_title(f"{particle.upper()} pair from Z/a = {wall_traj['Z'][0]:.0f} "
                  f"({_model_label(wall_traj.get('mobility', 'rpy_wall'))})", fontsize=10)
    mx = [e for e in ext if e["kind"] == "R_max"]
    if len(mx) > 1:
        t_u, w_u = result.summary["bounded"]["T_u"], result.summary["bounded"]["W_u"]
        periods = np.diff([e["t"] for e in mx])
        falls = -np.diff([e["Z"] for e in mx])
        z_mid = [e["Z"] for e in mx[1:]]
        ax2.plot(periods - t_u, z_mid, "o-", label="T_b − T_u (s)")
        ax2.plot(w_u - falls, z_mid, "s-", label="(W_u − W_b)/a")
        ax2.axvline(0.0, color="k", lw=0.5)
        ax2.set_xlabel("change from the unbounded period (as Fig. 4)")
        ax2.set_ylabel("Z/a of the maximum of R that ends the period")
        ax2.legend(fontsize=8)
        ax2.set_title("period between maxima of R, relative to unbounded", fontsize=10)
    fig.tight_layout()
    _save(fig, result, output, f"pair_{particle}_bounded.png")
    figures.append(fig)
    return figures
