"""The equilibrium carved turn (docs/model.md §5; Section 2 of [1]_).

For a skier of mass m at speed v on a slope α at traverse angle β, find the
radius r such that the ski, loaded with ``Fz = T(r)`` and edged to
``φ = atan(L(r)/N) + angulation``, carves exactly r:
``r_model(r) − r = 0``.  This is solved as a scalar root problem by a
safeguarded secant method with bracketing, each equilibrium warm-started from
the previous one.  The paper's plain fixed-point iteration is available for
comparison (``method="fixed-point"``).

The radius search is in :mod:`skicarve.analyses.turn_search`, the result classes
:class:`Turn` and :class:`TurnSweep` in :mod:`skicarve.analyses.turn_result`.

References
----------
.. [1] P. Kaps, M. Mössner, W. Nachbauer, R. Stenberg, "Pressure distribution
   under a ski during carved turns", Science and Skiing II, 2001.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence

import numpy as np

from .._errors import InputError, Interrupted, NoCarvedTurnError, check_finite_range, check_int, short
from ..model import dynamics, geometry
from ..model.ski import Ski
from ..model.snow import LinearSnow, SnowLaw
from ..solvers.backend import Backend, check_backend
from .equilibrium import equilibrium
from .result import Equilibrium
from .sweep import turn_line
from .turn_memory import take_lent
from .turn_result import (
    CONVERGED,
    EQUILIBRIUM_FAILED,
    FINAL_NOT_CONVERGED,
    RADIUS_NOT_CONVERGED,
    TURN_STATUS,
    Turn,
    TurnSweep,
)
from .turn_search import _NO_TURN, MAX_EDGING_DEG, TurnMethod, _check_edging, _find_radius, _Found, _TurnModel

logger = logging.getLogger(__name__)

# the public names, also those defined in turn_result and turn_search
__all__ = [
    "CONVERGED",
    "EQUILIBRIUM_FAILED",
    "FINAL_NOT_CONVERGED",
    "MAX_EDGING_DEG",
    "RADIUS_NOT_CONVERGED",
    "TURN_STATUS",
    "Turn",
    "TurnMethod",
    "TurnSweep",
    "carved_turn",
    "schuss",
    "turn_sweep",
]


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
        take_lent(),  # (a line's memory: turn_line lends it; the signature stays public)
    )
    _check_edging(model, R, r_seq)
    found = _find_radius(model, method, R, r_seq, rtol, max_iter, start_R)
    eq = model.final(found.solved).full()
    if found.status == _NO_TURN:
        raise NoCarvedTurnError(found.message, reason="no-equilibrium")
    return _build_turn(model, found, eq, r_seq, (slope_deg, traverse_deg, angulation_deg))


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
    message = found.message
    if status == FINAL_NOT_CONVERGED:  # (the search's message would say "converged")
        message = f"the radius converged, but not its final equilibrium: {eq.message}"
    if status != CONVERGED:
        logger.warning("carved turn did not converge: %s", message)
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
        message=message,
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
    stopped_at, reason = None, ""
    n_done = 0

    def sweep(stop, why):
        return TurnSweep(np.array([b for b, _ in solved]), [t for _, t in solved], stop, why)

    fixed = dict(mass=mass, speed=speed, slope_deg=slope_deg, angulation_deg=angulation_deg)
    line = turn_line(
        ski, snow, along="traverse_deg", values=angles, fixed=fixed, n_elements=n_elements, backend=backend
    )
    try:
        for i, (b, t) in enumerate(line):
            if isinstance(t, NoCarvedTurnError):
                if solved:  # carving became impossible along the arc
                    stopped_at, reason = b, str(t)
                    break
                first = angles[0]
                where = f"at {b:g}°" if b == first else f"from {first:g}° to {b:g}°"
                reason = f"no carved turn {where}: {t}"
                n_done = i + 1
                continue
            solved.append((b, t))
            n_done = i + 1
            if progress:
                progress(n_done, len(angles))
    except KeyboardInterrupt:
        raise Interrupted(sweep(None, "interrupted"), n_done, len(angles), "traverse angles") from None
    return sweep(stopped_at, reason)
