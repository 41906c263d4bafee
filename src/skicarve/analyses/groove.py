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
  dependence of the floor in the Jacobian; about 6 iterations from the default start
  with the predictor of :mod:`~skicarve.analyses.groove_start` on ski A at k_u = 10 k
  (about 10 from the linear solution) (15-25 at 100-1000 k), the last ones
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
import functools
import logging
import math
import threading
import weakref
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from ..model.groove import (
    MAX_UNLOADING_RATIO,
    GrooveSnow,
    section_penetrations,
    straight_running,
    track_layout,
)
from ..model.snow import LinearSnow
from ..solvers.backend import Backend
from ..solvers.fem import NewtonResult, solve_newton
from .drivers import initial_guess
from .groove_balance import reintegrated_force_residual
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
from .groove_start import solve_from_cold

__all__ = [
    "D_NEAR",
    "FLOOR_TOL",
    "KU_PATH_FROM",
    "LIMIT_JACOBIAN_RATIO",
    "LIMIT_OF_FINITE",
    "LIMIT_PATH_TOL",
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
    "ku_secant",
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
    #: k_u = inf solved as the limit of the finite law (:func:`_path_limit`): the finite
    #: law whose solution the result is (None: the law asked for)
    solved_law: GrooveSnow | None = None
    _reintegrated: float | None = field(default=None, repr=False)
    #: the re-integration not done yet (:attr:`reintegrated_force_residual`)
    _reintegrate: Callable[[], float] | None = field(default=None, repr=False, compare=False)

    @property
    def reintegrated_force_residual(self) -> float | None:
        """k_u = inf, converged: the global force balance [N] of the law re-integrated
        independently (:func:`~skicarve.analyses.groove_balance.reintegrated_force_residual`),
        computed when first read (:func:`solve_groove` leaves it to be done: about 90 ms at
        200 elements, which a turn's trials, never checked, do not need); else None."""
        todo = self._reintegrate
        if todo is not None:
            self._reintegrated, self._reintegrate = float(todo()), None
        return self._reintegrated

    @reintegrated_force_residual.setter
    def reintegrated_force_residual(self, value: float | None) -> None:
        self._reintegrated, self._reintegrate = value, None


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
    s, wc = disc_tracks(disc, snow.n_tracks, straight_running(phi0, Mx))
    sigma = loaded_side(phi0, Mx)
    pts = floor_points(disc)
    loads = dict(Fz=Fz, My=My, Mx=Mx, phi0=phi0)
    opts = (scheme, tol, max_iter, floor_tol, max_outer, backend)
    info = GrooveInfo()
    if warm_u is not None:
        u, M, total = np.array(warm_u, float), float(warm_Mx), 0
    else:
        res, spent = _solve_cold(disc, snow, pts, loads, sigma, info, opts)
        if res is None:
            lin = solve_linear()
            info.newton_iterations.append(lin.iterations)
            if not lin.converged:
                lin.iterations += spent
                res = lin
            else:
                u, M, total = lin.u, lin.Mx, lin.iterations + spent
        if res is not None:
            return res, _post(snow, disc, res.u, sigma, s, info, backend, pts, wc)
    res = _solve_from(disc, snow, pts, loads, (s, wc), sigma, u, M, info, opts, warm_u is None)
    res.iterations += total
    if math.isinf(snow.ku) and res.converged:  # the limit's own Gauss rule is not enough
        # (done when the result's balance is first read: GrooveInfo.reintegrated_force_residual)
        info._reintegrate = functools.partial(
            reintegrated_force_residual,
            disc,
            info.solved_law or snow,
            res.u.copy(),
            Fz=Fz,
            sigma=sigma,
            s=s,
            wc=wc,
        )  # (a copy: the result's dofs are public, and this reads them later)
    return res, _post(snow, disc, res.u, sigma, s, info, backend, pts, wc)


#: The largest half width [m] of each discretisation's ski and its tracks by (number,
#: straight running) (:func:`disc_tracks`).
_TRACKS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
#: Most track layouts :func:`disc_tracks` keeps per discretisation.
TRACKS_PER_DISC = 8


def disc_tracks(disc, n_tracks: int, straight: bool) -> tuple[np.ndarray, float]:
    """:func:`~skicarve.model.groove.track_layout` of the ski of ``disc`` (its largest
    half width) for ``n_tracks`` tracks: ``(s, wc)``, ``s`` [m] a fresh copy each call.

    Kept per discretisation (at most :data:`TRACKS_PER_DISC` layouts; the largest
    width is a reduction over the stations that costs more than the rest of the
    layout's look-up), the same numbers as ``track_layout(max(w), n_tracks, straight)``.

    Examples
    --------
    >>> import numpy as np
    >>> import skicarve as sc
    >>> from skicarve.analyses.equilibrium import ski_arrays
    >>> from skicarve.model.groove import track_layout
    >>> from skicarve.solvers.discretisation import discretise
    >>> disc = discretise(ski_arrays(sc.builtin_ski("A")), 40)
    >>> s, wc = disc_tracks(disc, 41, False)
    >>> s0, wc0 = track_layout(float(np.max(disc.arrays.half_width)), 41, False)
    >>> bool(np.array_equal(s, s0)) and wc == wc0 and s is not disc_tracks(disc, 41, False)[0]
    True
    """
    by = _TRACKS.get(disc)
    if by is None:
        by = _TRACKS[disc] = {"w_max": float(np.max(disc.arrays.half_width))}
    key = (int(n_tracks), bool(straight))
    hit = by.get(key)
    if hit is None:
        if len(by) > TRACKS_PER_DISC:
            by = _TRACKS[disc] = {"w_max": by["w_max"]}
        hit = by[key] = track_layout(by["w_max"], *key)
    return hit[0].copy(), hit[1]


#: Most idle :class:`GrooveNewton` problems that :func:`checked_out` keeps, and most
#: floor points x tracks over all of them (a bound on the problems' own arrays, which
#: grow with that number; the kernels' work arrays are not theirs but the thread's,
#: :func:`~skicarve.analyses.groove_compiled.shared_work`).
POOL_SIZE = 8
POOL_ENTRIES = 500_000
_POOL: OrderedDict[tuple, GrooveNewton] = OrderedDict()
_POOL_LOCK = threading.Lock()


def _entries(nt: GrooveNewton) -> int:
    return int(nt.pts.x.size * nt.s.size)


def checked_out(
    disc, snow: GrooveSnow, loads: dict, sigma: float, backend: Backend, pts: FloorPoints
) -> _CheckedOut:
    """A :class:`GrooveNewton` problem for ``loads`` (``Fz, My, Mx, phi0``): the idle one
    of an earlier solve on the same discretisation with the same law, loaded side, My,
    given Mx (or none) and tracks, with its Fz and φ(0) set
    (:meth:`~GrooveNewton.set_loads`), else a new one; it goes back to the pool (at most
    :data:`POOL_SIZE` and :data:`POOL_ENTRIES`, the least recently used dropped) when the
    block ends.

    What a reused problem saves is its construction (the law's arrays at the floor
    points, the scales, the loads' shapes). Its work arrays (the floor and its argmax at
    every floor point on every track) are not its own: the kernels write into the work
    space of the thread that solves (:func:`~skicarve.analyses.groove_compiled.shared_work`),
    looked up at each use, since a problem may come back from another thread.
    A problem is out of the pool while a solve uses it, so two threads never share one
    (the second one builds its own). A block that raises does not give its problem back.

    (A context manager of its own, :class:`_CheckedOut`, rather than a generator's:
    every groove equilibrium goes through it, and the generator's machinery cost about
    as much as the pool's look-up.)
    """
    return _CheckedOut(disc, snow, loads, sigma, backend, pts)


class _CheckedOut:
    """The context manager of :func:`checked_out`: takes the problem from the pool (or
    builds it) on entry, gives it back on a normal exit."""

    __slots__ = ("key", "nt", "args")

    def __init__(self, disc, snow, loads, sigma, backend, pts):
        self.key = (
            disc, snow, sigma, loads["My"], loads["Mx"], straight_running(loads["phi0"], loads["Mx"]), backend
        )  # fmt: skip
        self.args = (disc, snow, loads, sigma, backend, pts)
        self.nt: GrooveNewton | None = None

    def __enter__(self) -> GrooveNewton:
        with _POOL_LOCK:
            nt = _POOL.pop(self.key, None)
        if nt is None:
            disc, snow, loads, sigma, backend, pts = self.args
            nt = GrooveNewton(disc, snow, **loads, sigma=sigma, backend=backend, points=pts)
        else:
            loads = self.args[2]
            nt.set_loads(loads["Fz"], loads["phi0"])
        self.nt = nt
        return nt

    def __exit__(self, exc_type, exc, tb) -> Literal[False]:
        nt, self.nt, self.args = self.nt, None, ()
        if exc_type is not None or nt is None or _entries(nt) > POOL_ENTRIES:
            return False
        with _POOL_LOCK:
            _POOL[self.key] = nt
            total = sum(_entries(v) for v in _POOL.values())
            while len(_POOL) > POOL_SIZE or total > POOL_ENTRIES:
                total -= _entries(_POOL.popitem(last=False)[1])
        return False


def _solve_cold(disc, snow, pts, loads, sigma, info, opts) -> tuple[NewtonResult | None, int]:
    """A cold solve of the finite law up to k_u = :data:`KU_PATH_FROM` k by the semismooth
    Newton method from the default start (:func:`~skicarve.analyses.drivers.initial_guess`
    of the linear law: the ski conforming to its sidecut at uniform penetration, close to
    the afterbody that rides on its groove) with the predictor step and the lift onto the
    groove of :func:`~skicarve.analyses.groove_start.solve_from_cold`, in at most
    :data:`COLD_MAX_ITER` iterations: ``(result, 0)`` when it converges, else ``(None,
    iterations spent)`` (the caller then starts from the linear law's solution, as
    before). Measured on skis A and B, 10 k, 200 and 400 elements, 0-70° and 600-1800 N:
    4-8 factorisations of the groove law carved (6-7 at 45°), 8-17 in schuss, plus the
    predictor's linear iteration."""
    scheme, tol, max_iter, _, _, backend = opts
    if scheme != "newton" or snow.unloading_ratio > KU_PATH_FROM:
        return None, 0
    lin = _linear_law(snow.k)
    u0, M0 = initial_guess(disc, lin, Fz=loads["Fz"], Mx=loads["Mx"], phi0=loads["phi0"], backend=backend)
    with checked_out(disc, snow, loads, sigma, backend, pts) as nt:
        res = solve_from_cold(nt, u0, M0, tol=tol, max_iter=min(max_iter, COLD_MAX_ITER), backend=backend)
    info.newton_iterations.append(res.iterations)
    if not res.converged:
        return None, res.iterations
    info.floor_changes = list(res.step_norms)
    info.outer_iterations = 1
    info.converged = True
    return res, 0


@functools.lru_cache(maxsize=16)
def _linear_law(k: float) -> LinearSnow:
    """``LinearSnow(k)`` (immutable; the cold start's law, built once per k, bounded)."""
    return LinearSnow(k)


def _solve_from(disc, snow, pts, loads, tracks, sigma, u, M, info, opts, linear_start=False) -> NewtonResult:
    """The groove law's solve from ``(u, M)`` by the scheme of ``opts``, recorded in
    ``info``; ``linear_start``: ``(u, M)`` is the linear law's solution (that of k_u = k);
    ``tracks = (s, wc)`` (:func:`~skicarve.model.groove.track_layout`)."""
    scheme, tol, max_iter, floor_tol, max_outer, backend = opts
    if scheme != "newton":
        args = (loads, tracks, sigma, u, M, tol, max_iter, floor_tol, max_outer, info)
        return _fixed_point(disc, snow, pts, *args)
    solve = _solve_limit if math.isinf(snow.ku) else _solve_finite
    res = solve(disc, snow, pts, loads, sigma, u, M, info, (tol, max_iter, backend), linear_start)
    info.floor_changes = list(res.step_norms)
    info.outer_iterations = 1
    info.converged = res.converged
    if not res.converged:
        res.message = f"groove law (semismooth Newton): {res.message}"
    return res


def _solve_finite(
    disc, snow, pts, loads, sigma, u, M, info, opts, linear_start=False, watch=None
) -> NewtonResult:
    """Finite k_u: the semismooth Newton from ``(u, M)``, then the path in k_u if it fails
    (at k_u > :data:`KU_PATH_FROM` k, or at any k_u from the linear start, which is the
    solution at k_u = k: see :func:`_ku_path`)."""
    tol, max_iter, backend = opts
    with checked_out(disc, snow, loads, sigma, backend, pts) as nt:
        res = nt.solve(u, M, tol=tol, max_iter=max_iter)
    info.newton_iterations.append(res.iterations)
    if (
        not res.converged
        and (linear_start or snow.unloading_ratio > KU_PATH_FROM)
        and snow.unloading_ratio > 1
    ):
        res = _ku_path(disc, snow, pts, loads, sigma, u, M, info, opts, res, linear_start, watch)
    return res


def _solve_limit(disc, snow, pts, loads, sigma, u, M, info, opts, linear_start=False) -> NewtonResult:
    """k_u = inf: Newton on the limit law (:class:`GrooveLimitNewton`) from ``(u, M)``;
    if that fails, from the solution at k_u = :data:`LIMIT_JACOBIAN_RATIO` k (reached
    directly or along the path in k_u, watched by :class:`_FlatFloorWatch`). Where the
    limit law's Newton does not converge from there either, or is not tried because
    sections lie on their floor across the width (schuss: the limit's floor pressure is
    set-valued and its single-valued residual has no root), or where the path stalls
    before that k_u, the result is the limit k_u -> inf of the finite law's solutions,
    represented by the one at the path's largest k_u when the path has settled there
    (:func:`_path_limit`). The message names the stage that failed."""
    tol, max_iter, backend = opts
    stiff = dataclasses.replace(snow, unloading_stiffness=LIMIT_JACOBIAN_RATIO * snow.k)
    nt = GrooveLimitNewton(disc, snow, stiff, **loads, sigma=sigma, backend=backend, points=pts)
    res = nt.solve(u, M, tol=tol, max_iter=max_iter)
    info.newton_iterations.append(res.iterations)
    if res.converged:
        return res
    total, first = res.iterations, res.message
    straight = straight_running(loads["phi0"], loads["Mx"])
    watch = _FlatFloorWatch(disc, snow, pts, sigma, loads["Fz"], straight)
    res = _solve_finite(disc, stiff, pts, loads, sigma, u, M, info, opts, linear_start, watch)
    total += res.iterations
    if res.converged and _ratio_key(LIMIT_JACOBIAN_RATIO) not in watch.states:
        watch(LIMIT_JACOBIAN_RATIO, res)  # (solved directly: no path)
    if not res.converged and not watch.states:
        res.message = (
            f"no spring-back (k_u = inf): the limit law's Newton from the start failed ({first}), "
            f"and so did the finite law at k_u = {LIMIT_JACOBIAN_RATIO:g} k, its fall-back: {res.message}"
        )
        res.iterations = total
        return res
    why = watch.flat() if res.converged else f"the finite law's {res.message}"
    if why is None:
        lim = nt.solve(res.u, res.Mx, tol=tol, max_iter=max_iter)
        info.newton_iterations.append(lim.iterations)
        total += lim.iterations
        if lim.converged:
            lim.message = f"converged (no spring-back, from k_u = {LIMIT_JACOBIAN_RATIO:g} k)"
            lim.iterations = total
            return lim
        share = watch.shares[_ratio_key(LIMIT_JACOBIAN_RATIO)]
        why = (
            f"the limit law's Newton from the solution at k_u = {LIMIT_JACOBIAN_RATIO:g} k failed "
            f"({lim.message}); the unloading window carries {share:.2%} of the load there"
        )
    out = _path_limit(disc, stiff, pts, loads, sigma, res, watch, info, opts, why)
    out.iterations += total
    return out


#: How a no-spring-back result solved as the limit of the finite law says so in its message.
LIMIT_OF_FINITE = "as the limit k_u -> inf of the finite law"
#: Largest change [m] of the deflection and of the edge's rise ``w tan φ`` (at any node)
#: over the last half decade of the path in k_u (at least) at which the finite law's
#: solution at the path's end is reported as the limit k_u -> inf (:func:`_path_limit`):
#: below the default mesh's own error of the deflection (h(0) of ski A in schuss, 1200 N,
#: k = 1e8, k_u = 1e6 k: 0.6 um between 200 and 800 elements) and about 1e-4 of the
#: penetration. Measured there (200 el.): h(0) moves 1.7e-6, 2.3e-8, 7.5e-9, 2.4e-9 m
#: over the half decades from 10^4 to 10^6 k.
LIMIT_PATH_TOL = 1e-6


def _path_limit(disc, stiff, pts, loads, sigma, res, watch, info, opts, why) -> NewtonResult:
    """The no-spring-back result as the limit of the finite law: the solution at the
    largest k_u the path reached (``watch.states``; ``res`` the path's last result) is
    reported (converged) when it differs from the one half a decade or more below (from
    the watch, or, if the path had no such step, solved here from it) by at most
    :data:`LIMIT_PATH_TOL`. The law the result satisfies, the finite law at that k_u,
    goes to ``info.solved_law`` (the post-processing and the independent balance use it)."""
    tol, max_iter, backend = opts
    top = max(watch.states)
    u, Mx = watch.states[top]
    below = [r for r in watch.states if r <= top - 0.5 + 1e-6]
    spent = 0
    # the a-posteriori check of the state at the top (_next_step_norm), polished by one more
    # Newton solve from it where it fails
    law = dataclasses.replace(stiff, unloading_stiffness=10.0**top * stiff.k)
    nt = GrooveNewton(disc, law, **loads, sigma=sigma, backend=backend, points=pts)
    state = NewtonResult(u, Mx, True, "", 0, [], [], False)
    step = _next_step_norm(nt, state)
    if not step <= tol:
        polished = nt.solve(u, Mx, tol=tol, max_iter=max_iter)
        info.newton_iterations.append(polished.iterations)
        spent += polished.iterations
        if polished.converged:
            step = _next_step_norm(nt, polished)
            if step <= tol:
                u, Mx = watch.states[top] = polished.u, polished.Mx
    ratio = 10.0**top
    # the finding first, then why the path was taken (``why``, long), the advice last:
    # the CLI's stderr line keeps a message's start and its last clause
    head = f"no spring-back (k_u = inf) {LIMIT_OF_FINITE}: its solution at k_u = {ratio:.3g} k"
    fail = f"no spring-back (k_u = inf) as the finite law's limit: its solution at {ratio:.3g} k"
    ctx = f" ({why})"
    out = NewtonResult(u, Mx, False, "", spent, list(res.damping), list(res.step_norms), False)
    if not step <= tol:
        out.message = (
            f"{fail} is not an equilibrium to the tolerance (its next Newton step is {step:.3g}, "
            f"also after one more solve from it){ctx}; {_finite_advice(ratio)}"
        )
        return out
    if not below:
        law = dataclasses.replace(stiff, unloading_stiffness=10.0 ** (top - 0.5) * stiff.k)
        nt = GrooveNewton(disc, law, **loads, sigma=sigma, backend=backend, points=pts)
        low = nt.solve(u, Mx, tol=tol, max_iter=max_iter)
        info.newton_iterations.append(low.iterations)
        out.iterations = spent = spent + low.iterations
        if low.converged:
            watch.states[top - 0.5] = (low.u, low.Mx)
            below = [top - 0.5]
    if not below:
        out.message = (
            f"{fail} is not checked{ctx}; the solution at {ratio / math.sqrt(10.0):.3g} k, which "
            "would check that it has settled, did not converge"
        )
        return out
    low_key = max(below)
    change = _state_change(disc, u, watch.states[low_key][0])
    lower = 10.0**low_key
    if not change <= LIMIT_PATH_TOL:
        most = MAX_UNLOADING_RATIO if top >= math.log10(MAX_UNLOADING_RATIO) - 1e-6 else ratio
        out.message = (
            f"{fail} still moves by {change:.3g} m from {lower:.3g} k (more than {LIMIT_PATH_TOL:g} "
            f"m){ctx}; {_finite_advice(most)}"
        )
        return out
    info.solved_law = dataclasses.replace(stiff, unloading_stiffness=ratio * stiff.k)
    out.converged = True
    out.message = f"converged ({head} moves by {change:.2g} m from {lower:.3g} k{ctx})"
    return out


def _finite_advice(ratio: float) -> str:
    """The advice of a k_u = inf result that did not converge: a finite k_u up to ``ratio`` k."""
    return f"use a finite unloading stiffness (at most {ratio:.3g} k)"


def _ratio_key(ratio: float) -> float:
    return round(math.log10(ratio), 6)


def _state_change(disc, u, v) -> float:
    """Largest change [m] of the deflection and of the edge's rise ``w tan φ`` at the
    nodes between the FE dofs ``u`` and ``v``."""
    du = np.asarray(u, float) - np.asarray(v, float)
    w = np.interp(disc.sections.mesh.nodes, disc.arrays.x, disc.arrays.half_width)
    return float(max(np.max(np.abs(du[0::4])), np.max(np.abs(w * du[2::4]))))


#: k_u / k from which the path toward the no-spring-back limit watches the force carried
#: in the unloading window (:class:`_FlatFloorWatch`), and the least ratio of that force
#: over a decade of k_u above which it counts as not vanishing: where the limit law is
#: single-valued the window (width k g / k_u) carries a force that falls about in
#: proportion to it.
FLAT_FLOOR_FROM = 1e5
FLAT_FLOOR_RATIO = 0.28


class _FlatFloorWatch:
    """Watches the path in k_u toward the limit (:func:`_ku_path`'s ``watch``): records
    the solutions from :data:`FLAT_FLOOR_FROM` / 10 k on, and the share of the load
    carried in the unloading window (the finite law's section resultants less the limit
    law's, at the same state and floor, by the solver's Gauss rule). Where that share
    does not vanish as k_u grows, sections lie on their floor across the width (in
    schuss, φ = 0, where a section's penetration is the same across the width) and the
    limit law's floor pressure is set-valued (anywhere in [0, k g] where e = g); its
    single-valued residual then has no root (:meth:`flat`), and the limit is that of the
    finite law's solutions (:func:`_path_limit`).

    Measured on ski A (200 el., the share from 1e4 to 1e5 k): the cases whose limit
    law's Newton converges (edged 1-45°, schuss at 600 N on k = 1.2e7) fall by a factor
    of 0.09-0.19; those where it does not (schuss at 600-1200 N on k = 1e8-3e8, 1° at 1200 N, the
    ski's weight alone on 1e8-3e8) by 0.42-1.0; the 36 edged cases of 15-70°, 600-1800 N
    on k = 4e7-3e8 all still converge.
    """

    def __init__(self, disc, snow, pts, sigma, Fz, straight=False):
        from ..model.constants import GRAVITY

        self.disc, self.law, self.pts, self.sigma = disc, snow, pts, sigma
        self.load = float(Fz) + float(disc.arrays.mass) * GRAVITY
        self.s, self.wc = track_layout(float(np.max(disc.arrays.half_width)), snow.n_tracks, straight)
        self.shares: dict[float, float] = {}  #: by log10 of k_u/k
        self.states: dict[float, tuple] = {}  #: (u, Mx) by log10 of k_u/k

    def share(self, ratio, u) -> float:
        """Share of the load carried in the unloading window at k_u = ratio k."""
        from .groove_laws import gauss_point_reactions

        finite = dataclasses.replace(self.law, unloading_stiffness=ratio * self.law.k)
        args = (self.disc, self.pts, self.s, u, self.sigma)
        f = (
            gauss_point_reactions(finite, *args, wc=self.wc).reaction.f
            - gauss_point_reactions(self.law, *args, wc=self.wc).reaction.f
        )
        return float(np.sum(self.disc.sections.mesh.wg.ravel() * f)) / self.load

    def __call__(self, ratio, res) -> None:
        """After the path's converged step at k_u = ratio k: record it."""
        if ratio < FLAT_FLOOR_FROM / 10.0 * (1 - 1e-9):
            return
        key = _ratio_key(ratio)
        self.states[key] = (res.u, res.Mx)
        if abs(key - round(key)) < 1e-6:  # the shares at whole decades
            self.shares[key] = self.share(ratio, res.u)

    def flat(self) -> str | None:
        """Why the limit law's Newton is not tried (None: it is): the share at the top of
        the path fell by less than :data:`FLAT_FLOOR_RATIO` over the decade before."""
        top = max((r for r in self.shares if r - 1.0 in self.shares), default=None)
        if top is None or top < math.log10(FLAT_FLOOR_FROM) - 1e-6:
            return None
        before, q = self.shares[top - 1.0], self.shares[top]
        if not q > FLAT_FLOOR_RATIO * before:
            return None
        return (
            f"sections lie on their floor across the width, as in schuss, where the limit law's floor "
            f"pressure is set-valued, anywhere in [0, k g], and its single-valued residual has no root: "
            f"the unloading window carries {before:.2%} and {q:.2%} of the load at 1e{top - 1:g} k and "
            f"1e{top:g} k, where a single-valued limit's falls about as 1/k_u"
        )


def ku_path(ratio: float) -> list[float]:
    """The unloading ratios k_u/k of the continuation to ``ratio``: from
    :data:`KU_PATH_FROM` by factors of √10, ending at ``ratio`` itself."""
    out, n = [], 0
    while KU_PATH_FROM * 10.0 ** (n / 2) < ratio * (1 - 1e-12):
        out.append(KU_PATH_FROM * 10.0 ** (n / 2))
        n += 1
    return out + [ratio]


def _ku_path(
    disc, snow, pts, loads, sigma, u, M, info, opts, failed, linear_start=False, watch=None
) -> NewtonResult:
    """The continuation in k_u when the semismooth Newton from the start fails: the
    solutions at the ratios of :func:`ku_path`, each from the last one; a failed step is
    retried from the last two of the path's own solutions extrapolated in 1/k_u
    (:func:`ku_secant`; accepted when its next Newton step is below ``tol``,
    :func:`_next_step_norm`), and then from halfway (in log k_u), up to
    :data:`KU_PATH_HALVINGS` times. From the
    linear start, which is the solution at k_u = k, the first step is halved toward k
    too (``linear_start``); from a warm start it is not. ``watch(ratio, result)`` is
    called after every converged step (:class:`_FlatFloorWatch` records them).

    Measured on ski A: at 1200 N, 45°, from the linear start the Newton stalls at
    k_u >= 1e4 k and the path converges up to 1e6 k in 3-9 iterations a ratio; in
    schuss at 600 N the step 10^2.5 -> 10^3 k needs halving. Under the ski's own weight
    alone (Fz = 0, schuss) the linear solution's afterbody lies shallower than its
    shovel, so at k_u >= 5 k the groove law's first step finds it in the unloading
    window, unsupported: the ski pivots about the shovel's short contact, the Jacobian
    is nearly singular (first step norm 2.2e4) and the Newton stalls; from k_u = √10 k
    (which converges from the linear start) the path reaches 10 k and beyond."""
    tol, max_iter, backend = opts
    res, total, solved = failed, failed.iterations, 0
    last = 1.0 if linear_start else None
    solved_at: list[tuple[float, np.ndarray, float]] = []  # the path's own solutions
    todo = ku_path(snow.unloading_ratio)[::-1]
    while todo:
        r = todo[-1]
        law = dataclasses.replace(snow, unloading_stiffness=r * snow.k)
        nt = GrooveNewton(disc, law, **loads, sigma=sigma, backend=backend, points=pts)
        res = nt.solve(u, M, tol=tol, max_iter=max_iter)
        info.newton_iterations.append(res.iterations)
        total += res.iterations
        if not res.converged and len(solved_at) >= 2:
            up, Mp = ku_secant(solved_at[-2], solved_at[-1], r)
            retry = nt.solve(up, Mp, tol=tol, max_iter=max_iter)
            info.newton_iterations.append(retry.iterations)
            total += retry.iterations
            if retry.converged and _next_step_norm(nt, retry) <= tol:
                res = retry
        if res.converged:
            u, M, last, solved = res.u, res.Mx, r, solved + 1
            solved_at = [*solved_at[-1:], (r, u, M)]
            todo.pop()
            if watch is not None:
                watch(r, res)
        elif last is None or r / last < 10.0 ** (0.5 / 2**KU_PATH_HALVINGS) * (1 + 1e-9):
            res.message = f"continuation in k_u, at k_u = {r:.3g} k: {res.message}"
            break
        else:
            todo.append(math.sqrt(last * r))
    else:
        res.message = f"converged (continuation in k_u over {solved} values)"
    res.iterations = total
    return res


def _next_step_norm(nt: GrooveNewton, res: NewtonResult) -> float:
    """The scaled norm of the Newton step from the converged ``res`` of ``nt`` (one more
    evaluation and factorisation): the a-posteriori check of a solve that started from
    :func:`ku_secant`'s extrapolation. Near the limit the Newton method's test (its last
    step below ``tol``) does not bound the residual: the unloading window's stiffness
    k_u (1e14 Pa/m at 1e6 k) corrects a force of newtons by a step of a nm, which can
    cross the window's kinks. Measured on ski B in schuss (600 N, k = 1e8, 200
    elements): the secant's start at 1e6 k converged in one iteration to a state whose
    residual is 7.5 N and whose next step is 7.3e-3 (the plain path's: 1.9e-6 N, 1.7e-9)."""
    x = np.append(res.u, res.Mx) if nt.free else np.array(res.u, float)
    ev = nt.evaluate(x, trial=False)
    if ev is None:
        return math.inf
    fac, why = nt.factorise(ev)
    if why is not None:
        return math.inf
    return float(nt.step(fac, ev, x)[1])


def ku_secant(
    a: tuple[float, np.ndarray, float], b: tuple[float, np.ndarray, float], ratio: float
) -> tuple[np.ndarray, float]:
    """The start at k_u = ``ratio`` k extrapolated linearly in 1/k_u from the solutions
    ``a = (r_a, u_a, Mx_a)`` and ``b`` at k_u = r_a k and r_b k (:func:`_ku_path`'s retry).

    Where sections ride their floor (in schuss: the afterbody lying on the groove the
    forebody cut, at one depth over 0.2 m), the finite law holds the floor pressure
    ``p`` in the unloading window, ``g - e = (k g - p) / k_u``: as k_u grows at a fixed
    pressure those offsets (tens of nm) shrink as 1/k_u, and the solution at the last
    k_u puts them in the wrong place for the next one (points beyond the new, narrower
    window: unloaded; the Newton step, µm, crosses many windows' kinks and stalls).
    The secant in 1/k_u scales them to the new window (exact where the pressures and
    the loaded points stay the same).

    Parameters
    ----------
    a, b : tuple of (float, ndarray, float)
        Two solutions ``(ratio, u, Mx)``: k_u / k [-], the dofs (SI) and the edging
        moment [N m]; their ratios must differ.
    ratio : float
        k_u / k [-] of the start wanted.

    Returns
    -------
    u : ndarray
        The extrapolated dofs.
    Mx : float
        The extrapolated edging moment [N m].

    Raises
    ------
    ValueError
        When the two ratios are equal (no secant).

    Examples
    --------
    >>> import numpy as np
    >>> state = lambda r: (r, np.array([1.0 + 1.0 / r]), 2.0 / r)  # exact in 1/k_u
    >>> u, M = ku_secant(state(1e4), state(2e4), 4e4)
    >>> round(float(u[0] - 1.0) * 4e4, 9), round(M * 4e4, 9)
    (1.0, 2.0)
    """
    ra, ua, Ma = a
    rb, ub, Mb = b
    if ra == rb:
        raise ValueError(f"ku_secant: the two solutions are at the same k_u / k ({ra:g}); a secant needs two")
    c = (1.0 / ratio - 1.0 / rb) / (1.0 / rb - 1.0 / ra)
    return ub + c * (ub - ua), float(Mb + c * (Mb - Ma))


def _fixed_point(disc, snow, pts, loads, tracks, sigma, u, M, tol, max_iter, floor_tol, max_outer, info):
    """The outer fixed point on the floor (``scheme="fixed-point"``, numpy): the FE
    equilibrium of the local law ``p(e; g^n)`` with the floor of the last iterate."""
    shape = disc.sections.mesh.xg.shape
    s, wc = tracks

    def floor(uu):
        a, t = pts.fields(uu)
        return suffix_argmax(section_penetrations(a, t, pts.half_width, sigma, s, wc))[0][pts.gauss]

    g = floor(u)
    res = NewtonResult(u, M, False, "groove: no outer iteration", 0, [], [])
    total = 0
    for it in range(1, max_outer + 1):
        prob = disc.problem(GaussFloorSnow(snow, s, sigma, g, shape, wc=wc), **loads)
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


def _post(
    snow, disc, u, sigma, s, info, backend: Backend = "auto", pts: FloorPoints | None = None, wc: float = 0.0
):
    """The post-processing law of the solution ``u`` (:class:`PostGrooveSnow`), its floor
    table built when the post-processing first reads the floor (the radius does not)."""
    pts = floor_points(disc) if pts is None else pts
    table = functools.partial(floor_table, pts, s, u, sigma, wc, backend)
    return PostGrooveSnow(snow, disc, table, sigma, s, info, backend, (pts, u), wc=wc)
