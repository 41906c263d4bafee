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

import numpy as np

from . import __version__, _kernels
from ._errors import InputError, NoCarvedTurnError
from .analyses.equilibrium import equilibrium
from .builtin import BUILTIN_SKIS, builtin_ski
from .io.ski_files import load_ski
from .model.constants import DEFAULT_SNOW_STIFFNESS
from .model.ski import Ski
from .model.snow import SNOW_PRESETS, SnowLaw, make_snow, snow_preset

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


def print_table(rows: list[tuple[str, str]], out=None) -> None:
    out = sys.stdout if out is None else out
    width = max(len(r[0]) for r in rows)
    for name, val in rows:
        print(f"  {name:<{width}}  {val}", file=out)


def _json_value(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def add_snow_args(p: argparse.ArgumentParser, *, default_k: str = f"{DEFAULT_SNOW_STIFFNESS:g}") -> None:
    """--snow PRESET, --k, --yield-pressure, --law."""
    g = p.add_argument_group("snow")
    g.add_argument("--snow", default=None, metavar="PRESET",
                   help=f"named snow with k and yield pressure: {', '.join(SNOW_PRESETS)}")
    g.add_argument("--k", type=_float("--k"), default=None,
                   help=f"snow stiffness [N/m³] (default: the preset's, else {default_k})")
    g.add_argument("--yield-pressure", type=_float("--yield-pressure"), default=None,
                   metavar="KPA", help="yield pressure of the snow [kPa] (default: the preset's; "
                                       "none without a preset)")
    g.add_argument("--unloading-stiffness", type=_float("--unloading-stiffness"), default=None,
                   metavar="N/M3",
                   help="groove law: unloading stiffness k_u [N/m³], at least k (default 10 k)")
    g.add_argument("--law", choices=("linear", "yielding", "groove"), default="linear",
                   help="snow law: linear (with the yield check), yielding, p = min(k e, p_y), "
                        "or groove, the snow remembers the stations ahead (default linear)")


def snow_from_args(args, default_k: float = DEFAULT_SNOW_STIFFNESS) -> SnowLaw:
    """The snow law named by the --snow/--k/--yield-pressure/--law options."""
    py = None if args.yield_pressure is None else args.yield_pressure * 1e3
    if py is not None and py <= 0:
        raise InputError("--yield-pressure", f"expected (0, 1e6] kPa, got {args.yield_pressure:g}")
    if args.law == "groove" or getattr(args, "unloading_stiffness", None) is not None:
        return _groove_from_args(args, py, default_k)
    if args.snow is not None:
        return snow_preset(args.snow, law=args.law, k=args.k, yield_pressure=py)
    if args.law == "yielding" and py is None:
        raise InputError("--yield-pressure", "the yielding law needs --yield-pressure (kPa) or --snow")
    return make_snow(args.law, k=default_k if args.k is None else args.k, yield_pressure=py)


def _groove_from_args(args, py, default_k) -> SnowLaw:
    """GrooveSnow from --law groove, --unloading-stiffness and the other snow options."""
    from .model.groove import GrooveSnow

    if args.law != "groove":
        raise InputError("--unloading-stiffness", "is an option of --law groove")
    k = args.k
    if args.snow is not None:
        preset = snow_preset(args.snow, k=args.k, yield_pressure=py)
        k, py = preset.k, preset.yield_pressure
    k = default_k if k is None else k
    try:
        return GrooveSnow(k, args.unloading_stiffness, yield_pressure=py)
    except InputError as err:
        if err.field == "unloading_stiffness":
            raise InputError("--unloading-stiffness", str(err).split(": ", 1)[1]) from None
        raise


def describe_snow(snow: SnowLaw) -> str:
    txt = f"k = {snow.k:.3g} N/m³"
    if snow.yield_pressure is not None:
        txt += f", p_y = {snow.yield_pressure / 1e3:.0f} kPa"
    if type(snow).__name__ != "LinearSnow":
        txt += f" ({type(snow).__name__})"
    return txt


def verdict_rows(res) -> list[tuple[str, str]]:
    if res.yield_pressure is None:
        return []
    return [("verdict", res.verdict())]


#: Loading the compiled kernels costs ~0.7 s per process; they save ~7 ms per carved turn
#: (benchmarks/bench_turn_paper.py with and without them), so commands use them only for
#: more than KERNEL_LOAD_S / TURN_SAVING_S turns (unless SKICARVE_NUMBA says otherwise).
KERNEL_LOAD_S = 0.7
TURN_SAVING_S = 0.007


def _prefer_kernels(n_turns: int) -> None:
    """Use the compiled kernels if a command's ``n_turns`` carved turns repay loading them."""
    _kernels.prefer(n_turns * TURN_SAVING_S > KERNEL_LOAD_S)


def cmd_solve(args) -> int:
    # one FE equilibrium is done before the compiled kernels are loaded; the shooting
    # methods, 10x faster compiled, repay the load
    _kernels.prefer(args.method != "fem")
    ski = resolve_ski(args.ski)
    snow = snow_from_args(args)
    res = equilibrium(ski, snow, Fz=args.Fz, My=args.My, Mx=args.Mx,
                      edging_angle_deg=args.edging_angle if args.Mx is None else None,
                      n_elements=args.n_elements, method=args.method)
    if args.json:
        print(json.dumps({k: _json_value(v) for k, v in res.summary().items()}))
    else:
        print(f"skicarve solve: {ski.name} on {describe_snow(snow)}")
        if not res.converged:
            print_table([("converged", f"NO ({res.message})"),
                         ("Newton iterations", _fmt(res.iterations))])
            print(f"skicarve: solver did not converge: {res.message}", file=sys.stderr)
            return EXIT_NOT_CONVERGED
        print_table([
            ("converged", _fmt(res.converged) + ("" if res.converged else f" ({res.message})")),
            ("solver", f"{res.method}, {res.iterations} Newton iterations"),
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
            *verdict_rows(res),
        ])
    if not res.converged:
        print(f"skicarve: solver did not converge: {res.message}", file=sys.stderr)
        return EXIT_NOT_CONVERGED
    return 0


def write_csv_rows(path, rows: list[dict]) -> None:
    """One CSV row per dict, the header from the first (just ``traverse_deg`` if none)."""
    import csv

    with open(path, "w", newline="", encoding="utf-8") as fh:
        wr = csv.DictWriter(fh, fieldnames=list(rows[0]) if rows else ["traverse_deg"])
        wr.writeheader()
        wr.writerows(rows)


def _add_skier_args(p: argparse.ArgumentParser, *, speed: bool, traverse: str,
                    traverse_help: str) -> None:
    """SKI, --mass, [--speed], --slope, --traverse, --angulation (turn, limit, diagram)."""
    p.add_argument("ski", metavar="SKI", help="ski TOML file or built-in name")
    p.add_argument("--mass", type=_float("--mass"), required=True, help="skier mass [kg]")
    if speed:
        p.add_argument("--speed", type=_float("--speed"), required=True, help="speed [m/s]")
    p.add_argument("--slope", type=_float("--slope"), required=True, help="slope [deg]")
    p.add_argument("--traverse", default=traverse, help=traverse_help)
    p.add_argument("--angulation", type=_float("--angulation"), default=0.0,
                   help="angulation [deg], >= 0 (default 0)")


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
    from .analyses.turn import carved_turn, turn_sweep

    ski = resolve_ski(args.ski)
    snow = snow_from_args(args)
    angles = parse_angles(args.traverse)
    _prefer_kernels(len(angles))
    if len(angles) == 1:
        t = carved_turn(ski, snow, mass=args.mass, speed=args.speed, slope_deg=args.slope,
                        traverse_deg=angles[0], angulation_deg=args.angulation)
        if args.json:
            print(json.dumps({k: _json_value(v) for k, v in t.summary().items()}))
        else:
            print(f"skicarve turn: {ski.name}, {args.mass:g} kg at {args.speed:g} m/s, slope "
                  f"{args.slope:g}°, traverse {angles[0]:g}°, {describe_snow(snow)}")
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
                *verdict_rows(t.equilibrium),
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
        write_csv_rows(args.csv, rows)
    if args.json:
        print(json.dumps({"turns": rows, "stopped_at_deg": sweep.stopped_at,
                          "stop_reason": sweep.stop_reason}))
    else:
        yc = snow.yield_pressure is not None
        print(f"{'β [deg]':>8} {'r [m]':>8} {'φ [deg]':>8} {'Mx [N m]':>9} {'A_c/A':>7} "
              f"{'p_max [kPa]':>11} ok" + ("  verdict" if yc else ""))
        for b, t in zip(sweep.traverse_deg, sweep.turns, strict=True):
            print(f"{b:>8.1f} {_fmt(t.radius, '', 4):>8} {t.edging_angle_deg:>8.1f} "
                  f"{t.edging_moment:>9.1f} {t.contact_ratio:>7.3f} {t.max_pressure / 1e3:>11.0f} "
                  f"{'yes' if t.converged else 'NO ':<3}" + (f"  {t.verdict()}" if yc else ""))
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
    add_snow_args(s)
    s.add_argument("--Fz", type=_float("--Fz"), required=True, help="normal force [N]")
    g = s.add_mutually_exclusive_group()
    g.add_argument("--edging-angle", type=_float("--edging-angle"), default=None,
                   help="edging angle at the binding [deg] (default 0: schuss)")
    g.add_argument("--Mx", type=_float("--Mx"), default=None, help="edging moment [N m]")
    s.add_argument("--My", type=_float("--My"), default=0.0, help="forward-lean torque [N m]")
    s.add_argument("--n-elements", type=int, default=200, help="finite elements (default 200)")
    s.add_argument("--method", choices=("fem", "shooting", "multiple-shooting"), default="fem",
                   help="solver: finite elements (default), the paper's simple shooting, or "
                        "multiple shooting")
    s.add_argument("--json", action="store_true", help="print one JSON object")
    s.set_defaults(func=cmd_solve)

    t = sub.add_parser("turn", help="equilibrium carved turn (or a sweep over traverse angles)")
    _add_skier_args(t, speed=True, traverse="90",
                    traverse_help="traverse angle [deg], or start:stop:step for a sweep (default 90)")
    add_snow_args(t)
    t.add_argument("--csv", default=None, help="write the sweep table to this CSV file")
    t.add_argument("--json", action="store_true", help="print JSON")
    t.set_defaults(func=cmd_turn)

    pp = sub.add_parser("paper", help="reproduce the paper's study of ski A and ski B")
    pp.add_argument("--out", default="skicarve-paper", help="output folder (default %(default)s)")
    pp.add_argument("--k", type=_float("--k"), default=None,
                    help="snow stiffness [N/m³] (default: the calibrated value)")
    pp.add_argument("--ski", action="append", default=None,
                    help="ski to study (repeatable; built-in name or TOML; default A and B)")
    pp.add_argument("--yield-pressure", type=_float("--yield-pressure"), default=40.0, metavar="KPA",
                    help="yield pressure for the carve-or-skid check [kPa] (default %(default)g, the "
                         "paper's soft snow)")
    pp.add_argument("--no-yield-check", action="store_true", help="skip the yield check and Fig. 14")
    pp.set_defaults(func=cmd_paper)

    lim = sub.add_parser("limit", help="highest carving speed before the snow yields, per traverse angle")
    _add_skier_args(lim, speed=False, traverse="0:180:15",
                    traverse_help="traverse angle [deg] or start:stop:step (default %(default)s)")
    add_snow_args(lim)
    lim.add_argument("--csv", default=None, help="write the table to this CSV file")
    lim.add_argument("--json", action="store_true", help="print JSON")
    lim.set_defaults(func=cmd_limit)

    dg = sub.add_parser("diagram", help="carving diagram: max pressure over speed and traverse angle")
    _add_skier_args(dg, speed=False, traverse="0:180:5",
                    traverse_help="traverse angles start:stop:step [deg] (default %(default)s)")
    dg.add_argument("--speeds", default=None, metavar="START:STOP:N",
                    help="N speeds from START to STOP [m/s] (default 40 from 1 m/s to 5%% past the "
                         "skiing-equation limit)")
    add_snow_args(dg)
    dg.add_argument("--out", default="diagram.png", help="figure file (default %(default)s)")
    dg.add_argument("--csv", default=None, help="also write the grid as CSV (one row per cell)")
    dg.add_argument("--quiet", action="store_true", help="no progress bar")
    dg.set_defaults(func=cmd_diagram)

    ly = sub.add_parser("layup", help="EI, GJ and mass from a ski's construction; writes a ski file")
    ly.add_argument("layup", metavar="LAYUP", help="layup TOML file (see skicarve.stiffness)")
    ly.add_argument("--out", default=None, help="ski TOML to write (default: LAYUP name + _ski.toml)")
    ly.add_argument("--plot", default=None, help="figure of EI, GJ and z0 along x (.png/.pdf/.svg)")
    ly.add_argument("--csv", default=None, help="write the per-station table as CSV")
    ly.add_argument("--method", choices=("prandtl", "series"), default="prandtl",
                    help="GJ from the Prandtl stress function (default) or the paper's rectangle series")
    ly.set_defaults(func=cmd_layup)

    fe = sub.add_parser("fit-ei", help="EI(x) from a three-point bending test with two loads")
    fe.add_argument("data", metavar="CSV", help="columns x_m, deflection_F1_m, deflection_F2_m")
    fe.add_argument("--a", type=_float("--a"), required=True, help="rear support position [m]")
    fe.add_argument("--b", type=_float("--b"), required=True, help="front support position [m]")
    fe.add_argument("--p", type=_float("--p"), required=True, help="load position [m]")
    fe.add_argument("--F1", type=_float("--F1"), required=True, help="smaller load [N]")
    fe.add_argument("--F2", type=_float("--F2"), required=True, help="larger load [N]")
    fe.add_argument("--sigma-mm", type=_float("--sigma-mm"), default=None,
                    help="noise of one deflection reading [mm] (default: estimated, GCV)")
    fe.add_argument("--into", default=None, metavar="SKI.toml",
                    help="merge the fitted EI into this ski file (rewritten in place)")
    fe.add_argument("--out", default=None, help="write x, EI, EI_sigma as CSV")
    fe.add_argument("--plot", default=None, help="figure of data, fit and EI (.png/.pdf/.svg)")
    fe.set_defaults(func=cmd_fit_ei)

    ex = sub.add_parser("explore", help="interactive explorer in the browser (needs skicarve[explorer])")
    ex.add_argument("--port", type=int, default=5006, help="port on 127.0.0.1 (default %(default)s)")
    ex.add_argument("--no-browser", action="store_true", help="do not open a browser")
    ex.set_defaults(func=cmd_explore)
    return p


def cmd_explore(args) -> int:
    from .explorer import serve

    serve(args.port, open_browser=not args.no_browser,
          ready=lambda url: print(f"skicarve explorer: {url} (Ctrl+C to stop)", flush=True))
    return 0


def _check_figure_path(name: str, path: str | None) -> Path | None:
    if path is None:
        return None
    out = Path(path)
    if out.suffix.lower() not in (".png", ".pdf", ".svg"):
        raise InputError(name, f"expected a .png, .pdf or .svg file, got {path!r}")
    return out


def cmd_layup(args) -> int:
    from .analyses.stiffness import layup_to_ski
    from .io.layup_files import load_layup
    from .plotting import stiffness_figure

    plot = _check_figure_path("--plot", args.plot)
    lay = load_layup(args.layup)
    ski, prof = layup_to_ski(lay, method=args.method)
    out = Path(args.out) if args.out else Path(args.layup).with_name(Path(args.layup).stem + "_ski.toml")
    ski.to_toml(out)
    print(f"skicarve layup: {lay.name}: {len(lay.layers)} layers, {prof.x.size} stations, "
          f"GJ by {args.method}")
    print(f"{'x [m]':>7} {'d [mm]':>7} {'z0 [mm]':>7} {'EI [N m²]':>9} {'GJ [N m²]':>9} "
          f"{'GJ bounds':>17} {'series':>8} {'ρA [kg/m]':>9}")
    for i in range(prof.x.size):
        print(f"{prof.x[i]:>7.3f} {prof.thickness[i] * 1e3:>7.2f} {prof.z0[i] * 1e3:>7.2f} "
              f"{prof.EI[i]:>9.1f} {prof.GJ[i]:>9.1f} {prof.GJ_lower[i]:>8.1f}–{prof.GJ_upper[i]:<8.1f} "
              f"{prof.GJ_series[i]:>8.1f} {prof.line_density[i]:>9.3f}")
    print(f"  mass {ski.mass:.3f} kg, sidecut radius {ski.sidecut_radius:.2f} m, mean EI "
          f"{ski.mean_EI:.0f} N m²; ski file written to {out.resolve()}")
    if args.csv:
        import csv

        with open(args.csv, "w", newline="", encoding="utf-8") as fh:
            wr = csv.writer(fh)
            wr.writerow(["x_m", "thickness_m", "z0_m", "EI_Nm2", "GJ_Nm2", "GJ_lower_Nm2",
                         "GJ_upper_Nm2", "GJ_series_Nm2", "line_density_kg_m"])
            for i in range(prof.x.size):
                wr.writerow([f"{v:.6g}" for v in (prof.x[i], prof.thickness[i], prof.z0[i], prof.EI[i],
                                                  prof.GJ[i], prof.GJ_lower[i], prof.GJ_upper[i],
                                                  prof.GJ_series[i], prof.line_density[i])])
    if plot:
        stiffness_figure(prof, title=f"{lay.name}: stiffness from the layup").savefig(plot, dpi=120)
        print(f"  figure written to {plot.resolve()}")
    return 0


def cmd_fit_ei(args) -> int:
    from .analyses.bending import fit_bending_stiffness
    from .io.bending_files import read_bending_csv
    from .plotting import bending_figure

    plot = _check_figure_path("--plot", args.plot)
    x, d1, d2 = read_bending_csv(args.data)
    sigma = None
    if args.sigma_mm is not None:
        if not 0 < args.sigma_mm <= 10:
            raise InputError("--sigma-mm", f"expected (0, 10] mm, got {args.sigma_mm:g}")
        sigma = args.sigma_mm * 1e-3
    ski = load_ski(args.into) if args.into else None
    fit = fit_bending_stiffness(x, d1, d2, a=args.a, b=args.b, p=args.p, F1=args.F1, F2=args.F2,
                                sigma=sigma)
    m = fit.reliable()
    print(f"skicarve fit-ei: {Path(args.data).name}: {fit.x_data.size} points between the supports, "
          f"ΔF = {fit.dF:g} N")
    print(f"  smoothing by {fit.criterion.upper()}: {fit.dof:.1f} effective parameters, noise σ = "
          f"{fit.sigma * 1e3:.3f} mm ({'given' if fit.sigma_given else 'estimated'}), rms residual "
          f"{np.sqrt(np.mean(fit.residuals**2)) * 1e3:.3f} mm")
    for note in fit.notes:
        print(f"  note: {note}")
    print(f"{'x [m]':>8} {'EI [N m²]':>10} {'± 2σ':>8}")
    for i in np.flatnonzero(m)[::max(1, m.sum() // 15)]:
        print(f"{fit.x[i]:>8.3f} {fit.EI[i]:>10.1f} {2 * fit.EI_sigma[i]:>8.1f}")
    print(f"  EI at the load: {fit.EI_at_load:.1f} N m²; reliable range: the middle 80 % of [a, b]")
    if args.out:
        import csv

        with open(args.out, "w", newline="", encoding="utf-8") as fh:
            wr = csv.writer(fh)
            wr.writerow(["x_m", "EI_Nm2", "EI_sigma_Nm2", "in_reliable_range"])
            for i in range(fit.x.size):
                wr.writerow([f"{fit.x[i]:.6g}", f"{fit.EI[i]:.6g}", f"{fit.EI_sigma[i]:.6g}", int(m[i])])
    if plot:
        bending_figure(fit, title=f"{Path(args.data).name}: three-point bending").savefig(plot, dpi=120)
        print(f"  figure written to {plot.resolve()}")
    if ski is not None:
        merged = fit.merge_into(ski)
        merged.to_toml(args.into)
        print(f"  EI merged into {Path(args.into).resolve()}")
    return 0


def parse_speeds(text: str) -> list[float]:
    """``start:stop:n`` [m/s], n >= 2 points."""
    parts = text.split(":")
    try:
        a, b, n = float(parts[0]), float(parts[1]), int(parts[2])
        if len(parts) != 3:
            raise ValueError
    except (ValueError, IndexError):
        raise InputError("--speeds", f"expected START:STOP:N in m/s (N an integer), got {text!r}") from None
    if not (0 < a < b <= 60 and 2 <= n <= 1000):
        raise InputError("--speeds", f"expected 0 < START < STOP <= 60 m/s and N in [2, 1000], got {text!r}")
    return [a + (b - a) * i / (n - 1) for i in range(n)]


def cmd_limit(args) -> int:
    from .analyses.limits import carving_limit

    ski = resolve_ski(args.ski)
    snow = snow_from_args(args)
    angles = parse_angles(args.traverse)
    if snow.yield_pressure is None:
        raise InputError("--snow", "the carving limit needs a yield pressure: give --snow PRESET or "
                                   "--yield-pressure KPA")
    rows = []
    _prefer_kernels(11 * len(angles))  # a carving limit takes about 11 turns
    bar = _progress(len(angles) > 5 and not args.json and sys.stderr.isatty())
    for i, b in enumerate(angles):
        lim = carving_limit(ski, snow, args.mass, args.slope, b, angulation_deg=args.angulation)
        rows.append(lim.summary())
        if bar:
            bar(i + 1, len(angles))
    if args.csv:
        write_csv_rows(args.csv, rows)
    if args.json:
        print(json.dumps([{k: _json_value(v) for k, v in r.items()} for r in rows]))
        return 0
    print(f"skicarve limit: {ski.name}, {args.mass:g} kg, slope {args.slope:g}°, {describe_snow(snow)}")
    print(f"{'β [deg]':>8} {'v_limit [m/s]':>13} {'limited by':<21} {'p_max [kPa]':>11} {'r [m]':>7} "
          f"{'φ [deg]':>7} {'v_seq [m/s]':>11}")
    for r in rows:
        print(f"{r['traverse_deg']:>8.1f} {_fmt(r['limit_speed_m_s'], '', 4):>13} {r['limited_by']:<21} "
              f"{_fmt(r['max_pressure_kPa'], '', 4):>11} {_fmt(r['turn_radius_m'], '', 4):>7} "
              f"{_fmt(r['edging_angle_deg'], '', 3):>7} {r['skiing_equation_limit_m_s']:>11.3f}")
    return 0


def cmd_diagram(args) -> int:
    from .analyses.limits import DIAGRAM_SPEEDS, carving_diagram
    from .plotting import diagram_figure

    ski = resolve_ski(args.ski)
    snow = snow_from_args(args)
    speeds = None if args.speeds is None else parse_speeds(args.speeds)
    angles = parse_angles(args.traverse)
    out = _check_figure_path("--out", args.out)
    _prefer_kernels(len(angles) * (DIAGRAM_SPEEDS if speeds is None else len(speeds)))
    diag = carving_diagram(ski, snow, mass=args.mass, slope_deg=args.slope, speeds=speeds,
                           traverse_deg=angles, angulation_deg=args.angulation,
                           progress=None if args.quiet else _progress(True))
    fig = diagram_figure(diag)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    if args.csv:
        import csv

        with open(args.csv, "w", newline="", encoding="utf-8") as fh:
            wr = csv.writer(fh)
            wr.writerow(["traverse_deg", "speed_m_s", "max_pressure_kPa", "status"])
            names = {0: "carved", 1: "no carved turn (skiing equation)", 2: "no equilibrium"}
            for i, b in enumerate(diag.traverse_deg):
                for j, v in enumerate(diag.speed):
                    p = diag.max_pressure[i, j]
                    wr.writerow([f"{b:g}", f"{v:.4g}", "" if not math.isfinite(p) else f"{p / 1e3:.2f}",
                                 names[int(diag.status[i, j])]])
    n = diag.status.size
    print(f"skicarve diagram: {ski.name}, {args.mass:g} kg, slope {args.slope:g}°, {describe_snow(snow)}")
    print(f"  {diag.traverse_deg.size} traverse angles x {diag.speed.size} speeds in {diag.seconds:.1f} s "
          f"({diag.per_cell_ms:.1f} ms per cell)")
    print(f"  carved: {(diag.status == 0).sum()}/{n} cells; no carved turn: {(diag.status == 1).sum()}; "
          f"no equilibrium: {(diag.status == 2).sum()}")
    if snow.yield_pressure is not None:
        ok = np.isfinite(diag.max_pressure)
        print(f"  snow yields in {(diag.max_pressure[ok] > snow.yield_pressure).sum()} of the "
              f"{ok.sum()} carved cells")
    print(f"  written to {out.resolve()}")
    return 0


def cmd_paper(args) -> int:
    import matplotlib

    matplotlib.use("Agg")  # files only: the CLI chooses the backend, the library never does
    from .paper import run_study

    skis = args.ski or ["A", "B"]
    _prefer_kernels(7 * len(skis))  # schuss and 6 turns per ski (the figures take the time)
    py = None if args.no_yield_check else args.yield_pressure * 1e3
    if py is not None and not 0 < py <= 1e9:
        raise InputError("--yield-pressure", f"expected (0, 1e6] kPa, got {args.yield_pressure:g}")
    study = run_study([resolve_ski(s) for s in skis], out=Path(args.out), k=args.k, yield_pressure=py,
                      ski_sources=skis, progress=lambda msg: print(f"  {msg}", file=sys.stderr, flush=True))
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
    kernels_enabled = _kernels.ENABLED  # commands may prefer the numpy code (cmd_solve)
    try:
        return args.func(args)
    except InputError as exc:
        print(f"skicarve: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except NoCarvedTurnError as exc:
        print(f"skicarve: no carved turn: {exc}", file=sys.stderr)
        return EXIT_NO_TURN
    finally:
        _kernels.ENABLED = kernels_enabled


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
