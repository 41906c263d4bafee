"""Running a study: :func:`sweep` checks the run, skips the tasks finished before,
runs the others on the chosen scheduler and builds the dataset. The pieces live beside
it: the tasks in ``_plan``, the schedulers (serial, a local Dask cluster, a Dask
scheduler address) in ``_schedulers``, the finished chunks on disk and the dataset in
``_results``.

A task is ``lines_per_task`` lines of the study (:class:`~skicarve.analyses.sweep.Line`:
one ski, one snow, fixed conditions, the inner axis stepped with warm starts), computed
by :func:`skicarve.analyses.sweep.run_lines`, the same function whatever the
scheduler. A line's result depends only on the line, so the serial, the distributed
and the resumed runs give the same numbers, bit for bit.
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._errors import InputError, short
from ..analyses.sweep import VARIABLES
from ._file import MAX_CELLS, MAX_CELLS_FORCED, Study, load_study

# the tasks, the schedulers and the results moved to _plan, _schedulers and _results;
# their names stay importable here
from ._plan import Task, _defaults, _outer_dims, plan  # noqa: F401
from ._results import SOURCE, Parts, _ski_snow_coords, _umask, _version, open_results, save, to_dataset  # noqa: F401
from ._schedulers import (  # noqa: F401
    CONNECT_TIMEOUT_S,
    EXTRA_HINT,
    RETRIES,
    WORKER_CONFIG,
    WORKER_ENVIRON,
    _need,
    _run_dask,
    _run_serial,
    check_scheduler,
    open_client,
)


@dataclass
class RunInfo:
    """What a run did: tasks and cells computed and loaded from finished parts, its wall
    time [s] and the scheduler."""

    tasks: int = 0
    tasks_loaded: int = 0
    cells: int = 0
    cells_loaded: int = 0
    seconds: float = 0.0
    scheduler: str = "serial"


def sweep(
    study,
    *,
    scheduler="serial",
    out: str | os.PathLike | None = None,
    force: bool = False,
    progress: Callable[[int, int], None] | None = None,
    n_workers: int | None = None,
    keep_parts: bool = False,
    info: RunInfo | None = None,
):
    """Run a study (:func:`skicarve.studies.load_study`) and return its results.

    Parameters
    ----------
    study : str, Path, dict or Study
        A study file (TOML), its content as a dict, or a loaded :class:`Study`.
    scheduler : {"serial", "local"}, str or distributed.Client
        ``"serial"`` in this process; ``"local"``, a :class:`distributed.LocalCluster` with
        one single-threaded worker process per core (``n_workers`` to choose); the address
        of a running Dask scheduler (``"tcp://host:8786"``); or a Client.
    out : path, optional
        Where to save the results: ``.nc`` (NetCDF 3, xarray's scipy engine) or
        ``.zarr`` (needs zarr). Finished tasks are saved as they complete in
        ``<out>.parts/`` and reused by a rerun of the same study (same content, same
        skicarve version); they are removed once ``out`` is written (unless ``keep_parts``).
    force : bool
        Run a study of more than :data:`~skicarve.studies.MAX_CELLS` cells.
    progress : callable(done, total), optional
        Called with the cells done (loaded ones included) after each task.
    info : RunInfo, optional
        Filled with what the run did.

    Returns
    -------
    xarray.Dataset
        One dimension per axis with a list of values, one variable per scalar of a cell
        (:data:`skicarve.analyses.sweep.VARIABLES`), units and sources in the attributes.

    Raises
    ------
    InputError
        Bad study, too many cells, an unknown or unreachable scheduler, a missing extra;
        always before any work.

    Examples
    --------
    >>> import skicarve as sc
    >>> ds = sc.sweep(
    ...     {
    ...         "compute": "turn",
    ...         "axes": {
    ...             "ski": "A",
    ...             "snow": "hard",
    ...             "mass": 80,
    ...             "slope_deg": 20,
    ...             "speed": [6, 9],
    ...             "traverse_deg": [45, 90],
    ...         },
    ...     }
    ... )
    >>> ds.radius.dims, ds.radius.shape
    (('speed', 'traverse_deg'), (2, 2))
    >>> print(ds.radius.sel(speed=9).round(2).values, ds.status.sel(speed=6).values)
    [14.76 12.63] [4 0]
    """
    t0 = time.perf_counter()
    study = load_study(study)
    n = study.n_cells
    if n > MAX_CELLS_FORCED:
        raise InputError("study", f"{n:,} cells exceed the most skicarve runs ({MAX_CELLS_FORCED:,})")
    if n > MAX_CELLS and not force:
        raise InputError("study", f"{n:,} cells exceed {MAX_CELLS:,}; use force=True (--force) to run it")
    _need("xarray", "sweep")
    scheduler = check_scheduler(scheduler)
    out_path = None if out is None else Path(out)
    if out_path is not None and out_path.suffix.lower() not in (".nc", ".zarr"):
        raise InputError("out", f"expected a .nc or .zarr path, got {short(str(out), 60)}")
    if out_path is not None and out_path.suffix.lower() == ".zarr":
        _need("zarr", "out", "pip install zarr")  # not part of the sweep extra
    info = RunInfo() if info is None else info
    info.scheduler = scheduler if isinstance(scheduler, str) else "client"
    tasks = plan(study)
    parts = None if out_path is None else Parts(out_path, study.key)
    results: dict[int, dict[str, np.ndarray]] = {}
    cells_of = {t.number: sum(len(line.values) for line in t.lines) for t in tasks}
    if parts is not None:  # parts of this study's tasks, whole (a damaged one is recomputed)
        names = set(VARIABLES[study.compute])
        results = {
            k: v
            for k, v in parts.done().items()
            if k in cells_of and set(v) == names and all(a.shape == (cells_of[k],) for a in v.values())
        }
    todo = [t for t in tasks if t.number not in results]
    done_cells = sum(cells_of[k] for k in results)
    info.tasks_loaded, info.cells_loaded = len(results), done_cells
    if progress:
        progress(done_cells, n)
    if todo:
        with contextlib.ExitStack() as stack:
            if scheduler == "serial":
                stream = _run_serial(study, todo)
            else:
                client = stack.enter_context(open_client(scheduler, n_workers))
                stream = _run_dask(client, study, todo)
            for task, arrays in stream:
                if parts is not None:
                    parts.save(task.number, arrays)
                results[task.number] = arrays
                done_cells += cells_of[task.number]
                info.tasks += 1
                info.cells += cells_of[task.number]
                if progress:
                    progress(done_cells, n)
    ds = to_dataset(study, tasks, results)
    if out_path is not None:
        save(ds, out_path)
        if parts is not None and not keep_parts:
            parts.remove()
    info.seconds = time.perf_counter() - t0
    return ds


def describe(study: Study) -> str:
    """One line: the dimensions, cells and tasks of a study."""
    return f"{study!r}, {len(plan(study)):,} tasks"


__all__ = ["RunInfo", "Task", "describe", "open_results", "plan", "save", "sweep", "to_dataset"]
