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
    problem: DesignProblem, first: Target, second: Target, n: int = 7, *, maxiter: int = 60
) -> ParetoFront:
    """The Pareto front of two quantities to minimise, by the ε-constraint method.

    Minimise ``first`` (its quantity; value and range are ignored) subject to
    ``second ≤ ε`` and the problem's own range constraints, for ``n`` values of ε from the
    best ``second`` to the ``second`` of the design best in ``first`` (both found first).
    Each problem is solved from two starts, the point before on the front and the
    straight line between the two ends (SLSQP, as :func:`design`), and keeps the better.
    To maximise a quantity, e.g. the contact ratio, there is no sign option: pick a
    quantity whose smaller value is better (turn radius, pressure ratio, mass, swing
    weight).
    """
    from scipy.optimize import minimize

    for t in (first, second):
        if t.quantity == "carving_speed":
            raise InputError("pareto", "carving_speed is a constraint; use pressure_ratio at that speed")
    if isinstance(n, bool) or not isinstance(n, int) or not 2 <= n <= 50:
        raise InputError("n", f"expected an integer in [2, 50], got {n!r}")
    targets = [*problem.targets, first, second]
    prob = DesignProblem(
        problem.bounds,
        targets,
        problem.snow,
        problem.mass,
        problem.slope_deg,
        problem.base,
        problem.n_elements,
    )
    ev = _Evaluator(prob)
    cons = [g for t, *_, g in _constraints(ev, problem)]  # the problem's ranges only
    nvar = len(prob.bounds)

    def q(t):
        def fn(u):
            vals = ev(u)
            return 1e3 if "error" in vals else ev.quantity(vals, t)

        return fn

    f1, f2 = q(first), q(second)
    s1 = max(abs(f1(prob.to_unit(prob.start()))), 1e-6)
    s2 = max(abs(f2(prob.to_unit(prob.start()))), 1e-6)

    def solve(fun, u0, extra=()):
        res = minimize(
            fun, u0, method="SLSQP", bounds=[(0.0, 1.0)] * nvar,
            constraints=[{"type": "ineq", "fun": g} for g in (*cons, *extra)],
            options={"maxiter": maxiter, "ftol": 1e-10, "eps": 1e-5},
        )  # fmt: skip
        u = np.clip(res.x, 0.0, 1.0)
        ok = all(g(u) >= -1e-3 for g in (*cons, *extra))
        return u, ok

    u0 = prob.to_unit(prob.start())
    ua, oka = solve(lambda u: f1(u) / s1, u0)
    ub, okb = solve(lambda u: f2(u) / s2, ua)
    lo, hi = f2(ub), f2(ua)
    eps = np.linspace(lo, hi, n)[1:-1]
    pts = [(ub, okb, math.nan)]
    u = ub
    for k, e in enumerate(eps, start=1):
        # two starts: the point before on the front, and the straight line between the ends
        tries = []
        for start in (u, ub + (ua - ub) * k / (n - 1)):
            uu, ok = solve(lambda v: f1(v) / s1, start, extra=(lambda v, e=e: (e - f2(v)) / s2,))
            tries.append((not ok, f1(uu), uu, ok))
        _, _, u, ok = min(tries, key=lambda r: (r[0], r[1]))
        pts.append((u, ok, float(e)))
    pts.append((ua, oka, math.nan))
    return ParetoFront(
        first, second,
        np.array([f1(p[0]) for p in pts]), np.array([f2(p[0]) for p in pts]),
        np.array([p[2] for p in pts]), [prob.from_unit(p[0]) for p in pts],
        np.array([p[1] for p in pts]),
    )  # fmt: skip
