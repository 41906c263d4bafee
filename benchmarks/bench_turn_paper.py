"""Speed of the carved-turn solver and of the paper study (medians; no pass/fail).

Run: ``python benchmarks/bench_turn_paper.py``.

- one equilibrium carved turn at 200 elements (ski A, 9 m/s, 90°), secant solver,
  against the paper's plain fixed-point iteration in the same run (time and outer
  iterations);
- a 37-angle sweep across a whole turn;
- the paper study: compute only, and the whole job with figures and report.
"""

import tempfile
import time

import numpy as np

import skicarve as sc
from skicarve.paper import run_study


def med(fn, n):
    ts, out = [], None
    for _ in range(n):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return float(np.median(ts)), out


def main():
    ski = sc.builtin_ski("A")
    sc.carved_turn(ski, mass=80, speed=9, slope_deg=20, traverse_deg=90)
    print("carved turns, ski A, 80 kg, 20° slope (medians)")
    print(f"  {'case':<18} {'secant [ms]':>11} {'outer it':>8} {'fixed-point [ms]':>16} {'outer it':>8}")
    for v, b in ((9, 45), (9, 90), (9, 135), (10, 135)):
        ts, a = med(lambda v=v, b=b: sc.carved_turn(ski, mass=80, speed=v, slope_deg=20, traverse_deg=b), 7)
        tf, f = med(
            lambda v=v, b=b: sc.carved_turn(
                ski, mass=80, speed=v, slope_deg=20, traverse_deg=b, method="fixed-point"
            ),
            3,
        )
        print(
            f"  {f'{v} m/s, {b}°':<18} {ts * 1e3:>11.1f} {a.iterations:>8} {tf * 1e3:>16.1f} "
            f"{f.iterations:>8}"
        )
    t, sw = med(
        lambda: sc.turn_sweep(ski, mass=80, speed=9, slope_deg=20, traverse_deg=np.linspace(0, 180, 37)), 3
    )
    print(f"  37-angle sweep 0..180° at 9 m/s: {t:.2f} s ({len(sw.turns)} turns)")
    skis = [sc.builtin_ski("A"), sc.builtin_ski("B")]
    t, st = med(lambda: run_study(skis, None), 3)
    print(f"\npaper study, compute only: {t:.2f} s")
    with tempfile.TemporaryDirectory() as d:
        t, _ = med(lambda: run_study(skis, d), 2)
    print(f"paper study with figures and report: {t:.2f} s")


if __name__ == "__main__":
    main()
