"""An independent check of the global force balance of a groove-law solution (issue 15).

The FE solver balances the groove law by its own Gauss rule, and the post-processing
evaluates the law between those points; on the no-spring-back limit (``k_u = inf``) the
post-processing takes the solver's section resultants interpolated
(:class:`~skicarve.analyses.groove_laws.PostGrooveSnow`), because the limit law's line
force is rough along x and evaluated afresh it disagrees with what the solver balanced.
So that a converged limit result does not hide that disagreement,
:func:`reintegrated_force_residual` integrates the law afresh: on a composite Gauss rule
of :data:`SUB_PIECES` pieces of :data:`SUB_POINTS` points in every element (64), with
the deflection and torsion from the FE dofs, width and camber from the ski's stations,
the floor the maximum over those fine points and the stations strictly ahead, the width
integral exact (:func:`skicarve.model.groove.floor_line_reaction`). Measured on ski A
(1200 N, 45°, k = 1e8, ``k_u = inf``): it misses the load by 7.3 and 4.5 % at 200 and
400 elements (without the stations, ``tests/test_groove_limit.py``: 7.2, 4.5, 3.1,
2.3 % at 200-1600); on the default law (``k_u = 10 k``, 400 elements) it closes the
balance to 2e-5 of the load at 45° and to 3.3e-4 in schuss, which checks it.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from ..model import loads as L
from ..model.constants import GRAVITY
from ..model.groove import NO_FLOOR, GrooveSnow, floor_line_reaction, section_penetrations

#: Pieces per element and Gauss points per piece of the re-integration.
SUB_PIECES, SUB_POINTS = 16, 4
#: Share of the load (Fz plus the ski's weight) above which a converged no-spring-back
#: result says that the re-integration misses the balance (a decision of the lead).
REINTEGRATION_WARN = 0.01


def reintegrated_force_residual(
    disc, snow: GrooveSnow, u, *, Fz: float, sigma: float, s, wc: float = 0.0,
    sub: int = SUB_PIECES, ng: int = SUB_POINTS,
) -> float:  # fmt: skip
    """The global force balance [N] of the FE dofs ``u`` with the groove law evaluated
    afresh (module docstring): ``∫ (f3 - Fz s_boot - ρ g cos φ) dx`` on ``sub x ng``
    points an element (negative: the snow carries less than the load).

    Parameters
    ----------
    disc : Discretisation
        The solution's discretisation (mesh, stations).
    snow : GrooveSnow
        The law (any k_u).
    u : ndarray
        The FE nodal dofs.
    Fz : float
        The skier's normal force [N].
    sigma, s, wc
        The loaded edge's side and the tracks (:func:`skicarve.model.groove.track_layout`).
    """
    u = np.asarray(u, float)
    geo = _rule_geometry(disc, int(sub), int(ng))
    h, phi = (np.einsum("pa,pa->p", geo.N, u[geo.dof + off]) for off in (0, 2))
    a = h + geo.camber
    t, w = np.tan(phi), geo.half_width
    e = section_penetrations(a, t, w, sigma, s, wc)
    g = np.vstack([np.maximum.accumulate(e[::-1], axis=0)[::-1][1:], np.full((1, s.size), NO_FLOOR)])
    r = geo.rank  # the rule's points among them
    f = floor_line_reaction(snow.k, snow.ku, a[r], t[r], w[r], sigma, s, g[r], wc=wc).reaction.f
    dead = L.dead_load(geo.density, phi[r])
    q = f - Fz * geo.boot + dead
    return float(np.sum(geo.wx * q))


@dataclass(frozen=True)
class _RuleGeometry:
    """What :func:`reintegrated_force_residual` needs of the discretisation alone: the
    composite rule's weights, its points and the stations strictly inside the mesh
    sorted by x (the floor's points), the Hermite values and dofs there, the camber
    and half width [m] there, the rank of the rule's points among them, and the line
    density [kg/m] and boot hat [1/m] at the rule's points."""

    wx: np.ndarray
    N: np.ndarray
    dof: np.ndarray
    camber: np.ndarray
    half_width: np.ndarray
    rank: np.ndarray
    density: np.ndarray
    boot: np.ndarray


#: The :class:`_RuleGeometry` of the discretisations in use, by ``(sub, ng)``.
_GEOMETRY: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _rule_geometry(disc, sub: int, ng: int) -> _RuleGeometry:
    """The :class:`_RuleGeometry` of ``disc`` for ``sub x ng`` points an element, built
    once per discretisation (at most 4 rules each; about a tenth of a re-integration's
    time at 200 elements). Shared: do not write into its arrays."""
    by = _GEOMETRY.get(disc)
    if by is None:
        by = _GEOMETRY[disc] = {}
    geo = by.get((sub, ng))
    if geo is None:
        if len(by) >= 4:
            by.clear()
        geo = by[sub, ng] = _build_rule_geometry(disc, sub, ng)
    return geo


def _build_rule_geometry(disc, sub: int, ng: int) -> _RuleGeometry:
    arr = disc.arrays
    nodes = disc.sections.mesh.nodes
    x, wx = composite_rule(nodes, sub, ng)
    # the floor's points: the rule's and the stations, where the interpolated width and
    # camber put corners into e (a corner maximum that the rule's points alone miss by a
    # first-order error: 2.0 N of 29 N under the ski's weight alone on hard snow, in
    # schuss, against 0.23 N with the stations)
    xs = np.asarray(arr.x, float)
    xs = xs[(xs > nodes[0]) & (xs < nodes[-1])]
    xa = np.concatenate([x, xs])
    order = np.argsort(xa, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    xa = xa[order]
    N, dof = _hermite_at(nodes, xa)
    return _RuleGeometry(
        wx=wx,
        N=N,
        dof=dof,
        camber=np.interp(xa, arr.x, arr.camber),
        half_width=np.interp(xa, arr.x, arr.half_width),
        rank=rank[: x.size],
        density=np.interp(x, arr.x, arr.line_density),
        boot=L.boot_hat(x, disc.boot_half_length),
    )


def composite_rule(nodes, sub: int = SUB_PIECES, ng: int = SUB_POINTS):
    """Points and weights ``(x, wx)`` [m] of the composite Gauss rule: ``sub`` equal
    pieces of ``ng`` Gauss-Legendre points in every element between ``nodes``.

    Examples
    --------
    >>> import numpy as np
    >>> x, wx = composite_rule(np.array([0.0, 0.5, 2.0]), 2, 3)
    >>> x.size, round(float(np.sum(wx)), 12), round(float(np.sum(wx * x**5)), 12)  # 64/6
    (12, 2.0, 10.666666666667)
    """
    gx, gw = np.polynomial.legendre.leggauss(ng)
    xi = ((np.arange(sub)[:, None] + 0.5 * (gx[None, :] + 1.0)) / sub).ravel()
    le = np.diff(nodes)
    x = (nodes[:-1, None] + le[:, None] * xi[None, :]).ravel()
    wx = (le[:, None] * np.tile(gw / (2.0 * sub), sub)[None, :]).ravel()
    return x, wx


def _dofs_at(nodes, u, x):
    """h and φ [m, rad] of the FE dofs u (Hermite) at the points x."""
    N, dof = _hermite_at(nodes, x)
    return np.einsum("pa,pa->p", N, u[dof]), np.einsum("pa,pa->p", N, u[dof + 2])


def _hermite_at(nodes, x):
    """``(N, dof)``: the Hermite values (P, 4) of the element holding each point x and
    the h dofs of that element (φ: + 2)."""
    from ..solvers.mesh import hermite_basis

    ne = nodes.size - 1
    el = np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, ne - 1)
    le = np.diff(nodes)[el]
    N = hermite_basis((x - nodes[el]) / le, le)[0].reshape(-1, 4)
    dof = 4 * el[:, None] + np.array([0, 1, 4, 5])[None, :]
    return N, dof


#: How the warnings name the independent re-integration (:func:`reintegration_note`, the
#: diagram's line).
REINTEGRATED = (
    f"the no-spring-back law re-integrated independently ({SUB_PIECES * SUB_POINTS} points an element)"
)


def reintegration_share(miss: float, Fz: float, mass: float) -> float:
    """The re-integrated balance ``miss`` [N] as a signed fraction of the load ``Fz + m g``
    [-] (``Fz`` [N], ``mass`` the ski's [kg]): what :func:`reintegration_note` compares
    with :data:`REINTEGRATION_WARN`.

    Examples
    --------
    >>> round(reintegration_share(-12.0, 1190.0, 10.0 / 9.81), 6)
    -0.01
    """
    return miss / (Fz + mass * GRAVITY)


def reintegration_note(miss: float | None, Fz: float, mass: float) -> str | None:
    """The sentence a converged result carries when the re-integrated balance ``miss``
    [N] exceeds :data:`REINTEGRATION_WARN` of the load (None otherwise)."""
    if miss is None:
        return None
    share = abs(reintegration_share(miss, Fz, mass))
    if not share > REINTEGRATION_WARN:
        return None
    return (
        f"{REINTEGRATED} carries {abs(miss):.3g} N {'less' if miss < 0 else 'more'} than the load "
        f"({share:.1%} of Fz + the ski's weight); use more elements"
    )
