"""The dataset generator and loader (issue 10, deliver 1): tiny runs, determinism, resume after kill -9, typed
refusals of corrupt or mismatched datasets, and the CLI's one-line errors."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from mol_env.encoding import encode_task
from solvers import Task
from solvers.errors import BatchMismatchError, MolEnvError
from solvers.robots.model import LIMB_NAMES
from solvers.tasks.sampling import TaskSampler, family_names
from tests.eval.cli_run import assert_one_line_error, run_cli
from training.dataset import family_arrays, generate_dataset, load_dataset, start_seed
from training.dataset_store import METADATA_FILE, file_sha256, read_shard, write_shard
from training.errors import CorruptDatasetError, DatasetError, DatasetMismatchError

ROOT = Path(__file__).resolve().parents[2]
FAMILIES = ["standing", "single_support"]
N, K = 3, 2
TIMING = ("start_ipopt_time_s", "start_solve_time_s")


def _generate(out: Path, **kw) -> object:
    args = {"families": FAMILIES, "n_tasks": N, "starts": K, "backend": "serial", "chunk_size": 1, "progress": False}
    return generate_dataset(out, **(args | kw))


def _same_arrays(a, b, families=FAMILIES) -> None:
    for f in families:
        assert set(a[f].arrays) == set(b[f].arrays)
        for key, v in a[f].arrays.items():
            if key not in TIMING:
                np.testing.assert_array_equal(v, b[f][key], err_msg=f"{f}.{key}")


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("data") / "ref"
    _generate(out)
    return out


def test_tiny_dataset_holds_the_best_start_of_each_task(reference):
    data = load_dataset(reference)
    meta = data.metadata
    assert meta["schema"] == "mol_env.dataset/1" and meta["config"]["variant"] == "III"
    assert meta["counts"] == {"n_tasks": N * 2, "n_success": N * 2, "n_solves": N * K * 2}
    assert meta["solver"]["ipopt_options"]["max_iter"] == 250 and meta["encoding"]["version"] == 1
    assert sorted(meta["versions"]) == ["casadi", "mol_env", "numpy", "python"]
    assert not (reference / "runs").exists() and meta["runs"]["bytes"] > 0  # deleted after the shards
    for f in FAMILIES:
        d, entry = data[f], meta["families"][f]
        assert len(d) == N and entry["sha256"] == file_sha256(reference / f"{f}.npz")
        nx, ng = entry["sizes"]["n_variables"], entry["sizes"]["n_constraints"]
        assert d["x"].shape == (N, nx) and d["lam_g"].shape == (N, ng) and d["lam_x"].shape == (N, nx)
        assert d["encoding"].dtype == np.float32 and d["joints"].shape == (N, 4, 3, 3)
        assert d["success"].all() and np.isfinite(d["x"]).all() and (d["status"] == "Solve_Succeeded").all()
        ok = np.where(d["start_success"], d["start_objective"], np.inf)
        np.testing.assert_array_equal(d["objective"], ok.min(axis=1))  # the best successful start
        np.testing.assert_array_equal(d["best_seed"], d["start_seed"][np.arange(N), d["best_start"]])
        assert ((d["at_best"] > 0) & (d["at_best"] <= 1)).all()
        fi = family_names().index(f)
        assert d["start_seed"].tolist() == [[start_seed(0, fi, i, k) for k in range(K)] for i in range(N)]
        for i, task in enumerate(d.tasks()):
            drawn = TaskSampler(f).sample(np.random.default_rng([0, fi, i]))  # task i, whatever n_tasks
            assert task.to_dict() == Task.from_dict(drawn.to_dict()).to_dict()
            np.testing.assert_array_equal(d["encoding"][i], encode_task(task))
        for i, task in enumerate(d.tasks()):  # every contact limb's end point is on its target [m]
            for limb in task.contacts():
                np.testing.assert_allclose(d["joints"][i, LIMB_NAMES.index(limb), 2], task.limbs[limb].point, atol=1e-4)
    all_seeds = np.concatenate([data[f]["start_seed"].ravel() for f in FAMILIES])
    assert len(set(all_seeds.tolist())) == all_seeds.size


def test_same_seed_gives_the_same_arrays_with_any_worker_count(reference, tmp_path):
    ref = load_dataset(reference)
    _generate(tmp_path / "workers2", backend="process", workers=2)
    _same_arrays(ref, load_dataset(tmp_path / "workers2"))
    _generate(tmp_path / "fewer", families=["single_support"], n_tasks=2, chunk_size=2)  # task i ⊥ n_tasks, chunks
    fewer = load_dataset(tmp_path / "fewer")["single_support"]
    for key, v in fewer.arrays.items():
        if key not in TIMING:
            np.testing.assert_array_equal(v, ref["single_support"][key][:2], err_msg=key)
    other = _generate(tmp_path / "seed1", families=["single_support"], n_tasks=1, seed=1)
    assert other.families["single_support"]["n_tasks"] == 1
    assert not np.array_equal(load_dataset(tmp_path / "seed1")["single_support"]["encoding"], fewer["encoding"][:1])


def test_resume_after_kill_9_loses_and_duplicates_nothing(reference, tmp_path):
    out = tmp_path / "killed"
    args = ["data", "generate", "--family", ",".join(FAMILIES), "--n-tasks", str(N), "--starts", str(K), "--out",
            str(out), "--chunk-size", "1", "--keep-runs", "--quiet", "--workers", "1"]  # fmt: skip
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "eval.cli", *args], cwd=ROOT, env=env, start_new_session=True)
    deadline = time.monotonic() + 60
    while not list(out.glob("runs/chunk-*.json")) and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.005)
    os.killpg(proc.pid, signal.SIGKILL)  # the CLI and its worker (its own session)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL
    before = len(list(out.glob("runs/chunk-*.json")))
    assert 1 <= before < 6 and not (out / METADATA_FILE).exists(), before  # killed mid-run: 6 chunks in all

    res = run_cli(*args, "--json", str(tmp_path / "summary.json"))  # the same command resumes
    assert res.returncode == 0, res.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["chunks_solved"] == 6 - before and summary["chunks_total"] == 6
    on_disk = [r["id"] for p in sorted(out.glob("runs/chunk-*.json")) for r in json.loads(p.read_text())["results"]]
    assert on_disk == [f"{f}/{i}/{k}" for f in FAMILIES for i in range(N) for k in range(K)]  # each exactly once
    _same_arrays(load_dataset(reference), load_dataset(out))
    again = run_cli(*args)  # a finished dataset: nothing is solved again
    assert again.returncode == 0 and "already complete" in again.stdout


def test_another_command_into_the_same_folder_is_refused(reference, tmp_path):
    with pytest.raises(DatasetMismatchError, match=r"holds another finished dataset \(seed: folder 0, now 1\)"):
        _generate(reference, seed=1)
    out = tmp_path / "unfinished"
    _generate(out, families=["standing"], n_tasks=1, starts=1, keep_runs=True)
    (out / METADATA_FILE).unlink()  # as if killed after the last chunk
    with pytest.raises(BatchMismatchError, match="unfinished generation of another command"):
        _generate(out, families=["standing"], n_tasks=2, starts=1)
    resumed = _generate(out, families=["standing"], n_tasks=1, starts=1)
    assert resumed.chunks_solved == 0 and not resumed.already_complete and not (out / "runs").exists()
    assert _generate(out, families=["standing"], n_tasks=1, starts=1).already_complete


def _copy(reference: Path, tmp_path: Path) -> Path:
    return Path(shutil.copytree(reference, tmp_path / "copy"))


@pytest.mark.parametrize(
    ("damage", "message"),
    [
        ("flip", "standing.npz is corrupt or truncated"),
        ("truncate", "standing.npz is corrupt or truncated"),
        ("delete", "standing.npz is missing"),
        ("metadata", "cannot be read as JSON"),
        ("no_metadata", "generation did not finish"),
    ],
)
def test_corrupt_dataset_is_refused(reference, tmp_path, damage, message):
    d = _copy(reference, tmp_path)
    shard = d / "standing.npz"
    raw = bytearray(shard.read_bytes())
    if damage == "flip":
        raw[len(raw) // 2] ^= 0xFF
        shard.write_bytes(bytes(raw))
    elif damage == "truncate":
        shard.write_bytes(bytes(raw[: len(raw) // 3]))
    elif damage == "delete":
        shard.unlink()
    elif damage == "metadata":
        (d / METADATA_FILE).write_text('{"schema": ')
    else:
        (d / METADATA_FILE).unlink()
    with pytest.raises(CorruptDatasetError, match=message) as err:
        load_dataset(d)
    assert "mol-env data generate" in str(err.value) and isinstance(err.value, MolEnvError)
    assert "mol_env.dataset" in str(load_dataset(reference).metadata["schema"])  # the original is untouched


def _edit_metadata(d: Path, change) -> None:
    meta = json.loads((d / METADATA_FILE).read_text())
    change(meta)
    (d / METADATA_FILE).write_text(json.dumps(meta))


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda m: m["encoding"].__setitem__("version", 0), "task encoding version 0"),
        (lambda m: m["robot"].__setitem__("fingerprint", "0" * 64), "the robot model changed"),
        (lambda m: m.__setitem__("schema", "mol_env.dataset/0"), "schema 'mol_env.dataset/0'"),
        (lambda m: m["families"]["standing"]["layout"]["variables"].pop("b"), "NLP layout"),
        (lambda m: m["families"]["standing"].__setitem__("n_tasks", 4), r"array 'task_index' is \(3,\)"),
    ],
)
def test_mismatched_metadata_is_refused(reference, tmp_path, change, message):
    d = _copy(reference, tmp_path)
    _edit_metadata(d, change)
    with pytest.raises(DatasetMismatchError, match=message) as err:
        load_dataset(d)
    assert "regenerate" in str(err.value)


def test_a_shard_of_the_wrong_shape_is_refused_even_with_its_checksum(reference, tmp_path):
    d = _copy(reference, tmp_path)
    with np.load(d / "standing.npz", allow_pickle=False) as npz:
        arrays = {k: npz[k] for k in npz.files}
    arrays["x"] = arrays["x"][:, :-1]
    digest = write_shard(d / "standing.npz", arrays)
    _edit_metadata(d, lambda m: m["families"]["standing"].__setitem__("sha256", digest))
    with pytest.raises(DatasetMismatchError, match=r"array 'x' is \(3, 95\) float64, .* needs \(3, 96\)"):
        load_dataset(d)
    with pytest.raises(DatasetError, match="no family 'pick_object'"):
        read_shard(d, "pick_object", json.loads((d / METADATA_FILE).read_text()), {})


def test_tasks_no_start_solved_are_kept_as_nan_rows(reference):
    task = TaskSampler("standing").sample(np.random.default_rng(0))
    failed = {"seed": 7, "success": False, "status": "Maximum_Iterations_Exceeded", "objective": 0.3,
              "iterations": 250, "ipopt_time_s": 0.2, "solve_time_s": 0.2}  # fmt: skip
    error = {"seed": 8, "success": False, "status": "error: InvalidTaskError"}  # solve_job's error record
    sizes = load_dataset(reference).metadata["families"]["standing"]["sizes"]
    a = family_arrays([task], [failed, error], 2, sizes)
    assert not a["success"][0] and a["status"][0] == "Maximum_Iterations_Exceeded"
    assert np.isnan(a["x"]).all() and np.isnan(a["joints"]).all() and np.isnan(a["objective"][0])
    assert a["best_seed"][0] == -1 and a["start_iterations"].tolist() == [[250, 0]]
    assert np.isnan(a["start_objective"][0, 1])
    from training.dataset_store import FamilyData

    fam = FamilyData("standing", a)
    assert len(fam) == 1 and len(fam.successful()) == 0 and fam.stats()["success_rate"] == 0.0
    with pytest.raises(DatasetError, match="Python objects"):
        write_shard(Path("/nonexistent/x.npz"), {"task_json": np.array([{}], dtype=object)})


def test_data_info_prints_the_per_family_stats(reference, tmp_path):
    res = run_cli("data", "info", str(reference), "--json", str(tmp_path / "info.json"))
    assert res.returncode == 0, res.stderr
    assert "all shards verified" in res.stdout and "single_support" in res.stdout
    info = json.loads((tmp_path / "info.json").read_text())
    assert info["families"]["standing"]["n_tasks"] == N and info["counts"]["n_success"] == 2 * N


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--family", "moonwalk"), "unknown family 'moonwalk'"),
        (("--n-tasks", "0"), "--n-tasks must be >= 1, got 0"),
        (("--starts", "0"), "--starts must be >= 1"),
        (("--seed", "-1"), "--seed must be >= 0"),
        (("--backend", "mpi"), "--backend must be process, serial or ray, got 'mpi'"),
        (("--ranges", "huge"), "--ranges must be default, wide or held_out"),
        (("--workers", "0"), "--workers must be >= 1"),
        (("--out", "{d}/afile"), "--out {d}/afile is a file; give a folder"),
        (("--json", "{d}"), "--json {d} is a folder"),
    ],
)
def test_generate_bad_input_exits_2_before_any_work(tmp_path, args, message):
    (tmp_path / "afile").write_text("x")
    full = ["data", "generate", "--out", str(tmp_path / "new"), *(a.format(d=tmp_path) for a in args)]
    assert message.format(d=tmp_path) in assert_one_line_error(run_cli(*full))
    assert not (tmp_path / "new").exists()


def test_info_bad_input_exits_2(reference, tmp_path):
    assert "is not a folder" in assert_one_line_error(run_cli("data", "info", str(tmp_path / "none")))
    d = _copy(reference, tmp_path)
    (d / "single_support.npz").write_bytes(b"PK\x03\x04")
    line = assert_one_line_error(run_cli("data", "info", str(d)))
    assert "single_support.npz is corrupt or truncated" in line and "mol-env data generate" in line
