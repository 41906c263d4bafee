"""Two source trees of skicarve timed against each other, alternately, in one run.

For a refactoring that must not slow anything down (issue 13): each round runs the same
timing script once with the old tree and once with the new one on ``PYTHONPATH`` (in
fresh processes, alternating, so that a change of the machine's load hits both), and
prints per case the medians over rounds, the ratio new/old and the Newton iteration
counts (for the carving diagram: its carved cells), which must be identical. Prints only;
no pass/fail. The cases: FE equilibria (200 and 2000 elements, edging angle or Mx given),
a carved turn, multiple shooting, and a small carving diagram, with the kernels and with
the numpy code. ``--study`` times instead the study and command-line paths (their
identity check in brackets): ``load_study`` of a 2-ski catalogue study (its cells), its
``plan`` (its tasks), a serial ``sweep`` of 2 x 6 carved turns (the carved cells), and
``skicarve turn`` (a 7-angle sweep, JSON) and ``skicarve diagram`` (3 x 4 cells, PNG and
CSV) run in-process through ``skicarve.cli.main`` (the exit code and the lines printed).
``--clock cpu`` times by the process's CPU time instead of the wall clock: on a loaded
machine the only figures that mean something.

Run: ``python benchmarks/bench_revisions.py --old /path/to/old/src --new src [--rounds 5]
[--quick | --study] [--clock cpu]``
(e.g. ``--old`` a ``git worktree`` or ``git archive`` of main:
``git archive main src | tar -x -C /tmp/old`` and ``--old /tmp/old/src``). The timing script works
with trees from before and after the ``backend=`` argument (it flips the old module
switch ``skicarve._kernels.ENABLED`` where there is no argument).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

TIMING = r"""
import json, math, os, sys, time
import numpy as np
import skicarve as sc

if hasattr(os, "sched_setaffinity"):
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
try:
    from skicarve.solvers.backend import kernels
    NEW = True
    HAVE = kernels("auto") is not None
except ImportError:
    from skicarve import _kernels
    NEW = False
    HAVE = _kernels.kernels() is not None

def run(fn, backend, **kw):
    if NEW:
        return fn(backend=backend, **kw)
    _kernels.ENABLED = backend == "numba"
    try:
        return fn(**kw)
    finally:
        _kernels.ENABLED = HAVE

def median(fn, n):
    ts = []
    for _ in range(n):
        t = CLOCK(); out = fn(); ts.append(CLOCK() - t)
    return float(np.median(ts)), out

def study_cases(out):
    import contextlib, io, tempfile
    from skicarve.cli import main
    from skicarve.studies import load_study, plan
    doc = {"compute": "turn", "axes": {"ski.EI_max": [500, 800], "snow": ["hard", "medium"],
           "mass": [70, 90], "slope_deg": 20, "speed": {"start": 6, "stop": 16, "num": 11},
           "traverse_deg": {"start": 0, "stop": 180, "step": 5}}}
    median(lambda: load_study(doc), 2)
    t, s = median(lambda: load_study(doc), 20)
    out["load_study, 2 catalogue skis"] = (t, s.n_cells)
    t, tasks = median(lambda: plan(s), 20)
    out["plan of that study"] = (t, len(tasks))
    small = {"compute": "turn", "axes": {"ski": ["A", "B"], "snow": "hard", "mass": 80, "slope_deg": 20,
             "speed": [8.0, 12.0], "traverse_deg": [30, 90, 150]}, "options": {"backend": "numpy"}}
    import skicarve as sc
    t, ds = median(lambda: sc.sweep(small), 3)
    out["sweep serial, 2 skis x 2 x 3 turns (numpy)"] = (t, int(np.isfinite(ds.radius.values).sum()))
    tmp = tempfile.mkdtemp()
    def cli(argv):
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(io.StringIO()):
            rc = main(argv)
        return rc * 1000 + len(buf.getvalue().splitlines())
    turn = ["turn", "A", "--mass", "80", "--speed", "10", "--slope", "20", "--traverse", "30:150:20",
            "--json"]
    cli(turn)
    t, r = median(lambda: cli(turn), 3)
    out["skicarve turn, 7 angles, in-process"] = (t, r)
    diag = ["diagram", "A", "--mass", "80", "--slope", "20", "--traverse", "30:150:60", "--speeds", "6:15:4",
            "--out", f"{tmp}/d.png", "--csv", f"{tmp}/d.csv", "--force"]
    cli(diag)
    t, r = median(lambda: cli(diag), 3)
    out["skicarve diagram 3 x 4, png+csv, in-process"] = (t, r)

ex, A = sc.builtin_ski("example"), sc.builtin_ski("A")
snow = sc.LinearSnow(1e7)
QUICK = sys.argv[1] == "quick"
CLOCK = time.process_time if sys.argv[2] == "cpu" else time.perf_counter
out = {}
if sys.argv[1] == "study":
    study_cases(out)
BACKENDS = () if sys.argv[1] == "study" else ("numba", "numpy") if HAVE else ("numpy",)
for backend in BACKENDS:
    case = dict(Fz=1200.0, edging_angle_deg=50.0)
    f = lambda: run(sc.equilibrium, backend, ski=ex, snow=snow, **case)
    median(f, 100)
    t, r = median(f, 300)
    out[f"equilibrium FE 200 ({backend})"] = (t, r.iterations)
    f = lambda: run(sc.equilibrium, backend, ski=ex, snow=snow, Fz=1500.0, Mx=40.0)
    t, r = median(f, 300)
    out[f"equilibrium FE 200, Mx given ({backend})"] = (t, r.iterations)
    if QUICK:
        continue
    f = lambda: run(sc.equilibrium, backend, ski=ex, snow=snow, n_elements=2000, **case)
    t, r = median(f, 15)
    out[f"equilibrium FE 2000 ({backend})"] = (t, r.iterations)
    f = lambda: run(sc.carved_turn, backend, ski=A, snow=snow, mass=80.0, speed=12.0,
                    slope_deg=20.0, traverse_deg=45.0)
    t, r = median(f, 15)
    out[f"carved turn A 12 m/s 45 deg ({backend})"] = (t, r.iterations)
    f = lambda: run(sc.equilibrium, backend, ski=A, snow=snow, Fz=1200.0, edging_angle_deg=35.0,
                    method="multiple-shooting")
    t, r = median(f, 5 if backend == "numba" else 2)
    out[f"equilibrium multiple shooting ({backend})"] = (t, r.iterations)
    # a small carving diagram: 4 traverse angles x 6 speeds, each row warm-started along
    # the speeds; the identity check is the number of carved cells
    f = lambda: run(sc.carving_diagram, backend, ski=A, snow=snow, mass=80.0, slope_deg=20.0,
                    speeds=[4.0, 7.0, 10.0, 13.0, 16.0, 19.0], traverse_deg=[30.0, 70.0, 110.0, 150.0])
    t, d = median(f, 3 if backend == "numba" else 1)
    out[f"carving diagram A 4 x 6 ({backend})"] = (t, int(np.isfinite(d.max_pressure).sum()))
print(json.dumps(out))
"""


def one(src: str, mode: str, clock: str) -> dict:
    env = dict(os.environ, PYTHONPATH=str(Path(src).resolve()))
    res = subprocess.run(
        [sys.executable, "-c", TIMING, mode, clock],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(res.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--old", required=True, help="src folder of the old tree")
    ap.add_argument("--new", required=True, help="src folder of the new tree")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="only the FE equilibria at 200 elements")
    ap.add_argument("--study", action="store_true", help="only the study and command-line cases")
    ap.add_argument(
        "--clock",
        choices=("wall", "cpu"),
        default="wall",
        help="time by the wall clock (default) or the process's CPU time (for a loaded machine)",
    )
    args = ap.parse_args()
    mode = "study" if args.study else "quick" if args.quick else "all"
    runs: dict[str, list[dict]] = {"old": [], "new": []}
    for i in range(args.rounds):
        for which in ("old", "new") if i % 2 == 0 else ("new", "old"):
            runs[which].append(one(getattr(args, which), mode, args.clock))
        print(f"round {i + 1}/{args.rounds} done", file=sys.stderr, flush=True)
    print(
        f"old: {args.old}\nnew: {args.new}\n{args.rounds} rounds, alternating; medians over "
        f"rounds of the per-round medians; {args.clock} clock; load average {os.getloadavg()[0]:.1f}"
    )
    print(f"{'case':<46} {'old [ms]':>9} {'new [ms]':>9} {'new/old':>8}  iterations old/new")
    for case in runs["old"][0]:
        t_old = float(np.median([r[case][0] for r in runs["old"]]))
        t_new = float(np.median([r[case][0] for r in runs["new"]]))
        per_round = [n[case][0] / o[case][0] for o, n in zip(runs["old"], runs["new"], strict=True)]
        its = {r[case][1] for r in runs["old"]}, {r[case][1] for r in runs["new"]}
        print(
            f"{case:<46} {t_old * 1e3:>9.3f} {t_new * 1e3:>9.3f} {t_new / t_old:>8.3f}  "
            f"{'/'.join(map(str, sorted(its[0])))} / {'/'.join(map(str, sorted(its[1])))}"
            f"  (per-round ratios {min(per_round):.2f}-{max(per_round):.2f})"
        )


if __name__ == "__main__":
    main()
