"""WarmStart-v0's actions on a learned start: a bounded correction of a base provider's guess, or a whole start.

    base = BaseStart("learned", robot)                   # any guess provider, or a registered provider's name
    guesses = residual_guesses(base, problem, task, action, scale=1.0)   # action (33,) in [-1, 1]
    guesses = full_guesses(base, problem, task, action, bound=3.0)       # action (n_x + n_g + n_x,) in [-1, 1]
    sol = problem.solve(task=task, init=guesses, seed=seed)             # the same path as init="learned"

Both read the base provider's target statistics, `base.target_statistics(problem, task)` (the supervised
network's, `training.guessers.LearnedGuesser`): per entry of the joint-limited stage's x, lam_g and lam_x, the
mean and standard deviation of the optima it was trained on. A provider without them has unit scales (residual)
and cannot serve the full action.

* **residual** (`RESIDUAL_SIZE` = 33 numbers, the posture blocks of `RESIDUAL_BLOCKS` in that order: base,
  torso axes e1 and e2, the two segment directions of each limb): every candidate of the base provider gets
  x[block] += scale · a · std[block], then the posture is re-projected (`mol_env.projection`: unit segments, an
  orthonormal torso, the knee/elbow axes re-orthogonalised). The other entries (forces, torques, knee axes) and
  the multipliers are the base's, as it provides them. A zero action leaves every candidate untouched, so the
  solve is exactly `problem.solve(task, init=base, seed=seed)`.
* **full** (`full_size` numbers, padded to the largest family's when several share one env): the joint-limited
  stage's [x, lam_g, lam_x] standardised per entry as the network's targets are, value = mean + bound · a · std;
  x is projected. A family uses the first n_x + n_g + n_x entries and ignores the rest. The zero action is the
  mean optimum of the family's training set (not the network's answer for this task).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mol_env.projection import project_vector
from solvers.errors import GuessUnavailableError, MolEnvError
from solvers.problem import PostureProblem
from solvers.robots.model import LIMB_NAMES, RobotModel
from solvers.starts import InitialGuess, candidates_of, named_provider
from solvers.tasks.task import Task

RESIDUAL_BLOCKS: tuple[str, ...] = ("b", "e1", "e2", *(f"{n}.{s}" for n in LIMB_NAMES for s in ("x1", "x2")))
RESIDUAL_SIZE = 3 * len(RESIDUAL_BLOCKS)  # 33
Stats = tuple[dict[str, np.ndarray | None], dict[str, np.ndarray | None]]


class BaseStart:
    """The base provider of the residual and full actions.

    Args:
        base: a guess provider (anything with `guesses(problem, task)`) or the name of a registered one
            ("learned": the shipped network, `solvers.starts.named_provider`).
        robot: the robot its problems are for (a named provider is loaded for it).
    """

    def __init__(self, base: Any, robot: RobotModel) -> None:
        self.name = base if isinstance(base, str) else str(getattr(base, "source", type(base).__name__))
        try:
            self.provider = named_provider(base, robot) if isinstance(base, str) else base
        except GuessUnavailableError as e:
            raise MolEnvError(f"the base start {self.name!r} cannot serve robot {robot.name!r}: {e}") from None
        if not callable(getattr(self.provider, "guesses", None)):
            raise MolEnvError(f"base must be a guess provider with guesses(problem, task), got {base!r}")

    def guesses(self, problem: PostureProblem, task: Task) -> list[InitialGuess]:
        """The base's finite candidates for `task` (`solvers.starts.candidates_of`, which drops NaN ones)."""
        return candidates_of(self.provider, problem, task)[0]

    def statistics(self, problem: PostureProblem, task: Task) -> Stats | None:
        """(mean, std) of {"x", "lam_g", "lam_x"} in the layout of `problem`'s stage that the base predicts, or
        None when the base has no target statistics for it."""
        fn = getattr(self.provider, "target_statistics", None)
        return None if fn is None else fn(problem, task)


def _checked(action: Any, size: int, what: str) -> np.ndarray:
    a = np.asarray(action, dtype=np.float64).reshape(-1)
    if a.shape[0] < size:
        raise MolEnvError(f"a {what} action has at least {size} numbers, got shape {np.shape(action)}")
    if not np.all(np.isfinite(a)):
        raise ValueError("the action has NaN or inf; actions are finite numbers in [-1, 1]")
    return np.clip(a, -1.0, 1.0)


def _stage_variables(problem: PostureProblem, n_x: int) -> Any:
    for stage in problem.stages:
        if stage.nlp.n_variables == n_x:
            return stage.nlp.variables
    raise MolEnvError(f"no stage of this problem has {n_x} variables")


def residual_guesses(
    base: BaseStart, problem: PostureProblem, task: Task, action: Any, scale: float = 1.0
) -> list[InitialGuess]:
    """The base's candidates for `task`, each corrected by the residual `action` (module docstring)."""
    a = _checked(action, RESIDUAL_SIZE, "residual")[:RESIDUAL_SIZE]
    guesses = base.guesses(problem, task)
    if not np.any(a):
        return guesses
    stats = base.statistics(problem, task)
    out = []
    for g in guesses:
        x = np.asarray(g.x, dtype=float)
        V = _stage_variables(problem, x.size)
        std = None if stats is None else stats[1]["x"]
        if std is not None and std.size != x.size:  # statistics of another stage: unit scales
            std = None
        dx = np.zeros_like(x)
        for i, block in enumerate(RESIDUAL_BLOCKS):
            sl = V[block]
            dx[sl] = scale * a[3 * i : 3 * i + 3] * (1.0 if std is None else std[sl])
        out.append(InitialGuess(project_vector(x + dx, V), g.lam_g, g.lam_x, source=g.source))
    return out


def full_size(stats: Stats) -> int:
    """The full action's size for a stage with these statistics: n_x + n_g + n_x (n_x without multipliers)."""
    return sum(v.size for v in stats[0].values() if v is not None)


def full_guesses(
    base: BaseStart, problem: PostureProblem, task: Task, action: Any, bound: float = 3.0, source: str = "full"
) -> list[InitialGuess]:
    """[the start that the full `action` encodes for `task`] (module docstring)."""
    stats = base.statistics(problem, task)
    if stats is None:
        raise MolEnvError(f"the full action needs a base with target statistics; {base.name!r} has none")
    mean, std = stats
    a = _checked(action, full_size(stats), "full")
    values: dict[str, np.ndarray | None] = {}
    start = 0
    for key in ("x", "lam_g", "lam_x"):
        m, s = mean[key], std[key]
        if m is None or s is None:
            values[key] = None
            continue
        values[key] = m + bound * a[start : start + m.size] * s
        start += m.size
    x = values["x"]
    assert x is not None
    V = _stage_variables(problem, x.size)
    return [InitialGuess(project_vector(x, V), values["lam_g"], values["lam_x"], source=source)]
