"""Inverse design of a catalogue ski (:func:`design`, ``skicarve design``): the sidecut
radius, waist width, EI_max, EI decay, camber and GJ ratio, each within bounds, that meet
targets and constraints on the turn the ski carves.

The design variables are parameters of :func:`skicarve.model.catalogue.catalogue_ski`
(the others stay at the base ski's values). A :class:`Target` names a quantity, the turn
it is measured in (speed and traverse angle; the skier, slope and snow are the
problem's), and either a value to meet or a range to keep:

============== ============================================ =====================
quantity       what                                         unit
============== ============================================ =====================
turn_radius    radius r of the equilibrium carved turn      m
pressure_ratio max k e / p_y in that turn (1: the snow       -
               begins to yield)
contact_ratio  contact area / running surface in that turn  -
shear_margin   L / C in that turn: the lateral force over   -
               the groove wall's shear capacity (1: the
               wall shears off, the ski skids)
carving_speed  the carving limit (highest speed still       m/s (``min`` only)
               carving) at the traverse angle
mass           the ski's mass                               kg
swing_weight   ∫ ρ (x - x_cm)² dx about the balance point   kg m²
============== ============================================ =====================

The optimiser is :func:`scipy.optimize.minimize` with ``method="SLSQP"`` (sequential
least squares programming, Kraft 1988): it takes bounds and inequality constraints
directly, converges in few iterations on a handful of smooth variables, and needs only
the function values (gradients by forward differences), which suits an objective of a few
expensive turns. trust-constr would also do, at several times the evaluations. The
variables are scaled to [0, 1] within their bounds; the objective is the sum of squared
relative misses of the value targets, the constraints are the ranges. It starts from
the base ski (clipped into the bounds) and from ``starts - 1`` points of a scrambled
Sobol sequence in the box, and keeps the best feasible result.

``carving_speed`` (at least v) is a constraint on the turn at v: ``pressure_ratio ≤ 1``
there. That is the same statement, since max k e grows with speed in every case we have
computed (:func:`skicarve.carving_limit`, Notes), and it is smooth, whereas the limit
speed itself is found to 0.1 % and would make finite differences noisy; the report gives
the real carving limit of the design.

The code is split by topic: the parameters, targets and problem in
:mod:`~skicarve.analyses.design_problem`, the evaluation (objective, constraints,
sensitivities) in :mod:`~skicarve.analyses.design_eval`, the result and its report in
:mod:`~skicarve.analyses.design_result`, the Pareto front in
:mod:`~skicarve.analyses.design_pareto`; this module has the optimiser and re-exports
the rest (the import paths of before all work).
"""

from __future__ import annotations

import logging
import math

import numpy as np

from .._errors import InputError, NoCarvedTurnError
from ..model.ski import Ski
from .design_eval import (
    _constraints,
    _Evaluator,
    _label,
    _max_violation,
    _objective,
    _outcomes,
    _sensitivities,
)
from .design_pareto import ParetoFront, pareto_front
from .design_problem import (
    PARAMETERS,
    QUANTITIES,
    TURN_QUANTITIES,
    DesignProblem,
    DesignTarget,
    Target,
)
from .design_result import DesignResult, TargetOutcome
from .design_tasks import check_scheduler, run_tasks

__all__ = [
    "PARAMETERS", "QUANTITIES", "TURN_QUANTITIES", "DesignProblem", "DesignResult", "DesignTarget",
    "ParetoFront", "Target", "TargetOutcome", "design", "pareto_front",
]  # fmt: skip

logger = logging.getLogger(__name__)


def design(problem: DesignProblem, *, starts: int = 4, seed: int = 0, maxiter: int = 60,
           sensitivities: bool = True, scheduler="serial") -> DesignResult:  # fmt: skip
    """Find the catalogue ski that best meets the targets within the bounds.

    Parameters
    ----------
    problem : DesignProblem
    starts : int
        Optimisations run: from the base ski and from ``starts - 1`` Sobol points.
    seed : int
        Seed of the Sobol scrambling (the result is reproducible).
    maxiter : int
        SLSQP iterations per start.
    sensitivities : bool
        Compute the finite-difference sensitivities at the design.
    scheduler : {"serial", "local"}, str or distributed.Client
        Where the starts run (they are independent): ``"serial"`` in this process (the
        default); ``"local"``, a Dask LocalCluster of one worker process per core; the
        address of a Dask scheduler; or a Client (the ``sweep`` extra). Each start has its
        own evaluator, so the result is the same, bit for bit, on every scheduler.

    Returns
    -------
    DesignResult
        ``feasible=False`` with the binding constraint and the best compromise (the least
        violation, then the best objective) when the targets cannot all be met.

    Examples
    --------
    >>> import skicarve as sc
    >>> from skicarve.analyses.design import DesignProblem, Target, design
    >>> prob = DesignProblem(
    ...     bounds={"sidecut_radius": (12.0, 24.0)},
    ...     targets=[Target("turn_radius", value=11.0, speed=10.0, traverse_deg=90.0)],
    ...     snow=sc.LinearSnow(1e8),
    ... )
    >>> res = design(prob, starts=1, sensitivities=False)
    >>> print(f"R = {res.parameters['sidecut_radius']:.2f} m carves {res.outcomes[0].achieved:.3f} m")
    R = 16.61 m carves 11.000 m
    """
    from scipy.stats import qmc

    if isinstance(starts, bool) or not isinstance(starts, int) or not 1 <= starts <= 100:
        raise InputError("starts", f"expected an integer in [1, 100], got {starts!r}")
    scheduler = check_scheduler(scheduler)
    n = len(problem.bounds)
    u0s = [problem.to_unit(problem.start())]
    if starts > 1:
        sob = qmc.Sobol(n, scramble=True, seed=seed).random(
            2 ** math.ceil(math.log2(starts - 1)) if starts > 2 else 1
        )
        u0s += list(sob[: starts - 1])
    runs = run_tasks(_start_run, [(problem, u0, maxiter) for u0 in u0s], scheduler)
    for u0, r in zip(u0s, runs, strict=True):
        logger.info("start %s: violation %.3g, objective %.3g (%s)", u0, r[0], r[1], r[3])
    # the best run's design is evaluated afresh here (the outcomes, the binding constraint,
    # the sensitivities): the same numbers whichever process ran the starts
    ev = _Evaluator(problem)
    cons = _constraints(ev, problem)
    feasible_runs = [r for r in runs if r[0] <= 1e-3]
    best = min(feasible_runs or runs, key=lambda r: (r[1], r[0]) if feasible_runs else (r[0], r[1]))
    u = best[2]
    viol, obj = _max_violation(cons, u), float(_objective(ev, problem)(u))
    feasible = viol <= 1e-3
    outcomes = _outcomes(ev, problem, u)
    binding = None
    if not feasible:
        worst = max(cons, key=lambda c: -c[3](u))
        binding = _label(worst)
        message = f"the targets cannot all be met within the bounds; the binding constraint is {binding}"
    else:
        active = [c for c in cons if abs(c[3](u)) <= 1e-3]
        binding = "; ".join(f"{_label(c)} (active)" for c in active) or None
        message = "all constraints met" + (
            "" if obj <= 1e-6 else f"; the value targets miss by {math.sqrt(obj):.2g} (rms, relative)"
        )
    params = problem.from_unit(u)
    ski = problem.ski(params)
    lims = _limits(problem, ski)
    sens = _sensitivities(ev, problem, u) if sensitivities else {}
    return DesignResult(
        feasible,
        params,
        ski,
        outcomes,
        binding,
        obj,
        sens,
        lims,
        len(u0s),
        len(ev.cache) + sum(r[4] for r in runs),
        ev.turns + sum(r[5] for r in runs),
        message,
        problem,
    )


def _start_run(problem: DesignProblem, u0: np.ndarray, maxiter: int) -> tuple:
    """One start of :func:`design` (a task): SLSQP from ``u0`` with its own evaluator.
    Returns ``(violation, objective, u, message, designs evaluated, turns computed)``."""
    from scipy.optimize import minimize

    ev = _Evaluator(problem)
    f = _objective(ev, problem)
    cons = _constraints(ev, problem)
    n = len(problem.bounds)
    res = minimize(
        f, np.clip(u0, 0.0, 1.0), method="SLSQP", bounds=[(0.0, 1.0)] * n,
        constraints=[{"type": "ineq", "fun": g} for *_, g in cons],
        options={"maxiter": maxiter, "ftol": 1e-12, "eps": 1e-5},
    )  # fmt: skip
    u = np.clip(res.x, 0.0, 1.0)
    return _max_violation(cons, u), float(f(u)), u, str(res.message), len(ev.cache), ev.turns


def _limits(problem: DesignProblem, ski: Ski) -> dict:
    from .limits import carving_limit

    out = {}
    for t in problem.targets:
        if t.quantity == "carving_speed":
            try:
                lim = carving_limit(ski, problem.snow, problem.mass, problem.slope_deg, t.traverse_deg)
                out[t.traverse_deg] = lim.speed
            except NoCarvedTurnError:
                out[t.traverse_deg] = None
    return out
