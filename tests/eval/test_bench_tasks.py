"""`mol-env bench tasks`: one task per structure end to end, its JSON rows and its bad input (no timing asserted)."""

from __future__ import annotations

import json

from solvers.tasks.general import split_structures
from tests.eval.cli_run import assert_one_line_error, run_cli


def test_bench_tasks_json(tmp_path):
    out = tmp_path / "tasks.json"
    res = run_cli("bench", "tasks", "--per-structure", "1", "--starts", "2", "--speed-tasks", "5", "--json", str(out))
    assert res.returncode == 0, res.stderr
    doc = json.loads(out.read_text())
    assert [r["structure"] for r in doc["rows"]] == split_structures("train")
    assert all(r["solved_first_start"] <= r["solved_any_start"] <= r["tasks"] == 1 for r in doc["rows"])
    assert doc["summary"]["tasks"] == 23 and doc["summary"]["solved_any_start"] >= 20 / 23
    assert doc["summary"]["speed"]["tasks"] == 5 and "tasks/s" in res.stdout


def test_bench_tasks_bad_split_exits_2(tmp_path):
    res = run_cli("bench", "tasks", "--split", "test")
    assert assert_one_line_error(res) == "error: --split must be train or held_out, got 'test'"
