"""Turn dynamics: forces on the skier and the skiing equation (Eq. 10–13 of [1]_).

β is the traverse angle between the ski's direction and the horizontal: 0 is a
traverse, 90° the fall line, more than 90° the downhill quadrant (end of the turn).
All functions are vectorised; angles in radians, SI units.

References
----------
.. [1] P. Kaps, M. Mössner, W. Nachbauer, R. Stenberg, "Pressure distribution
   under a ski during carved turns", Science and Skiing II, 2001.

Examples
--------
>>> import numpy as np
>>> from skicarve import dynamics
>>> N = dynamics.normal_force(80, np.radians(20))
>>> r = dynamics.skiing_equation_radius(15.8, 9.0, np.radians(20), np.radians(90))
>>> print(f"N = {float(N):.0f} N, r_seq = {r:.2f} m")
N = 737 N, r_seq = 13.13 m
"""

from __future__ import annotations

import numpy as np

from .._errors import NoCarvedTurnError
from .constants import GRAVITY


def normal_force(mass, slope):
    """Normal force N = m g cos α [N] (Eq. 10). ``slope`` α [rad]."""
    return np.asarray(mass) * GRAVITY * np.cos(slope)


def lateral_force(mass, speed, radius, slope, traverse):
    """Lateral force L = m v²/r − m g sin α cos β [N] (Eq. 10).

    Parameters
    ----------
    mass : kg;  speed : m/s;  radius : turn radius [m];  slope α, traverse β : rad.
    """
    m = np.asarray(mass)
    return m * np.asarray(speed) ** 2 / np.asarray(radius) - m * GRAVITY * np.sin(slope) * np.cos(traverse)


def total_force(normal, lateral):
    """Total force T = sqrt(N² + L²) [N] (Eq. 13)."""
    return np.hypot(normal, lateral)


def edging_angle(normal, lateral):
    """Edging angle without angulation, tan φ = L/N [rad] (Eq. 11)."""
    return np.arctan2(lateral, normal)


def _quadratic(ski_radius, speed, slope, traverse):
    ca, sa, cb = np.cos(slope), np.sin(slope), np.cos(traverse)
    A = ca**2 + sa**2 * cb**2
    v2g = np.asarray(speed) ** 2 / GRAVITY
    B = -2.0 * v2g * sa * cb
    C = v2g**2 - np.asarray(ski_radius) ** 2 * ca**2
    return A, B, C


def skiing_equation_discriminant(ski_radius, speed, slope, traverse):
    """Discriminant of Eq. 12 divided by 4: ``cos²α (A R² − v⁴/g²)`` [m²]."""
    A, B, C = _quadratic(ski_radius, speed, slope, traverse)
    return B * B / 4.0 - A * C


def carving_speed_limit(ski_radius, slope, traverse):
    """Highest speed [m/s] at which Eq. 12 has a physical root.

    For cos β ≥ 0 the root disappears where the discriminant vanishes,
    ``v⁴ = g² R² (cos²α + sin²α cos²β)``; for cos β < 0 (end of the turn) the
    physical root reaches r = 0 (φ → 90°) first, at ``v⁴ = g² R² cos²α``.
    """
    A = np.cos(slope) ** 2 + np.sin(slope) ** 2 * np.cos(traverse) ** 2
    lim = np.where(np.cos(traverse) >= 0, np.sqrt(A), np.cos(slope))
    out = np.sqrt(GRAVITY * np.asarray(ski_radius) * lim)
    return float(out) if np.ndim(out) == 0 else out


def carving_speed_min(ski_radius, slope, traverse):
    """Lowest speed [m/s] at which Eq. 12 gives a non-negative lateral force.

    Below it gravity alone pulls the skier round faster than the ski carves: the
    root of Eq. 12 needs L < 0. At the limit L = 0, so φ = 0 and r = R, and
    ``v² / R = g sin α cos β`` gives ``v_min = sqrt(g R sin α cos β)``; for
    cos β ≤ 0 (the second half of the turn) there is no lower limit (0).
    """
    cb = np.maximum(np.cos(traverse), 0.0)
    out = np.sqrt(GRAVITY * np.asarray(ski_radius) * np.sin(slope) * cb)
    return float(out) if np.ndim(out) == 0 else out


def skiing_equation_radius(ski_radius: float, speed: float, slope: float, traverse: float) -> float:
    """Turn radius r [m] from the skiing equation (Eq. 12, signs restored).

    ``r² (cos²α + sin²α cos²β) − 2 r (v²/g) sin α cos β + v⁴/g² − R² cos²α = 0``,
    from eliminating φ with r = R cos φ (Eq. 3) and tan φ = L/N (Eq. 10, 11).
    The physical root is the larger one (r → R as v → 0 in the fall line).

    Raises
    ------
    NoCarvedTurnError
        When there is no real root (too fast: ``speed_limit`` is the highest
        speed), or when the root needs a negative lateral force (too slow for this
        traverse angle: gravity alone pulls the skier round; ``min_speed`` is the
        lowest speed, :func:`carving_speed_min`).
    """
    A, B, C = _quadratic(ski_radius, speed, slope, traverse)
    disc = B * B / 4.0 - A * C
    if disc < 0:
        raise NoCarvedTurnError(
            f"the skiing equation has no real root at {speed:g} m/s: the edging "
            "angle would have to reach 90°",
            speed_limit=float(carving_speed_limit(ski_radius, slope, traverse)),
            reason="no-real-root",
        )
    r = float((-B / 2.0 + np.sqrt(disc)) / A)
    if r <= 0:
        raise NoCarvedTurnError(
            f"at {speed:g} m/s the skiing equation's radius reaches 0: the "
            "edging angle would have to reach 90°",
            speed_limit=float(carving_speed_limit(ski_radius, slope, traverse)),
            reason="zero-radius",
        )
    if lateral_force(1.0, speed, r, slope, traverse) < 0:
        raise NoCarvedTurnError(
            f"too slow: at {speed:g} m/s and this traverse angle gravity "
            "exceeds the centripetal force needed (negative lateral force): "
            "the skier would edge the other way",
            speed_limit=float(carving_speed_limit(ski_radius, slope, traverse)),
            min_speed=float(carving_speed_min(ski_radius, slope, traverse)),
            reason="negative-lateral-force",
        )
    return r
