"""Turn dynamics, the skiing equation, the equilibrium turn and the turn CLI."""

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import skicarve as sc
from skicarve import dynamics
from skicarve.cli import main
from skicarve.model.constants import GRAVITY


@settings(max_examples=200, deadline=None)
@given(R=st.floats(8, 40), v=st.floats(1, 25), a=st.floats(0.02, 0.6), b=st.floats(0.0, math.pi))
def test_skiing_equation_root(R, v, a, b):
    try:
        r = dynamics.skiing_equation_radius(R, v, a, b)
    except sc.NoCarvedTurnError:
        return
    A = math.cos(a) ** 2 + math.sin(a) ** 2 * math.cos(b) ** 2
    resid = (
        r * r * A
        - 2 * r * v * v / GRAVITY * math.sin(a) * math.cos(b)
        + v**4 / GRAVITY**2
        - R * R * math.cos(a) ** 2
    )
    assert abs(resid) < 1e-9 * R * R
    N = dynamics.normal_force(80.0, a)
    L = dynamics.lateral_force(80.0, v, r, a, b)
    phi = dynamics.edging_angle(N, L)
    assert math.isclose(r, R * math.cos(phi), rel_tol=1e-9)


@pytest.mark.parametrize("b", [0.0, 45.0, 90.0, 135.0, 170.0])
def test_limit_speed(b):
    """Below 90° the limit is where the discriminant of Eq. 12 vanishes; beyond 90°
    the physical root reaches r = 0 (φ = 90°) first."""
    R, a, beta = 15.8, math.radians(20), math.radians(b)
    vl = dynamics.carving_speed_limit(R, a, beta)
    if b <= 90:
        assert abs(dynamics.skiing_equation_discriminant(R, vl, a, beta)) < 1e-9
    r_below = dynamics.skiing_equation_radius(R, vl * (1 - 1e-6), a, beta)
    if b > 90:
        assert r_below < 1e-4 * R
    with pytest.raises(sc.NoCarvedTurnError) as exc:
        dynamics.skiing_equation_radius(R, vl * (1 + 1e-6), a, beta)
    assert exc.value.speed_limit == pytest.approx(vl)


@pytest.fixture(scope="module")
def ski_a():
    return sc.builtin_ski("A")


def test_turn_is_self_consistent(ski_a):
    t = sc.carved_turn(ski_a, mass=80, speed=9, slope_deg=20, traverse_deg=90)
    assert t.converged
    N = dynamics.normal_force(80, math.radians(20))
    L = dynamics.lateral_force(80, 9, t.radius, math.radians(20), math.radians(90))
    eq = sc.equilibrium(
        ski_a, sc.LinearSnow(), Fz=float(np.hypot(N, L)), edging_angle_deg=math.degrees(math.atan2(L, N))
    )
    assert abs(eq.turn_radius - t.radius) < 1e-5 * t.radius


def test_secant_agrees_with_fixed_point_and_needs_fewer_solves(ski_a):
    a = sc.carved_turn(ski_a, mass=80, speed=9, slope_deg=20, traverse_deg=135)
    b = sc.carved_turn(ski_a, mass=80, speed=9, slope_deg=20, traverse_deg=135, method="fixed-point")
    assert a.converged and b.converged
    assert abs(a.radius - b.radius) < 1e-4 * a.radius
    assert a.iterations < b.iterations


@pytest.mark.parametrize("name", ["A", "B"])
def test_paper_qualitative_findings(name):
    ski = sc.builtin_ski(name)
    for v in (9, 10):
        turns = [sc.carved_turn(ski, mass=80, speed=v, slope_deg=20, traverse_deg=b) for b in (45, 90, 135)]
        r = [t.radius for t in turns]
        assert r[0] > r[1] > r[2]
        assert all(t.radius < t.r_seq for t in turns)
        c = [t.contact_ratio for t in turns]
        p = [t.max_pressure for t in turns]
        assert c[0] > c[1] > c[2] and p[0] < p[1] < p[2]
    r9 = sc.carved_turn(ski, mass=80, speed=9, slope_deg=20, traverse_deg=90).radius
    r10 = sc.carved_turn(ski, mass=80, speed=10, slope_deg=20, traverse_deg=90).radius
    assert r10 < r9


def test_angulation_edges_more_and_tightens(ski_a):
    a = sc.carved_turn(ski_a, mass=80, speed=9, slope_deg=20, traverse_deg=90)
    b = sc.carved_turn(ski_a, mass=80, speed=9, slope_deg=20, traverse_deg=90, angulation_deg=5)
    assert b.edging_angle_deg > a.edging_angle_deg and b.radius < a.radius


@pytest.mark.parametrize(
    "kw,field",
    [
        (dict(angulation_deg=-3), "angulation_deg"),
        (dict(mass=-1), "mass"),
        (dict(speed=0), "speed"),
        (dict(traverse_deg=200), "traverse_deg"),
        (dict(slope_deg=75), "slope_deg"),
    ],
)
def test_bad_turn_input(ski_a, kw, field):
    args = dict(mass=80, speed=9, slope_deg=20, traverse_deg=90)
    args.update(kw)
    with pytest.raises(sc.InputError, match=f"^{field}"):
        sc.carved_turn(ski_a, **args)


def test_impossible_turn_api_and_cli(ski_a, capsys):
    with pytest.raises(sc.NoCarvedTurnError) as exc:
        sc.carved_turn(ski_a, mass=80, speed=14, slope_deg=20, traverse_deg=90)
    assert exc.value.speed_limit is not None
    assert main(["turn", "A", "--mass", "80", "--speed", "14", "--slope", "20"]) == 4
    assert "limit" in capsys.readouterr().err


def test_cli_turn_json_and_bad_input(capsys):
    assert (
        main(["turn", "A", "--mass", "80", "--speed", "9", "--slope", "20", "--traverse", "90", "--json"])
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {
        "converged",
        "iterations",
        "normal_force_N",
        "lateral_force_N",
        "total_force_N",
        "edging_moment_Nm",
        "edging_angle_deg",
        "turn_radius_m",
        "r_seq_m",
        "r_hard_m",
        "r_soft_m",
        "contact_ratio",
        "max_pressure_kPa",
        "message",
        "reintegrated_force_residual_N",
    }
    assert main(["turn", "A", "--mass", "80", "--speed", "9", "--slope", "20", "--angulation", "-2"]) == 2
    assert "angulation" in capsys.readouterr().err
    assert main(["turn", "A", "--mass", "80", "--speed", "9", "--slope", "20", "--traverse", "10:5:1"]) == 2


def test_sweep_stops_cleanly(tmp_path, capsys):
    csvp = tmp_path / "s.csv"
    # the sweep stops part-way: exit 5 (partial), the reason on stderr, the CSV says so
    assert (
        main(
            [
                "turn",
                "A",
                "--mass",
                "80",
                "--speed",
                "12.1",
                "--slope",
                "20",
                "--traverse",
                "0:180:30",
                "--csv",
                str(csvp),
            ]
        )
        == 5
    )
    cap = capsys.readouterr()
    assert "β [deg]" in cap.out and "stopped" not in cap.out
    assert cap.err.count("\n") == 1 and "partial result" in cap.err and "90°" in cap.err
    lines = csvp.read_text().splitlines()
    assert lines[0].startswith("traverse_deg,") and lines[-1].startswith("# partial")
    assert len(lines) == 1 + 3 + 1  # 0, 30, 60 degrees
    sw = sc.turn_sweep(
        sc.builtin_ski("A"), mass=80, speed=12.1, slope_deg=20, traverse_deg=np.arange(0, 181, 30)
    )
    assert sw.stopped_at is not None and "90°" in sw.stop_reason
    assert len(sw.turns) >= 1


def test_schuss(ski_a):
    s = sc.schuss(ski_a, mass=80, slope_deg=20)
    assert s.converged and s.radius is None
    assert abs(s.total_force - 80 * GRAVITY * math.cos(math.radians(20))) < 1e-9
