"""The groove law as the FE assembly and the post-processing see it (issue 15).

:class:`GaussFloorSnow` is the local law with a frozen floor at the FE Gauss points
(one outer step of the fixed point, and the numpy path of the semismooth Newton);
:class:`PostGrooveSnow` is the converged law at the post-processing points, so that the
pressure field, edge pressure, yield check and global balance are those the solver
balanced. The floor of a point is the maximum over the floor points strictly ahead of
it (:class:`FloorPoints`: the FE Gauss points and the ski's geometry stations, the
corners of the interpolated geometry; :class:`_FloorTable`). The solvers are in
:mod:`skicarve.analyses.groove`.
"""

from __future__ import annotations

import functools
import math
import weakref
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..model.groove import (
    NO_FLOOR,
    FloorReaction,
    GrooveSnow,
    floor_line_reaction,
    groove_pressure,
    section_penetrations,
    track_centre,
)
from ..model.snow import LinearSnow, LineReaction, SnowLaw
from ..solvers.backend import Backend, groove_kernels, kernels

#: Local dofs (h, h' of both nodes) of an element's Hermite functions; φ: + 2.
_H_OFF = np.array([0, 1, 4, 5])


@dataclass(frozen=True)
class FloorPoints:
    """The points over which the floor's maximum along x runs, sorted by x: the FE Gauss
    points and the stations of the ski's geometry strictly inside the mesh.

    Width and camber are linear between the stations, so every station is a corner of
    the penetration ``e(x, s)`` along x (the deflection is C¹), and a maximum of ``e``
    over a stretch of the ski is either at a smooth point or at a station. The Gauss
    points alone miss a corner maximum by an error of first order in the distance of the
    nearest Gauss point, which does not shrink monotonically with the mesh (on ski A the
    shovel contact station, where the camber has its minimum: the FE groove solution's
    mesh plateau, docs/model.md). Every station is included (which ones can be a corner
    maximum depends on the edging and the track); one that is no maximum costs a row.
    """

    x: np.ndarray  #: (P,) positions [m], sorted
    el: np.ndarray  #: (P,) element of each point (int64)
    N: np.ndarray  #: (P, 4) Hermite values of the element's dofs at the point
    camber: np.ndarray  #: (P,) camber [m]
    half_width: np.ndarray  #: (P,) half width [m]
    gauss: np.ndarray  #: (n_gauss_points,) the row of each Gauss point (flattened) (int64)
    dofs: np.ndarray  #: (P, 4) the h dofs of each point's element (φ: + 2)

    def fields(self, u):
        """``(a, tan φ)`` at the points: ``a = h + c`` [m]."""
        ud = u[self.dofs]
        a = np.einsum("pa,pa->p", self.N, ud) + self.camber
        return a, np.tan(np.einsum("pa,pa->p", self.N, u[self.dofs + 2]))


#: The floor points of the discretisations in use (a discretisation is immutable and
#: cached by :func:`skicarve.solvers.discretisation.discretise`; its points cost as
#: much as two Newton iterations of the groove law, and every equilibrium needs them).
_POINTS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def floor_points(disc) -> FloorPoints:
    """The :class:`FloorPoints` of a discretisation (Gauss points and interior stations),
    built once per discretisation (shared: do not write into its arrays)."""
    pts = _POINTS.get(disc)
    if pts is None:
        pts = _POINTS[disc] = _build_floor_points(disc)
    return pts


def _build_floor_points(disc) -> FloorPoints:
    from ..solvers.mesh import hermite_basis

    sec, arrays = disc.sections, disc.arrays
    mesh = sec.mesh
    ne, ng = mesh.xg.shape
    nodes = mesh.nodes
    xs = np.asarray(arrays.x, float)
    xs = xs[(xs > nodes[0]) & (xs < nodes[-1])]
    xs = xs[~np.isin(xs, mesh.xg)]
    el_s = np.clip(np.searchsorted(nodes, xs, side="right") - 1, 0, ne - 1)
    N_s = hermite_basis((xs - nodes[el_s]) / mesh.le[el_s], mesh.le[el_s])[0].reshape(-1, 4)
    x = np.concatenate([mesh.xg.ravel(), xs])
    el = np.concatenate([np.repeat(np.arange(ne), ng), el_s]).astype(np.int64)
    N = np.concatenate([mesh.N.reshape(-1, 4), N_s])
    c = np.concatenate([sec.camber.ravel(), np.interp(xs, arrays.x, arrays.camber)])
    w = np.concatenate([sec.half_width.ravel(), np.interp(xs, arrays.x, arrays.half_width)])
    order = np.argsort(x, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    el = el[order]
    # (writable arrays: the compiled kernels take them, and a read-only array is another
    # numba type, a second compilation of every kernel)
    return FloorPoints(
        x[order], el, np.ascontiguousarray(N[order]), c[order], w[order],
        rank[: ne * ng].astype(np.int64), 4 * el[:, None] + _H_OFF[None, :],
    )  # fmt: skip


class _FloorTable:
    """The floor of a solved state as a function of x: the maximum over the floor points
    strictly ahead (:class:`FloorPoints`; ``rev[i]`` = max over the points ``>= i``)."""

    def __init__(self, xg: np.ndarray, e_tracks: np.ndarray):
        self.xg = xg
        rev = np.maximum.accumulate(e_tracks[::-1], axis=0)[::-1]
        self.rev = np.vstack([rev, np.full((1, rev.shape[1]), NO_FLOOR)])

    def at(self, x) -> np.ndarray:
        """Floor [m] at the points x on every track, shape (len(x), n_tracks)."""
        i = np.searchsorted(self.xg, np.asarray(x, float), side="right")
        return self.rev[i]


def _sides(sections, u, i0):
    """a, t, w at the Gauss points (flattened, sorted by x) and the loaded-edge side."""
    h, phi = sections.fields_at_gauss(u)
    a = (h + sections.camber).ravel()
    t = np.tan(phi).ravel()
    sigma = 1.0 if u[4 * i0 + 2] >= 0.0 else -1.0
    return a, t, sections.half_width.ravel(), sigma


def floor_table(
    pts: FloorPoints, s: np.ndarray, u, sigma, wc: float = 0.0, backend: Backend = "numpy"
) -> _FloorTable:
    """The :class:`_FloorTable` of the dofs ``u`` over the floor points ``pts`` (tracks
    centred as ``wc`` says: :func:`~skicarve.model.groove.track_centre`; with the compiled
    kernels, :func:`~skicarve.solvers._kernels.groove.floor_table_rows`: the same numbers
    to round-off, a tenth of the time)."""
    from ..solvers.backend import groove_kernels, kernels

    gk = groove_kernels(kernels(backend)) if backend != "numpy" else None
    if gk is None:
        a, t = pts.fields(u)
        return _FloorTable(pts.x, section_penetrations(a, t, pts.half_width, sigma, s, wc))
    table = _FloorTable.__new__(_FloorTable)
    table.xg = pts.x
    table.rev = np.empty((pts.x.size + 1, s.size))
    gk.floor_table_rows(
        np.ascontiguousarray(u, float), pts.el, pts.N, pts.camber, pts.half_width, float(sigma), float(wc), s,
        table.rev,
    )  # fmt: skip
    return table


class GaussFloorSnow(SnowLaw):
    """The groove law with a frozen floor at the FE Gauss points (a local law).

    What the FE Newton solves in one outer step; ``line_reaction`` expects arrays of
    the mesh's Gauss-point shape.
    """

    yield_pressure = None

    def __init__(self, snow: GrooveSnow, s, sigma, floor, shape, floor_derivative=False, wc=0.0):
        self.k = snow.k
        self.ku = snow.ku
        self.s, self.sigma, self.floor, self.shape, self.wc = s, sigma, floor, shape, wc
        self.floor_derivative = floor_derivative
        self.last: FloorReaction | None = None

    def pressure(self, penetration):  # pragma: no cover - not used by the FE assembly
        raise NotImplementedError("GaussFloorSnow is an FE assembly law")

    def line_reaction(self, a, t, w) -> LineReaction:
        a = np.asarray(a, float)
        if a.shape != self.shape:
            raise ValueError(f"GaussFloorSnow: expected arrays of shape {self.shape}, got {a.shape}")
        t = np.broadcast_to(np.asarray(t, float), a.shape)
        w = np.broadcast_to(np.asarray(w, float), a.shape)
        fr = floor_line_reaction(
            self.k,
            self.ku,
            a.ravel(),
            t.ravel(),
            w.ravel(),
            self.sigma,
            self.s,
            self.floor,
            floor_derivative=self.floor_derivative,
            wc=self.wc,
        )
        self.last = fr
        return LineReaction(*(np.reshape(v, self.shape) for v in fr.reaction))


def gauss_point_reactions(
    snow: GrooveSnow, disc, pts: FloorPoints, s, u, sigma, level=None, wc: float = 0.0
) -> FloorReaction:
    """The section reactions of the solved state at the solver's own Gauss points
    (flattened, element by element), under the floor the solver used there."""
    sec = disc.sections
    h, phi = sec.fields_at_gauss(u)
    a, t = pts.fields(u)
    e = section_penetrations(a, t, pts.half_width, sigma, s, wc)
    rev = np.vstack([np.maximum.accumulate(e[::-1], axis=0)[::-1], np.full((1, s.size), NO_FLOOR)])
    g = rev[pts.gauss + 1]  # the maximum over the floor points strictly ahead
    a_g, t_g = (h + sec.camber).ravel(), np.tan(phi).ravel()
    return floor_line_reaction(snow.k, snow.ku, a_g, t_g, sec.half_width.ravel(), sigma, s, g, level, wc=wc)


def interpolate_gauss(mesh, values: np.ndarray, x) -> np.ndarray:
    """Values at the Gauss points of a mesh (flattened, (ne * ng,)) at the points x: in
    each element the polynomial through its Gauss points (exact for degree ng - 1, so
    that a Gauss rule of as many points on a part of the element integrates it to the
    same moments as the solver's rule)."""
    return _interpolate(mesh, _gauss_weights(mesh, x), values)


def _gauss_weights(mesh, x) -> tuple[np.ndarray, np.ndarray]:
    """``(el, L)`` of :func:`interpolate_gauss` at the points x: the element of each
    point and the Lagrange weights (len(x), ng) of its Gauss points there."""
    ne, ng = mesh.xg.shape
    nodes, le = mesh.nodes, mesh.le
    x = np.asarray(x, float)
    el = np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, ne - 1)
    xi = (x - nodes[el]) / le[el]
    xg = (mesh.xg[0] - nodes[0]) / le[0]
    L = np.ones((x.size, ng))
    for i in range(ng):
        for j in range(ng):
            if i != j:
                L[:, i] *= (xi - xg[j]) / (xg[i] - xg[j])
    return el, L


def _interpolate(mesh, weights: tuple[np.ndarray, np.ndarray], values: np.ndarray) -> np.ndarray:
    """:func:`interpolate_gauss` with the weights of :func:`_gauss_weights`."""
    el, L = weights
    ne, ng = mesh.xg.shape
    return np.einsum("pg,pg->p", L, values.reshape(ne, ng)[el])


#: ``(nx, n_all, w_grid)`` of the discretisations in use (:func:`_post_sizes`).
_SIZES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
#: What the post-processing of a groove solution needs of its discretisation alone, by
#: discretisation (:func:`_post_geometry`): the rows of the floor table at all post
#: points, and the tracks and weights of the width field's floor.
_GEOMETRY: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
#: Most entries :func:`_post_geometry` keeps per discretisation.
GEOMETRY_PER_DISC = 8


def _post_sizes(disc) -> tuple[int, int, np.ndarray]:
    """The grid's size, that of all post points (grid and post Gauss points) and the
    half width [m] on the grid (read-only) of ``disc``, looked up once per
    discretisation."""
    out = _SIZES.get(disc)
    if out is None:
        nx = disc.x.size
        out = _SIZES[disc] = (nx, nx + disc.post.xg.size, np.asarray(disc.sec_x["half_width"]))
    return out


def _post_geometry(disc, key: tuple, build: Callable[[], tuple]) -> tuple:
    """``build()``, kept per discretisation under ``key`` (at most
    :data:`GEOMETRY_PER_DISC` entries; a key must name everything ``build`` reads
    besides the discretisation). Shared: do not write into the arrays."""
    by = _GEOMETRY.get(disc)
    if by is None:
        by = _GEOMETRY[disc] = {}
    out = by.get(key)
    if out is None:
        if len(by) >= GEOMETRY_PER_DISC:
            by.clear()
        out = by[key] = build()
    return out


class PostGrooveSnow(SnowLaw):
    """The converged groove law at the post-processing points of a discretisation.

    :func:`skicarve.analyses.postprocess.postprocess` evaluates the law on four sets
    of points, which this law tells apart by the shape of its arguments: all post
    points (grid x then post Gauss points) for the line reaction and the largest
    pressure, the post Gauss points for the yielded width, the grid x for the loaded
    edge's pressure, and the (grid x, width) field. Any other shape is fresh snow.

    ``table`` is the floor (:class:`_FloorTable`), or a function without arguments that
    returns it: then it is built when the post-processing first needs the floor (a
    solve whose fields are never read, such as a turn's trial, or an equilibrium of
    which only the radius is read, does not pay for it).
    """

    def __init__(
        self,
        snow: GrooveSnow,
        disc,
        table: _FloorTable | Callable[[], _FloorTable],
        sigma: float,
        s,
        info,
        backend: Backend = "auto",
        gauss: tuple | None = None,
        wc: float = 0.0,
    ):
        self._backend = backend
        self.law = snow
        # the law the solution satisfies: k_u = inf solved as the finite law's limit has it
        self._solved = getattr(info, "solved_law", None) or snow
        self.k = snow.k
        self.ku = self._solved.ku
        self.yield_pressure = snow.yield_pressure
        self.shear_strength = snow.shear_strength
        self.info = info
        self.s, self.sigma, self.wc = s, sigma, float(wc)
        self._disc = disc
        self.nx, self.n_all, self.w_grid = _post_sizes(disc)
        self._table: _FloorTable | Callable[[], _FloorTable] | None = table
        self._cache: dict = {}
        # k_u = inf: the solver's (points, dofs), whose reactions :attr:`_limit` interpolates
        self._limit_of = gauss if gauss is not None and math.isinf(snow.ku) else None

    @functools.cached_property
    def gk(self):
        """The compiled groove kernels of the backend (None: the numpy code), looked up
        when the post-processing first evaluates the law (as the floor table's, which is
        built then too; a solve whose fields are never read does not look them up)."""
        return groove_kernels(kernels(self._backend))

    def _x_all(self) -> np.ndarray:
        """All post points: the grid x, then the post Gauss points (raveled)."""
        return np.concatenate([np.asarray(self._disc.x), self._disc.post.xg.ravel()])

    @functools.cached_property
    def floor_all(self) -> np.ndarray:
        """The floor [m] at all post points on every track (n_all, n_tracks):
        ``table.at(x_all)``, its rows looked up once per discretisation and table points."""
        table = self._table() if callable(self._table) else self._table
        assert table is not None
        self._table = None  # (the table's rows are not needed any more)
        xg = table.xg
        # (by the points' identity: the entry holds them, so no other array has their id;
        # the FE solve's are the discretisation's floor points, the same every solve)
        kept, rows = _post_geometry(
            self._disc, ("rows", id(xg)), lambda: (xg, np.searchsorted(xg, self._x_all(), side="right"))
        )
        if kept is not xg:  # pragma: no cover - (cannot happen while the entry holds xg)
            rows = np.searchsorted(xg, self._x_all(), side="right")
        return table.rev[rows]

    @functools.cached_property
    def _limit(self) -> LineReaction | None:
        """k_u = inf: :meth:`_limit_reactions`, computed when the post-processing first
        asks for a reaction (about 6 ms at 200 elements, which a solve whose loads are
        never read, such as a turn's trial, does not pay); else None."""
        if self._limit_of is None:
            return None
        return self._limit_reactions(self._disc, self._x_all(), *self._limit_of)

    def _limit_reactions(self, disc, x_all, pts, u) -> LineReaction:
        """k_u = inf: the reactions at the post points interpolated from the solver's
        Gauss points. The limit law's section resultant is continuous in the dofs but
        ill-conditioned where a section's line nearly coincides with the floor's (the
        afterbody that rides the floor: its crossing with the floor, which splits the
        width into a loaded and a free part, moves across the width with micrometres
        of penetration), so evaluated afresh between the solver's points it disagrees
        with what the solver balanced (2 % of the load on ski A at 45 deg, 400
        elements); interpolated, the post-processing's integrals are the solver's. The
        largest pressure and the yielded width of a section are the law's at the point
        (bounded by k times the penetration; no integral of them is balanced)."""
        fr = gauss_point_reactions(self._solved, disc, pts, self.s, u, self.sigma, wc=self.wc)
        mesh = disc.sections.mesh
        weights = _gauss_weights(mesh, x_all)  # (the same for every resultant)
        return LineReaction(*(_interpolate(mesh, weights, np.asarray(v, float)) for v in fr.reaction))

    def _reaction(self, a, t, w) -> FloorReaction:
        """The line reaction at the points of a's shape, with the yielded width when the
        snow has a yield pressure; cached, since the post-processing asks for the line
        reaction and the largest pressure (and the yielded width) of the same fields."""
        a = np.asarray(a, float)
        t, w = np.broadcast_to(np.asarray(t, float), a.shape), np.broadcast_to(np.asarray(w, float), a.shape)
        hit = self._cache.get(a.shape)
        if hit is not None and all(np.array_equal(x, y) for x, y in zip(hit[0], (a, t, w), strict=True)):
            return hit[1]
        out = self._evaluate(a, t, w, self.yield_pressure)
        self._cache[a.shape] = ((a.copy(), t.copy(), w.copy()), out)
        return out

    def _evaluate(self, a, t, w, level) -> FloorReaction:
        fr = self._evaluate_law(a, t, w, level)
        if self._limit is None:
            return fr
        rows = self._limit if a.size == self.n_all else LineReaction(*(v[self.nx :] for v in self._limit))
        return FloorReaction(rows, fr.p_max, fr.width_above)

    def _evaluate_law(self, a, t, w, level) -> FloorReaction:
        floor = self.floor_all if a.size == self.n_all else self.floor_all[self.nx :]
        if self.gk is not None:
            return self._reaction_compiled(a, t, w, floor, level)
        return floor_line_reaction(
            self.k, self.ku, a, np.asarray(t, float), np.asarray(w, float), self.sigma, self.s, floor, level,
            wc=self.wc,
        )  # fmt: skip

    def _reaction_compiled(self, a, t, w, floor, level) -> FloorReaction:
        a, t, w = (np.ascontiguousarray(np.broadcast_to(np.asarray(v, float), a.shape)) for v in (a, t, w))
        out = np.empty((9, a.size))
        lev = -1.0 if level is None else float(level)
        self.gk.groove_line_reaction(self.k, self.ku, a, t, w, self.sigma, self.wc, self.s, floor, lev, out)
        return FloorReaction(LineReaction(*out[:7]), out[7], None if level is None else out[8])

    def line_reaction(self, a, t, w) -> LineReaction:
        if np.shape(a) not in ((self.n_all,), (self.n_all - self.nx,)):
            return LinearSnow(self.k).line_reaction(a, t, w)
        return self._reaction(a, t, w).reaction

    def max_pressure_section(self, a, t, w):
        if np.shape(a) not in ((self.n_all,), (self.n_all - self.nx,)):
            return super().max_pressure_section(a, t, w)
        return self._reaction(a, t, w).p_max

    def yield_width(self, a, t, w):
        if self.yield_pressure is None:
            return super().yield_width(a, t, w)
        return self._reaction(a, t, w).width_above

    def _floor_for(self, e):
        """The floor under the penetrations e (edge on the grid, or the width field)."""
        if e.shape == (self.nx,):
            return self.floor_all[: self.nx, 0]
        if e.ndim == 2 and e.shape[0] == self.nx:
            n = e.shape[1]
            hit = self._cache.get(("field", n))
            if hit is not None:
                return hit
            G = self.floor_all[: self.nx]
            rows, j, lam = self._field_weights(n)
            out = G[rows, j] + lam * (G[rows, j + 1] - G[rows, j])
            self._cache["field", n] = out
            return out
        return None

    def _field_weights(self, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(rows, j, lam)`` of the width field of ``n`` points: the floor at a field
        point is ``G[rows, j] + lam (G[rows, j + 1] - G[rows, j])``, linear between the
        tracks around it; they depend on the discretisation, the tracks, the side and
        the centre alone (kept per discretisation, :func:`_post_geometry`)."""
        s, sigma, wc = self.s, self.sigma, self.wc
        s = np.array(s, float)  # (a copy: the key's bytes must stay those of the weights)

        def build():
            y = self.w_grid[:, None] * np.linspace(-1.0, 1.0, n)[None, :]
            s_pts = sigma * y + track_centre(self.w_grid, wc)[:, None]
            j = np.clip(np.searchsorted(s, s_pts, side="right") - 1, 0, s.size - 2)
            lam = (s_pts - s[j]) / (s[j + 1] - s[j])
            return np.arange(self.nx)[:, None], j, lam

        return _post_geometry(self._disc, ("field", n, sigma, wc, s.size, s.tobytes()), build)

    def pressure(self, penetration):
        e = np.asarray(penetration, float)
        g = self._floor_for(e)
        if g is None:
            return self.k * np.maximum(e, 0.0)
        return groove_pressure(self.k, self.ku, e, g)

    def elastic_pressure(self, penetration):
        # the pressure the snow carries; the deepest point of a ski (a scalar here) is on
        # the loading branch, where it is k e
        return self.pressure(penetration)
