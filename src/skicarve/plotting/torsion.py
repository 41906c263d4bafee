"""The torsion sensitivity of the validation: the turn radius against GJ/EI."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ._base import _ax, _figure

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ..validation.torsion import TorsionSensitivity


def plot_torsion_sensitivity(ts: TorsionSensitivity, ax=None) -> Axes:
    """The turn radius against GJ/EI, relative to the ski as it is: one colour per
    edging angle, one line style per snow.

    Parameters
    ----------
    ts : TorsionSensitivity
        From :func:`skicarve.validation.torsion_sensitivity`.
    ax : matplotlib Axes, optional
        Where to draw; a new one when None.

    Returns
    -------
    Axes
    """
    ax = _ax(ax)
    rel = ts.relative()
    styles = ["-", "--", ":", "-."]
    colours = ["tab:blue", "tab:orange", "tab:red", "tab:green", "tab:purple"]
    ref = float(np.mean(ts.gj_over_ei / ts.gj_factors)) * ts.reference_factor
    for i, phi in enumerate(ts.angles_deg):
        for j, k in enumerate(ts.ks):
            ax.plot(
                ts.gj_over_ei,
                rel[i, j],
                color=colours[i % len(colours)],
                ls=styles[j % len(styles)],
                marker="o",
                ms=3,
                label=f"φ = {phi:g}°, k = {k:.1e} N/m³",
            )
    ax.axvline(ref, color="0.5", lw=0.8)
    ax.axhline(1.0, color="0.5", lw=0.8)
    ax.set_xscale("log")
    ax.set_xlabel("GJ / EI [-]  (grey line: the ski as it is)")
    ax.set_ylabel("r / r(ski as it is) [-]")
    ax.set_title(
        f"When torsion matters: {ts.ski_name}, apex load of a {ts.mass:g} kg skier on {ts.slope_deg:g}°",
        fontsize=10,
    )
    ax.legend(fontsize=7, ncol=len(ts.angles_deg), loc="upper right", framealpha=0.85)
    return ax


def torsion_figure(ts: TorsionSensitivity) -> Figure:
    """:func:`plot_torsion_sensitivity` on a new Figure (no pyplot); call ``savefig`` on it."""
    fig = _figure(figsize=(8.0, 5.2))
    plot_torsion_sensitivity(ts, fig.add_subplot())
    return fig
