"""Reading three-point bending tests from CSV (the columns of :data:`CSV_COLUMNS`)."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from .._errors import InputError, read_text, short

#: Columns of a bending-test CSV file: x [m] and the deflections [m] under F1 and F2.
CSV_COLUMNS = ("x_m", "deflection_F1_m", "deflection_F2_m")


def read_bending_csv(path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x, δ(F1), δ(F2) [m] from a CSV with the columns of :data:`CSV_COLUMNS`."""
    p = Path(path)
    text = read_text(path, "CSV", what="CSV file")
    try:
        rows = list(csv.DictReader(io.StringIO(text, newline="")))
    except csv.Error as exc:
        raise InputError("CSV", f"{short(p.name, 60)} is not a valid CSV file: {exc}") from None
    if not rows:
        raise InputError("CSV", f"{p.name} has no data rows")
    missing = [c for c in CSV_COLUMNS if c not in rows[0]]
    if missing:
        raise InputError(
            "CSV", f"missing column(s) {', '.join(missing)}; expected the header {','.join(CSV_COLUMNS)}"
        )
    out = []
    for c in CSV_COLUMNS:
        try:
            out.append(np.array([float(r[c]) for r in rows]))
        except (TypeError, ValueError):
            raise InputError(c, f"non-numeric value in {short(p.name, 60)}") from None
    return out[0], out[1], out[2]
