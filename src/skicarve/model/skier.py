"""The skier as a point mass on a plane slope: forces, the equations of motion and the
skid law of the dynamic simulation (:func:`skicarve.simulate`).

Coordinates on the slope plane (inclined by α): ``X`` across the slope (horizontal),
``Y`` down the fall line. The direction of motion is the angle χ of the velocity below
the horizontal ``X`` axis: 0 a traverse towards +X, 90° the fall line, 180° a traverse
towards −X. In a turn of sign ``s`` (+1 while χ grows, −1 while it falls) the turn's own
traverse angle is the paper's β (Eq. 10 of [1]_): ``β = χ`` for s = +1 and
``β = 180° − χ`` for s = −1; gravity pulls towards the turn's centre with
``m g sin α cos β``.

The snow acts on the ski (and through the massless ski on the skier) with

* the normal force ``N = m g cos α`` (no motion normal to the plane, Eq. 10 of [1]_);
* the lateral force ``L`` towards the turn's centre, normal to the ski's axis;
* the friction ``F_f = μ T`` along the ski's axis, against its motion, with
  ``T = sqrt(N² + L²)`` the force the skier presses the ski with (the paper's
  ``Fz = T``, Eq. 13 of [1]_). Friction proportional to the total load rather than to
  ``m g cos α`` is what makes carving turns slower than gliding in the fall line in
  Komissarov's theory [2]_;
* air drag ``D = ½ ρ c_d A v²`` against the velocity, the drag area ``c_d A`` and μ
  being the two parameters Kaps, Nachbauer & Mössner fitted to timed straight runs and
  traverses of a skier modelled as a particle [3]_.

The ski's axis leads the velocity by the skid angle δ (positive into the turn). With
``u`` the unit velocity and ``c`` the unit normal towards the turn's centre the
equations of motion (:func:`point_mass_rates`) are::

    m dv/dt     = m g sin α sin χ − D − F_f cos δ − L sin δ
    m v dξ/dt   = m g sin α cos β − F_f sin δ + L cos δ        (ξ = s χ, turning angle)
    dδ/dt       = v cos δ κ − dξ/dt                            (ski axis follows its arc)
    dX/dt = v cos χ,   dY/dt = v sin χ

where κ is the curvature the loaded ski carves (its equilibrium, Section 3 of [1]_).
The powers dissipated are friction ``F_f v cos δ``, drag ``D v`` and skidding
(scraping) ``L v sin δ``; with them ``m g sin α dY/dt = d(½ m v²)/dt + P_f + P_d + P_s``
holds identically.

**Carving and skidding (the skid law, our assumption).** The snow holds (the ski
carves, δ = 0 and the path's curvature is κ) while the lateral force the path needs,
``L = m v² κ − m g sin α cos β``, is within what the snow can hold, ``|L| ≤ L_hold``.
When it is not, the edge slides sideways and the snow, sheared at its capacity, pushes
with ``L = ±L_hold`` (a rigid-plastic, Coulomb-like law, :func:`skid_lateral_force`)
while the ski's axis keeps following its own arc; the skid ends when δ returns to 0.
This is in the spirit of the Innsbruck group's consecutive-turn simulation [4]_ (a
shear force from the snow's strength limits the lateral force; strong skidding when the
centrifugal force exceeds it), not their law.

References
----------
.. [1] P. Kaps, M. Mössner, W. Nachbauer, R. Stenberg, "Pressure distribution under a
   ski during carved turns", Science and Skiing II, 2001.
.. [2] S. S. Komissarov, "Modelling of carving turns in alpine skiing",
   arXiv:1812.02539 (2018/2019).
.. [3] P. Kaps, W. Nachbauer, M. Mössner, "Determination of kinetic friction and drag
   area in alpine skiing", Ski Trauma and Skiing Safety 10, ASTM STP 1266 (1996).
.. [4] M. Mössner, D. Heinrich, P. Kaps, H. Schretter, W. Nachbauer, "Computer
   simulation of consecutive ski turns", Journal of ASTM International 5(8), 2008.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from .._errors import InputError, check_finite_range
from .constants import GRAVITY

#: The skier masses [kg] every skicarve function accepts, (0, 300] (the paper's skier: 80).
SKIER_MASS_RANGE = (0.0, 300.0)
#: The slopes [deg] every skicarve function accepts, [0, 60] (a steep black run is ~35°).
SLOPE_RANGE_DEG = (0.0, 60.0)

#: Density of air [kg/m³] at 0 °C and 1013 hPa (a ski area at 1500 m has about 1.05).
AIR_DENSITY = 1.29


@dataclass(frozen=True)
class Skier:
    """The skier as a point mass (the particle of Kaps, Nachbauer & Mössner 1996).

    Attributes
    ----------
    mass : float
        m [kg], in (0, 300] (the paper's skier: 80 kg).
    drag_area : float
        c_d A [m²], in [0, 2]: about 0.2 in a tuck, 0.5–0.7 standing upright
        (**[choice]**: typical values of the literature's range; Kaps, Nachbauer &
        Mössner 1996 fitted it to timed runs, their numbers were not read here).
        Default 0.5.
    friction : float
        Kinetic friction coefficient μ of the ski on snow, in [0, 1]. Default 0.05
        (**[choice]**, the order of what particle-model fits to timed runs report).
    air_density : float
        ρ [kg/m³], in (0, 2]. Default :data:`AIR_DENSITY`.

    Examples
    --------
    >>> from skicarve.model.skier import Skier
    >>> Skier(mass=80).drag_area
    0.5
    """

    mass: float = 80.0
    drag_area: float = 0.5
    friction: float = 0.05
    air_density: float = AIR_DENSITY

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "mass", check_finite_range("mass", self.mass, *SKIER_MASS_RANGE, "kg", lo_open=True))
        set_(self, "drag_area", check_finite_range("drag_area", self.drag_area, 0.0, 2.0, "m²"))
        set_(self, "friction", check_finite_range("friction", self.friction, 0.0, 1.0, ""))
        set_(
            self,
            "air_density",
            check_finite_range("air_density", self.air_density, 0.0, 2.0, "kg/m³", lo_open=True),
        )


def drag_force(speed, drag_area: float, air_density: float = AIR_DENSITY):
    """Air drag ``D = ½ ρ c_d A v²`` [N] against the velocity.

    Parameters
    ----------
    speed : array_like
        v [m/s].
    drag_area : float
        c_d A [m²].
    air_density : float
        ρ [kg/m³].
    """
    return 0.5 * air_density * drag_area * speed * speed


def friction_force(friction: float, total_force):
    """Snow friction ``F_f = μ T`` [N] along the ski's axis; ``T = sqrt(N² + L²)`` [N] is
    the load on the ski (the paper's ``Fz = T``)."""
    return friction * total_force


def fall_line_terminal_speed(skier: Skier, slope: float) -> float:
    """Terminal speed [m/s] of straight running in the fall line, closed form.

    ``m dv/dt = m g (sin α − μ cos α) − ½ ρ c_d A v²`` levels off at
    ``v_t = sqrt(2 m g (sin α − μ cos α) / (ρ c_d A))`` (the straight-running equation
    of Kaps, Nachbauer & Mössner 1996). ``slope`` α [rad]. Infinite without drag, and 0
    where friction holds the skier (``tan α ≤ μ``).

    Examples
    --------
    >>> import math
    >>> from skicarve.model.skier import Skier, fall_line_terminal_speed
    >>> round(fall_line_terminal_speed(Skier(80, 0.5, 0.05), math.radians(20)), 2)
    26.79
    """
    drive = GRAVITY * (math.sin(slope) - skier.friction * math.cos(slope))
    if drive <= 0.0:
        return 0.0
    if skier.drag_area == 0.0:
        return math.inf
    return math.sqrt(2.0 * skier.mass * drive / (skier.air_density * skier.drag_area))


def fall_line_speed(skier: Skier, slope: float, v0: float, t):
    """Speed [m/s] at time t [s] of straight running in the fall line from v0 [m/s],
    closed form: ``v = v_t tanh(t/τ + artanh(v0/v_t))`` with ``τ = v_t / a``,
    ``a = g (sin α − μ cos α) > 0`` (below v_t; drag > 0)."""
    import numpy as np

    a = GRAVITY * (math.sin(slope) - skier.friction * math.cos(slope))
    vt = fall_line_terminal_speed(skier, slope)
    if a <= 0.0 or not math.isfinite(vt) or v0 >= vt:
        raise InputError("slope", "fall_line_speed: needs sin α > μ cos α, drag > 0 and v0 below v_t")
    return vt * np.tanh(np.asarray(t, float) * a / vt + math.atanh(v0 / vt))


def required_lateral_force(mass: float, speed: float, curvature: float, slope: float, cos_beta: float):
    """Lateral force [N] a path of curvature κ [1/m] needs towards the turn's centre,
    ``L = m v² κ − m g sin α cos β`` (Eq. 10 of [1]_, with κ = 1/r)."""
    return mass * speed * speed * curvature - mass * GRAVITY * math.sin(slope) * cos_beta


def skid_lateral_force(hold: float, slip_sign: float) -> float:
    """The skid law: while the edge slides sideways the snow pushes at its capacity,
    ``L = sign(δ) L_hold`` [N] (rigid-plastic; our assumption, see the module)."""
    return math.copysign(hold, slip_sign)


class Rates(NamedTuple):
    """The right-hand side of :func:`point_mass_rates` and the powers dissipated."""

    dv: float  #: dv/dt [m/s²]
    dxi: float  #: dξ/dt [rad/s], the turning rate of the velocity in the turn's sense
    ddelta: float  #: dδ/dt [rad/s]
    p_friction: float  #: F_f v cos δ [W]
    p_drag: float  #: D v [W]
    p_skid: float  #: L v sin δ [W]


def point_mass_rates(
    skier: Skier,
    slope: float,
    speed: float,
    chi: float,
    cos_beta: float,
    skid: float,
    curvature: float,
    lateral: float,
    total: float,
) -> Rates:
    """The equations of motion of the module docstring, for one state.

    Parameters
    ----------
    skier : Skier
    slope : float
        α [rad].
    speed, chi : float
        v [m/s] and the direction of motion χ [rad].
    cos_beta : float
        cos β of the turn's traverse angle (``s cos χ``).
    skid : float
        Skid angle δ [rad] (0 while carving).
    curvature : float
        κ [1/m] the loaded ski carves (≥ 0, in the turn's sense).
    lateral : float
        L [N], towards the turn's centre.
    total : float
        T [N], the load on the ski (friction μ T).
    """
    m = skier.mass
    g_along = GRAVITY * math.sin(slope)
    D = drag_force(speed, skier.drag_area, skier.air_density)
    Ff = friction_force(skier.friction, total)
    cd, sd = math.cos(skid), math.sin(skid)
    dv = g_along * math.sin(chi) - (D + Ff * cd + lateral * sd) / m
    dxi = (m * g_along * cos_beta - Ff * sd + lateral * cd) / (m * speed)
    ddelta = speed * cd * curvature - dxi
    return Rates(dv, dxi, ddelta, Ff * speed * cd, D * speed, lateral * speed * sd)
