"""Datasets of solved tasks for the learned warm-starter: generation (`generate_dataset`) and loading.

    summary = generate_dataset("data/", families="all", n_tasks=400, starts=4, workers=2)  # rerun = resume
    data = load_dataset("data/")                  # validated; data["standing"]["x"], data.metadata
    ok = data.successful()["standing"]            # only the tasks some start solved

Task i of family f (f's index in `solvers.tasks.sampling.family_names()`, so a subset of families draws the same
tasks) is `TaskSampler(f, ranges).sample(np.random.default_rng([seed, f_index, i]))`: it depends on neither
`n_tasks` nor the worker count. Each task is solved in variant III from `starts` random starts; start k's seed
is `start_seed(seed, f_index, i, k)` (a 63-bit hash, distinct per (task, k)). Every solve goes through
`solvers.batch.solve_many` with its chunk store in `<out>/runs`, so a run killed at any point (also `kill -9`)
resumes on rerun with nothing lost or duplicated, and another command into the same folder is refused
(`BatchMismatchError`, or `DatasetMismatchError` once the dataset is finished). Per task the best successful
start (lowest objective) is kept with the statistics of all K starts; the format is in
`training.dataset_store`. The shards are written first, `metadata.json` last (by rename); then `runs/` is
deleted unless `keep_runs` (it holds every start's x and multipliers as JSON: about 8 kB per start).

The folder is owned (`training.owned_folder`, docs/data-safety.md): `.mol_env-dataset.json` lists every file the
tool wrote, and only those are ever overwritten or deleted; a non-empty folder without it is refused unless
`force`. One lock (`.mol_env-dataset.lock`) is held from the first check to the last write, so a second run into
the same folder is refused (`FolderBusyError`) instead of racing this one.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from solvers.errors import BatchMismatchError
from solvers.robots.model import LIMB_NAMES
from training.dataset_checks import legacy_dataset_files
from training.dataset_store import (
    DATASET_SCHEMA,
    METADATA_FILE,
    SAME_OBJECTIVE_TOL,
    Dataset,
    FamilyData,
    current_code,
    family_layout,
    load_dataset,
    read_metadata,
    resolve_families,
    write_metadata,
    write_shard,
)
from training.dataset_summary import DatasetSummary, format_stats
from training.errors import DatasetError, DatasetMismatchError
from training.owned_folder import OwnedFolder
from training.run_estimate import RunEstimate, check_disk, dataset_estimate

__all__ = [
    "DEFAULT_CHUNK_TASKS",
    "Dataset",
    "DatasetSummary",
    "FamilyData",
    "format_stats",
    "generate_dataset",
    "load_dataset",
    "start_seed",
    "task_rng",
]

VARIANT = "III"
DEFAULT_CHUNK_TASKS = 4  # tasks per chunk of solve_many (each chunk holds their K starts): the unit of resumption


def task_rng(seed: int, family_index: int, i: int) -> np.random.Generator:
    """The generator that draws task i of the family with index `family_index`."""
    return np.random.default_rng([seed, family_index, i])


def start_seed(seed: int, family_index: int, i: int, k: int) -> int:
    """The random-start seed of start k of task i: a 63-bit hash of (seed, family index, i, k)."""
    word = np.random.SeedSequence([seed, family_index, i, k, 1]).generate_state(1, np.uint64)[0]
    return int(word >> np.uint64(1))


def generate_command(config: dict[str, Any], out: str | Path) -> str:
    """The `mol-env data generate` command line of `config` into `out`."""
    from solvers.tasks.sampling import family_names

    fams = "all" if config["families"] == family_names() else ",".join(config["families"])
    robot = f"--robot {config['robot']} " if "robot" in config else ""
    return (
        f"mol-env data generate {robot}--family {fams} --n-tasks {config['n_tasks']} --starts {config['starts']} "
        f"--ranges {config['ranges']} --seed {config['seed']} --out {out}"
    )


def _versions() -> dict[str, str]:
    import importlib.metadata
    import platform

    out = {"python": platform.python_version()}
    for dist in ("mol_env", "numpy", "casadi"):
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            out[dist] = "unknown"
    return out


# -- generation -----------------------------------------------------------------------------------------------
def _check_args(n_tasks: int, starts: int, seed: int, ranges: str, chunk_size: int, backend: str) -> None:
    from solvers.tasks.sampling import RANGE_SETTINGS

    for name, v, low in (
        ("n_tasks", n_tasks, 1),
        ("starts", starts, 1),
        ("seed", seed, 0),
        ("chunk_size", chunk_size, 1),
    ):
        if not isinstance(v, int) or isinstance(v, bool) or v < low:
            raise DatasetError(f"{name} must be an int >= {low}, got {v!r}")
    if ranges not in RANGE_SETTINGS:
        raise DatasetError(f"ranges must be one of {list(RANGE_SETTINGS)}, got {ranges!r}")
    if backend not in ("process", "serial", "ray"):
        raise DatasetError(f"backend must be 'process', 'serial' or 'ray', got {backend!r}")


def _nan(*shape: int) -> np.ndarray:
    return np.full(shape, np.nan)


def family_arrays(tasks: Sequence[Any], records: Sequence[dict[str, Any]], starts: int, sizes: dict[str, int]) -> dict:
    """The shard arrays of one family from its tasks and their `solve_many` records (task-major, K per task)."""
    from mol_env.encoding import encode_task

    n, nx, ng = len(tasks), sizes["n_variables"], sizes["n_constraints"]
    out: dict[str, Any] = {
        "task_index": np.arange(n, dtype=np.int64),
        "task_json": np.array([json.dumps(t.to_dict(), allow_nan=False) for t in tasks], dtype=np.str_),
        "encoding": np.stack([encode_task(t) for t in tasks]).astype(np.float32).reshape(n, -1),
        "objective": _nan(n),
        "best_start": np.full(n, -1, np.int64),
        "best_seed": np.full(n, -1, np.int64),
        "x": _nan(n, nx),
        "lam_g": _nan(n, ng),
        "lam_x": _nan(n, nx),
        "base": _nan(n, 3),
        "torso_frame": _nan(n, 3, 3),
        "joints": _nan(n, 4, 3, 3),
        "at_best": _nan(n),
    }
    rows = [list(records[i * starts : (i + 1) * starts]) for i in range(n)]

    def per_start(key: str, default: Any, dtype: Any) -> np.ndarray:
        vals = [[default if r.get(key) is None else r[key] for r in row] for row in rows]
        return np.array(vals, dtype=dtype).reshape(n, starts)

    out["start_seed"] = per_start("seed", -1, np.int64)
    out["start_success"] = per_start("success", False, bool)
    out["start_objective"] = per_start("objective", np.nan, np.float64)
    out["start_iterations"] = per_start("iterations", 0, np.int64)
    out["start_ipopt_time_s"] = per_start("ipopt_time_s", np.nan, np.float64)
    out["start_solve_time_s"] = per_start("solve_time_s", np.nan, np.float64)
    out["start_status"] = np.array([[str(r.get("status")) for r in row] for row in rows], dtype=np.str_).reshape(
        n, starts
    )
    ok = out["start_success"] & np.isfinite(out["start_objective"])
    out["success"] = ok.any(axis=1)
    status = []
    for i in range(n):
        if not out["success"][i]:
            status.append(out["start_status"][i, 0])
            continue
        obj = np.where(ok[i], out["start_objective"][i], np.inf)
        k = int(np.argmin(obj))
        r = rows[i][k]
        x, lam_g, lam_x = (
            np.asarray(r[key] if r.get(key) is not None else [], float) for key in ("x", "lam_g", "lam_x")
        )
        if x.shape != (nx,) or lam_g.shape != (ng,) or lam_x.shape != (nx,):
            raise DatasetError(f"task {r['id']!r}: the best start's x / multipliers do not fit the stage-I layout")
        out["objective"][i], out["best_start"][i], out["best_seed"][i] = obj[k], k, r["seed"]
        out["x"][i], out["lam_g"][i], out["lam_x"][i] = x, lam_g, lam_x
        out["base"][i], out["torso_frame"][i] = r["base"], r["torso_frame"]
        out["joints"][i] = [r["joints"][name] for name in LIMB_NAMES]
        out["at_best"][i] = float(np.sum(ok[i] & (np.abs(out["start_objective"][i] - obj[k]) <= SAME_OBJECTIVE_TOL)))
        out["at_best"][i] /= starts
        status.append(str(r["status"]))
    out["status"] = np.array(status, dtype=np.str_).reshape(n)
    return out


def _folder_bytes(folder: Path) -> int:
    return sum(p.stat().st_size for p in folder.rglob("*") if p.is_file()) if folder.is_dir() else 0


def _write_shards(
    out: Path,
    names: Sequence[str],
    tasks: dict[str, list[Any]],
    records: Sequence[dict[str, Any]],
    starts: int,
    layouts: dict[str, tuple[dict[str, Any], dict[str, int]]],
) -> tuple[dict[str, dict[str, Any]], dict[str, dict[str, Any]]]:
    """Write one shard per family from the family-major `records`; return the metadata entries and the stats."""
    entries, stats = {}, {}
    for fi, f in enumerate(names):
        n = len(tasks[f])
        arrays = family_arrays(tasks[f], records[fi * n * starts : (fi + 1) * n * starts], starts, layouts[f][1])
        path = out / f"{f}.npz"
        digest = write_shard(path, arrays)
        stats[f] = FamilyData(f, arrays).stats()
        entries[f] = {
            "shard": path.name,
            "sha256": digest,
            "bytes": path.stat().st_size,
            "n_tasks": n,
            "n_success": stats[f]["n_success"],
            "layout": layouts[f][0],
            "sizes": layouts[f][1],
        }
    return entries, stats


def solver_metadata() -> dict[str, Any]:
    """How a dataset's tasks were solved: variant, formulation, IPOPT options, weights, friction model, torque
    limits and the tolerances (the "solver" block of every dataset's metadata)."""
    from solvers.ipopt import DEFAULT_IPOPT, RESIDUAL_TOL
    from solvers.nlp.objective import ObjectiveWeights

    return {
        "variant": VARIANT,
        "model": "vector",
        "ipopt_options": DEFAULT_IPOPT,
        "weights": ObjectiveWeights().to_dict(),
        "friction": "inscribed",
        "torque_limits": False,
        "residual_tol": RESIDUAL_TOL,
        "same_objective_tol": SAME_OBJECTIVE_TOL,
    }


def _metadata(
    config: dict[str, Any],
    out: Path,
    entries: dict[str, Any],
    stats: dict[str, dict[str, Any]],
    n_solves: int,
    robot: Any = None,
) -> dict[str, Any]:
    """The metadata of a finished dataset (without its "times" and "runs"); `robot`: its `RobotModel`."""
    from solvers.tasks.sampling import RANGES

    return {
        "schema": DATASET_SCHEMA,
        "config": config,
        "command": generate_command(config, out),
        **current_code(robot),
        "versions": _versions(),
        "solver": solver_metadata(),
        "seeds": {
            "seed": config["seed"],
            "task": "np.random.default_rng([seed, family_index, i])",
            "start": "SeedSequence([seed, family_index, i, k, 1]).generate_state(1, uint64)[0] >> 1",
        },
        "ranges": {"setting": config["ranges"], "bands": asdict(RANGES[config["ranges"]])},
        "families": entries,
        "counts": {
            "n_tasks": sum(s["n_tasks"] for s in stats.values()),
            "n_success": sum(s["n_success"] for s in stats.values()),
            "n_solves": n_solves,
        },
    }


def generate_dataset(
    out_dir: str | Path,
    families: str | Sequence[str] = "all",
    n_tasks: int = 10,
    starts: int = 4,
    ranges: str = "default",
    seed: int = 0,
    workers: int | None = None,
    backend: str = "process",
    chunk_size: int = DEFAULT_CHUNK_TASKS,
    progress: bool = True,
    keep_runs: bool = False,
    force: bool = False,
    on_estimate: Callable[[RunEstimate], None] | None = None,
    robot: str = "coman",
) -> DatasetSummary:
    """Sample `n_tasks` tasks per family, solve each from `starts` random starts (variant III) and write the
    dataset into `out_dir` (see the module docstring; format in `training.dataset_store`).

    Args:
        families: "all" or family names (a list, or one comma-separated string).
        ranges: the family ranges, "default", "wide" or "held_out" (`solvers.tasks.sampling`).
        seed: the dataset's seed (>= 0); tasks and starts derive from it (`task_rng`, `start_seed`).
        workers, backend: of `solve_many` ("process" by default, with all cores; "serial"; "ray").
        chunk_size: tasks per chunk (the unit of work and of resumption), each with its K starts.
        progress: show solve_many's progress bar on stderr.
        keep_runs: keep `<out_dir>/runs` (every start's record) after the shards are written.
        force: write into a non-empty folder that mol-env did not write (`training.owned_folder`); even then
            nothing in it that mol-env did not write is deleted or overwritten.
        on_estimate: called with the run's size (`training.run_estimate`) before any solve.
        robot: the robot the tasks are placed for and solved on, as `solvers.robots.load_robot` takes it ("coman",
            a catalog name such as "g1", or a URDF path); the metadata records its fingerprint, so the dataset is
            loaded (and trained on) only for that robot. Other than "coman", the config records it too.
    Raises:
        ForeignFolderError: `out_dir` is not empty and mol-env did not write it (without `force`), or a file the
            dataset needs (a shard, metadata.json, runs/) exists there and is not mol-env's.
        FolderBusyError: another run holds `out_dir`'s lock (it covers the whole run, check to finish).
        DatasetMismatchError: `out_dir` holds a finished dataset of another command.
        BatchMismatchError: `out_dir/runs` holds an unfinished generation of another command.
        DatasetError: the disk cannot hold the run (`check_disk`), or a bad argument.
    """
    t0 = time.perf_counter()
    names = resolve_families(families)
    _check_args(n_tasks, starts, seed, ranges, chunk_size, backend)
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise DatasetError(f"--out {out} is a file; give a folder (it is created when missing)")
    config = {
        "families": names,
        "n_tasks": n_tasks,
        "starts": starts,
        "ranges": ranges,
        "seed": seed,
        "variant": VARIANT,
        "model": "vector",
    }
    if robot != "coman":  # coman's configs stay as they were (a rerun of an earlier dataset still resumes it)
        config["robot"] = str(robot)
    folder = OwnedFolder(out, "dataset", legacy=legacy_dataset_files)
    folder.check(force)
    estimate = dataset_estimate(len(names), n_tasks, starts, 1 if backend == "serial" else workers)
    if not folder.owns(RUNS) and not (out / METADATA_FILE).exists():  # a new run: will the disk hold it?
        check_disk(estimate, out)
    with folder.locked():  # the whole run: a second run into this folder is refused until this one is done
        folder.claim()
        if (out / METADATA_FILE).exists():
            if not folder.owns(METADATA_FILE):
                folder.will_write(METADATA_FILE)  # raises: not mol-env's
            return _finished(out, config, folder, keep_runs, t0)
        if on_estimate is not None:
            on_estimate(estimate)
        return _generate(out, folder, config, workers, backend, chunk_size, progress, keep_runs, t0)


RUNS = "runs"  # the chunk store of solve_many inside a dataset folder (deleted at the end unless keep_runs)


def _generate(
    out: Path,
    folder: OwnedFolder,
    config: dict[str, Any],
    workers: int | None,
    backend: str,
    chunk_size: int,
    progress: bool,
    keep_runs: bool,
    t0: float,
) -> DatasetSummary:
    """Solve, write the shards, then metadata.json (atomically, last), then delete runs/; under the folder's lock."""
    from solvers.batch import SolveJob, solve_many
    from solvers.robots import load_robot
    from solvers.tasks.sampling import TaskSampler, family_names

    names, n_tasks, starts, ranges, seed = (config[k] for k in ("families", "n_tasks", "starts", "ranges", "seed"))
    spec = config.get("robot", "coman")
    robot = load_robot(spec)
    runs = folder.will_write(RUNS)
    for f in names:
        folder.will_write(f"{f}.npz")  # before any work: a file of that name that is not mol-env's is refused now
    folder.will_write(METADATA_FILE)
    index = {f: family_names().index(f) for f in names}
    layouts = {f: family_layout(f, robot) for f in names}
    samplers = {f: TaskSampler(f, ranges, robot=robot) for f in names}
    tasks = {f: [samplers[f].sample(task_rng(seed, index[f], i)) for i in range(n_tasks)] for f in names}
    jobs = []
    for f in names:
        for i, task in enumerate(tasks[f]):
            d = task.to_dict()
            seeds = [start_seed(seed, index[f], i, k) for k in range(starts)]
            jobs += [SolveJob(f"{f}/{i}/{k}", d, VARIANT, s, robot=spec) for k, s in enumerate(seeds)]
    if len({j.seed for j in jobs}) != len(jobs):  # a 63-bit collision: never seen, but a dataset must not hide one
        raise DatasetError("two random starts drew the same seed; choose another --seed")
    solved: list[int] = []
    try:
        records = solve_many(
            jobs,
            workers=workers,
            backend=backend,  # type: ignore[arg-type]
            out_dir=runs,
            chunk_size=chunk_size * starts,
            keep=("x", "multipliers"),
            progress=progress,
            on_chunk=lambda k, r: solved.append(k),
        )
    except BatchMismatchError as e:
        raise BatchMismatchError(
            f"{e} — {runs} is an unfinished generation of another command (or of this one with another "
            "--chunk-size): rerun that command to resume it, or choose another --out"
        ) from None
    meta_families, stats = _write_shards(out, names, tasks, records, starts, layouts)
    for f in names:
        meta_families[f]["family_index"] = index[f]
    runs_bytes = _folder_bytes(runs)
    solve_time = float(sum(r.get("solve_time_s") or 0.0 for r in records))
    wall = time.perf_counter() - t0
    meta = _metadata(config, out, meta_families, stats, len(jobs), robot)
    meta["times"] = {"wall_time_s_last_call": wall, "solve_time_s_total": solve_time}
    meta["runs"] = {"bytes": runs_bytes, "kept": keep_runs}
    write_metadata(out, meta)  # last, by rename: its presence marks a finished dataset
    if not keep_runs:
        folder.remove(RUNS)
    n_chunks = -(-len(jobs) // (chunk_size * starts))
    return DatasetSummary(
        str(out),
        config,
        stats,
        len(jobs),
        n_chunks,
        len(solved),
        wall,
        solve_time,
        runs_bytes,
        keep_runs,
        already_complete=False,
    )


def _finished(out: Path, config: dict[str, Any], folder: OwnedFolder, keep_runs: bool, t0: float) -> DatasetSummary:
    """The summary of a folder that holds a finished dataset of `config` (validated), else a mismatch error."""
    meta = read_metadata(out)
    found = meta.get("config")
    if found != config:
        diffs = (
            [
                f"{k}: folder {found.get(k)!r}, now {config.get(k)!r}"
                for k in {**found, **config}
                if found.get(k) != config.get(k)
            ]
            if isinstance(found, dict)
            else []
        )
        raise DatasetMismatchError(
            f"{out} holds another finished dataset ({'; '.join(diffs) or 'unreadable config'}); choose another --out "
            "or remove the folder"
        )
    from solvers.robots import load_robot

    ds = load_dataset(out, robot=load_robot(config.get("robot", "coman")))
    if not keep_runs:
        folder.remove(RUNS)
    runs = out / RUNS
    n_jobs = config["n_tasks"] * config["starts"] * len(config["families"])
    return DatasetSummary(
        str(out),
        config,
        ds.stats(),
        n_jobs,
        0,
        0,
        time.perf_counter() - t0,
        float(meta["times"]["solve_time_s_total"]),
        int(meta["runs"]["bytes"]),
        runs.exists(),
        already_complete=True,
    )
