"""The static equilibrium of a loaded ski on snow, and everything derived from it.

:func:`equilibrium` wires the ski, the snow law and the loads into the discrete
problem of :mod:`skicarve.fem` (or the shooting solvers), solves it, and fills an
:class:`Equilibrium` with the outputs of MODEL.md §6: contact, penetration,
pressure, the loaded edge and the turn radius of its least-squares circle.

References
----------
.. [1] P. Kaps, M. Mössner, W. Nachbauer, R. Stenberg, "Pressure distribution
   under a ski during carved turns", Science and Skiing II, 2001.
"""

from __future__ import annotations

import functools
import logging
import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from . import geometry, loads
from ._errors import InputError, check_finite_range
from .constants import DEFAULT_BOOT_HALF_LENGTH, GRAVITY
from .fem import (
    BeamProblem,
    BeamSections,
    HermiteMesh,
    NewtonResult,
    hermite_basis,
    snow_torque,
    solve_newton,
)
from .shooting import (
    ShootingProblem,
    ShootingResult,
    dense_states,
    shooting_nodes,
    solve_multiple,
    solve_outer,
    solve_simple,
)
from .ski import Ski
from .snow import LinearSnow, SnowLaw

logger = logging.getLogger(__name__)

METHODS = ("fem", "shooting", "multiple-shooting")
#: How the shooting methods find Mx for a given edging angle.
MX_ITERATIONS = ("coupled", "outer")

#: Deepest depth [m] below the snow surface (penetration times cos φ) the model
#: stands for. A ski 10 cm deep in the snow
#: ploughs it with binding and boot, and the piste surface is no longer a plane
#: half space: results beyond it are marked ``converged=False`` ("outside the
#: model"). Only very soft or yielding snow gets there.
MAX_PENETRATION = 0.10


@dataclass(eq=False)
class Equilibrium:
    """Result of :func:`equilibrium`. All fields in SI units.

    Scalars
    -------
    converged : bool
        Whether the solver met its tolerance.
    message : str
        What the solver says (reason of failure, if any).
    iterations : int
        Newton iterations (summed over continuation steps).
    Fz : float
        Normal force of the skier [N].
    My : float
        Transversal (forward-lean) torque [N m].
    Mx : float
        Edging torque [N m] (given, or solved for from the edging angle).
    edging_angle_deg : float
        Torsion angle at the binding, φ(0) [deg].
    contact_area : float
        Area A_c [m²] of the running surface in contact with the snow.
    contact_ratio : float
        A_c / A [-], with A = ∫ 2 w dx.
    max_pressure : float
        Largest contact pressure [Pa].
    max_pressure_x : float
        Where it occurs along the ski [m].
    turn_radius : float or None
        Radius [m] of the least-squares circle through the projected loaded edge
        where it is in contact; None without edging or edge contact.
    edge_penetration : float
        Howe's e [m]: edge penetration at the waist minus its mean at the shovel
        and tail contact points.
    deflection_at_binding : float
        h(0) [m].
    force_residual : float
        ∫ f dx [N] over the whole ski (zero at equilibrium).
    torque_residual : float
        ∫ m dx [N m] (zero at equilibrium).
    moment_residual : float
        ∫ x f dx [N m] (zero at equilibrium).

    Arrays along ``x`` (shape (nx,)); ``x``, ``half_width``, ``camber`` and ``y`` are
    shared with the cached discretisation and read-only (copy them to edit)
    --------------------------------------------------------------------------
    x : positions [m] (the FE nodes and element midpoints)
    h : deflection [m];  psi : slope h' [-];  phi : torsion angle [rad]
    M : bending moment [N m];  Q : shear force [N];  N : torsion moment [N m]
    f, m : total line force [N/m] and line torque [N m/m]
    half_width, camber : the ski's w and c [m]
    contact_lo, contact_hi : contact interval in y [m] (equal where no contact)
    edge_penetration_x : penetration of the loaded edge [m] (negative: above snow)
    edge_pressure : pressure at the loaded edge [Pa]
    edge_Y : transverse coordinate of the loaded edge projected on the snow [m]
    edge_contact : bool mask, loaded edge in contact

    Pressure field (shape (nx, ny))
    -------------------------------
    y : transverse positions [m], ``y[i] = eta * w(x[i])`` with eta in [-1, 1]
    pressure : p(x, y) [Pa]
    yielded : bool mask, where the elastic pressure ``k e`` exceeds p_y

    Yield check (when the snow law has a ``yield_pressure``)
    ---------------------------------------------------------
    yield_pressure : float or None
        p_y [Pa] of the snow law.
    yield_exceeded : bool
        Whether the elastic pressure ``k e`` exceeds p_y anywhere: the snow cannot
        hold the carve there and the ski skids. Under :class:`YieldingSnow` the
        pressure is capped at p_y, and this flags the yielded (plastic) zone.
    yield_area : float
        Area [m²] of the running surface where ``k e > p_y`` (exact per section).
    yield_share : float
        yield_area / contact_area [-].
    yield_margin : float or None
        max(k e) / p_y [-]; above 1 the snow yields.
    yield_stretches : list of (x_from, x_to)
        Stretches [m] of the loaded edge where ``k e > p_y``, ends interpolated.
    elastic_max_pressure : float
        max(k e) [Pa] (equal to max_pressure under the linear law).
    max_penetration : float
        Deepest penetration e [m], normal to the running surface. Where ``e cos φ``
        (the depth below the snow surface) passes MAX_PENETRATION, the result is
        outside the model and marked not converged.
    """

    converged: bool
    message: str
    iterations: int
    Fz: float
    My: float
    Mx: float
    edging_angle_deg: float
    contact_area: float
    contact_ratio: float
    max_pressure: float
    max_pressure_x: float
    turn_radius: float | None
    edge_penetration: float
    deflection_at_binding: float
    force_residual: float
    torque_residual: float
    moment_residual: float
    x: np.ndarray = field(repr=False)
    h: np.ndarray = field(repr=False)
    psi: np.ndarray = field(repr=False)
    phi: np.ndarray = field(repr=False)
    M: np.ndarray = field(repr=False)
    Q: np.ndarray = field(repr=False)
    N: np.ndarray = field(repr=False)
    f: np.ndarray = field(repr=False)
    m: np.ndarray = field(repr=False)
    half_width: np.ndarray = field(repr=False)
    camber: np.ndarray = field(repr=False)
    contact_lo: np.ndarray = field(repr=False)
    contact_hi: np.ndarray = field(repr=False)
    edge_penetration_x: np.ndarray = field(repr=False)
    edge_pressure: np.ndarray = field(repr=False)
    edge_Y: np.ndarray = field(repr=False)
    edge_contact: np.ndarray = field(repr=False)
    y: np.ndarray = field(repr=False)
    pressure: np.ndarray = field(repr=False)
    method: str = "fem"
    n_elements: int = 0
    k: float = float("nan")
    ski_name: str = ""
    damping: list = field(default_factory=list, repr=False)
    #: the solver state for warm starts (opaque)
    state: object = field(default=None, repr=False)
    yield_pressure: float | None = None
    yield_exceeded: bool = False
    yield_area: float = 0.0
    yield_share: float = 0.0
    yield_margin: float | None = None
    yield_stretches: list = field(default_factory=list)
    elastic_max_pressure: float = float("nan")
    yielded: np.ndarray | None = field(default=None, repr=False)
    max_penetration: float = float("nan")

    @property
    def yield_x(self) -> tuple[float, float] | None:
        """(first, last) x [m] of the loaded edge where the snow yields, or None."""
        if not self.yield_stretches:
            return None
        return self.yield_stretches[0][0], self.yield_stretches[-1][1]

    def verdict(self) -> str:
        """Plain words: "carves", or where it skids (needs a yield pressure)."""
        return yield_verdict(self)

    @property
    def success(self) -> bool:
        """Alias of ``converged`` (scipy style)."""
        return self.converged

    def summary(self) -> dict:
        """The scalar outputs with units in the keys (kPa, deg, m, N)."""
        return {
            "converged": bool(self.converged),
            "iterations": int(self.iterations),
            "Fz_N": self.Fz,
            "Mx_Nm": self.Mx,
            "My_Nm": self.My,
            "edging_angle_deg": self.edging_angle_deg,
            "contact_ratio": self.contact_ratio,
            "max_pressure_kPa": self.max_pressure / 1e3,
            "turn_radius_m": self.turn_radius,
            "edge_penetration_m": self.edge_penetration,
            "deflection_at_binding_m": self.deflection_at_binding,
            "force_residual_N": self.force_residual,
            "torque_residual_Nm": self.torque_residual,
            **yield_summary(self),
        }


@dataclass(frozen=True, eq=False)
class _State:
    """Warm-start state: nodal dofs on a given mesh, and Mx."""

    nodes: np.ndarray
    u: np.ndarray
    Mx: float


def _validate(ski, snow, Fz, My, Mx, edging_angle_deg, n_elements, method, boot_half_length):
    if not isinstance(ski, Ski):
        raise InputError("ski", f"expected a skicarve.Ski, got {type(ski).__name__}")
    if not isinstance(snow, SnowLaw):
        raise InputError("snow", f"expected a snow law such as LinearSnow, got "
                                 f"{type(snow).__name__}")
    Fz = check_finite_range("Fz", Fz, 0.0, 1e5, "N")
    My = check_finite_range("My", My, -1e4, 1e4, "N m")
    if (Mx is None) == (edging_angle_deg is None):
        raise InputError("Mx", "give exactly one of Mx and edging_angle_deg")
    if Mx is not None:
        Mx = check_finite_range("Mx", Mx, -1e4, 1e4, "N m")
    if edging_angle_deg is not None:
        edging_angle_deg = check_finite_range("edging_angle_deg", edging_angle_deg, -89.0, 89.0,
                                              "deg")
    if isinstance(n_elements, bool) or not isinstance(n_elements, (int, np.integer)):
        raise InputError("n_elements", f"expected an integer in [10, 100000], got {n_elements!r}")
    if not 10 <= n_elements <= 100000:
        raise InputError("n_elements", f"expected [10, 100000], got {n_elements}")
    if method not in METHODS:
        raise InputError("method", f"expected one of {', '.join(METHODS)}, got {method!r}")
    b = check_finite_range("boot_half_length", boot_half_length, 0.0, 0.5, "m", lo_open=True)
    if not (ski.x_tail < -b and b < ski.x_tip):
        raise InputError("boot_half_length", f"{b:g} m does not fit between the ski ends")
    return Fz, My, Mx, edging_angle_deg, int(n_elements), b


class Discretisation:
    """A ski on a mesh: solver sections plus the post-processing grid (immutable).

    The post-processing grid is the FE nodes and element midpoints; its half
    elements carry their own Gauss points, so that integrals of the loads to any
    grid point (Q, M, N, the global balance, the contact area) are sums of exact
    Gauss quadratures of the FE solution.
    """

    def __init__(self, ski: Ski, n_elements: int, boot_half_length: float, n_gauss: int = 4):
        self.ski = ski
        b = boot_half_length
        self.boot_half_length = b
        mesh = HermiteMesh.with_node_at_zero(ski.x_tail, ski.x_tip, n_elements, n_gauss)
        self.mesh = mesh
        xg = mesh.xg
        self.sections = BeamSections(
            mesh=mesh,
            half_width=ski.interp("half_width", xg),
            camber=ski.interp("camber", xg),
            EI=ski.interp("EI", xg),
            GJ=ski.interp("GJ", xg),
            line_density=ski.interp("line_density", xg),
            force_shape=loads.boot_hat(xg, b),
            moment_shape=loads.boot_moment_shape(xg, b),
        )
        nodes = mesh.nodes
        x = np.empty(2 * nodes.size - 1)
        x[0::2], x[1::2] = nodes, 0.5 * (nodes[1:] + nodes[:-1])
        self.x = x
        self.post = HermiteMesh(x, n_gauss)
        # coarse-element basis at the post points: midpoints and half-element Gauss points
        xi_g = self.post.xg[:2] - x[:2, None]  # offsets inside the first two half elements
        le = mesh.le
        xi_half = np.concatenate([0.5 * (xi_g[0] / (x[1] - x[0])), 0.5 + 0.5 * (xi_g[1] / (x[2] - x[1]))])
        self._Ng = [hermite_basis(xi_half[None, :], le[:, None])[d] for d in (0, 1)]
        self._Nmid = [hermite_basis(np.full(le.shape, 0.5), le)[d] for d in (0, 1)]
        self.area = float(np.sum(self.post.wg * 2.0 * ski.interp("half_width", self.post.xg)))
        # The post-processing evaluates the grid x and the post Gauss points together:
        # "all points" are x followed by post.xg (raveled).
        x_all = np.concatenate([x, self.post.xg.ravel()])
        self.sec_all = {k: ski.interp(k, x_all) for k in ("half_width", "camber", "line_density")}
        self.shape_all = (loads.boot_hat(x_all, b), loads.boot_moment_shape(x_all, b))
        self.sec_x = {k: v[:x.size] for k, v in self.sec_all.items()}
        # results share these arrays (x, half_width, camber): read-only, so that editing a
        # result cannot change the cached discretisation
        for arr in (x, *self.sec_all.values(), *self.sec_x.values()):
            arr.flags.writeable = False  # (views made before keep their own flag)
        self.i0 = 2 * mesh.zero_node
        self.waist_points = np.array([ski.x_waist, ski.x_shovel_contact, ski.x_tail_contact])
        self._width_grids: dict[int, np.ndarray] = {}

    @functools.cached_property
    def start_profile(self):
        """What :func:`initial_guess` needs of the ski: the contact length Lc [m], the mean
        half width w̄ [m] between the widest points, and w, c and their x-derivatives at
        the nodes with x clipped to the contact stretch (the start h is ``w |t| - e0 - c``)."""
        ski = self.ski
        nodes = self.mesh.nodes
        x_tc, x_sc = ski.x_tail_contact, ski.x_shovel_contact
        Lc = max(x_sc - x_tc, 0.5 * ski.length)
        w_mean = float(np.mean(ski.interp("half_width", np.linspace(x_tc, x_sc, 21))))
        xc = np.clip(nodes, x_tc, x_sc)
        W, C = ski.interp("half_width", xc), ski.interp("camber", xc)
        return Lc, w_mean, W, C, np.gradient(W, nodes), np.gradient(C, nodes)

    def width_grid(self, n_width: int) -> np.ndarray:
        """y [m] of the pressure field: ``n_width`` points across each section of the grid x,
        shape (x.size, n_width) (cached; do not modify)."""
        yy = self._width_grids.get(n_width)
        if yy is None:
            yy = self.sec_x["half_width"][:, None] * np.linspace(-1.0, 1.0, n_width)[None, :]
            yy.flags.writeable = False
            self._width_grids[n_width] = yy
        return yy

    def problem(self, snow, *, Fz, My, Mx, phi0) -> BeamProblem:
        return BeamProblem(self.sections, snow, Fz=Fz, My=My, Mx=Mx, phi0=phi0)

    @functools.cached_property
    def _grid_operator(self):
        """Sparse map of the dofs to ``[h (all points), φ (all points), h' (grid x)]``, all
        points being the grid x and then the post Gauss points: the coarse Hermite
        basis at the nodes, the element midpoints and the Gauss points of the half
        elements."""
        from scipy.sparse import csr_matrix

        ne = self.mesh.n_elements
        nx, ngp = self.x.size, self.post.xg.size
        e = np.arange(ne)
        rows, cols, vals = [], [], []

        def block(row0, field, d, gauss):
            j = 2 * field
            nodes = np.arange(ne + 1)
            rows.append(row0 + 2 * nodes)
            cols.append(4 * nodes + j + d)
            vals.append(np.ones(ne + 1))
            edofs = 4 * e[:, None] + j + np.array([0, 1, 4, 5])[None, :]  # [e, 4]
            rows.append(np.repeat(row0 + 2 * e + 1, 4))
            cols.append(edofs.ravel())
            vals.append(self._Nmid[d].ravel())
            if gauss is not None:
                Ng = self._Ng[d]  # [e, 2 ng, 4]
                q = Ng.shape[1]
                rows.append(np.repeat(gauss + (e[:, None] * q + np.arange(q)[None, :]).ravel(), 4))
                cols.append(np.repeat(edofs[:, None, :], q, axis=1).ravel())
                vals.append(Ng.ravel())

        nall = nx + ngp
        block(0, 0, 0, nx)
        block(nall, 1, 0, nall + nx)
        block(2 * nall, 0, 1, None)
        return csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(2 * nall + nx, self.mesh.n_dofs))

    def fields(self, u):
        """``h, φ`` at all post points (the grid x, then the post Gauss points raveled) and
        ``h'`` on the grid x, for the dof vector ``u`` [m, rad, -]."""
        v = self._grid_operator @ u
        nall = self.x.size + self.post.xg.size
        return v[:nall], v[nall:2 * nall], v[2 * nall:]


@lru_cache(maxsize=16)
def discretise(ski: Ski, n_elements: int = 200,
               boot_half_length: float = DEFAULT_BOOT_HALF_LENGTH) -> Discretisation:
    """The cached :class:`Discretisation` of an (immutable) ski."""
    return Discretisation(ski, n_elements, boot_half_length)


def _uniform_edge_penetration(q, t, w, k):
    """Edge penetration e0 [m] of a section of half width w carrying the line force q
    [N/m] at uniform tilt t = tan φ ≥ 0 (closed form of the linear law)."""
    if t * 2.0 * w > 0:
        e_tri = math.sqrt(2.0 * t * q / k)
        if e_tri <= 2.0 * w * t:
            return e_tri
    return q / (2.0 * w * k) + t * w


def initial_guess(disc: Discretisation, snow: SnowLaw, *, Fz: float, Mx: float | None,
                  phi0: float | None) -> tuple[np.ndarray, float]:
    """Default start: the ski conforms to its sidecut at uniform tilt.

    Between the widest points the loaded edge penetrates uniformly by ``e0``, with
    ``e0`` balancing the skier's force and the ski's weight (closed form of the
    linear law); beyond them h is held constant, so tip and tail rise.  Given Mx
    instead of φ(0), the tilt comes from the lever arm Mx/Fz of the snow force.
    The start value of an unknown Mx balances the snow torque of the start.
    """
    ski = disc.ski
    Lc, w_mean, W, C, dW, dC = disc.start_profile
    k = snow.k
    weight = ski.mass * GRAVITY
    t_max = math.tan(math.radians(85.0))
    if phi0 is None:
        q = (Fz + weight) / Lc
        lever = abs(Mx) / max(Fz + weight, 1e-9)
        cw = 3.0 * (w_mean - lever)
        t_tri = 2.0 * q / (k * cw * cw) if cw > 1e-4 else t_max
        t_full = abs(Mx) / (k * (2.0 / 3.0) * w_mean**3 * Lc)
        e_full = q / (2.0 * w_mean * k)
        t = t_full if t_full * w_mean < e_full else min(t_tri, t_max)
        t = math.copysign(t, Mx) if Mx != 0 else 0.0
        phi_start = math.atan(t)
    else:
        phi_start = phi0
        t = math.tan(phi0)
    q = (Fz + weight * math.cos(phi_start)) / Lc
    e0 = _uniform_edge_penetration(q, abs(t), w_mean, k)
    u = np.zeros((W.size, 4))
    u[:, 0] = W * abs(t) - e0 - C
    u[:, 1] = dW * abs(t) - dC
    u[:, 2] = phi_start
    u = u.ravel()
    if Mx is not None:
        return u, Mx
    return u, -snow_torque(disc.sections, snow, u)


def _transfer(state: _State, mesh: HermiteMesh) -> np.ndarray:
    """Interpolate a warm-start state onto ``mesh``."""
    if state.nodes.size == mesh.nodes.size and np.allclose(state.nodes, mesh.nodes):
        return state.u.copy()
    old = HermiteMesh(state.nodes)
    u = np.zeros((mesh.nodes.size, 4))
    for fi in (0, 1):
        u[:, 2 * fi] = old.evaluate(state.u, mesh.nodes, fi, 0)
        u[:, 2 * fi + 1] = old.evaluate(state.u, mesh.nodes, fi, 1)
    return u.ravel()


def _solve_fem(disc, snow, *, Fz, My, Mx, phi0, warm_start, tol, max_iter):
    problem = disc.problem(snow, Fz=Fz, My=My, Mx=Mx, phi0=phi0)
    attempts = []
    if warm_start is not None:
        attempts.append(("warm start", lambda: (_transfer(warm_start, disc.mesh),
                                                warm_start.Mx if Mx is None else Mx)))
    attempts.append(("default start", lambda: initial_guess(disc, snow, Fz=Fz, Mx=Mx, phi0=phi0)))
    total_it = 0
    res: NewtonResult | None = None
    for label, start in attempts:
        u0, Mx0 = start()
        res = solve_newton(problem, u0, Mx0, tol=tol, max_iter=max_iter)
        total_it += res.iterations
        if res.converged:
            res.iterations = total_it
            return res
        logger.info("Newton from %s failed: %s", label, res.message)
    logger.info("falling back to load continuation")
    cont = _continuation(disc, snow, Fz=Fz, My=My, Mx=Mx, phi0=phi0, tol=tol, max_iter=max_iter)
    if cont is not None:
        cont.iterations += total_it
        return cont
    res.iterations = total_it
    res.message += "; load continuation failed too"
    return res


def _load_ramp(solve_at, s_start: float = 0.1, ds_max: float = 0.5):
    """Load continuation: solve at load fractions s = s_start ... 1, each from the last
    solution, doubling the step after a success (up to ``ds_max``) and halving it after
    a failure (down to 1e-3).

    ``solve_at(s, previous)`` returns ``(result, iterations)``, with ``result`` None when
    that fraction did not converge; ``previous`` is the last converged result (None at
    first). Returns ``(result at s = 1 or None, total iterations)``.
    """
    s, ds, last, its = 0.0, s_start, None, 0
    while s < 1.0:
        st = min(1.0, s + ds)
        res, n = solve_at(st, last)
        its += n
        if res is not None:
            s, last = st, res
            ds = min(2.0 * ds, ds_max)
        else:
            ds *= 0.5
            if ds < 1e-3:
                return None, its
    return last, its


def _continuation(disc, snow, *, Fz, My, Mx, phi0, tol, max_iter):
    """FE load continuation: Fz, My and Mx (or φ0) ramped up by :func:`_load_ramp`."""
    def solve_at(st, last):
        kw = dict(Fz=st * Fz, Mx=None if Mx is None else st * Mx,
                  phi0=None if phi0 is None else st * phi0)
        prob = disc.problem(snow, My=st * My, **kw)
        u0, M0 = initial_guess(disc, snow, **kw) if last is None else (last.u, last.Mx)
        res = solve_newton(prob, u0, M0 if Mx is None else kw["Mx"], tol=tol, max_iter=max_iter)
        return (res if res.converged else None), res.iterations

    res, its = _load_ramp(solve_at)
    if res is None:
        return None
    res.iterations = its
    res.message = "converged (after load continuation)"
    return res


def _shoot(prob, method, start, Mx0, phi0, Mx_given, tol, max_iter, mx_iteration) -> ShootingResult:
    """One shooting solve from the state arrays of ``start`` (an Equilibrium)."""
    i0 = int(np.argmin(np.abs(start.x)))
    fields = (start.h, start.psi, start.M, start.Q, start.phi, start.N)
    y0 = np.array([f[i0] for f in fields])
    if phi0 is not None:
        y0[4] = phi0
    if method == "shooting":
        if phi0 is not None and mx_iteration == "outer":
            return solve_outer(prob, y0, Mx0, phi0=phi0, tol=tol, max_iter=max_iter)
        return solve_simple(prob, y0, Mx0 if Mx_given is None else Mx_given, phi0=phi0, tol=tol,
                            max_iter=max_iter)
    nodes = shooting_nodes(prob)
    Y0 = np.column_stack([np.interp(nodes, start.x, f) for f in fields])
    if phi0 is not None:
        Y0[:, 4] = np.where(np.abs(nodes) < 1e-12, phi0, Y0[:, 4])
    return solve_multiple(prob, nodes, Y0, Mx0 if Mx_given is None else Mx_given, phi0=phi0,
                          tol=tol, max_iter=max_iter)


def _solve_shooting(disc, snow, *, Fz, My, Mx, phi0, method, warm_start, tol, max_iter,
                    mx_iteration, rtol) -> NewtonResult:
    """Shooting solve (MODEL.md §4, the paper's method) returned as FE nodal dofs."""
    ski = disc.ski
    prob = ShootingProblem(ski, snow, Fz=Fz, My=My, boot_half_length=disc.boot_half_length,
                           rtol=rtol)
    if mx_iteration == "outer" and method == "multiple-shooting":
        raise InputError("mx_iteration", "'outer' is the paper's iteration for simple shooting "
                                         "(method='shooting')")

    def start_from(u, M0, frac=1.0):
        """The shooting start (states M, Q, N included) of the dofs u under the loads
        scaled by ``frac``."""
        return postprocess(disc, snow, u, M0, Fz=frac * Fz, My=frac * My, converged=False,
                           message="start", iterations=0, n_width=3)

    starts = []
    if warm_start is not None:
        starts.append(("warm start", lambda: (_transfer(warm_start, disc.mesh),
                                               warm_start.Mx if Mx is None else Mx)))
    starts.append(("default start", lambda: initial_guess(disc, snow, Fz=Fz, Mx=Mx, phi0=phi0)))
    total, res = 0, None
    for label, make in starts:
        u, M0 = make()
        res = _shoot(prob, method, start_from(u, M0), M0, phi0, Mx, tol, max_iter, mx_iteration)
        total += res.iterations
        if res.converged:
            break
        logger.info("%s from %s failed: %s", method, label, res.message)
    if not res.converged:
        # load continuation: the loads (and the edging) ramped up as for FE
        def solve_at(st, last):
            sub = ShootingProblem(ski, snow, Fz=st * Fz, My=st * My,
                                  boot_half_length=disc.boot_half_length, rtol=rtol)
            if last is None:
                u, M0 = initial_guess(disc, snow, Fz=st * Fz, Mx=None if Mx is None else st * Mx,
                                      phi0=None if phi0 is None else st * phi0)
            else:  # the last solution, its M, Q, N under this fraction's loads
                u, M0, _ = last
            r = _shoot(sub, method, start_from(u, M0, st), M0, None if phi0 is None else st * phi0,
                       None if Mx is None else st * Mx, tol, max_iter, mx_iteration)
            ys = dense_states(sub, r, disc.mesh.nodes) if r.converged else None
            if ys is None:
                return None, r.iterations
            return (_dofs_from_states(disc, ys), r.Mx, r), r.iterations

        # steps of at most a quarter of the load: a shooting start far from the solution
        # blows up where the FE Newton would still be damped back
        ramped, n = _load_ramp(solve_at, ds_max=0.25)
        total += n
        if ramped is not None:
            res = ramped[2]
            res.message = "converged (after load continuation)"
    if not res.converged:
        u, M0 = initial_guess(disc, snow, Fz=Fz, Mx=Mx, phi0=phi0)
        return NewtonResult(u, M0, False, f"{method}: {res.message}", total, res.damping, res.norms)
    ys = dense_states(prob, res, disc.mesh.nodes)
    if ys is None:
        u, M0 = initial_guess(disc, snow, Fz=Fz, Mx=Mx, phi0=phi0)
        return NewtonResult(u, M0, False, f"{method}: the final integration failed", total,
                            res.damping, res.norms)
    msg = res.message
    if res.outer_iterations:
        msg += f" ({res.outer_iterations} outer Mx iterations)"
    return NewtonResult(_dofs_from_states(disc, ys), res.Mx, True, msg, total, res.damping,
                        res.norms)


def _dofs_from_states(disc, ys) -> np.ndarray:
    """FE nodal dofs (h, h', φ, φ') from states (h, ψ, M, Q, φ, N) at the mesh nodes."""
    nodes = disc.mesh.nodes
    u = np.empty((nodes.size, 4))
    u[:, 0], u[:, 1], u[:, 2] = ys[:, 0], ys[:, 1], ys[:, 4]
    u[:, 3] = ys[:, 5] / disc.ski.interp("GJ", nodes)
    return u.ravel()


def equilibrium(
    ski: Ski,
    snow: SnowLaw | None = None,
    *,
    Fz: float,
    My: float = 0.0,
    Mx: float | None = None,
    edging_angle_deg: float | None = None,
    n_elements: int = 200,
    method: str = "fem",
    boot_half_length: float = DEFAULT_BOOT_HALF_LENGTH,
    warm_start: Equilibrium | None = None,
    tol: float = 1e-7,
    max_iter: int = 60,
    n_width: int = 41,
    mx_iteration: str = "coupled",
    rtol: float = 1e-9,
) -> Equilibrium:
    """Deflection, torsion, contact and pressure of a loaded ski on snow.

    Solves the free-free bending–torsion problem of MODEL.md §4 (Eq. 8 of [1]_)
    with the skier's loads on the boot region, the dead load and the snow
    reaction.

    Parameters
    ----------
    ski : Ski
    snow : SnowLaw, optional
        Default ``LinearSnow()`` (k = 1.2e7 N/m³).
    Fz : float
        Normal force [N] of the skier, 0 to 1e5.
    My : float
        Forward-lean torque [N m].
    Mx : float, optional
        Edging torque [N m]. Give exactly one of ``Mx`` and ``edging_angle_deg``.
    edging_angle_deg : float, optional
        Edging angle φ(0) [deg] at the binding, within ±89°; Mx is then solved
        for in the same Newton iteration.
    n_elements : int
        Number of finite elements.
    method : {"fem", "shooting", "multiple-shooting"}
        Solver: Galerkin finite elements (default, :mod:`skicarve.fem`), or the
        paper's simple shooting, or multiple shooting (:mod:`skicarve.shooting`).
        All return the same result; the shooting solution is post-processed on
        the FE grid of ``n_elements``.
    boot_half_length : float
        Half-length b [m] of the boot region.
    warm_start : Equilibrium, optional
        A previous result to start from (or a :class:`Solved`).
    tol : float
        Newton tolerance on the scaled step norm (scales: 1 mm for h, 0.01 rad for φ,
        1 N m for Mx), so 1e-7 means about 1e-10 m.
    max_iter : int
        Newton iterations per attempt.
    n_width : int
        Points across the width of the pressure field.
    mx_iteration : {"coupled", "outer"}
        Shooting methods with an edging angle: Mx as a Newton unknown (default), or
        the paper's outer secant iteration on Mx.
    rtol : float
        Relative tolerance of the shooting integrator.

    Returns
    -------
    Equilibrium
        With ``converged=False`` and a message when the solver failed; it never
        raises for a non-convergence.

    Raises
    ------
    InputError
        For bad input (one line, naming the field).
    """
    return solve_equilibrium(ski, snow, Fz=Fz, My=My, Mx=Mx, edging_angle_deg=edging_angle_deg,
                             n_elements=n_elements, method=method,
                             boot_half_length=boot_half_length, warm_start=warm_start, tol=tol,
                             max_iter=max_iter, mx_iteration=mx_iteration,
                             rtol=rtol).full(n_width)


@dataclass(eq=False)
class Solved:
    """A solved equilibrium before post-processing (:func:`solve_equilibrium`).

    The carved-turn iteration needs only the turn radius of each trial; computing
    the full :class:`Equilibrium` (pressure field, Q, M, N, yield check) for the
    final one only saves most of its time. ``full()`` gives the Equilibrium.
    """

    disc: Discretisation
    snow: SnowLaw
    u: np.ndarray
    Mx: float
    Fz: float
    My: float
    converged: bool
    message: str
    iterations: int
    damping: list
    method: str
    given_Mx: bool

    @property
    def state(self) -> _State:
        return _State(self.disc.mesh.nodes, np.asarray(self.u).copy(), float(self.Mx))

    @functools.cached_property
    def _edge(self):
        return edge_geometry(self.disc, self.u)

    @property
    def turn_radius(self) -> float | None:
        """Radius [m] of the least-squares circle of the loaded edge (as Equilibrium's)."""
        return self._edge["turn_radius"]

    @property
    def depth(self) -> float:
        """Deepest point of the loaded edge below the snow surface [m] (on the x grid)."""
        return self._edge["depth"]

    @property
    def inside_model(self) -> bool:
        """False when the loaded edge sinks deeper than MAX_PENETRATION (on the x grid)."""
        return self.depth <= MAX_PENETRATION

    def full(self, n_width: int = 41) -> Equilibrium:
        """Post-process into an :class:`Equilibrium` (with the a-posteriori checks)."""
        out = postprocess(self.disc, self.snow, self.u, self.Mx, Fz=self.Fz, My=self.My,
                          converged=self.converged, message=self.message,
                          iterations=self.iterations, damping=self.damping, method=self.method,
                          n_width=n_width)
        if self.method != "fem" and out.converged:
            # a posteriori check of the shooting solution on the FE grid: global balance
            load = self.Fz + self.disc.ski.mass * GRAVITY
            off = abs(out.force_residual) / load
            if off > 1e-3:
                out.converged = False
                out.message = (f"{self.method}: the solution fails the global force balance by "
                               f"{out.force_residual:.3g} N ({off:.1%} of the load): lost accuracy")
        if not out.converged:
            if self.given_Mx and self.method == "fem" and self.iterations > 0:
                out.message += (f" (Mx = {self.Mx:g} N m may be more than the snow can resist "
                                f"under Fz = {self.Fz:g} N: the ski turns onto its edge)")
            logger.warning("equilibrium did not converge: %s", out.message)
        return out


def solve_equilibrium(ski: Ski, snow: SnowLaw | None = None, *, Fz: float, My: float = 0.0,
                      Mx: float | None = None, edging_angle_deg: float | None = None,
                      n_elements: int = 200, method: str = "fem",
                      boot_half_length: float = DEFAULT_BOOT_HALF_LENGTH,
                      warm_start=None, tol: float = 1e-7, max_iter: int = 60,
                      mx_iteration: str = "coupled", rtol: float = 1e-9) -> Solved:
    """:func:`equilibrium` without the post-processing: same arguments, returns
    :class:`Solved` (``.turn_radius``, ``.state``, ``.full()``). ``warm_start`` may be
    an :class:`Equilibrium` or a :class:`Solved`."""
    if snow is None:
        snow = LinearSnow()
    Fz, My, Mx, edging_angle_deg, n_elements, b = _validate(
        ski, snow, Fz, My, Mx, edging_angle_deg, n_elements, method, boot_half_length)
    phi0 = None if edging_angle_deg is None else math.radians(edging_angle_deg)
    disc = discretise(ski, n_elements, b)

    def solved(res):
        return Solved(disc, snow, res.u, res.Mx, Fz, My, res.converged, res.message,
                      res.iterations, list(res.damping), method, Mx is not None)

    if Mx is not None:
        limit = (Fz + ski.mass * GRAVITY) * float(ski.half_width.max())
        if abs(Mx) >= limit:
            u0, _ = initial_guess(disc, snow, Fz=Fz, Mx=Mx, phi0=None)
            msg = (f"no equilibrium: |Mx| = {abs(Mx):.4g} N m exceeds the largest edging moment "
                   f"the snow can resist, (Fz + ski weight) x max half width = {limit:.4g} N m")
            logger.warning(msg)
            return solved(NewtonResult(u0, Mx, False, msg, 0, [], []))
    if isinstance(warm_start, _State):
        ws = warm_start
    else:
        ws = warm_start.state if isinstance(warm_start, (Equilibrium, Solved)) else None
    if method != "fem":
        if mx_iteration not in MX_ITERATIONS:
            raise InputError("mx_iteration", f"expected one of {', '.join(MX_ITERATIONS)}, got "
                                             f"{mx_iteration!r}")
        rtol = check_finite_range("rtol", rtol, 1e-13, 1e-3, "")
        res = _solve_shooting(disc, snow, Fz=Fz, My=My, Mx=Mx, phi0=phi0, method=method,
                              warm_start=ws, tol=tol, max_iter=max_iter,
                              mx_iteration=mx_iteration, rtol=rtol)
    else:
        res = _solve_fem(disc, snow, Fz=Fz, My=My, Mx=Mx, phi0=phi0, warm_start=ws, tol=tol,
                         max_iter=max_iter)
    return solved(res)


def outside_model_message(depth: float) -> str:
    """Why a result deeper than MAX_PENETRATION is not an equilibrium of the model."""
    return (f"outside the model: the loaded edge sinks {depth:.3g} m deep into the snow "
            f"(more than {MAX_PENETRATION:g} m); the snow cannot carry this load")


def extrapolated_state(a: Solved, b: Solved, s: float) -> _State:
    """The start ``a + s (b − a)`` between two solutions on the same mesh (a warm start
    for the next equilibrium of a continuation, e.g. the turn-radius iteration)."""
    return _State(b.disc.mesh.nodes, np.asarray(a.u) + s * (np.asarray(b.u) - np.asarray(a.u)),
                  float(a.Mx + s * (b.Mx - a.Mx)))


def edge_geometry(disc: Discretisation, u: np.ndarray) -> dict:
    """The loaded edge on the grid: penetration, projection Y, turn radius, and the
    depth below the snow surface (MODEL.md §6), without the rest of the post-processing.

    Also returns the fields at all post points (grid x, then post Gauss points) that
    :func:`postprocess` goes on with: keys ending in ``_all``."""
    x = disc.x
    nx = x.size
    h_all, phi_all, psi = disc.fields(u)
    w_all = disc.sec_all["half_width"]
    a_all = h_all + disc.sec_all["camber"]
    t_all = np.tan(phi_all)
    cos_all = np.cos(phi_all)
    h, phi, a, t, w = h_all[:nx], phi_all[:nx], a_all[:nx], t_all[:nx], w_all[:nx]
    phi_b = float(phi[disc.i0])
    y_e = (-1.0 if phi_b >= 0 else 1.0) * w
    e_edge = -(a + t * y_e)
    Y = y_e * cos_all[:nx] - a * np.sin(phi)
    radius = None
    if abs(phi_b) > 1e-12:
        xs = _edge_fit_points(x, e_edge)
        if xs is not None:
            _, _, rr = geometry.fit_circle(xs, np.interp(xs, x, Y))
            radius = float(rr) if np.isfinite(rr) else None
    pen_max_all = -a_all + np.abs(t_all) * w_all  # deepest penetration of each section
    depth = float(np.max(pen_max_all * cos_all))
    return {"h": h, "phi": phi, "psi": psi, "a": a, "t": t, "w": w,
            "e_edge": e_edge, "Y": Y, "y_e": y_e, "phi_b": phi_b, "turn_radius": radius,
            "depth": depth, "h_all": h_all, "phi_all": phi_all, "a_all": a_all, "t_all": t_all,
            "cos_all": cos_all, "pen_max_all": pen_max_all}


def yield_summary(res: Equilibrium) -> dict:
    """The yield-check scalars with units in the keys (empty without p_y)."""
    if res.yield_pressure is None:
        return {}
    x = res.yield_x
    return {
        "yield_pressure_kPa": res.yield_pressure / 1e3,
        "yield_exceeded": bool(res.yield_exceeded),
        "yield_margin": res.yield_margin,
        "yield_area_m2": res.yield_area,
        "yield_share": res.yield_share,
        "yield_from_x_m": None if x is None else x[0],
        "yield_to_x_m": None if x is None else x[1],
        "verdict": res.verdict(),
    }


def yield_verdict(res: Equilibrium) -> str:
    """"carves" or "skids at the edge between x = a and b m" (MODEL.md §2)."""
    if res.yield_pressure is None:
        return "no yield pressure given: cannot tell carving from skidding"
    if not res.yield_exceeded:
        return f"carves (max pressure {res.yield_margin:.0%} of the yield pressure)"
    where = res.yield_x
    if where is None:
        where = (res.max_pressure_x, res.max_pressure_x)
    return (f"skids at the edge between x = {where[0]:+.2f} and {where[1]:+.2f} m "
            f"(pressure up to {res.yield_margin:.2f} x the yield pressure)")


def _stretches(x: np.ndarray, v: np.ndarray) -> list[tuple[float, float]]:
    """Intervals of x where v > 0, with the ends linearly interpolated."""
    pos = v > 0
    change = np.flatnonzero(pos[1:] != pos[:-1])  # v changes sign between change and change + 1
    if change.size == 0:
        return [(float(x[0]), float(x[-1]))] if pos[0] else []
    i, j = change, change + 1
    xc = (x[i] + (x[j] - x[i]) * v[i] / (v[i] - v[j])).tolist()
    ends = ([float(x[0])] if pos[0] else []) + xc + ([float(x[-1])] if pos[-1] else [])
    return list(zip(ends[0::2], ends[1::2], strict=True))


#: Points of the circle fit, spread evenly over the loaded edge's contact.
N_FIT_POINTS = 201
_FIT_UNIT = np.linspace(0.0, 1.0, N_FIT_POINTS)


def _edge_fit_points(x: np.ndarray, e_edge: np.ndarray) -> np.ndarray | None:
    """Evenly spaced x [m] over the contact stretches of the loaded edge (MODEL.md §6).

    The stretch ends are interpolated where ``e_edge = 0``, so the fitted circle,
    and with it the turn radius, depends continuously on the solution; fitting
    through the grid points in contact instead makes ``r`` jump whenever a grid
    point enters the contact, which stalls the turn-radius root search. None if
    the edge touches over less than four grid spacings.
    """
    st = _stretches(x, e_edge)
    lengths = [hi - lo for lo, hi in st]
    total = sum(lengths)
    if total < 4.0 * (x[-1] - x[0]) / (x.size - 1):
        return None
    if len(st) == 1:
        return st[0][0] + total * _FIT_UNIT
    s = total * _FIT_UNIT
    starts = np.concatenate([[0.0], np.cumsum(lengths)[:-1]])
    k = np.clip(np.searchsorted(starts, s, side="right") - 1, 0, len(st) - 1)
    lo = np.array([a for a, _ in st])
    return lo[k] + (s - starts[k])


def _yield_check(snow: SnowLaw, x, e_max, ag, tg, wg_half, post_w, pen, e_edge, contact_area):
    """The yield-check fields of :class:`Equilibrium` (MODEL.md §2, issue: carve or skid);
    ``e_max`` is the deepest penetration of the whole ski [m]."""
    py = snow.yield_pressure
    if py is None:
        return {}
    pe = snow.elastic_pressure
    emax = float(pe(e_max))
    area = float(np.sum(post_w * snow.yield_width(ag, tg, wg_half)))
    return dict(
        yield_pressure=float(py),
        yield_exceeded=bool(emax > py),
        yield_area=area,
        yield_share=area / contact_area if contact_area > 0 else 0.0,
        yield_margin=emax / py,
        yield_stretches=_stretches(x, pe(e_edge) - py),
        elastic_max_pressure=emax,
        yielded=pe(pen) > py,
    )


def _cumulative(mesh: HermiteMesh, vals):
    """∫_{x0}^{x_i} v and ∫_{x0}^{x_i} (x_i - x) v at the nodes of ``mesh``, by element
    Gauss sums; ``vals`` has shape ``(k,) + mesh.xg.shape`` (k fields at once), and so
    have the two results but for the last axis, the nodes."""
    # E[j, k, e]: element integrals of v_k with the weights j (w_g, w_g (x_{e+1} - x_g))
    E = np.einsum("jeg,keg->jke", _integral_weights(mesh), vals)
    F = np.zeros(E.shape[1:-1] + (mesh.nodes.size,))
    np.cumsum(E[0], axis=-1, out=F[..., 1:])
    # M(x_{i+1}) = M(x_i) + F(x_i) le + ∫_e (x_{i+1} - x) v
    Mm = np.zeros_like(F)
    np.cumsum(F[..., :-1] * mesh.le + E[1], axis=-1, out=Mm[..., 1:])
    return F, Mm


@functools.lru_cache(maxsize=16)
def _integral_weights(mesh: HermiteMesh) -> np.ndarray:
    """``[w_g, w_g (x_{e+1} - x_g)]``: Gauss weights of ∫_e v dx and ∫_e (x_{e+1} - x) v dx."""
    return np.stack([mesh.wg, mesh.wg * (mesh.nodes[1:, None] - mesh.xg)])


def postprocess(disc: Discretisation, snow: SnowLaw, u: np.ndarray, Mx: float, *,
                Fz: float, My: float, converged: bool, message: str, iterations: int,
                damping=(), method: str = "fem", n_width: int = 41) -> Equilibrium:
    """Fill an :class:`Equilibrium` from the solved nodal dofs (MODEL.md §6)."""
    x = disc.x
    nx = x.size
    post = disc.post
    edge = edge_geometry(disc, u)
    h, phi, psi, a, t, w = edge["h"], edge["phi"], edge["psi"], edge["a"], edge["t"], edge["w"]
    phi_all, a_all, t_all = edge["phi_all"], edge["a_all"], edge["t_all"]
    sec = disc.sec_all
    w_all = sec["half_width"]
    # line force and torque at all points (grid x and post Gauss points) in one go
    r = snow.line_reaction(a_all, t_all, w_all)
    s0, s1 = disc.shape_all
    fm = np.empty((2, a_all.size))
    f_all, m_all = fm
    np.add(loads.dead_load(sec["line_density"], phi_all), r.f, out=f_all)
    f_all -= Fz * s0
    f_all -= My * s1
    np.multiply(Mx, s0, out=m_all)
    m_all += r.m
    (Qx, Nint), (Mxx, _) = _cumulative(post, fm[:, nx:].reshape((2,) + post.xg.shape))
    contact_area = float(np.sum(post.wg.ravel() * r.width[nx:]))
    # the contact interval from the contact width: [-w, -w + I0] for t >= 0, [w - I0, w]
    # for t < 0 (contact_bounds, without computing the cut again)
    y_lo = np.where(t < 0.0, w - r.width[:nx], -w)
    y_hi = y_lo + r.width[:nx]
    i0 = disc.i0
    phi_b = edge["phi_b"]
    e_edge, Y = edge["e_edge"], edge["Y"]
    p_edge = snow.pressure(e_edge)
    contact_edge = e_edge > 0
    yy = disc.width_grid(n_width)
    pen = np.multiply(t[:, None], yy)  # e = -(a + t y), in place
    pen += a[:, None]
    np.negative(pen, out=pen)
    pressure = snow.pressure(pen)
    pen_max_all = edge["pen_max_all"]
    psec = snow.max_pressure_section(a_all, t_all, w_all)
    j = int(np.argmax(psec))
    pmax = float(psec[j])
    x_pmax = float(x[j]) if j < nx else float(post.xg.ravel()[j - nx])
    turn_radius = edge["turn_radius"]
    e_w, e_s, e_t = np.interp(disc.waist_points, x, e_edge)
    howe_e = float(e_w - 0.5 * (e_s + e_t))
    fin = [contact_area, pmax, float(h[i0]), float(Qx[-1]), float(Nint[-1]), Mx]
    if converged and not all(np.isfinite(fin)):
        converged, message = False, "non-finite result"
    e_max = float(np.max(pen_max_all))
    ycheck = _yield_check(snow, x, e_max, a_all[nx:], t_all[nx:], w_all[nx:], post.wg.ravel(),
                          pen, e_edge, contact_area)
    depth = edge["depth"]
    if converged and depth > MAX_PENETRATION:
        converged = False
        message = outside_model_message(depth)
    return Equilibrium(
        converged=bool(converged),
        message=message,
        iterations=int(iterations),
        Fz=float(Fz),
        My=float(My),
        Mx=float(Mx),
        edging_angle_deg=math.degrees(phi_b),
        contact_area=contact_area,
        contact_ratio=contact_area / disc.area,
        max_pressure=pmax,
        max_pressure_x=x_pmax,
        turn_radius=turn_radius,
        edge_penetration=howe_e,
        deflection_at_binding=float(h[i0]),
        force_residual=float(Qx[-1]),
        torque_residual=float(Nint[-1]),
        moment_residual=float(Mxx[-1]),
        x=x, h=h, psi=psi, phi=phi, M=Mxx, Q=Qx, N=-Nint, f=f_all[:nx], m=m_all[:nx],
        half_width=w, camber=disc.sec_x["camber"], contact_lo=y_lo, contact_hi=y_hi,
        edge_penetration_x=e_edge, edge_pressure=p_edge, edge_Y=Y, edge_contact=contact_edge,
        y=yy, pressure=pressure,
        method=method, n_elements=disc.mesh.n_elements, k=float(snow.k),
        ski_name=disc.ski.name, damping=list(damping),
        state=_State(disc.mesh.nodes, np.asarray(u).copy(), float(Mx)),
        max_penetration=e_max,
        **({"elastic_max_pressure": pmax} | ycheck),
    )
