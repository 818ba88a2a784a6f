"""The paper's objective study (Sec. IV-C, Fig. 7): the vector model under objective configurations A–F.

    summary = run_objective(["standing"], configs=("A", "F"), variants=("II",), trials=100, workers=2)
    summary["runs"][0]["config"], summary["runs"][0]["tasks"]["standing"]["unique"]

The configurations (`CONFIGS`, weights of eq. 8 as `solvers.ObjectiveWeights`; the paper's Q's are 0 or 1, and
it gives no number for its "large β"):

* A, normal: Q_τ = 1, Q_F = 0, Q_lin = 1, β = 0.01 (the paper's Fig. 5 settings, this project's defaults);
* B, plus a contact-force term: Q_F = 1;
* C, no torque term: Q_τ = 0, with Q_F = 1, which the paper says is then needed ("contact force terms are needed
  to avoid arbitrary large forces"; it is the paper's "II w/o torques" timing of 12 ms);
* D, no linear terms: Q_lin = 0 (neither the base height nor the β term);
* E, β = 0;
* F, large β: β = 0.1, ten times the default. On standing it lowers the base of the optimum from 0.425 m to
  0.326 m (quadruped_sym 0.422 → 0.295 m): the crouched postures the paper shows; β = 0.3 and 1 crouch further.

Per configuration, variant and task: N random starts (seeds seed0 … seed0 + N − 1, the same for every
configuration), run through `solvers.batch.solve_many` (ids "config/variant/task/seed"), summarised by the
convergence study's `trial_row` against the best objective *of that configuration* (the configurations'
objectives differ), plus `best_base_height_m`, the base height [m] of the configuration's lowest optimum (the
paper's "crouched" postures). `relative_time` is the median IPOPT time of each configuration over A's, per
variant and task.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from eval.study.convergence import group_records, run_study_jobs, trial_row
from solvers import canonical_task
from solvers.batch import SolveJob
from solvers.errors import MolEnvError
from solvers.nlp.objective import ObjectiveWeights

OBJECTIVE_SCHEMA = "mol_env.study_objective/1"
LARGE_BETA = 0.1  # configuration F; the paper gives no value
CONFIGS: dict[str, tuple[str, ObjectiveWeights]] = {
    "A": ("normal", ObjectiveWeights()),
    "B": ("plus a contact-force term (Q_F = 1)", ObjectiveWeights(force=1.0)),
    "C": ("no torque term (Q_tau = 0, Q_F = 1)", ObjectiveWeights(torque=0.0, force=1.0)),
    "D": ("no linear terms (Q_lin = 0)", ObjectiveWeights(linear=0.0)),
    "E": ("beta = 0", ObjectiveWeights(beta=0.0)),
    "F": (f"large beta (beta = {LARGE_BETA})", ObjectiveWeights(beta=LARGE_BETA)),
}


def objective_jobs(
    tasks: Sequence[str], configs: Sequence[str], variants: Sequence[str], trials: int, seed0: int = 0
) -> list[SolveJob]:
    """One vector-model random-start job per task, seed, variant and configuration (interleaved), ids
    "config/variant/task/seed", with the configuration's weights."""
    if trials < 1:
        raise MolEnvError(f"trials must be >= 1, got {trials}")
    if bad := [c for c in configs if c not in CONFIGS]:
        raise MolEnvError(f"configs must be among {list(CONFIGS)}, got {bad}")
    dicts = {name: canonical_task(name).to_dict() for name in tasks}
    return [
        SolveJob.make(f"{c}/{v}/{t}/{s}", dicts[t], v, s, weights=CONFIGS[c][1])
        for t in tasks
        for s in range(seed0, seed0 + trials)
        for v in variants
        for c in configs
    ]


def summarise_objective(
    records: Sequence[dict[str, Any]], configs: Sequence[str], variants: Sequence[str], tasks: Sequence[str]
) -> dict[str, Any]:
    """The study's JSON: {schema, runs: [{config, description, weights, variant, tasks: {name: row}}],
    relative_time: {config: {variant: {task: median time / A's}}}} (rows: `trial_row` + best_base_height_m)."""
    by_key = group_records(records)
    runs = []
    for c in configs:
        for v in variants:
            rows = {}
            for t in tasks:
                rs = by_key.get((c, v, t), [])
                best = min((r["objective"] for r in rs if r["success"]), default=float("nan"))
                row = trial_row(rs, best)
                lowest = next((r for r in rs if r["success"] and r["seed"] == row["best_seed"]), None)
                row["best_base_height_m"] = None if lowest is None else float(lowest["base"][2])
                rows[t] = row
            description, weights = CONFIGS[c]
            runs.append(
                {"config": c, "description": description, "weights": weights.to_dict(), "variant": v, "tasks": rows}
            )
    table = {(r["config"], r["variant"]): r["tasks"] for r in runs}
    relative: dict[str, dict[str, dict[str, float]]] = {}
    if "A" in configs:
        for c in configs:
            relative[c] = {
                v: {
                    t: table[(c, v)][t]["median_time_s"] / table[("A", v)][t]["median_time_s"]
                    for t in tasks
                    if table[(c, v)][t]["median_time_s"] and table[("A", v)][t]["median_time_s"]
                }
                for v in variants
            }
    return {"schema": OBJECTIVE_SCHEMA, "runs": runs, "relative_time": relative}


def run_objective(
    tasks: Sequence[str],
    *,
    configs: Sequence[str] = tuple(CONFIGS),
    variants: Sequence[str] = ("II", "III"),
    trials: int = 1000,
    seed0: int = 0,
    workers: int | None = None,
    backend: str = "process",
    out_dir: str | Path | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Run the study (resumable with `out_dir`, see `solvers.batch`) and return its summary."""
    jobs = objective_jobs(tasks, configs, variants, trials, seed0)
    records, run = run_study_jobs(jobs, workers, backend, out_dir, progress)
    out = summarise_objective(records, configs, variants, tasks)
    out["settings"] = {
        "trials": trials,
        "seed0": seed0,
        "configs": list(configs),
        "variants": list(variants),
        "tasks": list(tasks),
        "model": "vector",
        **run,
    }
    return out


def format_objective(summary: dict[str, Any]) -> str:
    """A plain-text table: one row per configuration, variant and task."""
    head = (
        f"{'cfg':3s} {'var':>3s} {'task':16s} {'success':>7s} {'best':>6s} {'unique':>6s} {'max std':>8s} "
        f"{'median ms':>9s} {'p90 ms':>7s} {'iters':>5s} {'vs A':>5s} {'base z':>6s}"
    )
    lines = [head, "-" * len(head)]
    rel = summary.get("relative_time", {})
    for run in summary["runs"]:
        for t, r in run["tasks"].items():
            std = "-" if r["max_std"] is None else f"{r['max_std']:.1e}"
            ratio = rel.get(run["config"], {}).get(run["variant"], {}).get(t)
            z = r["best_base_height_m"]
            lines.append(
                f"{run['config']:3s} {run['variant']:>3s} {t:16s} {r['success_rate']:7.0%} {r['best_rate']:6.0%} "
                f"{'yes' if r['unique'] else 'no':>6s} {std:>8s} {r['median_time_s'] * 1e3:9.1f} "
                f"{r['p90_time_s'] * 1e3:7.1f} {r['median_iterations']:5.0f} "
                f"{'-' if ratio is None else f'{ratio:.2f}':>5s} {'-' if z is None else f'{z:.3f}':>6s}"
            )
    for c, per_variant in rel.items():
        for v, per_task in per_variant.items():
            if per_task and c != "A":
                med = float(np.median(list(per_task.values())))
                lines.append(f"{c} / A, variant {v}: median time ratio over tasks {med:.2f}×")
    return "\n".join(lines)
