"""The carving diagram: max pressure over speed and traverse angle, with the yield and
groove-wall shear contours."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ._base import _ax, _figure, _legend_line

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ..analyses.limits import CarvingDiagram


def plot_carving_diagram(diag: CarvingDiagram, ax=None, *, colorbar: bool = True) -> Axes:
    """The carving diagram on one axes: max pressure over speed and traverse angle, the
    regions without a carved turn, the yield contour and the skiing-equation limit.

    Parameters
    ----------
    diag : CarvingDiagram
        From :func:`skicarve.carving_diagram`.
    ax : matplotlib Axes, optional
        Where to draw; a new one when None.
    colorbar : bool
        Add a colour bar of the pressure beside ``ax``.

    Returns
    -------
    Axes
    """
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    ax = _ax(ax)
    V, B = np.meshgrid(diag.speed, diag.traverse_deg)
    p = diag.max_pressure / 1e3
    finite = np.isfinite(p)
    py = diag.yield_pressure
    mesh = ax.pcolormesh(
        V,
        B,
        np.ma.masked_invalid(p),
        shading="nearest",
        cmap="viridis",
        vmin=0.0,
        vmax=_pressure_scale(p, py),
    )
    if colorbar:
        ax.figure.colorbar(mesh, ax=ax, label="max pressure [kPa]", extend="max")
    handles = []
    for code, colour, label in (
        (1, "#d9d9d9", "no carved turn (skiing equation)"),
        (2, "#e07b7b", "no equilibrium"),
    ):
        mask = diag.status == code
        if mask.any():
            ax.pcolormesh(
                V,
                B,
                np.ma.masked_where(~mask, np.ones_like(p)),
                shading="nearest",
                cmap=ListedColormap([colour]),
                vmin=0,
                vmax=1,
            )
            handles.append(Patch(color=colour, label=label))
    if py is not None and math.isfinite(py) and finite.sum() >= 4:
        handles += _yield_contour(ax, V, B, p, py)
    sm = getattr(diag, "shear_margin", None)
    if sm is not None and finite.sum() >= 4:
        handles += _shear_contour(ax, V, B, sm)
    ax.plot(diag.skiing_equation_limit, diag.traverse_deg, "k--", lw=1.2)
    handles.append(_legend_line("k", "skiing-equation limit", "--"))
    ax.set_xlim(diag.speed[0], diag.speed[-1])
    ax.set_xlabel("speed v [m/s]")
    ax.set_ylabel("traverse angle β [deg]  (90 = fall line)")
    ax.set_title(
        f"Carving diagram: {diag.ski_name}, {diag.mass:g} kg, slope {diag.slope_deg:g}°\n{diag.snow_label}",
        fontsize=10,
    )
    ax.legend(handles=handles, loc="upper left", fontsize=8, framealpha=0.85)
    return ax


def _pressure_scale(p_kpa: np.ndarray, py: float | None) -> float:
    """Top of the colour scale [kPa]: the 99th percentile, at most 3 p_y."""
    vmax = float(np.nanpercentile(p_kpa, 99)) if np.isfinite(p_kpa).any() else 1.0
    if py is not None and math.isfinite(py):
        vmax = min(vmax, 3.0 * py / 1e3)
    return vmax


def _yield_contour(ax, V, B, p_kpa, py) -> list:
    """The p = p_y contour and the hatched yielding region; their legend handles."""
    from matplotlib.patches import Patch

    handles = []
    pm = np.ma.masked_invalid(p_kpa)
    if np.nanmin(p_kpa) < py / 1e3 < np.nanmax(p_kpa):
        ax.contour(V, B, pm, levels=[py / 1e3], colors="white", linewidths=2.0)
        handles.append(_legend_line("white", f"yield: p = {py / 1e3:.0f} kPa"))
    if np.nanmax(p_kpa) > py / 1e3:
        ax.contourf(V, B, pm, levels=[py / 1e3, np.inf], colors="none", hatches=["//"])
        handles.append(Patch(facecolor="none", edgecolor="k", hatch="//", label="snow yields: skids"))
    return handles


def _shear_contour(ax, V, B, margin) -> list:
    """The L = C contour (the groove wall's shear capacity) and the hatched region where
    the wall shears off; their legend handles."""
    from matplotlib.patches import Patch

    handles: list = []
    m = np.ma.masked_invalid(np.where(np.isinf(margin), 1e3, margin))
    if not np.isfinite(margin).any():
        return handles
    if np.nanmin(margin) < 1.0 < np.nanmax(margin):
        ax.contour(V, B, m, levels=[1.0], colors="orange", linewidths=2.0, linestyles="-.")
        handles.append(_legend_line("orange", "shear: L = C (groove wall)", "-."))
    if np.nanmax(margin) > 1.0:
        ax.contourf(V, B, m, levels=[1.0, np.inf], colors="none", hatches=["\\\\"])
        handles.append(Patch(facecolor="none", edgecolor="k", hatch="\\\\", label="wall shears off: skids"))
    return handles


def diagram_figure(diag: CarvingDiagram) -> Figure:
    """:func:`plot_carving_diagram` on a new Figure (no pyplot); call ``savefig`` on it."""
    fig = _figure(figsize=(8.0, 5.2))
    plot_carving_diagram(diag, fig.add_subplot())
    return fig
