"""eval.bench.general_models: the paired comparison of two models and the averaged ensemble."""

from __future__ import annotations

import numpy as np
import pytest

from eval.bench.general_models import AveragedNets, paired


def _records(method: str, its: list[int]) -> list[dict]:
    return [{"method": method, "task": j, "iterations": n} for j, n in enumerate(its)]


def test_paired_counts_the_tasks_each_model_wins():
    recs = _records("new", [10, 12, 30, 8]) + _records("old", [14, 12, 20, 9]) + _records("other", [1, 1, 1, 1])
    p = paired(recs, "new", "old")
    assert (p["fewer"], p["equal"], p["more"]) == (2, 1, 1)
    assert p["mean"] == pytest.approx(15.0) and p["base_mean"] == pytest.approx(13.75)
    assert p["median"] == pytest.approx(11.0) and p["base_median"] == pytest.approx(13.0)
    lo, hi = p["base_over_method_ci95"]
    assert lo <= 13.0 / 11.0 <= hi


class _Fixed:
    def __init__(self, value: float, trained: bool) -> None:
        self.value, self.trained = value, trained

    def predict(self, enc: np.ndarray) -> tuple[np.ndarray, ...]:
        n = len(enc)
        full = np.full((n, 2), self.value)
        return full, full, full, np.array([self.trained, False]), np.array([False, self.trained])


def test_the_ensemble_averages_its_members_and_is_trained_where_any_is():
    x, lam_x, lam_g, tx, tg = AveragedNets([_Fixed(1.0, True), _Fixed(3.0, False)]).predict(np.zeros((4, 56)))
    np.testing.assert_allclose(x, 2.0)
    np.testing.assert_allclose(lam_g, 2.0)
    np.testing.assert_allclose(lam_x, 2.0)
    assert tx.tolist() == [True, False] and tg.tolist() == [False, True]
