"""The checks of a dataset's metadata and arrays (training.dataset_checks) on hand-built input: a valid metadata
passes, and each field edited to a wrong type or value is refused with its own message, which names the field,
what it must be and what it holds; the shard's arrays are refused when not finite where a model trains on them
or when they disagree with themselves or the metadata; and an earlier version's folder is recognised by what it
holds. No solver and no files beyond a few small JSON ones."""

from __future__ import annotations

import copy
import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from solvers.tasks.sampling import RANGE_SETTINGS, family_names
from training.dataset_checks import check_arrays, check_metadata, legacy_dataset_files
from training.errors import CorruptDatasetError

PATH = Path("/data/set/metadata.json")
TAIL = (
    "; the file was edited or damaged: regenerate the dataset with `mol-env data generate` into a new --out (or "
    "restore metadata.json)"
)
META: dict[str, Any] = {
    "schema": "mol_env.dataset/1",
    "config": {"families": ["standing"], "n_tasks": 1, "starts": 1, "seed": 0, "ranges": "default", "variant": "III"},
    "robot": {"name": "coman", "fingerprint": "f" * 64},
    "encoding": {"version": 0, "size": 0},
    "versions": {"mol_env": "0.1.0"},
    "counts": {"n_tasks": 0, "n_success": 0, "n_solves": 0},
    "times": {"solve_time_s_total": 0},
    "runs": {"bytes": 0, "kept": False},
    "families": {
        "standing": {
            "shard": "standing.npz",
            "sha256": "ab",
            "bytes": 0,
            "n_success": 0,
            "n_tasks": 0,
            "sizes": {"n_variables": 1, "n_constraints": 1},
            "layout": {},
        }
    },
}


def edited(path: str, value: Any) -> dict[str, Any]:
    """META with the field at dotted `path` set to `value` (deleted when value is ...)."""
    meta = copy.deepcopy(META)
    *parents, key = path.split(".")
    node = meta
    for p in parents:
        node = node[p]
    if value is ...:
        del node[key]
    else:
        node[key] = value
    return meta


def refusal(meta: dict[str, Any]) -> str:
    with pytest.raises(CorruptDatasetError) as err:
        check_metadata(meta, PATH)
    return str(err.value)


def test_a_valid_metadata_passes_at_every_lower_bound() -> None:
    check_metadata(META, PATH)  # n_tasks and starts 1, seed and every count 0, a time of integer 0
    check_metadata(edited("times.solve_time_s_total", 12.5), PATH)
    families = family_names()
    two = edited("config.families", families[:2])
    two["families"] = {f: dict(META["families"]["standing"], shard=f"{f}.npz") for f in reversed(families[:2])}
    check_metadata(two, PATH)  # the entries in any order


FAMILIES = f"a list of family names among {family_names()}"
REFUSALS = [
    ("config", [], "config", "an object", "[]"),
    ("config", ..., "config", "an object", "null"),
    ("config.families", "standing", "config.families", FAMILIES, '"standing"'),
    ("config.families", [], "config.families", FAMILIES, "[]"),
    ("config.families", ["stand"], "config.families", FAMILIES, '["stand"]'),
    ("config.families", [1], "config.families", FAMILIES, "[1]"),
    ("config.n_tasks", 0, "config.n_tasks", "an integer >= 1", "0"),
    ("config.n_tasks", True, "config.n_tasks", "an integer >= 1", "true"),
    ("config.n_tasks", 2.0, "config.n_tasks", "an integer >= 1", "2.0"),
    ("config.starts", 0, "config.starts", "an integer >= 1", "0"),
    ("config.seed", -1, "config.seed", "an integer >= 0", "-1"),
    ("config.seed", ..., "config.seed", "an integer >= 0", "null"),
    ("config.ranges", "huge", "config.ranges", f"one of {list(RANGE_SETTINGS)}", '"huge"'),
    ("config.variant", 3, "config.variant", "a string", "3"),
    ("robot", ..., "robot", "an object", "null"),
    ("robot.name", 1, "robot.name", "a string", "1"),
    ("robot.fingerprint", None, "robot.fingerprint", "a string", "null"),
    ("encoding", "v1", "encoding", "an object", '"v1"'),
    ("encoding.version", -1, "encoding.version", "an integer >= 0", "-1"),
    ("encoding.size", "59", "encoding.size", "an integer >= 0", '"59"'),
    ("versions", ..., "versions", "an object", "null"),
    ("versions.mol_env", 1, "versions", "an object of version strings", '{"mol_env": 1}'),
    ("counts", 3, "counts", "an object", "3"),
    ("counts.n_tasks", 1.5, "counts.n_tasks", "an integer >= 0", "1.5"),
    ("counts.n_success", -1, "counts.n_success", "an integer >= 0", "-1"),
    ("counts.n_solves", None, "counts.n_solves", "an integer >= 0", "null"),
    ("times", ..., "times", "an object", "null"),
    ("times.solve_time_s_total", float("nan"), "times.solve_time_s_total", "a finite number", "NaN"),
    ("times.solve_time_s_total", "1", "times.solve_time_s_total", "a finite number", '"1"'),
    ("times.solve_time_s_total", False, "times.solve_time_s_total", "a finite number", "false"),
    ("runs", ..., "runs", "an object", "null"),
    ("runs.bytes", -1, "runs", 'an object {"bytes": integer, "kept": boolean}', '{"bytes": -1, "kept": false}'),
    ("runs.kept", 1, "runs", 'an object {"bytes": integer, "kept": boolean}', '{"bytes": 0, "kept": 1}'),
    ("families", ..., "families", "an object", "null"),
    ("families", {}, "families", "an object with one entry per config.families ['standing']", "[]"),
    ("families.standing", [], "families.standing", "an object", "[]"),
    ("families.standing.shard", "../x.npz", "families.standing.shard", "'standing.npz', a file of the dataset folder",
     '"../x.npz"'),
    ("families.standing.shard", ..., "families.standing.shard", "'standing.npz', a file of the dataset folder",
     "null"),
    ("families.standing.sha256", 1, "families.standing.sha256", "a hex string", "1"),
    ("families.standing.bytes", -1, "families.standing.bytes", "an integer >= 0", "-1"),
    ("families.standing.n_success", "0", "families.standing.n_success", "an integer >= 0", '"0"'),
    ("families.standing.n_tasks", None, "families.standing.n_tasks", "an integer >= 0", "null"),
    ("families.standing.layout", [], "families.standing.layout", "an object (the NLP layout)", "[]"),
    ("families.standing.sizes", ..., "families.standing.sizes", '{"n_variables": int, "n_constraints": int}', "null"),
    ("families.standing.sizes.n_variables", 0, "families.standing.sizes",
     '{"n_variables": int, "n_constraints": int}', '{"n_variables": 0, "n_constraints": 1}'),
    ("families.standing.sizes.n_constraints", ..., "families.standing.sizes",
     '{"n_variables": int, "n_constraints": int}', '{"n_variables": 1}'),
]  # fmt: skip


@pytest.mark.parametrize(
    ("path", "value", "field", "want", "shown"), REFUSALS, ids=[f"{r[0]}={r[1]!r}" for r in REFUSALS]
)
def test_each_edited_field_is_refused_with_its_own_message(path: str, value: Any, field: str, want: str, shown: str):
    assert refusal(edited(path, value)) == f"{PATH}: {field} must be {want}, got {shown}{TAIL}"


def test_a_long_value_is_shown_cut_to_60_characters() -> None:
    """The offending value is shown as JSON, cut to 57 characters and "..." when longer than 60."""
    fits = "s" * 58  # 60 characters with its quotes: shown whole
    assert refusal(edited("config.ranges", fits)).endswith(f"got {json.dumps(fits)}{TAIL}")
    message = refusal(edited("config.ranges", fits + "s"))  # 61 characters: cut
    assert message.endswith(f"got {json.dumps(fits + 's')[:57]}...{TAIL}")
    shown = re.search(r"got (.*); the file", message)
    assert shown is not None and len(shown.group(1)) == 60


def arrays(success_rows: tuple[bool, ...] = (True, False, True)) -> dict[str, np.ndarray]:
    """Three tasks of two starts each; the solved ones are those with a solved start."""
    n = len(success_rows)
    start_success = np.zeros((n, 2), dtype=bool)
    for i, ok in enumerate(success_rows):
        start_success[i, i % 2] = ok
    out = {
        "encoding": np.zeros((n, 59), dtype=np.float32),
        "success": np.array(success_rows),
        "start_success": start_success,
        "objective": np.ones(n),
        "x": np.ones((n, 4)),
        "lam_g": np.ones((n, 5)),
        "lam_x": np.ones((n, 4)),
        "base": np.ones((n, 3)),
        "torso_frame": np.ones((n, 3, 3)),
        "joints": np.ones((n, 4, 3, 3)),
    }
    return out


HINT = "regenerate the dataset with `mol-env data generate` into a new --out"


def array_refusal(a: dict[str, np.ndarray], n_success: int = 2) -> str:
    with pytest.raises(CorruptDatasetError) as err:
        check_arrays(Path("/d/standing.npz"), a, n_success)
    return str(err.value)


def test_consistent_arrays_pass_and_unsolved_rows_may_hold_nan() -> None:
    a = arrays()
    check_arrays(Path("/d/standing.npz"), a, 2)
    for key in ("objective", "x", "lam_g", "lam_x", "base", "torso_frame", "joints"):
        a[key] = a[key].copy()
        a[key][1] = np.nan  # task 1 was not solved: its row is never trained on
    check_arrays(Path("/d/standing.npz"), a, 2)
    a["success"] = a["success"].astype(int)  # 0/1 read as a mask of rows, not as row indices
    check_arrays(Path("/d/standing.npz"), a, 2)


def test_an_encoding_that_is_not_finite_is_refused() -> None:
    a = arrays()
    a["encoding"][1, 7] = np.inf  # even an unsolved task's encoding
    assert array_refusal(a) == f"/d/standing.npz: the task encodings are not all finite; {HINT}"


def test_success_must_be_some_start_solved() -> None:
    a = arrays()
    a["success"] = np.array([True, True, True])
    expected = "/d/standing.npz: 'success' disagrees with 'start_success' (solved = some start solved)"
    assert array_refusal(a, 3) == expected
    b = arrays()
    b["success"] = np.array([True, False, False])
    assert array_refusal(b, 1) == expected


@pytest.mark.parametrize("key", ["objective", "x", "lam_g", "lam_x", "base", "torso_frame", "joints"])
def test_a_solved_row_that_is_not_finite_is_refused_with_the_count_of_rows(key: str) -> None:
    a = arrays()
    a[key] = a[key].copy()
    flat = a[key].reshape(3, -1)
    flat[0, 0] = np.nan
    if flat.shape[1] > 1:
        flat[0, -1] = np.inf  # two bad numbers in one row: one row
    message = array_refusal(a)
    assert message == (
        f"/d/standing.npz: array {key!r} holds NaN or inf in 1 of its 2 solved tasks: a model would train on "
        f"garbage; {HINT}"
    )
    flat[2, 0] = -np.inf
    assert "holds NaN or inf in 2 of its 2 solved tasks" in array_refusal(a)


def test_the_metadata_success_count_must_be_the_shards() -> None:
    expected = f"/d/standing.npz: 2 solved tasks, the metadata says 3; the files disagree; {HINT}"
    assert array_refusal(arrays(), 3) == expected
    assert "2 solved tasks, the metadata says 1;" in array_refusal(arrays(), 1)


def test_an_earlier_versions_folder_is_recognised_by_what_it_holds(tmp_path: Path) -> None:
    assert legacy_dataset_files(tmp_path) is None
    families = {"standing": {}, "../elsewhere": {}, "sub/dir": {}}
    (tmp_path / "metadata.json").write_text(json.dumps({"schema": "mol_env.dataset/1", "families": families}))
    assert legacy_dataset_files(tmp_path) == ["metadata.json", "standing.npz"]  # never a file outside the folder
    (tmp_path / "metadata.json").write_text(json.dumps({"schema": "mol_env.dataset/1", "families": ["standing"]}))
    assert legacy_dataset_files(tmp_path) == ["metadata.json"]
    (tmp_path / "runs").mkdir()
    (tmp_path / "runs" / "manifest.json").write_text(json.dumps({"schema": "mol_env.batch/1"}))
    assert legacy_dataset_files(tmp_path) == ["metadata.json", "runs"]
    (tmp_path / "metadata.json").write_text(json.dumps({"schema": "mol_env.general_dataset/1", "families": {}}))
    assert legacy_dataset_files(tmp_path) == ["runs"]
    (tmp_path / "runs" / "manifest.json").write_text(json.dumps({"schema": "mol_env.batch/2"}))
    assert legacy_dataset_files(tmp_path) is None
    (tmp_path / "metadata.json").write_text("{not json")
    (tmp_path / "runs" / "manifest.json").write_bytes(b"\xff\xfe")
    assert legacy_dataset_files(tmp_path) is None
    (tmp_path / "metadata.json").write_text(json.dumps(["mol_env.dataset/1"]))
    (tmp_path / "runs" / "manifest.json").write_text(json.dumps(["mol_env.batch/1"]))
    assert legacy_dataset_files(tmp_path) is None
