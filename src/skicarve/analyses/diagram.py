"""The carving diagram: the maximum pressure of the equilibrium carved turn over speed
and traverse angle, with the yield contour, the shear margin ``L / C`` of the groove
wall and its contour, and the regions without a carved turn (:func:`carving_diagram`;
the carving limit of one case is in :mod:`skicarve.analyses.limits`).

References
----------
.. [1] P. Kaps, M. Mössner, W. Nachbauer, R. Stenberg, "Pressure distribution
   under a ski during carved turns", Science and Skiing II, 2001.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from .._errors import InputError, Interrupted, NoCarvedTurnError
from ..model import dynamics
from ..model.ski import Ski
from ..model.snow import SnowLaw
from ..solvers.backend import Backend, check_backend
from .groove_balance import reintegration_share
from .sweep import turn_line
from .turn import _validate as _validate_turn
from .turn_memory import LineMemory, Sample

logger = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class CarvingDiagram:
    """Max pressure over speed × traverse angle (:func:`carving_diagram`).

    Attributes
    ----------
    speed : ndarray (ns,)
        Speeds [m/s].
    traverse_deg : ndarray (nb,)
        Traverse angles [deg].
    max_pressure : ndarray (nb, ns)
        max k e [Pa]; NaN where there is no carved turn.
    status : ndarray (nb, ns) of int
        0 carved turn, 1 no carved turn by the skiing equation (too fast, or too
        slow for the traverse angle), 2 no equilibrium (solver or turn search failed).
    yield_pressure : float or None
        p_y [Pa].
    skiing_equation_limit : ndarray (nb,)
        Speed limit [m/s] of the skiing equation per traverse angle.
    seconds : float
        Wall time of the computation [s].
    shear_margin : ndarray (nb, ns) or None
        L / C of each carved turn [-] (the lateral force against the groove wall's shear
        capacity, :attr:`Turn.shear_margin`); NaN where there is no carved turn, None
        when the snow has no shear strength.
    skid_status : ndarray (nb, ns) of int
        The verdict's code per cell (:data:`skicarve.analyses.skid.SKID_STATUS`: 0
        carves, 1 skids (pressure), 2 skids (shear), 3 cannot tell); -1 where there is
        no carved turn.
    shear_strength : float or None
        S_f [Pa].
    reintegrated_miss : ndarray (nb, ns) or None
        The groove law without spring-back (``k_u = inf``): the global force balance of
        each carved cell's turn with the law re-integrated independently
        (:attr:`Equilibrium.reintegrated_force_residual`), as a fraction of the load
        ``Fz + m g`` [-], signed; NaN where there is no carved turn. None for the other
        snow laws (which do not compute it), and when no cell has a carved turn.
    """

    speed: np.ndarray
    traverse_deg: np.ndarray
    max_pressure: np.ndarray
    status: np.ndarray
    yield_pressure: float | None
    skiing_equation_limit: np.ndarray
    seconds: float
    ski_name: str = ""
    snow_label: str = ""
    mass: float = 0.0
    slope_deg: float = 0.0
    shear_margin: np.ndarray | None = None
    skid_status: np.ndarray | None = None
    shear_strength: float | None = None
    reintegrated_miss: np.ndarray | None = None

    def __repr__(self) -> str:
        carved = int((self.status == 0).sum())
        return (
            f"<CarvingDiagram {self.ski_name!r}, {self.mass:g} kg, slope {self.slope_deg:g}°: "
            f"{self.traverse_deg.size} traverse angles x {self.speed.size} speeds, {carved} "
            f"carved cells, {self.seconds:.1f} s>"
        )

    @property
    def per_cell_ms(self) -> float:
        """Wall time per cell [ms]."""
        return 1e3 * self.seconds / self.max_pressure.size

    def to_xarray(self):
        """The diagram as an :class:`xarray.Dataset` over ``(traverse_deg, speed)`` (needs
        xarray: ``pip install 'skicarve[sweep]'``)."""
        from .tidy import diagram_dataset

        return diagram_dataset(self)

    def to_dataframe(self):
        """The diagram as a tidy :class:`pandas.DataFrame`, one row per (angle, speed)."""
        return self.to_xarray().to_dataframe()


def _grid(name, values, lo, hi, unit):
    arr = np.asarray(values, float).ravel()
    if arr.size < 2 or not np.all(np.isfinite(arr)) or np.any(np.diff(arr) <= 0):
        raise InputError(name, f"expected at least 2 increasing finite values in [{lo:g}, {hi:g}] {unit}")
    if arr[0] < lo or arr[-1] > hi:
        raise InputError(name, f"expected values in [{lo:g}, {hi:g}] {unit}, got {arr[0]:g} to {arr[-1]:g}")
    return arr


#: Speeds of the default carving diagram.
DIAGRAM_SPEEDS = 40


def carving_diagram(
    ski: Ski,
    snow: SnowLaw,
    *,
    mass: float,
    slope_deg: float,
    speeds: Sequence[float] | None = None,
    traverse_deg: Sequence[float] | None = None,
    angulation_deg: float = 0.0,
    n_elements: int = 200,
    progress: Callable[[int, int], None] | None = None,
    backend: Backend = "auto",
) -> CarvingDiagram:
    """The carving diagram: max pressure and shear margin of the equilibrium turn over
    speed and traverse angle, and the verdict per cell (both criteria, those the snow
    has parameters for).

    Each traverse angle is swept from low to high speed, every turn warm-started
    from the previous one.

    Parameters
    ----------
    speeds : sequence of float, optional
        Speeds [m/s], increasing, in (0, 60]. Default DIAGRAM_SPEEDS (40) from 1 m/s to 5 %
        beyond the largest skiing-equation limit.
    traverse_deg : sequence of float, optional
        Traverse angles [deg], increasing, in [0, 180]. Default 0 to 180 by 5 (37).
    progress : callable(i, n), optional
        Called after each traverse angle.
    backend : {"auto", "numba", "numpy"}
        The compiled kernels or the numpy code (:mod:`skicarve.solvers.backend`).

    Examples
    --------
    >>> import skicarve as sc
    >>> d = sc.carving_diagram(
    ...     sc.builtin_ski("A"),
    ...     sc.snow_preset("hard"),
    ...     mass=80,
    ...     slope_deg=20,
    ...     speeds=[3, 6, 9],
    ...     traverse_deg=[45, 90, 135],
    ... )
    >>> d.max_pressure.shape
    (3, 3)
    >>> (d.max_pressure / 1e3).round(-1)
    array([[  nan,   nan,  530.],
           [ 260.,  470.,  760.],
           [ 520.,  670., 1030.]])
    >>> d.status
    array([[1, 1, 0],
           [0, 0, 0],
           [0, 0, 0]])
    >>> d.shear_margin.round(1)
    array([[nan, nan, 0.8],
           [0.4, 0.7, 1.2],
           [0.8, 1.1, 1.7]])
    >>> d.skid_status
    array([[-1, -1,  1],
           [ 1,  1,  2],
           [ 1,  2,  2]])
    """
    import time

    backend = check_backend(backend)
    mass, _, slope_deg, _, angulation_deg = _validate_turn(
        ski, snow, mass, 1.0, slope_deg, None, angulation_deg
    )
    betas, v_lim, vs = _diagram_grids(ski, math.radians(slope_deg), speeds, traverse_deg)
    cells = _Cells(betas.size, vs.size, snow.shear_strength is not None, ski.mass)
    t0 = time.perf_counter()

    def result(n_rows):
        return cells.diagram(
            vs,
            betas[:n_rows],
            v_lim[:n_rows],
            n_rows,
            time.perf_counter() - t0,
            ski_name=ski.name,
            snow=snow,
            mass=mass,
            slope_deg=slope_deg,
        )

    n_done = 0
    rows = _RowMemory()
    try:
        for i, b in enumerate(betas):
            fixed = dict(mass=mass, slope_deg=slope_deg, traverse_deg=float(b), angulation_deg=angulation_deg)
            memory = rows.next_row()
            line = turn_line(
                ski,
                snow,
                along="speed",
                values=vs,
                fixed=fixed,
                n_elements=n_elements,
                backend=backend,
                memory=memory,
            )
            cells.fill(i, line)
            rows.done(memory)
            n_done = i + 1
            if progress:
                progress(n_done, betas.size)
    except KeyboardInterrupt:
        raise Interrupted(result(n_done), n_done, betas.size, "traverse angles") from None
    diag = result(betas.size)
    logger.info("carving diagram %d x %d in %.1f s", betas.size, vs.size, diag.seconds)
    return diag


def _diagram_grids(ski: Ski, alpha: float, speeds, traverse_deg):
    """The diagram's traverse angles [deg] (default 0 to 180 by 5), the carving speed
    limit at each [m/s] and the speeds [m/s] (default 1 to 1.05 x the largest limit)."""
    betas = _grid(
        "traverse_deg",
        np.arange(0.0, 181.0, 5.0) if traverse_deg is None else traverse_deg,
        0.0,
        180.0,
        "deg",
    )
    v_lim = np.asarray(dynamics.carving_speed_limit(ski.sidecut_radius, alpha, np.radians(betas)), float)
    vs = _grid(
        "speeds",
        np.linspace(1.0, 1.05 * float(v_lim.max()), DIAGRAM_SPEEDS) if speeds is None else speeds,
        1e-3,
        60.0,
        "m/s",
    )
    return betas, v_lim, vs


class _RowMemory:
    """The radius searches' memory of each row (:class:`~skicarve.analyses.turn_memory.LineMemory`),
    seeded with the equilibria the row before solved.

    Every row has the same normal force N (the slope and the mass are the diagram's) and
    one angulation, so a trial equilibrium depends only on its edging angle φ, in any row:
    every trial of the diagram samples one function ``r_model(φ)``. The row before's
    samples lie between this row's at the same speeds (its traverse angle differs by one
    step), so they predict this row's radii too; only the last row's are kept, so that the
    searches' look-ups stay as cheap as along one row.
    """

    def __init__(self) -> None:
        self.key: tuple | None = None
        self.samples: list[Sample] = []
        self.n_seed = 0

    def next_row(self) -> LineMemory:
        """A row's memory: the samples the row before added (none for the first row)."""
        memory = LineMemory()
        memory.key, memory.samples = self.key, list(self.samples)
        self.n_seed = len(self.samples)
        return memory

    def done(self, memory: LineMemory) -> None:
        """Keep the samples ``memory`` added in its row (all of them if its key changed)."""
        seeded = memory.key is self.key and len(memory.samples) >= self.n_seed
        if seeded and len(memory.samples) == self.n_seed:
            return  # (a row without a turn: the seeds stay)
        self.key = memory.key
        self.samples = memory.samples[self.n_seed :] if seeded else list(memory.samples)


class _Cells:
    """The diagram's cell arrays (traverse angle x speed), filled one line at a time."""

    def __init__(self, nb: int, ns: int, has_tau: bool, ski_mass: float) -> None:
        self.ski_mass = ski_mass  # [kg] (the load a balance is measured against: Fz + m g)
        self.pmax = np.full((nb, ns), np.nan)
        self.status = np.zeros((nb, ns), int)
        self.has_tau = has_tau
        self.smarg = np.full((nb, ns), np.nan)
        self.skid = np.full((nb, ns), -1, int)
        self.miss = np.full((nb, ns), np.nan)
        self.has_miss = False

    def fill(self, i: int, line) -> None:
        """Row i from the turns (or NoCarvedTurnError) of one line along the speeds."""
        for j, (_, t) in enumerate(line):
            if isinstance(t, NoCarvedTurnError):
                self.status[i, j] = 1 if _is_seq_limit(t) else 2
            elif not t.converged:
                self.status[i, j] = 2
            else:
                self.pmax[i, j] = t.equilibrium.elastic_max_pressure
                if self.has_tau:
                    sm = t.shear_margin
                    self.smarg[i, j] = np.inf if sm is None else sm
                self.skid[i, j] = t.skid_status
                eq = t.equilibrium
                miss = eq.reintegrated_force_residual
                if miss is not None:
                    self.has_miss = True
                    self.miss[i, j] = reintegration_share(miss, eq.Fz, self.ski_mass)

    def diagram(self, vs, betas, v_lim, n_rows: int, seconds: float, *, ski_name, snow, mass, slope_deg):
        """The :class:`CarvingDiagram` of the first ``n_rows`` rows."""
        return CarvingDiagram(
            vs,
            betas,
            self.pmax[:n_rows],
            self.status[:n_rows],
            snow.yield_pressure,
            v_lim,
            seconds,
            ski_name=ski_name,
            snow_label=_snow_label(snow),
            mass=mass,
            slope_deg=slope_deg,
            shear_margin=self.smarg[:n_rows] if self.has_tau else None,
            skid_status=self.skid[:n_rows],
            shear_strength=snow.shear_strength,
            reintegrated_miss=self.miss[:n_rows] if self.has_miss else None,
        )


def _is_seq_limit(exc: NoCarvedTurnError) -> bool:
    """NoCarvedTurnError from the skiing equation (vs. from the equilibrium search)."""
    return exc.from_skiing_equation


def _snow_label(snow: SnowLaw) -> str:
    py = snow.yield_pressure
    s = f"{type(snow).__name__}, k = {snow.k:.3g} N/m³"
    if py is not None and math.isfinite(py):
        s += f", p_y = {py / 1e3:.0f} kPa"
    if snow.shear_strength is not None:
        s += f", S_f = {snow.shear_strength / 1e3:.0f} kPa"
    return s
