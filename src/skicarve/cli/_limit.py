"""``skicarve limit``: the highest carving speed per traverse angle before the snow yields
or the groove wall shears (:func:`skicarve.carving_limit`)."""

from __future__ import annotations

import json

from .._errors import InputError
from ._common import (
    EXIT_INTERRUPTED,
    add_force_arg,
    add_progress_args,
    check_output,
    fmt,
    json_value,
    progress,
    sigint_ignored,
    stderr_line,
    write_dict_rows,
)
from ._skier import (
    FLAGS,
    _add_skier_args,
    _check_skier,
    _keep_partial,
    _prefer_kernels,
    _ratio,
    parse_angles,
    reintegration_warning,
)
from ._snow_ski import add_snow_args, describe_snow, resolve_ski, snow_from_args


def register_limit(sub) -> None:
    lim = sub.add_parser(
        "limit",
        help="highest carving speed before the snow yields or the groove wall shears, per traverse angle",
    )
    _add_skier_args(
        lim,
        speed=False,
        traverse="0:180:15",
        traverse_help="traverse angle [deg], 0 to 180, or START:STOP:STEP (default %(default)s)",
    )
    add_snow_args(lim)
    lim.add_argument(
        "--criterion",
        choices=("both", "pressure", "shear"),
        default="both",
        help="the skid criteria: both (those the snow has parameters for), pressure (max k e <= p_y) "
        "or shear (lateral force <= the groove wall's shear capacity); default both",
    )
    lim.add_argument("--csv", default=None, help="write the table to this CSV file")
    lim.add_argument("--json", action="store_true", help="print JSON")
    add_progress_args(lim)
    add_force_arg(lim)
    lim.set_defaults(func=cmd_limit, flags=FLAGS)


def _limit_table(rows) -> None:
    print(
        f"{'β [deg]':>8} {'v_limit [m/s]':>13} {'limited by':<21} {'p_max [kPa]':>11} {'p/p_y':>6} "
        f"{'L [N]':>6} {'C [N]':>6} {'L/C':>6} {'r [m]':>7} {'φ [deg]':>7} {'v_seq [m/s]':>11}"
    )
    for r in rows:
        print(
            f"{r['traverse_deg']:>8.1f} {fmt(r['limit_speed_m_s'], '', 4):>13} {r['limited_by']:<21} "
            f"{fmt(r['max_pressure_kPa'], '', 4):>11} {_ratio(r['yield_margin'])} "
            f"{_force(r['lateral_force_N'])} {_force(r['shear_capacity_N'])} {_ratio(r['shear_margin'])} "
            f"{fmt(r['turn_radius_m'], '', 4):>7} "
            f"{fmt(r['edging_angle_deg'], '', 3):>7} {r['skiing_equation_limit_m_s']:>11.3f}"
        )


def _force(v: float | None, width: int = 6) -> str:
    return f"{'-':>{width}}" if v is None else f"{v:>{width}.0f}"


def cmd_limit(args) -> int:
    from ..analyses.limits import carving_limit

    _check_skier(args)
    angles = parse_angles(args.traverse, force=args.force)
    csv_path = check_output("--csv", args.csv, inputs=[("SKI", args.ski)], suffixes=(".csv",))
    ski = resolve_ski(args.ski)
    snow = snow_from_args(args)
    crit = args.criterion
    if (
        snow.yield_pressure is None
        and crit in ("both", "pressure")
        and (crit == "pressure" or snow.shear_strength is None)
    ):
        raise InputError(
            "--snow",
            "the carving limit needs a yield pressure or a shear strength: give --snow PRESET, "
            "--yield-pressure KPA or --shear-strength KPA",
        )
    if snow.shear_strength is None and crit == "shear":
        raise InputError(
            "--criterion", "shear needs a shear strength: give --snow PRESET or --shear-strength KPA"
        )
    rows, turns = [], []
    backend = _prefer_kernels(11 * len(angles))  # a carving limit takes about 11 turns
    bar = progress(args, "traverse angles")
    try:
        for i, b in enumerate(angles):
            lim = carving_limit(
                ski,
                snow,
                args.mass,
                args.slope,
                b,
                angulation_deg=args.angulation,
                criterion=crit,
                n_elements=args.n_elements,
                backend=backend,
            )
            rows.append(lim.summary())
            turns.append((b, lim.turn))
            if bar:
                bar(i + 1, len(angles))
    except KeyboardInterrupt:
        note = f"partial: interrupted after {len(rows)} of {len(angles)} traverse angles"
        with sigint_ignored():
            where = _keep_partial(csv_path, lambda p: write_dict_rows(p, rows, comment=note))
        if args.json:
            print(json.dumps([{k: json_value(v) for k, v in r.items()} for r in rows]))
        elif rows:
            _limit_table(rows)
        stderr_line(f"skicarve: interrupted after {len(rows)} of {len(angles)} traverse angles; {where}")
        return EXIT_INTERRUPTED
    if csv_path:
        write_dict_rows(csv_path, rows)
    if args.json:
        print(json.dumps([{k: json_value(v) for k, v in r.items()} for r in rows]))
    else:
        print(f"skicarve limit: {ski.name}, {args.mass:g} kg, slope {args.slope:g}°, {describe_snow(snow)}")
        _limit_table(rows)
    # the turn at each limit speed, converged by its own Gauss rule: re-integrated too
    warning = reintegration_warning(turns, len(angles), "carving limits' turns", args.n_elements, ski.mass)
    if warning is not None:
        stderr_line(warning)
    return 0
