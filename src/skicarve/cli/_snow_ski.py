"""The ski argument and the snow options, shared by the commands."""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path

from .._errors import InputError, bound, short
from ..builtin import BUILTIN_SKIS, builtin_ski
from ..io.ski_files import load_ski, load_stations_csv
from ..model.constants import DEFAULT_SNOW_STIFFNESS
from ..model.groove import GrooveSnow
from ..model.shear import SHEAR_STRENGTH_RANGE
from ..model.ski import Ski
from ..model.snow import K_RANGE, SNOW_PRESETS, SnowLaw, make_snow, snow_preset
from ._common import check_range, number

#: Range of --yield-pressure [kPa] (the library's (0, 1e9] Pa).
YIELD_KPA = (0.0, 1e6)
#: Range of --shear-strength [kPa] (the library's (0, 1e7] Pa).
SHEAR_KPA = (SHEAR_STRENGTH_RANGE[0] / 1e3, SHEAR_STRENGTH_RANGE[1] / 1e3)


def check_input_file(flag: str, spec: str | os.PathLike) -> Path:
    """An existing, readable regular file, else InputError naming ``flag`` and what is wrong."""
    text = os.fspath(spec)
    if not text.strip():
        raise InputError(flag, "empty path; give a file name")
    p = Path(text)
    if not p.exists():
        raise InputError(flag, f"no such file: {short(text, 80)}")
    if p.is_dir():
        raise InputError(flag, f"{short(text, 80)} is a folder, not a file")
    if not p.is_file():
        raise InputError(flag, f"{short(text, 80)} is not a regular file")
    if not os.access(p, os.R_OK):
        raise InputError(flag, f"{short(text, 80)} is not readable (permission denied)")
    return p


def resolve_ski(spec: str, flag: str = "SKI", mass: float | None = None) -> Ski:
    """A built-in ski name, a ski TOML file or a CSV file of stations (the file kinds of
    ``skicarve ski show``; ``mass`` [kg] for a CSV without a line_density column)."""
    if spec in BUILTIN_SKIS:
        return builtin_ski(spec)
    p = Path(spec)
    csv = p.suffix.lower() == ".csv"
    if spec.strip() and not csv and p.suffix.lower() != ".toml" and not p.exists():
        raise InputError(
            flag,
            f"{short(spec, 60)} is neither a built-in ski ({', '.join(BUILTIN_SKIS)}) "
            "nor a .toml or .csv ski file",
        )
    path = check_input_file(flag, spec)
    try:
        return load_stations_csv(path, mass=mass) if csv else load_ski(path)
    except InputError as exc:
        if csv and exc.field == "line_density":
            raise InputError(
                flag,
                f"{short(spec, 60)} has no line_density column: add one, give the mass "
                "(skicarve ski convert IN.csv OUT.toml --mass KG) or use a ski TOML file",
            ) from None
        if csv and exc.field == "mass":  # --mass of ski show/convert
            raise InputError("--mass", f"{short(spec, 60)} has a line_density column: {exc.detail}") from None
        if spec in str(exc) or str(path) in str(exc):
            raise  # the CSV reader's messages name the file and line
        # a field of the file (``name``, ``EI``, ...): say which file it is in
        name = spec if len(spec) <= 60 else short(spec, 60)
        raise InputError(f"{name}: {exc.field}", exc.detail) from None


def add_ski_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "ski",
        metavar="SKI",
        help=f"ski file (.toml, or .csv of stations) or a built-in name ({', '.join(BUILTIN_SKIS)})",
    )


def add_snow_args(
    p: argparse.ArgumentParser,
    *,
    default_k: str = f"{DEFAULT_SNOW_STIFFNESS:g}",
    default_law: str | None = "linear",
) -> None:
    """--snow PRESET, --k, --yield-pressure, --shear-strength, --unloading-stiffness, --law."""
    g = p.add_argument_group("snow")
    g.add_argument(
        "--snow",
        default=None,
        metavar="PRESET",
        help=f"named snow with k and yield pressure: {', '.join(SNOW_PRESETS)}",
    )
    g.add_argument(
        "--k",
        type=number,
        default=None,
        help=f"snow stiffness [N/m³], {bound(K_RANGE[0])} to {bound(K_RANGE[1])} (default: the "
        f"preset's, else {default_k})",
    )
    g.add_argument(
        "--yield-pressure",
        type=number,
        default=None,
        metavar="KPA",
        help="yield pressure of the snow [kPa], in (0, 1e6] (default: the preset's; none without a preset)",
    )
    g.add_argument(
        "--shear-strength",
        type=number,
        default=None,
        metavar="KPA",
        help=f"failure shear stress S_f of the snow [kPa], in (0, {SHEAR_KPA[1]:g}], for the lateral "
        "(shear) skid criterion: the groove wall holds S_f x its area (default: the preset's; "
        "none without a preset)",
    )
    g.add_argument(
        "--unloading-stiffness",
        type=number,
        default=None,
        metavar="N/M3",
        help="groove law: unloading stiffness k_u [N/m³] in [k, 1e6 k], or inf (no spring-back); "
        "default 10 k",
    )
    g.add_argument(
        "--law",
        choices=("linear", "yielding", "groove"),
        default=default_law,
        help="snow law: linear (with the yield check), yielding, p = min(k e, p_y), "
        "or groove, the snow remembers the stations ahead (default "
        + (default_law or "yielding with --snow or --yield-pressure, else linear")
        + ")",
    )


def snow_from_args(args, default_k: float = DEFAULT_SNOW_STIFFNESS) -> SnowLaw:
    """The snow law named by the --snow/--k/--yield-pressure/--law options."""
    check_range("--k", args.k, *K_RANGE, "N/m³")
    check_range("--yield-pressure", args.yield_pressure, *YIELD_KPA, "kPa", lo_open=True)
    py = None if args.yield_pressure is None else args.yield_pressure * 1e3
    ss = getattr(args, "shear_strength", None)
    check_range("--shear-strength", ss, *SHEAR_KPA, "kPa", lo_open=True)
    tau = None if ss is None else ss * 1e3
    if args.law == "groove" or getattr(args, "unloading_stiffness", None) is not None:
        return _groove_from_args(args, py, default_k, tau)
    if args.snow is not None:
        return snow_preset(args.snow, law=args.law, k=args.k, yield_pressure=py, shear_strength=tau)
    if args.law == "yielding" and py is None:
        raise InputError("--yield-pressure", "the yielding law needs --yield-pressure (kPa) or --snow")
    return make_snow(
        args.law, k=default_k if args.k is None else args.k, yield_pressure=py, shear_strength=tau
    )


def _groove_from_args(args, py, default_k, tau=None) -> SnowLaw:
    """GrooveSnow from --law groove, --unloading-stiffness and the other snow options."""
    if args.law != "groove":
        raise InputError("--unloading-stiffness", "is an option of --law groove")
    k = args.k
    if args.snow is not None:
        preset = snow_preset(args.snow, k=args.k, yield_pressure=py, shear_strength=tau)
        k, py, tau = preset.k, preset.yield_pressure, preset.shear_strength
    k = default_k if k is None else k
    # its messages: SNOW_FLAGS
    return GrooveSnow(k, args.unloading_stiffness, yield_pressure=py, shear_strength=tau)


def describe_snow(snow: SnowLaw) -> str:
    txt = f"k = {snow.k:.3g} N/m³"
    if snow.yield_pressure is not None:
        txt += f", p_y = {snow.yield_pressure / 1e3:.0f} kPa"
    if snow.shear_strength is not None:
        txt += f", S_f = {snow.shear_strength / 1e3:.0f} kPa"
    if isinstance(snow, GrooveSnow):
        ku = "inf (no spring-back)" if math.isinf(snow.ku) else f"{snow.unloading_ratio:.3g} k"
        txt += f" (GrooveSnow, unloading stiffness k_u = {ku})"
    elif type(snow).__name__ != "LinearSnow":
        txt += f" ({type(snow).__name__})"
    return txt


def verdict_rows(res) -> list[tuple[str, str]]:
    """The carve-or-skid rows of an Equilibrium or a Turn: the shear criterion's numbers
    (with a shear strength) and the verdict (with a yield pressure or a shear strength)."""
    eq = getattr(res, "equilibrium", res)
    rows = []
    if eq.yield_pressure is not None and eq.elastic_max_pressure > eq.max_pressure * (1 + 1e-9):
        # a law that caps the pressure (yielding): the criterion compares the elastic peak
        rows.append(
            (
                "elastic max pressure k e",
                f"{eq.elastic_max_pressure / 1e3:.0f} kPa (the pressure criterion's)",
            )
        )
    if eq.shear_capacity is not None:
        rows += [
            ("lateral force to hold", f"{abs(res.lateral_force):.0f} N"),
            ("groove wall area", f"{eq.groove_wall_area * 1e4:.3g} cm²"),
            ("shear capacity", f"{eq.shear_capacity:.0f} N (S_f = {eq.shear_strength / 1e3:.0f} kPa)"),
            ("shear margin L/C", f"{res.shear_margin:.3f}"),
        ]
    if eq.yield_pressure is None and eq.shear_strength is None:
        return rows
    return rows + [("verdict", res.verdict())]


#: Library argument names and the flags that set them (for messages).
SNOW_FLAGS = {
    "k": "--k",
    "yield_pressure": "--yield-pressure",
    "shear_strength": "--shear-strength",
    "snow": "--snow",
    "law": "--law",
    "unloading_stiffness": "--unloading-stiffness",
    "ski": "SKI",
}
