"""Structure heads of the general network: for each training structure, its own copy of the two decoders' last
layers, fitted on that structure's rows after the shared network, kept only where it lowers the structure's
validation loss; every other structure (held out, or no gain) keeps the shared layers.

    keys = structure_keys(encodings)                      # "ppcf" per row, from the encoding alone
    net, report = fit_structure_heads(net, enc, targets, masks, train_rows, val_rows, HeadsConfig())  # .train

A structure key is the general generator's (`solvers.tasks.feasibility.structure_key`, "pp_cf"): two letters for
the legs (rleg, lleg) and two for the arms (rarm, larm), "p" a patch contact, "c" a point contact, "r" a reach
target, "f" free; here read from each limb's mode one-hot and patch flag in the encoding (`mol_env.encoding`),
so a task of any origin (a family, a hand-made structure, a user's) finds its head.

The fit (`training.general.train.fit_structure_heads`): the shared network is frozen, its last-layer inputs
computed once (`LimbsBody.features`). Per structure with at least `min_val` validation rows, a head starts as a
copy of the shared last layers and is trained (AdamW, the network's masked loss) on the structure's training
rows; the epoch with the lowest validation score (`validation_loss` on the structure's validation rows) is
kept, early stopping after `patience` epochs, and the head only when that score is below the shared layers'.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import torch

from solvers.errors import MolEnvError

N_LIMBS, LIMB_CODE = 4, 14
MODE, PATCH = slice(0, 3), 13  # in each limb's 14 numbers: one-hot free / reach / contact, then 1 for a patch
LETTERS = "frcp"  # code 0..3 of a limb: free, reach, point contact, patch contact


def _letters(key: str) -> str:
    return key.replace("_", "")


def check_structure_keys(keys: Sequence[str]) -> None:
    """`MolEnvError` unless every key is "xx_xx" of `LETTERS` and no key repeats."""
    for k in keys:
        if not (isinstance(k, str) and len(k) == 5 and k[2] == "_" and all(c in LETTERS for c in _letters(k))):
            raise MolEnvError(f"a structure key is two letters, '_', two letters of {LETTERS!r}; got {k!r}")
    if len(set(keys)) != len(keys):
        raise MolEnvError(f"structure keys repeat: {list(keys)}")


def structure_codes(keys: Sequence[str]) -> torch.Tensor:
    """(len(keys),) int64: each key's code Σ_l letter(l) · 4^l."""
    return torch.tensor(
        [sum(LETTERS.index(c) * 4**i for i, c in enumerate(_letters(k))) for k in keys], dtype=torch.int64
    )


def _row_codes(encoding: torch.Tensor) -> torch.Tensor:
    limbs = encoding.reshape(encoding.shape[0], N_LIMBS, LIMB_CODE)
    mode = limbs[..., MODE].argmax(-1)  # 0 free, 1 reach, 2 contact
    letter = mode + (mode == 2).long() * (limbs[..., PATCH] > 0.5).long()
    return (letter * (4 ** torch.arange(N_LIMBS))).sum(-1)


def head_index(encoding: torch.Tensor, codes: torch.Tensor) -> torch.Tensor | None:
    """(batch,) the head of each raw encoding row (batch, 56): the index of its structure's code in `codes`, or
    −1 (the shared layers); None without heads."""
    if codes.numel() == 0:
        return None
    match = _row_codes(encoding)[:, None] == codes[None, :]
    return torch.where(match.any(1), match.long().argmax(1), torch.full_like(match[:, 0], -1, dtype=torch.long))


def structure_keys(encodings: np.ndarray) -> np.ndarray:
    """(n,) the structure key of each encoding row (module docstring)."""
    codes = _row_codes(torch.as_tensor(np.asarray(encodings, dtype=np.float32))).numpy()
    return np.array(["".join(LETTERS[(c >> (2 * i)) & 3] for i in range(N_LIMBS)) for c in codes]).astype(object)


def key_name(letters: str) -> str:
    """'ppcf' → 'pp_cf'."""
    return f"{letters[:2]}_{letters[2:]}"


@dataclass(frozen=True)
class StructureFitConfig:
    """The settings of a per-structure fit on the shared network's rows (JSON-able, stored in train.json): the
    heads' here, the updates' in `training.general.updates.UpdatesConfig`."""

    lr: float = 1e-3
    epochs: int = 600
    patience: int = 50
    batch_size: int = 128
    weight_decay: float = 1e-5
    min_val: int = 5  # a structure with fewer validation rows gets no head (no update)
    seed: int = 0

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class HeadsConfig(StructureFitConfig):
    """The structure heads' fit (JSON-able, stored in train.json)."""
