"""Regenerate the results of Kutteh (2004), Sec. IV, next to the paper's numbers.

Each reproduction is a function that runs the simulations, returns a
:class:`Reproduction` result (tables, key figures, checks) and, given an
output folder, writes one CSV per table, PNG figures and ``summary.json``.
:data:`REPRODUCTIONS` maps the names of ``openmm-hshake reproduce NAME`` to
them:

``table-iv``, ``table-v``
    Friction of a straight chain parallel to a wall (Sec. IV D): C from a
    short HSHAKE run (Eq. 63), Eq. 62, Eq. 58, C* (SHAKE*), the spin ⟨Ω_y⟩,
    U_x, max |U_z| and HSHAKE iterations, checked against the exact
    constrained motion (the mobility-metric projection of the dense
    mobility).
``pair-rsd``, ``pair-rsq``
    Two rigid particles sedimenting side by side (Sec. IV A, Figs. 2-4,
    Table II): trajectories, periods, the critical separation R_c by
    bisection, the bounded case above a wall and the paper's own setting.
``tilted-wall-rsd``, ``tilted-wall-rsq``
    One rigid particle sedimenting along a wall inclined by J to gravity
    (Sec. IV B, Figs. 5-8, Table III): a J sweep classified into the three
    regimes, with the critical angles bracketed.
``chain32``
    HSHAKE against SHAKE* for a 32-sphere chain (Sec. IV C, Figs. 9-10).

Modules: :mod:`.data` (every published number of the paper used here),
:mod:`.common` (result containers, models, step and plotting helpers),
:mod:`.friction` (:func:`friction_table`), :mod:`.pairs`
(:func:`sedimenting_pair_study`), :mod:`.tilted_wall` (:func:`tilted_wall`) and
:mod:`.chain` (:func:`chain32_study`).  The studies are named ``*_study`` where
a scene of :mod:`openmm_hshake.studies.scenes` has the same name.

``quick=True`` runs a shorter version of the same claims (each well under a
minute).  Every table carries its settings: mobility, scheme, time step,
solver and tolerance.

Conventions
-----------
Lengths are reported in units of the paper (D = 1 µm bead diameter, or the
major semi-axis a of the particle), times in seconds, angles in degrees.
Internally positions are nm and times ps (OpenMM MD units), and forces
come from each scene's OpenMM System on the ``Reference`` platform
(:func:`openmm_hshake.studies.accuracy.openmm_force_function`).

The paper's values are the OCR reading of its text (``shared/seed``), kept
once in :mod:`.data` (``benchmarks/`` and ``tests/`` import them from there).

References
----------
R. Kutteh, "Methods for Stokesian dynamics simulations of nonspherical
particles and chains", Phys. Rev. E 69, 011406 (2004).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from .chain import CHAIN32_SEED, chain32_study
from ... import _legacy
from .common import MOBILITIES, Reproduction, Table, linear_fit
from .data import PAPER_PAIRS, PAPER_TABLE_IV, PAPER_TABLE_V, PAPER_TILTED_WALL
from .friction import friction_row, friction_table
from .pairs import classify_pair, critical_separation, pair_trajectory, sedimenting_pair_study
from .tilted_wall import drift_angle, tilted_wall, tilted_wall_run

__all__ = ["Table", "Reproduction", "REPRODUCTIONS", "reproduce", "friction_table",
           "sedimenting_pair_study", "tilted_wall", "chain32_study", "PAPER_TABLE_IV",
           "PAPER_TABLE_V", "PAPER_PAIRS", "PAPER_TILTED_WALL", "friction_row", "pair_trajectory",
           "classify_pair", "critical_separation", "tilted_wall_run", "drift_angle",
           "linear_fit", "MOBILITIES", "CHAIN32_SEED"]

# release 0.1.0's names of the studies (the scenes keep these names)
sedimenting_pair = _legacy.renamed("openmm_hshake.reproduce.sedimenting_pair",
                                   sedimenting_pair_study)
chain32 = _legacy.renamed("openmm_hshake.reproduce.chain32", chain32_study)


# ==========================================================================
# registry
# ==========================================================================
@dataclass(frozen=True)
class _Entry:
    function: object
    kwargs: dict
    description: str


#: name -> what ``openmm-hshake reproduce NAME`` runs.
REPRODUCTIONS = {
    "table-iv": _Entry(friction_table, {"which": "iv"},
                       "Table IV: chain friction at H = (0.5 + 1e-6) D (Sec. IV D)"),
    "table-v": _Entry(friction_table, {"which": "v"},
                      "Table V: chain friction at H = 10 L (Sec. IV D)"),
    "pair-rsd": _Entry(sedimenting_pair_study, {"particle": "rsd"},
                       "Sec. IV A, Figs. 2 and 4, Table II: a sedimenting pair of RSD"),
    "pair-rsq": _Entry(sedimenting_pair_study, {"particle": "rsq"},
                       "Sec. IV A, Fig. 3, Table II: a sedimenting pair of RSQ"),
    "tilted-wall-rsd": _Entry(tilted_wall, {"particle": "rsd"},
                              "Sec. IV B, Figs. 5-6, Table III: an RSD near a tilted wall"),
    "tilted-wall-rsq": _Entry(tilted_wall, {"particle": "rsq"},
                              "Sec. IV B, Figs. 7-8, Table III: an RSQ near a tilted wall"),
    "chain32": _Entry(chain32_study, {}, "Sec. IV C, Figs. 9-10: HSHAKE vs SHAKE* for a 32-sphere chain"),
}


def reproduce(name, output=None, quick=False, progress=None, mobility=None):
    """Run the reproduction ``name`` of :data:`REPRODUCTIONS`.

    Parameters
    ----------
    name : str
    output : str or path, optional
        Folder for the CSVs, PNGs and ``summary.json`` (created).  ``None``
        writes nothing.
    quick : bool
        The short version of the same claims.
    progress : callable, optional
        Called with one line of text per stage.
    mobility : str, optional
        A key of :data:`MOBILITIES` for the reproductions that take one
        (``table-iv``, ``table-v``, ``tilted-wall-rsd``, ``tilted-wall-rsq``);
        default theirs.

    Returns
    -------
    Reproduction
    """
    try:
        entry = REPRODUCTIONS[name]
    except KeyError:
        raise ValueError(f"unknown reproduction {name!r}; choose one of "
                         f"{sorted(REPRODUCTIONS)}") from None
    start = time.perf_counter()
    kwargs = dict(entry.kwargs)
    if mobility is not None:
        if entry.function not in (friction_table, tilted_wall):
            raise ValueError(f"reproduction {name!r} has no mobility choice")
        kwargs["mobility"] = mobility
    result = entry.function(quick=quick, output=output, progress=progress, **kwargs)
    result.wall_time_s = time.perf_counter() - start
    if output is not None:
        result.write(output)
    return result
