"""The evaluation summary against a tiny run whose answer is known: two tasks, the random start and an oracle
start (each task's own optimum with its multipliers), every number recomputed here from direct solves.

The evaluation's documented seeds (eval.evaluate): task j (round-robin over the families, task i of family f
drawn from default_rng([seed, f's index, i])) is solved from the random start of seed 10 000·j, and its
reference starts from seeds 10 000·j + k. So `PostureProblem(...).solve(seed=10_000 * j)` must give the random
method's record, and the best known objective is the least of those solves.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from eval.evaluate.run import BEST_TOL, EVALUATE_SCHEMA, evaluate_methods, evaluation_tasks, format_evaluation
from solvers import PostureProblem, coman
from solvers.starts import InitialGuess

FAMILIES = ("standing", "quadruped_sym")
SEED = 11


class OptimumStart:
    """Proposes each task's own variant-III optimum (seed 0) with its multipliers: a start already at a solution."""

    def guesses(self, problem, task):
        sol = PostureProblem(coman(), task, "III").solve(seed=0)
        assert sol.success, sol.status
        return [InitialGuess(sol.x, sol.lam_g, sol.lam_x, source="optimum")]


@pytest.fixture(scope="module")
def run() -> dict:
    summary = evaluate_methods(
        {"random": None, "optimum": OptimumStart()},
        n_tasks=2,
        seed=SEED,
        ranges=("default",),
        families=FAMILIES,
        reference_starts=1,
        verify=0,
        backend="serial",
        progress=False,
    )
    return json.loads(json.dumps(summary))  # what `mol-env evaluate --json` writes


def test_the_random_method_is_the_documented_solves(run: dict) -> None:
    tasks = evaluation_tasks(2, SEED, "default", FAMILIES)
    assert [(f, i) for f, i, _ in tasks] == [("standing", 0), ("quadruped_sym", 0)]
    direct = [PostureProblem(coman(), t, "III").solve(seed=10_000 * j) for j, (_, _, t) in enumerate(tasks)]
    refs = [PostureProblem(coman(), t, "III").solve(seed=10_000 * j + 1) for j, (_, _, t) in enumerate(tasks)]
    records = {r["id"]: r for r in run["records"]}
    for j, ((f, i, _), sol) in enumerate(zip(tasks, direct, strict=True)):
        rec = records[f"default/{f}/{i}/random"]
        assert rec["success"] == sol.success and rec["iterations"] == sol.iterations, j
        assert rec["objective"] == pytest.approx(sol.objective, abs=1e-9)
    random = run["methods"]["random"]
    assert random["tasks"] == 2 and random["success_rate"] == sum(s.success for s in direct) / 2
    assert random["median_iterations"] == np.median([s.iterations for s in direct])
    assert random["p90_iterations"] == pytest.approx(np.percentile([s.iterations for s in direct], 90))
    assert random["iteration_speedup"] == 1.0 and random["fallback_rate"] == 0.0 and random["errors"] == 0
    assert "default_rate" not in random and "median_predict_time_s" not in random
    for f in FAMILIES:
        assert run["methods"]["random"]["families"][f]["tasks"] == 1
    # the best known objective of each task: the least over the methods' and the reference start's solves
    optimum_obj = {r["id"].rsplit("/", 1)[0]: r["objective"] for r in run["records"] if r["method"] == "optimum"}
    for (f, i, _), sol, ref in zip(tasks, direct, refs, strict=True):
        key = f"default/{f}/{i}"
        candidates = [s.objective for s in (sol, ref) if s.success] + [optimum_obj[key]]
        assert run["best_known"][key] == pytest.approx(min(candidates), abs=1e-12)
    keys = [f"default/{f}/{i}" for f, i, _ in tasks]
    reached = sum(
        s.success and s.objective <= run["best_known"][k] + BEST_TOL for s, k in zip(direct, keys, strict=True)
    )
    assert random["best_rate"] == reached / 2


def test_the_optimum_start_converges_at_once_and_its_speedup_is_the_ratio_of_medians(run: dict) -> None:
    assert run["schema"] == EVALUATE_SCHEMA and run["n_tasks"] == 2 and run["families"] == list(FAMILIES)
    assert run["seed"] == SEED and run["reference_starts"] == 1 and run["variant"] == "III"
    opt, random = run["methods"]["optimum"], run["methods"]["random"]
    assert opt["success_rate"] == 1.0 and opt["best_rate"] == 1.0 and opt["fallback_rate"] == 0.0
    assert opt["default_rate"] == 0.0  # a start at the optimum always has the better merit
    its = [r["iterations"] for r in run["records"] if r["method"] == "optimum"]
    assert its == [0, 0]  # warm, at the solution: IPOPT stops before its first iteration
    assert opt["median_iterations"] == 0.0 and opt["p90_iterations"] == 0.0
    # the ratio of medians; against a zero median it is undefined: null in the JSON, "inf" in the table
    assert opt["iteration_speedup"] is None and random["median_iterations"] > 0
    row = next(line for line in format_evaluation(run).splitlines() if line.startswith("optimum"))
    assert row.split()[7] == "inf"  # the "it ×" column
    assert opt["time_speedup"] == pytest.approx(random["median_time_s"] / opt["median_time_s"])
    assert opt["median_predict_time_s"] > 0 and opt["p90_predict_time_s"] >= opt["median_predict_time_s"]
    assert run["ranges"]["default"]["methods"] == run["methods"]
