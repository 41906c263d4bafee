"""The groove law's damped Newton as one compiled call (issue 15 (a)): the glue between
:class:`~skicarve.analyses.groove_newton.GrooveNewton` and the compiled loop
:func:`skicarve.solvers._kernels.groove_loop.groove_newton` (:func:`solve_compiled`),
and the kernels' work space that the problems of one shape share (:func:`shared_work`).
"""

from __future__ import annotations

import logging
import math
import threading
from typing import TYPE_CHECKING

import numpy as np

from ..solvers.fem import MAX_GROWTH, NewtonResult
from ..solvers.newton import MX_SCALE, PHI_GUARD

if TYPE_CHECKING:
    from .groove_newton import GrooveNewton

logger = logging.getLogger(__name__)

#: The message of a Jacobian that cannot be factorised (both loops).
SINGULAR = "singular Jacobian (the ski has lost contact with the snow, or the load cannot be balanced)"


class WorkSpace:
    """The compiled kernels' work arrays for one shape of the problem: the fields at the
    floor points ``at, tt`` (P,), the penetrations ``e``, the floor ``G`` and its argmax
    ``KK`` (P, n_tracks), the far records ``far_i, far_q, far_v`` (n_gauss_points x
    n_tracks), and ``m_floor``, the tracks groove_floor computed on its last call into
    ``G, KK`` (beyond them NO_FLOOR and -1; all of them before the first call)."""

    __slots__ = ("arrays", "m_floor")

    def __init__(self, npt: int, nt: int, ngp: int):
        self.arrays = (
            np.empty(npt), np.empty(npt), np.empty((npt, nt)), np.empty((npt, nt)),
            np.empty((npt, nt), np.int64), np.empty(ngp * nt, np.int64), np.empty(ngp * nt, np.int64),
            np.empty((ngp * nt, 4)),
        )  # fmt: skip
        self.m_floor = nt


#: The work spaces of this thread by shape (at most :data:`_MAX_SPACES`, the oldest
#: dropped first).
_SPACES = threading.local()
_MAX_SPACES = 4


def shared_work(npt: int, nt: int, ngp: int) -> WorkSpace:
    """The work space of this thread for ``npt`` floor points, ``nt`` tracks and ``ngp``
    Gauss points, shared by the GrooveNewton problems of that shape (2.5 MB at 200
    elements; allocating it took 0.03 ms, and a new one's first floor writes all of G and
    KK). Every
    evaluation overwrites what it reads (the floor's ``m_floor`` goes with the arrays),
    and no result refers to these arrays, so problems that take turns on one thread can
    share them; threads do not."""
    spaces = getattr(_SPACES, "by_shape", None)
    if spaces is None:
        spaces = _SPACES.by_shape = {}
    key = (npt, nt, ngp)
    ws = spaces.get(key)
    if ws is None:
        if len(spaces) >= _MAX_SPACES:
            del spaces[next(iter(spaces))]
        ws = spaces[key] = WorkSpace(npt, nt, ngp)
    return ws


def solve_compiled(nt: GrooveNewton, u, Mx0: float, tol, max_iter, lambda_min) -> NewtonResult | None:
    """The damped Newton loop as one compiled call from ``(u, Mx0)`` (``u`` a copy, to
    be overwritten); None when it must be redone by the Python loop
    (:data:`~skicarve.solvers._kernels.groove_loop.FALLBACK`)."""
    gk, sec, m, pts = nt.gk, nt.sec, nt.mesh, nt.pts
    assert gk is not None
    c = sec._c
    ws = nt._work_space()
    at, tt, e, G, KK = ws.arrays[:5]
    Mx = Mx0 if nt.free else float(nt.Mx_given)
    damping, norms = np.empty(2 * max_iter + 2), np.empty(2 * max_iter + 2)
    tests = (nt.growth, nt.roundoff_step, PHI_GUARD, MX_SCALE, MAX_GROWTH, float(nt.chord_test))
    par = np.array([tol, max_iter, lambda_min, *tests])
    counts = np.zeros(4, np.int64)
    code, it, nd, nn, Mx, ws.m_floor = gk.groove_newton(
        u, Mx, nt.free, nt.i_phi0, float(nt.phi0) if nt.free else 0.0,
        pts.el, pts.N, pts.camber, nt.w, nt.sigma, nt.wc, nt.s, at, tt, e, G, KK, ws.m_floor,
        m.nodes, c["i0"], nt.snow.k, nt.snow.ku, m.N, m.wg, sec.camber, sec.half_width,
        nt._skier_force, sec.force_shape, c["rho_g"], c["Kh"], c["Kp"], pts.gauss,
        nt.dR_dMx, nt.inv_scale, par, damping, norms, counts,
    )  # fmt: skip
    nt.evaluations += int(counts[0])
    nt.factorisations += int(counts[1])
    nt.steps += int(counts[2])
    nt.residuals += int(counts[3])
    if code == gk.NEWTON_FALLBACK:
        logger.debug("groove law: the LU without pivoting refused a Jacobian; the Python loop, dgbtrf")
        return None
    nrm = norms[:nn].tolist()
    msg = _message(nt, code, nrm, lambda_min, max_iter)
    return NewtonResult(u, Mx, code <= 1, msg, it, damping[:nd].tolist(), nrm, False)


def _message(nt: GrooveNewton, code: int, nrm: list, lambda_min: float, max_iter: int) -> str:
    """The message of an outcome code of the compiled loop (damped_newton's words; only
    the one asked for is formatted: all eight took ~5 µs of every solve)."""
    if code == 0:
        return "converged"
    last = nrm[-1] if nrm else math.nan
    if code == 4:
        return f"damped Newton stalled (damping factor below {lambda_min:g}); step norm {last:.3g}"
    if code == 5:
        return f"no convergence in {max_iter} Newton iterations (last step norm {last:.3g})"
    words = ("converged", "converged (round-off level)", nt.bad_start, "non-finite Newton step")
    return words[code] if code < 4 else SINGULAR if code == 7 else ""
