"""The post-processing's compiled passes (solvers/_kernels/status.py) against the numpy
code they replace: the edge geometry to round-off (tan φ as sin φ / cos φ), the load
integrals to the bit (the same operations in the same order) where no element is cut,
the contact-aware corrections (``post_split``) to round-off of the load, the turn radius
the same as the trial kernel's, and a non-finite solution still found."""

import dataclasses
import math

import numpy as np
import pytest

import skicarve as sc
from skicarve.analyses import edge as edge_mod
from skicarve.analyses import fields
from skicarve.analyses.equilibrium import solve_equilibrium
from skicarve.analyses.result import NON_FINITE

pytest.importorskip("numba")

CASES = [
    ("example", sc.LinearSnow(1e7), 1200.0, 50.0),
    ("A", sc.LinearSnow(3e8, yield_pressure=220e3), 1500.0, 60.0),  # the solver splits elements
    ("A", sc.YieldingSnow(1e8, 200e3), 1000.0, 40.0),
    ("B", sc.LinearSnow(), 800.0, 0.0),  # flat: no edge, no radius
    ("B", sc.LinearSnow(), 900.0, -30.0),  # the other edge
]


@pytest.fixture(scope="module", params=CASES, ids=lambda c: f"{c[0]}-{type(c[1]).__name__}-{c[3]:g}deg")
def solved(request):
    name, snow, Fz, deg = request.param
    return solve_equilibrium(sc.builtin_ski(name), snow, Fz=Fz, edging_angle_deg=deg, backend="numba")


def _numpy_edge(solved, monkeypatch):
    monkeypatch.setattr(edge_mod, "kernels", lambda backend: None)
    return edge_mod.edge_geometry(solved.disc, solved.u, backend="numba")


def test_compiled_edge_geometry_is_the_numpy_one(solved, monkeypatch):
    fast = edge_mod.edge_geometry(solved.disc, solved.u, backend="numba")
    ref = _numpy_edge(solved, monkeypatch)
    assert fast.phi_b == ref.phi_b
    for f in dataclasses.fields(ref):
        a, b = getattr(fast, f.name), getattr(ref, f.name)
        if isinstance(b, np.ndarray):
            scale = max(float(np.max(np.abs(b))), 1e-300)
            assert np.max(np.abs(a - b)) <= 1e-13 * scale, f.name
    if ref.turn_radius is None:
        assert fast.turn_radius is None
    else:
        assert fast.turn_radius == pytest.approx(ref.turn_radius, rel=1e-12)
    assert fast.depth == pytest.approx(ref.depth, rel=1e-13, abs=1e-16)


def test_equilibrium_radius_is_the_trial_radius_to_the_bit(solved):
    """A turn's search reads the trial kernel's radius; the final Equilibrium's is the same
    number (the same fit points and circle fit)."""
    fresh = dataclasses.replace(solved)
    assert fresh.turn_radius == solved.full().turn_radius


def test_compiled_load_integrals_are_the_numpy_ones(solved, monkeypatch):
    """To the bit without a cut element (the same operations in the same order); with one,
    the contact-aware corrections are summed in another order (``post_split``): within
    1e-13 of the load (the corrections are differences of near-equal element integrals)."""
    disc, snow = solved.disc, solved.snow
    edge = edge_mod.edge_geometry(disc, solved.u, backend="numba")
    args = (disc, snow, solved.u, solved.Mx, solved.Fz, solved.My, edge, solved.split, "numba")
    r_fast, fm_fast, ints_fast, area_fast = fields._load_integrals(*args)
    cut = fields._split_correction(
        disc, snow, solved.u, solved.Fz, edge.a_all, edge.t_all, disc.sec_all["half_width"], r_fast
    )
    monkeypatch.setattr(fields, "kernels", lambda backend: None)
    r_ref, fm_ref, ints_ref, area_ref = fields._load_integrals(*args)
    np.testing.assert_array_equal(fm_fast, fm_ref)
    load = solved.Fz + disc.arrays.mass * 9.81
    for a, b in zip(ints_fast, ints_ref, strict=True):
        if cut is None or not solved.split:
            np.testing.assert_array_equal(a, b)
        else:
            assert np.max(np.abs(a - b)) <= 1e-13 * load
    if cut is None or not solved.split:
        assert area_fast == area_ref
    else:
        assert area_fast == pytest.approx(area_ref, rel=1e-13)


def _diagram_solutions():
    """The final solutions of a small carving diagram on three snows (the linear law with
    and without a shear strength, the yielding law: its cap adds two kink functions) and of
    a few static equilibria at low load on hard snow (issue 12's case)."""
    from skicarve.analyses import solved as solved_mod

    keep = []
    orig = solved_mod.Solved.full

    def full(self, *args, **kwargs):
        keep.append(self)
        return orig(self, *args, **kwargs)

    A = sc.builtin_ski("A")
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(solved_mod.Solved, "full", full)
        for snow in (
            sc.LinearSnow(3e8, yield_pressure=220e3),
            sc.snow_preset("hard"),
            sc.YieldingSnow(3e8, 220e3),
        ):
            sc.carving_diagram(
                A, snow, mass=80, slope_deg=20, speeds=[7.0, 9.0, 11.0, 12.0], traverse_deg=[20, 90, 160]
            )
    for Fz, deg in ((150.0, 0.0), (300.0, 10.0), (600.0, 30.0)):
        keep.append(solve_equilibrium(A, sc.LinearSnow(3e8), Fz=Fz, edging_angle_deg=deg, backend="numba"))
    return keep


def test_compiled_split_corrections_are_the_numpy_ones():
    """``status.post_split`` against ``fields._split_correction`` (numpy, the rule of
    ``contact_rule.split_rule`` on the post mesh) on the final equilibria of a diagram:
    the same elements cut (zeros where numpy cuts none), the corrections within 1e-13 of
    the load and the contact area's within 1e-12 of the running surface's area."""
    from skicarve.solvers.backend import kernels, line_reaction

    kern = kernels("numba")
    n_cut = 0
    for s in _diagram_solutions():
        disc, snow = s.disc, s.snow
        edge = edge_mod.edge_geometry(disc, s.u, backend="numba")
        w = disc.sec_all["half_width"]
        r = line_reaction(snow, edge.a_all, edge.t_all, w, backend="numba")
        ref = fields._split_correction(disc, snow, s.u, s.Fz, edge.a_all, edge.t_all, w, r)
        dE = np.full((2, 2, disc.post.n_elements), np.nan)
        d_area = fields._split_correction_compiled(disc, snow, s.u, s.Fz, edge, r, kern, dE)
        if ref is None:
            assert not np.any(dE) and d_area == 0.0
            continue
        n_cut += 1
        load = s.Fz + disc.arrays.mass * 9.81
        assert np.array_equal(
            np.nonzero(np.any(dE != 0.0, axis=(0, 1)))[0], np.nonzero(np.any(ref[0] != 0.0, axis=(0, 1)))[0]
        )
        assert np.max(np.abs(dE - ref[0])) <= 1e-13 * load
        assert abs(d_area - ref[1]) <= 1e-12 * disc.area
    assert n_cut >= 5  # (the check has cases)
    assert len(kern.post_split.signatures) == 1  # compiled once, whatever the callers' arrays


def test_non_finite_solution_is_found_by_the_compiled_pass(solved):
    u = np.array(solved.u)
    u[len(u) // 2] = math.nan
    bad = dataclasses.replace(solved, u=u)
    edge = edge_mod.edge_geometry(bad.disc, u, backend="numba")
    assert math.isnan(edge.depth)
    assert bad.full().status == NON_FINITE
