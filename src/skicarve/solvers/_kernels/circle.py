"""Compiled least-squares circle fit (:func:`skicarve.model.geometry.fit_circle`)."""

import math

from ._jit import jit


@jit
def _solve3(a00, a01, a02, a11, a12, a22, b0, b1, b2):
    """Solve the symmetric 3x3 system ``A s = b`` by Cramer's rule (NaNs if singular)."""
    m00 = a11 * a22 - a12 * a12
    m01 = a01 * a22 - a12 * a02
    m02 = a01 * a12 - a11 * a02
    det = a00 * m00 - a01 * m01 + a02 * m02
    if det == 0.0:
        return math.nan, math.nan, math.nan
    s0 = (b0 * m00 - a01 * (b1 * a22 - a12 * b2) + a02 * (b1 * a12 - a11 * b2)) / det
    s1 = (a00 * (b1 * a22 - a12 * b2) - b0 * m01 + a02 * (a01 * b2 - b1 * a02)) / det
    s2 = (a00 * (a11 * b2 - b1 * a12) - a01 * (a01 * b2 - b1 * a02) + b0 * m02) / det
    return s0, s1, s2


@jit
def fit_circle(x, y, iterations):
    """:func:`skicarve.geometry.fit_circle`: the algebraic (Kåsa) fit of the centred
    points, here from its normal equations, then the same Gauss–Newton steps and
    stopping rule. Returns ``(xc, yc, r)``: NaNs for non-finite input, ``r = inf``
    for collinear points."""
    n = x.size
    x0 = 0.0
    y0 = 0.0
    for i in range(n):
        if not (math.isfinite(x[i]) and math.isfinite(y[i])):
            return math.nan, math.nan, math.nan
        x0 += x[i]
        y0 += y[i]
    x0 /= n
    y0 /= n
    u = x - x0
    v = y - y0
    scale = max(u.max() - u.min(), v.max() - v.min(), 1e-300)
    n = u.size
    suu = suv = svv = su = sv = sbu = sbv = sb = 0.0
    for i in range(n):
        b = u[i] * u[i] + v[i] * v[i]
        suu += u[i] * u[i]
        suv += u[i] * v[i]
        svv += v[i] * v[i]
        su += u[i]
        sv += v[i]
        sbu += b * u[i]
        sbv += b * v[i]
        sb += b
    k0, k1, k2 = _solve3(suu, suv, su, svv, sv, float(n), sbu, sbv, sb)
    uc = 0.5 * k0
    vc = 0.5 * k1
    r2 = k2 + uc * uc + vc * vc
    if not (math.isfinite(r2) and r2 > 0.0) or math.sqrt(r2) > 1e8 * scale:
        return math.nan, math.nan, math.inf
    r = math.sqrt(r2)
    for _ in range(iterations):
        saa = sab = sbb = sa = sb = ra = rb = rs = 0.0
        for i in range(n):
            du = u[i] - uc
            dv = v[i] - vc
            dist = math.hypot(du, dv)
            ca = du / dist
            cb = dv / dist
            res = dist - r
            saa += ca * ca
            sab += ca * cb
            sbb += cb * cb
            sa += ca
            sb += cb
            ra += ca * res
            rb += cb * res
            rs += res
        s0, s1, s2 = _solve3(saa, sab, sa, sbb, sb, float(n), ra, rb, rs)
        if not (math.isfinite(s0) and math.isfinite(s1) and math.isfinite(s2)):
            break
        uc += s0
        vc += s1
        r += s2
        if max(abs(s0), abs(s1), abs(s2)) < 1e-10 * max(r, 1.0):
            break
    return uc + x0, vc + y0, abs(r)
