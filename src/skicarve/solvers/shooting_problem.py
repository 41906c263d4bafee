"""The shooting problem of a loaded ski on snow (:mod:`skicarve.solvers.shooting`):
the first-order system ``y' = F(x, y)``, its Jacobian and the variational equations,
integrated piecewise between the kinks of the data (the ski stations, the boot-region
hat), by ``scipy.integrate.solve_ivp`` or by the compiled Dormand–Prince kernel.

References
----------
.. [1] P. Kaps, M. Mössner, W. Nachbauer, R. Stenberg, "Pressure distribution
   under a ski during carved turns", Science and Skiing II, 2001.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np

from ..model.constants import GRAVITY
from .backend import Backend, kernels, snow_kernel

logger = logging.getLogger(__name__)

#: Scales of y = (h, ψ, M, Q, φ, N) and of Mx for norms and tolerances.
STATE_SCALE = np.array([1e-3, 1e-3, 1.0, 10.0, 1e-2, 1.0])


@dataclass
class ShootingResult:
    """Outcome of a shooting solve (the internal counterpart of NewtonResult)."""

    converged: bool
    message: str
    iterations: int
    y0: np.ndarray  # state at x = 0
    Mx: float
    damping: list = field(default_factory=list)
    norms: list = field(default_factory=list)
    nodes_x: np.ndarray | None = None  # multiple shooting: segment starts
    nodes_y: np.ndarray | None = None
    outer_iterations: int = 0


class ShootingProblem:
    """The ODE of a loaded ski on snow, its Jacobian and piecewise-smooth integration.

    ``arrays`` are the ski's station arrays (:class:`~skicarve.solvers.discretisation.SkiArrays`,
    or anything with ``x, half_width, camber, EI, GJ, line_density``); the profiles are
    linear between the stations.
    """

    def __init__(
        self,
        arrays,
        snow,
        *,
        Fz,
        My,
        boot_half_length,
        rtol=1e-9,
        integrator="RK45",
        fixed_step: float | None = None,
        backend: Backend = "auto",
    ):
        self.arrays, self.snow = arrays, snow
        self.integrator = integrator
        #: with a fixed step [m] the error control is off (for tests of the variational
        #: equations: the numerical solution is then a smooth function of y0)
        self.fixed_step = fixed_step
        self.Fz, self.My, self.b = float(Fz), float(My), float(boot_half_length)
        self.rtol = rtol
        self.atol = STATE_SCALE * rtol
        xs = np.asarray(arrays.x, float)
        self.xs = xs
        # per station interval: value and slope of every profile (linear interpolation)
        self._prof = {}
        for name in ("half_width", "camber", "EI", "GJ", "line_density"):
            v = np.asarray(getattr(arrays, name), float)
            self._prof[name] = (v[:-1], np.diff(v) / np.diff(xs))
        b = self.b
        self.breaks = np.unique(np.concatenate([xs, [-b, 0.0, b]]))
        self.x_T, self.x_S = float(xs[0]), float(xs[-1])
        self.k = float(snow.k)
        # the compiled RK45 (same steps as solve_ivp's) for the built-in laws
        kern = kernels(backend) if integrator == "RK45" else None
        params = snow_kernel(snow, kern)
        self._kern = kern if params is not None else None
        self._kern_ey = params[1] if params is not None else math.inf

    def decay_length(self) -> float:
        """Shortest λ = (4 EI/(k · 2w))^¼ [m] along the ski (full-width contact)."""
        a = self.arrays
        return float(np.min((4.0 * np.asarray(a.EI) / (self.k * 2.0 * np.asarray(a.half_width))) ** 0.25))

    def amplification(self) -> float:
        """exp(ℓ/λ): how simple shooting amplifies errors over the longer half ℓ of the ski."""
        ell = max(-self.x_T, self.x_S)
        return math.exp(min(ell / self.decay_length(), 700.0))

    def _interval(self, x_mid: float) -> tuple:
        """Value and slope of (w, c, EI, GJ, ρ) on the station interval around x_mid."""
        i = min(max(int(np.searchsorted(self.xs, x_mid, side="right")) - 1, 0), self.xs.size - 2)
        return (
            float(self.xs[i]),
            tuple(float(v[i]) for v, _ in self._prof.values()),
            tuple(float(sl[i]) for _, sl in self._prof.values()),
        )

    def rhs(self, x, Y, Mx, sens: bool, iv: tuple, A: np.ndarray):
        x0, v0, sl = iv
        dx = x - x0
        w, c, EI, GJ, rho = (
            v0[0] + sl[0] * dx,
            v0[1] + sl[1] * dx,
            v0[2] + sl[2] * dx,
            v0[3] + sl[3] * dx,
            v0[4] + sl[4] * dx,
        )
        h, psi, M, Q, phi, N = Y[0], Y[1], Y[2], Y[3], Y[4], Y[5]
        b = self.b
        ax = abs(x)
        s = (1.0 - ax / b) / b if ax < b else 0.0
        g = 6.0 * x * s / (b * b)
        t = math.tan(phi)
        r = self.snow.line_reaction_scalar(h + c, t, w)
        f = -self.Fz * s - self.My * g - rho * GRAVITY * math.cos(phi) + r[0]
        m = Mx * s + r[1]
        if not sens:
            return np.array((psi, M / EI, Q, f, N / GJ, -m))
        dY = np.empty(48)
        dY[:6] = (psi, M / EI, Q, f, N / GJ, -m)
        sec2 = 1.0 + t * t
        A[1, 2] = 1.0 / EI
        A[3, 0] = r[2]
        A[3, 4] = r[3] * sec2 + rho * GRAVITY * math.sin(phi)
        A[4, 5] = 1.0 / GJ
        A[5, 0] = -r[4]
        A[5, 4] = -r[5] * sec2
        dS = A @ Y[6:].reshape(6, 7)
        dS[5, 6] -= s  # ∂(−m)/∂Mx
        dY[6:] = dS.ravel()
        return dY

    def _rk45_compiled(self, a, bnd, Y, Mx, iv, te, opts):
        """One smooth piece by the compiled RK45 (:func:`skicarve.solvers._kernels.rk45.rk45_piece`,
        the steps of solve_ivp's RK45), returned like solve_ivp's result."""
        x0, v0, sl = iv
        par = np.array([Mx, self.Fz, self.My, self.b, self.k, self._kern_ey, GRAVITY], float)
        prof = np.array([x0, *v0, *sl], float)
        te = np.empty(0) if te is None else np.asarray(te, float)
        y_eval = np.empty((te.size, Y.size))
        atol = np.broadcast_to(np.asarray(opts["atol"], float), Y.shape).copy()
        status, y1 = self._kern.rk45_piece(
            float(a),
            float(bnd),
            np.ascontiguousarray(Y, dtype=float),  # (a strided Y would compile the kernel twice)
            float(opts["rtol"]),
            atol,
            float(opts.get("first_step", 0.0)),
            float(opts.get("max_step", math.inf)),
            te,
            y_eval,
            par,
            prof,
        )
        if te.size:
            t_out, y_out = te, y_eval.T
        else:
            t_out, y_out = np.array([a, bnd]), np.column_stack([Y, y1])
        messages = {0: "ok", -1: "step size too small", -2: "state not finite", -3: "too many steps"}
        return SimpleNamespace(
            status=0 if status == 0 else -1, t=t_out, y=y_out, message=messages.get(status, str(status))
        )

    def integrate(self, x0, x1, y0, Mx, *, sens=False, S0=None, t_eval=None):
        """State (and sensitivity 6×7 w.r.t. (y0, Mx)) from x0 to x1, broken at the kinks.

        Returns ``(y1, S1, ok, (xs, ys))`` with the states at ``t_eval`` if given.
        """
        from scipy.integrate import solve_ivp  # here: 0.15 s of start-up the FE path never needs

        lo, hi = min(x0, x1), max(x0, x1)
        inner = self.breaks[(self.breaks > lo) & (self.breaks < hi)]
        pts = np.concatenate([[x0], inner if x1 > x0 else inner[::-1], [x1]])
        Y = np.array(y0, float)
        if sens:
            S = np.hstack([np.eye(6), np.zeros((6, 1))]) if S0 is None else S0
            Y = np.concatenate([Y, S.ravel()])
        atol = np.concatenate([self.atol, np.full(42, self.rtol)]) if sens else self.atol
        out_x, out_y = [], []
        for a, bnd in zip(pts[:-1], pts[1:], strict=True):
            if a == bnd:
                continue
            te = sel = None
            if t_eval is not None:
                sel = t_eval[(t_eval >= min(a, bnd)) & (t_eval <= max(a, bnd))]
                te = np.unique(np.concatenate([sel, [a, bnd]]))
                te = te if bnd > a else te[::-1]
            iv = self._interval(0.5 * (a + bnd))
            opts = dict(rtol=self.rtol, atol=atol)
            if self.fixed_step is not None:
                h = min(self.fixed_step, abs(bnd - a))
                opts = dict(rtol=1e-1, atol=1e10, first_step=h, max_step=h)
            if self._kern is not None:
                sol = self._rk45_compiled(a, bnd, Y, Mx, iv, te, opts)
            else:
                A = np.zeros((6, 6))
                A[0, 1] = A[2, 3] = 1.0
                with np.errstate(over="ignore", invalid="ignore"):
                    sol = solve_ivp(
                        self.rhs,
                        (a, bnd),
                        Y,
                        method=self.integrator,
                        args=(Mx, sens, iv, A),
                        t_eval=te,
                        **opts,
                    )
            if sol.status != 0 or not np.all(np.isfinite(sol.y[:, -1])):
                logger.debug("integration %g -> %g failed: %s", a, bnd, sol.message)
                return None, None, False, None
            Y = sol.y[:, -1]
            if np.max(np.abs(Y[:6] / STATE_SCALE)) > 1e12:
                return None, None, False, None
            if sel is not None and sel.size:
                keep = np.isin(sol.t, sel)
                out_x.append(sol.t[keep])
                out_y.append(sol.y[:6, keep].T)
        S = Y[6:].reshape(6, 7) if sens else None
        dense = None
        if t_eval is not None and out_x:
            xs = np.concatenate(out_x)
            ys = np.concatenate(out_y)
            _, idx = np.unique(xs, return_index=True)
            dense = (xs[idx], ys[idx])
        return Y[:6], S, True, dense
