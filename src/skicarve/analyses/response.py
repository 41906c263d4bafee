"""The quasi-static ski's response to a load and an edging angle, for the simulation.

At every instant of :func:`skicarve.simulate` the ski is in the equilibrium of
:func:`skicarve.equilibrium` under the load ``Fz = T`` and the edging angle φ. The
simulation needs from it the curvature κ = 1/r the ski carves, the elastic maximum
pressure (the paper's yield check) and the snow's lateral capacity, many hundred times
per simulated second. Two ways are offered (the ``response`` argument):

* ``"table"`` (:class:`ResponseTable`, the default): a table over (ln T, sqrt φ) built
  on the fly, each node one equilibrium warm-started from its nearest solved neighbour,
  computed only when an interpolation first needs it, and interpolated by separable
  cubic Hermite polynomials (C¹, slopes by three-point differences). The nodes are
  :data:`LOAD_RATIO` apart in T and :data:`EDGING_NODES_DEG` in φ; ``Run.table_error``
  reports the interpolation error measured against exact equilibria at instants of the
  run.
* ``"direct"`` (:class:`DirectResponse`): one equilibrium per query, warm-started from
  the previous one (exact to the solver tolerance, much slower; the benchmark measures
  by how much).

At φ = 0 the loaded edge fits no circle (a flat ski runs straight): the table holds
κ = 0 there, so between 0 and the first node (0.5°) the curvature rises smoothly from 0
to the carved one (**[choice]**).
"""

from __future__ import annotations

import bisect
import logging
import math
from collections.abc import Callable

import numpy as np

from ..model.ski import Ski
from ..model.snow import SnowLaw
from ..solvers.backend import Backend
from .equilibrium import Solved, solve_equilibrium
from .result import Equilibrium

logger = logging.getLogger(__name__)

#: The table's edging nodes [deg] (denser near 0, where the pressure grows like sqrt φ).
EDGING_NODES_DEG = (
    0.0, 0.5, 1.5, 3.0, 5.0, 8.0, 12.0, 17.0, 23.0, 29.0, 35.0, 41.0, 47.0, 53.0, 59.0,
    64.0, 69.0, 73.0, 77.0, 81.0, 85.0,
)  # fmt: skip
#: Ratio of neighbouring load nodes T_{j+1}/T_j of the table.
LOAD_RATIO = 1.35
#: The table spans T from N / LOAD_RATIO to N × LOAD_RATIO**MAX_LOAD_NODE (about 14.9 N, past N / cos 85°).
MAX_LOAD_NODE = 9

#: The lateral capacity of the snow [N] at one equilibrium (the edge's shear capacity),
#: or None for no such limit (then only the pressure criterion decides).
Capacity = Callable[[Equilibrium], float]


class OutsideModel(Exception):
    """A query the ski model cannot answer (no equilibrium, or outside the table)."""


def _pressure(eq: Equilibrium) -> float:
    """The pressure of the paper's yield check, max k e [Pa] (the elastic one)."""
    p = eq.elastic_max_pressure
    return float(p if math.isfinite(p) else eq.max_pressure)


class _Response:
    """What the simulation asks the ski: ``values(T, φ)`` → (κ, ∂κ/∂T, p, C) and the
    holding force ``hold(φ)``; counts its equilibria."""

    def __init__(
        self,
        ski: Ski,
        snow: SnowLaw,
        normal_force: float,
        capacity: Capacity | None,
        n_elements: int,
        backend: Backend,
        yield_check: bool = True,
    ) -> None:
        self.ski: Ski = ski
        self.snow: SnowLaw = snow
        self.N = float(normal_force)
        self.capacity: Capacity | None = capacity
        self.n_elements = n_elements
        self.backend: Backend = backend
        self.n_solves = 0
        self.p_yield = snow.yield_pressure if yield_check else None
        self.T_max = self.N * LOAD_RATIO**MAX_LOAD_NODE

    def solve(self, T: float, phi_deg: float, warm) -> tuple[float, float, float, Solved]:
        """(κ, p, C, Solved) of one equilibrium, or OutsideModel."""
        s = solve_equilibrium(
            self.ski,
            self.snow,
            Fz=T,
            edging_angle_deg=phi_deg,
            warm_start=warm,
            n_elements=self.n_elements,
            backend=self.backend,
        )
        self.n_solves += 1
        if not s.converged or not s.inside_model:
            why = s.message if not s.converged else f"the edge sinks {100 * s.depth:.1f} cm deep"
            raise OutsideModel(f"no equilibrium of the ski at T = {T:.0f} N, edging {phi_deg:.1f}°: {why}")
        eq = s.full()
        r = s.turn_radius
        kappa = 0.0 if (phi_deg == 0.0 or r is None) else 1.0 / r
        cap = math.inf if self.capacity is None else float(self.capacity(eq))
        return kappa, _pressure(eq), cap, s

    def equilibrium(self, T: float, phi: float) -> Equilibrium:
        """The exact equilibrium at load T [N] and edging φ [rad] (for figures and checks)."""
        s = solve_equilibrium(
            self.ski,
            self.snow,
            Fz=T,
            edging_angle_deg=math.degrees(abs(phi)),
            n_elements=self.n_elements,
            backend=self.backend,
        )
        return s.full()

    def hold_limit(self, pressure_capacity) -> float:
        """The largest L ≥ 0 [N] with p(T) ≤ p_y and L ≤ C(T) at T = sqrt(N² + L²), from
        ``pressure_capacity(T) -> (p, C)``: a walk up the load nodes, then bisection in T;
        the table's top (about 14.9 N, past N / cos 85°) where the snow holds that too."""

        def holds(T):
            try:
                p, c = pressure_capacity(T)
            except OutsideModel:  # no equilibrium carries this load: the limit is below it
                return False
            L = math.sqrt(max(T * T - self.N * self.N, 0.0))
            return (self.p_yield is None or p <= self.p_yield) and L <= c

        if self.p_yield is None and self.capacity is None:
            return math.sqrt(self.T_max**2 - self.N**2)
        if not holds(self.N):
            return 0.0
        lo = self.N
        for j in range(1, MAX_LOAD_NODE + 1):
            hi = self.N * LOAD_RATIO**j
            if not holds(hi):
                break
            lo = hi
        else:
            return math.sqrt(self.T_max**2 - self.N**2)
        while hi - lo > 1e-7 * hi:
            mid = 0.5 * (lo + hi)
            if holds(mid):
                lo = mid
            else:
                hi = mid
        return math.sqrt(lo * lo - self.N * self.N)


class DirectResponse(_Response):
    """One equilibrium per query, warm-started from the previous one."""

    def __init__(self, *args) -> None:
        super().__init__(*args)
        self._last: Solved | None = None
        self._cache: dict[tuple[float, float], tuple[float, float, float]] = {}

    def _values(self, T, phi_deg):
        key = (T, phi_deg)
        if key not in self._cache:
            if len(self._cache) > 64:
                self._cache.clear()
            k, p, c, s = self.solve(T, phi_deg, self._last)
            self._last = s
            self._cache[key] = (k, p, c)
        return self._cache[key]

    def values(self, T: float, phi: float) -> tuple[float, float, float, float]:
        phi_deg = math.degrees(phi)
        k, p, c = self._values(T, phi_deg)
        h = 1e-4 * T
        dk = (self._values(T + h, phi_deg)[0] - k) / h
        return k, dk, p, c

    def curvature(self, T: float, phi: float) -> tuple[float, float]:
        return self.values(T, phi)[:2]

    def hold(self, phi: float) -> float:
        phi_deg = math.degrees(phi)
        return self.hold_limit(lambda T: self._values(T, phi_deg)[1:])


def _slope_matrix(x) -> np.ndarray:
    """D with ``D @ f`` the three-point derivative estimates of f at the nodes x
    (one-sided at the ends)."""
    n = len(x)
    D = np.zeros((n, n))
    for i in range(n):
        if i == 0 or i == n - 1:
            a, b = (0, 1) if i == 0 else (n - 2, n - 1)
            D[i, a], D[i, b] = -1.0 / (x[b] - x[a]), 1.0 / (x[b] - x[a])
        else:
            h0, h1 = x[i] - x[i - 1], x[i + 1] - x[i]
            w0, w1 = h1 / (h0 + h1), h0 / (h0 + h1)
            D[i, i - 1] -= w0 / h0
            D[i, i] += w0 / h0 - w1 / h1
            D[i, i + 1] += w1 / h1
    return D


#: Power coefficients (1, s, s², s³) of the cubic Hermite basis h00, h10, h01, h11.
_H00, _H10, _H01, _H11 = (
    np.array(c, float) for c in ([1, 0, -3, 2], [0, 1, -2, 1], [0, 0, 3, -2], [0, 0, -1, 1])
)


def _cell_matrix(x, k: int) -> np.ndarray:
    """P (4 × len(x)): the power coefficients in s = (ξ − x_k)/h of the cubic Hermite
    interpolant on [x_k, x_{k+1}] with three-point slopes are ``P @ f``."""
    D = _slope_matrix(x)
    h = x[k + 1] - x[k]
    n = len(x)
    P = np.outer(_H10 * h, D[k]) + np.outer(_H11 * h, D[k + 1])
    P[:, k] += _H00
    P[:, k + 1] += _H01
    assert P.shape == (4, n)
    return P


def _locate(nodes: list[float], xq: float) -> tuple[int, list[int], float]:
    """(interval k, stencil indices, local coordinate s in [0, 1]) of xq."""
    k = max(0, min(len(nodes) - 2, bisect.bisect_right(nodes, xq) - 1))
    st = list(range(max(0, k - 1), min(len(nodes), k + 3)))
    return k, st, (xq - nodes[k]) / (nodes[k + 1] - nodes[k])


def _poly(c, s: float) -> tuple[float, float]:
    """(value, d/ds) of c[0] + c[1] s + c[2] s² + c[3] s³."""
    return c[0] + s * (c[1] + s * (c[2] + s * c[3])), c[1] + s * (2.0 * c[2] + 3.0 * s * c[3])


class ResponseTable(_Response):
    """The lazy (ln T, sqrt φ) table (module docstring). Each cell's bicubic
    coefficients are built once, from its 4 × 4 stencil of nodes."""

    def __init__(self, *args) -> None:
        super().__init__(*args)
        self.u_nodes = [math.sqrt(p) for p in EDGING_NODES_DEG]
        self.j0 = -1  # load node indices j0..MAX_LOAD_NODE
        self.x_nodes = [
            math.log(self.N) + j * math.log(LOAD_RATIO) for j in range(self.j0, MAX_LOAD_NODE + 1)
        ]
        self.nodes: dict[tuple[int, int], tuple[float, float, float]] = {}
        self.solved: dict[tuple[int, int], Solved] = {}
        self.failed: dict[tuple[int, int], str] = {}
        self._holds: dict[int, float] = {}
        self._cells: dict[tuple[int, int], tuple] = {}
        self._hold_cells: dict[int, np.ndarray] = {}

    def _warm(self, i: int, j: int) -> Solved | None:
        best, dist = None, 1e9
        for (a, b), s in self.solved.items():
            d = abs(a - i) + 0.5 * abs(b - j)
            if d < dist:
                best, dist = s, d
        return best

    def node(self, i: int, j: int) -> tuple[float, float, float]:
        """(κ cos φ, p, C) at edging node i and load node j (solved on first use)."""
        key = (i, j)
        if key in self.failed:
            raise OutsideModel(self.failed[key])
        if key not in self.nodes:
            phi_deg = EDGING_NODES_DEG[i]
            T = math.exp(self.x_nodes[j])
            try:
                k, p, c, s = self.solve(T, phi_deg, self._warm(i, j))
            except OutsideModel as exc:
                self.failed[key] = str(exc)
                raise
            self.nodes[key] = (k * math.cos(math.radians(phi_deg)), p, c)
            self.solved[key] = s
        return self.nodes[key]

    def _check(self, T: float, phi: float) -> tuple[float, float]:
        if not T <= self.T_max * (1 + 1e-12):
            raise OutsideModel(
                f"the load on the ski would pass {self.T_max / self.N:.1f} times the skier's weight "
                f"normal to the slope ({T:.0f} N)"
            )
        phi_deg = math.degrees(abs(phi))
        if phi_deg > EDGING_NODES_DEG[-1] + 1e-9:
            raise OutsideModel(f"the edging angle would pass {EDGING_NODES_DEG[-1]:g}° ({phi_deg:.1f}°)")
        return math.log(max(T, self.N / LOAD_RATIO)), math.sqrt(phi_deg)

    def _cell(self, ku: int, su: list[int], kx: int, sx: list[int]) -> tuple:
        """The coefficient matrices C (4 × 4, powers of s_x by powers of s_u) of κ cos φ,
        p and C on the cell (ku, kx), with the x-interval's width."""
        key = (ku, kx)
        cell = self._cells.get(key)
        if cell is None:
            Pu = _cell_matrix([self.u_nodes[i] for i in su], su.index(ku))
            Px = _cell_matrix([self.x_nodes[j] for j in sx], sx.index(kx))
            V = np.array([[self.node(i, j) for i in su] for j in sx])  # (x, u, quantity)
            if self.capacity is None:
                V[:, :, 2] = 0.0  # inf: unused
            mats = tuple(Px @ V[:, :, q] @ Pu.T for q in range(3))
            rows = tuple(tuple(tuple(float(v) for v in r) for r in m) for m in mats)
            cell = (*rows, self.x_nodes[kx + 1] - self.x_nodes[kx])
            self._cells[key] = cell
        return cell

    def curvature(self, T: float, phi: float) -> tuple[float, float]:
        """(κ [1/m], ∂κ/∂T [1/(m N)]) at load T [N] and edging |φ| [rad]."""
        x, u = self._check(T, phi)
        ku, su, tu = _locate(self.u_nodes, u)
        kx, sx, tx = _locate(self.x_nodes, x)
        Cq, _, _, hx = self._cell(ku, su, kx, sx)
        q, dq_ds = _poly([r[0] + tu * (r[1] + tu * (r[2] + tu * r[3])) for r in Cq], tx)
        cphi = math.cos(phi)
        return q / cphi, dq_ds / (hx * cphi * T)

    def values(self, T: float, phi: float) -> tuple[float, float, float, float]:
        """(κ [1/m], ∂κ/∂T [1/(m N)], p [Pa], C [N]) at load T [N] and edging |φ| [rad]."""
        x, u = self._check(T, phi)
        ku, su, tu = _locate(self.u_nodes, u)
        kx, sx, tx = _locate(self.x_nodes, x)
        Cq, Cp, Cc, hx = self._cell(ku, su, kx, sx)
        wu = (1.0, tu, tu * tu, tu * tu * tu)
        rows_q = [r[0] + tu * (r[1] + tu * (r[2] + tu * r[3])) for r in Cq]
        q, dq_ds = _poly(rows_q, tx)
        p = _poly([sum(a * b for a, b in zip(r, wu, strict=True)) for r in Cp], tx)[0]
        if self.capacity is None:
            c = math.inf
        else:
            c = _poly([sum(a * b for a, b in zip(r, wu, strict=True)) for r in Cc], tx)[0]
        cphi = math.cos(abs(phi))
        return q / cphi, dq_ds / (hx * cphi * T), p, c

    def _hold_node(self, i: int) -> float:
        if i not in self._holds:
            phi = math.radians(EDGING_NODES_DEG[i])

            def pc(T):
                _, _, p, c = self.values(T, phi)
                return p, c

            self._holds[i] = self.hold_limit(pc)
        return self._holds[i]

    def hold(self, phi: float) -> float:
        """L_hold [N] at edging |φ| [rad], interpolated between the edging nodes."""
        _, u = self._check(self.N, phi)
        k, st, s = _locate(self.u_nodes, u)
        c = self._hold_cells.get(k)
        if c is None:
            P = _cell_matrix([self.u_nodes[i] for i in st], st.index(k))
            c = P @ np.array([self._hold_node(i) for i in st])
            self._hold_cells[k] = c
        return max(_poly(c, s)[0], 0.0)


def make_response(
    kind: str, ski, snow, normal_force, capacity, n_elements: int, backend: Backend, *, yield_check=True
) -> _Response:
    """The :class:`ResponseTable` (``"table"``) or :class:`DirectResponse` (``"direct"``)."""
    cls = ResponseTable if kind == "table" else DirectResponse
    return cls(ski, snow, normal_force, capacity, n_elements, backend, yield_check)
