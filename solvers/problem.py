"""`PostureProblem`: build the CasADi/IPOPT solver once per task structure, solve many tasks.

    problem = PostureProblem(coman(), canonical_task("standing"), variant="III")
    sol = problem.solve(init="random", seed=0)
    sol = problem.solve(task=other_task_same_structure, init=sol)   # warm start with sol's multipliers

Variants (paper Sec. III-A.4): "I" with joint limits, "II" without, "III" = II then I warm-started from II.

A solve runs in three steps, each in one place:

1. the starts: `solvers.starts.plan_starts` turns `init` into the starts to solve (a random start, a given point,
   a warm start, predicted candidates with a fallback) and later says which run is the result;
2. the stages: from each start the problem runs its stages (`solvers.ipopt.run_stage`); stage I of variant III
   starts from stage II's posture (a limb bent the wrong way turned about its root-end line first,
   `solvers.vector.swivel`) with IPOPT's default barrier start;
3. the result: the kept run becomes one `Solution` (`solvers.assembly.assemble_solution`), built once.

The formulation (`model`): "vector" (the paper's free unit vectors, `solvers.vector`) or "joint" (the joint-space
baseline, `solvers.joint`); both are a `solvers.nlp.formulation.Formulation` on the shared NLP base
`solvers.nlp.base`.

A solve leaves the problem's task, options and NLPs as they were: one built problem serves many tasks of its
structure. What a stage builds on first use (the IPOPT instance for warm starts, the merit function) is a cache
of the stage (`solvers.ipopt.IpoptStage`), the same for every later solve.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from solvers.assembly import Outcome, SolveRecord, assemble_solution
from solvers.errors import InvalidTaskError, MolEnvError, TaskStructureError
from solvers.ipopt import (
    DEFAULT_IPOPT,
    RESIDUAL_TOL,
    WARM_IPOPT,
    IpoptStage,
    build_stage,
    merit,
    merit_function,
    mumps_warm_solver,
    nlp_layout,
    run_stage,
    stage_summary,
    warm_solver,
)
from solvers.joint.formulation import JOINT
from solvers.linear.ldl import check_linear_solver
from solvers.nlp.base import PostureNLP, parameter_vector
from solvers.nlp.contact_model import FrictionModel
from solvers.nlp.formulation import Formulation
from solvers.nlp.joint_torques import TorqueLimits, check_torque_limits, stage_torque_limits
from solvers.nlp.objective import ObjectiveWeights, Variant
from solvers.robots.model import RobotModel
from solvers.solution import Solution
from solvers.starts import GuessProvider, InitialGuess, Select, Start, plan_starts, predict_many, random_start
from solvers.tasks.task import Task, validate_task
from solvers.vector.formulation import VECTOR
from solvers.vector.swivel import TURN_MODES, TurnMode

__all__ = [
    "DEFAULT_IPOPT",
    "FORMULATIONS",
    "RESIDUAL_TOL",
    "WARM_IPOPT",
    "PostureProblem",
    "make_problem",
    "nlp_layout",
    "problem_size",
    "solve_posture",
]
FORMULATIONS: dict[str, Formulation] = {f.name: f for f in (VECTOR, JOINT)}
# The second stage of variant III starts from the first stage's posture with IPOPT's default barrier start:
# measured over 30 random starts per task, IPOPT's warm-start options (mu_init 1e-4, warm_start_init_point)
# saved a few iterations but split stairs_walls and single_support between two optima and made pick_object
# fail twice; the default start reached one optimum on both with no failure.


@dataclass(frozen=True)
class Run:
    """The stages run from one start: the last stage's NLP index, vector, runner output and the stage summaries."""

    stage: int
    x: np.ndarray
    result: dict[str, Any]
    stages: list[dict[str, Any]]

    @property
    def success(self) -> bool:
        return all(s["success"] for s in self.stages)

    @property
    def status(self) -> str:
        """IPOPT's status of the last stage, or of stage II when that failed within variant III."""
        if len(self.stages) > 1 and not self.stages[0]["success"]:
            return f"stage II: {self.stages[0]['status']}"
        return str(self.result.get("status", "not_solved"))

    @property
    def objective(self) -> float:
        return float(self.result.get("objective", np.nan))


class PostureProblem:
    """A posture NLP for one (robot, task structure, variant, weights, friction model, formulation).

    Args:
        robot: the robot model.
        task: a task; its structure (modes, contact types) is fixed, its numbers may change per solve.
        variant: "I", "II" or "III".
        weights: objective weights (eq. 8); defaults Q_tau = Q_lin = 1, Q_F = 0, β = 0.01.
        friction: "inscribed" (each tangential axis ≤ μ/√2·fn, inside Coulomb's cone; default) or
            "paper" (eq. 14 as written: ≤ μ·fn per axis, corners outside the cone).
        torque_limits: False (default), True: |t1|, |t2| ≤ each limb's `torque_limit` (the root and middle
            joint moments as 3-vectors), or "joints": each joint's torque about its own axis (the root's three in
            the limb's `root_order`, the middle joint's about y1) ≤ its effort (`Limb.joint_effort`;
            `solvers.nlp.joint_torques`); in variant III only in its joint-limited stage.
        ipopt_options: overrides of `DEFAULT_IPOPT`.
        model: the formulation, "vector" (default) or "joint" (`FORMULATIONS`).
        limb_turn: variant III only: before the joint-limited stage, turn each limb of stage II's optimum bent
            the wrong way (its middle angle more than 0.1 rad out of range, the opposite bend in range) about its
            root-end line, which keeps every target (`solvers.vector.swivel`: "nearest", the default,
            the turn whose root angles leave their ranges least; "mirror", a half turn); None leaves stage II's
            posture as it is. The joint model has no such move and ignores it.
        warm_linear_solver: the linear solver of the IPOPT instances that start from given multipliers: "auto"
            (the project's sparse LDLᵀ, compiled on first use with the system's C compiler, for the starts a
            provider predicts, e.g. learned, knn, general; MUMPS for a `Solution`'s or an array's multipliers),
            "ldl" (the LDLᵀ for every warm start, or a `LinearSolverBuildError` where it cannot be built),
            "mumps"; None (default): `MOL_ENV_WARM_LINEAR_SOLVER`, else "auto" (`solvers.linear`,
            docs/speed.md). Random and default starts always use MUMPS; a failed LDLᵀ solve is retried with
            MUMPS's warm instance, then the cold one.
    """

    def __init__(
        self,
        robot: RobotModel,
        task: Task,
        variant: Variant = "II",
        weights: ObjectiveWeights | None = None,
        friction: FrictionModel = "inscribed",
        torque_limits: TorqueLimits = False,
        ipopt_options: dict[str, Any] | None = None,
        model: str = "vector",
        limb_turn: TurnMode | None = "nearest",
        warm_linear_solver: str | None = None,
    ) -> None:
        if variant not in ("I", "II", "III"):
            raise MolEnvError(f"variant must be 'I', 'II' or 'III', got {variant!r}")
        if friction not in ("inscribed", "paper"):
            raise MolEnvError(f"friction must be 'inscribed' or 'paper', got {friction!r}")
        if model not in FORMULATIONS:
            raise MolEnvError(f"model must be one of {list(FORMULATIONS)}, got {model!r}")
        validate_task(task, robot)
        self.robot, self.task, self.variant = robot, task, variant
        self.formulation = FORMULATIONS[model]
        self.weights = weights or ObjectiveWeights()
        self.friction: FrictionModel = friction
        self.torque_limits = check_torque_limits(torque_limits)
        if limb_turn not in (None, *TURN_MODES):
            raise MolEnvError(f"limb_turn must be one of {TURN_MODES} or None, got {limb_turn!r}")
        self.limb_turn = limb_turn
        self.warm_linear_solver = check_linear_solver(warm_linear_solver) if warm_linear_solver else None
        self.ipopt_options = {**DEFAULT_IPOPT, **(ipopt_options or {})}
        if warm_linear_solver and "linear_solver" in self.ipopt_options:
            raise MolEnvError("give warm_linear_solver or ipopt_options['linear_solver'], not both")
        self.n_builds = 0
        self.stages: list[IpoptStage[PostureNLP]] = []
        if variant in ("II", "III"):
            self.stages.append(self._build(joint_limits=False))
        if variant in ("I", "III"):
            self.stages.append(self._build(joint_limits=True))

    def _build(self, joint_limits: bool) -> IpoptStage[PostureNLP]:
        # measured: where per-joint limits are not active, variant III reaches the optimum without them in as many
        # iterations (docs/robots-torques.md)
        torque_limits = stage_torque_limits(self.torque_limits, self.variant, joint_limits)
        nlp = self.formulation.build_nlp(
            self.robot,
            self.task,
            joint_limits=joint_limits,
            weights=self.weights,
            friction=self.friction,
            torque_limits=torque_limits,
        )
        self.n_builds += 1
        return build_stage(nlp, self.ipopt_options, warm_linear_solver=self.warm_linear_solver)

    def warm_up(self) -> PostureProblem:
        """Build now what the stages would build on first use: each stage's IPOPT instance for warm starts
        (`solvers.ipopt.warm_solver`, about 20-30 ms each) and its merit function. The first warm or predicted
        solve of a problem otherwise pays for them; a program that times its calls, or waits for its first one,
        calls this once after the construction. The results of every solve are the same either way."""
        for stage in self.stages:
            warm_solver(stage)
            if stage.warm_linear == "ldl":
                mumps_warm_solver(stage)  # the warm starts of a Solution's multipliers, and the LDLᵀ's retry
            merit_function(stage)
        return self

    @property
    def model(self) -> str:
        """`Solution.model` of this problem's solutions: the formulation's name."""
        return self.formulation.name

    @property
    def nlp(self) -> PostureNLP:
        """The NLP of the final stage (inspectable: variables, constraints, bounds)."""
        return self.stages[-1].nlp

    def problem_size(self) -> dict[str, dict[str, int]]:
        """N (variables) and M (constraints) of each variant for this task structure (cf. paper Table I)."""
        return problem_size(self.robot, self.task, self.weights, self.friction, model=self.model)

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
        strict: bool = False,
    ) -> Solution:
        """Solve for `task` (default: the task the problem was built with) from `init`.

        Args:
            task: a task with the same structure; a different structure raises `TaskStructureError`. The
                problem object is left unchanged (it keeps the task it was built with).
            init: "random" (the paper's random start: `solvers.vector.initial`, `solvers.joint.initial`), a
                previous `Solution`, a flat normalised vector of a stage's layout (stage II's, or for variants
                I/III stage I's, which has the knee/elbow axes). A solution that carries multipliers (`lam_g`,
                `lam_x`) for the stage it starts is solved on the warm path. For variant III, an init that has
                knee/elbow axes (a variant I or III solution, or a vector of stage I's layout) starts directly at
                stage I, the stage with joint limits. Predicted starts (`solvers.starts`): an `InitialGuess`, a
                list of them, a provider with `guesses(problem, task)`, or a registered provider's name
                ("learned", "knn", "rl": the shipped models); see `select` and `fallback`, and `Solution.guess`
                for what was tried.
            seed: seed of the random start (also of the fallback start of predicted starts).
            init_multipliers: {"lam_g": ..., "lam_x": ...} for a flat-array `init` (e.g. predicted), of the
                sizes of that stage's constraints and variables; the solve then takes the warm path.
            select: for predicted starts, "merit" (solve the candidate of lowest merit, the default start
                included) or "all" (solve each candidate, keep the best).
            fallback: for predicted starts, solve from a random start (with `seed`) when the predicted one
                fails; the result's `start` is then "random_fallback" and its `status` says so.
            strict: raise `GuessUnavailableError` when a predicted start cannot serve this task, problem or
                robot; by default the default start is solved instead and the status says why.
        Returns:
            a `Solution`; a solver failure is reported in `status`/`success`, never raised.
        """
        t0 = time.perf_counter()
        return self._solve(self._checked(task), init, seed, init_multipliers, select, fallback, strict, t0)

    def _solve(
        self,
        task: Task,
        init: Any,
        seed: int | None,
        init_multipliers: Mapping[str, Any] | None,
        select: Select,
        fallback: bool,
        strict: bool,
        t0: float,
    ) -> Solution:
        """`solve` for a checked `task`; `t0`: when the call began (`Solution.timings["plan_s"]` counts from it)."""
        p = parameter_vector(self.stages[0].nlp, task)  # the parameters do not depend on the stage
        plan = plan_starts(self, task, p, init, seed, init_multipliers, select=select, fallback=fallback, strict=strict)
        t1 = time.perf_counter()
        runs = [self._run(start, task, p) for start in plan.attempts]
        if plan.needs_fallback(runs):
            assert plan.fallback is not None
            runs.append(self._run(plan.fallback, task, p))
        outcome = plan.outcome(runs)
        timings = {"plan_s": t1 - t0, **plan.timings, "stages_s": time.perf_counter() - t1}
        return self._solution(runs[outcome.kept], task, outcome, timings)

    def solve_batch(
        self,
        tasks: Sequence[Task],
        init: str | GuessProvider | Any = "learned",
        seeds: Sequence[int | None] | None = None,
        *,
        select: Select = "merit",
        fallback: bool = True,
        strict: bool = False,
    ) -> list[Solution]:
        """`solve` for each of `tasks` (this problem's structure) in this process, one after another, with
        `seeds[i]` (default None); a provider with `predictions(problem, tasks)` (the shipped network) predicts
        every task's start in one batched call (`solvers.starts.predict_many`), and each solution's
        `guess["predict_time_s"]` and `timings["predict_s"]` are its share of that call."""
        checked = [self._checked(t) for t in tasks]
        seeds = [None] * len(checked) if seeds is None else list(seeds)
        if len(seeds) != len(checked):
            raise MolEnvError(f"give one seed per task: {len(checked)} tasks, {len(seeds)} seeds")
        inits = predict_many(self, checked, init, strict)
        return [  # the tasks are checked above: each is solved without checking it again
            self._solve(t, i, s, None, select, fallback, strict, time.perf_counter())
            for t, i, s in zip(checked, inits, seeds, strict=True)
        ]

    def _run(self, start: Start, task: Task, p: np.ndarray) -> Run:
        """The stages from `start` on; stage I of variant III starts from stage II's posture."""
        x, lam, label = start.x, start.multipliers, start.label
        summaries: list[dict[str, Any]] = []
        result: dict[str, Any] = {}
        k = start.stage
        for k in range(start.stage, len(self.stages)):
            stage = self.stages[k]
            if k > start.stage:
                prev = self._solution(Run(k - 1, x, result, summaries), task)
                x, lam, label = self.formulation.from_solution(stage.nlp, self.robot, prev, True), None, "cold"
                if self.limb_turn is not None and self.formulation.turn_into_range is not None:
                    turned, turns = self.formulation.turn_into_range(
                        stage.nlp, self.robot, x, p, self.limb_turn, score=lambda y, s=stage: merit(s, y, p)
                    )
                    if turns and merit(stage, turned, p) < merit(stage, x, p):  # a turn that looks worse is not made
                        x = turned
            result = run_stage(stage, x, p, lam, label, predicted=start.predicted and k == start.stage)
            x = result["x"]
            summaries.append(stage_summary(result, stage.nlp.joint_limits))
            if not result["success"]:
                break
        return Run(k, x, result, summaries)

    def random_start(self, task: Task | None = None, seed: int | None = None, *, checked: bool = False) -> np.ndarray:
        """The first stage's random start of `seed` for `task`: the vector `solve(init="random", seed=seed)`
        starts from. `checked`: `task` is known to fit this problem (skips `validate_task`)."""
        task = task if checked and task is not None else self._checked(task)
        return random_start(self, task, seed).x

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

    def posture_solution(self, x: np.ndarray, task: Task | None = None) -> Solution:
        """The posture, forces and torques of a first-stage vector `x` as an unsolved `Solution`
        (status "not_solved", success False): for drawing an iterate."""
        return self._solution(Run(0, np.asarray(x, dtype=float), {}, []), self._checked(task))

    # -- results ------------------------------------------------------------------------------------
    def _solution(
        self, run: Run, task: Task, outcome: Outcome | None = None, timings: dict[str, float] | None = None
    ) -> Solution:
        nlp = self.stages[run.stage].nlp
        record = SolveRecord(
            variant=self.variant,
            friction=self.friction,
            weights=self.weights,
            x=run.x,
            nlp_layout=nlp_layout(nlp),
            result=run.result,
            stages=run.stages,
            model=self.model,
            outcome=outcome,
            timings=timings,
        )
        # the state from a copy: its segment vectors are views of the vector it reads, and the limbs are worked out
        # from them on first use (`solvers.solution.LazyLimbs`), so a caller's array reused later changes nothing
        state = self.formulation.state(nlp, self.robot, task, np.array(run.x, dtype=float))
        return assemble_solution(self.robot, task, state, record)


def problem_size(
    robot: RobotModel,
    task: Task,
    weights: ObjectiveWeights | None = None,
    friction: FrictionModel = "inscribed",
    *,
    model: str = "vector",
) -> dict[str, dict[str, int]]:
    """N and M per variant, with and without torque variables (paper Table I), for `task`'s structure and the
    formulation `model` (in the joint model limits are bounds, so variants I and II have the same N and M)."""
    build = FORMULATIONS[model].build_nlp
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
    """A posture problem of the formulation `model` ("vector" or "joint", `FORMULATIONS`), with
    `PostureProblem`'s arguments and `solve`."""
    return PostureProblem(robot, task, variant, model=model, **kwargs)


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
