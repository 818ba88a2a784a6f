"""Checks of a dataset's metadata and arrays beyond their format (`training.dataset_store`): every field that the
tools read has its type, every shard is a file of the folder, and every array a model trains on is finite.

A hand-edited or damaged `metadata.json` or shard raises `CorruptDatasetError` with the field and what to do, never
a `KeyError` or `TypeError`, and a dataset whose solved rows hold NaN or inf is refused before training.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from training.errors import CorruptDatasetError

# The arrays of a solved row (success True) that must be finite: what a model trains on and what `data info` reports.
SOLVED_FINITE = ("objective", "x", "lam_g", "lam_x", "base", "torso_frame", "joints")


def _is_int(v: Any, low: int = 0) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= low


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _bad(path: Path, field: str, want: str, found: Any) -> CorruptDatasetError:
    shown = json.dumps(found, allow_nan=True, default=str)
    shown = shown if len(shown) <= 60 else shown[:57] + "..."
    return CorruptDatasetError(
        f"{path}: {field} must be {want}, got {shown}; the file was edited or damaged: regenerate the dataset with "
        "`mol-env data generate` into a new --out (or restore metadata.json)"
    )


def check_metadata(meta: Mapping[str, Any], path: Path) -> None:
    """Raise `CorruptDatasetError` unless every field of `metadata.json` that the tools read has its type
    (schema already checked)."""
    from solvers.tasks.sampling import RANGE_SETTINGS, family_names

    def obj(key: str, parent: Mapping[str, Any] = meta, name: str = "") -> Mapping[str, Any]:
        v = parent.get(key)
        if not isinstance(v, dict):
            raise _bad(path, f"{name}{key}", "an object", v)
        return v

    config = obj("config")
    fams = config.get("families")
    if not isinstance(fams, list) or not fams or not all(isinstance(f, str) and f in family_names() for f in fams):
        raise _bad(path, "config.families", f"a list of family names among {family_names()}", fams)
    for key, low in (("n_tasks", 1), ("starts", 1), ("seed", 0)):
        if not _is_int(config.get(key), low):
            raise _bad(path, f"config.{key}", f"an integer >= {low}", config.get(key))
    if config.get("ranges") not in RANGE_SETTINGS:
        raise _bad(path, "config.ranges", f"one of {list(RANGE_SETTINGS)}", config.get("ranges"))
    if not isinstance(config.get("variant"), str):
        raise _bad(path, "config.variant", "a string", config.get("variant"))
    robot = obj("robot")
    for key in ("name", "fingerprint"):
        if not isinstance(robot.get(key), str):
            raise _bad(path, f"robot.{key}", "a string", robot.get(key))
    encoding = obj("encoding")
    for key in ("version", "size"):
        if not _is_int(encoding.get(key)):
            raise _bad(path, f"encoding.{key}", "an integer >= 0", encoding.get(key))
    versions = obj("versions")
    if not all(isinstance(v, str) for v in versions.values()):
        raise _bad(path, "versions", "an object of version strings", versions)
    counts = obj("counts")
    for key in ("n_tasks", "n_success", "n_solves"):
        if not _is_int(counts.get(key)):
            raise _bad(path, f"counts.{key}", "an integer >= 0", counts.get(key))
    if not _is_number(obj("times").get("solve_time_s_total")):
        raise _bad(path, "times.solve_time_s_total", "a finite number", meta["times"].get("solve_time_s_total"))
    runs = obj("runs")
    if not _is_int(runs.get("bytes")) or not isinstance(runs.get("kept"), bool):
        raise _bad(path, "runs", 'an object {"bytes": integer, "kept": boolean}', runs)
    families = obj("families")
    if sorted(families) != sorted(fams):
        raise _bad(path, "families", f"an object with one entry per config.families {fams}", sorted(families))
    for f, entry in families.items():
        _check_family_entry(path, f, entry)


def _check_family_entry(path: Path, family: str, entry: Any) -> None:
    where = f"families.{family}"
    if not isinstance(entry, dict):
        raise _bad(path, where, "an object", entry)
    if entry.get("shard") != f"{family}.npz":
        raise _bad(path, f"{where}.shard", f"{family + '.npz'!r}, a file of the dataset folder", entry.get("shard"))
    if not isinstance(entry.get("sha256"), str):
        raise _bad(path, f"{where}.sha256", "a hex string", entry.get("sha256"))
    for key in ("bytes", "n_success", "n_tasks"):
        if not _is_int(entry.get(key)):
            raise _bad(path, f"{where}.{key}", "an integer >= 0", entry.get(key))
    if not isinstance(entry.get("layout"), dict):
        raise _bad(path, f"{where}.layout", "an object (the NLP layout)", entry.get("layout"))
    sizes = entry.get("sizes")
    if not isinstance(sizes, dict) or not all(_is_int(sizes.get(k), 1) for k in ("n_variables", "n_constraints")):
        raise _bad(path, f"{where}.sizes", '{"n_variables": int, "n_constraints": int}', sizes)


def check_arrays(path: Path, arrays: Mapping[str, np.ndarray], n_success: int) -> None:
    """Raise `CorruptDatasetError` unless the shard's arrays agree with themselves and with the metadata: the
    encodings are finite, a task is solved exactly when one of its starts is, every solved row's optimum, multipliers
    and posture are finite, and the metadata's success count is the shard's."""
    hint = "regenerate the dataset with `mol-env data generate` into a new --out"
    if not np.all(np.isfinite(arrays["encoding"])):
        raise CorruptDatasetError(f"{path}: the task encodings are not all finite; {hint}")
    success = np.asarray(arrays["success"], dtype=bool)
    if not np.array_equal(success, np.asarray(arrays["start_success"], dtype=bool).any(axis=1)):
        raise CorruptDatasetError(f"{path}: 'success' disagrees with 'start_success' (solved = some start solved)")
    for key in SOLVED_FINITE:
        a = np.asarray(arrays[key], dtype=float)[success]
        if not np.all(np.isfinite(a)):
            rows = int((~np.isfinite(a.reshape(len(a), -1))).any(axis=1).sum())
            raise CorruptDatasetError(
                f"{path}: array {key!r} holds NaN or inf in {rows} of its {len(a)} solved tasks: a model would "
                f"train on garbage; {hint}"
            )
    if int(success.sum()) != n_success:
        raise CorruptDatasetError(
            f"{path}: {int(success.sum())} solved tasks, the metadata says {n_success}; the files disagree; {hint}"
        )


def legacy_dataset_files(folder: Path) -> list[str] | None:
    """What a dataset folder of an earlier version (no owner marker) holds of the tool's: a finished dataset's
    metadata.json and shards, and `runs/` when it is a batch run's folder; None when there is neither."""
    owned: list[str] = []
    try:
        meta = json.loads((folder / "metadata.json").read_text())
    except (OSError, UnicodeDecodeError, ValueError):
        meta = None
    if isinstance(meta, dict) and meta.get("schema") == "mol_env.dataset/1":
        owned.append("metadata.json")
        fams = meta.get("families")
        owned += [f"{f}.npz" for f in fams if isinstance(f, str) and "/" not in f] if isinstance(fams, dict) else []
    try:
        manifest = json.loads((folder / "runs" / "manifest.json").read_text())
    except (OSError, UnicodeDecodeError, ValueError):
        manifest = None
    if isinstance(manifest, dict) and manifest.get("schema") == "mol_env.batch/1":
        owned.append("runs")
    return owned or None
