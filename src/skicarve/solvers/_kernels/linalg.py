"""Compiled block LU of the FE Jacobian (block tridiagonal with the 4x4 blocks of the
nodes), its two-right-hand-side solve, and the bordered Newton correction of
:class:`skicarve.solvers.fem_newton._Factor`.

The band layout is that of :func:`skicarve.solvers._kernels.assembly.assemble`.
"""

import math

import numpy as np

from . import KL, KU
from ._jit import jit

_U = np.uint64  # cast of an index known to be >= 0 (see block_lu)


@jit
def block_lu(abT, lu, max_growth):
    """Block LU factorisation, without pivoting, of the band matrix ``abT`` (layout of
    :func:`assemble`) seen as block tridiagonal with the 4x4 blocks of the nodes:
    the blocks copied into ``lu`` (:func:`band_blocks`), then :func:`block_factor`.

    Into ``lu`` (n_nodes, 3, 4, 4): ``[i, 0] = S_i⁻¹``, ``[i, 1] = L_i``, ``[i, 2] =
    A[i, i+1]``. Returns False when :func:`block_factor` refuses the matrix (the caller
    then factors with LAPACK's partially pivoted ``dgbtrf``).
    """
    band_blocks(abT, lu)
    return block_factor(lu, max_growth)


@jit
def band_blocks(abT, J):
    """The blocks of the band matrix ``abT`` (layout of :func:`assemble`) into ``J``
    (n_nodes, 3, 4, 4): ``J[i, 0] = A[i, i]``, ``J[i, 1] = A[i, i-1]``, ``J[i, 2] =
    A[i, i+1]`` (the layout the compiled Newton loop assembles directly,
    :func:`skicarve.solvers._kernels.assembly.jacobian_blocks`)."""
    nn = abT.shape[0] // 4
    d = KL + KU  # abT[j, d + i - j] = A[i, j]
    for i in range(nn):
        r = 4 * i
        for a in range(4):
            for b in range(4):
                J[_U(i), 0, _U(a), _U(b)] = abT[_U(r + b), _U(d + a - b)]
                if i > 0:
                    J[_U(i), 1, _U(a), _U(b)] = abT[_U(r - 4 + b), _U(d + 4 + a - b)]
                if i + 1 < nn:
                    J[_U(i), 2, _U(a), _U(b)] = abT[_U(r + 4 + b), _U(d + a - 4 - b)]


@jit
def block_factor(J, max_growth):
    """Block LU factorisation, without pivoting, in place, of the block tridiagonal
    matrix ``J`` (n_nodes, 3, 4, 4) of :func:`band_blocks` (the 4x4 blocks of the nodes).

    With node-major dofs the FE Jacobian is exactly block tridiagonal: ``A[i, i±1]``
    couple the nodes of one element. Block elimination ``S_0 = A_00``, ``L_i = A[i, i-1]
    S_{i-1}⁻¹``, ``S_i = A_ii - L_i A[i-1, i]`` (:func:`factor_node`) makes the same
    pivots as the scalar elimination without pivoting, in fixed 4x4 loops that the
    compiler unrolls. ``J`` becomes ``[i, 0] = S_i⁻¹``, ``[i, 1] = L_i``, ``[i, 2] =
    A[i, i+1]`` (kept).

    Gaussian elimination without pivoting is backward stable when the growth of the
    entries stays bounded; the FE Jacobian is a stiffness matrix (symmetric, positive
    semi-definite) plus a much smaller snow term, where it does. Returns False (``J``
    then partly overwritten), and the caller factors with LAPACK's partially pivoted
    ``dgbtrf`` instead, when a pivot is zero or not finite, or when a pivot or an entry
    of a Schur complement ``S_i`` outgrows ``max_growth`` times the largest diagonal
    entry of the matrix (:func:`growth_ok`).

    Indices are cast to unsigned (``_U``) in the loops: numba then skips the
    negative-index wrap-around, which halves the time.
    """
    nn = J.shape[0]
    amax = 0.0  # the largest diagonal entry: the largest entry of a semi-definite matrix
    for i in range(nn):
        for a in range(4):
            amax = max(amax, abs(J[_U(i), 0, _U(a), _U(a)]))
    if not (amax > 0.0 and math.isfinite(amax)):
        return False
    S = np.empty((4, 4))
    T = np.empty((4, 4))
    smax = 0.0
    for i in range(nn):
        smax = factor_node(J, i, S, T, smax)
        if smax < 0.0:
            return False
    return growth_ok(amax, smax, max_growth)


@jit(inline="always")
def growth_ok(amax, smax, max_growth):
    """Whether the factorisation's largest Schur-complement entry or pivot ``smax`` (inf
    for a NaN) stays within ``max_growth`` times the largest diagonal entry ``amax``."""
    return amax > 0.0 and math.isfinite(amax) and smax <= max_growth * amax


@jit(inline="always")
def _track(m, x):
    """``max(m, |x|)``, inf when x is NaN."""
    a = abs(x)
    if not a <= m:
        m = a if a == a else math.inf
    return m


@jit(inline="always")
def factor_node(J, i, S, T, smax):
    """Node ``i``'s step of :func:`block_factor` in place (node i - 1 factored, node i's
    blocks complete): ``L_i = A[i, i-1] S_{i-1}⁻¹``, ``S_i = A_ii - L_i A[i-1, i]`` and
    ``S_i⁻¹`` by Gauss–Jordan with its pivots in order. Returns ``smax`` updated with the
    largest entry of S_i and pivot (their growth is checked once at the end,
    :func:`growth_ok`), or -1 for a zero pivot. ``S``, ``T``: 4x4 work arrays."""
    for a in range(4):
        for b in range(4):
            S[_U(a), _U(b)] = J[_U(i), 0, _U(a), _U(b)]
    if i > 0:
        for a in range(4):  # L_i = A[i, i-1] S_{i-1}⁻¹
            for b in range(4):
                acc = 0.0
                for c in range(4):
                    acc += J[_U(i), 1, _U(a), _U(c)] * J[_U(i - 1), 0, _U(c), _U(b)]
                T[_U(a), _U(b)] = acc
        for a in range(4):
            for b in range(4):
                J[_U(i), 1, _U(a), _U(b)] = T[_U(a), _U(b)]
        for a in range(4):  # S_i = A_ii - L_i A[i-1, i]
            for b in range(4):
                acc = S[_U(a), _U(b)]
                for c in range(4):
                    acc -= J[_U(i), 1, _U(a), _U(c)] * J[_U(i - 1), 2, _U(c), _U(b)]
                S[_U(a), _U(b)] = acc
    for a in range(4):
        for b in range(4):
            smax = _track(smax, S[_U(a), _U(b)])
            T[_U(a), _U(b)] = 1.0 if a == b else 0.0
    for k in range(4):  # S_i⁻¹ by Gauss–Jordan, pivots in order (no pivoting)
        p = S[_U(k), _U(k)]
        if p == 0.0:
            return -1.0
        smax = _track(smax, p)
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
            J[_U(i), 0, _U(a), _U(b)] = T[_U(a), _U(b)]
    return smax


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
    # the unneeded second solve goes in place (one call site: one compilation of
    # block_solve whether dR_dMx is read-only or not)
    block_solve(lu, b, dR_dMx if need_z2 else b, du, z2 if need_z2 else b)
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
