"""The FE equilibrium by damped Newton (:func:`solve_newton`): the Newton system of a
:class:`~skicarve.solvers.fem.BeamProblem` for :func:`skicarve.solvers.newton.damped_newton`,
and the banded (or block) LU factorisation with the bordered (Mx, φ(0)) elimination.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ._kernels import KL, KU
from ._sparse import dgbtrf, dgbtrs
from .newton import MX_SCALE, PHI_GUARD, NewtonOutcome, damped_newton, newton_predictor

if TYPE_CHECKING:
    from .fem import BeamProblem

logger = logging.getLogger(__name__)

#: A scaled Newton step below which a failed monotonicity test is taken as the round-off
#: floor (0.1 µm in h, 1e-6 rad in φ); the floor grows like n_elements⁴ (conditioning of
#: the free-free beam), reaching about 5e-5 at 3200 elements on a 1.7 m ski.
ROUNDOFF_STEP = 1e-4


@dataclass
class NewtonResult:
    """Outcome of :func:`solve_newton`."""

    u: np.ndarray
    Mx: float
    converged: bool
    message: str
    iterations: int
    damping: list[float]
    step_norms: list[float]
    #: whether the last assembly split elements at kinks of the snow reaction
    #: (:func:`split_rule`); the post-processing integrates contact-aware only then
    split: bool = True


def _scaled_norm(inv_scale, du, dMx, free_mx: bool):
    """Max norm of the step in the units of :data:`DOF_SCALES` (and MX_SCALE)."""
    v = float(np.max(np.abs(du * inv_scale)))
    if free_mx:
        v = max(v, abs(dMx) / MX_SCALE)
    return v if math.isfinite(v) else math.inf


def _max_dphi(du) -> float:
    """Largest change of φ [rad] at the nodes in the step ``du``."""
    return float(np.max(np.abs(du[2::4])))


#: Largest growth (pivots and Schur complements against max|diag J|) accepted from the
#: compiled LU without pivoting before the factorisation is redone with LAPACK's
#: partial pivoting.
MAX_GROWTH = 1e8


class _Factor:
    """A banded LU factorisation with the bordered (Mx, φ(0)) elimination.

    With the compiled kernels (:mod:`skicarve.solvers._kernels`) the band is factored
    without pivoting when that is safe (bounded growth), else, and always without
    them, by LAPACK ``dgbtrf`` with partial pivoting.
    """

    def __init__(self, problem: BeamProblem, ab):
        kern = problem._kern
        self.kern = None
        abT = ab.T
        if kern is not None and abT.flags.c_contiguous:
            lu = np.empty((abT.shape[0] // 4, 3, 4, 4))
            if kern.block_lu(abT, lu, MAX_GROWTH):
                self.kern, self.lu, self.ok = kern, lu, True
            else:
                logger.debug("block LU without pivoting refused (growth or zero pivot): dgbtrf")
        if self.kern is None:
            self.lu, self.piv, info = dgbtrf(ab, KL, KU, overwrite_ab=1)
            self.ok = info == 0
        self.free_mx = problem.Mx is None
        self.i_phi0 = 4 * problem.mesh.zero_node + 2 if self.free_mx else -1
        self.dR_dMx = problem.dR_dMx if self.free_mx else None
        self._dR = problem.dR_dMx  # (for the kernel: always this read-only array, one type)
        self.inv_scale = problem.sections._c["inv_scale"]
        self.z2 = None  # J⁻¹ ∂R/∂Mx, once per factorisation (with the first step)

    def solve(self, b, c=None):
        """J⁻¹ b, or (J⁻¹ b, J⁻¹ c)."""
        if self.kern is not None:
            x = np.empty_like(b)
            y = np.empty_like(b)
            self.kern.block_solve(self.lu, b, b if c is None else c, x, y)
            return x if c is None else (x, y)
        if c is None:
            return dgbtrs(self.lu, KL, KU, b, self.piv)[0]
        X = dgbtrs(self.lu, KL, KU, np.column_stack([b, c]), self.piv)[0]
        return X[:, 0], X[:, 1]

    def step(self, R, r_phi):
        """Newton correction ``(dx, norm, dphi)`` for the residual R (and the constraint
        residual ``r_phi``): ``dx`` is ``du`` (n_dofs), followed by ``dMx`` when Mx is an
        unknown; its scaled max norm (:func:`_scaled_norm`) and the largest change of φ
        [rad] at the nodes."""
        n = R.size
        if self.kern is not None:
            dx = np.empty(n + 1 if self.free_mx else n)
            du = dx[:n]
            need = self.free_mx and self.z2 is None
            if need:
                self.z2 = np.empty_like(R)
            z2 = self.z2 if self.free_mx else du
            dMx, nrm, dphi = self.kern.newton_step(
                self.lu,
                R,
                self._dR,
                z2,
                need,
                self.i_phi0,
                r_phi,
                self.inv_scale,
                MX_SCALE,
                du,
            )
            if self.free_mx:
                dx[n] = dMx
            return dx, nrm, dphi
        if not self.free_mx:
            du = self.solve(-R)
            return du, _scaled_norm(self.inv_scale, du, 0.0, False), _max_dphi(du)
        if self.z2 is None:
            z1, self.z2 = self.solve(-R, self.dR_dMx)
        else:
            z1 = self.solve(-R)
        z2 = self.z2
        cz2 = z2[self.i_phi0]
        dx = np.empty(n + 1)
        if cz2 == 0.0:
            dx[:] = np.nan
            return dx, math.inf, math.inf
        dMx = (z1[self.i_phi0] + r_phi) / cz2
        du = dx[:n]
        np.subtract(z1, z2 * dMx, out=du)
        dx[n] = dMx
        return dx, _scaled_norm(self.inv_scale, du, dMx, True), _max_dphi(du)


class _FESystem:
    """The FE problem as a :class:`~skicarve.solvers.newton.NewtonSystem`: the unknowns
    ``x`` are the dofs ``u``, followed by Mx when it is solved for (from φ(0) = φ0)."""

    growth = 4.0
    simplified_test = True
    roundoff_step = ROUNDOFF_STEP
    bad_start = "non-finite residual or Jacobian"

    def __init__(self, problem: BeamProblem):
        self.problem = problem
        self.n = problem.mesh.n_dofs
        self.free_mx = problem.Mx is None
        self.i_phi0 = 4 * problem.mesh.zero_node + 2 if self.free_mx else -1
        self.phi0 = 0.0 if problem.phi0 is None else float(problem.phi0)
        self.Mx = 0.0 if problem.Mx is None else float(problem.Mx)
        self.inv_scale = problem.sections._c["inv_scale"]

    def evaluate(self, x, trial):
        """``(R, ab)``, or None when R is not finite, or on a trial, when |φ| reaches
        :data:`~skicarve.solvers.newton.PHI_GUARD` (about 89°)."""
        if self.free_mx:
            R, ab, status = self.problem.assemble_checked(x[: self.n], x[self.n])
        else:
            R, ab, status = self.problem.assemble_checked(x, self.Mx)
        if status < PHI_GUARD if trial else math.isfinite(status):
            return R, ab
        return None

    def factorise(self, ev):
        fac = _Factor(self.problem, ev[1])
        if not fac.ok:
            return None, (
                "singular Jacobian (the ski has lost contact with the snow, or the load cannot be balanced)"
            )
        return fac, None

    def step(self, fac, ev, x):
        return fac.step(ev[0], x[self.i_phi0] - self.phi0 if self.free_mx else 0.0)

    def norm(self, v):
        if self.free_mx:
            return _scaled_norm(self.inv_scale, v[: self.n], v[self.n], True)
        return _scaled_norm(self.inv_scale, v, 0.0, False)


def solve_newton(
    problem: BeamProblem,
    u0: np.ndarray,
    Mx0: float,
    *,
    tol: float = 1e-7,
    max_iter: int = 60,
    lambda_min: float = 1e-4,
    contact_aware: bool = True,
) -> NewtonResult:
    """Damped Newton (:func:`_newton`) with the plain Gauss rule, then, if the kinks of the
    snow reaction at the solution need it (:meth:`BeamProblem.split_count`), on with the
    contact-aware rule (:func:`split_rule`) from there: most equilibria need no split,
    and checking once at the end costs less than tracking the kinks at every iteration.
    When the contact-aware stage does not converge, the plain rule's solution is returned
    with a message that says so (``split`` False: the post-processing integrates it by
    the same rule).

    ``contact_aware=False``: the plain rule's solution without that check (a loose trial
    of a radius search, far from its root).

    Never raises on non-convergence; the result says what happened.
    """
    problem.set_contact_aware(False)
    res = _newton(problem, u0, Mx0, tol=tol, max_iter=max_iter, lambda_min=lambda_min)
    res.split = False
    if not res.converged or not contact_aware:
        return res
    n_split = problem.split_count(res.u)
    if n_split == 0:
        return res
    problem.set_contact_aware(True)
    try:
        more = _newton(problem, res.u, res.Mx, tol=tol, max_iter=max_iter, lambda_min=lambda_min)
    finally:
        problem.set_contact_aware(False)
    if not more.converged:
        # The contact-aware rule's residual is only piecewise smooth in u (its split points
        # move with the solution), and from a converged plain-rule solution its damped
        # Newton can stall a few 1e-4 (scaled) away. The plain-rule solution is a solution
        # of the same FE equations with the ordinary Gauss rule: return it, and say so.
        logger.info("contact-aware Newton stalled (%s): the plain Gauss rule's solution", more.message)
        res.message = (
            f"converged with the plain Gauss rule (the contact-aware rule for {n_split} "
            f"element(s) with a kink of the snow reaction did not converge: {more.message})"
        )
        res.iterations += more.iterations
        res.damping = res.damping + more.damping
        res.step_norms = res.step_norms + more.step_norms
        return res
    more.iterations += res.iterations
    more.damping = res.damping + more.damping
    more.step_norms = res.step_norms + more.step_norms
    more.split = True
    return more


def predictor_step(problem: BeamProblem, u0: np.ndarray, Mx0: float, *, tol: float = 1e-7) -> NewtonResult:
    """One Newton step from ``(u0, Mx0)`` with the plain Gauss rule, taken without the
    monotonicity test (:func:`~skicarve.solvers.newton.newton_predictor`; the compiled
    loop where the kernels are loaded): the first iterate of :func:`solve_newton` where
    that accepts its full step, without the evaluation of the trial point. A predictor
    for another law's damped Newton (the groove law's cold start). Never converged
    (``message`` 'predictor step', or why no step could be taken); a step of norm below
    ``tol`` is taken too.

    Examples
    --------
    >>> import numpy as np
    >>> import skicarve as sc
    >>> from skicarve.analyses.drivers import initial_guess
    >>> from skicarve.analyses.equilibrium import ski_arrays
    >>> from skicarve.solvers.discretisation import discretise
    >>> disc = discretise(ski_arrays(sc.builtin_ski("A")), 200)
    >>> snow, phi0 = sc.LinearSnow(1e8), np.radians(45.0)
    >>> prob = disc.problem(snow, Fz=1200.0, My=0.0, Mx=None, phi0=phi0)
    >>> u0, M0 = initial_guess(disc, snow, Fz=1200.0, Mx=None, phi0=phi0)
    >>> pred = predictor_step(prob, u0, M0)
    >>> damped = solve_newton(prob, u0, M0, max_iter=1, contact_aware=False)
    >>> pred.message, damped.damping == pred.damping == [1.0]
    ('predictor step', True)
    >>> bool(np.array_equal(pred.u, damped.u) and pred.Mx == damped.Mx)
    True
    """
    problem.set_contact_aware(False)
    system = _FESystem(problem)
    u = np.array(u0, float)
    x0 = np.append(u, float(Mx0)) if system.free_mx else u
    out = None
    if problem._kern is not None:
        out = _compiled_newton(problem, system, x0, tol, 1, 1e-4, predictor=True)
    if out is None:
        out = newton_predictor(system, x0)
    return _result(system, out, False)


def _result(system: _FESystem, out: NewtonOutcome, split: bool) -> NewtonResult:
    """The :class:`NewtonResult` of an outcome on ``system``: its unknowns split into the
    dofs and Mx (the given Mx when it was not solved for)."""
    if system.free_mx:
        u, Mx = out.x[: system.n], float(out.x[system.n])
    else:
        u, Mx = out.x, system.Mx
    return NewtonResult(u, Mx, out.converged, out.message, out.iterations, out.damping, out.norms, split)


def _newton(
    problem: BeamProblem,
    u0: np.ndarray,
    Mx0: float,
    *,
    tol: float = 1e-7,
    max_iter: int = 60,
    lambda_min: float = 1e-4,
) -> NewtonResult:
    """The FE equilibrium by the damped Newton method of :mod:`skicarve.solvers.newton`
    (Deuflhard's natural-monotonicity test), in the scaled max norm of
    :data:`DOF_SCALES` (and MX_SCALE), with the updates of φ limited to 0.5 rad per step
    and the simplified-correction convergence test.

    Never raises on non-convergence; the result says what happened.
    """
    system = _FESystem(problem)
    u = np.array(u0, float)
    x0 = np.append(u, float(Mx0)) if system.free_mx else u
    out = None
    if problem._kern is not None and not problem.contact_aware:
        out = _compiled_newton(problem, system, x0, tol, max_iter, lambda_min)
    if out is None:
        out = damped_newton(system, x0, tol=tol, max_iter=max_iter, lambda_min=lambda_min)
    # split: whether the last assembly split elements (unknown, so True, when not converged)
    return _result(system, out, problem.split_used if out.converged else True)


def _compiled_newton(problem: BeamProblem, system: _FESystem, x0, tol, max_iter, lambda_min, predictor=False):
    """:func:`~skicarve.solvers.newton.damped_newton` on ``system`` by the compiled loop
    (:func:`skicarve.solvers._kernels.fe_newton.newton_plain`: the same iterates, without
    the Python around each iteration), or None when its block LU refused a Jacobian (the
    Python loop then solves it with LAPACK's pivoted LU). ``predictor``: instead
    :func:`~skicarve.solvers.newton.newton_predictor`'s step (never converged)."""
    kern = problem._kern
    assert kern is not None
    s = problem.sections
    c = s._c
    m = problem.mesh
    k, ey = problem._kern_params
    x = np.array(x0, float)
    damping = np.empty(2 * max_iter + 2)
    norms = np.empty(2 * max_iter + 2)
    par = np.array(
        [tol, max_iter, lambda_min, system.growth, system.roundoff_step, PHI_GUARD, MX_SCALE, MAX_GROWTH]
        + ([1.0] if predictor else [])
    )
    code, it, nd, nn = kern.newton_plain(
        x,
        system.free_mx,
        system.Mx,
        system.i_phi0,
        system.phi0,
        m.nodes,
        c["i0"],
        k,
        ey,
        m.N,
        m.wg,
        s.camber,
        s.half_width,
        problem.skier_force,
        s.force_shape,
        c["rho_g"],
        c["Kh"],
        c["Kp"],
        c["dR_dMx"],
        system.inv_scale,
        par,
        damping,
        norms,
    )
    if code == kern.NEWTON_FALLBACK:
        logger.debug("block LU without pivoting refused (growth or zero pivot): the Python loop, dgbtrf")
        return None
    problem._info[0] = 0  # type: ignore[attr-defined]  # (no element split)
    d, nrm = damping[:nd].tolist(), norms[:nn].tolist()
    if predictor:  # never converged; a step below tol (code CONVERGED) is taken too
        stepped = code in (kern.NEWTON_CONVERGED, kern.NEWTON_MAX_ITER)
        msg = "predictor step" if stepped else _message(code, system, nrm, lambda_min, max_iter)
        return NewtonOutcome(x, False, msg, it, d, nrm)
    return NewtonOutcome(x, code <= 1, _message(code, system, nrm, lambda_min, max_iter), it, d, nrm)


def _message(code: int, system: _FESystem, nrm: list, lambda_min: float, max_iter: int) -> str:
    """The message of an outcome code of the compiled loop (only that one is worded)."""
    if code <= 1:
        return ("converged", "converged (round-off level)")[code]
    last = nrm[-1] if nrm else math.nan
    return {
        2: system.bad_start,
        3: "non-finite Newton step",
        4: f"damped Newton stalled (damping factor below {lambda_min:g}); step norm {last:.3g}",
        5: f"no convergence in {max_iter} Newton iterations (last step norm {last:.3g})",
    }[code]
