"""The one exception hierarchy of the project: every error raised on purpose derives from `MolEnvError`."""

from __future__ import annotations

from typing import Any


class MolEnvError(Exception):
    """Root of every error that mol_env raises on purpose."""


class InvalidRobotError(MolEnvError, ValueError):
    """A robot model is malformed (non-positive mass, joint range wider than the model supports, …)."""


class InvalidTaskError(MolEnvError, ValueError):
    """A task is malformed or infeasible on its face; raised before any solve.

    Attributes:
        limb: the limb the problem is about, or None for task-wide problems.
    """

    def __init__(self, message: str, limb: str | None = None) -> None:
        super().__init__(message)
        self.limb = limb


class TaskStructureError(MolEnvError, ValueError):
    """A task given to `PostureProblem.solve` has another structure (modes, contact types) than the
    problem was built for. Build a new `PostureProblem` for it."""


class InvalidSolutionError(MolEnvError, ValueError):
    """A solution file or object is malformed or inconsistent with its robot or task."""


class OutputPathError(MolEnvError, OSError):
    """An output path cannot be written: a folder where a file is expected, a parent that is a file or is not
    writable, a device. Raised by `solvers.atomic.check_output_path` before any work."""


class GuessUnavailableError(MolEnvError):
    """A guess provider cannot propose a start for this task, problem or robot: a task structure, formulation or
    robot its model was not trained for. `PostureProblem.solve` then solves from the default start and says why
    in the status (`Solution.guess["unavailable"]`), unless it is called with `strict=True`."""


class NoSolutionFound(MolEnvError):
    """Raised only by callers that ask for it (`Solution.raise_if_failed()`); solves return a status.

    Attributes:
        solution: the failed `Solution`, with its status and residuals.
    """

    def __init__(self, message: str, solution: Any) -> None:
        super().__init__(message)
        self.solution = solution


class BatchError(MolEnvError):
    """A parallel run (`solvers.batch.solve_many`) cannot go on; the message says what to do."""


class InvalidJobError(BatchError, ValueError):
    """A `SolveJob` is malformed (unknown variant, an init of the wrong length, a duplicate id, …); raised for
    the whole job list before any solve.

    Attributes:
        job_id: the id of the offending job, or None for list-wide problems.
    """

    def __init__(self, message: str, job_id: Any = None) -> None:
        super().__init__(message)
        self.job_id = job_id


class BatchMismatchError(BatchError):
    """The output folder of a parallel run holds another run (another job list, chunk size or kept fields)."""


class CorruptChunkError(BatchError):
    """A chunk file of a parallel run's output folder cannot be read or does not match its jobs."""


class WorkerCrashError(BatchError):
    """A worker of a parallel run died or raised an unexpected exception; finished chunks are kept on disk."""


class StudyInputError(MolEnvError, ValueError):
    """A saved study result (`eval.study`) is missing, unreadable or of another kind than expected; the message
    names the command that produces it."""
