"""The paper's numerical method: shooting with damped Newton and variational equations.

The boundary value problem of docs/model.md §4 (Eq. 9 of [1]_) is written as the
first-order system ``y' = F(x, y)`` for ``y = (h, ψ, M, Q, φ, N)``::

    h' = ψ,  ψ' = M/EI,  M' = Q,  Q' = f,  φ' = N/GJ,  N' = −m

with free ends, ``M = Q = N = 0`` at ``x_T`` and ``x_S``.

* **Simple shooting** (``method="shooting"``), the paper's: pick ``y(0)`` at the
  binding, integrate to the tail and to the shovel, and drive the six end
  conditions ``B(y0) = 0`` to zero by damped Newton. The sensitivity matrix
  ``∂B/∂y0`` comes from the variational equations ``S' = (∂F/∂y) S``,
  integrated together with the state, with the same analytic snow-law
  derivatives as the FE solver.
* **Multiple shooting** (``method="multiple-shooting"``): the ski is cut into
  segments no longer than about two decay lengths ``λ = (4EI/(k·2w))^¼``; the
  states at the segment starts are unknowns too, tied by continuity. Simple
  shooting loses accuracy like ``exp(ℓ/λ)``; multiple shooting keeps every
  segment short.

Given the edging angle, ``Mx`` joins the unknowns and ``φ(0) = φ0`` joins the
equations, as in the FE solver (in simple shooting φ(0) is itself an unknown, so
the equation simply fixes it and Mx takes its place). The paper's own outer
adjustment of Mx (a secant iteration on ``φ(0)(Mx) = φ0`` around shooting solves
with Mx given) is ``mx_iteration="outer"``.

**Integrator.** Dormand–Prince 5(4) (``scipy.integrate.solve_ivp``, "RK45") with
error control, ``rtol`` and ``atol`` per component scaled to the problem, and the
integration broken at every kink of the data: the ski stations (linear
interpolation), the boot-region hat (``0``, ``±b``). Inside an interval the only
non-smoothness is the onset of contact, where the snow force is C¹ in the state
(C⁰ in schuss, when a whole section touches at once); error control shrinks the
step there, which is cheaper and as accurate as locating every contact change
with events, of which there can be dozens along an edged ski.

With the compiled backend (:mod:`skicarve.solvers.backend`) and a built-in snow law,
the same method runs compiled: :func:`skicarve.solvers._kernels.rk45.rk45_piece` has scipy's tableau, initial
step, error norm and step-size control and so takes the same steps as
``solve_ivp`` (states equal to round-off, tested), about 12x faster.

The problem itself (the ODE, its Jacobian, the piecewise integration) is in
:mod:`skicarve.solvers.shooting_problem`; this module has the solvers on it.

References
----------
.. [1] P. Kaps, M. Mössner, W. Nachbauer, R. Stenberg, "Pressure distribution
   under a ski during carved turns", Science and Skiing II, 2001.
.. [2] P. Deuflhard, *Newton Methods for Nonlinear Problems*, Springer, 2004.
"""

from __future__ import annotations

import logging
import math

import numpy as np

from .newton import MX_SCALE, PHI_GUARD, NewtonOutcome
from .newton import damped_newton as _newton

# the problem (ODE, Jacobian, integration), also under its old names here
from .shooting_problem import STATE_SCALE, ShootingProblem, ShootingResult

logger = logging.getLogger(__name__)

#: The Newton tolerance of the shooting solvers on the scaled step (as the FE solver).
TOL = 1e-7
#: Simple shooting's domain: it gives up at once where the amplification
#: exp(ℓ/λ) over the longer half ℓ of the ski, with the shortest decay length λ,
#: exceeds this. Measured on ski A (Fz 300-3000 N, 0-70°): converged everywhere
#: at k ≤ 1e7 N/m³ (exp(ℓ/λ) ≤ 1e4), in most cases at 1e8 (1.5e7, slowly), in
#: none at 3e8 (2.9e9) or 1e9 (6e12), where the Newton basin has shrunk to nothing.
AMPLIFICATION_MAX = 1e9


# ---------------------------------------------------------------------------- Newton
class _DenseSystem:
    """A shooting problem as a :class:`~skicarve.solvers.newton.NewtonSystem`: ``residual(u)
    -> (R, J)`` with a dense Jacobian, or ``(None, None)`` where the integration from
    ``u`` blows up (such trials are damped like failed monotonicity tests)."""

    growth = 2.0
    simplified_test = False
    roundoff_step = 0.0
    bad_start = "the integration from the start value blew up"

    def __init__(self, residual, scale):
        self.residual = residual
        self.scale = scale

    def evaluate(self, u, trial):
        R, J = self.residual(u)
        return None if R is None else (R, J)

    def factorise(self, ev):
        R, J = ev
        if not np.all(np.isfinite(J)):
            return None, "non-finite sensitivity matrix"
        try:
            first = -np.linalg.solve(J, R)
        except np.linalg.LinAlgError:
            return None, "singular sensitivity matrix"
        return (J, ev, first), None

    def step(self, fac, ev, u):
        J, ev0, first = fac
        du = first if ev is ev0 else -np.linalg.solve(J, ev[0])
        return du, self.norm(du), 0.0

    def norm(self, v):
        return float(np.max(np.abs(v / self.scale)))


def damped_newton(residual, u0, scale, *, tol=TOL, max_iter=40, lambda_min=1e-4) -> NewtonOutcome:
    """:func:`skicarve.solvers.newton.damped_newton` on ``residual(u) -> (R, J)`` (dense
    Jacobian; ``(None, None)`` where ``u`` cannot be evaluated), in the max norm scaled
    by ``scale``; λ doubles after an accepted step."""
    return _newton(_DenseSystem(residual, scale), u0, tol=tol, max_iter=max_iter, lambda_min=lambda_min)


# ---------------------------------------------------------------------------- simple shooting
def _unknown_map(free_mx: bool):
    """Columns of S (6 states + Mx) that are unknowns: with a given edging angle φ(0)
    is fixed and Mx is unknown."""
    return [0, 1, 2, 3, 5, 6] if free_mx else [0, 1, 2, 3, 4, 5]


_END_ROWS = [2, 3, 5]  # M, Q, N
#: Scales [N m, N, N m] of the end conditions (M, Q, N at the tail, then the shovel).
END_SCALE = np.array([1.0, 10.0, 1.0, 1.0, 10.0, 1.0])


def solve_simple(prob: ShootingProblem, y0, Mx0, *, phi0=None, tol=TOL, max_iter=40) -> ShootingResult:
    """Simple shooting from x = 0 to both ends; Mx unknown when ``phi0`` is given."""
    free_mx = phi0 is not None
    amp = prob.amplification()
    if amp > AMPLIFICATION_MAX:
        return ShootingResult(
            False,
            (
                f"outside the domain of simple shooting: exp(ℓ/λ) = {amp:.1e} "
                f"(λ = {prob.decay_length() * 1e3:.0f} mm on k = {prob.k:.3g} "
                "N/m³); use method='multiple-shooting'"
            ),
            0,
            np.asarray(y0, float),
            float(Mx0),
        )
    cols = _unknown_map(free_mx)
    scale = np.concatenate([STATE_SCALE, [MX_SCALE]])[cols]

    def unpack(u):
        y = np.array(y0, float)
        Mx = float(Mx0)
        if free_mx:
            y[[0, 1, 2, 3, 5]] = u[:5]
            y[4] = phi0
            Mx = u[5]
        else:
            y[:] = u
        return y, Mx

    def residual(u):
        y, Mx = unpack(u)
        if abs(y[4]) > PHI_GUARD:
            return None, None
        yT, ST, okT, _ = prob.integrate(0.0, prob.x_T, y, Mx, sens=True)
        if not okT:
            return None, None
        yS, SS, okS, _ = prob.integrate(0.0, prob.x_S, y, Mx, sens=True)
        if not okS:
            return None, None
        R = np.concatenate([yT[_END_ROWS], yS[_END_ROWS]])
        J = np.vstack([ST[_END_ROWS][:, cols], SS[_END_ROWS][:, cols]])
        return R, J

    u0 = np.array([*np.asarray(y0, float)[[0, 1, 2, 3, 5]], Mx0]) if free_mx else np.array(y0, float)
    out = damped_newton(residual, u0, scale, tol=tol, max_iter=max_iter)
    u, ok, msg = out.x, out.converged, out.message
    if ok:
        # the end conditions at the final y0: on hard snow a step of 1e-7 at x = 0 can
        # grow by exp(ℓ/λ) on the way to the ends
        R, _ = residual(u)
        bad = None if R is None else float(np.max(np.abs(R) / END_SCALE))
        if bad is None or bad > 1e-3:
            ok = False
            msg = (
                f"lost accuracy: the Newton step converged but the end conditions are off by "
                f"{'an overflow' if bad is None else f'{bad:.2g} (scaled)'}; exp(ℓ/λ) = "
                f"{prob.amplification():.1e}: use method='multiple-shooting'"
            )
    y, Mx = unpack(u)
    return ShootingResult(ok, msg, out.iterations, y, Mx, out.damping, out.norms)


def solve_outer(
    prob: ShootingProblem, y0, Mx0, *, phi0, tol=TOL, max_iter=40, max_outer=40
) -> ShootingResult:
    """The paper's outer adjustment of Mx (docs/model.md §5, step 3): a safeguarded secant on
    ``φ(0)(Mx) − φ0``, each inner problem solved by simple shooting with Mx given and
    warm-started from the previous one. Steps in Mx are limited to 30 % (at least
    1 N m); a failed inner solve halves the step back towards the last good Mx."""
    y_start = np.array(y0, float)
    y_start[4] = phi0
    its = 0

    def inner(Mx, ys):
        nonlocal its
        r = solve_simple(prob, ys, Mx, phi0=None, tol=tol, max_iter=max_iter)
        its += r.iterations
        return r

    cands = [Mx0, 0.025 * prob.Fz]  # the start value, then the paper's "T × 2-3 cm"
    good = None
    for Mx in cands:
        r = inner(Mx, y_start)
        if r.converged:
            good = (Mx, r.y0[4] - phi0, r)
            break
    if good is None:
        return ShootingResult(
            False, f"inner shooting failed: {r.message}", its, r.y0, cands[-1], outer_iterations=len(cands)
        )
    prev = None
    for k in range(1, max_outer + 1):
        Mx, g, r = good
        if abs(g) <= 1e-11:
            return ShootingResult(True, "converged", its, r.y0, Mx, r.damping, r.norms, outer_iterations=k)
        if prev is None or prev[1] == g:
            slope = 1.0 / 40.0  # dφ/dMx of a typical ski [rad per N m], for the first step
        else:
            slope = (g - prev[1]) / (Mx - prev[0])
        step = -g / slope if slope != 0 else 0.1 * max(abs(Mx), 1.0)
        lim = 0.3 * max(abs(Mx), 1.0)
        step = max(-lim, min(lim, step))
        for _ in range(8):
            rn = inner(Mx + step, r.y0)
            if rn.converged:
                break
            step *= 0.5
        else:
            return ShootingResult(
                False,
                f"inner shooting failed near Mx = {Mx + step:.4g} N m: {rn.message}",
                its,
                r.y0,
                Mx,
                outer_iterations=k,
            )
        prev, good = (Mx, g), (Mx + step, rn.y0[4] - phi0, rn)
    return ShootingResult(
        False,
        f"outer Mx iteration did not converge in {max_outer} steps",
        its,
        good[2].y0,
        good[0],
        outer_iterations=max_outer,
    )


# ---------------------------------------------------------------------------- multiple shooting
def shooting_nodes(prob: ShootingProblem, max_segment: float | None = None) -> np.ndarray:
    """Segment starts from x_T to x_S, including 0, no longer than ``max_segment``
    (default: twice the shortest decay length, at most 0.2 m)."""
    if max_segment is None:
        max_segment = min(0.2, 2.0 * prob.decay_length())
    left = np.linspace(prob.x_T, 0.0, max(1, int(math.ceil(-prob.x_T / max_segment))) + 1)
    right = np.linspace(0.0, prob.x_S, max(1, int(math.ceil(prob.x_S / max_segment))) + 1)
    return np.concatenate([left, right[1:]])


def solve_multiple(
    prob: ShootingProblem, nodes, Y0, Mx0, *, phi0=None, tol=TOL, max_iter=40
) -> ShootingResult:
    """Multiple shooting on ``nodes`` with start states ``Y0`` [K+1, 6]."""
    free_mx = phi0 is not None
    K = nodes.size - 1
    j0 = int(np.argmin(np.abs(nodes)))
    n_u = 6 * (K + 1) + (1 if free_mx else 0)
    scale = np.concatenate([np.tile(STATE_SCALE, K + 1), [MX_SCALE] if free_mx else []])

    def residual(u):
        Ys = u[: 6 * (K + 1)].reshape(K + 1, 6)
        Mx = u[-1] if free_mx else Mx0
        if np.any(np.abs(Ys[:, 4]) > PHI_GUARD):
            return None, None
        R = np.zeros(n_u)
        J = np.zeros((n_u, n_u))
        R[0:3] = Ys[0, _END_ROWS]
        J[0:3, [2, 3, 5]] = np.eye(3)
        row = 3
        for j in range(K):
            y1, S, ok, _ = prob.integrate(nodes[j], nodes[j + 1], Ys[j], Mx, sens=True)
            if not ok:
                return None, None
            R[row : row + 6] = y1 - Ys[j + 1]
            J[row : row + 6, 6 * j : 6 * j + 6] = S[:, :6]
            J[row : row + 6, 6 * (j + 1) : 6 * (j + 1) + 6] = -np.eye(6)
            if free_mx:
                J[row : row + 6, -1] = S[:, 6]
            row += 6
        R[row : row + 3] = Ys[K, _END_ROWS]
        J[row : row + 3, 6 * K + np.array([2, 3, 5])] = np.eye(3)
        row += 3
        if free_mx:
            R[row] = Ys[j0, 4] - phi0
            J[row, 6 * j0 + 4] = 1.0
        return R, J

    return solve_nodes(residual, Y0, Mx0, free_mx, scale, nodes, j0, tol=tol, max_iter=max_iter)


def solve_nodes(
    residual, Y0, Mx0, free_mx: bool, scale, nodes, j0: int, *, tol=TOL, max_iter=40
) -> ShootingResult:
    """Multiple shooting's Newton on the node states ``Y0`` ((K + 1, 6)) and, if
    ``free_mx``, Mx (start ``Mx0``), and its :class:`ShootingResult` (the state at node
    ``j0``, the binding's; every node's states). Shared by the linear-law and the groove
    law's multiple shooting."""
    K = len(nodes) - 1
    u0 = np.concatenate([np.asarray(Y0, float).ravel(), [Mx0] if free_mx else []])
    out = damped_newton(residual, u0, scale, tol=tol, max_iter=max_iter)
    u = out.x
    Ys = u[: 6 * (K + 1)].reshape(K + 1, 6)
    Mx = float(u[-1]) if free_mx else float(Mx0)
    return ShootingResult(
        out.converged,
        out.message,
        out.iterations,
        Ys[j0].copy(),
        Mx,
        out.damping,
        out.norms,
        nodes_x=nodes,
        nodes_y=Ys,
    )


def dense_states(prob: ShootingProblem, res: ShootingResult, x_eval) -> np.ndarray | None:
    """The solution y(x) [len(x_eval), 6] of a converged shooting result."""
    out = np.full((x_eval.size, 6), np.nan)
    if res.nodes_x is None or res.nodes_y is None:
        spans = [(0.0, prob.x_T, res.y0), (0.0, prob.x_S, res.y0)]
    else:
        nx, ny = res.nodes_x, res.nodes_y
        spans = [(nx[j], nx[j + 1], ny[j]) for j in range(nx.size - 1)]
    for a, b, y in spans:
        # with the sensitivities, as in the solve: the same steps (simple shooting on hard
        # snow amplifies any other path by exp(ℓ/λ))
        _, _, ok, dense = prob.integrate(a, b, y, res.Mx, sens=True, t_eval=x_eval)
        if not ok or dense is None:
            return None
        xs, ys = dense
        idx = np.searchsorted(x_eval, xs)
        out[idx] = ys
    if np.any(np.isnan(out)):
        return None
    return out


__all__ = [
    "AMPLIFICATION_MAX",
    "END_SCALE",
    "STATE_SCALE",
    "TOL",
    "ShootingProblem",
    "ShootingResult",
    "damped_newton",
    "dense_states",
    "shooting_nodes",
    "solve_multiple",
    "solve_outer",
    "solve_simple",
]
