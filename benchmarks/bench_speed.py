"""Issue 20 (speed, round two): every target, timed against a baseline tree in the same run.

Each round runs the same timing script once with the old tree and once with the new one
on ``PYTHONPATH`` (fresh processes, alternating old/new so that a change of the
machine's load hits both; pinned to one core), and prints per case the medians over
rounds of the per-round medians, the ratio new/old, the range of the per-round ratios
and the load average during the run. Prints only; no pass/fail.

Cases (the targets of issue 20):

- one equilibrium, 200 elements, 50°, 1200 N, k 1e7, the ski already discretised: as
  returned (its fields computed on first access in the new tree), then reading
  ``converged`` (the status needs the edge, the loads and the balance), then reading
  every field; with the compiled kernels and with the numpy code;
- one carved turn, ski A, 80 kg, 20° slope, 9 m/s, 90°; a 37-angle sweep along a turn;
- the carving diagram 40 × 37 (ski A, ``hard``; not with ``--quick``), and the same on
  ``LinearSnow(3e8, yield_pressure=220e3)`` in both trees (the preset's snow changed after
  c483968);
- ``skicarve solve example --Fz 1200 --edging-angle 50``, the whole process, by the wall
  clock and by its CPU time (user + system);
- the first use of the kernels: numba's compilation into an empty cache, and their
  load from the cache (``NUMBA_CACHE_DIR`` a fresh folder per tree); the first solve of
  a process on ``backend="auto"`` into an empty cache (the new tree answers with the
  numpy code and builds the kernels in the background) and the time until the kernels
  are ready. Every other case runs with ``SKICARVE_BACKGROUND_COMPILE=0``.

Run: ``python benchmarks/bench_speed.py --old /path/to/old/src --new src [--rounds 5]
[--quick]`` (e.g. ``--old`` a ``git worktree`` of the baseline commit).
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _same_run import PIN_ONE_CORE, alternate, conditions, tree_env

TIMING = (
    "import dataclasses, json, os, sys, time\nimport numpy as np\n"
    + PIN_ONE_CORE
    + r"""
import skicarve as sc
from skicarve.analyses.result import Equilibrium
from skicarve.solvers.backend import kernels

HAVE = kernels("auto") is not None
QUICK = sys.argv[1] == "quick"
CLOCK = time.process_time if sys.argv[2] == "cpu" else time.perf_counter
FIELDS = [f.name for f in dataclasses.fields(Equilibrium)]


def median(fn, n, warm=3):
    for _ in range(warm):
        out = fn()
    ts = []
    for _ in range(n):
        t = CLOCK(); out = fn(); ts.append(CLOCK() - t)
    return float(np.median(ts)), out


ex, A = sc.builtin_ski("example"), sc.builtin_ski("A")
snow = sc.LinearSnow(1e7)
out = {}
for backend in (("numba", "numpy") if HAVE else ("numpy",)):
    eq = lambda: sc.equilibrium(ex, snow, Fz=1200.0, edging_angle_deg=50.0, backend=backend)
    n = 300 if backend == "numba" else 60
    median(eq, 50)
    t, r = median(eq, n)
    out[f"equilibrium, as returned ({backend})"] = (t, r.iterations)
    t, r = median(lambda: eq().converged, n)
    out[f"equilibrium + converged ({backend})"] = (t, 0)
    t, r = median(lambda: [getattr(r, f) for r in [eq()] for f in FIELDS], n)
    out[f"equilibrium + every field ({backend})"] = (t, 0)
    turn = lambda: sc.carved_turn(A, mass=80, speed=9, slope_deg=20, traverse_deg=90, backend=backend)
    t, r = median(turn, 40 if backend == "numba" else 10)
    out[f"carved turn A 9 m/s 90 deg ({backend})"] = (t, r.iterations)
    sweep = lambda: sc.turn_sweep(A, mass=80, speed=9, slope_deg=20,
                                  traverse_deg=np.linspace(0, 180, 37), backend=backend)
    t, r = median(sweep, 5 if backend == "numba" else 2, warm=1)
    out[f"37-angle sweep ({backend})"] = (t, sum(x.iterations for x in r.turns))
if not QUICK and HAVE:
    from skicarve.analyses.limits import carving_diagram
    from skicarve import snow_preset
    hard = snow_preset("hard")
    t, d = median(lambda: carving_diagram(A, hard, mass=80, slope_deg=20), 1, warm=0)
    out["carving diagram 40 x 37 (numba)"] = (t, int((d.status == 0).sum()))
    # the "hard" preset changed after c483968 (k 1.5e8 -> 3e8, a shear strength): the same
    # snow in both trees: the new preset's k and p_y
    same = sc.LinearSnow(3e8, yield_pressure=220e3)
    t, d = median(lambda: carving_diagram(A, same, mass=80, slope_deg=20), 1, warm=0)
    out["diagram 40 x 37, k 3e8 p_y 220 kPa (numba)"] = (t, int((d.status == 0).sum()))
print(json.dumps(out))
"""
)

CLI = ["-m", "skicarve", "solve", "example", "--Fz", "1200", "--edging-angle", "50"]
LOAD = (
    "import time; t = time.perf_counter(); from skicarve.solvers._kernels import load; load(); "
    "print(time.perf_counter() - t)"
)


def _env(src: str, **extra) -> dict:
    # (backend="auto" compiles in-process, as in the old trees: no background build of the
    # kernels runs beside a timing; first_auto times the background route itself)
    return tree_env(src, **extra)


def timing(src: str, quick: bool, clock: str) -> dict:
    res = subprocess.run(
        [sys.executable, "-c", TIMING, "quick" if quick else "all", clock],
        env=_env(src),
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(res.stdout.strip().splitlines()[-1])


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def process(src: str, n: int = 5) -> tuple[float, float]:
    """Median wall time and median CPU time (user + system, of the child) [s] of the
    whole ``skicarve solve`` process (kernels cached)."""
    ts, cs = [], []
    for _ in range(n):
        t, c = time.perf_counter(), _children_cpu()
        subprocess.run([sys.executable, *CLI], env=_env(src), capture_output=True, check=True)
        ts.append(time.perf_counter() - t)
        cs.append(_children_cpu() - c)
    return float(np.median(ts)), float(np.median(cs))


#: Every kernel, the groove law's too, by one real solve of each kind on the compiled
#: backend (what analyses/warm_up.warm_up does; written out so that an old tree runs it too).
WARM_ALL = (
    "import skicarve as sc\n"
    "A, kw = sc.builtin_ski('A'), dict(Fz=1000.0, edging_angle_deg=40.0, backend='numba')\n"
    "sc.carved_turn(A, mass=80, speed=9, slope_deg=20, traverse_deg=90, backend='numba')\n"
    "sc.equilibrium(A, sc.LinearSnow(1e7), method='multiple-shooting', **kw)\n"
    "sc.equilibrium(A, sc.GrooveSnow(1e8), **kw)\n"
)


def first_use(src: str) -> tuple[float, float, float, float]:
    """Into an empty numba cache: the wall time of building the kernels of ``load()``
    (compiling them), then of loading them from the cache [s]; and the CPU time of a
    process that compiles every kernel including the groove law's (:data:`WARM_ALL`), then
    of one that loads them all from the cache [s]."""
    with tempfile.TemporaryDirectory() as cache:
        env = _env(src, NUMBA_CACHE_DIR=cache)
        cold = subprocess.run(
            [sys.executable, "-c", LOAD], env=env, capture_output=True, text=True, check=True
        )
        warm = subprocess.run(
            [sys.executable, "-c", LOAD], env=env, capture_output=True, text=True, check=True
        )
    cpu = []
    with tempfile.TemporaryDirectory() as cache:
        env = _env(src, NUMBA_CACHE_DIR=cache)
        for _ in range(2):
            c = _children_cpu()
            subprocess.run([sys.executable, "-c", WARM_ALL], env=env, capture_output=True, check=True)
            cpu.append(_children_cpu() - c)
    return float(cold.stdout.split()[-1]), float(warm.stdout.split()[-1]), cpu[0], cpu[1]


#: The first solve of a process on ``backend="auto"`` (the default), whole process.
FIRST_AUTO = (
    "import skicarve as sc\n"
    "sc.equilibrium(sc.builtin_ski('example'), Fz=1200.0, edging_angle_deg=50.0).converged\n"
)


def first_auto(src: str) -> tuple[float, float]:
    """Into an empty numba cache: the wall time of a process's first solve on
    ``backend="auto"`` [s] (the old trees compile the kernels in it; the new one runs the
    numpy code and builds them in the background), and the wall time from its start until
    the kernels are ready [s] (the background build's stamp; the old trees: the same)."""
    with tempfile.TemporaryDirectory() as cache:
        env = _env(src, NUMBA_CACHE_DIR=cache, SKICARVE_BACKGROUND_COMPILE="")
        t = time.perf_counter()
        subprocess.run([sys.executable, "-c", FIRST_AUTO], env=env, capture_output=True, check=True)
        first = time.perf_counter() - t
        folder = Path(cache)
        ready = first
        if any(folder.glob("*/skicarve-kernels.lock")):  # (a background build was started)
            done = ("*/skicarve-kernels.ready", "*/skicarve-kernels.failed")
            while time.perf_counter() - t < 3600 and not any(any(folder.glob(g)) for g in done):
                time.sleep(0.25)
            ready = time.perf_counter() - t
            time.sleep(1.0)  # (the build process exits after its stamp)
        return first, ready


def _round(src: str, i: int, args) -> dict:
    """One tree's cases in round ``i`` (the first-use cases in the first round only)."""
    r = timing(src, args.quick, args.clock)
    wall, cpu = process(src)
    r["skicarve solve, whole process (wall)"] = (wall, 0)
    r["skicarve solve, whole process (CPU)"] = (cpu, 0)
    if not args.quick and i == 0:
        cold, warm, cold_all, warm_all = first_use(src)
        r["kernels: first use, compile"] = (cold, 0)
        r["kernels: load from the cache"] = (warm, 0)
        r["all kernels + groove: compile, CPU"] = (cold_all, 0)
        r["all kernels + groove: from cache, CPU"] = (warm_all, 0)
        first, ready = first_auto(src)
        r["first 'auto' solve, empty cache (wall)"] = (first, 0)
        r["  ... until the kernels are ready (wall)"] = (ready, 0)
    return r


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--old", required=True, help="src folder of the old tree")
    ap.add_argument("--new", required=True, help="src folder of the new tree")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="without the carving diagram and the compile time")
    ap.add_argument(
        "--clock",
        choices=("wall", "cpu"),
        default="wall",
        help="time in-process cases by the wall clock (default) or by the process's CPU time "
        "(less sensitive to other jobs on a loaded machine; the compile times stay wall "
        "times; the whole process is timed both ways)",
    )
    args = ap.parse_args()
    runs, loads = alternate(args.rounds, lambda which, i: _round(getattr(args, which), i, args))
    print(f"old: {args.old}\nnew: {args.new}")
    print(conditions(args.rounds, args.clock, loads) + "; medians over rounds of the per-round medians")
    print(f"{'case':<44} {'old':>10} {'new':>10} {'new/old':>8}  {'per round':>11}  iterations old / new")
    for case in runs["old"][0]:
        olds = [r[case][0] for r in runs["old"] if case in r]
        news = [r[case][0] for r in runs["new"] if case in r]
        t_old, t_new = float(np.median(olds)), float(np.median(news))
        per = [n / o for o, n in zip(olds, news, strict=True)]
        its = (
            sorted({r[case][1] for r in runs["old"] if case in r}),
            sorted({r[case][1] for r in runs["new"] if case in r}),
        )
        unit, scale = ("ms", 1e3) if t_old < 1.0 else ("s", 1.0)
        it_txt = "" if its == ([0], [0]) else f"{'/'.join(map(str, its[0]))} / {'/'.join(map(str, its[1]))}"
        old_txt, new_txt = f"{t_old * scale:>7.3f} {unit:<2}", f"{t_new * scale:>7.3f} {unit:<2}"
        spread = f"{min(per):>5.2f}-{max(per):<5.2f}"
        print(f"{case:<44} {old_txt} {new_txt} {t_new / t_old:>8.3f}  {spread}  {it_txt}")


if __name__ == "__main__":
    main()
