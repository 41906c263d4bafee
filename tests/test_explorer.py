"""The explorer without a browser: the CLI entry, the lazy import, the file upload and
the resampled pressure map. The browser tests are in test_explorer_browser.py."""

import importlib.util
import socket

import numpy as np
import pytest

import skicarve as sc
from skicarve import cli


def test_explore_without_the_extra_is_one_line_exit_2(monkeypatch, capsys):
    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "panel" else real(name, *a)
    )
    assert cli.main(["explore", "--no-browser"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pip install 'skicarve[explorer]'" in err and "panel" in err


def test_explore_rejects_a_bad_or_busy_port(capsys):
    if importlib.util.find_spec("panel") is None:
        pytest.skip("the explorer extra is not installed")
    assert cli.main(["explore", "--port", "70000", "--no-browser"]) == 2
    assert "--port" in capsys.readouterr().err
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        assert cli.main(["explore", "--port", str(port), "--no-browser"]) == 2
    err = capsys.readouterr().err
    assert f"{port} is in use" in err and err.count("\n") == 1


def test_core_does_not_import_panel():
    import subprocess
    import sys

    code = (
        "import sys, skicarve, skicarve.cli, skicarve.explorer; "
        "print(any(m.split('.')[0] in ('panel', 'bokeh') for m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


pn = pytest.importorskip("panel")
from skicarve.explorer import _app  # noqa: E402


def test_pressure_image_keeps_the_field():
    eq = sc.equilibrium(sc.builtin_ski("A"), sc.LinearSnow(1e7), Fz=1200, edging_angle_deg=30)
    x, y, img = _app.pressure_image(eq)
    p_lib = eq.max_pressure / 1e3
    # linear resampling never overshoots; the edge peak falls between grid rows
    assert np.nanmax(img) <= p_lib * (1 + 1e-9) and np.nanmax(img) > 0.95 * p_lib
    iw = int(np.argmin(np.abs(x)))  # the binding, x ~ 0
    i0 = int(np.argmin(np.abs(eq.x - x[iw])))
    assert abs(eq.x[i0] - x[iw]) <= 0.5 * (x[1] - x[0])  # pressure varies slowly here
    inside = np.abs(y) < eq.half_width[i0]
    ref = np.interp(y[inside], eq.y[i0], eq.pressure[i0]) / 1e3
    got = np.nan_to_num(img[inside, iw])  # NaN = no contact = zero pressure
    assert np.allclose(got, ref, rtol=0.03, atol=0.03 * p_lib)
    assert np.isnan(img[~inside, iw]).all()


def test_read_ski_file_ski_layup_and_errors(tmp_path):
    from pathlib import Path

    layup = Path(__file__).parents[1] / "examples" / "layup_allmountain.toml"
    ski = _app.read_ski_file("layup_allmountain.toml", layup.read_bytes())
    ref, _ = sc.layup_to_ski(sc.load_layup(layup))
    assert np.allclose(ski.EI, ref.EI) and np.allclose(ski.GJ, ref.GJ)
    with pytest.raises(sc.InputError) as exc:
        _app.read_ski_file("broken.toml", b"name = [unclosed")
    msg = str(exc.value)
    assert msg.startswith("ski: not valid TOML (broken.toml)") and "\n" not in msg
    assert "skicarve-upload" not in msg


def test_explorer_numbers_are_the_librarys():
    ex = _app.Explorer(ski="B", snow="medium", mass=75, slope=25, speed=10, traverse=120)
    t = sc.carved_turn(
        sc.builtin_ski("B"), sc.snow_preset("medium"), mass=75, speed=10, slope_deg=25, traverse_deg=120
    )
    html = ex.numbers.object
    assert f"{t.radius:.2f} m" in html and f"{t.edging_angle_deg:.1f} °" in html
    assert f"{t.max_pressure / 1e3:.1f} kPa" in html and t.verdict() in html
    ex.speed.value = 40.0  # too fast to carve
    with pytest.raises(sc.NoCarvedTurnError) as exc:
        sc.carved_turn(
            sc.builtin_ski("B"), sc.snow_preset("medium"), mass=75, speed=40, slope_deg=25, traverse_deg=120
        )
    assert str(exc.value) in ex.message.object


def test_app_builds_its_bokeh_model_as_jupyter_display_does():
    from skicarve.explorer import app

    ex = app(ski="example", snow="hard", speed=8.0, traverse=60.0)
    root = pn.panel(ex).get_root()  # what the notebook's display does first
    assert type(root).__name__ == "Row" and len(root.children) == 2
    t = sc.carved_turn(
        sc.builtin_ski("example"), sc.snow_preset("hard"), mass=80, speed=8.0, slope_deg=20, traverse_deg=60.0
    )
    assert f"{t.radius:.2f} m" in ex.numbers.object


def test_custom_snow_takes_a_shear_strength():
    """The custom snow has the shear strength the presets carry: the verdict's shear
    margin is the library's for it, and an empty field leaves the criterion out."""
    from skicarve.explorer._views import CUSTOM

    ex = _app.Explorer(ski="A", snow="hard", mass=80, slope=20, speed=9, traverse=90)
    assert ex.ss_input.disabled and ex.ss_input.value == sc.snow_preset("hard").shear_strength / 1e3
    ex.snow_select.value = CUSTOM
    assert not ex.ss_input.disabled
    ex.k_input.value = "1e8"
    ex.py_input.value = 120.0
    ex.ss_input.value = 150.0
    snow = ex.inputs().snow
    assert (snow.k, snow.yield_pressure, snow.shear_strength) == (1e8, 120e3, 150e3)
    t = sc.carved_turn(
        sc.builtin_ski("A"), sc.LinearSnow(1e8, 120e3, 150e3), mass=80, speed=9, slope_deg=20, traverse_deg=90
    )
    html = ex.numbers.object
    assert t.shear_margin is not None and t.verdict() in html and "S_f = 150 kPa" in html
    assert f"{t.shear_margin:.2f}" in html
    ex.ss_input.value = None  # no shear strength: the pressure criterion alone
    assert ex.inputs().snow.shear_strength is None
    t = sc.carved_turn(
        sc.builtin_ski("A"), sc.LinearSnow(1e8, 120e3), mass=80, speed=9, slope_deg=20, traverse_deg=90
    )
    assert t.shear_margin is None and t.verdict() in ex.numbers.object and "S_f" not in ex.numbers.object


@pytest.mark.parametrize(
    "field, value", [("ss_input", -5.0), ("ss_input", 2e4), ("ss_input", 0.0), ("py_input", 2e6)]
)
def test_custom_snow_range_checks(field, value):
    from skicarve.explorer._views import CUSTOM

    ex = _app.Explorer(ski="A", snow="medium")
    ex.snow_select.value = CUSTOM
    getattr(ex, field).value = value
    name = "shear strength" if field == "ss_input" else "yield pressure"
    span = "(0, 10000] kPa" if field == "ss_input" else "(0, 1e+06] kPa"
    assert f"{name}: expected {span}, got {value:g}" in ex.message.object
    with pytest.raises(sc.InputError):
        ex.inputs()


def test_explorer_ranges_are_the_librarys():
    from skicarve.explorer._compute import SHEAR_KPA
    from skicarve.model.shear import SHEAR_STRENGTH_RANGE

    assert tuple(1e3 * v for v in SHEAR_KPA) == SHEAR_STRENGTH_RANGE
