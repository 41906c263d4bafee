"""Ski planform geometry and Howe's turn-radius formulas.

All functions are vectorised over numpy arrays and use SI units.

References
----------
.. [1] P. Kaps, M. Mössner, W. Nachbauer, R. Stenberg, "Pressure distribution
   under a ski during carved turns", Science and Skiing II, 2001.
.. [2] J. Howe, *Skiing Mechanics*, Poudre Press, 1983.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def sidecut_depth(waist, shovel, tail):
    """Side cut D [m], Eq. 1 in [1]_: ``D = (T + S - 2 W) / 4``.

    Parameters
    ----------
    waist, shovel, tail : array_like
        Full widths W, S, T [m] at the waist, the shovel and the tail.
    """
    return (np.asarray(tail) + np.asarray(shovel) - 2.0 * np.asarray(waist)) / 4.0


def sidecut_radius(contact_length, side_cut):
    """Ski (sidecut) radius R [m], Eq. 2 in [1]_: ``R = L² / (8 D)``.

    Parameters
    ----------
    contact_length : array_like
        Contact length L [m].
    side_cut : array_like
        Side cut D [m].
    """
    return np.asarray(contact_length) ** 2 / (8.0 * np.asarray(side_cut))


def sidecut_radius_exact(contact_length, side_cut):
    """Radius [m] of the exact circle through the waist and both contact points.

    ``R = (L²/4 + D²) / (2 D)``, the equation before Eq. 2 in [1]_ with the
    ``D²`` term kept.
    """
    L = np.asarray(contact_length)
    D = np.asarray(side_cut)
    return (L**2 / 4.0 + D**2) / (2.0 * D)


def howe_radius_hard(ski_radius, edging_angle):
    """Turn radius on rigid snow [m], Eq. 3 in [1]_ (Howe [2]_): ``r = R cos φ``.

    Parameters
    ----------
    ski_radius : array_like
        Sidecut radius R [m].
    edging_angle : array_like
        Edging angle φ [rad].
    """
    return np.asarray(ski_radius) * np.cos(edging_angle)


def howe_radius_soft(ski_radius, edging_angle, edge_penetration, side_cut):
    """Turn radius on soft snow [m], Eq. 4 in [1]_.

    ``r = R cos φ / (1 + (e/D) sin φ cos φ)``.

    Parameters
    ----------
    ski_radius : array_like
        Sidecut radius R [m].
    edging_angle : array_like
        Edging angle φ [rad].
    edge_penetration : array_like
        Howe's e [m]: how much deeper the loaded edge penetrates at the waist than
        at shovel and tail, normal to the running surface.
    side_cut : array_like
        Side cut D [m].
    """
    phi = np.asarray(edging_angle)
    e = np.asarray(edge_penetration)
    return np.asarray(ski_radius) * np.cos(phi) / (1.0 + (e / side_cut) * np.sin(phi) * np.cos(phi))


def fit_circle(x: ArrayLike, y: ArrayLike, *, iterations: int = 20) -> tuple[float, float, float]:
    """Least-squares circle through the points ``(x, y)``.

    The algebraic (Kåsa) fit seeds a Gauss–Newton minimisation of the geometric
    distances ``sum (|p - c| - r)²``.

    Returns
    -------
    (xc, yc, r) : tuple of float
        Centre [m] and radius [m]. ``r`` is ``inf`` for (numerically) collinear points
        and NaN for non-finite input.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.size < 3:
        raise ValueError("fit_circle needs at least 3 points")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        return float("nan"), float("nan"), float("nan")
    # Centre the data for conditioning.
    x0, y0 = x.mean(), y.mean()
    u, v = x - x0, y - y0
    n = float(u.size)
    scale = max(np.ptp(u), np.ptp(v), 1e-300)
    A = np.column_stack([u, v, np.ones_like(u)])
    b = u**2 + v**2
    sol, *_ = np.linalg.lstsq(A, b, rcond=None)
    uc, vc = sol[0] / 2.0, sol[1] / 2.0
    r2 = sol[2] + uc**2 + vc**2
    if not np.isfinite(r2) or r2 <= 0 or np.sqrt(r2) > 1e8 * scale:
        return float("nan"), float("nan"), float("inf")
    r = np.sqrt(r2)
    for _ in range(iterations):
        du, dv = u - uc, v - vc
        dist = np.hypot(du, dv)
        ca, cb = du / dist, dv / dist  # the Jacobian of (|p - c| - r) is -(ca, cb, 1)
        res = dist - r
        # Gauss–Newton on the 3x3 normal equations, formed from dot products
        saa, sab, sbb = ca @ ca, ca @ cb, cb @ cb
        sa, sb = ca.sum(), cb.sum()
        JTJ = np.array([[saa, sab, sa], [sab, sbb, sb], [sa, sb, n]])
        rhs = np.array([ca @ res, cb @ res, res.sum()])
        try:  # the step solves JTJ s = -J^T res = (ca, cb, 1) . res
            step = np.linalg.solve(JTJ, rhs)
        except np.linalg.LinAlgError:
            break
        if not np.all(np.isfinite(step)):
            break
        uc, vc, r = uc + step[0], vc + step[1], r + step[2]
        if np.max(np.abs(step)) < 1e-10 * max(r, 1.0):
            break
    return float(uc + x0), float(vc + y0), float(abs(r))
