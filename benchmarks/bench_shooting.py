"""FE against the paper's shooting, multiple shooting and scipy's solve_bvp (medians).

Run: ``python benchmarks/bench_shooting.py [--quick]``. No pass/fail; it prints:

1. On three problems (soft, medium and hard snow, ski A, Fz = 1200 N, 35°):
   the median time of each solver at its default and a tight tolerance, and the
   error of h(0) and Mx against a refined FE reference (1600 elements; more hits the
   round-off floor of the free-free problem, see the README).
2. The share of a 36-case grid (k 1e6-1e9, Fz 300-3000 N, 0-70°) on which each
   solver converged (solve_bvp on a 12-case subset: it takes seconds per case).

Tolerances: FE "default" is 200 elements and "tight" 800; shooting rtol 1e-7 and
1e-10 (Newton tol 1e-7 on the scaled step for both); solve_bvp tol 1e-3 and 1e-6.

``--against OLD_SRC [--rounds N]`` times instead the compiled shooting of this tree
against an old source tree (e.g. ``git archive main src | tar -x -C /tmp/old``) in the
same run: fresh processes alternating old/new, each timing simple shooting (k = 1e7) and
multiple shooting (k = 1e7, 1e8, 1e9; ski A, 1200 N, 35°) by the process's CPU time
(the only figures that mean something on a loaded machine), medians over rounds, the
ratio new/old and the Mx of both (which must agree).
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from bench_equilibrium import bvp_solve  # noqa: E402

import skicarve as sc  # noqa: E402
from skicarve.model.snow import LinearSnow  # noqa: E402


def timed(fn, repeat):
    ts, out = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return float(np.median(ts)), out


SOLVERS = {
    "FE 200 elements": dict(method="fem", n_elements=200),
    "FE 800 elements": dict(method="fem", n_elements=800),
    "shooting rtol 1e-7": dict(method="shooting", rtol=1e-7),
    "shooting rtol 1e-10": dict(method="shooting", rtol=1e-10),
    "multiple shooting rtol 1e-7": dict(method="multiple-shooting", rtol=1e-7),
    "multiple shooting rtol 1e-10": dict(method="multiple-shooting", rtol=1e-10),
}


AGAINST = r"""
import json, sys, time
import skicarve as sc
ski = sc.builtin_ski("A")
out = {}
for method, k in (("shooting", 1e7), ("multiple-shooting", 1e7), ("multiple-shooting", 1e8),
                  ("multiple-shooting", 1e9)):
    f = lambda: sc.equilibrium(ski, sc.LinearSnow(k), Fz=1200.0, edging_angle_deg=35.0, method=method)
    f()
    ts = []
    for _ in range(5):
        t = time.process_time(); r = f(); ts.append(time.process_time() - t)
    out[f"{method} k={k:.0e}"] = (sorted(ts)[2], r.Mx)
# the kernel alone: one integration of ski A from tail to tip with the sensitivities
from skicarve.analyses.equilibrium import ski_arrays
from skicarve.solvers.discretisation import discretise
from skicarve.solvers.shooting_problem import ShootingProblem
e = sc.equilibrium(ski, sc.LinearSnow(1e8), Fz=1200.0, edging_angle_deg=35.0)
disc = discretise(ski_arrays(ski), 200, 0.15)
prob = ShootingProblem(disc.arrays, sc.LinearSnow(1e8), Fz=1200.0, My=0.0, boot_half_length=0.15)
y0 = [e.h[0], e.psi[0], 0.0, 0.0, e.phi[0], 0.0]
g = lambda: [prob.integrate(prob.x_T, prob.x_S, y0, e.Mx, sens=True) for _ in range(20)]
g()
ts = []
for _ in range(7):
    t = time.process_time(); y1 = g()[-1][0]; ts.append((time.process_time() - t) / 20)
out["kernel: tail to tip, k=1e+08"] = (sorted(ts)[3], float(y1[0]))
print(json.dumps(out))
"""


def against(old: str, rounds: int) -> None:
    """Same-run CPU-time A/B of the compiled shooting: this tree against ``old``."""
    import json
    import os
    import subprocess

    new = str(Path(__file__).resolve().parents[1] / "src")
    res: dict[str, dict[str, list]] = {"old": {}, "new": {}}
    for i in range(rounds):
        for tag, src in (("old", old), ("new", new)) if i % 2 == 0 else (("new", new), ("old", old)):
            env = dict(os.environ, PYTHONPATH=src)
            out = subprocess.run(
                [sys.executable, "-c", AGAINST], env=env, capture_output=True, text=True, check=True
            )
            for case, (t, mx) in json.loads(out.stdout.splitlines()[-1]).items():
                res[tag].setdefault(case, []).append((t, mx))
        print(f"round {i + 1}/{rounds} done", flush=True)
    load = os.getloadavg()[0]
    print(f"compiled shooting, CPU time per solve (median per process, medians over {rounds} rounds)")
    print(f"load average {load:.1f}; the kernel line: one integration (median of 7 x 20), its h at the tip")
    print(f"  {'case':<28} {'old [ms]':>9} {'new [ms]':>9} {'new/old':>8}  Mx old / new [N m] (or h [m])")
    for case, runs in res["new"].items():
        t_old = float(np.median([t for t, _ in res["old"][case]]))
        t_new = float(np.median([t for t, _ in runs]))
        per = [b[0] / a[0] for a, b in zip(res["old"][case], runs, strict=True)]
        print(
            f"  {case:<28} {t_old * 1e3:>9.2f} {t_new * 1e3:>9.2f} {t_new / t_old:>8.3f}  "
            f"{res['old'][case][-1][1]:.10f} / {runs[-1][1]:.10f}  (per round {min(per):.2f}-{max(per):.2f})"
        )


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="fewer repeats, smaller grid")
    ap.add_argument("--against", metavar="OLD_SRC", help="time the compiled shooting against an old src tree")
    ap.add_argument("--rounds", type=int, default=6, help="rounds of --against")
    args = ap.parse_args()
    if args.against:
        against(args.against, args.rounds)
        return
    rep_fast, rep_slow = (3, 1) if args.quick else (9, 3)
    ski = sc.builtin_ski("A")
    print("skicarve solver comparison (ski A, Fz = 1200 N, edging 35°; medians)")
    for k in (1e7, 1e8, 1e9):
        snow = LinearSnow(k)
        case = dict(Fz=1200.0, edging_angle_deg=35.0)
        ref = sc.equilibrium(ski, snow, n_elements=1600, **case)
        print(
            f"\nk = {k:.0e} N/m³ (reference FE-1600: h(0) = {ref.deflection_at_binding:.9f} m, "
            f"Mx = {ref.Mx:.6f} N m)"
        )
        print(
            f"  {'solver':<30} {'time [ms]':>10} {'x FE-200':>9} {'|dh(0)| [m]':>12} "
            f"{'|dMx| [N m]':>12}  converged"
        )
        t_fe = None
        for name, kw in SOLVERS.items():
            rep = rep_fast if kw["method"] == "fem" else rep_slow
            t, r = timed(lambda kw=kw: sc.equilibrium(ski, snow, **case, **kw), rep)
            if t_fe is None:
                t_fe = t
            ok = r.converged
            dh = abs(r.deflection_at_binding - ref.deflection_at_binding) if ok else float("nan")
            dm = abs(r.Mx - ref.Mx) if ok else float("nan")
            print(
                f"  {name:<30} {t * 1e3:>10.1f} {t / t_fe:>9.0f} {dh:>12.2e} {dm:>12.2e}  "
                f"{'yes' if ok else 'NO: ' + r.message[:60]}"
            )
        for tol in (1e-3, 1e-6):
            t, sol = timed(lambda tol=tol, snow=snow: bvp_solve(ski, snow, 1200.0, math.radians(35), tol), 1)
            ok = bool(sol.success)
            dh = abs(float(sol.sol(0.0)[0]) - ref.deflection_at_binding) if ok else float("nan")
            dm = abs(float(sol.p[0]) - ref.Mx) if ok else float("nan")
            print(
                f"  {'solve_bvp tol ' + format(tol, 'g'):<30} {t * 1e3:>10.1f} {t / t_fe:>9.0f} "
                f"{dh:>12.2e} {dm:>12.2e}  {'yes' if ok else 'NO: ' + sol.message[:50]}"
            )

    ks = [1e6, 1e7, 1e8, 1e9]
    Fzs = [300.0, 3000.0] if args.quick else [300.0, 1200.0, 3000.0]
    phis = [0.0, 35.0, 70.0]
    grid = list(itertools.product(ks, Fzs, phis))
    print(
        f"\nconverged share on the {len(grid)}-case grid (k {ks[0]:g}-{ks[-1]:g}, Fz {Fzs[0]:g}-"
        f"{Fzs[-1]:g} N, edging 0-70°), and where it failed"
    )
    for name, kw in [
        ("FE 200 elements", SOLVERS["FE 200 elements"]),
        ("shooting", dict(method="shooting", max_iter=40)),
        ("multiple shooting", dict(method="multiple-shooting")),
    ]:
        ok, fails, t0 = 0, [], time.perf_counter()
        for k, Fz, phi in grid:
            r = sc.equilibrium(ski, LinearSnow(k), Fz=Fz, edging_angle_deg=phi, **kw)
            ok += r.converged
            if not r.converged:
                fails.append(f"{k:.0e}/{Fz:g}/{phi:g}")
        dt = time.perf_counter() - t0
        print(
            f"  {name:<20} {ok}/{len(grid)} ({100 * ok / len(grid):.0f} %) in {dt:.1f} s"
            + (f"; failed: {', '.join(fails)}" if fails else "")
        )
    sub = [c for c in grid if c[1] == Fzs[-1] or c[1] == Fzs[0]][::2]
    ok, fails, t0 = 0, [], time.perf_counter()
    for k, Fz, phi in sub:
        sol = bvp_solve(ski, LinearSnow(k), Fz, math.radians(phi), 1e-3)
        ok += bool(sol.success)
        if not sol.success:
            fails.append(f"{k:.0e}/{Fz:g}/{phi:g}")
    print(
        f"  {'solve_bvp tol 1e-3':<20} {ok}/{len(sub)} ({100 * ok / len(sub):.0f} %) in "
        f"{time.perf_counter() - t0:.1f} s" + (f"; failed: {', '.join(fails)}" if fails else "")
    )


if __name__ == "__main__":
    main()
