"""The one sweep engine: lines of cells, warm-started along the line, as scalar tables.

Every sweep of skicarve is made of *lines*: a ski, a snow and fixed conditions, and one
quantity stepped along the line (the traverse angle of :func:`skicarve.turn_sweep`,
the speed of each row of :func:`skicarve.carving_diagram`, the inner axis of a study
file of :func:`skicarve.sweep`), each solve warm-started from the last converged one
of the same line. Lines are independent of each other, so they are the unit a study
distributes over worker processes; the result of a line depends only on the line, never
on what the process computed before (the caches here are caches of content).

- :func:`turn_line`, :func:`equilibrium_line`, :func:`limit_line` yield the outcome of
  each cell of a line (a result object, or the :class:`~skicarve.NoCarvedTurnError`);
- :data:`VARIABLES` is the table of the scalars of a cell per kind of computation
  (name, units, meaning), and :func:`cell_scalars` reads them off an outcome;
- :func:`run_lines` computes a list of :class:`Line` into arrays of those scalars: the
  work of one task of a study.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from .._errors import NoCarvedTurnError
from ..model.ski import Ski
from ..model.snow import SnowLaw
from ..solvers.backend import Backend
from .skid import SKID_NAMES

if TYPE_CHECKING:
    from .turn_memory import LineMemory

#: What a study computes per cell.
Compute = Literal["turn", "equilibrium", "limit"]
COMPUTES: tuple[Compute, ...] = ("turn", "equilibrium", "limit")

#: The ``status`` of a cell of ``compute="turn"``: 0-3 are :data:`skicarve.analyses.turn.TURN_STATUS`,
#: 4 and 5 the two kinds of :class:`~skicarve.NoCarvedTurnError`.
TURN_CELL_STATUS: dict[int, str] = {
    0: "converged",
    1: "radius_not_converged",
    2: "equilibrium_failed",
    3: "final_not_converged",
    4: "no_carved_turn_skiing_equation",
    5: "no_carved_turn_equilibrium",
}
#: The ``status`` of a cell of ``compute="equilibrium"`` (:attr:`Equilibrium.status`).
EQUILIBRIUM_CELL_STATUS: dict[int, str] = {
    0: "converged",
    1: "not_converged",
    2: "mx_too_large",
    3: "outside_model",
    4: "non_finite",
    5: "unbalanced",
}
CELL_STATUS: dict[str, dict[int, str]] = {
    "turn": TURN_CELL_STATUS,
    "equilibrium": EQUILIBRIUM_CELL_STATUS,
}


def cell_status(compute: Compute) -> dict[int, str]:
    """The meanings of the ``status`` codes of a cell (CF ``flag_meanings``): for ``"limit"``
    the keys of :data:`skicarve.analyses.limits.LIMITS` in order (the codes of
    :attr:`CarvingLimit.status`)."""
    if compute == "limit":
        from .limits import LIMITS

        return {i: key.replace("-", "_") for i, key in enumerate(LIMITS)}
    return CELL_STATUS[compute]


#: The ``status`` codes of a cell in words, as the commands print them (``skicarve turn``
#: says "no carved turn" with its reason, ``skicarve limit`` "limited by ..."); the CF
#: ``flag_meanings`` of :func:`cell_status` stay single tokens.
CELL_STATUS_TEXT: dict[str, dict[int, str]] = {
    "turn": {
        0: "converged",
        1: "turn radius not converged",
        2: "an equilibrium of the radius search failed",
        3: "final equilibrium not converged",
        4: "no carved turn (skiing equation)",
        5: "no carved turn (no equilibrium)",
    },
    "equilibrium": {
        0: "converged",
        1: "not converged",
        2: "no equilibrium (Mx too large)",
        3: "outside the model (sinks too deep)",
        4: "non-finite result",
        5: "unbalanced (fails the force balance)",
    },
}


_LIMIT_TEXT = {
    "yield": "limited by yield",
    "skiing-equation": "limited by the skiing equation",
    "equilibrium": "limited by the equilibrium",
    "yield-at-every-speed": "the snow gives way at every speed",
    "no-carved-turn": "no carved turn at any speed",
    "shear": "limited by shear",
}


def cell_status_text(compute: Compute) -> dict[int, str]:
    """The ``status`` codes of a cell of ``compute`` in words (:data:`CELL_STATUS_TEXT`;
    for ``"limit"``, "limited by" and the key of :data:`skicarve.analyses.limits.LIMITS`,
    as ``skicarve limit`` prints it).

    Examples
    --------
    >>> cell_status_text("turn")[4]
    'no carved turn (skiing equation)'
    >>> cell_status_text("limit")[0]
    'limited by yield'
    """
    if compute == "limit":
        from .limits import LIMITS

        return {i: _LIMIT_TEXT[key] for i, key in enumerate(LIMITS)}
    return CELL_STATUS_TEXT[compute]


#: ``verdict`` of a cell: the carve-or-skid check by both criteria (the short names of
#: :data:`skicarve.analyses.skid.SKID_NAMES`), or "unknown" (no p_y nor S_f, no result).
VERDICTS = (*SKID_NAMES.values(), "unknown")
#: numpy dtype of the string scalars of a cell (wide enough for every verdict).
STR_DTYPE = f"<U{max(map(len, VERDICTS))}"


@dataclass(frozen=True)
class Var:
    """One scalar of a cell: its kind (``"f"`` float, NaN when absent; ``"i"`` int, -1 when
    absent; ``"s"`` a short string), its units (UDUNITS spelling, "1" dimensionless) and
    its meaning."""

    kind: Literal["f", "i", "s"]
    units: str
    long_name: str


_EQ_VARS: dict[str, Var] = {
    "contact_ratio": Var("f", "1", "share of the running surface in contact with the snow"),
    "contact_area": Var("f", "m2", "contact area"),
    "max_pressure": Var("f", "Pa", "maximum contact pressure (capped at p_y by the yielding law)"),
    "elastic_max_pressure": Var("f", "Pa", "maximum elastic pressure k e (the yield check's)"),
    "max_pressure_x": Var("f", "m", "position of the maximum pressure along the ski"),
    "edge_penetration": Var("f", "m", "penetration of the loaded edge at the binding"),
    "deflection_at_binding": Var("f", "m", "deflection of the ski at the binding"),
    "force_residual": Var("f", "N", "global vertical force balance residual"),
    "torque_residual": Var("f", "N m", "global torque balance residual"),
    "yield_pressure": Var("f", "Pa", "yield pressure p_y of the snow"),
    "yield_exceeded": Var("i", "1", "1 when k e exceeds p_y somewhere, 0 when not, -1 without p_y"),
    "yield_margin": Var("f", "1", "max k e / p_y"),
    "yield_area": Var("f", "m2", "area where k e exceeds p_y"),
    "yield_share": Var("f", "1", "share of the contact area where k e exceeds p_y"),
    "shear_strength": Var("f", "Pa", "shear strength S_f of the snow"),
    "groove_wall_area": Var("f", "m2", "area of the groove wall beside the loaded edge"),
    "shear_capacity": Var("f", "N", "largest lateral force the groove wall holds (S_f x wall area)"),
    "shear_margin": Var("f", "1", "lateral force / shear capacity (above 1 the wall shears off)"),
    "skid_status": Var("i", "1", "0 carves, 1 skids (pressure), 2 skids (shear), 3 cannot tell"),
    "verdict": Var("s", "", "carves, skids (pressure), skids (shear) or unknown (no p_y nor S_f, no result)"),
}

#: The scalars of a cell per computation: name → :class:`Var`.
VARIABLES: dict[str, dict[str, Var]] = {
    "turn": {
        "status": Var("i", "1", "turn status (flag_meanings)"),
        "radius": Var("f", "m", "model turn radius r"),
        "r_seq": Var("f", "m", "radius of the skiing equation (Eq. 12)"),
        "r_hard": Var("f", "m", "Howe's hard-snow radius (Eq. 3)"),
        "r_soft": Var("f", "m", "Howe's soft-snow radius (Eq. 4)"),
        "effective_radius": Var("f", "m", "effective sidecut radius r / cos atan(L/N)"),
        "normal_force": Var("f", "N", "normal force N (Eq. 10)"),
        "lateral_force": Var("f", "N", "lateral force L (Eq. 13)"),
        "total_force": Var("f", "N", "total force T on the ski"),
        "edging_angle": Var("f", "degree", "edging angle phi"),
        "edging_moment": Var("f", "N m", "edging moment Mx at the binding"),
        "iterations": Var("i", "1", "equilibrium solves of the radius search"),
        **_EQ_VARS,
    },
    "equilibrium": {
        "status": Var("i", "1", "equilibrium status (flag_meanings)"),
        "Mx": Var("f", "N m", "edging moment Mx at the binding"),
        "turn_radius": Var("f", "m", "radius the loaded edge carves"),
        "iterations": Var("i", "1", "Newton iterations"),
        **_EQ_VARS,
    },
    "limit": {
        "status": Var("i", "1", "what limits carving (flag_meanings)"),
        "limit_speed": Var("f", "m s-1", "highest speed at which the turn carves without yielding"),
        "max_pressure": Var("f", "Pa", "max k e of the turn at the limit speed"),
        "yield_pressure": Var("f", "Pa", "yield pressure p_y of the snow"),
        "skiing_equation_limit": Var("f", "m s-1", "speed at which the skiing equation loses its root"),
        "carving_speed_min": Var("f", "m s-1", "lowest speed with a carved turn"),
        "carving_speed_max": Var("f", "m s-1", "highest speed found with a carved turn"),
        "radius": Var("f", "m", "turn radius at the limit speed"),
        "edging_angle": Var("f", "degree", "edging angle at the limit speed"),
        "evaluations": Var("i", "1", "carved turns computed"),
    },
}


def _f(v) -> float:
    return float("nan") if v is None else float(v)


def _eq_scalars(eq, judged=None) -> dict[str, Any]:
    """The scalars of an equilibrium; the carve-or-skid ones from ``judged`` (a Turn,
    whose lateral force is L of Eq. 10, not the equilibrium's Fz sin(phi)) or ``eq``."""
    judged = eq if judged is None else judged
    py = eq.yield_pressure
    has_py = py is not None and math.isfinite(py)
    return {
        "contact_ratio": eq.contact_ratio,
        "contact_area": eq.contact_area,
        "max_pressure": eq.max_pressure,
        "elastic_max_pressure": eq.elastic_max_pressure,
        "max_pressure_x": eq.max_pressure_x,
        "edge_penetration": eq.edge_penetration,
        "deflection_at_binding": eq.deflection_at_binding,
        "force_residual": eq.force_residual,
        "torque_residual": eq.torque_residual,
        "yield_pressure": _f(py),
        "yield_exceeded": int(bool(eq.yield_exceeded)) if has_py else -1,
        "yield_margin": _f(eq.yield_margin) if has_py else float("nan"),
        "yield_area": eq.yield_area if has_py else float("nan"),
        "yield_share": eq.yield_share if has_py else float("nan"),
        "shear_strength": _f(eq.shear_strength),
        "groove_wall_area": float(eq.groove_wall_area),
        "shear_capacity": _f(judged.shear_capacity),
        "shear_margin": _f(judged.shear_margin),
        "skid_status": int(judged.skid_status),
        "verdict": SKID_NAMES.get(judged.skid_status, "unknown"),
    }


def cell_scalars(compute: Compute, outcome) -> dict[str, Any]:
    """The scalars of :data:`VARIABLES` ``[compute]`` of one cell's outcome (a Turn or a
    NoCarvedTurnError, an Equilibrium, a CarvingLimit); absent values are NaN, -1 or
    "unknown"."""
    out: dict[str, Any] = {}
    if compute == "turn":
        if isinstance(outcome, NoCarvedTurnError):
            return {"status": 4 if outcome.from_skiing_equation else 5}
        t = outcome
        out = {
            "status": t.status,
            "radius": _f(t.radius),
            "r_seq": _f(t.r_seq),
            "r_hard": _f(t.r_hard),
            "r_soft": _f(t.r_soft),
            "effective_radius": _f(t.effective_radius),
            "normal_force": t.normal_force,
            "lateral_force": t.lateral_force,
            "total_force": t.total_force,
            "edging_angle": t.edging_angle_deg,
            "edging_moment": t.edging_moment,
            "iterations": t.iterations,
        }
        if t.converged:
            out.update(_eq_scalars(t.equilibrium, judged=t))
        return out
    if compute == "equilibrium":
        eq = outcome
        out = {"status": eq.status, "iterations": eq.iterations}
        if eq.converged:
            out.update(Mx=eq.Mx, turn_radius=_f(eq.turn_radius), **_eq_scalars(eq))
        return out
    lim = outcome
    t = lim.turn
    return {
        "status": lim.status,
        "limit_speed": _f(lim.speed),
        "max_pressure": _f(lim.max_pressure),
        "yield_pressure": lim.yield_pressure,
        "skiing_equation_limit": lim.skiing_equation_limit,
        "carving_speed_min": _f(lim.carving_speed_min),
        "carving_speed_max": _f(lim.carving_speed_max),
        "radius": float("nan") if t is None else _f(t.radius),
        "edging_angle": float("nan") if t is None else t.edging_angle_deg,
        "evaluations": lim.evaluations,
    }


# ------------------------------------------------------------------------- lines
def turn_line(
    ski: Ski,
    snow: SnowLaw | None,
    *,
    along: str,
    values: Sequence[float],
    fixed: Mapping[str, float],
    n_elements: int = 200,
    backend: Backend = "auto",
    memory: LineMemory | None = None,
) -> Iterator[tuple[float, Any]]:
    """Carved turns along one quantity (``along``, a keyword of :func:`skicarve.carved_turn`
    such as ``"traverse_deg"`` or ``"speed"``), each warm-started from the last converged
    turn of the line, its radius search started from the equilibria the line has solved
    (:class:`~skicarve.analyses.turn_memory.LineMemory`: along a line of fixed mass, slope
    and angulation every trial is a sample of the same ``r_model(φ)``). Yields ``(value,
    Turn or NoCarvedTurnError)`` per value; the consumer decides whether a cell without a
    carved turn ends the line. ``memory``: the line's LineMemory (default a new one; the
    carving diagram seeds each row's with the samples of the row before)."""
    from .turn import carved_turn
    from .turn_memory import LineMemory, lent

    warm = None
    memory = LineMemory() if memory is None else memory
    for v in values:
        kw: dict[str, Any] = {**fixed, along: float(v)}
        try:
            with lent(memory):
                t = carved_turn(ski, snow, warm_start=warm, n_elements=n_elements, backend=backend, **kw)
        except NoCarvedTurnError as exc:
            yield v, exc
            continue
        if t.converged:
            warm = t
        yield v, t


def equilibrium_line(
    ski: Ski,
    snow: SnowLaw,
    *,
    along: str,
    values: Sequence[float],
    fixed: Mapping[str, float],
    n_elements: int = 200,
    backend: Backend = "auto",
) -> Iterator[tuple[float, Any]]:
    """Static equilibria (:func:`skicarve.equilibrium`) along ``Fz`` or
    ``edging_angle_deg``, warm-started from the last converged one."""
    from .equilibrium import equilibrium

    warm = None
    for v in values:
        kw: dict[str, Any] = {**fixed, along: float(v)}
        eq = equilibrium(ski, snow, warm_start=warm, n_elements=n_elements, backend=backend, **kw)
        if eq.converged:
            warm = eq
        yield v, eq


def limit_line(
    ski: Ski,
    snow: SnowLaw,
    *,
    along: str,
    values: Sequence[float],
    fixed: Mapping[str, float],
    n_elements: int = 200,
    backend: Backend = "auto",
) -> Iterator[tuple[float, Any]]:
    """Carving limits (:func:`skicarve.carving_limit`) along one of its conditions (each
    limit is its own scan of speeds; no warm start between cells)."""
    from .limits import carving_limit

    for v in values:
        kw: dict[str, Any] = {**fixed, along: float(v)}
        yield v, carving_limit(ski, snow, n_elements=n_elements, backend=backend, **kw)


LINES = {"turn": turn_line, "equilibrium": equilibrium_line, "limit": limit_line}


@dataclass(frozen=True)
class Line:
    """One line of a study: the ski, the snow, the fixed conditions (keywords of the
    computation, SI units and degrees as named) and the values of ``along``."""

    ski: Ski
    snow: SnowLaw
    fixed: dict[str, float]
    along: str
    values: tuple[float, ...]
    #: where the line's cells go in the study's arrays (the flat index of its first cell)
    offset: int = 0
    extra: dict = field(default_factory=dict)


def run_lines(
    compute: Compute, lines: Sequence[Line], *, n_elements: int = 200, backend: Backend = "auto"
) -> dict[str, np.ndarray]:
    """Compute ``lines`` (one task of a study) into arrays: for every name of
    :data:`VARIABLES` ``[compute]``, the values of the cells in line order (the cells of
    the first line, then of the second, ...)."""
    spec = VARIABLES[compute]
    n = sum(len(line.values) for line in lines)
    arrays: dict[str, np.ndarray] = {}
    for name, var in spec.items():
        if var.kind == "f":
            arrays[name] = np.full(n, np.nan)
        elif var.kind == "i":
            arrays[name] = np.full(n, -1, dtype=np.int32)
        else:
            arrays[name] = np.full(n, "unknown", dtype=STR_DTYPE)
    i = 0
    for line in lines:
        gen = LINES[compute](
            line.ski,
            line.snow,
            along=line.along,
            values=line.values,
            fixed=line.fixed,
            n_elements=n_elements,
            backend=backend,
        )
        for _, outcome in gen:
            for name, v in cell_scalars(compute, outcome).items():
                arrays[name][i] = v
            i += 1
    return arrays
