"""Reconstructions of the paper's ski A and ski B (Tab. 1, Fig. 6–7 of [1]_ are lost).

What survived (docs/model.md §8): R = 15.8 m (A) and 20.9 m (B); EI maximum 763 and
631 N m², mean 246 and 235 N m²; GJ = 1.2 EI; A is more waisted, has a wider
shovel and tail, is thicker and has softer ends; both are 2001 carving skis with a
binding plate and bindings; the line density comes from the total mass and the
geometry.  Every other number below is a **reconstruction choice**, with its reason.
The free ones (camber height and the snow stiffness k) are calibrated by
``scripts/calibrate_paper.py`` against the paper's surviving results; the EI end
shape is fixed by the surviving mean EI (see :func:`ei_decay_exponent`).

References
----------
.. [1] P. Kaps, M. Mössner, W. Nachbauer, R. Stenberg, "Pressure distribution
   under a ski during carved turns", Science and Skiing II, 2001.
"""

from __future__ import annotations

from scipy.optimize import brentq

#: Calibrated snow stiffness k [N/m³] of the paper study (``scripts/calibrate_paper.py``).
#: The paper calls its value "rather soft snow"; its number is lost.
PAPER_K = 1.2e7

#: Reconstruction choices: (value, reason). Keys are :meth:`Ski.from_catalogue` arguments.
CHOICES = {
    "A": {
        "length": (1.70, "typical length of a 2001 men's carving ski; lost from Tab. 1"),
        "tip_width": (0.105, "A has the wider shovel; 2001 carvers: 100–110 mm"),
        "waist_width": (0.064, "A is the more waisted ski"),
        "tail_width": (0.095, "A has the wider tail"),
        "sidecut_radius": (15.8, "surviving (paper text)"),
        "camber_height": (0.0070, "calibrated with k (scripts/calibrate_paper.py)"),
        "tip_rise": (0.030, "typical shovel rise"),
        "tail_rise": (0.012, "typical tail rise"),
        "EI_max": (763.0, "surviving (Fig. 7 text)"),
        "EI_end_ratio": (0.03, "A has softer ends than B"),
        "EI_plate_half_length": (0.15, "binding plate + bindings; calibrated (0.15 or 0.2 m)"),
        "GJ_ratio": (1.2, "surviving: GJ = 1.2 EI"),
        "mass": (3.0, "ski ≈ 1.6 kg + plate ≈ 0.4 kg + binding ≈ 1.0 kg (2001 race-carver)"),
        "thickness_max": (0.024, "A is thicker (with plate)"),
        "thickness_end": (0.008, "typical tip/tail thickness"),
    },
    "B": {
        "length": (1.70, "as ski A"),
        "tip_width": (0.097, "B has the narrower shovel"),
        "waist_width": (0.065, "B is less waisted"),
        "tail_width": (0.087, "B has the narrower tail"),
        "sidecut_radius": (20.9, "surviving (paper text)"),
        "camber_height": (0.0070, "calibrated together with ski A"),
        "tip_rise": (0.030, "as ski A"),
        "tail_rise": (0.012, "as ski A"),
        "EI_max": (631.0, "surviving (Fig. 7 text)"),
        "EI_end_ratio": (0.08, "B has stiffer ends than A"),
        "EI_plate_half_length": (0.15, "as ski A"),
        "GJ_ratio": (1.2, "surviving: GJ = 1.2 EI"),
        "mass": (2.9, "as ski A, slightly lighter (thinner)"),
        "thickness_max": (0.021, "B is thinner than A"),
        "thickness_end": (0.007, "typical tip/tail thickness"),
    },
}

#: Surviving mean EI [N m²] that fixes the EI decay exponent.
MEAN_EI = {"A": 246.0, "B": 235.0}


def ei_decay_exponent(name: str, **overrides) -> float:
    """Exponent p of the EI decay such that the length-mean EI equals the surviving mean.

    ``overrides`` are other :meth:`Ski.from_catalogue` arguments that replace the
    choices of :data:`CHOICES` (as in the calibration).
    """
    from ..model.ski import Ski

    kw = {k: v for k, (v, _) in CHOICES[name].items()}
    kw.update(overrides)

    def gap(p):
        return Ski.from_catalogue(**kw, EI_decay_exponent=p).mean_EI - MEAN_EI[name]

    return float(brentq(gap, 0.05, 20.0, xtol=1e-10))


def catalogue_parameters(name: str, **overrides) -> dict:
    """Keyword arguments of :meth:`Ski.from_catalogue` for ski ``name`` ("A" or "B")."""
    kw: dict[str, float | str] = {k: v for k, (v, _) in CHOICES[name].items()}
    kw.update(overrides)
    if "EI_decay_exponent" not in overrides:
        kw["EI_decay_exponent"] = ei_decay_exponent(name, **overrides)
    kw["name"] = f"ski {name} (reconstruction)"
    return kw


def choices_table() -> list[tuple[str, str, str, str]]:
    """(ski, parameter, value, reason) rows for the report."""
    rows = []
    for ski, d in CHOICES.items():
        for k, (v, why) in d.items():
            rows.append((ski, k, f"{v:g}", why))
        rows.append(
            (
                ski,
                "EI_decay_exponent",
                f"{ei_decay_exponent(ski):.4g}",
                f"solved so that mean EI = {MEAN_EI[ski]:g} N m² (surviving)",
            )
        )
    rows.append(("both", "k", f"{PAPER_K:g} N/m³", "calibrated; paper: 'rather soft snow'"))
    return rows
