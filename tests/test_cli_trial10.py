"""Defects of the session-10 user trial (helper "fix2"): a CSV ski on every command (D7),
design's --shear-strength (D9), top-level flags after the command (D10), the groove law
from a preset in the library (D12), compare's "1 skis" and Tab. 5's padding (D13).
Each CLI case runs through ``skicarve.cli.main`` in-process (one line on stderr, exit 2)."""

from __future__ import annotations

import json
import math

import pytest
from helpers import assert_one_line_error, run_cli

import skicarve as sc
from skicarve.cli import build_parser
from skicarve.cli._snow_ski import snow_from_args
from skicarve.model.groove import GrooveSnow
from skicarve.model.snow import make_snow


# ------------------------------------------------------------------ D7: CSV skis
@pytest.fixture
def csv_ski(tmp_path, capsys):
    path = tmp_path / "a.csv"
    rc, _, err = run_cli(capsys, "ski", "convert", "A", path)
    assert rc == 0, err
    return path


def test_csv_of_ski_convert_solves_as_the_builtin_ski(csv_ski, capsys):
    rc, out_csv, err = run_cli(capsys, "solve", csv_ski, "--Fz", 1200, "--edging-angle", 45, "--json")
    assert rc == 0, err
    rc, out_a, err = run_cli(capsys, "solve", "A", "--Fz", 1200, "--edging-angle", 45, "--json")
    assert rc == 0, err
    a, c = json.loads(out_a), json.loads(out_csv)
    # the CSV keeps every station with repr: the same numbers, only the name differs
    for key in ("Mx_Nm", "max_pressure_kPa", "contact_ratio", "turn_radius_m", "edge_penetration_m"):
        assert c[key] == pytest.approx(a[key], rel=1e-12), key


#: argv of every command that takes a SKI, with the ski where "{}" is (the other
#: required flags given, so that the ski file is what is read first)
SKI_COMMANDS = [
    ["solve", "{}", "--Fz", "1200"],
    ["turn", "{}", "--mass", "80", "--slope", "20", "--speed", "10"],
    ["limit", "{}", "--mass", "80", "--slope", "20"],
    ["diagram", "{}", "--mass", "80", "--slope", "20"],
    ["simulate", "{}", "--slope", "20", "--speed", "10", "--turns", "2"],
    ["paper", "--ski", "{}"],
    ["ski", "show", "{}"],
    ["compare", "{}"],
]


@pytest.mark.parametrize("argv", SKI_COMMANDS, ids=lambda a: " ".join(a[:2]))
def test_every_command_reads_a_csv_ski_as_csv(argv, csv_ski, tmp_path, capsys, monkeypatch):
    # a bad cell: every command reports the CSV's field, none "not valid TOML"
    lines = csv_ski.read_text().splitlines()
    head = lines[0].split(",")
    cells = lines[3].split(",")
    cells[head.index("EI")] = "stiff"
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join([*lines[:3], ",".join(cells), *lines[4:]]) + "\n")
    monkeypatch.chdir(tmp_path)
    rc, _, err = run_cli(capsys, *["bad.csv" if a == "{}" else a for a in argv])
    assert_one_line_error(rc, err, "stations.EI", "'bad.csv':4: not a number: 'stiff'")
    assert "TOML" not in err


def test_csv_without_line_density_says_how_to_give_the_mass(csv_ski, tmp_path, capsys):
    rows = [r.split(",") for r in csv_ski.read_text().splitlines()]
    i = rows[0].index("line_density")
    light = tmp_path / "light.csv"
    light.write_text("\n".join(",".join(c for j, c in enumerate(r) if j != i) for r in rows) + "\n")
    rc, _, err = run_cli(capsys, "solve", light, "--Fz", 1200)
    assert_one_line_error(rc, err, "SKI:", "no line_density column", "--mass")
    # ski show has --mass for it, and says which flag is wrong when the CSV has the column
    rc, out, err = run_cli(capsys, "ski", "show", light, "--mass", 1.6)
    assert rc == 0 and "1.6 kg" in out, err
    rc, _, err = run_cli(capsys, "ski", "show", csv_ski, "--mass", 1.6)
    assert_one_line_error(rc, err, "--mass:", "line_density")


def test_unknown_ski_kind_names_both_file_kinds(capsys):
    rc, _, err = run_cli(capsys, "turn", "a.txt", "--mass", 80, "--slope", 20, "--speed", 10)
    assert_one_line_error(rc, err, "SKI:", ".toml or .csv")


# ------------------------------------------------------ D9: design --shear-strength
def test_design_shear_strength_is_the_other_commands_flag(tmp_path, capsys):
    argv = ["design", tmp_path / "d.toml", "--free", "sidecut_radius=12:20", "--target", "turn_radius=15@10"]
    rc, _, err = run_cli(capsys, *argv, "--shear-strength", 5e5)
    assert_one_line_error(rc, err, "--shear-strength: expected (0, 10000] kPa, got 500000")
    assert not (tmp_path / "d.toml").exists()
    helps = {}
    for cmd in ("design", "solve", "turn"):
        p = build_parser(cmd)
        sub = next(a for a in p._actions if a.dest == "command").choices[cmd]
        act = next(a for a in sub._actions if "--shear-strength" in a.option_strings)
        helps[cmd] = act.help
    assert all("(0, 10000]" in h and "kPa" in h for h in helps.values()), helps


def test_design_shear_strength_in_kpa_reaches_the_snow():
    from skicarve.cli._design import _snow

    args = build_parser("design").parse_args(["design", "d.toml", "--shear-strength", "5e3"])
    snow = _snow(args)
    assert snow.shear_strength == 5e6 and snow.k == sc.SNOW_PRESETS["hard"].k


# ------------------------------------------------------------- D10: -v after the command
@pytest.mark.parametrize(
    ("argv", "example"),
    [
        (["solve", "A", "--Fz", "1200", "-v"], "skicarve -v solve ..."),
        (
            ["turn", "A", "--mass", "80", "--slope", "20", "--speed", "10", "--verbose"],
            "skicarve --verbose turn",
        ),
        (["ski", "show", "A", "--verbose"], "skicarve --verbose ski show ..."),
        (["solve", "A", "--Fz", "1200", "--verbose=1"], "skicarve --verbose solve ..."),
    ],
)
def test_top_level_flag_after_the_command_says_where_it_goes(argv, example, capsys):
    rc, _, err = run_cli(capsys, *argv)
    assert_one_line_error(rc, err, "unrecognized arguments", "-v/--verbose goes before the command", example)
    assert "did you mean" not in err  # not "--traverse?"


def test_top_level_flag_hint_comes_before_a_missing_option(capsys):
    # turn without --mass/--slope: the hint, not "the following arguments are required"
    rc, _, err = run_cli(capsys, "turn", "A", "--verbose")
    assert_one_line_error(rc, err, "-v/--verbose goes before the command: skicarve --verbose turn ...")
    rc, _, err = run_cli(capsys, "ski", "-v", "show", "A")
    assert_one_line_error(rc, err, "goes before the command: skicarve -v ski ...")
    rc, _, err = run_cli(capsys, "solve", "A", "--Fz", 1200, "--version")
    assert_one_line_error(rc, err, "--version goes before the command: skicarve --version (see")


def test_unknown_option_still_gets_the_nearest_one(capsys):
    rc, _, err = run_cli(capsys, "turn", "A", "--mass", 80, "--slope", 20, "--speed", 10, "--travers", 45)
    assert_one_line_error(rc, err, "did you mean --traverse?")
    assert "goes before" not in err


# ------------------------------------------------------- D12: the groove law of a preset
def test_snow_preset_groove_is_the_cli_groove_snow():
    parse = build_parser("solve").parse_args
    for extra, kw in [
        ([], {}),
        (["--k", "2e8"], {"k": 2e8}),
        (["--unloading-stiffness", "inf"], {"unloading_stiffness": math.inf}),
        (["--shear-strength", "100"], {"shear_strength": 1e5}),
    ]:
        args = parse(["solve", "A", "--Fz", "1200", "--snow", "hard", "--law", "groove", *extra])
        cli = snow_from_args(args)
        lib = sc.snow_preset("hard", law="groove", **kw)
        assert isinstance(lib, GrooveSnow) and lib == cli, (extra, lib, cli)
    # the preset's numbers, k_u = 10 k by default (independent of both builders)
    assert sc.snow_preset("hard", law="groove") == GrooveSnow(
        3e8, 3e9, yield_pressure=220e3, shear_strength=220e3
    )


def test_groove_law_names_in_the_library():
    assert make_snow("groove", k=1e8) == GrooveSnow(1e8)
    with pytest.raises(sc.InputError, match="unloading_stiffness: is a parameter of law='groove'"):
        sc.snow_preset("hard", unloading_stiffness=1e9)
    with pytest.raises(sc.InputError, match="expected 'linear', 'yielding' or 'groove'"):
        sc.snow_preset("hard", law="plastic")  # type: ignore[arg-type]


def test_groove_preset_equilibrium_matches_the_cli(capsys):
    rc, out, err = run_cli(
        capsys, "solve", "A", "--Fz", 800, "--edging-angle", 45, "--snow", "hard", "--law", "groove", "--json"
    )
    assert rc == 0, err
    eq = sc.equilibrium(
        sc.builtin_ski("A"), sc.snow_preset("hard", law="groove"), Fz=800.0, edging_angle_deg=45.0
    )
    assert json.loads(out)["Mx_Nm"] == pytest.approx(eq.Mx, rel=1e-9)


# --------------------------------------------------------------------- D13: cosmetics
def test_compare_one_ski_is_singular(tmp_path, capsys):
    rc, out, err = run_cli(capsys, "compare", "A", "--out", tmp_path / "cmp")
    assert rc == 0, err
    assert out.startswith("skicarve compare: 1 ski, ")


def test_paper_text_table_pads_no_short_cell_to_the_longest():
    from skicarve.paper.tables import text

    long = "skids (pressure), x = -0.46 to +0.46 m; equilibrium turn r = 8.77 m, A_c/A = 12.1 %"
    lines = text(["ski", "max p [kPa]", "verdict"], [["A", "20", "carves"], ["B", "103", long]]).splitlines()
    # numbers right-aligned under their header, words left-aligned, no trailing blanks
    assert lines[2] == "A" + " " * 13 + "20  carves"
    assert lines[3] == "B" + " " * 12 + "103  " + long


def test_a_study_reads_a_csv_ski_as_the_commands_do(csv_ski):
    study = sc.load_study(
        {
            "compute": "equilibrium",
            "axes": {"ski": [csv_ski.name, "A"], "snow": "hard", "Fz": 1200.0, "edging_angle_deg": 45.0},
        },
        base=csv_ski.parent,
    )
    csv, builtin = study.skis
    assert csv.name == "a" and (csv.EI == builtin.EI).all() and (csv.x == builtin.x).all()
