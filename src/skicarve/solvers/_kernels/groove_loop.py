"""The groove law's damped Newton loop, compiled (issue 15): :func:`skicarve.solvers.newton.damped_newton`
with the system of :class:`skicarve.analyses.groove_newton.GrooveNewton` in one call,
without the Python around each iteration (as :func:`.fe_newton.newton_plain` is for the
linear law).

The same method and the same kernels in the same order (so the same iterates, damping
factors and step norms as the Python loop): at every point the floor
(:func:`.groove_section.groove_floor`), the residual with the wide band and the far
couplings (:func:`.groove_assembly.groove_assemble`, :func:`.groove_assembly.far_coupling`),
the band's LU without pivoting and the Woodbury set-up (:func:`.groove_linalg.woodbury_factor`)
and the Newton corrections (:func:`.groove_linalg.groove_step`); Deuflhard's
natural-monotonicity test with the simplified-correction convergence test and the chord
test (a predicted last simplified Newton step on the residual alone), λ growth, the
0.5 rad limit of the φ updates, the |φ| guard of the trial points and the round-off
floor. When the LU without pivoting refuses a Jacobian it returns :data:`FALLBACK` and
the caller solves the problem again by the Python loop (LAPACK's pivoted LU).
"""

import math

import numpy as np

from ._jit import jit
from .groove_assembly import far_coupling, groove_assemble
from .groove_linalg import WKL, WKU, groove_step, woodbury_factor
from .groove_section import groove_floor

_U = np.uint64  # cast of an index known to be >= 0 (see linalg.block_lu)

#: Outcome codes of :func:`groove_newton` (the caller words the messages): those of
#: :func:`.fe_newton.newton_plain`, and a singular Woodbury matrix (or a non-finite
#: factor).
CONVERGED, ROUNDOFF, BAD_START, NON_FINITE_STEP, STALLED, MAX_ITER, FALLBACK, SINGULAR = range(8)


@jit
def _evaluate(u, Mx, jac, flo, asm, R, W, far):
    """The floor, residual ``R`` and wide band ``W`` at ``(u, Mx)`` (the far couplings'
    records into ``far = (far_i, far_q, far_v)``), as
    :meth:`~skicarve.analyses.groove_newton.GrooveNewton.assemble` computes them: returns
    ``(status, number of far records)``; ``flo``, ``asm``: the arguments of
    :func:`groove_floor` and :func:`groove_assemble` that do not change (:func:`groove_newton`),
    the floor's track count carried from call to call in ``flo[12][0]``."""
    pel, pN, pcamber, pw, sigma, wc, s, at, tt, e, G, KK, mf = flo
    mf[0] = groove_floor(u, pel, pN, pcamber, pw, sigma, wc, s, at, tt, e, G, KK, mf[0])
    nodes, i0, k, ku, N, wg, camber, half_width, skier_force, force_shape, rho_g, Kh, Kp, gpos = asm
    far_i, far_q, far_v = far
    return groove_assemble(
        u, nodes, i0, Mx, k, ku, sigma, wc, s, N, wg, camber, half_width, skier_force, force_shape, rho_g,
        Kh, Kp, R, W, G, KK, tt, gpos, pel, pN, pw, jac, far_i, far_q, far_v,
    )  # fmt: skip


@jit
def _max_norm(du, dMx, inv_scale, free, mx_scale):
    """The scaled max norm of a correction (:meth:`GrooveNewton.norm`), ``inf`` if not
    finite."""
    r = 0.0
    for i in range(du.size):
        a = abs(du[_U(i)] * inv_scale[_U(i)])
        if a != a:  # NaN
            return math.inf
        r = max(r, a)
    if free:
        r = max(r, abs(dMx) / mx_scale)
    return r if math.isfinite(r) else math.inf


@jit
def groove_newton(
    u, Mx, free, i_phi0, phi0,
    pel, pN, pcamber, pw, sigma, wc, s, at, tt, e, G, KK, m_floor,
    nodes, i0, k, ku, N, wg, camber, half_width, skier_force, force_shape, rho_g, Kh, Kp, gpos,
    dR_dMx, inv_scale, par, damping, norms, counts,
):  # fmt: skip
    """Damped Newton from ``(u, Mx)`` (``u`` overwritten by the last iterate; Mx is
    solved for when ``free``, with the edging row ``φ(0) = phi0`` at dof ``i_phi0``) on
    the groove law: the floor's arguments (``pel`` ... ``KK`` and its track count
    ``m_floor``, those of :func:`groove_floor`: the floor points and the caller's work
    space), the assembly's (``nodes`` ... ``gpos``: :func:`groove_assemble`), ``dR_dMx``
    (∂R/∂Mx), ``inv_scale`` (the dofs' scales).

    ``par = (tol, max_iter, lambda_min, growth, roundoff_step, phi_guard, mx_scale,
    max_growth, chord_test)`` (``chord_test`` 1.0 or 0.0: the predicted last chord step
    of :func:`skicarve.solvers.newton.damped_newton`); the damping factors and step norms
    go to ``damping``, ``norms`` (length at least ``2 max_iter + 2``), the counts of
    evaluations, factorisations, steps and evaluations of the residual alone (the chord
    test's, among the evaluations) to ``counts`` (int64, 4). Returns ``(code,
    iterations, n_damping, n_norms, Mx, m_floor)`` with ``code`` one of
    :data:`CONVERGED` ... :data:`SINGULAR`.
    """
    tol = par[0]
    max_iter = int(par[1])
    lambda_min = par[2]
    growth = par[3]
    roundoff = par[4]
    phi_guard = par[5]
    mx_scale = par[6]
    max_growth = par[7]
    n = u.size
    ngp = gpos.size * s.size
    mf = np.empty(1, np.int64)
    mf[0] = m_floor
    flo = (pel, pN, pcamber, pw, sigma, wc, s, at, tt, e, G, KK, mf)
    asm = (nodes, i0, k, ku, N, wg, camber, half_width, skier_force, force_shape, rho_g, Kh, Kp, gpos)
    jac = free or not free  # True, typed bool (a literal would compile groove_assemble twice)
    nojac = not jac
    chord = par[8] != 0.0
    nw = WKL + WKU + 1
    # the iterate's residual, band (factored in place) and far records; the trial's
    R, W = np.empty(n), np.empty((n, nw))
    Rt, Wt = np.empty(n), np.empty((n, nw))
    far = (np.empty(ngp, np.int64), np.empty(ngp, np.int64), np.empty((ngp, 4)))
    fart = (np.empty(ngp, np.int64), np.empty(ngp, np.int64), np.empty((ngp, 4)))
    nx = n + 1 if free else n
    dx, dxb, dxc, ut = np.empty(nx), np.empty(nx), np.empty(nx), np.empty(n)
    last, xe = np.empty(n, np.int64), np.empty(n)
    nd = 0
    nn = 0
    for i in range(4):
        counts[i] = 0
    nb = 0.0
    st, nfar = _evaluate(u, Mx, jac, flo, asm, R, W, far)
    counts[0] += 1
    if not math.isfinite(st):
        return BAD_START, 0, nd, nn, Mx, mf[0]
    lam = 1.0
    for it in range(1, max_iter + 1):
        # factorise (the far couplings as U Vᵀ, the band's LU and Woodbury's set-up)
        far_i, far_q, far_v = far
        U, v_idx, v_val = far_coupling(far_i, far_q, far_v, nfar, pel, pN, N, wg, n)
        r = U.shape[1]
        Z, Sinv = np.empty((n, r)), np.empty((r, r))
        code = woodbury_factor(W, U, dR_dMx, free, v_idx, v_val, max_growth, last, Z, Sinv, xe)
        counts[1] += 1
        if code == 1:
            return FALLBACK, it - 1, nd, nn, Mx, mf[0]
        if code != 0:
            return SINGULAR, it - 1, nd, nn, Mx, mf[0]
        z2 = xe if free else R
        r_phi = u[_U(i_phi0)] - phi0 if free else 0.0
        nrm, dphi = groove_step(
            W, last, Z, Sinv, v_idx, v_val, R, z2, i_phi0, r_phi, inv_scale, mx_scale, free, dx
        )
        counts[2] += 1
        norms[nn] = nrm
        nn += 1
        if not math.isfinite(nrm):
            return NON_FINITE_STEP, it, nd, nn, Mx, mf[0]
        dMx = dx[_U(n)] if free else 0.0
        if nrm <= tol:
            damping[nd] = 1.0
            for i in range(n):
                u[_U(i)] += dx[_U(i)]
            return CONVERGED, it, nd + 1, nn, Mx + dMx if free else Mx, mf[0]
        lam = min(1.0, growth * lam)
        if dphi > 0:
            lam = min(lam, 0.5 / dphi)  # limit the torsion update to keep |φ| < 90°
        Mxt = Mx
        nfart = nfar
        while True:
            for i in range(n):
                ut[_U(i)] = u[_U(i)] + lam * dx[_U(i)]
            Mxt = Mx + lam * dMx if free else Mx
            stt, nfart = _evaluate(ut, Mxt, jac, flo, asm, Rt, Wt, fart)
            counts[0] += 1
            if stt < phi_guard:
                z2t = xe if free else Rt
                rpt = ut[_U(i_phi0)] - phi0 if free else 0.0
                nb, _ = groove_step(
                    W, last, Z, Sinv, v_idx, v_val, Rt, z2t, i_phi0, rpt, inv_scale, mx_scale, free, dxb
                )
                counts[2] += 1
                if nb <= (1.0 - lam / 4.0) * nrm:
                    if lam == 1.0 and nb <= tol:  # (the simplified test)
                        damping[nd] = 1.0
                        norms[nn] = nb
                        for i in range(n):
                            u[_U(i)] = ut[_U(i)] + dxb[_U(i)]
                        return CONVERGED, it, nd + 1, nn + 1, Mxt + dxb[_U(n)] if free else Mx, mf[0]
                    break
                for i in range(nx):  # the deviation Δ̄ - (1 - λ) Δ, in dxb
                    dxb[_U(i)] = dxb[_U(i)] - (1.0 - lam) * dx[_U(i)]
                dev = _max_norm(dxb[:n], dxb[_U(n)] if free else 0.0, inv_scale, free, mx_scale)
                mu = 0.5 * nrm * lam * lam / dev if dev > 0 else 0.5 * lam
                lam = max(min(0.5 * lam, mu), 0.1 * lam)
            else:
                lam *= 0.25
            floor = nrm <= roundoff
            if lam < lambda_min or (floor and lam < 0.5):
                if floor:  # the monotonicity test is lost in round-off: converged
                    damping[nd] = 1.0
                    for i in range(n):
                        u[_U(i)] += dx[_U(i)]
                    return ROUNDOFF, it, nd + 1, nn, Mx + dMx if free else Mx, mf[0]
                return STALLED, it, nd, nn, Mx, mf[0]
        damping[nd] = lam
        nd += 1
        for i in range(n):
            u[_U(i)] = ut[_U(i)]
        Mx = Mxt
        R, Rt = Rt, R
        W, Wt = Wt, W
        far, fart = fart, far
        nfar = nfart
        if chord and lam == 1.0 and 2.0 * nb * nb <= tol * nrm:  # the chord test, 2 Θ ‖Δ̄‖ ≤ tol
            # x + Δ̄ by its residual alone (into the old iterate's Rt; Wt, the old factor,
            # and fart are not written without the Jacobian), Δ̄' with the old factor
            for i in range(n):
                ut[_U(i)] = u[_U(i)] + dxb[_U(i)]
            Mxc = Mx + dxb[_U(n)] if free else Mx
            stc, _ = _evaluate(ut, Mxc, nojac, flo, asm, Rt, Wt, fart)
            counts[0] += 1
            counts[3] += 1
            if stc < phi_guard:
                z2c = xe if free else Rt
                rpc = ut[_U(i_phi0)] - phi0 if free else 0.0
                nc, _ = groove_step(
                    Wt, last, Z, Sinv, v_idx, v_val, Rt, z2c, i_phi0, rpc, inv_scale, mx_scale, free, dxc
                )
                counts[2] += 1
                if nc <= tol and nc <= 0.75 * nb:
                    damping[nd] = 1.0
                    norms[nn] = nb
                    norms[nn + 1] = nc
                    for i in range(n):
                        u[_U(i)] = ut[_U(i)] + dxc[_U(i)]
                    return CONVERGED, it, nd + 1, nn + 2, Mxc + dxc[_U(n)] if free else Mx, mf[0]
    return MAX_ITER, max_iter, nd, nn, Mx, mf[0]
