"""``skicarve layup`` and ``skicarve fit-ei``: stiffness from a construction or a bending test."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..io.ski_files import load_ski
from ._common import (
    atomic_path,
    check_output,
    check_range,
    distinct_outputs,
    number,
    save_figure,
    write_csv,
)
from ._snow_ski import check_input_file

FIGURES = (".png", ".pdf", ".svg")


# ------------------------------------------------------------------------ layup
def register_layup(sub) -> None:
    ly = sub.add_parser("layup", help="EI, GJ and mass from a ski's construction; writes a ski file")
    ly.add_argument("layup", metavar="LAYUP", help="layup TOML file (see skicarve.stiffness)")
    ly.add_argument(
        "--out",
        default=None,
        help="ski TOML to write (default: the LAYUP file's name + _ski.toml, in the current folder)",
    )
    ly.add_argument("--plot", default=None, help="figure of EI, GJ and z0 along x (.png/.pdf/.svg)")
    ly.add_argument("--csv", default=None, help="write the per-station table as CSV")
    ly.add_argument(
        "--method",
        choices=("prandtl", "series"),
        default="prandtl",
        help="GJ from the Prandtl stress function (default) or the paper's rectangle series",
    )
    ly.set_defaults(func=cmd_layup, flags={"method": "--method"})


def cmd_layup(args) -> int:
    from ..analyses.stiffness import layup_to_ski
    from ..io.layup_files import load_layup
    from ..io.ski_files import save_ski
    from ..plotting import stiffness_figure

    src = check_input_file("LAYUP", args.layup)
    inputs = [("LAYUP", src)]
    # outputs go where the user runs the command (as every command's), not next to the input
    out = Path(args.out) if args.out is not None else Path(src.stem + "_ski.toml")
    out = check_output("--out", out, inputs=inputs, suffixes=(".toml",))
    plot = check_output("--plot", args.plot, inputs=inputs, suffixes=FIGURES)
    csv_path = check_output("--csv", args.csv, inputs=inputs, suffixes=(".csv",))
    distinct_outputs(("--out", out), ("--plot", plot), ("--csv", csv_path))
    lay = load_layup(src)
    ski, prof = layup_to_ski(lay, method=args.method)
    with atomic_path(out) as tmp:
        save_ski(ski, tmp)
    print(
        f"skicarve layup: {lay.name}: {len(lay.layers)} layers, {prof.x.size} stations, GJ by {args.method}"
    )
    print(
        f"{'x [m]':>7} {'d [mm]':>7} {'z0 [mm]':>7} {'EI [N m²]':>9} {'GJ [N m²]':>9} "
        f"{'GJ bounds':>17} {'series':>8} {'ρA [kg/m]':>9}"
    )
    for i in range(prof.x.size):
        print(
            f"{prof.x[i]:>7.3f} {prof.thickness[i] * 1e3:>7.2f} {prof.z0[i] * 1e3:>7.2f} "
            f"{prof.EI[i]:>9.1f} {prof.GJ[i]:>9.1f} {prof.GJ_lower[i]:>8.1f}–{prof.GJ_upper[i]:<8.1f} "
            f"{prof.GJ_series[i]:>8.1f} {prof.line_density[i]:>9.3f}"
        )
    print(
        f"  mass {ski.mass:.3f} kg, sidecut radius {ski.sidecut_radius:.2f} m, mean EI "
        f"{ski.mean_EI:.0f} N m²; ski file written to {out.resolve()}"
    )
    if csv_path:
        rows = [
            [
                f"{v:.6g}"
                for v in (
                    prof.x[i],
                    prof.thickness[i],
                    prof.z0[i],
                    prof.EI[i],
                    prof.GJ[i],
                    prof.GJ_lower[i],
                    prof.GJ_upper[i],
                    prof.GJ_series[i],
                    prof.line_density[i],
                )
            ]
            for i in range(prof.x.size)
        ]
        write_csv(
            csv_path,
            [
                "x_m",
                "thickness_m",
                "z0_m",
                "EI_Nm2",
                "GJ_Nm2",
                "GJ_lower_Nm2",
                "GJ_upper_Nm2",
                "GJ_series_Nm2",
                "line_density_kg_m",
            ],
            rows,
        )
    if plot:
        save_figure(stiffness_figure(prof, title=f"{lay.name}: stiffness from the layup"), plot)
        print(f"  figure written to {plot.resolve()}")
    return 0


# ----------------------------------------------------------------------- fit-ei
def register_fit_ei(sub) -> None:
    fe = sub.add_parser("fit-ei", help="EI(x) from a three-point bending test with two loads")
    fe.add_argument("data", metavar="CSV", help="columns x_m, deflection_F1_m, deflection_F2_m")
    fe.add_argument("--a", type=number, required=True, help="rear support position [m], -5 to 5")
    fe.add_argument("--b", type=number, required=True, help="front support position [m], -5 to 5")
    fe.add_argument("--p", type=number, required=True, help="load position [m], between a and b")
    fe.add_argument("--F1", type=number, required=True, help="smaller load [N], 0 to 1e5")
    fe.add_argument("--F2", type=number, required=True, help="larger load [N], F1 to 1e5")
    fe.add_argument(
        "--sigma-mm",
        type=number,
        default=None,
        help="noise of one deflection reading [mm], (0, 10] (default: estimated, GCV)",
    )
    fe.add_argument(
        "--into",
        default=None,
        metavar="SKI.toml",
        help="merge the fitted EI into this ski file (rewritten in place)",
    )
    fe.add_argument("--out", default=None, help="write x, EI, EI_sigma as CSV")
    fe.add_argument("--plot", default=None, help="figure of data, fit and EI (.png/.pdf/.svg)")
    fe.set_defaults(
        func=cmd_fit_ei,
        flags={"a": "--a", "b": "--b", "p": "--p", "F1": "--F1", "F2": "--F2", "sigma": "--sigma-mm"},
    )


def cmd_fit_ei(args) -> int:
    from ..analyses.bending import fit_bending_stiffness
    from ..io.bending_files import read_bending_csv
    from ..io.ski_files import save_ski
    from ..plotting import bending_figure

    check_range("--sigma-mm", args.sigma_mm, 0.0, 10.0, "mm", lo_open=True)
    data = check_input_file("CSV", args.data)
    into = check_input_file("--into", args.into) if args.into is not None else None
    if into is not None:
        check_output("--into", into, inputs=[("CSV", data)])
    inputs = [("CSV", data), ("--into", into)]
    out = check_output("--out", args.out, inputs=inputs)
    plot = check_output("--plot", args.plot, inputs=inputs, suffixes=FIGURES)
    distinct_outputs(("--out", out), ("--plot", plot), ("--into", into))
    x, d1, d2 = read_bending_csv(data)
    sigma = None if args.sigma_mm is None else args.sigma_mm * 1e-3
    ski = load_ski(into) if into is not None else None
    fit = fit_bending_stiffness(x, d1, d2, a=args.a, b=args.b, p=args.p, F1=args.F1, F2=args.F2, sigma=sigma)
    m = fit.reliable()
    print(f"skicarve fit-ei: {data.name}: {fit.x_data.size} points between the supports, ΔF = {fit.dF:g} N")
    reading = fit.sigma / math.sqrt(2.0)  # fit.sigma is that of the difference of two readings
    print(
        f"  smoothing by {fit.criterion.upper()}: {fit.dof:.1f} effective parameters, noise σ = "
        f"{reading * 1e3:.3f} mm per reading ({'given' if fit.sigma_given else 'estimated'}; "
        f"{fit.sigma * 1e3:.3f} mm for the difference), rms residual "
        f"{np.sqrt(np.mean(fit.residuals**2)) * 1e3:.3f} mm"
    )
    for note in fit.notes:
        print(f"  note: {note}")
    print(f"{'x [m]':>8} {'EI [N m²]':>10} {'± 2σ':>8}")
    for i in np.flatnonzero(m)[:: max(1, m.sum() // 15)]:
        print(f"{fit.x[i]:>8.3f} {fit.EI[i]:>10.1f} {2 * fit.EI_sigma[i]:>8.1f}")
    print(f"  EI at the load: {fit.EI_at_load:.1f} N m²; reliable range: the middle 80 % of [a, b]")
    if out:
        write_csv(
            out,
            ["x_m", "EI_Nm2", "EI_sigma_Nm2", "in_reliable_range"],
            [
                [f"{fit.x[i]:.6g}", f"{fit.EI[i]:.6g}", f"{fit.EI_sigma[i]:.6g}", int(m[i])]
                for i in range(fit.x.size)
            ],
        )
    if plot:
        save_figure(bending_figure(fit, title=f"{data.name}: three-point bending"), plot)
        print(f"  figure written to {plot.resolve()}")
    if into is not None and ski is not None:  # ski is the one loaded from --into
        merged = fit.merge_into(ski)
        with atomic_path(into) as tmp:
            save_ski(merged, tmp)
        print(f"  EI merged into {into.resolve()}")
    return 0
