"""The results of a study on disk and in memory: the finished tasks of a run
(``<out>.parts/``, reused by a rerun), the :class:`xarray.Dataset` of a finished study,
and its writing (NetCDF 3 or Zarr) and reading back."""

from __future__ import annotations

import contextlib
import logging
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from ..analyses.sweep import STR_DTYPE, VARIABLES
from ._file import Study
from ._plan import Task, _outer_dims

logger = logging.getLogger(__name__)


def _version() -> str:
    from .. import __version__

    return __version__


class Parts:
    """The finished tasks of a run on disk: ``<out>.parts/<key>/task-NNNNNN.npz``, each
    written atomically as its task completes; a rerun of the same study (same key) loads
    them instead of computing them again."""

    def __init__(self, out: Path, key: str):
        self.root = Path(f"{out}.parts")
        self.folder = self.root / key[:20]

    def path(self, number: int) -> Path:
        return self.folder / f"task-{number:06d}.npz"

    def done(self) -> dict[int, dict[str, np.ndarray]]:
        found: dict[int, dict[str, np.ndarray]] = {}
        if not self.folder.is_dir():
            return found
        for p in sorted(self.folder.glob("task-*.npz")):
            try:
                with np.load(p, allow_pickle=False) as z:
                    found[int(p.stem.split("-")[1])] = {k: z[k] for k in z.files}
            except (OSError, ValueError, KeyError) as exc:  # a damaged part is recomputed
                logger.warning("ignoring the unreadable part %s: %s", p, exc)
        return found

    def save(self, number: int, arrays: dict[str, np.ndarray]) -> None:
        self.folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=self.folder, prefix=".task-", suffix=".npz")
        os.close(fd)
        try:
            np.savez(tmp, **arrays)  # type: ignore[arg-type]
            os.replace(tmp, self.path(number))
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            raise

    def remove(self) -> None:
        shutil.rmtree(self.folder, ignore_errors=True)
        with contextlib.suppress(OSError):
            self.root.rmdir()  # only when no other study's parts are in it


# ---------------------------------------------------------------------------- dataset
SOURCE = (
    "skicarve {version}: the ski on the snow as a coupled bending-torsion beam on a snow foundation, "
    "solved by finite elements (Kaps, Mossner, Nachbauer & Stenberg, Pressure distribution under a ski "
    "during carved turns, Science and Skiing II, 2001)"
)


def to_dataset(study: Study, tasks: list[Task], results: dict[int, dict[str, np.ndarray]]):
    """The :class:`xarray.Dataset` of a finished study."""
    import xarray as xr

    from ..analyses.sweep import cell_status

    spec = VARIABLES[study.compute]
    outer = _outer_dims(study)
    oshape = tuple(len(study.axis(d).values) for d in outer)
    n_in = len(study.axis(study.inner).values) if study.inner else 1
    data = {}
    for name, var in spec.items():
        fill: Any = np.nan if var.kind == "f" else (-1 if var.kind == "i" else "unknown")
        dtype = float if var.kind == "f" else (np.int32 if var.kind == "i" else STR_DTYPE)
        data[name] = np.full((*oshape, n_in), fill, dtype=dtype)
    for task in tasks:
        arrays = results[task.number]
        for j, idx in enumerate(task.outer):
            for name in spec:
                data[name][idx] = arrays[name][j * n_in : (j + 1) * n_in]
    order = [*outer, study.inner] if study.inner else outer
    dims = list(study.dims)
    perm = [order.index(d) for d in dims] if study.inner else list(range(len(dims)))
    variables = {}
    for name, var in spec.items():
        arr = data[name] if study.inner else data[name][..., 0]
        arr = np.transpose(arr, perm) if study.inner else arr
        attrs: dict[str, Any] = {"long_name": var.long_name}
        if var.units:
            attrs["units"] = var.units
        if name == "status":
            table = cell_status(study.compute)
            attrs["flag_values"] = np.array(list(table), dtype=np.int32)
            attrs["flag_meanings"] = " ".join(table.values())
        variables[name] = (dims, np.ascontiguousarray(arr), attrs)
    coords: dict[str, Any] = {}
    for a in study.axes:
        attrs = {"long_name": a.long_name}
        if a.units:
            attrs["units"] = a.units
        vals = np.array(a.values, dtype=str if a.name in ("ski", "snow") else float)
        coords[a.name] = ((), vals[0], attrs) if a.scalar else ((a.name,), vals, attrs)
    _ski_snow_coords(study, coords)
    ds_attrs: dict[str, Any] = {
        "title": study.title or f"skicarve study: {study.compute}",
        "compute": study.compute,
        "source": SOURCE.format(version=_version()),
        "skicarve_version": _version(),
        "study_key": study.key,
        "study": study.text,
        "n_elements": study.n_elements,
        "conventions": "SI units; angles in degrees where the name ends in _deg",
    }
    return xr.Dataset(variables, coords=coords, attrs=ds_attrs)


def _ski_snow_coords(study: Study, coords: dict) -> None:
    """Extra coordinates along ``ski`` and ``snow``: sidecut radius, length, k, p_y."""
    if "ski" in study.dims:
        coords["ski_name"] = (("ski",), np.array([s.name for s in study.skis], dtype=str), {})
        coords["sidecut_radius"] = (
            ("ski",),
            np.array([s.sidecut_radius for s in study.skis]),
            {"units": "m", "long_name": "sidecut radius of the ski"},
        )
    if "snow" in study.dims:
        coords["snow_k"] = (
            ("snow",),
            np.array([s.k for s in study.snows]),
            {"units": "N m-3", "long_name": "snow stiffness k"},
        )
        coords["snow_yield_pressure"] = (
            ("snow",),
            np.array([np.nan if s.yield_pressure is None else s.yield_pressure for s in study.snows]),
            {"units": "Pa", "long_name": "yield pressure p_y of the snow"},
        )


def _umask() -> int:
    m = os.umask(0)
    os.umask(m)
    return m


def save(ds, path: Path) -> None:
    """Write the dataset atomically: NetCDF 3 (64-bit offsets) through xarray's scipy engine
    for ``.nc``, Zarr for ``.zarr``."""
    path = Path(path)
    if path.suffix.lower() == ".zarr":
        tmp = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}.", suffix=".part"))
        try:
            ds.to_zarr(tmp, mode="w")
            if path.exists():
                shutil.rmtree(path)
            os.replace(tmp, path)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        return
    fd, tmp_nc = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".part.nc")
    os.close(fd)
    try:
        ds.to_netcdf(tmp_nc, engine="scipy", format="NETCDF3_64BIT")
        os.chmod(tmp_nc, 0o666 & ~_umask())
        os.replace(tmp_nc, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp_nc)
        raise


def open_results(path: str | os.PathLike):
    """Read saved results back (:func:`xarray.open_dataset`, loaded into memory)."""
    import xarray as xr

    p = Path(path)
    if p.suffix.lower() == ".zarr":
        return xr.open_zarr(p).load()
    with xr.open_dataset(p, engine="scipy") as ds:
        return ds.load()
