"""Gymnasium environments on the vector-based posture solver.

    import gymnasium as gym
    import mol_env  # registers the envs (or: gym.make("mol_env:mol_env/WarmStart-v0"))
    env = gym.make("mol_env/WarmStart-v0", family="stairs_walls")
    envs = gym.make_vec("mol_env/WarmStart-v0", num_envs=2, family="all")   # workers, same-step autoreset

* `mol_env/WarmStart-v0` (`mol_env.warm_start.WarmStartEnv`): one-step episodes, the initial guess as action;
  its vector entry point is `mol_env.vector.make_warm_start_vector`.
* `mol_env/Posture-v0` (`mol_env.posture.PostureEnv`): the solver's merit landscape, one increment per step.

`gym.spec(id).kwargs` holds every argument's default (`WARM_START_DEFAULTS`, `POSTURE_DEFAULTS`; a test keeps
them equal to the constructors' signatures).
"""

from gymnasium.envs.registration import register, registry

from mol_env.encoding import OBS_SIZE, decode_task, encode_task

WARM_START_ID = "mol_env/WarmStart-v0"
POSTURE_ID = "mol_env/Posture-v0"

WARM_START_DEFAULTS = {
    "family": "standing",
    "ranges": "default",
    "variant": None,
    "robot": None,
    "action": "posture",
    "base": "learned",
    "residual_scale": 1.0,
    "full_bound": 3.0,
    "success_reward": 1.0,
    "failure_penalty": 1.0,
    "iteration_cost": 0.01,
    "time_cost": 0.0,
    "gap_cost": 10.0,
    "predict_forces": False,
    "reference_starts": 5,
    "info_objects": False,
    "render_mode": None,
}
POSTURE_DEFAULTS = {
    "family": "standing",
    "ranges": "default",
    "variant": "II",
    "robot": None,
    "step_size": 0.05,
    "penalty": 10.0,
    "feasibility_tol": 1e-3,
    "optimality_tol": 1e-3,
    "reference_starts": 5,
    "info_objects": False,
    "render_mode": None,
}

if WARM_START_ID not in registry:
    register(
        id=WARM_START_ID,
        entry_point="mol_env.warm_start:WarmStartEnv",
        vector_entry_point="mol_env.vector:make_warm_start_vector",
        kwargs=dict(WARM_START_DEFAULTS),
    )
if POSTURE_ID not in registry:
    register(
        id=POSTURE_ID, entry_point="mol_env.posture:PostureEnv", max_episode_steps=200, kwargs=dict(POSTURE_DEFAULTS)
    )

__all__ = ["OBS_SIZE", "POSTURE_ID", "WARM_START_ID", "decode_task", "encode_task"]
