"""Skis side by side (:func:`compare`, ``skicarve compare``): the same skier, slope and
snow for every ski, and one table of the numbers a builder compares.

For each ski and snow: the static equilibrium at a common load (the same normal force
and edging angle for every ski), the carved turn along a whole turn (a sweep of the
traverse angle at the skier's speed) and the carving limit per traverse angle (on a
snow with a yield pressure). :class:`SkiComparison` keeps every result, for the plots of
:mod:`skicarve.plotting`; its :attr:`~SkiComparison.table` is a :class:`ComparisonTable`,
one row per ski and snow, that converts to a pandas DataFrame.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from .._errors import InputError, NoCarvedTurnError, check_finite_range, short
from .._format import format_value
from ..model.constants import GRAVITY
from ..model.ski import Ski
from ..model.skier import SKIER_MASS_RANGE, SLOPE_RANGE_DEG
from ..model.snow import SnowLaw
from .equilibrium import equilibrium
from .limits import CarvingLimit, carving_limit
from .result import Equilibrium
from .turn import turn_sweep
from .turn_result import TurnSweep

logger = logging.getLogger(__name__)

#: What a carving limit is limited by where the snow gives way at every speed.
EVERY = "yield-at-every-speed"

#: Traverse angles [deg] of the table's turn radii.
TABLE_ANGLES = (45.0, 90.0, 135.0)

#: Columns of :class:`ComparisonTable` and their units.
COLUMNS: dict[str, str] = {
    "ski": "",
    "snow": "",
    "sidecut_radius_m": "m",
    "contact_length_m": "m",
    "mass_kg": "kg",
    "EI_mean_Nm2": "N m²",
    "contact_ratio": "1",
    "max_pressure_kPa": "kPa",
    "r_45_m": "m",
    "r_90_m": "m",
    "r_135_m": "m",
    "edging_90_deg": "deg",
    "limit_speed_90_m_s": "m/s",
    "limited_by_90": "",
    "limit_speed_min_m_s": "m/s",
    "limit_speed_min_at_deg": "deg",
    "no_carving_speed_deg": "deg",
}


#: How the text and HTML tables show a column: its label and the factor to that unit
#: (the contact ratio in %, as every other text output of the CLI; the CSV, JSON and
#: DataFrame keep the fraction under ``contact_ratio``).
DISPLAY: dict[str, tuple[str, float]] = {"contact_ratio": ("contact_ratio_pct", 100.0)}


def display_cell(name: str, value) -> tuple[str, str]:
    """The label of column ``name`` and ``value`` as the text and HTML tables show them.

    Examples
    --------
    >>> display_cell("contact_ratio", 0.1492), display_cell("r_90_m", 9.1)
    (('contact_ratio_pct', '14.92'), ('r_90_m', '9.1'))
    """
    label, scale = DISPLAY.get(name, (name, 1.0))
    if isinstance(value, float) and scale != 1.0:
        value = value * scale
    return label, format_value(value)


@dataclass(frozen=True)
class ComparisonTable:
    """The numbers of a comparison: one row per (ski, snow), the columns of :data:`COLUMNS`
    (None where a value does not exist: no carved turn at that angle, no limit speed).

    ``contact_ratio`` and ``max_pressure_kPa`` are at the common load; ``r_*_m`` the
    carved turn's radius at 45, 90 and 135° of traverse; ``limit_speed_90_m_s`` the
    carving limit in the fall line (with what limits it), ``limit_speed_min_m_s`` the
    lowest limit speed over the traverse angles computed and ``limit_speed_min_at_deg``
    the angle where it is. Where the snow gives way at every speed at an angle
    (``limited_by`` ``"yield-at-every-speed"``: no speed carves there) its limit speed is
    0 m/s (``limit_speed_90_m_s`` too, at 90°; :attr:`CarvingLimit.speed` is None
    there), and the lowest is 0 m/s at the first such angle; ``no_carving_speed_deg``
    lists those angles (text, e.g. ``"105, 120, 135"``; None where there is none). None
    where no angle has a limit.
    """

    columns: tuple[str, ...]
    rows: tuple[tuple, ...]

    def to_dicts(self) -> list[dict]:
        """The rows as dicts."""
        return [dict(zip(self.columns, r, strict=True)) for r in self.rows]

    def column(self, name: str) -> list:
        """One column as a list."""
        if name not in self.columns:
            raise KeyError(f"{name!r}: the columns are {', '.join(self.columns)}")
        i = self.columns.index(name)
        return [r[i] for r in self.rows]

    def to_dataframe(self):
        """A :class:`pandas.DataFrame` (needs pandas: ``pip install 'skicarve[pandas]'``)."""
        try:
            import pandas as pd
        except ImportError:
            raise ImportError(
                "ComparisonTable.to_dataframe needs pandas: pip install 'skicarve[pandas]'"
            ) from None
        return pd.DataFrame(list(self.rows), columns=list(self.columns))

    def __len__(self) -> int:
        return len(self.rows)

    def __repr__(self) -> str:
        return f"<ComparisonTable {len(self.rows)} rows: {', '.join(self.columns)}>"

    def __getitem__(self, name: str) -> list:
        return self.column(name)

    def text(self) -> str:
        """The table as aligned text with the skis side by side (one column per row)."""
        heads = [f"{r[0]} / {r[1]}" for r in self.rows]
        cells = [[display_cell(c, v)[1] for c, v in zip(self.columns, r, strict=True)] for r in self.rows]
        labels = [display_cell(c, None)[0] for c in self.columns]
        lines = []
        w0 = max(len(c) for c in labels)
        widths = [max(len(h), *(len(c) for c in col)) for h, col in zip(heads, cells, strict=True)]
        lines.append(" " * w0 + "".join(f"  {h:>{w}}" for h, w in zip(heads, widths, strict=True)))
        for k, name in enumerate(labels[2:], start=2):
            vals = "".join(f"  {col[k]:>{w}}" for col, w in zip(cells, widths, strict=True))
            lines.append(f"{name:<{w0}}{vals}")
        return "\n".join(lines)


@dataclass(frozen=True, eq=False)
class SkiComparison:
    """Result of :func:`comparison`: every result of every ski on every snow.

    Attributes
    ----------
    skis : list of Ski
    snows : list of (str, SnowLaw)
        The snows with their labels.
    mass : float
        Skier mass [kg].
    speed : float
        Speed of the turn sweeps [m/s].
    slope_deg : float
        Slope [deg].
    Fz : float
        The common normal force [N] of :attr:`loaded`.
    edging_angle_deg : float
        The common edging angle [deg] of :attr:`loaded`.
    traverse_deg : ndarray
        The traverse angles [deg] of the turn sweeps and of the carving limits.
    loaded : dict
        ``(i_ski, i_snow) -> Equilibrium`` at the common load.
    sweeps : dict
        ``(i_ski, i_snow) -> TurnSweep``.
    limits : dict
        ``(i_ski, i_snow) -> list of CarvingLimit or None`` (one per traverse angle; None
        where the turn does not exist); empty lists for a snow without a yield pressure.
    table : ComparisonTable
    """

    skis: list
    snows: list
    mass: float
    speed: float
    slope_deg: float
    Fz: float
    edging_angle_deg: float
    traverse_deg: np.ndarray
    loaded: dict = field(repr=False)
    sweeps: dict = field(repr=False)
    limits: dict = field(repr=False)
    table: ComparisonTable = field(repr=False)

    def limit_speeds(self, i_ski: int, i_snow: int) -> np.ndarray:
        """The carving-limit speed [m/s] per traverse angle (NaN where there is none)."""
        lims = self.limits[(i_ski, i_snow)]
        return np.array([np.nan if (lm is None or lm.speed is None) else lm.speed for lm in lims], float)


def _labels(snows) -> list[tuple[str, SnowLaw]]:
    if snows is None:
        from ..model.snow import snow_preset

        return [("hard", snow_preset("hard"))]
    if isinstance(snows, (SnowLaw, str)):
        snows = [snows]
    if isinstance(snows, dict):
        items = list(snows.items())
    else:
        items = []
        for s in snows:
            if isinstance(s, str):
                from ..model.snow import snow_preset

                items.append((s, snow_preset(s)))
            else:
                items.append((_snow_label(s), s))
    for label, s in items:
        if not isinstance(s, SnowLaw):
            raise InputError("snows", f"expected snow laws or preset names, got {short(s)} for {label!r}")
    if not items:
        raise InputError("snows", "give at least one snow")
    return items


def _snow_label(s: SnowLaw) -> str:
    py = "" if s.yield_pressure is None else f", p_y {s.yield_pressure / 1e3:.0f} kPa"
    return f"k {s.k:.3g}{py}"


def comparison(
    skis: Sequence[Ski],
    snows=None,
    *,
    mass: float = 80.0,
    speed: float = 10.0,
    slope_deg: float = 20.0,
    traverse_deg: Sequence[float] | None = None,
    Fz: float | None = None,
    edging_angle_deg: float = 45.0,
    n_elements: int = 200,
    progress: Callable[[int, int], None] | None = None,
) -> SkiComparison:
    """Compare skis for one skier on one slope and one or more snows.

    Parameters
    ----------
    skis : sequence of Ski
        At least one (two or more to compare).
    snows : SnowLaw, preset name, sequence of them, or dict label -> SnowLaw, optional
        Default the "hard" preset. The carving limits need a yield pressure.
    mass : float
        Skier mass [kg].
    speed : float
        Speed [m/s] of the turn sweeps.
    slope_deg : float
        Slope [deg].
    traverse_deg : sequence of float, optional
        Traverse angles [deg] of the sweeps and limits; default 0 to 180 by 15, always
        with 45, 90 and 135 (the table's).
    Fz : float, optional
        Common normal force [N]; default 1.5 m g (a turn at 1.5 g, more or less).
    edging_angle_deg : float
        Common edging angle [deg] (default 45).
    n_elements : int
        Finite elements of every equilibrium.
    progress : callable, optional
        ``progress(i, n)`` after each ski and snow.

    Returns
    -------
    SkiComparison

    Examples
    --------
    >>> import skicarve as sc
    >>> from skicarve.analyses.compare import comparison
    >>> c = comparison([sc.builtin_ski("A"), sc.builtin_ski("B")], "hard", traverse_deg=[45, 90, 135])
    >>> [round(r, 1) for r in c.table.column("r_90_m")]
    [10.9, 16.7]
    """
    skis = list(skis)
    if not skis or not all(isinstance(s, Ski) for s in skis):
        raise InputError("skis", "expected a sequence of Ski (at least one)")
    snow_items = _labels(snows)
    mass = check_finite_range("mass", mass, *SKIER_MASS_RANGE, "kg", lo_open=True)
    speed = check_finite_range("speed", speed, 0.0, 100.0, "m/s", lo_open=True)
    slope_deg = check_finite_range("slope_deg", slope_deg, *SLOPE_RANGE_DEG, "deg")
    edging_angle_deg = check_finite_range("edging_angle_deg", edging_angle_deg, 0.0, 89.0, "deg")
    Fz = 1.5 * mass * GRAVITY if Fz is None else check_finite_range("Fz", Fz, 0.0, 1e5, "N", lo_open=True)
    given = np.arange(0.0, 181.0, 15.0) if traverse_deg is None else traverse_deg
    angles = np.array(
        sorted({check_finite_range("traverse_deg", b, 0.0, 180.0, "deg") for b in given} | set(TABLE_ANGLES))
    )
    loaded, sweeps, limits, rows = {}, {}, {}, []
    n, done = len(skis) * len(snow_items), 0
    for i, ski in enumerate(skis):
        for j, (label, snow) in enumerate(snow_items):
            eq = equilibrium(ski, snow, Fz=Fz, edging_angle_deg=edging_angle_deg, n_elements=n_elements)
            sw = turn_sweep(
                ski,
                snow,
                mass=mass,
                speed=speed,
                slope_deg=slope_deg,
                traverse_deg=list(angles),
                n_elements=n_elements,
            )
            lims = _limits(ski, snow, mass, slope_deg, angles, n_elements)
            loaded[(i, j)], sweeps[(i, j)], limits[(i, j)] = eq, sw, lims
            rows.append(_row(ski, label, eq, sw, lims, angles))
            done += 1
            if progress:
                progress(done, n)
    table = ComparisonTable(tuple(COLUMNS), tuple(tuple(r[c] for c in COLUMNS) for r in rows))
    return SkiComparison(
        skis, snow_items, mass, speed, slope_deg, Fz, edging_angle_deg, angles, loaded, sweeps, limits, table
    )


def _limits(ski, snow, mass, slope_deg, angles, n_elements) -> list[CarvingLimit | None]:
    if snow.yield_pressure is None:
        return []
    out: list[CarvingLimit | None] = []
    for b in angles:
        try:
            out.append(carving_limit(ski, snow, mass, slope_deg, float(b), n_elements=n_elements))
        except NoCarvedTurnError as exc:
            logger.info("no carving limit at %g deg: %s", b, exc)
            out.append(None)
    return out


def _turn_at(sw: TurnSweep, beta: float):
    for b, t in zip(sw.traverse_deg, sw.turns, strict=True):
        if math.isclose(b, beta) and t.converged:
            return t
    return None


def _row(ski: Ski, label: str, eq: Equilibrium, sw: TurnSweep, lims, angles) -> dict:
    r: dict[str, object] = {"ski": ski.name, "snow": label}
    r["sidecut_radius_m"] = ski.sidecut_radius
    r["contact_length_m"] = ski.contact_length
    r["mass_kg"] = ski.mass
    r["EI_mean_Nm2"] = ski.mean_EI
    r["contact_ratio"] = eq.contact_ratio if eq.converged else None
    r["max_pressure_kPa"] = eq.max_pressure / 1e3 if eq.converged else None
    for b in TABLE_ANGLES:
        t = _turn_at(sw, b)
        r[f"r_{b:g}_m"] = None if t is None else t.radius
    t90 = _turn_at(sw, 90.0)
    r["edging_90_deg"] = None if t90 is None else t90.edging_angle_deg
    lim90 = next((lm for b, lm in zip(angles, lims, strict=False) if b == 90.0), None)
    r["limit_speed_90_m_s"] = None if lim90 is None else _limit_speed(lim90)
    r["limited_by_90"] = None if lim90 is None else lim90.limited_by
    r["limit_speed_min_m_s"], r["limit_speed_min_at_deg"] = _lowest_limit(angles, lims)
    never = [f"{b:g}" for b, lm in zip(angles, lims, strict=False) if lm and lm.limited_by == EVERY]
    r["no_carving_speed_deg"] = ", ".join(never) if never else None
    return r


def _limit_speed(lim: CarvingLimit) -> float | None:
    """The table's limit speed [m/s] of ``lim``: 0 where the snow gives way at every speed
    (no speed carves), else :attr:`CarvingLimit.speed` (None: no limit found)."""
    return 0.0 if lim.limited_by == EVERY else lim.speed


def _lowest_limit(
    angles: Sequence[float], lims: Sequence[CarvingLimit | None]
) -> tuple[float | None, float | None]:
    """The lowest carving-limit speed [m/s] over the traverse angles and the angle [deg]
    where it is: 0 at the first angle where the snow gives way at every speed (no speed
    carves there), ``(None, None)`` where no angle has a limit.

    Examples
    --------
    >>> from types import SimpleNamespace as L
    >>> held, every = L(speed=4.0, limited_by="yield"), L(speed=None, limited_by="yield-at-every-speed")
    >>> _lowest_limit([45.0, 90.0], [held, None]), _lowest_limit([45.0, 90.0, 135.0], [held, every, every])
    ((4.0, 45.0), (0.0, 90.0))
    """
    # the table's speeds (0 where no speed carves): the least, at the first angle of a tie
    # (the angles are sorted; lims is empty when the snow has no yield pressure)
    found = [
        (v, float(b))
        for b, lm in zip(angles, lims, strict=False)
        if lm and (v := _limit_speed(lm)) is not None
    ]
    return min(found) if found else (None, None)


def compare(skis: Sequence[Ski], snows=None, **kwargs):
    """The table of :func:`comparison`: a :class:`pandas.DataFrame` when pandas is
    installed, else the :class:`ComparisonTable` (whose ``to_dataframe()`` says how to
    install it). The parameters are :func:`comparison`'s.

    Examples
    --------
    >>> import skicarve as sc
    >>> table = sc.compare([sc.builtin_ski("A"), sc.builtin_ski("B")], "hard", traverse_deg=[90])
    >>> list(table["ski"])
    ['ski A (reconstruction)', 'ski B (reconstruction)']
    """
    table = comparison(skis, snows, **kwargs).table
    try:
        return table.to_dataframe()
    except ImportError:
        return table
