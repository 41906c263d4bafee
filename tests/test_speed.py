"""Issue 20 (speed, round two): the lazy post-processing gives the same fields as the eager
one did, in any order of access and through pickling; the compiled Newton loop makes the
same iterates as the Python loop."""

from __future__ import annotations

import copy
import dataclasses
import math
import pickle
import subprocess
import sys

import numpy as np
import pytest

import skicarve as sc
from skicarve.analyses.equilibrium import solve_equilibrium
from skicarve.analyses.result import Equilibrium
from skicarve.solvers.backend import kernels

FIELDS = [f.name for f in dataclasses.fields(Equilibrium)]

CASES = {
    "example, 50 deg": ("example", sc.LinearSnow(1e7), dict(Fz=1200.0, edging_angle_deg=50.0)),
    "A, Mx given": ("A", sc.LinearSnow(1e8), dict(Fz=1500.0, Mx=40.0)),
    "A, yielding": ("A", sc.YieldingSnow(1e7, 2e5), dict(Fz=1800.0, edging_angle_deg=35.0)),
    "B, hard, low load": ("B", sc.LinearSnow(1e9), dict(Fz=300.0, edging_angle_deg=20.0)),
}

#: The same cases computed by the eager post-processing before issue 20 (commit c483968,
#: compiled kernels): status, iterations and scalars that the lazy fields must reproduce.
BEFORE = {
    "example, 50 deg": (0, 4, 7.849492640723628),
    "A, Mx given": (0, 8, 15.555829239731127),
    "A, yielding": (0, 6, 8.936094873442586),
    "B, hard, low load": (0, 6, 19.69100979536791),
}


def _solve(name, **kw):
    ski, snow, case = CASES[name]
    return sc.equilibrium(sc.builtin_ski(ski), snow, **case, **kw)


def _same(a, b):
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return a is None and b is None or np.array_equal(a, b, equal_nan=True)
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    if dataclasses.is_dataclass(a):  # the warm-start state
        return np.array_equal(a.u, b.u) and a.Mx == b.Mx
    return a == b


@pytest.mark.parametrize("name", list(CASES))
def test_lazy_fields_do_not_depend_on_the_order_of_access(name):
    """Every field read first-to-last, last-to-first, after pickling and after a copy: the
    same values (each group of fields is computed once from the same inputs)."""
    forward = _solve(name)
    values = {f: getattr(forward, f) for f in FIELDS}
    backward = _solve(name)
    for f in reversed(FIELDS):
        assert _same(getattr(backward, f), values[f]), f
    for other in (pickle.loads(pickle.dumps(_solve(name))), copy.copy(_solve(name))):
        assert type(other) is Equilibrium
        for f in FIELDS:
            assert _same(getattr(other, f), values[f]), f
    replaced = dataclasses.replace(_solve(name), message="x")
    assert replaced.message == "x" and _same(replaced.pressure, values["pressure"])


@pytest.mark.parametrize("name", list(CASES))
def test_lazy_fields_match_the_eager_post_processing(name):
    """Status, iterations and turn radius as the eager post-processing computed them."""
    status, iterations, radius = BEFORE[name]
    res = _solve(name)
    assert res.status == status and res.iterations == iterations
    assert res.turn_radius == pytest.approx(radius, rel=1e-9, abs=0.0)
    assert abs(res.force_residual) < 1e-3 * (res.Fz + 9.81 * 1.5)


def test_status_warns_and_sees_the_balance_check(caplog):
    """The status is the a-posteriori one (balance, outside the model), also when read first."""
    res = sc.equilibrium(sc.builtin_ski("A"), sc.LinearSnow(1e5), Fz=3000.0, edging_angle_deg=10.0)
    assert not res.converged and "outside the model" in res.message
    assert res.max_penetration > 0.1


@pytest.mark.skipif(kernels("auto") is None, reason="numba is not installed")
@pytest.mark.parametrize("name", list(CASES))
def test_compiled_newton_loop_makes_the_python_loop_iterates(name, monkeypatch):
    """The compiled Newton loop (kernel newton_plain) against the Python loop around the
    same kernels: identical iterates, damping factors and step norms."""
    from skicarve.solvers import fem_newton

    ski, snow, case = CASES[name]
    real = fem_newton._compiled_newton
    used = []

    def counting(*a):
        out = real(*a)
        used.append(out is not None)
        return out

    monkeypatch.setattr(fem_newton, "_compiled_newton", counting)
    a = solve_equilibrium(sc.builtin_ski(ski), snow, **case, backend="numba")
    assert used and all(used)  # the compiled loop ran (its block LU did not refuse)
    monkeypatch.setattr(fem_newton, "_compiled_newton", lambda *a: None)
    b = solve_equilibrium(sc.builtin_ski(ski), snow, **case, backend="numba")
    assert a.iterations == b.iterations and a.damping == b.damping
    assert np.array_equal(a.u, b.u) and a.Mx == b.Mx


def test_kernels_compile_without_a_writable_cache(tmp_path):
    """Where numba has no writable cache location (read-only install, no user cache
    folder) ``cache=True`` raises at decoration; the kernels' decorator then compiles
    without the cache, and says so once (a fresh process: no other kernel imported)."""
    pytest.importorskip("numba")
    code = (
        "import logging, numba.core.caching as c\n"
        "logging.basicConfig(level=logging.WARNING)\n"
        "c.CacheImpl._locator_classes = []  # no location at all\n"
        "from skicarve.solvers._kernels._jit import jit\n"
        "f = jit(lambda x: 2.0 * x)\n"
        "g = jit(lambda x: x + 1.0)\n"
        "print(f(1.5), g(1.0))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=tmp_path
    )
    assert out.stdout.split() == ["3.0", "2.0"]
    assert out.stderr.count("numba cannot cache the compiled kernels") == 1


@pytest.mark.skipif(kernels("auto") is None, reason="numba is not installed")
def test_trial_edge_kernel_matches_the_edge_geometry():
    """The one-pass kernel a turn's trials read (turn radius, depth) against the numpy edge
    geometry of the same solutions: equal to round-off (its tan φ is sin φ / cos φ), and
    None where that has no circle. The cases include an edge touching in several
    stretches, no edging, a negative angle and a ski deeper than the model allows."""
    from skicarve.analyses.edge import _stretches, edge_geometry, trial_edge

    kern = kernels("numba")
    several = none = 0
    for name in ("A", "B", "example"):
        ski = sc.builtin_ski(name)
        for k in (1e5, 1e7, 1e9):
            for Fz, deg in ((300.0, 20.0), (1200.0, 0.0), (1500.0, 45.0), (3000.0, -30.0), (800.0, 70.0)):
                s = solve_equilibrium(ski, sc.LinearSnow(k), Fz=Fz, edging_angle_deg=deg, backend="numba")
                ref = edge_geometry(s.disc, s.u, backend="numba")
                radius, depth = trial_edge(s.disc, s.u, kern)
                assert depth == pytest.approx(ref.depth, rel=1e-12, abs=1e-15)
                if ref.turn_radius is None:
                    none += 1
                    assert radius is None
                else:
                    assert radius == pytest.approx(ref.turn_radius, rel=1e-11)
                several += len(_stretches(s.disc.x, ref.e_edge)) > 1
                # what Solved reads: the kernel, unless the edge geometry is there already
                assert s.turn_radius == radius and s.depth == depth
    assert several > 0 and none > 0


def test_a_turn_is_the_same_on_both_backends():
    """The turn-radius search on the trial kernel and checks-once solver (compiled) and on
    the numpy path: the same radius to the search tolerance, the same iterations."""
    A = sc.builtin_ski("A")
    kw = dict(mass=80, speed=9, slope_deg=20, traverse_deg=90)
    a = sc.carved_turn(A, **kw, backend="numpy")
    assert a.converged and a.iterations == 4
    if kernels("auto") is not None:
        b = sc.carved_turn(A, **kw, backend="numba")
        assert b.converged and b.iterations == a.iterations
        assert b.radius == pytest.approx(a.radius, rel=1e-9)
    with pytest.raises(sc.InputError, match="mass"):
        sc.carved_turn(A, mass=-1, speed=9, slope_deg=20, traverse_deg=90)


def test_warm_up_solves_one_case_of_each_kind_on_the_kernels():
    """warm_up compiles (or loads) the kernels by real solves, the groove law's too; it
    reports the CPU time of each step, and nothing where the kernels are unavailable."""
    from skicarve.analyses.warm_up import warm_up

    times = warm_up(sc.builtin_ski("example"))
    if kernels("auto") is None:
        assert times == {}
    else:
        # the groove law's multiple shooting too (rk45_groove and its RK45 signatures,
        # otherwise compiled by the first such solve after a warm-up)
        assert sorted(times) == ["fe", "groove", "groove-shooting", "load", "shooting"]
        assert all(t >= 0.0 for t in times.values())
