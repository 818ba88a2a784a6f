"""The checkpoint's content hash covers its metadata, not only its weights: a file whose metadata is edited in
place (and still loads) is refused. A tiny untrained network of the real standing head is enough (no data)."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from training.checkpoint import CHECKPOINT_SCHEMA, load_checkpoint, save_checkpoint
from training.dataset_store import family_layout
from training.errors import CheckpointError
from training.model import HeadSpec, NetConfig, WarmStartNet


@pytest.fixture(scope="module")
def saved(tmp_path_factory) -> Path:
    layout, sizes = family_layout("standing")
    net = WarmStartNet(
        NetConfig(hidden=(8,), candidates=1),
        {"standing": HeadSpec(sizes["n_variables"], sizes["n_constraints"], layout)},
    )
    return save_checkpoint(tmp_path_factory.mktemp("ckpt") / "net.pt", net, {"epochs": 3}, extra={"dataset": "d1"})


def _edited(src: Path, dst: Path, edit) -> Path:
    payload = torch.load(src, weights_only=True)
    edit(payload["meta"])
    torch.save(payload, dst)
    return dst


def test_an_intact_checkpoint_loads(saved: Path) -> None:
    _, meta = load_checkpoint(saved)
    assert meta["schema"] == CHECKPOINT_SCHEMA and meta["train_config"] == {"epochs": 3}
    assert meta["extra"] == {"dataset": "d1"}


@pytest.mark.parametrize(
    ("what", "edit"),
    [
        ("training config", lambda m: m["train_config"].update(epochs=300)),
        ("dataset record", lambda m: m["extra"].update(dataset="another")),
        ("package versions", lambda m: m["versions"].update(torch="0.0")),
        ("network config", lambda m: m["net_config"].update(wta_spread=0.5)),
    ],
)
def test_a_checkpoint_with_edited_metadata_is_refused(saved: Path, tmp_path: Path, what: str, edit) -> None:
    """Each edit leaves a file torch still loads, with weights that still fit; only the hash tells."""
    path = _edited(saved, tmp_path / "edited.pt", edit)
    with pytest.raises(CheckpointError, match="modified after it was saved"):
        load_checkpoint(path)
