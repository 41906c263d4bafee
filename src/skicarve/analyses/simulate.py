"""The dynamic simulation of consecutive turns, carved and skidded (issue 16).

:func:`simulate` integrates the point-mass skier of :mod:`skicarve.model.skier` on a
plane slope with scipy's ``solve_ivp`` (DOP853, events for the edge changes, the
carve/skid switches and the stop). At every instant the ski is the quasi-static
equilibrium of :func:`skicarve.equilibrium` under the load T and the edging φ of that
instant (through :mod:`skicarve.analyses.response`): the curvature it carves, the
pressure under it and the lateral force the snow holds. The energy dissipated by
friction, drag and skidding are three more states of the ODE, so the energy balance of a
run is a check of the integration, not an assumption.

The hybrid system has two modes:

* **carving** (δ = 0): the path's curvature is the ski's carved curvature κ(T, φ), and
  the lateral force is what that path needs, ``L = m v² κ − m g sin α cos β`` (solved
  with T = sqrt(N² + L²) by Newton's method, as κ depends on the load);
* **skidding**: ``L = ±L_hold(φ)``, the largest lateral force the snow holds
  (:func:`skicarve.model.skier.skid_lateral_force`), and the skid angle δ evolves.

The snow holds while ``|L| ≤ L_hold``: ``L_hold`` is the largest lateral force within
the snow's lateral capacity at that equilibrium (by default the edge's shear capacity)
and, where there is no capacity (or with ``yield_check=True``), for which the elastic
maximum pressure stays within the snow's yield pressure (the paper's criterion, as in
:func:`skicarve.carving_limit`).

Under :class:`~skicarve.BalanceEdging` the balanced carve can cease to exist (a fold:
the carved arc tightens faster with the load than the lean follows); the skier then
holds the edging reached until the edge change. The fold is located where the
integrator's steps shrink onto the first state without a carve (the right-hand side
returns NaN there, so the step is rejected); whether a carve exists at a state is
decided without reference to earlier roots (:func:`_lower_root`).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np

from .._errors import InputError, check_finite_range, check_int
from ..model.constants import GRAVITY
from ..model.ski import Ski
from ..model.skier import Skier, point_mass_rates
from ..model.snow import LinearSnow, SnowLaw
from ..solvers.backend import Backend, check_backend
from .controls import BalanceEdging, Control, SineEdging
from .response import EDGING_NODES_DEG, Capacity, OutsideModel, make_response
from .result import Equilibrium
from .run import Run, summarise_turns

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
}
COMPLETED, STOPPED, OUTSIDE, NO_BALANCE, NO_EDGE_CHANGE, INTEGRATOR, CHATTER = range(7)

Response = Literal["table", "direct"]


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
            evs.append(grip)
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
            self._cache = {}
            try:
                a = self.algebra(t, y)
            except _NoCarve:
                self.start_skid(t, y, 1)
                return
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
        self._cache = {}
        try:
            a = self.algebra(t, y)
        except _NoCarve:
            self.start_skid(t, y, 1)
            return
        if abs(a.L) > a.hold + 0.5 * self.margin(a.hold):
            self.start_skid(t, y, 1 if a.L > 0 else -1)
        self._cache = {}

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


def _validate(ski, snow, skier, slope_deg, start_speed, start_heading_deg, control, n_turns, duration):
    if not isinstance(ski, Ski):
        raise InputError("ski", f"expected a skicarve.Ski, got {type(ski).__name__}")
    if not isinstance(snow, SnowLaw):
        raise InputError("snow", f"expected a snow law, got {type(snow).__name__}")
    if not isinstance(skier, Skier):
        raise InputError("skier", f"expected a skicarve.Skier, got {type(skier).__name__}")
    if not isinstance(control, (SineEdging, BalanceEdging)):
        raise InputError("control", f"expected SineEdging or BalanceEdging, got {type(control).__name__}")
    slope_deg = check_finite_range("slope_deg", slope_deg, 0.0, 60.0, "deg")
    start_speed = check_finite_range("start_speed", start_speed, STOP_SPEED, 60.0, "m/s", lo_open=True)
    start_heading_deg = check_finite_range("start_heading_deg", start_heading_deg, 0.0, 180.0, "deg")
    if (n_turns is None) == (duration is None):
        raise InputError("n_turns", "give exactly one of n_turns and duration")
    if n_turns is not None:
        n_turns = check_int("n_turns", n_turns, 1, 1000)
        if isinstance(control, SineEdging) and control.amplitude_deg == 0.0:
            raise InputError(
                "n_turns", "SineEdging with amplitude 0 never changes edges (a straight run): give a duration"
            )
    if duration is not None:
        duration = check_finite_range("duration", duration, 0.0, 3600.0, "s", lo_open=True)
    return slope_deg, start_speed, start_heading_deg, n_turns, duration


def simulate(
    ski: Ski,
    snow: SnowLaw | None = None,
    skier: Skier | None = None,
    *,
    slope_deg: float,
    start_speed: float,
    start_heading_deg: float = 30.0,
    control: Control | None = None,
    n_turns: int | None = None,
    duration: float | None = None,
    max_turn_duration: float = 30.0,
    capacity: Capacity | Literal["auto", "none"] = "auto",
    yield_check: bool | Literal["auto"] = "auto",
    response: Response = "table",
    rtol: float = 1e-6,
    sample_rate: float = 50.0,
    n_elements: int = 200,
    backend: Backend = "auto",
) -> Run:
    """Simulate a skier in consecutive turns, carving and skidding (module docstring).

    Parameters
    ----------
    ski : Ski
    snow : SnowLaw, optional
        Default ``LinearSnow()`` (no yield pressure, no shear strength: pure carving).
        With a preset use its yielding law, ``snow_preset(name, law="yielding")``: the
        linear law's groove wall is too shallow to hold a balanced turn where its
        pressure passes the yield pressure (docs/simulate.md).
    skier : Skier, optional
        Mass, drag area, friction (default ``Skier()``: 80 kg, 0.5 m², μ = 0.05).
    slope_deg : float
        Slope α [deg], in [0, 60].
    start_speed : float
        v₀ [m/s], in (0.1, 60].
    start_heading_deg : float
        The direction of motion at the start, χ₀ [deg] below the horizontal: 0 a
        traverse, 90 the fall line. The first turn turns towards larger χ.
    control : SineEdging or BalanceEdging, optional
        The edging program (default ``SineEdging()``: 45°, 4 s period).
    n_turns : int, optional
        Stop after this many turns (edge changes). Give this or ``duration``.
    duration : float, optional
        Simulated time [s].
    max_turn_duration : float
        With :class:`BalanceEdging`, the longest a turn may last before the run ends
        with status 4 (the control never changed edges) [s].
    capacity : callable, "auto" or "none"
        ``capacity(equilibrium) -> N``: the lateral force the snow holds at that
        equilibrium. "auto" (default): the edge's shear capacity
        (``Equilibrium.shear_capacity``) when the snow has a shear strength, else none;
        "none": no lateral limit.
    yield_check : bool or "auto"
        Whether the paper's pressure criterion (elastic max pressure ≤ the snow's yield
        pressure) limits the lateral force too. "auto" (default): only when there is no
        lateral capacity (the snow has no shear strength, or ``capacity="none"``). With
        the linear law and k inside the measured range the elastic peak pressure passes
        the yield pressure under the skier's weight alone, so this criterion would forbid
        every carve (docs/simulate.md, *Which criterion*); the samples report the
        pressure margin either way.
    response : {"table", "direct"}
        How the ski's equilibria are evaluated (:mod:`skicarve.analyses.response`).
    rtol : float
        Relative tolerance of the integrator (the absolute ones scale with it).
    sample_rate : float
        Samples per second of the output arrays [Hz].
    n_elements : int
        Finite elements of each equilibrium.
    backend : {"auto", "numba", "numpy"}

    Returns
    -------
    Run
        ``status`` 0 when the run completed; otherwise why it ended (``RUN_STATUS``),
        with the arrays up to that instant.

    Examples
    --------
    >>> import skicarve as sc
    >>> run = sc.simulate(
    ...     sc.builtin_ski("A"),
    ...     sc.snow_preset("hard", law="yielding"),
    ...     sc.Skier(mass=80),
    ...     slope_deg=15,
    ...     start_speed=10,
    ...     control=sc.SineEdging(amplitude_deg=40, period_s=4),
    ...     n_turns=2,
    ... )
    >>> run.status, len(run.turns)
    (0, 2)
    >>> abs(run.energy_residual) < 1e-6 * run.potential_energy_lost
    True
    """
    if snow is None:
        snow = LinearSnow()
    if skier is None:
        skier = Skier()
    if control is None:
        control = SineEdging()
    slope_deg, start_speed, start_heading_deg, n_turns, duration = _validate(
        ski, snow, skier, slope_deg, start_speed, start_heading_deg, control, n_turns, duration
    )
    if response not in ("table", "direct"):
        raise InputError("response", f"expected 'table' or 'direct', got {response!r}")
    cap = _capacity(capacity, snow)
    if yield_check == "auto":
        yield_check = cap is None
    elif not isinstance(yield_check, bool):
        raise InputError("yield_check", f"expected True, False or 'auto', got {yield_check!r}")
    rtol = check_finite_range("rtol", rtol, 1e-13, 1e-3, "", lo_open=True)
    sample_rate = check_finite_range("sample_rate", sample_rate, 0.0, 10_000.0, "Hz", lo_open=True)
    max_turn_duration = check_finite_range(
        "max_turn_duration", max_turn_duration, 0.0, 3600.0, "s", lo_open=True
    )
    alpha = math.radians(slope_deg)
    t_start = time.perf_counter()
    resp = make_response(
        response,
        ski,
        snow,
        skier.mass * GRAVITY * math.cos(alpha),
        cap,
        n_elements,
        check_backend(backend),
        yield_check=yield_check,
    )
    sim = _Sim(resp, skier, alpha, control)
    segments, status, message = _integrate(
        sim, start_speed, math.radians(start_heading_deg), n_turns, duration, max_turn_duration, rtol
    )
    run = _sample(sim, segments, status, message, sample_rate)
    logger.info("simulation: %d equilibria, %.2f s", resp.n_solves, time.perf_counter() - t_start)
    return run.finish(
        ski=ski,
        snow=snow,
        skier=skier,
        slope_deg=slope_deg,
        control=control,
        response=resp,
        n_equilibria=resp.n_solves,
        wall_time=time.perf_counter() - t_start,
    )


def edge_shear_capacity(eq: Equilibrium) -> float:
    """The edge's shear capacity of an equilibrium [N] (``Equilibrium.shear_capacity``:
    the snow's shear strength times the groove wall's area), the default ``capacity``."""
    c = getattr(eq, "shear_capacity", None)
    return math.inf if c is None else float(c)


def _capacity(capacity, snow: SnowLaw) -> Capacity | None:
    """The capacity callable of ``simulate``'s ``capacity`` argument (None: no limit)."""
    if isinstance(capacity, str):
        if capacity == "none":
            return None
        if capacity == "auto":
            return edge_shear_capacity if getattr(snow, "shear_strength", None) is not None else None
        raise InputError("capacity", f"expected a callable, 'auto' or 'none', got {capacity!r}")
    if not callable(capacity):
        raise InputError("capacity", f"expected a callable (equilibrium -> N), got {type(capacity).__name__}")
    return capacity


@dataclass
class _Segment:
    t0: float
    t1: float
    sol: Any
    mode: _Mode


def _integrate(sim: _Sim, v0, chi0, n_turns, duration, max_turn_duration, rtol):
    """The event loop: segments of solve_ivp between mode changes and edge changes."""
    y = np.array([0.0, 0.0, v0, chi0, 0.0, 0.0, 0.0, 0.0])
    atol = rtol * np.array([1.0, 1.0, 1.0, 1.0, 1.0, 10.0, 10.0, 10.0])
    control = sim.control
    sine = isinstance(control, SineEdging)
    turn_duration = control.turn_duration if isinstance(control, SineEdging) else math.inf
    amplitude = control.amplitude_deg if isinstance(control, SineEdging) else 0.0
    switch_deg = control.switch_traverse_deg if isinstance(control, BalanceEdging) else 0.0
    if sine:
        t_end = duration if duration is not None else n_turns * turn_duration
        sim.mode.s = 1
    else:
        t_end = duration if duration is not None else math.inf
    t = 0.0
    t_turn = 0.0
    segments: list[_Segment] = []
    switches = 0
    try:
        sim.settle_mode(t, y)
    except OutsideModel as exc:
        return segments, OUTSIDE, str(exc)
    except _Stop as stop:
        return segments, stop.status, stop.message
    while True:
        if sine and amplitude > 0.0:
            k = math.floor(t / turn_duration + 1e-9)
            t_next = min((k + 1) * turn_duration, t_end)
        elif sine:
            t_next = t_end
        else:
            t_next = min(t_end, t_turn + max_turn_duration)
        if t_next - t <= 1e-12:
            if t >= t_end - 1e-12:
                return segments, COMPLETED, "completed"
            if not sine:
                return (
                    segments,
                    NO_EDGE_CHANGE,
                    (
                        f"the skier did not reach the traverse angle of the edge change "
                        f"({switch_deg:g}°) within {max_turn_duration:g} s of turn "
                        f"{sim.mode.turn + 1}: the control never changes edges"
                    ),
                )
        try:
            sim.no_carve = False
            sol = _segment(sim, t, t_next, y, rtol, atol)
            if sol.status == -1 and sim.no_carve:
                # the steps shrank onto the state beyond which no carve exists (a fold)
                if sol.t[-1] > t:
                    segments.append(_Segment(t, float(sol.t[-1]), sol.sol, replace(sim.mode)))
                    t, y = float(sol.t[-1]), sol.y[:, -1].copy()
                logger.info("t = %.3f s: no carving state beyond here (a fold)", t)
                switches += 1
                sim.fold(t, y)
                continue
        except (OutsideModel, _Stop) as exc:
            # the model failed at some state of this segment: keep what came before it
            status, why = (OUTSIDE, str(exc)) if isinstance(exc, OutsideModel) else (exc.status, exc.message)
            t_fail = sim.last_t
            mode = replace(sim.mode)
            try:
                part = _segment(sim, t, max(t, t_fail - 0.02), y, rtol, atol, max_step=0.005)
                if part.status >= 0 and part.t[-1] > t:
                    segments.append(_Segment(t, float(part.t[-1]), part.sol, mode))
                    t = float(part.t[-1])
            except (OutsideModel, _Stop):
                pass
            return segments, status, f"at t = {t:.2f} s: {why}"
        if sol.status == -1:
            return segments, INTEGRATOR, f"at t = {t:.3f} s: {sol.message}"
        mode = replace(sim.mode)
        segments.append(_Segment(t, float(sol.t[-1]), sol.sol, mode))
        t, y = float(sol.t[-1]), sol.y[:, -1].copy()
        fired = [i for i, te in enumerate(sol.t_events) if len(te)]
        try:
            if fired:
                ev = fired[0]
                if ev == 0:
                    return segments, STOPPED, f"the skier stops after {t:.1f} s"
                if ev == 2:  # balance: edge change at the switch angle
                    _edge_change(sim, y)
                    t_turn = t
                    if n_turns is not None and sim.mode.turn >= n_turns:
                        return segments, COMPLETED, "completed"
                switches += 1
                if switches > 50 * (1 + t) + 100:
                    return segments, CHATTER, f"at t ≈ {t:.2f} s: {switches} carve/skid switches"
                if ev == 1 and sim.mode.skid:
                    y[4] = 0.0
                elif ev == 1:
                    sim.slip(t, y)
                    continue
                sim.settle_mode(t, y)
            elif sine and t < t_end - 1e-9:
                _edge_change(sim, y)
                sim.settle_mode(t, y)
            elif t >= t_end - 1e-12:
                return segments, COMPLETED, "completed"
        except OutsideModel as exc:
            return segments, OUTSIDE, f"at t ≈ {t:.2f} s: {exc}"
        except _Stop as stop:
            return segments, stop.status, f"at t ≈ {t:.2f} s: {stop.message}"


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


def _segment(sim: _Sim, t0: float, t1: float, y, rtol: float, atol, max_step: float = 0.25):
    """One solve_ivp segment from t0 to t1 (DOP853, dense output, the mode's events).

    A small first step and a bounded step keep the integrator's trial states near the
    trajectory: the ski model is only asked about states close to real ones."""
    from scipy.integrate import solve_ivp  # deferred: about 0.1 s of import at start-up

    return solve_ivp(
        sim.rhs,
        (t0, t1),
        y,
        method="DOP853",
        rtol=rtol,
        atol=atol,
        events=sim.events(),
        dense_output=True,
        first_step=min(1e-3, max(t1 - t0, 1e-12)),
        max_step=max_step,
    )


def _edge_change(sim: _Sim, y) -> None:
    """Flip the turn: the sign, the skid angle (measured into the turn) and the skid side."""
    sim.mode.s = -sim.mode.s
    sim.mode.turn += 1
    if isinstance(sim.control, BalanceEdging):
        # the balancing skier pivots the flat, unweighted skis onto the velocity and
        # engages the new edges ([choice]): a skid does not go on into the next turn
        y[4] = 0.0
        sim.mode.skid = False
        sim.mode.edge_hold = -1.0
    else:
        # a prescribed rhythm: the ski's heading does not jump, so a skid goes on into
        # the next turn with its angle measured the other way
        y[4] = -y[4]
        sim.mode.sigma = -sim.mode.sigma
    sim._cache = {}
    sim._L_guess = 0.0


def _sample(sim: _Sim, segments: list[_Segment], status: int, message: str, rate: float) -> Run:
    """The output arrays: the dense output of every segment at ``rate`` Hz (plus each
    segment's ends), with the algebraic variables recomputed in the segment's mode."""
    ts: list[float] = []
    ys: list[np.ndarray] = []
    alg: list[_Algebra] = []
    modes: list[_Mode] = []
    saved = sim.mode
    for seg in segments:
        n = max(2, int(math.ceil((seg.t1 - seg.t0) * rate)) + 1)
        for tt in np.linspace(seg.t0, seg.t1, n):
            yy = seg.sol(tt)
            sim.mode = seg.mode
            sim._cache = {}
            try:
                a = sim.algebra(float(tt), yy)
            except (OutsideModel, _Stop):
                continue
            ts.append(float(tt))
            ys.append(yy)
            alg.append(a)
            modes.append(seg.mode)
    sim.mode = saved
    return Run.from_samples(sim, ts, ys, alg, modes, status, message)


__all__ = ["RUN_STATUS", "Run", "simulate", "summarise_turns", "Equilibrium"]
