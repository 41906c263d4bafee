"""The report of the paper study: headline numbers, the summary written from them, the
provenance block, the captions, and the files (``report.html``, CSV, Markdown, PNG).

Every number in the summary and the captions is taken from the computed study
(:func:`headline`); none is typed into the text.
"""

from __future__ import annotations

import base64
import csv
import html
import io
import logging
import platform
import re
import shlex
import textwrap
from collections.abc import Callable, Sequence
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from ..model.ski import Ski
from ..model.snow import LinearSnow
from ..solvers.backend import Backend
from . import tables as tb
from .figures import study_figures
from .skis import CHOICES, PAPER_K, choices_table, ei_decay_exponent
from .study import (
    MASS,
    PAPER_YIELD_PRESSURE,
    SLOPE_DEG,
    SPEEDS,
    TARGETS,
    TRAVERSES,
    YIELD_CASE,
    YIELD_LAW_PRESSURE,
    StudyResult,
    compute_study,
)

logger = logging.getLogger(__name__)


def _and(items: Sequence[str]) -> str:
    items = list(items)
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def _skis(study: StudyResult) -> str:
    labels = list(study.skis)
    return ("ski " if len(labels) == 1 else "skis ") + _and(labels)


def sci(v: float, sig: int = 3) -> str:
    """``v`` in scientific notation without padding: 1.2e7, 3.5e-4."""
    m, e = f"{v:.{sig - 1}e}".split("e")
    m = m.rstrip("0").rstrip(".")
    return f"{m}e{int(e)}"


def headline(study: StudyResult) -> dict:
    """The numbers the summary states, from the study (contact in %, pressure in kPa)."""
    m = study.metrics()
    turns = list(study.turns.values())
    h = {
        "n_equilibria": len(study.schuss) + len(turns) + len(study.failures),
        "n_converged": sum(t.converged for t in [*study.schuss.values(), *turns]),
        "schuss_contact": 100 * m["schuss_contact"],
        "turn_contact": 100 * m["turn_contact"],
        "turn_contact_min": 100 * min((t.contact_ratio for t in turns), default=np.nan),
        "turn_contact_max": 100 * max((t.contact_ratio for t in turns), default=np.nan),
        "r_ratio": m["r45_over_r135"],
    }
    for v in SPEEDS:
        h[f"pmax_{v:g}"] = m[f"pmax_{v:g}"]
        paper = TARGETS[f"pmax_{v:g}"][1]
        h[f"pmax_{v:g}_rel"] = 100 * (m[f"pmax_{v:g}"] - paper) / paper
    py = study.snow.yield_pressure
    if py is not None:
        margins = [t.equilibrium.elastic_max_pressure / py for t in turns]
        sch = [t.equilibrium.elastic_max_pressure / py for t in study.schuss.values()]
        h.update(
            yield_kPa=py / 1e3,
            snow_name="soft snow (the paper's value)" if py == PAPER_YIELD_PRESSURE else "the snow",
            n_turns=len(turns),
            n_failed=len(study.failures),
            n_exceed=sum(t.equilibrium.yield_exceeded for t in turns),
            margin_min=min(margins, default=np.nan),
            margin_max=max(margins, default=np.nan),
            schuss_share_min=100 * min(sch),
            schuss_share_max=100 * max(sch),
        )
    return h


def _verdict_sentence(h: dict) -> str:
    if "yield_kPa" not in h:
        return "The yield check was skipped, so this report gives no verdict on the snow."
    py = f"{h['yield_kPa']:.0f} kPa"
    n, ne = h["n_turns"], h["n_exceed"]
    schuss = (
        f"while schuss stays at {h['schuss_share_min']:.0f}–{h['schuss_share_max']:.0f} % of it"
        if h["schuss_share_max"] < 100
        else "and so does schuss"
    )
    failed = h.get("n_failed", 0)
    if failed:
        if n == 0:
            return f"The yield check has nothing to check: none of the {failed} turns is a carved turn."
        excess = f" (up to {h['margin_max']:.1f} times)" if ne else ""
        return (
            f"{failed} of the {n + failed} turns have no carved turn at all (listed below), so the "
            f"yield check covers only the other {n}: {ne} of them exceed the {py} yield pressure "
            f"of {h['snow_name']}{excess}."
        )
    if ne == n and n:
        return (
            f"The snow does not hold the carve: in all {n} turns the pressure exceeds the {py} "
            f"yield pressure of {h['snow_name']}, by {h['margin_min']:.1f}–{h['margin_max']:.1f} times, "
            f"{schuss}; this is the paper's conclusion that the ski would not carve purely."
        )
    if ne == 0:
        return f"The snow holds the carve: no turn exceeds the {py} yield pressure of {h['snow_name']}."
    return (
        f"The snow holds in {n - ne} of the {n} turns; in the other {ne} the pressure exceeds "
        f"the {py} yield pressure (up to {h['margin_max']:.1f} times)."
    )


def summary(study: StudyResult) -> str:
    """One paragraph: what was computed, the headline numbers against the paper, the verdict."""
    h = headline(study)
    paper = {k: v for k, (_, v, _) in TARGETS.items()}
    speeds = _and([f"{v:g}" for v in SPEEDS])
    betas = _and([f"{b:g}°" for b in TRAVERSES])
    p_rel = _and(
        [
            f"{h[f'pmax_{v:g}_rel']:+.0f} % at {v:g} m/s"
            if np.isfinite(h[f"pmax_{v:g}"])
            else f"none at {v:g} m/s"
            for v in SPEEDS
        ]
    )
    p_ours = _and(
        [
            f"{h[f'pmax_{v:g}']:.0f} kPa at {v:g} m/s"
            if np.isfinite(h[f"pmax_{v:g}"])
            else f"not computed at {v:g} m/s (no carved turn)"
            for v in SPEEDS
        ]
    )
    p_paper = _and([f"≈ {paper[f'pmax_{v:g}']:g} kPa" for v in SPEEDS])
    either = " of either ski" if len(study.skis) > 1 else ""
    return (
        f"skicarve solved the paper's study for {_skis(study)}: a skier of {MASS:g} kg "
        f"on a {SLOPE_DEG:g}° slope in schuss and in carved turns at {speeds} m/s and traverse "
        f"angles β = {betas}, {h['n_equilibria']} equilibria on linear snow of "
        f"k = {sci(study.snow.k)} N/m³, {h['n_converged']} of them converged. Against the paper's "
        f"surviving figures: the contact covers {h['schuss_contact']:.0f} % of the running surface "
        f"in schuss (paper ≈ {100 * paper['schuss_contact']:g} %) and {h['turn_contact']:.0f} % on "
        f"average in the turns ({h['turn_contact_min']:.0f}–{h['turn_contact_max']:.0f} %; paper "
        f"≈ {100 * paper['turn_contact']:g} %); the largest pressure{either} at the end of the turn "
        f"(β = 135°) is {p_ours}, against the paper's {p_paper} ({p_rel}); "
        + _ratio_clause(h, paper["r45_over_r135"])
        + ". "
        + _verdict_sentence(h)
    )


def _ratio_clause(h: dict, paper_ratio: float) -> str:
    """The radius-ratio clause; without a carved turn at both 45° and 135° there is no ratio."""
    if not np.isfinite(h["r_ratio"]):
        return (
            f"the ratio of the turn radii at β = 45° and 135° (paper ≈ {paper_ratio:g}) cannot "
            "be formed: no ski has a carved turn at both angles at the same speed"
        )
    return f"the turn radius at β = 45° is {h['r_ratio']:.2f} times that at 135° (paper ≈ {paper_ratio:g})"


def _ski_provenance(label: str, ski: Ski) -> str:
    if ski.name == f"ski {label} (reconstruction)" and label in CHOICES:
        c = {k: v for k, (v, _) in CHOICES[label].items()}
        return (
            f"ski {label}: reconstruction, length {c['length']:g} m, R = {c['sidecut_radius']:g} m, "
            f"camber {1e3 * c['camber_height']:g} mm, stiff plate ±{c['EI_plate_half_length']:g} m, "
            f"EI max {c['EI_max']:g} N m², EI end exponent {ei_decay_exponent(label):.3g}"
        )
    return f"ski {label}: {ski.name} (user ski, length {ski.length:.3f} m)"


def reproduce_command(study: StudyResult, out: Path | str, ski_sources: Sequence[str] | None = None) -> str:
    """The ``skicarve paper`` command line of this study; ``ski_sources`` are the ``--ski``
    values (built-in names or TOML paths), by default the study's labels."""
    cmd = ["skicarve", "paper", "--out", str(out)]
    sources = list(study.skis) if ski_sources is None else list(ski_sources)
    if sources != ["A", "B"]:
        for src in sources:
            cmd += ["--ski", str(src)]
    if study.snow.k != PAPER_K:
        cmd += ["--k", f"{study.snow.k:g}"]
    py = study.snow.yield_pressure
    if py is None:
        cmd.append("--no-yield-check")
    elif py != PAPER_YIELD_PRESSURE:
        cmd += ["--yield-pressure", f"{py / 1e3:g}"]
    return shlex.join(cmd)


def provenance(study: StudyResult, command: str) -> list[tuple[str, str]]:
    """(item, value) rows: version, date, command, parameters, reconstruction choices."""
    import matplotlib
    import scipy

    from .. import __version__

    py = study.snow.yield_pressure
    snow = f"linear, k = {sci(study.snow.k)} N/m³" + (
        "" if py is None else f", yield pressure {py / 1e3:g} kPa"
    )
    if py is not None:
        snow += f" (Fig. 14: yielding law, p_y = {YIELD_LAW_PRESSURE / 1e3:g} kPa)"
    return [
        ("skicarve", __version__),
        ("date", datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")),
        ("reproduce with", command),
        (
            "skier and slope",
            f"{MASS:g} kg, {SLOPE_DEG:g}°; v = {_and([f'{v:g}' for v in SPEEDS])} m/s; "
            f"β = {_and([f'{b:g}°' for b in TRAVERSES])} and schuss",
        ),
        ("snow", snow),
        (
            "solver",
            f"finite elements, {study.n_elements} elements along the ski; compute "
            f"{study.compute_seconds:.2f} s",
        ),
        *[("ski", _ski_provenance(k, s)) for k, s in study.skis.items()],
        (
            "software",
            f"Python {platform.python_version()}, numpy {np.__version__}, scipy "
            f"{scipy.__version__}, matplotlib {matplotlib.__version__}",
        ),
    ]


def grows(study: StudyResult, value: Callable) -> bool:
    """True when ``value(turn)`` grows with β at each speed and with the speed at each β, for
    every ski (the trend the captions state)."""

    def increasing(keys):
        return bool(np.all(np.diff([value(study.turns[k]) for k in keys if k in study.turns]) > 0))

    return all(increasing([(s, v, b) for b in TRAVERSES]) for s in study.skis for v in SPEEDS) and all(
        increasing([(s, v, b) for v in SPEEDS]) for s in study.skis for b in TRAVERSES
    )


def _trend(study: StudyResult, value: Callable, words: str) -> str:
    return f", {words} as β and the speed grow" if grows(study, value) else ""


def _spread(study: StudyResult) -> str:
    """How the contact changes from the linear to the yielding law, per ski."""
    parts = []
    for k, yl in study.yielding.items():
        lin = study.turns.get((k, *YIELD_CASE))
        if yl is None or lin is None:
            parts.append(f"ski {k}: no carved turn on yielding snow")
            continue
        parts.append(
            f"ski {k}: contact {100 * lin.contact_ratio:.1f} % → {100 * yl.contact_ratio:.1f} %, "
            f"r {lin.radius:.2f} m → {yl.radius:.2f} m"
        )
    return "; ".join(parts)


def captions(study: StudyResult) -> dict[str, str]:
    """One sentence per figure: what to see in it (numbers from the study)."""
    h = headline(study)
    py = study.snow.yield_pressure
    v, b = YIELD_CASE
    return {
        "fig06_geometry": "The planform and side view of the reconstructed skis: the waist, the "
        "shovel and tail widths, and the camber the ski stands on.",
        "fig07_stiffness": "The stiff plateau under the binding plate and the softer ends, which set "
        "where the ski bends.",
        "fig08_contact": f"The contact covers {h['schuss_contact']:.0f} % of the base in schuss (tip, "
        f"centre and tail) and shrinks in the turns to a strip along the loaded edge "
        f"({h['turn_contact_min']:.0f}–{h['turn_contact_max']:.0f} %)"
        + _trend(study, lambda t: -t.contact_ratio, "narrower")
        + ".",
        "fig09_edge_projection": "The loaded edge as it lies on the snow, thick where it touches: its "
        "least-squares circle gives the turn radius r of the legend.",
        "fig10_edge_penetration": "How deep the loaded edge sinks into the snow: deepest under the boot"
        + _trend(study, lambda t: t.equilibrium.edge_penetration, "deeper")
        + ".",
        "fig11_pressure_schuss": "In schuss the pressure is spread over the whole width, largest below "
        "the boot.",
        "fig12_pressure_turns": "In the turns the pressure concentrates along the loaded edge"
        + (", higher as β grows" if grows(study, lambda t: t.max_pressure) else "")
        + ("" if py is None else f"; hatched is where it passes the {py / 1e3:.0f} kPa yield pressure")
        + ".",
        "fig13_edge_pressure": "The pressure along the loaded edge peaks under the boot"
        + _trend(study, lambda t: t.max_pressure, "higher")
        + f", up to {max(t.max_pressure for t in study.turns.values()) / 1e3:.0f} kPa"
        + ("" if py is None else f", against the dashed {py / 1e3:.0f} kPa at which the snow yields")
        + ".",
        "fig14_yielding_law": f"Beyond the paper, at {v:g} m/s and β = {b:g}°: with elastic-perfectly "
        f"plastic snow the pressure is capped at {YIELD_LAW_PRESSURE / 1e3:.0f} kPa "
        f"and the load spreads along the edge ({_spread(study)}).",
    }


#: a sentence under each table
TABLE_NOTES = {
    "targets": "Each surviving number of the paper beside ours. The reconstruction is calibrated on "
    "k, camber and the plate length; the remaining gaps are listed as they are.",
    "tab1_ski_properties": "Reconstructed geometry, mass and stiffness.",
    "tab2_turns": "Loads and results of the equilibrium carved turns.",
    "tab3_radii": "The model's radius r against Howe's formulas and the skiing equation.",
    "tab4_contact": "The contact area of each case, in % of the running surface.",
    "tab5_yield": "Beyond the paper: the elastic pressure against the yield pressure of the snow, "
    "and the turn of Fig. 14 on yielding snow.",
}


def _table_notes(study: StudyResult) -> dict[str, str]:
    below = sum(
        t.radius is not None and t.r_seq is not None and t.radius < t.r_seq for t in study.turns.values()
    )
    notes = dict(TABLE_NOTES)
    notes["tab3_radii"] += (
        f" r is below r_seq in {below} of the {len(study.turns)} turns (the paper: in every turn)."
    )
    return notes


# ------------------------------------------------------------------------------- files
#: the report's order: the paper's (tables beside the figures they go with), then beyond it
ORDER = (
    "targets",
    "tab1_ski_properties",
    "fig06_geometry",
    "fig07_stiffness",
    "tab2_turns",
    "tab3_radii",
    "tab4_contact",
    "fig08_contact",
    "fig09_edge_projection",
    "fig10_edge_penetration",
    "fig11_pressure_schuss",
    "fig12_pressure_turns",
    "fig13_edge_pressure",
    "tab5_yield",
    "fig14_yielding_law",
)

_CSS = (
    "body{font-family:sans-serif;max-width:1150px;margin:2em auto;line-height:1.4}"
    "table{border-collapse:collapse;margin:0.5em 0 1.5em}td,th{border:1px solid #bbb;"
    "padding:2px 8px;text-align:right;font-variant-numeric:tabular-nums}"
    "td.t,td:first-child,th:first-child{text-align:left}img{max-width:100%}"
    "table.prov td,table.prov th{text-align:left}"
    "table.prov td:first-child{font-weight:bold;white-space:nowrap}"
    "p.summary{background:#f3f6fa;padding:0.8em 1em;border-left:4px solid #4a7ab5}"
    "figure{margin:1.5em 0 2.5em}figcaption{margin-top:0.3em}code{background:#eee;padding:0 3px}"
)


_NUMBER = re.compile(r"^[-+]?\d+(\.\d+)?$|^$")


def _html_table(hdr, rows, cls=""):
    h = "".join(f"<th>{html.escape(c)}</th>" for c in hdr)

    def td(c):
        return f"<td>{html.escape(c)}</td>" if _NUMBER.match(c) else f"<td class='t'>{html.escape(c)}</td>"

    b = "".join("<tr>" + "".join(map(td, r)) + "</tr>" for r in rows)
    c = f" class='{cls}'" if cls else ""
    return f"<table{c}><thead><tr>{h}</tr></thead><tbody>{b}</tbody></table>"


def _figure_html(name: str, data: bytes, caption: str) -> str:
    num = int(name[3:5])
    b64 = base64.b64encode(data).decode()
    return (
        f"<figure id='{name}'><img alt='Fig. {num}' src='data:image/png;base64,{b64}'>"
        f"<figcaption><b>Fig. {num}.</b> {html.escape(caption)}</figcaption></figure>"
    )


def report_html(study: StudyResult, tabs: dict, images: dict[str, bytes], command: str) -> str:
    """The whole report as one HTML page with the figures embedded (PNG, base64)."""
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'>"
        f"<title>skicarve: paper study</title><style>{_CSS}</style></head><body>",
        "<h1>Pressure distribution under a ski during carved turns: the study of "
        f"{html.escape(_skis(study))}</h1>",
        f"<p class='summary' id='summary'>{html.escape(summary(study))}</p>",
        "<p>A reproduction of Kaps, Mössner, Nachbauer &amp; Stenberg (2001). The paper's tables "
        "and ski profiles are lost: the skis are reconstructions (last section), so compare the "
        "trends and the surviving figures, not every digit.</p>",
        "<h2>Provenance</h2>",
        _html_table(["item", "value"], [list(r) for r in provenance(study, command)], "prov"),
    ]
    caps, notes = captions(study), _table_notes(study)
    for name in ORDER:
        if name in tabs:
            hdr, rows = tabs[name]
            parts += [
                f"<h2>{html.escape(tb.TABLE_TITLES[name])}</h2>",
                f"<p>{html.escape(notes[name])}</p>",
                _html_table(hdr, rows),
            ]
        elif name in images:
            parts.append(_figure_html(name, images[name], caps[name]))
    parts += [
        "<h2>Reconstruction choices</h2><p>Everything not surviving from the paper, with "
        "the reason for each value (<code>skicarve/paper/skis.py</code>).</p>",
        _html_table(["ski", "parameter", "value", "reason"], [list(r) for r in choices_table()]),
    ]
    if study.failures:
        parts += [
            "<h2>Cases without a carved turn</h2><ul>"
            + "".join(f"<li>{html.escape(str(f))}</li>" for f in study.failures)
            + "</ul>"
        ]
    parts.append("</body></html>")
    return "\n".join(parts)


def text_report(study: StudyResult, tabs: dict) -> str:
    """The summary and the tables as plain text (what ``skicarve paper`` prints)."""
    lines = [textwrap.fill(summary(study), 100)]
    for name in ORDER:
        if name in tabs:
            lines += ["", tb.TABLE_TITLES[name], tb.text(*tabs[name])]
    if study.failures:
        lines += ["", "cases without a carved turn:", *map(str, study.failures)]
    return "\n".join(lines)


def png(fig, dpi: int = 110) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def write_files(
    study: StudyResult,
    out: Path,
    tabs: dict,
    *,
    command: str,
    make_figures: bool = True,
    progress: Callable[[str], None] | None = None,
) -> None:
    """Tables (CSV, Markdown), figures (PNG) and report.html into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    for name, (hdr, rows) in tabs.items():
        with (out / f"{name}.csv").open("w", newline="", encoding="utf-8") as fh:
            csv.writer(fh).writerows([hdr, *rows])
        (out / f"{name}.md").write_text(
            f"**{tb.TABLE_TITLES[name]}**\n\n{tb.markdown(hdr, rows)}\n", encoding="utf-8"
        )
    images = {}
    for name, fig in (study_figures(study) if make_figures else {}).items():
        images[name] = png(fig)
        (out / f"{name}.png").write_bytes(images[name])
        if progress:
            progress(f"figure {name}.png")
    (out / "report.html").write_text(report_html(study, tabs, images, command), encoding="utf-8")


def _labelled(skis: Sequence[Ski] | dict) -> dict[str, Ski]:
    if isinstance(skis, dict):
        return skis
    labels = [s.name.split(" ")[1] if s.name.startswith("ski ") else s.name for s in skis]
    return dict(zip(labels, skis, strict=True))


def run_study(
    skis: Sequence[Ski] | dict,
    out: Path | str | None = "skicarve-paper",
    *,
    k: float | None = None,
    yield_pressure: float | None = PAPER_YIELD_PRESSURE,
    progress: Callable[[str], None] | None = None,
    make_figures: bool = True,
    ski_sources: Sequence[str] | None = None,
    backend: Backend = "auto",
) -> StudyResult:
    """Run the whole study; write tables (CSV, Markdown), figures (PNG) and report.html.

    Parameters
    ----------
    skis : sequence of Ski, or dict of label to Ski
        A list is labelled by the second word of ``ski X (...)`` names, else by the name.
    out : path or None
        Output folder; None computes the study and its text report only.
    k : float, optional
        Snow stiffness [N/m³]; default the calibrated :data:`~skicarve.paper.skis.PAPER_K`.
    yield_pressure : float or None
        [Pa]; default the paper's soft snow (40 kPa); None skips the yield check and Fig. 14.
    progress : callable, optional
        Called with one line of text per step.
    make_figures : bool
        False writes the tables and a report without figures.
    ski_sources : sequence of str, optional
        How the skis were named on the command line (built-in names or TOML paths), for the
        ``skicarve paper`` command the provenance shows; default the labels.
    backend : {"auto", "numba", "numpy"}
        The compiled kernels or the numpy code (:mod:`skicarve.solvers.backend`).

    Returns
    -------
    StudyResult
        With ``text_report`` set (the summary and the tables).

    Examples
    --------
    >>> import skicarve as sc
    >>> from skicarve.paper import run_study
    >>> st = run_study([sc.builtin_ski("A")], None)
    >>> sorted(st.metrics())[:2]
    ['pmax_10', 'pmax_9']
    """
    skis = _labelled(skis)
    study = compute_study(
        skis, LinearSnow(PAPER_K if k is None else k, yield_pressure), progress=progress, backend=backend
    )
    tabs = tb.tables(study)
    study.text_report = text_report(study, tabs)
    if out is not None:
        write_files(
            study,
            Path(out),
            tabs,
            command=reproduce_command(study, out, ski_sources),
            make_figures=make_figures,
            progress=progress,
        )
    return study
