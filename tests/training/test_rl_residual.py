"""The residual recipe of `training.rl`: a zero-initialised policy is the network's start, it trains and is
served as a start; plain SB3 zips load without unpickling; the train-rl options."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest

from solvers import PostureProblem, coman
from solvers.tasks.sampling import TaskSampler
from training.errors import PolicyMismatchError, RLConfigError
from training.rl.guesser import PolicyGuesser, action_guess
from training.rl.io import load_plain_zip, read_sidecar
from training.rl.train import RLSettings, train_rl, zero_last_layer

FAMILY = "single_support"
TINY = RLSettings(
    action="residual", zero_init=True, log_std_init=-2.0, n_steps=32, batch_size=32, n_epochs=2, eval_tasks=1,
    reference_starts=2,
)  # fmt: skip


@pytest.fixture(scope="module")
def residual_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("rl_residual") / "model"
    settings = RLSettings(**{**TINY.to_dict(), "net_arch": (16, 16), "learning_rate": 1e-12})
    return out, train_rl(out, [FAMILY], 32, seed=0, n_envs=1, progress=False, settings=settings)


def test_a_zero_initialised_residual_policy_is_the_learned_start(residual_run):
    out, result = residual_run
    side = read_sidecar(out, "coman")
    assert side["action"] == "residual" and side["action_size"] == 33
    assert set(side["baselines"]) == {"random", "random_action", "zero", "nominal", "learned"}
    assert side["baselines"]["zero"] == side["baselines"]["learned"]  # the zero residual is the network
    curve = json.loads(result.curve_path.read_text())
    assert curve["baselines"]["random"]["mean_iterations"] > curve["baselines"]["learned"]["mean_iterations"]
    guesser = PolicyGuesser.load(out)
    sampler = TaskSampler(FAMILY)
    problem = PostureProblem(coman(), sampler.nominal, variant="III")
    rng = np.random.default_rng(5)
    for k in range(2):
        task = sampler.sample(rng)
        assert np.abs(guesser.action(task)).max() < 1e-6  # lr 1e-12: still the zero mean
        rl = problem.solve(task=task, init=guesser, seed=k)
        learned = problem.solve(task=task, init="learned", seed=k)
        assert rl.guess["source"] == "rl" and rl.start == "warm"
        assert rl.iterations == learned.iterations and rl.objective == pytest.approx(learned.objective, abs=1e-9)


def test_zero_last_layer_zeroes_the_mean_of_ppo_and_sac():
    from stable_baselines3.common.vec_env import DummyVecEnv

    from training.rl.io import _SpacesEnv, algorithm_class, algorithm_kwargs

    obs = np.random.default_rng(0).normal(size=(5, 59)).astype(np.float32)
    for algo in ("ppo", "sac"):
        kwargs = algorithm_kwargs(algo, RLSettings().to_dict())
        model = algorithm_class(algo)("MlpPolicy", DummyVecEnv([_SpacesEnv]), seed=0, device="cpu", **kwargs)
        assert np.abs(model.predict(obs, deterministic=True)[0]).max() > 1e-3
        zero_last_layer(model)
        assert np.abs(model.predict(obs, deterministic=True)[0]).max() == 0.0


def test_plain_sb3_zips_load_without_unpickling(tmp_path):
    import torch as th
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.vec_env import DummyVecEnv

    from training.rl.io import _SpacesEnv

    obs = np.random.default_rng(1).normal(size=(3, 59)).astype(np.float32)
    for cls, kwargs in ((PPO, {"net_arch": [32], "log_std_init": -1.5}), (SAC, {"net_arch": [16, 16]})):
        model = cls("MlpPolicy", DummyVecEnv([_SpacesEnv]), seed=0, device="cpu", policy_kwargs=kwargs)
        path = tmp_path / f"{cls.__name__}.zip"
        model.save(path)
        loaded = load_plain_zip(path)
        assert type(loaded) is cls
        np.testing.assert_allclose(
            loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0], atol=1e-6
        )
    tanh = PPO("MlpPolicy", DummyVecEnv([_SpacesEnv]), device="cpu", policy_kwargs={"activation_fn": th.nn.ReLU})
    tanh.save(tmp_path / "relu.zip")
    with pytest.raises(PolicyMismatchError, match="pickled objects"):
        load_plain_zip(tmp_path / "relu.zip")
    with zipfile.ZipFile(tmp_path / "bad.zip", "w") as z:
        z.writestr("data", "not json")
    with pytest.raises(PolicyMismatchError, match="JSON 'data'"):
        load_plain_zip(tmp_path / "bad.zip")
    guesser = PolicyGuesser.load(tmp_path / "PPO.zip", action="residual")
    assert guesser.action_kind == "residual"
    with pytest.raises(RLConfigError, match="action"):
        PolicyGuesser.load(tmp_path / "PPO.zip", action="joint")


def test_a_posture_action_with_forces_decodes():
    sampler = TaskSampler("standing")
    problem = PostureProblem(coman(), sampler.nominal, variant="II")
    task = sampler.sample(np.random.default_rng(0))
    nlp = problem.stages[0].nlp
    g = action_guess(problem, task, np.full(39, 0.1), "rl")
    assert np.allclose(nlp.variables.get(g.x, "rleg.F"), 0.1)
    from solvers.errors import GuessUnavailableError

    with pytest.raises(GuessUnavailableError, match="40 numbers"):
        action_guess(problem, task, np.zeros(40), "rl")


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--net-arch", "64,x"], "error: --net-arch must be comma-separated widths"),
        (["--action", "residual", "--bc"], "error: --bc teaches posture actions"),
        (["--action", "joint"], "error: action must be posture, residual or full"),
        (["--variant", "IV"], "error: variant must be I, II or III"),
    ],
)
def test_cli_train_rl_bad_options_are_one_line_exit_2(tmp_path, args, message):
    from tests.eval.cli_run import run_cli

    res = run_cli("train-rl", "--out", str(tmp_path / "m"), *args)
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert res.stderr.startswith(message)


def test_a_full_action_policy_on_two_families_trains_and_serves(tmp_path):
    settings = RLSettings(**{**TINY.to_dict(), "action": "full", "net_arch": (8,), "eval_tasks": 1})
    result = train_rl(tmp_path, ["standing", "single_support"], 32, n_envs=1, progress=False, settings=settings)
    side = read_sidecar(tmp_path, "coman")
    assert side["action"] == "full" and side["action_size"] == 96 + 126 + 96  # standing's stage, the larger
    assert len(result.evaluations) == 2 and result.baselines["zero"]["success_rate"] == 1.0
    guesser = PolicyGuesser.load(tmp_path)
    sampler = TaskSampler("single_support")
    problem = PostureProblem(coman(), sampler.nominal, variant="III")
    sol = problem.solve(task=sampler.sample(np.random.default_rng(2)), init=guesser, seed=0)
    assert sol.guess["source"] == "rl" and sol.start == "warm" and sol.success
