"""The paper's study of ski A and ski B (Section 3 of [1]_): computation, tables,
figures and an HTML report.  ``skicarve paper`` runs it.

- :mod:`~skicarve.paper.skis`: the reconstructions of ski A and ski B and the reason
  for each choice;
- :mod:`~skicarve.paper.study`: the cases and :func:`compute_study` (no files);
- :mod:`~skicarve.paper.tables`: Tab. 1–5 and the targets table as strings;
- :mod:`~skicarve.paper.figures`: ``plot_*(…, ax=)`` panels and the study's figures;
- :mod:`~skicarve.paper.report`: the summary, provenance, ``report.html`` and :func:`run_study`.

References
----------
.. [1] P. Kaps, M. Mössner, W. Nachbauer, R. Stenberg, "Pressure distribution
   under a ski during carved turns", Science and Skiing II, 2001.
"""

from . import figures
from .figures import study_figures
from .report import headline, run_study, summary
from .study import (
    MASS,
    PAPER_YIELD_PRESSURE,
    SLOPE_DEG,
    SPEEDS,
    TARGETS,
    TRAVERSES,
    YIELD_CASE,
    YIELD_LAW_PRESSURE,
    Failure,
    StudyResult,
    compute_study,
)
from .tables import TABLE_TITLES, tables

__all__ = [
    "MASS",
    "PAPER_YIELD_PRESSURE",
    "SLOPE_DEG",
    "SPEEDS",
    "TARGETS",
    "TRAVERSES",
    "YIELD_CASE",
    "YIELD_LAW_PRESSURE",
    "Failure",
    "StudyResult",
    "TABLE_TITLES",
    "compute_study",
    "figures",
    "study_figures",
    "headline",
    "run_study",
    "summary",
    "tables",
]
