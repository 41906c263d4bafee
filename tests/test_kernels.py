"""The compiled kernels (skicarve.solvers._kernels) against the numpy reference code.

The numpy assembly, snow law and circle fit are checked against quadrature, finite
differences and closed forms elsewhere; here every kernel must reproduce them
(to round-off), and the LU without pivoting must solve the system (and hand over
to LAPACK when it cannot).
"""

import math

import numpy as np
import pytest
from scipy.linalg.lapack import dgbtrf, dgbtrs
from scipy.optimize import least_squares

import skicarve as sc
from skicarve.analyses.equilibrium import initial_guess, ski_arrays
from skicarve.model import geometry
from skicarve.model.snow import LinearSnow, SnowLaw, YieldingSnow, linear_line_reaction
from skicarve.solvers import _kernels, backend
from skicarve.solvers.backend import fit_circle, kernels, line_reaction
from skicarve.solvers.discretisation import discretise
from skicarve.solvers.fem import KL, KU, BeamProblem, _Factor, snow_torque

pytest.importorskip("numba")
if kernels("auto") is None:
    pytest.skip("the compiled kernels are turned off (SKICARVE_NUMBA=0)", allow_module_level=True)

LAWS = [LinearSnow(1e7), YieldingSnow(1e7, 40e3), LinearSnow(1e9), YieldingSnow(4e7, 120e3)]


def _state(ski, snow, n=200, phi_deg=50.0, Fz=1200.0, noise=1e-3, seed=1):
    disc = discretise(ski_arrays(ski), n, 0.15)
    u, Mx = initial_guess(disc, snow, Fz=Fz, Mx=None, phi0=math.radians(phi_deg))
    rng = np.random.default_rng(seed)
    scale = np.tile([1.0, 1.0, 10.0, 10.0], u.size // 4)  # φ, φ' noise in 0.01 rad
    return disc, u + noise * scale * rng.standard_normal(u.size), Mx


def test_kernels_build_where_numba_is_installed():
    """With numba present the kernels must build: a failed build would otherwise pass
    unnoticed, since the solver then quietly runs the numpy code."""
    assert kernels("numba") is not None


@pytest.mark.parametrize("contact_aware", [False, True])
@pytest.mark.parametrize("snow", LAWS, ids=repr)
@pytest.mark.parametrize("phi_deg", [0.0, 20.0, 50.0, -35.0])
def test_assembly_kernel_matches_numpy(example_ski, snow, phi_deg, contact_aware):
    """Both rules: the plain Gauss rule, and the contact-aware one (fem.split_rule), which
    must choose the same kinks and split the same elements on both paths."""
    disc, u, Mx = _state(example_ski, snow, phi_deg=phi_deg)
    fast = BeamProblem(disc.sections, snow, Fz=1200.0, My=15.0, phi0=math.radians(phi_deg), backend="numba")
    ref = BeamProblem(disc.sections, snow, Fz=1200.0, My=15.0, phi0=math.radians(phi_deg), backend="numpy")
    assert fast._kern is not None and ref._kern is None
    fast.set_contact_aware(contact_aware)
    ref.set_contact_aware(contact_aware)
    Rf, abf = fast.assemble(u, Mx)
    Rr, abr = ref.assemble(u, Mx)
    assert fast._info[0] == ref._info[0]
    if contact_aware:
        assert fast.split_count(u) == ref.split_count(u) == ref._info[0]
        if snow.k >= 1e9:
            assert fast._info[0] > 0  # hard snow: this noisy start has kinks to split
    assert np.max(np.abs(Rf - Rr)) <= 1e-12 * np.max(np.abs(Rr))
    assert np.max(np.abs(abf - abr)) <= 1e-13 * np.max(np.abs(abr))


def test_backend_argument_is_checked_and_numba_without_kernels_says_so(example_ski, monkeypatch):
    """An unknown backend is an InputError naming the argument; "numba" where the kernels
    cannot load (numba missing, or a failed build) is one too, while "auto" then quietly
    runs the numpy code."""
    with pytest.raises(sc.InputError, match="backend.*one of auto, numba, numpy"):
        sc.equilibrium(example_ski, Fz=800.0, edging_angle_deg=20.0, backend="cuda")
    with pytest.raises(sc.InputError, match="backend"):
        sc.carved_turn(example_ski, mass=80, speed=10, slope_deg=20, traverse_deg=30, backend="fast")
    monkeypatch.setattr(_kernels, "load", lambda: None)  # as without numba
    with pytest.raises(sc.InputError, match="'numba' needs numba"):
        sc.equilibrium(example_ski, Fz=800.0, edging_angle_deg=20.0, backend="numba")
    assert kernels("auto") is None
    assert sc.equilibrium(example_ski, Fz=800.0, edging_angle_deg=20.0).converged


def test_a_law_without_a_kernel_runs_the_numpy_assembly_on_the_numba_backend(example_ski):
    class Plain(SnowLaw):
        k = 1e7
        yield_pressure = None

        def pressure(self, e):
            return self.k * np.maximum(e, 0.0)

        def line_reaction(self, a, t, w):
            return linear_line_reaction(self.k, a, t, w)

    disc = discretise(ski_arrays(example_ski), 50, 0.15)
    prob = BeamProblem(disc.sections, Plain(), Fz=1000.0, phi0=0.5, backend="numba")
    assert prob._kern is None and prob._any_kern is not None


@pytest.mark.parametrize("snow", LAWS, ids=repr)
def test_line_reaction_kernel_matches_numpy(snow):
    rng = np.random.default_rng(3)
    a = rng.normal(0.0, 0.01, (300, 4))
    t = rng.normal(0.0, 1.0, (300, 4))
    t[0, :2] = 0.0, -0.0
    a[1, 0] = 0.0
    w = 0.03 + 0.01 * rng.random((300, 4))
    fast = line_reaction(snow, a, t, w, backend="numba")
    ref = snow.line_reaction(a, t, w)
    for name, x, y in zip(ref._fields, fast, ref, strict=True):
        assert x.shape == y.shape
        assert np.max(np.abs(x - y)) <= 1e-14 * max(np.max(np.abs(y)), 1e-300), name
    # scalars and broadcasting keep their numpy shapes
    assert line_reaction(snow, -0.01, 0.3, 0.04, backend="numba").f.shape == ()
    assert line_reaction(snow, a[:, :1], 0.2, w, backend="numba").f.shape == (300, 4)


@pytest.mark.parametrize("snow", LAWS[:2], ids=repr)
def test_snow_torque_kernel_matches_numpy(example_ski, snow):
    disc, u, _ = _state(example_ski, snow, phi_deg=40.0)
    fast = snow_torque(disc.sections, snow, u, backend="numba")
    ref = snow_torque(disc.sections, snow, u, backend="numpy")
    assert abs(fast - ref) <= 1e-12 * abs(ref)


def test_block_lu_without_pivoting_solves_the_fe_jacobian(example_ski):
    snow = LinearSnow(1e7)
    disc, u, Mx = _state(example_ski, snow)
    prob = disc.problem(snow, Fz=1200.0, My=0.0, Mx=None, phi0=math.radians(50))
    R, ab = prob.assemble(u, Mx)
    A = disc.sections.dense(ab)
    fac = _Factor(prob, ab)
    assert fac.kern is not None  # no pivoting needed here
    x, y = fac.solve(R, prob.dR_dMx)
    lu, piv, _ = dgbtrf(np.asfortranarray(ab), KL, KU)
    normA = np.max(np.sum(np.abs(A), axis=1))
    for rhs, sol in ((R, x), (prob.dR_dMx, y)):
        ref = dgbtrs(lu, KL, KU, rhs, piv)[0]  # LAPACK, partial pivoting
        # backward error at round-off level, as small as LAPACK's own
        err = np.max(np.abs(A @ sol - rhs)) / (normA * np.max(np.abs(sol)))
        err_ref = np.max(np.abs(A @ ref - rhs)) / (normA * np.max(np.abs(ref)))
        assert err < 1e-15 and err < 10 * max(err_ref, 1e-17)
        # forward error within cond(A) eps (the free-free beam: cond ~ 1e10)
        assert np.max(np.abs(sol - ref)) <= 1e-5 * np.max(np.abs(ref))
    assert np.array_equal(fac.solve(R), x)


def _block_tridiagonal(rng, n_nodes, diag=0.0):
    """A random block-tridiagonal matrix of 4x4 node blocks (the structure of the FE
    Jacobian with node-major dofs) and its band storage (layout of _kernels.assemble)."""
    n = 4 * n_nodes
    A = np.zeros((n, n))
    for i in range(n_nodes):
        for j in range(max(0, i - 1), min(n_nodes, i + 2)):
            A[4 * i : 4 * i + 4, 4 * j : 4 * j + 4] = rng.normal(size=(4, 4))
    A += diag * np.eye(n)
    return A, _band(A)


def _band(A):
    n = A.shape[0]
    abT = np.zeros((n, 2 * KL + KU + 1))
    for j in range(n):
        for i in range(max(0, j - KU), min(n, j + KL + 1)):
            abT[j, KL + KU + i - j] = A[i, j]
    return abT


def test_block_lu_refuses_a_matrix_that_needs_pivoting_and_lapack_takes_over():
    """A zero pivot: the kernel refuses, _Factor falls back to dgbtrf with partial
    pivoting, and the solution is right."""
    rng = np.random.default_rng(0)
    A, abT = _block_tridiagonal(rng, 10)
    n = A.shape[0]
    A[0, 0] = abT[0, KL + KU] = 0.0  # the first pivot of elimination without pivoting
    kern = kernels("numba")
    assert not kern.block_lu(abT, np.empty((n // 4, 3, 4, 4)), 1e8)

    class Dummy:  # the parts of a BeamProblem that _Factor reads (Mx given: no border)
        _kern = kern
        Mx = 0.0
        mesh = None
        dR_dMx = np.zeros(n)

        class sections:
            _c = {"inv_scale": np.ones(n)}

    fac = _Factor(Dummy(), abT.T)
    assert fac.kern is None and fac.ok
    b = rng.normal(size=n)
    assert np.allclose(A @ fac.solve(b), b, atol=1e-10)


@pytest.mark.parametrize("seed", range(5))
def test_block_lu_matches_lapack_on_block_tridiagonal_matrices(seed):
    """Diagonally dominant (no pivoting needed): the same solution as dgbtrf/dgbtrs,
    for both right-hand sides, and in place for the second."""
    rng = np.random.default_rng(seed)
    A, abT = _block_tridiagonal(rng, 12, diag=20.0)
    n = A.shape[0]
    kern = kernels("numba")
    lu = np.empty((n // 4, 3, 4, 4))
    assert kern.block_lu(abT, lu, 1e8)
    b, c = rng.normal(size=n), rng.normal(size=n)
    x, y = np.empty(n), np.empty(n)
    kern.block_solve(lu, b, c, x, y)
    lu_l, piv, _ = dgbtrf(np.asfortranarray(abT.T), KL, KU)
    for rhs, sol in ((b, x), (c, y)):
        ref = dgbtrs(lu_l, KL, KU, rhs, piv)[0]
        assert np.allclose(sol, ref, rtol=1e-12, atol=1e-14)
    c2 = c.copy()
    kern.block_solve(lu, b, c2, x, c2)
    assert np.array_equal(c2, y)


def test_block_lu_refuses_growth():
    """A tiny pivot makes the next Schur complement grow by 1e12: refused."""
    n = 32
    A = np.eye(n)
    A[0, 0] = 1e-12
    A[0, 1] = A[1, 0] = 1.0
    assert not kernels("numba").block_lu(_band(A), np.empty((n // 4, 3, 4, 4)), 1e8)
    A[0, 0] = 1.0  # and without the tiny pivot it factors
    A[0, 1] = A[1, 0] = 0.5
    assert kernels("numba").block_lu(_band(A), np.empty((n // 4, 3, 4, 4)), 1e8)


@pytest.mark.parametrize("snow", LAWS[:2], ids=repr)
def test_jacobian_blocks_are_the_blocks_of_the_band_bit_for_bit(example_ski, snow):
    """The compiled Newton loop assembles the Jacobian straight into the node blocks
    (jacobian_blocks) and factors them in place (block_factor): the same numbers, bit for
    bit, as the band of assemble_plain and its block_lu (so the same iterates)."""
    from skicarve.solvers._kernels import assembly, fe_newton, linalg

    disc, u, Mx = _state(example_ski, snow)
    prob = disc.problem(snow, Fz=1200.0, My=0.0, Mx=None, phi0=math.radians(50), backend="numba")
    s, c, m = prob.sections, prob.sections._c, prob.mesh
    n = m.n_dofs
    k, ey = prob._kern_params
    args = (u, m.nodes, c["i0"], Mx, k, ey, m.N, m.wg, s.camber, s.half_width, prob.skier_force)
    args += (s.force_shape, c["rho_g"], c["Kh"], c["Kp"])
    R, abT = np.empty(n), np.empty((n, 2 * KL + KU + 1))
    assembly.assemble_plain(*args, R, abT)
    R2, cgs = np.empty(n), np.empty((m.nodes.size - 1, 4, _kernels.NG))
    assembly.residual_plain(*args, R2, cgs)
    assert np.array_equal(R, R2)
    J = np.full((n // 4, 3, 4, 4), np.nan)
    assembly.jacobian_blocks(c["Kh"], c["Kp"], m.N, cgs, J)
    ref = np.full_like(J, np.nan)
    linalg.band_blocks(abT, ref)
    assert np.array_equal(J[:, 0], ref[:, 0]) and np.array_equal(J[1:, 1], ref[1:, 1])
    assert np.array_equal(J[:-1, 2], ref[:-1, 2])
    A = disc.sections.dense(abT.T)  # and the blocks are those of the dense matrix
    i = 57
    assert np.array_equal(J[i, 0], A[4 * i : 4 * i + 4, 4 * i : 4 * i + 4])
    assert np.array_equal(J[i, 1], A[4 * i : 4 * i + 4, 4 * i - 4 : 4 * i])
    assert np.array_equal(J[i, 2], A[4 * i : 4 * i + 4, 4 * i + 4 : 4 * i + 8])
    lu = np.empty_like(J)
    assert linalg.block_lu(abT, lu, 1e8) and linalg.block_factor(J, 1e8)
    assert np.array_equal(J[:, 0], lu[:, 0]) and np.array_equal(J[1:, 1], lu[1:, 1])
    assert np.array_equal(J[:-1, 2], lu[:-1, 2])
    # the compiled loop's Jacobian built and factored in one pass: the same factors
    J2 = np.full_like(J, np.nan)
    assert fe_newton._jacobian_factor(c["Kh"], c["Kp"], m.N, cgs, J2, 1e8)
    assert np.array_equal(J2[:, 0], lu[:, 0]) and np.array_equal(J2[1:, 1], lu[1:, 1])
    assert np.array_equal(J2[:-1, 2], lu[:-1, 2])
    # and the same verdict on growth: refused at a bound below the growth that occurs
    assert not fe_newton._jacobian_factor(c["Kh"], c["Kp"], m.N, cgs, J2, 1e-3)
    assert not linalg.block_lu(abT, lu, 1e-3)


#: Solves of every kind on the compiled backend; then no kernel may have been compiled
#: for more than one signature (a second compilation costs seconds on the first run).
_ONE_SIGNATURE = """
import gc, numpy as np, skicarve as sc
from numba.core.registry import CPUDispatcher
A = sc.builtin_ski("A")
for law in (sc.LinearSnow(1e7), sc.YieldingSnow(1e7, 40e3), sc.LinearSnow(1e9)):
    r = sc.equilibrium(A, law, Fz=1500.0, edging_angle_deg=50.0, backend="numba")
    r.converged, r.max_pressure, r.turn_radius
sc.equilibrium(A, sc.LinearSnow(1e7), Fz=1000.0, Mx=30.0, backend="numba").converged
sc.carved_turn(A, mass=80, speed=9, slope_deg=20, traverse_deg=90, backend="numba")
sc.equilibrium(A, sc.LinearSnow(1e7), Fz=1000.0, edging_angle_deg=40.0, method="multiple-shooting",
               backend="numba")
# schuss on hard snow: the post-processing splits an element (status.load_integrals gets
# the contact-aware corrections; at 50 deg above it gets the read-only zeros)
r = sc.equilibrium(A, sc.LinearSnow(1e9), Fz=1500.0, edging_angle_deg=0.0, backend="numba")
r.converged, r.max_pressure, r.contact_area
for ku in (1e8, float("inf")):  # the groove law: finite k_u and no spring-back
    g = sc.equilibrium(A, sc.GrooveSnow(1e7, ku), Fz=1000.0, edging_angle_deg=40.0, backend="numba")
    g.converged, g.max_pressure
mods = {f"skicarve.solvers._kernels.{m}" for m in
        ("assembly", "kinks", "linalg", "fe_newton", "line", "circle", "edge", "rk45", "status",
         "discretise", "groove_assembly", "groove_linalg", "groove_section", "groove_loop")}
called = set()
for d in gc.get_objects():
    if isinstance(d, CPUDispatcher) and d.py_func.__module__ in mods:
        if d.signatures:
            called.add(d.py_func.__module__)
        if len(d.signatures) > 1:
            print(d.py_func.__module__, d.__name__, len(d.signatures))
# every module but kinks (whose kernels only assembly calls) has a kernel Python calls
print("not called:", *sorted(mods - called - {"skicarve.solvers._kernels.kinks"}))
"""


def test_each_kernel_is_compiled_once():
    """The smoke test of load() and the solver call every kernel with the same argument
    types (read-only where the solver's arrays are; no literal constants into a kernel
    that is also called with variables), so a first run compiles each kernel once (they
    were compiled twice: assemble, assemble_plain, newton_step, block_solve, ...). A
    fresh process (this one's kernels have been called with other types by the tests)."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", _ONE_SIGNATURE], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "not called:"


@pytest.mark.parametrize("R", [7.8, 15.0, 40.0])
def test_circle_fit_kernel_matches_numpy_and_least_squares(R):
    rng = np.random.default_rng(int(R))
    th = np.linspace(-0.08, 0.1, 201)
    x = R * np.sin(th) + 0.3
    y = R * (1 - np.cos(th)) - 0.1 + 1e-4 * rng.standard_normal(th.size)
    fast = fit_circle(x, y, backend="numba")
    ref = geometry.fit_circle(x, y)
    geo = least_squares(
        lambda p: np.hypot(x - p[0], y - p[1]) - p[2], ref, xtol=1e-15, ftol=1e-15, gtol=1e-15
    ).x
    assert np.allclose(fast, ref, rtol=0, atol=1e-9)
    assert np.allclose(fast, geo, rtol=0, atol=1e-7)


def test_circle_fit_kernel_edge_cases():
    x = np.linspace(0, 1, 11)
    assert fit_circle(x, 2 * x + 1, backend="numba")[2] == math.inf  # collinear
    y = np.sqrt(4 - (x - 0.5) ** 2)
    y[3] = np.nan
    assert all(math.isnan(v) for v in fit_circle(x, y, backend="numba"))


@pytest.mark.parametrize("snow", LAWS[:2], ids=repr)
@pytest.mark.parametrize(
    "case",
    [dict(Fz=1200.0, edging_angle_deg=50.0), dict(Fz=600.0, edging_angle_deg=0.0), dict(Fz=1500.0, Mx=40.0)],
)
def test_equilibrium_with_and_without_kernels_agree(example_ski, snow, case):
    fast = sc.equilibrium(example_ski, snow, backend="numba", **case)
    ref = sc.equilibrium(example_ski, snow, backend="numpy", **case)
    assert fast.converged and ref.converged
    if not _split(example_ski, snow, case):
        assert fast.iterations == ref.iterations
    else:
        # the contact-aware rule was switched on after a first convergence: each path goes
        # on from its own first solution, and these agree only to the Newton tolerance,
        # so the last correction may land on either side of it (YieldingSnow(1e7, 40e3),
        # Mx = 40 N m: 8.6e-8 compiled, 1.7e-7 numpy, tol 1e-7): one iteration either way
        assert abs(fast.iterations - ref.iterations) <= 1
    # both stop at the Newton tolerance (1e-7 in the scaled norm: 1e-10 m in h,
    # 1e-9 rad in φ, 1e-7 N m in Mx), and agree within ten times that
    assert abs(fast.deflection_at_binding - ref.deflection_at_binding) < 1e-9
    assert abs(fast.Mx - ref.Mx) < 1e-6
    assert abs(np.radians(fast.edging_angle_deg - ref.edging_angle_deg)) < 1e-8
    for name in ("contact_area", "max_pressure", "edge_penetration"):
        a, b = getattr(fast, name), getattr(ref, name)
        assert abs(a - b) <= 1e-6 * abs(b), name
    # the balance residuals are round-off-level numbers: compare them with the load
    assert abs(fast.force_residual - ref.force_residual) <= 1e-8 * case["Fz"]
    assert abs(fast.torque_residual - ref.torque_residual) <= 1e-8 * case["Fz"]
    if ref.turn_radius is None:
        assert fast.turn_radius is None
    else:
        assert abs(fast.turn_radius - ref.turn_radius) < 1e-6
    assert np.allclose(fast.pressure, ref.pressure, rtol=1e-6, atol=1e-3)


def _split(ski, snow, case) -> bool:
    """Whether the FE solve of ``case`` switched the contact-aware rule on."""
    from skicarve.analyses.equilibrium import solve_equilibrium

    return solve_equilibrium(ski, snow, **case).split


def test_a_law_without_a_kernel_goes_through_the_numpy_code(example_ski):
    """The snow-law interface: a law the kernels do not know (here the linear law
    written anew) is solved by the numpy assembly, to the same equilibrium."""

    class MyLinear(SnowLaw):
        def __init__(self, k):
            self.k = k
            self.yield_pressure = None

        def pressure(self, e):
            return self.k * np.maximum(np.asarray(e, float), 0.0)

        def line_reaction(self, a, t, w):
            return linear_line_reaction(self.k, a, t, w)

    mine = MyLinear(1e7)
    disc = discretise(ski_arrays(example_ski), 200, 0.15)
    assert disc.problem(mine, Fz=1.0, My=0.0, Mx=None, phi0=0.1)._kern is None
    a = sc.equilibrium(example_ski, mine, Fz=1200.0, edging_angle_deg=45.0)
    b = sc.equilibrium(example_ski, LinearSnow(1e7), Fz=1200.0, edging_angle_deg=45.0)
    assert a.converged and b.converged
    assert abs(a.Mx - b.Mx) < 1e-8 and abs(a.turn_radius - b.turn_radius) < 1e-7


def test_post_fields_match_hermite_evaluation(example_ski):
    """Discretisation.fields (one sparse product) against HermiteMesh.evaluate."""
    disc, u, _ = _state(example_ski, LinearSnow(1e7), n=37)
    h_all, phi_all, psi = disc.fields(u)
    pts = np.concatenate([disc.x, disc.post.xg.ravel()])
    assert np.allclose(h_all, disc.mesh.evaluate(u, pts, 0), rtol=0, atol=1e-15)
    assert np.allclose(phi_all, disc.mesh.evaluate(u, pts, 1), rtol=0, atol=1e-15)
    assert np.allclose(psi, disc.mesh.evaluate(u, disc.x, 0, 1), rtol=0, atol=1e-13)


def test_numpy_backend_turns_the_kernels_off(example_ski):
    disc = discretise(ski_arrays(example_ski), 50, 0.15)
    snow = LinearSnow(1e7)
    assert disc.problem(snow, Fz=1.0, My=0.0, Mx=None, phi0=0.1, backend="numpy")._kern is None
    assert disc.problem(snow, Fz=1.0, My=0.0, Mx=None, phi0=0.1, backend="numba")._kern is not None


def test_meshes_with_other_gauss_counts_use_the_numpy_code(example_ski):
    from skicarve.solvers.discretisation import Discretisation

    disc = Discretisation(ski_arrays(example_ski), 60, 0.15, n_gauss=3)
    snow = LinearSnow(1e7)
    assert disc.problem(snow, Fz=1.0, My=0.0, Mx=None, phi0=0.1)._kern is None
    u, Mx = initial_guess(disc, snow, Fz=1000.0, Mx=None, phi0=0.5)
    assert np.isfinite(snow_torque(disc.sections, snow, u))


@pytest.mark.parametrize("phi_deg", [0.0, 35.0, -20.0])
def test_result_contact_interval_is_contact_bounds(example_ski, phi_deg):
    from skicarve.model.snow import contact_bounds

    r = sc.equilibrium(example_ski, LinearSnow(1e7), Fz=900.0, edging_angle_deg=phi_deg)
    lo, hi = contact_bounds(r.h + r.camber, np.tan(r.phi), r.half_width)
    assert np.allclose(r.contact_lo, lo, rtol=0, atol=1e-12)
    assert np.allclose(r.contact_hi, hi, rtol=0, atol=1e-12)


def test_kernels_that_fail_to_build_leave_the_numpy_code(monkeypatch, caplog, example_ski):
    def broken(ns):
        raise ArithmeticError("simulated miscompilation")

    monkeypatch.setattr(_kernels, "_smoke_test", broken)
    _kernels.load.cache_clear()
    try:
        with caplog.at_level("WARNING", logger="skicarve.solvers._kernels"):
            assert kernels("auto") is None
        assert "failed to build" in caplog.text
        r = sc.equilibrium(example_ski, LinearSnow(1e7), Fz=1000.0, edging_angle_deg=30.0)
        assert r.converged
        with pytest.raises(sc.InputError, match="'numba' needs"):
            kernels("numba")
    finally:
        monkeypatch.undo()
        _kernels.load.cache_clear()
    assert kernels("numba") is not None


def test_preferred_respects_the_environment_and_the_cli_passes_it(monkeypatch, capsys):
    """SKICARVE_NUMBA: "0" turns "auto" to the numpy code, "1" makes a caller's
    preference for the numpy code (the CLI's, for short commands) "auto"."""
    monkeypatch.delenv("SKICARVE_NUMBA", raising=False)
    assert backend.preferred(False) == "numpy" and backend.preferred(True) == "auto"
    monkeypatch.setenv("SKICARVE_NUMBA", "1")
    assert backend.preferred(False) == "auto"
    monkeypatch.setenv("SKICARVE_NUMBA", "0")
    assert kernels("auto") is None and kernels("numba") is not None  # the argument wins
    monkeypatch.delenv("SKICARVE_NUMBA")
    from skicarve import cli

    assert cli._prefer_kernels(1) == "numpy" and cli._prefer_kernels(1000) == "auto"
    assert cli.main(["solve", "example", "--Fz", "800", "--edging-angle", "20", "--json"]) == 0
    assert '"converged": true' in capsys.readouterr().out


def test_result_arrays_shared_with_the_discretisation_are_read_only(example_ski):
    r = sc.equilibrium(example_ski, LinearSnow(1e7), Fz=800.0, edging_angle_deg=30.0)
    for name in ("x", "half_width", "camber", "y"):
        with pytest.raises(ValueError, match="read-only"):
            getattr(r, name)[0] = 1.0
    r.h[0] += 1.0  # the solution's own arrays are the result's
    again = sc.equilibrium(example_ski, LinearSnow(1e7), Fz=800.0, edging_angle_deg=30.0)
    assert again.h[0] != r.h[0]


@pytest.mark.parametrize("snow", [LinearSnow(1e7), YieldingSnow(4e7, 120e3)], ids=repr)
@pytest.mark.parametrize("sens", [False, True])
def test_compiled_rk45_takes_the_steps_of_solve_ivp(snow, sens):
    """The shooting integration, compiled, against scipy's solve_ivp(RK45) on the same
    right-hand side: the same steps, so the same states (to round-off), also at t_eval."""
    from skicarve.solvers.shooting import ShootingProblem

    ski = sc.builtin_ski("A")
    fast = ShootingProblem(ski, snow, Fz=1200.0, My=20.0, boot_half_length=0.15, rtol=1e-8, backend="numba")
    ref = ShootingProblem(ski, snow, Fz=1200.0, My=20.0, boot_half_length=0.15, rtol=1e-8, backend="numpy")
    assert fast._kern is not None and ref._kern is None
    y0 = np.array([-0.004, 0.001, 0.0, 0.0, 0.6, 0.0])
    te = np.linspace(0.0, ski.x_tip, 17)
    a = fast.integrate(0.0, ski.x_tip, y0, 35.0, sens=sens, t_eval=te)
    b = ref.integrate(0.0, ski.x_tip, y0, 35.0, sens=sens, t_eval=te)
    assert a[2] and b[2]
    scale = np.array([1e-3, 1e-2, 10.0, 100.0, 1e-2, 10.0])
    assert np.max(np.abs(a[0] - b[0]) / scale) < 1e-10
    assert np.allclose(a[3][0], b[3][0], rtol=0, atol=1e-15)
    assert np.max(np.abs(a[3][1] - b[3][1]) / scale) < 1e-10
    if sens:
        assert np.max(np.abs(a[1] - b[1])) <= 1e-9 * np.max(np.abs(b[1]))


@pytest.mark.parametrize("method", ["shooting", "multiple-shooting"])
def test_shooting_equilibria_with_and_without_kernels_agree(method):
    ski = sc.builtin_ski("A")
    case = dict(Fz=1200.0, edging_angle_deg=35.0, method=method)
    fast = sc.equilibrium(ski, LinearSnow(1e7), backend="numba", **case)
    ref = sc.equilibrium(ski, LinearSnow(1e7), backend="numpy", **case)
    assert fast.converged and ref.converged and fast.iterations == ref.iterations
    assert abs(fast.deflection_at_binding - ref.deflection_at_binding) < 1e-12
    assert abs(fast.Mx - ref.Mx) < 1e-9
