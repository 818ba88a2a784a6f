"""The warm-start network: task encoding → K candidate initial guesses (primal vector and multipliers).

    net = WarmStartNet(NetConfig(hidden=(256, 256), candidates=4), heads={"standing": HeadSpec(96, 126)}, ...)
    out = net(encoding, "standing")            # (batch, K, n_out), in the head's standardised units
    x, lam_g, lam_x = net.unpack(out, "standing")   # SI-free solver units (normalised NLP), per candidate

Architecture: a shared MLP trunk on the standardised 59-number task encoding (`mol_env.encoding`), then one
linear head per task family (each family has its own solver layout: the joint-limited stage of variant III,
n_x variables and n_g constraints). A head outputs K candidates of [x (n_x), lam_g (n_g), lam_x (n_x)] (or x
alone with `multipliers=False`), each standardised by the training targets' mean and standard deviation
(buffers of the module, so the state_dict carries them).

Several optima: with K > 1 the loss is winner-takes-all (`wta_loss`): each sample trains the candidate
closest to its target, plus `wta_spread` × the mean over all candidates so that no head dies. K = 1 is plain
regression on the best optimum of each task (the dataset keeps only the best of its random starts).
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field

import numpy as np
import torch
from torch import nn

from mol_env.encoding import OBS_SIZE
from solvers.errors import MolEnvError

MAX_TRUNK_PARAMETERS = 20_000_000  # weights of the hidden layers: 80 MB in float32, ~300x the shipped network's
STD_FLOOR = 1e-6  # [normalised units] a target dimension that never varies is predicted at its mean
ACTIVATIONS = {"silu": nn.SiLU, "relu": nn.ReLU, "tanh": nn.Tanh, "gelu": nn.GELU}


@dataclass(frozen=True)
class NetConfig:
    """Network and loss settings (JSON-able, stored in checkpoints).

    Attributes:
        hidden: widths of the trunk's hidden layers.
        candidates: K, the candidates per task.
        multipliers: also predict IPOPT's multipliers lam_g and lam_x (a warm start), else the primal only.
        activation: one of `ACTIVATIONS`.
        wta_spread: weight of the mean-over-candidates term of the winner-takes-all loss (K > 1).
        multiplier_weight: weight of the multiplier dimensions in the loss, relative to the primal ones.
    """

    hidden: tuple[int, ...] = (256, 256)
    candidates: int = 1
    multipliers: bool = True
    activation: str = "silu"
    wta_spread: float = 0.05
    multiplier_weight: float = 0.5

    def __post_init__(self) -> None:
        if not self.hidden or any(
            isinstance(h, bool) or not isinstance(h, (int, np.integer)) or h < 1 for h in self.hidden
        ):
            raise MolEnvError(f"hidden must be one or more positive integer widths, got {self.hidden!r}")
        widths = (OBS_SIZE, *self.hidden)
        n_weights = sum(a * b for a, b in itertools.pairwise(widths))
        if n_weights > MAX_TRUNK_PARAMETERS:
            raise MolEnvError(
                f"hidden {list(self.hidden)} makes {n_weights:.3g} trunk weights, more than {MAX_TRUNK_PARAMETERS:.0e} "
                "(memory and hours, not a better start); use widths such as 256,256"
            )
        if self.candidates < 1:
            raise MolEnvError(f"candidates must be >= 1, got {self.candidates}")
        if self.activation not in ACTIVATIONS:
            raise MolEnvError(f"activation must be one of {sorted(ACTIVATIONS)}, got {self.activation!r}")

    def to_dict(self) -> dict:
        d = asdict(self)
        d["hidden"] = list(self.hidden)
        return d

    @classmethod
    def from_dict(cls, d: Mapping) -> NetConfig:
        unknown = set(d) - set(cls.__dataclass_fields__)
        if unknown:
            raise MolEnvError(f"unknown network settings {sorted(unknown)}; known: {list(cls.__dataclass_fields__)}")
        d = dict(d)
        if "hidden" in d:
            d["hidden"] = tuple(int(h) for h in d["hidden"])
        return cls(**d)


@dataclass(frozen=True)
class HeadSpec:
    """One family's output: its final stage's n_x variables and n_g constraints."""

    n_x: int
    n_g: int
    layout: dict = field(default_factory=dict, compare=False)  # nlp_layout of that stage (checked on use)

    def n_out(self, multipliers: bool) -> int:
        return self.n_x + (self.n_g + self.n_x if multipliers else 0)


def run_layers(layers: nn.Sequential, x: torch.Tensor) -> torch.Tensor:
    """`layers(x)`, each layer's `forward` called directly: the same numbers and gradients, without
    `nn.Module.__call__`'s hook handling (about 8 µs a layer; the small nets' inference is a few of them)."""
    for layer in layers:
        x = layer.forward(x)
    return x


class WarmStartNet(nn.Module):
    """See the module docstring. `heads`: family → `HeadSpec`; `x_mean`/`x_std`: the encoding's statistics;
    `y_stats`: family → (mean, std) of its target vectors (filled by `set_target_stats`)."""

    def __init__(self, config: NetConfig, heads: Mapping[str, HeadSpec]) -> None:
        super().__init__()
        self.config, self.heads = config, dict(heads)
        act = ACTIVATIONS[config.activation]
        layers: list[nn.Module] = []
        width = OBS_SIZE
        for h in config.hidden:
            layers += [nn.Linear(width, int(h)), act()]
            width = int(h)
        self.trunk = nn.Sequential(*layers)
        k = config.candidates
        self.out = nn.ModuleDict(
            {f: nn.Linear(width, k * spec.n_out(config.multipliers)) for f, spec in self.heads.items()}
        )
        self.register_buffer("x_mean", torch.zeros(OBS_SIZE))
        self.register_buffer("x_std", torch.ones(OBS_SIZE))
        for f, spec in self.heads.items():
            n = spec.n_out(config.multipliers)
            self.register_buffer(_stat(f, "mean"), torch.zeros(n))
            self.register_buffer(_stat(f, "std"), torch.ones(n))

    # -- statistics -----------------------------------------------------------------------------------------
    def set_input_stats(self, encodings: np.ndarray) -> None:
        e = torch.as_tensor(np.asarray(encodings, dtype=np.float32))
        self.x_mean.copy_(e.mean(0))
        self.x_std.copy_(e.std(0, unbiased=False).clamp_min(STD_FLOOR))

    def set_target_stats(self, family: str, targets: np.ndarray) -> None:
        t = torch.as_tensor(np.asarray(targets, dtype=np.float32))
        getattr(self, _stat(family, "mean")).copy_(t.mean(0))
        getattr(self, _stat(family, "std")).copy_(t.std(0, unbiased=False).clamp_min(STD_FLOOR))

    def standardise_targets(self, family: str, targets: np.ndarray) -> torch.Tensor:
        t = torch.as_tensor(np.asarray(targets, dtype=np.float32))
        return (t - getattr(self, _stat(family, "mean"))) / getattr(self, _stat(family, "std"))

    # -- forward ----------------------------------------------------------------------------------------------
    def forward(self, encoding: torch.Tensor, family: str) -> torch.Tensor:
        """(batch, K, n_out) standardised candidates for `encoding` (batch, 59) of tasks of `family`."""
        if family not in self.out:
            raise MolEnvError(f"the network has no head for family {family!r}; it knows {sorted(self.out)}")
        h = run_layers(self.trunk, (encoding - self.x_mean) / self.x_std)
        y = self.out[family].forward(h)
        return y.reshape(encoding.shape[0], self.config.candidates, -1)

    def targets_of(self, x: np.ndarray, lam_g: np.ndarray | None, lam_x: np.ndarray | None) -> np.ndarray:
        """The target rows [x, lam_g, lam_x] (or x alone) of arrays (batch, ·)."""
        if not self.config.multipliers:
            return np.asarray(x, dtype=np.float32)
        return np.concatenate([x, lam_g, lam_x], axis=1).astype(np.float32)

    def unpack(self, y: torch.Tensor, family: str) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        """(x, lam_g, lam_x), each (batch, K, ·) in solver units, from standardised output `y`."""
        spec = self.heads[family]
        mean, std = getattr(self, _stat(family, "mean")), getattr(self, _stat(family, "std"))
        v = (y * std + mean).detach().cpu().numpy().astype(float)
        x = v[..., : spec.n_x]
        if not self.config.multipliers:
            return x, None, None
        return x, v[..., spec.n_x : spec.n_x + spec.n_g], v[..., spec.n_x + spec.n_g :]

    def loss_weights(self, family: str) -> torch.Tensor:
        spec = self.heads[family]
        w = torch.ones(spec.n_out(self.config.multipliers))
        w[spec.n_x :] = self.config.multiplier_weight
        return w / w.mean()


def wta_loss(pred: torch.Tensor, target: torch.Tensor, weights: torch.Tensor, spread: float) -> torch.Tensor:
    """Winner-takes-all MSE: pred (batch, K, n), target (batch, n), per-dimension `weights` (n,). With K = 1,
    the weighted MSE."""
    err = (((pred - target[:, None, :]) ** 2) * weights).mean(-1)  # (batch, K)
    if pred.shape[1] == 1:
        return err.mean()
    return (1 - spread) * err.min(1).values.mean() + spread * err.mean()


def _stat(family: str, what: str) -> str:
    return f"y_{what}__{family}"
