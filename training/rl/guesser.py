"""A trained policy as a warm start: `PolicyGuesser` (a `solvers.starts.GuessProvider`) and `action_guess`.

guesser = PolicyGuesser.load("model_rl/")     # checks the sidecar (training.rl.io)
sol = problem.solve(task=task, init=guesser, seed=0)   # solvers.starts: random fallback on failure
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from mol_env.encoding import bounded_encoding, reference_point
from mol_env.guess import action_to_guess, guess_layout
from mol_env.reference import OBS_BOUND
from solvers.errors import GuessUnavailableError
from solvers.problem import PostureProblem
from solvers.robots.model import RobotModel, coman
from solvers.starts import InitialGuess
from solvers.tasks.task import Task
from training.rl.io import load_policy


class PolicyGuesser:
    """A trained policy as a `solvers.starts.GuessProvider`: `problem.solve(task=task, init=guesser)`.

    `guesses(problem, task)` encodes `task` as WarmStart-v0 observes it, runs the policy deterministically and
    decodes the action (`mol_env.guess.action_to_guess`) for the problem's first stage: stage II for variants II
    and III (so a variant III solve then goes on to stage I), the joint-limited stage for variant I. It returns
    one primal `InitialGuess(x, source="rl")`; the solver's random fallback covers a failed start.

    Args:
        model: an SB3 model with `predict` (from `train_rl` or `load_policy`).
        sidecar: its sidecar (for the robot's name; None skips the robot check).
    """

    def __init__(self, model: Any, sidecar: dict[str, Any] | None = None, stage: int = 0) -> None:
        self.model, self.sidecar, self.stage = model, sidecar or {}, stage

    @classmethod
    def load(
        cls, model_dir: str | Path, robot: RobotModel | None = None, check_versions: bool = True, stage: int = 0
    ) -> PolicyGuesser:
        """The policy saved in `model_dir`, checked against `robot` (default `coman()`) and this code
        (`training.rl.io.read_sidecar`; `PolicyMismatchError` on a mismatch); nothing is unpickled. `stage`: the
        stage its actions are decoded for (0 the first; -1 the last, which skips stage II of variant III)."""
        model, side = load_policy(model_dir, (robot or coman()).name, check_versions)
        return cls(model, side, stage)

    def action(self, task: Task, robot: RobotModel | None = None) -> np.ndarray:
        """The policy's deterministic action (33 numbers in [-1, 1]) for `task`."""
        robot = robot or coman()
        obs = bounded_encoding(task, OBS_BOUND, robot.height)
        action, _ = self.model.predict(obs, deterministic=True)
        return np.clip(np.asarray(action, dtype=np.float64).reshape(-1), -1.0, 1.0)

    def guesses(self, problem: PostureProblem, task: Task) -> list[InitialGuess]:
        """[the policy's start for `task`] on `problem`'s first stage (class docstring)."""
        robot = problem.robot
        if self.sidecar.get("robot", robot.name) != robot.name:
            raise GuessUnavailableError(
                f"the policy was trained for robot {self.sidecar['robot']!r}, the problem is for {robot.name!r}"
            )
        if getattr(problem, "model", "vector") != "vector":
            raise GuessUnavailableError("the RL policy proposes vector-model starts; the problem uses another model")
        return [action_guess(problem, task, self.action(task, robot), "rl", self.stage)]


def action_guess(problem: PostureProblem, task: Task, action: np.ndarray, source: str, stage: int = 0) -> InitialGuess:
    """The `InitialGuess` of a posture-only WarmStart-v0 `action` for `task` on `problem`'s stage `stage` (0:
    the first; -1: the last, for variant III the joint-limited stage, which then skips stage II)."""
    nlp = problem.stages[stage].nlp
    x = action_to_guess(np.asarray(action, dtype=float), nlp, problem.robot, reference_point(task), guess_layout(nlp))
    return InitialGuess(x, source=source)
