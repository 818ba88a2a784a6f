"""eval.bench.compare_models at N = 2: the row it reports for one task and variant."""

from __future__ import annotations

from eval.bench.compare_models import run, table


def test_one_task_two_starts() -> None:
    result = run(2, ["II"], ["single_support"], 1e-5)
    (row,) = result["rows"]
    assert (row["task"], row["variant"]) == ("single_support", "II")
    for m in ("vector", "joint"):
        assert row[m]["success"] == 1.0 and len(row[m]["trial_objectives"]) == 2
        assert row[m]["time_ms_median"] > 0 and row[m]["iterations_median"] >= 1
    assert abs(row["best_diff"]) < 1e-5
    assert "| single_support | II | 100% / 100% |" in table(result)
