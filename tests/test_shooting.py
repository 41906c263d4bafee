"""The paper's shooting method and multiple shooting, cross-validated against the FE solver."""

import itertools
import math

import numpy as np
import pytest

import skicarve as sc
from skicarve.model.snow import LinearSnow
from skicarve.paper import MASS, SLOPE_DEG, SPEEDS, TRAVERSES
from skicarve.solvers.shooting import ShootingProblem

REL = 1e-4


@pytest.fixture(scope="module")
def ski_a():
    return sc.builtin_ski("A")


def _compare(res, ref, rel=REL, coarse=None):
    """h(0), Mx, contact ratio, max pressure and turn radius agree to ``rel``.

    ``coarse``: the FE reference on half the elements. Flat on very hard snow the
    ski penetrates by microns over long stretches, so whether a section touches is
    ill-conditioned, and the FE contact ratio itself still moves by more than 1e-4
    from 800 to 1600 elements (k = 1e9, schuss). There the contact ratio must agree
    within the reference's own mesh uncertainty, twice its last change.
    """
    assert res.converged, res.message
    pairs = [
        ("h(0)", res.deflection_at_binding, ref.deflection_at_binding),
        ("max pressure", res.max_pressure, ref.max_pressure),
    ]
    tol_c = rel * ref.contact_ratio
    if coarse is not None:
        tol_c = max(tol_c, 2 * abs(ref.contact_ratio - coarse.contact_ratio))
    assert abs(res.contact_ratio - ref.contact_ratio) <= tol_c, (
        "contact",
        res.contact_ratio,
        ref.contact_ratio,
    )
    # Mx relative to the skier's torque scale (Mx = 0 exactly in schuss)
    assert abs(res.Mx - ref.Mx) <= rel * max(abs(ref.Mx), ref.Fz * 0.01), ("Mx", res.Mx, ref.Mx)
    if ref.turn_radius is not None:
        pairs.append(("turn radius", res.turn_radius, ref.turn_radius))
    for name, a, b in pairs:
        assert a == pytest.approx(b, rel=rel), (name, a, b)


@pytest.fixture(scope="module")
def paper_cases():
    """The load cases of the paper study: (ski, Fz, φ) of schuss and of every turn."""
    cases = []
    for name in ("A", "B"):
        ski = sc.builtin_ski(name)
        s = sc.schuss(ski, LinearSnow(1.2e7), MASS, SLOPE_DEG)
        cases.append((ski, s.total_force, 0.0))
        for v, b in itertools.product(SPEEDS, TRAVERSES):
            t = sc.carved_turn(
                ski, LinearSnow(1.2e7), mass=MASS, speed=v, slope_deg=SLOPE_DEG, traverse_deg=b
            )
            cases.append((ski, t.total_force, t.edging_angle_deg))
    return cases


@pytest.mark.parametrize("method", ["shooting", "multiple-shooting"])
def test_paper_load_cases_agree_with_fe(paper_cases, method):
    for ski, Fz, phi in paper_cases:
        ref = sc.equilibrium(ski, LinearSnow(1.2e7), Fz=Fz, edging_angle_deg=phi, n_elements=800)
        res = sc.equilibrium(
            ski, LinearSnow(1.2e7), Fz=Fz, edging_angle_deg=phi, n_elements=800, method=method
        )
        _compare(res, ref)


GRID = list(itertools.product([1e6, 1e7, 1e8, 1e9], [300.0, 1200.0, 3000.0], [0.0, 35.0, 70.0]))


@pytest.mark.parametrize("k,Fz,phi", GRID)
def test_grid_agrees_with_fe_or_says_why_not(ski_a, k, Fz, phi):
    snow = LinearSnow(k)
    ref = sc.equilibrium(ski_a, snow, Fz=Fz, edging_angle_deg=phi, n_elements=1600)
    assert ref.converged
    coarse = sc.equilibrium(ski_a, snow, Fz=Fz, edging_angle_deg=phi, n_elements=800)
    multi = sc.equilibrium(
        ski_a, snow, Fz=Fz, edging_angle_deg=phi, n_elements=1600, method="multiple-shooting"
    )
    _compare(multi, ref, coarse=coarse)  # multiple shooting works on the whole grid, to 1e9
    simple = sc.equilibrium(
        ski_a, snow, Fz=Fz, edging_angle_deg=phi, n_elements=1600, method="shooting", max_iter=40
    )
    if simple.converged:
        _compare(simple, ref, coarse=coarse)
    else:
        # where it cannot converge it says so, and only on hard snow
        assert k >= 1e8 and simple.message.startswith("shooting:")
        prob = ShootingProblem(ski_a, snow, Fz=Fz, My=0.0, boot_half_length=0.15)
        if prob.amplification() > 1e9:
            assert "outside the domain of simple shooting" in simple.message
    if k <= 1e7:
        assert simple.converged  # the measured domain of simple shooting


def test_mx_given_and_forward_lean(ski_a):
    snow = LinearSnow(3e7)
    for kw in (dict(Mx=25.0), dict(Mx=-10.0, My=40.0), dict(edging_angle_deg=30.0, My=-30.0)):
        ref = sc.equilibrium(ski_a, snow, Fz=1000, n_elements=800, **kw)
        for method in ("shooting", "multiple-shooting"):
            res = sc.equilibrium(ski_a, snow, Fz=1000, n_elements=800, method=method, **kw)
            _compare(res, ref)
            assert res.edging_angle_deg == pytest.approx(ref.edging_angle_deg, rel=REL)


def test_the_papers_outer_mx_iteration_agrees(ski_a):
    snow = LinearSnow(1.2e7)
    coupled = sc.equilibrium(ski_a, snow, Fz=1300, edging_angle_deg=50, method="shooting")
    outer = sc.equilibrium(ski_a, snow, Fz=1300, edging_angle_deg=50, method="shooting", mx_iteration="outer")
    assert outer.converged and "outer Mx iterations" in outer.message
    assert outer.Mx == pytest.approx(coupled.Mx, rel=1e-8)
    assert outer.iterations > coupled.iterations  # the price of the nested iteration
    with pytest.raises(sc.InputError, match="mx_iteration"):
        sc.equilibrium(
            ski_a, snow, Fz=1300, edging_angle_deg=50, method="multiple-shooting", mx_iteration="outer"
        )
    with pytest.raises(sc.InputError, match="mx_iteration"):
        sc.equilibrium(ski_a, snow, Fz=1300, edging_angle_deg=50, method="shooting", mx_iteration="inner")


@pytest.mark.parametrize("phi", [0.0, 0.6])
def test_sensitivity_matrix_matches_finite_differences(ski_a, phi):
    # fixed steps (no error control): the variational equations then give the exact
    # derivative of the numerical map y0 -> y(x1), which central differences approximate
    # to O(step²); with error control the step sequence itself jumps with y0.
    prob = ShootingProblem(ski_a, LinearSnow(1e7), Fz=1200.0, My=20.0, boot_half_length=0.15, fixed_step=2e-3)
    y0 = np.array([-0.004, 0.002, 60.0, 5.0, phi, 1.0])
    Mx = 30.0
    for x1 in (prob.x_T, prob.x_S):
        y1, S, ok, _ = prob.integrate(0.0, x1, y0, Mx, sens=True)
        assert ok
        steps = np.array([1e-7, 1e-7, 1e-4, 1e-4, 1e-6, 1e-4, 1e-4])
        for j in range(7):
            d = np.zeros(6)
            dm = 0.0
            if j < 6:
                d[j] = steps[j]
            else:
                dm = steps[j]
            yp, *_ = prob.integrate(0.0, x1, y0 + d, Mx + dm)
            ym, *_ = prob.integrate(0.0, x1, y0 - d, Mx - dm)
            fd = (yp - ym) / (2 * steps[j])
            scale = np.max(np.abs(S[:, j])) + 1e-12
            assert np.max(np.abs(S[:, j] - fd)) <= 1e-6 * scale, (x1, j, S[:, j], fd)


def test_bad_method_and_tolerance(ski_a):
    with pytest.raises(sc.InputError, match="method"):
        sc.equilibrium(ski_a, Fz=1000, edging_angle_deg=10, method="collocation")
    with pytest.raises(sc.InputError, match="rtol"):
        sc.equilibrium(ski_a, Fz=1000, edging_angle_deg=10, method="shooting", rtol=0.5)


def test_shooting_turn_matches_fe_turn(ski_a):
    """The whole carved-turn iteration on the shooting solver (through n_elements'
    post-processing grid) lands on the FE turn."""
    fe = sc.carved_turn(
        ski_a, LinearSnow(1.2e7), mass=80, speed=9, slope_deg=20, traverse_deg=90, n_elements=800
    )
    eq = sc.equilibrium(
        ski_a,
        LinearSnow(1.2e7),
        Fz=fe.total_force,
        edging_angle_deg=fe.edging_angle_deg,
        method="multiple-shooting",
        n_elements=800,
    )
    assert eq.turn_radius == pytest.approx(fe.radius, rel=REL)
    assert math.isclose(eq.edging_angle_deg, fe.edging_angle_deg, rel_tol=1e-9)


@pytest.mark.parametrize("method,Fz,phi", [("shooting", 1200.0, 35.0), ("multiple-shooting", 5000.0, 80.0)])
def test_load_continuation_rescues_hard_snow(ski_a, method, Fz, phi):
    """On k = 1e8 a direct simple-shooting start loses accuracy; the load continuation
    (each step started from the last solution, with its M, Q, N under that step's loads)
    converges, to the FE solution."""
    snow = LinearSnow(1e8)
    res = sc.equilibrium(ski_a, snow, Fz=Fz, edging_angle_deg=phi, method=method)
    ref = sc.equilibrium(ski_a, snow, Fz=Fz, edging_angle_deg=phi, n_elements=1600)
    assert res.converged, res.message
    assert "load continuation" in res.message
    _compare(res, ref)
