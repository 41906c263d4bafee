"""Evaluating a design: the quantities of the targets at a parameter vector
(:class:`_Evaluator`, cached per vector), SLSQP's objective and inequality constraints,
the outcome of each target, and the finite-difference sensitivities at the design.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from .._errors import InputError, NoCarvedTurnError
from ..model.catalogue import MIN_CONTACT_SHARE, describe
from .design_problem import DesignProblem, Target
from .design_result import TargetOutcome

#: A turn quantity's value when no carved turn exists at the design (keeps the optimiser
#: away: a large radius, a pressure ratio far above 1, no contact).
_NO_TURN = {"turn_radius": 1e3, "pressure_ratio": 10.0, "contact_ratio": 0.0, "shear_margin": 10.0}


class _Evaluator:
    """The quantities of the targets at a parameter vector (cached per vector), and the
    count of evaluations (turns computed)."""

    def __init__(self, problem: DesignProblem):
        self.p = problem
        self.cache: dict[bytes, dict] = {}
        self.turns = 0
        self.skis = 0
        self.warm: dict[tuple, object] = {}

    def __call__(self, u: np.ndarray) -> dict:
        key = np.asarray(u, float).round(14).tobytes()
        hit = self.cache.get(key)
        if hit is not None:
            return hit
        p = self.p
        try:
            ski = p.ski(p.from_unit(u))
        except InputError as exc:  # e.g. a sidecut radius whose contact length does not fit
            out = {"error": exc.detail}
            self.cache[key] = out
            return out
        self.skis += 1
        vals: dict = {"mass": ski.mass}
        if any(t.quantity == "swing_weight" for t in p.targets):
            vals["swing_weight"] = describe(ski)["swing_weight_kgm2"]
        turns = {}
        for key_t in {t.turn_key for t in p.targets if t.turn_key is not None}:
            turns[key_t] = self._turn(ski, *key_t)
        vals["turns"] = turns
        self.cache[key] = vals
        return vals

    def _turn(self, ski, speed, beta):
        from .turn import carved_turn

        self.turns += 1
        try:
            t = carved_turn(
                ski, self.p.snow, mass=self.p.mass, speed=speed, slope_deg=self.p.slope_deg,
                traverse_deg=beta, rtol=1e-9, n_elements=self.p.n_elements,
                warm_start=self.warm.get((speed, beta)),
            )  # fmt: skip
        except NoCarvedTurnError:
            return None
        if not t.converged:
            return None
        self.warm[(speed, beta)] = t
        return t

    def quantity(self, vals: dict, t: Target) -> float:
        """The target's quantity at the evaluated design (pressure ratio for carving_speed)."""
        q = t.quantity
        if q in ("mass", "swing_weight"):
            return float(vals[q])
        turn = vals["turns"][t.turn_key]
        qq = "pressure_ratio" if q == "carving_speed" else q
        if turn is None:
            return _NO_TURN[qq]
        if qq == "turn_radius":
            return float(turn.radius)
        if qq == "contact_ratio":
            return float(turn.contact_ratio)
        if qq == "shear_margin":
            return float(turn.shear_margin)
        return float(turn.equilibrium.elastic_max_pressure / self.p.snow.yield_pressure)


def _constraints(ev: _Evaluator, problem: DesignProblem):
    """SLSQP's inequality constraints g(u) ≥ 0, each scaled to O(1), with their labels."""
    out = []
    for t in problem.targets:
        if t.quantity == "carving_speed":
            out.append((t, "max", 1.0))
            continue
        if t.min is not None:
            out.append((t, "min", t.min))
        if t.max is not None:
            out.append((t, "max", t.max))
    funcs: list[tuple[Target, str, float, Callable[[np.ndarray], float]]] = []
    for t, side, bound in out:
        scale = max(abs(bound), 1e-3) if t.quantity != "contact_ratio" else 0.05

        def g(u, t=t, side=side, bound=bound, scale=scale):
            vals = ev(u)
            if "error" in vals:
                return -1.0
            q = ev.quantity(vals, t)
            return ((q - bound) if side == "min" else (bound - q)) / scale

        funcs.append((t, side, bound, g))
    if {"sidecut_radius", "waist_width"} & set(problem.bounds):
        funcs.append((_FITS, "max", _FIT_SHARE, lambda u: _FIT_SHARE - problem.contact_share(u)))
        funcs.append(
            (_FITS_MIN, "min", MIN_CONTACT_SHARE, lambda u: problem.contact_share(u) - MIN_CONTACT_SHARE)
        )
    return funcs


#: The largest contact length L = sqrt(8 D R) (Eq. 1, 2) of a design as a share of its
#: length: the shovel and tail need the rest (catalogue_ski refuses L >= length).
_FIT_SHARE = 0.97
_FITS = Target("mass", min=0.0)  # a stand-in label for the geometric constraint (see _label)
# and for the shortest contact length catalogue_ski builds (MIN_CONTACT_SHARE of the length)
_FITS_MIN = Target("mass", min=0.0)


def _objective(ev: _Evaluator, problem: DesignProblem) -> Callable[[np.ndarray], float]:
    value_targets = [t for t in problem.targets if t.value is not None]

    def f(u):
        vals = ev(u)
        if "error" in vals:
            return 1e3
        s = 0.0
        for t in value_targets:
            q = ev.quantity(vals, t)
            s += ((q - t.value) / max(abs(t.value), 1e-6)) ** 2  # type: ignore[operator]
        return s

    return f


def _outcomes(ev: _Evaluator, problem: DesignProblem, u: np.ndarray) -> list[TargetOutcome]:
    vals = ev(u)
    out = []
    for t in problem.targets:
        if "error" in vals:
            out.append(TargetOutcome(t, None, math.inf, False))
            continue
        q = ev.quantity(vals, t)
        if t.quantity == "carving_speed":
            miss = max(0.0, q - 1.0)
            out.append(TargetOutcome(t, None, miss, miss <= 1e-3))
            continue
        if t.value is not None:
            miss = abs(q - t.value) / max(abs(t.value), 1e-6)
            out.append(TargetOutcome(t, q, miss, miss <= 1e-3))
            continue
        scale = max(abs(t.min if t.min is not None else t.max), 1e-3)  # type: ignore[arg-type]
        viol = max(0.0, (t.min - q) if t.min is not None else 0.0, (q - t.max) if t.max is not None else 0.0)
        out.append(TargetOutcome(t, q, viol, viol <= 1e-3 * scale))
    return out


def _label(c) -> str:
    if c[0] is _FITS:
        return f"the contact length sqrt(8 D R) at most {_FIT_SHARE:g} of the ski length"
    if c[0] is _FITS_MIN:
        return f"the contact length sqrt(8 D R) at least {MIN_CONTACT_SHARE:g} of the ski length"
    return c[0].label


def _max_violation(cons, u) -> float:
    return max([0.0] + [-g(u) for *_, g in cons])


def _sensitivities(ev: _Evaluator, problem: DesignProblem, u: np.ndarray, rel: float = 0.01) -> dict:
    """d quantity / d parameter [quantity unit / parameter unit], central differences."""
    out: dict = {}
    names = problem.names
    for t in problem.targets:
        row = {}
        for k, n in enumerate(names):
            lo, hi = problem.bounds[n]
            up, dn = u.copy(), u.copy()
            up[k], dn[k] = min(u[k] + rel, 1.0), max(u[k] - rel, 0.0)
            vu, vd = ev(up), ev(dn)
            if "error" in vu or "error" in vd:
                row[n] = float("nan")
                continue
            dq = ev.quantity(vu, t) - ev.quantity(vd, t)
            row[n] = dq / ((up[k] - dn[k]) * (hi - lo))
        label = (
            t.label
            if t.quantity != "carving_speed"
            else f"pressure_ratio at {t.min:g} m/s, β {t.traverse_deg:g}°"
        )
        out[label] = row
    return out
