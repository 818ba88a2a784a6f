"""A tiny dataset and helpers to damage it as a user (or an editor) would, for the data-safety tests."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from training.dataset import generate_dataset
from training.dataset_store import METADATA_FILE, write_shard

FAMILY = "standing"
N_TASKS = 3  # one start each: 3 solves, about a second


def tiny_dataset(out: Path, **kw: Any) -> Any:
    args = {"families": [FAMILY], "n_tasks": N_TASKS, "starts": 1, "backend": "serial", "chunk_size": 1}
    return generate_dataset(out, **(args | {"progress": False} | kw))


def copy_of(folder: Path, dest: Path) -> Path:
    return Path(shutil.copytree(folder, dest))


def edit_metadata(folder: Path, change: Any) -> None:
    meta = json.loads((folder / METADATA_FILE).read_text())
    change(meta)
    (folder / METADATA_FILE).write_text(json.dumps(meta))


def rewrite_shard(folder: Path, family: str, change: Any) -> None:
    """Change a shard's arrays and recompute its hash in the metadata (so the checksum passes)."""
    with np.load(folder / f"{family}.npz", allow_pickle=False) as npz:
        arrays = {k: npz[k] for k in npz.files}
    change(arrays)
    digest = write_shard(folder / f"{family}.npz", arrays)
    edit_metadata(folder, lambda m: m["families"][family].__setitem__("sha256", digest))


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file under `folder` (relative path -> bytes)."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}
