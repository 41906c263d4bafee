"""Converged means balanced (issue 12).

A converged FE result must satisfy the global force balance to 1e-3 of Fz + m g, or
say ``converged=False`` with the reason. Before the contact-aware quadrature
(:func:`skicarve.solvers.fem.split_rule`) FE-200 reported ``converged`` for ski B at
Fz = 50 N on k = 1e9 N/m³ with 2.4 % of the load unbalanced, and 100 of the 3000 cases
of ``benchmarks/bench_balance_grid.py`` were off by more than 1e-3.

The balance is checked two ways: the solver's ``force_residual`` and, independently of
it and of the solver's quadrature, the pressure field of the FE solution integrated on
a fine grid (``bench_balance_grid.pressure_balance``).
"""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

import skicarve as sc
from skicarve.model.constants import GRAVITY

_spec = importlib.util.spec_from_file_location(
    "bench_balance_grid", Path(__file__).parents[1] / "benchmarks" / "bench_balance_grid.py"
)
grid = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(grid)

SKIS = {name: sc.builtin_ski(name) for name in grid.SKIS}


def _check(ski, snow, res, Fz):
    load = Fz + ski.mass * GRAVITY
    if not res.converged:
        assert res.message, "a refusal must say why"
        return None
    assert abs(res.force_residual) <= grid.TOL * load, res.force_residual / load
    force, moment, torque = grid.pressure_balance(ski, snow, res, nx=20001, ny=41)
    assert abs(force) <= grid.TOL, force
    assert abs(moment) <= grid.TOL, moment
    assert abs(torque) <= grid.TOL, torque
    return force


def test_the_subset_of_the_grid_is_converged_and_balanced_or_refused():
    """200 fixed cases of the 3000 (ski, k, Fz, edging angle) of the benchmark."""
    cases = grid.subset(200)
    assert len(cases) == 200 and any(k >= 2e7 and Fz < 100 for _, k, Fz, _ in cases)
    n_conv = 0
    for name, k, Fz, ang in cases:
        ski, snow = SKIS[name], sc.LinearSnow(k=k)
        res = sc.equilibrium(ski, snow, Fz=Fz, edging_angle_deg=ang)
        if _check(ski, snow, res, Fz) is not None:
            n_conv += 1
    assert n_conv >= 190  # the rule allows refusals, but the solver should not need them


@pytest.mark.parametrize("angle", [0.0, 30.0])
def test_the_reproducer_balances_on_every_mesh(angle, backend):
    """``skicarve solve B --Fz 50 --k 1e9``: 2.4 % unbalanced at 200 elements before (and
    0.9 % at 100, 0.4 % at 400); the balance now holds on every mesh, and h(0) converges."""
    ski, snow = SKIS["B"], sc.LinearSnow(k=1e9)
    h0 = {}
    for n in (100, 200, 400, 800):
        res = sc.equilibrium(ski, snow, Fz=50.0, edging_angle_deg=angle, n_elements=n, backend=backend)
        assert _check(ski, snow, res, 50.0) is not None
        h0[n] = res.deflection_at_binding
    assert abs(h0[400] - h0[800]) < abs(h0[100] - h0[800])
    assert abs(h0[200] - h0[800]) < 1e-7


def test_the_reproducer_agrees_with_multiple_shooting():
    """Multiple shooting said "not converged" on the reproducer: its a posteriori check
    integrated the force balance with the plain Gauss rule of the FE grid, whose error
    at the contact edges (0.33 N of 78 N) it took for lost accuracy. With the
    contact-aware rule it converges and agrees with FE."""
    ski, snow = SKIS["B"], sc.LinearSnow(k=1e9)
    ms = sc.equilibrium(ski, snow, Fz=50.0, edging_angle_deg=0.0, method="multiple-shooting")
    assert ms.converged, ms.message
    fe = sc.equilibrium(ski, snow, Fz=50.0, edging_angle_deg=0.0, n_elements=800)
    assert abs(ms.deflection_at_binding - fe.deflection_at_binding) < 1e-8
    assert abs(ms.contact_ratio - fe.contact_ratio) < 2e-3
    assert abs(ms.force_residual) <= 1e-3 * (50.0 + ski.mass * GRAVITY)


def test_kink_free_cases_keep_the_plain_rule():
    """Where the plain Gauss rule is accurate enough (the budget), nothing is split and the
    result is today's: the typical benchmark case."""
    from skicarve.analyses.equilibrium import solve_equilibrium

    s = solve_equilibrium(SKIS["example"], sc.LinearSnow(1e7), Fz=1200.0, edging_angle_deg=50.0)
    assert s.converged and not s.split
    res = s.full()
    assert abs(res.force_residual) < 1e-4 * 1200.0
    assert np.isfinite(res.contact_area)


def test_an_unbalanced_result_is_refused_with_the_reason(monkeypatch, backend):
    """With the contact-aware rule turned off (an infinite budget: the plain Gauss rule
    everywhere, as before issue 12) the reproducer is no longer reported converged."""
    from skicarve.analyses import fields
    from skicarve.solvers import fem

    monkeypatch.setattr(fem, "QUADRATURE_BUDGET", np.inf)
    monkeypatch.setattr(fields, "QUADRATURE_BUDGET", np.inf)
    res = sc.equilibrium(SKIS["B"], sc.LinearSnow(k=1e9), Fz=50.0, edging_angle_deg=0.0, backend=backend)
    assert not res.converged
    assert "global force balance" in res.message and "more elements" in res.message
