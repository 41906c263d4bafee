"""The carving diagram checks its cells' turns against the independently re-integrated
balance, as ``turn`` and ``limit`` do (the groove law without spring-back: the user trial
of session 12 found the diagram silent where a turn warns). Each cell's miss is compared
with the same turn solved alone (outside the diagram's warm-started rows), and the CLI's
warning with the library's cells; the other laws carry no such figure."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import run_cli

import skicarve as sc
from skicarve.analyses.groove_balance import REINTEGRATION_WARN
from skicarve.model.constants import GRAVITY

SPEEDS, ANGLES = [8.0, 12.0], [60.0, 90.0]
NO_SPRING_BACK = sc.GrooveSnow(1e8, math.inf)


@pytest.fixture(scope="module")
def diag():
    return sc.carving_diagram(
        sc.builtin_ski("A"), NO_SPRING_BACK, mass=80, slope_deg=20, speeds=SPEEDS, traverse_deg=ANGLES
    )


def test_each_cell_carries_its_turns_reintegrated_miss(diag):
    ski = sc.builtin_ski("A")
    assert diag.reintegrated_miss is not None and (diag.status == 0).all()
    for i, b in enumerate(ANGLES):
        for j, v in enumerate(SPEEDS):
            alone = sc.carved_turn(ski, NO_SPRING_BACK, mass=80, speed=v, slope_deg=20, traverse_deg=b)
            eq = alone.equilibrium
            share = eq.reintegrated_force_residual / (eq.Fz + ski.mass * GRAVITY)
            # the same turn to within the radius search's tolerance (0.2 % of the load)
            assert diag.reintegrated_miss[i, j] == pytest.approx(share, abs=2e-3)


@pytest.mark.parametrize("snow", [sc.GrooveSnow(1e8), sc.LinearSnow(1e8)], ids=["groove", "linear"])
def test_laws_without_the_figure_have_none(snow):
    d = sc.carving_diagram(
        sc.builtin_ski("A"), snow, mass=80, slope_deg=20, speeds=SPEEDS, traverse_deg=ANGLES
    )
    assert d.reintegrated_miss is None


def test_cli_warns_with_the_count_of_cells_that_miss(diag, tmp_path, capsys):
    argv = ["diagram", "A", "--mass", "80", "--slope", "20", "--law", "groove", "--k", "1e8"]
    argv += ["--unloading-stiffness", "inf", "--speeds", "8:12:2", "--traverse", "60:90:30"]
    rc, out, err = run_cli(capsys, *argv, "--out", str(tmp_path / "d.png"))
    assert rc == 0, err
    warned = [line for line in err.splitlines() if line.startswith("skicarve: warning:")]
    n_bad = int((np.abs(diag.reintegrated_miss) > REINTEGRATION_WARN).sum())
    assert n_bad == 4  # (measured 2026-12-21: ski A at 200 elements misses 6.4-8.8 % in all four)
    assert len(warned) == 1 and f"{n_bad} of 4 carved cells" in warned[0] and "--n-elements" in warned[0]
    assert "verdicts: none" in out  # no strengths: no line of zero counts
