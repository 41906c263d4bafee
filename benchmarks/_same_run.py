"""The set-up shared by the same-run comparisons of two trees (``bench_diagram.py --old``,
``bench_speed.py``): a worker process per tree with the tree's ``src`` on ``PYTHONPATH``,
pinned to one core, old and new alternating round by round (so that a change of the
machine's load hits both), the load average recorded after each round.

Imported by the benchmarks as a sibling module (they run as scripts from this folder).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

T = TypeVar("T")

#: The first lines of a worker script after ``import os``: pin the process to one core.
PIN_ONE_CORE = """
if hasattr(os, "sched_setaffinity"):
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
"""


def tree_env(src: str, **extra: str) -> dict[str, str]:
    """The environment of a worker that imports skicarve from the tree ``src``, with
    ``SKICARVE_BACKGROUND_COMPILE=0`` unless ``extra`` says otherwise: ``backend="auto"``
    then compiles the kernels in the worker, as the older trees do, instead of running
    the numpy code while a background build runs (on an unstamped cache a diagram's first
    rows ran the numpy code: other round-off, and a slower first round)."""
    extra.setdefault("SKICARVE_BACKGROUND_COMPILE", "0")
    return dict(os.environ, PYTHONPATH=str(Path(src).resolve()), **extra)


def alternate(rounds: int, run: Callable[[str, int], T]) -> tuple[dict[str, list[T]], list[float]]:
    """``run(which, i)`` for ``which`` old and new in each round ``i`` (new first in the odd
    rounds): the results per tree and the load averages (at the start and after each
    round; empty where the platform has none). Says each finished round on stderr."""
    out: dict[str, list[T]] = {"old": [], "new": []}
    loads = [os.getloadavg()[0]] if hasattr(os, "getloadavg") else []
    for i in range(rounds):
        for which in ("old", "new") if i % 2 == 0 else ("new", "old"):
            out[which].append(run(which, i))
        if loads:
            loads.append(os.getloadavg()[0])
        print(f"round {i + 1}/{rounds} done", file=sys.stderr, flush=True)
    return out, loads


def conditions(rounds: int, clock: str, loads: list[float]) -> str:
    """The line that states how a comparison ran: rounds, alternation, core, clock, load."""
    load = f"; load average {min(loads):.1f}-{max(loads):.1f} on {os.cpu_count()} cores" if loads else ""
    return f"{rounds} rounds, old/new alternating, one core, {clock} clock{load}"
