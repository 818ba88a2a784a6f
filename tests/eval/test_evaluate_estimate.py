"""`mol-env evaluate` says how big the run is (solves, minutes) before its first solve (issue 14), then shows a
progress bar; --quiet hides both."""

from __future__ import annotations

from tests.eval.cli_run import run_cli

ARGS = ["evaluate", "--n-tasks", "1", "--family", "standing", "--ranges", "default", "--reference-starts", "2",
        "--verify", "0", "--no-rl", "--backend", "serial"]  # fmt: skip


def test_evaluate_prints_its_estimate_then_a_progress_bar():
    res = run_cli(*ARGS)
    assert res.returncode == 0, res.stderr
    first = res.stderr.strip().splitlines()[0]
    assert first.startswith("estimate: 5 solves, about"), res.stderr  # random, learned, knn + 2 reference starts
    assert "solve_many" in res.stderr
    quiet = run_cli(*ARGS, "--quiet")
    assert quiet.returncode == 0 and "estimate" not in quiet.stderr
