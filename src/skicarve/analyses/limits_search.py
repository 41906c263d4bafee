"""The search of :func:`skicarve.carving_limit`, as named steps: carved turns at given
speeds, each warm-started from the nearest solved one (:class:`_Evaluator`); the upward
scan of the speeds (:func:`_scan`); the lowest carving speed (:func:`_refine_start`); the
crossing of the larger margin through 1 by Brent's method (:func:`_solve_crossing`); the
end of carving by bisection (:func:`_end_of_carving`) and what ended it
(:func:`_seq_feasible`: the skiing equation or the equilibrium).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable

import numpy as np

from .._errors import NoCarvedTurnError
from ..model import dynamics
from .limits_result import LIMITS, CarvingLimit
from .skid import SkidCriteria
from .turn import MAX_EDGING_DEG, Turn, carved_turn

# the messages of carving_limit, under the logger name they had before the split
logger = logging.getLogger("skicarve.analyses.limits")

#: Relative accuracy of the limit speed's binding margin: |max p / p_y - 1| (or
#: |L / C - 1|) below this.
PRESSURE_RTOL = 1e-3


class _Evaluator:
    """Carved turns at given speeds, warm-started from the nearest solved one."""

    def __init__(self, ski, snow, mass, slope_deg, traverse_deg, angulation_deg, n_elements, backend) -> None:
        self.kw = dict(
            mass=mass,
            slope_deg=slope_deg,
            traverse_deg=traverse_deg,
            angulation_deg=angulation_deg,
            n_elements=n_elements,
            backend=backend,
        )
        self.ski, self.snow = ski, snow
        self.solved: dict[float, Turn] = {}
        self.calls = 0

    def warm(self, v) -> Turn | None:
        """The solved turn at the nearest speed (its equilibrium and effective radius)."""
        if not self.solved:
            return None
        vn = min(self.solved, key=lambda s: abs(s - v))
        return self.solved[vn]

    def __call__(self, v: float) -> Turn | None:
        """The converged turn at v, or None (no carved turn or no equilibrium)."""
        self.calls += 1
        try:
            t = carved_turn(self.ski, self.snow, speed=v, warm_start=self.warm(v), **self.kw)
        except NoCarvedTurnError as exc:
            logger.debug("no carved turn at %.4g m/s: %s", v, exc)
            return None
        if not t.converged:
            logger.debug("turn at %.4g m/s did not converge: %s", v, t.message)
            return None
        self.solved[v] = t
        return t


def _seq_feasible(R, v, alpha, beta, ang) -> bool:
    """Whether the skiing equation gives a carved turn within MAX_EDGING_DEG at v."""
    try:
        r = dynamics.skiing_equation_radius(R, v, alpha, beta)
    except NoCarvedTurnError:
        return False
    N = dynamics.normal_force(1.0, alpha)
    L = dynamics.lateral_force(1.0, v, r, alpha, beta)
    return math.degrees(float(dynamics.edging_angle(N, L)) + ang) <= MAX_EDGING_DEG


def _scan(
    ev: _Evaluator,
    speeds: np.ndarray,
    crit: SkidCriteria,
    result: Callable[..., CarvingLimit],
    case: tuple[float, float, float, float],
    v_seq: float,
) -> CarvingLimit:
    """Scan the speeds upward for the first skidding turn (then Brent's method on the
    crossing of the larger margin) or the end of carving (then bisection); ``case`` is
    (R, α, β, angulation)."""
    last_low = None  # highest infeasible speed below the first feasible one
    prev: tuple[float, Turn] | None = None
    v_min = None
    for v in speeds:
        t = ev(float(v))
        if t is None:
            if prev is None:
                last_low = float(v)
                continue
            # carving ended between prev and v: locate the end by bisection
            R, alpha, beta, ang = case
            return _end_of_carving(ev, R, alpha, beta, ang, prev, float(v), crit, result, v_min)
        if prev is None:
            if last_low is not None:
                t, v = _refine_start(ev, last_low, float(v), t)
            v_min = float(v)
            if crit.margin(t) > 1.0:
                return result(
                    None,
                    "yield-at-every-speed",
                    t,
                    v_min,
                    None,
                    f"{crit.describe(t)} already at the lowest carving speed {v_min:.2f} m/s",
                )
            prev = (float(v), t)
            continue
        if crit.margin(t) > 1.0:
            return _solve_crossing(ev, prev, (float(v), t), crit, result, v_min)
        prev = (float(v), t)
    if prev is None:
        return result(
            None,
            "no-carved-turn",
            None,
            None,
            None,
            "no carved turn at any speed up to the skiing-equation limit",
        )
    return result(
        prev[0],
        "skiing-equation",
        prev[1],
        v_min,
        prev[0],
        f"carving ends at the skiing-equation limit ({v_seq:.2f} m/s) before the snow gives way",
    )


def _refine_start(ev, v_lo, v_hi, t_hi, n=6):
    """Bisect the lowest carving speed between an infeasible v_lo and a feasible v_hi."""
    for _ in range(n):
        vm = 0.5 * (v_lo + v_hi)
        tm = ev(vm)
        if tm is None:
            v_lo = vm
        else:
            v_hi, t_hi = vm, tm
    return t_hi, v_hi


def _solve_crossing(ev, lo, hi, crit, result, v_min):
    """Brent's method on the larger margin minus 1 (max p / p_y or L / C) between a
    carving lo and a skidding hi."""
    cache = {lo[0]: lo[1], hi[0]: hi[1]}
    failed = []

    def g(v):
        t = cache.get(v) or ev(v)
        if t is None:  # should not happen inside a carving bracket; treat as yielding
            failed.append(v)
            return 1.0
        cache[v] = t
        return crit.margin(t) - 1.0

    from scipy.optimize import brentq  # here, not at import: 0.1 s of start-up

    v = brentq(g, lo[0], hi[0], xtol=1e-9, rtol=1e-10, maxiter=60)
    # the root's turn: the cached speed nearest v whose pressure is within tolerance
    best = min(cache, key=lambda s: abs(s - v))
    t = cache[best]
    if abs(crit.margin(t) - 1.0) > PRESSURE_RTOL:
        t = ev(v)
        best = v
    by = crit.binding(t)
    what = "the snow yields" if by == "yield" else "the groove wall shears off"
    msg = f"{what} above {best:.3f} m/s"
    if failed:
        msg += f" (equilibrium failed at {len(failed)} speed(s) inside the bracket)"
    return result(best, by, t, v_min, None, msg)


def _end_of_carving(ev, R, alpha, beta, ang, prev, v_bad, crit, result, v_min, n=12):
    """Bisect the end of carving between a carving prev and a failing v_bad; switch to the
    skid crossing if a midpoint skids."""
    v_ok, t_ok = prev
    for _ in range(n):
        vm = 0.5 * (v_ok + v_bad)
        tm = ev(vm)
        if tm is None:
            v_bad = vm
        elif crit.margin(tm) > 1.0:
            return _solve_crossing(ev, (v_ok, t_ok), (vm, tm), crit, result, v_min)
        else:
            v_ok, t_ok = vm, tm
    by = "equilibrium" if _seq_feasible(R, v_bad, alpha, beta, ang) else "skiing-equation"
    return result(
        v_ok,
        by,
        t_ok,
        v_min,
        v_ok,
        f"carving ends at {v_ok:.3f} m/s ({LIMITS[by]}) before the snow gives way",
    )
