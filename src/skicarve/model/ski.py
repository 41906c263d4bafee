"""The ski: a tabulated beam with planform, camber, stiffness and mass.

A :class:`Ski` holds stations ``x`` [m] from the tail (negative) to the shovel tip
(positive), with the origin at the binding mounting point (Fig. 1 of [1]_).
Between stations every profile is interpolated linearly.

References
----------
.. [1] P. Kaps, M. Mössner, W. Nachbauer, R. Stenberg, "Pressure distribution
   under a ski during carved turns", Science and Skiing II, 2001.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._errors import InputError, check_string, number_array, short
from .._format import html_table, text_table
from . import geometry
from .stations import Stations

logger = logging.getLogger(__name__)

PROFILE_FIELDS = ("half_width", "camber", "EI", "GJ", "line_density", "thickness")
_REQUIRED = ("x", "half_width", "camber", "EI", "GJ")

# Plausibility ranges for an alpine ski, with the unit mistake each bound suggests.
_PLAUSIBLE = {
    # field: (lo, hi, hint_if_too_small, hint_if_too_large)
    "length": (0.5, 3.5, "is x in m?", "x looks like millimetres; give x in m"),
    "half_width": (
        0.005,
        0.2,
        "half_width looks too small; give it in m",
        "half_width looks like millimetres (or a full width); give the half width in m",
    ),
    "camber": (-0.2, 0.2, "", "camber looks like millimetres; give it in m"),
    "EI": (
        1.0,
        1.0e5,
        "EI looks too small; give it in N m²",
        "EI looks like N mm² (1e6 too large); give it in N m²",
    ),
    "GJ": (
        1.0,
        1.0e5,
        "GJ looks too small; give it in N m²",
        "GJ looks like N mm² (1e6 too large); give it in N m²",
    ),
    "line_density": (0.0, 50.0, "", "line_density looks like g/m; give it in kg/m"),
    "thickness": (0.0, 0.1, "", "thickness looks like millimetres; give it in m"),
    "mass": (0.0, 20.0, "", "mass looks like grams; give it in kg"),
}


def _as_profile(name: str, values, n: int | None) -> np.ndarray:
    # strict: booleans, strings and nested lists are not numbers (skicarve._errors.number_array)
    return number_array(name, values, n)


def _check_plausible(name: str, arr: np.ndarray, *, positive: bool, field_name: str | None = None) -> None:
    lo, hi, hint_lo, hint_hi = _PLAUSIBLE[name]
    if field_name is not None:
        name = field_name
    one = arr.size == 1  # a single number (the mass): no "min"/"max" of it
    if positive and np.any(arr <= 0.0):
        got = f"got {arr.min():g}" if one else f"got min {arr.min():g}"
        raise InputError(name, f"must be > 0{'' if one else ' at every station'}, {got}")
    if np.max(arr) > hi:
        what = f"{np.max(arr):g}" if one else f"max {np.max(arr):g}"
        raise InputError(name, f"{what} exceeds the plausible {hi:g}: {hint_hi}")
    if np.min(arr) < lo:
        msg = f"{'' if one else 'min '}{np.min(arr):g} is below the plausible {lo:g}"
        raise InputError(name, msg + (f": {hint_lo}" if hint_lo else ""))


def mass_to_line_density(x, half_width, mass: float, thickness=None) -> np.ndarray:
    """Spread a total mass [kg] along the ski as a line density ρ [kg/m].

    ρ is proportional to the cross-section area ``2 w d`` when the thickness ``d``
    is known, and uniform over the length otherwise.
    """
    x = np.asarray(x, float)
    if thickness is None:
        shape = np.ones_like(x)
    else:
        shape = 2.0 * np.asarray(half_width, float) * np.asarray(thickness, float)
    return mass * shape / np.trapezoid(shape, x)


@dataclass(frozen=True, eq=False)
class Ski(Stations):
    """A ski tabulated at stations along its axis (SI units).

    Parameters
    ----------
    x : array_like
        Stations [m], strictly increasing, from the tail (< 0) to the tip (> 0);
        the origin is the binding mounting point.
    half_width : array_like
        Half width w [m] of the running surface.
    camber : array_like
        Unloaded height c [m] of the running surface, positive up (tip and tail
        rise included).
    EI : array_like
        Flexural stiffness [N m²].
    GJ : array_like
        Torsional stiffness [N m²].
    line_density : array_like
        ρ [kg/m] (ski, plate and binding).
    thickness : array_like, optional
        Thickness d [m]; used for plots and to spread a total mass.
    name : str
        A label.

    Notes
    -----
    Use :meth:`from_mass` to give a total mass instead of ``line_density``, and
    :meth:`from_catalogue` to build a ski from catalogue numbers.

    Examples
    --------
    >>> import skicarve as sc
    >>> ski = sc.Ski.from_catalogue(name="my ski")
    >>> print(f"{ski.length:.2f} m, waist {ski.waist_width * 1e3:.0f} mm, R = {ski.sidecut_radius:.1f} m")
    1.70 m, waist 66 mm, R = 15.0 m
    >>> stiffer = ski.replace(EI=1.2 * ski.EI)
    >>> print(f"mean EI {ski.mean_EI:.0f} -> {stiffer.mean_EI:.0f} N m²")
    mean EI 341 -> 409 N m²
    """

    x: np.ndarray
    half_width: np.ndarray
    camber: np.ndarray
    EI: np.ndarray
    GJ: np.ndarray
    line_density: np.ndarray
    thickness: np.ndarray | None = None
    name: str = "ski"
    notes: str = field(default="", repr=False)

    def __post_init__(self):
        check_string("name", self.name)
        check_string("notes", self.notes)
        x = _as_profile("x", self.x, None)
        if x.size < 5:
            raise InputError("x", f"need at least 5 stations, got {x.size}")
        if np.any(np.diff(x) <= 0):
            i = int(np.argmax(np.diff(x) <= 0))
            raise InputError(
                "x", f"must be strictly increasing (station {i + 1}: {x[i + 1]:g} after {x[i]:g})"
            )
        if not (x[0] < 0.0 < x[-1]):
            raise InputError("x", f"must span 0 (the mounting point): got [{x[0]:g}, {x[-1]:g}] m")
        _check_plausible("length", np.array([x[-1] - x[0]]), positive=True, field_name="x (ski length)")
        n = x.size
        vals = {"x": x}
        for name in PROFILE_FIELDS:
            v = getattr(self, name)
            if v is None:
                if name != "thickness":
                    raise InputError(name, "is required")
                vals[name] = None
                continue
            arr = _as_profile(name, v, n)
            _check_plausible(name, arr, positive=name != "camber")
            vals[name] = arr
        for name, arr in vals.items():
            if arr is not None:
                arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    # ------------------------------------------------------------------ builders
    @classmethod
    def from_mass(
        cls, *, x, half_width, camber, EI, GJ, mass: float, thickness=None, name: str = "ski", notes: str = ""
    ) -> Ski:
        """Build a ski from a total mass [kg], spread by :func:`mass_to_line_density`."""
        if isinstance(mass, (bool, np.bool_, str, bytes)):
            raise InputError("mass", f"expected a number in kg, got {short(mass)}")
        try:
            m = float(mass)
        except (TypeError, ValueError):
            raise InputError("mass", f"expected a number in kg, got {short(mass)}") from None
        if not np.isfinite(m) or m <= 0:
            raise InputError("mass", f"must be a positive finite number of kg, got {m:g}")
        _check_plausible("mass", np.array([m]), positive=True)
        xa = _as_profile("x", x, None)
        w = _as_profile("half_width", half_width, xa.size)
        d = None if thickness is None else _as_profile("thickness", thickness, xa.size)
        if np.any(w <= 0) or (d is not None and np.any(d <= 0)):
            raise InputError("half_width" if np.any(w <= 0) else "thickness", "must be > 0")
        rho = mass_to_line_density(xa, w, m, d)
        return cls(
            x=xa,
            half_width=w,
            camber=camber,
            EI=EI,
            GJ=GJ,
            line_density=rho,
            thickness=d,
            name=name,
            notes=notes,
        )

    @classmethod
    def from_catalogue(cls, **params) -> Ski:
        """Build a ski from the numbers a ski catalogue gives: lengths, widths, sidecut
        radius, camber, stiffness and mass; see :func:`skicarve.model.catalogue.catalogue_ski`
        for the parameters and the shape it gives them."""
        from .catalogue import catalogue_ski

        return catalogue_ski(**params, cls=cls)

    def replace(self, **changes) -> Ski:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    # ------------------------------------------------------- derived geometry
    # (interp, x_tail, x_tip and length: the Stations mixin)
    @functools.cached_property
    def _i_waist(self) -> int:
        # narrowest station between the widest points of the tail and shovel halves
        w = self.half_width
        i_mid = int(np.argmin(np.abs(self.x)))
        i_s = i_mid + (w.size - i_mid - 1) - int(np.argmax(w[i_mid:][::-1]))
        i_t = int(np.argmax(w[: i_mid + 1]))
        return i_t + int(np.argmin(w[i_t : i_s + 1]))

    @functools.cached_property
    def x_waist(self) -> float:
        """Position of the waist (narrowest point between shovel and tail) [m]."""
        return float(self.x[self._i_waist])

    @functools.cached_property
    def x_shovel_contact(self) -> float:
        """Position of the widest point of the shovel [m]."""
        iw = self._i_waist
        front = self.half_width[iw:]
        return float(self.x[iw + front.size - 1 - int(np.argmax(front[::-1]))])

    @functools.cached_property
    def x_tail_contact(self) -> float:
        """Position of the widest point of the tail [m]."""
        iw = self._i_waist
        return float(self.x[int(np.argmax(self.half_width[: iw + 1]))])

    @functools.cached_property
    def waist_width(self) -> float:
        """W [m], full width at the waist."""
        return 2.0 * float(self.half_width[self._i_waist])

    @functools.cached_property
    def shovel_width(self) -> float:
        """S [m], full width at the shovel."""
        return 2.0 * float(self.interp("half_width", self.x_shovel_contact))

    @functools.cached_property
    def tail_width(self) -> float:
        """T [m], full width at the tail."""
        return 2.0 * float(self.interp("half_width", self.x_tail_contact))

    @functools.cached_property
    def contact_length(self) -> float:
        """L [m], distance between the widest points at shovel and tail."""
        return self.x_shovel_contact - self.x_tail_contact

    @functools.cached_property
    def side_cut(self) -> float:
        """D [m], Eq. 1."""
        return float(geometry.sidecut_depth(self.waist_width, self.shovel_width, self.tail_width))

    @functools.cached_property
    def sidecut_radius(self) -> float:
        """R [m], Eq. 2 (``L²/8D``); ``inf`` for a ski without side cut."""
        if self.side_cut <= 0:
            return float("inf")
        return float(geometry.sidecut_radius(self.contact_length, self.side_cut))

    @functools.cached_property
    def sidecut_radius_exact(self) -> float:
        """R [m] of the exact three-point circle, ``(L²/4 + D²)/(2D)``."""
        if self.side_cut <= 0:
            return float("inf")
        return float(geometry.sidecut_radius_exact(self.contact_length, self.side_cut))

    @functools.cached_property
    def running_surface_area(self) -> float:
        """A = ∫ 2 w dx [m²]."""
        return float(np.trapezoid(2.0 * self.half_width, self.x))

    @functools.cached_property
    def mass(self) -> float:
        """Total mass ∫ ρ dx [kg]."""
        return float(np.trapezoid(self.line_density, self.x))

    @functools.cached_property
    def mean_EI(self) -> float:
        """Length-averaged EI [N m²]."""
        return float(np.trapezoid(self.EI, self.x) / self.length)

    def __repr__(self) -> str:
        return (
            f"<Ski {self.name!r}: {self.length:.3f} m, {self.x.size} stations, sidecut "
            f"radius {self.sidecut_radius:.2f} m, widths {1e3 * self.shovel_width:.0f}/"
            f"{1e3 * self.waist_width:.0f}/{1e3 * self.tail_width:.0f} mm, "
            f"{self.mass:.2f} kg, EI max {float(self.EI.max()):.0f} N m²>"
        )

    def table(self) -> str:
        """:meth:`summary` as a two-column text table (name, value)."""
        return text_table(self.summary(), title=self.name)

    def _repr_html_(self) -> str:
        return html_table(self.summary(), title=self.name)

    def summary(self) -> dict[str, float]:
        """Catalogue-style properties (SI units)."""
        return {
            "length_m": self.length,
            "contact_length_m": self.contact_length,
            "shovel_width_m": self.shovel_width,
            "waist_width_m": self.waist_width,
            "tail_width_m": self.tail_width,
            "side_cut_m": self.side_cut,
            "sidecut_radius_m": self.sidecut_radius,
            "sidecut_radius_exact_m": self.sidecut_radius_exact,
            "running_surface_area_m2": self.running_surface_area,
            "mass_kg": self.mass,
            "EI_max_Nm2": float(self.EI.max()),
            "EI_mean_Nm2": self.mean_EI,
        }

    # ------------------------------------------------------------------ files
    def to_toml(self, path) -> Path:
        """Write the ski as TOML (deprecated: use :func:`skicarve.save_ski`).

        .. deprecated:: 0.2
           The file formats live in :mod:`skicarve.io`, above the data model.
        """
        import warnings

        from ..io.ski_files import save_ski

        warnings.warn(
            "Ski.to_toml is deprecated; use skicarve.save_ski(ski, path)", DeprecationWarning, stacklevel=2
        )
        return save_ski(self, path)
