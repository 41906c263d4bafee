"""The semismooth Newton method of the groove law (issue 15, :func:`skicarve.analyses.groove.solve_groove`).

The floor of a point is recomputed at every iterate (:func:`suffix_argmax`) and the
Jacobian carries its argmax dependence: the banded local Jacobian (floor frozen) plus
the couplings of each point to the point ahead that attains its floor, the near ones
in a wider band and the far ones (the deepest points of the tracks) as a low-rank term
that the Woodbury identity handles (:class:`_Woodbury`). :class:`GrooveNewton` is the
problem for the project's damped Newton; with numba its pieces are the compiled kernels
of :mod:`skicarve.solvers._kernels.groove`, without them the same in numpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model.groove import (
    NO_FLOOR,
    GrooveSnow,
    section_penetrations,
    straight_running,
    track_centre,
    track_layout,
)
from ..solvers._sparse import dgbtrf, dgbtrs
from ..solvers.backend import groove_kernels, kernels
from ..solvers.fem import MAX_GROWTH, NG, ROUNDOFF_STEP, NewtonResult
from ..solvers.newton import MX_SCALE, PHI_GUARD, damped_newton
from .groove_compiled import SINGULAR, WorkSpace, shared_work, solve_compiled
from .groove_laws import FloorPoints, GaussFloorSnow, floor_points


def suffix_argmax(e_tracks: np.ndarray):
    """Floor and its argmax: ``g[i, j] = max_{k > i} e[k, j]`` and the k attaining it
    (the nearest one on ties; -1 where no section is ahead)."""
    n, m = e_tracks.shape
    r = e_tracks[::-1]
    M = np.maximum.accumulate(r, axis=0)
    idx = np.where(r >= M, np.arange(n)[:, None], 0)
    idx = np.maximum.accumulate(idx, axis=0)
    suf_val, suf_idx = M[::-1], (n - 1 - idx)[::-1]
    g = np.full_like(e_tracks, NO_FLOOR)
    kk = np.full(e_tracks.shape, -1, dtype=np.int64)
    g[:-1], kk[:-1] = suf_val[1:], suf_idx[1:]
    return g, kk


#: Local dofs (h, h' of both nodes) of an element's Hermite functions; φ: + 2.
_H_OFF = np.array([0, 1, 4, 5])
#: The wide band of the Newton matrix (as :mod:`skicarve.solvers._kernels.groove`): the
#: local Jacobian and the couplings of a point to the points at most D_NEAR elements ahead.
D_NEAR = 3
WKL, WKU = 7, 4 * D_NEAR + 7


def band_to_wide(ab) -> np.ndarray:
    """The FE band in LAPACK storage ``ab[KL + KU + i - j, j] = J[i, j]`` as the wide band
    ``W[i, WKL + j - i] = J[i, j]`` (n, WKL + WKU + 1)."""
    from ..solvers.fem import KL, KU

    n = ab.shape[1]
    W = np.zeros((n, WKL + WKU + 1))
    d, j = np.meshgrid(np.arange(ab.shape[0]), np.arange(n), indexing="ij")
    i = j + d - (KL + KU)
    ok = (i >= 0) & (i < n) & (j - i >= -WKL) & (j - i <= WKU)
    W[i[ok], WKL + j[ok] - i[ok]] = ab[d[ok], j[ok]]
    return W


def coupling_numpy(kk, A, B, t, w, s, sigma, mesh, W, pts: FloorPoints, wc: float = 0.0):
    """The non-local part of the Jacobian (numpy; as the compiled
    :func:`skicarve.solvers._kernels.groove.groove_coupling`): the couplings to points at
    most :data:`D_NEAR` elements ahead are added to the wide band ``W``; the others are
    returned as ``U Vᵀ``, ``(U, v_idx, v_val)``: column ``2c`` of U multiplies the row
    ``N_h(q_c)`` of the c-th distinct far point ``q_c``, column ``2c + 1`` the row
    ``N_φ(q_c)``; V by the dofs and values of those rows' nonzeros (2K, 4).

    The floor on track j under Gauss point i is the penetration of the floor point
    ``q = kk[i, j]`` ahead (a row of ``pts``; ``t``, ``w`` at those points) that attains
    the maximum, ``e_q(s_j) = -a_q + σ t_q (y_q -
    s_j)`` (``y_q`` the centre of its section on the tracks,
    :func:`~skicarve.model.groove.track_centre`), so ``∂g_ij/∂u = -N_h(q) + λ N_φ(q)``
    with ``λ = σ (y_q - s_j)(1 + t_q²)``;
    R has ``-∫ f N_h - ∫ m N_φ``, whence ``∂R/∂u += w_i N(i) (A_ij, B_ij) ⊗ (N_h(q) -
    λ N_φ(q))``. Only pairs with a nonzero floor derivative (points on the unloading
    branch) contribute, and tracks beyond the section at q (a constant floor) do not.
    """
    ng = mesh.n_gauss
    i, j = np.nonzero((kk >= 0) & ((A != 0.0) | (B != 0.0)))
    q = kk[i, j]
    yc = track_centre(w[q], wc)
    lim = (yc + w[q]) * (1 + 1e-12)
    keep = (s[j] <= lim) & (s[j] >= (yc - w[q]) - 1e-12 * lim)
    i, j, q, yc = i[keep], j[keep], q[keep], yc[keep]
    av, bv = A[i, j], B[i, j]
    lev = sigma * (yc - s[j]) * (1.0 + t[q] ** 2)
    el, gi = np.divmod(i, ng)
    eq = pts.el[q]
    val = mesh.wg[el, gi][:, None] * mesh.N[el, gi]  # (P, 4): test functions at i
    rows = 4 * el[:, None] + _H_OFF[None, :]
    near = eq - el <= D_NEAR
    # near pairs into the band: rows (P, 4, 1) x columns (P, 1, 4)
    nq = pts.N[q][near][:, None, :]
    r_, v_ = rows[near][:, :, None], val[near][:, :, None]
    c_ = 4 * eq[near][:, None, None] + _H_OFF[None, None, :]
    for dr, dc, coef in ((0, 0, av), (2, 0, bv), (0, 2, -av * lev), (2, 2, -bv * lev)):
        rr = np.broadcast_to(r_ + dr, (r_.shape[0], 4, 4))
        cc = np.broadcast_to(c_ + dc, rr.shape)
        np.add.at(W, (rr, WKL + cc - rr), v_ * coef[near][:, None, None] * nq)
    far = ~near
    uq, c = np.unique(q[far], return_inverse=True)
    U = np.zeros((W.shape[0], 2 * uq.size))
    idx = pts.dofs[uq]
    v_idx = np.stack([idx, idx + 2], 1).reshape(-1, 4)
    v_val = np.repeat(pts.N[uq], 2, axis=0)
    rows, val, cols = rows[far], val[far], 2 * c[:, None]
    for r_add, coef in ((0, av[far]), (2, bv[far])):
        np.add.at(U, (rows + r_add, np.broadcast_to(cols, rows.shape)), val * coef[:, None])
        lv = (coef * lev[far])[:, None]
        np.add.at(U, (rows + r_add, np.broadcast_to(cols + 1, rows.shape)), -val * lv)
    return U, v_idx, v_val


def _wide_to_lapack(W):
    """The wide band as LAPACK ``dgbtrf`` storage (2 WKL + WKU + 1, n)."""
    n = W.shape[0]
    ab = np.zeros((2 * WKL + WKU + 1, n))
    i, o = np.meshgrid(np.arange(n), np.arange(W.shape[1]), indexing="ij")
    j = i + o - WKL
    ok = (j >= 0) & (j < n)
    ab[WKL + WKU + i[ok] - j[ok], j[ok]] = W[i[ok], o[ok]]
    return ab


@dataclass
class _Evaluation:
    """Residual and Jacobian pieces of the groove law at one point (see :class:`GrooveNewton`)."""

    F: np.ndarray  #: residual, with the edging row φ(0) - φ0 when Mx is solved for
    W: np.ndarray  #: the wide band (n, WKL + WKU + 1), W[i, WKL + j - i] = J[i, j] ...
    U: np.ndarray  #: ... plus U Vᵀ (n, r) ...
    v_idx: np.ndarray  #: ... with V by the dofs (r, 4) ...
    v_val: np.ndarray  #: ... and the values of its columns' nonzeros


class _Woodbury:
    """``J = B + U Vᵀ`` (wide band plus low rank) factorised: the band by the compiled LU
    without pivoting (or LAPACK ``dgbtrf`` when that is refused, or without numba), and
    the Woodbury identity ``J⁻¹ b = y - Z (I + Vᵀ Z)⁻¹ Vᵀ y`` with ``y = B⁻¹ b``, ``Z =
    B⁻¹ U``; ``extra`` (∂R/∂Mx) is solved once, for the bordered elimination of Mx."""

    def __init__(self, ev: _Evaluation, gk, extra=None):
        self.gk = None
        self.ok = True
        self.v_idx, self.v_val = ev.v_idx, ev.v_val
        r = ev.U.shape[1]
        self.Z, self.Sinv, self.extra = np.zeros((ev.W.shape[0], 0)), np.zeros((0, 0)), None
        if gk is not None and self._compiled(ev, gk, extra, MAX_GROWTH):
            return
        self.lu, self.piv, info = dgbtrf(_wide_to_lapack(ev.W), WKL, WKU, overwrite_ab=1)
        self.ok = info == 0
        if not self.ok:
            return
        X = self._band(ev.U if extra is None else np.column_stack([ev.U, extra]))
        if r:
            self.Z = X[:, :r]
            with np.errstate(all="ignore"):
                try:
                    self.Sinv = np.linalg.inv(np.eye(r) + self._vt(self.Z))
                except np.linalg.LinAlgError:
                    self.ok = False
            self.ok = self.ok and bool(np.all(np.isfinite(self.Sinv)))
        if extra is not None:
            self.extra = self._correct(X[:, r])
        self.ok = self.ok and bool(np.all(np.isfinite(X)))

    def _compiled(self, ev: _Evaluation, gk, extra, max_growth) -> bool:
        """The set-up by the compiled kernel (:func:`~skicarve.solvers._kernels.groove.woodbury_factor`);
        False when its LU without pivoting is refused (LAPACK then takes over)."""
        n, r = ev.W.shape[0], ev.U.shape[1]
        Wf, Z, Sinv, xe = ev.W.copy(), np.empty((n, r)), np.empty((r, r)), np.empty(n)
        last = np.empty(n, np.int64)
        has = extra is not None
        rhs = np.ascontiguousarray(extra, float) if has else xe
        code = gk.woodbury_factor(Wf, ev.U, rhs, has, ev.v_idx, ev.v_val, max_growth, last, Z, Sinv, xe)
        if code == 1:
            return False
        self.gk, self.lu, self.last, self.Z, self.Sinv = gk, Wf, last, Z, Sinv
        self.extra = xe if has else None
        self.ok = code == 0
        return True

    def _band(self, b):
        """B⁻¹ b for b (n, r)."""
        if self.gk is not None:
            X = np.empty_like(b)
            self.gk.wide_solve_many(self.lu, self.last, np.ascontiguousarray(b), X)
            return X
        return dgbtrs(self.lu, WKL, WKU, b, self.piv)[0]

    def _vt(self, X):
        """Vᵀ X for X (n,) or (n, r)."""
        return np.einsum("ca,ca...->c...", self.v_val, X[self.v_idx])

    def _correct(self, y):
        return y - self.Z @ (self.Sinv @ self._vt(y)) if self.Z.shape[1] else y

    def solve(self, b):
        """J⁻¹ b."""
        return self._correct(self._band(b[:, None])[:, 0])

    def step(self, R, r_phi, i_phi0, inv_scale, free):
        """``(dx, ‖dx‖, max |Δφ|)`` of the Newton correction (with the bordered elimination
        of Mx of :class:`skicarve.solvers.fem._Factor` when ``free``)."""
        n = R.size
        dx = np.empty(n + 1 if free else n)
        if self.gk is not None:
            z2 = self.extra if free else R
            nrm, dphi = self.gk.groove_step(
                self.lu, self.last, self.Z, self.Sinv, self.v_idx, self.v_val, R, z2, i_phi0, r_phi,
                inv_scale, MX_SCALE, free, dx,
            )  # fmt: skip
            return dx, nrm, dphi
        z1 = self.solve(-R)
        if free:
            cz = self.extra[i_phi0]
            if cz == 0.0:
                return np.full(n + 1, np.nan), math.inf, math.inf
            dx[n] = dMx = (z1[i_phi0] + r_phi) / cz
            dx[:n] = z1 - self.extra * dMx
        else:
            dx[:] = z1
        nrm = float(np.max(np.abs(dx[:n] * inv_scale)))
        if free:
            nrm = max(nrm, abs(dx[n]) / MX_SCALE)
        if not math.isfinite(nrm):
            return dx, math.inf, math.inf
        return dx, nrm, float(np.max(np.abs(dx[2:n:4])))


class GrooveNewton:
    """The groove law's FE problem as a :class:`~skicarve.solvers.newton.NewtonSystem`
    for :func:`~skicarve.solvers.newton.damped_newton` (semismooth Newton: floor
    recomputed at every iterate, Jacobian with the argmax dependence of the floor).

    The residual is the FE residual of :mod:`skicarve.solvers.fem` (plain Gauss rule)
    with the floor of the iterate itself; the Jacobian is the banded local Jacobian
    (floor frozen) ``B`` plus the non-local ``∂R/∂g · ∂g/∂u = U Vᵀ``
    (:func:`coupling_numpy`): the floor of a point moves with the point ahead that
    attains it. Those few points (the deepest of every track, where the afterbody's
    floor comes from) make ``U Vᵀ`` of low rank, so ``J`` is factorised as the band plus
    the Woodbury identity (:class:`_Woodbury`); with φ(0) given, the edging moment is
    eliminated as in :class:`skicarve.solvers.fem._Factor`. With the compiled kernels
    (``backend``) the floor, the residual, the band and U come from
    :mod:`skicarve.solvers._kernels.groove`, else from the numpy code; both agree to
    round-off.
    """

    growth = 4.0
    simplified_test = True
    #: the predicted last chord step of :func:`~skicarve.solvers.newton.damped_newton`
    #: (both loops): one factorisation and the last evaluation's Jacobian fewer where a
    #: solve converges
    chord_test = True
    bad_start = "non-finite residual or Jacobian"

    def __init__(self, disc, snow: GrooveSnow, *, Fz, My, Mx, phi0, sigma, backend="auto", points=None):
        self.roundoff_step = ROUNDOFF_STEP
        self.disc, self.snow = disc, snow
        self.kw = dict(Fz=Fz, My=My, Mx=Mx, phi0=phi0)
        self.Mx_given, self.phi0 = Mx, phi0
        self.sec = disc.sections
        self.mesh = self.sec.mesh
        #: the tracks and their centre: from the loaded edge in a carve, lines of constant
        #: y in schuss (:func:`~skicarve.model.groove.track_layout`)
        self.s, self.wc = track_layout(
            float(disc.arrays.half_width.max()), snow.n_tracks, straight_running(phi0, Mx)
        )
        self.sigma = sigma
        self.n = self.mesh.n_dofs
        self.i_phi0 = 4 * self.mesh.zero_node + 2
        #: the points of the floor's maximum (Gauss points and geometry stations)
        self.pts = floor_points(disc) if points is None else points
        self.w = self.pts.half_width
        self.inv_scale = self.sec._c["inv_scale"]
        self.free = Mx is None
        self.dR_dMx = self.sec._c["dR_dMx"]
        self.kern = kernels(backend)
        self.gk = groove_kernels(self.kern) if self.mesh.n_gauss == NG else None
        self._skier_force = -Fz * self.sec.force_shape - My * self.sec.moment_shape
        #: the evaluations, factorisations and Newton steps made (both loops; load-free
        #: counts of the cost), and the evaluations among them of the residual alone
        #: (without the Jacobian: the chord test's)
        self.evaluations = self.factorisations = self.steps = self.residuals = 0

    def set_loads(self, Fz: float, phi0: float) -> None:
        """Change the skier's force Fz [N] and the edging φ(0) [rad] of the problem (a
        carved turn's coupled solve, :mod:`~skicarve.analyses.turn_groove`, moves them with
        the radius); the tracks and the loaded side stay those of the construction."""
        self.kw["Fz"], self.kw["phi0"], self.phi0 = Fz, phi0, phi0
        self._skier_force = -Fz * self.sec.force_shape - self.kw["My"] * self.sec.moment_shape

    # ---- floor, residual and Jacobian
    def floor_of(self, u):
        """Floor at the Gauss points (n_gauss_points, n_tracks), its argmax (rows of
        :attr:`pts`) and tan φ at the floor points :attr:`pts`."""
        a, t = self.pts.fields(u)
        g, kk = suffix_argmax(section_penetrations(a, t, self.w, self.sigma, self.s, self.wc))
        return g[self.pts.gauss], kk[self.pts.gauss], t

    def _split(self, x):
        return (x[: self.n], float(x[self.n])) if self.free else (x, float(self.Mx_given))

    def assemble(self, u, Mx, jacobian=True):
        """``(F, ev, status)`` at ``(u, Mx)``: the residual (with the edging row when Mx is
        solved for) and, with ``jacobian``, the :class:`_Evaluation` (else None)."""
        if self.gk is not None:
            F, parts, status = self._assemble_compiled(u, Mx, jacobian)
        else:
            R, parts, status = self._assemble_numpy(u, Mx, jacobian)
            F = np.append(R, 0.0) if self.free else R
        if self.free:
            F[self.n] = u[self.i_phi0] - self.phi0
        return F, None if parts is None else _Evaluation(F, *parts), status

    def _assemble_numpy(self, u, Mx, jacobian):
        g, kk, t = self.floor_of(u)
        law = GaussFloorSnow(
            self.snow, self.s, self.sigma, g, self.mesh.xg.shape, floor_derivative=jacobian, wc=self.wc
        )
        prob = self.disc.problem(law, **self.kw, backend="numpy")
        R, ab, status = prob.assemble_checked(u, Mx, jacobian)
        if not jacobian or not math.isfinite(status):
            return R, None, status
        fr = law.last
        W = band_to_wide(ab)
        U, v_idx, v_val = coupling_numpy(
            kk, fr.df_dg, fr.dm_dg, t, self.w, self.s, self.sigma, self.mesh, W, self.pts, self.wc
        )
        return R, (W, U, v_idx, v_val), status

    def _assemble_compiled(self, u, Mx, jacobian):
        gk, sec, m, pts = self.gk, self.sec, self.mesh, self.pts
        c = sec._c
        ws = self._work_space()
        at, tt, e, G, KK, far_i, far_q, far_v = ws.arrays
        ws.m_floor = gk.groove_floor(
            u, pts.el, pts.N, pts.camber, self.w, self.sigma, self.wc, self.s, at, tt, e, G, KK, ws.m_floor
        )
        F = np.empty(self.n + 1 if self.free else self.n)  # R, then the edging row (assemble)
        R = F[: self.n]
        W = np.empty((self.n, WKL + WKU + 1) if jacobian else (1, 1))
        status, nfar = gk.groove_assemble(
            u, m.nodes, c["i0"], float(Mx), self.snow.k, self.snow.ku, self.sigma, self.wc, self.s,
            m.N, m.wg, sec.camber, sec.half_width, self._skier_force, sec.force_shape, c["rho_g"],
            c["Kh"], c["Kp"], R, W, G, KK, tt, pts.gauss, pts.el, pts.N, self.w, jacobian, far_i, far_q,
            far_v,
        )  # fmt: skip
        if not jacobian or not math.isfinite(status):
            return F, None, status
        U, v_idx, v_val = gk.far_coupling(far_i, far_q, far_v, nfar, pts.el, pts.N, m.N, m.wg, self.n)
        return F, (W, U, v_idx, v_val), status

    def _work_space(self) -> WorkSpace:
        """The kernels' work space: the calling thread's for this shape
        (:func:`~.groove_compiled.shared_work`), looked up at every use, not kept, so that
        a problem solved on one thread and then on another (the pool of
        :func:`~skicarve.analyses.groove.checked_out`) writes into the second thread's."""
        return shared_work(self.w.size, self.s.size, self.pts.gauss.size)

    def jacobian(self, u, Mx):
        """The full Jacobian ``∂F/∂(u, Mx)`` as a dense matrix (for tests and checks)."""
        _, ev, _ = self.assemble(u, Mx)
        n = self.n
        i, o = np.nonzero(ev.W)
        J = np.zeros((n, n))
        J[i, i + o - WKL] = ev.W[i, o]
        r = ev.U.shape[1]
        V = np.zeros((n, r))
        np.add.at(V, (ev.v_idx, np.arange(r)[:, None]), ev.v_val)
        J += ev.U @ V.T
        if not self.free:
            return J
        out = np.zeros((n + 1, n + 1))
        out[:n, :n] = J
        out[:n, n] = self.dR_dMx
        out[n, self.i_phi0] = 1.0
        return out

    # ---- the NewtonSystem protocol
    def evaluate(self, x, trial, jacobian=True):
        """An :class:`_Evaluation` (without ``jacobian``, of the residual alone: its band
        and U empty), or None when F is not finite or, on a trial, when |φ| reaches
        :data:`~skicarve.solvers.newton.PHI_GUARD`."""
        self.evaluations += 1
        self.residuals += not jacobian  # (counted as the compiled loop counts: guard or not)
        F, ev, status = self.assemble(*self._split(x), jacobian)
        if not (status < PHI_GUARD if trial else math.isfinite(status)):
            return None
        if ev is None:
            empty = np.empty((0, 4), np.int64)
            return _Evaluation(F, np.empty((0, WKL + WKU + 1)), np.empty((self.n, 0)), empty, empty * 0.0)
        return ev

    def factorise(self, ev: _Evaluation):
        if ev.W.shape[0] != self.n:
            raise ValueError("an evaluation of the residual alone cannot be factorised")
        fac = _Woodbury(ev, self.gk, self.dR_dMx if self.free else None)
        self.factorisations += 1
        if not fac.ok:
            return None, SINGULAR
        return fac, None

    def step(self, fac: _Woodbury, ev: _Evaluation, x):
        self.steps += 1
        n = self.n
        r_phi = float(ev.F[n]) if self.free else 0.0
        return fac.step(ev.F[:n], r_phi, self.i_phi0, self.inv_scale, self.free)

    def norm(self, v):
        r = float(np.max(np.abs(v[: self.n] * self.inv_scale)))
        if self.free:
            r = max(r, abs(v[self.n]) / MX_SCALE)
        return r if math.isfinite(r) else math.inf

    def solve(self, u0, Mx0, *, tol, max_iter=60, lambda_min=1e-4) -> NewtonResult:
        """Damped Newton (:func:`~skicarve.solvers.newton.damped_newton`) from ``(u0, Mx0)``:
        with the compiled kernels in one compiled call
        (:func:`~skicarve.solvers._kernels.groove_loop.groove_newton`, the same iterates),
        else, or where that call cannot go (its LU without pivoting refused a Jacobian; a
        subclass or a wrapper that replaces one of the methods the loop calls), by the
        Python loop."""
        if self._loop_ok():
            res = solve_compiled(self, np.array(u0, float), float(Mx0), tol, max_iter, lambda_min)
            if res is not None:
                return res
        x0 = np.append(np.asarray(u0, float), float(Mx0)) if self.free else np.array(u0, float)
        out = damped_newton(self, x0, tol=tol, max_iter=max_iter, lambda_min=lambda_min)
        u, Mx = self._split(out.x)
        return NewtonResult(u, Mx, out.converged, out.message, out.iterations, out.damping, out.norms, False)

    def _loop_ok(self) -> bool:
        """Whether the compiled loop computes what the Python loop would: the kernels, and
        this class's own residual and Newton system (not a subclass's or a wrapper's, on
        the class or on this instance), with the simplified-correction test the loop
        always applies."""
        own = all(getattr(type(self), k) is f and k not in vars(self) for k, f in _OWN_METHODS.items())
        return self.gk is not None and own and self.simplified_test is True


#: The methods of the NewtonSystem protocol (and the residual) that the compiled loop
#: stands in for: a class or a wrapper that replaces one of them gets the Python loop.
_OWN_METHODS = {k: GrooveNewton.__dict__[k] for k in ("assemble", "evaluate", "factorise", "step", "norm")}


class GrooveLimitNewton(GrooveNewton):
    """The no-spring-back limit (``k_u = inf``) as a :class:`GrooveNewton` problem.

    The residual is the limit law's, ``p = k e`` where the penetration reaches the floor
    (``e >= g``) and 0 below it, integrated exactly across the width as the finite law is
    (the crossing of each section's line with the floor splits its pieces). Its section
    resultants are continuous in the dofs, but the pressure jumps by ``k g`` at the
    crossing, so their derivatives have a boundary term the smooth law's have not; the
    Jacobian used is that of the finite law at the stiff ``jacobian_snow`` (k_u = 1e6 k),
    whose unloading window of width ``g k/k_u`` carries that jump's stiffness. So this
    is an inexact Newton method: it converges to the limit law's solution (the residual
    is exact), linearly, at the rate of the Jacobian's mismatch (Dembo, Eisenstat &
    Steihaug 1982, SIAM J. Numer. Anal. 19, 400-408).
    """

    #: (not tried on this inexact Newton method: its tail contracts at the Jacobian's
    #: mismatch, not as Newton's Lipschitz model predicts)
    chord_test = False

    def __init__(self, disc, snow: GrooveSnow, jacobian_snow: GrooveSnow, **kw):
        super().__init__(disc, snow, **kw)
        self._stiff = GrooveNewton(disc, jacobian_snow, **kw)

    def assemble(self, u, Mx, jacobian=True):
        F, _, status = super().assemble(u, Mx, jacobian=False)
        if not jacobian or not math.isfinite(status):
            return F, None, status
        _, ev, status_j = self._stiff.assemble(u, Mx, True)
        if ev is None:
            return F, None, status_j
        ev.F = F
        return F, ev, status
