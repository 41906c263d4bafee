"""The state of one simulated run (:func:`skicarve.simulate`): the modes, the algebraic
variables at a state (the carve's lateral force, the balance control's edging, the
holding force), the right-hand side, the events and the mode logic.

The carve's lateral force F(L) = L − m v² κ(T(L), φ(L)) + m g sin α cos β = 0 is solved
on its rising branch; where it has no root (a fold) the balance control holds its
edging. See :mod:`skicarve.analyses.simulate` for the model and docs/simulate.md.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass

from ..model.constants import GRAVITY
from ..model.skier import Skier, point_mass_rates
from .controls import BalanceEdging, Control, SineEdging
from .response import EDGING_NODES_DEG, OutsideModel

logger = logging.getLogger(__name__)

#: Below this speed [m/s] the skier has stopped (the direction of motion is lost).
STOP_SPEED = 0.1
#: Largest edging angle [rad] of the simulation (the table's last node).
MAX_EDGING = math.radians(EDGING_NODES_DEG[-1])

#: :attr:`Run.status`: 0 is success; ``message`` has the details.
RUN_STATUS: dict[int, str] = {
    0: "completed",
    1: "the skier stopped",
    2: "outside the ski model (no equilibrium, or a load or edging beyond the model's range)",
    3: "no balanced turn: the balance would need more edging than the model allows",
    4: "the control did not change edges within the time allowed",
    5: "the integrator failed",
    6: "the carve/skid switching did not settle (chattering)",
    7: "the ski turned sideways (skid angle 90°): beyond it the skid law does not hold",
}
COMPLETED, STOPPED, OUTSIDE, NO_BALANCE, NO_EDGE_CHANGE, INTEGRATOR, CHATTER, SIDEWAYS = range(8)


class _Stop(Exception):
    """Ends the run with a status (raised from inside the right-hand side)."""

    def __init__(self, status: int, message: str):
        super().__init__(message)
        self.status = status
        self.message = message


class _NoCarve(_Stop):
    """No carving state exists here (the carve's lateral-force equation has no root in
    the model's range): the edge cannot hold the arc, so the ski skids (a fold)."""

    def __init__(self, message: str):
        super().__init__(NO_BALANCE, message)


@dataclass
class _Mode:
    """The discrete state: turn sign s, skidding or not, the skid's sign σ, turn number,
    and the edging [rad] the balance control holds (``edge_hold``, < 0: none) while it
    skids or after its balanced carve ceased to exist (a fold)."""

    s: int = 1
    skid: bool = False
    sigma: int = 1
    turn: int = 0
    edge_hold: float = -1.0


@dataclass(frozen=True)
class _Algebra:
    """The algebraic variables at one state (what the samples report)."""

    phi: float  # |φ| [rad]
    kappa: float  # ski's carved curvature [1/m]
    L: float  # lateral force towards the turn's centre [N]
    T: float  # load on the ski [N]
    hold: float  # L_hold [N]
    cos_beta: float
    balanced: bool


class _Sim:
    """The right-hand side, the events and the mode logic of one run."""

    def __init__(self, response, skier: Skier, alpha: float, control: Control):
        self.resp = response
        self.skier = skier
        self.alpha = alpha
        self.control = control
        self.m = skier.mass
        self.N = skier.mass * GRAVITY * math.cos(alpha)
        self.G = skier.mass * GRAVITY * math.sin(alpha)  # m g sin α
        self.mode = _Mode()
        #: the most the balance control edges [rad] (the model's top for a rhythm)
        self.max_edging = math.radians(getattr(control, "max_edging_deg", math.degrees(MAX_EDGING)))
        #: the balance control's angulation [rad] (0 for a prescribed rhythm)
        self.angulation = math.radians(getattr(control, "angulation_deg", 0.0))
        self._L_guess = 0.0
        #: the algebraic states evaluated since the mode last changed, by state rounded to
        #: about 1e-12: the integrator's event root-finding re-evaluates an end of a step
        #: through the dense output (equal to rounding), and must see the same values
        self._cache: dict[tuple, _Algebra] = {}
        #: time of the latest right-hand side evaluation (where a model failure happened)
        self.last_t = 0.0
        self.event_names: list[str] = []
        #: |φ| [rad] of the latest state evaluated (the edging a fold or a skid holds)
        self.last_phi = 0.0
        #: the largest lateral force [N] the response table spans
        self.L_max = math.sqrt(max(response.T_max**2 - self.N**2, 0.0))
        #: whether the right-hand side met a state with no carve (since the segment began)
        self.no_carve = False

    # -- the edging and the forces -------------------------------------------------------
    def cos_beta(self, chi: float) -> float:
        return self.mode.s * math.cos(chi)

    def beta(self, chi: float) -> float:
        return chi if self.mode.s > 0 else math.pi - chi

    def _carve_lateral(self, v: float, cb: float, phi: float) -> tuple[float, float, float]:
        """(L, T, κ) of carving at edging φ: the root of F(L) = L − m v² κ(T(L), φ) + m g
        sin α cos β on its rising branch (Newton from the previous root; where that fails,
        :func:`_lower_root`); :class:`_NoCarve` where F has no root (a fold)."""
        mv2, G = self.m * v * v, self.G * cb
        L = self._newton_carve(mv2, G, phi)
        if L is None:

            def f(L):
                return L - mv2 * self.resp.curvature(math.hypot(self.N, L), phi)[0] + G

            L = _lower_root(f, -abs(G) - 1.0, self.L_max, self.N)
            if L is None:
                raise _NoCarve(f"no carved arc at {v:.2f} m/s and edging {math.degrees(phi):.1f}°")
        T = math.hypot(self.N, L)
        kappa = self.resp.curvature(T, phi)[0]
        self._L_guess = L
        return mv2 * kappa - G, T, kappa

    def _newton_carve(self, mv2: float, G: float, phi: float) -> float | None:
        """Newton's method on F(L) from the previous root; None unless it converges to a
        root where F rises (the lower, stable one)."""
        L = self._L_guess
        try:
            for _ in range(30):
                T = math.hypot(self.N, L)
                kappa, dk = self.resp.curvature(T, phi)
                f = L - mv2 * kappa + G
                fp = 1.0 - mv2 * dk * L / T
                if fp <= 0.1:
                    return None
                dL = f / fp
                L -= dL
                if abs(L) > self.L_max:
                    return None
                if abs(dL) <= 1e-13 * (self.N + abs(L)):
                    return L
        except OutsideModel:
            return None
        return None

    def _balance_carve(self, v: float, cb: float) -> tuple[float, float, float, float, bool]:
        """(φ, L, T, κ, balanced) of a balanced carve, tan(φ − ang) = L/N."""
        ang = self.angulation
        mv2, G = self.m * v * v, self.G * cb

        def phi_of(L):
            return min(max(math.atan2(L, self.N) + ang, 0.0), self.max_edging)

        def f(L):
            return L - mv2 * self.resp.curvature(math.hypot(self.N, L), phi_of(L))[0] + G

        L_top = self.N * math.tan(self.max_edging - ang)
        L_start = self.N * math.tan(max(math.radians(1.0) - ang, -ang))
        L = self._secant(f, self._L_guess, L_start, L_top)
        if L is not None:
            self._L_guess = L
            phi = phi_of(L)
            T = math.hypot(self.N, L)
            kappa = self.resp.curvature(T, phi)[0]
            return phi, mv2 * kappa - G, T, kappa, True
        try:
            flat = f(L_start) > 0
        except OutsideModel as exc:
            raise _NoCarve(f"{self._no_balance_message(v)} ({exc})") from None
        if flat:  # gravity alone turns the skier faster than the ski carves: flat ski
            L = -G
            self._L_guess = L_start
            return 0.0, L, math.hypot(self.N, L), 0.0, False
        L = _lower_root(f, L_start, min(L_top, self.L_max), self.N)
        if L is None:
            raise _NoCarve(self._no_balance_message(v))
        self._L_guess = L
        phi = phi_of(L)
        T = math.hypot(self.N, L)
        kappa = self.resp.curvature(T, phi)[0]
        return phi, mv2 * kappa - G, T, kappa, True

    def _secant(self, f, L0: float, lo: float, hi: float) -> float | None:
        """The root of f near the previous one L0 by the secant method, or None (then the
        bracketing search decides): only a root where f rises (the lower, stable branch
        of the balance) inside (lo, hi), to 1e-12 N relative to N."""
        if not lo < L0 < hi:
            return None
        tol = 1e-12 * self.N
        x0, x1 = L0, L0 + 1e-6 * self.N
        try:
            f0, f1 = f(x0), f(x1)
            for _ in range(12):
                if f1 == f0:
                    return None
                slope = (f1 - f0) / (x1 - x0)
                if slope <= 0.0:
                    return None
                x2 = x1 - f1 / slope
                if not lo < x2 < hi:
                    return None
                if abs(x2 - x1) <= tol:
                    return x2
                x0, f0, x1, f1 = x1, f1, x2, f(x2)
        except OutsideModel:
            return None
        return None

    def _no_balance_message(self, v: float) -> str:
        return (
            f"no balanced carved turn at {v:.2f} m/s: the edging would pass "
            f"{math.degrees(self.max_edging):g}° (carving is impossible at this speed)"
        )

    def _balance_skid(self, sigma: int) -> float:
        """|φ| of a balanced skid: φ = ang + atan(σ L_hold(φ) / N), clamped at 0."""
        ang = self.angulation

        def g(phi):
            return phi - ang - math.atan2(sigma * self.resp.hold(phi), self.N)

        if g(0.0) >= 0.0:
            return 0.0
        if g(self.max_edging) <= 0.0:
            return self.max_edging
        from scipy.optimize import brentq

        return brentq(g, 0.0, self.max_edging, xtol=1e-13)

    def algebra(self, t: float, y) -> _Algebra:
        m = self.mode
        key = (
            round(t, 12),
            round(y[2], 11),
            round(y[3], 12),
            round(y[4], 12),
            m.s,
            m.skid,
            m.sigma,
            m.edge_hold,
        )
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        v, chi = max(y[2], 0.5 * STOP_SPEED), y[3]
        cb = self.cos_beta(chi)
        balanced = True
        if self.mode.skid:
            if isinstance(self.control, SineEdging):
                phi = abs(self.control.edging(t))
            else:
                phi = min(self._balance_skid(self.mode.sigma), self.mode.edge_hold)
                balanced = False
            hold = self.resp.hold(phi)
            L = self.mode.sigma * hold
            T = math.hypot(self.N, L)
            kappa = self.resp.curvature(T, phi)[0]
        else:
            if isinstance(self.control, SineEdging):
                phi = abs(self.control.edging(t))
                L, T, kappa = self._carve_lateral(v, cb, phi)
            elif self.mode.edge_hold >= 0.0:  # past a fold: the edging reached is held
                phi, balanced = self.mode.edge_hold, False
                L, T, kappa = self._carve_lateral(v, cb, phi)
            else:
                phi, L, T, kappa, balanced = self._balance_carve(v, cb)
            hold = self.resp.hold(phi)
        out = _Algebra(phi, kappa, L, T, hold, cb, balanced)
        if len(self._cache) > 512:
            self._cache.clear()
        self._cache[key] = out
        self.last_phi = phi
        return out

    # -- the ODE ---------------------------------------------------------------------------
    def rhs(self, t: float, y) -> list[float]:
        self.last_t = t
        # a trial state of the integrator may pass below the stop speed (the stop event
        # ends the run before an accepted one does): keep 1/v finite there
        if not math.isfinite(y[2] + y[3] + y[4]):  # a stage after a rejected one (below)
            return [math.nan] * 8
        v, chi, delta = max(y[2], 0.5 * STOP_SPEED), y[3], y[4]
        try:
            a = self.algebra(t, y)
        except _NoCarve:
            if self.mode.skid:
                raise
            # no carve at this trial state: the integrator rejects the step and shrinks it,
            # so the segment ends (status -1) at the last state that carves (a fold)
            self.no_carve = True
            return [math.nan] * 8
        r = point_mass_rates(self.skier, self.alpha, v, chi, a.cos_beta, delta, a.kappa, a.L, a.T)
        ddelta = r.ddelta if self.mode.skid else 0.0
        return [
            v * math.cos(chi),
            v * math.sin(chi),
            r.dv,
            self.mode.s * r.dxi,
            ddelta,
            r.p_friction,
            r.p_drag,
            r.p_skid,
        ]

    def events(self) -> list[Callable]:
        def stop(t, y):
            return y[2] - STOP_SPEED

        stop.terminal, stop.direction = True, -1  # type: ignore[attr-defined]
        evs: list[Callable] = [stop]
        if self.mode.skid:

            def grip(t, y):
                return y[4]

            grip.terminal, grip.direction = True, -self.mode.sigma  # type: ignore[attr-defined]

            def sideways(t, y):  # past 90° the ski slides backwards: L v sin δ would feed energy
                return 0.5 * math.pi - abs(y[4])

            sideways.terminal, sideways.direction = True, -1  # type: ignore[attr-defined]
            evs += [grip, sideways]
        else:

            def slip(t, y):
                try:
                    a = self.algebra(t, y)
                except _NoCarve:  # no carve here (past a fold): the snow cannot hold it
                    return -1.0
                return a.hold - abs(a.L) + self.margin(a.hold)

            slip.terminal, slip.direction = True, -1  # type: ignore[attr-defined]
            evs.append(slip)
        if isinstance(self.control, BalanceEdging):
            b_switch = math.radians(self.control.switch_traverse_deg)

            def switch(t, y):
                return self.beta(y[3]) - b_switch

            switch.terminal, switch.direction = True, 1  # type: ignore[attr-defined]
            evs.append(switch)
        #: the names of the current segment's events, by index (what the loop reads)
        self.event_names = [e.__name__ for e in evs]
        return evs

    def margin(self, hold: float) -> float:
        """How far [N] |L| may pass L_hold before the snow gives: a round-off margin, so
        that an event located on the wrong side by the root finder does not chatter."""
        return 1e-9 * (self.N + hold)

    def settle_mode(self, t: float, y) -> None:
        """After an event: carve if the snow holds (δ = 0), else skid on the side of L."""
        mode = self.mode
        if mode.skid and abs(y[4]) > 1e-12:
            mode.sigma = 1 if y[4] > 0 else -1
            return
        y[4] = 0.0
        mode.skid = False
        held, mode.edge_hold = mode.edge_hold, -1.0
        self._cache = {}
        try:
            a = self.algebra(t, y)
        except _NoCarve:
            if isinstance(self.control, SineEdging):
                self.start_skid(t, y, 1)
                return
            # no balanced carve: the edging reached is held (the one held before, or now)
            mode.edge_hold = held if held >= 0.0 else self.last_phi
            self._carve_or_skid(t, y)
            return
        self._skid_if_beyond_hold(t, y, a)

    def _carve_or_skid(self, t: float, y) -> None:
        """Carve at the mode's edging if a carve exists and the snow holds it, else skid."""
        self._cache = {}
        try:
            a = self.algebra(t, y)
        except _NoCarve:
            self.start_skid(t, y, 1)
            return
        self._skid_if_beyond_hold(t, y, a)

    def _skid_if_beyond_hold(self, t: float, y, a: _Algebra) -> None:
        """Skid on the side of L where the carve's |L| passes the holding force."""
        if abs(a.L) > a.hold + 0.5 * self.margin(a.hold):
            self.start_skid(t, y, 1 if a.L > 0 else -1)
        self._cache = {}

    def fold(self, t: float, y) -> None:
        """At a fold (no carving state beyond t): a prescribed edging skids; the balance
        control holds the edging it has reached and carves or skids with it."""
        if isinstance(self.control, SineEdging) or self.mode.edge_hold >= 0.0:
            self.start_skid(t, y, 1)
            return
        self._cache = {}
        try:
            self.mode.edge_hold = self.algebra(t, y).phi
        except _NoCarve:
            self.mode.edge_hold = self.last_phi
        self._carve_or_skid(t, y)

    def slip(self, t: float, y) -> None:
        """The carve's lateral force reached what the snow holds: skid on the side of L
        (or, where no carve exists any more, as at a fold)."""
        try:
            a = self.algebra(t, y)
        except _NoCarve:
            self.fold(t, y)
            return
        self.start_skid(t, y, 1 if a.L > 0 else -1)

    def start_skid(self, t: float, y, sigma: int) -> None:
        """Switch to skidding on the side σ; the balance control holds its edging."""
        mode = self.mode
        if not isinstance(self.control, SineEdging) and mode.edge_hold < 0.0:
            mode.edge_hold = self.last_phi
        mode.skid, mode.sigma = True, sigma
        self._cache = {}
        logger.debug(
            "t = %.3f s: the ski skids (σ = %+d, edging held %.1f°)", t, sigma, math.degrees(mode.edge_hold)
        )


def _lower_root(f: Callable[[float], float], lo: float, hi: float, scale: float) -> float | None:
    """The lowest root of f in (lo, hi) given f(lo) < 0, or None where f stays negative.

    Deterministic (it does not depend on a previous root), so that every evaluation of
    one state agrees on whether a carve exists there: f's largest value on [lo, hi] by
    bounded Brent minimisation of −f (f = L − m v² κ + … is concave on the carving
    branches met here), then Brent's root between lo and the maximum. ``scale`` [N]
    sets the tolerances (1e-9 and 1e-12 of it). A load outside the ski model counts as
    f = −1000 scale (no carve there)."""
    from scipy.optimize import brentq, minimize_scalar  # deferred: not needed at start-up

    def safe(L: float) -> float:
        try:
            return f(L)
        except OutsideModel:
            return -1e3 * scale

    best = minimize_scalar(
        lambda L: -safe(L), bounds=(lo, hi), method="bounded", options={"xatol": 1e-9 * scale}
    )
    if -best.fun <= 0.0:
        return None
    return float(brentq(safe, lo, best.x, xtol=1e-12 * scale, rtol=1e-14))
