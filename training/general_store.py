"""The on-disk format of a general dataset (`training.general_dataset`): tasks of every structure, in blocks.

A general dataset holds tasks of the general generator (`solvers.tasks.general`), whose NLP layouts differ from
task to task. It follows the family datasets' format (`training.dataset_store`): the same folder rules (owned,
locked, `metadata.json` written last), the same per-task arrays under the same names, `.npz` shards that load with
`allow_pickle=False` and whose SHA-256 the metadata records. What differs:

* shards are blocks of consecutive tasks, `general-00000.npz`, `general-00001.npz`, …
  (`metadata["shards"]`: shard, sha256, bytes, first_task, n_tasks, n_success), not one shard per family;
* each row has its `structure` key (`solvers.tasks.feasibility.structure_key`), and the final stage's NLP layout
  and sizes of every structure are in `metadata["structures"][key]` ({"layout", "sizes"});
* `x`, `lam_x` and `lam_g` are ragged: row i's values are `x[x_offset[i]:x_offset[i + 1]]` (the same offsets for
  `lam_x`) and `lam_g[lam_g_offset[i]:lam_g_offset[i + 1]]`, of its structure's sizes (NaN when no start solved).

Every other array is the family shard's (`task_index`, `task_json`, `encoding`, `success`, `objective`, `status`,
`best_start`, `best_seed`, `base`, `torso_frame`, `joints`, `start_*`, `at_best`). The schema is
`GENERAL_SCHEMA`; `training.dataset_store.load_dataset` refuses a general folder with a message naming
`load_general_dataset`, and family datasets (`mol_env.dataset/1`) are read as before.
"""

from __future__ import annotations

import json
import zipfile
from collections import Counter
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from training.dataset_store import (
    METADATA_FILE,
    FamilyData,
    check_compatible,
    current_code,
    file_sha256,
    regenerate_hint,
)
from training.errors import CorruptDatasetError, DatasetError, DatasetMismatchError

GENERAL_SCHEMA = "mol_env.general_dataset/1"
RAGGED = ("x", "lam_x", "lam_g", "x_offset", "lam_g_offset")


def shard_name(block: int) -> str:
    return f"general-{block:05d}.npz"


def structure_layout(task: Any) -> tuple[dict[str, Any], dict[str, int]]:
    """The JSON form of `nlp_layout` of the final stage (stage I, joint-limited) of `task`'s structure, and its
    sizes {"n_variables", "n_constraints"} (coman(): the only robot `solve_many` solves)."""
    from solvers import build_posture_nlp, coman
    from solvers.ipopt import nlp_layout

    nlp = build_posture_nlp(coman(), task, joint_limits=True)
    return json.loads(json.dumps(nlp_layout(nlp))), {"n_variables": nlp.n_variables, "n_constraints": nlp.n_constraints}


def _read_general_metadata(folder: Path) -> dict[str, Any]:
    path = folder / METADATA_FILE
    if not folder.is_dir():
        raise DatasetError(f"{folder} is not a folder; give the --out folder of `mol-env data generate`")
    if not path.is_file():
        raise CorruptDatasetError(
            f"{folder} has no {METADATA_FILE}: the generation did not finish (or this is not a dataset); rerun its "
            "`mol-env data generate --family general ... --out` command to resume it"
        )
    try:
        meta = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise CorruptDatasetError(f"{path} cannot be read as JSON ({e}); regenerate the dataset") from None
    if not isinstance(meta, dict) or meta.get("schema") != GENERAL_SCHEMA:
        found = meta.get("schema") if isinstance(meta, dict) else type(meta).__name__
        raise DatasetMismatchError(f"{path}: schema {found!r} is not {GENERAL_SCHEMA!r} (a general dataset)")
    for key in ("config", "shards", "structures", "counts"):
        if not isinstance(meta.get(key), (dict, list)):
            raise CorruptDatasetError(f"{path}: {key} is missing or not an object; {regenerate_hint(meta)}")
    return meta


def is_general_folder(folder: str | Path) -> bool:
    """Whether `folder` holds a finished general dataset (its metadata's schema is `GENERAL_SCHEMA`)."""
    try:
        meta = json.loads((Path(folder) / METADATA_FILE).read_text())
    except (OSError, UnicodeDecodeError, ValueError):
        return False
    return isinstance(meta, dict) and meta.get("schema") == GENERAL_SCHEMA


def read_block(folder: Path, entry: Mapping[str, Any], meta: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """One shard's arrays, checked against its SHA-256, its row count and its structures' sizes."""
    hint = regenerate_hint(meta)
    name = str(entry.get("shard"))
    if Path(name).name != name or not name.startswith("general-"):
        raise CorruptDatasetError(f"{folder / METADATA_FILE}: shard {name!r} is not a file of the folder; {hint}")
    path = folder / name
    if not path.is_file():
        raise CorruptDatasetError(f"{path} is missing; {hint}")
    if file_sha256(path) != entry.get("sha256"):
        raise CorruptDatasetError(f"{path} is corrupt or truncated (its SHA-256 is not the metadata's); {hint}")
    try:
        with np.load(path, allow_pickle=False) as npz:
            arrays = {key: npz[key] for key in npz.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as e:
        raise CorruptDatasetError(f"{path} cannot be read as .npz ({type(e).__name__}: {e}); {hint}") from None
    n = int(entry.get("n_tasks", -1))
    if len(arrays.get("task_index", [])) != n or len(arrays.get("x_offset", [])) != n + 1:
        raise DatasetMismatchError(f"{path}: its arrays do not hold the metadata's {n} tasks; {hint}")
    sizes = {k: v.get("sizes") or {} for k, v in meta["structures"].items() if isinstance(v, dict)}
    if missing := sorted({str(s) for s in arrays.get("structure", [])} - set(sizes)):
        raise CorruptDatasetError(f"{path}: structure {missing[0]!r} has no layout in the metadata; {hint}")
    nx = np.array([sizes[str(s)].get("n_variables", -1) for s in arrays["structure"]], dtype=np.int64)
    ng = np.array([sizes[str(s)].get("n_constraints", -1) for s in arrays["structure"]], dtype=np.int64)
    if not (np.array_equal(np.diff(arrays["x_offset"]), nx) and np.array_equal(np.diff(arrays["lam_g_offset"]), ng)):
        raise DatasetMismatchError(f"{path}: the ragged x / lam_g rows do not fit their structures' sizes; {hint}")
    return arrays


@dataclass(frozen=True)
class GeneralDataset:
    """A loaded, validated general dataset: every task's arrays (blocks concatenated) and the metadata.

    Row i: `task(i)`, `structure[i]`, `x(i)`, `lam_g(i)`, `lam_x(i)`; `layout(key)` is the final stage's NLP
    layout of a structure (`solvers.ipopt.nlp_layout`, JSON form), `rows(key)` its row indices."""

    path: Path
    metadata: dict[str, Any]
    arrays: dict[str, np.ndarray]

    def __len__(self) -> int:
        return len(self.arrays["task_index"])

    def __getitem__(self, key: str) -> np.ndarray:
        return self.arrays[key]

    @property
    def structure(self) -> np.ndarray:
        return self.arrays["structure"]

    def task(self, i: int) -> Any:
        from solvers import Task

        return Task.from_dict(json.loads(str(self.arrays["task_json"][i])))

    def x(self, i: int) -> np.ndarray:
        o = self.arrays["x_offset"]
        return self.arrays["x"][o[i] : o[i + 1]]

    def lam_x(self, i: int) -> np.ndarray:
        o = self.arrays["x_offset"]
        return self.arrays["lam_x"][o[i] : o[i + 1]]

    def lam_g(self, i: int) -> np.ndarray:
        o = self.arrays["lam_g_offset"]
        return self.arrays["lam_g"][o[i] : o[i + 1]]

    def layout(self, structure: str) -> dict[str, Any]:
        return self.metadata["structures"][structure]["layout"]

    def rows(self, structure: str | None = None, successful: bool = False) -> np.ndarray:
        """Row indices of `structure` (None: every structure); `successful`: only the tasks some start solved."""
        mask = np.ones(len(self), bool) if structure is None else self.arrays["structure"] == structure
        if successful:
            mask &= np.asarray(self.arrays["success"], dtype=bool)
        return np.flatnonzero(mask)

    def structures(self) -> dict[str, int]:
        """{structure key: tasks}, most frequent first."""
        return dict(Counter(str(s) for s in self.arrays["structure"]).most_common())

    def stats(self) -> dict[str, dict[str, Any]]:
        """`FamilyData.stats()` per structure (the same columns as a family dataset's table)."""
        fixed = {k: v for k, v in self.arrays.items() if k not in RAGGED}
        out = {}
        for key in sorted(self.structures()):
            rows = self.rows(key)
            out[key] = FamilyData(key, {k: v[rows] for k, v in fixed.items()}).stats()
        return out


def iter_blocks(path: str | Path) -> Iterator[dict[str, np.ndarray]]:
    """The checked arrays of each shard in turn (memory of one block at a time)."""
    folder = Path(path)
    meta = _read_general_metadata(folder)
    check_compatible(meta, current_code())
    for entry in meta["shards"]:
        yield read_block(folder, entry, meta)


def _concat(blocks: Sequence[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for key in blocks[0]:
        if key in ("x_offset", "lam_g_offset"):
            parts, base = [np.zeros(1, np.int64)], 0
            for b in blocks:
                parts.append(b[key][1:] + base)
                base += int(b[key][-1])
            out[key] = np.concatenate(parts)
        else:
            out[key] = np.concatenate([b[key] for b in blocks])
    return out


def load_general_dataset(path: str | Path, check_layouts: bool = True) -> GeneralDataset:
    """Load and validate a general dataset folder: schema, robot fingerprint and encoding version (this code's),
    each shard's SHA-256 and ragged sizes, and (`check_layouts`) each structure's NLP layout against this code's."""
    folder = Path(path)
    meta = _read_general_metadata(folder)
    check_compatible(meta, current_code())
    blocks = [read_block(folder, entry, meta) for entry in meta["shards"]]
    if not blocks:
        raise CorruptDatasetError(f"{folder}: the metadata lists no shard; {regenerate_hint(meta)}")
    arrays = _concat(blocks)
    ds = GeneralDataset(folder, meta, arrays)
    if check_layouts:
        for key in ds.structures():
            if structure_layout(ds.task(int(ds.rows(key)[0])))[0] != ds.layout(key):
                raise DatasetMismatchError(
                    f"{key}: the NLP layout in the metadata is not this code's (the formulation changed), so x and "
                    f"the multipliers do not fit; {regenerate_hint(meta)}"
                )
    return ds
