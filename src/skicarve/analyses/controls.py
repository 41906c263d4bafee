"""How the simulated skier edges the ski (:func:`skicarve.simulate`'s ``control``).

* :class:`SineEdging`: a prescribed rhythm, ``φ(t) = A sin(2π t / P)``; the edge changes
  where φ passes 0, every half period, so each turn lasts P/2. The skier's balance is
  then implied, not imposed: ``Run.angulation_deg`` reports the angulation
  ``|φ| − atan(|L|/N)`` the skier needs to stay balanced.
* :class:`BalanceEdging`: the paper's balance condition at every instant,
  ``tan(φ − angulation) = L/N`` (Eq. 11 of [1]_ plus angulation), with the lateral force
  L the snow actually gives; the edge changes when the turn's traverse angle β reaches
  ``switch_traverse_deg`` (the new turn then starts at 180° − that angle, as the
  heading is continuous). The edge change itself takes no time (**[choice]**).

References
----------
.. [1] P. Kaps, M. Mössner, W. Nachbauer, R. Stenberg, "Pressure distribution under a
   ski during carved turns", Science and Skiing II, 2001.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .._errors import check_finite_range


@dataclass(frozen=True)
class SineEdging:
    """Edging ``φ(t) = A sin(2π t / P)``: consecutive turns of P/2 each.

    Attributes
    ----------
    amplitude_deg : float
        A [deg], in [0, 85]; 0 runs straight (flat ski) and never changes edges, so it
        needs a ``duration`` rather than a number of turns.
    period_s : float
        P [s], in (0, 60]: one turn to each side.

    Examples
    --------
    >>> from skicarve import SineEdging
    >>> c = SineEdging(amplitude_deg=40, period_s=4)
    >>> round(c.edging_deg(1.0), 6), c.turn_duration
    (40.0, 2.0)
    """

    amplitude_deg: float = 45.0
    period_s: float = 4.0

    def __post_init__(self) -> None:
        a = check_finite_range("amplitude_deg", self.amplitude_deg, 0.0, 85.0, "deg")
        p = check_finite_range("period_s", self.period_s, 0.0, 60.0, "s", lo_open=True)
        object.__setattr__(self, "amplitude_deg", a)
        object.__setattr__(self, "period_s", p)

    @property
    def turn_duration(self) -> float:
        """P/2 [s]."""
        return 0.5 * self.period_s

    def edging(self, t: float) -> float:
        """φ(t) [rad], signed: positive in the first turn."""
        return math.radians(self.amplitude_deg) * math.sin(2.0 * math.pi * t / self.period_s)

    def edging_deg(self, t: float) -> float:
        """φ(t) [deg]."""
        return math.degrees(self.edging(t))


@dataclass(frozen=True)
class BalanceEdging:
    """Edging from the balance condition ``tan(φ − angulation) = L/N``.

    Attributes
    ----------
    angulation_deg : float
        Edging beyond the lean [deg], in [0, 60] (the paper's angulation).
    switch_traverse_deg : float
        The turn's traverse angle β [deg] at which the skier changes edges, in
        (90, 180): 150 ends each turn 60° past the fall line; the next starts at 30°.
    max_edging_deg : float
        The most the skier edges [deg], in (0, 85]. Default 75 (**[choice]**: above
        the 66–71° measured in slalom by Reid et al. 2020, below the model's 85°). Where
        the balance needs more, the skier holds this edging, as past a fold.

    Examples
    --------
    >>> from skicarve import BalanceEdging
    >>> BalanceEdging(switch_traverse_deg=140).start_traverse_deg
    40.0
    """

    angulation_deg: float = 0.0
    switch_traverse_deg: float = 150.0
    max_edging_deg: float = 75.0

    def __post_init__(self) -> None:
        a = check_finite_range("angulation_deg", self.angulation_deg, 0.0, 60.0, "deg")
        b = check_finite_range(
            "switch_traverse_deg", self.switch_traverse_deg, 90.0, 180.0, "deg", lo_open=True
        )
        if b >= 180.0:
            from .._errors import InputError

            raise InputError("switch_traverse_deg", f"expected (90, 180) deg, got {b:g}")
        m = check_finite_range("max_edging_deg", self.max_edging_deg, 0.0, 85.0, "deg", lo_open=True)
        if m <= a:
            from .._errors import InputError

            raise InputError("max_edging_deg", f"expected more than the angulation ({a:g} deg), got {m:g}")
        object.__setattr__(self, "angulation_deg", a)
        object.__setattr__(self, "switch_traverse_deg", b)
        object.__setattr__(self, "max_edging_deg", m)

    @property
    def start_traverse_deg(self) -> float:
        """β [deg] at which each turn after the first starts (180° − switch)."""
        return 180.0 - self.switch_traverse_deg


Control = SineEdging | BalanceEdging
