"""`mol_env/Posture-v0`: walk the vector-based posture NLP's merit landscape, one bounded increment per step."""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from mol_env.encoding import OBS_SIZE, bounded_encoding
from mol_env.options import reset_task
from mol_env.projection import project_vector
from mol_env.reference import OBS_BOUND, FamilyReference
from solvers.errors import MolEnvError
from solvers.ipopt import violations
from solvers.nlp.base import PostureNLP, parameter_vector
from solvers.nlp.objective import Variant
from solvers.problem import PostureProblem
from solvers.robots.catalog import load_robot
from solvers.robots.model import RobotModel, coman
from solvers.solution import Solution
from solvers.tasks.sampling import RangeSetting, TaskSampler
from solvers.tasks.task import Task
from solvers.vector.initial import random_initial_guess

POSTURE_BLOCKS = ("b", "e1", "e2", "e3")


class PostureEnv(gym.Env):
    """The posture optimisation itself as an environment: the state is the solver's iterate.

    ## Description
    Each episode draws a task from a task family (`solvers.tasks.sampling.TaskSampler`) and a random start of the
    vector-based NLP (variant II, or I with joint limits; `solvers.vector.initial.random_initial_guess`). Each step
    adds a bounded increment to every decision variable, projects the segment vectors back onto the unit sphere,
    the torso frame onto the orthonormal frames (and, in variant I, the knee/elbow axis y1 onto x1's normal plane,
    with z1 = x1 × y1), and pays the decrease of the merit function objective + penalty × constraint
    violation, evaluated with the CasADi expressions the solver itself uses. No IPOPT call is made per step.

    ## Action Space
    `Box(-1, 1, (n,), float32)`, n the number of decision variables of the family's NLP (variant II: 72 for
    standing, 78 for the quadrupeds and stairs_walls; `env.unwrapped.nlp.variables` names the blocks). The
    increment is `step_size · a` in the normalised units of the NLP (lengths by H, forces by M g, torques by
    M g H). NaN or inf raise `ValueError`.

    ## Observation Space
    `Box(-10, 10, (n + 59,), float32)`: the current decision vector (clipped to ±10 in the observation; the state
    itself is not clipped: the NLP bounds the base to ±50 H and every other variable to ±10), then the task encoding
    `mol_env.encoding.encode_task`, per limb in the order rleg, lleg, rarm, larm, then the reference point:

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
    `reward = merit(before) − merit(after)`, merit = f + penalty · (Σ constraint violations + Σ bound
    violations), f the normalised objective of eq. 8. `info` carries `merit`, `objective`, `violation` (the
    sum), `max_violation`, `penalty_term`, `optimum_objective` and `distance_to_optimum` (the largest absolute
    difference of the base and torso axes to the optimum's, normalised), `optimum_success` and `task` (its name);
    with `info_objects=True` also `task_object` (the `Task`).

    ## Starting State
    A task and a random start drawn with `self.np_random`, or `options={"task": task}`. The optimum that
    `terminated` and `distance_to_optimum` refer to is the family's reference optimum of the task
    (`mol_env.reference`: one warm-started IPOPT solve per reset from the family's nominal optimum, a few ms;
    the nominal one costs `reference_starts` random starts once per instance), the same as WarmStart-v0's.

    ## Episode End
    `terminated` when the iterate is feasible (max violation ≤ `feasibility_tol`) and its objective at most
    `optimality_tol` above the reference optimum's (a better optimum terminates too); `truncated` by
    `max_episode_steps` (200 as registered).

    ## Arguments
    `family`, `ranges` ("default", "wide", "held_out"), `variant` ("II" or "I"; "III" is two solves, not one
    landscape), `robot` (a `RobotModel` or a name of `solvers.robots.catalog.load_robot`, default `coman()`),
    `step_size=0.05`, `penalty=10.0`, `feasibility_tol=1e-3`, `optimality_tol=1e-3`, `reference_starts=5`,
    `info_objects=False`, `render_mode` (None or "rgb_array").

    ## Version History
    * v0: initial version.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(
        self,
        family: str = "standing",
        ranges: RangeSetting = "default",
        variant: Variant = "II",
        robot: RobotModel | str | None = None,
        *,
        step_size: float = 0.05,
        penalty: float = 10.0,
        feasibility_tol: float = 1e-3,
        optimality_tol: float = 1e-3,
        reference_starts: int = 5,
        info_objects: bool = False,
        render_mode: str | None = None,
    ) -> None:
        if variant not in ("I", "II"):
            raise MolEnvError(
                f"Posture-v0 walks one NLP: variant must be 'II' or 'I' (with joint limits), got {variant!r}"
            )
        if reference_starts < 1:
            raise MolEnvError(f"reference_starts must be >= 1, got {reference_starts}")
        for key, value in {
            "step_size": step_size,
            "penalty": penalty,
            "feasibility_tol": feasibility_tol,
            "optimality_tol": optimality_tol,
        }.items():
            if not np.isfinite(value) or value <= 0:
                raise MolEnvError(f"{key} must be a finite number > 0, got {value!r}")
        if render_mode not in (None, "rgb_array"):
            raise MolEnvError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.family, self.ranges, self.variant = family, ranges, variant
        self.reference_starts = reference_starts
        self.robot = load_robot(robot) if isinstance(robot, str) else robot or coman()
        self.sampler = TaskSampler(family, ranges, self.robot)
        self.info_objects = bool(info_objects)
        self.step_size, self.penalty = step_size, penalty
        self.feasibility_tol, self.optimality_tol = feasibility_tol, optimality_tol
        self.render_mode = render_mode
        self._problem: PostureProblem | None = None
        self._reference: FamilyReference | None = None
        self.task: Task | None = None
        self.x = np.zeros(0)
        self.optimum: Solution | None = None
        n = self.nlp.n_variables
        self.action_space = spaces.Box(-1.0, 1.0, (n,), np.float32)
        self.observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, (n + OBS_SIZE,), np.float32)

    def __getstate__(self) -> dict[str, Any]:  # CasADi objects are rebuilt in each process
        return {**self.__dict__, "_problem": None, "_reference": None}

    @property
    def problem(self) -> PostureProblem:
        if self._problem is None:
            self._problem = PostureProblem(self.robot, self.sampler.nominal, variant=self.variant)
        return self._problem

    @property
    def reference(self) -> FamilyReference:
        """The family's reference optima (`mol_env.reference`), built once per process on first use."""
        if self._reference is None:
            self._reference = FamilyReference(self.problem, self.sampler, self.reference_starts)
        return self._reference

    @property
    def nlp(self) -> PostureNLP:
        return self.problem.stages[0].nlp

    def _evaluate(self, x: np.ndarray) -> dict[str, float]:
        f, viol = violations(self.problem.stages[0], x, self._p)
        total = float(viol.sum())
        return {
            "objective": f,
            "violation": total,
            "max_violation": float(viol.max(initial=0.0)),
            "penalty_term": self.penalty * total,
            "merit": f + self.penalty * total,
        }

    def _project(self, x: np.ndarray) -> np.ndarray:
        """Segment vectors back onto the unit sphere (hanging where degenerate), the torso frame orthonormal, and
        in variant I y1 ⟂ x1 with z1 = x1 × y1 (`mol_env.projection.project_vector`)."""
        return project_vector(x, self.nlp.variables)

    def _observation(self) -> np.ndarray:
        obs = np.concatenate([self.x, self._task_code])
        return np.clip(obs, -OBS_BOUND, OBS_BOUND).astype(np.float32)

    def _info(self, ev: dict[str, float]) -> dict[str, Any]:
        assert self.optimum is not None and self.optimum.x is not None
        V = self.nlp.variables
        dist = max(float(np.abs(V.get(self.x, k) - V.get(self.optimum.x, k)).max()) for k in POSTURE_BLOCKS)
        return {
            **ev,
            "optimum_objective": float(self.optimum.objective),
            "distance_to_optimum": dist,
            "optimum_success": bool(self.optimum.success),
            "task": self.task.name,
            **({"task_object": self.task} if self.info_objects else {}),
        }

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        task = self.sampler.episode_task(self.np_random, reset_task(options))
        self.task = task
        self._task_code = bounded_encoding(task, OBS_BOUND, self.robot.height)
        self._p = parameter_vector(self.nlp, task)
        self.optimum = self.reference.optimum(task)
        self.x = self._project(random_initial_guess(self.nlp, self.robot, task, self.np_random))
        ev = self._evaluate(self.x)
        self._last_merit = ev["merit"]
        return self._observation(), self._info(ev)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if not np.all(np.isfinite(a)):
            raise ValueError("the action has NaN or inf; actions are finite numbers in [-1, 1]")
        if self.task is None:
            raise MolEnvError("call reset() before step()")
        if a.shape != self.action_space.shape:
            raise MolEnvError(f"an action has {self.action_space.shape[0]} numbers, got shape {np.shape(action)}")
        self.x = self._project(self.x + self.step_size * np.clip(a, -1.0, 1.0))
        ev = self._evaluate(self.x)
        reward = float(self._last_merit - ev["merit"])
        self._last_merit = ev["merit"]
        info = self._info(ev)
        done = bool(
            ev["max_violation"] <= self.feasibility_tol
            and ev["objective"] <= info["optimum_objective"] + self.optimality_tol
        )
        return self._observation(), reward, done, False, info

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        if self.task is None:
            raise MolEnvError("call reset() before render()")
        from mol_env.render import posture_rgb_array

        return posture_rgb_array(self.problem.posture_solution(self.x, task=self.task), title="Posture-v0")
