"""The event loop of :func:`skicarve.simulate`: segments of ``solve_ivp`` between the
mode changes and edge changes, the folds, and the sampled output arrays."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from .controls import BalanceEdging, SineEdging
from .response import OutsideModel
from .run import Run
from .sim_model import (
    CHATTER,
    COMPLETED,
    INTEGRATOR,
    NO_EDGE_CHANGE,
    OUTSIDE,
    SIDEWAYS,
    STOPPED,
    _Algebra,
    _Mode,
    _Sim,
    _Stop,
)

logger = logging.getLogger(__name__)


@dataclass
class _Segment:
    t0: float
    t1: float
    sol: Any
    mode: _Mode


#: What ends a run: (status, message).
_End = tuple[int, str]


class _Loop:
    """The event loop's state: the time, the state vector, the segments so far, the start
    of the current turn and the count of mode switches."""

    def __init__(self, sim: _Sim, y0, n_turns, duration, max_turn_duration, rtol) -> None:
        self.sim, self.y, self.t, self.t_turn = sim, y0, 0.0, 0.0
        self.rtol = rtol
        self.atol = rtol * np.array([1.0, 1.0, 1.0, 1.0, 1.0, 10.0, 10.0, 10.0])
        self.n_turns, self.max_turn_duration = n_turns, max_turn_duration
        self.segments: list[_Segment] = []
        self.switches = 0
        control = sim.control
        self.sine = isinstance(control, SineEdging)
        self.turn_duration = control.turn_duration if isinstance(control, SineEdging) else math.inf
        self.amplitude = control.amplitude_deg if isinstance(control, SineEdging) else 0.0
        self.switch_deg = control.switch_traverse_deg if isinstance(control, BalanceEdging) else 0.0
        if self.sine:
            self.t_end = duration if duration is not None else n_turns * self.turn_duration
            sim.mode.s = 1
        else:
            self.t_end = duration if duration is not None else math.inf

    def keep(self, sol, t1: float | None = None) -> None:
        """Append a segment of ``sol`` from the current time to its end (or ``t1``)."""
        t1 = float(sol.t[-1]) if t1 is None else t1
        self.segments.append(_Segment(self.t, t1, sol.sol, replace(self.sim.mode)))

    def boundary(self) -> tuple[float, _End | None]:
        """The end of the next segment (the next edge change of a rhythm, the end of the
        run, the longest a balance turn may last), or why the run ends here."""
        t = self.t
        if self.sine and self.amplitude > 0.0:
            k = math.floor(t / self.turn_duration + 1e-9)
            t_next = min((k + 1) * self.turn_duration, self.t_end)
        elif self.sine:
            t_next = self.t_end
        else:
            t_next = min(self.t_end, self.t_turn + self.max_turn_duration)
        if t_next - t > 1e-12:
            return t_next, None
        if t >= self.t_end - 1e-12:
            return t_next, (COMPLETED, "completed")
        if not self.sine:
            return t_next, (
                NO_EDGE_CHANGE,
                f"the skier did not reach the traverse angle of the edge change "
                f"({self.switch_deg:g}°) within {self.max_turn_duration:g} s of turn "
                f"{self.sim.mode.turn + 1}: the control never changes edges",
            )
        return t_next, None

    def failed(self, exc: Exception) -> _End:
        """The model failed at some state of the segment: keep what came before it."""
        sim = self.sim
        status, why = (OUTSIDE, str(exc)) if isinstance(exc, OutsideModel) else (exc.status, exc.message)  # type: ignore[attr-defined]
        t_fail = sim.last_t
        try:
            part = _segment(
                sim, self.t, max(self.t, t_fail - 0.02), self.y, self.rtol, self.atol, max_step=0.005
            )
            if part.status >= 0 and part.t[-1] > self.t:
                self.keep(part)
                self.t = float(part.t[-1])
        except (OutsideModel, _Stop):
            pass
        return status, f"at t = {self.t:.2f} s: {why}"

    def folded(self, sol) -> None:
        """The steps shrank onto the state beyond which no carve exists (a fold)."""
        if sol.t[-1] > self.t:
            self.keep(sol)
            self.t, self.y = float(sol.t[-1]), sol.y[:, -1].copy()
        logger.info("t = %.3f s: no carving state beyond here (a fold)", self.t)
        self.switches += 1
        self.sim.fold(self.t, self.y)

    def after(self, sol) -> _End | None:
        """After a segment that ended at an event or at its boundary: the mode changes."""
        sim, t, y = self.sim, self.t, self.y
        fired = [i for i, te in enumerate(sol.t_events) if len(te)]
        if not fired:
            if self.sine and t < self.t_end - 1e-9:
                _edge_change(sim, y)
                sim.settle_mode(t, y)
            elif t >= self.t_end - 1e-12:
                return COMPLETED, "completed"
            return None
        ev = sim.event_names[fired[0]]
        if ev == "stop":
            return STOPPED, f"the skier stops after {t:.1f} s"
        if ev == "sideways":
            return (
                SIDEWAYS,
                f"at t = {t:.2f} s the ski turned sideways (skid angle 90°): the skid law ends there",
            )
        if ev == "switch":  # balance: edge change at the switch angle
            _edge_change(sim, y)
            self.t_turn = t
            if self.n_turns is not None and sim.mode.turn >= self.n_turns:
                return COMPLETED, "completed"
        self.switches += 1
        if self.switches > 50 * (1 + t) + 100:
            return CHATTER, f"at t ≈ {t:.2f} s: {self.switches} carve/skid switches"
        if ev == "slip":
            sim.slip(t, y)
            return None
        if ev == "grip":
            y[4] = 0.0
        sim.settle_mode(t, y)
        return None

    def step(self) -> _End | None:
        """One segment and what follows it; the run's end, or None to go on."""
        t_next, end = self.boundary()
        if end is not None:
            return end
        sim = self.sim
        try:
            sim.no_carve = False
            sol = _segment(sim, self.t, t_next, self.y, self.rtol, self.atol)
        except (OutsideModel, _Stop) as exc:
            return self.failed(exc)
        if sol.status == -1 and sim.no_carve:
            try:
                self.folded(sol)
            except OutsideModel as exc:
                return OUTSIDE, f"at t ≈ {self.t:.2f} s: {exc}"
            except _Stop as stop:
                return stop.status, f"at t ≈ {self.t:.2f} s: {stop.message}"
            return None
        if sol.status == -1:
            return INTEGRATOR, f"at t = {self.t:.3f} s: {sol.message}"
        self.keep(sol)
        self.t, self.y = float(sol.t[-1]), sol.y[:, -1].copy()
        try:
            return self.after(sol)
        except OutsideModel as exc:
            return OUTSIDE, f"at t ≈ {self.t:.2f} s: {exc}"
        except _Stop as stop:
            return stop.status, f"at t ≈ {self.t:.2f} s: {stop.message}"


def _integrate(sim: _Sim, v0, chi0, n_turns, duration, max_turn_duration, rtol):
    """The event loop: segments of solve_ivp between mode changes and edge changes.
    Returns the segments, the status and the message."""
    y = np.array([0.0, 0.0, v0, chi0, 0.0, 0.0, 0.0, 0.0])
    loop = _Loop(sim, y, n_turns, duration, max_turn_duration, rtol)
    try:
        sim.settle_mode(0.0, y)
    except OutsideModel as exc:
        return loop.segments, OUTSIDE, str(exc)
    except _Stop as stop:
        return loop.segments, stop.status, stop.message
    while True:
        end = loop.step()
        if end is not None:
            return loop.segments, end[0], end[1]


def _segment(sim: _Sim, t0: float, t1: float, y, rtol: float, atol, max_step: float = 0.25):
    """One solve_ivp segment from t0 to t1 (DOP853, dense output, the mode's events).

    A small first step and a bounded step keep the integrator's trial states near the
    trajectory: the ski model is only asked about states close to real ones."""
    from scipy.integrate import solve_ivp  # deferred: about 0.1 s of import at start-up

    return solve_ivp(
        sim.rhs,
        (t0, t1),
        y,
        method="DOP853",
        rtol=rtol,
        atol=atol,
        events=sim.events(),
        dense_output=True,
        first_step=min(1e-3, max(t1 - t0, 1e-12)),
        max_step=max_step,
    )


def _edge_change(sim: _Sim, y) -> None:
    """Flip the turn: the sign, the skid angle (measured into the turn) and the skid side."""
    sim.mode.s = -sim.mode.s
    sim.mode.turn += 1
    if isinstance(sim.control, BalanceEdging):
        # the balancing skier pivots the flat, unweighted skis onto the velocity and
        # engages the new edges ([choice]): a skid does not go on into the next turn
        y[4] = 0.0
        sim.mode.skid = False
        sim.mode.edge_hold = -1.0
    else:
        # a prescribed rhythm: the ski's heading does not jump, so a skid goes on into
        # the next turn with its angle measured the other way
        y[4] = -y[4]
        sim.mode.sigma = -sim.mode.sigma
    sim._cache = {}
    sim._L_guess = 0.0


def _sample(sim: _Sim, segments: list[_Segment], status: int, message: str, rate: float) -> Run:
    """The output arrays: the dense output of every segment at ``rate`` Hz (plus each
    segment's ends), with the algebraic variables recomputed in the segment's mode."""
    ts: list[float] = []
    ys: list[np.ndarray] = []
    alg: list[_Algebra] = []
    modes: list[_Mode] = []
    saved = sim.mode
    for seg in segments:
        n = max(2, int(math.ceil((seg.t1 - seg.t0) * rate)) + 1)
        for tt in np.linspace(seg.t0, seg.t1, n):
            yy = seg.sol(tt)
            sim.mode = seg.mode
            sim._cache = {}
            try:
                a = sim.algebra(float(tt), yy)
            except (OutsideModel, _Stop):
                continue
            ts.append(float(tt))
            ys.append(yy)
            alg.append(a)
            modes.append(seg.mode)
    sim.mode = saved
    return Run.from_samples(sim, ts, ys, alg, modes, status, message)
