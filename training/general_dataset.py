"""Datasets of the general generator's tasks (`mol-env data generate --family general`): solved in blocks, resumable,
with memory flat in the number of tasks.

    summary = generate_general_dataset("data/general", split="train", n_tasks=10_000, starts=4, workers=2)
    ds = load_general_dataset("data/general")            # training.general_store: ds.task(i), ds.x(i), ds.layout(key)

Task i is `GeneralTaskSampler(coman(), split).sample(task_rng(seed, SPLIT_INDEX[split], i))`: it depends on
neither `n_tasks`, the block size nor the worker count. Start k's seed is `start_seed(seed, SPLIT_INDEX[split], i,
k)` (`training.dataset`). Each task is solved in variant III from `starts` random starts through
`solvers.batch.solve_many`; the best successful start is kept (its x and multipliers, in its structure's layout).

Blocks of `block_tasks` consecutive tasks are generated, solved, written as one shard and forgotten, one after the
other: a block's jobs, records and arrays are the run's largest objects, so the peak memory does not grow with
`n_tasks` (the summary keeps 37 bytes of statistics per task and 33 per start). Block b's chunk store is
`runs/block-NNNNN`; after its shard `general-NNNNN.npz` is written (atomically), `runs/block-NNNNN.json` records
it, then the chunk store is deleted. A rerun skips the recorded blocks, resumes the block in progress from its
chunks (also after `kill -9`), and refuses a folder of another command (`runs/general.json` holds the config).
`metadata.json` is written last; then `runs/` is deleted unless `keep_runs`. The folder rules (owned, one lock)
are the family datasets' (`training.dataset`).
"""

from __future__ import annotations

import json
import shutil
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from solvers.atomic import write_text_atomic
from solvers.errors import BatchMismatchError
from solvers.robots.model import LIMB_NAMES
from training.dataset import RUNS, VARIANT, _versions, family_arrays, solver_metadata, start_seed, task_rng
from training.dataset_checks import legacy_dataset_files
from training.dataset_store import (
    METADATA_FILE,
    current_code,
    file_sha256,
    write_metadata,
    write_shard,
)
from training.dataset_summary import DatasetSummary
from training.errors import DatasetError, DatasetMismatchError
from training.general_store import GENERAL_SCHEMA, load_general_dataset, shard_name, structure_layout
from training.owned_folder import OwnedFolder
from training.run_estimate import RunEstimate, check_disk, dataset_estimate

__all__ = ["DEFAULT_BLOCK_TASKS", "SPLIT_INDEX", "general_arrays", "general_tasks", "generate_general_dataset"]

SPLIT_INDEX = {"train": 100, "held_out": 101}  # the "family index" of the seeds (the six families use 0–5)
DEFAULT_BLOCK_TASKS = 512  # a block's records (~15 kB each with x and multipliers) are the run's largest object
SUMMARY_KEYS = ("structure", "success", "objective", "at_best", "start_success", "start_iterations")
SUMMARY_KEYS += ("start_ipopt_time_s", "start_objective", "start_solve_time_s")


def general_tasks(split: str, seed: int, first: int, n: int, robot: Any = None) -> list[Any]:
    """Tasks first … first + n − 1 of the general generator's `split` (module docstring) for `robot` (default
    coman(), the robot of the datasets); another `seed` than a dataset's gives unseen tasks of the same split."""
    from solvers import coman
    from solvers.tasks.general import GeneralTaskSampler

    sampler = GeneralTaskSampler(robot or coman(), split)  # type: ignore[arg-type]
    return [sampler.sample(task_rng(seed, SPLIT_INDEX[split], i)) for i in range(first, first + n)]


def general_arrays(
    first: int,
    tasks: list[Any],
    records: list[dict[str, Any]],
    starts: int,
    layouts: dict[str, tuple[dict[str, Any], dict[str, int]]],
) -> dict[str, np.ndarray]:
    """The shard arrays of a block (`training.general_store`) of tasks first, first + 1, … from its tasks and their
    task-major records; `layouts`: {structure: (layout, sizes)} of every structure of the block."""
    from solvers.tasks.feasibility import structure_key

    keys = [structure_key(t) for t in tasks]
    out: dict[str, Any] = {}
    xs = []
    for s in sorted(set(keys)):  # rows of one structure at a time: family_arrays checks their sizes
        rows = [i for i, k in enumerate(keys) if k == s]
        recs = [r for i in rows for r in records[i * starts : (i + 1) * starts]]
        part = family_arrays([tasks[i] for i in rows], recs, starts, layouts[s][1])
        for key, value in part.items():
            if key in ("x", "lam_g", "lam_x"):
                continue
            out.setdefault(key, [None] * len(tasks))
            for j, i in enumerate(rows):
                out[key][i] = value[j]
        for j, i in enumerate(rows):
            xs.append((i, part["x"][j], part["lam_g"][j], part["lam_x"][j]))
    xs.sort(key=lambda item: item[0])
    arrays = {k: np.stack(v) if np.ndim(v[0]) else np.array(v) for k, v in out.items()}
    arrays["task_index"] = np.arange(first, first + len(tasks), dtype=np.int64)
    arrays["structure"] = np.array(keys, dtype=np.str_)
    arrays["x"] = np.concatenate([x for _, x, _, _ in xs])
    arrays["lam_x"] = np.concatenate([lx for _, _, _, lx in xs])
    arrays["lam_g"] = np.concatenate([lg for _, _, lg, _ in xs])
    arrays["x_offset"] = np.concatenate([[0], np.cumsum([len(x) for _, x, _, _ in xs])]).astype(np.int64)
    arrays["lam_g_offset"] = np.concatenate([[0], np.cumsum([len(lg) for _, _, lg, _ in xs])]).astype(np.int64)
    for key in ("task_json", "status", "start_status"):
        arrays[key] = np.asarray(arrays[key], dtype=np.str_)
    return arrays


# -- generation -----------------------------------------------------------------------------------------------
def _check(split: str, n_tasks: int, starts: int, seed: int, chunk_size: int, block_tasks: int, backend: str) -> None:
    if split not in SPLIT_INDEX:
        raise DatasetError(f"split must be one of {list(SPLIT_INDEX)}, got {split!r}")
    for name, v, low in (("n_tasks", n_tasks, 1), ("starts", starts, 1), ("seed", seed, 0)):
        if not isinstance(v, int) or isinstance(v, bool) or v < low:
            raise DatasetError(f"{name} must be an int >= {low}, got {v!r}")
    for name, v in (("chunk_size", chunk_size), ("block_tasks", block_tasks)):
        if not isinstance(v, int) or isinstance(v, bool) or v < 1:
            raise DatasetError(f"{name} must be an int >= 1, got {v!r}")
    if backend not in ("process", "serial", "ray"):
        raise DatasetError(f"backend must be 'process', 'serial' or 'ray', got {backend!r}")


def general_command(config: dict[str, Any], out: str | Path) -> str:
    """The `mol-env data generate` command line of a general dataset's `config` into `out`."""
    return (
        f"mol-env data generate --family general --ranges {config['split']} --n-tasks {config['n_tasks']} "
        f"--starts {config['starts']} --seed {config['seed']} --block-tasks {config['block_tasks']} --out {out}"
    )


def generate_general_dataset(
    out_dir: str | Path,
    split: str = "train",
    n_tasks: int = 10,
    starts: int = 4,
    seed: int = 0,
    workers: int | None = None,
    backend: str = "process",
    chunk_size: int = 4,
    block_tasks: int = DEFAULT_BLOCK_TASKS,
    progress: bool = True,
    keep_runs: bool = False,
    force: bool = False,
    on_estimate: Callable[[RunEstimate], None] | None = None,
) -> DatasetSummary:
    """Sample `n_tasks` tasks of the general generator's `split` ("train" or "held_out"), solve each from
    `starts` random starts (variant III) and write the dataset into `out_dir`, block by block (module docstring).
    The arguments and the errors are `training.dataset.generate_dataset`'s; `block_tasks` is the block size (the
    unit of memory: a rerun must give the same)."""
    t0 = time.perf_counter()
    _check(split, n_tasks, starts, seed, chunk_size, block_tasks, backend)
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise DatasetError(f"--out {out} is a file; give a folder (it is created when missing)")
    config = {
        "families": ["general"],
        "split": split,
        "ranges": split,
        "n_tasks": n_tasks,
        "starts": starts,
        "seed": seed,
        "block_tasks": block_tasks,
        "variant": VARIANT,
        "model": "vector",
    }
    folder = OwnedFolder(out, "dataset", legacy=legacy_dataset_files)
    folder.check(force)
    estimate = dataset_estimate(1, n_tasks, starts, 1 if backend == "serial" else workers)
    if not folder.owns(RUNS) and not (out / METADATA_FILE).exists():
        check_disk(estimate, out)
    with folder.locked():
        folder.claim()
        if (out / METADATA_FILE).exists():
            if not folder.owns(METADATA_FILE):
                folder.will_write(METADATA_FILE)  # raises: not mol-env's
            return _finished(out, config, folder, keep_runs, t0)
        if on_estimate is not None:
            on_estimate(estimate)
        runs = folder.will_write(RUNS)
        folder.will_write(METADATA_FILE)
        runs.mkdir(parents=True, exist_ok=True)
        _claim_config(runs, config)
        return _generate(out, folder, runs, config, workers, backend, chunk_size, progress, keep_runs, t0)


def _claim_config(runs: Path, config: dict[str, Any]) -> None:
    """Write `runs/general.json` for a new run; for a run in progress, refuse another command's."""
    path = runs / "general.json"
    if path.exists():
        try:
            found = json.loads(path.read_text())
        except (OSError, ValueError):
            found = None
        if found != config:
            raise BatchMismatchError(
                f"{runs} is an unfinished generation of another command ({found}); rerun that command to resume it, "
                "or choose another --out"
            )
        return
    write_text_atomic(path, json.dumps(config, indent=2))


def _block_entry(runs: Path, out: Path, b: int) -> dict[str, Any] | None:
    """The record of block b when its shard is written and whole, else None."""
    try:
        entry = json.loads((runs / f"block-{b:05d}.json").read_text())
    except (OSError, ValueError):
        return None
    shard = out / shard_name(b)
    if not isinstance(entry, dict) or not shard.is_file() or file_sha256(shard) != entry.get("sha256"):
        return None
    return entry


def _solve_block(
    out: Path,
    runs: Path,
    b: int,
    config: dict[str, Any],
    workers: int | None,
    backend: str,
    chunk_size: int,
    progress: bool,
    keep_runs: bool,
) -> dict[str, Any]:
    """Generate, solve and write block b; return its record (also written to `runs/block-NNNNN.json`)."""
    from solvers.batch import SolveJob, solve_many
    from solvers.tasks.feasibility import structure_key

    split, seed, starts, size = config["split"], config["seed"], config["starts"], config["block_tasks"]
    first = b * size
    n = min(size, config["n_tasks"] - first)
    tasks = general_tasks(split, seed, first, n)
    f = SPLIT_INDEX[split]
    jobs = []
    for i, task in enumerate(tasks, start=first):
        d = task.to_dict()
        jobs += [SolveJob(f"general/{i}/{k}", d, VARIANT, start_seed(seed, f, i, k)) for k in range(starts)]
    store = runs / f"block-{b:05d}"
    records = solve_many(
        jobs,
        workers=workers,
        backend=backend,  # type: ignore[arg-type]
        out_dir=store,
        chunk_size=chunk_size * starts,
        keep=("x", "multipliers"),
        progress=progress,
    )
    layouts: dict[str, tuple[dict[str, Any], dict[str, int]]] = {}
    for task in tasks:
        key = structure_key(task)
        if key not in layouts:
            layouts[key] = structure_layout(task)
    arrays = general_arrays(first, tasks, records, starts, layouts)
    path = out / shard_name(b)
    digest = write_shard(path, arrays)
    entry = {
        "shard": path.name,
        "sha256": digest,
        "bytes": path.stat().st_size,
        "first_task": first,
        "n_tasks": n,
        "n_success": int(arrays["success"].sum()),
        "solve_time_s": float(sum(r.get("solve_time_s") or 0.0 for r in records)),
        "runs_bytes": sum(p.stat().st_size for p in store.rglob("*") if p.is_file()),
        "structures": {k: {"layout": v[0], "sizes": v[1]} for k, v in layouts.items()},
    }
    write_text_atomic(runs / f"block-{b:05d}.json", json.dumps(entry))
    if not keep_runs:
        shutil.rmtree(store, ignore_errors=True)
    return entry


def _generate(
    out: Path,
    folder: OwnedFolder,
    runs: Path,
    config: dict[str, Any],
    workers: int | None,
    backend: str,
    chunk_size: int,
    progress: bool,
    keep_runs: bool,
    t0: float,
) -> DatasetSummary:
    """Every block in turn (the recorded ones skipped), then metadata.json, then runs/ deleted; under the lock."""
    n_blocks = -(-config["n_tasks"] // config["block_tasks"])
    entries, structures, solved = [], {}, 0
    summary: dict[str, list[np.ndarray]] = {k: [] for k in SUMMARY_KEYS}
    for b in range(n_blocks):
        folder.will_write(shard_name(b))
        entry = _block_entry(runs, out, b)
        if entry is None:
            entry = _solve_block(out, runs, b, config, workers, backend, chunk_size, progress, keep_runs)
            solved += 1
        structures |= entry.pop("structures")
        entries.append(entry)
        with np.load(out / entry["shard"], allow_pickle=False) as npz:  # only the small columns stay in memory
            for key in SUMMARY_KEYS:
                summary[key].append(npz[key])
    columns = {k: np.concatenate(v) for k, v in summary.items()}
    stats = _structure_stats(columns)
    runs_bytes = sum(e["runs_bytes"] for e in entries)
    solve_time = sum(e["solve_time_s"] for e in entries)
    wall = time.perf_counter() - t0
    meta = _metadata(config, out, entries, dict(sorted(structures.items())), stats)
    meta["times"] = {"wall_time_s_last_call": wall, "solve_time_s_total": solve_time}
    meta["runs"] = {"bytes": runs_bytes, "kept": keep_runs}
    write_metadata(out, meta)  # last, by rename: its presence marks a finished dataset
    if not keep_runs:
        folder.remove(RUNS)
    n_jobs = config["n_tasks"] * config["starts"]
    return DatasetSummary(
        str(out), config, stats, n_jobs, n_blocks, solved, wall, solve_time, runs_bytes, keep_runs, False
    )


def _structure_stats(columns: dict[str, np.ndarray]) -> dict[str, dict[str, Any]]:
    """`FamilyData.stats()` per structure, from the summary columns."""
    from training.dataset_store import FamilyData

    out = {}
    for key in sorted(set(str(s) for s in columns["structure"])):
        rows = columns["structure"] == key
        arrays = {k: v[rows] for k, v in columns.items()} | {"task_index": np.flatnonzero(rows)}
        out[key] = FamilyData(key, arrays).stats()
    return out


def _metadata(
    config: dict[str, Any],
    out: Path,
    entries: list[dict[str, Any]],
    structures: dict[str, Any],
    stats: dict[str, dict[str, Any]],
) -> dict[str, Any]:
    from solvers.tasks.general import HELD_OUT_STRUCTURES, RANGES

    return {
        "schema": GENERAL_SCHEMA,
        "config": config,
        "command": general_command(config, out),
        **current_code(),
        "versions": _versions(),
        "solver": solver_metadata(),
        "seeds": {
            "seed": config["seed"],
            "task": f"np.random.default_rng([seed, {SPLIT_INDEX[config['split']]}, i])",
            "start": f"SeedSequence([seed, {SPLIT_INDEX[config['split']]}, i, k, 1]).generate_state(1, uint64)[0] >> 1",
        },
        "generator": {
            "module": "solvers.tasks.general",
            "split": config["split"],
            "ranges": RANGES[config["split"]].to_dict(),
            "held_out_structures": sorted(HELD_OUT_STRUCTURES),
        },
        "shards": entries,
        "structures": structures,
        "counts": {
            "n_tasks": sum(e["n_tasks"] for e in entries),
            "n_success": sum(e["n_success"] for e in entries),
            "n_solves": config["n_tasks"] * config["starts"],
        },
        "limbs": list(LIMB_NAMES),
    }


def _finished(out: Path, config: dict[str, Any], folder: OwnedFolder, keep_runs: bool, t0: float) -> DatasetSummary:
    """The summary of a folder that holds a finished general dataset of `config` (validated), else an error."""
    ds = load_general_dataset(out)
    found = ds.metadata.get("config")
    if found != config:
        diffs = [f"{k}: folder {found.get(k)!r}, now {v!r}" for k, v in config.items() if found.get(k) != v]
        raise DatasetMismatchError(
            f"{out} holds another finished dataset ({'; '.join(diffs)}); choose another --out or remove the folder"
        )
    if not keep_runs:
        folder.remove(RUNS)
    meta = ds.metadata
    return DatasetSummary(
        str(out),
        config,
        ds.stats(),
        config["n_tasks"] * config["starts"],
        len(meta["shards"]),
        0,
        time.perf_counter() - t0,
        float(meta["times"]["solve_time_s_total"]),
        int(meta["runs"]["bytes"]),
        (out / RUNS).exists(),
        already_complete=True,
    )
