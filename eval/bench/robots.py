"""Solve times of several robots in one run: the same canonical tasks, each placed in each robot's dimensions,
random starts interleaved robot by robot (start k of every robot, then start k + 1), so that a change of the
machine's load touches every robot alike. The first robot is the reference of the ratios.

    result = bench_robots([coman(), load_robot("g1")], ["standing"], "III", trials=20)
    result.rows()       # one `TaskBench.summary()` per (robot, task), with "robot"
    result.ratios()     # per task and robot: median time, iterations and time per iteration over the reference's

Measured, never asserted in tests (eval.bench.solve's columns).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from tqdm import tqdm

from eval.bench.solve import POSTURE_BLOCKS, TaskBench
from solvers import PostureProblem, RobotModel, canonical_task
from solvers.nlp.contact_model import FrictionModel
from solvers.nlp.objective import ObjectiveWeights, Variant


def _posture_index(problem: PostureProblem) -> np.ndarray:
    """The posture variables of the problem's final NLP (the uniqueness measure's, as in `bench_task`)."""
    blocks = problem.nlp.variables.blocks.items()
    keep = [sl for name, sl in blocks if name in POSTURE_BLOCKS[:4] or name.endswith(POSTURE_BLOCKS[4:])]
    return np.concatenate([np.arange(sl.start, sl.stop) for sl in keep])


@dataclass
class RobotsBench:
    """`TaskBench` per (robot name, task name), the first robot the reference."""

    robots: list[str]
    tasks: list[str]
    benches: dict[tuple[str, str], TaskBench]

    def rows(self) -> list[dict[str, Any]]:
        return [{"robot": r, **self.benches[(r, t)].summary()} for t in self.tasks for r in self.robots]

    def ratios(self) -> list[dict[str, Any]]:
        """Per task and robot (the reference too, at 1): median solve time, median iterations and median time
        per iteration, each over the reference robot's."""
        out = []
        for t in self.tasks:
            ref = self.benches[(self.robots[0], t)]
            for r in self.robots:
                b = self.benches[(r, t)]
                out.append(
                    {
                        "task": t,
                        "robot": r,
                        "time_ratio": float(np.median(b.times_s) / np.median(ref.times_s)),
                        "iterations_ratio": float(np.median(b.iterations) / np.median(ref.iterations)),
                        "time_per_iteration_ratio": float(_per_iteration(b) / _per_iteration(ref)),
                    }
                )
        return out


def _per_iteration(b: TaskBench) -> float:
    """Median solve time per IPOPT iteration [s] over the starts."""
    return float(np.median(np.asarray(b.times_s) / np.maximum(np.asarray(b.iterations), 1)))


def bench_robots(
    robots: Sequence[RobotModel],
    task_names: Sequence[str],
    variant: Variant,
    trials: int,
    *,
    weights: ObjectiveWeights | None = None,
    friction: FrictionModel = "inscribed",
    progress: bool = True,
) -> RobotsBench:
    """Solve each canonical task, placed for each robot, from `trials` random starts (seeds 0 … trials − 1),
    interleaved: for each task, start k of every robot in turn. One built problem per (robot, task)."""
    names = [r.name for r in robots]
    if len(set(names)) != len(names):
        raise ValueError(f"robots must differ, got {names}")
    benches: dict[tuple[str, str], TaskBench] = {}
    for t in task_names:
        problems = {}
        for robot in robots:
            task = canonical_task(t, robot)
            problems[robot.name] = (task, PostureProblem(robot, task, variant, weights=weights, friction=friction))
        runs: dict[str, list[Any]] = {n: [] for n in names}
        for k in tqdm(range(trials), desc=f"{t} {variant}", disable=not progress, leave=False):
            for n in names:
                runs[n].append(problems[n][1].solve(init="random", seed=k))
        for n in names:
            benches[(n, t)] = _task_bench(problems[n][0].name, variant, problems[n][1], runs[n])
    return RobotsBench(names, list(task_names), benches)


def _task_bench(name: str, variant: str, problem: PostureProblem, sols: list[Any]) -> TaskBench:
    idx = _posture_index(problem)
    n_vars = problem.nlp.n_variables
    finals = [s.x[idx] for s in sols if s.success and s.x is not None and s.x.size == n_vars]
    max_std = float(np.max(np.std(np.stack(finals), axis=0))) if len(finals) > 1 else float("nan")
    return TaskBench(
        name,
        variant,
        len(sols),
        [s.solve_time_s for s in sols],
        [s.iterations for s in sols],
        [s.success for s in sols],
        [s.objective for s in sols],
        max_std,
        [sum(st["ipopt_time_s"] for st in s.stages) for s in sols],
    )


def format_ratios(ratios: Sequence[dict[str, Any]], reference: str) -> str:
    head = f"{'task':16s} {'robot':12s} {'time ×':>7s} {'iters ×':>7s} {'ms/iter ×':>9s}   (over {reference})"
    lines = [head, "-" * len(head)]
    for r in ratios:
        lines.append(
            f"{r['task']:16s} {r['robot']:12s} {r['time_ratio']:7.2f} {r['iterations_ratio']:7.2f} "
            f"{r['time_per_iteration_ratio']:9.2f}"
        )
    return "\n".join(lines)
