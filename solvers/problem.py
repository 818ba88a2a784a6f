"""`PostureProblem`: build the CasADi/IPOPT solver once per task structure, solve many tasks.

    problem = PostureProblem(coman(), canonical_task("standing"), variant="III")
    sol = problem.solve(init="random", seed=0)
    sol = problem.solve(task=other_task_same_structure, init=sol)   # warm start with sol's multipliers

Variants (paper Sec. III-A.4): "I" with joint limits, "II" without, "III" = II then I warm-started from II.

Starts (`Solution.start`, and "start" in each entry of `Solution.stages`):

* "random": the paper's random start (`solvers.initial`);
* "cold": a given primal point (a solution without multipliers, or a flat array) with IPOPT's default barrier
  start; also stage I of variant III, which starts from stage II's posture;
* "warm": a primal point with IPOPT's multipliers, solved by a second IPOPT instance with `WARM_IPOPT`;
* "warm_fallback": the warm solve failed and the cold solve from the same point ran after it.

A solve changes nothing in the problem object: one built problem serves many tasks of its structure.

The formulation (NLP, random starts, solution → solver vector, solver vector → statics, `model`) sits behind a few
methods (`_build_nlp`, `_random_start`, `_from_solution`, `_state`, ...) that the joint-space baseline
`solvers.joint.JointPostureProblem` overrides; `make_problem(..., model="vector" | "joint")` picks one by name.
Here the NLP is the vector model's (`solvers.vector`); the IPOPT runner (`DEFAULT_IPOPT`, `WARM_IPOPT`,
`RESIDUAL_TOL`, re-exported here) is `solvers.ipopt`, and the `Solution` assembly `solvers.assembly`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from solvers.assembly import SolveRecord, StaticState, assemble_solution
from solvers.contact_model import FrictionModel
from solvers.errors import InvalidTaskError, MolEnvError, TaskStructureError
from solvers.guesses import GuessProvider, InitialGuess, Select, is_guess_like, solve_from_guesses
from solvers.ipopt import (
    DEFAULT_IPOPT,
    RESIDUAL_TOL,
    WARM_IPOPT,
    IpoptStage,
    build_stage,
    checked_multipliers,
    nlp_layout,
    run_stage,
    stage_summary,
)
from solvers.objective import ObjectiveWeights, Variant
from solvers.robot import RobotModel
from solvers.solution import MODELS, Solution
from solvers.tasks import Task, validate_task
from solvers.vector.initial import random_initial_guess, vector_from_solution
from solvers.vector.nlp import PostureNLP, build_posture_nlp, parameter_vector
from solvers.vector.state import vector_state

__all__ = [
    "DEFAULT_IPOPT",
    "RESIDUAL_TOL",
    "WARM_IPOPT",
    "PostureProblem",
    "make_problem",
    "nlp_layout",
    "problem_size",
    "solve_posture",
]
# The second stage of variant III starts from the first stage's posture with IPOPT's default barrier start:
# measured over 30 random starts per task, IPOPT's warm-start options (mu_init 1e-4, warm_start_init_point)
# saved a few iterations but split stairs_walls and single_support between two optima and made pick_object
# fail twice; the default start reached one optimum on both with no failure.


class PostureProblem:
    """A posture NLP for one (robot, task structure, variant, weights, friction model).

    Args:
        robot: the robot model.
        task: a task; its structure (modes, contact types) is fixed, its numbers may change per solve.
        variant: "I", "II" or "III".
        weights: objective weights (eq. 8); defaults Q_tau = Q_lin = 1, Q_F = 0, β = 0.01.
        friction: "inscribed" (each tangential axis ≤ μ/√2·fn, inside Coulomb's cone; default) or
            "paper" (eq. 14 as written: ≤ μ·fn per axis, corners outside the cone).
        torque_limits: bound |t| ≤ the robot's torque limit at every joint.
        ipopt_options: overrides of `DEFAULT_IPOPT`.
    """

    def __init__(
        self,
        robot: RobotModel,
        task: Task,
        variant: Variant = "II",
        weights: ObjectiveWeights | None = None,
        friction: FrictionModel = "inscribed",
        torque_limits: bool = False,
        ipopt_options: dict[str, Any] | None = None,
    ) -> None:
        if variant not in ("I", "II", "III"):
            raise MolEnvError(f"variant must be 'I', 'II' or 'III', got {variant!r}")
        if friction not in ("inscribed", "paper"):
            raise MolEnvError(f"friction must be 'inscribed' or 'paper', got {friction!r}")
        validate_task(task, robot)
        self.robot, self.task, self.variant = robot, task, variant
        self.weights = weights or ObjectiveWeights()
        self.friction: FrictionModel = friction
        self.torque_limits = torque_limits
        self.ipopt_options = {**DEFAULT_IPOPT, **(ipopt_options or {})}
        self.n_builds = 0
        self.stages: list[IpoptStage[PostureNLP]] = []
        if variant in ("II", "III"):
            self.stages.append(self._build(joint_limits=False))
        if variant in ("I", "III"):
            self.stages.append(self._build(joint_limits=True))

    def _build(self, joint_limits: bool) -> IpoptStage[PostureNLP]:
        nlp = self._build_nlp(joint_limits)
        self.n_builds += 1
        return build_stage(nlp, self.ipopt_options)

    # -- the formulation: what a subclass with another parameterisation (solvers.joint) overrides ---------
    model = "vector"  # `Solution.model` of this formulation's solutions
    nlp_builder: Callable[..., PostureNLP] = staticmethod(build_posture_nlp)  # the formulation's NLP builder

    def _build_nlp(self, joint_limits: bool) -> PostureNLP:
        """The NLP of one stage, with or without joint limits."""
        return self.nlp_builder(
            self.robot,
            self.task,
            joint_limits=joint_limits,
            weights=self.weights,
            friction=self.friction,
            torque_limits=self.torque_limits,
        )

    def _random_start(self, nlp: PostureNLP, task: Task, rng: np.random.Generator) -> np.ndarray:
        """A random start of `nlp` (`solvers.vector.initial`)."""
        return random_initial_guess(nlp, self.robot, task, rng)

    def _from_solution(self, nlp: PostureNLP, sol: Solution, staged: bool) -> np.ndarray:
        """The vector of `nlp` holding `sol`'s posture and forces; `staged`: `sol` is the previous stage's result
        within one variant III solve (its knee/elbow axes, if any, are not the joint-limited stage's)."""
        return vector_from_solution(nlp, self.robot, sol)

    def _starts_at_limits(self, sol: Solution) -> bool:
        """Whether a `Solution` init of variant III starts directly at stage I: it has knee/elbow axes from a
        joint-limited stage (a joint-space variant-II solution has axes too, outside the ranges)."""
        return all(ls.middle_axis is not None for ls in sol.limbs.values()) and from_joint_limits(sol)

    def _layout_matches(self, sol: Solution, nlp: PostureNLP) -> bool:
        """Whether `sol.x` and its multipliers are a point of `nlp` (same named blocks)."""
        return sol.nlp_layout is not None and sol.nlp_layout == nlp_layout(nlp)

    def _state(self, nlp: PostureNLP, task: Task, x: np.ndarray) -> StaticState:
        """The SI statics of the vector `x` of `nlp`."""
        return vector_state(nlp, self.robot, task, x)

    @property
    def nlp(self) -> PostureNLP:
        """The NLP of the final stage (inspectable: variables, constraints, bounds)."""
        return self.stages[-1].nlp

    def problem_size(self) -> dict[str, dict[str, int]]:
        """N (variables) and M (constraints) of each variant for this task structure (cf. paper Table I)."""
        return problem_size(self.robot, self.task, self.weights, self.friction, build=self.nlp_builder)

    # -- solving ------------------------------------------------------------------------------------
    def solve(
        self,
        task: Task | None = None,
        init: str | Solution | np.ndarray | InitialGuess | Sequence[InitialGuess] | GuessProvider = "random",
        seed: int | None = None,
        init_multipliers: Mapping[str, Any] | None = None,
        *,
        select: Select = "merit",
        fallback: bool = True,
    ) -> Solution:
        """Solve for `task` (default: the task the problem was built with) from `init`.

        Args:
            task: a task with the same structure; a different structure raises `TaskStructureError`. The
                problem object is left unchanged (it keeps the task it was built with).
            init: "random" (see `solvers.initial`), a previous `Solution`, a flat normalised vector of a
                stage's layout (stage II's, or for variants I/III stage I's, which has the knee/elbow axes).
                A solution that carries multipliers (`lam_g`, `lam_x`) for the stage it starts is solved on
                the warm path. For variant III, an init that has knee/elbow axes (a variant I or III solution,
                or a vector of stage I's layout) starts directly at stage I, the stage with joint limits.
                Predicted starts (`solvers.guesses`): an `InitialGuess`, a list of them, a provider with
                `guesses(problem, task)`, or a registered provider's name ("learned", "knn", "rl": the shipped
                models); see `select` and `fallback`, and `Solution.guess` for what was tried.
            seed: seed of the random start (also of the fallback start of predicted starts).
            init_multipliers: {"lam_g": ..., "lam_x": ...} for a flat-array `init` (e.g. predicted), of the
                sizes of that stage's constraints and variables; the solve then takes the warm path.
            select: for predicted starts, "merit" (solve the candidate of lowest merit, the default start
                included) or "all" (solve each candidate, keep the best).
            fallback: for predicted starts, solve from a random start (with `seed`) when the predicted one
                fails; the result's `start` is then "random_fallback" and its `status` says so.
        Returns:
            a `Solution`; a solver failure is reported in `status`/`success`, never raised.
        """
        task = self._checked(task)
        if is_guess_like(init):
            if init_multipliers is not None:
                raise MolEnvError("init_multipliers is for a flat-array init; an InitialGuess carries its own")
            return solve_from_guesses(self, task, init, seed, select=select, fallback=fallback)
        k0, x, lam, start = self._initial(init, seed, task, init_multipliers)
        p = parameter_vector(self.stages[0].nlp, task)  # the parameters do not depend on the stage
        stage_info: list[dict[str, Any]] = []
        result: dict[str, Any] = {}
        for k in range(k0, len(self.stages)):
            stage = self.stages[k]
            if k > k0:
                prev = self._solution(self.stages[k - 1].nlp, x, result, stage_info, task)
                x, lam, start = self._from_solution(stage.nlp, prev, staged=True), None, "cold"
            result = run_stage(stage, x, p, lam, start)
            x = result["x"]
            stage_info.append(stage_summary(result, stage.nlp.joint_limits))
            if not result["success"]:
                break
        return self._solution(self.stages[k0 + len(stage_info) - 1].nlp, x, result, stage_info, task)

    def random_start(self, task: Task | None = None, seed: int | None = None, *, checked: bool = False) -> np.ndarray:
        """The first stage's random start of `seed` for `task`: the vector `solve(init="random", seed=seed)`
        starts from. `checked`: `task` is known to fit this problem (skips `validate_task`)."""
        task = task if checked and task is not None else self._checked(task)
        return self._random_start(self.stages[0].nlp, task, np.random.default_rng(seed))

    def parameters(self, task: Task | None = None, stage: int = 0, *, checked: bool = False) -> np.ndarray:
        """The NLP parameter vector of `task` (default: the problem's task); the same for every stage.
        `checked`: `task` is known to fit this problem (skips `validate_task`)."""
        task = task if checked and task is not None else self._checked(task)
        return parameter_vector(self.stages[stage].nlp, task)

    def check_task(self, task: Task | None) -> Task:
        """`task` (default: the problem's) checked against this problem's structure and robot:
        `TaskStructureError` for another structure, `InvalidTaskError` for an invalid task."""
        return self._checked(task)

    def _checked(self, task: Task | None) -> Task:
        if task is None:
            return self.task
        if task.structure != self.task.structure:
            raise TaskStructureError(
                f"task {task.name!r} has structure {task.structure}, the problem was built for "
                f"{self.task.structure}; build a new PostureProblem for it"
            )
        validate_task(task, self.robot)
        return task

    def _initial(
        self, init: str | Solution | np.ndarray, seed: int | None, task: Task, multipliers: Mapping[str, Any] | None
    ) -> tuple[int, np.ndarray, dict[str, np.ndarray] | None, str]:
        """(first stage index, primal vector, multipliers or None, start label) for `init`."""
        if isinstance(init, str):
            if init != "random":  # other names are guess providers (`solvers.guesses`)
                raise MolEnvError(f"init must be 'random', a Solution or a flat array, got {init!r}")
            if multipliers is not None:
                raise MolEnvError("init_multipliers needs a flat-array init, not a random start")
            nlp = self.stages[0].nlp
            return 0, self._random_start(nlp, task, np.random.default_rng(seed)), None, "random"
        if isinstance(init, Solution):
            if multipliers is not None:
                raise MolEnvError("init_multipliers is for a flat-array init; a Solution carries its own")
            k = len(self.stages) - 1 if self._starts_at_limits(init) else 0
            nlp = self.stages[k].nlp
            same = self._layout_matches(init, nlp)
            x0 = init.x.copy() if same and init.x is not None else self._from_solution(nlp, init, staged=False)
            lam = (
                {"lam_g": init.lam_g, "lam_x": init.lam_x}
                if same and init.lam_g is not None and init.lam_x is not None
                else None
            )
            return k, x0, lam, "warm" if lam else "cold"
        x0 = np.asarray(init, dtype=float).reshape(-1)
        sizes = [s.nlp.n_variables for s in self.stages]
        if x0.size not in sizes or not np.all(np.isfinite(x0)):
            raise MolEnvError(
                f"an initial vector must hold the finite variables of a stage "
                f"({' or '.join(map(str, sizes))} numbers), got shape {x0.shape}"
            )
        k = sizes.index(x0.size)
        if multipliers is None:
            return k, x0, None, "cold"
        return k, x0, checked_multipliers(self.stages[k].nlp, multipliers), "warm"

    def posture_solution(self, x: np.ndarray, task: Task | None = None) -> Solution:
        """The posture, forces and torques of a first-stage vector `x` as an unsolved `Solution`
        (status "not_solved", success False): for drawing an iterate."""
        return self._solution(self.stages[0].nlp, np.asarray(x, dtype=float), {}, [], self._checked(task))

    # -- results ------------------------------------------------------------------------------------
    def _solution(
        self, nlp: PostureNLP, x: np.ndarray, result: dict[str, Any], stages: list[dict[str, Any]], task: Task
    ) -> Solution:
        record = SolveRecord(
            variant=self.variant,
            friction=self.friction,
            weights=self.weights,
            x=x,
            nlp_layout=nlp_layout(nlp),
            result=result,
            stages=stages,
            model=self.model,
        )
        return assemble_solution(self.robot, task, self._state(nlp, task, x), record)


def from_joint_limits(sol: Solution) -> bool:
    """Whether `sol` comes from a joint-limited stage (variant I, or stage I of variant III); without stages (an
    unsolved posture), whether its variant has joint limits."""
    if sol.stages:
        return bool(sol.stages[-1].get("joint_limits"))
    return sol.variant != "II"


def problem_size(
    robot: RobotModel,
    task: Task,
    weights: ObjectiveWeights | None = None,
    friction: FrictionModel = "inscribed",
    build: Callable[..., Any] = build_posture_nlp,
) -> dict[str, dict[str, int]]:
    """N and M per variant, with and without torque variables (paper Table I), for `task`'s structure; `build`
    is the formulation's NLP builder (default the vector model's)."""
    weights = weights or ObjectiveWeights()
    no_tau = replace(weights, torque=0.0, force=max(weights.force, 1.0))
    out = {}
    for label, jl, w in (
        ("I", True, weights),
        ("II", False, weights),
        ("I w/o torques", True, no_tau),
        ("II w/o torques", False, no_tau),
    ):
        nlp = build(robot, task, joint_limits=jl, weights=w, friction=friction)
        out[label] = {"N": nlp.n_variables, "M": nlp.n_constraints}
    return out


def make_problem(
    robot: RobotModel, task: Task, variant: Variant = "II", *, model: str = "vector", **kwargs: Any
) -> PostureProblem:
    """A posture problem of the formulation `model` ("vector": `PostureProblem`; "joint": the joint-space
    baseline `solvers.joint.JointPostureProblem`), with `PostureProblem`'s arguments and `solve`."""
    if model == "vector":
        return PostureProblem(robot, task, variant, **kwargs)
    if model == "joint":
        from solvers.joint.problem import JointPostureProblem  # imports this module: not at the top

        return JointPostureProblem(robot, task, variant, **kwargs)
    raise MolEnvError(f"model must be one of {list(MODELS)}, got {model!r}")


def solve_posture(
    robot: RobotModel,
    task: Task,
    variant: Variant = "III",
    seed: int | None = 0,
    *,
    model: str = "vector",
    **kwargs: Any,
) -> Solution:
    """One-shot front door: build the problem of `model` (`make_problem`) and solve from a random start."""
    if not isinstance(task, Task):
        raise InvalidTaskError("task must be a solvers.Task; load JSON with Task.from_dict")
    return make_problem(robot, task, variant, model=model, **kwargs).solve(seed=seed)
