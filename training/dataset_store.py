"""The on-disk format of a dataset (`training.dataset`): shards, metadata, and the loader that validates both.

A dataset folder holds one shard per family, `<family>.npz` (`np.savez`, no pickled objects: it loads with
`allow_pickle=False`), and `metadata.json` (schema `DATASET_SCHEMA`), written last. Row i of every array of a
shard is task i of the family. Normalised quantities are those of the NLP (lengths / H, forces / M g, torques
/ M g H); SI ones are [m]. n = tasks, K = random starts per task, nx / ng = the final stage's variables and
constraints (`metadata["families"][f]["sizes"]`):

| key | shape, dtype | content |
|---|---|---|
| `task_index` | (n,) int64 | i, the task's index in its family (its sampling seed is (seed, family index, i)) |
| `task_json` | (n,) unicode | `Task.to_dict()` as JSON (SI, world frame; `extra` holds the drawn parameters) |
| `encoding` | (n, 59) float32 | `mol_env.encoding.encode_task` (version `ENCODING_VERSION`) |
| `success` | (n,) bool | some start succeeded |
| `objective` | (n,) float64 | the best successful start's objective (eq. 8, normalised); NaN when none succeeded |
| `status` | (n,) unicode | IPOPT's status of the best start (of start 0 when none succeeded) |
| `best_start`, `best_seed` | (n,) int64 | index k and random-start seed of the best start; −1 when none succeeded |
| `x` | (n, nx) float64 | the best start's final-stage (stage I, joint-limited) normalised solver vector |
| `lam_g`, `lam_x` | (n, ng), (n, nx) float64 | IPOPT's multipliers at that point |
| `base` | (n, 3) float64 | pelvis position [m] |
| `torso_frame` | (n, 3, 3) float64 | rows e1, e2, e3 (world) |
| `joints` | (n, 4, 3, 3) float64 | per limb (`LIMB_NAMES` order) root, middle, end joint positions [m] |
| `start_seed` | (n, K) int64 | each start's seed |
| `start_success` | (n, K) bool | each start's success |
| `start_objective` | (n, K) float64 | each start's objective (NaN when not finite) |
| `start_iterations` | (n, K) int64 | IPOPT iterations, summed over both stages |
| `start_ipopt_time_s` | (n, K) float64 | `Solution.ipopt_time_s` [s], summed over the stages (NaN if not reported) |
| `start_solve_time_s` | (n, K) float64 | wall time in the solver calls [s] |
| `start_status` | (n, K) unicode | IPOPT's status of each start |
| `at_best` | (n,) float64 | share of the K starts within `SAME_OBJECTIVE_TOL` of the best objective (NaN: none) |

Rows of tasks that no start solved hold NaN in `x`, `lam_*`, `base`, `torso_frame`, `joints` and `objective`,
so that counts add up; `Dataset.successful()` drops them.
"""

from __future__ import annotations

import hashlib
import json
import os
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from solvers.atomic import atomic_path
from training.dataset_checks import check_arrays, check_metadata
from training.errors import CorruptDatasetError, DatasetError, DatasetMismatchError

DATASET_SCHEMA = "mol_env.dataset/1"
METADATA_FILE = "metadata.json"
SAME_OBJECTIVE_TOL = 1e-5  # [normalised objective units]: a start "at the best"

if TYPE_CHECKING:
    from solvers.robots.model import RobotModel


def shard_spec(n: int, k: int, nx: int, ng: int) -> dict[str, tuple[tuple[int, ...], str]]:
    """{key: (shape, dtype kind)} of a shard with n tasks, K starts and a final stage of nx / ng (table above);
    kinds: "f" float64, "e" float32, "b" bool, "i" int64, "U" unicode."""
    return {
        "task_index": ((n,), "i"),
        "task_json": ((n,), "U"),
        "encoding": ((n, 59), "e"),
        "success": ((n,), "b"),
        "objective": ((n,), "f"),
        "status": ((n,), "U"),
        "best_start": ((n,), "i"),
        "best_seed": ((n,), "i"),
        "x": ((n, nx), "f"),
        "lam_g": ((n, ng), "f"),
        "lam_x": ((n, nx), "f"),
        "base": ((n, 3), "f"),
        "torso_frame": ((n, 3, 3), "f"),
        "joints": ((n, 4, 3, 3), "f"),
        "start_seed": ((n, k), "i"),
        "start_success": ((n, k), "b"),
        "start_objective": ((n, k), "f"),
        "start_iterations": ((n, k), "i"),
        "start_ipopt_time_s": ((n, k), "f"),
        "start_solve_time_s": ((n, k), "f"),
        "start_status": ((n, k), "U"),
        "at_best": ((n,), "f"),
    }


_KINDS = {"f": np.dtype(np.float64), "e": np.dtype(np.float32), "b": np.dtype(bool), "i": np.dtype(np.int64)}


def _kind_ok(a: np.ndarray, kind: str) -> bool:
    return a.dtype.kind == "U" if kind == "U" else a.dtype == _KINDS[kind]


def file_sha256(path: str | os.PathLike[str]) -> str:
    """SHA-256 (hex) of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def write_shard(path: str | os.PathLike[str], arrays: Mapping[str, np.ndarray]) -> str:
    """Write `arrays` as an uncompressed `.npz` atomically; return its SHA-256. Refuses object arrays (they
    would need pickle to load)."""
    for key, a in arrays.items():
        if np.asarray(a).dtype.kind == "O":
            raise DatasetError(f"shard array {key!r} holds Python objects; store strings as a numpy unicode array")
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, **{k: np.asarray(v) for k, v in arrays.items()})
        digest = file_sha256(tmp)
    return digest


def write_metadata(folder: str | os.PathLike[str], metadata: Mapping[str, Any]) -> Path:
    """Write `metadata.json` atomically (after the shards: its presence marks a finished dataset)."""
    path = Path(folder) / METADATA_FILE
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(metadata, indent=2, allow_nan=False))
    return path


def read_metadata(folder: str | os.PathLike[str]) -> dict[str, Any]:
    """The metadata of a dataset folder, schema checked; `CorruptDatasetError` when missing or unreadable."""
    folder = Path(folder)
    if not folder.is_dir():
        raise DatasetError(f"{folder} is not a folder; give the --out folder of `mol-env data generate`")
    path = folder / METADATA_FILE
    if not path.is_file():
        raise CorruptDatasetError(
            f"{folder} has no {METADATA_FILE}: the generation did not finish (or this is not a dataset); rerun its "
            "`mol-env data generate ... --out` command to resume it"
        )
    try:
        meta = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise CorruptDatasetError(
            f"{path} cannot be read as JSON ({e}); regenerate the dataset into an empty folder with "
            f"`mol-env data generate --out {folder} ...` and its original options"
        ) from None
    if isinstance(meta, dict) and meta.get("schema") == "mol_env.general_dataset/1":
        raise DatasetMismatchError(
            f"{folder} is a general dataset (tasks of every structure, `--family general`), not a family dataset; "
            "load it with training.general_store.load_general_dataset"
        )
    if not isinstance(meta, dict) or meta.get("schema") != DATASET_SCHEMA:
        found = meta.get("schema") if isinstance(meta, dict) else type(meta).__name__
        raise DatasetMismatchError(f"{path}: schema {found!r} is not {DATASET_SCHEMA!r}; regenerate with this code")
    check_metadata(meta, path)
    return meta


def regenerate_hint(meta: Mapping[str, Any]) -> str:
    """'regenerate with: <the command>' from the metadata."""
    return f"regenerate with: {meta.get('command', 'mol-env data generate ...')} (into an empty --out)"


def check_compatible(meta: Mapping[str, Any], current: Mapping[str, Any]) -> None:
    """Raise `DatasetMismatchError` unless the metadata's robot fingerprint and encoding version are `current`'s
    ({"robot": {"fingerprint"}, "encoding": {"version", "size"}})."""
    problems = []
    robot, now_robot = meta.get("robot") or {}, current["robot"]
    if robot.get("fingerprint") != now_robot["fingerprint"]:
        why = (
            "the robot model changed"
            if robot.get("name") == now_robot["name"]
            else f"a dataset of {robot.get('name')!r}: give its robot (--robot), or a dataset of this one"
        )
        problems.append(
            f"robot {robot.get('name')!r} fingerprint {str(robot.get('fingerprint'))[:12]}… is not this code's "
            f"{now_robot['name']!r} {now_robot['fingerprint'][:12]}… ({why})"
        )
    enc, now_enc = meta.get("encoding") or {}, current["encoding"]
    if enc.get("version") != now_enc["version"] or enc.get("size") != now_enc["size"]:
        problems.append(
            f"task encoding version {enc.get('version')!r} (size {enc.get('size')!r}) is not this code's "
            f"{now_enc['version']} (size {now_enc['size']})"
        )
    if problems:
        raise DatasetMismatchError(f"dataset does not fit this code: {'; '.join(problems)}; {regenerate_hint(meta)}")


def read_shard(folder: Path, family: str, meta: Mapping[str, Any], layout: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """The arrays of `family`'s shard, checked against the metadata (SHA-256, keys, shapes, dtypes) and the
    current NLP `layout` of the family's final stage (`solvers.ipopt.nlp_layout`, JSON form)."""
    entry = (meta.get("families") or {}).get(family)
    if not isinstance(entry, dict):
        raise DatasetError(f"{folder} has no family {family!r}; it holds {sorted(meta.get('families') or {})}")
    hint = regenerate_hint(meta)
    if entry.get("layout") != layout:
        raise DatasetMismatchError(
            f"{family}: the NLP layout in the metadata is not this code's (the formulation changed: other variables "
            f"or constraints), so x and the multipliers do not fit; {hint}"
        )
    path = folder / f"{family}.npz"  # the metadata names no other file (`check_metadata`)
    if not path.is_file():
        raise CorruptDatasetError(f"{path} is missing; {hint}")
    digest = file_sha256(path)
    if digest != entry.get("sha256"):
        raise CorruptDatasetError(
            f"{path} is corrupt or truncated (sha256 {digest[:12]}…, metadata {str(entry.get('sha256'))[:12]}…, "
            f"{path.stat().st_size} bytes, metadata {entry.get('bytes')}); {hint}"
        )
    try:
        with np.load(path, allow_pickle=False) as npz:
            arrays = {key: npz[key] for key in npz.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as e:
        raise CorruptDatasetError(f"{path} cannot be read as .npz ({type(e).__name__}: {e}); {hint}") from None
    sizes = entry.get("sizes") or {}  # read_metadata checked them; a caller's own dict may lack them: no shard fits
    spec = shard_spec(
        int(entry.get("n_tasks", -1)),
        meta["config"]["starts"],
        sizes.get("n_variables", -1),
        sizes.get("n_constraints", -1),
    )
    if missing := sorted(set(spec) - set(arrays)):
        raise DatasetMismatchError(f"{path} lacks the arrays {missing}; {hint}")
    for key, (shape, kind) in spec.items():
        a = arrays[key]
        if a.shape != shape or not _kind_ok(a, kind):
            raise DatasetMismatchError(
                f"{path}: array {key!r} is {a.shape} {a.dtype}, the metadata's layout needs {shape} of kind {kind!r}; "
                f"{hint}"
            )
    check_arrays(path, arrays, entry["n_success"])
    return arrays


@dataclass(frozen=True)
class FamilyData:
    """One family's arrays (the shard table of this module), row i = task `task_index[i]`."""

    family: str
    arrays: Mapping[str, np.ndarray]

    def __getitem__(self, key: str) -> np.ndarray:
        return self.arrays[key]

    def __len__(self) -> int:
        return len(self.arrays["task_index"])

    def select(self, rows: np.ndarray | Sequence[int]) -> FamilyData:
        """The rows `rows` (indices or a boolean mask) of every array."""
        return FamilyData(self.family, {k: v[rows] for k, v in self.arrays.items()})

    def successful(self) -> FamilyData:
        """Only the tasks that some start solved."""
        return self.select(np.asarray(self.arrays["success"], dtype=bool))

    def tasks(self) -> list[Any]:
        """The tasks as `solvers.Task` objects."""
        from solvers import Task

        return [Task.from_dict(json.loads(str(s))) for s in self.arrays["task_json"]]

    def stats(self) -> dict[str, Any]:
        """Counts, success rates and the K-start statistics of this family (JSON-able)."""
        a = self.arrays
        n = len(self)
        ok = np.asarray(a["success"], dtype=bool)
        starts_ok = np.asarray(a["start_success"], dtype=bool)
        it, t = a["start_iterations"], a["start_ipopt_time_s"]

        def med(v: np.ndarray) -> float | None:
            v = v[np.isfinite(v)]
            return float(np.median(v)) if v.size else None

        return {
            "n_tasks": n,
            "n_success": int(ok.sum()),
            "success_rate": float(ok.mean()) if n else None,
            "start_success_rate": float(starts_ok.mean()) if starts_ok.size else None,
            "mean_at_best": float(np.nanmean(a["at_best"])) if ok.any() else None,
            "median_objective": med(a["objective"]),
            "median_start_iterations": med(it.astype(float).reshape(-1)),
            "median_start_ipopt_time_s": med(t.reshape(-1)),
        }


@dataclass(frozen=True)
class Dataset:
    """A loaded, validated dataset: per-family arrays and the metadata (see `training.dataset`)."""

    path: Path
    metadata: dict[str, Any]
    families: dict[str, FamilyData]

    def __getitem__(self, family: str) -> FamilyData:
        return self.families[family]

    def successful(self) -> Dataset:
        """The same dataset with only the tasks that some start solved."""
        return Dataset(self.path, self.metadata, {f: d.successful() for f, d in self.families.items()})

    def stats(self) -> dict[str, dict[str, Any]]:
        """`FamilyData.stats()` per family."""
        return {f: d.stats() for f, d in self.families.items()}


def resolve_families(families: str | Sequence[str]) -> list[str]:
    """The family names, in `family_names()` order; "all" (alone or in the list) means all six."""
    from solvers.tasks.sampling import family_names

    names = [families] if isinstance(families, str) else list(families)
    names = [n.strip() for item in names for n in str(item).split(",") if n.strip()]
    if not names:
        raise DatasetError("give at least one family (or 'all')")
    if "all" in names:
        return family_names()
    if bad := [n for n in names if n not in family_names()]:
        raise DatasetError(f"unknown family {bad[0]!r}; choose 'all' or among {family_names()}")
    return [f for f in family_names() if f in names]


# -- the current code's view: layouts, robot, encoding -------------------------------------------------------
def family_layout(family: str, robot: RobotModel | None = None) -> tuple[dict[str, Any], dict[str, int]]:
    """The JSON form of `nlp_layout` of the family's final stage (variant III ends in stage I, joint-limited)
    for its nominal task on `robot` (default `coman()`), and its sizes {"n_variables", "n_constraints"}."""
    from solvers import build_posture_nlp, canonical_task, coman
    from solvers.ipopt import nlp_layout

    robot = robot or coman()
    nlp = build_posture_nlp(robot, canonical_task(family, robot), joint_limits=True)
    layout = json.loads(json.dumps(nlp_layout(nlp)))
    return layout, {"n_variables": nlp.n_variables, "n_constraints": nlp.n_constraints}


def current_code(robot: RobotModel | None = None) -> dict[str, Any]:
    """The robot (default `coman()`) and encoding of this code, as recorded in (and compared with) a dataset's
    metadata."""
    from mol_env.encoding import ENCODING_VERSION, OBS_SIZE
    from solvers.robots.model import coman, robot_fingerprint

    robot = robot or coman()
    return {
        "robot": {"name": robot.name, "fingerprint": robot_fingerprint(robot)},
        "encoding": {"version": ENCODING_VERSION, "size": OBS_SIZE},
    }


# -- loading --------------------------------------------------------------------------------------------------
def load_dataset(
    path: str | Path,
    families: str | Sequence[str] | None = None,
    successful_only: bool = False,
    robot: RobotModel | None = None,
) -> Dataset:
    """Load and validate a dataset folder (all its families, or `families`) of `robot` (default `coman()`).

    Checks the schema, that the robot fingerprint (a dataset of another robot is refused), encoding version and
    each family's final-stage NLP layout are this code's (`DatasetMismatchError`), each shard's SHA-256 against
    the metadata (`CorruptDatasetError`: a flipped byte, a truncated file) and every array's shape and dtype
    against the metadata's sizes. The messages say how to regenerate. `successful_only` drops the tasks that no
    start solved.
    """
    folder = Path(path)
    meta = read_metadata(folder)
    check_compatible(meta, current_code(robot))
    names = list(meta.get("families") or {}) if families is None else resolve_families(families)
    data = {f: FamilyData(f, read_shard(folder, f, meta, family_layout(f, robot)[0])) for f in names}
    ds = Dataset(folder, meta, data)
    return ds.successful() if successful_only else ds
