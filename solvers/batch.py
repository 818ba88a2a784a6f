"""Many posture solves in parallel: a process pool on one machine, or Ray tasks on a cluster.

    jobs = random_start_jobs([canonical_task(n) for n in canonical_task_names()], trials=200, variant="II")
    results = solve_many(jobs, workers=2, out_dir="out/run1")   # a rerun of this line resumes the run

A job (`SolveJob`) is a small JSON-able description: id, task (`Task.to_dict()`), variant, seed, optional flat
init, weights, friction model and IPOPT options. A result is a JSON-able dict (see `result_record`). Every
worker builds its own `PostureProblem`s, once per (task structure, variant, weights, friction, options), so
nothing CasADi is pickled. Seeds come from the jobs, so results do not depend on the worker count, the chunk
size or the backend. A solver failure is a result with "success": false, never an exception.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any, Literal

import numpy as np

from solvers.batch_store import ChunkStore, OnCorrupt
from solvers.errors import InvalidJobError, MolEnvError, WorkerCrashError

Backend = Literal["process", "serial", "ray"]
KEEP_FIELDS = ("x", "multipliers", "solution")
THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
DEFAULT_CHUNK_SIZE = 16


@dataclass(frozen=True)
class SolveJob:
    """One solve. JSON-able (`to_dict` / `from_dict`) and picklable; it holds no CasADi object.

    Attributes:
        id: unique within a job list (str or int); results carry it.
        task: the task as `Task.to_dict()` (SI units, world frame).
        variant: "I", "II" or "III".
        seed: seed of the random start; required (an int) when `init` is None, so that the run is reproducible.
        init: a flat normalised solver vector of a stage's layout (see `PostureProblem.solve`), or None for a
            random start.
        weights: `ObjectiveWeights` fields (eq. 8), or None for the defaults.
        friction: "inscribed" or "paper".
        torque_limits: bound the joint torques by the robot's limits.
        ipopt_options: overrides of `solvers.problem.DEFAULT_IPOPT` (e.g. {"max_iter": 50}).
        robot: the robot model's name; only "coman" exists.
    """

    id: str | int
    task: dict[str, Any]
    variant: str = "II"
    seed: int | None = None
    init: list[float] | None = None
    weights: dict[str, Any] | None = None
    friction: str = "inscribed"
    torque_limits: bool = False
    ipopt_options: dict[str, Any] | None = None
    robot: str = "coman"

    @classmethod
    def make(cls, id: str | int, task: Any, variant: str = "II", seed: int | None = None, **kwargs: Any) -> SolveJob:
        """A job from a `Task` (or its dict), an optional `ObjectiveWeights` and an optional init array."""
        if hasattr(task, "to_dict"):
            task = task.to_dict()
        if hasattr(kwargs.get("weights"), "to_dict"):
            kwargs["weights"] = kwargs["weights"].to_dict()
        if kwargs.get("init") is not None:
            kwargs["init"] = [float(v) for v in np.asarray(kwargs["init"], dtype=float).reshape(-1)]
        return cls(id=id, task=task, variant=variant, seed=seed, **kwargs)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> SolveJob:
        unknown = set(data) - set(cls.__dataclass_fields__)
        if unknown or "id" not in data or "task" not in data:
            raise InvalidJobError(
                f"a job needs 'id' and 'task' and no keys but {list(cls.__dataclass_fields__)}; got {sorted(data)}",
                data.get("id"),
            )
        return cls(**data)

    def problem_key(self) -> str:
        """What a built problem depends on: equal keys share one `PostureProblem` in a worker."""
        from solvers.tasks import Task

        structure = Task.from_dict(self.task).structure
        parts = [
            self.robot,
            structure,
            self.variant,
            self.weights,
            self.friction,
            self.torque_limits,
            self.ipopt_options,
        ]
        return json.dumps(parts, sort_keys=True)


def random_start_jobs(
    tasks: Sequence[Any], trials: int, variant: str = "II", first_seed: int = 0, **kwargs: Any
) -> list[SolveJob]:
    """`trials` random-start jobs per task, seeds first_seed … first_seed + trials − 1, ids "task/variant/seed"."""
    return [
        SolveJob.make(f"{task.name}/{variant}/{seed}", task, variant, seed, **kwargs)
        for task in tasks
        for seed in range(first_seed, first_seed + trials)
    ]


# -- the worker side (runs in each worker process) ---------------------------------------------------------
_PROBLEMS: dict[str, Any] = {}  # problem_key -> PostureProblem, one cache per worker process


def _problem(job: SolveJob) -> Any:
    from solvers import PostureProblem, Task, coman

    key = job.problem_key()
    if key not in _PROBLEMS:
        _PROBLEMS[key] = PostureProblem(
            coman(),
            Task.from_dict(job.task),
            job.variant,  # type: ignore[arg-type]
            weights=None if job.weights is None else _weights(job.weights),
            friction=job.friction,  # type: ignore[arg-type]
            torque_limits=job.torque_limits,
            ipopt_options=job.ipopt_options,
        )
    return _PROBLEMS[key]


def _weights(d: Mapping[str, Any]) -> Any:
    from solvers import ObjectiveWeights

    d = dict(d)
    if "alpha" in d:
        d["alpha"] = tuple(d["alpha"])
    return ObjectiveWeights(**d)


def _finite(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def result_record(job: SolveJob, sol: Any, keep: Sequence[str] = ()) -> dict[str, Any]:
    """The JSON-able result of `job` solved as `sol` (a `Solution`).

    Always: id, task (name), variant, seed, status, success, objective (normalised, eq. 8; None when not
    finite), iterations, solve_time_s (wall time in the solver calls [s]), ipopt_time_s (IPOPT's own wall time
    summed over stages [s], None when IPOPT did not report it), max_residual (normalised), start, and the SI
    posture: base [m], torso_frame (rows e1, e2, e3) and joints {limb: [root, middle, end] [m]}.
    With `keep`: "x" (the final stage's normalised solver vector), "multipliers" ("lam_g", "lam_x"),
    "solution" (`Solution.to_dict()`).
    """
    ipopt = [s["ipopt_time_s"] for s in sol.stages if "ipopt_time_s" in s]
    rec: dict[str, Any] = {
        "id": job.id,
        "task": sol.task,
        "variant": job.variant,
        "seed": job.seed,
        "status": sol.status,
        "success": bool(sol.success),
        "objective": _finite(sol.objective),
        "iterations": int(sol.iterations),
        "solve_time_s": float(sol.solve_time_s),
        "ipopt_time_s": _finite(sum(ipopt)) if ipopt else None,
        "max_residual": _finite(sol.max_residual),
        "start": sol.start,
        "base": sol.base.tolist(),
        "torso_frame": sol.torso_frame.tolist(),
        "joints": {n: limb.joints.tolist() for n, limb in sol.limbs.items()},
    }
    if "x" in keep:
        rec["x"] = None if sol.x is None else sol.x.tolist()
    if "multipliers" in keep:
        rec["lam_g"] = None if sol.lam_g is None else sol.lam_g.tolist()
        rec["lam_x"] = None if sol.lam_x is None else sol.lam_x.tolist()
    if "solution" in keep:
        rec["solution"] = json.loads(json.dumps(sol.to_dict(), default=_jsonable))
    return json.loads(json.dumps(rec, default=_jsonable))  # NaN in a vector becomes an error here, not in a file


def _jsonable(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"{type(o).__name__} is not JSON serialisable")


def solve_job(job: SolveJob, keep: Sequence[str] = ()) -> dict[str, Any]:
    """Solve one job in this process (with the per-process problem cache) and return its result record.

    A solver failure is a record with "success": false; a `MolEnvError` raised by the solve (which
    `check_jobs` should have caught before) is a record with status "error: ..." and the message in "error".
    """
    from solvers import Task

    try:
        task = Task.from_dict(job.task)
        init = "random" if job.init is None else np.asarray(job.init, dtype=float)
        sol = _problem(job).solve(task=task, init=init, seed=job.seed)
    except MolEnvError as e:
        return {"id": job.id, "task": job.task.get("name"), "variant": job.variant, "seed": job.seed,
                "status": f"error: {type(e).__name__}", "success": False, "error": str(e)}  # fmt: skip
    return result_record(job, sol, keep)


def solve_chunk(job_dicts: list[dict[str, Any]], keep: Sequence[str]) -> list[dict[str, Any]]:
    """Solve a chunk of jobs (given as dicts) in job order: the unit of work of every backend."""
    return [solve_job(SolveJob.from_dict(d), keep) for d in job_dicts]


# -- checks before any work ---------------------------------------------------------------------------------
def check_jobs(jobs: Sequence[SolveJob]) -> None:
    """Raise `InvalidJobError` (or the task's `InvalidTaskError`) for the first malformed job, before any solve:
    duplicate ids, a task that is not a valid task file, unknown variant/friction/robot, bad weights, a random
    start without an int seed, an init that is not finite or has the size of no stage of its problem."""
    from solvers import Task, build_posture_nlp, coman, validate_task

    robot = coman()
    seen: set[Any] = set()
    sizes: dict[str, list[int]] = {}
    for job in jobs:
        if not isinstance(job, SolveJob):
            raise InvalidJobError(f"jobs must be SolveJob objects, got {type(job).__name__}")
        jid = job.id

        def bad(msg: str, jid: Any = jid) -> InvalidJobError:
            return InvalidJobError(f"job {jid!r}: {msg}", jid)

        if not isinstance(jid, (str, int)) or isinstance(jid, bool):
            raise bad("id must be a str or an int")
        if jid in seen:
            raise bad("duplicate id; every job needs its own")
        seen.add(jid)
        if job.robot != "coman":
            raise bad(f"robot must be 'coman', got {job.robot!r}")
        if job.variant not in ("I", "II", "III"):
            raise bad(f"variant must be 'I', 'II' or 'III', got {job.variant!r}")
        if job.friction not in ("inscribed", "paper"):
            raise bad(f"friction must be 'inscribed' or 'paper', got {job.friction!r}")
        task = Task.from_dict(job.task)
        validate_task(task, robot)
        try:
            weights = None if job.weights is None else _weights(job.weights)
        except TypeError as e:
            raise bad(f"weights: {e}") from None
        if job.ipopt_options is not None and not isinstance(job.ipopt_options, dict):
            raise bad("ipopt_options must be a dict")
        try:
            json.dumps(job.to_dict(), allow_nan=False)
        except (TypeError, ValueError) as e:
            raise bad(f"is not JSON-able ({e})") from None
        if job.init is None:
            if not isinstance(job.seed, int) or isinstance(job.seed, bool):
                raise bad("a random start needs an int seed (results must be reproducible)")
            continue
        x0 = np.asarray(job.init, dtype=float).reshape(-1)
        key = job.problem_key()
        if key not in sizes:
            kw = {"weights": weights} if weights is not None else {}
            stages = {"I": [True], "II": [False], "III": [False, True]}[job.variant]
            sizes[key] = [
                build_posture_nlp(
                    robot, task, joint_limits=jl, friction=job.friction, torque_limits=job.torque_limits, **kw
                ).n_variables  # type: ignore[arg-type]
                for jl in stages
            ]
        if x0.size not in sizes[key] or not np.all(np.isfinite(x0)):
            raise bad(
                f"init must hold the finite variables of a stage ({' or '.join(map(str, sizes[key]))} numbers), "
                f"got {x0.size}"
            )


# -- the runner ----------------------------------------------------------------------------------------------
def solve_many(
    jobs: Sequence[SolveJob],
    *,
    workers: int | None = None,
    backend: Backend = "process",
    out_dir: str | os.PathLike[str] | None = None,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
    keep: Sequence[str] = (),
    progress: bool = True,
    on_corrupt: OnCorrupt = "redo",
    on_chunk: Callable[[int, list[dict[str, Any]]], None] | None = None,
) -> list[dict[str, Any]]:
    """Solve `jobs` in parallel; return one result record per job, in job order (see `result_record`).

    Args:
        jobs: the jobs, checked by `check_jobs` before any work (`InvalidJobError`, `InvalidTaskError`).
        workers: worker processes (default: all cores, `os.cpu_count()`). Each has OMP/OpenBLAS/MKL threads
            pinned to 1.
        backend: "process" (a spawn-context process pool of `workers` processes, also for workers=1),
            "serial" (this process, no pool: for debugging; the thread counts are this process's own) or "ray"
            (one Ray task per chunk; see the README, "Parallel runs"). All three give the same results.
        out_dir: a folder for the results, one JSON file per chunk written atomically, plus a manifest (see
            `solvers.batch_store`). A rerun with the same jobs, chunk_size and keep skips the finished chunks,
            also after `kill -9`; other jobs in the same folder raise `BatchMismatchError`.
        chunk_size: jobs per chunk: the unit of work sent to a worker and of resumption.
        keep: optional result fields among "x", "multipliers" (lam_g, lam_x) and "solution" (the whole
            `Solution.to_dict()`); the summary and the SI joints are always kept.
        progress: show a tqdm bar (solves done / total, rate, ETA) on stderr.
        on_corrupt: a chunk file that cannot be read or does not match its jobs is moved aside and solved
            again ("redo", with a warning) or raises `CorruptChunkError` ("raise").
        on_chunk: called in this process as on_chunk(chunk index, results) when a chunk finishes (after it is
            written), in completion order; not called for chunks found finished in `out_dir`.
    Raises:
        WorkerCrashError: a worker died or raised an unexpected exception; the chunks finished before are kept
            in `out_dir`, so a rerun resumes.
    """
    from tqdm.auto import tqdm

    jobs = list(jobs)
    check_jobs(jobs)
    keep = _checked_keep(keep)
    if backend not in ("process", "serial", "ray"):
        raise MolEnvError(f"backend must be 'process', 'serial' or 'ray', got {backend!r}")
    n_workers = (os.cpu_count() or 1) if workers is None else workers
    if not isinstance(n_workers, int) or n_workers < 1:
        raise MolEnvError(f"workers must be an int >= 1, got {workers!r}")
    if not isinstance(chunk_size, int) or isinstance(chunk_size, bool) or chunk_size < 1:
        raise MolEnvError(f"chunk_size must be an int >= 1, got {chunk_size!r}")
    dicts = [job.to_dict() for job in jobs]
    chunks = [dicts[i : i + chunk_size] for i in range(0, len(dicts), chunk_size)]
    store = None if out_dir is None else ChunkStore(out_dir, dicts, chunk_size, keep, on_corrupt)
    with store.locked() if store is not None else contextlib.nullcontext():
        done = store.open() if store is not None else {}
        todo = [k for k in range(len(chunks)) if k not in done]
        initial = sum(len(r) for r in done.values())
        with tqdm(total=len(jobs), initial=initial, disable=not progress, unit="solve", desc="solve_many") as bar:

            def finish(k: int, results: list[dict[str, Any]]) -> None:
                if store is not None:
                    store.write(k, results)
                done[k] = results
                bar.update(len(results))
                if on_chunk is not None:
                    on_chunk(k, results)

            if todo:
                run = {"serial": _run_serial, "process": _run_process, "ray": _run_ray}[backend]
                run(chunks, todo, keep, n_workers, finish)
    return [r for k in range(len(chunks)) for r in done[k]]


def _checked_keep(keep: Sequence[str]) -> list[str]:
    if isinstance(keep, str):
        keep = [keep]
    unknown = sorted(set(keep) - set(KEEP_FIELDS))
    if unknown:
        raise MolEnvError(f"keep may name {list(KEEP_FIELDS)}, got {unknown}")
    return sorted(set(keep))


Finish = Callable[[int, list[dict[str, Any]]], None]


def _run_serial(
    chunks: list[list[dict[str, Any]]], todo: list[int], keep: list[str], workers: int, finish: Finish
) -> None:
    for k in todo:
        finish(k, solve_chunk(chunks[k], keep))


@contextlib.contextmanager
def _pinned_threads() -> Iterator[dict[str, str]]:
    """Set the BLAS/OpenMP thread counts to 1 in os.environ while workers are spawned (they inherit them)."""
    saved = {v: os.environ.get(v) for v in THREAD_VARS}
    os.environ.update({v: "1" for v in THREAD_VARS})
    try:
        yield {v: "1" for v in THREAD_VARS}
    finally:
        for v, old in saved.items():
            if old is None:
                os.environ.pop(v, None)
            else:
                os.environ[v] = old


def _crash(what: str, k: int, chunks: list[list[dict[str, Any]]], n_done: int, err: BaseException) -> WorkerCrashError:
    ids = [d["id"] for d in chunks[k]]
    return WorkerCrashError(
        f"{what} while solving chunk {k} (jobs {ids[0]!r} … {ids[-1]!r}): {type(err).__name__}: {err}. "
        f"{n_done} chunks finished before; with out_dir they are saved and a rerun solves only the others"
    )


def _run_process(
    chunks: list[list[dict[str, Any]]], todo: list[int], keep: list[str], workers: int, finish: Finish
) -> None:
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    with _pinned_threads():  # the pool spawns its processes on submit, inside this block
        pool = ProcessPoolExecutor(max_workers=min(workers, len(todo)), mp_context=mp.get_context("spawn"))
        futures = {pool.submit(solve_chunk, chunks[k], keep): k for k in todo}
    n_done = 0
    try:
        for fut in as_completed(futures):
            k = futures[fut]
            try:
                results = fut.result()
            except BrokenProcessPool as e:
                raise _crash("a worker process died", k, chunks, n_done, e) from e
            except Exception as e:
                raise _crash("a worker raised", k, chunks, n_done, e) from e
            finish(k, results)
            n_done += 1
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


def _run_ray(
    chunks: list[list[dict[str, Any]]], todo: list[int], keep: list[str], workers: int, finish: Finish
) -> None:
    try:
        import ray
    except ImportError:
        raise MolEnvError('backend="ray" needs Ray: pip install "mol_env[ray]" (or "ray>=2.9")') from None
    env = {v: "1" for v in THREAD_VARS}
    started = not ray.is_initialized()
    if started:  # a local Ray for this call; the workers import `solvers` from where this process does
        root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
        path = os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH")) if p)
        ray.init(num_cpus=workers, include_dashboard=False, runtime_env={"env_vars": {**env, "PYTHONPATH": path}})
    try:
        remote = ray.remote(solve_chunk).options(num_cpus=1, max_retries=0, runtime_env={"env_vars": env})
        refs = {remote.remote(chunks[k], keep): k for k in todo}
        pending, n_done = list(refs), 0
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            k = refs[ready[0]]
            try:
                results = ray.get(ready[0])
            except ray.exceptions.RayError as e:
                for ref in pending:
                    ray.cancel(ref, force=True)
                raise _crash("a Ray task failed", k, chunks, n_done, e) from e
            finish(k, results)
            n_done += 1
    finally:
        if started:
            ray.shutdown()
