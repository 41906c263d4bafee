"""The steps of ``skicarve diagram`` (cli/_diagram.py) on their own: the grid flags, the
report lines under the title, and what is kept after Ctrl-C. The whole command is tested
through the CLI in test_cli_edges.py and test_yield.py."""

import argparse
from types import SimpleNamespace

import numpy as np
import pytest

from skicarve._errors import InputError, Interrupted
from skicarve.analyses.skid import CANNOT_TELL, CARVES, SKIDS_PRESSURE, SKIDS_SHEAR
from skicarve.cli._diagram import _diagram_grid, _diagram_summary, _keep_partial_diagram

NAN = float("nan")


def args(**kw):
    base = dict(
        mass=80.0, speed=None, slope=20.0, angulation=0.0, speeds=None, traverse="0:180:90", force=False
    )
    return argparse.Namespace(**{**base, **kw})


def test_diagram_grid():
    speeds, angles, n_v = _diagram_grid(args(speeds="2:8:4"))
    assert speeds == [2.0, 4.0, 6.0, 8.0] and angles == [0.0, 90.0, 180.0] and n_v == 4
    speeds, angles, n_v = _diagram_grid(args())
    assert speeds is None and n_v == 40  # the default: 40 speeds (--speeds help text)
    with pytest.raises(InputError, match="at least 2 angles") as exc:
        _diagram_grid(args(traverse="45"))
    assert exc.value.field == "--traverse"
    with pytest.raises(InputError) as exc:
        _diagram_grid(args(mass=0.0))
    assert exc.value.field == "--mass"


def grid(**kw):
    """A 2 x 2 diagram: carved at (0, 0) and (1, 1), 100 and 300 kPa at most."""
    base = dict(
        traverse_deg=np.array([30.0, 90.0]),
        speed=np.array([6.0, 12.0]),
        seconds=0.5,
        per_cell_ms=125.0,
        status=np.array([[0, 1], [2, 0]]),
        max_pressure=np.array([[100e3, NAN], [NAN, 300e3]]),
        shear_margin=None,
        skid_status=None,
    )
    return SimpleNamespace(**{**base, **kw})


def test_diagram_summary_counts_the_cells():
    lines = _diagram_summary(grid(), SimpleNamespace(yield_pressure=None))
    assert lines == [
        "  2 traverse angles x 2 speeds in 0.5 s (125.0 ms per cell)",
        "  carved: 2/4 cells; no carved turn: 1; no equilibrium: 1",
    ]
    d = grid(
        shear_margin=np.array([[0.5, NAN], [NAN, 1.5]]),
        skid_status=np.array([[CARVES, -1], [-1, SKIDS_SHEAR]]),
    )
    lines = _diagram_summary(d, SimpleNamespace(yield_pressure=200e3))
    assert lines[2:] == [
        "  snow yields in 1 of the 2 carved cells",
        "  groove wall shears off (L > C) in 1 of the 2 carved cells",
        "  verdicts: carves 1, skids (pressure) 0, skids (shear) 1",
    ]
    assert SKIDS_PRESSURE not in d.skid_status
    # no strengths: every carved cell "cannot tell"; one line says so (not three zero counts)
    d = grid(skid_status=np.array([[CANNOT_TELL, -1], [-1, CANNOT_TELL]]))
    lines = _diagram_summary(d, SimpleNamespace(yield_pressure=None))
    assert lines[2:] == ["  verdicts: none (the snow has neither a yield pressure nor a shear strength)"]


def test_after_ctrl_c_the_diagram_keeps_what_it_can(tmp_path):
    out, csv = tmp_path / "d.png", tmp_path / "d.csv"
    assert _keep_partial_diagram(Interrupted(None, 0, 5, "traverse angles"), out, csv) == "nothing written"
    one = grid(traverse_deg=np.array([30.0]), status=np.array([[0, 1]]), max_pressure=np.array([[1e5, NAN]]))
    where = _keep_partial_diagram(Interrupted(one, 1, 5, "traverse angles"), out, None)
    assert where.startswith("one row finished, too few for a figure") and not out.exists()
    where = _keep_partial_diagram(Interrupted(one, 1, 5, "traverse angles"), out, csv)
    assert where == f"partial results in {csv}" and not out.exists()
    text = csv.read_text()
    assert "partial: interrupted after 1 of 5 traverse angles" in text
    assert "30,6,100.00,,carved," in text and "30,12,,,no carved turn (skiing equation)," in text
