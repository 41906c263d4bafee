"""The solver layer's own pieces: the content-keyed discretisation cache and the one
damped Newton method that the FE and shooting solvers share."""

import math
import pickle

import numpy as np
import pytest

import skicarve as sc
from skicarve.analyses.equilibrium import ski_arrays, solve_equilibrium
from skicarve.solvers.discretisation import SkiArrays, discretise
from skicarve.solvers.newton import damped_newton


def test_a_pickled_copy_of_a_ski_hits_the_discretisation_cache(example_ski):
    """A worker process receives a pickled copy of the ski: equal arrays, another object.
    The cache is keyed on the content, so the copy finds the original's discretisation;
    a ski that differs in one number does not."""
    copy = pickle.loads(pickle.dumps(example_ski))
    assert copy is not example_ski
    a, b = ski_arrays(example_ski), ski_arrays(copy)
    assert a is not b and a == b and hash(a) == hash(b)
    assert discretise(a, 200, 0.15) is discretise(b, 200, 0.15)
    case = dict(Fz=1000.0, edging_angle_deg=30.0)
    assert solve_equilibrium(copy, **case).disc is solve_equilibrium(example_ski, **case).disc
    camber = example_ski.camber.copy()
    camber[len(camber) // 2] += 1e-6
    other = ski_arrays(example_ski.replace(camber=camber))
    assert other != a
    assert discretise(other, 200, 0.15) is not discretise(a, 200, 0.15)
    # the mesh and the boot length are part of the key
    assert discretise(a, 100, 0.15) is not discretise(a, 200, 0.15)
    assert discretise(a, 200, 0.12) is not discretise(a, 200, 0.15)


def test_ski_arrays_are_read_only_copies(example_ski):
    x = example_ski.x.copy()
    arr = SkiArrays(
        x=x,
        half_width=example_ski.half_width,
        camber=example_ski.camber,
        EI=example_ski.EI,
        GJ=example_ski.GJ,
        line_density=example_ski.line_density,
        x_waist=0.0,
        x_tail_contact=-0.6,
        x_shovel_contact=0.6,
        mass=1.5,
    )
    x[0] -= 1.0  # the caller's array is not the solver's
    assert arr.x[0] == example_ski.x[0]
    with pytest.raises(ValueError, match="read-only"):
        arr.EI[0] = 1.0
    assert discretise.__wrapped__ is not None
    with pytest.raises(TypeError, match="SkiArrays"):
        discretise(example_ski, 200, 0.15)


class _Quadratic:
    """F(x) = x² - c componentwise (J = diag 2x): Newton from x0 > 0 converges to √c,
    quadratically; points with x <= 0 count as outside the domain (None), as a shooting
    integration that blows up does."""

    growth = 2.0
    simplified_test = False
    roundoff_step = 0.0
    bad_start = "outside the domain"

    def __init__(self, c):
        self.c = np.asarray(c, float)
        self.evaluations = 0

    def evaluate(self, x, trial):
        self.evaluations += 1
        return None if np.any(x <= 0) else (x * x - self.c, 2.0 * x)

    def factorise(self, ev):
        return (ev[1], ev), None

    def step(self, fac, ev, x):
        J, _ = fac
        dx = -ev[0] / J
        return dx, self.norm(dx), 0.0

    def norm(self, v):
        return float(np.max(np.abs(v)))


def test_damped_newton_converges_quadratically_to_the_root():
    c = np.array([2.0, 9.0, 0.25])
    out = damped_newton(_Quadratic(c), np.array([1.0, 1.0, 1.0]), tol=1e-12, max_iter=30)
    assert out.converged and out.message == "converged"
    assert np.allclose(out.x, np.sqrt(c), rtol=0, atol=1e-14)
    n = np.array(out.norms)
    # quadratic convergence: each step norm about the square of the previous (scaled)
    tail = n[-4:-1]
    assert np.all(tail[1:] <= 2.0 * tail[:-1] ** 2 / np.min(np.sqrt(c)) + 1e-15)


def test_damped_newton_damps_steps_that_leave_the_domain():
    """From x0 = 0.1 toward √c = 3 the first full step (x = 45.05) is fine, but from
    x0 = 10 toward √c = 0.1 the full step lands at 5.0005 and on; a start at 1e-3 for
    c = 1 makes the full step 500 (fine) — so take F = x² - c from above, where the full
    step x - (x² - c)/(2x) stays positive, and a made-up domain x < 2 x0 that the full
    step leaves: the damping must shorten it."""

    class Capped(_Quadratic):
        def evaluate(self, x, trial):
            return None if np.any(x >= 12.0) else super().evaluate(x, trial)

    sys_ = Capped([100.0])  # root 10; from 0.5 the full step goes to 100.25 > 12
    out = damped_newton(sys_, np.array([0.5]), tol=1e-12, max_iter=60)
    assert out.converged and abs(out.x[0] - 10.0) < 1e-12
    assert out.damping[0] < 1.0  # the first step was damped back into the domain


def test_damped_newton_reports_a_bad_start_and_a_stall():
    out = damped_newton(_Quadratic([4.0]), np.array([-1.0]), tol=1e-12, max_iter=10)
    assert not out.converged and out.message == "outside the domain" and out.iterations == 0

    class Flat(_Quadratic):  # F = 1 + x² - ... has no root: x² + 1 = 0
        def evaluate(self, x, trial):
            return None if np.any(x <= 0) else (x * x + 1.0, 2.0 * x)

    out = damped_newton(Flat([0.0]), np.array([1.0]), tol=1e-12, max_iter=50)
    assert not out.converged and "stalled" in out.message


def test_fe_and_shooting_run_the_same_newton(monkeypatch):
    """fem.solve_newton and shooting.damped_newton are both solvers.newton.damped_newton
    (through their NewtonSystem): counting its calls while each solver runs. (With the
    compiled kernels FE runs the same loop compiled, kernel fe_newton.newton_plain: its
    iterates are the Python loop's, tests/test_speed.py; here the numpy code.)"""
    from skicarve.solvers import fem_newton, newton, shooting

    calls = {"n": 0}
    real = newton.damped_newton

    def counting(*a, **kw):
        calls["n"] += 1
        return real(*a, **kw)

    monkeypatch.setattr(fem_newton, "damped_newton", counting)
    monkeypatch.setattr(shooting, "_newton", counting)
    ski = sc.builtin_ski("A")
    for method in ("fem", "shooting", "multiple-shooting"):
        before = calls["n"]
        r = sc.equilibrium(
            ski, sc.LinearSnow(1e7), Fz=1000.0, edging_angle_deg=30.0, method=method, backend="numpy"
        )
        assert r.converged and calls["n"] > before, method
    assert math.isfinite(r.Mx)


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_a_stalled_contact_aware_stage_returns_the_plain_rule_solution(backend):
    # A catalogue ski (found by a design benchmark) whose plain-rule Newton converges at
    # 1200 N, 45°, 200 elements, and whose contact-aware stage from there stalls (1 split
    # element): it failed outright, load continuation included, before.
    if backend == "numba":
        pytest.importorskip("numba")
    ski = sc.Ski.from_catalogue(sidecut_radius=17.1, EI_max=810.0)
    snow = sc.LinearSnow(1e7)

    def solve(fz):
        return sc.equilibrium(ski, snow, Fz=fz, edging_angle_deg=45.0, n_elements=200, backend=backend)

    r = solve(1200.0)
    assert r.converged
    assert r.message.startswith("converged with the plain Gauss rule")
    # Independent: the contact-aware solutions 1 N either side, which converge by the
    # ordinary path; Mx is smooth in Fz, so their mean is within O(1 N²) of Mx(1200 N).
    lo, hi = solve(1199.0), solve(1201.0)
    assert lo.converged and hi.converged and lo.message == hi.message == "converged"
    assert abs(r.Mx - 0.5 * (lo.Mx + hi.Mx)) < 1e-4 * abs(r.Mx)
    # and the global balance the post-processing checks holds on its own rule
    assert abs(r.force_residual) < 1e-4 * 1200.0
