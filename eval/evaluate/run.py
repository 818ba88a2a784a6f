"""Learned and retrieved starts against the paper's random start, on tasks the models never saw.

    summary = evaluate_methods({"random": None, "learned": LearnedGuesser.load(p), "knn": knn}, n_tasks=500,
                               seed=7, workers=2, out_dir="out/evaluate")
    summary["methods"]["learned"]["median_iterations"], summary["ranges"]["held_out"]["methods"]

Tasks: for each range setting (default: the training ranges "default", and "held_out", whose every parameter
lies outside them), `n_tasks` tasks spread round-robin over the six families, task i of family f drawn by
`TaskSampler(f, ranges).sample(np.random.default_rng([seed, f's index, i]))` (a dataset drawn with the same seed
and ranges would hold the same tasks: `seed` must differ from the training data's).

Per task, every method solves variant III once with the project's standard IPOPT set-up (`DEFAULT_IPOPT`):

* "random": the paper's random start, seed `10_000·j` (j the task's index over all range settings);
* a guess provider (`solvers.starts`): its candidates are scored by merit in this process (the time it takes,
  prediction included, is `predict_time_s`), and the chosen one is solved, warm when it carries multipliers;
  if it fails, the random start of the same seed is solved and both costs count (`start` "random_fallback").

The best-known objective of a task is the best over every method and `reference_starts` more random starts
(seeds 10_000·j + 1 …). Per method (and range setting, and family): success rate, best rate (objective within
`BEST_TOL` of the best known), median and p90 of IPOPT's iterations and of IPOPT's own time [s] (all solves a
method ran on the task), the speed-ups against random (ratios of the medians; "+pred" adds the prediction time
to the method's), the fallback rate, the default rate (how often a guess method ran the default start because
its guess had the worse merit), the median and p90 prediction time and, for `verify` tasks per method and range,
the PyBullet hold rate of the final postures.
All solves go through `solvers.batch.solve_many` (resumable with `out_dir`). The wall time a user's program
waits for is measured apart (`wall_times`): each method solves the tasks once more in this process through the
public call, `problem.solve(task=..., init=..., seed=...)`, timed around it, prediction included; "wall_speedup"
is random's median wall time over the method's.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from eval.study.convergence import SAME_OBJECTIVE_TOL
from eval.timed_call import call_parts, timed_solve
from solvers.batch import SolveJob, solve_many
from solvers.errors import MolEnvError
from solvers.problem import PostureProblem
from solvers.robots import load_robot
from solvers.robots.model import RobotModel, robot_fingerprint
from solvers.starts import GuessProvider, choose_guess
from solvers.tasks.sampling import RANGE_SETTINGS, TaskSampler, family_names
from solvers.tasks.task import Task

EVALUATE_SCHEMA = "mol_env.evaluate/1"
BEST_TOL = SAME_OBJECTIVE_TOL  # [normalised objective] objective − best known, for "reaches the best optimum"
SEED_STRIDE = 10_000
RECORD_KEYS = (
    *("id", "method", "ranges", "family", "success", "objective", "iterations", "ipopt_time_s", "start"),
    "predict_time_s",
)
METRIC_KEYS = ("success_rate", "best_rate", "median_iterations", "p90_iterations", "median_time_s", "p90_time_s")


def training_config(provider: Any) -> dict[str, Any]:
    """The dataset config (seed, ranges, ...) a provider was trained on, when it records one (`meta`)."""
    meta = getattr(provider, "meta", None) or {}
    return dict(meta.get("extra", {}).get("dataset", {}).get("config", {}))


def evaluation_tasks(
    n_tasks: int, seed: int, ranges: str, families: Sequence[str] | None = None, robot: RobotModel | None = None
) -> list[tuple[str, int, Task]]:
    """(family, index within the family, task) for `n_tasks` tasks of `ranges`, round-robin over `families`
    (default all six), placed for `robot` (default `coman()`); a family's tasks do not depend on which other
    families are evaluated."""
    if n_tasks < 1:
        raise MolEnvError(f"n_tasks must be >= 1, got {n_tasks}")
    if ranges not in RANGE_SETTINGS:
        raise MolEnvError(f"ranges must be one of {list(RANGE_SETTINGS)}, got {ranges!r}")
    every = family_names()
    fams = list(families) if families is not None else every
    if not fams or any(f not in every for f in fams):
        raise MolEnvError(f"families must be among {every}, got {list(fams)}")
    samplers = {f: TaskSampler(f, ranges, robot=robot) for f in fams}  # type: ignore[arg-type]
    out = []
    for j in range(n_tasks):
        f, i = fams[j % len(fams)], j // len(fams)
        out.append((f, i, samplers[f].sample(np.random.default_rng([seed, every.index(f), i]))))
    return out


def _jobs(
    tasks: Sequence[tuple[str, str, int, Task]],
    methods: Mapping[str, GuessProvider | None],
    problems: Mapping[str, PostureProblem],
    robot: str = "coman",
) -> tuple[list[SolveJob], dict[str, float]]:
    """The methods' jobs, task by task (methods interleaved), and each guess job's prediction time [s]."""
    jobs, predict = [], {}
    kw = {} if robot == "coman" else {"robot": robot}
    for j, (ranges, fam, i, task) in enumerate(tasks):
        d = task.to_dict()
        for name, provider in methods.items():
            jid = f"{ranges}/{fam}/{i}/{name}"
            if provider is None:
                jobs.append(SolveJob.make(jid, d, "III", SEED_STRIDE * j, **kw))
                continue
            guess, info = choose_guess(problems[fam], task, provider, seed=SEED_STRIDE * j)
            predict[jid] = info["predict_time_s"]
            if guess is None:  # the default start had the better merit: the method solves it
                jobs.append(SolveJob.make(jid, d, "III", SEED_STRIDE * j, **kw))
                continue
            lam = {"init_lam_g": guess.lam_g, "init_lam_x": guess.lam_x}
            jobs.append(SolveJob.make(jid, d, "III", SEED_STRIDE * j, init=guess.x, guess_source=name, **lam, **kw))
    return jobs, predict


def _stats(records: Sequence[Mapping[str, Any]], best: Mapping[str, float]) -> dict[str, Any]:
    its = np.array([r.get("iterations", np.nan) for r in records], dtype=float)  # an error record has none
    tim = np.array([np.nan if r.get("ipopt_time_s") is None else r["ipopt_time_s"] for r in records], dtype=float)
    ok = [r for r in records if r["success"]]
    reach = [r for r in ok if r["objective"] is not None and r["objective"] <= best[r["key"]] + BEST_TOL]
    with_predict = tim + np.array([r.get("predict_time_s") or 0.0 for r in records], dtype=float)
    out = {
        "tasks": len(records),
        "success_rate": len(ok) / len(records),
        "best_rate": len(reach) / len(records),
        "median_iterations": float(np.nanmedian(its)),
        "p90_iterations": float(np.nanpercentile(its, 90)),
        "median_time_s": float(np.nanmedian(tim)),
        "p90_time_s": float(np.nanpercentile(tim, 90)),
        "median_time_with_predict_s": float(np.nanmedian(with_predict)),
        "fallback_rate": float(np.mean([r.get("start") == "random_fallback" for r in records])),
        "errors": sum(1 for r in records if str(r.get("status", "")).startswith("error")),
    }
    if any(r.get("predict_time_s") is not None for r in records):  # a guess method: how often it ran the default
        out["default_rate"] = float(np.mean([r.get("start") == "random" for r in records]))
    if any(r.get("predict_time_s") is not None for r in records):
        pred = [r.get("predict_time_s") or 0.0 for r in records]
        out["median_predict_time_s"] = float(np.median(pred))
        out["p90_predict_time_s"] = float(np.percentile(pred, 90))
    return out


def speedup(base: float, median: float) -> float | None:
    """base / median: how many times fewer iterations (or less time) than random; None (JSON null, "inf" in the
    table) when the method's median is 0, e.g. starts at the optimum, which IPOPT accepts before an iteration."""
    return base / median if median > 0 else None


def _summarise(
    records: Sequence[dict[str, Any]], methods: Sequence[str], best: Mapping[str, float], families: Sequence[str]
) -> dict:
    """Per method: `_stats`, speed-ups against random, and per family."""
    out: dict[str, Any] = {}
    for m in methods:
        mine = [r for r in records if r["method"] == m]
        out[m] = _stats(mine, best) | {
            "families": {f: _stats(rows, best) for f in families if (rows := [r for r in mine if r["family"] == f])}
        }
    if "random" in out:
        base = out["random"]
        for s in out.values():
            s["iteration_speedup"] = speedup(base["median_iterations"], s["median_iterations"])
            s["time_speedup"] = speedup(base["median_time_s"], s["median_time_s"])
            s["time_speedup_with_predict"] = speedup(base["median_time_s"], s["median_time_with_predict_s"])
    return out


def wall_times(
    tasks: Sequence[tuple[str, str, int, Task]],
    methods: Mapping[str, GuessProvider | None],
    problems: Mapping[str, PostureProblem],
    progress: bool = True,
) -> dict[str, dict[str, Any]]:
    """Per method, the wall time of the public call `problem.solve(task=task, init=..., seed=...)` in this
    process (the seeds of `_jobs`), methods interleaved in an order that rotates from task to task; with the
    medians of its parts (`Solution.timings`: plan, stages, and the rest, the assembly) and of the first read of the
    solution's limbs after the call (`eval.timed_call.call_parts`)."""
    rows: dict[str, list[tuple[float, float, float, float]]] = {m: [] for m in methods}
    names = list(methods)
    for j, (_, fam, _, task) in enumerate(tqdm(tasks, desc="wall time", disable=not progress, leave=False)):
        for m in names[j % len(names) :] + names[: j % len(names)]:
            provider = methods[m]
            init = "random" if provider is None else provider
            parts = call_parts(*timed_solve(problems[fam], task=task, init=init, seed=SEED_STRIDE * j))
            rows[m].append((parts["wall_s"], parts["plan_s"], parts["stages_s"], parts["limbs_s"]))
    out = {}
    for m, rr in rows.items():
        a = np.array(rr)
        out[m] = {
            "wall_tasks": len(rr),
            "median_wall_s": float(np.median(a[:, 0])),
            "p90_wall_s": float(np.percentile(a[:, 0], 90)),
            "median_plan_s": float(np.median(a[:, 1])),
            "median_stages_s": float(np.median(a[:, 2])),
            "median_assemble_s": float(np.median(a[:, 0] - a[:, 1] - a[:, 2])),
            "median_limbs_s": float(np.median(a[:, 3])),  # the first read of the limbs, after the call
        }
    if "random" in out:
        for s in out.values():
            s["wall_speedup"] = speedup(out["random"]["median_wall_s"], s["median_wall_s"])
    return out


def evaluate_methods(
    methods: Mapping[str, GuessProvider | None],
    n_tasks: int = 500,
    seed: int = 7,
    ranges: Sequence[str] = ("default", "held_out"),
    families: Sequence[str] | None = None,
    reference_starts: int = 20,
    verify: int = 20,
    workers: int | None = None,
    backend: str = "process",
    out_dir: str | os.PathLike[str] | None = None,
    progress: bool = True,
    on_estimate: Callable[[Any], None] | None = None,
    wall: int | None = None,
    robot: str = "coman",
) -> dict[str, Any]:
    """Evaluate `methods` (name → provider, None for the random start) as the module docstring says; returns the
    summary (schema `EVALUATE_SCHEMA`): "methods" for the first range setting (the headline table), "ranges"
    for each, and the settings. `wall`: how many tasks per range setting (default all) are also solved once
    more per method in this process to time the public call (`wall_times`). `robot`: the robot, as
    `solvers.robots.load_robot` takes it; the tasks are placed for it and solved on it. The PyBullet hold rates
    (`verify`) are for coman only (its verifier); for another robot `verify` must be 0."""
    if not methods:
        raise MolEnvError("give at least one method")
    if reference_starts < 0 or verify < 0 or (wall is not None and wall < 0):
        raise MolEnvError("reference_starts, verify and wall must be >= 0")
    for name, provider in methods.items():
        trained = training_config(provider)
        if trained.get("seed") == seed and trained.get("ranges") in ranges:
            raise MolEnvError(
                f"seed {seed} is the seed of {name!r}'s training dataset: its {trained['ranges']} tasks would be "
                "training tasks; evaluate with another seed"
            )
    if robot != "coman" and verify:
        raise MolEnvError(f"the hold rates (verify) are for coman only; give verify=0 for robot {robot!r}")
    model = load_robot(robot)
    fams = list(families) if families is not None else family_names()
    problems = {f: PostureProblem(model, TaskSampler(f, robot=model).nominal, "III").warm_up() for f in fams}
    tasks = [(r, f, i, t) for r in ranges for f, i, t in evaluation_tasks(n_tasks, seed, r, fams, model)]
    jobs, predict = _jobs(tasks, methods, problems, robot)
    kw_robot = {} if robot == "coman" else {"robot": robot}
    ref_jobs = [
        SolveJob.make(f"{r}/{f}/{i}/ref{k}", t.to_dict(), "III", SEED_STRIDE * j + k, **kw_robot)
        for j, (r, f, i, t) in enumerate(tasks)
        for k in range(1, reference_starts + 1)
    ]
    if on_estimate is not None:  # every input checked: the run's size, before its first solve
        from training.run_estimate import evaluation_estimate

        on_estimate(evaluation_estimate(len(jobs), len(ref_jobs), 1 if backend == "serial" else workers))
    base = None if out_dir is None else Path(out_dir)
    kw: dict[str, Any] = {"workers": workers, "backend": backend, "progress": progress}
    results = solve_many(jobs, keep=("solution",), out_dir=None if base is None else base / "methods", **kw)
    refs = solve_many(ref_jobs, out_dir=None if base is None else base / "reference", **kw) if ref_jobs else []
    for rec in [*results, *refs]:
        rng, fam, i, method = str(rec["id"]).split("/")
        rec |= {"ranges": rng, "family": fam, "key": f"{rng}/{fam}/{i}", "method": method}
        if rec["id"] in predict:
            rec["predict_time_s"] = predict[rec["id"]]
    best: dict[str, float] = {}
    for rec in [*results, *refs]:
        if rec["success"] and rec["objective"] is not None:
            best[rec["key"]] = min(best.get(rec["key"], np.inf), rec["objective"])
    for rec in results:
        best.setdefault(rec["key"], np.inf)
    by_range: dict[str, Any] = {}
    for r in ranges:
        mine = [rec for rec in results if rec["ranges"] == r]
        by_range[r] = {"tasks": n_tasks, "methods": _summarise(mine, list(methods), best, fams)}
        if verify:
            from eval.evaluate.verify import hold_rates

            rates = hold_rates(mine, list(methods), verify, workers=workers, progress=progress)
            for m, rate in rates.items():
                by_range[r]["methods"][m] |= rate
        timed = [t for t in tasks if t[0] == r][: n_tasks if wall is None else wall]
        if timed:
            for m, w in wall_times(timed, methods, problems, progress).items():
                by_range[r]["methods"][m] |= w
    return {
        "schema": EVALUATE_SCHEMA,
        "robot": {"spec": robot, "name": model.name, "fingerprint": robot_fingerprint(model)},
        "variant": "III",
        "n_tasks": n_tasks,
        "families": fams,
        "seed": seed,
        "reference_starts": reference_starts,
        "best_tol": BEST_TOL,
        "methods": by_range[ranges[0]]["methods"],
        "ranges": by_range,
        "records": [{k: rec.get(k) for k in RECORD_KEYS} for rec in results],
        "best_known": best,
    }


def _times(ratio: float | None) -> str:
    """A speed-up in the table: "inf" for a zero median (`speedup`'s None)."""
    return "inf" if ratio is None else f"{ratio:.2f}"


def format_evaluation(summary: Mapping[str, Any]) -> str:
    """A plain-text table per range setting: one row per method."""
    lines = []
    for r, block in summary["ranges"].items():
        lines.append(f"{r} ranges, {block['tasks']} tasks, variant III")
        lines.append(
            f"{'method':16s} {'success':>8s} {'best':>7s} {'med it':>7s} {'p90 it':>7s} {'med ms':>7s} {'p90 ms':>7s}"
            f" {'it ×':>6s} {'time ×':>6s} {'+pred ×':>7s} {'fallback':>8s} {'default':>7s} {'hold':>6s}"
            f" {'wall ms':>8s} {'wall ×':>6s}"
        )
        for m, s in block["methods"].items():
            hold = f"{100 * s['hold_rate']:5.1f}%" if "hold_rate" in s else "     -"
            lines.append(
                f"{m:16s} {100 * s['success_rate']:7.1f}% {100 * s['best_rate']:6.1f}% {s['median_iterations']:7.1f}"
                f" {s['p90_iterations']:7.1f} {1e3 * s['median_time_s']:7.1f} {1e3 * s['p90_time_s']:7.1f}"
                f" {_times(s.get('iteration_speedup', 1.0)):>6s} {_times(s.get('time_speedup', 1.0)):>6s}"
                f" {_times(s.get('time_speedup_with_predict', 1.0)):>7s}"
                f" {100 * s['fallback_rate']:7.1f}% {100 * s.get('default_rate', 0.0):6.1f}% {hold}"
                + (
                    f" {1e3 * s['median_wall_s']:8.2f} {_times(s.get('wall_speedup', 1.0)):>6s}"
                    if "median_wall_s" in s
                    else ""
                )
            )
        lines.append("")
    return "\n".join(lines)
