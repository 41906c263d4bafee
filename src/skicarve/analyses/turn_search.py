"""The radius search of the carved turn (docs/model.md §5; Section 2 of [1]_).

:class:`_TurnModel` maps a trial radius r to the loads, the ski's equilibrium
under them and the radius r_model the ski then carves; :func:`_find_radius` looks
for ``r_model(r) − r = 0`` with the root finders here: the secant on the
effective sidecut radius, the safeguarded secant with bracketing in r (each
equilibrium warm-started from the previous ones), or the paper's plain
fixed-point iteration (``method="fixed-point"``).

References
----------
.. [1] P. Kaps, M. Mössner, W. Nachbauer, R. Stenberg, "Pressure distribution
   under a ski during carved turns", Science and Skiing II, 2001.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, replace
from typing import Literal, NamedTuple

import numpy as np

from .._errors import NoCarvedTurnError
from ..model import dynamics
from ..model.constants import GRAVITY
from ..model.groove import GrooveSnow
from .drivers import shifted_start
from .equilibrium import Solved, extrapolated_state, trial_solver
from .result import OUTSIDE_MODEL, Equilibrium, _State, outside_model_message
from .turn_groove import groove_search
from .turn_memory import LineMemory, Sample, memory_search, nearest_pair, quadratic_state, third
from .turn_result import CONVERGED, EQUILIBRIUM_FAILED, RADIUS_NOT_CONVERGED

logger = logging.getLogger(__name__)

#: Largest edging angle [deg] the turn search will try (the solver is robust to 89°,
#: the physics of a ski on its side is not).
MAX_EDGING_DEG = 85.0

#: The radius searches of :func:`skicarve.carved_turn`.
TurnMethod = Literal["secant", "fixed-point"]

#: What the radius searches return when there is no equilibrium turn (raised as
#: NoCarvedTurnError by carved_turn, never a Turn status).
_NO_TURN = -1


#: The Newton tolerance of the equilibria of :func:`skicarve.equilibrium` (scaled step).
FULL_TOL = 1e-7
#: The Newton tolerance of a trial far from the root: the iterate returned is the one
#: after the simplified correction below it, about as far from the solution as the next
#: correction (quadratic convergence: 1e-9-1e-7 in the scaled norm, 1e-12-1e-10 m), so
#: its r_model is accurate to far below the |g| that such a trial sees.
TRIAL_TOL = 1e-2
#: A trial is solved to TRIAL_TOL when the previous one was further than this (relative)
#: from the root.
LOOSE_ABOVE = 1e-2
#: The tolerance of the first trial of a search without samples (from the default start,
#: typically 5-17 % from the root: its iterate after the simplified correction below 0.1
#: is within about 1e-4 of the solution, 1e-7 m).
FIRST_TOL = 1e-1


class _Found(NamedTuple):
    """The outcome of a radius search: r (None on failure), the last equilibrium, a
    status (:data:`TURN_STATUS`, or _NO_TURN) and the message."""

    radius: float | None
    solved: Solved
    status: int
    message: str


class _TurnModel:
    """r ↦ loads ↦ equilibrium ↦ r_model, with warm starts."""

    def __init__(
        self, ski, snow, mass, speed, alpha, beta, ang, eq_kw, warm, memory: LineMemory | None = None
    ) -> None:
        self.ski, self.snow = ski, snow
        self.mass, self.speed, self.alpha, self.beta, self.ang = mass, speed, alpha, beta, ang
        self.N = float(dynamics.normal_force(mass, alpha))
        # L = m v²/r - m g sin α cos β (dynamics.lateral_force, in its order of operations)
        self._mv2 = float(np.asarray(mass) * np.asarray(speed) ** 2)
        self._g_lat = float(np.asarray(mass) * GRAVITY * np.sin(alpha) * np.cos(beta))
        self.eq_kw = eq_kw
        self._solve = trial_solver(ski, snow, **eq_kw)  # (checked and discretised once)
        # the mesh of the trials, for shifted starts (the linear and yielding laws: those the
        # default start is made for)
        self._disc = getattr(self._solve, "disc", None) if snow.kernel_parameters() is not None else None
        self.last: Equilibrium | Solved | None = warm
        #: ``(φ, r_model, Solved)`` of the converged trials: this turn's, and with a
        #: :class:`LineMemory` those of the line's earlier turns
        self.solved: list[Sample] = []
        if memory is not None:
            key = (self.N, float(ang), getattr(self._solve, "disc", None), snow, eq_kw.get("backend"))
            self.solved = memory.bind(key)
        self.calls = 0
        self._quad: tuple[float, ...] | None = None
        self.history: list[tuple[float, float | None]] = []
        #: |r_model − r| / r of the latest solved trial (None before the first)
        self.last_g: float | None = None
        #: a trial within this relative |g| of the root is solved to the full tolerance
        #: (the radius searches set it to 10 rtol)
        self.refine_below = 1e-5
        #: ids of the solved trials of :data:`TRIAL_TOL` (refined by :meth:`final`)
        self._loose: set[int] = set()

    def loads(self, r):
        """``(L, T, φ)`` at the radius r: :func:`~skicarve.model.dynamics.lateral_force`,
        ``total_force`` and ``edging_angle`` (plus the angulation), the same operations on
        floats (the two terms of L computed once per turn)."""
        L = self._mv2 / r - self._g_lat
        return L, float(np.hypot(self.N, L)), float(np.arctan2(L, self.N)) + self.ang

    def skiing_radius(self, Rp: float) -> float | None:
        """r of the skiing equation (Eq. 12) with the sidecut radius R' [m], or None where
        :func:`~skicarve.model.dynamics.skiing_equation_radius` finds no carved turn (its
        operations on floats, the coefficients that do not depend on R' computed once)."""
        q = self._quad
        if q is None:
            qa, qb, _ = dynamics._quadratic(1.0, self.speed, self.alpha, self.beta)
            ca = np.cos(self.alpha)
            v2g = np.asarray(self.speed) ** 2 / GRAVITY
            q = self._quad = (float(qa), float(qb), float(v2g**2), float(ca**2))
        A, B, v4, ca2 = q
        C = v4 - Rp**2 * ca2
        disc = B * B / 4.0 - A * C
        if disc < 0:
            return None
        r = (-B / 2.0 + math.sqrt(disc)) / A
        if r <= 0 or self._mv2 / r - self._g_lat < 0:
            return None
        return r

    def phi(self, r: float) -> float:
        """φ [rad] at the radius r (as :meth:`loads`)."""
        return math.atan2(self._mv2 / r - self._g_lat, self.N) + self.ang

    def radius_at(self, phi: float) -> float:
        """The radius r [m] whose loads edge the ski to φ [rad] (the inverse of :meth:`phi`;
        inf or negative where no positive radius does)."""
        lat = self.N * math.tan(phi - self.ang) + self._g_lat
        return self._mv2 / lat if lat > 0 else math.inf

    def r_min(self):
        """Radius at which φ reaches MAX_EDGING_DEG."""
        t = math.tan(math.radians(MAX_EDGING_DEG) - self.ang)
        denom = self.N * t + self.mass * GRAVITY * math.sin(self.alpha) * math.cos(self.beta)
        return self.mass * self.speed**2 / denom

    def __call__(self, r, start: _State | None = None) -> tuple[float | None, Solved]:
        """r_model(r), from an equilibrium without its full post-processing (only the
        turn radius is needed; the final one is post-processed by carved_turn).
        ``start``: the state to start from, solved to the full tolerance (else the start
        comes from the solutions nearest in φ)."""
        L, T, phi = self.loads(r)
        last = self.last
        warm: Equilibrium | Solved | _State | None = last
        pair = nearest_pair(self.solved, phi)
        if start is not None:
            warm = start
        elif pair is not None:
            # inter- or extrapolate the state linearly in φ from the two solutions nearest
            # in φ (in a radius search the two latest ones)
            (p1, _, s1), (p2, _, s2) = pair
            warm = extrapolated_state(s1, s2, (phi - p1) / (p2 - p1))
            far = third(self.solved, phi, p1, p2, s1)
            if far is not None:
                warm = quadratic_state(far, (p1, s1), (p2, s2), phi)
        elif last is not None and self._disc is not None and _on_mesh(last, self._disc):
            # one solution at another load: shifted by the change of the default start
            warm = shifted_start(self._disc, self.snow, last, T, phi)
        if start is not None:
            tol = FULL_TOL
        elif not self.solved:  # the first trial of a search without samples
            tol = FIRST_TOL if self.last_g is None else TRIAL_TOL
        else:
            tol = TRIAL_TOL if (self.last_g or 0.0) > LOOSE_ABOVE else FULL_TOL
        loose = tol > FULL_TOL
        eq = self._trial(T, phi, warm, tol)
        rm = eq.turn_radius if eq.converged else None
        if loose and rm is not None and abs(rm - r) <= self.refine_below * r:
            # near the root: its r_model to the full tolerance (the search may accept it)
            eq = self._trial(T, phi, eq, FULL_TOL)
            rm, loose = (eq.turn_radius if eq.converged else None), False
        self.calls += 1
        if eq.converged:
            self.last = eq
            self.solved.append((phi, rm, eq))
            if loose:
                self._loose.add(id(eq))
        if rm is not None:
            self.last_g = abs(rm - r) / r
        self.history.append((r, rm))
        return rm, eq

    def _trial(self, T: float, phi: float, warm, tol: float) -> Solved:
        """The equilibrium under ``(T, φ)`` from ``warm`` to the Newton tolerance ``tol``
        (outside the model when it sinks too deep)."""
        eq = self._solve(T, math.degrees(phi), warm, tol)
        if eq.converged and not eq.inside_model:
            eq = replace(eq, status=OUTSIDE_MODEL, message=outside_model_message(eq.depth))
        return eq

    def final(self, eq: Solved) -> Solved:
        """``eq``, re-solved to the full tolerance if it is a trial solved loosely."""
        if id(eq) not in self._loose or not eq.converged:
            return eq
        self._loose.discard(id(eq))
        phi = next(p for p, _, s in self.solved if s is eq)
        return self._trial(float(eq.Fz), phi, eq, FULL_TOL)


def _on_mesh(sol: Equilibrium | Solved, disc) -> bool:
    """Whether the solution ``sol`` lives on the mesh of ``disc`` (the same nodes)."""
    state = sol.state
    return state is not None and state.nodes is disc.mesh.nodes


@dataclass
class _Bracket:
    """What the safeguarded secant knows about g(r) = r_model(r) − r: g(a) > 0 > g(b) once
    seen, and the largest r whose equilibrium failed (with why), which bounds the search
    from below."""

    r_lo: float
    a: float | None = None
    b: float | None = None
    failed: tuple[float, str] | None = None
    #: failures within FOLD_GAP of b (the search pressing against the end of the branch)
    at_fold: int = 0

    def record(self, x: float, g: float) -> None:
        if g > 0:
            self.a = x
        else:
            self.b = x

    def floor(self) -> float:
        """The smallest r worth trying: r_min, or above the largest failed r."""
        return self.r_lo if self.failed is None else max(self.r_lo, self.failed[0])


def _tighter_than_loaded(r: float, why: str) -> str:
    return (
        f"no equilibrium turn: the ski carves tighter than the assumed radius down to "
        f"r = {r:.4g} m, and below it the equilibrium fails ({why})"
    )


#: Relative gap below the smallest solved r with g < 0 within which a failed equilibrium
#: means the search has reached the end of the solution branch (a fold).
FOLD_GAP = 1e-4


def _after_failure(br: _Bracket, x: float, x_prev: float, eq: Solved, last_eq: Solved) -> float | _Found:
    """The next r after a failed equilibrium at x (too much edging), or the end.

    When the equilibria fail just below b (within :data:`FOLD_GAP`) where the ski still
    carves tighter than loaded, the solution branch ends there: without a g > 0 seen the
    root lies beyond it (no turn); with one (on the far side of the failures, another
    branch) the search stops the second time it fails there, not converged: its steps
    from b only ever return to the gap (each failure costs the equilibrium's whole
    fallback sequence, a load ramp included).
    """
    if br.failed is None or x > br.failed[0]:
        br.failed = (x, eq.message)
    if br.b is not None and br.b - x < FOLD_GAP * br.b:
        if br.a is None:
            return _Found(None, last_eq, _NO_TURN, _tighter_than_loaded(br.b, eq.message))
        br.at_fold += 1
        if br.at_fold >= 2:
            return _Found(None, last_eq, RADIUS_NOT_CONVERGED, _stuck_at_fold(br, x, eq.message))
    return 0.5 * (x + (br.b if br.b is not None else x_prev))


def _stuck_at_fold(br: _Bracket, x: float, why: str) -> str:
    return (
        f"no convergence of the turn radius: the ski carves tighter than loaded down to "
        f"r = {br.b:.6g} m, just below it (r = {x:.6g} m) the equilibrium fails ({why}), and "
        f"the radius where it carves wider (r = {br.a:.4g} m) lies beyond the failures"
    )


def _safeguard(br: _Bracket, x: float, x_new: float, rm: float, last_eq: Solved) -> float | _Found:
    """Keep the secant step x → x_new inside what is known of the root, or end the search
    when the root would lie below where the equilibrium exists."""
    if br.a is not None and br.b is not None:
        lo, hi = min(br.a, br.b), max(br.a, br.b)
        if not (lo < x_new < hi):
            x_new = 0.5 * (br.a + br.b)  # bisection safeguard (Illinois would also do)
        return x_new
    if br.a is not None:  # only g > 0 seen: root at larger r
        if not np.isfinite(x_new) or x_new <= x:
            x_new = rm  # fixed-point step, rm > x
        return x_new
    # only g < 0 seen: the root lies at smaller r
    if not np.isfinite(x_new) or x_new >= x:  # secant points the wrong way (g not
        x_new = rm  # monotonic here): take a fixed-point step, rm < x
    floor = br.floor()
    if x_new > floor:
        return x_new
    if x - floor >= 1e-4 * x:
        return 0.5 * (x + floor)
    if br.failed is not None and br.failed[0] > br.r_lo:
        return _Found(None, last_eq, _NO_TURN, _tighter_than_loaded(x, br.failed[1]))
    return _Found(
        None,
        last_eq,
        _NO_TURN,
        "no equilibrium turn: even at the largest edging angle "
        f"({MAX_EDGING_DEG:g}°) the ski carves tighter than the radius it was loaded for",
    )


def _secant_root(model: _TurnModel, r0: float, rtol: float, max_iter: int) -> _Found:
    """Safeguarded secant/bisection for g(r) = r_model(r) − r on (r_min, r0]."""
    br = _Bracket(model.r_min())
    rm, eq = model(r0)
    if rm is None:
        return _Found(None, eq, EQUILIBRIUM_FAILED, f"equilibrium failed at the start radius: {eq.message}")
    g0 = rm - r0
    if abs(g0) <= rtol * r0:
        return _Found(r0, eq, CONVERGED, "converged")
    br.record(r0, g0)
    x_prev, g_prev = r0, g0
    x = max(rm, 0.5 * (br.r_lo + r0)) if g0 < 0 else rm  # first step: a fixed-point step
    last_eq = eq
    for _ in range(max_iter):
        rm, eq = model(x)
        step: float | _Found
        if rm is None:
            step = _after_failure(br, x, x_prev, eq, last_eq)
        else:
            last_eq = eq
            g = rm - x
            if abs(g) <= rtol * x:
                return _Found(x, eq, CONVERGED, "converged")
            br.record(x, g)
            x_new = x - g * (x - x_prev) / (g - g_prev) if g != g_prev else 0.5 * x  # secant
            x_prev, g_prev = x, g
            step = _safeguard(br, x, x_new, rm, last_eq)
        if isinstance(step, _Found):
            return step
        x = step
    msg = f"no convergence of the turn radius in {max_iter} iterations"
    if br.failed is not None:
        msg += f"; the equilibrium fails at r = {br.failed[0]:.4g} m: {br.failed[1]}"
    return _Found(None, last_eq, RADIUS_NOT_CONVERGED, msg)


def _effective_radius_root(
    model: _TurnModel, R: float, rtol: float, max_iter: int, start: float | None = None
):
    """Secant on the effective sidecut radius R' of the loaded ski on this snow.

    For a trial R' the skiing equation gives r = S(R') (Eq. 12 with R'), the
    equilibrium at r gives r_model, and ``F(R') = r_model / cos φ_dyn(r)`` is the
    sidecut radius that would make Howe's hard-snow relation exact for this ski,
    load and snow (φ_dyn = atan(L/N), without angulation, so that the fixed point
    ``F(R') = R'`` is ``r_model(r) = R' cos φ_dyn(r) = r``). F depends only weakly
    on R' (a contraction of about 0.2 in the paper's cases), so a secant on
    ``F(R') − R'`` from R' = R converges in 3–4 equilibria, against 5–6 for the
    secant in r and 15–28 for the paper's fixed point in r.

    ``start``: the first R' (default R); a neighbouring turn's effective radius
    makes a sweep along the turn converge in 2–3 equilibria.

    Returns a converged :class:`_Found`, or ``None`` when a step leaves the domain (no
    root of the skiing equation, too much edging, a failed equilibrium); the caller
    then falls back to the safeguarded secant in r.
    """

    def F(Rp):
        r = model.skiing_radius(Rp)
        if r is None:
            return None
        L, _, phi = model.loads(r)
        if math.degrees(phi) > MAX_EDGING_DEG:
            return None
        rm, eq = model(r)
        if rm is None:
            return None
        phi_dyn = float(np.arctan2(L, model.N))  # (dynamics.edging_angle)
        return rm / math.cos(phi_dyn), r, rm, eq

    def done(fx):
        return abs(fx[2] - fx[1]) <= rtol * fx[1]

    x0 = R if start is None else start
    f0 = F(x0)
    if f0 is None:
        return None
    if done(f0):
        return _Found(f0[1], f0[3], CONVERGED, "converged")
    x1 = f0[0]  # first step: the fixed point
    for _ in range(max_iter):
        f1 = F(x1)
        if f1 is None:
            return None
        if done(f1):
            return _Found(f1[1], f1[3], CONVERGED, "converged")
        h0, h1 = f0[0] - x0, f1[0] - x1
        x2 = x1 - h1 * (x1 - x0) / (h1 - h0) if h1 != h0 else f1[0]
        if not (0.2 * R < x2 < 5.0 * R):
            return None
        x0, f0, x1 = x1, f1, x2
    return None


def _fixed_point(model: _TurnModel, r0: float, rtol: float, max_iter: int) -> _Found:
    """The paper's iteration r ← r_model(r)."""
    r = r0
    eq = None
    for _ in range(max_iter):
        rm, eq = model(r)
        if rm is None:
            return _Found(None, eq, EQUILIBRIUM_FAILED, f"equilibrium failed: {eq.message}")
        if abs(rm - r) <= rtol * r:
            return _Found(rm, eq, CONVERGED, "converged")
        r = rm
    assert eq is not None  # max_iter >= 1
    return _Found(None, eq, RADIUS_NOT_CONVERGED, f"fixed point did not converge in {max_iter} iterations")


def _check_edging(model: _TurnModel, R: float, r_seq: float) -> None:
    """NoCarvedTurnError when the skiing equation's turn already needs more edging than
    MAX_EDGING_DEG."""
    _, _, phi0 = model.loads(r_seq)
    if math.degrees(phi0) > MAX_EDGING_DEG:
        raise NoCarvedTurnError(
            f"the edging angle would be {math.degrees(phi0):.1f}°, more than the "
            f"{MAX_EDGING_DEG:g}° a carved turn may have",
            speed_limit=float(dynamics.carving_speed_limit(R, model.alpha, model.beta)),
            reason="edging-angle",
        )


def _find_radius(
    model: _TurnModel,
    method: TurnMethod,
    R: float,
    r_seq: float,
    rtol: float,
    max_iter: int,
    start_R: float | None,
) -> _Found:
    """The radius search of ``method``: for "secant", the secant on the effective radius,
    falling back to the safeguarded secant in r."""
    model.refine_below = 10.0 * rtol
    if method == "fixed-point":
        return _fixed_point(model, r_seq, rtol, max_iter)
    found = None
    if isinstance(model.snow, GrooveSnow):
        hit = groove_search(model, r_seq, rtol, start_R)
        if hit is not None:
            found = _Found(hit[0], hit[1], CONVERGED, "converged")
        else:
            logger.info("coupled radius search of the groove law did not converge; secant")
    if found is None and len(model.solved) >= 2:  # (samples of earlier turns of a line)
        guess = r_seq if start_R is None else model.skiing_radius(start_R)
        hit = memory_search(model, r_seq if guess is None else guess, rtol)
        if hit is not None:
            found = _Found(hit[0], hit[1], CONVERGED, "converged")
        else:
            logger.info("radius search from the line's equilibria did not converge; secant")
    if found is None:
        found = _effective_radius_root(model, R, rtol, 12, start=start_R)
    if found is None:
        logger.info("effective-radius secant left its domain; safeguarded secant in r")
        found = _secant_root(model, r_seq, rtol, max_iter)
    return found
