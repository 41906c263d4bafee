"""Small user-facing defects from the session-8 user trial (session 9, helper "fixes"):
overflowing number literals, unknown options of a subcommand, "did you mean" for a case
variant of a key, the benchmark's help, the contact ratio's unit in compare/validate.
Each CLI case runs through ``skicarve.cli.main`` in-process (one line on stderr, exit 2)
unless a subprocess is the point."""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import pytest

import skicarve as sc
from skicarve._errors import InputError, check_keys, toml_float
from skicarve.cli import build_parser, main
from skicarve.cli._common import as_interval, help_range, number, overflows

ROOT = Path(__file__).parent.parent


def _run(capsys, *args):
    rc = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return rc, out, err


def _number_flags():
    """(command words, flag, action) of every option of every (sub)command parsed by ``number``."""
    found = []
    stack = [((), build_parser())]
    while stack:
        words, p = stack.pop()
        for act in p._actions:
            if isinstance(act, argparse._SubParsersAction):
                stack += [((*words, name), sub) for name, sub in act.choices.items()]
            elif act.type is number:
                found.append((words, act.option_strings[-1], act))
    return found


NUMBER_FLAGS = _number_flags()


# ------------------------------------------------------------ 1. literals that overflow
def test_overflow_is_told_from_the_word_inf():
    assert overflows("1e400") and overflows("-1e400") and overflows("1" * 400)
    assert not overflows("inf") and not overflows("-Infinity") and not overflows("+inf")
    assert not overflows("1e308") and not overflows("nan") and not overflows("x")
    assert number("inf") == float("inf") and number("1.5e3") == 1500.0


def test_every_float_flag_is_found():
    # the sweep below covers the flags the trial named and every other command's
    flags = {(w, f) for w, f, _ in NUMBER_FLAGS}
    assert (("solve",), "--unloading-stiffness") in flags and (("simulate",), "--duration") in flags
    assert (("ski", "new"), "--length") in flags and len(flags) > 60


@pytest.mark.parametrize("words,flag", [(w, f) for w, f, _ in NUMBER_FLAGS], ids=str)
def test_every_float_flag_refuses_a_literal_that_overflows(capsys, words, flag):
    """Parsing stops at the literal (before a missing required argument is noticed): one
    line naming the flag, the literal and the flag's range where its help gives one."""
    rc, _, err = _run(capsys, *words, flag, "1e400")
    assert rc == 2
    (line,) = err.splitlines()
    assert f"argument {flag}: 1e400 overflows a float" in line, line
    assert line.endswith(f"(see skicarve {' '.join(words)} --help)"), line
    act = next(a for w, f, a in NUMBER_FLAGS if w == words and f == flag)
    rng = as_interval(help_range(act))  # (written as the range checks write it: [0, 60] deg)
    assert (f"expected {rng}" if rng else "expected a finite number") in line, line


def test_unloading_stiffness_inf_stays_legal_and_its_range_is_named(capsys):
    rc, _, err = _run(
        capsys, "solve", "A", "--Fz", "1000", "--law", "groove", "--unloading-stiffness", "1e400"
    )
    assert rc == 2 and "--unloading-stiffness: 1e400 overflows a float" in err
    assert "expected [k, 1e6 k] N/m³, or inf" in err
    ns = build_parser("solve").parse_args(["solve", "A", "--Fz", "1000", "--unloading-stiffness", "inf"])
    assert ns.unloading_stiffness == float("inf")
    acts = {(w, f): a for w, f, a in NUMBER_FLAGS}
    assert help_range(acts[("turn",), "--mass"]) == "(0, 300] kg"
    assert help_range(acts[("solve",), "--edging-angle"]) == "-89 to 89 deg"
    assert help_range(acts[("solve",), "--k"]) == "1e5 to 1e10 N/m³"
    assert help_range(acts[("fit-ei",), "--F2"]) == "F1 to 1e5 N"


def test_ski_file_literal_that_overflows_is_refused_naming_the_line(tmp_path):
    path = tmp_path / "s.toml"
    sc.save_ski(sc.builtin_ski("A"), path)
    lines = path.read_text().splitlines()
    i = next(k for k, ln in enumerate(lines) if ln.startswith("EI = ["))
    lines[i] = "EI = [1e400" + lines[i][lines[i].index(",") :]
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match=rf"^ski: s\.toml:line {i + 1}: the number 1e400 overflows a float"):
        sc.load_ski(path)


def test_toml_float_keeps_the_words_inf_and_nan():
    parse = toml_float("f", "a = inf")
    assert parse("inf") == float("inf") and parse("-inf") == -float("inf") and parse("2e3") == 2000.0
    assert parse("nan") != parse("nan")  # nan: left to the field checks, which refuse it


def test_study_file_literal_that_overflows_is_refused():
    from skicarve.studies._file import loads_study

    with pytest.raises(InputError, match=r"^study: line 2: the number 1e400 overflows a float"):
        loads_study("[skier]\nmass = 1e400\n")


# ------------------------------------------------------- 3. did you mean, whatever the case
@pytest.mark.parametrize("key,near", [("Gj", "GJ"), ("ei", "EI"), ("Half_Width", "half_width"), ("X", "x")])
def test_a_case_variant_of_a_key_gets_the_key_suggested(key, near):
    with pytest.raises(InputError, match=rf"^stations\.{key}: unknown key; did you mean '{near}'\?$"):
        check_keys("stations", {key: [1.0]}, ("x", "half_width", "camber", "EI", "GJ"))


def test_ski_file_with_gj_spelt_gj_suggests_gj(tmp_path, capsys):
    path = tmp_path / "s.toml"
    sc.save_ski(sc.builtin_ski("A"), path)
    text = path.read_text()
    assert "\nGJ = [" in text
    path.write_text(text.replace("\nGJ = [", "\nGj = ["))
    rc, _, err = _run(capsys, "ski", "show", path)
    assert rc == 2 and len(err.splitlines()) == 1
    assert "stations.Gj: unknown key; did you mean 'GJ'?" in err


# ------------------------------------------------------- 4. unknown options of a subcommand
@pytest.mark.parametrize(
    "args,prog",
    [
        (["solve", "A", "--Fz", "1000", "--foo", "1"], "skicarve solve"),
        (["turn", "A", "--mass", "80", "--speed", "9", "--slope", "20", "--bogus"], "skicarve turn"),
        (["ski", "show", "A", "--bogus"], "skicarve ski show"),
        (["--bogus"], "skicarve"),
    ],
)
def test_unknown_option_points_to_its_commands_help(capsys, args, prog):
    rc, _, err = _run(capsys, *args)
    assert rc == 2
    (line,) = err.splitlines()
    assert "unrecognized arguments" in line and line.endswith(f"(see {prog} --help)"), line


def test_a_misspelt_option_gets_the_nearest_one(capsys):
    rc, _, err = _run(capsys, "solve", "A", "--Fz", "1000", "--edging-angel", "3")
    assert rc == 2
    assert "--edging-angel 3; did you mean --edging-angle? (see skicarve solve --help)" in err


# ------------------------------------------------------------- 5. the benchmark's --help
def test_bench_new_ski_help_explains_every_flag():
    p = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "bench_new_ski.py"), "--help"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    text = p.stdout
    assert "2000 design evaluations" in text and "OpenSeesPy" in text  # the whole docstring
    for flag in ("--old", "--new", "--rounds", "--clock"):
        line = next(ln for ln in text.splitlines() if ln.strip().startswith(flag))
        assert len(line.split(None, 2)) == 3, line  # flag, metavar and its help
    assert "median over the rounds" in text


# ------------------------------------------------- 6. the contact ratio's unit in tables
def test_compare_tables_print_the_contact_in_percent():
    from skicarve.analyses.compare import ComparisonTable, display_cell

    t = ComparisonTable(("ski", "snow", "contact_ratio", "r_90_m"), (("A", "hard", 0.1492, 9.1),))
    row = next(ln for ln in t.text().splitlines() if ln.startswith("contact"))
    assert row.split() == ["contact_ratio_pct", "14.92"]
    assert display_cell("contact_ratio", None) == ("contact_ratio_pct", "—")
    assert t.to_dicts()[0]["contact_ratio"] == 0.1492  # the data keep the fraction


def test_validate_paper_rows_give_the_contact_in_percent(monkeypatch):
    from skicarve.paper.study import TARGETS
    from skicarve.validation import paper_again

    class Study:  # a study's surviving figures, without computing one
        all_converged, failures = True, []

        def metrics(self):
            return {"schuss_contact": 0.6, "turn_contact": 0.12, "pmax_9": 200.0, "pmax_10": 300.0,
                    "r45_over_r135": 2.1}  # fmt: skip

    monkeypatch.setattr(paper_again, "paper_snows", lambda quick: [("x", None, "snow x")])
    monkeypatch.setattr(paper_again, "compute_study", lambda skis, snow: Study())
    monkeypatch.setattr(paper_again, "qualitative_claims_met", lambda st: True)
    rows = {r.name: r for r in paper_again.paper_rows({"A": None})}
    sch = rows["paper_schuss_contact_x"]
    assert sch.unit == "%" and sch.source_value == pytest.approx(100 * TARGETS["schuss_contact"][1])
    assert sch.skicarve_value == pytest.approx(60.0) and sch.ratio == pytest.approx(0.6 / 0.63)
    assert rows["paper_pmax_9_x"].unit == "kPa" and rows["paper_pmax_9_x"].skicarve_value == 200.0
