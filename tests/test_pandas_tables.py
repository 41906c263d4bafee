"""The pandas tables of the results (``to_dataframe()``, skicarve.analyses.tidy and the
``pandas`` extra): each row and column is the result's own array or scalar, read back.

.ci/min-versions runs this file with pandas at the floor of the ``pandas`` extra (and
xarray at the ``sweep`` extra's), so the floors declared in pyproject.toml are tested.
"""

import numpy as np
import pytest

import skicarve as sc

pd = pytest.importorskip("pandas")
pytest.importorskip("xarray")


@pytest.fixture(scope="module")
def ski_a():
    return sc.builtin_ski("A")


def test_equilibrium_frame_is_its_fields_along_x(ski_a):
    eq = sc.equilibrium(ski_a, sc.LinearSnow(1e8), Fz=800.0, edging_angle_deg=40.0)
    df = eq.to_dataframe()
    assert isinstance(df, pd.DataFrame)
    assert df.index.name == "x" and np.array_equal(df.index.to_numpy(), eq.x)
    for name in ("h", "phi", "M", "edge_pressure"):
        assert np.array_equal(df[name].to_numpy(), getattr(eq, name)), name


def test_turn_sweep_frame_one_row_per_traverse_angle(ski_a):
    sweep = sc.turn_sweep(ski_a, mass=80, speed=10, slope_deg=20, traverse_deg=[60, 90, 120])
    df = sweep.to_dataframe()
    assert list(df.index) == [60.0, 90.0, 120.0]
    assert np.array_equal(df["radius"].to_numpy(), [t.radius for t in sweep.turns])


def test_run_frame_indexed_by_time(ski_a):
    run = sc.simulate(
        ski_a, sc.LinearSnow(1.5e8), slope_deg=15, start_speed=10,
        control=sc.SineEdging(amplitude_deg=40, period_s=4), n_turns=1,
    )  # fmt: skip
    df = run.to_dataframe()
    assert df.index.name == "t" and np.array_equal(df.index.to_numpy(), run.t)
    assert np.array_equal(df["speed"].to_numpy(), run.speed)


def test_compare_is_a_frame_with_pandas(ski_a):
    out = sc.compare([ski_a], sc.LinearSnow(1e8), traverse_deg=[90])
    assert isinstance(out, pd.DataFrame) and len(out) == 1
    assert out["ski"].iloc[0] == ski_a.name
