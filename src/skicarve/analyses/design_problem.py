"""The design problem of :func:`skicarve.analyses.design.design`: the free parameters
(:data:`PARAMETERS`), the quantities a target constrains (:data:`QUANTITIES`), a target
(:class:`DesignTarget`) and the problem (:class:`DesignProblem`: bounds, targets, skier,
slope, snow and the base ski's other catalogue numbers).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from .._errors import InputError, check_finite_range, short
from ..model.catalogue import catalogue_ski
from ..model.ski import Ski
from ..model.skier import SKIER_MASS_RANGE, SLOPE_RANGE_DEG
from ..model.snow import SnowLaw

#: Design variables: name -> (catalogue_ski argument, default lower, upper bound, unit).
PARAMETERS: dict[str, tuple[str, float, float, str]] = {
    "sidecut_radius": ("sidecut_radius", 10.0, 30.0, "m"),
    "waist_width": ("waist_width", 0.060, 0.095, "m"),
    "EI_max": ("EI_max", 300.0, 1500.0, "N m²"),
    "EI_decay": ("EI_decay_exponent", 0.5, 3.0, ""),
    "camber": ("camber_height", 0.0, 0.008, "m"),
    "GJ_ratio": ("GJ_ratio", 0.6, 2.5, ""),
}

#: Quantities a target can constrain, with their units; those measured in a turn.
QUANTITIES = {
    "turn_radius": "m",
    "pressure_ratio": "",
    "contact_ratio": "",
    "shear_margin": "",
    "carving_speed": "m/s",
    "mass": "kg",
    "swing_weight": "kg m²",
}
#: The values each quantity can take (lower bound, upper bound, lower bound open): a
#: target outside them cannot be met, and the optimiser reported one as "feasible" with
#: a miss (a turn radius of -12 m, a mass of -2 kg; user trial).
QUANTITY_RANGES: dict[str, tuple[float, float, bool]] = {
    "turn_radius": (0.0, 1e9, True),
    "pressure_ratio": (0.0, 1e9, False),
    "contact_ratio": (0.0, 1.0, False),
    "shear_margin": (0.0, 1e9, False),
    "carving_speed": (0.0, 1e9, True),
    "mass": (0.0, 1e9, True),
    "swing_weight": (0.0, 1e9, True),
}
#: The fastest turn a target can be measured in [m/s]: that of :func:`skicarve.carved_turn`
#: (a faster one was accepted here and refused by the turn, naming no target).
MAX_SPEED = 60.0
TURN_QUANTITIES = ("turn_radius", "pressure_ratio", "contact_ratio", "shear_margin", "carving_speed")


@dataclass(frozen=True)
class DesignTarget:
    """One target or constraint of a design (also ``skicarve.analyses.design.Target``).

    Parameters
    ----------
    quantity : str
        A key of :data:`QUANTITIES`.
    value : float, optional
        Meet this value (a least-squares target, relative miss).
    min, max : float, optional
        Keep the quantity in this range (constraints); either or both. ``carving_speed``
        takes ``min`` only.
    speed : float, optional
        Speed [m/s] of the turn it is measured in (turn quantities; ``carving_speed``
        uses ``min`` as the speed).
    traverse_deg : float
        Traverse angle [deg] of that turn (default 90, the fall line).
    """

    quantity: str
    value: float | None = None
    min: float | None = None
    max: float | None = None
    speed: float | None = None
    traverse_deg: float = 90.0

    def __post_init__(self):
        if self.quantity not in QUANTITIES:
            raise InputError(
                "target", f"unknown quantity {short(self.quantity)}; expected {', '.join(QUANTITIES)}"
            )
        q = self.quantity
        lo, hi, lo_open = QUANTITY_RANGES[q]
        for name in ("value", "min", "max"):
            v = getattr(self, name)
            if v is not None:
                # a min at the bound itself is no constraint, but a meaningful one
                is_open = lo_open and name != "min"
                v = check_finite_range(f"{q}.{name}", v, lo, hi, QUANTITIES[q], lo_open=is_open)
                object.__setattr__(self, name, v)
        if self.speed is not None:
            object.__setattr__(self, "speed", check_finite_range(f"{q}.speed", self.speed, -1e9, 1e9, "m/s"))
        object.__setattr__(
            self, "traverse_deg", check_finite_range(f"{q}.traverse", self.traverse_deg, 0.0, 180.0, "deg")
        )
        if self.value is None and self.min is None and self.max is None:
            raise InputError(q, "give a value, a min or a max")
        if self.value is not None and (self.min is not None or self.max is not None):
            raise InputError(q, "give either a value or a range (min, max), not both")
        if self.min is not None and self.max is not None and self.min > self.max:
            raise InputError(q, f"min {self.min:g} is above max {self.max:g}")
        if q == "carving_speed":
            if self.value is not None or self.max is not None or self.min is None:
                raise InputError(q, "takes min only (the carving limit at least min m/s)")
            check_finite_range(f"{q}.min", self.min, 0.0, MAX_SPEED, "m/s", lo_open=True)
        elif q in TURN_QUANTITIES:
            if self.speed is None:
                raise InputError(f"{q}.speed", "is required: the speed [m/s] of the turn it is measured in")
            check_finite_range(f"{q}.speed", self.speed, 0.0, MAX_SPEED, "m/s", lo_open=True)

    @property
    def turn_key(self) -> tuple[float, float] | None:
        """(speed, traverse) of the turn this target is measured in, or None."""
        if self.quantity == "carving_speed":
            return (float(self.min), self.traverse_deg)  # type: ignore[arg-type]
        if self.quantity in TURN_QUANTITIES:
            return (float(self.speed), self.traverse_deg)  # type: ignore[arg-type]
        return None

    @property
    def label(self) -> str:
        where = ""
        if self.quantity == "carving_speed":
            where = f" at β {self.traverse_deg:g}°"
        elif self.turn_key is not None:
            where = f" at {self.speed:g} m/s, β {self.traverse_deg:g}°"
        if self.value is not None:
            want = f"= {self.value:g}"
        else:
            want = " and ".join(
                s
                for s in (
                    (f"≥ {self.min:g}" if self.min is not None else ""),
                    (f"≤ {self.max:g}" if self.max is not None else ""),
                )
                if s
            )
        return f"{self.quantity}{where} {want} {QUANTITIES[self.quantity]}".rstrip()


#: The short name used inside this module.
Target = DesignTarget


@dataclass(frozen=True, eq=False)
class DesignProblem:
    """What to design: the free parameters with their bounds, the targets, the skier,
    slope and snow, and the base ski's other catalogue numbers.

    Parameters
    ----------
    bounds : mapping name -> (lo, hi)
        Free parameters (keys of :data:`PARAMETERS`) and their bounds (SI).
    targets : sequence of Target
    snow : SnowLaw
        With a yield pressure for ``pressure_ratio`` and ``carving_speed``, a shear
        strength for ``shear_margin``.
    mass, slope_deg : float
        Skier mass [kg] and slope [deg].
    base : mapping, optional
        Other arguments of :func:`catalogue_ski` (length, widths, ...) and the start
        values of the free parameters (else the middle of their bounds).
    n_elements : int
        Finite elements of each equilibrium (default 100: a design evaluates many skis).
    """

    bounds: Mapping[str, tuple[float, float]]
    targets: Sequence[Target]
    snow: SnowLaw
    mass: float = 80.0
    slope_deg: float = 20.0
    base: Mapping[str, object] = field(default_factory=dict)
    n_elements: int = 100

    def __post_init__(self):
        if not self.bounds:
            raise InputError("bounds", "give at least one free parameter")
        clean = {}
        for name, b in self.bounds.items():
            if name not in PARAMETERS:
                raise InputError(
                    "parameter", f"unknown parameter {short(name)}; expected {', '.join(PARAMETERS)}"
                )
            try:
                lo, hi = (float(v) for v in b)
            except (TypeError, ValueError):
                raise InputError(name, f"expected bounds (lo, hi), got {short(b)}") from None
            if not (math.isfinite(lo) and math.isfinite(hi)):
                raise InputError(name, f"bounds must be finite, got ({lo:g}, {hi:g})")
            if lo >= hi:
                raise InputError(name, f"lower bound {lo:g} is not below the upper bound {hi:g}")
            clean[name] = (lo, hi)
        object.__setattr__(self, "bounds", clean)
        if not self.targets:
            raise InputError("targets", "give at least one target")
        for t in self.targets:
            if not isinstance(t, Target):
                raise InputError("targets", f"expected Target, got {type(t).__name__}")
            if t.quantity in ("pressure_ratio", "carving_speed") and self.snow.yield_pressure is None:
                raise InputError(
                    t.quantity, "needs a snow with a yield pressure (a preset, or --yield-pressure)"
                )
            if t.quantity == "shear_margin" and self.snow.shear_strength is None:
                raise InputError(
                    t.quantity, "needs a snow with a shear strength (a preset, or --shear-strength)"
                )
        for key in self.base:
            args = {a for a, *_ in PARAMETERS.values()}
            if key in {PARAMETERS[n][0] for n in clean}:
                continue
            if key in args or key in _CATALOGUE_ARGS:
                continue
            raise InputError("base", f"unknown catalogue number {short(key)}")
        mass = check_finite_range("mass", self.mass, *SKIER_MASS_RANGE, "kg", lo_open=True)
        object.__setattr__(self, "mass", mass)
        object.__setattr__(
            self, "slope_deg", check_finite_range("slope_deg", self.slope_deg, *SLOPE_RANGE_DEG, "deg")
        )

    @property
    def names(self) -> list[str]:
        return list(self.bounds)

    def to_unit(self, params: Mapping[str, float]) -> np.ndarray:
        return np.array([(params[n] - lo) / (hi - lo) for n, (lo, hi) in self.bounds.items()])

    def from_unit(self, u: np.ndarray) -> dict[str, float]:
        return {
            n: lo + float(ui) * (hi - lo) for ui, (n, (lo, hi)) in zip(u, self.bounds.items(), strict=True)
        }

    def start(self) -> dict[str, float]:
        out = {}
        for n, (lo, hi) in self.bounds.items():
            v = self.base.get(PARAMETERS[n][0], self.base.get(n))
            out[n] = 0.5 * (lo + hi) if v is None else min(max(float(v), lo), hi)  # type: ignore[arg-type]
        return out

    def contact_share(self, u: np.ndarray) -> float:
        """L / length of the design at ``u``, L = sqrt(8 D R) (Eq. 1, 2), without building it."""
        kw = {**_DEFAULTS, **{k: v for k, v in self.base.items() if k not in self.bounds}}
        kw.update({PARAMETERS[n][0]: v for n, v in self.from_unit(u).items()})
        D = (float(kw["tip_width"]) + float(kw["tail_width"]) - 2.0 * float(kw["waist_width"])) / 4.0  # type: ignore[arg-type]
        return math.sqrt(max(8.0 * D * float(kw["sidecut_radius"]), 0.0)) / float(kw["length"])  # type: ignore[arg-type]

    def ski(self, params: Mapping[str, float], name: str = "design") -> Ski:
        """The catalogue ski of these parameter values."""
        kw = {k: v for k, v in self.base.items() if k not in self.bounds}
        kw.update({PARAMETERS[n][0]: v for n, v in params.items()})
        kw.setdefault("name", name)
        return catalogue_ski(**kw)  # type: ignore[arg-type]


def _catalogue_defaults() -> dict:
    import inspect

    sig = inspect.signature(catalogue_ski)
    return {k: p.default for k, p in sig.parameters.items() if p.default is not inspect.Parameter.empty}


_DEFAULTS = _catalogue_defaults()

_CATALOGUE_ARGS = (
    "length", "tip_width", "waist_width", "tail_width", "sidecut_radius", "camber_height", "tip_rise",
    "tail_rise", "EI_max", "EI_end_ratio", "EI_plate_half_length", "EI_decay_exponent", "GJ_ratio", "mass",
    "thickness_max", "thickness_end", "mount_offset", "n_stations", "name", "flex",
)  # fmt: skip
