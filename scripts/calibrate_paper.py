"""Calibrate the free reconstruction choices of ski A and ski B against the paper.

Free parameters: the snow stiffness k, the camber height and the half-length of
the stiff EI plateau under the binding plate (each common to both skis).
The EI end shape is fixed by the surviving mean EI (see
``skicarve.paper.skis``). The objective is the sum of squared relative errors of
the surviving figures (``skicarve.paper.TARGETS``), minimised over the points
that satisfy the paper's qualitative claims (contact in schuss 0.5–0.75, in
every turn 0.08–0.25, and r(45°)/r(135°) in 1.6–2.6 for each ski and speed). Prints the grid and the best
point; copy the best values into ``src/skicarve/paper/skis.py`` (PAPER_K and
camber_height) and re-pin the regression values (tests/test_paper.py).

Run: python scripts/calibrate_paper.py
"""

import itertools

import numpy as np

from skicarve import LinearSnow, Ski
from skicarve.paper import TARGETS, compute_study
from skicarve.paper.skis import catalogue_parameters


def feasible(study):
    """The paper's qualitative claims as hard constraints (the ranges of tests/test_paper.py)."""
    turns, sch = study.turns.values(), study.schuss.values()
    return (
        not study.failures
        and all(0.5 <= s.contact_ratio <= 0.75 for s in sch)
        and all(0.08 <= t.contact_ratio <= 0.25 for t in turns)
        and all(
            1.6 <= study.turns[(s, v, 45.0)].radius / study.turns[(s, v, 135.0)].radius <= 2.6
            for s in study.skis
            for v in (9.0, 10.0)
        )
    )


def objective(metrics):
    return sum(((metrics[k] - v) / v) ** 2 for k, (_, v, _) in TARGETS.items())


def main():
    ks = [1e7, 1.2e7, 1.4e7]
    cambers = [0.004, 0.005, 0.007]
    plates = [0.15, 0.2]  # wider plateaus cannot meet max 763 / mean 246 N m² together
    best = None
    print(f"{'k':>9} {'camber':>7} {'plate':>6} " + " ".join(f"{k:>14}" for k in TARGETS) + "  objective")
    for k, c, pl in itertools.product(ks, cambers, plates):
        skis = {
            n: Ski.from_catalogue(**catalogue_parameters(n, camber_height=c, EI_plate_half_length=pl))
            for n in "AB"
        }
        study = compute_study(skis, LinearSnow(k))
        m = study.metrics()
        obj = objective(m) if feasible(study) else np.inf
        print(
            f"{k:>9.2g} {c:>7.3f} {pl:>6.2f} "
            + " ".join(f"{m[key]:>14.4g}" for key in TARGETS)
            + f"  {obj:.4f}"
        )
        if best is None or obj < best[0]:
            best = (obj, k, c, pl, m)
    print(
        f"\nbest: k = {best[1]:g} N/m³, camber_height = {best[2]:g} m, "
        f"EI_plate_half_length = {best[3]:g} m, objective {best[0]:.4f}"
    )
    for key, (desc, v, unit) in TARGETS.items():
        print(f"  {desc:<55} paper {v:>7g}  ours {best[4][key]:>8.4g} {unit}")


if __name__ == "__main__":
    main()
