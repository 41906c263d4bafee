"""The discretisation of a ski on a mesh: solver sections and the post-processing grid.

The solvers see a ski as :class:`SkiArrays`, its station arrays (built once from a
:class:`~skicarve.Ski` by :func:`skicarve.analyses.equilibrium.ski_arrays`).
:func:`discretise` builds (and caches, by the content of the arrays) the
:class:`Discretisation` that :mod:`skicarve.analyses.equilibrium` hands to
:mod:`skicarve.solvers.fem` or :mod:`skicarve.solvers.shooting`, and that
:mod:`skicarve.analyses.postprocess` reads.
"""

from __future__ import annotations

import functools
import hashlib
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from ..model import loads
from ..model.constants import DEFAULT_BOOT_HALF_LENGTH
from ..model.stations import Stations
from . import _kernels
from .backend import Backend
from .fem import BeamProblem, BeamSections, station_table
from .mesh import CsrPattern, HermiteMesh, _gauss, hermite_basis

#: The station arrays of :class:`SkiArrays`, in the order of its fields.
STATION_ARRAYS = ("x", "half_width", "camber", "EI", "GJ", "line_density")


@dataclass(frozen=True, eq=False)
class SkiArrays(Stations):
    """A ski as the solvers see it: the station arrays and the few derived positions the
    default start needs, read-only; ``interp``, ``x_tail``, ``x_tip`` and ``length`` as
    a :class:`~skicarve.Ski`'s (the :class:`~skicarve.model.stations.Stations` mixin).

    Equal (and hashed) by content, :attr:`key`: two skis with the same arrays share one
    cached :class:`Discretisation`, also when one is a pickled copy of the other (as a
    worker process receives it).

    Parameters
    ----------
    x : ndarray
        Stations [m], increasing, binding at 0.
    half_width, camber, EI, GJ, line_density : ndarray
        w [m], c [m], EI [N m²], GJ [N m²] and ρ [kg/m] at the stations (linear between).
    x_waist, x_tail_contact, x_shovel_contact : float
        The waist and the widest points of tail and shovel [m].
    mass : float
        ∫ ρ dx [kg].
    """

    x: np.ndarray
    half_width: np.ndarray
    camber: np.ndarray
    EI: np.ndarray
    GJ: np.ndarray
    line_density: np.ndarray
    x_waist: float
    x_tail_contact: float
    x_shovel_contact: float
    mass: float
    #: the station arrays as the rows of one read-only table (:data:`STATION_ARRAYS`)
    _table: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        # one read-only copy of the station arrays, the rows of one table (the compiled
        # discretisation reads w ... ρ as one block)
        try:
            table = np.array([getattr(self, name) for name in STATION_ARRAYS], dtype=float)
        except ValueError:
            table = None
        if table is None or table.ndim != 2:
            raise ValueError(f"SkiArrays: {', '.join(STATION_ARRAYS)} must be 1-D arrays of one length")
        table.flags.writeable = False
        object.__setattr__(self, "_table", table)
        for name, row in zip(STATION_ARRAYS, table, strict=True):
            object.__setattr__(self, name, row)
        for name in ("x_waist", "x_tail_contact", "x_shovel_contact", "mass"):
            object.__setattr__(self, name, float(getattr(self, name)))

    def __reduce__(self):
        # a pickled copy (a worker process's) is built again: read-only, one table
        fields = (*STATION_ARRAYS, "x_waist", "x_tail_contact", "x_shovel_contact", "mass")
        return (type(self), tuple(getattr(self, name) for name in fields))

    @property
    def stations(self) -> np.ndarray:
        """w, c, EI, GJ and ρ as one (5, n) read-only array (what the compiled discretisation reads)."""
        return self._table[1:]

    @functools.cached_property
    def key(self) -> str:
        """SHA-1 of the arrays and positions: the identity of the content."""
        h = hashlib.sha1(str(self._table.shape).encode())
        h.update(self._table.tobytes())
        h.update(np.array([self.x_waist, self.x_tail_contact, self.x_shovel_contact, self.mass]).tobytes())
        return h.hexdigest()

    def __eq__(self, other):
        return isinstance(other, SkiArrays) and other.key == self.key

    def __hash__(self):
        return hash(self.key)


class _Grid:
    """What a :class:`Discretisation` derives from the mesh alone (the ski's ends, the
    elements, the boot length): the FE mesh, the post-processing grid and its mesh, the
    coarse-element basis at the post points, the boot's load shapes and the sparse map of
    the dofs to the fields at all post points. Built once (:func:`_grid`) and shared by
    every ski of that length, so that a design loop over new skis does not rebuild it.

    The solve needs only the FE mesh and the boot's load shapes at its Gauss points; the
    rest is for the post-processing and is built on first use (a design over the sidecut
    radius makes a new mesh per ski, and most of its equilibria are never post-processed
    beyond a few scalars)."""

    def __init__(self, mesh: HermiteMesh, boot_half_length: float, force_shape, moment_shape, x=None):
        self.boot_half_length = boot_half_length
        self.n_gauss = mesh.n_gauss
        self.mesh = mesh
        self.force_shape = force_shape
        self.moment_shape = moment_shape
        nodes = mesh.nodes
        if x is None:  # (else computed by the same operations: the compiled discretisation)
            x = np.empty(2 * nodes.size - 1)
            x[0::2], x[1::2] = nodes, 0.5 * (nodes[1:] + nodes[:-1])
        self.x = x
        for arr in (x, self.force_shape, self.moment_shape):
            arr.flags.writeable = False
        self.i0 = 2 * mesh.zero_node

    @functools.cached_property
    def post(self) -> HermiteMesh:
        """The mesh of the post-processing grid :attr:`x` (half elements, own Gauss points)."""
        return HermiteMesh(self.x, self.n_gauss)

    @functools.cached_property
    def _basis(self) -> tuple[list, list]:
        """The coarse-element basis (values, x-derivatives) at the half-element Gauss points
        (``Ng``) and at the element midpoints (``Nmid``)."""
        x, le = self.x, self.mesh.le
        xi_g = self.post.xg[:2] - x[:2, None]  # offsets inside the first two half elements
        xi_half = np.concatenate([0.5 * (xi_g[0] / (x[1] - x[0])), 0.5 + 0.5 * (xi_g[1] / (x[2] - x[1]))])
        return (
            list(hermite_basis(xi_half[None, :], le[:, None])[:2]),
            list(hermite_basis(np.full(le.shape, 0.5), le)[:2]),
        )

    @property
    def Ng(self) -> list:
        return self._basis[0]

    @property
    def Nmid(self) -> list:
        return self._basis[1]

    @functools.cached_property
    def x_all(self) -> np.ndarray:
        """The post-processing's "all points": the grid x, then the post Gauss points (raveled)."""
        xa = np.concatenate([self.x, self.post.xg.ravel()])
        xa.flags.writeable = False
        return xa

    @functools.cached_property
    def shape_all(self) -> tuple[np.ndarray, np.ndarray]:
        """The boot's force and moment shapes at :attr:`x_all`."""
        b = self.boot_half_length
        shapes = (loads.boot_hat(self.x_all, b), loads.boot_moment_shape(self.x_all, b))
        for arr in shapes:
            arr.flags.writeable = False
        return shapes

    @functools.cached_property
    def grid_operator(self):
        """Sparse map of the dofs to ``[h (all points), φ (all points), h' (grid x)]``, all
        points being the grid x and then the post Gauss points: the coarse Hermite
        basis at the nodes, the element midpoints and the Gauss points of the half
        elements (the pattern is shared by every grid of the same size)."""
        ne = self.mesh.n_elements
        q = self.Ng[0].shape[1]
        pattern = _grid_pattern(ne, q)
        vals = []
        for d, gauss in ((0, True), (0, True), (1, False)):
            vals += [np.ones(ne + 1), self.Nmid[d].ravel()]
            if gauss:
                vals.append(self.Ng[d].ravel())
        return pattern.matrix(np.concatenate(vals))


@lru_cache(maxsize=16)
def _grid_pattern(ne: int, q: int) -> CsrPattern:
    """The sparsity pattern of :attr:`_Grid.grid_operator` for ``ne`` elements with ``q``
    post Gauss points per element (the two half elements')."""
    nx, ngp = 2 * ne + 1, 2 * ne * (q // 2)
    e = np.arange(ne)
    rows, cols = [], []

    def block(row0, field, d, gauss):
        j = 2 * field
        nodes = np.arange(ne + 1)
        rows.append(row0 + 2 * nodes)
        cols.append(4 * nodes + j + d)
        edofs = 4 * e[:, None] + j + np.array([0, 1, 4, 5])[None, :]  # [e, 4]
        rows.append(np.repeat(row0 + 2 * e + 1, 4))
        cols.append(edofs.ravel())
        if gauss is not None:
            rows.append(np.repeat(gauss + (e[:, None] * q + np.arange(q)[None, :]).ravel(), 4))
            cols.append(np.repeat(edofs[:, None, :], q, axis=1).ravel())

    nall = nx + ngp
    block(0, 0, 0, nx)
    block(nall, 1, 0, nall + nx)
    block(2 * nall, 0, 1, None)
    return CsrPattern(np.concatenate(rows), np.concatenate(cols), (2 * nall + nx, 4 * (ne + 1)))


#: The grids of the last skis' meshes, by (x_tail, x_tip, elements, boot, Gauss points).
_GRIDS: dict[tuple, _Grid] = {}
_GRIDS_MAX = 32


def _cache_grid(key: tuple, grid: _Grid) -> _Grid:
    if len(_GRIDS) >= _GRIDS_MAX:
        del _GRIDS[next(iter(_GRIDS))]  # the oldest
    _GRIDS[key] = grid
    return grid


def _grid(x_tail: float, x_tip: float, n_elements: int, boot_half_length: float, n_gauss: int) -> _Grid:
    """The :class:`_Grid` of a mesh, from the cache or built with numpy."""
    key = (x_tail, x_tip, n_elements, boot_half_length, n_gauss)
    hit = _GRIDS.get(key)
    if hit is not None:
        return hit
    mesh = HermiteMesh.with_node_at_zero(x_tail, x_tip, n_elements, n_gauss)
    b = boot_half_length
    return _cache_grid(key, _Grid(mesh, b, loads.boot_hat(mesh.xg, b), loads.boot_moment_shape(mesh.xg, b)))


def _compiled():
    """The compiled discretisation (:mod:`._kernels.discretise`) when the compiled kernels
    are loaded already (a process that solves with them), else None: discretising alone
    does not import numba."""
    if _kernels.load.cache_info().currsize == 0 or _kernels.load() is None:
        return None
    from ._kernels import discretise as kd

    return kd


def _build_compiled(kd, arrays: SkiArrays, n_elements: int, b: float, n_gauss: int):
    """The grid (cached, or built here), the sections at its Gauss points and the parts of
    :class:`BeamSections` the compiled solve reads, by the compiled kernels (the same
    operations as the numpy code, bit-identical: ``tests/test_builders.py``)."""
    key = (arrays.x_tail, arrays.x_tip, n_elements, b, n_gauss)
    n_left, n_right = HermiteMesh.split_at_zero(arrays.x_tail, arrays.x_tip, n_elements)
    nodes = kd.nodes_with_zero(arrays.x_tail, arrays.x_tip, n_left, n_right)
    xi, gw = _gauss(n_gauss)
    le, xg, wg, N, dN, d2N, force, moment, sec, Kh, Kp = kd.build(nodes, xi, gw, b, arrays.x, arrays.stations)
    # read-only as the cached grid's (_Grid freezes it): one signature of section_parts
    force.flags.writeable = False
    grid = _GRIDS.get(key)
    if grid is not None:
        xg, wg, N, force = grid.mesh.xg, grid.mesh.wg, grid.mesh.N, grid.force_shape
    xs, ws, cs = arrays.x, arrays.half_width, arrays.camber
    rho_g, dR_dMx, nodal, prof, st_e, table, gx, sec_x = kd.section_parts(
        nodes, wg, N, force, sec[4], xs, ws, cs, arrays.line_density
    )
    if grid is None:
        mesh = HermiteMesh._from_parts(nodes, n_gauss, le, xg, wg, N, dN, d2N, zero_node=n_left)
        grid = _cache_grid(key, _Grid(mesh, b, force, moment, gx))
    sec_x.flags.writeable = False
    parts = {
        "Kh": Kh,
        "Kp": Kp,
        "rho_g": rho_g,
        "dR_dMx": dR_dMx,
        "w_nodes": nodal[1],
        "c_nodes": nodal[0],
        "st_e": st_e,
        "st_x": table[1],
        "st_jc": table[2],
        "st_jw": table[3],
        "kernel_profile": (xg, nodal, prof, table),
    }
    return grid, sec, parts, dict(zip(("half_width", "camber", "line_density"), sec_x, strict=True))


class Discretisation:
    """A ski on a mesh: solver sections plus the post-processing grid (immutable).

    The post-processing grid is the FE nodes and element midpoints; its half
    elements carry their own Gauss points, so that integrals of the loads to any
    grid point (Q, M, N, the global balance, the contact area) are sums of exact
    Gauss quadratures of the FE solution. What depends on the mesh alone is shared by
    the skis of the same length (:class:`_Grid`); a new ski computes only its sections.
    """

    def __init__(self, arrays: SkiArrays, n_elements: int, boot_half_length: float, n_gauss: int = 4):
        self.arrays = arrays
        self.boot_half_length = boot_half_length
        n_elements, b, n_gauss = int(n_elements), float(boot_half_length), int(n_gauss)
        kd = _compiled()
        if kd is not None:
            grid, sec, parts, sec_x = _build_compiled(kd, arrays, n_elements, b, n_gauss)
            self.__dict__["sec_x"] = sec_x  # (the cached property's value, the same numbers)
        else:
            grid = _grid(arrays.x_tail, arrays.x_tip, n_elements, b, n_gauss)
            sec = [np.interp(grid.mesh.xg, arrays.x, getattr(arrays, k)) for k in STATION_ARRAYS[1:]]
            parts = None
        self._grid = grid
        mesh = self.mesh = grid.mesh
        self.sections = BeamSections(
            mesh=mesh,
            half_width=sec[0],
            camber=sec[1],
            EI=sec[2],
            GJ=sec[3],
            line_density=sec[4],
            force_shape=grid.force_shape,
            moment_shape=grid.moment_shape,
            profile=(arrays.x, arrays.half_width, arrays.camber),
            parts=parts,
        )
        self.x = grid.x
        self.i0 = grid.i0
        self.waist_points = np.array([arrays.x_waist, arrays.x_shovel_contact, arrays.x_tail_contact])
        self._width_grids: dict[int, np.ndarray] = {}

    # What only the post-processing reads is built on first use (the solve needs the
    # sections and the start profile): the post mesh, the coarse basis at its points, the
    # sections there, the running-surface area and the post mesh's station table.
    @property
    def post(self) -> HermiteMesh:
        return self._grid.post

    @property
    def _Ng(self) -> list:
        return self._grid.Ng

    @property
    def _Nmid(self) -> list:
        return self._grid.Nmid

    @property
    def shape_all(self) -> tuple[np.ndarray, np.ndarray]:
        return self._grid.shape_all

    @functools.cached_property
    def sec_all(self) -> dict[str, np.ndarray]:
        """w, c [m] and ρ [kg/m] at all post points (the grid x, then the post Gauss points);
        read-only: results share these arrays, so that editing a result cannot change the
        cached discretisation."""
        out = {k: self.arrays.interp(k, self._grid.x_all) for k in ("half_width", "camber", "line_density")}
        for arr in out.values():
            arr.flags.writeable = False  # (views made before keep their own flag)
        return out

    @functools.cached_property
    def sec_x(self) -> dict[str, np.ndarray]:
        """:attr:`sec_all` on the grid x alone (the same numbers: np.interp is pointwise), read-only;
        interpolated on its own, so that reading it does not build the post mesh."""
        out = {k: self.arrays.interp(k, self.x) for k in ("half_width", "camber", "line_density")}
        for arr in out.values():
            arr.flags.writeable = False
        return out

    @functools.cached_property
    def area(self) -> float:
        """Running-surface area [m²], by the post mesh's Gauss rule."""
        return float(np.sum(self.post.wg * 2.0 * self.arrays.interp("half_width", self.post.xg)))

    @functools.cached_property
    def post_stations(self) -> dict:
        """:func:`station_table` of the post mesh."""
        a = self.arrays
        return station_table(self.post, (a.x, a.half_width, a.camber))

    @functools.cached_property
    def start_profile(self):
        """What :func:`initial_guess` needs of the ski: the contact length Lc [m], the mean
        half width w̄ [m] between the widest points, and w, c and their x-derivatives at
        the nodes with x clipped to the contact stretch (the start h is ``w |t| - e0 - c``)."""
        arrays = self.arrays
        nodes = self.mesh.nodes
        x_tc, x_sc = arrays.x_tail_contact, arrays.x_shovel_contact
        Lc = max(x_sc - x_tc, 0.5 * arrays.length)
        kd = _compiled()
        if kd is not None:  # the same operations compiled (bit-identical)
            return (Lc, *kd.start_profile(nodes, arrays.x, arrays.half_width, arrays.camber, x_tc, x_sc, 21))
        w_mean = float(np.mean(arrays.interp("half_width", np.linspace(x_tc, x_sc, 21))))
        xc = np.clip(nodes, x_tc, x_sc)
        W, C = arrays.interp("half_width", xc), arrays.interp("camber", xc)
        return Lc, w_mean, W, C, np.gradient(W, nodes), np.gradient(C, nodes)

    def width_grid(self, n_width: int) -> np.ndarray:
        """y [m] of the pressure field: ``n_width`` points across each section of the grid x,
        shape (x.size, n_width) (cached; do not modify)."""
        yy = self._width_grids.get(n_width)
        if yy is None:
            yy = self.sec_x["half_width"][:, None] * np.linspace(-1.0, 1.0, n_width)[None, :]
            yy.flags.writeable = False
            self._width_grids[n_width] = yy
        return yy

    def problem(self, snow, *, Fz, My, Mx, phi0, backend: Backend = "auto") -> BeamProblem:
        return BeamProblem(self.sections, snow, Fz=Fz, My=My, Mx=Mx, phi0=phi0, backend=backend)

    @property
    def _grid_operator(self):
        """The grid's sparse map of the dofs to the fields at all post points (:class:`_Grid`)."""
        return self._grid.grid_operator

    def fields(self, u):
        """``h, φ`` at all post points (the grid x, then the post Gauss points raveled) and
        ``h'`` on the grid x, for the dof vector ``u`` [m, rad, -]."""
        v = self._grid_operator @ u
        nall = self.x.size + self.post.xg.size
        return v[:nall], v[nall : 2 * nall], v[2 * nall :]


@lru_cache(maxsize=16)
def discretise(
    arrays: SkiArrays, n_elements: int = 200, boot_half_length: float = DEFAULT_BOOT_HALF_LENGTH
) -> Discretisation:
    """The :class:`Discretisation` of a ski's arrays, cached by their content, the mesh and
    the boot length."""
    if not isinstance(arrays, SkiArrays):
        raise TypeError(
            f"discretise needs SkiArrays (skicarve.analyses.equilibrium.ski_arrays"
            f"(ski)), got {type(arrays).__name__}"
        )
    return Discretisation(arrays, n_elements, boot_half_length)
