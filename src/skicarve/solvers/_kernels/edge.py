"""The loaded edge of a solution in one pass, for the trials of a turn-radius search: the
turn radius (the least-squares circle through the contact of the projected loaded edge)
and the depth below the snow surface, as :func:`skicarve.analyses.edge.edge_geometry`
computes them with numpy, without the fields the post-processing goes on with.

The same operations in the same order as the numpy code (the sparse map of the dofs to
the fields, the contact stretches with their ends interpolated where the edge's
penetration changes sign, the evenly spaced fit points, the circle fit of
:mod:`.circle`), so the two agree to round-off (``tan φ`` is ``sin φ / cos φ`` here: within an ulp).
"""

import math

import numpy as np

from ._jit import jit
from .circle import fit_circle

_U = np.uint64  # cast of an index known to be >= 0 (see linalg.block_lu)


@jit
def _row(data, indices, indptr, u, r):
    """Row ``r`` of the CSR matrix ``(data, indices, indptr)`` times ``u``."""
    s = 0.0
    for j in range(indptr[_U(r)], indptr[_U(r + 1)]):
        s += data[_U(j)] * u[_U(indices[_U(j)])]
    return s


@jit
def _fit_points(x, v, unit):
    """The evenly spaced fit points over the stretches of ``x`` where ``v > 0`` (as
    ``analyses.edge._edge_fit_points``); an empty array when they are shorter than four
    grid spacings."""
    nx = x.size
    ends = np.empty(nx + 2)
    m = 0
    if v[0] > 0:
        ends[0] = x[0]
        m = 1
    for i in range(nx - 1):
        if (v[_U(i)] > 0) != (v[_U(i + 1)] > 0):
            xi = x[_U(i)]
            ends[_U(m)] = xi + (x[_U(i + 1)] - xi) * v[_U(i)] / (v[_U(i)] - v[_U(i + 1)])
            m += 1
    if v[_U(nx - 1)] > 0:
        ends[_U(m)] = x[_U(nx - 1)]
        m += 1
    n_st = m // 2
    total = 0.0
    for k in range(n_st):
        total += ends[_U(2 * k + 1)] - ends[_U(2 * k)]
    if n_st == 0 or total < 4.0 * (x[_U(nx - 1)] - x[0]) / (nx - 1):
        return np.empty(0)
    xs = np.empty(unit.size)
    if n_st == 1:
        for p in range(unit.size):
            xs[_U(p)] = ends[0] + total * unit[_U(p)]
        return xs
    starts = np.empty(n_st)
    starts[0] = 0.0
    acc = 0.0
    for k in range(n_st - 1):
        acc += ends[_U(2 * k + 1)] - ends[_U(2 * k)]
        starts[_U(k + 1)] = acc
    k = 0
    for p in range(unit.size):
        s = total * unit[_U(p)]
        while k + 1 < n_st and starts[_U(k + 1)] <= s:
            k += 1
        xs[_U(p)] = ends[_U(2 * k)] + (s - starts[_U(k)])
    return xs


@jit
def _section_depth(data, indices, indptr, u, nall, camber_all, w_all, p):
    """``(depth, φ, cos φ, sin φ, a)`` of post point ``p``: its deepest point below the
    snow surface [m], ``(-a + |tan φ| w) cos φ``, as the numpy edge geometry computes it."""
    h = _row(data, indices, indptr, u, p)
    phi = _row(data, indices, indptr, u, nall + p)
    a = h + camber_all[_U(p)]
    c = math.cos(phi)
    sn = math.sin(phi)
    t = sn / c  # (not math.tan: one call fewer, within an ulp of it)
    return (-a + abs(t) * w_all[_U(p)]) * c, phi, c, sn, a


@jit
def _post_depth(data, indices, indptr, u, x, xp, nall, camber_all, w_all, phis, cs, sns, depth):
    """The deepest point [m] of ``depth`` (that of the grid points) and the post Gauss
    points at ``xp`` (sorted; NaN if any is NaN). Each point's depth
    ``d(φ) = -a cos φ + w |sin φ|`` is Lipschitz in φ with a constant ``≤ |a| + w``, so
    ``d ≤ d(φ_j) + |φ - φ_j| (|a| + w)`` with ``φ_j`` (cos, sin: ``cs``, ``sns``) at the
    grid point ``x_j`` just before it; only the points where that bound passes the
    deepest so far are computed exactly (with sin and cos, the cost of the pass): the
    same maximum, without the trigonometry at most points."""
    nx = x.size
    j = 0
    for q in range(nall - nx):
        p = nx + q
        xq = xp[_U(q)]
        while j + 1 < nx and x[_U(j + 1)] <= xq:
            j += 1
        phi = _row(data, indices, indptr, u, nall + p)
        a = _row(data, indices, indptr, u, p) + camber_all[_U(p)]
        w = w_all[_U(p)]
        lip = abs(a) + w
        bound = -a * cs[_U(j)] + w * abs(sns[_U(j)]) + abs(phi - phis[_U(j)]) * lip + 1e-9 * lip
        if bound <= depth:  # (False for a NaN: computed, and the NaN found)
            continue
        d = _section_depth(data, indices, indptr, u, nall, camber_all, w_all, p)[0]
        if d != d:
            return math.nan
        if d > depth:
            depth = d
    return depth


@jit
def trial_edge(data, indices, indptr, u, x, xp, nall, camber_all, w_all, i0, unit, iterations):
    """``(phi_b, radius, depth)`` of the dofs ``u``: φ at the binding [rad], the turn radius
    [m] (NaN without edging, contact or circle) and the deepest point below the snow
    surface [m]. ``(data, indices, indptr)``: the CSR grid operator of the
    discretisation (rows: h at the ``nall`` post points, then φ there; the grid x first,
    then the post Gauss points at ``xp``); ``unit``: the fit points on [0, 1]."""
    nx = x.size
    depth = -math.inf
    finite = True
    phi_b = _row(data, indices, indptr, u, nall + i0)
    side = -1.0 if phi_b >= 0 else 1.0
    e_edge = np.empty(nx)
    Y = np.empty(nx)
    phis = np.empty(nx)
    cs = np.empty(nx)
    sns = np.empty(nx)
    for p in range(nx):
        d, phi, c, sn, a = _section_depth(data, indices, indptr, u, nall, camber_all, w_all, p)
        if d != d:
            finite = False  # (np.max propagates a NaN)
        elif d > depth:
            depth = d
        y_e = side * w_all[_U(p)]
        e_edge[_U(p)] = -(a + (sn / c) * y_e)
        Y[_U(p)] = y_e * c - a * sn
        phis[_U(p)] = phi
        cs[_U(p)] = c
        sns[_U(p)] = sn
    if finite:
        depth = _post_depth(data, indices, indptr, u, x, xp, nall, camber_all, w_all, phis, cs, sns, depth)
    else:
        depth = math.nan
    if not abs(phi_b) > 1e-12:
        return phi_b, math.nan, depth
    xs = _fit_points(x, e_edge, unit)
    if xs.size == 0:
        return phi_b, math.nan, depth
    ys = np.interp(xs, x, Y)
    _, _, rr = fit_circle(xs, ys, iterations)
    return phi_b, (rr if math.isfinite(rr) else math.nan), depth
