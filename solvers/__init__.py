"""Vector-based (molecule-inspired) multi-contact posture optimisation: robot model, tasks, NLPs.

Depends on numpy, scipy and casadi only (no gym, no torch).

The public names below are imported on first use (PEP 562), so that `import solvers.errors` (as `mol-env
--help` does) does not load casadi and scipy; `from solvers import PostureProblem` works as always.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

_WHERE = {
    "tasks.canonical": ["canonical_task", "canonical_task_names"],
    "errors": [
        "InvalidRobotError",
        "InvalidSolutionError",
        "InvalidTaskError",
        "MolEnvError",
        "NoSolutionFound",
        "OutputPathError",
        "TaskStructureError",
    ],
    "nlp.objective": ["ObjectiveWeights"],
    "nlp.base": ["PostureNLP"],
    "vector.nlp": ["build_posture_nlp"],
    "problem": ["PostureProblem", "make_problem", "problem_size", "solve_posture"],
    "joint.problem": ["JointPostureProblem"],
    "robots.model": ["LIMB_NAMES", "JointRange", "Limb", "RobotModel", "Segment", "Torso", "coman"],
    "solution": ["LimbSolution", "Solution"],
    "tasks.task": ["LimbTask", "Task", "contact", "reach", "validate_task"],
}
_MODULE_OF = {name: module for module, names in _WHERE.items() for name in names}

__all__ = [
    "LIMB_NAMES",
    "InvalidRobotError",
    "InvalidSolutionError",
    "InvalidTaskError",
    "JointPostureProblem",
    "JointRange",
    "Limb",
    "LimbSolution",
    "LimbTask",
    "MolEnvError",
    "NoSolutionFound",
    "ObjectiveWeights",
    "OutputPathError",
    "PostureNLP",
    "PostureProblem",
    "RobotModel",
    "Segment",
    "Solution",
    "Task",
    "TaskStructureError",
    "Torso",
    "build_posture_nlp",
    "canonical_task",
    "canonical_task_names",
    "coman",
    "contact",
    "make_problem",
    "problem_size",
    "reach",
    "solve_posture",
    "validate_task",
]


def __getattr__(name: str) -> Any:
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module 'solvers' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"solvers.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


if TYPE_CHECKING:
    from solvers.errors import (
        InvalidRobotError,
        InvalidSolutionError,
        InvalidTaskError,
        MolEnvError,
        NoSolutionFound,
        OutputPathError,
        TaskStructureError,
    )
    from solvers.joint.problem import JointPostureProblem
    from solvers.nlp.base import PostureNLP
    from solvers.nlp.objective import ObjectiveWeights
    from solvers.problem import PostureProblem, make_problem, problem_size, solve_posture
    from solvers.robots.model import LIMB_NAMES, JointRange, Limb, RobotModel, Segment, Torso, coman
    from solvers.solution import LimbSolution, Solution
    from solvers.tasks.canonical import canonical_task, canonical_task_names
    from solvers.tasks.task import LimbTask, Task, contact, reach, validate_task
    from solvers.vector.nlp import build_posture_nlp
