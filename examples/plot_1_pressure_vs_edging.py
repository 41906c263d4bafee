"""
How does my ski's pressure change with edging?
==============================================

A skier presses ski A into soft piste snow with 1200 N and edges it more and more. How
much of the running surface still touches, how high does the pressure under the
loaded edge get, and where along the ski?

:func:`skicarve.equilibrium` solves the bent and twisted ski on the snow for each
edging angle at the binding. All quantities are SI: the pressure comes out in Pa and is
shown in kPa.
"""

import matplotlib.pyplot as plt
import numpy as np

import skicarve as sc

ski = sc.builtin_ski("A")
snow = sc.LinearSnow(k=1.2e7)  # soft piste snow [N/m³]
angles = [0, 10, 20, 30, 40, 50, 60]  # edging angle at the binding [deg]
results = [sc.equilibrium(ski, snow, Fz=1200, edging_angle_deg=a) for a in angles]
assert all(r.converged for r in results)

for a, r in zip(angles, results):
    print(
        f"{a:3d} deg: contact {100 * r.contact_ratio:5.1f} %, max pressure "
        f"{r.max_pressure / 1e3:6.1f} kPa at x = {r.max_pressure_x:+.2f} m, Mx = {r.Mx:6.1f} N m"
    )

# %%
# The pressure along the loaded edge
# ----------------------------------
# In schuss (0°) the whole width carries the load and the edge pressure is low and
# spread out. Edged, the ski rests on its loaded edge only: the contact shrinks to a
# narrow band along the edge, so the same load gives a much higher pressure, highest
# under the boot.

fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4), layout="constrained")
cmap = plt.get_cmap("viridis")
for i, (a, r) in enumerate(zip(angles, results)):
    ax1.plot(r.x, r.edge_pressure / 1e3, color=cmap(i / (len(angles) - 1)), label=f"{a}°")
ax1.set_xlabel("position along the ski x [m] (tail < 0 < tip)")
ax1.set_ylabel("pressure at the loaded edge [kPa]")
ax1.set_title("Edge pressure, Fz = 1200 N")
ax1.set_ylim(0, 1.3 * max(r.max_pressure for r in results) / 1e3)  # room for the legend
ax1.legend(title="edging", ncols=4, fontsize=8, loc="upper center")

ax2.plot(angles, [r.max_pressure / 1e3 for r in results], "o-", color="C3")
ax2.set_xlabel("edging angle at the binding [deg]")
ax2.set_ylabel("maximum pressure [kPa]", color="C3")
ax2b = ax2.twinx()
ax2b.plot(angles, [100 * r.contact_ratio for r in results], "s--", color="C0")
ax2b.set_ylabel("contact / running surface [%]", color="C0")
ax2.set_title("Peak pressure rises as the contact shrinks")
plt.show()

# %%
# The pressure under the ski at 40°
# ---------------------------------
# The full pressure field ``pressure`` [Pa] lives on the grid ``x`` × ``y`` (``y``
# across the ski, the loaded edge at y < 0). The grey line is the outline of the ski;
# where it stays white, the ski does not touch the snow.

r = results[angles.index(40)]
fig, ax = plt.subplots(figsize=(10, 3), layout="constrained")
X = np.broadcast_to(r.x[:, None], r.y.shape)  # y [m] has one row per x
p = np.ma.masked_where(r.pressure <= 0, r.pressure / 1e3)
pcm = ax.pcolormesh(X, r.y * 1e3, p, shading="gouraud", cmap="magma_r")
ax.plot(r.x, -r.half_width * 1e3, color="0.4", lw=1)
ax.plot(r.x, r.half_width * 1e3, color="0.4", lw=1)
ax.set_xlabel("x [m]")
ax.set_ylabel("y [mm]")
ax.set_title("Pressure under ski A edged to 40° (kPa)")
fig.colorbar(pcm, ax=ax, label="kPa")
plt.show()
