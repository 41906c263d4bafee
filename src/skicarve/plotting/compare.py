"""Comparisons of skis (edge pressure, the turn along the ski, carving limits) and
design fronts."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ._base import _ax, _axes, _figure
from .ski import ski_figure

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ..analyses.compare import SkiComparison
    from ..analyses.design import ParetoFront


def plot_edge_pressure(comp: SkiComparison, ax=None, i_snow: int = 0) -> Axes:
    """The pressure along the loaded edge [kPa] of each ski at the comparison's common load
    (:func:`skicarve.analyses.compare.comparison`), with the snow's yield pressure."""
    ax = _ax(ax)
    label, snow = comp.snows[i_snow]
    for i, ski in enumerate(comp.skis):
        eq = comp.loaded[(i, i_snow)]
        ax.plot(
            eq.x, eq.edge_pressure / 1e3, label=ski.name if eq.converged else f"{ski.name} (not converged)"
        )
    if snow.yield_pressure is not None:
        ax.axhline(snow.yield_pressure / 1e3, color="k", ls="--", lw=0.8, label="yield pressure")
    ax.set(
        xlabel="x [m]",
        ylabel="edge pressure [kPa]",
        title=f"at Fz = {comp.Fz:.0f} N, φ = {comp.edging_angle_deg:g}° on {label}",
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return ax


def plot_turn_along(comp: SkiComparison, axes=None, i_snow: int = 0) -> np.ndarray:
    """Turn radius [m] and edging angle [deg] of each ski along a whole turn (traverse
    angle 0 to 180°), on two axes."""
    ax = _axes(axes, 2, sharex=True, figsize=(7, 6))
    label, _ = comp.snows[i_snow]
    for i, ski in enumerate(comp.skis):
        sw = comp.sweeps[(i, i_snow)]
        (line,) = ax[0].plot(sw.traverse_deg, sw.column("radius"), "o-", ms=3, label=ski.name)
        ax[1].plot(sw.traverse_deg, sw.column("edging_angle_deg"), "o-", ms=3, color=line.get_color())
    ax[0].set(ylabel="turn radius r [m]", title=f"{comp.speed:g} m/s on {comp.slope_deg:g}°, {label}")
    ax[1].set(xlabel="traverse angle β [deg]", ylabel="edging angle φ [deg]")
    for a in ax:
        a.grid(alpha=0.3)
    ax[0].legend(fontsize=8)
    return ax


def plot_carving_limits(comp: SkiComparison, ax=None) -> Axes:
    """The carving-limit speed [m/s] per traverse angle of each ski on each snow with a
    yield pressure."""
    ax = _ax(ax)
    for j, (label, snow) in enumerate(comp.snows):
        if snow.yield_pressure is None:
            continue
        for i, ski in enumerate(comp.skis):
            ls = ["-", "--", ":", "-."][j % 4]
            ax.plot(
                comp.traverse_deg,
                comp.limit_speeds(i, j),
                ls,
                marker="o",
                ms=3,
                color=f"C{i}",
                label=f"{ski.name}, {label}",
            )
    ax.set(
        xlabel="traverse angle β [deg]",
        ylabel="carving limit speed [m/s]",
        title=f"{comp.mass:g} kg on {comp.slope_deg:g}°: the highest speed that still carves",
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return ax


def comparison_figures(comp: SkiComparison) -> dict[str, Figure]:
    """The figures of a comparison on new Figures (no pyplot): ``skis`` (planform, camber,
    EI, GJ), ``pressure``, ``turn`` and ``limits`` (when a snow has a yield pressure)."""
    figs = {"skis": ski_figure(comp.skis)}
    fig = _figure(figsize=(8, 4.5))
    for j in range(len(comp.snows)):
        plot_edge_pressure(comp, fig.add_subplot(1, len(comp.snows), j + 1), j)
    figs["pressure"] = fig
    fig = _figure(figsize=(5.5 * len(comp.snows), 6.5))
    sub = fig.subplots(2, len(comp.snows), sharex=True, squeeze=False)
    for j in range(len(comp.snows)):
        plot_turn_along(comp, sub[:, j], j)
    figs["turn"] = fig
    if any(s.yield_pressure is not None for _, s in comp.snows):
        fig = _figure(figsize=(8, 4.5))
        plot_carving_limits(comp, fig.add_subplot())
        figs["limits"] = fig
    return figs


def plot_pareto(front: ParetoFront, ax=None) -> Axes:
    """The Pareto front of :func:`skicarve.analyses.design.pareto_front`: the two quantities
    of each design on it (infeasible points hollow)."""
    ax = _ax(ax)
    ok = np.asarray(front.feasible, bool)
    ax.plot(front.second, front.first, "-", color="0.6", lw=1)
    ax.plot(front.second[ok], front.first[ok], "o", color="C0", label="designs on the front")
    if np.any(~ok):
        ax.plot(front.second[~ok], front.first[~ok], "o", mfc="none", color="C3", label="constraints not met")
    a, b = front.first_target, front.second_target
    where = f" at {a.speed:g} m/s, β {a.traverse_deg:g}°" if a.speed is not None else ""
    ax.set(
        xlabel=b.quantity.replace("_", " "), ylabel=a.quantity.replace("_", " "), title=f"trade-off{where}"
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return ax


def pareto_figure(front: ParetoFront) -> Figure:
    """:func:`plot_pareto` on a new Figure (no pyplot)."""
    fig = _figure(figsize=(7, 4.8))
    plot_pareto(front, fig.add_subplot())
    return fig
