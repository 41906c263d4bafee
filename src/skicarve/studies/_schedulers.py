"""Where the tasks of a study run: in this process, on a local Dask cluster, or on a Dask
scheduler at an address; Dask (the ``skicarve[sweep]`` extra) is imported only here."""

from __future__ import annotations

import contextlib
import importlib
import os
from collections.abc import Iterator
from typing import Any

import numpy as np

from .._errors import InputError, clip, short
from ..analyses.sweep import run_lines
from ._file import Study
from ._plan import Task

#: How often a task is retried after it raised (a worker that dies is replaced and its
#: task rerun by Dask anyway, up to distributed.scheduler.allowed-failures times).
RETRIES = 2
#: Seconds to wait for a scheduler address to answer.
CONNECT_TIMEOUT_S = 10.0

EXTRA_HINT = "pip install 'skicarve[sweep]'"
#: The environment of the LocalCluster's worker processes (Dask's
#: ``distributed.nanny.pre-spawn-environ``): one BLAS/OpenMP thread, as Dask sets, but
#: without its ``MALLOC_TRIM_THRESHOLD_=65536``, which makes the solver's many small
#: allocations ~20 % dearer in CPU time (measured: 39 carved turns in one worker, 0.17 s
#: with it, 0.14 s without, 0.13-0.15 s in the main process).
WORKER_ENVIRON = {"OMP_NUM_THREADS": 1, "MKL_NUM_THREADS": 1, "OPENBLAS_NUM_THREADS": 1}
#: The Dask configuration of the LocalCluster: :data:`WORKER_ENVIRON`, no statistical
#: profiler in the workers (it samples the task thread 100 times a second; measured on a
#: loaded 2-core machine, the worker's CPU time beyond its tasks fell from 33 % to 12 % of
#: the tasks' without it), and the preload that keeps a closing worker's failed heartbeat
#: (benign, at shutdown) off the user's terminal (:mod:`skicarve.studies._worker_setup`).
WORKER_CONFIG = {
    "distributed.nanny.pre-spawn-environ": WORKER_ENVIRON,
    "distributed.worker.profile.enabled": False,
    "distributed.worker.preload": ["skicarve.studies._worker_setup"],
}


def _need(module: str, what: str, install: str | None = None):
    """``module``, imported; else an InputError naming ``what`` that says what to install:
    the sweep extra (``install`` None: xarray, distributed) or ``install``."""
    try:
        return importlib.import_module(module)
    except ImportError:
        name = module.split(".")[0]
        if install is None:
            why = f"needs the sweep extra ({name} is not installed): {EXTRA_HINT}"
        else:
            why = f"needs {name}, which is not installed: {install}"
        raise InputError(what, why) from None


def check_scheduler(scheduler) -> Any:
    """``"serial"``, ``"local"``, an address (``tcp://host:port``, ``tls://...``) or a
    :class:`distributed.Client`; anything else is an InputError naming ``scheduler``."""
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
    if type(scheduler).__name__ == "Client" and hasattr(scheduler, "submit"):
        return scheduler
    raise InputError(
        "scheduler", f"expected 'serial', 'local', an address or a Client, got {short(scheduler)}"
    )


@contextlib.contextmanager
def open_client(scheduler, n_workers: int | None = None) -> Iterator[Any]:
    """A :class:`distributed.Client` for ``"local"`` (a LocalCluster of one single-threaded
    worker process per core) or an address (checked to answer within
    :data:`CONNECT_TIMEOUT_S`); a given Client is used as it is."""
    if not isinstance(scheduler, str):
        yield scheduler
        return
    distributed = _need("distributed", "scheduler")
    if scheduler == "local":
        import dask

        n = n_workers or os.cpu_count() or 1
        with (
            dask.config.set(WORKER_CONFIG),
            distributed.LocalCluster(
                n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0"
            ) as cluster,
            distributed.Client(cluster) as client,
        ):
            yield client
        return
    try:
        client = distributed.Client(scheduler, timeout=f"{CONNECT_TIMEOUT_S}s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise InputError(
            "scheduler", f"cannot reach the Dask scheduler at {clip(scheduler, 80)}: {clip(str(exc), 100)}"
        ) from None
    with client:
        yield client


def _run_serial(study: Study, tasks: list[Task]) -> Iterator[tuple[Task, dict[str, np.ndarray]]]:
    for task in tasks:
        yield task, run_lines(study.compute, task.lines, n_elements=study.n_elements, backend=study.backend)


def _run_dask(client, study: Study, tasks: list[Task]) -> Iterator[tuple[Task, dict[str, np.ndarray]]]:
    from distributed import as_completed

    key = study.key[:12]
    futures = {}
    for task in tasks:
        fut = client.submit(
            run_lines,
            study.compute,
            task.lines,
            n_elements=study.n_elements,
            backend=study.backend,
            key=f"skicarve-{key}-{task.number}",
            retries=RETRIES,
            pure=False,
        )
        futures[fut.key] = (fut, task)
    pending = set(futures)
    try:
        for fut, arrays in as_completed([f for f, _ in futures.values()], with_results=True):
            pending.discard(fut.key)
            yield futures[fut.key][1], arrays
    finally:
        if pending:  # interrupted: do not leave the cluster computing
            client.cancel([futures[k][0] for k in pending])
