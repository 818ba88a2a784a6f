"""`--robot` on `data generate`, `train` and `evaluate`: a dataset and a model of one robot (the G1) end to end,
and every way of mixing robots refused with one line."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from solvers import coman
from solvers.robots import load_robot
from solvers.tasks.sampling import TaskSampler, family_names
from tests.eval.cli_run import assert_one_line_error, run_cli
from training.dataset import task_rng
from training.pretrained import PRETRAINED_DIR

pytest.importorskip("pinocchio")

FAST = ("--workers", "1", "--backend", "serial", "--quiet")


@pytest.fixture(scope="module")
def g1_dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("g1") / "data"
    res = run_cli("data", "generate", "--robot", "g1", "--out", str(out), "--n-tasks", "2", "--starts", "1", *FAST)
    assert res.returncode == 0, res.stderr
    return out


@pytest.fixture(scope="module")
def g1_model(g1_dataset: Path) -> Path:
    out = g1_dataset.parent / "model"
    res = run_cli("train", "--robot", "g1", "--data", str(g1_dataset), "--out", str(out), "--epochs", "3", "--quiet")
    assert res.returncode == 0, res.stderr
    return out


@pytest.mark.parametrize(
    "command",
    [
        ("data", "generate", "--out", "{tmp}/d", "--n-tasks", "1"),
        ("train", "--data", "{tmp}/d", "--out", "{tmp}/m"),
        ("evaluate", "--n-tasks", "1", "--verify", "0"),
    ],
)
def test_an_unknown_robot_is_one_line(tmp_path, command):
    args = [a.format(tmp=tmp_path) for a in command]
    line = assert_one_line_error(run_cli(*args, "--robot", "no_such_robot"))
    assert "unknown robot 'no_such_robot'" in line and "g1" in line
    assert not (tmp_path / "d").exists() and not (tmp_path / "m").exists()  # refused before any work


def test_a_general_dataset_is_for_coman_only(tmp_path):
    res = run_cli("data", "generate", "--robot", "g1", "--family", "general", "--out", str(tmp_path / "d"))
    assert "--family general is for coman only" in assert_one_line_error(res)
    assert not (tmp_path / "d").exists()


def test_the_dataset_records_the_robot(g1_dataset):
    meta = json.loads((g1_dataset / "metadata.json").read_text())
    assert meta["robot"]["name"] == "g1" and meta["config"]["robot"] == "g1"
    assert meta["command"].startswith("mol-env data generate --robot g1 ")
    stored = json.loads(str(np.load(g1_dataset / "standing.npz")["task_json"][1]))
    index = family_names().index("standing")
    for robot, same in ((load_robot("g1"), True), (coman(), False)):  # drawn by the G1's sampler, not coman's
        task = TaskSampler("standing", "default", robot=robot).sample(task_rng(0, index, 1))
        assert (json.loads(json.dumps(task.to_dict())) == stored) is same
    info = run_cli("data", "info", str(g1_dataset))
    assert info.returncode == 0 and "robot g1 (" in info.stdout, info.stderr


def test_a_dataset_of_one_robot_is_refused_for_another(g1_dataset, tmp_path):
    line = assert_one_line_error(run_cli("train", "--data", str(g1_dataset), "--out", str(tmp_path / "m")))
    assert "robot 'g1'" in line and "'coman'" in line and "--robot" in line
    assert not (tmp_path / "m" / "warmstart.pt").exists()
    line = assert_one_line_error(
        run_cli("train", "--robot", "talos", "--data", str(g1_dataset), "--out", str(tmp_path / "m"))
    )
    assert "robot 'g1'" in line and "'talos'" in line
    # the same folder, the same settings, another robot: not resumed as if it were this robot's
    res = run_cli("data", "generate", "--out", str(g1_dataset), "--n-tasks", "2", "--starts", "1", *FAST)
    line = assert_one_line_error(res)
    assert "robot" in line and "g1" in line


def test_the_model_records_the_robot_and_serves_only_it(g1_model):
    import torch

    meta = torch.load(g1_model / "warmstart.pt", weights_only=True)["meta"]
    assert meta["robot"] == "g1"
    assert json.loads((g1_model / "train.json").read_text())["robot"] == "g1"
    line = assert_one_line_error(run_cli("evaluate", "--model", str(g1_model), "--n-tasks", "1", *FAST))
    assert "'g1'" in line and "'coman'" in line
    line = assert_one_line_error(  # the shipped model of coman
        run_cli("evaluate", "--robot", "g1", "--model", str(PRETRAINED_DIR), "--n-tasks", "1", "--verify", "0", *FAST)
    )
    assert "'coman'" in line and "'g1'" in line


def test_evaluate_on_the_robot_with_its_model(g1_model, tmp_path):
    out = tmp_path / "eval.json"
    res = run_cli(
        "evaluate", "--robot", "g1", "--model", str(g1_model), "--n-tasks", "6", "--ranges", "default",
        "--reference-starts", "0", "--wall", "0", "--json", str(out), *FAST,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    summary = json.loads(out.read_text())
    assert summary["robot"]["name"] == "g1"
    assert set(summary["methods"]) == {"random", "learned", "knn"}
    assert summary["methods"]["random"]["success_rate"] > 0.5
    assert "hold_rate" not in summary["methods"]["learned"]  # coman's verifier only
    line = assert_one_line_error(run_cli("evaluate", "--robot", "g1", "--model", str(g1_model), "--verify", "2"))
    assert "--verify" in line
