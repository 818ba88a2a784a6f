"""Solved tasks of any structure in the limbwise form: the general warm-starter's training data.

    tasks = general_tasks(seed=0, per_family=200, per_structure=150)      # six families + hand-made structures
    path = generate_general("data/general", tasks, starts=2, seed=0)      # rerun = resume (solve_many's store)
    data = load_general("data/general/general.npz")                       # GeneralData: encodings, targets, masks

Every task is solved in variant III from `starts` random starts through `solvers.batch.solve_many` (chunk store
in `<out>/runs`, so a killed run resumes); per task the best successful start is kept and mapped to the universal
blocks (`training.general.limbwise`) from its final stage's layout (built once per structure). The file
`general.npz` (`np.savez_compressed`, loaded with `allow_pickle=False`) holds, per solved task: `encoding`
(n, 56, `training.general.encoding`), `reference` (n, 3) [normalised], `x`, `lam_x`, `x_mask` (n, n_x),
`lam_g`, `g_mask` (n, n_g) (universal, world frame), `group` (the family or structure name), `task_json`,
`objective`, `iterations` (of the best start) and `meta` (JSON: the config, the universal layout, the robot's
fingerprint, the counts per group and the random-start success rate). The folder is owned
(`training.owned_folder`, tool "general-data"): a foreign non-empty folder is refused unless `force`, one lock
covers the run, the file is written atomically and once (a file of another config is refused, never
overwritten), and `runs/` is removed at the end.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from solvers.atomic import atomic_path
from solvers.robots.model import coman, robot_fingerprint
from solvers.tasks.task import Task
from training.errors import DatasetError, DatasetMismatchError
from training.general.encoding import general_encoding, reference_n
from training.general.limbwise import UNIVERSAL, to_limbwise
from training.general.structures import STRUCTURES, TRAIN_STRUCTURES, sample_structure
from training.owned_folder import OwnedFolder

GENERAL_DATA_SCHEMA = "mol_env.general_data/1"
DATA_FILE = "general.npz"
RUNS = "runs"  # solve_many's chunk store while the run lasts (removed at the end)
STRUCTURE_STREAM = 100  # structure s's tasks are drawn by default_rng([seed, 100 + s's index, i])


def general_tasks(
    seed: int,
    per_family: int,
    per_structure: int,
    ranges: str = "default",
    families: Sequence[str] | None = None,
    structures: Sequence[str] = TRAIN_STRUCTURES,
) -> list[tuple[str, Task]]:
    """(group, task): `per_family` tasks of each family (`TaskSampler(f, ranges)`, rng [seed, f's index, i], as
    `mol-env data generate` draws them) and `per_structure` of each hand-made structure."""
    from solvers.tasks.sampling import TaskSampler, family_names

    out: list[tuple[str, Task]] = []
    every = family_names()
    for f in every if families is None else families:
        sampler = TaskSampler(f, ranges)  # type: ignore[arg-type]
        out += [(f, sampler.sample(np.random.default_rng([seed, every.index(f), i]))) for i in range(per_family)]
    names = list(STRUCTURES)
    for s in structures:
        rng = [np.random.default_rng([seed, STRUCTURE_STREAM + names.index(s), i]) for i in range(per_structure)]
        out += [(s, sample_structure(s, r)) for r in rng]
    return out


GENERATOR_STREAM = 1000  # the general generator's task i is drawn by default_rng([seed, 1000, split's index, i])


def generator_tasks(seed: int, n: int, split: str = "train", robot: Any = None) -> list[tuple[str, Task]]:
    """(structure key, task): `n` tasks of the general generator (`solvers.tasks.general.GeneralTaskSampler`) on
    `split` ("train" or "held_out") for `robot` (default `coman()`), task i drawn by
    default_rng([seed, GENERATOR_STREAM, split's index, i])."""
    from solvers.tasks.general import SPLITS, GeneralTaskSampler

    sampler = GeneralTaskSampler(robot or coman(), split)  # type: ignore[arg-type]
    k = SPLITS.index(split)
    tasks = [sampler.sample(np.random.default_rng([seed, GENERATOR_STREAM, k, i])) for i in range(n)]
    return [(str(t.extra["structure"]), t) for t in tasks]


def final_layout(task: Task) -> dict[str, Any]:
    """The `nlp_layout` of variant III's final (joint-limited) stage for `task`'s structure."""
    return _layouts(task.structure, task)


_LAYOUTS: dict[Any, dict[str, Any]] = {}


def _layouts(structure: Any, task: Task) -> dict[str, Any]:
    if structure not in _LAYOUTS:
        from solvers import build_posture_nlp
        from solvers.ipopt import nlp_layout

        _LAYOUTS[structure] = json.loads(json.dumps(nlp_layout(build_posture_nlp(coman(), task, joint_limits=True))))
    return _LAYOUTS[structure]


def _start_seed(seed: int, j: int, k: int) -> int:
    return int(np.random.SeedSequence([seed, j, k, 2]).generate_state(1, np.uint64)[0] >> np.uint64(1))


def generate_general(
    out_dir: str | Path,
    tasks: Sequence[tuple[str, Task]],
    starts: int = 2,
    seed: int = 0,
    config: dict[str, Any] | None = None,
    workers: int | None = None,
    progress: bool = True,
    force: bool = False,
) -> Path:
    """Solve `tasks` (module docstring) and write `<out_dir>/general.npz`; returns its path."""
    from solvers.batch import SolveJob, solve_many

    if starts < 1:
        raise DatasetError(f"starts must be >= 1, got {starts}")
    out = Path(out_dir)
    path = out / DATA_FILE
    config = {"starts": starts, "seed": seed, "n_tasks": len(tasks), **(config or {})}
    folder = OwnedFolder(out, "general-data")
    folder.check(force)
    with folder.locked():  # the whole run: a second one into this folder is refused
        folder.claim()
        if path.exists() and folder.owns(DATA_FILE):
            found = _read(path)[1].get("config")
            if found != config:
                raise DatasetMismatchError(f"{path} holds data of another config ({found}); choose another --out")
            return path
        runs, target = folder.will_write(RUNS), folder.will_write(DATA_FILE)
        jobs = [
            SolveJob.make(f"{j}/{k}", t.to_dict(), "III", _start_seed(seed, j, k))
            for j, (_, t) in enumerate(tasks)
            for k in range(starts)
        ]
        records = solve_many(
            jobs, workers=workers, out_dir=runs, chunk_size=4 * starts, keep=("x", "multipliers"), progress=progress
        )
        _write(target, tasks, records, starts, config)
        folder.remove(RUNS)
    return path


def _write(path: Path, tasks: Sequence[tuple[str, Task]], records: Sequence[dict[str, Any]], starts: int,
           config: dict[str, Any]) -> None:  # fmt: skip
    """The best start of each task, limbwise, into `path` (module docstring)."""
    rows: dict[str, list[Any]] = {k: [] for k in ("enc", "ref", "lw", "group", "json", "obj", "it")}
    ok_starts = 0
    for j, (group, task) in enumerate(tasks):
        recs = records[j * starts : (j + 1) * starts]
        good = [r for r in recs if r["success"] and r.get("x") is not None and r.get("objective") is not None]
        ok_starts += len(good)
        if not good:
            continue
        best = min(good, key=lambda r: r["objective"])
        rows["lw"].append(to_limbwise(final_layout(task), np.asarray(best["x"]), best["lam_g"], best["lam_x"]))
        rows["enc"].append(general_encoding(task))
        rows["ref"].append(reference_n(task))
        rows["group"].append(group)
        rows["json"].append(json.dumps(task.to_dict(), allow_nan=False))
        rows["obj"].append(best["objective"])
        rows["it"].append(best["iterations"])
    groups = sorted(set(g for g, _ in tasks))
    meta = {
        "schema": GENERAL_DATA_SCHEMA,
        "config": config,
        "universal": UNIVERSAL.to_dict(),
        "robot": coman().name,
        "robot_fingerprint": robot_fingerprint(coman()),
        "counts": {g: sum(1 for x in rows["group"] if x == g) for g in groups},
        "tasks": {g: sum(1 for x, _ in tasks if x == g) for g in groups},
        "start_success_rate": ok_starts / max(len(records), 1),
    }
    lw = rows["lw"]
    arrays = {
        "encoding": np.array(rows["enc"], dtype=np.float32),
        "reference": np.array(rows["ref"], dtype=np.float64),
        "x": np.array([r.x for r in lw]),
        "lam_x": np.array([r.lam_x for r in lw]),
        "lam_g": np.array([r.lam_g for r in lw]),
        "x_mask": np.array([r.x_mask for r in lw]),
        "g_mask": np.array([r.g_mask for r in lw]),
        "group": np.array(rows["group"], dtype=np.str_),
        "task_json": np.array(rows["json"], dtype=np.str_),
        "objective": np.array(rows["obj"], dtype=np.float64),
        "iterations": np.array(rows["it"], dtype=np.int64),
    }
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez_compressed(fh, meta=np.array(json.dumps(meta)), **arrays)


@dataclass(frozen=True)
class GeneralData:
    """The arrays of a `general.npz` (module docstring) and its metadata."""

    arrays: dict[str, np.ndarray]
    meta: dict[str, Any]

    def __len__(self) -> int:
        return int(self.arrays["encoding"].shape[0])

    def select(self, rows: np.ndarray) -> GeneralData:
        return GeneralData({k: v[rows] for k, v in self.arrays.items()}, self.meta)

    def fraction(self, share: float, seed: int = 0) -> GeneralData:
        """A seeded share of the rows (at least 2), in their order: the data-efficiency curve's training sets."""
        if share >= 1.0:
            return self
        rows = np.random.default_rng(seed).permutation(len(self))[: max(2, round(share * len(self)))]
        return self.select(np.sort(rows))

    @staticmethod
    def concat(parts: Sequence[GeneralData]) -> GeneralData:
        """The rows of every part in order; the metadata of the first, with every part's config and the counts
        per group summed. Parts of another robot or universal layout are refused (`DatasetMismatchError`)."""
        first = parts[0].meta
        for p in parts[1:]:
            for key in ("robot_fingerprint", "universal"):
                if p.meta.get(key) != first.get(key):
                    raise DatasetMismatchError(f"general data parts differ in their {key!r}: they cannot be joined")
        counts: dict[str, int] = {}
        for p in parts:
            for group, n in (p.meta.get("counts") or {}).items():
                counts[group] = counts.get(group, 0) + int(n)
        meta = (
            first | {"counts": counts} | ({"config": [p.meta.get("config") for p in parts]} if len(parts) > 1 else {})
        )
        keys = parts[0].arrays.keys()
        return GeneralData({k: np.concatenate([p.arrays[k] for p in parts]) for k in keys}, meta)


def _read(path: Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            arrays = {k: z[k] for k in z.files if k != "meta"}
    except Exception as e:
        raise DatasetError(f"{path} is not a readable general dataset ({type(e).__name__}: {e})") from None
    if not isinstance(meta, dict) or meta.get("schema") != GENERAL_DATA_SCHEMA:
        raise DatasetMismatchError(f"{path}: not a {GENERAL_DATA_SCHEMA} file")
    return arrays, meta


def load_general(path: str | Path) -> GeneralData:
    """A `general.npz`, checked: schema, this code's universal layout and robot."""
    path = Path(path)
    if path.is_dir():
        path = path / DATA_FILE
    arrays, meta = _read(path)
    if meta.get("universal") != UNIVERSAL.to_dict():
        raise DatasetMismatchError(f"{path}: its universal layout is not this code's; regenerate it")
    if meta.get("robot_fingerprint") != robot_fingerprint(coman()):
        raise DatasetMismatchError(f"{path} was made for another robot model; regenerate it")
    return GeneralData(arrays, meta)


def load_joined(paths: Sequence[str | Path]) -> GeneralData:
    """`load_general` of every path, the rows joined in order (`GeneralData.concat`): what `mol-env general train`
    and `mol-env general evaluate` read from repeated `--data`."""
    return GeneralData.concat([load_general(p) for p in paths])
