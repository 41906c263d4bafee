"""skicarve validate and skicarve.validate() (issue 15, items 4-6).

The source values below are typed from the project's notes on the measured data
(``../shared/VALIDATION.md``) and the paper's surviving text (docs/model.md §8), not
taken from the code: the test fails if a row misquotes its source.
"""

import dataclasses
import json
import math
import os
import re
import subprocess
import sys
import time

import numpy as np
import pytest

import skicarve as sc
from skicarve.validation import comparisons, compile_clock, torsion_sensitivity
from skicarve.validation import sources as src

#: From VALIDATION.md (Scott et al. 2007; Reid et al. 2020; Mössner et al. 2013).
SCOTT_MEAN_KPA, SCOTT_PEAK_KPA = 50.0, 300.0
REID = {"10m": (65.7, 3.96), "13m": (71.0, 4.94)}
#: From the paper's surviving text (docs/model.md §8); the contact in %, as the tables give it.
PAPER = {
    "schuss_contact": 63.0,
    "turn_contact": 15.0,
    "pmax_9": 180.0,
    "pmax_10": 320.0,
    "r45_over_r135": 2.0,
}
#: The rigid limit: Aitken-extrapolated radius against R cos φ, within 1 %.
HOWE_RTOL = 0.01

ENV = {k: v for k, v in os.environ.items() if k != "SKICARVE_NUMBA"}


@pytest.fixture(scope="module")
def validation():
    return sc.validate(quick=True)


def test_sources_as_cited():
    assert src.SCOTT_MEAN_PRESSURE == 50e3 and src.SCOTT_PEAK_PRESSURE == 300e3
    assert src.SCOTT_SENSOR_DIAMETER == 6e-3
    assert src.REID_SLOPE_DEG == 19.0 and src.REID_SIDECUT_RADIUS == 14.0
    assert src.REID_COURSES == {"10 m": (65.7, 1.7, 3.96, 0.23), "13 m": (71.0, 1.9, 4.94, 0.59)}
    assert src.K_MEASURED == (4e7, 9e10)


def test_rows_carry_the_source_values(validation):
    rows = validation.rows
    pressure = [r for r in rows if r.name.startswith(("edge_pressure_mean", "sensor_pressure_mean"))]
    assert len(pressure) == 6 and all(r.source_value == SCOTT_MEAN_KPA and r.unit == "kPa" for r in pressure)
    peaks = [r for r in rows if r.name.startswith("edge_pressure_peak")]
    assert len(peaks) == 4 and all(r.source_value == SCOTT_PEAK_KPA for r in peaks)
    for course, (phi, rmin) in REID.items():
        assert validation.row(f"slalom_rmin_{course}").source_value == rmin
        assert validation.row(f"slalom_edge_angle_{course}").source_value == phi
    paper = validation.table("paper")
    for key, value in PAPER.items():
        hits = [r for r in paper if r.name.startswith(f"paper_{key}_")]
        assert len(hits) >= 2 and all(r.source_value == value for r in hits), key


def test_every_row_is_complete(validation):
    names = [r.name for r in validation.rows]
    assert len(names) == len(set(names))
    for r in validation.rows:
        assert r.source and r.source_text and r.assumptions and r.quantity, r.name
        assert r.comparability in ("direct", "partial", "qualitative", "reconstruction")
        assert r.skicarve_value is not None and math.isfinite(r.skicarve_value), r.name
        if r.source_value is not None:
            assert r.ratio == pytest.approx(r.skicarve_value / r.source_value, rel=1e-12)
        rec = r.record()
        assert rec["ratio"] == r.ratio and rec["name"] == r.name


def test_howe_rigid_limit(validation):
    R = 15.8  # ski A: the paper's R
    for phi in (30, 45, 60):
        row = validation.row(f"howe_rigid_{phi}")
        assert row.source_value == pytest.approx(R * math.cos(math.radians(phi)), rel=1e-9)
        assert row.skicarve_value == pytest.approx(row.source_value, rel=HOWE_RTOL)
        assert row.comparability == "direct"


def test_aitken_is_exact_on_a_geometric_sequence():
    limit, c, q = 11.17, 1.3, 0.31
    assert comparisons.aitken(*(limit - c * q**n for n in range(3))) == pytest.approx(limit, rel=1e-12)


def test_sensor_average_against_quadrature():
    ski = sc.builtin_ski("B")
    k = 4e7
    eq = sc.equilibrium(ski, sc.LinearSnow(k), Fz=900, edging_angle_deg=35)
    d = 6e-3
    s = np.linspace(0.0, d, 20001)
    i = np.flatnonzero(eq.edge_contact)[::25]
    for j in i:
        p = k * np.maximum(eq.edge_penetration_x[j] - s * math.tan(abs(eq.phi[j])), 0.0)
        expect = np.trapezoid(p, s) / d
        assert comparisons.sensor_pressure(eq, k)[j] == pytest.approx(expect, rel=1e-6)


def test_model_findings(validation):
    """What the validation page states: the groove law keeps the afterbody deep, harder snow
    gives larger radii, torsion matters at high edging."""
    lin, gr, stiff = (
        validation.row(f"afterbody_depth_{n}").skicarve_value for n in ("linear", "groove", "groove_stiff")
    )
    assert lin < 0.5 < gr < stiff <= 1.0
    for phi in (30, 50, 70):
        assert validation.row(f"hardness_trend_{phi}").skicarve_value > 1.0
    ch = validation.torsion.change()
    assert np.all(ch < 0)  # stiffer in torsion: tighter
    assert np.all(np.abs(ch[-1]) > 5 * np.abs(ch[0]))  # 70° against 30°, every snow
    assert np.all(np.diff(np.abs(ch), axis=0) > 0)  # grows with the edging angle


def test_torsion_sensitivity_input():
    ski = sc.builtin_ski("A")
    with pytest.raises(sc.InputError, match="gj_factors"):
        torsion_sensitivity(ski, gj_factors=(0.5, 2.0, 5.0))
    with pytest.raises(sc.InputError, match="angles_deg"):
        torsion_sensitivity(ski, angles_deg=(95.0,))


def test_plot_torsion_sensitivity_draws_on_the_given_axes(validation):
    from matplotlib.figure import Figure

    from skicarve.plotting import plot_torsion_sensitivity

    ax = Figure().add_subplot()
    ts = validation.torsion
    assert plot_torsion_sensitivity(ts, ax=ax) is ax
    assert len(ax.lines) == ts.angles_deg.size * ts.ks.size + 2  # + the two grey reference lines


def run(*args, timeout=600):
    p = subprocess.run(
        [sys.executable, "-m", "skicarve", "validate", *map(str, args)],
        capture_output=True,
        text=True,
        env=ENV,
        timeout=timeout,
    )
    assert "Traceback" not in p.stderr, p.stderr
    return p.returncode, p.stdout, p.stderr


def test_cli_json():
    rc, out, err = run("--quick", "--json")
    assert rc == 0, err
    doc = json.loads(out)
    names = {r["name"] for r in doc["rows"]}
    assert {
        "howe_rigid_45",
        "slalom_rmin_10m",
        "afterbody_depth_groove",
        "paper_objective_calibration",
    } <= names
    assert doc["quick"] is True and doc["seconds"] > 0


@pytest.mark.parametrize(
    "args, flag",
    [
        (["--table", "nope"], "--table"),
        (["--csv", "/no/such/folder/v.csv"], "--csv"),
        (["--csv", "v.txt"], "--csv"),
        (["--out", "/no/such/folder/figs"], "--out"),
        (["--quick=yes"], "--quick"),
    ],
)
def test_cli_bad_input_is_one_line_exit_2(args, flag):
    rc, out, err = run(*args)
    assert rc == 2 and out == ""
    lines = err.splitlines()
    assert len(lines) == 1 and flag in lines[0], err


def test_cli_writes_csv_and_figure(validation, tmp_path, monkeypatch, capsys):
    import skicarve.validation

    monkeypatch.setattr(skicarve.validation, "validate", lambda quick=False: validation)
    from skicarve.cli import main

    csv = tmp_path / "v.csv"
    rc = main(["validate", "--quick", "--csv", str(csv), "--out", str(tmp_path / "figs")])
    assert rc == 0
    text = capsys.readouterr().out
    assert "rigid-snow radius at φ = 45°" in text and "when torsion matters" in text
    lines = csv.read_text(encoding="utf-8").splitlines()
    assert len(lines) == 1 + len(validation.rows) and lines[0].startswith("table,name,quantity")
    png = tmp_path / "figs" / "torsion_sensitivity.png"
    assert png.stat().st_size > 10_000


def test_compile_clock_counts_a_real_compilation(monkeypatch):
    numba = pytest.importorskip("numba")
    monkeypatch.delenv("SKICARVE_NUMBA", raising=False)

    def f(x):
        return 2.0 * x + 1.0

    jf = numba.njit(cache=False)(f)
    t0 = time.perf_counter()
    with compile_clock() as first:
        assert jf(1.0) == 3.0
    wall = time.perf_counter() - t0
    assert len(first) == 1 and 0.0 < first[0] <= wall
    with compile_clock() as again:  # compiled already: nothing to count
        assert jf(2.0) == 5.0
    assert again == [0.0]
    monkeypatch.setenv("SKICARVE_NUMBA", "0")
    with compile_clock() as off:
        pass
    assert off == []


def test_validation_times_include_the_compilation(validation):
    assert validation.seconds > 0
    c = validation.compile_seconds
    assert c is None or 0.0 <= c <= validation.seconds


def test_cli_reports_the_commands_wall_time(validation, monkeypatch, capsys):
    """The summary's time is the command's wall clock, not the library's timer alone: a
    first run's 30 s of compiling once showed as "69 comparisons in 1.0 s"."""
    import skicarve.validation
    from skicarve.cli import main

    def slow(quick=False):
        time.sleep(0.3)  # time the library's own clock does not see
        return dataclasses.replace(validation, seconds=0.01, compile_seconds=0.2)

    monkeypatch.setattr(skicarve.validation, "validate", slow)
    t0 = time.perf_counter()
    assert main(["validate", "--quick", "--table", "torsion"]) == 0
    wall = time.perf_counter() - t0
    out = capsys.readouterr().out
    m = re.search(r"(\d+) comparisons in ([0-9.]+) s, ([0-9.]+) s of it compiling the kernels", out)
    assert m, out
    assert int(m[1]) == len(validation.rows)
    assert 0.3 <= float(m[2]) <= wall + 0.05 and float(m[3]) == 0.2
    assert main(["validate", "--quick", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["seconds"] >= 0.3 and doc["compile_seconds"] == 0.2
    monkeypatch.setattr(
        skicarve.validation,
        "validate",
        lambda quick=False: dataclasses.replace(validation, compile_seconds=None),
    )
    assert main(["validate", "--quick", "--table", "torsion"]) == 0
    assert "compiling" not in capsys.readouterr().out  # the kernels not in use: nothing to tell


def _with_groove_column(validation):
    """The quick validation with one more study column in the paper table, as the full run
    has (the groove law on the softest preset): the widest table the command prints."""
    extra = [
        dataclasses.replace(r, name=r.name.replace("_linear_soft", "_groove_soft"))
        for r in validation.rows
        if r.table == "paper" and r.name.endswith("_linear_soft")
    ]
    return dataclasses.replace(validation, rows=validation.rows + tuple(extra))


@pytest.mark.parametrize("columns, limit", [(None, 120), ("80", 80), ("200", 120), ("30", 60)])
def test_cli_tables_fit_the_terminal(validation, monkeypatch, capsys, columns, limit):
    """No line wider than the terminal (at most 120 characters, at least 60) by default:
    the quantity column once padded every line to 100 characters, up to 365 in all."""
    import skicarve.validation
    from skicarve.cli import main

    full = _with_groove_column(validation)
    monkeypatch.setattr(skicarve.validation, "validate", lambda quick=False: full)
    if columns is None:
        monkeypatch.delenv("COLUMNS", raising=False)
    else:
        monkeypatch.setenv("COLUMNS", columns)
    assert main(["validate"]) == 0
    out = capsys.readouterr().out
    assert max(map(len, out.splitlines())) <= limit
    flat = " ".join(out.split())
    for r in full.rows:  # every note is all there, wrapped
        if r.table == "measurements":
            assert " ".join(f"{r.name}: {r.assumptions}".split()) in flat, r.name
    assert "groove" in flat and "world-cup" in flat  # every study column printed


def test_cli_wide_keeps_every_text_on_one_line(validation, monkeypatch, capsys):
    import skicarve.validation
    from skicarve.cli import main

    monkeypatch.setattr(skicarve.validation, "validate", lambda quick=False: validation)
    monkeypatch.setenv("COLUMNS", "80")
    assert main(["validate", "--wide", "--table", "measurements"]) == 0
    lines = capsys.readouterr().out.splitlines()
    for i, r in enumerate(validation.table("measurements"), 1):
        assert any(f"[{i}] {r.quantity}" in ln for ln in lines), r.quantity
    assert max(map(len, lines)) > 120


def test_grid_wraps_cells_and_keeps_their_text():
    from skicarve.cli._validate import _grid

    words = "the quick brown fox jumps over the lazy dog " * 4
    rows = [[words.strip(), "12.5 kPa", "direct"], ["short", "1", "partial"]]
    lines = _grid(["quantity", "value", "comparable"], rows, 60, wrap=(0,))
    assert max(map(len, lines)) <= 60
    w0 = len(lines[1].split("  ")[1])  # the first column's dashes
    first = " ".join(
        ln[2 : 2 + w0].strip() for ln in lines[2:] if ln[2 + w0 + 2 :].strip() in ("12.5 kPa  direct", "")
    )
    assert " ".join(first.split()).startswith(" ".join(words.split()))
    assert _grid(["quantity", "value", "comparable"], rows) == _grid(
        ["quantity", "value", "comparable"], rows, 10_000, wrap=(0,)
    )
