"""Write examples/bending_test.csv: a synthetic three-point bending test of the
built-in "example" ski, for the README's worked example of ``skicarve fit-ei``.

The deflections are exact for the ski's EI (δ'' = −M/EI integrated twice on a
fine grid, δ = 0 at the supports), plus a dead-weight sag common to both loads,
plus Gaussian noise of 0.05 mm on every reading (seed 2026).

    python scripts/make_bending_example.py
"""

from pathlib import Path

import numpy as np
from scipy.integrate import cumulative_simpson

import skicarve as sc
from skicarve.analyses.bending import three_point_moment

A, B, P, F1, F2, NOISE = -0.70, 0.75, 0.0, 50.0, 250.0, 0.05e-3


def deflection(ski, F, xf):
    d2 = -three_point_moment(xf, A, B, P, F) / ski.interp("EI", xf)
    d0 = cumulative_simpson(cumulative_simpson(d2, x=xf, initial=0.0), x=xf, initial=0.0)
    return d0 - (d0[0] + (d0[-1] - d0[0]) * (xf - A) / (B - A))


def main():
    ski = sc.builtin_ski("example")
    xf = np.linspace(A, B, 40001)
    dead = 0.2 * deflection(ski, 20.0, xf)
    x = np.round(np.arange(-0.74, 0.79, 0.01), 4)
    rng = np.random.default_rng(2026)
    inside = (x >= A) & (x <= B)
    rows = ["x_m,deflection_F1_m,deflection_F2_m"]
    for F_pair in [(F1, F2)]:
        d1 = np.where(inside, np.interp(x, xf, deflection(ski, F_pair[0], xf) + dead), 0.0)
        d2 = np.where(inside, np.interp(x, xf, deflection(ski, F_pair[1], xf) + dead), 0.0)
        d1 += rng.normal(0, NOISE, x.size)
        d2 += rng.normal(0, NOISE, x.size)
        rows += [f"{xi:.3f},{a:.7f},{b:.7f}" for xi, a, b in zip(x, d1, d2, strict=True)]
    out = Path(__file__).resolve().parents[1] / "examples" / "bending_test.csv"
    out.write_text("\n".join(rows) + "\n", encoding="utf-8")
    print(
        f"wrote {out} ({x.size} points; supports a = {A}, b = {B}, load at p = {P}, "
        f"F1 = {F1:g} N, F2 = {F2:g} N, noise {NOISE * 1e3:g} mm)"
    )


if __name__ == "__main__":
    main()
