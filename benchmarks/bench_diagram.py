"""Benchmark: the carving diagram (issue: carve or skid), target ≤ 30 s for 40 × 37 cells;
and (issue 20) the same diagram timed against a baseline tree in the same run.

Without ``--old``: prints the wall time of the default 40 speeds × 37 traverse angles for
ski A (80 kg, 20°) on the "hard" preset, the time per cell, and as the baseline measured
in the same run the median time of single cold carved turns (no warm start) on a sample
of the cells.

With ``--old SRC --new SRC``: each round times the diagram once in a fresh process per
tree (``PYTHONPATH`` the tree's src, old and new alternating, pinned to one core, the
kernels loaded by one carved turn first, compiled there where the cache lacks them:
``SKICARVE_BACKGROUND_COMPILE=0``), by the wall clock or the process's CPU time,
and prints the medians, the ratio new/old and its per-round range, the load average,
and the cell-by-cell comparison of the two trees' diagrams: the status and the verdict
(skid status) of every cell, and the largest relative change of the maximum pressure
and (where both trees expose them) of the radii. ``--snow same`` is
``LinearSnow(3e8, yield_pressure=220e3)``, the case of ``bench_speed.py`` (the ``hard``
preset changed after c483968).

    python benchmarks/bench_diagram.py [--repeat N] [--snow hard]
    python benchmarks/bench_diagram.py --old /path/to/old/src --new src [--rounds 3]
        [--clock cpu] [--snow same|hard]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _same_run import PIN_ONE_CORE, alternate, conditions, tree_env

import skicarve as sc
from skicarve.analyses.limits import carving_diagram, carving_limit
from skicarve.model.snow import snow_preset

#: The worker of the same-run comparison: one diagram in this process (argv: snow, clock,
#: the .npz file for its cells); prints its time as JSON.
WORKER = (
    "import json, os, sys, time\nimport numpy as np\n"
    + PIN_ONE_CORE
    + r"""
import skicarve as sc
from skicarve.analyses import limits
from skicarve.analyses.limits import carving_diagram
A = sc.builtin_ski("A")
snow = sc.LinearSnow(3e8, yield_pressure=220e3) if sys.argv[1] == "same" else sc.snow_preset(sys.argv[1])
clock = time.process_time if sys.argv[2] == "cpu" else time.perf_counter
radii = {}
try:  # the radii of the cells, where the tree fills its diagram from lines of turns
    from skicarve.analyses import diagram as _dg
    _fill = _dg._Cells.fill
    def _record(self, i, line):
        def tee():
            for j, (v, t) in enumerate(line):
                radii[(i, j)] = getattr(t, "radius", None)
                yield v, t
        return _fill(self, i, tee())
    _dg._Cells.fill = _record
except (ImportError, AttributeError):
    pass
sc.carved_turn(A, snow, mass=80, speed=9, slope_deg=20, traverse_deg=90)  # (kernels loaded)
t = clock()
d = carving_diagram(A, snow, mass=80, slope_deg=20)
dt = clock() - t
r = np.full(d.status.shape, np.nan)
for (i, j), v in radii.items():
    r[i, j] = np.nan if v is None else v
skid = getattr(d, "skid_status", None)
shear = getattr(d, "shear_margin", None)
np.savez(sys.argv[3], status=d.status, max_pressure=d.max_pressure, radius=r, has_radius=bool(radii),
         skid_status=np.full(d.status.shape, -9) if skid is None else skid,
         shear_margin=np.full(d.status.shape, np.nan) if shear is None else shear)
print(json.dumps({"seconds": dt, "carved": int((d.status == 0).sum())}))
"""
)


def _run_worker(src: str, snow: str, clock: str, out: Path) -> dict:
    res = subprocess.run(
        [sys.executable, "-c", WORKER, snow, clock, str(out)],
        env=tree_env(src),
        capture_output=True,
        text=True,
    )
    if res.returncode != 0:
        raise SystemExit(f"the worker failed for {src}:\n{res.stderr[-2000:]}")
    return json.loads(res.stdout.strip().splitlines()[-1])


#: Cells listed one by one where the trees differ (the rest are counted).
MAX_CELL_LINES = 20


def _compare_cells(old: Path, new: Path) -> None:
    """Print the cell-by-cell comparison of two saved diagrams."""
    a, b = np.load(old), np.load(new)
    st = a["status"] != b["status"]
    # (-9 everywhere: the worker's tree has no skid status; then only the status compares)
    exposed = [bool(np.any(d["skid_status"] != -9)) for d in (a, b)]
    sk = a["skid_status"] != b["skid_status"] if all(exposed) else np.zeros_like(st)
    verdict = f"verdict (skid status) in {int(sk.sum())}"
    if not all(exposed):
        lacking = " and the ".join(w for w, e in zip(("old", "new"), exposed, strict=True) if not e)
        verdict = f"verdicts not compared (the {lacking} tree has no skid status)"
    print(f"cells: {st.size}; status differs in {int(st.sum())}, {verdict}")
    cells = list(zip(*np.nonzero(st | sk), strict=True))
    for i, j in cells[:MAX_CELL_LINES]:
        skid = f", skid {a['skid_status'][i, j]} -> {b['skid_status'][i, j]}" if all(exposed) else ""
        print(f"  cell ({i}, {j}): status {a['status'][i, j]} -> {b['status'][i, j]}{skid}")
    if len(cells) > MAX_CELL_LINES:
        print(f"  ... and {len(cells) - MAX_CELL_LINES} more cells")
    both = (a["status"] == 0) & (b["status"] == 0)
    for name in ("max_pressure", "shear_margin", "radius"):
        if name == "radius" and not (bool(a["has_radius"]) and bool(b["has_radius"])):
            print("  radii: not exposed by both trees")
            continue
        if name not in a.files or name not in b.files:
            continue  # (a file of an older worker)
        x, y = a[name][both], b[name][both]
        if name == "shear_margin" and not (np.isfinite(x).any() and np.isfinite(y).any()):
            continue  # (no shear strength)
        rel = np.abs(y - x) / np.abs(x)
        worst = float(np.max(rel)) if rel.size else 0.0
        n12, n9 = int(np.sum(rel > 1e-12)), int(np.sum(rel > 1e-9))
        print(
            f"  {name}: largest relative change over the {int(both.sum())} cells carved in both "
            f"{worst:.3g}; {n12} cells beyond 1e-12, {n9} beyond 1e-9"
        )


def compare(args) -> None:
    """The same-run comparison of two trees (``--old``/``--new``)."""
    with tempfile.TemporaryDirectory() as tmp:
        files = {w: Path(tmp) / f"{w}.npz" for w in ("old", "new")}
        runs, loads = alternate(
            args.rounds,
            lambda which, _: _run_worker(getattr(args, which), args.snow, args.clock, files[which]),
        )
        times = {w: [r["seconds"] for r in rs] for w, rs in runs.items()}
        carved = {w: {r["carved"] for r in rs} for w, rs in runs.items()}
        print(f"old: {args.old}\nnew: {args.new}")
        print(
            f"carving diagram 40 x 37, ski A, 80 kg, 20 deg, snow {args.snow!r}; "
            + conditions(args.rounds, args.clock, loads)
        )
        t_old, t_new = statistics.median(times["old"]), statistics.median(times["new"])
        per = [n / o for o, n in zip(times["old"], times["new"], strict=True)]
        print(
            f"median old {t_old:.3f} s, new {t_new:.3f} s, new/old {t_new / t_old:.3f} "
            f"(per round {min(per):.3f}-{max(per):.3f}); carved cells old {sorted(carved['old'])}, "
            f"new {sorted(carved['new'])}"
        )
        _compare_cells(files["old"], files["new"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=1, help="diagram repeats (median)")
    ap.add_argument("--snow", default=None, help="a snow preset, or 'same' (default: hard; with --old: same)")
    ap.add_argument("--old", help="src folder of the baseline tree (same-run comparison)")
    ap.add_argument("--new", help="src folder of the new tree (with --old)")
    ap.add_argument("--rounds", type=int, default=3, help="rounds of the comparison (with --old)")
    ap.add_argument(
        "--clock", choices=("wall", "cpu"), default="wall", help="the comparison's clock (with --old)"
    )
    args = ap.parse_args()
    if (args.old is None) != (args.new is None):
        ap.error("--old and --new go together")
    if args.old is not None:
        args.snow = args.snow or "same"
        compare(args)
        return
    args.snow = args.snow or "hard"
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
