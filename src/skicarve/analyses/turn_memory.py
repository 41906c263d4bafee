"""What a line of turns knows from its earlier turns, and the starts of a radius search's
trials from the equilibria it has solved (:mod:`skicarve.analyses.turn_search`).

Along a line in the traverse angle or the speed (mass, slope and angulation fixed) a trial's
equilibrium depends only on its edging angle φ (its load is ``T = N / cos(φ − angulation)``),
so every trial of every turn of the line is a sample of one function ``r_model(φ)``
(:class:`LineMemory`); the next turn's radius is predicted from those samples
(:func:`memory_search`), and each trial starts from the solutions nearest to it in φ.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from typing import Any

import numpy as np

from .result import _State
from .solved import Solved

#: ``(φ [rad], r_model [m] or None, Solved)``: one converged trial
Sample = tuple[float, "float | None", Solved]


class LineMemory:
    """The equilibria a line of turns has solved (:func:`skicarve.analyses.sweep.turn_line`),
    for the radius searches of its next turns.

    A trial's equilibrium depends only on its loads ``(T, φ)``, and with the normal force N
    and the angulation fixed ``T = N / cos(φ − angulation)``: along a line in the traverse
    angle or the speed (mass, slope and angulation fixed) every trial of every turn is a
    sample of the same function ``r_model(φ)`` of the same ski on the same snow. The next
    turn's radius is then predicted from these samples (:func:`_memory_search`), and each
    trial starts from the two solutions nearest to it in φ. The samples are dropped when
    the key (N, angulation, the mesh, the snow, the backend) changes.
    """

    def __init__(self) -> None:
        self.key: tuple | None = None
        #: ``(φ, r_model, Solved)`` of the converged trials (inside the model)
        self.samples: list[Sample] = []

    def bind(self, key: tuple) -> list[Sample]:
        """The samples valid for ``key`` (an empty list when it differs from the last)."""
        same = self.key is not None and len(key) == len(self.key)
        if same:
            assert self.key is not None
            same = all(_same(a, b) for a, b in zip(key, self.key, strict=True))
        if not same:
            self.key, self.samples = key, []
        return self.samples


#: The memory :func:`lent` lends to the next carved turn of this context.
_LENT: ContextVar[LineMemory | None] = ContextVar("skicarve_line_memory", default=None)


@contextmanager
def lent(memory: LineMemory) -> Iterator[None]:
    """Lend ``memory`` to the :func:`skicarve.carved_turn` called in the block: its radius
    search starts from the memory's samples and adds its own
    (:func:`skicarve.analyses.sweep.turn_line`), and the public function keeps its
    signature. Thread- and task-local (a :class:`~contextvars.ContextVar`)."""
    token = _LENT.set(memory)
    try:
        yield
    finally:
        _LENT.reset(token)


def take_lent() -> LineMemory | None:
    """The memory of the enclosing :func:`lent` (None outside one), handed on once: a
    carved turn solved inside the one that took it starts without it."""
    memory = _LENT.get()
    _LENT.set(None)
    return memory


def _same(a, b) -> bool:
    """``a is b``, or equal (False where the comparison is not a plain truth value)."""
    if a is b:
        return True
    try:
        return bool(a == b)
    except (TypeError, ValueError):
        return False


def nearest_pair(solved, phi: float):
    """The two samples of ``solved`` (``(φ, r_model, Solved)``) nearest to ``phi`` with
    distinct φ on one mesh, in the order they were solved; None with fewer than two."""
    if len(solved) < 2:
        return None
    order = sorted(range(len(solved)), key=lambda i: (abs(solved[i][0] - phi), -i))
    first = solved[order[0]]
    for i in order[1:]:
        other = solved[i]
        if other[0] != first[0] and other[2].disc is first[2].disc:
            return (other, first) if i < order[0] else (first, other)
    return None


#: Smallest gap in φ [rad] between the three solutions of a quadratic start.
QUAD_GAP = 1e-3


def third(solved, phi, p1, p2, s1):
    """A third sample for a quadratic start: the nearest to ``phi`` at least QUAD_GAP from
    p1 and p2 (which must be QUAD_GAP apart) on their mesh, or None."""
    if abs(p1 - p2) < QUAD_GAP:
        return None
    best = None
    for p, _, s in solved:
        if abs(p - p1) >= QUAD_GAP and abs(p - p2) >= QUAD_GAP and s.disc is s1.disc:
            if best is None or abs(p - phi) < abs(best[0] - phi):
                best = (p, s)
    return best


def quadratic_state(a, b, c, phi) -> _State:
    """The start at ``phi`` by Lagrange's quadratic in φ through the three ``(φ, Solved)``."""
    (pa, sa), (pb, sb), (pc, sc) = a, b, c
    la = (phi - pb) * (phi - pc) / ((pa - pb) * (pa - pc))
    lb = (phi - pa) * (phi - pc) / ((pb - pa) * (pb - pc))
    lc = (phi - pa) * (phi - pb) / ((pc - pa) * (pc - pb))
    u = la * np.asarray(sa.u) + lb * np.asarray(sb.u) + lc * np.asarray(sc.u)
    return _State(sc.disc.mesh.nodes, u, float(la * sa.Mx + lb * sb.Mx + lc * sc.Mx))


#: :func:`memory_search` accepts a trial with ``|r_model − r| <= MEMORY_ACCEPT rtol r``:
#: its next trial, from a sample that close, lands within about 1e-9 r, so the tighter
#: test costs few trials, and a line's turns stay as close to the same turns solved alone
#: as those are to the root (a search from far off usually ends far below rtol).
MEMORY_ACCEPT = 0.1
#: Trials of :func:`memory_search` before it hands over to the other searches of
#: ``turn_search._find_radius``.
MEMORY_TRIALS = 4


def _interpolant(samples, phi: float):
    """The polynomial through the (up to) three samples ``(φ, r_model, ·)`` nearest to
    ``phi`` with distinct φ (Newton's divided differences): ``(nodes, coefficients)``, or
    None with fewer than two."""
    pts: list[tuple[float, float]] = []
    for p, rm, _ in sorted(samples, key=lambda t: abs(t[0] - phi)):
        if rm is not None and all(abs(p - q) > 1e-12 for q, _ in pts):
            pts.append((p, rm))
            if len(pts) == 3:
                break
    if len(pts) < 2:
        return None
    xs = [p for p, _ in pts]
    cs = [rm for _, rm in pts]
    for j in range(1, len(xs)):
        for i in range(len(xs) - 1, j - 1, -1):
            cs[i] = (cs[i] - cs[i - 1]) / (xs[i] - xs[i - j])
    return xs, cs


def _evaluate(poly, phi: float) -> float:
    xs, cs = poly
    v = cs[-1]
    for i in range(len(cs) - 2, -1, -1):
        v = v * (phi - xs[i]) + cs[i]
    return v


def _predicted_radius(model: Any, r_guess: float) -> float | None:
    """The radius where the interpolated ``r_model(φ)`` of the model's samples equals the
    radius loaded, by the secant in r from ``r_guess``; None if it finds none."""
    r = r_guess
    for _ in range(2):  # (the samples nearest to the guess, then to the root found)
        poly = _interpolant(model.solved, model.phi(r))
        if poly is None:
            return None
        x0, h0 = r, _evaluate(poly, model.phi(r)) - r
        x1 = x0 + h0
        for _ in range(40):
            if not (x1 > 0 and math.isfinite(x1)):
                return None
            h1 = _evaluate(poly, model.phi(x1)) - x1
            if h1 == 0 or abs(x1 - x0) <= 1e-13 * x1:
                break
            if h1 == h0:
                return None
            x0, h0, x1 = x1, h1, x1 - h1 * (x1 - x0) / (h1 - h0)
        else:
            return None
        r = x1
    return r


def memory_search(model: Any, r_guess: float, rtol: float) -> tuple[float, Solved] | None:
    """The radius search from the samples of ``r_model(φ)`` the model already has (a
    :class:`LineMemory`): each trial at the radius the interpolated ``r_model`` predicts,
    every trial a new sample. ``model``: a radius search's ``_TurnModel`` (its ``solved``
    samples, ``phi(r)``, ``r_min()``, and ``model(r) -> (r_model or None, Solved)``).
    Accepts a trial within ``MEMORY_ACCEPT * rtol`` of the root (:data:`MEMORY_ACCEPT`).
    Returns the converged ``(r, Solved)``, or None when there are too few samples, a
    prediction or a trial fails, or :data:`MEMORY_TRIALS` do not converge (the caller
    then runs the other searches of ``turn_search._find_radius``)."""
    r = r_guess
    for _ in range(MEMORY_TRIALS):
        rp = _predicted_radius(model, r)
        if rp is None or rp <= model.r_min():
            return None
        rm, eq = model(rp)
        if rm is None:
            return None
        if abs(rm - rp) <= MEMORY_ACCEPT * rtol * rp:
            return rp, eq
        r = rp
    return None
