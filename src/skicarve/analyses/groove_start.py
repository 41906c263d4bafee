"""The cold start of the groove law's semismooth Newton: one predictor step, then a lift
onto the groove (issue 15).

The default start (:func:`~skicarve.analyses.drivers.initial_guess`: the ski conforming to
its sidecut at a uniform penetration) is not on the kink ``e = g`` of the law, as one
might think: the Hermite interpolation of the piecewise linear width and camber leaves the
widest points (the ends of the conforming stretch) 20-100 μm deeper than the rest (ski A,
1200 N, 45°), so at the start every section rides in the unloading window of the shovel's
widest point, and the first Newton step is taken with that Jacobian. It moves the ski a
long way (scaled step norm ~60), and where it leaves afterbody sections below their
unloading window (``e < (1 - k/k_u) g``: no pressure, no stiffness) the next Newton step
drops the tail by 20-25 mm, which the damping cuts back to λ = 0.01-0.001; the growth of
λ by 4 per step then costs 4-5 more iterations (ski A, k = 1e8 N/m³, k_u = 10 k, 1200 N,
45°: 13 evaluations, 10 factorisations). The converged afterbody rides on its groove, in
the window (``e`` at 0.9-1.0 of ``g``, mean 0.92-0.94 on skis A and B).

So the cold solve (:func:`solve_from_cold`) predicts instead: one Newton step of the
linear law with the same k from the default start (cheap: the linear law's compiled
Newton loop), which moves the ski most of the way but springs the afterbody back out of
its groove, then lifts every node of the loaded edge between the tail's contact point and
the tip that lies deeper than :data:`LIFT_DEPTH` of the unloading window below its floor
(in the window's lower part or below it) to that depth (:func:`lift_onto_groove`; the
floor at a node: the deepest edge penetration of the nodes ahead), and starts the groove
law's damped Newton there. The linear step is taken without its monotonicity test
(:func:`~skicarve.solvers.fem_newton.predictor_step`), since the groove law's Newton
that follows is damped itself: on the 96 cold solves of the set below the damped
iteration accepted the full step every time, so the start is the same to the bit, and
the trial point's evaluation, ~0.06 of the iteration's ~0.21 ms, is saved; where the
step is not finite or leaves a |φ| at or beyond the trial points' guard (about 89°),
the damped iteration is taken instead. The predictor only moves the start of the Newton method; the
residual, the Jacobian and the stopping test are unchanged, so the solution is the same to
the tolerance (``tests/test_groove_start.py``: 28 equilibria against the solve from the
linear law's equilibrium).

Measured (load-free counts of GrooveNewton evaluations / factorisations, mean (max); skis
A and B, 600/1200/1800 N, k = 1e8 and 3e8, k_u = 10 k, 200 and 400 elements: 24 cases per
angle, all converged before and after, h unchanged to 4e-12 m, r to 2e-11): the benchmark
case (ski A, 1e8, 1200 N, 45°, 200 el.) 7 / 6 against 13 / 10 (7 / 5 since the chord
test of :func:`~skicarve.solvers.newton.damped_newton`), plus the predictor's one
linear iteration; at 15° 7.9 (9) / 6.5 (7) against 14.6 (22) / 11.0 (16); at 45° 8.1 (10) /
6.4 (7) against 11.6 (16) / 8.9 (12); at 70° 7.3 (10) / 5.8 (8) against 11.9 (19) / 8.9
(14); in schuss 16.6 (24) / 12.6 (17) against 18.7 (35) / 12.3 (20). Also tried on the
same set: the groove law's own first Newton step as the predictor, then the lift (45°:
8.2 / 7.0; the benchmark 8 / 7); two linear iterations (45°: 9.8 / 7.4); a tilted default
start that puts the forebody on loading and the afterbody in the window of the waist
(the benchmark 7 / 6, but 45° 12.0 / 9.0 on the set: the argmax moves in the first step);
λ growing by 10 or to 1 after each accepted step (more evaluations, 14.0 / 8.9 at 45°). At
k_u = 100 k the cold solve is not used (as before: the linear law's equilibrium is the
start): with the predictor it would take more iterations there (45°: 30.9 against 29.0).
"""

from __future__ import annotations

import weakref

import numpy as np

from ..model.groove import track_centre
from ..model.snow import LinearSnow
from ..solvers.backend import Backend
from ..solvers.fem import NewtonResult
from ..solvers.fem_newton import predictor_step, solve_newton
from ..solvers.newton import PHI_GUARD
from .groove_newton import GrooveNewton

#: Where the lift puts a node below its unloading window: this fraction of the window's
#: width ``g k / k_u`` below the floor g (0: onto the floor, 1: onto the window's bottom).
LIFT_DEPTH = 0.35
#: Damped Newton iterations of the linear law that predict the groove law's start where
#: the undamped step does not do (two are worse: 45° 9.8 evaluations a solve against 8.1
#: with one).
PREDICTOR_ITERATIONS = 1


def lift_onto_groove(nt: GrooveNewton, x: np.ndarray, depth: float = LIFT_DEPTH) -> np.ndarray:
    """``x`` with every node of the loaded edge that lies deeper than ``depth`` of the
    unloading window below its floor lifted to that depth (module docstring): a copy in
    which h is lowered where the edge's penetration ``e < (1 - depth k/k_u) g`` (``g > 0``;
    nodes behind the tail's contact point excluded), to ``e = (1 - depth k/k_u) g``.

    The penetration of the edge at a node is ``σ tan φ y_c - (h + c)``
    (:func:`~skicarve.model.groove.edge_line` on the edge's track), its floor the
    deepest of the nodes ahead (toward the tip).
    """
    w, camber, ahead = _node_geometry(nt.disc)
    out = np.array(x, float)
    u = out[: nt.n].reshape(-1, 4)  # (a view: h is lowered in place)
    e = nt.sigma * np.tan(u[:, 2]) * track_centre(w, nt.wc) - (u[:, 0] + camber)
    g = np.empty_like(e)
    g[-1] = -np.inf
    np.maximum.accumulate(e[:0:-1], out=g[-2::-1])
    ratio = nt.snow.k / nt.snow.ku
    target = (1.0 - depth * ratio) * g
    below = (g > 0.0) & (e < target) & ahead
    u[below, 0] -= target[below] - e[below]
    return out


#: Half width, camber [m] at the nodes of a discretisation and whether each node is at or
#: ahead of the tail's contact point (:func:`_node_geometry`).
_NODES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _node_geometry(disc) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(w, c, ahead)`` at the nodes of ``disc`` for :func:`lift_onto_groove`, built once
    per discretisation (shared: do not write into them)."""
    out = _NODES.get(disc)
    if out is None:
        nodes, arrays = disc.mesh.nodes, disc.arrays
        out = _NODES[disc] = (
            arrays.interp("half_width", nodes),
            arrays.interp("camber", nodes),
            nodes >= arrays.x_tail_contact,
        )
    return out


def _usable(u: np.ndarray) -> bool:
    """Whether the undamped predictor's dofs ``u`` are a start the damped iteration would
    have given too, as far as one can tell without evaluating them: finite, every |φ|
    below the guard of the trial points (:data:`~skicarve.solvers.newton.PHI_GUARD`)."""
    return bool(np.isfinite(u).all() and np.abs(u[2::4]).max() < PHI_GUARD)


def solve_from_cold(
    nt: GrooveNewton, u0, Mx0, *, tol: float, max_iter: int, backend: Backend = "auto"
) -> NewtonResult:
    """The semismooth Newton from the default start ``(u0, Mx0)`` with the predictor
    (module docstring): one Newton step of the linear law with the same k
    (:func:`~skicarve.solvers.fem_newton.predictor_step`, plain Gauss rule; the damped
    iteration of :func:`~skicarve.solvers.fem_newton.solve_newton` where that step is not
    usable: :func:`_usable`),
    :func:`lift_onto_groove`, then :meth:`GrooveNewton.solve` in at most ``max_iter``
    iterations. The iterations, damping factors and step norms reported include the
    predictor's (one linear Jacobian).

    Examples
    --------
    >>> import numpy as np
    >>> import skicarve as sc
    >>> from skicarve.analyses.drivers import initial_guess
    >>> from skicarve.analyses.equilibrium import ski_arrays
    >>> from skicarve.analyses.groove_newton import GrooveNewton
    >>> from skicarve.solvers.discretisation import discretise
    >>> disc = discretise(ski_arrays(sc.builtin_ski("A")), 200)
    >>> phi0 = np.radians(45.0)
    >>> nt = GrooveNewton(disc, sc.GrooveSnow(1e8), Fz=1200.0, My=0.0, Mx=None, phi0=phi0, sigma=1.0)
    >>> u0, M0 = initial_guess(disc, sc.LinearSnow(1e8), Fz=1200.0, Mx=None, phi0=phi0)
    >>> res = solve_from_cold(nt, u0, M0, tol=1e-7, max_iter=30)
    >>> res.converged, res.iterations  # one linear iteration, five of the groove law
    (True, 6)
    """
    loads = dict(nt.kw)
    prob = nt.disc.problem(LinearSnow(nt.snow.k), **loads, backend=backend)
    pred = predictor_step(prob, u0, Mx0, tol=tol)
    if not _usable(pred.u):
        pred = solve_newton(prob, u0, Mx0, tol=tol, max_iter=PREDICTOR_ITERATIONS, contact_aware=False)
    x = np.append(pred.u, pred.Mx) if nt.free else np.array(pred.u, float)
    res = nt.solve(*nt._split(lift_onto_groove(nt, x)), tol=tol, max_iter=max_iter)
    res.iterations += pred.iterations
    res.damping = list(pred.damping) + list(res.damping)
    res.step_norms = list(pred.step_norms) + list(res.step_norms)
    return res
