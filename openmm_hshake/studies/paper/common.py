"""Shared machinery of the reproductions of Kutteh (2004), Sec. IV.

Result containers (:class:`Table`, :class:`Reproduction`), the formatting of
their values, plotting helpers, the models (scene + mobility + constraints)
and the step/settings helpers, the RSD/RSQ templates, the unwrapped axis
angle and the exact constrained motion from the dense mobility.

Conventions: lengths in units of the paper (D = 1 µm bead diameter, or the
major semi-axis a of the particle), times in seconds, angles in degrees;
internally positions are nm and times ps (OpenMM MD units).
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import openmm.unit as u

from ... import builders, dynamics
from .. import accuracy, scenes
from ...hydro import RPY, LubricatedRPY, LubricatedRPYWall, RPYWall

__all__ = ["Table", "Reproduction", "MOBILITIES", "linear_fit", "PS_PER_S", "D_NM", "FS_N",
           "ETA_SI"]

#: ps per s (the MD time unit is the picosecond).
PS_PER_S = 1e12
#: Bead diameter D in nm.
D_NM = scenes.DIAMETER.value_in_unit(u.nanometer)
#: F_s per sphere in N, η in Pa·s (Sec. IV).
FS_N = scenes.SEDIMENTATION_FORCE.value_in_unit(u.newton)
ETA_SI = scenes.VISCOSITY.value_in_unit(u.pascal * u.second)


# ==========================================================================
# result containers
# ==========================================================================
@dataclass
class Table:
    """A table of one reproduction.

    Attributes
    ----------
    name : str
        File stem of its CSV.
    title : str
    columns : list of str
    rows : list of list
    settings : dict
        Mobility, scheme, time step, solver, tolerance... printed with it.
    notes : list of str
    """

    name: str
    title: str
    columns: list
    rows: list
    settings: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)

    def settings_line(self):
        return "; ".join(f"{k}: {v}" for k, v in self.settings.items())

    def to_csv(self, path):
        path = Path(path)
        with open(path, "w", newline="") as fh:
            fh.write(f"# {self.title}\n")
            if self.settings:
                fh.write(f"# {self.settings_line()}\n")
            for note in self.notes:
                fh.write(f"# {note}\n")
            writer = csv.writer(fh)
            writer.writerow(self.columns)
            for row in self.rows:
                writer.writerow([_csv_value(v) for v in row])
        return path

    def format(self):
        """Markdown text of the table."""
        lines = [f"### {self.title}", ""]
        if self.settings:
            lines += [f"*{self.settings_line()}*", ""]
        def cell(text):
            return str(text).replace("|", "\\|")

        lines.append("| " + " | ".join(cell(c) for c in self.columns) + " |")
        lines.append("|" + "---|" * len(self.columns))
        for row in self.rows:
            lines.append("| " + " | ".join(cell(_fmt(v)) for v in row) + " |")
        for note in self.notes:
            lines.append(f"\n- {note}")
        return "\n".join(lines) + "\n"

    def as_dict(self):
        return {"title": self.title, "settings": self.settings, "columns": self.columns,
                "rows": [[_json_value(v) for v in r] for r in self.rows], "notes": self.notes}


@dataclass
class Reproduction:
    """What one reproduction returns.

    Attributes
    ----------
    name : str
    title : str
    quick : bool
    summary : dict
        The key figures (``--json`` prints them).
    tables : list of Table
    checks : dict
        name -> {"value", "limit", "passed", "what"}: the claims verified.
    data : dict
        Arrays behind the figures (trajectories, ...), not written to JSON.
    figures : list of str
        PNG files written.
    wall_time_s : float
    """

    name: str
    title: str
    quick: bool
    summary: dict = field(default_factory=dict)
    tables: list = field(default_factory=list)
    checks: dict = field(default_factory=dict)
    data: dict = field(default_factory=dict)
    figures: list = field(default_factory=list)
    wall_time_s: float = 0.0

    def check(self, name, value, limit, what, kind="<="):
        """Record a claim: ``value <= limit`` (or ``>=``, ``==``)."""
        if kind == "<=":
            passed = bool(value <= limit)
        elif kind == ">=":
            passed = bool(value >= limit)
        else:
            passed = bool(value == limit)
        self.checks[name] = {"value": _json_value(value), "limit": _json_value(limit),
                             "kind": kind, "passed": passed, "what": what}
        return passed

    @property
    def passed(self):
        return all(c["passed"] for c in self.checks.values())

    def as_dict(self):
        return {"name": self.name, "title": self.title, "quick": self.quick,
                "wall_time_s": self.wall_time_s, "passed": self.passed,
                "summary": _json_value(self.summary), "checks": self.checks,
                "tables": {t.name: t.as_dict() for t in self.tables},
                "figures": self.figures}

    def format(self):
        out = [f"## {self.title}{' (quick)' if self.quick else ''}", ""]
        for t in self.tables:
            out.append(t.format())
        out.append("### checks\n")
        for name, c in self.checks.items():
            mark = "PASS" if c["passed"] else "FAIL"
            out.append(f"- {mark} {name}: {_fmt(c['value'])} {c['kind']} {_fmt(c['limit'])}"
                       f" ({c['what']})")
        out.append(f"\nwall time {self.wall_time_s:.1f} s")
        return "\n".join(out) + "\n"

    def write(self, output):
        """Write CSVs and summary.json into ``output`` (figures are written by the run)."""
        out = Path(output)
        out.mkdir(parents=True, exist_ok=True)
        files = [str(t.to_csv(out / f"{t.name}.csv")) for t in self.tables]
        summary = self.as_dict()
        summary["files"] = sorted(files + self.figures + [str(out / "summary.json")])
        (out / "summary.json").write_text(json.dumps(summary, indent=1, default=_json_value))
        return summary["files"]


def _fmt(v):
    if v is None:
        return "–"
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        v = float(v)
        if not math.isfinite(v):
            return str(v)
        if v == 0.0:
            return "0"
        if abs(v) >= 1e5 or abs(v) < 1e-3:
            return f"{v:.4e}"
        return f"{v:.6g}"
    return str(v)


def _csv_value(v):
    if v is None:
        return ""
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    return v


def _json_value(v):
    if isinstance(v, dict):
        return {str(k): _json_value(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_json_value(x) for x in v]
    if isinstance(v, np.ndarray):
        return [_json_value(x) for x in v.tolist()]
    if isinstance(v, (np.bool_,)):
        return bool(v)
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, (float, np.floating)):
        v = float(v)
        return v if math.isfinite(v) else str(v)
    return v


def _pct(ours, paper):
    if ours is None or paper is None or paper == 0:
        return None
    return 100.0 * (ours - paper) / paper


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, result, output, name):
    if output is None:
        _plt().close(fig)
        return None
    path = Path(output) / name
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    _plt().close(fig)
    result.figures.append(str(path))
    return path


def _say(progress, text):
    if progress is not None:
        progress(text)


# ==========================================================================
# shared machinery
# ==========================================================================
@dataclass
class _Model:
    """A scene ready to integrate: positions (nm), forces, mobility, constraints."""

    x0: np.ndarray
    force_fn: object
    mobility: object
    constraints: object

    @classmethod
    def from_scene(cls, scene, mobility):
        return cls(np.array(scene.positions.value_in_unit(u.nanometer), dtype=np.float64),
                   accuracy.openmm_force_function(scene.system), mobility, scene.constraints)


#: Mobility kinds of the reproductions.
MOBILITIES = {"rpy": RPY, "rpy_wall": RPYWall, "lubricated_rpy": LubricatedRPY,
              "lubricated_rpy_wall": LubricatedRPYWall}


def _mobility(kind):
    try:
        cls = MOBILITIES[kind]
    except KeyError:
        raise ValueError(f"unknown mobility {kind!r}; choose one of {sorted(MOBILITIES)}") \
            from None
    return cls(0.5 * scenes.DIAMETER, scenes.VISCOSITY)


def _model_label(mobility):
    """Short name of the mobility model that ran, for figure titles.

    The class name of the model (``"RPY"``, ``"RPYWall"``, ``"LubricatedRPYWall"``,
    ...); a key of :data:`MOBILITIES` (``"lubricated_rpy_wall"``) gives its
    class's name.
    """
    if isinstance(mobility, str):
        cls = MOBILITIES.get(mobility)
        return mobility if cls is None else cls.__name__
    return type(mobility).__name__


def _mobility_name(mobility):
    if isinstance(mobility, LubricatedRPYWall):
        return (f"LubricatedRPYWall (Rotne–Prager–Blake{' + stresslets' * mobility.stresslets}"
                f" + exact sphere–wall and pair hydrodynamics below s' = "
                f"{mobility.pair_cutoff:g}, wall z = 0)")
    if isinstance(mobility, LubricatedRPY):
        return (f"LubricatedRPY (RPY{' + stresslets' * mobility.stresslets} + exact pair "
                f"hydrodynamics below s' = {mobility.pair_cutoff:g})")
    if isinstance(mobility, RPYWall):
        return "RPYWall (Rotne–Prager–Blake, wall z = 0)"
    return type(mobility).__name__


def _settings(mobility, scheme, dt_s, solver="hshake", tolerance=1e-6, **extra):
    out = {"mobility": _mobility_name(mobility), "scheme": scheme, "δt": f"{dt_s:g} s",
           "solver": solver, "tolerance χ": f"{tolerance:g}"}
    out.update(extra)
    return out


def _step(model, x, dt_s, scheme, solver="hshake", tolerance=1e-6, max_iterations=1000):
    return dynamics.step(x, model.force_fn, model.mobility, model.constraints, dt_s * PS_PER_S,
                         scheme=scheme, solver=solver, tolerance=tolerance,
                         max_iterations=max_iterations)


def linear_fit(t, y):
    """Least-squares straight line y = slope t + intercept; returns (slope, intercept, R²)."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    slope, intercept = np.polyfit(t, y, 1)
    resid = y - (slope * t + intercept)
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(np.sum(resid**2)) / ss_tot if ss_tot > 0 else 1.0
    return float(slope), float(intercept), r2


def _crossing_time(t, y, level):
    """First time at which y(t) reaches ``level`` (linear interpolation), or None."""
    y = np.asarray(y, dtype=float)
    above = y >= level
    if not above.any():
        return None
    k = int(np.argmax(above))
    if k == 0:
        return float(t[0])
    f = (level - y[k - 1]) / (y[k] - y[k - 1])
    return float(t[k - 1] + f * (t[k] - t[k - 1]))


def _interp(t, y, at):
    return float(np.interp(at, t, y))


def _template(particle):
    particle = particle.lower()
    if particle == "rsd":
        return builders.rigid_dimer(scenes.DIAMETER)
    if particle == "rsq":
        return builders.rigid_quadrimer(scenes.DIAMETER)
    raise ValueError(f"particle must be 'rsd' or 'rsq', got {particle!r}")


class _Angle:
    """Unwrapped axis angle Q (degrees) of one particle, from +z, positive towards +x."""

    def __init__(self, idx, axis_beads):
        self.tail, self.head = idx[axis_beads[0]], idx[axis_beads[1]]
        self.last = None

    def __call__(self, x):
        ax = x[self.head] - x[self.tail]
        q = math.degrees(math.atan2(ax[0], ax[2]))
        if self.last is not None:
            q = self.last + ((q - self.last + 180.0) % 360.0 - 180.0)
        self.last = q
        return q


def _projection(mobility, x, forces, constraints):
    """Exact constrained motion from the dense mobility, independent of the solvers.

    U = (I − μG(GᵀμG)⁻¹Gᵀ) μF with G = ∇σᵀ (3n × l); returns U (n, 3) and the
    constraint forces F^c = −Gλ, λ = (GᵀμG)⁻¹GᵀμF, so that U = μ(F + F^c).
    """
    mu = mobility.matrix(x)
    g = constraints.jacobian(x).T
    f = np.asarray(forces, dtype=float).ravel()
    mug = mu @ g
    lam = np.linalg.solve(g.T @ mug, g.T @ (mu @ f))
    fc = -(g @ lam)
    return (mu @ (f + fc)).reshape(-1, 3), fc.reshape(-1, 3)
