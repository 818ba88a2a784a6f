"""The general task generator's benchmark (`mol-env bench tasks`): reach-screen rejections, solve-proven feasibility
per structure from random starts, and generation speed.

    rows, summary = bench_general_tasks(coman(), split="train", per_structure=20, starts=4)

Per structure, `per_structure` tasks are drawn (task i of structure s from `default_rng([seed, index of s, i])`),
each solved (variant III by default) from up to `starts` random starts until one succeeds
(`solvers.tasks.feasibility.prove_feasible`). A row holds the draws the reach screen rejected (`tries` − 1 per
task), the tasks solved from the first start and from any of the `starts`, and the median iterations of the first
start. The generation speed is measured separately, on `speed_tasks` tasks of the split's own structure mix.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from solvers.robots.model import RobotModel
from solvers.tasks.feasibility import prove_feasible
from solvers.tasks.general import GeneralTaskSampler, all_structures, split_structures


def generation_speed(robot: RobotModel, split: str, n_tasks: int, seed: int = 0) -> dict[str, float]:
    """Tasks per second of `GeneralTaskSampler.sample` (screen included) and the screen's rejection share."""
    sampler = GeneralTaskSampler(robot, split)  # type: ignore[arg-type]
    t0 = time.perf_counter()
    tries = [sampler.sample(np.random.default_rng([seed, 999, i])).extra["tries"] for i in range(n_tasks)]
    wall = time.perf_counter() - t0
    return {
        "tasks": n_tasks,
        "tasks_per_s": n_tasks / wall,
        "draws": int(sum(tries)),
        "screen_rejection_rate": 1.0 - n_tasks / sum(tries),
    }


def bench_general_tasks(
    robot: RobotModel,
    split: str = "train",
    per_structure: int = 20,
    starts: int = 4,
    variant: str = "III",
    seed: int = 0,
    speed_tasks: int = 200,
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """Rows per structure and a summary (module docstring)."""
    sampler = GeneralTaskSampler(robot, split)  # type: ignore[arg-type]
    rows = []
    index = {s: k for k, s in enumerate(all_structures())}
    for structure in split_structures(split):  # type: ignore[arg-type]
        tasks = [
            sampler.sample(np.random.default_rng([seed, index[structure], i]), structure=structure)
            for i in range(per_structure)
        ]
        first = prove_feasible(tasks, robot, starts=1, seed=seed, variant=variant)
        again = [t for t, ok in zip(tasks, first.solved, strict=True) if not ok]
        more = (
            prove_feasible(again, robot, starts=starts - 1, seed=seed + 1, variant=variant)
            if again and starts > 1
            else None
        )
        draws = sum(t.extra["tries"] for t in tasks)
        rows.append(
            {
                "structure": structure,
                "tasks": per_structure,
                "draws": draws,
                "screen_rejected": draws - per_structure,
                "solved_first_start": sum(first.solved),
                "solved_any_start": sum(first.solved) + (len(more.kept) if more else 0),
                "median_iterations": float(np.median(first.iterations)),
            }
        )
    n = sum(r["tasks"] for r in rows)
    summary = {
        "split": split,
        "variant": variant,
        "starts": starts,
        "tasks": n,
        "screen_rejection_rate": sum(r["screen_rejected"] for r in rows) / sum(r["draws"] for r in rows),
        "solved_first_start": sum(r["solved_first_start"] for r in rows) / n,
        "solved_any_start": sum(r["solved_any_start"] for r in rows) / n,
        "speed": generation_speed(robot, split, speed_tasks, seed),
    }
    return rows, summary


def format_rows(rows: list[dict[str, Any]], summary: dict[str, Any]) -> str:
    """The table `mol-env bench tasks` prints."""
    lines = [f"{'structure':9s} {'tasks':>5s} {'screened out':>12s} {'1st start':>9s} {'any start':>9s} {'iters':>6s}"]
    for r in rows:
        lines.append(
            f"{r['structure']:9s} {r['tasks']:5d} {r['screen_rejected']:12d} {r['solved_first_start']:9d} "
            f"{r['solved_any_start']:9d} {r['median_iterations']:6.0f}"
        )
    sp = summary["speed"]
    lines.append(
        f"{summary['split']}: screen rejected {summary['screen_rejection_rate']:.1%} of draws; solved "
        f"{summary['solved_first_start']:.1%} from the first start, {summary['solved_any_start']:.1%} from up to "
        f"{summary['starts']}; generation {sp['tasks_per_s']:.0f} tasks/s (screen included, {sp['tasks']} tasks, "
        f"{sp['screen_rejection_rate']:.1%} of draws rejected)"
    )
    return "\n".join(lines)
