"""Compiled groove law (issue 15): the floor, the line resultants under it, the FE
assembly of the full law and the pieces of its Newton correction, by topic:

- :mod:`.groove_section`: the floor (a suffix maximum along x on every track) and the
  line resultants of a section under it;
- :mod:`.groove_assembly`: the FE residual and Jacobian of the full law, with the
  couplings to the points that attain the floors;
- :mod:`.groove_linalg`: the wide band's LU, the Woodbury identity, the Newton step;
- :mod:`.groove_loop`: the damped Newton loop of the groove law in one call.

They compute what the numpy reference computes (:func:`skicarve.model.groove.floor_line_reaction`,
:mod:`skicarve.analyses.groove`), in single passes, so both codes agree to round-off
(``tests/test_groove_kernels.py``). This module gathers their names (the import path
:func:`skicarve.solvers.backend.groove_kernels` returns).

Layout as in :mod:`skicarve.solvers.fem`: node-major dofs ``(h, h', φ, φ')``, band
storage ``abT[j, KL + KU + i - j] = J[i, j]``, :data:`NG` Gauss points per element,
the Gauss points of the mesh flattened element by element (sorted by x).
"""

from .groove_assembly import far_coupling, groove_assemble
from .groove_linalg import (
    D_NEAR,
    WKL,
    WKU,
    groove_step,
    small_inverse,
    wide_lu,
    wide_lu_profile,
    wide_solve,
    wide_solve_many,
    woodbury_apply,
    woodbury_factor,
)
from .groove_loop import FALLBACK as NEWTON_FALLBACK
from .groove_loop import groove_newton
from .groove_section import (
    NO_FLOOR,
    floor_table_rows,
    groove_floor,
    groove_line_reaction,
    groove_section,
    groove_section_runs,
)

__all__ = [
    "D_NEAR",
    "NEWTON_FALLBACK",
    "NO_FLOOR",
    "WKL",
    "WKU",
    "far_coupling",
    "floor_table_rows",
    "groove_assemble",
    "groove_floor",
    "groove_line_reaction",
    "groove_newton",
    "groove_section",
    "groove_section_runs",
    "groove_step",
    "small_inverse",
    "wide_lu",
    "wide_lu_profile",
    "wide_solve",
    "wide_solve_many",
    "woodbury_apply",
    "woodbury_factor",
]
