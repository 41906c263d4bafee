"""The paper's study end to end, its qualitative claims, and pinned regression values.

Updating the pinned values: when a model or reconstruction choice changes on
purpose, run ``skicarve paper --out /tmp/p``, check the targets table against the
paper, and copy the new values of ``compute_study(...).metrics()`` (printed by
``python -c "from tests.test_paper import show; show()"`` or the calibration
script) into ``PINNED`` below, with the reason in the commit message.
"""

from pathlib import Path

import numpy as np
import pytest

import skicarve as sc
from skicarve.cli import main
from skicarve.paper import TRAVERSES, run_study

#: Regression values of the reconstruction (calibrated k = 1.2e7 N/m³, camber 7 mm, plate 0.15 m),
#: recorded from a run on 2026-12-13 (not computed by the test).
PINNED = {"schuss_contact": 0.68015, "turn_contact": 0.13202, "pmax_9": 246.88, "pmax_10": 387.74,
          "r45_over_r135": 2.1448}


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    return run_study([sc.builtin_ski("A"), sc.builtin_ski("B")], out), out


def test_outputs_exist_and_figures_are_not_blank(study):
    from matplotlib.image import imread

    st, out = study
    for name in ("tab1_ski_properties", "tab2_turns", "tab3_radii", "tab4_contact", "tab5_yield",
                 "targets"):
        assert (out / f"{name}.csv").stat().st_size > 50
        assert (out / f"{name}.md").read_text().count("|") > 10
    pngs = sorted(out.glob("fig*.png"))
    assert [p.stem[:5] for p in pngs] == [f"fig{i:02d}" for i in range(6, 15)]
    for p in pngs:
        img = imread(p)
        assert img.shape[0] > 200 and np.std(img[..., :3]) > 0.05
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64") == 9 and "Reconstruction choices" in html


def test_the_soft_snow_does_not_hold_the_carve(study):
    """The paper's conclusion: with its 320 kPa against soft snow's 40 kPa, "the ski would
    not carve purely"; and the yielding law caps and spreads the pressure (Fig. 14)."""
    st, _ = study
    assert st.snow.yield_pressure == 40e3
    for t in st.turns.values():
        assert t.equilibrium.yield_exceeded and t.verdict().startswith("skids")
    from skicarve.paper import YIELD_CASE, YIELD_LAW_PRESSURE

    for ski, t in st.yielding.items():
        assert t is not None and t.converged
        lin = st.turns[(ski, *YIELD_CASE)].equilibrium
        assert t.equilibrium.max_pressure <= YIELD_LAW_PRESSURE * (1 + 1e-12) < lin.max_pressure
        assert t.equilibrium.contact_area > lin.contact_area


def test_qualitative_claims(study):
    st, _ = study
    assert st.all_converged
    for s in st.schuss.values():
        assert 0.5 <= s.contact_ratio <= 0.75
    for t in st.turns.values():
        assert 0.08 <= t.contact_ratio <= 0.25
        assert abs(t.equilibrium.max_pressure_x) <= 0.15
        assert t.radius < t.r_seq
    for ski in st.skis:
        for v in (9.0, 10.0):
            ratio = st.turns[(ski, v, 45.0)].radius / st.turns[(ski, v, 135.0)].radius
            assert 1.6 <= ratio <= 2.6
        for b in TRAVERSES:
            assert st.turns[(ski, 10.0, b)].max_pressure > st.turns[(ski, 9.0, b)].max_pressure


def test_pinned_regression_values(study):
    m = study[0].metrics()
    for k, v in PINNED.items():
        assert m[k] == pytest.approx(v, rel=2e-3), k


def test_cli_paper(tmp_path, capsys):
    assert main(["paper", "--out", str(tmp_path / "p"), "--ski", "B"]) == 0
    assert (Path(tmp_path) / "p" / "report.html").exists()
    assert "Tab. 3" in capsys.readouterr().out


def show():  # pragma: no cover
    print(run_study([sc.builtin_ski("A"), sc.builtin_ski("B")], None).metrics())
