"""Reading skis from files: TOML with ``[stations]`` or a CSV file of stations
(the format is in the README; :meth:`skicarve.Ski.to_toml` writes it)."""

from __future__ import annotations

import csv
import sys
from pathlib import Path

from .._errors import InputError
from ..model.ski import _REQUIRED, PROFILE_FIELDS, Ski

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def _read_csv_stations(path: Path) -> dict[str, list[float]]:
    if not path.is_file():
        raise InputError("stations", f"CSV file not found: {path}")
    with path.open(newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        if reader.fieldnames is None:
            raise InputError("stations", f"CSV file {path} is empty")
        cols: dict[str, list[float]] = {name.strip(): [] for name in reader.fieldnames}
        for lineno, row in enumerate(reader, start=2):
            for key, val in row.items():
                if key is None:
                    raise InputError("stations", f"{path}:{lineno}: more values than header names")
                try:
                    cols[key.strip()].append(float(val))
                except (TypeError, ValueError):
                    raise InputError(key.strip(), f"{path}:{lineno}: not a number: {val!r}") from None
    return cols


def read_toml(path, field: str) -> dict:
    """The parsed TOML file at ``path``; a missing or unreadable file is an InputError
    naming ``field``."""
    path = Path(path)
    if not path.is_file():
        raise InputError(field, f"no such file: {path}")
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(field, f"not valid TOML ({path}): {exc}") from None


def load_ski(path) -> Ski:
    """Read a ski from a TOML file (see the README for the format).

    ``[stations]`` holds the arrays; alternatively ``stations = "file.csv"`` names
    a CSV file (relative to the TOML file) whose header uses the same names.  A
    top-level ``mass = <kg>`` may replace ``line_density``; the mass is then
    spread in proportion to ``2 w d`` (uniformly when there is no thickness).

    Examples
    --------
    >>> import skicarve as sc
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "my_ski.toml"
    >>> _ = sc.builtin_ski("A").to_toml(path)
    >>> ski = sc.load_ski(path)
    >>> print(f"{ski.name}: R = {ski.sidecut_radius:.1f} m")
    ski A (reconstruction): R = 15.8 m
    """
    path = Path(path)
    doc = read_toml(path, "ski")
    st = doc.get("stations")
    if isinstance(st, str):
        st = _read_csv_stations(path.parent / st)
    if not isinstance(st, dict):
        raise InputError("stations", "missing: give a [stations] table or a CSV file name")
    unknown = set(st) - set(("x",) + PROFILE_FIELDS)
    if unknown:
        raise InputError("stations", f"unknown column(s) {sorted(unknown)}; expected "
                                     f"{', '.join(('x',) + PROFILE_FIELDS)}")
    for name in _REQUIRED:
        if name not in st:
            raise InputError(name, "is required in [stations]")
    name = str(doc.get("name", path.stem))
    notes = str(doc.get("notes", ""))
    kw = {k: st[k] for k in ("x", "half_width", "camber", "EI", "GJ")}
    if "line_density" in st:
        if "mass" in doc:
            raise InputError("mass", "give either mass or stations.line_density, not both")
        return Ski(**kw, line_density=st["line_density"], thickness=st.get("thickness"),
                   name=name, notes=notes)
    if "mass" not in doc:
        raise InputError("line_density", "is required in [stations] (or give a top-level mass)")
    return Ski.from_mass(**kw, mass=doc["mass"], thickness=st.get("thickness"), name=name,
                         notes=notes)
