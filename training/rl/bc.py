"""Behaviour cloning for the RL warm-start baseline: pre-train the policy's mean action on a teacher's actions.

    teacher = NominalTeacher(["standing"])                 # teacher(task) -> action (33 numbers in [-1, 1])
    obs, act = teacher_pairs(teacher, ["standing"], n_tasks=64, seed=0)
    stats = behaviour_clone(model, obs, act, epochs=30)   # stats.loss_before > stats.loss_after

A teacher is any callable `teacher(task) -> action` in WarmStart-v0's posture-only action layout. The
supervised warm-start network provides one as `mol_env.guess.guess_to_action` of its predicted vector;
`NominalTeacher` is the family's nominal optimum (the best of a few random starts on the canonical task,
`mol_env.reference.FamilyReference`), the same action for every task of a family (decoded relative to each
task's reference point, so the base follows the contacts).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from mol_env.encoding import bounded_encoding, reference_point
from mol_env.guess import guess_layout, guess_to_action
from mol_env.reference import OBS_BOUND, FamilyReference
from solvers.problem import PostureProblem
from solvers.robots.model import RobotModel, coman
from solvers.tasks.sampling import TaskSampler
from solvers.tasks.task import Task
from training.errors import RLConfigError
from training.pretrained import learned_provider
from training.rl.env import POSTURE_ACTION_SIZE

Teacher = Callable[[Task], np.ndarray]
BC_SEED = 2_000_003  # tasks of the behaviour-cloning set: rng([BC_SEED, seed, family index])


@dataclass(frozen=True)
class BCStats:
    """What behaviour cloning did: mean squared error of the mean action (per action entry) before and after,
    on the training pairs, the number of pairs and epochs, and the wall time [s]."""

    loss_before: float
    loss_after: float
    n_pairs: int
    epochs: int
    time_s: float

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


class NominalTeacher:
    """`teacher(task)`: the action of the nominal optimum of the task's family (module docstring).

    Args:
        families: the families it knows.
        robot: the robot (default `coman()`).
        starts: random starts of the nominal solve per family (>= 1).
    """

    def __init__(self, families: Sequence[str], robot: RobotModel | None = None, starts: int = 5) -> None:
        self.robot = robot or coman()
        self.actions: dict[str, np.ndarray] = {}
        for fam in families:
            sampler = TaskSampler(fam, robot=self.robot)
            problem = PostureProblem(self.robot, sampler.nominal, variant="II")
            nominal = FamilyReference(problem, sampler, starts).nominal
            nlp = problem.stages[0].nlp
            self.actions[fam] = guess_to_action(
                nominal.x, nlp, self.robot, reference_point(sampler.nominal), guess_layout(nlp)
            ).astype(np.float32)

    def __call__(self, task: Task) -> np.ndarray:
        fam = task.extra.get("family", task.name) if task.extra else task.name
        if fam not in self.actions:
            raise RLConfigError(f"the nominal teacher knows the families {sorted(self.actions)}, not {fam!r}")
        return self.actions[fam].copy()


class NetworkTeacher:
    """`teacher(task)`: the supervised warm-start network's posture for the task (`training.guessers`), as the
    posture-only WarmStart-v0 action (`mol_env.guess.guess_to_action` on its stage-II reading).

    Args:
        learned: a `LearnedGuesser` (default: the shipped network, `training.pretrained.learned_provider`).
        robot: the robot (default `coman()`).
    """

    def __init__(self, learned: Any = None, robot: RobotModel | None = None) -> None:
        self.robot = robot or coman()
        self.learned = learned if learned is not None else learned_provider(self.robot)
        self._problems: dict[Any, PostureProblem] = {}  # task structure -> variant-II problem (its layout)

    def __call__(self, task: Task) -> np.ndarray:
        problem = self._problems.get(task.structure)
        if problem is None:
            problem = self._problems.setdefault(task.structure, PostureProblem(self.robot, task, variant="II"))
        nlp = problem.stages[0].nlp
        x = self.learned.guesses(problem, task)[0].x  # the posture blocks, copied into stage II's layout
        return guess_to_action(x, nlp, self.robot, reference_point(task), guess_layout(nlp)).astype(np.float32)


def teacher_pairs(
    teacher: Teacher, families: Sequence[str], n_tasks: int, seed: int, robot: RobotModel | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(observations (N, 59), actions (N, 33)) float32 for `n_tasks` sampled tasks per family ("default" ranges),
    observed as WarmStart-v0 does; the teacher's actions are checked (shape, finite) and clipped to [-1, 1]."""
    robot = robot or coman()
    obs, act = [], []
    for i, fam in enumerate(families):
        sampler, rng = TaskSampler(fam, robot=robot), np.random.default_rng([BC_SEED, seed, i])
        for _ in range(n_tasks):
            task = sampler.sample(rng)
            a = np.asarray(teacher(task), dtype=np.float64).reshape(-1)
            if a.shape != (POSTURE_ACTION_SIZE,) or not np.all(np.isfinite(a)):
                raise RLConfigError(
                    f"a teacher must return {POSTURE_ACTION_SIZE} finite numbers (the posture-only action), "
                    f"got shape {a.shape}"
                )
            obs.append(bounded_encoding(task, OBS_BOUND, robot.height))
            act.append(np.clip(a, -1.0, 1.0))
    return np.asarray(obs, dtype=np.float32), np.asarray(act, dtype=np.float32)


def mean_action(policy: Any, obs: Any) -> Any:
    """The policy's deterministic action as a differentiable torch tensor: the Gaussian mean (PPO, before
    clipping) or the squashed mean (SAC's actor)."""
    if hasattr(policy, "actor"):  # SAC
        return policy.actor(obs, deterministic=True)
    return policy.get_distribution(obs).distribution.mean


def behaviour_clone(
    model: Any,
    observations: np.ndarray,
    actions: np.ndarray,
    epochs: int = 30,
    batch_size: int = 64,
    learning_rate: float = 1e-3,
    seed: int = 0,
) -> BCStats:
    """Regress the policy's mean action on `actions` (mean squared error, Adam) for `epochs` passes.

    Only the actor's weights move (the critic gets no gradient); the algorithm's own optimiser is untouched.
    """
    import time

    import torch as th

    if epochs < 0 or batch_size < 1 or not learning_rate > 0:
        raise RLConfigError("behaviour cloning needs epochs >= 0, batch_size >= 1 and learning_rate > 0")
    t0 = time.perf_counter()
    policy = model.policy
    device = policy.device
    x = th.as_tensor(observations, dtype=th.float32, device=device)
    y = th.as_tensor(actions, dtype=th.float32, device=device)
    params = list(policy.actor.parameters()) if hasattr(policy, "actor") else list(policy.parameters())
    opt = th.optim.Adam(params, lr=learning_rate)
    gen = th.Generator().manual_seed(seed)

    def loss_all() -> float:
        with th.no_grad():
            return float(th.mean((mean_action(policy, x) - y) ** 2))

    policy.set_training_mode(True)
    before = loss_all()
    for _ in range(epochs):
        perm = th.randperm(len(x), generator=gen)
        for start in range(0, len(x), batch_size):
            idx = perm[start : start + batch_size]
            loss = th.mean((mean_action(policy, x[idx]) - y[idx]) ** 2)
            opt.zero_grad()
            loss.backward()
            opt.step()
    policy.set_training_mode(False)
    return BCStats(before, loss_all(), len(x), epochs, time.perf_counter() - t0)
