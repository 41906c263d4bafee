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
import os
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from .._errors import InputError, short

#: Seconds to wait for a scheduler address to answer.
CONNECT_TIMEOUT_S = 10.0
#: What the extra is called in the error when Dask is missing.
EXTRA_HINT = "pip install 'skicarve[sweep]'"
#: The Dask configuration of the local cluster: one BLAS/OpenMP thread per worker process
#: and no statistical profiler in the workers (as :func:`skicarve.sweep` runs its cluster).
WORKER_CONFIG = {
    "distributed.nanny.pre-spawn-environ": {
        "OMP_NUM_THREADS": 1,
        "MKL_NUM_THREADS": 1,
        "OPENBLAS_NUM_THREADS": 1,
    },
    "distributed.worker.profile.enabled": False,
}


def check_scheduler(scheduler) -> Any:
    """``"serial"``, ``"local"``, a Dask scheduler address (``"tcp://host:8786"``) or a
    :class:`distributed.Client` (anything with ``submit`` and ``gather``); anything else is
    an InputError naming ``scheduler``."""
    if scheduler in ("serial", "local"):
        return scheduler
    if isinstance(scheduler, str):
        if "://" not in scheduler or not scheduler.split("://", 1)[1]:
            raise InputError(
                "scheduler",
                f"expected serial, local or a Dask scheduler address such as tcp://host:8786, "
                f"got {short(scheduler, 60)}",
            )
        return scheduler
    if hasattr(scheduler, "submit") and hasattr(scheduler, "gather"):
        return scheduler
    raise InputError(
        "scheduler", f"expected 'serial', 'local', an address or a Client, got {short(scheduler)}"
    )


@contextlib.contextmanager
def open_scheduler(scheduler) -> Iterator[Any]:
    """``"serial"`` or a Client as it is; a :class:`distributed.Client` of a new local
    cluster (``"local"``) or of a scheduler address, closed at the end: to run several
    designs and fronts on one cluster."""
    scheduler = check_scheduler(scheduler)
    if scheduler == "serial" or not isinstance(scheduler, str):
        yield scheduler
        return
    try:
        import dask
        import distributed
    except ImportError:
        raise InputError("scheduler", f"{scheduler!r} needs dask.distributed ({EXTRA_HINT})") from None
    if scheduler == "local":
        with (
            dask.config.set(WORKER_CONFIG),
            distributed.LocalCluster(
                n_workers=os.cpu_count() or 1, threads_per_worker=1, processes=True, dashboard_address=":0"
            ) as cluster,
            distributed.Client(cluster) as client,
        ):
            yield client
        return
    try:
        client = distributed.Client(scheduler, timeout=f"{CONNECT_TIMEOUT_S}s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise InputError(
            "scheduler", f"cannot reach the Dask scheduler at {short(scheduler, 80)}: {short(str(exc), 100)}"
        ) from None
    with client:
        yield client


def run_tasks(fn: Callable, args: Sequence[tuple], scheduler="serial") -> list:
    """``[fn(*a) for a in args]``, in this process or as Dask tasks (in order)."""
    scheduler = check_scheduler(scheduler)
    if scheduler == "serial" or len(args) <= 1:
        return [fn(*a) for a in args]
    with open_scheduler(scheduler) as client:
        futures = [client.submit(fn, *a, pure=False) for a in args]
        return list(client.gather(futures))
