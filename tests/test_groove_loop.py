"""The groove law's damped Newton as one compiled call (issue 15 (a)):
:func:`skicarve.solvers._kernels.groove_loop.groove_newton` against the Python loop
(:func:`skicarve.solvers.newton.damped_newton` on the same :class:`GrooveNewton`).

The compiled loop calls the same kernels in the same order with the same arguments, so it
must make the same iterates: the same iteration count, damping factors, step norms and
evaluation / factorisation counts, and the same solution to round-off. Checked on a set of
equilibria (skis A, B; 600-1800 N; 0-70 degrees; k 1e8, 3e8; k_u 10 k and 100 k; 200 and
400 elements) from the predicted start the solver uses, on damped iterations from the
default start, with Mx given, on every way out (max_iter, bad start), and on the
fall-back to the Python loop when the LU without pivoting refuses a Jacobian.
"""

import itertools
import math

import numpy as np
import pytest

import skicarve as sc
from skicarve.analyses import groove_compiled
from skicarve.analyses import groove_newton as gn
from skicarve.analyses.drivers import initial_guess
from skicarve.analyses.equilibrium import ski_arrays, solve_equilibrium
from skicarve.analyses.groove import loaded_side
from skicarve.analyses.groove_start import lift_onto_groove
from skicarve.model.groove import GrooveSnow
from skicarve.model.snow import LinearSnow
from skicarve.solvers.backend import kernels
from skicarve.solvers.discretisation import discretise
from skicarve.solvers.fem_newton import solve_newton
from skicarve.solvers.newton import damped_newton

pytestmark = pytest.mark.skipif(kernels("numba") is None, reason="needs the compiled kernels (numba)")

_DISC: dict = {}


def _disc(ski: str, n_el: int):
    key = (ski, n_el)
    if key not in _DISC:
        _DISC[key] = discretise(ski_arrays(sc.builtin_ski(ski)), n_el)
    return _DISC[key]


def _problem(ski="A", n_el=200, k=1e8, ratio=10.0, Fz=1200.0, deg=45.0, Mx=None):
    """A GrooveNewton on the compiled backend and a cold start as the solver's (the
    linear predictor's damped iteration, lifted onto the groove:
    :mod:`skicarve.analyses.groove_start`; the solver now takes that step undamped,
    :func:`~skicarve.solvers.fem_newton.predictor_step`, the same point wherever the
    damped iteration accepts its full step)."""
    disc = _disc(ski, n_el)
    phi0 = math.radians(deg) if Mx is None else None
    snow = GrooveSnow(k, ratio * k)
    sigma = loaded_side(phi0, Mx)
    nt = gn.GrooveNewton(disc, snow, Fz=Fz, My=0.0, Mx=Mx, phi0=phi0, sigma=sigma, backend="numba")
    lin = LinearSnow(k)
    u0, M0 = initial_guess(disc, lin, Fz=Fz, Mx=Mx, phi0=phi0, backend="numba")
    prob = disc.problem(lin, Fz=Fz, My=0.0, Mx=Mx, phi0=phi0, backend="numba")
    pred = solve_newton(prob, u0, M0, tol=1e-7, max_iter=1, contact_aware=False)
    x = np.append(pred.u, pred.Mx) if nt.free else np.array(pred.u, float)
    return nt, lift_onto_groove(nt, x), (u0, M0)


def _counts(nt):
    return (nt.evaluations, nt.factorisations, nt.steps, nt.residuals)


def _both(nt, x0, tol=1e-7, max_iter=60):
    """``(compiled, python)``: GrooveNewton.solve (the compiled loop) and damped_newton on
    the same system, with the counts each made."""
    assert nt._loop_ok()
    c0 = _counts(nt)
    fast = nt.solve(*nt._split(x0), tol=tol, max_iter=max_iter)
    c1 = _counts(nt)
    ref = damped_newton(nt, np.array(x0), tol=tol, max_iter=max_iter)
    c2 = _counts(nt)
    counts = (
        tuple(b - a for a, b in zip(c0, c1, strict=True)),
        tuple(b - a for a, b in zip(c1, c2, strict=True)),
    )
    return fast, ref, counts


def _assert_same(fast, ref, counts, nt):
    u, Mx = nt._split(ref.x)
    assert fast.converged == ref.converged and fast.message == ref.message
    assert fast.iterations == ref.iterations
    assert fast.damping == ref.damping
    assert np.allclose(fast.step_norms, ref.norms, rtol=1e-12, atol=0), (fast.step_norms, ref.norms)
    assert counts[0] == counts[1]
    assert np.max(np.abs(fast.u[0::4] - u[0::4])) <= 1e-12  # h [m]
    assert np.max(np.abs(fast.u[2::4] - u[2::4])) <= 1e-12  # φ [rad]
    assert abs(fast.Mx - Mx) <= 1e-12 * max(1.0, abs(Mx))


_SET = [
    (ski, n_el, k, ratio, Fz, deg)
    for ski, n_el, k, ratio in itertools.product(("A", "B"), (200, 400), (1e8, 3e8), (10.0, 100.0))
    for Fz, deg in ((600.0, 15.0), (1200.0, 45.0), (1800.0, 70.0), (1200.0, 0.0))
    if (n_el == 200 or k == 1e8) and (ratio == 10.0 or deg == 45.0)
]


@pytest.mark.parametrize("ski, n_el, k, ratio, Fz, deg", _SET)
def test_compiled_loop_makes_the_python_loops_iterates(ski, n_el, k, ratio, Fz, deg):
    nt, x0, _ = _problem(ski, n_el, k, ratio, Fz, deg)
    fast, ref, counts = _both(nt, x0)
    assert ref.converged
    _assert_same(fast, ref, counts, nt)
    # the counts are the Python loop's calls: one factorisation and one step per
    # iteration, plus a step and an evaluation per trial point (and the chord test's)
    assert counts[0][1] == ref.iterations and counts[0][0] >= ref.iterations
    assert counts[0][3] <= 1


def test_the_set_has_the_cases_the_issue_names():
    assert len(_SET) >= 24
    for i, values in enumerate(((("A", "B")), (200, 400), (1e8, 3e8), (10.0, 100.0))):
        assert {c[i] for c in _SET} == set(values)
    assert {c[5] for c in _SET} == {0.0, 15.0, 45.0, 70.0}


@pytest.mark.parametrize("deg, Fz", [(45.0, 1200.0), (15.0, 600.0), (0.0, 1200.0)])
def test_damped_iterations_from_the_default_start_are_the_same(deg, Fz):
    """From the default start (not lifted) the second step is damped, trial points are
    rejected and λ is cut (the monotonicity test's other branches)."""
    nt, _, (u0, M0) = _problem(Fz=Fz, deg=deg)
    x0 = np.append(u0, M0)
    fast, ref, counts = _both(nt, x0)
    assert ref.converged and min(ref.damping) < 1.0
    assert counts[0][0] > counts[0][1] + 1  # rejected trials
    _assert_same(fast, ref, counts, nt)


def test_edging_moment_given_is_the_same():
    nt, x0, _ = _problem(Fz=1200.0, deg=45.0, Mx=40.0)
    assert not nt.free
    fast, ref, counts = _both(nt, x0)
    assert ref.converged
    _assert_same(fast, ref, counts, nt)
    assert fast.Mx == 40.0


@pytest.mark.parametrize("max_iter", [1, 2, 3])
def test_no_convergence_in_max_iter_says_the_same(max_iter):
    nt, _, (u0, M0) = _problem()
    fast, ref, counts = _both(nt, np.append(u0, M0), max_iter=max_iter)
    assert not ref.converged and ref.message.startswith(f"no convergence in {max_iter} Newton")
    _assert_same(fast, ref, counts, nt)


def test_a_start_that_cannot_be_evaluated_says_the_same():
    nt, x0, _ = _problem()
    x0 = x0.copy()
    x0[10] = math.nan
    fast, ref, counts = _both(nt, x0)
    assert not fast.converged and fast.message == nt.bad_start == ref.message
    assert fast.iterations == 0 and counts == ((1, 0, 0, 0), (1, 0, 0, 0))


def test_a_refused_lu_falls_back_to_the_python_loop(monkeypatch):
    """woodbury_factor's code 1 (the LU without pivoting refused: growth beyond
    MAX_GROWTH) ends the compiled call; the Python loop then solves the problem from the
    start with LAPACK's pivoted LU. A tiny growth limit refuses every Jacobian."""
    nt, x0, _ = _problem()
    good = nt.solve(*nt._split(x0), tol=1e-7)
    monkeypatch.setattr(gn, "MAX_GROWTH", 1e-30)  # (the Python loop's _Woodbury)
    monkeypatch.setattr(groove_compiled, "MAX_GROWTH", 1e-30)  # (the compiled loop's)
    codes = []
    compiled = nt.gk.groove_newton

    def spy(*args):
        out = compiled(*args)
        codes.append(out[0])
        return out

    monkeypatch.setattr(nt.gk, "groove_newton", spy)
    c0 = _counts(nt)[:3]
    res = nt.solve(*nt._split(x0), tol=1e-7)
    c1 = _counts(nt)[:3]
    assert codes == [nt.gk.NEWTON_FALLBACK]
    assert res.converged
    ref = damped_newton(nt, np.array(x0), tol=1e-7, max_iter=60)  # (LAPACK too)
    c2 = _counts(nt)[:3]
    assert res.iterations == ref.iterations and res.damping == ref.damping
    assert np.array_equal(res.u, nt._split(ref.x)[0])
    # the compiled call's evaluation and refused factorisation, then the Python loop's
    assert (c1[0] - c0[0] - 1, c1[1] - c0[1] - 1, c1[2] - c0[2]) == tuple(
        b - a for a, b in zip(c1, c2, strict=True)
    )
    # LAPACK's pivoted LU against the LU without pivoting: the same solution
    assert np.max(np.abs(res.u[0::4] - good.u[0::4])) < 1e-11
    assert res.iterations == good.iterations


def test_the_limit_law_and_wrapped_methods_take_the_python_loop(monkeypatch):
    """GrooveLimitNewton replaces the residual (assemble): the compiled loop would solve
    the finite law, so it must not be used; nor where a method is wrapped (a test's
    counter): the Python loop calls it."""
    disc = _disc("A", 200)
    kw = dict(Fz=1200.0, My=0.0, Mx=None, phi0=math.radians(45.0), sigma=1.0, backend="numba")
    lim = gn.GrooveLimitNewton(disc, GrooveSnow(1e8, math.inf), GrooveSnow(1e8, 1e14), **kw)
    assert not lim._loop_ok() and lim._stiff._loop_ok()
    nt = gn.GrooveNewton(disc, GrooveSnow(1e8), **kw)
    assert nt._loop_ok()
    monkeypatch.setattr(gn.GrooveNewton, "evaluate", lambda self, x, trial: None)
    assert not nt._loop_ok()
    assert not gn.GrooveNewton(disc, GrooveSnow(1e8), **{**kw, "backend": "numpy"})._loop_ok()


def test_instance_overrides_and_no_simplified_test_take_the_python_loop():
    """A method replaced on one instance (not on the class) and a problem without the
    simplified-correction test (which the compiled loop always applies) are solved by
    the Python loop: the instance's own method is the one called."""
    disc = _disc("A", 200)
    kw = dict(Fz=1200.0, My=0.0, Mx=None, phi0=math.radians(45.0), sigma=1.0, backend="numba")
    nt = gn.GrooveNewton(disc, GrooveSnow(1e8), **kw)
    assert nt._loop_ok()
    calls = []
    own = nt.norm

    def norm(v):
        calls.append(1)
        return own(v)

    nt.norm = norm  # type: ignore[method-assign]
    assert not nt._loop_ok()
    u0, M0 = initial_guess(disc, sc.LinearSnow(1e8), Fz=1200.0, Mx=None, phi0=kw["phi0"])
    assert nt.solve(u0, M0, tol=1e-7, max_iter=60).converged and calls
    other = gn.GrooveNewton(disc, GrooveSnow(1e8), **kw)
    other.simplified_test = False
    assert not other._loop_ok()


def test_benchmark_equilibrium_counts_on_the_compiled_path():
    """bench_groove.py's equilibrium (ski A, k = 1e8, k_u = 10 k, 1200 N, 45°, 200 el.)
    through the public entry point: the compiled loop's 6 evaluations (the last, the
    chord test's, of the residual alone) and 4 factorisations (7 and 5 with the lift at a
    uniform 0.35 of the window; the Python loop's counts, test_groove_start)."""
    seen = []
    solve = gn.GrooveNewton.solve

    def spy(self, *a, **kw):
        before = (self.evaluations, self.factorisations, self.residuals)
        out = solve(self, *a, **kw)
        now = (self.evaluations, self.factorisations, self.residuals)
        seen.append((*(b - a for a, b in zip(before, now, strict=True)), self._loop_ok()))
        return out

    gn.GrooveNewton.solve = spy
    try:
        r = solve_equilibrium(
            sc.builtin_ski("A"), GrooveSnow(1e8), Fz=1200.0, edging_angle_deg=45.0, backend="numba"
        )
    finally:
        gn.GrooveNewton.solve = solve
    assert r.converged
    assert seen == [(6, 4, 1, True)]


def test_problems_that_share_the_work_space_do_not_disturb_each_other():
    """The work space is shared by the problems of one shape (shared_work): a schuss
    (whose floor reaches every track: wc = w_max) solved between two carves on the same
    mesh leaves the carve's solution bit for bit as a carve on fresh arrays finds it."""
    nt, x0, _ = _problem()
    first = nt.solve(*nt._split(x0), tol=1e-7)
    sch, y0, _ = _problem(deg=0.0)
    assert sch._work_space() is nt._work_space() and sch.wc > 0.0 and nt.wc == 0.0
    assert sch.solve(*sch._split(y0), tol=1e-7).converged
    m_schuss = nt._work_space().m_floor
    again = nt.solve(*nt._split(x0), tol=1e-7)
    assert nt._work_space().m_floor < m_schuss  # (the carve's floor on fewer tracks)
    fresh = groove_compiled.WorkSpace(nt.w.size, nt.s.size, nt.pts.gauss.size)
    nt._work_space = lambda: fresh  # (this problem's solves on fresh arrays)
    third = nt.solve(*nt._split(x0), tol=1e-7)
    for res in (again, third):
        assert np.array_equal(res.u, first.u) and res.Mx == first.Mx
        assert res.step_norms == first.step_norms


def _scaled(nt, a, b):
    """The scaled max norm (the Newton steps' norm) of ``a - b`` (u, Mx)."""
    return nt.norm(np.append(a.u - b.u, a.Mx - b.Mx) if nt.free else a.u - b.u)


@pytest.mark.parametrize(
    "ski, n_el, k, ratio, Fz, deg",
    [("A", 200, 1e8, 10.0, 1200.0, 45.0), ("A", 400, 1e8, 10.0, 600.0, 70.0),
     ("A", 200, 3e8, 100.0, 1200.0, 45.0), ("B", 200, 3e8, 10.0, 1800.0, 70.0),
     ("A", 200, 1e8, 10.0, 1200.0, 0.0)],
)  # fmt: skip
def test_the_chord_test_ends_at_the_solution_with_one_factorisation_fewer(ski, n_el, k, ratio, Fz, deg):
    """Where the chord test ends a solve (its residual-only evaluation), the solution is the
    one Newton's method finds without it, within the tolerance of the scaled step norm of
    a solve at a 1000 times tighter tolerance (the reference, chord test off), with one
    factorisation fewer; the iterates before it are the same (step norms, damping)."""
    tol = 1e-7
    nt, x0, _ = _problem(ski, n_el, k, ratio, Fz, deg)
    c0 = _counts(nt)
    res = nt.solve(*nt._split(x0), tol=tol)
    c1 = _counts(nt)
    nt.chord_test = False
    plain = nt.solve(*nt._split(x0), tol=tol)
    c2 = _counts(nt)
    tight = nt.solve(*nt._split(x0), tol=1e-3 * tol)
    assert res.converged and plain.converged and tight.converged
    d_res = [b - a for a, b in zip(c0, c1, strict=True)]
    d_plain = [b - a for a, b in zip(c1, c2, strict=True)]
    assert d_res[3] == 1 and d_plain[3] == 0  # the chord test's evaluation of the residual alone
    assert d_res[1] == d_plain[1] - 1 == res.iterations  # one factorisation fewer
    assert d_res[0] == d_plain[0]  # the same number of evaluations (one without the Jacobian)
    m = len(res.damping) - 1
    assert res.damping[:m] == plain.damping[:m] and res.step_norms[:m] == plain.step_norms[:m]
    # the chord step's norm is the last simplified correction before it, below the tolerance
    assert res.step_norms[-1] <= tol and res.step_norms[-1] <= 0.75 * res.step_norms[-2]
    assert _scaled(nt, res, tight) <= tol
    assert _scaled(nt, plain, tight) <= tol


def test_a_chord_test_that_fails_leaves_the_iterates_as_they_were():
    """Ski A, 200 el., 1e8, 10 k, schuss 600 N: the chord test is tried and its correction
    is not below the tolerance; the solve goes on from the same iterate as without the test
    (the same iterates, solution bit for bit) at the cost of one residual evaluation and one
    step."""
    nt, x0, _ = _problem("A", 200, 1e8, 10.0, 600.0, 0.0)
    c0 = _counts(nt)
    res = nt.solve(*nt._split(x0), tol=1e-7)
    c1 = _counts(nt)
    nt.chord_test = False
    plain = nt.solve(*nt._split(x0), tol=1e-7)
    c2 = _counts(nt)
    d_res = [b - a for a, b in zip(c0, c1, strict=True)]
    d_plain = [b - a for a, b in zip(c1, c2, strict=True)]
    assert d_res == [d_plain[0] + 1, d_plain[1], d_plain[2] + 1, 1]
    assert res.converged and np.array_equal(res.u, plain.u) and res.Mx == plain.Mx
    assert res.step_norms == plain.step_norms and res.damping == plain.damping
