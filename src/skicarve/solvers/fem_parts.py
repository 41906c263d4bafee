"""What :class:`skicarve.solvers.fem.BeamSections` precomputes that depends on the mesh
alone (:func:`_topology` per mesh size, :func:`_mesh_template` and :func:`_mesh_part` per
mesh) and its dict of parts, which builds what only the numpy path reads on first access
(:class:`_Parts`). Moved out of :mod:`skicarve.solvers.fem`, which re-exports the names."""

from __future__ import annotations

from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np

from ._kernels import KL, KU
from .mesh import CsrPattern, HermiteMesh

if TYPE_CHECKING:
    from .fem import BeamSections


#: Scales [m, -, rad, 1/m] of the dofs (h, h', φ, φ') in the step norm (Mx: MX_SCALE).
DOF_SCALES = np.array([1e-3, 1e-3, 1e-2, 1e-2])


@lru_cache(maxsize=16)
def _topology(ne: int, ng: int) -> dict:
    """What depends only on the numbers of elements and Gauss points: the dof, residual and
    band indices, and the sparsity patterns of K and of the Gauss-point operators."""
    n = 4 * (ne + 1)
    t: dict = {}
    # dof of (element e, field F, Hermite index a=(node, deriv)): 4e + 4 node + 2F + deriv
    a_off = np.array([0, 1, 4, 5])
    dof = 4 * np.arange(ne)[:, None, None] + 2 * np.arange(2)[None, :, None] + a_off[None, None]
    t["res_idx"] = dof.reshape(-1)  # [e, F, a]
    # block c = (F1, F2) in the order hh, hφ, φh, φφ
    F1 = np.array([0, 0, 1, 1])
    F2 = np.array([0, 1, 0, 1])
    rows = dof[:, F1, :, None]  # [e, c, a, 1]
    cols = dof[:, F2, None, :]  # [e, c, 1, b]
    band = (KL + KU + rows - cols) * n + cols
    t["band_idx"] = band.reshape(-1)
    t["band_size"] = (2 * KL + KU + 1) * n
    t["_K_pattern"] = CsrPattern(np.broadcast_to(rows, band.shape), np.broadcast_to(cols, band.shape), (n, n))
    # u -> value at Gauss points, one sparse matrix per field: [(e, g), dof], and its
    # weighted transpose ∫ (.) N_a: [dof, (e, g)]
    gi = np.broadcast_to(np.arange(ne * ng).reshape(ne, ng, 1), (ne, ng, 4))
    for F, name in ((0, "G_h"), (1, "G_phi")):
        gj = np.broadcast_to(dof[:, F, None, :], (ne, ng, 4))
        t["_" + name] = CsrPattern(gi, gj, (ne * ng, n))
        t["_" + name + "_Tw"] = CsrPattern(gj, gi, (n, ne * ng))
    t["inv_scale"] = 1.0 / np.tile(DOF_SCALES, n // 4)
    t["dofs"] = dof  # [e, F, a]
    for v in t.values():
        if isinstance(v, np.ndarray):
            v.flags.writeable = False
    return t


def _mesh_template(mesh: HermiteMesh, force_shape: np.ndarray, dR_dMx: np.ndarray | None = None) -> dict:
    """The parts of :class:`BeamSections` that depend on the mesh and the skier's force
    shape alone (band and residual indices, ∂R/∂Mx, the CSR pattern of K), cached on the
    mesh; the index arrays and sparsity patterns are shared by every mesh of the same size
    (:func:`_topology`). A new ski of a length already seen only computes its sections.
    The Gauss-point operators and the products of basis functions, which only the numpy
    assembly reads, are built on first use (:func:`_mesh_part`).

    ``dR_dMx``, if given, is that part computed by the caller by the same operations (the
    compiled discretisation of a new ski).

    The returned dict is shared: its arrays must not be modified."""
    cache = mesh._derived.setdefault("beam_sections", {})
    key = force_shape.tobytes()
    hit = cache.get(key)
    if hit is not None:
        return hit
    m = mesh
    n = m.n_dofs
    wg = m.wg
    topo = _topology(*m.xg.shape)
    c = {k: v for k, v in topo.items() if not k.startswith("_")}
    c["_K_pattern"] = topo["_K_pattern"]
    # -∫ s u on the φ dofs: the derivative of R with respect to Mx
    if dR_dMx is None:
        bv = -np.einsum("eg,ega->ea", wg * force_shape, m.N)
        be = np.stack([np.zeros_like(bv), bv], axis=1)
        dR_dMx = np.bincount(c["res_idx"], be.ravel(), minlength=n)
    c["dR_dMx"] = dR_dMx
    c["i0"] = int(np.argmin(np.abs(m.nodes)))
    for v in c.values():
        if isinstance(v, np.ndarray):
            v.flags.writeable = False
    cache[key] = c
    return c


def _mesh_part(mesh: HermiteMesh, name: str):
    """One part of :class:`BeamSections` that depends on the mesh alone and only the numpy
    path reads, built on first use and cached on the mesh: ``NNw`` (w_g N_a N_b over
    (a, b), [e, g, 16]) or a Gauss-point operator ``G_h``, ``G_phi`` (u -> the field at
    the Gauss points) and ``G_h_Tw``, ``G_phi_Tw`` (their weighted transposes ∫ (.) N_a)."""
    cache = mesh._derived.setdefault("beam_sections_parts", {})
    hit = cache.get(name)
    if hit is not None:
        return hit
    m = mesh
    ne, ng = m.xg.shape
    if name == "NNw":
        v = (m.wg[:, :, None, None] * m.N[:, :, :, None] * m.N[:, :, None, :]).reshape(ne, ng, 16)
        v.flags.writeable = False
    else:
        pattern = _topology(ne, ng)["_" + name]
        v = pattern.matrix(m.N * m.wg[:, :, None] if name.endswith("_Tw") else m.N)
    cache[name] = v
    return v


class _Parts(dict):
    """The precomputed parts of a :class:`BeamSections` (``_c``). Those only the numpy
    assembly reads (the stiffness as CSR and in band storage, the Gauss-point operators,
    the products of basis functions) are built on first access: the compiled Newton loop
    never asks for them, so a new ski's first solve does not pay for them."""

    def __init__(self, sections: BeamSections):
        super().__init__()
        self._sections = sections

    def __missing__(self, key):
        if key in ("K_csr", "K_band"):
            Kh, Kp = self["Kh"], self["Kp"]
            Z = np.zeros_like(Kh)
            Kblocks = np.stack([Kh, Z, Z, Kp], axis=1).ravel()  # [e, c, a, b]
            self["K_band"] = np.bincount(self["band_idx"], Kblocks, minlength=self["band_size"])
            self["K_csr"] = self["_K_pattern"].matrix(Kblocks)
            return self[key]
        if key in ("NNw", "G_h", "G_phi", "G_h_Tw", "G_phi_Tw"):
            value = self[key] = _mesh_part(self._sections.mesh, key)
            return value
        raise KeyError(key)
