"""The radius search's ends (analyses/turn_search.py) on model functions with known
answers: a fold of the solution branch, with and without a g > 0 seen beyond it; the
search of a line of turns from its earlier equilibria (analyses/turn_memory.py)."""

import math
from types import SimpleNamespace

import pytest

import skicarve as sc
from skicarve.analyses import turn_memory as tm
from skicarve.analyses import turn_search as ts
from skicarve.analyses.turn_result import CONVERGED, RADIUS_NOT_CONVERGED


class FoldModel:
    """g(r) = r_model(r) - r = -0.01 (r - 6.5) on the branch r >= 7.0 (the ski carves tighter
    than loaded), no equilibrium on (6.5, 7.0) (the branch folds), and a second branch
    below 6.5 where the ski carves wider (g = 0.6 (7.2 - r) > 0): the pattern of the carving diagram's
    cell at 145 deg, 10.9 m/s on "hard" (its equilibria fail just below r = 7.013 m)."""

    def __init__(self, fold=7.0):
        self.fold, self.calls = fold, 0

    def r_min(self):
        return 3.0

    def __call__(self, r):
        self.calls += 1
        if r >= self.fold:
            return r - 0.01 * (r - 6.5), SimpleNamespace(message="ok")
        if r <= 6.5:
            return r + 0.6 * (7.2 - r), SimpleNamespace(message="ok")
        return None, SimpleNamespace(message="damped Newton stalled")


def test_search_stops_at_a_fold_with_the_far_branch_seen(monkeypatch):
    model = FoldModel()
    found = ts._secant_root(model, 6.0, 1e-6, 100)
    assert found.status == RADIUS_NOT_CONVERGED and found.radius is None
    assert "just below it" in found.message and "lies beyond the failures" in found.message
    # it ends the second time it fails within FOLD_GAP of the fold; without the rule it
    # returns to the gap until max_iter, with the same outcome
    monkeypatch.setattr(ts, "FOLD_GAP", -1.0)
    runs = {}
    for max_iter in (20, 100):
        without = FoldModel()
        out = ts._secant_root(without, 6.0, 1e-6, max_iter)
        assert out.status == RADIUS_NOT_CONVERGED and out.radius is None
        assert out.message.startswith(f"no convergence of the turn radius in {max_iter} iterations")
        runs[max_iter] = without.calls
    # without the rule the search runs until max_iter (more trials the more it may take);
    # the rule ends it before
    assert runs[20] < runs[100] and model.calls < runs[100]


def test_search_without_the_far_branch_says_no_turn():
    class NoFarBranch(FoldModel):
        def __call__(self, r):
            rm, eq = super().__call__(r)
            return (None, SimpleNamespace(message="stalled")) if r < self.fold else (rm, eq)

    found = ts._secant_root(NoFarBranch(), 8.0, 1e-6, 40)
    assert found.status == ts._NO_TURN
    assert "carves tighter than the assumed radius" in found.message


@pytest.mark.parametrize("gap", [ts.FOLD_GAP, -1.0])
def test_fold_rule_leaves_a_root_above_the_fold_alone(gap, monkeypatch):
    """A root on the branch (g changes sign at 7.5 above the fold at 7.0) converges the same
    with the fold rule on or off."""
    monkeypatch.setattr(ts, "FOLD_GAP", gap)

    def model(r):
        model.calls += 1
        if r < 7.0:
            return None, SimpleNamespace(message="stalled")
        return r - 0.3 * (r - 7.5), SimpleNamespace(message="ok")

    model.calls = 0
    model.r_min = lambda: 3.0
    found = ts._secant_root(model, 9.0, 1e-9, 40)
    assert found.status == CONVERGED and abs(found.radius - 7.5) < 1e-8


# ------------------------------------------------------------------ the line memory
def _turn_alone(ski, beta, backend):
    return sc.carved_turn(ski, mass=80, speed=9, slope_deg=20, traverse_deg=beta, backend=backend)


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_a_sweep_from_the_line_memory_meets_the_radius_tolerance(backend):
    """Each turn of a sweep (its radius search started from the line's earlier equilibria)
    is a root of r_model(r) = r to the search's tolerance, checked by an equilibrium
    solved afresh at the turn's loads, and agrees with the same turn solved alone to
    within the tolerance band of the root (|g| <= rtol r on either side, |g'| >= 0.5)."""
    if backend == "numba":
        pytest.importorskip("numba")
    A = sc.builtin_ski("A")
    betas = [30.0, 60.0, 65.0, 70.0, 120.0]
    sweep = sc.turn_sweep(A, mass=80, speed=9, slope_deg=20, traverse_deg=betas, backend=backend)
    assert [t.traverse_deg for t in sweep.turns] == betas
    for t in sweep.turns:
        assert t.converged
        fresh = sc.equilibrium(
            A, sc.LinearSnow(), Fz=t.total_force, edging_angle_deg=t.edging_angle_deg, backend=backend
        )
        assert abs(fresh.turn_radius - t.radius) <= 1.0e-6 * t.radius
        # the final equilibrium is solved to the full tolerance (not a loose trial's)
        assert abs(t.equilibrium.turn_radius - fresh.turn_radius) <= 1e-9 * t.radius
        alone = _turn_alone(A, t.traverse_deg, backend)
        assert abs(alone.radius - t.radius) <= 2 * 1e-6 / 0.5 * t.radius
    # fewer trials than turns solved one by one from the previous turn
    assert sum(t.iterations for t in sweep.turns[1:]) < 3 * (len(betas) - 1)


def test_a_lent_memory_serves_one_carved_turn_of_its_block():
    """turn_line lends its LineMemory to the public carved_turn (``turn_memory.lent``): the
    turn's search adds its trials to it, a second carved_turn in the same block and one
    after the block start without it, and the block leaves no memory behind."""
    from skicarve.analyses.sweep import turn_line

    A = sc.builtin_ski("A")
    mem = tm.LineMemory()
    with tm.lent(mem):
        first = _turn_alone(A, 90.0, "numba")
        n = len(mem.samples)
        _turn_alone(A, 100.0, "numba")  # (took no memory: adds nothing)
    assert first.converged and n >= 1 and len(mem.samples) == n
    assert tm.take_lent() is None
    line = tm.LineMemory()
    turns = [t for _, t in turn_line(A, None, along="traverse_deg", values=[90.0, 100.0], fixed={
        "mass": 80.0, "speed": 9.0, "slope_deg": 20.0}, memory=line)]  # fmt: skip
    assert len(line.samples) > n and abs(turns[0].radius - first.radius) <= 4e-6 * first.radius


def test_the_line_memory_forgets_on_another_key():
    mem = tm.LineMemory()
    snow = sc.LinearSnow()
    samples = mem.bind((800.0, 0.0, "mesh", snow, "numba"))
    samples.append((0.5, 10.0, None))
    assert mem.bind((800.0, 0.0, "mesh", sc.LinearSnow(), "numba")) is samples  # equal snow
    assert mem.bind((800.0, 0.1, "mesh", snow, "numba")) == []  # another angulation
    assert mem.samples == [] and mem.bind((800.0, 0.1, "mesh", snow, "numba")) is mem.samples


class _CurveModel:
    """r_model(φ) = 14 cos φ − 2 sin²φ on the loads of r ↦ φ(r) = atan(a / r − b): a
    known function and a known root, sampled at a few φ (as a line's earlier turns)."""

    def __init__(self, phis, a=10.7, b=0.3):
        self.a, self.b, self.calls = a, b, 0
        self.solved = [(p, self.rm(p), None) for p in phis]

    def rm(self, phi):
        return 14.0 * math.cos(phi) - 2.0 * math.sin(phi) ** 2

    def phi(self, r):
        return math.atan(self.a / r - self.b)

    def r_min(self):
        return 1.0

    def __call__(self, r):
        self.calls += 1
        p = self.phi(r)
        self.solved.append((p, self.rm(p), None))
        return self.rm(p), SimpleNamespace(message="ok")


def test_memory_search_finds_the_root_of_the_sampled_function():
    model = _CurveModel([0.55, 0.6, 0.62])
    lo, hi = 5.0, 20.0  # the root by bisection
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if model.rm(model.phi(mid)) > mid else (lo, mid)
    root = 0.5 * (lo + hi)
    assert 10.0 < root < 12.0
    found = tm.memory_search(model, 12.0, 1e-9)
    assert found is not None and abs(found[0] - root) <= 2e-9 * root
    assert model.calls <= 4
    # too few samples: no prediction, the caller's searches take over
    assert tm.memory_search(_CurveModel([0.6]), 12.0, 1e-9) is None
