"""The errors of the RL warm-start baseline, kept in `training.errors` (imported here for `training.rl_*`)."""

from __future__ import annotations

from training.errors import PolicyMismatchError, RLConfigError, RLError

__all__ = ["PolicyMismatchError", "RLConfigError", "RLError"]
