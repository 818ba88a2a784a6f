"""The robust loss and the trimmed validation of the general network (`training.general.model`, `.train`)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from solvers.errors import MolEnvError
from training.general.model import GeneralConfig, entry_loss, masked_loss, row_losses, trimmed_mean
from training.general.train import validation_loss


def test_huber_is_the_mse_inside_delta_and_linear_beyond():
    e = torch.tensor([0.0, 0.5, -1.0, 3.0, -40.0], requires_grad=True)
    h = entry_loss(e, torch.zeros(5), "huber", 1.0)
    np.testing.assert_allclose(h.detach().numpy(), [0.0, 0.25, 1.0, 5.0, 79.0])
    h.sum().backward()
    assert e.grad is not None
    np.testing.assert_allclose(e.grad.numpy(), [0.0, 1.0, -2.0, 2.0, -2.0])  # the slope is bounded by 2δ
    np.testing.assert_allclose(entry_loss(e, torch.zeros(5), "mse").detach().numpy(), (e**2).detach().numpy())


def test_an_outlier_entry_pulls_less_under_huber():
    pred = torch.zeros(1, 3, requires_grad=True)
    target = torch.tensor([[0.5, 0.5, 50.0]])
    ones = torch.ones(1, 3)
    masked_loss(pred, target, ones, torch.ones(3), "huber", 1.0).backward()
    assert pred.grad is not None
    g = pred.grad.abs()[0]
    assert float(g[2]) == pytest.approx(float(g[0]) * 2.0)  # 2δ against 2·0.5: bounded
    pred.grad = None
    masked_loss(pred, target, ones, torch.ones(3)).backward()
    assert float(pred.grad.abs()[0, 2]) == pytest.approx(float(pred.grad.abs()[0, 0]) * 100.0)


def test_the_trimmed_validation_ignores_one_degenerate_row():
    pred = torch.zeros(50, 2)
    target = torch.full((50, 2), 0.1)
    target[7, 1] = 60.0  # one multiplier far out
    mask, w = torch.ones(50, 2), torch.ones(2)
    rows = row_losses(pred, target, mask, w)
    assert float(rows[7]) == pytest.approx((0.01 + 3600.0) / 2)
    mean = validation_loss(pred, target, mask, w, GeneralConfig(validation="mean"))
    trimmed = validation_loss(pred, target, mask, w, GeneralConfig(validation="trimmed", val_trim=0.02))
    assert mean > 30.0 and trimmed == pytest.approx(0.01)
    assert trimmed_mean(torch.tensor([5.0]), 0.5) == 5.0  # at least one value kept


def test_the_loss_settings_are_checked_and_stored():
    for bad in ({"loss": "l1"}, {"huber_delta": 0.0}, {"validation": "median"}, {"val_trim": 1.0}):
        with pytest.raises(MolEnvError):
            GeneralConfig(**bad)
    c = GeneralConfig(loss="huber", huber_delta=2.0, validation="trimmed", val_trim=0.05)
    assert GeneralConfig.from_dict(c.to_dict()) == c
    assert GeneralConfig.from_dict({"hidden": [256, 256]}).loss == "mse"  # a checkpoint from before the settings


def test_the_structure_balance_weights_easy_structures_up_and_clips():
    from training.general.train import BALANCE_CLIP, _balance_weights, balanced_validation

    num, den = torch.tensor([10.0, 100.0, 1e-9, 0.0]), torch.tensor([10.0, 10.0, 10.0, 0.0])  # losses 1, 10, ~0
    w = _balance_weights(num, den)
    mean = 110.0 / 30.0
    np.testing.assert_allclose(w[:2].numpy(), [mean / 1.0, mean / 10.0], rtol=1e-6)
    assert float(w[2]) == BALANCE_CLIP and float(w[3]) == 1.0  # a near-zero loss is clipped; an absent one is 1
    pred, target = torch.zeros(11, 1), torch.tensor([[1.0]] * 10 + [[0.1]])  # ten hard rows, one easy row
    groups = torch.tensor([0] * 10 + [1])
    v = balanced_validation(pred, target, torch.ones(11, 1), torch.ones(1), groups)
    assert v == pytest.approx(0.1)  # sqrt(1 * 0.01): the one easy row counts as much as the ten hard ones
    with pytest.raises(MolEnvError):
        GeneralConfig(balance="families")
