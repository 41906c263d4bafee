"""The groove law in schuss (issue 15 (b)): straight-running tracks, left/right symmetry.

At edging 0 the ski runs straight and every point of the base follows the line of
constant y, so the floor is the issue's literal ``g(x, y) = max_{x' > x} e(x', y)``
(skicarve.model.groove.track_layout: ``s = w_max + σ y`` on every section, on a grid
symmetric in y). Independent checks: the mirror image (σ = ±1 and y -> -y give the
same law), the literal floor by brute force, the reduction to the linear law where e
grows toward the tail, the compiled kernels against numpy, Mx = 0 to round-off and a
mirror-symmetric pressure field on skis A and B, and FE against multiple shooting.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import skicarve as sc
from skicarve.analyses.equilibrium import solve_equilibrium
from skicarve.analyses.groove import GrooveNewton, floor_points
from skicarve.model.groove import (
    GrooveSnow,
    floor_line_reaction,
    groove_pressure,
    running_floor,
    section_penetrations,
    straight_running,
    track_centre,
    track_layout,
)
from skicarve.model.snow import linear_line_reaction
from skicarve.solvers.backend import groove_kernels, kernels

W_MAX = 0.06
K, KU = 1e8, 1e9


@pytest.fixture(scope="module")
def sections():
    """60 sections of a ski with sidecut (narrower than W_MAX), random fields and floors
    on the schuss tracks."""
    rng = np.random.default_rng(7)
    n = 60
    s, wc = track_layout(W_MAX, 21, straight=True)
    return dict(
        w=rng.uniform(0.035, W_MAX, n),
        t=rng.uniform(-0.3, 0.3, n),
        a=rng.uniform(-0.01, 0.002, n),
        s=s,
        wc=wc,
        G=rng.uniform(-0.005, 0.01, (n, s.size)),
    )


def test_layout():
    s, wc = track_layout(W_MAX, 41, straight=True)
    assert wc == W_MAX and s[0] == 0.0 and s[-1] == 2 * W_MAX
    assert np.max(np.abs(s + s[::-1] - 2 * W_MAX)) < 1e-17  # symmetric about the axis
    assert np.all(np.diff(s) > 0)
    s_c, wc_c = track_layout(W_MAX, 41)
    assert wc_c == 0.0 and s_c[0] == 0.0 and s_c[-1] == pytest.approx(2 * W_MAX)
    assert np.array_equal(track_centre(np.array([0.03, 0.06]), W_MAX), [W_MAX, W_MAX])
    assert straight_running(0.0, None) and straight_running(None, 0.0)
    assert not straight_running(1e-9, None) and not straight_running(None, 0.5)
    assert not straight_running(math.radians(-2.0), None)


def test_penetration_is_that_of_the_point_on_its_line(sections):
    """On the schuss tracks the penetration at track s is e(x, y) = -(a + t y) at y =
    σ (s - w_max), whatever σ; beside the section (|y| > w) there is none."""
    d = sections
    for sigma in (1.0, -1.0):
        e = section_penetrations(d["a"], d["t"], d["w"], sigma, d["s"], d["wc"])
        y = sigma * (d["s"] - W_MAX)
        ref = -(d["a"][:, None] + d["t"][:, None] * y[None, :])
        on = np.abs(y)[None, :] <= d["w"][:, None]
        assert np.max(np.abs(np.where(on, e - ref, 0.0))) < 1e-17
        assert np.all(e[~on] == -1.0)


def test_mirror_image(sections):
    """σ -> -σ on the symmetric grid is y -> -y: with t -> -t and the floor mirrored
    (column j -> m - 1 - j) the force is the same and the moment changes sign."""
    d = sections
    r = floor_line_reaction(K, KU, d["a"], d["t"], d["w"], 1.0, d["s"], d["G"], wc=d["wc"]).reaction
    mirror = floor_line_reaction(
        K, KU, d["a"], -d["t"], d["w"], -1.0, d["s"], d["G"], wc=d["wc"]
    ).reaction  # the same tracks, counted from the other side: the floor is the same array
    scale = K * 0.01 * 0.12
    assert np.max(np.abs(r.f - mirror.f)) < 1e-12 * scale
    assert np.max(np.abs(r.m + mirror.m)) < 1e-12 * scale * W_MAX
    flipped = floor_line_reaction(
        K, KU, d["a"], -d["t"], d["w"], 1.0, d["s"], d["G"][:, ::-1], wc=d["wc"]
    ).reaction  # the mirrored state on the same side: the floor mirrored
    assert np.max(np.abs(r.f - flipped.f)) < 1e-9 * scale
    assert np.max(np.abs(r.m + flipped.m)) < 1e-9 * scale * W_MAX


def test_line_reaction_against_brute_force_quadrature(sections):
    """The exact piecewise integration on the schuss tracks against 2e5-point trapezoid
    sums over the section's width, the floor interpolated on the tracks at s = w_max + y."""
    d = sections
    r = floor_line_reaction(K, KU, d["a"], d["t"], d["w"], 1.0, d["s"], d["G"], wc=d["wc"]).reaction
    u = np.linspace(-1.0, 1.0, 200001)
    for q in range(d["a"].size):
        y = d["w"][q] * u
        e = -(d["a"][q] + d["t"][q] * y)
        p = groove_pressure(K, KU, e, np.interp(W_MAX + y, d["s"], d["G"][q]))
        f, m = np.trapezoid(p, y), np.trapezoid(p * y, y)
        scale = K * 0.01 * 0.12
        assert abs(f - r.f[q]) < 1e-6 * scale
        assert abs(m - r.m[q]) < 1e-6 * scale * W_MAX


def test_line_reaction_derivatives_by_finite_differences(sections):
    d = sections
    h = 1e-8
    args = (d["a"], d["t"], d["w"], 1.0, d["s"], d["G"])
    R = floor_line_reaction(K, KU, *args, floor_derivative=True, wc=d["wc"])

    def at(a=d["a"], t=d["t"], G=d["G"]):
        return floor_line_reaction(K, KU, a, t, d["w"], 1.0, d["s"], G, wc=d["wc"]).reaction

    pairs = [
        ((at(a=d["a"] + h).f - at(a=d["a"] - h).f) / (2 * h), R.reaction.df_da),
        ((at(t=d["t"] + h).m - at(t=d["t"] - h).m) / (2 * h), R.reaction.dm_dt),
        ((at(t=d["t"] + h).f - at(t=d["t"] - h).f) / (2 * h), R.reaction.df_dt),
    ]
    for j in (0, 4, 10, 17, 20):
        Gp, Gm = d["G"].copy(), d["G"].copy()
        Gp[:, j] += h
        Gm[:, j] -= h
        pairs.append(((at(G=Gp).f - at(G=Gm).f) / (2 * h), R.df_dg[:, j]))
        pairs.append(((at(G=Gp).m - at(G=Gm).m) / (2 * h), R.dm_dg[:, j]))
    for num, ana in pairs:
        err = np.abs(num - ana) / (np.max(np.abs(ana)) + 1e-30)
        assert np.median(err) < 1e-6 and np.max(err) < 1e-3


def test_monotone_penetration_is_the_linear_law(sections):
    """Sections sorted so that every line of constant y sinks deeper toward the tail
    (a grows toward the tip, t a constant): the floor from the sections ahead never exceeds e,
    and the groove law is the linear law exactly, also on sections narrower than those
    ahead (the tail behind the waist)."""
    d = sections
    n = d["a"].size
    a = np.linspace(-0.004, -0.001, n)  # row 0 is the tail: the deepest
    t = np.full(n, 0.02)
    e = section_penetrations(a, t, d["w"], 1.0, d["s"], d["wc"])
    g = running_floor(e)
    lin = linear_line_reaction(K, a, t, d["w"])
    r = floor_line_reaction(K, KU, a, t, d["w"], 1.0, d["s"], g, wc=d["wc"]).reaction
    for f in lin._fields:
        ref = getattr(lin, f)
        assert np.max(np.abs(getattr(r, f) - ref)) <= 1e-13 * np.max(np.abs(ref)) + 1e-18


@pytest.mark.skipif(kernels("auto") is None, reason="needs numba")
def test_compiled_section_agrees_with_numpy(sections):
    """groove_line_reaction on the schuss tracks against floor_line_reaction, to
    round-off, for σ = ±1, k_u finite and inf, with and without a level."""
    d = sections
    gk = groove_kernels(kernels("numba"))
    n = d["a"].size
    for sigma in (1.0, -1.0):
        for ku in (KU, math.inf):
            ref = floor_line_reaction(K, ku, d["a"], d["t"], d["w"], sigma, d["s"], d["G"], 5e4, wc=d["wc"])
            out = np.empty((9, n))
            gk.groove_line_reaction(K, ku, d["a"], d["t"], d["w"], sigma, d["wc"], d["s"], d["G"], 5e4, out)
            rows = [*ref.reaction, ref.p_max, ref.width_above]
            for name, r, o in zip([*ref.reaction._fields, "p_max", "width_above"], rows, out, strict=True):
                assert np.max(np.abs(o - r)) <= 1e-12 * (np.max(np.abs(r)) + 1e-300), name
            assert np.count_nonzero(ref.reaction.f) > 20  # the sample touches


def test_floor_is_the_literal_maximum_along_lines_of_constant_y():
    """The floor the FE Newton takes at its Gauss points (the maximum over the floor
    points ahead on the schuss tracks) against a brute-force maximum of e(x', y) = -(a +
    t y) over the floor points x' > x that reach y (|y| <= w(x'))."""
    ski = sc.builtin_ski("A")
    res = solve_equilibrium(ski, GrooveSnow(K, KU), Fz=1200.0, edging_angle_deg=0.0, n_elements=100)
    disc, u = res.disc, res.u
    nt = GrooveNewton(
        disc, GrooveSnow(K, KU), Fz=1200.0, My=0.0, Mx=None, phi0=0.0, sigma=1.0, backend="numpy"
    )
    g, _, _ = nt.floor_of(u)
    pts = floor_points(disc)
    a, t = pts.fields(u)
    y = nt.s - nt.wc
    e = -(a[:, None] + t[:, None] * y[None, :])
    e = np.where(np.abs(y)[None, :] <= pts.half_width[:, None] * (1 + 1e-12), e, -1.0)
    for i in range(0, pts.gauss.size, 7):
        row = pts.gauss[i]
        ref = np.max(e[row + 1 :], axis=0) if row + 1 < e.shape[0] else np.full(y.size, -1.0)
        assert np.max(np.abs(g[i] - ref)) < 1e-15


def _groove(preset: str) -> GrooveSnow:
    """The groove law on a snow preset (as ``--law groove --snow PRESET``)."""
    p = sc.snow_preset(preset)
    return GrooveSnow(p.k, yield_pressure=p.yield_pressure, shear_strength=p.shear_strength)


@pytest.fixture(scope="module")
def schuss():
    out = {}
    for name in ("A", "B"):
        ski = sc.builtin_ski(name)
        for snow in ("medium", "hard"):
            law = _groove(snow)
            out[name, snow] = sc.equilibrium(ski, law, Fz=1200.0, edging_angle_deg=0.0)
    return out


@pytest.mark.parametrize("name", ["A", "B"])
@pytest.mark.parametrize("snow", ["medium", "hard"])
def test_schuss_has_no_edging_moment(schuss, name, snow):
    """Mx = 0 and φ = 0 to round-off (before the straight tracks: Mx = -1.0 N m on
    medium and -0.63 N m on hard on ski A); the pressure field is its own mirror image
    (the width grid is symmetric), and so is the torque residual: zero."""
    e = schuss[name, snow]
    assert e.converged, e.message
    assert abs(e.Mx) < 1e-9
    assert np.max(np.abs(e.phi)) < 1e-12
    p = e.pressure
    assert np.max(np.abs(p - p[:, ::-1])) <= 1e-9 * e.max_pressure
    assert np.max(np.abs(e.y + e.y[:, ::-1])) < 1e-15
    assert abs(e.torque_residual) < 1e-9


def test_mx_zero_given_is_the_schuss(schuss):
    """With the edging free and Mx = 0 given the ski stays flat: the same solution."""
    ski = sc.builtin_ski("A")
    free = sc.equilibrium(ski, _groove("medium"), Fz=1200.0, Mx=0.0)
    ref = schuss["A", "medium"]
    assert free.converged, free.message
    assert np.max(np.abs(free.h - ref.h)) < 1e-12 and np.max(np.abs(free.phi)) < 1e-12


def test_small_edging_mirror_images():
    """±2° are exact mirror images (the carve's tracks from the loaded edge)."""
    ski = sc.builtin_ski("A")
    law = _groove("medium")
    p, m = (sc.equilibrium(ski, law, Fz=1200.0, edging_angle_deg=d) for d in (2.0, -2.0))
    assert p.converged and m.converged
    assert abs(p.Mx + m.Mx) < 1e-9 * abs(p.Mx)
    assert np.max(np.abs(p.h - m.h)) < 1e-12
    assert np.max(np.abs(p.pressure - m.pressure[:, ::-1])) < 1e-9 * p.max_pressure


@pytest.mark.skipif(kernels("auto") is None, reason="the groove shooting needs numba")
def test_fe_against_multiple_shooting_in_schuss():
    """FE and multiple shooting (integrated from the shovel with the floors on the same
    straight tracks) agree in schuss: Mx = 0 and φ = 0 in both (before: FE -1.016, the
    shooting -1.130 N m), h(0) to 5e-6, the contact area to 1 % and the largest
    pressure to 1e-3. Measured (ski A, 1200 N, k = 1e8, k_u = 10 k), session 11, after
    the shooting's floor on the outermost tracks was fixed: h(0) 9.7e-7 and 5.3e-7 off
    at 800 and 1600 elements, contact 0.044954 against 0.044943 m² (0.02 %), p_max
    61332.6 against 61331.8 Pa (1.3e-5); the shooting's balance miss 0.029 N of 1229 N
    (before the fix 0.98 N, which set a gap of 2.2e-6 in h(0) and 0.27 % in contact)."""
    ski = sc.builtin_ski("A")
    law = GrooveSnow(K, KU)
    kw = dict(Fz=1200.0, edging_angle_deg=0.0)
    ms = sc.equilibrium(ski, law, method="multiple-shooting", rtol=1e-9, n_elements=400, **kw)
    assert ms.converged, ms.message
    assert abs(ms.Mx) < 1e-9 and np.max(np.abs(ms.phi)) < 1e-12
    fe = {n: sc.equilibrium(ski, law, n_elements=n, **kw) for n in (800, 1600)}
    assert all(v.converged for v in fe.values())
    h0 = ms.deflection_at_binding
    assert abs(fe[1600].deflection_at_binding - fe[800].deflection_at_binding) < 1e-6 * abs(h0)
    assert abs(fe[1600].deflection_at_binding - h0) < 5e-6 * abs(h0)
    assert abs(fe[1600].contact_area - ms.contact_area) < 1e-2 * ms.contact_area
    assert abs(fe[1600].max_pressure - ms.max_pressure) < 1e-3 * ms.max_pressure


def _fine_balance(sol, law, Fz, sub=16, ng=4):
    """Per element, the solver's own law (its floor: the maximum over its floor points
    strictly ahead) on its converged state integrated by a composite Gauss rule of
    ``sub x ng`` points, minus the load there: independent of the solver's Gauss rule,
    which sums the same integrand to exactly the load."""
    from skicarve.analyses.groove_balance import _dofs_at, composite_rule
    from skicarve.analyses.groove_laws import floor_table
    from skicarve.model import loads as L

    disc, arr = sol.disc, sol.disc.arrays
    s, wc = track_layout(float(np.max(arr.half_width)), law.n_tracks, True)
    table = floor_table(floor_points(disc), s, sol.u, 1.0, wc, "numpy")
    nodes = disc.sections.mesh.nodes
    x, wx = composite_rule(nodes, sub, ng)
    h, phi = _dofs_at(nodes, sol.u, x)
    a = h + np.interp(x, arr.x, arr.camber)
    w = np.interp(x, arr.x, arr.half_width)
    f = floor_line_reaction(law.k, law.ku, a, np.tan(phi), w, 1.0, s, table.at(x), wc=wc).reaction.f
    dead = L.dead_load(np.interp(x, arr.x, arr.line_density), phi)
    q = f - Fz * L.boot_hat(x, disc.boot_half_length) + dead
    return (wx * q).reshape(nodes.size - 1, -1).sum(axis=1), nodes


def test_light_load_balance_miss_is_the_corner_peaks():
    """User trial D3: ``solve A --Fz 0 --law groove --snow medium`` fails the balance
    check at 200 elements. The cause, checked independently of the solver's Gauss rule:
    integrated on 64 points an element, the solver's own law on its own converged state
    misses the 29 N load by more than the check's tolerance (so the discrete solution,
    not the check, is off), and nearly all of that miss lies in the elements at
    the ends of the running length (within 2 mm of the stations where the camber has its
    minima: corners of the piecewise-linear profile, where the pressure has a peak a
    millimetre wide or less that the elements' Gauss points miss). Measured: 0.251 N,
    95 % of it in those three elements. The result says so and to use more elements,
    which is true: at 1600 elements the check passes."""
    from skicarve.analyses.solved import BALANCE_TOL
    from skicarve.model.constants import GRAVITY

    ski = sc.builtin_ski("A")
    law = sc.snow_preset("medium", law="groove")
    load = ski.mass * GRAVITY
    sol = solve_equilibrium(ski, law, Fz=0.0, edging_angle_deg=0.0, n_elements=200)
    assert sol.converged  # by the solver's own rule
    miss, nodes = _fine_balance(sol, law, 0.0)
    ng = sol.disc.sections.mesh.n_gauss
    plain = _fine_balance(sol, law, 0.0, sub=1, ng=ng)[0]  # the solver's rule, by this code
    assert abs(plain.sum()) < 1e-9 * load  # (what the Newton method drove to zero)
    assert abs(miss.sum()) > BALANCE_TOL * load
    miss = miss - plain  # the quadrature error, element by element
    arr = sol.disc.arrays
    x, c = np.asarray(arr.x), np.asarray(arr.camber)
    ends = [x[x < 0][np.argmin(c[x < 0])], x[x > 0][np.argmin(c[x > 0])]]
    near = np.zeros(miss.size, bool)  # the elements within 2 mm of those stations
    for xe in ends:
        near |= (nodes[1:] > xe - 2e-3) & (nodes[:-1] < xe + 2e-3)
    holding = np.flatnonzero(near)
    assert 2 <= holding.size <= 4
    assert abs(miss[holding].sum() - miss.sum()) < 0.1 * abs(miss.sum())
    eq = sol.full()
    assert not eq.converged and "global force balance" in eq.message
    assert "corners of the ski's profile" in eq.message and "use more elements" in eq.message
    fine = sc.equilibrium(ski, law, Fz=0.0, edging_angle_deg=0.0, n_elements=1600)
    assert fine.converged, fine.message


@pytest.mark.skipif(kernels("auto") is None, reason="the groove shooting needs numba")
def test_shooting_floor_is_the_literal_running_maximum():
    """The floors the shooting's integrator leaves (integrated past the shovel's widest
    station from the solution's state 16 mm ahead of it) against the literal
    ``max_{x' > x} e(x', y)`` over the stations ahead that reach the track, by brute
    force on its own dense output (20 001 points and every break). In schuss the
    outermost tracks (``y = ±w_max``) lie on the ski at the widest station only; the
    integrator decided a track's presence on the piece after a break and left them at
    NO_FLOOR (-1 m), so that the outer strip of every section near the shovel was fresh
    snow under the interpolated floor: the shooting then missed the balance by ~1 N and
    h(0) by up to 8e-5 of the FE's (next test)."""
    from skicarve.model.groove import NO_FLOOR
    from skicarve.solvers.shooting_groove import GrooveShootingProblem

    ski = sc.builtin_ski("A")
    law = GrooveSnow(1e8, 1e9)
    kw = dict(Fz=600.0, edging_angle_deg=0.0, n_elements=400)
    eq = sc.equilibrium(ski, law, method="multiple-shooting", **kw)
    assert eq.converged, eq.message
    disc = solve_equilibrium(ski, law, **kw).disc
    arr = disc.arrays
    prob = GrooveShootingProblem(
        arr, law, Fz=600.0, My=0.0, boot_half_length=disc.boot_half_length, sigma=1.0, straight=True
    )
    x0, x1 = 0.77, 0.72  # the widest station (0.7542) between them; the solution's state at x0
    y0 = np.array([np.interp(x0, eq.x, f) for f in (eq.h, eq.psi, eq.M, eq.Q, eq.phi, eq.N)])
    brk = prob.breaks[(prob.breaks < x0) & (prob.breaks > x1)]
    xe = np.unique(np.concatenate([np.linspace(x0, x1, 20_001), brk]))[::-1]
    G_in = np.full(prob.s.size, NO_FLOOR)
    _, _, G, _, ok, ys = prob.integrate(x0, x1, y0, 0.0, G_in, sens=False, t_eval=xe)
    assert ok
    a = ys[:, 0] + np.interp(xe, arr.x, arr.camber)
    w = np.interp(xe, arr.x, arr.half_width)
    e = section_penetrations(a, np.tan(ys[:, 4]), w, 1.0, prob.s, prob.wc)  # NO_FLOOR off the ski
    literal = np.max(e, axis=0)
    assert literal[0] > 0.0 and literal[-1] > 0.0  # the outermost tracks touch, at the widest station
    assert np.max(np.abs(G - literal)) < 1e-9 * np.max(np.abs(literal))


@pytest.mark.skipif(kernels("auto") is None, reason="the groove shooting needs numba")
def test_hard_snow_light_load_fe_and_shooting_agree():
    """Groove schuss at k = 3e8, 600 N (issue 15 (b): "does not converge" on skis A and
    B). Both methods failed the balance check: the FE at 200 elements by its Gauss rule
    at the corners of the profile (test_light_load_balance_miss_is_the_corner_peaks; it
    passes from 800 elements), the shooting by its floor on the outermost tracks
    (test_shooting_floor_is_the_literal_running_maximum: -1.64 N, h(0) 1.4e-4 off the
    FE's). Now the shooting balances and agrees with FE at 1600 elements: h(0) to 3e-6
    (measured 1.0e-6), the largest pressure to 1e-3 (5e-5) and the contact area to 1 %
    (0.1 %)."""
    ski = sc.builtin_ski("A")
    law = GrooveSnow(3e8, 3e9)
    kw = dict(Fz=600.0, edging_angle_deg=0.0)
    ms = sc.equilibrium(ski, law, method="multiple-shooting", n_elements=400, **kw)
    assert ms.converged, ms.message
    fe = sc.equilibrium(ski, law, n_elements=1600, **kw)
    assert fe.converged, fe.message
    h0 = ms.deflection_at_binding
    assert abs(fe.deflection_at_binding - h0) < 3e-6 * abs(h0)
    assert abs(fe.max_pressure - ms.max_pressure) < 1e-3 * ms.max_pressure
    assert abs(fe.contact_area - ms.contact_area) < 1e-2 * ms.contact_area


def _shooting_problem(ski, law, rtol):
    from skicarve.analyses.equilibrium import ski_arrays
    from skicarve.model.loads import DEFAULT_BOOT_HALF_LENGTH
    from skicarve.solvers.shooting_groove import GrooveShootingProblem

    kw = dict(Fz=1200.0, My=0.0, boot_half_length=DEFAULT_BOOT_HALF_LENGTH, sigma=1.0, straight=True)
    return GrooveShootingProblem(ski_arrays(ski), law, rtol=rtol, **kw)


def test_multiple_shooting_in_schuss_at_rtol_1e_11():
    """At rtol 1e-11 a flat section meets a flat floor in schuss (ski A, 1200 N, k = 1e8,
    k_u = 10 k: every track crosses the edge of its unloading window at x = 0.276194 at
    once), where the sensitivities' right side jumps by k_u times the width and the step
    size underflowed on the first integration. Such a segment is integrated again with
    the state alone under the error control (GrooveShootingProblem.integrate). Checked:
    the solve converges (measured 21 iterations, 16 of its segment integrations retried);
    h(0) equals the solve at rtol 1e-10 to 1e-12 m (measured: the same to 1e-15) and FE
    at 1600 elements to 1e-6 m (measured 5.3e-7 at rtol 1e-9, session 11). Segment by
    segment from the shovel, from the solve's start (the linear law's FE states at the
    nodes, floors chained): the segment 0.353 -> 0.294 m is retried, and its state equals
    the state integrated without sensitivities (the state alone under the error control,
    no retry) to 1e-12 of the state's scale (measured: bit for bit) and the state at rtol
    1e-12 to 1e-8 (measured 1.5e-9)."""
    from skicarve.model.groove import NO_FLOOR
    from skicarve.solvers.shooting_problem import STATE_SCALE

    ski = sc.builtin_ski("A")
    law = GrooveSnow(K, KU)
    kw = dict(Fz=1200.0, edging_angle_deg=0.0, method="multiple-shooting")
    ms = {r: sc.equilibrium(ski, law, rtol=r, **kw) for r in (1e-11, 1e-10)}
    assert all(e.converged for e in ms.values()), ms[1e-11].message
    h0 = ms[1e-11].deflection_at_binding
    assert abs(h0 - ms[1e-10].deflection_at_binding) < 1e-12
    fe = sc.equilibrium(ski, law, Fz=1200.0, edging_angle_deg=0.0, n_elements=1600)
    assert fe.converged and abs(fe.deflection_at_binding - h0) < 1e-6
    e = sc.equilibrium(ski, sc.LinearSnow(K), Fz=1200.0, edging_angle_deg=0.0)
    prob, fine = _shooting_problem(ski, law, 1e-11), _shooting_problem(ski, law, 1e-12)
    nodes = prob.nodes()
    Y = np.column_stack([np.interp(nodes, e.x, f) for f in (e.h, e.psi, e.M, e.Q, e.phi, e.N)])
    G = np.full(prob.s.size, NO_FLOOR)
    retried = []
    for j in range(nodes.size - 2, -1, -1):
        before = prob.state_only_segments
        y1, S, G_out, _, ok, _ = prob.integrate(nodes[j + 1], nodes[j], Y[j + 1], 0.0, G)
        z1, _, _, _, ok_plain, _ = prob.integrate(nodes[j + 1], nodes[j], Y[j + 1], 0.0, G, sens=False)
        assert ok and ok_plain and np.all(np.isfinite(S))
        d = np.max(np.abs(y1 - z1) / STATE_SCALE)
        if prob.state_only_segments > before:
            retried.append(round(float(nodes[j + 1]), 3))
            v1 = fine.integrate(nodes[j + 1], nodes[j], Y[j + 1], 0.0, G, sens=False)[0]
            assert d < 1e-12 and np.max(np.abs(y1 - v1) / STATE_SCALE) < 1e-8
        G = G_out
    assert retried == [0.353]
