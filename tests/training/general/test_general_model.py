"""The general network: masked statistics and loss, and its checkpoint through training.checkpoint's payload."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch

from solvers import coman
from training.errors import CheckpointError, CheckpointMismatchError
from training.general.model import (
    N_OUT,
    GeneralConfig,
    GeneralNet,
    load_general_checkpoint,
    masked_loss,
    masked_stats,
    save_general_checkpoint,
)


def test_masked_stats_ignore_the_rows_that_lack_an_entry():
    t = np.array([[1.0, 5.0], [3.0, 1e6], [5.0, 7.0]])
    m = np.array([[True, True], [True, False], [True, True]])
    mean, std, trained = masked_stats(t, m)
    np.testing.assert_allclose(mean, [3.0, 6.0])  # the masked 1e6 does not count
    np.testing.assert_allclose(std, [np.sqrt(8 / 3), 1.0])
    assert trained.tolist() == [True, True]
    mean, std, trained = masked_stats(t, np.zeros_like(m))
    assert trained.tolist() == [False, False] and mean.tolist() == [0.0, 0.0]


def test_masked_loss_does_not_train_absent_entries():
    pred = torch.zeros(2, 3, requires_grad=True)
    target = torch.tensor([[1.0, 100.0, 1.0], [1.0, 100.0, 1.0]])
    mask = torch.tensor([[1.0, 0.0, 1.0], [1.0, 0.0, 1.0]])
    loss = masked_loss(pred, target, mask, torch.ones(3))
    loss.backward()
    assert loss.item() == pytest.approx(1.0)
    assert pred.grad is not None and float(pred.grad[:, 1].abs().sum()) == 0.0


@pytest.mark.parametrize("architecture", ["limbs", "mlp"])
def test_a_limbs_input_moves_its_outputs(architecture):
    """A change of one limb's input moves that limb's outputs (the per-limb decoders read their own limb)."""
    torch.manual_seed(0)
    net = GeneralNet(GeneralConfig(hidden=(16,), architecture=architecture)).eval()
    z = torch.zeros(2, 56)
    z[1, 28:42] = 1.0  # rarm's 14 numbers
    with torch.no_grad():
        y = net(z)
    assert y.shape == (2, N_OUT)
    from training.general.limbwise import UNIVERSAL

    rarm = UNIVERSAL.variables["rarm.x1"]
    assert float((y[1, rarm] - y[0, rarm]).abs().sum()) > 0


def _net() -> GeneralNet:
    torch.manual_seed(0)
    net = GeneralNet(GeneralConfig(hidden=(16,)))
    rng = np.random.default_rng(0)
    net.set_stats(rng.normal(size=(10, 56)), rng.normal(size=(10, N_OUT)), rng.random((10, N_OUT)) > 0.3)
    return net.eval()


def test_checkpoint_round_trip_and_refusals(tmp_path):
    net, path = _net(), tmp_path / "general.pt"
    save_general_checkpoint(path, net, {"epochs": 1})
    loaded, meta = load_general_checkpoint(path)
    enc = np.random.default_rng(1).normal(size=(3, 56))
    for a, b in zip(net.predict(enc), loaded.predict(enc), strict=True):
        np.testing.assert_array_equal(a, b)
    assert meta["schema"] == "mol_env.general_net/1" and meta["train_config"] == {"epochs": 1}
    robot = coman()
    heavier = replace(robot, torso=replace(robot.torso, mass=robot.torso.mass * 1.1))
    with pytest.raises(CheckpointMismatchError, match="trained for robot"):
        load_general_checkpoint(path, heavier)
    payload = torch.load(path, weights_only=True)
    key = next(k for k in payload["state_dict"] if k.endswith("bias"))
    payload["state_dict"][key] += 1.0  # edited in place: the hash no longer fits
    torch.save(payload, path)
    with pytest.raises(CheckpointError, match="modified after it was saved"):
        load_general_checkpoint(path)


def test_a_per_family_checkpoint_is_not_a_general_one():
    from training.pretrained import PRETRAINED_DIR

    with pytest.raises(CheckpointError, match=r"is not 'mol_env\.general_net/1'"):
        load_general_checkpoint(PRETRAINED_DIR / "warmstart.pt")
