"""Compiled kink tracking of the contact-aware Gauss rule
(:func:`skicarve.solvers.fem.split_rule`): the kink functions at a point, the choice and
location of the kinks to split at, and the snow terms of the pieces of a split element.

Used by :func:`skicarve.solvers._kernels.assembly.assemble`; the layout is that of
:mod:`skicarve.solvers.fem`.
"""

import math

import numpy as np

from . import KL, KU, NG
from ._jit import jit
from .line import _law_section

_U = np.uint64  # cast of an index known to be >= 0 (see linalg.block_lu)


_GX, _GW = np.polynomial.legendre.leggauss(NG)
_GX = 0.5 * (_GX + 1.0)  # on [0, 1]
_GW = 0.5 * _GW
#: Most iterations and tolerance (relative to the element) of the kink search (as fem).
KINK_ITERATIONS = 8
KINK_XTOL = 1e-6


@jit
def _interp1(x, xs, v):
    """``np.interp(x, xs, v)`` for one point (xs increasing)."""
    n = xs.size
    if x <= xs[0]:
        return v[0]
    if x >= xs[_U(n - 1)]:
        return v[_U(n - 1)]
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if xs[_U(mid)] <= x:
            lo = mid
        else:
            hi = mid
    s = (x - xs[_U(lo)]) / (xs[_U(hi)] - xs[_U(lo)])
    return v[_U(lo)] + s * (v[_U(hi)] - v[_U(lo)])


@jit
def _point_fields(u, e, x0, x1, x):
    """h [m], φ [rad] and the four Hermite values at ``x`` in element ``e`` = [x0, x1]."""
    le = x1 - x0
    xi = (x - x0) / le
    x2 = xi * xi
    x3 = x2 * xi
    n0 = 1.0 - 3.0 * x2 + 2.0 * x3
    n1 = le * (xi - 2.0 * x2 + x3)
    n2 = 3.0 * x2 - 2.0 * x3
    n3 = le * (x3 - x2)
    b = 4 * e
    h = n0 * u[_U(b)] + n1 * u[_U(b + 1)] + n2 * u[_U(b + 4)] + n3 * u[_U(b + 5)]
    phi = n0 * u[_U(b + 2)] + n1 * u[_U(b + 3)] + n2 * u[_U(b + 6)] + n3 * u[_U(b + 7)]
    return h, phi, n0, n1, n2, n3


@jit
def _kink_value(u, e, x0, x1, x, j, ey, xs, ws, cs):
    """Function ``j`` of :func:`skicarve.solvers.fem.kink_functions` at ``x`` in element e."""
    h, phi, _, _, _, _ = _point_fields(u, e, x0, x1, x)
    a = h + _interp1(x, xs, cs)
    tw = abs(math.tan(phi)) * _interp1(x, xs, ws)
    v = (tw if j % 2 == 0 else -tw) - a
    return v - ey if j >= 2 else v


@jit
def _snow_piece(u, e, x0, x1, p0, p1, sign, k, ey, xs, ws, cs, re, jb):
    """Add ``sign`` times the NG-point Gauss rule on [p0, p1] of the snow terms of element
    e = [x0, x1] to its residual ``re`` (8) and Jacobian blocks ``jb`` (4, 4, 4)."""
    L = p1 - p0
    if L <= 0.0:
        return
    for g in range(NG):
        x = p0 + L * _GX[g]
        wq = sign * L * _GW[g]
        h, phi, n0, n1, n2, n3 = _point_fields(u, e, x0, x1, x)
        t = math.tan(phi)
        sf, sm, dfa, dft, dmt, _ = _law_section(k, ey, h + _interp1(x, xs, cs), t, _interp1(x, xs, ws))
        sec2 = 1.0 + t * t
        nv = (n0, n1, n2, n3)
        c0 = -dfa * wq
        c1 = -dft * sec2 * wq
        c2 = -dft * wq
        c3 = -dmt * sec2 * wq
        for ia in range(4):
            ra = ia + (ia & 2)
            re[_U(ra)] -= wq * sf * nv[ia]
            re[_U(ra + 2)] -= wq * sm * nv[ia]
            for ib in range(4):
                nn = nv[ia] * nv[ib]
                jb[0, ia, ib] += c0 * nn
                jb[1, ia, ib] += c1 * nn
                jb[2, ia, ib] += c2 * nn
                jb[3, ia, ib] += c3 * nn


@jit
def falsi_point(xa, xb, fa, fb):
    """The regula falsi point of the bracket ``[xa, xb]`` with values ``fa, fb`` (``xb``
    where they are equal), clipped to the bracket: the first half of a step of the
    Illinois method (:func:`skicarve.solvers.contact_rule._locate_kinks`)."""
    d = fb - fa
    xc = xb - fb * (xb - xa) / d if d != 0.0 else xb
    return min(max(xc, min(xa, xb)), max(xa, xb))


@jit
def illinois_update(xa, xb, fa, fb, xc, fc):
    """The second half of the Illinois step: the bracket ``(xa, xb, fa, fb)`` after the
    value ``fc`` at the point ``xc`` of :func:`falsi_point` (``xc`` becomes ``xb``; the
    retained end's value is halved when ``fc`` has the sign of ``fb``), and the step
    ``|xc - xb|`` [m]. Shared by :func:`_select_kinks` and ``status._locate``."""
    if (fc > 0.0) == (fb > 0.0):
        fa = 0.5 * fa
    else:
        xa = xb
        fa = fb
    return xa, xc, fa, fc, abs(xc - xb)


@jit
def _select_kinks(u, nodes, ey, xg, nc, c_e, c_i, c_j, bound, C, tmax, stations, budget, xs, ws, cs):
    """The kinks to split at, sorted along x, and their elements: the choice of
    :func:`skicarve.solvers.fem.split_rule` (same bounds, same budget rule), from the ``nc``
    contact candidates (element, sample, function, bound without the factor C_e) found
    by :func:`assemble` and the stations."""
    ns = NG + 2
    nst = stations.shape[1]
    nb = nc
    for c in range(nb):
        bound[c] *= C[c_e[c]]
    for s in range(nst):
        e = int(stations[0, s])
        c_e[nc] = e
        bound[nc] = C[e] * (stations[2, s] + tmax[e] * stations[3, s])
        nc += 1
    total = 0.0
    for c in range(nc):
        total += bound[c]
    if not total > budget:
        return np.empty(0), np.empty(0, np.int64)
    order = np.argsort(bound[:nc], kind="mergesort")
    flag = np.ones(nc, np.bool_)
    acc = 0.0
    for r in range(nc):
        acc += bound[order[r]]
        if acc <= budget:
            flag[order[r]] = False
        else:
            break
    nflag = 0
    for c in range(nc):
        if flag[c]:
            nflag += 1
    kx = np.empty(nflag)
    ke = np.empty(nflag, np.int64)
    m = 0
    x_tol = math.inf
    for e in range(nodes.size - 1):
        x_tol = min(x_tol, KINK_XTOL * (nodes[_U(e + 1)] - nodes[_U(e)]))
    for c in range(nc):
        if not flag[c]:
            continue
        e = c_e[c]
        if c < nb:
            q = c_i[c]
            j = c_j[c]
            x0 = nodes[_U(e)]
            x1 = nodes[_U(e + 1)]
            xa = x0 if q == 0 else xg[_U(e), _U(q - 1)]
            xb = x1 if q + 1 == ns - 1 else xg[_U(e), _U(q)]
            fa = _kink_value(u, e, x0, x1, xa, j, ey, xs, ws, cs)
            fb = _kink_value(u, e, x0, x1, xb, j, ey, xs, ws, cs)
            # Illinois, as in fem.split_rule
            for _ in range(KINK_ITERATIONS):
                xc = falsi_point(xa, xb, fa, fb)
                fc = _kink_value(u, e, x0, x1, xc, j, ey, xs, ws, cs)
                xa, xb, fa, fb, step = illinois_update(xa, xb, fa, fb, xc, fc)
                if step <= x_tol:
                    break
            kx[m] = xb
        else:
            kx[m] = stations[1, c - nb]
        ke[m] = e
        m += 1
    # sorted by x, which orders them by element too (the elements are ordered along x)
    o = np.argsort(kx, kind="mergesort")
    return kx[o], ke[o]


@jit
def _candidate(c_e, c_i, c_j, bound, nc, e, q, j, df, dx):
    """Record a kink candidate (element, sample, function, |Δf|/Δx); returns nc + 1."""
    c_e[nc] = e
    c_i[nc] = q
    c_j[nc] = j
    bound[nc] = abs(df) / dx
    return nc + 1


@jit
def _add_element(R, abT, b, re, jb):
    """Add an element's residual ``re`` and Jacobian blocks ``jb`` [c, a, b] (block order
    hh, hφ, φh, φφ) to R and the band ``abT`` (the element's dofs ``b .. b + 7``)."""
    for r in range(8):
        R[_U(b + r)] += re[_U(r)]
    for ia in range(4):
        ra = b + ia + (ia & 2)
        for ib in range(4):
            cb = b + ib + (ib & 2)
            abT[_U(cb), _U(KL + KU + ra - cb)] += jb[0, ia, ib]
            abT[_U(cb + 2), _U(KL + KU + ra - cb - 2)] += jb[1, ia, ib]
            abT[_U(cb), _U(KL + KU + ra - cb + 2)] += jb[2, ia, ib]
            abT[_U(cb + 2), _U(KL + KU + ra - cb)] += jb[3, ia, ib]
