"""Ski files, validation errors (API and CLI), and the solve command."""

import json
import subprocess
import sys

import numpy as np
import pytest

import skicarve as sc
from skicarve.cli import main


def _kw(n=9):
    x = np.linspace(-0.8, 0.9, n)
    return dict(
        x=x,
        half_width=0.035 + 0.02 * (x / 0.8) ** 2,
        camber=0 * x,
        EI=300 + 0 * x,
        GJ=360 + 0 * x,
        line_density=1.5 + 0 * x,
    )


BAD = [
    ("x", dict(x=np.linspace(0.1, 1.0, 9)), "span 0"),
    ("x", dict(x=np.r_[np.linspace(-0.8, 0.9, 8), 0.5]), "strictly increasing"),
    ("x", dict(x=np.linspace(-800, 900, 9)), "millimetres"),
    ("half_width", dict(half_width=np.full(9, -0.03)), "> 0"),
    ("half_width", dict(half_width=np.full(9, 35.0)), "millimetres"),
    ("EI", dict(EI=np.full(9, 3e8)), "N mm²"),
    ("EI", dict(EI=np.zeros(9)), "> 0"),
    ("GJ", dict(GJ=np.r_[np.full(8, 300.0), np.nan]), "NaN"),
    ("camber", dict(camber=np.full(9, np.inf)), "NaN or inf"),
    ("camber", dict(camber=np.zeros(8)), "has 8 values"),
    ("line_density", dict(line_density=np.full(9, 1500.0)), "g/m"),
]


@pytest.mark.parametrize("field,change,text", BAD)
def test_ski_validation_api(field, change, text):
    kw = _kw()
    kw.update(change)
    with pytest.raises(sc.InputError) as exc:
        sc.Ski(**kw)
    msg = str(exc.value)
    assert msg.startswith(field) and text in msg and "\n" not in msg


def test_too_few_stations():
    with pytest.raises(sc.InputError, match="at least 5"):
        sc.Ski(**_kw(4))


def _write_toml(path, kw, drop=()):
    lines = ['name = "t"', "[stations]"]
    for k, v in kw.items():
        if k in drop:
            continue
        lines.append(f"{k} = [" + ", ".join(repr(float(a)) for a in np.asarray(v)) + "]")
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("field,change,text", BAD)
def test_ski_validation_cli(tmp_path, capsys, field, change, text):
    kw = _kw()
    kw.update(change)
    with np.errstate(invalid="ignore"):
        p = _write_toml(tmp_path / "bad.toml", kw)
    p.write_text(p.read_text().replace("nan", "nan").replace("inf", "inf"))
    rc = main(["solve", str(p), "--Fz", "800"])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and field in err


@pytest.mark.parametrize(
    "args,field",
    [
        (["--Fz", "-5"], "--Fz: "),
        (["--Fz", "800", "--k", "1e3"], "--k: "),
        (["--Fz", "800", "--edging-angle", "95"], "--edging-angle: "),
        (["--Fz", "abc"], "--Fz: "),
        (["--Fz", "800", "--n-elements", "3"], "--n-elements: "),
    ],
)
def test_cli_bad_numbers(capsys, args, field):
    rc = main(["solve", "example", *args])
    err = capsys.readouterr().err
    assert rc == 2 and field in err and err.count("\n") == 1


def test_cli_unknown_ski(capsys):
    assert main(["solve", "no-such-ski", "--Fz", "800"]) == 2
    assert "SKI" in capsys.readouterr().err


def test_toml_roundtrip_and_csv(tmp_path):
    ski = sc.builtin_ski("example")
    p = sc.save_ski(ski, tmp_path / "ski.toml")
    back = sc.load_ski(p)
    for name in ("x", "half_width", "camber", "EI", "GJ", "line_density", "thickness"):
        assert np.array_equal(getattr(ski, name), getattr(back, name))
    # CSV stations, total mass instead of line density
    cols = ("x", "half_width", "camber", "EI", "GJ", "thickness")
    rows = np.column_stack([getattr(ski, c) for c in cols])
    (tmp_path / "st.csv").write_text(
        ",".join(cols) + "\n" + "\n".join(",".join(repr(float(v)) for v in r) for r in rows) + "\n"
    )
    (tmp_path / "c.toml").write_text('name = "csv"\nmass = 2.5\nstations = "st.csv"\n')
    c = sc.load_ski(tmp_path / "c.toml")
    assert abs(c.mass - 2.5) < 1e-12
    rho = c.line_density / (2 * c.half_width * c.thickness)
    assert np.allclose(rho, rho[0])  # spread in proportion to 2 w d


def test_mass_without_thickness_is_uniform(tmp_path):
    kw = _kw()
    p = _write_toml(tmp_path / "m.toml", kw, drop=("line_density",))
    p.write_text("mass = 2.0\n" + p.read_text())
    ski = sc.load_ski(p)
    assert np.allclose(ski.line_density, 2.0 / 1.7)


def test_missing_field_in_file(tmp_path):
    p = _write_toml(tmp_path / "m.toml", _kw(), drop=("EI",))
    with pytest.raises(sc.InputError, match="^EI"):
        sc.load_ski(p)


def test_catalogue_ski_properties():
    ski = sc.Ski.from_catalogue(
        length=1.65, tip_width=0.112, waist_width=0.064, tail_width=0.098, sidecut_radius=14.0, mass=2.2
    )
    assert abs(ski.sidecut_radius - 14.0) < 1e-6
    assert abs(ski.side_cut - (0.098 + 0.112 - 2 * 0.064) / 4) < 1e-9
    assert abs(ski.length - 1.65) < 1e-9
    assert abs(ski.mass - 2.2) < 1e-9
    assert ski.sidecut_radius_exact > ski.sidecut_radius


def test_cli_solve_json_keys(capsys):
    assert main(["solve", "example", "--Fz", "1200", "--edging-angle", "50", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {
        "converged",
        "iterations",
        "Fz_N",
        "Mx_Nm",
        "My_Nm",
        "edging_angle_deg",
        "contact_ratio",
        "max_pressure_kPa",
        "turn_radius_m",
        "edge_penetration_m",
        "deflection_at_binding_m",
        "force_residual_N",
        "torque_residual_Nm",
        "message",
        "reintegrated_force_residual_N",
    }
    assert out["converged"] is True and out["turn_radius_m"] > 0


def test_cli_schuss_has_null_radius(capsys):
    assert main(["solve", "example", "--Fz", "900", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["turn_radius_m"] is None


def test_cli_not_converged_exit_3(capsys):
    assert main(["solve", "example", "--Fz", "100", "--Mx", "60"]) == 3
    assert "did not converge" in capsys.readouterr().err


def test_cli_entry_point_runs():
    out = subprocess.run(
        [sys.executable, "-m", "skicarve", "solve", "example", "--Fz", "800", "--edging-angle", "30"],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0 and "turn radius" in out.stdout


def test_ski_show_says_on_which_side_the_balance_point_lies():
    """User trial: '29.39 mm from the mounting point' did not say ahead or behind."""
    from skicarve.cli._ski import _balance_point

    assert _balance_point(0.01) == "10 mm ahead of the mounting point (tipwards)"
    assert _balance_point(-0.02) == "20 mm behind the mounting point (tailwards)"
    assert _balance_point(0.0) == "at the mounting point"
