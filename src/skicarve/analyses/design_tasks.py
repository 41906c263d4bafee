"""Running the independent parts of a design as tasks: the starts of
:func:`skicarve.analyses.design.design` and the points of
:func:`skicarve.analyses.design_pareto.pareto_front`, in this process (``"serial"``, the
default) or on Dask (``"local"``, a scheduler address or a :class:`distributed.Client`;
the ``sweep`` extra).

A task is a module-level function of its arguments alone (each builds its own evaluator,
cache and warm starts), so its result does not depend on where or in which order it
runs: serial and parallel runs give the same numbers, bit for bit (tested).
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from .scheduler import CONNECT_TIMEOUT_S, EXTRA_HINT, WORKER_CONFIG, check_scheduler, open_client

__all__ = [
    "CONNECT_TIMEOUT_S",
    "EXTRA_HINT",
    "WORKER_CONFIG",
    "check_scheduler",
    "open_scheduler",
    "run_tasks",
]


@contextlib.contextmanager
def open_scheduler(scheduler) -> Iterator[Any]:
    """``"serial"`` as it is, else the :class:`distributed.Client` of
    :func:`skicarve.analyses.scheduler.open_client` (a new local cluster or a scheduler
    address, closed at the end; a given Client as it is): to run several designs and
    fronts on one cluster."""
    if check_scheduler(scheduler) == "serial":
        yield "serial"
        return
    with open_client(scheduler) as client:
        yield client


def run_tasks(fn: Callable, args: Sequence[tuple], scheduler="serial") -> list:
    """``[fn(*a) for a in args]``, in this process or as Dask tasks (in order)."""
    scheduler = check_scheduler(scheduler)
    if scheduler == "serial" or len(args) <= 1:
        return [fn(*a) for a in args]
    with open_scheduler(scheduler) as client:
        futures = [client.submit(fn, *a, pure=False) for a in args]
        return list(client.gather(futures))
