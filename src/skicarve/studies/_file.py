"""Study files: the axes of a sweep and what to compute, read and checked before any work.

A study is a TOML file (or the same structure as a dict)::

    compute = "turn"                       # or "equilibrium", "limit"
    [axes]
    ski = ["A", "B", "my_ski.toml"]        # built-in names or ski files (relative to the study)
    snow = ["medium", "hard"]              # presets, or tables {preset, k, yield_pressure, law}
    mass = [60, 80, 100]                   # a list: a dimension of the results
    slope_deg = 20                         # a scalar: a scalar coordinate
    speed = {start = 6, stop = 14, num = 17}
    traverse_deg = {start = 0, stop = 180, step = 5}

``"ski.<param>"`` axes (``"ski.EI_max" = [400, 600, 800]``) sweep the parameters of
the catalogue ski (:func:`skicarve.Ski.from_catalogue`) instead of naming skis; the
other catalogue parameters are set in a ``[catalogue]`` table. ``[options]`` holds
``n_elements`` (FE elements per equilibrium) and ``backend``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .._errors import InputError, check_keys, check_string, short, toml_float
from ..analyses.equilibrium import ski_arrays
from ..analyses.sweep import COMPUTES, Compute
from ..model.ski import Ski
from ..model.snow import SnowLaw
from ..solvers.backend import Backend

# the axes and the reading of their values moved to _axes; their names stay importable here
from ._axes import (  # noqa: F401
    _NUM,
    AXES,
    CATALOGUE_PARAMS,
    INNER,
    MAX_CELLS,
    MAX_CELLS_FORCED,
    RANGE_FORM,
    SNOW_KEYS,
    Axis,
    _catalogue_skis,
    _check_range,
    _field,
    _is_number,
    _numbers,
    _resolve_ski,
    _snow,
    _span,
    _strings,
    parse_axis,
)

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

TOP_KEYS = ("compute", "title", "description", "axes", "catalogue", "options")
OPTION_KEYS = ("n_elements", "backend", "lines_per_task")


@dataclass(frozen=True, eq=False)
class Study:
    """A parsed, validated study (:func:`load_study`).

    Attributes
    ----------
    compute : {"turn", "equilibrium", "limit"}
    axes : tuple of Axis
        In the order of the file; the dimensions of the results are the non-scalar ones.
    skis : tuple of Ski
        The skis of the ``ski`` axis (or of the product of the ``ski.*`` axes, in C order).
    snows : tuple of SnowLaw
        The snows of the ``snow`` axis.
    inner : str or None
        The axis each task computes along, warm-starting cell to cell.
    n_elements, backend, lines_per_task
        The options.
    title : str
    text : str
        The canonical JSON of the study (what its hash is taken of).
    """

    compute: Compute
    axes: tuple[Axis, ...]
    skis: tuple[Ski, ...]
    snows: tuple[SnowLaw, ...]
    inner: str | None
    n_elements: int = 200
    backend: Backend = "auto"
    lines_per_task: int = 1
    title: str = ""
    text: str = ""
    catalogue: dict = dataclasses.field(default_factory=dict)

    @property
    def dims(self) -> tuple[str, ...]:
        return tuple(a.name for a in self.axes if not a.scalar)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(a.values) for a in self.axes if not a.scalar)

    @property
    def n_cells(self) -> int:
        return math.prod(self.shape)

    def axis(self, name: str) -> Axis:
        for a in self.axes:
            if a.name == name:
                return a
        raise KeyError(name)

    @property
    def ski_dims(self) -> tuple[str, ...]:
        """The axes that select the ski: ``ski``, or the ``ski.*`` axes."""
        return tuple(a.name for a in self.axes if a.name == "ski" or a.name.startswith("ski."))

    @property
    def key(self) -> str:
        """SHA-256 of the study (canonical JSON, the skis' contents, the skicarve version):
        finished chunks of a run are reused by a rerun with the same key only."""
        h = hashlib.sha256(self.text.encode())
        for ski in self.skis:
            h.update(ski_arrays(ski).key.encode())
        from .. import __version__

        h.update(__version__.encode())
        return h.hexdigest()

    def __repr__(self) -> str:
        dims = " x ".join(f"{n} {len(self.axis(n).values)}" for n in self.dims) or "one cell"
        return f"<Study {self.compute}: {dims} = {self.n_cells:,} cells>"


#: ``lines_per_task = "auto"`` aims at this many cells per task: ~0.4 s of CPU for carved
#: turns (3.7 ms each), so that Dask's cost per task (~15 ms of a worker's CPU measured on
#: a loaded 2-core machine, ~2 ms of the scheduler's) stays a few per cent ...
AUTO_CELLS_PER_TASK = 100
#: ... while a study keeps at least this many tasks (to balance the workers and to resume).
AUTO_MIN_TASKS = 16


def auto_lines_per_task(n_lines: int, n_inner: int) -> int:
    """Lines per task for ``lines_per_task = "auto"``: about :data:`AUTO_CELLS_PER_TASK`
    cells per task, but at least :data:`AUTO_MIN_TASKS` tasks when there are that many lines."""
    want = math.ceil(AUTO_CELLS_PER_TASK / max(n_inner, 1))
    return max(1, min(want, n_lines // AUTO_MIN_TASKS))


def _canonical(v):
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, Mapping):
        return {k: _canonical(v[k]) for k in sorted(v)}
    if isinstance(v, (list, tuple)):
        return [_canonical(x) for x in v]
    return v


def load_study(study, *, base: str | os.PathLike | None = None) -> Study:
    """Read and check a study: a path to a TOML file, or its content as a dict.

    Every problem is an :class:`~skicarve.InputError` naming the field (``axes.mass[2]``,
    ``axes."ski.EI_max"``, ``compute``) and the expected form, before anything is
    computed; ski files are read and catalogue skis built here.

    Parameters
    ----------
    study : str, Path or dict
    base : path, optional
        The folder relative ski files are read from (default: the study file's folder,
        or the current one for a dict).

    Returns
    -------
    Study

    Examples
    --------
    >>> from skicarve.studies import load_study
    >>> s = load_study(
    ...     {
    ...         "compute": "turn",
    ...         "axes": {
    ...             "ski": "A",
    ...             "snow": "hard",
    ...             "mass": [60, 80],
    ...             "slope_deg": 20,
    ...             "speed": 9,
    ...             "traverse_deg": {"start": 0, "stop": 180, "step": 45},
    ...         },
    ...     }
    ... )
    >>> s
    <Study turn: mass 2 x traverse_deg 5 = 10 cells>
    """
    if isinstance(study, Study):
        return study
    doc, base_path = read_document(study, base)
    check_keys("", doc, TOP_KEYS, required=("axes",))
    compute = check_compute(doc.get("compute", "turn"))
    title = check_string("title", doc.get("title", ""))
    axes_doc, cat_axes = axes_table(doc["axes"], compute)
    catalogue = catalogue_table(doc.get("catalogue", {}))
    n_elements, backend, lines_per_task = study_options(doc.get("options", {}))
    axes, skis, snows = parse_axes(axes_doc, base_path)
    if cat_axes:
        skis = _catalogue_skis([a for a in axes if a.name.startswith("ski.")], catalogue)
    inner = inner_axis(compute, axes)
    if not isinstance(lines_per_task, int):  # "auto"
        lines_per_task = auto_lines(axes, inner)
    canon = {
        "compute": compute,
        "axes": [[a.name, list(a.values), a.scalar] for a in axes],
        "catalogue": catalogue,
        "options": {"n_elements": n_elements, "backend": backend, "lines_per_task": lines_per_task},
        "snows": [repr(s) for s in snows],
    }
    text = json.dumps(_canonical(canon), sort_keys=True, ensure_ascii=True)
    return Study(
        compute=compute,
        axes=tuple(axes),
        skis=tuple(skis),
        snows=tuple(snows),
        inner=inner,
        n_elements=n_elements,
        backend=backend,
        lines_per_task=lines_per_task,
        title=title,
        text=text,
        catalogue=catalogue,
    )


# ------------------------------------------------------- the steps of load_study, in order
def read_document(study, base: str | os.PathLike | None) -> tuple[dict, Path | None]:
    """The study as a dict, and the folder relative ski files are read from: the file's
    folder for a path (unless ``base`` is given), ``base`` or None for a dict."""
    if isinstance(study, (str, os.PathLike)):
        from ..io.ski_files import read_toml

        path = Path(study)
        doc = read_toml(path, "study")
        base = path.parent if base is None else base
    elif isinstance(study, Mapping):
        doc = dict(study)
    else:
        raise InputError("study", f"expected a TOML file or a dict, got {type(study).__name__}")
    return doc, Path(base) if base is not None else None


def check_compute(compute) -> Compute:
    """``compute``, one of :data:`~skicarve.analyses.sweep.COMPUTES`."""
    if compute not in COMPUTES:
        raise InputError(
            "compute", f"expected one of {', '.join(map(repr, COMPUTES))}, got {short(compute, 30)}"
        )
    return compute


def axes_table(axes_doc, compute: Compute) -> tuple[dict[str, Any], list[str]]:
    """The ``[axes]`` table with its names checked against ``compute`` (the dotted keys
    ``ski.EI_max`` unfolded into ``"ski.EI_max"``), and the names of its catalogue
    (``ski.*``) axes. Raises an InputError for a name that is not an axis of ``compute``,
    for ``ski`` beside ``ski.*`` axes, and for a required axis that is missing."""
    if not isinstance(axes_doc, Mapping):
        raise InputError("axes", "expected a table of axes ([axes])")
    axes_doc = dict(axes_doc)
    # `ski.EI_max = [...]` without quotes is a dotted key: axes.ski = {EI_max = [...]}
    if isinstance(axes_doc.get("ski"), Mapping) and "preset" not in axes_doc["ski"]:
        for k, v in axes_doc.pop("ski").items():
            axes_doc[f"ski.{k}"] = v
    cat_axes = [k for k in axes_doc if k.startswith("ski.")]
    allowed = ("ski", "snow", *AXES[compute], *(f"ski.{p}" for p in CATALOGUE_PARAMS))
    for k in axes_doc:
        if k not in allowed:
            if k in _NUM:
                raise InputError(
                    _field(k),
                    f"is not an axis of compute = {compute!r}; its axes: "
                    f"ski, snow, {', '.join(AXES[compute])}",
                )
            check_keys("axes", {k: None}, allowed)
    if "ski" in axes_doc and cat_axes:
        raise InputError(
            _field(cat_axes[0]),
            "give either axes.ski (names or files) or catalogue parameters (ski.<param>), not both",
        )
    required = ["snow", *(n for n in AXES[compute] if _NUM[n][5] is None)]
    if not cat_axes:
        required.insert(0, "ski")
    for k in required:
        if k not in axes_doc:
            raise InputError(_field(k), f"is required for compute = {compute!r}")
    return axes_doc, cat_axes


def catalogue_table(table) -> dict[str, Any]:
    """The ``[catalogue]`` table: catalogue parameters (:data:`CATALOGUE_PARAMS`), numbers."""
    catalogue = dict(table)
    check_keys("catalogue", catalogue, CATALOGUE_PARAMS)
    for k, v in catalogue.items():
        if not _is_number(v):
            raise InputError(f"catalogue.{k}", f"expected a number, got {short(v, 30)}")
    return catalogue


def study_options(table) -> tuple[int, Backend, int | str]:
    """``n_elements`` (default 200), ``backend`` (``"auto"``) and ``lines_per_task``
    (``"auto"``) of the ``[options]`` table, checked."""
    options = dict(table)
    check_keys("options", options, OPTION_KEYS)
    n_elements = options.get("n_elements", 200)
    if not isinstance(n_elements, int) or isinstance(n_elements, bool) or not 10 <= n_elements <= 100_000:
        raise InputError(
            "options.n_elements", f"expected an integer in [10, 100000], got {short(n_elements)}"
        )
    backend = options.get("backend", "auto")
    if backend not in ("auto", "numba", "numpy"):
        raise InputError("options.backend", f"expected 'auto', 'numba' or 'numpy', got {short(backend, 30)}")
    lines_per_task = options.get("lines_per_task", "auto")
    if lines_per_task != "auto" and (
        not isinstance(lines_per_task, int) or isinstance(lines_per_task, bool) or lines_per_task < 1
    ):
        raise InputError(
            "options.lines_per_task", f"expected an integer >= 1 or 'auto', got {short(lines_per_task)}"
        )
    return n_elements, backend, lines_per_task


def parse_axes(axes_doc: Mapping[str, Any], base: Path | None) -> tuple[list[Axis], list[Ski], list[SnowLaw]]:
    """The axes of a checked ``[axes]`` table (:func:`axes_table`), in its order, with the
    skis of the ``ski`` axis and the snows of the ``snow`` axis (:func:`parse_axis`)."""
    axes: list[Axis] = []
    skis: list[Ski] = []
    snows: list[SnowLaw] = []
    for name, spec in axes_doc.items():
        axis, axis_skis, axis_snows = parse_axis(name, spec, base)
        axes.append(axis)
        skis += axis_skis
        snows += axis_snows
    return axes, skis, snows


def inner_axis(compute: Compute, axes: list[Axis]) -> str | None:
    """The axis each task computes along: the first of :data:`INNER` ``[compute]`` that is
    a dimension (not a scalar), or None when every axis is a scalar."""
    dims = [a.name for a in axes if not a.scalar]
    return next((n for n in INNER[compute] if n in dims), None)


def auto_lines(axes: list[Axis], inner: str | None) -> int:
    """``lines_per_task = "auto"`` for these axes (:func:`auto_lines_per_task` of the
    number of lines and the cells per line)."""
    n_inner = len(next(a for a in axes if a.name == inner).values) if inner else 1
    n_lines = math.prod(len(a.values) for a in axes if not a.scalar) // n_inner
    return auto_lines_per_task(n_lines, n_inner)


def loads_study(text: str, *, base: str | os.PathLike | None = None) -> Study:
    """:func:`load_study` of TOML text."""
    try:
        doc = tomllib.loads(text, parse_float=toml_float("study", text))
    except tomllib.TOMLDecodeError as exc:
        raise InputError("study", f"not valid TOML: {exc}") from None
    return load_study(doc, base=base)
