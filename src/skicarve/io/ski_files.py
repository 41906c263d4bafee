"""Ski files: TOML with ``[stations]`` or a CSV file of stations (the format is in the
README); :func:`load_ski` reads them, :func:`save_ski` writes the TOML."""

from __future__ import annotations

import csv
import io
import sys
from pathlib import Path

from .._errors import (
    InputError,
    check_finite_range,
    check_keys,
    check_string,
    clip,
    number_array,
    read_text,
    short,
    toml_float,
)
from ..model.ski import _REQUIRED, PROFILE_FIELDS, Ski

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


#: Top-level keys of a ski file.
SKI_KEYS = ("name", "notes", "mass", "stations")


def _read_csv_stations(path: Path) -> dict[str, list[float]]:
    text = read_text(path, "stations", what="CSV file of stations")
    shown = short(str(path), 60)
    try:
        reader = csv.DictReader(io.StringIO(text, newline=""))
        if reader.fieldnames is None:
            raise InputError("stations", f"CSV file {shown} is empty")
        cols: dict[str, list[float]] = {str(name).strip(): [] for name in reader.fieldnames}
        for lineno, row in enumerate(reader, start=2):
            for key, val in row.items():
                if key is None:
                    raise InputError("stations", f"{shown}:{lineno}: more values than header names")
                if val is None:  # the row ends before this column
                    raise InputError(
                        f"stations.{clip(key.strip(), 30)}",
                        f"{shown}:{lineno}: no value (fewer values than header names)",
                    )
                try:
                    cols[key.strip()].append(float(val))
                except ValueError:
                    raise InputError(
                        f"stations.{clip(key.strip(), 30)}",
                        f"{shown}:{lineno}: not a number: {short(val, 30)}",
                    ) from None
    except csv.Error as exc:
        raise InputError("stations", f"{shown} is not a valid CSV file: {exc}") from None
    return cols


def read_toml(path, field: str) -> dict:
    """The parsed TOML file at ``path``; a missing, unreadable, binary or invalid file
    is an InputError naming ``field``."""
    text = read_text(path, field, what="TOML file")
    try:
        return tomllib.loads(text, parse_float=toml_float(field, text, clip(Path(path).name, 60)))
    except tomllib.TOMLDecodeError as exc:
        raise InputError(field, f"not valid TOML ({clip(str(path), 60)}): {exc}") from None


def load_stations_csv(path, *, name: str | None = None, mass: float | None = None) -> Ski:
    """Read a ski from a CSV file of stations alone (the header names the columns of
    ``[stations]``); ``mass`` [kg] replaces a missing ``line_density`` column, and the
    name defaults to the file's stem.

    Examples
    --------
    >>> import skicarve as sc
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "stations.csv"
    >>> _ = save_stations_csv(sc.builtin_ski("B"), path)
    >>> print(f"{load_stations_csv(path).sidecut_radius:.1f} m")
    20.9 m
    """
    path = Path(path)
    doc: dict = {"name": path.stem if name is None else name, "stations": _read_csv_stations(path)}
    if mass is not None:
        doc["mass"] = mass
    return _ski_from_doc(doc, path)


def save_stations_csv(ski: Ski, path) -> Path:
    """Write the stations of ``ski`` as CSV (one column per array of ``[stations]``,
    every float with ``repr``, so it reads back to the same arrays); returns the path."""
    path = Path(path)
    names = [n for n in ("x",) + PROFILE_FIELDS if getattr(ski, n) is not None]
    cols = [getattr(ski, n) for n in names]
    buf = io.StringIO(newline="")
    wr = csv.writer(buf, lineterminator="\n")
    wr.writerow(names)
    for i in range(ski.x.size):
        wr.writerow([repr(float(c[i])) for c in cols])
    path.write_text(buf.getvalue(), encoding="utf-8", newline="")
    return path


def load_ski(path) -> Ski:
    """Read a ski from a TOML file (see the README for the format).

    ``[stations]`` holds the arrays; alternatively ``stations = "file.csv"`` names
    a CSV file (relative to the TOML file) whose header uses the same names.  A
    top-level ``mass = <kg>`` may replace ``line_density``; the mass is then
    spread in proportion to ``2 w d`` (uniformly when there is no thickness).

    Types are strict: numbers must be numbers (not booleans or strings), ``name``
    and ``notes`` strings, and an unknown key is an error that suggests the
    nearest known one.

    Examples
    --------
    >>> import skicarve as sc
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "my_ski.toml"
    >>> _ = sc.save_ski(sc.builtin_ski("A"), path)
    >>> ski = sc.load_ski(path)
    >>> print(f"{ski.name}: R = {ski.sidecut_radius:.1f} m")
    ski A (reconstruction): R = 15.8 m
    """
    path = Path(path)
    doc = read_toml(path, "ski")
    check_keys("", doc, SKI_KEYS)
    st = doc.get("stations")
    if isinstance(st, str):
        doc = {**doc, "stations": _read_csv_stations(path.parent / st)}
    return _ski_from_doc(doc, path)


def _ski_from_doc(doc: dict, path: Path) -> Ski:
    """The ski of a parsed ski file (its stations a table already)."""
    st = doc.get("stations")
    if not isinstance(st, dict):
        raise InputError(
            "stations",
            "missing: give a [stations] table or a CSV file name"
            if st is None
            else f"expected a table or a CSV file name, got {short(st, 40)}",
        )
    check_keys("stations", st, ("x",) + PROFILE_FIELDS)
    for name in _REQUIRED:
        if name not in st:
            raise InputError(name, "is required in [stations]")
    arrays = {k: number_array(k, v) for k, v in st.items()}
    name = check_string("name", doc["name"]) if "name" in doc else path.stem
    notes = check_string("notes", doc["notes"]) if "notes" in doc else ""
    kw = {k: arrays[k] for k in ("x", "half_width", "camber", "EI", "GJ")}
    if "line_density" in arrays:
        if "mass" in doc:
            raise InputError("mass", "give either mass or stations.line_density, not both")
        return Ski(
            **kw,
            line_density=arrays["line_density"],
            thickness=arrays.get("thickness"),
            name=name,
            notes=notes,
        )
    if "mass" not in doc:
        raise InputError("line_density", "is required in [stations] (or give a top-level mass)")
    mass = check_finite_range("mass", doc["mass"], 0.0, 1e9, "kg", lo_open=True)
    return Ski.from_mass(**kw, mass=mass, thickness=arrays.get("thickness"), name=name, notes=notes)


def save_ski(ski: Ski, path) -> Path:
    """Write ``ski`` as TOML in the format read by :func:`load_ski`; returns the path.

    Every float is written with ``repr``, so the file reads back to the same arrays.
    """
    path = Path(path)
    lines = [f"name = {_toml_str(ski.name)}"]
    if ski.notes:
        lines.append(f"notes = {_toml_str(ski.notes)}")
    lines.append("")
    lines.append("[stations]")
    for name in ("x",) + PROFILE_FIELDS:
        arr = getattr(ski, name)
        if arr is None:
            continue
        lines.append(f"{name} = [" + ", ".join(repr(float(v)) for v in arr) + "]")
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _toml_str(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
