"""Converged means balanced (issue 12): FE equilibria on a 3000-case grid.

Grid: skis A, B and example; k = 1e6 ... 1e9 N/m³ (10 values, log spaced);
Fz = 50 ... 5000 N (10, log spaced); edging angle 0 ... 80° (10); 200 elements.
Every case must end either ``converged`` with ``|force_residual| <= 1e-3 (Fz + m g)``
or ``converged=False`` with a reason in ``message``.

Besides the solver's own ``force_residual``, every converged case is checked against
the global balance computed independently from the pressure field
(:func:`pressure_balance`): the penetration of the FE solution on a fine grid over
the running surface (20 001 sections x 81 points across the contact of each),
``p = snow.pressure(e)`` summed by the trapezoidal rule, against the skier's force and the dead load; also the
moment about the binding and the torque about the ski axis.

Run: ``python benchmarks/bench_balance_grid.py`` (``--every N`` for every N-th case,
``--no-check`` to skip the independent check, ``--n-elements``; ``--time-only`` times
the case of ``bench_equilibrium.py``: run it alternately with ``PYTHONPATH`` on another
checkout's ``src`` for the old/new ratio in the same session). Prints counts,
the worst residuals and the times; no pass/fail (the test suite asserts the rule on
a 200-case subset, tests/test_balance.py).
"""

from __future__ import annotations

import argparse
import itertools
import math
import time

import numpy as np

import skicarve as sc
from skicarve.model import loads
from skicarve.model.constants import GRAVITY
from skicarve.model.snow import contact_bounds
from skicarve.solvers.mesh import HermiteMesh

SKIS = ("A", "B", "example")
KS = tuple(np.logspace(6.0, 9.0, 10))
FZS = tuple(np.logspace(math.log10(50.0), math.log10(5000.0), 10))
ANGLES = tuple(np.linspace(0.0, 80.0, 10))
#: The balance tolerance of the rule, relative to Fz + ski weight.
TOL = 1e-3


def grid():
    """The 3000 cases ``(ski name, k, Fz, edging angle)``."""
    return list(itertools.product(SKIS, KS, FZS, ANGLES))


def subset(n: int = 200, seed: int = 12):
    """A fixed random subset of :func:`grid` (the test suite's 200 cases)."""
    g = grid()
    idx = np.sort(np.random.default_rng(seed).choice(len(g), n, replace=False))
    return [g[i] for i in idx]


def pressure_balance(ski, snow, res, nx: int = 20001, ny: int = 81):
    """Global balance of an FE result from its pressure field, independent of the solver's
    quadrature and of ``res.force_residual``.

    Returns ``(force, moment, torque)``, each relative: snow force minus (Fz + dead load)
    over Fz + m g; moment about x = 0 over (Fz + m g) L; torque about the ski axis over
    (Fz + m g) w_max.
    """
    st = res.state
    mesh = HermiteMesh(st.nodes)
    x = np.linspace(st.nodes[0], st.nodes[-1], nx)
    h = mesh.evaluate(st.u, x, 0)
    phi = mesh.evaluate(st.u, x, 1)
    w = ski.interp("half_width", x)
    a = h + ski.interp("camber", x)
    t = np.tan(phi)
    lo, hi = contact_bounds(a, t, w)  # where e > 0 (the pressure vanishes elsewhere)
    y = lo[:, None] + (hi - lo)[:, None] * np.linspace(0.0, 1.0, ny)[None, :]
    p = snow.pressure(-(a[:, None] + t[:, None] * y))
    f_snow = np.trapezoid(p, y, axis=1)
    m_snow = np.trapezoid(p * y, y, axis=1)
    dead = ski.interp("line_density", x) * GRAVITY * np.cos(phi)
    b = res.Fz * loads.boot_hat(x) + res.My * loads.boot_moment_shape(x)
    load = res.Fz + ski.mass * GRAVITY
    force = np.trapezoid(f_snow - dead - b, x) / load
    moment = np.trapezoid(x * (f_snow - dead - b), x) / (load * ski.length)
    torque = np.trapezoid(m_snow + res.Mx * loads.boot_hat(x), x) / (load * float(np.max(ski.half_width)))
    return float(force), float(moment), float(torque)


def run(cases, n_elements=200, check=True):
    """Solve every case; returns a list of dicts (one per case)."""
    skis = {name: sc.builtin_ski(name) for name in SKIS}
    rows = []
    for name, k, Fz, ang in cases:
        ski = skis[name]
        snow = sc.LinearSnow(k=k)
        t0 = time.perf_counter()
        res = sc.equilibrium(ski, snow, Fz=Fz, edging_angle_deg=ang, n_elements=n_elements)
        dt = time.perf_counter() - t0
        load = Fz + ski.mass * GRAVITY
        row = dict(
            ski=name,
            k=k,
            Fz=Fz,
            angle=ang,
            converged=res.converged,
            message=res.message,
            time=dt,
            residual=abs(res.force_residual) / load,
            weight=ski.mass * GRAVITY,
            n_elements=res.n_elements,
        )
        if check and res.converged:
            row["force"], row["moment"], row["torque"] = pressure_balance(ski, snow, res)
        rows.append(row)
    return rows


def report(rows, label=""):
    conv = [r for r in rows if r["converged"]]
    bal = [r for r in conv if r["residual"] <= TOL]
    bad = [r for r in conv if r["residual"] > TOL]
    refused = [r for r in rows if not r["converged"]]
    print(
        f"{label}{len(rows)} cases: converged {len(conv)}, balanced (residual <= {TOL:g} of "
        f"Fz + m g) {len(bal)}, converged but NOT balanced {len(bad)}, refused "
        f"(converged=False) {len(refused)}, of which without a message "
        f"{sum(not r['message'] for r in refused)}"
    )
    if conv:
        per_fz = sum(r["residual"] * (r["Fz"] + r["weight"]) / r["Fz"] > TOL for r in conv)
        print(f"  converged with |force_residual| / Fz > {TOL:g} (the issue's count): {per_fz}")
        worst = max(conv, key=lambda r: r["residual"])
        print(
            f"  worst force_residual / (Fz + m g) of the converged: {worst['residual']:.2e} "
            f"(ski {worst['ski']}, k {worst['k']:.3g}, Fz {worst['Fz']:.4g} N, "
            f"{worst['angle']:.3g}°)"
        )
    checked = [r for r in conv if "force" in r]
    if checked:
        for key in ("force", "moment", "torque"):
            v = np.array([abs(r[key]) for r in checked])
            print(
                f"  independent {key} balance from the pressure field: worst {v.max():.2e}, "
                f"{int(np.sum(v > TOL))} cases above {TOL:g}"
            )
    if bad:
        ks = sorted({r["k"] for r in bad})
        print(
            f"  not balanced: k from {ks[0]:.3g}, Fz up to {max(r['Fz'] for r in bad):.4g} N, "
            f"angles {sorted({round(float(r['angle']), 1) for r in bad})}"
        )
    for r in refused[:5]:
        print(
            f"  refused: ski {r['ski']}, k {r['k']:.3g}, Fz {r['Fz']:.4g}, {r['angle']:.3g}°: {r['message']}"
        )
    t = np.array([r["time"] for r in rows])
    print(
        f"  time per equilibrium: median {np.median(t) * 1e3:.2f} ms, 90 % "
        f"{np.quantile(t, 0.9) * 1e3:.2f} ms, max {t.max() * 1e3:.1f} ms; total {t.sum():.1f} s"
    )
    n_el = sorted({r["n_elements"] for r in rows})
    if len(n_el) > 1:
        print(f"  element counts used: {n_el}")
    return len(bad)


def time_benchmark_case(repeat: int = 600) -> float:
    """Median time [s] of ``bench_equilibrium.py``'s case (example ski, k = 1e7, 1200 N,
    50°, 200 elements), after 200 warm-up calls. Only the public API, so that it runs on
    an older checkout too (``PYTHONPATH=<checkout>/src``) for the old/new ratio."""
    ski, snow = sc.builtin_ski("example"), sc.LinearSnow(1e7)
    for _ in range(200):
        sc.equilibrium(ski, snow, Fz=1200.0, edging_angle_deg=50.0)
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        sc.equilibrium(ski, snow, Fz=1200.0, edging_angle_deg=50.0)
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--every", type=int, default=1, help="only every N-th case")
    ap.add_argument("--no-check", action="store_true", help="skip the independent check")
    ap.add_argument("--n-elements", type=int, default=200)
    ap.add_argument(
        "--time-only",
        action="store_true",
        help="only time the benchmark case of bench_equilibrium.py (run it "
        "alternately on two checkouts for the ratio)",
    )
    args = ap.parse_args()
    if args.time_only:
        print(
            f"{sc.__file__}: one equilibrium (example, 1e7, 1200 N, 50°) median "
            f"{time_benchmark_case() * 1e3:.3f} ms"
        )
        return
    cases = grid()[:: args.every]
    sc.equilibrium(sc.builtin_ski("A"), sc.LinearSnow(), Fz=1000, edging_angle_deg=30)  # warm-up
    t0 = time.perf_counter()
    rows = run(cases, args.n_elements, check=not args.no_check)
    print(f"balance grid, {args.n_elements} elements ({time.perf_counter() - t0:.0f} s with the checks)")
    report(rows)


if __name__ == "__main__":
    main()
