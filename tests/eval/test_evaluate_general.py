"""The general harness on a few real solves: splits, the never-refuse path counted as the default start, and
rates that add up."""

from __future__ import annotations

import pytest

from eval.evaluate.general import evaluate_general, format_general, general_eval_tasks
from training.pretrained import general_provider, learned_provider


def test_splits_hold_what_they_say():
    tasks = general_eval_tasks(1, 7)
    groups = {s: sorted({g for split, g, _ in tasks if split == s}) for s in ("structures", "new_structures")}
    assert groups["new_structures"] == ["foot_wall", "table_both", "wall_pick"]
    assert "foot_wall" not in groups["structures"] and len(groups["structures"]) == 7
    assert sum(split == "families_held_out" for split, _, _ in tasks) == 6


def test_a_small_run_counts_the_unserved_tasks_as_default_starts():
    methods = {"random": None, "learned": learned_provider(general=False), "general": general_provider()}
    summary = evaluate_general(methods, n_per=1, splits=["new_structures"], reference_starts=0, progress=False)
    block = summary["splits"]["new_structures"]
    assert block["random"]["iteration_speedup"] == 1.0 and block["general"]["default_rate"] < 1.0
    rec = {(r["group"], r["method"]): r for r in summary["records"]}
    assert rec[("foot_wall", "learned")]["unavailable"]  # no family has one foot and a hand: never refused
    assert rec[("foot_wall", "learned")]["iterations"] == rec[("foot_wall", "random")]["iterations"]
    assert not rec[("foot_wall", "general")]["unavailable"]
    for s in block.values():
        assert 0.0 <= s["best_rate"] <= s["success_rate"] <= 1.0
    assert "| general |" in format_general(summary)


def test_the_speedup_interval_is_a_paired_bootstrap_of_the_ratio_of_medians():
    from eval.evaluate.general import speedup_interval

    constant = [{"task": t, "method": m, "iterations": it} for t in range(20) for m, it in (("random", 60), ("g", 12))]
    assert speedup_interval(constant, "g") == [5.0, 5.0]  # every resample: 60 / 12
    # paired: the method takes a fifth of random's iterations on every task, whatever the task's own scale
    paired = [
        {"task": t, "method": m, "iterations": it}
        for t in range(40)
        for m, it in (("random", 10 * (t + 1)), ("g", 2 * (t + 1)))
    ]
    lo, hi = speedup_interval(paired, "g")
    assert lo == pytest.approx(5.0) and hi == pytest.approx(5.0)
    noisy = [
        {"task": t, "method": m, "iterations": it}
        for t in range(40)
        for m, it in (("random", 60), ("g", 10 if t % 2 else 14))
    ]
    lo, hi = speedup_interval(noisy, "g")
    assert 60 / 14 <= lo < 60 / 12 < hi <= 60 / 10
    assert speedup_interval(noisy, "g", base="g") == [1.0, 1.0]
    assert all(v != v for v in speedup_interval(noisy, "absent"))  # no common task: NaN
