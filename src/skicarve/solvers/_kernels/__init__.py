"""Compiled kernels (numba) of the solvers and the post-processing: optional.

The vectorised numpy code (:meth:`skicarve.solvers.fem.BeamProblem.assemble`,
:func:`skicarve.model.snow.linear_line_reaction`, :func:`skicarve.model.geometry.fit_circle`,
LAPACK's banded LU, ``solve_ivp``) is the reference; these kernels compute the same
things in single passes without temporaries, by topic:

- :mod:`.assembly`: the FE residual and banded Jacobian (plain or contact-aware Gauss
  rule, and the count of the elements the contact-aware rule splits), the snow torque;
- :mod:`.kinks`: the kink tracking of the contact-aware rule;
- :mod:`.linalg`: a block LU and the bordered Newton correction;
- :mod:`.fe_newton`: the FE solver's damped Newton loop (plain Gauss rule);
- :mod:`.line`: the line resultants of the built-in snow laws;
- :mod:`.circle`: the least-squares circle fit;
- :mod:`.edge`: the turn radius and depth of a solution in one pass (a turn's trials);
- :mod:`.status`: the post-processing's edge geometry and load integrals (the status);
- :mod:`.rk45`: scipy's RK45 with the shooting right-hand side.
- :mod:`.rk45_groove`: the same integrator with the groove law's floors as states (the
  groove law's multiple shooting);
- :mod:`.groove`, :mod:`.groove_assembly`, :mod:`.groove_section`, :mod:`.groove_linalg`:
  the groove law's FE residual, Jacobian and Newton correction;
- :mod:`.discretise`: a new ski's discretisation (mesh, Hermite basis, sections);
- :mod:`.stamp` (no kernels): the cache's stamp and lock, the background build.

One equilibrium is about 3x faster, a Newton iteration 5x, a shooting solve 12x
(``benchmarks/bench_equilibrium.py`` and ``bench_shooting.py`` print both paths).
Which code runs is the ``backend`` argument of the entry points
(:mod:`skicarve.solvers.backend`); this package only builds the kernels: :func:`load`
imports numba and the kernel modules on first use (about 0.5 s per process; the first
run of a new installation also compiles them, about 50 s, then caches the machine code
next to the sources). :mod:`.stamp` knows whether the cache holds them (for
``backend="auto"``, which builds them in the background meanwhile) and clears the cache
of kernels that inline a changed module.

The kernels see plain arrays only, in the layout of :mod:`skicarve.solvers.fem`:
node-major dofs ``(h, h', φ, φ')``, band storage with :data:`KL` = :data:`KU` = 7,
:data:`NG` Gauss points per element (the compiled Newton loop keeps its Jacobian as the
4x4 blocks of the nodes instead, :func:`.assembly.jacobian_blocks`). Each kernel is
compiled for one set of argument types: :func:`_smoke_test` passes the solver's (its
read-only arrays read-only), and no kernel is called with a literal constant where it is
also called with a variable (numba would compile it again for the literal).
"""

from __future__ import annotations

import logging
import math
import time
from functools import cache
from types import SimpleNamespace

import numpy as np

from ...model.constants import GRAVITY

logger = logging.getLogger(__name__)

#: Band half-widths of the FE Jacobian (node-major dofs: an element couples 8 dofs).
KL = KU = 7
#: Gauss points per element the kernels are compiled for (the constant lets the compiler
#: unroll the loops over them: 13 % faster); other meshes use the numpy code.
NG = 4


@cache
def load() -> SimpleNamespace | None:
    """The compiled kernels as a namespace, or None when numba is not installed or the
    kernels fail to build (both logged; the numpy code then runs)."""
    from . import stamp

    try:
        import numba

        stamp.clear_stale()  # (before any kernel reads its cache)
        from . import assembly, circle, edge, fe_newton, linalg, line, rk45, status
    except ImportError:
        logger.info("numba is not installed: the numpy code is used")
        return None

    logger.info(
        "loading the compiled kernels (numba %s)%s",
        numba.__version__,
        "" if stamp.is_ready() else "; compiling them into an empty cache takes about a minute",
    )
    t0 = time.perf_counter()
    ns = SimpleNamespace(
        assemble=assembly.assemble,
        assemble_plain=assembly.assemble_plain,
        split_count=assembly.split_count,
        snow_torque=assembly.snow_torque,
        line_reaction=line.line_reaction,
        block_lu=linalg.block_lu,
        block_solve=linalg.block_solve,
        newton_step=linalg.newton_step,
        newton_plain=fe_newton.newton_plain,
        NEWTON_FALLBACK=fe_newton.FALLBACK,
        NEWTON_CONVERGED=fe_newton.CONVERGED,
        NEWTON_MAX_ITER=fe_newton.MAX_ITER,
        fit_circle=circle.fit_circle,
        trial_edge=edge.trial_edge,
        edge_arrays=status.edge_arrays,  # (status: the post-processing's passes)
        load_integrals=status.load_integrals,
        post_split=status.post_split,
        shoot_rhs=rk45.shoot_rhs,
        rk45_piece=rk45.rk45_piece,
    )
    try:
        _smoke_test(ns)
    except Exception as exc:  # a numba that cannot compile them: the numpy code still works
        logger.warning(
            "the compiled kernels failed to build (%s: %s); using the numpy code", type(exc).__name__, exc
        )
        return None
    logger.info("compiled kernels ready in %.2f s", time.perf_counter() - t0)
    return ns


def read_only(a) -> np.ndarray:
    """``a`` as a C-contiguous array that numba types read-only: ``a`` itself when it is
    one, else a read-only view (of a contiguous copy when ``a`` is not contiguous).

    numba compiles a kernel once per argument type, and writable and read-only arrays
    are different types: the solver passes its cached arrays read-only, so every other
    caller (:mod:`skicarve.solvers.backend`, the post-processing, the smoke test) passes
    read-only arrays there too (else a kernel is compiled a second time).
    """
    a = np.ascontiguousarray(a)
    if a.flags.writeable:
        a = a.view()
        a.flags.writeable = False
    return a


def _smoke_test(ns) -> None:
    """Compile (or load from the cache) every kernel with the argument types the solver
    uses, on a two-element problem, and check a few values."""
    ne, nodes = 2, np.array([-0.5, 0.0, 0.5])
    n = 4 * nodes.size
    rng = np.random.default_rng(0)
    u = 1e-3 * rng.standard_normal(n)
    N = np.ascontiguousarray(rng.random((ne, NG, 4)))
    sec = [np.full((ne, NG), v) for v in (0.1, 0.0, 0.03, -100.0, 1.0, 10.0)]
    wg, camber, half_width, skier_force, force_shape, rho_g = sec
    fs = read_only(force_shape)  # (read-only in every call, as the solver's)
    K = np.broadcast_to(np.eye(4) * 1e3, (ne, 4, 4)).copy()
    R, abT = np.empty(n), np.empty((n, 2 * KL + KU + 1))
    gx = 0.5 * (np.polynomial.legendre.leggauss(NG)[0] + 1.0)  # Gauss points on [0, 1]
    xg = nodes[:-1, None] + 0.5 * gx[None, :]
    xs = np.array([-0.5, -0.25, 0.25, 0.5])
    ws, cs = np.full(4, 0.03), np.array([0.0, 0.001, -0.001, 0.0])
    info = np.zeros(1, np.int64)
    nodal = np.vstack([np.zeros(3), np.full(3, 0.03)])
    prof = np.vstack([xs, ws, cs])
    stations = np.array([[0.0, 1.0], [-0.25, 0.25], [0.008, 0.008], [0.0, 0.0]])
    args = (u, nodes, 1, 1.0, 1e7, math.inf, N, wg, camber, half_width, skier_force, fs, rho_g)
    ns.assemble_plain(*args, K, K, R, abT)
    R_plain = R.copy()
    ns.assemble(*args, K, K, R, abT, xg, nodal, prof, stations, np.array([0.01, 1e9, 1.0]), info)
    if not np.allclose(R, R_plain, rtol=1e-12, atol=0.0):  # nothing split within a budget of 1e9 N
        raise ArithmeticError("assemble and assemble_plain differ")
    ns.assemble(*args, K, K, R, abT, xg, nodal, prof, stations, np.array([0.01, 0.0, 1.0]), info)
    ns.split_count(
        u,
        nodes,
        1e7,
        math.inf,
        N,
        camber,
        half_width,
        fs,
        xg,
        nodal,
        prof,
        stations,
        np.array([0.01, 0.0, 0.0]),
        info,
    )
    ns.snow_torque(u, 1e7, 1e-3, N, wg, camber, half_width)
    out = np.empty((7, 3))
    ns.line_reaction(
        1e7,
        math.inf,
        read_only(np.array([-0.01, 0.0, 0.01])),
        read_only(np.zeros(3)),
        read_only(np.full(3, 0.03)),
        out,
    )
    if abs(out[0, 0] - 1e7 * 0.01 * 0.06) > 1e-6:  # flat section, 1 cm deep: k e 2w
        raise ArithmeticError("line_reaction gives a wrong flat-section force")
    lu = np.empty((n // 4, 3, 4, 4))
    eye = np.zeros((n, 2 * KL + KU + 1))
    eye[:, KL + KU] = 2.0
    if not ns.block_lu(eye, lu, 1e8):
        raise ArithmeticError("block_lu refused the identity")
    du, z2 = np.empty(n), np.empty(n)
    ns.newton_step(lu, u, read_only(u), z2, True, 2, 0.0, read_only(np.ones(n)), 1.0, du)
    if not np.allclose(z2, 0.5 * u):
        raise ArithmeticError("block_solve does not invert 2 I")
    x = np.append(u, 0.0)
    par = np.array([1e-7, 3.0, 1e-4, 4.0, 1e-4, 1.55, 1.0, 1e8])
    ns.newton_plain(
        x, True, 0.0, 6, 0.0, nodes, 1, 1e7, math.inf, N, wg, camber, half_width, skier_force, fs,
        rho_g, K, K, read_only(u), read_only(np.ones(n)), par, np.empty(8), np.empty(8),
    )  # fmt: skip
    th = np.linspace(0.0, 1.0, 7)
    xc, yc, r = ns.fit_circle(2.0 * np.cos(th), 2.0 * np.sin(th), 20)
    if abs(r - 2.0) > 1e-9:
        raise ArithmeticError("fit_circle misses a circle of radius 2")
    _smoke_trial_edge(ns)
    # a ski 1 m above the snow (camber 1 m: no contact), M = 1 N m, Q = 0: h" = M/EI
    prof = np.array([0.0, 0.03, 1.0, 100.0, 50.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    par = np.array([0.0, 0.0, 0.0, 0.15, 1e7, math.inf, GRAVITY])
    for y0 in (np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0]), np.zeros(48)):
        y0[2] = 1.0
        te = np.array([0.0, 0.5])
        y_eval = np.empty((2, y0.size))
        status, y1 = ns.rk45_piece(
            0.0, 1.0, y0, 1e-9, np.full(y0.size, 1e-12), 0.0, math.inf, te, y_eval, par, prof
        )
        if status != 0 or abs(y1[0] - 0.5 / 100.0) > 1e-12 or abs(y_eval[1, 0] - 0.125 / 100.0) > 1e-12:
            raise ArithmeticError("rk45_piece misses h = M x²/(2 EI)")


def _smoke_trial_edge(ns) -> None:
    """trial_edge on a flat ski 1 cm deep along a circle of radius 10 m: the edge's contact
    is the whole ski (h = -0.01 m, φ = 0.1 rad, no camber: an identity grid operator)."""
    x = np.linspace(-0.5, 0.5, 11)
    nall = x.size
    n = 2 * nall
    data, indices, indptr = np.ones(n), np.arange(n, dtype=np.int32), np.arange(n + 1, dtype=np.int32)
    u = np.concatenate([10.0 - np.sqrt(100.0 - x**2) - 0.01, np.full(nall, 0.1)])
    phi_b, r, depth = ns.trial_edge(
        data,
        read_only(indices),
        read_only(indptr),
        u,
        read_only(x),
        np.empty(0),  # (no post Gauss points; writable, as the solver's)
        nall,
        read_only(np.zeros(nall)),
        read_only(np.full(nall, 0.03)),
        5,
        np.linspace(0, 1, 21),
        20,
    )
    if not (phi_b == 0.1 and math.isfinite(r) and depth > 0.0):
        raise ArithmeticError("trial_edge gives no radius or depth on an edged ski in contact")
