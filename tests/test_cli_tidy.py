"""Small user-facing defects found in session 9 (session 10, helper "tidy"): errors that
did not name the flag, a dry run that skipped the scheduler check, the k_u = inf message
of the multiple shooting, the range in the error of an overflowing literal, digit-group
underscores, abbreviated flags, the diagram's silent compilation, the uploaded file's
overflow check, the ski new --radius help, the integral weights' cache, the benchmark's
comparison against a tree without verdicts. CLI cases run in-process through
``skicarve.cli.main`` (one line on stderr, exit 2)."""

from __future__ import annotations

import argparse
import gc
import importlib.util
import math
import re
import sys
import time
import weakref
from pathlib import Path

import numpy as np
import pytest

import skicarve as sc
from skicarve.cli import build_parser, main

ROOT = Path(__file__).parent.parent


def _run(capsys, *args):
    rc = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return rc, out, err


def _one_error_line(capsys, *args) -> str:
    rc, out, err = _run(capsys, *args)
    assert rc == 2 and out == "", (rc, out, err)
    (line,) = err.splitlines()
    assert line.startswith("skicarve: error: "), line
    return line


# ---------------------------------------------------------------- design: the flag named
@pytest.mark.parametrize(
    "flag,value,field",
    [
        ("--carving-speed", "100", "carving_speed.min"),
        ("--target", "turn_radius=15@100", "turn_radius.speed"),
        ("--range", "contact_ratio=0.05:@61", "contact_ratio.speed"),
    ],
)
def test_design_speed_out_of_the_turns_range_names_the_flag(capsys, tmp_path, flag, value, field):
    # the turn's range, (0, 60] m/s: a target at 100 m/s was accepted, then refused by
    # the turn as "speed: ..." naming no flag
    line = _one_error_line(
        capsys, "design", tmp_path / "d.toml", "--free", "sidecut_radius=12:18", flag, value
    )
    assert line.startswith(f"skicarve: error: {flag}: {field}: expected (0, 60] m/s, got "), line
    assert not (tmp_path / "d.toml").exists()


def test_design_pareto_speed_names_the_flag(capsys, tmp_path):
    line = _one_error_line(
        capsys, "design", tmp_path / "d.toml", "--free", "sidecut_radius=12:18",
        "--target", "turn_radius=15@10", "--pareto", "turn_radius,pressure_ratio@100",
    )  # fmt: skip
    assert line.startswith("skicarve: error: --pareto: turn_radius.speed: expected (0, 60] m/s"), line


@pytest.mark.parametrize(
    "flag,value,message",
    [
        ("--target", "turn_radius=-12@10", "turn_radius.value: expected (0, 1e9] m, got -12"),
        ("--target", "mass=-2", "mass.value: expected (0, 1e9] kg, got -2"),
        ("--range", "contact_ratio=:1.5@10", "contact_ratio.max: expected [0, 1], got 1.5"),
        ("--range", "shear_margin=-0.5:@10", "shear_margin.min: expected [0, 1e9], got -0.5"),
    ],
)
def test_design_target_outside_what_the_quantity_can_be(capsys, tmp_path, flag, value, message):
    # a turn radius of -12 m or a mass of -2 kg was accepted and the design reported
    # "feasible ... miss 1.5" (user trial D8)
    line = _one_error_line(
        capsys, "design", tmp_path / "d.toml", "--free", "sidecut_radius=12:18", flag, value
    )
    assert line == f"skicarve: error: {flag}: {message}", line
    assert not (tmp_path / "d.toml").exists()


def test_design_target_speed_is_that_of_the_turn():
    from skicarve.analyses.design import Target

    assert Target("turn_radius", value=15.0, speed=60.0).speed == 60.0
    with pytest.raises(sc.InputError, match=r"^turn_radius\.speed: expected \(0, 60\] m/s, got 60\.5$"):
        Target("turn_radius", value=15.0, speed=60.5)
    with pytest.raises(sc.InputError, match=r"^speed: expected \(0, 60\] m/s, got 60\.5$"):
        sc.carved_turn(sc.builtin_ski("A"), mass=80, speed=60.5, slope_deg=20, traverse_deg=90)


# ------------------------------------------------------------ sweep --dry-run: scheduler
STUDY = """
compute = "turn"
[axes]
ski = "A"
snow = "hard"
mass = 80
slope_deg = 20
speed = 9
traverse_deg = [60, 90]
"""


def test_sweep_dry_run_checks_the_scheduler(capsys, tmp_path, monkeypatch):
    # the sweep extra: README's plain '.[test]' install has neither (the next tests check
    # what a dry run says without them)
    pytest.importorskip("distributed")
    pytest.importorskip("xarray")
    from skicarve.analyses import scheduler

    monkeypatch.setattr(scheduler, "CONNECT_TIMEOUT_S", 1)
    study = tmp_path / "s.toml"
    study.write_text(STUDY)
    out = tmp_path / "r.nc"
    line = _one_error_line(
        capsys, "sweep", study, "--out", out, "--dry-run", "--scheduler", "tcp://127.0.0.1:9"
    )
    assert line.startswith(
        "skicarve: error: --scheduler: cannot reach the Dask scheduler at tcp://127.0.0.1:9"
    )
    line = _one_error_line(capsys, "sweep", study, "--out", out, "--dry-run", "--scheduler", "bogus")
    assert "--scheduler: expected serial, local or a Dask scheduler address" in line
    rc, text, err = _run(capsys, "sweep", study, "--out", out, "--dry-run", "--scheduler", "serial")
    assert rc == 0 and err == "" and "2 cells" in text and "scheduler serial" in text
    assert not list(tmp_path.glob("r.nc*"))


def test_sweep_dry_run_local_needs_dask(capsys, tmp_path, monkeypatch):
    import importlib

    real = importlib.import_module

    def no_distributed(name, *a, **k):
        if name.split(".")[0] == "distributed":
            raise ImportError(name)
        return real(name, *a, **k)

    study = tmp_path / "s.toml"
    study.write_text(STUDY)
    monkeypatch.setattr(importlib, "import_module", no_distributed)
    line = _one_error_line(
        capsys, "sweep", study, "--out", tmp_path / "r.nc", "--dry-run", "--scheduler", "local"
    )
    assert line.startswith(
        "skicarve: error: --scheduler: needs the sweep extra (distributed is not installed)"
    )


def test_sweep_dry_run_without_xarray_says_the_run_needs_it(capsys, tmp_path, monkeypatch):
    # a dry run checks the study where it may not be run (tests/test_sweep.py keeps it at
    # exit 0 without the extra), but it no longer lets the user believe the run would work
    study = tmp_path / "s.toml"
    study.write_text(STUDY)
    real = importlib.util.find_spec
    monkeypatch.setitem(sys.modules, "xarray", None)
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "xarray" else real(name, *a)
    )
    rc, text, err = _run(
        capsys, "sweep", study, "--out", tmp_path / "r.nc", "--dry-run", "--scheduler", "serial"
    )
    assert rc == 0 and "2 cells" in text
    assert err == (
        "skicarve: note: the run itself needs the sweep extra (xarray is not installed): "
        "pip install 'skicarve[sweep]'\n"
    )


# ------------------------------------------------ multiple shooting, groove law, k_u = inf
@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_multiple_shooting_at_ku_inf_says_why_whatever_the_backend(backend):
    # without the kernels it said that the kernels were missing (the wrong reason)
    ski = sc.builtin_ski("A")
    with pytest.raises(sc.InputError) as exc:
        sc.equilibrium(
            ski, sc.GrooveSnow(1e8, math.inf), Fz=1200, edging_angle_deg=45, method="multiple-shooting",
            backend=backend,
        )  # fmt: skip
    assert exc.value.field == "method"
    assert str(exc.value).startswith("method: multiple shooting takes a finite unloading stiffness only")
    assert "use the FE method instead (method='fem'; at the CLI --method fem)" in str(exc.value)


def test_cli_multiple_shooting_at_ku_inf_names_the_flag(capsys, monkeypatch):
    monkeypatch.setenv("SKICARVE_NUMBA", "0")
    line = _one_error_line(
        capsys, "solve", "A", "--Fz", "1200", "--law", "groove", "--unloading-stiffness", "inf",
        "--method", "multiple-shooting",
    )  # fmt: skip
    assert line.startswith("skicarve: error: --method: multiple shooting takes a finite unloading stiffness")
    assert line.endswith("at the CLI --method fem)"), line


# ---------------------------------------------- the range after an overflowing literal
@pytest.mark.parametrize(
    "words,flag,bad",
    [
        (("solve", "example", "--Fz", "1000"), "--k", "-5"),
        (("solve", "example", "--Fz", "1000"), "--edging-angle", "100"),
        (("solve", "example"), "--Fz", "1e6"),
        (("turn", "A", "--slope", "20", "--speed", "9"), "--mass", "400"),
        (("turn", "A", "--mass", "80", "--speed", "9"), "--slope", "70"),
        (("ski", "new", "s.toml"), "--radius", "3000"),
    ],
)
def test_overflow_and_out_of_range_state_the_same_range(capsys, tmp_path, monkeypatch, words, flag, bad):
    """The range of an overflow error (from the flag's help) reads as the range check's."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("SKICARVE_NUMBA", "0")
    over = _one_error_line(capsys, *words, flag, "1e400")
    out_of_range = _one_error_line(capsys, *words, flag, bad)
    rng = re.search(r"expected (\S+, \S+ [^ ,;(]+)", out_of_range)
    assert rng and out_of_range.startswith(f"skicarve: error: {flag}: expected {rng.group(1)}, got "), (
        out_of_range
    )
    assert f"; expected {rng.group(1)} (see skicarve" in over, (over, out_of_range)


def test_the_help_ranges_of_k_are_written_as_the_errors_write_them(capsys):
    from skicarve.cli._common import as_interval

    assert main(["solve", "--help"]) == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "snow stiffness [N/m³], 1e5 to 1e10" in out and "1e+10" not in out
    assert as_interval("100000 to 1e+10 N/m³") == "[1e5, 1e10] N/m³"
    assert as_interval("(0, 300] kg") == "(0, 300] kg"
    assert as_interval("[k, 1e6 k] N/m³, or inf") == "[k, 1e6 k] N/m³, or inf"
    assert as_interval("F1 to 1e5 N") == "[F1, 1e5] N"
    assert as_interval(None) is None


# ------------------------------------------------------------ digit-group underscores
@pytest.mark.parametrize(
    "args,flag",
    [
        (("solve", "example", "--Fz", "1_000"), "argument --Fz"),
        (("solve", "example", "--Fz", "1000", "--n-elements", "2_00"), "argument --n-elements"),
        (
            ("turn", "A", "--mass", "80", "--slope", "20", "--speed", "9", "--traverse", "1_0:90:10"),
            "--traverse",
        ),
        (("diagram", "A", "--mass", "80", "--slope", "20", "--speeds", "5:1_0:3"), "--speeds"),
        (("design", "d.toml", "--free", "sidecut_radius=1_2:18", "--target", "mass=2"), "--free"),
    ],
)
def test_digit_group_underscores_are_refused(capsys, tmp_path, monkeypatch, args, flag):
    # float("1_000") is 1000.0 in Python, not in a shell script's or a spreadsheet's eyes
    monkeypatch.chdir(tmp_path)
    line = _one_error_line(capsys, *args)
    assert line.startswith(f"skicarve: error: {flag}: "), line
    assert "underscores are not read (write 1000, not 1_000)" in line, line


def test_numbers_without_underscores_still_parse():
    from skicarve.cli._common import integer, number, plain_float

    assert number("1000") == 1000.0 and number("-1.5e3") == -1500.0 and number("inf") == math.inf
    assert integer("200") == 200 and plain_float("2.5") == 2.5
    for parse in (number, integer):
        with pytest.raises(argparse.ArgumentTypeError, match="underscores"):
            parse("1_000")


# ----------------------------------------------------------------------- abbreviations
def _parsers():
    stack, found = [build_parser()], []
    while stack:
        p = stack.pop()
        found.append(p)
        for act in p._actions:
            if isinstance(act, argparse._SubParsersAction):
                stack.extend(act.choices.values())
    return found


def test_no_parser_takes_abbreviations():
    parsers = _parsers()
    assert len(parsers) > 15
    assert all(p.allow_abbrev is False for p in parsers), [p.prog for p in parsers if p.allow_abbrev]


@pytest.mark.parametrize(
    "args,near",
    [
        (("solve", "example", "--Fz", "1000", "--edging", "30"), "--edging-angle"),
        (("solve", "example", "--Fz=1000", "--edging=30"), "--edging-angle"),
        (("turn", "A", "--mass", "80", "--slope", "20", "--speed", "9", "--angul", "5"), "--angulation"),
    ],
)
def test_an_abbreviated_flag_is_unknown_with_the_flag_suggested(capsys, args, near):
    line = _one_error_line(capsys, *args)
    assert "unrecognized arguments: --" in line and f"did you mean {near}?" in line, line


# ----------------------------------------------------- diagram: waiting for the kernels
def test_ready_kernels_says_one_line_when_the_load_waits(capsys, monkeypatch):
    from skicarve.cli import _skier
    from skicarve.solvers import backend as bk
    from skicarve.solvers._kernels import stamp

    pytest.importorskip("numba")
    monkeypatch.setenv("SKICARVE_BACKGROUND_COMPILE", "0")
    monkeypatch.delenv("SKICARVE_NUMBA", raising=False)
    calls = []
    monkeypatch.setattr(bk, "kernels", lambda backend: (calls.append(backend), time.sleep(0.4))[0])
    assert _skier.ready_kernels("numba", notice_s=0.05) == _skier.COMPILING
    assert capsys.readouterr().err == _skier.COMPILING + "\n"
    monkeypatch.setattr(bk, "kernels", lambda backend: calls.append(backend))
    assert _skier.ready_kernels("auto", notice_s=0.5) is None  # a load from the cache: silent
    assert capsys.readouterr().err == ""
    assert _skier.ready_kernels("numpy") is None and calls == ["numba", "auto"]
    # "auto" on a cold cache with the background build: numpy meanwhile, said once
    monkeypatch.setenv("SKICARVE_BACKGROUND_COMPILE", "1")
    monkeypatch.setattr(stamp, "is_ready", lambda folder=None: False)
    monkeypatch.setattr(bk, "kernels", lambda backend: None)
    if stamp.cache_dir() is not None and stamp.background_enabled():
        assert _skier.ready_kernels("auto") == _skier.BUILDING
        assert capsys.readouterr().err == _skier.BUILDING + "\n"


def test_diagram_loads_the_kernels_before_its_clock(capsys, tmp_path, monkeypatch):
    from skicarve.analyses import limits
    from skicarve.cli import _diagram

    order = []
    monkeypatch.setattr(_diagram, "ready_kernels", lambda backend: order.append(("kernels", backend)))
    real = limits.carving_diagram

    def diagram(*a, **k):
        order.append(("diagram", k["backend"]))
        return real(*a, **k)

    monkeypatch.setattr(limits, "carving_diagram", diagram)
    monkeypatch.setenv("SKICARVE_NUMBA", "0")
    rc, out, err = _run(
        capsys, "diagram", "A", "--mass", "80", "--slope", "20", "--speeds", "6:9:2",
        "--traverse", "60:90:30", "--out", tmp_path / "d.png",
    )  # fmt: skip
    assert rc == 0, err
    assert [w for w, _ in order] == ["kernels", "diagram"] and order[0][1] == order[1][1]


# ------------------------------------------------- an uploaded file's overflowing number
def test_explorer_upload_refuses_an_overflowing_number(tmp_path):
    pytest.importorskip("panel")
    from skicarve.explorer._compute import read_ski_file

    path = tmp_path / "s.toml"
    sc.save_ski(sc.builtin_ski("A"), path)
    lines = path.read_text().splitlines()
    i = next(k for k, ln in enumerate(lines) if ln.startswith("EI = ["))
    lines[i] = "EI = [1e400" + lines[i][lines[i].index(",") :]
    with pytest.raises(
        sc.InputError, match=rf"^ski: s\.toml:line {i + 1}: the number 1e400 overflows a float"
    ):
        read_ski_file("s.toml", ("\n".join(lines) + "\n").encode())
    layup = (ROOT / "examples" / "layup_allmountain.toml").read_text()
    j, ln = next((k, ln) for k, ln in enumerate(layup.splitlines()) if re.match(r"^\w+ = \d", ln))
    bad = layup.replace(ln, re.sub(r"= [\d.e+-]+", "= 1e400", ln, count=1), 1)
    with pytest.raises(
        sc.InputError, match=rf"^LAYUP: l\.toml:line {j + 1}: the number 1e400 overflows a float"
    ):
        read_ski_file("l.toml", bad.encode())


# ------------------------------------------------------------- ski new --radius's help
def test_ski_new_radius_help_quotes_the_enforced_range(capsys, tmp_path):
    assert main(["ski", "new", "--help"]) == 0
    help_text = " ".join(capsys.readouterr().out.split())
    quoted = re.search(r"the length: ([\d.]+) to ([\d.]+) m at the default length and widths", help_text)
    assert quoted, help_text
    line = _one_error_line(capsys, "ski", "new", tmp_path / "s.toml", "--radius", "30")
    enforced = re.search(r"expected ([\d.]+) to ([\d.]+) m for a 1\.7 m ski", line)
    assert enforced and enforced.groups() == quoted.groups(), (line, quoted.groups())
    assert "--radius RADIUS sidecut radius R [m], 1 to 1000" in help_text


# --------------------------------------------------------------- the integral weights
def test_integral_weights_live_with_their_mesh():
    """They were an lru_cache(16) keyed on the mesh, which kept the last 16 meshes (and
    their basis arrays, 46 MB at 100 000 elements) alive."""
    from skicarve.analyses.fields import _integral_weights
    from skicarve.solvers.mesh import HermiteMesh

    mesh = HermiteMesh(np.linspace(-0.8, 0.8, 41))
    W = _integral_weights(mesh)
    assert _integral_weights(mesh) is W and W.shape == (2, 40, 4)
    assert np.allclose(W[0].sum(), 1.6) and np.allclose(W[1].sum(axis=1), 0.5 * mesh.le**2)
    ref = weakref.ref(mesh)
    del mesh, W
    gc.collect()
    assert ref() is None


# ------------------------------------------------------------------- one read_only
def test_one_read_only_for_the_kernels():
    from skicarve.solvers import _kernels, backend

    assert backend.read_only is _kernels.read_only
    a = np.arange(6.0)
    r = backend.read_only(a)
    assert not r.flags.writeable and r.base is a and a.flags.writeable  # a view, not a copy
    assert backend.read_only(r) is r
    s = backend.read_only(np.arange(12.0).reshape(3, 4)[:, 1])
    assert s.flags.c_contiguous and not s.flags.writeable and s.tolist() == [1.0, 5.0, 9.0]


# ------------------------------------------- bench_diagram against a tree without verdicts
def test_bench_diagram_compares_a_tree_without_skid_status_in_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT / "benchmarks"))
    import bench_diagram

    shape = (4, 3)
    status = np.zeros(shape, np.int64)
    common = dict(max_pressure=np.full(shape, 1e5), radius=np.full(shape, np.nan), has_radius=False)
    np.savez(tmp_path / "old.npz", status=status, skid_status=np.full(shape, -9), **common)
    np.savez(tmp_path / "new.npz", status=status, skid_status=np.ones(shape, np.int64), **common)
    bench_diagram._compare_cells(tmp_path / "old.npz", tmp_path / "new.npz")
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "cells: 12; status differs in 0, verdicts not compared (the old tree has no skid status)"
    assert not any(ln.startswith("  cell (") for ln in out)
    status2 = status.copy()
    status2[0, :] = 1
    np.savez(tmp_path / "new.npz", status=status2, skid_status=np.ones(shape, np.int64), **common)
    bench_diagram._compare_cells(tmp_path / "old.npz", tmp_path / "new.npz")
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("cells: 12; status differs in 3, verdicts not compared")
    assert out[1:4] == [f"  cell (0, {j}): status 0 -> 1" for j in range(3)]


def test_same_run_alternates_old_and_new(monkeypatch, capsys):
    monkeypatch.syspath_prepend(str(ROOT / "benchmarks"))
    import _same_run

    runs, loads = _same_run.alternate(3, lambda which, i: (which, i))
    assert runs == {"old": [("old", 0), ("old", 1), ("old", 2)], "new": [("new", 0), ("new", 1), ("new", 2)]}
    assert capsys.readouterr().err.splitlines() == [f"round {i}/3 done" for i in (1, 2, 3)]
    assert len(loads) in (0, 4)
    env = _same_run.tree_env("src", X="1")
    assert env["PYTHONPATH"] == str(Path("src").resolve()) and env["X"] == "1"
    assert env["SKICARVE_BACKGROUND_COMPILE"] == "0"  # (no numpy rows while a build runs)
    assert _same_run.tree_env("src", SKICARVE_BACKGROUND_COMPILE="")["SKICARVE_BACKGROUND_COMPILE"] == ""
    assert _same_run.conditions(3, "cpu", []) == "3 rounds, old/new alternating, one core, cpu clock"
