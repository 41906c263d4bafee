"""Defects found by the new-user trial of session 12, each with the test of its fix."""

import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers import assert_one_line_error, run_cli

import skicarve as sc
from skicarve.analyses.skid import skid_verdict
from skicarve.io.ski_files import save_stations_csv

ROOT = Path(__file__).resolve().parents[1]


# ------------------------------------------------- 1. the verdict names where the snow yields
def test_verdict_of_two_yield_stretches_does_not_claim_the_edge_under_the_boot(capsys):
    """Ski A edged 45° on hard snow under a light 300 N: the cambered ski bears on its
    forebody and afterbody, and k e stays below p_y under the boot. The verdict said
    "at the edge between x = -0.76 and +0.76 m", the whole edge; it lists the stretches."""
    rc, out, err = run_cli(capsys, "solve", "A", "--Fz", 300, "--edging-angle", 45, "--snow", "hard")
    assert rc == 0, err
    verdict = next(line for line in out.splitlines() if line.strip().startswith("verdict"))
    assert "skids (pressure) at the edge at x = " in verdict and "between" not in verdict, verdict
    spans = [(float(a), float(b)) for a, b in re.findall(r"([+-]\d\.\d\d) to ([+-]\d\.\d\d)", verdict)]
    assert len(spans) == 2, verdict
    (a1, b1), (a2, b2) = spans
    assert a1 < b1 < 0 < a2 < b2, spans  # one stretch behind the boot, one ahead

    # independently of the stretches: the edge pressure k e at the binding is below p_y
    snow = sc.snow_preset("hard")
    res = sc.equilibrium(sc.builtin_ski("A"), snow, Fz=300, edging_angle_deg=45)
    k_e0 = snow.k * np.interp(0.0, res.x, np.maximum(res.edge_penetration_x, 0.0))
    assert k_e0 < snow.yield_pressure


def test_verdict_of_one_stretch_keeps_its_words():
    v = skid_verdict(1.5, None, yield_stretches=[(-0.2, 0.3)])
    assert v.startswith("skids (pressure) at the edge between x = -0.20 and +0.30 m (")
    assert v == skid_verdict(1.5, None, yield_x=(-0.2, 0.3))


def test_verdict_of_many_stretches_counts_them():
    stretches = [(-0.7, -0.6), (-0.4, -0.3), (0.1, 0.2), (0.5, 0.7)]
    v = skid_verdict(2.0, None, yield_stretches=stretches)
    assert v.startswith("skids (pressure) at the edge in 4 stretches between x = -0.70 and +0.70 m ("), v


def test_shear_verdict_is_unchanged_by_the_stretches():
    v = skid_verdict(2.0, 1.5, yield_stretches=[(-0.7, -0.6), (0.5, 0.7)], lateral_force=150, capacity=100)
    assert v.startswith(
        "skids (shear) (max elastic pressure k e 2.00 x the yield pressure; lateral force 1.50 x"
    )


# ------------------------------------------------- 2. a CSV ski's field error names the file
@pytest.fixture
def csv_lines(tmp_path):
    path = tmp_path / "b.csv"
    save_stations_csv(sc.builtin_ski("B"), path)
    return path.read_text().splitlines()


def test_csv_ski_with_too_few_stations_names_the_file(csv_lines, tmp_path, capsys, monkeypatch):
    (tmp_path / "short.csv").write_text("\n".join(csv_lines[:3]) + "\n")
    monkeypatch.chdir(tmp_path)
    rc, _, err = run_cli(capsys, "solve", "short.csv", "--Fz", 500)
    assert_one_line_error(rc, err, "short.csv: x: need at least 5 stations, got 2")


def test_csv_ski_with_an_unknown_column_names_the_file(csv_lines, tmp_path, capsys, monkeypatch):
    (tmp_path / "ei.csv").write_text("\n".join([csv_lines[0].replace("EI", "ei"), *csv_lines[1:]]) + "\n")
    monkeypatch.chdir(tmp_path)
    rc, _, err = run_cli(capsys, "ski", "show", "ei.csv")
    assert_one_line_error(rc, err, "ei.csv: stations.ei: unknown key", "'EI'")


def test_csv_row_with_a_missing_value_says_so(csv_lines, tmp_path, capsys, monkeypatch):
    """A row one value short read "not a number: None"."""
    cut = ",".join(csv_lines[3].split(",")[:-1])
    (tmp_path / "cut.csv").write_text("\n".join([*csv_lines[:3], cut, *csv_lines[4:]]) + "\n")
    monkeypatch.chdir(tmp_path)
    rc, _, err = run_cli(capsys, "solve", "cut.csv", "--Fz", 500)
    last = csv_lines[0].split(",")[-1]
    assert_one_line_error(
        rc, err, f"stations.{last}", "'cut.csv':4: no value (fewer values than header names)"
    )
    assert "None" not in err


# ------------------------------------------------- 3. the README names files a user has
def test_every_markdown_file_the_readme_names_is_in_the_repository():
    """The README sent the reader to VALIDATION.md, a file of the project notes that is
    not in the repository."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    named = set(re.findall(r"[A-Za-z0-9_./-]*[A-Za-z0-9_]\.md\b", readme))
    assert named, "the README names no .md file"
    missing = sorted(n for n in named if not (ROOT / n).is_file())
    assert not missing, missing


# ------------------------------------------------- 4. a long single solve says so on a terminal
class _FiringTimer:
    """A stand-in for threading.Timer that fires when started (no waiting, no thread)."""

    made: list = []

    def __init__(self, interval, function, args=()):
        self.interval, self.function, self.args = interval, function, args
        _FiringTimer.made.append(self)
        self.daemon = False

    def start(self):
        self.function(*self.args)

    def cancel(self):
        pass


@pytest.fixture
def firing_timer(monkeypatch):
    from skicarve.cli import _common

    _FiringTimer.made = []
    monkeypatch.setattr(_common.threading, "Timer", _FiringTimer)
    return _FiringTimer


def test_solve_on_a_terminal_says_it_is_still_solving(capsys, monkeypatch, firing_timer):
    """`solve` has no progress bar; the groove law's k_u = inf in schuss took 20-36 s there
    without a word. On a terminal, a solve still running after SLOW_NOTICE_S says so once."""
    from skicarve.cli._common import SLOW_NOTICE_S

    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    rc, out, err = run_cli(capsys, "solve", "A", "--Fz", 1200, "--edging-angle", 45)
    assert rc == 0, err
    assert [t.interval for t in firing_timer.made] == [SLOW_NOTICE_S]
    assert err == "skicarve: still solving (fem, 200 elements) ...\n"
    assert "converged               yes" in out


def test_solve_off_a_terminal_starts_no_notice(capsys, firing_timer):
    rc, _, err = run_cli(capsys, "solve", "A", "--Fz", 1200, "--edging-angle", 45)
    assert rc == 0 and err == ""
    assert firing_timer.made == []


def test_the_schuss_no_spring_back_notice_says_why():
    from skicarve.cli._solve import slow_line

    inf = sc.GrooveSnow(1e8, math.inf)
    line = slow_line(inf, 0.0, "fem", 400)
    assert line.startswith("skicarve: still solving (fem, 400 elements): k_u = inf in schuss")
    assert "--unloading-stiffness" in line
    assert slow_line(inf, 45.0, "fem", 200) == "skicarve: still solving (fem, 200 elements) ..."
    assert slow_line(sc.GrooveSnow(1e8), 0.0, "fem", 200) == "skicarve: still solving (fem, 200 elements) ..."


# ------------------------------- 7. limit warns when its turns miss the re-integrated balance
def _fake_turn(miss, Fz=500.0, converged=True):
    from types import SimpleNamespace

    eq = SimpleNamespace(reintegrated_force_residual=miss, Fz=Fz)
    return SimpleNamespace(converged=converged, equilibrium=eq)


def test_reintegration_warning_counts_the_converged_turns_that_miss_by_more_than_1_percent():
    from skicarve.cli._skier import reintegration_warning

    # load Fz + m g = 500 + 10 x 9.80665 = 598.07 N: 10 N is 1.67 %, 5 N 0.84 %
    pairs = [
        (30.0, _fake_turn(5.0)),
        (60.0, _fake_turn(-10.0)),
        (90.0, _fake_turn(None)),  # not computed (a finite k_u)
        (120.0, _fake_turn(50.0, converged=False)),  # no balance of an unconverged turn
        (150.0, None),  # no carved turn
        (180.0, _fake_turn(12.0)),
    ]
    line = reintegration_warning(pairs, 7, "carving limits' turns", 400, 10.0)
    assert line is not None and "\n" not in line
    assert line.startswith("skicarve: warning: 2 of 7 carving limits' turns (first at 60°): ")
    assert "carries 10 N less than the load (1.7% of Fz + the ski's weight)" in line
    assert line.endswith("(--n-elements; now 400)")
    assert reintegration_warning(pairs[:1] + pairs[2:5], 4, "turns", 200, 10.0) is None


def test_limit_prints_the_reintegration_warning_of_its_turns(capsys, monkeypatch):
    """Trial 12, D7: `limit A --snow hard --law groove --unloading-stiffness inf` printed
    1.966 m/s (the finite law's 2.294) with no word, where `turn` warns that the turn's
    load re-integrated misses by 6.8 % at 200 elements. The wiring, on a finite law whose
    re-integration is not computed: the note is faked for every turn it is given."""
    import skicarve.cli._skier as skier

    seen = []

    def note(miss, Fz, mass):
        seen.append((miss, Fz, mass))
        return "FAKE NOTE"

    monkeypatch.setattr(skier, "reintegration_note", note)
    args = ("limit", "A", "--mass", 80, "--slope", 20, "--snow", "hard", "--traverse", "60:90:30")
    rc, out, err = run_cli(capsys, *args)
    assert rc == 0, err
    assert "v_limit" in out
    assert (
        err.strip()
        == "skicarve: warning: 2 of 2 carving limits' turns (first at 60°): FAKE NOTE (--n-elements; now 200)"
    )
    ski_mass = sc.builtin_ski("A").mass
    assert len(seen) == 2 and all(m is None and mass == ski_mass and Fz > 0 for m, Fz, mass in seen)
    rc, out, err = run_cli(capsys, *args, "--json")
    assert rc == 0 and out.lstrip().startswith("[") and "FAKE NOTE" in err


# --------------------------------------- 9. a single number's plausibility has no "min"/"max"
def test_a_ski_mass_in_grams_is_refused_without_calling_it_a_maximum():
    """Trial 12, D9: `mass = 500` said "mass: max 500 exceeds the plausible 20"; a total
    mass is one number. The stations' fields keep "max"/"min" (a profile has both)."""
    a = sc.builtin_ski("A")
    kw = dict(x=a.x, half_width=a.half_width, camber=a.camber, EI=a.EI, GJ=a.GJ)
    with pytest.raises(sc.InputError) as err:
        sc.Ski.from_mass(**kw, mass=500.0)
    assert str(err.value) == "mass: 500 exceeds the plausible 20: mass looks like grams; give it in kg"
    with pytest.raises(sc.InputError) as err:
        sc.Ski.from_mass(**{**kw, "EI": np.asarray(a.EI) * 1e6}, mass=1.5)
    assert str(err.value).startswith("EI: max ")
