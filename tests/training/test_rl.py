"""The RL warm-start baseline (`training.rl`): a tiny training run, its saved policy as a solver start, behaviour
cloning, refusal of tampered sidecars, the family mixture and `mol-env train-rl`."""

from __future__ import annotations

import dataclasses
import json
import shutil

import numpy as np
import pytest

from mol_env.encoding import encode_task
from mol_env.guess import guess_layout
from solvers import PostureProblem, coman
from solvers.errors import GuessUnavailableError
from solvers.tasks.sampling import TaskSampler, family_names
from training.errors import PolicyMismatchError, RLConfigError
from training.rl.bc import NominalTeacher, behaviour_clone, teacher_pairs
from training.rl.env import POSTURE_ACTION_SIZE, FamilyMixtureEnv
from training.rl.guesser import PolicyGuesser
from training.rl.io import SIDECAR_FILE, load_policy, read_sidecar
from training.rl.train import RLSettings, train_rl

FAMILY = "single_support"  # the cheapest family (≈ 10 ms a solve)
TINY = RLSettings(n_steps=64, batch_size=32, n_epochs=2, eval_tasks=1, bc_tasks=8, bc_epochs=5, reference_starts=2)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    out = tmp_path_factory.mktemp("rl") / "model"
    result = train_rl(out, [FAMILY], 128, seed=0, n_envs=1, bc_init="nominal", progress=False, settings=TINY)
    return out, result


@pytest.fixture(scope="module")
def pairs():
    teacher = NominalTeacher([FAMILY], starts=2)
    return teacher_pairs(teacher, [FAMILY], n_tasks=32, seed=0)


def test_tiny_run_writes_model_sidecar_and_curve(trained):
    out, result = trained
    assert result.total_timesteps == 128 and result.steps_per_s > 0
    for name in ("policy.zip", "policy.json", "curve.json", "curve.png"):
        assert (out / name).is_file(), name
    curve = json.loads((out / "curve.json").read_text())
    assert curve["schema"] == "mol_env.rl_curve/1" and curve["families"] == [FAMILY]
    assert [p["timesteps"] for p in curve["train"]] == [64, 128]
    assert [e["timesteps"] for e in curve["eval"]] == [0, 128]
    for p in curve["train"]:
        assert set(p) >= {"mean_reward", "success_rate", "mean_iterations", "steps_per_s"}
    side = read_sidecar(out, "coman")
    assert side["versions"].keys() == {"mol_env", "torch", "stable-baselines3", "gymnasium", "casadi"}
    assert side["robot"] == "coman" and side["encoding_version"] == 1 and side["action_size"] == 33


def test_saved_policy_loads_and_its_guesser_solves(trained):
    out, result = trained
    guesser = PolicyGuesser.load(out)
    sampler = TaskSampler(FAMILY)
    task = sampler.sample(np.random.default_rng(123))
    obs = encode_task(task)
    same = result.model.predict(obs, deterministic=True)[0]
    assert np.allclose(guesser.model.predict(obs, deterministic=True)[0], same)  # the weights round-trip
    problem = PostureProblem(coman(), sampler.nominal, variant="III")
    (guess,) = guesser.guesses(problem, task)
    assert guess.source == "rl" and guess.x.shape == (problem.stages[0].nlp.n_variables,)  # stage II's layout
    sol = problem.solve(task=task, init=guesser, seed=0)
    assert sol.success and sol.guess["source"] == "rl" and not sol.guess["fallback"]
    assert [st["joint_limits"] for st in sol.stages] == [False, True]  # started stage II, then stage I


def test_guesser_refuses_another_robot(trained):
    guesser = PolicyGuesser.load(trained[0])
    other = dataclasses.replace(coman(), name="other_robot")
    problem = PostureProblem(other, TaskSampler(FAMILY).nominal, variant="II")
    with pytest.raises(GuessUnavailableError, match="trained for robot 'coman'"):
        problem.solve(init=guesser, strict=True)
    sol = problem.solve(init=guesser, seed=0)  # not strict: the default start, and the reason
    assert sol.start == "random_fallback" and "trained for robot 'coman'" in sol.guess["unavailable"]
    with pytest.raises(PolicyMismatchError, match="robot is 'coman', this code needs 'other_robot'"):
        PolicyGuesser.load(trained[0], robot=other)


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("encoding_version", 99, "encoding_version is 99, this code needs 1"),
        ("robot", "atlas", "robot is 'atlas', this code needs 'coman'"),
        ("schema", "other/1", "schema is 'other/1'"),
        ("policy_sha256", "0" * 64, "SHA-256 differs"),
        ("versions", {"torch": "0.1"}, "other package versions: mol_env None"),
        ("versions", [], "versions and config must be objects"),
        ("action_size", 45, "action_size is 45, this code needs 33"),
    ],
)
def test_tampered_sidecar_is_refused(trained, tmp_path, key, value, message):
    d = tmp_path / "copy"
    shutil.copytree(trained[0], d)
    side = json.loads((d / SIDECAR_FILE).read_text())
    side[key] = value
    (d / SIDECAR_FILE).write_text(json.dumps(side))
    with pytest.raises(PolicyMismatchError, match=message):
        PolicyGuesser.load(d)


def test_missing_or_broken_files_are_refused(trained, tmp_path):
    d = tmp_path / "copy"
    shutil.copytree(trained[0], d)
    (d / "policy.zip").write_bytes((d / "policy.zip").read_bytes() + b"x")
    with pytest.raises(PolicyMismatchError, match="SHA-256 differs"):
        load_policy(d)
    (d / SIDECAR_FILE).write_text("[]")
    with pytest.raises(PolicyMismatchError, match="not a JSON object"):
        load_policy(d)
    (d / SIDECAR_FILE).write_text('{"schema": "mol_env.rl_policy/1"}')
    with pytest.raises(PolicyMismatchError, match="missing algo, families"):
        load_policy(d)
    (d / SIDECAR_FILE).write_text("{not json")
    with pytest.raises(PolicyMismatchError, match="not valid JSON"):
        load_policy(d)
    (d / SIDECAR_FILE).unlink()
    with pytest.raises(PolicyMismatchError, match="cannot read policy sidecar"):
        load_policy(d)
    with pytest.raises(PolicyMismatchError, match=r"policy\.zip is missing"):
        load_policy(tmp_path)


def test_version_check_can_be_relaxed(trained, tmp_path):
    d = tmp_path / "copy"
    shutil.copytree(trained[0], d)
    side = json.loads((d / SIDECAR_FILE).read_text())
    side["versions"]["torch"] = "1.0.0"
    (d / SIDECAR_FILE).write_text(json.dumps(side))
    with pytest.raises(PolicyMismatchError, match=r"torch 1\.0\.0 \(installed"):
        load_policy(d)
    assert load_policy(d, check_versions=False)[1]["versions"]["torch"] == "1.0.0"


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_behaviour_cloning_reduces_the_loss(algo, pairs):
    from stable_baselines3.common.vec_env import DummyVecEnv

    from training.rl.io import _SpacesEnv, algorithm_class, algorithm_kwargs

    obs, act = pairs
    assert obs.shape == (32, 59) and act.shape == (32, POSTURE_ACTION_SIZE)
    assert np.allclose(act, act[0])  # the nominal optimum: one action for the family
    kwargs = algorithm_kwargs(algo, RLSettings(buffer_size=100).to_dict())
    model = algorithm_class(algo)("MlpPolicy", DummyVecEnv([_SpacesEnv]), seed=0, device="cpu", **kwargs)
    stats = behaviour_clone(model, obs, act, epochs=30, batch_size=16, seed=0)
    assert stats.loss_after < 0.2 * stats.loss_before and stats.n_pairs == 32
    assert np.allclose(model.predict(obs[:1], deterministic=True)[0][0], act[0], atol=0.15)


def test_training_with_bc_records_it(trained):
    result = trained[1]
    assert result.bc is not None and result.bc.loss_after < result.bc.loss_before
    curve = json.loads(result.curve_path.read_text())
    assert curve["bc"]["loss_after"] == result.bc.loss_after and "eval_before_bc" in curve
    with pytest.raises(RLConfigError, match="a teacher must return 33 finite numbers"):
        teacher_pairs(lambda task: np.zeros(5), [FAMILY], 1, 0)


def test_mixture_env_draws_families_and_keeps_one_action_size():
    env = FamilyMixtureEnv(["standing", FAMILY])
    seen = []
    for seed in range(6):
        obs, info = env.reset(seed=seed)
        seen.append(info["family"])
        assert obs.shape == (59,) and env.reset(seed=seed)[1]["family"] == info["family"]  # seeded
    assert set(seen) == {"standing", FAMILY}
    _, reward, terminated, _, info = env.step(np.zeros(POSTURE_ACTION_SIZE))
    assert terminated and np.isfinite(reward) and info["family"] in seen
    for fam in family_names():  # every family's posture-only action has the same size
        sampler = TaskSampler(fam)
        assert guess_layout(PostureProblem(coman(), sampler.nominal).stages[0].nlp).size == POSTURE_ACTION_SIZE
    with pytest.raises(RLConfigError, match="unknown family 'nope'"):
        FamilyMixtureEnv(["nope"])
    with pytest.raises(RLConfigError, match="predict_forces must be False"):
        FamilyMixtureEnv([FAMILY], {"predict_forces": True})


def test_bad_settings_are_refused(tmp_path):
    with pytest.raises(RLConfigError, match="algo must be one of"):
        train_rl(tmp_path, [FAMILY], 64, algo="dqn", progress=False)
    with pytest.raises(RLConfigError, match="n_steps must be >= 1"):
        train_rl(tmp_path, [FAMILY], 64, settings=RLSettings(n_steps=0))
    with pytest.raises(RLConfigError, match="bc_init must be"):
        train_rl(tmp_path, [FAMILY], 64, bc_init="teacher", progress=False)
    (tmp_path / "file").write_text("")
    with pytest.raises(RLConfigError, match="is a file"):
        train_rl(tmp_path / "file", [FAMILY], 64, progress=False)


def test_mixture_env_pickles_without_its_solvers():
    """What SubprocVecEnv sends to a worker: the env without CasADi objects, rebuilt on first use there."""
    import pickle

    env = FamilyMixtureEnv([FAMILY])
    env.reset(seed=0)
    clone = pickle.loads(pickle.dumps(env))
    assert clone._problems == {} and clone._references == {}
    obs, info = clone.reset(seed=0)
    assert np.array_equal(obs, env.reset(seed=0)[0]) and info["family"] == FAMILY


def test_cli_train_rl(tmp_path):
    from tests.eval.cli_run import run_cli

    out = tmp_path / "cli"
    res = run_cli(
        "train-rl", "--out", str(out), "--family", FAMILY, "--timesteps", "64", "--n-envs", "1", "--no-progress",
        "--eval-tasks", "1", "--compare", "2",
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert "PPO on single_support: 128 steps" in res.stdout  # one rollout of n_steps = 128
    assert "eval (deterministic, 1 fixed tasks per family)" in res.stdout
    assert json.loads((out / "compare.json").read_text())["overall"]["rl"]["n"] == 2
    assert PolicyGuesser.load(out).sidecar["config"]["n_envs"] == 1


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--algo", "dqn"], "error: --algo must be ppo or sac, got 'dqn'"),
        (["--family", "nope"], "error: --family 'nope' is not a task family"),
    ],
)
def test_cli_bad_input_is_one_line_exit_2(tmp_path, args, message):
    from tests.eval.cli_run import run_cli

    res = run_cli("train-rl", "--out", str(tmp_path / "m"), *args)
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1
    assert res.stderr.startswith(message)
    (tmp_path / "f").write_text("")
    res = run_cli("train-rl", "--out", str(tmp_path / "f"))
    assert res.returncode == 2 and "is a file; give a folder" in res.stderr


def test_time_limit_stops_early_and_keeps_the_policy(tmp_path):
    settings = dataclasses.replace(TINY, eval_tasks=0, time_limit_s=1e-9)
    result = train_rl(tmp_path, [FAMILY], 10_000, n_envs=1, progress=False, settings=settings)
    assert result.stopped_early and result.total_timesteps < 64
    assert json.loads(result.curve_path.read_text())["stopped_early"] is True
    assert PolicyGuesser.load(tmp_path).sidecar["config"]["settings"]["time_limit_s"] == 1e-9


def test_the_network_teacher_gives_the_networks_posture_as_an_action():
    import numpy as np

    from mol_env.encoding import reference_point
    from mol_env.guess import action_to_guess, guess_layout
    from solvers import PostureProblem, coman
    from solvers.tasks.sampling import TaskSampler
    from training.pretrained import learned_provider
    from training.rl.bc import NetworkTeacher

    task = TaskSampler("standing").sample(np.random.default_rng(3))
    teacher = NetworkTeacher()
    action = teacher(task)
    assert action.shape == (33,) and np.all(np.abs(action) <= 1.0)
    problem = PostureProblem(coman(), task, variant="II")
    nlp = problem.stages[0].nlp
    decoded = action_to_guess(action, nlp, coman(), reference_point(task), guess_layout(nlp))
    guess = learned_provider().guesses(problem, task)[0].x
    V = nlp.variables
    for block in ("rleg.x1", "lleg.x2", "e1", "b"):  # the posture survives the action round trip
        np.testing.assert_allclose(V.get(decoded, block), V.get(guess, block), atol=1e-6)
