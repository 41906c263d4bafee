"""The groove law's carved turn by the coupled Newton solve (analyses/turn_groove.py).

Independent checks: the bordered Newton direction against a finite difference of the
extended residual (only residual evaluations), the radius against the ordinary radius
search (the paper's fixed point and the safeguarded secant, trial by trial), an
equilibrium at the radius found solved cold from the default start, and the fallback.
"""

import math

import numpy as np
import pytest

import skicarve as sc
from skicarve.analyses import turn_groove, turn_search
from skicarve.analyses.equilibrium import solve_equilibrium
from skicarve.analyses.turn_groove import CoupledTurn, coupled_radius
from skicarve.model.groove import GrooveSnow

TURN = dict(mass=80.0, speed=12.0, slope_deg=20.0, traverse_deg=90.0)


@pytest.fixture(scope="module")
def ski_a():
    return sc.builtin_ski("A")


def _model(ski, snow, speed=12.0, slope_deg=20.0):
    alpha, beta = math.radians(slope_deg), math.radians(90.0)
    eq_kw = {"n_elements": 200, "backend": "auto"}
    return turn_search._TurnModel(ski, snow, 80.0, speed, alpha, beta, 0.0, eq_kw, None)


@pytest.fixture(scope="module")
def groove_turn(ski_a):
    return sc.carved_turn(ski_a, GrooveSnow(1e8), **TURN)


def test_bordered_step_is_the_newton_direction(ski_a):
    """J dx = -E at a point off the solution: the derivative of E along dx is -E(x)."""
    model = _model(ski_a, GrooveSnow(1e8))
    r0 = 6.5
    rm, eq = model(r0)
    assert rm is not None
    _, T, phi = model.loads(r0)
    system = CoupledTurn(model, eq.disc, model.snow, eq.backend, T, phi)
    x = np.concatenate([eq.u, [eq.Mx, math.log(1.05 * r0)]])  # the radius 5 % off

    def residual(z):
        e = system.evaluate(z, False)
        return np.append(e[0].F, e[1])

    E = residual(x)
    fac, why = system.factorise(system.evaluate(x, False))
    assert why is None
    dx, nrm, _ = system.step(fac, system.evaluate(x, False), x)
    assert nrm > 1.0  # a real step (the radius row is 0.049 off)
    # central differences (the residual's round-off, ~1e-10 of its terms, limits eps from
    # below; measured mismatch 1.5e-5 of max |E|, the radius row's 5e-7 of its value)
    eps = 1e-2
    dE = (residual(x + eps * dx) - residual(x - eps * dx)) / (2 * eps)
    assert np.max(np.abs(dE + E)) < 1e-4 * np.max(np.abs(E))
    assert abs(dE[-1] + E[-1]) < 1e-5 * abs(E[-1])


def test_coupled_radius_from_a_nearby_solution_converges_fast(ski_a, groove_turn):
    """From the turn's own solution with the radius 5 % off: quadratic convergence
    (measured 3 iterations) back to the same radius."""
    model = _model(ski_a, GrooveSnow(1e8))
    r = groove_turn.radius
    eq = solve_equilibrium(
        ski_a, GrooveSnow(1e8), Fz=groove_turn.total_force, edging_angle_deg=groove_turn.edging_angle_deg
    )
    assert eq.converged
    hit = coupled_radius(model, eq, 1.05 * r, 1e-7)
    assert hit is not None
    r_c, _, iterations = hit
    assert iterations <= 4
    assert abs(r_c - r) < 1e-6 * r


def test_radius_is_the_root_of_a_cold_equilibrium(ski_a, groove_turn):
    """The equilibrium under the turn's loads, solved alone from the default start,
    carves the turn's radius (to the search's rtol, 1e-6)."""
    t = groove_turn
    assert t.converged and t.iterations == 2  # the first trial and the last (the coupled solve between)
    # the skiing equation's radius needs 81.4° here: the cold first trial is edged 70°
    model = _model(sc.builtin_ski("A"), GrooveSnow(1e8))
    assert math.degrees(model.phi(t.history[0][0])) == pytest.approx(turn_groove.COLD_EDGING_DEG, abs=1e-9)
    eq = sc.equilibrium(ski_a, GrooveSnow(1e8), Fz=t.total_force, edging_angle_deg=t.edging_angle_deg)
    assert eq.converged
    assert abs(eq.turn_radius - t.radius) < 1e-6 * t.radius


def test_radius_agrees_with_the_papers_fixed_point(ski_a, groove_turn):
    fp = sc.carved_turn(ski_a, GrooveSnow(1e8), method="fixed-point", **TURN)
    assert fp.converged
    assert abs(fp.radius - groove_turn.radius) < 2e-6 * groove_turn.radius


@pytest.mark.parametrize(("speed", "slope_deg", "snow"), [(9.0, 10.0, "medium"), (12.0, 25.0, "hard")])
def test_radius_agrees_with_the_secant_search(speed, slope_deg, snow):
    """Against the ordinary search (the coupled solve switched off), ski B."""
    ski = sc.builtin_ski("B")
    law = GrooveSnow(sc.snow_preset(snow).k)
    kw = dict(mass=80.0, speed=speed, slope_deg=slope_deg, traverse_deg=90.0)
    new = sc.carved_turn(ski, law, **kw)
    mp = pytest.MonkeyPatch()
    mp.setattr(turn_search, "groove_search", lambda *a: None)
    try:
        old = sc.carved_turn(ski, law, **kw)
    finally:
        mp.undo()
    assert new.converged and old.converged
    assert abs(new.radius - old.radius) < 2e-6 * old.radius


def test_fallback_when_the_coupled_solve_fails(ski_a, groove_turn, monkeypatch):
    monkeypatch.setattr(turn_groove, "coupled_radius", lambda *a: None)
    t = sc.carved_turn(ski_a, GrooveSnow(1e8), **TURN)
    assert t.converged and t.iterations > 3
    assert abs(t.radius - groove_turn.radius) < 2e-6 * groove_turn.radius


def test_not_for_the_no_spring_back_limit(ski_a):
    model = _model(ski_a, GrooveSnow(1e8, math.inf))
    assert coupled_radius(model, None, 7.0, 1e-7) is None


def test_linear_law_does_not_take_the_coupled_path(ski_a, monkeypatch):
    def boom(*a):
        raise AssertionError("coupled path on the linear law")

    monkeypatch.setattr(turn_search, "groove_search", boom)
    monkeypatch.setattr(turn_groove, "coupled_radius", boom)
    assert sc.carved_turn(ski_a, sc.LinearSnow(1e8), **TURN).converged


def test_a_final_equilibrium_that_fails_says_why():
    """Ski A on hard snow at 81° of edging: the radius converges, the final groove
    equilibrium fails the global balance check (0.1 % of the load at 200 elements); the
    turn's message said "converged" (the search's) beside status 3."""
    snow = GrooveSnow(sc.snow_preset("hard").k)
    t = sc.carved_turn(
        sc.builtin_ski("A"), snow, mass=80, speed=12, slope_deg=20, traverse_deg=60, angulation_deg=10
    )
    assert t.status == 3 and not t.converged
    assert t.message.startswith("the radius converged, but not its final equilibrium: ")
    assert "global force balance" in t.message
