"""``skicarve turn``: one carved turn, or a sweep over traverse angles.

The skier's flags it shares with ``limit`` and ``diagram`` are in ``_skier``; those two
commands are in ``_limit`` and ``_diagram`` (their names are importable from here too)."""

from __future__ import annotations

import json
from pathlib import Path

from .._errors import Interrupted, NoCarvedTurnError
from ..solvers.backend import Backend
from ._common import (
    EXIT_INTERRUPTED,
    EXIT_NO_TURN,
    EXIT_NOT_CONVERGED,
    EXIT_PARTIAL,
    add_force_arg,
    add_progress_args,
    cell,
    check_output,
    fmt,
    fmt_num,
    json_value,
    print_table,
    progress,
    sigint_ignored,
    stderr_line,
    write_dict_rows,
)

# the shared skier flags moved to _skier, the limit and diagram commands to _limit and
# _diagram; their names stay importable here
from ._diagram import _STATUS, _diagram_csv, _diagram_figure, cmd_diagram, parse_speeds, register_diagram  # noqa: F401
from ._limit import _force, _limit_table, cmd_limit, register_limit  # noqa: F401
from ._skier import (  # noqa: F401
    FLAGS,
    KERNEL_LOAD_S,
    TURN_SAVING_S,
    _add_skier_args,
    _check_skier,
    _keep_partial,
    _prefer_kernels,
    _ratio,
    parse_angles,
    reintegration_warning,
    turn_reintegration_note,
)
from ._snow_ski import add_snow_args, describe_snow, resolve_ski, snow_from_args, verdict_rows


def _no_turn_json(exc: NoCarvedTurnError) -> str:
    return json.dumps(
        {
            "converged": False,
            "carved_turn": False,
            "reason": exc.message,
            "max_speed_m_s": json_value(exc.speed_limit),
            "min_speed_m_s": json_value(exc.min_speed),
        }
    )


# ------------------------------------------------------------------------- turn
def register_turn(sub) -> None:
    t = sub.add_parser("turn", help="equilibrium carved turn (or a sweep over traverse angles)")
    _add_skier_args(
        t,
        speed=True,
        traverse="90",
        traverse_help="traverse angle [deg], 0 to 180, or START:STOP:STEP for a sweep (default 90)",
    )
    add_snow_args(t)
    t.add_argument("--csv", default=None, help="write the sweep table to this CSV file")
    t.add_argument("--json", action="store_true", help="print JSON")
    add_progress_args(t)
    add_force_arg(t)
    t.set_defaults(func=cmd_turn, flags=FLAGS)


def _turn_table(sweep, yc: bool) -> None:
    print(
        f"{'β [deg]':>8} {'r [m]':>8} {'φ [deg]':>8} {'Mx [N m]':>9} {'A_c/A [%]':>9} "
        f"{'p_max [kPa]':>11} {'L/C':>6} converged" + ("  verdict" if yc else "")
    )
    for b, t in zip(sweep.traverse_deg, sweep.turns, strict=True):
        print(
            f"{fmt_num(b, '>8.1f')} {fmt(t.radius, '', 4):>8} {fmt_num(t.edging_angle_deg, '>8.1f')} "
            f"{fmt_num(t.edging_moment, '>9.1f')} {fmt_num(t.contact_ratio * 100, '>9.1f')} "
            f"{fmt_num(t.max_pressure / 1e3, '>11.0f')} {_ratio(t.shear_margin)} "
            f"{'yes' if t.converged else 'NO':<9}"
            + (f"  {t.verdict() if t.converged else '- (did not converge)'}" if yc else "")
        )


def _sweep_json(sweep, **extra) -> str:
    rows = [{k: json_value(v) for k, v in r.items()} for r in sweep.rows()]
    return json.dumps(
        {"turns": rows, "stopped_at_deg": sweep.stopped_at, "stop_reason": sweep.stop_reason, **extra}
    )


def cmd_turn(args) -> int:
    _check_skier(args)
    angles = parse_angles(args.traverse, force=args.force)
    csv_path = check_output("--csv", args.csv, inputs=[("SKI", args.ski)], suffixes=(".csv",))
    ski = resolve_ski(args.ski)
    snow = snow_from_args(args)
    backend = _prefer_kernels(len(angles))
    if len(angles) == 1:
        return _one_turn(args, ski, snow, angles[0], csv_path, backend)
    return _turn_sweep(args, ski, snow, angles, csv_path, backend)


def _one_turn(args, ski, snow, angle: float, csv_path: Path | None, backend: Backend) -> int:
    """``skicarve turn`` at one traverse angle: the turn's table (or JSON) and exit code."""
    from ..analyses.turn import carved_turn

    try:
        t = carved_turn(
            ski,
            snow,
            mass=args.mass,
            speed=args.speed,
            slope_deg=args.slope,
            traverse_deg=angle,
            angulation_deg=args.angulation,
            n_elements=args.n_elements,
            backend=backend,
        )
    except NoCarvedTurnError as exc:
        if args.json:
            print(_no_turn_json(exc))
        raise
    if csv_path:
        write_dict_rows(csv_path, [{"traverse_deg": angle, **t.summary()}])
    if args.json:
        print(json.dumps(_turn_json(t)))
    else:
        print(
            f"skicarve turn: {ski.name}, {args.mass:g} kg at {args.speed:g} m/s, slope "
            f"{args.slope:g}°, traverse {angle:g}°, {describe_snow(snow)}"
        )
        print_table(_turn_rows(t))
    if not t.converged:
        stderr_line(f"skicarve: turn did not converge: {t.message}")
        return EXIT_NOT_CONVERGED
    note = turn_reintegration_note(t, ski.mass)
    if note is not None:  # converged by its own Gauss rule, not by an independent one
        stderr_line(f"skicarve: warning: {note} (--n-elements; now {args.n_elements})")
    return 0


def _turn_json(t) -> dict:
    """One turn's JSON object: its summary, the message and the final equilibrium's
    independently re-integrated force balance [N] (null when not computed)."""
    out = {k: json_value(v) for k, v in t.summary().items()}
    out["message"] = t.message
    if not t.converged:  # (no carve-or-skid verdict of an unconverged iterate)
        out.update({key: None for key in ("verdict", "skid_status") if key in out})
    out["reintegrated_force_residual_N"] = json_value(t.equilibrium.reintegrated_force_residual)
    return out


def _turn_rows(t) -> list[tuple[str, str]]:
    """The (label, value with unit) rows of one turn's table; a turn that did not
    converge shows no numbers of its last iterate and no verdict."""
    if not t.converged:
        return [
            ("converged", f"NO ({t.message})"),
            ("outer iterations", fmt(t.iterations)),
            ("verdict", "none: the turn did not converge"),
        ]
    return [
        ("converged", fmt(t.converged)),
        ("outer iterations", fmt(t.iterations)),
        ("normal force N", fmt(t.normal_force, "N")),
        ("lateral force L", fmt(t.lateral_force, "N")),
        ("total force T = Fz", fmt(t.total_force, "N")),
        ("edging angle φ", fmt(t.edging_angle_deg, "deg")),
        ("edging moment Mx", fmt(t.edging_moment, "N m")),
        ("turn radius r", fmt(t.radius, "m")),
        ("skiing equation r_seq", fmt(t.r_seq, "m")),
        ("Howe r_hard / r_soft", f"{fmt(t.r_hard, 'm')} / {fmt(t.r_soft, 'm')}"),
        ("contact A_c/A", fmt(t.contact_ratio * 100, "%", 3)),
        ("max pressure", fmt(t.max_pressure / 1e3, "kPa")),
        *verdict_rows(t),
    ]


def _turn_sweep(args, ski, snow, angles: list[float], csv_path: Path | None, backend: Backend) -> int:
    """``skicarve turn`` over several traverse angles: the sweep's table (or JSON), the CSV
    (partial on Ctrl-C) and the exit code."""
    from ..analyses.turn import turn_sweep

    yc = snow.yield_pressure is not None or snow.shear_strength is not None
    try:
        sweep = turn_sweep(
            ski,
            snow,
            mass=args.mass,
            speed=args.speed,
            slope_deg=args.slope,
            traverse_deg=angles,
            angulation_deg=args.angulation,
            progress=progress(args, "traverse angles"),
            n_elements=args.n_elements,
            backend=backend,
        )
    except Interrupted as exc:
        part = exc.partial
        stop_note = f"partial: interrupted after {exc.done} of {exc.total} traverse angles"
        with sigint_ignored():  # a second Ctrl-C must not cut the files
            where = _keep_partial(csv_path, lambda p: write_dict_rows(p, part.rows(), comment=stop_note))
        if args.json:
            print(_sweep_json(part, interrupted=True))
        elif part.turns:
            _turn_table(part, yc)
        stderr_line(f"skicarve: interrupted after {exc.done} of {exc.total} traverse angles; {where}")
        return EXIT_INTERRUPTED
    note = _stopped_note(sweep, len(angles))
    if csv_path:
        write_dict_rows(csv_path, sweep.rows(), comment=note)
    if args.json:
        print(_sweep_json(sweep))
    else:
        _turn_table(sweep, yc)
    code = _sweep_exit(sweep, len(angles))
    pairs = zip(sweep.traverse_deg, sweep.turns, strict=True)
    warning = reintegration_warning(pairs, len(sweep.turns), "turns", args.n_elements, ski.mass)
    if warning is not None:
        stderr_line(warning)
    return code


def _stopped_note(sweep, n_angles: int) -> str | None:
    """The CSV's trailing comment of a sweep that stopped early with some turns, else None."""
    if sweep.stopped_at is None or not sweep.turns:
        return None
    return (
        f"partial: carved turns at {len(sweep.turns)} of {n_angles} traverse angles; "
        f"stopped at {sweep.stopped_at:g}°: {sweep.stop_reason}"
    )


def _sweep_exit(sweep, n_angles: int) -> int:
    """The exit code of a finished sweep, with its one stderr line: no turn, a turn that did
    not converge, stopped early, or 0."""
    if not sweep.turns:
        stderr_line(f"skicarve: no carved turn: {sweep.stop_reason}")
        return EXIT_NO_TURN
    bad = [(b, t) for b, t in zip(sweep.traverse_deg, sweep.turns, strict=True) if not t.converged]
    if bad:
        stderr_line(
            f"skicarve: {len(bad)} of {len(sweep.turns)} turns did not converge (first at "
            f"{bad[0][0]:g}°: {bad[0][1].message})"
        )
        return EXIT_NOT_CONVERGED
    if sweep.stopped_at is not None:
        stderr_line(
            f"skicarve: partial result: carved turns at {len(sweep.turns)} of {n_angles} "
            f"traverse angles; stopped at {sweep.stopped_at:g}°: {sweep.stop_reason}"
        )
        return EXIT_PARTIAL
    return 0


__all__ = ["cell", "parse_angles", "parse_speeds"]
