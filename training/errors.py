"""The errors of `training`, under the project's root `solvers.errors.MolEnvError`."""

from __future__ import annotations

from solvers.errors import MolEnvError


class CheckpointError(MolEnvError):
    """A model checkpoint that cannot be used: missing, unreadable, not a checkpoint, or modified after saving."""


class CheckpointMismatchError(CheckpointError):
    """An intact checkpoint made for another robot, task encoding or solver layout."""
