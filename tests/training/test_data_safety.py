"""Data safety of `mol-env data generate` / `data info` (issue 14): a folder that is not mol-env's is never
emptied or overwritten, one lock covers the whole run, a dataset that holds garbage is refused, a hand-edited
metadata.json gives one `error:` line, and a long run says how long it will take before it starts."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

import training.dataset as dataset_module
from solvers.errors import MolEnvError
from tests.eval.cli_run import assert_one_line_error, run_cli
from tests.training.safety_data import (
    FAMILY,
    N_TASKS,
    copy_of,
    edit_metadata,
    rewrite_shard,
    snapshot,
    tiny_dataset,
)
from training.dataset_store import METADATA_FILE, load_dataset
from training.errors import DatasetError

ROOT = Path(__file__).resolve().parents[2]
GENERATE = ["data", "generate", "--family", FAMILY, "--n-tasks", "1", "--starts", "1", "--backend", "serial"]


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("safety") / "data"
    tiny_dataset(out)
    return out


# -- 1. a non-empty --out --------------------------------------------------------------------------------------
def _users_folder(path: Path) -> Path:
    (path / "runs" / "exp1").mkdir(parents=True)  # TensorBoard's default folder name
    (path / "runs" / "exp1" / "events.out.tfevents.1").write_bytes(b"\x00 user data")
    (path / "notes.txt").write_text("mine")
    (path / f"{FAMILY}.npz").write_bytes(b"the user's own array file")
    return path


def test_generate_refuses_a_folder_it_did_not_write_and_deletes_nothing(tmp_path):
    out = _users_folder(tmp_path / "mine")
    before = snapshot(out)
    line = assert_one_line_error(run_cli(*GENERATE, "--out", str(out), "--quiet"))
    assert "is not empty" in line and "--force" in line
    assert snapshot(out) == before  # not a byte changed, not even a lock or marker file
    # --force writes beside the user's files, but never over them: runs/ and standing.npz are the user's
    line = assert_one_line_error(run_cli(*GENERATE, "--out", str(out), "--quiet", "--force"))
    assert "mol-env did not write it" in line
    assert {k: v for k, v in snapshot(out).items() if not k.startswith(".mol_env-")} == before


def test_force_writes_beside_foreign_files_and_keeps_them(tmp_path):
    out = tmp_path / "shared"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    res = run_cli(*GENERATE, "--out", str(out), "--quiet", "--force")
    assert res.returncode == 0, res.stderr
    assert (out / "notes.txt").read_text() == "mine" and load_dataset(out)[FAMILY]["success"].all()
    marker = json.loads((out / ".mol_env-dataset.json").read_text())
    assert "notes.txt" not in marker["files"] and {f"{FAMILY}.npz", METADATA_FILE} <= set(marker["files"])
    assert not (out / "runs").exists()  # its own runs/ deleted; the user's file kept
    again = run_cli(*GENERATE, "--out", str(out), "--quiet")  # now the folder is mol-env's: no --force needed
    assert again.returncode == 0 and "already complete" in again.stdout


# -- 2. one lock over the whole run ----------------------------------------------------------------------------
def _pause_in(monkeypatch, thread_name: str, name: str) -> tuple[threading.Event, threading.Event]:
    """Pause `training.dataset.<name>` when called in the thread `thread_name` until released."""
    paused, release = threading.Event(), threading.Event()
    real = getattr(dataset_module, name)

    def wrapper(*args, **kwargs):
        if threading.current_thread().name == thread_name:
            paused.set()
            release.wait(120)
        return real(*args, **kwargs)

    monkeypatch.setattr(dataset_module, name, wrapper)
    return paused, release


def _race(out: Path, monkeypatch, first: dict, second: dict) -> dict[str, object]:
    """Start `second` and pause it just after its check of the folder (the first NLP built); run `first` to its
    end meanwhile; then let `second` go on. Returns each run's summary or error."""
    paused, release = _pause_in(monkeypatch, "second", "family_layout")
    results: dict[str, object] = {}

    def run(name: str, kw: dict) -> None:
        try:
            results[name] = tiny_dataset(out, **kw)
        except MolEnvError as e:
            results[name] = e

    t = threading.Thread(target=run, args=("second", second), name="second")
    t.start()
    assert paused.wait(120)
    run("first", first)
    release.set()
    t.join(300)
    return results


def test_a_run_in_progress_is_never_overwritten_by_another(tmp_path, monkeypatch):
    out = tmp_path / "race"
    results = _race(out, monkeypatch, first={"n_tasks": 2}, second={"n_tasks": 1})
    finished = {k: v for k, v in results.items() if not isinstance(v, Exception)}
    assert len(finished) == 1, results  # the other one is refused (the lock), not both "done"
    (name, summary), = finished.items()  # fmt: skip
    meta = load_dataset(out).metadata
    assert meta["config"] == summary.config  # the folder holds the run that finished, whole
    assert sorted(p.name for p in out.glob("*.npz")) == [f"{FAMILY}.npz"]  # no orphan shards
    other = next(v for k, v in results.items() if k != name)
    assert "another mol-env run is writing" in str(other)


def test_a_same_command_racing_a_finishing_run_solves_nothing_twice(tmp_path, monkeypatch):
    out = tmp_path / "same"
    results = _race(out, monkeypatch, first={}, second={})
    solved = sum(v.chunks_solved for v in results.values() if not isinstance(v, Exception))
    assert solved == N_TASKS, results  # every chunk solved once in all, not once per run
    assert load_dataset(out)[FAMILY]["success"].all()


# -- 3. silent wrong results -----------------------------------------------------------------------------------
def test_a_dataset_of_nan_is_refused_by_info_and_train(dataset, tmp_path):
    d = copy_of(dataset, tmp_path / "nan")
    rewrite_shard(d, FAMILY, lambda a: a.__setitem__("x", np.full_like(a["x"], np.nan)))
    with pytest.raises(DatasetError, match=r"array 'x' holds NaN or inf in 3 of its 3 solved tasks"):
        load_dataset(d)
    line = assert_one_line_error(run_cli("data", "info", str(d)))
    assert "'x' holds NaN" in line
    line = assert_one_line_error(run_cli("train", "--data", str(d), "--out", str(tmp_path / "m"), "--quiet"))
    assert "'x' holds NaN" in line and not (tmp_path / "m").exists()


def test_a_shard_outside_the_dataset_folder_is_not_followed(dataset, tmp_path):
    d = copy_of(dataset, tmp_path / "d")
    (tmp_path / "other").mkdir()
    (d / f"{FAMILY}.npz").rename(tmp_path / "other" / "x.npz")  # the same bytes, hash intact, outside
    edit_metadata(d, lambda m: m["families"][FAMILY].__setitem__("shard", "../other/x.npz"))
    with pytest.raises(DatasetError, match=r"shard must be 'standing.npz', a file of the dataset folder"):
        load_dataset(d)


# -- 4. a hand-edited metadata.json: one line, exit 2 ----------------------------------------------------------
EDITS = {
    "no config": lambda m: m.pop("config"),
    "n_tasks 'abc'": lambda m: m["config"].__setitem__("n_tasks", "abc"),
    "families a list": lambda m: m.__setitem__("families", [FAMILY]),
    "robot 'x'": lambda m: m.__setitem__("robot", "x"),
    "no versions": lambda m: m.pop("versions"),
}


@pytest.mark.parametrize("edit", list(EDITS))
def test_a_hand_edited_metadata_gives_one_error_line(dataset, tmp_path, edit):
    d = copy_of(dataset, tmp_path / "edited")
    edit_metadata(d, EDITS[edit])
    assert "metadata.json" in assert_one_line_error(run_cli("data", "info", str(d)))
    assert_one_line_error(run_cli("train", "--data", str(d), "--out", str(tmp_path / "m"), "--quiet"))
    rerun = ["data", "generate", "--family", FAMILY, "--n-tasks", str(N_TASKS), "--starts", "1", "--out", str(d)]
    assert_one_line_error(run_cli(*rerun, "--backend", "serial", "--chunk-size", "1", "--quiet"))


# -- 5. smaller issues -----------------------------------------------------------------------------------------
def test_a_rerun_removes_the_temporary_files_a_killed_run_left(dataset, tmp_path):
    d = copy_of(dataset, tmp_path / "killed")
    left = [d / f".{FAMILY}.k2j4h5g6.npz", d / ".metadata.a1b2c3d4.json"]  # atomic_path's names, as after kill -9
    for p in left:
        p.write_bytes(b"half a file")
    (d / "notes.txt").write_text("not mol-env's: kept")
    summary = tiny_dataset(d)
    assert summary.already_complete and not any(p.exists() for p in left)
    assert (d / "notes.txt").read_text() == "not mol-env's: kept"


def test_a_huge_generate_is_refused_before_any_work_with_its_estimate(tmp_path):
    args = ["data", "generate", "--n-tasks", "1000000000", "--out", str(tmp_path / "huge"), "--backend", "serial"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run(
        [sys.executable, "-m", "eval.cli", *args], cwd=ROOT, env=env, capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ")
    assert "estimate: 24000000000 solves" in lines[0] and "free" in lines[0]


def test_generate_prints_its_estimate_before_solving(tmp_path):
    res = run_cli(*GENERATE, "--out", str(tmp_path / "d"))
    assert res.returncode == 0, res.stderr
    first = res.stderr.strip().splitlines()[0]
    assert first.startswith("estimate: 1 solves, about") and "on disk" in first
    assert "solve_many" in res.stderr  # the progress bar
