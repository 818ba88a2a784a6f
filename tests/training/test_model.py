"""The warm-start network: projection of its outputs, a training run whose loss falls, checkpoints."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from mol_env.projection import project_vector
from solvers.ipopt import nlp_layout
from training.checkpoint import load_checkpoint, save_checkpoint
from training.errors import CheckpointError, CheckpointMismatchError
from training.model import NetConfig, wta_loss
from training.train import TrainConfig, train_network

TINY = NetConfig(hidden=(32,), candidates=2)


def test_projection_gives_unit_segments_and_a_right_handed_torso_frame(problems):
    V = problems["standing"].stages[-1].nlp.variables
    raw = np.random.default_rng(0).normal(size=(5, V.size))
    raw[0, V["rleg.x1"]] = 0.0  # degenerate: falls back on the hanging direction
    x = project_vector(raw, V)
    E = np.stack([x[:, V[f"e{i}"]] for i in (1, 2, 3)], axis=1)  # (5, 3, 3), rows e1, e2, e3
    assert np.allclose(E @ E.transpose(0, 2, 1), np.eye(3), atol=1e-12)
    assert np.allclose(np.linalg.det(E), 1.0)
    for n in ("rleg", "lleg", "rarm", "larm"):
        x1, y1, z1 = (x[:, V[f"{n}.{s}"]] for s in ("x1", "y1", "z1"))
        assert np.allclose(np.linalg.norm(x[:, V[f"{n}.x2"]], axis=1), 1.0)
        assert np.allclose(np.sum(x1 * y1, axis=1), 0.0, atol=1e-12)
        assert np.allclose(z1, np.cross(x1, y1))
    assert np.allclose(x[0, V["rleg.x1"]], [0, 0, -1])
    assert np.array_equal(x[:, V["b"]], raw[:, V["b"]])  # the base position is kept


def test_each_degenerate_vector_of_a_batch_gets_its_own_blocks_fallback(problems):
    V = problems["standing"].stages[-1].nlp.variables
    raw = np.random.default_rng(1).normal(size=(6, V.size))
    raw[3, V["e1"]] = 0.0  # the torso's forward axis: +x
    raw[1, V["rleg.x1"]] = 1e-9  # segments: hanging
    raw[4, V["larm.x2"]] = 0.0
    raw[5, V["lleg.y1"]] = raw[5, V["lleg.x1"]] * 2.0  # an axis parallel to its segment: an orthogonal one
    x = project_vector(raw, V)
    assert np.array_equal(x[3, V["e1"]], [1.0, 0.0, 0.0])
    assert np.array_equal(x[1, V["rleg.x1"]], [0.0, 0.0, -1.0])
    assert np.array_equal(x[4, V["larm.x2"]], [0.0, 0.0, -1.0])
    assert abs(x[5, V["lleg.y1"]] @ x[5, V["lleg.x1"]]) < 1e-12
    assert np.isclose(np.linalg.norm(x[5, V["lleg.y1"]]), 1.0)
    for k in range(6):  # every row alone gives the same numbers as in the batch
        assert np.allclose(project_vector(raw[k], V), x[k], rtol=0, atol=1e-15)


def test_winner_takes_all_trains_the_closest_candidate():
    target = torch.zeros(1, 2)
    pred = torch.tensor([[[0.0, 0.0], [3.0, 3.0]]], requires_grad=True)
    wta_loss(pred, target, torch.ones(2), spread=0.0).backward()
    assert pred.grad[0, 1].abs().sum() == 0 and wta_loss(pred, target, torch.ones(2), 0.0).item() == 0.0


def test_a_tiny_training_run_lowers_the_loss(arrays):
    result = train_network(arrays, TINY, TrainConfig(epochs=60, patience=60, val_fraction=0.0), progress=False)
    losses = [row["train_loss"] for row in result.history]
    assert len(losses) == 60 and losses[-1] < 0.5 * losses[0]
    assert result.n_train == sum(a.n for a in arrays.values())


@pytest.fixture(scope="module")
def checkpoint(arrays, tmp_path_factory):
    result = train_network(arrays, TINY, TrainConfig(epochs=5), progress=False)
    path = save_checkpoint(tmp_path_factory.mktemp("ckpt") / "net.pt", result.net, {"epochs": 5})
    return result.net, path


def test_checkpoint_round_trip(checkpoint, arrays):
    net, path = checkpoint
    loaded, meta = load_checkpoint(path)
    enc = torch.as_tensor(arrays["standing"].encoding[:2], dtype=torch.float32)
    with torch.no_grad():
        assert torch.equal(net(enc, "standing"), loaded(enc, "standing"))
    assert meta["net_config"] == TINY.to_dict() and meta["versions"]["torch"]
    assert meta["heads"]["standing"]["layout"] == arrays["standing"].layout


def test_a_tampered_checkpoint_is_refused(checkpoint, tmp_path):
    _, path = checkpoint
    payload = torch.load(path, weights_only=True)
    payload["state_dict"]["trunk.0.weight"][0, 0] += 1.0  # still a valid file, other weights
    torch.save(payload, tmp_path / "edited.pt")
    with pytest.raises(CheckpointError, match="modified after it was saved"):
        load_checkpoint(tmp_path / "edited.pt")
    data = path.read_bytes()
    (tmp_path / "truncated.pt").write_bytes(data[: len(data) // 2])
    with pytest.raises(CheckpointError, match="not a readable checkpoint"):
        load_checkpoint(tmp_path / "truncated.pt")
    with pytest.raises(CheckpointError, match="no checkpoint at"):
        load_checkpoint(tmp_path / "missing.pt")


def test_a_checkpoint_of_another_encoding_or_robot_is_refused(checkpoint, tmp_path, monkeypatch):
    _, path = checkpoint
    import training.checkpoint as module

    monkeypatch.setattr(module, "encoding_version", lambda: 99)
    with pytest.raises(CheckpointMismatchError, match="encoding version"):
        load_checkpoint(path)
    monkeypatch.undo()
    from dataclasses import replace

    from solvers import coman

    heavier = replace(coman(), height=1.2)
    with pytest.raises(CheckpointMismatchError, match="robot"):
        load_checkpoint(path, robot=heavier)


def test_bad_network_settings_are_typed_errors():
    from solvers.errors import MolEnvError

    for bad, message in (
        ({"hidden": []}, "hidden must be one or more positive integer widths"),
        ({"candidates": 0}, "candidates must be >= 1, got 0"),
        ({"activation": "sigmoid"}, "activation must be one of .*, got 'sigmoid'"),
    ):
        with pytest.raises(MolEnvError, match=message):
            NetConfig.from_dict(bad)
    with pytest.raises(MolEnvError, match="unknown network settings"):
        NetConfig.from_dict({"width": 3})


def test_layouts_in_the_fixture_are_the_final_stage(problems, arrays):
    assert arrays["standing"].layout == nlp_layout(problems["standing"].stages[-1].nlp)


def test_a_checkpoint_of_another_solver_layout_is_refused(arrays, tmp_path):
    from training.model import HeadSpec, WarmStartNet

    good = arrays["standing"].layout
    stale = {"variables": dict(list(good["variables"].items())[:-1]), "constraints": good["constraints"]}
    net = WarmStartNet(TINY, {"standing": HeadSpec(3, 2, stale)})
    path = save_checkpoint(tmp_path / "stale.pt", net)
    with pytest.raises(CheckpointMismatchError, match="solver layout of family 'standing'"):
        load_checkpoint(path)
