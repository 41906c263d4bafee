"""
When does this snow make me skid?
=================================

The snow holds a carving ski only as long as the pressure under the edge stays below
the snow's yield (shear) pressure p_y; above it the snow breaks away and the ski skids.
The paper quotes 40 kPa for soft snow and 340 kPa for very hard snow. So: up to which
speed can an 80 kg skier on a 20° slope carve ski A on each kind of snow?

:func:`skicarve.carving_limit` finds the highest speed at which the equilibrium carved
turn keeps ``max k e ≤ p_y``, and says what ends carving there: the snow's yield, the
skiing equation, or the equilibrium. :func:`skicarve.snow_preset` gives named snows
(stiffness k and p_y, each number with its source in ``sc.SNOW_PRESETS``).
"""

import matplotlib.pyplot as plt
import numpy as np

import skicarve as sc

ski = sc.builtin_ski("A")
presets = ["soft", "medium", "hard", "very-hard", "world-cup"]
limits = {}
for name in presets:
    snow = sc.snow_preset(name)
    lim = sc.carving_limit(ski, snow, mass=80, slope_deg=20, traverse_deg=90)
    limits[name] = lim
    speed = "none" if lim.speed is None else f"{lim.speed:.1f} m/s"
    print(
        f"{name:10s} k = {snow.k:7.1e} N/m³, p_y = {snow.yield_pressure / 1e3:3.0f} kPa: "
        f"carves up to {speed} (limited by {lim.limited_by})"
    )

# %%
# The limit speed on each snow
# ----------------------------
# On every preset the limit is low, between 2.7 and 4.5 m/s, far below the
# skiing-equation limit of this turn: in this static, elastic model the edge pressure
# of a purely carved turn exceeds the yield pressure at moderate speeds, which is the
# paper's own conclusion for its soft snow. The limit does not grow with the hardness:
# stiffer snow carries the ski on a narrower band along the edge, so the peak pressure
# grows faster with k than the presets' p_y do. (A preset on which the snow yields at
# every speed would show a grey bar.)

fig, ax = plt.subplots(figsize=(7, 3.8), layout="constrained")
v = [limits[n].speed or 0.0 for n in presets]
bars = ax.bar(presets, v, color=["C0" if limits[n].speed else "0.8" for n in presets])
for b, n in zip(bars, presets):
    lim = limits[n]
    text = "yields at\nevery speed" if lim.speed is None else f"{lim.speed:.1f} m/s"
    ax.annotate(
        text,
        (b.get_x() + b.get_width() / 2, b.get_height()),
        ha="center",
        va="bottom",
        fontsize=8,
        xytext=(0, 2),
        textcoords="offset points",
    )
ax.axhline(
    limits["hard"].skiing_equation_limit,
    color="C3",
    ls=":",
    label="skiing-equation limit (no carved turn above)",
)
ax.set_ylabel("highest carving speed [m/s]")
ax.set_title("Ski A, 80 kg, 20° slope, fall line: carving before the snow yields")
ax.set_ylim(0, 1.2 * limits["hard"].skiing_equation_limit)
ax.legend(fontsize=8, loc="upper left")
plt.show()

# %%
# What happens at the edge
# ------------------------
# On hard snow (p_y = 220 kPa), the edge pressure of the turn at the limit speed just
# touches p_y under the boot; 2 m/s faster it exceeds p_y along a stretch of the edge:
# there the ski starts to skid. ``Turn.equilibrium`` holds the full solution, and
# ``verdict()`` says where the edge yields.

snow = sc.snow_preset("hard")
v_lim = limits["hard"].speed
fig, ax = plt.subplots(figsize=(7, 3.8), layout="constrained")
for speed, color in ((v_lim, "C0"), (v_lim + 2.0, "C3")):
    t = sc.carved_turn(ski, snow, mass=80, speed=speed, slope_deg=20, traverse_deg=90)
    eq = t.equilibrium
    print(f"{speed:.1f} m/s: r = {t.radius:.1f} m, edging {t.edging_angle_deg:.0f}°, {t.verdict()}")
    ax.plot(eq.x, eq.edge_pressure / 1e3, color=color, label=f"{speed:.1f} m/s")
    p, py = eq.edge_pressure / 1e3, snow.yield_pressure / 1e3
    if np.any(p > py):
        ax.fill_between(
            eq.x,
            py,
            p,
            where=p > py,
            color=color,
            alpha=0.3,
            label=f"{speed:.1f} m/s: above p_y, the ski skids",
        )
ax.axhline(snow.yield_pressure / 1e3, color="k", ls="--", lw=1, label="p_y of hard snow")
ax.set_xlabel("x [m] (tail < 0 < tip)")
ax.set_ylabel("elastic pressure at the loaded edge [kPa]")
ax.set_title("Hard snow: edge pressure at and above the carving limit")
ax.legend(fontsize=8)
plt.show()
