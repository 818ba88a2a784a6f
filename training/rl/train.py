"""The RL warm-start baseline: an SB3 policy (PPO or SAC) on `mol_env/WarmStart-v0`, and its use as a start.

    result = train_rl("model_rl/", families=["standing"], total_timesteps=4096, n_envs=2, bc_init="nominal")
    result.curve[-1], result.steps_per_s          # also model_rl/curve.json and model_rl/curve.png
    guesser = PolicyGuesser.load("model_rl/")     # checks the sidecar (training.rl.io)
    sol = problem.solve(task=task, init=guesser, seed=0)   # solvers.starts: random fallback on failure

One policy on a mixture of families (`training.rl.env.FamilyMixtureEnv`): all six share WarmStart-v0's
spaces with the posture-only action (59 → 33), and the one-hot limb modes of the observation tell them apart.
The env solves variant II by default (cheaper); the policy's action is the first stage's posture, so for a
variant III problem it starts stage II (`PolicyGuesser`).

Behaviour cloning (`bc_init`): before RL, the policy's mean action is regressed on a teacher's actions
(`training.rl.bc`): "nominal" (the family's nominal optimum) or any callable `teacher(task) -> action`, e.g.
the supervised network through `mol_env.guess.guess_to_action`.

Output folder: policy.zip + policy.json (the model and its checked sidecar, `training.rl.io`), curve.json
(schema "mol_env.rl_curve/1", `training.rl.curve`) and curve.png.
"""

from __future__ import annotations

import importlib.util
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from solvers.atomic import check_output_path
from solvers.robots.model import RobotModel, coman
from solvers.tasks.sampling import RANGE_SETTINGS
from training.errors import RLConfigError
from training.rl.bc import BCStats, NetworkTeacher, NominalTeacher, Teacher, behaviour_clone, teacher_pairs
from training.rl.curve import CurveCallback, FixedTaskEvaluator, plot_curve
from training.rl.env import checked_families, make_vec_env
from training.rl.io import ALGOS, POLICY_FILE, algorithm_class, algorithm_kwargs, save_policy

CURVE_FILE, FIGURE_FILE = "curve.json", "curve.png"


@dataclass(frozen=True)
class RLSettings:
    """Hyperparameters of `train_rl` (recorded in the sidecar; the loader rebuilds the model from them).

    Attributes:
        action: WarmStart-v0's action ("posture", "residual" or "full"; `mol_env.warm_start`).
        variant: the variant WarmStart-v0 solves in training ("" = the action's default: "II" for the posture
            action, one stage, the one it starts; "III" for the others, which start the joint-limited stage).
        ranges: the family ranges of the training tasks.
        residual_scale, full_bound: the residual and full actions' scales (in the network's target stds).
        success_reward, failure_penalty, iteration_cost, time_cost, gap_cost: the reward weights.
        baselines: score the random, zero, nominal and learned starts on the eval tasks (drawn on the curve).
        zero_init: zero the last layer of the policy's mean, so that the untrained policy's mean action is 0
            exactly (for the residual action: the base network's start).
        reference_starts: random starts of each family's nominal optimum (the gap term's reference).
        learning_rate, batch_size, net_arch, log_std_init: both algorithms (log σ of the Gaussian at the start;
            −1 → σ ≈ 0.37 in action units, which keeps most explored guesses solvable).
        n_steps (per env), n_epochs, ent_coef: PPO. buffer_size, learning_starts: SAC.
        bc_tasks (per family), bc_epochs, bc_learning_rate: behaviour cloning.
        eval_tasks (per family; 0 = no eval series), eval_every [env steps]: the fixed-task evaluation.
        curve_every: env steps per train point (0 = one PPO rollout, n_steps·n_envs; 256 for SAC).
        time_limit_s: stop the RL loop after this wall time [s] (0 = none); the policy so far is saved.
    """

    action: str = "posture"
    variant: str = ""
    ranges: str = "default"
    residual_scale: float = 1.0
    full_bound: float = 3.0
    success_reward: float = 1.0
    failure_penalty: float = 1.0
    iteration_cost: float = 0.01
    time_cost: float = 0.0
    gap_cost: float = 10.0
    zero_init: bool = False
    baselines: bool = True
    reference_starts: int = 5
    learning_rate: float = 3e-4
    batch_size: int = 64
    net_arch: tuple[int, ...] = (64, 64)
    log_std_init: float = -1.0
    n_steps: int = 128
    n_epochs: int = 10
    ent_coef: float = 0.0
    buffer_size: int = 50_000
    learning_starts: int = 128
    bc_tasks: int = 64
    bc_epochs: int = 40
    bc_learning_rate: float = 1e-3
    eval_tasks: int = 4
    eval_every: int = 2048
    curve_every: int = 0
    time_limit_s: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["net_arch"] = list(self.net_arch)
        return d

    def check(self) -> None:
        """Raise `RLConfigError` for an invalid setting."""
        if self.action not in ("posture", "residual", "full"):
            raise RLConfigError(f"action must be posture, residual or full, got {self.action!r}")
        if self.variant not in ("", "I", "II", "III"):
            raise RLConfigError(f"variant must be I, II or III, got {self.variant!r}")
        weights = ("residual_scale", "full_bound", "success_reward", "failure_penalty", "iteration_cost",
                   "time_cost", "gap_cost")  # fmt: skip
        if bad := [k for k in weights if not getattr(self, k) >= 0 or getattr(self, k) == float("inf")]:
            raise RLConfigError(f"{bad[0]} must be a finite number >= 0, got {getattr(self, bad[0])}")
        if self.ranges not in RANGE_SETTINGS:
            raise RLConfigError(f"ranges must be one of {list(RANGE_SETTINGS)}, got {self.ranges!r}")
        positive = ("reference_starts", "batch_size", "n_steps", "n_epochs", "buffer_size", "bc_tasks", "eval_every")
        if bad := [k for k in positive if getattr(self, k) < 1]:
            raise RLConfigError(f"{bad[0]} must be >= 1, got {getattr(self, bad[0])}")
        if min(self.eval_tasks, self.curve_every, self.bc_epochs, self.learning_starts, self.time_limit_s) < 0:
            raise RLConfigError("eval_tasks, curve_every, bc_epochs, learning_starts and time_limit_s must be >= 0")
        if not (self.learning_rate > 0 and self.bc_learning_rate > 0) or not self.net_arch:
            raise RLConfigError("learning rates must be > 0 and net_arch must have at least one layer")


@dataclass
class RLResult:
    """What `train_rl` did. Times in seconds; `steps_per_s` = total_timesteps / learn_time_s (the RL loop,
    its evaluations included; setup and behaviour cloning excluded)."""

    out_dir: Path
    model_path: Path
    sidecar_path: Path
    curve_path: Path
    figure_path: Path
    algo: str
    families: list[str]
    total_timesteps: int
    setup_time_s: float
    learn_time_s: float
    steps_per_s: float
    curve: list[dict[str, Any]]
    evaluations: list[dict[str, Any]]
    bc: BCStats | None = None
    stopped_early: bool = False
    baselines: dict[str, Any] | None = None
    model: Any = field(default=None, repr=False)


ENV_SETTINGS = ("action", "ranges", "residual_scale", "full_bound", "success_reward", "failure_penalty",
                "iteration_cost", "time_cost", "gap_cost", "reference_starts")  # fmt: skip


def env_kwargs(settings: RLSettings | dict[str, Any]) -> dict[str, Any]:
    """The `WarmStartEnv` keyword arguments of training settings (an `RLSettings` or its recorded dict; a
    recording of before the residual action has no "action": posture)."""
    d = settings.to_dict() if isinstance(settings, RLSettings) else dict(settings)
    out = {k: d[k] for k in ENV_SETTINGS if k in d}
    out["variant"] = d.get("variant") or None
    return out


def zero_last_layer(model: Any) -> None:
    """Zero the weights and bias of the layer that outputs the policy's mean action (PPO's `action_net`, SAC's
    `actor.mu`): the mean action is then 0 for every observation, until training moves it."""
    import torch as th

    layer = model.policy.actor.mu if hasattr(model.policy, "actor") else model.policy.action_net
    with th.no_grad():
        layer.weight.zero_()
        layer.bias.zero_()


def _teacher(bc_init: str | Teacher | None, families: list[str], robot: RobotModel) -> Teacher | None:
    if bc_init is None:
        return None
    if isinstance(bc_init, str):
        if bc_init not in ("nominal", "learned"):
            raise RLConfigError(
                f"bc_init must be None, 'nominal', 'learned' or a callable teacher(task), got {bc_init!r}"
            )
        return NominalTeacher(families, robot) if bc_init == "nominal" else NetworkTeacher(robot=robot)
    if not callable(bc_init):
        raise RLConfigError("bc_init must be None, 'nominal', 'learned' or a callable teacher(task) -> action")
    return bc_init


def train_rl(
    out_dir: str | Path,
    families: Sequence[str] | str | None = None,
    total_timesteps: int = 4096,
    algo: str = "ppo",
    seed: int = 0,
    n_envs: int = 1,
    bc_init: str | Teacher | None = None,
    progress: bool = True,
    tensorboard: str | Path | None = None,
    settings: RLSettings | None = None,
) -> RLResult:
    """Train an SB3 policy on WarmStart-v0 and write it, its sidecar and its training curve to `out_dir`.

    Args:
        out_dir: the output folder (created; files in it are replaced atomically).
        families: family names, or None / "all" for all six (one policy on their mixture).
        total_timesteps: environment steps (= solves) of the RL loop; PPO rounds up to whole rollouts.
        algo: "ppo" or "sac".
        seed: seeds the policy, the vector env (worker i: seed + i) and the BC tasks.
        n_envs: env workers (> 1: SB3's `SubprocVecEnv`, spawned; each builds its solvers once).
        bc_init: None, "nominal" or a `teacher(task) -> action` for behaviour cloning first (module docstring).
        progress: SB3's progress bar (tqdm + rich).
        tensorboard: a folder for TensorBoard logs (needs the `tensorboard` package), or None.
        settings: hyperparameters (`RLSettings`).
    """
    settings = settings or RLSettings()
    settings.check()
    fams = checked_families(families)
    if algo not in ALGOS:
        raise RLConfigError(f"algo must be one of {list(ALGOS)}, got {algo!r}")
    if total_timesteps < 1:
        raise RLConfigError(f"total_timesteps must be >= 1, got {total_timesteps}")
    if n_envs < 1:
        raise RLConfigError(f"n_envs must be >= 1, got {n_envs}")
    if tensorboard is not None and importlib.util.find_spec("tensorboard") is None:
        raise RLConfigError("--tensorboard needs the tensorboard package (pip install tensorboard)")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise RLConfigError(f"the output folder {out} is a file; give a folder")
    check_output_path(out / POLICY_FILE, "the output folder's policy file")
    robot = coman()
    if bc_init is not None and settings.action != "posture":
        raise RLConfigError(
            "behaviour cloning teaches posture actions; for the residual action the network's start is the zero "
            "action (zero_init), for the full action clone it yourself"
        )
    teacher = _teacher(bc_init, fams, robot)

    t0 = time.perf_counter()
    kwargs = env_kwargs(settings)
    venv = make_vec_env(fams, kwargs, n_envs, seed)
    try:
        model = algorithm_class(algo)(
            "MlpPolicy",
            venv,
            seed=seed,
            device="cpu",
            verbose=0,
            tensorboard_log=None if tensorboard is None else str(tensorboard),
            **algorithm_kwargs(algo, settings.to_dict()),
        )
        if settings.zero_init:
            zero_last_layer(model)
        evaluator = FixedTaskEvaluator(fams, kwargs, settings.eval_tasks) if settings.eval_tasks else None
        config = {
            "total_timesteps": int(total_timesteps),
            "seed": int(seed),
            "n_envs": int(n_envs),
            "bc": None if teacher is None else (bc_init if isinstance(bc_init, str) else "callable"),
            "settings": settings.to_dict(),
        }
        meta: dict[str, Any] = {
            "algo": algo, "action": settings.action, "families": fams, "robot": robot.name, "config": config
        }  # fmt: skip
        if evaluator is not None and settings.baselines:
            meta["baselines"] = evaluator.baselines()
        bc_stats = None
        if teacher is not None:
            if evaluator is not None:
                meta["eval_before_bc"] = evaluator(lambda o: model.predict(o, deterministic=True)[0])
            obs, act = teacher_pairs(teacher, fams, settings.bc_tasks, seed, robot)
            bc_stats = behaviour_clone(
                model, obs, act, epochs=settings.bc_epochs, learning_rate=settings.bc_learning_rate, seed=seed
            )
            meta["bc"] = bc_stats.to_dict()
        every = settings.curve_every or (settings.n_steps * n_envs if algo == "ppo" else 256)
        callback = CurveCallback(out / CURVE_FILE, every, evaluator, settings.eval_every, meta, settings.time_limit_s)
        setup = time.perf_counter() - t0
        t1 = time.perf_counter()
        model.learn(total_timesteps=int(total_timesteps), callback=callback, progress_bar=progress)
        learn = time.perf_counter() - t1
    finally:
        venv.close()
    meta["timing"] = {"setup_time_s": setup, "learn_time_s": learn, "steps_per_s": model.num_timesteps / learn}
    callback.meta = meta
    callback._write()
    model_path, sidecar_path = save_policy(model, out, meta)
    plot_curve(callback.document(), out / FIGURE_FILE)
    return RLResult(
        out_dir=out,
        model_path=model_path,
        sidecar_path=sidecar_path,
        curve_path=out / CURVE_FILE,
        figure_path=out / FIGURE_FILE,
        algo=algo,
        families=fams,
        total_timesteps=int(model.num_timesteps),
        setup_time_s=setup,
        learn_time_s=learn,
        steps_per_s=model.num_timesteps / learn,
        curve=callback.points,
        evaluations=callback.evaluations,
        bc=bc_stats,
        stopped_early=callback.stopped_early,
        baselines=meta.get("baselines"),
        model=model,
    )
