"""A ski from the numbers a ski catalogue gives (:func:`catalogue_ski`, also
:meth:`skicarve.Ski.from_catalogue`).

The planform is a circular arc between the waist and each widest point (front and
rear arcs of their own radius, so tip and tail widths are honoured), Eq. 1 and 2 of
[1]_ tie the side cut, the sidecut radius and the contact length together, and the
stiffness, thickness and camber follow simple shapes along the ski. Each step is a
function of its own: :func:`stations`, :func:`half_width`, :func:`camber`,
:func:`flexural_stiffness`, :func:`thickness`.

References
----------
.. [1] P. Kaps, M. Mössner, W. Nachbauer, R. Stenberg, "Pressure distribution
   under a ski during carved turns", Science and Skiing II, 2001.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._errors import InputError, check_finite_range
from . import geometry
from .ski import Ski

#: Named flex shapes for :func:`catalogue_ski` (``flex=``): EI_max [N m²], EI_end_ratio,
#: EI_plate_half_length [m] and EI_decay_exponent. These are our choices, placed around the
#: reconstructed skis of the paper study (EI max 630-760 N m², ends 23-50 N m²) and the
#: default catalogue ski (600 N m²); they are a starting point, not measured skis.
FLEX_SHAPES: dict[str, dict[str, float]] = {
    "soft": {"EI_max": 400.0, "EI_end_ratio": 0.05, "EI_plate_half_length": 0.15, "EI_decay_exponent": 2.0},
    "medium": {"EI_max": 600.0, "EI_end_ratio": 0.06, "EI_plate_half_length": 0.20, "EI_decay_exponent": 1.5},
    "stiff": {"EI_max": 850.0, "EI_end_ratio": 0.07, "EI_plate_half_length": 0.22, "EI_decay_exponent": 1.2},
    "race": {"EI_max": 1100.0, "EI_end_ratio": 0.08, "EI_plate_half_length": 0.25, "EI_decay_exponent": 1.0},
}


#: The shortest contact length L (between the widest points) of a catalogue ski as a share
#: of its length: tip and tail together at most as long as the stretch between them. Real
#: skis have 0.85-0.9 (the paper's skis A and B 0.88, the default ski 0.90), short
#: skiboards about 0.65; below a half the ski would be mostly overhang.
MIN_CONTACT_SHARE = 0.5


def sidecut_radius_range(length: float, side_cut: float) -> tuple[float, float]:
    """The sidecut radii R [m] a catalogue ski of ``length`` [m] and side cut D [m] can
    have: ``L = sqrt(8 D R)`` (Eq. 1, 2) from :data:`MIN_CONTACT_SHARE` of the length
    (included) up to the length (excluded).

    >>> lo, hi = sidecut_radius_range(1.76, 0.0195)  # the default widths 110/66/100 mm
    >>> print(f"{lo:.2f} to {hi:.2f} m")
    4.96 to 19.86 m
    """
    return (MIN_CONTACT_SHARE * length) ** 2 / (8.0 * side_cut), length**2 / (8.0 * side_cut)


@dataclass(frozen=True)
class Layout:
    """Where the parts of a catalogue ski lie along x [m] (origin at the mounting point):
    the tail end, the widest points at tail and shovel (the contact points), the tip end,
    the waist (``mount_offset``) and the contact length L."""

    x_tail: float
    x_tail_contact: float
    x_shovel_contact: float
    x_tip: float
    x_waist: float
    contact_length: float


def layout(
    length: float,
    waist_width: float,
    tip_width: float,
    tail_width: float,
    sidecut_radius: float,
    mount_offset: float = 0.0,
) -> Layout:
    """The contact length ``L = sqrt(8 D R)`` (Eq. 1 and 2) and the ends: the tail gets a
    third and the shovel two thirds of ``length - L``.

    ``L`` must be shorter than the ski (room for tip and tail) and at least
    :data:`MIN_CONTACT_SHARE` of its length, so the sidecut radius must lie in
    :func:`sidecut_radius_range`."""
    S, W, T = float(tip_width), float(waist_width), float(tail_width)
    if not (W < S and W < T):
        raise InputError("waist_width", f"must be below tip and tail widths, got W={W}, S={S}, T={T} m")
    D = float(geometry.sidecut_depth(W, S, T))
    if not np.isfinite(sidecut_radius) or sidecut_radius <= 0:
        raise InputError("sidecut_radius", f"must be > 0 m, got {sidecut_radius}")
    lo, hi = sidecut_radius_range(length, D)
    if not lo <= sidecut_radius < hi:
        raise InputError(
            "sidecut_radius",
            f"expected {lo:.3g} to {hi:.3g} m for a {length:g} m ski with a side cut D of {1e3 * D:.3g} mm "
            f"(the contact length sqrt(8 D R) from {MIN_CONTACT_SHARE:g} of the length up to the length), "
            f"got {sidecut_radius:g}",
        )
    L = float(np.sqrt(8.0 * D * sidecut_radius))
    ext = length - L
    x_t_c, x_s_c = mount_offset - L / 2.0, mount_offset + L / 2.0
    return Layout(x_t_c - ext / 3.0, x_t_c, x_s_c, x_s_c + 2.0 * ext / 3.0, mount_offset, L)


def stations(lay: Layout, n_stations: int) -> np.ndarray:
    """``n_stations`` evenly from tail to tip, plus the contact points, the waist and 0."""
    x = np.linspace(lay.x_tail, lay.x_tip, int(n_stations))
    return np.unique(np.concatenate([x, [lay.x_tail_contact, lay.x_shovel_contact, lay.x_waist, 0.0]]))


def half_width(
    x: np.ndarray, lay: Layout, tip_width: float, waist_width: float, tail_width: float
) -> np.ndarray:
    """w [m]: circular arcs from the waist to the widest points, then a quarter ellipse
    falling to 60 % (tip) and 85 % (tail) of the widest value at the ends."""
    S, W, T = float(tip_width), float(waist_width), float(tail_width)
    u = x - lay.x_waist
    w = np.empty_like(x)
    half = lay.contact_length / 2.0
    for width, mask in ((S, u >= 0), (T, u < 0)):
        dw = (width - W) / 2.0
        rad = (half**2 + dw**2) / (2.0 * dw)
        uu = np.minimum(np.abs(u[mask]), half)
        w[mask] = W / 2.0 + rad - np.sqrt(rad**2 - uu**2)
    tip = u > half
    s = (u[tip] - half) / (lay.x_tip - lay.x_shovel_contact)
    w[tip] = S / 2.0 * (1.0 - 0.4 * (1.0 - np.sqrt(np.clip(1.0 - s**2, 0, 1))))
    tail = u < -half
    s = (-half - u[tail]) / (lay.x_tail_contact - lay.x_tail)
    w[tail] = T / 2.0 * (1.0 - 0.15 * (1.0 - np.sqrt(np.clip(1.0 - s**2, 0, 1))))
    return w


def camber(x: np.ndarray, lay: Layout, camber_height: float, tip_rise: float, tail_rise: float) -> np.ndarray:
    """c [m]: a parabolic arch of ``camber_height`` between the contact points, and
    parabolic rises to ``tip_rise`` and ``tail_rise`` beyond them."""
    u = x - lay.x_waist
    half = lay.contact_length / 2.0
    tip, tail = u > half, u < -half
    c = camber_height * np.clip(1.0 - (u / half) ** 2, 0.0, None)
    c[tip] = tip_rise * ((u[tip] - half) / (lay.x_tip - lay.x_shovel_contact)) ** 2
    c[tail] = tail_rise * ((-half - u[tail]) / (lay.x_tail_contact - lay.x_tail)) ** 2
    return c


def flexural_stiffness(
    x: np.ndarray,
    lay: Layout,
    EI_max: float,
    EI_end_ratio: float,
    EI_plate_half_length: float,
    EI_decay_exponent: float,
) -> np.ndarray:
    """EI [N m²]: ``EI_max`` on the plateau under the binding plate, falling as
    ``(1 - s)^p`` to ``EI_end_ratio EI_max`` at the ends (s the normalised distance from
    the plateau)."""
    dist = np.abs(x)
    reach = np.where(x >= 0, lay.x_tip, -lay.x_tail) - EI_plate_half_length
    sn = np.clip((dist - EI_plate_half_length) / reach, 0.0, 1.0)
    shape = (1.0 - sn) ** EI_decay_exponent
    return EI_max * (EI_end_ratio + (1.0 - EI_end_ratio) * shape)


def stiffness_from_points(x: np.ndarray, points, field: str = "EI") -> np.ndarray:
    """A stiffness [N m²] along the stations ``x`` [m] through a few measured points.

    ``points`` is a sequence of ``(x_i, value_i)`` pairs (x_i in m from the mounting
    point, at least two, distinct). Between the points the profile is the monotone
    piecewise-cubic Hermite interpolant (PCHIP, Fritsch & Carlson 1980): it passes through
    every point and never overshoots them, so it stays positive; beyond the first and
    last point it is constant.

    Examples
    --------
    >>> x = np.linspace(-0.6, 1.0, 5)
    >>> stiffness_from_points(x, [(-0.5, 100.0), (0.0, 600.0), (0.8, 80.0)]).round(1)
    array([100. , 502.5, 581.2, 348.6,  80. ])
    """
    from scipy.interpolate import PchipInterpolator

    try:
        pts = np.array([(float(a), float(b)) for a, b in points], dtype=float)
    except (TypeError, ValueError):
        raise InputError(field, "expected (x [m], value [N m²]) pairs") from None
    if pts.shape[0] < 2:
        raise InputError(field, f"give at least 2 points, got {pts.shape[0]}")
    if not np.all(np.isfinite(pts)):
        raise InputError(field, "the points must be finite numbers")
    if np.any(pts[:, 1] <= 0):
        raise InputError(field, f"values must be > 0 N m², got min {pts[:, 1].min():g}")
    pts = pts[np.argsort(pts[:, 0])]
    if np.any(np.diff(pts[:, 0]) <= 0):
        raise InputError(field, "the points' positions x must be distinct")
    xc = np.clip(np.asarray(x, float), pts[0, 0], pts[-1, 0])
    return np.asarray(PchipInterpolator(pts[:, 0], pts[:, 1])(xc), dtype=float)


def thickness(x: np.ndarray, lay: Layout, thickness_max: float, thickness_end: float) -> np.ndarray:
    """d [m]: a linear taper from ``thickness_max`` at the binding to ``thickness_end``."""
    d_reach = np.where(x >= 0, lay.x_tip, -lay.x_tail)
    return thickness_max - (thickness_max - thickness_end) * np.abs(x) / d_reach


def catalogue_ski(
    *,
    length: float = 1.70,
    tip_width: float = 0.110,
    waist_width: float = 0.066,
    tail_width: float = 0.100,
    sidecut_radius: float = 15.0,
    camber_height: float = 0.004,
    tip_rise: float = 0.030,
    tail_rise: float = 0.012,
    EI_max: float = 600.0,
    EI_end_ratio: float = 0.06,
    EI_plate_half_length: float = 0.20,
    EI_decay_exponent: float = 1.5,
    GJ_ratio: float = 1.2,
    mass: float = 2.5,
    thickness_max: float = 0.022,
    thickness_end: float = 0.007,
    mount_offset: float = 0.0,
    n_stations: int = 121,
    name: str = "catalogue ski",
    EI_points=None,
    GJ_points=None,
    flex: str | None = None,
    notes: str = "",
    cls: type[Ski] = Ski,
) -> Ski:
    """Build a ski from the numbers a ski catalogue gives.

    Parameters
    ----------
    length : float
        Projected length l [m].
    tip_width, waist_width, tail_width : float
        Full widths S, W, T [m].
    sidecut_radius : float
        Sidecut radius R [m] (Eq. 2); with D from Eq. 1 it fixes the contact
        length ``L = sqrt(8 D R)``, which must fit in ``length``.
    camber_height : float
        Height [m] of the camber arch at the waist above the contact points.
    tip_rise, tail_rise : float
        Rise [m] of the running surface at the tip and tail ends above the
        contact points.
    EI_max : float
        Maximum flexural stiffness [N m²] (in the binding region).
    EI_end_ratio : float
        EI at the ski ends as a fraction of ``EI_max``.
    EI_plate_half_length : float
        Half-length [m] of the stiff plateau under the binding plate.
    EI_decay_exponent : float
        Shape of the decay from the plateau to the ends: the stiffness falls as
        ``(1 - s)^p`` with s the normalised distance from the plateau; larger p
        gives softer ends.
    GJ_ratio : float
        GJ / EI (the paper uses 1.2).
    mass : float
        Mass [kg] of one ski with plate and binding, spread ∝ ``2 w d``.
    thickness_max, thickness_end : float
        Thickness [m] at the binding and at the ends (a linear taper).
    mount_offset : float
        Position [m] of the waist relative to the mounting point (positive:
        waist ahead of the boot centre).
    n_stations : int
        Number of stations.
    name : str
        The ski's name.
    EI_points : sequence of (x, EI) pairs, optional
        Measured EI [N m²] at a few positions x [m] (from the mounting point): the
        profile through them (:func:`stiffness_from_points`) replaces the shape of
        ``EI_max`` ... ``EI_decay_exponent``; the points inside the ski become
        stations, so the file keeps them exactly.
    GJ_points : sequence of (x, GJ) pairs, optional
        The same for GJ; without it ``GJ = GJ_ratio EI``.
    flex : str, optional
        A named flex shape of :data:`FLEX_SHAPES` ("soft", "medium", "stiff", "race"):
        its four EI numbers replace the defaults (an explicit argument still wins only
        when ``flex`` is None; do not combine the two).
    notes : str
        Free text kept in the ski file.
    cls : type
        The class to build (``Ski`` or a subclass).

    Notes
    -----
    The planform is a circular arc between the waist and each widest point
    (front and rear arcs of their own radius, so tip and tail widths are
    honoured); beyond the widest points the width falls along a quarter
    ellipse to 60 % (tip) and 85 % (tail) of the widest value.  The tail end
    gets a third and the shovel two thirds of ``length - L``.

    Examples
    --------
    >>> ski = catalogue_ski(length=1.65, sidecut_radius=14.0)
    >>> round(ski.length, 3)
    1.65
    """
    if flex is not None:
        if flex not in FLEX_SHAPES:
            raise InputError("flex", f"expected one of {', '.join(FLEX_SHAPES)}, got {flex!r}")
        f = FLEX_SHAPES[flex]
        EI_max, EI_end_ratio = f["EI_max"], f["EI_end_ratio"]
        EI_plate_half_length, EI_decay_exponent = f["EI_plate_half_length"], f["EI_decay_exponent"]
    GJ_ratio = check_finite_range("GJ_ratio", GJ_ratio, 0.0, 100.0, "", lo_open=True)
    lay = layout(length, waist_width, tip_width, tail_width, sidecut_radius, mount_offset)
    x = stations(lay, n_stations)
    for pts in (EI_points, GJ_points):  # the measured points become stations, so they are kept exactly
        if pts is not None:
            xp = np.array([float(p[0]) for p in pts if np.isfinite(float(p[0]))])
            x = np.unique(np.concatenate([x, xp[(xp > lay.x_tail) & (xp < lay.x_tip)]]))
    if EI_points is not None:
        EI = stiffness_from_points(x, EI_points, "EI_points")
    else:
        EI = flexural_stiffness(x, lay, EI_max, EI_end_ratio, EI_plate_half_length, EI_decay_exponent)
    GJ = GJ_ratio * EI if GJ_points is None else stiffness_from_points(x, GJ_points, "GJ_points")
    return cls.from_mass(
        x=x,
        half_width=half_width(x, lay, tip_width, waist_width, tail_width),
        camber=camber(x, lay, camber_height, tip_rise, tail_rise),
        EI=EI,
        GJ=GJ,
        mass=mass,
        thickness=thickness(x, lay, thickness_max, thickness_end),
        name=name,
        notes=notes,
    )


def describe(ski: Ski) -> dict[str, float | int]:
    """The catalogue numbers of any ski, read back from its stations (SI units).

    Lengths, widths, side cut and sidecut radius are :meth:`Ski.summary`'s; the camber
    height is the highest point of the running surface between the contact points above
    the chord through them, and the tip and tail rises are the heights of the ends above
    the contact points; ``balance_point_m`` is the centre of mass (from the mounting
    point) and ``swing_weight_kgm2`` the moment of inertia ∫ ρ (x - x_cm)² dx about it,
    for a yaw rotation of the ski alone; ``stations`` is the number of stations (an int).

    Examples
    --------
    >>> ski = catalogue_ski(length=1.75, sidecut_radius=17.0, camber_height=0.005)
    >>> d = describe(ski)
    >>> print(f"R = {d['sidecut_radius_m']:.2f} m, camber {d['camber_height_m'] * 1e3:.2f} mm")
    R = 17.00 m, camber 5.00 mm
    """
    x, c = ski.x, ski.camber
    xt, xs = ski.x_tail_contact, ski.x_shovel_contact
    ct, cs = float(ski.interp("camber", xt)), float(ski.interp("camber", xs))
    inside = (x >= xt) & (x <= xs)
    chord = ct + (cs - ct) * (x[inside] - xt) / (xs - xt)
    rho = ski.line_density
    m = ski.mass
    x_cm = float(np.trapezoid(rho * x, x) / m)
    out = dict(ski.summary())
    out.update(
        camber_height_m=float(np.max(c[inside] - chord)),
        tip_rise_m=float(c[-1] - cs),
        tail_rise_m=float(c[0] - ct),
        GJ_max_Nm2=float(ski.GJ.max()),
        GJ_mean_Nm2=float(np.trapezoid(ski.GJ, x) / ski.length),
        GJ_EI_ratio_mean=float(np.trapezoid(ski.GJ / ski.EI, x) / ski.length),
        balance_point_m=x_cm,
        swing_weight_kgm2=float(np.trapezoid(rho * (x - x_cm) ** 2, x)),
        stations=int(x.size),
    )
    return out
