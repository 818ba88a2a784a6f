"""Warm-start network checkpoints: save, and load safely (`torch.load(weights_only=True)`), refusing tampered or
mismatched files.

    save_checkpoint("model/warmstart.pt", result.net, train_config, extra={"dataset": ...})
    net, meta = load_checkpoint("model/warmstart.pt")          # CheckpointError / CheckpointMismatchError

`write_payload` / `read_payload` are the file format of any network's checkpoint (the general warm-starter's
too, `training.general.model`). A checkpoint is one torch file holding only tensors and JSON-like values:
`schema`, the `state_dict`, the network config (`NetConfig`), the training config, the per-family heads (n_x,
n_g and the solver layout of the stage they predict), the robot's name and fingerprint, the task encoding's
version, the package versions (mol_env, torch, numpy, casadi) and `extra` (e.g. the dataset's metadata).
`content_sha256` covers all of it (the JSON of the metadata and the bytes of every tensor), so a file edited in
place is refused even when it still loads. Written atomically (a temp file, then a rename).
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch

from solvers.atomic import atomic_path
from solvers.robots.model import RobotModel, coman
from training.errors import CheckpointError, CheckpointMismatchError
from training.memory import check_layouts
from training.model import HeadSpec, NetConfig, WarmStartNet
from training.versions import encoding_version, package_versions, robot_fingerprint

CHECKPOINT_SCHEMA = "mol_env.warmstart_net/1"


def _content_hash(meta: Mapping[str, Any], state: Mapping[str, torch.Tensor]) -> str:
    h = hashlib.sha256(json.dumps(meta, sort_keys=True).encode())
    for key in sorted(state):
        t = state[key].detach().cpu().contiguous()
        h.update(key.encode())
        h.update(str(tuple(t.shape)).encode())
        h.update(t.numpy().tobytes())
    return h.hexdigest()


def save_checkpoint(
    path: str | os.PathLike[str],
    net: WarmStartNet,
    train_config: Mapping[str, Any] | None = None,
    extra: Mapping[str, Any] | None = None,
    robot: RobotModel | None = None,
) -> Path:
    """Write `net` and its metadata to `path` atomically; returns the path."""
    robot = robot or coman()
    meta = {
        "schema": CHECKPOINT_SCHEMA,
        "net_config": net.config.to_dict(),
        "train_config": dict(train_config or {}),
        "heads": {f: {"n_x": s.n_x, "n_g": s.n_g, "layout": s.layout} for f, s in net.heads.items()},
        "robot": robot.name,
        "robot_fingerprint": robot_fingerprint(robot),
        "encoding_version": encoding_version(),
        "versions": package_versions(),
        "extra": json.loads(json.dumps(dict(extra or {}))),
    }
    return write_payload(path, meta, net.state_dict())


def write_payload(path: str | os.PathLike[str], meta: Mapping[str, Any], state: Mapping[str, torch.Tensor]) -> Path:
    """Write {meta, state_dict, content_sha256} to `path` atomically (any network's checkpoint); returns the path."""
    state = {k: v.detach().cpu().clone() for k, v in state.items()}
    payload = {"meta": dict(meta), "state_dict": state, "content_sha256": _content_hash(meta, state)}
    path = Path(path)
    with atomic_path(path) as tmp:
        torch.save(payload, tmp)
    return path


def load_checkpoint(
    path: str | os.PathLike[str], robot: RobotModel | None = None
) -> tuple[WarmStartNet, dict[str, Any]]:
    """(network in eval mode, metadata) from `path`; raises `CheckpointError` for a file that is not an intact
    checkpoint and `CheckpointMismatchError` for one made for another robot or task encoding."""
    robot = robot or coman()
    path = Path(path)
    meta, state = read_payload(
        path, CHECKPOINT_SCHEMA, ("robot", "robot_fingerprint", "encoding_version", "heads", "net_config")
    )
    if meta["robot"] != robot.name or meta["robot_fingerprint"] != robot_fingerprint(robot):
        raise CheckpointMismatchError(
            f"{path} was trained for robot {meta['robot']!r} with other parameters than this {robot.name!r} model; "
            "retrain it on a dataset of this robot (`mol-env data generate`, then `mol-env train`)"
        )
    if meta["encoding_version"] != encoding_version():
        raise CheckpointMismatchError(
            f"{path} uses task encoding version {meta['encoding_version']}, this code has {encoding_version()}; "
            "retrain it (`mol-env train`)"
        )
    check_layouts(path, {f: h["layout"] for f, h in meta["heads"].items()}, robot)
    heads = {f: HeadSpec(int(h["n_x"]), int(h["n_g"]), h["layout"]) for f, h in meta["heads"].items()}
    net = WarmStartNet(NetConfig.from_dict(meta["net_config"]), heads)
    try:
        net.load_state_dict(state)
    except RuntimeError as e:
        raise CheckpointError(f"{path}: the weights do not fit the stored network config ({e})") from None
    net.eval()
    return net, meta


def read_payload(
    path: str | os.PathLike[str], schema: str, required: tuple[str, ...]
) -> tuple[dict[str, Any], dict[str, torch.Tensor]]:
    """(meta, state_dict) of a checkpoint file of `schema` whose metadata has the keys `required`, loaded with
    `torch.load(weights_only=True)` and its content hash checked; `CheckpointError` otherwise."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"no checkpoint at {path}; train one with `mol-env train --data DIR --out DIR`")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # a truncated zip, a pickle with code in it, ...: never trusted
        first = (str(e).splitlines() or [""])[0][:200]  # a 0-byte file raises with an empty message
        size = path.stat().st_size
        raise CheckpointError(
            f"{path} is not a readable checkpoint ({size} bytes; {type(e).__name__}{': ' + first if first else ''}); "
            "retrain it or restore the original file"
        ) from None
    if not isinstance(payload, dict) or not {"meta", "state_dict", "content_sha256"} <= set(payload):
        raise CheckpointError(f"{path} is not a mol_env warm-start checkpoint (no meta/state_dict/content_sha256)")
    meta, state = payload["meta"], payload["state_dict"]
    if not isinstance(meta, dict) or meta.get("schema") != schema:
        found = meta.get("schema") if isinstance(meta, dict) else None
        raise CheckpointError(f"{path}: schema {found!r} is not {schema!r}")
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise CheckpointError(f"{path}: its state_dict is not a mapping of tensors")
    missing = set(required) - set(meta)
    if missing:
        raise CheckpointError(f"{path}: its metadata lacks {sorted(missing)}")
    if _content_hash(meta, state) != payload["content_sha256"]:
        raise CheckpointError(f"{path} was modified after it was saved (content hash mismatch); retrain or restore it")
    return meta, state
