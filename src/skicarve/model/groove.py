"""The carved groove: a snow law that remembers the stations ahead (issue 15, item 1).

Under the paper's linear law (Eq. 6 in [1]_) every station of the ski presses fresh
snow, and a station that sinks in less than the one ahead of it is pushed back
up by the same spring. In a carved turn that is not what happens: the shovel cuts a
groove, the rest of the ski runs in it, and compacted snow does not spring back.
The Innsbruck group's sledge experiments ([2]_) found that with a hypoplastic
contact, in which the compaction stays, the afterbody keeps nearly the depth of the
most loaded part, and Federolf et al. ([3]_) that the rear of the ski interacts with
the groove formed by the front.

The law
-------
Let ``s`` be the distance across the running surface from the loaded edge (``s = y
+ w`` for ``φ(0) ≥ 0``, ``s = w - y`` otherwise; ``0 ≤ s ≤ 2 w(x)``; in schuss the
lines of constant y instead, below). In pure
carving the ski turns about the centre of the circle its edge lies on, so every
point of the running surface follows the circle of the points at the same ``s``
ahead of it (toward the shovel, ``x' > x``). The snow under ``(x, s)`` has
therefore already been compacted to the *groove floor*

.. math:: g(x, s) = \\max_{x' > x} e(x', s),

the deepest penetration of the stations ahead on the same track (``g`` may be
negative: that track has not touched yet). The pressure is

.. math:: p = \\max\\bigl(0,\\; k e - (k_u - k)\\,(g - e)^+\\bigr),

that is ``p = k e`` on loading beyond the floor (``e ≥ g``: the compaction law,
the paper's Eq. 6), and on unloading ``p = k g - k_u (g - e)`` down to zero, with
the unloading stiffness ``k_u ≥ k``. Two limits check it: ``k_u = k`` is the
linear law exactly (unloading along the loading line: elastic snow), and ``k_u =
∞`` is snow that does not spring back at all: ``p = k e`` where ``e ≥ g``, 0 below
(:class:`skicarve.analyses.groove_newton.GrooveLimitNewton`). Wherever ``e`` at a point is at
least the penetration of every station ahead on its track (in particular
everywhere if ``e`` grows monotonically from the shovel toward the tail), ``g ≤
e`` and the law *is* the linear law, exactly.

Tracks from the loaded edge, not lines of constant y. Issue 15 writes the
floor with ``e(x', y)``; on a ski with sidecut the lines of constant ``y`` are not
the tracks. In a steady carve the ski turns about the centre of the circle its
loaded edge lies on, so a point of the base at the distance ``s`` across the base
from that edge runs on the circle of radius ``r + s cos φ`` (projected onto the
snow): the waist's edge runs in the shovel's edge track, which in ski coordinates
lies ``S/2 - W/2`` farther out, and a line of constant ``y`` would put the waist's
edge in fresh snow inside the shovel's groove. Tracks of constant ``s`` are exact for
constant ``φ``. They neglect the change of ``cos φ`` along the ski (torsion): the
point ahead that set the floor of track ``s`` really lies on the track ``s cos φ(x) /
cos φ(x')``, which moves the floor by about ``e tan φ Δφ`` at the inner end of the
contact and not at all at the edge; on ski A (1200 N, groove law) the torsion over
the contact is Δφ ≤ 0.9° at 45° and ≤ 1.8° at 70° edging, i.e. at most 1.6 % and
8.6 % of the local depth at the inner end of the contact, where the pressure is
smallest. (The same small-angle step as Eq. 7, which measures e normal to the base.)

In schuss, lines of constant y. At edging 0 (``φ(0) = 0`` given, or the edging free
and ``Mx = 0``: :func:`straight_running`) the ski does not turn: it runs straight
(the paper's schuss), and every point of the base follows the line of constant ``y``
through it. There the floor is the issue's literal ``g(x, y) = max_{x' > x} e(x',
y)``, over the stations ahead that reach ``y`` (``|y| ≤ w(x')``): the tail, wider than
the waist, runs beside the waist's groove in snow only the shovel has compacted. The
solvers take the tracks ``s = w_max + σ y`` then (:func:`track_layout`: a section of
half width ``w`` covers ``[w_max - w, w_max + w]``, :func:`track_centre`), on n
evenly spaced tracks symmetric about the axis, so that the law does not depend on
which edge is called loaded and the solution is left/right symmetric: ``Mx = 0`` and
``φ = 0`` to round-off (counted from one edge, as in a carve, ski A at 1200 N got Mx
= -1.0 N m on ``medium``). The switch is at edging 0 exactly: at any edging the carve's
tracks from the loaded edge hold, and ``±φ`` are mirror images of each other.

How it is solved
----------------
The floor is non-local along ``x``: ``g`` at a station depends on every station
ahead through an ``argmax``. :mod:`skicarve.analyses.groove` solves the full law
by a damped *semismooth Newton* method: the residual is the FE residual with the
floor of the iterate itself, and the Jacobian is the banded local one (floor
frozen) plus ``∂R/∂g · ∂g/∂u``, in which the floor on track ``j`` under Gauss point
``i`` moves with the Gauss point ``k*(i, j)`` ahead that attains the maximum. Only
points on the unloading branch contribute. Their argmax is most often a point just
ahead (kept in a wider band) or the deepest station of the track (a few points: a
low-rank term, solved by the Woodbury identity). The start is the linear law's
default start (the ski conforming to its sidecut) up to ``k_u = 10 k``, else the
linear law's solution (:func:`skicarve.analyses.groove.solve_groove`). The
alternative, an outer fixed point on the floor around the existing local FE solve
(``scheme="fixed-point"``), converges to the same solution
but only linearly, with a contraction of 0.85–0.95 per outer step on the built-in
skis (23 to more than 60 outer steps), because the afterbody resting on the floor
feeds a change of the floor almost fully back into the forebody; it is kept as the
second solver the tests compare with.

The width integral for a given floor. ``g`` is the upper envelope of the lines
``e(x', s)`` (linear in ``s`` at each ``x'``), a piecewise linear function of
``s``. It is sampled on a fixed grid of tracks ``s_j`` (:func:`track_grid`,
graded toward the loaded edge, where contact is narrowest) and interpolated
linearly in between. With that floor the integrand of each track interval is
piecewise linear with known kinks (where ``e = g`` and where ``p = 0``), so
:func:`floor_line_reaction` integrates it exactly (Simpson's rule on every linear
piece) and its derivatives with respect to ``a`` and ``t`` need no boundary
terms (``p`` is continuous): ``∂p/∂e = k`` on loading, ``k_u`` on unloading.
The only width error is the interpolation of the floor between tracks, which
``tests/test_groove.py`` measures by refining the grid.

Along ``x`` the FE solver takes the floor at a Gauss point as the maximum over the
floor points ahead of it, the Gauss points and the geometry's stations (where the
piecewise linear width and camber put corners into the penetration;
:class:`skicarve.analyses.groove_laws.FloorPoints`), an approximation of the maximum
over the continuum that the mesh-convergence test measures (:func:`running_floor` is
the maximum over the points it is given).

References
----------
.. [1] P. Kaps, M. Mössner, W. Nachbauer, R. Stenberg, "Pressure distribution
   under a ski during carved turns", Science and Skiing II, 2001.
.. [2] M. Mössner, D. Heinrich, K. Schindelwig, P. Kaps, P. Lugner, H.-B.
   Schmiedmayer, H. Schretter, W. Nachbauer, sledge experiments on hypoplastic
   against elastic ski–snow contact (see ``../shared/VALIDATION.md``).
.. [3] P. Federolf, M. Roos, A. Lüthi, J. Dual, "Finite element simulation of the
   ski–snow interaction of an alpine ski in a carved turn", Sports Engineering 12
   (2010) 123–133.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import cast

import numpy as np

from .._errors import InputError, check_finite_range
from .constants import DEFAULT_SNOW_STIFFNESS
from .shear import check_shear_strength
from .snow import K_RANGE, LineReaction, SnowLaw, linear_line_reaction

#: Default unloading stiffness, as a multiple of k (a skicarve choice: no measured
#: unloading stiffness of groomed snow was found; 10 k makes the snow give back a
#: tenth of the penetration it gives on loading).
DEFAULT_UNLOADING_RATIO = 10.0
#: Largest accepted k_u / k.
MAX_UNLOADING_RATIO = 1.0e6
#: Default number of tracks across the widest section (:func:`track_grid`).
DEFAULT_TRACKS = 41
#: Floor of a track no station ahead has touched or reaches [m]: below every
#: penetration of the model (the validity limit is 0.1 m of depth).
NO_FLOOR = -1.0


@dataclass(frozen=True)
class GrooveSnow(SnowLaw):
    """Snow that remembers the groove cut by the stations ahead (module docstring).

    ``p = max(0, k e - (k_u - k)(g - e)⁺)`` with the groove floor ``g(x, s)`` the
    deepest penetration of the stations ahead on the same track. The solvers solve
    it through :func:`skicarve.analyses.groove.solve_groove` (``equilibrium`` and
    ``carved_turn`` dispatch there); the methods of this class evaluate it for
    fresh snow (no floor), where it is the linear law.

    Parameters
    ----------
    k : float
        Stiffness of the compaction (loading) branch [N/m³], within 1e5 to 1e10.
    unloading_stiffness : float, optional
        k_u [N/m³], at least k and at most 1e6 k, or ``inf``; default 10 k. ``k_u = k``
        is the linear law; ``inf`` is snow that does not spring back (the limit law ``p
        = k e`` where ``e >= g``, 0 below the floor; in schuss, where it is set-valued, the
        limit of the finite law; FE only, not multiple shooting).
    yield_pressure : float, optional
        p_y [Pa] for the carve-or-skid check, as for :class:`LinearSnow`.
    n_tracks : int
        Tracks across the widest section on which the floor is sampled (9 to 401).
    shear_strength : float, optional
        Failure shear stress S_f [Pa] for the lateral (shear) criterion, as for
        :class:`LinearSnow`.

    Examples
    --------
    >>> import skicarve as sc
    >>> from skicarve.model.groove import GrooveSnow
    >>> snow = GrooveSnow(k=1e8, unloading_stiffness=1e9)
    >>> snow.unloading_ratio
    10.0
    """

    k: float = DEFAULT_SNOW_STIFFNESS
    unloading_stiffness: float | None = None
    yield_pressure: float | None = None
    n_tracks: int = DEFAULT_TRACKS
    shear_strength: float | None = None

    def __post_init__(self):
        k = check_finite_range("k", self.k, *K_RANGE, "N/m³")
        object.__setattr__(self, "k", k)
        ku = self.unloading_stiffness
        if ku is None:
            ku = DEFAULT_UNLOADING_RATIO * k
        try:
            ku = float(ku)
        except (TypeError, ValueError):
            raise InputError(
                "unloading_stiffness",
                f"expected a number in [k, {MAX_UNLOADING_RATIO:g} k] N/m³ or inf, "
                f"got {self.unloading_stiffness!r}",
            ) from None
        if ku == math.inf:  # no spring-back: the limit law (analyses.groove.solve_groove)
            object.__setattr__(self, "unloading_stiffness", ku)
        elif not math.isfinite(ku) or not k <= ku <= MAX_UNLOADING_RATIO * k:
            raise InputError(
                "unloading_stiffness",
                f"expected a value in [k, {MAX_UNLOADING_RATIO:g} k] = "
                f"[{k:g}, {MAX_UNLOADING_RATIO * k:g}] N/m³ or inf, got {ku:g}",
            )
        else:
            object.__setattr__(self, "unloading_stiffness", ku)
        if self.yield_pressure is not None:
            object.__setattr__(
                self,
                "yield_pressure",
                check_finite_range("yield_pressure", self.yield_pressure, 0.0, 1e9, "Pa", lo_open=True),
            )
        n = self.n_tracks
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 9 <= n <= 401:
            raise InputError("n_tracks", f"expected an integer in [9, 401], got {n!r}")
        object.__setattr__(self, "n_tracks", int(n))
        if self.shear_strength is not None:
            object.__setattr__(self, "shear_strength", check_shear_strength(self.shear_strength))

    @property
    def ku(self) -> float:
        """The unloading stiffness k_u [N/m³] (``unloading_stiffness`` after validation)."""
        return cast(float, self.unloading_stiffness)

    @property
    def unloading_ratio(self) -> float:
        """k_u / k [-]."""
        return self.ku / self.k

    def pressure(self, penetration):
        """Pressure [Pa] of fresh snow (no groove): ``k max(e, 0)``."""
        return self.k * np.maximum(np.asarray(penetration, float), 0.0)

    def line_reaction(self, a, t, w) -> LineReaction:
        """Line resultants in fresh snow (no groove): the linear law's."""
        return linear_line_reaction(self.k, a, t, w)

    def groove_pressure(self, penetration, floor):
        """Pressure [Pa] at the penetration e [m] under the groove floor g [m]."""
        return groove_pressure(self.k, self.ku, penetration, floor)


def groove_pressure(k: float, ku: float, e, g):
    """``max(0, k e - (k_u - k)(g - e)⁺)`` [Pa] for penetrations e and floors g [m]
    (``k_u = inf``: ``k e⁺`` where ``e >= g``, 0 below the floor)."""
    e = np.asarray(e, float)
    if math.isinf(ku):
        return np.where(e >= np.asarray(g, float), k * np.maximum(e, 0.0), 0.0)
    return np.maximum(0.0, k * e - (ku - k) * np.maximum(np.asarray(g, float) - e, 0.0))


def track_grid(w_max: float, n: int = DEFAULT_TRACKS) -> np.ndarray:
    """Tracks ``s_j`` [m] from the loaded edge (0) to ``2 w_max``, graded toward the edge,
    where the contact of an edged ski is narrowest: ``s = 2 w_max (ξ + 3 ξ²)/4`` for n
    evenly spaced ξ in [0, 1] (the first interval is about a quarter of the even one,
    the last about 1.75 times)."""
    xi = np.linspace(0.0, 1.0, n)
    return 2.0 * w_max * (0.25 * xi + 0.75 * xi * xi)


def straight_running(phi0, Mx) -> bool:
    """Whether the ski runs straight (schuss: the edging 0 given, or with the edging free
    the edging moment 0), so that its tracks are the lines of constant y (module
    docstring), not the carve's tracks from the loaded edge."""
    if phi0 is not None:
        return float(phi0) == 0.0
    return Mx is not None and float(Mx) == 0.0


def track_layout(w_max: float, n: int = DEFAULT_TRACKS, straight: bool = False) -> tuple[np.ndarray, float]:
    """The tracks ``s_j`` [m] and their centre ``wc`` [m] (:func:`track_centre`).

    In a carve (``straight=False``) the tracks run from the loaded edge of every section
    (``wc = 0``) on the grid :func:`track_grid`, graded toward that edge. In schuss
    (``straight=True``) they are the lines of constant ``y``: ``s = w_max + σ y`` on every
    section (``wc = w_max``), on n evenly spaced tracks symmetric about the ski's axis, so
    that the law is the same for ``σ = ±1`` and left/right symmetric.

    Examples
    --------
    >>> from skicarve.model.groove import track_layout
    >>> s, wc = track_layout(0.05, 5, straight=True)
    >>> [round(float(v), 4) for v in s], wc
    ([0.0, 0.025, 0.05, 0.075, 0.1], 0.05)
    """
    s, wc = _track_layout(float(w_max), int(n), bool(straight))
    return s.copy(), wc  # (a copy: the caller may write into it; the cache's stays)


@functools.lru_cache(maxsize=64)
def _track_layout(w_max: float, n: int, straight: bool) -> tuple[np.ndarray, float]:
    """:func:`track_layout`, built once per ``(w_max, n, straight)`` (every groove
    equilibrium asks for its tracks two to three times; built, they cost about as much as
    the rest of the set-up of a solve)."""
    if not straight:
        return track_grid(w_max, n), 0.0
    eta = np.linspace(-1.0, 1.0, n)
    eta = 0.5 * (eta - eta[::-1])  # exactly antisymmetric
    s = w_max + w_max * eta
    s[0], s[-1] = 0.0, 2.0 * w_max
    return s, float(w_max)


def track_centre(w, wc: float = 0.0):
    """The track coordinate [m] of a section's centre line ``y = 0``: ``max(w, wc)``.

    A section of half width w covers the tracks ``[y_c - w, y_c + w]``, the track of the
    point y being ``s = y_c + σ y``: with ``wc = 0`` that is ``s = w + σ y``, the distance
    from the loaded edge ``y = -σ w`` (the carve); with ``wc = w_max`` it is ``s = w_max +
    σ y``, a line of constant y whatever the section's width (the schuss).
    """
    return np.maximum(np.asarray(w, float), wc)


def edge_line(a, t, w, sigma: float, wc: float = 0.0):
    """``(E, T)`` of ``e(s) = E - T s`` [m, -]: the penetration across a section as a
    line in the track coordinate s (``sigma = ±1``: the loaded edge is at ``y = -sigma
    w``; ``wc``: :func:`track_centre`; ``wc = 0``: s is the distance from the loaded
    edge)."""
    t = np.asarray(t, float)
    return sigma * t * track_centre(w, wc) - np.asarray(a, float), sigma * t


def section_penetrations(a, t, w, sigma: float, s, wc: float = 0.0):
    """Penetration [m] of every section (1-D a, t, w) on every track ``s`` (2-D result);
    tracks beside the section (outside ``[y_c - w, y_c + w]``, :func:`track_centre`) get
    :data:`NO_FLOOR`."""
    E, T = edge_line(a, t, w, sigma, wc)
    e = E[:, None] - T[:, None] * s[None, :]
    w = np.asarray(w, float)[:, None]
    yc = track_centre(w, wc)
    lim = (yc + w) * (1 + 1e-12)
    on = (s[None, :] <= lim) & (s[None, :] >= (yc - w) - 1e-12 * lim)
    return np.where(on, e, NO_FLOOR)


def running_floor(e_tracks: np.ndarray) -> np.ndarray:
    """Groove floor of each section: the maximum of ``e_tracks`` over the sections after
    it (rows sorted by x, from the tail to the tip), :data:`NO_FLOOR` for the last."""
    n = e_tracks.shape[0]
    g = np.full_like(e_tracks, NO_FLOOR)
    if n > 1:
        g[:-1] = np.maximum.accumulate(e_tracks[::-1], axis=0)[::-1][1:]
    return g


@dataclass(frozen=True)
class FloorReaction:
    """:class:`LineReaction` fields plus what the post-processing needs of a section."""

    reaction: LineReaction
    p_max: np.ndarray  #: largest pressure over the section [Pa]
    width_above: np.ndarray | None  #: width where p > level [m] (None without a level)
    df_dg: np.ndarray | None = None  #: ∂f3/∂g_j at the track nodes (n, m) [N/m²]
    dm_dg: np.ndarray | None = None  #: ∂m3/∂g_j at the track nodes (n, m) [N/m]


def floor_line_reaction(
    k: float,
    ku: float,
    a,
    t,
    w,
    sigma: float,
    s: np.ndarray,
    floor: np.ndarray,
    level: float | None = None,
    floor_derivative: bool = False,
    wc: float = 0.0,
) -> FloorReaction:
    """Exact line resultants of the groove law under a given floor (module docstring).

    Parameters
    ----------
    k, ku : float
        Loading and unloading stiffness [N/m³].
    a, t, w : ndarray, shape (n,)
        ``h + c`` [m], ``tan φ`` and the half width [m] of n sections.
    sigma : {1, -1}
        Side of the loaded edge (``y = -sigma w``).
    s : ndarray, shape (m,)
        Tracks [m] (increasing from 0, covering the widest section).
    floor : ndarray, shape (n, m)
        Floor g [m] of each section on each track; linear in between.
    level : float, optional
        Also return the width [m] where ``p > level`` (the yield check).
    floor_derivative : bool
        Also return the derivatives of f3 and m3 with respect to the floor values at the
        track nodes (``∂p/∂g = -(k_u - k)`` on the unloading branch where p > 0, times
        the hat function of the node), for the Newton method on the full law.
    wc : float
        Centre of the tracks (:func:`track_centre`): 0 in a carve (s from the loaded
        edge), ``w_max`` in schuss (s = w_max + σ y).
    """
    a = np.asarray(a, float)
    t = np.asarray(t, float)
    w = np.asarray(w, float)
    n = floor.shape[0]
    pc = _pieces(k, ku, a, t, w, sigma, s, floor, wc)
    if pc is None:
        z = np.zeros(n)
        zero = LineReaction(z, z.copy(), z.copy(), z.copy(), z.copy(), z.copy(), z.copy())
        dg = np.zeros_like(floor) if floor_derivative else None
        return FloorReaction(
            zero, z.copy(), None if level is None else z.copy(), dg, None if dg is None else dg.copy()
        )
    sec = pc.sec
    # the sub-piece where p > 0 (p is linear on a piece), integrated by Simpson's rule
    q0, q1 = _positive(pc.L0, pc.L1, pc.P0, pc.P1, 0.0)
    qm = 0.5 * (q0 + q1)
    Lq0, Lqm, Lq1 = pc.L_at(q0), pc.L_at(qm), pc.L_at(q1)
    wv = track_centre(w[sec], wc)[:, None]
    y0, ym, y1 = sigma * (q0 - wv), sigma * (qm - wv), sigma * (q1 - wv)
    h6 = (q1 - q0) / 6.0

    def acc(v):
        return np.bincount(sec, weights=v.sum(axis=1), minlength=n)

    c = pc.c
    length = q1 - q0
    J0 = acc(c * length)
    J1 = acc(c * h6 * (y0 + 4.0 * ym + y1))
    J2 = acc(c * h6 * (y0 * y0 + 4.0 * ym * ym + y1 * y1))
    reaction = LineReaction(
        acc(h6 * (Lq0 + 4.0 * Lqm + Lq1)),
        acc(h6 * (Lq0 * y0 + 4.0 * Lqm * ym + Lq1 * y1)),
        -J0,
        -J1,
        -J1,
        -J2,
        acc(length),
    )
    pmax = np.zeros(n)
    np.maximum.at(pmax, sec, np.max(np.maximum(np.maximum(pc.L0, pc.L1), 0.0), axis=1))
    above = None
    if level is not None:
        r0, r1 = _positive(pc.L0, pc.L1, pc.P0, pc.P1, level)
        above = acc(r1 - r0)
    dfg = dmg = None
    if floor_derivative:
        dfg, dmg = _floor_derivatives(pc, s, floor.shape, (q0, qm, q1), (y0, ym, y1), h6)
    return FloorReaction(reaction, pmax, above, dfg, dmg)


def _positive(lo_val, hi_val, lo_q, hi_q, lev):
    """The sub-interval of ``[lo_q, hi_q]`` where the linear function with the values
    lo_val, hi_val at its ends exceeds lev (empty: both ends at lo_q)."""
    a0, a1 = lo_val - lev, hi_val - lev
    with np.errstate(divide="ignore", invalid="ignore"):
        zc = lo_q + (hi_q - lo_q) * a0 / (a0 - a1)
    p0, p1 = a0 > 0, a1 > 0
    q0 = np.where(p0, lo_q, np.where(p1, zc, lo_q))
    q1 = np.where(p1, hi_q, np.where(p0, zc, lo_q))
    return q0, np.maximum(q1, q0)


@dataclass
class _Pieces:
    """The linear pieces of the pressure across the sections (:func:`_pieces`): two per
    track interval, split where ``e = g``; rows are the active intervals, columns the
    two pieces."""

    sec: np.ndarray  #: section of each active interval
    jj: np.ndarray  #: its track interval
    P0: np.ndarray  #: the pieces' ends [m] (rows, 2)
    P1: np.ndarray
    c: np.ndarray  #: ∂p/∂e on each piece: k (loading) or k_u (unloading)
    cg: np.ndarray  #: -∂p/∂g on each piece: 0 or k_u - k
    L0: np.ndarray  #: the law's (unclipped) pressure at the pieces' ends [Pa]
    L1: np.ndarray
    E: np.ndarray  #: e = E - T s on the interval's section, (rows, 1)
    T: np.ndarray
    S0: np.ndarray  #: the interval's start [m] and floor there, slope of the floor
    G0: np.ndarray
    dG: np.ndarray

    def L_at(self, q):
        """The law's pressure ``c e - cg g`` [Pa] at the points q of each piece."""
        return self.c * (self.E - self.T * q) - self.cg * (self.G0 + self.dG * (q - self.S0))


def _pieces(k, ku, a, t, w, sigma, s, floor, wc=0.0) -> _Pieces | None:
    """The track intervals of every section where the snow can push (``p <= k e``, so
    ``e > 0`` somewhere), each split at ``e = g`` into a loading and an unloading piece,
    with the floor clipped to the section ``[y_c - w, y_c + w]`` (a node beside it gets
    the floor's value at the section's edge); None when no section touches."""
    E, T = edge_line(a, t, w, sigma, wc)
    yc = track_centre(w, wc)[:, None]
    lo, hi = yc - w[:, None], yc + w[:, None]
    S = np.minimum(np.maximum(s[None, :], lo), hi)  # nodes clipped to the section: (n, m)
    ds = np.diff(s)
    lam = np.clip((S[:, 1:] - s[None, :-1]) / ds[None, :], 0.0, 1.0)
    Gc = np.empty_like(floor)
    Gc[:, 0] = floor[:, 0]
    Gc[:, 1:] = floor[:, :-1] + lam * (floor[:, 1:] - floor[:, :-1])
    before = S[:, :-1] > s[None, :-1]  # a node before the section's first point lo
    if np.any(before):
        lb = np.clip((S[:, :-1] - s[None, :-1]) / ds[None, :], 0.0, 1.0)
        inside = floor[:, :-1] + lb * (floor[:, 1:] - floor[:, :-1])
        Gc[:, :-1] = np.where(before, inside, Gc[:, :-1])
    en = E[:, None] - T[:, None] * S
    act = (np.maximum(en[:, :-1], en[:, 1:]) > 0.0) & (S[:, 1:] > S[:, :-1])
    sec, jj = np.nonzero(act)
    if sec.size == 0:
        return None
    S0, S1 = S[sec, jj], S[sec, jj + 1]
    G0, G1 = Gc[sec, jj], Gc[sec, jj + 1]
    d0 = G0 - en[sec, jj]
    d1 = G1 - en[sec, jj + 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        cross = (d0 > 0) != (d1 > 0)
        sm = np.where(cross, S0 + (S1 - S0) * d0 / (d0 - d1), S1)
    sm = np.clip(sm, S0, S1)
    dG = ((G1 - G0) / (S1 - S0))[:, None]
    P0 = np.stack([S0, sm], axis=-1)
    P1 = np.stack([sm, S1], axis=-1)
    Ex, Tx, Sa, Ga = E[sec][:, None], T[sec][:, None], S0[:, None], G0[:, None]
    qm = 0.5 * (P0 + P1)
    unload = (Ga + dG * (qm - Sa)) - (Ex - Tx * qm) > 0.0  # branch of each piece
    if math.isinf(ku):  # no spring-back: nothing pushes below the floor
        c, cg = np.where(unload, 0.0, k), np.zeros(unload.shape)
    else:
        c = np.where(unload, ku, k)
        cg = np.where(unload, ku - k, 0.0)
    pc = _Pieces(sec, jj, P0, P1, c, cg, P0, P1, Ex, Tx, Sa, Ga, dG)
    pc.L0, pc.L1 = pc.L_at(P0), pc.L_at(P1)
    return pc


def _floor_derivatives(pc: _Pieces, s, shape, qs, ys, h6):
    """∂f3/∂g_j and ∂m3/∂g_j at the track nodes, (n, m): ``∂p/∂g = -cg`` on the
    positive sub-pieces ``qs = (q0, qm, q1)`` (lever ``ys``), times the hat functions of
    the interval's two nodes, by the same Simpson rule."""
    n, nt = shape
    q0, qm, q1 = qs
    y0, ym, y1 = ys
    jj = pc.jj
    ds = np.diff(s)
    sl, sr, dsv = s[jj][:, None], s[jj + 1][:, None], ds[jj][:, None]
    hl0, hlm, hl1 = (sr - q0) / dsv, (sr - qm) / dsv, (sr - q1) / dsv
    hr0, hrm, hr1 = (q0 - sl) / dsv, (qm - sl) / dsv, (q1 - sl) / dsv
    g6 = -pc.cg * h6
    fl = (g6 * (hl0 + 4.0 * hlm + hl1)).sum(axis=1)
    fr = (g6 * (hr0 + 4.0 * hrm + hr1)).sum(axis=1)
    ml = (g6 * (hl0 * y0 + 4.0 * hlm * ym + hl1 * y1)).sum(axis=1)
    mr = (g6 * (hr0 * y0 + 4.0 * hrm * ym + hr1 * y1)).sum(axis=1)
    flat = pc.sec * nt + jj
    size = n * nt
    dfg = (np.bincount(flat, fl, size) + np.bincount(flat + 1, fr, size)).reshape(n, nt)
    dmg = (np.bincount(flat, ml, size) + np.bincount(flat + 1, mr, size)).reshape(n, nt)
    return dfg, dmg
