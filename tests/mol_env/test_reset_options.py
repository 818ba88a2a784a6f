"""`env.reset(options=...)` of both envs: None or {"task": task}; anything else is a typed error (issue 14), never
an AttributeError."""

from __future__ import annotations

import gymnasium as gym
import pytest

import mol_env
from mol_env.options import InvalidOptionsError
from solvers import MolEnvError, canonical_task


@pytest.mark.parametrize("env_id", [mol_env.WARM_START_ID, mol_env.POSTURE_ID])
@pytest.mark.parametrize(
    ("options", "message"),
    [([1, 2], "must be None or a dict"), ("task", "must be None or a dict"), ({"tsk": None}, "unknown reset options")],
)
def test_malformed_reset_options_are_refused(env_id, options, message):
    env = gym.make(env_id, family="standing").unwrapped
    with pytest.raises(InvalidOptionsError, match=message) as err:
        env.reset(seed=0, options=options)
    assert isinstance(err.value, MolEnvError)
    obs, _ = env.reset(seed=0, options={"task": canonical_task("standing")})  # the documented form still works
    assert obs.shape == env.observation_space.shape
    env.reset(seed=0, options=None)
