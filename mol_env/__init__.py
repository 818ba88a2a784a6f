"""Gymnasium environments on the vector-based posture solver.

    import gymnasium as gym
    import mol_env  # registers the envs (or: gym.make("mol_env:mol_env/WarmStart-v0"))
    env = gym.make("mol_env/WarmStart-v0", family="stairs_walls")

* `mol_env/WarmStart-v0` (`mol_env.warm_start.WarmStartEnv`): one-step episodes, the initial guess as action.
* `mol_env/Posture-v0` (`mol_env.posture.PostureEnv`): the solver's merit landscape, one increment per step.
"""

from gymnasium.envs.registration import register, registry

from mol_env.encoding import OBS_SIZE, decode_task, encode_task

WARM_START_ID = "mol_env/WarmStart-v0"
POSTURE_ID = "mol_env/Posture-v0"

if WARM_START_ID not in registry:
    register(id=WARM_START_ID, entry_point="mol_env.warm_start:WarmStartEnv")
if POSTURE_ID not in registry:
    register(id=POSTURE_ID, entry_point="mol_env.posture:PostureEnv", max_episode_steps=200)

__all__ = ["OBS_SIZE", "POSTURE_ID", "WARM_START_ID", "decode_task", "encode_task"]
