"""`PostureProblem`: build the CasADi/IPOPT solver once per task structure, solve many tasks.

    problem = PostureProblem(coman(), canonical_task("standing"), variant="III")
    sol = problem.solve(init="random", seed=0)
    sol = problem.solve(task=other_task_same_structure, init=sol)

Variants (paper Sec. III-A.4): "I" with joint limits, "II" without, "III" = II then I warm-started from II.
"""

from __future__ import annotations

import math
import time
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
    "max_iter": 250,             # as the paper's SNOPT set-up
    "tol": 1e-6,
    "constr_viol_tol": 1e-6,
    "acceptable_tol": 1e-5,
    "acceptable_iter": 5,
    "mu_strategy": "adaptive",
    "print_level": 0,
    "sb": "yes",
}
# The second stage of variant III starts from the first stage's posture with IPOPT's default barrier start:
# measured over 30 random starts per task, IPOPT's warm-start options (mu_init 1e-4, warm_start_init_point)
# saved a few iterations but split stairs_walls and single_support between two optima and made pick_object
# fail twice; the default start reached one optimum on both with no failure.


@dataclass
class _Stage:
    nlp: PostureNLP
    solver: ca.Function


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

    def __init__(self, robot: RobotModel, task: Task, variant: Variant = "II",
                 weights: ObjectiveWeights | None = None, friction: FrictionModel = "inscribed",
                 torque_limits: bool = False, ipopt_options: dict[str, Any] | None = None) -> None:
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
        nlp = build_posture_nlp(self.robot, self.task, joint_limits=joint_limits, weights=self.weights,
                                friction=self.friction, torque_limits=self.torque_limits)
        opts = {"expand": True, "print_time": False, "error_on_fail": False, "ipopt": self.ipopt_options}
        solver = ca.nlpsol("posture", "ipopt", {"x": nlp.w, "p": nlp.p, "f": nlp.f, "g": nlp.g}, opts)
        self.n_builds += 1
        return _Stage(nlp, solver)

    @property
    def nlp(self) -> PostureNLP:
        """The NLP of the final stage (inspectable: variables, constraints, bounds)."""
        return self.stages[-1].nlp

    def problem_size(self) -> dict[str, dict[str, int]]:
        """N (variables) and M (constraints) of each variant for this task structure (cf. paper Table I)."""
        return problem_size(self.robot, self.task, self.weights, self.friction)

    # -- solving ------------------------------------------------------------------------------------
    def solve(self, task: Task | None = None, init: str | Solution | np.ndarray = "random",
              seed: int | None = None) -> Solution:
        """Solve for `task` (default: the task the problem was built with) from `init`.

        Args:
            task: a task with the same structure; a different structure raises `TaskStructureError`.
            init: "random" (see `solvers.initial`), a previous `Solution`, or a flat normalised vector of the
                first stage's length.
            seed: seed of the random start.
        Returns:
            a `Solution`; a solver failure is reported in `status`/`success`, never raised.
        """
        if task is not None:
            if task.structure != self.task.structure:
                raise TaskStructureError(
                    f"task {task.name!r} has structure {task.structure}, the problem was built for "
                    f"{self.task.structure}; build a new PostureProblem for it")
            validate_task(task, self.robot)
            self.task = task
        task = self.task
        first = self.stages[0].nlp
        x0 = self._initial(first, init, seed)
        p = parameter_vector(first, task)
        stage_info: list[dict[str, Any]] = []
        x = x0
        result: dict[str, Any] = {}
        for k, stage in enumerate(self.stages):
            if k > 0:
                x = vector_from_solution(stage.nlp, self.robot, self._solution(self.stages[k - 1].nlp, x,
                                                                               result, stage_info))
            result = self._run(stage, x, p)
            x = result["x"]
            stage_info.append({key: result[key] for key in ("status", "iterations", "solve_time_s",
                                                            "success", "max_residual", "objective")}
                              | {"joint_limits": stage.nlp.joint_limits})
            if not result["success"]:
                break
        return self._solution(self.stages[len(stage_info) - 1].nlp, x, result, stage_info)

    def _initial(self, nlp: PostureNLP, init: str | Solution | np.ndarray, seed: int | None) -> np.ndarray:
        if isinstance(init, Solution):
            return vector_from_solution(nlp, self.robot, init)
        if isinstance(init, str):
            if init != "random":
                raise MolEnvError(f"init must be 'random', a Solution or a flat array, got {init!r}")
            return random_initial_guess(nlp, self.robot, self.task, np.random.default_rng(seed))
        x0 = np.asarray(init, dtype=float).reshape(-1)
        if x0.shape != (nlp.n_variables,) or not np.all(np.isfinite(x0)):
            raise MolEnvError(f"an initial vector must hold {nlp.n_variables} finite numbers "
                              f"(the first stage's variables), got shape {x0.shape}")
        return x0

    def _run(self, stage: _Stage, x0: np.ndarray, p: np.ndarray) -> dict[str, Any]:
        nlp = stage.nlp
        t0 = time.perf_counter()
        r = stage.solver(x0=x0, p=p, lbx=nlp.lbx, ubx=nlp.ubx, lbg=nlp.lbg, ubg=nlp.ubg)
        dt = time.perf_counter() - t0
        stats = stage.solver.stats()
        x = np.asarray(r["x"]).reshape(-1)
        g = np.asarray(r["g"]).reshape(-1)
        viol = np.maximum(np.maximum(nlp.lbg - g, g - nlp.ubg), 0.0)
        residuals = {name: float(viol[sl].max()) for name, sl in nlp.constraints.blocks.items()}
        max_res = float(viol.max()) if viol.size else 0.0
        ok = bool(stats.get("success", False)) and max_res <= RESIDUAL_TOL and bool(np.all(np.isfinite(x)))
        return {"x": x, "status": str(stats.get("return_status", "unknown")), "success": ok,
                "iterations": int(stats.get("iter_count", 0)), "solve_time_s": dt,
                "objective": float(r["f"]), "max_residual": max_res, "residuals": residuals}

    def posture_solution(self, x: np.ndarray, task: Task | None = None) -> Solution:
        """The posture, forces and torques of a first-stage vector `x` as an unsolved `Solution`
        (status "not_solved", success False): for drawing an iterate."""
        if task is not None and task.structure != self.task.structure:
            raise TaskStructureError(f"task {task.name!r} has another structure than the problem")
        saved, self.task = self.task, task or self.task
        try:
            return self._solution(self.stages[0].nlp, np.asarray(x, dtype=float), {}, [])
        finally:
            self.task = saved

    # -- results ------------------------------------------------------------------------------------
    def _solution(self, nlp: PostureNLP, x: np.ndarray, result: dict[str, Any],
                  stages: list[dict[str, Any]]) -> Solution:
        robot, task = self.robot, self.task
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
                t1 = -(np.cross(c1 - root, limb.upper.mass * gvec) + np.cross(c2 - root, limb.lower.mass * gvec)
                       + np.cross(end - root, force) + torque)
                jt = np.stack([t1, t2])
            ls = LimbSolution(
                mode=lt.mode, joints=np.stack([root, mid, end]),
                segments=[{"length": limb.upper.length, "mass": limb.upper.mass, "com": c1},
                          {"length": limb.lower.length, "mass": limb.lower.mass, "com": c2}],
                force=force, contact_torque=torque, joint_torques=jt,
                target=None if lt.target is None else lt.point,
                surface_frame=lt.frame if lt.mode == "contact" else None, friction=lt.friction,
                contact_type=lt.contact_type,
                patch_half_width=limb.patch_half_width if lt.contact_type == "patch" else 0.0,
                cop_half_width=cop_half_width(limb) if lt.contact_type == "patch" else 0.0,
                torsion_limit=(torsion_coefficient(limb, lt.friction * mu_scale)
                               if lt.contact_type == "patch" else 0.0))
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
            status=status, success=ok, objective=float(result.get("objective", math.nan)),
            iterations=sum(s["iterations"] for s in stages),
            solve_time_s=sum(s["solve_time_s"] for s in stages), variant=self.variant,
            friction_model=self.friction, weights=self.weights.to_dict(), robot=robot.name, task=task.name,
            gravity=gvec, base=base, torso_frame=E, torso_mass=robot.torso.mass,
            torso_com=base + E.T @ np.asarray(robot.torso.com_offset), limbs=limbs,
            max_residual=float(result.get("max_residual", math.nan)),
            residuals=result.get("residuals", {}), stages=stages, x=x.copy())


def problem_size(robot: RobotModel, task: Task, weights: ObjectiveWeights | None = None,
                 friction: FrictionModel = "inscribed") -> dict[str, dict[str, int]]:
    """N and M per variant, with and without torque variables (paper Table I), for `task`'s structure."""
    weights = weights or ObjectiveWeights()
    no_tau = replace(weights, torque=0.0, force=max(weights.force, 1.0))
    out = {}
    for label, jl, w in (("I", True, weights), ("II", False, weights),
                         ("I w/o torques", True, no_tau), ("II w/o torques", False, no_tau)):
        nlp = build_posture_nlp(robot, task, joint_limits=jl, weights=w, friction=friction)
        out[label] = {"N": nlp.n_variables, "M": nlp.n_constraints}
    return out


def solve_posture(robot: RobotModel, task: Task, variant: Variant = "III", seed: int | None = 0,
                  **kwargs: Any) -> Solution:
    """One-shot front door: build a `PostureProblem` and solve from a random start."""
    if not isinstance(task, Task):
        raise InvalidTaskError("task must be a solvers.Task; load JSON with Task.from_dict")
    return PostureProblem(robot, task, variant, **kwargs).solve(seed=seed)
