"""
Which of two skis carves tighter at 10 m/s?
===========================================

Ski A has a sidecut radius of 15.8 m, ski B of 20.9 m. An 80 kg skier on a 20° slope
carves a whole turn at 10 m/s on each. Which one carves the tighter turn, by how much,
and does the sidecut radius tell the whole story?

:func:`skicarve.turn_sweep` finds the equilibrium carved turn at every traverse angle
(0° across the slope, 90° in the fall line, 180° across again): the radius at which
the ski, loaded and edged by the skier, carves exactly that radius.
"""

import matplotlib.pyplot as plt
import numpy as np

import skicarve as sc

snow = sc.LinearSnow(k=1.2e7)  # soft piste snow [N/m³]
traverse = np.arange(30, 151, 10)  # traverse angle [deg]
skis = {name: sc.builtin_ski(name) for name in ("A", "B")}
sweeps = {
    name: sc.turn_sweep(ski, snow, mass=80, speed=10, slope_deg=20, traverse_deg=traverse)
    for name, ski in skis.items()
}

for name, sw in sweeps.items():
    r = [t.radius for t in sw.turns]
    print(
        f"ski {name} (R = {skis[name].sidecut_radius:.1f} m): radius {min(r):.1f} to "
        f"{max(r):.1f} m over {len(r)} angles"
        + (f", stopped: {sw.stop_reason}" if sw.stopped_at is not None else "")
    )

# %%
# The radius through the turn
# ---------------------------
# Both skis carve tighter as the turn goes on: past the fall line gravity adds to the
# centripetal force, the skier edges more, and the edged ski bends into a tighter arc.
# The dashed lines are Howe's rigid-snow radius :math:`R\cos\varphi` at the same
# edging angle; on snow the ski sinks in at the waist and carves tighter still.

fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4), layout="constrained")
for (name, sw), color in zip(sweeps.items(), ("C0", "C1")):
    b = [t.traverse_deg for t in sw.turns]
    ax1.plot(
        b,
        [t.radius for t in sw.turns],
        "o-",
        color=color,
        label=f"ski {name}, R = {skis[name].sidecut_radius:.1f} m",
    )
    ax1.plot(b, [t.r_hard for t in sw.turns], "--", color=color, lw=1, label=f"ski {name}, Howe R cos φ")
    ax2.plot(b, [t.edging_angle_deg for t in sw.turns], "o-", color=color, label=f"ski {name}")
ax1.set_xlabel("traverse angle β [deg]")
ax1.set_ylabel("turn radius [m]")
ax1.set_title("Carved radius at 10 m/s, 80 kg, 20° slope")
ax1.legend(fontsize=8)
ax2.set_xlabel("traverse angle β [deg]")
ax2.set_ylabel("edging angle φ [deg]")
ax2.set_title("Edging needed to hold the turn")
ax2.legend(fontsize=8)
plt.show()

# %%
# By how much?
# ------------
# The ratio of the two radii at each angle. A naive guess is the ratio of the
# sidecut radii, 15.8/20.9 = 0.76. The carved radii differ more than that: at the same
# speed a tighter turn needs a larger centripetal force, so the skier edges ski A
# further (right panel above), and more edging tightens its turn again.

common = sorted(set(sweeps["A"].traverse_deg) & set(sweeps["B"].traverse_deg))
ra = {t.traverse_deg: t.radius for t in sweeps["A"].turns}
rb = {t.traverse_deg: t.radius for t in sweeps["B"].turns}
ratio = [ra[b] / rb[b] for b in common]
print("r_A / r_B:", ", ".join(f"{b:.0f}°: {q:.2f}" for b, q in zip(common, ratio)))

fig, ax = plt.subplots(figsize=(6, 3.5), layout="constrained")
ax.plot(common, ratio, "o-", color="C2", label="carved radius, A / B")
ax.axhline(
    skis["A"].sidecut_radius / skis["B"].sidecut_radius, color="0.5", ls=":", label="sidecut radius, A / B"
)
ax.set_xlabel("traverse angle β [deg]")
ax.set_ylabel("ratio of the radii")
ax.set_title("Ski A carves tighter through the whole turn")
ax.legend(fontsize=8)
plt.show()
