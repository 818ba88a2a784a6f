"""The general warm-start network: the family-free task encoding → the limbwise solution, one MLP for every
contact structure, and its checkpoint.

    net = GeneralNet(GeneralConfig(hidden=(256, 256)))
    net.set_stats(encodings, targets, masks)            # per-entry standardisation over the rows that have it
    x, lam_x, lam_g, trained = net.predict(encodings)   # universal blocks, task frame, solver units
    save_general_checkpoint("model/general.pt", net, ...); net, meta = load_general_checkpoint(path)

Architecture (`GeneralConfig.architecture`): "limbs" (default, `LimbsBody`): a shared embedding of each limb's
14 encoded numbers and its identity, their mean as the context, the torso's blocks decoded from the context and
each limb's blocks from its embedding and the context (shared weights); or "mlp", one MLP on the whole encoding.
On the held-out structures "limbs" measured 2.78× fewer iterations than random against 2.31× for "mlp", and a
best-optimum rate of 86.7 % against 70.0 % (random 83.3 %), on the same 60 tasks (docs/general-warm-start.md).

Output: [x (n_x), lam_x (n_x), lam_g (n_g)] of `training.general.limbwise.UNIVERSAL` in the task's reference
frame (`to_task_frame`), each entry standardised by the mean and standard deviation of the training rows whose
source layout had it (`masked_stats`; a multiplier's at least `MULTIPLIER_STD_FLOOR`). The loss (`masked_loss`)
is the Huber loss (`GeneralConfig.loss`, δ `huber_delta` standard deviations; or the MSE) over the entries a row
has (its mask), the multipliers weighted `multiplier_weight`: a free hand's absent wrench, or a stage's absent
joint limits, never train. Early stopping reads a trimmed mean of the validation rows' MSEs (`validation`): a few
degenerate tasks whose multipliers sit tens of standard deviations out no longer decide the epoch. Against the
MSE and the plain mean: 14 against 16 median iterations on the generator's training split, 16 against 19 held
out (docs/general-warm-start.md). An entry no training row had is `trained` False;
the guesser reads it as the representation's default (`from_limbwise`), never as an untrained output.
`GeneralConfig.structure_heads`: structures whose rows are decoded by their own last layers
(`training.general.heads`; fitted by `training.general.train.fit_structure_heads`).
`GeneralConfig.structure_updates`: structures whose rows run the network with a rank-`update_rank` update of every
layer (`training.general.updates`; fitted by `training.general.train.fit_structure_updates`).
"""

from __future__ import annotations

import itertools
import json
import os
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from solvers.errors import MolEnvError
from solvers.robots.model import RobotModel, coman
from training.checkpoint import read_payload, write_payload
from training.errors import CheckpointError, CheckpointMismatchError
from training.general.encoding import GENERAL_ENCODING_VERSION, GENERAL_SIZE
from training.general.heads import check_structure_keys, head_index, structure_codes
from training.general.limbwise import UNIVERSAL
from training.general.updates import StructureUpdate, layer_name
from training.model import ACTIVATIONS, MAX_TRUNK_PARAMETERS, STD_FLOOR, run_layers
from training.versions import package_versions, robot_fingerprint

GENERAL_SCHEMA = "mol_env.general_net/1"
N_OUT = 2 * UNIVERSAL.n_x + UNIVERSAL.n_g
ARCHITECTURES = ("mlp", "limbs")
LOSSES = ("mse", "huber")
VALIDATIONS = ("mean", "trimmed")
# [normalised multiplier units] an inequality's multiplier that is ~0 on every training row (inactive) but not on
# a new one would otherwise weigh 1e6 in the standardised loss: with a floor of 1e-6 the validation loss of a
# half-data model read 29.0 where 0.15 was typical, from one such friction multiplier
MULTIPLIER_STD_FLOOR = 1e-3
N_LIMBS, LIMB_CODE = 4, GENERAL_SIZE // 4  # the encoding's per-limb blocks (14 each)


@dataclass(frozen=True)
class GeneralConfig:
    """Network and loss settings (JSON-able, stored in checkpoints)."""

    hidden: tuple[int, ...] = (256, 256)
    activation: str = "silu"
    multiplier_weight: float = 0.5
    architecture: str = "limbs"  # "limbs": per-limb encoder and decoders (`LimbsBody`); "mlp": one MLP
    loss: str = "huber"  # per entry on standardised targets: "huber" (quadratic within huber_delta) or "mse"
    huber_delta: float = 0.5  # [standard deviations] where the Huber loss turns linear
    validation: str = "trimmed"  # early stopping on a "trimmed" mean of the validation rows' losses, or the "mean"
    val_trim: float = 0.02  # share of validation rows with the largest loss that the trimmed mean drops
    # structure keys ("pp_cf", `training.general.heads`) with their own last decoder layers ("limbs" only)
    structure_heads: tuple[str, ...] = ()
    # "structures": each structure's training rows weighted by the mean loss over its own (previous epoch),
    # early stopping on the geometric mean of the structures' validation losses (`training.general.train`)
    balance: str = "none"
    # structure keys whose rows run every layer with their own rank-`update_rank` update ("limbs" only,
    # `training.general.updates`)
    structure_updates: tuple[str, ...] = ()
    update_rank: int = 0

    def __post_init__(self) -> None:
        if not self.hidden or any(
            isinstance(h, bool) or not isinstance(h, (int, np.integer)) or h < 1 for h in self.hidden
        ):
            raise MolEnvError(f"hidden must be one or more positive integer widths, got {self.hidden!r}")
        if sum(a * b for a, b in itertools.pairwise((GENERAL_SIZE, *self.hidden))) > MAX_TRUNK_PARAMETERS:
            raise MolEnvError(f"hidden {list(self.hidden)} is too large; use widths such as 256,256")
        if self.activation not in ACTIVATIONS:
            raise MolEnvError(f"activation must be one of {sorted(ACTIVATIONS)}, got {self.activation!r}")
        if self.architecture not in ARCHITECTURES:
            raise MolEnvError(f"architecture must be one of {list(ARCHITECTURES)}, got {self.architecture!r}")
        if self.loss not in LOSSES:
            raise MolEnvError(f"loss must be one of {list(LOSSES)}, got {self.loss!r}")
        if not (self.huber_delta > 0 and np.isfinite(self.huber_delta)):
            raise MolEnvError(f"huber_delta must be a finite number > 0, got {self.huber_delta}")
        if self.validation not in VALIDATIONS:
            raise MolEnvError(f"validation must be one of {list(VALIDATIONS)}, got {self.validation!r}")
        if not 0.0 <= self.val_trim < 1.0:
            raise MolEnvError(f"val_trim must be in [0, 1), got {self.val_trim}")
        if self.balance not in ("none", "structures"):
            raise MolEnvError(f"balance must be 'none' or 'structures', got {self.balance!r}")
        if self.structure_heads:
            if self.architecture != "limbs":
                raise MolEnvError("structure_heads need the 'limbs' architecture")
            check_structure_keys(self.structure_heads)
        if self.structure_updates:
            if self.architecture != "limbs" or self.structure_heads:
                raise MolEnvError("structure_updates need the 'limbs' architecture and no structure_heads")
            check_structure_keys(self.structure_updates)
            if isinstance(self.update_rank, bool) or not isinstance(self.update_rank, int) or self.update_rank < 1:
                raise MolEnvError(f"structure_updates need an update_rank >= 1, got {self.update_rank!r}")

    def to_dict(self) -> dict[str, Any]:
        lists = {k: list(getattr(self, k)) for k in ("hidden", "structure_heads", "structure_updates")}
        return asdict(self) | lists

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> GeneralConfig:
        if unknown := set(d) - set(cls.__dataclass_fields__):
            raise MolEnvError(f"unknown network settings {sorted(unknown)}")
        legacy = {"loss": "mse", "validation": "mean"}  # a checkpoint from before these settings was trained so
        tuples = {"hidden": tuple(int(h) for h in d.get("hidden", (256, 256)))}
        tuples["structure_heads"] = tuple(str(k) for k in d.get("structure_heads", ()))
        tuples["structure_updates"] = tuple(str(k) for k in d.get("structure_updates", ()))
        return cls(**(legacy | dict(d) | tuples))


def masked_stats(targets: np.ndarray, masks: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(mean, std, trained) per entry over the rows whose mask holds it; entries no row has: 0, 1, False."""
    m = np.asarray(masks, dtype=float)
    count = m.sum(0)
    mean = (targets * m).sum(0) / np.maximum(count, 1.0)
    var = (((targets - mean) ** 2) * m).sum(0) / np.maximum(count, 1.0)
    return mean, np.maximum(np.sqrt(var), STD_FLOOR), count > 0


def entry_loss(pred: torch.Tensor, target: torch.Tensor, loss: str = "mse", delta: float = 1.0) -> torch.Tensor:
    """Per entry: (pred − target)² ("mse"), or Huber's 2·(δ|e| − δ²/2) beyond |e| = δ ("huber": e² within δ,
    the same value and slope at δ, linear beyond, so one row whose multiplier is 40 standard deviations out pulls
    the weights 40 times less than under the MSE)."""
    e = pred - target
    if loss == "mse":
        return e**2
    a = e.abs()
    return torch.where(a <= delta, e**2, 2.0 * delta * a - delta**2)


def masked_loss(
    pred: torch.Tensor,
    target: torch.Tensor,
    mask: torch.Tensor,
    weights: torch.Tensor,
    loss: str = "mse",
    delta: float = 1.0,
) -> torch.Tensor:
    """Σ mask·w·ℓ(pred − target) / Σ mask·w over a batch (batch, N_OUT), ℓ of `entry_loss`."""
    w = mask * weights
    return (w * entry_loss(pred, target, loss, delta)).sum() / w.sum().clamp_min(1e-12)


def row_losses(pred: torch.Tensor, target: torch.Tensor, mask: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
    """(batch,) each row's masked, weighted mean squared error (rows with no entry: 0)."""
    w = mask * weights
    return (w * (pred - target) ** 2).sum(1) / w.sum(1).clamp_min(1e-12)


def trimmed_mean(values: torch.Tensor, trim: float) -> float:
    """The mean of `values` without its round(trim · n) largest (at least one value kept)."""
    v = torch.sort(values.flatten()).values
    keep = max(1, v.numel() - round(trim * v.numel()))
    return float(v[:keep].mean())


class GeneralNet(nn.Module):
    """See the module docstring."""

    def __init__(self, config: GeneralConfig) -> None:
        super().__init__()
        self.config = config
        act = ACTIVATIONS[config.activation]
        if config.architecture == "limbs":
            self.mlp: nn.Module = LimbsBody(
                config.hidden, act, len(config.structure_heads), len(config.structure_updates), config.update_rank
            )
        else:
            self.mlp = _mlp((GENERAL_SIZE, *config.hidden, N_OUT), act)
        for name, size, fill in (("in_mean", GENERAL_SIZE, 0.0), ("in_std", GENERAL_SIZE, 1.0)):
            self.register_buffer(name, torch.full((size,), fill))
        for name, fill in (("out_mean", 0.0), ("out_std", 1.0), ("out_trained", 0.0)):
            self.register_buffer(name, torch.full((N_OUT,), fill))
        self.register_buffer("head_codes", structure_codes(config.structure_heads), persistent=False)
        self.register_buffer("update_codes", structure_codes(config.structure_updates), persistent=False)

    def set_stats(self, encodings: np.ndarray, targets: np.ndarray, masks: np.ndarray) -> None:
        e = np.asarray(encodings, dtype=float)
        self.in_mean.copy_(torch.as_tensor(e.mean(0), dtype=torch.float32))
        self.in_std.copy_(torch.as_tensor(np.maximum(e.std(0), STD_FLOOR), dtype=torch.float32))
        mean, std, trained = masked_stats(np.asarray(targets, dtype=float), masks)
        std[UNIVERSAL.n_x :] = np.maximum(std[UNIVERSAL.n_x :], MULTIPLIER_STD_FLOOR)
        for buf, v in ((self.out_mean, mean), (self.out_std, std), (self.out_trained, trained)):
            buf.copy_(torch.as_tensor(v, dtype=torch.float32))

    def standardise(self, targets: np.ndarray) -> torch.Tensor:
        t = torch.as_tensor(np.asarray(targets, dtype=np.float32))
        return (t - self.out_mean) / self.out_std

    def forward(self, encoding: torch.Tensor) -> torch.Tensor:
        """(batch, N_OUT) standardised outputs of `encoding` (batch, GENERAL_SIZE); a row whose structure has a
        head (`GeneralConfig.structure_heads`) is decoded by that head's last layers, one whose structure has an
        update (`GeneralConfig.structure_updates`) runs every layer with it. The other rows are the shared
        network's outputs on the whole batch, bit for bit."""
        z = (encoding - self.in_mean) / self.in_std
        if isinstance(self.mlp, nn.Sequential):
            return run_layers(self.mlp, z)
        update = head_index(encoding, self.update_codes)
        if update is None:
            return self.mlp.decode(self.mlp.features(z), head_index(encoding, self.head_codes))
        first = int(update[0]) if update.numel() else -1
        if bool((update == first).all()):  # one structure (a single task's prediction): no row indexing
            if first < 0:
                return self.mlp.decode(self.mlp.features(z))
            return self.mlp.run_update(z, self.mlp.updates[first])
        if bool((update >= 0).all()):
            y = z.new_empty(z.shape[0], N_OUT)
        else:
            y = self.mlp.decode(self.mlp.features(z)).clone()
        for k in torch.unique(update[update >= 0]).tolist():
            rows = update == k
            y[rows] = self.mlp.run_update(z[rows], self.mlp.updates[k])
        return y

    def loss_weights(self) -> torch.Tensor:
        w = torch.ones(N_OUT)
        w[UNIVERSAL.n_x :] = self.config.multiplier_weight
        return w

    def predict(self, encodings: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(x, lam_x, lam_g, trained x mask, trained g mask) in solver units, task frame, for (batch, 56) encodings."""
        with torch.no_grad():
            y = self(torch.as_tensor(np.asarray(encodings, dtype=np.float32)))
        v = (y * self.out_std + self.out_mean).numpy().astype(float)
        trained = self.out_trained.numpy() > 0.5
        nx = UNIVERSAL.n_x
        return v[:, :nx], v[:, nx : 2 * nx], v[:, 2 * nx :], trained[:nx], trained[2 * nx :]


def _mlp(widths: tuple[int, ...], act: type[nn.Module]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for a, b in itertools.pairwise(widths):
        layers += [nn.Linear(int(a), int(b)), act()]
    return nn.Sequential(*layers[:-1])  # no activation after the last layer


def _native_order() -> np.ndarray:
    """perm with universal_output[j] = native[perm[j]], native = [torso (x, lam_x, g), limb k (x, lam_x, g) …]."""
    tx, tg = 12, 12  # the torso's variables (b, e1, e2, e3) and constraints (4 blocks of 3)
    lx, lg = (UNIVERSAL.n_x - tx) // N_LIMBS, (UNIVERSAL.n_g - tg) // N_LIMBS
    torso, limb = 2 * tx + tg, 2 * lx + lg

    def limb_at(k: int, offset: int, n: int) -> list[int]:
        return list(range(torso + k * limb + offset, torso + k * limb + offset + n))

    x = list(range(tx)) + [i for k in range(N_LIMBS) for i in limb_at(k, 0, lx)]
    lam_x = list(range(tx, 2 * tx)) + [i for k in range(N_LIMBS) for i in limb_at(k, lx, lx)]
    g = list(range(2 * tx, torso)) + [i for k in range(N_LIMBS) for i in limb_at(k, 2 * lx, lg)]
    return np.array(x + lam_x + g, dtype=np.int64)


class LimbsBody(nn.Module):
    """Per limb: an embedding of its 14 encoded numbers and its identity (shared weights); the context is the
    mean of the four embeddings; the torso's blocks are decoded from the context, each limb's blocks from its
    embedding and the context (shared weights), so a limb's contact says the same wherever it appears.
    `n_heads` structure heads: each its own copy of the two decoders' last layers (`torso_heads`, `limb_heads`);
    `n_updates` structure updates of rank `rank` of every linear layer (`updates`, `training.general.updates`)."""

    def __init__(
        self, hidden: tuple[int, ...], act: type[nn.Module], n_heads: int = 0, n_updates: int = 0, rank: int = 0
    ) -> None:
        super().__init__()
        w = int(hidden[0])
        tx, tg = 12, 12
        lx, lg = (UNIVERSAL.n_x - tx) // N_LIMBS, (UNIVERSAL.n_g - tg) // N_LIMBS
        self.embed = _mlp((LIMB_CODE + N_LIMBS, *hidden), act)
        self.torso = _mlp((w, w, 2 * tx + tg), act)
        self.limb = _mlp((2 * w, w, 2 * lx + lg), act)
        self.torso_heads = nn.ModuleList(nn.Linear(w, 2 * tx + tg) for _ in range(n_heads))
        self.limb_heads = nn.ModuleList(nn.Linear(w, 2 * lx + lg) for _ in range(n_heads))
        self.updates = nn.ModuleList(StructureUpdate(self.linear_shapes(), rank) for _ in range(n_updates))
        self.register_buffer("order", torch.as_tensor(_native_order()))
        self.register_buffer("ids", torch.eye(N_LIMBS))

    PARTS = ("embed", "torso", "limb")

    def linear_shapes(self) -> dict[str, tuple[int, int]]:
        """Every linear layer's (in, out) features by `layer_name` (the layers a structure update changes)."""
        return {
            layer_name(part, i): (m.in_features, m.out_features)
            for part in self.PARTS
            for i, m in enumerate(getattr(self, part))
            if isinstance(m, nn.Linear)
        }

    def _run(self, part: str, x: torch.Tensor, update: StructureUpdate | None, last: bool | None) -> torch.Tensor:
        """`x` through the modules of `part`: all (`last` None), all but the last (False) or the last (True);
        its linear layers with `update`'s change, or each module's own `forward` (None: `run_layers`)."""
        seq = getattr(self, part)
        index = range(len(seq))
        for i in index if last is None else (index[-1:] if last else index[:-1]):
            layer = seq[i]
            if update is not None and isinstance(layer, nn.Linear):
                x = nn.functional.linear(x, *update.layer(layer_name(part, i), layer.weight, layer.bias))
            else:
                x = layer.forward(x)
        return x

    def features(self, z: torch.Tensor, update: StructureUpdate | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """(torso features (n, w), limb features (n, 4, w)): the decoders' inputs to their last layers (every layer
        with `update`'s change, if given)."""
        n = z.shape[0]
        per = torch.cat([z.reshape(n, N_LIMBS, LIMB_CODE), self.ids.expand(n, -1, -1)], dim=-1)
        h = torch.nn.functional.silu(self._run("embed", per, update, None))  # (n, 4, w)
        c = h.mean(1)
        lf = torch.cat([h, c[:, None].expand_as(h)], -1)
        return self._run("torso", c, update, False), self._run("limb", lf, update, False)

    def run_update(self, z: torch.Tensor, update: StructureUpdate) -> torch.Tensor:
        """(n, N_OUT): every row of standardised encodings `z` through the network with `update`."""
        ft, fl = self.features(z, update)
        t = self._run("torso", ft, update, True)
        limbs = self._run("limb", fl, update, True).reshape(z.shape[0], -1)
        return torch.cat([t, limbs], dim=1)[:, self.order]

    def decode(
        self,
        features: tuple[torch.Tensor, torch.Tensor],
        head: torch.Tensor | None = None,
        layers: tuple[nn.Linear, nn.Linear] | None = None,
    ) -> torch.Tensor:
        """(n, N_OUT) from `features`: the shared last layers, or for rows with head[i] = k ≥ 0 head k's; or
        `layers` (torso, limb) for every row (a head being fitted)."""
        ft, fl = features
        n = ft.shape[0]
        lt, ll = layers or (self.torso[-1], self.limb[-1])
        t, limbs = lt.forward(ft), ll.forward(fl).reshape(n, -1)
        if layers is None and head is not None and len(self.torso_heads):
            t, limbs = t.clone(), limbs.clone()
            for k in torch.unique(head[head >= 0]).tolist():
                rows = head == k
                t[rows] = self.torso_heads[k].forward(ft[rows])
                limbs[rows] = self.limb_heads[k].forward(fl[rows]).reshape(int(rows.sum()), -1)
        return torch.cat([t, limbs], dim=1)[:, self.order]

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        return self.decode(self.features(z))


def targets_of(x: np.ndarray, lam_x: np.ndarray, lam_g: np.ndarray) -> np.ndarray:
    """The output rows [x, lam_x, lam_g] of universal arrays (n, ·)."""
    return np.concatenate([x, lam_x, lam_g], axis=1)


def save_general_checkpoint(
    path: str | os.PathLike[str],
    net: GeneralNet,
    train_config: Mapping[str, Any] | None = None,
    extra: Mapping[str, Any] | None = None,
    robot: RobotModel | None = None,
) -> Path:
    """Write `net` with its metadata (`training.checkpoint.write_payload`: content hash, no pickles)."""
    robot = robot or coman()
    meta = {
        "schema": GENERAL_SCHEMA,
        "net_config": net.config.to_dict(),
        "train_config": dict(train_config or {}),
        "universal": UNIVERSAL.to_dict(),
        "robot": robot.name,
        "robot_fingerprint": robot_fingerprint(robot),
        "encoding_version": GENERAL_ENCODING_VERSION,
        "versions": package_versions(),
        "extra": json.loads(json.dumps(dict(extra or {}))),
    }
    return write_payload(path, meta, net.state_dict())


def load_general_checkpoint(
    path: str | os.PathLike[str], robot: RobotModel | None = None
) -> tuple[GeneralNet, dict[str, Any]]:
    """(network in eval mode, metadata); `CheckpointError` for a file that is not an intact general checkpoint,
    `CheckpointMismatchError` (an unavailable guess for a solve) for another robot, encoding or universal layout."""
    robot = robot or coman()
    required = ("robot", "robot_fingerprint", "encoding_version", "universal", "net_config")
    meta, state = read_payload(path, GENERAL_SCHEMA, required)
    if meta["robot"] != robot.name or meta["robot_fingerprint"] != robot_fingerprint(robot):
        raise CheckpointMismatchError(
            f"{path} was trained for robot {meta['robot']!r} with other parameters than this {robot.name!r} model; "
            "retrain it on data of this robot (`mol-env general data`, then `mol-env general train`)"
        )
    if meta["encoding_version"] != GENERAL_ENCODING_VERSION or meta["universal"] != UNIVERSAL.to_dict():
        raise CheckpointMismatchError(
            f"{path} uses another task encoding or limbwise layout than this code; retrain it (`mol-env general train`)"
        )
    net = GeneralNet(GeneralConfig.from_dict(meta["net_config"]))
    try:
        net.load_state_dict(state)
    except RuntimeError as e:
        raise CheckpointError(f"{path}: the weights do not fit the stored network config ({e})") from None
    return net.eval(), meta
