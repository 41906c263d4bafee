"""Core model: snow law, Jacobian, convergence, balance, symmetry, orderings."""

import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

import skicarve as sc
from skicarve.analyses.equilibrium import initial_guess, ski_arrays
from skicarve.model.geometry import howe_radius_hard
from skicarve.model.snow import LinearSnow
from skicarve.solvers.backend import fit_circle, line_reaction
from skicarve.solvers.discretisation import discretise

# every test runs with the compiled kernels and with the numpy code: the `backend` fixture


# (the backend fixture is a constant string: no state to reset between examples)
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(a=st.floats(-0.05, 0.05), phi=st.floats(-1.4, 1.4), w=st.floats(0.02, 0.06))
def test_linear_snow_resultants_match_quadrature(a, phi, w, backend):
    snow = LinearSnow(1e7)
    t = np.tan(phi)
    r = line_reaction(snow, a, t, w, backend=backend)
    p = lambda y: snow.pressure(-(a + t * y))  # noqa: E731
    pts = [float(np.clip(-a / t, -w, w))] if abs(t) > 1e-12 else None
    f_ref = quad(p, -w, w, points=pts, epsabs=1e-12)[0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m_ref = quad(lambda y: y * p(y), -w, w, points=pts, epsabs=1e-12)[0]
    scale = snow.k * w * (abs(a) + abs(t) * w) + 1e-9
    assert abs(r.f - f_ref) < 1e-8 * scale
    assert abs(r.m - m_ref) < 1e-8 * scale * w


@pytest.mark.parametrize("a,t", [(-0.01, 0.3), (0.005, 0.4), (-0.002, -0.2), (-0.003, 0.0)])
def test_linear_snow_derivatives_match_finite_differences(a, t, backend):
    snow = LinearSnow(1e7)
    w = 0.04
    r = line_reaction(snow, a, t, w, backend=backend)
    d = 1e-8

    def lr(a, t):
        return line_reaction(snow, a, t, w, backend=backend)

    ra_p, ra_m = lr(a + d, t), lr(a - d, t)
    rt_p, rt_m = lr(a, t + d), lr(a, t - d)
    assert np.isclose(r.df_da, (ra_p.f - ra_m.f) / (2 * d), rtol=1e-5)
    assert np.isclose(r.dm_da, (ra_p.m - ra_m.m) / (2 * d), rtol=1e-5, atol=1e-3)
    assert np.isclose(r.df_dt, (rt_p.f - rt_m.f) / (2 * d), rtol=1e-5, atol=1e-3)
    assert np.isclose(r.dm_dt, (rt_p.m - rt_m.m) / (2 * d), rtol=1e-5)


def test_snow_law_is_continuous_at_zero_tilt(backend):
    snow = LinearSnow(1e7)
    r0 = line_reaction(snow, -0.002, 0.0, 0.04, backend=backend)
    r1 = line_reaction(snow, -0.002, 1e-9, 0.04, backend=backend)
    # the difference is O(k t w^3) ~ 4e-7 for t = 1e-9: continuous, no 1/t blow-up
    for a, b in zip(r0, r1, strict=False):
        assert np.isclose(a, b, rtol=1e-6, atol=1e-5)


def test_fe_jacobian_matches_finite_differences(example_ski, backend):
    disc = discretise(ski_arrays(example_ski), 40, 0.15)
    snow = LinearSnow(1e7)
    prob = disc.problem(snow, Fz=1000.0, My=10.0, Mx=None, phi0=np.radians(40), backend=backend)
    u, Mx = initial_guess(disc, snow, Fz=1000.0, Mx=None, phi0=np.radians(40), backend=backend)
    rng = np.random.default_rng(1)
    u = u + 1e-4 * rng.standard_normal(u.size)
    R, ab = prob.assemble(u, Mx)
    J = disc.sections.dense(ab)
    Jfd = np.empty_like(J)
    for j in range(u.size):
        e = np.zeros_like(u)
        e[j] = 1e-7 * (1e-2 if j % 4 in (1, 3) else 1.0)
        Jfd[:, j] = (prob.assemble(u + e, Mx, False)[0] - prob.assemble(u - e, Mx, False)[0]) / (2 * e[j])
    assert np.max(np.abs(J - Jfd)) < 1e-5 * np.max(np.abs(J))
    # and the Mx column
    dR = (prob.assemble(u, Mx + 1e-3, False)[0] - prob.assemble(u, Mx - 1e-3, False)[0]) / 2e-3
    assert np.allclose(dR, prob.dR_dMx, atol=1e-9)


def test_mesh_convergence_rate(example_ski, backend):
    """Error of h(0) and Mx against a 1600-element reference falls at second order or
    better (the ski data are piecewise linear, so quadrature across station kinks
    limits the rate to O(h^2))."""
    ref = sc.equilibrium(example_ski, backend=backend, Fz=1200, edging_angle_deg=50, n_elements=1600)
    assert ref.converged
    ns = np.array([25, 50, 100])
    eh, em = [], []
    for n in ns:
        r = sc.equilibrium(example_ski, backend=backend, Fz=1200, edging_angle_deg=50, n_elements=int(n))
        assert r.converged
        eh.append(abs(r.deflection_at_binding - ref.deflection_at_binding))
        em.append(abs(r.Mx - ref.Mx))
    rate_h = -np.polyfit(np.log(ns), np.log(eh), 1)[0]
    rate_m = -np.polyfit(np.log(ns), np.log(em), 1)[0]
    assert rate_h > 1.8, (eh, rate_h)
    assert rate_m > 1.8, (em, rate_m)


@pytest.mark.parametrize("k", [1e6, 1e7, 1e8, 1e9])
@pytest.mark.parametrize("angle", [0.0, 30.0, 70.0])
def test_global_balance(example_ski, k, angle, backend):
    """∫ f = 0, ∫ m = 0 and ∫ x f = 0, integrated on half elements (a finer quadrature
    than the solver's): small on every mesh. The Galerkin solution balances exactly under
    exact integration (1 and x are test functions); what remains is the quadrature error
    the contact-aware rule leaves, within QUADRATURE_BUDGET (1e-4) of the load whatever
    the mesh (issue 12), so it need not shrink under refinement any more."""
    load = 1200 + example_ski.mass * sc.GRAVITY
    res = {
        n: sc.equilibrium(
            example_ski, LinearSnow(k), backend=backend, Fz=1200, edging_angle_deg=angle, n_elements=n
        )
        for n in (200, 800)
    }
    for r in res.values():
        assert r.converged
        assert abs(r.force_residual) < 1e-4 * load
        assert abs(r.torque_residual) < 1e-3 * load * 0.03
        assert abs(r.moment_residual) < 1e-3 * load * 0.5
        assert r.M[-1] == r.moment_residual and r.Q[-1] == r.force_residual


def test_symmetry_in_schuss(backend):
    x = np.linspace(-0.85, 0.85, 41)
    w = 0.033 + 0.02 * (x / 0.75) ** 2
    c = 0.004 * np.clip(1 - (x / 0.75) ** 2, 0, None)
    EI = 100 + 500 * np.exp(-((x / 0.4) ** 2))
    ski = sc.Ski(x=x, half_width=w, camber=c, EI=EI, GJ=1.2 * EI, line_density=1.5 + 0 * x)
    r = sc.equilibrium(ski, backend=backend, Fz=900, edging_angle_deg=0.0)
    assert r.converged
    assert np.allclose(r.h, r.h[::-1], atol=1e-10)
    assert np.max(np.abs(r.phi)) < 1e-12
    assert abs(r.Mx) < 1e-9
    assert np.allclose(r.pressure, r.pressure[:, ::-1], atol=1e-6)


def test_continuity_to_zero_edging(example_ski, backend):
    r0 = sc.equilibrium(example_ski, backend=backend, Fz=1200, edging_angle_deg=0.0)
    r1 = sc.equilibrium(example_ski, backend=backend, Fz=1200, edging_angle_deg=0.001)
    assert abs(r1.deflection_at_binding - r0.deflection_at_binding) < 1e-6
    assert abs(r1.contact_ratio - r0.contact_ratio) < 1e-3
    assert abs(r1.max_pressure - r0.max_pressure) < 1e-3 * r0.max_pressure
    assert abs(r1.Mx - r0.Mx) < 0.05
    assert r0.turn_radius is None


def test_more_load_more_penetration(example_ski, backend):
    pens = [
        sc.equilibrium(example_ski, backend=backend, Fz=F, edging_angle_deg=45).edge_penetration_x.max()
        for F in (300, 800, 1500, 3000)
    ]
    assert np.all(np.diff(pens) > 0)


def test_harder_snow_less_penetration_and_radius_nearer_howe(example_ski, backend):
    phi = 45.0
    r_hard = howe_radius_hard(example_ski.sidecut_radius, np.radians(phi))
    out = [
        sc.equilibrium(example_ski, LinearSnow(k), backend=backend, Fz=1200, edging_angle_deg=phi)
        for k in (1e6, 1e7, 1e8, 1e9)
    ]
    pen = [r.edge_penetration_x.max() for r in out]
    gap = [abs(r.turn_radius - r_hard) for r in out]
    assert np.all(np.diff(pen) < 0)
    assert np.all(np.diff(gap) < 0)


def test_more_edging_less_contact(example_ski, backend):
    ratios = [
        sc.equilibrium(example_ski, backend=backend, Fz=1200, edging_angle_deg=a).contact_ratio
        for a in (0, 10, 30, 50, 70)
    ]
    assert np.all(np.diff(ratios) < 0)


@pytest.mark.parametrize("k", [1e6, 1e7, 1e8, 1e9])
@pytest.mark.parametrize("Fz", [50, 1200, 5000])
@pytest.mark.parametrize("angle", [0, 20, 45, 80])
def test_converges_across_the_range(example_ski, k, Fz, angle, backend):
    r = sc.equilibrium(example_ski, LinearSnow(k), backend=backend, Fz=Fz, edging_angle_deg=angle)
    assert r.converged, r.message
    assert np.isclose(r.edging_angle_deg, angle, atol=1e-7)
    assert all(np.isfinite([r.Mx, r.contact_ratio, r.max_pressure, r.deflection_at_binding]))


def test_mx_given_reproduces_edging_angle(example_ski, backend):
    a = sc.equilibrium(example_ski, backend=backend, Fz=1200, edging_angle_deg=40)
    b = sc.equilibrium(example_ski, backend=backend, Fz=1200, Mx=a.Mx)
    assert b.converged
    assert abs(b.edging_angle_deg - 40) < 1e-5


def test_impossible_edging_moment_is_reported(example_ski, backend):
    r = sc.equilibrium(example_ski, backend=backend, Fz=100, Mx=50.0)
    assert not r.converged
    assert "no equilibrium" in r.message


def test_warm_start_gives_same_answer(example_ski, backend):
    a = sc.equilibrium(example_ski, backend=backend, Fz=1200, edging_angle_deg=40)
    b = sc.equilibrium(example_ski, backend=backend, Fz=1250, edging_angle_deg=42, warm_start=a)
    c = sc.equilibrium(example_ski, backend=backend, Fz=1250, edging_angle_deg=42)
    assert b.converged and b.iterations <= c.iterations
    assert abs(b.Mx - c.Mx) < 1e-6


def test_fit_circle_recovers_a_circle(backend):
    th = np.linspace(-0.05, 0.05, 50)
    x, y = 12.0 * np.sin(th), 12.0 * (1 - np.cos(th)) - 0.3
    xc, yc, r = fit_circle(x, y, backend=backend)
    assert abs(r - 12.0) < 1e-9 and abs(yc - 11.7) < 1e-9


def test_constant_edging_reproduces_howe_soft(backend):
    """docs/model.md §6 check: with φ constant, the projected-edge circle has sagitta
    D/cos φ + e sin φ, i.e. Howe's r_soft (Eq. 4) — here on a very torsion-stiff
    ski so that φ(x) is constant to 1e-4."""
    base = sc.builtin_ski("example")
    ski = base.replace(GJ=base.GJ * 1e3 if base.GJ.max() * 1e3 < 1e5 else base.GJ * 1e5 / base.GJ.max())
    r = sc.equilibrium(ski, LinearSnow(1e8), backend=backend, Fz=1500, edging_angle_deg=30)
    assert r.converged
    assert np.ptp(r.phi[r.edge_contact]) < 2e-3
    from skicarve.model.geometry import howe_radius_soft

    phi = np.radians(30)
    r_soft = howe_radius_soft(ski.sidecut_radius, phi, r.edge_penetration, ski.side_cut)
    assert abs(r.turn_radius - r_soft) / r_soft < 0.05


def test_load_continuation_reaches_the_direct_solution(example_ski, backend):
    """The fallback of the FE solver (loads ramped up by _load_ramp) gives the same
    equilibrium as Newton from the default start."""
    from skicarve.analyses.drivers import _continuation

    snow = LinearSnow(1e8)
    disc = discretise(ski_arrays(example_ski), 200, 0.15)
    cont = _continuation(
        disc, snow, Fz=1500.0, My=10.0, Mx=None, phi0=np.radians(55), tol=1e-9, max_iter=60, backend=backend
    )
    direct = sc.equilibrium(
        example_ski, snow, backend=backend, Fz=1500.0, My=10.0, edging_angle_deg=55, tol=1e-9
    )
    assert cont is not None and cont.converged and direct.converged
    assert "load continuation" in cont.message
    assert abs(cont.Mx - direct.Mx) < 1e-6
    assert np.max(np.abs(cont.u[0::4] - direct.state.u[0::4])) < 1e-10
