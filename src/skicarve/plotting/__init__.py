"""Figures of the analyses: a ski's planform, camber and stiffness (one ski or several side
by side), comparisons and design fronts, the stiffness profile of a layup, a bending-test
fit, the carving diagram, the torsion sensitivity of the validation and a simulated run.

The ``plot_*`` functions draw on the matplotlib axes they are given (``ax=`` for one
panel, ``axes=`` for a multi-panel plot, as many as it needs) and return them; without
axes they draw on new ones from :func:`matplotlib.pyplot.subplots`, so they show inline
in a notebook. The ``*_figure`` functions build a whole
:class:`~matplotlib.figure.Figure` without pyplot (what the command line saves). The
library never switches the matplotlib backend: the command line chooses it.

The figures live in modules by topic, each name importable from ``skicarve.plotting``:
``ski`` (skis side by side), ``stiffness`` (a layup's profile, a bending-test fit),
``diagram`` (the carving diagram), ``torsion`` (the validation's torsion sensitivity),
``run`` (a simulated run) and ``compare`` (comparisons of skis, design fronts); ``_base``
holds the helpers they share.

Examples
--------
>>> import matplotlib.pyplot as plt  # doctest: +SKIP
>>> fig, ax = plt.subplots()  # doctest: +SKIP
>>> plot_carving_diagram(diag, ax=ax)  # doctest: +SKIP
"""

from __future__ import annotations

# the figures by topic; every name stays importable from skicarve.plotting
from ._base import _ax, _axes, _figure, _legend_line  # noqa: F401
from .compare import (  # noqa: F401
    comparison_figures,
    pareto_figure,
    plot_carving_limits,
    plot_edge_pressure,
    plot_pareto,
    plot_turn_along,
)
from .diagram import _pressure_scale, _shear_contour, _yield_contour, diagram_figure, plot_carving_diagram  # noqa: F401
from .run import animate_run, plot_run_pressure, plot_run_timeseries, plot_run_track, run_figure  # noqa: F401
from .ski import _ski_list, plot_camber, plot_planform, plot_ski, plot_stiffness_along, ski_figure  # noqa: F401
from .stiffness import bending_figure, plot_bending_fit, plot_stiffness, stiffness_figure  # noqa: F401
from .torsion import plot_torsion_sensitivity, torsion_figure  # noqa: F401

__all__ = [
    "animate_run",
    "bending_figure",
    "comparison_figures",
    "diagram_figure",
    "pareto_figure",
    "plot_bending_fit",
    "plot_camber",
    "plot_carving_diagram",
    "plot_carving_limits",
    "plot_edge_pressure",
    "plot_pareto",
    "plot_planform",
    "plot_run_pressure",
    "plot_run_timeseries",
    "plot_run_track",
    "plot_ski",
    "plot_stiffness",
    "plot_stiffness_along",
    "plot_torsion_sensitivity",
    "plot_turn_along",
    "run_figure",
    "ski_figure",
    "stiffness_figure",
    "torsion_figure",
]
