"""
EI from my bending rig
======================

A ski lies on two supports, at a = −0.70 m and b = 0.75 m from the binding, and is
loaded at the binding (p = 0) first with 50 N, then with 250 N. A dial gauge on a rail
reads the deflection every centimetre. What is the ski's bending stiffness EI(x), and
how far can I trust it?

The file ``bending_test.csv`` in this folder holds such a test (columns ``x_m``,
``deflection_F1_m``, ``deflection_F2_m``, all in metres). It is synthetic: made from
the built-in ``"example"`` ski with 0.05 mm of noise on every reading
(``scripts/make_bending_example.py``), so here we also know the true answer.
:func:`skicarve.fit_bending_stiffness` does the fit of the paper (Eq. 5):
``EI = M / δ''`` with δ the difference of the two curves, smoothed.
"""

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import skicarve as sc

here = Path(__file__).parent if "__file__" in globals() else Path.cwd()
x, d1, d2 = np.loadtxt(here / "bending_test.csv", delimiter=",", skiprows=1, unpack=True)
rig = dict(a=-0.70, b=0.75, p=0.0, F1=50.0, F2=250.0)

fit = sc.fit_bending_stiffness(x, d1, d2, sigma=0.05e-3, **rig)  # noise known: Mallows' Cp
fit_gcv = sc.fit_bending_stiffness(x, d1, d2, **rig)  # noise unknown: cross-validation
print(
    f"EI at the load: {fit.EI_at_load:.0f} N m²; noise of the difference "
    f"{fit.sigma * 1e3:.3f} mm (from the given σ, times √2), {fit_gcv.sigma * 1e3:.3f} mm "
    f"(estimated by GCV)"
)

truth = sc.builtin_ski("example")
m = fit.reliable(0.8)  # the middle 80 % of the span, where M is not near zero
err = fit.EI[m] / truth.interp("EI", fit.x[m]) - 1
print(f"largest error on the middle 80 %: {100 * np.max(np.abs(err)):.1f} %")

# %%
# The measurement and the fit
# ---------------------------
# Left: the two measured curves, the difference that the fit uses (the dead weight
# cancels) and the fitted deflection. Right: EI with its band from the noise (±2σ),
# against the ski's true EI. Near the supports the moment goes to zero and EI is not
# determined; only the shaded middle of the span is reliable.

fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4), layout="constrained")
ax1.plot(x, d1 * 1e3, ".", ms=3, color="0.6", label="50 N")
ax1.plot(x, d2 * 1e3, ".", ms=3, color="0.3", label="250 N")
ax1.plot(fit.x_data, fit.dy_data * 1e3, ".", ms=3, color="C0", label="difference")
ax1.plot(fit.x, fit.deflection * 1e3, color="C3", label="fit")
ax1.set_xlabel("x [m]")
ax1.set_ylabel("deflection in the load's direction [mm]")
ax1.set_title("Three-point bending test")
ax1.legend(fontsize=8)

lo, hi = fit.x[m][0], fit.x[m][-1]
ax2.axvspan(lo, hi, color="0.93", label="reliable (middle 80 %)")
ax2.fill_between(
    fit.x,
    fit.EI - 2 * fit.EI_sigma,
    fit.EI + 2 * fit.EI_sigma,
    color="C3",
    alpha=0.25,
    label="±2σ from the noise",
)
ax2.plot(fit.x, fit.EI, color="C3", label="fit, σ given (Cp)")
ax2.plot(fit_gcv.x, fit_gcv.EI, color="C2", ls="--", label="fit, σ unknown (GCV)")
xs = np.linspace(rig["a"], rig["b"], 300)
ax2.plot(xs, truth.interp("EI", xs), color="k", lw=1, label="true EI")
ax2.set_ylim(0, 1.6 * truth.EI.max())
ax2.set_xlabel("x [m]")
ax2.set_ylabel("EI [N m²]")
ax2.set_title("Bending stiffness from the test")
ax2.legend(fontsize=8, loc="upper left")
plt.show()

# %%
# Into a ski file
# ---------------
# :meth:`~skicarve.BendingFit.merge_into` puts the measured EI into a ski where it is
# reliable and keeps the ski's own values elsewhere; ``sc.save_ski(ski, path)`` writes it out.
# Here the ski file had only a guess, a uniform 300 N m². Does the measurement matter
# for the turn? One carved turn in the fall line at 9 m/s on each:

guess = truth.replace(EI=np.full_like(truth.EI, 300.0))
measured = fit.merge_into(guess)
for name, s in (("guessed EI", guess), ("measured EI", measured)):
    t = sc.carved_turn(s, sc.LinearSnow(4e7), mass=80, speed=9, slope_deg=20, traverse_deg=90)
    print(
        f"{name:12s}: mean EI {s.mean_EI:4.0f} N m², radius {t.radius:.2f} m, "
        f"max pressure {t.max_pressure / 1e3:.0f} kPa"
    )
