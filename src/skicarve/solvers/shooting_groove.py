"""The groove law by multiple shooting, integrated from the shovel (issue 15).

The groove law's floor (:mod:`skicarve.model.groove`) is the running maximum of the
penetration from the shovel, ``g(x, s) = max_{x' > x} e(x', s)`` on every track ``s``.
Integrated from the tip toward the tail, that history is causal: at every x the floor
is the deepest penetration met so far. So the shooting here integrates every segment
from its shovel-side node toward the tail and carries the floor of every track as a
hybrid state of the ODE (*loading*: ``g = e``; *frozen*: ``g`` constant), with the
switches located by the integrator (:mod:`skicarve.solvers._kernels.rk45_groove`). No
outer iteration on the floor is needed.

Multiple shooting: the unknowns are the states at the segment nodes (and Mx), as for the
local laws (:func:`skicarve.solvers.shooting.solve_multiple`); the segments are
integrated one after the other from the tip, and the floor leaving one segment enters
the next. The Newton matrix is the exact derivative of that map where it is
differentiable: the variational equations carry the sensitivities of the state and of
the floors to the segment's start state, to Mx and to the floors entering the segment,
and the chain rule through the floors couples each segment to every node on its shovel
side (a dense block triangle, solved densely: about 100 unknowns). The map is only
piecewise smooth (a floor switches from one track point to another), so the Newton
method is a semismooth one; it is the project's damped Newton (Deuflhard's test).

Segments are at most two decay lengths of the *unloading* stiffness ``k_u`` long (the
afterbody resting on the floor is as stiff as ``k_u``), at most 0.2 m.

Needs the compiled kernels (numba); without them a one-line error says so.
"""

from __future__ import annotations

import logging
import math

import numpy as np

from .._errors import InputError
from ..model.constants import GRAVITY
from ..model.groove import NO_FLOOR, GrooveSnow, track_centre, track_layout
from .newton import MX_SCALE, PHI_GUARD
from .shooting import TOL, solve_nodes
from .shooting_problem import STATE_SCALE, ShootingResult

logger = logging.getLogger(__name__)

_END_ROWS = [2, 3, 5]  # M, Q, N
#: Why k_u = inf is refused (also by ``analyses.drivers`` before it looks for the kernels).
KU_INF_MESSAGE = (
    "multiple shooting takes a finite unloading stiffness only (at k_u = inf the pressure "
    "jumps at the floor); use the FE method instead (method='fem'; at the CLI --method fem)"
)


def _kernel():
    """The compiled groove RK45 (imports numba)."""
    from ._kernels import rk45_groove

    return rk45_groove.groove_segment


class GrooveShootingProblem:
    """The ODE of a loaded ski on the groove law, integrated segment by segment from the
    shovel (module docstring). ``arrays`` as for
    :class:`~skicarve.solvers.shooting_problem.ShootingProblem`; ``sigma`` is the side of
    the loaded edge (:func:`skicarve.analyses.groove.loaded_side`); ``straight``: the ski
    runs straight (schuss), its tracks are the lines of constant y
    (:func:`skicarve.model.groove.track_layout`)."""

    def __init__(
        self, arrays, snow: GrooveSnow, *, Fz, My, boot_half_length, sigma, rtol=1e-9, straight=False
    ):
        if math.isinf(snow.ku):
            raise InputError("method", KU_INF_MESSAGE)
        self.arrays, self.snow = arrays, snow
        self.Fz, self.My, self.b = float(Fz), float(My), float(boot_half_length)
        self.sigma, self.rtol = float(sigma), float(rtol)
        xs = np.asarray(arrays.x, float)
        self.xs = xs
        self.x_T, self.x_S = float(xs[0]), float(xs[-1])
        w = np.asarray(arrays.half_width, float)
        self.s, self.wc = track_layout(float(np.max(w)), snow.n_tracks, straight)
        vals = [
            np.asarray(getattr(arrays, n), float)
            for n in ("half_width", "camber", "EI", "GJ", "line_density")
        ]
        dx = np.diff(xs)
        self.prof = np.ascontiguousarray(
            np.column_stack([xs[:-1], *(v[:-1] for v in vals), *(np.diff(v) / dx for v in vals)])
        )
        self.breaks = np.unique(np.concatenate([xs, [-self.b, 0.0, self.b], self._edge_crossings(xs, w)]))
        self.nc = 7 + self.s.size
        self._run = _kernel()
        #: segment integrations retried with the state alone under the error control
        #: (:meth:`integrate`)
        self.state_only_segments = 0

    def _edge_crossings(self, xs, w):
        """The x where a track crosses a section's edge ``s = y_c ± w(x)`` (``y_c``:
        :func:`~skicarve.model.groove.track_centre`; in a carve ``0`` and ``2 w``)."""
        yc = track_centre(w, self.wc)
        out = []
        s = self.s[None, :]
        for edge in (yc - w, yc + w):  # linear between the stations, as the width
            ea, eb = edge[:-1, None], edge[1:, None]
            cross = (ea - s) * (eb - s) < 0.0
            with np.errstate(divide="ignore", invalid="ignore"):
                lam = (s - ea) / (eb - ea)
            xc = xs[:-1, None] + lam * np.diff(xs)[:, None]
            out.append(xc[cross])
        xc = np.concatenate(out)
        # a crossing within round-off of a station is that station (the schuss's tracks
        # meet the edge exactly where the width has a corner, e.g. w = 0.95 w_max): a
        # piece of 1e-16 m would be shorter than the integrator's event resolution
        near = np.min(np.abs(xc[:, None] - xs[None, :]), axis=1) <= 1e-12 if xc.size else xc > 0
        return xc[~near]

    def decay_length(self) -> float:
        """Shortest λ = (4 EI/(k_u · 2w))^¼ [m] along the ski, on the unloading stiffness."""
        a = self.arrays
        return float(
            np.min((4.0 * np.asarray(a.EI) / (self.snow.ku * 2.0 * np.asarray(a.half_width))) ** 0.25)
        )

    def nodes(self, max_segment: float | None = None) -> np.ndarray:
        """Segment nodes from x_T to x_S, 0 included, at most ``max_segment`` apart
        (default: two decay lengths on k_u, at most 0.2 m)."""
        if max_segment is None:
            max_segment = min(0.2, 2.0 * self.decay_length())
        left = np.linspace(self.x_T, 0.0, max(1, int(math.ceil(-self.x_T / max_segment))) + 1)
        right = np.linspace(0.0, self.x_S, max(1, int(math.ceil(self.x_S / max_segment))) + 1)
        return np.concatenate([left, right[1:]])

    def integrate(self, x0, x1, y0, Mx, G_in, *, sens=True, t_eval=None):
        """From x0 (shovel side) to x1 < x0 with the floors ``G_in`` entering at x0.

        Returns ``(y1, S, G_out, dG_out, ok, ys)``: the end state, its sensitivity (6 x nc:
        start state, Mx, floors in), the floors leaving and their sensitivity (m x nc), and
        the states (first 6) at ``t_eval`` (ordered from x0 to x1).

        Where the step size underflows with the sensitivities under the error control, the
        segment is integrated again with the state alone under it, at the same tolerance
        (partial error control, as CVODES offers it: Serban & Hindmarsh 2005, ASME IDETC
        2005-85597). In schuss a flat section meets a flat floor: every track crosses the
        edge of its unloading window ``e = g (1 - k/k_u)`` at once, and the sensitivities'
        right side jumps by ``k_u`` times the width there, which at rtol 1e-11 no step
        passes (ski A, 1200 N, k = 1e8, at x = 0.276194). The state's right side is
        continuous there, so the state keeps its accuracy; the sensitivities, which only
        the Newton matrix uses, lose some near the jump.
        """
        nc = self.nc
        Y = np.array(y0, float)
        if sens:
            S = np.zeros((6, nc))
            S[:, :6] = np.eye(6)
            Y = np.concatenate([Y, S.ravel()])
        atol = np.concatenate([STATE_SCALE * self.rtol, np.full(Y.size - 6, self.rtol)])
        te = np.empty(0) if t_eval is None else np.ascontiguousarray(t_eval, float)
        y_eval = np.empty((te.size, 6))
        m = self.s.size
        G_out, dG_out = np.empty(m), np.empty((m, nc if sens else 1))
        par = np.array(
            [Mx, self.Fz, self.My, self.b, self.snow.k, self.snow.ku, self.sigma, GRAVITY, self.wc]
        )
        y1 = np.empty_like(Y)
        args = (par, self.xs, self.prof, self.breaks, self.s, np.ascontiguousarray(G_in, float))
        status = self._run(float(x0), float(x1), Y, self.rtol, atol, *args, G_out, dG_out, te, y_eval, y1)
        if status == -1 and sens:  # step-size underflow: the state alone under the error control
            c = math.sqrt(6.0 / Y.size)  # (the RMS norm over 6 of Y.size entries at rtol)
            atol = np.concatenate([STATE_SCALE * self.rtol * c, np.full(Y.size - 6, math.inf)])
            status = self._run(
                float(x0), float(x1), Y, self.rtol * c, atol, *args, G_out, dG_out, te, y_eval, y1
            )
            self.state_only_segments += 1
        if status != 0 or not np.all(np.isfinite(y1)) or np.max(np.abs(y1[:6] / STATE_SCALE)) > 1e12:
            logger.debug("groove integration %g -> %g failed: status %d", x0, x1, status)
            return None, None, None, None, False, None
        S1 = y1[6:].reshape(6, nc) if sens else None
        return y1[:6], S1, G_out, dG_out, True, y_eval


def solve_groove_multiple(
    prob: GrooveShootingProblem, nodes, Y0, Mx0, *, phi0=None, tol=TOL, max_iter=40
) -> ShootingResult:
    """Multiple shooting of the groove law on ``nodes`` (x_T .. x_S) from the node states
    ``Y0`` [K+1, 6]; Mx unknown when ``phi0`` is given."""
    free_mx = phi0 is not None
    K = nodes.size - 1
    j0 = int(np.argmin(np.abs(nodes)))
    n_u = 6 * (K + 1) + (1 if free_mx else 0)
    m, nc = prob.s.size, prob.nc
    scale = np.concatenate([np.tile(STATE_SCALE, K + 1), [MX_SCALE] if free_mx else []])

    def residual(u):
        Ys = u[: 6 * (K + 1)].reshape(K + 1, 6)
        Mx = u[-1] if free_mx else Mx0
        if np.any(np.abs(Ys[:, 4]) > PHI_GUARD):
            return None, None
        R = np.zeros(n_u)
        J = np.zeros((n_u, n_u))
        R[0:3] = Ys[0, _END_ROWS]
        J[0:3, [2, 3, 5]] = np.eye(3)
        G = np.full(m, NO_FLOOR)
        dG = np.zeros((m, n_u))  # the floors' derivatives with respect to u
        for j in range(K - 1, -1, -1):  # from the shovel
            y1, S, G_out, dG_loc, ok, _ = prob.integrate(nodes[j + 1], nodes[j], Ys[j + 1], Mx, G)
            if not ok:
                return None, None
            P = np.zeros((nc, n_u))  # the segment's columns in terms of u
            P[:6, 6 * (j + 1) : 6 * (j + 1) + 6] = np.eye(6)
            if free_mx:
                P[6, -1] = 1.0
            P[7:] = dG
            row = 3 + 6 * j
            R[row : row + 6] = y1 - Ys[j]
            J[row : row + 6] = S @ P
            J[row : row + 6, 6 * j : 6 * j + 6] -= np.eye(6)
            G, dG = G_out, dG_loc @ P
        row = 3 + 6 * K
        R[row : row + 3] = Ys[K, _END_ROWS]
        J[row : row + 3, 6 * K + np.array([2, 3, 5])] = np.eye(3)
        if free_mx:
            R[row + 3] = Ys[j0, 4] - phi0
            J[row + 3, 6 * j0 + 4] = 1.0
        return R, J

    return solve_nodes(residual, Y0, Mx0, free_mx, scale, nodes, j0, tol=tol, max_iter=max_iter)


def groove_dense_states(prob: GrooveShootingProblem, res: ShootingResult, x_eval) -> np.ndarray | None:
    """The states y(x) [len(x_eval), 6] of a converged result at the sorted points
    ``x_eval``, integrated from the shovel as in the solve (with the sensitivities: the
    same steps)."""
    nx, ny = res.nodes_x, res.nodes_y
    if nx is None or ny is None:
        return None
    out = np.full((x_eval.size, 6), np.nan)
    G = np.full(prob.s.size, NO_FLOOR)
    for j in range(nx.size - 2, -1, -1):
        lo, hi = nx[j], nx[j + 1]
        sel = np.nonzero((x_eval >= lo) & (x_eval <= hi))[0][::-1]
        _, _, G, _, ok, ys = prob.integrate(hi, lo, ny[j + 1], res.Mx, G, t_eval=x_eval[sel])
        if not ok:
            return None
        out[sel] = ys
    return None if np.any(np.isnan(out)) else out


__all__ = ["GrooveShootingProblem", "groove_dense_states", "solve_groove_multiple"]
