"""The helpers every plotting module shares: the caller's axes or new ones from pyplot,
a Figure without pyplot, a legend line."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure


def _axes(axes, n: int, **subplots_kw: Any) -> np.ndarray:
    """``axes`` as an array of n axes; new ones from pyplot when None."""
    if axes is None:
        import matplotlib.pyplot as plt

        _, axes = plt.subplots(n, 1, squeeze=False, layout="constrained", **subplots_kw)
    arr = np.asarray(axes, dtype=object).ravel()
    if arr.size != n:
        raise ValueError(f"axes: expected {n} matplotlib axes, got {arr.size}")
    return arr


def _ax(ax) -> Axes:
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(layout="constrained")
    return ax


def _figure(**kw: Any) -> Figure:
    from matplotlib.figure import Figure

    return Figure(layout="constrained", **kw)


def _legend_line(colour, label, ls="-"):
    from matplotlib.lines import Line2D

    return Line2D([], [], color=colour, ls=ls, lw=2.0, label=label)
