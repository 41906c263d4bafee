"""Speed of the groove law (issue 15, item 1) against the linear law, in the same run.

Prints medians and the ratios groove / linear on the same code path; no pass/fail.
Run: ``python benchmarks/bench_groove.py [--repeat N]`` (``--help``: the options).

Cases (ski A, k = 1e8 N/m³, the groove law at its default k_u = 10 k):

1. one equilibrium, Fz = 1200 N at 45° edging, 200 elements (the groove law starts
   from the linear law's equilibrium, which it solves first);
2. one carved turn, 80 kg at 12 m/s on a 20° slope in the fall line.

Both laws are timed on both code paths: the compiled kernels (numba; the groove law's
in :mod:`skicarve.solvers._kernels.groove`) and the numpy code. The issue's target is a
ratio of at most 3 (with the compiled kernels, the default where numba is installed).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import skicarve as sc
from skicarve.solvers.backend import kernels


def median_time(fn, repeat):
    """Medians of the CPU time of the process and of the wall time [s], and the result.

    On a loaded machine the wall time of a long call includes the time the process
    waited for a core, more so the longer the call: the ratios use the CPU time."""
    cpu, wall = [], []
    out = None
    for _ in range(repeat):
        c, t = time.process_time(), time.perf_counter()
        out = fn()
        cpu.append(time.process_time() - c)
        wall.append(time.perf_counter() - t)
    return float(np.median(cpu)), float(np.median(wall)), out


def main(repeat: int = 5, compiled_only: bool = False) -> None:
    ski = sc.builtin_ski("A")
    lin = sc.LinearSnow(1e8)
    gro = sc.GrooveSnow(1e8)
    eq_kw = dict(Fz=1200.0, edging_angle_deg=45.0, n_elements=200)
    turn_kw = dict(mass=80.0, speed=12.0, slope_deg=20.0, traverse_deg=90.0)
    backends = ["auto", "numpy"] if kernels("auto") is not None else ["numpy"]
    if compiled_only:
        if kernels("auto") is None:
            raise SystemExit("bench_groove.py: --compiled-only needs the compiled kernels (numba)")
        backends = ["auto"]
    cases = (
        ("equilibrium", lambda snow, b: sc.equilibrium(ski, snow, backend=b, **eq_kw), 10),
        ("turn", lambda snow, b: sc.carved_turn(ski, snow, backend=b, **turn_kw), 1),
    )
    print(f"groove law (k_u = 10 k) against the linear law, ski A, k = 1e8 N/m³; medians of {repeat}+")
    print("CPU time of the process (wall time in brackets); the ratio of the CPU times")
    print(f"{'case':12s} {'path':9s} {'linear':>22s} {'groove':>24s} {'ratio':>7s}  radius lin / groove")
    for name, fn, more in cases:
        for b in backends:
            fn(lin, b)  # compile / warm caches
            fn(gro, b)
            c_lin, w_lin, r_lin = median_time(lambda: fn(lin, b), more * repeat)
            c_gro, w_gro, r_gro = median_time(lambda: fn(gro, b), repeat if b == "numpy" else more * repeat)
            rad = [r.turn_radius if name == "equilibrium" else r.radius for r in (r_lin, r_gro)]
            path = "compiled" if b == "auto" else "numpy"
            print(
                f"{name:12s} {path:9s} {c_lin * 1e3:8.2f} ms ({w_lin * 1e3:8.2f}) "
                f"{c_gro * 1e3:9.2f} ms ({w_gro * 1e3:9.2f}) {c_gro / c_lin:7.2f}"
                f"  {rad[0]:.3f} / {rad[1]:.3f} m"
            )


def _positive(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return n


def parse_args(argv=None) -> argparse.Namespace:
    """The command line (``--help``)."""
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        epilog="Prints medians of CPU and wall times and the ratios groove / linear; no pass/fail.",
    )
    ap.add_argument(
        "repeat_pos", nargs="?", type=_positive, default=None, metavar="REPEAT",
        help="the same as --repeat (the old positional form)",
    )  # fmt: skip
    ap.add_argument(
        "--repeat", type=_positive, default=5,
        help="timed calls per median (equilibria: 10 times as many); default 5",
    )  # fmt: skip
    ap.add_argument(
        "--compiled-only", action="store_true",
        help="time the compiled path only (the numpy path's groove turn takes seconds)",
    )  # fmt: skip
    args = ap.parse_args(argv)
    if args.repeat_pos is not None:
        args.repeat = args.repeat_pos
    return args


if __name__ == "__main__":
    a = parse_args()
    main(a.repeat, a.compiled_only)
