"""Skis side by side: planform, camber, EI and GJ along the ski."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ._base import _ax, _axes, _figure

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ..model.ski import Ski


def _ski_list(skis) -> list:
    """One ski or a sequence of skis as a list."""
    from ..model.ski import Ski

    return [skis] if isinstance(skis, Ski) else list(skis)


def plot_planform(skis: Ski | Sequence[Ski], ax=None) -> Axes:
    """The running surface seen from above: ±w(x) [mm] of each ski, the widest points marked."""
    ax = _ax(ax)
    for ski in _ski_list(skis):
        (line,) = ax.plot(ski.x, 1e3 * ski.half_width, label=ski.name)
        ax.plot(ski.x, -1e3 * ski.half_width, color=line.get_color())
        for xp in (ski.x_tail_contact, ski.x_shovel_contact):
            wp = 1e3 * float(ski.interp("half_width", xp))
            ax.plot([xp, xp], [-wp, wp], ":", color=line.get_color(), lw=0.8)
    ax.set(xlabel="x [m]", ylabel="±w [mm]", title="planform")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return ax


def plot_camber(skis: Ski | Sequence[Ski], ax=None) -> Axes:
    """The unloaded height c(x) [mm] of the running surface (camber, tip and tail rise)."""
    ax = _ax(ax)
    for ski in _ski_list(skis):
        ax.plot(ski.x, 1e3 * ski.camber, label=ski.name)
    ax.set(xlabel="x [m]", ylabel="c [mm]", title="camber (unloaded)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return ax


def plot_stiffness_along(skis: Ski | Sequence[Ski], ax=None, field: str = "EI") -> Axes:
    """EI(x) or GJ(x) [N m²] (``field``) of each ski."""
    if field not in ("EI", "GJ"):
        raise ValueError(f"field: expected 'EI' or 'GJ', got {field!r}")
    ax = _ax(ax)
    for ski in _ski_list(skis):
        ax.plot(ski.x, getattr(ski, field), label=ski.name)
    ax.set(
        xlabel="x [m]",
        ylabel=f"{field} [N m²]",
        title=f"{field} ({'bending' if field == 'EI' else 'torsion'})",
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return ax


def plot_ski(skis: Ski | Sequence[Ski], axes=None) -> np.ndarray:
    """Planform, camber, EI and GJ along x of one ski or several, on four axes.

    Parameters
    ----------
    skis : Ski or sequence of Ski
    axes : sequence of 4 matplotlib Axes, optional
        Where to draw (planform, camber, EI, GJ); new ones (2 x 2) when None.

    Returns
    -------
    ndarray of 4 Axes

    Examples
    --------
    >>> import skicarve as sc
    >>> from skicarve.plotting import plot_ski
    >>> ax = plot_ski([sc.builtin_ski("A"), sc.builtin_ski("B")])  # doctest: +SKIP
    """
    if axes is None:
        import matplotlib.pyplot as plt

        _, axes = plt.subplots(2, 2, layout="constrained", figsize=(10, 6.5))
    ax = _axes(axes, 4)
    plot_planform(skis, ax[0])
    plot_camber(skis, ax[1])
    plot_stiffness_along(skis, ax[2], "EI")
    plot_stiffness_along(skis, ax[3], "GJ")
    return ax


def ski_figure(skis: Ski | Sequence[Ski]) -> Figure:
    """:func:`plot_ski` on a new Figure (no pyplot); call ``savefig`` on it."""
    fig = _figure(figsize=(10, 6.5))
    plot_ski(skis, fig.subplots(2, 2))
    return fig
