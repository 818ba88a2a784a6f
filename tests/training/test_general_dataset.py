"""General datasets (`mol-env data generate --family general`): tasks of every structure solved block by block,
ragged x and multipliers in each structure's layout, resumable, typed refusals, the family datasets untouched."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import training.general_dataset as gd
from solvers import PostureProblem, coman
from solvers.errors import BatchMismatchError
from solvers.robots.model import LIMB_NAMES
from solvers.tasks.feasibility import structure_key
from tests.eval.cli_run import assert_one_line_error, run_cli
from training.dataset import load_dataset, start_seed
from training.dataset_store import METADATA_FILE
from training.errors import CorruptDatasetError, DatasetMismatchError
from training.general_dataset import SPLIT_INDEX, general_tasks, generate_general_dataset
from training.general_store import iter_blocks, load_general_dataset

ROOT = Path(__file__).resolve().parents[2]
N, K, BLOCK = 5, 2, 2
TIMING = ("start_ipopt_time_s", "start_solve_time_s")


def _generate(out, **kw):
    args = {"n_tasks": N, "starts": K, "block_tasks": BLOCK, "backend": "serial", "chunk_size": 1, "progress": False}
    return generate_general_dataset(out, **(args | kw))


def _same(a, b) -> None:
    assert set(a.arrays) == set(b.arrays)
    for key, v in a.arrays.items():
        if key not in TIMING:
            np.testing.assert_array_equal(v, b[key], err_msg=key)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("general") / "ref"
    _generate(out)
    return out


def test_a_tiny_general_dataset_holds_every_task_in_its_own_layout(reference):
    ds = load_general_dataset(reference)
    meta = ds.metadata
    assert meta["schema"] == "mol_env.general_dataset/1" and meta["config"]["split"] == "train"
    assert [e["n_tasks"] for e in meta["shards"]] == [2, 2, 1] and not (reference / "runs").exists()
    assert meta["counts"]["n_tasks"] == N and meta["counts"]["n_solves"] == N * K
    drawn = general_tasks("train", 0, 0, N)
    assert len(ds) == N and ds["task_index"].tolist() == list(range(N))
    for i, task in enumerate(drawn):
        assert ds.task(i).to_dict() == task.to_dict()  # task i of the generator, whatever the blocks
        key = structure_key(task)
        assert ds.structure[i] == key
        sizes = meta["structures"][key]["sizes"]
        assert ds.x(i).shape == ds.lam_x(i).shape == (sizes["n_variables"],)
        assert ds.lam_g(i).shape == (sizes["n_constraints"],)
        assert ds["start_seed"][i].tolist() == [start_seed(0, SPLIT_INDEX["train"], i, k) for k in range(K)]
        if ds["success"][i]:
            assert np.isfinite(ds.x(i)).all()
            for limb in task.contacts():  # the stored posture puts every contact on its target [m]
                np.testing.assert_allclose(
                    ds["joints"][i, LIMB_NAMES.index(limb), 2], task.limbs[limb].point, atol=1e-4
                )
        else:
            assert np.isnan(ds.x(i)).all()
    assert ds["success"].sum() >= N - 1
    assert ds.rows(successful=True).tolist() == np.flatnonzero(ds["success"]).tolist()
    assert sorted(i for key in ds.structures() for i in ds.rows(key)) == list(range(N))
    assert sum(len(b["task_index"]) for b in iter_blocks(reference)) == N


def test_the_stored_optimum_warm_starts_its_own_structure(reference):
    """x and the multipliers fit the structure's stage-I layout: a warm start from them is already converged."""
    ds = load_general_dataset(reference)
    i = int(np.flatnonzero(ds["success"])[0])
    task = ds.task(i)
    problem = PostureProblem(coman(), task, variant="III")
    sol = problem.solve(task=task, init=ds.x(i), init_multipliers={"lam_g": ds.lam_g(i), "lam_x": ds.lam_x(i)})
    assert sol.success and sol.iterations <= 5, sol.iterations
    assert sol.objective == pytest.approx(ds["objective"][i], abs=1e-5)


def test_blocks_resume_and_do_not_change_the_data(reference, tmp_path, monkeypatch):
    solved = []
    real = gd._solve_block

    def stop_at_block_1(out, runs, b, *args):
        if b == 1 and not solved.count("stopped"):
            solved.append("stopped")
            raise KeyboardInterrupt
        solved.append(b)
        return real(out, runs, b, *args)

    monkeypatch.setattr(gd, "_solve_block", stop_at_block_1)
    out = tmp_path / "resumed"
    with pytest.raises(KeyboardInterrupt):
        _generate(out)
    assert (out / "general-00000.npz").exists() and not (out / METADATA_FILE).exists()
    summary = _generate(out)  # the same command resumes: block 0 is not solved again
    assert solved == [0, "stopped", 1, 2] and summary.chunks_solved == 2 and summary.chunks_total == 3
    _same(load_general_dataset(reference), load_general_dataset(out))
    assert _generate(out).already_complete
    one = tmp_path / "one_block"
    _generate(one, block_tasks=N)  # one block of 5: the same tasks, starts and optima
    _same(load_general_dataset(reference), load_general_dataset(one))


def test_refusals(reference, tmp_path):
    with pytest.raises(DatasetMismatchError, match=r"seed: folder 0, now 1"):
        _generate(reference, seed=1)
    with pytest.raises(DatasetMismatchError, match="is a general dataset"):
        load_dataset(reference)
    out = tmp_path / "unfinished"
    _generate(out, n_tasks=1, starts=1, keep_runs=True)
    (out / METADATA_FILE).unlink()
    with pytest.raises(BatchMismatchError, match="unfinished generation of another command"):
        _generate(out, n_tasks=1, starts=1, seed=3)
    broken = tmp_path / "broken"
    _generate(broken, n_tasks=1, starts=1)
    shard = broken / "general-00000.npz"
    data = bytearray(shard.read_bytes())
    data[len(data) // 2] ^= 0xFF
    shard.write_bytes(bytes(data))
    with pytest.raises(CorruptDatasetError, match="corrupt or truncated"):
        load_general_dataset(broken)


def test_cli_generate_and_info(reference, tmp_path):
    res = run_cli("data", "generate", "--family", "general", "--ranges", "wide", "--out", str(tmp_path / "x"))
    line = assert_one_line_error(res)
    assert line == "error: --family general takes --ranges train (= default) or held_out, got 'wide'"
    info = run_cli("data", "info", str(reference))
    assert info.returncode == 0, info.stderr
    assert "split train" in info.stdout and "tasks solved" in info.stdout
    assert all(key in info.stdout for key in load_general_dataset(reference).structures())


def test_resume_after_kill_9_inside_a_block(tmp_path):
    """The CLI SIGKILLed once its first chunk is written, rerun: every task once, equal to an uninterrupted run."""
    out = tmp_path / "killed"
    args = ["data", "generate", "--family", "general", "--n-tasks", "4", "--starts", "1", "--block-tasks", "2",
            "--chunk-size", "1", "--workers", "1", "--keep-runs", "--quiet", "--out", str(out)]  # fmt: skip
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "eval.cli", *args], cwd=ROOT, env=env, start_new_session=True)
    deadline = time.monotonic() + 120
    while not list(out.glob("runs/block-*/chunk-*.json")) and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.005)
    os.killpg(proc.pid, signal.SIGKILL)  # the CLI and its worker (its own session)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL and not (out / METADATA_FILE).exists()
    res = run_cli(*args)
    assert res.returncode == 0, res.stderr
    ids = [r["id"] for p in sorted(out.glob("runs/block-*/chunk-*.json")) for r in json.loads(p.read_text())["results"]]
    assert ids == [f"general/{i}/0" for i in range(4)]  # each exactly once
    ref = tmp_path / "ref"
    _generate(ref, n_tasks=4, starts=1)
    _same(load_general_dataset(ref), load_general_dataset(out))
