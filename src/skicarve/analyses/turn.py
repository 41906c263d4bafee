"""The equilibrium carved turn (docs/model.md §5; Section 2 of [1]_).

For a skier of mass m at speed v on a slope α at traverse angle β, find the
radius r such that the ski, loaded with ``Fz = T(r)`` and edged to
``φ = atan(L(r)/N) + angulation``, carves exactly r:
``r_model(r) − r = 0``.  This is solved as a scalar root problem by a
safeguarded secant method with bracketing, each equilibrium warm-started from
the previous one.  The paper's plain fixed-point iteration is available for
comparison (``method="fixed-point"``).

References
----------
.. [1] P. Kaps, M. Mössner, W. Nachbauer, R. Stenberg, "Pressure distribution
   under a ski during carved turns", Science and Skiing II, 2001.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Literal, NamedTuple

import numpy as np

from .._errors import InputError, Interrupted, NoCarvedTurnError, check_finite_range, check_int, short
from .._format import html_table, text_table
from ..model import dynamics, geometry
from ..model.constants import GRAVITY
from ..model.ski import Ski
from ..model.snow import LinearSnow, SnowLaw
from ..solvers.backend import Backend, check_backend
from .equilibrium import Solved, equilibrium, extrapolated_state, solve_equilibrium
from .result import OUTSIDE_MODEL, Equilibrium, _State, outside_model_message, yield_summary

logger = logging.getLogger(__name__)

#: Largest edging angle [deg] the turn search will try (the solver is robust to 89°,
#: the physics of a ski on its side is not).
MAX_EDGING_DEG = 85.0

#: The radius searches of :func:`carved_turn`.
TurnMethod = Literal["secant", "fixed-point"]

#: :attr:`Turn.status`: 0 is success; ``message`` has the details of the case.
TURN_STATUS: dict[int, str] = {
    0: "converged",
    1: "the turn-radius iteration did not converge in max_iter iterations",
    2: "an equilibrium of the turn-radius iteration failed",
    3: "the final equilibrium did not converge",
}
CONVERGED, RADIUS_NOT_CONVERGED, EQUILIBRIUM_FAILED, FINAL_NOT_CONVERGED = range(4)
#: What the radius searches return when there is no equilibrium turn (raised as
#: NoCarvedTurnError by carved_turn, never a Turn status).
_NO_TURN = -1


class _Found(NamedTuple):
    """The outcome of a radius search: r (None on failure), the last equilibrium, a
    status (:data:`TURN_STATUS`, or _NO_TURN) and the message."""

    radius: float | None
    solved: Solved
    status: int
    message: str


@dataclass(frozen=True, eq=False)
class Turn:
    """An equilibrium carved turn. SI units; angles in degrees where named ``_deg``.
    Frozen: use :func:`dataclasses.replace` for a changed copy.

    Attributes
    ----------
    radius : float or None
        Model turn radius r [m] (None in schuss).
    r_seq : float or None
        Radius from the skiing equation, Eq. 12 [m].
    r_hard, r_soft : float or None
        Howe's radii, Eq. 3 and 4, at the turn's edging angle [m].
    normal_force, lateral_force, total_force : float
        N, L, T [N] (Eq. 10, 13).
    edging_angle_deg : float
        φ [deg] (Eq. 11 plus angulation).
    edging_moment : float
        Mx [N m] that edges the ski to φ at the binding.
    iterations : int
        Outer iterations (equilibrium solves).
    status : int
        0 when the turn converged; otherwise a key of :data:`TURN_STATUS`
        (``converged`` is ``status == 0``).
    message : str
        The details, in words.
    equilibrium : Equilibrium
        The final ski equilibrium, with all its fields and arrays.

    Examples
    --------
    >>> import skicarve as sc
    >>> turn = sc.carved_turn(sc.builtin_ski("B"), mass=80, speed=10, slope_deg=20, traverse_deg=135)
    >>> print(f"r = {turn.radius:.2f} m (skiing equation {turn.r_seq:.2f} m, Howe {turn.r_hard:.2f} m)")
    r = 6.65 m (skiing equation 14.88 m, Howe 9.78 m)
    >>> print(f"max pressure {turn.max_pressure / 1e3:.0f} kPa, contact {100 * turn.contact_ratio:.1f} %")
    max pressure 302 kPa, contact 10.8 %
    """

    radius: float | None
    r_seq: float | None
    r_hard: float | None
    r_soft: float | None
    normal_force: float
    lateral_force: float
    total_force: float
    edging_angle_deg: float
    edging_moment: float
    iterations: int
    status: int
    message: str
    equilibrium: Equilibrium = field(repr=False)
    mass: float = 0.0
    speed: float = 0.0
    slope_deg: float = 0.0
    traverse_deg: float | None = None
    angulation_deg: float = 0.0
    history: list = field(default_factory=list, repr=False)
    #: r / cos atan(L/N) [m]: the sidecut radius for which Howe's hard-snow radius
    #: (Eq. 3) equals the model's r at this load, i.e. the ski's effective sidecut
    #: radius on this snow (None in schuss)
    effective_radius: float | None = None

    @property
    def converged(self) -> bool:
        """Whether the turn converged (``status == 0``)."""
        return self.status == CONVERGED

    @property
    def contact_ratio(self) -> float:
        return self.equilibrium.contact_ratio

    def __repr__(self) -> str:
        state = "converged" if self.converged else f"status {self.status}: {self.message}"
        where = "schuss" if self.traverse_deg is None else f"traverse {self.traverse_deg:g}°"
        r = "no radius" if self.radius is None else f"r = {self.radius:.3f} m"
        return (
            f"<Turn {self.equilibrium.ski_name!r}, {self.mass:g} kg at {self.speed:g} m/s, "
            f"slope {self.slope_deg:g}°, {where}: {state}; {r}, edging "
            f"{self.edging_angle_deg:.2f}°, T = {self.total_force:.0f} N, max pressure "
            f"{self.max_pressure / 1e3:.1f} kPa>"
        )

    def table(self) -> str:
        """:meth:`summary` as a two-column text table (name, value)."""
        return text_table(self.summary(), title=f"Carved turn of {self.equilibrium.ski_name}")

    def _repr_html_(self) -> str:
        return html_table(self.summary(), title=f"Carved turn of {self.equilibrium.ski_name}")

    @property
    def max_pressure(self) -> float:
        return self.equilibrium.max_pressure

    def summary(self) -> dict:
        """Scalars with units in the keys (the CLI's JSON)."""
        return {
            "converged": bool(self.converged),
            "iterations": int(self.iterations),
            "normal_force_N": self.normal_force,
            "lateral_force_N": self.lateral_force,
            "total_force_N": self.total_force,
            "edging_moment_Nm": self.edging_moment,
            "edging_angle_deg": self.edging_angle_deg,
            "turn_radius_m": self.radius,
            "r_seq_m": self.r_seq,
            "r_hard_m": self.r_hard,
            "r_soft_m": self.r_soft,
            "contact_ratio": self.contact_ratio,
            "max_pressure_kPa": self.max_pressure / 1e3,
            **yield_summary(self.equilibrium),
        }

    def verdict(self) -> str:
        """ "carves", or where the ski skids (see :meth:`Equilibrium.verdict`)."""
        return self.equilibrium.verdict()


def _validate(ski, snow, mass, speed, slope_deg, traverse_deg, angulation_deg):
    if not isinstance(ski, Ski):
        raise InputError("ski", f"expected a skicarve.Ski, got {type(ski).__name__}")
    if not isinstance(snow, SnowLaw):
        raise InputError("snow", f"expected a snow law, got {type(snow).__name__}")
    mass = check_finite_range("mass", mass, 0.0, 300.0, "kg", lo_open=True)
    speed = check_finite_range("speed", speed, 0.0, 60.0, "m/s", lo_open=True)
    slope_deg = check_finite_range("slope_deg", slope_deg, 0.0, 60.0, "deg")
    if traverse_deg is not None:
        traverse_deg = check_finite_range("traverse_deg", traverse_deg, 0.0, 180.0, "deg")
    angulation_deg = check_finite_range("angulation_deg", angulation_deg, 0.0, 60.0, "deg")
    return mass, speed, slope_deg, traverse_deg, angulation_deg


class _TurnModel:
    """r ↦ loads ↦ equilibrium ↦ r_model, with warm starts."""

    def __init__(self, ski, snow, mass, speed, alpha, beta, ang, eq_kw, warm):
        self.ski, self.snow = ski, snow
        self.mass, self.speed, self.alpha, self.beta, self.ang = mass, speed, alpha, beta, ang
        self.N = float(dynamics.normal_force(mass, alpha))
        self.eq_kw = eq_kw
        self.last: Equilibrium | Solved | None = warm
        self.solved: list[tuple[float, Solved]] = []
        self.calls = 0
        self.history: list[tuple[float, float | None]] = []

    def loads(self, r):
        L = float(dynamics.lateral_force(self.mass, self.speed, r, self.alpha, self.beta))
        T = float(dynamics.total_force(self.N, L))
        phi = float(dynamics.edging_angle(self.N, L)) + self.ang
        return L, T, phi

    def r_min(self):
        """Radius at which φ reaches MAX_EDGING_DEG."""
        t = math.tan(math.radians(MAX_EDGING_DEG) - self.ang)
        denom = self.N * t + self.mass * GRAVITY * math.sin(self.alpha) * math.cos(self.beta)
        return self.mass * self.speed**2 / denom

    def __call__(self, r) -> tuple[float | None, Solved]:
        """r_model(r), from an equilibrium without its full post-processing (only the
        turn radius is needed; the final one is post-processed by carved_turn)."""
        L, T, phi = self.loads(r)
        warm: Equilibrium | Solved | _State | None = self.last
        if len(self.solved) >= 2:
            # extrapolate the state linearly in φ from the two latest solutions
            (p1, s1), (p2, s2) = self.solved[-2:]
            if p2 != p1 and s1.disc is s2.disc:
                warm = extrapolated_state(s1, s2, (phi - p1) / (p2 - p1))
        eq = solve_equilibrium(
            self.ski, self.snow, Fz=T, edging_angle_deg=math.degrees(phi), warm_start=warm, **self.eq_kw
        )
        self.calls += 1
        if eq.converged and not eq.inside_model:
            eq = replace(eq, status=OUTSIDE_MODEL, message=outside_model_message(eq.depth))
        if eq.converged:
            self.last = eq
            self.solved.append((phi, eq))
        rm = eq.turn_radius if eq.converged else None
        self.history.append((r, rm))
        return rm, eq


@dataclass
class _Bracket:
    """What the safeguarded secant knows about g(r) = r_model(r) − r: g(a) > 0 > g(b) once
    seen, and the largest r whose equilibrium failed (with why), which bounds the search
    from below."""

    r_lo: float
    a: float | None = None
    b: float | None = None
    failed: tuple[float, str] | None = None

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


def _after_failure(br: _Bracket, x: float, x_prev: float, eq: Solved, last_eq: Solved) -> float | _Found:
    """The next r after a failed equilibrium at x (too much edging), or the end."""
    if br.failed is None or x > br.failed[0]:
        br.failed = (x, eq.message)
    if br.a is None and br.b is not None and br.b - x < 1e-4 * br.b:
        return _Found(None, last_eq, _NO_TURN, _tighter_than_loaded(br.b, eq.message))
    return 0.5 * (x + (br.b if br.b is not None else x_prev))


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
    v, alpha, beta = model.speed, model.alpha, model.beta

    def F(Rp):
        try:
            r = dynamics.skiing_equation_radius(Rp, v, alpha, beta)
        except NoCarvedTurnError:
            return None
        L, _, phi = model.loads(r)
        if math.degrees(phi) > MAX_EDGING_DEG:
            return None
        rm, eq = model(r)
        if rm is None:
            return None
        phi_dyn = float(dynamics.edging_angle(model.N, L))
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


def carved_turn(
    ski: Ski,
    snow: SnowLaw | None = None,
    *,
    mass: float,
    speed: float,
    slope_deg: float,
    traverse_deg: float,
    angulation_deg: float = 0.0,
    method: TurnMethod = "secant",
    rtol: float = 1e-6,
    max_iter: int = 40,
    warm_start: Equilibrium | Turn | None = None,
    n_elements: int = 200,
    backend: Backend = "auto",
) -> Turn:
    """The equilibrium carved turn of docs/model.md §5.

    Parameters
    ----------
    ski : Ski
    snow : SnowLaw, optional
        Default ``LinearSnow()``.
    mass : float
        Skier mass [kg].
    speed : float
        Speed v [m/s].
    slope_deg : float
        Slope inclination α [deg].
    traverse_deg : float
        Traverse angle β [deg]: 0 traverse, 90 fall line, > 90 end of the turn.
    angulation_deg : float
        Extra edging beyond atan(L/N) [deg], ≥ 0 (the paper assumes negative
        angulation impossible).
    method : {"secant", "fixed-point"}
        Safeguarded secant with bracketing (default), or the paper's plain
        fixed-point iteration r ← r_model(r).
    rtol : float
        Relative tolerance on r_model(r) − r.
    warm_start : Equilibrium or Turn, optional
        Start the first equilibrium from this one; a Turn (e.g. the previous angle of
        a sweep) also lends its effective radius as the start of the radius search.
    n_elements : int
        Finite elements of each equilibrium.
    backend : {"auto", "numba", "numpy"}
        The compiled kernels or the numpy code (:mod:`skicarve.solvers.backend`).

    Returns
    -------
    Turn
        ``converged=False`` with a message if the iteration failed.

    Raises
    ------
    InputError
        Bad input.
    NoCarvedTurnError
        No carved turn exists (skiing equation has no root, negative lateral
        force, or no equilibrium up to the largest edging angle).

    Examples
    --------
    >>> import skicarve as sc
    >>> turn = sc.carved_turn(
    ...     sc.builtin_ski("A"), sc.LinearSnow(1.2e7), mass=80, speed=9, slope_deg=20, traverse_deg=90
    ... )
    >>> turn.converged
    True
    >>> print(f"r = {turn.radius:.2f} m at {turn.edging_angle_deg:.1f} deg, T = {turn.total_force:.0f} N")
    r = 9.06 m at 44.1 deg, T = 1027 N
    >>> turn.radius < turn.r_seq
    True
    """
    if snow is None:
        snow = LinearSnow()
    mass, speed, slope_deg, traverse_deg, angulation_deg = _validate(
        ski, snow, mass, speed, slope_deg, traverse_deg, angulation_deg
    )
    if traverse_deg is None:
        raise InputError("traverse_deg", "is required (use schuss() for a straight run)")
    if method not in ("secant", "fixed-point"):
        raise InputError("method", f"expected 'secant' or 'fixed-point', got {short(method, 30)}")
    max_iter = check_int("max_iter", max_iter, 1, 10_000)
    rtol = check_finite_range("rtol", rtol, 1e-14, 0.1, "", lo_open=True)
    alpha, beta, ang = map(math.radians, (slope_deg, traverse_deg, angulation_deg))
    R = ski.sidecut_radius
    r_seq = dynamics.skiing_equation_radius(R, speed, alpha, beta)
    start_R = None
    if isinstance(warm_start, Turn):
        start_R = warm_start.effective_radius
        warm_start = warm_start.equilibrium if warm_start.equilibrium.converged else None
    model = _TurnModel(
        ski,
        snow,
        mass,
        speed,
        alpha,
        beta,
        ang,
        {"n_elements": n_elements, "backend": check_backend(backend)},
        warm_start,
    )
    _check_edging(model, R, r_seq)
    found = _find_radius(model, method, R, r_seq, rtol, max_iter, start_R)
    eq = found.solved.full()
    if found.status == _NO_TURN:
        raise NoCarvedTurnError(found.message, reason="no-equilibrium")
    return _build_turn(model, found, eq, r_seq, (slope_deg, traverse_deg, angulation_deg))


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
    if method == "fixed-point":
        return _fixed_point(model, r_seq, rtol, max_iter)
    found = _effective_radius_root(model, R, rtol, 12, start=start_R)
    if found is None:
        logger.info("effective-radius secant left its domain; safeguarded secant in r")
        found = _secant_root(model, r_seq, rtol, max_iter)
    return found


def _build_turn(
    model: _TurnModel, found: _Found, eq: Equilibrium, r_seq: float, angles_deg: tuple[float, float, float]
) -> Turn:
    """The :class:`Turn` of a finished radius search, with ``eq`` its final equilibrium
    and ``angles_deg`` the case's (slope, traverse, angulation) [deg]."""
    ski = model.ski
    R = ski.sidecut_radius
    r = found.radius
    if r is None:
        status = found.status
    else:
        status = CONVERGED if eq.converged else FINAL_NOT_CONVERGED
    r_final = r if r is not None else (eq.turn_radius if eq.converged else None)
    L, T, phi = model.loads(r_final if r_final else r_seq)
    r_hard = float(geometry.howe_radius_hard(R, phi))
    r_soft = float(geometry.howe_radius_soft(R, phi, eq.edge_penetration, ski.side_cut))
    if status != CONVERGED:
        logger.warning("carved turn did not converge: %s", found.message)
    return Turn(
        radius=r_final,
        r_seq=r_seq,
        r_hard=r_hard,
        r_soft=r_soft,
        normal_force=model.N,
        lateral_force=L,
        total_force=T,
        edging_angle_deg=math.degrees(phi),
        edging_moment=eq.Mx,
        iterations=model.calls,
        status=status,
        message=found.message,
        equilibrium=eq,
        mass=model.mass,
        speed=model.speed,
        slope_deg=angles_deg[0],
        traverse_deg=angles_deg[1],
        angulation_deg=angles_deg[2],
        history=list(model.history),
        effective_radius=(r_final / math.cos(float(dynamics.edging_angle(model.N, L))) if r_final else None),
    )


def schuss(
    ski: Ski,
    snow: SnowLaw | None = None,
    mass: float = 80.0,
    slope_deg: float = 20.0,
    *,
    n_elements: int = 200,
    backend: Backend = "auto",
) -> Turn:
    """A straight run down the fall line: Fz = N = m g cos α, no edging.

    Parameters
    ----------
    ski : Ski
        The ski.
    snow : SnowLaw, optional
        Default ``LinearSnow()`` (k = 1.2e7 N/m³).
    mass : float
        Skier's mass [kg].
    slope_deg : float
        Slope α [deg].
    n_elements : int
        Finite elements of the equilibrium.
    backend : {"auto", "numba", "numpy"}
        The compiled kernels or the numpy code (:mod:`skicarve.solvers.backend`).

    Returns
    -------
    Turn
        With ``radius`` None (a straight run) and the flat equilibrium.

    Examples
    --------
    >>> import skicarve as sc
    >>> s = sc.schuss(sc.builtin_ski("A"), mass=80, slope_deg=20)
    >>> print(f"contact {100 * s.contact_ratio:.0f} %, edging {s.edging_angle_deg:.0f} deg")
    contact 69 %, edging 0 deg
    """
    if snow is None:
        snow = LinearSnow()
    mass, _, slope_deg, _, _ = _validate(ski, snow, mass, 1.0, slope_deg, None, 0.0)
    N = float(dynamics.normal_force(mass, math.radians(slope_deg)))
    eq = equilibrium(ski, snow, Fz=N, edging_angle_deg=0.0, n_elements=n_elements, backend=backend)
    return Turn(
        radius=None,
        r_seq=None,
        r_hard=None,
        r_soft=None,
        normal_force=N,
        lateral_force=0.0,
        total_force=N,
        edging_angle_deg=0.0,
        edging_moment=eq.Mx,
        iterations=1,
        status=CONVERGED if eq.converged else FINAL_NOT_CONVERGED,
        message=eq.message,
        equilibrium=eq,
        mass=mass,
        speed=0.0,
        slope_deg=slope_deg,
        traverse_deg=None,
    )


@dataclass(frozen=True, eq=False)
class TurnSweep:
    """A turn along its arc: one :class:`Turn` per traverse angle, until carving stops.

    Arrays have one entry per angle that was solved; ``stopped_at`` is the first
    traverse angle [deg] at which no carved turn existed (None if all did).

    Examples
    --------
    >>> import skicarve as sc
    >>> sweep = sc.turn_sweep(
    ...     sc.builtin_ski("A"), mass=80, speed=12, slope_deg=20, traverse_deg=[30, 90, 150]
    ... )
    >>> sweep.traverse_deg, sweep.stopped_at
    (array([30., 90.]), 150.0)
    """

    traverse_deg: np.ndarray
    turns: list
    stopped_at: float | None
    stop_reason: str

    def __repr__(self) -> str:
        stop = "" if self.stopped_at is None else f", stopped at {self.stopped_at:g}°"
        span = (
            f"{self.traverse_deg[0]:g}° to {self.traverse_deg[-1]:g}°"
            if self.traverse_deg.size
            else "no angle"
        )
        return f"<TurnSweep {len(self.turns)} turns, {span}{stop}>"

    def column(self, name: str) -> np.ndarray:
        return np.array(
            [getattr(t, name) if getattr(t, name) is not None else np.nan for t in self.turns], float
        )

    def rows(self) -> list[dict]:
        return [
            {"traverse_deg": b, **t.summary()} for b, t in zip(self.traverse_deg, self.turns, strict=True)
        ]


def turn_sweep(
    ski: Ski,
    snow: SnowLaw | None = None,
    *,
    mass: float,
    speed: float,
    slope_deg: float,
    traverse_deg: Sequence[float],
    angulation_deg: float = 0.0,
    n_elements: int = 200,
    progress: Callable[[int, int], None] | None = None,
    backend: Backend = "auto",
) -> TurnSweep:
    """Carved turns across traverse angles, warm-started from angle to angle.

    Angles where no carved turn exists are skipped and the first of them is
    reported in ``stopped_at``; angles below it, e.g. at the start of a turn where
    gravity alone turns the skier, do not stop the sweep.

    Parameters
    ----------
    ski, snow, mass, speed, slope_deg, angulation_deg, n_elements
        As in :func:`carved_turn`: mass [kg], speed [m/s], slope [deg],
        angulation [deg].
    traverse_deg : sequence of float
        Traverse angles β [deg], 0 across the slope, 90 in the fall line.
    progress : callable, optional
        Called as ``progress(i, n)`` after each angle.

    Returns
    -------
    TurnSweep

    Examples
    --------
    >>> import skicarve as sc
    >>> sweep = sc.turn_sweep(sc.builtin_ski("A"), mass=80, speed=9, slope_deg=20, traverse_deg=[45, 90, 135])
    >>> [round(t.radius, 1) for t in sweep.turns]
    [12.9, 9.1, 6.5]
    """
    if isinstance(traverse_deg, (str, bytes)) or not hasattr(traverse_deg, "__iter__"):
        raise InputError(
            "traverse_deg",
            f"expected a sequence of angles in deg, got "
            f"{short(traverse_deg)} (use carved_turn for one angle)",
        )
    angles = [check_finite_range("traverse_deg", b, 0.0, 180.0, "deg") for b in traverse_deg]
    if not angles:
        raise InputError("traverse_deg", "needs at least one angle")
    solved: list[tuple[float, Turn]] = []  # one list, so that an interrupt cannot split it
    warm: Turn | None = None
    stopped_at, reason = None, ""
    n_done = 0

    def sweep(stop, why):
        return TurnSweep(np.array([b for b, _ in solved]), [t for _, t in solved], stop, why)

    try:
        for i, b in enumerate(angles):
            try:
                t = carved_turn(
                    ski,
                    snow,
                    mass=mass,
                    speed=speed,
                    slope_deg=slope_deg,
                    traverse_deg=b,
                    angulation_deg=angulation_deg,
                    warm_start=warm,
                    n_elements=n_elements,
                    backend=backend,
                )
            except NoCarvedTurnError as exc:
                if solved:  # carving became impossible along the arc
                    stopped_at, reason = b, str(exc)
                    break
                first = angles[0]
                where = f"at {b:g}°" if b == first else f"from {first:g}° to {b:g}°"
                reason = f"no carved turn {where}: {exc}"
                n_done = i + 1
                continue
            solved.append((b, t))
            n_done = i + 1
            if t.converged:
                warm = t
            if progress:
                progress(n_done, len(angles))
    except KeyboardInterrupt:
        raise Interrupted(sweep(None, "interrupted"), n_done, len(angles), "traverse angles") from None
    return sweep(stopped_at, reason)
