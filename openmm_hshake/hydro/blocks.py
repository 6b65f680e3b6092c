"""The numpy block math of the far-field mobilities: RPY, Rotne–Prager–Blake, free draining.

Written for readability, vectorised over pairs.  The reference platform
assembles its matrices from these blocks, the lubricated models their far
field, the two-sphere and stresslet modules their pair terms; every other
platform is tested against them.  Formulas: Rotne & Prager (1969), Yamakawa (1970),
overlap forms of Wajnryb et al., JFM 731 R3 (2013); wall corrections of
Swan & Brady, Phys. Fluids 19, 113306 (2007), App. C, in the right-handed
convention, with the wall-overlap damping of Usabiaga et al. (2017).
"""

from __future__ import annotations

import numpy as np

_Z = np.array([0.0, 0.0, 1.0])


def cross_matrix(v):
    """[v]× for an array of vectors, shape (m, 3) -> (m, 3, 3)."""
    m = np.zeros(v.shape[:-1] + (3, 3))
    m[..., 0, 1] = -v[..., 2]
    m[..., 0, 2] = v[..., 1]
    m[..., 1, 0] = v[..., 2]
    m[..., 1, 2] = -v[..., 0]
    m[..., 2, 0] = -v[..., 1]
    m[..., 2, 1] = v[..., 0]
    return m


def _outer(u, v):
    return u[..., :, None] * v[..., None, :]


def free_rpy_blocks(rij, a, eta):
    """Free-space RPY blocks for separation vectors ``rij`` (m, 3).

    Returns UF, WF, WT, each (m, 3, 3); UT_ij = WF_ji^T is built by the caller.
    Rows with rij = 0 give the self blocks.
    """
    r = np.linalg.norm(rij, axis=-1)
    far = r >= 2.0 * a
    self_ = r == 0.0
    safe_r = np.where(self_, 1.0, r)
    e = rij / safe_r[:, None]
    ee = _outer(e, e)
    eye = np.eye(3)

    # translation-translation, prefactor 1/(6πηa)
    s = r / a
    ss = np.where(far, s, 1.0)  # far-field branches only: no overflow for r << a
    f_tt = np.where(far, 0.75 / ss + 0.5 / ss**3, 1.0 - 9.0 * s / 32.0)
    g_tt = np.where(far, 0.75 / ss - 1.5 / ss**3, 3.0 * s / 32.0)
    uf = (f_tt[:, None, None] * eye + g_tt[:, None, None] * ee) / (6.0 * np.pi * eta * a)

    # rotation-rotation, prefactor 1/(8πηa³)
    f_rr = np.where(far, -0.5 / ss**3, 1.0 - 27.0 * s / 32.0 + 5.0 * s**3 / 64.0)
    g_rr = np.where(far, 1.5 / ss**3, 9.0 * s / 32.0 - 3.0 * s**3 / 64.0)
    wt = (f_rr[:, None, None] * eye + g_rr[:, None, None] * ee) / (8.0 * np.pi * eta * a**3)

    # rotation-translation: W_i = F_j × r_ij · c(r) = -c(r) [r_ij]× F_j
    c = np.where(
        far,
        1.0 / (8.0 * np.pi * eta * np.where(far, r, 1.0)**3),
        (1.0 - 3.0 * s / 8.0) / (16.0 * np.pi * eta * a**3),
    )
    wf = -c[:, None, None] * cross_matrix(rij)
    return uf, wf, wt


def wall_blocks(xi, xj, a, eta):
    """Swan–Brady wall corrections ΔM for target positions xi, sources xj.

    Heights are measured from the wall at z = 0 and must be ≥ a (the caller
    shifts them).  Returns ΔUF, ΔWF, ΔWT, each (m, 3, 3).  The pair formulas
    reduce to the self terms when xi == xj.
    """
    R = (xi - xj) / a
    R[:, 2] += 2.0 * xj[:, 2] / a  # image vector r_i - r_j + 2 z_j ẑ, units of a
    Rn = np.linalg.norm(R, axis=-1)
    e = R / Rn[:, None]
    ez = e[:, 2]
    hhat = (xj[:, 2] / a) / R[:, 2]
    z = np.broadcast_to(_Z, e.shape)
    eye = np.eye(3)
    ez2 = ez * ez
    R1, R3, R5 = 1.0 / Rn, 1.0 / Rn**3, 1.0 / Rn**5

    # Swan & Brady (2007) Eq. C2, prefactor 1/(6πηa)
    A = -0.25 * (3.0 * (1.0 + 2.0 * hhat * (1.0 - hhat) * ez2) * R1
                 + 2.0 * (1.0 - 3.0 * ez2) * R3 - 2.0 * (1.0 - 5.0 * ez2) * R5)
    B = -0.25 * (3.0 * (1.0 - 6.0 * hhat * (1.0 - hhat) * ez2) * R1
                 - 6.0 * (1.0 - 5.0 * ez2) * R3 + 10.0 * (1.0 - 7.0 * ez2) * R5)
    C = 0.5 * ez * (3.0 * hhat * (1.0 - 6.0 * (1.0 - hhat) * ez2) * R1
                    - 6.0 * (1.0 - 5.0 * ez2) * R3 + 10.0 * (2.0 - 7.0 * ez2) * R5)
    D = 0.5 * ez * (3.0 * hhat * R1 - 10.0 * R5)
    E = -(3.0 * hhat**2 * ez2 * R1 + 3.0 * ez2 * R3 + (2.0 - 15.0 * ez2) * R5)
    duf = (A[:, None, None] * eye + B[:, None, None] * _outer(e, e)
           + C[:, None, None] * _outer(e, z) + D[:, None, None] * _outer(z, e)
           + E[:, None, None] * _outer(z, z)) / (6.0 * np.pi * eta * a)

    # Eq. C3, right-handed, prefactor 1/(8πηa²)
    R2, R4 = R1 * R1, R3 * R1
    exz = np.cross(e, z)
    f1 = R2
    f2 = 2.0 * (6.0 * hhat * ez2 * R2 + (1.0 - 10.0 * ez2) * R4)
    f3 = -2.0 * ez * (3.0 * hhat * R2 - 5.0 * R4)
    f4 = -2.0 * ez * (hhat * R2 - R4)
    dwf = (f1[:, None, None] * cross_matrix(e) + f2[:, None, None] * _outer(exz, z)
           + f3[:, None, None] * _outer(exz, e)
           + f4[:, None, None] * cross_matrix(z)) / (8.0 * np.pi * eta * a**2)

    # Eq. C4, prefactor 1/(8πηa³)
    g1 = (1.0 - 6.0 * ez2) * 0.5 * R3
    g2 = -1.5 * R3
    g3 = 3.0 * ez * R3
    g4 = 3.0 * R3
    dwt = (g1[:, None, None] * eye + g2[:, None, None] * _outer(e, e)
           + g3[:, None, None] * _outer(z, e)
           + g4[:, None, None] * _outer(exz, exz)) / (8.0 * np.pi * eta * a**3)
    return duf, dwf, dwt


def wall_damping(x, a):
    """Shifted positions z_eff = max(z, a) and damping factors b = clip(z/a, 0, 1)."""
    shifted = x.copy()
    shifted[:, 2] = np.maximum(x[:, 2], a)
    b = np.clip(x[:, 2] / a, 0.0, 1.0)
    return shifted, b


def grand_blocks(x, i, j, a, eta, model):
    """UF, WF, WT blocks (m, 3, 3) of the grand mobility for pairs (i, j)."""
    i = np.asarray(i, dtype=np.int64)
    j = np.asarray(j, dtype=np.int64)
    if model == "free_draining":
        same = (i == j).astype(float)[:, None, None]
        eye = np.eye(3)
        uf = same * eye / (6.0 * np.pi * eta * a)
        wt = same * eye / (8.0 * np.pi * eta * a**3)
        return uf, np.zeros_like(uf), wt
    b = np.ones(len(x))
    if model == "rpy_wall":
        x, b = wall_damping(x, a)
    uf, wf, wt = free_rpy_blocks(x[i] - x[j], a, eta)
    if model == "rpy_wall":
        duf, dwf, dwt = wall_blocks(x[i], x[j], a, eta)
        scale = (b[i] * b[j])[:, None, None]
        uf, wf, wt = scale * (uf + duf), scale * (wf + dwf), scale * (wt + dwt)
    return uf, wf, wt
