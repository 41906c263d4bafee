"""The 1-D mesh of the FE solver: cubic Hermite elements with Gauss quadrature."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache, cached_property

import numpy as np


def hermite_basis(xi, le):
    """Cubic Hermite basis on an element of length ``le`` at ``xi`` ∈ [0, 1].

    Returns ``(N, dN, d2N)`` of shape ``broadcast(xi, le).shape + (4,)`` for the dofs
    ``(v_i, v'_i, v_j, v'_j)``; derivatives are with respect to x [1/m, 1/m²].

    The polynomials in ``xi`` are evaluated on ``xi``'s own shape and then scaled by the
    powers of ``le`` (the same products and quotients, so the same numbers, as evaluating
    them on the broadcast shape): on a mesh, ``xi`` of the Gauss points (1, ng) and ``le``
    (ne, 1), that is a few operations on ne x ng x 4 numbers.
    """
    xi = np.asarray(xi, float)
    le = np.asarray(le, float)
    x1, x2 = xi, xi * xi
    x3 = x2 * xi
    le2 = le * le
    shape = np.broadcast_shapes(xi.shape, le.shape) + (4,)
    # filled column by column (no stack and concatenate of temporaries): the same products
    # and quotients as scaling the stacked polynomials by [1, le, 1, le], [le, 1, le, 1] and
    # [le², le, le², le], so the same numbers
    N, dN, d2N = np.empty(shape), np.empty(shape), np.empty(shape)
    N[..., 0] = 1 - 3 * x2 + 2 * x3
    N[..., 1] = (x1 - 2 * x2 + x3) * le
    N[..., 2] = 3 * x2 - 2 * x3
    N[..., 3] = (x3 - x2) * le
    dN[..., 0] = (-6 * x1 + 6 * x2) / le
    dN[..., 1] = 1 - 4 * x1 + 3 * x2
    dN[..., 2] = (6 * x1 - 6 * x2) / le
    dN[..., 3] = -2 * x1 + 3 * x2
    d2N[..., 0] = (-6 + 12 * x1) / le2
    d2N[..., 1] = (-4 + 6 * x1) / le
    d2N[..., 2] = (6 - 12 * x1) / le2
    d2N[..., 3] = (-2 + 6 * x1) / le
    return N, dN, d2N


class CsrPattern:
    """The sparsity pattern of a matrix assembled from ``(rows, cols)`` entries (duplicates
    summed, as :class:`scipy.sparse.csr_matrix` does from COO), built once: a matrix of the
    pattern is then one ``bincount`` of its values, without sorting."""

    def __init__(self, rows: np.ndarray, cols: np.ndarray, shape: tuple[int, int]):
        keys = np.asarray(rows, np.int64).ravel() * shape[1] + np.asarray(cols, np.int64).ravel()
        uk, inverse = np.unique(keys, return_inverse=True)
        self.inverse = inverse.ravel()
        self.indices = (uk % shape[1]).astype(np.int32)
        self.indptr = np.concatenate(
            [[0], np.cumsum(np.bincount(uk // shape[1], minlength=shape[0]))]
        ).astype(np.int32)
        self.shape = shape
        for a in (self.inverse, self.indices, self.indptr):
            a.flags.writeable = False

    def matrix(self, values: np.ndarray):
        """The CSR matrix with these entry values (in the order of ``rows, cols``): a
        :class:`~skicarve.solvers._sparse.CsrMatrix` (its products the same numbers as a
        ``scipy.sparse.csr_matrix``'s, without importing scipy.sparse)."""
        from ._sparse import CsrMatrix

        data = np.bincount(self.inverse, np.asarray(values, float).ravel(), minlength=self.indices.size)
        return CsrMatrix(data, self.indices, self.indptr, self.shape, self._layout)

    @cached_property
    def _layout(self) -> tuple[np.ndarray, np.ndarray]:
        """The row and the place in its row of each stored entry (:class:`CsrMatrix`)."""
        from ._sparse import csr_layout

        return csr_layout(self.indptr)


def hermite_values(xi, le):
    """The cubic Hermite basis values ``N`` of :func:`hermite_basis` (1-D ``xi``, ``le``),
    shape ``xi.shape + (4,)``, without the derivatives."""
    x2 = xi * xi
    x3 = x2 * xi
    N = np.empty(xi.shape + (4,))
    N[..., 0] = 1.0 - 3.0 * x2 + 2.0 * x3
    N[..., 1] = le * (xi - 2.0 * x2 + x3)
    N[..., 2] = 3.0 * x2 - 2.0 * x3
    N[..., 3] = le * (x3 - x2)
    return N


@cache
def _gauss(n: int):
    gp, gw = np.polynomial.legendre.leggauss(n)
    return 0.5 * (gp + 1.0), gw


@dataclass(frozen=True, eq=False)
class HermiteMesh:
    """A 1-D mesh of cubic Hermite elements with Gauss quadrature.

    Parameters
    ----------
    nodes : ndarray, shape (n_nodes,)
        Strictly increasing node positions [m].
    n_gauss : int
        Gauss points per element.

    Attributes (derived)
    --------------------
    le : (ne,) element lengths [m]
    xg, wg : (ne, ng) Gauss points [m] and weights [m]
    N, dN, d2N : (ne, ng, 4) basis values and x-derivatives at the Gauss points
    """

    nodes: np.ndarray
    n_gauss: int = 4
    le: np.ndarray = field(init=False, repr=False)
    xg: np.ndarray = field(init=False, repr=False)
    wg: np.ndarray = field(init=False, repr=False)
    N: np.ndarray = field(init=False, repr=False)
    dN: np.ndarray = field(init=False, repr=False)
    d2N: np.ndarray = field(init=False, repr=False)
    #: what the solvers derive from the mesh alone (see :func:`skicarve.solvers.fem_parts._mesh_template`)
    _derived: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self):
        nodes = np.asarray(self.nodes, float)
        if nodes.ndim != 1 or nodes.size < 2 or np.any(np.diff(nodes) <= 0):
            raise ValueError("nodes must be a strictly increasing 1-D array of >= 2 points")
        xi, gw = _gauss(self.n_gauss)
        le = np.diff(nodes)
        N, dN, d2N = hermite_basis(xi[None, :], le[:, None])
        object.__setattr__(self, "nodes", nodes)
        object.__setattr__(self, "le", le)
        object.__setattr__(self, "xg", nodes[:-1, None] + le[:, None] * xi[None, :])
        object.__setattr__(self, "wg", 0.5 * le[:, None] * gw[None, :])
        object.__setattr__(self, "N", N)
        object.__setattr__(self, "dN", dN)
        object.__setattr__(self, "d2N", d2N)

    @classmethod
    def with_node_at_zero(
        cls, x_start: float, x_end: float, n_elements: int, n_gauss: int = 4
    ) -> HermiteMesh:
        """Near-uniform mesh of ``[x_start, x_end]`` (``x_start < 0 < x_end``) with a node at 0."""
        n_left, n_right = cls.split_at_zero(x_start, x_end, n_elements)
        nodes = np.concatenate(
            [np.linspace(x_start, 0.0, n_left + 1), np.linspace(0.0, x_end, n_right + 1)[1:]]
        )
        return cls(nodes, n_gauss)

    @staticmethod
    def split_at_zero(x_start: float, x_end: float, n_elements: int) -> tuple[int, int]:
        """The elements left and right of 0 in :meth:`with_node_at_zero`."""
        span = x_end - x_start
        n_left = min(max(round(n_elements * (-x_start) / span), 1), n_elements - 1)
        return n_left, n_elements - n_left

    @classmethod
    def _from_parts(cls, nodes, n_gauss, le, xg, wg, N, dN, d2N, zero_node: int | None = None) -> HermiteMesh:
        """The mesh of ``nodes`` with its derived arrays (and the index of its node at 0)
        computed elsewhere, by the same operations as :meth:`__post_init__` (the compiled
        discretisation of a new ski, :mod:`skicarve.solvers._kernels.discretise`); not
        checked again."""
        mesh = object.__new__(cls)
        for name, v in zip(
            ("nodes", "n_gauss", "le", "xg", "wg", "N", "dN", "d2N"),
            (nodes, n_gauss, le, xg, wg, N, dN, d2N),
            strict=True,
        ):
            object.__setattr__(mesh, name, v)
        object.__setattr__(mesh, "_derived", {})
        if zero_node is not None:
            mesh.__dict__["zero_node"] = zero_node  # (the cached property's value)
        return mesh

    @property
    def n_elements(self) -> int:
        return self.le.size

    @property
    def n_dofs(self) -> int:
        return 4 * self.nodes.size

    @cached_property
    def zero_node(self) -> int:
        """Index of the node at x = 0 (raises if there is none)."""
        i = int(np.argmin(np.abs(self.nodes)))
        if abs(self.nodes[i]) > 1e-12:
            raise ValueError("mesh has no node at x = 0")
        return i

    def refined(self) -> HermiteMesh:
        """A new mesh with every element split in two."""
        mid = 0.5 * (self.nodes[1:] + self.nodes[:-1])
        return HermiteMesh(np.sort(np.concatenate([self.nodes, mid])), self.n_gauss)

    def evaluate(self, u: np.ndarray, x, field_index: int, derivative: int = 0) -> np.ndarray:
        """Evaluate a Hermite field of the dof vector ``u`` at points ``x`` [m].

        ``field_index`` 0 is h, 1 is φ; ``derivative`` is 0, 1 or 2.
        """
        x = np.asarray(x, float)
        e = np.clip(np.searchsorted(self.nodes, x, side="right") - 1, 0, self.n_elements - 1)
        xi = (x - self.nodes[e]) / self.le[e]
        basis = hermite_basis(xi, self.le[e])[derivative]
        U = u.reshape(-1, 4)
        vals = np.stack(
            [
                U[e, 2 * field_index],
                U[e, 2 * field_index + 1],
                U[e + 1, 2 * field_index],
                U[e + 1, 2 * field_index + 1],
            ],
            axis=-1,
        )
        return np.sum(basis * vals, axis=-1)
