"""Benchmark: the carving diagram (issue: carve or skid), target ≤ 30 s for 40 × 37 cells.

Prints the wall time of the default 40 speeds × 37 traverse angles for ski A on the
"hard" preset, the time per cell, and as the baseline measured in the same run the
median time of single cold carved turns (no warm start) on a sample of the cells.

    python benchmarks/bench_diagram.py [--repeat N]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import skicarve as sc
from skicarve.analyses.limits import carving_diagram, carving_limit
from skicarve.model.snow import snow_preset


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=1, help="diagram repeats (median)")
    ap.add_argument("--snow", default="hard")
    args = ap.parse_args()
    ski = sc.builtin_ski("A")
    snow = snow_preset(args.snow)
    times, diag = [], None
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        diag = carving_diagram(ski, snow, mass=80, slope_deg=20)
        times.append(time.perf_counter() - t0)
    n = diag.max_pressure.size
    med = statistics.median(times)
    carved = int((diag.status == 0).sum())
    print(
        f"carving diagram, ski A, snow {args.snow!r}: {diag.traverse_deg.size} x {diag.speed.size} "
        f"= {n} cells ({carved} carved, {(diag.status == 1).sum()} no carved turn, "
        f"{(diag.status == 2).sum()} no equilibrium)"
    )
    print(f"  wall time (median of {len(times)}): {med:.2f} s   target 30 s   -> {med / 30:.2f} of target")
    print(f"  per cell: {1e3 * med / n:.2f} ms; per carved cell: {1e3 * med / max(carved, 1):.2f} ms")
    # baseline: cold single turns on a sample of the carved cells
    rng = np.random.default_rng(1)
    ii, jj = np.nonzero(diag.status == 0)
    pick = rng.choice(ii.size, size=min(25, ii.size), replace=False)
    cold = []
    for p in pick:
        b, v = float(diag.traverse_deg[ii[p]]), float(diag.speed[jj[p]])
        t0 = time.perf_counter()
        sc.carved_turn(ski, snow, mass=80, speed=v, slope_deg=20, traverse_deg=b)
        cold.append(time.perf_counter() - t0)
    cold_ms = 1e3 * statistics.median(cold)
    warm_ms = 1e3 * med / max(carved, 1)
    print(
        f"  baseline, cold carved_turn on {len(cold)} sampled cells: median {cold_ms:.2f} ms "
        f"-> warm-started diagram is {cold_ms / warm_ms:.2f}x faster per carved cell"
    )
    t0 = time.perf_counter()
    lims = [carving_limit(ski, snow, 80, 20, b) for b in (0.0, 45.0, 90.0, 135.0, 180.0)]
    dt = time.perf_counter() - t0
    print(
        f"  carving_limit at 5 traverse angles: {dt:.2f} s ({1e3 * dt / 5:.0f} ms each, "
        f"{np.mean([lim.evaluations for lim in lims]):.0f} turns each)"
    )


if __name__ == "__main__":
    main()
