"""HSHAKE against SHAKE* for a 32-sphere chain (Kutteh 2004, Sec. IV C, Figs. 9-10).

``openmm-hshake reproduce chain32`` runs :func:`chain32_study` (the scene
alone is :func:`openmm_hshake.studies.scenes.chain32`): K(t), the end-to-end
distances and the snapshots of Fig. 10.
"""

from __future__ import annotations

import time

import numpy as np

from ... import analysis
from .. import scenes
from ...errors import HSHAKEError
from .common import (D_NM, Reproduction, Table, _interp, _Model, _model_label, _plt, _save, _say,
                     _settings, _step, linear_fit)

__all__ = ["chain32_study", "CHAIN32_SEED"]


# ==========================================================================
# Sec. IV C: HSHAKE against SHAKE* for a 32-sphere chain
# ==========================================================================
#: Times of the snapshots of Fig. 10 (s).
SNAPSHOT_TIMES = (0.0, 10.75, 21.5, 32.25, 43.0)


def _snapshot_times(t_end):
    """Fig. 10's times when the run reaches them, else five evenly spaced times."""
    if t_end >= SNAPSHOT_TIMES[-1] - 1e-9:
        return list(SNAPSHOT_TIMES)
    return [round(float(v), 6) for v in np.linspace(0.0, t_end, 5)]


def _nonbonded_min(x, n_bonded=1):
    """Smallest distance between beads more than ``n_bonded`` apart along the chain (nm)."""
    d = np.linalg.norm(x[:, None] - x[None], axis=2)
    iu = np.triu_indices(len(x), n_bonded + 1)
    return float(d[iu].min())


def _chain_run(model, solver, n_steps, dt, tol, record_every):
    """Euler run of the chain; stops (and says where) if the constraint solve fails."""
    x = model.x0.copy()
    frames, nit, failure = [x], [], None
    d_min = _nonbonded_min(x)
    t0 = time.perf_counter()
    for k in range(1, n_steps + 1):
        try:
            x_new, rep = _step(model, x, dt, "euler", solver, tol)
        except HSHAKEError as exc:
            failure = {"step": k, "t_s": k * dt, "error": type(exc).__name__,
                       "nonbonded_min_D": _nonbonded_min(x) / D_NM}
            break
        x = x_new
        nit.append(rep.solve.nit)
        d_min = min(d_min, _nonbonded_min(x))
        if k % record_every == 0:
            frames.append(x)
    return {"frames": np.array(frames), "iterations": float(np.mean(nit)) if nit else None,
            "failure": failure, "nonbonded_min_D": d_min / D_NM,
            "wall_time_s": time.perf_counter() - t0}


#: The chain's random seed: the scene's default, 2004, makes SHAKE* fail (see chain32_study).
CHAIN32_SEED = 6


def chain32_study(quick=False, output=None, progress=None, n_steps=None, record_every=10,
            seed=CHAIN32_SEED):
    """Reproduce Sec. IV C (Figs. 9 and 10): K(t) and the end-to-end distances.

    The scene :func:`openmm_hshake.studies.scenes.chain32` (RPY, 31 distance
    constraints at 1.4 D, Lennard-Jones σ = D, ε = k_B T, F_s along +x),
    integrated from the same random configuration with HSHAKE and with
    SHAKE*: Euler, δt = 0.01 s, χ = 1e-6, 4300 steps (quick: 500).

    The random configuration is seed 6 (:data:`CHAIN32_SEED`).  From the
    scene's default seed, 2004, the SHAKE* run brings two non-bonded beads
    to an overlap and its constraint solve diverges; the full run repeats
    that SHAKE* run and reports where it fails.
    """
    result = Reproduction("chain32", "Sec. IV C: a 32-sphere chain, HSHAKE against SHAKE*",
                          quick)
    start = time.perf_counter()
    setup = scenes.chain32(seed=seed)
    model = _Model.from_scene(setup.scene, setup.mobility)
    dt, tol = 0.01, 1e-6
    n_steps = n_steps or (500 if quick else 4300)
    settings = _settings(setup.mobility, "euler", dt, "hshake vs shake_star", tol,
                         steps=n_steps, seed=seed)
    runs = {}
    for solver in ("hshake", "shake_star"):
        _say(progress, f"chain32: {n_steps} steps with {solver} (seed {seed})")
        runs[solver] = _chain_run(model, solver, n_steps, dt, tol, record_every)
    failures = [[seed, solver, r["failure"]["step"] if r["failure"] else None,
                 r["nonbonded_min_D"], r["iterations"]] for solver, r in runs.items()]
    if not quick and seed != 2004:
        _say(progress, "chain32: SHAKE* from the scene's default seed 2004")
        other = _chain_run(_Model.from_scene(scenes.chain32(seed=2004).scene, setup.mobility),
                           "shake_star", n_steps, dt, tol, record_every)
        failures.append([2004, "shake_star", other["failure"]["step"] if other["failure"]
                         else None, other["failure"]["nonbonded_min_D"] if other["failure"]
                         else other["nonbonded_min_D"], other["iterations"]])
        result.summary["seed_2004_shake_star"] = other["failure"]
    for solver, r in runs.items():
        if r["failure"]:
            raise HSHAKEError(f"chain32: the {solver} run from seed {seed} failed at step "
                              f"{r['failure']['step']}; choose another seed")
    trajs = {k: r["frames"] for k, r in runs.items()}
    its = {k: r["iterations"] for k, r in runs.items()}
    walls = {k: r["wall_time_s"] for k, r in runs.items()}
    t = np.arange(len(trajs["hshake"])) * record_every * dt
    k_t = analysis.rms_difference(trajs["hshake"], trajs["shake_star"]) / D_NM
    g_h = np.linalg.norm(analysis.end_to_end(trajs["hshake"]), axis=1) / D_NM
    g_s = np.linalg.norm(analysis.end_to_end(trajs["shake_star"]), axis=1) / D_NM
    slope, intercept, r2 = linear_fit(t, k_t)
    res_h = float(analysis.compute_constraint_violations(trajs["hshake"][-1:],
                                                         model.constraints).max())
    rows = []
    for ts in _snapshot_times(t[-1]):
        rows.append([ts, _interp(t, k_t, ts), slope * ts + intercept, _interp(t, g_h, ts),
                     _interp(t, g_s, ts)])
    result.tables.append(Table(
        "k_of_t", "32-sphere chain: K(t) and end-to-end distances at the times of Fig. 10",
        ["t s", "K/D", "linear fit K/D", "|G| HSHAKE /D", "|G| SHAKE* /D"], rows, settings,
        [f"straight-line fit of K(t) over the whole run: slope {slope:.5g} D/s, intercept "
         f"{intercept:.4g} D, R² = {r2:.6f}",
         f"iterations per step: HSHAKE {its['hshake']:.4g}, SHAKE* {its['shake_star']:.4g}; "
         f"wall time {walls['hshake']:.1f} s and {walls['shake_star']:.1f} s",
         "the paper plots K/2.8 and |G| (Fig. 9) without printing values"]))
    result.tables.append(Table(
        "runs", "32-sphere chain: the runs", ["seed", "solver", "failed at step",
                                              "closest non-bonded beads /D", "iterations/step"],
        failures, settings,
        ["closest non-bonded beads: the smallest distance between beads not bonded to each "
         "other over the run (at the failure, for a failed run)"]))
    k_fifth = _interp(t, k_t, 0.2 * t[-1])
    result.check("K(t) grows: K(t_end)/K(t_end/5)", k_t[-1] / k_fifth, 2.0,
                 "K(t) grows with t (≈ 5 for a straight line through 0)", ">=")
    result.check("K(t) quasi-linear: R² of the straight-line fit", r2, 0.9,
                 "Fig. 9: K(t) ~ B t for Euler", ">=")
    result.check("HSHAKE constraints hold at the end (float64)", res_h, tol,
                 "largest relative residual of the last frame")
    result.summary.update({
        "mobility": "RPY", "scheme": "euler", "timestep_s": dt, "tolerance": tol,
        "steps": n_steps, "seed": seed, "K_end_D": float(k_t[-1]), "slope_D_per_s": slope,
        "intercept_D": intercept, "R2": r2, "G_end_hshake_D": float(g_h[-1]),
        "G_end_shake_star_D": float(g_s[-1]), "G_start_D": float(g_h[0]), "iterations": its,
        "wall_time_per_solver_s": walls,
        "nonbonded_min_D": {k: r["nonbonded_min_D"] for k, r in runs.items()}})
    result.data.update(t=t, K=k_t, G_hshake=g_h, G_shake_star=g_s, trajectories=trajs)
    _plot_chain(result, t, k_t, g_h, g_s, (slope, intercept, r2), trajs, record_every * dt,
                output, setup.mobility, dt)
    result.wall_time_s = time.perf_counter() - start
    return result


def _plot_chain(result, t, k_t, g_h, g_s, fit, trajs, frame_dt, output, mobility, dt=0.01):
    """Figs. 9 and 10, titled with the mobility that ran; returns the figures."""
    if output is None:
        return []
    plt = _plt()
    slope, intercept, r2 = fit
    fig, ax1 = plt.subplots(figsize=(7, 4.5))
    ax1.plot(t, k_t, "k-", label="K(t), RMS difference HSHAKE − SHAKE*")
    ax1.plot(t, slope * t + intercept, "k:", label=f"fit {slope:.4g} t + {intercept:.3g} "
             f"(R² = {r2:.4f})")
    ax1.set_xlabel("t (s)")
    ax1.set_ylabel("K (units of D)")
    ax2 = ax1.twinx()
    ax2.plot(t, g_h, "C0-", label="|G|, HSHAKE")
    ax2.plot(t, g_s, "C1--", label="|G|, SHAKE*")
    ax2.set_ylabel("end-to-end |G| (units of D)")
    h1, l1 = ax1.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax1.legend(h1 + h2, l1 + l2, fontsize=8, loc="upper left")
    ax1.set_title(f"{len(trajs['hshake'][0])}-sphere chain, {_model_label(mobility)}, Euler "
                  f"δt = {dt:g} s (as Fig. 9)", fontsize=10)
    fig.tight_layout()
    _save(fig, result, output, "chain32_K.png")
    figures = [fig]

    times = _snapshot_times(t[-1])
    fig, axes = plt.subplots(len(times), 2, figsize=(8, 2.2 * len(times)), squeeze=False)
    for row, ts in enumerate(times):
        k = min(int(round(ts / frame_dt)), len(trajs["hshake"]) - 1)
        for col, solver in enumerate(("hshake", "shake_star")):
            x = trajs[solver][k] / D_NM
            x = x - trajs["hshake"][k].mean(axis=0) / D_NM
            ax = axes[row, col]
            ax.plot(x[:, 0], x[:, 2], "-", color="0.6", lw=0.8)
            ax.scatter(x[:, 0], x[:, 2], s=18, c=np.arange(len(x)), cmap="viridis")
            ax.set_aspect("equal", adjustable="datalim")
            ax.set_title(f"{'HSHAKE' if solver == 'hshake' else 'SHAKE*'}, t = {ts:g} s",
                         fontsize=9)
            if row == len(times) - 1:
                ax.set_xlabel("x / D (force →)")
            ax.set_ylabel("z / D")
    fig.suptitle(f"snapshots ({_model_label(mobility)}; x-z projection, both centred on the "
                 "HSHAKE chain's centre)", fontsize=9)
    fig.tight_layout()
    _save(fig, result, output, "chain32_snapshots.png")
    figures.append(fig)
    return figures
