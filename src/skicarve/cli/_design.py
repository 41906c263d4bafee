"""``skicarve design OUT``: inverse design of a catalogue ski for targets and constraints
(:mod:`skicarve.analyses.design`); writes the ski file, prints the report; exit 4 when the
targets cannot all be met (the best compromise is written, with the report)."""

from __future__ import annotations

import json
import math

from .._errors import InputError, bound, short
from ..model.skier import SKIER_MASS_RANGE, SLOPE_RANGE_DEG
from ..model.snow import K_RANGE, SNOW_PRESETS, snow_preset
from ._common import (
    EXIT_NO_TURN,
    UNDERSCORE,
    check_output,
    check_range,
    integer,
    json_value,
    number,
    plain_float,
)
from ._ski import FIGURES, write_ski
from ._snow_ski import SHEAR_KPA, SNOW_FLAGS, YIELD_KPA

FLAGS = {
    **{f: SNOW_FLAGS[f] for f in ("k", "yield_pressure", "shear_strength", "snow", "law")},
    "mass": "--skier-mass",
    "slope_deg": "--slope",
    "starts": "--starts",
    "parameter": "--free",
    "scheduler": "--scheduler",
}


def register(sub) -> None:
    from ..analyses.design import PARAMETERS, QUANTITIES

    p = sub.add_parser("design", help="inverse design: the catalogue ski that meets turn targets")
    p.add_argument("out", metavar="OUT", help="ski file to write (.toml or .csv), also when infeasible")
    p.add_argument(
        "--free",
        action="append",
        default=[],
        metavar="NAME=LO:HI",
        help=f"a free parameter and its bounds (SI): {', '.join(PARAMETERS)}; repeat for each",
    )
    p.add_argument(
        "--target",
        action="append",
        default=[],
        metavar="Q=VALUE[@SPEED[,TRAVERSE]]",
        help=f"meet a value: {', '.join(q for q in QUANTITIES if q != 'carving_speed')} "
        "(turn quantities at SPEED m/s and TRAVERSE deg, default 90)",
    )
    p.add_argument(
        "--range",
        action="append",
        default=[],
        metavar="Q=MIN:MAX[@SPEED[,TRAVERSE]]",
        help="keep a quantity in a range (MIN or MAX may be empty), e.g. contact_ratio=0.05:@10",
    )
    p.add_argument(
        "--carving-speed",
        action="append",
        default=[],
        metavar="V[@TRAVERSE]",
        help="the carving limit at the traverse angle (default 90) at least V m/s",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="another catalogue number of the base ski (SI, e.g. length=1.75, tip_width=0.12) or a free "
        "parameter's start",
    )
    p.add_argument("--skier-mass", type=number, default=80.0, help="skier mass [kg], (0, 300] (default 80)")
    p.add_argument("--slope", type=number, default=20.0, help="slope [deg], 0 to 60 (default 20)")
    p.add_argument("--snow", default="hard", help=f"snow preset: {', '.join(SNOW_PRESETS)} (default hard)")
    p.add_argument(
        "--k",
        type=number,
        default=None,
        help=f"snow stiffness [N/m³], {bound(K_RANGE[0])} to {bound(K_RANGE[1])} (replaces the preset's)",
    )
    p.add_argument(
        "--yield-pressure",
        type=number,
        default=None,
        metavar="KPA",
        help=f"yield pressure [kPa], (0, {bound(YIELD_KPA[1])}] (replaces the preset's)",
    )
    p.add_argument(
        "--shear-strength", type=number, default=None, metavar="KPA",
        help=f"shear strength S_f [kPa] of the groove wall, (0, {SHEAR_KPA[1]:g}] (replaces the preset's)",
    )  # fmt: skip
    p.add_argument(
        "--law", choices=("linear", "yielding"), default="linear",
        help="snow law: linear (the paper's, default) or yielding (the pressure capped at p_y)",
    )  # fmt: skip
    p.add_argument(
        "--starts", type=integer, default=4, help="optimisations from different starts, 1 to 100 (default 4)"
    )
    p.add_argument(
        "--pareto",
        default=None,
        metavar="Q1,Q2@SPEED[,TRAVERSE]",
        help="also the trade-off of two quantities to minimise (ε-constraint), "
        "e.g. turn_radius,pressure_ratio@10",
    )
    p.add_argument(
        "--pareto-points", type=integer, default=7, help="points on the front, 2 to 50 (default 7)"
    )
    p.add_argument("--plot", default=None, help="figure of the Pareto front (.png/.pdf/.svg; needs --pareto)")
    p.add_argument(
        "--scheduler", default="serial", metavar="serial|local|ADDRESS",
        help="where the starts and the Pareto points run: serial (default), local (a Dask cluster, one "
        "worker per core) or a Dask scheduler address; the same result on each (the sweep extra)",
    )  # fmt: skip
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.set_defaults(func=cmd_design, flags=FLAGS)


def _num(flag: str, text: str, what: str) -> float:
    try:
        v = plain_float(text)
    except ValueError:
        why = f" ({UNDERSCORE})" if "_" in text else ""
        raise InputError(flag, f"{what} is not a number: {short(text, 30)}{why}") from None
    if not math.isfinite(v):
        raise InputError(flag, f"{what} must be finite, got {short(text, 30)}")
    return v


def _where(flag: str, text: str) -> tuple[str, float | None, float]:
    """``BODY[@SPEED[,TRAVERSE]]`` -> body, speed, traverse."""
    body, _, at = text.partition("@")
    if not at:
        return body, None, 90.0
    parts = at.split(",")
    if len(parts) > 2:
        raise InputError(flag, f"expected @SPEED[,TRAVERSE], got @{short(at, 30)}")
    speed = _num(flag, parts[0], "the speed")
    beta = _num(flag, parts[1], "the traverse angle") if len(parts) == 2 else 90.0
    return body, speed, beta


def _split(flag: str, text: str) -> tuple[str, str]:
    name, sep, rest = text.partition("=")
    if not sep or not name.strip():
        raise InputError(flag, f"expected NAME=..., got {short(text, 40)}")
    return name.strip(), rest.strip()


def parse_free(items: list[str]) -> dict[str, tuple[float, float]]:
    from ..analyses.design import PARAMETERS

    if not items:
        raise InputError("--free", f"give at least one free parameter NAME=LO:HI ({', '.join(PARAMETERS)})")
    out = {}
    for item in items:
        name, rest = _split("--free", item)
        if name not in PARAMETERS:
            raise InputError(
                "--free", f"unknown parameter {short(name, 30)}; expected {', '.join(PARAMETERS)}"
            )
        lo_s, sep, hi_s = rest.partition(":")
        if not sep:
            raise InputError("--free", f"expected {name}=LO:HI, got {short(item, 40)}")
        lo, hi = _num("--free", lo_s, f"{name}'s lower bound"), _num("--free", hi_s, f"{name}'s upper bound")
        if lo >= hi:
            raise InputError("--free", f"{name}: the lower bound {lo:g} is not below the upper bound {hi:g}")
        out[name] = (lo, hi)
    return out


def parse_targets(args) -> list:
    from ..analyses.design import QUANTITIES, Target

    def quantity(flag, name):
        if name not in QUANTITIES or (name == "carving_speed"):
            known = ", ".join(q for q in QUANTITIES if q != "carving_speed")
            raise InputError(
                flag, f"unknown quantity {short(name, 30)}; expected {known} (or --carving-speed)"
            )
        return name

    out = []
    for item in args.target:
        body, speed, beta = _where("--target", item)
        name, val = _split("--target", body)
        q = quantity("--target", name)
        out.append(
            _target(
                "--target",
                Target,
                q,
                value=_num("--target", val, f"{q}'s value"),
                speed=speed,
                traverse_deg=beta,
            )
        )
    for item in args.range:
        body, speed, beta = _where("--range", item)
        name, rng = _split("--range", body)
        q = quantity("--range", name)
        lo_s, sep, hi_s = rng.partition(":")
        if not sep:
            raise InputError("--range", f"expected {q}=MIN:MAX (either may be empty), got {short(item, 40)}")
        lo = _num("--range", lo_s, f"{q}'s min") if lo_s.strip() else None
        hi = _num("--range", hi_s, f"{q}'s max") if hi_s.strip() else None
        if lo is None and hi is None:
            raise InputError("--range", f"{q}: give MIN, MAX or both")
        out.append(_target("--range", Target, q, min=lo, max=hi, speed=speed, traverse_deg=beta))
    for item in args.carving_speed:
        v_s, _, b_s = item.partition("@")
        v = _num("--carving-speed", v_s, "the speed")
        beta = _num("--carving-speed", b_s, "the traverse angle") if b_s else 90.0
        out.append(_target("--carving-speed", Target, "carving_speed", min=v, traverse_deg=beta))
    if not out:
        raise InputError("--target", "give at least one --target, --range or --carving-speed")
    return out


def _target(flag, cls, q, **kw):
    try:
        return cls(q, **kw)
    except InputError as exc:
        raise InputError(flag, f"{exc.field}: {exc.detail}") from None


def parse_base(items: list[str]) -> dict:
    from ..analyses.design_problem import _CATALOGUE_ARGS

    out: dict = {}
    for item in items:
        name, val = _split("--set", item)
        if name not in _CATALOGUE_ARGS or name in ("name", "flex", "n_stations"):
            raise InputError("--set", f"unknown catalogue number {short(name, 30)}")
        out[name] = _num("--set", val, name)
    return out


def _snow(args):
    if args.snow not in SNOW_PRESETS:
        raise InputError("--snow", f"expected one of {', '.join(SNOW_PRESETS)}, got {short(args.snow, 30)}")
    check_range("--k", args.k, *K_RANGE, "N/m³")
    check_range("--yield-pressure", args.yield_pressure, *YIELD_KPA, "kPa", lo_open=True)
    check_range("--shear-strength", args.shear_strength, *SHEAR_KPA, "kPa", lo_open=True)
    py = None if args.yield_pressure is None else args.yield_pressure * 1e3
    sf = None if args.shear_strength is None else args.shear_strength * 1e3
    return snow_preset(args.snow, k=args.k, yield_pressure=py, shear_strength=sf, law=args.law)


def _pareto_spec(text: str):
    from ..analyses.design import Target

    body, speed, beta = _where("--pareto", text)
    names = [s.strip() for s in body.split(",")]
    if len(names) != 2:
        raise InputError("--pareto", f"expected Q1,Q2@SPEED[,TRAVERSE], got {short(text, 40)}")
    return [_target("--pareto", Target, q, min=0.0, speed=speed, traverse_deg=beta) for q in names]


def _run(args, problem, spec, plot, scheduler):
    from ..analyses.design import design, pareto_front

    res = design(problem, starts=args.starts, scheduler=scheduler)
    front = None
    if spec is not None:
        front = pareto_front(problem, spec[0], spec[1], args.pareto_points, scheduler=scheduler)
        if plot is not None:
            import matplotlib

            matplotlib.use("Agg")
            from ..plotting import pareto_figure
            from ._common import save_figure

            save_figure(pareto_figure(front), plot)
    return res, front


def cmd_design(args) -> int:
    from ..analyses.design import DesignProblem
    from ..analyses.design_tasks import open_scheduler

    out = check_output("OUT", args.out, suffixes=(".toml", ".csv"))
    plot = check_output("--plot", args.plot, suffixes=FIGURES)
    assert out is not None
    if plot is not None and args.pareto is None:
        raise InputError("--plot", "is the figure of the Pareto front: give --pareto too")
    if not 1 <= args.starts <= 100:
        raise InputError("--starts", f"expected 1 to 100, got {args.starts}")
    if not 2 <= args.pareto_points <= 50:
        raise InputError("--pareto-points", f"expected 2 to 50, got {args.pareto_points}")
    check_range("--skier-mass", args.skier_mass, *SKIER_MASS_RANGE, "kg", lo_open=True)
    check_range("--slope", args.slope, *SLOPE_RANGE_DEG, "deg")
    bounds = parse_free(args.free)
    targets = parse_targets(args)
    base = parse_base(args.set)
    spec = _pareto_spec(args.pareto) if args.pareto else None
    problem = DesignProblem(bounds, targets, _snow(args), args.skier_mass, args.slope, base)
    # a base ski that cannot be built (bad --set) is an input error before the optimisation
    problem.ski(problem.start())
    with open_scheduler(args.scheduler) as scheduler:
        res, front = _run(args, problem, spec, plot, scheduler)
    write_ski(res.ski.replace(name=out.stem, notes="skicarve design: " + res.message[:200]), out)
    if args.json:
        print(json.dumps(_json(res, front)))
    else:
        print(f"skicarve design: {out.resolve()}")
        print(res.report())
        if front is not None:
            print(f"\nPareto front ({front.first_target.quantity} against {front.second_target.quantity}):")
            for a, b, par in zip(front.first, front.second, front.parameters, strict=True):
                cells = ", ".join(f"{n} {v:.4g}" for n, v in par.items())
                print(f"  {a:10.4g} {b:10.4g}   {cells}")
            if plot is not None:
                print(f"  figure written to {plot.resolve()}")
    if not res.feasible:
        from ._common import stderr_line

        stderr_line(f"skicarve: design infeasible: {res.message}")
        return EXIT_NO_TURN
    return 0


def _json(res, front) -> dict:
    d = {
        "feasible": res.feasible,
        "message": res.message,
        "binding": res.binding,
        "parameters": res.parameters,
        "objective": json_value(res.objective),
        "targets": [
            {
                "target": o.target.label,
                "achieved": json_value(o.achieved),
                "miss": json_value(o.miss),
                "met": o.met,
            }
            for o in res.outcomes
        ],
        "carving_limit_m_s": {f"{b:g}": json_value(v) for b, v in res.carving_limit.items()},
        "sensitivities": {
            k: {n: json_value(v) for n, v in row.items()} for k, row in res.sensitivities.items()
        },
        "evaluations": res.evaluations,
        "turns": res.turns,
    }
    if front is not None:
        d["pareto"] = {
            front.first_target.quantity: [json_value(float(v)) for v in front.first],
            front.second_target.quantity: [json_value(float(v)) for v in front.second],
            "parameters": front.parameters,
        }
    return d
