"""The radius search's ends (analyses/turn_search.py) on model functions with known
answers: a fold of the solution branch, with and without a g > 0 seen beyond it."""

from types import SimpleNamespace

import pytest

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
    without = FoldModel()
    assert ts._secant_root(without, 6.0, 1e-6, 100).status == RADIUS_NOT_CONVERGED
    assert model.calls < 60 and without.calls == 101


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
