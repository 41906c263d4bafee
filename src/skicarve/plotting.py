"""Figures of the analyses (matplotlib :class:`~matplotlib.figure.Figure` objects, no pyplot
and no backend switching): the stiffness profile of a layup, a bending-test fit and the
carving diagram. Call ``savefig`` on the result, or show it in a notebook.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .analyses.bending import BendingFit
    from .analyses.limits import CarvingDiagram
    from .analyses.stiffness import StiffnessProfile


def stiffness_figure(prof: StiffnessProfile, title: str = ""):
    """EI, GJ (with the series and the bounds) and z0 along x (matplotlib Figure)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 6.5), layout="constrained")
    ax = fig.subplots(3, 1, sharex=True)
    ax[0].plot(prof.x, prof.EI, "k.-", label="EI")
    ax[0].set(ylabel="EI [N m²]", title=title or "stiffness from the layup")
    ax[1].plot(prof.x, prof.GJ, "k.-", label=f"GJ ({prof.method})")
    ax[1].fill_between(prof.x, prof.GJ_lower, prof.GJ_upper, color="0.8", label="Prandtl–warping bounds")
    ax[1].plot(prof.x, prof.GJ_series, "--", color="tab:red", label="rectangle series (paper)")
    ax[1].set(ylabel="GJ [N m²]")
    ax[2].plot(prof.x, prof.z0 * 1e3, "k.-", label="neutral axis z0")
    ax[2].plot(prof.x, prof.thickness * 1e3, color="0.5", label="thickness")
    ax[2].set(ylabel="[mm]", xlabel="x [m]")
    for a in ax:
        a.legend(fontsize=8)
        a.grid(alpha=0.3)
    return fig


def bending_figure(fit: BendingFit, title: str = ""):
    """Data and fit, residuals, and EI with its ±2σ band (matplotlib Figure)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 7), layout="constrained")
    ax = fig.subplots(3, 1, sharex=True, height_ratios=[2, 1, 2])
    ax[0].plot(fit.x_data, fit.dy_data * 1e3, "k.", ms=4, label="measured δ(F2) − δ(F1)")
    ax[0].plot(fit.x, fit.deflection * 1e3, "tab:blue", label="fit h1 + h2")
    ax[0].set(ylabel="deflection [mm]", title=title or f"three-point bending, ΔF = {fit.dF:g} N")
    ax[1].plot(fit.x_data, fit.residuals * 1e3, "k.", ms=4)
    ax[1].axhline(0, color="0.6", lw=0.8)
    ax[1].set(ylabel="residual [mm]")
    m = fit.reliable()
    ax[2].fill_between(fit.x[m], fit.EI_lo[m], fit.EI_hi[m], color="tab:blue", alpha=0.25,
                       label="±2σ (noise)")
    ax[2].plot(fit.x[m], fit.EI[m], "tab:blue", label="EI = M / δ''")
    ax[2].plot([fit.p], [fit.EI_at_load], "rv", label=f"EI at the load: {fit.EI_at_load:.0f} N m²")
    ax[2].set(ylabel="EI [N m²]", xlabel="x [m]")
    for a in ax:
        a.grid(alpha=0.3)
    ax[0].legend(fontsize=8)
    ax[2].legend(fontsize=8)
    return fig


def diagram_figure(diag: CarvingDiagram):
    """The carving diagram as a matplotlib figure (Agg; call ``savefig``)."""
    from matplotlib.colors import ListedColormap
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    fig = Figure(figsize=(8.0, 5.2), layout="constrained")
    ax = fig.add_subplot()
    V, B = np.meshgrid(diag.speed, diag.traverse_deg)
    p = diag.max_pressure / 1e3
    finite = np.isfinite(p)
    vmax = np.nanpercentile(p, 99) if finite.any() else 1.0
    py = diag.yield_pressure
    if py is not None and math.isfinite(py):
        vmax = min(vmax, 3.0 * py / 1e3)
    mesh = ax.pcolormesh(V, B, np.ma.masked_invalid(p), shading="nearest", cmap="viridis",
                         vmin=0.0, vmax=vmax)
    fig.colorbar(mesh, ax=ax, label="max pressure [kPa]", extend="max")
    handles = []
    for code, colour, label in ((1, "#d9d9d9", "no carved turn (skiing equation)"),
                                (2, "#e07b7b", "no equilibrium")):
        mask = diag.status == code
        if mask.any():
            ax.pcolormesh(V, B, np.ma.masked_where(~mask, np.ones_like(p)), shading="nearest",
                          cmap=ListedColormap([colour]), vmin=0, vmax=1)
            handles.append(Patch(color=colour, label=label))
    if py is not None and math.isfinite(py) and finite.sum() >= 4:
        pm = np.ma.masked_invalid(p)
        if np.nanmin(p) < py / 1e3 < np.nanmax(p):
            ax.contour(V, B, pm, levels=[py / 1e3], colors="white", linewidths=2.0)
            handles.append(_legend_line("white", f"yield: p = {py / 1e3:.0f} kPa"))
        if np.nanmax(p) > py / 1e3:
            ax.contourf(V, B, pm, levels=[py / 1e3, np.inf], colors="none", hatches=["//"])
            handles.append(Patch(facecolor="none", edgecolor="k", hatch="//",
                                 label="snow yields: skids"))
    ax.plot(diag.skiing_equation_limit, diag.traverse_deg, "k--", lw=1.2)
    handles.append(_legend_line("k", "skiing-equation limit", "--"))
    ax.set_xlim(diag.speed[0], diag.speed[-1])
    ax.set_xlabel("speed v [m/s]")
    ax.set_ylabel("traverse angle β [deg]  (90 = fall line)")
    ax.set_title(f"Carving diagram: {diag.ski_name}, {diag.mass:g} kg, slope {diag.slope_deg:g}°\n"
                 f"{diag.snow_label}", fontsize=10)
    ax.legend(handles=handles, loc="upper left", fontsize=8, framealpha=0.85)
    return fig


def _legend_line(colour, label, ls="-"):
    from matplotlib.lines import Line2D

    return Line2D([], [], color=colour, ls=ls, lw=2.0, label=label)
