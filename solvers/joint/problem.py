"""`JointPostureProblem`: the joint-space baseline with `PostureProblem`'s API (variant II so far).

    problem = JointPostureProblem(coman(), canonical_task("standing"), variant="II")
    sol = problem.solve(seed=0)        # sol.model == "joint"; same Solution JSON as the vector model

Same IPOPT runner and options (`solvers.ipopt`), parameters, contact model and `Solution` assembly as the
vector model; the NLP is `solvers.joint.nlp`, random starts `solvers.joint.initial`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from solvers.assembly import SolveRecord, assemble_solution
from solvers.contact_model import FrictionModel
from solvers.errors import MolEnvError, TaskStructureError
from solvers.ipopt import DEFAULT_IPOPT, IpoptStage, build_stage, nlp_layout, run_stage, stage_summary
from solvers.joint.initial import random_joint_guess
from solvers.joint.nlp import build_joint_nlp
from solvers.joint.state import joint_state
from solvers.objective import ObjectiveWeights, Variant
from solvers.robot import RobotModel
from solvers.solution import Solution
from solvers.tasks import Task, validate_task
from solvers.vector.nlp import PostureNLP, parameter_vector


class JointPostureProblem:
    """A joint-space posture NLP for one (robot, task structure, variant, weights, friction model).

    Arguments as `solvers.PostureProblem`; only variant "II" is built so far (`MolEnvError` otherwise).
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
        if variant != "II":
            raise MolEnvError(f"the joint-space model has variant 'II' only so far, got {variant!r}")
        if friction not in ("inscribed", "paper"):
            raise MolEnvError(f"friction must be 'inscribed' or 'paper', got {friction!r}")
        validate_task(task, robot)
        self.robot, self.task, self.variant = robot, task, variant
        self.weights = weights or ObjectiveWeights()
        self.friction: FrictionModel = friction
        self.ipopt_options = {**DEFAULT_IPOPT, **(ipopt_options or {})}
        nlp = build_joint_nlp(robot, task, weights=self.weights, friction=friction, torque_limits=torque_limits)
        self.stages: list[IpoptStage[PostureNLP]] = [build_stage(nlp, self.ipopt_options)]

    @property
    def nlp(self) -> PostureNLP:
        return self.stages[-1].nlp

    def solve(self, task: Task | None = None, init: str | np.ndarray = "random", seed: int | None = None) -> Solution:
        """Solve for `task` (default: the task the problem was built with; same structure) from a random start
        (`solvers.joint.initial`) or a flat normalised vector of this NLP. A failure is a status."""
        if task is None:
            task = self.task
        elif task.structure != self.task.structure:
            raise TaskStructureError(f"task {task.name!r} has another structure than {self.task.name!r}")
        validate_task(task, self.robot)
        stage = self.stages[0]
        if isinstance(init, str):
            if init != "random":
                raise MolEnvError(f"init must be 'random' or a flat array, got {init!r}")
            x0, start = random_joint_guess(stage.nlp, self.robot, task, np.random.default_rng(seed)), "random"
        else:
            x0, start = np.asarray(init, dtype=float).reshape(-1), "cold"
            if x0.size != stage.nlp.n_variables or not np.all(np.isfinite(x0)):
                raise MolEnvError(f"an initial vector must hold {stage.nlp.n_variables} finite numbers")
        result = run_stage(stage, x0, parameter_vector(stage.nlp, task), None, start)
        record = SolveRecord(
            variant=self.variant,
            friction=self.friction,
            weights=self.weights,
            x=result["x"],
            nlp_layout=nlp_layout(stage.nlp),
            result=result,
            stages=[stage_summary(result, joint_limits=False)],
            model="joint",
        )
        return assemble_solution(self.robot, task, joint_state(stage.nlp, self.robot, task, result["x"]), record)
