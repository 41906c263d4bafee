"""The damped Newton loop of the FE solver, compiled: :func:`skicarve.solvers.newton.damped_newton`
with the FE system of :mod:`skicarve.solvers.fem_newton` (plain Gauss rule, block LU)
in one call, without the Python around each iteration.

The same method, step for step and in the same floating-point operations (so the same
iterates and iteration counts as the Python loop): Deuflhard's natural-monotonicity test
with the simplified-correction convergence test, λ growth, the 0.5 rad limit of the φ
updates and the |φ| guard of the trial points, and the round-off floor. When the block
LU without pivoting refuses a Jacobian (growth), it returns :data:`FALLBACK` and the
caller solves the problem again by the Python loop (with LAPACK's pivoted LU).
"""

import math

import numpy as np

from . import NG
from ._jit import jit
from .assembly import element_blocks, residual_plain
from .linalg import factor_node, growth_ok, newton_step

_U = np.uint64  # cast of an index known to be >= 0 (see linalg.block_lu)

#: Outcome codes of :func:`newton_plain` (the caller words the messages).
CONVERGED, ROUNDOFF, BAD_START, NON_FINITE_STEP, STALLED, MAX_ITER, FALLBACK = range(7)


@jit
def _scaled_norm(v, n, inv_scale, free_mx, mx_scale):
    """Max norm of the step ``v`` in the dof scales (and Mx's), ``inf`` if not finite (as
    :func:`skicarve.solvers.fem_newton._scaled_norm`)."""
    m = 0.0
    for i in range(n):
        a = abs(v[_U(i)] * inv_scale[_U(i)])
        if a != a:  # NaN
            return math.inf
        m = max(m, a)
    if free_mx:
        m = max(m, abs(v[_U(n)]) / mx_scale)
    return m if math.isfinite(m) else math.inf


@jit
def _residual(x, n, free_mx, Mx, nodes, i0, k, ey, N, wg, camber, half_width, sf, fs, rho_g, Kh, Kp, R, cgs):
    """The residual at ``x`` (:func:`_evaluate` without the Jacobian, whose Gauss-point
    factors go to ``cgs`` for :func:`~skicarve.solvers._kernels.assembly.jacobian_plain`)."""
    Mx_x = x[_U(n)] if free_mx else Mx
    return residual_plain(
        x[:n], nodes, i0, Mx_x, k, ey, N, wg, camber, half_width, sf, fs, rho_g, Kh, Kp, R, cgs
    )


@jit
def _jacobian_factor(Kh, Kp, N, cgs, J, max_growth):
    """The Jacobian from the Gauss-point factors ``cgs`` of :func:`_residual` into the node
    blocks ``J``, factored in place as it is built: node e factored as soon as element e
    has completed its blocks. The operations of
    :func:`~skicarve.solvers._kernels.assembly.jacobian_blocks` followed by
    :func:`~skicarve.solvers._kernels.linalg.block_factor` (bit for bit their factors and
    their verdict), in one pass over ``J``."""
    ne = cgs.shape[0]
    S = np.empty((4, 4))
    T = np.empty((4, 4))
    amax = 0.0  # the largest diagonal entry (nodes 0 ... e so far)
    smax = 0.0
    for e in range(ne + 1):
        if e < ne:
            element_blocks(Kh, Kp, N, cgs, J, e)
        for a in range(4):
            amax = max(amax, abs(J[_U(e), 0, _U(a), _U(a)]))
        smax = factor_node(J, e, S, T, smax)
        if smax < 0.0:  # a zero pivot
            return False
    return growth_ok(amax, smax, max_growth)


@jit
def _step(lu, R, x, n, free_mx, need, z2, dR_dMx, i_phi0, phi0, inv_scale, mx_scale, dx):
    """The Newton correction into ``dx`` with the factors ``lu`` (``z2`` = J⁻¹ ∂R/∂Mx,
    computed when ``need``): ``(norm, max |Δφ|)`` as ``_Factor.step``."""
    r_phi = x[_U(i_phi0)] - phi0 if free_mx else 0.0
    du = dx[:n]
    dMx, nrm, dphi = newton_step(
        lu,
        R,
        dR_dMx if need else R,
        z2 if free_mx else du,
        need,
        i_phi0 if free_mx else -1,
        r_phi,
        inv_scale,
        mx_scale,
        du,
    )
    if free_mx:
        dx[_U(n)] = dMx
    return nrm, dphi


#: Outcomes of :func:`_line_search`.
_ACCEPTED, _SIMPLIFIED, _FLOOR, _LOST = range(4)


@jit
def _line_search(x, dx, lam, nrm, n, free_mx, Mx, sec, lu, Rt, cgs, xt, dxb, z2, aux, par):
    """Deuflhard's damping of the step ``dx`` from ``x`` (norm ``nrm``), starting at ``lam``:
    the trial point goes to ``xt`` (its residual to ``Rt``, the factors of its Jacobian to
    ``cgs``: the caller builds it only for an accepted point), the simplified correction
    to ``dxb``. ``aux = (dR_dMx, i_phi0, phi0, inv_scale)``. Returns
    ``(outcome, lam, nb)``: :data:`_ACCEPTED` (the trial point passes the monotonicity test),
    :data:`_SIMPLIFIED` (a full step whose simplified correction ``nb`` is below the
    tolerance: converged at ``xt + dxb``), :data:`_FLOOR` (the test is lost in round-off:
    converged at ``x + dx``) or :data:`_LOST` (λ below its minimum: stalled)."""
    dR_dMx, i_phi0, phi0, inv_scale = aux
    tol = par[0]
    lambda_min = par[2]
    roundoff = par[4]
    phi_guard = par[5]
    mx_scale = par[6]
    nx = x.size
    no_z2 = free_mx and not free_mx  # False, typed bool (a literal compiles _step twice)
    while True:
        for i in range(nx):
            xt[_U(i)] = x[_U(i)] + lam * dx[_U(i)]
        st = _residual(xt, n, free_mx, Mx, *sec, Rt, cgs)
        if st < phi_guard:
            nb, _ = _step(lu, Rt, xt, n, free_mx, no_z2, z2, dR_dMx, i_phi0, phi0, inv_scale, mx_scale, dxb)
            if nb <= (1.0 - lam / 4.0) * nrm:
                if lam == 1.0 and nb <= tol:
                    return _SIMPLIFIED, lam, nb
                return _ACCEPTED, lam, nb
            for i in range(nx):  # the deviation Δ̄ - (1 - λ) Δ, in dxb
                dxb[_U(i)] = dxb[_U(i)] - (1.0 - lam) * dx[_U(i)]
            dev = _scaled_norm(dxb, n, inv_scale, free_mx, mx_scale)
            mu = 0.5 * nrm * lam * lam / dev if dev > 0 else 0.5 * lam
            lam = max(min(0.5 * lam, mu), 0.1 * lam)
        else:
            lam *= 0.25
        floor = nrm <= roundoff
        if lam < lambda_min or (floor and lam < 0.5):
            return (_FLOOR if floor else _LOST), lam, nrm


@jit
def _work(n, ne):
    """The work arrays of :func:`newton_plain` for ``n`` dofs and ``ne`` elements: the
    residual of the iterate, its Jacobian's blocks (factored in place), the residual and
    the Jacobian's Gauss-point factors of the trial point, and J⁻¹ ∂R/∂Mx."""
    J = np.empty((n // 4, 3, 4, 4))
    return np.empty(n), J, np.empty(n), np.empty((ne, 4, NG)), np.empty(n)


@jit
def newton_plain(
    x,
    free_mx,
    Mx,
    i_phi0,
    phi0,
    nodes,
    i0,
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
    dR_dMx,
    inv_scale,
    par,
    damping,
    norms,
):
    """Damped Newton from ``x`` (dofs, then Mx when ``free_mx``; overwritten by the last
    iterate) for the FE problem with the plain Gauss rule, in place of the Python loop.

    ``par = (tol, max_iter, lambda_min, growth, roundoff_step, phi_guard, mx_scale,
    max_growth)``; the damping factors and step norms go to ``damping``, ``norms``
    (length at least ``2 max_iter``). Returns ``(code, iterations, n_damping, n_norms)``
    with ``code`` one of :data:`CONVERGED` ... :data:`FALLBACK`. With a ninth entry
    ``par[8]`` nonzero, the predictor of :func:`skicarve.solvers.newton.newton_predictor`:
    the first step is taken without the monotonicity test (λ = 1, or the 0.5 rad limit
    of φ), code :data:`MAX_ITER` after it.
    """
    tol = par[0]
    max_iter = int(par[1])
    growth = par[3]
    mx_scale = par[6]
    n = nodes.size * 4
    nx = x.size
    R, lu, Rt, cgs, z2 = _work(n, wg.shape[0])
    dx, dxb, xt = np.empty(nx), np.empty(nx), np.empty(nx)
    nd = 0
    nn = 0
    sec = (nodes, i0, k, ey, N, wg, camber, half_width, skier_force, force_shape, rho_g, Kh, Kp)
    aux = (dR_dMx, i_phi0, phi0, inv_scale)
    # the residual of the start (the values of assemble_plain, whose band the Python loop
    # factors); each iteration's Jacobian is built from the Gauss-point factors ``cgs`` of
    # its iterate's residual, into the node blocks ``lu`` factored in place
    st = _residual(x, n, free_mx, Mx, *sec, R, cgs)
    if not math.isfinite(st):
        return BAD_START, 0, nd, nn
    lam = 1.0
    for it in range(1, max_iter + 1):
        if not _jacobian_factor(Kh, Kp, N, cgs, lu, par[7]):
            return FALLBACK, it - 1, nd, nn
        nrm, dphi = _step(lu, R, x, n, free_mx, free_mx, z2, dR_dMx, i_phi0, phi0, inv_scale, mx_scale, dx)
        norms[nn] = nrm
        nn += 1
        if not math.isfinite(nrm):
            return NON_FINITE_STEP, it, nd, nn
        if nrm <= tol:
            damping[nd] = 1.0
            for i in range(nx):
                x[_U(i)] += dx[_U(i)]
            return CONVERGED, it, nd + 1, nn
        lam = min(1.0, growth * lam)
        if dphi > 0:
            lam = min(lam, 0.5 / dphi)
        if par.size > 8 and par[8] != 0.0:  # the predictor: the step without the test
            damping[nd] = lam
            for i in range(nx):
                x[_U(i)] += lam * dx[_U(i)]
            return MAX_ITER, it, nd + 1, nn
        out, lam, nb = _line_search(x, dx, lam, nrm, n, free_mx, Mx, sec, lu, Rt, cgs, xt, dxb, z2, aux, par)
        if out == _LOST:
            return STALLED, it, nd, nn
        damping[nd] = lam if out == _ACCEPTED else 1.0
        nd += 1
        if out == _FLOOR:  # the monotonicity test is lost in round-off: converged
            for i in range(nx):
                x[_U(i)] += dx[_U(i)]
            return ROUNDOFF, it, nd, nn
        if out == _SIMPLIFIED:
            norms[nn] = nb
            for i in range(nx):
                x[_U(i)] = xt[_U(i)] + dxb[_U(i)]
            return CONVERGED, it, nd, nn + 1
        for i in range(nx):
            x[_U(i)] = xt[_U(i)]
        R, Rt = Rt, R  # (cgs: the accepted point's, for the next Jacobian)
    return MAX_ITER, max_iter, nd, nn
