"""Compiled RK45 of the groove law's shooting (:mod:`skicarve.solvers.shooting_groove`).

The groove floor ``g(x, s) = max_{x' > x} e(x', s)`` (:mod:`skicarve.model.groove`) is
causal from the shovel: integrated from the tip toward the tail, the floor of every
track is the running maximum of the penetration met so far. The integration carries
it as a hybrid state, track by track:

- *loading* (the track's penetration is its own running maximum): ``g = e``, so the
  track's floor moves with the state;
- *frozen* (the penetration fell below the maximum met ahead, or the track lies beyond
  the section's width): ``g`` is a constant, with its sensitivity stored.

A loading track freezes where its penetration has a maximum along the direction of
integration (``de/dξ = 0``); a frozen track reloads where its penetration climbs back
to the floor (``e = g``). Both switches are located by the dense output of the step
(bisection on Shampine's interpolant), the step is redone up to the switch, and the
mode changes there, so every step integrates a smooth right-hand side. The right-hand
side is continuous at both switches (``g = e`` there), so the sensitivities need no
jump (the saltation matrix is the identity). Where a track crosses the section's edge
(``s = y_c ± w(x)``, :func:`~.groove_section.track_centre`; known points of the data)
the mode is re-evaluated; those points are
breaks of the integration like the ski's stations.

Sensitivities are with respect to the start state (6), Mx (1) and the floor entering
the segment (one column per track), so that multiple shooting can chain segments from
the tip (:func:`skicarve.solvers.shooting_groove.solve_groove_multiple`). The stages and
the step-size control are those of :mod:`.rk45` (scipy's RK45); only the first step is
chosen as scipy does (the step is carried across breaks).
"""

import math

import numpy as np

from ._jit import jit
from .groove_section import groove_section, track_centre
from .rk45 import _RK_C, dense_state, error_norm, initial_h0, initial_h1, stage_state, step_factor, step_state

LOADING = 1
FROZEN = 0
_MAX_STEPS = 1_000_000


@jit
def _profile(x, pr):
    """``(w, c, EI, GJ, ρ)`` at x on the station interval ``pr`` (x0, values, slopes)."""
    dx = x - pr[0]
    return pr[1] + pr[6] * dx, pr[2] + pr[7] * dx, pr[3] + pr[8] * dx, pr[4] + pr[9] * dx, pr[5] + pr[10] * dx


@jit
def track_e(x, Y, pr, sigma, wc, sj):
    """Penetration e and its slope de/dx of the track sj at x (state Y, interval pr;
    tracks centred as ``wc`` says: :func:`~.groove_section.track_centre`)."""
    w, c, EI, GJ, rho = _profile(x, pr)
    t = math.tan(Y[4])
    yc = track_centre(w, wc)
    dyc = pr[6] if w > wc else 0.0
    e = sigma * t * (yc - sj) - (Y[0] + c)
    de = sigma * ((1.0 + t * t) * Y[5] / GJ * (yc - sj) + t * dyc) - Y[1] - pr[7]
    return e, de


@jit
def groove_rhs(x, Y, dY, par, pr, s, mode, Gf, dGf, G, A, B, out):
    """The shooting system of docs/model.md §4 on the groove law, into ``dY``: the state
    (6) and the sensitivities S (6 x nc, row-major; columns: start state, Mx, floor in).
    Floors: ``e`` on loading tracks, ``Gf`` (sensitivities ``dGf``) on frozen ones.
    ``par = (Mx, Fz, My, b, k, k_u, σ, g, wc)`` (``wc``: the tracks' centre,
    :func:`~.groove_section.track_centre`); G (1, m), A, B (1, m) and out (18) are work
    space."""
    Mx, Fz, My, b, k, ku, sigma, grav = par[0], par[1], par[2], par[3], par[4], par[5], par[6], par[7]
    wc = par[8]
    w, c, EI, GJ, rho = _profile(x, pr)
    h, psi, M, Q, phi, N = Y[0], Y[1], Y[2], Y[3], Y[4], Y[5]
    ax = abs(x)
    sk = (1.0 - ax / b) / b if ax < b else 0.0
    gm = 6.0 * x * sk / (b * b)
    t = math.tan(phi)
    a = h + c
    m = s.size
    yc = track_centre(w, wc)
    for j in range(m):
        G[0, j] = sigma * t * (yc - s[j]) - a if mode[j] == LOADING else Gf[j]
    # no literal arguments (a literal would compile groove_section a second time)
    groove_section(k, ku, a, t, w, sigma, wc, s, G, np.int64(0), 0.0, m >= 0, A, B, out)
    dfa, dft, dma, dmt = out[2], out[3], out[3], out[4]
    j0, j1 = int(out[8]), int(out[9])
    for j in range(j0, j1 + 1):  # loading floors move with a and t
        if mode[j] == LOADING:
            dfa -= A[0, j]
            dma -= B[0, j]
            dft += A[0, j] * sigma * (yc - s[j])
            dmt += B[0, j] * sigma * (yc - s[j])
    dY[0] = psi
    dY[1] = M / EI
    dY[2] = Q
    dY[3] = -Fz * sk - My * gm - rho * grav * math.cos(phi) + out[0]
    dY[4] = N / GJ
    dY[5] = -(Mx * sk + out[1])
    nc = (Y.size - 6) // 6
    if nc == 0:
        return
    sec2 = 1.0 + t * t
    a34 = dft * sec2 + rho * grav * math.sin(phi)
    a54 = -dmt * sec2
    for col in range(nc):
        s0 = Y[6 + col]
        s4 = Y[6 + 4 * nc + col]
        fg = 0.0
        mg = 0.0
        for j in range(j0, j1 + 1):  # frozen floors: their own sensitivities
            if mode[j] != LOADING:
                fg += A[0, j] * dGf[j, col]
                mg += B[0, j] * dGf[j, col]
        dY[6 + col] = Y[6 + nc + col]
        dY[6 + nc + col] = Y[6 + 2 * nc + col] / EI
        dY[6 + 2 * nc + col] = Y[6 + 3 * nc + col]
        dY[6 + 3 * nc + col] = dfa * s0 + a34 * s4 + fg
        dY[6 + 4 * nc + col] = Y[6 + 5 * nc + col] / GJ
        dY[6 + 5 * nc + col] = -dma * s0 + a54 * s4 - mg
    dY[6 + 5 * nc + 6] -= sk  # ∂(-m)/∂Mx


@jit
def _freeze(j, x, Y, pr, sigma, wc, s, mode, Gf, dGf):
    """Track j frozen at its penetration at x, with that penetration's sensitivity."""
    nc = (Y.size - 6) // 6
    w = _profile(x, pr)[0]
    e, _ = track_e(x, Y, pr, sigma, wc, s[j])
    Gf[j] = e
    t = math.tan(Y[4])
    de_dphi = sigma * (1.0 + t * t) * (track_centre(w, wc) - s[j])
    for col in range(nc):
        dGf[j, col] = -Y[6 + col] + de_dphi * Y[6 + 4 * nc + col]
    mode[j] = FROZEN


@jit
def _present(x, pr, sj, wc):
    """Whether the track sj lies on the section at x (between its edges)."""
    w = _profile(x, pr)[0]
    yc = track_centre(w, wc)
    lim = (yc + w) * (1.0 + 1e-12)
    return (yc - w) - 1e-12 * lim <= sj <= lim


@jit
def update_modes(x, xm, Y, direction, pr, sigma, wc, s, mode, Gf, dGf, present):
    """The modes at a break x for the piece ahead (midpoint xm), and which tracks lie on
    the section there (``present``): a track beyond the section freezes; a track on it
    whose penetration is at least its floor takes the penetration as its floor, and
    loads while the penetration grows along the direction of integration."""
    for j in range(s.size):
        present[j] = _present(xm, pr, s[j], wc)
        if not present[j]:
            if mode[j] == LOADING:
                _freeze(j, x, Y, pr, sigma, wc, s, mode, Gf, dGf)
            elif _present(x, pr, s[j], wc) and track_e(x, Y, pr, sigma, wc, s[j])[0] > Gf[j]:
                # on the section at the break only (the outermost tracks of schuss at the
                # widest station, w = w_max): its penetration there is part of the floor,
                # as it is of the FE's floor, which has every station among its points
                _freeze(j, x, Y, pr, sigma, wc, s, mode, Gf, dGf)
            continue
        e, de = track_e(x, Y, pr, sigma, wc, s[j])
        if mode[j] == LOADING or e >= Gf[j]:
            _freeze(j, x, Y, pr, sigma, wc, s, mode, Gf, dGf)
            if direction * de >= 0.0:
                mode[j] = LOADING


@jit
def _event_sign(j, x, Y, direction, pr, sigma, wc, s, mode, Gf):
    """Event function of track j, positive while its mode holds: the growth of a loading
    track's penetration along the direction of integration, or a frozen track's
    distance below its floor."""
    e, de = track_e(x, Y, pr, sigma, wc, s[j])
    return direction * de if mode[j] == LOADING else Gf[j] - e


@jit
def first_event(t, h, y, K, ynew, direction, pr, sigma, wc, s, mode, Gf, present, ytmp):
    """The earliest switch of a mode in the step ``(t, t + h]`` (stages K): ``(θ, j)``
    with the fraction θ of the step, or ``(2, -1)`` when none."""
    best, arg = 2.0, -1
    for j in range(s.size):
        if not present[j] or _event_sign(j, t + h, ynew, direction, pr, sigma, wc, s, mode, Gf) >= 0.0:
            continue
        lo, hi = 0.0, 1.0
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            dense_state(mid, y, K, h, ytmp, 6)
            if _event_sign(j, t + mid * h, ytmp, direction, pr, sigma, wc, s, mode, Gf) >= 0.0:
                lo = mid
            else:
                hi = mid
            if hi - lo < 1e-14:
                break
        if hi < best:
            best, arg = hi, j
    return best, arg


@jit
def _stages(t, h, y, K, ynew, ytmp, par, pr, s, mode, Gf, dGf, G, A, B, out):
    """The stages K[1:7] and the fifth-order state ``ynew`` of a step h from t (K[0]: the
    slope at t)."""
    for st in range(1, 6):
        stage_state(st, y, K, h, ytmp)
        groove_rhs(t + _RK_C[st] * h, ytmp, K[st], par, pr, s, mode, Gf, dGf, G, A, B, out)
    step_state(y, K, h, ynew)
    groove_rhs(t + h, ynew, K[6], par, pr, s, mode, Gf, dGf, G, A, B, out)


@jit
def _next_break(t, direction, breaks, t1):
    """The first break after t in the direction of integration (t1 at the latest)."""
    nb = t1
    for q in range(breaks.size):
        v = breaks[q]
        if direction * (v - t) > 0.0 and direction * (v - nb) < 0.0:
            nb = v
    return nb


@jit
def _interval(xm, xs):
    """The station interval around xm."""
    i = np.searchsorted(xs, xm, side="right") - 1
    return min(max(i, 0), xs.size - 2)


@jit
def _step(t, h_abs, direction, nb, y, K, ynew, ytmp, err, scale, rtol, atol, par, pr, s, mode, Gf, dGf, wk):
    """One accepted step from t toward the break nb, retried with smaller steps as
    scipy's RK45 does: ``(t_new, h, h_abs of the next step)``, ``h = 0`` on an underflow."""
    G, A, B, out = wk
    min_step = 10.0 * abs(np.nextafter(t, direction * math.inf) - t)
    h_abs = max(h_abs, min_step)
    rejected = False
    while h_abs >= min_step:
        t_new = t + h_abs * direction
        if direction * (t_new - nb) > 0.0:
            t_new = nb
        h = t_new - t
        _stages(t, h, y, K, ynew, ytmp, par, pr, s, mode, Gf, dGf, G, A, B, out)
        accept, factor = step_factor(error_norm(y, K, h, rtol, atol, ynew, err, scale), rejected)
        h_abs = abs(h) * factor
        if accept:
            return t_new, h, h_abs
        rejected = True
    return t, 0.0, h_abs


@jit
def _segment_end(t, y, pr, sigma, wc, s, mode, Gf, dGf, Gout, dGout):
    """The floors leaving the segment at t and their sensitivities."""
    for j in range(s.size):
        if mode[j] == LOADING:
            _freeze(j, t, y, pr, sigma, wc, s, mode, Gf, dGf)
        Gout[j] = Gf[j]
        dGout[j, :] = dGf[j, :]


@jit
def _first_step(t0, t1, y, K, ytmp, err, scale, rtol, atol, par, pr, s, mode, Gf, dGf, wk):
    """The slope K[0] at t0 and scipy's first step."""
    G, A, B, out = wk
    groove_rhs(t0, y, K[0], par, pr, s, mode, Gf, dGf, G, A, B, out)
    length = abs(t1 - t0)
    if length == 0.0:
        return 0.0
    direction = 1.0 if t1 >= t0 else -1.0
    h0, d1 = initial_h0(y, K[0], rtol, atol, length, direction, scale, ytmp)
    groove_rhs(t0 + h0 * direction, ytmp, err, par, pr, s, mode, Gf, dGf, G, A, B, out)
    err -= K[0]
    return initial_h1(h0, d1, err, scale, length, math.inf)


@jit
def _switch(j, t, y, pr, sigma, wc, s, mode, Gf, dGf):
    """The mode switch of track j at t: loading to frozen (at its penetration), or back."""
    if mode[j] == LOADING:
        _freeze(j, t, y, pr, sigma, wc, s, mode, Gf, dGf)
    else:
        mode[j] = LOADING


@jit
def groove_segment(t0, t1, y0, rtol, atol, par, xs, prof, breaks, s, Gin, Gout, dGout, t_eval, y_eval, y1):
    """Integrate :func:`groove_rhs` from t0 to t1 (from the tip side) with the floors
    ``Gin`` entering at t0 (module docstring), stopping at every break (the stations of
    ``xs``, whose profile rows are ``prof``, the boot hat, the tracks' crossings of the
    edge). The state y0 has 6 + 6 nc entries (sensitivity columns: start, Mx, then one
    per track) or 6. Writes the end state y1, the floors leaving and their
    sensitivities (Gout, dGout), the first 6 states at ``t_eval`` into ``y_eval``.
    Returns 0, or -1 (step size underflow), -2 (state not finite), -3 (too many steps)."""
    n = y0.size
    nc = (n - 6) // 6
    m = s.size
    sigma = par[6]
    wc = par[8]
    direction = 1.0 if t1 >= t0 else -1.0
    y = y0.copy()
    mode = np.zeros(m, np.int64)
    Gf = Gin.copy()
    dGf = np.zeros((m, max(nc, 1)))
    for j in range(m):
        if 7 + j < nc:
            dGf[j, 7 + j] = 1.0
    present = np.zeros(m, np.bool_)
    K = np.empty((7, n))
    ynew, ytmp, scale, err = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    wk = (np.empty((1, m)), np.zeros((1, m)), np.zeros((1, m)), np.empty(18))  # out: 18 for groove_section
    G, A, B, out = wk
    t = t0
    nb = _next_break(t, direction, breaks, t1)
    pr = prof[_interval(0.5 * (t + nb), xs)]
    update_modes(t, 0.5 * (t + nb), y, direction, pr, sigma, wc, s, mode, Gf, dGf, present)
    h_abs = _first_step(t0, t1, y, K, ytmp, err, scale, rtol, atol, par, pr, s, mode, Gf, dGf, wk)
    i_eval = 0
    status = -3
    stalls = 0  # switches in a row at the same t
    for _ in range(_MAX_STEPS):
        if direction * (t - t1) >= 0.0:
            status = 0
            break
        t_new, h, h_next = _step(
            t, h_abs, direction, nb, y, K, ynew, ytmp, err, scale, rtol, atol, par, pr, s, mode, Gf, dGf, wk
        )
        if h == 0.0:
            status = -1
            break
        theta, jev = first_event(t, h, y, K, ynew, direction, pr, sigma, wc, s, mode, Gf, present, ytmp)
        if jev >= 0 and theta < 1.0:
            if theta * abs(h) > 1e-13 * max(1.0, abs(t)):
                h = theta * h
                t_new = t + h
                _stages(t, h, y, K, ynew, ytmp, par, pr, s, mode, Gf, dGf, G, A, B, out)
            elif stalls <= 2 * m:  # the switch at t itself
                stalls += 1
                h = 0.0
                t_new = t
                ynew[:] = y
            else:  # switches at t that undo each other (a reload by round-off on a piece
                jev = -1  # shorter than the event resolution): take the step unswitched
        if h != 0.0:
            stalls = 0
        while h != 0.0 and i_eval < t_eval.size and direction * (t_eval[i_eval] - t_new) <= 0.0:
            dense_state((t_eval[i_eval] - t) / h, y, K, h, y_eval[i_eval], 6)
            i_eval += 1
        if not np.all(np.isfinite(ynew)):
            status = -2
            break
        y[:] = ynew
        t = t_new
        h_abs = h_next
        changed = jev >= 0
        if changed:  # a loading track freezes at its maximum, a frozen one reloads
            _switch(jev, t, y, pr, sigma, wc, s, mode, Gf, dGf)
        if t == nb and direction * (t - t1) < 0.0:
            nb = _next_break(t, direction, breaks, t1)
            pr = prof[_interval(0.5 * (t + nb), xs)]
            update_modes(t, 0.5 * (t + nb), y, direction, pr, sigma, wc, s, mode, Gf, dGf, present)
            changed = True
        if changed:
            groove_rhs(t, y, K[0], par, pr, s, mode, Gf, dGf, G, A, B, out)
        else:
            K[0, :] = K[6, :]
    while i_eval < t_eval.size:  # points at t1 itself (a zero-length last piece)
        y_eval[i_eval, :6] = y[:6]
        i_eval += 1
    _segment_end(t, y, pr, sigma, wc, s, mode, Gf, dGf, Gout, dGout)
    y1[:] = y
    return status
