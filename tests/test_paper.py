"""The paper's study end to end, its qualitative claims, and pinned regression values.

Updating the pinned values: when a model or reconstruction choice changes on
purpose, run ``skicarve paper --out /tmp/p``, check the targets table against the
paper, and copy the new values of ``compute_study(...).metrics()`` (printed by
``python -c "from tests.test_paper import show; show()"`` or the calibration
script) into ``PINNED`` below, with the reason in the commit message.
"""

import base64
import io
import os
import re
import shutil
import subprocess
from html import unescape
from pathlib import Path

import numpy as np
import pytest
from helpers import CHROMIUM_ARGS

import skicarve as sc
from skicarve.cli import main
from skicarve.paper import MASS, SLOPE_DEG, SPEEDS, TARGETS, TRAVERSES, run_study, summary

#: Regression values of the reconstruction (calibrated k = 1.2e7 N/m³, camber 7 mm, plate 0.15 m),
#: recorded from a run on 2026-12-13 (not computed by the test).
PINNED = {
    "schuss_contact": 0.68015,
    "turn_contact": 0.13202,
    "pmax_9": 246.88,
    "pmax_10": 387.74,
    "r45_over_r135": 2.1448,
}


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    return run_study([sc.builtin_ski("A"), sc.builtin_ski("B")], out), out


def test_outputs_exist_and_figures_are_not_blank(study):
    from matplotlib.image import imread

    st, out = study
    for name in ("tab1_ski_properties", "tab2_turns", "tab3_radii", "tab4_contact", "tab5_yield", "targets"):
        assert (out / f"{name}.csv").stat().st_size > 50
        assert (out / f"{name}.md").read_text().count("|") > 10
    pngs = sorted(out.glob("fig*.png"))
    assert [p.stem[:5] for p in pngs] == [f"fig{i:02d}" for i in range(6, 15)]
    for p in pngs:
        img = imread(p)
        assert img.shape[0] > 200 and np.std(img[..., :3]) > 0.05
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64") == 9 and "Reconstruction choices" in html


def test_the_soft_snow_does_not_hold_the_carve(study):
    """The paper's conclusion: with its 320 kPa against soft snow's 40 kPa, "the ski would
    not carve purely"; and the yielding law caps and spreads the pressure (Fig. 14)."""
    st, _ = study
    assert st.snow.yield_pressure == 40e3
    for t in st.turns.values():
        assert t.equilibrium.yield_exceeded and t.verdict().startswith("skids")
    from skicarve.paper import YIELD_CASE, YIELD_LAW_PRESSURE

    for ski, t in st.yielding.items():
        assert t is not None and t.converged
        lin = st.turns[(ski, *YIELD_CASE)].equilibrium
        assert t.equilibrium.max_pressure <= YIELD_LAW_PRESSURE * (1 + 1e-12) < lin.max_pressure
        assert t.equilibrium.contact_area > lin.contact_area


def test_qualitative_claims(study):
    st, _ = study
    assert st.all_converged
    for s in st.schuss.values():
        assert 0.5 <= s.contact_ratio <= 0.75
    for t in st.turns.values():
        assert 0.08 <= t.contact_ratio <= 0.25
        assert abs(t.equilibrium.max_pressure_x) <= 0.15
        assert t.radius < t.r_seq
    for ski in st.skis:
        for v in (9.0, 10.0):
            ratio = st.turns[(ski, v, 45.0)].radius / st.turns[(ski, v, 135.0)].radius
            assert 1.6 <= ratio <= 2.6
        for b in TRAVERSES:
            assert st.turns[(ski, 10.0, b)].max_pressure > st.turns[(ski, 9.0, b)].max_pressure


def test_pinned_regression_values(study):
    m = study[0].metrics()
    for k, v in PINNED.items():
        assert m[k] == pytest.approx(v, rel=2e-3), k


def test_cli_paper(tmp_path, capsys):
    assert main(["paper", "--out", str(tmp_path / "p"), "--ski", "B"]) == 0
    assert (Path(tmp_path) / "p" / "report.html").exists()
    assert "Tab. 3" in capsys.readouterr().out


def _html_images(html):
    """(alt, PNG bytes) of every <img> of the report; fails on an image that is not embedded."""
    out = []
    for alt, src in re.findall(r"<img alt='([^']*)' src='([^']*)'>", html):
        assert src.startswith("data:image/png;base64,"), f"{alt} is not embedded"
        out.append((alt, base64.b64decode(src.split(",", 1)[1])))
    return out


def test_every_figure_of_the_report_is_embedded_and_not_blank(study):
    from matplotlib.image import imread

    st, out = study
    html = (out / "report.html").read_text()
    assert html.count("<img") == len(_html_images(html)) == 9
    captions = re.findall(r"<figcaption><b>(Fig\. \d+)\.</b>", html)
    alts = [alt for alt, _ in _html_images(html)]
    assert captions == alts == [f"Fig. {i}" for i in range(6, 15)]  # the paper's order
    for alt, data in _html_images(html):
        assert data[:8] == b"\x89PNG\r\n\x1a\n", alt
        img = imread(io.BytesIO(data))
        assert img.shape[0] > 200 and np.std(img[..., :3]) > 0.05, alt
    referenced = set(re.findall(r"\bFig\. (\d+)\b", html))  # every figure the text mentions
    assert referenced <= {a.split()[1] for a in alts}


def _decimals(s):
    return len(s.split(".")[1]) if "." in s else 0


def test_tables_keep_one_format_per_column_and_units_in_headers(study):
    from skicarve.paper import tables

    num = re.compile(r"^[-+]?\d+(\.\d+)?$")
    for name, (hdr, rows) in tables(study[0]).items():
        if name in ("tab1_ski_properties", "targets"):  # one quantity per row
            for r in rows:
                assert "[" in r[0], (name, r[0])
                cells = [c for c in r[1:] if num.match(c)]
                assert len({_decimals(c) for c in cells[:-1] if name != "targets"} or {0}) == 1, r
                if name == "targets":  # skicarve and difference columns: one format
                    assert _decimals(r[2]) == _decimals(r[3]), r
            continue
        for j, h in enumerate(hdr):
            cells = [r[j] for r in rows if num.match(r[j])]
            if cells and j > 0:
                assert len({_decimals(c) for c in cells}) == 1, (name, h, cells)
                assert "[" in h, (name, h)


def _close_to_one_of(x, decimals, values):
    return any(np.isfinite(v) and round(v, decimals) == pytest.approx(x, abs=1e-9) for v in values)


def test_every_number_in_the_summary_comes_from_the_study(study):
    """Each number of the summary paragraph is an input of the study, a paper figure, or a
    value the test computes here from the study's turns (rounded as printed); each headline
    value the test computes appears in it."""
    st, out = study
    py = st.snow.yield_pressure
    turns = list(st.turns.values())
    pmax = {
        v: max(t.max_pressure for (s, vv, b), t in st.turns.items() if vv == v and b == 135.0) / 1e3
        for v in SPEEDS
    }
    paper = {k: v for k, (_, v, _) in TARGETS.items()}
    ratios = [st.turns[(s, v, 45.0)].radius / st.turns[(s, v, 135.0)].radius for s in st.skis for v in SPEEDS]
    margins = [t.equilibrium.elastic_max_pressure / py for t in turns]
    shares = [100 * t.equilibrium.elastic_max_pressure / py for t in st.schuss.values()]
    computed = [
        100 * np.mean([t.contact_ratio for t in st.schuss.values()]),
        100 * np.mean([t.contact_ratio for t in turns]),
        100 * min(t.contact_ratio for t in turns),
        100 * max(t.contact_ratio for t in turns),
        *pmax.values(),
        *[100 * (pmax[v] - paper[f"pmax_{v:g}"]) / paper[f"pmax_{v:g}"] for v in SPEEDS],
        float(np.mean(ratios)),
        min(margins),
        max(margins),
        min(shares),
        max(shares),
    ]
    inputs = [
        MASS,
        SLOPE_DEG,
        *SPEEDS,
        *TRAVERSES,
        py / 1e3,
        len(turns),
        len(turns) + len(st.schuss),
        sum(t.converged for t in [*turns, *st.schuss.values()]),
        100 * paper["schuss_contact"],
        100 * paper["turn_contact"],
        paper["pmax_9"],
        paper["pmax_10"],
        paper["r45_over_r135"],
    ]
    html = (out / "report.html").read_text()
    text = unescape(re.search(r"<p class='summary' id='summary'>(.*?)</p>", html, re.S).group(1))
    assert text == summary(st)
    k_text = re.findall(r"k = (\S+) N/m³", text)
    assert [float(k) for k in k_text] == [pytest.approx(st.snow.k, rel=1e-3)]
    text = text.replace(k_text[0], "")
    found = [(float(m), _decimals(m.lstrip("+-"))) for m in re.findall(r"[-+]?\d+(?:\.\d+)?", text)]
    for x, d in found:
        assert _close_to_one_of(abs(x), d, [abs(v) for v in computed + inputs]), x
    for v in computed:
        assert any(round(abs(v), d) == pytest.approx(abs(x), abs=1e-9) for x, d in found), v
    assert "does not hold" in text and all(t.equilibrium.yield_exceeded for t in turns)


def test_the_provenance_names_version_parameters_and_a_command_that_reproduces_them(tmp_path):
    import shlex

    from skicarve.cli import build_parser

    st = run_study([sc.builtin_ski("B")], tmp_path / "p", k=1e7, yield_pressure=None, make_figures=False)
    html = unescape((tmp_path / "p" / "report.html").read_text())
    prov = dict(
        re.findall(
            r"<tr><td[^>]*>([^<]*)</td><td[^>]*>([^<]*)</td></tr>",
            html.split("<h2>Provenance</h2>")[1].split("</table>")[0],
        )
    )
    assert prov["skicarve"] == sc.__version__
    assert f"{st.n_elements} elements" in prov["solver"]
    assert st.n_elements == st.turns[("B", 9.0, 90.0)].equilibrium.n_elements > 0
    assert "camber 7 mm" in prov["ski"] and "plate ±0.15 m" in prov["ski"]
    args = build_parser().parse_args(shlex.split(prov["reproduce with"])[1:])
    assert (args.command, args.ski, args.k, args.no_yield_check) == ("paper", ["B"], 1e7, True)
    assert args.out == str(tmp_path / "p")
    assert "yield check was skipped" in html


def test_the_provenance_command_names_a_toml_ski_by_its_path(tmp_path):
    from skicarve.paper.report import reproduce_command

    path = sc.save_ski(sc.builtin_ski("B"), tmp_path / "my ski.toml")
    assert main(["paper", "--out", str(tmp_path / "p"), "--ski", str(path), "--no-yield-check"]) == 0
    html = unescape((tmp_path / "p" / "report.html").read_text())
    st = run_study([sc.load_ski(path)], None, yield_pressure=None)
    assert reproduce_command(st, tmp_path / "p", [str(path)]) in html
    assert f"--ski '{path}'" in html


def test_captions_state_a_trend_only_where_the_study_shows_it(study):
    from skicarve.paper.report import captions, grows

    st = study[0]
    assert grows(st, lambda t: t.max_pressure) and not grows(st, lambda t: t.contact_ratio)
    assert grows(st, lambda t: -t.contact_ratio)  # Tab. 4: contact shrinks with β and speed
    assert "narrower as β and the speed grow" in captions(st)["fig08_contact"]


def test_the_library_never_switches_the_matplotlib_backend(study, monkeypatch):
    import matplotlib

    from skicarve.paper import study_figures

    backend = matplotlib.get_backend()

    def refuse(*a, **k):
        raise AssertionError("the library called matplotlib.use")

    monkeypatch.setattr(matplotlib, "use", refuse)
    figs = study_figures(study[0])
    assert len(figs) == 9 and matplotlib.get_backend() == backend


def test_plot_functions_draw_on_the_given_axes(study):
    from matplotlib.figure import Figure

    from skicarve.paper import figures as pf

    st = study[0]
    ax = Figure().subplots()
    assert pf.plot_contact(st.turns[("A", 9.0, 90.0)], ax, label="x") is ax
    assert ax.collections and "A_c/A" in ax.texts[0].get_text()
    ax = Figure().subplots()
    assert pf.plot_edge(st.cases("B", 10.0), lambda e: e.edge_pressure, ax, ylabel="p") is ax
    assert len(ax.get_legend().get_texts()) == 4


def test_the_failures_of_the_study_are_data_with_their_reason(monkeypatch):
    """At 40 m/s no carved turn exists (the edging angle would pass 90°): the study records
    each such case with the reason, and goes on with the others."""
    from skicarve.paper import study as ps

    monkeypatch.setattr(ps, "SPEEDS", (9.0, 40.0))
    sch, turns, failures = ps._solve_ski("A", sc.builtin_ski("A"), sc.LinearSnow(1.2e7))
    assert sch.converged and sorted(turns) == [("A", 9.0, b) for b in TRAVERSES]
    assert [(f.ski, f.speed, f.traverse_deg) for f in failures] == [("A", 40.0, b) for b in TRAVERSES]
    for f in failures:
        assert isinstance(f, ps.Failure) and f.reason and str(f).startswith("A 40 m/s")


@pytest.mark.browser
def test_the_report_displays_all_its_images_in_chromium(study, tmp_path):
    exe = next(
        (shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome") if shutil.which(n)), None
    )
    if exe is None:
        if os.environ.get("SKICARVE_REQUIRE_BROWSER") == "1":  # CI: the browser group must run
            pytest.fail("SKICARVE_REQUIRE_BROWSER=1 but no chromium found")
        pytest.skip("no chromium found")
    html = (study[1] / "report.html").read_text()
    probe = (
        "<script>window.addEventListener('load',()=>{const i=[...document.images];"
        "document.body.setAttribute('data-shown',i.filter(x=>x.complete&&x.naturalWidth>0).length"
        "+'/'+i.length);});</script></body>"
    )
    page = tmp_path / "probe.html"
    page.write_text(html.replace("</body>", probe), encoding="utf-8")
    res = subprocess.run(
        [
            exe,
            *CHROMIUM_ARGS,
            f"--user-data-dir={tmp_path / 'profile'}",
            "--virtual-time-budget=10000",
            "--dump-dom",
            page.as_uri(),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    shown = re.search(r'data-shown="(\d+)/(\d+)"', res.stdout)
    assert shown, res.stderr[-2000:]
    assert shown.group(1) == shown.group(2) == "9"


def show():  # pragma: no cover
    print(run_study([sc.builtin_ski("A"), sc.builtin_ski("B")], None).metrics())


def test_the_summary_of_a_study_with_failed_turns_says_so_and_prints_no_nan():
    """On k = 1e5 N/m³ most turns of the study have no carved turn (the ski would sink more
    than 10 cm): the summary must name how many failed, restrict the yield verdict to the
    others, and never print 'nan' for the radius ratio it cannot form."""
    from skicarve.paper import compute_study

    st = compute_study(
        {"A": sc.builtin_ski("A"), "B": sc.builtin_ski("B")}, sc.LinearSnow(1e5, yield_pressure=40e3)
    )
    assert st.failures, "the case is meant to have turns without a carved turn"
    text = summary(st)
    assert "nan" not in text.lower()
    n_total = len(st.failures) + len(st.turns)
    assert f"{len(st.failures)} of the {n_total} turns have no carved turn" in text
    assert "holds the carve" not in text
    if not np.isfinite(st.metrics()["r45_over_r135"]):
        assert "cannot be formed" in text


def test_tab5_yielding_row_has_the_turn_commands_verdict(study):
    """Tab. 5's yielding-law row and ``Turn.verdict()`` (what ``skicarve turn ... --law
    yielding`` prints) judge the same turn alike: the pressure criterion compares the
    elastic peak k e with p_y on every law, also where the law caps the pressure at p_y
    (user trial, session 8: the row said "carved turn" where the command said "skids")."""
    from skicarve.analyses.skid import SKID_NAMES
    from skicarve.paper.tables import tab5_yield

    st, _ = study
    hdr, rows = tab5_yield(st)
    for ski, t in st.yielding.items():
        row = next(r for r in rows if r[0] == ski and r[2].startswith("yielding"))
        cell = dict(zip(hdr, row, strict=True))
        e = t.equilibrium
        assert e.max_pressure <= e.yield_pressure * (1 + 1e-12) < e.elastic_max_pressure
        assert float(cell["max p [kPa]"]) == pytest.approx(e.elastic_max_pressure / 1e3, abs=0.5)
        assert float(cell["max p / p_y [-]"]) == pytest.approx(e.yield_margin, abs=0.005)
        assert e.yield_margin == pytest.approx(e.elastic_max_pressure / e.yield_pressure)
        words = SKID_NAMES[t.skid_status]
        assert cell["verdict"].startswith(words) and t.verdict().startswith(words)
        assert cell["r [m]"] == f"{t.radius:.2f}" and cell["A_c/A [%]"] == f"{100 * e.contact_ratio:.1f}"


def test_tab5_lines_stay_narrow(study):
    """Tab. 5's plain text: the yielding rows' radius and contact in columns of their own,
    not in the verdict (user trial, session 10: D13, ~220 characters a line)."""
    from skicarve.paper.tables import tab5_yield, text

    st, _ = study
    hdr, rows = tab5_yield(st)
    lines = text(hdr, rows).splitlines()
    assert max(map(len, lines)) <= 160
    verdicts = [dict(zip(hdr, r, strict=True))["verdict"] for r in rows]
    assert all(v == "carves" or v.startswith(("skids (pressure)", "no carved turn")) for v in verdicts)
    assert not any("r = " in v for v in verdicts)
