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
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import casadi as ca
import numpy as np

from solvers.errors import InvalidTaskError, MolEnvError, TaskStructureError
from solvers.initial import random_initial_guess, vector_from_solution
from solvers.kinematics import range_violations, root_and_middle_angles
from solvers.nlp import (
    UP,
    FrictionModel,
    ObjectiveWeights,
    PostureNLP,
    Variant,
    build_posture_nlp,
    cop_half_width,
    friction_factor,
    parameter_vector,
    torsion_coefficient,
)
from solvers.robot import LIMB_NAMES, RobotModel
from solvers.solution import LimbSolution, Solution
from solvers.tasks import Task, validate_task

RESIDUAL_TOL = 1e-5  # largest constraint violation [normalised units] for `success`
DEFAULT_IPOPT: dict[str, Any] = {
    "max_iter": 250,  # as the paper's SNOPT set-up
    "tol": 1e-6,
    "constr_viol_tol": 1e-6,
    "acceptable_tol": 1e-5,
    "acceptable_iter": 5,
    "mu_strategy": "adaptive",
    "min_refinement_steps": 0,  # measured: same iterations and optima, IPOPT time 0.93x (README, "Benchmark")
    "print_level": 0,
    "sb": "yes",
}
# Added to the options of the warm-start instance, used when an init carries IPOPT's multipliers: start at the
# given primal-dual point and do not push it away from its active bounds (IPOPT's defaults would move it by up
# to 1e-2 relative). mu_init only acts with the monotone strategy (IPOPT's documentation), so under the adaptive
# strategy it is inert; the monotone strategy on the warm instance took 1-12 more iterations per neighbour.
WARM_IPOPT: dict[str, Any] = {
    "warm_start_init_point": "yes",
    "mu_init": 1e-6,
    "warm_start_bound_push": 1e-9,
    "warm_start_bound_frac": 1e-9,
    "warm_start_slack_bound_push": 1e-9,
    "warm_start_slack_bound_frac": 1e-9,
    "warm_start_mult_bound_push": 1e-9,
}
# The second stage of variant III starts from the first stage's posture with IPOPT's default barrier start:
# measured over 30 random starts per task, IPOPT's warm-start options (mu_init 1e-4, warm_start_init_point)
# saved a few iterations but split stairs_walls and single_support between two optima and made pick_object
# fail twice; the default start reached one optimum on both with no failure.


@dataclass
class _Stage:
    nlp: PostureNLP
    solver: ca.Function
    warm_solver: ca.Function | None = None  # built on the first warm start, then kept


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
        self.stages: list[_Stage] = []
        if variant in ("II", "III"):
            self.stages.append(self._build(joint_limits=False))
        if variant in ("I", "III"):
            self.stages.append(self._build(joint_limits=True))

    def _build(self, joint_limits: bool) -> _Stage:
        nlp = build_posture_nlp(
            self.robot,
            self.task,
            joint_limits=joint_limits,
            weights=self.weights,
            friction=self.friction,
            torque_limits=self.torque_limits,
        )
        self.n_builds += 1
        return _Stage(nlp, self._nlpsol(nlp, self.ipopt_options))

    @staticmethod
    def _nlpsol(nlp: PostureNLP, ipopt: dict[str, Any]) -> ca.Function:
        opts = {"expand": True, "print_time": False, "record_time": True, "error_on_fail": False, "ipopt": ipopt}
        return ca.nlpsol("posture", "ipopt", {"x": nlp.w, "p": nlp.p, "f": nlp.f, "g": nlp.g}, opts)

    def _warm_solver(self, stage: _Stage) -> ca.Function:
        """The stage's second IPOPT instance, with `WARM_IPOPT` (built once, on first use; not an NLP build)."""
        if stage.warm_solver is None:
            stage.warm_solver = self._nlpsol(stage.nlp, {**self.ipopt_options, **WARM_IPOPT})
        return stage.warm_solver

    @property
    def nlp(self) -> PostureNLP:
        """The NLP of the final stage (inspectable: variables, constraints, bounds)."""
        return self.stages[-1].nlp

    def problem_size(self) -> dict[str, dict[str, int]]:
        """N (variables) and M (constraints) of each variant for this task structure (cf. paper Table I)."""
        return problem_size(self.robot, self.task, self.weights, self.friction)

    # -- solving ------------------------------------------------------------------------------------
    def solve(
        self,
        task: Task | None = None,
        init: str | Solution | np.ndarray = "random",
        seed: int | None = None,
        init_multipliers: Mapping[str, Any] | None = None,
    ) -> Solution:
        """Solve for `task` (default: the task the problem was built with) from `init`.

        Args:
            task: a task with the same structure; a different structure raises `TaskStructureError`. The
                problem object is left unchanged (it keeps the task it was built with).
            init: "random" (see `solvers.initial`), a previous `Solution`, or a flat normalised vector of a
                stage's layout (stage II's, or for variants I/III stage I's, which has the knee/elbow axes).
                A solution that carries multipliers (`lam_g`, `lam_x`) for the stage it starts is solved on
                the warm path. For variant III, an init that has knee/elbow axes (a variant I or III solution,
                or a vector of stage I's layout) starts directly at stage I, the stage with joint limits.
            seed: seed of the random start.
            init_multipliers: {"lam_g": ..., "lam_x": ...} for a flat-array `init` (e.g. predicted), of the
                sizes of that stage's constraints and variables; the solve then takes the warm path.
        Returns:
            a `Solution`; a solver failure is reported in `status`/`success`, never raised.
        """
        task = self._checked(task)
        k0, x, lam, start = self._initial(init, seed, task, init_multipliers)
        p = parameter_vector(self.stages[0].nlp, task)  # the parameters do not depend on the stage
        stage_info: list[dict[str, Any]] = []
        result: dict[str, Any] = {}
        for k in range(k0, len(self.stages)):
            stage = self.stages[k]
            if k > k0:
                prev = self._solution(self.stages[k - 1].nlp, x, result, stage_info, task)
                x, lam, start = vector_from_solution(stage.nlp, self.robot, prev), None, "cold"
            result = self._run(stage, x, p, lam, start)
            x = result["x"]
            stage_info.append(
                {
                    key: result[key]
                    for key in (
                        "status",
                        "iterations",
                        "solve_time_s",
                        "ipopt_time_s",
                        "success",
                        "max_residual",
                        "objective",
                        "start",
                    )
                }
                | {"joint_limits": stage.nlp.joint_limits}
                | ({"warm_attempt": result["warm_attempt"]} if "warm_attempt" in result else {})
            )
            if not result["success"]:
                break
        return self._solution(self.stages[k0 + len(stage_info) - 1].nlp, x, result, stage_info, task)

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
            if init != "random":
                raise MolEnvError(f"init must be 'random', a Solution or a flat array, got {init!r}")
            if multipliers is not None:
                raise MolEnvError("init_multipliers needs a flat-array init, not a random start")
            nlp = self.stages[0].nlp
            return 0, random_initial_guess(nlp, self.robot, task, np.random.default_rng(seed)), None, "random"
        if isinstance(init, Solution):
            if multipliers is not None:
                raise MolEnvError("init_multipliers is for a flat-array init; a Solution carries its own")
            has_axes = all(ls.middle_axis is not None for ls in init.limbs.values())
            k = len(self.stages) - 1 if has_axes else 0
            nlp = self.stages[k].nlp
            same = init.nlp_layout is not None and init.nlp_layout == nlp_layout(nlp)
            x0 = init.x.copy() if same and init.x is not None else vector_from_solution(nlp, self.robot, init)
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
        return k, x0, _checked_multipliers(self.stages[k].nlp, multipliers), "warm"

    def _run(
        self, stage: _Stage, x0: np.ndarray, p: np.ndarray, lam: dict[str, np.ndarray] | None, start: str
    ) -> dict[str, Any]:
        """One stage: the warm instance when `lam` is given, falling back on the cold one if it fails."""
        if lam is None:
            return self._call(stage, stage.solver, x0, p, {}) | {"start": start}
        warm = self._call(stage, self._warm_solver(stage), x0, p, {"lam_g0": lam["lam_g"], "lam_x0": lam["lam_x"]})
        if warm["success"]:
            return warm | {"start": "warm"}
        cold = self._call(stage, stage.solver, x0, p, {})
        attempt = {key: warm[key] for key in ("status", "iterations", "solve_time_s", "ipopt_time_s")}
        return cold | {
            "start": "warm_fallback",
            "warm_attempt": attempt,
            "iterations": cold["iterations"] + warm["iterations"],
            "solve_time_s": cold["solve_time_s"] + warm["solve_time_s"],
            "ipopt_time_s": cold["ipopt_time_s"] + warm["ipopt_time_s"],
        }

    @staticmethod
    def _call(
        stage: _Stage, solver: ca.Function, x0: np.ndarray, p: np.ndarray, duals: dict[str, np.ndarray]
    ) -> dict[str, Any]:
        nlp = stage.nlp
        t0 = time.perf_counter()
        r = solver(x0=x0, p=p, lbx=nlp.lbx, ubx=nlp.ubx, lbg=nlp.lbg, ubg=nlp.ubg, **duals)
        dt = time.perf_counter() - t0
        stats = solver.stats()
        x = np.asarray(r["x"]).reshape(-1)
        g = np.asarray(r["g"]).reshape(-1)
        viol = np.maximum(np.maximum(nlp.lbg - g, g - nlp.ubg), 0.0)
        residuals = {name: float(viol[sl].max()) for name, sl in nlp.constraints.blocks.items()}
        max_res = float(viol.max()) if viol.size else 0.0
        ok = bool(stats.get("success", False)) and max_res <= RESIDUAL_TOL and bool(np.all(np.isfinite(x)))
        return {
            "x": x,
            "status": str(stats.get("return_status", "unknown")),
            "success": ok,
            "iterations": int(stats.get("iter_count", 0)),
            "solve_time_s": dt,
            "ipopt_time_s": float(stats.get("t_wall_total", math.nan)),
            "objective": float(r["f"]),
            "max_residual": max_res,
            "residuals": residuals,
            "lam_g": np.asarray(r["lam_g"]).reshape(-1),
            "lam_x": np.asarray(r["lam_x"]).reshape(-1),
        }

    def posture_solution(self, x: np.ndarray, task: Task | None = None) -> Solution:
        """The posture, forces and torques of a first-stage vector `x` as an unsolved `Solution`
        (status "not_solved", success False): for drawing an iterate."""
        return self._solution(self.stages[0].nlp, np.asarray(x, dtype=float), {}, [], self._checked(task))

    # -- results ------------------------------------------------------------------------------------
    def _solution(
        self, nlp: PostureNLP, x: np.ndarray, result: dict[str, Any], stages: list[dict[str, Any]], task: Task
    ) -> Solution:
        robot = self.robot
        H, W = robot.height, robot.weight
        V = nlp.variables
        base = V.get(x, "b") * H
        E = np.stack([V.get(x, f"e{i}") for i in (1, 2, 3)])  # rows e1, e2, e3
        gvec = -UP * robot.gravity
        mu_scale = friction_factor(self.friction)
        limbs: dict[str, LimbSolution] = {}
        for n in LIMB_NAMES:
            limb, lt = robot.limbs[n], task.limbs[n]
            x1, x2 = V.get(x, f"{n}.x1"), V.get(x, f"{n}.x2")
            root = base + E.T @ np.asarray(limb.root_offset)
            mid = root + limb.upper.length * x1
            end = mid + limb.lower.length * x2
            force = V.get(x, f"{n}.F") * W if f"{n}.F" in V else np.zeros(3)
            torque = (lt.frame.T @ V.get(x, f"{n}.T")) * W * H if f"{n}.T" in V else np.zeros(3)
            c1 = root + limb.upper.com_ratio * limb.upper.length * x1
            c2 = mid + limb.lower.com_ratio * limb.lower.length * x2
            if f"{n}.t1" in V:
                jt = np.stack([V.get(x, f"{n}.t1"), V.get(x, f"{n}.t2")]) * W * H
            else:  # torques are not variables (Q_tau = 0): moment balance of the distal bodies
                t2 = -(np.cross(c2 - mid, limb.lower.mass * gvec) + np.cross(end - mid, force) + torque)
                t1 = -(
                    np.cross(c1 - root, limb.upper.mass * gvec)
                    + np.cross(c2 - root, limb.lower.mass * gvec)
                    + np.cross(end - root, force)
                    + torque
                )
                jt = np.stack([t1, t2])
            ls = LimbSolution(
                mode=lt.mode,
                joints=np.stack([root, mid, end]),
                segments=[
                    {"length": limb.upper.length, "mass": limb.upper.mass, "com": c1},
                    {"length": limb.lower.length, "mass": limb.lower.mass, "com": c2},
                ],
                force=force,
                contact_torque=torque,
                joint_torques=jt,
                target=None if lt.target is None else lt.point,
                surface_frame=lt.frame if lt.mode == "contact" else None,
                friction=lt.friction,
                contact_type=lt.contact_type,
                patch_half_width=limb.patch_half_width if lt.contact_type == "patch" else 0.0,
                cop_half_width=cop_half_width(limb) if lt.contact_type == "patch" else 0.0,
                torsion_limit=(
                    torsion_coefficient(limb, lt.friction * mu_scale) if lt.contact_type == "patch" else 0.0
                ),
            )
            if f"{n}.y1" in V:
                y1 = V.get(x, f"{n}.y1")
                ls.middle_axis = y1
                ls.joint_angles = root_and_middle_angles(E, x1, y1, x2)
                ls.range_violations = range_violations(ls.joint_angles, limb)
            limbs[n] = ls
        ok = all(s["success"] for s in stages) if stages else bool(result.get("success"))
        status = result.get("status", "not_solved")
        if len(stages) > 1 and not stages[0]["success"]:
            status = f"stage II: {stages[0]['status']}"
        return Solution(
            status=status,
            success=ok,
            objective=float(result.get("objective", math.nan)),
            iterations=sum(s["iterations"] for s in stages),
            solve_time_s=sum(s["solve_time_s"] for s in stages),
            variant=self.variant,
            friction_model=self.friction,
            weights=self.weights.to_dict(),
            robot=robot.name,
            task=task.name,
            gravity=gvec,
            base=base,
            torso_frame=E,
            torso_mass=robot.torso.mass,
            torso_com=base + E.T @ np.asarray(robot.torso.com_offset),
            limbs=limbs,
            max_residual=float(result.get("max_residual", math.nan)),
            residuals=result.get("residuals", {}),
            stages=stages,
            x=x.copy(),
            start=stages[0]["start"] if stages else "random",
            lam_g=result.get("lam_g"),
            lam_x=result.get("lam_x"),
            nlp_layout=nlp_layout(nlp),
        )


def nlp_layout(nlp: PostureNLP) -> dict[str, dict[str, list[int]]]:
    """The named variable and constraint blocks of `nlp`: a solution's multipliers fit a stage iff these match."""
    return {"variables": nlp.variables.to_dict(), "constraints": nlp.constraints.to_dict()}


def _checked_multipliers(nlp: PostureNLP, multipliers: Mapping[str, Any]) -> dict[str, np.ndarray]:
    out = {}
    for key, n in (("lam_g", nlp.n_constraints), ("lam_x", nlp.n_variables)):
        if not isinstance(multipliers, Mapping) or key not in multipliers:
            raise MolEnvError("init_multipliers must be a mapping with 'lam_g' and 'lam_x'")
        try:
            a = np.asarray(multipliers[key], dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise MolEnvError(f"init_multipliers[{key!r}] must be numbers") from None
        if a.size != n or not np.all(np.isfinite(a)):
            raise MolEnvError(f"init_multipliers[{key!r}] must hold {n} finite numbers, got {a.size}")
        out[key] = a
    return out


def problem_size(
    robot: RobotModel, task: Task, weights: ObjectiveWeights | None = None, friction: FrictionModel = "inscribed"
) -> dict[str, dict[str, int]]:
    """N and M per variant, with and without torque variables (paper Table I), for `task`'s structure."""
    weights = weights or ObjectiveWeights()
    no_tau = replace(weights, torque=0.0, force=max(weights.force, 1.0))
    out = {}
    for label, jl, w in (
        ("I", True, weights),
        ("II", False, weights),
        ("I w/o torques", True, no_tau),
        ("II w/o torques", False, no_tau),
    ):
        nlp = build_posture_nlp(robot, task, joint_limits=jl, weights=w, friction=friction)
        out[label] = {"N": nlp.n_variables, "M": nlp.n_constraints}
    return out


def solve_posture(
    robot: RobotModel, task: Task, variant: Variant = "III", seed: int | None = 0, **kwargs: Any
) -> Solution:
    """One-shot front door: build a `PostureProblem` and solve from a random start."""
    if not isinstance(task, Task):
        raise InvalidTaskError("task must be a solvers.Task; load JSON with Task.from_dict")
    return PostureProblem(robot, task, variant, **kwargs).solve(seed=seed)
