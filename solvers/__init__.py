"""Vector-based (molecule-inspired) multi-contact posture optimisation: robot model, tasks, NLPs.

Depends on numpy, scipy and casadi only (no gym, no torch).
"""

from solvers.canonical import canonical_task, canonical_task_names
from solvers.errors import (
    InvalidRobotError,
    InvalidSolutionError,
    InvalidTaskError,
    MolEnvError,
    NoSolutionFound,
    TaskStructureError,
)
from solvers.nlp import ObjectiveWeights, PostureNLP, build_posture_nlp
from solvers.problem import PostureProblem, problem_size, solve_posture
from solvers.robot import LIMB_NAMES, JointRange, Limb, RobotModel, Segment, Torso, coman
from solvers.solution import LimbSolution, Solution
from solvers.tasks import LimbTask, Task, contact, reach, validate_task

__all__ = [
    "LIMB_NAMES", "InvalidRobotError", "InvalidSolutionError", "InvalidTaskError", "JointRange", "Limb",
    "LimbSolution", "LimbTask", "MolEnvError", "NoSolutionFound", "ObjectiveWeights", "PostureNLP",
    "PostureProblem", "RobotModel", "Segment", "Solution", "Task", "TaskStructureError", "Torso",
    "build_posture_nlp", "canonical_task", "canonical_task_names", "coman", "contact", "problem_size", "reach",
    "solve_posture", "validate_task",
]
