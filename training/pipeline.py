"""Dataset → model folder: train the network, keep the nearest-neighbour memory, record how.

    summary = train_model_folder(arrays, "model/", NetConfig(), TrainConfig(), dataset_meta=meta)

Writes, each atomically: `warmstart.pt` (the network of the best validation epoch, `training.checkpoint`),
`knn.npz` (every solved task, `training.memory`), `train.json` (configs, split sizes, best epoch and loss,
wall time, the dataset's metadata and the loss history) and `loss.png` (training and validation loss per
epoch).
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from solvers.atomic import atomic_path, write_text_atomic
from solvers.jsonio import dumps_strict
from solvers.robots.model import RobotModel, coman
from training.checkpoint import save_checkpoint
from training.dataset_store import Dataset
from training.errors import DatasetError
from training.memory import save_memory
from training.model import NetConfig
from training.owned_folder import OwnedFolder
from training.pretrained import MEMORY_FILE, NETWORK_FILE, TRAIN_FILE
from training.train import FamilyArrays, TrainConfig, TrainResult, train_network
from training.versions import package_versions

TRAIN_SCHEMA = "mol_env.train/1"


def arrays_from_dataset(dataset: Dataset) -> dict[str, FamilyArrays]:
    """The successful tasks of each family of a loaded dataset (`training.dataset_store.load_dataset`), with the
    layout of the stage their vectors belong to."""
    out = {}
    for f, d in dataset.successful().families.items():
        if len(d) == 0:
            raise DatasetError(f"family {f!r} of {dataset.path} has no solved task; generate more tasks")
        layout = dataset.metadata["families"][f]["layout"]
        out[f] = FamilyArrays(d["encoding"], d["x"], d["lam_g"], d["lam_x"], layout)
    return out


def dataset_summary(dataset: Dataset) -> dict[str, Any]:
    """What a model records of its training data: the generation settings and per-family counts."""
    meta = dataset.metadata
    keep = ("schema", "config", "command", "counts", "seeds")
    return {k: meta[k] for k in keep if k in meta} | {"path": str(dataset.path), "stats": dataset.stats()}


MODEL_FILES = (NETWORK_FILE, MEMORY_FILE, TRAIN_FILE, "loss.png")


def legacy_model_files(folder: Path) -> list[str] | None:
    """A model folder of an earlier version (no owner marker): its train.json of schema `TRAIN_SCHEMA` marks the
    files of `MODEL_FILES` as the tool's; None without one."""
    try:
        doc = json.loads((folder / TRAIN_FILE).read_text())
    except (OSError, UnicodeDecodeError, ValueError):
        return None
    return list(MODEL_FILES) if isinstance(doc, dict) and doc.get("schema") == TRAIN_SCHEMA else None


def model_folder(out_dir: str | os.PathLike[str]) -> OwnedFolder:
    """The model folder as `mol-env train` owns it (`training.owned_folder`); `.check(force)` before any work."""
    return OwnedFolder(out_dir, "model", legacy=legacy_model_files)


def train_model_folder(
    arrays: Mapping[str, FamilyArrays],
    out_dir: str | os.PathLike[str],
    net_config: NetConfig | None = None,
    train_config: TrainConfig | None = None,
    dataset_meta: Mapping[str, Any] | None = None,
    progress: bool = True,
    tensorboard: str | None = None,
    force: bool = False,
    robot: RobotModel | None = None,
) -> dict[str, Any]:
    """Train on `arrays` and write the model folder `out_dir` (module docstring); returns train.json's content.
    `robot` (default `coman()`): the robot of the dataset, whose name and fingerprint the network and the memory
    record (a model of one robot is refused for another: `CheckpointMismatchError`).

    `out_dir` must be new, empty or a model folder mol-env wrote (`ForeignFolderError` otherwise, unless `force`);
    only its `MODEL_FILES` are written, under the folder's lock, and nothing else in it is touched."""
    net_config, train_config = net_config or NetConfig(), train_config or TrainConfig()
    out = Path(out_dir)
    folder = model_folder(out)
    folder.check(force)
    with folder.locked():
        folder.claim()
        for name in MODEL_FILES:
            folder.will_write(name)
        result = train_network(arrays, net_config, train_config, progress=progress, tensorboard=tensorboard)
        return _write_model(out, result, arrays, net_config, train_config, dict(dataset_meta or {}), robot)


def _write_model(
    out: Path,
    result: TrainResult[Any],
    arrays: Mapping[str, FamilyArrays],
    net_config: NetConfig,
    train_config: TrainConfig,
    dataset: dict[str, Any],
    robot: RobotModel | None = None,
) -> dict[str, Any]:
    save_checkpoint(out / NETWORK_FILE, result.net, train_config.to_dict(), extra={"dataset": dataset}, robot=robot)
    save_memory(out / MEMORY_FILE, arrays, extra={"dataset": dataset}, robot=robot)
    validated = result.n_val > 0
    summary = {
        "schema": TRAIN_SCHEMA,
        "net_config": net_config.to_dict(),
        "train_config": train_config.to_dict(),
        "families": {f: a.n for f, a in arrays.items()},
        "n_train": result.n_train,
        "n_val": result.n_val,
        "epochs_run": len(result.history),
        "best_epoch": result.best_epoch,
        "selected_on": "validation" if validated else "training",  # the loss that picked the kept epoch
        "best_loss": result.best_val_loss,
        "best_val_loss": result.best_val_loss if validated else None,  # None: no validation tasks
        "wall_time_s": result.wall_time_s,
        "robot": (robot or coman()).name,
        "versions": package_versions(),
        "dataset": dataset,
        "history": result.history,  # a NaN validation loss (none to validate on) is written as null
    }
    write_text_atomic(out / TRAIN_FILE, dumps_strict(summary, indent=1))
    plot_loss(result, out / "loss.png")
    return summary


def plot_loss(result: TrainResult[Any], path: Path) -> Path:
    """Training and validation loss per epoch (log scale), the kept epoch marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    epochs = [r["epoch"] for r in result.history]
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.semilogy(epochs, [r["train_loss"] for r in result.history], label="training")
    if any(r["val_loss"] == r["val_loss"] for r in result.history):  # not all NaN
        ax.semilogy(epochs, [r["val_loss"] for r in result.history], label="validation")
    ax.axvline(result.best_epoch, color="k", lw=0.8, ls="--", label=f"kept (epoch {result.best_epoch})")
    ax.set_xlabel("epoch")
    ax.set_ylabel("loss (standardised MSE)")
    ax.legend()
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=120)
    plt.close(fig)
    return path
