"""The best-known optimum of a task of a family, cheaply: one warm solve from the family's nominal optimum.

    ref = FamilyReference(problem, sampler, starts=5)
    sol = ref.optimum(task)              # Solution; one warm-started solve (a few iterations)

The nominal optimum is the best of `starts` random starts on the family's canonical task, solved once (on
first use) per instance. A family member is solved from it with IPOPT's warm-start path (multipliers
included), which on neighbours of the nominal task takes 1–10 iterations. Both environments take their
reference optimum from here, so "best known" means the same thing in both.
"""

from __future__ import annotations

from solvers.problem import PostureProblem
from solvers.solution import Solution
from solvers.tasks.sampling import TaskSampler
from solvers.tasks.task import Task

OBS_BOUND = 10.0  # every observation entry lies in [-OBS_BOUND, OBS_BOUND]


class FamilyReference:
    """Reference optima of a family's tasks (see the module docstring).

    Args:
        problem: the built solver of the family's structure.
        sampler: the family.
        starts: random starts on the nominal task (>= 1).
    """

    def __init__(self, problem: PostureProblem, sampler: TaskSampler, starts: int = 5) -> None:
        self.problem, self.sampler, self.starts = problem, sampler, starts
        self._nominal: Solution | None = None

    @property
    def nominal(self) -> Solution:
        """The best of `starts` random starts on the canonical task (a failed one if none succeeds)."""
        if self._nominal is None:
            sols = [self.problem.solve(task=self.sampler.nominal, seed=k) for k in range(self.starts)]
            ok = [s for s in sols if s.success]
            self._nominal = min(ok, key=lambda s: s.objective) if ok else sols[0]
        return self._nominal

    def optimum(self, task: Task) -> Solution:
        """`task` solved warm from the nominal optimum (cold from a random start when the nominal one failed)."""
        nominal = self.nominal
        return self.problem.solve(task=task, init=nominal if nominal.success else "random", seed=0)
