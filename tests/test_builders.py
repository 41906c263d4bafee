"""Issue 19 item 1: ``skicarve ski new | show | convert`` and the catalogue numbers."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from helpers import local_cluster_client

import skicarve as sc
from skicarve.cli import main
from skicarve.io.ski_files import load_stations_csv, save_stations_csv
from skicarve.model.catalogue import catalogue_ski, describe, stiffness_from_points

# catalogue numbers as a builder gives them (CLI units) and what `ski show` must read back (SI)
CATALOGUE = {
    "--length": ("176", "length_m", 1.76),
    "--radius": ("16.5", "sidecut_radius_m", 16.5),
    "--camber": ("5.5", "camber_height_m", 5.5e-3),
    "--tip-rise": ("42", "tip_rise_m", 42e-3),
    "--tail-rise": ("18", "tail_rise_m", 18e-3),
    "--mass": ("2.1", "mass_kg", 2.1),
}
WIDTHS = ("121/73/104", {"shovel_width_m": 0.121, "waist_width_m": 0.073, "tail_width_m": 0.104})


def _run(capsys, *argv):
    rc = main(list(argv))
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


@pytest.mark.parametrize("suffix", [".toml", ".csv"])
def test_new_show_round_trip_reproduces_the_catalogue(tmp_path, capsys, suffix):
    """Every catalogue number given to `ski new` comes back from `ski show` to 0.1 %."""
    out = tmp_path / f"built{suffix}"
    argv = ["ski", "new", str(out), "--widths", WIDTHS[0]]
    for flag, (val, _, _) in CATALOGUE.items():
        argv += [flag, val]
    rc, _, err = _run(capsys, *argv)
    assert rc == 0, err
    rc, text, err = _run(capsys, "ski", "show", str(out), "--json")
    assert rc == 0, err
    got = json.loads(text)
    expected = {key: v for _, key, v in CATALOGUE.values()} | WIDTHS[1]
    for key, v in expected.items():
        assert got[key] == pytest.approx(v, rel=1e-3), key


def test_round_trip_with_measured_stiffness(tmp_path, capsys):
    """EI and GJ given at points are in the file exactly at those points."""
    out = tmp_path / "measured.toml"
    ei = [(-0.7, 55.0), (-0.3, 420.0), (0.0, 700.0), (0.4, 380.0), (0.8, 40.0)]
    gj = [(-0.7, 80.0), (0.0, 640.0), (0.8, 60.0)]
    txt = lambda pts: ",".join(f"{x}:{v}" for x, v in pts)  # noqa: E731
    rc, _, err = _run(capsys, "ski", "new", str(out), "--ei", txt(ei), "--gj", txt(gj))
    assert rc == 0, err
    ski = sc.load_ski(out)
    for pts, name in ((ei, "EI"), (gj, "GJ")):
        for x, v in pts:
            assert ski.interp(name, x) == pytest.approx(v, rel=1e-12)
        # monotone between the points: no overshoot above the largest point
        assert getattr(ski, name).max() == pytest.approx(max(v for _, v in pts))


def test_new_says_how_many_stations_and_why(tmp_path, capsys):
    """--stations 121 gives 121 evenly spaced stations plus the contact points, waist and
    mounting point where they fall between them: the message counts both, and the file has them."""
    out = tmp_path / "s.toml"
    rc, text, err = _run(capsys, "ski", "new", str(out), "--stations", "121")
    assert rc == 0, err
    n = sc.load_ski(out).x.size
    assert n > 121 and f"{n} stations (121 evenly spaced, plus {n - 121} where" in text.splitlines()[0]


def test_pchip_stays_between_the_points():
    x = np.linspace(-0.9, 0.9, 400)
    pts = [(-0.8, 30.0), (-0.2, 600.0), (0.2, 610.0), (0.8, 25.0)]
    ei = stiffness_from_points(x, pts)
    assert ei.min() >= 25.0 - 1e-12 and ei.max() <= 610.0 + 1e-12  # PCHIP does not overshoot
    np.testing.assert_allclose(stiffness_from_points([p[0] for p in pts], pts), [p[1] for p in pts])
    np.testing.assert_allclose(ei[x <= -0.8], 30.0, rtol=1e-12)  # constant beyond the points
    np.testing.assert_allclose(ei[x >= 0.8], 25.0, rtol=1e-12)


def test_describe_against_closed_forms():
    """Camber arch, swing weight and balance point of a catalogue ski from their definitions."""
    ski = catalogue_ski(camber_height=0.006, mass=2.0, n_stations=2001)
    d = describe(ski)
    assert d["camber_height_m"] == pytest.approx(0.006, rel=1e-9)
    # independent quadrature of the second moment about the centre of mass (Simpson, fine grid)
    from scipy.integrate import simpson

    xf = np.linspace(ski.x_tail, ski.x_tip, 20001)
    rho = ski.interp("line_density", xf)
    m = simpson(rho, x=xf)
    xc = simpson(rho * xf, x=xf) / m
    assert d["balance_point_m"] == pytest.approx(xc, abs=1e-5)
    assert d["swing_weight_kgm2"] == pytest.approx(simpson(rho * (xf - xc) ** 2, x=xf), rel=1e-4)
    # a uniform bar of the ski's length: m l² / 12 (the ski's taper makes it smaller)
    assert d["swing_weight_kgm2"] < m * ski.length**2 / 12


def test_convert_toml_csv_toml_is_exact(tmp_path, capsys):
    src = tmp_path / "a.toml"
    sc.save_ski(sc.builtin_ski("A"), src)
    rc, _, err = _run(capsys, "ski", "convert", str(src), str(tmp_path / "a.csv"))
    assert rc == 0, err
    rc, _, err = _run(
        capsys, "ski", "convert", str(tmp_path / "a.csv"), str(tmp_path / "b.toml"), "--name", "A again"
    )
    assert rc == 0, err
    a, b = sc.load_ski(src), sc.load_ski(tmp_path / "b.toml")
    assert b.name == "A again"
    for name in ("x", "half_width", "camber", "EI", "GJ", "line_density", "thickness"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def test_csv_without_density_needs_mass(tmp_path, capsys):
    ski = sc.builtin_ski("B")
    path = save_stations_csv(ski, tmp_path / "s.csv")
    text = path.read_text().splitlines()
    cols = text[0].split(",")
    keep = [i for i, c in enumerate(cols) if c != "line_density"]
    path.write_text("\n".join(",".join(r.split(",")[i] for i in keep) for r in text) + "\n")
    rc, _, err = _run(capsys, "ski", "show", str(path))
    assert rc == 2 and "line_density" in err and len(err.strip().splitlines()) == 1
    rc, out, err = _run(capsys, "ski", "show", str(path), "--mass", "2.9", "--json")
    assert rc == 0, err
    assert json.loads(out)["mass_kg"] == pytest.approx(2.9)
    assert load_stations_csv(path, mass=2.9).sidecut_radius == pytest.approx(ski.sidecut_radius)


def test_plots_are_written(tmp_path, capsys):
    rc, _, err = _run(capsys, "ski", "new", str(tmp_path / "n.toml"), "--plot", str(tmp_path / "n.png"))
    assert rc == 0, err
    rc, _, err = _run(capsys, "ski", "show", "A", "--plot", str(tmp_path / "a.svg"))
    assert rc == 0, err
    assert (tmp_path / "n.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert b"<svg" in (tmp_path / "a.svg").read_bytes()[:500]


@pytest.mark.parametrize(
    "args, flag",
    [
        (["--length", "1.7"], "--length"),
        (["--widths", "110/66"], "--widths"),
        (["--widths", "60/66/100"], "--widths"),
        (["--widths", "110/abc/100"], "--widths"),
        (["--radius", "80"], "--radius"),
        (["--radius", "nan"], "--radius"),
        (["--mass", "2500"], "--mass"),
        (["--camber", "400"], "--camber"),
        (["--ei", "0:600"], "--ei"),
        (["--ei", "0:600,0:500"], "--ei"),
        (["--ei", "0:600,0.5:6e8"], "--ei"),
        (["--ei", "0:600,0.5"], "--ei"),
        (["--ei", "0:600,0.5:100", "--ei-max", "700"], "--ei"),
        (["--gj-ratio", "0"], "--gj-ratio"),
        (["--stations", "3"], "--stations"),
        (["--flex", "wobbly"], "--flex"),
    ],
)
def test_new_bad_input_one_line_exit_2(tmp_path, capsys, args, flag):
    out = tmp_path / "x.toml"
    rc, _, err = _run(capsys, "ski", "new", str(out), *args)
    assert rc == 2
    assert flag in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not out.exists()


@pytest.mark.parametrize(
    "argv, flag",
    [
        (["ski", "new", "x.txt"], "OUT"),
        (["ski", "show", "nope.toml"], "SKI"),
        (["ski", "show", "A", "--mass", "2"], "--mass"),
        (["ski", "convert", "A", "a.json"], "OUT"),
    ],
)
def test_paths_bad_input(tmp_path, capsys, monkeypatch, argv, flag):
    monkeypatch.chdir(tmp_path)
    rc, _, err = _run(capsys, *argv)
    assert rc == 2 and flag in err and len(err.strip().splitlines()) == 1


def test_flex_shapes_order():
    """The named flexes grow stiffer in the order of their names."""
    means = [catalogue_ski(flex=f).mean_EI for f in ("soft", "medium", "stiff", "race")]
    assert means == sorted(means)


# ---------------------------------------------------------------- item 2: compare
@pytest.fixture(scope="module")
def comp_AB():
    from skicarve.analyses.compare import comparison

    return comparison(
        [sc.builtin_ski("A"), sc.builtin_ski("B")], "hard", mass=80, speed=10, slope_deg=20, traverse_deg=[90]
    )


def test_compare_limit_speed_is_where_the_snow_yields(comp_AB):
    """At the table's limit speed a carved turn, computed afresh, has max k e = p_y (0.2 %)."""
    snow = sc.snow_preset("hard")
    for ski, v in zip(comp_AB.skis, comp_AB.table.column("limit_speed_90_m_s"), strict=True):
        t = sc.carved_turn(ski, snow, mass=80, speed=v, slope_deg=20, traverse_deg=90)
        assert t.equilibrium.elastic_max_pressure / snow.yield_pressure == pytest.approx(1.0, abs=2e-3)


def test_compare_table_matches_direct_results(comp_AB):
    rows = comp_AB.table.to_dicts()
    snow = sc.snow_preset("hard")
    for ski, row in zip(comp_AB.skis, rows, strict=True):
        eq = sc.equilibrium(ski, snow, Fz=1.5 * 80 * sc.GRAVITY, edging_angle_deg=45)
        assert row["max_pressure_kPa"] == pytest.approx(eq.max_pressure / 1e3, rel=1e-9)
        assert row["sidecut_radius_m"] == pytest.approx(ski.sidecut_radius)
    # the larger sidecut radius (B, 20.9 m against 15.8 m) carves the wider turns
    assert rows[1]["r_45_m"] > rows[0]["r_45_m"] and rows[1]["r_135_m"] > rows[0]["r_135_m"]
    # along the turn the radius shrinks (Eq. 12: more gravity into the turn after the fall line)
    for row in rows:
        assert row["r_45_m"] > row["r_90_m"] > row["r_135_m"]


def test_compare_lowest_limit_counts_angles_where_the_snow_always_gives_way(comp_AB):
    """Ski A on hard snow: at 135° (one of the table's angles, computed with the 90° asked
    for) the snow gives way at every speed (no speed carves), so the lowest limit is 0 m/s
    at 135°, not the lowest of the angles that have a limit speed."""
    ski, snow = comp_AB.skis[0], sc.snow_preset("hard")
    assert 135.0 in list(comp_AB.traverse_deg)
    at135 = sc.carving_limit(ski, snow, mass=80, slope_deg=20, traverse_deg=135)
    assert at135.limited_by == "yield-at-every-speed" and at135.speed is None
    row = comp_AB.table.to_dicts()[0]
    assert row["limit_speed_90_m_s"] > 0
    assert (row["limit_speed_min_m_s"], row["limit_speed_min_at_deg"]) == (0.0, 135.0)
    assert row["no_carving_speed_deg"] == "135"  # (45° and 90° have a limit speed)
    assert sc.carving_limit(ski, snow, mass=80, slope_deg=20, traverse_deg=45).speed > 0


def test_compare_same_ski_twice_gives_equal_rows():
    from skicarve.analyses.compare import comparison

    ski = sc.builtin_ski("A")
    c = comparison([ski, ski.replace(name="copy")], sc.LinearSnow(1e8), traverse_deg=[90])
    a, b = c.table.to_dicts()
    assert {k: v for k, v in a.items() if k != "ski"} == {k: v for k, v in b.items() if k != "ski"}
    assert a["limit_speed_90_m_s"] is None  # no yield pressure, no limit
    assert a["limit_speed_min_m_s"] is None and a["limit_speed_min_at_deg"] is None
    assert a["no_carving_speed_deg"] is None


def test_compare_dataframe_or_table():
    from skicarve.analyses.compare import ComparisonTable

    out = sc.compare([sc.builtin_ski("B")], sc.LinearSnow(1e8), traverse_deg=[90])
    try:
        import pandas as pd
    except ImportError:
        assert isinstance(out, ComparisonTable)
        with pytest.raises(ImportError, match="pandas"):
            out.to_dataframe()
    else:
        assert isinstance(out, pd.DataFrame)
        assert list(out.columns)[:3] == ["ski", "snow", "sidecut_radius_m"]
        assert out["r_90_m"].iloc[0] == pytest.approx(
            sc.carved_turn(
                sc.builtin_ski("B"), sc.LinearSnow(1e8), mass=80, speed=10, slope_deg=20, traverse_deg=90
            ).radius
        )


def test_compare_cli_report(tmp_path, capsys):
    out = tmp_path / "cmp"
    rc, text, err = _run(
        capsys, "compare", "A", "B", "--traverse", "90", "--snow", "hard", "--out", str(out), "--json"
    )
    assert rc == 0, err
    rows = json.loads(text)
    assert [r["ski"] for r in rows] == ["ski A (reconstruction)", "ski B (reconstruction)"]
    page = (out / "report.html").read_text()
    assert page.count("<img") == 4 and "limit_speed_90_m_s" in page
    for name in ("skis", "pressure", "turn", "limits"):
        assert (out / f"{name}.png").read_bytes()[:4] == b"\x89PNG"
    assert (out / "table.csv").read_text().splitlines()[0].startswith("ski,snow,")


@pytest.mark.parametrize(
    "args, flag",
    [
        (["A", "--snow", "slush"], "--snow"),
        (["A", "--traverse", "0:180:0.5"], "--traverse"),
        (["A", "--traverse", "200"], "--traverse"),
        (["A", "--k", "1e8"], "--k"),
        (["A", "--mass", "-3"], "--mass"),
        (["A", "nope.toml"], "SKI"),
    ],
)
def test_compare_bad_input(tmp_path, capsys, args, flag):
    rc, _, err = _run(capsys, "compare", *args, "--out", str(tmp_path / "o"))
    assert rc == 2 and flag in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


# ----------------------------------------------------------------- item 3: design
def _known_targets():
    """Targets computed beforehand, by a carved turn, of a ski with known parameters."""
    from skicarve.model.catalogue import catalogue_ski

    snow = sc.snow_preset("hard")
    known = {"sidecut_radius": 17.0, "EI_max": 800.0}
    ski = catalogue_ski(sidecut_radius=17.0, EI_max=800.0)
    t = sc.carved_turn(
        ski, snow, mass=80, speed=10, slope_deg=20, traverse_deg=90, rtol=1e-10, n_elements=100
    )
    return snow, known, t


def test_design_recovers_a_known_ski():
    """From perturbed parameters (R 14 m, EI_max 550 N m²) the design finds R 17 m, EI_max 800 N m²
    from the radius and the contact ratio of their turn."""
    from skicarve.analyses.design import DesignProblem, Target, design

    snow, known, t = _known_targets()
    prob = DesignProblem(
        bounds={"sidecut_radius": (12.0, 24.0), "EI_max": (400.0, 1400.0)},
        targets=[
            Target("turn_radius", value=t.radius, speed=10.0),
            Target("contact_ratio", value=t.contact_ratio, speed=10.0),
        ],
        snow=snow,
        base={"sidecut_radius": 14.0, "EI_max": 550.0},
    )
    res = design(prob, starts=1)
    assert res.feasible and all(o.met for o in res.outcomes)
    # the precision the targets allow: met to ~1e-5 relative, and the Jacobian of
    # (r, contact) against (R, EI_max) is well conditioned (sensitivities below)
    assert res.parameters["sidecut_radius"] == pytest.approx(known["sidecut_radius"], rel=1e-3)
    assert res.parameters["EI_max"] == pytest.approx(known["EI_max"], rel=1e-3)
    sens = next(iter(res.sensitivities.values()))
    assert sens["sidecut_radius"] > 0.5  # r grows with R (Howe: r ≈ R cos φ)


def test_design_infeasible_names_the_binding_constraint(tmp_path, capsys):
    """A 12 m turn at 10 m/s without the snow yielding on hard snow is out of reach for
    these bounds (the pressure ratio stays above 2): exit 4, the report, the compromise."""
    out = tmp_path / "d.toml"
    rc, text, err = _run(
        capsys, "design", str(out), "--free", "sidecut_radius=12:24", "--target", "turn_radius=12@10",
        "--range", "pressure_ratio=:1@10", "--starts", "1", "--json",
    )  # fmt: skip
    assert rc == 4, err
    d = json.loads(text)
    assert not d["feasible"] and "pressure_ratio" in d["binding"]
    assert "cannot all be met" in err and len(err.strip().splitlines()) == 1
    assert out.exists() and sc.load_ski(out).sidecut_radius == pytest.approx(
        d["parameters"]["sidecut_radius"]
    )


def test_design_cli_writes_the_ski(tmp_path, capsys):
    out = tmp_path / "d.toml"
    rc, text, err = _run(
        capsys, "design", str(out), "--free", "sidecut_radius=12:24", "--target", "turn_radius=11@10",
        "--set", "length=1.75", "--starts", "1",
    )  # fmt: skip
    assert rc == 0, err
    ski = sc.load_ski(out)
    assert ski.length == pytest.approx(1.75)
    t = sc.carved_turn(
        ski, sc.snow_preset("hard"), mass=80, speed=10, slope_deg=20, traverse_deg=90, n_elements=100
    )
    assert t.radius == pytest.approx(11.0, rel=1e-4)
    assert "sensitivities" in text


def test_pareto_front_trades_radius_for_pressure():
    from skicarve.analyses.design import DesignProblem, Target, pareto_front

    prob = DesignProblem(
        bounds={"sidecut_radius": (12.0, 24.0)},
        targets=[Target("mass", max=5.0)],
        snow=sc.snow_preset("hard"),
    )
    f = pareto_front(
        prob, Target("turn_radius", min=0, speed=8), Target("pressure_ratio", min=0, speed=8), n=4
    )
    ok = f.feasible
    # along the front: the tighter turn costs pressure
    assert np.all(np.diff(f.first[ok]) < 0) and np.all(np.diff(f.second[ok]) > 0)


@pytest.mark.parametrize(
    "args, flag",
    [
        (["--free", "sidecut_radius=24:12", "--target", "turn_radius=12@10"], "--free"),
        (["--free", "sidecut_radius=12:12", "--target", "turn_radius=12@10"], "--free"),
        (["--free", "wobble=1:2", "--target", "turn_radius=12@10"], "--free"),
        (["--free", "sidecut_radius=a:12", "--target", "turn_radius=12@10"], "--free"),
        (["--free", "sidecut_radius=12:24", "--target", "turn_radius=twelve@10"], "--target"),
        (["--free", "sidecut_radius=12:24", "--target", "turn_radius=12"], "--target"),
        (["--free", "sidecut_radius=12:24", "--target", "turn_radius=12@fast"], "--target"),
        (["--free", "sidecut_radius=12:24", "--target", "speediness=12@10"], "--target"),
        (["--free", "sidecut_radius=12:24", "--range", "contact_ratio=0.3:0.1@10"], "--range"),
        (["--free", "sidecut_radius=12:24", "--carving-speed", "nan"], "--carving-speed"),
        (["--free", "sidecut_radius=12:24"], "--target"),
        (["--target", "turn_radius=12@10"], "--free"),
        (["--free", "sidecut_radius=12:24", "--target", "turn_radius=12@10", "--set", "colour=1"], "--set"),
        (["--free", "sidecut_radius=12:24", "--target", "turn_radius=12@10", "--starts", "0"], "--starts"),
        (["--free", "sidecut_radius=12:24", "--target", "turn_radius=12@10", "--plot", "x.png"], "--plot"),
        (
            ["--free", "sidecut_radius=12:24", "--target", "turn_radius=12@10", "--scheduler", "fast"],
            "--scheduler",
        ),
        (
            ["--free", "sidecut_radius=12:24", "--range", "shear_margin=:1@10", "--shear-strength", "-3"],
            "--shear-strength",
        ),
    ],
)
def test_design_bad_input(tmp_path, capsys, monkeypatch, args, flag):
    monkeypatch.chdir(tmp_path)
    rc, _, err = _run(capsys, "design", "d.toml", *args)
    assert rc == 2, err
    assert flag in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not (tmp_path / "d.toml").exists()


def test_design_problem_api_errors():
    from skicarve.analyses.design import DesignProblem, Target

    snow = sc.snow_preset("hard")
    t = Target("turn_radius", value=12.0, speed=10.0)
    with pytest.raises(sc.InputError, match="not below"):
        DesignProblem({"EI_max": (900.0, 500.0)}, [t], snow)
    with pytest.raises(sc.InputError, match="unknown parameter"):
        DesignProblem({"EImax": (500.0, 900.0)}, [t], snow)
    with pytest.raises(sc.InputError, match="value"):
        Target("turn_radius", value="12", speed=10.0)  # type: ignore[arg-type]
    with pytest.raises(sc.InputError, match="yield pressure"):
        DesignProblem({"EI_max": (500.0, 900.0)}, [Target("carving_speed", min=8.0)], sc.LinearSnow(1e8))


def test_design_old_import_paths_after_the_split():
    """analyses/design.py was split by topic (issue 13); every public name of before is still
    importable from skicarve.analyses.design and is the object of its new module."""
    from skicarve.analyses import design as d
    from skicarve.analyses import design_pareto, design_problem, design_result

    for name, mod in [
        ("PARAMETERS", design_problem), ("QUANTITIES", design_problem), ("TURN_QUANTITIES", design_problem),
        ("DesignTarget", design_problem), ("Target", design_problem), ("DesignProblem", design_problem),
        ("DesignResult", design_result), ("TargetOutcome", design_result),
        ("ParetoFront", design_pareto), ("pareto_front", design_pareto),
    ]:  # fmt: skip
        assert getattr(d, name) is getattr(mod, name), name
    assert d.Target is d.DesignTarget and sc.design is d.design and sc.pareto_front is d.pareto_front


@pytest.fixture(scope="module")
def client():
    """A LocalCluster of two single-threaded worker processes (tests/helpers.py)."""
    with local_cluster_client() as c:
        yield c


@pytest.mark.cluster
def test_design_and_front_on_a_cluster_equal_serial(client):
    """The starts of a design and the interior points of a Pareto front run as tasks: on
    two worker processes they give the serial numbers, bit for bit."""
    from skicarve.analyses.design import DesignProblem, Target, design, pareto_front

    prob = DesignProblem(
        bounds={"sidecut_radius": (12.0, 24.0), "EI_max": (400.0, 1400.0)},
        targets=[Target("turn_radius", value=12.0, speed=10.0)],
        snow=sc.snow_preset("hard"),
    )
    runs = [design(prob, starts=3, maxiter=15, scheduler=sch) for sch in ("serial", client)]
    a, b = runs
    assert a.parameters == b.parameters and a.objective == b.objective
    assert [o.achieved for o in a.outcomes] == [o.achieved for o in b.outcomes]
    assert a.sensitivities == b.sensitivities and (a.evaluations, a.turns) == (b.evaluations, b.turns)
    one = DesignProblem({"sidecut_radius": (12.0, 24.0)}, [Target("mass", max=5.0)], sc.snow_preset("hard"))
    fronts = [
        pareto_front(
            one,
            Target("turn_radius", min=0, speed=8),
            Target("pressure_ratio", min=0, speed=8),
            n=4,
            maxiter=15,
            scheduler=sch,
        )  # fmt: skip
        for sch in ("serial", client)
    ]
    for name in ("first", "second", "eps", "feasible"):
        np.testing.assert_array_equal(getattr(fronts[0], name), getattr(fronts[1], name))
    assert fronts[0].parameters == fronts[1].parameters


def test_design_scheduler_bad_input():
    from skicarve.analyses.design import DesignProblem, Target, design

    prob = DesignProblem({"EI_max": (500.0, 900.0)}, [Target("mass", max=5.0)], sc.snow_preset("hard"))
    for bad in ("parallel", "tcp://", 3):
        with pytest.raises(sc.InputError, match="scheduler"):
            design(prob, starts=2, scheduler=bad)


# ------------------------------------------- the issue's example: carving by the shear criterion
def test_linear_law_cannot_hold_a_12_m_turn_at_10_m_s_on_hard_snow():
    """Under the linear law a section of triangular contact sinks e = sqrt(2 tan φ f / k), so
    the groove wall's area A = ∫ e cos φ dx = ∫ sqrt(f sin 2φ / k) dx is at most
    sqrt(T l / k) for a normal force T spread over a length l (Cauchy-Schwarz; sin 2φ <= 1).
    The turns computed obey that bound, and for a 12 m turn at 10 m/s (80 kg, 20°, fall
    line) on the hard preset it leaves the wall short of the lateral force whatever the ski."""
    snow = sc.snow_preset("hard")
    m, v, r, slope = 80.0, 10.0, 12.0, math.radians(20.0)
    N, L = m * 9.81 * math.cos(slope), m * v * v / r  # fall line: no pull of the slope across
    for R, ei in ((14.0, 1400.0), (16.0, 800.0), (18.0, 400.0)):
        ski = sc.Ski.from_catalogue(sidecut_radius=R, EI_max=ei)
        t = sc.carved_turn(ski, snow, mass=m, speed=v, slope_deg=20, traverse_deg=90, n_elements=100)
        T = math.hypot(m * 9.81 * math.cos(slope), m * v * v / t.radius) + ski.mass * 9.81
        area_max = math.sqrt(T * ski.length / snow.k)
        assert t.shear_capacity <= snow.shear_strength * area_max
    T12 = math.hypot(N, L) + 2.5 * 9.81  # a heavy ski's weight added: the bound only grows
    C_max = snow.shear_strength * math.sqrt(T12 * 1.70 / snow.k)
    assert L / C_max > 1.2  # the lateral force exceeds any 1.70 m ski's wall by 20 % or more


def test_design_for_the_issue_example_by_the_shear_criterion(tmp_path, capsys):
    """docs/builders.md's example: a 12 m turn at 10 m/s on hard snow for an 80 kg skier
    whose groove wall holds (the shear criterion), on the yielding law."""
    out = tmp_path / "d.toml"
    rc, text, err = _run(
        capsys, "design", str(out), "--free", "sidecut_radius=12:24", "--free", "EI_max=400:1400",
        "--target", "turn_radius=12@10", "--range", "shear_margin=:1@10", "--skier-mass", "80",
        "--snow", "hard", "--law", "yielding", "--starts", "1", "--json",
    )  # fmt: skip
    assert rc == 0, err
    d = json.loads(text)
    assert d["feasible"]
    ski = sc.load_ski(out)
    t = sc.carved_turn(
        ski, sc.snow_preset("hard", law="yielding"), mass=80, speed=10, slope_deg=20, traverse_deg=90,
        n_elements=100,
    )  # fmt: skip
    assert t.radius == pytest.approx(12.0, rel=1e-3)
    # the groove wall holds (the shear criterion); the snow yields along the loaded edge, as
    # the yielding law computes it, so the pressure criterion's verdict is "skids (pressure)"
    assert t.shear_margin <= 1.0 and t.skid_status == 1


# ------------------------------------------- item 4: what a new ski shares with the skis before
def test_csr_pattern_matches_scipy_coo():
    from scipy.sparse import coo_matrix

    from skicarve.solvers.mesh import CsrPattern

    rng = np.random.default_rng(3)
    rows, cols = rng.integers(0, 40, 500), rng.integers(0, 30, 500)  # with many duplicates
    vals = rng.normal(size=500)
    ours = CsrPattern(rows, cols, (40, 30)).matrix(vals)
    ref = coo_matrix((vals, (rows, cols)), shape=(40, 30)).tocsr()
    np.testing.assert_allclose(ours.toarray(), ref.toarray(), rtol=1e-14, atol=1e-14)
    # each row's columns sorted and unique (duplicates summed), as a canonical CSR's
    ptr = ours.indptr
    assert all(np.all(np.diff(ours.indices[a:b]) > 0) for a, b in zip(ptr[:-1], ptr[1:], strict=True))
    v = rng.normal(size=30)
    np.testing.assert_allclose(ours @ v, ref @ v, rtol=1e-14, atol=1e-14)


def test_shared_mesh_parts_give_the_fresh_result():
    """A ski solved after others of its length (sharing their mesh, grid and patterns) gives
    exactly what it gives with every cache empty."""
    from skicarve.analyses.equilibrium import ski_arrays
    from skicarve.solvers import discretisation, fem

    def caches_cleared():
        for f in (
            discretisation._grid_pattern,
            discretisation.discretise,
            fem._topology,
        ):
            f.cache_clear()
        discretisation._GRIDS.clear()
        ski_arrays.cache_clear()

    snow = sc.LinearSnow(1e7)
    target = sc.Ski.from_catalogue(EI_max=700.0, camber_height=0.005)
    caches_cleared()
    fresh = sc.equilibrium(target, snow, Fz=1200, edging_angle_deg=45)
    caches_cleared()
    for ei in (500.0, 600.0, 650.0):  # the same length: the same mesh
        sc.equilibrium(
            sc.Ski.from_catalogue(EI_max=ei, camber_height=0.005), snow, Fz=1200, edging_angle_deg=45
        )
    shared = sc.equilibrium(target.replace(name="again"), snow, Fz=1200, edging_angle_deg=45)
    for name in ("Mx", "max_pressure", "contact_ratio", "turn_radius"):
        assert getattr(shared, name) == getattr(fresh, name), name
    np.testing.assert_array_equal(shared.pressure, fresh.pressure)
    # what is shared cannot be changed through one ski's discretisation
    disc = discretisation.discretise(ski_arrays(target))
    with pytest.raises(ValueError):
        disc.sections._c["dR_dMx"][0] = 1.0
    with pytest.raises(ValueError):
        disc.x[0] = 1.0


def test_lazy_post_parts_are_the_eager_numbers():
    """What only the post-processing reads is built on first use; sec_x (interpolated on the
    grid x alone) is the first part of sec_all, number for number, and the numpy path's parts
    of the sections (built on first access) are those of the same formulas."""
    from skicarve.analyses.equilibrium import ski_arrays
    from skicarve.solvers import discretisation

    disc = discretisation.discretise(ski_arrays(sc.Ski.from_catalogue(sidecut_radius=15.4321)), 200)
    assert "sec_all" not in disc.__dict__ and "K_csr" not in dict.keys(disc.sections._c)
    n = disc.x.size
    for k, v in disc.sec_x.items():
        np.testing.assert_array_equal(v, disc.sec_all[k][:n])
    c = disc.sections._c
    dense = c["K_csr"].toarray()
    np.testing.assert_allclose(dense, dense.T, rtol=0, atol=1e-13 * abs(dense).max())  # K is symmetric
    m = disc.mesh
    h = np.random.default_rng(0).normal(size=m.n_dofs)
    np.testing.assert_allclose(c["G_h"] @ h, m.evaluate(h, m.xg.ravel(), 0), rtol=1e-12, atol=1e-12)
