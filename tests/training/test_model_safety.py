"""Model safety (issue 14): training never ends in a useless model or non-standard JSON, a model folder that is
not mol-env's is never overwritten, broken model files give one `error:` line, and a network whose output is
not finite falls back to the default start."""

from __future__ import annotations

import json
import pickle
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch

from solvers import PostureProblem, canonical_task, coman
from solvers.errors import MolEnvError
from tests.eval.cli_run import assert_one_line_error, run_cli
from tests.training.safety_data import snapshot, tiny_dataset
from training.checkpoint import load_checkpoint, save_checkpoint
from training.errors import CheckpointError, PolicyMismatchError, TrainingError
from training.model import NetConfig
from training.pretrained import PRETRAINED_DIR, learned_provider
from training.rl.io import load_policy
from training.train import FamilyArrays, TrainConfig, train_network

TRAIN_FAST = ["--epochs", "3", "--patience", "3", "--hidden", "16", "--quiet"]


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("model_safety") / "data"
    tiny_dataset(out)
    return out


def _strict_json(path: Path) -> dict:
    def refuse(token: str) -> None:
        raise ValueError(f"non-standard JSON token {token}")

    return json.loads(path.read_text(), parse_constant=refuse)


# -- 3. silent wrong results -----------------------------------------------------------------------------------
def test_training_on_non_finite_arrays_is_refused(arrays):
    f = next(iter(arrays))
    a = arrays[f]
    bad = {f: FamilyArrays(a.encoding, np.full_like(a.x, np.nan), a.lam_g, a.lam_x, a.layout)}
    with pytest.raises(TrainingError, match="x holds NaN or inf"):
        train_network(bad, NetConfig(hidden=(8,)), TrainConfig(epochs=2, patience=2), progress=False)
    huge = {f: FamilyArrays(a.encoding, a.x, a.lam_g * 1e300, a.lam_x, a.layout)}  # finite, not in float32
    with pytest.raises(TrainingError, match="beyond float32's range"):
        train_network(huge, NetConfig(hidden=(8,)), TrainConfig(epochs=2, patience=2), progress=False)
    with pytest.raises(TrainingError, match="loss was not finite in any of 2 epochs"):  # diverges at once
        train_network(arrays, NetConfig(hidden=(8,)), TrainConfig(epochs=2, patience=2, lr=1e30), progress=False)


def test_no_validation_tasks_reports_a_training_loss_and_strict_json(dataset, tmp_path):
    out = tmp_path / "model"
    res = run_cli("train", "--data", str(dataset), "--out", str(out), "--val-fraction", "0", *TRAIN_FAST)
    assert res.returncode == 0, res.stderr
    assert "validation loss" not in res.stdout and "best training loss" in res.stdout
    doc = _strict_json(out / "train.json")  # no NaN or Infinity tokens
    assert doc["n_val"] == 0 and doc["best_val_loss"] is None and doc["selected_on"] == "training"
    assert all(row["val_loss"] is None for row in doc["history"])


# -- 4. tracebacks instead of one line -------------------------------------------------------------------------
def _shipped_copy(tmp_path: Path) -> Path:
    model = tmp_path / "model"
    shutil.copytree(PRETRAINED_DIR, model, ignore=shutil.ignore_patterns("*.png", "__pycache__", "*.py"))
    return model


def test_an_empty_checkpoint_file_gives_a_typed_error(tmp_path):
    model = _shipped_copy(tmp_path)
    (model / "warmstart.pt").write_bytes(b"")
    with pytest.raises(CheckpointError, match="0 bytes"):
        load_checkpoint(model / "warmstart.pt")
    line = assert_one_line_error(run_cli("solve", "--task", "standing", "--init", "learned", "--model", str(model)))
    assert "warmstart.pt is not a readable checkpoint" in line


class _Payload:
    """Unpickling this would create a file (it must never run)."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def __reduce__(self):
        return (open, (str(self.path), "w"))


def test_a_pickle_inside_a_policy_zip_is_refused_and_never_runs(tmp_path):
    model = _shipped_copy(tmp_path)
    zip_path, ran = model / "rl" / "policy.zip", tmp_path / "payload-ran"
    entries = {}
    with zipfile.ZipFile(zip_path) as z:
        entries = {name: z.read(name) for name in z.namelist()}
    entries["policy.pth"] = pickle.dumps(_Payload(ran), protocol=2)
    with zipfile.ZipFile(zip_path, "w") as z:
        for name, data in entries.items():
            z.writestr(name, data)
    side = json.loads((model / "rl" / "policy.json").read_text())
    from training.rl.io import sha256_file

    side["policy_sha256"] = sha256_file(zip_path)  # an attacker can recompute the sidecar's hash
    (model / "rl" / "policy.json").write_text(json.dumps(side))
    with pytest.raises(PolicyMismatchError, match="not plain tensors"):
        load_policy(model / "rl")
    line = assert_one_line_error(run_cli("solve", "--task", "standing", "--init", "rl", "--model", str(model)))
    assert "policy.zip" in line and not ran.exists()


def test_a_huge_network_is_refused_before_any_allocation(tmp_path):
    with pytest.raises(MolEnvError, match="trunk weights"):
        NetConfig(hidden=(100_000_000,))
    line = assert_one_line_error(
        run_cli("train", "--data", str(tmp_path / "none"), "--out", str(tmp_path / "m"), "--hidden", "100000000")
    )
    assert "hidden" in line  # refused as a setting, before the dataset is even looked at


# -- 5. smaller issues -----------------------------------------------------------------------------------------
def test_a_network_with_nan_weights_falls_back_to_the_default_start(tmp_path):
    net, meta = load_checkpoint(PRETRAINED_DIR / "warmstart.pt")
    with torch.no_grad():
        next(iter(net.parameters())).fill_(float("nan"))
    (tmp_path / "model").mkdir()
    save_checkpoint(tmp_path / "model" / "warmstart.pt", net, meta["train_config"], extra=meta["extra"])
    provider = learned_provider(model_dir=tmp_path / "model")
    sol = PostureProblem(coman(), canonical_task("standing"), "III").solve(init=provider, seed=0)
    assert sol.success and sol.start == "random_fallback" and sol.guess["fallback"]
    assert "not finite" in sol.status


@pytest.mark.parametrize("value", ["inf", "nan"])
def test_a_non_finite_lr_is_refused_before_the_dataset_is_read(tmp_path, value):
    line = assert_one_line_error(run_cli("train", "--data", str(tmp_path / "none"), "--out", str(tmp_path / "m"),
                                         "--lr", value))  # fmt: skip
    assert "--lr" in line


# -- model folders: only mol-env's files are written -----------------------------------------------------------
def test_train_refuses_a_folder_it_did_not_write(dataset, tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "train.json").write_text('{"my": "experiment"}')
    (out / "loss.png").write_bytes(b"my figure")
    before = snapshot(out)
    line = assert_one_line_error(run_cli("train", "--data", str(dataset), "--out", str(out), *TRAIN_FAST))
    assert "is not empty" in line and snapshot(out) == before
    line = assert_one_line_error(run_cli("train", "--data", str(dataset), "--out", str(out), *TRAIN_FAST, "--force"))
    assert "mol-env did not write it" in line
    assert {k: v for k, v in snapshot(out).items() if not k.startswith(".mol_env-")} == before


def test_train_rewrites_its_own_model_folder_and_leaves_the_rest(dataset, tmp_path):
    out = tmp_path / "model"
    assert run_cli("train", "--data", str(dataset), "--out", str(out), *TRAIN_FAST).returncode == 0
    (out / "rl").mkdir()
    (out / "rl" / "policy.json").write_text("{}")  # train-rl's, not train's
    res = run_cli("train", "--data", str(dataset), "--out", str(out), *TRAIN_FAST)
    assert res.returncode == 0, res.stderr
    assert (out / "rl" / "policy.json").read_text() == "{}"


# -- 6. cosmetic -----------------------------------------------------------------------------------------------
def test_the_rl_hint_names_train_rl(tmp_path):
    (tmp_path / "model").mkdir()
    line = assert_one_line_error(
        run_cli("solve", "--task", "standing", "--init", "rl", "--model", str(tmp_path / "model"))
    )
    assert "mol-env train-rl --out" in line


def test_train_rl_refuses_a_folder_it_did_not_write(tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "policy.zip").write_bytes(b"my own policy")
    before = snapshot(out)
    line = assert_one_line_error(run_cli("train-rl", "--out", str(out), "--timesteps", "8", "--no-progress"))
    assert "is not empty" in line and snapshot(out) == before
    line = assert_one_line_error(run_cli("train-rl", "--out", str(out), "--timesteps", "8", "--no-progress", "--force"))
    assert "mol-env did not write it" in line
    assert {k: v for k, v in snapshot(out).items() if not k.startswith(".mol_env-")} == before
