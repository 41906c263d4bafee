"""Speed of the groove law (issue 15, item 1) against the linear law, in the same run.

Prints medians and ratios; no pass/fail. Run: ``python benchmarks/bench_groove.py``.

Cases (ski A, k = 1e8 N/m³, the groove law at its default k_u = 10 k):

1. one equilibrium, Fz = 1200 N at 45° edging, 200 elements;
2. one carved turn, 80 kg at 12 m/s on a 20° slope in the fall line.

The groove law runs on the numpy path only (its semismooth Newton assembles the
non-local Jacobian with scipy.sparse); the linear law is timed on both paths, with
the compiled kernels (when numba is installed) and with the numpy code. The issue's
target is a ratio of at most 3.
"""

from __future__ import annotations

import time

import numpy as np

import skicarve as sc
from skicarve.solvers.backend import kernels


def median_time(fn, repeat):
    ts = []
    out = None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return float(np.median(ts)), out


def main(repeat: int = 5) -> None:
    ski = sc.builtin_ski("A")
    lin = sc.LinearSnow(1e8)
    gro = sc.GrooveSnow(1e8)
    eq_kw = dict(Fz=1200.0, edging_angle_deg=45.0, n_elements=200)
    turn_kw = dict(mass=80.0, speed=12.0, slope_deg=20.0, traverse_deg=90.0)
    rows = []
    have = kernels("auto") is not None
    for name, fn in (
        ("equilibrium", lambda snow, b: sc.equilibrium(ski, snow, backend=b, **eq_kw)),
        ("turn", lambda snow, b: sc.carved_turn(ski, snow, backend=b, **turn_kw)),
    ):
        fn(lin, "auto")  # compile / warm caches
        t_fast, r_lin = median_time(lambda: fn(lin, "auto"), 3 * repeat)
        fn(lin, "numpy")
        t_np, _ = median_time(lambda: fn(lin, "numpy"), 3 * repeat)
        fn(gro, "numpy")
        t_gro, r_gro = median_time(lambda: fn(gro, "numpy"), repeat)
        rows.append((name, have, t_fast, t_np, t_gro, r_lin, r_gro))
    print("groove law against the linear law (ski A, k = 1e8 N/m³, k_u = 10 k), medians")
    print(f"{'case':12s} {'linear':>12s} {'linear':>12s} {'groove':>12s} {'ratio':>10s} {'ratio':>10s}")
    print(f"{'':12s} {'(kernels)':>12s} {'(numpy)':>12s} {'(numpy)':>12s} {'/kernels':>10s} {'/numpy':>10s}")
    for name, have, t_fast, t_np, t_gro, r_lin, r_gro in rows:
        fast = f"{t_fast * 1e3:9.1f} ms" if have else "   (no numba)"
        ratio_fast = f"{t_gro / t_fast:10.1f}" if have else f"{'-':>10s}"
        print(
            f"{name:12s} {fast:>12s} {t_np * 1e3:9.1f} ms {t_gro * 1e3:9.1f} ms "
            f"{ratio_fast} {t_gro / t_np:10.1f}"
        )
        rad = (
            r_lin.turn_radius if name == "equilibrium" else r_lin.radius,
            r_gro.turn_radius if name == "equilibrium" else r_gro.radius,
        )
        print(f"{'':12s} radius: linear {rad[0]:.3f} m, groove {rad[1]:.3f} m")


if __name__ == "__main__":
    main()
