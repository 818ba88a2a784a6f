"""Many posture solves in parallel (`solve_many`): a process pool on one machine, or Ray tasks on a cluster.

* `solvers.batch.runner`: `solve_many` and its backends ("process", "serial", "ray");
* `solvers.batch.jobs`: `SolveJob`, a JSON-able job, its checks and its result record;
* `solvers.batch.store`: the resumable output folder (chunks, manifest, lock).
"""

from solvers.batch.jobs import (
    KEEP_FIELDS,
    SolveJob,
    check_jobs,
    random_start_jobs,
    result_record,
    solve_chunk,
    solve_job,
)
from solvers.batch.runner import solve_many

__all__ = [
    "KEEP_FIELDS",
    "SolveJob",
    "check_jobs",
    "random_start_jobs",
    "result_record",
    "solve_chunk",
    "solve_job",
    "solve_many",
]
