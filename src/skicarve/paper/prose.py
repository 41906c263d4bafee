"""The words of the paper study's report: the headline numbers (:func:`headline`), the
summary written from them, the captions of the figures and the notes under the tables.

Every number in them is taken from the computed study; none is typed into the text.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from .study import (
    MASS,
    PAPER_YIELD_PRESSURE,
    SLOPE_DEG,
    SPEEDS,
    TARGETS,
    TRAVERSES,
    YIELD_CASE,
    YIELD_LAW_PRESSURE,
    StudyResult,
)


def _and(items: Sequence[str]) -> str:
    items = list(items)
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def _skis(study: StudyResult) -> str:
    labels = list(study.skis)
    return ("ski " if len(labels) == 1 else "skis ") + _and(labels)


def sci(v: float, sig: int = 3) -> str:
    """``v`` in scientific notation without padding: 1.2e7, 3.5e-4."""
    m, e = f"{v:.{sig - 1}e}".split("e")
    m = m.rstrip("0").rstrip(".")
    return f"{m}e{int(e)}"


def headline(study: StudyResult) -> dict:
    """The numbers the summary states, from the study (contact in %, pressure in kPa)."""
    m = study.metrics()
    turns = list(study.turns.values())
    h = {
        "n_equilibria": len(study.schuss) + len(turns) + len(study.failures),
        "n_converged": sum(t.converged for t in [*study.schuss.values(), *turns]),
        "schuss_contact": 100 * m["schuss_contact"],
        "turn_contact": 100 * m["turn_contact"],
        "turn_contact_min": 100 * min((t.contact_ratio for t in turns), default=np.nan),
        "turn_contact_max": 100 * max((t.contact_ratio for t in turns), default=np.nan),
        "r_ratio": m["r45_over_r135"],
    }
    for v in SPEEDS:
        h[f"pmax_{v:g}"] = m[f"pmax_{v:g}"]
        paper = TARGETS[f"pmax_{v:g}"][1]
        h[f"pmax_{v:g}_rel"] = 100 * (m[f"pmax_{v:g}"] - paper) / paper
    py = study.snow.yield_pressure
    if py is not None:
        margins = [t.equilibrium.elastic_max_pressure / py for t in turns]
        sch = [t.equilibrium.elastic_max_pressure / py for t in study.schuss.values()]
        h.update(
            yield_kPa=py / 1e3,
            snow_name="soft snow (the paper's value)" if py == PAPER_YIELD_PRESSURE else "the snow",
            n_turns=len(turns),
            n_failed=len(study.failures),
            n_exceed=sum(t.equilibrium.yield_exceeded for t in turns),
            margin_min=min(margins, default=np.nan),
            margin_max=max(margins, default=np.nan),
            schuss_share_min=100 * min(sch),
            schuss_share_max=100 * max(sch),
        )
    return h


def _verdict_sentence(h: dict) -> str:
    if "yield_kPa" not in h:
        return "The yield check was skipped, so this report gives no verdict on the snow."
    py = f"{h['yield_kPa']:.0f} kPa"
    n, ne = h["n_turns"], h["n_exceed"]
    schuss = (
        f"while schuss stays at {h['schuss_share_min']:.0f}–{h['schuss_share_max']:.0f} % of it"
        if h["schuss_share_max"] < 100
        else "and so does schuss"
    )
    failed = h.get("n_failed", 0)
    if failed:
        if n == 0:
            return f"The yield check has nothing to check: none of the {failed} turns is a carved turn."
        excess = f" (up to {h['margin_max']:.1f} times)" if ne else ""
        return (
            f"{failed} of the {n + failed} turns have no carved turn at all (listed below), so the "
            f"yield check covers only the other {n}: {ne} of them exceed the {py} yield pressure "
            f"of {h['snow_name']}{excess}."
        )
    if ne == n and n:
        return (
            f"The snow does not hold the carve: in all {n} turns the pressure exceeds the {py} "
            f"yield pressure of {h['snow_name']}, by {h['margin_min']:.1f}–{h['margin_max']:.1f} times, "
            f"{schuss}; this is the paper's conclusion that the ski would not carve purely."
        )
    if ne == 0:
        return f"The snow holds the carve: no turn exceeds the {py} yield pressure of {h['snow_name']}."
    return (
        f"The snow holds in {n - ne} of the {n} turns; in the other {ne} the pressure exceeds "
        f"the {py} yield pressure (up to {h['margin_max']:.1f} times)."
    )


def summary(study: StudyResult) -> str:
    """One paragraph: what was computed, the headline numbers against the paper, the verdict."""
    h = headline(study)
    paper = {k: v for k, (_, v, _) in TARGETS.items()}
    speeds = _and([f"{v:g}" for v in SPEEDS])
    betas = _and([f"{b:g}°" for b in TRAVERSES])
    p_rel = _and(
        [
            f"{h[f'pmax_{v:g}_rel']:+.0f} % at {v:g} m/s"
            if np.isfinite(h[f"pmax_{v:g}"])
            else f"none at {v:g} m/s"
            for v in SPEEDS
        ]
    )
    p_ours = _and(
        [
            f"{h[f'pmax_{v:g}']:.0f} kPa at {v:g} m/s"
            if np.isfinite(h[f"pmax_{v:g}"])
            else f"not computed at {v:g} m/s (no carved turn)"
            for v in SPEEDS
        ]
    )
    p_paper = _and([f"≈ {paper[f'pmax_{v:g}']:g} kPa" for v in SPEEDS])
    either = " of either ski" if len(study.skis) > 1 else ""
    return (
        f"skicarve solved the paper's study for {_skis(study)}: a skier of {MASS:g} kg "
        f"on a {SLOPE_DEG:g}° slope in schuss and in carved turns at {speeds} m/s and traverse "
        f"angles β = {betas}, {h['n_equilibria']} equilibria on linear snow of "
        f"k = {sci(study.snow.k)} N/m³, {h['n_converged']} of them converged. Against the paper's "
        f"surviving figures: the contact covers {h['schuss_contact']:.0f} % of the running surface "
        f"in schuss (paper ≈ {100 * paper['schuss_contact']:g} %) and {h['turn_contact']:.0f} % on "
        f"average in the turns ({h['turn_contact_min']:.0f}–{h['turn_contact_max']:.0f} %; paper "
        f"≈ {100 * paper['turn_contact']:g} %); the largest pressure{either} at the end of the turn "
        f"(β = 135°) is {p_ours}, against the paper's {p_paper} ({p_rel}); "
        + _ratio_clause(h, paper["r45_over_r135"])
        + ". "
        + _verdict_sentence(h)
    )


def _ratio_clause(h: dict, paper_ratio: float) -> str:
    """The radius-ratio clause; without a carved turn at both 45° and 135° there is no ratio."""
    if not np.isfinite(h["r_ratio"]):
        return (
            f"the ratio of the turn radii at β = 45° and 135° (paper ≈ {paper_ratio:g}) cannot "
            "be formed: no ski has a carved turn at both angles at the same speed"
        )
    return f"the turn radius at β = 45° is {h['r_ratio']:.2f} times that at 135° (paper ≈ {paper_ratio:g})"


def grows(study: StudyResult, value: Callable) -> bool:
    """True when ``value(turn)`` grows with β at each speed and with the speed at each β, for
    every ski (the trend the captions state)."""

    def increasing(keys):
        return bool(np.all(np.diff([value(study.turns[k]) for k in keys if k in study.turns]) > 0))

    return all(increasing([(s, v, b) for b in TRAVERSES]) for s in study.skis for v in SPEEDS) and all(
        increasing([(s, v, b) for v in SPEEDS]) for s in study.skis for b in TRAVERSES
    )


def _trend(study: StudyResult, value: Callable, words: str) -> str:
    return f", {words} as β and the speed grow" if grows(study, value) else ""


def _spread(study: StudyResult) -> str:
    """How the contact changes from the linear to the yielding law, per ski."""
    parts = []
    for k, yl in study.yielding.items():
        lin = study.turns.get((k, *YIELD_CASE))
        if yl is None or lin is None:
            parts.append(f"ski {k}: no carved turn on yielding snow")
            continue
        parts.append(
            f"ski {k}: contact {100 * lin.contact_ratio:.1f} % → {100 * yl.contact_ratio:.1f} %, "
            f"r {lin.radius:.2f} m → {yl.radius:.2f} m"
        )
    return "; ".join(parts)


def captions(study: StudyResult) -> dict[str, str]:
    """One sentence per figure: what to see in it (numbers from the study)."""
    h = headline(study)
    py = study.snow.yield_pressure
    v, b = YIELD_CASE
    return {
        "fig06_geometry": "The planform and side view of the reconstructed skis: the waist, the "
        "shovel and tail widths, and the camber the ski stands on.",
        "fig07_stiffness": "The stiff plateau under the binding plate and the softer ends, which set "
        "where the ski bends.",
        "fig08_contact": f"The contact covers {h['schuss_contact']:.0f} % of the base in schuss (tip, "
        f"centre and tail) and shrinks in the turns to a strip along the loaded edge "
        f"({h['turn_contact_min']:.0f}–{h['turn_contact_max']:.0f} %)"
        + _trend(study, lambda t: -t.contact_ratio, "narrower")
        + ".",
        "fig09_edge_projection": "The loaded edge as it lies on the snow, thick where it touches: its "
        "least-squares circle gives the turn radius r of the legend.",
        "fig10_edge_penetration": "How deep the loaded edge sinks into the snow: deepest under the boot"
        + _trend(study, lambda t: t.equilibrium.edge_penetration, "deeper")
        + ".",
        "fig11_pressure_schuss": "In schuss the pressure is spread over the whole width, largest below "
        "the boot.",
        "fig12_pressure_turns": "In the turns the pressure concentrates along the loaded edge"
        + (", higher as β grows" if grows(study, lambda t: t.max_pressure) else "")
        + ("" if py is None else f"; hatched is where it passes the {py / 1e3:.0f} kPa yield pressure")
        + ".",
        "fig13_edge_pressure": "The pressure along the loaded edge peaks under the boot"
        + _trend(study, lambda t: t.max_pressure, "higher")
        + f", up to {max(t.max_pressure for t in study.turns.values()) / 1e3:.0f} kPa"
        + ("" if py is None else f", against the dashed {py / 1e3:.0f} kPa at which the snow yields")
        + ".",
        "fig14_yielding_law": f"Beyond the paper, at {v:g} m/s and β = {b:g}°: with elastic-perfectly "
        f"plastic snow the pressure is capped at {YIELD_LAW_PRESSURE / 1e3:.0f} kPa "
        f"and the load spreads along the edge ({_spread(study)}).",
    }


#: a sentence under each table
TABLE_NOTES = {
    "targets": "Each surviving number of the paper beside ours. The reconstruction is calibrated on "
    "k, camber and the plate length; the remaining gaps are listed as they are.",
    "tab1_ski_properties": "Reconstructed geometry, mass and stiffness.",
    "tab2_turns": "Loads and results of the equilibrium carved turns.",
    "tab3_radii": "The model's radius r against Howe's formulas and the skiing equation.",
    "tab4_contact": "The contact area of each case, in % of the running surface.",
    "tab5_yield": "Beyond the paper: the elastic pressure against the yield pressure of the snow, "
    "and the turn of Fig. 14 on yielding snow, whose pressure is capped at p_y; r and A_c/A are "
    "the radius and contact of each case's equilibrium (a schuss has no radius).",
}


def _table_notes(study: StudyResult) -> dict[str, str]:
    below = sum(
        t.radius is not None and t.r_seq is not None and t.radius < t.r_seq for t in study.turns.values()
    )
    notes = dict(TABLE_NOTES)
    notes["tab3_radii"] += (
        f" r is below r_seq in {below} of the {len(study.turns)} turns (the paper: in every turn)."
    )
    return notes
