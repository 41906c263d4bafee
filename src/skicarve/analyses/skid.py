"""Carve or skid: the verdict of the two criteria, as a status code and in words.

Two criteria, each optional (it needs its snow parameter):

* **pressure** (the paper's check [1]_): the elastic pressure ``k e`` passes the yield
  pressure p_y somewhere under the ski; margin ``max k e / p_y``
  (:attr:`Equilibrium.yield_margin`);
* **shear** (lateral): the lateral force the snow must hold passes the shear capacity
  of the groove wall beside the edge, ``C = S_f ∫ max(e, 0) cos φ dx``
  (:func:`skicarve.model.shear.edge_shear_capacity`, after Mössner et al. 2013 [2]_);
  margin ``lateral force / C``.

A margin above 1 fails its criterion. When both fail the verdict is "skids (shear)":
the whole ski slides out, which is more than a stretch of yielded snow under the boot.

References
----------
.. [1] P. Kaps, M. Mössner, W. Nachbauer, R. Stenberg, "Pressure distribution
   under a ski during carved turns", Science and Skiing II, 2001.
.. [2] M. Mössner et al., "Measurement of mechanical properties of snow for
   simulation of skiing", Journal of Glaciology 59 (2013).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

#: Skid status codes (:attr:`Equilibrium.skid_status`, :attr:`Turn.skid_status`) and
#: their meaning; the words of a case are :meth:`Equilibrium.verdict`.
SKID_STATUS: dict[int, str] = {
    0: "carves: the pressure stays below p_y and the groove wall holds the lateral force",
    1: "skids (pressure): the elastic pressure exceeds the yield pressure p_y somewhere",
    2: "skids (shear): the lateral force exceeds the shear capacity of the groove wall",
    3: "cannot tell: the snow has neither a yield pressure nor a shear strength",
}
CARVES, SKIDS_PRESSURE, SKIDS_SHEAR, CANNOT_TELL = range(4)
#: The short names of the codes (the first words of the verdict).
SKID_NAMES = {CARVES: "carves", SKIDS_PRESSURE: "skids (pressure)", SKIDS_SHEAR: "skids (shear)"}


def shear_margin(lateral_force: float, capacity: float | None) -> float | None:
    """``|lateral force| / capacity`` [-] (None without a capacity; inf when the edge
    has no wall but the snow must hold a lateral force; 0 when neither)."""
    if capacity is None:
        return None
    lat = abs(float(lateral_force))
    if capacity > 0.0:
        return lat / capacity
    return math.inf if lat > 0.0 else 0.0


def skid_status(pressure_margin: float | None, shear_margin_: float | None) -> int:
    """The code of :data:`SKID_STATUS` from the two margins (None: criterion not given).

    Examples
    --------
    >>> from skicarve.analyses.skid import skid_status
    >>> skid_status(0.8, 0.5), skid_status(1.2, 0.5), skid_status(1.2, 1.01), skid_status(None, None)
    (0, 1, 2, 3)
    """
    if pressure_margin is None and shear_margin_ is None:
        return CANNOT_TELL
    if shear_margin_ is not None and shear_margin_ > 1.0:
        return SKIDS_SHEAR
    if pressure_margin is not None and pressure_margin > 1.0:
        return SKIDS_PRESSURE
    return CARVES


def _pct(v: float) -> str:
    """ "80% of" or "1.25 x" (then "the ...")."""
    if v <= 1.0:
        return f"{v:.0%} of"
    txt = f"{v:.2f}"
    return f"{v:.4f} x" if txt == "1.00" else f"{txt} x"  # never "1.00 x" for a skid


#: At most this many yield stretches are listed one by one in a verdict.
MAX_LISTED_STRETCHES = 3


def _where(stretches: Sequence[tuple[float, float]]) -> str:
    """ "at x = a to b and c to d m" (up to :data:`MAX_LISTED_STRETCHES` stretches), else
    "in N stretches between x = a and b m"."""
    if len(stretches) > MAX_LISTED_STRETCHES:
        lo, hi = stretches[0][0], stretches[-1][1]
        return f"in {len(stretches)} stretches between x = {lo:+.2f} and {hi:+.2f} m"
    parts = [f"{a:+.2f} to {b:+.2f}" for a, b in stretches]
    return "at x = " + (", ".join(parts[:-1]) + " and " + parts[-1]) + " m"


def skid_verdict(
    pressure_margin: float | None,
    shear_margin_: float | None,
    *,
    yield_x: tuple[float, float] | None = None,
    lateral_force: float | None = None,
    capacity: float | None = None,
    yield_stretches: Sequence[tuple[float, float]] | None = None,
) -> str:
    """The verdict in words: "carves (...)", "skids (pressure) ..." or "skids (shear) ...",
    each with the margins of the criteria that were given.

    Where the snow yields: ``yield_stretches`` (the stretches of the loaded edge, in
    order) when there are several, so that two short stretches at the ends of the ski do
    not read as the whole edge; else ``yield_x`` (first, last).

    Examples
    --------
    >>> from skicarve.analyses.skid import skid_verdict
    >>> skid_verdict(1.5, None, yield_x=(-0.2, 0.3))[:58]
    'skids (pressure) at the edge between x = -0.20 and +0.30 m'
    >>> skid_verdict(1.5, None, yield_stretches=[(-0.77, -0.73), (0.73, 0.77)])[:71]
    'skids (pressure) at the edge at x = -0.77 to -0.73 and +0.73 to +0.77 m'
    """
    code = skid_status(pressure_margin, shear_margin_)
    if code == CANNOT_TELL:
        return "no yield pressure or shear strength given: cannot tell carving from skidding"
    parts = []
    if pressure_margin is not None:
        parts.append(f"max elastic pressure k e {_pct(pressure_margin)} the yield pressure")
    if shear_margin_ is not None:
        txt = f"lateral force {_pct(shear_margin_)} the shear capacity of the groove wall"
        if lateral_force is not None and capacity is not None:
            txt += f" ({abs(lateral_force):.0f} N of {capacity:.0f} N)"
        parts.append(txt)
    detail = "; ".join(parts)
    if code == SKIDS_PRESSURE and yield_stretches is not None and len(yield_stretches) > 1:
        return f"skids (pressure) at the edge {_where(yield_stretches)} ({detail})"
    if code == SKIDS_PRESSURE and yield_stretches:
        yield_x = (yield_stretches[0][0], yield_stretches[-1][1])
    if code == SKIDS_PRESSURE and yield_x is not None:
        return (
            f"skids (pressure) at the edge between x = {yield_x[0]:+.2f} and {yield_x[1]:+.2f} m ({detail})"
        )
    return f"{SKID_NAMES[code]} ({detail})"


#: Which criteria :func:`skicarve.carving_limit` and the carving diagram apply:
#: "both" (those the snow has parameters for), "pressure" or "shear".
CRITERIA = ("both", "pressure", "shear")


class SkidCriteria:
    """The criteria a carving limit applies to a turn: ``margin(turn)`` is the larger of
    the pressure margin ``max k e / p_y`` and the shear margin ``L / C`` (those in use),
    and ``binding(turn)`` names the larger ("yield" or "shear").

    Parameters
    ----------
    yield_pressure, shear_strength : float or None
        p_y and S_f [Pa] of the snow.
    criterion : {"both", "pressure", "shear"}
        "both" uses every criterion the snow has a parameter for.
    """

    def __init__(self, yield_pressure: float | None, shear_strength: float | None, criterion: str = "both"):
        from .._errors import InputError

        if criterion not in CRITERIA:
            raise InputError("criterion", f"expected one of {', '.join(CRITERIA)}, got {criterion!r}")
        py = yield_pressure if yield_pressure is not None and math.isfinite(yield_pressure) else None
        self.yield_pressure = py if criterion in ("both", "pressure") else None
        self.shear_strength = shear_strength if criterion in ("both", "shear") else None
        if criterion == "pressure" and self.yield_pressure is None:
            raise InputError("snow", "the pressure criterion needs a finite yield_pressure (Pa)")
        if criterion == "shear" and self.shear_strength is None:
            raise InputError("snow", "the shear criterion needs a shear_strength (Pa)")
        if self.yield_pressure is None and self.shear_strength is None:
            raise InputError(
                "snow",
                "needs a finite yield_pressure or a shear_strength (Pa): use a preset, e.g. "
                "snow_preset('hard'), or LinearSnow(k, yield_pressure=..., shear_strength=...)",
            )
        self.criterion = criterion

    def margins(self, turn) -> dict[str, float]:
        """{"yield": max k e / p_y, "shear": L / C} of a turn, for the criteria in use."""
        out = {}
        if self.yield_pressure is not None:
            out["yield"] = turn.equilibrium.elastic_max_pressure / self.yield_pressure
        if self.shear_strength is not None:
            m = turn.shear_margin
            out["shear"] = math.inf if m is None else m
        return out

    def margin(self, turn) -> float:
        """The larger margin [-]; above 1 the turn skids."""
        return max(self.margins(turn).values())

    def binding(self, turn) -> str:
        """ "yield" or "shear": the criterion with the larger margin."""
        m = self.margins(turn)
        return max(m, key=m.__getitem__)

    def describe(self, turn) -> str:
        """What fails at this turn, in words with its numbers."""
        if self.binding(turn) == "shear":
            cap = turn.shear_capacity
            return (
                f"the lateral force {abs(turn.lateral_force):.0f} N exceeds the groove wall's shear "
                f"capacity {cap:.0f} N"
            )
        pm = turn.equilibrium.elastic_max_pressure
        assert self.yield_pressure is not None  # binding() is "yield" only with a p_y
        return f"max pressure {pm / 1e3:.0f} kPa exceeds p_y = {self.yield_pressure / 1e3:.0f} kPa"
