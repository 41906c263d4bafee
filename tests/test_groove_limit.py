"""The groove law without spring-back, k_u = inf (issue 15, item 1).

The limit law: p = k e where the penetration reaches the floor (e >= g), 0 below it
(the floor contact pressure k g where a section touches the floor from above), solved
by an inexact Newton method (residual of the limit law, Jacobian of the finite law at
k_u = 1e6 k). Independent checks: a brute-force width quadrature of the law, the exact
reductions to the linear law, the sequence of finite-k_u solutions (their own law, their
own solver path) converging to it, global balance, mesh refinement, the turn.
"""

import math
import subprocess
import sys

import numpy as np
import pytest

import skicarve as sc
from skicarve.analyses.equilibrium import solve_equilibrium
from skicarve.analyses.groove import GrooveNewton, ku_path
from skicarve.analyses.groove_laws import gauss_point_reactions
from skicarve.model.groove import GrooveSnow, floor_line_reaction, groove_pressure, track_grid
from skicarve.model.snow import linear_line_reaction
from skicarve.solvers.backend import groove_kernels, kernels

INF = math.inf
KW = dict(Fz=1200, edging_angle_deg=45)


@pytest.fixture(scope="module")
def ski_a():
    return sc.builtin_ski("A")


@pytest.fixture(scope="module")
def sections():
    rng = np.random.default_rng(5)
    n = 40
    return dict(
        w=rng.uniform(0.03, 0.06, n),
        t=rng.uniform(-1.0, 2.0, n),
        a=rng.uniform(-0.05, 0.05, n),
        s=track_grid(0.06, 21),
        G=rng.uniform(-0.05, 0.05, (n, 21)),
    )


def test_inf_is_accepted():
    snow = GrooveSnow(1e8, INF)
    assert snow.ku == INF and snow.unloading_ratio == INF
    assert groove_pressure(1e8, INF, [1e-3, 1e-3, -1e-3], [5e-4, 2e-3, -2e-3]).tolist() == [1e5, 0.0, 0.0]


def test_limit_law_against_a_brute_force_width_quadrature(sections):
    """The exact width integral of p = k e 1[e >= g] (numpy and compiled) against the
    midpoint rule on 200 000 points across each section."""
    d, k = sections, 1e7
    r = floor_line_reaction(k, INF, d["a"], d["t"], d["w"], 1.0, d["s"], d["G"]).reaction
    gk = groove_kernels(kernels("auto")) if kernels("auto") is not None else None
    if gk is not None:
        out = np.empty((9, d["a"].size))
        gk.groove_line_reaction(k, INF, d["a"], d["t"], d["w"], 1.0, 0.0, d["s"], d["G"], -1.0, out)
        assert np.allclose(out[0], r.f, rtol=1e-12, atol=1e-9) and np.allclose(
            out[1], r.m, rtol=1e-12, atol=1e-9
        )
    for q in range(d["a"].size):
        w = d["w"][q]
        n = 200_000
        sq = (np.arange(n) + 0.5) * (2 * w / n)
        e = d["t"][q] * w - d["a"][q] - d["t"][q] * sq
        p = groove_pressure(k, INF, e, np.interp(sq, d["s"], d["G"][q]))
        y = sq - w
        f, m = p.sum() * 2 * w / n, (p * y).sum() * 2 * w / n
        scale = k * 0.05 * 2 * w
        assert abs(r.f[q] - f) < 2e-5 * scale and abs(r.m[q] - m) < 2e-5 * scale * w


def test_limit_law_reduces_to_the_linear_law_and_to_nothing(sections):
    """Floors below the penetration everywhere: the linear law exactly; above: no force."""
    d, k = sections, 1e7
    E = d["t"] * d["w"] - d["a"]
    e_tracks = E[:, None] - d["t"][:, None] * d["s"][None, :]
    below = floor_line_reaction(k, INF, d["a"], d["t"], d["w"], 1.0, d["s"], e_tracks - 1e-3).reaction
    lin = linear_line_reaction(k, d["a"], d["t"], d["w"])
    for f in lin._fields:
        ref = getattr(lin, f)
        assert np.max(np.abs(getattr(below, f) - ref)) <= 1e-12 * np.max(np.abs(ref)) + 1e-18
    above = floor_line_reaction(k, INF, d["a"], d["t"], d["w"], 1.0, d["s"], e_tracks + 1e-3).reaction
    assert np.all(above.f == 0.0) and np.all(above.m == 0.0)


def test_monotone_penetration_gives_the_linear_law_exactly():
    """The stiff flat beam of tests/test_groove.py, whose penetration grows toward the
    tail on every track: k_u = inf is the linear law there too."""
    from helpers import straight_beam

    beam = straight_beam(EI=1e5, GJ=1e5)
    kw = dict(Fz=800.0, My=-120.0, edging_angle_deg=30.0)
    lin = sc.equilibrium(beam, sc.LinearSnow(1e7), **kw)
    gr = sc.equilibrium(beam, GrooveSnow(1e7, INF), **kw)
    assert lin.converged and gr.converged
    assert np.max(np.abs(gr.h - lin.h)) < 1e-10 and np.max(np.abs(gr.phi - lin.phi)) < 1e-10


@pytest.fixture(scope="module")
def limit(ski_a):
    return sc.equilibrium(ski_a, GrooveSnow(1e8, INF), n_elements=400, **KW)


def test_solver_residual_of_the_limit(ski_a, limit):
    """The solver's own residual, summed again: at k_u = inf the post-processing
    interpolates the solver's Gauss-point section resultants (PostGrooveSnow), so its
    global balance is the residual the Newton method drove to zero, not an independent
    check (that is test_balance_by_an_independent_reintegration)."""
    e = limit
    assert e.converged
    load = 1200 + ski_a.mass * 9.81
    assert abs(e.force_residual) < 1e-5 * load  # measured 1.1e-4 N
    assert abs(e.moment_residual) < 1e-5 * load * 0.5
    assert abs(e.torque_residual) < 1e-5 * load * 0.05


def _reintegrate(sol, law, Fz, sub=16, ng=4):
    """The limit law evaluated afresh, independently of the solver's quadrature: on a
    composite Gauss rule (sub pieces of ng points in every element), the deflection and
    torsion from the FE dofs (Hermite), width and camber interpolated from the ski's
    stations, the floor the maximum over those fine points strictly ahead (a finer
    approximation of the continuum's maximum than the solver's Gauss points and
    stations), the width integral exact (floor_line_reaction, checked against a
    brute-force quadrature above). Returns the misses of the force, the moment about the
    binding and the torque against the applied loads, and the total variation of the
    line force f(x) over those points."""
    from skicarve.model import loads as L
    from skicarve.model.groove import NO_FLOOR, section_penetrations
    from skicarve.solvers.mesh import hermite_basis

    disc, u, arr = sol.disc, np.asarray(sol.u), sol.disc.arrays
    nodes = disc.sections.mesh.nodes
    gx, gw = np.polynomial.legendre.leggauss(ng)
    xi = ((np.arange(sub)[:, None] + 0.5 * (gx[None, :] + 1.0)) / sub).ravel()
    le = np.diff(nodes)
    N = hermite_basis(np.broadcast_to(xi, (le.size, xi.size)), le[:, None])[0]
    dof = 4 * np.arange(le.size)[:, None] + np.array([0, 1, 4, 5])[None, :]
    h = np.einsum("epa,ea->ep", N, u[dof]).ravel()
    phi = np.einsum("epa,ea->ep", N, u[dof + 2]).ravel()
    x = (nodes[:-1, None] + le[:, None] * xi[None, :]).ravel()
    wx = (le[:, None] * np.tile(gw / (2.0 * sub), sub)[None, :]).ravel()
    a = h + np.interp(x, arr.x, arr.camber)
    t, w = np.tan(phi), np.interp(x, arr.x, arr.half_width)
    s = track_grid(float(np.max(arr.half_width)), law.n_tracks)
    e = section_penetrations(a, t, w, 1.0, s)
    g = np.vstack([np.maximum.accumulate(e[::-1], axis=0)[::-1][1:], np.full((1, s.size), NO_FLOOR)])
    r = floor_line_reaction(law.k, law.ku, a, t, w, 1.0, s, g).reaction
    b = disc.boot_half_length
    q = r.f - Fz * L.boot_hat(x, b) + L.dead_load(np.interp(x, arr.x, arr.line_density), phi)
    return dict(
        force=float(np.sum(wx * q)),
        moment=float(np.sum(wx * x * q)),
        torque=float(np.sum(wx * (r.m + sol.Mx * L.boot_hat(x, b)))),
        variation=float(np.sum(np.abs(np.diff(r.f)))),
    )


@pytest.fixture(scope="module")
def limits(ski_a):
    return {n: solve_equilibrium(ski_a, GrooveSnow(1e8, INF), n_elements=n, **KW) for n in (200, 400, 800)}


def test_balance_by_an_independent_reintegration(ski_a, limits):
    """The independent balance of k_u = inf: the limit law evaluated afresh on 64 points
    an element with the floor over those points (_reintegrate). On the default law
    (k_u = 10 k) the same re-integration closes the balance to 2e-5 of the load, which
    checks it. On the limit it misses by 88.7, 54.8, 38.6 N (7.2, 4.5, 3.1 % of the load;
    28.5 N at 1600 el.) at 200, 400, 800 elements: a discretisation error, the afresh
    floor being higher than the solver's (less force), that shrinks with the mesh but
    slowly (by 0.62, 0.70, 0.74 a doubling, about h^0.5; torque 2.94, 1.85, 1.31, 0.96
    N m). With the solver's own floor points (the maximum over its Gauss points and
    stations) evaluated between them it misses by 42.4, 24.6, 15.8, 11.2 N (3.4, 2.0,
    1.3, 0.9 %). The cause: the limit law's line force is rough along x (each section's
    line crosses its floor, and where it is nearly parallel to the floor's envelope the
    crossing moves across the width with micrometres of penetration): its total
    variation over the ski is 24 times the default law's on the same rule, grows with a
    finer rule and a finer mesh, and a Gauss rule samples such an integrand with an
    error that falls slowly. docs/model.md says so."""
    load = 1200 + ski_a.mass * 9.81
    default = solve_equilibrium(ski_a, GrooveSnow(1e8, 1e9), n_elements=400, **KW)
    ref = _reintegrate(default, GrooveSnow(1e8, 1e9), 1200.0)
    assert abs(ref["force"]) < 1e-4 * load and abs(ref["torque"]) < 1e-4 * load * 0.05
    miss = {n: _reintegrate(limits[n], GrooveSnow(1e8, INF), 1200.0) for n in (200, 400, 800)}
    f = [miss[n]["force"] for n in (200, 400, 800)]
    m = [abs(miss[n]["torque"]) for n in (200, 400, 800)]
    assert all(v < 0 for v in f)
    assert -f[0] < 0.1 * load and -f[2] < 0.04 * load
    assert -f[1] < 0.8 * -f[0] and -f[2] < 0.8 * -f[1]
    assert m[1] < 0.8 * m[0] and m[2] < 0.8 * m[1] and m[2] < 0.002 * load
    assert miss[400]["variation"] > 10 * ref["variation"]
    finer = _reintegrate(limits[400], GrooveSnow(1e8, INF), 1200.0, sub=64)
    assert finer["variation"] > 1.1 * miss[400]["variation"]


def test_finite_ku_solutions_converge_to_it(ski_a, limit):
    """The finite-k_u solutions (the finite law, solved along the path in k_u from the
    linear start) approach the k_u = inf solution: measured |r(k_u) - r(inf)| = 0.3236,
    0.0480, 0.00446, 0.00177, 0.00033, 0.000042 m at 10 ... 1e6 k (400 elements): about
    (k_u)^-0.8 overall, not a clean power (the rate per decade is 0.09-0.40)."""
    ws, err = None, {}
    for r in ku_path(1e6):
        ws = solve_equilibrium(ski_a, GrooveSnow(1e8, r * 1e8), n_elements=400, warm_start=ws, **KW)
        assert ws.converged
        if abs(math.log10(r) - round(math.log10(r))) < 1e-9:
            err[round(math.log10(r))] = abs(ws.turn_radius - limit.turn_radius)
    e = [err[i] for i in range(1, 7)]
    assert all(b < a for a, b in zip(e, e[1:], strict=False))
    assert e[0] > 0.2 and e[4] < 5e-5 * limit.turn_radius and e[5] < 1e-5 * limit.turn_radius
    assert abs(ws.Mx - limit.Mx) < 1e-5 * abs(limit.Mx)


def test_no_section_lies_on_its_floor(ski_a, limit):
    """The set-valued part of the limit law (p anywhere in [0, k g] where e = g) is where
    a section's penetration coincides with its floor over a track interval; in the
    solution no interval does, so the limit law's single value is the pressure: 0 below
    the floor, k e >= k g on and above it (measured smallest |e - g| over the intervals
    of the contact: far above round-off)."""
    sol = solve_equilibrium(ski_a, GrooveSnow(1e8, INF), n_elements=400, **KW)
    law, disc, u = sol.snow.law, sol.disc, sol.u
    nt = GrooveNewton(disc, law, Fz=1200, My=0.0, Mx=None, phi0=math.radians(45), sigma=1.0)
    g = nt.floor_of(u)[0]
    from skicarve.model.groove import section_penetrations

    a, t = nt.pts.fields(u)
    e = section_penetrations(a, t, nt.w, 1.0, nt.s)[nt.pts.gauss]
    d = np.abs(e - g)
    both = np.maximum(d[:, :-1], d[:, 1:])[(g[:, :-1] > 0) & (e[:, :-1] > 0)]
    assert both.size > 1000 and np.min(both) > 1e-12
    fr = gauss_point_reactions(law, disc, nt.pts, nt.s, u, 1.0)
    # the largest pressure: k times the deepest penetration on or above the floor
    assert fr.p_max.max() <= law.k * np.max(e) * (1 + 1e-12)
    assert limit.max_pressure <= law.k * limit.max_penetration * (1 + 1e-9)


def test_mesh_refinement(ski_a, limits):
    """A bound on the spread, not a convergence order: measured r = 11.44689, 11.43917,
    11.44049, 11.44323 m at 200, 400, 800, 1600 elements, within 7e-4 of r and not
    monotone, where the default law (k_u = 10 k) converges to 1e-6. Not a bug found: the
    limit law's line force is rough along x (test_balance_by_an_independent_reintegration:
    its independent balance misses by 7.2, 4.5, 3.1 % at 200-800 el., shrinking about as
    h^0.5), so the solutions approach the continuum's slowly and the radius wanders at
    that level; the same spread at k_u = 1e6 k (finite) shows it belongs to the limit,
    not to its solver."""
    r = {n: e.turn_radius for n, e in limits.items()}
    assert all(e.converged for e in limits.values())
    assert max(r.values()) - min(r.values()) < 1e-3 * r[400]


def test_carved_turn_without_spring_back(ski_a):
    gr = sc.carved_turn(ski_a, GrooveSnow(1e8), mass=80, speed=12, slope_deg=20, traverse_deg=90)
    gi = sc.carved_turn(ski_a, GrooveSnow(1e8, INF), mass=80, speed=12, slope_deg=20, traverse_deg=90)
    assert gr.converged and gi.converged
    assert gi.radius > gr.radius  # measured 7.794 against 7.134 m


def test_multiple_shooting_is_refused(ski_a):
    with pytest.raises(sc.InputError, match=r"^method: multiple shooting takes a finite unloading stiffness"):
        sc.equilibrium(ski_a, GrooveSnow(1e8, INF), method="multiple-shooting", **KW)


def test_cli_no_spring_back():
    base = [sys.executable, "-m", "skicarve", "solve", "A", "--Fz", "1200", "--edging-angle", "45"]
    base += ["--law", "groove", "--k", "1e8", "--unloading-stiffness", "inf"]
    p = subprocess.run(base, capture_output=True, text=True)
    assert p.returncode == 0 and "turn radius" in p.stdout, p.stderr
    p = subprocess.run(base + ["--method", "multiple-shooting"], capture_output=True, text=True)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1


SCHUSS = dict(Fz=1200, edging_angle_deg=0.0)


@pytest.fixture(scope="module")
def schuss(ski_a):
    """k_u = inf in schuss (ski A, 1200 N, k = 1e8, 200 el.) and the finite law at 1e4,
    1e5 and 1e6 k, each solved cold on its own (its own path in k_u)."""
    finite = {r: solve_equilibrium(ski_a, GrooveSnow(1e8, r * 1e8), **SCHUSS) for r in (1e4, 1e5, 1e6)}
    return solve_equilibrium(ski_a, GrooveSnow(1e8, INF), **SCHUSS), finite


def _h0(sol):
    return float(np.interp(0.0, sol.disc.sections.mesh.nodes, np.asarray(sol.u)[0::4]))


def test_schuss_is_the_limit_of_the_finite_law(ski_a, schuss):
    """In schuss (φ = 0) sections that ride the floor lie on it across the width, where
    the limit law's floor pressure is set-valued (anywhere in [0, k g]) and its
    single-valued residual has no root: the force carried in the unloading window of the
    finite law does not vanish as k_u grows (measured 2.20 % of the load at 1e5 and at 1e6
    k; at 45° it falls about as 1/k_u). The result is then the limit k_u -> inf of the
    finite law, represented by its solution at 1e6 k, and says so. Independent of that
    solve: the finite laws solved cold, each on its own path, converge to it (h(0) moves
    by 1.69e-6 m from 1e4 to 1e5 k and by 9.9e-9 m from 1e5 to 1e6 k; the 1e6 k one is
    the same state to round-off)."""
    from skicarve.analyses.groove import FLAT_FLOOR_RATIO, _FlatFloorWatch, floor_points

    lim, finite = schuss
    assert lim.converged and all(f.converged for f in finite.values())
    m = lim.message
    assert "as the limit k_u -> inf of the finite law" in m and "set-valued" in m and "schuss" in m
    assert lim.snow.info.solved_law.unloading_ratio == pytest.approx(1e6)
    h = {r: _h0(f) for r, f in finite.items()}
    d1, d2 = abs(h[1e5] - h[1e4]), abs(h[1e6] - h[1e5])
    assert 5e-7 < d1 < 5e-6 and d2 < 0.05 * d1 and d2 < 1e-7
    assert abs(_h0(lim) - h[1e6]) < 1e-9
    assert np.max(np.abs(np.asarray(lim.u) - np.asarray(finite[1e6].u))[0::4]) < 1e-8
    watch = _FlatFloorWatch(lim.disc, GrooveSnow(1e8, INF), floor_points(lim.disc), 1.0, 1200.0, True)
    q = {r: watch.share(r, finite[r].u) for r in (1e5, 1e6)}
    assert 0.01 < q[1e6] < 0.05 and q[1e6] > 0.9 * q[1e5] > FLAT_FLOOR_RATIO * q[1e5]


def _check_limit_conditions(lim, least_window: int) -> None:
    """The conditions of the set-valued limit law on a schuss result ``lim`` (solved as
    the limit of the finite law), at the solver's Gauss points with the floor of the
    numpy path (suffix_argmax, not the compiled kernels): on every track the pressure of
    the solved law (1e6 k) is k e where e >= g, 0 where e lies more than k g / k_u below
    the floor, and in between (the unloading window, where the limit's e = g) within
    [0, k g] (the floor contact pressure, the limit's multiplier); the window is no wider
    than k g / k_u = 1e-6 g (a few nm), so the penetrations meet the limit's e = g to
    that width."""
    from skicarve.model.groove import section_penetrations

    law = lim.snow.info.solved_law
    assert law.unloading_ratio == pytest.approx(1e6)
    nt = GrooveNewton(lim.disc, law, Fz=1200, My=0.0, Mx=None, phi0=0.0, sigma=1.0)
    g = nt.floor_of(lim.u)[0]
    a, t = nt.pts.fields(lim.u)
    e = section_penetrations(a, t, nt.w, 1.0, nt.s, nt.wc)[nt.pts.gauss]
    p = groove_pressure(law.k, law.ku, e, g)
    single = groove_pressure(law.k, INF, e, g)
    window = p != single
    assert window.sum() > least_window  # the set-valued part is there
    assert np.all(g[window] - e[window] > 0.0)
    assert np.all(g[window] - e[window] <= law.k * g[window] / law.ku * (1 + 1e-9))
    assert np.all((p[window] > 0.0) & (p[window] <= law.k * g[window] * (1 + 1e-12)))
    assert np.max(law.k * g[window] / law.ku) < 1e-9


def test_schuss_limit_meets_the_limit_conditions(ski_a, schuss):
    """The set-valued limit law's conditions (:func:`_check_limit_conditions`) at 200
    elements (168 point-track pairs in the window)."""
    _check_limit_conditions(schuss[0], 100)


def test_schuss_limit_balance_by_an_independent_reintegration(ski_a, schuss):
    """The result's independent balance (the solved law, 1e6 k, re-integrated on 64 points
    an element with the floor over those points): it misses 3.6 % of the load at 200
    elements and 0.14 % at 800 (-44.2 and -1.70 N), where the post-processing's own
    balance is the solver's (interpolated, as on the limit law). The cause is the turn's
    (test_balance_by_an_independent_reintegration): the floor over the finer points lies
    higher than the solver's, by more than the window's width of nm, so the window's force
    is lost; it shrinks with the mesh, as the message's advice says."""
    lim, _ = schuss
    load = 1200 + ski_a.mass * 9.81
    e200 = lim.full()
    assert e200.converged and abs(e200.force_residual) < 1e-4 * load
    assert -0.05 * load < e200.reintegrated_force_residual < -0.02 * load
    assert "use more elements" in e200.message
    e800 = sc.equilibrium(ski_a, GrooveSnow(1e8, INF), n_elements=800, **SCHUSS)
    assert e800.converged and "as the limit k_u -> inf" in e800.message
    assert abs(e800.reintegrated_force_residual) < 0.005 * load
    assert abs(np.interp(0.0, e800.x, e800.h) - _h0(lim)) < 2e-6  # measured 6.5e-7 m


@pytest.fixture(scope="module")
def schuss_meshes(ski_a):
    """k_u = inf in schuss (ski A, 1200 N, k = 1e8) at 400 and 1600 elements, where the
    path in k_u stalled at 2.05e4 and 2.05e5 k before its failed steps were retried from
    the secant in 1/k_u (groove.ku_secant), and at 800."""
    law = GrooveSnow(1e8, INF)
    return {n: solve_equilibrium(ski_a, law, n_elements=n, **SCHUSS) for n in (400, 800, 1600)}


def test_schuss_limit_converges_at_400_and_1600_elements(ski_a, schuss, schuss_meshes):
    """The schuss limit at 400 and 1600 elements: converged as the limit of the finite law
    (its solution at 1e6 k moves by 1.5e-8 and 4.7e-7 m from 10^5.5 k), meeting the limit
    conditions; mesh convergence over 200/400/800/1600 elements: h(0) -7.63743, -7.63540,
    -7.63808, -7.63855 mm (all within 3.2 µm of 1600's, 800 within 0.5 µm; not monotone:
    the floor's plateau under the afterbody, where the ski lies at one depth over 0.2 m,
    is resolved by the Gauss points that ride it), the contact's length 1.5174, 1.5131,
    1.5141, 1.5141 m, the tip's deflection 1.915, 1.948, 1.945, 1.937 mm; the independent
    re-integration misses 3.6, 1.8, 0.14 and 0.17 % of the load."""
    sols = {200: schuss[0], **schuss_meshes}
    load = 1200 + ski_a.mass * 9.81
    full = {}
    for n, lim in sols.items():
        assert lim.converged, (n, lim.message)
        assert "as the limit k_u -> inf of the finite law" in lim.message
        full[n] = lim.full()
    for n in (400, 1600):
        _check_limit_conditions(sols[n], 100)
    h0 = {n: _h0(lim) for n, lim in sols.items()}
    assert all(abs(h0[n] - h0[1600]) < 4e-6 for n in sols) and abs(h0[800] - h0[1600]) < 1e-6

    def length(e):
        on = e.contact_hi > e.contact_lo
        return float(e.x[on].max() - e.x[on].min())

    lengths = {n: length(e) for n, e in full.items()}
    assert all(abs(v - lengths[1600]) < 5e-3 for v in lengths.values())
    assert abs(lengths[800] - lengths[1600]) < 1e-3
    tip = {n: float(e.h[-1]) for n, e in full.items()}
    assert all(abs(v - tip[1600]) < 4e-5 for v in tip.values()) and abs(tip[800] - tip[1600]) < 1e-5
    miss = {n: e.reintegrated_force_residual for n, e in full.items()}
    assert abs(miss[400]) < 0.025 * load and abs(miss[800]) < 0.005 * load and abs(miss[1600]) < 0.005 * load


def test_schuss_limit_at_400_elements_is_the_limit_of_the_finite_law(ski_a, schuss_meshes):
    """At 400 elements the finite law solved cold at 1e3, 1e4 and 1e5 k (each on its own
    path in k_u; 1e5 k stalled at 2.05e4 k before the secant's retry) approaches the
    limit: |h(0) - h(0)_inf| = 9.06e-6, 1.83e-6, 1.19e-8 m, falling faster than 1/k_u
    over the last decade (the window's offsets, (k g - p)/k_u, reach the 1/k_u regime
    where the loaded points no longer change)."""
    lim = schuss_meshes[400]
    d = {}
    for r in (1e3, 1e4, 1e5):
        f = solve_equilibrium(ski_a, GrooveSnow(1e8, r * 1e8), n_elements=400, **SCHUSS)
        assert f.converged, (r, f.message)
        d[r] = abs(_h0(f) - _h0(lim))
    assert d[1e3] > d[1e4] > d[1e5] and d[1e4] < 0.5 * d[1e3] and d[1e5] < 0.1 * d[1e4]
    assert 2e-6 < d[1e3] < 2e-5 and d[1e5] < 1e-7


def test_cli_schuss_no_spring_back():
    """At the CLI the schuss limit exits 0 and says in one note line what it solved, with
    the re-integration's warning line."""
    base = [sys.executable, "-m", "skicarve", "solve", "A", "--Fz", "1200", "--law", "groove"]
    p = subprocess.run(base + ["--k", "1e8", "--unloading-stiffness", "inf"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    rows = {ln[:30].strip(): ln[30:].strip() for ln in p.stdout.splitlines()[1:]}
    assert rows["deflection h(0)"] == "-7.637 mm" and rows["re-integrated ∫f (64 pt/el.)"] == "-44.2 N"
    lines = p.stderr.strip().splitlines()
    note = "skicarve: note: k_u = inf is the limit k_u -> inf of the finite law here: the finite law's "
    assert len(lines) == 2 and lines[0].startswith(note + "solution at k_u = 1e+06 k, which moved ")
    assert "carries 44.2 N less than the load (3.6% of Fz + the ski's weight)" in lines[1]


def test_result_carries_the_reintegrated_balance(ski_a, limits):
    """A converged k_u = inf result carries the independent re-integration's balance
    (the lead's decision, issue 15 (d)): the library's check is _reintegrate above to
    0.6 N (it adds the stations to the floor's points, which do not matter here: 89.3
    against 88.7 N), its miss (7.3 % at 200 elements, 4.5 % at 400) is in the message of a
    result that still says converged, and a warning is logged; on the finite law the
    field is None (the post-processing's own balance check stands there)."""
    import logging

    from skicarve.analyses.groove_balance import REINTEGRATION_WARN, reintegration_note

    load = 1200 + ski_a.mass * 9.81
    for n, share in ((200, 0.0727), (400, 0.0446)):
        e = limits[n].full()
        assert e.converged
        ref = _reintegrate(limits[n], GrooveSnow(1e8, INF), 1200.0)["force"]
        assert abs(e.reintegrated_force_residual - ref) < 1e-3 * load
        assert abs(-e.reintegrated_force_residual / load - share) < 0.001
        assert "re-integrated independently" in e.message and "use more elements" in e.message
        assert f"{-e.reintegrated_force_residual / load:.1%}" in e.message
    default = sc.equilibrium(ski_a, GrooveSnow(1e8, 1e9), **KW)
    assert default.converged and default.reintegrated_force_residual is None
    assert "re-integrated" not in default.message
    # the threshold: 1 % of the load, either sign
    assert reintegration_note(-0.99 * REINTEGRATION_WARN * load, 1200.0, ski_a.mass) is None
    assert reintegration_note(1.01 * REINTEGRATION_WARN * load, 1200.0, ski_a.mass) is not None
    assert reintegration_note(None, 1200.0, ski_a.mass) is None
    logger = logging.getLogger("skicarve.analyses.solved")
    seen = []
    handler = logging.Handler()
    handler.emit = lambda rec: seen.append(rec.getMessage())  # type: ignore[method-assign]
    logger.addHandler(handler)
    try:
        e = sc.equilibrium(ski_a, GrooveSnow(1e8, INF), n_elements=200, **KW)
        assert e.converged
    finally:
        logger.removeHandler(handler)
    assert any("than the load" in m for m in seen)


def test_reintegration_closes_the_finite_law():
    """The re-integration is a sound check: on the default law (k_u = 10 k) it closes the
    balance to 1e-4 of the load at 45° and to the post-processing's tolerance (1e-3) in
    schuss (the straight tracks; measured 0.027 N and 0.41 N, 3.3e-4, at 400 elements).
    Without the stations among its floor points it would miss a corner maximum of the
    penetration by a first-order error: under the ski's weight alone on hard snow in
    schuss it found 2.0 N of 29 N (6.8 %) at 400 elements and 1.8 N at 1600, against
    0.23 and 0.040 N with them (the post-processing: 0.27 and 0.032 N)."""
    from skicarve.analyses.groove_balance import reintegrated_force_residual
    from skicarve.model.groove import track_layout

    ski = sc.builtin_ski("A")
    law = GrooveSnow(1e8, 1e9)
    load = 1200 + ski.mass * 9.81
    for phi, tol in ((45.0, 1e-4), (0.0, 1e-3)):
        sol = solve_equilibrium(ski, law, Fz=1200, edging_angle_deg=phi, n_elements=400)
        assert sol.converged
        s, wc = track_layout(float(np.max(sol.disc.arrays.half_width)), law.n_tracks, phi == 0.0)
        miss = reintegrated_force_residual(sol.disc, law, sol.u, Fz=1200.0, sigma=1.0, s=s, wc=wc)
        assert abs(miss) < tol * load


def test_cli_warns_of_the_reintegrated_balance():
    """At the CLI a converged k_u = inf solve prints one warning line naming the miss and
    suggesting more elements (exit 0); the finite law prints none."""
    base = [sys.executable, "-m", "skicarve", "solve", "A", "--Fz", "1200", "--edging-angle", "45"]
    base += ["--law", "groove", "--k", "1e8"]
    p = subprocess.run(base + ["--unloading-stiffness", "inf"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    lines = [ln for ln in p.stderr.splitlines() if ln.startswith("skicarve: warning:")]
    assert len(lines) == 1 and "carries 89.3 N less than the load (7.3% of Fz + the ski's weight)" in lines[0]
    assert "--n-elements; now 200" in lines[0]
    p = subprocess.run(base, capture_output=True, text=True)
    assert p.returncode == 0 and "warning" not in p.stderr


@pytest.mark.parametrize("free", [True, False], ids=["edging-angle-given", "Mx-given"])
def test_next_step_norm_is_below_tol_at_a_solution_and_undoes_a_shift(free):
    """The a-posteriori check of the k_u path (groove._next_step_norm) on the real solver:
    at a converged solution the next Newton step is below the solve's tolerance; from the
    solution with every node's h shifted by 1 µm it is the shift (Newton's step from x* + δ
    is -δ to first order), in the problem's scaled norm."""
    import skicarve.analyses.groove as G
    from skicarve.analyses.drivers import initial_guess
    from skicarve.analyses.equilibrium import ski_arrays
    from skicarve.analyses.groove_start import solve_from_cold
    from skicarve.solvers.discretisation import discretise
    from skicarve.solvers.fem import NewtonResult

    disc = discretise(ski_arrays(sc.builtin_ski("A")), 200)
    phi0 = np.radians(45.0)
    nt = GrooveNewton(disc, GrooveSnow(1e8), Fz=1200.0, My=0.0, Mx=None, phi0=phi0, sigma=1.0)
    u0, M0 = initial_guess(disc, sc.LinearSnow(1e8), Fz=1200.0, Mx=None, phi0=phi0)
    res = solve_from_cold(nt, u0, M0, tol=1e-7, max_iter=30)
    assert res.converged
    if not free:
        nt = GrooveNewton(disc, GrooveSnow(1e8), Fz=1200.0, My=0.0, Mx=res.Mx, phi0=None, sigma=1.0)
    assert nt.free is free
    assert G._next_step_norm(nt, res) <= 1e-7
    shifted = NewtonResult(res.u.copy(), res.Mx, True, "", 0, [], [], False)
    shifted.u[0::4] += 1e-6
    expected = 1e-6 * float(np.max(nt.inv_scale[0::4]))
    assert G._next_step_norm(nt, shifted) == pytest.approx(expected, rel=0.02)
