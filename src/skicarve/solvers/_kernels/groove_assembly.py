"""Compiled groove law, the FE assembly (issue 15): the residual and the Jacobian of the
full law under the floor of :func:`skicarve.solvers._kernels.groove_section.groove_floor`,
with the couplings of each point to the point ahead that attains its floor.

The element loop follows :func:`skicarve.solvers._kernels.assembly.assemble` (its plain
Gauss rule), with the groove section in place of the local law (which takes ``ku =
inf`` too: no pressure below the floor, the no-spring-back limit).
"""

import math

import numpy as np

from . import NG
from ._jit import jit
from .assembly import add_element_terms
from .groove_linalg import D_NEAR, WKL
from .groove_section import groove_section, track_centre

_U = np.uint64  # cast of an index known to be >= 0 (see linalg.block_lu)


@jit
def _on(sj, w, wc):
    """Whether the track sj lies on a section of half width w (:func:`track_centre`)."""
    yc = track_centre(w, wc)
    lim = (yc + w) * (1 + 1e-12)
    return (yc - w) - 1e-12 * lim <= sj <= lim


@jit
def _couple(
    i, ip, el, gi, lo, hi, Arow, Brow, KK, tt, pel, pN, w, s, sigma, wc, N, wg, W, far_i, far_j, far_v, nfar
):
    """The non-local Jacobian entries of point i (element el, Gauss point gi), whose floor
    derivatives on the tracks ``lo .. hi`` are ``Arow = ∂f3/∂g``, ``Brow = ∂m3/∂g``: the
    couplings to points at most :data:`D_NEAR` elements ahead go into the wide band W,
    the others are recorded in ``far_*`` (for :func:`far_coupling`); returns the new
    number of records.

    The floor on track j is the penetration of the point ``q = KK[i, j]`` ahead, so it
    moves with ``∂e_q(s_j)/∂u = -N_h(q) + λ N_φ(q)``, ``λ = σ (y_q - s_j)(1 + tan² φ_q)``
    (``y_q`` the section's centre on the tracks, :func:`track_centre`), and ``R = K u -
    ∫ f N_h - ∫ m N_φ`` gets ``w_i N(i) (A, B) ⊗ (N_h(q) - λ N_φ(q))``. Tracks beside the
    section at q (a constant floor) do not contribute. ``ip`` is the row
    of point i among the floor points, q a floor point (element ``pel[q]``, Hermite
    values ``pN[q]``, tan φ ``tt[q]``, half width ``w[q]``)."""
    for j in range(lo, hi + 1):
        av = Arow[0, _U(j)]
        bv = Brow[0, _U(j)]
        q = KK[_U(ip), _U(j)]
        if (av == 0.0 and bv == 0.0) or q < 0 or not _on(s[_U(j)], w[_U(q)], wc):
            continue
        eq = pel[_U(q)]
        if eq - el > D_NEAR:
            far_i[_U(nfar)] = i
            far_j[_U(nfar)] = j
            far_v[_U(nfar), 0] = av
            far_v[_U(nfar), 1] = bv
            nfar += 1
            continue
        tq = tt[_U(q)]
        lev = sigma * (track_centre(w[_U(q)], wc) - s[_U(j)]) * (1.0 + tq * tq)
        for ia in range(4):
            r = 4 * el + ia + (ia & 2)
            val = wg[_U(el), _U(gi)] * N[_U(el), _U(gi), _U(ia)]
            for ib in range(4):
                cb = 4 * eq + ib + (ib & 2)
                nq = val * pN[_U(q), _U(ib)]
                W[_U(r), _U(WKL + cb - r)] += av * nq
                W[_U(r + 2), _U(WKL + cb - r - 2)] += bv * nq
                W[_U(r), _U(WKL + cb + 2 - r)] -= av * lev * nq
                W[_U(r + 2), _U(WKL + cb - r)] -= bv * lev * nq
    return nfar


@jit
def groove_assemble(
    u, nodes, i0, Mx, k, ku, sigma, wc, s, N, wg, camber, half_width, skier_force, force_shape, rho_g, Kh, Kp,
    R, W, G, KK, tt, gpos, pel, pN, pw, jac, far_i, far_j, far_v,
):  # fmt: skip
    """Residual ``R`` and, with ``jac``, the Jacobian of the FE problem on the groove law
    under the floor ``G`` of :func:`groove_floor` (tracks centred as ``wc`` says:
    :func:`track_centre`; argmax ``KK``, tan φ ``tt`` at the
    floor points; ``gpos`` the row of each Gauss point among them, ``pel, pN, pw`` their
    elements, Hermite values and half widths), in place, as
    :class:`skicarve.analyses.groove.GrooveNewton` computes them with the numpy code (the
    plain Gauss rule): the local part and the couplings to
    points at most :data:`D_NEAR` elements ahead into the wide band ``W`` (layout of
    :func:`band_to_wide`), the farther couplings recorded in ``far_*``.

    Returns ``(max |φ| over the nodes, or inf when R is not finite; number of far
    records)``."""
    ne = wg.shape[0]
    ng = NG
    m = s.size
    R[:] = 0.0
    if jac:
        W[:, :] = 0.0
    ur = np.empty_like(u)
    h0, s0, p0 = u[4 * i0], u[4 * i0 + 1], u[4 * i0 + 2]
    for i in range(nodes.size):
        ur[_U(4 * i)] = u[_U(4 * i)] - (h0 + s0 * nodes[_U(i)])
        ur[_U(4 * i + 1)] = u[_U(4 * i + 1)] - s0
        ur[_U(4 * i + 2)] = u[_U(4 * i + 2)] - p0
        ur[_U(4 * i + 3)] = u[_U(4 * i + 3)]
    fw = np.empty(ng)
    mw = np.empty(ng)
    cg = np.empty((4, ng))
    out = np.empty(18)
    Arow = np.zeros((1, m))
    Brow = np.zeros((1, m))
    nfar = np.int64(0)  # (a literal 0 would compile _couple a second time)
    i0 = np.int64(0)  # (likewise groove_section's row index)
    for e in range(ne):
        b = 4 * e
        for g in range(ng):
            h = 0.0
            phi = 0.0
            for ia in range(4):
                d = b + ia + (ia & 2)
                h += N[_U(e), _U(g), _U(ia)] * u[_U(d)]
                phi += N[_U(e), _U(g), _U(ia)] * u[_U(d + 2)]
            cphi = math.cos(phi)
            sphi = math.sin(phi)
            t = sphi / cphi
            pt = e * ng + g
            a = h + camber[_U(e), _U(g)]
            ip = gpos[_U(pt)]
            Grow = G[_U(ip) : _U(ip + 1)]
            groove_section(
                k, ku, a, t, half_width[_U(e), _U(g)], sigma, wc, s, Grow, i0, 0.0, jac, Arow, Brow, out
            )
            if jac and out[9] >= out[8]:
                nfar = _couple(
                    pt, ip, e, g, int(out[8]), int(out[9]), Arow, Brow, KK, tt, pel, pN, pw, s, sigma,
                    wc, N, wg, W, far_i, far_j, far_v, nfar,
                )  # fmt: skip
            sec2 = 1.0 + t * t
            wq = wg[_U(e), _U(g)]
            fw[_U(g)] = wq * (skier_force[_U(e), _U(g)] - rho_g[_U(e), _U(g)] * cphi + out[0])
            mw[_U(g)] = wq * (Mx * force_shape[_U(e), _U(g)] + out[1])
            cg[0, _U(g)] = -out[2] * wq
            cg[1, _U(g)] = -(out[3] * sec2 + rho_g[_U(e), _U(g)] * sphi) * wq
            cg[2, _U(g)] = -out[3] * wq
            cg[3, _U(g)] = -out[4] * sec2 * wq
        add_element_terms(R, W, e, Kh, Kp, ur, N, fw, mw, cg, jac, False, WKL)
    status = 0.0
    for i in range(nodes.size):
        status = max(status, abs(u[_U(4 * i + 2)]))
    for i in range(R.size):
        if not math.isfinite(R[_U(i)]):
            return math.inf, nfar
    return status, nfar


@jit
def far_coupling(far_i, far_j, far_v, nfar, KK, tt, gpos, pel, pN, w, s, sigma, wc, N, wg, n_dofs):
    """The far couplings recorded by :func:`groove_assemble` as ``U Vᵀ``: returns ``(U,
    v_idx, v_val)``; column ``2c`` of U multiplies the row ``N_h(q_c)`` of the c-th
    distinct far point ``q_c``, column ``2c + 1`` its row ``N_φ(q_c)``; V by the dofs and
    values of those rows' nonzeros (2K, 4). KK, tt, pel, pN, w are by floor point, gpos
    the floor-point row of each Gauss point (as :func:`groove_assemble`)."""
    slot = np.full(KK.shape[0], -1, np.int64)
    pts = np.empty(nfar, np.int64)
    K = 0
    for p in range(nfar):
        q = KK[_U(gpos[_U(far_i[_U(p)])]), _U(far_j[_U(p)])]
        if slot[_U(q)] < 0:
            slot[_U(q)] = K
            pts[_U(K)] = q
            K += 1
    U = np.zeros((n_dofs, 2 * K))
    for p in range(nfar):
        i = far_i[_U(p)]
        j = far_j[_U(p)]
        q = KK[_U(gpos[_U(i)]), _U(j)]
        c = slot[_U(q)]
        el = i // NG
        gi = i % NG
        tq = tt[_U(q)]
        lev = sigma * (track_centre(w[_U(q)], wc) - s[_U(j)]) * (1.0 + tq * tq)
        av = far_v[_U(p), 0]
        bv = far_v[_U(p), 1]
        for ia in range(4):
            r = 4 * el + ia + (ia & 2)
            val = wg[_U(el), _U(gi)] * N[_U(el), _U(gi), _U(ia)]
            U[_U(r), _U(2 * c)] += val * av
            U[_U(r + 2), _U(2 * c)] += val * bv
            U[_U(r), _U(2 * c + 1)] -= val * av * lev
            U[_U(r + 2), _U(2 * c + 1)] -= val * bv * lev
    v_idx = np.empty((2 * K, 4), np.int64)
    v_val = np.empty((2 * K, 4))
    for c in range(K):
        q = pts[_U(c)]
        el = pel[_U(q)]
        for ia in range(4):
            d = 4 * el + ia + (ia & 2)
            v_idx[_U(2 * c), _U(ia)] = d
            v_idx[_U(2 * c + 1), _U(ia)] = d + 2
            v_val[_U(2 * c), _U(ia)] = pN[_U(q), _U(ia)]
            v_val[_U(2 * c + 1), _U(ia)] = pN[_U(q), _U(ia)]
    return U, v_idx, v_val
