"""Where the tasks of a study run: in this process, on a local Dask cluster, or on a Dask
scheduler at an address; Dask (the ``skicarve[sweep]`` extra) is imported only here and
in :mod:`skicarve.analyses.scheduler`, which checks the scheduler and opens the client
(shared with the design's tasks; its names stay importable here)."""

from __future__ import annotations

import importlib
from collections.abc import Iterator

import numpy as np

from .._errors import InputError
from ..analyses.scheduler import (  # noqa: F401
    CONNECT_TIMEOUT_S,
    EXTRA_HINT,
    WORKER_ENVIRON,
    check_scheduler,
)
from ..analyses.scheduler import WORKER_CONFIG as _SHARED_CONFIG
from ..analyses.scheduler import open_client as _open_client
from ..analyses.sweep import run_lines
from ._file import Study
from ._plan import Task

#: How often a task is retried after it raised (a worker that dies is replaced and its
#: task rerun by Dask anyway, up to distributed.scheduler.allowed-failures times).
RETRIES = 2
#: The Dask configuration of the study's LocalCluster: the one the design's shares
#: (:data:`skicarve.analyses.scheduler.WORKER_CONFIG`: one BLAS/OpenMP thread per worker,
#: no statistical profiler, and the preload that keeps a closing worker's failed heartbeat,
#: benign, at shutdown, off the user's terminal: :mod:`skicarve.analyses._worker_setup`).
WORKER_CONFIG = dict(_SHARED_CONFIG)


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


def open_client(scheduler, n_workers: int | None = None):
    """:func:`skicarve.analyses.scheduler.open_client` with the study's
    :data:`WORKER_CONFIG` (a context manager giving the Client)."""
    return _open_client(scheduler, n_workers, config=WORKER_CONFIG)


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
