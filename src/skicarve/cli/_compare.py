"""``skicarve compare SKI SKI [SKI...]``: skis side by side for one skier, slope and snow(s):
one HTML report, the figures as PNG and the table as CSV in an output folder."""

from __future__ import annotations

import base64
import html
import json
import shlex
import sys
from pathlib import Path

from .._errors import InputError, bound
from ..model.snow import K_RANGE, SNOW_PRESETS, snow_preset
from ._common import (
    atomic_path,
    check_output,
    check_range,
    json_value,
    number,
    parse_span,
    progress,
    write_dict_rows,
)
from ._ski import read_ski

FLAGS = {
    "mass": "--mass",
    "speed": "--speed",
    "slope_deg": "--slope",
    "traverse_deg": "--traverse",
    "Fz": "--Fz",
    "edging_angle_deg": "--edging-angle",
    "skis": "SKI",
    "snows": "--snow",
    "k": "--k",
    "yield_pressure": "--yield-pressure",
}

FIGURE_CAPTIONS = {
    "skis": "Planform, camber, EI and GJ of the skis.",
    "pressure": "Pressure along the loaded edge of each ski at the common load (the same normal "
    "force and edging angle for every ski), with the snow's yield pressure.",
    "turn": "Turn radius and edging angle along a whole turn, traverse angle 0° (across the slope) "
    "to 180°, at the skier's speed; a line ends where no carved turn exists.",
    "limits": "The carving limit: the highest speed at which the turn still carves (max pressure "
    "at most the yield pressure), per traverse angle; missing points have none (the snow yields "
    "at every speed, or no carved turn).",
}


def register(sub) -> None:
    p = sub.add_parser("compare", help="skis side by side: HTML report, figures and table")
    p.add_argument("skis", metavar="SKI", nargs="+", help="ski files (.toml, .csv) or built-in names")
    p.add_argument("--mass", type=number, default=80.0, help="skier mass [kg], (0, 300] (default 80)")
    p.add_argument(
        "--speed", type=number, default=10.0, help="speed of the turns [m/s], (0, 60] (default 10)"
    )
    p.add_argument("--slope", type=number, default=20.0, help="slope [deg], 0 to 60 (default 20)")
    p.add_argument(
        "--traverse",
        default="0:180:15",
        metavar="START:STOP:STEP",
        help="traverse angles of the turn and the limits [deg] (default 0:180:15; 45, 90, 135 always)",
    )
    p.add_argument(
        "--snow",
        default="hard",
        metavar="PRESET[,PRESET...]",
        help=f"snow presets, comma separated: {', '.join(SNOW_PRESETS)} (default hard)",
    )
    p.add_argument(
        "--k",
        type=number,
        default=None,
        help=f"with --yield-pressure: a snow of your own [N/m³], {bound(K_RANGE[0])} to "
        f"{bound(K_RANGE[1])}, added",
    )
    p.add_argument(
        "--yield-pressure",
        type=number,
        default=None,
        metavar="KPA",
        help="its yield pressure [kPa], (0, 1e6]",
    )
    p.add_argument("--Fz", type=number, default=None, help="common normal force [N] (default 1.5 x mass x g)")
    p.add_argument("--edging-angle", type=number, default=45.0, help="common edging angle [deg] (default 45)")
    p.add_argument("--out", default="skicarve-compare", help="output folder (default skicarve-compare)")
    p.add_argument("--json", action="store_true", help="print the table as JSON (one object per row)")
    p.add_argument("--quiet", action="store_true", help="no progress")
    p.add_argument(
        "--progress", action="store_true", help="progress lines on stderr even when not a terminal"
    )
    p.set_defaults(func=cmd_compare, flags=FLAGS)


def snows_from_args(args) -> dict:
    out = {}
    for name in (s.strip() for s in args.snow.split(",")):
        if name not in SNOW_PRESETS:
            raise InputError("--snow", f"expected presets among {', '.join(SNOW_PRESETS)}, got {name!r}")
        out[name] = snow_preset(name)
    if (args.k is None) != (args.yield_pressure is None):
        raise InputError("--k", "a snow of your own needs both --k and --yield-pressure")
    if args.k is not None:
        from ..model.snow import K_RANGE, LinearSnow

        check_range("--k", args.k, *K_RANGE, "N/m³")
        check_range("--yield-pressure", args.yield_pressure, 0.0, 1e6, "kPa", lo_open=True)
        out[f"k {args.k:.3g}, p_y {args.yield_pressure:g} kPa"] = LinearSnow(
            args.k, args.yield_pressure * 1e3
        )
    return out


def cmd_compare(args) -> int:
    import matplotlib

    matplotlib.use("Agg")  # files only: the CLI chooses the backend, the library never does
    from ..analyses.compare import comparison
    from ..paper.report import png
    from ..plotting import comparison_figures

    inputs = [("SKI", s) for s in args.skis if Path(s).exists()]
    out = check_output("--out", args.out, folder=True, inputs=inputs)
    assert out is not None
    span = parse_span("--traverse", args.traverse, 0.0, 180.0, "deg")
    if span.n > 181:
        raise InputError("--traverse", f"at most 181 angles (a step of 1° or more), got {span.n}")
    skis = [read_ski(s) for s in args.skis]
    snows = snows_from_args(args)
    comp = comparison(
        skis,
        snows,
        mass=args.mass,
        speed=args.speed,
        slope_deg=args.slope,
        traverse_deg=span.values(),
        Fz=args.Fz,
        edging_angle_deg=args.edging_angle,
        progress=progress(args, "skis x snows"),
    )
    out.mkdir(exist_ok=True)
    images = {}
    for name, fig in comparison_figures(comp).items():
        images[name] = png(fig)
        with atomic_path(out / f"{name}.png") as tmp:
            tmp.write_bytes(images[name])
    rows = comp.table.to_dicts()
    write_dict_rows(out / "table.csv", rows)
    argv = sys.argv[2:] if sys.argv[1:2] == ["compare"] else args.skis
    command = "skicarve " + shlex.join(["compare", *argv])
    with atomic_path(out / "report.html") as tmp:
        tmp.write_text(report_html(comp, images, command), encoding="utf-8")
    if args.json:
        print(json.dumps([{k: json_value(v) for k, v in r.items()} for r in rows]))
    else:
        count = f"{len(skis)} ski" + ("" if len(skis) == 1 else "s")
        print(f"skicarve compare: {count}, {args.mass:g} kg at {args.speed:g} m/s on {args.slope:g}°")
        print(comp.table.text())
        print(
            f"\nwritten to {out.resolve()}/ (report.html, table.csv, {', '.join(f'{n}.png' for n in images)})"
        )
    return 0


def report_html(comp, images: dict[str, bytes], command: str) -> str:
    """One HTML page: the conditions, the table, the figures (PNG, embedded)."""
    from ..analyses.compare import display_cell
    from ..paper.report import _CSS, _html_table

    names = ", ".join(s.name for s in comp.skis)
    cond = [
        ["skier", f"{comp.mass:g} kg"],
        ["speed", f"{comp.speed:g} m/s"],
        ["slope", f"{comp.slope_deg:g}°"],
        [
            "snows",
            "; ".join(
                f"{lab}: k = {s.k:.3g} N/m³"
                + (f", p_y = {s.yield_pressure / 1e3:g} kPa" if s.yield_pressure else "")
                for lab, s in comp.snows
            ),
        ],
        ["common load", f"Fz = {comp.Fz:.0f} N at φ = {comp.edging_angle_deg:g}°"],
        ["traverse angles", ", ".join(f"{b:g}" for b in comp.traverse_deg) + "°"],
        ["command", command],
    ]
    t = comp.table
    hdr = ["", *(f"{r[0]} / {r[1]}" for r in t.rows)]
    body = [
        [display_cell(c, None)[0], *(display_cell(c, r[k])[1] for r in t.rows)]
        for k, c in enumerate(t.columns)
        if k >= 2
    ]
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'>"
        f"<title>skicarve: {html.escape(names)}</title><style>{_CSS}</style></head><body>",
        f"<h1>Skis side by side: {html.escape(names)}</h1>",
        "<h2>Conditions</h2>",
        _html_table(["item", "value"], cond, "prov"),
        "<h2>The numbers</h2>",
        "<p>R and L from the planform (Eq. 1 and 2 of Kaps et al. 2001); contact and max pressure at "
        "the common load; r at 45, 90 and 135° of traverse from the equilibrium carved turn; the "
        "carving limit in the fall line and its lowest value over the traverse angles.</p>",
        _html_table(hdr, body),
    ]
    for k, (name, data) in enumerate(images.items(), start=1):
        b64 = base64.b64encode(data).decode()
        parts.append(
            f"<figure id='{name}'><img alt='Fig. {k}' src='data:image/png;base64,{b64}'>"
            f"<figcaption><b>Fig. {k}.</b> {html.escape(FIGURE_CAPTIONS[name])}</figcaption></figure>"
        )
    parts.append("</body></html>")
    return "\n".join(parts)
