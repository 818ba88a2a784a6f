"""Many posture solves in parallel: a process pool on one machine, or Ray tasks on a cluster.

    jobs = random_start_jobs([canonical_task(n) for n in canonical_task_names()], trials=200, variant="II")
    results = solve_many(jobs, workers=2, out_dir="out/run1")   # a rerun of this line resumes the run

A job (`SolveJob`, `solvers.batch.jobs`) is a small JSON-able description: id, task (`Task.to_dict()`),
variant, seed, optional flat init, weights, friction model and IPOPT options. A result is a JSON-able dict
(see `result_record`). Every worker builds its own `PostureProblem`s, once per (task structure, variant,
weights, friction, options), so nothing CasADi is pickled. Seeds come from the jobs, so results do not depend
on the worker count, the chunk size or the backend. A solver failure is a result with "success": false, never
an exception. The output folder (`out_dir`) and its resume rules are in `solvers.batch.store`.

Scripts that call `solve_many` with the process backend need the `if __name__ == "__main__":` guard: worker
processes are spawned, and they import the main module.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator, Sequence
from typing import Any, Literal

from solvers.batch.jobs import (
    KEEP_FIELDS,
    SolveJob,
    check_jobs,
    solve_chunk,
)
from solvers.batch.store import ChunkStore, OnCorrupt
from solvers.errors import MolEnvError, WorkerCrashError

__all__ = ["solve_many"]  # the jobs' names are `solvers.batch.jobs`'s, all of them on `solvers.batch`

Backend = Literal["process", "serial", "ray"]
THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
DEFAULT_CHUNK_SIZE = 16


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
        workers: worker processes (default: all cores, `os.cpu_count()`; with Ray, at most this many chunks
            in flight, default the cluster's CPUs). Each worker has OMP/OpenBLAS/MKL threads pinned to 1.
        backend: "process" (a spawn-context process pool of `workers` processes, also for workers=1),
            "serial" (this process, no pool: for debugging; the thread counts are this process's own) or "ray"
            (one Ray task per chunk; see the README, "Parallel runs"). All three give the same results.
        out_dir: a folder for the results, one JSON file per chunk written atomically, plus a manifest (see
            `solvers.batch.store`). A rerun with the same jobs, chunk_size and keep skips the finished chunks,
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
    if workers is not None and (not isinstance(workers, int) or isinstance(workers, bool) or workers < 1):
        raise MolEnvError(f"workers must be an int >= 1 or None (all cores), got {workers!r}")
    n_workers = workers if workers is not None or backend == "ray" else os.cpu_count() or 1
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
    chunks: list[list[dict[str, Any]]], todo: list[int], keep: list[str], workers: int | None, finish: Finish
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


PARENT_POLL_S = 1.0  # [s] how often a worker checks that the process that started it is alive


def watch_parent(parent: int) -> None:
    """Worker initializer: a daemon thread that ends this worker when its parent process is gone (killed, even
    with SIGKILL), so that no orphaned worker goes on solving, and burning a core, after an interrupted run."""
    import threading
    import time

    def watch() -> None:
        while True:
            time.sleep(PARENT_POLL_S)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="watch-parent", daemon=True).start()


def _run_process(
    chunks: list[list[dict[str, Any]]], todo: list[int], keep: list[str], workers: int | None, finish: Finish
) -> None:
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    with _pinned_threads():  # the pool spawns its processes on submit, inside this block
        pool = ProcessPoolExecutor(
            max_workers=min(workers or 1, len(todo)),
            mp_context=mp.get_context("spawn"),
            initializer=watch_parent,
            initargs=(os.getpid(),),
        )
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
    chunks: list[list[dict[str, Any]]], todo: list[int], keep: list[str], workers: int | None, finish: Finish
) -> None:
    """One Ray task per chunk, at most `workers` in flight (None: the cluster's CPUs)."""
    try:
        import ray
    except ImportError:
        raise MolEnvError('backend="ray" needs Ray: pip install "mol_env[ray]" (or "ray>=2.9")') from None
    env = {v: "1" for v in THREAD_VARS}
    started = not ray.is_initialized()
    if started:  # a local Ray for this call; the workers import `solvers` from where this process does
        root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
        path = os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH")) if p)
        n_cpus = workers or os.cpu_count() or 1
        ray.init(num_cpus=n_cpus, include_dashboard=False, runtime_env={"env_vars": {**env, "PYTHONPATH": path}})
    try:
        limit = workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
        remote = ray.remote(solve_chunk).options(num_cpus=1, max_retries=0, runtime_env={"env_vars": env})
        queue, refs, n_done = list(todo), {}, 0
        while queue or refs:
            while queue and len(refs) < limit:
                k = queue.pop(0)
                refs[remote.remote(chunks[k], keep)] = k
            ready, _ = ray.wait(list(refs), num_returns=1)
            k = refs.pop(ready[0])
            try:
                results = ray.get(ready[0])
            except ray.exceptions.RayError as e:
                for ref in refs:
                    ray.cancel(ref, force=True)
                raise _crash("a Ray task failed", k, chunks, n_done, e) from e
            finish(k, results)
            n_done += 1
    finally:
        if started:
            ray.shutdown()
