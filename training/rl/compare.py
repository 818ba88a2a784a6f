"""The RL baseline's starts against random ones, on fresh tasks of each family (a quick check, not the harness).

    summary = compare_starts({"random": "random", "rl": guesser}, ["standing"], n_tasks=20, variant="III")
    print(format_comparison(summary))

Each method solves the same tasks (drawn with `rng([COMPARE_SEED, seed, family index])`, never seen in
training) on one built `PostureProblem` per family; "random" is the paper's random start with seed
`seed + k` (also the fallback seed of predicted starts). Per family and overall, per method: success rate,
best rate (objective within 1e-6 + 1e-4·|best| of the best of all methods on that task), median and p90 IPOPT
iterations, median and p90 `ipopt_time_s` (IPOPT's time, `Solution.ipopt_time_s`, summed over stages and, for predicted
starts, over a failed attempt and its fallback) [s], and the number of random fallbacks.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from solvers.problem import PostureProblem
from solvers.robots.model import RobotModel, coman
from solvers.solution import Solution
from solvers.starts import GuessProvider
from solvers.tasks.sampling import TaskSampler
from solvers.tasks.task import Task
from training.rl.guesser import action_guess

COMPARE_SEED = 3_000_017
COMPARE_SCHEMA = "mol_env.rl_compare/1"


class ActionGuesser:
    """A `GuessProvider` from any `action_fn(task) -> action` (posture-only WarmStart-v0 actions), e.g. the
    zero action or a behaviour-cloning teacher, labelled `source`."""

    def __init__(self, action_fn: Callable[[Task], np.ndarray], source: str) -> None:
        self.action_fn, self.source = action_fn, source

    def guesses(self, problem: PostureProblem, task: Task) -> list[Any]:
        return [action_guess(problem, task, self.action_fn(task), self.source)]


def ipopt_time(sol: Solution) -> float:
    """`Solution.ipopt_time_s` of a solve [s]: summed over stages, or the guess total (attempt + fallback)."""
    if sol.guess is not None:
        t = sol.guess["total"]["ipopt_time_s"]
        return math.nan if t is None else float(t)
    return float(sum(st.get("ipopt_time_s", math.nan) for st in sol.stages))


def _stats(rows: list[dict[str, Any]]) -> dict[str, Any]:
    it = np.array([r["iterations"] for r in rows], dtype=float)
    t = np.array([r["ipopt_time_s"] for r in rows], dtype=float)
    return {
        "n": len(rows),
        "success_rate": float(np.mean([r["success"] for r in rows])),
        "best_rate": float(np.mean([r["best"] for r in rows])),
        "median_iterations": float(np.median(it)),
        "p90_iterations": float(np.percentile(it, 90)),
        "median_ipopt_time_s": float(np.nanmedian(t)),
        "p90_ipopt_time_s": float(np.nanpercentile(t, 90)),
        "fallbacks": int(sum(r["fallback"] for r in rows)),
    }


def compare_starts(
    methods: Mapping[str, str | GuessProvider],
    families: Sequence[str],
    n_tasks: int = 20,
    seed: int = 0,
    variant: str = "III",
    ranges: str = "default",
    robot: RobotModel | None = None,
) -> dict[str, Any]:
    """Solve `n_tasks` fresh tasks per family with each method ("random" or a provider); see the module
    docstring. Returns {"schema", "variant", "ranges", "n_tasks", "seed", "families": {family: {method:
    stats}}, "overall": {method: stats}}."""
    robot = robot or coman()
    per_family: dict[str, dict[str, Any]] = {}
    all_rows: dict[str, list[dict[str, Any]]] = {m: [] for m in methods}
    for i, fam in enumerate(families):
        sampler = TaskSampler(fam, ranges, robot)  # type: ignore[arg-type]
        problem = PostureProblem(robot, sampler.nominal, variant=variant)  # type: ignore[arg-type]
        rng = np.random.default_rng([COMPARE_SEED, seed, i])
        tasks = [sampler.sample(rng) for _ in range(n_tasks)]
        rows: dict[str, list[dict[str, Any]]] = {m: [] for m in methods}
        for k, task in enumerate(tasks):
            sols = {m: problem.solve(task=task, init=init, seed=seed + k) for m, init in methods.items()}
            ok = [s.objective for s in sols.values() if s.success]
            best = min(ok) if ok else math.inf
            for m, s in sols.items():
                rows[m].append(
                    {
                        "success": bool(s.success),
                        "best": bool(s.success and s.objective <= best + 1e-6 + 1e-4 * abs(best)),
                        "iterations": int(s.iterations),
                        "ipopt_time_s": ipopt_time(s),
                        "fallback": bool(s.guess is not None and s.guess.get("fallback")),
                    }
                )
        per_family[fam] = {m: _stats(r) for m, r in rows.items()}
        for m, r in rows.items():
            all_rows[m] += r
    return {
        "schema": COMPARE_SCHEMA,
        "variant": variant,
        "ranges": ranges,
        "n_tasks": n_tasks,
        "seed": seed,
        "families": per_family,
        "overall": {m: _stats(r) for m, r in all_rows.items()},
    }


def format_comparison(summary: dict[str, Any]) -> str:
    """The comparison as a fixed-width table: one row per family and method, then the overall rows."""
    head = f"{'family':15s} {'method':8s} {'success':>7s} {'best':>5s} {'med it':>7s} {'p90 it':>7s} "
    head += f"{'med ipopt [ms]':>14s} {'fallbacks':>9s}"
    lines = [f"variant {summary['variant']}, {summary['n_tasks']} tasks per family ({summary['ranges']} ranges)", head]
    blocks = [*summary["families"].items(), ("all", summary["overall"])]
    for fam, methods in blocks:
        for m, s in methods.items():
            lines.append(
                f"{fam:15s} {m:8s} {s['success_rate']:7.0%} {s['best_rate']:5.0%} {s['median_iterations']:7.1f} "
                f"{s['p90_iterations']:7.1f} {s['median_ipopt_time_s'] * 1e3:14.1f} {s['fallbacks']:9d}"
            )
    return "\n".join(lines)
