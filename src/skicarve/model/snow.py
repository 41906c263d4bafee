"""Snow laws: the pressure under the running surface and its line resultants.

A snow law maps the penetration ``e`` [m] (normal to the running surface, Eq. 7
in [1]_) to a contact pressure ``p`` [Pa].  The solvers need only its line force
``f3`` [N/m], line torque ``m3`` [N] (about the ski axis) and their partial
derivatives with respect to ``a = h + c`` [m] and ``t = tan φ`` [-], per cross
section of half width ``w`` [m].  Any law implementing :class:`SnowLaw` can be
passed to the solvers without touching them.

With ``e(y) = -(a + t y)`` the contact set of a section is where ``e > 0``; see
:func:`contact_bounds`.

References
----------
.. [1] P. Kaps, M. Mössner, W. Nachbauer, R. Stenberg, "Pressure distribution
   under a ski during carved turns", Science and Skiing II, 2001.
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np

from .._errors import check_finite_range
from .constants import DEFAULT_SNOW_STIFFNESS
from .shear import check_shear_strength

#: Range of snow stiffness k [N/m³] accepted by :class:`LinearSnow`.
K_RANGE = (1.0e5, 1.0e10)
#: The built-in laws by name: :class:`LinearSnow`, :class:`YieldingSnow` and
#: :class:`skicarve.model.groove.GrooveSnow` (:func:`make_snow`, :func:`snow_preset`).
SnowLawName = Literal["linear", "yielding", "groove"]


class LineReaction(NamedTuple):
    """Line resultants of the snow pressure over one cross section.

    All arrays have the shape of the broadcast inputs.
    """

    f: np.ndarray  #: line force f3 [N/m], +z
    m: np.ndarray  #: line torque m3 [N m/m] about +x
    df_da: np.ndarray  #: ∂f3/∂a [N/m²]
    df_dt: np.ndarray  #: ∂f3/∂t [N/m]
    dm_da: np.ndarray  #: ∂m3/∂a [N/m]
    dm_dt: np.ndarray  #: ∂m3/∂t [N]
    width: np.ndarray  #: contact width I0 [m]


def contact_bounds(a, t, w):
    """Contact interval ``[y_lo, y_hi]`` [m] of a cross section (docs/model.md §3).

    The section touches the snow where ``a + t y < 0`` on ``-w <= y <= w``.

    Parameters
    ----------
    a : array_like
        ``h + c`` [m], height of the running surface at the ski axis.
    t : array_like
        ``tan φ`` [-].
    w : array_like
        Half width [m].

    Returns
    -------
    y_lo, y_hi : ndarray
        Bounds [m]; ``y_lo == y_hi`` where there is no contact.
    """
    a, t, w = np.broadcast_arrays(np.asarray(a, float), np.asarray(t, float), np.asarray(w, float))
    # mirrored to |t| (as in linear_line_reaction): the contact is [-w, yc] in sign(t) y;
    # a flat section (t = 0) is in contact across its width where a < 0, else nowhere
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        yc = -a / np.abs(t)
    yc = np.where(t != 0.0, yc, np.where(a < 0.0, w, -w))
    yc = np.clip(yc, -w, w)
    neg = t < 0.0
    y_lo = np.where(neg, -yc, -w)
    y_hi = np.where(neg, w, yc)
    return y_lo, y_hi


def linear_line_reaction_scalar(k: float, a: float, t: float, w: float) -> tuple:
    """:func:`linear_line_reaction` for one section in plain floats (no numpy)."""
    ta = abs(t)
    yc = -a / ta if ta > 1e-300 else (math.inf if a < 0 else -math.inf)
    yc = min(max(yc, -w), w)
    I0 = yc + w
    I1 = 0.5 * (yc * yc - w * w)
    if t < 0.0:
        I1 = -I1
    I2 = (yc * yc * yc + w * w * w) / 3.0
    return (k * (-a * I0 - t * I1), k * (-a * I1 - t * I2), -k * I0, -k * I1, -k * I1, -k * I2)


def linear_line_reaction(k, a, t, w) -> LineReaction:
    """Exact line resultants of the linear law ``p = k max(e, 0)`` (docs/model.md §3).

    ``f3 = k(-a I0 - t I1)``, ``m3 = k(-a I1 - t I2)`` with
    ``In = (y_hi^(n+1) - y_lo^(n+1))/(n+1)``; the integrand vanishes at a moving
    bound, so ``∂f3/∂a = -k I0``, ``∂f3/∂t = ∂m3/∂a = -k I1``, ``∂m3/∂t = -k I2``.
    There is no 1/tan φ: the form is exact and smooth at φ = 0.

    Parameters
    ----------
    k : float
        Snow stiffness [N/m³].
    a, t, w : array_like
        ``h + c`` [m], ``tan φ`` [-] and the half width [m].
    """
    a = np.asarray(a, float)
    t = np.asarray(t, float)
    # Mirror to |t|: the contact is [-w, y_c] in y' = sign(t) y; I1 flips sign.
    ta = np.abs(t)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        yc = -a / np.maximum(ta, 1e-300)
    yc = np.clip(yc, -w, w)
    I0 = yc + w
    w2 = w * w
    I1 = 0.5 * (yc * yc - w2)
    I1 = np.where(t < 0.0, -I1, I1)
    I2 = (yc * yc * yc + w2 * w) / 3.0
    return LineReaction(
        f=k * (-a * I0 - t * I1),
        m=k * (-a * I1 - t * I2),
        df_da=-k * I0,
        df_dt=-k * I1,
        dm_da=-k * I1,
        dm_dt=-k * I2,
        width=I0,
    )


class SnowLaw(abc.ABC):
    """Interface of a snow law; see the module docstring.

    A snow law is a frozen dataclass with the stiffness ``k`` [N/m³] and an
    optional yield pressure ``yield_pressure`` [Pa]. It maps the penetration e [m]
    to the pressure [Pa] (:meth:`pressure`) and gives, per cross section, the line
    force [N/m] and line torque [N] of the snow and their derivatives with respect
    to ``a = h + c`` [m] and ``t = tan φ`` (:meth:`line_reaction`, model §3 of
    docs/model.md). Any subclass can be passed to the solvers; the compiled kernels
    cover only the built-in laws, so a new law runs through numpy.

    Examples
    --------
    >>> import skicarve as sc
    >>> isinstance(sc.LinearSnow(), sc.SnowLaw), isinstance(sc.YieldingSnow(1e7, 1e5), sc.SnowLaw)
    (True, True)
    """

    #: Elastic stiffness k [N/m³] of the loading branch.
    k: float
    #: Yield pressure p_y [Pa] used by the yield check, or ``None``.
    yield_pressure: float | None
    #: Failure shear stress S_f [Pa] of the groove wall for the lateral (shear) skid
    #: criterion (:mod:`skicarve.model.shear`), or ``None``.
    shear_strength: float | None = None

    @abc.abstractmethod
    def pressure(self, penetration):
        """Contact pressure p [Pa] for the penetration e [m] (Eq. 6 of Kaps et al., 2001)."""

    @abc.abstractmethod
    def line_reaction(self, a, t, w) -> LineReaction:
        """Line force, line torque and their derivatives; see :class:`LineReaction`."""

    def line_reaction_scalar(self, a: float, t: float, w: float) -> tuple:
        """:meth:`line_reaction` for one section, as a tuple of floats
        ``(f, m, df_da, df_dt, dm_da, dm_dt)`` (the shooting solvers call this in their
        right-hand side; laws may override it with a faster scalar version)."""
        r = self.line_reaction(a, t, w)
        return tuple(float(v) for v in r[:6])

    def kernel_parameters(self) -> tuple[float, float] | None:
        """``(k, e_y)`` when the law is ``min(k e⁺, k e_y)`` (``e_y = inf``: linear), which
        the compiled kernels of :mod:`skicarve.solvers._kernels` evaluate; None for any other
        law (the solvers then call :meth:`line_reaction`)."""
        return None

    def max_pressure_section(self, a, t, w):
        """Largest pressure [Pa] over each cross section (at the deeper edge)."""
        return self.pressure(-np.asarray(a) + np.abs(np.asarray(t)) * np.asarray(w))

    def elastic_pressure(self, penetration):
        """Elastic (trial) pressure ``k max(e, 0)`` [Pa]: the pressure the snow would
        carry if it did not yield. The yield check compares it with p_y."""
        return self.k * np.maximum(np.asarray(penetration, float), 0.0)

    def yield_width(self, a, t, w):
        """Width [m] of each cross section where ``k e > p_y`` (0 without p_y).

        ``k e > p_y`` is ``e > e_y = p_y/k``, i.e. the contact set of the section
        lowered by ``e_y``: ``a + e_y + t y < 0``.
        """
        if self.yield_pressure is None:
            return np.zeros(np.broadcast(np.asarray(a), np.asarray(t), np.asarray(w)).shape)
        lo, hi = contact_bounds(np.asarray(a, float) + self.yield_pressure / self.k, t, w)
        return hi - lo


@dataclass(frozen=True)
class LinearSnow(SnowLaw):
    """Linear compaction law, Eq. 6 in [1]_: ``p = k e`` for ``e > 0``, else 0.

    Parameters
    ----------
    k : float
        Snow stiffness [N/m³], within 1e5 to 1e10. Default 1.2e7, the value
        calibrated for the paper study ("rather soft snow").
    yield_pressure : float, optional
        Yield pressure p_y [Pa] for the pressure criterion of the carve-or-skid check,
        in (0, 1e9]; the law itself stays linear (use :class:`YieldingSnow` to cap the
        pressure).
    shear_strength : float, optional
        Failure shear stress S_f [Pa] of the snow, in (0, 1e7], for the lateral (shear)
        criterion: the groove wall beside the edge holds at most ``S_f`` times its area
        (:func:`skicarve.model.shear.edge_shear_capacity`).

    References
    ----------
    .. [1] P. Kaps, M. Mössner, W. Nachbauer, R. Stenberg, "Pressure distribution
       under a ski during carved turns", Science and Skiing II, 2001.

    Examples
    --------
    >>> import skicarve as sc
    >>> snow = sc.LinearSnow(k=1e7, yield_pressure=120e3)
    >>> float(snow.pressure(0.01))
    100000.0
    >>> float(snow.pressure(-0.01))
    0.0
    """

    k: float = DEFAULT_SNOW_STIFFNESS
    yield_pressure: float | None = None
    shear_strength: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "k", check_finite_range("k", self.k, *K_RANGE, "N/m³"))
        if self.yield_pressure is not None:
            object.__setattr__(
                self,
                "yield_pressure",
                check_finite_range("yield_pressure", self.yield_pressure, 0.0, 1e9, "Pa", lo_open=True),
            )
        _check_shear_field(self)

    def pressure(self, penetration):
        return self.k * np.maximum(np.asarray(penetration, float), 0.0)

    def line_reaction(self, a, t, w) -> LineReaction:
        """Exact line resultants of docs/model.md §3; see :func:`linear_line_reaction`."""
        return linear_line_reaction(self.k, a, t, w)

    def line_reaction_scalar(self, a, t, w):
        return linear_line_reaction_scalar(self.k, a, t, w)

    def kernel_parameters(self):
        return (self.k, math.inf)


@dataclass(frozen=True)
class YieldingSnow(SnowLaw):
    """Elastic–perfectly plastic snow: ``p = min(k max(e, 0), p_y)``.

    Beyond the yield penetration ``e_y = p_y/k`` the snow flows at constant
    pressure, so the load spreads along the ski instead of peaking at the boot.

    The line resultants are exact, with no extra parameter: since
    ``min(k e⁺, p_y) = k e⁺ - k (e - e_y)⁺``, the yielding law is the linear law
    minus the linear law of the section lowered by ``e_y``, and so are its line
    force, torque and their derivatives (docs/model.md §3 applied twice).

    Smoothness: integrating over the width smooths the kink of ``p(e)``, so the
    resultants are C¹ in ``(a, t)`` wherever ``t = tan φ ≠ 0``; the transition
    from elastic to yielded spans a change of ``2 w |tan φ|`` in ``a``. Only a flat
    section (``φ = 0``) yields across its whole width at once, exactly as it makes
    contact at once under the linear law. The Newton solver uses the exact
    (one-sided) Jacobian, i.e. a semismooth Newton method, with the same damping
    and the same load-continuation fallback as for the linear law.

    Parameters
    ----------
    k : float
        Snow stiffness [N/m³], within 1e5 to 1e10.
    yield_pressure : float
        Yield pressure p_y [Pa], within (0, 1e9]. Required: ``float("inf")`` is
        accepted and gives the linear law.
    shear_strength : float, optional
        Failure shear stress S_f [Pa], as for :class:`LinearSnow`.

    Examples
    --------
    >>> import skicarve as sc
    >>> snow = sc.YieldingSnow(k=1e7, yield_pressure=120e3)
    >>> float(snow.pressure(0.01)), float(snow.pressure(0.02))
    (100000.0, 120000.0)
    """

    k: float = DEFAULT_SNOW_STIFFNESS
    yield_pressure: float = float("nan")
    shear_strength: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "k", check_finite_range("k", self.k, *K_RANGE, "N/m³"))
        py = self.yield_pressure
        if not (isinstance(py, (int, float, np.floating)) and py == float("inf")):
            py = check_finite_range("yield_pressure", py, 0.0, 1e9, "Pa", lo_open=True)
        object.__setattr__(self, "yield_pressure", float(py))
        _check_shear_field(self)

    @property
    def yield_penetration(self) -> float:
        """e_y = p_y / k [m]."""
        return self.yield_pressure / self.k

    def pressure(self, penetration):
        e = np.maximum(np.asarray(penetration, float), 0.0)
        return np.minimum(self.k * e, self.yield_pressure)

    def line_reaction(self, a, t, w) -> LineReaction:
        """Linear resultants at ``a`` minus those at ``a + e_y`` (exact)."""
        ey = self.yield_penetration
        el = linear_line_reaction(self.k, a, t, w)
        if not np.isfinite(ey):
            return el
        pl = linear_line_reaction(self.k, np.asarray(a, float) + ey, t, w)
        return LineReaction(
            el.f - pl.f,
            el.m - pl.m,
            el.df_da - pl.df_da,
            el.df_dt - pl.df_dt,
            el.dm_da - pl.dm_da,
            el.dm_dt - pl.dm_dt,
            el.width,
        )

    def line_reaction_scalar(self, a, t, w):
        el = linear_line_reaction_scalar(self.k, a, t, w)
        ey = self.yield_penetration
        if not math.isfinite(ey):
            return el
        pl = linear_line_reaction_scalar(self.k, a + ey, t, w)
        return tuple(p - q for p, q in zip(el, pl, strict=True))

    def kernel_parameters(self):
        return (self.k, self.yield_penetration)


def _check_shear_field(snow: SnowLaw) -> None:
    """Validate (and convert to float) a snow law's optional ``shear_strength``."""
    if snow.shear_strength is not None:
        object.__setattr__(snow, "shear_strength", check_shear_strength(snow.shear_strength))


# The presets live in .presets; re-exported here, where they were first defined.
from .presets import SNOW_PRESETS, SnowPreset, make_snow, snow_preset  # noqa: E402

__all__ = [
    "K_RANGE",
    "SNOW_PRESETS",
    "LineReaction",
    "LinearSnow",
    "SnowLaw",
    "SnowLawName",
    "SnowPreset",
    "YieldingSnow",
    "contact_bounds",
    "linear_line_reaction",
    "linear_line_reaction_scalar",
    "make_snow",
    "snow_preset",
]
