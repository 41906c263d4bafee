"""The command line at its edges (issue 12), each case run through the real CLI in a
subprocess: no traceback, the documented exit code, one line on stderr naming the
flag; Ctrl-C and a closed stdout with a real process.

Exit codes (skicarve.cli): 0 ok, 2 bad input, 3 not converged, 4 no carved turn,
5 partial result, 130 interrupted.
"""

from __future__ import annotations

import csv
import json
import math
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

import skicarve as sc

GRAVITY = sc.GRAVITY

EXAMPLES = Path(__file__).parent.parent / "examples"
FIT = ["--a", "-0.7", "--b", "0.75", "--p", "0", "--F1", "50", "--F2", "250"]
TURN = ["turn", "A", "--mass", "80", "--speed", "9", "--slope", "20"]
HARD = ["A", "--snow", "hard", "--mass", "80", "--slope", "20"]
ENV = {**os.environ, "SKICARVE_NUMBA": "0", "PYTHONWARNINGS": ""}


def run(*args, cwd=None, timeout=300):
    p = subprocess.run(
        [sys.executable, "-m", "skicarve", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=ENV,
        timeout=timeout,
    )
    assert "Traceback" not in p.stderr, p.stderr
    return p.returncode, p.stdout, p.stderr


def one_line(err: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert len(lines[0]) <= 240, lines[0]
    return lines[0]


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    d = tmp_path_factory.mktemp("edges")
    shutil.copy(EXAMPLES / "layup_allmountain.toml", d / "x.toml")
    shutil.copy(EXAMPLES / "bending_test.csv", d / "bt.csv")
    (d / "somedir").mkdir()
    (d / "binary.bin").write_bytes(bytes(range(256)) * 20)
    rows = list(csv.reader((EXAMPLES / "bending_test.csv").open()))
    with (d / "bt_mm.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(rows[0])
        w.writerows([[r[0], float(r[1]) * 1000, float(r[2]) * 1000] for r in rows[1:]])
    sc.save_ski(sc.builtin_ski("example"), d / "ski.toml")
    return d


def _ski_variant(work: Path, name: str, old: str, new: str) -> Path:
    text = (work / "ski.toml").read_text()
    assert old in text
    p = work / name
    p.write_text(text.replace(old, new, 1))
    return p


SIM_MIN = ["--slope", "20", "--speed", "8", "--turns", "1"]

# every case: (arguments, exit code, text the one stderr line must contain)
BAD_OUTPUT = [
    ([*TURN, "--traverse", "0:180:30", "--csv", "/proc/x.csv"], "--csv"),
    ([*TURN, "--traverse", "0:180:30", "--csv", "{work}"], "--csv"),
    ([*TURN, "--traverse", "0:180:30", "--csv", ""], "--csv"),
    (["paper", "--out", "/proc/x"], "--out"),
    (["paper", "--out", "{work}/bt.csv"], "--out"),
    (["paper", "--out", "{work}/nonexistent/deeper"], "--out"),
    (["diagram", *HARD, "--out", "/proc/x.png"], "--out"),
    (["diagram", *HARD, "--out", "{work}/nonexistent/d.png"], "--out"),
    (["diagram", *HARD, "--out", "{work}/d.png", "--csv", "/proc/x.csv"], "--csv"),
    (["diagram", *HARD, "--out", "{work}/d.png", "--csv", "{work}/d.png"], "--csv"),
    (["diagram", *HARD, "--out", "{work}/d.txt"], "--out"),
    (["limit", *HARD, "--csv", "/proc/x"], "--csv"),
    (["layup", "{work}/x.toml", "--out", "/proc/x.toml"], "--out"),
    (["layup", "{work}/x.toml", "--out", "{work}/x.toml"], "--out"),  # row 9: the input
    (["layup", "{work}/x.toml", "--out", "{work}/y.toml", "--plot", "/proc/x.png"], "--plot"),
    (["layup", "{work}/x.toml", "--out", "{work}/y.toml", "--csv", "{work}/somedir"], "--csv"),
    (["fit-ei", "{work}/bt.csv", *FIT, "--out", "/proc/x.csv"], "--out"),
    (["fit-ei", "{work}/bt.csv", *FIT, "--out", "{work}/bt.csv"], "--out"),  # row 9
    (["fit-ei", "{work}/bt.csv", *FIT, "--plot", "{work}/nonexistent/f.png"], "--plot"),
    (["fit-ei", "{work}/bt.csv", *FIT, "--into", "{work}/bt.csv"], "--into"),
    # user trial: `turn ... --csv my_ski.toml` overwrote a ski file with a CSV table
    ([*TURN, "--traverse", "0:180:30", "--csv", "{work}/ski.toml"], "--csv"),
    (["limit", *HARD, "--csv", "{work}/l.txt"], "--csv"),
    (["simulate", "example", *SIM_MIN, "--csv", "{work}/s.json"], "--csv"),
    (["layup", "{work}/x.toml", "--out", "{work}/y.toml", "--csv", "{work}/y.toml.bak"], "--csv"),
]


@pytest.mark.parametrize("args,flag", BAD_OUTPUT)
def test_bad_output_path_is_refused_before_any_computation(work, args, flag):
    args = [a.replace("{work}", str(work)) for a in args]
    before = set(os.listdir(work))
    rc, out, err = run(*args, cwd=work)
    assert rc == 2 and out == ""  # nothing was computed, nothing printed
    assert f"error: {flag}:" in one_line(err)
    assert set(os.listdir(work)) == before  # nothing created (no folder, no temp file)
    assert not Path("/nonexistent").exists()


BAD_INPUT = [
    # row 2: NaN or inf inside a range
    ([*TURN, "--traverse", "nan:nan:1"], "--traverse", "finite"),
    ([*TURN, "--traverse", "0:inf:1"], "--traverse", "finite"),
    ([*TURN, "--traverse", "nan"], "--traverse", "finite"),
    # row 3: sweep sizes, steps of 0 or that miss the stop
    ([*TURN, "--traverse", "0:180:1e-6"], "--traverse", "10,000,000"),
    ([*TURN, "--traverse", "0:180:0.001"], "--traverse", "maximum 100,000"),
    (["diagram", *HARD, "--traverse", "0:180:0.001"], "--traverse", "maximum 100,000"),
    (["limit", *HARD, "--traverse", "0:180:0.0001"], "--traverse", "maximum 100,000"),
    ([*TURN, "--traverse", "0:180:0"], "--traverse", "STEP must be > 0"),
    ([*TURN, "--traverse", "0:180:7"], "--traverse", "does not reach STOP 180"),
    ([*TURN, "--traverse", "90:0:10"], "--traverse", "STOP must be >= START"),
    ([*TURN, "--traverse", "0:190:10"], "--traverse", "[0, 180] deg"),
    (["diagram", *HARD, "--speeds", "1:nan:5"], "--speeds", "60"),
    (["diagram", *HARD, "--speeds", "1:20:100000"], "--speeds", "1000"),
    # row 4: undecodable or unreadable files
    (["fit-ei", "{work}/binary.bin", *FIT], "CSV", "binary.bin"),
    (["fit-ei", "{work}/somedir", *FIT], "CSV", "folder"),
    (["solve", "{work}/stations_bin.toml", "--Fz", "1000"], "stations", "binary.bin"),
    (["solve", "{work}/stations_dir.toml", "--Fz", "1000"], "stations", "somedir"),
    (["layup", "{work}/binary.bin"], "LAYUP", "TOML"),
    # row 8: deflections in mm
    (["fit-ei", "{work}/bt_mm.csv", *FIT], "deflection_F1_m", "millimetres"),
    (
        ["fit-ei", "{work}/bt.csv", "--a", "-0.7", "--b", "0.75", "--p", "0", "--F1", "0.05", "--F2", "0.25"],
        "CSV",
        "kN",
    ),  # loads in kN: EI 1000 times too small
    # row 14: negative numbers in e-notation
    (["solve", "A", "--Fz", "1000", "--k", "-1e7"], "--k", "[1e5, 1e10] N/m³"),
    (["solve", "A", "--Fz", "-1e3"], "--Fz", "[0, 1e5] N"),
    (["solve", "A", "--Fz", "-inf"], "--Fz", "finite"),
    ([*TURN, "--traverse", "-10:20:5"], "--traverse", "[0, 180] deg"),
    # row 15: the flag the user typed, once, with the range
    (["solve", "A", "--Fz", "1000", "--edging-angle", "95"], "--edging-angle", "[-89, 89] deg"),
    (["solve", "A", "--Fz", "nan"], "--Fz", "finite"),
    (["solve", "A", "--Fz", "1000", "--n-elements", "3"], "--n-elements", "[10, 100000]"),
    (["turn", "A", "--mass", "80", "--speed", "9", "--slope", "75"], "--slope", "[0, 60] deg"),
    (["turn", "A", "--mass", "0", "--speed", "9", "--slope", "20"], "--mass", "(0, 300] kg"),
    ([*TURN, "--yield-pressure", "-5"], "--yield-pressure", "kPa"),
    (["fit-ei", "{work}/bt.csv", *FIT, "--sigma-mm", "50"], "--sigma-mm", "(0, 10] mm"),
    (
        ["fit-ei", "{work}/bt.csv", "--a", "0.2", "--b", "0.75", "--p", "0", "--F1", "50", "--F2", "250"],
        "--p",
        "between the supports",
    ),
    (["paper", "--k", "1e3"], "--k", "[1e5, 1e10] N/m³"),
    (["solve", "A", "--Fz", "1000", "--snow", "slush"], "--snow", "soft"),
    # row 16: a folder, /dev/null or '' as the ski
    (["solve", "{work}/somedir", "--Fz", "1000"], "SKI", "folder"),
    (["solve", "/dev/null", "--Fz", "1000"], "SKI", "not a regular file"),
    (["solve", "", "--Fz", "1000"], "SKI", "empty"),
    (["solve", "{work}/missing.toml", "--Fz", "1000"], "SKI", "no such file"),
    (["solve", "nonsense", "--Fz", "1000"], "SKI", "built-in"),
    # row 17: long values are cut
    ([*TURN, "--traverse", "9" * 30000], "--traverse", "…"),
    ([*TURN, "--traverse", "x" * 30000], "--traverse", "…"),
    (["solve", "A", "--Fz", "1" * 30000 + "x"], "--Fz", "…"),
    # usage errors
    (["solve", "A"], "--Fz", "required"),
    (["turn", "A", "--mass", "80", "--speed", "9", "--slope", "20", "--bogus"], "--bogus", "unrecognized"),
]


@pytest.mark.parametrize("args,flag,text", BAD_INPUT)
def test_bad_input_is_one_line_naming_the_flag(work, args, flag, text):
    (work / "stations_bin.toml").write_text('name = "b"\nstations = "binary.bin"\n')
    (work / "stations_dir.toml").write_text('name = "d"\nstations = "somedir"\n')
    args = [a.replace("{work}", str(work)) for a in args]
    rc, out, err = run(*args, cwd=work)
    line = one_line(err)
    assert rc == 2, line
    assert flag in line and text in line, line
    assert "_deg" not in line and "edging_angle" not in line  # Python names never leak
    assert line.count(f"{flag}:") <= 1  # not "--Fz: --Fz:"


SKI_FILE_CASES = [  # row 11: strict types and typos in ski files
    ("mass_bool", "name = ", "mass = true\nname = ", "mass"),
    ("ei_bool", "EI = [", "EI = [true, ", "EI"),
    ("ei_str", "EI = [", 'EI = ["1.0", ', "EI"),
    ("name_table", 'name = "example"', "name = {a = 1}", "name"),
    ("typo_stations", "[stations]", "[Stations]", "did you mean 'stations'"),
    ("typo_mass", "name = ", '"mass " = 2.0\nname = ', "did you mean 'mass'"),
    ("ei_nan", "EI = [", "EI = [nan, ", "EI"),
    ("x_nested", "x = [", "x = [[1, 2], ", "x"),
]


@pytest.mark.parametrize("name,old,new,text", SKI_FILE_CASES)
def test_ski_file_types_are_strict(work, name, old, new, text):
    if name in ("mass_bool", "typo_mass"):  # mass replaces line_density
        base = (work / "ski.toml").read_text()
        lines = [ln for ln in base.splitlines() if not ln.startswith("line_density")]
        (work / f"{name}_base.toml").write_text("\n".join(lines) + "\n")
        text_in = (work / f"{name}_base.toml").read_text().replace(old, new, 1)
        p = work / f"{name}.toml"
        p.write_text(text_in)
    else:
        p = _ski_variant(work, f"{name}.toml", old, new)
    rc, out, err = run("solve", p, "--Fz", "1000", cwd=work)
    line = one_line(err)
    assert rc == 2 and text in line, line


def test_unit_hint_for_EI_in_N_mm2(work):
    text = (work / "ski.toml").read_text()
    ei = next(ln for ln in text.splitlines() if ln.startswith("EI = "))
    vals = [float(v) * 1e6 for v in ei[6:-1].split(",")]
    p = work / "ei_nmm2.toml"
    p.write_text(text.replace(ei, "EI = [" + ", ".join(map(repr, vals)) + "]"))
    rc, _, err = run("solve", p, "--Fz", "1000")
    assert rc == 2 and "N mm²" in one_line(err)


def test_too_slow_to_carve_is_told_the_lowest_speed():
    """Row 13: the skier is too slow, so the message gives the lower limit, which is the
    closed form v_min = sqrt(g R sin α cos β) of the skiing equation (L = 0 at r = R)."""
    rc, out, err = run(
        "turn", "B", "--mass", "61.445", "--speed", "4.559", "--slope", "21.352", "--traverse", "47.557"
    )
    line = one_line(err)
    R = sc.builtin_ski("B").sidecut_radius
    vmin = math.sqrt(GRAVITY * R * math.sin(math.radians(21.352)) * math.cos(math.radians(47.557)))
    assert rc == 4 and "too slow" in line and f"at least {vmin:.3f} m/s" in line, line
    assert "carving limit" not in line
    rc, out, err = run(
        "turn",
        "B",
        "--mass",
        "61.445",
        "--speed",
        "4.559",
        "--slope",
        "21.352",
        "--traverse",
        "47.557",
        "--json",
    )
    d = json.loads(out)  # row 18: a JSON object with the reason, not nothing
    assert rc == 4 and d["carved_turn"] is False and "too slow" in d["reason"]
    assert d["min_speed_m_s"] == pytest.approx(vmin, rel=1e-12)


def test_sweep_stopped_part_way_is_partial(work):
    """Row 10: exit 5, the reason on stderr (not stdout), the CSV says it is partial."""
    rc, out, err = run(
        "turn",
        "A",
        "--mass",
        "80",
        "--speed",
        "12",
        "--slope",
        "20",
        "--traverse",
        "0:180:15",
        "--csv",
        work / "part.csv",
    )
    line = one_line(err)
    assert rc == 5 and "7 of 13" in line and "stopped at 105°" in line
    assert "stopped" not in out
    rows = (work / "part.csv").read_text().splitlines()
    assert rows[-1].startswith("# partial") and len(rows) == 1 + 7 + 1
    assert list(csv.DictReader(rows[:-1]))[-1]["traverse_deg"] == "90"


def test_no_negative_zero_and_no_progress_bar_in_logs(work):
    """Row 18: Mx in schuss is 0, not -0 (text, JSON); the diagram writes no \\r bar
    when stderr is not a terminal, and does not create a missing folder."""
    rc, out, _ = run("solve", "A", "--Fz", "1000")
    assert rc == 0 and "-0 " not in out and "edging moment Mx        0 N m" in out
    rc, out, _ = run("solve", "A", "--Fz", "1000", "--json")
    zeros = [v for v in json.loads(out).values() if isinstance(v, float) and v == 0.0]
    assert zeros and all(math.copysign(1.0, v) > 0 for v in zeros)
    rc, out, err = run(
        "diagram",
        *HARD,
        "--speeds",
        "2:6:3",
        "--traverse",
        "0:180:90",
        "--out",
        work / "d.png",
        "--csv",
        work / "d.csv",
    )
    assert rc == 0 and "\r" not in err and err == ""
    assert "-0" not in (work / "d.csv").read_text()


def test_fit_ei_prints_the_given_sigma(work):
    """Row 17: --sigma-mm 0.05 is reported as 0.050 mm per reading."""
    rc, out, _ = run("fit-ei", work / "bt.csv", *FIT, "--sigma-mm", "0.05")
    assert rc == 0 and "σ = 0.050 mm per reading (given" in out


def test_outputs_are_written_whole_and_nothing_else(work):
    d = work / "clean"
    d.mkdir()
    rc, _, err = run(
        "layup", work / "x.toml", "--out", d / "s.toml", "--plot", d / "s.png", "--csv", d / "s.csv"
    )
    assert rc == 0, err
    assert sorted(os.listdir(d)) == ["s.csv", "s.png", "s.toml"]  # no temporary files left
    assert sc.load_ski(d / "s.toml").mass > 0
    assert oct(os.stat(d / "s.csv").st_mode & 0o777) != oct(0o600)  # the umask's mode, not mkstemp's


# ------------------------------------------------------------ Ctrl-C and pipes
def _sigint_default() -> None:
    """In the child before exec: SIGINT back to its default action. A job started in the
    background by a non-interactive shell (``cmd &``, nohup, some CI runners) inherits
    SIGINT as ignored, and Python then never raises KeyboardInterrupt; the CLI is right
    to keep that (a background job should not die of the terminal's Ctrl-C), but these
    tests are about what a Ctrl-C does in the foreground."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _interrupt_after(args, lines: int, cwd):
    """Start the CLI, wait for ``lines`` progress lines (so that it is inside its loop),
    send SIGINT, return (rc, stdout, stderr)."""
    p = subprocess.Popen(
        [sys.executable, "-m", "skicarve", *map(str, args)],
        cwd=cwd,
        env=ENV,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_sigint_default,
    )
    seen = []
    try:
        while len(seen) < lines:
            ln = p.stderr.readline()
            assert ln, f"ended before {lines} progress lines: {seen}"
            if "progress:" in ln:
                seen.append(ln)
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            p.kill()
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    return p.returncode, out, err


def test_ctrl_c_in_a_diagram_keeps_the_finished_rows(work):
    rc, out, err = _interrupt_after(
        ["diagram", *HARD, "--progress", "--out", work / "i.png", "--csv", work / "i.csv"], 2, work
    )
    line = one_line(err)
    assert rc == 130 and "interrupted after" in line and "of 37 traverse angles" in line
    assert "partial results in" in line
    done = int(line.split("interrupted after ")[1].split(" ")[0])
    assert 2 <= done < 37
    rows = (work / "i.csv").read_text().splitlines()
    assert rows[-1].startswith("# partial: interrupted after")
    parsed = list(csv.DictReader(rows[:-1]))
    assert len(parsed) == done * 40 and parsed[0]["traverse_deg"] == "0"
    assert (work / "i.png").stat().st_size > 10_000
    assert not [f for f in os.listdir(work) if ".part" in f]


def test_ctrl_c_in_a_sweep_and_a_limit(work):
    rc, out, err = _interrupt_after(
        [*TURN, "--traverse", "0:180:0.25", "--progress", "--csv", work / "t.csv"], 3, work
    )
    line = one_line(err)
    assert rc == 130 and "of 721 traverse angles" in line
    rows = (work / "t.csv").read_text().splitlines()
    assert rows[-1].startswith("# partial") and len(rows) >= 1 + 3 + 1
    assert "β [deg]" in out  # the finished rows are also printed
    rc, out, err = _interrupt_after(
        ["limit", *HARD, "--traverse", "0:180:5", "--progress", "--csv", work / "l.csv"], 1, work
    )
    line = one_line(err)
    assert rc == 130 and "partial results in" in line
    rows = (work / "l.csv").read_text().splitlines()
    assert rows[0].startswith("traverse_deg,limit_speed_m_s") and rows[-1].startswith("# partial")


def test_ctrl_c_in_the_paper_study_leaves_the_folder_as_it_was(work):
    out_dir = work / "paper-out"
    p = subprocess.Popen(
        [sys.executable, "-m", "skicarve", "paper", "--out", str(out_dir)],
        cwd=work,
        env=ENV,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_sigint_default,
    )
    try:
        first = p.stderr.readline()  # the first progress line of the study
        assert first.strip(), first
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 130, err
    assert "Traceback" not in err
    assert "interrupted after" in err.splitlines()[-1] and "nothing written" in err.splitlines()[-1]
    assert not out_dir.exists()
    assert not [f for f in os.listdir(work) if f.startswith(".paper-out")]


def test_closed_stdout_ends_quietly():
    """Row 6: `skicarve turn ... | head`: exit 0, nothing on stderr."""
    p = subprocess.Popen(
        [sys.executable, "-m", "skicarve", *TURN, "--traverse", "0:180:0.5", "--json"],
        env=ENV,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    try:
        assert p.stdout.read(100)  # much more than a pipe buffer follows (361 turns of JSON, ~0.2 MB)
        p.stdout.close()
        err = p.stderr.read().decode()
        rc = p.wait(timeout=120)
    finally:
        if p.poll() is None:
            p.kill()
    assert rc == 0 and err == "", err
