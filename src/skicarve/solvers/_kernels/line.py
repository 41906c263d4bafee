"""Compiled line resultants of the built-in snow laws (docs/model.md §3), as
:func:`skicarve.model.snow.linear_line_reaction` and the yielding law computes them."""

import math

import numpy as np

from ._jit import jit

_U = np.uint64  # cast of an index known to be >= 0 (see assembly.block_lu)


@jit
def _linear_section(k, a, t, w):
    """Linear-law line resultants of one section, docs/model.md §3 (as
    :func:`skicarve.snow.linear_line_reaction_scalar`): ``f, m, ∂f/∂a, ∂f/∂t (= ∂m/∂a),
    ∂m/∂t`` and the contact width, for ``a = h + c`` [m], ``t = tan φ``, half width ``w``."""
    ta = abs(t)
    if ta > 1e-300:
        yc = -a / ta
    else:
        yc = math.inf if a < 0.0 else -math.inf
    yc = min(max(yc, -w), w)
    i0 = yc + w
    i1 = 0.5 * (yc * yc - w * w)
    if t < 0.0:
        i1 = -i1
    i2 = (yc * yc * yc + w * w * w) * (1.0 / 3.0)
    return k * (-a * i0 - t * i1), k * (-a * i1 - t * i2), -k * i0, -k * i1, -k * i2, i0


@jit
def _law_section(k, ey, a, t, w):
    """:func:`_linear_section` of the built-in laws: linear (``ey = inf``), or yielding,
    the linear law minus the linear law lowered by ``ey`` (see snow.YieldingSnow)."""
    f, m, dfa, dft, dmt, width = _linear_section(k, a, t, w)
    if math.isfinite(ey):
        pf, pm, pfa, pft, pmt, _ = _linear_section(k, a + ey, t, w)
        f -= pf
        m -= pm
        dfa -= pfa
        dft -= pft
        dmt -= pmt
    return f, m, dfa, dft, dmt, width


@jit
def line_reaction(k, ey, a, t, w, out):
    """The line resultants of :func:`skicarve.snow.linear_line_reaction` (``ey = inf``)
    or of the yielding law (linear minus linear lowered by ``ey``) at the points
    ``a, t, w`` (1-D, same length), into the rows ``f, m, ∂f/∂a, ∂f/∂t, ∂m/∂a, ∂m/∂t,
    width`` of ``out`` (7, n)."""
    for i in range(a.size):
        sf, sm, dfa, dft, dmt, width = _law_section(k, ey, a[_U(i)], t[_U(i)], w[_U(i)])
        out[_U(0), _U(i)] = sf
        out[_U(1), _U(i)] = sm
        out[_U(2), _U(i)] = dfa
        out[_U(3), _U(i)] = dft
        out[_U(4), _U(i)] = dft
        out[_U(5), _U(i)] = dmt
        out[_U(6), _U(i)] = width
