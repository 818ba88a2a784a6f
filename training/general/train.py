"""Training of the general network on limbwise data (`training.general.data`).

    result = train_general(data, GeneralConfig(), TrainConfig(epochs=1500))
    result.net, result.history, result.best_epoch

Targets are the task-frame limbwise rows (`to_task_frame` at each task's reference point); the validation split
is `val_fraction` of the rows (seeded); AdamW on the masked loss (`training.general.model.masked_loss`), the
weights of the epoch with the lowest validation loss kept, early stopping after `patience` epochs without one.
The optimiser settings are `training.train.TrainConfig`'s.
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import torch
from torch import nn

from training.errors import TrainingError
from training.general.data import GeneralData
from training.general.heads import HeadsConfig, key_name, structure_keys
from training.general.limbwise import Limbwise, to_task_frame
from training.general.model import (
    GeneralConfig,
    GeneralNet,
    entry_loss,
    masked_loss,
    row_losses,
    targets_of,
    trimmed_mean,
)
from training.general.updates import StructureUpdate, UpdatesConfig
from training.train import TrainConfig, TrainResult, split


def training_rows(data: GeneralData) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(encodings, task-frame targets, masks) of every row of `data`."""
    a = data.arrays
    lw = to_task_frame(Limbwise(a["x"], a["lam_x"], a["lam_g"], a["x_mask"], a["g_mask"]), a["reference"])
    targets = targets_of(lw.x, lw.lam_x, lw.lam_g)
    masks = np.concatenate([a["x_mask"], a["x_mask"], a["g_mask"]], axis=1)
    if not (np.all(np.isfinite(targets)) and np.all(np.isfinite(a["encoding"]))):
        raise TrainingError("the general data holds NaN or inf; regenerate it")
    return np.asarray(a["encoding"], dtype=np.float32), targets, masks


def general_split(n: int, config: TrainConfig) -> tuple[np.ndarray, np.ndarray]:
    """(training rows, validation rows) of `n` rows: the split of `train_general` (and of the structure heads'
    fit, `training.general.heads`, so a head is chosen on rows the shared network never trained on)."""
    return split(n, config.val_fraction, np.random.default_rng(config.seed))


def validation_loss(
    pred: torch.Tensor, target: torch.Tensor, mask: torch.Tensor, weights: torch.Tensor, net_config: GeneralConfig
) -> float:
    """The early-stopping score: the masked MSE over all validation rows ("mean"), or the mean of the rows' own
    MSEs without the `val_trim` share of largest ("trimmed": a few degenerate rows, whose multipliers sit tens of
    standard deviations out, no longer decide the epoch)."""
    if net_config.validation == "mean":
        return float(masked_loss(pred, target, mask, weights))
    return trimmed_mean(row_losses(pred, target, mask, weights), net_config.val_trim)


BALANCE_CLIP = 10.0  # a structure's weight stays within [1/10, 10] of the mean loss's


def _groups(enc: np.ndarray) -> tuple[torch.Tensor, int]:
    """(the structure index of each row, the number of structures)."""
    _, index = np.unique(structure_keys(enc).astype(str), return_inverse=True)
    return torch.as_tensor(index, dtype=torch.long), int(index.max()) + 1


def _balance_weights(num: torch.Tensor, den: torch.Tensor) -> torch.Tensor:
    """Per structure: the epoch's mean loss over the structure's mean loss, clipped to [1/BALANCE_CLIP,
    BALANCE_CLIP] (a structure absent from the epoch: 1)."""
    seen = den > 0
    per = torch.where(seen, num / den.clamp_min(1e-12), torch.ones_like(num))
    mean = num.sum() / den.sum().clamp_min(1e-12)
    w = (mean / per.clamp_min(1e-12)).clamp(1 / BALANCE_CLIP, BALANCE_CLIP)
    return torch.where(seen, w, torch.ones_like(w))


def balanced_validation(
    pred: torch.Tensor, target: torch.Tensor, mask: torch.Tensor, weights: torch.Tensor, groups: torch.Tensor
) -> float:
    """The geometric mean over the structures of their validation rows' mean loss (`balance="structures"`: a
    structure whose rows are easy counts as much as a hard one)."""
    rows = row_losses(pred, target, mask, weights)
    logs = [torch.log(rows[groups == g].mean().clamp_min(1e-12)) for g in torch.unique(groups)]
    return float(torch.exp(torch.stack(logs).mean()))


def train_general(
    data: GeneralData, net_config: GeneralConfig | None = None, config: TrainConfig | None = None
) -> TrainResult[GeneralNet]:
    """Train a `GeneralNet` on `data` (module docstring)."""
    net_config, config = net_config or GeneralConfig(), config or TrainConfig()
    if len(data) < 2:
        raise TrainingError("training needs at least two solved tasks")
    torch.manual_seed(config.seed)
    enc, targets, masks = training_rows(data)
    tr, va = general_split(len(data), config)
    net = GeneralNet(net_config)
    net.set_stats(enc[tr], targets[tr], masks[tr])
    weights = net.loss_weights()
    tensors = {
        name: (
            torch.as_tensor(enc[rows]),
            net.standardise(targets[rows]),
            torch.as_tensor(masks[rows], dtype=torch.float32),
        )
        for name, rows in (("train", tr), ("val", va))
    }
    opt = torch.optim.AdamW(net.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    result = TrainResult(net, n_train=len(tr), n_val=len(va))
    best_state, since, t0 = copy.deepcopy(net.state_dict()), 0, time.perf_counter()
    e_tr, y_tr, m_tr = tensors["train"]
    groups, n_groups = _groups(enc)
    g_tr, g_va = groups[tr], groups[va]
    group_weight = torch.ones(n_groups)  # "structures" balance: each structure's rows weighted 1 / its loss
    for epoch in range(config.epochs):
        net.train()
        total, num, den = 0.0, torch.zeros(n_groups), torch.zeros(n_groups)
        for rows in torch.randperm(e_tr.shape[0]).split(config.batch_size):
            pred, m = net(e_tr[rows]), m_tr[rows]
            if net_config.balance == "structures":
                with torch.no_grad():
                    w = m * weights
                    e = entry_loss(pred, y_tr[rows], net_config.loss, net_config.huber_delta)
                    num.index_add_(0, g_tr[rows], (w * e).sum(1))
                    den.index_add_(0, g_tr[rows], w.sum(1))
                m = m * group_weight[g_tr[rows], None]
            loss = masked_loss(pred, y_tr[rows], m, weights, net_config.loss, net_config.huber_delta)
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += loss.item() * rows.numel()
        if net_config.balance == "structures":
            group_weight = _balance_weights(num, den)
        net.eval()
        with torch.no_grad():
            e_va, y_va, m_va = tensors["val"]
            val = math.nan
            if len(va) and net_config.balance == "structures":
                val = balanced_validation(net(e_va), y_va, m_va, weights, g_va)
            elif len(va):
                val = validation_loss(net(e_va), y_va, m_va, weights, net_config)
        row = {"epoch": epoch, "train_loss": total / len(tr), "val_loss": val}
        result.history.append(row)
        score = val if len(va) else row["train_loss"]
        if score < result.best_val_loss:
            result.best_val_loss, result.best_epoch, since = score, epoch, 0
            best_state = copy.deepcopy(net.state_dict())
        else:
            since += 1
        if since >= config.patience:
            break
    if not math.isfinite(result.best_val_loss):
        raise TrainingError(f"training diverged (no finite loss in {len(result.history)} epochs); lower the lr")
    net.load_state_dict(best_state)
    result.wall_time_s = time.perf_counter() - t0
    net.eval()
    return result


def _fit_one(
    params: list[nn.Parameter],
    predict: Callable[[np.ndarray], torch.Tensor],
    shared_val: torch.Tensor,
    rows: tuple[np.ndarray, np.ndarray],
    y: torch.Tensor,
    m: torch.Tensor,
    weights: torch.Tensor,
    cfg: GeneralConfig,
    config: HeadsConfig | UpdatesConfig,
) -> tuple[dict[str, Any], list[torch.Tensor] | None]:
    """One structure's fit: AdamW on `params` over its training rows (`rows` = (train, validation) indices,
    `predict(rows)` the standardised outputs with `params`), the epoch with the lowest validation score kept,
    early stopping after `config.patience` epochs without one. (report, the kept epoch's values of `params`, or
    None when no epoch beat `shared_val`, the shared network's predictions on the validation rows)."""
    tr, va = rows
    base = best = validation_loss(shared_val, y[va], m[va], weights, cfg)
    best_state, best_epoch, since = None, -1, 0
    opt = torch.optim.AdamW(params, config.lr, weight_decay=config.weight_decay)
    for epoch in range(config.epochs):
        for batch in torch.randperm(len(tr)).split(config.batch_size):
            r = tr[batch.numpy()]
            loss = masked_loss(predict(r), y[r], m[r], weights, cfg.loss, cfg.huber_delta)
            opt.zero_grad()
            loss.backward()
            opt.step()
        with torch.no_grad():
            v = validation_loss(predict(va), y[va], m[va], weights, cfg)
        if v < best:  # the keep-only-if-better rule: `best` starts at the shared network's score
            best, best_epoch, since, best_state = v, epoch, 0, [p.detach().clone() for p in params]
        else:
            since += 1
            if since >= config.patience:
                break
    report = {"train": len(tr), "val": len(va), "shared_val_loss": base, "val_loss": best, "best_epoch": best_epoch,
              "kept": best_state is not None}  # fmt: skip
    return report, best_state


def _structures(
    keys: np.ndarray, train_rows: np.ndarray, val_rows: np.ndarray, min_val: int
) -> Iterator[tuple[str, np.ndarray, np.ndarray]]:
    """(letters, its training rows, its validation rows) per training structure with >= `min_val` validation rows."""
    for letters in sorted(set(keys[train_rows])):
        tr, va = train_rows[keys[train_rows] == letters], val_rows[keys[val_rows] == letters]
        if len(va) >= min_val:
            yield letters, tr, va


def fit_structure_heads(
    net: GeneralNet,
    enc: np.ndarray,
    targets: np.ndarray,
    masks: np.ndarray,
    train_rows: np.ndarray,
    val_rows: np.ndarray,
    config: HeadsConfig | None = None,
) -> tuple[GeneralNet, dict[str, dict[str, Any]]]:
    """(a new `GeneralNet`: `net`'s weights and the kept heads, report per structure), as
    `training.general.heads` describes."""
    if net.config.structure_heads or net.config.structure_updates:
        raise TrainingError("the network already has structure heads or updates; fit them on the shared network")
    config = config or HeadsConfig()
    torch.manual_seed(config.seed)
    body, cfg, weights = net.mlp, net.config, net.loss_weights()
    net.eval()
    with torch.no_grad():
        e = torch.as_tensor(np.asarray(enc, dtype=np.float32))
        ft, fl = body.features((e - net.in_mean) / net.in_std)
    y, m = net.standardise(targets), torch.as_tensor(masks, dtype=torch.float32)
    keys = structure_keys(enc)
    kept: dict[str, list[torch.Tensor]] = {}
    report: dict[str, dict[str, Any]] = {}
    for letters, tr, va in _structures(keys, train_rows, val_rows, config.min_val):
        layers = (copy.deepcopy(body.torso[-1]), copy.deepcopy(body.limb[-1]))
        params = [p for lay in layers for p in lay.parameters()]
        with torch.no_grad():
            shared = body.decode((ft[va], fl[va]))

        def predict(r: np.ndarray, layers: tuple[nn.Linear, nn.Linear] = layers) -> torch.Tensor:
            return body.decode((ft[r], fl[r]), layers=layers)

        report[key_name(letters)], state = _fit_one(params, predict, shared, (tr, va), y, m, weights, cfg, config)
        if state is not None:
            kept[key_name(letters)] = state
    out = GeneralNet(GeneralConfig.from_dict(cfg.to_dict() | {"structure_heads": list(kept)}))
    out.load_state_dict(net.state_dict(), strict=False)
    with torch.no_grad():
        for k, state in enumerate(kept.values()):
            head = [*out.mlp.torso_heads[k].parameters(), *out.mlp.limb_heads[k].parameters()]
            for p, v in zip(head, state, strict=True):
                p.copy_(v)
    return out.eval(), report


def fit_structure_updates(
    net: GeneralNet,
    enc: np.ndarray,
    targets: np.ndarray,
    masks: np.ndarray,
    train_rows: np.ndarray,
    val_rows: np.ndarray,
    config: UpdatesConfig | None = None,
) -> tuple[GeneralNet, dict[str, dict[str, Any]]]:
    """(a new `GeneralNet`: `net`'s weights and the kept structure updates, report per structure), as
    `training.general.updates` describes; `net`'s own weights are never changed."""
    if net.config.structure_heads or net.config.structure_updates or net.config.architecture != "limbs":
        raise TrainingError("structure updates are fitted on a shared 'limbs' network without heads or updates")
    config = config or UpdatesConfig()
    torch.manual_seed(config.seed)
    body, cfg, weights = net.mlp, net.config, net.loss_weights()
    net.eval()
    z = (torch.as_tensor(np.asarray(enc, dtype=np.float32)) - net.in_mean) / net.in_std
    y, m = net.standardise(targets), torch.as_tensor(masks, dtype=torch.float32)
    keys = structure_keys(enc)
    kept: dict[str, list[torch.Tensor]] = {}
    report: dict[str, dict[str, Any]] = {}
    frozen = [p.requires_grad for p in net.parameters()]
    try:
        for p in net.parameters():
            p.requires_grad_(False)
        for letters, tr, va in _structures(keys, train_rows, val_rows, config.min_val):
            update = StructureUpdate(body.linear_shapes(), config.rank)
            with torch.no_grad():
                shared = body.decode(body.features(z[va]))

            def predict(r: np.ndarray, update: StructureUpdate = update) -> torch.Tensor:
                return body.run_update(z[r], update)

            params = list(update.parameters())
            report[key_name(letters)], state = _fit_one(params, predict, shared, (tr, va), y, m, weights, cfg, config)
            if state is not None:
                kept[key_name(letters)] = state
    finally:
        for p, g in zip(net.parameters(), frozen, strict=True):
            p.requires_grad_(g)
    settings = {"structure_updates": list(kept), "update_rank": config.rank if kept else 0}
    out = GeneralNet(GeneralConfig.from_dict(cfg.to_dict() | settings))
    out.load_state_dict(net.state_dict(), strict=False)
    with torch.no_grad():
        for k, state in enumerate(kept.values()):
            for p, v in zip(out.mlp.updates[k].parameters(), state, strict=True):
                p.copy_(v)
    return out.eval(), report
