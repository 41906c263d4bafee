"""``skicarve validate``: skicarve against measurements, closed forms and the paper.

A model that is off is a result, not an error: the exit code is 0 whenever the
comparisons ran (a case without a converged solution shows an empty value and the
reason), 2 for bad input.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

from ._common import EXIT_OK, check_output, distinct_outputs, json_value, save_figure, write_dict_rows

FLAGS = {"csv": "--csv", "out": "--out", "table": "--table"}
TABLE_CHOICES = ("all", "measurements", "paper", "torsion")
#: Name of the figure ``--out`` writes.
TORSION_FIGURE = "torsion_sensitivity.png"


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
        "--quick", action="store_true", help="leave out the paper study under the groove law (the slow part)"
    )
    p.set_defaults(func=cmd_validate, flags=FLAGS)


def _num(v: float | None, unit: str) -> str:
    if v is None or not math.isfinite(v):
        return "—"
    text = f"{v:.0f}" if abs(v) >= 1000 else f"{v:.3g}"
    return text if unit == "-" else f"{text} {unit}"


def _ratio(r: float | None) -> str:
    return "—" if r is None else f"{r:.2f}"


def _grid(header: list[str], rows: list[list[str]]) -> list[str]:
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    line = "  ".join(f"{h:<{w}}" for h, w in zip(header, widths, strict=True))
    out = ["  " + line, "  " + "  ".join("-" * w for w in widths)]
    out += ["  " + "  ".join(f"{c:<{w}}" for c, w in zip(r, widths, strict=True)) for r in rows]
    return out


def _measurements(rows) -> list[str]:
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
    lines = _grid(["quantity", "source", "skicarve", "ratio", "comparable"], body)
    lines.append("")
    lines.append("  cases and notes:")
    for i, r in enumerate(rows, 1):
        lines.append(f"  [{i}] {r.name}: {r.assumptions}" + (f"; {r.note}." if r.note else "."))
    lines.append("")
    lines.append("  sources:")
    for s in dict.fromkeys(r.source for r in rows):
        lines.append(f"  - {s}")
    return lines


def _paper(rows) -> list[str]:
    # one study per snow: its label is what follows paper_objective_ in its objective row
    labels = [r.name.removeprefix("paper_objective_") for r in rows if r.name.startswith("paper_objective_")]
    quantities: dict[str, dict] = {}
    notes = []
    for r in rows:
        label = next(lb for lb in labels if r.name.endswith("_" + lb))
        q = quantities.setdefault(r.quantity, {"paper": r.source_value, "unit": r.unit})
        q[label] = r.skicarve_value
        if r.name.startswith("paper_objective_"):
            notes.append(f"  {label}: {r.assumptions}; {r.note}.")
    body = [
        [q, _num(d["paper"], d["unit"]), *(_num(d.get(lb), d["unit"]) for lb in labels)]
        for q, d in quantities.items()
    ]
    return [*_grid(["figure", "paper", *labels], body), "", *notes]


def _torsion(rows) -> list[str]:
    body = [
        [r.quantity, f"{100 * r.skicarve_value:+.1f} %" if r.skicarve_value is not None else "—", r.note]
        for r in rows
    ]
    lines = _grid(["case", "change of r", "local sensitivity"], body)
    if rows:
        lines += ["", f"  {rows[0].assumptions}; the paper: {rows[0].source_text}."]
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
    for name in tables:
        print(f"{TABLES[name]}:")
        for line in show[name]([r for r in rows if r.table == name]):
            print(line)
        print()
    extra = " (--quick: without the groove-law paper study)" if args.quick else ""
    took = _took(time.perf_counter() - t0, res.compile_seconds)
    print(f"{len(res.rows)} comparisons {took}{extra}; docs/validation.md explains them")
    if csv_path is not None:
        print(f"rows written to {csv_path}")
    if figure is not None:
        print(f"figure written to {figure}")
    return EXIT_OK
