"""`JointPostureProblem`: the joint-space baseline with `PostureProblem`'s API, variants I, II and III.

    problem = JointPostureProblem(coman(), canonical_task("standing"), variant="III")
    sol = problem.solve(seed=0)        # sol.model == "joint"; same Solution JSON as the vector model

It is `PostureProblem` with the formulation swapped: the same stages (variant III = II, then I from II's
posture), IPOPT runner and options (`solvers.ipopt`), parameters, contact model, starts ("random", a `Solution`
of either model, a flat vector; warm with multipliers) and `Solution` assembly. Only the NLP (`solvers.joint.nlp`),
the random starts and the solution → vector map (`solvers.joint.initial`) and the vector → statics map
(`solvers.joint.state`) are the joint model's.

Stage II → stage I of variant III: stage I starts from stage II's posture with the knee/elbow axes
reconstructed as for the vector model (`solvers.kinematics.middle_axis`), its angles put into the ranges
(`solvers.joint.initial.into_bounds`), the forces and torques of stage II, and IPOPT's default barrier start.

Both stages have the same variables and constraints (only the bounds of q differ), so a flat-array init starts
at the first stage; a `Solution` init of variant I/III starts variant III at stage I.
"""

from __future__ import annotations

import numpy as np

from solvers.assembly import StaticState
from solvers.contact_model import FrictionModel
from solvers.joint.initial import joint_vector_from_solution, random_joint_guess
from solvers.joint.nlp import build_joint_nlp
from solvers.joint.state import joint_state
from solvers.objective import ObjectiveWeights
from solvers.problem import PostureProblem, from_joint_limits, problem_size
from solvers.robot import RobotModel
from solvers.solution import Solution
from solvers.tasks import Task
from solvers.vector.nlp import PostureNLP


class JointPostureProblem(PostureProblem):
    """A joint-space posture NLP for one (robot, task structure, variant, weights, friction model).

    Arguments as `solvers.PostureProblem` (variant "I", "II" or "III"); `solve` and `posture_solution` as
    there, with solutions of `model` "joint".
    """

    model = "joint"
    nlp_builder = staticmethod(build_joint_nlp)

    def _random_start(self, nlp: PostureNLP, task: Task, rng: np.random.Generator) -> np.ndarray:
        return random_joint_guess(nlp, self.robot, task, rng)

    def _from_solution(self, nlp: PostureNLP, sol: Solution, staged: bool) -> np.ndarray:
        return joint_vector_from_solution(nlp, self.robot, sol, keep_axes=not staged and from_joint_limits(sol))

    def _layout_matches(self, sol: Solution, nlp: PostureNLP) -> bool:
        # both stages have one layout; a point of the unbounded stage is not one of the bounded stage
        return super()._layout_matches(sol, nlp) and from_joint_limits(sol) == nlp.joint_limits

    def _state(self, nlp: PostureNLP, task: Task, x: np.ndarray) -> StaticState:
        return joint_state(nlp, self.robot, task, x)


def joint_problem_size(
    robot: RobotModel, task: Task, weights: ObjectiveWeights | None = None, friction: FrictionModel = "inscribed"
) -> dict[str, dict[str, int]]:
    """N and M of the joint-space NLP for `task`'s structure, labelled as `solvers.problem.problem_size`.
    Joint limits are bounds, so variants I and II have the same N and M."""
    return problem_size(robot, task, weights, friction, build=build_joint_nlp)
