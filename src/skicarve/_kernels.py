"""Compiled kernels (numba) for the FE solver and its post-processing: optional.

The vectorised numpy code (:meth:`skicarve.fem.BeamProblem.assemble`,
:func:`skicarve.snow.linear_line_reaction`, :func:`skicarve.geometry.fit_circle`,
LAPACK's banded LU) is the reference; these kernels compute the same things in
single passes without temporaries: the residual and banded Jacobian, a block LU and
the bordered Newton correction, the line resultants of the built-in snow laws and
the circle fit. One equilibrium is about 3x faster, a Newton iteration 5x
(``benchmarks/bench_equilibrium.py`` prints both paths). They are used when

- numba is installed (``pip install skicarve[fast]``),
- the environment variable ``SKICARVE_NUMBA`` is not ``0`` (the command line also
  turns them off for its single-solve commands, see :func:`prefer`),
- the snow law is one the kernels know: :class:`~skicarve.snow.LinearSnow` or
  :class:`~skicarve.snow.YieldingSnow` (it then provides ``kernel_parameters()``);
  any other :class:`~skicarve.snow.SnowLaw` goes through the numpy code, and
- the mesh has :data:`NG` Gauss points per element (the discretisation's default).

numba compiles the kernels on their first use and caches the machine code next
to this file (``cache=True``), so only the first run of a new installation pays
the compilation (about 10 s); loading them costs about 0.5 s per process.

The functions below are plain Python; :func:`kernels` returns their compiled
versions, or ``None``. Their layout follows :mod:`skicarve.fem`: node-major dofs
``(h, h', φ, φ')``, band storage with ``KL = KU = 7``.
"""

from __future__ import annotations

import logging
import math
import os
from functools import cache

import numpy as np

logger = logging.getLogger(__name__)

KL = KU = 7
_U = np.uint64  # cast of an index known to be >= 0 (see block_lu)
#: Gauss points per element the kernels are compiled for (the constant lets the compiler
#: unroll the loops over them: 13 % faster); other meshes use the numpy code.
NG = 4


def _linear_section(k, a, t, w):
    """Linear-law line resultants of one section, MODEL.md §3 (as
    :func:`skicarve.snow.linear_line_reaction_scalar`): ``f, m, ∂f/∂a, ∂f/∂t (= ∂m/∂a),
    ∂m/∂t`` and the contact width, for ``a = h + c`` [m], ``t = tan φ``, half width ``w``."""
    ta = abs(t)
    if ta > 1e-300:
        yc = -a / ta
    else:
        yc = math.inf if a < 0.0 else -math.inf
    yc = min(max(yc, -w), w)
    i0 = yc + w
    i1 = 0.5 * (yc * yc - w * w)
    if t < 0.0:
        i1 = -i1
    i2 = (yc * yc * yc + w * w * w) * (1.0 / 3.0)
    return k * (-a * i0 - t * i1), k * (-a * i1 - t * i2), -k * i0, -k * i1, -k * i2, i0


def assemble(u, nodes, i0, Mx, k, ey, N, wg, camber, half_width, skier_force, force_shape,
             rho_g, Kh, Kp, R, abT):
    """Residual ``R`` and banded Jacobian of :meth:`BeamProblem.assemble`, in place: the
    Galerkin weak form of MODEL.md §4 (Eq. 8 of Kaps et al. 2001), see :mod:`skicarve.fem`.

    The Jacobian goes to ``abT`` (n_dofs, 2 KL + KU + 1), the transpose of LAPACK's
    band storage: ``abT[j, KL + KU + i - j] = J[i, j]``, so ``abT.T`` is the LAPACK
    array in Fortran order (for the LAPACK fallback of :func:`block_lu`).

    Returns ``max |φ|`` over the nodes when all of R is finite, else ``inf`` (the checks
    of the Newton iteration). The mesh must have :data:`NG` Gauss points per element.

    K is applied to ``u`` minus the rigid motion of node ``i0`` (as in the numpy code:
    it removes most of the round-off of K u); ``ey`` is the yield penetration p_y/k [m]
    (``inf`` for the linear law);
    ``Kh``, ``Kp`` are the element stiffness matrices of bending and torsion.
    """
    ne = wg.shape[0]
    ng = NG
    R[:] = 0.0
    abT[:, :] = 0.0
    yielding = math.isfinite(ey)
    ur = np.empty_like(u)
    h0, s0, p0 = u[4 * i0], u[4 * i0 + 1], u[4 * i0 + 2]
    for i in range(nodes.size):
        ur[_U(4 * i)] = u[_U(4 * i)] - (h0 + s0 * nodes[_U(i)])
        ur[_U(4 * i + 1)] = u[_U(4 * i + 1)] - s0
        ur[_U(4 * i + 2)] = u[_U(4 * i + 2)] - p0
        ur[_U(4 * i + 3)] = u[_U(4 * i + 3)]
    fw = np.empty(ng)  # w_g f at the Gauss points of an element
    mw = np.empty(ng)
    cg = np.empty((4, ng))  # -w_g ∂(f, m)/∂(h, φ) in the block order hh, hφ, φh, φφ
    re = np.empty(8)  # element residual, local dofs [h_i h'_i φ_i φ'_i h_j h'_j φ_j φ'_j]
    for e in range(ne):
        b = 4 * e
        for g in range(ng):
            h = 0.0
            phi = 0.0
            for ia in range(4):
                d = b + ia + (ia & 2)
                h += N[_U(e), _U(g), _U(ia)] * u[_U(d)]
                phi += N[_U(e), _U(g), _U(ia)] * u[_U(d + 2)]
            cphi = math.cos(phi)
            sphi = math.sin(phi)
            t = sphi / cphi
            a = h + camber[_U(e), _U(g)]
            w = half_width[_U(e), _U(g)]
            sf, sm, dfa, dft, dmt, _ = _linear_section(k, a, t, w)
            if yielding:
                pf, pm, pfa, pft, pmt, _ = _linear_section(k, a + ey, t, w)
                sf -= pf
                sm -= pm
                dfa -= pfa
                dft -= pft
                dmt -= pmt
            sec2 = 1.0 + t * t
            wq = wg[_U(e), _U(g)]
            fw[_U(g)] = wq * (skier_force[_U(e), _U(g)] - rho_g[_U(e), _U(g)] * cphi + sf)
            mw[_U(g)] = wq * (Mx * force_shape[_U(e), _U(g)] + sm)
            cg[_U(0), _U(g)] = -dfa * wq
            cg[_U(1), _U(g)] = -(dft * sec2 + rho_g[_U(e), _U(g)] * sphi) * wq
            cg[_U(2), _U(g)] = -dft * wq  # ∂m/∂a = ∂f/∂t
            cg[_U(3), _U(g)] = -dmt * sec2 * wq
        for ia in range(4):
            ra = ia + (ia & 2)
            sh = 0.0
            sp = 0.0
            for ib in range(4):
                cb = b + ib + (ib & 2)
                sh += Kh[_U(e), _U(ia), _U(ib)] * ur[_U(cb)]
                sp += Kp[_U(e), _U(ia), _U(ib)] * ur[_U(cb + 2)]
            for g in range(ng):
                sh -= fw[_U(g)] * N[_U(e), _U(g), _U(ia)]
                sp -= mw[_U(g)] * N[_U(e), _U(g), _U(ia)]
            re[_U(ra)] = sh
            re[_U(ra + 2)] = sp
        for r in range(8):
            R[_U(b + r)] += re[_U(r)]
        for ia in range(4):
            ra = b + ia + (ia & 2)
            for ib in range(4):
                cb = b + ib + (ib & 2)
                j0 = Kh[_U(e), _U(ia), _U(ib)]
                j1 = 0.0
                j2 = 0.0
                j3 = Kp[_U(e), _U(ia), _U(ib)]
                for g in range(ng):
                    nn = N[_U(e), _U(g), _U(ia)] * N[_U(e), _U(g), _U(ib)]
                    j0 += cg[_U(0), _U(g)] * nn
                    j1 += cg[_U(1), _U(g)] * nn
                    j2 += cg[_U(2), _U(g)] * nn
                    j3 += cg[_U(3), _U(g)] * nn
                abT[_U(cb), _U(KL + KU + ra - cb)] += j0
                abT[_U(cb + 2), _U(KL + KU + ra - cb - 2)] += j1
                abT[_U(cb), _U(KL + KU + ra - cb + 2)] += j2
                abT[_U(cb + 2), _U(KL + KU + ra - cb)] += j3
    status = 0.0
    for i in range(nodes.size):
        status = max(status, abs(u[_U(4 * i + 2)]))
    for i in range(R.size):
        if not math.isfinite(R[_U(i)]):
            return math.inf
    return status


def line_reaction(k, ey, a, t, w, out):
    """The line resultants of :func:`skicarve.snow.linear_line_reaction` (``ey = inf``)
    or of the yielding law (linear minus linear lowered by ``ey``) at the points
    ``a, t, w`` (1-D, same length), into the rows ``f, m, ∂f/∂a, ∂f/∂t, ∂m/∂a, ∂m/∂t,
    width`` of ``out`` (7, n)."""
    yielding = math.isfinite(ey)
    for i in range(a.size):
        ai = a[_U(i)]
        ti = t[_U(i)]
        wi = w[_U(i)]
        sf, sm, dfa, dft, dmt, width = _linear_section(k, ai, ti, wi)
        if yielding:
            pf, pm, pfa, pft, pmt, _ = _linear_section(k, ai + ey, ti, wi)
            sf -= pf
            sm -= pm
            dfa -= pfa
            dft -= pft
            dmt -= pmt
        out[_U(0), _U(i)] = sf
        out[_U(1), _U(i)] = sm
        out[_U(2), _U(i)] = dfa
        out[_U(3), _U(i)] = dft
        out[_U(4), _U(i)] = dft
        out[_U(5), _U(i)] = dmt
        out[_U(6), _U(i)] = width


def snow_torque(u, k, ey, N, wg, camber, half_width):
    """∫ m3 dx [N m] of the snow reaction (as fem.snow_torque; :data:`NG` Gauss points)."""
    ne = wg.shape[0]
    ng = NG
    yielding = math.isfinite(ey)
    total = 0.0
    for e in range(ne):
        b = 4 * e
        for g in range(ng):
            h = 0.0
            phi = 0.0
            for ia in range(4):
                d = b + ia + (ia & 2)
                h += N[_U(e), _U(g), _U(ia)] * u[_U(d)]
                phi += N[_U(e), _U(g), _U(ia)] * u[_U(d + 2)]
            t = math.tan(phi)
            a = h + camber[_U(e), _U(g)]
            w = half_width[_U(e), _U(g)]
            sm = _linear_section(k, a, t, w)[1]
            if yielding:
                sm -= _linear_section(k, a + ey, t, w)[1]
            total += wg[_U(e), _U(g)] * sm
    return total


def block_lu(abT, lu, max_growth):
    """Block LU factorisation, without pivoting, of the band matrix ``abT`` (layout of
    :func:`assemble`) seen as block tridiagonal with the 4x4 blocks of the nodes.

    With node-major dofs the Jacobian is exactly block tridiagonal: ``A[i, i±1]`` couple
    the nodes of one element. Block elimination ``S_0 = A_00``, ``L_i = A[i, i-1]
    S_{i-1}⁻¹``, ``S_i = A_ii - L_i A[i-1, i]`` makes the same pivots as the scalar
    elimination without pivoting, in fixed 4x4 loops that the compiler unrolls.
    Into ``lu`` (n_nodes, 3, 4, 4): ``[i, 0] = S_i⁻¹``, ``[i, 1] = L_i``, ``[i, 2] =
    A[i, i+1]``.

    Gaussian elimination without pivoting is backward stable when the growth of the
    entries stays bounded; the FE Jacobian is a stiffness matrix (symmetric, positive
    semi-definite) plus a much smaller snow term, where it does. Returns False, and
    the caller factors with LAPACK's partially pivoted ``dgbtrf`` instead, when a
    pivot is zero or not finite, or when a pivot or an entry of a Schur complement
    ``S_i`` outgrows ``max_growth`` times the largest diagonal entry of the matrix.

    Indices are cast to unsigned (``_U``) in the loops: numba then skips the
    negative-index wrap-around, which halves the time.
    """
    n, wd = abT.shape
    nn = n // 4
    d = KL + KU  # abT[j, d + i - j] = A[i, j]
    amax = 0.0  # the largest diagonal entry: the largest entry of a semi-definite matrix
    for j in range(n):
        amax = max(amax, abs(abT[_U(j), _U(d)]))
    if not (amax > 0.0 and math.isfinite(amax)):
        return False
    limit = max_growth * amax
    S = np.empty((4, 4))
    T = np.empty((4, 4))
    for i in range(nn):
        r = 4 * i
        for a in range(4):
            for b in range(4):
                S[_U(a), _U(b)] = abT[_U(r + b), _U(d + a - b)]
        if i > 0:
            q = r - 4
            for a in range(4):  # L_i = A[i, i-1] S_{i-1}⁻¹
                for b in range(4):
                    acc = 0.0
                    for c in range(4):
                        acc += abT[_U(q + c), _U(d + 4 + a - c)] * lu[_U(i - 1), 0, _U(c), _U(b)]
                    lu[_U(i), 1, _U(a), _U(b)] = acc
            for a in range(4):  # S_i = A_ii - L_i A[i-1, i]
                for b in range(4):
                    acc = S[_U(a), _U(b)]
                    for c in range(4):
                        acc -= lu[_U(i), 1, _U(a), _U(c)] * lu[_U(i - 1), 2, _U(c), _U(b)]
                    S[_U(a), _U(b)] = acc
        if i + 1 < nn:
            for a in range(4):
                for b in range(4):
                    lu[_U(i), 2, _U(a), _U(b)] = abT[_U(r + 4 + b), _U(d + a - 4 - b)]
        for a in range(4):
            for b in range(4):
                if not abs(S[_U(a), _U(b)]) <= limit:  # growth, or not finite
                    return False
                T[_U(a), _U(b)] = 1.0 if a == b else 0.0
        for k in range(4):  # S_i⁻¹ by Gauss–Jordan, pivots in order (no pivoting)
            p = S[_U(k), _U(k)]
            if p == 0.0 or not abs(p) <= limit:
                return False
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
                lu[_U(i), 0, _U(a), _U(b)] = T[_U(a), _U(b)]
    return True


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
    if need_z2:
        block_solve(lu, b, dR_dMx, du, z2)
    else:
        block_solve(lu, b, b, du, b)  # the unneeded second solve goes in place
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


#: Whether to use the compiled kernels: from the environment variable ``SKICARVE_NUMBA``
#: ("0": never, "1": always when numba is installed; unset: the default, on when numba is
#: installed, except where :func:`prefer` turns them off). Tests set it to False to run
#: the numpy reference.
_ENV = os.environ.get("SKICARVE_NUMBA", "").strip()
ENABLED = _ENV != "0"


def prefer(enabled: bool) -> None:
    """Turn the kernels on or off for this process unless ``SKICARVE_NUMBA`` says which.

    Loading the compiled kernels costs about half a second per process (importing numba,
    reading the cache), so the command line turns them off for the commands that solve
    only a few equilibria, where the numpy code is done sooner.
    """
    global ENABLED
    if _ENV not in ("0", "1"):
        ENABLED = bool(enabled)


def kernels():
    """The compiled kernels as a namespace, or None (no numba, or disabled)."""
    return _compiled() if ENABLED else None


@cache
def _compiled():
    try:
        import numba
    except ImportError:
        logger.info("numba is not installed: the numpy assembly is used")
        return None
    import time
    from types import SimpleNamespace

    logger.info("loading the compiled kernels (numba %s); the first run after installing "
                "compiles them, ~10 s", numba.__version__)
    t0 = time.perf_counter()
    jit = numba.njit(cache=True, fastmath=False, nogil=True)
    # the helpers are called from other kernels, which numba compiles against these globals
    global _linear_section, _solve3, block_solve

    def plain(f):  # the Python function, also when a previous call compiled it already
        return getattr(f, "py_func", f)

    _linear_section = jit(plain(_linear_section))
    _solve3 = jit(plain(_solve3))
    block_solve = jit(plain(block_solve))
    ns = SimpleNamespace(assemble=jit(assemble), snow_torque=jit(snow_torque),
                         line_reaction=jit(line_reaction), block_lu=jit(block_lu),
                         block_solve=block_solve, newton_step=jit(newton_step),
                         fit_circle=jit(fit_circle))
    try:
        _smoke_test(ns)
    except Exception as exc:  # a numba that cannot compile them: the numpy code still works
        logger.warning("the compiled kernels failed to build (%s: %s); using the numpy code",
                       type(exc).__name__, exc)
        return None
    logger.info("compiled kernels ready in %.2f s", time.perf_counter() - t0)
    return ns


def _smoke_test(ns) -> None:
    """Compile (or load from the cache) every kernel with the argument types the solver
    uses, on a two-element problem, and check a few values."""
    ne, nodes = 2, np.array([-0.5, 0.0, 0.5])
    n = 4 * nodes.size
    rng = np.random.default_rng(0)
    u = 1e-3 * rng.standard_normal(n)
    N = np.ascontiguousarray(rng.random((ne, NG, 4)))
    sec = [np.full((ne, NG), v) for v in (0.1, 0.0, 0.03, -100.0, 1.0, 10.0)]
    wg, camber, half_width, skier_force, force_shape, rho_g = sec
    K = np.broadcast_to(np.eye(4) * 1e3, (ne, 4, 4)).copy()
    R, abT = np.empty(n), np.empty((n, 2 * KL + KU + 1))
    ns.assemble(u, nodes, 1, 1.0, 1e7, math.inf, N, wg, camber, half_width, skier_force,
                force_shape, rho_g, K, K, R, abT)
    ns.snow_torque(u, 1e7, 1e-3, N, wg, camber, half_width)
    out = np.empty((7, 3))
    ns.line_reaction(1e7, math.inf, np.array([-0.01, 0.0, 0.01]), np.zeros(3), np.full(3, 0.03),
                     out)
    if abs(out[0, 0] - 1e7 * 0.01 * 0.06) > 1e-6:  # flat section, 1 cm deep: k e 2w
        raise ArithmeticError("line_reaction gives a wrong flat-section force")
    lu = np.empty((n // 4, 3, 4, 4))
    eye = np.zeros((n, 2 * KL + KU + 1))
    eye[:, KL + KU] = 2.0
    if not ns.block_lu(eye, lu, 1e8):
        raise ArithmeticError("block_lu refused the identity")
    du, z2 = np.empty(n), np.empty(n)
    ns.newton_step(lu, u, u, z2, True, 2, 0.0, np.ones(n), 1.0, du)
    if not np.allclose(z2, 0.5 * u):
        raise ArithmeticError("block_solve does not invert 2 I")
    th = np.linspace(0.0, 1.0, 7)
    xc, yc, r = ns.fit_circle(2.0 * np.cos(th), 2.0 * np.sin(th), 20)
    if abs(r - 2.0) > 1e-9:
        raise ArithmeticError("fit_circle misses a circle of radius 2")
