"""The paper's studies (eval.study): Table I sizes and the convergence summary at small N."""

from __future__ import annotations

import pytest

from eval.study.convergence import STUDY_SCHEMA, convergence_jobs, distinct_objectives, run_convergence
from eval.study.sizes import PAPER_TABLE_I, table_i
from solvers import MolEnvError
from tests.eval.cli_run import assert_one_line_error, run_cli


def test_table_i_next_to_the_paper() -> None:
    rows = {(r["model"], r["variant"]): r for r in table_i()}
    assert set(rows) == {(m, v) for m, vs in PAPER_TABLE_I.items() for v in vs}
    for (model, variant), r in rows.items():
        extra = 3 if model == "vector" else (8 if "w/o" not in variant else 0)
        assert r["N"] == r["paper_N"] + extra, (model, variant, r)  # vector: e3; joint: 3-D moments, not τ
    assert rows[("joint", "I")]["N"] == rows[("joint", "II")]["N"]  # joint limits are bounds


def test_convergence_summary_finds_unique_and_tied_postures() -> None:
    summary = run_convergence(
        ["quadruped_sym", "standing"],
        models=("vector", "joint"),
        variants=("II",),
        trials=3,
        backend="serial",
        progress=False,
    )
    assert summary["schema"] == STUDY_SCHEMA
    runs = {(r["model"], r["variant"]): r["tasks"] for r in summary["runs"]}
    keys = {
        "trials",
        "success_rate",
        "best_rate",
        "unique",
        "max_std",
        "median_time_s",
        "p90_time_s",
        "median_iterations",
    }
    for tasks in runs.values():
        for row in tasks.values():
            assert keys <= set(row) and row["trials"] == 3
    vector = runs[("vector", "II")]
    assert vector["quadruped_sym"]["unique"] and vector["quadruped_sym"]["max_std"] < 1e-3
    assert not vector["standing"]["unique"]  # free arms tie several postures (README, "Findings")
    assert set(summary["ratios"]["II"]) == {"quadruped_sym", "standing"}


def test_bad_study_input() -> None:
    with pytest.raises(MolEnvError, match="trials"):
        convergence_jobs(["standing"], ["vector"], ["II"], 0)
    line = assert_one_line_error(run_cli("study", "convergence", "--trials", "1", "--model", "quaternion"))
    assert line == "error: --model must be vector or joint, got ['quaternion']"


def test_distinct_objectives_do_not_chain() -> None:
    assert distinct_objectives([]) == 0 and distinct_objectives([-0.45]) == 1
    assert distinct_objectives([-0.45, -0.45 + 4e-6, -0.3, -0.3]) == 2
    spread = [-0.45 + k * 6e-6 for k in range(10)]  # neighbours 6e-6 apart, 5.4e-5 end to end
    assert distinct_objectives(spread) == 5
