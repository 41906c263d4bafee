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

import dataclasses
import functools
import logging
import math
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np

from .._errors import InputError, check_finite_range, check_int
from ..model.constants import DEFAULT_BOOT_HALF_LENGTH, GRAVITY
from ..model.groove import GrooveSnow
from ..model.ski import Ski
from ..model.snow import LinearSnow, SnowLaw
from ..solvers.discretisation import Discretisation, discretise
from ..solvers.fem import (
    HermiteMesh,
    NewtonResult,
    snow_torque,
    solve_newton,
)
from ..solvers.shooting import (
    ShootingProblem,
    ShootingResult,
    dense_states,
    shooting_nodes,
    solve_multiple,
    solve_outer,
    solve_simple,
)
from .groove import PostGrooveSnow, solve_groove
from .postprocess import EdgeGeometry, edge_geometry, postprocess
from .result import (
    CONVERGED,
    MAX_PENETRATION,
    MX_TOO_LARGE,
    NOT_CONVERGED,
    UNBALANCED,
    Equilibrium,
    Method,
    _State,
)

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
        raise InputError("snow", f"expected a snow law such as LinearSnow, got "
                                 f"{type(snow).__name__}")
    Fz = check_finite_range("Fz", Fz, 0.0, 1e5, "N")
    My = check_finite_range("My", My, -1e4, 1e4, "N m")
    if (Mx is None) == (edging_angle_deg is None):
        raise InputError("Mx", "give exactly one of Mx and edging_angle_deg")
    if Mx is not None:
        Mx = check_finite_range("Mx", Mx, -1e4, 1e4, "N m")
    if edging_angle_deg is not None:
        edging_angle_deg = check_finite_range("edging_angle_deg", edging_angle_deg, -89.0, 89.0,
                                              "deg")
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


def _uniform_edge_penetration(q, t, w, k):
    """Edge penetration e0 [m] of a section of half width w carrying the line force q
    [N/m] at uniform tilt t = tan φ ≥ 0 (closed form of the linear law)."""
    if t * 2.0 * w > 0:
        e_tri = math.sqrt(2.0 * t * q / k)
        if e_tri <= 2.0 * w * t:
            return e_tri
    return q / (2.0 * w * k) + t * w


def initial_guess(disc: Discretisation, snow: SnowLaw, *, Fz: float, Mx: float | None,
                  phi0: float | None) -> tuple[np.ndarray, float]:
    """Default start: the ski conforms to its sidecut at uniform tilt.

    Between the widest points the loaded edge penetrates uniformly by ``e0``, with
    ``e0`` balancing the skier's force and the ski's weight (closed form of the
    linear law); beyond them h is held constant, so tip and tail rise.  Given Mx
    instead of φ(0), the tilt comes from the lever arm Mx/Fz of the snow force.
    The start value of an unknown Mx balances the snow torque of the start.
    """
    ski = disc.ski
    Lc, w_mean, W, C, dW, dC = disc.start_profile
    k = snow.k
    weight = ski.mass * GRAVITY
    t_max = math.tan(math.radians(85.0))
    if phi0 is None:
        q = (Fz + weight) / Lc
        lever = abs(Mx) / max(Fz + weight, 1e-9)
        cw = 3.0 * (w_mean - lever)
        t_tri = 2.0 * q / (k * cw * cw) if cw > 1e-4 else t_max
        t_full = abs(Mx) / (k * (2.0 / 3.0) * w_mean**3 * Lc)
        e_full = q / (2.0 * w_mean * k)
        t = t_full if t_full * w_mean < e_full else min(t_tri, t_max)
        t = math.copysign(t, Mx) if Mx != 0 else 0.0
        phi_start = math.atan(t)
    else:
        phi_start = phi0
        t = math.tan(phi0)
    q = (Fz + weight * math.cos(phi_start)) / Lc
    e0 = _uniform_edge_penetration(q, abs(t), w_mean, k)
    u = np.zeros((W.size, 4))
    u[:, 0] = W * abs(t) - e0 - C
    u[:, 1] = dW * abs(t) - dC
    u[:, 2] = phi_start
    u = u.ravel()
    if Mx is not None:
        return u, Mx
    return u, -snow_torque(disc.sections, snow, u)


def _transfer(state: _State, mesh: HermiteMesh) -> np.ndarray:
    """Interpolate a warm-start state onto ``mesh``."""
    if state.nodes.size == mesh.nodes.size and np.allclose(state.nodes, mesh.nodes):
        return state.u.copy()
    old = HermiteMesh(state.nodes)
    u = np.zeros((mesh.nodes.size, 4))
    for fi in (0, 1):
        u[:, 2 * fi] = old.evaluate(state.u, mesh.nodes, fi, 0)
        u[:, 2 * fi + 1] = old.evaluate(state.u, mesh.nodes, fi, 1)
    return u.ravel()


def _solve_fem(disc, snow, *, Fz, My, Mx, phi0, warm_start, tol, max_iter):
    problem = disc.problem(snow, Fz=Fz, My=My, Mx=Mx, phi0=phi0)
    attempts = []
    if warm_start is not None:
        attempts.append(("warm start", lambda: (_transfer(warm_start, disc.mesh),
                                                warm_start.Mx if Mx is None else Mx)))
    attempts.append(("default start", lambda: initial_guess(disc, snow, Fz=Fz, Mx=Mx, phi0=phi0)))
    total_it = 0
    res: NewtonResult | None = None
    for label, start in attempts:
        u0, Mx0 = start()
        res = solve_newton(problem, u0, Mx0, tol=tol, max_iter=max_iter)
        total_it += res.iterations
        if res.converged:
            res.iterations = total_it
            return res
        logger.info("Newton from %s failed: %s", label, res.message)
    logger.info("falling back to load continuation")
    cont = _continuation(disc, snow, Fz=Fz, My=My, Mx=Mx, phi0=phi0, tol=tol, max_iter=max_iter)
    if cont is not None:
        cont.iterations += total_it
        return cont
    res.iterations = total_it
    res.message += "; load continuation failed too"
    return res


def _load_ramp(solve_at, s_start: float = 0.1, ds_max: float = 0.5):
    """Load continuation: solve at load fractions s = s_start ... 1, each from the last
    solution, doubling the step after a success (up to ``ds_max``) and halving it after
    a failure (down to 1e-3).

    ``solve_at(s, previous)`` returns ``(result, iterations)``, with ``result`` None when
    that fraction did not converge; ``previous`` is the last converged result (None at
    first). Returns ``(result at s = 1 or None, total iterations)``.
    """
    s, ds, last, its = 0.0, s_start, None, 0
    while s < 1.0:
        st = min(1.0, s + ds)
        res, n = solve_at(st, last)
        its += n
        if res is not None:
            s, last = st, res
            ds = min(2.0 * ds, ds_max)
        else:
            ds *= 0.5
            if ds < 1e-3:
                return None, its
    return last, its


def _continuation(disc, snow, *, Fz, My, Mx, phi0, tol, max_iter):
    """FE load continuation: Fz, My and Mx (or φ0) ramped up by :func:`_load_ramp`."""
    def solve_at(st, last):
        kw = dict(Fz=st * Fz, Mx=None if Mx is None else st * Mx,
                  phi0=None if phi0 is None else st * phi0)
        prob = disc.problem(snow, My=st * My, **kw)
        u0, M0 = initial_guess(disc, snow, **kw) if last is None else (last.u, last.Mx)
        res = solve_newton(prob, u0, M0 if Mx is None else kw["Mx"], tol=tol, max_iter=max_iter)
        return (res if res.converged else None), res.iterations

    res, its = _load_ramp(solve_at)
    if res is None:
        return None
    res.iterations = its
    res.message = "converged (after load continuation)"
    return res


def _shoot(prob, method, start, Mx0, phi0, Mx_given, tol, max_iter, mx_iteration) -> ShootingResult:
    """One shooting solve from the state arrays of ``start`` (an Equilibrium)."""
    i0 = int(np.argmin(np.abs(start.x)))
    fields = (start.h, start.psi, start.M, start.Q, start.phi, start.N)
    y0 = np.array([f[i0] for f in fields])
    if phi0 is not None:
        y0[4] = phi0
    if method == "shooting":
        if phi0 is not None and mx_iteration == "outer":
            return solve_outer(prob, y0, Mx0, phi0=phi0, tol=tol, max_iter=max_iter)
        return solve_simple(prob, y0, Mx0 if Mx_given is None else Mx_given, phi0=phi0, tol=tol,
                            max_iter=max_iter)
    nodes = shooting_nodes(prob)
    Y0 = np.column_stack([np.interp(nodes, start.x, f) for f in fields])
    if phi0 is not None:
        Y0[:, 4] = np.where(np.abs(nodes) < 1e-12, phi0, Y0[:, 4])
    return solve_multiple(prob, nodes, Y0, Mx0 if Mx_given is None else Mx_given, phi0=phi0,
                          tol=tol, max_iter=max_iter)


def _solve_shooting(disc, snow, *, Fz, My, Mx, phi0, method, warm_start, tol, max_iter,
                    mx_iteration, rtol) -> NewtonResult:
    """Shooting solve (docs/model.md §4, the paper's method) returned as FE nodal dofs."""
    ski = disc.ski
    prob = ShootingProblem(ski, snow, Fz=Fz, My=My, boot_half_length=disc.boot_half_length,
                           rtol=rtol)
    if mx_iteration == "outer" and method == "multiple-shooting":
        raise InputError("mx_iteration", "'outer' is the paper's iteration for simple shooting "
                                         "(method='shooting')")

    def start_from(u, M0, frac=1.0):
        """The shooting start (states M, Q, N included) of the dofs u under the loads
        scaled by ``frac``."""
        return postprocess(disc, snow, u, M0, Fz=frac * Fz, My=frac * My, status=NOT_CONVERGED,
                           message="start", iterations=0, n_width=3)

    starts = []
    if warm_start is not None:
        starts.append(("warm start", lambda: (_transfer(warm_start, disc.mesh),
                                               warm_start.Mx if Mx is None else Mx)))
    starts.append(("default start", lambda: initial_guess(disc, snow, Fz=Fz, Mx=Mx, phi0=phi0)))
    total, res = 0, None
    for label, make in starts:
        u, M0 = make()
        res = _shoot(prob, method, start_from(u, M0), M0, phi0, Mx, tol, max_iter, mx_iteration)
        total += res.iterations
        if res.converged:
            break
        logger.info("%s from %s failed: %s", method, label, res.message)
    if not res.converged:
        # load continuation: the loads (and the edging) ramped up as for FE
        def solve_at(st, last):
            sub = ShootingProblem(ski, snow, Fz=st * Fz, My=st * My,
                                  boot_half_length=disc.boot_half_length, rtol=rtol)
            if last is None:
                u, M0 = initial_guess(disc, snow, Fz=st * Fz, Mx=None if Mx is None else st * Mx,
                                      phi0=None if phi0 is None else st * phi0)
            else:  # the last solution, its M, Q, N under this fraction's loads
                u, M0, _ = last
            r = _shoot(sub, method, start_from(u, M0, st), M0, None if phi0 is None else st * phi0,
                       None if Mx is None else st * Mx, tol, max_iter, mx_iteration)
            ys = dense_states(sub, r, disc.mesh.nodes) if r.converged else None
            if ys is None:
                return None, r.iterations
            return (_dofs_from_states(disc, ys), r.Mx, r), r.iterations

        # steps of at most a quarter of the load: a shooting start far from the solution
        # blows up where the FE Newton would still be damped back
        ramped, n = _load_ramp(solve_at, ds_max=0.25)
        total += n
        if ramped is not None:
            res = ramped[2]
            res.message = "converged (after load continuation)"
    if not res.converged:
        u, M0 = initial_guess(disc, snow, Fz=Fz, Mx=Mx, phi0=phi0)
        return NewtonResult(u, M0, False, f"{method}: {res.message}", total, res.damping, res.norms)
    ys = dense_states(prob, res, disc.mesh.nodes)
    if ys is None:
        u, M0 = initial_guess(disc, snow, Fz=Fz, Mx=Mx, phi0=phi0)
        return NewtonResult(u, M0, False, f"{method}: the final integration failed", total,
                            res.damping, res.norms)
    msg = res.message
    if res.outer_iterations:
        msg += f" ({res.outer_iterations} outer Mx iterations)"
    return NewtonResult(_dofs_from_states(disc, ys), res.Mx, True, msg, total, res.damping,
                        res.norms)


def _dofs_from_states(disc, ys) -> np.ndarray:
    """FE nodal dofs (h, h', φ, φ') from states (h, ψ, M, Q, φ, N) at the mesh nodes."""
    nodes = disc.mesh.nodes
    u = np.empty((nodes.size, 4))
    u[:, 0], u[:, 1], u[:, 2] = ys[:, 0], ys[:, 1], ys[:, 4]
    u[:, 3] = ys[:, 5] / disc.ski.interp("GJ", nodes)
    return u.ravel()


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
    return solve_equilibrium(ski, snow, Fz=Fz, My=My, Mx=Mx, edging_angle_deg=edging_angle_deg,
                             n_elements=n_elements, method=method,
                             boot_half_length=boot_half_length, warm_start=warm_start, tol=tol,
                             max_iter=max_iter, mx_iteration=mx_iteration,
                             rtol=rtol).full(n_width)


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
        return edge_geometry(self.disc, self.u)

    @property
    def turn_radius(self) -> float | None:
        """Radius [m] of the least-squares circle of the loaded edge (as Equilibrium's)."""
        return self._edge.turn_radius

    @property
    def depth(self) -> float:
        """Deepest point of the loaded edge below the snow surface [m] (on the x grid)."""
        return self._edge.depth

    @property
    def inside_model(self) -> bool:
        """False when the loaded edge sinks deeper than MAX_PENETRATION (on the x grid)."""
        return self.depth <= MAX_PENETRATION

    def full(self, n_width: int = 41) -> Equilibrium:
        """Post-process into an :class:`Equilibrium` (with the a-posteriori checks)."""
        n_width = check_int("n_width", n_width, 3, 10_001)
        out = postprocess(self.disc, self.snow, self.u, self.Mx, Fz=self.Fz, My=self.My,
                          status=self.status, message=self.message,
                          iterations=self.iterations, damping=self.damping, method=self.method,
                          n_width=n_width, split=self.split)
        status, message = self._checked(out)
        if status != out.status or message != out.message:
            out = dataclasses.replace(out, status=status, message=message)
        if not out.converged:
            logger.warning("equilibrium did not converge: %s", out.message)
        return out

    def _checked(self, out: Equilibrium) -> tuple[int, str]:
        """The status and message after the a-posteriori checks: the global balance (of
        every method), and the hint on a too large given Mx."""
        status, message = out.status, out.message
        load = self.Fz + self.disc.ski.mass * GRAVITY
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
                why = "lost accuracy (refine the mesh, or a smaller unloading stiffness)"
            else:
                why = "the mesh does not resolve the contact; try more elements"
            message = (f"{what}: the solution fails the global force balance by "
                       f"{out.force_residual:.3g} N ({off:.1%} of the load): {why}")
        if (status != CONVERGED and self.given_Mx and self.method == "fem" and self.iterations > 0
                and off <= BALANCE_TOL):
            message += (f" (Mx = {self.Mx:g} N m may be more than the snow can resist "
                        f"under Fz = {self.Fz:g} N: the ski turns onto its edge)")
        return status, message


#: Largest global force residual, relative to Fz + the ski's weight, of a result reported
#: as converged (issue 12: "converged means balanced"); the contact-aware quadrature
#: keeps FE results within a tenth of it (``solvers.fem.QUADRATURE_BUDGET``).
BALANCE_TOL = 1e-3


def solve_equilibrium(ski: Ski, snow: SnowLaw | None = None, *, Fz: float, My: float = 0.0,
                      Mx: float | None = None, edging_angle_deg: float | None = None,
                      n_elements: int = 200, method: Method = "fem",
                      boot_half_length: float = DEFAULT_BOOT_HALF_LENGTH,
                      warm_start: Equilibrium | Solved | _State | None = None,
                      tol: float = 1e-7, max_iter: int = 60,
                      mx_iteration: MxIteration = "coupled", rtol: float = 1e-9) -> Solved:
    """:func:`equilibrium` without the post-processing: same arguments, returns
    :class:`Solved` (``.turn_radius``, ``.state``, ``.full()``). ``warm_start`` may be
    an :class:`Equilibrium` or a :class:`Solved`."""
    if snow is None:
        snow = LinearSnow()
    Fz, My, Mx, edging_angle_deg, n_elements, b = _validate(
        ski, snow, Fz, My, Mx, edging_angle_deg, n_elements, method, boot_half_length)
    max_iter = check_int("max_iter", max_iter, 1, 10_000)
    tol = check_finite_range("tol", tol, 0.0, 1e-2, "", lo_open=True)
    phi0 = None if edging_angle_deg is None else math.radians(edging_angle_deg)
    disc = discretise(ski, n_elements, b)

    def solved(res, status=None):
        if status is None:
            status = CONVERGED if res.converged else NOT_CONVERGED
        return Solved(disc, snow, res.u, res.Mx, Fz, My, status, res.message,
                      res.iterations, list(res.damping), method, Mx is not None,
                      res.split or method != "fem")

    if Mx is not None:
        limit = (Fz + ski.mass * GRAVITY) * float(ski.half_width.max())
        if abs(Mx) >= limit:
            u0, _ = initial_guess(disc, snow, Fz=Fz, Mx=Mx, phi0=None)
            msg = (f"no equilibrium: |Mx| = {abs(Mx):.4g} N m exceeds the largest edging moment "
                   f"the snow can resist, (Fz + ski weight) x max half width = {limit:.4g} N m")
            logger.warning(msg)
            return solved(NewtonResult(u0, Mx, False, msg, 0, [], []), MX_TOO_LARGE)
    ws: _State | None
    if isinstance(warm_start, _State):
        ws = warm_start
    else:
        ws = warm_start.state if isinstance(warm_start, (Equilibrium, Solved)) else None
    if isinstance(snow, GrooveSnow):
        return _solve_groove(disc, snow, Fz=Fz, My=My, Mx=Mx, phi0=phi0, method=method,
                             warm_start=ws, tol=tol, max_iter=max_iter, given_Mx=Mx is not None)
    if method != "fem":
        if mx_iteration not in MX_ITERATIONS:
            raise InputError("mx_iteration", f"expected one of {', '.join(MX_ITERATIONS)}, got "
                                             f"{mx_iteration!r}")
        rtol = check_finite_range("rtol", rtol, 1e-13, 1e-3, "")
        res = _solve_shooting(disc, snow, Fz=Fz, My=My, Mx=Mx, phi0=phi0, method=method,
                              warm_start=ws, tol=tol, max_iter=max_iter,
                              mx_iteration=mx_iteration, rtol=rtol)
    else:
        res = _solve_fem(disc, snow, Fz=Fz, My=My, Mx=Mx, phi0=phi0, warm_start=ws, tol=tol,
                         max_iter=max_iter)
    return solved(res)


def _solve_groove(disc, snow, *, Fz, My, Mx, phi0, method, warm_start, tol, max_iter,
                  given_Mx) -> Solved:
    """The groove law (:mod:`skicarve.analyses.groove`), FE only."""
    if method != "fem":
        raise InputError("method", "the groove law is solved by finite elements only "
                                   "(method='fem')")
    warm_u = None if warm_start is None else _transfer(warm_start, disc.mesh)
    warm_Mx = None if warm_start is None else (warm_start.Mx if Mx is None else Mx)

    def solve_linear():
        return _solve_fem(disc, LinearSnow(snow.k), Fz=Fz, My=My, Mx=Mx, phi0=phi0,
                          warm_start=None, tol=tol, max_iter=max_iter)

    res, post = solve_groove(disc, snow, Fz=Fz, My=My, Mx=Mx, phi0=phi0, warm_u=warm_u,
                             warm_Mx=warm_Mx, tol=tol, max_iter=max_iter,
                             solve_linear=solve_linear)
    return Solved(disc, post, res.u, res.Mx, Fz, My, CONVERGED if res.converged else NOT_CONVERGED,
                  res.message, res.iterations, list(res.damping), method, given_Mx)


def extrapolated_state(a: Solved, b: Solved, s: float) -> _State:
    """The start ``a + s (b − a)`` between two solutions on the same mesh (a warm start
    for the next equilibrium of a continuation, e.g. the turn-radius iteration)."""
    return _State(b.disc.mesh.nodes, np.asarray(a.u) + s * (np.asarray(b.u) - np.asarray(a.u)),
                  float(a.Mx + s * (b.Mx - a.Mx)))
