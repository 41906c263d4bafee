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
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ._errors import check_finite_range
from .constants import DEFAULT_SNOW_STIFFNESS

#: Range of snow stiffness k [N/m³] accepted by :class:`LinearSnow`.
K_RANGE = (1.0e5, 1.0e10)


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
    """Contact interval ``[y_lo, y_hi]`` [m] of a cross section (MODEL.md §3).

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
    with np.errstate(divide="ignore", invalid="ignore"):
        ycut = np.where(t != 0.0, -a / np.where(t != 0.0, t, 1.0), 0.0)
    ycut = np.clip(ycut, -w, w)
    flat_in = a < 0.0
    y_lo = np.where(t > 0.0, -w, np.where(t < 0.0, ycut, np.where(flat_in, -w, 0.0)))
    y_hi = np.where(t > 0.0, ycut, np.where(t < 0.0, w, np.where(flat_in, w, 0.0)))
    return y_lo, y_hi


class SnowLaw(abc.ABC):
    """Interface of a snow law; see the module docstring."""

    #: Elastic stiffness k [N/m³] of the loading branch.
    k: float
    #: Yield pressure p_y [Pa] used by the yield check, or ``None``.
    yield_pressure: float | None

    @abc.abstractmethod
    def pressure(self, penetration):
        """Contact pressure p [Pa] for the penetration e [m] (Eq. 6 in [1]_)."""

    @abc.abstractmethod
    def line_reaction(self, a, t, w) -> LineReaction:
        """Line force, line torque and their derivatives; see :class:`LineReaction`."""

    def max_pressure_section(self, a, t, w):
        """Largest pressure [Pa] over each cross section (at the deeper edge)."""
        return self.pressure(-np.asarray(a) + np.abs(np.asarray(t)) * np.asarray(w))


@dataclass(frozen=True)
class LinearSnow(SnowLaw):
    """Linear compaction law, Eq. 6 in [1]_: ``p = k e`` for ``e > 0``, else 0.

    Parameters
    ----------
    k : float
        Snow stiffness [N/m³], within 1e5 to 1e10. Default 1.2e7, the value
        calibrated for the paper study ("rather soft snow").
    yield_pressure : float, optional
        Yield (shear) pressure p_y [Pa] for the carve-or-skid check; the law itself
        stays linear.
    """

    k: float = DEFAULT_SNOW_STIFFNESS
    yield_pressure: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "k", check_finite_range("k", self.k, *K_RANGE, "N/m³"))
        if self.yield_pressure is not None:
            object.__setattr__(
                self,
                "yield_pressure",
                check_finite_range("yield_pressure", self.yield_pressure, 0.0, 1e9, "Pa",
                                   lo_open=True),
            )

    def pressure(self, penetration):
        return self.k * np.maximum(np.asarray(penetration, float), 0.0)

    def line_reaction(self, a, t, w) -> LineReaction:
        """Exact line resultants of MODEL.md §3 (no 1/tan φ; smooth at φ = 0).

        ``f3 = k(-a I0 - t I1)``, ``m3 = k(-a I1 - t I2)`` with
        ``In = (y_hi^(n+1) - y_lo^(n+1))/(n+1)``; the integrand vanishes at a moving
        bound, so ``∂f3/∂a = -k I0``, ``∂f3/∂t = ∂m3/∂a = -k I1``, ``∂m3/∂t = -k I2``.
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
        k = self.k
        return LineReaction(
            f=k * (-a * I0 - t * I1),
            m=k * (-a * I1 - t * I2),
            df_da=-k * I0,
            df_dt=-k * I1,
            dm_da=-k * I1,
            dm_dt=-k * I2,
            width=I0,
        )
