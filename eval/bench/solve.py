"""Benchmarks from random starts (numbers are measured here, never in unit tests).

Per task: median and p90 solve time, median iterations, success rate, the fraction of random starts that
reach the best objective found, and the paper's uniqueness measure (max over dimensions of the standard
deviation of the final posture variables across successful starts; "unique" when < 1e-3).
"""

from __future__ import annotations

import platform
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from tqdm import tqdm

from solvers import PostureProblem, RobotModel, Solution, Task, contact, reach
from solvers.nlp.contact_model import FrictionModel
from solvers.nlp.objective import ObjectiveWeights, Variant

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
    ipopt_times_s: list[float] = field(default_factory=list)

    def summary(self) -> dict[str, Any]:
        t = np.asarray(self.times_s) * 1e3
        ok = np.asarray(self.successes)
        objs = np.asarray(self.objectives)[ok]
        best = float(objs.min()) if objs.size else float("nan")
        reach = float(np.mean(ok & (np.abs(np.asarray(self.objectives) - best) <= SAME_OBJECTIVE_TOL)))
        return {
            "task": self.task,
            "variant": self.variant,
            "trials": self.trials,
            "median_ms": float(np.median(t)),
            "p90_ms": float(np.percentile(t, 90)),
            "ipopt_median_ms": float(np.median(self.ipopt_times_s) * 1e3) if self.ipopt_times_s else None,
            "median_iterations": float(np.median(self.iterations)),
            "success_rate": float(ok.mean()),
            "best_objective": best,
            "reach_best_fraction": reach,
            "max_std": self.max_std,
            "unique": bool(self.max_std < UNIQUE_STD and reach == 1.0),
        }


def bench_task(
    robot: RobotModel,
    task: Task,
    variant: Variant,
    trials: int,
    *,
    seed0: int = 0,
    weights: ObjectiveWeights | None = None,
    friction: FrictionModel = "inscribed",
    progress: bool = True,
) -> TaskBench:
    """Solve `task` from `trials` random starts with one built problem."""
    problem = PostureProblem(robot, task, variant, weights=weights, friction=friction)
    nlp = problem.nlp
    idx = np.concatenate(
        [
            np.arange(sl.start, sl.stop)
            for name, sl in nlp.variables.blocks.items()
            if name in POSTURE_BLOCKS[:4] or name.endswith(POSTURE_BLOCKS[4:])
        ]
    )
    times, iters, oks, objs, finals, ipopt = [], [], [], [], [], []
    for k in tqdm(range(trials), desc=f"{task.name} {variant}", disable=not progress, leave=False):
        sol = problem.solve(init="random", seed=seed0 + k)
        times.append(sol.solve_time_s)
        ipopt.append(sum(st["ipopt_time_s"] for st in sol.stages))
        iters.append(sol.iterations)
        oks.append(sol.success)
        objs.append(sol.objective)
        if sol.success and sol.x is not None and sol.x.size == nlp.n_variables:
            finals.append(sol.x[idx])
    max_std = float(np.max(np.std(np.stack(finals), axis=0))) if len(finals) > 1 else float("nan")
    return TaskBench(task.name, variant, trials, times, iters, oks, objs, max_std, ipopt)


def machine_info() -> dict[str, str]:
    import casadi

    return {
        "python": platform.python_version(),
        "machine": platform.machine(),
        "processor": platform.processor() or platform.machine(),
        "casadi": casadi.__version__,
    }


def format_bench_table(rows: list[dict[str, Any]]) -> str:
    head = (
        f"{'task':16s} {'var':>3s} {'median ms':>9s} {'p90 ms':>7s} {'iters':>5s} {'success':>7s} "
        f"{'same opt':>8s} {'max std':>8s}"
    )
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(
            f"{r['task']:16s} {r['variant']:>3s} {r['median_ms']:9.1f} {r['p90_ms']:7.1f} "
            f"{r['median_iterations']:5.0f} {r['success_rate']:7.0%} {r['reach_best_fraction']:8.0%} "
            f"{r['max_std']:8.1e}"
        )
    return "\n".join(lines)


# -- warm starts ------------------------------------------------------------------------------------------------
WARM_SCENARIOS: dict[str, float] = {"same": 0.0, "+2 cm": 0.02, "+5 cm": 0.05}  # how far one target moves [m]
WARM_INITS = ("multipliers", "primal")


def moved_task(task: Task, distance: float, rng: np.random.Generator) -> Task:
    """`task` with one non-free limb, chosen at random, moved by `distance` [m] in a random direction: in the
    contact surface's plane for a contact, in 3D for a reach target."""
    if distance == 0.0:
        return task
    names = [n for n, lt in task.limbs.items() if lt.mode != "free"]
    name = names[int(rng.integers(len(names)))]
    lt = task.limbs[name]
    if lt.mode == "contact":
        a = rng.uniform(0.0, 2.0 * np.pi)
        d = np.cos(a) * lt.frame[0] + np.sin(a) * lt.frame[1]
        new = contact(lt.point + distance * d, lt.frame[2], lt.frame[0], lt.friction, lt.contact_type)
    else:
        d = rng.normal(size=3)
        new = reach(lt.point + distance * d / np.linalg.norm(d))
    return Task(f"{task.name} {name} {distance * 100:+.0f} cm", {**task.limbs, name: new}, task.description)


@dataclass
class WarmBench:
    """Re-solves of `task` and of its neighbours from random-start optima, with and without multipliers."""

    task: str
    variant: str
    trials: int
    references: int  # random-start solves that succeeded and serve as warm starts
    runs: dict[tuple[str, str], list[dict[str, Any]]]

    def summary(self) -> list[dict[str, Any]]:
        rows = []
        for (scenario, init), runs in self.runs.items():
            it = np.array([r["iterations"] for r in runs], dtype=float)
            t = np.array([r["ms"] for r in runs])
            wall = np.array([r["wall_ms"] for r in runs])
            ip = np.array([r["ipopt_ms"] for r in runs])
            other = self.runs[(scenario, "primal" if init == "multipliers" else "multipliers")]
            agree = (
                np.mean(
                    [
                        a["success"] and b["success"] and abs(a["objective"] - b["objective"]) <= SAME_OBJECTIVE_TOL
                        for a, b in zip(runs, other, strict=True)
                    ]
                )
                if runs
                else float("nan")
            )
            if not runs:  # no random start succeeded: nothing to re-solve from
                rows.append(
                    {
                        "task": self.task,
                        "variant": self.variant,
                        "scenario": scenario,
                        "init": init,
                        "n": 0,
                        **dict.fromkeys(
                            (
                                "median_iterations",
                                "p90_iterations",
                                "median_wall_ms",
                                "p90_wall_ms",
                                "median_ms",
                                "p90_ms",
                                "ipopt_median_ms",
                                "success_rate",
                                "fallback_rate",
                                "same_objective_as_other_init",
                            ),
                            float("nan"),
                        ),
                    }
                )
                continue
            rows.append(
                {
                    "task": self.task,
                    "variant": self.variant,
                    "scenario": scenario,
                    "init": init,
                    "n": len(runs),
                    "median_iterations": float(np.median(it)),
                    "p90_iterations": float(np.percentile(it, 90)),
                    "median_wall_ms": float(np.median(wall)),
                    "p90_wall_ms": float(np.percentile(wall, 90)),
                    "median_ms": float(np.median(t)),
                    "p90_ms": float(np.percentile(t, 90)),
                    "ipopt_median_ms": float(np.median(ip)),
                    "success_rate": float(np.mean([r["success"] for r in runs])),
                    "fallback_rate": float(np.mean([r["start"] == "warm_fallback" for r in runs])),
                    "same_objective_as_other_init": float(agree),
                }
            )
        return rows


def bench_warm(
    robot: RobotModel,
    task: Task,
    variant: Variant,
    trials: int,
    *,
    seed0: int = 0,
    weights: ObjectiveWeights | None = None,
    friction: FrictionModel = "inscribed",
    progress: bool = True,
) -> WarmBench:
    """Per random start (seed `seed0 + k`): solve cold, then re-solve the same task and a neighbour per
    `WARM_SCENARIOS` from that optimum, once with its multipliers and once from its primal point only."""
    problem = PostureProblem(robot, task, variant, weights=weights, friction=friction)
    rng = np.random.default_rng(seed0)
    runs: dict[tuple[str, str], list[dict[str, Any]]] = {(s, i): [] for s in WARM_SCENARIOS for i in WARM_INITS}
    references = 0
    for k in tqdm(range(trials), desc=f"{task.name} {variant} warm", disable=not progress, leave=False):
        ref = problem.solve(init="random", seed=seed0 + k)
        if not ref.success:
            continue
        references += 1
        inits: dict[str, Solution] = {"multipliers": ref, "primal": replace(ref, lam_g=None, lam_x=None)}
        order = WARM_INITS if k % 2 == 0 else WARM_INITS[::-1]  # alternate, so that drifts hit both alike
        for scenario, distance in WARM_SCENARIOS.items():
            target = moved_task(task, distance, rng)
            for init in order:
                t0 = time.perf_counter()
                sol = problem.solve(task=target, init=inits[init])
                wall = time.perf_counter() - t0
                runs[(scenario, init)].append(
                    {
                        "iterations": sol.iterations,
                        "wall_ms": wall * 1e3,
                        "ms": sol.solve_time_s * 1e3,
                        "ipopt_ms": sum(st["ipopt_time_s"] for st in sol.stages) * 1e3,
                        "success": sol.success,
                        "objective": sol.objective,
                        "start": sol.start,
                    }
                )
    return WarmBench(task.name, variant, trials, references, runs)


def format_warm_table(rows: list[dict[str, Any]]) -> str:
    head = (
        f"{'task':16s} {'var':>3s} {'scenario':>8s} {'init':>11s} {'n':>4s} {'iters':>5s} {'p90 it':>6s} "
        f"{'wall ms':>8s} {'p90':>6s} {'solver ms':>9s} {'p90 ms':>7s} {'success':>7s} {'fallback':>8s} {'agree':>6s}"
    )
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(
            f"{r['task']:16s} {r['variant']:>3s} {r['scenario']:>8s} {r['init']:>11s} {r['n']:4d} "
            f"{r['median_iterations']:5.1f} {r['p90_iterations']:6.1f} {r['median_wall_ms']:8.2f} "
            f"{r['p90_wall_ms']:6.1f} {r['median_ms']:9.1f} "
            f"{r['p90_ms']:7.1f} {r['success_rate']:7.0%} {r['fallback_rate']:8.0%} "
            f"{r['same_objective_as_other_init']:6.0%}"
        )
    return "\n".join(lines)
