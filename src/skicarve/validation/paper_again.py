"""The paper study again, on snow inside the measured hardness range (issue 15, item 6).

Today's reconstruction of the paper study meets the paper's surviving figures
(:data:`skicarve.paper.TARGETS`) with k = 1.2e7 N/m³ (``scripts/calibrate_paper.py``),
below the softest groomed slope Mössner et al. (2013) measured, 4e7 N/m³. This module
reruns the study under the linear law and the groove law (:class:`~skicarve.GrooveSnow`)
at the calibrated k and at 4e7 N/m³, and scores each with the calibration's objective;
``scripts/paper_again.py`` also re-fits the camber height on each snow.
"""

from __future__ import annotations

from ..model.groove import GrooveSnow
from ..model.snow import SNOW_PRESETS, LinearSnow, SnowLaw
from ..paper.skis import PAPER_K
from ..paper.study import SPEEDS, TARGETS, StudyResult, compute_study
from ..paper.tables import TARGET_FORMAT
from . import sources as src
from .result import Comparison


def measured_presets() -> list[tuple[str, float]]:
    """(name, k) of the snow presets whose k lies inside the measured range, softest first."""
    lo, hi = src.K_MEASURED
    return sorted(((p.name, p.k) for p in SNOW_PRESETS.values() if lo <= p.k <= hi), key=lambda t: t[1])


def paper_snows(quick: bool = False) -> list[tuple[str, SnowLaw, str]]:
    """(label, snow, description) of the studies of the second table.

    Today's calibration; the linear law on every snow preset inside the measured range
    (cheap); the groove law on the softest of them (the slow one, left out by ``quick``).
    The groove law at the calibrated k is in ``scripts/paper_again.py`` and on the
    validation page only: it is outside the measured range and as slow as the other.
    """
    out: list[tuple[str, SnowLaw, str]] = [
        ("calibration", LinearSnow(PAPER_K), f"linear law, k = {PAPER_K:.2g} N/m³ (today's calibration)"),
    ]
    presets = measured_presets()
    for name, k in presets:
        out.append((f"linear_{name}", LinearSnow(k), f"linear law, preset {name!r}, k = {k:.2g} N/m³"))
    if not quick and presets:
        name, k = presets[0]
        out.append(
            (
                f"groove_{name}",
                GrooveSnow(k),
                f"groove law, k_u = 10 k, preset {name!r}, k = {k:.2g} N/m³ (the softest measured)",
            )
        )
    return out


def objective(metrics: dict[str, float]) -> float:
    """Sum of squared relative errors against :data:`TARGETS` (the calibration's objective)."""
    return float(sum(((metrics[k] - v) / v) ** 2 for k, (_, v, _) in TARGETS.items()))


def qualitative_claims_met(study: StudyResult) -> bool:
    """The paper's qualitative claims as the calibration holds them: every turn exists,
    contact 0.5–0.75 in schuss and 0.08–0.25 in every turn, and r(45°)/r(135°) in
    1.6–2.6 for each ski and speed."""
    if study.failures:
        return False
    if not all(0.5 <= s.contact_ratio <= 0.75 for s in study.schuss.values()):
        return False
    if not all(0.08 <= t.contact_ratio <= 0.25 for t in study.turns.values()):
        return False
    for s in study.skis:
        for v in SPEEDS:
            a, b = study.turns.get((s, v, 45.0)), study.turns.get((s, v, 135.0))
            if a is None or b is None or not a.radius or not b.radius:
                return False
            if not 1.6 <= a.radius / b.radius <= 2.6:
                return False
    return True


def paper_rows(skis: dict, *, quick: bool = False) -> list[Comparison]:
    """The paper's surviving figures under each snow of :func:`paper_snows`."""
    rows = []
    for label, snow, desc in paper_snows(quick):
        study = compute_study(skis, snow)
        m = study.metrics()
        ok = study.all_converged
        claims = qualitative_claims_met(study)
        tail = "" if ok else f"; {len(study.failures)} turns without a carved solution"
        for key, (what, value, unit) in TARGETS.items():
            # in the units of the paper report's targets table: the contact in %, as every
            # other contact the CLI prints
            unit_shown, scale, _ = TARGET_FORMAT.get(key, (unit, 1, 0))
            value, got = value * scale, m[key] * scale
            rows.append(
                Comparison(
                    "paper",
                    f"paper_{key}_{label}",
                    what,
                    unit_shown,
                    value,
                    f"{value:g} {unit_shown}".replace(" -", ""),
                    src.KAPS_2001,
                    got,
                    "reconstruction",
                    desc + f", skis {' and '.join(skis)} (reconstructions)" + tail,
                    "",
                )
            )
        rows.append(
            Comparison(
                "paper",
                f"paper_objective_{label}",
                "sum of squared relative errors over the five figures",
                "-",
                None,
                "0 would meet every figure",
                src.KAPS_2001,
                objective(m),
                "reconstruction",
                desc,
                "the paper's qualitative claims (contact and radius ranges) "
                + ("hold" if claims else "do not all hold"),
            )
        )
    return rows
