"""What the worker processes of skicarve's own LocalClusters (a study's, a design's) run at
their start: a Dask worker preload (``distributed.worker.preload`` in
:data:`skicarve.analyses.scheduler.WORKER_CONFIG`; Dask calls :func:`dask_setup`).

It drops one benign record of Dask's at shutdown. When the cluster closes, each worker
stops its periodic heartbeat and closes its connections to the scheduler; a heartbeat
already in flight (a slow scheduler answers late, as on a loaded machine) then fails on
its closed connection, and ``distributed.worker`` logs "Failed to communicate with
scheduler during heartbeat." at ERROR with a traceback (``CommClosedError``), on the
worker's stderr, which is the user's terminal, after the sweep has finished and every
result has arrived. The filter drops that record only while the worker is closing or
closed; a heartbeat that fails while the worker runs, and every other record of Dask's,
are logged as before.
"""

from __future__ import annotations

import logging
import weakref

#: The message of the record (``distributed.worker.Worker.heartbeat``, on an OSError).
HEARTBEAT_FAILED = "Failed to communicate with scheduler during heartbeat."
#: The worker statuses (:class:`distributed.core.Status` names) of a worker that closes.
CLOSING = frozenset({"closing", "closing_gracefully", "closed"})


class ShutdownHeartbeatFilter(logging.Filter):
    """Drops :data:`HEARTBEAT_FAILED` while ``worker`` is closing or closed (or gone)."""

    def __init__(self, worker) -> None:
        super().__init__()
        self._worker = weakref.ref(worker)

    def filter(self, record: logging.LogRecord) -> bool:
        if record.msg != HEARTBEAT_FAILED:
            return True
        worker = self._worker()
        if worker is None:  # the worker is gone: the process is ending
            return False
        return getattr(worker.status, "name", None) not in CLOSING


def dask_setup(worker) -> None:
    """Dask's preload hook: the filter on ``distributed.worker`` for this worker."""
    logging.getLogger("distributed.worker").addFilter(ShutdownHeartbeatFilter(worker))
