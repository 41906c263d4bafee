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


@jit
def wide_lu(W, max_growth):
    """LU factorisation without pivoting of the wide band ``W`` (layout of
    :func:`band_to_wide`), in place (unit lower L below the diagonal, U on and above).
    Returns False when a pivot is zero or not finite or an entry outgrows ``max_growth``
    times the largest diagonal entry (the caller then factors with LAPACK's pivoting
    ``dgbtrf``), as :func:`skicarve.solvers._kernels.linalg.block_lu` guards."""
    n = W.shape[0]
    amax = 0.0
    for i in range(n):
        amax = max(amax, abs(W[_U(i), WKL]))
    if not (amax > 0.0 and math.isfinite(amax)):
        return False
    limit = max_growth * amax
    for k in range(n):
        p = W[_U(k), WKL]
        if p == 0.0 or not abs(p) <= limit:
            return False
        ip = 1.0 / p
        for i in range(k + 1, min(n, k + WKL + 1)):
            lk = W[_U(i), _U(WKL + k - i)] * ip
            W[_U(i), _U(WKL + k - i)] = lk
            if lk == 0.0:
                continue
            for j in range(k + 1, min(n, k + WKU + 1)):
                W[_U(i), _U(WKL + j - i)] -= lk * W[_U(k), _U(WKL + j - k)]
    return True


@jit
def wide_solve_many(W, Bm, X):
    """``X = A⁻¹ Bm`` (n, r) with the factors of :func:`wide_lu` (all columns in one sweep)."""
    n = W.shape[0]
    r = Bm.shape[1]
    for i in range(n):
        for c in range(r):
            X[_U(i), _U(c)] = Bm[_U(i), _U(c)]
        for j in range(max(0, i - WKL), i):
            lk = W[_U(i), _U(WKL + j - i)]
            if lk != 0.0:
                for c in range(r):
                    X[_U(i), _U(c)] -= lk * X[_U(j), _U(c)]
    for i in range(n - 1, -1, -1):
        for j in range(i + 1, min(n, i + WKU + 1)):
            uk = W[_U(i), _U(WKL + j - i)]
            if uk != 0.0:
                for c in range(r):
                    X[_U(i), _U(c)] -= uk * X[_U(j), _U(c)]
        ip = 1.0 / W[_U(i), WKL]
        for c in range(r):
            X[_U(i), _U(c)] *= ip


@jit
def woodbury_apply(W, Z, Sinv, v_idx, v_val, b, x):
    """``x = J⁻¹ b`` for ``J = B + U Vᵀ``: ``y = B⁻¹ b`` (the factors of :func:`wide_lu`),
    then ``x = y - Z S⁻¹ Vᵀ y`` with ``Z = B⁻¹ U``, ``S = I + Vᵀ Z`` (the Woodbury
    identity). V is given by its rows' dofs ``v_idx`` and values ``v_val`` (r, 4)."""
    n = b.size
    Y = np.empty((n, 1))
    wide_solve_many(W, b.reshape(n, 1), Y)
    r = Z.shape[1]
    c = np.zeros(r)
    for p in range(r):
        acc = 0.0
        for a in range(4):
            acc += v_val[_U(p), _U(a)] * Y[_U(v_idx[_U(p), _U(a)]), 0]
        c[_U(p)] = acc
    d = np.zeros(r)
    for p in range(r):
        acc = 0.0
        for q in range(r):
            acc += Sinv[_U(p), _U(q)] * c[_U(q)]
        d[_U(p)] = acc
    for i in range(n):
        acc = Y[_U(i), 0]
        for p in range(r):
            acc -= Z[_U(i), _U(p)] * d[_U(p)]
        x[_U(i)] = acc


@jit
def groove_step(W, Z, Sinv, v_idx, v_val, R, z2, i_phi0, r_phi, inv_scale, mx_scale, free, dx):
    """The Newton correction ``dx = -J⁻¹ F`` of the groove law into ``dx`` (with the
    edging moment eliminated as in :class:`skicarve.solvers.fem._Factor` when ``free``:
    ``z2 = J⁻¹ ∂R/∂Mx``, the constraint residual ``r_phi``); returns its scaled max norm
    and the largest change of φ at the nodes."""
    n = R.size
    z1 = np.empty(n)
    woodbury_apply(W, Z, Sinv, v_idx, v_val, -R, z1)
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
