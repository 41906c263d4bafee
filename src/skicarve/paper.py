"""The paper's study of ski A and ski B (Section 3 of [1]_): computation, tables,
figures and an HTML report.  ``skicarve paper`` runs it.

Cases: skier 80 kg on a 20° slope; v = 9 and 10 m/s; traverse angles 45°, 90°,
135°, plus schuss (whose pressure does not depend on the speed).

References
----------
.. [1] P. Kaps, M. Mössner, W. Nachbauer, R. Stenberg, "Pressure distribution
   under a ski during carved turns", Science and Skiing II, 2001.
"""

from __future__ import annotations

import base64
import csv
import html
import io
import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._errors import NoCarvedTurnError
from .paper_skis import PAPER_K, choices_table
from .ski import Ski
from .snow import LinearSnow, SnowLaw, YieldingSnow
from .turn import carved_turn, schuss

logger = logging.getLogger(__name__)

MASS = 80.0  #: skier mass [kg]
SLOPE_DEG = 20.0  #: slope [deg]
SPEEDS = (9.0, 10.0)  #: [m/s]
TRAVERSES = (45.0, 90.0, 135.0)  #: [deg]
#: Yield pressure of the study's snow [Pa]: the paper classes its snow as soft, and
#: gives 40 kPa for the shear strength of soft snow (its discussion, citing [12]).
PAPER_YIELD_PRESSURE = 40e3
#: The case (v [m/s], β [deg]) and yield pressure [Pa] of Fig. 14, the yielding law
#: against the linear law. On the study's own 40 kPa the yielding law finds a
#: carved turn only at 9 m/s and 45°: in the other turns the equilibrium needs the
#: ski to sink more than 10 cm (MAX_PENETRATION), i.e. the snow cannot hold the
#: carve (the paper: "the ski would not carve purely"). 120 kPa is the "medium" preset.
YIELD_CASE = (9.0, 90.0)
YIELD_LAW_PRESSURE = 120e3

#: The paper's surviving results (MODEL.md §8): (description, value, unit).
TARGETS = {
    "schuss_contact": ("contact A_c/A in schuss", 0.63, "-"),
    "turn_contact": ("contact A_c/A in turns (mean)", 0.15, "-"),
    "pmax_9": ("max pressure at the end of the turn (135°), 9 m/s", 180.0, "kPa"),
    "pmax_10": ("max pressure at the end of the turn (135°), 10 m/s", 320.0, "kPa"),
    "r45_over_r135": ("r(45°) / r(135°) (mean)", 2.0, "-"),
}


@dataclass(eq=False)
class StudyResult:
    """All turns of the study. ``turns[(ski_label, v, β)]``, ``schuss[ski_label]``."""

    skis: dict
    snow: SnowLaw
    schuss: dict
    turns: dict
    compute_seconds: float
    failures: list = field(default_factory=list)
    text_report: str = ""
    #: turns on YieldingSnow at YIELD_CASE, ``yielding[ski_label]`` (None if it failed)
    yielding: dict = field(default_factory=dict)

    @property
    def all_converged(self) -> bool:
        return not self.failures and all(t.converged for t in self.turns.values()) and all(
            t.converged for t in self.schuss.values())

    def metrics(self) -> dict[str, float]:
        """The study's values of :data:`TARGETS`."""
        sc = np.mean([t.contact_ratio for t in self.schuss.values()])
        tc = np.mean([t.contact_ratio for t in self.turns.values()])
        out = {"schuss_contact": float(sc), "turn_contact": float(tc)}
        for v in SPEEDS:
            ps = [t.max_pressure / 1e3 for (s, vv, b), t in self.turns.items() if vv == v and b == 135.0]
            out[f"pmax_{v:g}"] = float(max(ps)) if ps else float("nan")
        ratios = []
        for s in self.skis:
            for v in SPEEDS:
                a, b = self.turns.get((s, v, 45.0)), self.turns.get((s, v, 135.0))
                if a and b and a.radius and b.radius:
                    ratios.append(a.radius / b.radius)
        out["r45_over_r135"] = float(np.mean(ratios)) if ratios else float("nan")
        return out


def compute_study(skis: dict[str, Ski], snow: SnowLaw, *,
                  progress: Callable[[str], None] | None = None) -> StudyResult:
    """Solve every case of the study (no files)."""
    t0 = time.perf_counter()
    sch, turns, failures = {}, {}, []
    for label, ski in skis.items():
        sch[label] = schuss(ski, snow, MASS, SLOPE_DEG)
        for v in SPEEDS:
            warm = None
            for b in TRAVERSES:
                try:
                    t = carved_turn(ski, snow, mass=MASS, speed=v, slope_deg=SLOPE_DEG,
                                    traverse_deg=b, warm_start=warm)
                except Exception as exc:  # NoCarvedTurnError: recorded, reported
                    failures.append(f"{label} {v:g} m/s {b:g}°: {exc}")
                    continue
                turns[(label, v, b)] = t
                warm = t.equilibrium
        if progress:
            progress(f"solved {label}: schuss and {len(SPEEDS) * len(TRAVERSES)} turns")
    yielding = {}
    py = snow.yield_pressure
    if py is not None and np.isfinite(py):
        ysnow = YieldingSnow(snow.k, YIELD_LAW_PRESSURE)
        v, b = YIELD_CASE
        for label, ski in skis.items():
            try:
                t = carved_turn(ski, ysnow, mass=MASS, speed=v, slope_deg=SLOPE_DEG, traverse_deg=b,
                                warm_start=turns[(label, v, b)].equilibrium
                                if (label, v, b) in turns else None)
                yielding[label] = t if t.converged else None
            except NoCarvedTurnError as exc:  # beyond the paper: reported in Tab. 5, no failure
                logger.warning("%s %g m/s %g° on yielding snow: %s", label, v, b, exc)
                yielding[label] = None
    return StudyResult(skis, snow, sch, turns, time.perf_counter() - t0, failures,
                       yielding=yielding)


# ----------------------------------------------------------------------------- tables
def _r(v, nd=2):
    return "" if v is None or (isinstance(v, float) and not np.isfinite(v)) else f"{v:.{nd}f}"


def tables(study: StudyResult) -> dict[str, tuple[list[str], list[list[str]]]]:
    """Tab. 1–4 and the targets table as (header, rows) of strings."""
    out = {}
    keys = list(study.skis)
    props = [("projected length l [m]", "length_m", 3), ("contact length L [m]", "contact_length_m", 3),
             ("shovel width S [mm]", "shovel_width_m", 1), ("waist width W [mm]", "waist_width_m", 1),
             ("tail width T [mm]", "tail_width_m", 1), ("side cut D [mm]", "side_cut_m", 2),
             ("ski radius R = L²/8D [m]", "sidecut_radius_m", 2),
             ("exact 3-point radius [m]", "sidecut_radius_exact_m", 2),
             ("mass of one ski [kg]", "mass_kg", 2), ("EI max [N m²]", "EI_max_Nm2", 0),
             ("EI mean [N m²]", "EI_mean_Nm2", 0)]
    rows = []
    for name, key, nd in props:
        vals = []
        for k in keys:
            v = study.skis[k].summary()[key]
            vals.append(f"{v * 1e3:.{nd}f}" if "[mm]" in name else f"{v:.{nd}f}")
        rows.append([name, *vals])
    out["tab1_ski_properties"] = (["property", *keys], rows)
    hdr = ["ski", "v [m/s]", "β [deg]", "L [N]", "Fz = T [N]", "Mx [N m]", "r [m]", "φ [deg]"]
    rows = []
    for (s, v, b), t in study.turns.items():
        rows.append([s, f"{v:g}", f"{b:g}", _r(t.lateral_force, 0), _r(t.total_force, 0),
                     _r(t.edging_moment, 1), _r(t.radius), _r(t.edging_angle_deg, 1)])
    out["tab2_turns"] = (hdr, rows)
    hdr = ["ski", "v [m/s]", "β [deg]", "r_seq [m]", "r_hard [m]", "r_soft [m]", "r [m]"]
    rows = [[s, f"{v:g}", f"{b:g}", _r(t.r_seq), _r(t.r_hard), _r(t.r_soft), _r(t.radius)]
            for (s, v, b), t in study.turns.items()]
    out["tab3_radii"] = (hdr, rows)
    hdr = ["ski", "v [m/s]", "schuss", *[f"β = {b:g}°" for b in TRAVERSES]]
    rows = []
    for s in keys:
        for v in SPEEDS:
            rows.append([s, f"{v:g}", _r(study.schuss[s].contact_ratio, 3),
                         *[_r(study.turns[(s, v, b)].contact_ratio, 3) if (s, v, b) in study.turns
                           else "" for b in TRAVERSES]])
    out["tab4_contact"] = (hdr, rows)
    if study.snow.yield_pressure is not None:
        hdr = ["ski", "v [m/s]", "β [deg]", "max p [kPa]", "p_y [kPa]", "max p / p_y",
               "yielded area [cm²]", "verdict"]
        rows = []
        cases = [(s, None, None, study.schuss[s]) for s in keys]
        cases += [(s, v, b, t) for (s, v, b), t in study.turns.items()]
        for s, v, b, t in cases:
            e = t.equilibrium
            rows.append([s, "schuss" if v is None else f"{v:g}", "" if b is None else f"{b:g}",
                         _r(e.elastic_max_pressure / 1e3, 0), _r(e.yield_pressure / 1e3, 0),
                         _r(e.yield_margin, 2), _r(e.yield_area * 1e4, 1), e.verdict()])
        for s, t in study.yielding.items():
            v, b = YIELD_CASE
            if t is None:
                rows.append([s, f"{v:g}", f"{b:g}", "", "", "", "", "yielding law: no carved turn"])
                continue
            e = t.equilibrium
            rows.append([s, f"{v:g}", f"{b:g}", _r(e.max_pressure / 1e3, 0), _r(e.yield_pressure / 1e3, 0),
                         _r(e.yield_margin, 2), _r(e.yield_area * 1e4, 1),
                         f"yielding law: r = {_r(t.radius)} m, contact {100 * e.contact_ratio:.0f} %"])
        out["tab5_yield"] = (hdr, rows)
    m = study.metrics()
    rows = []
    for key, (desc, v, unit) in TARGETS.items():
        ours = m[key]
        rows.append([desc, f"{v:g}", f"{ours:.3g}", f"{ours - v:+.3g}", f"{100 * (ours - v) / v:+.0f} %",
                     unit])
    out["targets"] = (["surviving figure", "paper", "skicarve", "difference", "relative", "unit"], rows)
    return out


def _markdown(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def _text(header, rows):
    cols = [header, *rows]
    widths = [max(len(r[i]) for r in cols) for i in range(len(header))]
    fmt = lambda r: "  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True))  # noqa: E731
    return "\n".join([fmt(header), "  ".join("-" * w for w in widths), *map(fmt, rows)])


TABLE_TITLES = {
    "tab1_ski_properties": "Tab. 1: properties of the skis (reconstructions)",
    "tab2_turns": "Tab. 2: turns, lateral force, loading, radius and edging angle",
    "tab3_radii": "Tab. 3: turn radii of Howe (r_hard, r_soft), the skiing equation (r_seq) "
                  "and the model (r)",
    "tab4_contact": "Tab. 4: ratio of contact area A_c to running-surface area A",
    "targets": "The paper's surviving figures beside ours",
    "tab5_yield": "Tab. 5 (beyond the paper): does the snow hold? Elastic pressure against the "
                  "yield pressure",
}

# ---------------------------------------------------------------------------- figures
def _fig_grid(plt, study, nrows, title, sharex=True, h=3.0):
    ncols = len(study.skis)
    fig, axes = plt.subplots(nrows, ncols, figsize=(5.2 * ncols, h * nrows), squeeze=False,
                             sharex=sharex, constrained_layout=True)
    fig.suptitle(title)
    return fig, axes


def figures(study: StudyResult) -> dict[str, object]:
    """Figures 6–13 as matplotlib figures (rows: 9 and 10 m/s; columns: skis)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figs = {}
    keys = list(study.skis)
    py = study.snow.yield_pressure
    colors = {"schuss": "k", 45.0: "tab:blue", 90.0: "tab:orange", 135.0: "tab:red"}
    # Fig 6: top and side view
    fig, ax = _fig_grid(plt, study, 2, "Fig. 6: top view (half widths) and side view (camber, thickness)")
    for j, k in enumerate(keys):
        s = study.skis[k]
        ax[0, j].fill_between(s.x, -s.half_width * 1e3, s.half_width * 1e3, color="0.85")
        ax[0, j].plot(s.x, s.half_width * 1e3, "k", s.x, -s.half_width * 1e3, "k")
        ax[0, j].set(title=f"ski {k}: R = {s.sidecut_radius:.1f} m", ylabel="y [mm]")
        ax[1, j].plot(s.x, s.camber * 1e3, "k", label="camber c")
        if s.thickness is not None:
            ax[1, j].plot(s.x, (s.camber + s.thickness) * 1e3, "0.5", label="top surface c + d")
        ax[1, j].set(xlabel="x [m] (0 = binding mounting point)", ylabel="z [mm]")
        ax[1, j].legend(fontsize=8)
    figs["fig06_geometry"] = fig
    # Fig 7: EI and GJ
    fig, ax = _fig_grid(plt, study, 1, "Fig. 7: flexural stiffness EI and torsional stiffness GJ")
    for j, k in enumerate(keys):
        s = study.skis[k]
        ax[0, j].plot(s.x, s.EI, "k", label=f"EI (max {s.EI.max():.0f}, mean {s.mean_EI:.0f} N m²)")
        ax[0, j].plot(s.x, s.GJ, "k--", label="GJ = 1.2 EI")
        ax[0, j].set(title=f"ski {k}", xlabel="x [m]", ylabel="stiffness [N m²]")
        ax[0, j].legend(fontsize=8)
    figs["fig07_stiffness"] = fig

    def cases(k, v):
        yield "schuss", study.schuss[k]
        for b in TRAVERSES:
            if (k, v, b) in study.turns:
                yield b, study.turns[(k, v, b)]

    def lab(c):
        return "schuss" if c == "schuss" else f"β = {c:g}°"

    # Fig 8: contact area on the outline
    fig, ax = _fig_grid(plt, study, len(SPEEDS), "Fig. 8: contact area on the ski outline", h=3.4)
    for i, v in enumerate(SPEEDS):
        for j, k in enumerate(keys):
            a = ax[i, j]
            cs = list(cases(k, v))
            for n, (c, t) in enumerate(cs):
                e = t.equilibrium
                off = -n * 0.13
                a.plot(e.x, off + e.half_width, "k", lw=1.2)
                a.plot(e.x, off - e.half_width, "k", lw=1.2)
                a.fill_between(e.x, off + e.contact_lo, off + e.contact_hi,
                               where=e.contact_hi > e.contact_lo, color=colors[c], alpha=0.7)
                a.text(e.x[0], off + 0.06, f"{lab(c)}: {100 * t.contact_ratio:.0f} %", fontsize=7)
            a.set(title=f"ski {k}, {v:g} m/s", xlabel="x [m]", yticks=[])
    figs["fig08_contact"] = fig
    def edge_figure(title, ylabel, value, label, thick_in_contact=True, zero_line=False):
        """One panel per speed and ski: an edge quantity along x for every case, drawn
        thick where the loaded edge touches the snow."""
        fig, ax = _fig_grid(plt, study, len(SPEEDS), title)
        for i, v in enumerate(SPEEDS):
            for j, k in enumerate(keys):
                a = ax[i, j]
                for c, t in cases(k, v):
                    e = t.equilibrium
                    y = value(e)
                    if thick_in_contact:
                        a.plot(e.x, y, color=colors[c], lw=0.8)
                        a.plot(e.x, np.where(e.edge_contact, y, np.nan), color=colors[c], lw=2.5,
                               label=label(c, t))
                    else:
                        a.plot(e.x, y, color=colors[c], label=label(c, t))
                if zero_line:
                    a.axhline(0, color="0.6", lw=0.5)
                a.set(title=f"ski {k}, {v:g} m/s", xlabel="x [m]", ylabel=ylabel)
                a.legend(fontsize=7)
        return fig

    figs["fig09_edge_projection"] = edge_figure(
        "Fig. 9: loaded edge projected onto the snow surface", "Y − Y(0) [mm]",
        lambda e: (e.edge_Y - np.interp(0.0, e.x, e.edge_Y)) * 1e3,
        lambda c, t: lab(c) + (f", r = {t.radius:.1f} m" if t.radius else ""))
    figs["fig10_edge_penetration"] = edge_figure(
        "Fig. 10: penetration of the loaded edge (thick: contact)", "edge penetration [mm]",
        lambda e: e.edge_penetration_x * 1e3, lambda c, t: lab(c), zero_line=True)
    # Fig 11: pressure contours in schuss
    pmax_all = max(t.max_pressure for t in [*study.schuss.values(), *study.turns.values()]) / 1e3
    fig, ax = _fig_grid(plt, study, 1, "Fig. 11: pressure in schuss (contours in kPa)", h=3.2)
    for j, k in enumerate(keys):
        e = study.schuss[k].equilibrium
        X = np.broadcast_to(e.x[:, None], e.y.shape)
        cf = ax[0, j].contourf(X, e.y * 1e3, e.pressure / 1e3, levels=12, cmap="viridis")
        ax[0, j].plot(e.x, e.half_width * 1e3, "k", e.x, -e.half_width * 1e3, "k")
        ax[0, j].set(title=f"ski {k}: max {e.max_pressure / 1e3:.0f} kPa", xlabel="x [m]",
                     ylabel="y [mm]")
        fig.colorbar(cf, ax=ax[0, j], label="p [kPa]")
    figs["fig11_pressure_schuss"] = fig
    # Fig 12: pressure contours in turns at 9 m/s (rows: β)
    v = SPEEDS[0]
    ncols = len(keys)
    fig, ax = plt.subplots(len(TRAVERSES), ncols, figsize=(5.2 * ncols, 2.6 * len(TRAVERSES)),
                           squeeze=False, sharex=True, constrained_layout=True)
    fig.suptitle(f"Fig. 12: pressure in carved turns at {v:g} m/s, loaded half (kPa)")
    levels = np.linspace(0, pmax_all, 15)
    for i, b in enumerate(TRAVERSES):
        for j, k in enumerate(keys):
            a = ax[i, j]
            t = study.turns.get((k, v, b))
            if t is None:
                a.set_axis_off()
                continue
            e = t.equilibrium
            half = e.y.shape[1] // 2 + 1
            X = np.broadcast_to(e.x[:, None], e.y.shape)[:, :half]
            cf = a.contourf(X, e.y[:, :half] * 1e3, e.pressure[:, :half] / 1e3, levels=levels,
                            cmap="viridis", extend="max")
            if py is not None and e.yield_exceeded:
                a.contourf(X, e.y[:, :half] * 1e3, e.pressure[:, :half] / 1e3,
                           levels=[py / 1e3, np.inf], colors="none", hatches=["////"])
                a.contour(X, e.y[:, :half] * 1e3, e.pressure[:, :half] / 1e3, levels=[py / 1e3],
                          colors="red", linewidths=1.0)
            a.plot(e.x, -e.half_width * 1e3, "k")
            a.set(title=f"ski {k}, β = {b:g}°: max {t.max_pressure / 1e3:.0f} kPa", ylabel="y [mm]")
            if i == len(TRAVERSES) - 1:
                a.set_xlabel("x [m]")
    fig.colorbar(cf, ax=ax, label="p [kPa]")
    figs["fig12_pressure_turns"] = fig
    fig = edge_figure(
        "Fig. 13: pressure along the loaded edge" + ("" if py is None else
                                                      f" (red: yield pressure {py / 1e3:.0f} kPa)"),
        "edge pressure [kPa]", lambda e: e.edge_pressure / 1e3, lambda c, t: lab(c),
        thick_in_contact=False)
    if py is not None:
        for a in fig.axes:
            if a.get_label() != "<colorbar>":
                a.axhline(py / 1e3, color="red", ls="--", lw=1.0)
    figs["fig13_edge_pressure"] = fig
    if study.yielding:
        figs["fig14_yielding_law"] = _yielding_figure(plt, study, keys)
    return figs


def _yielding_figure(plt, study, keys):
    """Linear against yielding snow at YIELD_CASE: edge pressure and contact width."""
    v, b = YIELD_CASE
    py = YIELD_LAW_PRESSURE
    fig, ax = _fig_grid(plt, study, 2, f"Fig. 14 (beyond the paper): linear against yielding snow, "
                                       f"{v:g} m/s, β = {b:g}°, p_y = {py / 1e3:.0f} kPa")
    for j, k in enumerate(keys):
        lin = study.turns.get((k, v, b))
        yl = study.yielding.get(k)
        for t, name, style in ((lin, "linear", "k"), (yl, "yielding", "tab:red")):
            if t is None:
                continue
            e = t.equilibrium
            lab = f"{name}: r = {t.radius:.1f} m, contact {100 * e.contact_ratio:.0f} %"
            ax[0, j].plot(e.x, e.edge_pressure / 1e3, color=style, label=lab)
            ax[1, j].plot(e.x, (e.contact_hi - e.contact_lo) * 1e3, color=style, label=name)
        ax[0, j].axhline(py / 1e3, color="red", ls="--", lw=0.8)
        ax[0, j].set(title=f"ski {k}", ylabel="edge pressure [kPa]")
        ax[1, j].set(xlabel="x [m]", ylabel="contact width [mm]")
        ax[0, j].legend(fontsize=7)
        ax[1, j].legend(fontsize=7)
        if yl is None:
            ax[0, j].text(0.5, 0.5, "yielding law: no carved turn", transform=ax[0, j].transAxes,
                          ha="center")
    return fig


FIGURE_NOTES = {
    "fig06_geometry": "Planform and side view of the reconstructed skis.",
    "fig07_stiffness": "EI profiles: the stiff binding-plate region and the softer ends (A softer).",
    "fig08_contact": "Contact area: about two thirds of the base in schuss, a narrow strip along the "
                     "loaded edge in turns, smaller and longer with more edging.",
    "fig09_edge_projection": "The loaded edge seen on the snow; thick where it touches. Its "
                             "least-squares circle is the turn radius.",
    "fig10_edge_penetration": "Penetration of the loaded edge: deepest under the boot.",
    "fig11_pressure_schuss": "Pressure in schuss, largest below the boot.",
    "fig12_pressure_turns": "Pressure in turns concentrates along the edge as edging grows.",
    "fig13_edge_pressure": "Edge pressure: peaks at the boot, rising through the turn and with speed. "
                           "The dashed line is the yield pressure of soft snow: above it the snow "
                           "shears off and the ski skids, as the paper concludes.",
    "fig14_yielding_law": "Beyond the paper: with elastic-perfectly plastic snow the pressure is "
                          "capped at p_y, so the load spreads along the edge and across the base: "
                          "the contact grows, and the turn radius changes.",
}


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


def run_study(skis: Sequence[Ski] | dict, out: Path | str | None = "skicarve-paper", *,
              k: float | None = None, yield_pressure: float | None = PAPER_YIELD_PRESSURE,
              progress: Callable[[str], None] | None = None,
              make_figures: bool = True) -> StudyResult:
    """Run the whole study; write tables (CSV, Markdown), figures (PNG) and report.html.

    ``k`` [N/m³] defaults to the calibrated PAPER_K, ``yield_pressure`` [Pa] to the
    paper's soft snow (40 kPa); None skips the yield check and Fig. 14.
    """
    if not isinstance(skis, dict):
        labels = []
        for s in skis:
            lab = s.name.split(" ")[1] if s.name.startswith("ski ") else s.name
            labels.append(lab)
        skis = dict(zip(labels, skis, strict=True))
    snow = LinearSnow(PAPER_K if k is None else k, yield_pressure)
    study = compute_study(skis, snow, progress=progress)
    tabs = tables(study)
    py_txt = "" if yield_pressure is None else f", p_y = {yield_pressure / 1e3:.0f} kPa"
    text = [f"skicarve paper: {', '.join(skis)} on k = {snow.k:.3g} N/m³{py_txt} "
            f"(compute {study.compute_seconds:.2f} s)"]
    for name, (hdr, rows) in tabs.items():
        text += ["", TABLE_TITLES[name], _text(hdr, rows)]
    if study.failures:
        text += ["", "cases without a carved turn:", *study.failures]
    study.text_report = "\n".join(text)
    if out is None:
        return study
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for name, (hdr, rows) in tabs.items():
        with (out / f"{name}.csv").open("w", newline="", encoding="utf-8") as fh:
            csv.writer(fh).writerows([hdr, *rows])
        (out / f"{name}.md").write_text(f"**{TABLE_TITLES[name]}**\n\n{_markdown(hdr, rows)}\n",
                                        encoding="utf-8")
    images = {}
    if make_figures:
        import matplotlib.pyplot as plt

        for name, fig in figures(study).items():
            data = _png(fig)
            (out / f"{name}.png").write_bytes(data)
            images[name] = data
            plt.close(fig)
            if progress:
                progress(f"figure {name}.png")
    _write_report(out / "report.html", study, tabs, images)
    return study


def _html_table(hdr, rows):
    h = "".join(f"<th>{html.escape(c)}</th>" for c in hdr)
    b = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><thead><tr>{h}</tr></thead><tbody>{b}</tbody></table>"


def _write_report(path: Path, study, tabs, images):
    parts = ["<!doctype html><html><head><meta charset='utf-8'><title>skicarve: paper study</title>",
             "<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto;}"
             "table{border-collapse:collapse;margin:0.5em 0 1.5em}td,th{border:1px solid #bbb;"
             "padding:2px 8px;text-align:right}img{max-width:100%}</style></head><body>",
             "<h1>Pressure distribution under a ski during carved turns: the study of ski A and B</h1>",
             f"<p>Reproduction of Kaps, Mössner, Nachbauer &amp; Stenberg (2001) by skicarve. Skier "
             f"{MASS:g} kg, slope {SLOPE_DEG:g}°, k = {study.snow.k:.3g} N/m³. The paper's tables and "
             "ski profiles are lost; the skis are reconstructions (see the last section), so "
             "compare the trends and the surviving figures, not every digit.</p>"]
    notes = {
        "targets": "Each surviving number of the paper beside ours. The reconstruction is calibrated "
                   "on k, camber and the plate length; the remaining gaps are listed honestly.",
        "tab1_ski_properties": "Reconstructed geometry, mass and stiffness.",
        "tab2_turns": "Loads and results of the equilibrium carved turns.",
        "tab3_radii": "The model's radius is below the skiing equation's, as in the paper.",
        "tab4_contact": "Contact shrinks as the edging grows along the turn.",
    }
    notes["tab5_yield"] = ("Beyond the paper: the elastic pressure against the yield pressure of "
                           "the snow, and the same end-of-turn case on yielding snow.")
    for name in ("targets", "tab1_ski_properties", "tab2_turns", "tab3_radii", "tab4_contact",
                 "tab5_yield"):
        if name not in tabs:
            continue
        hdr, rows = tabs[name]
        parts += [f"<h2>{html.escape(TABLE_TITLES[name])}</h2><p>{html.escape(notes[name])}</p>",
                  _html_table(hdr, rows)]
    for name, data in images.items():
        b64 = base64.b64encode(data).decode()
        parts += [f"<h2>{name}</h2><p>{html.escape(FIGURE_NOTES.get(name, ''))}</p>",
                  f"<img alt='{name}' src='data:image/png;base64,{b64}'>"]
    parts += ["<h2>Reconstruction choices</h2><p>Everything not surviving from the paper, with "
              "the reason for each value (skicarve/paper_skis.py).</p>",
              _html_table(["ski", "parameter", "value", "reason"], [list(r) for r in choices_table()])]
    if study.failures:
        parts += ["<h2>Cases without a carved turn</h2><ul>"
                  + "".join(f"<li>{html.escape(f)}</li>" for f in study.failures) + "</ul>"]
    parts.append("</body></html>")
    path.write_text("\n".join(parts), encoding="utf-8")
