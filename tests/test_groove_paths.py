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

    def __init__(self, monkeypatch, fails):
        self.calls: list[tuple[float, float]] = []
        fake = self

        def solve(nt, u0, Mx0, *, tol, max_iter=60, lambda_min=1e-4):
            r = nt.snow.unloading_ratio
            start = float(np.asarray(u0)[0])
            fake.calls.append((r, start))
            ok = not fails(r, start)
            u = np.array(u0, float)
            u[0] = r if ok else start  # a converged solve leaves its ratio as a marker
            msg = "converged" if ok else f"stalled at {r:g}"
            return NewtonResult(u, float(Mx0), ok, msg, 1, [], [])

        monkeypatch.setattr(G.GrooveNewton, "solve", solve)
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
    tried = set()

    def fails(r, start):  # the first try of 10^3 k fails, and the direct solve
        first = r not in tried
        tried.add(r)
        return start == 1.0 and r > 10 or (abs(r - 1e3) < 1e-6 and first)

    f = Fake(monkeypatch, fails)
    res = _solve(disc, 1e4)
    assert res.converged and "over 8 values" in res.message
    i = f.ratios.index(1e3)
    assert f.ratios[i + 1] == pytest.approx(math.sqrt(10**2.5 * 1e3))  # from halfway
    assert f.ratios[i + 2] == 1e3


def test_the_path_gives_up_after_three_halvings(disc, monkeypatch):
    f = Fake(monkeypatch, lambda r, start: r > 101.0)
    res = _solve(disc, 1e4)
    assert not res.converged
    assert res.message.startswith("groove law (semismooth Newton): continuation in k_u, at k_u = ")
    tail = f.ratios[f.ratios.index(100.0) + 1 :]
    assert len(tail) == 4 and all(b < a for a, b in zip(tail, tail[1:], strict=False))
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
    """A failure of the path to 1e6 k is reported as that, without the schuss story."""
    Fake(monkeypatch, lambda r, start: r == INF or r > 1e4)
    monkeypatch.setattr(G._FlatFloorWatch, "share", lambda self, ratio, u: 1e-3 * 10 / ratio)
    res = _solve(disc, INF)
    assert not res.converged
    assert "the limit law's Newton from the start failed (stalled at inf)" in res.message
    assert "and so did the finite law at k_u = 1e+06 k, its fall-back: continuation in k_u" in res.message
    assert "schuss" not in res.message and "set-valued" not in res.message


def test_limit_message_when_the_last_newton_fails(disc, monkeypatch):
    Fake(monkeypatch, lambda r, start: r == INF)
    res = _solve(disc, INF)
    assert not res.converged
    assert "from the solution at k_u = 1e+06 k (which converged): stalled at inf" in res.message
    assert "schuss" not in res.message


def test_limit_stops_early_where_the_window_force_does_not_vanish(disc, monkeypatch):
    """The path toward the limit stops at 1e5 k when the force in the unloading window
    falls by less than FLAT_FLOOR_RATIO over the decade before (a flat floor), and says
    why and what to use instead; where it falls like 1/k_u the path goes on."""
    f = Fake(monkeypatch, lambda r, start: r == INF or (start == 1.0 and r == 1e6))
    monkeypatch.setattr(G._FlatFloorWatch, "share", lambda self, ratio, u: 0.02 * (1e4 / ratio) ** 0.2)
    res = _solve(disc, INF, phi0=0.0)
    assert not res.converged and f.ratios[:2] == [INF, 1e6]  # the limit, the direct 1e6 k
    assert max(f.ratios[2:]) == pytest.approx(1e5)  # the path stops there, and the limit's
    assert f.ratios[-1] != INF  # Newton from there is not tried
    m = res.message
    assert "no spring-back (k_u = inf) is not solved here" in m and "set-valued" in m
    assert "schuss" in m and "use a finite unloading stiffness (at most 1e+06 k)" in m
    assert "2.00% and 1.26% of the load" in m
    f.calls.clear()
    monkeypatch.setattr(G._FlatFloorWatch, "share", lambda self, ratio, u: 0.02 * 1e4 / ratio)
    res = _solve(disc, INF, phi0=0.0)
    assert "set-valued" not in res.message and f.ratios[-2:] == [1e6, INF]
