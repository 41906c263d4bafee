"""``skicarve validate``: skicarve against measurements, closed forms and the paper.

A model that is off is a result, not an error: the exit code is 0 whenever the
comparisons ran (a case without a converged solution shows an empty value and the
reason), 2 for bad input.
"""

from __future__ import annotations

import json
import math
import shutil
import textwrap
import time
from collections.abc import Sequence
from pathlib import Path

from ._common import EXIT_OK, check_output, distinct_outputs, json_value, save_figure, write_dict_rows

FLAGS = {"csv": "--csv", "out": "--out", "table": "--table"}
TABLE_CHOICES = ("all", "measurements", "paper", "torsion")
#: Name of the figure ``--out`` writes.
TORSION_FIGURE = "torsion_sensitivity.png"
#: The tables fit the terminal, at least MIN_WIDTH and at most MAX_WIDTH characters wide
#: (100 when stdout is not a terminal); ``--wide`` (and ``--json``, ``--csv``) keep every
#: text on one line.
MIN_WIDTH, MAX_WIDTH, PIPE_WIDTH = 60, 120, 100
#: The narrowest a wrapped text column becomes before the table is split into column
#: groups (the first column repeated in each).
MIN_TEXT_WIDTH = 20
INDENT = "  "
SEP = "  "


def register(sub) -> None:
    p = sub.add_parser(
        "validate",
        help="rerun skicarve's comparisons with measurements, Howe's limit and the paper",
        description="Rerun every comparison of skicarve with published measurements, Howe's "
        "rigid limit and the paper's surviving figures, and print the tables (source value, "
        "skicarve value, ratio, how comparable). Exit 0 also where the model is off.",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object (every row, every field)")
    p.add_argument("--csv", default=None, metavar="FILE", help="also write every row to a CSV file")
    p.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help=f"write the torsion figure ({TORSION_FIGURE}) into this folder (created in an existing parent)",
    )
    p.add_argument("--table", choices=TABLE_CHOICES, default="all", help="print one table only (default all)")
    p.add_argument(
        "--quick",
        action="store_true",
        help="leave out the paper study under the groove law (about 0.3 s of CPU with the compiled kernels)",
    )
    p.add_argument(
        "--wide",
        action="store_true",
        help=f"print every text on one line (default: the tables fit the terminal, {MIN_WIDTH} to "
        f"{MAX_WIDTH} characters, long texts wrapped)",
    )
    p.set_defaults(func=cmd_validate, flags=FLAGS)


def _num(v: float | None, unit: str) -> str:
    if v is None or not math.isfinite(v):
        return "—"
    text = f"{v:.0f}" if abs(v) >= 1000 else f"{v:.3g}"
    return text if unit == "-" else f"{text} {unit}"


def _ratio(r: float | None) -> str:
    return "—" if r is None else f"{r:.2f}"


def table_width(wide: bool = False) -> int | None:
    """Characters per line of the tables: the terminal's (``COLUMNS`` if set), clamped to
    [MIN_WIDTH, MAX_WIDTH], PIPE_WIDTH when stdout is not a terminal; None (no limit)
    with ``--wide``."""
    if wide:
        return None
    columns = shutil.get_terminal_size((PIPE_WIDTH, 24)).columns
    return max(MIN_WIDTH, min(columns, MAX_WIDTH))


def _fair_share(natural: list[int], floor: list[int], space: int) -> list[int]:
    """Widths for the wrapped columns within ``space``: from their floors, the rest shared in
    proportion to their natural widths, none wider than its natural width."""
    out = list(floor)
    left = space - sum(floor)
    open_ = [i for i in range(len(natural)) if natural[i] > out[i]]
    while left > 0 and open_:
        total = sum(natural[i] for i in open_)
        given = 0
        for i in open_:
            extra = min(natural[i] - out[i], max(1, left * natural[i] // total), left - given)
            out[i] += extra
            given += extra
        left -= given
        open_ = [i for i in open_ if natural[i] > out[i]]
    return out


def _widths(natural: list[int], cols: list[int], wrap: set[int], width: int | None) -> list[int] | None:
    """The widths of columns ``cols`` within ``width`` (wrapping those in ``wrap``), or None
    when they do not fit even wrapped to MIN_TEXT_WIDTH."""
    widths = [natural[c] for c in cols]
    if width is None:
        return widths
    room = width - len(INDENT) - len(SEP) * (len(cols) - 1)
    fixed = sum(w for c, w in zip(cols, widths, strict=True) if c not in wrap)
    flex = [i for i, c in enumerate(cols) if c in wrap]
    if fixed + sum(widths[i] for i in flex) <= room:
        return widths
    floor = [min(widths[i], MIN_TEXT_WIDTH) for i in flex]
    if fixed + sum(floor) > room:
        return None
    for i, w in zip(flex, _fair_share([widths[i] for i in flex], floor, room - fixed), strict=True):
        widths[i] = w
    return widths


def _groups(natural: list[int], wrap: set[int], width: int | None) -> list[tuple[list[int], list[int]]]:
    """The columns in groups that fit ``width`` (the first column in each), with widths."""
    n = len(natural)
    whole = _widths(natural, list(range(n)), wrap, width)
    if whole is not None:
        return [(list(range(n)), whole)]
    groups, cols = [], [0]
    for c in range(1, n):
        if len(cols) > 1 and _widths(natural, [*cols, c], wrap, width) is None:
            groups.append(cols)
            cols = [0]
        cols.append(c)
    groups.append(cols)
    # a single column wider than the line still gets a group of its own
    return [(g, _widths(natural, g, wrap, width) or [natural[c] for c in g]) for g in groups]


def _cell_lines(text: str, w: int) -> list[str]:
    """A cell as lines of at most ``w`` characters: its own line breaks kept, a long text
    wrapped with its continuation lines indented by two."""
    if len(text) <= w and "\n" not in text:
        return [text]
    return [
        ln
        for part in text.split("\n")
        for ln in (textwrap.wrap(part, w, subsequent_indent="  ", break_on_hyphens=False) or [""])
    ]


def _block(cells: Sequence[str], widths: list[int]) -> list[str]:
    """One row of cells, each wrapped to its width, as lines."""
    parts = [_cell_lines(c, w) for c, w in zip(cells, widths, strict=True)]
    height = max(map(len, parts))
    return [
        (
            INDENT
            + SEP.join(f"{(p[k] if k < len(p) else ''):<{w}}" for p, w in zip(parts, widths, strict=True))
        ).rstrip()
        for k in range(height)
    ]


def _grid(
    header: list[str], rows: list[list[str]], width: int | None = None, wrap: Sequence[int] = ()
) -> list[str]:
    """A text table: columns padded, those in ``wrap`` wrapped to fit ``width`` characters
    (None: no limit); split into groups of columns (the first in each) when even wrapped
    they do not fit. A header may hold line breaks ("\\n")."""
    wrap_set = set(wrap)
    natural = [
        max(*(len(x) for x in h.split("\n")), *(len(r[i]) for r in rows), 1) for i, h in enumerate(header)
    ]
    out: list[str] = []
    for g, (cols, widths) in enumerate(_groups(natural, wrap_set, width)):
        if g:
            out.append("")
        out += _block([header[c] for c in cols], widths)
        out.append(INDENT + SEP.join("-" * w for w in widths))
        for r in rows:
            out += _block([r[c] for c in cols], widths)
    return out


def _prose(text: str, width: int | None, hang: int = 4) -> list[str]:
    """A note as lines: wrapped to ``width`` with a hanging indent (one line when None)."""
    if width is None:
        return [INDENT + text]
    return textwrap.wrap(
        text, width, initial_indent=INDENT, subsequent_indent=INDENT + " " * hang, break_on_hyphens=False
    )


def _measurements(rows, width: int | None = None) -> list[str]:
    body = [
        [
            f"[{i}] {r.quantity}",
            r.source_text if r.source_value is None else _num(r.source_value, r.unit),
            _num(r.skicarve_value, r.unit),
            _ratio(r.ratio),
            r.comparability,
        ]
        for i, r in enumerate(rows, 1)
    ]
    lines = _grid(["quantity", "source", "skicarve", "ratio", "comparable"], body, width, wrap=(0, 1))
    lines.append("")
    lines.append("  cases and notes:")
    for i, r in enumerate(rows, 1):
        lines += _prose(f"[{i}] {r.name}: {r.assumptions}" + (f"; {r.note}." if r.note else "."), width)
    lines.append("")
    lines.append("  sources:")
    for s in dict.fromkeys(r.source for r in rows):
        lines += _prose(f"- {s}", width, hang=2)
    return lines


def _paper(rows, width: int | None = None) -> list[str]:
    # one study per snow: its label is what follows paper_objective_ in its objective row
    labels = [r.name.removeprefix("paper_objective_") for r in rows if r.name.startswith("paper_objective_")]
    quantities: dict[str, dict] = {}
    notes = []
    for r in rows:
        label = next(lb for lb in labels if r.name.endswith("_" + lb))
        q = quantities.setdefault(r.quantity, {"paper": r.source_value, "unit": r.unit})
        q[label] = r.skicarve_value
        if r.name.startswith("paper_objective_"):
            notes += _prose(f"{label}: {r.assumptions}; {r.note}.", width)
    body = [
        [q, _num(d["paper"], d["unit"]), *(_num(d.get(lb), d["unit"]) for lb in labels)]
        for q, d in quantities.items()
    ]
    # "linear_very-hard" as two header lines, "linear" over "very-hard", unless --wide
    heads = labels if width is None else [lb.replace("_", "\n", 1) for lb in labels]
    return [*_grid(["figure", "paper", *heads], body, width, wrap=(0,)), "", *notes]


def _torsion(rows, width: int | None = None) -> list[str]:
    body = [
        [r.quantity, f"{100 * r.skicarve_value:+.1f} %" if r.skicarve_value is not None else "—", r.note]
        for r in rows
    ]
    lines = _grid(["case", "change of r", "local sensitivity"], body, width, wrap=(0, 2))
    if rows:
        lines += ["", *_prose(f"{rows[0].assumptions}; the paper: {rows[0].source_text}.", width)]
    return lines


def _took(seconds: float, compile_seconds: float | None) -> str:
    """The command's wall time, and how much of it numba spent compiling the kernels."""
    text = f"in {seconds:.1f} s"
    if compile_seconds is not None and compile_seconds >= 0.05:
        text += f", {compile_seconds:.1f} s of it compiling the kernels (the first run after installing)"
    return text


def cmd_validate(args) -> int:
    t0 = time.perf_counter()  # the command's wall time: imports and compilation included
    from ..validation import TABLES, validate

    csv_path = check_output("--csv", args.csv, suffixes=(".csv",))
    out = check_output("--out", args.out, folder=True)
    distinct_outputs(("--csv", csv_path), ("--out", out / TORSION_FIGURE if out else None))
    res = validate(quick=args.quick)
    tables = list(TABLES) if args.table == "all" else [args.table]
    rows = [r for r in res.rows if r.table in tables]
    if csv_path is not None:
        write_dict_rows(csv_path, [r.record() for r in rows], empty_header=("table", "name"))
    figure = None
    if out is not None and res.torsion is not None:
        import matplotlib

        matplotlib.use("Agg")  # files only: the CLI chooses the backend, the library never does
        from ..plotting import torsion_figure

        out.mkdir(exist_ok=True)
        figure = Path(out) / TORSION_FIGURE
        save_figure(torsion_figure(res.torsion), figure)
    if args.json:
        doc: dict[str, object] = {
            "seconds": time.perf_counter() - t0,
            "compile_seconds": res.compile_seconds,
            "quick": bool(args.quick),
            "rows": [{k: json_value(v) for k, v in r.record().items()} for r in rows],
        }
        if figure is not None:
            doc["figure"] = str(figure)
        print(json.dumps(doc, ensure_ascii=False))
        return EXIT_OK
    show = {"measurements": _measurements, "paper": _paper, "torsion": _torsion}
    width = table_width(args.wide)
    for name in tables:
        title = f"{TABLES[name]}:"
        print(title if width is None else textwrap.fill(title, width, break_on_hyphens=False))
        for line in show[name]([r for r in rows if r.table == name], width):
            print(line)
        print()
    extra = " (--quick: without the groove-law paper study)" if args.quick else ""
    took = _took(time.perf_counter() - t0, res.compile_seconds)
    summary = f"{len(res.rows)} comparisons {took}{extra}; docs/validation.md explains them"
    print(summary if width is None else textwrap.fill(summary, width, break_on_hyphens=False))
    if csv_path is not None:
        print(f"rows written to {csv_path}")
    if figure is not None:
        print(f"figure written to {figure}")
    return EXIT_OK
