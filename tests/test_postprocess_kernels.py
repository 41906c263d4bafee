"""The post-processing's compiled passes (solvers/_kernels/status.py) against the numpy
code they replace: the edge geometry to round-off (tan φ as sin φ / cos φ), the load
integrals to the bit (the same operations in the same order), the turn radius the same
as the trial kernel's, and a non-finite solution still found."""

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


def test_compiled_load_integrals_are_the_numpy_ones_to_the_bit(solved, monkeypatch):
    disc, snow = solved.disc, solved.snow
    edge = edge_mod.edge_geometry(disc, solved.u, backend="numba")
    args = (disc, snow, solved.u, solved.Mx, solved.Fz, solved.My, edge, solved.split, "numba")
    r_fast, fm_fast, ints_fast, area_fast = fields._load_integrals(*args)
    monkeypatch.setattr(fields, "kernels", lambda backend: None)
    r_ref, fm_ref, ints_ref, area_ref = fields._load_integrals(*args)
    np.testing.assert_array_equal(fm_fast, fm_ref)
    for a, b in zip(ints_fast, ints_ref, strict=True):
        np.testing.assert_array_equal(a, b)
    assert area_fast == area_ref


def test_non_finite_solution_is_found_by_the_compiled_pass(solved):
    u = np.array(solved.u)
    u[len(u) // 2] = math.nan
    bad = dataclasses.replace(solved, u=u)
    edge = edge_mod.edge_geometry(bad.disc, u, backend="numba")
    assert math.isnan(edge.depth)
    assert bad.full().status == NON_FINITE
