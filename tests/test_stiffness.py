"""Stiffness from the construction (sections, layups) and from bending tests."""

from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import cumulative_simpson, quad

import skicarve as sc
from skicarve.analyses.bending import fit_bending_stiffness, three_point_moment
from skicarve.analyses.stiffness import MATERIALS, layup_to_ski
from skicarve.cli import main
from skicarve.io.bending_files import read_bending_csv
from skicarve.io.layup_files import layup_from_dict, load_layup
from skicarve.model.section import (
    Section,
    saint_venant_rectangle,
    torsion_prandtl,
    torsion_series,
    torsion_warping,
)

ROOT = Path(__file__).resolve().parents[1]
LAYUP = ROOT / "examples" / "layup_allmountain.toml"


# ------------------------------------------------------------------ torsion of a rectangle
@pytest.mark.parametrize("ratio,k1", [(1, 0.141), (2, 0.229), (5, 0.291), (10, 0.312)])
def test_saint_venant_series_matches_the_textbook_table(ratio, k1):
    # Timoshenko & Goodier, Theory of Elasticity, §109, table: J = k1 a b³
    assert saint_venant_rectangle(ratio, 1.0) == pytest.approx(k1 * ratio, abs=6e-4 * ratio)


@pytest.mark.parametrize("ratio", [1, 2, 3, 5, 8, 12, 20])
def test_homogeneous_rectangle_gives_the_exact_torsion_constant(ratio):
    b = 0.01
    G = 8e8
    s = Section.rectangle(ratio * b, b, E=1e10, G=G)
    exact = G * saint_venant_rectangle(ratio * b, b)
    assert torsion_prandtl(s) == pytest.approx(exact, rel=1e-5)
    assert torsion_series(s) == pytest.approx(exact, rel=1e-6)
    lower = torsion_prandtl(s, richardson=False)
    upper = torsion_warping(s)
    assert lower < exact < upper
    assert upper / lower - 1 < 2e-3


# ------------------------------------------------------------------ bending of a sandwich
def _sandwich(B=0.07, tf=0.001, tc=0.010, Ef=70e9, Ec=10e9, Gf=26e9, Gc=0.7e9):
    return Section(
        [-B / 2] * 3,
        [B / 2] * 3,
        [0, tf, tf + tc],
        [tf, tf + tc, 2 * tf + tc],
        [Ef, Ec, Ef],
        [Gf, Gc, Gf],
        [2800, 600, 2800],
    )


def test_symmetric_sandwich_gives_the_closed_form_EI():
    B, tf, tc, Ef, Ec = 0.07, 0.001, 0.010, 70e9, 10e9
    s = _sandwich(B, tf, tc, Ef, Ec)
    exact = Ec * B * tc**3 / 12 + 2 * Ef * B * (tf**3 / 12 + tf * ((tc + tf) / 2) ** 2)
    assert s.neutral_axis == pytest.approx(tf + tc / 2, rel=1e-14)
    assert s.EI == pytest.approx(exact, rel=1e-13)
    assert s.line_density == pytest.approx(B * (2 * tf * 2800 + tc * 600), rel=1e-13)


def test_asymmetric_stack_neutral_axis_by_hand():
    s = Section([-0.03] * 2, [0.03] * 2, [0, 0.002], [0.002, 0.012], [200e9, 10e9], [80e9, 1e9], [7850, 600])
    z0 = (200e9 * 0.002 * 0.001 + 10e9 * 0.010 * 0.007) / (200e9 * 0.002 + 10e9 * 0.010)
    assert s.neutral_axis == pytest.approx(z0, rel=1e-14)


# ------------------------------------------------------------------ torsion of a composite
def test_layered_GJ_converges_between_two_bounds():
    s = load_layup(LAYUP).section(0.0)
    lowers = [torsion_prandtl(s, n, n // 4, richardson=False) for n in (40, 80, 160, 320)]
    uppers = [torsion_warping(s, n, n // 4) for n in (40, 80, 160, 320)]
    assert np.all(np.diff(lowers) > 0) and np.all(np.diff(uppers) < 0)  # monotone, from both sides
    gaps = np.array(uppers) - np.array(lowers)
    rates = np.log2(gaps[:-1] / gaps[1:])
    # the bracket shrinks, approaching h² (pre-asymptotic: the steel edges make
    # material corners, and thin layers keep a minimum of two cells each)
    assert np.all(np.diff(rates) > 0) and rates[-1] > 1.5
    assert uppers[-1] / lowers[-1] - 1 < 1e-2  # the two independent formulations agree to 1 %
    best = torsion_prandtl(s)
    assert lowers[-1] <= best <= uppers[-1]


def test_wide_layered_strip_matches_the_one_dimensional_closed_form():
    """For B ≫ d the Prandtl function depends on z only: (Φ'/G)' = −2, Φ(0) = Φ(d) = 0,
    so GJ/B → 2 ∫ G(s)(C − 2s)(d − s) ds with C = 2 ∫G s ds / ∫G ds."""
    d_layers = [0.0012, 0.0009, 0.008, 0.0009, 0.001]
    Gs = [0.25e9, 5e9, 0.86e9, 5e9, 0.85e9]
    zb = np.concatenate([[0], np.cumsum(d_layers)])
    d = zb[-1]
    B = 200 * d
    s = Section([-B / 2] * 5, [B / 2] * 5, zb[:-1], zb[1:], [1e10] * 5, Gs, [1000] * 5)
    G = lambda z: Gs[min(int(np.searchsorted(zb, z, side="right")) - 1, 4)]  # noqa: E731
    pts = list(zb[1:-1])
    C = 2 * quad(lambda z: G(z) * z, 0, d, points=pts)[0] / quad(G, 0, d, points=pts)[0]
    per_width = 2 * quad(lambda z: G(z) * (C - 2 * z) * (d - z), 0, d, points=pts)[0]
    gj = torsion_prandtl(s, 400, 40)
    assert gj / (B * per_width) == pytest.approx(1.0, abs=1e-2)  # end effects O(d/B) < 1 %


def test_series_overestimates_a_layered_section():
    s = load_layup(LAYUP).section(0.0)
    assert torsion_series(s) > 1.1 * torsion_warping(s)  # an upper bound, and a loose one


# ------------------------------------------------------------------ layups
def test_example_layup_makes_a_ski_the_solver_accepts():
    lay = load_layup(LAYUP)
    ski, prof = layup_to_ski(lay)
    assert isinstance(ski, sc.Ski) and ski.x.size == lay.x.size
    assert np.all(prof.GJ_lower <= prof.GJ * (1 + 1e-9)) and np.all(prof.GJ <= prof.GJ_upper * (1 + 1e-9))
    i0 = int(np.argmin(np.abs(lay.x)))
    # line density by hand at the binding: Σ ρ b t
    w = lay.half_width[i0]
    t_core = np.interp(lay.x[i0], *lay.layers[4].thickness)
    by_hand = (
        MATERIALS["ptex"].density * (2 * w - 2 * 0.0022) * 0.0013
        + MATERIALS["steel"].density * 2 * 0.0022 * 0.0013
        + 2 * MATERIALS["glass-epoxy"].density * 2 * w * 0.0009
        + MATERIALS["titanal"].density * 2 * w * 0.0004
        + MATERIALS["ash"].density * 2 * w * t_core
        + MATERIALS["abs"].density * 2 * w * 0.0010
    )
    assert prof.line_density[i0] == pytest.approx(by_hand, rel=1e-12)
    res = sc.equilibrium(ski, Fz=1000, edging_angle_deg=40)
    assert res.converged, res.message


def _minimal(**layer):
    base = {
        "planform": {"x": [-0.8, -0.4, 0, 0.4, 0.9], "half_width": [0.05, 0.04, 0.035, 0.04, 0.05]},
        "layers": [{"name": "core", "material": "ash", "thickness": 0.01} | layer],
    }
    return base


@pytest.mark.parametrize(
    "data,field",
    [
        (_minimal(material="unobtainium"), "layers[0].material"),
        (_minimal(width={"strip": -1}), "layers[0].width"),
        (_minimal(width="half"), "layers[0].width"),
        (_minimal(thickness=0.5), "layers[0].thickness"),
        (_minimal(thickness={"x": [0, -1], "value": [0.01, 0.01]}), "layers[0].thickness"),
        (_minimal(level="previous"), "layers[0].level"),
        ({"layers": []}, "planform"),
        (
            {
                "planform": {"x": [-0.8, -0.4, 0, 0.4, 0.9], "half_width": [50, 40, 35, 40, 50]},
                "layers": [{"material": "ash", "thickness": 0.01}],
            },
            "half_width",
        ),
    ],
)
def test_bad_layups_name_the_field(data, field):
    with pytest.raises(sc.InputError) as ei:
        layup_from_dict(data)
    assert ei.value.field == field and "\n" not in str(ei.value)


def test_cli_layup(tmp_path, capsys):
    out, png, csvp = tmp_path / "ski.toml", tmp_path / "s.png", tmp_path / "s.csv"
    assert main(["layup", str(LAYUP), "--out", str(out), "--plot", str(png), "--csv", str(csvp)]) == 0
    assert "GJ bounds" in capsys.readouterr().out
    ski = sc.load_ski(out)
    assert ski.EI.max() > 100 and png.stat().st_size > 10_000
    assert len(csvp.read_text().splitlines()) == ski.x.size + 1
    bad = tmp_path / "bad.toml"
    bad.write_text("[planform]\nx = [0, 1]\n")
    assert main(["layup", str(bad)]) == 2
    assert capsys.readouterr().err.startswith("skicarve: error: planform")


# ------------------------------------------------------------------ bending tests
A, B, P, F1, F2 = -0.70, 0.75, 0.0, 50.0, 250.0


def ei_true(x):
    return 120 + 480 * np.exp(-((x / 0.35) ** 2)) + 60 * x


def exact_deflection(F, x, EI=ei_true):
    """δ'' = −M/EI integrated twice on a fine grid (Simpson), δ = 0 at the supports."""
    xf = np.linspace(A, B, 40001)
    d2 = -three_point_moment(xf, A, B, P, F) / EI(xf)
    d0 = cumulative_simpson(cumulative_simpson(d2, x=xf, initial=0), x=xf, initial=0)
    d0 -= d0[0] + (d0[-1] - d0[0]) * (xf - A) / (B - A)
    return np.interp(x, xf, d0)


XS = np.round(np.arange(-0.80, 0.855, 0.01), 4)  # 1 cm stations, beyond both supports


def _measure(noise, seed, EI=ei_true):
    rng = np.random.default_rng(seed)
    dead = 0.4 * exact_deflection(30.0, XS, EI) + 1e-3  # dead weight and an offset, in both
    d1 = exact_deflection(F1, XS, EI) + dead + rng.normal(0, noise, XS.size)
    d2 = exact_deflection(F2, XS, EI) + dead + rng.normal(0, noise, XS.size)
    return d1, d2


@pytest.mark.parametrize("noise,tol", [(0.02e-3, 0.05), (0.1e-3, 0.15)])
@pytest.mark.parametrize("given", [True, False])
def test_synthetic_round_trip(noise, tol, given):
    worst = 0.0
    for seed in range(10):
        d1, d2 = _measure(noise, seed)
        fit = fit_bending_stiffness(XS, d1, d2, a=A, b=B, p=P, F1=F1, F2=F2, sigma=noise if given else None)
        m = fit.reliable(0.8)
        worst = max(worst, float(np.max(np.abs(fit.EI[m] / ei_true(fit.x[m]) - 1))))
        if not given:  # σ of the difference estimated within 30 %
            assert fit.sigma == pytest.approx(noise * np.sqrt(2), rel=0.3)
    assert worst <= tol


def test_uniform_beam_is_recovered_exactly():
    uniform = lambda x: np.full_like(x, 300.0)  # noqa: E731
    d1, d2 = _measure(0.0, 0, uniform)
    fit = fit_bending_stiffness(XS, d1, d2, a=A, b=B, p=P, F1=F1, F2=F2, sigma=1e-9)
    m = fit.reliable(0.9)
    assert np.max(np.abs(fit.EI[m] / 300.0 - 1)) < 1e-4


def test_flipped_deflections_are_noticed():
    d1, d2 = _measure(0.02e-3, 1)
    ref = fit_bending_stiffness(XS, d1, d2, a=A, b=B, p=P, F1=F1, F2=F2, sigma=0.02e-3)
    flip = fit_bending_stiffness(XS, -d1, -d2, a=A, b=B, p=P, F1=F1, F2=F2, sigma=0.02e-3)
    assert flip.sign == -1 and flip.notes
    np.testing.assert_allclose(flip.EI, ref.EI, rtol=1e-9)


def test_merge_into_a_ski_file(tmp_path):
    ski = sc.builtin_ski("example")
    d1, d2 = _measure(0.02e-3, 2)
    fit = fit_bending_stiffness(XS, d1, d2, a=A, b=B, p=P, F1=F1, F2=F2, sigma=0.02e-3)
    merged = fit.merge_into(ski)
    m = fit.reliable()
    inside = (ski.x >= fit.x[m].min()) & (ski.x <= fit.x[m].max())
    np.testing.assert_allclose(merged.EI[inside], np.interp(ski.x[inside], fit.x, fit.EI))
    np.testing.assert_array_equal(merged.EI[~inside], ski.EI[~inside])
    assert "three-point bending" in merged.notes
    assert sc.equilibrium(merged, Fz=1000, edging_angle_deg=30).converged


def _write(path, rows, header="x_m,deflection_F1_m,deflection_F2_m"):
    path.write_text(header + "\n" + "\n".join(",".join(f"{v:.8g}" for v in r) for r in rows) + "\n")
    return path


@pytest.mark.parametrize(
    "kwargs,field",
    [
        (dict(p=0.8), "p"),
        (dict(p=-0.7), "p"),
        (dict(F2=50.0), "F2"),
        (dict(F1=300.0), "F2"),
        (dict(a=0.8, b=0.75), "b"),
        (dict(sigma=-1e-3), "sigma"),
    ],
)
def test_bad_bending_parameters(kwargs, field):
    d1, d2 = _measure(0.02e-3, 0)
    args = dict(a=A, b=B, p=P, F1=F1, F2=F2) | kwargs
    with pytest.raises(sc.InputError) as ei:
        fit_bending_stiffness(XS, d1, d2, **args)
    assert ei.value.field == field and "\n" not in str(ei.value)


def test_bad_measurement_files(tmp_path, capsys):
    d1, d2 = _measure(0.02e-3, 0)
    good = [(x, a, b) for x, a, b in zip(XS, d1, d2, strict=True)]
    cases = {
        "missing columns": (
            _write(tmp_path / "m.csv", [r[:2] for r in good], "x_m,deflection_F1_m"),
            "CSV: missing column(s) deflection_F2_m",
        ),
        "unsorted x": (
            _write(tmp_path / "u.csv", [good[1], good[0], *good[2:]]),
            "x_m: must be strictly increasing",
        ),
        "too few points": (_write(tmp_path / "f.csv", good[::20]), "x_m: too few points"),
        "not a number": (
            _write(tmp_path / "n.csv", good).write_text("x_m,deflection_F1_m,deflection_F2_m\n0,abc,1\n")
            and tmp_path / "n.csv",
            "deflection_F1_m: non-numeric",
        ),
    }
    for name, (path, msg) in cases.items():
        argv = ["fit-ei", str(path), "--a", str(A), "--b", str(B), "--p", "0", "--F1", "50", "--F2", "250"]
        assert main(argv) == 2, name
        err = capsys.readouterr().err.strip()
        assert err.startswith(f"skicarve: error: {msg}") and "\n" not in err, (name, err)
    p = _write(tmp_path / "ok.csv", good)
    for extra, msg in (
        (["--p", "0.9"], "p: the load must lie between"),
        (["--F2", "50"], "F2: the two loads must differ"),
    ):
        argv = [
            "fit-ei",
            str(p),
            "--a",
            str(A),
            "--b",
            str(B),
            "--p",
            "0",
            "--F1",
            "50",
            "--F2",
            "250",
            *extra,
        ]
        assert main(argv) == 2
        assert msg in capsys.readouterr().err


def test_cli_fit_ei_round_trip(tmp_path, capsys):
    x, d1, d2 = read_bending_csv(ROOT / "examples" / "bending_test.csv")
    assert x.size > 100
    ski_file = tmp_path / "ski.toml"
    sc.save_ski(sc.builtin_ski("example"), ski_file)
    png, out = tmp_path / "fit.png", tmp_path / "ei.csv"
    assert (
        main(
            [
                "fit-ei",
                str(ROOT / "examples" / "bending_test.csv"),
                "--a",
                "-0.70",
                "--b",
                "0.75",
                "--p",
                "0",
                "--F1",
                "50",
                "--F2",
                "250",
                "--sigma-mm",
                "0.05",
                "--into",
                str(ski_file),
                "--plot",
                str(png),
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert "EI merged" in capsys.readouterr().out
    merged, orig = sc.load_ski(ski_file), sc.builtin_ski("example")
    # the example data were made from the example ski's own EI (scripts/make_bending_example.py)
    assert np.max(np.abs(merged.EI / orig.EI - 1)) < 0.10
    assert png.stat().st_size > 10_000 and out.read_text().startswith("x_m,EI_Nm2")


def test_custom_materials_and_layup_files(tmp_path):
    data = _minimal(material="mywood")
    data["materials"] = {"mywood": {"E": 9e9, "G": 6e8, "density": 500.0, "source": "test"}}
    lay = layup_from_dict(data)
    s = lay.section(0.0)
    assert s.E[0] == 9e9 and s.G[0] == 6e8
    # EI of the single 10 mm layer by hand: E (2w) d³/12
    assert s.EI == pytest.approx(9e9 * 2 * 0.035 * 0.01**3 / 12, rel=1e-12)
    data["materials"]["mywood"].pop("E")
    with pytest.raises(sc.InputError) as ei:
        layup_from_dict(data)
    assert ei.value.field == "materials.mywood.E"
    with pytest.raises(sc.InputError, match="LAYUP: no such file"):
        load_layup(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("name = [unclosed\n")
    with pytest.raises(sc.InputError, match="LAYUP: not valid TOML"):
        load_layup(bad)


def test_merge_needs_overlap():
    """A fit in other coordinates than the ski's (here shifted by 3 m) is refused."""
    d1, d2 = _measure(0.02e-3, 3)
    x_shifted = XS + 3.0
    fit = fit_bending_stiffness(x_shifted, d1, d2, a=A + 3, b=B + 3, p=P + 3, F1=F1, F2=F2)
    with pytest.raises(sc.InputError, match="--into: no station of the ski"):
        fit.merge_into(sc.builtin_ski("example"))
