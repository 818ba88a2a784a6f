"""Errors of the training layer; every one derives from the project's single root `solvers.MolEnvError`."""

from __future__ import annotations

from solvers.errors import GuessUnavailableError, MolEnvError


class DatasetError(MolEnvError):
    """A dataset (`training.dataset`) cannot be generated or loaded; the message says what to do."""


class CorruptDatasetError(DatasetError):
    """A dataset file is missing, truncated, altered (its SHA-256 differs from the metadata's) or unreadable."""


class DatasetMismatchError(DatasetError):
    """A dataset does not fit this code (schema, robot, encoding version, NLP layout, array shapes) or a folder
    holds another dataset than the one asked for."""


class CheckpointError(MolEnvError):
    """A model checkpoint that cannot be used: missing, unreadable, not a checkpoint, or modified after saving."""


class CheckpointMismatchError(CheckpointError, GuessUnavailableError):
    """An intact checkpoint made for another robot, task encoding or solver layout (as a start of a solve: an
    unavailable guess, solved from the default start unless `strict=True`)."""


class RLError(MolEnvError):
    """The RL baseline (`training.rl`) cannot train or load; the message says what to do."""


class RLConfigError(RLError, ValueError):
    """A training setting is invalid (unknown family or algorithm, a non-positive budget, a missing package)."""


class PolicyMismatchError(RLError):
    """A saved policy does not fit this code or this problem: its sidecar is missing, malformed or altered, or its
    schema, encoding version, robot, spaces or package versions differ from what is loading it."""


class OutputFolderError(MolEnvError):
    """An output folder cannot be written by this run; the message says what to do."""


class ForeignFolderError(OutputFolderError):
    """An output folder (or a file in it) holds what mol-env did not write: refused, never deleted or overwritten."""


class FolderBusyError(OutputFolderError):
    """Another run holds the output folder's lock."""


class TrainingError(MolEnvError):
    """Training cannot go on or produced no usable network (a non-finite loss, arrays that are not finite)."""
