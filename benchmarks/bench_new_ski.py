"""A new ski's first equilibrium (issue 19 item 4): what a design loop pays per ski.

Prints medians and ratios, and the issue's measure, a new ski's first equilibrium over
OpenSeesPy's build + solve timed in the same worker process (same load); no pass/fail.
Run: ``python benchmarks/bench_new_ski.py``
(``--old REF``, default ``main``: the baseline, a ``git archive`` of that ref; ``--rounds``;
``--clock cpu`` times the process's CPU time, the figure that means something on a shared
machine).

The timings run in worker processes, alternately on the baseline's ``src`` and on this
tree's, so that the load of a shared machine falls on both alike; the table gives the
median of each timing over the rounds and the ratio new / old.

1. ``discretise`` of a new ski, 200 elements (a catalogue ski with another sidecut
   radius each time: the same length, as in a design over R, EI, camber, ...).
2. A new ski's first equilibrium (discretise + solve; schuss and edged at 45°, Fz =
   1200 N, k = 1e7), compiled kernels and numpy; the same for a ski of a new length
   each time (nothing shared with the skis before); a ski already seen.
3. 2000 design evaluations: build a catalogue ski and solve its first equilibrium
   (kernels), the total in s; and the cost per evaluation of ``skicarve design``'s
   evaluation, a carved turn of a new ski (100 elements, as the design uses).
4. Reference (in every round, in the new tree's worker): OpenSeesPy's build + solve of
   the planar schuss case of the same ski (2-D elastic beam elements with the ski's EI per element, a
   compression-only Winkler spring k 2w dx at every node, the boot's load spread over
   its nodes, the dead load), if ``openseespy`` imports; else the reason. It is a
   benchmark-only dependency: ``pip install -e '.[bench]'`` (its Linux wheel bundles a
   BLAS/LAPACK that this script preloads; a plain ``import openseespy.opensees`` in a
   fresh venv fails, see :func:`_preload_opensees_libs`).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


#: The clock of the timings: wall (perf_counter) or this process's CPU time (process_time),
#: which on a shared machine does not count the time other work took the core (``--clock``).
CLOCK = time.perf_counter


def _median_ms(fn, n):
    ts = []
    for i in range(n):
        t = CLOCK()
        fn(i)
        ts.append(CLOCK() - t)
    return 1e3 * statistics.median(ts)


def worker(opensees: bool) -> dict:
    import skicarve as sc
    from skicarve.analyses.equilibrium import ski_arrays
    from skicarve.solvers.discretisation import discretise

    snow = sc.LinearSnow(1e7)
    counter = iter(range(10**9))

    def new_ski(length=1.70):
        # a catalogue ski not seen before: its sidecut radius differs in the 6th digit
        return sc.Ski.from_catalogue(length=length, sidecut_radius=15.0 + 1e-6 * next(counter))

    # warm up: imports, kernels compiled (cached), one of everything
    for back in ("numba", "numpy"):
        sc.equilibrium(new_ski(), snow, Fz=1200, edging_angle_deg=45, backend=back)
    out = {}
    n = 40
    skis = [new_ski() for _ in range(n)]
    out["discretise new ski (200 el.)"] = _median_ms(lambda i: discretise(ski_arrays(skis[i]), 200), n)
    for back in ("numba", "numpy"):
        for phi in (0.0, 45.0):
            skis = [new_ski() for _ in range(n)]
            out[f"first equilibrium, new ski, {back}, phi {phi:g}"] = _median_ms(
                lambda i, b=back, p=phi, s=skis: sc.equilibrium(
                    s[i], snow, Fz=1200, edging_angle_deg=p, backend=b
                ),
                n,
            )
    skis = [new_ski(1.60 + 0.002 * i) for i in range(n)]
    out["first equilibrium, new length, numba, phi 45"] = _median_ms(
        lambda i: sc.equilibrium(skis[i], snow, Fz=1200, edging_angle_deg=45, backend="numba"), n
    )
    seen = new_ski()
    sc.equilibrium(seen, snow, Fz=1200, edging_angle_deg=45)
    out["equilibrium, ski already seen, numba, phi 45"] = _median_ms(
        lambda i: sc.equilibrium(seen, snow, Fz=1200, edging_angle_deg=45, backend="numba"), n
    )
    t = CLOCK()
    for i in range(2000):
        ski = sc.Ski.from_catalogue(sidecut_radius=14.0 + 4.0 * i / 2000, EI_max=500.0 + 0.2 * i)
        sc.equilibrium(ski, snow, Fz=1200, edging_angle_deg=45)
    out["2000 design evaluations (catalogue ski + first equilibrium)"] = 1e3 * (CLOCK() - t)
    hard = sc.snow_preset("hard")
    out["design evaluation: carved turn of a new ski (100 el.)"] = _median_ms(
        lambda i: sc.carved_turn(
            new_ski(), hard, mass=80, speed=10, slope_deg=20, traverse_deg=90, n_elements=100
        ),
        20,
    )
    if opensees:
        out.update(opensees_schuss(new_ski(), snow))
    return out


def _preload_opensees_libs() -> None:
    """Load the shared libraries openseespylinux bundles (BLAS/LAPACK, the gfortran runtime,
    libgomp; in ``openseespylinux/lib``) globally, before its extension is imported.

    Its ``opensees.so`` finds them through its run path except ``libblas.so.3``, which its
    ``liblapack.so.3`` needs and which is not on the loader's path of a fresh venv: a plain
    ``import openseespy.opensees`` then fails with "RuntimeError: Failed to import openseespy
    on Linux" (it hides the loader's message). Loaded here with ``RTLD_GLOBAL``, each in
    turn until none is left (a library whose dependency is not loaded yet is tried again
    after the others), the extension imports. Nothing to do off Linux or without the package.
    """
    import ctypes
    import importlib.util

    spec = importlib.util.find_spec("openseespylinux")
    if spec is None or spec.origin is None:
        return
    pending = sorted((Path(spec.origin).parent / "lib").glob("*.so*"))
    while pending:
        failed = []
        for path in pending:
            try:
                ctypes.CDLL(str(path), mode=ctypes.RTLD_GLOBAL)
            except OSError:
                failed.append(path)
        if len(failed) == len(pending):
            names = ", ".join(p.name for p in failed)
            raise OSError(f"openseespylinux's bundled libraries do not load: {names}")
        pending = failed


def _import_opensees():
    """``openseespy.opensees`` with its bundled libraries preloaded (the reason it cannot
    be imported is raised as ImportError or OSError)."""
    _preload_opensees_libs()
    try:
        import openseespy.opensees as ops
    except RuntimeError as exc:  # its own wrapper around the loader's ImportError
        raise ImportError(f"{exc} ({exc.__context__})") from exc
    return ops


def opensees_schuss(ski, snow, n_elements=200, Fz=1200.0) -> dict:
    """Build + solve of the planar schuss case in OpenSeesPy (the median of 20), and its
    deflection at the binding next to ours, or the reason it cannot run."""
    try:
        ops = _import_opensees()
    except (ImportError, OSError) as exc:  # not installed, or its bundled BLAS/LAPACK not loading
        return {"openseespy": f"not available: {type(exc).__name__}: {str(exc)[:160]}"}
    import numpy as np

    import skicarve as sc
    from skicarve.model.constants import DEFAULT_BOOT_HALF_LENGTH, GRAVITY

    x = np.linspace(ski.x_tail, ski.x_tip, n_elements + 1)
    x[np.argmin(np.abs(x))] = 0.0
    xm = 0.5 * (x[1:] + x[:-1])
    dx = np.diff(x)
    EI = ski.interp("EI", xm)
    w = ski.interp("half_width", x)
    c = ski.interp("camber", x)
    rho = ski.interp("line_density", xm)
    trib = np.zeros_like(x)
    trib[:-1] += dx / 2
    trib[1:] += dx / 2
    boot = np.abs(x) <= DEFAULT_BOOT_HALF_LENGTH
    fz = np.where(boot, Fz * trib / trib[boot].sum(), 0.0)

    def build_and_solve():
        ops.wipe()
        ops.model("basic", "-ndm", 2, "-ndf", 3)
        for i, xi in enumerate(x):
            ops.node(i + 1, float(xi), 0.0)
            ops.node(10_000 + i + 1, float(xi), 0.0)
            ops.fix(10_000 + i + 1, 1, 1, 1)
        ops.fix(int(np.argmin(np.abs(x))) + 1, 1, 0, 0)  # no axial or rigid x motion
        ops.geomTransf("Linear", 1)
        for e in range(n_elements):
            # E = EI, A large, I = 1: EI per element
            ops.element("elasticBeamColumn", e + 1, e + 1, e + 2, 1e6, float(EI[e]), 1.0, 1)
        for i in range(x.size):
            kk = float(snow.k * 2.0 * w[i] * trib[i])
            # compression-only spring with the camber as an initial gap, in parallel with a
            # spring 1e-9 as stiff (so that the first tangent, before any contact, is regular)
            ops.uniaxialMaterial("ElasticPPGap", 20_000 + i, kk, -1e12, -float(c[i]))
            ops.uniaxialMaterial("Elastic", 40_000 + i, 1e-9 * kk)
            ops.uniaxialMaterial("Parallel", i + 1, 20_000 + i, 40_000 + i)
            ops.element("zeroLength", n_elements + i + 1, 10_000 + i + 1, i + 1, "-mat", i + 1, "-dir", 2)
        ops.timeSeries("Linear", 1)
        ops.pattern("Plain", 1, 1)
        for i in range(x.size):
            load = -fz[i] - GRAVITY * float(np.interp(x[i], xm, rho)) * trib[i]
            if load:
                ops.load(i + 1, 0.0, load, 0.0)
        ops.system("BandGeneral")
        ops.numberer("RCM")
        ops.constraints("Plain")
        ops.test("NormDispIncr", 1e-10, 100)
        ops.algorithm("Newton")
        ops.integrator("LoadControl", 1.0)
        ops.analysis("Static")
        ok = ops.analyze(1)
        return ok, ops.nodeDisp(int(np.argmin(np.abs(x))) + 1, 2)

    ok, h0 = build_and_solve()
    ms = _median_ms(lambda i: build_and_solve(), 20)
    ours = sc.equilibrium(ski, snow, Fz=Fz, edging_angle_deg=0.0)
    return {
        "openseespy schuss build + solve (200 el.)": ms,
        "openseespy": f"analyze {'ok' if ok == 0 else 'FAILED'}; h(0) {1e3 * h0:.3f} mm, "
        f"skicarve {1e3 * ours.deflection_at_binding:.3f} mm",
    }


def main() -> None:
    # the whole docstring: what each timing is, and how to read the table
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--old", default="main", help="git ref of the baseline (default main)")
    ap.add_argument("--new", default=None, help="git ref of the new code (default: the working tree)")
    ap.add_argument(
        "--rounds",
        type=int,
        default=3,
        help="rounds of the whole set of timings, old and new alternately (default 3); the table "
        "gives each timing's median over the rounds",
    )
    ap.add_argument(
        "--clock", choices=("wall", "cpu"), default="wall",
        help="wall clock (default) or the process's CPU time (a shared machine)",
    )  # fmt: skip
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--opensees", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    global CLOCK
    CLOCK = time.process_time if args.clock == "cpu" else time.perf_counter
    if args.worker:
        print(json.dumps(worker(args.opensees)))
        return
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        data = subprocess.run(
            ["git", "-C", str(ROOT), "archive", args.old, "src"], check=True, capture_output=True
        )
        subprocess.run(["tar", "-x", "-C", tmp], input=data.stdout, check=True)
        trees = {"old": Path(tmp) / "old" / "src", "new": ROOT / "src"}
        for which, ref in (("old", args.old), ("new", args.new)):
            if ref is None:
                continue
            (Path(tmp) / which).mkdir()
            data = subprocess.run(
                ["git", "-C", str(ROOT), "archive", ref, "src"], check=True, capture_output=True
            )
            subprocess.run(["tar", "-x", "-C", str(Path(tmp) / which)], input=data.stdout, check=True)
            trees[which] = Path(tmp) / which / "src"
        runs: dict[str, list[dict]] = {"old": [], "new": []}
        for _ in range(args.rounds):
            for which in ("old", "new"):
                env = dict(os.environ, PYTHONPATH=str(trees[which]))
                cmd = [sys.executable, __file__, "--worker", "--clock", args.clock] + (
                    ["--opensees"] if which == "new" else []
                )
                res = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True)
                runs[which].append(json.loads(res.stdout.strip().splitlines()[-1]))
    new_name = args.new or "the working tree"
    print(
        f"new ski's first equilibrium: median of {args.rounds} rounds, old = {args.old}, new = {new_name}, "
        f"{args.clock} clock, load average {load0:.1f} -> {os.getloadavg()[0]:.1f}"
    )
    print(f"{'':62} {'old':>10} {'new':>10} {'new/old':>8}")
    for key in runs["new"][0]:
        if key == "openseespy":
            print(f"  openseespy: {runs['new'][0][key]}")
            continue
        if key == "openseespy schuss build + solve (200 el.)":
            vals = [r[key] for r in runs["new"] if key in r]
            print(f"{key:62} {'':>10} {statistics.median(vals):8.2f} ms (median of {len(vals)} rounds)")
            continue
        new = statistics.median(r[key] for r in runs["new"] if key in r)
        olds = [r[key] for r in runs["old"] if key in r]
        if not olds:
            print(f"{key:62} {'':>10} {new:8.2f} ms")
            continue
        old = statistics.median(olds)
        print(f"{key:62} {old:8.2f} ms {new:8.2f} ms {new / old:8.2f}")
    _print_opensees_ratios(runs["new"])


def _print_opensees_ratios(new_runs: list[dict]) -> None:
    """The issue's measure: a new ski's first equilibrium against OpenSeesPy's build + solve
    of the schuss case, each round's ratio from the same worker process (the same load),
    and their median; at 0° (OpenSeesPy's case) and at 45°."""
    ref_key = "openseespy schuss build + solve (200 el.)"
    rounds = [r for r in new_runs if ref_key in r]
    if not rounds:
        return
    for phi in ("0", "45"):
        key = f"first equilibrium, new ski, numba, phi {phi}"
        ratios = [r[key] / r[ref_key] for r in rounds]
        each = ", ".join(f"{q:.3f}" for q in ratios)
        print(
            f"first equilibrium of a new ski at {phi} deg / OpenSeesPy schuss build + solve, same process: "
            f"median {statistics.median(ratios):.3f} (rounds: {each}; target <= 0.2)"
        )


if __name__ == "__main__":
    main()
