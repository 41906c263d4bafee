"""API arguments at their edges (issue 12): each bad argument is an InputError naming
it; the skiing equation's speed limits against their closed forms; messages."""

from __future__ import annotations

import math

import numpy as np
import pytest

import skicarve as sc
from skicarve._errors import InputError, clip, number_array
from skicarve.analyses.result import MAX_PENETRATION, outside_model_message
from skicarve.model import dynamics

G = sc.GRAVITY


@pytest.fixture(scope="module")
def ski():
    return sc.builtin_ski("A")


@pytest.mark.parametrize(
    "kw,field",
    [
        (dict(max_iter=0), "max_iter"),
        (dict(max_iter=2.5), "max_iter"),
        (dict(max_iter=True), "max_iter"),
        (dict(n_width=-3), "n_width"),
        (dict(n_width="41"), "n_width"),
        (dict(tol=0.0), "tol"),
        (dict(Fz=True), "Fz"),
        (dict(Fz="1000"), "Fz"),
        (dict(Fz=[1000.0]), "Fz"),
        (dict(edging_angle_deg=float("nan")), "edging_angle_deg"),
    ],
)
def test_equilibrium_arguments(ski, kw, field):
    args = dict(Fz=1000.0, edging_angle_deg=30.0)
    args.update(kw)
    with pytest.raises(InputError) as exc:
        sc.equilibrium(ski, sc.LinearSnow(), **args)
    assert exc.value.field == field


@pytest.mark.parametrize(
    "call,field",
    [
        (lambda s: sc.turn_sweep(s, mass=80, speed=9, slope_deg=20, traverse_deg=90), "traverse_deg"),
        (lambda s: sc.turn_sweep(s, mass=80, speed=9, slope_deg=20, traverse_deg="0:90:10"), "traverse_deg"),
        (lambda s: sc.turn_sweep(s, mass=80, speed=9, slope_deg=20, traverse_deg=[0, 200]), "traverse_deg"),
        (
            lambda s: sc.carved_turn(s, mass=80, speed=9, slope_deg=20, traverse_deg=90, max_iter=0),
            "max_iter",
        ),
        (lambda s: sc.carved_turn(s, mass=True, speed=9, slope_deg=20, traverse_deg=90), "mass"),
        (lambda s: sc.builtin_ski([]), "ski"),
        (lambda s: sc.builtin_ski(None), "ski"),
        (lambda s: s.replace(name={"a": 1}), "name"),
        (lambda s: s.replace(EI=list(s.EI[:-1]) + [True]), "EI"),
        (lambda s: s.replace(EI=[str(v) for v in s.EI]), "EI"),
        (lambda s: s.replace(EI=5.0), "EI"),
        (
            lambda s: sc.Ski.from_mass(
                x=s.x, half_width=s.half_width, camber=s.camber, EI=s.EI, GJ=s.GJ, mass=True
            ),
            "mass",
        ),
    ],
)
def test_api_arguments(ski, call, field):
    with pytest.raises(InputError) as exc:
        call(ski)
    assert exc.value.field == field
    assert len(str(exc.value)) <= 200 and "\n" not in str(exc.value)


def test_speed_limits_of_the_skiing_equation_are_the_closed_forms():
    """Eq. 12 has a physical root with L >= 0 exactly for v_min <= v <= v_max:
    v_min² = g R sin α cos β (L = 0 at r = R) and, for cos β >= 0,
    v_max⁴ = g² R² (cos²α + sin²α cos²β) (the discriminant vanishes)."""
    rng = np.random.default_rng(12)
    for _ in range(200):
        R = rng.uniform(5.0, 40.0)
        a = math.radians(rng.uniform(1.0, 50.0))
        b = math.radians(rng.uniform(0.0, 89.0))
        vmin = math.sqrt(G * R * math.sin(a) * math.cos(b))
        vmax = math.sqrt(G * R * math.sqrt(math.cos(a) ** 2 + math.sin(a) ** 2 * math.cos(b) ** 2))
        assert dynamics.carving_speed_min(R, a, b) == pytest.approx(vmin, rel=1e-14)
        assert dynamics.carving_speed_limit(R, a, b) == pytest.approx(vmax, rel=1e-14)
        r = dynamics.skiing_equation_radius(R, vmin * (1 + 1e-6), a, b)
        assert r == pytest.approx(R, rel=1e-4)  # φ ≈ 0 just above v_min
        assert dynamics.lateral_force(1.0, vmin * (1 + 1e-6), r, a, b) >= 0
        dynamics.skiing_equation_radius(R, vmax * (1 - 1e-9), a, b)
        with pytest.raises(sc.NoCarvedTurnError) as slow:
            dynamics.skiing_equation_radius(R, vmin * (1 - 1e-6), a, b)
        assert slow.value.min_speed == pytest.approx(vmin, rel=1e-14)
        assert "too slow" in str(slow.value) and "at least" in str(slow.value)
        with pytest.raises(sc.NoCarvedTurnError) as fast:
            dynamics.skiing_equation_radius(R, vmax * (1 + 1e-6), a, b)
        assert fast.value.speed_limit == pytest.approx(vmax, rel=1e-14)
        assert fast.value.min_speed is None
    # the second half of the turn has no lower limit
    assert dynamics.carving_speed_min(15.0, 0.3, math.radians(120.0)) == 0.0


def test_sweep_reason_when_no_angle_carves(ski):
    """'no carved turn before 80°' when 80° itself failed was wrong: the reason names the
    range that failed, up to the last angle."""
    sw = sc.turn_sweep(ski, mass=80, speed=4.0, slope_deg=20, traverse_deg=[0, 20, 40])
    assert not sw.turns and "from 0° to 40°" in sw.stop_reason and "before" not in sw.stop_reason


def test_messages():
    assert "100.4 mm" in outside_model_message(MAX_PENETRATION + 4e-4)
    txt = outside_model_message(MAX_PENETRATION * (1 + 1e-7))
    assert txt.split(" mm deep")[0].split()[-1] != f"{MAX_PENETRATION * 1e3:g}"
    exc = InputError("x", "y" * 30000)
    assert len(str(exc)) <= 200 and str(exc).endswith("…")
    assert clip("a\nb") == "a b"
    with pytest.raises(InputError, match="found bool"):
        number_array("EI", [1.0, np.True_])


def test_range_bound_text_of_infinite_and_ordinary_bounds():
    from skicarve._errors import bound

    # Written out by hand: the forms the error messages promise.
    assert [bound(v) for v in (1e5, 1e10, 2.5e-4, 0.3, 0.0, -1e6)] == [
        "1e5",
        "1e10",
        "2.5e-4",
        "0.3",
        "0",
        "-1e6",
    ]
    assert bound(float("inf")) == "inf"
    assert bound(-float("inf")) == "-inf"
