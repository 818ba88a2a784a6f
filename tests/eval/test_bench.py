"""`mol-env bench warm` and `bench solve` run end to end on one task and write their JSON (no timing asserted)."""

from __future__ import annotations

import json
import subprocess
import sys


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "eval.cli", *args], capture_output=True, text=True, timeout=120)


def test_bench_warm_json(tmp_path):
    out = tmp_path / "warm.json"
    res = run("bench", "warm", "--trials", "2", "--task", "quadruped_sym", "--json", str(out))
    assert res.returncode == 0, res.stderr
    rows = json.loads(out.read_text())["rows"]
    assert {(r["scenario"], r["init"]) for r in rows} == {
        (s, i) for s in ("same", "+2 cm", "+5 cm") for i in ("multipliers", "primal")
    }
    same = next(r for r in rows if r["scenario"] == "same" and r["init"] == "multipliers")
    assert same["n"] == 2 and same["median_iterations"] == 0 and same["success_rate"] == 1.0


def test_bench_solve_keeps_its_columns(tmp_path):
    out = tmp_path / "solve.json"
    res = run("bench", "solve", "--trials", "2", "--task", "standing", "--json", str(out))
    assert res.returncode == 0, res.stderr
    assert res.stdout.split("\n")[0].split() == [
        "task",
        "var",
        "median",
        "ms",
        "p90",
        "ms",
        "iters",
        "success",
        "same",
        "opt",
        "max",
        "std",
    ]
    row = json.loads(out.read_text())["tasks"][0]
    assert row["ipopt_median_ms"] > 0 and row["median_iterations"] > 0


def test_warm_summary_without_any_reference_solve() -> None:
    """No random start succeeded: the rows say n = 0 and NaN instead of raising (np.percentile of nothing)."""
    from eval.bench.solve import WarmBench, format_warm_table

    runs = {(s, i): [] for s in ("same", "+2 cm") for i in ("multipliers", "primal")}
    rows = WarmBench("standing", "II", 3, 0, runs).summary()
    assert [r["n"] for r in rows] == [0, 0, 0, 0]
    assert all(r["median_iterations"] != r["median_iterations"] for r in rows)  # NaN
    assert "standing" in format_warm_table(rows)
