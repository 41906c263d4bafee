"""The set-up and post-processing around the groove law's Newton loop (issue 15 (a)): the
pool of GrooveNewton problems, the floor table built on first use, the cached tracks.

These make a solve cheaper, never different: a pooled problem must give the fresh
problem's iterates to the last bit, a lazily built floor the eager floor's numbers.
"""

import math

import numpy as np
import pytest

import skicarve as sc
import skicarve.analyses.groove as G
from skicarve.analyses.equilibrium import solve_equilibrium
from skicarve.analyses.groove_laws import PostGrooveSnow, floor_points, floor_table
from skicarve.model.groove import GrooveSnow, track_layout


def _solve(ski, snow, Fz, deg, n=200):
    return solve_equilibrium(sc.builtin_ski(ski), snow, Fz=Fz, edging_angle_deg=deg, n_elements=n)


# a sequence that reuses one problem with other loads (Fz, φ0 of the same sign), a
# problem of the other side, schuss (other tracks) and another law
SEQUENCE = [
    ("A", GrooveSnow(1e8), 1200.0, 45.0),
    ("A", GrooveSnow(1e8), 600.0, 15.0),
    ("A", GrooveSnow(1e8), 1800.0, -70.0),
    ("A", GrooveSnow(1e8), 1200.0, 0.0),
    ("A", GrooveSnow(3e8), 1200.0, 45.0),
    ("B", GrooveSnow(1e8, 1e10), 1200.0, 45.0),  # k_u = 100 k: from the linear solution
    ("A", GrooveSnow(1e8), 1200.0, 45.0),
]


def test_a_pooled_problem_gives_the_fresh_problems_iterates_exactly(monkeypatch):
    pooled = [_solve(*case) for case in SEQUENCE]
    u_before = [np.array(r.u) for r in pooled]
    fresh = []
    for case in SEQUENCE:
        G._POOL.clear()  # every solve builds its problems anew
        fresh.append(_solve(*case))
    for p, f, u0 in zip(pooled, fresh, u_before, strict=True):
        assert p.converged and f.converged
        assert p.iterations == f.iterations and p.damping == f.damping
        assert np.array_equal(p.u, f.u) and p.Mx == f.Mx
        assert np.array_equal(p.u, u0)  # later solves did not write into an earlier result
    # the benchmark case came back to its own problem: solved twice, the same bits
    assert np.array_equal(pooled[0].u, pooled[-1].u)


def test_the_pool_keeps_at_most_pool_size_problems():
    G._POOL.clear()
    for k in np.linspace(1e8, 2e8, G.POOL_SIZE + 3):
        assert _solve("A", GrooveSnow(float(k)), 1200.0, 45.0, n=40).converged
    assert len(G._POOL) == G.POOL_SIZE
    keys = list(G._POOL)
    assert keys[-1][1] == GrooveSnow(2e8)  # the last one used is kept


def test_the_pool_keeps_no_more_floor_entries_than_its_budget(monkeypatch):
    G._POOL.clear()
    r40 = _solve("A", GrooveSnow(1e8), 1200.0, 45.0, n=40)
    (nt,) = G._POOL.values()
    per = nt.pts.x.size * nt.s.size  # floor points x tracks of a 40-element problem
    monkeypatch.setattr(G, "POOL_ENTRIES", 2 * per)
    for k in (1.1e8, 1.2e8):  # a third problem of that size: the oldest goes
        assert _solve("A", GrooveSnow(k), 1200.0, 45.0, n=40).converged
    assert [key[1].k for key in G._POOL] == [1.1e8, 1.2e8]
    assert _solve("A", GrooveSnow(1e8), 1200.0, 45.0, n=200).converged  # alone above it: not kept
    assert [key[1].k for key in G._POOL] == [1.1e8, 1.2e8]
    assert r40.converged


def test_a_problem_in_use_is_not_handed_out_twice():
    disc = _solve("A", GrooveSnow(1e8), 1200.0, 45.0, n=40).disc
    snow, pts = GrooveSnow(1e8), floor_points(disc)
    loads = dict(Fz=1200.0, My=0.0, Mx=None, phi0=math.radians(45.0))
    with G.checked_out(disc, snow, loads, 1.0, "auto", pts) as a:
        with G.checked_out(disc, snow, loads, 1.0, "auto", pts) as b:
            assert a is not b
    with G.checked_out(disc, snow, dict(loads, Fz=600.0), 1.0, "auto", pts) as c:
        assert c in (a, b) and c.kw["Fz"] == 600.0


@pytest.mark.parametrize("deg", [45.0, 0.0])
def test_the_floor_built_on_first_use_is_the_eager_floor(deg):
    r = _solve("A", GrooveSnow(1e8), 1200.0, deg)
    post = r.snow
    assert isinstance(post, PostGrooveSnow) and "floor_all" not in post.__dict__  # not built yet
    eager = PostGrooveSnow(
        post.law, r.disc, floor_table(floor_points(r.disc), post.s, r.u, post.sigma, post.wc, "auto"),
        post.sigma, post.s, post.info, "auto", wc=post.wc,
    )  # fmt: skip
    assert np.array_equal(post.floor_all, eager.floor_all)
    eq = r.full()
    assert eq.converged and abs(eq.force_residual) < 1e-3 * 1200.0
    assert eq.max_pressure > 0.0


def test_the_cached_tracks_are_a_fresh_copy_each_time():
    s, wc = track_layout(0.05, 5)
    s[:] = -1.0
    s2, wc2 = track_layout(0.05, 5)
    assert wc == wc2 == 0.0 and np.all(s2 >= 0.0) and s2[-1] == pytest.approx(0.1, abs=1e-15)
    s3, wc3 = track_layout(0.05, 5, straight=True)
    assert s3.flags.writeable and wc3 == 0.05
