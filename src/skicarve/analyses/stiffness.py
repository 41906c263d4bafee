"""EI and GJ from a ski's construction: layups, materials and the ski they make.

A :class:`Layup` is the planform (half width and camber along x) and a stack of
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

from .._errors import InputError, short
from ..model.section import Section, richardson_h2, torsion_prandtl, torsion_series, torsion_warping
from ..model.ski import Ski

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class Material:
    """A homogeneous isotropic material: E, G [Pa], density [kg/m³], and its source."""

    name: str
    E: float
    G: float
    density: float
    source: str = ""

    def __post_init__(self):
        for f, lo, hi in (("E", 1e6, 1e12), ("G", 1e5, 1e12), ("density", 0.0, 2.5e4)):
            v = getattr(self, f)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (lo <= v <= hi):
                raise InputError(f"materials.{self.name}.{f}",
                                 f"expected a number in [{lo:g}, {hi:g}] (SI units), got {short(v, 30)}")


#: How :func:`layup_to_ski` computes GJ (docs/model.md §7).
TorsionMethod = Literal["prandtl", "series"]

_WOOD = ("USDA Forest Products Laboratory, Wood Handbook (FPL-GTR-190, 2010), Tables 5-3a "
         "(E along the grain, 12 % moisture) and 4-3a (specific gravity); G ≈ E/14, a typical "
         "G_LR/E_L of hardwoods (Table 5-1)")
#: Representative materials of ski construction. Override them with your
#: supplier's data: laminates vary with fibre content and orientation.
MATERIALS: dict[str, Material] = {m.name: m for m in (
    Material("ptex", 0.7e9, 0.25e9, 940.0,
             "UHMW polyethylene (sintered P-tex base): typical data-sheet values, E 0.5–0.9 GPa"),
    Material("steel", 210e9, 80e9, 7850.0, "carbon/spring steel, standard handbook values"),
    Material("glass-epoxy", 25e9, 5e9, 1900.0,
             "E-glass/epoxy triaxial laminate, about 50 % fibre by volume: typical values "
             "(unidirectional E ≈ 40 GPa, ±45° layers raise G)"),
    Material("carbon", 60e9, 5e9, 1550.0,
             "carbon/epoxy laminate, mostly 0° fibres: typical values"),
    Material("titanal", 71e9, 26.7e9, 2810.0,
             "AlZnMgCu1.5 (EN AW-7075-like) alloy sold as Titanal: handbook values for 7075"),
    Material("ash", 12.0e9, 0.86e9, 670.0, f"white ash; {_WOOD}"),
    Material("poplar", 10.9e9, 0.78e9, 460.0, f"yellow-poplar; {_WOOD}"),
    Material("beech", 11.9e9, 0.85e9, 720.0, f"American beech; {_WOOD}"),
    Material("abs", 2.3e9, 0.85e9, 1050.0, "ABS top sheet / sidewall: typical data-sheet values"),
)}


@dataclass(frozen=True)
class Layer:
    """One layer of the stack.

    Attributes
    ----------
    name : str
    material : Material
    thickness : float or (x, values)
        [m], constant or tabulated along x (linear between points, constant beyond).
    width : ("full", 0) | ("strip", s) | ("edges", s) | ("inner", s)
        The full width 2w; a centred strip of width s [m]; the two strips of width s
        at the sides; the full width minus those strips.
    level : {"stack", "previous"}
        On top of the layers below, or on the same level as the previous layer.
    """

    name: str
    material: Material
    thickness: float | tuple
    width: tuple = ("full", 0.0)
    level: str = "stack"

    def thickness_at(self, x):
        if isinstance(self.thickness, tuple):
            xs, vs = self.thickness
            return np.interp(x, xs, vs)
        return np.full(np.shape(x), float(self.thickness))

    def y_intervals(self, w: float) -> list[tuple[float, float]]:
        kind, s = self.width
        if kind == "full":
            return [(-w, w)]
        if kind == "strip":
            h = min(s / 2, w)
            return [(-h, h)]
        s = min(s, w)
        if kind == "edges":
            return [(-w, -w + s), (w - s, w)]
        return [(-w + s, w - s)] if w - s > 0 else []  # inner


@dataclass(frozen=True)
class Layup:
    """Planform and layer stack of a ski; see the module docstring.

    Attributes
    ----------
    name : str
        Name of the layup.
    x, half_width, camber : ndarray
        Planform stations [m], tail (< 0) to tip, origin at the binding.
    layers : tuple of Layer
        From the base to the top sheet, each with its material (E, G [Pa],
        density [kg/m³]), thickness [m] and width.
    notes : str
        Free text.

    Examples
    --------
    >>> import skicarve as sc
    >>> layup = sc.load_layup("examples/layup_allmountain.toml")
    >>> s = layup.section(0.0)  # the cross section at the binding
    >>> print(f"EI = {s.EI:.0f} N m², neutral axis {s.neutral_axis * 1e3:.2f} mm above the base")
    EI = 248 N m², neutral axis 6.13 mm above the base
    """

    name: str
    x: np.ndarray
    half_width: np.ndarray
    camber: np.ndarray
    layers: tuple
    notes: str = ""

    def section(self, x: float) -> Section:
        """The cross section at ``x`` [m], base at z = 0."""
        w = float(np.interp(x, self.x, self.half_width))
        rects = []
        z_level = 0.0  # bottom of the current level
        z_top = 0.0  # top of everything so far
        for layer in self.layers:
            t = float(layer.thickness_at(x))
            if layer.level == "stack":
                z_level = z_top
            if t <= 0:
                continue
            for y0, y1 in layer.y_intervals(w):
                rects.append((y0, y1, z_level, z_level + t, layer.material))
            z_top = max(z_top, z_level + t)
        if not rects:
            raise InputError("layers", f"no material at x = {x:g} m")
        m = [r[4] for r in rects]
        return Section([r[0] for r in rects], [r[1] for r in rects], [r[2] for r in rects],
                       [r[3] for r in rects], [q.E for q in m], [q.G for q in m],
                       [q.density for q in m])


@dataclass(eq=False)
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


def stiffness_profile(layup: Layup, x=None, *, n_y: int = 80, n_z: int = 20,
                      method: TorsionMethod = "prandtl") -> StiffnessProfile:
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
    return StiffnessProfile(xs, out["thickness"], out["z0"], out["EI"], out["GJ"], out["lo"],
                            out["hi"], out["series"], out["rho"], method)


def layup_to_ski(layup: Layup, *, method: TorsionMethod = "prandtl", n_y: int = 80, n_z: int = 20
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
    notes = (f"EI, GJ ({method}) and line density computed by skicarve from the layup "
             f"{layup.name!r}: " + ", ".join(f"{la.name} ({la.material.name})" for la in layup.layers))
    ski = Ski(x=layup.x, half_width=layup.half_width, camber=layup.camber, EI=prof.EI, GJ=prof.GJ,
              line_density=prof.line_density, thickness=prof.thickness, name=layup.name,
              notes=notes)
    return ski, prof
