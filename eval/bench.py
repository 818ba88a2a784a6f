"""Benchmarks from random starts (numbers are measured here, never in unit tests).

Per task: median and p90 solve time, median iterations, success rate, the fraction of random starts that
reach the best objective found, and the paper's uniqueness measure (max over dimensions of the standard
deviation of the final posture variables across successful starts; "unique" when < 1e-3).
"""

from __future__ import annotations

import platform
from dataclasses import dataclass
from typing import Any

import numpy as np
from tqdm import tqdm

from solvers import PostureProblem, RobotModel, Task
from solvers.nlp import FrictionModel, ObjectiveWeights, Variant

SAME_OBJECTIVE_TOL = 1e-5  # [normalised objective units]
UNIQUE_STD = 1e-3  # paper Sec. IV-A
POSTURE_BLOCKS = ("b", "e1", "e2", "e3", ".x1", ".x2")


@dataclass
class TaskBench:
    task: str
    variant: str
    trials: int
    times_s: list[float]
    iterations: list[int]
    successes: list[bool]
    objectives: list[float]
    max_std: float

    def summary(self) -> dict[str, Any]:
        t = np.asarray(self.times_s) * 1e3
        ok = np.asarray(self.successes)
        objs = np.asarray(self.objectives)[ok]
        best = float(objs.min()) if objs.size else float("nan")
        reach = float(np.mean(ok & (np.abs(np.asarray(self.objectives) - best) <= SAME_OBJECTIVE_TOL)))
        return {"task": self.task, "variant": self.variant, "trials": self.trials,
                "median_ms": float(np.median(t)), "p90_ms": float(np.percentile(t, 90)),
                "median_iterations": float(np.median(self.iterations)), "success_rate": float(ok.mean()),
                "best_objective": best, "reach_best_fraction": reach, "max_std": self.max_std,
                "unique": bool(self.max_std < UNIQUE_STD and reach == 1.0)}


def bench_task(robot: RobotModel, task: Task, variant: Variant, trials: int, *, seed0: int = 0,
               weights: ObjectiveWeights | None = None, friction: FrictionModel = "inscribed",
               progress: bool = True) -> TaskBench:
    """Solve `task` from `trials` random starts with one built problem."""
    problem = PostureProblem(robot, task, variant, weights=weights, friction=friction)
    nlp = problem.nlp
    idx = np.concatenate([np.arange(sl.start, sl.stop) for name, sl in nlp.variables.blocks.items()
                          if name in POSTURE_BLOCKS[:4] or name.endswith(POSTURE_BLOCKS[4:])])
    times, iters, oks, objs, finals = [], [], [], [], []
    for k in tqdm(range(trials), desc=f"{task.name} {variant}", disable=not progress, leave=False):
        sol = problem.solve(init="random", seed=seed0 + k)
        times.append(sol.solve_time_s)
        iters.append(sol.iterations)
        oks.append(sol.success)
        objs.append(sol.objective)
        if sol.success and sol.x is not None and sol.x.size == nlp.n_variables:
            finals.append(sol.x[idx])
    max_std = float(np.max(np.std(np.stack(finals), axis=0))) if len(finals) > 1 else float("nan")
    return TaskBench(task.name, variant, trials, times, iters, oks, objs, max_std)


def machine_info() -> dict[str, str]:
    import casadi

    return {"python": platform.python_version(), "machine": platform.machine(),
            "processor": platform.processor() or platform.machine(), "casadi": casadi.__version__}


def format_bench_table(rows: list[dict[str, Any]]) -> str:
    head = (f"{'task':16s} {'var':>3s} {'median ms':>9s} {'p90 ms':>7s} {'iters':>5s} {'success':>7s} "
            f"{'same opt':>8s} {'max std':>8s}")
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(f"{r['task']:16s} {r['variant']:>3s} {r['median_ms']:9.1f} {r['p90_ms']:7.1f} "
                     f"{r['median_iterations']:5.0f} {r['success_rate']:7.0%} {r['reach_best_fraction']:8.0%} "
                     f"{r['max_std']:8.1e}")
    return "\n".join(lines)
