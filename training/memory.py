"""The nearest-neighbour memory on disk: the solved training tasks of each family, as one compressed `.npz`.

    save_memory("model/knn.npz", arrays, extra={"dataset": ...})
    knn = NearestNeighbourGuesser(load_memory("model/knn.npz"))

Keys: `<family>.encoding` (n, 59), `<family>.x` (n, n_x), `<family>.lam_g` (n, n_g), `<family>.lam_x` (n, n_x),
all float32 (a retrieved start is solved again, so float32's 1e-7 relative error is harmless), and `meta`: a
JSON string (schema, robot name and fingerprint, encoding version, per-family solver layouts, `extra`). Loaded
with `allow_pickle=False`; written atomically. A file that is unreadable, inconsistent or made for another
robot or encoding raises `CheckpointError` / `CheckpointMismatchError`.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from mol_env.encoding import OBS_SIZE
from solvers.atomic import atomic_path
from solvers.robots.model import RobotModel, coman
from training.errors import CheckpointError, CheckpointMismatchError
from training.train import FamilyArrays
from training.versions import encoding_version, robot_fingerprint

MEMORY_SCHEMA = "mol_env.knn_memory/1"
FIELDS = ("encoding", "x", "lam_g", "lam_x")


def save_memory(
    path: str | os.PathLike[str],
    arrays: Mapping[str, FamilyArrays],
    extra: Mapping[str, Any] | None = None,
    robot: RobotModel | None = None,
) -> Path:
    robot = robot or coman()
    meta = {
        "schema": MEMORY_SCHEMA,
        "robot": robot.name,
        "robot_fingerprint": robot_fingerprint(robot),
        "encoding_version": encoding_version(),
        "layouts": {f: a.layout for f, a in arrays.items()},
        "counts": {f: a.n for f, a in arrays.items()},
        "extra": json.loads(json.dumps(dict(extra or {}))),
    }
    data = {f"{f}.{k}": np.asarray(getattr(a, k), dtype=np.float32) for f, a in arrays.items() for k in FIELDS}
    path = Path(path)
    if path.suffix != ".npz":
        raise CheckpointError(f"a memory file name ends in .npz, got {path}")
    with atomic_path(path) as tmp:
        np.savez_compressed(tmp, meta=np.array(json.dumps(meta)), **data)
    return path


def load_memory(path: str | os.PathLike[str], robot: RobotModel | None = None) -> dict[str, FamilyArrays]:
    """The per-family arrays of a memory file (`read_memory` without the metadata)."""
    return read_memory(path, robot)[0]


def read_memory(
    path: str | os.PathLike[str], robot: RobotModel | None = None
) -> tuple[dict[str, FamilyArrays], dict[str, Any]]:
    """(per-family arrays, metadata) of a memory file, checked against `robot` and this code (module docstring)."""
    robot = robot or coman()
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"no nearest-neighbour memory at {path}; `mol-env train` writes one (knn.npz)")
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            raw = {k: z[k] for k in z.files if k != "meta"}
    except Exception as e:
        raise CheckpointError(f"{path} is not a readable memory file ({type(e).__name__}: {e}); retrain it") from None
    if not isinstance(meta, dict) or meta.get("schema") != MEMORY_SCHEMA:
        raise CheckpointError(f"{path}: not a {MEMORY_SCHEMA} file")
    missing = {"robot", "robot_fingerprint", "encoding_version", "layouts", "counts"} - set(meta)
    if missing or not isinstance(meta["layouts"], dict) or not isinstance(meta["counts"], dict):
        raise CheckpointError(f"{path}: its metadata lacks {sorted(missing) or 'well-formed layouts/counts'}")
    if meta["robot"] != robot.name or meta["robot_fingerprint"] != robot_fingerprint(robot):
        raise CheckpointMismatchError(
            f"{path} was built for robot {meta['robot']!r} with other parameters than this {robot.name!r} model; "
            "retrain (`mol-env train`)"
        )
    if meta["encoding_version"] != encoding_version():
        raise CheckpointMismatchError(
            f"{path} uses task encoding version {meta['encoding_version']}, this code has {encoding_version()}; "
            "retrain (`mol-env train`)"
        )
    check_layouts(path, meta["layouts"], robot)
    out = {}
    for f, layout in meta["layouts"].items():
        try:
            a = FamilyArrays(*(raw[f"{f}.{k}"].astype(float) for k in FIELDS), layout)
        except KeyError as e:
            raise CheckpointError(f"{path}: family {f!r} lacks the array {e}") from None
        n_x = max(stop for _, stop in layout["variables"].values())
        n_g = max(stop for _, stop in layout["constraints"].values())
        shapes = [a.encoding.shape[1:], a.x.shape[1:], a.lam_g.shape[1:], a.lam_x.shape[1:]]
        rows = {v.shape[0] if v.ndim else -1 for v in (a.encoding, a.x, a.lam_g, a.lam_x)}
        if shapes != [(OBS_SIZE,), (n_x,), (n_g,), (n_x,)] or rows != {meta["counts"].get(f)}:
            raise CheckpointError(f"{path}: the arrays of family {f!r} do not match its layout or count")
        out[f] = a
    return out, meta


def check_layouts(path: Path, layouts: Mapping[str, Any], robot: RobotModel | None = None) -> None:
    """Refuse (`CheckpointMismatchError`) stored solver layouts that differ from this code's: each family's
    final-stage NLP layout, built now for its nominal task on `robot` (default `coman()`;
    `training.dataset_store.family_layout`): a robot's own constraints (an ankle's reach) are in its layout."""
    from solvers.tasks.sampling import family_names
    from training.dataset_store import family_layout

    for f, layout in layouts.items():
        if f not in family_names():
            raise CheckpointMismatchError(f"{path}: unknown family {f!r}; retrain (`mol-env train`)")
        if layout != family_layout(f, robot)[0]:
            raise CheckpointMismatchError(
                f"{path}: the solver layout of family {f!r} is not this code's (the NLP changed since it was "
                "trained); regenerate the dataset and retrain (`make train`)"
            )
