"""The static equilibrium of a loaded ski on snow, and everything derived from it.

:func:`equilibrium` wires the ski, the snow law and the loads into the discrete
problem of :mod:`skicarve.solvers.fem` (or the shooting solvers), solves it, and fills an
:class:`Equilibrium` with the outputs of docs/model.md §6: contact, penetration,
pressure, the loaded edge and the turn radius of its least-squares circle.

References
----------
.. [1] P. Kaps, M. Mössner, W. Nachbauer, R. Stenberg, "Pressure distribution
   under a ski during carved turns", Science and Skiing II, 2001.
"""

from __future__ import annotations

import functools
import logging
import math
from dataclasses import dataclass
from typing import Literal, cast, get_args

import numpy as np

from .._errors import InputError, check_finite_range, check_int
from ..model.constants import DEFAULT_BOOT_HALF_LENGTH, GRAVITY
from ..model.groove import GrooveSnow
from ..model.ski import Ski
from ..model.snow import LinearSnow, SnowLaw
from ..solvers.backend import Backend, check_backend, kernels
from ..solvers.discretisation import Discretisation, SkiArrays, discretise
from ..solvers.fem import NewtonResult
from .drivers import (
    _transfer,
    initial_guess,
    solve_fem,
    solve_groove_shooting,
    solve_shooting,
)
from .groove import solve_groove
from .result import (
    CONVERGED,
    MX_TOO_LARGE,
    NOT_CONVERGED,
    Equilibrium,
    Method,
    _State,
)

# (re-exported: they lived here before issue 13 split them out)
from .solved import BALANCE_TOL as BALANCE_TOL
from .solved import Solved as Solved
from .solved import extrapolated_state as extrapolated_state

logger = logging.getLogger(__name__)

#: The solvers (docs/model.md §4): :data:`skicarve.analyses.result.Method`.
METHODS: tuple[Method, ...] = get_args(Method)
#: How the shooting methods find Mx for a given edging angle.
MxIteration = Literal["coupled", "outer"]
MX_ITERATIONS: tuple[MxIteration, ...] = get_args(MxIteration)


def _validate(ski, snow, Fz, My, Mx, edging_angle_deg, n_elements, method, boot_half_length):
    if not isinstance(ski, Ski):
        raise InputError("ski", f"expected a skicarve.Ski, got {type(ski).__name__}")
    if not isinstance(snow, SnowLaw):
        raise InputError("snow", f"expected a snow law such as LinearSnow, got {type(snow).__name__}")
    Fz = check_finite_range("Fz", Fz, 0.0, 1e5, "N")
    My = check_finite_range("My", My, -1e4, 1e4, "N m")
    if (Mx is None) == (edging_angle_deg is None):
        raise InputError("Mx", "give exactly one of Mx and edging_angle_deg")
    if Mx is not None:
        Mx = check_finite_range("Mx", Mx, -1e4, 1e4, "N m")
    if edging_angle_deg is not None:
        edging_angle_deg = check_finite_range("edging_angle_deg", edging_angle_deg, -89.0, 89.0, "deg")
    if isinstance(n_elements, bool) or not isinstance(n_elements, (int, np.integer)):
        raise InputError("n_elements", f"expected an integer in [10, 100000], got {n_elements!r}")
    if not 10 <= n_elements <= 100000:
        raise InputError("n_elements", f"expected [10, 100000], got {n_elements}")
    if method not in METHODS:
        raise InputError("method", f"expected one of {', '.join(METHODS)}, got {method!r}")
    b = check_finite_range("boot_half_length", boot_half_length, 0.0, 0.5, "m", lo_open=True)
    if not (ski.x_tail < -b and b < ski.x_tip):
        raise InputError("boot_half_length", f"{b:g} m does not fit between the ski ends")
    return Fz, My, Mx, edging_angle_deg, int(n_elements), b


@functools.lru_cache(maxsize=64)
def ski_arrays(ski: Ski) -> SkiArrays:
    """The ski as the solvers see it (:class:`~skicarve.solvers.discretisation.SkiArrays`),
    built once per ski object; equal skis give equal arrays, so a copy of a ski (a pickled
    one in a worker process) finds the cached discretisation of the original."""
    return SkiArrays(
        x=ski.x,
        half_width=ski.half_width,
        camber=ski.camber,
        EI=ski.EI,
        GJ=ski.GJ,
        line_density=ski.line_density,
        x_waist=ski.x_waist,
        x_tail_contact=ski.x_tail_contact,
        x_shovel_contact=ski.x_shovel_contact,
        mass=ski.mass,
    )


def equilibrium(
    ski: Ski,
    snow: SnowLaw | None = None,
    *,
    Fz: float,
    My: float = 0.0,
    Mx: float | None = None,
    edging_angle_deg: float | None = None,
    n_elements: int = 200,
    method: Method = "fem",
    boot_half_length: float = DEFAULT_BOOT_HALF_LENGTH,
    warm_start: Equilibrium | Solved | None = None,
    tol: float = 1e-7,
    max_iter: int = 60,
    n_width: int = 41,
    mx_iteration: MxIteration = "coupled",
    rtol: float = 1e-9,
    backend: Backend = "auto",
) -> Equilibrium:
    """Deflection, torsion, contact and pressure of a loaded ski on snow.

    Solves the free-free bending–torsion problem of docs/model.md §4 (Eq. 8 of [1]_)
    with the skier's loads on the boot region, the dead load and the snow
    reaction.

    Parameters
    ----------
    ski : Ski
    snow : SnowLaw, optional
        Default ``LinearSnow()`` (k = 1.2e7 N/m³).
    Fz : float
        Normal force [N] of the skier, 0 to 1e5.
    My : float
        Forward-lean torque [N m].
    Mx : float, optional
        Edging torque [N m]. Give exactly one of ``Mx`` and ``edging_angle_deg``.
    edging_angle_deg : float, optional
        Edging angle φ(0) [deg] at the binding, within ±89°; Mx is then solved
        for in the same Newton iteration.
    n_elements : int
        Number of finite elements.
    method : {"fem", "shooting", "multiple-shooting"}
        Solver: Galerkin finite elements (default, :mod:`skicarve.solvers.fem`), or the
        paper's simple shooting, or multiple shooting (:mod:`skicarve.solvers.shooting`).
        All return the same result; the shooting solution is post-processed on
        the FE grid of ``n_elements``.
    boot_half_length : float
        Half-length b [m] of the boot region.
    warm_start : Equilibrium, optional
        A previous result to start from (or a :class:`Solved`).
    tol : float
        Newton tolerance on the scaled step norm (scales: 1 mm for h, 0.01 rad for φ,
        1 N m for Mx), so 1e-7 means about 1e-10 m.
    max_iter : int
        Newton iterations per attempt.
    n_width : int
        Points across the width of the pressure field.
    mx_iteration : {"coupled", "outer"}
        Shooting methods with an edging angle: Mx as a Newton unknown (default), or
        the paper's outer secant iteration on Mx.
    rtol : float
        Relative tolerance of the shooting integrator.
    backend : {"auto", "numba", "numpy"}
        The compiled kernels or the numpy code (same results to round-off); "auto" uses
        the kernels when numba is installed, unless ``SKICARVE_NUMBA=0``
        (:mod:`skicarve.solvers.backend`).

    Returns
    -------
    Equilibrium
        With ``converged=False`` and a message when the solver failed; it never
        raises for a non-convergence.

    Raises
    ------
    InputError
        For bad input (one line, naming the field).

    References
    ----------
    .. [1] P. Kaps, M. Mössner, W. Nachbauer, R. Stenberg, "Pressure distribution
       under a ski during carved turns", Science and Skiing II, 2001.

    Examples
    --------
    >>> import skicarve as sc
    >>> ski = sc.builtin_ski("A")
    >>> res = sc.equilibrium(ski, sc.LinearSnow(k=1.2e7), Fz=1200, edging_angle_deg=40)
    >>> res.converged
    True
    >>> print(f"Mx = {res.Mx:.1f} N m, contact {100 * res.contact_ratio:.1f} %")
    Mx = 36.5 N m, contact 13.6 %
    >>> print(f"max pressure {res.max_pressure / 1e3:.0f} kPa, turn radius {res.turn_radius:.2f} m")
    max pressure 174 kPa, turn radius 9.32 m
    >>> abs(res.force_residual) < 1e-3 * res.Fz  # the snow carries the load
    True
    """
    n_width = check_int("n_width", n_width, 3, 10_001)
    return solve_equilibrium(
        ski,
        snow,
        Fz=Fz,
        My=My,
        Mx=Mx,
        edging_angle_deg=edging_angle_deg,
        n_elements=n_elements,
        method=method,
        boot_half_length=boot_half_length,
        warm_start=warm_start,
        tol=tol,
        max_iter=max_iter,
        mx_iteration=mx_iteration,
        rtol=rtol,
        backend=backend,
    ).full(n_width)


def solve_equilibrium(
    ski: Ski,
    snow: SnowLaw | None = None,
    *,
    Fz: float,
    My: float = 0.0,
    Mx: float | None = None,
    edging_angle_deg: float | None = None,
    n_elements: int = 200,
    method: Method = "fem",
    boot_half_length: float = DEFAULT_BOOT_HALF_LENGTH,
    warm_start: Equilibrium | Solved | _State | None = None,
    tol: float = 1e-7,
    max_iter: int = 60,
    mx_iteration: MxIteration = "coupled",
    rtol: float = 1e-9,
    backend: Backend = "auto",
) -> Solved:
    """:func:`equilibrium` without the post-processing: same arguments, returns
    :class:`Solved` (``.turn_radius``, ``.state``, ``.full()``). ``warm_start`` may be
    an :class:`Equilibrium` or a :class:`Solved`."""
    if snow is None:
        snow = LinearSnow()
    Fz, My, Mx, edging_angle_deg, n_elements, b = _validate(
        ski, snow, Fz, My, Mx, edging_angle_deg, n_elements, method, boot_half_length
    )
    max_iter = check_int("max_iter", max_iter, 1, 10_000)
    tol = check_finite_range("tol", tol, 0.0, 1e-2, "", lo_open=True)
    backend = check_backend(backend)
    phi0 = None if edging_angle_deg is None else math.radians(edging_angle_deg)
    disc = discretise(ski_arrays(ski), n_elements, b)
    case = _Case(disc, snow, Fz, My, Mx, phi0, method, tol, max_iter, backend, ski)
    if Mx is not None:
        refused = _refuse_too_large_mx(case)
        if refused is not None:
            return refused
    ws = _warm_state(warm_start)
    if isinstance(snow, GrooveSnow):
        return _solve_groove(
            disc,
            snow,
            Fz=Fz,
            My=My,
            Mx=Mx,
            phi0=phi0,
            method=method,
            warm_start=ws,
            tol=tol,
            max_iter=max_iter,
            given_Mx=Mx is not None,
            backend=backend,
            ski_name=ski.name,
            shooting=(mx_iteration, rtol),
        )
    if method != "fem":
        return _solved(case, _solve_by_shooting(case, ws, mx_iteration, rtol))
    res = solve_fem(
        disc,
        snow,
        Fz=Fz,
        My=My,
        Mx=Mx,
        phi0=phi0,
        warm_start=ws,
        tol=tol,
        max_iter=max_iter,
        backend=backend,
    )
    return _solved(case, res)


def trial_solver(ski: Ski, snow: SnowLaw, *, n_elements: int = 200, backend: Backend = "auto"):
    """``solve(Fz, edging_angle_deg, warm_start) -> Solved``: :func:`solve_equilibrium` for
    a sequence of load cases of one ski on one snow (a turn's radius search), with the
    ski, the snow, the mesh and the backend checked and discretised once; each call
    checks only its load and angle. Other snow laws than those the FE path solves
    directly (the groove law) go through :func:`solve_equilibrium` every time (at
    ``tol``, at most 1e-2). ``tol``: the Newton tolerance (:func:`equilibrium`'s; a
    radius search solves its trials far from the root to a looser one, and those by the
    plain Gauss rule without the contact-aware stage)."""
    _validate(ski, snow, 0.0, 0.0, None, 0.0, n_elements, "fem", DEFAULT_BOOT_HALF_LENGTH)
    backend = check_backend(backend)
    if backend == "auto":  # resolved once (each "auto" reads the environment: ~10 times a trial)
        backend = "numpy" if kernels("auto") is None else "numba"
    n_elements = int(n_elements)
    disc = discretise(ski_arrays(ski), n_elements, DEFAULT_BOOT_HALF_LENGTH)

    def solve(Fz: float, edging_angle_deg: float, warm_start=None, tol: float = 1e-7) -> Solved:
        if isinstance(snow, GrooveSnow):
            return solve_equilibrium(
                ski,
                snow,
                Fz=Fz,
                edging_angle_deg=edging_angle_deg,
                n_elements=n_elements,
                warm_start=warm_start,
                tol=min(tol, 1e-2),  # (the groove law's loosest: solve_equilibrium's limit)
                backend=backend,
            )
        Fz = check_finite_range("Fz", Fz, 0.0, 1e5, "N")
        deg = check_finite_range("edging_angle_deg", edging_angle_deg, -89.0, 89.0, "deg")
        phi0 = math.radians(deg)
        case = _Case(disc, snow, Fz, 0.0, None, phi0, "fem", tol, 60, backend, ski)
        res = solve_fem(
            disc,
            snow,
            Fz=Fz,
            My=0.0,
            Mx=None,
            phi0=phi0,
            warm_start=_warm_state(warm_start),
            tol=tol,
            max_iter=60,
            backend=backend,
            contact_aware=tol <= 1e-7,
        )
        return _solved(case, res)

    solve.disc = disc  # type: ignore[attr-defined]  # (for the starts of the caller's continuation)
    return solve


@dataclass(frozen=True, slots=True)
class _Case:
    """The checked inputs of one :func:`solve_equilibrium` call (its named steps share them)."""

    disc: Discretisation
    snow: SnowLaw
    Fz: float
    My: float
    Mx: float | None
    phi0: float | None
    method: Method
    tol: float
    max_iter: int
    backend: Backend
    ski: Ski


def _solved(case: _Case, res: NewtonResult, status: int | None = None) -> Solved:
    """The :class:`Solved` of a solver's result (status from ``res.converged`` unless given)."""
    if status is None:
        status = CONVERGED if res.converged else NOT_CONVERGED
    return Solved(
        case.disc,
        case.snow,
        res.u,
        res.Mx,
        case.Fz,
        case.My,
        status,
        res.message,
        res.iterations,
        list(res.damping),
        case.method,
        case.Mx is not None,
        res.split or case.method != "fem",
        case.backend,
        case.ski.name,
    )


def _refuse_too_large_mx(case: _Case) -> Solved | None:
    """The refusal (:data:`MX_TOO_LARGE`, at the default start) of a given Mx beyond what
    the snow can resist, (Fz + ski weight) x max half width; None if Mx is below that."""
    ski, Mx = case.ski, cast(float, case.Mx)
    limit = (case.Fz + ski.mass * GRAVITY) * float(ski.half_width.max())
    if abs(Mx) < limit:
        return None
    u0, _ = initial_guess(case.disc, case.snow, Fz=case.Fz, Mx=Mx, phi0=None, backend=case.backend)
    msg = (
        f"no equilibrium: |Mx| = {abs(Mx):.4g} N m exceeds the largest edging moment "
        f"the snow can resist, (Fz + ski weight) x max half width = {limit:.4g} N m"
    )
    logger.warning(msg)
    return _solved(case, NewtonResult(u0, Mx, False, msg, 0, [], []), MX_TOO_LARGE)


def _warm_state(warm_start: Equilibrium | Solved | _State | None) -> _State | None:
    """The state to start from: that of a previous result, or the given state."""
    if isinstance(warm_start, _State):
        return warm_start
    if isinstance(warm_start, (Equilibrium, Solved)):
        return cast(_State, warm_start.state)
    return None


def _solve_by_shooting(case: _Case, ws: _State | None, mx_iteration, rtol) -> NewtonResult:
    """The shooting methods (:func:`~skicarve.analyses.drivers.solve_shooting`), their
    own options checked."""
    if mx_iteration not in MX_ITERATIONS:
        raise InputError("mx_iteration", f"expected one of {', '.join(MX_ITERATIONS)}, got {mx_iteration!r}")
    rtol = check_finite_range("rtol", rtol, 1e-13, 1e-3, "")
    return solve_shooting(
        case.disc,
        case.snow,
        Fz=case.Fz,
        My=case.My,
        Mx=case.Mx,
        phi0=case.phi0,
        method=case.method,
        warm_start=ws,
        tol=case.tol,
        max_iter=case.max_iter,
        mx_iteration=mx_iteration,
        rtol=rtol,
        backend=case.backend,
    )


def _solve_groove(
    disc, snow, *, Fz, My, Mx, phi0, method, warm_start, tol, max_iter, given_Mx, backend, ski_name, shooting
) -> Solved:
    """The groove law: FE (:mod:`skicarve.analyses.groove`), or multiple shooting
    (:func:`~skicarve.analyses.drivers.solve_groove_shooting`; ``shooting``: its
    ``(mx_iteration, rtol)``)."""
    solve = solve_groove
    if method != "fem":
        solve = functools.partial(solve_groove_shooting, method=method, shooting=shooting)
    warm_u = None if warm_start is None else _transfer(warm_start, disc.mesh)
    warm_Mx = None if warm_start is None else (warm_start.Mx if Mx is None else Mx)

    def solve_linear():
        return solve_fem(
            disc,
            LinearSnow(snow.k),
            Fz=Fz,
            My=My,
            Mx=Mx,
            phi0=phi0,
            warm_start=None,
            tol=tol,
            max_iter=max_iter,
            backend=backend,
        )

    res, post = solve(
        disc,
        snow,
        Fz=Fz,
        My=My,
        Mx=Mx,
        phi0=phi0,
        warm_u=warm_u,
        warm_Mx=warm_Mx,
        tol=tol,
        max_iter=max_iter,
        solve_linear=solve_linear,
        backend=backend,
    )
    return Solved(
        disc,
        post,
        res.u,
        res.Mx,
        Fz,
        My,
        CONVERGED if res.converged else NOT_CONVERGED,
        res.message,
        res.iterations,
        list(res.damping),
        method,
        given_Mx,
        backend=backend,
        ski_name=ski_name,
    )
