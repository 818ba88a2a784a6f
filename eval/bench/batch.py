"""Speed-up of `solvers.batch.solve_many` with more workers: random-start solves of the six canonical tasks.

    python -m eval.bench.batch --trials 200 --variant II --workers 1 2 --backend process ray --repeats 2

Each configuration solves the same jobs (`trials` random starts per task, seeds 0 … trials − 1); the
configurations alternate `repeats` times, so that a load change on a shared machine hits all of them. The wall
time includes starting the workers (spawn, imports, the problem builds). "other load" is the CPU that other
processes used during a run, in cores (from /proc/stat; with Ray, its own daemons and workers count as other),
and "stolen" the CPU the hypervisor gave to other machines while this one wanted it: on a shared machine, a
speed-up means something only when both are near 0. Prints a table and, with `--json`,
writes the numbers.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import time
from typing import Any

import solvers
from solvers import canonical_task, canonical_task_names
from solvers.atomic import write_text_atomic
from solvers.batch import random_start_jobs, solve_many


def _busy_cpu_s() -> tuple[float, float]:
    """(CPU time [s] this machine's processes have run since boot, time [s] the hypervisor stole from its
    virtual CPUs) from /proc/stat; NaN where there is none."""
    try:
        with open("/proc/stat") as fh:
            f = [int(v) for v in fh.readline().split()[1:]]
    except OSError:
        return float("nan"), float("nan")
    hz = os.sysconf("SC_CLK_TCK")
    return (f[0] + f[1] + f[2] + f[5] + f[6]) / hz, f[7] / hz  # user nice system irq softirq; steal


def _own_cpu_s() -> float:
    """CPU time [s] of this process and of its finished children (the pool's workers, once joined)."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def bench_speedup(
    trials: int = 200,
    variant: str = "II",
    workers: tuple[int, ...] = (1, 2),
    backends: tuple[str, ...] = ("process",),
    repeats: int = 1,
    chunk_size: int = 16,
    ray_once: bool = False,
) -> dict[str, Any]:
    """Wall time [s] of each (backend, workers) over the same jobs; speed-ups against the first worker count of
    the same backend (medians over `repeats`). Results must agree across configurations (checked). With
    `ray_once`, one local Ray (num_cpus = the largest worker count) serves every Ray run, so that their wall times
    leave out Ray's start-up; otherwise each `solve_many` call starts and stops its own."""
    if ray_once and "ray" in backends:
        import ray

        root = os.path.dirname(os.path.dirname(os.path.abspath(solvers.__file__)))
        ray.init(num_cpus=max(workers), include_dashboard=False, runtime_env={"env_vars": {"PYTHONPATH": root}})
    try:
        return _bench(trials, variant, workers, backends, repeats, chunk_size)
    finally:
        if ray_once and "ray" in backends:
            ray.shutdown()


def _bench(
    trials: int, variant: str, workers: tuple[int, ...], backends: tuple[str, ...], repeats: int, chunk_size: int
) -> dict[str, Any]:
    jobs = random_start_jobs([canonical_task(n) for n in canonical_task_names()], trials=trials, variant=variant)
    walls: dict[str, list[float]] = {}
    foreign: dict[str, list[float]] = {}
    stolen: dict[str, list[float]] = {}
    solver: dict[str, list[float]] = {}
    reference: list[tuple[Any, ...]] | None = None
    solver_s = 0.0
    for _ in range(repeats):
        for backend in backends:
            for w in workers:
                t0, busy0, own0 = time.perf_counter(), _busy_cpu_s(), _own_cpu_s()
                results = solve_many(jobs, workers=w, backend=backend, chunk_size=chunk_size, progress=False)  # type: ignore[arg-type]
                wall = time.perf_counter() - t0
                walls.setdefault(f"{backend}/{w}", []).append(wall)
                # cores busy with other processes during the run (Ray's workers are not our children: counted),
                # and cores the hypervisor took away from this machine
                busy1 = _busy_cpu_s()
                other = (busy1[0] - busy0[0] - (_own_cpu_s() - own0)) / wall
                foreign.setdefault(f"{backend}/{w}", []).append(max(other, 0.0))
                stolen.setdefault(f"{backend}/{w}", []).append((busy1[1] - busy0[1]) / wall)
                solver.setdefault(f"{backend}/{w}", []).append(sum(r["solve_time_s"] for r in results))
                key = [(r["id"], r["objective"], r["iterations"]) for r in results]
                if reference is None:
                    reference, solver_s = key, sum(r["solve_time_s"] for r in results)
                elif key != reference:
                    raise RuntimeError(f"{backend} with {w} workers gave other results than the first run")
    median = {k: statistics.median(v) for k, v in walls.items()}
    speedup = {f"{b}/{w}": median[f"{b}/{workers[0]}"] / median[f"{b}/{w}"] for b in backends for w in workers}
    return {
        "jobs": len(jobs),
        "variant": variant,
        "chunk_size": chunk_size,
        "cpu_count": os.cpu_count(),
        "solver_time_s_one_run": solver_s,
        "wall_s": walls,
        "median_wall_s": median,
        "other_load_cores": foreign,
        "stolen_cores": stolen,
        "solver_time_s": solver,  # sum of solve_time_s per run: grows when the workers slow each other down
        "speedup": speedup,
    }


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--trials", type=int, default=200, help="random starts per task (default 200)")
    ap.add_argument("--variant", default="II", choices=["I", "II", "III"])
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--backend", nargs="+", default=["process"], choices=["process", "serial", "ray"])
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--chunk-size", type=int, default=16)
    ap.add_argument("--ray-once", action="store_true", help="one Ray for all Ray runs (leaves out its start-up)")
    ap.add_argument("--json", help="write the numbers to this file")
    a = ap.parse_args(argv)
    out = bench_speedup(a.trials, a.variant, tuple(a.workers), tuple(a.backend), a.repeats, a.chunk_size, a.ray_once)
    print(f"{out['jobs']} solves, variant {a.variant}, {out['cpu_count']} cores, chunk size {a.chunk_size}")
    print(f"solver time of one run (sum of solve_time_s): {out['solver_time_s_one_run']:.1f} s")
    for key, wall in out["median_wall_s"].items():
        runs = ", ".join(f"{t:.1f}" for t in out["wall_s"][key])
        load = ", ".join(f"{c:.2f}" for c in out["other_load_cores"][key])
        solve = ", ".join(f"{c:.1f}" for c in out["solver_time_s"][key])
        steal = ", ".join(f"{c:.2f}" for c in out["stolen_cores"][key])
        print(
            f"{key:<12} wall {wall:6.1f} s (runs: {runs})  speed-up {out['speedup'][key]:.2f}x, "
            f"other load {load} cores, stolen {steal} cores, solver time {solve} s"
        )
    if a.json:
        write_text_atomic(a.json, json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
