"""The post-processing of a solution in compiled passes: the loaded edge's geometry at
every post point (what :func:`skicarve.analyses.edge.edge_geometry` computes with numpy)
and the load integrals Q, ∫m, M and the contact area of the plain Gauss rule (what
``analyses.fields._load_integrals`` and ``_cumulative`` compute), for the status of an
equilibrium (its balance, depth and finiteness) and its fields.

The same operations in the same order as the numpy code (the sparse map of the dofs to
the fields row by row, the element sums over the Gauss points one at a time, the
cumulative sums left to right), so the two agree to round-off; ``tan φ`` is
``sin φ / cos φ`` as in :mod:`.edge` (within an ulp of ``np.tan``), and the turn radius is
that of :func:`.edge.trial_edge` (the same fit points and circle fit).
"""

import math

import numpy as np

from ._jit import jit
from .circle import fit_circle
from .edge import _fit_points, _row

_U = np.uint64  # cast of an index known to be >= 0 (see linalg.block_lu)


@jit
def edge_arrays(data, indices, indptr, u, x, nall, camber_all, w_all, i0, unit, iterations, out, grid):
    """``(phi_b, radius, depth)`` of the dofs ``u`` (φ at the binding [rad], the turn radius
    [m], NaN without edging, contact or circle, and the deepest point below the snow
    surface [m], NaN if any point is NaN), and the fields into ``out`` (6, nall): rows
    ``h, φ, a = h + c, t = tan φ, cos φ, pen_max = -a + |t| w`` at the ``nall`` post points
    (the grid x first), and ``grid`` (3, nx): rows ``h'``, the loaded edge's penetration
    ``e_edge`` and its projection ``Y`` on the grid x. ``(data, indices, indptr)``: the CSR
    grid operator of the discretisation (rows h, then φ at the post points, then h' on
    the grid); ``unit``: the fit points on [0, 1]."""
    nx = x.size
    phi_b = _row(data, indices, indptr, u, nall + i0)
    side = -1.0 if phi_b >= 0 else 1.0
    depth = -math.inf
    finite = True
    for p in range(nall):
        h = _row(data, indices, indptr, u, p)
        phi = _row(data, indices, indptr, u, nall + p)
        a = h + camber_all[_U(p)]
        c = math.cos(phi)
        sn = math.sin(phi)
        t = sn / c
        pen = -a + abs(t) * w_all[_U(p)]
        d = pen * c
        if d != d:
            finite = False
        elif d > depth:
            depth = d
        out[0, _U(p)] = h
        out[1, _U(p)] = phi
        out[2, _U(p)] = a
        out[3, _U(p)] = t
        out[4, _U(p)] = c
        out[5, _U(p)] = pen
        if p < nx:
            y_e = side * w_all[_U(p)]
            grid[1, _U(p)] = -(a + t * y_e)
            grid[2, _U(p)] = y_e * c - a * sn
    for p in range(nx):
        grid[0, _U(p)] = _row(data, indices, indptr, u, 2 * nall + p)
    if not finite:
        depth = math.nan
    if not abs(phi_b) > 1e-12:
        return phi_b, math.nan, depth
    xs = _fit_points(x, grid[1], unit)
    if xs.size == 0:
        return phi_b, math.nan, depth
    ys = np.interp(xs, x, grid[2])
    _, _, rr = fit_circle(xs, ys, iterations)
    return phi_b, (rr if math.isfinite(rr) else math.nan), depth


@jit
def load_integrals(f_all, m_all, rf, rm, dead, cos_all, s0, s1, Fz, My, Mx, nx, W, le, dE):
    """The total line force ``f_all`` [N/m] and torque ``m_all`` [N] at every post point (into
    the given arrays) from the snow's ``rf``, ``rm``, the dead load ``dead cos φ`` (``dead =
    -ρ g``) and the skier's loads ``Fz s0 + My s1``, ``Mx s0``; returns ``(Q, ∫m, M)`` [N,
    N m, N m] at the nodes of the post mesh: the element integrals with the weights ``W``
    (2, ne, ng) of ``fields._integral_weights`` over the Gauss points (after the ``nx``
    grid points), plus the corrections ``dE`` (2, 2, ne) of the contact-aware rule (zeros
    without), summed from the tail."""
    for i in range(f_all.size):
        f = dead[_U(i)] * cos_all[_U(i)] + rf[_U(i)]
        f -= Fz * s0[_U(i)]
        f -= My * s1[_U(i)]
        f_all[_U(i)] = f
        mm = Mx * s0[_U(i)]
        mm += rm[_U(i)]
        m_all[_U(i)] = mm
    ne, ng = W.shape[1], W.shape[2]
    Q = np.zeros(ne + 1)
    Nint = np.zeros(ne + 1)
    M = np.zeros(ne + 1)
    for e in range(ne):
        base = nx + e * ng
        e0f = W[0, _U(e), 0] * f_all[_U(base)]
        e0m = W[0, _U(e), 0] * m_all[_U(base)]
        e1f = W[1, _U(e), 0] * f_all[_U(base)]
        for g in range(1, ng):
            j = base + g
            e0f += W[0, _U(e), _U(g)] * f_all[_U(j)]
            e0m += W[0, _U(e), _U(g)] * m_all[_U(j)]
            e1f += W[1, _U(e), _U(g)] * f_all[_U(j)]
        e0f += dE[0, 0, _U(e)]
        e0m += dE[0, 1, _U(e)]
        e1f += dE[1, 0, _U(e)]
        M[_U(e + 1)] = M[_U(e)] + (Q[_U(e)] * le[_U(e)] + e1f)
        Q[_U(e + 1)] = Q[_U(e)] + e0f
        Nint[_U(e + 1)] = Nint[_U(e)] + e0m
    return Q, Nint, M
