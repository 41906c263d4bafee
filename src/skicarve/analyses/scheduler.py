"""Where independent tasks run: in this process (``"serial"``), on a new local Dask cluster
(``"local"``), on a Dask scheduler at an address, or on a given :class:`distributed.Client`.

One place for the check of the ``scheduler`` argument and for opening the Dask client
(the local cluster's settings, the address's timeout), shared by the design's tasks
(:mod:`skicarve.analyses.design_tasks`) and the studies (:mod:`skicarve.studies`, a layer
above). Dask (the ``skicarve[sweep]`` extra) is imported only when a cluster is opened.
"""

from __future__ import annotations

import contextlib
import importlib
import os
from collections.abc import Iterator
from typing import Any

from .._errors import InputError, clip, short

#: Seconds to wait for a scheduler address to answer.
CONNECT_TIMEOUT_S = 10.0
#: What the extra is called in the error when Dask is missing.
EXTRA_HINT = "pip install 'skicarve[sweep]'"
#: The environment of the LocalCluster's worker processes (Dask's
#: ``distributed.nanny.pre-spawn-environ``): one BLAS/OpenMP thread, as Dask sets, but
#: without its ``MALLOC_TRIM_THRESHOLD_=65536``, which makes the solver's many small
#: allocations ~20 % dearer in CPU time (measured: 39 carved turns in one worker, 0.17 s
#: with it, 0.14 s without, 0.13-0.15 s in the main process).
WORKER_ENVIRON = {"OMP_NUM_THREADS": 1, "MKL_NUM_THREADS": 1, "OPENBLAS_NUM_THREADS": 1}
#: The Dask configuration of the LocalCluster: :data:`WORKER_ENVIRON`, and no statistical
#: profiler in the workers (it samples the task thread 100 times a second; measured on a
#: loaded 2-core machine, the worker's CPU time beyond its tasks fell from 33 % to 12 % of
#: the tasks' without it).
WORKER_CONFIG = {
    "distributed.nanny.pre-spawn-environ": WORKER_ENVIRON,
    "distributed.worker.profile.enabled": False,
    # keeps a closing worker's failed heartbeat (benign, at shutdown) off the terminal
    "distributed.worker.preload": ["skicarve.analyses._worker_setup"],
}


def check_scheduler(scheduler) -> Any:
    """``"serial"``, ``"local"``, a Dask scheduler address (``tcp://host:8786``,
    ``tls://...``) or a :class:`distributed.Client` (anything with ``submit`` and
    ``gather``), returned as given; anything else is an InputError naming ``scheduler``.

    >>> check_scheduler("tcp://10.0.0.2:8786")
    'tcp://10.0.0.2:8786'
    """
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


def _need_extra(module: str):
    """``module`` of the sweep extra, imported; else an InputError naming ``scheduler``."""
    try:
        return importlib.import_module(module)
    except ImportError:
        name = module.split(".")[0]
        why = f"needs the sweep extra ({name} is not installed): {EXTRA_HINT}"
        raise InputError("scheduler", why) from None


@contextlib.contextmanager
def open_client(scheduler, n_workers: int | None = None, config: dict | None = None) -> Iterator[Any]:
    """A :class:`distributed.Client` for ``"local"`` (a new LocalCluster of ``n_workers``
    single-threaded worker processes, default one per core, with the Dask configuration
    ``config``, default :data:`WORKER_CONFIG`; closed at the end) or an address (which
    must answer within :data:`CONNECT_TIMEOUT_S`); a given Client is used as it is. Not
    for ``"serial"``.

    Raises
    ------
    InputError
        Naming ``scheduler``: Dask is not installed, or the address does not answer.
    """
    scheduler = check_scheduler(scheduler)
    if scheduler == "serial":
        raise ValueError("open_client needs a Dask scheduler, not 'serial'")
    if not isinstance(scheduler, str):
        yield scheduler
        return
    distributed = _need_extra("distributed")
    if scheduler == "local":
        import dask

        with (
            dask.config.set(WORKER_CONFIG if config is None else config),
            distributed.LocalCluster(
                n_workers=n_workers or os.cpu_count() or 1,
                threads_per_worker=1,
                processes=True,
                dashboard_address=":0",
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
