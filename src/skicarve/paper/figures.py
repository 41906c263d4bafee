"""Figures 6–14 of the paper study.

The ``plot_*`` functions draw one panel on a matplotlib ``ax`` (a new one from
``pyplot`` when None) and return it, for use in notebooks and other figures. The
``fig*`` functions build whole figures of the study as :class:`matplotlib.figure.Figure`
objects without pyplot, so the library never chooses or switches a backend.
"""

from __future__ import annotations

import numpy as np
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize
from matplotlib.figure import Figure

from .study import SPEEDS, TRAVERSES, YIELD_CASE, YIELD_LAW_PRESSURE, StudyResult

#: colour of each case: schuss and the traverse angles
COLORS = {"schuss": "k", 45.0: "tab:blue", 90.0: "tab:orange", 135.0: "tab:red"}


def _ax(ax):
    if ax is None:
        import matplotlib.pyplot as plt

        ax = plt.gca()
    return ax


def case_label(case) -> str:
    return "schuss" if case == "schuss" else f"β = {case:g}°"


def loaded_edge_y(eq) -> np.ndarray:
    """y [m] of the loaded edge along x: -w when the ski is edged with φ(0) >= 0, else +w."""
    phi0 = float(np.interp(0.0, eq.x, eq.phi))
    return (-1.0 if phi0 >= 0 else 1.0) * eq.half_width


# ------------------------------------------------------------------------------ panels
def plot_planform(ski, ax=None):
    """Top view of ``ski``: the running surface between ±half width [mm] along x [m]."""
    ax = _ax(ax)
    w = ski.half_width * 1e3
    ax.fill_between(ski.x, -w, w, color="0.85")
    ax.plot(ski.x, w, "k", ski.x, -w, "k")
    ax.set(ylabel="y [mm]")
    return ax


def plot_side_view(ski, ax=None):
    """Side view of ``ski``: camber and (when known) the top surface [mm] along x [m]."""
    ax = _ax(ax)
    ax.plot(ski.x, ski.camber * 1e3, "k", label="camber c")
    if ski.thickness is not None:
        ax.plot(ski.x, (ski.camber + ski.thickness) * 1e3, "0.5", label="top surface c + d")
    ax.set(xlabel="x [m] (0 = binding mounting point)", ylabel="z [mm]")
    ax.legend(fontsize=8)
    return ax


def plot_stiffness(ski, ax=None):
    """EI and GJ [N m²] of ``ski`` along x [m]."""
    ax = _ax(ax)
    ax.plot(ski.x, ski.EI, "k", label=f"EI (max {ski.EI.max():.0f}, mean {ski.mean_EI:.0f} N m²)")
    ax.plot(ski.x, ski.GJ, "k--", label=f"GJ (max {ski.GJ.max():.0f} N m²)")
    top = max(ski.EI.max(), ski.GJ.max())
    ax.set(xlabel="x [m]", ylabel="stiffness [N m²]", ylim=(0, 1.4 * top))  # room for the legend
    ax.legend(fontsize=8, loc="upper right")
    return ax


def plot_contact(turn, ax=None, *, label: str = "", color: str = "tab:blue", edged: bool = True):
    """The planform of one equilibrium with its contact area filled, the loaded edge
    drawn thick where it touches the snow (``edged``), and A_c/A written inside."""
    ax = _ax(ax)
    e = turn.equilibrium
    w = e.half_width * 1e3
    ax.fill_between(e.x, -w, w, color="0.93", lw=0)
    ax.plot(e.x, w, "k", e.x, -w, "k", lw=0.8)
    ax.fill_between(
        e.x,
        e.contact_lo * 1e3,
        e.contact_hi * 1e3,
        where=e.contact_hi > e.contact_lo,
        color=color,
        alpha=0.85,
        lw=0,
        label="contact",
    )
    if edged:
        ye = loaded_edge_y(e) * 1e3
        ax.plot(
            e.x,
            np.where(e.edge_contact, ye, np.nan),
            color="k",
            lw=3.0,
            solid_capstyle="butt",
            label="loaded edge in contact",
        )
    ax.axvline(0.0, color="0.5", lw=0.5, ls=":")
    # on the unloaded half when edged, so that the label never hides the contact
    box = None if edged else {"facecolor": "white", "edgecolor": "none", "alpha": 0.8, "pad": 1.5}
    ax.text(
        0.5,
        0.66 if edged else 0.5,
        f"{label}   A_c/A = {100 * e.contact_ratio:.1f} %",
        transform=ax.transAxes,
        ha="center",
        va="center",
        fontsize=9,
        bbox=box,
    )
    ax.set(ylim=(-1.15 * w.max(), 1.15 * w.max()), ylabel="y [mm]")
    return ax


def plot_edge(cases, value, ax=None, *, ylabel: str, labels=None, thick_in_contact: bool = True):
    """An edge quantity ``value(eq)`` along x for (case, turn) pairs, one colour per case,
    drawn thick where the loaded edge touches the snow (``thick_in_contact``)."""
    ax = _ax(ax)
    for c, t in cases:
        e = t.equilibrium
        y = value(e)
        lab = case_label(c) if labels is None else labels(c, t)
        if thick_in_contact:
            ax.plot(e.x, y, color=COLORS[c], lw=0.8)
            ax.plot(e.x, np.where(e.edge_contact, y, np.nan), color=COLORS[c], lw=2.5, label=lab)
        else:
            ax.plot(e.x, y, color=COLORS[c], label=lab)
    ax.set(xlabel="x [m]", ylabel=ylabel)
    ax.legend(fontsize=7)
    return ax


def plot_pressure_map(eq, ax=None, *, levels, loaded_half: bool = False, yield_pressure: float | None = None):
    """Filled pressure contours [kPa] on the running surface (x [m], y [mm]); with
    ``yield_pressure`` [Pa] the region above it is hatched and outlined in red."""
    ax = _ax(ax)
    n = eq.y.shape[1] // 2 + 1 if loaded_half else eq.y.shape[1]
    X = np.broadcast_to(eq.x[:, None], eq.y.shape)[:, :n]
    Y, P = eq.y[:, :n] * 1e3, eq.pressure[:, :n] / 1e3
    ax.contourf(X, Y, P, levels=levels, cmap="viridis", extend="max")
    if yield_pressure is not None and eq.yield_exceeded:
        ax.contourf(X, Y, P, levels=[yield_pressure / 1e3, np.inf], colors="none", hatches=["////"])
        ax.contour(X, Y, P, levels=[yield_pressure / 1e3], colors="red", linewidths=1.0)
    ax.plot(eq.x, -eq.half_width * 1e3, "k")
    if not loaded_half:
        ax.plot(eq.x, eq.half_width * 1e3, "k")
    ax.set(ylabel="y [mm]")
    return ax


def plot_contact_width(named_turns, ax=None):
    """Contact width [mm] across the ski along x [m] for (name, turn, colour) triples."""
    ax = _ax(ax)
    for name, t, color in named_turns:
        e = t.equilibrium
        ax.plot(e.x, (e.contact_hi - e.contact_lo) * 1e3, color=color, label=name)
    ax.set(xlabel="x [m]", ylabel="contact width [mm]")
    ax.legend(fontsize=7)
    return ax


# ----------------------------------------------------------------------------- figures
def _grid(study, nrows, title, *, h=3.0, w=5.2, sharex=True, ncols=None):
    ncols = len(study.skis) if ncols is None else ncols
    fig = Figure(figsize=(w * ncols, h * nrows), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False, sharex=sharex)
    fig.suptitle(title)
    return fig, axes


def fig06_geometry(study: StudyResult) -> Figure:
    fig, ax = _grid(study, 2, "Fig. 6: top view (half widths) and side view (camber, thickness)")
    for j, (k, s) in enumerate(study.skis.items()):
        plot_planform(s, ax[0, j]).set_title(f"ski {k}: R = {s.sidecut_radius:.1f} m")
        plot_side_view(s, ax[1, j])
    return fig


def fig07_stiffness(study: StudyResult) -> Figure:
    fig, ax = _grid(study, 1, "Fig. 7: flexural stiffness EI and torsional stiffness GJ")
    for j, (k, s) in enumerate(study.skis.items()):
        plot_stiffness(s, ax[0, j]).set_title(f"ski {k}")
    return fig


#: Fig. 8 draws the widths (y) at this multiple of the length scale (x)
FIG8_WIDTH_SCALE = 3.0


def fig08_contact(study: StudyResult) -> Figure:
    """One thin panel per case (rows) and ski (columns), widths at FIG8_WIDTH_SCALE x the lengths."""
    rows = [("schuss", None)] + [(b, v) for v in SPEEDS for b in TRAVERSES]
    fig, ax = _grid(
        study,
        len(rows),
        "Fig. 8: contact area (filled) on the running surface; thick "
        f"black: the loaded edge in contact; widths drawn {FIG8_WIDTH_SCALE:g}× the lengths",
        h=1.15,
        w=5.6,
    )
    for j, k in enumerate(study.skis):
        for i, (c, v) in enumerate(rows):
            t = study.schuss[k] if c == "schuss" else study.turns.get((k, v, c))
            a = ax[i, j]
            if t is None:
                a.text(
                    0.5,
                    0.5,
                    f"{v:g} m/s, {case_label(c)}: no carved turn",
                    ha="center",
                    transform=a.transAxes,
                )
                continue
            name = f"ski {k}, schuss" if c == "schuss" else f"ski {k}, {v:g} m/s, {case_label(c)}"
            plot_contact(t, a, label=name, color="0.45" if c == "schuss" else COLORS[c], edged=c != "schuss")
            a.set_aspect(FIG8_WIDTH_SCALE * 1e-3, adjustable="box")  # y [mm] against x [m]
        ax[-1, j].set_xlabel("x [m] (tail < 0 < tip)")
    return fig


def _edge_figure(study, title, ylabel, value, **kw):
    fig, ax = _grid(study, len(SPEEDS), title)
    for i, v in enumerate(SPEEDS):
        for j, k in enumerate(study.skis):
            plot_edge(study.cases(k, v), value, ax[i, j], ylabel=ylabel, **kw)
            ax[i, j].set_title(f"ski {k}, {v:g} m/s")
    return fig, ax


def fig09_edge_projection(study: StudyResult) -> Figure:
    fig, _ = _edge_figure(
        study,
        "Fig. 9: loaded edge projected onto the snow surface (thick: in contact)",
        "Y − Y(0) [mm]",
        lambda e: (e.edge_Y - np.interp(0.0, e.x, e.edge_Y)) * 1e3,
        labels=lambda c, t: case_label(c) + (f", r = {t.radius:.1f} m" if t.radius else ""),
    )
    return fig


def fig10_edge_penetration(study: StudyResult) -> Figure:
    fig, ax = _edge_figure(
        study,
        "Fig. 10: penetration of the loaded edge (thick: in contact)",
        "edge penetration [mm]",
        lambda e: e.edge_penetration_x * 1e3,
    )
    for a in ax.flat:  # the contact, not the tip and tail rising out of the snow
        a.axhline(0, color="0.6", lw=0.5)
        top = max(np.nanmax(line.get_ydata()) for line in a.get_lines())
        a.set_ylim(-0.5 * top, 1.1 * top)
    return fig


def fig11_pressure_schuss(study: StudyResult) -> Figure:
    fig, ax = _grid(study, 1, "Fig. 11: pressure in schuss [kPa]", h=3.2)
    for j, (k, t) in enumerate(study.schuss.items()):
        e = t.equilibrium
        levels = np.linspace(0, e.max_pressure / 1e3, 13)
        plot_pressure_map(e, ax[0, j], levels=levels)
        ax[0, j].set(title=f"ski {k}: max {e.max_pressure / 1e3:.0f} kPa", xlabel="x [m]")
        fig.colorbar(ScalarMappable(Normalize(0, levels[-1]), "viridis"), ax=ax[0, j], label="p [kPa]")
    return fig


def fig12_pressure_turns(study: StudyResult) -> Figure:
    v = SPEEDS[0]
    py = study.snow.yield_pressure
    pmax = max((t.max_pressure for (_, vv, _), t in study.turns.items() if vv == v), default=1.0) / 1e3
    levels = np.linspace(0, pmax, 15)
    note = "" if py is None else f"; hatched: above the yield pressure {py / 1e3:.0f} kPa"
    fig, ax = _grid(
        study,
        len(TRAVERSES),
        f"Fig. 12: pressure in carved turns at {v:g} m/s, loaded half [kPa]{note}",
        h=2.6,
    )
    for i, b in enumerate(TRAVERSES):
        for j, k in enumerate(study.skis):
            t = study.turns.get((k, v, b))
            if t is None:
                ax[i, j].set_axis_off()
                continue
            plot_pressure_map(t.equilibrium, ax[i, j], levels=levels, loaded_half=True, yield_pressure=py)
            ax[i, j].set_title(f"ski {k}, β = {b:g}°: max {t.max_pressure / 1e3:.0f} kPa")
    for a in ax[-1]:
        a.set_xlabel("x [m]")
    fig.colorbar(ScalarMappable(Normalize(0, pmax), "viridis"), ax=ax, label="p [kPa]")
    return fig


def fig13_edge_pressure(study: StudyResult) -> Figure:
    py = study.snow.yield_pressure
    title = "Fig. 13: pressure along the loaded edge"
    if py is not None:
        title += f" (dashed red: yield pressure {py / 1e3:.0f} kPa)"
    fig, ax = _edge_figure(
        study, title, "edge pressure [kPa]", lambda e: e.edge_pressure / 1e3, thick_in_contact=False
    )
    if py is not None:
        for a in ax.flat:
            a.axhline(py / 1e3, color="red", ls="--", lw=1.0)
    return fig


def fig14_yielding_law(study: StudyResult) -> Figure:
    """Linear against yielding snow at YIELD_CASE: edge pressure and contact width."""
    v, b = YIELD_CASE
    py = YIELD_LAW_PRESSURE
    fig, ax = _grid(
        study,
        2,
        f"Fig. 14 (beyond the paper): linear against yielding snow, "
        f"{v:g} m/s, β = {b:g}°, p_y = {py / 1e3:.0f} kPa",
    )
    for j, k in enumerate(study.skis):
        pairs = [
            (n, t, c)
            for n, t, c in (
                ("linear", study.turns.get((k, v, b)), "k"),
                ("yielding", study.yielding.get(k), "tab:red"),
            )
            if t is not None
        ]
        a = ax[0, j]
        for n, t, c in pairs:
            a.plot(
                t.equilibrium.x,
                t.equilibrium.edge_pressure / 1e3,
                color=c,
                label=f"{n}: r = {t.radius:.2f} m, A_c/A = {100 * t.contact_ratio:.1f} %",
            )
        a.axhline(py / 1e3, color="red", ls="--", lw=0.8)
        a.set(title=f"ski {k}", ylabel="edge pressure [kPa]")
        a.legend(fontsize=7)
        plot_contact_width(pairs, ax[1, j])
        if study.yielding.get(k) is None:
            a.text(0.5, 0.5, "yielding law: no carved turn", transform=a.transAxes, ha="center")
    return fig


#: the figures in the paper's order (Fig. 14 only with a yield pressure)
FIGURES = {
    "fig06_geometry": fig06_geometry,
    "fig07_stiffness": fig07_stiffness,
    "fig08_contact": fig08_contact,
    "fig09_edge_projection": fig09_edge_projection,
    "fig10_edge_penetration": fig10_edge_penetration,
    "fig11_pressure_schuss": fig11_pressure_schuss,
    "fig12_pressure_turns": fig12_pressure_turns,
    "fig13_edge_pressure": fig13_edge_pressure,
    "fig14_yielding_law": fig14_yielding_law,
}


def study_figures(study: StudyResult) -> dict[str, Figure]:
    """Figures 6–13 (and 14 when the study has the yielding-law turns), by file stem."""
    return {
        name: make(study) for name, make in FIGURES.items() if name != "fig14_yielding_law" or study.yielding
    }
