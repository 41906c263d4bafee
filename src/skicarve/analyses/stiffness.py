"""EI and GJ from a ski's construction: layups, materials and the ski they make.

A :class:`~skicarve.model.layup.Layup` (the data, in :mod:`skicarve.model.layup`) is the
planform (half width and camber along x) and a stack of
layers from the base to the top sheet. Each layer has a material (E, G, density),
a thickness (constant, or a profile along x, e.g. a milled core) and a width:
the full ski width, a centred strip, the two side strips of the steel edges, or
the full width minus those strips. Layers are stacked in order; a layer with
``level = "previous"`` sits on the same level as the layer before it (the base
between the two steel edges).

:func:`layup_to_ski` computes, per station, the neutral axis, EI, GJ and the line
density (:mod:`skicarve.model.section`) and returns a :class:`~skicarve.Ski` ready for
:func:`skicarve.equilibrium` and :func:`skicarve.carved_turn`.

Layup file (TOML)::

    name = "my ski"
    [planform]
    x = [-0.8, ..., 0.9]            # m, tail < 0 < tip, origin at the binding
    half_width = [0.06, ..., 0.065] # m
    camber = [0.01, ..., 0.02]      # m (optional, default 0)

    [materials.my_core]             # optional extra materials
    E = 11e9                        # Pa
    G = 0.8e9                       # Pa
    density = 600                   # kg/m³
    source = "supplier data sheet"

    [[layers]]
    name = "base"
    material = "ptex"
    thickness = 0.0013              # m
    width = {inner = 0.0022}        # full width minus 2.2 mm at each side
    [[layers]]
    name = "edges"
    material = "steel"
    thickness = 0.0013
    width = {edges = 0.0022}        # two 2.2 mm strips at the sides
    level = "previous"              # beside the base
    [[layers]]
    name = "core"
    material = "ash"
    thickness = {x = [-0.8, 0, 0.9], value = [0.002, 0.011, 0.002]}
    # width = "full" is the default; {strip = 0.05} is a centred 50 mm strip

References
----------
.. [1] P. Kaps, M. Mössner, W. Nachbauer, R. Stenberg, "Pressure distribution
   under a ski during carved turns", Science and Skiing II, 2001.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from .._errors import InputError
from ..model.layup import MATERIALS, Layer, Layup, Material
from ..model.section import richardson_h2, torsion_prandtl, torsion_series, torsion_warping
from ..model.ski import Ski

__all__ = ["MATERIALS", "Layer", "Layup", "Material", "StiffnessProfile", "layup_to_ski", "stiffness_profile"]

logger = logging.getLogger(__name__)


#: How :func:`layup_to_ski` computes GJ (docs/model.md §7).
TorsionMethod = Literal["prandtl", "series"]


@dataclass(frozen=True, eq=False)
class StiffnessProfile:
    """Per-station results of :func:`layup_to_ski` (SI units).

    ``x`` [m], ``thickness`` [m], neutral axis ``z0`` [m] above the base, ``EI`` and
    ``GJ`` [N m²], ``GJ_lower``/``GJ_upper`` the Prandtl and warping bounds on the
    finer grid, ``GJ_series`` the paper's rectangle series, ``line_density`` [kg/m].
    """

    x: np.ndarray
    thickness: np.ndarray
    z0: np.ndarray
    EI: np.ndarray
    GJ: np.ndarray
    GJ_lower: np.ndarray
    GJ_upper: np.ndarray
    GJ_series: np.ndarray
    line_density: np.ndarray
    method: str = "prandtl"
    extra: dict = field(default_factory=dict)


def stiffness_profile(
    layup: Layup, x=None, *, n_y: int = 80, n_z: int = 20, method: TorsionMethod = "prandtl"
) -> StiffnessProfile:
    """Neutral axis, EI, GJ and line density at the stations ``x`` (default: the layup's).

    ``method`` chooses the GJ reported: ``"prandtl"`` (default, Q1 elements with
    Richardson extrapolation, see :func:`skicarve.model.section.torsion_prandtl`) or
    ``"series"`` (the paper's rectangle series). Both bounds are always computed
    on the finer grid as the accuracy check.
    """
    if method not in ("prandtl", "series"):
        raise InputError("method", f"expected 'prandtl' or 'series', got {method!r}")
    xs = layup.x if x is None else np.asarray(x, float)
    out = {k: np.empty(xs.size) for k in ("thickness", "z0", "EI", "GJ", "lo", "hi", "series", "rho")}
    for i, xi in enumerate(xs):
        s = layup.section(float(xi))
        out["thickness"][i] = s.bounds[3] - s.bounds[2]
        out["z0"][i] = s.neutral_axis
        out["EI"][i] = s.EI
        out["rho"][i] = s.line_density
        coarse = torsion_prandtl(s, n_y, n_z, richardson=False)
        fine = torsion_prandtl(s, 2 * n_y, 2 * n_z, richardson=False)
        out["lo"][i] = fine
        out["hi"][i] = torsion_warping(s, 2 * n_y, 2 * n_z)
        out["series"][i] = torsion_series(s)
        # the fine grid serves as the lower bound and, with the coarse one, as torsion_prandtl
        out["GJ"][i] = richardson_h2(coarse, fine) if method == "prandtl" else out["series"][i]
    bracket = (out["hi"] - out["lo"]) / out["lo"]
    logger.info("GJ bracket (warping - Prandtl)/Prandtl: max %.2e", bracket.max())
    return StiffnessProfile(
        xs,
        out["thickness"],
        out["z0"],
        out["EI"],
        out["GJ"],
        out["lo"],
        out["hi"],
        out["series"],
        out["rho"],
        method,
    )


def layup_to_ski(
    layup: Layup, *, method: TorsionMethod = "prandtl", n_y: int = 80, n_z: int = 20
) -> tuple[Ski, StiffnessProfile]:
    """The :class:`~skicarve.Ski` made by a layup, and its stiffness profile.

    Per station: the neutral axis ``z0 = ∫E z / ∫E``, ``EI = ∫E (z − z0)²`` (exact
    per layer), the line density, and GJ (model §7 of docs/model.md).

    Parameters
    ----------
    layup : Layup
        From :func:`load_layup`.
    method : {"prandtl", "series"}
        GJ from the Prandtl stress function of the composite (bilinear elements,
        Richardson-extrapolated, bracketed by the warping formulation), or the
        paper's rectangle series weighted by G (too stiff for a layered section).
    n_y, n_z : int
        Grid cells across the width and through the thickness for GJ.

    Returns
    -------
    ski : Ski
        Planform of the layup with EI, GJ [N m²] and line density [kg/m].
    stiffness : StiffnessProfile
        The per-station values, with the GJ bounds and the series value.

    Examples
    --------
    >>> import skicarve as sc
    >>> ski, stiffness = sc.layup_to_ski(sc.load_layup("examples/layup_allmountain.toml"))
    >>> print(f"R = {ski.sidecut_radius:.1f} m, mass {ski.mass:.2f} kg, EI max {stiffness.EI.max():.0f} N m²")
    R = 14.1 m, mass 1.68 kg, EI max 248 N m²
    >>> bool((stiffness.GJ_lower <= stiffness.GJ_upper).all())
    True
    """
    prof = stiffness_profile(layup, n_y=n_y, n_z=n_z, method=method)
    notes = (
        f"EI, GJ ({method}) and line density computed by skicarve from the layup "
        f"{layup.name!r}: " + ", ".join(f"{la.name} ({la.material.name})" for la in layup.layers)
    )
    ski = Ski(
        x=layup.x,
        half_width=layup.half_width,
        camber=layup.camber,
        EI=prof.EI,
        GJ=prof.GJ,
        line_density=prof.line_density,
        thickness=prof.thickness,
        name=layup.name,
        notes=notes,
    )
    return ski, prof
