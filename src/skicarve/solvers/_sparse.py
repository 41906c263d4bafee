"""What the numpy code path reads of scipy's sparse matrices and banded LAPACK, without the
start-up of the ``scipy.sparse`` and ``scipy.linalg`` packages (issue 20: the whole
``skicarve solve`` process).

Importing either package runs scipy's array-API layer, which on numpy 2 imports
``numpy.testing``, ``numpy.f2py``, ``numpy.ma`` and more: about 0.3 s of a 0.9 s process
on the reference machine, for a few matrix-vector products and one banded LU. So the
compiled routines scipy's packages call are read from scipy's extension modules
themselves, loaded from their files without the packages' ``__init__``:

- :data:`dgbtrf`, :data:`dgbtrs`: LAPACK's banded LU and solve, the very functions
  ``scipy.linalg.lapack`` exports (from ``scipy.linalg._flapack``);
- :class:`CsrMatrix`: a compressed-sparse-row matrix whose product by a vector is the
  routine ``scipy.sparse.csr_matrix @ x`` runs (``csr_matvec`` of
  ``scipy.sparse._sparsetools``), so the same numbers to the bit.

Where an extension cannot be loaded so (another layout of scipy), the LU comes from
``scipy.linalg.lapack`` and the product from numpy, in scipy's order of the sums (each
row's terms added left to right from 0), again the same numbers; ``tests/test_startup.py``
checks both products against scipy's on the solver's matrices.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import sys
from pathlib import Path

import numpy as np


def _extension(package: str, name: str):
    """The extension module ``scipy.<package>.<name>``: the imported one, or loaded from
    its file without running ``scipy/<package>/__init__.py`` (not entered in
    ``sys.modules``: a later import of the package loads it as usual)."""
    full = f"scipy.{package}.{name}"
    if full in sys.modules:
        return sys.modules[full]
    import scipy  # (light: scipy's own __init__ imports none of its subpackages)

    folder = Path(scipy.__file__).parent / package
    suffixes = tuple(importlib.machinery.EXTENSION_SUFFIXES)
    paths = [p for p in folder.glob(name + ".*") if p.name.endswith(suffixes)]
    if len(paths) != 1:
        raise ImportError(f"no single {full} extension in {folder}")
    loader = importlib.machinery.ExtensionFileLoader(full, str(paths[0]))
    spec = importlib.util.spec_from_file_location(full, paths[0], loader=loader)
    if spec is None:
        raise ImportError(f"{full}: no module spec for {paths[0]}")
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    return module


def _banded_lu():
    try:
        module = _extension("linalg", "_flapack")
        return module.dgbtrf, module.dgbtrs
    except (ImportError, OSError, AttributeError):
        from scipy.linalg.lapack import dgbtrf, dgbtrs

        return dgbtrf, dgbtrs


def _csr_matvec():
    """scipy's ``csr_matvec(n_row, n_col, indptr, indices, data, x, y)`` (y += A x), checked
    on a small matrix; None when it cannot be loaded or does not answer as expected."""
    try:
        matvec = _extension("sparse", "_sparsetools").csr_matvec
        y = np.zeros(2)
        ptr, idx = np.array([0, 2, 3], np.int32), np.array([0, 1, 1], np.int32)
        matvec(2, 2, ptr, idx, np.array([1.0, 2.0, 3.0]), np.array([1.0, 10.0]), y)
    except Exception:  # (any failure: the numpy product serves)
        return None
    return matvec if y.tolist() == [21.0, 30.0] else None


dgbtrf, dgbtrs = _banded_lu()
_MATVEC = _csr_matvec()


class CsrMatrix:
    """A sparse matrix in CSR storage (``data``, ``indices``, ``indptr``, ``shape`` as
    :class:`scipy.sparse.csr_matrix`'s; ``indices`` and ``indptr`` int32), with ``@`` by a
    vector and :meth:`toarray`.

    ``layout`` is ``(rows, slots)``, the row and the place in its row of every stored
    entry (a :class:`~skicarve.solvers.mesh.CsrPattern` computes it once per pattern),
    read by the numpy product only."""

    __slots__ = ("_layout", "_padded", "data", "indices", "indptr", "shape")

    def __init__(self, data, indices, indptr, shape: tuple[int, int], layout=None):
        self.data = np.ascontiguousarray(data, float)
        self.indices = indices
        self.indptr = indptr
        self.shape = (int(shape[0]), int(shape[1]))
        self._layout = layout
        self._padded: tuple[np.ndarray, np.ndarray] | None = None

    def __matmul__(self, x) -> np.ndarray:
        """A x for a vector x (scipy's ``csr_matvec``, or the same sums in numpy)."""
        x = np.ascontiguousarray(x, float)
        if x.ndim != 1 or x.shape[0] != self.shape[1]:
            raise ValueError(f"CsrMatrix {self.shape} @ an array {x.shape}: expected ({self.shape[1]},)")
        if _MATVEC is not None:
            y = np.zeros(self.shape[0])
            _MATVEC(self.shape[0], self.shape[1], self.indptr, self.indices, self.data, x, y)
            return y
        return self._numpy_matvec(x)

    def _numpy_matvec(self, x: np.ndarray) -> np.ndarray:
        """A x in numpy, each row's sum ``((0 + a_0 x_0) + a_1 x_1) + ...`` as scipy's: the
        k-th entry of every row in row k of an ``(m, n_rows)`` table (m the longest row,
        the padding multiplying an appended zero), its rows added one after the other."""
        if self._padded is None:
            rows, slots = csr_layout(self.indptr) if self._layout is None else self._layout
            m = int(np.max(np.diff(self.indptr), initial=0))
            pad = np.zeros((m, self.shape[0]))
            pad[slots, rows] = self.data
            cols = np.full((m, self.shape[0]), self.shape[1], dtype=np.intp)
            cols[slots, rows] = self.indices
            self._padded = (pad, cols)
        pad, cols = self._padded
        terms = pad * np.append(x, 0.0)[cols]
        out = np.zeros(self.shape[0])
        for row in terms:
            out += row
        return out

    def toarray(self) -> np.ndarray:
        """The dense matrix (duplicate entries summed)."""
        out = np.zeros(self.shape)
        rows, _ = csr_layout(self.indptr)
        np.add.at(out, (rows, self.indices), self.data)
        return out


def csr_layout(indptr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The row and the place in its row of every stored entry of a CSR matrix."""
    lengths = np.diff(indptr)
    rows = np.repeat(np.arange(lengths.size), lengths)
    slots = np.arange(rows.size) - np.repeat(np.asarray(indptr[:-1], np.intp), lengths)
    return rows, slots
