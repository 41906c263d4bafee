"""A ski's construction as data: materials, layers and the layup (planform and stack).

A :class:`Layup` is the planform (half width and camber along x) and a stack of
layers from the base to the top sheet. Each layer has a material (E, G, density),
a thickness (constant, or a profile along x, e.g. a milled core) and a width:
the full ski width, a centred strip, the two side strips of the steel edges, or
the full width minus those strips. Layers are stacked in order; a layer with
``level = "previous"`` sits on the same level as the layer before it (the base
between the two steel edges). :meth:`Layup.section` gives the composite cross
section at a station; :mod:`skicarve.analyses.stiffness` turns the sections into
EI, GJ and the line density, and :mod:`skicarve.io.layup_files` reads layups from
TOML files.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._errors import InputError, short
from .section import Section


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
                raise InputError(
                    f"materials.{self.name}.{f}",
                    f"expected a number in [{lo:g}, {hi:g}] (SI units), got {short(v, 30)}",
                )


_WOOD = (
    "USDA Forest Products Laboratory, Wood Handbook (FPL-GTR-190, 2010), Tables 5-3a "
    "(E along the grain, 12 % moisture) and 4-3a (specific gravity); G ≈ E/14, a typical "
    "G_LR/E_L of hardwoods (Table 5-1)"
)
#: Representative materials of ski construction. Override them with your
#: supplier's data: laminates vary with fibre content and orientation.
MATERIALS: dict[str, Material] = {
    m.name: m
    for m in (
        Material(
            "ptex",
            0.7e9,
            0.25e9,
            940.0,
            "UHMW polyethylene (sintered P-tex base): typical data-sheet values, E 0.5–0.9 GPa",
        ),
        Material("steel", 210e9, 80e9, 7850.0, "carbon/spring steel, standard handbook values"),
        Material(
            "glass-epoxy",
            25e9,
            5e9,
            1900.0,
            "E-glass/epoxy triaxial laminate, about 50 % fibre by volume: typical values "
            "(unidirectional E ≈ 40 GPa, ±45° layers raise G)",
        ),
        Material("carbon", 60e9, 5e9, 1550.0, "carbon/epoxy laminate, mostly 0° fibres: typical values"),
        Material(
            "titanal",
            71e9,
            26.7e9,
            2810.0,
            "AlZnMgCu1.5 (EN AW-7075-like) alloy sold as Titanal: handbook values for 7075",
        ),
        Material("ash", 12.0e9, 0.86e9, 670.0, f"white ash; {_WOOD}"),
        Material("poplar", 10.9e9, 0.78e9, 460.0, f"yellow-poplar; {_WOOD}"),
        Material("beech", 11.9e9, 0.85e9, 720.0, f"American beech; {_WOOD}"),
        Material("abs", 2.3e9, 0.85e9, 1050.0, "ABS top sheet / sidewall: typical data-sheet values"),
    )
}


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
        y0, y1, z0, z1 = (np.array([r[k] for r in rects], float) for k in range(4))
        m = [r[4] for r in rects]
        return Section(
            y0,
            y1,
            z0,
            z1,
            np.array([q.E for q in m], float),
            np.array([q.G for q in m], float),
            np.array([q.density for q in m], float),
        )
