"""CLI paths the session-11 review found untested: a turn or solve that did not converge
(forced, so that the check does not depend on a case the solver happens to fail on), the
multi-angle turn's "- (did not converge)" cell and its re-integration warning, and
``limit``/``diagram`` passing ``--n-elements`` to the library.

The forced cases wrap the library's own result with :func:`dataclasses.replace` (a
non-zero status), so what is checked is the CLI's handling of
an unconverged result, not the solver. The other checks compare the CLI's output with
the library's result computed separately.
"""

from __future__ import annotations

import csv
import dataclasses
import json

import numpy as np
import pytest
from helpers import run_cli

import skicarve as sc
import skicarve.analyses.limits as limits_mod
import skicarve.analyses.turn as turn_mod
import skicarve.cli._solve as solve_mod
from skicarve.analyses.result import NOT_CONVERGED
from skicarve.analyses.turn_result import RADIUS_NOT_CONVERGED
from skicarve.cli import build_parser
from skicarve.cli._common import EXIT_NOT_CONVERGED
from skicarve.cli._snow_ski import snow_from_args
from skicarve.model.constants import GRAVITY

TURN = ["turn", "A", "--mass", "80", "--speed", "9", "--slope", "20"]
FORCED = "forced by the test: the turn-radius iteration did not converge"


def _snow(argv):
    return snow_from_args(build_parser().parse_args([str(a) for a in argv]))


def _unconverged(t):
    return dataclasses.replace(t, status=RADIUS_NOT_CONVERGED, message=FORCED)


def test_forced_unconverged_turn_prints_no_numbers_and_no_verdict(capsys, monkeypatch):
    real = turn_mod.carved_turn
    monkeypatch.setattr(turn_mod, "carved_turn", lambda *a, **k: _unconverged(real(*a, **k)))
    argv = [*TURN, "--traverse", "90", "--snow", "medium"]
    rc, out, err = run_cli(capsys, *argv)
    assert rc == EXIT_NOT_CONVERGED
    assert FORCED in out and "did not converge" in err, (out, err)
    assert "carves" not in out and "skids" not in out, out
    assert "turn radius" not in out and "max pressure" not in out, out
    rc, out, _ = run_cli(capsys, *argv, "--json")
    assert rc == EXIT_NOT_CONVERGED
    data = json.loads(out)
    assert data["converged"] is False and data["message"] == FORCED
    assert data["verdict"] is None and data["skid_status"] is None


def test_forced_unconverged_solve_json_has_converged_false_and_the_message(capsys, monkeypatch):
    real = solve_mod.equilibrium
    why = "forced by the test: no convergence"

    def fake(*a, **k):
        return dataclasses.replace(real(*a, **k), status=NOT_CONVERGED, message=why)

    monkeypatch.setattr(solve_mod, "equilibrium", fake)
    rc, out, err = run_cli(capsys, "solve", "A", "--Fz", "1200", "--json")
    assert rc == EXIT_NOT_CONVERGED
    data = json.loads(out)
    assert data["converged"] is False and data["message"] == why
    rc, out, err = run_cli(capsys, "solve", "A", "--Fz", "1200")
    assert rc == EXIT_NOT_CONVERGED and why in err, err


def test_sweep_marks_the_unconverged_row_and_keeps_the_others(capsys, monkeypatch):
    """A sweep whose second of three turns did not converge: that row's verdict cell reads
    "- (did not converge)" and its converged column NO; the others keep their verdicts;
    the exit code says not converged; the JSON row has converged false."""
    real = turn_mod.turn_sweep

    def fake(*a, **k):
        sweep = real(*a, **k)
        turns = list(sweep.turns)
        turns[1] = _unconverged(turns[1])
        return dataclasses.replace(sweep, turns=turns)

    monkeypatch.setattr(turn_mod, "turn_sweep", fake)
    argv = [*TURN, "--traverse", "80:90:5", "--snow", "medium"]
    rc, out, err = run_cli(capsys, *argv)
    assert rc == EXIT_NOT_CONVERGED, err
    rows = [line for line in out.splitlines() if line.strip()[:2] in ("80", "85", "90")]
    assert len(rows) == 3, out
    assert "- (did not converge)" in rows[1] and " NO " in rows[1], rows[1]
    for r in (rows[0], rows[2]):
        assert "did not converge" not in r and " yes " in r, r
        assert ("carves" in r) or ("skids" in r), r
    rc, out, _ = run_cli(capsys, *argv, "--json")
    data = json.loads(out)
    assert [t["converged"] for t in data["turns"]] == [True, False, True]


def test_sweep_warns_once_about_the_reintegrated_miss_of_its_turns(capsys):
    """The k_u = inf fall-line turns on hard snow miss their re-integrated balance by more
    than 1 % (session 11's trial: 9 % at 90°); a two-angle sweep prints one warning line
    that counts the library's turns above 1 % and names the first of them."""
    ski = sc.builtin_ski("A")
    extra = ["--law", "groove", "--snow", "hard", "--unloading-stiffness", "inf"]
    argv = [*TURN, "--traverse", "85:90:5", *extra]
    sweep = sc.turn_sweep(ski, _snow(argv), mass=80, speed=9, slope_deg=20, traverse_deg=[85, 90])
    over = []
    for b, t in zip(sweep.traverse_deg, sweep.turns, strict=True):
        miss = t.equilibrium.reintegrated_force_residual
        if t.converged and miss is not None and abs(miss) > 0.01 * (t.equilibrium.Fz + ski.mass * GRAVITY):
            over.append(float(b))
    assert over, "the case no longer misses by 1 %: pick another one"
    rc, out, err = run_cli(capsys, *argv)
    assert rc == 0, err
    warned = [line for line in err.splitlines() if line.startswith("skicarve: warning:")]
    assert len(warned) == 1, err
    assert f"{len(over)} of 2 turns (first at {over[0]:g}°)" in warned[0], warned[0]
    assert "--n-elements; now 200" in warned[0]


def test_limit_passes_n_elements_to_the_library(capsys):
    ski = sc.builtin_ski("A")
    argv = ["limit", "A", "--mass", "80", "--slope", "20", "--traverse", "90", "--snow", "medium"]
    lib60 = limits_mod.carving_limit(ski, _snow(argv), 80, 20, 90, n_elements=60)
    lib200 = limits_mod.carving_limit(ski, _snow(argv), 80, 20, 90)
    assert lib60.speed != lib200.speed  # the element count matters here
    rc, out, err = run_cli(capsys, *argv, "--n-elements", "60", "--json", "--quiet")
    assert rc == 0, err
    assert json.loads(out)[0]["limit_speed_m_s"] == pytest.approx(lib60.speed, rel=1e-9)


def test_diagram_passes_n_elements_to_the_library(capsys, tmp_path):
    ski = sc.builtin_ski("A")
    out_png, out_csv = tmp_path / "d.png", tmp_path / "d.csv"
    argv = ["diagram", "A", "--mass", "80", "--slope", "20", "--traverse", "80:90:10"]
    argv += ["--speeds", "5:12:2", "--snow", "medium"]
    case = dict(mass=80, slope_deg=20, speeds=[5.0, 12.0], traverse_deg=[80.0, 90.0])
    lib60 = sc.carving_diagram(ski, _snow(argv), n_elements=60, **case)
    lib200 = sc.carving_diagram(ski, _snow(argv), **case)
    assert not np.allclose(lib60.max_pressure, lib200.max_pressure, rtol=1e-6, equal_nan=True)
    rc, _, err = run_cli(capsys, *argv, "--n-elements", "60", "--out", out_png, "--csv", out_csv, "--quiet")
    assert rc == 0, err
    with open(out_csv) as fh:
        rows = [r for r in csv.DictReader(fh)]
    got = {(float(r["traverse_deg"]), float(r["speed_m_s"])): float(r["max_pressure_kPa"]) for r in rows}
    for i, b in enumerate(lib60.traverse_deg):
        for j, v in enumerate(lib60.speed):
            assert got[(float(b), float(v))] == pytest.approx(lib60.max_pressure[i, j] / 1e3, abs=0.006)
