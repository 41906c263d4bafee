"""``skicarve solve``: one static equilibrium."""

from __future__ import annotations

import json
import math
import re

from ..analyses.equilibrium import equilibrium
from ..analyses.groove import LIMIT_OF_FINITE
from ..analyses.groove_balance import SUB_PIECES, SUB_POINTS, reintegration_note
from ..model.constants import GRAVITY
from ..model.groove import GrooveSnow
from ..solvers.backend import numba_wanted, preferred
from ._common import (
    EXIT_NOT_CONVERGED,
    fmt,
    fmt_angle,
    fmt_moment,
    integer,
    json_value,
    notice_if_slow,
    number,
    print_table,
    stderr_line,
)
from ._snow_ski import (
    SNOW_FLAGS,
    add_ski_arg,
    add_snow_args,
    describe_snow,
    resolve_ski,
    snow_from_args,
    verdict_rows,
)

FLAGS = {
    **SNOW_FLAGS,
    "Fz": "--Fz",
    "Mx": "--Mx",
    "My": "--My",
    "edging_angle_deg": "--edging-angle",
    "n_elements": "--n-elements",
    "method": "--method",
}


def register(sub) -> None:
    s = sub.add_parser("solve", help="static equilibrium of a loaded ski on snow")
    add_ski_arg(s)
    add_snow_args(s)
    s.add_argument("--Fz", type=number, required=True, help="normal force [N], 0 to 1e5")
    g = s.add_mutually_exclusive_group()
    g.add_argument(
        "--edging-angle",
        type=number,
        default=None,
        help="edging angle at the binding [deg], -89 to 89 (default 0: schuss)",
    )
    g.add_argument("--Mx", type=number, default=None, help="edging moment [N m], -1e4 to 1e4")
    s.add_argument("--My", type=number, default=0.0, help="forward-lean torque [N m], -1e4 to 1e4")
    s.add_argument(
        "--n-elements", type=integer, default=200, help="finite elements, 10 to 100000 (default 200)"
    )
    s.add_argument(
        "--method",
        choices=("fem", "shooting", "multiple-shooting"),
        default="fem",
        help="solver: finite elements (default), the paper's simple shooting, or multiple shooting",
    )
    s.add_argument(
        "--json",
        action="store_true",
        help="print one JSON object (the table prints a moment below 1e-12 of (Fz + the ski's "
        "weight) x its length, and an angle below 1e-10 deg, as 0: round-off; the JSON keeps it)",
    )
    s.set_defaults(func=cmd_solve, flags=FLAGS)


def cmd_solve(args) -> int:
    # one FE equilibrium is done before the compiled kernels are loaded; the shooting
    # methods, 10x faster compiled, repay the load
    backend = preferred(args.method != "fem")
    ski = resolve_ski(args.ski)
    snow = snow_from_args(args)
    if args.method == "multiple-shooting" and isinstance(snow, GrooveSnow) and math.isfinite(snow.ku):
        # no numpy path: while a background build runs, "auto" would refuse the method;
        # compile in the foreground instead, with a line on stderr when that takes long
        if numba_wanted():
            from ._skier import ready_kernels  # (here: solve imports only its own command module)

            backend = "numba"
            ready_kernels(backend)
    edging = args.edging_angle
    if edging is None and args.Mx is None:
        edging = 0.0
    with notice_if_slow(slow_line(snow, edging, args.method, args.n_elements)):
        res = equilibrium(
            ski,
            snow,
            Fz=args.Fz,
            My=args.My,
            Mx=args.Mx,
            edging_angle_deg=edging,
            n_elements=args.n_elements,
            method=args.method,
            backend=backend,
        )
    if args.json:
        print(json.dumps(_solve_json(res)))
    else:
        print(f"skicarve solve: {ski.name} on {describe_snow(snow)}")
        if not res.converged:
            print_table([("converged", f"NO ({res.message})"), ("Newton iterations", fmt(res.iterations))])
        else:
            scale = (abs(res.Fz) + ski.mass * GRAVITY) * ski.length  # [N m]
            print_table(
                [
                    ("converged", fmt(res.converged)),
                    ("solver", f"{res.method}, {res.iterations} Newton iterations"),
                    ("normal force Fz", fmt(res.Fz, "N")),
                    ("edging moment Mx", fmt_moment(res.Mx, scale)),
                    ("forward-lean torque My", fmt(res.My, "N m")),
                    ("edging angle φ(0)", fmt_angle(res.edging_angle_deg)),
                    ("contact A_c/A", fmt(res.contact_ratio * 100, "%", 3)),
                    (
                        "max pressure",
                        fmt(res.max_pressure / 1e3, "kPa") + f" at x = {res.max_pressure_x:+.3f} m",
                    ),
                    ("turn radius", fmt(res.turn_radius, "m")),
                    ("edge penetration e", fmt(res.edge_penetration * 1e3, "mm")),
                    ("deflection h(0)", fmt(res.deflection_at_binding * 1e3, "mm")),
                    ("force residual ∫f", fmt(res.force_residual, "N", 2)),
                    *_reintegrated_row(res),
                    ("torque residual ∫m", fmt_moment(res.torque_residual, scale, 2)),
                    *verdict_rows(res),
                ]
            )
    if not res.converged:
        stderr_line(f"skicarve: solver did not converge: {res.message}")
        return EXIT_NOT_CONVERGED
    note = limit_note(res.message)
    if note is not None:
        stderr_line(note)
    note = reintegration_note(res.reintegrated_force_residual, res.Fz, ski.mass)
    if note is not None:  # converged by its own Gauss rule, not by an independent one
        stderr_line(f"skicarve: warning: {note} (--n-elements; now {args.n_elements})")
    return 0


def _reintegrated_row(res) -> list[tuple[str, str]]:
    """The table's row of the force balance re-integrated independently (the groove law
    without spring-back; none for the other laws)."""
    miss = res.reintegrated_force_residual
    if miss is None:
        return []
    return [(f"re-integrated ∫f ({SUB_PIECES * SUB_POINTS} pt/el.)", fmt(miss, "N", 3))]


#: The figures of a no-spring-back result solved as the limit of the finite law
#: (:func:`skicarve.analyses.groove._path_limit`'s message).
_LIMIT_FIGURES = re.compile(r"its solution at k_u = (\S+) k moves by (\S+) m from (\S+) k")


def limit_note(message: str) -> str | None:
    """``solve``'s note line when ``message`` is that of a no-spring-back result solved as
    the limit of the finite law (None otherwise): the k_u whose solution stands for the
    limit and how far it moved over the half decade below.

    Examples
    --------
    >>> from skicarve.analyses.groove import LIMIT_OF_FINITE
    >>> m = f"converged (no spring-back (k_u = inf) {LIMIT_OF_FINITE}: its solution at k_u = 1e+06 k "
    >>> m += "moves by 7.4e-09 m from 3.16e+05 k (sections lie on their floor ...))"
    >>> print(limit_note(m))  # doctest: +NORMALIZE_WHITESPACE
    skicarve: note: k_u = inf is the limit k_u -> inf of the finite law here: the finite law's
    solution at k_u = 1e+06 k, which moved 7.4e-09 m from 3.16e+05 k (--json's message says why)
    """
    if LIMIT_OF_FINITE not in message:
        return None
    found = _LIMIT_FIGURES.search(message)
    where = (
        f"the finite law's solution at k_u = {found[1]} k, which moved {found[2]} m from {found[3]} k"
        if found
        else "the finite law's solution at the largest k_u reached"
    )
    return (
        f"skicarve: note: k_u = inf is the limit k_u -> inf of the finite law here: {where} "
        "(--json's message says why)"
    )


def slow_line(snow, edging_angle_deg: float | None, method: str, n_elements: int) -> str:
    """What ``solve`` says on a terminal when the equilibrium takes long
    (:func:`~skicarve.cli._common.notice_if_slow`): why, where the case is known to be slow."""
    head = f"skicarve: still solving ({method}, {n_elements} elements)"
    if isinstance(snow, GrooveSnow) and math.isinf(snow.ku) and edging_angle_deg == 0.0 and method == "fem":
        return (
            f"{head}: k_u = inf in schuss is solved as the limit of the finite law, along a "
            "path of growing k_u (a few hundred Newton iterations, more with more elements; a "
            "finite --unloading-stiffness is one solve) ..."
        )
    return f"{head} ..."


def _solve_json(res) -> dict:
    """The JSON object of ``solve --json``: the result's summary, its message (why it did
    not converge, or what it converged to) and the independently re-integrated force
    balance [N] of the groove law (null when not computed)."""
    out = {k: json_value(v) for k, v in res.summary().items()}
    out["message"] = res.message
    if not res.converged:  # (no carve-or-skid verdict of an unconverged iterate)
        out.update({key: None for key in ("verdict", "skid_status") if key in out})
    out["reintegrated_force_residual_N"] = json_value(res.reintegrated_force_residual)
    return out
