"""The stiffness profile of a layup and the fit of a bending test."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ._base import _axes, _figure

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..analyses.bending import BendingFit
    from ..analyses.stiffness import StiffnessProfile


def plot_stiffness(prof: StiffnessProfile, axes=None, title: str = "") -> np.ndarray:
    """EI, GJ (with the series and the bounds) and z0 along x, on three axes.

    Parameters
    ----------
    prof : StiffnessProfile
        From :func:`skicarve.stiffness_profile`.
    axes : sequence of 3 matplotlib Axes, optional
        Where to draw (top to bottom); new ones when None.
    title : str
        Title of the top panel.

    Returns
    -------
    ndarray of 3 Axes
    """
    ax = _axes(axes, 3, sharex=True, figsize=(8, 6.5))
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
    return ax


def stiffness_figure(prof: StiffnessProfile, title: str = "") -> Figure:
    """:func:`plot_stiffness` on a new Figure (no pyplot); call ``savefig`` on it."""
    fig = _figure(figsize=(8, 6.5))
    plot_stiffness(prof, fig.subplots(3, 1, sharex=True), title)
    return fig


def plot_bending_fit(fit: BendingFit, axes=None, title: str = "") -> np.ndarray:
    """Data and fit, residuals, and EI with its ±2σ band, on three axes.

    Parameters
    ----------
    fit : BendingFit
        From :func:`skicarve.fit_bending_stiffness`.
    axes : sequence of 3 matplotlib Axes, optional
        Where to draw (top to bottom; the middle one for the residuals); new ones when
        None.
    title : str
        Title of the top panel.

    Returns
    -------
    ndarray of 3 Axes
    """
    ax = _axes(axes, 3, sharex=True, height_ratios=[2, 1, 2], figsize=(8, 7))
    ax[0].plot(fit.x_data, fit.dy_data * 1e3, "k.", ms=4, label="measured δ(F2) − δ(F1)")
    ax[0].plot(fit.x, fit.deflection * 1e3, "tab:blue", label="fit h1 + h2")
    ax[0].set(ylabel="deflection [mm]", title=title or f"three-point bending, ΔF = {fit.dF:g} N")
    ax[1].plot(fit.x_data, fit.residuals * 1e3, "k.", ms=4)
    ax[1].axhline(0, color="0.6", lw=0.8)
    ax[1].set(ylabel="residual [mm]")
    m = fit.reliable()
    ax[2].fill_between(
        fit.x[m], fit.EI_lo[m], fit.EI_hi[m], color="tab:blue", alpha=0.25, label="±2σ (noise)"
    )
    ax[2].plot(fit.x[m], fit.EI[m], "tab:blue", label="EI = M / δ''")
    ax[2].plot([fit.p], [fit.EI_at_load], "rv", label=f"EI at the load: {fit.EI_at_load:.0f} N m²")
    ax[2].set(ylabel="EI [N m²]", xlabel="x [m]")
    for a in ax:
        a.grid(alpha=0.3)
    ax[0].legend(fontsize=8)
    ax[2].legend(fontsize=8)
    return ax


def bending_figure(fit: BendingFit, title: str = "") -> Figure:
    """:func:`plot_bending_fit` on a new Figure (no pyplot); call ``savefig`` on it."""
    fig = _figure(figsize=(8, 7))
    plot_bending_fit(fit, fig.subplots(3, 1, sharex=True, height_ratios=[2, 1, 2]), title)
    return fig
