"""`mol-env general train`: the general network from limbwise data, written into an owned model folder.

    summary = train_general_model("data/general", "model/general", epochs=1500)

With `heads`, the structure heads are fitted after the shared network (`training.general.heads`); with
`updates`, the structure updates (`training.general.updates`). With `base`, the shared network is not trained but
read from that model folder, with its settings and its train.json's training record (and "base": the folder). It
must have been trained on the same data and fraction (checked against its train.json), so that the split is its
own and the heads or updates are chosen on rows it never trained on.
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
from training.errors import TrainingError
from training.general.data import GeneralData, load_joined
from training.general.guesser import GENERAL_FILE
from training.general.heads import HeadsConfig
from training.general.model import GeneralConfig, GeneralNet, load_general_checkpoint, save_general_checkpoint
from training.general.train import (
    fit_structure_heads,
    fit_structure_updates,
    general_split,
    train_general,
    training_rows,
)
from training.general.updates import UpdatesConfig
from training.owned_folder import OwnedFolder
from training.train import TrainConfig

TRAIN_FILE = "train.json"
RECORD = ("best_epoch", "best_val_loss", "epochs_run", "n_train", "n_val", "wall_time_s")  # the shared net's training


def _data_record(data: GeneralData) -> dict[str, Any]:
    """train.json's "data": the data's configs, counts and number of rows (JSON round-tripped)."""
    record = {"config": data.meta.get("config"), "counts": data.meta.get("counts"), "rows": len(data)}
    return json.loads(json.dumps(record))


def read_base(base: str | os.PathLike[str]) -> tuple[GeneralNet, dict[str, Any]]:
    """(the shared network, its train.json) of the model folder `base`; `TrainingError` unless it holds a shared
    network (no heads, no updates) and its training record."""
    folder = Path(base)
    net, _ = load_general_checkpoint(folder / GENERAL_FILE)
    if net.config.structure_heads or net.config.structure_updates:
        raise TrainingError(f"--base {folder} has structure heads or updates; give a shared network's folder")
    try:
        record = json.loads((folder / TRAIN_FILE).read_text())
        TrainConfig(**record["train_config"])
        if missing := [k for k in RECORD if k not in record]:
            raise KeyError(", ".join(missing))
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise TrainingError(
            f"--base {folder}: no readable {TRAIN_FILE} with its train_config and training record ({e})"
        ) from None
    return net, record


def train_general_model(
    data_path: str | os.PathLike[str] | Sequence[str | os.PathLike[str]],
    out_dir: str | os.PathLike[str],
    net_config: GeneralConfig | None = None,
    config: TrainConfig | None = None,
    force: bool = False,
    fraction: float = 1.0,
    heads: HeadsConfig | None = None,
    updates: UpdatesConfig | None = None,
    base: str | os.PathLike[str] | None = None,
) -> dict[str, Any]:
    """Train on `data_path` (a `general.npz` or its folder, or several, joined) and write the model folder; returns
    train.json's content. `fraction` < 1 trains on that share of the tasks (seeded; the data-efficiency curve).
    `heads` / `updates`: then fit the structure heads (`training.general.heads`) or the structure updates
    (`training.general.updates`) on the same split. `base`: the shared network of that model folder instead of
    training one (module docstring; `net_config` and `config` are then its own)."""
    if heads is not None and updates is not None:
        raise TrainingError("give structure heads or structure updates, not both")
    if base is not None and Path(base).resolve() == Path(out_dir).resolve():
        raise TrainingError(
            f"--base {base} is the --out folder: the new model would replace the shared network it is built on; "
            "give another --out"
        )
    net_config, config = net_config or GeneralConfig(), config or TrainConfig(epochs=1500, patience=150)
    shared, record = read_base(base) if base is not None else (None, {})
    if shared is not None:
        net_config, config = shared.config, TrainConfig(**record["train_config"])
    paths = [data_path] if isinstance(data_path, (str, os.PathLike)) else list(data_path)
    data = load_joined(paths).fraction(fraction, config.seed)
    if shared is not None and (record.get("data") != _data_record(data) or record.get("fraction") != fraction):
        raise TrainingError(
            f"--base {base} was trained on other data or another --fraction than these (its rows "
            f"{(record.get('data') or {}).get('rows')}, these {len(data)}); give the data it was trained on"
        )
    folder = OwnedFolder(out_dir, "general-model")
    folder.check(force)
    with folder.locked():
        folder.claim()
        ckpt, info = folder.will_write(GENERAL_FILE), folder.will_write(TRAIN_FILE)
        if shared is None:
            result = train_general(data, net_config, config)
            net = result.net
            record = {k: getattr(result, k) for k in RECORD if k != "epochs_run"} | {"epochs_run": len(result.history)}
        else:
            net, record = shared, {k: record[k] for k in RECORD} | {"base": str(base)}
        if heads is not None or updates is not None:
            enc, targets, masks = training_rows(data)
            rows = general_split(len(data), config)
        if heads is not None:
            net, head_report = fit_structure_heads(net, enc, targets, masks, *rows, heads)
        if updates is not None:
            net, update_report = fit_structure_updates(net, enc, targets, masks, *rows, updates)
        summary = {
            "net_config": net_config.to_dict(),
            "train_config": config.to_dict(),
            "data": _data_record(data),
            "fraction": fraction,
        } | {k: record[k] for k in (*RECORD, "base") if k in record}
        if heads is not None:
            summary["structure_heads"] = {"config": heads.to_dict(), "structures": head_report}
        if updates is not None:
            summary["structure_updates"] = {"config": updates.to_dict(), "structures": update_report}
        save_general_checkpoint(ckpt, net, config.to_dict(), extra={"data": summary["data"]})
        write_text_atomic(info, json.dumps(summary, indent=2))
    return summary


def shipped_dir() -> Path:
    """training/pretrained/general: the shipped general model."""
    from training.general.guesser import GENERAL_DIR
    from training.pretrained import PRETRAINED_DIR

    return PRETRAINED_DIR / GENERAL_DIR
