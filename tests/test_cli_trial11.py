"""Defects of the session-11 user trial (helper "gcli"): ``turn``/``limit``/``diagram``
without ``--n-elements`` and a non-converged turn printing a verdict (D3), ``turn`` silent
about a re-integrated balance that ``solve`` warns about, and ``solve --json`` without that
balance (D4), ``solve --json`` without ``message`` (D5), a round-off edging angle printed
as -1.8e-33 deg (D8). Each case runs through ``skicarve.cli.main`` in-process; the checks
are exit codes, the presence of lines and keys, and the library's own result computed
separately (not the CLI's printed numbers)."""

from __future__ import annotations

import json

import pytest
from helpers import assert_one_line_error, run_cli

import skicarve as sc
from skicarve.cli import build_parser
from skicarve.cli._common import EXIT_NOT_CONVERGED, ROUNDOFF_ANGLE, fmt_angle
from skicarve.cli._snow_ski import snow_from_args
from skicarve.model.constants import GRAVITY

#: The trial's non-converged groove turn (D3) and its k_u = inf fall-line turn (D4).
D3_TURN = ["turn", "A", "--mass", "80", "--speed", "3.786", "--slope", "20", "--traverse", "75"]
D4_TURN = ["turn", "A", "--mass", "80", "--speed", "9", "--slope", "20", "--traverse", "90"]
GROOVE_HARD = ["--law", "groove", "--snow", "hard"]


def _snow(argv):
    """The snow law the CLI builds from ``argv`` (to run the library on the same case)."""
    return snow_from_args(build_parser().parse_args([str(a) for a in argv]))


# ------------------------------------------------------------ D3: --n-elements
@pytest.mark.parametrize(
    "argv",
    [
        ["turn", "A", "--mass", "80", "--speed", "10", "--slope", "20"],
        ["limit", "A", "--mass", "80", "--slope", "20"],
        ["diagram", "A", "--mass", "80", "--slope", "20"],
    ],
    ids=["turn", "limit", "diagram"],
)
@pytest.mark.parametrize("bad", ["9", "100001", "2.5"])
def test_n_elements_is_a_flag_with_solves_range(capsys, argv, bad):
    rc, _, err = run_cli(capsys, *argv, "--n-elements", bad)
    assert_one_line_error(rc, err, "--n-elements")
    # the same refusal as solve's (its range, or its "whole number")
    rc_s, _, err_s = run_cli(capsys, "solve", "A", "--Fz", "1200", "--n-elements", bad)
    assert rc_s == 2
    if bad != "2.5":
        for e in (err, err_s):
            assert "expected [10, 100000]" in e.replace("1e+05", "100000"), e


def test_turn_n_elements_reaches_the_library(capsys):
    """The CLI's turn at 60 elements is the library's turn at 60 elements (and differs
    from the default 200, so the flag is not ignored)."""
    ski = sc.builtin_ski("A")
    argv = [*D4_TURN, "--n-elements", "60", "--json"]
    case = dict(mass=80, speed=9, slope_deg=20, traverse_deg=90)
    lib60 = sc.carved_turn(ski, _snow(argv), n_elements=60, **case)
    lib200 = sc.carved_turn(ski, _snow(argv), **case)
    assert lib60.radius != lib200.radius
    rc, out, err = run_cli(capsys, *argv)
    assert rc == 0, err
    assert json.loads(out)["turn_radius_m"] == pytest.approx(lib60.radius, rel=1e-9)


def test_unconverged_turn_says_so_and_prints_no_carving_verdict(capsys):
    """The trial's D3 case: the library's turn does not converge there (checked first), so
    the CLI exits 3, says "did not converge" and no row reads "carves"."""
    lib = sc.carved_turn(
        sc.builtin_ski("A"),
        _snow([*D3_TURN, *GROOVE_HARD]),
        mass=80,
        speed=3.786,
        slope_deg=20,
        traverse_deg=75,
    )
    if lib.converged:
        pytest.skip("the groove solver now converges on the trial's case; nothing to check")
    rc, out, err = run_cli(capsys, *D3_TURN, *GROOVE_HARD)
    assert rc == EXIT_NOT_CONVERGED
    assert "carves" not in out and "skids" not in out, out
    assert "did not converge" in out and "did not converge" in err, (out, err)
    rc, out, err = run_cli(capsys, *D3_TURN, *GROOVE_HARD, "--json")
    assert rc == EXIT_NOT_CONVERGED
    data = json.loads(out)
    assert data["converged"] is False and data["message"] == lib.message
    assert data.get("verdict") is None


# ------------------------------------------------ D4: the re-integrated balance
def _share(turn, ski) -> float | None:
    """The library's independently re-integrated force miss of a turn's equilibrium as a
    share of its load (N plus the ski's weight), or None when not computed."""
    miss = turn.equilibrium.reintegrated_force_residual
    if miss is None:
        return None
    return abs(miss) / (turn.equilibrium.Fz + ski.mass * GRAVITY)


@pytest.mark.parametrize(
    ("extra", "law"),
    [
        (["--unloading-stiffness", "inf", "--snow", "hard"], "groove-inf"),  # the trial's D4
        (["--snow", "hard"], "groove"),  # the default k_u
        (["--snow", "hard"], "linear"),  # not computed
    ],
)
def test_turn_warns_exactly_when_the_reintegrated_miss_exceeds_1_percent(capsys, extra, law):
    ski = sc.builtin_ski("A")
    argv = [*D4_TURN, *extra] + (["--law", "groove"] if law != "linear" else [])
    lib = sc.carved_turn(ski, _snow(argv), mass=80, speed=9, slope_deg=20, traverse_deg=90)
    assert lib.converged
    share = _share(lib, ski)
    if law == "linear":
        assert share is None
    rc, out, err = run_cli(capsys, *argv)
    assert rc == 0, err
    warned = [line for line in err.splitlines() if line.startswith("skicarve: warning:")]
    assert len(warned) == (1 if share is not None and share > 0.01 else 0), (share, err)
    if warned:
        assert "--n-elements" in warned[0]
    rc, out, _ = run_cli(capsys, *argv, "--json")
    data = json.loads(out)
    assert "reintegrated_force_residual_N" in data
    miss = lib.equilibrium.reintegrated_force_residual
    if miss is None:
        assert data["reintegrated_force_residual_N"] is None
    else:
        assert data["reintegrated_force_residual_N"] == pytest.approx(miss, rel=1e-9)


def test_the_trial_d4_turn_is_a_case_that_warns(capsys):
    """The trial's figure: -84 N of ~900 N (9.3 %) in the k_u = inf fall-line turn; the
    library's value must still exceed 1 % for the test above to check a warning."""
    ski = sc.builtin_ski("A")
    snow = _snow([*D4_TURN, *GROOVE_HARD, "--unloading-stiffness", "inf"])
    lib = sc.carved_turn(ski, snow, mass=80, speed=9, slope_deg=20, traverse_deg=90)
    share = _share(lib, ski)
    assert share is not None and share > 0.01


@pytest.mark.parametrize("law", ["linear", "groove"])
def test_solve_json_has_the_reintegrated_residual(capsys, law):
    ski = sc.builtin_ski("A")
    argv = ["solve", "A", "--Fz", 1200, "--edging-angle", 45, "--snow", "medium", "--law", law, "--json"]
    lib = sc.equilibrium(ski, _snow(argv), Fz=1200, edging_angle_deg=45)
    rc, out, err = run_cli(capsys, *argv)
    assert rc == 0, err
    data = json.loads(out)
    assert "reintegrated_force_residual_N" in data
    if lib.reintegrated_force_residual is None:
        assert data["reintegrated_force_residual_N"] is None
    else:
        assert data["reintegrated_force_residual_N"] == pytest.approx(
            lib.reintegrated_force_residual, rel=1e-9
        )


# --------------------------------------------------------------- D5: message
def test_solve_json_of_an_unconverged_result_has_converged_and_message(capsys):
    ski = sc.builtin_ski("A")
    argv = ["solve", "A", "--Fz", 1200, "--edging-angle", 89, "--snow", "medium", "--law", "groove", "--json"]
    lib = sc.equilibrium(ski, _snow(argv), Fz=1200, edging_angle_deg=89)
    if lib.converged:
        pytest.skip("the groove solver now converges at 89 deg; nothing to check")
    rc, out, _ = run_cli(capsys, *argv)
    assert rc == EXIT_NOT_CONVERGED
    data = json.loads(out)
    assert data["converged"] is False
    assert data["message"] == lib.message and data["message"]


def test_solve_and_turn_json_of_converged_results_have_a_message(capsys):
    rc, out, _ = run_cli(capsys, "solve", "A", "--Fz", 1200, "--json")
    assert rc == 0 and json.loads(out)["converged"] is True and "message" in json.loads(out)
    rc, out, _ = run_cli(capsys, *D4_TURN, "--json")
    assert rc == 0 and json.loads(out)["converged"] is True and "message" in json.loads(out)


# ------------------------------------------------------- D8: round-off angles
def test_fmt_angle_prints_round_off_as_zero_and_keeps_real_angles():
    assert fmt_angle(-1.842e-33) == "0 deg"
    assert fmt_angle(ROUNDOFF_ANGLE) == "0 deg"
    assert fmt_angle(-1e-8) == "-1e-08 deg"
    assert fmt_angle(44.1) == "44.1 deg"
    assert fmt_angle(None) == "—"


def test_multiple_shooting_schuss_prints_zero_edging_angle_and_json_keeps_it(capsys):
    argv = [
        "solve",
        "A",
        "--Fz",
        1200,
        "--snow",
        "medium",
        "--law",
        "groove",
        "--method",
        "multiple-shooting",
    ]
    rc, out, err = run_cli(capsys, *argv)
    assert rc == 0, err
    (row,) = [line for line in out.splitlines() if "edging angle" in line]
    assert row.split()[-2:] == ["0", "deg"], row
    rc, out, _ = run_cli(capsys, *argv, "--json")
    phi = json.loads(out)["edging_angle_deg"]
    assert abs(phi) <= ROUNDOFF_ANGLE  # schuss: zero by symmetry, raw value kept
