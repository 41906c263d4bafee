"""Compiled kernels (numba) for the FE solver and its post-processing: optional.

The vectorised numpy code (:meth:`skicarve.fem.BeamProblem.assemble`,
:func:`skicarve.snow.linear_line_reaction`, :func:`skicarve.geometry.fit_circle`,
LAPACK's banded LU) is the reference; these kernels compute the same things in
single passes without temporaries: the residual and banded Jacobian, a block LU and
the bordered Newton correction, the line resultants of the built-in snow laws and
the circle fit; and, for the shooting methods, scipy's RK45 with the shooting
right-hand side. One equilibrium is about 3x faster, a Newton iteration 5x, a
shooting solve 12x (``benchmarks/bench_equilibrium.py`` and ``bench_shooting.py``
print both paths). They are used when

- numba is installed (``pip install skicarve[fast]``),
- the environment variable ``SKICARVE_NUMBA`` is not ``0`` (the command line also
  turns them off for its single-solve commands, see :func:`prefer`),
- the snow law is one the kernels know: :class:`~skicarve.snow.LinearSnow` or
  :class:`~skicarve.snow.YieldingSnow` (it then provides ``kernel_parameters()``);
  any other :class:`~skicarve.snow.SnowLaw` goes through the numpy code, and
- the mesh has :data:`NG` Gauss points per element (the discretisation's default).

numba compiles the kernels on their first use and caches the machine code next
to this file (``cache=True``), so only the first run of a new installation pays
the compilation (about 10 s); loading them costs about 0.5 s per process.

The functions below are plain Python; :func:`kernels` returns their compiled
versions, or ``None``. Their layout follows :mod:`skicarve.fem`: node-major dofs
``(h, h', φ, φ')``, band storage with ``KL = KU = 7``.
"""

from __future__ import annotations

import logging
import math
import os
from functools import cache

import numpy as np

logger = logging.getLogger(__name__)

KL = KU = 7
_U = np.uint64  # cast of an index known to be >= 0 (see block_lu)
#: Gauss points per element the kernels are compiled for (the constant lets the compiler
#: unroll the loops over them: 13 % faster); other meshes use the numpy code.
NG = 4


def _linear_section(k, a, t, w):
    """Linear-law line resultants of one section, docs/model.md §3 (as
    :func:`skicarve.snow.linear_line_reaction_scalar`): ``f, m, ∂f/∂a, ∂f/∂t (= ∂m/∂a),
    ∂m/∂t`` and the contact width, for ``a = h + c`` [m], ``t = tan φ``, half width ``w``."""
    ta = abs(t)
    if ta > 1e-300:
        yc = -a / ta
    else:
        yc = math.inf if a < 0.0 else -math.inf
    yc = min(max(yc, -w), w)
    i0 = yc + w
    i1 = 0.5 * (yc * yc - w * w)
    if t < 0.0:
        i1 = -i1
    i2 = (yc * yc * yc + w * w * w) * (1.0 / 3.0)
    return k * (-a * i0 - t * i1), k * (-a * i1 - t * i2), -k * i0, -k * i1, -k * i2, i0


def _law_section(k, ey, a, t, w):
    """:func:`_linear_section` of the built-in laws: linear (``ey = inf``), or yielding,
    the linear law minus the linear law lowered by ``ey`` (see snow.YieldingSnow)."""
    f, m, dfa, dft, dmt, width = _linear_section(k, a, t, w)
    if math.isfinite(ey):
        pf, pm, pfa, pft, pmt, _ = _linear_section(k, a + ey, t, w)
        f -= pf
        m -= pm
        dfa -= pfa
        dft -= pft
        dmt -= pmt
    return f, m, dfa, dft, dmt, width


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


def _kink_value(u, e, x0, x1, x, j, ey, xs, ws, cs):
    """Function ``j`` of :func:`skicarve.fem.kink_functions` at ``x`` in element e."""
    h, phi, _, _, _, _ = _point_fields(u, e, x0, x1, x)
    a = h + _interp1(x, xs, cs)
    tw = abs(math.tan(phi)) * _interp1(x, xs, ws)
    v = (tw if j % 2 == 0 else -tw) - a
    return v - ey if j >= 2 else v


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
        sf, sm, dfa, dft, dmt, _ = _law_section(k, ey, h + _interp1(x, xs, cs), t,
                                                _interp1(x, xs, ws))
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


def _select_kinks(u, nodes, ey, xg, nc, c_e, c_i, c_j, bound, C, tmax, stations, budget, xs,
                  ws, cs):
    """The kinks to split at, sorted along x, and their elements: the choice of
    :func:`skicarve.fem.split_rule` (same bounds, same budget rule), from the ``nc``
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


def _candidate(c_e, c_i, c_j, bound, nc, e, q, j, df, dx):
    """Record a kink candidate (element, sample, function, |Δf|/Δx); returns nc + 1."""
    c_e[nc] = e
    c_i[nc] = q
    c_j[nc] = j
    bound[nc] = abs(df) / dx
    return nc + 1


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


def _assemble_plain(u, nodes, i0, Mx, k, ey, N, wg, camber, half_width, skier_force,
                    force_shape, rho_g, Kh, Kp, R, abT):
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


def assemble(u, nodes, i0, Mx, k, ey, N, wg, camber, half_width, skier_force, force_shape,
             rho_g, Kh, Kp, R, abT, xg, nodal, prof, stations, par, info):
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

    The snow terms are integrated contact-aware as in :func:`skicarve.fem.split_rule`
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
        return _assemble_plain(u, nodes, i0, Mx, k, ey, N, wg, camber, half_width, skier_force,
                               force_shape, rho_g, Kh, Kp, R, abT)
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
                    fw[_U(q)] = wq * (skier_force[_U(e), _U(q)] - rho_g[_U(e), _U(q)] * cphi
                                      + sf)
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
        kx, ke = _select_kinks(u, nodes, ey, xg, nc, c_e, c_i, c_j, bound, C, tmax, stations,
                               budget, xs, ws, cs)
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


def split_count(u, nodes, k, ey, N, camber, half_width, xg, nodal, prof, stations, par, info):
    """The number of elements the contact-aware rule would split at ``u`` (into
    ``info[0]``): :func:`assemble` in its counting mode, with fewer arguments (each costs
    dispatch time)."""
    par[2] = 2.0
    assemble(u, nodes, 0, 0.0, k, ey, N, camber, camber, half_width, camber, camber, camber,
             N, N, np.empty(0), np.empty((0, 2 * KL + KU + 1)), xg, nodal, prof, stations, par,
             info)
    return info[0]


def line_reaction(k, ey, a, t, w, out):
    """The line resultants of :func:`skicarve.snow.linear_line_reaction` (``ey = inf``)
    or of the yielding law (linear minus linear lowered by ``ey``) at the points
    ``a, t, w`` (1-D, same length), into the rows ``f, m, ∂f/∂a, ∂f/∂t, ∂m/∂a, ∂m/∂t,
    width`` of ``out`` (7, n)."""
    for i in range(a.size):
        sf, sm, dfa, dft, dmt, width = _law_section(k, ey, a[_U(i)], t[_U(i)], w[_U(i)])
        out[_U(0), _U(i)] = sf
        out[_U(1), _U(i)] = sm
        out[_U(2), _U(i)] = dfa
        out[_U(3), _U(i)] = dft
        out[_U(4), _U(i)] = dft
        out[_U(5), _U(i)] = dmt
        out[_U(6), _U(i)] = width


def snow_torque(u, k, ey, N, wg, camber, half_width):
    """∫ m3 dx [N m] of the snow reaction (as fem.snow_torque; :data:`NG` Gauss points)."""
    ne = wg.shape[0]
    ng = NG
    total = 0.0
    for e in range(ne):
        for g in range(ng):
            h, phi = _gauss_fields(u, N, e, g)
            sm = _law_section(k, ey, h + camber[_U(e), _U(g)], math.tan(phi),
                              half_width[_U(e), _U(g)])[1]
            total += wg[_U(e), _U(g)] * sm
    return total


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


def _solve3(a00, a01, a02, a11, a12, a22, b0, b1, b2):
    """Solve the symmetric 3x3 system ``A s = b`` by Cramer's rule (NaNs if singular)."""
    m00 = a11 * a22 - a12 * a12
    m01 = a01 * a22 - a12 * a02
    m02 = a01 * a12 - a11 * a02
    det = a00 * m00 - a01 * m01 + a02 * m02
    if det == 0.0:
        return math.nan, math.nan, math.nan
    s0 = (b0 * m00 - a01 * (b1 * a22 - a12 * b2) + a02 * (b1 * a12 - a11 * b2)) / det
    s1 = (a00 * (b1 * a22 - a12 * b2) - b0 * m01 + a02 * (a01 * b2 - b1 * a02)) / det
    s2 = (a00 * (a11 * b2 - b1 * a12) - a01 * (a01 * b2 - b1 * a02) + b0 * m02) / det
    return s0, s1, s2


def fit_circle(x, y, iterations):
    """:func:`skicarve.geometry.fit_circle`: the algebraic (Kåsa) fit of the centred
    points, here from its normal equations, then the same Gauss–Newton steps and
    stopping rule. Returns ``(xc, yc, r)``: NaNs for non-finite input, ``r = inf``
    for collinear points."""
    n = x.size
    x0 = 0.0
    y0 = 0.0
    for i in range(n):
        if not (math.isfinite(x[i]) and math.isfinite(y[i])):
            return math.nan, math.nan, math.nan
        x0 += x[i]
        y0 += y[i]
    x0 /= n
    y0 /= n
    u = x - x0
    v = y - y0
    scale = max(u.max() - u.min(), v.max() - v.min(), 1e-300)
    n = u.size
    suu = suv = svv = su = sv = sbu = sbv = sb = 0.0
    for i in range(n):
        b = u[i] * u[i] + v[i] * v[i]
        suu += u[i] * u[i]
        suv += u[i] * v[i]
        svv += v[i] * v[i]
        su += u[i]
        sv += v[i]
        sbu += b * u[i]
        sbv += b * v[i]
        sb += b
    k0, k1, k2 = _solve3(suu, suv, su, svv, sv, float(n), sbu, sbv, sb)
    uc = 0.5 * k0
    vc = 0.5 * k1
    r2 = k2 + uc * uc + vc * vc
    if not (math.isfinite(r2) and r2 > 0.0) or math.sqrt(r2) > 1e8 * scale:
        return math.nan, math.nan, math.inf
    r = math.sqrt(r2)
    for _ in range(iterations):
        saa = sab = sbb = sa = sb = ra = rb = rs = 0.0
        for i in range(n):
            du = u[i] - uc
            dv = v[i] - vc
            dist = math.hypot(du, dv)
            ca = du / dist
            cb = dv / dist
            res = dist - r
            saa += ca * ca
            sab += ca * cb
            sbb += cb * cb
            sa += ca
            sb += cb
            ra += ca * res
            rb += cb * res
            rs += res
        s0, s1, s2 = _solve3(saa, sab, sa, sbb, sb, float(n), ra, rb, rs)
        if not (math.isfinite(s0) and math.isfinite(s1) and math.isfinite(s2)):
            break
        uc += s0
        vc += s1
        r += s2
        if max(abs(s0), abs(s1), abs(s2)) < 1e-10 * max(r, 1.0):
            break
    return uc + x0, vc + y0, abs(r)


# ---------------------------------------------------------------- shooting (RK45)
# Dormand–Prince 5(4) (Dormand & Prince 1980) with the dense output of Shampine (1986),
# the tableau and step control of scipy.integrate.RK45, so that the compiled
# integration takes the same steps as solve_ivp(method="RK45").
_RK_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0])
_RK_A = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0],
    [1 / 5, 0.0, 0.0, 0.0, 0.0],
    [3 / 40, 9 / 40, 0.0, 0.0, 0.0],
    [44 / 45, -56 / 15, 32 / 9, 0.0, 0.0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0.0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656]])
_RK_B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
_RK_E = np.array([-71 / 57600, 0.0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
_RK_P = np.array([
    [1.0, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
    [0.0, 0.0, 0.0, 0.0],
    [0.0, 131558114200 / 32700410799, -68118460800 / 10900136933,
     87487479700 / 32700410799],
    [0.0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
    [0.0, 127303824393 / 49829197408, -318862633887 / 49829197408,
     701980252875 / 199316789632],
    [0.0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
    [0.0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423]])
_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.9, 0.2, 10.0
_MAX_STEPS = 1_000_000


def shoot_rhs(x, Y, dY, par, prof):
    """The first-order system of docs/model.md §4 (as ShootingProblem.rhs), into ``dY``.

    ``Y`` holds (h, ψ, M, Q, φ, N) and, when it has 48 entries, the 6x7 sensitivity
    matrix S (row-major) of the variational equations ``S' = A S`` (+ ∂f/∂Mx).
    ``par = (Mx, Fz, My, b, k, e_y, g)``; ``prof = (x0, w, c, EI, GJ, ρ, and their
    five slopes)`` on the station interval (linear profiles).
    """
    Mx, Fz, My, b, k, ey, grav = par[0], par[1], par[2], par[3], par[4], par[5], par[6]
    dx = x - prof[0]
    w = prof[1] + prof[6] * dx
    c = prof[2] + prof[7] * dx
    EI = prof[3] + prof[8] * dx
    GJ = prof[4] + prof[9] * dx
    rho = prof[5] + prof[10] * dx
    h, psi, M, Q, phi, N = Y[0], Y[1], Y[2], Y[3], Y[4], Y[5]
    ax = abs(x)
    s = (1.0 - ax / b) / b if ax < b else 0.0
    g = 6.0 * x * s / (b * b)
    t = math.tan(phi)
    f_s, m_s, dfa, dft, dmt, _ = _law_section(k, ey, h + c, t, w)
    dY[0] = psi
    dY[1] = M / EI
    dY[2] = Q
    dY[3] = -Fz * s - My * g - rho * grav * math.cos(phi) + f_s
    dY[4] = N / GJ
    dY[5] = -(Mx * s + m_s)
    if Y.size > 6:
        sec2 = 1.0 + t * t
        a34 = dft * sec2 + rho * grav * math.sin(phi)
        a54 = -dmt * sec2
        for j in range(7):
            s0 = Y[6 + j]
            s4 = Y[6 + 28 + j]
            dY[6 + j] = Y[6 + 7 + j]
            dY[6 + 7 + j] = Y[6 + 14 + j] / EI
            dY[6 + 14 + j] = Y[6 + 21 + j]
            dY[6 + 21 + j] = dfa * s0 + a34 * s4
            dY[6 + 28 + j] = Y[6 + 35 + j] / GJ
            dY[6 + 35 + j] = -dft * s0 + a54 * s4  # ∂(-m)/∂a = -∂m/∂a = -∂f/∂t
        dY[6 + 35 + 6] -= s  # ∂(-m)/∂Mx


def _rms(v, scale):
    acc = 0.0
    for i in range(v.size):
        q = v[i] / scale[i]
        acc += q * q
    return math.sqrt(acc / v.size)


def rk45_piece(t0, t1, y0, rtol, atol, first_step, max_step, t_eval, y_eval, par, prof):
    """Integrate :func:`shoot_rhs` from ``t0`` to ``t1`` as solve_ivp(method="RK45")
    does (same tableau, initial step, error norm and step-size control), writing the
    dense-output states at ``t_eval`` (ordered in the direction of integration) into
    ``y_eval``. ``first_step = 0`` lets the initial step be chosen. Returns
    ``(status, y1)``: status 0 on success, -1 if the step size underflowed, -2 if the
    state is not finite, -3 after too many steps."""
    n = y0.size
    direction = 1.0 if t1 >= t0 else -1.0
    y = y0.copy()
    f = np.empty(n)
    shoot_rhs(t0, y, f, par, prof)
    K = np.empty((7, n))
    ynew = np.empty(n)
    ytmp = np.empty(n)
    scale = np.empty(n)
    err = np.empty(n)
    length = abs(t1 - t0)
    if length == 0.0:
        return 0, y
    if first_step > 0.0:
        h_abs = min(first_step, length)
    else:  # scipy.integrate._ivp.common.select_initial_step, order 4
        for i in range(n):
            scale[i] = atol[i] + abs(y[i]) * rtol
        d0 = _rms(y, scale)
        d1 = _rms(f, scale)
        h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
        h0 = min(h0, length)
        for i in range(n):
            ytmp[i] = y[i] + h0 * direction * f[i]
        shoot_rhs(t0 + h0 * direction, ytmp, err, par, prof)
        for i in range(n):
            err[i] -= f[i]
        d2 = _rms(err, scale) / h0
        if d1 <= 1e-15 and d2 <= 1e-15:
            h1 = max(1e-6, h0 * 1e-3)
        else:
            h1 = (0.01 / max(d1, d2)) ** (1.0 / 5.0)
        h_abs = min(100.0 * h0, h1, length, max_step)
    t = t0
    i_eval = 0
    n_eval = t_eval.size
    for _ in range(_MAX_STEPS):
        if direction * (t - t1) >= 0.0:
            return 0, y
        min_step = 10.0 * abs(np.nextafter(t, direction * math.inf) - t)
        if h_abs > max_step:
            h_abs = max_step
        elif h_abs < min_step:
            h_abs = min_step
        rejected = False
        while True:
            if h_abs < min_step:
                return -1, y
            t_new = t + h_abs * direction
            if direction * (t_new - t1) > 0.0:
                t_new = t1
            h = t_new - t
            h_abs = abs(h)
            for i in range(n):  # the stages
                K[0, i] = f[i]
            for st in range(1, 6):
                for i in range(n):
                    acc = 0.0
                    for q in range(st):
                        acc += K[q, i] * _RK_A[st, q]
                    ytmp[i] = y[i] + acc * h
                shoot_rhs(t + _RK_C[st] * h, ytmp, K[st], par, prof)
            for i in range(n):
                acc = 0.0
                for q in range(6):
                    acc += K[q, i] * _RK_B[q]
                ynew[i] = y[i] + h * acc
            shoot_rhs(t_new, ynew, K[6], par, prof)
            for i in range(n):
                acc = 0.0
                for q in range(7):
                    acc += K[q, i] * _RK_E[q]
                err[i] = acc * h
                scale[i] = atol[i] + max(abs(y[i]), abs(ynew[i])) * rtol
            error_norm = _rms(err, scale)
            if error_norm < 1.0:
                factor = _MAX_FACTOR if error_norm == 0.0 else min(
                    _MAX_FACTOR, _SAFETY * error_norm ** (-1.0 / 5.0))
                if rejected:
                    factor = min(1.0, factor)
                h_abs *= factor
                break
            factor = _SAFETY * error_norm ** (-1.0 / 5.0)
            h_abs *= max(_MIN_FACTOR, factor) if math.isfinite(factor) else _MIN_FACTOR
            rejected = True
        # dense output at the requested points in (t, t_new]
        while i_eval < n_eval and direction * (t_eval[i_eval] - t_new) <= 0.0:
            xq = (t_eval[i_eval] - t) / h
            for i in range(n):
                acc = 0.0
                p = 1.0
                for col in range(4):
                    p *= xq
                    qc = 0.0
                    for q in range(7):
                        qc += K[q, i] * _RK_P[q, col]
                    acc += qc * p
                y_eval[i_eval, i] = y[i] + h * acc
            i_eval += 1
        for i in range(n):
            if not math.isfinite(ynew[i]):
                return -2, ynew
            y[i] = ynew[i]
            f[i] = K[6, i]
        t = t_new
    return -3, y


#: Whether to use the compiled kernels: from the environment variable ``SKICARVE_NUMBA``
#: ("0": never, "1": always when numba is installed; unset: the default, on when numba is
#: installed, except where :func:`prefer` turns them off). Tests set it to False to run
#: the numpy reference.
_ENV = os.environ.get("SKICARVE_NUMBA", "").strip()
ENABLED = _ENV != "0"


def prefer(enabled: bool) -> None:
    """Turn the kernels on or off for this process unless ``SKICARVE_NUMBA`` says which.

    Loading the compiled kernels costs about half a second per process (importing numba,
    reading the cache), so the command line turns them off for the commands that solve
    only a few equilibria, where the numpy code is done sooner.
    """
    global ENABLED
    if _ENV not in ("0", "1"):
        ENABLED = bool(enabled)


def kernels():
    """The compiled kernels as a namespace, or None (no numba, or disabled)."""
    return _compiled() if ENABLED else None


@cache
def _compiled():
    try:
        import numba
    except ImportError:
        logger.info("numba is not installed: the numpy assembly is used")
        return None
    import time
    from types import SimpleNamespace

    logger.info("loading the compiled kernels (numba %s); the first run after installing "
                "compiles them, ~10 s", numba.__version__)
    t0 = time.perf_counter()
    jit = numba.njit(cache=True, fastmath=False, nogil=True)
    # the helpers are called from other kernels, which numba compiles against these globals
    global _linear_section, _law_section, _gauss_fields, _solve3, block_solve, shoot_rhs, _rms
    global _interp1, _point_fields, _kink_value, _snow_piece, _select_kinks, _add_element
    global _candidate, _assemble_plain, assemble

    def plain(f):  # the Python function, also when a previous call compiled it already
        return getattr(f, "py_func", f)

    _linear_section = jit(plain(_linear_section))
    _law_section = jit(plain(_law_section))
    _gauss_fields = jit(plain(_gauss_fields))
    _solve3 = jit(plain(_solve3))
    block_solve = jit(plain(block_solve))
    shoot_rhs = jit(plain(shoot_rhs))
    _rms = jit(plain(_rms))
    _interp1 = jit(plain(_interp1))
    _point_fields = jit(plain(_point_fields))
    _kink_value = jit(plain(_kink_value))
    _snow_piece = jit(plain(_snow_piece))
    _select_kinks = jit(plain(_select_kinks))
    _add_element = jit(plain(_add_element))
    _candidate = jit(plain(_candidate))
    _assemble_plain = jit(plain(_assemble_plain))
    assemble = jit(plain(assemble))
    ns = SimpleNamespace(assemble=assemble, split_count=jit(split_count), snow_torque=jit(snow_torque),
                         line_reaction=jit(line_reaction), block_lu=jit(block_lu),
                         block_solve=block_solve, newton_step=jit(newton_step),
                         fit_circle=jit(fit_circle), shoot_rhs=shoot_rhs,
                         rk45_piece=jit(rk45_piece))
    try:
        _smoke_test(ns)
    except Exception as exc:  # a numba that cannot compile them: the numpy code still works
        logger.warning("the compiled kernels failed to build (%s: %s); using the numpy code",
                       type(exc).__name__, exc)
        return None
    logger.info("compiled kernels ready in %.2f s", time.perf_counter() - t0)
    return ns


def _smoke_test(ns) -> None:
    """Compile (or load from the cache) every kernel with the argument types the solver
    uses, on a two-element problem, and check a few values."""
    ne, nodes = 2, np.array([-0.5, 0.0, 0.5])
    n = 4 * nodes.size
    rng = np.random.default_rng(0)
    u = 1e-3 * rng.standard_normal(n)
    N = np.ascontiguousarray(rng.random((ne, NG, 4)))
    sec = [np.full((ne, NG), v) for v in (0.1, 0.0, 0.03, -100.0, 1.0, 10.0)]
    wg, camber, half_width, skier_force, force_shape, rho_g = sec
    K = np.broadcast_to(np.eye(4) * 1e3, (ne, 4, 4)).copy()
    R, abT = np.empty(n), np.empty((n, 2 * KL + KU + 1))
    xg = nodes[:-1, None] + 0.5 * _GX[None, :]
    xs = np.array([-0.5, -0.25, 0.25, 0.5])
    ws, cs = np.full(4, 0.03), np.array([0.0, 0.001, -0.001, 0.0])
    info = np.zeros(1, np.int64)
    nodal = np.vstack([np.zeros(3), np.full(3, 0.03)])
    prof = np.vstack([xs, ws, cs])
    stations = np.array([[0.0, 1.0], [-0.25, 0.25], [0.008, 0.008], [0.0, 0.0]])
    for mode in (0.0, 1.0):  # plain rule, contact-aware
        ns.assemble(u, nodes, 1, 1.0, 1e7, math.inf, N, wg, camber, half_width, skier_force,
                    force_shape, rho_g, K, K, R, abT, xg, nodal, prof, stations,
                    np.array([0.01, 0.0, mode]), info)
    ns.split_count(u, nodes, 1e7, math.inf, N, camber, half_width, xg, nodal, prof, stations,
                   np.array([0.01, 0.0, 0.0]), info)
    ns.snow_torque(u, 1e7, 1e-3, N, wg, camber, half_width)
    out = np.empty((7, 3))
    ns.line_reaction(1e7, math.inf, np.array([-0.01, 0.0, 0.01]), np.zeros(3), np.full(3, 0.03),
                     out)
    if abs(out[0, 0] - 1e7 * 0.01 * 0.06) > 1e-6:  # flat section, 1 cm deep: k e 2w
        raise ArithmeticError("line_reaction gives a wrong flat-section force")
    lu = np.empty((n // 4, 3, 4, 4))
    eye = np.zeros((n, 2 * KL + KU + 1))
    eye[:, KL + KU] = 2.0
    if not ns.block_lu(eye, lu, 1e8):
        raise ArithmeticError("block_lu refused the identity")
    du, z2 = np.empty(n), np.empty(n)
    ns.newton_step(lu, u, u, z2, True, 2, 0.0, np.ones(n), 1.0, du)
    if not np.allclose(z2, 0.5 * u):
        raise ArithmeticError("block_solve does not invert 2 I")
    th = np.linspace(0.0, 1.0, 7)
    xc, yc, r = ns.fit_circle(2.0 * np.cos(th), 2.0 * np.sin(th), 20)
    if abs(r - 2.0) > 1e-9:
        raise ArithmeticError("fit_circle misses a circle of radius 2")
    # a ski 1 m above the snow (camber 1 m: no contact), M = 1 N m, Q = 0: h" = M/EI
    prof = np.array([0.0, 0.03, 1.0, 100.0, 50.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    par = np.array([0.0, 0.0, 0.0, 0.15, 1e7, math.inf, 9.81])
    for y0 in (np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0]), np.zeros(48)):
        y0[2] = 1.0
        te = np.array([0.0, 0.5])
        y_eval = np.empty((2, y0.size))
        status, y1 = ns.rk45_piece(0.0, 1.0, y0, 1e-9, np.full(y0.size, 1e-12), 0.0, math.inf,
                                   te, y_eval, par, prof)
        if status != 0 or abs(y1[0] - 0.5 / 100.0) > 1e-12 or abs(y_eval[1, 0] - 0.125 / 100.0) > 1e-12:
            raise ArithmeticError("rk45_piece misses h = M x²/(2 EI)")
