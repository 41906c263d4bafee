"""Speed of the bending fit (issue 14): BLAS threads limited to one, against the default.

Prints medians and their ratio, measured in the same run; no pass/fail.
Run: ``python benchmarks/bench_bending.py``.

The fit (:func:`skicarve.fit_bending_stiffness`) makes ~55 QR factorisations of
~200 x 60 matrices while it chooses the smoothing. With OpenBLAS's default thread
count they fight over the cores; ``skicarve.analyses.bending.BLAS_THREADS = 1`` (the default,
through threadpoolctl) runs them on one thread. The case is the tests' synthetic one:
1 cm stations, ΔF = 200 N, 0.02 mm noise, a ski-like EI from 120 to 600 N m².
"""

from __future__ import annotations

import os
import time

import numpy as np

import skicarve as sc
from skicarve.analyses import bending
from skicarve.analyses.bending import three_point_moment

A, B, P, F1, F2 = -0.70, 0.75, 0.0, 50.0, 250.0


def ei_true(x):
    return 120.0 + 480.0 * np.exp(-((x / 0.35) ** 2))


def deflection(F, x):
    """δ'' = −M/EI integrated twice (trapezoid, fine grid), δ = 0 at the supports."""
    xf = np.linspace(A, B, 40001)
    d2 = -three_point_moment(xf, A, B, P, F) / ei_true(xf)
    d1 = np.concatenate([[0.0], np.cumsum(0.5 * (d2[1:] + d2[:-1]) * np.diff(xf))])
    d0 = np.concatenate([[0.0], np.cumsum(0.5 * (d1[1:] + d1[:-1]) * np.diff(xf))])
    d0 -= d0[0] + (d0[-1] - d0[0]) * (xf - A) / (B - A)
    return np.interp(x, xf, d0)


def main(repeat: int = 7) -> None:
    x = np.round(np.arange(-0.80, 0.855, 0.01), 4)
    rng = np.random.default_rng(1)
    d1 = deflection(F1, x) + rng.normal(0, 0.02e-3, x.size)
    d2 = deflection(F2, x) + rng.normal(0, 0.02e-3, x.size)
    try:
        import threadpoolctl

        info = [
            (i["internal_api"], i["num_threads"])
            for i in threadpoolctl.threadpool_info()
            if i["user_api"] == "blas"
        ]
    except ImportError:
        info = "threadpoolctl not installed: both rows run with the BLAS default"
    print(f"cores: {os.cpu_count()}, BLAS: {info}")
    times: dict[object, list[float]] = {None: [], 1: []}
    for _ in range(repeat):  # interleaved, so that the machine's drift hits both alike
        for threads in times:
            bending.BLAS_THREADS = threads
            t = time.perf_counter()
            sc.fit_bending_stiffness(x, d1, d2, a=A, b=B, p=P, F1=F1, F2=F2, sigma=0.02e-3)
            times[threads].append(time.perf_counter() - t)
    bending.BLAS_THREADS = 1
    t_def, t_one = (float(np.median(times[k])) for k in (None, 1))
    print(f"one bending fit, BLAS default threads: {t_def * 1e3:8.1f} ms (median of {repeat})")
    print(f"one bending fit, 1 BLAS thread:        {t_one * 1e3:8.1f} ms")
    print(f"ratio default / 1 thread: {t_def / t_one:.1f}x")


if __name__ == "__main__":
    main()
