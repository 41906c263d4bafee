"""The result of an equilibrium: :class:`Equilibrium`, its warm-start state and its verdict.

References
----------
.. [1] P. Kaps, M. Mössner, W. Nachbauer, R. Stenberg, "Pressure distribution
   under a ski during carved turns", Science and Skiing II, 2001.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Literal

import numpy as np

from .._format import html_table, text_table
from ..model.shear import edge_shear_capacity, groove_wall_area
from .skid import CANNOT_TELL, shear_margin, skid_status, skid_verdict

#: Deepest depth [m] below the snow surface (penetration times cos φ) the model
#: stands for. A ski 10 cm deep in the snow
#: ploughs it with binding and boot, and the piste surface is no longer a plane
#: half space: results beyond it are marked ``converged=False`` ("outside the
#: model"). Only very soft or yielding snow gets there.
MAX_PENETRATION = 0.10

#: The solvers of :func:`skicarve.equilibrium`.
Method = Literal["fem", "shooting", "multiple-shooting"]

#: :attr:`Equilibrium.status`: 0 is success; ``message`` has the details of the case.
EQUILIBRIUM_STATUS: dict[int, str] = {
    0: "converged",
    1: "the solver did not converge (from the start, the default start and by load continuation)",
    2: "no equilibrium: the edging moment exceeds what the snow can resist",
    3: f"outside the model: the ski sinks more than {MAX_PENETRATION:g} m into the snow",
    4: "non-finite result",
    5: "the solution fails the global force balance (lost accuracy of a shooting solution or "
    "of the groove law, or an FE mesh that does not resolve the contact)",
}
CONVERGED, NOT_CONVERGED, MX_TOO_LARGE, OUTSIDE_MODEL, NON_FINITE, UNBALANCED = range(6)


@dataclass(frozen=True, eq=False)
class Equilibrium:
    """Result of :func:`equilibrium`. All fields in SI units.

    The scalars come first, then the arrays along ``x`` (shape (nx,)), the pressure
    field on the grid ``x`` × ``y`` (shape (nx, ny)) and the yield check (when the
    snow law has a ``yield_pressure``). ``x``, ``half_width``, ``camber`` and ``y``
    are shared with the cached discretisation and read-only (copy them to edit).
    Frozen: use :func:`dataclasses.replace` for a changed copy.

    Attributes
    ----------
    status : int
        0 when the solver met its tolerance; otherwise a key of :data:`EQUILIBRIUM_STATUS`
        (``converged``, a property, is ``status == 0``).
    message : str
        What the solver says (the reason of a failure, with the numbers of the case).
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
    x : ndarray, shape (nx,)
        Positions [m] (the FE nodes and element midpoints).
    h, psi, phi : ndarray, shape (nx,)
        Deflection [m], slope h' [-] and torsion angle [rad].
    M, Q, N : ndarray, shape (nx,)
        Bending moment [N m], shear force [N] and torsion moment [N m].
    f, m : ndarray, shape (nx,)
        Total line force [N/m] and line torque [N m/m].
    half_width, camber : ndarray, shape (nx,)
        The ski's w and c [m].
    contact_lo, contact_hi : ndarray, shape (nx,)
        Contact interval in y [m] (equal where there is no contact).
    edge_penetration_x : ndarray, shape (nx,)
        Penetration of the loaded edge [m] (negative: above the snow).
    edge_pressure : ndarray, shape (nx,)
        Pressure at the loaded edge [Pa].
    edge_Y : ndarray, shape (nx,)
        Transverse coordinate of the loaded edge projected on the snow [m].
    edge_contact : ndarray of bool, shape (nx,)
        Where the loaded edge is in contact.
    y : ndarray, shape (nx, ny)
        Transverse positions [m], ``y[i] = eta * w(x[i])`` with eta in [-1, 1].
    pressure : ndarray, shape (nx, ny)
        p(x, y) [Pa].
    yielded : ndarray of bool, shape (nx, ny), or None
        Where the elastic pressure ``k e`` exceeds p_y.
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
    shear_strength : float or None
        Failure shear stress S_f [Pa] of the snow law (None: no shear criterion).
    reintegrated_force_residual : float or None
        Groove law without spring-back (``k_u = inf``), converged: the global force
        balance [N] with the law re-integrated independently on 64 points an element
        (:func:`skicarve.analyses.groove_balance.reintegrated_force_residual`); beyond 1 %
        of the load the message says so. None otherwise. Computed when first read (the
        status and message read it), as the other post-processed fields.
    groove_wall_area, shear_capacity, lateral_force, shear_margin : float
        The shear criterion (properties): the groove wall's area [m²], its capacity
        ``S_f × area`` [N], the lateral force the snow must hold [N] and their ratio
        (see :attr:`shear_capacity`).
    skid_status : int
        The verdict as a code of :data:`skicarve.analyses.skid.SKID_STATUS`: 0 carves,
        1 skids (pressure), 2 skids (shear), 3 cannot tell.

    Examples
    --------
    >>> import skicarve as sc
    >>> res = sc.equilibrium(sc.builtin_ski("A"), Fz=1200, edging_angle_deg=40)
    >>> res.x.shape == res.edge_pressure.shape
    True
    >>> res.pressure.shape == res.y.shape
    True
    >>> print(f"{res.deflection_at_binding * 1e3:.1f} mm at the binding")
    5.3 mm at the binding
    >>> res.verdict()
    'no yield pressure or shear strength given: cannot tell carving from skidding'
    """

    status: int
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
    method: Method = "fem"
    n_elements: int = 0
    k: float = float("nan")
    ski_name: str = ""
    damping: list = field(default_factory=list, repr=False)
    #: the solver state for warm starts (opaque)
    state: _State | None = field(default=None, repr=False)
    yield_pressure: float | None = None
    yield_exceeded: bool = False
    yield_area: float = 0.0
    yield_share: float = 0.0
    yield_margin: float | None = None
    yield_stretches: list = field(default_factory=list)
    elastic_max_pressure: float = float("nan")
    yielded: np.ndarray | None = field(default=None, repr=False)
    max_penetration: float = float("nan")
    shear_strength: float | None = None
    reintegrated_force_residual: float | None = None

    @cached_property
    def groove_wall_area(self) -> float:
        """Area [m²] of the groove wall beside the loaded edge, ``∫ max(e, 0) cos φ dx``
        (:func:`skicarve.model.shear.groove_wall_area`)."""
        depth = self.edge_penetration_x * np.abs(np.cos(self.phi))
        return float(groove_wall_area(self.x, depth))

    @cached_property
    def shear_capacity(self) -> float | None:
        """The edge's shear capacity [N]: the largest lateral force the groove wall holds,
        ``S_f ∫ max(e, 0) cos φ dx`` (:func:`skicarve.model.shear.edge_shear_capacity`);
        None when the snow has no shear strength."""
        if self.shear_strength is None:
            return None
        return float(edge_shear_capacity(self.x, self.edge_penetration_x, self.phi, self.shear_strength))

    @property
    def lateral_force(self) -> float:
        """The lateral force the snow must hold [N]: the component of the skier's force
        Fz, applied normal to the running surface at the binding, parallel to the snow
        surface and across the ski, ``Fz sin φ(0)``. (A :class:`~skicarve.Turn` uses its
        L of Eq. 10 instead; without angulation the two are equal.)"""
        return self.Fz * math.sin(math.radians(self.edging_angle_deg))

    @property
    def shear_margin(self) -> float | None:
        """lateral_force / shear_capacity [-]; above 1 the groove wall shears off (None
        without a shear strength)."""
        return shear_margin(self.lateral_force, self.shear_capacity)

    @property
    def skid_status(self) -> int:
        """0 carves, 1 skids (pressure), 2 skids (shear), 3 cannot tell
        (:data:`skicarve.analyses.skid.SKID_STATUS`)."""
        return skid_status(self.yield_margin, self.shear_margin)

    @property
    def yield_x(self) -> tuple[float, float] | None:
        """(first, last) x [m] of the loaded edge where the snow yields, or None."""
        if not self.yield_stretches:
            return None
        return self.yield_stretches[0][0], self.yield_stretches[-1][1]

    def verdict(self) -> str:
        """Plain words: "carves", "skids (pressure) ..." or "skids (shear) ...", with the
        margins (needs a yield pressure or a shear strength)."""
        return yield_verdict(self)

    @property
    def converged(self) -> bool:
        """Whether the solver met its tolerance (``status == 0``)."""
        return self.status == CONVERGED

    @property
    def success(self) -> bool:
        """Alias of ``converged`` (scipy style)."""
        return self.converged

    def __repr__(self) -> str:
        state = "converged" if self.converged else f"status {self.status}: {self.message}"
        r = "no turn radius" if self.turn_radius is None else f"r = {self.turn_radius:.3f} m"
        return (
            f"<Equilibrium {self.ski_name!r} ({self.method}, {self.n_elements} elements): "
            f"{state}; Fz = {self.Fz:.0f} N, edging {self.edging_angle_deg:.2f}°, {r}, "
            f"max pressure {self.max_pressure / 1e3:.1f} kPa, contact "
            f"{self.contact_ratio:.0%}>"
        )

    def table(self) -> str:
        """:meth:`summary` as a two-column text table (name, value)."""
        return text_table(self.summary(), title=f"Equilibrium of {self.ski_name}")

    def _repr_html_(self) -> str:
        return html_table(self.summary(), title=f"Equilibrium of {self.ski_name}")

    def to_xarray(self):
        """The fields along x, the pressure over (x, y/w) and the scalars (attributes) as an
        :class:`xarray.Dataset` (needs xarray: ``pip install 'skicarve[sweep]'``)."""
        from .tidy import equilibrium_dataset

        return equilibrium_dataset(self)

    def to_dataframe(self):
        """The fields along x as a :class:`pandas.DataFrame`, one row per x."""
        from .tidy import equilibrium_frame

        return equilibrium_frame(self)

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


def outside_model_message(depth: float) -> str:
    """Why a result deeper than MAX_PENETRATION is not an equilibrium of the model."""
    limit = MAX_PENETRATION * 1e3
    txt = f"{depth * 1e3:.0f}"
    for digits in range(1, 7):  # enough digits that the depth does not print as the limit
        if float(txt) > limit or not math.isfinite(depth):
            break
        txt = f"{depth * 1e3:.{digits}f}"
    return (
        f"outside the model: the loaded edge sinks {txt} mm deep into the snow, more than the "
        f"{limit:g} mm the model allows; the snow cannot carry this load"
    )


def yield_summary(res: Equilibrium, lateral_force: float | None = None) -> dict:
    """The carve-or-skid scalars with units in the keys: the pressure criterion's (with
    p_y), the shear criterion's (with S_f), the status and the verdict (empty with
    neither). ``lateral_force`` [N] replaces the equilibrium's own (a turn's L)."""
    lat = res.lateral_force if lateral_force is None else lateral_force
    out: dict = {}
    if res.yield_pressure is not None:
        x = res.yield_x
        out |= {
            "yield_pressure_kPa": res.yield_pressure / 1e3,
            "yield_exceeded": bool(res.yield_exceeded),
            "yield_margin": res.yield_margin,
            "yield_area_m2": res.yield_area,
            "yield_share": res.yield_share,
            "yield_from_x_m": None if x is None else x[0],
            "yield_to_x_m": None if x is None else x[1],
        }
    cap = res.shear_capacity
    if res.shear_strength is not None:
        out |= {
            "shear_strength_kPa": res.shear_strength / 1e3,
            "groove_wall_area_m2": res.groove_wall_area,
            "shear_capacity_N": cap,
            "lateral_force_N": lat,
            "shear_margin": shear_margin(lat, cap),
        }
    code = skid_status(res.yield_margin, shear_margin(lat, cap))
    if code != CANNOT_TELL:
        out |= {"skid_status": code, "verdict": yield_verdict(res, lat)}
    return out


def yield_verdict(res: Equilibrium, lateral_force: float | None = None) -> str:
    """ "carves (...)", "skids (pressure) at the edge between x = a and b m (...)" (or
    "at x = a to b and c to d m" when the snow yields in several stretches) or
    "skids (shear) (...)", with the margins (:func:`skicarve.analyses.skid.skid_verdict`);
    ``lateral_force`` [N] replaces the equilibrium's own (a turn's L)."""
    lat = res.lateral_force if lateral_force is None else lateral_force
    where = res.yield_x
    if where is None and res.yield_exceeded:
        where = (res.max_pressure_x, res.max_pressure_x)
    cap = res.shear_capacity
    return skid_verdict(
        res.yield_margin,
        shear_margin(lat, cap),
        yield_x=where,
        lateral_force=lat,
        capacity=cap,
        yield_stretches=res.yield_stretches,
    )
