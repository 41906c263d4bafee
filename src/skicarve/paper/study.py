"""The cases of the paper's study and their computation (no files, no plots).

Cases (Section 3 of [1]_): a skier of 80 kg on a 20° slope; carved turns at
v = 9 and 10 m/s and traverse angles β = 45°, 90°, 135°, plus schuss (whose
pressure does not depend on the speed).

References
----------
.. [1] P. Kaps, M. Mössner, W. Nachbauer, R. Stenberg, "Pressure distribution
   under a ski during carved turns", Science and Skiing II, 2001.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .._errors import NoCarvedTurnError
from ..analyses.turn import Turn, carved_turn, schuss
from ..model.ski import Ski
from ..model.snow import SnowLaw, YieldingSnow
from ..solvers.backend import Backend, check_backend

logger = logging.getLogger(__name__)

MASS = 80.0  #: skier mass [kg]
SLOPE_DEG = 20.0  #: slope [deg]
SPEEDS = (9.0, 10.0)  #: [m/s]
TRAVERSES = (45.0, 90.0, 135.0)  #: [deg]
#: Yield pressure of the study's snow [Pa]: the paper classes its snow as soft, and
#: gives 40 kPa for the shear strength of soft snow (its discussion, citing [12]).
PAPER_YIELD_PRESSURE = 40e3
#: The case (v [m/s], β [deg]) and yield pressure [Pa] of Fig. 14, the yielding law
#: against the linear law. On the study's own 40 kPa the yielding law finds a
#: carved turn only at 9 m/s and 45°: in the other turns the equilibrium needs the
#: ski to sink more than 10 cm (MAX_PENETRATION), i.e. the snow cannot hold the
#: carve (the paper: "the ski would not carve purely"). 120 kPa is the "medium" preset.
YIELD_CASE = (9.0, 90.0)
YIELD_LAW_PRESSURE = 120e3

#: The paper's surviving results (docs/model.md §8): (description, value, unit).
TARGETS = {
    "schuss_contact": ("contact A_c/A in schuss", 0.63, "-"),
    "turn_contact": ("contact A_c/A in turns (mean)", 0.15, "-"),
    "pmax_9": ("max pressure at the end of the turn (135°), 9 m/s", 180.0, "kPa"),
    "pmax_10": ("max pressure at the end of the turn (135°), 10 m/s", 320.0, "kPa"),
    "r45_over_r135": ("r(45°) / r(135°) (mean)", 2.0, "-"),
}


@dataclass(frozen=True)
class Failure:
    """A case of the study without a carved turn, and why (``NoCarvedTurnError.message``)."""

    ski: str
    speed: float  #: [m/s]
    traverse_deg: float  #: [deg]
    reason: str
    speed_limit: float | None = None  #: highest carving speed [m/s], where known

    def __str__(self) -> str:
        lim = "" if self.speed_limit is None else f" (carving limit {self.speed_limit:.3f} m/s)"
        return f"{self.ski} {self.speed:g} m/s {self.traverse_deg:g}°: {self.reason}{lim}"


@dataclass(eq=False)
class StudyResult:
    """All cases of the study.

    ``turns[(ski_label, v, β)]`` and ``schuss[ski_label]`` are :class:`~skicarve.Turn`;
    ``failures`` lists the turns that do not exist (:class:`Failure`); ``yielding[ski_label]``
    is the turn on :class:`~skicarve.YieldingSnow` at :data:`YIELD_CASE` (None if there is
    none, with the reason in ``yielding_failures``).
    """

    skis: dict
    snow: SnowLaw
    schuss: dict
    turns: dict
    compute_seconds: float
    failures: list = field(default_factory=list)
    text_report: str = ""
    yielding: dict = field(default_factory=dict)
    yielding_failures: dict = field(default_factory=dict)

    @property
    def all_converged(self) -> bool:
        return (
            not self.failures
            and all(t.converged for t in self.turns.values())
            and all(t.converged for t in self.schuss.values())
        )

    @property
    def n_elements(self) -> int:
        """FE mesh (elements along the ski) of the study's equilibria."""
        return next(iter(self.schuss.values())).equilibrium.n_elements

    def cases(self, ski: str, speed: float):
        """(case, turn) pairs for one ski and speed: ("schuss", …), then (β, …) by β."""
        yield "schuss", self.schuss[ski]
        for b in TRAVERSES:
            if (ski, speed, b) in self.turns:
                yield b, self.turns[(ski, speed, b)]

    def metrics(self) -> dict[str, float]:
        """The study's values of :data:`TARGETS` (contact ratios [-], pressures [kPa])."""
        sc = np.mean([t.contact_ratio for t in self.schuss.values()])
        tc = np.mean([t.contact_ratio for t in self.turns.values()])
        out = {"schuss_contact": float(sc), "turn_contact": float(tc)}
        for v in SPEEDS:
            ps = [t.max_pressure / 1e3 for (s, vv, b), t in self.turns.items() if vv == v and b == 135.0]
            out[f"pmax_{v:g}"] = float(max(ps)) if ps else float("nan")
        ratios = []
        for s in self.skis:
            for v in SPEEDS:
                a, b = self.turns.get((s, v, 45.0)), self.turns.get((s, v, 135.0))
                if a and b and a.radius and b.radius:
                    ratios.append(a.radius / b.radius)
        out["r45_over_r135"] = float(np.mean(ratios)) if ratios else float("nan")
        return out


def _solve_ski(
    label: str, ski: Ski, snow: SnowLaw, backend: Backend = "auto"
) -> tuple[Turn, dict, list[Failure]]:
    """Schuss and every turn of one ski; turns at one speed warm-start each other."""
    sch = schuss(ski, snow, MASS, SLOPE_DEG, backend=backend)
    turns, failures = {}, []
    for v in SPEEDS:
        warm = None
        for b in TRAVERSES:
            try:
                t = carved_turn(
                    ski,
                    snow,
                    mass=MASS,
                    speed=v,
                    slope_deg=SLOPE_DEG,
                    traverse_deg=b,
                    warm_start=warm,
                    backend=backend,
                )
            except NoCarvedTurnError as exc:
                failures.append(Failure(label, v, b, exc.message, exc.speed_limit))
                continue
            turns[(label, v, b)] = t
            warm = t.equilibrium
    return sch, turns, failures


def _solve_yielding(
    skis: dict[str, Ski], snow: SnowLaw, turns: dict, backend: Backend = "auto"
) -> tuple[dict, dict]:
    """The turn of :data:`YIELD_CASE` on yielding snow for each ski (beyond the paper)."""
    yielding: dict[str, Turn | None] = {}
    reasons: dict[str, str] = {}
    ysnow = YieldingSnow(snow.k, YIELD_LAW_PRESSURE)
    v, b = YIELD_CASE
    for label, ski in skis.items():
        lin = turns.get((label, v, b))
        try:
            t = carved_turn(
                ski,
                ysnow,
                mass=MASS,
                speed=v,
                slope_deg=SLOPE_DEG,
                traverse_deg=b,
                warm_start=None if lin is None else lin.equilibrium,
                backend=backend,
            )
        except NoCarvedTurnError as exc:
            logger.warning("%s %g m/s %g° on yielding snow: %s", label, v, b, exc)
            yielding[label], reasons[label] = None, exc.message
            continue
        yielding[label] = t if t.converged else None
        if not t.converged:
            reasons[label] = t.message
    return yielding, reasons


def compute_study(
    skis: dict[str, Ski],
    snow: SnowLaw,
    *,
    progress: Callable[[str], None] | None = None,
    backend: Backend = "auto",
) -> StudyResult:
    """Solve every case of the study (no files).

    Parameters
    ----------
    skis : dict of str to Ski
        The skis by label (the paper's: ``{"A": builtin_ski("A"), "B": builtin_ski("B")}``).
    snow : SnowLaw
        The snow. With a finite ``yield_pressure`` the study adds the turn of
        :data:`YIELD_CASE` on :class:`~skicarve.YieldingSnow` (Fig. 14).
    progress : callable, optional
        Called with one line of text after each ski.
    backend : {"auto", "numba", "numpy"}
        The compiled kernels or the numpy code (:mod:`skicarve.solvers.backend`).

    Returns
    -------
    StudyResult
        Turns that do not exist are listed in ``failures`` with their reason.
    """
    backend = check_backend(backend)
    t0 = time.perf_counter()
    sch, turns, failures = {}, {}, []
    for label, ski in skis.items():
        sch[label], t, f = _solve_ski(label, ski, snow, backend)
        turns.update(t)
        failures += f
        if progress:
            progress(f"solved {label}: schuss and {len(SPEEDS) * len(TRAVERSES)} turns")
    yielding: dict[str, Turn | None] = {}
    reasons: dict[str, str] = {}
    py = snow.yield_pressure
    if py is not None and np.isfinite(py):
        yielding, reasons = _solve_yielding(skis, snow, turns, backend)
    return StudyResult(
        skis,
        snow,
        sch,
        turns,
        time.perf_counter() - t0,
        failures,
        yielding=yielding,
        yielding_failures=reasons,
    )
