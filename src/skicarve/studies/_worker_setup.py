"""The worker preload's old place: :mod:`skicarve.analyses._worker_setup` (shared by the
studies' and the design's LocalClusters)."""

from ..analyses._worker_setup import CLOSING, HEARTBEAT_FAILED, ShutdownHeartbeatFilter, dask_setup

__all__ = ["CLOSING", "HEARTBEAT_FAILED", "ShutdownHeartbeatFilter", "dask_setup"]
