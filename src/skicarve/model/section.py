"""Cross-section stiffness of a layered ski: neutral axis, EI and GJ (docs/model.md §7).

A section is a set of axis-aligned rectangles ``y0 ≤ y ≤ y1``, ``z0 ≤ z ≤ z1`` [m],
each of one homogeneous isotropic material (E, G [Pa], density [kg/m³]); space
inside the bounding box that no rectangle covers is void.

* Bending (the textbook formulas quoted in Section 2 of [1]_):
  ``z0 = ∫E z dA / ∫E dA``, ``EI = ∫E (z − z0)² dA``, exact per rectangle.
* Torsion, three ways:

  - :func:`torsion_prandtl`: the Prandtl stress function of the composite,
    ``∇·(G⁻¹ ∇Φ) = −2`` with ``Φ = 0`` on the boundary and ``GJ = 2 ∫Φ dA``, by
    bilinear (Q1) finite elements on a tensor grid that follows every material
    interface. It is the complementary-energy (stress) formulation: a *lower*
    bound that converges like h² from below. Richardson extrapolation of two
    grids gives the default value.
  - :func:`torsion_warping`: the Saint-Venant warping function,
    ``∇·(G ∇ω) = 0`` with the traction-free Neumann condition, and
    ``GJ = ∫G [(ω_y − z)² + (ω_z + y)²] dA``, by the same elements. It is the
    potential-energy (displacement) formulation: an *upper* bound, converging
    from above. The two bracket the exact GJ; their agreement is the independent
    check of a composite.
  - :func:`torsion_series`: the paper's approach, the series of the rectangle
    ([1]_: "the series expansion of the torsion function converges rapidly, we use
    the first terms"): the homogeneous rectangle's warping, weighted by G. Exact
    for a homogeneous rectangle (:func:`saint_venant_rectangle`); for a layered
    section an upper bound that can be far too stiff, since it ignores how the
    layers' shear flow redistributes.

References
----------
.. [1] P. Kaps, M. Mössner, W. Nachbauer, R. Stenberg, "Pressure distribution
   under a ski during carved turns", Science and Skiing II, 2001.
.. [2] S. P. Timoshenko, J. N. Goodier, *Theory of Elasticity*, 3rd ed., McGraw-Hill,
   1970, §109 (torsion of a rectangular bar).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from .._errors import InputError

logger = logging.getLogger(__name__)

#: Shear modulus of void cells, relative to the section's largest G.
VOID_RATIO = 1e-8


@dataclass(frozen=True)
class Section:
    """A layered cross section: rectangles of homogeneous materials.

    All arrays have one entry per rectangle: bounds ``y0, y1, z0, z1`` [m],
    Young's modulus ``E`` and shear modulus ``G`` [Pa], ``density`` [kg/m³].
    """

    y0: np.ndarray
    y1: np.ndarray
    z0: np.ndarray
    z1: np.ndarray
    E: np.ndarray
    G: np.ndarray
    density: np.ndarray

    def __post_init__(self):
        arrs = [
            np.atleast_1d(np.asarray(getattr(self, f), float))
            for f in ("y0", "y1", "z0", "z1", "E", "G", "density")
        ]
        n = arrs[0].size
        if n == 0 or any(a.size != n for a in arrs):
            raise InputError("section", "needs at least one rectangle, all fields of equal length")
        for f, a in zip(("y0", "y1", "z0", "z1", "E", "G", "density"), arrs, strict=True):
            if not np.all(np.isfinite(a)):
                raise InputError(f"section.{f}", "must be finite")
            object.__setattr__(self, f, a)
        if np.any(self.y1 <= self.y0) or np.any(self.z1 <= self.z0):
            raise InputError("section", "every rectangle needs y1 > y0 and z1 > z0")
        if np.any(self.E <= 0) or np.any(self.G <= 0) or np.any(self.density < 0):
            raise InputError("section", "E and G must be > 0 Pa and the density >= 0 kg/m³")

    @classmethod
    def rectangle(cls, width: float, height: float, E: float, G: float, density: float = 0.0):
        """A homogeneous rectangle ``|y| ≤ width/2``, ``0 ≤ z ≤ height``."""

        def one(v: float) -> np.ndarray:
            return np.array([v], float)

        return cls(one(-width / 2), one(width / 2), one(0.0), one(height), one(E), one(G), one(density))

    @property
    def area(self) -> np.ndarray:
        return (self.y1 - self.y0) * (self.z1 - self.z0)

    @property
    def EA(self) -> float:
        """Axial stiffness ∫E dA [N]."""
        return float(np.sum(self.E * self.area))

    @property
    def neutral_axis(self) -> float:
        """z0 = ∫E z dA / ∫E dA [m]."""
        return float(np.sum(self.E * self.area * 0.5 * (self.z0 + self.z1)) / self.EA)

    @property
    def EI(self) -> float:
        """Flexural stiffness ∫E (z − z0)² dA [N m²] about the neutral axis (exact)."""
        zc = 0.5 * (self.z0 + self.z1)
        t = self.z1 - self.z0
        b = self.y1 - self.y0
        return float(np.sum(self.E * b * (t**3 / 12.0 + t * (zc - self.neutral_axis) ** 2)))

    @property
    def line_density(self) -> float:
        """Mass per length ∫ρ dA [kg/m]."""
        return float(np.sum(self.density * self.area))

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        return float(self.y0.min()), float(self.y1.max()), float(self.z0.min()), float(self.z1.max())


# ----------------------------------------------------------------------- the rectangle
def saint_venant_rectangle(a, b, n_terms: int = 50):
    """Torsion constant J [m⁴] of a homogeneous a × b rectangle (Saint-Venant series).

    ``J = a b³/3 [1 − (192/π⁵)(b/a) Σ_{n odd} tanh(nπa/2b)/n⁵]`` with ``b ≤ a``
    (the arguments are swapped if needed) [2]_.
    """
    a, b = np.broadcast_arrays(np.asarray(a, float), np.asarray(b, float))
    long, short = np.maximum(a, b), np.minimum(a, b)
    n = np.arange(1, 2 * n_terms, 2, dtype=float)
    s = np.sum(np.tanh(n * np.pi * long[..., None] / (2 * short[..., None])) / n**5, axis=-1)
    J = long * short**3 / 3.0 * (1.0 - 192.0 / np.pi**5 * short / long * s)
    return float(J) if J.ndim == 0 else J


def _prandtl_rectangle_grad(y, z, a, b, n_terms=40):
    """∇Φ of the unit-G Prandtl function of ``|y| ≤ a/2, |z| ≤ b/2`` (ΔΦ = −2), b ≤ a.

    ``Φ = b²/4 − z² − (8b²/π³) Σ_{n odd} (−1)^((n−1)/2) cosh(nπy/b) cos(nπz/b)
    / (n³ cosh(nπa/2b))``.
    """
    n = np.arange(1, 2 * n_terms, 2, dtype=float)
    sign = np.where(((n - 1) / 2) % 2 == 0, 1.0, -1.0)
    k = n * np.pi / b
    y_, z_ = y[..., None], z[..., None]
    # cosh(k y)/cosh(k a/2) without overflow: exp(k(|y| - a/2)) (1 + e^{-2k|y|})/(1 + e^{-k a})
    ay = np.abs(y_)
    ratio_c = np.exp(k * (ay - a / 2)) * (1 + np.exp(-2 * k * ay)) / (1 + np.exp(-k * a))
    ratio_s = np.sign(y_) * np.exp(k * (ay - a / 2)) * (1 - np.exp(-2 * k * ay)) / (1 + np.exp(-k * a))
    c = 8 * b**2 / np.pi**3 * sign / n**3
    dphi_dy = -np.sum(c * k * ratio_s * np.cos(k * z_), axis=-1)
    dphi_dz = -2 * z + np.sum(c * k * ratio_c * np.sin(k * z_), axis=-1)
    return dphi_dy, dphi_dz


def torsion_series(section: Section, n_terms: int = 60, n_gauss: int = 8) -> float:
    """GJ [N m²] from the series of the bounding rectangle, weighted by G (the paper's way).

    The unit-G Prandtl function Φ of the section's bounding rectangle gives the
    shear strains ``(∂Φ/∂z, −∂Φ/∂y)``; GJ is their strain energy with the local G,
    ``∫ G |∇Φ|² dA``, integrated by Gauss quadrature on every rectangle. Exact for
    a homogeneous rectangle; an upper bound (too stiff) for a layered one.
    """
    ylo, yhi, zlo, zhi = section.bounds
    a, b = yhi - ylo, zhi - zlo
    yc, zc = 0.5 * (ylo + yhi), 0.5 * (zlo + zhi)
    swap = b > a
    g, w = np.polynomial.legendre.leggauss(n_gauss)
    total = 0.0
    short = min(a, b)
    for i in range(section.y0.size):
        # panels no longer than a quarter of the short side: the series has boundary
        # layers of that width near the ends
        py = max(1, int(np.ceil(4 * (section.y1[i] - section.y0[i]) / short)))
        pz = max(1, int(np.ceil(4 * (section.z1[i] - section.z0[i]) / short)))
        ey = np.linspace(section.y0[i], section.y1[i], py + 1)
        ez = np.linspace(section.z0[i], section.z1[i], pz + 1)
        y = (0.5 * (ey[1:] + ey[:-1])[:, None] + 0.5 * np.diff(ey)[:, None] * g).ravel()
        z = (0.5 * (ez[1:] + ez[:-1])[:, None] + 0.5 * np.diff(ez)[:, None] * g).ravel()
        wy = (0.5 * np.diff(ey)[:, None] * w).ravel()
        wz = (0.5 * np.diff(ez)[:, None] * w).ravel()
        Y, Z = np.meshgrid(y - yc, z - zc, indexing="ij")
        if swap:
            dz, dy = _prandtl_rectangle_grad(Z, Y, b, a, n_terms)
        else:
            dy, dz = _prandtl_rectangle_grad(Y, Z, a, b, n_terms)
        total += section.G[i] * float(np.sum(np.outer(wy, wz) * (dy**2 + dz**2)))
    return total


# ----------------------------------------------------------------------- Q1 elements
def _grid(section: Section, n_y: int, n_z: int):
    """Node coordinates following every material interface, about n_y × n_z cells."""
    ylo, yhi, zlo, zhi = section.bounds

    def axis(breaks, lo, hi, n):
        br = np.unique(np.concatenate([[lo, hi], breaks]))
        h = (hi - lo) / n
        pts = [br[0]]
        for p, q in zip(br[:-1], br[1:], strict=True):
            m = max(2, int(np.ceil((q - p) / h - 1e-9)))
            pts.extend(np.linspace(p, q, m + 1)[1:])
        return np.array(pts)

    yn = axis(np.concatenate([section.y0, section.y1]), ylo, yhi, n_y)
    zn = axis(np.concatenate([section.z0, section.z1]), zlo, zhi, n_z)
    return yn, zn


def _cell_materials(section: Section, yn, zn):
    """E and G of every cell (the rectangle containing its centre; void: tiny G)."""
    yc = 0.5 * (yn[1:] + yn[:-1])
    zc = 0.5 * (zn[1:] + zn[:-1])
    Y, Z = np.meshgrid(yc, zc, indexing="xy")  # [nz, ny]
    G = np.full(Y.shape, VOID_RATIO * section.G.max())
    void = np.ones(Y.shape, bool)
    for i in range(section.y0.size):
        inside = (Y > section.y0[i]) & (Y < section.y1[i]) & (Z > section.z0[i]) & (Z < section.z1[i])
        G[inside] = section.G[i]
        void &= ~inside
    return G.ravel(), void.ravel()


_S = 0.5 * (1 + np.array([-1, 1]) / np.sqrt(3.0))  # 2-point Gauss on [0, 1]


def _q1_operators(yn, zn):
    """Per element and Gauss point: dN/dy, dN/dz, N, (y, z), weight × area."""
    hy, hz = np.diff(yn), np.diff(zn)
    ny, nz = hy.size, hz.size
    jj, ii = np.meshgrid(np.arange(nz), np.arange(ny), indexing="ij")
    ii, jj = ii.ravel(), jj.ravel()
    n0 = jj * (ny + 1) + ii
    conn = np.stack([n0, n0 + 1, n0 + ny + 2, n0 + ny + 1], axis=1)  # [ne, 4]
    HY, HZ = hy[ii], hz[jj]
    pts = []
    for s in _S:
        for t in _S:
            N = np.array([(1 - s) * (1 - t), s * (1 - t), s * t, (1 - s) * t])
            dNy = np.array([-(1 - t), (1 - t), t, -t])[None, :] / HY[:, None]
            dNz = np.array([-(1 - s), -s, s, (1 - s)])[None, :] / HZ[:, None]
            y = yn[ii] + s * HY
            z = zn[jj] + t * HZ
            pts.append((dNy, dNz, N, y, z, 0.25 * HY * HZ))
    return conn, pts, (ny + 1) * (nz + 1)


def _assemble(conn, pts, coef, n_nodes):
    Ke = np.zeros((conn.shape[0], 4, 4))
    for dNy, dNz, _N, _y, _z, wa in pts:
        c = (coef * wa)[:, None, None]
        Ke += c * (dNy[:, :, None] * dNy[:, None, :] + dNz[:, :, None] * dNz[:, None, :])
    rows = np.repeat(conn, 4, axis=1).ravel()
    cols = np.tile(conn, (1, 4)).ravel()
    return sp.csr_matrix((Ke.ravel(), (rows, cols)), shape=(n_nodes, n_nodes))


def _prandtl_once(section, n_y, n_z):
    yn, zn = _grid(section, n_y, n_z)
    G, _ = _cell_materials(section, yn, zn)
    conn, pts, nn = _q1_operators(yn, zn)
    K = _assemble(conn, pts, 1.0 / G, nn)
    f = np.zeros(nn)
    for _dNy, _dNz, N, _y, _z, wa in pts:
        np.add.at(f, conn, 2.0 * wa[:, None] * N[None, :])
    ny1 = yn.size
    nid = np.arange(nn)
    iy, iz = nid % ny1, nid // ny1
    interior = (iy > 0) & (iy < ny1 - 1) & (iz > 0) & (iz < zn.size - 1)
    phi = np.zeros(nn)
    Ki = K[interior][:, interior]
    phi[interior] = spsolve(Ki.tocsc(), f[interior])
    return float(2.0 * phi @ f / 2.0), conn.shape[0]  # 2 ∫Φ dA = Φ · f (f = 2 ∫N)


def torsion_prandtl(section: Section, n_y: int = 160, n_z: int = 40, *, richardson: bool = True) -> float:
    """GJ [N m²] of a composite section from the Prandtl stress function (Q1 elements).

    Solves ``∇·(G⁻¹∇Φ) = −2``, ``Φ = 0`` on the outer boundary, ``GJ = 2∫Φ dA`` on a
    grid of about ``n_y × n_z`` cells that has a grid line on every material
    interface. A lower bound converging like h²; with ``richardson`` the grids
    h and h/2 are combined as ``(4 GJ_{h/2} − GJ_h)/3``.
    """
    gj_h, _ = _prandtl_once(section, n_y, n_z)
    if not richardson:
        return gj_h
    gj_h2, _ = _prandtl_once(section, 2 * n_y, 2 * n_z)
    return richardson_h2(gj_h, gj_h2)


def richardson_h2(coarse: float, fine: float) -> float:
    """Richardson extrapolation of an O(h²) value from grids h and h/2."""
    return (4.0 * fine - coarse) / 3.0


def torsion_warping(section: Section, n_y: int = 160, n_z: int = 40) -> float:
    """GJ [N m²] from the Saint-Venant warping function (Q1 elements): an upper bound.

    Minimises ``∫G [(ω_y − z)² + (ω_z + y)²] dA`` over ω (the traction-free boundary
    condition is natural); GJ is the minimum.
    """
    yn, zn = _grid(section, n_y, n_z)
    G, _ = _cell_materials(section, yn, zn)
    conn, pts, nn = _q1_operators(yn, zn)
    K = _assemble(conn, pts, G, nn)
    r = np.zeros(nn)
    yc = 0.5 * (yn[0] + yn[-1])
    zc = 0.5 * (zn[0] + zn[-1])
    for dNy, dNz, _N, y, z, wa in pts:
        np.add.at(r, conn, (G * wa)[:, None] * ((z - zc)[:, None] * dNy - (y - yc)[:, None] * dNz))
    omega = np.zeros(nn)
    omega[1:] = spsolve(K[1:, 1:].tocsc(), r[1:])
    gj = 0.0
    for dNy, dNz, _N, y, z, wa in pts:
        oy = np.sum(dNy * omega[conn], axis=1)
        oz = np.sum(dNz * omega[conn], axis=1)
        gj += float(np.sum(G * wa * ((oy - (z - zc)) ** 2 + (oz + (y - yc)) ** 2)))
    return gj
