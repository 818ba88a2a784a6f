"""A formulation: what differs between posture parameterisations behind one `PostureProblem`.

`PostureProblem` runs the same stages, IPOPT runner, starts and `Solution` assembly for every formulation; a
`Formulation` names the few functions that are a parameterisation's own: its NLP builder, its random start, a
`Solution` → solver vector map, and a solver vector → SI statics map. `solvers.vector.formulation.VECTOR` and
`solvers.joint.formulation.JOINT` are the two; `solvers.problem.FORMULATIONS` lists them by name.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from solvers.ipopt import nlp_layout
from solvers.nlp.base import PostureNLP
from solvers.robots.model import RobotModel
from solvers.solution import Solution
from solvers.tasks.task import Task

if TYPE_CHECKING:
    from solvers.assembly import StaticState


def from_joint_limits(sol: Solution) -> bool:
    """Whether `sol` comes from a joint-limited stage (variant I, or stage I of variant III); without stages (an
    unsolved posture), whether its variant has joint limits."""
    if sol.stages:
        return bool(sol.stages[-1].get("joint_limits"))
    return sol.variant != "II"


@dataclass(frozen=True)
class Formulation:
    """A posture parameterisation's own functions (normalised solver vectors, SI solutions).

    Attributes:
        name: `Solution.model` of its solutions ("vector", "joint").
        build_nlp: (robot, task, *, joint_limits, weights, friction, torque_limits) → `PostureNLP`.
        random_start: (nlp, robot, task, rng) → the paper's random start of `nlp`.
        from_solution: (nlp, robot, sol, staged) → the vector of `nlp` holding `sol`'s posture and forces;
            `staged`: `sol` is the previous stage's result within one variant III solve.
        state: (nlp, robot, task, x) → the SI statics (`solvers.assembly.StaticState`) of the vector `x`.
        turn_into_range: (nlp, robot, x, p, mode, score=None) → (x, turns): the vector `x` of the joint-limited
            `nlp` with the limbs bent the wrong way turned about their root-end lines (`solvers.vector.swivel`;
            `score`, a vector → its merit, chooses among equivalent turns), or None where the formulation has no
            such move.
        stages_share_layout: the stages with and without joint limits have one layout (limits are bounds), so
            a solution's layout alone does not say which stage its multipliers belong to.
    """

    name: str
    build_nlp: Callable[..., PostureNLP]
    random_start: Callable[[PostureNLP, RobotModel, Task, np.random.Generator], np.ndarray]
    from_solution: Callable[[PostureNLP, RobotModel, Solution, bool], np.ndarray]
    state: Callable[[PostureNLP, RobotModel, Task, np.ndarray], StaticState]
    stages_share_layout: bool = False
    turn_into_range: Callable[..., tuple[np.ndarray, list[Any]]] | None = None

    def layout_matches(self, sol: Solution, nlp: PostureNLP) -> bool:
        """Whether `sol.x` and its multipliers are a point of `nlp` (same named blocks, same stage)."""
        same = sol.nlp_layout is not None and sol.nlp_layout == nlp_layout(nlp)
        return same and (not self.stages_share_layout or from_joint_limits(sol) == nlp.joint_limits)

    def starts_at_limits(self, sol: Solution) -> bool:
        """Whether a `Solution` init of variant III starts directly at stage I: it has knee/elbow axes from a
        joint-limited stage (a joint-space variant-II solution has axes too, outside the ranges)."""
        return all(ls.middle_axis is not None for ls in sol.limbs.values()) and from_joint_limits(sol)
