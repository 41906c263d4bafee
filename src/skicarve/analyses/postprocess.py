"""Post-processing of a solved equilibrium (docs/model.md §6) into an :class:`Equilibrium`
whose fields are computed on first access, by group: the loaded edge and its circle
(:mod:`~skicarve.analyses.edge`), the loads, Q, M, N and the global balance
(:mod:`~skicarve.analyses.fields`), the yield check, the pressure field, the status.

References
----------
.. [1] P. Kaps, M. Mössner, W. Nachbauer, R. Stenberg, "Pressure distribution
   under a ski during carved turns", Science and Skiing II, 2001.
"""

from __future__ import annotations

import dataclasses
import logging
import math

import numpy as np

from ..model.snow import SnowLaw
from ..solvers.backend import Backend
from ..solvers.discretisation import Discretisation

# (the edge geometry and the load integrals lived here before issue 13 split them out)
from .edge import N_FIT_POINTS as N_FIT_POINTS
from .edge import EdgeGeometry as EdgeGeometry
from .edge import edge_geometry as edge_geometry
from .fields import (
    _final_status,
    _howe_penetration,
    _load_integrals,
    _max_pressure,
    _penetration,
    _yield_area,
    _yield_margin,
    _yielded,
)
from .result import CONVERGED, Equilibrium, Method, _State

logger = logging.getLogger(__name__)


def postprocess(
    disc: Discretisation,
    snow: SnowLaw,
    u: np.ndarray,
    Mx: float,
    *,
    Fz: float,
    My: float,
    status: int,
    message: str,
    iterations: int,
    damping=(),
    method: Method = "fem",
    n_width: int = 41,
    split: bool = True,
    backend: Backend = "auto",
    ski_name: str = "",
    check=None,
    edge: EdgeGeometry | None = None,
) -> Equilibrium:
    """An :class:`Equilibrium` of the solved nodal dofs (docs/model.md §6), its fields
    computed on first access.

    The integrals of the loads (Q, M, N, the residuals, the contact area) use the
    contact-aware rule of :func:`skicarve.solvers.fem.split_rule` on the half elements
    when ``split`` (the solver split some element); otherwise the plain rule of the half
    elements is within the budget already (their errors are a quarter of the
    solver's). ``check(eq) -> (status, message)`` is the caller's a-posteriori check of
    the status (after the checks here: finite, inside the model); ``edge`` the
    :func:`edge_geometry` of ``u`` if known.

    The fields come in groups, each computed, all at once, when one of them is first
    read (:class:`_LazyEquilibrium`): the solver's scalars and ``x`` at once; the edge
    geometry (h, φ, the loaded edge, the turn radius); the loads (Q, M, N, f, m, the
    contact); the largest pressure; the yield check's margin (from the deepest
    penetration alone: what a diagram's verdict reads); the area and stretches where the
    snow yields; the pressure field across the width (and where it yielded); the groove
    law's re-integrated balance (k_u = inf); the status, which needs the edge, the loads
    (the balance), the largest pressure and the re-integrated balance. A turn, sweep or
    diagram that reads only some fields pays for only their groups.
    """
    lazy = _Lazy(disc, snow, np.asarray(u), float(Mx), float(Fz), float(My), int(status), message)
    lazy.options = (n_width, split, backend, check)
    lazy.cache["edge"] = edge
    eq = object.__new__(_LazyEquilibrium)
    eq.__dict__.update(
        iterations=int(iterations),
        Fz=float(Fz),
        My=float(My),
        Mx=float(Mx),
        x=disc.x,
        camber=disc.sec_x["camber"],
        method=method,
        n_elements=disc.mesh.n_elements,
        k=float(snow.k),
        ski_name=ski_name,
        damping=list(damping),
        state=_State(disc.mesh.nodes, np.asarray(u).copy(), float(Mx)),
        _lazy=lazy,
        shear_strength=None if snow.shear_strength is None else float(snow.shear_strength),
    )
    return eq


class _Lazy:
    """The inputs of a :class:`_LazyEquilibrium` and the groups of its fields computed so
    far (:func:`postprocess`)."""

    __slots__ = ("disc", "snow", "u", "Mx", "Fz", "My", "status", "message", "options", "cache")

    def __init__(self, disc, snow, u, Mx, Fz, My, status, message):
        self.disc, self.snow, self.u, self.Mx, self.Fz, self.My = disc, snow, u, Mx, Fz, My
        self.status, self.message = status, message
        self.options: tuple = (41, True, "auto", None)  # (n_width, split, backend, check)
        self.cache: dict = {}

    def edge(self) -> EdgeGeometry:
        e = self.cache.get("edge")
        if e is None:
            e = self.cache["edge"] = edge_geometry(self.disc, self.u, backend=self.options[2])
        return e

    def loads(self):
        out = self.cache.get("loads")
        if out is None:
            _, split, backend, _ = self.options
            out = self.cache["loads"] = _load_integrals(
                self.disc, self.snow, self.u, self.Mx, self.Fz, self.My, self.edge(), split, backend
            )
        return out

    def group(self, name: str) -> dict:
        """The fields of group ``name`` (:data:`_GROUP_OF`)."""
        return _GROUPS[name](self)


def _edge_fields(lz: _Lazy) -> dict:
    edge = lz.edge()
    disc = lz.disc
    return dict(
        h=edge.h,
        psi=edge.psi,
        phi=edge.phi,
        half_width=edge.w,
        edging_angle_deg=math.degrees(edge.phi_b),
        turn_radius=edge.turn_radius,
        deflection_at_binding=float(edge.h[disc.i0]),
        edge_penetration_x=edge.e_edge,
        edge_Y=edge.Y,
        edge_contact=edge.e_edge > 0,
        edge_penetration=_howe_penetration(disc, edge.e_edge),
    )


def _load_fields(lz: _Lazy) -> dict:
    disc = lz.disc
    nx = disc.x.size
    edge = lz.edge()
    r, (f_all, m_all), (Qx, Nint, Mxx), contact_area = lz.loads()
    # the contact interval from the contact width: [-w, -w + I0] for t >= 0, [w - I0, w]
    # for t < 0 (contact_bounds, without computing the cut again)
    y_lo = np.where(edge.t < 0.0, edge.w - r.width[:nx], -edge.w)
    return dict(
        contact_area=contact_area,
        contact_ratio=contact_area / disc.area,
        force_residual=float(Qx[-1]),
        torque_residual=float(Nint[-1]),
        moment_residual=float(Mxx[-1]),
        M=Mxx,
        Q=Qx,
        N=-Nint,
        f=f_all[:nx],
        m=m_all[:nx],
        contact_lo=y_lo,
        contact_hi=y_lo + r.width[:nx],
    )


def _pmax_fields(lz: _Lazy) -> dict:
    edge = lz.edge()
    pmax, x_pmax = _max_pressure(lz.disc, lz.snow, edge)
    return dict(max_pressure=pmax, max_pressure_x=x_pmax, max_penetration=float(np.max(edge.pen_max_all)))


def _yield_fields(lz: _Lazy, eq) -> dict:
    """The yield check's margin (and the elastic largest pressure): what a diagram's
    verdict reads, from the deepest penetration alone."""
    defaults = dict(
        yield_pressure=None,
        yield_exceeded=False,
        yield_margin=None,
        elastic_max_pressure=eq.max_pressure,
    )
    return defaults | _yield_margin(lz.snow, eq.max_penetration)


def _yield_area_fields(lz: _Lazy, eq) -> dict:
    """The yield check's area, share and stretches (without the pressure field across
    the width)."""
    disc = lz.disc
    nx = disc.x.size
    edge = lz.edge()
    area = _yield_area(
        lz.snow,
        disc.x,
        edge.a_all[nx:],
        edge.t_all[nx:],
        disc.sec_all["half_width"][nx:],
        disc.post.wg.ravel(),
        edge.e_edge,
        eq.contact_area,
    )
    return dict(yield_area=0.0, yield_share=0.0, yield_stretches=[]) | area


def _pressure_fields(lz: _Lazy, eq) -> dict:
    """The pressure field across the width and where it yielded."""
    snow = lz.snow
    edge = lz.edge()
    yy = lz.disc.width_grid(lz.options[0])
    pen = _penetration(edge.a, edge.t, yy)
    edge_pressure = snow.pressure(edge.e_edge)
    return dict(y=yy, pressure=snow.pressure(pen), edge_pressure=edge_pressure, yielded=_yielded(snow, pen))


def _status_fields(lz: _Lazy, eq) -> dict:
    fin = [
        eq.contact_area,
        eq.max_pressure,
        eq.deflection_at_binding,
        eq.force_residual,
        eq.torque_residual,
        lz.Mx,
    ]
    status, message = _final_status(lz.status, lz.message, all(np.isfinite(fin)), lz.edge().depth)
    check = lz.options[3]
    if check is not None:
        object.__setattr__(eq, "status", status)  # (what the check reads)
        object.__setattr__(eq, "message", message)
        status, message = check(eq)
    if status != CONVERGED:
        logger.warning("equilibrium did not converge: %s", message)
    return dict(status=int(status), message=message)


#: The lazy groups of :class:`_LazyEquilibrium`: field name -> group name.
_GROUP_FIELDS = {
    "edge": (
        "h psi phi half_width edging_angle_deg turn_radius deflection_at_binding edge_penetration_x "
        "edge_Y edge_contact edge_penetration"
    ),
    "loads": (
        "contact_area contact_ratio force_residual torque_residual moment_residual M Q N f m "
        "contact_lo contact_hi"
    ),
    "pmax": "max_pressure max_pressure_x max_penetration",
    "yield": "yield_pressure yield_exceeded yield_margin elastic_max_pressure",
    "yield_area": "yield_area yield_share yield_stretches",
    "pressure": "y pressure edge_pressure yielded",
    "status": "status message",
    # the groove law's independent balance check (k_u = inf; analyses.groove_balance), done
    # when first read (the status reads it)
    "reintegration": "reintegrated_force_residual",
}
_GROUP_OF = {f: g for g, names in _GROUP_FIELDS.items() for f in names.split()}


def _reintegration_fields(lz: _Lazy) -> dict:
    """The groove law's re-integrated balance (None for any other law, or k_u finite)."""
    info = getattr(lz.snow, "info", None)
    return dict(reintegrated_force_residual=getattr(info, "reintegrated_force_residual", None))


_GROUPS = {
    "edge": _edge_fields,
    "loads": _load_fields,
    "pmax": _pmax_fields,
    "reintegration": _reintegration_fields,
}


class _LazyField:
    """A field of :class:`_LazyEquilibrium` until it is computed (then the instance's own
    attribute hides it): computes its group on first access."""

    __slots__ = ("name",)

    def __init__(self, name: str):
        self.name = name

    def __get__(self, obj, objtype=None):
        if obj is None:
            return self
        return obj._compute(self.name)


class _LazyEquilibrium(Equilibrium):
    """An :class:`Equilibrium` whose fields are computed on first access (by group, see
    :func:`postprocess`) and then stored like any field; frozen as the rest.

    Copies (:func:`copy.copy`, pickling) compute every field and are plain
    :class:`Equilibrium` objects.
    """

    def _compute(self, name: str):
        lazy = self.__dict__.get("_lazy")
        if lazy is None:  # (built by dataclasses.replace: every field given)
            raise AttributeError(name)
        group = _GROUP_OF[name]
        fn = _GROUPS.get(group)
        self.__dict__.update(fn(lazy) if fn is not None else _DEPENDENT[group](lazy, self))
        return self.__dict__[name]

    def materialise(self) -> Equilibrium:
        """A plain :class:`Equilibrium` with every field computed."""
        return Equilibrium(**{f.name: getattr(self, f.name) for f in dataclasses.fields(Equilibrium)})

    def __reduce__(self):
        return (_rebuild, ({f.name: getattr(self, f.name) for f in dataclasses.fields(Equilibrium)},))

    def __copy__(self):
        return self.materialise()


for _name in _GROUP_OF:
    setattr(_LazyEquilibrium, _name, _LazyField(_name))


_DEPENDENT = {
    "yield": _yield_fields,
    "yield_area": _yield_area_fields,
    "pressure": _pressure_fields,
    "status": _status_fields,
}


def _rebuild(values: dict) -> Equilibrium:
    """The unpickled :class:`_LazyEquilibrium`: a plain Equilibrium of its fields."""
    return Equilibrium(**values)
