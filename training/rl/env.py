"""Training environments of the RL warm-start baseline: one policy on a mixture of task families.

    env = FamilyMixtureEnv(["standing", "stairs_walls"])   # a WarmStart-v0 episode of a uniformly drawn family
    venv = make_vec_env(settings, n_envs=2, seed=0)          # SB3 SubprocVecEnv (spawn) or DummyVecEnv

Every family of `mol_env/WarmStart-v0` has the same spaces with the posture or residual action
(`predict_forces=False`): a 59-number task encoding (whose one-hot modes tell the families apart) and a
33-number action (base, torso axes, 8 segment directions; `mol_env.guess`, `mol_env.start_actions`); the full
action is padded to the largest family's. So one policy serves all six.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from mol_env.encoding import OBS_SIZE
from mol_env.reference import OBS_BOUND
from mol_env.warm_start import WarmStartEnv
from solvers.robots.model import LIMB_NAMES
from solvers.tasks.sampling import family_names
from training.errors import RLConfigError

POSTURE_ACTION_SIZE = 9 + 6 * len(LIMB_NAMES)  # base 3 + torso axes 2·3 + two segments of 3 per limb = 33


def observation_space() -> spaces.Box:
    """WarmStart-v0's observation space (the task encoding, `mol_env.encoding`)."""
    return spaces.Box(-OBS_BOUND, OBS_BOUND, (OBS_SIZE,), np.float32)


def action_space() -> spaces.Box:
    """WarmStart-v0's posture-only action space (`mol_env.guess.guess_layout(nlp, forces=False)`)."""
    return spaces.Box(-1.0, 1.0, (POSTURE_ACTION_SIZE,), np.float32)


def box_action_space(size: int) -> spaces.Box:
    """A WarmStart-v0 action space of `size` numbers in [-1, 1] (the full action's, `mol_env.start_actions`)."""
    return spaces.Box(-1.0, 1.0, (int(size),), np.float32)


def checked_families(families: Sequence[str] | str | None) -> list[str]:
    """The family names, in the canonical order; None or "all" = all six. Raises `RLConfigError`."""
    if families is None or families == "all":
        return family_names()
    names = [families] if isinstance(families, str) else list(families)
    if not names:
        raise RLConfigError(f"give at least one family (of {family_names()})")
    if bad := [f for f in names if f not in family_names()]:
        raise RLConfigError(f"unknown family {bad[0]!r}; choose from {family_names()} or 'all'")
    return [f for f in family_names() if f in names]


class FamilyMixtureEnv(WarmStartEnv):
    """WarmStart-v0 on a mixture of families: each `reset` draws a family uniformly, then a task of it
    (`WarmStartEnv(families, ...)`; `info` has the "family").

    Args:
        families: family names (one or more of the six).
        env_kwargs: the other keyword arguments of `mol_env.warm_start.WarmStartEnv` (ranges, variant, action,
            reward weights, reference_starts); `predict_forces` must stay False (the action sizes would differ).
    """

    def __init__(self, families: Sequence[str], env_kwargs: dict[str, Any] | None = None) -> None:
        kwargs = dict(env_kwargs or {})
        if kwargs.get("predict_forces"):
            raise RLConfigError("the RL baseline uses posture-only actions: predict_forces must be False")
        super().__init__(checked_families(families), **kwargs)


def make_env(families: Sequence[str], env_kwargs: dict[str, Any]) -> gym.Env:
    """One training env (a module-level function, so that `functools.partial` of it pickles for workers)."""
    from stable_baselines3.common.monitor import Monitor

    return Monitor(FamilyMixtureEnv(families, env_kwargs))


def make_vec_env(families: Sequence[str], env_kwargs: dict[str, Any], n_envs: int, seed: int) -> Any:
    """SB3's `SubprocVecEnv` with `n_envs` spawned workers (each builds its solvers once), or a `DummyVecEnv`
    for `n_envs == 1`; seeded with `seed` (worker i gets seed + i)."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    if n_envs < 1:
        raise RLConfigError(f"n_envs must be >= 1, got {n_envs}")
    fns = [functools.partial(make_env, list(families), dict(env_kwargs)) for _ in range(n_envs)]
    venv = DummyVecEnv(fns) if n_envs == 1 else SubprocVecEnv(fns, start_method="spawn")
    venv.seed(seed)
    return venv
