"""`mol-env train`, `mol-env evaluate` and `mol-env solve --init` end to end on a tiny dataset (real solves,
real training, real PyBullet), the evaluation JSON schema, and their input checks."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from eval.evaluate.run import EVALUATE_SCHEMA, METRIC_KEYS, evaluation_tasks
from solvers.errors import MolEnvError
from tests.eval.cli_run import assert_one_line_error, run_cli
from training.dataset import generate_dataset

FAMILIES = ["standing", "quadruped_sym"]


@pytest.fixture(scope="module")
def model_dir(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("learn")
    generate_dataset(root / "data", families=FAMILIES, n_tasks=4, starts=1, backend="serial", progress=False)
    res = run_cli("train", "--data", str(root / "data"), "--out", str(root / "model"), "--hidden", "32",
                  "--epochs", "40", "--quiet")  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert "trained on" in res.stdout
    for name in ("warmstart.pt", "knn.npz", "train.json", "loss.png"):
        assert (root / "model" / name).is_file()
    return root / "model"


def test_evaluate_writes_the_documented_json(model_dir, tmp_path):
    out = tmp_path / "eval.json"
    res = run_cli("evaluate", "--model", str(model_dir), "--n-tasks", "2", "--seed", "5", "--ranges", "held_out",
                  "--reference-starts", "1", "--verify", "1", "--backend", "serial", "--json", str(out),
                  "--plots", str(tmp_path / "plots"), "--quiet")  # fmt: skip
    assert res.returncode == 0, res.stderr
    summary = json.loads(out.read_text())
    assert summary["schema"] == EVALUATE_SCHEMA and list(summary["ranges"]) == ["held_out"]
    assert set(summary["methods"]) == {"random", "learned", "knn"}
    for stats in summary["methods"].values():
        assert set(METRIC_KEYS) <= set(stats) and 0 <= stats["success_rate"] <= 1
        assert stats["hold_verified"] >= 0 and stats["families"]["standing"]["tasks"] == 1
    assert summary["methods"]["random"]["time_speedup"] == pytest.approx(1.0)
    assert (tmp_path / "plots" / "cdf_held_out.png").is_file()
    assert "learned" in res.stdout and "held_out ranges" in res.stdout


def test_solve_from_a_learned_or_retrieved_start(model_dir, tmp_path):
    for init in ("learned", "knn"):
        res = run_cli("solve", "--task", "standing", "--init", init, "--model", str(model_dir),
                      "--json", str(tmp_path / f"{init}.json"))  # fmt: skip
        assert res.returncode == 0, res.stderr
        guess = json.loads((tmp_path / f"{init}.json").read_text())["guess"]
        assert guess["source"] == init


def test_the_evaluation_tasks_follow_the_datasets_convention_and_differ_from_training_tasks():
    from mol_env.encoding import encode_task
    from solvers.tasks.sampling import TaskSampler, family_names
    from training.dataset import task_rng

    fams = family_names()
    training = {f: [TaskSampler(f).sample(task_rng(0, fams.index(f), i)) for i in range(2)] for f in fams}
    same_seed = evaluation_tasks(12, seed=0, ranges="default")  # the dataset's own seed: its tasks exactly
    assert [(f, i) for f, i, _ in same_seed] == [(f, i) for i in range(2) for f in fams]  # round-robin
    assert all(t.to_dict() == training[f][i].to_dict() for f, i, t in same_seed)
    seen = {encode_task(t).tobytes() for ts in training.values() for t in ts}
    assert not any(encode_task(t).tobytes() in seen for _, _, t in evaluation_tasks(12, seed=7, ranges="default"))
    with pytest.raises(MolEnvError, match="ranges must be one of"):
        evaluation_tasks(2, 0, "narrow")


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("train", "--data", "{d}/nothing", "--out", "{d}/m"), "nothing"),
        (("train", "--data", "{d}", "--out", "{d}/m", "--hidden", "0,3"), "--hidden must be comma-separated"),
        (("evaluate", "--model", "{d}/nothing"), "--model {d}/nothing is not a folder"),
        (("evaluate", "--ranges", "narrow"), "--ranges must be among"),
        (("evaluate", "--backend", "mpi"), "--backend must be one of"),
        (("solve", "--task", "standing", "--init", "magic"), "--init must be one of random, learned, knn, rl"),
        (("solve", "--task", "standing", "--model", "{d}"), "--model is for --init learned, knn or rl"),
    ],
)
def test_bad_input_exits_2_with_one_line(tmp_path, args, message):
    line = assert_one_line_error(run_cli(*(a.format(d=tmp_path) for a in args)))
    assert message.format(d=tmp_path) in line


def test_evaluate_refuses_the_training_seed(model_dir):
    res = run_cli("evaluate", "--model", str(model_dir), "--seed", "0", "--ranges", "default")
    assert "the seed of 'learned''s training dataset" in assert_one_line_error(res)


def test_evaluate_times_the_public_call(model_dir):
    """The wall-time pass solves each task once more per method through `problem.solve` and times the call;
    its parts (plan, stages, assembly) are no longer than the call."""
    from eval.evaluate.run import evaluate_methods
    from training.pretrained import learned_provider

    methods = {"random": None, "learned": learned_provider(model_dir=model_dir)}
    summary = evaluate_methods(methods, n_tasks=2, seed=5, ranges=("default",), families=FAMILIES,
                               reference_starts=0, verify=0, backend="serial", progress=False, wall=2)  # fmt: skip
    for m, stats in summary["methods"].items():
        assert stats["wall_tasks"] == 2
        assert stats["median_wall_s"] >= stats["median_stages_s"] > 0 and stats["median_plan_s"] > 0, m
        assert stats["median_assemble_s"] > 0, m  # every call's rest after plan and stages is positive
        assert stats["median_limbs_s"] >= 0, m  # the first read of the limbs after the call (test_bench.py)
    assert summary["methods"]["learned"]["median_plan_s"] > summary["methods"]["random"]["median_plan_s"]
