"""The dynamic simulation (issue 16): checks against closed forms, the energy balance,
the static carved turn, and bad input."""

import json
import math

import numpy as np
import pytest

import skicarve as sc
from skicarve.analyses.response import make_response
from skicarve.analyses.simulate import COMPLETED, STOPPED, _Sim

G = 9.81


@pytest.fixture(scope="module")
def ski_a():
    return sc.builtin_ski("A")


def _power_integral(run, power):
    """Trapezoid integral of a power array over the run's samples (segment ends are
    sampled twice at the same time, which adds nothing)."""
    return float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(run.t)))


def test_energy_balance_carving_and_skidding(ski_a):
    """Potential energy lost = kinetic energy gained + friction + drag + skidding, to 1e-6
    relative, on a run that carves and skids (a constant lateral capacity of 500 N)."""
    run = sc.simulate(
        ski_a,
        sc.LinearSnow(1.5e8),
        sc.Skier(mass=80, drag_area=0.5, friction=0.06),
        slope_deg=18,
        start_speed=10,
        control=sc.SineEdging(amplitude_deg=45, period_s=4),
        n_turns=3,
        capacity=lambda eq: 500.0,
        rtol=1e-10,
        sample_rate=400,
    )
    assert run.status == COMPLETED, run.message
    assert 0.05 < run.carved_share < 0.95  # both modes are exercised
    d = run.energy_dissipated
    assert d["skid"] > 0.01 * run.potential_energy_lost
    # independent of the ODE's energy states: m g sin α Δy and ½ m Δv² from the track
    pe = 80 * G * math.sin(math.radians(18)) * (run.y[-1] - run.y[0])
    ke = 0.5 * 80 * (run.speed[-1] ** 2 - run.speed[0] ** 2)
    assert abs(pe - ke - sum(d.values())) <= 1e-6 * pe
    # the dissipation states against a quadrature of the reported forces
    cos_d, sin_d = np.cos(np.radians(run.skid_deg)), np.sin(np.radians(run.skid_deg))
    drag = _power_integral(run, run.drag_force * run.speed)
    fric = _power_integral(run, run.friction_force * run.speed * cos_d)
    skid = _power_integral(run, run.lateral_force * run.speed * sin_d)
    assert drag == pytest.approx(d["drag"], rel=1e-4)
    assert fric == pytest.approx(d["friction"], rel=1e-4)
    assert skid == pytest.approx(d["skid"], rel=1e-3)


def test_skid_law(ski_a):
    """Skidding: |L| is the holding force and δ ≠ 0; carving: |L| ≤ L_hold, δ = 0 and the
    path follows the ski's arc."""
    run = sc.simulate(
        ski_a,
        sc.LinearSnow(1.5e8),
        sc.Skier(mass=80),
        slope_deg=18,
        start_speed=10,
        control=sc.SineEdging(amplitude_deg=45, period_s=4),
        n_turns=2,
        capacity=lambda eq: 500.0,
    )
    skid = ~run.carving
    assert skid.any() and run.carving.any()
    assert np.allclose(np.abs(run.lateral_force[skid]), run.hold_force[skid], rtol=1e-9)
    assert np.all(run.hold_force <= 500.0 * (1 + 1e-9))
    assert np.all(np.abs(run.lateral_force[run.carving]) <= run.hold_force[run.carving] * (1 + 1e-6))
    assert np.all(run.skid_deg[run.carving] == 0.0)
    assert np.abs(run.skid_deg[skid]).max() > 1.0
    c = run.carving & np.isfinite(run.carved_radius)
    assert np.allclose(run.path_radius[c], run.carved_radius[c], rtol=1e-9)
    # while skidding with the lateral force limited, the path is wider than the ski's arc
    # wherever the skid angle is small (no large friction component turning the velocity)
    small = skid & (np.abs(run.skid_deg) < 5) & np.isfinite(run.carved_radius)
    assert small.any()
    assert np.all(run.path_radius[small] > run.carved_radius[small])


def test_straight_running_closed_form(ski_a):
    """A flat ski in the fall line: v(t) = v_t tanh(t a/v_t + artanh(v0/v_t)), with
    v_t = sqrt(2 m g (sin α − μ cos α)/(ρ c_d A)) and a = g (sin α − μ cos α)."""
    m, cda, mu, rho, alpha, v0 = 75.0, 0.4, 0.07, 1.2, math.radians(22), 5.0
    run = sc.simulate(
        ski_a,
        sc.LinearSnow(),
        sc.Skier(mass=m, drag_area=cda, friction=mu, air_density=rho),
        slope_deg=22,
        start_speed=v0,
        start_heading_deg=90,
        control=sc.SineEdging(amplitude_deg=0.0),
        duration=12.0,
        rtol=1e-11,
    )
    assert run.status == COMPLETED
    a = G * (math.sin(alpha) - mu * math.cos(alpha))
    vt = math.sqrt(2 * m * a / (rho * cda))
    expected = vt * np.tanh(run.t * a / vt + math.atanh(v0 / vt))
    assert np.max(np.abs(run.speed - expected) / expected) < 1e-8
    assert np.max(np.abs(run.x)) < 1e-9  # straight down the fall line
    assert sc.model.skier.fall_line_terminal_speed(run.inputs["skier"], alpha) == pytest.approx(vt, rel=1e-12)


@pytest.mark.parametrize("traverse", [45.0, 90.0, 135.0])
def test_balance_reproduces_carved_turn(ski_a, traverse):
    """The balance control's carve at (v, β) is carved_turn's equilibrium turn: the same
    radius and edging, to the solver tolerances (direct equilibria) and to the table's
    interpolation error (table)."""
    snow = sc.LinearSnow(1.2e7)
    turn = sc.carved_turn(ski_a, snow, mass=80, speed=9, slope_deg=20, traverse_deg=traverse)
    skier = sc.Skier(mass=80)
    alpha = math.radians(20)
    N = 80 * G * math.cos(alpha)
    for kind, tol in (("direct", 2e-5), ("table", 1e-3)):
        sim = _Sim(make_response(kind, ski_a, snow, N, None, 200, "auto"), skier, alpha, sc.BalanceEdging())
        phi, L, T, kappa, balanced = sim._balance_carve(9.0, math.cos(math.radians(traverse)))
        assert balanced
        assert 1 / kappa == pytest.approx(turn.radius, rel=tol), kind
        assert math.degrees(phi) == pytest.approx(turn.edging_angle_deg, rel=tol), kind
        assert L == pytest.approx(turn.lateral_force, rel=5 * tol), kind


def test_steady_circle_on_flat_snow(ski_a):
    """No slope, friction or drag: the speed stays, and the balanced skier carves a circle
    of carved_turn's radius."""
    snow = sc.LinearSnow(1.2e7)
    turn = sc.carved_turn(ski_a, snow, mass=80, speed=8, slope_deg=0, traverse_deg=90)
    run = sc.simulate(
        ski_a,
        snow,
        sc.Skier(mass=80, drag_area=0.0, friction=0.0),
        slope_deg=0,
        start_speed=8,
        control=sc.BalanceEdging(switch_traverse_deg=179),
        duration=1.5,
        rtol=1e-10,
    )
    assert run.status == COMPLETED
    assert np.allclose(run.speed, 8.0, rtol=1e-9)
    assert np.allclose(run.path_radius, turn.radius, rtol=1e-3)  # the table's error
    assert np.allclose(np.abs(run.edging_deg), turn.edging_angle_deg, rtol=1e-3)
    # the track is that circle: its points are at one distance from the centre
    chi0 = math.radians(30.0)
    cx, cy = -turn.radius * math.sin(chi0), turn.radius * math.cos(chi0)
    assert np.allclose(np.hypot(run.x - cx, run.y - cy), turn.radius, rtol=2e-3)


def test_table_error_is_measured(ski_a):
    run = sc.simulate(
        ski_a,
        sc.LinearSnow(1.5e8),
        slope_deg=15,
        start_speed=10,
        control=sc.SineEdging(amplitude_deg=40, period_s=4),
        n_turns=1,
    )
    err = run.table_error
    assert err["instants"] >= 3
    assert err["curvature"] < 1e-3 and err["pressure"] < 1e-2


def test_consecutive_turns_alternate(ski_a):
    run = sc.simulate(
        ski_a,
        sc.LinearSnow(1.2e7),
        slope_deg=15,
        start_speed=9,
        control=sc.BalanceEdging(switch_traverse_deg=150),
        n_turns=3,
    )
    assert run.status == COMPLETED, run.message
    assert [t.index for t in run.turns] == [1, 2, 3]
    signs = [np.sign(run.edging_deg[run.turn == k]).mean() for k in range(3)]
    assert signs[0] > 0.9 and signs[1] < -0.9 and signs[2] > 0.9
    # every turn after the first starts at β = 30° and ends at β = 150°
    for t in run.turns[1:]:
        sel = (run.t >= t.t_start) & (run.t <= t.t_end)
        h = run.heading_deg[sel]
        assert {round(min(h), 6), round(max(h), 6)} == {30.0, 150.0}


def test_stops_on_flat_snow(ski_a):
    run = sc.simulate(
        ski_a,
        slope_deg=0,
        start_speed=2,
        start_heading_deg=0,
        control=sc.SineEdging(amplitude_deg=0.0),
        duration=60,
    )
    assert run.status == STOPPED
    assert run.message.startswith("the skier stops after ")
    # μ g t = v0 for friction alone (drag shortens it a little)
    t_stop = 2.0 / (0.05 * G)
    assert 0.9 * t_stop < run.t[-1] <= t_stop
    assert np.all(np.isfinite(run.speed)) and np.all(np.isfinite(run.x))


@pytest.mark.parametrize(
    "kw, field",
    [
        ({"skier": "bad"}, "skier"),
        ({"slope_deg": 90}, "slope_deg"),
        ({"start_speed": 0.0}, "start_speed"),
        ({"control": sc.SineEdging(amplitude_deg=0.0)}, "n_turns"),
        ({"n_turns": None}, "n_turns"),
        ({"capacity": 3.0}, "capacity"),
        ({"response": "fast"}, "response"),
    ],
)
def test_bad_input(ski_a, kw, field):
    args = {"slope_deg": 20, "start_speed": 10, "n_turns": 2, **kw}
    with pytest.raises(sc.InputError) as exc:
        sc.simulate(ski_a, **args)
    assert exc.value.field == field


@pytest.mark.parametrize(
    "kw, field",
    [
        ({"drag_area": -0.1}, "drag_area"),
        ({"mass": 0}, "mass"),
        ({"friction": float("nan")}, "friction"),
    ],
)
def test_bad_skier(kw, field):
    with pytest.raises(sc.InputError) as exc:
        sc.Skier(**kw)
    assert exc.value.field == field


def test_bad_controls():
    with pytest.raises(sc.InputError):
        sc.SineEdging(amplitude_deg=-5)
    with pytest.raises(sc.InputError):
        sc.SineEdging(period_s=0)
    with pytest.raises(sc.InputError):
        sc.BalanceEdging(switch_traverse_deg=180)
    with pytest.raises(sc.InputError):
        sc.BalanceEdging(switch_traverse_deg=80)
    with pytest.raises(sc.InputError, match="max_edging_deg"):
        sc.BalanceEdging(max_edging_deg=90)
    with pytest.raises(sc.InputError, match="max_edging_deg.*angulation"):
        sc.BalanceEdging(angulation_deg=30, max_edging_deg=20)


def test_never_switching_control(ski_a):
    """A balance control whose switch angle the skier never reaches ends the run with a
    status and a message, not a hang."""
    run = sc.simulate(
        ski_a,
        sc.LinearSnow(1.2e7),
        sc.Skier(mass=80, drag_area=0.0, friction=0.0),
        slope_deg=0,
        start_speed=8,
        start_heading_deg=0,
        control=sc.BalanceEdging(switch_traverse_deg=179.0),
        n_turns=2,
        max_turn_duration=1.0,
    )
    # on flat snow the direction of "β" is arbitrary; the skier circles for 1 s
    assert run.status in (0, 4)
    assert run.status == 4 or len(run.turns) == 2
    if run.status == 4:
        assert "never changes edges" in run.message


def test_outputs(ski_a, tmp_path):
    run = sc.simulate(
        ski_a, sc.LinearSnow(1.5e8), slope_deg=15, start_speed=10,
        control=sc.SineEdging(amplitude_deg=40, period_s=4), n_turns=1,
    )  # fmt: skip
    s = run.summary()
    json.dumps(s)
    assert s["n_turns"] == 1 and s["turns"][0]["turn"] == 1
    text = run.to_csv()
    assert text.splitlines()[0].startswith("t_s,x_m,y_m,speed_m/s")
    assert len(text.splitlines()) == len(run.t) + 1
    eq = run.equilibrium_at(0.9)
    assert eq.converged and eq.max_pressure > 0
    assert "turns" in repr(run)
    pd = pytest.importorskip("pandas")
    df = run.to_dataframe()
    assert isinstance(df, pd.DataFrame) and len(df) == len(run.t)


# ---------------------------------------------------------------------------- CLI
def _cli(argv, capsys):
    from skicarve.cli import main

    rc = main(argv)
    out, err = capsys.readouterr()
    return rc, out, err


def test_cli_simulate(tmp_path, capsys):
    csv_path = tmp_path / "run.csv"
    out = tmp_path / "figs"
    rc, stdout, err = _cli(
        ["simulate", "A", "--k", "1.5e8", "--slope", "15", "--speed", "10", "--turns", "2", "--json",
         "--csv", str(csv_path), "--out", str(out), "--edging", "40"],
        capsys,
    )  # fmt: skip
    assert rc == 0, err
    s = json.loads(stdout)
    assert s["status"] == 0 and s["n_turns"] == 2 and len(s["turns"]) == 2
    lines = csv_path.read_text().splitlines()
    assert lines[0].split(",")[:4] == ["t_s", "x_m", "y_m", "speed_m/s"]
    assert sorted(p.name for p in out.iterdir()) == [
        "pressure.png",
        "report.html",
        "timeseries.png",
        "track.png",
    ]
    assert "<table>" in (out / "report.html").read_text()


def test_cli_simulate_text_and_stop(capsys):
    rc, stdout, err = _cli(
        [
            "simulate",
            "A",
            "--slope",
            "0",
            "--speed",
            "1",
            "--heading",
            "0",
            "--edging",
            "0",
            "--duration",
            "30",
        ],
        capsys,
    )
    assert rc == 0
    assert "the skier stops after" in err and "the skier stops after" in stdout


@pytest.mark.parametrize(
    "extra, flag",
    [
        (["--drag-area", "-0.2"], "--drag-area"),
        (["--slope", "90"], "--slope"),
        (["--speed", "0"], "--speed"),
        (["--turns", "0"], "--turns"),
        (["--edging", "0"], "--turns"),
        (["--friction", "2"], "--friction"),
    ],
)
def test_cli_simulate_bad_input(extra, flag, capsys):
    argv = ["simulate", "A", "--slope", "20", "--speed", "10", "--turns", "2", *extra]
    rc, stdout, err = _cli(argv, capsys)
    assert rc == 2
    assert err.count("\n") == 1 and err.startswith(f"skicarve: error: {flag}:"), err


@pytest.mark.parametrize(
    "extra, flag, control",
    [
        (["--control", "balance", "--edging", "30"], "--edging", "sine"),
        (["--control", "balance", "--period", "3"], "--period", "sine"),
        (["--angulation", "10"], "--angulation", "balance"),  # sine is the default control
        (["--control", "sine", "--max-edging", "60"], "--max-edging", "balance"),
        (["--switch", "120"], "--switch", "balance"),
        (["--max-turn-duration", "10"], "--max-turn-duration", "balance"),
    ],
)
def test_cli_simulate_flag_of_the_other_control(extra, flag, control, capsys):
    """A flag of the other control was silently ignored (user trial): now a one-line
    error naming it and the control it belongs to, exit 2, before any computation."""
    argv = ["simulate", "A", "--slope", "20", "--speed", "10", "--turns", "2", *extra]
    rc, stdout, err = _cli(argv, capsys)
    assert rc == 2 and stdout == ""
    assert err.count("\n") == 1 and err.startswith(
        f"skicarve: error: {flag}: applies to --control {control} only"
    )


def test_cli_simulate_control_defaults_and_given_values():
    """The control's flags still default to the documented values and pass given ones on."""
    from skicarve.cli import build_parser
    from skicarve.cli._simulate import _control

    def control(*extra):
        args = build_parser("simulate").parse_args(
            ["simulate", "A", "--slope", "20", "--speed", "10", "--turns", "2", *extra]
        )
        return _control(args)

    assert control() == sc.SineEdging(amplitude_deg=45.0, period_s=4.0)
    assert control("--edging", "30", "--period", "3") == sc.SineEdging(amplitude_deg=30.0, period_s=3.0)
    assert control("--control", "balance") == sc.BalanceEdging(
        angulation_deg=0.0, switch_traverse_deg=150.0, max_edging_deg=75.0
    )
    assert control("--control", "balance", "--angulation", "5", "--switch", "120") == sc.BalanceEdging(
        angulation_deg=5.0, switch_traverse_deg=120.0, max_edging_deg=75.0
    )


def test_innsbruck_scenario_qualitatively(ski_a):
    """Consecutive balanced turns on a steep slope from a low speed, with a snow that
    holds 1800 N laterally: the speed grows, the first turn is mostly carved, and every
    later turn skids more (the Innsbruck group's simulation: the first turn rather carved,
    strong skidding later as the speed grew)."""
    run = sc.simulate(
        ski_a,
        sc.LinearSnow(1.5e8),
        sc.Skier(mass=80),
        slope_deg=25,
        start_speed=6.0,
        control=sc.BalanceEdging(switch_traverse_deg=150),
        n_turns=5,
        capacity=lambda eq: 1800.0,
        yield_check=False,
    )
    assert run.status == COMPLETED, run.message
    first, later = run.turns[0], run.turns[1:]
    assert later[-1].speed_out > 1.5 * first.speed_in
    assert first.carved_share > 0.7
    assert all(t.carved_share < first.carved_share - 0.2 for t in later)
    assert all(t.energy_skid > 3 * first.energy_skid for t in later)
    assert abs(run.energy_residual) < 1e-5 * run.potential_energy_lost


def test_to_xarray(ski_a):
    xr = pytest.importorskip("xarray")
    run = sc.simulate(
        ski_a, sc.LinearSnow(1.5e8), slope_deg=15, start_speed=10,
        control=sc.SineEdging(amplitude_deg=40, period_s=4), n_turns=1,
    )  # fmt: skip
    ds = run.to_xarray()
    assert isinstance(ds, xr.Dataset)
    assert ds.sizes["t"] == len(run.t)
    assert ds["speed"].attrs["units"] == "m/s"
    assert np.array_equal(ds["speed"].values, run.speed)


def test_animation(ski_a, tmp_path):
    from skicarve.plotting import animate_run

    run = sc.simulate(
        ski_a, sc.LinearSnow(1.5e8), slope_deg=15, start_speed=10,
        control=sc.SineEdging(amplitude_deg=40, period_s=2), n_turns=1,
    )  # fmt: skip
    path = tmp_path / "run.gif"
    animate_run(run, path, fps=4, speedup=1.0)
    assert path.read_bytes()[:6] in (b"GIF89a", b"GIF87a")
    with pytest.raises(ValueError):
        animate_run(run, tmp_path / "run.png")


def test_cli_animate_needs_out(capsys):
    rc, _, err = _cli(
        ["simulate", "A", "--slope", "15", "--speed", "10", "--turns", "1", "--animate"], capsys
    )
    assert rc == 2 and err.startswith("skicarve: error: --animate:")


@pytest.fixture(scope="module")
def hard_balance_run(ski_a):
    """Four balanced turns on the hard preset (yielding law, its shear capacity) on 20°
    from 8 m/s: the run the issue's defect report was about (it never carved)."""
    return sc.simulate(
        ski_a,
        sc.snow_preset("hard", law="yielding"),
        sc.Skier(mass=80),
        slope_deg=20,
        start_speed=8.0,
        control=sc.BalanceEdging(),
        n_turns=4,
    )


def test_preset_run_carves_then_skids(hard_balance_run):
    """On a preset the skier carves: the first turn mostly, the later, faster ones partly
    (the Innsbruck group's pattern), with the energy balance closed. Before the fix the
    pressure criterion held no lateral force at all on any preset (0 % carved)."""
    run = hard_balance_run
    assert run.status == COMPLETED, run.message
    shares = [t.carved_share for t in run.turns]
    assert shares[0] > 0.85
    assert all(0.1 < s < shares[0] - 0.3 for s in shares[1:]), shares
    assert max(t.speed_out for t in run.turns) > 1.25 * run.turns[0].speed_in
    assert abs(run.energy_residual) < 1e-6 * run.potential_energy_lost


def test_preset_run_holds_within_shear_capacity(ski_a, hard_balance_run):
    """Carving, |L| stays within the holding force; skidding, |L| is the holding force; and
    the holding force is the edge's shear capacity of an exact equilibrium at that load
    and edging (the table's interpolation error, ~1e-3, aside)."""
    run = hard_balance_run
    L, H = np.abs(run.lateral_force), run.hold_force
    assert np.all(L[run.carving] <= H[run.carving] * (1 + 1e-9) + 1e-6)
    skid = ~run.carving
    assert skid.any()
    np.testing.assert_allclose(L[skid], H[skid], rtol=1e-12)
    snow = sc.snow_preset("hard", law="yielding")
    i = int(np.flatnonzero(skid & (np.abs(run.edging_deg) > 20))[0])
    eq = sc.equilibrium(
        ski_a, snow, Fz=float(run.total_force[i]), edging_angle_deg=abs(float(run.edging_deg[i]))
    )
    assert eq.shear_capacity == pytest.approx(float(H[i]), rel=5e-3)


def test_balance_past_the_fold_holds_its_edging(hard_balance_run):
    """Where the balanced carve ceases to exist (the carved arc tightens faster with the
    load than the lean can follow: a fold), the balance control holds the edging it
    reached until the edge change, instead of ending the run."""
    run = hard_balance_run
    folds = 0
    for k in np.unique(run.turn):
        turn = run.turn == k
        held = turn & ~run.balanced & (np.abs(run.edging_deg) > 5)
        if not held.any():
            continue
        folds += 1
        phi = np.abs(run.edging_deg[held])
        assert np.ptp(phi) < 1e-9
        before = turn & run.balanced & (run.t < run.t[held][0])
        assert phi[0] >= np.max(np.abs(run.edging_deg[before])) - 1e-9  # φ rises fast near a fold
    assert folds >= 2


def test_yield_check_auto(ski_a):
    """yield_check='auto': the pressure criterion only where there is no lateral capacity
    (identical runs to False with a shear strength, to True without one)."""
    kw = dict(slope_deg=15, start_speed=9.0, control=sc.SineEdging(amplitude_deg=35, period_s=4), n_turns=1)
    with_tau = sc.snow_preset("hard", law="yielding")
    a = sc.simulate(ski_a, with_tau, **kw)
    b = sc.simulate(ski_a, with_tau, yield_check=False, **kw)
    np.testing.assert_array_equal(a.speed, b.speed)
    no_tau = sc.LinearSnow(1.5e8, yield_pressure=400e3)
    c = sc.simulate(ski_a, no_tau, **kw)
    d = sc.simulate(ski_a, no_tau, yield_check=True, **kw)
    np.testing.assert_array_equal(c.speed, d.speed)
    with pytest.raises(sc.InputError, match="yield_check"):
        sc.simulate(ski_a, with_tau, yield_check="yes", **kw)


def test_pressure_criterion_forbids_carving_on_presets(ski_a):
    """Why the pressure criterion is not the default: with the linear law on a preset the
    elastic peak pressure passes the yield pressure under the weight alone at 10° of
    edging (checked on an equilibrium), so that criterion holds no lateral force and the
    skier (almost) never carves."""
    snow = sc.snow_preset("hard")
    N = 80 * G * math.cos(math.radians(20))
    assert sc.equilibrium(ski_a, snow, Fz=N, edging_angle_deg=10).elastic_max_pressure > snow.yield_pressure
    run = sc.simulate(
        ski_a, snow, slope_deg=20, start_speed=8.0, control=sc.SineEdging(amplitude_deg=45, period_s=4),
        n_turns=2, yield_check=True,
    )  # fmt: skip
    assert run.carved_share < 0.05


def test_cli_simulate_defaults_to_the_yielding_law(capsys):
    rc, stdout, err = _cli(
        ["simulate", "A", "--snow", "hard", "--slope", "15", "--speed", "9", "--turns", "1"], capsys
    )
    assert rc == 0, err
    assert "YieldingSnow" in stdout.splitlines()[0]
    rc, stdout, err = _cli(["simulate", "A", "--slope", "15", "--speed", "9", "--turns", "1"], capsys)
    assert rc == 0, err
    assert "YieldingSnow" not in stdout.splitlines()[0]
    rc, _, err = _cli(
        [
            "simulate",
            "A",
            "--slope",
            "15",
            "--speed",
            "9",
            "--turns",
            "1",
            "--yield-check",
            "--no-yield-check",
        ],
        capsys,
    )
    assert rc == 2 and err.startswith("skicarve: error: --yield-check:"), err


def test_a_skid_ends_when_the_ski_turns_sideways(ski_a):
    """With the linear law on a preset the balanced skier's skid angle grows without
    bound; past 90° the ski would slide backwards and L v sin δ would feed energy back
    (a user trial saw the skid energy fall to −10 kJ). The run ends there with status 7,
    every skid power ≥ 0 up to then (a quadrature of the reported forces, independent of
    the ODE's own energy states)."""
    from skicarve.analyses.simulate import SIDEWAYS

    run = sc.simulate(
        ski_a, sc.snow_preset("hard"), sc.Skier(mass=80), slope_deg=20, start_speed=8.0,
        control=sc.BalanceEdging(), n_turns=4,
    )  # fmt: skip
    assert run.status == SIDEWAYS, run.message
    assert np.max(np.abs(run.skid_deg)) <= 90.0 + 1e-6
    p_skid = run.lateral_force * run.speed * np.sin(np.radians(run.skid_deg))
    assert np.all(p_skid >= -1e-6 * np.max(np.abs(p_skid)))
    assert np.all(np.diff(run.energy_skid) >= -1e-9)
    assert abs(run.energy_residual) < 1e-6 * run.potential_energy_lost
