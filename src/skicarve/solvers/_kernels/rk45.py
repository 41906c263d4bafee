"""Compiled RK45 of the shooting methods (:mod:`skicarve.solvers.shooting`).

Dormand–Prince 5(4) (Dormand & Prince 1980) with the dense output of Shampine (1986),
the tableau and step control of scipy.integrate.RK45, so that the compiled
integration takes the same steps as ``solve_ivp(method="RK45")``.
"""

import math

import numpy as np

from ._jit import jit
from .line import _law_section

_RK_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0])
_RK_A = np.array(
    [
        [0.0, 0.0, 0.0, 0.0, 0.0],
        [1 / 5, 0.0, 0.0, 0.0, 0.0],
        [3 / 40, 9 / 40, 0.0, 0.0, 0.0],
        [44 / 45, -56 / 15, 32 / 9, 0.0, 0.0],
        [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0.0],
        [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
    ]
)
_RK_B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
_RK_E = np.array([-71 / 57600, 0.0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
_RK_P = np.array(
    [
        [1.0, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
        [0.0, 0.0, 0.0, 0.0],
        [0.0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
        [0.0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
        [0.0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
        [0.0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
        [0.0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423],
    ]
)
_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.9, 0.2, 10.0
_MAX_STEPS = 1_000_000


@jit
def shoot_rhs(x, Y, dY, par, prof):
    """The first-order system of docs/model.md §4 (as ShootingProblem.rhs), into ``dY``.

    ``Y`` holds (h, ψ, M, Q, φ, N) and, when it has 48 entries, the 6x7 sensitivity
    matrix S (row-major) of the variational equations ``S' = A S`` (+ ∂f/∂Mx).
    ``par = (Mx, Fz, My, b, k, e_y, g)``; ``prof = (x0, w, c, EI, GJ, ρ, and their
    five slopes)`` on the station interval (linear profiles).
    """
    Mx, Fz, My, b, k, ey, grav = par[0], par[1], par[2], par[3], par[4], par[5], par[6]
    dx = x - prof[0]
    w = prof[1] + prof[6] * dx
    c = prof[2] + prof[7] * dx
    EI = prof[3] + prof[8] * dx
    GJ = prof[4] + prof[9] * dx
    rho = prof[5] + prof[10] * dx
    h, psi, M, Q, phi, N = Y[0], Y[1], Y[2], Y[3], Y[4], Y[5]
    ax = abs(x)
    s = (1.0 - ax / b) / b if ax < b else 0.0
    g = 6.0 * x * s / (b * b)
    t = math.tan(phi)
    f_s, m_s, dfa, dft, dmt, _ = _law_section(k, ey, h + c, t, w)
    dY[0] = psi
    dY[1] = M / EI
    dY[2] = Q
    dY[3] = -Fz * s - My * g - rho * grav * math.cos(phi) + f_s
    dY[4] = N / GJ
    dY[5] = -(Mx * s + m_s)
    if Y.size > 6:
        sec2 = 1.0 + t * t
        a34 = dft * sec2 + rho * grav * math.sin(phi)
        a54 = -dmt * sec2
        for j in range(7):
            s0 = Y[6 + j]
            s4 = Y[6 + 28 + j]
            dY[6 + j] = Y[6 + 7 + j]
            dY[6 + 7 + j] = Y[6 + 14 + j] / EI
            dY[6 + 14 + j] = Y[6 + 21 + j]
            dY[6 + 21 + j] = dfa * s0 + a34 * s4
            dY[6 + 28 + j] = Y[6 + 35 + j] / GJ
            dY[6 + 35 + j] = -dft * s0 + a54 * s4  # ∂(-m)/∂a = -∂m/∂a = -∂f/∂t
        dY[6 + 35 + 6] -= s  # ∂(-m)/∂Mx


@jit
def _rms(v, scale):
    acc = 0.0
    for i in range(v.size):
        q = v[i] / scale[i]
        acc += q * q
    return math.sqrt(acc / v.size)


@jit
def initial_h0(y, f, rtol, atol, length, direction, scale, ytmp):
    """First half of scipy's ``select_initial_step`` (order 4): the trial step h0 and the
    Euler state ``ytmp`` at it (the caller evaluates its right-hand side there and passes
    the difference of the slopes to :func:`initial_h1`), the weights in ``scale``."""
    for i in range(y.size):
        scale[i] = atol[i] + abs(y[i]) * rtol
    d0 = _rms(y, scale)
    d1 = _rms(f, scale)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, length)
    for i in range(y.size):
        ytmp[i] = y[i] + h0 * direction * f[i]
    return h0, d1


@jit
def initial_h1(h0, d1, df, scale, length, max_step):
    """Second half of scipy's ``select_initial_step``: the first step from the change
    ``df`` of the slope over h0 (:func:`initial_h0`)."""
    d2 = _rms(df, scale) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 5.0)
    return min(100.0 * h0, h1, length, max_step)


@jit
def stage_state(st, y, K, h, ytmp):
    """The state ``y + h Σ a[st, q] K[q]`` of stage st (1-5) of Dormand–Prince, into ``ytmp``."""
    for i in range(y.size):
        acc = 0.0
        for q in range(st):
            acc += K[q, i] * _RK_A[st, q]
        ytmp[i] = y[i] + acc * h


@jit
def step_state(y, K, h, ynew):
    """The fifth-order state ``ynew`` of a step of size h from the stages K[:6] (the
    caller then evaluates the slope K[6] there, for :func:`error_norm`)."""
    for i in range(y.size):
        acc = 0.0
        for q in range(6):
            acc += K[q, i] * _RK_B[q]
        ynew[i] = y[i] + h * acc


@jit
def error_norm(y, K, h, rtol, atol, ynew, err, scale):
    """scipy's RMS norm of the embedded error estimate of the step (stages K[:7])."""
    for i in range(y.size):
        acc = 0.0
        for q in range(7):
            acc += K[q, i] * _RK_E[q]
        err[i] = acc * h
        scale[i] = atol[i] + max(abs(y[i]), abs(ynew[i])) * rtol
    return _rms(err, scale)


@jit
def step_factor(error_norm, rejected):
    """``(accept, factor)``: scipy's step-size control after an error norm."""
    if error_norm < 1.0:
        if error_norm == 0.0:
            factor = _MAX_FACTOR
        else:
            factor = min(_MAX_FACTOR, _SAFETY * error_norm ** (-1.0 / 5.0))
        return True, min(1.0, factor) if rejected else factor
    factor = _SAFETY * error_norm ** (-1.0 / 5.0)
    return False, max(_MIN_FACTOR, factor) if math.isfinite(factor) else _MIN_FACTOR


@jit
def dense_state(xq, y, K, h, out, n):
    """Shampine's dense output at the fraction xq of a step (stages K) of the first n
    components, into ``out``."""
    for i in range(n):
        acc = 0.0
        p = 1.0
        for col in range(4):
            p *= xq
            qc = 0.0
            for q in range(7):
                qc += K[q, i] * _RK_P[q, col]
            acc += qc * p
        out[i] = y[i] + h * acc


@jit
def _rk45_step(t, h_abs, direction, t1, y, K, ynew, ytmp, err, scale, rtol, atol, par, prof):
    """One accepted Dormand–Prince step of :func:`shoot_rhs` from t (``K[0]`` the slope
    there), retried with smaller steps as scipy's RK45 does. Returns ``(t_new, h, h_abs
    of the next step)``; ``h = 0`` when the step size underflowed."""
    min_step = 10.0 * abs(np.nextafter(t, direction * math.inf) - t)
    h_abs = max(h_abs, min_step)
    rejected = False
    while h_abs >= min_step:
        t_new = t + h_abs * direction
        if direction * (t_new - t1) > 0.0:
            t_new = t1
        h = t_new - t
        for st in range(1, 6):
            stage_state(st, y, K, h, ytmp)
            shoot_rhs(t + _RK_C[st] * h, ytmp, K[st], par, prof)
        step_state(y, K, h, ynew)
        shoot_rhs(t_new, ynew, K[6], par, prof)
        accept, factor = step_factor(error_norm(y, K, h, rtol, atol, ynew, err, scale), rejected)
        h_abs = abs(h) * factor
        if accept:
            return t_new, h, h_abs
        rejected = True
    return t, 0.0, h_abs


@jit
def rk45_piece(t0, t1, y0, rtol, atol, first_step, max_step, t_eval, y_eval, par, prof):
    """Integrate :func:`shoot_rhs` from ``t0`` to ``t1`` as solve_ivp(method="RK45")
    does (same tableau, initial step, error norm and step-size control), writing the
    dense-output states at ``t_eval`` (ordered in the direction of integration) into
    ``y_eval``. ``first_step = 0`` lets the initial step be chosen. Returns
    ``(status, y1)``: status 0 on success, -1 if the step size underflowed, -2 if the
    state is not finite, -3 after too many steps."""
    n = y0.size
    direction = 1.0 if t1 >= t0 else -1.0
    y = y0.copy()
    K = np.empty((7, n))
    ynew, ytmp, scale, err = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    shoot_rhs(t0, y, K[0], par, prof)
    length = abs(t1 - t0)
    if length == 0.0:
        return 0, y
    if first_step > 0.0:
        h_abs = min(first_step, length)
    else:
        h0, d1 = initial_h0(y, K[0], rtol, atol, length, direction, scale, ytmp)
        shoot_rhs(t0 + h0 * direction, ytmp, err, par, prof)
        err -= K[0]
        h_abs = initial_h1(h0, d1, err, scale, length, max_step)
    t = t0
    i_eval = 0
    for _ in range(_MAX_STEPS):
        if direction * (t - t1) >= 0.0:
            return 0, y
        t_new, h, h_abs = _rk45_step(
            t, min(h_abs, max_step), direction, t1, y, K, ynew, ytmp, err, scale, rtol, atol, par, prof
        )
        if h == 0.0:
            return -1, y
        # dense output at the requested points in (t, t_new]
        while i_eval < t_eval.size and direction * (t_eval[i_eval] - t_new) <= 0.0:
            dense_state((t_eval[i_eval] - t) / h, y, K, h, y_eval[i_eval], n)
            i_eval += 1
        for i in range(n):
            if not math.isfinite(ynew[i]):
                return -2, ynew
            y[i] = ynew[i]
            K[0, i] = K[6, i]
        t = t_new
    return -3, y


#: Whether to use the compiled kernels: from the environment variable ``SKICARVE_NUMBA``
#: ("0": never, "1": always when numba is installed; unset: the default, on when numba is
#: installed, except where :func:`prefer` turns them off). Tests set it to False to run
