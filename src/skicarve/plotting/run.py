"""A simulated run: its track on the slope, its time series, the pressure under the ski,
the animation."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ._base import _ax, _axes, _figure, _legend_line

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ..analyses.run import Run


def plot_run_track(run: Run, ax=None) -> Axes:
    """The track of a simulated run on the slope, carved stretches in blue, skidded in red.

    x runs across the slope, y down the fall line (drawn downwards), both in m, to scale.

    Parameters
    ----------
    run : Run
        From :func:`skicarve.simulate`.
    ax : matplotlib Axes, optional
        Where to draw; a new one when None.

    Returns
    -------
    Axes
    """
    from matplotlib.collections import LineCollection

    ax = _ax(ax)
    pts = np.column_stack([run.x, run.y])
    segs = np.stack([pts[:-1], pts[1:]], axis=1)
    carved = run.carving[:-1] & run.carving[1:]
    colours = np.where(carved, "tab:blue", "tab:red")
    ax.add_collection(LineCollection(list(segs), colors=list(colours), linewidths=2.0))
    changes = [t.t_start for t in run.turns[1:]]
    for tc in changes:
        i = int(np.argmin(np.abs(run.t - tc)))
        ax.plot(run.x[i], run.y[i], "k|", ms=10)
    ax.plot(run.x[0], run.y[0], "ko", ms=5)
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    if not ax.yaxis_inverted():
        ax.invert_yaxis()
    ax.set(xlabel="across the slope x [m]", ylabel="down the fall line y [m]")
    ax.set_title(
        f"{run.ski_name} on {run.slope_deg:g}°: carved {100 * run.carved_share:.0f} % of the time",
        fontsize=10,
    )
    ax.legend(
        handles=[_legend_line("tab:blue", "carving"), _legend_line("tab:red", "skidding")],
        fontsize=8,
        loc="best",
    )
    ax.grid(alpha=0.3)
    return ax


def plot_run_timeseries(run: Run, axes=None) -> np.ndarray:
    """Speed, edging and skid angle, and the lateral force with what the snow holds,
    over time, on three axes; skidding stretches shaded.

    Parameters
    ----------
    run : Run
    axes : sequence of 3 matplotlib Axes, optional

    Returns
    -------
    ndarray of 3 Axes
    """
    ax = _axes(axes, 3, sharex=True, figsize=(8, 6.5))
    ax[0].plot(run.t, run.speed, "k")
    ax[0].set(ylabel="speed [m/s]")
    ax[1].plot(run.t, run.edging_deg, "tab:blue", label="edging φ")
    ax[1].plot(run.t, run.skid_deg, "tab:red", label="skid angle δ")
    ax[1].set(ylabel="[deg]")
    ax[1].legend(fontsize=8)
    ax[2].plot(run.t, np.abs(run.lateral_force), "k", label="|L|")
    hold = np.where(run.hold_force < 10 * run.normal_force, run.hold_force, np.nan)
    ax[2].plot(run.t, hold, "tab:green", ls="--", label="L_hold (snow)")
    ax[2].set(ylabel="lateral force [N]", xlabel="time t [s]")
    ax[2].legend(fontsize=8)
    skid = ~run.carving
    for a in ax:
        a.grid(alpha=0.3)
        if skid.any():
            a.fill_between(
                run.t, 0, 1, where=skid, color="tab:red", alpha=0.08, transform=a.get_xaxis_transform()
            )
    for tc in [t.t_start for t in run.turns[1:]]:
        for a in ax:
            a.axvline(tc, color="0.6", lw=0.8)
    return ax


def plot_run_pressure(run: Run, times, ax=None) -> Axes:
    """The pressure along the loaded edge at chosen instants of a run (each one the ski's
    exact equilibrium at that instant's load and edging, :meth:`Run.equilibrium_at`).

    Parameters
    ----------
    run : Run
    times : sequence of float
        Instants [s].
    ax : matplotlib Axes, optional

    Returns
    -------
    Axes
    """
    ax = _ax(ax)
    for tt in times:
        eq = run.equilibrium_at(tt)
        i = int(np.argmin(np.abs(run.t - tt)))
        ax.plot(
            eq.x,
            eq.edge_pressure / 1e3,
            label=f"t = {run.t[i]:.2f} s, φ = {abs(run.edging_deg[i]):.0f}°, T = {run.total_force[i]:.0f} N",
        )
    py = getattr(run.inputs.get("snow"), "yield_pressure", None)
    if py is not None:
        ax.axhline(py / 1e3, color="k", ls="--", lw=1, label=f"p_y = {py / 1e3:.0f} kPa")
    ax.set(xlabel="x along the ski [m]", ylabel="edge pressure [kPa]")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return ax


def run_figure(run: Run, times=None) -> Figure:
    """The track, the time series and the edge pressure at ``times`` (default: the
    instant of largest load of each of the first three turns) on one new Figure."""
    fig = _figure(figsize=(11, 8))
    grid = fig.add_gridspec(3, 2)
    plot_run_track(run, fig.add_subplot(grid[:2, 0]))
    ts = [fig.add_subplot(grid[0, 1])]
    ts += [fig.add_subplot(grid[1, 1], sharex=ts[0]), fig.add_subplot(grid[2, 1], sharex=ts[0])]
    plot_run_timeseries(run, ts)
    if times is None:
        times = []
        for k in range(min(3, len(run.turns))):
            sel = run.turn == k
            if sel.any():
                times.append(float(run.t[sel][np.argmax(run.total_force[sel])]))
    if times:
        plot_run_pressure(run, times, fig.add_subplot(grid[2, 0]))
    return fig


def animate_run(run: Run, path, *, fps: int = 10, speedup: float = 1.0, dpi: int = 80) -> None:
    """Write a small animation of a run (GIF through Pillow, which matplotlib always has;
    MP4 when the path ends in .mp4 and ffmpeg is installed): the skier moving along the
    track, carved stretches blue and skidded red, and the pressure along the loaded edge
    at each frame (the ski's exact equilibrium at that instant).

    Parameters
    ----------
    run : Run
    path : str or Path
        ``.gif`` or ``.mp4``.
    fps : int
        Frames per second of the animation.
    speedup : float
        Simulated seconds per second of animation.
    dpi : int
    """
    from pathlib import Path

    from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter

    path = Path(path)
    if path.suffix.lower() not in (".gif", ".mp4"):
        raise ValueError(f"animate_run: expected a .gif or .mp4 path, got {path.name!r}")
    if path.suffix.lower() == ".mp4" and not FFMpegWriter.isAvailable():
        raise RuntimeError("animate_run: writing MP4 needs ffmpeg; write a .gif instead")
    times = np.arange(run.t[0], run.t[-1], speedup / fps)
    fig = _figure(figsize=(9, 4.5))
    ax_track, ax_p = fig.subplots(1, 2, width_ratios=[1, 1.3])
    plot_run_track(run, ax_track)
    (dot,) = ax_track.plot([], [], "o", color="k", ms=8)
    eqs = [run.equilibrium_at(tt) for tt in times]
    pmax = max(float(np.max(eq.edge_pressure)) for eq in eqs) / 1e3
    (line,) = ax_p.plot([], [], "tab:blue")
    ax_p.set(xlim=(eqs[0].x[0], eqs[0].x[-1]), ylim=(0, 1.05 * pmax), xlabel="x along the ski [m]")
    ax_p.set_ylabel("edge pressure [kPa]")
    ax_p.grid(alpha=0.3)
    title = ax_p.set_title("")

    def frame(k):
        i = int(np.argmin(np.abs(run.t - times[k])))
        dot.set_data([run.x[i]], [run.y[i]])
        line.set_data(eqs[k].x, eqs[k].edge_pressure / 1e3)
        line.set_color("tab:blue" if run.carving[i] else "tab:red")
        title.set_text(
            f"t = {run.t[i]:.2f} s, v = {run.speed[i]:.1f} m/s, φ = {run.edging_deg[i]:.0f}°, "
            f"{'carving' if run.carving[i] else 'skidding'}"
        )
        return dot, line, title

    anim = FuncAnimation(fig, frame, frames=len(times), blit=False)
    writer = PillowWriter(fps=fps) if path.suffix.lower() == ".gif" else FFMpegWriter(fps=fps)
    anim.save(str(path), writer=writer, dpi=dpi)
