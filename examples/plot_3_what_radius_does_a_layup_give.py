"""
What radius does a layup give?
==============================

A ski builder has a construction on paper: the planform and the layers from the base to
the top sheet (``layup_allmountain.toml`` in this folder: P-tex base, steel edges, glass,
one sheet of titanal, a milled ash core, glass, ABS top sheet). What bending and torsional
stiffness does it give, and what radius does the finished ski carve? And what does the
titanal sheet do to that?

:func:`skicarve.load_layup` reads the layup, :func:`skicarve.layup_to_ski` computes EI,
GJ and the line density per station and returns a ski ready for the solvers.
"""

from dataclasses import replace
from pathlib import Path

import matplotlib.pyplot as plt

import skicarve as sc

here = Path(__file__).parent if "__file__" in globals() else Path.cwd()
layup = sc.load_layup(here / "layup_allmountain.toml")
ski, stiffness = sc.layup_to_ski(layup)

# the same ski without its titanal sheet
no_ti = replace(layup, name="without titanal", layers=[la for la in layup.layers if la.name != "titanal"])
ski_no_ti, stiffness_no_ti = sc.layup_to_ski(no_ti)

print(f"sidecut radius {ski.sidecut_radius:.1f} m, mass {ski.mass:.2f} kg")
print(
    f"EI max {stiffness.EI.max():.0f} N m², mean {ski.mean_EI:.0f} N m²; "
    f"without titanal: max {stiffness_no_ti.EI.max():.0f}, mean {ski_no_ti.mean_EI:.0f} N m²"
)

# %%
# The stiffness along the ski
# ---------------------------
# EI follows the core's thickness, thickest under the binding. The titanal sheet, a
# stiff metal well away from the neutral axis, adds about a fifth of the bending
# stiffness and half of the torsional one. GJ is bracketed by two independent
# formulations (Prandtl below, warping above); the band is barely visible.

fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4), layout="constrained")
for s, label, color in ((stiffness, "with titanal", "C0"), (stiffness_no_ti, "without", "C1")):
    ax1.plot(s.x, s.EI, color=color, label=label)
    ax2.fill_between(s.x, s.GJ_lower, s.GJ_upper, color=color, alpha=0.3)
    ax2.plot(s.x, s.GJ, color=color, label=label)
ax1.set_xlabel("x [m] (tail < 0 < tip)")
ax1.set_ylabel("EI [N m²]")
ax1.set_title("Bending stiffness")
ax1.legend()
ax2.set_xlabel("x [m]")
ax2.set_ylabel("GJ [N m²]")
ax2.set_title("Torsional stiffness (band: the two bounds)")
ax2.legend()
plt.show()

# %%
# The radius it carves
# --------------------
# An 80 kg skier on a 20° slope in the fall line (traverse 90°) at increasing speed.
# Faster means more edging and a tighter turn, and a much higher peak pressure. The
# titanal sheet adds about a fifth to EI and half to GJ, yet it changes the carved
# radius and the peak pressure by only a few per cent: in a carved turn the sidecut
# and the edging angle set the radius. Above 11.4 m/s the skiing equation has no root:
# the edging angle would have to reach 90°.

snow = sc.LinearSnow(k=4e7)  # medium piste snow [N/m³]
speeds = [6.0, 8.0, 9.0, 10.0, 11.0, 12.0]  # [m/s]
fig, (ax, axp) = plt.subplots(1, 2, figsize=(10, 4), layout="constrained")
for s_ski, label, color in ((ski, "with titanal", "C0"), (ski_no_ti, "without titanal", "C1")):
    radii, pmax, v_ok = [], [], []
    for v in speeds:
        try:
            t = sc.carved_turn(s_ski, snow, mass=80, speed=v, slope_deg=20, traverse_deg=90)
        except sc.NoCarvedTurnError as exc:
            print(f"{label}, {v:.0f} m/s: no carved turn ({exc})")
            continue
        if t.converged:
            radii.append(t.radius)
            pmax.append(t.max_pressure / 1e3)
            v_ok.append(v)
            print(f"{label}, {v:4.1f} m/s: r = {t.radius:5.2f} m at {t.edging_angle_deg:4.1f}°")
    ax.plot(v_ok, radii, "o-", color=color, label=label)
    axp.plot(v_ok, pmax, "o-", color=color, label=label)
ax.axhline(ski.sidecut_radius, color="0.5", ls=":", label=f"sidecut radius {ski.sidecut_radius:.1f} m")
ax.set_xlabel("speed [m/s]")
ax.set_ylabel("carved radius in the fall line [m]")
ax.set_ylim(0, None)
ax.set_title("Radius of the finished ski, 80 kg, 20° slope")
ax.legend(fontsize=8)
axp.set_xlabel("speed [m/s]")
axp.set_ylabel("maximum pressure [kPa]")
axp.set_title("Peak pressure under the edge")
axp.legend(fontsize=8)
plt.show()
