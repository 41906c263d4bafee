"""A solved equilibrium before its post-processing (:class:`Solved`), the a-posteriori
checks of its status (the global balance), and the extrapolated warm start of a
continuation (:func:`extrapolated_state`).

Split out of :mod:`skicarve.analyses.equilibrium` (issue 13), which re-exports the names.
"""

from __future__ import annotations

import functools
import logging
from dataclasses import dataclass

import numpy as np

from .._errors import check_int
from ..model.constants import GRAVITY
from ..model.snow import SnowLaw
from ..solvers.backend import Backend, kernels
from ..solvers.discretisation import Discretisation
from .edge import trial_edge
from .groove import PostGrooveSnow
from .groove_balance import reintegration_note
from .postprocess import EdgeGeometry, edge_geometry, postprocess
from .result import (
    CONVERGED,
    MAX_PENETRATION,
    UNBALANCED,
    Equilibrium,
    Method,
    _State,
)

logger = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class Solved:
    """A solved equilibrium before post-processing (:func:`solve_equilibrium`).

    The carved-turn iteration needs only the turn radius of each trial; computing
    the full :class:`Equilibrium` (pressure field, Q, M, N, yield check) for the
    final one only saves most of its time. ``full()`` gives the Equilibrium.
    ``status`` is that of :data:`~skicarve.analyses.result.EQUILIBRIUM_STATUS`.
    """

    disc: Discretisation
    snow: SnowLaw
    u: np.ndarray
    Mx: float
    Fz: float
    My: float
    status: int
    message: str
    iterations: int
    damping: list
    method: Method
    given_Mx: bool
    #: whether the solver's rule split elements at contact kinks (then the post-processing
    #: integrates contact-aware too; without, its half elements are accurate enough)
    split: bool = True
    backend: Backend = "auto"
    ski_name: str = ""

    def __post_init__(self) -> None:
        if isinstance(self.status, bool):  # a converged flag passed where the status goes
            raise TypeError("Solved.status: expected a status code (int), got a bool")

    @property
    def converged(self) -> bool:
        return self.status == CONVERGED

    @property
    def state(self) -> _State:
        return _State(self.disc.mesh.nodes, np.asarray(self.u).copy(), float(self.Mx))

    @functools.cached_property
    def _edge(self) -> EdgeGeometry:
        return edge_geometry(self.disc, self.u, backend=self.backend)

    @functools.cached_property
    def _trial(self) -> tuple[float | None, float]:
        """``(turn_radius, depth)``: by the compiled kernel in one pass where it runs (a
        turn's trials read only these), else from the edge geometry."""
        kern = kernels(self.backend)
        if kern is None or "_edge" in self.__dict__:
            return self._edge.turn_radius, self._edge.depth
        return trial_edge(self.disc, self.u, kern)

    @property
    def turn_radius(self) -> float | None:
        """Radius [m] of the least-squares circle of the loaded edge (as Equilibrium's, to
        round-off)."""
        return self._trial[0]

    @property
    def depth(self) -> float:
        """Deepest point of the ski below the snow surface [m] (at all post points)."""
        return self._trial[1]

    @property
    def inside_model(self) -> bool:
        """False when the loaded edge sinks deeper than MAX_PENETRATION (on the x grid)."""
        return self.depth <= MAX_PENETRATION

    def full(self, n_width: int = 41) -> Equilibrium:
        """The :class:`Equilibrium` (with the a-posteriori checks), its fields computed on
        first access (:func:`~skicarve.analyses.postprocess.postprocess`); a solver that
        did not converge is warned about at once, a failed check when it is first read."""
        n_width = check_int("n_width", n_width, 3, 10_001)
        out = postprocess(
            self.disc,
            self.snow,
            self.u,
            self.Mx,
            Fz=self.Fz,
            My=self.My,
            status=self.status,
            message=self.message,
            iterations=self.iterations,
            damping=self.damping,
            method=self.method,
            n_width=n_width,
            split=self.split,
            backend=self.backend,
            ski_name=self.ski_name,
            check=self._checked,
            edge=self.__dict__.get("_edge"),
        )
        if self.status != CONVERGED:
            out.status  # noqa: B018 (the warning now)
        return out

    def _checked(self, out: Equilibrium) -> tuple[int, str]:
        """The status and message after the a-posteriori checks: the global balance (of
        every method), and the hint on a too large given Mx."""
        status, message = out.status, out.message
        load = self.Fz + self.disc.arrays.mass * GRAVITY
        off = abs(out.force_residual) / load
        if status == CONVERGED and off > BALANCE_TOL:
            # converged means balanced (issue 12): the a posteriori check of every method
            # (the shooting solutions on the FE grid; the FE quadrature, contact-aware, which
            # the groove law's near-discontinuous unloading branch can still defeat)
            groove = isinstance(self.snow, PostGrooveSnow)
            status = UNBALANCED
            what = "groove law" if groove else self.method
            if self.method != "fem":
                why = "lost accuracy"
            elif groove:
                why = GROOVE_QUADRATURE_ADVICE
            else:
                why = "the mesh does not resolve the contact; try more elements"
            message = (
                f"{what}: the solution fails the global force balance by "
                f"{out.force_residual:.3g} N ({off:.1%} of the load): {why}"
            )
        note = reintegration_note(out.reintegrated_force_residual, self.Fz, self.disc.arrays.mass)
        if status == CONVERGED and note is not None:  # converged, but say how well (lead's decision)
            message = f"{message}; {note}"
            logger.warning("%s", note)
        if (
            status != CONVERGED
            and self.given_Mx
            and self.method == "fem"
            and self.iterations > 0
            and off <= BALANCE_TOL
        ):
            message += (
                f" (Mx = {self.Mx:g} N m may be more than the snow can resist "
                f"under Fz = {self.Fz:g} N: the ski turns onto its edge)"
            )
        return status, message


#: Why a converged FE solution of the groove law misses the global balance, and what
#: helps (issue 15, user trial D3). The law has no contact-aware Gauss rule: where a
#: corner of the ski's piecewise-linear profile is in contact (the ends of the running
#: length, where the camber has its minima) the pressure has a peak a fraction of a
#: millimetre wide (p = k e ahead of the corner, the stiff unloading branch behind it),
#: which the element's Gauss points miss. Measured on ski A, Fz = 0, schuss, by a 64-point
#: rule of the solver's own law and state (tests/test_groove_schuss.py): 0.2-0.3 N of the
#: 29 N load, 80-100 % of it in the elements holding those two stations; the check passes
#: from 1600 elements on medium and 3200 on hard; k_u = 3.3 k instead of 10 k misses more.
#: A stiff unloading law has the same trouble where the afterbody leaves its groove (the
#: window of width g k / k_u is narrow): ski A, k = 1e8, 1200 N, 45 deg, 200 elements fails
#: at k_u = 1000 k and passes at 100 k and at 1600 elements (user trial 11, D2).
GROOVE_QUADRATURE_ADVICE = (
    "lost accuracy (the FE Gauss rule does not resolve the groove law's narrow pressure peaks: "
    "at corners of the ski's profile in contact, which matter under a light load, and where a "
    "stiff unloading law ends the contact over a short stretch; use more elements, up to 8-16 "
    "times as many)"
)

#: Largest global force residual, relative to Fz + the ski's weight, of a result reported
#: as converged (issue 12: "converged means balanced"); the contact-aware quadrature
#: keeps FE results within a tenth of it (``solvers.fem.QUADRATURE_BUDGET``).
BALANCE_TOL = 1e-3


def extrapolated_state(a: Solved, b: Solved, s: float) -> _State:
    """The start ``a + s (b − a)`` between two solutions on the same mesh (a warm start
    for the next equilibrium of a continuation, e.g. the turn-radius iteration)."""
    return _State(
        b.disc.mesh.nodes,
        np.asarray(a.u) + s * (np.asarray(b.u) - np.asarray(a.u)),
        float(a.Mx + s * (b.Mx - a.Mx)),
    )
