"""A trained policy as a warm start: `PolicyGuesser` (a `solvers.starts.GuessProvider`) and `action_guess`.

guesser = PolicyGuesser.load("model_rl/")     # a train-rl folder: checks the sidecar (training.rl.io)
guesser = PolicyGuesser.load("ppo.zip", action="residual")   # any SB3 model.save() zip (PPO, A2C, SAC)
sol = problem.solve(task=task, init=guesser, seed=0)   # solvers.starts: random fallback on failure
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from mol_env.encoding import bounded_encoding, reference_point
from mol_env.guess import action_to_guess, guess_layout
from mol_env.reference import OBS_BOUND
from mol_env.start_actions import BaseStart, full_guesses, residual_guesses
from solvers.errors import GuessUnavailableError
from solvers.problem import PostureProblem
from solvers.robots.model import RobotModel, coman
from solvers.starts import InitialGuess
from solvers.tasks.task import Task
from training.errors import RLConfigError
from training.rl.io import load_plain_zip, load_policy

ACTIONS = ("posture", "residual", "full")


class PolicyGuesser:
    """A trained policy as a `solvers.starts.GuessProvider`: `problem.solve(task=task, init=guesser)`.

    `guesses(problem, task)` encodes `task` as WarmStart-v0 observes it, runs the policy deterministically and
    decodes the action as the env it was trained on does (`action`):

    * "posture" (`mol_env.guess.action_to_guess`): one primal start for the problem's first stage, stage II for
      variants II and III (a variant III solve then goes on to stage I), the joint-limited stage for variant I;
      a policy with forces (`predict_forces`, 33 + 3 per contact limb) is decoded with them;
    * "residual" (`mol_env.start_actions.residual_guesses`): the base network's candidates (with their
      multipliers) corrected by the action, for the stage the network predicts (variant III: the joint-limited
      stage, skipping stage II); a zero action is `init="learned"`;
    * "full" (`mol_env.start_actions.full_guesses`): the joint-limited stage's start with multipliers.

    Args:
        model: an SB3 model with `predict` (from `train_rl`, `load_policy` or `load_plain_zip`).
        sidecar: its sidecar (the robot's name, the action and its scales; None: a posture policy, no robot check).
        stage: the stage a posture action is decoded for (0 the first; -1 the last).
        action, base, residual_scale, full_bound: override the sidecar's (`base`: a provider or a registered name).
    """

    def __init__(
        self,
        model: Any,
        sidecar: dict[str, Any] | None = None,
        stage: int = 0,
        action: str | None = None,
        base: Any = None,
        residual_scale: float | None = None,
        full_bound: float | None = None,
    ) -> None:
        self.model, self.sidecar, self.stage = model, sidecar or {}, stage
        settings = self.sidecar.get("config", {}).get("settings", {})
        self.action_kind = action or self.sidecar.get("action", "posture")
        if self.action_kind not in ACTIONS:
            raise RLConfigError(f"action must be one of {list(ACTIONS)}, got {self.action_kind!r}")
        self.residual_scale = float(residual_scale if residual_scale is not None else settings.get("residual_scale", 1))
        self.full_bound = float(full_bound if full_bound is not None else settings.get("full_bound", 3.0))
        self._base_arg = base if base is not None else "learned"
        self._bases: dict[str, BaseStart] = {}
        self.source = "rl"

    @classmethod
    def load(
        cls,
        path: str | Path,
        robot: RobotModel | None = None,
        check_versions: bool = True,
        stage: int = 0,
        action: str | None = None,
        **overrides: Any,
    ) -> PolicyGuesser:
        """The policy of `path`: a folder of `mol-env train-rl` (its sidecar checked against `robot`, default
        `coman()`, and this code, `training.rl.io.read_sidecar`; `PolicyMismatchError` on a mismatch), or any
        SB3 `model.save()` zip (`training.rl.io.load_plain_zip`; then say its `action`, default "posture").
        Nothing is unpickled. `overrides`: base, residual_scale, full_bound (class docstring)."""
        p = Path(path)
        if p.is_file():
            model, side = load_plain_zip(p), {"action": action or "posture"}
        else:
            model, side = load_policy(p, (robot or coman()).name, check_versions)
        return cls(model, side, stage, action, **overrides)

    def base(self, robot: RobotModel) -> BaseStart:
        """The residual and full actions' base provider for `robot`, loaded once."""
        if robot.name not in self._bases:
            try:
                self._bases[robot.name] = BaseStart(self._base_arg, robot)
            except Exception as e:  # a base that cannot serve the robot: this start is unavailable
                raise GuessUnavailableError(str(e)) from None
        return self._bases[robot.name]

    def action(self, task: Task, robot: RobotModel | None = None) -> np.ndarray:
        """The policy's deterministic action (numbers in [-1, 1]) for `task`."""
        robot = robot or coman()
        obs = bounded_encoding(task, OBS_BOUND, robot.height)
        action, _ = self.model.predict(obs, deterministic=True)
        return np.clip(np.asarray(action, dtype=np.float64).reshape(-1), -1.0, 1.0)

    def guesses(self, problem: PostureProblem, task: Task) -> list[InitialGuess]:
        """The policy's start(s) for `task` on `problem` (class docstring)."""
        robot = problem.robot
        if self.sidecar.get("robot", robot.name) != robot.name:
            raise GuessUnavailableError(
                f"the policy was trained for robot {self.sidecar['robot']!r}, the problem is for {robot.name!r}"
            )
        if getattr(problem, "model", "vector") != "vector":
            raise GuessUnavailableError("the RL policy proposes vector-model starts; the problem uses another model")
        a = self.action(task, robot)
        if self.action_kind == "posture":
            return [action_guess(problem, task, a, self.source, self.stage)]
        if self.action_kind == "residual":
            out = residual_guesses(self.base(robot), problem, task, a, self.residual_scale)
        else:
            out = full_guesses(self.base(robot), problem, task, a, self.full_bound)
        return [InitialGuess(g.x, g.lam_g, g.lam_x, source=self.source) for g in out]


def action_guess(problem: PostureProblem, task: Task, action: np.ndarray, source: str, stage: int = 0) -> InitialGuess:
    """The `InitialGuess` of a posture WarmStart-v0 `action` for `task` on `problem`'s stage `stage` (0: the
    first; -1: the last, for variant III the joint-limited stage, which then skips stage II); an action of 33
    numbers plus 3 per contact limb carries the contact forces (`predict_forces=True`)."""
    nlp = problem.stages[stage].nlp
    a = np.asarray(action, dtype=float).reshape(-1)
    layout = guess_layout(nlp)
    with_forces = guess_layout(nlp, forces=True)
    if a.size == with_forces.size and a.size != layout.size:
        layout = with_forces
    elif a.size != layout.size:
        raise GuessUnavailableError(
            f"the policy's action has {a.size} numbers; this problem's posture action has {layout.size} "
            f"({with_forces.size} with forces)"
        )
    return InitialGuess(action_to_guess(a, nlp, problem.robot, reference_point(task), layout), source=source)
