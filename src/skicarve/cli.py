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
    return p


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
