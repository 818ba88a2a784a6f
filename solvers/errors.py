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


class NoSolutionFound(MolEnvError):
    """Raised only by callers that ask for it (`Solution.raise_if_failed()`); solves return a status.

    Attributes:
        solution: the failed `Solution`, with its status and residuals.
    """

    def __init__(self, message: str, solution: Any) -> None:
        super().__init__(message)
        self.solution = solution
