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
from .kinks import KINK_ITERATIONS, KINK_XTOL, _interp1, _point_fields, falsi_point, illinois_update
from .line import _law_section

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


@jit
def _fe_element(nodes, x):
    """The element of the mesh ``nodes`` that ``x`` lies in, as ``HermiteMesh.evaluate``
    finds it (``searchsorted(nodes, x, "right") - 1``, clipped to the elements)."""
    lo = 0
    hi = nodes.size
    while lo < hi:  # (first node > x)
        mid = (lo + hi) // 2
        if nodes[_U(mid)] <= x:
            lo = mid + 1
        else:
            hi = mid
    return min(max(lo - 1, 0), nodes.size - 2)


@jit
def _section_at(u, nodes, x, xs, ws, cs):
    """``(a, tan φ, w)`` at ``x`` [m]: ``a = h + c``, the fields of the dofs ``u`` on the mesh
    ``nodes`` and the ski data ``(xs, ws, cs)`` interpolated (as ``fields._split_correction``'s
    ``fields_at``)."""
    e = _fe_element(nodes, x)
    h, phi, _, _, _, _ = _point_fields(u, e, nodes[_U(e)], nodes[_U(e + 1)], x)
    return h + _interp1(x, xs, cs), math.tan(phi), _interp1(x, xs, ws)


@jit
def _post_bounds(nx, ng, p_nodes, xg, an_all, t_all, w_all, ey, c_gk, st_e, st_jc, st_jw, cand, bound):
    """The kink candidates of the post mesh and their error bounds [N] (as
    ``contact_rule._kink_bounds``): ``cand`` (4, m) rows element, sample, function and
    ``bound`` (m + stations); returns the number of contact candidates."""
    ne = p_nodes.size - 1
    ns = ng + 2
    nf = 4 if math.isfinite(ey) else 2
    tmax = np.empty(ne)
    C = np.empty(ne)
    F = np.empty((ns, 4))
    X = np.empty(ns)
    nc = 0
    for e in range(ne):
        i0 = 0.0
        tm = 0.0
        for s in range(ns):
            if s == 0:
                p = e
                X[0] = p_nodes[_U(e)]
            elif s == ns - 1:
                p = e + 1
                X[_U(s)] = p_nodes[_U(e + 1)]
            else:
                p = nx + e * ng + s - 1
                X[_U(s)] = xg[_U(e * ng + s - 1)]
            a = an_all[_U(p)]
            t = abs(t_all[_U(p)])
            w = w_all[_U(p)]
            tw = t * w
            F[_U(s), 0] = tw - a
            F[_U(s), 1] = -tw - a
            F[_U(s), 2] = F[_U(s), 0] - ey
            F[_U(s), 3] = F[_U(s), 1] - ey
            width = min(2.0 * w, max(F[_U(s), 0], 0.0) / max(t, 1e-300))
            if width > i0 or s == 0:
                i0 = width
            if t > tm or s == 0:
                tm = t
        le = p_nodes[_U(e + 1)] - p_nodes[_U(e)]
        C[_U(e)] = c_gk * i0 * le * le
        tmax[_U(e)] = tm
        for i in range(ns - 1):
            for j in range(nf):
                if (F[_U(i), _U(j)] > 0.0) != (F[_U(i + 1), _U(j)] > 0.0):
                    cand[0, _U(nc)] = e
                    cand[1, _U(nc)] = i
                    cand[2, _U(nc)] = j
                    bound[_U(nc)] = (
                        C[_U(e)] * abs(F[_U(i + 1), _U(j)] - F[_U(i), _U(j)]) / (X[_U(i + 1)] - X[_U(i)])
                    )
                    nc += 1
    for s in range(st_e.size):
        e = st_e[_U(s)]
        bound[_U(nc + s)] = C[_U(e)] * (st_jc[_U(s)] + tmax[_U(e)] * st_jw[_U(s)])
    return nc


@jit
def _locate(u, nodes, xa, xb, fa, fb, j, ey, x_tol, xs, ws, cs):
    """x [m] of the kink of function ``j`` bracketed by ``[xa, xb]`` (values ``fa, fb``), by
    the Illinois method of ``contact_rule._locate_kinks``."""
    sign = 1.0 if j % 2 == 0 else -1.0
    shift = ey if j >= 2 else 0.0
    for _ in range(KINK_ITERATIONS):
        xc = falsi_point(xa, xb, fa, fb)
        a, t, w = _section_at(u, nodes, xc, xs, ws, cs)
        fc = sign * abs(t) * w - a - shift
        xa, xb, fa, fb, step = illinois_update(xa, xb, fa, fb, xc, fc)
        if not step > x_tol:
            break
    return xb


@jit
def post_split(
    u,
    nodes,
    p_nodes,
    xg,
    wg,
    a_all,
    t_all,
    w_all,
    rf,
    rm,
    rw,
    st_e,
    st_x,
    st_jc,
    st_jw,
    xs,
    ws,
    cs,
    c_gk,
    k,
    ey,
    budget,
    gx,
    gw,
    dE,
):
    """The contact-aware corrections of the post-processing's integrals (what
    ``fields._split_correction`` computes with numpy, the rule of
    :func:`skicarve.solvers.contact_rule.split_rule` on the post mesh): the corrections of
    the element integrals into ``dE`` (2, 2, ne) (zeros where no element is cut) and the
    correction of the contact area [m²], returned with the number of elements cut (0: the
    plain rule is within ``budget``).

    ``u`` the dofs on the FE mesh ``nodes``; ``p_nodes``, ``xg``, ``wg`` the post mesh's nodes
    (the grid x) and Gauss points and weights (raveled); ``a_all, t_all, w_all`` and the
    snow's line force, torque and contact width ``rf, rm, rw`` at all post points (the grid
    x first); the post mesh's station table ``st_*``; the ski data ``xs, ws, cs``; ``c_gk``
    the Gauss rule's kink constant times k; ``gx``, ``gw`` the Gauss points and weights on
    [0, 1] (weights summing to 1)."""
    nx = p_nodes.size
    ne = nx - 1
    ng = gx.size
    nf = 4 if math.isfinite(ey) else 2
    m_max = ne * (ng + 1) * nf
    cand = np.empty((3, m_max), np.int64)
    bound = np.empty(m_max + st_e.size)
    nc = _post_bounds(nx, ng, p_nodes, xg, a_all, t_all, w_all, ey, c_gk, st_e, st_jc, st_jw, cand, bound)
    nb = nc + st_e.size
    total = 0.0
    for c in range(nb):
        total += bound[_U(c)]
    dE[:] = 0.0
    if not total > budget:
        return 0, 0.0
    order = np.argsort(bound[:nb], kind="mergesort")
    flag = np.ones(nb, np.bool_)
    acc = 0.0
    for r in range(nb):
        acc += bound[order[_U(r)]]
        if acc <= budget:
            flag[order[_U(r)]] = False
        else:
            break
    x_tol = math.inf
    for e in range(ne):
        x_tol = min(x_tol, p_nodes[_U(e + 1)] - p_nodes[_U(e)])
    x_tol *= KINK_XTOL
    ke = np.empty(nb, np.int64)
    kx = np.empty(nb)
    m = 0
    for c in range(nb):
        if not flag[_U(c)]:
            continue
        if c < nc:
            e = cand[0, _U(c)]
            i = cand[1, _U(c)]
            j = cand[2, _U(c)]
            pa = e if i == 0 else nx + e * ng + i - 1
            pb = e + 1 if i == ng else nx + e * ng + i
            xa = p_nodes[_U(e)] if i == 0 else xg[_U(e * ng + i - 1)]
            xb = p_nodes[_U(e + 1)] if i == ng else xg[_U(e * ng + i)]
            sa = 1.0 if j % 2 == 0 else -1.0
            fa = sa * abs(t_all[_U(pa)]) * w_all[_U(pa)] - a_all[_U(pa)]
            fb = sa * abs(t_all[_U(pb)]) * w_all[_U(pb)] - a_all[_U(pb)]
            if j >= 2:
                fa -= ey
                fb -= ey
            kx[_U(m)] = _locate(u, nodes, xa, xb, fa, fb, j, ey, x_tol, xs, ws, cs)
            ke[_U(m)] = e
        else:
            s = c - nc
            kx[_U(m)] = st_x[_U(s)]
            ke[_U(m)] = st_e[_U(s)]
        m += 1
    # the pieces of each cut element, by element and then along x (contact_rule._split_points)
    o1 = np.argsort(kx[:m], kind="mergesort")
    o2 = np.argsort(ke[:m][o1], kind="mergesort")
    order_k = o1[o2]
    n_cut = 0
    area = 0.0
    r = 0
    while r < m:
        e = ke[order_k[_U(r)]]
        r_end = r
        while r_end < m and ke[order_k[_U(r_end)]] == e:
            r_end += 1
        n_cut += 1
        x_end = p_nodes[_U(e + 1)]
        p0 = p_nodes[_U(e)]
        sf0 = sm0 = sf1 = sm1 = 0.0
        for q in range(r, r_end + 1):
            p1 = kx[order_k[_U(q)]] if q < r_end else x_end
            L = p1 - p0
            for g in range(ng):
                xq = p0 + L * gx[_U(g)]
                wq = L * gw[_U(g)]
                a, t, w = _section_at(u, nodes, xq, xs, ws, cs)
                f, mm, _, _, _, width = _law_section(k, ey, a, t, w)
                lever = wq * (x_end - xq)
                sf0 += wq * f
                sm0 += wq * mm
                sf1 += lever * f
                sm1 += lever * mm
                area += wq * width
            p0 = p1
        r = r_end
        # minus the plain rule of the element
        for g in range(ng):
            q = e * ng + g
            wgt = wg[_U(q)]
            w1 = wgt * (x_end - xg[_U(q)])
            sf0 -= wgt * rf[_U(nx + q)]
            sm0 -= wgt * rm[_U(nx + q)]
            sf1 -= w1 * rf[_U(nx + q)]
            sm1 -= w1 * rm[_U(nx + q)]
            area -= wgt * rw[_U(nx + q)]
        dE[0, 0, _U(e)] = sf0
        dE[0, 1, _U(e)] = sm0
        dE[1, 0, _U(e)] = sf1
        dE[1, 1, _U(e)] = sm1
    return n_cut, area
