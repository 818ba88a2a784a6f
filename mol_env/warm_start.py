"""`mol_env/WarmStart-v0`: choose the initial guess of the vector-based posture solver, one solve per episode."""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from mol_env.encoding import OBS_SIZE, bounded_encoding, reference_point
from mol_env.guess import action_to_guess, guess_layout
from mol_env.options import reset_task
from mol_env.reference import OBS_BOUND, FamilyReference
from solvers.errors import MolEnvError
from solvers.nlp.objective import Variant
from solvers.problem import PostureProblem
from solvers.robots.model import RobotModel, coman
from solvers.solution import Solution
from solvers.tasks.sampling import RangeSetting, TaskSampler
from solvers.tasks.task import Task


class WarmStartEnv(gym.Env):
    """The warm-start problem as a one-step episode: see a task, propose an initial guess, get the solve's cost.

    ## Description
    Each episode draws a task from a task family (`solvers.tasks.sampling.TaskSampler`: random contact points,
    surface tilts, frame yaws, μ, stair and wall geometry around one of the six canonical tasks). The agent
    answers with a normalised initial guess; the vector-based solver (`solvers.PostureProblem`, IPOPT) runs from
    it, and the reward is the solve's success, minus its cost (IPOPT iterations, optionally wall time) and its
    objective's gap to the best-known optimum of that task. A policy that maximises it is a learned
    warm-starter.

    ## Action Space
    `Box(-1, 1, (n,), float32)`, n = 33 (or 33 + 3 per contact limb with `predict_forces=True`): the base
    position, two raw torso axes and the 8 segment directions, decoded by `mol_env.guess.action_to_guess`
    (unit vectors re-projected, the torso frame orthonormalised by Gram–Schmidt; the zero action is an upright
    torso H/2 above the contacts with hanging limbs). Actions outside [-1, 1] are clipped; NaN or inf raise
    `ValueError`.

    ## Observation Space
    `Box(-10, 10, (59,), float32)`: the task encoding `mol_env.encoding.encode_task` (lengths by the robot's
    height H, targets relative to the mean of the contact targets), per limb in the order rleg, lleg, rarm,
    larm, then the reference point:

    | block | size | content |
    |---|---|---|
    | `<limb>.mode` | 3 | one-hot: free, reach, contact |
    | `<limb>.target` | 3 | (P − reference) / H |
    | `<limb>.normal` | 3 | Nz, the outward surface normal (world) |
    | `<limb>.tangent` | 3 | Nx, the sagittal ("toe") direction on the surface (world) |
    | `<limb>.friction` | 1 | μ |
    | `<limb>.patch` | 1 | 1 for a patch contact (a sole), else 0 |
    | `reference` | 3 | reference point / H (world) |

    ## Rewards
    `reward = success_reward·[success] − failure_penalty·[failure] − iteration_cost·iterations
    − time_cost·(solve time [ms]) − gap_cost·gap`, with gap = objective − best-known objective (≥ 0, in the
    normalised units of eq. 8; 0 on failure, which the penalty covers). Each term is in `info` as
    `reward_success`, `reward_failure`, `reward_iterations`, `reward_time`, `reward_gap`.

    Best-known objective: the better of this solve and a reference solve of the same task warm-started from the
    family's nominal optimum (the best of `reference_starts` random starts on the canonical task, solved once
    per environment instance). Cost: those starts once (≈ 0.1–0.3 s), then one warm solve per episode
    (≈ 10 iterations, a few ms). `gap_cost=0` skips both.

    ## Starting State
    A task drawn with `self.np_random` (seed it with `reset(seed=...)`), or `options={"task": task}` with a
    task of the family's structure.

    ## Episode End
    Always after one step (`terminated=True`); never truncated. A solver failure is a status and a finite
    penalty, never an exception.

    ## Arguments
    `family` (one of the six canonical task names), `ranges` ("default", "wide", "held_out"), `variant` ("I",
    "II", "III"), `robot` (default `coman()`), the reward weights `success_reward=1.0`, `failure_penalty=1.0`,
    `iteration_cost=0.01`, `time_cost=0.0` (off: wall time is noisy), `gap_cost=10.0`, `predict_forces=False`,
    `reference_starts=5`, `render_mode` (None or "rgb_array": the solved posture).

    `info`: every reward term, `status`, `success`, `iterations`, `objective`, `best_known_objective`, `gap`,
    `constraint_violation` (largest, normalised), `task` (its name). The wall time is left out of `info` so that
    a step is deterministic under a seed (with `time_cost > 0` the reward is not); `env.unwrapped.last_solution`
    is the full `Solution`, `solve_time_s` included.

    ## Version History
    * v0: initial version.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 1}

    def __init__(
        self,
        family: str = "standing",
        ranges: RangeSetting = "default",
        variant: Variant = "II",
        robot: RobotModel | None = None,
        *,
        success_reward: float = 1.0,
        failure_penalty: float = 1.0,
        iteration_cost: float = 0.01,
        time_cost: float = 0.0,
        gap_cost: float = 10.0,
        predict_forces: bool = False,
        reference_starts: int = 5,
        render_mode: str | None = None,
    ) -> None:
        weights = {
            "success_reward": success_reward,
            "failure_penalty": failure_penalty,
            "iteration_cost": iteration_cost,
            "time_cost": time_cost,
            "gap_cost": gap_cost,
        }
        for key, value in weights.items():
            if not np.isfinite(value) or value < 0:
                raise MolEnvError(f"{key} must be a finite number >= 0, got {value!r}")
        if render_mode not in (None, "rgb_array"):
            raise MolEnvError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if reference_starts < 1:
            raise MolEnvError(f"reference_starts must be >= 1, got {reference_starts}")
        self.family, self.ranges, self.variant = family, ranges, variant
        self.robot = robot or coman()
        self.sampler = TaskSampler(family, ranges, self.robot)
        self.weights = weights
        self.predict_forces, self.reference_starts = predict_forces, reference_starts
        self.render_mode = render_mode
        self._problem: PostureProblem | None = None
        self._reference: FamilyReference | None = None
        self.task: Task | None = None
        self.last_solution: Solution | None = None
        n_actions = guess_layout(self.problem.stages[0].nlp, predict_forces).size
        self.action_space = spaces.Box(-1.0, 1.0, (n_actions,), np.float32)
        self.observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, (OBS_SIZE,), np.float32)

    # CasADi objects are built in each process that uses the env, never pickled
    def __getstate__(self) -> dict[str, Any]:
        return {**self.__dict__, "_problem": None, "_reference": None}

    @property
    def problem(self) -> PostureProblem:
        """The solver, built once per process on first use."""
        if self._problem is None:
            self._problem = PostureProblem(self.robot, self.sampler.nominal, variant=self.variant)
        return self._problem

    def _observation(self) -> np.ndarray:
        return self._task_code.copy()

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        task = self.sampler.episode_task(self.np_random, reset_task(options))
        self._task_code = bounded_encoding(task, OBS_BOUND, self.robot.height)
        self.task, self.last_solution = task, None
        return self._observation(), {"task": task.name}

    def decode_action(self, action: Any) -> np.ndarray:
        """The solver's first-stage initial vector of `action` (for the current task)."""
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if not np.all(np.isfinite(a)):
            raise ValueError("the action has NaN or inf; actions are finite numbers in [-1, 1]")
        if self.task is None:
            raise MolEnvError("call reset() before step()")
        nlp = self.problem.stages[0].nlp
        return action_to_guess(a, nlp, self.robot, reference_point(self.task), guess_layout(nlp, self.predict_forces))

    @property
    def reference(self) -> FamilyReference:
        """The family's reference optima (`mol_env.reference`), built once per process on first use."""
        if self._reference is None:
            self._reference = FamilyReference(self.problem, self.sampler, self.reference_starts)
        return self._reference

    def best_known_objective(self, sol: Solution) -> float:
        """min(this solve's objective, the reference solve's) for the current task; see "Rewards"."""
        assert self.task is not None
        candidates = [s.objective for s in (sol, self.reference.optimum(self.task)) if s.success]
        return min(candidates) if candidates else float("nan")

    def reward_terms(self, sol: Solution) -> tuple[dict[str, float], float, float]:
        """The reward terms of a solve of the current task (whatever its start), the best-known objective and
        the gap; `sum(terms.values())` is the reward."""
        w = self.weights
        best = self.best_known_objective(sol) if w["gap_cost"] > 0 else float("nan")
        gap = max(0.0, sol.objective - best) if sol.success and np.isfinite(best) else 0.0
        terms = {
            "reward_success": w["success_reward"] * float(sol.success),
            "reward_failure": -w["failure_penalty"] * float(not sol.success),
            "reward_iterations": -w["iteration_cost"] * float(sol.iterations),
            "reward_time": -w["time_cost"] * sol.solve_time_s * 1e3,
            "reward_gap": -w["gap_cost"] * gap,
        }
        return terms, best, gap

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        x0 = self.decode_action(action)
        assert self.task is not None
        sol = self.problem.solve(task=self.task, init=x0)
        self.last_solution = sol
        terms, best, gap = self.reward_terms(sol)
        reward = float(sum(terms.values()))
        info = {
            **terms,
            "status": sol.status,
            "success": bool(sol.success),
            "iterations": int(sol.iterations),
            "objective": _finite(sol.objective),
            "best_known_objective": _finite(best),
            "gap": float(gap),
            "constraint_violation": _finite(sol.max_residual),
            "task": self.task.name,
        }
        return self._observation(), reward, True, False, info

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        from mol_env.render import posture_rgb_array

        sol = self.last_solution
        if sol is None:
            if self.task is None:
                raise MolEnvError("call reset() before render()")
            sol = self.problem.solve(task=self.task, init=self.decode_action(np.zeros(self.action_space.shape)))
        return posture_rgb_array(sol)


def _finite(x: float, fallback: float = 1e9) -> float:
    """`x` as a Python float, with NaN/inf replaced by a large finite number (info stays finite)."""
    return float(x) if np.isfinite(x) else fallback
