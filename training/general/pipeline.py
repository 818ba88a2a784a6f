"""`mol-env general train`: the general network from limbwise data, written into an owned model folder.

    summary = train_general_model("data/general", "model/general", epochs=1500)

With `heads`, the structure heads are fitted after the shared network (`training.general.heads`).
The folder (`training.owned_folder`, tool "general-model") receives `general.pt` (`training.general.model`,
through `training.checkpoint`'s payload: content hash, versions, no pickles) and `train.json` (the settings, the
data's config and counts, the best epoch and losses). The shipped model is `training/pretrained/general/`.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from solvers.atomic import write_text_atomic
from training.general.data import load_joined
from training.general.guesser import GENERAL_FILE
from training.general.heads import HeadsConfig
from training.general.model import GeneralConfig, save_general_checkpoint
from training.general.train import fit_structure_heads, general_split, train_general, training_rows
from training.owned_folder import OwnedFolder
from training.train import TrainConfig

TRAIN_FILE = "train.json"


def train_general_model(
    data_path: str | os.PathLike[str] | Sequence[str | os.PathLike[str]],
    out_dir: str | os.PathLike[str],
    net_config: GeneralConfig | None = None,
    config: TrainConfig | None = None,
    force: bool = False,
    fraction: float = 1.0,
    heads: HeadsConfig | None = None,
) -> dict[str, Any]:
    """Train on `data_path` (a `general.npz` or its folder, or several, joined) and write the model folder; returns
    train.json's content. `fraction` < 1 trains on that share of the tasks (seeded; the data-efficiency curve).
    `heads`: then fit the structure heads (`training.general.heads`) on the same split."""
    net_config, config = net_config or GeneralConfig(), config or TrainConfig(epochs=1500, patience=150)
    paths = [data_path] if isinstance(data_path, (str, os.PathLike)) else list(data_path)
    data = load_joined(paths).fraction(fraction, config.seed)
    folder = OwnedFolder(out_dir, "general-model")
    folder.check(force)
    with folder.locked():
        folder.claim()
        ckpt, info = folder.will_write(GENERAL_FILE), folder.will_write(TRAIN_FILE)
        result = train_general(data, net_config, config)
        net, head_report = result.net, None
        if heads is not None:
            enc, targets, masks = training_rows(data)
            net, head_report = fit_structure_heads(net, enc, targets, masks, *general_split(len(data), config), heads)
        summary = {
            "net_config": net_config.to_dict(),
            "train_config": config.to_dict(),
            "data": {"config": data.meta.get("config"), "counts": data.meta.get("counts"), "rows": len(data)},
            "fraction": fraction,
            "best_epoch": result.best_epoch,
            "best_val_loss": result.best_val_loss,
            "epochs_run": len(result.history),
            "n_train": result.n_train,
            "n_val": result.n_val,
            "wall_time_s": result.wall_time_s,
        }
        if heads is not None:
            summary["structure_heads"] = {"config": heads.to_dict(), "structures": head_report}
        save_general_checkpoint(ckpt, net, config.to_dict(), extra={"data": summary["data"]})
        write_text_atomic(info, json.dumps(summary, indent=2))
    return summary


def shipped_dir() -> Path:
    """training/pretrained/general: the shipped general model."""
    from training.general.guesser import GENERAL_DIR
    from training.pretrained import PRETRAINED_DIR

    return PRETRAINED_DIR / GENERAL_DIR
