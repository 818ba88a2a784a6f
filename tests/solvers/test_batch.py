"""The parallel runner: same results whatever the workers or backend, resume after kill -9, typed refusals."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from solvers import Solution, canonical_task, canonical_task_names
from solvers.batch import SolveJob, random_start_jobs, solve_chunk, solve_many
from solvers.batch.store import ChunkStore
from solvers.errors import (
    BatchError,
    BatchMismatchError,
    CorruptChunkError,
    InvalidJobError,
    InvalidTaskError,
    MolEnvError,
    WorkerCrashError,
)

ROOT = Path(__file__).resolve().parents[2]
TASKS = [canonical_task(n) for n in canonical_task_names()]


def _jobs(trials: int = 2, first_seed: int = 0) -> list[SolveJob]:
    return random_start_jobs(TASKS, trials=trials, variant="II", first_seed=first_seed)


def _key(r: dict) -> tuple:
    return (r["id"], r["status"], r["success"], r["objective"], r["iterations"], json.dumps(r["joints"]))


@pytest.fixture(scope="module")
def reference() -> list[dict]:
    """12 jobs (6 tasks × 2 seeds) solved in this process, chunks of 3."""
    return solve_many(_jobs(), backend="serial", chunk_size=3, progress=False)


def test_reference_is_a_real_run(reference):
    assert [r["id"] for r in reference] == [j.id for j in _jobs()]
    assert all(r["success"] for r in reference)
    assert all(r["ipopt_time_s"] is not None and r["ipopt_time_s"] > 0 for r in reference)
    assert len({r["objective"] for r in reference}) > 1  # different tasks, different optima
    assert set(reference[0]["joints"]) == {"rleg", "lleg", "rarm", "larm"}
    assert "x" not in reference[0] and "lam_g" not in reference[0]


@pytest.mark.parametrize("workers", [1, 2])
def test_results_do_not_depend_on_workers(reference, workers):
    results = solve_many(_jobs(), workers=workers, backend="process", chunk_size=5, progress=False)
    assert [_key(r) for r in results] == [_key(r) for r in reference]


def test_resume_after_kill_9_loses_and_duplicates_nothing(reference, tmp_path):
    out = tmp_path / "run"
    # the child slows its own writes (on_chunk sleeps) so that the kill lands mid-run
    script = (
        f"import sys, time; sys.path.insert(0, {str(ROOT)!r})\n"
        "from tests.solvers.test_batch import _jobs\n"
        "from solvers.batch import solve_many\n"
        "if __name__ == '__main__':\n"
        f"    solve_many(_jobs(), workers=2, chunk_size=2, out_dir={str(out)!r}, progress=False,\n"
        "               on_chunk=lambda k, r: time.sleep(0.4))\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", script], start_new_session=True, cwd=ROOT)
    deadline = time.monotonic() + 60
    while not list(out.glob("chunk-*.json")) and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGKILL)  # the child and its workers (its own session)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL
    before = sorted(p.name for p in out.glob("chunk-*.json"))
    assert 1 <= len(before) < 6, before  # killed mid-run: 6 chunks of 2 in all

    resumed: list[int] = []
    results = solve_many(
        _jobs(), backend="serial", chunk_size=2, out_dir=out, progress=False, on_chunk=lambda k, r: resumed.append(k)
    )
    assert len(resumed) == 6 - len(before)  # only the unfinished chunks are solved again
    assert [_key(r) for r in results] == [_key(r) for r in reference]
    on_disk = [r for p in sorted(out.glob("chunk-*.json")) for r in json.loads(p.read_text())["results"]]
    assert [r["id"] for r in on_disk] == [j.id for j in _jobs()]  # every job exactly once
    assert not list(out.glob(".chunk-*"))  # no temporary file left


def test_workers_end_when_their_parent_is_killed(tmp_path):
    """SIGKILL of the parent alone (not its process group): the pool's workers notice and exit, instead of
    solving on as orphans."""
    pids = tmp_path / "workers.txt"
    script = (
        f"import os, sys, time; sys.path.insert(0, {str(ROOT)!r})\n"
        "from tests.solvers.test_batch import _jobs\n"
        "from solvers.batch import solve_many\n"
        "def note(k, r):\n"
        "    import multiprocessing as mp\n"
        f"    open({str(pids)!r}, 'w').write(' '.join(str(c.pid) for c in mp.active_children()))\n"
        "    time.sleep(60)\n"
        "if __name__ == '__main__':\n"
        "    solve_many(_jobs(), workers=2, chunk_size=1, progress=False, on_chunk=note)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", script], cwd=ROOT)
    deadline = time.monotonic() + 60
    while not (pids.exists() and pids.read_text().strip()) and time.monotonic() < deadline:
        time.sleep(0.05)
    workers = [int(p) for p in pids.read_text().split()]
    assert workers, "the child never reported its workers"
    proc.kill()
    proc.wait()

    def alive(pid: int) -> bool:
        try:
            with open(f"/proc/{pid}/stat") as f:
                return f.read().split()[2] != "Z"
        except FileNotFoundError:
            return False

    deadline = time.monotonic() + 10
    while any(alive(p) for p in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(alive(p) for p in workers), "orphaned workers are still running"


def test_rerun_skips_finished_and_refuses_another_job_list(tmp_path):
    jobs = _jobs(trials=1)
    first = solve_many(jobs, backend="serial", chunk_size=4, out_dir=tmp_path, progress=False)
    calls: list[int] = []
    again = solve_many(
        jobs, backend="serial", chunk_size=4, out_dir=tmp_path, progress=False, on_chunk=lambda k, r: calls.append(k)
    )
    assert calls == [] and again == first
    with pytest.raises(BatchMismatchError, match="jobs_sha256"):
        solve_many(_jobs(trials=1, first_seed=7), backend="serial", chunk_size=4, out_dir=tmp_path, progress=False)
    with pytest.raises(BatchMismatchError, match="n_jobs"):
        solve_many(jobs[:-1], backend="serial", chunk_size=4, out_dir=tmp_path, progress=False)
    with pytest.raises(BatchMismatchError, match="chunk_size"):
        solve_many(jobs, backend="serial", chunk_size=3, out_dir=tmp_path, progress=False)
    with pytest.raises(BatchMismatchError, match="keep"):
        solve_many(jobs, backend="serial", chunk_size=4, out_dir=tmp_path, keep=["x"], progress=False)
    assert issubclass(BatchMismatchError, MolEnvError)


def test_a_folder_in_use_is_refused(tmp_path):
    jobs = _jobs(trials=1)
    store = ChunkStore(tmp_path, [j.to_dict() for j in jobs], 4, [])
    with store.locked(), pytest.raises(BatchError, match="another run"):
        solve_many(jobs, backend="serial", chunk_size=4, out_dir=tmp_path, progress=False)
    assert not (tmp_path / "manifest.json").exists()


def test_chunk_files_without_manifest_are_refused(tmp_path):
    (tmp_path / "chunk-00000.json").write_text("{}")
    with pytest.raises(BatchMismatchError, match="no manifest"):
        solve_many(_jobs(trials=1), backend="serial", out_dir=tmp_path, progress=False)


def test_corrupt_chunk_is_redone_or_refused(tmp_path):
    jobs = _jobs(trials=1)
    first = solve_many(jobs, backend="serial", chunk_size=2, out_dir=tmp_path, progress=False)
    chunk1 = tmp_path / "chunk-00001.json"
    text = chunk1.read_text()
    chunk1.write_text(text[: len(text) // 2])  # truncated
    with pytest.raises(CorruptChunkError, match="chunk-00001"):
        solve_many(jobs, backend="serial", chunk_size=2, out_dir=tmp_path, progress=False, on_corrupt="raise")
    calls: list[int] = []
    with pytest.warns(UserWarning, match="solved again"):
        again = solve_many(
            jobs,
            backend="serial",
            chunk_size=2,
            out_dir=tmp_path,
            progress=False,
            on_chunk=lambda k, r: calls.append(k),
        )
    assert calls == [1] and [_key(r) for r in again] == [_key(r) for r in first]
    assert (tmp_path / "chunk-00001.json.corrupt").read_text() == text[: len(text) // 2]
    # valid JSON with the wrong jobs' results (chunk 0's results in chunk 2's file) is caught too
    data = json.loads((tmp_path / "chunk-00002.json").read_text())
    data["results"] = json.loads((tmp_path / "chunk-00000.json").read_text())["results"]
    (tmp_path / "chunk-00002.json").write_text(json.dumps(data))
    with pytest.raises(CorruptChunkError, match=r"chunk-00002.*not of its jobs"):
        solve_many(jobs, backend="serial", chunk_size=2, out_dir=tmp_path, progress=False, on_corrupt="raise")


def test_bad_jobs_are_refused_before_any_work(tmp_path):
    good = _jobs(trials=1)
    cases = [
        ([*good, SolveJob.make("bad", TASKS[0], "II", init=[0.0] * 7)], InvalidJobError, "init must hold"),
        ([*good, good[0]], InvalidJobError, "duplicate id"),
        ([SolveJob.make("x", TASKS[0], "II", seed=None)], InvalidJobError, "int seed"),
        ([SolveJob.make("x", TASKS[0], "IV", seed=0)], InvalidJobError, "variant"),
        ([SolveJob.make("x", TASKS[0], "II", seed=0, weights={"torque": 1, "tork": 2})], InvalidJobError, "weights"),
        ([SolveJob("x", {"limbs": {"rleg": {}}}, seed=0)], InvalidTaskError, "mode"),
        ([SolveJob.make("x", TASKS[0], seed=0, ipopt_options={"max_itr": 3})], InvalidJobError, "No such IPOPT option"),
        ([SolveJob.make("x", TASKS[0], seed=0, ipopt_options={"tol": "small"})], InvalidJobError, "type mismatch"),
    ]
    for jobs, error, match in cases:
        out = tmp_path / "never"
        with pytest.raises(error, match=match):
            solve_many(jobs, backend="serial", out_dir=out, progress=False)
        assert not out.exists()  # refused before the folder or any solve
    with pytest.raises(InvalidJobError, match="init must hold") as info:
        solve_many([*good, SolveJob.make("bad", TASKS[0], "II", init=[0.0] * 7)], progress=False)
    assert info.value.job_id == "bad"


def test_solver_failure_is_a_result_and_kept_fields(reference):
    task = canonical_task("stairs_walls")
    jobs = [
        SolveJob.make("short", task, "II", seed=0, ipopt_options={"max_iter": 3}),
        SolveJob.make("full", task, "II", seed=0),
    ]
    short, full = solve_many(jobs, backend="serial", keep=["x", "multipliers", "solution"], progress=False)
    assert short["success"] is False and short["status"] == "Maximum_Iterations_Exceeded"
    assert short["iterations"] == 3
    assert (
        full["success"] is True
        and full["objective"] == next(r for r in reference if r["id"] == "stairs_walls/II/0")["objective"]
    )
    assert len(full["x"]) == len(full["lam_x"]) and len(full["lam_g"]) > 0
    assert Solution.from_dict(full["solution"]).objective == full["objective"]  # the whole solution, valid JSON
    # a kept x is a valid init: solving from the optimum stays there, in a few iterations
    (again,) = solve_many([SolveJob.make("again", task, "II", init=full["x"])], backend="serial", progress=False)
    assert again["success"] and again["iterations"] < full["iterations"]
    assert again["objective"] == pytest.approx(full["objective"], abs=1e-7)


def test_unexpected_worker_exception_is_reported_with_its_chunk():
    from solvers.batch.runner import _run_process

    chunks = [[{"id": "broken"}]]  # not a job: only reachable past check_jobs, i.e. a bug in a worker
    with pytest.raises(WorkerCrashError, match=r"chunk 0.*'broken'.*InvalidJobError"):
        _run_process(chunks, [0], [], 1, lambda k, r: None)
    with pytest.raises(InvalidJobError, match="a job needs 'id' and 'task'"):
        solve_chunk(chunks[0], [])


def test_a_dead_worker_is_reported_and_the_run_resumes(reference, tmp_path):
    import multiprocessing as mp

    def kill_workers(k: int, results: list) -> None:  # after the first chunk: SIGKILL this run's pool workers
        for child in mp.active_children():
            os.kill(child.pid, signal.SIGKILL)

    with pytest.raises(WorkerCrashError, match="a worker process died"):
        solve_many(_jobs(), workers=2, chunk_size=1, out_dir=tmp_path, progress=False, on_chunk=kill_workers)
    saved = sorted(p.name for p in tmp_path.glob("chunk-*.json"))
    assert 1 <= len(saved) < 12
    results = solve_many(_jobs(), backend="serial", chunk_size=1, out_dir=tmp_path, progress=False)
    assert [_key(r) for r in results] == [_key(r) for r in reference]


def test_ray_gives_the_same_results_as_process(reference):
    ray = pytest.importorskip("ray", reason='Ray is optional: pip install "mol_env[ray]"')
    # an existing Ray is used as it is (here a local one; on a cluster, ray.init(address=...) before the call)
    ray.init(num_cpus=2, include_dashboard=False, runtime_env={"env_vars": {"PYTHONPATH": str(ROOT)}})
    try:
        two = solve_many(_jobs(), workers=2, backend="ray", chunk_size=5, progress=False)
        cluster = solve_many(_jobs(), workers=None, backend="ray", chunk_size=3, progress=False)  # all its CPUs
        assert ray.is_initialized()  # not shut down: it was not started by solve_many
    finally:
        ray.shutdown()
    assert [_key(r) for r in two] == [_key(r) for r in reference]
    assert [_key(r) for r in cluster] == [_key(r) for r in reference]


def test_joint_model_jobs() -> None:
    """A job names its formulation; the joint model solves the same task to the same best objective."""
    task = canonical_task("quadruped_sym")
    jobs = [SolveJob.make(f"{m}/{s}", task, "II", s, model=m) for m in ("vector", "joint") for s in (0, 1)]
    results = {r["id"]: r for r in solve_many(jobs, backend="serial", chunk_size=2, progress=False, keep=["solution"])}
    assert all(r["success"] for r in results.values())
    assert Solution.from_dict(results["joint/0"]["solution"]).model == "joint"
    best = {m: min(results[f"{m}/{s}"]["objective"] for s in (0, 1)) for m in ("vector", "joint")}
    assert best["joint"] == pytest.approx(best["vector"], abs=1e-5)
    with pytest.raises(InvalidJobError, match="model"):
        solve_many([SolveJob.make("x", task, "II", 0, model="quaternion")], backend="serial", progress=False)
    with pytest.raises(InvalidJobError, match=r"init must hold .*\(64 numbers\), got 78"):  # the vector model's size
        solve_many([SolveJob.make("y", task, "II", init=[0.0] * 78, model="joint")], backend="serial", progress=False)


def test_joint_model_init_vectors() -> None:
    """An init of the joint model is a vector of its NLP (64 numbers here, both stages); it solves from there."""
    task = canonical_task("quadruped_sym")
    job = SolveJob.make("j", task, "III", 0, model="joint")
    first = solve_many([job], backend="serial", progress=False, keep=["x"])
    x = first[0]["x"]
    assert len(x) == 64 and first[0]["success"]
    again = solve_many(
        [SolveJob.make("j0", task, "III", init=x, model="joint"), SolveJob.make("v0", task, "II", 0)],
        backend="serial",
        progress=False,
    )
    assert again[0]["success"] and again[0]["start"] == "cold"
    assert again[0]["objective"] == pytest.approx(first[0]["objective"], abs=1e-6)
    with pytest.raises(InvalidJobError, match=r"\(64 numbers\), got 63"):
        solve_many([SolveJob.make("j1", task, "I", init=x[:-1], model="joint")], backend="serial", progress=False)
