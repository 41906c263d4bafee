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
the tip that lies deeper below its floor than its lift depth (:func:`lift_onto_groove`;
the floor at a node: the deepest edge penetration of the nodes ahead) to that depth: in
the forebody (from the edge's deepest point to the tip) :data:`LIFT_DEPTH` of the
unloading window, in the afterbody :data:`TAIL_DEPTH` at the tail's contact point falling
linearly to 0 at the deepest point. The ramp follows the converged afterbody in kind: at
the deepest point the edge is on the floor it cuts itself (``e = g``), behind it the
sections ride in the window of that floor (measured on the carved cases of the set
below, at the solution: 0.2-0.75 of the window at the tail's contact point, 0.4-0.85
half-way to the deepest point; ski B at 600 N and 70°, whose deepest point is at the
tail, aside); its slope is the measured best of those tried (below). Against the uniform
depth before (0.35 of the window) it shortens the slow phase of the semismooth Newton,
the steps (contraction ~0.2) while the afterbody's active set settles. It then starts the
groove law's damped Newton there. The linear step is taken without its monotonicity test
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
angle, all converged before and after; the same solutions to 1e-11 m), the tail profile
against the uniform 0.35 before it: the benchmark case (ski A, 1e8, 1200 N, 45°, 200
el.) 6 / 4 against 7 / 5 (step norms 8.2, 0.59, 0.15, 0.0065, then the chord step,
against 8.8, 0.93, 0.19, 0.041, 0.0017), plus the predictor's one linear iteration; at
15° 7.2 (8) / 5.3 (6) against 7.9 (9) / 6.1 (7); at 45° 7.4 (9) / 5.3 (7) against 8.1
(10) / 6.0 (7); at 70° 7.6 (11) / 5.5 (8) against 7.3 (10) / 5.4 (7) (9 of 24 cases
dearer, 9 cheaper; ski B at 600 N and 3e8, 200 el., 6 / 5 becomes 11 / 8: its deepest
point is at the tail, so the forebody's depth applies to the whole edge); in schuss 15.2 (22) /
11.1 (15) against 16.7 (24) / 12.0 (16). Weighing an evaluation with the Jacobian 0.2 ms,
one without it and a factorisation 0.1 ms each, the mean over the 112 solves of the set
(16 of them on the numpy code) is 2.48 against 2.66 ms, 77 solves cheaper and 19 dearer.
The uniform lift (session 11) against the solve without it: the benchmark 7 / 6 against
13 / 10 (7 / 5 since the chord test of :func:`~skicarve.solvers.newton.damped_newton`);
at 45° 8.1 / 6.4 against 11.6 / 8.9; in schuss 16.6 / 12.6 against 18.7 / 12.3.
Also tried (the mean cost over the set as above, and the benchmark's counts): with the
forebody at 0.35, the tail's depth 0.7-0.9 (2.51-2.53, the benchmark 6 / 5), 1.0 (onto
the window's bottom, where the law has no stiffness: 2.68, 8 / 6, damped), 1.1 (2.80);
with the forebody at 0.5, the tail's 0.9 (2.47, 6 / 4) and 0.95 (2.49, 7 / 5: its first
step damped to 0.5; 0.85 is taken for the margin to that); with the tail's 0.9, the
forebody's 0.15 (2.53, 6 / 5), 0.45 (2.47, 6 / 4), 0.55-0.7 (2.52-2.55, 6 / 4), 0.8
(2.61, 6 / 5); the ramp's shape as a power of the distance, 0.5-1.5 (2.50-2.58), or
constant in the afterbody and falling to 0 only over the last 20-50 % before the deepest
point (2.49-2.56); h' corrected by the lift's derivative (2.58-2.82: the lift's edges
give h' spikes, the first step's norm ~200); the overhang behind the tail's contact
point moved with the lift (2.48: one solve cheaper, one dearer); the afterbody's depth
below its floor as the predictor's scaled by c (``g - e`` times c, at most 0.6-0.9 of
the window: the converged afterbody's depth is 0.12-0.28 of the predictor's on the
carved cases, 0.12-0.14 at 15-45°, about k/k_u, the window's stiffness against the
loading branch's), c = 0.08-0.2 (2.44-2.53; the best, c = 0.1 at most 0.9, 2.44 with the
benchmark 6 / 4 but its last correction 9.1e-8 against the tolerance 1e-7, the ramp's
1.8e-8; c = 0.15 and 0.2 at most 0.9: the benchmark 6 / 5 and 7 / 5). Earlier, with the
uniform lift: the groove law's own first Newton step as the predictor (45°: 8.2 / 7.0;
the benchmark 8 / 7); two linear iterations (45°: 9.8 / 7.4; with the tail profile too:
the mean cost 2.80, the benchmark 8 / 6: the second step springs the afterbody farther
back, toward the linear law's solution); a tilted default start that puts the forebody
on loading and the afterbody in the window of the waist (the benchmark 7 / 6, but 45°
12.0 / 9.0 on the set: the argmax moves in the first step); λ growing by 10 or to 1
after each accepted step (more evaluations, 14.0 / 8.9 at 45°); a uniform depth of 0.5
(session 12: the benchmark 6 / 5, but 22 of 144 cases take more iterations). At k_u =
100 k the cold solve is not used (as before: the linear law's equilibrium is the start):
with the predictor it would take more iterations there (45°: 30.9 against 29.0).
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

#: Where the lift puts a node of the forebody (ahead of the edge's deepest point) below
#: its unloading window: this fraction of the window's width ``g k / k_u`` below the floor
#: g (0: onto the floor, 1: onto the window's bottom).
LIFT_DEPTH = 0.5
#: ... and a node of the afterbody: this fraction at the tail's contact point, falling
#: linearly to 0 at the deepest point (as the converged afterbody lies: module docstring).
TAIL_DEPTH = 0.85
#: Damped Newton iterations of the linear law that predict the groove law's start where
#: the undamped step does not do (two are worse: 45° 9.8 evaluations a solve against 8.1
#: with one).
PREDICTOR_ITERATIONS = 1


def lift_onto_groove(
    nt: GrooveNewton, x: np.ndarray, depth: float = LIFT_DEPTH, tail_depth: float = TAIL_DEPTH
) -> np.ndarray:
    """``x`` with every node of the loaded edge that lies deeper than its lift depth ``d``
    of the unloading window below its floor lifted to that depth (module docstring): a
    copy in which h is lowered where the edge's penetration ``e < (1 - d k/k_u) g`` (``g >
    0``; nodes behind the tail's contact point excluded), to ``e = (1 - d k/k_u) g``.

    ``d`` is ``depth`` at the nodes from the edge's deepest point (the largest ``e`` of the
    nodes at or ahead of the tail's contact point) to the tip, and behind it
    ``tail_depth`` at the tail's contact point falling linearly in x to 0 at the deepest
    point. The penetration of the edge at a node is ``σ tan φ y_c - (h + c)``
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
    nodes = nt.disc.mesh.nodes
    first = int(np.argmax(ahead))  # the first node at or ahead of the tail's contact point
    deep = int(np.argmax(np.where(ahead, e, -np.inf)))
    span = max(nodes[deep] - nodes[first], np.finfo(float).tiny)
    d = np.full(e.size, float(depth))
    d[:deep] = tail_depth * np.clip((nodes[deep] - nodes[:deep]) / span, 0.0, 1.0)
    target = (1.0 - d * (nt.snow.k / nt.snow.ku)) * g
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
    >>> res.converged, res.iterations  # one linear iteration, four of the groove law
    (True, 5)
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
