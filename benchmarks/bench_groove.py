"""Speed of the groove law (issue 15, item 1) against the linear law, in the same run.

Prints medians and the ratios groove / linear on the same code path; no pass/fail.
Run: ``python benchmarks/bench_groove.py [--repeat N]`` (``--help``: the options).

Cases (ski A, k = 1e8 N/m³, the groove law at its default k_u = 10 k):

1. one equilibrium, Fz = 1200 N at 45° edging, 200 elements (the groove law starts
   from the linear law's equilibrium, which it solves first);
2. one carved turn, 80 kg at 12 m/s on a 20° slope in the fall line.

Both laws are timed on both code paths: the compiled kernels (numba; the groove law's in
:mod:`skicarve.solvers._kernels.groove`) and the numpy code. On the compiled path the
calls of the two laws alternate, one of each in turn, so that a change of the machine's
load during the run weighs on both alike. The issue's target is a
ratio of at most 3 (with the compiled kernels, the default where numba is installed).

``--profile`` adds, for the compiled equilibrium, what one groove equilibrium does: the
Newton evaluations, factorisations and steps it makes (load-free counts) and the CPU
time of the compiled Newton loop (one call, :mod:`skicarve.solvers._kernels.groove_loop`)
against the whole equilibrium's; then, with the compiled loop off (the Python loop,
which calls the same kernels one by one), the CPU time of each kernel per call and per
equilibrium (timers around the calls: about a microsecond each).
"""

from __future__ import annotations

import argparse
import contextlib
import time

import numpy as np

import skicarve as sc
from skicarve.solvers.backend import kernels


def median_time(fn, repeat):
    """Medians of the CPU time of the process and of the wall time [s], and the result.

    On a loaded machine the wall time of a long call includes the time the process
    waited for a core, more so the longer the call: the ratios use the CPU time."""
    cpu, wall = [], []
    out = None
    for _ in range(repeat):
        c, t = time.process_time(), time.perf_counter()
        out = fn()
        cpu.append(time.process_time() - c)
        wall.append(time.perf_counter() - t)
    return float(np.median(cpu)), float(np.median(wall)), out


def median_times_alternated(fns, repeat):
    """:func:`median_time` of each of ``fns``, their calls alternated (one of each in
    turn, ``repeat`` rounds), so that a change of the machine's load during the run
    weighs on all of them alike; a list of ``(cpu, wall, result)``."""
    cpu: list[list[float]] = [[] for _ in fns]
    wall: list[list[float]] = [[] for _ in fns]
    out: list = [None] * len(fns)
    for _ in range(repeat):
        for i, fn in enumerate(fns):
            c, t = time.process_time(), time.perf_counter()
            out[i] = fn()
            cpu[i].append(time.process_time() - c)
            wall[i].append(time.perf_counter() - t)
    return [(float(np.median(c)), float(np.median(w)), r) for c, w, r in zip(cpu, wall, out, strict=True)]


#: The groove law's compiled kernels that --profile times, and the GrooveNewton methods it counts.
PROFILED_KERNELS = (
    "groove_floor", "groove_assemble", "far_coupling", "woodbury_factor", "groove_step", "floor_table_rows",
)  # fmt: skip
PROFILED_METHODS = ("evaluate", "factorise", "step")


@contextlib.contextmanager
def _timed(targets):
    """Wrap ``name`` of each ``(owner, name)`` in ``targets`` by a counter of its calls and
    their CPU time; yields the ``{name: [calls, seconds]}`` record."""
    record: dict[str, list] = {}
    saved = []
    for owner, name in targets:
        fn = getattr(owner, name)
        record[name] = [0, 0.0]

        def wrapped(*args, _fn=fn, _rec=record[name], **kw):
            c = time.process_time()
            try:
                return _fn(*args, **kw)
            finally:
                _rec[0] += 1
                _rec[1] += time.process_time() - c

        saved.append((owner, name, fn))
        setattr(owner, name, wrapped)
    try:
        yield record
    finally:
        for owner, name, fn in saved:
            setattr(owner, name, fn)


def _counted_solves(GrooveNewton):
    """Wrap ``GrooveNewton.solve`` by a record of the evaluations, factorisations and
    steps each solve made and its CPU time: returns ``(record, restore)``."""
    rec = {"solves": 0, "evaluations": 0, "factorisations": 0, "steps": 0, "cpu": 0.0}
    solve = GrooveNewton.solve

    def wrapped(self, *args, **kw):
        before = (self.evaluations, self.factorisations, self.steps)
        c = time.process_time()
        try:
            return solve(self, *args, **kw)
        finally:
            rec["cpu"] += time.process_time() - c
            rec["solves"] += 1
            for key, b in zip(("evaluations", "factorisations", "steps"), before, strict=True):
                rec[key] += getattr(self, key) - b

    GrooveNewton.solve = wrapped
    return rec, lambda: setattr(GrooveNewton, "solve", solve)


def profile(ski, snow, eq_kw, calls: int) -> None:
    """Print what one compiled groove equilibrium does (module docstring, ``--profile``):
    its counts and the share of the compiled Newton loop, then the kernels one by one on
    the Python loop (the compiled loop off: the same kernels called from Python)."""
    from skicarve.analyses.groove_newton import GrooveNewton
    from skicarve.solvers._kernels import groove as gk

    sc.equilibrium(ski, snow, **eq_kw)
    rec, restore = _counted_solves(GrooveNewton)
    try:
        with _timed([(gk, "groove_newton")]) as loop:
            c = time.process_time()
            for _ in range(calls):
                sc.equilibrium(ski, snow, **eq_kw)
            total = (time.process_time() - c) / calls
    finally:
        restore()
    print(f"\nprofile of the compiled groove equilibrium ({calls} calls): {total * 1e3:.2f} ms CPU each")
    print(
        f"counts an equilibrium: {rec['solves'] / calls:.1f} GrooveNewton.solve, "
        f"{rec['evaluations'] / calls:.1f} evaluations, {rec['factorisations'] / calls:.1f} "
        f"factorisations, {rec['steps'] / calls:.1f} steps"
    )
    n, t = loop["groove_newton"]
    share = t / calls / total
    print(
        f"compiled Newton loop (groove_newton): {n / calls:.1f} calls, {t / calls * 1e3:.3f} ms ({share:.1%})"
    )
    s = rec["cpu"] / calls - t / calls
    print(
        f"GrooveNewton.solve around it: {s * 1e3:.3f} ms; the rest of the equilibrium: "
        f"{(total - rec['cpu'] / calls) * 1e3:.3f} ms"
    )
    own = GrooveNewton._loop_ok
    GrooveNewton._loop_ok = lambda self: False  # type: ignore[method-assign]
    try:
        _profile_python_loop(ski, snow, eq_kw, calls, GrooveNewton, gk)
    finally:
        GrooveNewton._loop_ok = own  # type: ignore[method-assign]


def _profile_python_loop(ski, snow, eq_kw, calls, GrooveNewton, gk) -> None:
    """The kernels and GrooveNewton's methods timed one by one on the Python loop."""
    sc.equilibrium(ski, snow, **eq_kw)
    targets = [(gk, n) for n in PROFILED_KERNELS] + [(GrooveNewton, n) for n in PROFILED_METHODS]
    with _timed(targets) as rec:
        c = time.process_time()
        for _ in range(calls):
            sc.equilibrium(ski, snow, **eq_kw)
        total = (time.process_time() - c) / calls
    print(f"\nthe same on the Python loop ({calls} calls): {total * 1e3:.2f} ms CPU each")
    print(f"{'':22s} {'calls/eq.':>9s} {'ms/call':>9s} {'ms/eq.':>8s} {'share':>6s}")
    for name in PROFILED_METHODS + PROFILED_KERNELS:
        n, t = rec[name]
        if n:
            print(
                f"{name:22s} {n / calls:9.1f} {t / n * 1e3:9.4f} {t / calls * 1e3:8.3f} "
                f"{t / calls / total:6.1%}"
            )
    kern = sum(rec[n][1] for n in PROFILED_KERNELS) / calls
    print(f"{'kernels together':22s} {'':9s} {'':9s} {kern * 1e3:8.3f} {kern / total:6.1%}")


def main(repeat: int = 5, compiled_only: bool = False, with_profile: bool = False) -> None:
    ski = sc.builtin_ski("A")
    lin = sc.LinearSnow(1e8)
    gro = sc.GrooveSnow(1e8)
    eq_kw = dict(Fz=1200.0, edging_angle_deg=45.0, n_elements=200)
    turn_kw = dict(mass=80.0, speed=12.0, slope_deg=20.0, traverse_deg=90.0)
    backends = ["auto", "numpy"] if kernels("auto") is not None else ["numpy"]
    if compiled_only:
        if kernels("auto") is None:
            raise SystemExit("bench_groove.py: --compiled-only needs the compiled kernels (numba)")
        backends = ["auto"]
    cases = (
        ("equilibrium", lambda snow, b: sc.equilibrium(ski, snow, backend=b, **eq_kw), 10),
        ("turn", lambda snow, b: sc.carved_turn(ski, snow, backend=b, **turn_kw), 1),
    )
    print(f"groove law (k_u = 10 k) against the linear law, ski A, k = 1e8 N/m³; medians of {repeat}+")
    print("CPU time of the process (wall time in brackets); the ratio of the CPU times")
    print(f"{'case':12s} {'path':9s} {'linear':>22s} {'groove':>24s} {'ratio':>7s}  radius lin / groove")
    for name, fn, more in cases:
        for b in backends:
            fn(lin, b)  # compile / warm caches
            fn(gro, b)
            if b == "numpy":  # the numpy groove turn takes seconds: fewer of them
                c_lin, w_lin, r_lin = median_time(lambda: fn(lin, b), more * repeat)
                c_gro, w_gro, r_gro = median_time(lambda: fn(gro, b), repeat)
            else:
                (c_lin, w_lin, r_lin), (c_gro, w_gro, r_gro) = median_times_alternated(
                    (lambda: fn(lin, b), lambda: fn(gro, b)), more * repeat
                )
            rad = [r.turn_radius if name == "equilibrium" else r.radius for r in (r_lin, r_gro)]
            path = "compiled" if b == "auto" else "numpy"
            print(
                f"{name:12s} {path:9s} {c_lin * 1e3:8.2f} ms ({w_lin * 1e3:8.2f}) "
                f"{c_gro * 1e3:9.2f} ms ({w_gro * 1e3:9.2f}) {c_gro / c_lin:7.2f}"
                f"  {rad[0]:.3f} / {rad[1]:.3f} m"
            )
    if with_profile:
        if kernels("auto") is None:
            raise SystemExit("bench_groove.py: --profile needs the compiled kernels (numba)")
        profile(ski, gro, eq_kw, 10 * repeat)


def _positive(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return n


def parse_args(argv=None) -> argparse.Namespace:
    """The command line (``--help``)."""
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        epilog="Prints medians of CPU and wall times and the ratios groove / linear; no pass/fail.",
    )
    ap.add_argument(
        "repeat_pos", nargs="?", type=_positive, default=None, metavar="REPEAT",
        help="the same as --repeat (the old positional form)",
    )  # fmt: skip
    ap.add_argument(
        "--repeat", type=_positive, default=5,
        help="timed calls per median (equilibria: 10 times as many); default 5",
    )  # fmt: skip
    ap.add_argument(
        "--compiled-only", action="store_true",
        help="time the compiled path only (the numpy path's groove turn takes seconds)",
    )  # fmt: skip
    ap.add_argument(
        "--profile", action="store_true",
        help="also count what one compiled groove equilibrium does and time its kernels",
    )  # fmt: skip
    args = ap.parse_args(argv)
    if args.repeat_pos is not None:
        args.repeat = args.repeat_pos
    return args


if __name__ == "__main__":
    a = parse_args()
    main(a.repeat, a.compiled_only, a.profile)
