"""How an equilibrium is solved: the default start, and the fallback sequence (warm start,
default start, load continuation) around the FE and the shooting solvers.

:mod:`skicarve.analyses.equilibrium` validates the input and calls :func:`solve_fem` or
:func:`solve_shooting`; both return the FE nodal dofs as a
:class:`~skicarve.solvers.fem.NewtonResult`.
"""

from __future__ import annotations

import logging
import math
from typing import TYPE_CHECKING, cast

import numpy as np

from .._errors import InputError, check_finite_range
from ..model.constants import GRAVITY
from ..model.snow import SnowLaw
from ..solvers.backend import Backend, numba_wanted
from ..solvers.discretisation import Discretisation
from ..solvers.fem import NewtonResult, snow_torque, solve_newton
from ..solvers.mesh import HermiteMesh
from ..solvers.shooting import (
    ShootingProblem,
    ShootingResult,
    dense_states,
    shooting_nodes,
    solve_multiple,
    solve_outer,
    solve_simple,
)
from .postprocess import postprocess
from .result import NOT_CONVERGED, _State

if TYPE_CHECKING:
    from .result import Equilibrium
    from .solved import Solved

logger = logging.getLogger(__name__)


def _uniform_edge_penetration(q, t, w, k):
    """Edge penetration e0 [m] of a section of half width w carrying the line force q
    [N/m] at uniform tilt t = tan φ ≥ 0 (closed form of the linear law)."""
    if t * 2.0 * w > 0:
        e_tri = math.sqrt(2.0 * t * q / k)
        if e_tri <= 2.0 * w * t:
            return e_tri
    return q / (2.0 * w * k) + t * w


def initial_guess(
    disc: Discretisation,
    snow: SnowLaw,
    *,
    Fz: float,
    Mx: float | None,
    phi0: float | None,
    backend: Backend = "auto",
) -> tuple[np.ndarray, float]:
    """Default start: the ski conforms to its sidecut at uniform tilt.

    Between the widest points the loaded edge penetrates uniformly by ``e0``, with
    ``e0`` balancing the skier's force and the ski's weight (closed form of the
    linear law); beyond them h is held constant, so tip and tail rise.  Given Mx
    instead of φ(0), the tilt comes from the lever arm Mx/Fz of the snow force.
    The start value of an unknown Mx balances the snow torque of the start.
    """
    Lc, w_mean, W, C, dW, dC = disc.start_profile
    k = snow.k
    weight = disc.arrays.mass * GRAVITY
    t_max = math.tan(math.radians(85.0))
    if phi0 is None:
        if Mx is None:
            raise ValueError("give Mx or phi0")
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
    u = conforming_dofs(disc, snow, Fz, phi_start, t)
    if Mx is not None:
        return u, Mx
    return u, -snow_torque(disc.sections, snow, u, backend=backend)


def conforming_dofs(disc: Discretisation, snow: SnowLaw, Fz: float, phi: float, t: float) -> np.ndarray:
    """The dofs of :func:`initial_guess`'s start at the tilt φ [rad] (``t`` its tangent):
    the ski conforming to its sidecut, the loaded edge penetrating uniformly between the
    widest points by the depth that balances Fz [N] and the ski's weight."""
    Lc, w_mean, W, C, dW, dC = disc.start_profile
    q = (Fz + disc.arrays.mass * GRAVITY * math.cos(phi)) / Lc
    e0 = _uniform_edge_penetration(q, abs(t), w_mean, snow.k)
    u = np.zeros((W.size, 4))
    u[:, 0] = W * abs(t) - e0 - C
    u[:, 1] = dW * abs(t) - dC
    u[:, 2] = phi
    return u.ravel()


def _transfer(state: _State, mesh: HermiteMesh) -> np.ndarray:
    """Interpolate a warm-start state onto ``mesh``."""
    if state.nodes is mesh.nodes or (
        state.nodes.size == mesh.nodes.size and np.allclose(state.nodes, mesh.nodes)
    ):
        return state.u.copy()
    old = HermiteMesh(state.nodes)
    u = np.zeros((mesh.nodes.size, 4))
    for fi in (0, 1):
        u[:, 2 * fi] = old.evaluate(state.u, mesh.nodes, fi, 0)
        u[:, 2 * fi + 1] = old.evaluate(state.u, mesh.nodes, fi, 1)
    return u.ravel()


def _fallbacks(what: str, starts, solve_from, solve_at, ds_max: float):
    """The fallback sequence of every solver: Newton from each of ``starts`` in turn (the
    warm start, then the default start), and when none converges, load continuation
    (:func:`_load_ramp` over ``solve_at``, in steps of at most ``ds_max``).

    ``starts`` are ``(label, make)`` with ``make() -> (u0, Mx0)``; ``solve_from(u0, Mx0)``
    returns a result with ``converged``, ``iterations`` and ``message``. Returns
    ``(result, ramped, iterations)``: the converged start's result (``ramped`` None), or
    the last start's result with the ramp's (None if it failed too); ``iterations``
    counts all of them.
    """
    total, res = 0, None
    for label, make in starts:
        res = solve_from(*make())
        total += res.iterations
        if res.converged:
            return res, None, total
        logger.info("%s from %s failed: %s", what, label, res.message)
    logger.info("%s: falling back to load continuation", what)
    ramped, n = _load_ramp(solve_at, ds_max=ds_max)
    return res, ramped, total + n


def _starts(disc, snow, warm_start, *, Fz, Mx, phi0, backend):
    """The starts of :func:`_fallbacks`: the warm start (if any), the default start."""
    starts = []
    if warm_start is not None:
        starts.append(
            ("warm start", lambda: (_transfer(warm_start, disc.mesh), warm_start.Mx if Mx is None else Mx))
        )
    starts.append(
        ("default start", lambda: initial_guess(disc, snow, Fz=Fz, Mx=Mx, phi0=phi0, backend=backend))
    )
    return starts


def solve_fem(disc, snow, *, Fz, My, Mx, phi0, warm_start, tol, max_iter, backend, contact_aware=True):
    """FE Newton (:func:`~skicarve.solvers.fem.solve_newton`) through the fallback sequence
    (:func:`_fallbacks`); ``contact_aware=False`` leaves out the contact-aware stage from
    a warm or the default start (a loose trial of a radius search)."""
    problem = disc.problem(snow, Fz=Fz, My=My, Mx=Mx, phi0=phi0, backend=backend)
    res, ramped, total = _fallbacks(
        "Newton",
        _starts(disc, snow, warm_start, Fz=Fz, Mx=Mx, phi0=phi0, backend=backend),
        lambda u0, Mx0: solve_newton(
            problem, u0, Mx0, tol=tol, max_iter=max_iter, contact_aware=contact_aware
        ),
        _fe_ramp_step(
            disc, snow, Fz=Fz, My=My, Mx=Mx, phi0=phi0, tol=tol, max_iter=max_iter, backend=backend
        ),
        ds_max=0.5,
    )
    if ramped is not None:
        res = ramped
        res.message = "converged (after load continuation)"
    elif not res.converged:
        res.message += "; load continuation failed too"
    res.iterations = total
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


def _fe_ramp_step(disc, snow, *, Fz, My, Mx, phi0, tol, max_iter, backend):
    """``solve_at`` of :func:`_load_ramp` for FE: Fz, My and Mx (or φ0) scaled by the load
    fraction, each Newton from the last fraction's solution."""

    def solve_at(st, last):
        kw = dict(Fz=st * Fz, Mx=None if Mx is None else st * Mx, phi0=None if phi0 is None else st * phi0)
        prob = disc.problem(snow, My=st * My, backend=backend, **kw)
        u0, M0 = initial_guess(disc, snow, backend=backend, **kw) if last is None else (last.u, last.Mx)
        res = solve_newton(prob, u0, M0 if Mx is None else kw["Mx"], tol=tol, max_iter=max_iter)
        return (res if res.converged else None), res.iterations

    return solve_at


def _continuation(disc, snow, *, Fz, My, Mx, phi0, tol, max_iter, backend="auto"):
    """FE load continuation alone: Fz, My and Mx (or φ0) ramped up by :func:`_load_ramp`."""
    res, its = _load_ramp(
        _fe_ramp_step(disc, snow, Fz=Fz, My=My, Mx=Mx, phi0=phi0, tol=tol, max_iter=max_iter, backend=backend)
    )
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
        return solve_simple(
            prob, y0, Mx0 if Mx_given is None else Mx_given, phi0=phi0, tol=tol, max_iter=max_iter
        )
    nodes = shooting_nodes(prob)
    Y0 = np.column_stack([np.interp(nodes, start.x, f) for f in fields])
    if phi0 is not None:
        Y0[:, 4] = np.where(np.abs(nodes) < 1e-12, phi0, Y0[:, 4])
    return solve_multiple(
        prob, nodes, Y0, Mx0 if Mx_given is None else Mx_given, phi0=phi0, tol=tol, max_iter=max_iter
    )


def solve_shooting(
    disc, snow, *, Fz, My, Mx, phi0, method, warm_start, tol, max_iter, mx_iteration, rtol, backend
) -> NewtonResult:
    """Shooting solve (docs/model.md §4, the paper's method) returned as FE nodal dofs."""
    if mx_iteration == "outer" and method == "multiple-shooting":
        raise InputError(
            "mx_iteration", "'outer' is the paper's iteration for simple shooting (method='shooting')"
        )
    run = _ShootingRun(disc, snow, Fz, My, Mx, phi0, method, tol, max_iter, mx_iteration, rtol, backend)
    # the load ramp in steps of at most a quarter of the load: a shooting start far from
    # the solution blows up where the FE Newton would still be damped back
    res, ramped, total = _fallbacks(
        method,
        _starts(disc, snow, warm_start, Fz=Fz, Mx=Mx, phi0=phi0, backend=backend),
        run.full_load,
        run.solve_at,
        ds_max=0.25,
    )
    if ramped is not None:
        res = ramped[2]
        res.message = "converged (after load continuation)"
    return run.outcome(res, total)


class _ShootingRun:
    """One shooting solve's loads and options, and its steps: a start from FE dofs, a
    solve at the full load, one fraction of the load continuation, the outcome."""

    def __init__(self, disc, snow, Fz, My, Mx, phi0, method, tol, max_iter, mx_iteration, rtol, backend):
        self.disc, self.snow, self.Fz, self.My, self.Mx, self.phi0 = disc, snow, Fz, My, Mx, phi0
        self.method, self.tol, self.max_iter, self.mx_iteration = method, tol, max_iter, mx_iteration
        self.rtol, self.backend = rtol, backend
        self.prob = self.problem(1.0)

    def problem(self, frac: float) -> ShootingProblem:
        """The shooting problem under the loads scaled by ``frac``."""
        disc = self.disc
        return ShootingProblem(
            disc.arrays,
            self.snow,
            Fz=frac * self.Fz,
            My=frac * self.My,
            boot_half_length=disc.boot_half_length,
            rtol=self.rtol,
            backend=self.backend,
        )

    def start_from(self, u, M0, frac=1.0):
        """The shooting start (states M, Q, N included) of the dofs u under the loads
        scaled by ``frac``."""
        return postprocess(
            self.disc,
            self.snow,
            u,
            M0,
            Fz=frac * self.Fz,
            My=frac * self.My,
            status=NOT_CONVERGED,
            message="start",
            iterations=0,
            n_width=3,
            backend=self.backend,
        )

    def shoot(self, prob, start, M0, phi0, Mx):
        return _shoot(prob, self.method, start, M0, phi0, Mx, self.tol, self.max_iter, self.mx_iteration)

    def full_load(self, u, M0):
        """The solve at the full load from the dofs u and the moment M0."""
        return self.shoot(self.prob, self.start_from(u, M0), M0, self.phi0, self.Mx)

    def solve_at(self, st, last):
        """One load fraction of the continuation: the loads (and the edging) scaled by
        ``st``, from the last fraction's solution and its M, Q, N under these loads."""
        disc, Mx, phi0 = self.disc, self.Mx, self.phi0
        sub = self.problem(st)
        if last is None:
            u, M0 = initial_guess(
                disc,
                self.snow,
                Fz=st * self.Fz,
                Mx=None if Mx is None else st * Mx,
                phi0=None if phi0 is None else st * phi0,
                backend=self.backend,
            )
        else:
            u, M0, _ = last
        r = self.shoot(
            sub,
            self.start_from(u, M0, st),
            M0,
            None if phi0 is None else st * phi0,
            None if Mx is None else st * Mx,
        )
        ys = dense_states(sub, r, disc.mesh.nodes) if r.converged else None
        if ys is None:
            return None, r.iterations
        return (_dofs_from_states(disc, ys), r.Mx, r), r.iterations

    def outcome(self, res, total: int) -> NewtonResult:
        """The NewtonResult of the final shooting result (the initial guess when it failed)."""
        disc, method = self.disc, self.method
        if not res.converged:
            u, M0 = initial_guess(
                disc, self.snow, Fz=self.Fz, Mx=self.Mx, phi0=self.phi0, backend=self.backend
            )
            return NewtonResult(u, M0, False, f"{method}: {res.message}", total, res.damping, res.norms)
        ys = dense_states(self.prob, res, disc.mesh.nodes)
        if ys is None:
            u, M0 = initial_guess(
                disc, self.snow, Fz=self.Fz, Mx=self.Mx, phi0=self.phi0, backend=self.backend
            )
            return NewtonResult(
                u, M0, False, f"{method}: the final integration failed", total, res.damping, res.norms
            )
        msg = res.message
        if res.outer_iterations:
            msg += f" ({res.outer_iterations} outer Mx iterations)"
        return NewtonResult(_dofs_from_states(disc, ys), res.Mx, True, msg, total, res.damping, res.norms)


def _dofs_from_states(disc, ys) -> np.ndarray:
    """FE nodal dofs (h, h', φ, φ') from states (h, ψ, M, Q, φ, N) at the mesh nodes."""
    nodes = disc.mesh.nodes
    u = np.empty((nodes.size, 4))
    u[:, 0], u[:, 1], u[:, 2] = ys[:, 0], ys[:, 1], ys[:, 4]
    u[:, 3] = ys[:, 5] / disc.arrays.interp("GJ", nodes)
    return u.ravel()


#: Points of the uniform grid on which the groove law's floor of a shooting solution is
#: tabulated for the post-processing (with the post's own points; 0.1 mm apart on a
#: 1.7 m ski: the floor's error, quadratic in the spacing, is then below 1e-10 m).
FLOOR_TABLE_POINTS = 16001


def solve_groove_shooting(
    disc, snow, *, Fz, My, Mx, phi0, warm_u, warm_Mx, tol, max_iter, solve_linear, method, shooting, backend
):
    """The groove law by multiple shooting from the shovel
    (:mod:`skicarve.solvers.shooting_groove`), returned as FE nodal dofs with the
    post-processing law of the FE groove solve (its floor evaluated on the dofs).

    Arguments as :func:`skicarve.analyses.groove.solve_groove`'s, plus ``method`` and
    ``shooting = (mx_iteration, rtol)``. The start is ``warm_u, warm_Mx`` when given, else
    ``solve_linear()``, the FE solution of the linear law with the same k. Returns
    ``(NewtonResult, PostGrooveSnow)``.
    """
    from ..model.groove import section_penetrations, straight_running, track_layout
    from ..solvers.backend import kernels
    from ..solvers.shooting_groove import (
        KU_INF_MESSAGE,
        GrooveShootingProblem,
        groove_dense_states,
        solve_groove_multiple,
    )
    from .groove import GrooveInfo, PostGrooveSnow, _FloorTable, _post, loaded_side

    if method == "shooting":
        raise InputError(
            "method",
            "the groove law is solved by 'fem' or 'multiple-shooting' (simple shooting from the "
            "binding cannot carry the groove's history, which starts at the shovel)",
        )
    mx_iteration, rtol = shooting
    rtol = check_finite_range("rtol", rtol, 1e-13, 1e-3, "")
    if mx_iteration != "coupled":
        raise InputError(
            "mx_iteration", "the groove law by multiple shooting solves Mx as a Newton unknown ('coupled')"
        )
    if math.isinf(snow.ku):  # (first: with or without the kernels, the same answer)
        raise InputError("method", KU_INF_MESSAGE)
    if backend == "auto" and kernels(backend) is None and numba_wanted():
        # "auto" serves the numpy code while the kernels are built in the background, but
        # this method has no numpy path: compile them here (once per installation)
        logger.warning("the groove law by multiple shooting needs the compiled kernels: compiling them now")
        backend = "numba"
    if kernels(backend) is None:
        raise InputError(
            "backend",
            "the groove law by multiple shooting needs the compiled kernels (numba: pip install "
            "skicarve[fast]); use the FE method instead (method='fem'; at the CLI --method fem)",
        )
    sigma = loaded_side(phi0, Mx)
    straight = straight_running(phi0, Mx)  # schuss: the tracks are lines of constant y
    tracks, wc = track_layout(float(np.max(disc.arrays.half_width)), snow.n_tracks, straight)
    info = GrooveInfo()
    its = 0
    if warm_u is None:
        lin = solve_linear()
        if not lin.converged:
            return lin, _post(snow, disc, lin.u, sigma, tracks, info, backend, wc=wc)
        u, M0, its = lin.u, lin.Mx, lin.iterations
    else:
        u, M0 = np.asarray(warm_u, float), float(warm_Mx)
    prob = GrooveShootingProblem(
        disc.arrays, snow, Fz=Fz, My=My, boot_half_length=disc.boot_half_length, sigma=sigma, rtol=rtol,
        straight=straight,
    )  # fmt: skip
    start = postprocess(
        disc, snow, u, M0, Fz=Fz, My=My, status=NOT_CONVERGED, message="start", iterations=0, n_width=3,
        backend=backend,
    )  # fmt: skip
    nodes = prob.nodes()
    Y0 = np.column_stack(
        [np.interp(nodes, start.x, f) for f in (start.h, start.psi, start.M, start.Q, start.phi, start.N)]
    )
    if phi0 is not None:
        Y0[int(np.argmin(np.abs(nodes))), 4] = phi0
    res = solve_groove_multiple(
        prob, nodes, Y0, M0 if Mx is None else Mx, phi0=phi0, tol=tol, max_iter=max_iter
    )
    info.outer_iterations, info.newton_iterations = 1, [its, res.iterations]
    its += res.iterations
    info.floor_changes, info.converged = list(res.norms), res.converged
    nodes_x = disc.mesh.nodes
    # the floor of the post-processing from the shooting's own states on a fine grid and
    # the kinks of the data (the FE's floor, a maximum over its Gauss points, misses the
    # balance by up to 1e-3 of the load on this solution: docs/model.md §4)
    grid = np.linspace(prob.x_T, prob.x_S, FLOOR_TABLE_POINTS)
    # with the breaks (stations: a track's maximum can sit at a kink of the data)
    x_tab = np.unique(np.concatenate([grid, prob.breaks, disc.x, nodes_x, disc.post.xg.ravel()]))
    ys = groove_dense_states(prob, res, x_tab) if res.converged else None
    if ys is None:
        why = res.message if not res.converged else "the final integration failed"
        out = NewtonResult(
            u, M0, False, f"multiple-shooting (groove law): {why}", its, res.damping, res.norms
        )
        return out, _post(snow, disc, out.u, sigma, tracks, info, backend, wc=wc)
    msg = f"{res.message} (groove law by multiple shooting from the shovel)"
    at_nodes = ys[np.searchsorted(x_tab, nodes_x)]
    out = NewtonResult(_dofs_from_states(disc, at_nodes), res.Mx, True, msg, its, res.damping, res.norms)
    a = ys[:, 0] + np.interp(x_tab, disc.arrays.x, disc.arrays.camber)
    w = np.interp(x_tab, disc.arrays.x, disc.arrays.half_width)
    table = _FloorTable(x_tab, section_penetrations(a, np.tan(ys[:, 4]), w, sigma, tracks, wc))
    return out, PostGrooveSnow(snow, disc, table, sigma, tracks, info, backend, wc=wc)


def shifted_start(
    disc: Discretisation, snow: SnowLaw, warm: Solved | Equilibrium, Fz: float, phi0: float
) -> _State:
    """A start for the load (Fz [N], φ(0) = ``phi0`` [rad]) from the solution ``warm`` at
    another load on the same mesh: ``warm``'s dofs plus the change of the default start's
    (:func:`~skicarve.analyses.drivers.conforming_dofs`, the ski conforming to its sidecut at
    uniform tilt) from ``warm``'s load to the new one, and ``warm``'s Mx (the first Newton
    step sets Mx from φ(0) anyway). A turn's second trial needs 3 Newton iterations from
    it, against 5 from ``warm`` itself (ski A, 9 m/s, 90°)."""
    state = cast(_State, warm.state)
    phi_w = float(state.u[4 * disc.mesh.zero_node + 2])
    shift = conforming_dofs(disc, snow, Fz, phi0, math.tan(phi0))
    shift -= conforming_dofs(disc, snow, warm.Fz, phi_w, math.tan(phi_w))
    shift += state.u
    return _State(state.nodes, shift, state.Mx)
