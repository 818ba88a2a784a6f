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


def test_bench_wall_times_the_public_call_and_its_parts():
    """The wall time is measured around `problem.solve`: it is at least IPOPT's own time, and plan + stages +
    assembly add up to it; the floor (the optimum from itself) takes no iteration."""
    from eval.bench.wall import METHODS, bench_wall, format_wall_table

    out = bench_wall(n_tasks=2, ranges=("default",), families=["standing"], progress=False)
    json.dumps(out, allow_nan=False)  # strict JSON
    records = out["records"]
    assert sorted({r["method"] for r in records}) == sorted(METHODS) and len(records) == 2 * len(METHODS)
    for r in records:
        assert r["wall_s"] >= r["ipopt_s"] > 0 and r["success"]
        assert abs(r["plan_s"] + r["stages_s"] + r["assemble_s"] - r["wall_s"]) < 1e-12
        assert r["plan_s"] > 0 and r["stages_s"] > r["ipopt_s"] * 0.5
    assert all(r["iterations"] == 0 for r in records if r["method"] == "floor")
    learned = [r for r in records if r["method"] == "learned"]
    assert all(r["predict_s"] > 0 and r["select_s"] > 0 for r in learned)
    assert all(r["predict_s"] == 0 for r in records if r["method"] == "random")
    rows = {row["method"]: row for row in out["summary"]}
    assert rows["warm_2cm"]["best_rate"] is None and rows["learned"]["best_rate"] > 0
    assert "floor" in format_wall_table(out["summary"])


def test_bench_wall_interleaves_the_warm_linear_solvers_and_names_them():
    """Two warm linear solvers: every task timed on both problems, every summary row per solver; the warm
    instance of each problem ran its own solver (the stage's `linear_solver`), and both reach the same optima."""
    from eval.bench.wall import METHODS, bench_wall

    out = bench_wall(
        n_tasks=2, ranges=("default",), families=["standing"], progress=False, linear_solvers=("mumps", "ldl")
    )
    records = out["records"]
    assert len(records) == 2 * 2 * len(METHODS)
    assert {(r["linear_solver"], r["method"]) for r in records} == {(s, m) for s in ("mumps", "ldl") for m in METHODS}
    rows = {(r["linear_solver"], r["method"]): r for r in out["summary"]}
    assert len(rows) == 2 * len(METHODS) and all(r["success_rate"] == 1.0 for r in rows.values())
    for i in range(2):
        obj = {r["linear_solver"]: r["objective"] for r in records if r["task"] == i and r["method"] == "learned"}
        assert abs(obj["mumps"] - obj["ldl"]) < 1e-6


def test_bench_wall_refuses_an_unknown_linear_solver():
    res = run("bench", "wall", "--n-tasks", "1", "--linear-solvers", "mumps,ma57")
    assert res.returncode == 2 and "--linear-solvers" in res.stderr and len(res.stderr.strip().splitlines()) == 1


def test_bench_warm_reports_the_wall_time_of_the_call(tmp_path):
    out = tmp_path / "warm.json"
    res = run("bench", "warm", "--trials", "2", "--task", "standing", "--json", str(out))
    assert res.returncode == 0, res.stderr
    for row in json.loads(out.read_text())["rows"]:
        assert row["median_wall_ms"] >= row["median_ms"] > 0  # the call's wall time ≥ the solver calls' own


def test_call_parts_works_out_the_limbs_a_caller_reads_after_the_call():
    """`call_parts` times the first read of a solved `Solution`'s limbs (`limbs_s`): after it they are there."""
    from eval.timed_call import call_parts, timed_solve
    from solvers import PostureProblem, canonical_task, coman

    problem = PostureProblem(coman(), canonical_task("standing"), "III")
    sol, wall = timed_solve(problem, seed=0)
    assert not sol.limbs.assembled
    parts = call_parts(sol, wall)
    assert sol.limbs.assembled and parts["limbs_s"] > 0 and parts["wall_s"] == wall
