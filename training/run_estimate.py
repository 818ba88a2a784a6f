"""How big a long run will be, said before it starts: solves, minutes and disk (`mol-env data generate`,
`mol-env evaluate`), and a refusal when the disk cannot hold it.

The rates are measured on this project's 2-core machine (README, "Datasets"): the full dataset (6 families × 400
tasks × 4 starts = 9 600 solves of variant III from random starts) takes about 4.5 min on 2 idle workers, about
0.06 s of one core per solve (up to three times that on a loaded machine); a start's record in `runs/` (x and
multipliers as JSON) is about 8 kB, a task's row of a shard about 11 kB with 4 starts.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass
from pathlib import Path

from training.errors import DatasetError

CORE_S_PER_SOLVE = 0.06  # [s] one core's time per variant-III solve, start included (idle machine)
LOADED_FACTOR = 3.0  # a machine shared with other jobs: up to 3x (15 min instead of 4.5 for the full dataset)
STARTUP_S = 3.0  # [s] imports, sampling, spawning the workers
RUN_BYTES_PER_SOLVE = 8_000  # [bytes] one start's record with x and multipliers in runs/
SHARD_BYTES_PER_TASK = 10_000  # [bytes] one task's row of a shard, without its starts
SHARD_BYTES_PER_START = 250  # [bytes] one start's statistics in a shard


@dataclass(frozen=True)
class RunEstimate:
    """A run's size before it starts. Times [s], sizes [bytes]."""

    solves: int
    workers: int
    wall_s: float
    disk_bytes: int  # the most the run holds on disk at once

    def format(self, disk: str = "on disk") -> str:
        low, high = STARTUP_S + self.wall_s, STARTUP_S + LOADED_FACTOR * self.wall_s
        when = f"{low / 60:.0f}–{high / 60:.0f} min" if low >= 60 else f"{low:.0f}–{high:.0f} s"
        return (
            f"estimate: {self.solves} solves, about {when} on {self.workers} worker(s) (idle to loaded machine), "
            f"up to {_size(self.disk_bytes)} {disk}"
        )


def _size(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if n < 1000 or unit == "TB":
            return f"{n:.0f} {unit}" if unit in ("B", "kB") else f"{n:.1f} {unit}"
        n /= 1000
    raise AssertionError


def _workers(workers: int | None) -> int:
    return max(1, workers or os.cpu_count() or 1)


def dataset_estimate(n_families: int, n_tasks: int, starts: int, workers: int | None) -> RunEstimate:
    """The size of `generate_dataset`'s run: every start is solved, kept in runs/, then written to shards."""
    solves = n_families * n_tasks * starts
    w = _workers(workers)
    disk = solves * RUN_BYTES_PER_SOLVE + n_families * n_tasks * (SHARD_BYTES_PER_TASK + starts * SHARD_BYTES_PER_START)
    return RunEstimate(solves, w, solves * CORE_S_PER_SOLVE / w, disk)


def evaluation_estimate(method_solves: int, reference_solves: int, workers: int | None) -> RunEstimate:
    """The size of `eval.evaluate.evaluate_methods`' run: one solve per (task, method) (a learned start's fallback
    can add one) and the reference starts; on disk only with --out (a method's record keeps the solution, about
    10 kB; a reference record about 1 kB)."""
    solves = method_solves + reference_solves
    w = _workers(workers)
    return RunEstimate(solves, w, solves * CORE_S_PER_SOLVE / w, method_solves * 10_000 + reference_solves * 1_000)


def check_disk(estimate: RunEstimate, folder: str | os.PathLike[str], option: str = "--out") -> None:
    """Raise `DatasetError` when the file system of `folder` (or of its nearest existing parent) has less free
    space than the run needs."""
    place = Path(folder).absolute()
    while not place.exists() and place != place.parent:
        place = place.parent
    free = shutil.disk_usage(place).free
    if estimate.disk_bytes > free:
        raise DatasetError(
            f"{option} {folder}: the run needs about {_size(estimate.disk_bytes)} but {place} has {_size(free)} free "
            f"({estimate.format()}); ask for fewer tasks or starts, or choose another folder"
        )
