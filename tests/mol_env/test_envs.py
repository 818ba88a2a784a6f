"""The Gymnasium environments: checkers, seeding, pickling, vectorization, finite values, documented spaces."""

from __future__ import annotations

import pickle
import subprocess
import sys
import warnings
from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import mol_env
from mol_env.encoding import layout_table
from mol_env.posture import PostureEnv
from mol_env.warm_start import WarmStartEnv
from solvers import InvalidTaskError, MolEnvError, Task, canonical_task

IDS = (mol_env.WARM_START_ID, mol_env.POSTURE_ID)


@pytest.mark.parametrize("env_id", IDS)
def test_checkers_pass_without_warnings(env_id: str) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make(env_id).unwrapped)
        sb3_check_env(gym.make(env_id).unwrapped, warn=True)


def _rollout(env: gym.Env, seed: int, steps: int) -> list:
    obs, info = env.reset(seed=seed)
    env.action_space.seed(seed)
    out = [obs]
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        out.append((obs, reward, terminated, truncated, sorted(info.items())))
        if terminated or truncated:
            obs, _ = env.reset()
            out.append(obs)
    return out


def _same(a: list, b: list) -> bool:
    return gym.utils.env_checker.data_equivalence(a, b)


@pytest.mark.parametrize(("env_id", "steps"), [(mol_env.WARM_START_ID, 2), (mol_env.POSTURE_ID, 20)])
def test_same_seed_same_rollout_in_two_envs(env_id: str, steps: int) -> None:
    a = _rollout(gym.make(env_id, family="quadruped_asym"), 4, steps)
    b = _rollout(gym.make(env_id, family="quadruped_asym"), 4, steps)
    c = _rollout(gym.make(env_id, family="quadruped_asym"), 5, steps)
    assert _same(a, b)
    assert not _same(a, c)


@pytest.mark.parametrize("cls", [WarmStartEnv, PostureEnv])
def test_pickle_round_trip_rebuilds_the_solver(cls) -> None:
    env = cls(family="standing")
    env.reset(seed=0)
    clone = pickle.loads(pickle.dumps(env))
    assert not getattr(clone, "_problems", None) and getattr(clone, "_problem", None) is None  # no CasADi crossed
    obs, _ = clone.reset(seed=0)
    assert np.array_equal(obs, env.reset(seed=0)[0])
    clone.step(clone.action_space.sample())


def test_async_vector_env_with_spawned_workers() -> None:
    envs = gym.make_vec(
        mol_env.WARM_START_ID,
        num_envs=2,
        vectorization_mode="async",
        vector_kwargs={"context": "spawn"},
        family="quadruped_sym",
    )
    try:
        obs, _ = envs.reset(seed=[1, 2])
        assert obs.shape == (2, mol_env.OBS_SIZE)
        obs, reward, terminated, _truncated, info = envs.step(np.zeros(envs.action_space.shape, np.float32))
        assert terminated.all() and np.all(np.isfinite(reward)) and info["success"].all()
    finally:
        envs.close()


def test_sb3_subproc_vec_env_with_spawn() -> None:
    from stable_baselines3.common.vec_env import SubprocVecEnv

    venv = SubprocVecEnv([lambda: gym.make(mol_env.POSTURE_ID, family="standing")] * 2, start_method="spawn")
    try:
        venv.seed(3)
        obs = venv.reset()
        for _ in range(5):
            obs, reward, _done, _ = venv.step(np.stack([venv.action_space.sample() for _ in range(2)]))
        assert obs.shape == (2, *venv.observation_space.shape) and np.all(np.isfinite(reward))
    finally:
        venv.close()


def test_posture_env_hundreds_of_random_steps_stay_finite() -> None:
    env = gym.make(mol_env.POSTURE_ID, family="stairs_walls")
    obs, _ = env.reset(seed=0)
    env.action_space.seed(0)
    for _ in range(300):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
        assert isinstance(reward, float) and np.isfinite(reward)
        assert isinstance(terminated, bool) and isinstance(truncated, bool)
        assert all(np.isfinite(v) for v in info.values() if isinstance(v, float))
        if terminated or truncated:
            env.reset()


def test_warm_start_env_extreme_actions_are_a_status_not_an_exception() -> None:
    env = gym.make(mol_env.WARM_START_ID, family="single_support")
    env.reset(seed=0)
    for action in (np.ones(env.action_space.shape), -np.ones(env.action_space.shape), np.full(33, 5.0)):
        _obs, reward, terminated, truncated, info = env.step(action)
        assert terminated and not truncated and np.isfinite(reward)
        parts = [
            info[k] for k in ("reward_success", "reward_failure", "reward_iterations", "reward_time", "reward_gap")
        ]
        assert reward == pytest.approx(sum(parts))
        assert isinstance(info["status"], str) and np.isfinite(info["objective"])
        env.reset()


@pytest.mark.parametrize("env_id", IDS)
def test_nan_action_raises_value_error(env_id: str) -> None:
    env = gym.make(env_id)
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape, np.float32)
    action[0] = np.nan
    with pytest.raises(ValueError, match="NaN or inf"):
        env.step(action)


@pytest.mark.parametrize("env_id", IDS)
def test_rgb_array_render(env_id: str) -> None:
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    img = env.render()
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3 and img.std() > 0


def test_a_given_task_and_bad_arguments() -> None:
    env = WarmStartEnv(family="standing")
    _obs, info = env.reset(options={"task": canonical_task("standing")})
    assert info["task"] == "standing"
    with pytest.raises(MolEnvError, match="structure"):
        env.reset(options={"task": canonical_task("quadruped_sym")})
    with pytest.raises(MolEnvError, match="gap_cost"):
        WarmStartEnv(gap_cost=-1.0)
    with pytest.raises(MolEnvError, match="step_size"):
        PostureEnv(step_size=float("nan"))
    with pytest.raises(MolEnvError, match="render_mode"):
        PostureEnv(render_mode="human")


@pytest.mark.parametrize("cls", [WarmStartEnv, PostureEnv])
def test_docstring_sections_and_layout_table(cls) -> None:
    doc = cls.__doc__
    for section in (
        "Description",
        "Action Space",
        "Observation Space",
        "Rewards",
        "Starting State",
        "Episode End",
        "Arguments",
        "Version History",
    ):
        assert f"## {section}" in doc
    table = "\n".join(line.strip() for line in doc.splitlines() if line.strip().startswith("|"))
    assert table == layout_table()


def test_makeable_without_a_prior_import() -> None:
    code = (
        "import gymnasium as gym; env = gym.make('mol_env:mol_env/WarmStart-v0', family='quadruped_sym'); "
        "print(env.reset(seed=0)[0].shape)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == f"({mol_env.OBS_SIZE},)"


def test_warm_start_variant_i_guess_carries_knee_and_elbow_axes() -> None:
    """A stage with joint limits needs y1 and z1: left at 0 they cost 72-198 iterations from the zero action."""
    env = WarmStartEnv(family="standing", variant="I")
    iterations = []
    for seed in range(3):
        env.reset(seed=seed)
        x0 = env.decode_action(np.zeros(env.action_space.shape))
        V = env.problem.stages[0].nlp.variables
        for n in ("rleg", "larm"):
            x1, y1, z1 = (V.get(x0, f"{n}.{k}") for k in ("x1", "y1", "z1"))
            assert np.linalg.norm(y1) == pytest.approx(1.0) and abs(x1 @ y1) < 1e-12
            np.testing.assert_allclose(z1, np.cross(x1, y1), atol=1e-12)
        _, _, _, _, info = env.step(np.zeros(env.action_space.shape))
        assert info["success"], info["status"]
        iterations.append(info["iterations"])
    assert np.median(iterations) < 60, iterations  # measured 26, 43, 51


def test_posture_env_variant_i_keeps_the_knee_axes_orthonormal() -> None:
    env = PostureEnv(family="single_support", variant="I")
    env.reset(seed=1)
    env.action_space.seed(1)
    for _ in range(20):
        env.step(env.action_space.sample())
    V = env.nlp.variables
    for n in ("rleg", "lleg", "rarm", "larm"):
        x1, y1, z1 = (V.get(env.x, f"{n}.{k}") for k in ("x1", "y1", "z1"))
        assert np.linalg.norm(x1) == pytest.approx(1.0) and np.linalg.norm(y1) == pytest.approx(1.0)
        assert abs(x1 @ y1) < 1e-12
        np.testing.assert_allclose(z1, np.cross(x1, y1), atol=1e-12)
    with pytest.raises(MolEnvError, match="variant"):
        PostureEnv(variant="III")


def test_warm_start_env_random_steps_stay_finite_and_inf_raises() -> None:
    env = gym.make(mol_env.WARM_START_ID, family="pick_object")
    env.reset(seed=0)
    env.action_space.seed(0)
    for _ in range(15):
        obs, reward, terminated, _, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs) and terminated and np.isfinite(reward)
        assert all(np.isfinite(v) for v in info.values() if isinstance(v, float))
        env.reset()
    with pytest.raises(ValueError, match="NaN or inf"):
        env.step(np.full(env.action_space.shape, np.inf))


def test_pickle_after_a_step_gives_the_same_next_step() -> None:
    env = WarmStartEnv(family="quadruped_sym")
    env.reset(seed=2)
    env.step(np.zeros(33))  # builds the solver and the reference optimum
    clone = pickle.loads(pickle.dumps(env))
    assert clone._problems == {} and clone._references == {} and clone._base is None
    a = env.reset(seed=7)[0], env.step(np.full(33, 0.1))[1:]
    b = clone.reset(seed=7)[0], clone.step(np.full(33, 0.1))[1:]
    assert _same(list(a), list(b))


def test_a_task_beyond_the_observation_bounds_is_refused() -> None:
    env = PostureEnv(family="standing")
    far = Task(
        "far",
        {
            n: replace(lt, target=tuple(np.add(lt.point, (12.0, 0.0, 0.0)))) if lt.mode != "free" else lt
            for n, lt in canonical_task("standing").limbs.items()
        },
    )
    with pytest.raises(InvalidTaskError, match="outside"):
        env.reset(options={"task": far})
