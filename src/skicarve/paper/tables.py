"""Tab. 1–5 and the targets table of the paper study, as (header, rows) of strings.

Each column has one number format (fixed decimals) and its unit in the header; a
table whose rows are different quantities (Tab. 1, the targets) has the unit and
the format per row.
"""

from __future__ import annotations

import numpy as np

from .study import SPEEDS, TARGETS, TRAVERSES, YIELD_CASE, YIELD_LAW_PRESSURE, StudyResult

Table = tuple[list[str], list[list[str]]]

TABLE_TITLES = {
    "targets": "The paper's surviving figures beside ours",
    "tab1_ski_properties": "Tab. 1: properties of the skis (reconstructions)",
    "tab2_turns": "Tab. 2: turns: lateral force, load, edging moment, radius and edging angle",
    "tab3_radii": "Tab. 3: turn radii of Howe (r_hard, r_soft), the skiing equation (r_seq) "
    "and the model (r)",
    "tab4_contact": "Tab. 4: contact area A_c as a share of the running-surface area A",
    "tab5_yield": "Tab. 5 (beyond the paper): does the snow hold? Elastic pressure against the "
    "yield pressure",
}


def fmt(v: float | None, nd: int, *, sign: bool = False) -> str:
    """``v`` with ``nd`` decimals ('' for None or NaN); ``sign``: always a sign."""
    if v is None or not np.isfinite(v):
        return ""
    return f"{v:+.{nd}f}" if sign else f"{v:.{nd}f}"


#: Tab. 1 rows: (label with unit, Ski.summary() key, scale to the unit, decimals)
_TAB1 = [
    ("projected length l [m]", "length_m", 1, 3),
    ("contact length L [m]", "contact_length_m", 1, 3),
    ("shovel width S [mm]", "shovel_width_m", 1e3, 1),
    ("waist width W [mm]", "waist_width_m", 1e3, 1),
    ("tail width T [mm]", "tail_width_m", 1e3, 1),
    ("side cut D [mm]", "side_cut_m", 1e3, 1),
    ("ski radius R = L²/8D [m]", "sidecut_radius_m", 1, 2),
    ("exact 3-point radius [m]", "sidecut_radius_exact_m", 1, 2),
    ("mass of one ski [kg]", "mass_kg", 1, 2),
    ("EI max [N m²]", "EI_max_Nm2", 1, 0),
    ("EI mean [N m²]", "EI_mean_Nm2", 1, 0),
]


def tab1_ski_properties(study: StudyResult) -> Table:
    keys = list(study.skis)
    summaries = {k: study.skis[k].summary() for k in keys}
    rows = [[name, *[fmt(summaries[k][key] * scale, nd) for k in keys]] for name, key, scale, nd in _TAB1]
    return ["property", *keys], rows


def tab2_turns(study: StudyResult) -> Table:
    hdr = ["ski", "v [m/s]", "β [deg]", "L [N]", "Fz = T [N]", "Mx [N m]", "r [m]", "φ [deg]"]
    rows = [
        [
            s,
            f"{v:g}",
            f"{b:g}",
            fmt(t.lateral_force, 0),
            fmt(t.total_force, 0),
            fmt(t.edging_moment, 1),
            fmt(t.radius, 2),
            fmt(t.edging_angle_deg, 1),
        ]
        for (s, v, b), t in study.turns.items()
    ]
    return hdr, rows


def tab3_radii(study: StudyResult) -> Table:
    hdr = ["ski", "v [m/s]", "β [deg]", "r_seq [m]", "r_hard [m]", "r_soft [m]", "r [m]"]
    rows = [
        [s, f"{v:g}", f"{b:g}", fmt(t.r_seq, 2), fmt(t.r_hard, 2), fmt(t.r_soft, 2), fmt(t.radius, 2)]
        for (s, v, b), t in study.turns.items()
    ]
    return hdr, rows


def tab4_contact(study: StudyResult) -> Table:
    hdr = ["ski", "v [m/s]", "schuss [%]", *[f"β = {b:g}° [%]" for b in TRAVERSES]]
    rows = []
    for s in study.skis:
        for v in SPEEDS:
            turns = [study.turns.get((s, v, b)) for b in TRAVERSES]
            rows.append(
                [
                    s,
                    f"{v:g}",
                    fmt(100 * study.schuss[s].contact_ratio, 1),
                    *["" if t is None else fmt(100 * t.contact_ratio, 1) for t in turns],
                ]
            )
    return hdr, rows


def _verdict(e) -> str:
    """The pressure criterion's verdict in the words of ``Equilibrium.verdict()`` (the
    study's snow has no shear strength)."""
    if not e.yield_exceeded:
        return "carves"
    x = e.yield_x
    return "skids (pressure)" if x is None else f"skids (pressure), x = {x[0]:+.2f} to {x[1]:+.2f} m"


def tab5_yield(study: StudyResult) -> Table:
    """The pressure criterion of every case (the elastic peak k e against p_y), then the
    turns of Fig. 14 on the yielding law, which carries at most p_y: each with its turn's
    radius and contact (what the verdict was wordy with: one column each)."""
    hdr = [
        "ski",
        "case",
        "snow law",
        "max p [kPa]",
        "p_y [kPa]",
        "max p / p_y [-]",
        "yielded area [cm²]",
        "r [m]",
        "A_c/A [%]",
        "verdict",
    ]
    py = study.snow.yield_pressure
    if py is None:
        raise ValueError("Tab. 5 needs a snow with a yield pressure")
    cases = [(s, "schuss", study.schuss[s]) for s in study.skis]
    cases += [(s, f"{v:g} m/s, β = {b:g}°", t) for (s, v, b), t in study.turns.items()]
    rows = [_tab5_row(s, case, "linear", t) for s, case, t in cases]
    v, b = YIELD_CASE
    for s, t in study.yielding.items():
        case = f"{v:g} m/s, β = {b:g}°"
        if t is None:
            why = study.yielding_failures.get(s, "")
            no_turn = f"no carved turn: {why}".rstrip(": ")
            rows.append([s, case, "yielding", "", fmt(YIELD_LAW_PRESSURE / 1e3, 0), "", "", "", "", no_turn])
            continue
        # the same numbers and verdict as `skicarve turn ... --law yielding`: the pressure
        # criterion compares the elastic peak k e with p_y on every law (docs/carve_or_skid.md);
        # the yielding law carries at most p_y (Fig. 14) and finds the turn's radius
        rows.append(_tab5_row(s, case, "yielding", t))
    return hdr, rows


def _tab5_row(ski: str, case: str, law: str, t) -> list[str]:
    """One row of Tab. 5: the case's Turn ``t`` (a schuss has no radius)."""
    e = t.equilibrium
    return [
        ski,
        case,
        law,
        fmt(e.elastic_max_pressure / 1e3, 0),
        fmt(e.yield_pressure / 1e3, 0),
        fmt(e.yield_margin, 2),
        fmt(e.yield_area * 1e4, 1),
        fmt(t.radius, 2),
        fmt(100 * e.contact_ratio, 1),
        _verdict(e),
    ]


#: targets rows: shown in these units (scale from TARGETS' unit) with these decimals (also
#: the units of ``skicarve validate``'s paper table: the contact ratio in %)
TARGET_FORMAT = {
    "schuss_contact": ("%", 100, 0),
    "turn_contact": ("%", 100, 0),
    "pmax_9": ("kPa", 1, 0),
    "pmax_10": ("kPa", 1, 0),
    "r45_over_r135": ("-", 1, 2),
}


def targets(study: StudyResult) -> Table:
    m = study.metrics()
    rows = []
    for key, (desc, paper, _) in TARGETS.items():
        unit, scale, nd = TARGET_FORMAT[key]
        ours = m[key]
        rows.append(
            [
                f"{desc} [{unit}]",
                f"{paper * scale:g}",
                fmt(ours * scale, nd),
                fmt((ours - paper) * scale, nd, sign=True),
                fmt(100 * (ours - paper) / paper, 0, sign=True),
            ]
        )
    return ["surviving figure [unit]", "paper (≈)", "skicarve", "difference", "relative [%]"], rows


def tables(study: StudyResult) -> dict[str, Table]:
    """Tab. 1–4, Tab. 5 (when the snow has a yield pressure) and the targets table."""
    out = {
        "tab1_ski_properties": tab1_ski_properties(study),
        "tab2_turns": tab2_turns(study),
        "tab3_radii": tab3_radii(study),
        "tab4_contact": tab4_contact(study),
    }
    if study.snow.yield_pressure is not None:
        out["tab5_yield"] = tab5_yield(study)
    out["targets"] = targets(study)
    return out


def markdown(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def _is_number(cell: str) -> bool:
    """An empty cell or a number ("+0.12", "-3", "1e5")."""
    try:
        float(cell or 0)
    except ValueError:
        return False
    return True


def text(header: list[str], rows: list[list[str]]) -> str:
    """A plain-text table: columns of numbers right-aligned, columns of words (a verdict,
    a case) left-aligned, so that one long cell does not pad the others; no trailing blanks."""
    cols = [header, *rows]
    widths = [max(len(r[i]) for r in cols) for i in range(len(header))]
    numeric = [all(_is_number(r[i]) for r in rows) for i in range(len(header))]

    def line(r):
        cells = (c.rjust(w) if num else c.ljust(w) for c, w, num in zip(r, widths, numeric, strict=True))
        return "  ".join(cells).rstrip()

    return "\n".join([line(header), "  ".join("-" * w for w in widths), *map(line, rows)])
