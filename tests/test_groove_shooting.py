"""The groove law by multiple shooting from the shovel (issue 15), against FE.

The shooting carries the groove floor as a hybrid state of the ODE, integrated from the
shovel (skicarve.solvers.shooting_groove); the FE solve takes the floor as a maximum over
its Gauss points (skicarve.analyses.groove). Checked here: the shooting's convergence
in its integrator tolerance, the k_u = k limit against the linear law's multiple
shooting, the global balance of the shooting solution with the law evaluated
independently (numpy, the continuum floor on a fine grid), and the FE mesh sequence
against the shooting, to within the FE's own measured convergence.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import skicarve as sc
from skicarve.analyses.equilibrium import solve_equilibrium
from skicarve.model.constants import GRAVITY
from skicarve.model.groove import GrooveSnow, floor_line_reaction, section_penetrations
from skicarve.solvers.backend import kernels
from skicarve.solvers.mesh import HermiteMesh

pytestmark = pytest.mark.skipif(kernels("auto") is None, reason="the groove shooting needs numba")

CASE = dict(Fz=1200.0, edging_angle_deg=45.0)
SNOW = GrooveSnow(1e8, 1e9)


@pytest.fixture(scope="module")
def ski_a():
    return sc.builtin_ski("A")


@pytest.fixture(scope="module")
def shot(ski_a):
    """Multiple shooting of the groove law at three integrator tolerances."""
    return {
        rtol: sc.equilibrium(ski_a, SNOW, method="multiple-shooting", rtol=rtol, n_elements=400, **CASE)
        for rtol in (1e-7, 1e-9, 1e-11)
    }


def _h0(e):
    return e.deflection_at_binding


def test_converges_and_says_how(shot):
    for e in shot.values():
        assert e.converged, e.message
        assert "groove law by multiple shooting" in e.message
        assert abs(e.force_residual) < 1e-3 * e.Fz


def test_converges_in_the_integrator_tolerance(shot):
    """Mx and h(0) move by less than 1e-8 of themselves from rtol 1e-9 to 1e-11, less
    than from 1e-7 to 1e-9 (measured: 4e-12 and 3e-11 relative)."""
    a, b, c = (shot[r] for r in (1e-7, 1e-9, 1e-11))
    assert abs(b.Mx - c.Mx) < 1e-8 * abs(c.Mx)
    assert abs(_h0(b) - _h0(c)) < 1e-8 * abs(_h0(c))
    assert abs(b.Mx - c.Mx) <= abs(a.Mx - c.Mx) + 1e-12


def test_ku_equal_k_is_the_linear_law(ski_a):
    """k_u = k is the linear law: the groove shooting equals the linear law's multiple
    shooting (a different integrator: one piece per station interval, no floors)."""
    lin = sc.equilibrium(ski_a, sc.LinearSnow(1e8), method="multiple-shooting", rtol=1e-10, **CASE)
    gr = sc.equilibrium(ski_a, GrooveSnow(1e8, 1e8), method="multiple-shooting", rtol=1e-10, **CASE)
    assert gr.converged and lin.converged
    assert abs(gr.Mx - lin.Mx) < 1e-8 * abs(lin.Mx)
    assert abs(_h0(gr) - _h0(lin)) < 1e-10
    assert abs(gr.turn_radius - lin.turn_radius) < 1e-7 * lin.turn_radius


def test_balance_with_the_law_evaluated_independently(ski_a, shot):
    """The shooting solution's snow force and torque, from the numpy law
    (floor_line_reaction) under the continuum floor (the running maximum over a grid of
    80 001 points), balance the skier's load and Mx: what the compiled integration
    balanced is the law."""
    e = shot[1e-11]
    sol = solve_equilibrium(ski_a, SNOW, method="multiple-shooting", rtol=1e-11, n_elements=400, **CASE)
    ar, b = sol.disc.arrays, sol.disc.boot_half_length
    x = np.linspace(ar.x[0], ar.x[-1], 80_001)
    mesh = HermiteMesh(sol.state.nodes)
    h, phi = mesh.evaluate(sol.state.u, x, 0, 0), mesh.evaluate(sol.state.u, x, 1, 0)
    w, c = np.interp(x, ar.x, ar.half_width), np.interp(x, ar.x, ar.camber)
    rho = np.interp(x, ar.x, ar.line_density)
    a, t = h + c, np.tan(phi)
    s = sol.snow.s
    pen = section_penetrations(a, t, w, 1.0, s)
    floor = np.maximum.accumulate(pen[::-1], axis=0)[::-1]
    snow = floor_line_reaction(SNOW.k, SNOW.ku, a, t, w, 1.0, s, floor).reaction
    hat = np.where(np.abs(x) < b, (1.0 - np.abs(x) / b) / b, 0.0)
    f = -CASE["Fz"] * hat - rho * GRAVITY * np.cos(phi) + snow.f
    m = e.Mx * hat + snow.m
    assert abs(np.trapezoid(f, x)) < 1e-4 * CASE["Fz"]  # measured 0.011 N of 1200
    assert abs(np.trapezoid(m, x)) < 1e-4 * e.Mx  # measured 5e-4 N m of 39.7


def test_fe_mesh_sequence_against_multiple_shooting(ski_a, shot):
    """FE and multiple shooting agree on the groove law to within the FE's own
    convergence: FE-1600 lies nearer to the shooting than it moved from FE-800, on h(0),
    Mx and the radius; the shooting's own uncertainty (rtol 1e-9 to 1e-11) is below
    1e-3 of that distance. Measured (ski A, 1200 N, 45°, k = 1e8, k_u = 10 k): FE 400 /
    800 / 1600 against the shooting: Mx 3.1e-3 / 1.7e-3 / 4.1e-4 N m, r 8.1 / 4.4 / 1.05
    mm, h(0) 3.1e-7 / 1.8e-7 / 4.2e-8 m."""
    ms, ms_b = shot[1e-11], shot[1e-9]
    fe = {n: sc.equilibrium(ski_a, SNOW, n_elements=n, **CASE) for n in (800, 1600)}
    assert all(v.converged for v in fe.values())
    for q in (lambda e: e.Mx, _h0):
        gap = abs(q(fe[1600]) - q(ms))
        assert gap <= abs(q(fe[1600]) - q(fe[800]))
        assert abs(q(ms) - q(ms_b)) <= 1e-3 * gap
    assert abs(fe[1600].Mx - ms.Mx) < 2e-5 * ms.Mx
    # with the stations in the FE floor (groove2, 2026-12-20) the FE radius converged
    # (800 -> 1600: 7.0e-6 m); FE-1600 against the shooting: 1.03e-5 m (9e-7 of r)
    assert abs(fe[1600].turn_radius - ms.turn_radius) < 2e-6 * ms.turn_radius


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        (dict(method="shooting"), "method"),
        (dict(method="multiple-shooting", backend="numpy"), "backend"),
        (dict(method="multiple-shooting", mx_iteration="outer"), "mx_iteration"),
        (dict(method="multiple-shooting", rtol=1.0), "rtol"),
    ],
)
def test_bad_input(ski_a, kw, field):
    with pytest.raises(sc.InputError, match=f"^{field}: "):
        sc.equilibrium(ski_a, SNOW, Fz=1000, edging_angle_deg=30, **kw)


def test_says_so_when_it_does_not_converge(ski_a):
    e = sc.equilibrium(ski_a, SNOW, method="multiple-shooting", max_iter=8, **CASE)
    assert not e.converged
    assert e.message.startswith("multiple-shooting (groove law): no convergence in 8 Newton iterations")


def test_hard_snow_balances_and_agrees_with_fe(ski_a):
    """k = 1e9, k_u = 1e10, 60°: the post-processing (floor from the shooting's states on
    a fine grid and the stations) finds the solution balanced, and FE-1600 agrees to
    1e-5 of Mx (measured 3e-6)."""
    snow = GrooveSnow(1e9, 1e10)
    kw = dict(Fz=1200.0, edging_angle_deg=60.0)
    ms = sc.equilibrium(ski_a, snow, method="multiple-shooting", **kw)
    assert ms.converged, ms.message
    assert abs(ms.force_residual) < 1e-4 * kw["Fz"]  # measured 0.034 N
    fe = sc.equilibrium(ski_a, snow, n_elements=1600, **kw)
    assert abs(fe.Mx - ms.Mx) < 1e-5 * ms.Mx


def test_edging_moment_given(ski_a, shot):
    """With Mx given (the shooting's own Mx) the shooting returns the same edging angle."""
    ms = shot[1e-9]
    e = sc.equilibrium(ski_a, SNOW, Fz=CASE["Fz"], Mx=ms.Mx, method="multiple-shooting", rtol=1e-9)
    assert e.converged, e.message
    assert abs(math.degrees(float(np.interp(0.0, e.x, e.phi))) - 45.0) < 1e-6


def test_same_solution_on_fewer_segments(ski_a, shot):
    """The floors chained from segment to segment: 6 segments (at most 0.3 m) give the
    solution of the default 29 (at most two decay lengths of k_u), to 1e-9 of Mx
    (measured 3e-12)."""
    from skicarve.solvers.shooting_groove import GrooveShootingProblem, solve_groove_multiple

    ms = shot[1e-9]
    disc = solve_equilibrium(ski_a, sc.LinearSnow(1e8), n_elements=100, **CASE).disc
    prob = GrooveShootingProblem(
        disc.arrays, SNOW, Fz=CASE["Fz"], My=0.0, boot_half_length=disc.boot_half_length, sigma=1.0, rtol=1e-9
    )
    nodes = prob.nodes(0.3)
    assert nodes.size == 7
    Y0 = np.column_stack([np.interp(nodes, ms.x, f) for f in (ms.h, ms.psi, ms.M, ms.Q, ms.phi, ms.N)])
    Y0[:, [0, 1, 4]] *= 0.98  # not the answer
    r = solve_groove_multiple(prob, nodes, Y0, 0.9 * ms.Mx, phi0=math.radians(CASE["edging_angle_deg"]))
    assert r.converged, r.message
    assert abs(r.Mx - ms.Mx) < 1e-9 * ms.Mx


def test_auto_compiles_rather_than_refuse_while_a_background_build_runs(ski_a, monkeypatch, caplog, capsys):
    # "auto" serves the numpy code while the kernels are built in the background; the
    # groove shooting has no numpy path, and it was refused ("needs the compiled kernels",
    # naming 'backend') with numba installed (user trial D5)
    from skicarve.cli import main
    from skicarve.solvers import backend

    monkeypatch.setattr(backend, "may_load", lambda: False)  # a background build is running
    assert backend.kernels("auto") is None
    with caplog.at_level("WARNING", logger="skicarve.analyses.drivers"):
        res = sc.equilibrium(ski_a, SNOW, **CASE, method="multiple-shooting", backend="auto")
    assert res.converged and res.method == "multiple-shooting"
    assert "compiling them now" in caplog.text
    ref = sc.equilibrium(ski_a, SNOW, **CASE, method="multiple-shooting", backend="numba")
    # (its linear start ran on the numpy code: the same solution to round-off)
    assert res.turn_radius == pytest.approx(ref.turn_radius, rel=1e-10)
    assert res.Mx == pytest.approx(ref.Mx, rel=1e-10)
    capsys.readouterr()
    rc = main(["solve", "A", "--Fz", "1200", "--edging-angle", "45", "--law", "groove",
               "--method", "multiple-shooting"])  # fmt: skip
    out, err = capsys.readouterr()
    assert rc == 0 and err == "" and "multiple-shooting" in out
