"""One damped Newton method for every solver: Deuflhard's natural-monotonicity test.

The FE solver (:mod:`skicarve.solvers.fem`) and the shooting solvers
(:mod:`skicarve.solvers.shooting`) both solve ``F(x) = 0`` with :func:`damped_newton`;
each describes its problem by a :class:`NewtonSystem`: how to evaluate the residual
and Jacobian at a point, factorise the Jacobian, and compute the Newton correction
``Δ = -J⁻¹ F`` with its scaled norm.

The method (Deuflhard 2004, §3.1.4 "NLEQ-ERR" with the restricted monotonicity test):
a trial ``x + λ Δ`` is accepted when the simplified correction ``Δ̄ = -J(x)⁻¹ F(x + λΔ)``
(old Jacobian, new residual) satisfies ``‖Δ̄‖ ≤ (1 - λ/4) ‖Δ‖``; otherwise λ is cut
to Deuflhard's prediction ``μ = ½ ‖Δ‖ λ² / ‖Δ̄ - (1 - λ) Δ‖`` (between 0.1 λ and
½ λ), and by 4 where ``x + λΔ`` cannot be evaluated. After an accepted step λ grows
by :attr:`NewtonSystem.growth`. Converged when ``‖Δ‖ ≤ tol``, or, with
:attr:`NewtonSystem.simplified_test`, when a full step's ``‖Δ̄‖ ≤ tol`` (then
``x + Δ + Δ̄`` is returned: Δ̄ differs from the next Newton step by O(‖Δ‖ ‖Δ̄‖), so
this saves the last Jacobian and factorisation).

With the optional :attr:`chord_test` of a system (default False; the groove law's,
:class:`~skicarve.analyses.groove_newton.GrooveNewton`) a converging tail saves one more:
after a full step (λ = 1) whose contraction ``Θ = ‖Δ̄‖/‖Δ‖`` predicts that a simplified
Newton (chord) step ``x + Δ̄`` with the same factor would end the iteration, ``2 Θ ‖Δ̄‖
≤ tol``, that step is tried first with the residual alone (``evaluate(x + Δ̄, True,
False)``): its simplified correction ``Δ̄' = -J⁻¹ F(x + Δ̄)`` (the old factor again)
ends the iteration, at ``x + Δ̄ + Δ̄'``, when ``‖Δ̄'‖ ≤ tol`` and ``‖Δ̄'‖ ≤ ¾ ‖Δ̄‖`` (the
monotonicity test of a full step); otherwise it is dropped and the iteration goes on
from ``x`` as without it. The prediction is Newton's affine covariant Lipschitz model
[1]_: ``Θ ≈ ω ‖Δ‖ / 2``, and the old Jacobian's error at ``x + Δ``
contracts a chord step by about ``ω ‖Δ‖ = 2 Θ``. The convergence test stays error
based: a correction computed at the final iterate (with a Jacobian of the tail) below
the tolerance, as the simplified test.

References
----------
.. [1] P. Deuflhard, *Newton Methods for Nonlinear Problems*, Springer, 2004.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

#: Scale [N m] of the edging moment Mx in the step norms of every solver.
MX_SCALE = 1.0
#: Trial points must keep |φ| below this [rad] (89°; tan φ is infinite at 90°).
PHI_GUARD = 1.55


class NewtonSystem(Protocol):
    """What :func:`damped_newton` needs of a problem ``F(x) = 0``.

    Attributes
    ----------
    growth : float
        Factor by which λ may grow after an accepted step (at most to 1).
    simplified_test : bool
        Whether a full step whose simplified correction is below the tolerance ends
        the iteration (``x + Δ + Δ̄``), without another Jacobian.
    roundoff_step : float
        A step norm below which a lost monotonicity test is taken as the round-off
        floor, so that the iterate is converged (0: never).
    bad_start : str
        The message when ``x0`` cannot be evaluated.
    chord_test : bool, optional
        Whether a predicted last chord step is tried (module docstring); a system that
        sets it True must take ``evaluate(x, trial, jacobian)``, ``jacobian=False`` for
        the residual alone (whose ``step`` works, whose ``factorise`` is not called).
        Absent: False.
    """

    growth: float
    simplified_test: bool
    roundoff_step: float
    bad_start: str

    def evaluate(self, x: np.ndarray, trial: bool) -> Any | None:
        """F (and J) at ``x``, or None where ``x`` cannot be evaluated (``trial``: the
        point is a trial of the damping, which may be held to a stricter domain)."""

    def factorise(self, ev: Any) -> tuple[Any, str | None]:
        """``(factor, None)``, or ``(None, message)`` when J is singular or not finite."""

    def step(self, fac: Any, ev: Any, x: np.ndarray) -> tuple[np.ndarray, float, float]:
        """``(Δ, ‖Δ‖, max |Δφ|)``: the correction ``-J⁻¹ F(x)`` with the factor of J, its
        scaled norm (``inf`` if not finite) and the largest change of the torsion angle
        [rad] it makes (0 when the system does not limit it)."""

    def norm(self, v: np.ndarray) -> float:
        """The scaled norm of a correction."""


@dataclass
class NewtonOutcome:
    """What :func:`damped_newton` found. ``iterations`` counts Jacobians factorised."""

    x: np.ndarray
    converged: bool
    message: str
    iterations: int
    damping: list[float] = field(default_factory=list)
    norms: list[float] = field(default_factory=list)


def newton_predictor(system: NewtonSystem, x0: np.ndarray) -> NewtonOutcome:
    """One Newton step from ``x0`` taken without the monotonicity test: ``x0 + λ Δ`` with
    λ = 1, or smaller only where the 0.5 rad limit of the φ updates of
    :func:`damped_newton` cuts it (the point is not evaluated). A predictor for another
    system's Newton method, which is damped itself (the groove law's cold start,
    :func:`skicarve.analyses.groove_start.solve_from_cold`): where the first iteration of
    :func:`damped_newton` accepts its full step, this is its iterate, bit for bit, without
    the evaluation and the simplified correction of the trial point.

    The outcome is never ``converged``; ``iterations`` is 1 after a step, 0 when ``x0``
    cannot be evaluated or its Jacobian factorised (``message`` says which).
    """
    x = np.array(x0, float)
    ev = system.evaluate(x, False)
    if ev is None:
        return NewtonOutcome(x, False, system.bad_start, 0, [], [])
    fac, why = system.factorise(ev)
    if why is not None:
        return NewtonOutcome(x, False, why, 0, [], [])
    dx, nrm, dphi = system.step(fac, ev, x)
    if not math.isfinite(nrm):
        return NewtonOutcome(x, False, "non-finite Newton step", 1, [], [nrm])
    lam = min(1.0, 0.5 / dphi) if dphi > 0 else 1.0
    return NewtonOutcome(x + lam * dx, False, "predictor step", 1, [lam], [nrm])


def damped_newton(
    system: NewtonSystem, x0: np.ndarray, *, tol: float, max_iter: int, lambda_min: float = 1e-4
) -> NewtonOutcome:
    """Solve ``F(x) = 0`` from ``x0`` by damped Newton (see the module docstring).

    Never raises on non-convergence; the outcome says what happened.
    """
    x = np.array(x0, float)
    damping: list[float] = []
    norms: list[float] = []
    ev = system.evaluate(x, False)
    if ev is None:
        return NewtonOutcome(x, False, system.bad_start, 0, damping, norms)
    lam = 1.0
    chord = bool(getattr(system, "chord_test", False))
    for it in range(1, max_iter + 1):
        fac, why = system.factorise(ev)
        if why is not None:
            return NewtonOutcome(x, False, why, it - 1, damping, norms)
        dx, nrm, dphi = system.step(fac, ev, x)
        norms.append(nrm)
        if not math.isfinite(nrm):
            return NewtonOutcome(x, False, "non-finite Newton step", it, damping, norms)
        if nrm <= tol:
            damping.append(1.0)
            return NewtonOutcome(x + dx, True, "converged", it, damping, norms)
        lam = min(1.0, system.growth * lam)
        if dphi > 0:
            lam = min(lam, 0.5 / dphi)  # limit the torsion update to keep |φ| < 90°
        while True:
            xt = x + lam * dx
            evt = system.evaluate(xt, True)
            if evt is not None:
                dxb, nb, _ = system.step(fac, evt, xt)
                if nb <= (1.0 - lam / 4.0) * nrm:
                    if system.simplified_test and lam == 1.0 and nb <= tol:
                        damping.append(1.0)
                        norms.append(nb)
                        return NewtonOutcome(xt + dxb, True, "converged", it, damping, norms)
                    break
                dev = system.norm(dxb - (1.0 - lam) * dx)
                mu = 0.5 * nrm * lam * lam / dev if dev > 0 else 0.5 * lam
                lam = max(min(0.5 * lam, mu), 0.1 * lam)
            else:
                lam *= 0.25
            floor = nrm <= system.roundoff_step
            if lam < lambda_min or (floor and lam < 0.5):
                if floor:  # the monotonicity test is lost in round-off: converged
                    damping.append(1.0)
                    return NewtonOutcome(x + dx, True, "converged (round-off level)", it, damping, norms)
                return NewtonOutcome(
                    x,
                    False,
                    f"damped Newton stalled (damping factor below {lambda_min:g}); step norm {nrm:.3g}",
                    it,
                    damping,
                    norms,
                )
        damping.append(lam)
        x, ev = xt, evt
        if chord and lam == 1.0 and 2.0 * nb * nb <= tol * nrm:  # 2 Θ ‖Δ̄‖ ≤ tol
            xc = xt + dxb
            chordal: Any = system  # (evaluate with the jacobian argument: chord_test)
            evc = chordal.evaluate(xc, True, False)
            if evc is not None:
                dxc, nc, _ = system.step(fac, evc, xc)
                if nc <= tol and nc <= 0.75 * nb:
                    damping.append(1.0)
                    norms.extend((nb, nc))
                    return NewtonOutcome(xc + dxc, True, "converged", it, damping, norms)
    return NewtonOutcome(
        x,
        False,
        f"no convergence in {max_iter} Newton iterations (last step norm {norms[-1]:.3g})",
        max_iter,
        damping,
        norms,
    )
