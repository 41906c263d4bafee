"""A new ski's discretisation in one pass: the mesh's Gauss points and Hermite basis, the
boot's load shapes, the ski's sections at the Gauss points and the element stiffness
(issue 19: a design evaluates thousands of new skis, each on a mesh of its own).

The numpy code (:class:`skicarve.solvers.mesh.HermiteMesh`, :func:`hermite_basis`,
:func:`skicarve.model.loads.boot_hat`, ``np.interp``, the stiffness ``einsum`` of
:class:`skicarve.solvers.fem.BeamSections`) is the reference. These loops do the same
operations in the same order (``np.linspace``'s ``i * step + start``, ``np.interp``'s
slope and its guard at the stations, the basis polynomials then scaled by the powers of
the element length), so the mesh, the load shapes and the sections are bit-identical to
it; the stiffness sums its four Gauss points in order, which may differ from ``einsum``'s
summation in the last bit (``tests/test_builders.py`` checks both).
"""

import numpy as np

from ...model.constants import GRAVITY
from ._jit import jit


@jit
def nodes_with_zero(x_start, x_end, n_left, n_right):
    """The nodes of :meth:`HermiteMesh.with_node_at_zero`: ``np.linspace(x_start, 0,
    n_left + 1)`` then ``np.linspace(0, x_end, n_right + 1)[1:]``."""
    nodes = np.empty(n_left + n_right + 1)
    step = (0.0 - x_start) / n_left
    for i in range(n_left):
        nodes[i] = i * step + x_start
    nodes[n_left] = 0.0
    step = x_end / n_right
    for i in range(1, n_right):
        nodes[n_left + i] = i * step
    nodes[n_left + n_right] = x_end
    return nodes


@jit
def _interval(x, xp, j):
    """numpy's interval of ``np.interp`` for ``x``: -1 left of ``xp``, ``xp.size`` right of
    it, else ``j`` with ``xp[j] <= x < xp[j + 1]`` (or the last station), searched
    onwards from the guess ``j`` (the Gauss points come in increasing order)."""
    n = xp.size
    if x < xp[0]:
        return -1
    if x > xp[n - 1]:
        return n
    if j < 0 or j >= n or xp[j] > x:
        j = 0
    while j < n - 1 and xp[j + 1] <= x:
        j += 1
    return j


@jit
def _interp_guard(x, j, xp, fp, f, r):
    """numpy's guard of ``np.interp`` where the slope form gave NaN (an infinite slope):
    the form from the right end of the interval, and if still NaN a flat interval's value."""
    if r == r or x != x or j < 0 or j >= xp.size - 1:
        return r
    if xp[j] == x:
        return fp[f, j]
    s = (fp[f, j + 1] - fp[f, j]) / (xp[j + 1] - xp[j])
    r = s * (x - xp[j + 1]) + fp[f, j + 1]
    if r != r and fp[f, j] == fp[f, j + 1]:
        r = fp[f, j]
    return r


@jit
def _gauss_sections(nodes, xi, xs, stations):
    """Element lengths, Gauss points and ``np.interp`` of each station array there.

    numpy's way: the interval j of each point (onwards: the points increase), then per
    field its slope there times the offset from the interval's start plus the start
    value; outside the stations and at the last one the end value (offset 0 from there),
    at a station its value (offset 0). A NaN (an infinite slope) is left for the caller.
    """
    ne = nodes.size - 1
    ng = xi.size
    ns = xs.size
    nf = stations.shape[0]
    slopes = np.empty((nf, ns))
    for f in range(nf):
        for j in range(ns - 1):
            slopes[f, j] = (stations[f, j + 1] - stations[f, j]) / (xs[j + 1] - xs[j])
        slopes[f, ns - 1] = 0.0
    le = np.empty(ne)
    xg = np.empty((ne, ng))
    sec = np.empty((nf, ne, ng))
    npt = ne * ng
    jp = np.empty(npt, np.int64)
    dp = np.empty(npt)
    j = np.int64(0)  # (a literal 0 would compile _interval a second time)
    for e in range(ne):
        L = nodes[e + 1] - nodes[e]
        le[e] = L
        for g in range(ng):
            x = nodes[e] + L * xi[g]
            xg[e, g] = x
            p = e * ng + g
            j = _interval(x, xs, j) if x == x else j
            if j < 0:
                jp[p], dp[p] = 0, 0.0
            elif j >= ns - 1:
                jp[p], dp[p] = ns - 1, 0.0
            else:
                jp[p], dp[p] = j, x - xs[j]
            if x != x:
                dp[p] = x
    for f in range(nf):
        for p in range(npt):
            jj = jp[p]
            sec[f, p // ng, p % ng] = slopes[f, jj] * dp[p] + stations[f, jj]
    return le, xg, sec


@jit
def build(nodes, xi, gw, b, xs, stations):
    """Everything a new ski's first FE solve needs that depends on its mesh and data.

    Parameters
    ----------
    nodes : (n + 1,) node positions [m]; ``xi``, ``gw``: Gauss points on [0, 1] and weights.
    b : boot half-length [m].
    xs : (ns,) stations [m]; ``stations``: (5, ns) w, c [m], EI, GJ [N m²], ρ [kg/m] there.

    Returns
    -------
    le, xg, wg, N, dN, d2N, force_shape, moment_shape, sections (5, ne, ng), Kh, Kp
        As :class:`HermiteMesh`, :func:`boot_hat` / :func:`boot_moment_shape` at ``xg``,
        ``np.interp`` of each station array at ``xg``, and ``Σ_g w_g EI N''_a N''_b``,
        ``Σ_g w_g GJ N'_a N'_b`` per element.
    """
    ne = nodes.size - 1
    ng = xi.size
    nf = stations.shape[0]
    le, xg, sec = _gauss_sections(nodes, xi, xs, stations)
    wg = np.empty((ne, ng))
    N = np.empty((ne, ng, 4))
    dN = np.empty((ne, ng, 4))
    d2N = np.empty((ne, ng, 4))
    force = np.empty((ne, ng))
    moment = np.empty((ne, ng))
    Kh = np.zeros((ne, 4, 4))
    Kp = np.zeros((ne, 4, 4))
    bb = b**2
    for e in range(ne):
        L = le[e]
        L2 = L * L
        for g in range(ng):
            x1 = xi[g]
            x2 = x1 * x1
            x3 = x2 * x1
            N[e, g, 0] = 1 - 3 * x2 + 2 * x3
            N[e, g, 1] = (x1 - 2 * x2 + x3) * L
            N[e, g, 2] = 3 * x2 - 2 * x3
            N[e, g, 3] = (x3 - x2) * L
            dN[e, g, 0] = (-6 * x1 + 6 * x2) / L
            dN[e, g, 1] = 1 - 4 * x1 + 3 * x2
            dN[e, g, 2] = (6 * x1 - 6 * x2) / L
            dN[e, g, 3] = -2 * x1 + 3 * x2
            d2N[e, g, 0] = (-6 + 12 * x1) / L2
            d2N[e, g, 1] = (-4 + 6 * x1) / L
            d2N[e, g, 2] = (6 - 12 * x1) / L2
            d2N[e, g, 3] = (-2 + 6 * x1) / L
            x = xg[e, g]
            w = 0.5 * L * gw[g]
            wg[e, g] = w
            s = max(1.0 - abs(x) / b, 0.0) / b
            force[e, g] = s
            moment[e, g] = 6.0 * x * s / bb
            for f in range(nf):
                r = sec[f, e, g]
                if r != r:  # (rare: an infinite slope)
                    sec[f, e, g] = _interp_guard(x, _interval(x, xs, np.int64(0)), xs, stations, f, r)
            wEI = w * sec[2, e, g]
            wGJ = w * sec[3, e, g]
            for a in range(4):
                ha = wEI * d2N[e, g, a]
                pa = wGJ * dN[e, g, a]
                for c in range(4):
                    Kh[e, a, c] += ha * d2N[e, g, c]
                    Kp[e, a, c] += pa * dN[e, g, c]
    return le, xg, wg, N, dN, d2N, force, moment, sec, Kh, Kp


@jit
def section_parts(nodes, wg, N, force, rho, xs, ws, cs, rhos):
    """What :class:`skicarve.solvers.fem.BeamSections` derives from the sections and the
    ski profile for the compiled solver (as its numpy code does): ``rho_g`` = ρ g [N/m],
    ``dR_dMx`` (the residual's derivative with respect to Mx: ``-Σ_g w_g s N_a`` on the φ
    dofs, assembled element by element), ``nodal`` = (c, w) at the nodes [m], ``prof`` =
    (x, w, c) of the stations and the station table (:func:`station_table`: the stations
    strictly inside an element, ``st_e`` and the rows x, |Δc'|, |Δw'| of ``table``); and
    for the post-processing the grid x (the nodes and the element midpoints) and w, c [m]
    and ρ [kg/m] there (``rhos`` the stations' ρ)."""
    ne, ng = wg.shape
    rho_g = np.empty((ne, ng))
    dR = np.zeros(4 * (ne + 1))
    for e in range(ne):
        for g in range(ng):
            rho_g[e, g] = rho[e, g] * GRAVITY
        for a in range(4):
            acc = 0.0
            for g in range(ng):
                acc += wg[e, g] * force[e, g] * N[e, g, a]
            dR[4 * e + 2 + (a // 2) * 4 + a % 2] += -acc
    ns = xs.size
    nodal = np.empty((2, nodes.size))
    nodal[0] = _interp_sorted(nodes, xs, cs)
    nodal[1] = _interp_sorted(nodes, xs, ws)
    prof = np.empty((3, ns))
    prof[0], prof[1], prof[2] = xs, ws, cs
    st_e, table = station_table(nodes, xs, ws, cs)
    gx = np.empty(2 * ne + 1)
    for i in range(ne + 1):
        gx[2 * i] = nodes[i]
    for i in range(ne):
        gx[2 * i + 1] = 0.5 * (nodes[i + 1] + nodes[i])
    sec_x = np.empty((3, gx.size))
    sec_x[0] = _interp_sorted(gx, xs, ws)
    sec_x[1] = _interp_sorted(gx, xs, cs)
    sec_x[2] = _interp_sorted(gx, xs, rhos)
    return rho_g, dR, nodal, prof, st_e, table, gx, sec_x


@jit
def station_table(nodes, xs, ws, cs):
    """:func:`skicarve.solvers.contact_rule.station_table`: the stations strictly inside
    the elements (by more than 1e-12 of the mesh's span), their elements and the rows x
    [m], |Δc'| and |Δw'| [-] (the jumps of slope there), as a (4, n) table whose first row
    is the element as a float (the compiled assembly's layout)."""
    ns = xs.size
    ne = nodes.size - 1
    tol = 1e-12 * (nodes[ne] - nodes[0])
    keep = np.zeros(ns, np.bool_)
    el = np.zeros(ns, np.int64)
    e = 0
    m = 0
    for i in range(1, ns - 1):
        x = xs[i]
        while e < ne and nodes[e + 1] <= x:  # searchsorted right, minus one, clipped
            e += 1
        k = min(max(e, 0), ne - 1)
        if x > nodes[k] + tol and x < nodes[k + 1] - tol:
            keep[i] = True
            el[i] = k
            m += 1
    st_e = np.empty(m, np.int64)
    table = np.empty((4, m))
    j = 0
    for i in range(1, ns - 1):
        if keep[i]:
            dc0 = (cs[i] - cs[i - 1]) / (xs[i] - xs[i - 1])
            dc1 = (cs[i + 1] - cs[i]) / (xs[i + 1] - xs[i])
            dw0 = (ws[i] - ws[i - 1]) / (xs[i] - xs[i - 1])
            dw1 = (ws[i + 1] - ws[i]) / (xs[i + 1] - xs[i])
            st_e[j] = el[i]
            table[0, j] = el[i]
            table[1, j] = xs[i]
            table[2, j] = abs(dc1 - dc0)
            table[3, j] = abs(dw1 - dw0)
            j += 1
    return st_e, table


@jit
def _interp_sorted(x, xp, fp):
    """``np.interp(x, xp, fp)`` for non-decreasing ``x`` (numpy's algorithm, the interval
    searched onwards from the last one)."""
    n = xp.size
    out = np.empty(x.size)
    j = np.int64(0)  # (a literal 0 would compile _interval a second time)
    for i in range(x.size):
        xi = x[i]
        if xi != xi:
            out[i] = xi
            continue
        j = _interval(xi, xp, j)
        if j < 0:
            out[i] = fp[0]
        elif j >= n - 1 or xp[j] == xi:
            out[i] = fp[min(j, n - 1)]
        else:
            s = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
            r = s * (xi - xp[j]) + fp[j]
            if r != r:
                r = s * (xi - xp[j + 1]) + fp[j + 1]
                if r != r and fp[j] == fp[j + 1]:
                    r = fp[j]
            out[i] = r
    return out


@jit
def _gradient(f, x):
    """``np.gradient(f, x)`` (1-D, edge order 1): numpy's second-order differences on
    uneven spacing, its central ones when every spacing is the same."""
    n = f.size
    out = np.empty(n)
    dx = np.empty(n - 1)
    uniform = True
    for i in range(n - 1):
        dx[i] = x[i + 1] - x[i]
        if dx[i] != dx[0]:
            uniform = False
    if uniform:
        h = dx[0]
        for i in range(1, n - 1):
            out[i] = (f[i + 1] - f[i - 1]) / (2.0 * h)
    else:
        for i in range(1, n - 1):
            dx1, dx2 = dx[i - 1], dx[i]
            a = -(dx2) / (dx1 * (dx1 + dx2))
            b = (dx2 - dx1) / (dx1 * dx2)
            c = dx1 / (dx2 * (dx1 + dx2))
            out[i] = a * f[i - 1] + b * f[i] + c * f[i + 1]
    out[0] = (f[1] - f[0]) / dx[0]
    out[n - 1] = (f[n - 1] - f[n - 2]) / dx[n - 2]
    return out


@jit
def _mean(a):
    """``np.mean`` of a 1-D array of at most 128 numbers: numpy's pairwise sum (eight
    running sums, then the rest one by one) divided by the count."""
    n = a.size
    if n < 8:
        s = 0.0
        for i in range(n):
            s += a[i]
        return s / n
    r = a[:8].copy()
    m = n - n % 8
    for i in range(8, m, 8):
        for k in range(8):
            r[k] += a[i + k]
    s = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
    for i in range(m, n):
        s += a[i]
    return s / n


@jit
def start_profile(nodes, xs, ws, cs, x_tc, x_sc, n_mean):
    """What the FE solver's default start needs of a ski (as
    :attr:`skicarve.solvers.discretisation.Discretisation.start_profile` computes it with
    numpy): the mean half width over ``n_mean`` even points between the widest points
    ``x_tc``, ``x_sc`` [m], and w, c [m] and their ``np.gradient`` at the nodes with x
    clipped to that stretch."""
    xm = np.empty(n_mean)
    step = (x_sc - x_tc) / (n_mean - 1)
    for i in range(n_mean - 1):
        xm[i] = i * step + x_tc
    xm[n_mean - 1] = x_sc
    w_mean = _mean(_interp_sorted(xm, xs, ws))
    xc = np.empty(nodes.size)
    for i in range(nodes.size):
        xc[i] = min(max(nodes[i], x_tc), x_sc)
    W = _interp_sorted(xc, xs, ws)
    C = _interp_sorted(xc, xs, cs)
    return w_mean, W, C, _gradient(W, nodes), _gradient(C, nodes)
