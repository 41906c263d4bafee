"""
Reproduce the paper
===================

Kaps, Mössner, Nachbauer and Stenberg (2001) computed two carving skis, A and B, under
an 80 kg skier on a 20° slope: in schuss, and in carved turns at 9 and 10 m/s at
traverse angles of 45°, 90° and 135°. Their tables of numbers are lost; a few figures
survive in the text. How close does skicarve come, with the public API alone?

``skicarve paper`` does all of this and more (every table, figures 6–14 and an HTML
report); here it is spelled out with :func:`skicarve.carved_turn` and
:func:`skicarve.schuss`. Skis A and B are reconstructions (see the page *The paper
study*), and the snow stiffness k = 1.2e7 N/m³ is the calibration of that study
(``sc.DEFAULT_SNOW_STIFFNESS``).
"""

import matplotlib.pyplot as plt
import numpy as np

import skicarve as sc

snow = sc.LinearSnow(k=sc.DEFAULT_SNOW_STIFFNESS)
skis = {name: sc.builtin_ski(name) for name in ("A", "B")}
speeds, angles = (9.0, 10.0), (45.0, 90.0, 135.0)

schusses = {n: sc.schuss(ski, snow, mass=80, slope_deg=20) for n, ski in skis.items()}
turns = {
    (n, v, b): sc.carved_turn(ski, snow, mass=80, speed=v, slope_deg=20, traverse_deg=b)
    for n, ski in skis.items()
    for v in speeds
    for b in angles
}
assert all(t.converged for t in turns.values())

# %%
# The paper's Tab. 2 and 3
# ------------------------
# For each turn: the lateral force L, the total force T that the ski carries, the
# edging moment Mx that holds the edging angle φ, and the carved radius r, beside the
# radius of the skiing equation r_seq and Howe's rigid and soft-snow radii.

print(" ski  v[m/s]  β[°]   L[N]  T[N]  Mx[Nm]  φ[°]   r[m]  r_seq  r_hard r_soft  contact")
for (n, v, b), t in turns.items():
    print(
        f"  {n}   {v:4.0f}  {b:5.0f} {t.lateral_force:6.0f} {t.total_force:5.0f} "
        f"{t.edging_moment:6.1f} {t.edging_angle_deg:5.1f} {t.radius:6.2f} {t.r_seq:6.2f} "
        f"{t.r_hard:6.2f} {t.r_soft:6.2f}  {100 * t.contact_ratio:5.1f} %"
    )

# %%
# Against the numbers that survive
# --------------------------------
# The contact and the radius ratio come close; the end-of-turn pressures stay 20–40 %
# above the paper's. No reconstruction of the lost ski data that we tried meets both the
# pressure and the contact figures (the page *The paper study* says why).

contact_schuss = np.mean([s.contact_ratio for s in schusses.values()])
contact_turns = np.mean([t.contact_ratio for t in turns.values()])
p_end = {v: max(turns[(n, v, 135.0)].max_pressure for n in skis) for v in speeds}
ratio = np.mean([turns[(n, v, 45.0)].radius / turns[(n, v, 135.0)].radius for n in skis for v in speeds])
below = all(t.radius < t.r_seq for t in turns.values())
rows = [
    ("contact in schuss", "≈ 63 %", f"{100 * contact_schuss:.0f} %"),
    ("contact in turns (mean)", "≈ 15 %", f"{100 * contact_turns:.0f} %"),
    ("max pressure, end of turn, 9 m/s", "≈ 180 kPa", f"{p_end[9.0] / 1e3:.0f} kPa"),
    ("max pressure, end of turn, 10 m/s", "≈ 320 kPa", f"{p_end[10.0] / 1e3:.0f} kPa"),
    ("r(45°) / r(135°) (mean)", "≈ 2", f"{ratio:.2f}"),
    ("r < r_seq in every turn", "yes", "yes" if below else "no"),
]
for what, paper, ours in rows:
    print(f"{what:36s} paper {paper:>10s}   skicarve {ours:>8s}")

# %%
# The edge pressure (the paper's Fig. 13)
# ---------------------------------------
# The pressure along the loaded edge at 9 m/s: in schuss spread over the whole ski, in
# the turns concentrated under the boot, and highest at the end of the turn (135°),
# where gravity and the centripetal force add up.

fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True, layout="constrained")
for ax, n in zip(axes, skis):
    eq = schusses[n].equilibrium
    ax.plot(eq.x, eq.edge_pressure / 1e3, color="0.5", label="schuss")
    for b, color in zip(angles, ("C0", "C1", "C3")):
        eq = turns[(n, 9.0, b)].equilibrium
        ax.plot(eq.x, eq.edge_pressure / 1e3, color=color, label=f"β = {b:.0f}°")
    ax.set_title(f"Ski {n}, 9 m/s")
    ax.set_xlabel("x [m] (tail < 0 < tip)")
axes[0].set_ylabel("pressure at the loaded edge [kPa]")
axes[1].legend(fontsize=8)
plt.show()

# %%
# The turn radius (the paper's Tab. 3)
# ------------------------------------
# The carved radius r lies below the skiing equation's r_seq in every turn, as the
# paper found: on snow the edge sinks in deeper at the waist than at the ends, and the
# ski bends into a tighter arc than on a rigid plane.

fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True, layout="constrained")
for ax, v in zip(axes, speeds):
    for n, color in zip(skis, ("C0", "C1")):
        ax.plot(angles, [turns[(n, v, b)].radius for b in angles], "o-", color=color, label=f"ski {n}: r")
        ax.plot(
            angles,
            [turns[(n, v, b)].r_seq for b in angles],
            "s--",
            color=color,
            lw=1,
            label=f"ski {n}: r_seq",
        )
    ax.set_title(f"{v:.0f} m/s")
    ax.set_xlabel("traverse angle β [deg]")
    ax.set_xticks(angles)
axes[0].set_ylabel("turn radius [m]")
axes[1].legend(fontsize=8)
plt.show()
