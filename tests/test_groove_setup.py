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


# ---- the set-up and post-processing caches of the second round (session 12)


def test_the_tracks_of_a_discretisation_are_track_layouts_numbers_a_fresh_copy_each_call(monkeypatch):
    disc = _solve("A", GrooveSnow(1e8), 1200.0, 45.0, n=40).disc
    w_max = float(np.max(disc.arrays.half_width))
    for n, straight in ((41, False), (41, True), (9, False)):
        s, wc = G.disc_tracks(disc, n, straight)
        s0, wc0 = track_layout(w_max, n, straight)
        assert np.array_equal(s, s0) and wc == wc0
        s[:] = -1.0  # a copy: the kept layout is untouched
        assert np.array_equal(G.disc_tracks(disc, n, straight)[0], s0)
    # bounded per discretisation: the layouts are dropped (the width kept) past the limit
    monkeypatch.setattr(G, "TRACKS_PER_DISC", 2)
    for n in range(3, 9):
        G.disc_tracks(disc, n, False)
        assert len(G._TRACKS[disc]) <= 3  # (the largest width and two layouts)
    other = _solve("B", GrooveSnow(1e8), 1200.0, 45.0, n=40).disc
    s_b, _ = G.disc_tracks(other, 41, False)
    assert np.array_equal(s_b, track_layout(float(np.max(other.arrays.half_width)), 41)[0])


def test_the_cold_starts_linear_law_is_built_once_per_k():
    a, b = G._linear_law(1e8), G._linear_law(1e8)
    assert a is b and a == sc.LinearSnow(1e8)
    assert G._linear_law(3e8).k == 3e8 and G._linear_law.cache_info().maxsize == 16


def test_a_block_that_raises_does_not_give_its_problem_back():
    disc = _solve("A", GrooveSnow(1e8), 1200.0, 45.0, n=40).disc
    snow, pts = GrooveSnow(1.05e8), floor_points(disc)
    loads = dict(Fz=1200.0, My=0.0, Mx=None, phi0=math.radians(45.0))
    G._POOL.clear()
    with pytest.raises(RuntimeError):
        with G.checked_out(disc, snow, loads, 1.0, "auto", pts):
            raise RuntimeError("in the block")
    assert not G._POOL
    with G.checked_out(disc, snow, loads, 1.0, "auto", pts) as nt:
        pass
    assert list(G._POOL.values()) == [nt]


def test_the_no_spring_back_balance_is_reintegrated_when_first_read_and_the_same():
    from skicarve.analyses.groove_balance import reintegrated_force_residual

    law = GrooveSnow(1e8, math.inf)
    r = _solve("A", law, 1200.0, 45.0)
    info = r.snow.info
    assert r.converged and info._reintegrate is not None  # not done by the solve
    post = r.snow
    direct = reintegrated_force_residual(
        r.disc, info.solved_law or law, r.u, Fz=1200.0, sigma=post.sigma, s=post.s, wc=post.wc
    )
    eq = r.full()
    assert "reintegrated_force_residual" not in eq.__dict__ and info._reintegrate is not None
    assert eq.reintegrated_force_residual == direct  # read: done, bit for bit
    assert info._reintegrate is None and info.reintegrated_force_residual == direct
    # the status reads it (the check of the lead's 1 % note): a fresh result's status does
    eq2 = _solve("A", law, 1200.0, 45.0).full()
    assert eq2.status == eq.status and eq2.__dict__["reintegrated_force_residual"] == direct
    # the finite law has none, and the linear law's result reads None as before
    assert _solve("A", GrooveSnow(1e8), 1200.0, 45.0).full().reintegrated_force_residual is None
    lin = solve_equilibrium(sc.builtin_ski("A"), sc.LinearSnow(1e8), Fz=1200.0, edging_angle_deg=45.0)
    assert lin.full().reintegrated_force_residual is None


def test_the_reintegration_rule_kept_per_discretisation_gives_the_rules_numbers():
    from skicarve.analyses import groove_balance as GB

    disc = _solve("A", GrooveSnow(1e8), 1200.0, 45.0, n=40).disc
    geo = GB._rule_geometry(disc, 4, 3)
    assert GB._rule_geometry(disc, 4, 3) is geo and GB._rule_geometry(disc, 4, 2) is not geo
    nodes, arr = disc.sections.mesh.nodes, disc.arrays
    x, wx = GB.composite_rule(nodes, 4, 3)
    assert np.array_equal(geo.wx, wx)
    u = np.random.default_rng(3).normal(scale=1e-3, size=4 * nodes.size)
    xs = arr.x[(arr.x > nodes[0]) & (arr.x < nodes[-1])]
    xa = np.sort(np.concatenate([x, xs]), kind="stable")
    h, phi = GB._dofs_at(nodes, u, xa)
    assert np.array_equal(np.einsum("pa,pa->p", geo.N, u[geo.dof + 2]), phi)
    assert np.array_equal(np.einsum("pa,pa->p", geo.N, u[geo.dof]), h)
    assert np.array_equal(geo.camber, np.interp(xa, arr.x, arr.camber))
    assert np.array_equal(xa[geo.rank], x)  # the rule's points among the floor's
    for n in range(1, 7):
        GB._rule_geometry(disc, n, 2)
    assert len(GB._GEOMETRY[disc]) <= 4


def test_the_limits_interpolated_reactions_are_computed_when_first_needed():
    r = _solve("A", GrooveSnow(1e8, math.inf), 1200.0, 45.0)
    post = r.snow
    assert "_limit" not in post.__dict__
    eager = post._limit_reactions(r.disc, post._x_all(), floor_points(r.disc), r.u)
    eq = r.full()
    assert eq.converged and abs(eq.force_residual) < 1e-3 * 1200.0
    assert "_limit" in post.__dict__
    assert all(np.array_equal(a, b) for a, b in zip(post._limit, eager, strict=True))
    # the finite law has none
    assert _solve("A", GrooveSnow(1e8), 1200.0, 45.0).snow._limit is None


@pytest.mark.parametrize("deg", [45.0, -30.0, 0.0])
def test_the_post_floors_kept_geometry_gives_the_floor_computed_afresh(deg):
    from skicarve.analyses import groove_laws as GL
    from skicarve.model.groove import track_centre

    r = _solve("A", GrooveSnow(1e8), 1200.0, deg)
    post, disc = r.snow, r.disc
    assert "gk" not in post.__dict__  # the kernels are looked up when first evaluated
    table = floor_table(floor_points(disc), post.s, r.u, post.sigma, post.wc, "auto")
    assert np.array_equal(post.floor_all, table.at(post._x_all()))
    n = 41
    w = np.asarray(disc.sec_x["half_width"])
    y = w[:, None] * np.linspace(-1.0, 1.0, n)[None, :]
    s_pts = post.sigma * y + track_centre(w, post.wc)[:, None]
    s = post.s
    j = np.clip(np.searchsorted(s, s_pts, side="right") - 1, 0, s.size - 2)
    lam = (s_pts - s[j]) / (s[j + 1] - s[j])
    G_ = post.floor_all[: disc.x.size]
    rows = np.arange(disc.x.size)[:, None]
    fresh = G_[rows, j] + lam * (G_[rows, j + 1] - G_[rows, j])
    assert np.array_equal(post._floor_for(np.zeros((disc.x.size, n))), fresh)
    # kept per discretisation: a second solve on the same mesh and side uses the same weights
    r2 = _solve("A", GrooveSnow(1e8), 1000.0, deg)
    assert r2.disc is disc and r2.snow._field_weights(n)[1] is post._field_weights(n)[1]
    assert len(GL._GEOMETRY[disc]) <= GL.GEOMETRY_PER_DISC
    assert r.full().max_pressure > 0.0 and "gk" in post.__dict__


def test_the_post_geometry_is_bounded_per_discretisation(monkeypatch):
    from skicarve.analyses import groove_laws as GL

    disc = _solve("A", GrooveSnow(1e8), 1200.0, 45.0, n=40).disc
    monkeypatch.setattr(GL, "GEOMETRY_PER_DISC", 3)
    built = []
    for i in range(10):
        GL._post_geometry(disc, ("test", i), lambda i=i: built.append(i) or (i,))
        assert len(GL._GEOMETRY[disc]) <= 3
    assert built == list(range(10))
    assert GL._post_geometry(disc, ("test", 9), lambda: ("rebuilt",)) == (9,)  # (kept)


def test_the_input_checks_fast_paths_still_refuse_what_they_refused():
    from skicarve._errors import InputError, check_finite_range, check_int

    assert check_int("n", 7, 3, 10) == 7
    assert check_int("n", np.int64(7), 3, 10) == 7 and type(check_int("n", np.int64(7), 3)) is int
    for bad in (True, np.bool_(True), 7.0, "7"):
        with pytest.raises(InputError, match=r"n: expected an integer \[3, 10\], got"):
            check_int("n", bad, 3, 10)
    with pytest.raises(InputError, match=r"expected an integer >= 3, got 2"):
        check_int("n", 2, 3)
    assert check_finite_range("Fz", 1200.0, 0.0, 1e5, "N") == 1200.0
    assert check_finite_range("Fz", np.float64(5.0), 0.0, 1e5) == 5.0
    bad_values = ((-1.0, r"expected \[0, 1e5\] N, got -1"), (math.nan, "must be finite"), (True, "a number"))
    for bad, what in bad_values:
        with pytest.raises(InputError, match=what):
            check_finite_range("Fz", bad, 0.0, 1e5, "N")
    with pytest.raises(InputError, match=r"expected \(0, 1\], got 0"):
        check_finite_range("tol", 0.0, 0.0, 1.0, lo_open=True)


def test_a_problem_back_from_another_thread_takes_this_threads_work_space():
    """The kernels' work arrays are the solving thread's (shared_work, per thread): a
    problem solved on one thread and checked out on another must not keep the first
    thread's arrays, which that thread's next solve of the same shape writes into (the
    kernels release the GIL: two threads would race on one floor)."""
    import threading

    from skicarve.analyses.groove_compiled import shared_work

    disc = _solve("A", GrooveSnow(1e8), 1200.0, 45.0, n=40).disc
    snow, pts = GrooveSnow(1e8), floor_points(disc)
    loads = dict(Fz=1200.0, My=0.0, Mx=None, phi0=math.radians(45.0))
    G._POOL.clear()
    seen = {}

    def on_thread():
        with G.checked_out(disc, snow, loads, 1.0, "auto", pts) as nt:
            seen["nt"], seen["ws"] = nt, nt._work_space()
            seen["own"] = shared_work(nt.w.size, nt.s.size, nt.pts.gauss.size)

    t = threading.Thread(target=on_thread)
    t.start()
    t.join()
    assert seen["ws"] is seen["own"]
    with G.checked_out(disc, snow, loads, 1.0, "auto", pts) as nt:
        assert nt is seen["nt"]  # the pooled problem came back
        ws = nt._work_space()
        assert ws is shared_work(nt.w.size, nt.s.size, nt.pts.gauss.size)
        assert ws is not seen["ws"]
