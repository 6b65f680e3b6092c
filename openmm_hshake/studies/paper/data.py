"""The published numbers of Kutteh (2004), Sec. IV, in one place.

The OCR reading of the paper's text (``shared/seed/*.txt``):

* :data:`PAPER_TABLE_IV`, :data:`PAPER_TABLE_V`: the chain friction Tables IV
  and V (Sec. IV D), parsed from :data:`TABLE_IV_TEXT` / :data:`TABLE_V_TEXT`
  (the digits as printed, which ``benchmarks/validate_mobility.py`` quotes);
* :data:`PAPER_PAIRS`: the sedimenting pairs (Sec. IV A, Table II);
* :data:`PAPER_TILTED_WALL`: one particle near a tilted wall (Sec. IV B,
  Table III).

This module imports nothing of the package: benchmarks and tests read the
values from here.
"""

from __future__ import annotations

__all__ = ["PAPER_TABLE_IV", "PAPER_TABLE_V", "PAPER_PAIRS", "PAPER_TILTED_WALL",
           "TABLE_COLUMNS", "TABLE_IV_TEXT", "TABLE_V_TEXT"]


def _paper_rows(text, keys):
    rows = {}
    for line in text.strip().splitlines():
        v = line.split()
        rows[int(v[0])] = {k: (None if x == "~0" else float(x)) for k, x in zip(keys, v[1:],
                                                                              strict=True)}
    return rows


#: Column keys of :data:`PAPER_TABLE_IV` and :data:`PAPER_TABLE_V` (after N).
TABLE_COLUMNS = ("C", "eq62", "eq58", "C_star", "omega_y", "U_x", "iterations")

#: Table IV as read, one row per line: N, C (Eq. 63), Eq. 62, Eq. 58, C*, ⟨Ω_y⟩ (rad/s),
#: U_x (D/s), I.  The digits are those printed (``benchmarks/validate_mobility.py``
#: quotes them as read).
TABLE_IV_TEXT = """
5   33.616    33.616    35.549   33.515    0.0361  0.0810  11
10  65.964    65.964    69.972   65.8078   0.0374  0.0825  32
15  98.295    98.295    104.381  98.119    0.0378  0.0831  56
20  130.6209  130.6209  138.786  130.435   0.0380  0.0834  81.5
25  162.944   162.944   173.189  162.753   0.0382  0.0835  107.75
30  195.266   195.266   207.591  195.0707  0.0383  0.0836  128.75
"""
#: Table V as read, same columns; ⟨Ω_y⟩ is printed as "~0".
TABLE_V_TEXT = """
5   2.0840  2.0840  2.0840  2.0494  ~0  1.3062  15
10  3.116   3.116   3.116   3.0270  ~0  1.747   25
15  4.0348  4.0348  4.0348  3.9064  ~0  2.0240  22
20  4.890   4.890   4.890   4.733   ~0  2.227   31
25  5.7025  5.7025  5.7025  5.524   ~0  2.387   41
30  6.484   6.484   6.484   6.288   ~0  2.519   55
"""

#: Table IV, H = (0.5 + 1e-6) D: N -> {C (Eq. 63), Eq. 62, Eq. 58, C*, ⟨Ω_y⟩ (rad/s),
#: U_x (D/s), I}, keyed by :data:`TABLE_COLUMNS`.
PAPER_TABLE_IV = _paper_rows(TABLE_IV_TEXT, TABLE_COLUMNS)
#: Table V, H = 10 L, the same keys (⟨Ω_y⟩, printed as "~0", is None).
PAPER_TABLE_V = _paper_rows(TABLE_V_TEXT, TABLE_COLUMNS)

#: Sec. IV A and Table II.  Table II's header reads "[R/a](t0) = 3 3.5 4 4.5 5 6.6" over
#: five values per row, so only the first column (R/a = 3) is unambiguous.
PAPER_PAIRS = {
    "rsd": {"R_c": 4.93, "W_u": 182.7, "T_u": 211.5,
            "iterations_table_ii": (1.044, 1.015, 1.005, 1.001, 1.0)},
    "rsq": {"R_c": 6.15, "W_u": None, "T_u": None,
            "iterations_table_ii": (30.32, 29.25, 28.39, 25.35, 20.86)},
}

#: Sec. IV B, Figs. 5-8 and Table III.  The text gives no values of J1 and J2; the
#: figure captions say which runs touch the wall (RSD 7°, RSQ 4°), so J2 lies between the
#: last two tilts.  Table III: HSHAKE iterations per step at δt = 0.01 s, Euler.
PAPER_TILTED_WALL = {
    "rsd": {"Z0": 10.36, "Q0": 135.0, "tilts": (2.5, 2.9, 3.0, 3.2, 4.0, 5.0, 6.0, 7.0),
            "extra_tilts": (), "hits": (7.0,), "J2_bracket": (6.0, 7.0),
            "iterations_table_iii": {2.5: 1.028, 2.9: 1.074, 3.0: 1.11, 3.2: 1.31, 4.0: 1.96,
                                     5.0: 1.98, 6.0: 1.99}},
    "rsq": {"Z0": 10.32, "Q0": 60.0, "tilts": (1.0, 2.0, 2.4, 2.5, 2.6, 3.0, 3.2, 4.0),
            "extra_tilts": (5.0, 6.0), "hits": (4.0,), "J2_bracket": (3.2, 4.0),
            "iterations_table_iii": {1.0: 13.71, 2.0: 15.7, 2.4: 15.1, 2.5: 14.84, 2.6: 17.19,
                                     3.0: 12.57, 3.2: 12.94}},
}
