"""``skicarve simulate``: a dynamic run of consecutive turns, carved and skidded."""

from __future__ import annotations

import argparse
import base64
import html
import io
import json
from pathlib import Path
from typing import Literal

from .._errors import InputError
from .._format import format_value
from ..solvers.backend import preferred
from ._common import (
    EXIT_PARTIAL,
    check_output,
    check_range,
    distinct_outputs,
    fmt,
    integer,
    json_value,
    number,
    print_table,
    save_figure,
    stderr_line,
    write_csv,
)
from ._snow_ski import SNOW_FLAGS, add_snow_args, describe_snow, resolve_ski, snow_from_args

FLAGS = {
    **SNOW_FLAGS,
    "mass": "--mass",
    "slope_deg": "--slope",
    "start_speed": "--speed",
    "start_heading_deg": "--heading",
    "n_turns": "--turns",
    "duration": "--duration",
    "drag_area": "--drag-area",
    "friction": "--friction",
    "air_density": "--air-density",
    "amplitude_deg": "--edging",
    "period_s": "--period",
    "angulation_deg": "--angulation",
    "switch_traverse_deg": "--switch",
    "max_edging_deg": "--max-edging",
    "max_turn_duration": "--max-turn-duration",
}

#: The run's status codes that are a result (the skier stopped) rather than a run cut
#: short (exit 5, its samples valid).
_RESULT_STATUS = (0, 1)


def register(sub) -> None:
    p = sub.add_parser(
        "simulate",
        help="dynamic simulation of consecutive turns (point-mass skier, quasi-static ski; carve or skid)",
    )
    p.add_argument("ski", metavar="SKI", help="ski file (.toml, or .csv of stations) or a built-in name")
    p.add_argument("--mass", type=number, default=80.0, help="skier mass [kg], (0, 300] (default 80)")
    p.add_argument("--slope", type=number, required=True, help="slope [deg], 0 to 60")
    p.add_argument("--speed", type=number, required=True, help="start speed [m/s], (0.1, 60]")
    p.add_argument(
        "--heading",
        type=number,
        default=30.0,
        help="start direction [deg below the horizontal], 0 to 180: 0 traverse, 90 fall line (default 30)",
    )
    n = p.add_mutually_exclusive_group(required=True)
    n.add_argument("--turns", type=integer, default=None, help="number of turns (edge changes), 1 to 1000")
    n.add_argument("--duration", type=number, default=None, help="simulated time [s], (0, 3600]")
    _add_control_args(p)
    g = p.add_argument_group("skier")
    g.add_argument("--drag-area", type=number, default=0.5, help="drag area c_d A [m²], 0 to 2 (default 0.5)")
    g.add_argument(
        "--friction", type=number, default=0.05, help="friction coefficient μ, 0 to 1 (default 0.05)"
    )
    g.add_argument("--air-density", type=number, default=1.29, help="air density [kg/m³] (default 1.29)")
    # the yielding law by default: the groove wall whose shear capacity holds the ski is as
    # deep as the snow really yields (the linear law's wall is too shallow on the presets)
    add_snow_args(p, default_law=None)
    p.add_argument(
        "--yield-check",
        action="store_true",
        help="the paper's pressure criterion (elastic max pressure <= p_y) limits the lateral force "
        "too (default: only without a shear capacity; on the presets it forbids every carve)",
    )
    p.add_argument("--no-yield-check", action="store_true", help=argparse.SUPPRESS)  # the old default
    p.add_argument(
        "--response",
        choices=("table", "direct"),
        default="table",
        help="the ski's equilibria: a table built on the fly (default) or one per query",
    )
    p.add_argument(
        "--rate",
        type=number,
        default=50.0,
        help="samples per second of the output [Hz], (0, 10000] (default 50)",
    )
    p.add_argument("--json", action="store_true", help="print the summary and the turns as JSON")
    p.add_argument("--csv", default=None, help="write the samples along time to this CSV file")
    p.add_argument(
        "--out", default=None, help="folder for the figures and report.html (created in an existing one)"
    )
    p.add_argument(
        "--animate", action="store_true", help="with --out: also run.gif, the skier and the edge pressure"
    )
    p.set_defaults(func=cmd_simulate, flags=FLAGS)


#: The flags of each --control: argparse dest -> (flag, default, help). One given with
#: the other control is an error (:func:`_control_values`), not silently ignored; so they
#: default to None on the parser and take these defaults there.
CONTROL_FLAGS: dict[str, dict[str, tuple[str, float, str]]] = {
    "sine": {
        "edging": ("--edging", 45.0, "amplitude A [deg], 0 to 85"),
        "period": ("--period", 4.0, "period P [s] of two turns"),
    },
    "balance": {
        "angulation": ("--angulation", 0.0, "angulation [deg], 0 to 60"),
        "max_edging": ("--max-edging", 75.0, "the most the skier edges [deg], (0, 85]"),
        "switch": ("--switch", 150.0, "traverse angle of the edge change [deg]"),
        "max_turn_duration": (
            "--max-turn-duration",
            30.0,
            "end the run when a turn lasts longer than this [s]",
        ),
    },
}


def _add_control_args(p) -> None:
    """--control and the flags of each control (:data:`CONTROL_FLAGS`)."""
    p.add_argument(
        "--control",
        choices=("sine", "balance"),
        default="sine",
        help="sine: edging φ = A sin(2π t/P); balance: tan(φ − angulation) = L/N, "
        "edge change at the --switch traverse angle (default sine)",
    )
    for control, flags in CONTROL_FLAGS.items():
        for dest, (flag, default, text) in flags.items():
            p.add_argument(
                flag, dest=dest, type=number, default=None, help=f"{control}: {text} (default {default:g})"
            )


def _control_values(args) -> dict[str, float]:
    """The values of the chosen control's flags (their defaults where not given); an
    InputError naming a flag of the other control given with this one."""
    other = "balance" if args.control == "sine" else "sine"
    for dest, (flag, _, _) in CONTROL_FLAGS[other].items():
        if getattr(args, dest) is not None:
            takes = ", ".join(f for f, _, _ in CONTROL_FLAGS[args.control].values())
            raise InputError(
                flag,
                f"applies to --control {other} only; --control {args.control} "
                f"{'(the default) ' if args.control == 'sine' else ''}takes {takes}",
            )
    return {
        dest: default if getattr(args, dest) is None else getattr(args, dest)
        for dest, (_, default, _) in CONTROL_FLAGS[args.control].items()
    }


def _control(args):
    from ..analyses.controls import BalanceEdging, SineEdging

    v = _control_values(args)
    if args.control == "sine":
        return SineEdging(amplitude_deg=v["edging"], period_s=v["period"])
    return BalanceEdging(
        angulation_deg=v["angulation"], switch_traverse_deg=v["switch"], max_edging_deg=v["max_edging"]
    )


def cmd_simulate(args) -> int:
    from ..analyses.simulate import simulate
    from ..model.skier import Skier

    if args.turns is not None and not 1 <= args.turns <= 1000:
        raise InputError("--turns", f"expected 1 to 1000, got {args.turns}")
    check_range("--rate", args.rate, 0.0, 10_000.0, "Hz", lo_open=True)
    csv_path = check_output("--csv", args.csv, inputs=[("SKI", args.ski)], suffixes=(".csv",))
    out = check_output("--out", args.out, inputs=[("SKI", args.ski)], folder=True)
    distinct_outputs(("--csv", csv_path), ("--out", out))
    if args.animate and out is None:
        raise InputError("--animate", "needs --out DIR (the animation is written there as run.gif)")
    skier = Skier(
        mass=args.mass, drag_area=args.drag_area, friction=args.friction, air_density=args.air_density
    )
    control = _control(args)
    # a balance flag; the sine control's turns end with its period
    max_turn_duration = _control_values(args).get(
        "max_turn_duration", CONTROL_FLAGS["balance"]["max_turn_duration"][1]
    )
    ski = resolve_ski(args.ski)
    if args.law is None:
        args.law = "yielding" if (args.snow is not None or args.yield_pressure is not None) else "linear"
    snow = snow_from_args(args)
    n_turns = args.turns if args.turns is not None else 0
    run = simulate(
        ski,
        snow,
        skier,
        slope_deg=args.slope,
        start_speed=args.speed,
        start_heading_deg=args.heading,
        control=control,
        n_turns=args.turns,
        duration=args.duration,
        max_turn_duration=max_turn_duration,
        response=args.response,
        yield_check=_yield_check(args),
        sample_rate=args.rate,
        backend=preferred(n_turns >= 8 or args.response == "direct"),
    )
    if csv_path is not None:
        _write_csv(run, csv_path)
    if out is not None:
        _write_out(run, out, describe_snow(snow))
        if args.animate:
            from ..plotting import animate_run
            from ._common import atomic_path

            with atomic_path(out / "run.gif") as tmp:  # a temporary *.part.gif
                animate_run(run, tmp, fps=8, speedup=1.0)
    if args.json:
        print(json.dumps(_json_safe(run.summary())))
    else:
        _print(run, args, describe_snow(snow))
    if run.status not in _RESULT_STATUS:
        stderr_line(f"skicarve: the run ended early (status {run.status}): {run.message}")
        return EXIT_PARTIAL
    if run.status == 1:
        stderr_line(f"skicarve: {run.message}")
    return 0


def _yield_check(args) -> bool | Literal["auto"]:
    """simulate's yield_check from --yield-check (--no-yield-check: accepted, the default)."""
    if args.yield_check and args.no_yield_check:
        raise InputError("--yield-check", "give --yield-check or --no-yield-check, not both")
    return True if args.yield_check else ("auto" if not args.no_yield_check else False)


def _json_safe(v):
    if isinstance(v, dict):
        return {k: _json_safe(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_json_safe(x) for x in v]
    if hasattr(v, "item"):  # numpy scalars
        v = v.item()
    return json_value(v)


def _write_csv(run, path: Path) -> None:
    from ..analyses.run import RUN_ARRAYS, _column_name

    cols = run.columns()
    header = [_column_name(k, u) for k, u in RUN_ARRAYS.items()]
    rows = [[format_csv(cols[k][i]) for k in RUN_ARRAYS] for i in range(len(run.t))]
    note = None if run.status in _RESULT_STATUS else f"partial: {run.message}"
    write_csv(path, header, rows, comment=note)


def format_csv(v) -> str:
    if hasattr(v, "item"):
        v = v.item()
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, float):
        return "inf" if v == float("inf") else f"{v:.8g}"
    return str(v)


def _print(run, args, snow_text: str) -> None:
    print(
        f"skicarve simulate: {run.ski_name}, {args.mass:g} kg from {args.speed:g} m/s on {args.slope:g}°, "
        f"{snow_text}; {args.control} control"
    )
    d = run.energy_dissipated
    rows = [
        ("status", f"{run.status} ({run.message})"),
        ("turns", str(len(run.turns))),
        ("duration", fmt(run.duration, "s")),
        ("speed start / end", f"{fmt(float(run.speed[0]), 'm/s')} / {fmt(float(run.speed[-1]), 'm/s')}"),
        ("carved share", fmt(100 * run.carved_share, "%", 3)),
        ("potential energy lost", fmt(run.potential_energy_lost, "J")),
        ("kinetic energy gained", fmt(run.kinetic_energy_gained, "J")),
        ("friction / drag / skid", f"{d['friction']:.0f} / {d['drag']:.0f} / {d['skid']:.0f} J"),
        ("energy residual", fmt(run.energy_residual, "J")),
        ("ski equilibria", str(run.n_equilibria)),
    ]
    if run.table_error:
        e = run.table_error
        rows.append(("table error κ / p", f"{e['curvature']:.1e} / {e['pressure']:.1e} (relative)"))
    print_table(rows)
    if run.turns:
        print()
        _print_turns(run.turns)


#: The columns of simulate's turn table: header (with the unit), TurnSummary field, scale
#: to the unit, format.
_TURN_COLUMNS = [
    ("turn", "index", 1, "d"),
    ("t [s]", "t_start", 1, ".2f"),
    ("dur [s]", "duration", 1, ".2f"),
    ("v in [m/s]", "speed_in", 1, ".2f"),
    ("v out [m/s]", "speed_out", 1, ".2f"),
    ("r_min [m]", "min_path_radius", 1, ".2f"),
    ("carved [%]", "carved_share", 100, ".0f"),
    ("φ_max [deg]", "max_edging_deg", 1, ".1f"),
    ("p_el [kPa]", "max_pressure", 1e-3, ".0f"),
    ("E_fric [J]", "energy_friction", 1, ".0f"),
    ("E_drag [J]", "energy_drag", 1, ".0f"),
    ("E_skid [J]", "energy_skid", 1, ".0f"),
]


def _print_turns(turns) -> None:
    """One line per turn, each column right-aligned under its header."""
    widths = [max(len(h), 6) for h, *_ in _TURN_COLUMNS]
    print(" ".join(h.rjust(w) for (h, *_), w in zip(_TURN_COLUMNS, widths, strict=True)))
    for t in turns:
        cells = (format(getattr(t, f) * k, spec) for _, f, k, spec in _TURN_COLUMNS)
        print(" ".join(c.rjust(w) for c, w in zip(cells, widths, strict=True)))


def _write_out(run, out: Path, snow_text: str) -> None:
    """track.png, timeseries.png, pressure.png and report.html (figures embedded)."""
    from ..plotting import _figure, plot_run_pressure, plot_run_timeseries, plot_run_track

    out.mkdir(exist_ok=True)
    figs = {}
    fig = _figure(figsize=(7, 7))
    plot_run_track(run, fig.add_subplot())
    figs["track.png"] = fig
    fig = _figure(figsize=(8, 6.5))
    plot_run_timeseries(run, fig.subplots(3, 1, sharex=True))
    figs["timeseries.png"] = fig
    times = []
    for k in range(min(3, len(run.turns))):
        sel = run.turn == k
        if sel.any():
            times.append(float(run.t[sel][run.total_force[sel].argmax()]))
    if times:
        fig = _figure(figsize=(8, 4.5))
        plot_run_pressure(run, times, fig.add_subplot())
        figs["pressure.png"] = fig
    images = {}
    for name, fig in figs.items():
        save_figure(fig, out / name)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=90)
        images[name] = base64.b64encode(buf.getvalue()).decode("ascii")
    from ._common import atomic_path

    with atomic_path(out / "report.html") as tmp:
        tmp.write_text(_report_html(run, images, snow_text), encoding="utf-8")


def _report_html(run, images: dict, snow_text: str) -> str:
    s = {k: v for k, v in run.summary().items() if k not in ("turns", "table_error")}
    head = "".join(
        f"<tr><th>{html.escape(k)}</th><td>{html.escape(format_value(v))}</td></tr>" for k, v in s.items()
    )
    rows = [t.row() for t in run.turns]
    turns = ""
    if rows:
        turns = "<table><tr>" + "".join(f"<th>{html.escape(k)}</th>" for k in rows[0]) + "</tr>"
        for r in rows:
            turns += (
                "<tr>" + "".join(f"<td>{html.escape(format_value(v))}</td>" for v in r.values()) + "</tr>"
            )
        turns += "</table>"
    imgs = "".join(
        f"<figure><img alt='{html.escape(n)}' src='data:image/png;base64,{b}'><figcaption>{html.escape(n)}"
        "</figcaption></figure>"
        for n, b in images.items()
    )
    title = html.escape(f"skicarve simulate: {run.ski_name} on {run.slope_deg:g}°")
    return (
        "<!doctype html><html><head><meta charset='utf-8'>"
        f"<title>{title}</title><style>body{{font-family:sans-serif;max-width:1100px;margin:auto}}"
        "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:2px 6px;"
        "text-align:right}img{max-width:100%}</style></head><body>"
        f"<h1>{title}</h1><p>{html.escape(snow_text)}. {html.escape(run.message)}.</p>"
        f"<table>{head}</table><h2>Turns</h2>{turns}<h2>Figures</h2>{imgs}"
        "<p>Point-mass skier on a plane slope; the ski is the quasi-static equilibrium of "
        "skicarve's beam-on-snow model at each instant (see the documentation, Simulation).</p>"
        "</body></html>"
    )
