"""The paper's convergence study (Sec. IV, Fig. 5): N random starts per task × model × variant.

    summary = run_convergence(["standing"], models=("vector", "joint"), variants=("II",), trials=100, workers=2)
    summary["runs"][0]["tasks"]["standing"]["unique"]

Per (model, variant, task), over `trials` random starts (seeds seed0 … seed0 + trials − 1, the same for every
model, run through `solvers.batch.solve_many`):

* `success_rate`: the share of starts the solver reports as solved;
* `best_rate`: the share that reach the best objective found for that task and variant by *any* model (the two
  models share their optima), within `SAME_OBJECTIVE_TOL`;
* `max_std` and `unique`: the paper's uniqueness criterion, the largest standard deviation over the final
  postures across the successful starts, computed on the SI joint positions (every root, middle and end joint,
  [m]) so that it applies to both models alike; unique when below `UNIQUE_STD` (1e-3);
* median and p90 of IPOPT's own wall time [s] (`t_wall_total`, which parallel workers do not distort) and the
  median iterations.

`ratios` holds, per variant and task, the joint / vector ratio of the median times and iterations when both
models ran.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from solvers import canonical_task
from solvers.batch import SolveJob, solve_many
from solvers.errors import MolEnvError

SAME_OBJECTIVE_TOL = 1e-5  # [normalised objective units]
UNIQUE_STD = 1e-3  # [m] paper Sec. IV-A, here on joint positions
STUDY_SCHEMA = "mol_env.study_convergence/1"


def convergence_jobs(
    tasks: Sequence[str], models: Sequence[str], variants: Sequence[str], trials: int, seed0: int = 0
) -> list[SolveJob]:
    """One random-start job per task, model, variant and seed; ids "model/variant/task/seed" (interleaved)."""
    if trials < 1:
        raise MolEnvError(f"trials must be >= 1, got {trials}")
    dicts = {name: canonical_task(name).to_dict() for name in tasks}
    # models and variants alternate job by job, so that a drift in the machine's load hits them alike
    return [
        SolveJob.make(f"{m}/{v}/{t}/{s}", dicts[t], v, s, model=m)
        for t in tasks
        for s in range(seed0, seed0 + trials)
        for v in variants
        for m in models
    ]


def _posture(record: dict[str, Any]) -> np.ndarray:
    return np.concatenate([np.asarray(record["joints"][n], dtype=float).reshape(-1) for n in sorted(record["joints"])])


def summarise(
    records: Sequence[dict[str, Any]], models: Sequence[str], variants: Sequence[str], tasks: Sequence[str]
) -> dict[str, Any]:
    """The study's JSON (see the module docstring) from `solve_many` records of `convergence_jobs`."""
    by_key: dict[tuple[str, str, str], list[dict[str, Any]]] = {}
    for r in records:
        m, v, t, _ = str(r["id"]).split("/")
        by_key.setdefault((m, v, t), []).append(r)
    best = {
        (v, t): min(
            (r["objective"] for m in models for r in by_key.get((m, v, t), []) if r["success"]), default=float("nan")
        )
        for v in variants
        for t in tasks
    }
    runs = []
    for m in models:
        for v in variants:
            rows = {}
            for t in tasks:
                rs = by_key.get((m, v, t), [])
                ok = [r for r in rs if r["success"]]
                times = [r["ipopt_time_s"] if r["ipopt_time_s"] is not None else r["solve_time_s"] for r in rs]
                std = float(np.max(np.std(np.stack([_posture(r) for r in ok]), axis=0))) if len(ok) > 1 else None
                b = best[(v, t)]
                rows[t] = {
                    "trials": len(rs),
                    "success_rate": len(ok) / len(rs) if rs else None,
                    "best_objective": None if not np.isfinite(b) else float(b),
                    "best_rate": sum(abs(r["objective"] - b) <= SAME_OBJECTIVE_TOL for r in ok) / len(rs)
                    if rs
                    else None,
                    "max_std": std,
                    "unique": bool(std is not None and std < UNIQUE_STD),
                    "median_time_s": float(np.median(times)) if times else None,
                    "p90_time_s": float(np.percentile(times, 90)) if times else None,
                    "median_iterations": float(np.median([r["iterations"] for r in rs])) if rs else None,
                }
            runs.append({"model": m, "variant": v, "tasks": rows})
    ratios: dict[str, dict[str, dict[str, float]]] = {}
    table = {(run["model"], run["variant"]): run["tasks"] for run in runs}
    if "vector" in models and "joint" in models:
        for v in variants:
            ratios[v] = {}
            for t in tasks:
                a, b = table[("joint", v)][t], table[("vector", v)][t]
                if a["median_time_s"] and b["median_time_s"]:
                    ratios[v][t] = {
                        "time": a["median_time_s"] / b["median_time_s"],
                        "iterations": a["median_iterations"] / max(b["median_iterations"], 1.0),
                    }
    return {"schema": STUDY_SCHEMA, "runs": runs, "ratios": ratios}


def run_convergence(
    tasks: Sequence[str],
    *,
    models: Sequence[str] = ("vector", "joint"),
    variants: Sequence[str] = ("II", "III"),
    trials: int = 1000,
    seed0: int = 0,
    workers: int | None = None,
    backend: str = "process",
    out_dir: str | Path | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Run the study (resumable with `out_dir`, see `solvers.batch`) and return its summary."""
    jobs = convergence_jobs(tasks, models, variants, trials, seed0)
    records = solve_many(jobs, workers=workers, backend=backend, out_dir=out_dir, progress=progress)  # type: ignore[arg-type]
    out = summarise(records, models, variants, tasks)
    out["settings"] = {
        "trials": trials,
        "seed0": seed0,
        "models": list(models),
        "variants": list(variants),
        "tasks": list(tasks),
        "backend": backend,
        "workers": workers,
    }
    return out


def format_convergence(summary: dict[str, Any]) -> str:
    """A plain-text table: one row per model, variant and task."""
    head = (
        f"{'model':7s} {'var':>3s} {'task':16s} {'success':>7s} {'best':>6s} {'unique':>6s} {'max std':>8s} "
        f"{'median ms':>9s} {'p90 ms':>7s} {'iters':>5s}"
    )
    lines = [head, "-" * len(head)]
    for run in summary["runs"]:
        for t, r in run["tasks"].items():
            std = "-" if r["max_std"] is None else f"{r['max_std']:.1e}"
            lines.append(
                f"{run['model']:7s} {run['variant']:>3s} {t:16s} {r['success_rate']:7.0%} {r['best_rate']:6.0%} "
                f"{'yes' if r['unique'] else 'no':>6s} {std:>8s} {r['median_time_s'] * 1e3:9.1f} "
                f"{r['p90_time_s'] * 1e3:7.1f} {r['median_iterations']:5.0f}"
            )
    for v, per_task in summary["ratios"].items():
        if per_task:
            med = float(np.median([x["time"] for x in per_task.values()]))
            lines.append(
                f"joint / vector, variant {v}: median time ratio over tasks {med:.2f}× "
                + ", ".join(f"{t} {x['time']:.2f}×" for t, x in per_task.items())
            )
    return "\n".join(lines)
