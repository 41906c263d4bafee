"""Plain-text and HTML tables of a result's ``summary()`` (for ``table()`` and notebooks).

Under every layer, with :mod:`skicarve._errors`: it knows no skicarve type.
"""

from __future__ import annotations

import html
import math
from collections.abc import Mapping


def format_value(v: object) -> str:
    """A summary value as text: floats to 4 significant digits, None as a dash."""
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        return f"{v:.4g}"
    return str(v)


def text_table(rows: Mapping[str, object], title: str = "") -> str:
    """``rows`` as an aligned two-column table, one ``name  value`` line each."""
    width = max((len(k) for k in rows), default=0)
    lines = [title] if title else []
    lines += [f"{k:<{width}}  {format_value(v)}" for k, v in rows.items()]
    return "\n".join(lines)


def html_table(rows: Mapping[str, object], title: str = "") -> str:
    """``rows`` as an HTML table (the ``_repr_html_`` of a result in a notebook)."""
    cap = f"<caption>{html.escape(title)}</caption>" if title else ""
    body = "".join(
        f"<tr><th style='text-align:left'>{html.escape(k)}</th>"
        f"<td style='text-align:right'>{html.escape(format_value(v))}</td></tr>"
        for k, v in rows.items()
    )
    return f"<table>{cap}{body}</table>"
