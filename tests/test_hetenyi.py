"""Closed-form check: a finite free-free beam on a Winkler foundation (Hetényi).

With full contact, no sidecut and no camber, the problem is linear:
``EI h'''' + K h = -Fz s(x) - ρ g`` with ``K = 2 w k``, and, for small angles,
``GJ φ'' - K_t φ = -Mx s(x)`` with ``K_t = 2 w³ k / 3``.  The load is piecewise
linear with kinks at -b, 0 and b, so the exact solution is exponential/
trigonometric in each of the four regions plus the particular solution q/K;
the 16 (bending) or 8 (torsion) constants follow from continuity and the free
end conditions.  This is independent of the FE code.
"""

import numpy as np
import pytest
from helpers import straight_beam

import skicarve as sc
from skicarve.model.constants import GRAVITY

# every test runs with the compiled kernels and with the numpy code: the `backend` fixture


def _hat(x, b):
    return np.maximum(1 - np.abs(x) / b, 0) / b


def winkler_bending(x_eval, *, xT, xS, EI, K, Fz, rho, b):
    beta = (K / (4 * EI)) ** 0.25
    lam = beta * np.array([1 + 1j, 1 - 1j, -1 + 1j, -1 - 1j])
    edges = [xT, -b, 0.0, b, xS]
    nreg = 4

    def q_lin(r):  # q = q0 + q1 x on region r
        xa, xb = edges[r], edges[r + 1]
        qa = -Fz * _hat(xa + 1e-15 * (xb - xa), b) - rho * GRAVITY
        qb = -Fz * _hat(xb - 1e-15 * (xb - xa), b) - rho * GRAVITY
        q1 = (qb - qa) / (xb - xa)
        return qa - q1 * xa, q1

    def row(r, x, d):  # d-th derivative of the homogeneous basis, local coordinate
        xi = x - edges[r]
        return lam**d * np.exp(lam * xi)

    def part(r, x, d):
        q0, q1 = q_lin(r)
        return [(q0 + q1 * x) / K, q1 / K, 0.0, 0.0][d]

    A = np.zeros((16, 16), complex)
    rhs = np.zeros(16, complex)
    i = 0
    for d in (2, 3):  # free ends
        A[i, 0:4] = row(0, xT, d)
        rhs[i] = -part(0, xT, d)
        i += 1
        A[i, 12:16] = row(3, xS, d)
        rhs[i] = -part(3, xS, d)
        i += 1
    for r in range(nreg - 1):
        xj = edges[r + 1]
        for d in range(4):
            A[i, 4 * r : 4 * r + 4] = row(r, xj, d)
            A[i, 4 * r + 4 : 4 * r + 8] = -row(r + 1, xj, d)
            rhs[i] = part(r + 1, xj, d) - part(r, xj, d)
            i += 1
    coef = np.linalg.solve(A, rhs)
    out = np.empty_like(x_eval)
    for j, x in enumerate(x_eval):
        r = min(np.searchsorted(edges, x, side="right") - 1, 3)
        out[j] = (coef[4 * r : 4 * r + 4] @ row(r, x, 0)).real + part(r, x, 0)
    return out


def winkler_torsion(x_eval, *, xT, xS, GJ, Kt, Mx, b):
    mu = np.sqrt(Kt / GJ)
    lam = np.array([mu, -mu])
    edges = [xT, -b, 0.0, b, xS]

    def lin(r):
        xa, xb = edges[r], edges[r + 1]
        sa, sb = _hat(xa + 1e-15, b), _hat(xb - 1e-15, b)
        s1 = (sb - sa) / (xb - xa)
        return sa - s1 * xa, s1

    def row(r, x, d):
        return lam**d * np.exp(lam * (x - edges[r]))

    def part(r, x, d):
        s0, s1 = lin(r)
        return [Mx * (s0 + s1 * x) / Kt, Mx * s1 / Kt][d]

    A = np.zeros((8, 8))
    rhs = np.zeros(8)
    A[0, 0:2] = row(0, xT, 1)
    rhs[0] = -part(0, xT, 1)
    A[1, 6:8] = row(3, xS, 1)
    rhs[1] = -part(3, xS, 1)
    i = 2
    for r in range(3):
        xj = edges[r + 1]
        for d in range(2):
            A[i, 2 * r : 2 * r + 2] = row(r, xj, d)
            A[i, 2 * r + 2 : 2 * r + 4] = -row(r + 1, xj, d)
            rhs[i] = part(r + 1, xj, d) - part(r, xj, d)
            i += 1
    coef = np.linalg.solve(A, rhs)
    out = np.empty_like(x_eval)
    for j, x in enumerate(x_eval):
        r = min(np.searchsorted(edges, x, side="right") - 1, 3)
        out[j] = coef[2 * r : 2 * r + 2] @ row(r, x, 0) + part(r, x, 0)
    return out


@pytest.mark.parametrize("x_mount", [0.8, 0.7])
def test_bending_matches_winkler_closed_form(x_mount, backend):
    beam = straight_beam(x_mount=x_mount)
    k, Fz, w = 1e6, 100.0, 0.035
    res = sc.equilibrium(beam, sc.LinearSnow(k), backend=backend, Fz=Fz, Mx=0.0, n_elements=400)
    assert res.converged
    assert np.all(res.h < 0)  # full contact: the closed form applies
    ref = winkler_bending(
        res.x, xT=beam.x_tail, xS=beam.x_tip, EI=200.0, K=2 * w * k, Fz=Fz, rho=20.0, b=0.15
    )
    scale = np.max(np.abs(ref))
    assert np.max(np.abs(res.h - ref)) < 1e-5 * scale
    assert abs(res.edging_angle_deg) < 1e-12


def test_torsion_matches_winkler_closed_form(backend):
    beam = straight_beam()
    k, w, Mx = 1e6, 0.035, 1e-3  # tiny Mx: tan φ = φ to 1e-9
    res = sc.equilibrium(beam, sc.LinearSnow(k), backend=backend, Fz=100.0, Mx=Mx, n_elements=400)
    assert res.converged
    # full contact across the width everywhere
    assert np.all(res.contact_hi - res.contact_lo > 2 * w * (1 - 1e-12))
    ref = winkler_torsion(res.x, xT=beam.x_tail, xS=beam.x_tip, GJ=240.0, Kt=2 * w**3 * k / 3, Mx=Mx, b=0.15)
    assert np.max(np.abs(res.phi - ref)) < 1e-5 * np.max(np.abs(ref))
