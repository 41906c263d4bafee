"""``skicarve ski new | show | convert``: ski files from catalogue numbers, their derived
numbers, and TOML <-> CSV stations.

The command line takes catalogue units (length in cm, widths, camber and rises in mm,
radius in m, mass in kg, EI and GJ in N m²); the files and the library are SI.
"""

from __future__ import annotations

import json
from pathlib import Path

from .._errors import InputError, short
from ..model.catalogue import FLEX_SHAPES, catalogue_ski, describe
from ..model.ski import Ski
from ._common import (
    atomic_path,
    check_output,
    check_range,
    distinct_outputs,
    fmt,
    integer,
    json_value,
    number,
    print_table,
)
from ._snow_ski import resolve_ski

FIGURES = (".png", ".pdf", ".svg")
SKI_FILES = (".toml", ".csv")

#: Library argument names and the flags that set them (for messages).
FLAGS = {
    "length": "--length",
    "tip_width": "--widths",
    "waist_width": "--widths",
    "tail_width": "--widths",
    "sidecut_radius": "--radius",
    "camber_height": "--camber",
    "camber": "--camber",
    "tip_rise": "--tip-rise",
    "tail_rise": "--tail-rise",
    "mass": "--mass",
    "EI_points": "--ei",
    "EI": "--ei",
    "GJ_points": "--gj",
    "GJ": "--gj",
    "GJ_ratio": "--gj-ratio",
    "x (ski length)": "--length",
    "half_width": "--widths",
    "name": "--name",
}


def register(sub) -> None:
    sk = sub.add_parser("ski", help="ski files: new (from catalogue numbers), show, convert")
    ss = sk.add_subparsers(dest="ski_command", parser_class=type(sk), metavar="{new,show,convert}")
    sk.set_defaults(func=lambda args: _no_subcommand(sk))
    _register_new(ss)
    _register_show(ss)
    _register_convert(ss)


def _no_subcommand(p) -> int:
    p.print_help()
    return 2


# ------------------------------------------------------------------------ new
#: The defaults of ``ski new``'s --length [cm] and --widths [mm].
DEFAULT_LENGTH_CM, DEFAULT_WIDTHS_MM = 170.0, "110/66/100"


def _default_radius_range() -> str:
    """The sidecut radii the defaults of --length and --widths allow, as the error of
    :func:`skicarve.model.catalogue.layout` states them (``4.63 to 18.5 m``)."""
    from ..model.catalogue import sidecut_radius_range
    from ..model.geometry import sidecut_depth

    tip, waist, tail = (1e-3 * float(w) for w in DEFAULT_WIDTHS_MM.split("/"))
    lo, hi = sidecut_radius_range(1e-2 * DEFAULT_LENGTH_CM, float(sidecut_depth(waist, tip, tail)))
    return f"{lo:.3g} to {hi:.3g} m"


def _register_new(ss) -> None:
    p = ss.add_parser("new", help="a ski file from catalogue numbers")
    p.add_argument("out", metavar="OUT", help="ski file to write (.toml; .csv writes the stations alone)")
    p.add_argument("--name", default=None, help="the ski's name (default: OUT's stem)")
    g = p.add_argument_group("planform and camber (catalogue units)")
    g.add_argument(
        "--length",
        type=number,
        default=DEFAULT_LENGTH_CM,
        help=f"projected length [cm], 50 to 350 (default {DEFAULT_LENGTH_CM:g})",
    )
    g.add_argument(
        "--widths",
        default=DEFAULT_WIDTHS_MM,
        metavar="TIP/WAIST/TAIL",
        help=f"full widths [mm], each 20 to 250, waist the narrowest (default {DEFAULT_WIDTHS_MM})",
    )
    g.add_argument(
        "--radius",
        type=number,
        default=15.0,
        help=f"sidecut radius R [m], 1 to 1000 (default 15), with its contact length sqrt(8 D R) "
        f"from half the length up to the length: {_default_radius_range()} at the default length "
        "and widths",
    )
    g.add_argument(
        "--camber", type=number, default=4.0, help="camber height under the foot [mm], -50 to 50 (default 4)"
    )
    g.add_argument("--tip-rise", type=number, default=30.0, help="tip rise [mm], 0 to 200 (default 30)")
    g.add_argument("--tail-rise", type=number, default=12.0, help="tail rise [mm], 0 to 200 (default 12)")
    g.add_argument(
        "--mount-offset",
        type=number,
        default=0.0,
        help="waist ahead of the mounting point [mm], -300 to 300 (default 0)",
    )
    g.add_argument(
        "--mass", type=number, default=2.5, help="mass of one ski with binding [kg], 0.3 to 10 (default 2.5)"
    )
    f = p.add_argument_group("flex: a named shape, adjusted, or EI measured at a few points")
    f.add_argument(
        "--flex",
        choices=tuple(FLEX_SHAPES),
        default="medium",
        help="named flex shape (our choices, see skicarve.model.catalogue.FLEX_SHAPES; default medium)",
    )
    f.add_argument("--ei-max", type=number, default=None, help="EI under the binding [N m²], 10 to 1e5")
    f.add_argument("--ei-end-ratio", type=number, default=None, help="EI at the ends / EI max, 0.01 to 1")
    f.add_argument("--ei-decay", type=number, default=None, help="exponent of the EI decay, 0.1 to 10")
    f.add_argument(
        "--ei",
        default=None,
        metavar="X:EI,...",
        help="EI [N m²] at positions x [m] from the mounting point (at least 2; replaces --flex)",
    )
    f.add_argument(
        "--gj-ratio", type=number, default=1.2, help="GJ / EI, 0.05 to 20 (default 1.2, the paper's)"
    )
    f.add_argument(
        "--gj", default=None, metavar="X:GJ,...", help="GJ [N m²] at positions x [m] (replaces --gj-ratio)"
    )
    p.add_argument(
        "--stations", type=integer, default=121,
        help="evenly spaced stations from tail to tip, 5 to 5000 (default 121); the contact points, the "
        "waist, the mounting point and any --ei/--gj points are added where they fall between",
    )  # fmt: skip
    p.add_argument("--plot", default=None, help="figure of planform, camber, EI and GJ (.png/.pdf/.svg)")
    p.add_argument("--json", action="store_true", help="print the derived numbers as one JSON object")
    p.set_defaults(func=cmd_new, flags=FLAGS)


def parse_widths(text: str) -> tuple[float, float, float]:
    """``TIP/WAIST/TAIL`` in mm -> (S, W, T) in m."""
    parts = text.split("/")
    if len(parts) != 3:
        raise InputError("--widths", f"expected TIP/WAIST/TAIL in mm, e.g. 110/66/100, got {short(text, 40)}")
    vals = []
    for part, what in zip(parts, ("tip", "waist", "tail"), strict=True):
        try:
            v = float(part)
        except ValueError:
            raise InputError("--widths", f"{what} width is not a number: {short(part, 20)}") from None
        check_range("--widths", v, 20.0, 250.0, f"mm ({what} width)")
        vals.append(v / 1e3)
    S, W, T = vals
    if not (W < S and W < T):
        raise InputError("--widths", f"the waist ({W * 1e3:g} mm) must be narrower than tip and tail")
    return S, W, T


def parse_points(flag: str, text: str | None, lo: float, hi: float) -> list[tuple[float, float]] | None:
    """``X:V,X:V,...`` (x [m], value [N m²]) -> pairs; None passes."""
    if text is None:
        return None
    pts = []
    for item in text.split(","):
        a, sep, b = item.partition(":")
        try:
            x, v = float(a), float(b)
        except ValueError:
            raise InputError(flag, f"expected X:VALUE pairs (x in m, N m²), got {short(item, 30)}") from None
        if not sep:
            raise InputError(flag, f"expected X:VALUE pairs (x in m, N m²), got {short(item, 30)}")
        check_range(flag, x, -2.0, 2.0, "m (position)")
        check_range(flag, v, lo, hi, "N m²")
        pts.append((x, v))
    if len(pts) < 2:
        raise InputError(flag, f"give at least 2 points X:VALUE, got {len(pts)}")
    xs = sorted(p[0] for p in pts)
    if any(b <= a for a, b in zip(xs, xs[1:], strict=False)):
        raise InputError(flag, "the positions x must be distinct")
    return pts


def catalogue_params(args) -> dict:
    """The parameters of :func:`catalogue_ski` (SI) from the ``ski new`` options, each
    range-checked and named by its flag."""
    check_range("--length", args.length, 50.0, 350.0, "cm")
    S, W, T = parse_widths(args.widths)
    check_range("--radius", args.radius, 1.0, 1000.0, "m")
    check_range("--camber", args.camber, -50.0, 50.0, "mm")
    check_range("--tip-rise", args.tip_rise, 0.0, 200.0, "mm")
    check_range("--tail-rise", args.tail_rise, 0.0, 200.0, "mm")
    check_range("--mount-offset", args.mount_offset, -300.0, 300.0, "mm")
    check_range("--mass", args.mass, 0.3, 10.0, "kg")
    check_range("--ei-max", args.ei_max, 10.0, 1e5, "N m²")
    check_range("--ei-end-ratio", args.ei_end_ratio, 0.01, 1.0)
    check_range("--ei-decay", args.ei_decay, 0.1, 10.0)
    check_range("--gj-ratio", args.gj_ratio, 0.05, 20.0)
    if not 5 <= args.stations <= 5000:
        raise InputError("--stations", f"expected 5 to 5000, got {args.stations}")
    ei_points = parse_points("--ei", args.ei, 1.0, 1e5)
    if ei_points is not None and any(v is not None for v in (args.ei_max, args.ei_end_ratio, args.ei_decay)):
        raise InputError(
            "--ei", "give EI either at points (--ei) or as a shape (--flex, --ei-max, ...), not both"
        )
    flex = dict(FLEX_SHAPES[args.flex])
    for key, val in (
        ("EI_max", args.ei_max),
        ("EI_end_ratio", args.ei_end_ratio),
        ("EI_decay_exponent", args.ei_decay),
    ):
        if val is not None:
            flex[key] = val
    return dict(
        length=args.length / 100.0,
        tip_width=S,
        waist_width=W,
        tail_width=T,
        sidecut_radius=args.radius,
        camber_height=args.camber / 1e3,
        tip_rise=args.tip_rise / 1e3,
        tail_rise=args.tail_rise / 1e3,
        mount_offset=args.mount_offset / 1e3,
        mass=args.mass,
        GJ_ratio=args.gj_ratio,
        EI_points=ei_points,
        GJ_points=parse_points("--gj", args.gj, 1.0, 1e5),
        n_stations=args.stations,
        **flex,
    )


def _notes(args) -> str:
    words = [
        f"length {args.length:g} cm",
        f"widths {args.widths} mm",
        f"R {args.radius:g} m",
        f"camber {args.camber:g} mm",
        f"tip/tail rise {args.tip_rise:g}/{args.tail_rise:g} mm",
        f"mass {args.mass:g} kg",
    ]
    words.append(f"EI at points {args.ei}" if args.ei else f"flex {args.flex}")
    words.append(f"GJ at points {args.gj}" if args.gj else f"GJ/EI {args.gj_ratio:g}")
    return "skicarve ski new: " + ", ".join(words)


def cmd_new(args) -> int:
    out = _required(check_output("OUT", args.out, suffixes=SKI_FILES))
    plot = check_output("--plot", args.plot, suffixes=FIGURES)
    distinct_outputs(("OUT", out), ("--plot", plot))
    params = catalogue_params(args)
    name = args.name if args.name is not None else out.stem
    ski = catalogue_ski(**params, name=name, notes=_notes(args))
    write_ski(ski, out)
    extra = ski.x.size - args.stations
    more = " and the mounting point"
    if args.ei or args.gj:
        more = ", the mounting point and the --ei/--gj points"
    added = (
        f" ({args.stations} evenly spaced, plus {extra} where the contact points, the waist{more}"
        " fall between them)"
        if extra
        else ""
    )
    title = f"skicarve ski new: {ski.name}, {ski.x.size} stations{added}, written to {out.resolve()}"
    _report(ski, args, title)
    if plot:
        _plot(ski, plot, args)
    return 0


def _required(path: Path | None) -> Path:
    if path is None:  # a positional argument: argparse gives a string
        raise InputError("OUT", "give a file name")
    return path


def write_ski(ski: Ski, out: Path) -> None:
    """TOML (with [stations]) or, for a .csv name, the stations alone; atomically."""
    from ..io.ski_files import save_ski, save_stations_csv

    with atomic_path(out) as tmp:
        (save_stations_csv if out.suffix.lower() == ".csv" else save_ski)(ski, tmp)


# ----------------------------------------------------------------------- show
def _register_show(ss) -> None:
    p = ss.add_parser("show", help="a ski's derived numbers (L, D, R, mass, EI) and plots")
    p.add_argument("ski", metavar="SKI", help="ski file (.toml, or .csv of stations) or a built-in name")
    p.add_argument(
        "--mass", type=number, default=None, help="mass [kg] for a CSV without line_density, (0, 20]"
    )
    p.add_argument("--plot", default=None, help="figure of planform, camber, EI and GJ (.png/.pdf/.svg)")
    p.add_argument("--json", action="store_true", help="print one JSON object (SI units)")
    p.set_defaults(func=cmd_show, flags={"mass": "--mass", "ski": "SKI"})


def read_ski(spec: str, mass: float | None = None, flag: str = "SKI") -> Ski:
    """A built-in name, a ski TOML file, or a CSV file of stations (``mass`` [kg] when it
    has no line_density): :func:`resolve_ski`, which every command's SKI reads, with --mass."""
    if Path(spec).suffix.lower() == ".csv":
        check_range("--mass", mass, 0.0, 20.0, "kg", lo_open=True)
    elif mass is not None:
        raise InputError("--mass", "is for a CSV file of stations; a ski file carries its mass")
    return resolve_ski(spec, flag, mass)


def cmd_show(args) -> int:
    plot = check_output("--plot", args.plot, inputs=[("SKI", args.ski)], suffixes=FIGURES)
    ski = read_ski(args.ski, args.mass)
    _report(ski, args, f"skicarve ski show: {ski.name}")
    if plot:
        _plot(ski, plot, args)
    return 0


def _balance_point(x: float) -> str:
    """The balance point's place from the mounting point, with its side (x > 0: tipwards)."""
    if abs(x) < 5e-5:
        return "at the mounting point"
    side = "ahead of the mounting point (tipwards)" if x > 0 else "behind the mounting point (tailwards)"
    return f"{fmt(abs(x) * 1e3, 'mm')} {side}"


def show_rows(ski: Ski) -> list[tuple[str, str]]:
    """The derived numbers of :func:`describe` in catalogue units."""
    d = describe(ski)
    return [
        ("length l", fmt(d["length_m"] * 100, "cm")),
        ("contact length L", fmt(d["contact_length_m"] * 100, "cm")),
        (
            "widths tip/waist/tail",
            " / ".join(f"{d[k + '_width_m'] * 1e3:.1f}" for k in ("shovel", "waist", "tail")) + " mm",
        ),
        ("side cut D", fmt(d["side_cut_m"] * 1e3, "mm")),
        ("sidecut radius R (L²/8D)", fmt(d["sidecut_radius_m"], "m")),
        ("sidecut radius, exact circle", fmt(d["sidecut_radius_exact_m"], "m")),
        ("camber height", fmt(d["camber_height_m"] * 1e3, "mm")),
        ("tip / tail rise", f"{d['tip_rise_m'] * 1e3:.4g} / {d['tail_rise_m'] * 1e3:.4g} mm"),
        ("running surface A", fmt(d["running_surface_area_m2"] * 1e4, "cm²")),
        ("mass", fmt(d["mass_kg"], "kg")),
        ("balance point", _balance_point(d["balance_point_m"])),
        ("swing weight (about it)", fmt(d["swing_weight_kgm2"], "kg m²")),
        ("EI mean / max", f"{d['EI_mean_Nm2']:.4g} / {d['EI_max_Nm2']:.4g} N m²"),
        ("GJ mean / max", f"{d['GJ_mean_Nm2']:.4g} / {d['GJ_max_Nm2']:.4g} N m²"),
        ("stations", f"{d['stations']}"),
    ]


def _report(ski: Ski, args, title: str) -> None:
    if getattr(args, "json", False):
        print(json.dumps({"name": ski.name, **{k: json_value(v) for k, v in describe(ski).items()}}))
        return
    print(title)
    print_table(show_rows(ski))


def _plot(ski: Ski, plot: Path, args) -> None:
    from ..plotting import ski_figure
    from ._common import save_figure

    save_figure(ski_figure(ski), plot)
    if not getattr(args, "json", False):
        print(f"  figure written to {plot.resolve()}")


# -------------------------------------------------------------------- convert
def _register_convert(ss) -> None:
    p = ss.add_parser("convert", help="a ski file between TOML and CSV stations")
    p.add_argument("ski", metavar="IN", help="ski file (.toml or .csv of stations) or a built-in name")
    p.add_argument("out", metavar="OUT", help="file to write: .toml (with [stations]) or .csv (the stations)")
    p.add_argument(
        "--name", default=None, help="name for the TOML (default: the ski's, or IN's stem for a CSV)"
    )
    p.add_argument(
        "--mass", type=number, default=None, help="mass [kg] for a CSV without line_density, (0, 20]"
    )
    p.set_defaults(func=cmd_convert, flags={"mass": "--mass", "ski": "IN", "name": "--name"})


def cmd_convert(args) -> int:
    out = _required(check_output("OUT", args.out, inputs=[("IN", args.ski)], suffixes=SKI_FILES))
    ski = read_ski(args.ski, args.mass, "IN")
    if args.name is not None:
        ski = ski.replace(name=args.name)
    write_ski(ski, out)
    lost = (
        " (a CSV holds the stations only: name and notes are not kept)"
        if out.suffix.lower() == ".csv"
        else ""
    )
    print(f"skicarve ski convert: {ski.name}, {ski.x.size} stations, written to {out.resolve()}{lost}")
    return 0
