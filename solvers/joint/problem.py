"""`JointPostureProblem`: the joint-space baseline with `PostureProblem`'s API, variants I, II and III.

    problem = JointPostureProblem(coman(), canonical_task("standing"), variant="III")
    sol = problem.solve(seed=0)        # sol.model == "joint"; same Solution JSON as the vector model

It is `PostureProblem(..., model="joint")`: the same stages, IPOPT runner and options, parameters, contact model,
starts and `Solution` assembly, with the joint formulation (`solvers.joint.formulation.JOINT`).
"""

from __future__ import annotations

from typing import Any

from solvers.nlp.objective import Variant
from solvers.problem import PostureProblem
from solvers.robots.model import RobotModel
from solvers.tasks.task import Task


class JointPostureProblem(PostureProblem):
    """A joint-space posture NLP: `PostureProblem` with `model="joint"` (same arguments, `solve` and
    `posture_solution`)."""

    def __init__(self, robot: RobotModel, task: Task, variant: Variant = "II", **kwargs: Any) -> None:
        super().__init__(robot, task, variant, **kwargs, model="joint")
