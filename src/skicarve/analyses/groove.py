"""The equilibrium on the groove law: semismooth Newton, or an outer fixed point.

:class:`skicarve.model.groove.GrooveSnow` makes the snow under a station remember
the deepest penetration of the stations ahead on the same track, the *floor*
``g(x, s)`` (the formulation is in :mod:`skicarve.model.groove`).
:func:`solve_groove` starts from the equilibrium on the linear law with the same k
(or a warm start) and then either

* ``scheme="newton"`` (default): :class:`GrooveNewton`, damped Newton on the full
  law with the argmax dependence of the floor in the Jacobian (sparse LU); it
  takes 10–30 iterations on the built-in skis, the last ones quadratic; or
* ``scheme="fixed-point"``: iterate ``u^{n+1}`` = the FE equilibrium (the existing
  damped Newton, banded) of the local law ``p(e; g^n)`` with ``g^n`` the floor of
  ``u^n``, until the positive part of the floor changes by less than
  ``floor_tol`` (1e-9 m). It converges linearly (0.85–0.95 per step).

:class:`GrooveInfo` records the iterations and the step norms or floor changes.

Along x the floor of a point is the maximum over the FE Gauss points strictly
ahead of it; the post-processing (pressure field, edge pressure, yield check,
global balance) evaluates the same floor at its own points
(:class:`PostGrooveSnow`), so that the pressure it reports is the one the solver
balanced. The numba kernels of :mod:`skicarve.solvers._kernels` cover only the built-in
local laws; the groove law runs on the numpy path.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np

from ..model.groove import (
    NO_FLOOR,
    FloorReaction,
    GrooveSnow,
    floor_line_reaction,
    groove_pressure,
    section_penetrations,
    track_grid,
)
from ..model.snow import LinearSnow, LineReaction, SnowLaw
from ..solvers.fem import NewtonResult, solve_newton

logger = logging.getLogger(__name__)

#: Largest change [m] of the positive part of the floor at which the outer iteration stops.
FLOOR_TOL = 1e-9
#: Most outer iterations.
MAX_OUTER = 60


@dataclass
class GrooveInfo:
    """Convergence record of the outer iteration of :func:`solve_groove`."""

    outer_iterations: int = 0
    newton_iterations: list[int] = field(default_factory=list)
    floor_changes: list[float] = field(default_factory=list)  #: max |Δ g⁺| per step [m]
    converged: bool = False


class _FloorTable:
    """The floor of a solved state as a function of x: the maximum over the FE Gauss
    points strictly ahead (``rev[i]`` = max over Gauss points ``>= i``)."""

    def __init__(self, xg: np.ndarray, e_tracks: np.ndarray):
        self.xg = xg
        rev = np.maximum.accumulate(e_tracks[::-1], axis=0)[::-1]
        self.rev = np.vstack([rev, np.full((1, rev.shape[1]), NO_FLOOR)])

    def at(self, x) -> np.ndarray:
        """Floor [m] at the points x on every track, shape (len(x), n_tracks)."""
        i = np.searchsorted(self.xg, np.asarray(x, float), side="right")
        return self.rev[i]


def _sides(sections, u, i0):
    """a, t, w at the Gauss points (flattened, sorted by x) and the loaded-edge side."""
    h, phi = sections.fields_at_gauss(u)
    a = (h + sections.camber).ravel()
    t = np.tan(phi).ravel()
    sigma = 1.0 if u[4 * i0 + 2] >= 0.0 else -1.0
    return a, t, sections.half_width.ravel(), sigma


def floor_table(sections, snow: GrooveSnow, s: np.ndarray, u, i0) -> tuple[_FloorTable, float]:
    """The :class:`_FloorTable` of the dofs ``u`` and the side of the loaded edge."""
    a, t, w, sigma = _sides(sections, u, i0)
    return _FloorTable(sections.mesh.xg.ravel(), section_penetrations(a, t, w, sigma, s)), sigma


class GaussFloorSnow(SnowLaw):
    """The groove law with a frozen floor at the FE Gauss points (a local law).

    What the FE Newton solves in one outer step; ``line_reaction`` expects arrays of
    the mesh's Gauss-point shape.
    """

    yield_pressure = None

    def __init__(self, snow: GrooveSnow, s, sigma, floor, shape, floor_derivative=False):
        self.k = snow.k
        self.ku = snow.unloading_stiffness
        self.s, self.sigma, self.floor, self.shape = s, sigma, floor, shape
        self.floor_derivative = floor_derivative
        self.last: FloorReaction | None = None

    def pressure(self, penetration):  # pragma: no cover - not used by the FE assembly
        raise NotImplementedError("GaussFloorSnow is an FE assembly law")

    def line_reaction(self, a, t, w) -> LineReaction:
        a = np.asarray(a, float)
        if a.shape != self.shape:
            raise ValueError(f"GaussFloorSnow: expected arrays of shape {self.shape}, got {a.shape}")
        t = np.broadcast_to(np.asarray(t, float), a.shape)
        w = np.broadcast_to(np.asarray(w, float), a.shape)
        fr = floor_line_reaction(
            self.k,
            self.ku,
            a.ravel(),
            t.ravel(),
            w.ravel(),
            self.sigma,
            self.s,
            self.floor,
            floor_derivative=self.floor_derivative,
        )
        self.last = fr
        return LineReaction(*(np.reshape(v, self.shape) for v in fr.reaction))


class PostGrooveSnow(SnowLaw):
    """The converged groove law at the post-processing points of a discretisation.

    :func:`skicarve.analyses.postprocess.postprocess` evaluates the law on four sets
    of points, which this law tells apart by the shape of its arguments: all post
    points (grid x then post Gauss points) for the line reaction and the largest
    pressure, the post Gauss points for the yielded width, the grid x for the loaded
    edge's pressure, and the (grid x, width) field. Any other shape is fresh snow.
    """

    def __init__(self, snow: GrooveSnow, disc, table: _FloorTable, sigma: float, s, info):
        self.law = snow
        self.k = snow.k
        self.ku = snow.unloading_stiffness
        self.yield_pressure = snow.yield_pressure
        self.info = info
        self.s, self.sigma = s, sigma
        x = np.asarray(disc.x)
        self.nx = x.size
        x_all = np.concatenate([x, disc.post.xg.ravel()])
        self.n_all = x_all.size
        self.floor_all = table.at(x_all)
        self.w_grid = np.asarray(disc.sec_x["half_width"])
        self._cache: dict = {}

    def _reaction(self, a, t, w, level=None) -> FloorReaction:
        a = np.asarray(a, float)
        floor = self.floor_all if a.size == self.n_all else self.floor_all[self.nx :]
        return floor_line_reaction(
            self.k, self.ku, a, np.asarray(t, float), np.asarray(w, float), self.sigma, self.s, floor, level
        )

    def line_reaction(self, a, t, w) -> LineReaction:
        if np.shape(a) not in ((self.n_all,), (self.n_all - self.nx,)):
            return LinearSnow(self.k).line_reaction(a, t, w)
        return self._reaction(a, t, w).reaction

    def max_pressure_section(self, a, t, w):
        if np.shape(a) not in ((self.n_all,), (self.n_all - self.nx,)):
            return super().max_pressure_section(a, t, w)
        return self._reaction(a, t, w).p_max

    def yield_width(self, a, t, w):
        if self.yield_pressure is None:
            return super().yield_width(a, t, w)
        return self._reaction(a, t, w, self.yield_pressure).width_above

    def _floor_for(self, e):
        """The floor under the penetrations e (edge on the grid, or the width field)."""
        if e.shape == (self.nx,):
            return self.floor_all[: self.nx, 0]
        if e.ndim == 2 and e.shape[0] == self.nx:
            n = e.shape[1]
            y = self.w_grid[:, None] * np.linspace(-1.0, 1.0, n)[None, :]
            s_pts = self.sigma * y + self.w_grid[:, None]
            G = self.floor_all[: self.nx]
            j = np.clip(np.searchsorted(self.s, s_pts, side="right") - 1, 0, self.s.size - 2)
            lam = (s_pts - self.s[j]) / (self.s[j + 1] - self.s[j])
            rows = np.arange(self.nx)[:, None]
            return G[rows, j] + lam * (G[rows, j + 1] - G[rows, j])
        return None

    def pressure(self, penetration):
        e = np.asarray(penetration, float)
        g = self._floor_for(e)
        if g is None:
            return self.k * np.maximum(e, 0.0)
        return groove_pressure(self.k, self.ku, e, g)

    def elastic_pressure(self, penetration):
        # the pressure the snow carries; the deepest point of a ski (a scalar here) is on
        # the loading branch, where it is k e
        return self.pressure(penetration)


def _floor_change(g_new, g_old) -> float:
    return float(np.max(np.abs(np.maximum(g_new, 0.0) - np.maximum(g_old, 0.0))))


#: How the groove law is solved: the semismooth Newton method on the full law
#: (default), or the outer fixed point on the floor (for comparison: it converges, but
#: linearly with a rate of 0.85-0.95 per outer step on the built-in skis).
SCHEMES = ("newton", "fixed-point")


def loaded_side(phi0, Mx) -> float:
    """sigma of the loaded edge ``y = -sigma w``: the sign of the edging (+1 in schuss)."""
    v = phi0 if phi0 is not None else Mx
    return -1.0 if v is not None and v < 0.0 else 1.0


def solve_groove(
    disc,
    snow: GrooveSnow,
    *,
    Fz,
    My,
    Mx,
    phi0,
    warm_u,
    warm_Mx,
    tol,
    max_iter,
    solve_linear,
    scheme: str = "newton",
    floor_tol: float = FLOOR_TOL,
    max_outer: int = MAX_OUTER,
):
    """The equilibrium on the groove law (module docstring).

    ``solve_linear()`` gives the FE solution of the linear law with the same k (a
    :class:`NewtonResult`, with the fall-backs of the FE solve), the start unless
    ``warm_u, warm_Mx`` are given. Returns ``(NewtonResult, PostGrooveSnow)``.
    """
    sections = disc.sections
    s = track_grid(float(np.max(disc.arrays.half_width)), snow.n_tracks)
    sigma = loaded_side(phi0, Mx)
    info = GrooveInfo()
    if warm_u is None:
        res = solve_linear()
        info.newton_iterations.append(res.iterations)
        if not res.converged:
            return res, _post(snow, disc, res.u, sigma, s, info)
        u, M = res.u, res.Mx
    else:
        u, M = np.array(warm_u, float), float(warm_Mx)
    total = sum(info.newton_iterations)
    if scheme == "newton":
        nt = GrooveNewton(disc, snow, Fz=Fz, My=My, Mx=Mx, phi0=phi0, sigma=sigma)
        res = nt.solve(u, M, tol=tol, max_iter=max_iter)
        info.newton_iterations.append(res.iterations)
        info.floor_changes = list(res.step_norms)
        info.outer_iterations = 1
        info.converged = res.converged
        if not res.converged:
            res.message = f"groove law (semismooth Newton): {res.message}"
        res.iterations += total
        return res, _post(snow, disc, res.u, sigma, s, info)
    shape = sections.mesh.xg.shape
    i0 = sections._c["i0"]

    def floor(uu):
        a, t, w, _ = _sides(sections, uu, i0)
        return suffix_argmax(section_penetrations(a, t, w, sigma, s))[0]

    g = floor(u)
    res = NewtonResult(u, M, False, "groove: no outer iteration", 0, [], [])
    for it in range(1, max_outer + 1):
        law = GaussFloorSnow(snow, s, sigma, g, shape)
        prob = disc.problem(law, Fz=Fz, My=My, Mx=Mx, phi0=phi0)
        res = solve_newton(prob, u, M if Mx is None else Mx, tol=tol, max_iter=max_iter)
        info.newton_iterations.append(res.iterations)
        total += res.iterations
        info.outer_iterations = it
        if not res.converged:
            res.message = f"groove law, outer iteration {it}: {res.message}"
            break
        u, M = res.u, res.Mx
        g_new = floor(u)
        change = _floor_change(g_new, g)
        info.floor_changes.append(change)
        g = g_new
        if change <= floor_tol:
            info.converged = True
            res.message = f"converged (groove law: {it} outer iterations)"
            break
    else:
        res.converged = False
        res.message = (
            f"groove law: the floor did not settle in {max_outer} outer iterations "
            f"(last change {info.floor_changes[-1]:.3g} m)"
        )
    res.iterations = total
    return res, _post(snow, disc, res.u, sigma, s, info)


def _post(snow, disc, u, sigma, s, info):
    sections = disc.sections
    a, t, w, _ = _sides(sections, u, sections._c["i0"])
    table = _FloorTable(sections.mesh.xg.ravel(), section_penetrations(a, t, w, sigma, s))
    return PostGrooveSnow(snow, disc, table, sigma, s, info)


# ------------------------------------------------------------ semismooth Newton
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


class _Band:
    """Index arrays that turn LAPACK band storage into a sparse matrix."""

    def __init__(self, n, kl, ku):
        rows, cols = [], []
        for d in range(-ku, kl + 1):  # d = i - j
            j = np.arange(max(0, -d), min(n, n - d))
            rows.append(j + d)
            cols.append(j)
        self.rows, self.cols = np.concatenate(rows), np.concatenate(cols)
        self.flat = (kl + ku + self.rows - self.cols) * n + self.cols
        self.n = n

    def sparse(self, ab):
        from scipy.sparse import csr_matrix

        return csr_matrix((ab.ravel()[self.flat], (self.rows, self.cols)), shape=(self.n, self.n))


class GrooveNewton:
    """Damped semismooth Newton on the full groove law (floor recomputed at every
    iterate, Jacobian with the argmax dependence of the floor).

    The residual is the FE residual of :mod:`skicarve.solvers.fem` with the floor of the
    iterate itself; the Jacobian is the banded local Jacobian (floor frozen) plus
    ``∂R/∂g · ∂g/∂u``: the floor on track j under Gauss point i is the penetration of
    the Gauss point ``k*(i, j)`` ahead that attains the maximum, so it moves with that
    point's ``h`` and ``φ``. Those entries couple a section with the station its groove
    comes from and break the band; the system is solved by sparse LU
    (``scipy.sparse.linalg.splu``), bordered by the edging condition when φ(0) is given.
    Damping: Deuflhard's natural-monotonicity test, as in :func:`solve_newton`.
    """

    def __init__(self, disc, snow: GrooveSnow, *, Fz, My, Mx, phi0, sigma):
        from ..solvers.fem import KL, KU

        self.disc, self.snow = disc, snow
        self.kw = dict(Fz=Fz, My=My, Mx=Mx, phi0=phi0)
        self.Mx_given, self.phi0 = Mx, phi0
        self.sec = disc.sections
        c = self.sec._c
        self.c = c
        self.shape = self.sec.mesh.xg.shape
        self.s = track_grid(float(np.max(disc.arrays.half_width)), snow.n_tracks)
        self.sigma = sigma
        self.n = self.sec.mesh.n_dofs
        self.band = _Band(self.n, KL, KU)
        self.i_phi0 = 4 * self.sec.mesh.zero_node + 2
        self.w = self.sec.half_width.ravel()
        self.valid = self.s[None, :] <= 2.0 * self.w[:, None] * (1 + 1e-12)
        self.inv_scale = c["inv_scale"]
        self.free = Mx is None
        self.dR_dMx = None

    def floor_of(self, u):
        a, t, w, _ = _sides(self.sec, u, self.sec._c["i0"])
        e = section_penetrations(a, t, w, self.sigma, self.s)
        return (*suffix_argmax(e), t)

    def evaluate(self, u, Mx, jacobian=True):
        """``(F, J or None, status)``: residual (with the edging row), sparse Jacobian."""
        from scipy.sparse import csc_matrix

        g, kk, t = self.floor_of(u)
        law = GaussFloorSnow(self.snow, self.s, self.sigma, g, self.shape, floor_derivative=jacobian)
        prob = self.disc.problem(law, **self.kw)
        if self.dR_dMx is None:
            self.dR_dMx = prob.dR_dMx
        R, ab, status = prob.assemble_checked(u, Mx if self.free else self.Mx_given, jacobian)
        F = np.append(R, u[self.i_phi0] - self.phi0) if self.free else R
        if not jacobian or not math.isfinite(status):
            return F, None, status
        fr = law.last
        rows, cols, vals = [self.band.rows], [self.band.cols], [ab.ravel()[self.band.flat]]
        ok = (kk >= 0) & ((fr.df_dg != 0.0) | (fr.dm_dg != 0.0))
        if np.any(ok):
            i, j = np.nonzero(ok)
            k = kk[i, j]
            keep = self.valid[k, j]
            i, j, k = i[keep], j[keep], k[keep]
            rows_, cols_, vals_ = self._coupling(i, j, k, t, fr.df_dg[i, j], fr.dm_dg[i, j])
            rows.append(rows_)
            cols.append(cols_)
            vals.append(vals_)
        n = self.n
        if self.free:
            rows += [np.arange(n), [n]]
            cols += [np.full(n, n), [self.i_phi0]]
            vals += [self.dR_dMx, [1.0]]
            n += 1
        J = csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
        return F, J, status

    def _coupling(self, i, j, k, t, A, B):
        """COO entries of ``∂R/∂g · ∂g/∂u`` for the couplings (Gauss point i, track j,
        argmax k) with ``A = ∂f_i/∂g_ij``, ``B = ∂m_i/∂g_ij``."""
        mesh = self.sec.mesh
        ng = mesh.n_gauss
        lever = self.sigma * (self.w[k] - self.s[j]) * (1.0 + t[k] ** 2)  # ∂e_k(s_j)/∂φ_k
        # sum over the tracks of each (i, k) pair first
        npt = self.w.size
        pair, inv = np.unique(i * npt + k, return_inverse=True)
        i, k = np.divmod(pair, npt)
        sums = [np.bincount(inv, v, pair.size) for v in (A, A * lever, B, B * lever)]
        ei, gi = np.divmod(i, ng)
        ek, gk = np.divmod(k, ng)
        off = np.array([0, 1, 4, 5])
        Nw = mesh.N[ei, gi] * mesh.wg[ei, gi][:, None]  # (P, 4): test functions at i
        Nk = mesh.N[ek, gk]  # (P, 4): trial functions at k
        outer = Nw[:, :, None] * Nk[:, None, :]  # (P, 4, 4)
        rh = 4 * ei[:, None] + off[None, :]
        ch = 4 * ek[:, None] + off[None, :]
        R_ = []
        C_ = []
        V_ = []
        # R = K u - ∫ f N_h - ∫ m N_φ and ∂g/∂u = -N_h(k) + lever N_φ(k)
        for rr, ch_coef, cp_coef in ((rh, sums[0], sums[1]), (rh + 2, sums[2], sums[3])):
            for cc, coef in ((ch, -ch_coef), (ch + 2, cp_coef)):
                R_.append(np.broadcast_to(rr[:, :, None], outer.shape).ravel())
                C_.append(np.broadcast_to(cc[:, None, :], outer.shape).ravel())
                V_.append((-coef[:, None, None] * outer).ravel())
        return np.concatenate(R_), np.concatenate(C_), np.concatenate(V_)

    def norm(self, dz):
        v = float(np.max(np.abs(dz[: self.n] * self.inv_scale)))
        if self.free:
            from ..solvers.fem import MX_SCALE

            v = max(v, abs(dz[self.n]) / MX_SCALE)
        return v if math.isfinite(v) else math.inf

    def solve(self, u0, Mx0, *, tol, max_iter=60, lambda_min=1e-4):
        """Damped Newton from ``(u0, Mx0)``; returns a :class:`NewtonResult`."""
        from scipy.sparse.linalg import splu

        from ..solvers.fem import PHI_GUARD, ROUNDOFF_STEP

        z = np.append(np.asarray(u0, float), Mx0) if self.free else np.array(u0, float)

        def split(zz):
            return (zz[: self.n], zz[self.n]) if self.free else (zz, self.Mx_given)

        damping, norms = [], []
        F, J, status = self.evaluate(*split(z))
        lam = 1.0
        for it in range(1, max_iter + 1):
            if not math.isfinite(status):
                return NewtonResult(*split(z), False, "non-finite residual", it - 1, damping, norms)
            try:
                lu = splu(J)
            except RuntimeError:
                return NewtonResult(*split(z), False, "singular Jacobian", it - 1, damping, norms)
            dz = -lu.solve(F)
            nrm = self.norm(dz)
            norms.append(nrm)
            if nrm <= tol:
                damping.append(1.0)
                return NewtonResult(*split(z + dz), True, "converged", it, damping, norms)
            dphi = float(np.max(np.abs(dz[2 : self.n : 4])))
            lam = min(1.0, lam, 0.5 / dphi) if dphi > 0 else min(1.0, lam)
            while True:
                zt = z + lam * dz
                Ft, Jt, status = self.evaluate(*split(zt))
                if status < PHI_GUARD:
                    dzb = -lu.solve(Ft)
                    nb = self.norm(dzb)
                    if nb <= (1.0 - lam / 4.0) * nrm:
                        if lam == 1.0 and nb <= tol:
                            damping.append(1.0)
                            norms.append(nb)
                            return NewtonResult(*split(zt + dzb), True, "converged", it, damping, norms)
                        break
                    dev = self.norm(dzb - (1.0 - lam) * dz)
                    mu = 0.5 * nrm * lam * lam / dev if dev > 0 else 0.5 * lam
                    lam = max(min(0.5 * lam, mu), 0.1 * lam)
                else:
                    lam *= 0.25
                if lam < lambda_min or (nrm <= ROUNDOFF_STEP and lam < 0.5):
                    if nrm <= ROUNDOFF_STEP:
                        damping.append(1.0)
                        return NewtonResult(
                            *split(z + dz), True, "converged (round-off level)", it, damping, norms
                        )
                    return NewtonResult(
                        *split(z),
                        False,
                        f"damped Newton stalled (damping below {lambda_min:g}); step norm {nrm:.3g}",
                        it,
                        damping,
                        norms,
                    )
            damping.append(lam)
            z, F, J = zt, Ft, Jt
            lam = min(1.0, 4.0 * lam)
        return NewtonResult(
            *split(z),
            False,
            f"no convergence in {max_iter} Newton iterations (last step norm {norms[-1]:.3g})",
            max_iter,
            damping,
            norms,
        )
