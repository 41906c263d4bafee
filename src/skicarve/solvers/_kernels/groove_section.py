"""Compiled groove law, the section (issue 15): the floor of every Gauss point on every
track (a suffix maximum along x) and the line resultants under it.

They compute what the numpy reference computes (:func:`skicarve.model.groove.section_penetrations`,
:func:`~skicarve.model.groove.floor_line_reaction`, :func:`skicarve.analyses.groove_newton.suffix_argmax`)
in single passes; the width integral under the floor is exact on every linear piece
(Simpson's rule), so both codes agree to round-off (``tests/test_groove_kernels.py``).
Layout as in :mod:`skicarve.solvers.fem` (see :mod:`skicarve.solvers._kernels.groove`).
"""

import math

import numpy as np

from ._jit import jit
from .line import _linear_section

_U = np.uint64  # cast of an index known to be >= 0 (see linalg.block_lu)
#: Floor of a track that no point ahead reaches (as :data:`skicarve.model.groove.NO_FLOOR`).
NO_FLOOR = -1.0


@jit(inline="always")
def _above(lo, hi, q0, q1, lev):
    """The part ``[r0, r1]`` of ``[q0, q1]`` where the linear function with the values lo,
    hi at its ends exceeds lev (``r0 = r1`` when nowhere)."""
    a0 = lo - lev
    a1 = hi - lev
    p0 = a0 > 0.0
    p1 = a1 > 0.0
    if p0 and p1:
        return q0, q1
    if not (p0 or p1):
        return q0, q0
    zc = q0 + (q1 - q0) * a0 / (a0 - a1)
    if p0:
        return q0, max(zc, q0)
    return zc, max(q1, zc)


#: Tracks that :func:`_count_below` scans before it bisects the rest: the contact of a
#: carving section spans the first few tracks (8 of 41 on ski A at 45°), where a scan
#: from the edge costs about half numpy's bisection (~15 against ~26 ns).
_SCAN = 12


@jit(inline="always")
def _count_below(s, v, right):
    """``np.searchsorted(s, v, side="right" if right else "left")`` for the increasing
    tracks ``s``: the number of tracks below v (``right``: at or below), scanned from the
    first track, the rest bisected after :data:`_SCAN` of them (the same index: a NaN v
    counts all of them, as numpy sorts NaN last)."""
    m = s.size
    for j in range(min(_SCAN, m)):
        if (s[_U(j)] > v) if right else (s[_U(j)] >= v):
            return j
    if m <= _SCAN:
        return m
    if right:
        return _SCAN + int(np.searchsorted(s[_SCAN:], v, side="right"))
    return _SCAN + int(np.searchsorted(s[_SCAN:], v, side="left"))


@jit(inline="always")
def _track_range(E, T, s):
    """The track intervals ``j0 .. j1 - 1`` on which ``e = E - T s`` can be positive
    (``s < E/T`` for T > 0, ``s > E/T`` for T < 0); ``j1 = 0``: none."""
    m = s.size
    j0 = 0
    j1 = m - 1
    if T > 0.0:
        if E <= 0.0:
            j1 = 0
        else:  # the number of tracks below E/T (at most m - 1): a scan, then a bisection
            j1 = min(m - 1, _count_below(s, E / T, False))
    elif T < 0.0:  # the last track at or below E/T (at least 0)
        j0 = min(m - 1, max(0, _count_below(s, E / T, True) - 1))
    elif E <= 0.0:
        j1 = 0
    return j0, j1


@jit(inline="always")
def track_centre(w, wc):
    """The track coordinate of the section's centre line ``y = 0`` [m]: ``max(w, wc)``
    (:func:`skicarve.model.groove.track_centre`; ``wc = 0``: the carve's tracks from the
    loaded edge, ``s = w + σ y``; ``wc = w_max``: the schuss's straight tracks, ``s = w_max
    + σ y``, lines of constant y)."""
    return max(w, wc)


@jit(inline="always")
def _fraction(Sb, sl, sr):
    """The fraction of the track interval ``[sl, sr]`` up to ``Sb`` (clipped to [0, 1]);
    1 without a division where ``Sb = sr`` (every interval but a section's last: the
    same bits, ``x / x = 1``)."""
    if Sb == sr:
        return 1.0
    return min(max((Sb - sl) / (sr - sl), 0.0), 1.0)


@jit(inline="always")
def _loading(E, T, hi, s, G, i, j0, j1, Sa, Ga):
    """Whether ``e >= g`` at every node of the intervals ``j0 .. j1 - 1`` that
    :func:`groove_section` visits (then everywhere on them: both are linear in between)."""
    if Ga > E - T * Sa:
        return False
    for j in range(j0, j1):
        if Sa >= hi:
            break
        sl = s[_U(j)]
        sr = s[_U(j + 1)]
        Sb = min(sr, hi)
        lam = _fraction(Sb, sl, sr)
        Gb = G[_U(i), _U(j)] + lam * (G[_U(i), _U(j + 1)] - G[_U(i), _U(j)])
        if Gb > E - T * Sb:
            return False
        Sa = Sb
    return True


@jit(inline="always")
def _piece_sums(k, ku, E, T, yc, sigma, Sa, Ga, dG, P0, P1):
    """The integrals of one linear piece ``[P0, P1]`` of the pressure (floor ``Ga + dG (q
    - Sa)``, penetration ``E - T q``, lever ``y = σ (q - yc)``): the branch is the one at
    its middle, the part where ``p > 0`` is integrated by Simpson's rule (exact: p is
    linear). Returns ``(f, m, ∫ c, ∫ c y, ∫ c y², width, p_max)`` of the piece, its end
    pressures ``L0, L1`` and ``(cg, h6, q0, qm, q1)`` for :func:`_piece_floor_derivative`
    (all zero but ``q* = P0`` below the floor of the no-spring-back limit). As values, so
    that the callers sum them in locals (an array of accumulators was loaded and stored
    at every piece)."""
    qm = 0.5 * (P0 + P1)
    unload = (Ga + dG * (qm - Sa)) - (E - T * qm) > 0.0
    if unload and ku == math.inf:  # no spring-back: nothing pushes below the floor
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, P0, P0, P0
    c = ku if unload else k
    cg = ku - k if unload else 0.0
    L0 = c * (E - T * P0) - cg * (Ga + dG * (P0 - Sa))
    L1 = c * (E - T * P1) - cg * (Ga + dG * (P1 - Sa))
    q0, q1 = _above(L0, L1, P0, P1, 0.0)
    if q1 == q0:  # p <= 0 on the whole piece (391 of 1118 pieces on the benchmark case)
        # nothing to integrate: the zeros the sums below give (h6 = 0), without them
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, max(max(L0, L1), 0.0), L0, L1, cg, 0.0, q0, q0, q1
    qm = 0.5 * (q0 + q1)
    Lq0 = c * (E - T * q0) - cg * (Ga + dG * (q0 - Sa))
    Lqm = c * (E - T * qm) - cg * (Ga + dG * (qm - Sa))
    Lq1 = c * (E - T * q1) - cg * (Ga + dG * (q1 - Sa))
    y0 = sigma * (q0 - yc)
    ym = sigma * (qm - yc)
    y1 = sigma * (q1 - yc)
    h6 = (q1 - q0) / 6.0
    return (
        h6 * (Lq0 + 4.0 * Lqm + Lq1),
        h6 * (Lq0 * y0 + 4.0 * Lqm * ym + Lq1 * y1),
        c * (q1 - q0),
        c * h6 * (y0 + 4.0 * ym + y1),
        c * h6 * (y0 * y0 + 4.0 * ym * ym + y1 * y1),
        q1 - q0,
        max(max(L0, L1), 0.0),
        L0,
        L1,
        cg,
        h6,
        q0,
        qm,
        q1,
    )


@jit(inline="always")
def _piece(k, ku, E, T, yc, sigma, Sa, Ga, dG, P0, P1, level, acc):
    """Add the integrals of one linear piece ``[P0, P1]`` (:func:`_piece_sums`) to
    ``acc`` and, with ``level > 0``, the width where ``p > level`` to ``acc[7]``.
    Returns ``(cg, h6, q0, qm, q1)`` for :func:`_piece_floor_derivative`."""
    f, m, j0, j1, j2, wd, pm, L0, L1, cg, h6, q0, qm, q1 = _piece_sums(
        k, ku, E, T, yc, sigma, Sa, Ga, dG, P0, P1
    )
    acc[6] = max(acc[6], pm)
    acc[0] += f
    acc[1] += m
    acc[2] += j0
    acc[3] += j1
    acc[4] += j2
    acc[5] += wd
    if level > 0.0:
        r0, r1 = _above(L0, L1, P0, P1, level)
        acc[7] += r1 - r0
    return cg, h6, q0, qm, q1


@jit(inline="always")
def _piece_floor_derivative(cg, h6, q0, qm, q1, yc, sigma, sl, sr, i, j, A, B):
    """Add the derivatives of f3, m3 on a piece with respect to the floor at the track
    nodes j, j + 1 (``∂p/∂g = -cg`` times the nodes' hat functions on ``[sl, sr]``)."""
    dsv = sr - sl
    y0 = sigma * (q0 - yc)
    ym = sigma * (qm - yc)
    y1 = sigma * (q1 - yc)
    g6 = -cg * h6
    hl0 = (sr - q0) / dsv
    hlm = (sr - qm) / dsv
    hl1 = (sr - q1) / dsv
    hr0 = (q0 - sl) / dsv
    hrm = (qm - sl) / dsv
    hr1 = (q1 - sl) / dsv
    A[_U(i), _U(j)] += g6 * (hl0 + 4.0 * hlm + hl1)
    A[_U(i), _U(j + 1)] += g6 * (hr0 + 4.0 * hrm + hr1)
    B[_U(i), _U(j)] += g6 * (hl0 * y0 + 4.0 * hlm * ym + hl1 * y1)
    B[_U(i), _U(j + 1)] += g6 * (hr0 * y0 + 4.0 * hrm * ym + hr1 * y1)


@jit(inline="always")
def _start(E, T, lo, hi, s):
    """The first track interval j0 that :func:`groove_section` visits, the last node j1
    (``j1 <= j0``: none) and the start ``Sa`` (the section's first point ``lo`` or the
    first track on which e can be positive, clipped to ``[lo, hi]``)."""
    j0, j1 = _track_range(E, T, s)
    jl = 0  # (lo below the second track, always in a carve: lo = 0; no bisection)
    if lo >= s[1]:
        jl = min(max(_count_below(s, lo, True) - 1, 0), s.size - 2)
    j0 = max(j0, jl)
    return j0, j1, min(max(s[_U(j0)], lo), hi)


@jit(inline="always")
def _start_floor(s, G, i, j0, Sa):
    """The floor at the start ``Sa`` of :func:`_start`, interpolated on the tracks as
    the numpy code does (clipped to the section: the value there)."""
    if Sa > s[_U(j0)]:  # a start inside the interval j0 (the section's first point)
        lam0 = min(max((Sa - s[_U(j0)]) / (s[_U(j0 + 1)] - s[_U(j0)]), 0.0), 1.0)
        return G[_U(i), _U(j0)] + lam0 * (G[_U(i), _U(j0 + 1)] - G[_U(i), _U(j0)])
    if j0 > 0:
        lam0 = min(max((Sa - s[_U(j0 - 1)]) / (s[_U(j0)] - s[_U(j0 - 1)]), 0.0), 1.0)
        return G[_U(i), _U(j0 - 1)] + lam0 * (G[_U(i), _U(j0)] - G[_U(i), _U(j0 - 1)])
    return G[_U(i), _U(j0)]


@jit(inline="always")
def _linear_out(k, a, t, w, El, T, out):
    """``out[0:7]`` of a section loading on its whole contact (e >= g): the compaction
    (linear) law in closed form, and its largest pressure."""
    lf, lm, lfa, lft, lmt, lw = _linear_section(k, a, t, w)
    out[0] = lf
    out[1] = lm
    out[2] = lfa
    out[3] = lft
    out[4] = lmt
    out[5] = lw
    out[6] = max(max(k * El, k * (El - T * 2.0 * w)), 0.0)


@jit(inline="always")
def _split_segment(E, T, Sa, Sb, Ga, Gb):
    """Where the penetration ``e = E - T s`` crosses the floor (``Ga``, ``Gb`` at the ends,
    linear in between) on the track segment ``[Sa, Sb]`` of a section: ``(active, sm,
    dG)``, ``active`` False when the segment is empty or ``e <= 0`` on all of it (nothing
    to integrate), ``sm`` the crossing (``Sb`` when e and the floor do not cross), ``dG``
    the floor's slope. The pieces ``[Sa, sm]`` and ``[sm, Sb]`` are each on one branch of
    the law (:func:`_piece`)."""
    ea = E - T * Sa
    eb = E - T * Sb
    if not (max(ea, eb) > 0.0 and Sb > Sa):
        return False, Sb, 0.0
    d0 = Ga - ea
    d1 = Gb - eb
    sm = Sb
    if (d0 > 0.0) != (d1 > 0.0):
        sm = Sa + (Sb - Sa) * d0 / (d0 - d1)
    sm = min(max(sm, Sa), Sb)
    return True, sm, (Gb - Ga) / (Sb - Sa)


@jit
def groove_section(k, ku, a, t, w, sigma, wc, s, G, i, level, deriv, A, B, out):
    """Line resultants of the groove law at section i (``a = h + c``, ``t = tan φ``, half
    width ``w``) under the floor ``G[i]`` on the tracks ``s`` (linear in between), as
    :func:`skicarve.model.groove.floor_line_reaction`, into ``out``: ``f, m, ∂f/∂a,
    ∂f/∂t (= ∂m/∂a), ∂m/∂t``, contact width, largest pressure, width where ``p > level``.
    The section covers the tracks ``[yc - w, yc + w]`` around its centre ``yc =``
    :func:`track_centre` ``(w, wc)``. With ``deriv`` the derivatives of f and m with
    respect to the floor at the track nodes go to the rows ``A[i]``, ``B[i]``. ``out`` has
    18 entries: 0-7 the results, 8-9 the track range of the floor derivatives, 10-17 work
    space."""
    T = sigma * t
    El = T * w - a  # e at the loaded edge
    yc = track_centre(w, wc)
    E = El + T * (yc - w)  # e = E - T s on the tracks
    lo = yc - w
    hi = yc + w
    # f, m, J0 = ∫ c, J1 = ∫ c y, J2 = ∫ c y², width, p_max, width above: work space in
    # out[10:18] (an allocation per section cost more than the closed-form section)
    acc = out[10:18]
    for q in range(8):
        acc[q] = 0.0
    j0, j1, Sa = _start(E, T, lo, hi, s)
    out[8] = j0
    out[9] = j0 - 1
    Ga = _start_floor(s, G, i, j0, Sa)
    if _loading(E, T, hi, s, G, i, j0, j1, Sa, Ga):
        # e >= g on the whole contact: the compaction (linear) law, in closed form
        _linear_out(k, a, t, w, El, T, out)
        w2 = 2.0 * w
        if level > 0.0:
            r0, r1 = _above(k * El, k * (El - T * w2), 0.0, w2, level)
            out[7] = r1 - r0
        else:
            out[7] = 0.0
        return
    if deriv:
        for j in range(j0, j1 + 1):
            A[_U(i), _U(j)] = 0.0
            B[_U(i), _U(j)] = 0.0
        out[9] = j1
    for j in range(j0, j1):
        if Sa >= hi:
            break
        sl = s[_U(j)]
        sr = s[_U(j + 1)]
        Sb = min(sr, hi)
        lam = _fraction(Sb, sl, sr)
        g0 = G[_U(i), _U(j)]
        Gb = g0 + lam * (G[_U(i), _U(j + 1)] - g0)
        active, sm, dG = _split_segment(E, T, Sa, Sb, Ga, Gb)
        if active:
            for piece in range(2):
                P0 = Sa if piece == 0 else sm
                P1 = sm if piece == 0 else Sb
                if P1 > P0:
                    cg, h6, q0, qm, q1 = _piece(k, ku, E, T, yc, sigma, Sa, Ga, dG, P0, P1, level, acc)
                    if deriv and cg != 0.0:
                        _piece_floor_derivative(cg, h6, q0, qm, q1, yc, sigma, sl, sr, i, j, A, B)
        Sa = Sb
        Ga = Gb
    out[0] = acc[0]
    out[1] = acc[1]
    out[2] = -acc[2]
    out[3] = -acc[3]
    out[4] = -acc[4]
    out[5] = acc[5]
    out[6] = acc[6]
    out[7] = acc[7]


@jit
def groove_line_reaction(k, ku, a, t, w, sigma, wc, s, G, level, out):
    """:func:`groove_section` at every point (1-D ``a, t, w``; floors ``G`` (n, m); tracks
    ``s`` centred as ``wc`` says, see :func:`track_centre`) into
    the rows ``f, m, ∂f/∂a, ∂f/∂t, ∂m/∂a, ∂m/∂t, width, p_max, width above level`` of
    ``out`` (9, n) (``level <= 0``: no level)."""
    r = np.empty(18)
    dummy = np.empty((1, 1))
    no_deriv = a.size < 0  # False, typed bool (a literal compiles groove_section twice)
    for i in range(a.size):
        groove_section(
            k, ku, a[_U(i)], t[_U(i)], w[_U(i)], sigma, wc, s, G, i, level, no_deriv, dummy, dummy, r
        )
        out[0, _U(i)] = r[0]
        out[1, _U(i)] = r[1]
        out[2, _U(i)] = r[2]
        out[3, _U(i)] = r[3]
        out[4, _U(i)] = r[3]
        out[5, _U(i)] = r[4]
        out[6, _U(i)] = r[5]
        out[7, _U(i)] = r[6]
        out[8, _U(i)] = r[7]


@jit
def groove_floor(u, pel, pN, camber, half_width, sigma, wc, s, at, tt, e, G, KK, m_prev):
    """The fields at the floor points (``at = h + c``, ``tt = tan φ``; the points of
    :class:`skicarve.analyses.groove_laws.FloorPoints`: element ``pel``, Hermite values
    ``pN``, camber and half width, sorted by x) and the floor ``G`` with its argmax
    ``KK`` over them, of the dofs ``u`` (tracks centred as ``wc`` says:
    :func:`track_centre`); ``e`` (n_points, m) is not used (the penetrations are
    folded into the suffix maximum as they are computed).

    Only the tracks up to the last one any section can touch are computed (the others
    cannot change a reaction); returns their number m_eff. The rest of G is
    :data:`NO_FLOOR` and of KK -1, given that G and KK are so from the track ``m_prev``
    on when called (the m_eff of the last call on the same G, KK; ``s.size`` for new
    arrays): only the tracks from m_eff to ``m_prev`` are reset (on ski A at 45°, 8 of
    41 tracks are touched; resetting all 33 others took a third of this kernel's time)."""
    n = pel.size
    m = s.size
    m_eff = np.int64(1)
    for i in range(n):
        el = pel[_U(i)]
        h = 0.0
        phi = 0.0
        for ia in range(4):
            d = 4 * el + ia + (ia & 2)
            h += pN[_U(i), _U(ia)] * u[_U(d)]
            phi += pN[_U(i), _U(ia)] * u[_U(d + 2)]
        a = h + camber[_U(i)]
        t = math.tan(phi)
        at[_U(i)] = a
        tt[_U(i)] = t
        T = sigma * t
        yc = track_centre(half_width[_U(i)], wc)
        j0, j1 = _track_range(T * yc - a, T, s)
        if j1 > j0:
            m_eff = max(m_eff, j1 + 1)
    # the penetrations of each point on the tracks and their suffix maximum
    # (:func:`skicarve.analyses.groove_newton.suffix_argmax`: the nearest point attains a
    # tie) in one backward sweep
    w = half_width
    best = np.full(m_eff, -math.inf)
    arg = np.full(m_eff, -1, np.int64)
    for j in range(m_eff):
        G[_U(n - 1), _U(j)] = NO_FLOOR
        KK[_U(n - 1), _U(j)] = -1
    for i in range(n - 2, -1, -1):
        q = i + 1
        T = sigma * tt[_U(q)]
        yc = track_centre(w[_U(q)], wc)
        E = T * yc - at[_U(q)]
        lim = (yc + w[_U(q)]) * (1 + 1e-12)
        low = (yc - w[_U(q)]) - 1e-12 * lim
        for j in range(m_eff):
            sj = s[_U(j)]
            v = E - T * sj if low <= sj <= lim else NO_FLOOR
            take = v >= best[_U(j)]
            best[_U(j)] = v if take else best[_U(j)]
            arg[_U(j)] = q if take else arg[_U(j)]
            G[_U(i), _U(j)] = best[_U(j)]
            KK[_U(i), _U(j)] = arg[_U(j)]
    for i in range(n):
        for j in range(m_eff, min(m_prev, m)):
            G[_U(i), _U(j)] = NO_FLOOR
            KK[_U(i), _U(j)] = -1
    return m_eff


@jit
def floor_table_rows(u, pel, pN, camber, half_width, sigma, wc, s, rev):
    """The rows of :class:`skicarve.analyses.groove_laws._FloorTable` of the dofs ``u``
    on every track (centred as ``wc`` says, :func:`track_centre`), into ``rev``
    (n_points + 1, m): ``rev[i, j]`` the largest penetration on track j of the floor
    points ``>= i`` (the points of :func:`groove_floor`; tracks beside a section
    :data:`NO_FLOOR`), the last row :data:`NO_FLOOR`; as
    :func:`skicarve.model.groove.section_penetrations` and a reversed running maximum."""
    n = pel.size
    m = s.size
    for j in range(m):
        rev[_U(n), _U(j)] = NO_FLOOR
    for i in range(n - 1, -1, -1):
        el = pel[_U(i)]
        h = 0.0
        phi = 0.0
        for ia in range(4):
            d = 4 * el + ia + (ia & 2)
            h += pN[_U(i), _U(ia)] * u[_U(d)]
            phi += pN[_U(i), _U(ia)] * u[_U(d + 2)]
        T = sigma * math.tan(phi)
        w = half_width[_U(i)]
        yc = track_centre(w, wc)
        E = T * yc - (h + camber[_U(i)])
        lim = (yc + w) * (1 + 1e-12)
        low = (yc - w) - 1e-12 * lim
        for j in range(m):
            v = E - T * s[_U(j)] if low <= s[_U(j)] <= lim else NO_FLOOR
            rev[_U(i), _U(j)] = max(v, rev[_U(i + 1), _U(j)])


@jit(inline="always")
def _label(KK, pw, wc, s, i, j):
    """The floor point whose line the floor on track j of row i is (``KK[i, j]``), or -1
    where there is none or the track lies beside that point's section (``[y_c - w, y_c +
    w]``, :func:`track_centre`: a constant floor there, :data:`NO_FLOOR`)."""
    q = KK[_U(i), _U(j)]
    if q < 0:
        return np.int64(-1)
    w = pw[_U(q)]
    yc = track_centre(w, wc)
    lim = (yc + w) * (1 + 1e-12)
    if not ((yc - w) - 1e-12 * lim <= s[_U(j)] <= lim):
        return np.int64(-1)
    return q


@jit(inline="always")
def _add_run(PQ, PV, nr, q, da, db, dal, dbl):
    """Add a floor derivative on the floor point q (``Σ A, Σ B, Σ A (w_q - s), Σ B (w_q -
    s)``) to the runs ``PQ, PV`` of :func:`groove_section_runs`: to the last run when it
    is on the same point, else as a new run; returns the number of runs."""
    if nr > 0 and PQ[_U(nr - 1)] == q:
        PV[_U(nr - 1), 0] += da
        PV[_U(nr - 1), 1] += db
        PV[_U(nr - 1), 2] += dal
        PV[_U(nr - 1), 3] += dbl
        return nr
    PQ[_U(nr)] = q
    PV[_U(nr), 0] = da
    PV[_U(nr), 1] = db
    PV[_U(nr), 2] = dal
    PV[_U(nr), 3] = dbl
    return nr + 1


@jit(inline="always")
def _segment_derivative(cg, h6, q0, qm, q1, yc, sigma, sl, sr, wl, wr, pure):
    """The floor derivatives of one piece ``[q0, q1]`` of a segment ``[sl, sr]`` of a
    section centred at ``yc``, eight values: on a pure segment (one floor point's line,
    lever ``wl - s``) in closed form, ``∫ ∂p/∂g (1, y) (1, wl - s)`` in the first four
    (the others zero); on an interval between two labels by the hat functions of its two
    tracks (as :func:`_piece_floor_derivative`), ``(A, B, A lev, B lev)`` of the left
    track in the first four (lever ``wl``, the point's centre on the tracks less the
    track), of the right one in the last four (lever ``wr``)."""
    y0 = sigma * (q0 - yc)
    ym = sigma * (qm - yc)
    y1 = sigma * (q1 - yc)
    g6 = -cg * h6
    if pure:
        l0 = wl - q0
        lm = wl - qm
        l1 = wl - q1
        return (
            6.0 * g6,
            g6 * (y0 + 4.0 * ym + y1),
            g6 * (l0 + 4.0 * lm + l1),
            g6 * (l0 * y0 + 4.0 * lm * ym + l1 * y1),
            0.0,
            0.0,
            0.0,
            0.0,
        )
    dsv = sr - sl
    hl0 = (sr - q0) / dsv
    hlm = (sr - qm) / dsv
    hl1 = (sr - q1) / dsv
    la = g6 * (hl0 + 4.0 * hlm + hl1)
    lb = g6 * (hl0 * y0 + 4.0 * hlm * ym + hl1 * y1)
    hr0 = (q0 - sl) / dsv
    hrm = (qm - sl) / dsv
    hr1 = (q1 - sl) / dsv
    ra = g6 * (hr0 + 4.0 * hrm + hr1)
    rb = g6 * (hr0 * y0 + 4.0 * hrm * ym + hr1 * y1)
    return la, lb, la * wl, lb * wl, ra, rb, ra * wr, rb * wr


@jit(inline="always")
def groove_section_runs(k, ku, a, t, w, sigma, wc, s, G, KK, pw, i, deriv, PQ, PV, out):
    """:func:`groove_section` (no level) for the FE assembly, where the argmax ``KK[i]``
    of the floor is known: the tracks whose floor is the line of one floor point (``q =
    KK[i, j]`` on both ends of each interval, on q's section, :func:`_label`) form one
    segment, integrated as one piece (the floor is that line on all of it, so the
    integrals are those of the intervals, to round-off). On the afterbody, which rides
    the floor of one or two deepest points, that is one or two segments instead of up to
    a dozen intervals.

    With ``deriv`` the derivatives of f and m with respect to the floor go, summed by
    the floor point they move with, to the runs ``PQ[r]`` (the point), ``PV[r] = (Σ A,
    Σ B, Σ A (y_q - s_j), Σ B (y_q - s_j))`` (``A = ∂f/∂g_j``, ``B = ∂m/∂g_j`` as
    :func:`groove_section`'s rows; ``y_q`` the point's centre on the tracks,
    :func:`track_centre`: the lever of its line, as
    :func:`skicarve.solvers._kernels.groove_assembly.groove_assemble` needs it); their
    number goes to ``out[8]``. ``out`` as :func:`groove_section` (18 entries)."""
    T = sigma * t
    El = T * w - a  # e at the loaded edge
    yc = track_centre(w, wc)
    E = El + T * (yc - w)  # e = E - T s on the tracks
    lo = yc - w
    hi = yc + w
    out[8] = 0.0
    j0, j1, Sa = _start(E, T, lo, hi, s)
    Ga = _start_floor(s, G, i, j0, Sa)
    if _loading(E, T, hi, s, G, i, j0, j1, Sa, Ga):
        _linear_out(k, a, t, w, El, T, out)
        out[7] = 0.0
        return
    nr = np.int64(0)  # (a literal 0 would compile _add_run a second time)
    # f, m, ∫ c, ∫ c y, ∫ c y², width, p_max: in locals (in an array they were loaded and
    # stored at every piece; the same sums in the same order)
    f = 0.0
    mm = 0.0
    c0 = 0.0
    c1 = 0.0
    c2 = 0.0
    wd = 0.0
    pm = 0.0
    j = j0
    la = _label(KK, pw, wc, s, i, j)
    while j < j1:
        if Sa >= hi:
            break
        jb = j + 1
        lb = _label(KK, pw, wc, s, i, jb)
        pure = la >= 0 and lb == la
        if pure:  # extend over the next intervals on the same line
            while jb < j1 and s[_U(jb)] < hi:
                if _label(KK, pw, wc, s, i, jb + 1) != la:
                    break
                jb += 1
        sl = s[_U(j)]
        sr = s[_U(jb)]
        Sb = min(sr, hi)
        lam = _fraction(Sb, sl, sr)
        g0 = G[_U(i), _U(j)]
        Gb = g0 + lam * (G[_U(i), _U(jb)] - g0)
        active, sm, dG = _split_segment(E, T, Sa, Sb, Ga, Gb)
        if active:
            d0 = d1 = d2 = d3 = d4 = d5 = d6 = d7 = 0.0
            # the levers y_q - s of the tracks' points (only where the label is one)
            wl = track_centre(pw[_U(la)], wc) - (0.0 if pure else sl) if la >= 0 else 0.0
            wr = track_centre(pw[_U(lb)], wc) - sr if lb >= 0 else 0.0
            touched = False
            for piece in range(2):
                P0 = Sa if piece == 0 else sm
                P1 = sm if piece == 0 else Sb
                if P1 > P0:
                    pf, pmo, p0, p1, p2, pw_, pp, _, _, cg, h6, q0, qm, q1 = _piece_sums(
                        k, ku, E, T, yc, sigma, Sa, Ga, dG, P0, P1
                    )
                    pm = max(pm, pp)
                    f += pf
                    mm += pmo
                    c0 += p0
                    c1 += p1
                    c2 += p2
                    wd += pw_
                    if deriv and cg != 0.0 and q1 > q0:  # (none where p <= 0 on the piece)
                        e0, e1, e2, e3, e4, e5, e6, e7 = _segment_derivative(
                            cg, h6, q0, qm, q1, yc, sigma, sl, sr, wl, wr, pure
                        )
                        d0 += e0
                        d1 += e1
                        d2 += e2
                        d3 += e3
                        d4 += e4
                        d5 += e5
                        d6 += e6
                        d7 += e7
                        touched = True
            if touched:
                if la >= 0:
                    nr = _add_run(PQ, PV, nr, la, d0, d1, d2, d3)
                if lb >= 0 and not pure:
                    nr = _add_run(PQ, PV, nr, lb, d4, d5, d6, d7)
        Sa = Sb
        Ga = Gb
        j = jb
        la = lb  # (the label at jb: on a pure segment the same as at j)
    out[0] = f
    out[1] = mm
    out[2] = -c0
    out[3] = -c1
    out[4] = -c2
    out[5] = wd
    out[6] = pm
    out[7] = 0.0
    out[8] = nr
