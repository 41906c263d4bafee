"""The cold start of the groove law (issue 15 (a)): the linear predictor and the lift onto
the groove (:mod:`skicarve.analyses.groove_start`).

The lift only moves the start of the Newton method, so a cold solve must find the solution
that the old start (the linear law's equilibrium) finds, on every case of the set; the
lift's rule is checked against a direct loop over the nodes; the benchmark equilibrium's
evaluations and factorisations (load-free counts) are those the issue asks for.
"""

import itertools

import numpy as np
import pytest

import skicarve as sc
from skicarve.analyses import groove_newton as gn
from skicarve.analyses.equilibrium import ski_arrays, solve_equilibrium
from skicarve.analyses.groove import solve_groove
from skicarve.analyses.groove_start import LIFT_DEPTH, TAIL_DEPTH, lift_onto_groove
from skicarve.model.groove import GrooveSnow, section_penetrations
from skicarve.solvers.discretisation import discretise
from skicarve.solvers.fem import NewtonResult


def _edge_penetration(disc, u, sigma):
    """The loaded edge's penetration at the nodes by the model's own function."""
    nodes = disc.mesh.nodes
    w = disc.arrays.interp("half_width", nodes)
    a = u[0::4] + disc.arrays.interp("camber", nodes)
    return section_penetrations(a, np.tan(u[2::4]), w, sigma, np.array([0.0]))[:, 0]


@pytest.mark.parametrize("sigma", [1.0, -1.0])
def test_lift_puts_the_nodes_deep_below_their_floor_to_the_stated_depth(sigma):
    disc = discretise(ski_arrays(sc.builtin_ski("A")), 40, 0.15)
    snow = GrooveSnow(1e8)  # k_u = 10 k: the window is g/10 deep
    nt = gn.GrooveNewton(disc, snow, Fz=1000.0, My=0.0, Mx=None, phi0=sigma * 0.6, sigma=sigma)
    nodes = disc.mesh.nodes
    rng = np.random.default_rng(3)
    e = 4e-3 * (1.0 + 0.3 * np.sin(5.0 * nodes)) + 2e-4 * rng.standard_normal(nodes.size)
    w = disc.arrays.interp("half_width", nodes)
    u = np.zeros((nodes.size, 4))
    u[:, 2] = sigma * 0.6
    u[:, 1] = rng.standard_normal(nodes.size)  # h' is not touched
    u[:, 0] = sigma * np.tan(u[:, 2]) * w - disc.arrays.interp("camber", nodes) - e
    u = u.ravel()
    assert np.allclose(_edge_penetration(disc, u, sigma), e, rtol=0, atol=1e-15)
    e = _edge_penetration(disc, u, sigma)  # (as the state has it, to the last bit)
    x = np.append(u, 12.0)
    out = lift_onto_groove(nt, x)
    e_out = _edge_penetration(disc, out[:-1], sigma)
    on = [i for i in range(nodes.size) if nodes[i] >= disc.arrays.x_tail_contact]
    deep = max(on, key=lambda i: e[i])  # the deepest node of the edge in the snow
    assert on[0] < deep < on[-1]  # (so that both rules are checked)
    lifted = {"afterbody": 0, "forebody": 0}
    for i in range(nodes.size):
        g = max(e[i + 1 :], default=-np.inf)
        if i < deep:  # TAIL_DEPTH at the tail's contact point, 0 at the deepest point
            d = TAIL_DEPTH * (nodes[deep] - nodes[i]) / (nodes[deep] - nodes[on[0]])
        else:
            d = LIFT_DEPTH
        target = (1.0 - d * 0.1) * g
        if g > 0 and e[i] < target and nodes[i] >= disc.arrays.x_tail_contact:
            assert e_out[i] == pytest.approx(target, abs=1e-15)
            lifted["afterbody" if i < deep else "forebody"] += 1
        else:
            assert e_out[i] == e[i]
    assert min(lifted.values()) >= 2 and sum(lifted.values()) > 5, lifted  # (both rules lift here)
    assert out[-1] == 12.0
    d = (out[:-1] - u).reshape(-1, 4)
    assert not np.any(d[:, 1:])  # only h moves


def _cases():
    carved = itertools.product("AB", (600.0, 1800.0), (15.0, 45.0, 70.0), (1e8, 3e8))
    schuss = itertools.product("AB", (600.0, 1800.0), (0.0,), (1e8,))
    return list(carved) + list(schuss)


@pytest.mark.parametrize("ski, Fz, deg, k", _cases())
def test_cold_solve_finds_the_linear_starts_solution(ski, Fz, deg, k):
    """28 equilibria (skis A, B; 600 and 1800 N; 15/45/70° on k = 1e8 and 3e8, schuss on
    1e8; k_u = 10 k): the cold solve converges without the linear law's equilibrium and
    agrees with the solve from it (a different start, the same equations)."""
    lin = solve_equilibrium(sc.builtin_ski(ski), sc.LinearSnow(k), Fz=Fz, edging_angle_deg=deg)
    calls = []

    def linear():
        calls.append(1)
        return NewtonResult(lin.u, lin.Mx, True, "", lin.iterations, [], [])

    snow = GrooveSnow(k)
    kw = dict(Fz=Fz, My=0.0, Mx=None, phi0=np.radians(deg), tol=1e-7, max_iter=60, solve_linear=linear)
    cold, _ = solve_groove(lin.disc, snow, warm_u=None, warm_Mx=None, **kw)
    ref, _ = solve_groove(lin.disc, snow, warm_u=lin.u, warm_Mx=lin.Mx, **kw)
    assert cold.converged and ref.converged and not calls
    assert np.max(np.abs(cold.u[0::4] - ref.u[0::4])) < 1e-9  # h [m]
    assert np.max(np.abs(cold.u[2::4] - ref.u[2::4])) < 1e-8  # φ [rad]
    assert abs(cold.Mx - ref.Mx) <= 1e-6 * max(abs(ref.Mx), 1.0)


def test_benchmark_equilibrium_needs_at_most_six_evaluations(monkeypatch):
    """bench_groove.py's equilibrium (ski A, k = 1e8, k_u = 10 k, 1200 N, 45°, 200
    elements): at most 6 evaluations and 4 factorisations of the groove law (13 and 10
    from the default start without the predictor, 7 and 5 with the lift at a uniform 0.35
    of the window, 6 factorisations without the chord test of damped_newton; the issue's
    goal)."""
    count = {"evaluate": 0, "factorise": 0}
    for name in count:
        fn = getattr(gn.GrooveNewton, name)

        def wrapped(self, *args, _fn=fn, _name=name):
            count[_name] += 1
            return _fn(self, *args)

        monkeypatch.setattr(gn.GrooveNewton, name, wrapped)
    r = solve_equilibrium(sc.builtin_ski("A"), GrooveSnow(1e8), Fz=1200.0, edging_angle_deg=45.0)
    assert r.converged
    # the solve goes through GrooveNewton (not a fall-back that bypasses it) in few steps
    assert 1 <= count["evaluate"] <= 6 and 1 <= count["factorise"] <= 4, count


class _Quadratic:
    """F(x) = x² - 4 in one unknown, the second read as a φ for the 0.5 rad limit: a
    :class:`~skicarve.solvers.newton.NewtonSystem` whose Newton step is known in closed
    form, Δ = -(x² - 4) / (2 x)."""

    growth = 4.0
    simplified_test = True
    roundoff_step = 1e-12
    bad_start = "bad start"

    def __init__(self):
        self.evaluations = 0

    def evaluate(self, x, trial):
        self.evaluations += 1
        return x[0] ** 2 - 4.0, 2.0 * x[0]

    def factorise(self, ev):
        return (None, "singular") if ev[1] == 0.0 else (ev[1], None)

    def step(self, fac, ev, x):
        d = -ev[0] / fac
        return np.array([d]), abs(d), abs(d)

    def norm(self, v):
        return float(np.abs(v).max())


def test_newton_predictor_takes_the_closed_form_step_without_a_trial():
    from skicarve.solvers.newton import newton_predictor

    sys_ = _Quadratic()
    out = newton_predictor(sys_, np.array([1.9]))  # Δ = (4 - 3.61) / 3.8
    assert out.x[0] == pytest.approx(1.9 + 0.39 / 3.8, rel=1e-15)
    assert (out.converged, out.iterations, out.damping, sys_.evaluations) == (False, 1, [1.0], 1)
    # from x = 1 the step is 1.5: the φ limit of 0.5 rad cuts it to λ = 1/3
    out = newton_predictor(_Quadratic(), np.array([1.0]))
    assert out.damping == [pytest.approx(1.0 / 3.0)]
    assert out.x[0] == pytest.approx(1.5, rel=1e-15)
    out = newton_predictor(_Quadratic(), np.array([0.0]))  # F' = 0
    assert (out.converged, out.message, out.iterations) == (False, "singular", 0)


@pytest.mark.parametrize("backend", ["auto", "numpy"])
@pytest.mark.parametrize(("ski", "Fz", "deg"), [("A", 600.0, 15.0), ("A", 1200.0, 45.0), ("B", 1800.0, 70.0)])
def test_predictor_step_is_the_damped_iterations_full_step(ski, Fz, deg, backend):
    """Where the damped first iteration of solve_newton accepts its full step, the
    predictor's point is that iterate, bit for bit (on the compiled loop and the numpy
    code alike), without the trial point's evaluation."""
    from skicarve.analyses.drivers import initial_guess
    from skicarve.solvers.fem_newton import predictor_step, solve_newton

    disc = discretise(ski_arrays(sc.builtin_ski(ski)), 200)
    snow, phi0 = sc.LinearSnow(1e8), np.radians(deg)
    prob = disc.problem(snow, Fz=Fz, My=0.0, Mx=None, phi0=phi0, backend=backend)
    u0, M0 = initial_guess(disc, snow, Fz=Fz, Mx=None, phi0=phi0)
    damped = solve_newton(prob, u0, M0, max_iter=1, contact_aware=False)
    pred = predictor_step(prob, u0, M0)
    assert damped.damping == [1.0]
    assert np.array_equal(pred.u, damped.u) and pred.Mx == damped.Mx
    assert (pred.converged, pred.message) == (False, "predictor step")
    assert (pred.iterations, pred.damping) == (1, [1.0])
    assert pred.step_norms == damped.step_norms[:1]  # (the damped one adds the trial's correction)


def test_an_unusable_predictor_step_falls_back_to_the_damped_iteration(monkeypatch):
    """A predictor point with a non-finite dof (or |φ| at the guard) is not used: the cold
    solve then takes the damped iteration, and finds the same solution to the bit as a
    cold solve that always takes it."""
    from skicarve.analyses import groove_start as gs

    kw = dict(Fz=1200.0, edging_angle_deg=45.0, n_elements=100)
    ski = sc.builtin_ski("A")

    def damped(prob, u0, Mx0, *, tol):
        return gs.solve_newton(prob, u0, Mx0, tol=tol, max_iter=1, contact_aware=False)

    monkeypatch.setattr(gs, "predictor_step", damped)
    ref = sc.equilibrium(ski, GrooveSnow(1e8), **kw)

    def broken(prob, u0, Mx0, *, tol):
        res = damped(prob, u0, Mx0, tol=tol)
        res.u = res.u.copy()
        res.u[2] = np.nan
        return res

    monkeypatch.setattr(gs, "predictor_step", broken)
    out = sc.equilibrium(ski, GrooveSnow(1e8), **kw)
    assert ref.converged and out.converged
    assert np.array_equal(out.h, ref.h) and np.array_equal(out.phi, ref.phi)
    assert (out.Mx, out.turn_radius, out.iterations) == (ref.Mx, ref.turn_radius, ref.iterations)
    u = np.zeros(8)
    assert gs._usable(u)
    u[6] = 1.56  # |φ| beyond the guard, 1.55 rad
    assert not gs._usable(u)
