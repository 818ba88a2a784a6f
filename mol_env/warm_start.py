"""`mol_env/WarmStart-v0`: choose the initial guess of the vector-based posture solver, one solve per episode."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from mol_env.encoding import OBS_SIZE, bounded_encoding, reference_point
from mol_env.guess import action_to_guess, guess_layout
from mol_env.options import reset_task
from mol_env.reference import OBS_BOUND, FamilyReference
from mol_env.start_actions import RESIDUAL_SIZE, BaseStart, full_guesses, full_size, residual_guesses
from solvers.errors import MolEnvError
from solvers.nlp.objective import Variant
from solvers.problem import PostureProblem
from solvers.robots.model import RobotModel
from solvers.solution import Solution
from solvers.starts import InitialGuess
from solvers.tasks.sampling import RangeSetting, TaskSampler, family_names
from solvers.tasks.task import Task

ActionKind = Literal["posture", "residual", "full"]
ACTIONS: tuple[str, ...] = ("posture", "residual", "full")
DEFAULT_VARIANT = {"posture": "II", "residual": "III", "full": "III"}


class WarmStartEnv(gym.Env):
    """The warm-start problem as a one-step episode: see a task, propose an initial guess, get the solve's cost.

    ## Description
    Each episode draws a task from a task family (`solvers.tasks.sampling.TaskSampler`: random contact points,
    surface tilts, frame yaws, μ, stair and wall geometry around one of the six canonical tasks; with
    `family="all"` or a list, first a family, uniformly). The agent answers with a start; the vector-based solver
    (`solvers.PostureProblem`, IPOPT) runs from it, and the reward is the solve's success, minus its cost (IPOPT
    iterations, optionally wall time) and its objective's gap to the best-known optimum of that task.

    ## Action Space
    `Box(-1, 1, (n,), float32)`, chosen by `action` (`mol_env.guess`, `mol_env.start_actions`):

    * `"posture"` (default), n = 33 (+ 3 per contact limb with `predict_forces=True`): the first stage's base
      position, two raw torso axes and the 8 segment directions (unit vectors re-projected, the torso frame
      orthonormalised; the zero action is an upright torso H/2 above the contacts with hanging limbs). Solved
      as a primal start, no multipliers. Default variant "II".
    * `"residual"`, n = 33: a correction of the base provider's start (`base`, the shipped network by default),
      on its posture blocks (base, e1, e2, the segments), in the network's standardised units: x += residual_scale
      · a · std, then re-projected; forces, torques, knee axes and IPOPT's multipliers stay the base's. The zero
      action is the base's start exactly: the solve is `problem.solve(task, init="learned", seed=s)` (merit
      selection and random fallback included). Default variant "III" (the network's joint-limited stage).
    * `"full"`, n = n_x + n_g + n_x of the joint-limited stage (348 for the quadrupeds and stairs_walls, the
      largest of a family list; a family uses its first entries): its primal vector and multipliers, each entry
      mean + full_bound · a · std of the network's training targets. Default variant "III".

    Actions outside [-1, 1] are clipped; NaN or inf raise `ValueError`.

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
    normalised units of eq. 8; 0 on failure, which the penalty covers). With the defaults a reward lies in
    about [−3, 1): 1 − 0.01 per IPOPT iteration (a fallback's iterations count too) − 10 per unit of gap. Each
    term is in `info` as `reward_success`, `reward_failure`, `reward_iterations`, `reward_time`, `reward_gap`.

    Baselines (mean reward / mean iterations on 24 fixed tasks, 4 per family, all successful; docs/rl.md#baselines):
    posture action, variant II: random start 0.733 / 26.1, random actions 0.692 / 30.2, zero action 0.567 / 43.3,
    nominal optimum 0.966 / 3.4, learned (primal only) 0.832 / 16.8; residual action, variant III: random start
    0.307 / 69.2, random actions 0.923 / 7.7, zero action = learned 0.894 / 10.6, nominal optimum 0.921 / 7.9.

    Best-known objective: the better of this solve and a reference solve of the same task warm-started from the
    family's nominal optimum (the best of `reference_starts` random starts on the canonical task, solved once
    per family and environment instance). Cost: those starts once (≈ 0.1–0.3 s), then one warm solve per
    episode (≈ 10 iterations, a few ms). `gap_cost=0` skips both.

    ## Starting State
    A task drawn with `self.np_random` (seed it with `reset(seed=...)`), or `options={"task": task}` with a
    task of the family's structure (of the current family's, for several).

    ## Episode End
    Always after one step (`terminated=True`); never truncated. A solver failure is a status and a finite
    penalty, never an exception.

    ## Arguments
    `family` (one of the six canonical task names, "all" or a list of them), `ranges` ("default", "wide",
    "held_out"), `variant` ("I", "II", "III"; None: "II" for the posture action, "III" for the others), `robot`
    (a `RobotModel` or a name of `solvers.robots.catalog.load_robot`, default "coman"), `action` ("posture",
    "residual", "full"), `base="learned"` (the residual and full actions' provider: a registered name or a
    provider), `residual_scale=1.0`, `full_bound=3.0`, the reward weights `success_reward=1.0`,
    `failure_penalty=1.0`, `iteration_cost=0.01`, `time_cost=0.0` (off: wall time is noisy), `gap_cost=10.0`,
    `predict_forces=False`, `reference_starts=5`, `info_objects=False`, `render_mode` (None or "rgb_array").

    `info`: every reward term, `status`, `success`, `iterations`, `objective`, `best_known_objective`, `gap`,
    `constraint_violation` (largest, normalised), `start` (`Solution.start`), `task` (its name) and `family`;
    with `info_objects=True` also `task_object` (the `Task`, in `reset`'s info too) and `solution` (the
    `Solution`): they survive a vector env's autoreset in `final_info`. The wall time is left out of `info` so
    that a step is deterministic under a seed; `env.unwrapped.last_solution` is the full `Solution`.

    ## Version History
    * v0: initial version; `action`, several families, `info_objects` and robot names added compatibly.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 1}

    def __init__(
        self,
        family: str | Sequence[str] = "standing",
        ranges: RangeSetting = "default",
        variant: Variant | None = None,
        robot: RobotModel | str | None = None,
        *,
        action: ActionKind = "posture",
        base: Any = "learned",
        residual_scale: float = 1.0,
        full_bound: float = 3.0,
        success_reward: float = 1.0,
        failure_penalty: float = 1.0,
        iteration_cost: float = 0.01,
        time_cost: float = 0.0,
        gap_cost: float = 10.0,
        predict_forces: bool = False,
        reference_starts: int = 5,
        info_objects: bool = False,
        render_mode: str | None = None,
    ) -> None:
        weights = {
            "success_reward": success_reward,
            "failure_penalty": failure_penalty,
            "iteration_cost": iteration_cost,
            "time_cost": time_cost,
            "gap_cost": gap_cost,
        }
        for key, value in {**weights, "residual_scale": residual_scale, "full_bound": full_bound}.items():
            if not np.isfinite(value) or value < 0:
                raise MolEnvError(f"{key} must be a finite number >= 0, got {value!r}")
        if render_mode not in (None, "rgb_array"):
            raise MolEnvError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if reference_starts < 1:
            raise MolEnvError(f"reference_starts must be >= 1, got {reference_starts}")
        if action not in ACTIONS:
            raise MolEnvError(f"action must be one of {list(ACTIONS)}, got {action!r}")
        self.families = _families(family)
        if predict_forces and (action != "posture" or len(self.families) > 1):
            raise MolEnvError("predict_forces is for the posture action of one family (the sizes would differ)")
        self.ranges, self.action_kind = ranges, action
        self.variant: Variant = variant or DEFAULT_VARIANT[action]  # type: ignore[assignment]
        self.robot = _robot(robot)
        self.samplers = {f: TaskSampler(f, ranges, self.robot) for f in self.families}
        self.family = self.families[0]
        self.weights = weights
        self.residual_scale, self.full_bound = float(residual_scale), float(full_bound)
        self.predict_forces, self.reference_starts = predict_forces, reference_starts
        self.info_objects, self.render_mode = bool(info_objects), render_mode
        self._base_arg = base
        self._base: BaseStart | None = None
        self._problems: dict[str, PostureProblem] = {}
        self._references: dict[str, FamilyReference] = {}
        self.task: Task | None = None
        self.last_solution: Solution | None = None
        self.solve_seed = 0
        self.action_space = spaces.Box(-1.0, 1.0, (self._action_size(),), np.float32)
        self.observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, (OBS_SIZE,), np.float32)

    def _action_size(self) -> int:
        if self.action_kind == "residual":
            self.base  # noqa: B018 (a base that cannot serve the robot is refused here, not at the first step)
            return RESIDUAL_SIZE
        if self.action_kind == "full":
            sizes = []
            for f in self.families:
                nominal = self.samplers[f].nominal
                stats = self.base.statistics(self.problem_of(f), nominal)
                if stats is None:
                    raise MolEnvError(
                        f"the full action needs the base's target statistics for {f!r} on variant "
                        f"{self.variant}; {self.base.name!r} has none (use variant 'III' or 'I')"
                    )
                sizes.append(full_size(stats))
            return max(sizes)
        return guess_layout(self.problem.stages[0].nlp, self.predict_forces).size

    # CasADi objects and the base provider are built in each process that uses the env, never pickled
    def __getstate__(self) -> dict[str, Any]:
        return {**self.__dict__, "_problems": {}, "_references": {}, "_base": None}

    @property
    def sampler(self) -> TaskSampler:
        """The current family's task sampler."""
        return self.samplers[self.family]

    def problem_of(self, family: str) -> PostureProblem:
        """The solver of `family`, built once per process on first use."""
        if family not in self._problems:
            self._problems[family] = PostureProblem(self.robot, self.samplers[family].nominal, variant=self.variant)
        return self._problems[family]

    @property
    def problem(self) -> PostureProblem:
        """The current family's solver."""
        return self.problem_of(self.family)

    @property
    def base(self) -> BaseStart:
        """The residual and full actions' base provider, loaded once per process on first use."""
        if self._base is None:
            self._base = BaseStart(self._base_arg, self.robot)
        return self._base

    @property
    def reference(self) -> FamilyReference:
        """The current family's reference optima (`mol_env.reference`), built once per process on first use."""
        if self.family not in self._references:
            self._references[self.family] = FamilyReference(self.problem, self.sampler, self.reference_starts)
        return self._references[self.family]

    def _observation(self) -> np.ndarray:
        return self._task_code.copy()

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        if len(self.families) > 1:
            self.family = self.families[int(self.np_random.integers(len(self.families)))]
        task = self.sampler.episode_task(self.np_random, reset_task(options))
        if self.action_kind != "posture":  # the default start of the merit selection and the fallback
            self.solve_seed = int(self.np_random.integers(2**31 - 1))
        self._task_code = bounded_encoding(task, OBS_BOUND, self.robot.height)
        self.task, self.last_solution = task, None
        info: dict[str, Any] = {"task": task.name, "family": self.family}
        if self.info_objects:
            info["task_object"] = task
        return self._observation(), info

    def decode_action(self, action: Any) -> np.ndarray:
        """The solver's first-stage initial vector of a posture `action` (for the current task)."""
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if not np.all(np.isfinite(a)):
            raise ValueError("the action has NaN or inf; actions are finite numbers in [-1, 1]")
        if self.task is None:
            raise MolEnvError("call reset() before step()")
        nlp = self.problem.stages[0].nlp
        return action_to_guess(a, nlp, self.robot, reference_point(self.task), guess_layout(nlp, self.predict_forces))

    def start_guesses(self, action: Any) -> list[InitialGuess]:
        """The candidates of a residual or full `action` for the current task (`mol_env.start_actions`)."""
        if self.task is None:
            raise MolEnvError("call reset() before step()")
        if self.action_kind == "residual":
            return residual_guesses(self.base, self.problem, self.task, action, self.residual_scale)
        return full_guesses(self.base, self.problem, self.task, action, self.full_bound)

    def solve_action(self, action: Any) -> Solution:
        """The solve of the current task from `action` (no reward, no state change)."""
        if self.action_kind == "posture":
            x0 = self.decode_action(action)
            return self.problem.solve(task=self.task, init=x0)
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != self.action_space.shape:
            raise MolEnvError(f"an action has {self.action_space.shape[0]} numbers, got shape {np.shape(action)}")
        return self.problem.solve(task=self.task, init=self.start_guesses(a), seed=self.solve_seed)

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
        sol = self.solve_action(action)
        assert self.task is not None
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
            "start": str(sol.start),
            "task": self.task.name,
            "family": self.family,
        }
        if self.info_objects:
            info |= {"task_object": self.task, "solution": sol}
        return self._observation(), reward, True, False, info

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        from mol_env.render import posture_rgb_array

        sol = self.last_solution
        if sol is None:
            if self.task is None:
                raise MolEnvError("call reset() before render()")
            sol = self.solve_action(np.zeros(self.action_space.shape))
        return posture_rgb_array(sol)


def _families(family: str | Sequence[str]) -> list[str]:
    """The env's families in the canonical order: one name, "all" (the six) or a list of names."""
    names = family_names()
    if family == "all":
        return names
    chosen = [family] if isinstance(family, str) else list(family)
    if not chosen or any(f not in names for f in chosen):
        raise MolEnvError(f"family must be one of {names}, 'all' or a list of them, got {family!r}")
    return [f for f in names if f in chosen]


def _robot(robot: RobotModel | str | None) -> RobotModel:
    if robot is None or isinstance(robot, str):
        from solvers.robots.catalog import load_robot

        return load_robot(robot or "coman")
    return robot


def _finite(x: float, fallback: float = 1e9) -> float:
    """`x` as a Python float, with NaN/inf replaced by a large finite number (info stays finite)."""
    return float(x) if np.isfinite(x) else fallback
