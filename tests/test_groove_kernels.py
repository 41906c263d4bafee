"""The compiled groove-law kernels (skicarve.solvers._kernels.groove) against the numpy
reference (model.groove.floor_line_reaction, analyses.groove), to round-off.

The numpy code is the reference tested in test_groove.py against brute-force quadrature,
finite differences and the linear limits; here the kernels must reproduce it.
"""

import numpy as np
import pytest

import skicarve as sc
from skicarve.analyses.equilibrium import ski_arrays, solve_equilibrium
from skicarve.analyses.groove import (
    WKL,
    WKU,
    GrooveNewton,
    _Evaluation,
    _Woodbury,
    suffix_argmax,
)
from skicarve.model.groove import floor_line_reaction, section_penetrations, track_grid
from skicarve.solvers.discretisation import discretise

pytest.importorskip("numba")
from skicarve.solvers._kernels import groove as gk  # noqa: E402


@pytest.fixture(scope="module")
def sections():
    rng = np.random.default_rng(7)
    n = 300
    w = rng.uniform(0.03, 0.06, n)
    s = track_grid(0.06, 21)
    # floors near the penetrations, so that every branch and kink occurs
    t = rng.uniform(-1.0, 2.0, n)
    a = rng.uniform(-0.05, 0.03, n)
    e = section_penetrations(a, t, w, 1.0, s)
    G = np.where(e > -0.5, e + rng.uniform(-0.02, 0.02, e.shape), rng.uniform(-0.05, 0.05, e.shape))
    return dict(w=w, t=t, a=a, s=s, G=G)


@pytest.mark.parametrize("sigma", [1.0, -1.0])
def test_line_reaction_kernel_matches_numpy(sections, sigma):
    d = sections
    k, ku, level = 1e7, 1e8, 2e5
    ref = floor_line_reaction(k, ku, d["a"], d["t"], d["w"], sigma, d["s"], d["G"], level)
    out = np.empty((9, d["a"].size))
    gk.groove_line_reaction(k, ku, d["a"], d["t"], d["w"], sigma, 0.0, d["s"], d["G"], level, out)
    rows = [*ref.reaction, ref.p_max, ref.width_above]
    for name, r, o in zip([*ref.reaction._fields, "p_max", "width_above"], rows, out, strict=True):
        scale = np.max(np.abs(r)) + 1e-300
        assert np.max(np.abs(o - r)) <= 1e-12 * scale, name
    assert np.count_nonzero(ref.reaction.f) > 100  # the sample touches


@pytest.fixture(scope="module")
def groove_state():
    """A groove-law solution of ski A with a perturbation (points on every branch)."""
    ski = sc.builtin_ski("A")
    snow = sc.GrooveSnow(1e8)
    sol = solve_equilibrium(ski, snow, Fz=1200, edging_angle_deg=45, backend="numpy")
    assert sol.converged
    rng = np.random.default_rng(1)
    u = sol.u + 2e-5 * rng.standard_normal(sol.u.size) * np.tile([1, 1, 0.1, 0.1], sol.u.size // 4)
    disc = discretise(ski_arrays(ski), 200, 0.15)
    kw = dict(Fz=1200.0, My=0.0, Mx=None, phi0=np.radians(45), sigma=1.0)
    return disc, snow, kw, u, sol.Mx


def test_residual_and_jacobian_kernels_match_numpy(groove_state):
    disc, snow, kw, u, Mx = groove_state
    a = GrooveNewton(disc, snow, backend="numpy", **kw)
    b = GrooveNewton(disc, snow, backend="numba", **kw)
    assert a.gk is None and b.gk is not None
    Fa, eva, _ = a.assemble(u, Mx)
    Fb, evb, _ = b.assemble(u, Mx)
    assert np.max(np.abs(Fa - Fb)) <= 1e-12 * np.max(np.abs(Fa))
    Ja, Jb = a.jacobian(u, Mx), b.jacobian(u, Mx)
    assert np.max(np.abs(Ja - Jb)) <= 1e-12 * np.max(np.abs(Ja))
    # the Jacobian has far couplings (the low-rank part) and near ones (in the wide band)
    assert evb.U.shape[1] >= 2 and eva.U.shape[1] == evb.U.shape[1]
    assert np.any(evb.W[:, WKL + 8 :] != 0.0)  # beyond the FE band: couplings to points ahead


def test_woodbury_solve_against_dense(groove_state, backend):
    disc, snow, kw, u, Mx = groove_state
    nt = GrooveNewton(disc, snow, backend=backend, **kw)
    _, ev, _ = nt.assemble(u, Mx)
    J = nt.jacobian(u, Mx)[: nt.n, : nt.n]
    rng = np.random.default_rng(2)
    b = rng.standard_normal(nt.n)
    fac = _Woodbury(ev, nt.gk, None)
    assert fac.ok
    x = fac.solve(b)
    # backward error (J is a free-free beam's stiffness, cond ~ 1e11: compare residuals)
    x_ref = np.linalg.solve(J, b)
    for xx in (x, x_ref):
        r = np.max(np.abs(J @ xx - b)) / (np.max(np.abs(J)) * np.max(np.abs(xx)) + np.max(np.abs(b)))
        assert r < 1e-13
    assert np.max(np.abs(x - x_ref)) < 1e-6 * np.max(np.abs(x_ref))


def test_wide_lu_refuses_and_lapack_takes_over(groove_state):
    """A zero pivot: the compiled LU refuses, LAPACK's pivoting dgbtrf solves."""
    disc, snow, kw, u, Mx = groove_state
    nt = GrooveNewton(disc, snow, backend="numba", **kw)
    _, ev, _ = nt.assemble(u, Mx)
    W = ev.W.copy()
    W[0, WKL] = 0.0
    assert not gk.wide_lu(W.copy(), 1e8)
    ev0 = _Evaluation(ev.F, W, ev.U, ev.v_idx, ev.v_val)
    fac = _Woodbury(ev0, nt.gk, None)
    assert fac.ok and fac.gk is None
    J = np.zeros((nt.n, nt.n))
    i, o = np.nonzero(W)
    J[i, i + o - WKL] = W[i, o]
    V = np.zeros((nt.n, ev.U.shape[1]))
    np.add.at(V, (ev.v_idx, np.arange(ev.U.shape[1])[:, None]), ev.v_val)
    J += ev.U @ V.T
    b = np.arange(nt.n, dtype=float)
    x = fac.solve(b)
    assert np.max(np.abs(J @ x - b)) < 1e-12 * (np.max(np.abs(J)) * np.max(np.abs(x)) + np.max(b))
    assert WKU == 19


def test_equilibrium_compiled_equals_numpy():
    ski = sc.builtin_ski("A")
    kw = dict(Fz=1200, edging_angle_deg=60)
    a = sc.equilibrium(ski, sc.GrooveSnow(1e8, 1e9), backend="numpy", **kw)
    b = sc.equilibrium(ski, sc.GrooveSnow(1e8, 1e9), backend="numba", **kw)
    assert a.converged and b.converged
    assert np.max(np.abs(a.h - b.h)) < 1e-10 and abs(a.Mx - b.Mx) < 1e-6
    assert abs(a.turn_radius - b.turn_radius) < 1e-8 * a.turn_radius
    assert np.max(np.abs(a.pressure - b.pressure)) < 1e-8 * a.max_pressure
    assert abs(a.max_pressure - b.max_pressure) < 1e-8 * a.max_pressure


def test_woodbury_factor_kernel_matches_numpy(groove_state):
    """The fused compiled set-up (LU, Z = B⁻¹U, (I + VᵀZ)⁻¹, J⁻¹ ∂R/∂Mx) against the
    LAPACK/numpy set-up of the same evaluation. J is a free-free beam's stiffness (cond
    ~ 1e11; LU without and with pivoting): backward errors, then the solutions to 1e-6."""
    disc, snow, kw, u, Mx = groove_state
    nt = GrooveNewton(disc, snow, backend="numba", **kw)
    _, ev, _ = nt.assemble(u, Mx)
    J = nt.jacobian(u, Mx)[: nt.n, : nt.n]
    a = _Woodbury(ev, None, nt.dR_dMx)  # LAPACK + numpy
    b = _Woodbury(ev, nt.gk, nt.dR_dMx)  # the compiled kernel
    assert a.ok and b.ok and a.gk is None and b.gk is not None
    assert ev.U.shape[1] >= 2
    rhs = np.random.default_rng(4).standard_normal(nt.n)
    for x, r in ((b.extra, nt.dR_dMx), (b.solve(rhs), rhs)):
        back = np.max(np.abs(J @ x - r)) / (np.max(np.abs(J)) * np.max(np.abs(x)) + np.max(np.abs(r)))
        assert back < 1e-13
    assert np.max(np.abs(a.extra - b.extra)) < 1e-6 * np.max(np.abs(a.extra))
    xa, xb = a.solve(rhs), b.solve(rhs)
    assert np.max(np.abs(xa - xb)) < 1e-6 * np.max(np.abs(xa))
    assert np.max(np.abs(a.Sinv - b.Sinv)) < 1e-6 * np.max(np.abs(a.Sinv))


def test_small_inverse():
    rng = np.random.default_rng(5)
    S = np.eye(6) + 0.3 * rng.standard_normal((6, 6))
    S[[0, 3]] = S[[3, 0]]  # a row exchange for the pivoting
    out = np.empty_like(S)
    assert gk.small_inverse(S, out)
    assert np.max(np.abs(out @ S - np.eye(6))) < 1e-12
    S[2] = 0.0  # singular
    assert not gk.small_inverse(S, np.empty_like(S))


def test_track_range_bisection_is_the_walk():
    """_track_range finds the track intervals where e = E - T s can be positive by a scan
    and a bisection (_count_below); the definition is the walk over the tracks (written
    out here)."""
    from skicarve.solvers._kernels.groove_section import _track_range

    def walk(E, T, s):
        m, j0, j1 = s.size, 0, s.size - 1
        if T > 0:
            if E <= 0:
                return 0, 0
            while j1 > 0 and s[j1 - 1] >= E / T:
                j1 -= 1
        elif T < 0:
            while j0 < m - 1 and s[j0 + 1] <= E / T:
                j0 += 1
        elif E <= 0:
            j1 = 0
        return j0, j1

    s = track_grid(0.06, 41)
    rng = np.random.default_rng(6)
    for _ in range(5000):
        T = rng.choice([rng.uniform(-3, 3), 0.0])
        E = T * rng.choice(s) if rng.random() < 0.2 else rng.uniform(-0.1, 0.2)  # ties on tracks
        assert _track_range(E, T, s) == walk(E, T, s), (E, T)


@pytest.mark.parametrize("m", [5, 12, 13, 41])
def test_count_below_is_numpy_searchsorted(m):
    """_count_below (a scan of the first tracks, then a bisection of the rest) is
    np.searchsorted on both sides: values on the tracks (ties), between them, past the
    scanned ones, outside the tracks, ±inf and NaN (numpy sorts NaN last)."""
    from skicarve.solvers._kernels.groove_section import _SCAN, _count_below

    s = track_grid(0.06, m)
    rng = np.random.default_rng(11)
    values = [*s, *rng.uniform(-0.01, 0.13, 400), -np.inf, np.inf, np.nan, -0.0, 0.0]
    past_scan = 0
    for v in values:
        for right in (False, True):
            ref = int(np.searchsorted(s, v, side="right" if right else "left"))
            assert _count_below(s, v, right) == ref, (v, right)
            past_scan += ref > _SCAN
    assert past_scan > (100 if m > 2 * _SCAN else 0) or m <= _SCAN  # the bisection is exercised


def test_piece_sums_against_quadrature():
    """_piece_sums (one linear piece of the pressure under a linear floor) against a
    midpoint rule of the law on the piece: f, m, the stiffness integrals over p > 0, the
    width and p_max; pieces wholly at p <= 0 (its early return) give exact zeros."""
    from skicarve.solvers._kernels.groove_section import _piece_sums

    rng = np.random.default_rng(12)
    k, ku, sigma, yc = 1e8, 1e9, 1.0, 0.03
    n_empty = n_part = 0
    for _ in range(400):
        E, T = rng.uniform(-0.01, 0.03), rng.uniform(-0.3, 0.6)
        Sa, Ga, dG = 0.0, rng.uniform(-0.01, 0.03), rng.uniform(-0.5, 0.5)
        P0, P1 = np.sort(rng.uniform(0.0, 0.06, 2))
        q = P0 + (P1 - P0) * (np.arange(20000) + 0.5) / 20000
        e, g = E - T * q, Ga + dG * (q - Sa)
        # the branch is the one at the piece's middle (a piece lies on one branch)
        qm = 0.5 * (P0 + P1)
        unload = (Ga + dG * (qm - Sa)) - (E - T * qm) > 0.0
        c = ku if unload else k
        p = c * e - (ku - k) * g if unload else k * e
        on = p > 0
        dq, y = (P1 - P0) / q.size, sigma * (q - yc)
        ref = [
            np.sum(np.where(on, p, 0.0)) * dq,
            np.sum(np.where(on, p * y, 0.0)) * dq,
            c * np.count_nonzero(on) * dq,
            c * np.sum(np.where(on, y, 0.0)) * dq,
            c * np.sum(np.where(on, y * y, 0.0)) * dq,
            np.count_nonzero(on) * dq,
        ]
        got = _piece_sums(k, ku, E, T, yc, sigma, Sa, Ga, dG, P0, P1)
        if not on.any():
            n_empty += 1
            assert got[:6] == (0.0,) * 6 and got[6] == 0.0
            continue
        n_part += not on.all()
        # the midpoint rule is exact on a linear integrand except in the cell of the kink
        # p = 0: there f and m err by O(dq²) (p is continuous: 1e-7 of their scale), the
        # integrals of the indicator p > 0 by up to a cell (dq / (P1 - P0) = 5e-5: 1e-4)
        w, ymax = P1 - P0, np.max(np.abs(y))
        scale = [np.max(np.abs(p)) * w, np.max(np.abs(p * y)) * w, c * w, c * w * ymax, c * w * ymax**2, w]
        bound = [1e-7, 1e-7, 1e-4, 1e-4, 1e-4, 1e-4]
        for name, r, gv, sc_, b in zip(
            ("f", "m", "J0", "J1", "J2", "width"), ref, got[:6], scale, bound, strict=True
        ):
            assert abs(gv - r) <= b * sc_, name
        assert got[6] == pytest.approx(max(np.max(p), p[0], p[-1], 0.0), rel=1e-3)
    assert n_empty > 50 and n_part > 20


def test_post_processing_cache_follows_its_arguments():
    """PostGrooveSnow caches the line reaction of a field (the post-processing asks for the
    reaction and the largest pressure of the same points); other arguments of the same
    shape are computed afresh."""
    ski = sc.builtin_ski("A")
    sol = solve_equilibrium(ski, sc.GrooveSnow(1e8, yield_pressure=2e5), Fz=1200, edging_angle_deg=45)
    law = sol.snow
    x = np.concatenate([sol.disc.x, sol.disc.post.xg.ravel()])
    a = -0.004 + 0.0 * x
    t = np.full(x.size, 1.0)
    w = np.interp(x, sol.disc.x, np.asarray(sol.disc.sec_x["half_width"]))
    f1 = law.line_reaction(a, t, w).f.copy()
    assert law.max_pressure_section(a, t, w) is law._cache[a.shape][1].p_max
    f2 = law.line_reaction(a - 0.001, t, w).f
    fresh = law._evaluate(a - 0.001, t, w, None).reaction.f
    assert np.array_equal(f2, fresh) and not np.allclose(f1, f2)


def _random_wide_band(rng, n: int, p_wide: float) -> tuple[np.ndarray, np.ndarray]:
    """A random diagonally dominant n x n matrix on the wide band and its band storage:
    rows reach 7 above the diagonal (the FE band), a share ``p_wide`` of them the wide
    band's WKU (the near floor couplings); 80 % of the entries in reach are nonzero."""
    A = np.zeros((n, n))
    for i in range(n):
        hi = WKU if rng.random() < p_wide else 7
        for j in range(max(0, i - WKL), min(n, i + hi + 1)):
            if rng.random() < 0.8:
                A[i, j] = rng.standard_normal()
        A[i, i] = 30.0 + rng.random()
    W = np.zeros((n, WKL + WKU + 1))
    i, j = np.nonzero(A)
    W[i, WKL + j - i] = A[i, j]
    return A, W


def test_wide_lu_is_the_dense_lu_without_pivoting():
    """The wide band's LU (which stops each row's update at its profile: the last column
    that can be nonzero after the fill-in) against a dense Doolittle LU of the same
    matrix, on a random diagonally dominant band where most rows end at the FE band (7
    above the diagonal) and a few reach the wide band's 19, as the floor couplings do."""
    n = 120
    A, W = _random_wide_band(np.random.default_rng(11), n, 0.1)
    assert gk.wide_lu(W, 1e8)
    L, U = np.eye(n), A.copy()
    for k in range(n):  # Doolittle, no pivoting
        L[k + 1 :, k] = U[k + 1 :, k] / U[k, k]
        U[k + 1 :, :] -= np.outer(L[k + 1 :, k], U[k, :])
        U[k + 1 :, k] = 0.0
    Wd = np.zeros_like(W)
    o = np.arange(WKL + WKU + 1) - WKL
    ii, oo = np.meshgrid(np.arange(n), o, indexing="ij")
    jj = ii + oo
    ok = (jj >= 0) & (jj < n)
    Wd[ok] = np.where(oo[ok] < 0, L[ii[ok], jj[ok]], U[ii[ok], jj[ok]])
    assert np.max(np.abs(W - Wd)) <= 1e-13 * np.max(np.abs(A))
    assert np.max(np.abs(L @ U - A)) <= 1e-13 * np.max(np.abs(A))
    # the fill-in stays inside the band (the dense U has nothing beyond 19 above the diagonal)
    assert np.all(np.triu(U, WKU + 1) == 0.0)


@pytest.mark.parametrize("n", [5, 7, 8, 15, 120])
def test_wide_solves_against_dense(n):
    """The band's solves after its LU (wide_solve with the last seven unknowns in locals,
    from the eighth row on, and the many-column wide_solve_many) against a dense solve, on
    a random diagonally dominant band as above (rows to 7 above the diagonal and a few to
    19, the near floor couplings, whose farther columns the back substitution adds by its
    loop); the single solve equals the many-column one to the bit (the same sums in the
    same order), with either sign."""
    rng = np.random.default_rng(13 + n)
    A, W = _random_wide_band(rng, n, 0.15)
    last = np.empty(n, np.int64)
    assert gk.wide_lu_profile(W, 1e8, last)
    assert n < 60 or np.count_nonzero(last - np.arange(n) > 7) > 5  # rows beyond the FE band
    B = rng.standard_normal((n, 3))
    X = np.empty_like(B)
    gk.wide_solve_many(W, last, B, X)
    ref = np.linalg.solve(A, B)
    assert np.max(np.abs(X - ref)) <= 1e-13 * np.max(np.abs(ref))
    for c in range(3):
        for sign in (1.0, -1.0):
            x = np.empty(n)
            gk.wide_solve(W, last, B[:, c].copy(), sign, x)
            assert np.array_equal(x, sign * X[:, c])


def test_floor_kernel_resets_only_the_tracks_it_used_before(groove_state):
    """groove_floor resets only the tracks between this call's last touched track and the
    last call's (``m_prev``): after a flat state that touches every track and then the
    edged state, G and KK equal those of a call on fresh arrays."""
    disc, snow, kw, u, Mx = groove_state
    nt = GrooveNewton(disc, snow, backend="numba", **kw)
    pts, m = nt.pts, nt.s.size
    flat = u.copy()
    flat[2::4] = flat[3::4] = 0.0  # φ = 0 and h below the base everywhere: the whole
    flat[0::4], flat[1::4] = -0.05, 0.0  # width of every section touches (T = 0)

    def work(fill):
        npt = pts.x.size
        return (
            np.empty(npt), np.empty(npt), np.full((npt, m), fill), np.full((npt, m), fill),
            np.full((npt, m), 7, np.int64),
        )  # fmt: skip

    def call(state, arrays, m_prev):
        at, tt, e, G, KK = arrays
        args = (pts.el, pts.N, pts.camber, nt.w, nt.sigma, nt.wc, nt.s, at, tt, e, G, KK, m_prev)
        return gk.groove_floor(state, *args)

    reused = work(np.nan)
    m_flat = call(flat, reused, m)
    m_edged = call(u, reused, m_flat)
    fresh = work(np.nan)
    assert call(u, fresh, m) == m_edged
    assert m_flat == m > m_edged  # the flat state touches all tracks, the edged one fewer
    assert np.array_equal(reused[3], fresh[3]) and np.array_equal(reused[4], fresh[4])
    assert np.all(fresh[3][:, m_edged:] == gk.NO_FLOOR) and np.all(fresh[4][:, m_edged:] == -1)


@pytest.mark.parametrize("sigma", [1.0, -1.0])
def test_floor_table_kernel_matches_numpy(groove_state, sigma):
    """The post-processing's floor table by the compiled kernel and by numpy: the same
    rows to round-off on every track (also those no section touches), and the floor at
    the post points."""
    from skicarve.analyses.groove_laws import floor_points, floor_table

    disc, snow, kw, u, Mx = groove_state
    pts = floor_points(disc)
    s = track_grid(float(np.max(disc.arrays.half_width)), snow.n_tracks)
    ref = floor_table(pts, s, u, sigma, backend="numpy")
    fast = floor_table(pts, s, u, sigma, backend="numba")
    assert fast.rev.shape == ref.rev.shape == (pts.x.size + 1, s.size)
    assert np.max(np.abs(fast.rev - ref.rev)) <= 1e-15
    assert np.count_nonzero(ref.rev > 0.0) > 100 and np.all(fast.rev[-1] == gk.NO_FLOOR)
    x = np.linspace(disc.x[0], disc.x[-1], 77)
    assert np.max(np.abs(fast.at(x) - ref.at(x))) <= 1e-15


def test_floor_points_built_once_per_discretisation(groove_state):
    from skicarve.analyses.groove_laws import _build_floor_points, floor_points

    disc = groove_state[0]
    assert floor_points(disc) is floor_points(disc)
    fresh = _build_floor_points(disc)
    for name in ("x", "el", "N", "camber", "half_width", "gauss", "dofs"):
        assert np.array_equal(getattr(fresh, name), getattr(floor_points(disc), name)), name


@pytest.mark.parametrize("free", [True, False])
def test_groove_step_kernel_matches_numpy(groove_state, free):
    """The compiled Newton correction (one right-hand side, rows stopped at the LU's
    profile) against the LAPACK/numpy step of the same evaluation."""
    disc, snow, kw, u, Mx = groove_state
    nt = GrooveNewton(disc, snow, backend="numba", **kw)
    _, ev, _ = nt.assemble(u, Mx)
    extra = nt.dR_dMx if free else None
    a = _Woodbury(ev, None, extra)
    b = _Woodbury(ev, nt.gk, extra)
    assert a.gk is None and b.gk is not None and ev.U.shape[1] >= 2
    R = ev.F[: nt.n]
    dxa, na, pa = a.step(R, 1e-3, nt.i_phi0, nt.inv_scale, free)
    dxb, nb, pb = b.step(R, 1e-3, nt.i_phi0, nt.inv_scale, free)
    assert np.max(np.abs(dxa - dxb)) < 1e-6 * np.max(np.abs(dxa))
    assert abs(na - nb) < 1e-6 * na and abs(pa - pb) < 1e-6 * pa
    assert np.all(b.last >= np.arange(nt.n)) and np.all(b.last <= np.minimum(np.arange(nt.n) + WKU, nt.n - 1))


@pytest.mark.parametrize("sigma, straight", [(1.0, False), (-1.0, False), (1.0, True)])
def test_section_runs_match_the_per_track_section(groove_state, sigma, straight):
    """groove_section_runs (the assembly's section: tracks on one floor point's line
    integrated as one segment, floor derivatives summed by that point) against
    groove_section (interval by interval, a derivative per track), summed by the argmax
    as the couplings need them: ``Σ A, Σ B, Σ A (y_q - s_j), Σ B (y_q - s_j)``; on the
    carve's tracks and on the schuss's (``straight``: lines of constant y, wc = w_max)."""
    from skicarve.model.groove import track_centre

    disc, snow, kw, u, Mx = groove_state
    kw = {**kw, "sigma": sigma, "phi0": 0.0 if straight else kw["phi0"]}
    nt = GrooveNewton(disc, snow, backend="numba", **kw)
    assert (nt.wc > 0.0) == straight
    nt.evaluate(np.append(u, Mx), False)  # the floor G, KK of u in the work space
    _, _, _, G, KK, *_ = nt._work_space().arrays
    sec, pts, s, wc = nt.sec, nt.pts, nt.s, nt.wc
    h, phi = sec.fields_at_gauss(u)
    a, t, w = (h + sec.camber).ravel(), np.tan(phi).ravel(), sec.half_width.ravel()
    m = s.size
    A, B, out, out2 = np.zeros((1, m)), np.zeros((1, m)), np.empty(18), np.empty(18)
    PQ, PV = np.empty(m + 1, np.int64), np.empty((m + 1, 4))
    tracks = runs = 0
    for p in range(a.size):
        ip = pts.gauss[p]
        A[:], B[:] = 0.0, 0.0
        gk.groove_section(
            snow.k, snow.ku, a[p], t[p], w[p], sigma, wc, s, G[ip : ip + 1], 0, 0.0, True, A, B, out
        )
        gk.groove_section_runs(
            snow.k, snow.ku, a[p], t[p], w[p], sigma, wc, s, G, KK, nt.w, ip, True, PQ, PV, out2
        )
        # the crossing of a section's line with its floor, where the afterbody rides the
        # floor (nearly parallel lines), moves with the round-off of the segment's ends:
        # ∂f/∂a = -∫ c jumps by k_u - k across it (1.7e-12 relative seen at 45°)
        for r, o in zip(out[:8], out2[:8], strict=True):
            assert abs(r - o) <= 1e-10 * (abs(r) + snow.k * 1e-6), p
        ref: dict[int, np.ndarray] = {}
        for j in range(int(out[8]), int(out[9]) + 1):
            q = KK[ip, j]
            if (A[0, j] == 0.0 and B[0, j] == 0.0) or q < 0:
                continue
            yc = float(track_centre(nt.w[q], wc))
            lim = (yc + nt.w[q]) * (1 + 1e-12)
            if not (yc - nt.w[q]) - 1e-12 * lim <= s[j] <= lim:
                continue
            lev = yc - s[j]
            ref.setdefault(q, np.zeros(4))[:] += [A[0, j], B[0, j], A[0, j] * lev, B[0, j] * lev]
            tracks += 1
        got: dict[int, np.ndarray] = {}
        for r in range(int(out2[8])):
            got.setdefault(PQ[r], np.zeros(4))[:] += PV[r]
        runs += int(out2[8])
        assert set(got) == set(ref), p
        for q, v in ref.items():
            assert np.max(np.abs(got[q] - v)) <= 1e-10 * np.max(np.abs(v)), (p, q)
    assert tracks > 300
    if sigma > 0 and not straight:  # the solved case (u edged to +45°): most tracks on a line
        assert runs < tracks / 2, (tracks, runs)


@pytest.mark.parametrize("sigma", [1.0, -1.0])
def test_floor_kernel_is_the_numpy_floor(groove_state, sigma):
    """groove_floor (the penetrations folded into the suffix maximum in one backward
    sweep) against the numpy reference (section_penetrations, then suffix_argmax) at the
    kernel's own a and tan φ: the same floor and argmax, bit for bit, on the tracks it
    computes; a and tan φ those of FloorPoints.fields to round-off."""
    disc, snow, kw, u, Mx = groove_state
    nt = GrooveNewton(disc, snow, backend="numba", **{**kw, "sigma": sigma})
    pts, m = nt.pts, nt.s.size
    npt = pts.x.size
    at, tt, e = np.empty(npt), np.empty(npt), np.empty((npt, m))
    G, KK = np.full((npt, m), gk.NO_FLOOR), np.full((npt, m), -1, np.int64)
    m_eff = gk.groove_floor(u, pts.el, pts.N, pts.camber, nt.w, sigma, nt.wc, nt.s, at, tt, e, G, KK, m)
    g_ref, kk_ref = suffix_argmax(section_penetrations(at, tt, nt.w, sigma, nt.s, nt.wc))
    assert 1 < m_eff <= m
    assert np.array_equal(G[:, :m_eff], g_ref[:, :m_eff])
    assert np.array_equal(KK[:, :m_eff], kk_ref[:, :m_eff])
    assert np.count_nonzero(KK[:, :m_eff] >= 0) > npt  # floors from points ahead
    a_ref, t_ref = pts.fields(u)
    assert np.max(np.abs(at - a_ref)) < 1e-15 and np.max(np.abs(tt - t_ref)) < 1e-14


def test_floor_kernel_ties_go_to_the_nearest_point(groove_state):
    """groove_floor's suffix maximum on ties (the test of the former ``suffix_floor``
    kernel, whose sweep groove_floor has): every seventh floor point repeated (the same
    element, Hermite values, camber and width: the same penetrations, bit for bit), the
    floor and argmax equal the numpy reference's (suffix_argmax: the nearest point
    attains a tie), and some rows do take the nearer of two equal points."""
    disc, snow, kw, u, Mx = groove_state
    nt = GrooveNewton(disc, snow, backend="numba", **kw)
    pts, m = nt.pts, nt.s.size
    idx = np.arange(pts.x.size)
    idx[1::7] = idx[::7][: idx[1::7].size]  # point 7c + 1 is a copy of point 7c
    el, N, cam, w = pts.el[idx], np.ascontiguousarray(pts.N[idx]), pts.camber[idx], nt.w[idx]
    npt = idx.size
    at, tt, e = np.empty(npt), np.empty(npt), np.empty((npt, m))
    G, KK = np.full((npt, m), gk.NO_FLOOR), np.full((npt, m), -1, np.int64)
    m_eff = gk.groove_floor(u, el, N, cam, w, 1.0, nt.wc, nt.s, at, tt, e, G, KK, m)
    g_ref, kk_ref = suffix_argmax(section_penetrations(at, tt, w, 1.0, nt.s, nt.wc))
    assert 1 < m_eff <= m
    assert np.array_equal(G[:, :m_eff], g_ref[:, :m_eff])
    assert np.array_equal(KK[:, :m_eff], kk_ref[:, :m_eff])
    kk = KK[:, :m_eff]
    tie = (kk >= 0) & (kk % 7 == 0) & (kk + 1 < npt)
    assert np.all(at[kk[tie] + 1] == at[kk[tie]]) and np.count_nonzero(tie) > 10


@pytest.mark.parametrize("r", [0, 1, 2, 3, 4, 7])
def test_woodbury_factor_against_dense_solves(r):
    """woodbury_factor (its band solves four columns at a time, the last block padded)
    with r low-rank columns (V by rows of four dofs, as far_coupling gives it) on a
    random diagonally dominant band: ``Z = B⁻¹ U``, ``S⁻¹ = (I + Vᵀ Z)⁻¹`` and ``xe =
    (B + U Vᵀ)⁻¹ extra`` against numpy's dense solves."""
    rng = np.random.default_rng(20 + r)
    n = 96
    B = np.zeros((n, n))
    for i in range(n):
        for j in range(max(0, i - WKL), min(n, i + (WKU if rng.random() < 0.1 else 7) + 1)):
            B[i, j] = rng.standard_normal()
        B[i, i] = 30.0 + rng.random()
    W = np.zeros((n, WKL + WKU + 1))
    i, j = np.nonzero(B)
    W[i, WKL + j - i] = B[i, j]
    U = rng.standard_normal((n, r))
    v_idx = rng.integers(0, n, (r, 4)).astype(np.int64)
    v_val = rng.standard_normal((r, 4))
    V = np.zeros((n, r))
    np.add.at(V, (v_idx, np.arange(r)[:, None]), v_val)
    extra = rng.standard_normal(n)
    last, Z, Sinv, xe = np.empty(n, np.int64), np.empty((n, r)), np.empty((r, r)), np.empty(n)
    code = gk.woodbury_factor(W, U, extra, True, v_idx, v_val, 1e8, last, Z, Sinv, xe)
    assert code == 0
    Z_ref = np.linalg.solve(B, U)
    assert np.max(np.abs(Z - Z_ref), initial=0.0) < 1e-12 * max(1.0, np.max(np.abs(Z_ref), initial=0.0))
    S_ref = np.eye(r) + V.T @ Z_ref
    assert np.max(np.abs(Sinv @ S_ref - np.eye(r)), initial=0.0) < 1e-10
    x_ref = np.linalg.solve(B + U @ V.T, extra)
    assert np.max(np.abs(xe - x_ref)) < 1e-10 * np.max(np.abs(x_ref))
