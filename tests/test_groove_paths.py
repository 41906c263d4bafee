"""The fall-back logic of the groove law's solve (issue 15): the path in k_u, its halving,
the start at k_u = k from the linear solution, the limit's stages and their messages.

The inner Newton solves are replaced by a fake that fails at chosen unloading ratios, so
that these tests check the logic and not a measured stall (which a LAPACK, numba or SIMD
change can move). The physics of the same paths is checked in test_groove.py and
test_groove_limit.py on the real solver.
"""

import math

import numpy as np
import pytest

import skicarve as sc
import skicarve.analyses.groove as G
from skicarve.analyses.equilibrium import ski_arrays
from skicarve.cli._common import clip_to_advice
from skicarve.model.groove import GrooveSnow
from skicarve.solvers.discretisation import discretise
from skicarve.solvers.fem import NewtonResult

INF = math.inf


@pytest.fixture(scope="module")
def disc():
    return discretise(ski_arrays(sc.builtin_ski("A")), 20, 0.15)


class Fake:
    """Replaces GrooveNewton.solve (and so GrooveLimitNewton.solve): records the ratio
    k_u/k of every solve and where it started, and fails where ``fails(ratio, start)``;
    the cold start (:func:`skicarve.analyses.groove._solve_cold`) is switched off."""

    def __init__(self, monkeypatch, fails, mark=lambda r: r):
        self.calls: list[tuple[float, float]] = []
        fake = self

        def solve(nt, u0, Mx0, *, tol, max_iter=60, lambda_min=1e-4):
            r = nt.snow.unloading_ratio
            start = float(np.asarray(u0)[0])
            fake.calls.append((r, start))
            ok = not fails(r, start)
            u = np.array(u0, float)
            u[0] = mark(r) if ok else start  # a converged solve leaves a marker of its ratio
            msg = "converged" if ok else f"stalled at {r:g}"
            return NewtonResult(u, float(Mx0), ok, msg, 1, [], [])

        monkeypatch.setattr(G.GrooveNewton, "solve", solve)
        # the a-posteriori check of a solve's state (its next Newton step) passes on the fakes
        monkeypatch.setattr(G, "_next_step_norm", lambda nt, res: 0.0)
        # the cold start from the default start (up to 10 k; the helper "groove"'s, tested
        # in test_groove.py) is skipped: these tests start from the linear solution
        monkeypatch.setattr(G, "_solve_cold", lambda *args: (None, 0))

    @property
    def ratios(self):
        return [round(r, 6) if math.isfinite(r) else r for r, _ in self.calls]


def _solve(disc, ku_ratio, warm=False, phi0=0.5):
    snow = GrooveSnow(1e8, ku_ratio * 1e8)
    u0 = np.zeros(disc.sections.mesh.n_dofs)
    u0[0] = 1.0  # the linear law's solution: the solution at k_u = k

    def linear():
        return NewtonResult(u0.copy(), 0.0, True, "", 0, [], [])

    kw = dict(Fz=1200.0, My=0.0, Mx=None, phi0=phi0, tol=1e-7, max_iter=60, solve_linear=linear)
    return G.solve_groove(disc, snow, warm_u=u0 if warm else None, warm_Mx=0.0 if warm else None, **kw)[0]


def test_large_ku_walks_the_path_when_the_direct_solve_fails(disc, monkeypatch):
    f = Fake(monkeypatch, lambda r, start: start == 1.0 and r > 1e3)  # only from the start
    res = _solve(disc, 1e4)
    assert res.converged and res.message == "converged (continuation in k_u over 7 values)"
    path = [round(v, 6) for v in G.ku_path(1e4)]
    assert f.ratios == [1e4, *path]
    # each step starts from the last solution
    assert [s for _, s in f.calls[1:]] == [1.0, *[c[0] for c in f.calls[1:-1]]]
    assert res.u[0] == 1e4


def test_a_failed_step_is_halved_in_log_ku(disc, monkeypatch):
    tried: dict[float, int] = {}

    def fails(r, start):  # the first two tries of 10^3 k fail (the plain start and the
        # secant's retry), and the direct solve
        n = tried[round(r, 6)] = tried.get(round(r, 6), 0) + 1
        return start == 1.0 and r > 10 or (abs(r - 1e3) < 1e-6 and n <= 2)

    f = Fake(monkeypatch, fails)
    res = _solve(disc, 1e4)
    assert res.converged and "over 8 values" in res.message
    i = f.ratios.index(1e3)
    assert f.ratios[i + 1] == 1e3  # the retry from the secant in 1/k_u
    assert f.ratios[i + 2] == pytest.approx(math.sqrt(10**2.5 * 1e3))  # from halfway
    assert f.ratios[i + 3] == 1e3


def test_a_failed_step_is_retried_from_the_secant_in_one_over_ku(disc, monkeypatch):
    """A step that fails from the last solution is retried from the two last solutions
    extrapolated linearly in 1/k_u (exact for a state a + b/k_u: the marker here), and
    the path goes on from there without halving; the path's first steps (fewer than two
    solutions of its own) are not retried."""
    mark = lambda r: 2.0 + 3.0 / r  # noqa: E731

    def fails(r, start):  # from 100 k on, every step fails from the last solution and
        # converges from the secant's start (which is the marker of its own ratio)
        if start == 1.0:  # the linear start: the direct solve fails, 10 k converges
            return r > 10.0
        return r > 50.0 and start != pytest.approx(mark(r), rel=1e-12, abs=0.0)

    f = Fake(monkeypatch, fails, mark=mark)
    res = _solve(disc, 1e4)
    assert res.converged and "over 7 values" in res.message, res.message
    path = [round(v, 6) for v in G.ku_path(1e4)]
    # the direct solve; 10 and 10^1.5 k plainly; from 100 k each step twice, the second
    # time from the secant's start
    assert f.ratios == [1e4, *path[:2], *[r for r in path[2:] for _ in (0, 1)]]
    starts = [s for _, s in f.calls]
    for i, r in enumerate(f.ratios[4::2]):
        assert starts[4 + 2 * i] == pytest.approx(mark(r), rel=1e-12)
    assert res.u[0] == mark(1e4)


def test_the_path_gives_up_after_three_halvings(disc, monkeypatch):
    f = Fake(monkeypatch, lambda r, start: r > 101.0)
    res = _solve(disc, 1e4)
    assert not res.converged
    assert res.message.startswith("groove law (semismooth Newton): continuation in k_u, at k_u = ")
    tail = f.ratios[f.ratios.index(100.0) + 1 :]
    # each ratio tried twice (the last solution, then the secant's start)
    assert len(tail) == 8 and tail[1::2] == tail[::2]
    assert all(b < a for a, b in zip(tail[::2], tail[2::2], strict=False))
    assert tail[-1] / 100.0 < 10 ** (0.5 / 8) * (1 + 1e-9)


def test_from_the_linear_start_the_first_step_is_halved_toward_k(disc, monkeypatch):
    """The linear start is the solution at k_u = k (the Fz = 0 case: the direct solve
    at 10 k fails from it, √10 k does not)."""
    f = Fake(monkeypatch, lambda r, start: start == 1.0 and r > 5.0)
    res = _solve(disc, 10.0)
    assert res.converged
    assert f.ratios == [10.0, 10.0, round(math.sqrt(10.0), 6), 10.0]


def test_from_a_warm_start_the_first_step_is_not_halved(disc, monkeypatch):
    f = Fake(monkeypatch, lambda r, start: start == 1.0 and r > 5.0)
    res = _solve(disc, 10.0, warm=True)
    assert not res.converged and f.ratios == [10.0]
    f.calls.clear()
    res = _solve(disc, 1e3, warm=True)  # above 10 k the path from 10 k is walked
    assert not res.converged and f.ratios[:2] == [1e3, 10.0] and len(f.ratios) == 2


def test_limit_converged_directly(disc, monkeypatch):
    f = Fake(monkeypatch, lambda r, start: False)
    res = _solve(disc, INF)
    assert res.converged and f.ratios == [INF]


def test_limit_from_the_stiff_finite_solution(disc, monkeypatch):
    f = Fake(monkeypatch, lambda r, start: start == 1.0 and r == INF)
    res = _solve(disc, INF)
    assert res.converged and res.message == "converged (no spring-back, from k_u = 1e+06 k)"
    assert f.ratios == [INF, 1e6, INF]


def test_limit_message_when_the_finite_path_fails(disc, monkeypatch):
    """A failure of the path to 1e6 k below 1e4 k (before the watch records any
    solution) is reported as that, without the schuss story."""
    Fake(monkeypatch, lambda r, start: r == INF or r > 1e3)
    monkeypatch.setattr(G._FlatFloorWatch, "share", lambda self, ratio, u: 1e-3 * 10 / ratio)
    res = _solve(disc, INF)
    assert not res.converged
    assert "the limit law's Newton from the start failed (stalled at inf)" in res.message
    assert "and so did the finite law at k_u = 1e+06 k, its fall-back: continuation in k_u" in res.message
    assert "schuss" not in res.message and "set-valued" not in res.message


SETTLED = lambda r: 1.0 + 1e-7 / r  # noqa: E731  (a marker that moves by < 1e-6 m from 1e4 k on)


def test_limit_of_the_path_when_the_last_newton_fails(disc, monkeypatch):
    """The limit law's Newton fails from the 1e6 k solution too: the result is that
    solution, the limit of the finite law, when it has settled over the last half decade
    (the change of the marker dof: |1e-7/1e6 - 1e-7/10^5.5| m), with the finite law as the
    solved law; where it has not, it is not converged and says by how much it moves."""
    f = Fake(monkeypatch, lambda r, start: r == INF or (start == 1.0 and r == 1e6), mark=SETTLED)
    res = _solve(disc, INF)
    assert res.converged and f.ratios[-2:] == [1e6, INF] and f.ratios.count(round(10**5.5, 6)) == 1
    m = res.message
    assert m.startswith("converged (no spring-back (k_u = inf) as the limit k_u -> inf of the finite law")
    assert "the limit law's Newton from the solution at k_u = 1e+06 k failed (stalled at inf)" in m
    assert f"moves by {1e-7 / 10**5.5 - 1e-7 / 1e6:.2g} m from 3.16e+05 k" in m
    assert res.u[0] == SETTLED(1e6)
    Fake(monkeypatch, lambda r, start: r == INF or (start == 1.0 and r == 1e6))  # marker r: not settled
    res = _solve(disc, INF)
    assert not res.converged
    assert "still moves by 6.84e+05 m from 3.16e+05 k (more than 1e-06 m)" in res.message
    # the CLI's one stderr line (240 characters: the start and the advice) keeps the finding
    line = clip_to_advice(f"skicarve: solver did not converge: {res.message}", 240)
    assert "still moves by 6.84e+05 m from 3.16e+05 k" in line and line.endswith("(at most 1e+06 k)"), line
    assert res.message.endswith("use a finite unloading stiffness (at most 1e+06 k)")


def test_limit_state_is_checked_and_polished(disc, monkeypatch):
    """The state at the path's top is checked a posteriori (its next Newton step): where
    that fails it is solved once more from itself (one more solve at 1e6 k, from its own
    marker) and reported when that passes; where it fails again the result is not
    converged and says why."""
    f = Fake(monkeypatch, lambda r, start: r == INF or (start == 1.0 and r == 1e6), mark=SETTLED)
    checks: list[float] = []

    def check(nt, res):  # the first check fails, the one after the polish passes
        checks.append(nt.snow.unloading_ratio)
        return 1.0 if len(checks) == 1 else 0.0

    monkeypatch.setattr(G, "_next_step_norm", check)
    res = _solve(disc, INF)
    assert res.converged and checks == [pytest.approx(1e6)] * 2
    assert f.calls[-1] == (pytest.approx(1e6), SETTLED(1e6))  # the polish, from the top's state
    monkeypatch.setattr(G, "_next_step_norm", lambda nt, res: 1.0)
    res = _solve(disc, INF)
    assert not res.converged
    m = res.message
    assert "its solution at 1e+06 k is not an equilibrium to the tolerance" in m
    assert "(its next Newton step is 1, also after one more solve from it)" in m
    assert res.message.endswith("use a finite unloading stiffness (at most 1e+06 k)")


def test_limit_of_a_path_that_stalls_above_1e4_k(disc, monkeypatch):
    """The path stalls between 1e4 and 1e6 k: the solution at the largest k_u it reached
    is the limit if it has settled over the half decade below; the advice then names the
    largest k_u reached (the finite law does not converge beyond)."""
    Fake(monkeypatch, lambda r, start: r == INF or r > 2e4, mark=SETTLED)
    res = _solve(disc, INF)
    assert res.converged and "its solution at k_u = 1.78e+04 k" in res.message  # 10^4.25
    assert "the finite law's continuation in k_u, at k_u = " in res.message
    Fake(monkeypatch, lambda r, start: r == INF or r > 2e4)
    res = _solve(disc, INF)
    assert not res.converged and res.message.endswith("use a finite unloading stiffness (at most 1.78e+04 k)")


def test_limit_solved_directly_at_1e6_k_solves_half_a_decade_below(disc, monkeypatch):
    """The finite law converges at 1e6 k from the start (no path): the check of the
    limit solves 10^5.5 k from it."""
    f = Fake(monkeypatch, lambda r, start: r == INF, mark=SETTLED)
    res = _solve(disc, INF, warm=True)
    assert res.converged and f.ratios == [INF, 1e6, INF, round(10**5.5, 6)]


def test_limit_where_the_window_force_does_not_vanish(disc, monkeypatch):
    """When the force in the unloading window falls by less than FLAT_FLOOR_RATIO over
    the last decade of the path (a flat floor), the limit law's Newton is not tried from
    1e6 k, and the result is the finite law's limit with the reason; where the force falls
    like 1/k_u the limit's Newton is tried."""
    f = Fake(monkeypatch, lambda r, start: r == INF or (start == 1.0 and r == 1e6), mark=SETTLED)
    monkeypatch.setattr(G._FlatFloorWatch, "share", lambda self, ratio, u: 0.02 * (1e4 / ratio) ** 0.2)
    res = _solve(disc, INF, phi0=0.0)
    assert res.converged and f.ratios[:2] == [INF, 1e6]  # the limit, the direct 1e6 k
    assert max(f.ratios[2:]) == pytest.approx(1e6) and f.ratios[-1] != INF  # no limit Newton
    m = res.message
    assert "set-valued" in m and "schuss" in m
    assert "the unloading window carries 1.26% and 0.80% of the load at 1e5 k and 1e6 k" in m
    f.calls.clear()
    monkeypatch.setattr(G._FlatFloorWatch, "share", lambda self, ratio, u: 0.02 * 1e4 / ratio)
    res = _solve(disc, INF, phi0=0.0)
    assert "set-valued" not in res.message and f.ratios[-2:] == [1e6, INF]
