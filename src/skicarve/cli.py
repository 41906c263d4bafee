"""The ``skicarve`` command line.

Exit codes: 0 success, 2 bad input (one line on stderr), 3 the solver did not
converge, 4 no carved turn is possible.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
from pathlib import Path

from . import __version__
from ._errors import InputError, NoCarvedTurnError
from .builtin import BUILTIN_SKIS, builtin_ski
from .constants import DEFAULT_SNOW_STIFFNESS
from .equilibrium import equilibrium
from .ski import Ski, load_ski
from .snow import LinearSnow

EXIT_INPUT, EXIT_NOT_CONVERGED, EXIT_NO_TURN = 2, 3, 4


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2
        self.exit(EXIT_INPUT, f"{self.prog}: error: {message}\n")


def resolve_ski(spec: str) -> Ski:
    """A built-in ski name, or a path to a ski TOML file."""
    if spec in BUILTIN_SKIS:
        return builtin_ski(spec)
    p = Path(spec)
    if p.suffix.lower() != ".toml" and not p.exists():
        raise InputError("SKI", f"{spec!r} is neither a built-in ski ({', '.join(BUILTIN_SKIS)}) "
                                "nor a .toml file")
    return load_ski(p)


def _float(field: str):
    def conv(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{field}: expected a number, got {text!r}") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"{field}: must be finite, got {text!r}")
        return v
    return conv


def _fmt(v, unit="", digits=4):
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "NO"
    if isinstance(v, float):
        return f"{v:.{digits}g} {unit}".rstrip()
    return f"{v} {unit}".rstrip()


def print_table(rows: list[tuple[str, str]], out=sys.stdout) -> None:
    width = max(len(r[0]) for r in rows)
    for name, val in rows:
        print(f"  {name:<{width}}  {val}", file=out)


def _json_value(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def cmd_solve(args) -> int:
    ski = resolve_ski(args.ski)
    snow = LinearSnow(args.k)
    res = equilibrium(ski, snow, Fz=args.Fz, My=args.My, Mx=args.Mx,
                      edging_angle_deg=args.edging_angle if args.Mx is None else None,
                      n_elements=args.n_elements)
    if args.json:
        print(json.dumps({k: _json_value(v) for k, v in res.summary().items()}))
    else:
        print(f"skicarve solve: {ski.name} on k = {snow.k:.3g} N/m³")
        if not res.converged:
            print_table([("converged", f"NO ({res.message})"),
                         ("Newton iterations", _fmt(res.iterations))])
            print(f"skicarve: solver did not converge: {res.message}", file=sys.stderr)
            return EXIT_NOT_CONVERGED
        print_table([
            ("converged", _fmt(res.converged) + ("" if res.converged else f" ({res.message})")),
            ("Newton iterations", _fmt(res.iterations)),
            ("normal force Fz", _fmt(res.Fz, "N")),
            ("edging moment Mx", _fmt(res.Mx, "N m")),
            ("forward-lean torque My", _fmt(res.My, "N m")),
            ("edging angle φ(0)", _fmt(res.edging_angle_deg, "deg")),
            ("contact A_c/A", _fmt(res.contact_ratio * 100, "%", 3)),
            ("max pressure", _fmt(res.max_pressure / 1e3, "kPa") + f" at x = {res.max_pressure_x:+.3f} m"),
            ("turn radius", _fmt(res.turn_radius, "m")),
            ("edge penetration e", _fmt(res.edge_penetration * 1e3, "mm")),
            ("deflection h(0)", _fmt(res.deflection_at_binding * 1e3, "mm")),
            ("force residual ∫f", _fmt(res.force_residual, "N", 2)),
            ("torque residual ∫m", _fmt(res.torque_residual, "N m", 2)),
        ])
    if not res.converged:
        print(f"skicarve: solver did not converge: {res.message}", file=sys.stderr)
        return EXIT_NOT_CONVERGED
    return 0


def parse_angles(text: str) -> list[float]:
    """``90`` or ``start:stop:step`` (inclusive) in degrees."""
    parts = text.split(":")
    try:
        nums = [float(p) for p in parts]
    except ValueError:
        raise InputError("--traverse", f"expected an angle or start:stop:step in deg, got {text!r}") from None
    if len(nums) == 1:
        return nums
    if len(nums) != 3 or nums[2] <= 0 or nums[1] < nums[0]:
        raise InputError("--traverse", "expected start:stop:step with step > 0 and stop >= start, "
                                       f"got {text!r}")
    n = int(math.floor((nums[1] - nums[0]) / nums[2] + 1e-9)) + 1
    return [nums[0] + i * nums[2] for i in range(n)]


def _progress(enabled: bool):
    if not enabled:
        return None
    def bar(i, n):
        w = 30
        done = int(w * i / n)
        print(f"\r  [{'#' * done}{'.' * (w - done)}] {i}/{n}", end="" if i < n else "\n",
              file=sys.stderr, flush=True)
    return bar


def cmd_turn(args) -> int:
    from .turn import carved_turn, turn_sweep

    ski = resolve_ski(args.ski)
    snow = LinearSnow(args.k)
    angles = parse_angles(args.traverse)
    if len(angles) == 1:
        t = carved_turn(ski, snow, mass=args.mass, speed=args.speed, slope_deg=args.slope,
                        traverse_deg=angles[0], angulation_deg=args.angulation)
        if args.json:
            print(json.dumps({k: _json_value(v) for k, v in t.summary().items()}))
        else:
            print(f"skicarve turn: {ski.name}, {args.mass:g} kg at {args.speed:g} m/s, slope "
                  f"{args.slope:g}°, traverse {angles[0]:g}°, k = {snow.k:.3g} N/m³")
            print_table([
                ("converged", _fmt(t.converged) + ("" if t.converged else f" ({t.message})")),
                ("outer iterations", _fmt(t.iterations)),
                ("normal force N", _fmt(t.normal_force, "N")),
                ("lateral force L", _fmt(t.lateral_force, "N")),
                ("total force T = Fz", _fmt(t.total_force, "N")),
                ("edging angle φ", _fmt(t.edging_angle_deg, "deg")),
                ("edging moment Mx", _fmt(t.edging_moment, "N m")),
                ("turn radius r", _fmt(t.radius, "m")),
                ("skiing equation r_seq", _fmt(t.r_seq, "m")),
                ("Howe r_hard / r_soft", f"{_fmt(t.r_hard, 'm')} / {_fmt(t.r_soft, 'm')}"),
                ("contact A_c/A", _fmt(t.contact_ratio * 100, "%", 3)),
                ("max pressure", _fmt(t.max_pressure / 1e3, "kPa")),
            ])
        if not t.converged:
            print(f"skicarve: turn did not converge: {t.message}", file=sys.stderr)
            return EXIT_NOT_CONVERGED
        return 0
    sweep = turn_sweep(ski, snow, mass=args.mass, speed=args.speed, slope_deg=args.slope,
                       traverse_deg=angles, angulation_deg=args.angulation,
                       progress=_progress(len(angles) > 5 and not args.json and sys.stderr.isatty()))
    rows = sweep.rows()
    if args.csv:
        import csv
        with open(args.csv, "w", newline="", encoding="utf-8") as fh:
            wr = csv.DictWriter(fh, fieldnames=list(rows[0]) if rows else ["traverse_deg"])
            wr.writeheader()
            wr.writerows(rows)
    if args.json:
        print(json.dumps({"turns": rows, "stopped_at_deg": sweep.stopped_at,
                          "stop_reason": sweep.stop_reason}))
    else:
        print(f"{'β [deg]':>8} {'r [m]':>8} {'φ [deg]':>8} {'Mx [N m]':>9} {'A_c/A':>7} "
              f"{'p_max [kPa]':>11} ok")
        for b, t in zip(sweep.traverse_deg, sweep.turns, strict=True):
            print(f"{b:>8.1f} {_fmt(t.radius, '', 4):>8} {t.edging_angle_deg:>8.1f} "
                  f"{t.edging_moment:>9.1f} {t.contact_ratio:>7.3f} {t.max_pressure / 1e3:>11.0f} "
                  f"{'yes' if t.converged else 'NO'}")
        if sweep.stop_reason:
            print(f"stopped: {sweep.stop_reason}")
    if not sweep.turns:
        print(f"skicarve: no carved turn: {sweep.stop_reason}", file=sys.stderr)
        return EXIT_NO_TURN
    return 0 if all(t.converged for t in sweep.turns) else EXIT_NOT_CONVERGED


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="skicarve", description="Ski-snow interaction in carved turns "
                "(Kaps, Mössner, Nachbauer & Stenberg 2001).")
    p.add_argument("--version", action="version", version=f"skicarve {__version__}")
    p.add_argument("-v", "--verbose", action="store_true", help="log solver progress")
    sub = p.add_subparsers(dest="command", parser_class=_Parser)

    s = sub.add_parser("solve", help="static equilibrium of a loaded ski on snow")
    s.add_argument("ski", metavar="SKI", help=f"ski TOML file or built-in name ({', '.join(BUILTIN_SKIS)})")
    s.add_argument("--k", type=_float("--k"), default=DEFAULT_SNOW_STIFFNESS,
                   help="snow stiffness [N/m³] (default %(default)g)")
    s.add_argument("--Fz", type=_float("--Fz"), required=True, help="normal force [N]")
    g = s.add_mutually_exclusive_group()
    g.add_argument("--edging-angle", type=_float("--edging-angle"), default=None,
                   help="edging angle at the binding [deg] (default 0: schuss)")
    g.add_argument("--Mx", type=_float("--Mx"), default=None, help="edging moment [N m]")
    s.add_argument("--My", type=_float("--My"), default=0.0, help="forward-lean torque [N m]")
    s.add_argument("--n-elements", type=int, default=200, help="finite elements (default 200)")
    s.add_argument("--json", action="store_true", help="print one JSON object")
    s.set_defaults(func=cmd_solve)

    t = sub.add_parser("turn", help="equilibrium carved turn (or a sweep over traverse angles)")
    t.add_argument("ski", metavar="SKI", help="ski TOML file or built-in name")
    t.add_argument("--mass", type=_float("--mass"), required=True, help="skier mass [kg]")
    t.add_argument("--speed", type=_float("--speed"), required=True, help="speed [m/s]")
    t.add_argument("--slope", type=_float("--slope"), required=True, help="slope [deg]")
    t.add_argument("--traverse", default="90",
                   help="traverse angle [deg], or start:stop:step for a sweep (default 90)")
    t.add_argument("--k", type=_float("--k"), default=DEFAULT_SNOW_STIFFNESS,
                   help="snow stiffness [N/m³] (default %(default)g)")
    t.add_argument("--angulation", type=_float("--angulation"), default=0.0,
                   help="angulation [deg], >= 0 (default 0)")
    t.add_argument("--csv", default=None, help="write the sweep table to this CSV file")
    t.add_argument("--json", action="store_true", help="print JSON")
    t.set_defaults(func=cmd_turn)

    pp = sub.add_parser("paper", help="reproduce the paper's study of ski A and ski B")
    pp.add_argument("--out", default="skicarve-paper", help="output folder (default %(default)s)")
    pp.add_argument("--k", type=_float("--k"), default=None,
                    help="snow stiffness [N/m³] (default: the calibrated value)")
    pp.add_argument("--ski", action="append", default=None,
                    help="ski to study (repeatable; built-in name or TOML; default A and B)")
    pp.set_defaults(func=cmd_paper)
    return p


def cmd_paper(args) -> int:
    from .paper import run_study

    skis = args.ski or ["A", "B"]
    study = run_study([resolve_ski(s) for s in skis], out=Path(args.out), k=args.k,
                      progress=lambda msg: print(f"  {msg}", file=sys.stderr, flush=True))
    print(study.text_report)
    print(f"\nwritten to {Path(args.out).resolve()}/ (report.html, tables, figures)")
    return 0 if study.all_converged else EXIT_NOT_CONVERGED


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: --help, --version or a usage error
        return int(exc.code or 0)
    if args.command is None:
        parser.print_help()
        return EXIT_INPUT
    logging.basicConfig(level=logging.INFO if args.verbose else logging.ERROR,
                        format="%(levelname)s %(name)s: %(message)s")
    if getattr(args, "edging_angle", None) is None and getattr(args, "Mx", 0) is None:
        args.edging_angle = 0.0
    try:
        return args.func(args)
    except InputError as exc:
        print(f"skicarve: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except NoCarvedTurnError as exc:
        print(f"skicarve: no carved turn: {exc}", file=sys.stderr)
        return EXIT_NO_TURN


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
