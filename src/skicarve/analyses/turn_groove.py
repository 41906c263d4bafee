"""The radius search of a carved turn on the groove law in one Newton solve (issue 15).

On the linear law a trial of the radius search (:mod:`skicarve.analyses.turn_search`)
costs 2-6 cheap Newton iterations from its neighbour's solution; on the groove law a
trial whose start lies a few degrees of edging away takes 10-12 semismooth Newton
iterations, or stalls (the afterbody's sections that drop below the unloading window
lose their stiffness, so a full step drops the tail), and a search of 8-11 trials
costs ~80 iterations. Here the radius is instead one more unknown of the equilibrium:

* unknowns ``(u, Mx, q)`` with ``q = ln r``; the loads follow r, ``Fz = T(r)`` and
  ``φ(0) = φ(r)`` (:meth:`~skicarve.analyses.turn_search._TurnModel.loads`);
* equations: the FE residual of the groove law under those loads, the edging row
  ``φ(0) − φ(r) = 0``, and ``ln r_model(u) − q = 0`` with ``r_model`` the radius of the
  least-squares circle of the loaded edge (the turn radius of every trial).

The Newton matrix is the groove law's (its factor, :class:`GrooveNewton`) bordered by
the column ``∂F/∂q`` (the load vector's derivative ``∂R/∂Fz · dT/dq`` and ``−dφ/dq``)
and the row ``∂ ln r_model/∂u``. The bordered step is eliminated with the same factor
(Keller's bordering algorithm, e.g. Govaerts, *Numerical Methods for Bifurcations of
Dynamical Equilibria*, SIAM 2000, §3.2): two solves ``a = −K⁻¹F`` (the ordinary
Newton step) and ``b = −K⁻¹ ∂F/∂q``, and ``Δq = (G + ∇G·a) / (1 − ∇G·b)``,
``Δ = a + b Δq``, where ``∇G·a`` and ``∇G·b`` are directional derivatives of
``ln r_model`` by a forward difference (r_model is a least-squares fit through the
contact of the edge, continuous and piecewise smooth in u). The damping is the
project's (:func:`~skicarve.solvers.newton.damped_newton`, Deuflhard's monotonicity
test on the scaled step, ``q`` scaled by :data:`Q_SCALE`).

It starts from a converged trial (from the default start it wanders: the first steps
of a cold groove equilibrium are too poor a direction for the radius), and the caller
re-solves the trial at the radius found (one or two iterations from this solution),
so the turn's radius and equilibrium are those of an ordinary trial, held to the
search's ``rtol`` as before.
"""

from __future__ import annotations

import logging
import math

import numpy as np

from ..model.groove import GrooveSnow
from ..solvers.backend import kernels
from ..solvers.newton import damped_newton
from .edge import edge_geometry, trial_edge
from .groove import loaded_side
from .groove_laws import floor_points
from .groove_newton import GrooveNewton
from .result import _State

logger = logging.getLogger(__name__)

#: The Newton tolerance of the coupled solve (:data:`skicarve.analyses.turn_search.FULL_TOL`).
FULL_TOL = 1e-7

#: Scale of ``q = ln r`` in the step norm (a change of 1 % of r counts as 1 mm of h).
Q_SCALE = 1e-2
#: Most iterations of the coupled Newton solve.
COUPLED_MAX_ITER = 40
#: The scaled size of the forward difference of ``ln r_model`` (1e-7 m of h).
FD_STEP = 1e-4


class CoupledTurn:
    """The turn on the groove law as a :class:`~skicarve.solvers.newton.NewtonSystem`
    in ``x = (u, Mx, ln r)`` (module docstring). ``model``: the radius search's
    ``_TurnModel`` (its loads at r, r_min and the lateral force's terms)."""

    def __init__(self, model, disc, snow: GrooveSnow, backend, Fz: float, phi0: float):
        self.model = model
        self.disc = disc
        self.backend = backend
        self.kern = kernels(backend)
        pts = floor_points(disc)
        sigma = loaded_side(phi0, None)
        self.nt = GrooveNewton(
            disc, snow, Fz=Fz, My=0.0, Mx=None, phi0=phi0, sigma=sigma, backend=backend, points=pts
        )
        nt = self.nt
        self.growth, self.simplified_test = nt.growth, nt.simplified_test
        self.roundoff_step, self.bad_start = nt.roundoff_step, nt.bad_start
        self.n = nt.n
        self.r_min = model.r_min()
        # ∂R/∂Fz: the residual is affine in Fz (the skier's force is −Fz times its shape)
        u0 = np.zeros(self.n)
        r_a = nt.assemble(u0, 0.0, False)[0][: self.n]
        nt.set_loads(Fz + 1.0, phi0)
        r_b = nt.assemble(u0, 0.0, False)[0][: self.n]
        nt.set_loads(Fz, phi0)
        self.dR_dFz = r_b - r_a
        #: r_model evaluations (each ~0.08 ms with the kernels)
        self.radius_evaluations = 0

    def radius(self, u) -> float | None:
        """r_model(u) [m]: the turn radius of the loaded edge (None without one)."""
        self.radius_evaluations += 1
        if self.kern is not None:
            r = trial_edge(self.disc, u, self.kern)[0]
        else:
            r = edge_geometry(self.disc, u, backend="numpy").turn_radius
        return r if r is not None and r > 0 and math.isfinite(r) else None

    def _loads(self, r: float):
        """``(T, φ, dT/dq, dφ/dq)`` at the radius r (q = ln r)."""
        m = self.model
        L, T, phi = m.loads(r)
        dL_dq = -m._mv2 / r  # r dL/dr
        return T, phi, L / T * dL_dq, m.N / (T * T) * dL_dq

    def evaluate(self, x, trial):
        r = math.exp(x[-1])
        if not (r > self.r_min) or self.model._mv2 / r - self.model._g_lat <= 0:
            return None  # beyond the largest edging, or no lateral force
        T, phi, dT, dphi = self._loads(r)
        self.nt.set_loads(T, phi)
        ev = self.nt.evaluate(x[:-1], trial)
        if ev is None:
            return None
        rm = self.radius(x[: self.n])
        if rm is None:
            return None
        return ev, math.log(rm) - x[-1], dT, dphi, x[: self.n].copy(), math.log(rm)

    def factorise(self, e):
        ev, _, dT, dphi, u, lr = e
        fac, why = self.nt.factorise(ev)
        if why is not None:
            return None, why
        b, _, _ = fac.step(self.dR_dFz * dT, -dphi, self.nt.i_phi0, self.nt.inv_scale, True)
        gb = self._slope(u, lr, b[: self.n])
        if not math.isfinite(gb) or gb == 1.0:
            return None, "the radius of the loaded edge cannot be differentiated here"
        return (fac, b, gb, u, lr), None

    def _slope(self, u, lr: float, d) -> float:
        """The derivative of ln r_model at u along d (forward difference)."""
        size = float(np.max(np.abs(d * self.nt.inv_scale)))
        if size == 0.0:
            return 0.0
        eps = FD_STEP / size
        rp = self.radius(u + eps * d)
        return math.nan if rp is None else (math.log(rp) - lr) / eps

    def step(self, fac, e, x):
        f, b, gb, u, lr = fac
        a, _, _ = self.nt.step(f, e[0], x[:-1])
        ga = self._slope(u, lr, a[: self.n])
        dq = (e[1] + ga) / (1.0 - gb)
        dx = np.append(a + b * dq, dq)
        nrm = self.norm(dx)
        if not math.isfinite(nrm):
            return dx, math.inf, math.inf
        return dx, nrm, float(np.max(np.abs(dx[2 : self.n : 4])))

    def norm(self, v):
        return max(self.nt.norm(v[:-1]), abs(v[-1]) / Q_SCALE)


def coupled_radius(model, start, r0: float, tol: float) -> tuple[float, _State, int] | None:
    """The turn radius r and the state there by the coupled Newton solve from ``start``
    (a converged trial's :class:`~skicarve.analyses.solved.Solved`, solved at the radius
    ``r0``): ``(r, state, iterations)``, or None when it does not converge (the caller
    then goes on with the ordinary radius search)."""
    snow = model.snow
    if not isinstance(snow, GrooveSnow) or math.isinf(snow.ku):
        return None
    _, T, phi = model.loads(r0)
    system = CoupledTurn(model, start.disc, snow, start.backend, T, phi)
    x0 = np.concatenate([np.asarray(start.u, float), [float(start.Mx), math.log(r0)]])
    out = damped_newton(system, x0, tol=tol, max_iter=COUPLED_MAX_ITER)
    logger.debug(
        "coupled groove turn from r = %.6g m: %s in %d iterations (%d radii of the edge)",
        r0,
        out.message,
        out.iterations,
        system.radius_evaluations,
    )
    if not out.converged:
        return None
    n = system.n
    state = _State(start.disc.mesh.nodes, out.x[:n].copy(), float(out.x[n]))
    return math.exp(float(out.x[-1])), state, out.iterations


#: Largest edging [deg] of the groove law's first trial when it starts cold: the cold
#: start of a groove equilibrium (:func:`~skicarve.analyses.groove._solve_cold`) is
#: measured to converge in 9-10 iterations up to 70° and fail at 81° (the skiing
#: equation's radius of ``bench_groove.py``'s turn, whence it fell back to the linear
#: law's start: 20 iterations). With the predicted start of
#: :mod:`~skicarve.analyses.groove_start` (session 11) it converges at 81° too (ski A,
#: 4900 N: 14 iterations against 12 at 70°); the cap is kept (not re-measured in turns).
COLD_EDGING_DEG = 70.0


def groove_search(model, r_seq: float, rtol: float, start_R: float | None):
    """The groove law's radius search: one trial at a first guess, the coupled Newton solve
    of the radius and the equilibrium from it (:func:`coupled_radius`), and the trial at
    the radius found, from that solution, which must meet ``rtol``: ``(r, Solved)``, or
    None when any of these fails (the caller goes on with the ordinary searches of
    :mod:`skicarve.analyses.turn_search`, which then have these trials as samples).
    ``model``: the search's ``_TurnModel``.

    The first guess: the radius the line's samples predict, or the skiing equation's
    with a neighbour's effective radius ``start_R``, else ``r_seq``; a cold first trial
    (no solution to start from) is edged at most :data:`COLD_EDGING_DEG`. Measured on
    skis A and B, 9-13.5 m/s, 10-25° slopes, k = 1e8 and 3e8 (40 turns): every one
    converged this way, with 11-28 factorisations of the groove law (558 in all) against
    10-147 (910) of the ordinary search with the same trials; the radii agree to
    2.1e-6 (the ordinary search stops where ``|r_model − r| <= rtol r``, the coupled solve
    at the root)."""
    from .turn_memory import _predicted_radius

    guess = r_seq if start_R is None else (model.skiing_radius(start_R) or r_seq)
    r0 = _predicted_radius(model, guess) if len(model.solved) >= 2 else None
    r0 = guess if r0 is None or r0 <= model.r_min() else r0
    cap = math.radians(COLD_EDGING_DEG)
    if model.last is None and not model.solved and model.phi(r0) > cap:
        r0 = model.radius_at(cap)
    rm, eq = model(r0)
    if rm is None:
        return None
    if abs(rm - r0) <= rtol * r0:
        return r0, eq
    hit = coupled_radius(model, eq, r0, FULL_TOL)
    if hit is None:
        return None
    r, state, _ = hit
    rm, eq = model(r, start=state)
    if rm is None or abs(rm - r) > rtol * r:
        return None
    return r, eq
