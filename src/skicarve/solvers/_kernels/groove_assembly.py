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
from .groove_section import groove_section_runs

_U = np.uint64  # cast of an index known to be >= 0 (see linalg.block_lu)


@jit(inline="always")
def _record(far_i, far_q, far_v, rec, i, q, sa, sb, sal, sbl):
    """Record the couplings of point i (a Gauss point, flattened) to the floor point q
    ahead, summed over the tracks whose floor is q's line (the runs of
    :func:`~skicarve.solvers._kernels.groove_section.groove_section_runs`): ``sa = Σ A``,
    ``sb = Σ B``, ``sal = Σ A λ``, ``sbl = Σ B λ``, as entry ``rec`` of ``far_*``."""
    far_i[_U(rec)] = i
    far_q[_U(rec)] = q
    far_v[_U(rec), 0] = sa
    far_v[_U(rec), 1] = sb
    far_v[_U(rec), 2] = sal
    far_v[_U(rec), 3] = sbl


@jit(inline="always")
def _near_pair(el, gi, q, eq, sa, sb, sal, sbl, pN, N, wg, W):
    """Add the couplings of a record (:func:`_record`) of Gauss point ``gi`` of element
    ``el`` to the floor point q in element ``eq``, at most :data:`D_NEAR` elements ahead,
    into the wide band W."""
    for ia in range(4):
        r = 4 * el + ia + (ia & 2)
        val = wg[_U(el), _U(gi)] * N[_U(el), _U(gi), _U(ia)]
        for ib in range(4):
            cb = 4 * eq + ib + (ib & 2)
            nq = val * pN[_U(q), _U(ib)]
            W[_U(r), _U(WKL + cb - r)] += sa * nq
            W[_U(r + 2), _U(WKL + cb - r - 2)] += sb * nq
            W[_U(r), _U(WKL + cb + 2 - r)] -= sal * nq
            W[_U(r + 2), _U(WKL + cb - r)] -= sbl * nq


@jit
def groove_assemble(
    u, nodes, i0, Mx, k, ku, sigma, wc, s, N, wg, camber, half_width, skier_force, force_shape, rho_g, Kh, Kp,
    R, W, G, KK, tt, gpos, pel, pN, pw, jac, far_i, far_q, far_v,
):  # fmt: skip
    """Residual ``R`` and, with ``jac``, the Jacobian of the FE problem on the groove law
    under the floor ``G`` of :func:`groove_floor` (tracks centred as ``wc`` says:
    :func:`track_centre`; argmax ``KK``, tan φ ``tt`` at the
    floor points; ``gpos`` the row of each Gauss point among them, ``pel, pN, pw`` their
    elements, Hermite values and half widths), in place, as
    :class:`skicarve.analyses.groove.GrooveNewton` computes them with the numpy code (the
    plain Gauss rule): the local part and the couplings to
    points at most :data:`D_NEAR` elements ahead into the wide band ``W`` (layout of
    :func:`band_to_wide`), the farther couplings recorded in ``far_*`` (from the start;
    they hold one record per Gauss point and track, ``n_gauss_points * s.size``: the
    records of the near ones wait at their end, work space).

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
    PQ = np.empty(m + 1, np.int64)  # the runs of groove_section_runs
    PV = np.empty((m + 1, 4))
    nfar = np.int64(0)
    # the near couplings of an element are kept at the top of far_* (the records of all
    # runs, far and near, fit in it: at most m runs a Gauss point) and added to W after
    # its Gauss points, in the order found (the same sums as when they were added at
    # once); written into W inside the loop over the Gauss points they made the sections
    # ~15 % slower (the compiler then reloads the sections' data after every store to W)
    top = far_i.size
    for e in range(ne):
        b = 4 * e
        nnear = 0
        for g in range(ng):
            h = 0.0
            for ia in range(4):
                h += N[_U(e), _U(g), _U(ia)] * u[_U(b + ia + (ia & 2))]
            pt = e * ng + g
            a = h + camber[_U(e), _U(g)]
            ip = gpos[_U(pt)]
            # tan φ as groove_floor computed it at this point (the same φ: the same dofs
            # and Hermite values); cos φ, sin φ from it (|φ| < π/2): no sin, cos, tan here
            t = tt[_U(ip)]
            cphi = 1.0 / math.sqrt(1.0 + t * t)
            sphi = t * cphi
            groove_section_runs(
                k, ku, a, t, half_width[_U(e), _U(g)], sigma, wc, s, G, KK, pw, ip, jac, PQ, PV, out
            )
            if jac:
                for r in range(int(out[8])):
                    # the floor on the run's tracks is the line of the point q ahead: it moves
                    # with -N_h(q) + λ N_φ(q), λ = σ (y_q - s_j)(1 + tan² φ_q), y_q its
                    # centre on the tracks (track_centre)
                    q = PQ[_U(r)]
                    tq = tt[_U(q)]
                    f = sigma * (1.0 + tq * tq)
                    if pel[_U(q)] - e > D_NEAR:  # far: the low-rank part (far_coupling)
                        rec = nfar
                        nfar += 1
                    else:  # near: kept at the top of far_* until the element's loop ends
                        nnear += 1
                        rec = top - nnear
                    _record(
                        far_i, far_q, far_v, rec, pt, q, PV[_U(r), 0], PV[_U(r), 1], f * PV[_U(r), 2],
                        f * PV[_U(r), 3],
                    )  # fmt: skip
            sec2 = 1.0 + t * t
            wq = wg[_U(e), _U(g)]
            fw[_U(g)] = wq * (skier_force[_U(e), _U(g)] - rho_g[_U(e), _U(g)] * cphi + out[0])
            mw[_U(g)] = wq * (Mx * force_shape[_U(e), _U(g)] + out[1])
            cg[0, _U(g)] = -out[2] * wq
            cg[1, _U(g)] = -(out[3] * sec2 + rho_g[_U(e), _U(g)] * sphi) * wq
            cg[2, _U(g)] = -out[3] * wq
            cg[3, _U(g)] = -out[4] * sec2 * wq
        for p in range(nnear):
            rec = top - 1 - p
            q = far_q[_U(rec)]
            _near_pair(
                e, far_i[_U(rec)] - e * ng, q, pel[_U(q)], far_v[_U(rec), 0], far_v[_U(rec), 1],
                far_v[_U(rec), 2], far_v[_U(rec), 3], pN, N, wg, W,
            )  # fmt: skip
        add_element_terms(R, W, e, Kh, Kp, ur, N, fw, mw, cg, jac, False, WKL)
    status = 0.0
    for i in range(nodes.size):
        status = max(status, abs(u[_U(4 * i + 2)]))
    for i in range(R.size):
        if not math.isfinite(R[_U(i)]):
            return math.inf, nfar
    return status, nfar


@jit
def far_coupling(far_i, far_q, far_v, nfar, pel, pN, N, wg, n_dofs):
    """The far couplings recorded by :func:`groove_assemble` as ``U Vᵀ``: returns ``(U,
    v_idx, v_val)``; column ``2c`` of U multiplies the row ``N_h(q_c)`` of the c-th
    distinct far point ``q_c``, column ``2c + 1`` its row ``N_φ(q_c)``; V by the dofs and
    values of those rows' nonzeros (2K, 4). A record is a Gauss point (flattened), the
    floor point q and the sums ``Σ A, Σ B, Σ A λ, Σ B λ`` over its tracks on q
    (:func:`_record`); pel, pN are by floor point."""
    slot = np.full(pel.size, -1, np.int64)
    pts = np.empty(nfar, np.int64)
    K = 0
    for p in range(nfar):
        q = far_q[_U(p)]
        if slot[_U(q)] < 0:
            slot[_U(q)] = K
            pts[_U(K)] = q
            K += 1
    U = np.zeros((n_dofs, 2 * K))
    for p in range(nfar):
        i = far_i[_U(p)]
        c = slot[_U(far_q[_U(p)])]
        el = i // NG
        gi = i % NG
        sa = far_v[_U(p), 0]
        sb = far_v[_U(p), 1]
        sal = far_v[_U(p), 2]
        sbl = far_v[_U(p), 3]
        for ia in range(4):
            r = 4 * el + ia + (ia & 2)
            val = wg[_U(el), _U(gi)] * N[_U(el), _U(gi), _U(ia)]
            U[_U(r), _U(2 * c)] += val * sa
            U[_U(r + 2), _U(2 * c)] += val * sb
            U[_U(r), _U(2 * c + 1)] -= val * sal
            U[_U(r + 2), _U(2 * c + 1)] -= val * sbl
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
