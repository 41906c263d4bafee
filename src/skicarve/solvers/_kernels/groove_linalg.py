"""Compiled groove law, the linear algebra (issue 15): the LU of the wide band without
pivoting, the Woodbury identity for the low-rank couplings to the tracks' deepest
points, and the Newton correction (:class:`skicarve.analyses.groove_newton._Woodbury`).
"""

import math

import numpy as np

from . import KL
from ._jit import jit

_U = np.uint64  # cast of an index known to be >= 0 (see linalg.block_lu)

#: Lower and upper half-widths of the wide band that holds the local Jacobian and the
#: couplings of a point to the points at most :data:`D_NEAR` elements ahead (a point's
#: floor is most often attained just ahead of it); farther couplings (the deepest
#: point of a track, where the afterbody's floor comes from) form the low-rank part.
D_NEAR = 3
WKL = KL
WKU = 4 * D_NEAR + 7
# wide_solve's unrolled sweeps keep seven unknowns in locals: a row's seven neighbours
if WKL != 7 or WKU < 7:  # pragma: no cover (a change of the FE band)
    raise ImportError(f"groove_linalg: the unrolled solves assume WKL = 7 and WKU >= 7, got {WKL}, {WKU}")


#: Width of the rows that :func:`_eliminate_row` updates unrolled: the FE band's (a row
#: ends at most 7 columns right of its diagonal unless it has near floor couplings).
_SHORT = 7


@jit
def wide_lu(W, max_growth):
    """LU factorisation without pivoting of the wide band ``W`` (layout of
    :func:`band_to_wide`), in place (unit lower L below the diagonal, U on and above).
    Returns False when a pivot is zero or not finite or an entry outgrows ``max_growth``
    times the largest diagonal entry (the caller then factors with LAPACK's pivoting
    ``dgbtrf``), as :func:`skicarve.solvers._kernels.linalg.block_lu` guards
    (:func:`wide_lu_profile`, whose row profile it drops)."""
    return wide_lu_profile(W, max_growth, np.empty(W.shape[0], np.int64))


@jit
def wide_lu_profile(W, max_growth, last):
    """:func:`wide_lu`, with the profile of U into ``last`` (n,): the last column of each
    row that can be nonzero after the fill-in (the solves stop there,
    :func:`wide_solve_many`)."""
    n = W.shape[0]
    amax = 0.0
    for i in range(n):
        amax = max(amax, abs(W[_U(i), WKL]))
    if not (amax > 0.0 and math.isfinite(amax)):
        return False
    limit = max_growth * amax
    # the profile: the last column of each row that can be nonzero, before and (growing
    # as rows are eliminated into it) after the fill-in; most rows of the wide band end
    # at the FE band (7 above the diagonal), only those with near floor couplings reach
    # farther, so the updates stop there (the entries beyond are exact zeros)
    for i in range(n):
        c = min(WKU, n - 1 - i)
        while c > 0 and W[_U(i), _U(WKL + c)] == 0.0:
            c -= 1
        last[_U(i)] = i + c
    nc = W.shape[1]
    F = W.reshape(n * nc)  # (flat: the row updates as runs of one array, ~2x faster)
    for k in range(n):
        pk = k * nc + WKL  # the diagonal of row k
        p = F[_U(pk)]
        if p == 0.0 or not abs(p) <= limit:
            return False
        ip = 1.0 / p
        lastk = last[_U(k)]
        wk = lastk - k
        short = wk <= _SHORT and k + _SHORT < n
        for i in range(k + 1, min(n, k + WKL + 1)):
            pi = i * nc + WKL + k - i  # the entry (i, k)
            lk = F[_U(pi)] * ip
            F[_U(pi)] = lk
            if lk == 0.0:
                continue
            _eliminate_row(F, pi, lk, pk, wk, short)
            last[_U(i)] = max(last[_U(i)], lastk)
    return True


@jit(inline="always")
def _eliminate_row(F, pi, lk, pk, wk, short):
    """``F[pi + c] -= lk F[pk + c]`` for ``c = 1 .. wk`` (row i less lk times the pivot
    row k, flat storage of :func:`wide_lu_profile`). ``short`` (``wk <= 7``, the seven
    columns inside the matrix): all seven unrolled (~17 % faster LU on the benchmark
    case); the pivot row's entries past its profile are exact zeros, so row i's entries
    there keep their values and the factors their bits."""
    if short:
        F[_U(pi + 1)] -= lk * F[_U(pk + 1)]
        F[_U(pi + 2)] -= lk * F[_U(pk + 2)]
        F[_U(pi + 3)] -= lk * F[_U(pk + 3)]
        F[_U(pi + 4)] -= lk * F[_U(pk + 4)]
        F[_U(pi + 5)] -= lk * F[_U(pk + 5)]
        F[_U(pi + 6)] -= lk * F[_U(pk + 6)]
        F[_U(pi + 7)] -= lk * F[_U(pk + 7)]
        return
    for c in range(1, wk + 1):
        F[_U(pi + c)] -= lk * F[_U(pk + c)]


@jit
def wide_solve_many(W, last, Bm, X):
    """``X = A⁻¹ Bm`` (n, r) with the factors of :func:`wide_lu_profile` and its profile
    ``last`` (all columns in one sweep; every row's upper part stops at its profile and is
    summed from there toward the diagonal, as in :func:`wide_solve`)."""
    n = W.shape[0]
    r = Bm.shape[1]
    for i in range(n):
        for c in range(r):
            X[_U(i), _U(c)] = Bm[_U(i), _U(c)]
        for j in range(max(0, i - WKL), i):
            lk = W[_U(i), _U(WKL + j - i)]
            for c in range(r):
                X[_U(i), _U(c)] -= lk * X[_U(j), _U(c)]
    for i in range(n - 1, -1, -1):
        for j in range(last[_U(i)], i, -1):
            uk = W[_U(i), _U(WKL + j - i)]
            for c in range(r):
                X[_U(i), _U(c)] -= uk * X[_U(j), _U(c)]
        ip = 1.0 / W[_U(i), WKL]
        for c in range(r):
            X[_U(i), _U(c)] *= ip


@jit
def _solve_four(W, last, X, c0):
    """``X[:, c0:c0 + 4] = A⁻¹ X[:, c0:c0 + 4]`` in place (the factors of
    :func:`wide_lu_profile`, its profile ``last``): four columns at once in local
    accumulators (independent chains of multiply-adds, no store between them; ~2x
    faster than the sweep of :func:`wide_solve_many`), the upper part summed toward the
    diagonal as in :func:`wide_solve`."""
    n = W.shape[0]
    for i in range(n):
        a0 = X[_U(i), _U(c0)]
        a1 = X[_U(i), _U(c0 + 1)]
        a2 = X[_U(i), _U(c0 + 2)]
        a3 = X[_U(i), _U(c0 + 3)]
        for j in range(max(0, i - WKL), i):
            lk = W[_U(i), _U(WKL + j - i)]
            a0 -= lk * X[_U(j), _U(c0)]
            a1 -= lk * X[_U(j), _U(c0 + 1)]
            a2 -= lk * X[_U(j), _U(c0 + 2)]
            a3 -= lk * X[_U(j), _U(c0 + 3)]
        X[_U(i), _U(c0)] = a0
        X[_U(i), _U(c0 + 1)] = a1
        X[_U(i), _U(c0 + 2)] = a2
        X[_U(i), _U(c0 + 3)] = a3
    for i in range(n - 1, -1, -1):
        a0 = X[_U(i), _U(c0)]
        a1 = X[_U(i), _U(c0 + 1)]
        a2 = X[_U(i), _U(c0 + 2)]
        a3 = X[_U(i), _U(c0 + 3)]
        for j in range(last[_U(i)], i, -1):
            uk = W[_U(i), _U(WKL + j - i)]
            a0 -= uk * X[_U(j), _U(c0)]
            a1 -= uk * X[_U(j), _U(c0 + 1)]
            a2 -= uk * X[_U(j), _U(c0 + 2)]
            a3 -= uk * X[_U(j), _U(c0 + 3)]
        ip = 1.0 / W[_U(i), WKL]
        X[_U(i), _U(c0)] = a0 * ip
        X[_U(i), _U(c0 + 1)] = a1 * ip
        X[_U(i), _U(c0 + 2)] = a2 * ip
        X[_U(i), _U(c0 + 3)] = a3 * ip


@jit
def wide_solve(W, last, b, sign, x):
    """``x = A⁻¹ (sign b)`` for one right-hand side (n,), as :func:`wide_solve_many`
    (one accumulator a row, no test for zeros: the band's zeros cost less than the
    branches; ~4x faster than the many-column sweep with one column).

    The back substitution sums each row's upper part from its profile's end toward the
    diagonal and multiplies by the pivot's reciprocal: the unknown just computed,
    ``x[i + 1]``, enters last, so the row's chain of subtractions does not wait for it
    and the division is off the chain (latency-bound in the other order: ~25 % faster on
    the benchmark case; the same order in all three solves, whose columns so agree
    bit for bit). Both sweeps keep the seven unknowns last computed in locals (a row
    of the FE band reaches seven columns on either side; an unknown stored and loaded
    again waited for the store: another ~40 %); the back substitution's terms beyond a
    row's profile are the band's exact zeros, which leave the sums' bits, and the rows
    with near floor couplings add their farther columns first, by the loop."""
    n = W.shape[0]
    nh = min(n, WKL)  # (the rows with all seven neighbours: the last seven unknowns in locals)
    for i in range(nh):
        acc = sign * b[_U(i)]
        for j in range(max(0, i - WKL), i):
            acc -= W[_U(i), _U(WKL + j - i)] * x[_U(j)]
        x[_U(i)] = acc
    if n > WKL:
        x1, x2, x3, x4, x5, x6, x7 = x[6], x[5], x[4], x[3], x[2], x[1], x[0]
        for i in range(WKL, n):
            acc = sign * b[_U(i)]
            acc -= W[_U(i), 0] * x7
            acc -= W[_U(i), 1] * x6
            acc -= W[_U(i), 2] * x5
            acc -= W[_U(i), 3] * x4
            acc -= W[_U(i), 4] * x3
            acc -= W[_U(i), 5] * x2
            acc -= W[_U(i), 6] * x1
            x[_U(i)] = acc
            x7, x6, x5, x4, x3, x2, x1 = x6, x5, x4, x3, x2, x1, acc
    for i in range(n - 1, n - 1 - nh, -1):
        acc = x[_U(i)]
        for j in range(last[_U(i)], i, -1):
            acc -= W[_U(i), _U(WKL + j - i)] * x[_U(j)]
        x[_U(i)] = acc * (1.0 / W[_U(i), WKL])
    if n > WKL:
        y1, y2, y3, y4, y5, y6, y7 = x[n - 7], x[n - 6], x[n - 5], x[n - 4], x[n - 3], x[n - 2], x[n - 1]
        for i in range(n - 1 - WKL, -1, -1):
            acc = x[_U(i)]
            for j in range(last[_U(i)], i + WKL, -1):  # (rows with near floor couplings)
                acc -= W[_U(i), _U(WKL + j - i)] * x[_U(j)]
            # the seven next unknowns (the band's exact zeros beyond a shorter profile: the
            # same bits)
            acc -= W[_U(i), WKL + 7] * y7
            acc -= W[_U(i), WKL + 6] * y6
            acc -= W[_U(i), WKL + 5] * y5
            acc -= W[_U(i), WKL + 4] * y4
            acc -= W[_U(i), WKL + 3] * y3
            acc -= W[_U(i), WKL + 2] * y2
            acc -= W[_U(i), WKL + 1] * y1
            acc *= 1.0 / W[_U(i), WKL]
            x[_U(i)] = acc
            y7, y6, y5, y4, y3, y2, y1 = y6, y5, y4, y3, y2, y1, acc


@jit
def woodbury_apply(W, last, Z, Sinv, v_idx, v_val, b, sign, x):
    """``x = J⁻¹ (sign b)`` for ``J = B + U Vᵀ``: ``y = B⁻¹ b`` (the factors of
    :func:`wide_lu_profile`, profile ``last``), then ``x = y - Z S⁻¹ Vᵀ y`` with ``Z =
    B⁻¹ U``, ``S = I + Vᵀ Z`` (the Woodbury identity), in place in x. V is given by its
    rows' dofs ``v_idx`` and values ``v_val`` (r, 4)."""
    wide_solve(W, last, b, sign, x)
    r = Z.shape[1]
    if r == 0:
        return
    c = np.empty(r)
    for p in range(r):
        acc = 0.0
        for a in range(4):
            acc += v_val[_U(p), _U(a)] * x[_U(v_idx[_U(p), _U(a)])]
        c[_U(p)] = acc
    d = np.empty(r)
    for p in range(r):
        acc = 0.0
        for q in range(r):
            acc += Sinv[_U(p), _U(q)] * c[_U(q)]
        d[_U(p)] = acc
    for i in range(x.size):
        acc = x[_U(i)]
        for p in range(r):
            acc -= Z[_U(i), _U(p)] * d[_U(p)]
        x[_U(i)] = acc


@jit
def groove_step(W, last, Z, Sinv, v_idx, v_val, R, z2, i_phi0, r_phi, inv_scale, mx_scale, free, dx):
    """The Newton correction ``dx = -J⁻¹ F`` of the groove law into ``dx`` (with the
    edging moment eliminated as in :class:`skicarve.solvers.fem._Factor` when ``free``:
    ``z2 = J⁻¹ ∂R/∂Mx``, the constraint residual ``r_phi``; the factors of
    :func:`woodbury_factor`, profile ``last``); returns its scaled max norm and the
    largest change of φ at the nodes."""
    n = R.size
    z1 = np.empty(n)
    woodbury_apply(W, last, Z, Sinv, v_idx, v_val, R, -1.0, z1)
    nrm = 0.0
    dphi = 0.0
    if free:
        cz = z2[_U(i_phi0)]
        if cz == 0.0:
            return math.inf, math.inf
        dMx = (z1[_U(i_phi0)] + r_phi) / cz
        for i in range(n):
            dx[_U(i)] = z1[_U(i)] - z2[_U(i)] * dMx
        dx[_U(n)] = dMx
        nrm = abs(dMx) / mx_scale
    else:
        for i in range(n):
            dx[_U(i)] = z1[_U(i)]
    for i in range(n):
        v = dx[_U(i)]
        if not math.isfinite(v):
            return math.inf, math.inf
        nrm = max(nrm, abs(v * inv_scale[_U(i)]))
        if i % 4 == 2:
            dphi = max(dphi, abs(v))
    if not math.isfinite(nrm):
        return math.inf, math.inf
    return nrm, dphi


@jit
def small_inverse(S, out):
    """``out = S⁻¹`` for a small dense S (Gauss-Jordan with partial pivoting); returns
    False when S is singular or the inverse is not finite."""
    r = S.shape[0]
    A = S.copy()
    for i in range(r):
        for j in range(r):
            out[_U(i), _U(j)] = 1.0 if i == j else 0.0
    for c in range(r):
        p = c
        best = abs(A[_U(c), _U(c)])
        for i in range(c + 1, r):
            if abs(A[_U(i), _U(c)]) > best:
                best = abs(A[_U(i), _U(c)])
                p = i
        if not (best > 0.0 and math.isfinite(best)):
            return False
        if p != c:
            for j in range(r):
                A[_U(c), _U(j)], A[_U(p), _U(j)] = A[_U(p), _U(j)], A[_U(c), _U(j)]
                out[_U(c), _U(j)], out[_U(p), _U(j)] = out[_U(p), _U(j)], out[_U(c), _U(j)]
        ip = 1.0 / A[_U(c), _U(c)]
        for j in range(r):
            A[_U(c), _U(j)] *= ip
            out[_U(c), _U(j)] *= ip
        for i in range(r):
            if i != c:
                f = A[_U(i), _U(c)]
                if f != 0.0:
                    for j in range(r):
                        A[_U(i), _U(j)] -= f * A[_U(c), _U(j)]
                        out[_U(i), _U(j)] -= f * out[_U(c), _U(j)]
    for i in range(r):
        for j in range(r):
            if not math.isfinite(out[_U(i), _U(j)]):
                return False
    return True


@jit
def woodbury_factor(W, U, extra, has_extra, v_idx, v_val, max_growth, last, Z, Sinv, xe):
    """The whole set-up of :class:`skicarve.analyses.groove_newton._Woodbury` in one pass:
    the LU of the wide band W in place with its profile ``last``
    (:func:`wide_lu_profile`), ``Z = B⁻¹ U``, ``S⁻¹ = (I + Vᵀ Z)⁻¹`` and, with
    ``has_extra``, ``xe = J⁻¹ extra`` (Woodbury-corrected).

    Returns 0 on success, 1 when the LU without pivoting is refused (the caller then
    factors with LAPACK, as before), 2 when S is singular or a result is not finite."""
    if not wide_lu_profile(W, max_growth, last):
        return 1
    n = W.shape[0]
    r = U.shape[1]
    nb = (r + 4) // 4  # blocks of four columns (:func:`_solve_four`), the last padded
    X = np.zeros((n, 4 * nb))
    for i in range(n):
        for c in range(r):
            X[_U(i), _U(c)] = U[_U(i), _U(c)]
        X[_U(i), _U(r)] = extra[_U(i)] if has_extra else 0.0
    for b in range(nb):
        _solve_four(W, last, X, 4 * b)
    for i in range(n):
        for c in range(r + 1):
            if not math.isfinite(X[_U(i), _U(c)]):
                return 2
        for c in range(r):
            Z[_U(i), _U(c)] = X[_U(i), _U(c)]
    if r:
        S = np.zeros((r, r))
        for p in range(r):
            for c in range(r):
                acc = 1.0 if p == c else 0.0
                for a in range(4):
                    acc += v_val[_U(p), _U(a)] * X[_U(v_idx[_U(p), _U(a)]), _U(c)]
                S[_U(p), _U(c)] = acc
        if not small_inverse(S, Sinv):
            return 2
    if has_extra:
        y = np.empty(n)
        for i in range(n):
            y[_U(i)] = X[_U(i), _U(r)]
        cv = np.zeros(r)
        for p in range(r):
            acc = 0.0
            for a in range(4):
                acc += v_val[_U(p), _U(a)] * y[_U(v_idx[_U(p), _U(a)])]
            cv[_U(p)] = acc
        d = np.zeros(r)
        for p in range(r):
            acc = 0.0
            for q in range(r):
                acc += Sinv[_U(p), _U(q)] * cv[_U(q)]
            d[_U(p)] = acc
        for i in range(n):
            acc = y[_U(i)]
            for p in range(r):
                acc -= Z[_U(i), _U(p)] * d[_U(p)]
            xe[_U(i)] = acc
    return 0
