"""The equilibrium on the groove law: semismooth Newton, or an outer fixed point.

:class:`skicarve.model.groove.GrooveSnow` makes the snow under a station remember
the deepest penetration of the stations ahead on the same track, the *floor*
``g(x, s)`` (the formulation is in :mod:`skicarve.model.groove`).
:func:`solve_groove` starts from a warm start, or, cold, up to k_u = 10 k from the
default start of the linear law (the ski conforming to its sidecut; :func:`_solve_cold`)
and, where that fails or beyond 10 k, from the equilibrium on the linear law with the
same k, and then either

* ``scheme="newton"`` (default): :class:`GrooveNewton`, the project's damped Newton
  (:func:`skicarve.solvers.newton.damped_newton`) on the full law with the argmax
  dependence of the floor in the Jacobian; about 10 iterations from the default start
  or the linear solution on ski A at k_u = 10 k (15-25 at 100-1000 k), the last ones
  quadratic; or
* ``scheme="fixed-point"``: iterate ``u^{n+1}`` = the FE equilibrium (the existing
  damped Newton, banded) of the local law ``p(e; g^n)`` with ``g^n`` the floor of
  ``u^n``, until the positive part of the floor changes by less than
  ``floor_tol`` (1e-9 m). It converges linearly (0.85–0.95 per step).

:class:`GrooveInfo` records the iterations and the step norms or floor changes.

The Newton matrix is the banded local Jacobian (floor frozen) plus the couplings of
each point to the point ahead that attains its floor. Most of those are to points just
ahead (a floor that grows from one station to the next), and the couplings to points
at most :data:`D_NEAR` elements ahead are kept in a wider band (7 below, 19 above the
diagonal); the rest couple the afterbody to the few deepest points of the tracks (2 to
7 on the built-in skis), a low-rank term that the Woodbury identity handles
(:class:`_Woodbury`). With numba the floor, the residual, the Jacobian and the
factorisation are the compiled kernels of :mod:`skicarve.solvers._kernels.groove`;
without, the same in numpy (LAPACK's ``dgbtrf``); the two agree to round-off.

Along x the floor of a point is the maximum over the floor points strictly ahead of
it, the FE Gauss points and the ski's geometry stations (the corners of the
interpolated geometry, :class:`FloorPoints`); the post-processing (pressure field, edge pressure, yield check,
global balance) evaluates the same floor at its own points
(:class:`PostGrooveSnow`), so that the pressure it reports is the one the solver
balanced.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from dataclasses import dataclass, field

import numpy as np

from ..model.groove import GrooveSnow, section_penetrations, track_grid
from ..model.snow import LinearSnow
from ..solvers.backend import Backend
from ..solvers.fem import NewtonResult, solve_newton
from .groove_laws import (
    FloorPoints,
    GaussFloorSnow,
    PostGrooveSnow,
    _FloorTable,
    _sides,
    floor_points,
    floor_table,
)
from .groove_newton import (
    D_NEAR,
    WKL,
    WKU,
    GrooveLimitNewton,
    GrooveNewton,
    _Evaluation,
    _Woodbury,
    band_to_wide,
    coupling_numpy,
    suffix_argmax,
)

__all__ = [
    "D_NEAR",
    "FLOOR_TOL",
    "KU_PATH_FROM",
    "LIMIT_JACOBIAN_RATIO",
    "FloorPoints",
    "MAX_OUTER",
    "SCHEMES",
    "WKL",
    "WKU",
    "GaussFloorSnow",
    "GrooveInfo",
    "GrooveLimitNewton",
    "GrooveNewton",
    "PostGrooveSnow",
    "band_to_wide",
    "coupling_numpy",
    "floor_points",
    "floor_table",
    "ku_path",
    "loaded_side",
    "solve_groove",
    "suffix_argmax",
    # the old import paths of the pieces that moved to groove_laws / groove_newton
    "_Evaluation",
    "_FloorTable",
    "_Woodbury",
    "_sides",
]

logger = logging.getLogger(__name__)

#: Largest change [m] of the positive part of the floor at which the outer iteration stops.
FLOOR_TOL = 1e-9
#: Most outer iterations.
MAX_OUTER = 60
#: k_u / k above which a failed semismooth Newton is retried along a path in k_u
#: (:func:`ku_path`), and where that path starts.
KU_PATH_FROM = 10.0
#: Most iterations of the cold start of :func:`_solve_cold` before the linear law's start.
COLD_MAX_ITER = 30
#: How often a failed step of that path is halved (in log k_u) before it gives up.
KU_PATH_HALVINGS = 3
#: k_u / k of the law whose Jacobian the Newton method on the no-spring-back limit uses
#: (:class:`GrooveLimitNewton`), and of the solution it starts from when it fails.
LIMIT_JACOBIAN_RATIO = 1e6


@dataclass
class GrooveInfo:
    """Convergence record of the outer iteration of :func:`solve_groove`."""

    outer_iterations: int = 0
    newton_iterations: list[int] = field(default_factory=list)
    floor_changes: list[float] = field(default_factory=list)  #: max |Δ g⁺| per step [m]
    converged: bool = False


def _floor_change(g_new, g_old) -> float:
    return float(np.max(np.abs(np.maximum(g_new, 0.0) - np.maximum(g_old, 0.0))))


#: How the groove law is solved: the semismooth Newton method on the full law
#: (default), or the outer fixed point on the floor (for comparison: it converges, but
#: linearly with a rate of 0.85-0.95 per outer step on the built-in skis).
SCHEMES = ("newton", "fixed-point")


def loaded_side(phi0, Mx) -> float:
    """sigma of the loaded edge ``y = -sigma w``: the sign of the edging (+1 in schuss)."""
    v = phi0 if phi0 is not None else Mx
    return -1.0 if v is not None and v < 0.0 else 1.0


def solve_groove(
    disc,
    snow: GrooveSnow,
    *,
    Fz,
    My,
    Mx,
    phi0,
    warm_u,
    warm_Mx,
    tol,
    max_iter,
    solve_linear,
    scheme: str = "newton",
    floor_tol: float = FLOOR_TOL,
    max_outer: int = MAX_OUTER,
    backend: Backend = "auto",
):
    """The equilibrium on the groove law (module docstring).

    ``solve_linear()`` gives the FE solution of the linear law with the same k (a
    :class:`NewtonResult`, with the fall-backs of the FE solve), the start unless
    ``warm_u, warm_Mx`` are given. Returns ``(NewtonResult, PostGrooveSnow)``.
    """
    s = track_grid(float(np.max(disc.arrays.half_width)), snow.n_tracks)
    sigma = loaded_side(phi0, Mx)
    pts = floor_points(disc)
    loads = dict(Fz=Fz, My=My, Mx=Mx, phi0=phi0)
    opts = (scheme, tol, max_iter, floor_tol, max_outer, backend)
    info = GrooveInfo()
    if warm_u is not None:
        u, M, total = np.array(warm_u, float), float(warm_Mx), 0
    else:
        res, spent = _solve_cold(disc, snow, pts, loads, sigma, info, opts)
        if res is not None:
            return res, _post(snow, disc, res.u, sigma, s, info, backend, pts)
        lin = solve_linear()
        info.newton_iterations.append(lin.iterations)
        if not lin.converged:
            lin.iterations += spent
            return lin, _post(snow, disc, lin.u, sigma, s, info, backend, pts)
        u, M, total = lin.u, lin.Mx, lin.iterations + spent
    res = _solve_from(disc, snow, pts, loads, s, sigma, u, M, info, opts)
    res.iterations += total
    return res, _post(snow, disc, res.u, sigma, s, info, backend, pts)


def _solve_cold(disc, snow, pts, loads, sigma, info, opts) -> tuple[NewtonResult | None, int]:
    """A cold solve of the finite law up to k_u = :data:`KU_PATH_FROM` k by the semismooth
    Newton method from the default start (:func:`~skicarve.analyses.drivers.initial_guess`
    of the linear law: the ski conforming to its sidecut at uniform penetration, close to
    the afterbody that rides on its groove), in at most :data:`COLD_MAX_ITER` iterations:
    ``(result, 0)`` when it converges, else ``(None, iterations spent)`` (the caller then
    starts from the linear law's solution, as before). Measured on ski A, 10 k, 200
    elements, 0-70° and 600-2000 N: 9-10 iterations, against 4-8 of the linear law plus
    9-16 of the groove law from its solution; at 81° and 4900 N it fails in 2."""
    scheme, tol, max_iter, _, _, backend = opts
    if scheme != "newton" or snow.unloading_ratio > KU_PATH_FROM:
        return None, 0
    from .drivers import initial_guess

    lin = LinearSnow(snow.k)
    u0, M0 = initial_guess(disc, lin, Fz=loads["Fz"], Mx=loads["Mx"], phi0=loads["phi0"], backend=backend)
    nt = GrooveNewton(disc, snow, **loads, sigma=sigma, backend=backend, points=pts)
    res = nt.solve(u0, M0, tol=tol, max_iter=min(max_iter, COLD_MAX_ITER))
    info.newton_iterations.append(res.iterations)
    if not res.converged:
        return None, res.iterations
    info.floor_changes = list(res.step_norms)
    info.outer_iterations = 1
    info.converged = True
    return res, 0


def _solve_from(disc, snow, pts, loads, s, sigma, u, M, info, opts) -> NewtonResult:
    """The groove law's solve from ``(u, M)`` by the scheme of ``opts``, recorded in ``info``."""
    scheme, tol, max_iter, floor_tol, max_outer, backend = opts
    if scheme != "newton":
        args = (loads, s, sigma, u, M, tol, max_iter, floor_tol, max_outer, info)
        return _fixed_point(disc, snow, pts, *args)
    if math.isinf(snow.ku):
        res = _solve_limit(disc, snow, pts, loads, sigma, u, M, info, (tol, max_iter, backend))
    else:
        res = _solve_finite(disc, snow, pts, loads, sigma, u, M, info, (tol, max_iter, backend))
    info.floor_changes = list(res.step_norms)
    info.outer_iterations = 1
    info.converged = res.converged
    if not res.converged:
        res.message = f"groove law (semismooth Newton): {res.message}"
    return res


def _solve_finite(disc, snow, pts, loads, sigma, u, M, info, opts) -> NewtonResult:
    """Finite k_u: the semismooth Newton from ``(u, M)``, then the path in k_u if it fails."""
    tol, max_iter, backend = opts
    nt = GrooveNewton(disc, snow, **loads, sigma=sigma, backend=backend, points=pts)
    res = nt.solve(u, M, tol=tol, max_iter=max_iter)
    info.newton_iterations.append(res.iterations)
    if not res.converged and snow.unloading_ratio > KU_PATH_FROM:
        res = _ku_path(disc, snow, pts, loads, sigma, u, M, info, opts, res)
    return res


def _solve_limit(disc, snow, pts, loads, sigma, u, M, info, opts) -> NewtonResult:
    """k_u = inf: Newton on the limit law (:class:`GrooveLimitNewton`) from ``(u, M)``;
    if that fails, from the solution at k_u = :data:`LIMIT_JACOBIAN_RATIO` k (reached
    along the path in k_u)."""
    tol, max_iter, backend = opts
    stiff = dataclasses.replace(snow, unloading_stiffness=LIMIT_JACOBIAN_RATIO * snow.k)
    nt = GrooveLimitNewton(disc, snow, stiff, **loads, sigma=sigma, backend=backend, points=pts)
    res = nt.solve(u, M, tol=tol, max_iter=max_iter)
    info.newton_iterations.append(res.iterations)
    if res.converged:
        return res
    total = res.iterations
    res = _solve_finite(disc, stiff, pts, loads, sigma, u, M, info, opts)
    total += res.iterations
    if res.converged:
        lim = nt.solve(res.u, res.Mx, tol=tol, max_iter=max_iter)
        info.newton_iterations.append(lim.iterations)
        lim.message = (
            lim.message
            if not lim.converged
            else f"converged (no spring-back, from k_u = {LIMIT_JACOBIAN_RATIO:g} k)"
        )
        res, total = lim, total + lim.iterations
    if not res.converged:
        res.message = (
            f"no spring-back (k_u = inf): {res.message}; the limit law is solved where no "
            "section lies on its floor across the width (in schuss, φ = 0, they do: there "
            "the floor's contact pressure is set-valued, which is not treated)"
        )
    res.iterations = total
    return res


def ku_path(ratio: float) -> list[float]:
    """The unloading ratios k_u/k of the continuation to ``ratio``: from
    :data:`KU_PATH_FROM` by factors of √10, ending at ``ratio`` itself."""
    out, n = [], 0
    while KU_PATH_FROM * 10.0 ** (n / 2) < ratio * (1 - 1e-12):
        out.append(KU_PATH_FROM * 10.0 ** (n / 2))
        n += 1
    return out + [ratio]


def _ku_path(disc, snow, pts, loads, sigma, u, M, info, opts, failed) -> NewtonResult:
    """The continuation in k_u when the semismooth Newton from the start fails at a
    large k_u: the solutions at the ratios of :func:`ku_path`, each from the last one;
    a failed step is retried from halfway (in log k_u), up to :data:`KU_PATH_HALVINGS`
    times. Measured on ski A: at 1200 N, 45°, from the linear start the Newton stalls at
    k_u >= 1e4 k and the path converges up to 1e6 k in 3-9 iterations a ratio; in
    schuss at 600 N the step 10^2.5 -> 10^3 k needs halving."""
    tol, max_iter, backend = opts
    res, total, solved, last = failed, failed.iterations, 0, None
    todo = ku_path(snow.unloading_ratio)[::-1]
    while todo:
        r = todo[-1]
        law = dataclasses.replace(snow, unloading_stiffness=r * snow.k)
        nt = GrooveNewton(disc, law, **loads, sigma=sigma, backend=backend, points=pts)
        res = nt.solve(u, M, tol=tol, max_iter=max_iter)
        info.newton_iterations.append(res.iterations)
        total += res.iterations
        if res.converged:
            u, M, last, solved = res.u, res.Mx, r, solved + 1
            todo.pop()
        elif last is None or r / last < 10.0 ** (0.5 / 2**KU_PATH_HALVINGS) * (1 + 1e-9):
            res.message = f"continuation in k_u, at k_u = {r:.3g} k: {res.message}"
            break
        else:
            todo.append(math.sqrt(last * r))
    else:
        res.message = f"converged (continuation in k_u over {solved} values)"
    res.iterations = total
    return res


def _fixed_point(disc, snow, pts, loads, s, sigma, u, M, tol, max_iter, floor_tol, max_outer, info):
    """The outer fixed point on the floor (``scheme="fixed-point"``, numpy): the FE
    equilibrium of the local law ``p(e; g^n)`` with the floor of the last iterate."""
    shape = disc.sections.mesh.xg.shape

    def floor(uu):
        a, t = pts.fields(uu)
        return suffix_argmax(section_penetrations(a, t, pts.half_width, sigma, s))[0][pts.gauss]

    g = floor(u)
    res = NewtonResult(u, M, False, "groove: no outer iteration", 0, [], [])
    total = 0
    for it in range(1, max_outer + 1):
        prob = disc.problem(GaussFloorSnow(snow, s, sigma, g, shape), **loads)
        res = solve_newton(prob, u, M if loads["Mx"] is None else loads["Mx"], tol=tol, max_iter=max_iter)
        info.newton_iterations.append(res.iterations)
        total += res.iterations
        info.outer_iterations = it
        if not res.converged:
            res.message = f"groove law, outer iteration {it}: {res.message}"
            break
        u, M = res.u, res.Mx
        g_new = floor(u)
        change = _floor_change(g_new, g)
        info.floor_changes.append(change)
        g = g_new
        if change <= floor_tol:
            info.converged = True
            res.message = f"converged (groove law: {it} outer iterations)"
            break
    else:
        res.converged = False
        res.message = (
            f"groove law: the floor did not settle in {max_outer} outer iterations "
            f"(last change {info.floor_changes[-1]:.3g} m)"
        )
    res.iterations = total
    return res


def _post(snow, disc, u, sigma, s, info, backend: Backend = "auto", pts: FloorPoints | None = None):
    pts = floor_points(disc) if pts is None else pts
    return PostGrooveSnow(snow, disc, floor_table(pts, s, u, sigma), sigma, s, info, backend, (pts, u))
