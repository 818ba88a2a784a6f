"""The vector entry point of `mol_env/WarmStart-v0`: worker processes with same-step autoreset.

    envs = gym.make_vec("mol_env/WarmStart-v0", num_envs=2, family="all", action="residual")
    obs, infos = envs.reset(seed=0)
    obs, rewards, terminated, truncated, infos = envs.step(actions)
    infos["final_info"]["iterations"]   # the finished episodes' info; obs is already the next task's

`gym.make_vec(id, num_envs)` uses this entry point when no `vectorization_mode` is given. An episode is one step,
so the vector env resets every env in the same step it ends (`gymnasium.vector.AutoresetMode.SAME_STEP`): every
step solves, none is a reset that ignores its action (Gymnasium's default next-step mode would waste every
other step). With `num_envs > 1` the envs run in spawned processes (`AsyncVectorEnv`, each builds its solvers
once); `num_envs=1` runs in-process. `info_objects=True` puts the `Task` and `Solution` of each finished episode
into `final_info` (pickled back from the worker).
"""

from __future__ import annotations

import functools
from typing import Any

import gymnasium as gym

from solvers.errors import MolEnvError


def _make(kwargs: dict[str, Any]) -> gym.Env:
    from mol_env.warm_start import WarmStartEnv

    return WarmStartEnv(**kwargs)


def make_warm_start_vector(num_envs: int = 1, context: str = "spawn", **env_kwargs: Any) -> gym.vector.VectorEnv:
    """`num_envs` WarmStart-v0 envs of `env_kwargs` (see `WarmStartEnv`) with same-step autoreset (module
    docstring); `context`: the multiprocessing start method of the workers."""
    if num_envs < 1:
        raise MolEnvError(f"num_envs must be >= 1, got {num_envs}")
    env_kwargs.pop("max_episode_steps", None)
    fns = [functools.partial(_make, dict(env_kwargs)) for _ in range(num_envs)]
    mode = gym.vector.AutoresetMode.SAME_STEP
    if num_envs == 1:
        return gym.vector.SyncVectorEnv(fns, autoreset_mode=mode)
    return gym.vector.AsyncVectorEnv(fns, context=context, autoreset_mode=mode)
