"""Compiled FE assembly of :mod:`skicarve.solvers.fem`: the residual and banded Jacobian
with the plain or the contact-aware Gauss rule, the count of the elements the
contact-aware rule splits, and the snow torque.

Their layout follows :mod:`skicarve.solvers.fem`: node-major dofs ``(h, h', φ, φ')``,
band storage with ``KL = KU = 7`` (:data:`skicarve.solvers._kernels.KL`). The kink
tracking of the contact-aware rule is in :mod:`.kinks`, the block LU in :mod:`.linalg`.
"""

import math

import numpy as np

from . import KL, KU, NG
from ._jit import jit
from .kinks import _add_element, _candidate, _select_kinks, _snow_piece
from .line import _law_section

_U = np.uint64  # cast of an index known to be >= 0 (see linalg.block_lu)


@jit(inline="always")
def _row_dot(A, B, e, i, u):
    """``(Σ_j A[e, i, j] u_h(j), Σ_j B[e, i, j] u_φ(j))``: rows ``i`` of element ``e``'s
    ``A`` and ``B`` times its h dofs (h, h' of its two nodes) and φ dofs (φ, φ'), summed
    in the order j = 0..3 from 0 (the fields at a Gauss point, ``A = B = N``, and K u)."""
    b = 4 * e
    sh = 0.0
    sp = 0.0
    for j in range(4):
        d = b + j + (j & 2)
        sh += A[_U(e), _U(i), _U(j)] * u[_U(d)]
        sp += B[_U(e), _U(i), _U(j)] * u[_U(d + 2)]
    return sh, sp


@jit
def _gauss_fields(u, N, e, g):
    """h [m] and φ [rad] at Gauss point ``g`` of element ``e`` (cubic Hermite basis N)."""
    return _row_dot(N, N, e, g, u)


@jit
def _relative_dofs(u, nodes, i0, ur):
    """``ur = u`` minus the rigid motion of node ``i0`` (h linear, φ constant), which K
    annihilates: applying K to it removes most of the round-off of K u."""
    h0, s0, p0 = u[4 * i0], u[4 * i0 + 1], u[4 * i0 + 2]
    for i in range(nodes.size):
        ur[_U(4 * i)] = u[_U(4 * i)] - (h0 + s0 * nodes[_U(i)])
        ur[_U(4 * i + 1)] = u[_U(4 * i + 1)] - s0
        ur[_U(4 * i + 2)] = u[_U(4 * i + 2)] - p0
        ur[_U(4 * i + 3)] = u[_U(4 * i + 3)]


@jit
def _gauss_loads(h, phi, Mx, k, ey, wq, camber, w, skier_force, rho_g, force_shape):
    """The loads at a Gauss point of weight ``wq`` [m] with h [m], φ [rad] and the section
    there: ``(a, t, w_g f, w_g m, c0, c1, c2, c3)`` with ``a = h + c`` [m], ``t = tan φ``
    and ``c = -w_g ∂(f, m)/∂(h, φ)`` in the block order hh, hφ, φh, φφ.

    Scalars in and out: a helper called per Gauss point that is passed arrays makes the
    loop 2-3x slower (numba's reference counting of each array argument; measured).
    """
    cphi = math.cos(phi)
    sphi = math.sin(phi)
    t = sphi / cphi
    a = h + camber
    sf, sm, dfa, dft, dmt, _ = _law_section(k, ey, a, t, w)
    sec2 = 1.0 + t * t
    return (
        a,
        t,
        wq * (skier_force - rho_g * cphi + sf),
        wq * (Mx * force_shape + sm),
        -dfa * wq,
        -(dft * sec2 + rho_g * sphi) * wq,
        -dft * wq,  # ∂m/∂a = ∂f/∂t
        -dmt * sec2 * wq,
    )


@jit(inline="always")
def add_element_terms(R, B, e, Kh, Kp, ur, N, fw, mw, cg, jac, band_t, off):
    """Add element ``e``'s residual ``K ur - ∫ (f, m) N`` and, with ``jac``, its Jacobian
    ``K + ∫ cg N N`` (blocks hh, hφ, φh, φφ) to R and the band ``B``: ``fw``, ``mw``,
    ``cg`` are the weighted line force, line torque and ``-w_g ∂(f, m)/∂(h, φ)`` at its
    Gauss points (:func:`_gauss_loads`). ``J[i, j]`` goes to ``B[j, off + i - j]`` when
    ``band_t`` (``abT`` of :func:`assemble`, ``off = KL + KU``), else to
    ``B[i, off + j - i]`` (the groove law's wide band, :mod:`.groove_assembly`).

    One helper for both assemblies, the band layout a flag, inlined into its callers
    (numba IR), where the flags are constants (a copy through element arrays cost ~15 %).
    """
    b = 4 * e
    for ia in range(4):
        ra = b + ia + (ia & 2)
        sh, sp = _row_dot(Kh, Kp, e, ia, ur)
        for g in range(NG):
            sh -= fw[_U(g)] * N[_U(e), _U(g), _U(ia)]
            sp -= mw[_U(g)] * N[_U(e), _U(g), _U(ia)]
        R[_U(ra)] += sh
        R[_U(ra + 2)] += sp
    if jac:
        add_element_jacobian(B, e, Kh, Kp, N, cg, band_t, off)


@jit(inline="always")
def _entry_terms(Kh, Kp, N, cg, e, ia, ib):
    """The four terms ``K + ∫ cg N N`` (blocks hh, hφ, φh, φφ) of element ``e``'s Jacobian
    at its basis functions ``ia`` (row) and ``ib`` (column), ``cg`` the element's
    Gauss-point factors (4, NG): summed over the Gauss points in order, so that the band
    (:func:`add_element_jacobian`) and the node blocks (:func:`element_blocks`) get the
    same bits."""
    j0 = Kh[_U(e), _U(ia), _U(ib)]
    j1 = 0.0
    j2 = 0.0
    j3 = Kp[_U(e), _U(ia), _U(ib)]
    for g in range(NG):
        nn = N[_U(e), _U(g), _U(ia)] * N[_U(e), _U(g), _U(ib)]
        j0 += cg[0, _U(g)] * nn
        j1 += cg[1, _U(g)] * nn
        j2 += cg[2, _U(g)] * nn
        j3 += cg[3, _U(g)] * nn
    return j0, j1, j2, j3


@jit(inline="always")
def add_element_jacobian(B, e, Kh, Kp, N, cg, band_t, off):
    """Add element ``e``'s Jacobian ``K + ∫ cg N N`` to the band ``B`` (the layouts of
    :func:`add_element_terms`)."""
    b = 4 * e
    for ia in range(4):
        ra = b + ia + (ia & 2)
        for ib in range(4):
            cb = b + ib + (ib & 2)
            j0, j1, j2, j3 = _entry_terms(Kh, Kp, N, cg, e, ia, ib)
            if band_t:
                B[_U(cb), _U(off + ra - cb)] += j0
                B[_U(cb + 2), _U(off + ra - cb - 2)] += j1
                B[_U(cb), _U(off + ra - cb + 2)] += j2
                B[_U(cb + 2), _U(off + ra - cb)] += j3
            else:
                B[_U(ra), _U(off + cb - ra)] += j0
                B[_U(ra), _U(off + cb + 2 - ra)] += j1
                B[_U(ra + 2), _U(off + cb - ra - 2)] += j2
                B[_U(ra + 2), _U(off + cb - ra)] += j3


@jit
def _status(u, R, nodes):
    """``max |φ|`` over the nodes when all of R is finite, else ``inf``."""
    status = 0.0
    for i in range(nodes.size):
        status = max(status, abs(u[_U(4 * i + 2)]))
    for i in range(R.size):
        if not math.isfinite(R[_U(i)]):
            return math.inf
    return status


@jit
def assemble_plain(
    u, nodes, i0, Mx, k, ey, N, wg, camber, half_width, skier_force, force_shape, rho_g, Kh, Kp, R, abT
):
    """:func:`assemble` with the plain Gauss rule (its mode 0; its first 17 arguments): the
    loop without the kink tracking, which costs ~10 % of it. :func:`residual_plain`, then
    :func:`jacobian_plain` from its Gauss-point factors (the Python loop's assembly; the
    compiled Newton loop calls the two itself)."""
    cgs = np.empty((wg.shape[0], 4, NG))
    status = residual_plain(
        u, nodes, i0, Mx, k, ey, N, wg, camber, half_width, skier_force, force_shape, rho_g, Kh, Kp, R, cgs
    )
    jacobian_plain(Kh, Kp, N, cgs, abT)
    return status


@jit
def residual_plain(
    u, nodes, i0, Mx, k, ey, N, wg, camber, half_width, skier_force, force_shape, rho_g, Kh, Kp, R, cgs
):
    """The residual of :func:`assemble_plain` (the same operations) without the Jacobian:
    its Gauss-point factors ``-w_g ∂(f, m)/∂(h, φ)`` go to ``cgs`` (n_elements, 4, NG)
    for :func:`jacobian_plain`, which builds the same Jacobian from them when it is
    needed (a trial point of the line search needs only R; the last one of a solve
    never needs its Jacobian)."""
    R[:] = 0.0
    ur = np.empty_like(u)
    _relative_dofs(u, nodes, i0, ur)
    fw = np.empty(NG)
    mw = np.empty(NG)
    no_band = np.empty((0, 0))
    for e in range(wg.shape[0]):
        cg = cgs[_U(e)]
        for g in range(NG):
            h, phi = _gauss_fields(u, N, e, g)
            ix = (_U(e), _U(g))
            sec = (wg[ix], camber[ix], half_width[ix], skier_force[ix], rho_g[ix], force_shape[ix])
            _, _, fw[_U(g)], mw[_U(g)], cg[0, _U(g)], cg[1, _U(g)], cg[2, _U(g)], cg[3, _U(g)] = _gauss_loads(
                h, phi, Mx, k, ey, *sec
            )
        add_element_terms(R, no_band, e, Kh, Kp, ur, N, fw, mw, cg, False, True, KL + KU)
    return _status(u, R, nodes)


@jit
def jacobian_plain(Kh, Kp, N, cgs, abT):
    """The Jacobian of :func:`assemble_plain` into ``abT`` from the factors ``cgs`` that
    :func:`residual_plain` stored (bit for bit the same)."""
    abT[:, :] = 0.0
    for e in range(cgs.shape[0]):
        add_element_jacobian(abT, e, Kh, Kp, N, cgs[_U(e)], True, KL + KU)


@jit
def jacobian_blocks(Kh, Kp, N, cgs, J):
    """The Jacobian of :func:`jacobian_plain` straight into the blocks of the nodes, ``J``
    (n_nodes, 3, 4, 4): ``J[i, 0] = A[i, i]``, ``J[i, 1] = A[i, i-1]``, ``J[i, 2] =
    A[i, i+1]`` (the layout of :func:`skicarve.solvers._kernels.linalg.block_factor`),
    bit for bit the entries of the band (:func:`element_blocks`; ``J[0, 1]`` and
    ``J[-1, 2]`` are not touched)."""
    for e in range(cgs.shape[0]):
        element_blocks(Kh, Kp, N, cgs, J, e)


@jit(inline="always")
def element_blocks(Kh, Kp, N, cgs, J, e):
    """Element ``e``'s Jacobian terms ``K + ∫ cg N N`` into the node blocks ``J`` of
    :func:`jacobian_blocks`, summed as :func:`add_element_jacobian` sums them into the
    band; the diagonal block of node e gets them onto element e - 1's terms (the same
    order as the band), every other block onto 0.0 (no zeroing pass needed). Called for
    e = 0, 1, ... in order: after element e, the blocks of node e are complete."""
    cg = cgs[_U(e)]
    for ia in range(4):
        p = ia >> 1  # the element's node of the row: 0 (node e) or 1 (node e + 1)
        ar = ia & 1  # the row's h dof in that node's block (its φ dof: ar + 2)
        for ib in range(4):
            q = ib >> 1
            bc = ib & 1
            j0, j1, j2, j3 = _entry_terms(Kh, Kp, N, cg, e, ia, ib)
            # block (node, slot): diagonal (e + p, 0), above (e, 2), below (e + 1, 1)
            i = _U(e + p)
            k = _U(0 if p == q else (2 if q > p else 1))
            if p == 0 and q == 0 and e > 0:  # the second element of node e's block
                J[i, k, _U(ar), _U(bc)] += j0
                J[i, k, _U(ar), _U(bc + 2)] += j1
                J[i, k, _U(ar + 2), _U(bc)] += j2
                J[i, k, _U(ar + 2), _U(bc + 2)] += j3
            else:
                J[i, k, _U(ar), _U(bc)] = 0.0 + j0
                J[i, k, _U(ar), _U(bc + 2)] = 0.0 + j1
                J[i, k, _U(ar + 2), _U(bc)] = 0.0 + j2
                J[i, k, _U(ar + 2), _U(bc + 2)] = 0.0 + j3


@jit
def _kink_sample(ta, a, w, ey, f0p, f1p):
    """The kink functions ±|t| w - a (- ey) of :func:`skicarve.solvers.fem.kink_functions`
    at a sample (|tan φ| ``ta``, a, w): ``(g0, g1, contact width, changed)``, ``changed``
    with bit j set when function j changed sign since the previous sample (``f0p``,
    ``f1p`` there)."""
    tw = ta * w
    g0 = tw - a
    g1 = -tw - a
    i0q = 0.0  # contact width
    if g0 > 0.0:
        i0q = 2.0 * w if g1 >= 0.0 else g0 / ta
    changed = 0
    if (f0p > 0.0) != (g0 > 0.0):
        changed |= 1
    if (f1p > 0.0) != (g1 > 0.0):
        changed |= 2
    if (f0p > ey) != (g0 > ey):  # (never with ey = inf)
        changed |= 4
    if (f1p > ey) != (g1 > ey):
        changed |= 8
    return g0, g1, i0q, changed


@jit
def _record_kinks(c_e, c_i, c_j, bound, nc, e, q, changed, d0, d1, dx):
    """Record the kink candidates of :func:`_kink_sample`'s ``changed`` (changes ``d0``,
    ``d1`` of the two functions over ``dx``); returns the new count."""
    for j in range(4):
        if changed & (1 << j):
            nc = _candidate(c_e, c_i, c_j, bound, nc, e, q, j, d0 if j % 2 == 0 else d1, dx)
    return nc


@jit
def _kink_work(ne, ey, n_stations):
    """Work arrays of the kink candidates (element, sample, function, bound) for ``ne``
    elements: up to one per kink function and sample, and the stations."""
    nmax = ne * (NG + 1) * (4 if math.isfinite(ey) else 2)
    return (
        np.empty(nmax + n_stations, np.int64),
        np.empty(nmax, np.int64),
        np.empty(nmax, np.int64),
        np.empty(nmax + n_stations),
    )


@jit
def _count_elements(ke):
    """The number of distinct elements in the sorted ``ke``."""
    n = 0
    for i in range(ke.size):
        if i == 0 or ke[_U(i)] != ke[_U(i - 1)]:
            n += 1
    return n


@jit
def _split_elements(u, nodes, k, ey, xs, ws, cs, kx, ke, R, abT, re, jb, info):
    """In the elements ``ke`` cut at the kinks ``kx`` (sorted), add the split rule's snow
    terms minus the plain rule's to R and ``abT``; ``info[0]`` the number of elements."""
    nk = kx.size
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


@jit
def _sample_elements(u, nodes, N, Mx, k, ey, sec, xg, nodal, c_kink, full, kinks, Kh, Kp, ur, R, abT):
    """The element loop of :func:`assemble`: the kink functions ±|t| w - a (- ey) of the
    contact-aware rule (fem.split_rule) at the samples node, Gauss points, node of every
    element, their sign changes recorded as candidates in ``kinks = (c_e, c_i, c_j,
    bound, C, tmax)`` with the elements' factors C k I0 le² of the kink bounds (``C``,
    from the Gauss rule's kink constant ``c_kink``) and largest |tan φ| (``tmax``); when
    ``full``, the plain rule's element terms go to R and ``abT``. ``sec = (wg, camber,
    half_width, skier_force, force_shape, rho_g)`` at the Gauss points, ``nodal`` camber and
    half width at the nodes. Returns the number of candidates."""
    wg, camber, half_width, skier_force, force_shape, rho_g = sec
    c_e, c_i, c_j, bound, C, tmax = kinks
    c_nodes = nodal[0]
    w_nodes = nodal[1]
    nc = np.int64(0)  # (a literal 0 would compile _record_kinks, _candidate a second time)
    fw = np.empty(NG)  # w_g f at the Gauss points of an element
    mw = np.empty(NG)
    cg = np.empty((4, NG))  # -w_g ∂(f, m)/∂(h, φ) in the block order hh, hφ, φh, φφ
    # the first node's kink functions
    tn = abs(math.tan(u[2]))
    xprev = nodes[0]
    f0p, f1p, i0n, _ = _kink_sample(tn, u[0] + c_nodes[0], w_nodes[0], ey, 0.0, 0.0)
    for e in range(wg.shape[0]):
        b = 4 * e
        i0e = i0n
        tm = tn
        for q in range(NG + 1):
            if q == NG:  # the element's second node
                ta = abs(math.tan(u[_U(b + 6)]))
                a = u[_U(b + 4)] + c_nodes[_U(e + 1)]
                w = w_nodes[_U(e + 1)]
                xcur = nodes[_U(e + 1)]
                tn = ta
            else:
                h, phi = _gauss_fields(u, N, e, q)
                ix = (_U(e), _U(q))
                w = half_width[ix]
                if full:
                    sec = (wg[ix], camber[ix], w, skier_force[ix], rho_g[ix], force_shape[ix])
                    a, t, fw[_U(q)], mw[_U(q)], cg[0, _U(q)], cg[1, _U(q)], cg[2, _U(q)], cg[3, _U(q)] = (
                        _gauss_loads(h, phi, Mx, k, ey, *sec)
                    )
                else:
                    t = math.tan(phi)
                    a = h + camber[ix]
                ta = abs(t)
                xcur = xg[_U(e), _U(q)]
            g0, g1, i0q, changed = _kink_sample(ta, a, w, ey, f0p, f1p)
            if changed:
                nc = _record_kinks(c_e, c_i, c_j, bound, nc, e, q, changed, g0 - f0p, g1 - f1p, xcur - xprev)
            f0p = g0
            f1p = g1
            if i0q > i0e:
                i0e = i0q
            if ta > tm:
                tm = ta
            xprev = xcur
            if q == NG:
                i0n = i0q
        le = nodes[_U(e + 1)] - nodes[_U(e)]
        C[e] = c_kink * k * i0e * le * le
        tmax[e] = tm
        if full:
            add_element_terms(R, abT, e, Kh, Kp, ur, N, fw, mw, cg, True, True, KL + KU)
    return nc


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
    [N] the plain rule may leave and the mode: 0 the plain rule everywhere (that is
    :func:`assemble_plain`: here it returns NaN and does nothing else), 1 the
    contact-aware rule, 2 only count the elements it would split (R and abT are then
    zeros). ``info[0]`` receives the number of elements split. (Packed into few arrays:
    every argument costs ~0.5 µs of dispatch per call.)
    """
    info[0] = 0
    if par[2] == 0.0:  # (the solver calls assemble_plain itself: fewer arguments)
        return math.nan
    full = par[2] == 1.0
    ne = wg.shape[0]
    ur = np.empty_like(u)
    if full:  # (R and abT are not touched when only counting: they may be empty)
        R[:] = 0.0
        abT[:, :] = 0.0
        _relative_dofs(u, nodes, i0, ur)
    # kink candidates of the contact-aware rule (fem.split_rule), and the plain rule's terms
    c_e, c_i, c_j, bound = _kink_work(ne, ey, stations.shape[1])
    C = np.empty(ne)  # the elements' factors C k I0 le² of the kink bounds
    tmax = np.empty(ne)  # and their largest |tan φ|
    sec = (wg, camber, half_width, skier_force, force_shape, rho_g)
    kinks = (c_e, c_i, c_j, bound, C, tmax)
    nc = _sample_elements(u, nodes, N, Mx, k, ey, sec, xg, nodal, par[0], full, kinks, Kh, Kp, ur, R, abT)
    # the contact-aware rule: in the elements split, the split rule's snow terms minus
    # the plain rule's
    xs = prof[0]
    ws = prof[1]
    cs = prof[2]
    kx, ke = _select_kinks(u, nodes, ey, xg, nc, c_e, c_i, c_j, bound, C, tmax, stations, par[1], xs, ws, cs)
    if not full:
        info[0] = _count_elements(ke)
        return 0.0
    re = np.empty(8)  # element residual, local dofs [h_i h'_i φ_i φ'_i h_j h'_j φ_j φ'_j]
    jb = np.empty((4, 4, 4))  # Jacobian blocks of an element [c, a, b]
    _split_elements(u, nodes, k, ey, xs, ws, cs, kx, ke, R, abT, re, jb, info)
    return _status(u, R, nodes)


@jit
def split_count(u, nodes, k, ey, N, camber, half_width, force_shape, xg, nodal, prof, stations, par, info):
    """The number of elements the contact-aware rule would split at ``u`` (into
    ``info[0]``): :func:`assemble` in its counting mode, with fewer arguments (each costs
    dispatch time).

    The arguments it passes on have the types of the solver's own :func:`assemble` call
    (``force_shape`` read-only as the solver's, ``i0`` an int64, not the literal 0), so
    that numba compiles :func:`assemble` once, not a second time for this call (~5 s)."""
    par[2] = 2.0
    assemble(
        u,
        nodes,
        np.int64(0),
        0.0,
        k,
        ey,
        N,
        camber,
        camber,
        half_width,
        camber,
        force_shape,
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
