"""Structure updates of the general network: for each training structure, a low-rank update of every linear layer
of the shared network (the limb embedding, the torso decoder and the limb decoder), fitted on that structure's rows
with the shared weights frozen, kept only where it lowers the structure's validation loss; every other structure
(held out, or no gain) runs the shared network, bit for bit.

    net, report = fit_structure_updates(net, enc, targets, masks, train_rows, val_rows, UpdatesConfig(rank=16))
    net(encoding)   # a row whose structure has an update: W + B·A and b + c in every layer; else the shared net

Layer ℓ (in → out features) of structure k computes x (W_ℓ + B_kℓ A_kℓ)ᵀ + b_ℓ + c_kℓ, with A (R, in), B (out, R)
and c (out). A new update starts with A ~ N(0, 1/in) and B = c = 0: the shared network's output exactly, so the
fit (`training.general.train.fit_structure_updates`) starts from the shared network's validation loss, and an
update is kept only if an epoch beat it. Only the factors are stored: R (in + out) + out numbers per layer, about
44 000 per structure for the 256-wide network at R = 16 (177 kB), against 300 000 for a copy of the network.

The structure key is the one of `training.general.heads` ("pp_cf", read from the encoding), so a task of any
origin finds its update; the keys of the kept updates are `GeneralConfig.structure_updates`, their rank
`GeneralConfig.update_rank`. The fit uses the split of the shared network's training
(`training.general.train.general_split`): an update is chosen on rows the shared network never trained on.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import torch
from torch import nn

from solvers.errors import MolEnvError
from training.general.heads import StructureFitConfig


@dataclass(frozen=True)
class UpdatesConfig(StructureFitConfig):
    """The structure updates' fit (JSON-able, stored in train.json): the rank R of every layer's update and the
    fit's settings (`StructureFitConfig`)."""

    rank: int = 16

    def __post_init__(self) -> None:
        if isinstance(self.rank, bool) or not isinstance(self.rank, int) or self.rank < 1:
            raise MolEnvError(f"the structure updates' rank must be an integer >= 1, got {self.rank!r}")


def layer_name(part: str, index: int) -> str:
    """The key of the `index`-th module of `part` ("embed", "torso", "limb") of `LimbsBody`: "torso_2"."""
    return f"{part}_{index}"


class StructureUpdate(nn.Module):
    """One structure's update: per linear layer (name → (in, out) features) its factors A (R, in), B (out, R) and
    its bias update c (out); see the module docstring."""

    def __init__(self, shapes: Mapping[str, tuple[int, int]], rank: int) -> None:
        super().__init__()
        self.a = nn.ParameterDict()
        self.b = nn.ParameterDict()
        self.c = nn.ParameterDict()
        for name, (n_in, n_out) in shapes.items():
            self.a[name] = nn.Parameter(torch.randn(rank, n_in) / n_in**0.5)
            self.b[name] = nn.Parameter(torch.zeros(n_out, rank))
            self.c[name] = nn.Parameter(torch.zeros(n_out))

        self._merged: dict[str, tuple[tuple[Any, ...], torch.Tensor, torch.Tensor, tuple[torch.Tensor, ...]]] = {}

    def layer(self, name: str, weight: torch.Tensor, bias: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(W + B·A, b + c) of the layer `name` with shared weight W (out, in) and bias b (out). Without autograd
        (inference) the sums are kept until a tensor they were made of changes: its storage, dtype, device or
        layout (`module.to`, `.double()`, `vector_to_parameters`, `load_state_dict(assign=True)` give a tensor
        new memory) or its version (every in-place write, optimiser step or `load_state_dict` raises it; a write
        through `.data`, which autograd does not see either, does not). A prediction then costs what the shared
        network's does (the same numbers: the sums are computed once, the same way)."""
        a, b, c = self.a[name], self.b[name], self.c[name]
        if torch.is_grad_enabled():
            return weight + b @ a, bias + c
        sources = (weight, bias, a, b, c)
        stamp = tuple((t.data_ptr(), t.dtype, t.device, t.shape, t.stride(), t._version) for t in sources)
        cached = self._merged.get(name)
        if cached is None or cached[0] != stamp:
            # the sources' storages are held with the sums, so that no other tensor takes their memory (and its
            # address, the stamp's) while the sums are kept
            cached = self._merged[name] = (stamp, weight + b @ a, bias + c, tuple(t.detach() for t in sources))
        return cached[1], cached[2]
