"""The result of a design (:class:`DesignResult`, with its text report) and how close
each target came (:class:`TargetOutcome`)."""

from __future__ import annotations

from dataclasses import dataclass, field

from ..model.ski import Ski
from .design_problem import PARAMETERS, DesignProblem, Target


@dataclass(frozen=True)
class TargetOutcome:
    """How close one target came: the achieved value, the miss (relative for a value,
    the violation in the target's unit for a range; 0 when met) and whether it is met."""

    target: Target
    achieved: float | None
    miss: float
    met: bool


@dataclass(frozen=True, eq=False)
class DesignResult:
    """Result of :func:`design`.

    Attributes
    ----------
    feasible : bool
        Every range constraint met (to 1e-3 of its scale).
    parameters : dict
        The design's free parameters (SI).
    ski : Ski
        The designed ski.
    outcomes : list of TargetOutcome
    binding : str or None
        When infeasible, the constraint missed by the most; when feasible, the active
        constraints (within 1e-3), or None.
    objective : float
        Sum of squared relative misses of the value targets.
    sensitivities : dict
        ``target label -> {parameter: d quantity / d parameter}`` by central finite
        differences at the design (a step of 1 % of each parameter's range; clipped
        into the bounds, one-sided there).
    carving_limit : dict
        ``traverse -> carving-limit speed [m/s]`` of the design (per carving_speed target).
    starts : int
        Starts run; ``evaluations`` the designs evaluated and ``turns`` the carved turns
        computed.
    message : str
    """

    feasible: bool
    parameters: dict
    ski: Ski
    outcomes: list
    binding: str | None
    objective: float
    sensitivities: dict
    carving_limit: dict
    starts: int
    evaluations: int
    turns: int
    message: str
    problem: DesignProblem = field(repr=False)

    def report(self) -> str:
        """The design, the targets and the sensitivities as text."""
        p = self.problem
        lines = [("feasible" if self.feasible else "INFEASIBLE") + f": {self.message}", "", "parameters:"]
        for n, v in self.parameters.items():
            lo, hi = p.bounds[n]
            lines.append(f"  {n:<15} {v:.6g} {PARAMETERS[n][3]}   (bounds {lo:g} to {hi:g})")
        lines += ["", "targets:"]
        for o in self.outcomes:
            got = "—" if o.achieved is None else f"{o.achieved:.5g}"
            state = "met" if o.met else "MISSED"
            lines.append(f"  {o.target.label:<45} achieved {got:>9}   {state} (miss {o.miss:.2g})")
        for beta, v in self.carving_limit.items():
            lines.append(f"  carving limit at β {beta:g}°: " + ("none" if v is None else f"{v:.3f} m/s"))
        if self.binding:
            lines.append(f"  binding: {self.binding}")
        lines += [
            "",
            "sensitivities d(quantity)/d(parameter) at the design (central differences, 1 % of range):",
        ]
        for label, row in self.sensitivities.items():
            cells = ", ".join(f"{n} {d:.3g}" for n, d in row.items())
            lines.append(f"  {label}: {cells}")
        lines.append(
            f"\n{self.starts} starts, {self.evaluations} designs evaluated, {self.turns} carved turns"
        )
        return "\n".join(lines)
