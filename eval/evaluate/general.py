"""The general warm-starter against random starts, the per-family heads and kNN, on unseen tasks of the six
families and of hand-made structures, some of which no model ever trained on.

    summary = evaluate_general({"random": None, "learned": learned, "knn": knn, "general": general}, n_per=20)
    print(format_general(summary))

Splits (task seed `seed`, never the training data's 0):

* `families_default` / `families_held_out`: `n_per` tasks per family of the `default` (training) and
  `held_out` ranges (`eval.evaluate.run.evaluation_tasks`);
* `structures`: `n_per` tasks per training structure of `training.general.structures`, new geometry;
* `new_structures`: `n_per` tasks per held-out structure, whose structure no model saw;
* `general_train` / `general_held_out`: `n_general` tasks of the general generator's (`solvers.tasks.general`)
  training split and of its held-out split (structures and slope / step ranges the training split never draws).

Each method solves each task once through the public call `problem.solve(task=..., init=..., seed=...)` in this
process (variant III, one built problem per structure, its one-time builds done before the first timed call:
`PostureProblem.warm_up`), timed around it ("wall": prediction, merit selection, IPOPT, fallback and
assembly). A provider that cannot serve the task (the per-family heads on a new structure) runs the default
start: that is the never-refuse path, and it counts as what the user gets. The best-known objective of a task is
the best over the methods and `reference_starts` more random starts (`solve_many`). Per split and method:
success and best-optimum rates (within `BEST_TOL`), median / p90 iterations (every solve the call ran), median
wall time, the ratios of random's medians to the method's (the iterations' with a paired bootstrap 95 %
interval over the tasks: `speedup_interval`), how often the predicted start fell back and how often
the default start was solved instead (its merit was better, or the provider could not serve the task).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from tqdm import tqdm

from eval.evaluate.run import BEST_TOL, evaluation_tasks
from solvers.batch import SolveJob, solve_many
from solvers.problem import PostureProblem
from solvers.robots.model import coman
from solvers.tasks.task import Task

SPLITS = ("families_default", "families_held_out", "structures", "new_structures", "general_train", "general_held_out")
SEED_STRIDE = 10_000
BOOTSTRAP_RESAMPLES = 2000


def general_eval_tasks(
    n_per: int, seed: int, splits: Sequence[str] = SPLITS, n_general: int = 100
) -> list[tuple[str, str, Task]]:
    """(split, group, task) for the splits of the module docstring."""
    from solvers.tasks.sampling import family_names
    from training.general.data import general_tasks, generator_tasks
    from training.general.structures import HELD_OUT_STRUCTURES, TRAIN_STRUCTURES

    out: list[tuple[str, str, Task]] = []
    for split in splits:
        if split.startswith("general_"):
            out += [(split, g, t) for g, t in generator_tasks(seed, n_general, split.removeprefix("general_"))]
        elif split.startswith("families_"):
            ranges = split.removeprefix("families_")
            out += [(split, f, t) for f, _, t in evaluation_tasks(n_per * len(family_names()), seed, ranges)]
        else:
            names = TRAIN_STRUCTURES if split == "structures" else HELD_OUT_STRUCTURES
            out += [(split, g, t) for g, t in general_tasks(seed, 0, n_per, structures=names)]
    return out


def _run(problem: PostureProblem, task: Task, init: Any, seed: int) -> dict[str, Any]:
    t0 = time.perf_counter()
    sol = problem.solve(task=task, init="random" if init is None else init, seed=seed)
    wall = time.perf_counter() - t0
    guess = sol.guess or {}
    return {
        "success": bool(sol.success),
        "objective": float(sol.objective) if sol.success else None,
        "iterations": int(sol.iterations),
        "wall_s": wall,
        "fallback": sol.start == "random_fallback" and "unavailable" not in guess,
        "default": guess.get("selected") == "default",
        "unavailable": "unavailable" in guess,
    }


def evaluate_general(
    methods: Mapping[str, Any],
    n_per: int = 20,
    seed: int = 7,
    splits: Sequence[str] = SPLITS,
    reference_starts: int = 4,
    workers: int | None = None,
    progress: bool = True,
    n_general: int = 100,
) -> dict[str, Any]:
    """Evaluate `methods` (name → provider, None for the random start) as the module docstring says."""
    robot = coman()
    tasks = general_eval_tasks(n_per, seed, splits, n_general)
    problems: dict[Any, PostureProblem] = {}
    records: list[dict[str, Any]] = []
    names = list(methods)
    for j, (split, group, task) in enumerate(tqdm(tasks, desc="methods", disable=not progress)):
        if task.structure not in problems:
            problems[task.structure] = PostureProblem(robot, task, "III").warm_up()  # one-time builds: untimed
        for m in names[j % len(names) :] + names[: j % len(names)]:  # the order rotates from task to task
            rec = _run(problems[task.structure], task, methods[m], SEED_STRIDE * j)
            records.append(rec | {"task": j, "split": split, "group": group, "method": m})
    ref_jobs = [
        SolveJob.make(f"{j}/{k}", t.to_dict(), "III", SEED_STRIDE * j + k)
        for j, (_, _, t) in enumerate(tasks)
        for k in range(1, reference_starts + 1)
    ]
    refs = solve_many(ref_jobs, workers=workers, progress=progress) if ref_jobs else []
    best = np.full(len(tasks), np.inf)
    for r in records:
        if r["success"]:
            best[r["task"]] = min(best[r["task"]], r["objective"])
    for r in refs:
        if r["success"] and r.get("objective") is not None:
            j = int(str(r["id"]).split("/")[0])
            best[j] = min(best[j], r["objective"])
    for r in records:
        r["best"] = bool(r["success"] and r["objective"] <= best[r["task"]] + BEST_TOL)
    return {
        "schema": "mol_env.evaluate_general/1",
        "n_per": n_per,
        "seed": seed,
        "reference_starts": reference_starts,
        "splits": {s: _summary([r for r in records if r["split"] == s], names) for s in splits},
        "records": records,
    }


def _summary(records: Sequence[Mapping[str, Any]], names: Sequence[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for m in names:
        rows = [r for r in records if r["method"] == m]
        its = np.array([r["iterations"] for r in rows], dtype=float)
        wall = np.array([r["wall_s"] for r in rows], dtype=float)
        out[m] = {
            "tasks": len(rows),
            "success_rate": float(np.mean([r["success"] for r in rows])),
            "best_rate": float(np.mean([r["best"] for r in rows])),
            "median_iterations": float(np.median(its)),
            "p90_iterations": float(np.percentile(its, 90)),
            "median_wall_s": float(np.median(wall)),
            "fallback_rate": float(np.mean([r["fallback"] for r in rows])),
            "default_rate": float(np.mean([r["default"] or r["unavailable"] for r in rows])),
        }
    if "random" in out:
        base = out["random"]
        for m, s in out.items():
            s["iteration_speedup"] = base["median_iterations"] / max(s["median_iterations"], 1e-12)
            s["wall_speedup"] = base["median_wall_s"] / max(s["median_wall_s"], 1e-12)
            s["iteration_speedup_ci95"] = speedup_interval(records, m)
    if "general" in out and "knn_general" in out:  # the network against kNN in the same form, paired
        g, k = out["general"], out["knn_general"]
        g["over_knn_general"] = k["median_iterations"] / max(g["median_iterations"], 1e-12)
        g["over_knn_general_ci95"] = speedup_interval(records, "general", base="knn_general")
    return out


def speedup_interval(
    records: Sequence[Mapping[str, Any]],
    method: str,
    base: str = "random",
    resamples: int = BOOTSTRAP_RESAMPLES,
    seed: int = 0,
) -> list[float]:
    """The 95 % bootstrap interval [low, high] of `base`'s median iterations over `method`'s: the tasks are
    resampled with replacement (the same draw for both methods: paired), `resamples` times, seeded. The spread of
    the gain from the choice of tasks, to compare two methods' gains by (`base="knn_general"`, `method="general"`:
    the network's gain over kNN)."""
    per: dict[str, dict[int, float]] = {base: {}, method: {}}
    for r in records:
        if r["method"] in per:
            per[r["method"]][r["task"]] = float(r["iterations"])
    tasks = sorted(set(per[base]) & set(per[method]))
    if not tasks:
        return [math.nan, math.nan]
    num = np.array([per[base][t] for t in tasks])
    den = np.array([per[method][t] for t in tasks])
    draw = np.random.default_rng(seed).integers(0, len(tasks), size=(resamples, len(tasks)))
    ratios = np.median(num[draw], axis=1) / np.maximum(np.median(den[draw], axis=1), 1e-12)
    return [float(np.percentile(ratios, 2.5)), float(np.percentile(ratios, 97.5))]


def format_general(summary: Mapping[str, Any]) -> str:
    """One Markdown table per split."""
    lines = []
    for split, block in summary["splits"].items():
        n = next(iter(block.values()))["tasks"]
        lines += [
            f"**{split}** ({n} tasks)",
            "",
            "| method | success | best optimum | median / p90 iterations | median wall [ms] | iterations × "
            "[95 % interval] | wall × | fallback | default |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for m, s in block.items():
            lo, hi = s.get("iteration_speedup_ci95", [math.nan, math.nan])
            lines.append(
                f"| {m} | {100 * s['success_rate']:.1f} % | {100 * s['best_rate']:.1f} % | "
                f"{s['median_iterations']:.1f} / {s['p90_iterations']:.1f} | {1e3 * s['median_wall_s']:.1f} | "
                f"{s.get('iteration_speedup', 1.0):.2f} [{lo:.2f}–{hi:.2f}] | {s.get('wall_speedup', 1.0):.2f} | "
                f"{100 * s['fallback_rate']:.1f} % | {100 * s['default_rate']:.1f} % |"
            )
        if "over_knn_general" in block.get("general", {}):
            g = block["general"]
            lo, hi = g["over_knn_general_ci95"]
            lines.append(
                f"\ngeneral over knn_general: {g['over_knn_general']:.2f}× fewer median iterations "
                f"[95 % interval {lo:.2f}–{hi:.2f}]"
            )
        lines.append("")
    return "\n".join(lines)
