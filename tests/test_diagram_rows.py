"""The carving diagram's rows share what they solved (``analyses.diagram._RowMemory``):
each row's radius searches start with the samples of ``r_model(φ)`` the row before
solved (the same N and angulation in every row: the same function). Checked: the bookkeeping,
fewer equilibria than rows that start empty, and every cell as the turn solved alone
(status, verdict, and the maximum pressure within what the radius tolerance allows)."""

from __future__ import annotations

import numpy as np
import pytest

import skicarve as sc
from skicarve.analyses import diagram as dg
from skicarve.analyses import turn_search
from skicarve.analyses.limits import carving_diagram
from skicarve.analyses.turn_memory import LineMemory


def test_row_memory_keeps_the_last_rows_samples():
    rows = dg._RowMemory()
    first = rows.next_row()
    assert first.key is None and first.samples == []
    key = ("N", 0.0)
    first.bind(key).extend(["a", "b"])  # (what the row's searches append)
    rows.done(first)
    second = rows.next_row()
    assert second.key is key and second.samples == ["a", "b"]
    second.samples.append("c")
    rows.done(second)
    third = rows.next_row()
    assert third.samples == ["c"]  # only the row before's
    rows.done(third)  # a row without a turn: the seeds stay
    assert rows.next_row().samples == ["c"]
    other = rows.next_row()
    other.bind(("another key",)).append("d")  # (a new key drops the seeds)
    rows.done(other)
    assert rows.next_row().samples == ["d"]


def _count_trials(monkeypatch) -> list[int]:
    n = [0]
    call = turn_search._TurnModel.__call__

    def counted(self, r):
        n[0] += 1
        return call(self, r)

    monkeypatch.setattr(turn_search._TurnModel, "__call__", counted)
    return n


SNOW = sc.LinearSnow(3e8, yield_pressure=220e3)
GRID = dict(speeds=np.linspace(6.0, 14.0, 5), traverse_deg=[60.0, 70.0, 80.0, 90.0])


def test_seeded_rows_solve_fewer_trials_and_the_same_cells(monkeypatch):
    ski = sc.builtin_ski("A")
    n = _count_trials(monkeypatch)
    seeded = carving_diagram(ski, SNOW, mass=80, slope_deg=20, backend="numpy", **GRID)
    n_seeded = n[0]
    monkeypatch.setattr(dg._RowMemory, "next_row", lambda self: LineMemory())  # every row empty
    n[0] = 0
    empty = carving_diagram(ski, SNOW, mass=80, slope_deg=20, backend="numpy", **GRID)
    assert n_seeded < n[0], (n_seeded, n[0])
    assert (seeded.status == 0).sum() >= 10
    assert np.array_equal(seeded.status, empty.status)
    assert np.array_equal(seeded.skid_status, empty.skid_status)
    for i, beta in enumerate(GRID["traverse_deg"]):
        for j, v in enumerate(GRID["speeds"]):
            if seeded.status[i, j] != 0:
                continue
            alone = sc.carved_turn(
                ski, SNOW, mass=80, speed=float(v), slope_deg=20, traverse_deg=beta, backend="numpy"
            )
            p = alone.equilibrium.elastic_max_pressure
            # the radius within rtol 1e-6 moves the pressure by up to ~2e-5 relative at small
            # edging angles (measured on the 40 x 37 diagram); here well inside that
            assert seeded.max_pressure[i, j] == pytest.approx(p, rel=1e-4)
            assert seeded.skid_status[i, j] == alone.skid_status
