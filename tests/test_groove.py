"""The groove law (issue 15, item 1): GrooveSnow and its semismooth Newton solve.

Independent checks: brute-force width quadrature of the law, finite differences of
every derivative, the two exact reductions to the linear law (k_u = k; penetration
growing monotonically toward the tail), the outer fixed point as a second solver,
the k_u → ∞ limit, the rigid-snow limit (Howe), mesh convergence, global balance.
"""

import subprocess
import sys

import numpy as np
import pytest
from helpers import straight_beam

import skicarve as sc
from skicarve.analyses.equilibrium import ski_arrays, solve_equilibrium
from skicarve.analyses.groove import (
    WKL,
    WKU,
    GaussFloorSnow,
    GrooveNewton,
    coupling_numpy,
    solve_groove,
    suffix_argmax,
)
from skicarve.model.groove import (
    GrooveSnow,
    floor_line_reaction,
    groove_pressure,
    section_penetrations,
    track_grid,
)
from skicarve.model.snow import linear_line_reaction
from skicarve.solvers.backend import kernels
from skicarve.solvers.discretisation import discretise
from skicarve.solvers.fem import BeamProblem


@pytest.fixture(scope="module")
def sections():
    rng = np.random.default_rng(3)
    n = 60
    return dict(
        w=rng.uniform(0.03, 0.06, n),
        t=rng.uniform(-1.0, 2.0, n),
        a=rng.uniform(-0.05, 0.05, n),
        s=track_grid(0.06, 21),
        G=rng.uniform(-0.05, 0.05, (n, 21)),
    )


def test_ku_equal_k_is_the_linear_law(sections):
    d = sections
    for sigma in (1.0, -1.0):
        r = floor_line_reaction(1e7, 1e7, d["a"], d["t"], d["w"], sigma, d["s"], d["G"]).reaction
        lin = linear_line_reaction(1e7, d["a"], d["t"], d["w"])
        for f in lin._fields:
            ref = getattr(lin, f)
            assert np.max(np.abs(getattr(r, f) - ref)) <= 1e-13 * np.max(np.abs(ref)) + 1e-18


def test_line_reaction_against_brute_force_quadrature(sections):
    """The exact piecewise integration against 2e5-point trapezoid sums of the law."""
    d = sections
    k, ku = 1e7, 1e8
    r = floor_line_reaction(k, ku, d["a"], d["t"], d["w"], 1.0, d["s"], d["G"]).reaction
    u = np.linspace(0.0, 1.0, 200001)
    for q in range(d["a"].size):
        sq = 2 * d["w"][q] * u
        e = (d["w"][q] * d["t"][q] - d["a"][q]) - d["t"][q] * sq
        p = groove_pressure(k, ku, e, np.interp(sq, d["s"], d["G"][q]))
        y = sq - d["w"][q]
        f, m = np.trapezoid(p, sq), np.trapezoid(p * y, sq)
        scale = k * 0.05 * 0.12
        assert abs(f - r.f[q]) < 1e-6 * scale
        assert abs(m - r.m[q]) < 1e-6 * scale * 0.06


def test_line_reaction_derivatives_by_finite_differences(sections):
    d = sections
    k, ku, h = 1e7, 1e8, 1e-7
    for sigma in (1.0, -1.0):
        args = (d["a"], d["t"], d["w"], sigma, d["s"], d["G"])
        r = floor_line_reaction(k, ku, *args, floor_derivative=True)
        R = r.reaction

        def at(a=d["a"], t=d["t"], G=d["G"], sigma=sigma):
            return floor_line_reaction(k, ku, a, t, d["w"], sigma, d["s"], G).reaction

        pairs = [
            ((at(a=d["a"] + h).f - at(a=d["a"] - h).f) / (2 * h), R.df_da),
            ((at(a=d["a"] + h).m - at(a=d["a"] - h).m) / (2 * h), R.dm_da),
            ((at(t=d["t"] + h).f - at(t=d["t"] - h).f) / (2 * h), R.df_dt),
            ((at(t=d["t"] + h).m - at(t=d["t"] - h).m) / (2 * h), R.dm_dt),
        ]
        for j in (0, 5, 13, 20):
            Gp, Gm = d["G"].copy(), d["G"].copy()
            Gp[:, j] += h
            Gm[:, j] -= h
            pairs.append(((at(G=Gp).f - at(G=Gm).f) / (2 * h), r.df_dg[:, j]))
            pairs.append(((at(G=Gp).m - at(G=Gm).m) / (2 * h), r.dm_dg[:, j]))
        for num, ana in pairs:
            # a kink inside the FD stencil costs O(h) at a few sections: median and bound
            err = np.abs(num - ana) / (np.max(np.abs(ana)) + 1e-30)
            assert np.median(err) < 1e-7 and np.max(err) < 1e-3


def test_suffix_argmax():
    e = np.array([[3.0, 0.0], [1.0, 2.0], [2.0, 1.0], [0.5, 0.0]])
    g, k = suffix_argmax(e)
    assert np.array_equal(g[:, 0], [2.0, 2.0, 0.5, -1.0]) and np.array_equal(k[:, 0], [2, 2, 3, -1])
    assert np.array_equal(g[:, 1], [2.0, 1.0, 0.0, -1.0]) and np.array_equal(k[:, 1], [1, 2, 3, -1])


@pytest.fixture(scope="module")
def ski_a():
    return sc.builtin_ski("A")


def test_ku_equal_k_equilibrium_is_the_linear_one(ski_a):
    lin = sc.equilibrium(ski_a, sc.LinearSnow(1e8), Fz=1200, edging_angle_deg=50)
    gr = sc.equilibrium(ski_a, GrooveSnow(1e8, 1e8), Fz=1200, edging_angle_deg=50)
    assert gr.converged
    assert np.max(np.abs(gr.h - lin.h)) < 1e-10 and abs(gr.Mx - lin.Mx) < 1e-6
    assert np.max(np.abs(gr.pressure - lin.pressure)) < 1e-3 * lin.max_pressure * 1e-3


def test_monotone_penetration_gives_the_linear_law_exactly():
    """A stiff flat beam loaded behind the binding penetrates deeper toward the tail on
    every track: the floor never exceeds e and the groove law is the linear law."""
    beam = straight_beam(EI=1e5, GJ=1e5)
    kw = dict(Fz=800.0, My=-120.0, edging_angle_deg=30.0)
    lin = sc.equilibrium(beam, sc.LinearSnow(1e7), **kw)
    # the premise: e(x, s) = E(x) - tan φ(x) s falls toward the tip on both outer tracks
    # (s = 0 and s = 2w; it is linear in s), over the whole contact
    c = lin.edge_contact
    dE = np.diff(lin.edge_penetration_x[c])
    dt = np.diff(np.tan(lin.phi[c]))
    assert lin.converged and c.all() and np.all(dE < 0) and np.all(dE - dt * 0.07 < 0)
    snow = GrooveSnow(1e7, 1e10)
    gr = sc.equilibrium(beam, snow, **kw)
    assert gr.converged
    # the same solution to the Newton tolerance (1e-7 of 1 mm) ...
    assert np.max(np.abs(gr.h - lin.h)) < 1e-10 and np.max(np.abs(gr.phi - lin.phi)) < 1e-10
    assert np.max(np.abs(gr.pressure - lin.pressure)) < 1e-5 * lin.max_pressure
    # ... because the equations are the same: at the linear solution the groove residual
    # is the linear one to round-off, and no point is on the unloading branch
    disc = discretise(ski_arrays(beam), 200, 0.15)
    u = lin.state.u
    for backend in ("numpy", "numba") if kernels("auto") is not None else ("numpy",):
        # (the same code path on both sides: K u is a difference of numbers ~1e9 times
        # larger than the residual, which each path sums in its own order)
        nt = GrooveNewton(
            disc, snow, Fz=800.0, My=-120.0, Mx=None, phi0=np.radians(30), sigma=1.0, backend=backend
        )
        F, _, _ = nt.assemble(u, lin.Mx)
        R_lin, _ = BeamProblem(
            disc.sections, sc.LinearSnow(1e7), Fz=800.0, My=-120.0, phi0=np.radians(30), backend=backend
        ).assemble(u, lin.Mx)
        assert np.max(np.abs(F[:-1] - R_lin)) < 1e-12
    g, _, t = nt.floor_of(u)
    t = t[nt.pts.gauss]  # tan φ at the floor points -> at the Gauss points
    a = (disc.sections.fields_at_gauss(u)[0] + disc.sections.camber).ravel()
    e = section_penetrations(a, t, disc.sections.half_width.ravel(), 1.0, nt.s)
    assert np.max(g - e) < 0


def test_newton_and_outer_fixed_point_agree(ski_a):
    """Two solvers of the same discrete law: the semismooth Newton and the outer fixed
    point on the floor (slow: about 25 outer steps here)."""
    snow = GrooveSnow(1.2e7, 1.2e8)
    disc = discretise(ski_arrays(ski_a), 200, 0.15)
    kw = dict(
        Fz=1200.0, My=0.0, Mx=None, phi0=np.radians(60), warm_u=None, warm_Mx=None, tol=1e-9, max_iter=60
    )
    lin = solve_equilibrium(ski_a, sc.LinearSnow(1.2e7), Fz=1200, edging_angle_deg=60)
    from skicarve.solvers.fem import NewtonResult

    def linear():
        return NewtonResult(lin.u, lin.Mx, True, "", 1, [], [])

    a, post_a = solve_groove(disc, snow, solve_linear=linear, scheme="newton", **kw)
    b, post_b = solve_groove(disc, snow, solve_linear=linear, scheme="fixed-point", **kw)
    assert a.converged and b.converged
    assert post_b.info.outer_iterations > 5
    changes = np.array(post_b.info.floor_changes)
    assert changes[-1] < 1e-9 and np.all(changes[-5:] < changes[-6:-1])  # contracting
    assert np.max(np.abs(a.u[0::4] - b.u[0::4])) < 1e-7
    assert abs(a.Mx - b.Mx) < 1e-3
    # and Newton's last steps above the round-off level (~1e-9 here) are quadratic:
    # measured 4.1e-2, 3.6e-4, 2.9e-8 (scaled norms)
    st = post_a.info.floor_changes
    big = [v for v in st if v > 1e-8][-3:]
    assert st[-1] < 1e-7 and len(big) == 3
    assert big[1] <= 10 * big[0] ** 2 and big[2] <= 10 * big[1] ** 2


def _fd_check(nt, z, rng):
    """|J v - central differences| / |differences| of the full residual, for 3 random v."""
    J = nt.jacobian(z[:-1], z[-1])
    n4 = (z.size - 1) // 4
    out = []
    for _ in range(3):
        v = rng.standard_normal(z.size) * np.append(np.tile([1e-3, 1e-3, 1e-2, 1e-2], n4), 1.0)
        h = 1e-6
        Fp = nt.assemble(z[:-1] + h * v[:-1], z[-1] + h * v[-1], jacobian=False)[0]
        Fm = nt.assemble(z[:-1] - h * v[:-1], z[-1] - h * v[-1], jacobian=False)[0]
        num = (Fp - Fm) / (2 * h)
        out.append((np.linalg.norm(J @ v - num), np.linalg.norm(num), v))
    return out


def _perturbed_groove_state(ski, snow, backend):
    sol = solve_equilibrium(ski, snow, Fz=1200, edging_angle_deg=45, n_elements=80)
    assert sol.converged
    nt = GrooveNewton(
        sol.disc, snow, Fz=1200.0, My=0.0, Mx=None, phi0=np.radians(45), sigma=1.0, backend=backend
    )
    rng = np.random.default_rng(0)
    z = np.append(sol.u, sol.Mx)
    z[:-1] += 1e-5 * rng.standard_normal(sol.u.size) * np.tile([1, 1, 0.1, 0.1], sol.u.size // 4)
    return nt, z, rng


def test_full_jacobian_by_finite_differences(ski_a, backend):
    """J v against central differences of the full (non-local) residual."""
    nt, z, rng = _perturbed_groove_state(ski_a, GrooveSnow(1.2e7, 1.2e8), backend)
    for err, ref, _ in _fd_check(nt, z, rng):
        assert err < 1e-4 * ref


def _station_coupling(nt, u, Mx):
    """The part of the Jacobian that couples points to a floor attained at a geometry
    station (not a Gauss point), dense, and the number of such pairs."""
    g, kk, t = nt.floor_of(u)
    law = GaussFloorSnow(nt.snow, nt.s, nt.sigma, g, nt.mesh.xg.shape, floor_derivative=True)
    nt.disc.problem(law, **nt.kw, backend="numpy").assemble_checked(u, Mx, True)
    station = np.ones(nt.pts.x.size, bool)
    station[nt.pts.gauss] = False
    mask = (kk >= 0) & station[np.maximum(kk, 0)]
    A, B = law.last.df_dg * mask, law.last.dm_dg * mask
    n = nt.n
    W = np.zeros((n, WKL + WKU + 1))
    U, v_idx, v_val = coupling_numpy(kk, A, B, t, nt.w, nt.s, nt.sigma, nt.mesh, W, nt.pts)
    i, o = np.nonzero(W)
    J = np.zeros((n, n + 1))
    J[i, i + o - WKL] = W[i, o]
    V = np.zeros((n, U.shape[1]))
    np.add.at(V, (v_idx, np.arange(U.shape[1])[:, None]), v_val)
    J[:, :n] += U @ V.T
    return J, int(np.count_nonzero((A != 0) | (B != 0)))


def test_jacobian_with_the_floor_at_a_geometry_station(ski_a, backend):
    """At k = 1e8 the shovel's floor comes from the station at the shovel contact point
    (a corner of the geometry, x = 0.754 m), not from a Gauss point: those couplings use
    the station's own Hermite row. J v against central differences (measured error
    1.4-2.2e-9 of |J v|), and the station couplings' share of J v (measured 0.7-2e-5 of
    |J v|) is far above that error: without them the check would fail."""
    nt, z, rng = _perturbed_groove_state(ski_a, GrooveSnow(1e8, 1e9), backend)
    J_st, pairs = _station_coupling(nt, z[:-1], z[-1])
    assert pairs > 50  # measured: 121 (Gauss point, track) pairs, all to x = 0.754 m
    for err, ref, v in _fd_check(nt, z, rng):
        assert err < 1e-7 * ref
        assert np.linalg.norm(J_st @ v) > 1e-6 * ref > 10 * err


@pytest.fixture(scope="module")
def ku_series(ski_a):
    # 400 elements: at k_u = 1000 k the 200-element quadrature misses the global balance
    # by 0.6 % and the result says so (test_large_ku_imbalance_is_reported)
    return {
        r: sc.equilibrium(ski_a, GrooveSnow(1e8, r * 1e8), Fz=1200, edging_angle_deg=45, n_elements=400)
        for r in (10.0, 30.0, 100.0, 300.0)
    }


def test_no_spring_back_limit_converges(ku_series):
    """r(k_u) settles like 1/k_u as k_u grows (each step a factor of 10/3)."""
    r = {q: e.turn_radius for q, e in ku_series.items()}
    assert all(e.converged for e in ku_series.values())
    d1, d2, d3 = r[30] - r[10], r[100] - r[30], r[300] - r[100]
    assert d1 > d2 > d3 > 0
    assert 0.2 < d3 / d2 < 0.45 and d3 < 5e-3 * r[300]  # measured: 0.34, 0.27 %


def test_large_ku_imbalance_is_reported(ski_a):
    e = sc.equilibrium(ski_a, GrooveSnow(1e8, 1e11), Fz=1200, edging_angle_deg=45)
    load = 1200 + ski_a.mass * 9.81
    assert abs(e.force_residual) > 1e-3 * load  # measured: 0.6 %
    assert not e.converged and "global force balance" in e.message


def test_ku_path():
    from skicarve.analyses.groove import ku_path

    assert ku_path(30.0) == [10.0, 30.0]
    p = ku_path(1e4)
    assert p[-1] == 1e4 and len(p) == 7
    assert np.allclose(np.diff(np.log10(p[:-1])), 0.5)


def test_large_ku_is_solved_along_a_path_in_ku(ski_a):
    """At k_u = 1e4 k the solution (by whatever route solve_groove takes: the path in k_u
    when the direct solve from the linear start fails; that logic is tested with a fake
    solver in test_groove_paths.py) is the solution of the same path walked by hand
    through warm starts; the radius grows toward the no-spring-back limit and settles."""
    from skicarve.analyses.equilibrium import solve_equilibrium
    from skicarve.analyses.groove import ku_path

    kw = dict(Fz=1200, edging_angle_deg=45, n_elements=400)
    s4 = solve_equilibrium(ski_a, GrooveSnow(1e8, 1e12), **kw)
    assert s4.converged
    ws, radii = None, []
    for r in ku_path(1e4):
        ws = solve_equilibrium(ski_a, GrooveSnow(1e8, r * 1e8), warm_start=ws, **kw)
        assert ws.converged
        radii.append(ws.turn_radius)
    assert abs(ws.turn_radius - s4.turn_radius) < 1e-9 * s4.turn_radius
    steps = np.diff(radii)
    assert np.all(steps > 0)  # measured: 0.185, 0.090, 0.031, 0.012, 0.0021, 0.0006 m
    assert steps[-1] < 1e-4 * radii[-1] and steps[-1] < 0.01 * steps[0]
    # the full result reports what its own quadrature of the stiff law finds: the
    # post-processing misses the global balance by 0.4 % here (a limit of the
    # Gauss-point floor at large k_u, docs/model.md)
    full = s4.full()
    assert not full.converged and "global force balance" in full.message


def test_schuss_at_large_ku_is_the_solution_of_a_finer_path(ski_a):
    """In schuss at 600 N, k_u = 1e4 k (solve_groove's own route) gives the solution of
    the path walked by hand in steps of 10^0.25."""
    from skicarve.analyses.equilibrium import solve_equilibrium

    kw = dict(Fz=600, edging_angle_deg=0.0)
    s4 = solve_equilibrium(ski_a, GrooveSnow(1e8, 1e12), **kw)
    assert s4.converged
    ws = None
    for q in np.arange(1.0, 4.01, 0.25):
        ws = solve_equilibrium(ski_a, GrooveSnow(1e8, 10.0**q * 1e8), warm_start=ws, **kw)
        assert ws.converged
    assert np.max(np.abs(ws.u - s4.u)) < 1e-7 * np.max(np.abs(s4.u))


def test_own_weight_only(ski_a):
    """Fz = 0 (the ski's own weight, schuss): the linear solution's afterbody lies
    shallower than its shovel, so the groove law's Newton from it finds the afterbody in
    the unloading window, unsupported, and stalls (first step norm 2.2e4); the path in
    k_u from k (the linear law) gets there. Checked independently: the post-processing's
    global balance (the law evaluated afresh at its own points) holds from 400 elements
    on and its miss shrinks with the mesh to 800 el. (measured 0.67, 0.24, 0.012, 0.0007 N
    at 100, 200, 400, 800 el. of a 29 N load, 0.0016 N at 1600; at 200 the result says it
    fails the balance), h(0) settles (steps of 1.1e-5 and 2.2e-6 of h(0) from 400 to 800
    to 1600), and the afterbody rides at the depth of the shovel's deepest point (0.360 mm
    at 800 el., 0.361 mm at 1600; 0.33-0.34 mm before the straight tracks of schuss),
    as the groove law says it must to carry load."""
    from skicarve.model.constants import GRAVITY

    snow = GrooveSnow(1.2e7, 1.2e8)
    load = ski_a.mass * GRAVITY
    kw = dict(Fz=0.0, edging_angle_deg=0.0)
    e = {n: sc.equilibrium(ski_a, snow, n_elements=n, **kw) for n in (200, 400, 800)}
    assert not e[200].converged and "global force balance" in e[200].message
    assert "use more elements" in e[200].message
    assert e[400].converged and e[800].converged
    miss = [abs(e[n].force_residual) for n in (200, 400, 800)]
    assert miss[0] > miss[1] > miss[2] and miss[1] < 1e-3 * load
    h0 = [e[n].deflection_at_binding for n in (400, 800)]
    assert abs(h0[1] - h0[0]) < 3e-5 * abs(h0[1])
    ee, x = e[800].edge_penetration_x, e[800].x
    shovel = np.max(ee[x > 0.5])
    tail = np.max(ee[x < -0.3])
    assert 0.0 < shovel and abs(tail - shovel) < 0.05 * shovel
    lin = sc.equilibrium(ski_a, sc.LinearSnow(1.2e7), n_elements=800, **kw)
    assert np.max(lin.edge_penetration_x[x < -0.3]) < 0.9 * np.max(lin.edge_penetration_x[x > 0.5])


def test_stiff_unloading_balance_miss_says_more_elements(ski_a):
    """User trial 11, D2: a stiff unloading law (k_u = 1000 k) at 200 elements misses the
    global balance where the afterbody leaves its groove over a window g k/k_u wide; the
    message must not say that a smaller k_u does not help (100 k passes) and must end with
    the advice that works: at 1600 elements the same case passes the balance check, which
    evaluates the law afresh at the post-processing's own points."""
    from skicarve.model.constants import GRAVITY

    kw = dict(Fz=1200.0, edging_angle_deg=45.0)
    coarse = sc.equilibrium(ski_a, GrooveSnow(1e8, 1e11), n_elements=200, **kw)
    assert not coarse.converged and "global force balance" in coarse.message
    assert "does not help" not in coarse.message
    assert coarse.message.endswith("use more elements, up to 8-16 times as many)")
    softer = sc.equilibrium(ski_a, GrooveSnow(1e8, 1e10), n_elements=200, **kw)
    fine = sc.equilibrium(ski_a, GrooveSnow(1e8, 1e11), n_elements=1600, **kw)
    for res in (softer, fine):
        assert res.converged
        assert abs(res.force_residual) < 1e-3 * (1200.0 + ski_a.mass * GRAVITY)


def test_afterbody_keeps_the_depth_of_the_most_loaded_part(ski_a, ku_series):
    """VALIDATION.md: with compaction that stays, the afterbody keeps nearly the depth
    of the most loaded part (the Innsbruck sledge experiments)."""
    lin = sc.equilibrium(ski_a, sc.LinearSnow(1e8), Fz=1200, edging_angle_deg=45)

    def afterbody_ratio(e):
        x, ee = e.x, e.edge_penetration_x
        i = int(np.argmax(ee))
        xa = 0.5 * (x[ee > 0][0] + x[i])
        return np.interp(xa, x, ee) / ee[i]

    assert afterbody_ratio(lin) < 0.7
    assert afterbody_ratio(ku_series[10.0]) > 0.9
    assert afterbody_ratio(ku_series[300.0]) > 0.98


def test_rigid_snow_limit_is_howe():
    """k → large, torsion-stiff ski: the edge carves R cos φ."""
    base = sc.builtin_ski("example")
    ski = base.replace(GJ=base.GJ * 1e5 / base.GJ.max())
    e = sc.equilibrium(ski, GrooveSnow(1e10, 3e10), Fz=1200, edging_angle_deg=40, n_elements=400)
    assert e.converged
    howe = ski.sidecut_radius_exact * np.cos(np.radians(40))
    assert abs(e.turn_radius - howe) / howe < 0.02


def test_mesh_convergence_and_balance(ski_a):
    snow = GrooveSnow(1e8, 1e9)
    rr = {}
    for n in (100, 200, 400):
        e = sc.equilibrium(ski_a, snow, Fz=1200, edging_angle_deg=45, n_elements=n)
        assert e.converged
        load = 1200 + ski_a.mass * 9.81
        assert abs(e.force_residual) < 1e-3 * load
        assert abs(e.moment_residual) < 1e-3 * load * 0.5
        assert abs(e.torque_residual) < 1e-3 * load * 0.05
        rr[n] = e.turn_radius
    assert abs(rr[400] - rr[200]) < 0.5 * abs(rr[200] - rr[100]) + 1e-4 * rr[400]
    assert abs(rr[400] - rr[200]) < 5e-3 * rr[400]


def test_mesh_convergence_beyond_200_elements(ski_a):
    """With the geometry stations among the floor points (the corner of the geometry at
    the shovel contact station is where the floor comes from), the groove solution
    converges with the mesh: measured (k_u = 10 k) r = 11.1155664, 11.1155808,
    11.1155473, 11.1155543, 11.1155537, 11.1155527 m on 200 ... 6400 elements (steps of
    at most 3.0e-6 of r from 400 on; 3.3e-4 of r without the stations, the old
    plateau), Mx steps 400 -> 800 -> 1600 of 1.8e-7 and 1.4e-7 of Mx, h(0) of 1.2e-6
    and 1.1e-7 of h(0) (docs/model.md, "mesh convergence")."""
    snow = GrooveSnow(1e8, 1e9)
    kw = dict(Fz=1200, edging_angle_deg=45)
    sols = {n: sc.equilibrium(ski_a, snow, n_elements=n, **kw) for n in (400, 800, 1600)}
    assert all(e.converged for e in sols.values())
    for q, rel in (("turn_radius", 1e-5), ("Mx", 1e-6), ("deflection_at_binding", 1e-5)):
        v = [getattr(sols[n], q) for n in (400, 800, 1600)]
        assert abs(v[1] - v[0]) < rel * abs(v[2]), q
        assert abs(v[2] - v[1]) < rel * abs(v[2]), q
    # the refinement shrinks the step (measured 3.35e-5 m, then 7.0e-6 m)
    r = [sols[n].turn_radius for n in (400, 800, 1600)]
    assert abs(r[2] - r[1]) < 0.5 * abs(r[1] - r[0])


def test_carved_turn_on_the_groove_law(ski_a):
    lin = sc.carved_turn(ski_a, sc.LinearSnow(1e8), mass=80, speed=12, slope_deg=20, traverse_deg=90)
    gr = sc.carved_turn(ski_a, GrooveSnow(1e8), mass=80, speed=12, slope_deg=20, traverse_deg=90)
    assert lin.converged and gr.converged
    assert gr.radius > lin.radius


@pytest.mark.parametrize("ku", [-1.0, float("nan"), float("-inf"), 5e7, 1e15, "x"])
def test_bad_unloading_stiffness(ku):
    with pytest.raises(sc.InputError, match="^unloading_stiffness: "):
        GrooveSnow(1e8, ku)


def test_groove_needs_fem(ski_a):
    with pytest.raises(sc.InputError, match="^method: "):
        sc.equilibrium(ski_a, GrooveSnow(1e8), Fz=1000, edging_angle_deg=30, method="shooting")


@pytest.mark.parametrize("value", ["-1", "nan", "1e6", "-inf"])
def test_cli_bad_unloading_stiffness(value):
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "skicarve",
            "solve",
            "A",
            "--Fz",
            "1000",
            "--edging-angle",
            "30",
            "--law",
            "groove",
            "--k",
            "1e8",
            "--unloading-stiffness",
            value,
        ],
        capture_output=True,
        text=True,
    )
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "--unloading-stiffness" in lines[0]
    assert "Traceback" not in p.stderr


def test_cli_groove_solve():
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "skicarve",
            "solve",
            "A",
            "--Fz",
            "1000",
            "--edging-angle",
            "45",
            "--law",
            "groove",
            "--snow",
            "hard",
        ],
        capture_output=True,
        text=True,
    )
    assert p.returncode == 0, p.stderr
    assert "GrooveSnow" in p.stdout


def _cold_and_linear_start(ski, deg, Fz, monkeypatch=None, cold_max_iter=None):
    """solve_groove cold (no warm start) and from the linear law's solution, with a
    counting ``solve_linear``; returns both results, the cold one's info and the calls."""
    from skicarve.analyses import groove as groove_mod
    from skicarve.solvers.fem import NewtonResult

    if cold_max_iter is not None:
        monkeypatch.setattr(groove_mod, "COLD_MAX_ITER", cold_max_iter)
    lin = solve_equilibrium(ski, sc.LinearSnow(1e8), Fz=Fz, edging_angle_deg=deg)
    calls = []

    def linear():
        calls.append(1)
        return NewtonResult(lin.u, lin.Mx, True, "", lin.iterations, [], [])

    kw = dict(Fz=Fz, My=0.0, Mx=None, phi0=np.radians(deg), tol=1e-7, max_iter=60, solve_linear=linear)
    cold, post = solve_groove(lin.disc, GrooveSnow(1e8), warm_u=None, warm_Mx=None, **kw)
    ref, _ = solve_groove(lin.disc, GrooveSnow(1e8), warm_u=lin.u, warm_Mx=lin.Mx, **kw)
    return cold, ref, post.info, calls, lin


@pytest.mark.parametrize("deg, Fz", [(45.0, 1200.0), (70.0, 2500.0), (15.0, 300.0), (-30.0, 800.0)])
def test_cold_start_is_the_default_start(ski_a, deg, Fz):
    """At k_u = 10 k a cold solve starts from the default start, without the linear law's
    solve, and finds the solution the old start (the linear law's equilibrium) finds."""
    cold, ref, info, calls, _ = _cold_and_linear_start(ski_a, deg, Fz)
    assert cold.converged and ref.converged
    assert not calls and len(info.newton_iterations) == 1
    assert np.max(np.abs(cold.u[0::4] - ref.u[0::4])) < 1e-9  # h [m]
    assert np.max(np.abs(cold.u[2::4] - ref.u[2::4])) < 1e-8  # φ [rad]
    assert abs(cold.Mx - ref.Mx) < 1e-6 * abs(ref.Mx)


def test_a_failed_cold_start_falls_back_to_the_linear_start(ski_a, monkeypatch):
    """Where the default start does not converge (here: forced, one iteration allowed),
    the linear law's solution is the start, and the iterations of all three solves count
    (the cold one's: the linear predictor's iteration and the groove law's one)."""
    cold, ref, info, calls, lin = _cold_and_linear_start(ski_a, 45.0, 1200.0, monkeypatch, 1)
    assert cold.converged and calls == [1]
    assert info.newton_iterations[0] == 2 and len(info.newton_iterations) == 3
    assert cold.iterations == sum(info.newton_iterations)
    assert np.array_equal(cold.u, ref.u) and cold.Mx == ref.Mx
