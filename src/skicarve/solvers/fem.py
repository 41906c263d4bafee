"""Galerkin finite elements for the coupled bending–torsion problem (docs/model.md §4).

The weak form of ``(EI h'')'' = f`` and ``(GJ φ')' = -m`` with free ends
(``M = Q = N = 0``, natural conditions that need no code) reads, for all test
functions v, u::

    ∫ EI h'' v'' dx - ∫ f(h, φ) v dx = 0
    ∫ GJ φ' u'  dx - ∫ m(h, φ) u dx = 0

Both h and φ use cubic Hermite elements.  The nonlinear snow reaction is
integrated with Gauss quadrature, and the system is solved by a damped Newton
method (Deuflhard's natural-monotonicity test) with the analytic Jacobian and a
banded LU factorisation: LAPACK ``dgbtrf``/``dgbtrs`` in the numpy code, or, with
numba, the compiled block LU of :mod:`skicarve.solvers._kernels` (which also assembles;
it hands over to ``dgbtrf`` when elimination without pivoting is not safe).

Degrees of freedom are node-major: node ``i`` owns ``4i + [0, 1, 2, 3]`` =
``(h, h', φ, φ')``.  An element couples the 8 consecutive dofs ``4e .. 4e+7``,
so the Jacobian is banded with 7 sub- and 7 super-diagonals::

    element e:  [h_i h'_i φ_i φ'_i | h_j h'_j φ_j φ'_j]      (j = i + 1)
    J = ■■■■■■■■
        ■■■■■■■■
        ■■■■■■■■
        ■■■■■■■■■■■■      <- the 4x4 blocks of shared nodes overlap
        ...

When the edging angle at the binding is prescribed, the edging moment ``Mx``
is an extra unknown with the extra equation ``φ(0) - φ₀ = 0``.  The bordered
system is solved by block elimination with the same banded factorisation (two
right-hand sides), so the band structure is kept.

This module knows nothing about skis: it sees arrays at Gauss points and a snow
law (:class:`skicarve.snow.SnowLaw`).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from functools import cache, cached_property
from types import SimpleNamespace

import numpy as np
from scipy.linalg.lapack import dgbtrf, dgbtrs

from ..model.constants import GRAVITY
from ..model.snow import SnowLaw
from ._kernels import KL, KU, NG
from .backend import Backend, kernels, line_reaction_with, snow_kernel
from .mesh import HermiteMesh, _gauss, hermite_values
from .newton import MX_SCALE, PHI_GUARD, damped_newton

logger = logging.getLogger(__name__)

#: Scales [m, -, rad, 1/m] of the dofs (h, h', φ, φ') in the step norm (Mx: MX_SCALE).
DOF_SCALES = np.array([1e-3, 1e-3, 1e-2, 1e-2])
#: A scaled Newton step below which a failed monotonicity test is taken as the round-off
#: floor (0.1 µm in h, 1e-6 rad in φ); the floor grows like n_elements⁴ (conditioning of
#: the free-free beam), reaching about 5e-5 at 3200 elements on a 1.7 m ski.
ROUNDOFF_STEP = 1e-4


def kink_functions(a, t, w, ey: float = math.inf):
    """The functions of x whose zeros are the kinks of the snow reaction, shape ``a.shape
    + (nf,)``: the penetrations ``-a ± |t| w`` of the two edges (contact begins at the
    deeper one and spans the width from the shallower one), and with a yield penetration
    ``ey`` [m] the same minus ``ey`` (where the yielding law's cap begins)."""
    a, t, w = np.broadcast_arrays(np.asarray(a, float), np.asarray(t, float), np.asarray(w, float))
    tw = np.abs(t) * w
    F = [tw - a, -tw - a]
    if math.isfinite(ey):
        F += [F[0] - ey, F[1] - ey]
    return np.stack(F, axis=-1)


@cache
def _gauss_kink_constant(n: int) -> float:
    """Largest error of the n-point Gauss rule on [0, 1] for ``(x - ξ)⁺`` over ξ: a kink
    of slope jump J inside an element of length le costs at most ``C J le²``."""
    xi, gw = _gauss(n)
    s = np.linspace(0.0, 1.0, 2001)
    err = 0.5 * (1.0 - s) ** 2 - np.sum(0.5 * gw * np.maximum(xi[None, :] - s[:, None], 0.0), 1)
    return float(np.max(np.abs(err)))


#: Budget, relative to Fz + the ski's weight, of the quadrature error the plain Gauss rule
#: may leave at kinks of the snow reaction (contact boundaries, stations of the ski data
#: in contact): the kinks with the largest error bounds are split until the bounds of
#: the rest sum to less (:func:`split_rule`). A tenth of the balance the results promise.
QUADRATURE_BUDGET = 1e-4

#: Most iterations of the Illinois (modified regula falsi) search for a kink inside an
#: element, and its tolerance relative to the shortest element (a kink misplaced by δ
#: costs O(J δ²), with J the jump of slope).
KINK_ITERATIONS = 8
KINK_XTOL = 1e-6


def station_table(mesh, profile) -> dict:
    """The stations of the ski data ``profile = (x_s, w_s, c_s)`` strictly inside the
    elements of ``mesh`` (``st_e``, ``st_x``), and the jumps of c' and w' there (``st_jc``,
    ``st_jw``): kinks of the snow reaction where the section touches."""
    xs, ws, cs = profile
    nodes = mesh.nodes
    ne = mesh.n_elements
    dx = np.diff(xs)
    jc = np.abs(np.diff(np.diff(cs) / dx))
    jw = np.abs(np.diff(np.diff(ws) / dx))
    xi = xs[1:-1]
    e = np.clip(np.searchsorted(nodes, xi, side="right") - 1, 0, ne - 1)
    tol = 1e-12 * (nodes[-1] - nodes[0])
    inside = (xi > nodes[e] + tol) & (xi < nodes[e + 1] - tol)
    return {"st_e": e[inside], "st_x": xi[inside], "st_jc": jc[inside], "st_jw": jw[inside]}


def split_rule(mesh, table: dict, ag, tg, wg, an, tn, wn, fields_at, k: float, ey: float, budget: float):
    """The contact-aware Gauss rule of ``mesh``: the elements that contain a kink of the
    snow reaction whose error would matter are split there.

    The line force of the snow has a kink (C⁰ flat, C¹ edged) where a section begins to
    touch and where its contact spans the whole width (:func:`kink_functions`), and
    at the stations of the piecewise-linear ski data where the section touches. The
    Gauss rule of an element across a kink of slope jump J errs by up to ``C J le²``
    (:func:`_gauss_kink_constant`) instead of O(le⁸); at hard snow and low loads this
    broke the global force balance of FE-200 by percent (issue 12), although the
    Galerkin solution balances exactly under exact integration (the test functions
    contain 1 and x). Splitting an element at its kinks makes the integrand smooth on
    each piece.

    Each kink is bounded by ``C k I0 |∂e/∂x| le²`` (contact boundaries; I0 the element's
    largest contact width, e the function changing sign) or ``C k I0 (|Δc'| + |t| |Δw'|)
    le²`` (stations); the largest are split until the rest sum to less than ``budget``
    [N]. Contact boundaries are located by the Illinois method between the samples (nodes
    and Gauss points) where a function of :func:`kink_functions` changes sign; a contact
    patch entirely between two samples is left to the plain rule.

    Parameters
    ----------
    mesh : HermiteMesh
    table : dict
        :func:`station_table` of the mesh.
    ag, tg, wg : (ne, ng)
        ``a = h + c`` [m], ``t = tan φ`` and w [m] at the Gauss points; ``an, tn, wn`` the
        same at the nodes.
    fields_at : callable
        ``fields_at(x, e) -> (a, t, w)`` at points ``x`` of the elements ``e``.
    k, ey : float
        Snow stiffness [N/m³]; yield penetration [m] (``inf`` without).
    budget : float
        Error [N] the plain rule may leave.

    Returns
    -------
    cut : (m,) the elements split (sorted), or None;
    eq, xq, wq : element, position [m] and weight [m] of every point of their split rule.
    """
    nodes = mesh.nodes
    le = mesh.le
    X = np.concatenate([nodes[:-1, None], mesh.xg, nodes[1:, None]], axis=1)
    A = np.concatenate([an[:-1, None], ag, an[1:, None]], axis=1)
    T = np.abs(np.concatenate([tn[:-1, None], tg, tn[1:, None]], axis=1))
    W = np.concatenate([wn[:-1, None], wg, wn[1:, None]], axis=1)
    F = kink_functions(A, T, W, ey)
    with np.errstate(over="ignore"):
        I0 = np.max(
            np.minimum(2.0 * W, np.maximum(F[..., 0], 0.0) / np.maximum(T, 1e-300)), axis=1
        )  # the element's largest contact width (ne,)
    C = _gauss_kink_constant(mesh.n_gauss) * k * I0 * le * le
    pos = F > 0.0
    e, i, j = np.nonzero(pos[:, 1:] != pos[:, :-1])
    fa, fb = F[e, i, j], F[e, i + 1, j]
    xa, xb = X[e, i], X[e, i + 1]
    b_contact = C[e] * np.abs(fb - fa) / (xb - xa)
    se = table["st_e"]
    b_station = C[se] * (table["st_jc"] + np.max(T, axis=1)[se] * table["st_jw"])
    bounds = np.concatenate([b_contact, b_station])
    total = float(np.sum(bounds))
    if not total > budget:
        return None, None, None, None
    order = np.argsort(bounds, kind="stable")  # keep the smallest while their sum fits
    keep = np.cumsum(bounds[order]) <= budget
    flag = np.ones(bounds.size, bool)
    flag[order[keep]] = False
    fc_, fs_ = flag[: e.size], flag[e.size :]
    e, j, xa, xb, fa, fb = e[fc_], j[fc_], xa[fc_], xb[fc_], fa[fc_], fb[fc_]
    if e.size:
        sign = np.where(j % 2 == 0, 1.0, -1.0)
        shift = np.where(j >= 2, ey, 0.0) if math.isfinite(ey) else 0.0
        # Illinois: (xb, fb) the newest point, (xa, fa) the retained end of the bracket
        # (each bracket stops on its own, as in the compiled kernel)
        x_tol = KINK_XTOL * float(np.min(le))
        active = np.ones(e.size, bool)
        for _ in range(KINK_ITERATIONS):
            d = fb - fa
            xc = np.where(d != 0.0, xb - fb * (xb - xa) / np.where(d != 0.0, d, 1.0), xb)
            xc = np.clip(xc, np.minimum(xa, xb), np.maximum(xa, xb))
            a, t, w = fields_at(xc, e)
            fc = sign * np.abs(t) * w - a - shift
            same = (fc > 0.0) == (fb > 0.0)
            fa = np.where(active, np.where(same, 0.5 * fa, fb), fa)
            xa = np.where(active & ~same, xb, xa)
            step = np.abs(xc - xb)
            xb = np.where(active, xc, xb)
            fb = np.where(active, fc, fb)
            active &= step > x_tol
            if not active.any():
                break
    e = np.concatenate([e, se[fs_]])
    xb = np.concatenate([xb, table["st_x"][fs_]])
    cut = np.unique(e)
    pe = np.concatenate([cut, e])
    p0 = np.concatenate([nodes[cut], xb])
    order = np.lexsort((p0, pe))
    pe, p0 = pe[order], p0[order]
    last = np.ones(pe.size, bool)
    last[:-1] = pe[1:] != pe[:-1]
    p1 = np.empty_like(p0)
    p1[:-1] = p0[1:]
    p1[last] = nodes[pe[last] + 1]
    xi, gw = _gauss(mesh.n_gauss)
    L = p1 - p0
    xq = p0[:, None] + L[:, None] * xi[None, :]
    wq = 0.5 * L[:, None] * gw[None, :]
    return cut, np.repeat(pe, mesh.n_gauss), xq.ravel(), wq.ravel()


@dataclass(frozen=True, eq=False)
class BeamSections:
    """Section data at the Gauss points of ``mesh``, with everything that does not
    depend on the loads or the state precomputed (stiffness, products of basis
    functions, band indices).

    All section arrays have shape ``(ne, ng)`` (``mesh.xg.shape``).

    Parameters
    ----------
    mesh : HermiteMesh
    half_width, camber, EI, GJ, line_density : ndarray
        w [m], c [m], EI [N m²], GJ [N m²], ρ [kg/m].
    force_shape : ndarray
        s(x) [1/m]: the skier's line force is ``-Fz s - My g`` and line torque ``Mx s``.
    moment_shape : ndarray
        g(x) [1/m²].
    profile : tuple of ndarray, optional
        ``(x_s, w_s, c_s)``: stations [m] and the half width and camber [m] there,
        linearly interpolated in between (what ``half_width`` and ``camber`` sample).
        With it the snow reaction is integrated contact-aware (:func:`split_rule`);
        without it by the plain Gauss rule of the mesh.
    """

    mesh: HermiteMesh
    half_width: np.ndarray
    camber: np.ndarray
    EI: np.ndarray
    GJ: np.ndarray
    line_density: np.ndarray
    force_shape: np.ndarray
    moment_shape: np.ndarray
    profile: tuple | None = None
    _c: dict = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self):
        shape = self.mesh.xg.shape
        for name in ("half_width", "camber", "EI", "GJ", "line_density", "force_shape", "moment_shape"):
            arr = np.asarray(getattr(self, name), float)
            if arr.shape != shape:
                raise ValueError(f"{name} has shape {arr.shape}, expected {shape}")
            object.__setattr__(self, name, arr)
        m = self.mesh
        ne, ng = shape
        n = m.n_dofs
        wg = m.wg
        c = self._c
        # dof of (element e, field F, Hermite index a=(node, deriv)): 4e + 4 node + 2F + deriv
        a_off = np.array([0, 1, 4, 5])
        dof = 4 * np.arange(ne)[:, None, None] + 2 * np.arange(2)[None, :, None] + a_off[None, None]
        c["res_idx"] = dof.reshape(-1)  # [e, F, a]
        # block c = (F1, F2) in the order hh, hφ, φh, φφ
        F1 = np.array([0, 0, 1, 1])
        F2 = np.array([0, 1, 0, 1])
        rows = dof[:, F1, :, None]  # [e, c, a, 1]
        cols = dof[:, F2, None, :]  # [e, c, 1, b]
        band = (KL + KU + rows - cols) * n + cols
        c["band_idx"] = band.reshape(-1)
        c["band_size"] = (2 * KL + KU + 1) * n
        Kh = np.einsum("eg,ega,egb->eab", wg * self.EI, m.d2N, m.d2N)
        Kp = np.einsum("eg,ega,egb->eab", wg * self.GJ, m.dN, m.dN)
        Z = np.zeros_like(Kh)
        Kblocks = np.stack([Kh, Z, Z, Kp], axis=1)  # [e, c, a, b]
        c["Kh"], c["Kp"] = Kh, Kp
        c["K_band"] = np.bincount(c["band_idx"], Kblocks.ravel(), minlength=c["band_size"])
        ii = np.broadcast_to(rows, band.shape).ravel()
        jj = np.broadcast_to(cols, band.shape).ravel()
        from scipy.sparse import csr_matrix

        c["K_csr"] = csr_matrix((Kblocks.ravel(), (ii, jj)), shape=(n, n))
        # w_g N_a N_b, flattened over (a, b): [e, g, 16]
        c["NNw"] = (wg[:, :, None, None] * m.N[:, :, :, None] * m.N[:, :, None, :]).reshape(ne, ng, 16)
        # -∫ s u on the φ dofs: the derivative of R with respect to Mx
        bv = -np.einsum("eg,ega->ea", wg * self.force_shape, m.N)
        be = np.stack([np.zeros_like(bv), bv], axis=1)
        c["dR_dMx"] = np.bincount(c["res_idx"], be.ravel(), minlength=n)
        c["rho_g"] = self.line_density * GRAVITY
        # u -> value at Gauss points, one sparse matrix per field: [(e, g), dof]
        from scipy.sparse import csr_matrix as _csr

        gi = np.broadcast_to(np.arange(ne * ng).reshape(ne, ng, 1), (ne, ng, 4)).ravel()
        for F, name in ((0, "G_h"), (1, "G_phi")):
            gj = np.broadcast_to(dof[:, F, None, :], (ne, ng, 4)).ravel()
            G = _csr((m.N.ravel(), (gi, gj)), shape=(ne * ng, n))
            c[name] = G
            c[name + "_Tw"] = _csr(G.T.multiply(wg.reshape(1, -1)))  # ∫ (.) N_a: [dof, (e, g)]
        c["inv_scale"] = 1.0 / np.tile(DOF_SCALES, n // 4)
        c["i0"] = int(np.argmin(np.abs(m.nodes)))
        c["dofs"] = dof  # [e, F, a]
        if self.profile is not None:
            xs, ws, cs = (np.ascontiguousarray(v, dtype=float) for v in self.profile)
            object.__setattr__(self, "profile", (xs, ws, cs))
            c["w_nodes"] = np.interp(m.nodes, xs, ws)
            c["c_nodes"] = np.interp(m.nodes, xs, cs)
            c.update(station_table(m, self.profile))

    @cached_property
    def _weight(self) -> float:
        """∫ ρ g dx [N]: the ski's weight."""
        return float(np.sum(self.mesh.wg * self._c["rho_g"]))

    @cached_property
    def _kernel_profile(self):
        """``(xg, nodal, prof, stations)`` of the compiled assembly (see
        :func:`skicarve.solvers._kernels.assembly.assemble`)."""
        c = self._c
        m = self.mesh
        if self.profile is None:
            return (
                m.xg,
                np.zeros((2, m.nodes.size)),
                np.array([[0.0, 1.0]] + [[0.0, 0.0]] * 2),
                np.zeros((4, 0)),
            )
        return (
            m.xg,
            np.vstack([c["c_nodes"], c["w_nodes"]]),
            np.vstack(self.profile),
            np.vstack([c["st_e"].astype(float), c["st_x"], c["st_jc"], c["st_jw"]]),
        )

    def section_at(self, x):
        """Half width w and camber c [m] at the points ``x`` [m] (needs ``profile``)."""
        xs, ws, cs = self.profile
        return np.interp(x, xs, ws), np.interp(x, xs, cs)

    def fields_at_gauss(self, u):
        """h [m], φ [rad] at the Gauss points for the dof vector ``u``, shape (ne, ng)."""
        c = self._c
        shape = self.mesh.xg.shape
        return (c["G_h"] @ u).reshape(shape), (c["G_phi"] @ u).reshape(shape)

    def dense(self, ab):
        """The dense matrix of band storage ``ab`` (for tests)."""
        n = ab.shape[1]
        A = np.zeros((n, n))
        for i in range(n):
            for j in range(max(0, i - KL), min(n, i + KU + 1)):
                A[i, j] = ab[KL + KU + i - j, j]
        return A


@dataclass(frozen=True, eq=False)
class BeamProblem:
    """The discrete problem: sections, a snow law and the skier's loads.

    Parameters
    ----------
    sections : BeamSections
    snow : SnowLaw
    Fz, My : float
        Skier normal force [N] and forward-lean torque [N m].
    Mx : float or None
        Fixed edging moment [N m], or ``None`` to solve for it from ``phi0``.
    phi0 : float or None
        Prescribed torsion angle φ(0) [rad] when ``Mx`` is None.
    backend : {"auto", "numba", "numpy"}
        The compiled kernels or the numpy code (:mod:`skicarve.solvers.backend`).
    """

    sections: BeamSections
    snow: SnowLaw
    Fz: float
    My: float = 0.0
    Mx: float | None = None
    phi0: float | None = None
    backend: Backend = "auto"
    skier_force: np.ndarray = field(init=False, repr=False)
    _any_kern: SimpleNamespace | None = field(init=False, repr=False)
    _kern: SimpleNamespace | None = field(init=False, repr=False)
    _kern_params: tuple[float, float] = field(init=False, repr=False)  # (k, e_y) for _kern

    def __post_init__(self):
        if (self.Mx is None) == (self.phi0 is None):
            raise ValueError("give exactly one of Mx and phi0")
        s = self.sections
        object.__setattr__(self, "skier_force", -self.Fz * s.force_shape - self.My * s.moment_shape)
        any_kern = kernels(self.backend)
        kern, params = _kernels_for(s, self.snow, any_kern)
        object.__setattr__(self, "_any_kern", any_kern)  # also for the line reaction alone
        object.__setattr__(self, "_kern", kern)  # the compiled assembly, or None
        object.__setattr__(self, "_kern_params", (0.0, math.inf) if params is None else params)
        # the contact-aware rule knows the kinks of the built-in laws (linear, yielding:
        # those with kernel parameters); any other law keeps the plain Gauss rule
        law = self.snow.kernel_parameters()
        object.__setattr__(self, "_ey", math.inf if law is None else float(law[1]))
        budget = (
            QUADRATURE_BUDGET * (abs(self.Fz) + s._weight)
            if s.profile is not None and law is not None
            else math.inf
        )
        object.__setattr__(self, "_budget", budget)
        object.__setattr__(self, "_info", np.zeros(1, np.int64))  # elements split, last assembly
        # (kink constant, budget, rule): the rule is 0 plain, 1 contact-aware (set_rule)
        object.__setattr__(self, "_par", np.array([_gauss_kink_constant(s.mesh.n_gauss), budget, 0.0]))
        if kern is not None:
            object.__setattr__(self, "_kargs", (*s._kernel_profile, self._par, self._info))

    @property
    def split_used(self) -> bool:
        """Whether the last assembly split an element (:func:`split_rule`)."""
        return bool(self._info[0])

    @property
    def contact_aware(self) -> bool:
        """Whether :meth:`assemble` integrates the snow terms by :func:`split_rule` (else
        by the plain Gauss rule); :func:`solve_newton` switches it on when needed."""
        return self._par[2] == 1.0

    def set_contact_aware(self, on: bool) -> None:
        self._par[2] = 1.0 if on else 0.0

    @property
    def can_split(self) -> bool:
        """Whether the contact-aware rule applies: the sections carry the ski profile it
        needs, and the law is a built-in one whose kinks it knows."""
        return math.isfinite(self._budget)

    def split_count(self, u) -> int:
        """How many elements :func:`split_rule` would split at the state ``u`` (0: the
        plain Gauss rule is within :data:`QUADRATURE_BUDGET` there)."""
        if not self.can_split:
            return 0
        if self._kern is not None:
            s = self.sections
            m = self.mesh
            k, ey = self._kern_params
            mode = self._par[2]
            try:
                return int(
                    self._kern.split_count(u, m.nodes, k, ey, m.N, s.camber, s.half_width, *self._kargs)
                )
            finally:
                self._par[2] = mode
        h, phi = self.fields_at_gauss(u)
        rule = self._rule(u, h, np.tan(phi))
        return 0 if rule[0] is None else int(rule[0].size)

    @property
    def mesh(self) -> HermiteMesh:
        return self.sections.mesh

    @property
    def dR_dMx(self) -> np.ndarray:
        """∂R/∂Mx (n_dofs,)."""
        return self.sections._c["dR_dMx"]

    def fields_at_gauss(self, u):
        """h, φ at the Gauss points for the dof vector ``u``, shape (ne, ng)."""
        return self.sections.fields_at_gauss(u)

    def loads_at_gauss(self, u, Mx):
        """Total line force f [N/m], line torque m [N], the snow reaction, φ and tan φ."""
        s = self.sections
        h, phi = self.fields_at_gauss(u)
        t = np.tan(phi)
        snow = line_reaction_with(self.snow, h + s.camber, t, s.half_width, self._any_kern)
        f = self.skier_force - s._c["rho_g"] * np.cos(phi) + snow.f
        mom = Mx * s.force_shape + snow.m
        return f, mom, snow, phi, t

    def _rigid(self, u):
        i0 = 4 * self.sections._c["i0"]
        r = np.empty_like(u)
        r[0::4] = u[i0] + u[i0 + 1] * self.mesh.nodes
        r[1::4] = u[i0 + 1]
        r[2::4] = u[i0 + 2]
        r[3::4] = 0.0
        return r

    def assemble(self, u, Mx, jacobian: bool = True):
        """Residual R (n_dofs,) and, if asked, the Jacobian ∂R/∂u in LAPACK band storage.

        Returns ``(R, ab)``; ``ab`` has shape ``(2 KL + KU + 1, n_dofs)`` as
        required by ``dgbtrf`` (``None`` without ``jacobian``).
        """
        R, ab, _ = self.assemble_checked(u, Mx, jacobian)
        return R, ab

    def assemble_checked(self, u, Mx, jacobian: bool = True):
        """:meth:`assemble` and ``status``: max |φ| [rad] over the nodes, or ``inf`` when R
        is not finite (what the Newton iteration checks at every trial point)."""
        s = self.sections
        c = s._c
        m = self.mesh
        ne, ng = m.xg.shape
        n = m.n_dofs
        if self._kern is not None:
            R = np.empty(n)
            abT = np.empty((n, 2 * KL + KU + 1))
            k, ey = self._kern_params
            status = self._kern.assemble(
                u,
                m.nodes,
                c["i0"],
                float(Mx),
                k,
                ey,
                m.N,
                m.wg,
                s.camber,
                s.half_width,
                self.skier_force,
                s.force_shape,
                c["rho_g"],
                c["Kh"],
                c["Kp"],
                R,
                abT,
                *self._kargs,
            )
            return R, (abT.T if jacobian else None), status
        f, mom, snow, phi, t = self.loads_at_gauss(u, Mx)
        # K annihilates rigid motions (h linear, φ constant) exactly; subtracting the rigid
        # motion of node 0 before the product removes most of the round-off of K u.
        R = c["K_csr"] @ (u - self._rigid(u)) - c["G_h_Tw"] @ f.ravel() - c["G_phi_Tw"] @ mom.ravel()
        split = self._split_snow(u, snow, phi, t, jacobian) if self.contact_aware else None
        self._info[0] = 0 if split is None else split[2]
        if split is not None:
            R -= split[0]
        status = float(np.max(np.abs(u[2::4]))) if np.all(np.isfinite(R)) else math.inf
        if not jacobian:
            return R, None, status
        sec2 = 1.0 + t * t
        C = np.empty((ne, 4, ng))
        C[:, 0] = -snow.df_da
        C[:, 1] = -(snow.df_dt * sec2 + c["rho_g"] * np.sin(phi))
        C[:, 2] = -snow.dm_da
        C[:, 3] = -snow.dm_dt * sec2
        blocks = np.matmul(C, c["NNw"])  # [e, c, 16]
        ab = np.bincount(c["band_idx"], blocks.ravel(), minlength=c["band_size"])
        ab += c["K_band"]
        if split is not None:
            ab += split[1]
        return R, ab.reshape(2 * KL + KU + 1, n), status

    def _rule(self, u, h, t):
        """:func:`split_rule` at the state u (h and tan φ at the Gauss points given)."""
        s = self.sections
        c = s._c

        def fields_at(x, e):
            hq, ph, _, _ = self._fields_in(u, x, e)
            w, cam = s.section_at(x)
            return hq + cam, np.tan(ph), w

        return split_rule(
            self.mesh,
            c,
            h + s.camber,
            t,
            s.half_width,
            u[0::4] + c["c_nodes"],
            np.tan(u[2::4]),
            c["w_nodes"],
            fields_at,
            self.snow.k,
            self._ey,
            self._budget,
        )

    def _fields_in(self, u, x, e):
        """h [m], φ [rad] at the points ``x`` of the elements ``e``."""
        m = self.mesh
        N = hermite_values((x - m.nodes[e]) / m.le[e], m.le[e])
        d = self.sections._c["dofs"][e]  # [p, F, a]
        return np.einsum("pa,pa->p", N, u[d[:, 0]]), np.einsum("pa,pa->p", N, u[d[:, 1]]), N, d

    def _split_snow(self, u, snow, phi, t, jacobian=True):
        """The contact-aware correction of the snow terms (:func:`split_rule`): the
        split rule's ∫ (f3, m3) N minus the plain rule's over the cut elements, as
        ``(ΔR_snow, Δab_flat, elements cut)`` (``R -= ΔR``, ``ab += Δab``), or None (no
        profile, no element cut)."""
        s = self.sections
        if not self.can_split:
            return None
        c = s._c
        m = self.mesh
        cut, eq, xq, wq = self._rule(u, (c["G_h"] @ u).reshape(m.xg.shape), t)
        if cut is None:
            return None
        h, ph, N, d = self._fields_in(u, xq, eq)
        w, cam = s.section_at(xq)
        tq = np.tan(ph)
        r = line_reaction_with(self.snow, h + cam, tq, w, self._any_kern)
        n = m.n_dofs
        # split rule on the cut elements minus their plain rule
        Nb = m.N[cut]  # [c, g, a]
        wb = m.wg[cut]
        db = c["dofs"][cut]  # [c, F, a]
        vals = np.concatenate(
            [
                ((wq * r.f)[:, None] * N).ravel(),
                ((wq * r.m)[:, None] * N).ravel(),
                -np.einsum("cg,cga->ca", wb * snow.f[cut], Nb).ravel(),
                -np.einsum("cg,cga->ca", wb * snow.m[cut], Nb).ravel(),
            ]
        )
        idx = np.concatenate([d[:, 0].ravel(), d[:, 1].ravel(), db[:, 0].ravel(), db[:, 1].ravel()])
        dR = np.bincount(idx, vals, minlength=n)
        if not jacobian:
            return dR, None, cut.size
        sec2 = 1.0 + tq * tq
        Cq = -np.stack([r.df_da, r.df_dt * sec2, r.dm_da, r.dm_dt * sec2], axis=1) * wq[:, None]
        NN = (N[:, :, None] * N[:, None, :]).reshape(-1, 16)
        bs = Cq[:, :, None] * NN[:, None, :]  # [p, c, 16]
        tb = t[cut]
        sb = 1.0 + tb * tb
        Cb = -np.stack(
            [snow.df_da[cut], snow.df_dt[cut] * sb, snow.dm_da[cut], snow.dm_dt[cut] * sb], axis=1
        )  # [c, comp, g]
        bb = np.matmul(Cb, c["NNw"][cut])  # [c, comp, 16]
        band = c["band_idx"].reshape(m.n_elements, 4, 16)
        dab = np.bincount(
            np.concatenate([band[eq].ravel(), band[cut].ravel()]),
            np.concatenate([bs.ravel(), -bb.ravel()]),
            minlength=c["band_size"],
        )
        return dR, dab, cut.size


def _kernels_for(sections: BeamSections, snow: SnowLaw, kern):
    """``(kern, (k, e_y))`` when the compiled kernels ``kern`` (None: the numpy code) can
    do this mesh and law (a built-in law, :data:`~skicarve.solvers._kernels.NG` Gauss
    points), else ``(None, None)``."""
    params = snow_kernel(snow, kern)
    if params is None or sections.mesh.n_gauss != NG:
        return None, None
    return kern, params


def snow_torque(sections: BeamSections, snow: SnowLaw, u: np.ndarray, *, backend: Backend = "auto") -> float:
    """∫ m3 dx [N m]: the snow's total torque about the ski axis for the dofs ``u``."""
    m = sections.mesh
    any_kern = kernels(backend)
    kern, params = _kernels_for(sections, snow, any_kern)
    if kern is not None:
        return float(kern.snow_torque(u, *params, m.N, m.wg, sections.camber, sections.half_width))
    h, phi = sections.fields_at_gauss(u)
    r = line_reaction_with(snow, h + sections.camber, np.tan(phi), sections.half_width, any_kern)
    return float(np.sum(m.wg * r.m))


@dataclass
class NewtonResult:
    """Outcome of :func:`solve_newton`."""

    u: np.ndarray
    Mx: float
    converged: bool
    message: str
    iterations: int
    damping: list[float]
    step_norms: list[float]
    #: whether the last assembly split elements at kinks of the snow reaction
    #: (:func:`split_rule`); the post-processing integrates contact-aware only then
    split: bool = True


def _scaled_norm(inv_scale, du, dMx, free_mx: bool):
    """Max norm of the step in the units of :data:`DOF_SCALES` (and MX_SCALE)."""
    v = float(np.max(np.abs(du * inv_scale)))
    if free_mx:
        v = max(v, abs(dMx) / MX_SCALE)
    return v if math.isfinite(v) else math.inf


def _max_dphi(du) -> float:
    """Largest change of φ [rad] at the nodes in the step ``du``."""
    return float(np.max(np.abs(du[2::4])))


#: Largest growth (pivots and Schur complements against max|diag J|) accepted from the
#: compiled LU without pivoting before the factorisation is redone with LAPACK's
#: partial pivoting.
MAX_GROWTH = 1e8


class _Factor:
    """A banded LU factorisation with the bordered (Mx, φ(0)) elimination.

    With the compiled kernels (:mod:`skicarve.solvers._kernels`) the band is factored
    without pivoting when that is safe (bounded growth), else, and always without
    them, by LAPACK ``dgbtrf`` with partial pivoting.
    """

    def __init__(self, problem: BeamProblem, ab):
        kern = problem._kern
        self.kern = None
        abT = ab.T
        if kern is not None and abT.flags.c_contiguous:
            lu = np.empty((abT.shape[0] // 4, 3, 4, 4))
            if kern.block_lu(abT, lu, MAX_GROWTH):
                self.kern, self.lu, self.ok = kern, lu, True
            else:
                logger.debug("block LU without pivoting refused (growth or zero pivot): dgbtrf")
        if self.kern is None:
            self.lu, self.piv, info = dgbtrf(ab, KL, KU, overwrite_ab=1)
            self.ok = info == 0
        self.free_mx = problem.Mx is None
        self.i_phi0 = 4 * problem.mesh.zero_node + 2 if self.free_mx else -1
        self.dR_dMx = problem.dR_dMx if self.free_mx else None
        self.inv_scale = problem.sections._c["inv_scale"]
        self.z2 = None  # J⁻¹ ∂R/∂Mx, once per factorisation (with the first step)

    def solve(self, b, c=None):
        """J⁻¹ b, or (J⁻¹ b, J⁻¹ c)."""
        if self.kern is not None:
            x = np.empty_like(b)
            y = np.empty_like(b)
            self.kern.block_solve(self.lu, b, b if c is None else c, x, y)
            return x if c is None else (x, y)
        if c is None:
            return dgbtrs(self.lu, KL, KU, b, self.piv)[0]
        X = dgbtrs(self.lu, KL, KU, np.column_stack([b, c]), self.piv)[0]
        return X[:, 0], X[:, 1]

    def step(self, R, r_phi):
        """Newton correction ``(dx, norm, dphi)`` for the residual R (and the constraint
        residual ``r_phi``): ``dx`` is ``du`` (n_dofs), followed by ``dMx`` when Mx is an
        unknown; its scaled max norm (:func:`_scaled_norm`) and the largest change of φ
        [rad] at the nodes."""
        n = R.size
        if self.kern is not None:
            dx = np.empty(n + 1 if self.free_mx else n)
            du = dx[:n]
            need = self.free_mx and self.z2 is None
            if need:
                self.z2 = np.empty_like(R)
            z2 = self.z2 if self.free_mx else du
            dMx, nrm, dphi = self.kern.newton_step(
                self.lu,
                R,
                self.dR_dMx if need else R,
                z2,
                need,
                self.i_phi0,
                r_phi,
                self.inv_scale,
                MX_SCALE,
                du,
            )
            if self.free_mx:
                dx[n] = dMx
            return dx, nrm, dphi
        if not self.free_mx:
            du = self.solve(-R)
            return du, _scaled_norm(self.inv_scale, du, 0.0, False), _max_dphi(du)
        if self.z2 is None:
            z1, self.z2 = self.solve(-R, self.dR_dMx)
        else:
            z1 = self.solve(-R)
        z2 = self.z2
        cz2 = z2[self.i_phi0]
        dx = np.empty(n + 1)
        if cz2 == 0.0:
            dx[:] = np.nan
            return dx, math.inf, math.inf
        dMx = (z1[self.i_phi0] + r_phi) / cz2
        du = dx[:n]
        np.subtract(z1, z2 * dMx, out=du)
        dx[n] = dMx
        return dx, _scaled_norm(self.inv_scale, du, dMx, True), _max_dphi(du)


class _FESystem:
    """The FE problem as a :class:`~skicarve.solvers.newton.NewtonSystem`: the unknowns
    ``x`` are the dofs ``u``, followed by Mx when it is solved for (from φ(0) = φ0)."""

    growth = 4.0
    simplified_test = True
    roundoff_step = ROUNDOFF_STEP
    bad_start = "non-finite residual or Jacobian"

    def __init__(self, problem: BeamProblem):
        self.problem = problem
        self.n = problem.mesh.n_dofs
        self.free_mx = problem.Mx is None
        self.i_phi0 = 4 * problem.mesh.zero_node + 2 if self.free_mx else -1
        self.phi0 = 0.0 if problem.phi0 is None else float(problem.phi0)
        self.Mx = 0.0 if problem.Mx is None else float(problem.Mx)
        self.inv_scale = problem.sections._c["inv_scale"]

    def evaluate(self, x, trial):
        """``(R, ab)``, or None when R is not finite, or on a trial, when |φ| reaches
        :data:`~skicarve.solvers.newton.PHI_GUARD` (about 89°)."""
        if self.free_mx:
            R, ab, status = self.problem.assemble_checked(x[: self.n], x[self.n])
        else:
            R, ab, status = self.problem.assemble_checked(x, self.Mx)
        if status < PHI_GUARD if trial else math.isfinite(status):
            return R, ab
        return None

    def factorise(self, ev):
        fac = _Factor(self.problem, ev[1])
        if not fac.ok:
            return None, (
                "singular Jacobian (the ski has lost contact with the snow, or the load cannot be balanced)"
            )
        return fac, None

    def step(self, fac, ev, x):
        return fac.step(ev[0], x[self.i_phi0] - self.phi0 if self.free_mx else 0.0)

    def norm(self, v):
        if self.free_mx:
            return _scaled_norm(self.inv_scale, v[: self.n], v[self.n], True)
        return _scaled_norm(self.inv_scale, v, 0.0, False)


def solve_newton(
    problem: BeamProblem,
    u0: np.ndarray,
    Mx0: float,
    *,
    tol: float = 1e-7,
    max_iter: int = 60,
    lambda_min: float = 1e-4,
) -> NewtonResult:
    """Damped Newton (:func:`_newton`) with the plain Gauss rule, then, if the kinks of the
    snow reaction at the solution need it (:meth:`BeamProblem.split_count`), on with the
    contact-aware rule (:func:`split_rule`) from there: most equilibria need no split,
    and checking once at the end costs less than tracking the kinks at every iteration.

    Never raises on non-convergence; the result says what happened.
    """
    problem.set_contact_aware(False)
    res = _newton(problem, u0, Mx0, tol=tol, max_iter=max_iter, lambda_min=lambda_min)
    res.split = False
    if not res.converged or problem.split_count(res.u) == 0:
        return res
    problem.set_contact_aware(True)
    try:
        more = _newton(problem, res.u, res.Mx, tol=tol, max_iter=max_iter, lambda_min=lambda_min)
    finally:
        problem.set_contact_aware(False)
    more.iterations += res.iterations
    more.damping = res.damping + more.damping
    more.step_norms = res.step_norms + more.step_norms
    more.split = True
    return more


def _newton(
    problem: BeamProblem,
    u0: np.ndarray,
    Mx0: float,
    *,
    tol: float = 1e-7,
    max_iter: int = 60,
    lambda_min: float = 1e-4,
) -> NewtonResult:
    """The FE equilibrium by the damped Newton method of :mod:`skicarve.solvers.newton`
    (Deuflhard's natural-monotonicity test), in the scaled max norm of
    :data:`DOF_SCALES` (and MX_SCALE), with the updates of φ limited to 0.5 rad per step
    and the simplified-correction convergence test.

    Never raises on non-convergence; the result says what happened.
    """
    system = _FESystem(problem)
    u = np.array(u0, float)
    x0 = np.append(u, float(Mx0)) if system.free_mx else u
    out = damped_newton(system, x0, tol=tol, max_iter=max_iter, lambda_min=lambda_min)
    if system.free_mx:
        u, Mx = out.x[: system.n], float(out.x[system.n])
    else:
        u, Mx = out.x, system.Mx
    # split: whether the last assembly split elements (unknown, so True, when not converged)
    return NewtonResult(
        u,
        Mx,
        out.converged,
        out.message,
        out.iterations,
        out.damping,
        out.norms,
        problem.split_used if out.converged else True,
    )
