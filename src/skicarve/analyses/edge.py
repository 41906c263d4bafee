"""The loaded edge of a solved equilibrium (docs/model.md §6): its penetration, its
projection on the snow and the least-squares circle through its contact (the turn
radius); split out of :mod:`skicarve.analyses.postprocess` (issue 13), which re-exports it.

References
----------
.. [1] P. Kaps, M. Mössner, W. Nachbauer, R. Stenberg, "Pressure distribution
   under a ski during carved turns", Science and Skiing II, 2001.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..solvers.backend import Backend, fit_circle, kernels
from ..solvers.discretisation import Discretisation


@dataclass(frozen=True, eq=False, slots=True)
class EdgeGeometry:
    """The loaded edge of a solution (:func:`edge_geometry`), SI units.

    On the x grid (shape (nx,)): ``h``, ``phi``, ``psi`` (h'), ``a = h + c``,
    ``t = tan φ``, ``w`` (half width), ``e_edge`` (penetration of the loaded edge),
    ``Y`` (its projection on the snow), ``y_e`` (its y, ±w). At all post points (the
    grid x, then the post Gauss points), for :func:`postprocess`: the ``*_all`` fields
    and ``pen_max_all``, the deepest penetration of each section. Scalars: ``phi_b``
    (φ at the binding [rad]), ``turn_radius`` [m] (None without edging or contact) and
    ``depth``, the deepest point below the snow surface [m].
    """

    h: np.ndarray
    phi: np.ndarray
    psi: np.ndarray
    a: np.ndarray
    t: np.ndarray
    w: np.ndarray
    e_edge: np.ndarray
    Y: np.ndarray
    y_e: np.ndarray
    phi_b: float
    turn_radius: float | None
    depth: float
    h_all: np.ndarray
    phi_all: np.ndarray
    a_all: np.ndarray
    t_all: np.ndarray
    cos_all: np.ndarray
    pen_max_all: np.ndarray


def edge_geometry(disc: Discretisation, u: np.ndarray, *, backend: Backend = "auto") -> EdgeGeometry:
    """The loaded edge on the grid: penetration, projection Y, turn radius, and the
    depth below the snow surface (docs/model.md §6), without the rest of the post-processing,
    and the fields at all post points that :func:`postprocess` goes on with: by the
    compiled kernel (:mod:`skicarve.solvers._kernels.status`) where it runs, the same to
    round-off (its turn radius is that of :func:`trial_edge`)."""
    kern = kernels(backend)
    if kern is not None:
        return _edge_geometry_compiled(disc, u, kern)
    x = disc.x
    nx = x.size
    h_all, phi_all, psi = disc.fields(u)
    w_all = disc.sec_all["half_width"]
    a_all = h_all + disc.sec_all["camber"]
    t_all = np.tan(phi_all)
    cos_all = np.cos(phi_all)
    phi, a, t, w = phi_all[:nx], a_all[:nx], t_all[:nx], w_all[:nx]
    phi_b = float(phi[disc.i0])
    y_e = _edge_y(phi_b, w)
    e_edge = -(a + t * y_e)
    Y = y_e * cos_all[:nx] - a * np.sin(phi)
    radius = _edge_radius(x, e_edge, Y, backend) if abs(phi_b) > 1e-12 else None
    pen_max_all = -a_all + np.abs(t_all) * w_all  # deepest penetration of each section
    depth = float(np.max(pen_max_all * cos_all))
    fields = (h_all, phi_all, a_all, t_all, cos_all, pen_max_all)
    return _geometry(disc, fields, (psi, e_edge, Y), phi_b, radius, depth)


def _edge_geometry_compiled(disc: Discretisation, u: np.ndarray, kern) -> EdgeGeometry:
    """:func:`edge_geometry` by the kernel ``status.edge_arrays`` (one pass over the post
    points; ``tan φ`` as ``sin φ / cos φ``)."""
    nx = disc.x.size
    w_all = disc.sec_all["half_width"]
    out = np.empty((6, w_all.size))
    grid = np.empty((3, nx))
    phi_b, radius, depth = kern.edge_arrays(*_kernel_args(disc, u), out, grid)
    r = None if math.isnan(radius) else float(radius)
    return _geometry(disc, tuple(out), tuple(grid), float(phi_b), r, float(depth))


def _edge_y(phi_b: float, w: np.ndarray) -> np.ndarray:
    """y of the loaded edge [m] at the half widths ``w``: ``-w`` where φ at the binding is
    ≥ 0, else ``+w``."""
    return (-1.0 if phi_b >= 0 else 1.0) * w


def _geometry(
    disc: Discretisation,
    fields: tuple[np.ndarray, ...],
    grid: tuple[np.ndarray, ...],
    phi_b: float,
    radius: float | None,
    depth: float,
) -> EdgeGeometry:
    """The :class:`EdgeGeometry` of ``fields`` at all post points (h, φ, a, tan φ, cos φ and
    the deepest penetration), ``grid`` on the x grid (ψ, e_edge, Y) and the scalars: the
    grid's fields are the first ``nx`` post points'."""
    nx = disc.x.size
    h_all, phi_all, a_all, t_all, cos_all, pen_max_all = fields
    psi, e_edge, Y = grid
    w = disc.sec_all["half_width"][:nx]
    return EdgeGeometry(
        h=h_all[:nx],
        phi=phi_all[:nx],
        psi=psi,
        a=a_all[:nx],
        t=t_all[:nx],
        w=w,
        e_edge=e_edge,
        Y=Y,
        y_e=_edge_y(phi_b, w),
        phi_b=phi_b,
        turn_radius=radius,
        depth=depth,
        h_all=h_all,
        phi_all=phi_all,
        a_all=a_all,
        t_all=t_all,
        cos_all=cos_all,
        pen_max_all=pen_max_all,
    )


def trial_edge(disc: Discretisation, u: np.ndarray, kern) -> tuple[float | None, float]:
    """``(turn_radius, depth)`` of :func:`edge_geometry` by the compiled kernel ``kern``
    (:mod:`skicarve.solvers._kernels.edge`), in one pass without the other fields: what a
    trial of the turn-radius search reads (the same operations, but ``tan φ`` as
    ``sin φ / cos φ``: equal to round-off)."""
    xp = disc.post.xg.ravel()
    if not xp.flags.writeable:  # (the kernel is compiled for the writable mesh array)
        xp = xp.copy()
    _, radius, depth = kern.trial_edge(*_kernel_args(disc, u, xp))
    return (None if math.isnan(radius) else float(radius)), float(depth)


def _kernel_args(disc: Discretisation, u: np.ndarray, *post_x: np.ndarray) -> tuple:
    """The arguments of the edge kernels ``status.edge_arrays`` and ``edge.trial_edge``
    but their outputs: the grid operator (CSR), the dofs, the grid's x [m], ``post_x``
    (trial_edge's post Gauss points), the number of grid and post points, the camber and
    half width there [m], the binding's node, the fit's unit and iterations."""
    op = disc._grid_operator
    sec = disc.sec_all
    u = np.ascontiguousarray(u, dtype=float)
    nall = disc.x.size + disc.post.xg.size
    camber, w = sec["camber"], sec["half_width"]
    return (
        op.data,
        op.indices,
        op.indptr,
        u,
        disc.x,
        *post_x,
        nall,
        camber,
        w,
        disc.i0,
        _FIT_UNIT,
        _FIT_ITERATIONS,
    )


def _edge_radius(x: np.ndarray, e_edge: np.ndarray, Y: np.ndarray, backend: Backend = "auto") -> float | None:
    """Radius [m] of the least-squares circle through the contact of the projected loaded
    edge (docs/model.md §6), or None when it touches too little or the fit has no circle."""
    xs = _edge_fit_points(x, e_edge)
    if xs is None:
        return None
    _, _, rr = fit_circle(xs, np.interp(xs, x, Y), backend=backend)
    return float(rr) if np.isfinite(rr) else None


def _stretches(x: np.ndarray, v: np.ndarray) -> list[tuple[float, float]]:
    """Intervals of x where v > 0, with the ends linearly interpolated."""
    pos = v > 0
    change = np.flatnonzero(pos[1:] != pos[:-1])  # v changes sign between change and change + 1
    if change.size == 0:
        return [(float(x[0]), float(x[-1]))] if pos[0] else []
    i, j = change, change + 1
    xc = (x[i] + (x[j] - x[i]) * v[i] / (v[i] - v[j])).tolist()
    ends = ([float(x[0])] if pos[0] else []) + xc + ([float(x[-1])] if pos[-1] else [])
    return list(zip(ends[0::2], ends[1::2], strict=True))


#: Points of the circle fit, spread evenly over the loaded edge's contact.
N_FIT_POINTS = 201
_FIT_UNIT = np.linspace(0.0, 1.0, N_FIT_POINTS)
#: Gauss-Newton iterations of the compiled circle fit (those of ``fit_circle``'s default).
_FIT_ITERATIONS = 20


def _edge_fit_points(x: np.ndarray, e_edge: np.ndarray) -> np.ndarray | None:
    """Evenly spaced x [m] over the contact stretches of the loaded edge (docs/model.md §6).

    The stretch ends are interpolated where ``e_edge = 0``, so the fitted circle,
    and with it the turn radius, depends continuously on the solution; fitting
    through the grid points in contact instead makes ``r`` jump whenever a grid
    point enters the contact, which stalls the turn-radius root search. None if
    the edge touches over less than four grid spacings.
    """
    st = _stretches(x, e_edge)
    lengths = [hi - lo for lo, hi in st]
    total = sum(lengths)
    if total < 4.0 * (x[-1] - x[0]) / (x.size - 1):
        return None
    if len(st) == 1:
        return st[0][0] + total * _FIT_UNIT
    s = total * _FIT_UNIT
    starts = np.concatenate([[0.0], np.cumsum(lengths)[:-1]])
    k = np.clip(np.searchsorted(starts, s, side="right") - 1, 0, len(st) - 1)
    lo = np.array([a for a, _ in st])
    return lo[k] + (s - starts[k])
