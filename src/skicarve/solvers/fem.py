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
from functools import cached_property
from types import SimpleNamespace

import numpy as np

from ..model.constants import GRAVITY
from ..model.snow import SnowLaw
from ._kernels import KL, KU, NG
from .backend import Backend, kernels, line_reaction_with, snow_kernel
from .contact_rule import (
    KINK_ITERATIONS,
    KINK_XTOL,
    QUADRATURE_BUDGET,
    _gauss_kink_constant,
    kink_functions,
    problem_rule,
    split_rule,
    split_snow,
    station_table,
)
from .fem_newton import MAX_GROWTH, ROUNDOFF_STEP, NewtonResult, _Factor, _FESystem, _newton, solve_newton
from .fem_parts import DOF_SCALES, _mesh_part, _mesh_template, _Parts, _topology
from .mesh import HermiteMesh
from .newton import MX_SCALE, PHI_GUARD

# (the contact-aware rule, the Newton solver and the mesh parts of the sections live in
# .contact_rule, .fem_newton and .fem_parts; their names stay importable from here)
__all__ = [
    "DOF_SCALES",
    "KINK_ITERATIONS",
    "KINK_XTOL",
    "KL",
    "KU",
    "MAX_GROWTH",
    "MX_SCALE",
    "NG",
    "PHI_GUARD",
    "QUADRATURE_BUDGET",
    "ROUNDOFF_STEP",
    "BeamProblem",
    "BeamSections",
    "NewtonResult",
    "_FESystem",
    "_Factor",
    "_gauss_kink_constant",
    "_mesh_part",
    "_mesh_template",
    "_newton",
    "_topology",
    "kink_functions",
    "snow_torque",
    "solve_newton",
    "split_rule",
    "station_table",
]

logger = logging.getLogger(__name__)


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
    parts : dict, optional
        Parts the caller computed with the sections by the same operations (the compiled
        discretisation of a new ski, :mod:`skicarve.solvers._kernels.discretise`): the
        element stiffness ``Kh``, ``Kp`` (ne, 4, 4), ``rho_g``, ``dR_dMx``, and with
        ``profile`` the station table ``st_*``, ``w_nodes``, ``c_nodes`` and the
        compiled assembly's ``kernel_profile``. By default all are computed here.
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
    parts: dict | None = field(default=None, repr=False)
    _c: dict = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self):
        shape = self.mesh.xg.shape
        for name in ("half_width", "camber", "EI", "GJ", "line_density", "force_shape", "moment_shape"):
            arr = np.asarray(getattr(self, name), float)
            if arr.shape != shape:
                raise ValueError(f"{name} has shape {arr.shape}, expected {shape}")
            object.__setattr__(self, name, arr)
        m = self.mesh
        c = _Parts(self)  # K_csr, K_band, NNw and the Gauss-point operators: on first use
        object.__setattr__(self, "_c", c)
        pre = self.parts
        object.__setattr__(self, "parts", None)  # (kept in _c alone)
        if pre is not None:
            c.update(_mesh_template(m, self.force_shape, pre["dR_dMx"]))
            c.update((k, v) for k, v in pre.items() if k not in ("dR_dMx", "kernel_profile"))
            if "kernel_profile" in pre:
                self.__dict__["_kernel_profile"] = pre["kernel_profile"]
            return
        # what depends on the mesh (and the boot's force shape) alone: built once per mesh
        c.update(_mesh_template(m, self.force_shape))
        wg = m.wg
        c["Kh"] = np.einsum("eg,ega,egb->eab", wg * self.EI, m.d2N, m.d2N)
        c["Kp"] = np.einsum("eg,ega,egb->eab", wg * self.GJ, m.dN, m.dN)
        c["rho_g"] = self.line_density * GRAVITY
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
    _ey: float = field(init=False, repr=False)  # the law's kink (the contact-aware rule)
    _budget: float = field(init=False, repr=False)  # of the contact-aware rule [N]
    _info: np.ndarray = field(init=False, repr=False)
    _par: np.ndarray = field(init=False, repr=False)
    _kargs: tuple = field(init=False, repr=False)  # the kernels' arguments (only with _kern)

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
                    self._kern.split_count(
                        u, m.nodes, k, ey, m.N, s.camber, s.half_width, s.force_shape, *self._kargs
                    )
                )
            finally:
                self._par[2] = mode
        h, phi = self.fields_at_gauss(u)
        rule = problem_rule(self, u, h, np.tan(phi))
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
            args = (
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
            )
            if self._par[2] == 0.0:
                self._info[0] = 0
                status = self._kern.assemble_plain(*args)
            else:
                status = self._kern.assemble(*args, *self._kargs)
            return R, (abT.T if jacobian else None), status
        f, mom, snow, phi, t = self.loads_at_gauss(u, Mx)
        # K annihilates rigid motions (h linear, φ constant) exactly; subtracting the rigid
        # motion of node 0 before the product removes most of the round-off of K u.
        R = c["K_csr"] @ (u - self._rigid(u)) - c["G_h_Tw"] @ f.ravel() - c["G_phi_Tw"] @ mom.ravel()
        split = split_snow(self, u, snow, phi, t, jacobian) if self.contact_aware else None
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
