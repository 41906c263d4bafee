"""The tasks of a study: its cells grouped into lines (one ski, one snow, fixed
conditions, the inner axis stepped with warm starts) and the lines into tasks."""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from ..analyses.sweep import Line
from ._axes import _NUM, AXES
from ._file import Study


@dataclass(frozen=True)
class Task:
    """One task: its number, and its lines with the index of each in the study's
    outer (non-inner) dimensions."""

    number: int
    outer: tuple[tuple[int, ...], ...]
    lines: tuple[Line, ...]


def _outer_dims(study: Study) -> list[str]:
    return [d for d in study.dims if d != study.inner]


def plan(study: Study) -> list[Task]:
    """The tasks of a study, in C order of its outer dimensions."""
    outer = _outer_dims(study)
    shapes = [len(study.axis(d).values) for d in outer]
    ski_axes = [a for a in study.axes if a.name == "ski" or a.name.startswith("ski.")]
    ski_shape = [len(a.values) for a in ski_axes]
    inner_vals = study.axis(study.inner).values if study.inner else (None,)
    lines, index = [], []
    for idx in itertools.product(*(range(n) for n in shapes)):
        pos = dict(zip(outer, idx, strict=True))
        ski_idx = [pos.get(a.name, 0) for a in ski_axes]
        ski = study.skis[int(np.ravel_multi_index(ski_idx, ski_shape)) if ski_shape else 0]
        snow = study.snows[pos.get("snow", 0)]
        fixed: dict[str, float] = {}
        for a in study.axes:
            if a.name in ("ski", "snow") or a.name.startswith("ski.") or a.name == study.inner:
                continue
            fixed[a.name] = float(a.values[pos[a.name]] if a.name in pos else a.values[0])
        _defaults(study, fixed)
        values: tuple[float, ...]
        if study.inner is None:  # every axis a scalar: one line of one cell
            along = next(iter(fixed))
            values = (fixed.pop(along),)
        else:
            along, values = study.inner, tuple(float(v) for v in inner_vals)
        lines.append(Line(ski=ski, snow=snow, fixed=fixed, along=along, values=values))
        index.append(idx)
    k = study.lines_per_task
    return [
        Task(i, tuple(index[j : j + k]), tuple(lines[j : j + k]))
        for i, j in enumerate(range(0, len(lines), k))
    ]


def _defaults(study: Study, fixed: dict[str, float]) -> None:
    for name in AXES[study.compute]:
        default = _NUM[name][5]
        if name not in fixed and name != study.inner and default is not None:
            fixed[name] = default
