"""Errors of the RL warm-start baseline (`training.rl`); every one derives from `solvers.MolEnvError`."""

from __future__ import annotations

from solvers.errors import MolEnvError


class RLError(MolEnvError):
    """The RL baseline cannot train or load; the message says what to do."""


class RLConfigError(RLError, ValueError):
    """A training setting is invalid (unknown family or algorithm, a non-positive budget, a missing package)."""


class PolicyMismatchError(RLError):
    """A saved policy does not fit this code or this problem: its sidecar is missing, malformed or altered, or its
    schema, encoding version, robot, spaces or package versions differ from what is loading it."""
