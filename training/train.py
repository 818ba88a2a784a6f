"""Supervised training of the warm-start network on solved tasks (best optimum per task).

    result = train_network(arrays, NetConfig(candidates=1), TrainConfig(epochs=2000))
    result.net, result.history, result.best_epoch

`arrays`: family → `FamilyArrays` (task encodings and the best solution's solver vector and multipliers, the
successful tasks of a dataset: `training.dataset`). Each family's tasks are split into training and
validation sets (`val_fraction`, seeded); every epoch runs minibatches over all families (Adam), and the
weights of the epoch with the lowest validation loss are kept (early stopping after `patience` epochs without
improvement).
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from typing import Any, Generic, TypeVar

import numpy as np
import torch

from mol_env.encoding import OBS_SIZE
from solvers.errors import MolEnvError
from training.errors import TrainingError
from training.model import HeadSpec, NetConfig, WarmStartNet, wta_loss

FLOAT32_MAX = float(np.finfo(np.float32).max)


@dataclass(frozen=True)
class FamilyArrays:
    """The solved tasks of one family: encoding (n, 59), x (n, n_x), lam_g (n, n_g), lam_x (n, n_x), and the
    `nlp_layout` of the stage the vectors belong to."""

    encoding: np.ndarray
    x: np.ndarray
    lam_g: np.ndarray
    lam_x: np.ndarray
    layout: dict

    @property
    def n(self) -> int:
        return int(self.encoding.shape[0])

    def subset(self, rows: np.ndarray) -> FamilyArrays:
        return FamilyArrays(self.encoding[rows], self.x[rows], self.lam_g[rows], self.lam_x[rows], self.layout)


@dataclass(frozen=True)
class TrainConfig:
    """Optimiser settings (JSON-able, stored in checkpoints)."""

    epochs: int = 3000
    batch_size: int = 128
    lr: float = 1e-3
    weight_decay: float = 1e-5
    val_fraction: float = 0.1
    patience: int = 300
    seed: int = 0

    def __post_init__(self) -> None:
        for key in ("epochs", "batch_size", "patience"):
            if getattr(self, key) < 1:
                raise MolEnvError(f"{key} must be >= 1, got {getattr(self, key)}")
        if not 0.0 <= self.val_fraction < 1.0:
            raise MolEnvError(f"val_fraction must be in [0, 1), got {self.val_fraction}")
        if not (self.lr > 0 and math.isfinite(self.lr)):
            raise MolEnvError(f"lr must be a finite number > 0, got {self.lr}")
        if not (self.weight_decay >= 0 and math.isfinite(self.weight_decay)):
            raise MolEnvError(f"weight_decay must be a finite number >= 0, got {self.weight_decay}")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


NetT = TypeVar("NetT")


@dataclass
class TrainResult(Generic[NetT]):
    """The trained network (best validation epoch), the per-epoch history and the split sizes (the per-family
    `WarmStartNet` here; `training.general.train` returns the general network the same way)."""

    net: NetT
    history: list[dict[str, float]] = field(default_factory=list)
    best_epoch: int = 0
    best_val_loss: float = math.inf
    n_train: int = 0
    n_val: int = 0
    wall_time_s: float = 0.0


def split(n: int, val_fraction: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(train rows, validation rows) of n tasks; at least one of each when n >= 2 and val_fraction > 0."""
    order = rng.permutation(n)
    n_val = 0 if val_fraction == 0 or n < 2 else max(1, round(val_fraction * n))
    return np.sort(order[n_val:]), np.sort(order[:n_val])


def train_network(
    arrays: Mapping[str, FamilyArrays],
    net_config: NetConfig | None = None,
    config: TrainConfig | None = None,
    progress: bool = True,
    tensorboard: str | None = None,
    on_epoch: Callable[[dict[str, float]], None] | None = None,
) -> TrainResult[WarmStartNet]:
    """Train a `WarmStartNet` on `arrays` (see the module docstring); `tensorboard`: a log folder."""
    from tqdm.auto import tqdm

    net_config, config = net_config or NetConfig(), config or TrainConfig()
    check_family_arrays(arrays)
    torch.manual_seed(config.seed)
    rng = np.random.default_rng(config.seed)
    heads = {f: HeadSpec(a.x.shape[1], a.lam_g.shape[1], a.layout) for f, a in arrays.items()}
    net = WarmStartNet(net_config, heads)
    parts = {f: split(a.n, config.val_fraction, rng) for f, a in arrays.items()}
    train = {f: arrays[f].subset(tr) for f, (tr, _) in parts.items()}
    val = {f: arrays[f].subset(va) for f, (_, va) in parts.items() if va.size}
    net.set_input_stats(np.concatenate([a.encoding for a in train.values()]))
    tensors: dict[str, dict[str, tuple[torch.Tensor, torch.Tensor]]] = {"train": {}, "val": {}}
    for f, a in train.items():
        net.set_target_stats(f, net.targets_of(a.x, a.lam_g, a.lam_x))
    for name, part in (("train", train), ("val", val)):
        for f, a in part.items():
            enc = torch.as_tensor(np.asarray(a.encoding, dtype=np.float32))
            tensors[name][f] = (enc, net.standardise_targets(f, net.targets_of(a.x, a.lam_g, a.lam_x)))
    weights = {f: net.loss_weights(f) for f in arrays}
    opt = torch.optim.AdamW(net.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    writer = _writer(tensorboard)
    result = TrainResult(net, n_train=sum(a.n for a in train.values()), n_val=sum(a.n for a in val.values()))
    best_state, since_best, t0 = copy.deepcopy(net.state_dict()), 0, time.perf_counter()
    bar = tqdm(range(config.epochs), disable=not progress, desc="train", unit="epoch")
    for epoch in bar:
        net.train()
        total, count = 0.0, 0
        for f, (enc, y) in tensors["train"].items():
            for rows in torch.randperm(enc.shape[0]).split(config.batch_size):
                loss = wta_loss(net(enc[rows], f), y[rows], weights[f], net_config.wta_spread)
                opt.zero_grad()
                loss.backward()
                opt.step()
                total, count = total + loss.item() * rows.numel(), count + rows.numel()
        row = {"epoch": epoch, "train_loss": total / count, "val_loss": _evaluate(net, tensors["val"], weights)}
        result.history.append(row)
        score = row["val_loss"] if tensors["val"] else row["train_loss"]
        if score < result.best_val_loss:
            result.best_val_loss, result.best_epoch, since_best = score, epoch, 0
            best_state = copy.deepcopy(net.state_dict())
        else:
            since_best += 1
        bar.set_postfix(train=f"{row['train_loss']:.4f}", val=f"{row['val_loss']:.4f}", best=result.best_epoch)
        if writer is not None:
            writer.add_scalar("loss/train", row["train_loss"], epoch)
            writer.add_scalar("loss/val", row["val_loss"], epoch)
        if on_epoch is not None:
            on_epoch(row)
        if since_best >= config.patience:
            break
    bar.close()
    if writer is not None:
        writer.close()
    if not math.isfinite(result.best_val_loss):
        raise TrainingError(
            f"training diverged: the loss was not finite in any of {len(result.history)} epochs; lower --lr "
            f"(now {config.lr:g}) or check the dataset (`mol-env data info`); no model was written"
        )
    net.load_state_dict(best_state)
    net.eval()
    result.wall_time_s = time.perf_counter() - t0
    return result


def check_family_arrays(arrays: Mapping[str, FamilyArrays]) -> None:
    """Raise `TrainingError` unless every family has at least one task, arrays of agreeing shapes (encoding (n, 59),
    x and lam_x (n, n_x), lam_g (n, n_g)) and only finite numbers: a model never trains on garbage."""
    if not arrays:
        raise TrainingError("training needs at least one family with solved tasks")
    for f, a in arrays.items():
        if a.n == 0:
            raise TrainingError(f"family {f!r} has no solved task: training needs at least one per family")
        n = a.n
        shapes = {"encoding": (n, OBS_SIZE), "x": (n, None), "lam_g": (n, None), "lam_x": (n, None)}
        for key, (rows, cols) in shapes.items():
            v = np.asarray(getattr(a, key))
            if v.ndim != 2 or v.shape[0] != rows or (cols is not None and v.shape[1] != cols):
                raise TrainingError(f"family {f!r}: {key} has shape {v.shape}, expected ({rows}, {cols or 'n'})")
            if not np.all(np.isfinite(v)):
                raise TrainingError(f"family {f!r}: {key} holds NaN or inf; a model would train on garbage")
            if v.size and float(np.max(np.abs(v))) > FLOAT32_MAX:  # the network trains in float32
                raise TrainingError(f"family {f!r}: {key} holds numbers beyond float32's range (|v| > 3.4e38)")
        if a.lam_x.shape[1] != a.x.shape[1]:
            raise TrainingError(f"family {f!r}: lam_x has {a.lam_x.shape[1]} columns, x has {a.x.shape[1]}")


def _evaluate(
    net: WarmStartNet, parts: Mapping[str, tuple[torch.Tensor, torch.Tensor]], weights: Mapping[str, torch.Tensor]
) -> float:
    """The loss over every family's validation tasks (weighted by their counts); NaN without any."""
    if not parts:
        return math.nan
    net.eval()
    total, count = 0.0, 0
    with torch.no_grad():
        for f, (enc, y) in parts.items():
            total += float(wta_loss(net(enc, f), y, weights[f], net.config.wta_spread)) * enc.shape[0]
            count += enc.shape[0]
    return total / count


def _writer(folder: str | None) -> Any:
    if folder is None:
        return None
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:
        raise MolEnvError("TensorBoard logging needs the tensorboard package: pip install tensorboard") from None
    return SummaryWriter(folder)
