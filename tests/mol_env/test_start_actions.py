"""WarmStart-v0's residual and full actions, several families, robot names, info objects, spec defaults and the
vector entry point."""

from __future__ import annotations

import inspect
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import mol_env
from mol_env.posture import PostureEnv
from mol_env.start_actions import RESIDUAL_BLOCKS, RESIDUAL_SIZE, BaseStart, residual_guesses
from mol_env.warm_start import WarmStartEnv
from solvers import MolEnvError
from solvers.solution import Solution
from solvers.tasks.task import Task


@pytest.mark.parametrize("family", ["quadruped_asym", "pick_object"])
def test_zero_residual_is_the_learned_start_exactly(family: str) -> None:
    env = WarmStartEnv(family, action="residual")
    for seed in range(2):
        env.reset(seed=seed)
        _, reward, _, _, info = env.step(np.zeros(RESIDUAL_SIZE, np.float32))
        ref = env.problem.solve(task=env.task, init="learned", seed=env.solve_seed)
        assert info["iterations"] == ref.iterations and info["start"] == ref.start == "warm"
        np.testing.assert_array_equal(env.last_solution.x, ref.x)
        assert info["objective"] == ref.objective
        assert reward == pytest.approx(1.0 - 0.01 * ref.iterations - 10 * info["gap"])


def test_a_residual_moves_only_the_posture_and_keeps_the_multipliers() -> None:
    env = WarmStartEnv("standing", action="residual")
    env.reset(seed=3)
    base = env.base.guesses(env.problem, env.task)[0]
    a = np.zeros(RESIDUAL_SIZE)
    a[RESIDUAL_BLOCKS.index("rleg.x2") * 3] = 0.5  # one component of the right shank
    moved = residual_guesses(env.base, env.problem, env.task, a, scale=1.0)[0]
    V = env.problem.stages[-1].nlp.variables
    assert not np.allclose(V.get(moved.x, "rleg.x2"), V.get(base.x, "rleg.x2"))
    assert np.linalg.norm(V.get(moved.x, "rleg.x2")) == pytest.approx(1.0)
    for block in ("b", "rleg.F", "rleg.T"):  # not projected: exact
        np.testing.assert_array_equal(V.get(moved.x, block), V.get(base.x, block))
    for block in ("e1", "lleg.x2", "larm.x1"):  # re-projected unit vectors: to rounding
        np.testing.assert_allclose(V.get(moved.x, block), V.get(base.x, block), atol=1e-12)
    np.testing.assert_array_equal(moved.lam_g, base.lam_g)
    np.testing.assert_array_equal(moved.lam_x, base.lam_x)
    far = residual_guesses(env.base, env.problem, env.task, np.ones(RESIDUAL_SIZE), scale=1.0)[0]
    assert not np.allclose(far.x, base.x)
    with pytest.raises(ValueError, match="NaN"):
        residual_guesses(env.base, env.problem, env.task, np.full(RESIDUAL_SIZE, np.nan))


def test_a_base_without_statistics_has_unit_scales_and_no_full_action() -> None:
    class Fixed:
        source = "fixed"

        def __init__(self, guess):
            self.guess = guess

        def guesses(self, problem, task):
            return [self.guess]

    env = WarmStartEnv("standing", action="residual")
    env.reset(seed=0)
    fixed = Fixed(env.base.guesses(env.problem, env.task)[0])
    base = BaseStart(fixed, env.robot)
    g = residual_guesses(base, env.problem, env.task, np.full(RESIDUAL_SIZE, 0.1))[0]
    V = env.problem.stages[-1].nlp.variables
    np.testing.assert_allclose(V.get(g.x, "b"), V.get(fixed.guess.x, "b") + 0.1)
    with pytest.raises(MolEnvError, match="target statistics"):
        WarmStartEnv("standing", action="full", base=fixed)
    with pytest.raises(MolEnvError, match="guess provider"):
        WarmStartEnv("standing", action="residual", base=object())


@pytest.mark.parametrize(("action", "family"), [("residual", "all"), ("full", "single_support")])
def test_checkers_pass_for_the_learned_start_actions(action: str, family: str) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make(mol_env.WARM_START_ID, action=action, family=family).unwrapped)
        sb3_check_env(gym.make(mol_env.WARM_START_ID, action=action, family=family).unwrapped, warn=True)


def test_the_full_action_is_the_joint_limited_stage_with_multipliers() -> None:
    env = WarmStartEnv(["standing", "quadruped_sym"], action="full")
    assert env.action_space.shape == (102 + 144 + 102,)  # the quadruped's stage, the larger one
    seen = set()
    for seed in range(8):
        env.reset(seed=seed)
        seen.add(env.family)
        g = env.start_guesses(np.zeros(env.action_space.shape))[0]
        stage = env.problem.stages[-1].nlp
        assert g.x.size == stage.n_variables and g.lam_g.size == stage.n_constraints
    assert seen == {"standing", "quadruped_sym"}
    _, reward, _, _, info = env.step(np.zeros(env.action_space.shape))
    assert info["success"] and info["start"] == "warm" and np.isfinite(reward)
    with pytest.raises(MolEnvError, match="variant"):
        WarmStartEnv("standing", action="full", variant="II")


def test_all_families_robot_names_and_bad_arguments() -> None:
    env = gym.make(mol_env.WARM_START_ID, family="all", robot="coman")
    fams = {env.reset(seed=s)[1]["family"] for s in range(30)}
    assert fams == set(mol_env.warm_start.family_names())
    _, _, _, _, info = env.step(np.zeros(33))
    assert info["family"] in fams and info["success"]
    with pytest.raises(MolEnvError, match="family"):
        WarmStartEnv("nope")
    with pytest.raises(MolEnvError, match="robot"):
        WarmStartEnv("standing", robot="no_such_robot")
    with pytest.raises(MolEnvError, match="action"):
        WarmStartEnv("standing", action="joint")
    with pytest.raises(MolEnvError, match="predict_forces"):
        WarmStartEnv("all", predict_forces=True)
    assert PostureEnv("standing", robot="coman").robot.name == "coman"


def test_info_objects_carry_the_task_and_the_solution() -> None:
    env = WarmStartEnv("quadruped_sym", action="residual", info_objects=True)
    _, info = env.reset(seed=1)
    assert isinstance(info["task_object"], Task) and info["task_object"] is env.task
    _, _, _, _, info = env.step(np.zeros(RESIDUAL_SIZE))
    assert isinstance(info["solution"], Solution) and info["solution"] is env.last_solution
    assert info["task_object"].name == info["task"]
    assert "task_object" not in WarmStartEnv("quadruped_sym").reset(seed=1)[1]
    penv = PostureEnv("standing", info_objects=True)
    assert isinstance(penv.reset(seed=0)[1]["task_object"], Task)


@pytest.mark.parametrize(("env_id", "cls", "defaults"), [
    (mol_env.WARM_START_ID, WarmStartEnv, mol_env.WARM_START_DEFAULTS),
    (mol_env.POSTURE_ID, PostureEnv, mol_env.POSTURE_DEFAULTS),
])  # fmt: skip
def test_spec_kwargs_are_the_signature_defaults(env_id, cls, defaults) -> None:
    params = inspect.signature(cls.__init__).parameters
    assert gym.spec(env_id).kwargs == defaults == {k: p.default for k, p in params.items() if k != "self"}


def test_vector_entry_point_steps_every_env_with_same_step_autoreset() -> None:
    envs = gym.make_vec(mol_env.WARM_START_ID, num_envs=1, family="standing", action="residual", info_objects=True)
    assert envs.metadata["autoreset_mode"] == gym.vector.AutoresetMode.SAME_STEP
    _, infos = envs.reset(seed=0)
    first = infos["task_object"][0]
    for _ in range(2):
        _obs, _rewards, terminated, _, infos = envs.step(np.zeros((1, RESIDUAL_SIZE), np.float32))
        final = infos["final_info"]
        assert terminated[0] and final["iterations"][0] >= 1
        assert final["solution"][0].success and final["task_object"][0] is first  # the finished episode's
        first = infos["task_object"][0]  # already the next task's
        assert first is not final["task_object"][0]
    envs.close()
