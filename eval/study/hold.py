"""PyBullet hold test of a study's reported optima: the best optimum per task and model of one variant.

    hold = hold_study(convergence_summary, variant="III", workers=2)
    hold["models"]["joint"]["hold_rate"], hold["models"]["joint"]["tasks"]["standing"]["passed"]

For every run of `variant` in a convergence summary (`eval.study.convergence`), and every task whose row names a
`best_seed`, the start that reached the run's lowest objective is solved again (random starts are deterministic;
`solvers.batch.solve_many`, the whole `Solution` kept) and checked by `eval.verify.verify_solution` (PyBullet
DIRECT, 2 s, the task's μ). `reproduced` says whether the re-solve reached the summary's `lowest_objective`
within `SAME_OBJECTIVE_TOL`; the hold rate counts the tasks whose optimum passes every criterion.
"""

from __future__ import annotations

from typing import Any

from eval.study.convergence import SAME_OBJECTIVE_TOL, STUDY_SCHEMA
from solvers import canonical_task
from solvers.batch import SolveJob, solve_many
from solvers.errors import StudyInputError
from solvers.solution import Solution

HOLD_SCHEMA = "mol_env.study_hold/1"


def best_optimum_jobs(summary: dict[str, Any], variant: str = "III") -> list[SolveJob]:
    """One job per (model, task) of `variant` in `summary`: the random start of the row's `best_seed`, ids
    "model/variant/task/seed".

    Raises:
        StudyInputError: the summary has no run of `variant`, or its rows have no `best_seed` (a summary written
            before the field existed: re-summarise its run with `mol-env study convergence --from-chunks DIR`).
    """
    if not isinstance(summary, dict) or summary.get("schema") != STUDY_SCHEMA:
        raise StudyInputError(
            f"the hold test needs a {STUDY_SCHEMA} summary (mol-env study convergence --json), got "
            f"{summary.get('schema') if isinstance(summary, dict) else type(summary).__name__!r}"
        )
    runs = [r for r in summary["runs"] if r["variant"] == variant]
    if not runs:
        raise StudyInputError(
            f"the convergence results have no variant {variant} run; "
            f"run mol-env study convergence --variant {variant} --json ..."
        )
    jobs = []
    for run in runs:
        for task, row in run["tasks"].items():
            if "best_seed" not in row:
                raise StudyInputError(
                    "the convergence results name no best_seed per task (written by an older version); "
                    "re-summarise the run: mol-env study convergence --from-chunks OUT_DIR --json FILE"
                )
            if row["best_seed"] is not None:
                seed = int(row["best_seed"])
                jobs.append(
                    SolveJob.make(
                        f"{run['model']}/{variant}/{task}/{seed}",
                        canonical_task(task),
                        variant,
                        seed,
                        model=run["model"],
                    )
                )
    return jobs


def hold_study(
    summary: dict[str, Any],
    variant: str = "III",
    *,
    workers: int | None = None,
    backend: str = "process",
    progress: bool = False,
) -> dict[str, Any]:
    """{schema, variant, models: {model: {hold_rate, passed, tested, tasks: {task: row}}}}; a row holds seed,
    objective (of the re-solve), study_objective, reproduced, success, passed and failed (criteria names)."""
    from eval.verify import verify_solution

    lowest = {
        (r["model"], t): row.get("lowest_objective")
        for r in summary["runs"]
        for t, row in r["tasks"].items()
        if r["variant"] == variant
    }
    jobs = best_optimum_jobs(summary, variant)
    records = solve_many(jobs, workers=workers, backend=backend, keep=["solution"], progress=progress)  # type: ignore[arg-type]
    models: dict[str, dict[str, Any]] = {}
    for rec in records:
        model, _, task, seed = str(rec["id"]).split("/")
        sol = Solution.from_dict(rec["solution"])
        report = verify_solution(sol)
        study = lowest.get((model, task))
        row = {
            "seed": int(seed),
            "objective": rec["objective"],
            "study_objective": study,
            "reproduced": bool(
                study is not None
                and rec["objective"] is not None
                and abs(rec["objective"] - study) <= SAME_OBJECTIVE_TOL
            ),
            "success": rec["success"],
            "passed": bool(report.passed),
            "failed": report.failed,
        }
        models.setdefault(model, {"tasks": {}})["tasks"][task] = row
    for m in models.values():
        rows = m["tasks"].values()
        m["tested"] = len(rows)
        m["passed"] = sum(r["passed"] for r in rows)
        m["hold_rate"] = m["passed"] / m["tested"] if m["tested"] else None
    return {"schema": HOLD_SCHEMA, "variant": variant, "models": models}


def format_hold(hold: dict[str, Any]) -> str:
    """One line per model and task: seed, objective, PASS or the failed criteria; then the hold rate."""
    lines = []
    for model, m in hold["models"].items():
        for task, r in m["tasks"].items():
            verdict = "PASS" if r["passed"] else "FAIL (" + ", ".join(r["failed"]) + ")"
            again = "" if r["reproduced"] else f" (study: {r['study_objective']})"
            lines.append(f"{model:7s} {task:16s} seed {r['seed']:5d} objective {r['objective']:.6f}{again}  {verdict}")
        lines.append(f"{model}: {m['passed']} of {m['tested']} hold (variant {hold['variant']})")
    return "\n".join(lines)
