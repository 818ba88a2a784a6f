"""The `options` of the envs' `reset`: None or a mapping with at most the key "task" (a `solvers.Task` of the
env's family structure); anything else is refused with `InvalidOptionsError`, never an AttributeError."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from solvers.errors import MolEnvError

RESET_OPTIONS = ("task",)


class InvalidOptionsError(MolEnvError, TypeError):
    """`env.reset(options=...)` got something other than None or a mapping of known keys."""


def reset_task(options: Any) -> Any:
    """The task that `options` asks for (None: sample one); `InvalidOptionsError` for malformed options."""
    if options is None:
        return None
    if not isinstance(options, Mapping):
        raise InvalidOptionsError(
            f"reset options must be None or a dict such as {{'task': task}}, got {type(options).__name__} "
            f"{options!r:.60}"
        )
    if unknown := sorted(map(str, set(options) - set(RESET_OPTIONS))):
        raise InvalidOptionsError(f"unknown reset options {unknown}; known: {list(RESET_OPTIONS)}")
    return options.get("task")
