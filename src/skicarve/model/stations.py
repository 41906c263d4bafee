"""What a table of stations along a ski's axis gives by itself: a profile linearly
interpolated between the stations, the ends and the length. Shared by the model's
:class:`~skicarve.model.ski.Ski` and the solvers' view of it,
:class:`~skicarve.solvers.discretisation.SkiArrays` (a layer above the model)."""

from __future__ import annotations

import numpy as np


class Stations:
    """Mixin of a ski tabulated at the stations ``x`` [m] (increasing, binding at 0) with
    profiles as attributes of the same length (``half_width``, ``EI``, ...).

    >>> import skicarve as sc
    >>> ski = sc.Ski.from_catalogue()
    >>> w0 = ski.interp("half_width", 0.0)
    >>> print(f"{ski.x_tail:.3f} {ski.x_tip:.3f} {ski.length:.2f} m, w(0) = {1e3 * w0:.1f} mm")
    -0.822 0.878 1.70 m, w(0) = 33.0 mm
    """

    x: np.ndarray

    def interp(self, name: str, x) -> np.ndarray:
        """Profile ``name`` linearly interpolated at ``x`` [m]."""
        return np.interp(x, self.x, getattr(self, name))

    @property
    def x_tail(self) -> float:
        """Tail end [m]."""
        return float(self.x[0])

    @property
    def x_tip(self) -> float:
        """Shovel tip end [m]."""
        return float(self.x[-1])

    @property
    def length(self) -> float:
        """Projected length l [m]."""
        return self.x_tip - self.x_tail
