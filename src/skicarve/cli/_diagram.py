"""``skicarve diagram``: the carving diagram (max pressure over speed and traverse angle,
:func:`skicarve.carving_diagram`) as a figure and optionally a CSV grid."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from .._errors import InputError, Interrupted
from ..analyses.groove_balance import REINTEGRATED, REINTEGRATION_WARN
from ..analyses.skid import CANNOT_TELL, SKID_NAMES
from ._common import (
    EXIT_INTERRUPTED,
    UNDERSCORE,
    add_force_arg,
    add_progress_args,
    check_cells,
    check_output,
    distinct_outputs,
    fmt_num,
    parse_span,
    plain_float,
    plain_int,
    progress,
    save_figure,
    sigint_ignored,
    stderr_line,
    write_csv,
)
from ._skier import FLAGS, _add_skier_args, _check_skier, _prefer_kernels, ready_kernels
from ._snow_ski import add_snow_args, describe_snow, resolve_ski, snow_from_args

if TYPE_CHECKING:
    from ..analyses.diagram import CarvingDiagram


def register_diagram(sub) -> None:
    dg = sub.add_parser("diagram", help="carving diagram: max pressure over speed and traverse angle")
    _add_skier_args(
        dg,
        speed=False,
        traverse="0:180:5",
        traverse_help="traverse angles START:STOP:STEP [deg], within 0 to 180 (default %(default)s)",
    )
    dg.add_argument(
        "--speeds",
        default=None,
        metavar="START:STOP:N",
        help="N speeds from START to STOP [m/s], 0 < START < STOP <= 60, N 2 to 1000 "
        "(default 40 from 1 m/s to 5%% past the skiing-equation limit)",
    )
    add_snow_args(dg)
    dg.add_argument("--out", default="diagram.png", help="figure file, .png/.pdf/.svg (default %(default)s)")
    dg.add_argument("--csv", default=None, help="also write the grid as CSV (one row per cell)")
    add_progress_args(dg)
    add_force_arg(dg)
    dg.set_defaults(func=cmd_diagram, flags=FLAGS)


def parse_speeds(text: str) -> list[float]:
    """``start:stop:n`` [m/s], n >= 2 points."""
    parts = text.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        a, b, n = plain_float(parts[0]), plain_float(parts[1]), plain_int(parts[2])
    except ValueError:
        why = f"; {UNDERSCORE}" if "_" in text else ""
        raise InputError(
            "--speeds", f"expected START:STOP:N in m/s (N an integer), got {text[:40]!r}{why}"
        ) from None
    if not (math.isfinite(a) and math.isfinite(b) and 0 < a < b <= 60 and 2 <= n <= 1000):
        raise InputError(
            "--speeds", f"expected 0 < START < STOP <= 60 m/s and N in [2, 1000], got {text[:40]!r}"
        )
    return [a + (b - a) * i / (n - 1) for i in range(n)]


_STATUS = {0: "carved", 1: "no carved turn (skiing equation)", 2: "no equilibrium"}


def _diagram_csv(path, diag, comment=None) -> None:
    rows = []
    for i, b in enumerate(diag.traverse_deg):
        for j, v in enumerate(diag.speed):
            p = diag.max_pressure[i, j]
            sm = np.nan if diag.shear_margin is None else diag.shear_margin[i, j]
            code = -1 if diag.skid_status is None else int(diag.skid_status[i, j])
            rows.append(
                [
                    fmt_num(b),
                    f"{v:.4g}",
                    "" if not math.isfinite(p) else f"{p / 1e3:.2f}",
                    "" if math.isnan(sm) else f"{sm:.4f}",
                    _STATUS[int(diag.status[i, j])],
                    SKID_NAMES.get(code, "cannot tell") if code >= 0 else "",
                ]
            )
    write_csv(
        path,
        ["traverse_deg", "speed_m_s", "max_pressure_kPa", "shear_margin", "status", "verdict"],
        rows,
        comment=comment,
    )


def _diagram_figure(diag, path, note: str | None = None) -> None:
    from ..plotting import diagram_figure

    fig = diagram_figure(diag)
    if note:
        ax = fig.axes[0]
        ax.set_title(ax.get_title() + f" ({note})", fontsize=10)
    save_figure(fig, path)


def cmd_diagram(args) -> int:
    from ..analyses.limits import carving_diagram

    speeds, angles, n_v = _diagram_grid(args)
    inputs = [("SKI", args.ski)]
    out = check_output("--out", args.out, inputs=inputs, suffixes=(".png", ".pdf", ".svg"))
    csv_path = check_output("--csv", args.csv, inputs=inputs, suffixes=(".csv",))
    distinct_outputs(("--out", out), ("--csv", csv_path))
    ski = resolve_ski(args.ski)
    snow = snow_from_args(args)
    backend = _prefer_kernels(len(angles) * n_v)
    ready_kernels(backend)  # (before the diagram's clock; one line when that waits)
    try:
        diag = carving_diagram(
            ski,
            snow,
            mass=args.mass,
            slope_deg=args.slope,
            speeds=speeds,
            traverse_deg=angles,
            angulation_deg=args.angulation,
            progress=progress(args, "traverse angles"),
            n_elements=args.n_elements,
            backend=backend,
        )
    except Interrupted as exc:
        where = _keep_partial_diagram(exc, out, csv_path)
        stderr_line(f"skicarve: interrupted after {exc.done} of {exc.total} traverse angles; {where}")
        return EXIT_INTERRUPTED
    _diagram_figure(diag, out)
    if csv_path:
        _diagram_csv(csv_path, diag)
    print(f"skicarve diagram: {ski.name}, {args.mass:g} kg, slope {args.slope:g}°, {describe_snow(snow)}")
    for line in _diagram_summary(diag, snow):
        print(line)
    print(f"  written to {out.resolve()}" + (f" and {csv_path.resolve()}" if csv_path else ""))
    warning = balance_warning(diag, args.n_elements)
    if warning is not None:
        stderr_line(warning)
    return 0


def balance_warning(diag: CarvingDiagram, n_elements: int) -> str | None:
    """One stderr line when carved cells of ``diag`` miss their load by more than
    :data:`~skicarve.analyses.groove_balance.REINTEGRATION_WARN` with the law re-integrated
    independently (the groove law without spring-back: ``diag.reintegrated_miss``): how
    many, the first one's angle, speed and miss; None when none does (or the law does not
    compute it)."""
    miss = diag.reintegrated_miss
    if miss is None:
        return None
    bad = np.abs(np.where(np.isfinite(miss), miss, 0.0)) > REINTEGRATION_WARN
    if not bad.any():
        return None
    i, j = np.argwhere(bad)[0]
    m = float(miss[i, j])
    return (
        f"skicarve: warning: {bad.sum()} of {np.isfinite(miss).sum()} carved cells (first at "
        f"{diag.traverse_deg[i]:g}°, {diag.speed[j]:.3g} m/s): {REINTEGRATED} carries {abs(m):.1%} "
        f"{'less' if m < 0 else 'more'} than the load (Fz + the ski's weight); use more elements "
        f"(--n-elements, now {n_elements})"
    )


def _diagram_grid(args) -> tuple[list[float] | None, list[float], int]:
    """The checked skier flags and grid of ``skicarve diagram``: the speeds (None for the
    default), the traverse angles and the number of speeds."""
    from ..analyses.limits import DIAGRAM_SPEEDS

    _check_skier(args)
    speeds = None if args.speeds is None else parse_speeds(args.speeds)
    span = parse_span("--traverse", args.traverse, 0.0, 180.0, "deg")
    n_v = DIAGRAM_SPEEDS if speeds is None else len(speeds)
    check_cells("--traverse", span.n * n_v, args.force, f"cells ({span.n:,} traverse angles x {n_v} speeds)")
    if span.n < 2:
        raise InputError("--traverse", "the diagram needs START:STOP:STEP with at least 2 angles")
    return speeds, span.values(), n_v


def _keep_partial_diagram(exc: Interrupted, out, csv_path) -> str:
    """After Ctrl-C: write the finished rows of the diagram (the CSV if asked for, the
    figure from two rows on) and return the phrase that says what was written."""
    part = exc.partial
    note = f"partial: interrupted after {exc.done} of {exc.total} traverse angles"
    if exc.done == 0:
        return "nothing written"
    written = []
    with sigint_ignored():
        if csv_path:
            _diagram_csv(csv_path, part, comment=note)
            written.append(csv_path)
        if exc.done >= 2:  # a figure needs two rows
            _diagram_figure(part, out, note=f"partial, {exc.done} of {exc.total} angles")
            written.append(out)
    if written:
        return "partial results in " + " and ".join(map(str, written))
    return "one row finished, too few for a figure (give --csv to keep such rows)"


def _diagram_summary(diag, snow) -> list[str]:
    """The lines of ``skicarve diagram``'s report under its title: grid and time, cells
    carved, cells where the snow yields or the groove wall shears, the verdicts."""
    n = diag.status.size
    lines = [
        f"  {diag.traverse_deg.size} traverse angles x {diag.speed.size} speeds in {diag.seconds:.1f} s "
        f"({diag.per_cell_ms:.1f} ms per cell)",
        f"  carved: {(diag.status == 0).sum()}/{n} cells; no carved turn: {(diag.status == 1).sum()}; "
        f"no equilibrium: {(diag.status == 2).sum()}",
    ]
    ok = np.isfinite(diag.max_pressure)
    if snow.yield_pressure is not None:
        lines.append(
            f"  snow yields in {(diag.max_pressure[ok] > snow.yield_pressure).sum()} of the "
            f"{ok.sum()} carved cells"
        )
    if diag.shear_margin is not None:
        n_shear = (diag.shear_margin[ok] > 1.0).sum()
        lines.append(f"  groove wall shears off (L > C) in {n_shear} of the {ok.sum()} carved cells")
    if diag.skid_status is not None and np.isin(diag.skid_status, list(SKID_NAMES)).any():
        counts = ", ".join(f"{name} {(diag.skid_status == c).sum()}" for c, name in SKID_NAMES.items())
        lines.append(f"  verdicts: {counts}")
    elif diag.skid_status is not None and (diag.skid_status == CANNOT_TELL).any():  # (was a line of zeros)
        lines.append("  verdicts: none (the snow has neither a yield pressure nor a shear strength)")
    return lines
