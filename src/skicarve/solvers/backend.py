"""The compute backend: the numpy code or the compiled kernels, chosen per call.

Every public entry point that solves (:func:`skicarve.equilibrium`,
:func:`skicarve.analyses.equilibrium.solve_equilibrium`, :func:`skicarve.carved_turn`,
:func:`skicarve.turn_sweep`, :func:`skicarve.schuss`, :func:`skicarve.carving_limit`,
:func:`skicarve.carving_diagram`, :func:`skicarve.paper.run_study`) takes
``backend``, passed down to the solvers and the post-processing:

- ``"numpy"``: the vectorised numpy/LAPACK/scipy code, the reference;
- ``"numba"``: the compiled kernels of :mod:`skicarve.solvers._kernels`; an
  :class:`~skicarve.InputError` when numba is not installed (``pip install
  skicarve[fast]``) or the kernels fail to build;
- ``"auto"`` (the default): the kernels when numba is installed and they build,
  unless the environment variable ``SKICARVE_NUMBA`` is ``0``. While numba's cache does
  not hold them yet (the first use of an installation) they are built in a background
  process and ``"auto"`` runs the numpy code until they are ready
  (:mod:`skicarve.solvers._kernels.stamp`; ``SKICARVE_BACKGROUND_COMPILE=0`` compiles
  them in the calling process instead, as ``"numba"`` always does).

Both give the same results to round-off (``tests/test_kernels.py``). The kernels know
the built-in snow laws (those whose :meth:`~skicarve.model.snow.SnowLaw.kernel_parameters`
is not None) and meshes with :data:`~skicarve.solvers._kernels.NG` Gauss points per
element; any other law or mesh runs the numpy code whatever the backend.

Nothing here is switched at run time: the only state is the cache of the loaded
kernels (:func:`skicarve.solvers._kernels.load`) and, for ``"auto"``, whether the
background build has finished.
"""

from __future__ import annotations

import functools
import importlib.util
import os
from types import SimpleNamespace
from typing import Literal

import numpy as np

from .._errors import InputError
from ..model import geometry
from ..model.snow import LineReaction, SnowLaw
from . import _kernels
from ._kernels import read_only
from ._kernels.stamp import may_load

Backend = Literal["auto", "numba", "numpy"]
BACKENDS: tuple[Backend, ...] = ("auto", "numba", "numpy")
#: The environment variable that turns the kernels off for ``backend="auto"`` ("0"), or
#: asks for them even where a caller would prefer the numpy code ("1", see
#: :func:`preferred`).
ENV_VAR = "SKICARVE_NUMBA"


def _env() -> str:
    return os.environ.get(ENV_VAR, "").strip()


def numba_off() -> bool:
    """Whether ``SKICARVE_NUMBA=0`` turns the kernels off for ``"auto"``."""
    return _env() == "0"


def numba_wanted() -> bool:
    """Whether numba is installed and ``SKICARVE_NUMBA=0`` does not turn it off (a caller
    without a numpy path then compiles the kernels rather than wait for a background build)."""
    return not numba_off() and importlib.util.find_spec("numba") is not None


def check_backend(backend) -> Backend:
    """``backend`` if it is one of :data:`BACKENDS`, else an InputError naming it."""
    if backend not in BACKENDS:
        raise InputError("backend", f"expected one of {', '.join(BACKENDS)}, got {backend!r}")
    return backend


def kernels(backend: Backend = "auto") -> SimpleNamespace | None:
    """The compiled kernels for ``backend``, or None for the numpy code.

    Raises
    ------
    InputError
        For an unknown backend, or ``"numba"`` without working kernels.
    """
    backend = check_backend(backend)
    if backend == "numpy" or (backend == "auto" and (numba_off() or not may_load())):
        return None
    ns = _kernels.load()
    if ns is None and backend == "numba":
        raise InputError(
            "backend",
            "'numba' needs numba installed (pip install skicarve[fast]) "
            "and kernels that build (see the log); use 'auto' or 'numpy'",
        )
    return ns


def preferred(worth_loading: bool) -> Backend:
    """The backend for a caller that knows whether loading the kernels pays off (about
    0.5 s per process, see the command line): ``"auto"`` when it does, or when
    ``SKICARVE_NUMBA=1`` asks for the kernels anyway, else ``"numpy"``."""
    return "auto" if worth_loading or _env() == "1" else "numpy"


def snow_kernel(snow: SnowLaw, kern: SimpleNamespace | None) -> tuple[float, float] | None:
    """``(k, e_y)`` of a law the kernels evaluate when ``kern`` is given, else None."""
    return None if kern is None else snow.kernel_parameters()


def groove_kernels(kern: SimpleNamespace | None):
    """The compiled kernels of the groove law (:mod:`skicarve.solvers._kernels.groove`)
    when the compiled kernels ``kern`` are loaded, else None (imported, and on the first
    run of an installation compiled, on first use)."""
    if kern is None:
        return None
    return _groove_module()


@functools.cache
def _groove_module():
    """:mod:`skicarve.solvers._kernels.groove`, imported once (the import statement of
    every call cost about a microsecond, and every groove solve asks two to three times)."""
    from ._kernels import groove

    return groove


def line_reaction_with(snow: SnowLaw, a, t, w, kern: SimpleNamespace | None) -> LineReaction:
    """:meth:`snow.line_reaction <skicarve.model.snow.SnowLaw.line_reaction>` at ``a, t, w``
    (broadcast), by the compiled kernel when ``kern`` is given and knows the law."""
    params = snow_kernel(snow, kern)
    if params is None or kern is None:
        return snow.line_reaction(a, t, w)
    arrs = [a, t, w]
    if (
        not all(
            type(v) is np.ndarray and v.dtype == np.float64 and v.ndim == 1 and v.flags.c_contiguous
            for v in arrs
        )
        or not a.shape == t.shape == w.shape
    ):
        arrs = list(np.broadcast_arrays(*(np.asarray(v, float) for v in arrs)))
    shape = arrs[0].shape
    flat = [read_only(np.ascontiguousarray(v).reshape(-1)) for v in arrs]
    out = np.empty((7, flat[0].size))
    kern.line_reaction(float(params[0]), float(params[1]), *flat, out)
    return LineReaction(*(row.reshape(shape) for row in out))


def line_reaction(snow: SnowLaw, a, t, w, *, backend: Backend = "auto") -> LineReaction:
    """The line resultants of ``snow`` (:class:`~skicarve.model.snow.LineReaction`) at
    ``a = h + c`` [m], ``t = tan φ``, half width ``w`` [m], on ``backend``."""
    return line_reaction_with(snow, a, t, w, kernels(backend))


def fit_circle_with(
    x, y, kern: SimpleNamespace | None, *, iterations: int = 20
) -> tuple[float, float, float]:
    """:func:`skicarve.model.geometry.fit_circle`, by the compiled kernel when ``kern``
    is given."""
    if kern is not None:
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        if x.ndim == y.ndim == 1 and x.size == y.size and x.size >= 3:
            return kern.fit_circle(np.ascontiguousarray(x), np.ascontiguousarray(y), iterations)
    return geometry.fit_circle(x, y, iterations=iterations)


def fit_circle(x, y, *, iterations: int = 20, backend: Backend = "auto") -> tuple[float, float, float]:
    """The least-squares circle ``(xc, yc, r)`` [m] of :func:`skicarve.model.geometry.fit_circle`
    on ``backend``."""
    return fit_circle_with(x, y, kernels(backend), iterations=iterations)
