"""The named steps of ``load_study`` (issue 13: the long function split into steps that
can be tested on their own), each checked against values written out by hand."""

from pathlib import Path

import pytest

from skicarve._errors import InputError
from skicarve.builtin import builtin_ski
from skicarve.studies._axes import Axis, parse_axis
from skicarve.studies._file import (
    auto_lines,
    axes_table,
    catalogue_table,
    check_compute,
    inner_axis,
    load_study,
    read_document,
    study_options,
)


def test_read_document_takes_the_file_folder_as_base(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('[axes]\nski = "A"\n')
    doc, base = read_document(f, None)
    assert doc == {"axes": {"ski": "A"}}
    assert base == tmp_path
    # an explicit base wins over the file's folder; a dict has none unless given
    assert read_document(f, "/elsewhere")[1] == Path("/elsewhere")
    assert read_document({"axes": {}}, None) == ({"axes": {}}, None)
    with pytest.raises(InputError, match="expected a TOML file or a dict, got int") as exc:
        read_document(3, None)
    assert exc.value.field == "study"


def test_check_compute():
    assert check_compute("limit") == "limit"
    with pytest.raises(InputError) as exc:
        check_compute("turns")
    assert exc.value.field == "compute"
    assert "'turn', 'equilibrium', 'limit'" in exc.value.detail


def test_axes_table_unfolds_dotted_ski_keys_and_checks_names():
    # TOML `ski.EI_max = [...]` (unquoted) arrives as {"ski": {"EI_max": [...]}}
    doc = {"ski": {"EI_max": [400, 600]}, "snow": "hard", "mass": 80, "slope_deg": 20, "speed": 9}
    table, cat = axes_table({**doc, "traverse_deg": 45}, "turn")
    assert cat == ["ski.EI_max"]
    assert "ski" not in table and table["ski.EI_max"] == [400, 600]
    # a snow table with a preset is not unfolded into ski.* axes
    table, cat = axes_table(
        {"ski": {"preset": "A"}, "snow": "hard", "Fz": 1, "edging_angle_deg": 5}, "equilibrium"
    )
    assert cat == [] and table["ski"] == {"preset": "A"}
    with pytest.raises(InputError) as exc:  # an axis of another computation
        axes_table({"ski": "A", "snow": "hard", "Fz": 1000, "edging_angle_deg": 5, "mass": 80}, "equilibrium")
    assert exc.value.field == "axes.mass" and "is not an axis of compute = 'equilibrium'" in exc.value.detail
    with pytest.raises(InputError) as exc:  # names and catalogue parameters together
        axes_table(
            {"ski": "A", "ski.EI_max": [1], "snow": "hard", "Fz": 1, "edging_angle_deg": 5}, "equilibrium"
        )
    assert exc.value.field == 'axes."ski.EI_max"'
    with pytest.raises(InputError) as exc:  # My has a default, edging_angle_deg has none
        axes_table({"ski": "A", "snow": "hard", "Fz": 1000}, "equilibrium")
    assert exc.value.field == "axes.edging_angle_deg" and "is required" in exc.value.detail
    with pytest.raises(InputError) as exc:
        axes_table([1, 2], "turn")
    assert exc.value.field == "axes"


def test_catalogue_table_and_options():
    assert catalogue_table({"EI_max": 500}) == {"EI_max": 500}
    with pytest.raises(InputError) as exc:
        catalogue_table({"EI_max": "stiff"})
    assert exc.value.field == "catalogue.EI_max"
    assert study_options({}) == (200, "auto", "auto")
    assert study_options({"n_elements": 10, "backend": "numpy", "lines_per_task": 3}) == (10, "numpy", 3)
    for bad, field in [
        ({"n_elements": 9}, "options.n_elements"),
        ({"n_elements": True}, "options.n_elements"),
        ({"backend": "cuda"}, "options.backend"),
        ({"lines_per_task": 0}, "options.lines_per_task"),
        ({"lines_per_task": 2.0}, "options.lines_per_task"),
    ]:
        with pytest.raises(InputError) as exc:
            study_options(bad)
        assert exc.value.field == field


def test_parse_axis_builds_axes_skis_and_snows():
    axis, skis, snows = parse_axis("speed", {"start": 6, "stop": 8, "num": 3}, None)
    assert axis == Axis("speed", (6.0, 7.0, 8.0), False, "m s-1", "speed")
    assert skis == [] and snows == []
    axis, skis, snows = parse_axis("ski", ["A", "B"], None)
    assert (
        axis.values == ("A", "B")
        and not axis.scalar
        and [s.name for s in skis] == [builtin_ski("A").name, builtin_ski("B").name]
    )
    axis, skis, snows = parse_axis("snow", {"k": 2e7}, None)
    assert axis.scalar and axis.values == ("k=2e+07",) and snows[0].k == 2e7
    with pytest.raises(InputError) as exc:
        parse_axis("mass", [60, 0], None)  # mass is in (0, 300] kg
    assert exc.value.field == "axes.mass[1]"
    with pytest.raises(InputError, match="has a value twice"):
        parse_axis("mass", [60, 60], None)
    with pytest.raises(InputError, match="has the same snow twice"):
        parse_axis("snow", ["hard", "hard"], None)


def test_inner_axis_and_auto_lines():
    mass = Axis("mass", (60.0, 80.0), False)
    speed = Axis("speed", tuple(float(v) for v in range(37)), False)
    trav = Axis("traverse_deg", (45.0,), True)
    # traverse_deg is preferred, but it is a scalar here: the next dimension is speed
    assert inner_axis("turn", [mass, speed, trav]) == "speed"
    assert inner_axis("turn", [trav]) is None
    # 2 lines of 37 cells: ceil(100 / 37) = 3 lines wanted, but at least 16 tasks is
    # impossible with 2 lines, so 1 line per task
    assert auto_lines([mass, speed, trav], "speed") == 1
    # 400 lines of 2 cells: 50 wanted, 400 // 16 = 25 keeps 16 tasks
    masses = Axis("mass", tuple(float(v) for v in range(1, 401)), False)
    two = Axis("speed", (6.0, 9.0), False)
    assert auto_lines([masses, two], "speed") == 25


def test_load_study_of_the_steps_keeps_its_text_and_options():
    s = load_study(
        {
            "compute": "equilibrium",
            "title": "t",
            "axes": {"ski": "A", "snow": "hard", "Fz": [1000, 1200], "edging_angle_deg": 30},
            "options": {"n_elements": 50, "lines_per_task": 2},
        }
    )
    assert (s.compute, s.title, s.n_elements, s.backend, s.lines_per_task) == (
        "equilibrium",
        "t",
        50,
        "auto",
        2,
    )
    assert s.dims == ("Fz",) and s.inner == "Fz"
    # the canonical text: floats as repr strings, keys sorted
    assert '"options": {"backend": "auto", "lines_per_task": 2, "n_elements": 50}' in s.text
    assert '["Fz", ["1000.0", "1200.0"], false]' in s.text
