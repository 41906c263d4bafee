"""The results as data (issue 13): status codes with message tables, NoCarvedTurnError's
reason, frozen results, short reprs and tables."""

import dataclasses

import pytest

import skicarve as sc
from skicarve._errors import NO_TURN_REASONS
from skicarve.analyses import limits, result, turn


@pytest.fixture(scope="module")
def ski_a():
    return sc.builtin_ski("A")


@pytest.fixture(scope="module")
def turn_a(ski_a):
    return sc.carved_turn(ski_a, mass=80, speed=9, slope_deg=20, traverse_deg=90)


def test_converged_is_status_zero(turn_a):
    assert turn_a.status == 0 and turn_a.converged
    assert turn_a.equilibrium.status == 0 and turn_a.equilibrium.converged
    assert result.EQUILIBRIUM_STATUS[0] == turn.TURN_STATUS[0] == "converged"


def test_results_are_frozen(turn_a):
    with pytest.raises(dataclasses.FrozenInstanceError):
        turn_a.status = 1
    with pytest.raises(dataclasses.FrozenInstanceError):
        turn_a.equilibrium.message = "changed"
    changed = dataclasses.replace(turn_a.equilibrium, status=result.NON_FINITE, message="x")
    assert not changed.converged and turn_a.equilibrium.converged


def test_mx_beyond_the_snow_has_its_status(ski_a):
    limit = (800 + ski_a.mass * 9.81) * float(ski_a.half_width.max())
    eq = sc.equilibrium(ski_a, Fz=800, Mx=1.01 * limit)
    assert eq.status == result.MX_TOO_LARGE and not eq.converged
    assert eq.message.startswith("no equilibrium: |Mx|")
    assert eq.status in result.EQUILIBRIUM_STATUS


def test_outside_the_model_has_its_status():
    # very soft snow and a heavy load: the ski sinks more than MAX_PENETRATION
    ski = sc.builtin_ski("A")
    eq = sc.equilibrium(ski, sc.LinearSnow(k=2e5), Fz=3000, edging_angle_deg=10)
    assert eq.status == result.OUTSIDE_MODEL, eq.message
    assert eq.message.startswith("outside the model")


@pytest.mark.parametrize(
    "speed, traverse, reason",
    [
        (14.0, 90.0, "no-real-root"),  # too fast for the skiing equation
        (1.0, 10.0, "negative-lateral-force"),  # too slow for this traverse angle
    ],
)
def test_no_carved_turn_reason(ski_a, speed, traverse, reason):
    with pytest.raises(sc.NoCarvedTurnError) as exc:
        sc.carved_turn(ski_a, mass=80, speed=speed, slope_deg=20, traverse_deg=traverse)
    assert exc.value.reason == reason and reason in NO_TURN_REASONS
    assert exc.value.from_skiing_equation
    assert limits._is_seq_limit(exc.value)
    assert str(exc.value).startswith(exc.value.message)


def test_no_carved_turn_reason_is_checked():
    with pytest.raises(ValueError, match="reason"):
        sc.NoCarvedTurnError("why", reason="because")
    e = sc.NoCarvedTurnError("no equilibrium turn: ...", reason="no-equilibrium")
    assert not e.from_skiing_equation and not limits._is_seq_limit(e)


def test_carving_limit_status_follows_limited_by():
    assert limits.CARVING_LIMIT_STATUS[0] == limits.LIMITS["yield"]
    assert list(limits.CARVING_LIMIT_STATUS.values()) == list(limits.LIMITS.values())


def test_limits_old_import_paths_after_the_split():
    """limits.py split by topic (issue 13): the result and the search live in
    limits_result and limits_search; every old name is the same object from limits."""
    from skicarve.analyses import limits_result, limits_search

    for name in ("CarvingLimit", "LIMITS", "CARVING_LIMIT_STATUS", "LimitedBy"):
        assert getattr(limits, name) is getattr(limits_result, name)
    for name in ("PRESSURE_RTOL", "_Evaluator", "_scan", "_solve_crossing", "_end_of_carving"):
        assert getattr(limits, name) is getattr(limits_search, name)
    assert sc.CarvingLimit is limits.CarvingLimit and sc.carving_limit is limits.carving_limit
    assert limits.carving_diagram is sc.carving_diagram


def test_short_reprs_and_tables(ski_a, turn_a):
    for obj in (ski_a, turn_a, turn_a.equilibrium):
        text = repr(obj)
        assert len(text) < 250 and "\n" not in text and "array" not in text, text
    assert "r = 9.0" in repr(turn_a) and "converged" in repr(turn_a)
    assert "sidecut" in repr(ski_a)
    for obj in (ski_a, turn_a, turn_a.equilibrium):
        table = obj.table().splitlines()
        assert len(table) == len(obj.summary()) + 1  # a title and one line per entry
        html = obj._repr_html_()
        assert html.startswith("<table>") and html.count("<tr>") == len(obj.summary())


def test_plots_draw_on_the_given_axes():
    import matplotlib

    matplotlib.use("Agg")  # the test chooses the backend; the library never does
    import matplotlib.pyplot as plt
    import numpy as np

    from skicarve import plotting

    speeds, betas = np.array([2.0, 6.0, 10.0]), np.array([30.0, 90.0])
    p = np.array([[np.nan, 150e3, 250e3], [120e3, 180e3, np.nan]])
    status = np.where(np.isnan(p), 1, 0)
    diag = limits.CarvingDiagram(
        speeds,
        betas,
        p,
        status,
        200e3,
        np.array([11.0, 12.0]),
        1.0,
        ski_name="A",
        snow_label="test",
        mass=80.0,
        slope_deg=20.0,
    )
    fig, ax = plt.subplots()
    assert plotting.plot_carving_diagram(diag, ax=ax) is ax
    assert ax.get_xlabel() == "speed v [m/s]" and len(ax.collections) >= 2
    fig2, axes = plt.subplots(3, 1)
    with pytest.raises(ValueError, match="axes"):
        plotting.plot_stiffness(None, axes=axes[:2])
    fig3 = plotting.diagram_figure(diag)
    assert len(fig3.axes) == 2  # the diagram and its colour bar
    plt.close("all")


def test_catalogue_steps_tie_the_ski_to_its_numbers():
    import numpy as np

    from skicarve.model import catalogue

    lay = catalogue.layout(1.70, 0.066, 0.110, 0.100, 15.0)
    D = (0.100 + 0.110 - 2 * 0.066) / 4  # Eq. 1
    assert lay.contact_length == pytest.approx(np.sqrt(8 * D * 15.0))  # Eq. 2
    assert lay.x_tip - lay.x_tail == pytest.approx(1.70)
    x = catalogue.stations(lay, 121)
    w = catalogue.half_width(x, lay, 0.110, 0.066, 0.100)
    assert 2 * np.interp(lay.x_shovel_contact, x, w) == pytest.approx(0.110)
    assert 2 * np.interp(lay.x_tail_contact, x, w) == pytest.approx(0.100)
    assert 2 * np.interp(0.0, x, w) == pytest.approx(0.066)
    c = catalogue.camber(x, lay, 0.004, 0.03, 0.012)
    assert c[0] == pytest.approx(0.012) and c[-1] == pytest.approx(0.03)
    assert np.interp(0.0, x, c) == pytest.approx(0.004)
    EI = catalogue.flexural_stiffness(x, lay, 600.0, 0.06, 0.2, 1.5)
    assert EI.max() == pytest.approx(600.0) and EI[0] == pytest.approx(36.0)
    ski = sc.Ski.from_catalogue()  # the classmethod delegates to catalogue_ski
    assert np.array_equal(ski.x, catalogue.catalogue_ski().x)


def test_to_toml_is_deprecated_for_save_ski(tmp_path, ski_a):
    import numpy as np

    with pytest.warns(DeprecationWarning, match="save_ski"):
        p = ski_a.to_toml(tmp_path / "a.toml")
    back = sc.load_ski(p)
    assert np.array_equal(back.EI, ski_a.EI) and back.name == ski_a.name


def test_sweep_and_diagram_reprs_are_short(ski_a):
    import numpy as np

    sweep = sc.turn_sweep(ski_a, mass=80, speed=9, slope_deg=20, traverse_deg=[60.0, 90.0])
    assert repr(sweep) == "<TurnSweep 2 turns, 60° to 90°>"
    p = np.full((2, 3), 1e5)
    diag = limits.CarvingDiagram(
        np.array([2.0, 6.0, 10.0]),
        np.array([30.0, 90.0]),
        p,
        np.zeros((2, 3), int),
        2e5,
        np.array([11.0, 12.0]),
        1.5,
        ski_name="A",
        mass=80.0,
        slope_deg=20.0,
    )
    assert repr(diag) == (
        "<CarvingDiagram 'A', 80 kg, slope 20°: 2 traverse angles x 3 speeds, 6 carved cells, 1.5 s>"
    )
