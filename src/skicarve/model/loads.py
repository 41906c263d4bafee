"""Line loads on the ski: the skier in the boot region and the dead load.

Sign conventions (docs/model.md §3): the line force f [N/m] is positive in +z (up,
normal to the running surface); the line torque m [N m/m] is about +x.

References
----------
.. [1] P. Kaps, M. Mössner, W. Nachbauer, R. Stenberg, "Pressure distribution
   under a ski during carved turns", Science and Skiing II, 2001.
"""

from __future__ import annotations

import numpy as np

from .constants import DEFAULT_BOOT_HALF_LENGTH, GRAVITY


def boot_hat(x, b: float = DEFAULT_BOOT_HALF_LENGTH):
    """Unit hat ``s(x) = (1 - |x|/b)/b`` on ``|x| <= b`` [1/m], so that ``∫ s dx = 1``.

    This is the **[choice]** of docs/model.md §3 for the paper's "piecewise linear"
    boot-region loading [1]_.
    """
    x = np.asarray(x, float)
    return np.maximum(1.0 - np.abs(x) / b, 0.0) / b


def boot_moment_shape(x, b: float = DEFAULT_BOOT_HALF_LENGTH):
    """Shape ``g(x) = 6 x s(x) / b²`` [1/m²] with ``∫ g = 0`` and ``∫ x g = 1``."""
    x = np.asarray(x, float)
    return 6.0 * x * boot_hat(x, b) / b**2


def skier_line_force(x, Fz: float, My: float = 0.0, b: float = DEFAULT_BOOT_HALF_LENGTH):
    """Skier line force ``f1 = -Fz s(x) - My g(x)`` [N/m].

    Parameters
    ----------
    x : array_like
        Positions [m] along the ski.
    Fz : float
        Normal force [N] of the skier on the ski (positive pushes the ski down).
    My : float
        Transversal torque [N m]; positive is forward lean and loads the shovel.
    b : float
        Boot-region half-length [m].
    """
    return -Fz * boot_hat(x, b) - My * boot_moment_shape(x, b)


def skier_line_torque(x, Mx: float, b: float = DEFAULT_BOOT_HALF_LENGTH):
    """Skier line torque ``m1 = Mx s(x)`` [N m/m]; positive Mx edges onto ``y < 0``."""
    return Mx * boot_hat(x, b)


def dead_load(line_density, edging_angle):
    """Dead load of the ski, ``f2 = -ρ g cos φ`` [N/m] (Section 2 of [1]_).

    Parameters
    ----------
    line_density : array_like
        ρ [kg/m].
    edging_angle : array_like
        φ [rad].
    """
    return -np.asarray(line_density) * GRAVITY * np.cos(edging_angle)
