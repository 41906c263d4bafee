"""Compiled FE assembly and block LU of :mod:`skicarve.solvers.fem`.

Their layout follows :mod:`skicarve.solvers.fem`: node-major dofs ``(h, h', φ, φ')``,
band storage with ``KL = KU = 7`` (:data:`skicarve.solvers._kernels.KL`).
"""

import math

import numpy as np

from . import KL, KU, NG
from ._jit import jit
from .line import _law_section

_U = np.uint64  # cast of an index known to be >= 0 (see block_lu)


@jit
def _gauss_fields(u, N, e, g):
    """h [m] and φ [rad] at Gauss point ``g`` of element ``e`` (cubic Hermite basis N)."""
    b = 4 * e
    h = 0.0
    phi = 0.0
    for ia in range(4):
        d = b + ia + (ia & 2)
        h += N[_U(e), _U(g), _U(ia)] * u[_U(d)]
        phi += N[_U(e), _U(g), _U(ia)] * u[_U(d + 2)]
    return h, phi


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
                d = fb - fa
                xc = xb - fb * (xb - xa) / d if d != 0.0 else xb
                xc = min(max(xc, min(xa, xb)), max(xa, xb))
                fc = _kink_value(u, e, x0, x1, xc, j, ey, xs, ws, cs)
                if (fc > 0.0) == (fb > 0.0):
                    fa = 0.5 * fa
                else:
                    xa = xb
                    fa = fb
                step = abs(xc - xb)
                xb = xc
                fb = fc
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


@jit
def _assemble_plain(
    u, nodes, i0, Mx, k, ey, N, wg, camber, half_width, skier_force, force_shape, rho_g, Kh, Kp, R, abT
):
    """:func:`assemble` with the plain Gauss rule (mode 0): the loop without the kink
    tracking, which costs ~10 % of it."""
    ne = wg.shape[0]
    ng = NG
    R[:] = 0.0
    abT[:, :] = 0.0
    ur = np.empty_like(u)
    h0, s0, p0 = u[4 * i0], u[4 * i0 + 1], u[4 * i0 + 2]
    for i in range(nodes.size):
        ur[_U(4 * i)] = u[_U(4 * i)] - (h0 + s0 * nodes[_U(i)])
        ur[_U(4 * i + 1)] = u[_U(4 * i + 1)] - s0
        ur[_U(4 * i + 2)] = u[_U(4 * i + 2)] - p0
        ur[_U(4 * i + 3)] = u[_U(4 * i + 3)]
    fw = np.empty(ng)  # w_g f at the Gauss points of an element
    mw = np.empty(ng)
    cg = np.empty((4, ng))  # -w_g ∂(f, m)/∂(h, φ) in the block order hh, hφ, φh, φφ
    re = np.empty(8)  # element residual, local dofs [h_i h'_i φ_i φ'_i h_j h'_j φ_j φ'_j]
    for e in range(ne):
        b = 4 * e
        for g in range(ng):
            h, phi = _gauss_fields(u, N, e, g)
            cphi = math.cos(phi)
            sphi = math.sin(phi)
            t = sphi / cphi
            a = h + camber[_U(e), _U(g)]
            sf, sm, dfa, dft, dmt, _ = _law_section(k, ey, a, t, half_width[_U(e), _U(g)])
            sec2 = 1.0 + t * t
            wq = wg[_U(e), _U(g)]
            fw[_U(g)] = wq * (skier_force[_U(e), _U(g)] - rho_g[_U(e), _U(g)] * cphi + sf)
            mw[_U(g)] = wq * (Mx * force_shape[_U(e), _U(g)] + sm)
            cg[_U(0), _U(g)] = -dfa * wq
            cg[_U(1), _U(g)] = -(dft * sec2 + rho_g[_U(e), _U(g)] * sphi) * wq
            cg[_U(2), _U(g)] = -dft * wq  # ∂m/∂a = ∂f/∂t
            cg[_U(3), _U(g)] = -dmt * sec2 * wq
        for ia in range(4):
            ra = ia + (ia & 2)
            sh = 0.0
            sp = 0.0
            for ib in range(4):
                cb = b + ib + (ib & 2)
                sh += Kh[_U(e), _U(ia), _U(ib)] * ur[_U(cb)]
                sp += Kp[_U(e), _U(ia), _U(ib)] * ur[_U(cb + 2)]
            for g in range(ng):
                sh -= fw[_U(g)] * N[_U(e), _U(g), _U(ia)]
                sp -= mw[_U(g)] * N[_U(e), _U(g), _U(ia)]
            re[_U(ra)] = sh
            re[_U(ra + 2)] = sp
        for r in range(8):
            R[_U(b + r)] += re[_U(r)]
        for ia in range(4):
            ra = b + ia + (ia & 2)
            for ib in range(4):
                cb = b + ib + (ib & 2)
                j0 = Kh[_U(e), _U(ia), _U(ib)]
                j1 = 0.0
                j2 = 0.0
                j3 = Kp[_U(e), _U(ia), _U(ib)]
                for g in range(ng):
                    nn = N[_U(e), _U(g), _U(ia)] * N[_U(e), _U(g), _U(ib)]
                    j0 += cg[_U(0), _U(g)] * nn
                    j1 += cg[_U(1), _U(g)] * nn
                    j2 += cg[_U(2), _U(g)] * nn
                    j3 += cg[_U(3), _U(g)] * nn
                abT[_U(cb), _U(KL + KU + ra - cb)] += j0
                abT[_U(cb + 2), _U(KL + KU + ra - cb - 2)] += j1
                abT[_U(cb), _U(KL + KU + ra - cb + 2)] += j2
                abT[_U(cb + 2), _U(KL + KU + ra - cb)] += j3
    status = 0.0
    for i in range(nodes.size):
        status = max(status, abs(u[_U(4 * i + 2)]))
    for i in range(R.size):
        if not math.isfinite(R[_U(i)]):
            return math.inf
    return status


@jit
def assemble(
    u,
    nodes,
    i0,
    Mx,
    k,
    ey,
    N,
    wg,
    camber,
    half_width,
    skier_force,
    force_shape,
    rho_g,
    Kh,
    Kp,
    R,
    abT,
    xg,
    nodal,
    prof,
    stations,
    par,
    info,
):
    """Residual ``R`` and banded Jacobian of :meth:`BeamProblem.assemble`, in place: the
    Galerkin weak form of docs/model.md §4 (Eq. 8 of Kaps et al. 2001), see :mod:`skicarve.fem`.

    The Jacobian goes to ``abT`` (n_dofs, 2 KL + KU + 1), the transpose of LAPACK's
    band storage: ``abT[j, KL + KU + i - j] = J[i, j]``, so ``abT.T`` is the LAPACK
    array in Fortran order (for the LAPACK fallback of :func:`block_lu`).

    Returns ``max |φ|`` over the nodes when all of R is finite, else ``inf`` (the checks
    of the Newton iteration). The mesh must have :data:`NG` Gauss points per element.

    K is applied to ``u`` minus the rigid motion of node ``i0`` (as in the numpy code:
    it removes most of the round-off of K u); ``ey`` is the yield penetration p_y/k [m]
    (``inf`` for the linear law);
    ``Kh``, ``Kp`` are the element stiffness matrices of bending and torsion.

    The snow terms are integrated contact-aware as in :func:`skicarve.solvers.fem.split_rule`
    (same bounds, same choice of the kinks to split): ``xg`` the Gauss points, ``nodal``
    (2, n_nodes) camber and half width at the nodes, ``prof`` (3, n_stations) the ski's
    stations with w and c, ``stations`` (4, m) the station table of the mesh (element,
    x, |Δc'|, |Δw'|), ``par = (C, budget, mode)`` the Gauss rule's kink constant, the error
    [N] the plain rule may leave and the mode: 0 the plain rule everywhere, 1 the
    contact-aware rule, 2 only count the elements it would split (R and abT are then
    zeros). ``info[0]`` receives the number of elements split. (Packed into few arrays:
    every argument costs ~0.5 µs of dispatch per call.)
    """
    c_nodes = nodal[0]
    w_nodes = nodal[1]
    xs = prof[0]
    ws = prof[1]
    cs = prof[2]
    kconst = par[0]
    budget = par[1]
    mode = int(par[2])  # 0 the plain rule, 1 contact-aware, 2 only count the elements to split
    track = mode >= 1
    full = mode <= 1
    if not track:
        info[0] = 0
        return _assemble_plain(
            u,
            nodes,
            i0,
            Mx,
            k,
            ey,
            N,
            wg,
            camber,
            half_width,
            skier_force,
            force_shape,
            rho_g,
            Kh,
            Kp,
            R,
            abT,
        )
    ne = wg.shape[0]
    ng = NG
    ur = np.empty_like(u)
    if full:  # (R and abT are not touched when only counting: they may be empty)
        R[:] = 0.0
        abT[:, :] = 0.0
        h0, s0, p0 = u[4 * i0], u[4 * i0 + 1], u[4 * i0 + 2]
        for i in range(nodes.size):
            ur[_U(4 * i)] = u[_U(4 * i)] - (h0 + s0 * nodes[_U(i)])
            ur[_U(4 * i + 1)] = u[_U(4 * i + 1)] - s0
            ur[_U(4 * i + 2)] = u[_U(4 * i + 2)] - p0
            ur[_U(4 * i + 3)] = u[_U(4 * i + 3)]
    # kink candidates of the contact-aware rule (fem.split_rule): the kink functions
    # ±|t| w - a (- ey) at the samples node, Gauss points, node of every element
    nf = 4 if math.isfinite(ey) else 2
    nmax = ne * (ng + 1) * nf
    c_e = np.empty(nmax + stations.shape[1], np.int64)
    c_i = np.empty(nmax, np.int64)
    c_j = np.empty(nmax, np.int64)
    bound = np.empty(nmax + stations.shape[1])
    C = np.empty(ne)
    tmax = np.empty(ne)
    nc = 0
    fw = np.empty(ng)  # w_g f at the Gauss points of an element
    mw = np.empty(ng)
    cg = np.empty((4, ng))  # -w_g ∂(f, m)/∂(h, φ) in the block order hh, hφ, φh, φφ
    re = np.empty(8)  # element residual, local dofs [h_i h'_i φ_i φ'_i h_j h'_j φ_j φ'_j]
    jb = np.empty((4, 4, 4))  # Jacobian blocks of an element [c, a, b]
    # the first node's kink functions
    yielding = math.isfinite(ey)
    tn = abs(math.tan(u[2]))
    an = u[0] + c_nodes[0]
    wn = w_nodes[0]
    xprev = nodes[0]
    f0p = tn * wn - an
    f1p = -tn * wn - an
    i0n = 0.0
    if f0p > 0.0:
        i0n = 2.0 * wn if f1p >= 0.0 else f0p / tn
    for e in range(ne):
        b = 4 * e
        i0e = i0n
        tm = tn
        for q in range(ng + 1):
            if q < ng:
                h, phi = _gauss_fields(u, N, e, q)
                if full:
                    cphi = math.cos(phi)
                    sphi = math.sin(phi)
                    t = sphi / cphi
                else:
                    t = math.tan(phi)
                a = h + camber[_U(e), _U(q)]
                w = half_width[_U(e), _U(q)]
                ta = abs(t)
                xcur = xg[_U(e), _U(q)]
                if full:
                    sf, sm, dfa, dft, dmt, _ = _law_section(k, ey, a, t, w)
                    sec2 = 1.0 + t * t
                    wq = wg[_U(e), _U(q)]
                    fw[_U(q)] = wq * (skier_force[_U(e), _U(q)] - rho_g[_U(e), _U(q)] * cphi + sf)
                    mw[_U(q)] = wq * (Mx * force_shape[_U(e), _U(q)] + sm)
                    cg[_U(0), _U(q)] = -dfa * wq
                    cg[_U(1), _U(q)] = -(dft * sec2 + rho_g[_U(e), _U(q)] * sphi) * wq
                    cg[_U(2), _U(q)] = -dft * wq  # ∂m/∂a = ∂f/∂t
                    cg[_U(3), _U(q)] = -dmt * sec2 * wq
            elif not track:
                break
            else:  # the element's second node
                ta = abs(math.tan(u[_U(b + 6)]))
                a = u[_U(b + 4)] + c_nodes[_U(e + 1)]
                w = w_nodes[_U(e + 1)]
                xcur = nodes[_U(e + 1)]
                tn = ta
            if not track:
                continue
            tw = ta * w
            g0 = tw - a  # the kink functions ±|t| w - a (- ey), fem.kink_functions
            g1 = -tw - a
            i0q = 0.0  # contact width
            if g0 > 0.0:
                i0q = 2.0 * w if g1 >= 0.0 else g0 / ta
            if i0q > i0e:
                i0e = i0q
            if ta > tm:
                tm = ta
            if (f0p > 0.0) != (g0 > 0.0):
                nc = _candidate(c_e, c_i, c_j, bound, nc, e, q, 0, g0 - f0p, xcur - xprev)
            if (f1p > 0.0) != (g1 > 0.0):
                nc = _candidate(c_e, c_i, c_j, bound, nc, e, q, 1, g1 - f1p, xcur - xprev)
            if yielding:
                if (f0p > ey) != (g0 > ey):
                    nc = _candidate(c_e, c_i, c_j, bound, nc, e, q, 2, g0 - f0p, xcur - xprev)
                if (f1p > ey) != (g1 > ey):
                    nc = _candidate(c_e, c_i, c_j, bound, nc, e, q, 3, g1 - f1p, xcur - xprev)
            f0p = g0
            f1p = g1
            xprev = xcur
            if q == ng:
                i0n = i0q
        le = nodes[_U(e + 1)] - nodes[_U(e)]
        C[e] = kconst * k * i0e * le * le
        tmax[e] = tm
        if not full:
            continue
        for ia in range(4):
            ra = ia + (ia & 2)
            sh = 0.0
            sp = 0.0
            for ib in range(4):
                cb = b + ib + (ib & 2)
                sh += Kh[_U(e), _U(ia), _U(ib)] * ur[_U(cb)]
                sp += Kp[_U(e), _U(ia), _U(ib)] * ur[_U(cb + 2)]
            for g in range(ng):
                sh -= fw[_U(g)] * N[_U(e), _U(g), _U(ia)]
                sp -= mw[_U(g)] * N[_U(e), _U(g), _U(ia)]
            re[_U(ra)] = sh
            re[_U(ra + 2)] = sp
        for r in range(8):
            R[_U(b + r)] += re[_U(r)]
        for ia in range(4):
            ra = b + ia + (ia & 2)
            for ib in range(4):
                cb = b + ib + (ib & 2)
                j0 = Kh[_U(e), _U(ia), _U(ib)]
                j1 = 0.0
                j2 = 0.0
                j3 = Kp[_U(e), _U(ia), _U(ib)]
                for g in range(ng):
                    nn = N[_U(e), _U(g), _U(ia)] * N[_U(e), _U(g), _U(ib)]
                    j0 += cg[_U(0), _U(g)] * nn
                    j1 += cg[_U(1), _U(g)] * nn
                    j2 += cg[_U(2), _U(g)] * nn
                    j3 += cg[_U(3), _U(g)] * nn
                abT[_U(cb), _U(KL + KU + ra - cb)] += j0
                abT[_U(cb + 2), _U(KL + KU + ra - cb - 2)] += j1
                abT[_U(cb), _U(KL + KU + ra - cb + 2)] += j2
                abT[_U(cb + 2), _U(KL + KU + ra - cb)] += j3
    # the contact-aware rule: in the elements split, the split rule's snow terms minus
    # the plain rule's
    info[0] = 0
    if not track:
        nk = 0
        kx = np.empty(0)
        ke = np.empty(0, np.int64)
    else:
        kx, ke = _select_kinks(
            u, nodes, ey, xg, nc, c_e, c_i, c_j, bound, C, tmax, stations, budget, xs, ws, cs
        )
        nk = kx.size
    if not full:
        for i in range(nk):
            if i == 0 or ke[_U(i)] != ke[_U(i - 1)]:
                info[0] += 1
        return 0.0
    ik = 0
    while ik < nk:
        e = ke[_U(ik)]
        info[0] += 1
        re.fill(0.0)
        jb.fill(0.0)
        x0 = nodes[_U(e)]
        x1 = nodes[_U(e + 1)]
        _snow_piece(u, e, x0, x1, x0, x1, -1.0, k, ey, xs, ws, cs, re, jb)
        pa = x0
        while ik < nk and ke[_U(ik)] == e:
            _snow_piece(u, e, x0, x1, pa, kx[_U(ik)], 1.0, k, ey, xs, ws, cs, re, jb)
            pa = kx[_U(ik)]
            ik += 1
        _snow_piece(u, e, x0, x1, pa, x1, 1.0, k, ey, xs, ws, cs, re, jb)
        _add_element(R, abT, 4 * e, re, jb)
    status = 0.0
    for i in range(nodes.size):
        status = max(status, abs(u[_U(4 * i + 2)]))
    for i in range(R.size):
        if not math.isfinite(R[_U(i)]):
            return math.inf
    return status


@jit
def split_count(u, nodes, k, ey, N, camber, half_width, xg, nodal, prof, stations, par, info):
    """The number of elements the contact-aware rule would split at ``u`` (into
    ``info[0]``): :func:`assemble` in its counting mode, with fewer arguments (each costs
    dispatch time)."""
    par[2] = 2.0
    assemble(
        u,
        nodes,
        0,
        0.0,
        k,
        ey,
        N,
        camber,
        camber,
        half_width,
        camber,
        camber,
        camber,
        N,
        N,
        np.empty(0),
        np.empty((0, 2 * KL + KU + 1)),
        xg,
        nodal,
        prof,
        stations,
        par,
        info,
    )
    return info[0]


@jit
def snow_torque(u, k, ey, N, wg, camber, half_width):
    """∫ m3 dx [N m] of the snow reaction (as fem.snow_torque; :data:`NG` Gauss points)."""
    ne = wg.shape[0]
    ng = NG
    total = 0.0
    for e in range(ne):
        for g in range(ng):
            h, phi = _gauss_fields(u, N, e, g)
            sm = _law_section(k, ey, h + camber[_U(e), _U(g)], math.tan(phi), half_width[_U(e), _U(g)])[1]
            total += wg[_U(e), _U(g)] * sm
    return total


@jit
def block_lu(abT, lu, max_growth):
    """Block LU factorisation, without pivoting, of the band matrix ``abT`` (layout of
    :func:`assemble`) seen as block tridiagonal with the 4x4 blocks of the nodes.

    With node-major dofs the Jacobian is exactly block tridiagonal: ``A[i, i±1]`` couple
    the nodes of one element. Block elimination ``S_0 = A_00``, ``L_i = A[i, i-1]
    S_{i-1}⁻¹``, ``S_i = A_ii - L_i A[i-1, i]`` makes the same pivots as the scalar
    elimination without pivoting, in fixed 4x4 loops that the compiler unrolls.
    Into ``lu`` (n_nodes, 3, 4, 4): ``[i, 0] = S_i⁻¹``, ``[i, 1] = L_i``, ``[i, 2] =
    A[i, i+1]``.

    Gaussian elimination without pivoting is backward stable when the growth of the
    entries stays bounded; the FE Jacobian is a stiffness matrix (symmetric, positive
    semi-definite) plus a much smaller snow term, where it does. Returns False, and
    the caller factors with LAPACK's partially pivoted ``dgbtrf`` instead, when a
    pivot is zero or not finite, or when a pivot or an entry of a Schur complement
    ``S_i`` outgrows ``max_growth`` times the largest diagonal entry of the matrix.

    Indices are cast to unsigned (``_U``) in the loops: numba then skips the
    negative-index wrap-around, which halves the time.
    """
    n, wd = abT.shape
    nn = n // 4
    d = KL + KU  # abT[j, d + i - j] = A[i, j]
    amax = 0.0  # the largest diagonal entry: the largest entry of a semi-definite matrix
    for j in range(n):
        amax = max(amax, abs(abT[_U(j), _U(d)]))
    if not (amax > 0.0 and math.isfinite(amax)):
        return False
    limit = max_growth * amax
    S = np.empty((4, 4))
    T = np.empty((4, 4))
    for i in range(nn):
        r = 4 * i
        for a in range(4):
            for b in range(4):
                S[_U(a), _U(b)] = abT[_U(r + b), _U(d + a - b)]
        if i > 0:
            q = r - 4
            for a in range(4):  # L_i = A[i, i-1] S_{i-1}⁻¹
                for b in range(4):
                    acc = 0.0
                    for c in range(4):
                        acc += abT[_U(q + c), _U(d + 4 + a - c)] * lu[_U(i - 1), 0, _U(c), _U(b)]
                    lu[_U(i), 1, _U(a), _U(b)] = acc
            for a in range(4):  # S_i = A_ii - L_i A[i-1, i]
                for b in range(4):
                    acc = S[_U(a), _U(b)]
                    for c in range(4):
                        acc -= lu[_U(i), 1, _U(a), _U(c)] * lu[_U(i - 1), 2, _U(c), _U(b)]
                    S[_U(a), _U(b)] = acc
        if i + 1 < nn:
            for a in range(4):
                for b in range(4):
                    lu[_U(i), 2, _U(a), _U(b)] = abT[_U(r + 4 + b), _U(d + a - 4 - b)]
        for a in range(4):
            for b in range(4):
                if not abs(S[_U(a), _U(b)]) <= limit:  # growth, or not finite
                    return False
                T[_U(a), _U(b)] = 1.0 if a == b else 0.0
        for k in range(4):  # S_i⁻¹ by Gauss–Jordan, pivots in order (no pivoting)
            p = S[_U(k), _U(k)]
            if p == 0.0 or not abs(p) <= limit:
                return False
            ip = 1.0 / p
            for b in range(4):
                S[_U(k), _U(b)] *= ip
                T[_U(k), _U(b)] *= ip
            for a in range(4):
                if a != k:
                    g = S[_U(a), _U(k)]
                    for b in range(4):
                        S[_U(a), _U(b)] -= g * S[_U(k), _U(b)]
                        T[_U(a), _U(b)] -= g * T[_U(k), _U(b)]
        for a in range(4):
            for b in range(4):
                lu[_U(i), 0, _U(a), _U(b)] = T[_U(a), _U(b)]
    return True


@jit
def block_solve(lu, b, c, x, y):
    """Solve ``A x = b`` and ``A y = c`` with the factors of :func:`block_lu`.

    Two right-hand sides in one sweep (the Newton step and J⁻¹ ∂R/∂Mx): the sweep is
    bound by the latency of its recurrence, so the second one costs little. ``y`` may
    be ``c`` (solved in place); ``x`` must not alias ``b``.
    """
    nn = lu.shape[0]
    for i in range(nn):  # forward: z_i = b_i - L_i z_{i-1}
        r = 4 * i
        for a in range(4):
            sx = b[_U(r + a)]
            sy = c[_U(r + a)]
            if i > 0:
                for k in range(4):
                    lk = lu[_U(i), 1, _U(a), _U(k)]
                    sx -= lk * x[_U(r - 4 + k)]
                    sy -= lk * y[_U(r - 4 + k)]
            x[_U(r + a)] = sx
            y[_U(r + a)] = sy
    tx = np.empty(4)
    ty = np.empty(4)
    for i in range(nn - 1, -1, -1):  # backward: x_i = S_i⁻¹ (z_i - A[i, i+1] x_{i+1})
        r = 4 * i
        for a in range(4):
            sx = x[_U(r + a)]
            sy = y[_U(r + a)]
            if i + 1 < nn:
                for k in range(4):
                    uk = lu[_U(i), 2, _U(a), _U(k)]
                    sx -= uk * x[_U(r + 4 + k)]
                    sy -= uk * y[_U(r + 4 + k)]
            tx[_U(a)] = sx
            ty[_U(a)] = sy
        for a in range(4):
            sx = 0.0
            sy = 0.0
            for k in range(4):
                dk = lu[_U(i), 0, _U(a), _U(k)]
                sx += dk * tx[_U(k)]
                sy += dk * ty[_U(k)]
            x[_U(r + a)] = sx
            y[_U(r + a)] = sy


@jit
def newton_step(lu, R, dR_dMx, z2, need_z2, i_phi, r_phi, inv_scale, mx_scale, du):
    """The bordered Newton correction of :class:`skicarve.fem._Factor` in one call, with
    the factors of :func:`block_lu`.

    Solves ``J z1 = -R`` (and ``J z2 = ∂R/∂Mx`` into ``z2`` when ``need_z2``), then,
    when ``i_phi >= 0`` (Mx unknown, fixed by φ(0)), ``dMx = (z1[i_phi] + r_phi) /
    z2[i_phi]`` and ``du = z1 - dMx z2``; else ``du = z1``, ``dMx = 0``. Returns
    ``(dMx, norm, max |dφ|)`` with the scaled max norm of the step (``inf`` if not
    finite) and the largest change of φ at the nodes.
    """
    n = R.size
    b = np.empty(n)
    for i in range(n):
        b[_U(i)] = -R[_U(i)]
    if need_z2:
        block_solve(lu, b, dR_dMx, du, z2)
    else:
        block_solve(lu, b, b, du, b)  # the unneeded second solve goes in place
    dMx = 0.0
    norm = 0.0
    if i_phi >= 0:
        cz2 = z2[i_phi]
        if cz2 == 0.0:
            return math.nan, math.inf, math.inf
        dMx = (du[i_phi] + r_phi) / cz2
        if not math.isfinite(dMx):
            return dMx, math.inf, math.inf
        for i in range(n):
            du[_U(i)] -= dMx * z2[_U(i)]
        norm = abs(dMx) / mx_scale
    for i in range(n):
        v = abs(du[_U(i)]) * inv_scale[_U(i)]
        if not v <= norm:  # also catches NaN
            norm = v if math.isfinite(v) else math.inf
    dphi = 0.0
    for i in range(2, n, 4):
        dphi = max(dphi, abs(du[_U(i)]))
    return dMx, norm, dphi
