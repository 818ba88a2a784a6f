"""What a user's program waits for: the wall time of the public `problem.solve(...)` call, per kind of start.

    rows = bench_wall(n_tasks=20, ranges=("default", "held_out"), seed=11)   # per (ranges, method) summaries

Per range setting and task family, `n_tasks` fresh tasks (`TaskSampler(family, ranges)`, seeded by
[seed, family index, i]); per task, one variant III problem of its family (built once, outside the timing) and,
in an order that rotates from task to task, one timed call per method:

* "random": `init="random"` (seed 10_000·j), the paper's start;
* "learned", "knn": the shipped network's and memory's starts (their loading, once per process, is not timed);
* "warm_2cm": the task's learned solution warm-starts a neighbour with one target moved 2 cm
  (`eval.bench.solve.moved_task`), the way a planner re-plans the next posture of a motion;
* "floor": the learned solution re-solved on its own task from itself, with its multipliers: IPOPT's warm path
  at its optimum (0 iterations), the least a call on this path can cost.

With `linear_solvers` ("auto", "ldl", "mumps": `PostureProblem(warm_linear_solver=...)`) of more than one, each
task is timed on one problem per linear solver, in an order that rotates from task to task, and every summary
row names its `linear_solver`: the before/after of the warm instances' linear solver in one process.

Each record has the call's wall time (`time.perf_counter` around it), IPOPT's own time, iterations and success,
and the breakdown of `Solution.timings`: plan (the starts: the provider's prediction and the merit selection),
stages (the IPOPT runs with the Python around them) and assembly (the rest of the call: building the
`Solution`). The summary gives medians and p90s, and the success and best-optimum rates, the best being the
lowest objective any method reached on the task (`BEST_TOL`).
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from tqdm import tqdm

from eval.bench.solve import moved_task
from eval.evaluate.run import BEST_TOL, SEED_STRIDE
from eval.timed_call import call_parts, timed_solve
from solvers.errors import MolEnvError
from solvers.problem import PostureProblem
from solvers.robots.model import RobotModel, coman
from solvers.solution import Solution
from solvers.tasks.sampling import RANGE_SETTINGS, TaskSampler, family_names

WALL_SCHEMA = "mol_env.bench_wall/1"
METHODS = ("random", "learned", "knn", "warm_2cm", "floor")
BEST_FROM = ("random", "learned", "knn")  # the methods whose optima set a task's best (not the re-solves)
NEIGHBOUR_M = 0.02  # [m] how far "warm_2cm" moves one target


def _record(sol: Solution, wall_s: float) -> dict[str, Any]:
    return {
        "ipopt_s": sol.ipopt_time_s,
        "iterations": sol.iterations,
        "success": bool(sol.success),
        "objective": float(sol.objective),
        "start": sol.start,
        "linear_solver_ran": sol.stages[-1].get("linear_solver") if sol.stages else None,
        **call_parts(sol, wall_s),
    }


def _task_records(
    problem: PostureProblem, task: Any, seed: int, rng: np.random.Generator, order: Sequence[str]
) -> dict[str, dict[str, Any]]:
    """One timed call per method on `task`, methods in `order` ("warm_2cm" and "floor" after "learned")."""
    out: dict[str, dict[str, Any]] = {}
    learned: Solution | None = None
    neighbour = moved_task(task, NEIGHBOUR_M, rng)
    for method in order:
        if method in ("random", "learned", "knn"):
            sol, wall = timed_solve(problem, task=task, init=method, seed=seed)
            if method == "learned":
                learned = sol
        else:
            assert learned is not None, "warm_2cm and floor start from the learned solution"
            target = neighbour if method == "warm_2cm" else task
            sol, wall = timed_solve(problem, task=target, init=learned)
        out[method] = _record(sol, wall)
    return out


def _order(j: int) -> list[str]:
    """The methods' order for task j: the three predicted/random starts rotate; the two starts from the learned
    solution follow it."""
    first = ["random", "learned", "knn"]
    first = first[j % 3 :] + first[: j % 3]
    at = first.index("learned") + 1
    return [*first[:at], "warm_2cm", "floor", *first[at:]]


def bench_wall(
    n_tasks: int = 20,
    ranges: Sequence[str] = ("default", "held_out"),
    seed: int = 11,
    families: Sequence[str] | None = None,
    robot: RobotModel | None = None,
    progress: bool = True,
    linear_solvers: Sequence[str] = ("auto",),
) -> dict[str, Any]:
    """Records and summaries (module docstring) for `n_tasks` tasks per family and range setting, per warm
    linear solver of `linear_solvers`."""
    robot = robot or coman()
    fams = list(families) if families is not None else family_names()
    if n_tasks < 1 or any(r not in RANGE_SETTINGS for r in ranges) or any(f not in family_names() for f in fams):
        raise MolEnvError(f"n_tasks >= 1, ranges among {list(RANGE_SETTINGS)}, families among {family_names()}")
    records: list[dict[str, Any]] = []
    j = 0
    bar = tqdm(total=n_tasks * len(fams) * len(ranges), desc="bench wall", disable=not progress, leave=False)
    for rs in ranges:
        for f in fams:
            sampler = TaskSampler(f, rs, robot)  # type: ignore[arg-type]
            tasks = [sampler.sample(np.random.default_rng([seed, family_names().index(f), i])) for i in range(n_tasks)]
            problems = {ls: _warm_problem(robot, tasks[0], ls) for ls in linear_solvers}
            for i, task in enumerate(tasks):
                for k in range(len(linear_solvers)):
                    ls = linear_solvers[(j + k) % len(linear_solvers)]
                    rng = np.random.default_rng([seed, family_names().index(f), i, 1])
                    per = _task_records(problems[ls], task, SEED_STRIDE * j, rng, _order(j))
                    best = min(
                        (r["objective"] for m, r in per.items() if r["success"] and m in BEST_FROM), default=np.inf
                    )
                    for m, r in per.items():
                        r["best"] = bool(r["success"] and m != "warm_2cm" and r["objective"] <= best + BEST_TOL)
                        records.append({"ranges": rs, "family": f, "task": i, "method": m, "linear_solver": ls, **r})
                j += 1
                bar.update()
    bar.close()
    return {"schema": WALL_SCHEMA, "n_tasks": n_tasks, "seed": seed, "summary": summarise(records), "records": records}


def _warm_problem(robot: RobotModel, task: Any, linear_solver: str) -> PostureProblem:
    """A variant III problem of `task`'s structure with its providers loaded and its warm instances built by one
    untimed learned and knn solve each."""
    problem = PostureProblem(robot, task, "III", warm_linear_solver=linear_solver)
    problem.solve(init="learned", seed=0)
    problem.solve(init="knn", seed=0)
    return problem


def bench_batch(
    n_tasks: int = 100, families: Sequence[str] | None = None, seed: int = 12, robot: RobotModel | None = None
) -> list[dict[str, Any]]:
    """Per family, the per-task wall time of `problem.solve_batch(tasks, init="learned")` (one batched network
    call) against `n_tasks` single `solve(init="learned")` calls on the same tasks and seeds, the two passes in
    alternating order from family to family."""
    robot = robot or coman()
    rows = []
    for k, f in enumerate(families or family_names()):
        sampler = TaskSampler(f, "default", robot)
        tasks = [sampler.sample(np.random.default_rng([seed, family_names().index(f), i])) for i in range(n_tasks)]
        seeds = [SEED_STRIDE * i for i in range(n_tasks)]
        problem = PostureProblem(robot, tasks[0], "III")
        problem.solve(init="learned", seed=0)  # loading, the warm instance and a first batched call: untimed
        problem.solve_batch(tasks[:2], init="learned", seeds=seeds[:2])
        walls: dict[str, float] = {}
        sols: dict[str, list[Solution]] = {}
        for how in ("batch", "single") if k % 2 == 0 else ("single", "batch"):
            t0 = time.perf_counter()
            if how == "batch":
                sols[how] = problem.solve_batch(tasks, init="learned", seeds=seeds)
            else:
                sols[how] = [problem.solve(task=t, init="learned", seed=s) for t, s in zip(tasks, seeds, strict=True)]
            walls[how] = (time.perf_counter() - t0) / n_tasks
        rows.append(
            {
                "family": f,
                "n": n_tasks,
                "batch_ms_per_task": walls["batch"] * 1e3,
                "single_ms_per_task": walls["single"] * 1e3,
                "batch_predict_ms": float(np.median([s.timings["predict_s"] for s in sols["batch"]]) * 1e3),
                "single_predict_ms": float(np.median([s.timings["predict_s"] for s in sols["single"]]) * 1e3),
                "batch_success_rate": float(np.mean([s.success for s in sols["batch"]])),
                "same_iterations": float(
                    np.mean([a.iterations == b.iterations for a, b in zip(sols["batch"], sols["single"], strict=True)])
                ),
            }
        )
    return rows


def summarise(records: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per (ranges, method, linear solver): medians and p90s [ms] of wall and IPOPT time, the breakdown,
    iterations, rates."""
    rows = []
    for rs, m, ls in itertools.product(
        dict.fromkeys(r["ranges"] for r in records), METHODS, dict.fromkeys(r.get("linear_solver") for r in records)
    ):
        rr = [r for r in records if r["ranges"] == rs and r["method"] == m and r.get("linear_solver") == ls]
        if rr:

            def med(key: str, rr: list[dict[str, Any]] = rr) -> float:
                return float(np.nanmedian([r[key] for r in rr]) * 1e3)

            wall = np.array([r["wall_s"] for r in rr]) * 1e3
            rows.append(
                {
                    "ranges": rs,
                    "method": m,
                    "linear_solver": ls,
                    "n": len(rr),
                    "median_wall_ms": float(np.median(wall)),
                    "p90_wall_ms": float(np.percentile(wall, 90)),
                    "median_ipopt_ms": med("ipopt_s"),
                    "p90_ipopt_ms": float(np.nanpercentile([r["ipopt_s"] for r in rr], 90) * 1e3),
                    "median_plan_ms": med("plan_s"),
                    "median_predict_ms": med("predict_s"),
                    "median_select_ms": med("select_s"),
                    "median_stages_ms": med("stages_s"),
                    "median_assemble_ms": med("assemble_s"),
                    "median_limbs_ms": med("limbs_s"),
                    "median_iterations": float(np.median([r["iterations"] for r in rr])),
                    "success_rate": float(np.mean([r["success"] for r in rr])),
                    "best_rate": float(np.mean([r["best"] for r in rr])) if m != "warm_2cm" else None,
                }
            )
    return rows


def format_wall_table(rows: Sequence[dict[str, Any]]) -> str:
    head = (
        f"{'ranges':9s} {'method':9s} {'linear':6s} {'n':>4s} {'wall ms':>8s} {'p90':>6s} {'ipopt':>6s} {'plan':>5s} "
        f"{'stages':>6s} {'asm':>5s} {'limbs':>5s} {'iters':>5s} {'success':>7s} {'best':>5s}"
    )
    lines = [head, "-" * len(head)]
    for r in rows:
        best = "" if r["best_rate"] is None else f"{r['best_rate']:.0%}"
        lines.append(
            f"{r['ranges']:9s} {r['method']:9s} {r.get('linear_solver') or '':6s} {r['n']:4d} "
            f"{r['median_wall_ms']:8.2f} {r['p90_wall_ms']:6.1f} "
            f"{r['median_ipopt_ms']:6.2f} {r['median_plan_ms']:5.2f} {r['median_stages_ms']:6.2f} "
            f"{r['median_assemble_ms']:5.2f} {r['median_limbs_ms']:5.2f} {r['median_iterations']:5.1f} "
            f"{r['success_rate']:7.0%} {best:>5s}"
        )
    return "\n".join(lines)
