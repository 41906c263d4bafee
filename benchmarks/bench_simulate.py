"""Speed of the dynamic simulation (issue 16), medians measured in one run.

Prints medians and ratios; no pass/fail. Run: ``python benchmarks/bench_simulate.py``
(``--repeat N``, ``--quick`` skips the command-line case).

Cases (ski A, 80 kg, k = 1.5e8 N/m³ without yield pressure, SineEdging 40° with a period
of 4 s, so one turn is 2 s of skiing, 15° slope, 10 m/s start):

1. one turn from a cold start (the response table built from nothing), on the compiled
   kernels and on the numpy code; the issue's targets are 0.3 s and 1.5 s;
2. the marginal cost of a turn: (ten turns − one turn) / 9, the table mostly built;
3. table against direct equilibria (one per query, warm-started): one turn each, the
   "which wins" of the issue;
4. ``skicarve simulate A ... --turns 10 --out DIR`` as a command (a new process,
   including the import, the kernels' loading and the figures); the target is 10 s;
5. a run that carves and skids: the ``hard`` preset with the yielding law and its shear
   capacity, BalanceEdging (edging up to 75°), 20° slope, 8 m/s start, four turns of
   about 1.3–1.7 s each, with folds of the balanced carve in every turn: the time per
   turn (the skids and folds cost more right-hand sides than pure carving).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time

import numpy as np

import skicarve as sc
from skicarve.solvers.backend import kernels


def median_time(fn, repeat):
    ts, out = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return float(np.median(ts)), out


def run(n_turns, backend, response="table"):
    return sc.simulate(
        sc.builtin_ski("A"),
        sc.LinearSnow(1.5e8),
        sc.Skier(mass=80),
        slope_deg=15,
        start_speed=10,
        control=sc.SineEdging(amplitude_deg=40, period_s=4),
        n_turns=n_turns,
        response=response,
        backend=backend,
    )


def preset_run(backend):
    return sc.simulate(
        sc.builtin_ski("A"),
        sc.snow_preset("hard", law="yielding"),
        sc.Skier(mass=80),
        slope_deg=20,
        start_speed=8,
        control=sc.BalanceEdging(),
        n_turns=4,
        backend=backend,
    )


def main(repeat: int = 3, quick: bool = False) -> None:
    backends = (["numba"] if kernels("auto") is not None else []) + ["numpy"]
    print("skicarve.simulate, ski A, SineEdging 40° / 4 s (one turn = 2 s of skiing), medians")
    one = {}
    for b in backends:
        run(1, b)  # compile / warm caches
        t1, r1 = median_time(lambda b=b: run(1, b), repeat)
        t10, r10 = median_time(lambda b=b: run(10, b), max(1, repeat // 2))
        one[b] = t1
        print(
            f"  {b:6s}: one turn {t1:6.3f} s ({r1.n_equilibria} equilibria); ten turns {t10:6.3f} s "
            f"({r10.n_equilibria}); marginal turn {(t10 - t1) / 9:6.3f} s; "
            f"table error κ {r1.table_error['curvature']:.1e}, p {r1.table_error['pressure']:.1e}"
        )
    if len(one) == 2:
        print(f"  numpy / kernels, one turn: {one['numpy'] / one['numba']:.2f}")
    b = backends[0]
    td, rd = median_time(lambda: run(1, b, "direct"), 1)
    tt, rt = median_time(lambda: run(1, b, "table"), repeat)
    dv = abs(rd.speed[-1] - rt.speed[-1]) / rd.speed[-1]
    print(
        f"  direct equilibria ({b}): one turn {td:6.3f} s ({rd.n_equilibria} equilibria) against the table "
        f"{tt:6.3f} s: direct / table = {td / tt:.1f}; end speeds differ by {dv:.1e} (relative)"
    )
    for b in backends:
        tp, rp = median_time(lambda b=b: preset_run(b), max(1, repeat // 2))
        print(
            f"  {b:6s}: hard preset, balance, 4 turns: {tp:6.3f} s, {tp / len(rp.turns):6.3f} s per turn "
            f"({rp.n_equilibria} equilibria), carved {100 * rp.carved_share:.0f} %, status {rp.status}"
        )
    if quick:
        return
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "skicarve", "simulate", "A", "--k", "1.5e8", "--slope", "15"]
        cmd += ["--speed", "10", "--edging", "40", "--period", "4", "--turns", "10"]
        cmd += ["--out", f"{tmp}/out", "--csv", f"{tmp}/run.csv"]

        def command():
            subprocess.run(cmd, check=True, capture_output=True)

        tc, _ = median_time(command, max(1, repeat // 2))
    print(f"  command, ten turns with figures and report: {tc:6.2f} s (target 10 s)")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    main(a.repeat, a.quick)
