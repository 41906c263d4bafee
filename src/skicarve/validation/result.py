"""The result types of :func:`skicarve.validate`: one :class:`Comparison` per row."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Literal

if TYPE_CHECKING:
    from .torsion import TorsionSensitivity

#: How directly a skicarve number can be held against the source's number:
#: ``direct`` (same quantity, same conditions), ``partial`` (same quantity, conditions
#: assumed or a static model against a dynamic measurement), ``qualitative`` (the
#: source states a trend or a word, not a number), ``reconstruction`` (the paper's
#: own study, computed on reconstructed skis).
Comparability = Literal["direct", "partial", "qualitative", "reconstruction"]

#: The tables of a :class:`Validation`.
TABLES = {
    "measurements": "skicarve against measurements and closed forms",
    "paper": "the paper study again: the paper's surviving figures on other snows",
    "torsion": "when torsion matters: change of r for GJ 0.5x -> 50x",
}


@dataclass(frozen=True)
class Comparison:
    """One comparison: a source's number beside skicarve's.

    Attributes
    ----------
    table : str
        A key of :data:`TABLES`.
    name : str
        Short identifier, unique in the validation (``howe_rigid_45``).
    quantity : str
        What is compared, in words.
    unit : str
        Unit of ``source_value`` and ``skicarve_value``.
    source_value : float or None
        The number as the source states it (None when the source gives a trend only).
    source_text : str
        The source's statement in words (``"about 50 kPa"``).
    source : str
        The citation.
    skicarve_value : float or None
        skicarve's number (None where the model finds no solution; ``note`` says why).
    comparability : str
        See :data:`Comparability`.
    assumptions : str
        The case skicarve computed (ski, skier, speed, slope, snow) where the source
        does not give it.
    note : str
        Where the model is off and why, as far as it is understood.
    """

    table: str
    name: str
    quantity: str
    unit: str
    source_value: float | None
    source_text: str
    source: str
    skicarve_value: float | None
    comparability: Comparability
    assumptions: str
    note: str = ""

    @property
    def ratio(self) -> float | None:
        """skicarve_value / source_value (None if either is missing or the source is 0)."""
        if self.source_value is None or self.skicarve_value is None or self.source_value == 0:
            return None
        r = self.skicarve_value / self.source_value
        return r if math.isfinite(r) else None

    def record(self) -> dict:
        """The row as a dict of plain values, with the ratio (the JSON and CSV row)."""
        d = asdict(self)
        d["ratio"] = self.ratio
        return d


@dataclass(frozen=True)
class Validation:
    """Result of :func:`skicarve.validate`.

    Attributes
    ----------
    rows : tuple of Comparison
        Every comparison, in the order of :data:`TABLES`.
    torsion : TorsionSensitivity or None
        The radius against GJ/EI behind the ``torsion`` rows (for the figure).
    seconds : float
        Wall time of the computation [s], the kernels' compilation included.
    compile_seconds : float or None
        Of ``seconds``, the time numba spent compiling the kernels (the first run after
        installing; 0.0 when they came from numba's cache), None when the compiled
        kernels were not in use (:func:`skicarve.validation.compile_clock`).
    """

    rows: tuple[Comparison, ...]
    torsion: TorsionSensitivity | None = field(default=None, repr=False)
    seconds: float = 0.0
    compile_seconds: float | None = None

    def table(self, name: str) -> tuple[Comparison, ...]:
        """The rows of one table (a key of :data:`TABLES`)."""
        if name not in TABLES:
            raise KeyError(f"unknown table {name!r}; expected one of {', '.join(TABLES)}")
        return tuple(r for r in self.rows if r.table == name)

    def row(self, name: str) -> Comparison:
        """The row called ``name``."""
        for r in self.rows:
            if r.name == name:
                return r
        raise KeyError(f"no comparison {name!r}")

    def records(self) -> list[dict]:
        """Every row as :meth:`Comparison.record`."""
        return [r.record() for r in self.rows]

    def __repr__(self) -> str:
        return f"<Validation: {len(self.rows)} comparisons in {self.seconds:.1f} s>"
