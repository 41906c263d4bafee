"""Speed of one equilibrium (issue: core solver), against scipy's solve_bvp.

Prints medians; no pass/fail. Run: ``python benchmarks/bench_equilibrium.py``.

1. One equilibrium at 200 elements, edging angle given (Fz = 1200 N, 50°, k = 1e7),
   with the compiled kernels (numba, if installed) and with the numpy code, in the
   same run; the solve and the post-processing also apart.
2. Cost per Newton iteration (assemble + banded factorisation + solve) against
   n_elements, 100 to 10 000, on both paths: it should grow linearly.
3. Baseline: ``scipy.integrate.solve_bvp`` on the first-order system of docs/model.md §4
   (with Mx as an unknown parameter), default and tight tolerances; accuracy of
   both against multiple shooting at rtol 1e-11, an independent solution of the
   ODE more accurate than FE with 3200 elements (which sits at the round-off floor
   of the free-free fourth-order problem, see the README; printed for comparison).
"""

from __future__ import annotations

import math
import os
import time

import numpy as np
from scipy.integrate import solve_bvp

import skicarve as sc
from skicarve.analyses.equilibrium import initial_guess, ski_arrays, solve_equilibrium
from skicarve.model.constants import GRAVITY
from skicarve.model.loads import boot_hat
from skicarve.solvers.backend import kernels
from skicarve.solvers.discretisation import discretise
from skicarve.solvers.fem import BeamProblem, _Factor


def median_time(fn, repeat=15):
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return float(np.median(ts)), out


def bvp_solve(ski, snow, Fz, phi0, tol, n_nodes=400):
    """solve_bvp on y = (h, ψ, M, Q, φ, N), parameter Mx, φ(0) = phi0 as extra condition.

    The mounting point x = 0 is an interior point; solve_bvp needs two-point
    conditions, so the problem is split at 0 into tail and shovel halves mapped
    onto s ∈ [0, 1] (12 states) with continuity at s = 0.
    """
    xT, xS = ski.x_tail, ski.x_tip

    def side(s, Y, Mx, L, sign):
        x = sign * s * L
        h, psi, M, Q, phi, N = Y
        EI, GJ = ski.interp("EI", x), ski.interp("GJ", x)
        w, c, rho = ski.interp("half_width", x), ski.interp("camber", x), ski.interp("line_density", x)
        r = snow.line_reaction(h + c, np.tan(phi), w)
        f = -Fz * boot_hat(x) - rho * GRAVITY * np.cos(phi) + r.f
        m = Mx * boot_hat(x) + r.m
        d = np.vstack([psi, M / EI, Q, f, N / GJ, -m])
        return sign * L * d

    def fun(s, Y, p):
        return np.vstack([side(s, Y[:6], p[0], xS, 1.0), side(s, Y[6:], p[0], -xT, -1.0)])

    def bc(Ya, Yb, p):
        return np.array([*(Ya[:6] - Ya[6:]), Yb[2], Yb[3], Yb[5], Yb[8], Yb[9], Yb[11], Ya[4] - phi0])

    # start from the FE default start
    disc = discretise(ski_arrays(ski), 200, 0.15)
    u0, Mx0 = initial_guess(disc, snow, Fz=Fz, Mx=None, phi0=phi0)
    s = np.linspace(0, 1, n_nodes)
    mesh = disc.mesh
    Y = np.zeros((12, s.size))
    for off, xs in ((0, s * xS), (6, s * xT)):
        Y[off + 0] = mesh.evaluate(u0, xs, 0)
        Y[off + 1] = mesh.evaluate(u0, xs, 0, 1)
        Y[off + 4] = mesh.evaluate(u0, xs, 1)
    return solve_bvp(fun, bc, s, Y, p=[Mx0], tol=tol, max_nodes=200000)


def pin_to_one_core() -> str:
    """Run on one core (the target is for one core); returns which, for the printout."""
    if hasattr(os, "sched_setaffinity"):
        core = min(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {core})
        return f"pinned to core {core}"
    return "not pinned (no sched_setaffinity here)"


def main():
    where = pin_to_one_core()
    ski = sc.builtin_ski("example")
    snow = sc.LinearSnow(1e7)
    case = dict(Fz=1200.0, edging_angle_deg=50.0)
    print(f"skicarve equilibrium benchmark (medians; {where})")
    have_kernels = kernels("auto") is not None
    paths = ("numba", "numpy") if have_kernels else ("numpy",)
    if not have_kernels:
        print("numba is not installed: only the numpy code is timed (pip install skicarve[fast])")
    print("\n1. one equilibrium, 200 elements, Fz=1200 N, 50°, k=1e7")
    t_fe = {}
    for backend in paths:
        case = dict(Fz=1200.0, edging_angle_deg=50.0, backend=backend)
        # warm up: discretisation, kernels, and the machine's caches (the first few hundred
        # calls run ~8 % slower); the cold start of a new ski is timed below
        median_time(lambda: sc.equilibrium(ski, snow, **case), 200)
        t, r = median_time(lambda: sc.equilibrium(ski, snow, **case), 500)
        ts, s = median_time(lambda: solve_equilibrium(ski, snow, **case), 300)
        tp, _ = median_time(lambda: s.full(), 300)
        t_cold, _ = median_time(
            lambda: (
                sc.equilibrium.__globals__["discretise"].cache_clear(),
                sc.equilibrium(ski, snow, **case),
            ),
            10,
        )
        t_fe[backend] = t
        print(
            f"   {'compiled kernels' if backend == 'numba' else 'numpy code':<17} {t * 1e3:6.3f} ms "
            f"(solve {ts * 1e3:.3f} ms with {r.iterations} Newton iterations, post-processing "
            f"{tp * 1e3:.3f} ms); {t_cold * 1e3:.2f} ms including the discretisation of a new ski"
        )
    if have_kernels:
        print(f"   numpy / compiled: {t_fe['numpy'] / t_fe['numba']:.2f}x")
    case = dict(Fz=1200.0, edging_angle_deg=50.0)
    print("\n2. cost per Newton iteration (assemble + band LU + bordered solve)")
    print(
        f"   {'n_elements':>10} "
        + " ".join(
            f"{('compiled' if c == 'numba' else 'numpy') + ' us/iter':>18} {'us/iter/element':>16}"
            for c in paths
        )
    )
    for n in (100, 200, 400, 1000, 2000, 5000, 10000):
        disc = discretise(ski_arrays(ski), n, 0.15)
        u, M0 = initial_guess(disc, snow, Fz=1200.0, Mx=None, phi0=math.radians(50))
        row = f"   {n:>10} "
        for backend in paths:
            prob = BeamProblem(disc.sections, snow, Fz=1200.0, phi0=math.radians(50), backend=backend)

            def it():
                R, ab = prob.assemble(u, M0)
                fac = _Factor(prob, ab)
                return fac.step(R, 0.0)

            t, _ = median_time(it, 15)
            row += f"{t * 1e6:>18.0f} {t * 1e6 / n:>16.2f} "
        print(row)
    print("\n3. against scipy.integrate.solve_bvp; reference: multiple shooting at rtol 1e-11")
    ref = sc.equilibrium(ski, snow, n_elements=1600, method="multiple-shooting", rtol=1e-11, **case)
    print(
        f"   reference converged: {ref.converged}; h(0) = {ref.deflection_at_binding:.10f} m, "
        f"Mx = {ref.Mx:.7f} N m (FE with 3200 elements: ",
        end="",
    )
    fe3200 = sc.equilibrium(ski, snow, n_elements=3200, **case)
    print(
        f"{fe3200.message}; |dh(0)| = {abs(fe3200.deflection_at_binding - ref.deflection_at_binding):.1e} m)"
    )
    print(f"   {'method':<28} {'time [ms]':>10} {'|dh(0)| [m]':>12} {'|dMx| [N m]':>12} ok")
    for n in (100, 200, 400, 800, 1600):
        t, rr = median_time(lambda n=n: sc.equilibrium(ski, snow, n_elements=n, **case), 10)
        print(
            f"   {'FE ' + str(n) + ' elements':<28} {t * 1e3:>10.2f} "
            f"{abs(rr.deflection_at_binding - ref.deflection_at_binding):>12.2e} "
            f"{abs(rr.Mx - ref.Mx):>12.2e} {rr.converged}"
        )
    t200 = t_fe[paths[0]]
    for tol in (1e-3, 1e-6):
        t, sol = median_time(lambda tol=tol: bvp_solve(ski, snow, 1200.0, math.radians(50), tol), 3)
        h0 = float(sol.sol(0.0)[0]) if sol.success else float("nan")
        print(
            f"   {'solve_bvp tol=' + format(tol, 'g'):<28} {t * 1e3:>10.2f} "
            f"{abs(h0 - ref.deflection_at_binding):>12.2e} {abs(sol.p[0] - ref.Mx):>12.2e} "
            f"{sol.success} ({sol.x.size} nodes; {t / t200:.0f}x the FE-200 time)"
        )


if __name__ == "__main__":
    main()
