"""What the CLI prints, from the session-10 user trial: a long stderr line keeps its advice
(D4: k_u = inf in schuss cut "..." before it), a moment that is zero by symmetry prints 0
rather than its round-off (D13: "1.057e-15 N m" in schuss on the groove law), simulate's
turn table names its units (D13)."""

from __future__ import annotations

import json
from types import SimpleNamespace

import pytest

from skicarve.cli import main
from skicarve.cli._common import ROUNDOFF_MOMENT, clip_to_advice, fmt_moment, stderr_line
from skicarve.cli._simulate import _print_turns

#: the shape of the groove law's k_u = inf message in schuss (analyses/groove.py), ~430 characters
_LONG = (
    "groove law (semismooth Newton): at k_u = 1e+04 k and 1e+05 k the unloading window carries "
    "3.10% and 2.95% of the load (where the limit is single-valued that force falls about as "
    "1/k_u): sections lie on their floor across the width (as in schuss, φ = 0), where the limit "
    "law's floor pressure is set-valued (anywhere in [0, k g]), which is not treated; use a finite "
    "unloading stiffness (at most 1e+05 k)"
)


def test_a_long_stderr_line_keeps_its_advice(capsys):
    stderr_line(f"skicarve: solver did not converge: {_LONG}")
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and len(err) - 1 <= 240
    assert err.startswith("skicarve: solver did not converge: groove law (semismooth Newton): at k_u")
    assert err.rstrip("\n").endswith("…; use a finite unloading stiffness (at most 1e+05 k)")


@pytest.mark.parametrize(
    "text, expected",
    [
        ("short; advice", "short; advice"),  # fits: unchanged
        ("a" * 300, "a" * 39 + "…"),  # no clause: cut at the end
        ("a" * 100 + "; " + "b" * 15, "a" * 21 + " …; " + "b" * 15),  # the advice kept whole
        ("a" * 10 + "; " + "b" * 60, "a" * 10 + "; " + "b" * 27 + "…"),  # advice > half: cut at the end
    ],
)
def test_clip_to_advice(text, expected):
    out = clip_to_advice(text, 40)
    assert out == expected and len(out) <= 40


def test_a_round_off_moment_prints_as_zero():
    scale = 2000.0  # N m: ~1200 N times a 1.7 m ski
    assert fmt_moment(1.057e-15, scale) == "0 N m"
    assert fmt_moment(-0.99 * ROUNDOFF_MOMENT * scale, scale) == "0 N m"
    assert fmt_moment(3 * ROUNDOFF_MOMENT * scale, scale) == "6e-09 N m"
    assert fmt_moment(40.4567, scale) == "40.46 N m" and fmt_moment(None, scale) == "—"


def test_solve_prints_the_schuss_moment_as_zero_and_keeps_it_in_json(capsys):
    """Groove law, schuss: Mx is zero by symmetry (round-off ~1e-16 N m); the linear law's
    and an edged groove case's print as before."""
    argv = ["solve", "A", "--Fz", "1200", "--law", "groove"]
    assert main(argv) == 0
    table = capsys.readouterr().out
    assert "edging moment Mx        0 N m" in table
    assert main([*argv, "--json"]) == 0
    mx = json.loads(capsys.readouterr().out)["Mx_Nm"]
    assert abs(mx) < 1e-9  # (whatever the round-off: the JSON keeps it)
    assert main([*argv, "--edging-angle", "45"]) == 0
    row = next(line for line in capsys.readouterr().out.splitlines() if "edging moment Mx" in line)
    assert float(row.split()[-3]) > 10.0


def test_simulate_turn_table_has_units(capsys):
    turn = SimpleNamespace(
        index=0, t_start=0.5, duration=2.25, speed_in=10.0, speed_out=11.5, min_path_radius=14.0,
        carved_share=0.5, max_edging_deg=42.25, max_pressure=123456.0, energy_friction=1500.4,
        energy_drag=300.0, energy_skid=0.0,
    )  # fmt: skip
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        _print_turns([turn])
    header, row = buf.getvalue().splitlines()
    for unit in (
        "t [s]",
        "v in [m/s]",
        "v out [m/s]",
        "carved [%]",
        "φ_max [deg]",
        "p_el [kPa]",
        "E_fric [J]",
    ):
        assert unit in header
    # each value right-aligned under its header
    for name, value in [
        ("v out [m/s]", "11.50"),
        ("carved [%]", "50"),
        ("p_el [kPa]", "123"),
        ("E_fric [J]", "1500"),
    ]:
        end = header.index(name) + len(name)
        assert row[end - len(value) : end] == value and row[end - len(value) - 1] == " "
    assert len(header) == len(row)
