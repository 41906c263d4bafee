"""The result of :func:`skicarve.carving_limit`: :class:`CarvingLimit`, and what stops
carving (:data:`LIMITS`, the codes :data:`CARVING_LIMIT_STATUS`).

Imported from :mod:`skicarve.analyses.limits` (and :mod:`skicarve`) under the same names.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from .._format import html_table, text_table
from .turn import MAX_EDGING_DEG, Turn

#: What stops carving (:attr:`CarvingLimit.limited_by`).
LimitedBy = Literal[
    "yield", "skiing-equation", "equilibrium", "yield-at-every-speed", "no-carved-turn", "shear"
]

#: What stops carving, as reported in :attr:`CarvingLimit.limited_by`; in this order,
#: the keys are the codes 0, 1, ... of :attr:`CarvingLimit.status`.
LIMITS: dict[LimitedBy, str] = {
    "yield": "the snow yields (max pressure reaches p_y)",
    "skiing-equation": "the skiing equation (the edging angle needed passes "
    f"{MAX_EDGING_DEG:g}° or the equation has no root)",
    "equilibrium": "no equilibrium of the ski on the snow",
    "yield-at-every-speed": "the snow gives way (yield or shear) at every speed at which a carved "
    "turn exists",
    "no-carved-turn": "no carved turn at any speed",
    "shear": "the groove wall shears off (the lateral force reaches its shear capacity)",
}


#: :attr:`CarvingLimit.status`: the code of each :data:`LIMITS` key (scipy style).
CARVING_LIMIT_STATUS: dict[int, str] = dict(enumerate(LIMITS.values()))

__all__ = ["CARVING_LIMIT_STATUS", "LIMITS", "CarvingLimit", "LimitedBy"]


@dataclass(frozen=True, eq=False)
class CarvingLimit:
    """Result of :func:`carving_limit`. SI units. Frozen.

    Attributes
    ----------
    speed : float or None
        Highest speed [m/s] up to which the carved turn keeps max p ≤ p_y and the
        lateral force within the groove wall's shear capacity (the criteria in use;
        None when the snow gives way at every speed, or no carved turn exists).
    limited_by : str
        One of :data:`LIMITS`: ``"yield"`` when p_y is reached first, ``"shear"``
        when the groove wall shears off first, ``"skiing-equation"`` or
        ``"equilibrium"`` when carving ends before the snow gives way,
        ``"yield-at-every-speed"`` (either criterion), ``"no-carved-turn"``. The same
        as a number: :attr:`status` (the table :data:`CARVING_LIMIT_STATUS`).
    max_pressure : float or None
        max k e [Pa] of the turn at ``speed``.
    yield_pressure : float or None
        p_y [Pa] (None: the pressure criterion is not used).
    shear_strength : float or None
        S_f [Pa] (None: the shear criterion is not used).
    criterion : str
        "both", "pressure" or "shear", as asked.
    skiing_equation_limit : float
        Speed [m/s] at which the skiing equation loses its root (Eq. 12).
    carving_speed_max : float or None
        Highest speed [m/s] found with a carved equilibrium turn.
    carving_speed_min : float or None
        Lowest speed [m/s] with a carved turn (above 0 when gravity alone turns the
        skier at low speed, β < 90°).
    turn : Turn or None
        The turn at ``speed``.
    evaluations : int
        Carved turns computed.
    message : str

    Examples
    --------
    >>> import skicarve as sc
    >>> lim = sc.carving_limit(
    ...     sc.builtin_ski("A"), sc.snow_preset("medium"), mass=80, slope_deg=20, traverse_deg=45
    ... )
    >>> print(f"{lim.speed:.2f} m/s; the skiing equation allows up to {lim.skiing_equation_limit:.1f} m/s")
    6.62 m/s; the skiing equation allows up to 12.3 m/s
    >>> lim.limited_by, round(lim.max_pressure / lim.yield_pressure, 2), round(lim.shear_margin, 2)
    ('yield', 1.0, 0.32)
    """

    speed: float | None
    limited_by: LimitedBy
    max_pressure: float | None
    yield_pressure: float | None
    skiing_equation_limit: float
    carving_speed_max: float | None
    carving_speed_min: float | None
    turn: Turn | None = field(repr=False)
    evaluations: int
    message: str
    mass: float = 0.0
    slope_deg: float = 0.0
    traverse_deg: float = 0.0
    shear_strength: float | None = None
    criterion: str = "both"

    @property
    def status(self) -> int:
        """:attr:`limited_by` as a code: 0 the snow yields (a limit speed within carving),
        1 to 4 the other keys of :data:`LIMITS` in order, 5 the groove wall shears off
        (a limit speed within carving)."""
        return list(LIMITS).index(self.limited_by)

    @property
    def shear_margin(self) -> float | None:
        """L / C of the turn at ``speed`` (None without a turn or a shear strength)."""
        return None if self.turn is None else self.turn.shear_margin

    @property
    def yield_margin(self) -> float | None:
        """max k e / p_y of the turn at ``speed`` (None without a turn or a p_y)."""
        if self.turn is None or self.yield_pressure is None:
            return None
        return self.turn.equilibrium.elastic_max_pressure / self.yield_pressure

    def __repr__(self) -> str:
        v = "no limit speed" if self.speed is None else f"{self.speed:.3f} m/s"
        return (
            f"<CarvingLimit {self.mass:g} kg, slope {self.slope_deg:g}°, traverse "
            f"{self.traverse_deg:g}°: {v}, limited by {self.limited_by} "
            f"({self._snow_text()}, {self.evaluations} turns)>"
        )

    def _snow_text(self) -> str:
        parts = []
        if self.yield_pressure is not None:
            parts.append(f"p_y = {self.yield_pressure / 1e3:.0f} kPa")
        if self.shear_strength is not None:
            parts.append(f"S_f = {self.shear_strength / 1e3:.0f} kPa")
        return ", ".join(parts)

    def table(self) -> str:
        """:meth:`summary` as a two-column text table (name, value)."""
        return text_table(self.summary(), title="Carving limit")

    def _repr_html_(self) -> str:
        return html_table(self.summary(), title="Carving limit")

    def summary(self) -> dict:
        """Scalars with units in the keys (the CLI's table and CSV)."""
        return {
            "traverse_deg": self.traverse_deg,
            "limit_speed_m_s": self.speed,
            "limited_by": self.limited_by,
            "max_pressure_kPa": None if self.max_pressure is None else self.max_pressure / 1e3,
            "yield_pressure_kPa": None if self.yield_pressure is None else self.yield_pressure / 1e3,
            "yield_margin": self.yield_margin,
            "shear_strength_kPa": None if self.shear_strength is None else self.shear_strength / 1e3,
            "lateral_force_N": None if self.turn is None else self.turn.lateral_force,
            "shear_capacity_N": None if self.turn is None else self.turn.shear_capacity,
            "shear_margin": self.shear_margin,
            "turn_radius_m": None if self.turn is None else self.turn.radius,
            "edging_angle_deg": None if self.turn is None else self.turn.edging_angle_deg,
            "skiing_equation_limit_m_s": self.skiing_equation_limit,
            "carving_speed_min_m_s": self.carving_speed_min,
            "carving_speed_max_m_s": self.carving_speed_max,
            "evaluations": self.evaluations,
        }
