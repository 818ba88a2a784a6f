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

Each row also names `lowest_objective` and `best_seed` (the row's own lowest objective and the start that
reached it, to re-solve it) and `distinct_objectives` (how many distinct optima, 1e-5 apart, the successful
starts reached). `trial_row` is the summary of one group of trials; the perturbation and objective studies
reuse it. `summary_from_chunks` re-summarises a finished run's output folder without solving.

`ratios` holds, per variant and task, the joint / vector ratio of the median times and iterations when both
models ran.
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from solvers import canonical_task
from solvers.batch import SolveJob, solve_many
from solvers.batch.store import CHUNK_SCHEMA, MANIFEST_SCHEMA
from solvers.errors import MolEnvError, StudyInputError
from solvers.jsonio import read_json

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


def posture_vector(record: dict[str, Any]) -> np.ndarray:
    """The SI joint positions [m] of a result record (every limb's root, middle and end joint), flat."""
    return np.concatenate([np.asarray(record["joints"][n], dtype=float).reshape(-1) for n in sorted(record["joints"])])


def distinct_objectives(values: Sequence[float], tol: float = SAME_OBJECTIVE_TOL) -> int:
    """How many distinct values `values` holds: sorted, each group starts at its lowest value and holds the values
    within `tol` of it (so that a spread of values does not chain into one group)."""
    count, start = 0, -np.inf
    for v in np.sort(np.asarray(values, dtype=float)):
        if v - start > tol:
            count, start = count + 1, v
    return count


def trial_row(records: Sequence[dict[str, Any]], best: float) -> dict[str, Any]:
    """The summary of one group of trials (one task, model or configuration, variant): the keys of the module
    docstring, plus `best_objective` (= `best`, the reference for `best_rate`), `lowest_objective` and `best_seed`
    (this group's lowest successful objective and the seed that reached it; None without success) and
    `distinct_objectives` (among its successes)."""
    rs = list(records)
    ok = [r for r in rs if r["success"]]
    times = [r["ipopt_time_s"] if r["ipopt_time_s"] is not None else r["solve_time_s"] for r in rs]
    std = float(np.max(np.std(np.stack([posture_vector(r) for r in ok]), axis=0))) if len(ok) > 1 else None
    lowest = min(ok, key=lambda r: (r["objective"], r["seed"]), default=None)
    return {
        "trials": len(rs),
        "success_rate": len(ok) / len(rs) if rs else None,
        "best_objective": None if not np.isfinite(best) else float(best),
        "best_rate": sum(abs(r["objective"] - best) <= SAME_OBJECTIVE_TOL for r in ok) / len(rs) if rs else None,
        "max_std": std,
        "unique": bool(std is not None and std < UNIQUE_STD),
        "median_time_s": float(np.median(times)) if times else None,
        "p90_time_s": float(np.percentile(times, 90)) if times else None,
        "median_iterations": float(np.median([r["iterations"] for r in rs])) if rs else None,
        "best_seed": None if lowest is None else lowest["seed"],
        "lowest_objective": None if lowest is None else float(lowest["objective"]),
        "distinct_objectives": distinct_objectives([r["objective"] for r in ok]),
    }


def group_records(records: Sequence[dict[str, Any]]) -> dict[tuple[str, str, str], list[dict[str, Any]]]:
    """Records of ids "group/variant/task/trial" keyed by (group, variant, task), in record order."""
    by_key: dict[tuple[str, str, str], list[dict[str, Any]]] = {}
    for r in records:
        m, v, t, _ = str(r["id"]).split("/")
        by_key.setdefault((m, v, t), []).append(r)
    return by_key


def summarise(
    records: Sequence[dict[str, Any]], models: Sequence[str], variants: Sequence[str], tasks: Sequence[str]
) -> dict[str, Any]:
    """The study's JSON (see the module docstring) from `solve_many` records of `convergence_jobs` (or of any
    jobs with ids "model/variant/task/trial" whose models share their optima)."""
    by_key = group_records(records)
    best = {
        (v, t): min(
            (r["objective"] for m in models for r in by_key.get((m, v, t), []) if r["success"]), default=float("nan")
        )
        for v in variants
        for t in tasks
    }
    runs = [
        {"model": m, "variant": v, "tasks": {t: trial_row(by_key.get((m, v, t), []), best[(v, t)]) for t in tasks}}
        for m in models
        for v in variants
    ]
    return {"schema": STUDY_SCHEMA, "runs": runs, "ratios": model_ratios(runs, models, variants, tasks)}


def model_ratios(
    runs: Sequence[dict[str, Any]], models: Sequence[str], variants: Sequence[str], tasks: Sequence[str]
) -> dict[str, dict[str, dict[str, float]]]:
    """Per variant and task, the joint / vector ratio of the median IPOPT times and iterations (when both ran)."""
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
    return ratios


def records_from_chunks(folder: str | Path) -> list[dict[str, Any]]:
    """Every result record of a finished `solve_many` output folder (its manifest and chunk files), in job order.

    Raises:
        StudyInputError: no manifest, a chunk missing (the run did not finish: rerun its command with the same
            `--out` to complete it) or a file that is not a chunk of this run.
    """
    folder = Path(folder)
    manifest_path = folder / "manifest.json"
    if not manifest_path.is_file():
        raise StudyInputError(f"{folder} has no manifest.json: it is not an output folder of solve_many (--out)")
    manifest = read_json(manifest_path, "batch manifest", StudyInputError)
    if manifest.get("schema") != MANIFEST_SCHEMA:
        raise StudyInputError(f"{manifest_path} is not a {MANIFEST_SCHEMA} manifest")
    records: list[dict[str, Any]] = []
    for k in range(int(manifest["n_chunks"])):
        path = folder / f"chunk-{k:05d}.json"
        if not path.is_file():
            raise StudyInputError(
                f"{path} is missing: the run in {folder} did not finish; rerun its command with the same --out"
            )
        chunk = read_json(path, "batch chunk", StudyInputError)
        if chunk.get("schema") != CHUNK_SCHEMA or chunk.get("chunk") != k:
            raise StudyInputError(f"{path} is not chunk {k} of a {CHUNK_SCHEMA} run")
        records.extend(chunk["results"])
    if len(records) != manifest["n_jobs"]:
        raise StudyInputError(f"{folder}: {len(records)} results for {manifest['n_jobs']} jobs")
    return records


def summary_from_chunks(folder: str | Path) -> dict[str, Any]:
    """The convergence summary of a finished run's output folder (`--out`), without solving; models, variants,
    tasks and seeds are read from the record ids "model/variant/task/seed"."""
    records = records_from_chunks(folder)
    keys = group_records(records)
    models = list(dict.fromkeys(m for m, _, _ in keys))
    variants = list(dict.fromkeys(v for _, v, _ in keys))
    tasks = list(dict.fromkeys(t for _, _, t in keys))
    seeds = sorted({int(r["seed"]) for r in records})
    out = summarise(records, models, variants, tasks)
    out["settings"] = {
        "trials": len(seeds),
        "seed0": seeds[0],
        "models": models,
        "variants": variants,
        "tasks": tasks,
        "from_chunks": str(folder),
    }
    return out


def run_study_jobs(
    jobs: Sequence[SolveJob],
    workers: int | None,
    backend: str,
    out_dir: str | Path | None,
    progress: bool,
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """The studies' common run: `solve_many` on `jobs` (resumable with `out_dir`), and the settings it adds:
    backend, workers, wall time [s] (including chunks read back from out_dir) and the machine's 1-min load
    average before / after."""
    load0, t0 = os.getloadavg()[0], time.perf_counter()
    records = solve_many(jobs, workers=workers, backend=backend, out_dir=out_dir, progress=progress)  # type: ignore[arg-type]
    run = {
        "backend": backend,
        "workers": workers,
        "wall_time_s": time.perf_counter() - t0,
        "load_average": [load0, os.getloadavg()[0]],
    }
    return records, run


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
    records, run = run_study_jobs(jobs, workers, backend, out_dir, progress)
    out = summarise(records, models, variants, tasks)
    out["settings"] = {
        "trials": trials,
        "seed0": seed0,
        "models": list(models),
        "variants": list(variants),
        "tasks": list(tasks),
        **run,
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
