"""The trade-off between two design quantities: :func:`pareto_front` (the ε-constraint
method over :func:`skicarve.analyses.design.design`'s problem) and its result
:class:`ParetoFront`."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._errors import InputError
from .design_eval import _constraints, _Evaluator
from .design_problem import DesignProblem, Target
from .design_tasks import check_scheduler, run_tasks


@dataclass(frozen=True, eq=False)
class ParetoFront:
    """Result of :func:`pareto_front`: the trade-off between two quantities.

    ``first`` and ``second`` [their units] are the achieved values along the front, from
    the design best in ``second`` to the design best in ``first``; ``parameters`` the
    free parameters of each point; ``eps`` the bound on ``second`` of each ε-constraint
    problem (NaN for the two end points).
    """

    first_target: Target
    second_target: Target
    first: np.ndarray
    second: np.ndarray
    eps: np.ndarray
    parameters: list
    feasible: np.ndarray


def pareto_front(
    problem: DesignProblem,
    first: Target,
    second: Target,
    n: int = 7,
    *,
    maxiter: int = 60,
    scheduler="serial",
) -> ParetoFront:
    """The Pareto front of two quantities to minimise, by the ε-constraint method.

    Minimise ``first`` (its quantity; value and range are ignored) subject to
    ``second ≤ ε`` and the problem's own range constraints, for ``n`` values of ε from the
    best ``second`` to the ``second`` of the design best in ``first`` (both found first).
    Each interior problem is solved from two starts, the straight line between the two
    ends and the end best in ``second`` (which meets every ε), by SLSQP as :func:`design`,
    and keeps the better. The interior points are independent of each other, so they
    run as tasks on ``scheduler`` (as :func:`design`'s starts: ``"serial"`` by default,
    ``"local"``, an address or a Client; the same front, bit for bit, on each). To
    maximise a quantity, e.g. the contact ratio, there is no sign option: pick a
    quantity whose smaller value is better (turn radius, pressure ratio, mass, swing
    weight).
    """
    for t in (first, second):
        if t.quantity == "carving_speed":
            raise InputError("pareto", "carving_speed is a constraint; use pressure_ratio at that speed")
    if isinstance(n, bool) or not isinstance(n, int) or not 2 <= n <= 50:
        raise InputError("n", f"expected an integer in [2, 50], got {n!r}")
    scheduler = check_scheduler(scheduler)
    prob = _with_quantities(problem, first, second)
    ev = _Evaluator(prob)
    u0 = prob.to_unit(prob.start())
    scales = tuple(max(abs(_quantity(ev, t, u0)), 1e-6) for t in (first, second))
    args = (problem, first, second, scales, maxiter)
    ua, oka, a1, a2 = _front_point(*args, "first", (u0,), None)
    ub, okb, b1, b2 = _front_point(*args, "second", (ua,), None)
    eps = np.linspace(b2, a2, n)[1:-1]
    inner = run_tasks(
        _front_point,
        [(*args, "first", (ub + (ua - ub) * k / (n - 1), ub), float(e)) for k, e in enumerate(eps, start=1)],
        scheduler,
    )
    pts = [(ub, okb, b1, b2, math.nan)]
    pts += [(*r, float(e)) for r, e in zip(inner, eps, strict=True)]
    pts.append((ua, oka, a1, a2, math.nan))
    return ParetoFront(
        first, second,
        np.array([p[2] for p in pts]), np.array([p[3] for p in pts]),
        np.array([p[4] for p in pts]), [prob.from_unit(p[0]) for p in pts],
        np.array([p[1] for p in pts]),
    )  # fmt: skip


def _with_quantities(problem: DesignProblem, first: Target, second: Target) -> DesignProblem:
    """The problem with the two quantities of the front among its targets (so that the
    evaluator computes their turns)."""
    return DesignProblem(
        problem.bounds,
        [*problem.targets, first, second],
        problem.snow,
        problem.mass,
        problem.slope_deg,
        problem.base,
        problem.n_elements,
    )


def _quantity(ev: _Evaluator, t: Target, u: np.ndarray) -> float:
    vals = ev(u)
    return 1e3 if "error" in vals else ev.quantity(vals, t)


def _front_point(problem, first, second, scales, maxiter, which, starts, eps):
    """One problem of the front (a task, with its own evaluator): minimise ``first`` (or
    ``second``, ``which``) under the problem's ranges and, with ``eps``, ``second ≤ eps``,
    from each of ``starts``; the better result. Returns ``(u, constraints met, first,
    second)``."""
    from scipy.optimize import minimize

    prob = _with_quantities(problem, first, second)
    ev = _Evaluator(prob)
    cons = [g for t, *_, g in _constraints(ev, problem)]  # the problem's ranges only
    s1, s2 = scales
    if eps is not None:
        cons.append(lambda v: (eps - _quantity(ev, second, v)) / s2)
    t, s = (first, s1) if which == "first" else (second, s2)
    nvar = len(prob.bounds)
    tries = []
    for u0 in starts:
        res = minimize(
            lambda v: _quantity(ev, t, v) / s, u0, method="SLSQP", bounds=[(0.0, 1.0)] * nvar,
            constraints=[{"type": "ineq", "fun": g} for g in cons],
            options={"maxiter": maxiter, "ftol": 1e-10, "eps": 1e-5},
        )  # fmt: skip
        u = np.clip(res.x, 0.0, 1.0)
        ok = all(g(u) >= -1e-3 for g in cons)
        tries.append((not ok, _quantity(ev, t, u), u, ok))
    _, _, u, ok = min(tries, key=lambda r: (r[0], r[1]))
    return u, ok, _quantity(ev, first, u), _quantity(ev, second, u)
