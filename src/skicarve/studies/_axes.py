"""The axes of a study: their names and ranges, and the reading of each axis's values
(numbers, spans, built-in skis or ski files, snow presets or tables, catalogue skis).

Each function raises an :class:`~skicarve.InputError` naming the field
(``axes.mass[2]``, ``axes."ski.EI_max"``) and the expected form; :func:`parse_axis` turns
one entry of a study's ``[axes]`` table into an :class:`Axis` (and its skis or snows).
"""

from __future__ import annotations

import inspect
import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .._errors import InputError, check_keys, check_string, short
from ..builtin import BUILTIN_SKIS, builtin_ski
from ..io.ski_files import load_ski, load_stations_csv
from ..model.catalogue import catalogue_ski
from ..model.ski import Ski
from ..model.snow import SNOW_PRESETS, SnowLaw, make_snow, snow_preset

#: Largest study run without ``force`` (``--force``); at 2-20 ms per turn, 3-30 min on one core.
MAX_CELLS = 100_000
#: Largest study even with ``force``.
MAX_CELLS_FORCED = 100_000_000

#: The numeric axes of each computation: name → (lo, hi, lo_open, units, long name, default).
#: The ranges are those of the library functions (carved_turn, equilibrium, carving_limit).
_NUM = {
    "mass": (0.0, 300.0, True, "kg", "skier mass", None),
    "slope_deg": (0.0, 60.0, False, "degree", "slope inclination", None),
    "angulation_deg": (0.0, 60.0, False, "degree", "angulation", 0.0),
    "speed": (0.0, 60.0, True, "m s-1", "speed", None),
    "traverse_deg": (0.0, 180.0, False, "degree", "traverse angle (0 across the slope, 90 fall line)", None),
    "Fz": (0.0, 1e5, False, "N", "vertical force on the ski", None),
    "edging_angle_deg": (-89.0, 89.0, False, "degree", "edging angle", None),
    "My": (-1e4, 1e4, False, "N m", "pitching moment", 0.0),
}
#: The axes of each computation (besides ``ski`` and ``snow``), and the inner (warm-start)
#: axes in order of preference: each task computes lines along the first of these that is a
#: dimension.
AXES: dict[str, tuple[str, ...]] = {
    "turn": ("mass", "slope_deg", "angulation_deg", "speed", "traverse_deg"),
    "equilibrium": ("Fz", "edging_angle_deg", "My"),
    "limit": ("mass", "slope_deg", "angulation_deg", "traverse_deg"),
}
INNER: dict[str, tuple[str, ...]] = {
    "turn": ("traverse_deg", "speed", "mass", "slope_deg", "angulation_deg"),
    "equilibrium": ("edging_angle_deg", "Fz", "My"),
    "limit": ("traverse_deg", "mass", "slope_deg", "angulation_deg"),
}
#: Catalogue parameters a study may sweep or set (the keywords of catalogue_ski).
CATALOGUE_PARAMS: tuple[str, ...] = tuple(
    p for p in inspect.signature(catalogue_ski).parameters if p not in ("name", "cls")
)
SNOW_KEYS = ("preset", "k", "yield_pressure", "law")
RANGE_FORM = "a number, a non-empty list of numbers, or a table {start, stop, num} or {start, stop, step}"


@dataclass(frozen=True)
class Axis:
    """One axis of a study: its name, its values (numbers, or labels for ``ski`` and
    ``snow``), whether it was a scalar (a scalar coordinate, not a dimension), its units
    and meaning."""

    name: str
    values: tuple
    scalar: bool
    units: str = ""
    long_name: str = ""


def _field(name: str) -> str:
    return f"axes.{name}" if name.isidentifier() else f'axes."{name}"'


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _numbers(field: str, spec, *, integer: bool = False) -> tuple[list[float], bool]:
    """The values of a numeric axis and whether it is a scalar."""
    if _is_number(spec):
        return [spec], True
    if isinstance(spec, list):
        if not spec:
            raise InputError(field, f"is empty; expected {RANGE_FORM}")
        for i, v in enumerate(spec):
            if not _is_number(v):
                raise InputError(f"{field}[{i}]", f"expected a number, got {short(v, 30)}")
        return list(spec), False
    if isinstance(spec, Mapping):
        return _span(field, spec), False
    raise InputError(field, f"expected {RANGE_FORM}, got {short(spec, 40)}")


def _span(field: str, spec: Mapping) -> list[float]:
    """{start, stop, num} (num ≥ 1 values, both ends included) or {start, stop, step}
    (a step that divides stop - start)."""
    check_keys(field, dict(spec), ("start", "stop", "num", "step"), required=("start", "stop"))
    if ("num" in spec) == ("step" in spec):
        raise InputError(field, "give exactly one of num and step (with start and stop)")
    a, b = spec["start"], spec["stop"]
    for k in ("start", "stop"):
        if not _is_number(spec[k]) or not math.isfinite(spec[k]):
            raise InputError(f"{field}.{k}", f"expected a finite number, got {short(spec[k], 30)}")
    if b < a:
        raise InputError(f"{field}.stop", f"must be >= start ({a:g}), got {b:g}")
    if "num" in spec:
        n = spec["num"]
        if not isinstance(n, int) or isinstance(n, bool) or n < 1:
            raise InputError(f"{field}.num", f"expected an integer >= 1, got {short(n, 30)}")
        if n > MAX_CELLS_FORCED:
            raise InputError(f"{field}.num", f"expected at most {MAX_CELLS_FORCED:,}, got {n:,}")
        if n == 1:
            if a != b:
                raise InputError(f"{field}.num", "1 value needs start == stop")
            return [float(a)]
        return [a + (b - a) * i / (n - 1) for i in range(n)]
    step = spec["step"]
    if not _is_number(step) or not math.isfinite(step) or step <= 0:
        raise InputError(f"{field}.step", f"expected a number > 0, got {short(step, 30)}")
    nf = (b - a) / step
    if nf + 1 > MAX_CELLS_FORCED:
        raise InputError(f"{field}.step", f"gives {nf + 1:,.0f} values, more than {MAX_CELLS_FORCED:,}")
    n = round(nf)
    if abs(nf - n) > 1e-9 * max(1.0, nf):
        raise InputError(f"{field}.step", f"{step:g} does not divide stop - start = {b - a:g}")
    return [a + (b - a) * i / n for i in range(n + 1)] if n else [float(a)]


def _check_range(field: str, values: Sequence[float], name: str) -> tuple[float, ...]:
    lo, hi, lo_open, units, _, _ = _NUM[name]
    out = []
    for i, v in enumerate(values):
        v = float(v)
        bad = (not math.isfinite(v)) or (v <= lo if lo_open else v < lo) or v > hi
        if bad:
            rng = f"{'(' if lo_open else '['}{lo:g}, {hi:g}] {units}"
            where = field if len(values) == 1 else f"{field}[{i}]"
            raise InputError(where, f"expected values in {rng}, got {v:g}")
        out.append(v)
    return tuple(out)


def _strings(field: str, spec) -> tuple[list, bool]:
    if isinstance(spec, (str, Mapping)):
        return [spec], True
    if isinstance(spec, list):
        if not spec:
            raise InputError(field, "is empty; expected a name or a non-empty list of names")
        return list(spec), False
    raise InputError(field, f"expected a name or a list of names, got {short(spec, 40)}")


def _resolve_ski(field: str, spec, base: Path | None) -> Ski:
    name = check_string(field, spec)
    if name in BUILTIN_SKIS:
        return builtin_ski(name)
    p = Path(name)
    if p.suffix.lower() not in (".toml", ".csv"):
        raise InputError(
            field,
            f"{short(name, 60)} is neither a built-in ski ({', '.join(BUILTIN_SKIS)}) "
            "nor a .toml or .csv ski file",
        )
    if not p.is_absolute() and base is not None:
        p = base / p
    if not p.is_file():
        raise InputError(field, f"no such ski file: {short(str(p), 80)}")
    try:
        # the file kinds of every command's SKI (a CSV of stations with its line_density)
        return load_stations_csv(p) if p.suffix.lower() == ".csv" else load_ski(p)
    except InputError as exc:
        raise InputError(field, f"{short(name, 40)}: {exc.field}: {exc.detail}") from None


def _snow(field: str, spec) -> tuple[SnowLaw, str]:
    """A snow law and its label from a preset name or a table."""
    if isinstance(spec, str):
        if spec.strip().lower().replace(" ", "-").replace("_", "-") not in SNOW_PRESETS:
            raise InputError(
                field,
                f"unknown snow {short(spec, 30)}; expected one of {', '.join(SNOW_PRESETS)} "
                "or a table {preset, k, yield_pressure, law}",
            )
        return snow_preset(spec), spec
    if not isinstance(spec, Mapping):
        raise InputError(field, f"expected a preset name or a table, got {short(spec, 40)}")
    tab = dict(spec)
    check_keys(field, tab, SNOW_KEYS)
    law = tab.get("law", "linear")
    for k in ("k", "yield_pressure"):
        if k in tab and not _is_number(tab[k]):
            raise InputError(f"{field}.{k}", f"expected a number, got {short(tab[k], 30)}")
    try:
        if "preset" in tab:
            snow = snow_preset(
                check_string(f"{field}.preset", tab["preset"]),
                law=law,
                k=tab.get("k"),
                yield_pressure=tab.get("yield_pressure"),
            )
        else:
            if "k" not in tab:
                raise InputError(f"{field}.k", "is required without a preset (N/m3)")
            snow = make_snow(law, k=float(tab["k"]), yield_pressure=tab.get("yield_pressure"))
    except InputError as exc:
        raise InputError(f"{field}.{exc.field}", exc.detail) from None
    parts = [tab["preset"]] if "preset" in tab else []
    parts += [f"{k}={tab[k]:g}" for k in ("k", "yield_pressure") if k in tab]
    if law != "linear":
        parts.append(str(law))
    return snow, ", ".join(parts)


def _catalogue_skis(cat_axes: list[Axis], base: dict[str, Any]) -> list[Ski]:
    """The catalogue skis of the product of the ``ski.*`` axes (C order)."""
    skis = []
    for combo in itertools.product(*(a.values for a in cat_axes)):
        kw = dict(base)
        for a, v in zip(cat_axes, combo, strict=True):
            kw[a.name[4:]] = int(v) if a.name == "ski.n_stations" else v
        label = ", ".join(f"{a.name[4:]}={v:g}" for a, v in zip(cat_axes, combo, strict=True))
        try:
            skis.append(catalogue_ski(name=f"catalogue ski ({label})", **kw))
        except InputError as exc:
            which = f"ski.{exc.field}"
            where = _field(which) if any(a.name == which for a in cat_axes) else f"catalogue.{exc.field}"
            raise InputError(where, f"{exc.detail} (at {label})") from None
    return skis


def parse_axis(name: str, spec, base: Path | None) -> tuple[Axis, list[Ski], list[SnowLaw]]:
    """One entry ``name = spec`` of a study's ``[axes]`` table: its :class:`Axis`, and the
    skis (for ``ski``) or snows (for ``snow``) it names; catalogue skis (``ski.*`` axes) are
    built later, from the product of those axes (:func:`_catalogue_skis`). ``base`` is the
    folder relative ski files are read from."""
    field = _field(name)
    skis: list[Ski] = []
    snows: list[SnowLaw] = []
    if name == "ski":
        vals, scalar = _strings(field, spec)
        for i, v in enumerate(vals):
            skis.append(_resolve_ski(field if scalar else f"{field}[{i}]", v, base))
        axis = Axis("ski", tuple(vals), scalar, "", "ski (built-in name or file)")
    elif name == "snow":
        vals, scalar = _strings(field, spec)
        labels = []
        for i, v in enumerate(vals):
            snow, label = _snow(field if scalar else f"{field}[{i}]", v)
            snows.append(snow)
            labels.append(label)
        if len(set(labels)) != len(labels):
            raise InputError(field, "has the same snow twice")
        axis = Axis("snow", tuple(labels), scalar, "", "snow")
    elif name.startswith("ski."):
        param = name[4:]
        vals, scalar = _numbers(field, spec)
        if param == "n_stations" and not all(float(v).is_integer() for v in vals):
            raise InputError(field, "expected integers")
        axis = Axis(name, tuple(float(v) for v in vals), scalar, "", f"catalogue ski: {param}")
    else:
        vals, scalar = _numbers(field, spec)
        _, _, _, units, long_name, _ = _NUM[name]
        axis = Axis(name, _check_range(field, vals, name), scalar, units, long_name)
    if not axis.scalar and len(set(axis.values)) != len(axis.values):
        raise InputError(field, "has a value twice")
    return axis, skis, snows
