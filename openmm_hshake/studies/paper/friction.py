"""Tables IV and V of Kutteh (2004): friction of a straight chain parallel to a wall.

Sec. IV D: C from a short HSHAKE run (Eq. 63), Eq. 62, Eq. 58, C* (SHAKE*),
the spin ⟨Ω_y⟩, U_x, max |U_z| and HSHAKE iterations, checked against the
exact constrained motion (the mobility-metric projection of the dense
mobility).  ``openmm-hshake reproduce table-iv`` / ``table-v``.
"""

from __future__ import annotations

import time

import numpy as np
import openmm.unit as u

from ... import analysis, units
from .. import scenes
from .common import (D_NM, PS_PER_S, Reproduction, Table, _Model, _mobility, _mobility_name,
                     _model_label, _pct, _plt, _projection, _save, _say, _settings, _step)
from .data import PAPER_TABLE_IV, PAPER_TABLE_V

__all__ = ["friction_row", "friction_table"]


# ==========================================================================
# Tables IV and V: chain friction (Sec. IV D)
# ==========================================================================
def _spin(mobility, x, total_forces):
    """Bead angular velocities W = M_WF F (torque-free spheres, T = 0), in 1/ps."""
    n = len(x)
    m6 = mobility.matrix(x, rotation=True)
    return (m6[3 * n:, :3 * n] @ np.asarray(total_forces, dtype=float).ravel()).reshape(n, 3)


def friction_row(n_beads, height_nm, mobility, n_steps=4, dt_s=1e-4, tolerance=1e-10,
                 scheme="rk4"):
    """One row of Table IV/V: Eqs. 63, 62, 58, C*, spin, velocities and iterations.

    A straight chain of ``n_beads`` spheres at spacing 1.1 D along x, centre
    line at ``height_nm``, F_s x̂ on every sphere
    (:func:`openmm_hshake.studies.scenes.friction_chain`).  Two short runs of
    ``n_steps`` steps (HSHAKE and SHAKE*); U from central differences at the
    first interior frame, C = N F_s / (3πηD U_x) (Eq. 63).

    Returns
    -------
    dict
    """
    setup = scenes.friction_chain(n_beads=n_beads, height=height_nm * u.nanometer)
    model = _Model.from_scene(setup.scene, mobility)
    cs = model.constraints
    forces0 = model.force_fn(model.x0)
    f_total = float(forces0[:, 0].sum())  # N F_s, kJ/mol/nm
    eta = mobility.viscosity.value_in_unit(units.VISCOSITY)
    out = {"N": n_beads, "height_nm": height_nm}
    for solver in ("hshake", "shake_star"):
        x = model.x0.copy()
        frames, iterations, gammas = [x], [], []
        for _ in range(n_steps):
            x_new, rep = _step(model, x, dt_s, scheme, solver, tolerance, max_iterations=20000)
            gammas.append(np.array(rep.solve.multipliers))
            iterations.append(rep.solve.nit)
            x = x_new
            frames.append(x)
        frames = np.array(frames)
        vel = analysis.central_difference_velocity(frames, dt_s * PS_PER_S)  # nm/ps, frames 1..
        ux = vel[:, :, 0].mean(axis=1)
        c = analysis.friction_eq63(f_total, ux, eta, D_NM)
        key = "" if solver == "hshake" else "_star"
        out[f"C63{key}"] = float(c[0])
        out[f"C63{key}_spread"] = float(np.ptp(c) / c[0])
        out[f"iterations{key}"] = float(np.mean(iterations))
        if solver == "hshake":
            out["frames"] = frames
            # lowest bead centre relative to contact (z = a), in D: RPB moves beads at
            # contact towards the wall
            out["min_gap_D"] = float((frames[:, :, 2].min() - 0.5 * D_NM) / D_NM)
            out["U_x"] = float(ux[0]) * PS_PER_S / D_NM  # D/s
            out["U_z_max"] = float(np.abs(vel[0, :, 2]).max()) * PS_PER_S / D_NM
            out["U_x_bead_spread"] = float(np.ptp(vel[0, :, 0]) / ux[0])
            x1 = frames[1]
            # constraint forces of the HSHAKE step from its multipliers, F^c = −Σ γ_k ∇σ_k(t0)
            jac = cs.jacobian(frames[0])
            fc_gamma = -(jac.T @ gammas[0]).reshape(-1, 3)
            out["constraint_force_sum"] = float(np.abs(fc_gamma.sum(axis=0)).max() / f_total)
            u_proj, fc_proj = _projection(mobility, x1, model.force_fn(x1), cs)
            ux_proj = float(u_proj[:, 0].mean())
            out["C_projection"] = float(analysis.friction_eq63(f_total, ux_proj, eta, D_NM))
            out["U_z_max_projection"] = float(np.abs(u_proj[:, 2]).max()) * PS_PER_S / D_NM
            w_gamma = _spin(mobility, frames[0], forces0 + fc_gamma)
            _, fc0 = _projection(mobility, frames[0], forces0, cs)
            w_proj = _spin(mobility, frames[0], forces0 + fc0)
            out["omega_y"] = float(w_gamma[:, 1].mean()) * PS_PER_S  # rad/s
            out["omega_y_projection"] = float(w_proj[:, 1].mean()) * PS_PER_S
    out["eq62"] = analysis.friction_eq62(mobility, model.x0)
    out["eq58"] = analysis.friction_eq58(mobility, model.x0)
    out["dev_63_projection"] = abs(out["C63"] - out["C_projection"]) / out["C_projection"]
    out["dev_63_62"] = (out["C63"] - out["eq62"]) / out["eq62"]
    out["U_z_over_U_x"] = out["U_z_max"] / out["U_x"]
    return out


def friction_table(which="v", quick=False, output=None, progress=None, sizes=None,
                   mobility="lubricated_rpy_wall"):
    """Reproduce Table IV (``which="iv"``, H = (0.5 + 1e-6) D) or Table V (H = 10 L).

    Mobility ``mobility`` (default the lubricated Rotne–Prager–Blake model,
    ``"rpy_wall"`` for the far field alone; wall at z = 0); RK4,
    δt = 1e-4 s, χ = 1e-10, four steps per run (HSHAKE and SHAKE*).
    ``quick``: N = 5 and 10 only.
    """
    which = which.lower()
    paper = PAPER_TABLE_IV if which == "iv" else PAPER_TABLE_V
    result = Reproduction(f"table-{which}", f"Table {which.upper()}: friction of a straight "
                          "chain parallel to a wall (Sec. IV D)", quick)
    start = time.perf_counter()
    kind = mobility
    mobility = _mobility(kind)
    dt_s, tol, n_steps = 1e-4, 1e-10, 4
    sizes = sizes or ((5, 10) if quick else tuple(paper))
    rows = []
    for n in sizes:
        length = n + 0.1 * (n - 1)  # L / D
        height = (0.5 + 1e-6) if which == "iv" else 10.0 * length  # H / D
        _say(progress, f"table {which}: N = {n}, H = {height:g} D")
        r = friction_row(n, height * D_NM, mobility, n_steps=n_steps, dt_s=dt_s,
                         tolerance=tol)
        r["H_over_D"] = height
        rows.append(r)
    settings = _settings(mobility, "rk4", dt_s, "hshake and shake_star", tol,
                         steps=f"{n_steps} per run", **{"H": "(0.5 + 1e-6) D" if which == "iv"
                                                       else "10 L"})
    columns = ["N", "C Eq.63", "paper C", "diff %", "Eq.62", "paper", "diff %", "Eq.58",
               "paper", "diff %", "C*", "paper", "diff %", "<Ω_y> rad/s", "paper", "diff %",
               "Ω_y a/U_x", "paper", "U_x D/s", "paper", "diff %", "max|U_z| D/s", "iterations",
               "paper", "C*/C − 1 %", "paper"]
    table = []
    for r in rows:
        p = paper[r["N"]]
        table.append([r["N"], r["C63"], p["C"], _pct(r["C63"], p["C"]), r["eq62"], p["eq62"],
                      _pct(r["eq62"], p["eq62"]), r["eq58"], p["eq58"], _pct(r["eq58"], p["eq58"]),
                      r["C63_star"], p["C_star"], _pct(r["C63_star"], p["C_star"]),
                      r["omega_y"], p["omega_y"], _pct(r["omega_y"], p["omega_y"]),
                      0.5 * r["omega_y"] / r["U_x"],
                      None if p["omega_y"] is None else 0.5 * p["omega_y"] / p["U_x"],
                      r["U_x"], p["U_x"], _pct(r["U_x"], p["U_x"]), r["U_z_max"],
                      r["iterations"], p["iterations"], _pct(r["C63_star"], r["C63"]),
                      _pct(p["C_star"], p["C"])])
    result.tables.append(Table(
        f"table_{which}", f"Table {which.upper()} reproduced, next to the paper", columns,
        table, settings,
        ["C from Eq. 63: U_x from central differences of the HSHAKE run at its first interior "
         "frame; C* the same with SHAKE*",
         "<Ω_y>: mean bead angular velocity W = M_WF (F + F^c), T = 0, with F^c = −Σ γ_k ∇σ_k "
         "from the HSHAKE multipliers of the first step",
         "Ω_y a/U_x: the spin relative to the chain speed (a = D/2), comparable although the "
         "frictions differ",
         "paper values: OCR reading (benchmarks/validate_mobility.py); Table V prints <Ω_y> "
         "as ~0"]))
    checks = []
    for r in rows:
        checks.append([r["N"], r["C63"], r["C_projection"], r["dev_63_projection"], r["eq62"],
                       r["dev_63_62"], r["U_z_max"], r["U_z_over_U_x"], r["U_z_max_projection"],
                       r["omega_y"], r["omega_y_projection"], r["constraint_force_sum"],
                       r["C63_spread"], r["min_gap_D"], r["iterations_star"]])
    result.tables.append(Table(
        f"table_{which}_checks", f"Table {which.upper()}: Eq. 63 against the exact constrained "
        "motion and Eq. 62",
        ["N", "C Eq.63", "C projection", "|63 − proj|/proj", "Eq.62", "(63 − 62)/62",
         "max|U_z| D/s", "max|U_z|/U_x", "max|U_z| proj D/s", "<Ω_y> (γ)", "<Ω_y> (proj)",
         "|ΣF^c|/(N F_s)", "C spread over 3 frames", "lowest centre − a (D)",
         "SHAKE* iterations"],
        checks, settings,
        ["projection: U = (I − μG(GᵀμG)⁻¹Gᵀ) μF from the dense RPB matrix at the frame of the "
         "central difference; C = N F_s/(3πηD mean U_x)",
         "Eq. 62 assumes a translationally rigid chain (U_z = 0, equal U_x): it equals Eq. 63 "
         "only when the beads do not move normal to the wall"]))
    for r in rows:
        result.check(f"N={r['N']}: |Eq.63 − projection|/projection", r["dev_63_projection"],
                     1e-6, "Eq. 63 from HSHAKE is the exact constrained motion")
        result.check(f"N={r['N']}: C* < C", r["C63_star"] - r["C63"], 0.0,
                     "SHAKE* underestimates the friction", "<=")
        if which == "v":
            result.check(f"N={r['N']}: |Eq.63 − Eq.62|/Eq.62", abs(r["dev_63_62"]), 1e-6,
                         "far from the wall Eq. 63 equals Eq. 62")
        elif kind == "rpy_wall":
            result.check(f"N={r['N']}: max|U_z|/U_x", r["U_z_over_U_x"], 1e-3,
                         "at contact RPB moves the beads normal to the wall", ">=")
        else:
            result.check(f"N={r['N']}: max|U_z|/U_x", r["U_z_over_U_x"], 1e-4,
                         "with lubrication the beads glide at constant height (the paper's "
                         "U_z ≈ 0)")
    result.summary = {
        "mobility": _mobility_name(mobility), "scheme": "rk4", "timestep_s": dt_s,
        "tolerance": tol,
        "rows": {r["N"]: {k: r[k] for k in ("C63", "eq62", "eq58", "C63_star", "omega_y", "U_x",
                                            "U_z_max", "iterations", "dev_63_projection",
                                            "dev_63_62")} for r in rows},
        "max_dev_63_projection": max(r["dev_63_projection"] for r in rows),
        "max_abs_dev_63_62": max(abs(r["dev_63_62"]) for r in rows),
        "max_U_z_over_U_x": max(r["U_z_over_U_x"] for r in rows),
        "diff_pct_vs_paper_C": {r["N"]: _pct(r["C63"], paper[r["N"]]["C"]) for r in rows},
    }
    result.data["rows"] = rows
    _plot_friction(result, rows, paper, which, output, mobility, dt_s, tol)
    result.wall_time_s = time.perf_counter() - start
    return result


def _plot_friction(result, rows, paper, which, output, mobility, dt_s=1e-4, tol=1e-10):
    """Table IV/V against the paper, titled with the mobility that ran; returns the figures."""
    if output is None:
        return []
    plt = _plt()
    n = [r["N"] for r in rows]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    ax1.plot(n, [r["C63"] for r in rows], "o-", label="ours: C, Eq. 63 (HSHAKE)")
    ax1.plot(n, [r["eq62"] for r in rows], "s--", mfc="none", label="ours: Eq. 62")
    ax1.plot(n, [r["eq58"] for r in rows], "^:", label="ours: Eq. 58 (CR)")
    ax1.plot(n, [r["C63_star"] for r in rows], "v-", label="ours: C* (SHAKE*)")
    ax1.plot(n, [paper[k]["C"] for k in n], "ko", mfc="none", ms=9, label="paper: C")
    ax1.plot(n, [paper[k]["eq58"] for k in n], "k^", mfc="none", ms=9, label="paper: Eq. 58")
    ax1.set_xlabel("N (spheres)")
    ax1.set_ylabel("normalised friction C")
    ax1.set_title(f"Table {which.upper()}: {_model_label(mobility)} (ours) vs multipole + "
                  "lubrication (paper)", fontsize=10)
    ax1.legend(fontsize=8)
    ax2.semilogy(n, [max(r["dev_63_projection"], 1e-16) for r in rows], "o-",
                 label="|Eq.63 − projection| / projection")
    ax2.semilogy(n, [max(abs(r["dev_63_62"]), 1e-16) for r in rows], "s-",
                 label="|Eq.63 − Eq.62| / Eq.62")
    ax2.semilogy(n, [r["U_z_over_U_x"] for r in rows], "^-", label="max|U_z| / U_x")
    ax2.axhline(1e-6, color="k", ls="--", lw=0.8, label="1e-6")
    ax2.set_xlabel("N (spheres)")
    ax2.set_title(f"checks ({_model_label(mobility)}, RK4, δt = {dt_s:g} s, χ = {tol:g})",
                  fontsize=10)
    ax2.legend(fontsize=8)
    fig.tight_layout()
    _save(fig, result, output, f"table_{which}.png")
    return [fig]
