"""The loads of a solved equilibrium and their integrals (Q, M, N, the balance, the
contact area, contact-aware where the solver split elements), the largest pressure,
Howe's penetration and the yield check (docs/model.md §6); split out of
:mod:`skicarve.analyses.postprocess` (issue 13), which re-exports the names.

References
----------
.. [1] P. Kaps, M. Mössner, W. Nachbauer, R. Stenberg, "Pressure distribution
   under a ski during carved turns", Science and Skiing II, 2001.
"""

from __future__ import annotations

import numpy as np

from ..model.constants import GRAVITY
from ..model.snow import SnowLaw
from ..solvers.backend import Backend, kernels, line_reaction, read_only
from ..solvers.discretisation import Discretisation
from ..solvers.fem import QUADRATURE_BUDGET, _gauss_kink_constant, split_rule
from ..solvers.mesh import HermiteMesh, _gauss
from .edge import EdgeGeometry, _stretches
from .result import CONVERGED, MAX_PENETRATION, NON_FINITE, OUTSIDE_MODEL, outside_model_message


def _yield_margin(snow: SnowLaw, e_max) -> dict:
    """The yield check's margin (docs/model.md §2, issue: carve or skid): the scalars of
    :class:`Equilibrium` that need only ``e_max``, the deepest penetration of the whole
    ski [m] (a diagram's verdict reads only these; the area where the snow yields is
    :func:`_yield_area`)."""
    py = snow.yield_pressure
    if py is None:
        return {}
    emax = float(snow.elastic_pressure(e_max))
    return dict(
        yield_pressure=float(py),
        yield_exceeded=bool(emax > py),
        yield_margin=emax / py,
        elastic_max_pressure=emax,
    )


def _yield_area(snow: SnowLaw, x, ag, tg, wg_half, post_w, e_edge, contact_area) -> dict:
    """The yield check's area, share of the contact and stretches along the loaded edge
    where ``k e > p_y`` (the fields ``yielded`` over the width grid are :func:`_yielded`)."""
    py = snow.yield_pressure
    if py is None:
        return {}
    area = float(np.sum(post_w * snow.yield_width(ag, tg, wg_half)))
    return dict(
        yield_area=area,
        yield_share=area / contact_area if contact_area > 0 else 0.0,
        yield_stretches=_stretches(x, snow.elastic_pressure(e_edge) - py),
    )


def _yielded(snow: SnowLaw, pen):
    """Where the elastic pressure of the penetrations ``pen`` [m] passes the yield pressure
    (None without a yield pressure)."""
    py = snow.yield_pressure
    return None if py is None else snow.elastic_pressure(pen) > py


def _cumulative(mesh: HermiteMesh, vals, dE=None):
    """∫_{x0}^{x_i} v and ∫_{x0}^{x_i} (x_i - x) v at the nodes of ``mesh``, by element
    Gauss sums; ``vals`` has shape ``(k,) + mesh.xg.shape`` (k fields at once), and so
    have the two results but for the last axis, the nodes. ``dE`` (2, k, ne): corrections
    of the element integrals (the contact-aware rule, :func:`_split_correction`)."""
    # E[j, k, e]: element integrals of v_k with the weights j (w_g, w_g (x_{e+1} - x_g)),
    # summed over the Gauss points one at a time (np.einsum took ~4x as long here)
    W = _integral_weights(mesh)
    E = W[:, None, :, 0] * vals[None, ..., 0]
    for g in range(1, W.shape[-1]):
        E += W[:, None, :, g] * vals[None, ..., g]
    if dE is not None:
        E += dE
    F = np.zeros(E.shape[1:-1] + (mesh.nodes.size,))
    # (into contiguous arrays: a cumsum into a strided slice is several times slower)
    F[..., 1:] = np.cumsum(E[0], axis=-1)
    # M(x_{i+1}) = M(x_i) + F(x_i) le + ∫_e (x_{i+1} - x) v
    Mm = np.zeros_like(F)
    Mm[..., 1:] = np.cumsum(F[..., :-1] * mesh.le + E[1], axis=-1)
    return F, Mm


def _split_correction(
    disc: Discretisation, snow: SnowLaw, u, Fz, a_all, t_all, w_all, r, backend: Backend = "auto"
):
    """Corrections ``(dE, d_area)`` of the post-processing integrals (snow line force,
    line torque; contact area) from the plain Gauss rule of the post mesh to its
    contact-aware rule (:func:`skicarve.solvers.fem.split_rule`, the solver's rule on the
    half elements), or None when no element is cut."""
    post = disc.post
    nx = disc.x.size
    shape = post.xg.shape
    law = snow.kernel_parameters()
    if law is None:  # only the built-in laws have the kinks the rule splits at (the caller checks)
        return None
    ey = float(law[1])
    arrays = disc.arrays
    mesh = disc.mesh

    def fields_at(x, e):
        return (
            mesh.evaluate(u, x, 0) + arrays.interp("camber", x),
            np.tan(mesh.evaluate(u, x, 1)),
            arrays.interp("half_width", x),
        )

    width_g = r.width[nx:].reshape(shape)
    budget = QUADRATURE_BUDGET * (abs(Fz) + arrays.mass * GRAVITY)
    cut, eq, xq, wq = split_rule(
        post,
        disc.post_stations,
        a_all[nx:].reshape(shape),
        t_all[nx:].reshape(shape),
        w_all[nx:].reshape(shape),
        a_all[:nx],
        t_all[:nx],
        w_all[:nx],
        fields_at,
        snow.k,
        ey,
        budget,
    )
    if cut is None:
        return None
    aq, tq, wq_ = fields_at(xq, eq)
    rq = line_reaction(snow, aq, tq, wq_, backend=backend)
    ne = post.n_elements
    dE = np.zeros((2, 2, ne))
    lever = post.nodes[eq + 1] - xq
    for kk, v in enumerate((rq.f, rq.m)):
        dE[0, kk] += np.bincount(eq, wq * v, minlength=ne)
        dE[1, kk] += np.bincount(eq, wq * lever * v, minlength=ne)
    W = _integral_weights(post)[:, cut]  # [j, c, g]
    base = np.stack([r.f[nx:].reshape(shape)[cut], r.m[nx:].reshape(shape)[cut]])  # [k, c, g]
    dE[:, :, cut] -= np.einsum("jcg,kcg->jkc", W, base)
    d_area = float(np.sum(wq * rq.width) - np.sum(post.wg[cut] * width_g[cut]))
    return dE, d_area


def _integral_weights(mesh: HermiteMesh) -> np.ndarray:
    """``[w_g, w_g (x_{e+1} - x_g)]``: Gauss weights of ∫_e v dx and ∫_e (x_{e+1} - x) v dx.

    Kept with the mesh (its ``_derived`` cache), so they live as long as it does; an
    ``lru_cache(16)`` here kept the last 16 meshes alive after their discretisations
    were gone (a mesh of 100 000 elements holds 46 MB)."""
    W = mesh._derived.get("integral_weights")
    if W is None:
        W = np.stack([mesh.wg, mesh.wg * (mesh.nodes[1:, None] - mesh.xg)])
        mesh._derived["integral_weights"] = W
    return W


def _penetration(a: np.ndarray, t: np.ndarray, yy: np.ndarray) -> np.ndarray:
    """e = -(a + t y) [m] on the grid (nx, ny) across the width (computed in place)."""
    pen = np.multiply(t[:, None], yy)
    pen += a[:, None]
    np.negative(pen, out=pen)
    return pen


def _max_pressure(disc: Discretisation, snow: SnowLaw, edge: EdgeGeometry) -> tuple[float, float]:
    """The largest pressure [Pa] of any section (grid x and post Gauss points) and its x [m]."""
    nx = disc.x.size
    psec = snow.max_pressure_section(edge.a_all, edge.t_all, disc.sec_all["half_width"])
    j = int(np.argmax(psec))
    x_at = float(disc.x[j]) if j < nx else float(disc.post.xg.ravel()[j - nx])
    return float(psec[j]), x_at


def _howe_penetration(disc: Discretisation, e_edge: np.ndarray) -> float:
    """Howe's e [m]: the loaded edge's penetration at the waist minus its mean at the
    shovel and tail contact points (docs/model.md §6)."""
    e_w, e_s, e_t = np.interp(disc.waist_points, disc.x, e_edge)
    return float(e_w - 0.5 * (e_s + e_t))


def _final_status(status: int, message: str, finite: bool, depth: float) -> tuple[int, str]:
    """The solver's status after the checks of the result: finite, and inside the model
    (the ski no deeper than MAX_PENETRATION below the snow surface)."""
    if status == CONVERGED and not finite:
        return NON_FINITE, "non-finite result"
    if status == CONVERGED and depth > MAX_PENETRATION:
        return OUTSIDE_MODEL, outside_model_message(depth)
    return status, message


def _load_integrals(disc: Discretisation, snow: SnowLaw, u, Mx, Fz, My, edge: EdgeGeometry, split, backend):
    """The loads and their integrals (docs/model.md §6): ``(r, (f, m), (Q, ∫m, M),
    contact area)`` with the snow's line reaction r and the total line force f [N/m] and
    torque m [N] at all post points, Q [N], ∫ m [N m] and M [N m] at the nodes of the post
    mesh, and the contact area [m²]; contact-aware where ``split`` (:func:`postprocess`)."""
    nx = disc.x.size
    post = disc.post
    a_all, t_all = edge.a_all, edge.t_all
    sec = disc.sec_all
    w_all = sec["half_width"]
    # line force and torque at all points (grid x and post Gauss points) in one go
    r = line_reaction(snow, a_all, t_all, w_all, backend=backend)
    s0, s1 = disc.shape_all
    fm = np.empty((2, a_all.size))
    f_all, m_all = fm
    kern = kernels(backend)
    if kern is not None:
        return _load_integrals_compiled(disc, snow, u, Mx, Fz, My, edge, split, backend, r, fm, kern)
    # the dead load f2 = -ρ g cos φ (loads.dead_load) with the edge geometry's cos φ
    np.add(-np.asarray(sec["line_density"]) * GRAVITY * edge.cos_all, r.f, out=f_all)
    f_all -= Fz * s0
    f_all -= My * s1
    np.multiply(Mx, s0, out=m_all)
    m_all += r.m
    # (the contact-aware rule knows the kinks of the built-in laws only)
    corr = (
        _split_correction(disc, snow, u, Fz, a_all, t_all, w_all, r, backend)
        if split and snow.kernel_parameters() is not None
        else None
    )
    (Qx, Nint), (Mxx, _) = _cumulative(
        post, fm[:, nx:].reshape((2,) + post.xg.shape), None if corr is None else corr[0]
    )
    contact_area = float(np.sum(post.wg.ravel() * r.width[nx:]))
    if corr is not None:
        contact_area += corr[1]
    return r, fm, (Qx, Nint, Mxx), contact_area


def _load_integrals_compiled(
    disc: Discretisation, snow: SnowLaw, u, Mx, Fz, My, edge, split, backend, r, fm, kern
):
    """:func:`_load_integrals` with the loads and their element and cumulative sums in the
    kernel ``status.load_integrals`` (the same operations in the same order: the same
    numbers), and the contact-aware corrections by ``status.post_split`` (those of
    :func:`_split_correction`, to round-off)."""
    nx = disc.x.size
    post = disc.post
    sec = disc.sec_all
    s0, s1 = disc.shape_all
    f_all, m_all = fm
    dE = np.empty((2, 2, post.n_elements))  # (zeros from post_split without a cut)
    d_area = 0.0
    if split and snow.kernel_parameters() is not None:
        d_area = _split_correction_compiled(disc, snow, u, Fz, edge, r, kern, dE)
    else:
        dE[:] = 0.0
    dE.flags.writeable = False  # (read-only, as every input of the kernel: one compiled signature)
    Qx, Nint, Mxx = kern.load_integrals(
        f_all,
        m_all,
        np.ascontiguousarray(r.f),
        np.ascontiguousarray(r.m),
        -np.asarray(sec["line_density"]) * GRAVITY,  # the dead load's -ρ g [N/m]
        edge.cos_all,
        s0,
        s1,
        float(Fz),
        float(My),
        float(Mx),
        nx,
        _integral_weights(post),
        post.le,
        dE,
    )
    contact_area = float(np.sum(post.wg.ravel() * r.width[nx:])) + d_area
    return r, fm, (Qx, Nint, Mxx), contact_area


def _split_correction_compiled(disc: Discretisation, snow: SnowLaw, u, Fz, edge, r, kern, dE) -> float:
    """:func:`_split_correction` by the kernel ``status.post_split``: the corrections of
    the element integrals into ``dE`` (zeros where no element is cut); returns that of the
    contact area [m²]. (The dofs and the ski's profile go in writable and the rest
    read-only, so that the kink helpers the kernel shares with the assembly,
    ``kinks._point_fields`` and ``_interp1``, keep their one compiled signature.)"""
    post = disc.post
    law = snow.kernel_parameters()
    assert law is not None  # (the caller checks)
    arrays = disc.arrays
    table = disc.post_stations
    gx, gw = _gauss(post.n_gauss)
    n_cut, d_area = kern.post_split(
        np.array(u, dtype=float),  # (u and the profile writable: as the assembly passes them)
        read_only(disc.mesh.nodes),
        read_only(post.nodes),
        read_only(post.xg.ravel()),
        read_only(post.wg.ravel()),
        read_only(edge.a_all),
        read_only(edge.t_all),
        read_only(disc.sec_all["half_width"]),
        read_only(r.f),
        read_only(r.m),
        read_only(r.width),
        read_only(table["st_e"].astype(np.int64)),
        read_only(table["st_x"]),
        read_only(table["st_jc"]),
        read_only(table["st_jw"]),
        np.array(arrays.x),
        np.array(arrays.half_width),
        np.array(arrays.camber),
        _gauss_kink_constant(post.n_gauss) * float(law[0]),
        float(law[0]),
        float(law[1]),
        QUADRATURE_BUDGET * (abs(Fz) + arrays.mass * GRAVITY),
        read_only(gx),
        read_only(0.5 * gw),
        dE,
    )
    return float(d_area) if n_cut else 0.0
