"""How large a feed-forward error the hold test catches: the verifier's detection threshold.

    from eval.verify.sensitivity import detection_threshold
    result = detection_threshold(sol)          # scans |scale - 1| = 1 %, 2 %, ... in both directions
    result.under, result.over                  # smallest δ at which ×(1 − δ) / ×(1 + δ) fails, or None

Every joint torque of the solution (`LimbSolution.joint_torques`, hence the root and middle feed-forward) is
multiplied by the scale; contact forces and torques are left as they are, so the solution's own statics
(`solution_statics`) still hold and the verdict comes from the simulation.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from solvers.errors import MolEnvError
from solvers.robots.model import RobotModel
from solvers.solution import Solution


class UnscaledSolutionFails(MolEnvError):
    """The solution fails the hold test before any scaling, so it has no detection threshold.

    Attributes:
        failed: the criteria the unscaled solution fails.
    """

    def __init__(self, message: str, failed: list[str]) -> None:
        super().__init__(message)
        self.failed = failed


DEFAULT_DELTAS: tuple[float, ...] = (0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08, 0.09, 0.10, 0.15, 0.20)


def scaled_feedforward(solution: Solution, scale: float) -> Solution:
    """A copy of `solution` whose joint torques [N·m] are multiplied by `scale`."""
    out = copy.deepcopy(solution)
    for limb in out.limbs.values():
        limb.joint_torques = limb.joint_torques * scale
    return out


@dataclass
class DetectionThreshold:
    """Result of `detection_threshold`.

    Attributes:
        task: the solution's task name.
        under, over: smallest δ of the scan at which the feed-forward ×(1 − δ), ×(1 + δ) fails the hold
            test, or None when no δ of the scan fails.
        trials: one row per run: scale, passed, failed criteria, open-loop share, PD share.
    """

    task: str
    under: float | None
    over: float | None
    trials: list[dict[str, Any]] = field(default_factory=list)

    @property
    def both(self) -> float | None:
        """The smallest δ at which both directions fail (the larger of `under` and `over`)."""
        return None if self.under is None or self.over is None else max(self.under, self.over)

    def to_dict(self) -> dict[str, Any]:
        return {"task": self.task, "under": self.under, "over": self.over, "both": self.both, "trials": self.trials}


def detection_threshold(
    solution: Solution, robot: RobotModel | None = None, deltas: Sequence[float] = DEFAULT_DELTAS, **verify_kwargs: Any
) -> DetectionThreshold:
    """Scan δ in ascending order, per direction, until `verify_solution` fails; see the module docstring.

    `verify_kwargs` go to `verify_solution` (duration_s, thresholds, settings, ...). The unscaled solution is
    checked first: a solution that does not pass raises `UnscaledSolutionFails` (its threshold is meaningless).
    """
    from eval.verify import verify_solution

    if not deltas or any(not (0.0 < d < 1.0) for d in deltas):
        raise MolEnvError(f"deltas must be numbers in (0, 1), got {list(deltas)}")
    trials: list[dict[str, Any]] = []

    def run(scale: float) -> bool:
        rep = verify_solution(scaled_feedforward(solution, scale), robot, **verify_kwargs)
        trials.append(
            {
                "scale": scale,
                "passed": rep.passed,
                "failed": rep.failed,
                "open_loop_share": rep.figures["open_loop_share"],
                "pd_share": rep.figures["pd_share"],
            }
        )
        return rep.passed

    if not run(1.0):
        raise UnscaledSolutionFails(
            f"{solution.task}: the unscaled solution fails the hold test ({', '.join(trials[0]['failed'])}); "
            "a detection threshold needs a solution that passes",
            trials[0]["failed"],
        )
    found: dict[int, float | None] = {}
    for sign in (-1, +1):
        found[sign] = next((d for d in sorted(deltas) if not run(1.0 + sign * d)), None)
    return DetectionThreshold(solution.task, found[-1], found[+1], trials)
