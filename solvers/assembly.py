"""From the SI statics of a posture and the solver's record to a `Solution`, for every formulation.

A formulation turns its solver vector into a `StaticState` (SI units, world frame) and its runner output into
a `SolveRecord`; `assemble_solution` then derives everything a `Solution` carries from those and the robot and
task alone: joint and CoM positions, segment data, contact data (CoP square, twist bound), joint torques by
moment balance when the formulation has none, and joint angles when it has the middle-joint axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from solvers.nlp.contact_model import FrictionModel, cop_half_width, friction_factor, torsion_coefficient
from solvers.nlp.objective import ObjectiveWeights
from solvers.nlp.sole_polygon import polygon_on_surface
from solvers.robots.kinematics import range_violations, root_and_middle_angles
from solvers.robots.model import LIMB_NAMES, UP, Limb, RobotModel
from solvers.solution import LazyLimbs, LimbSolution, Solution
from solvers.tasks.task import LimbTask, Task
from solvers.vectors import cross3


@dataclass(frozen=True)
class LimbStatics:
    """One limb in SI units, world frame.

    x1, x2: unit vectors of the upper and lower segment (root → middle joint, middle joint → end);
    force [N] and contact_torque [N·m] of the environment on the limb's end (zero without contact);
    joint_torques [N·m], rows root and middle joint, parent on child, or None (then derived by moment balance);
    middle_axis: the unit middle-joint axis y1, or None (no joint angles reported).
    """

    x1: np.ndarray
    x2: np.ndarray
    force: np.ndarray
    contact_torque: np.ndarray
    joint_torques: np.ndarray | None = None
    middle_axis: np.ndarray | None = None


@dataclass(frozen=True)
class StaticState:
    """A posture with its forces: base b [m] (pelvis centre), torso frame (rows e1, e2, e3), limbs by name."""

    base: np.ndarray
    torso_frame: np.ndarray
    limbs: dict[str, LimbStatics]


@dataclass(frozen=True)
class Outcome:
    """Which run of a solve is its result (`kept`), and what its `Solution` says beyond that run, over every run
    (`solvers.starts.StartPlan.outcome`): the guess record, status, start label, iterations and time [s]; None
    keeps the run's own."""

    kept: int
    guess: dict[str, Any] | None = None
    status: str | None = None
    start: str | None = None
    iterations: int | None = None
    solve_time_s: float | None = None


@dataclass(frozen=True)
class SolveRecord:
    """What the solver says about a solve.

    result: the last stage's runner output (`solvers.ipopt.call`; empty when nothing was solved);
    stages: one summary per stage that ran (status, iterations, solve_time_s [s], success, start, ...);
    x: the formulation's solver vector; nlp_layout: its named blocks (`solvers.ipopt.nlp_layout`);
    model: the formulation's name (`solvers.solution.MODELS`);
    outcome: for a solve of several runs (`solvers.starts.StartPlan.outcome`), what the `Solution` says beyond
        the kept run: `guess`, and the status, start label, iterations and time over every run; None otherwise;
    timings: wall times [s] of the solve's steps before this assembly (`Solution.timings`), or None.
    """

    variant: str
    friction: FrictionModel
    weights: ObjectiveWeights
    x: np.ndarray
    nlp_layout: dict[str, dict[str, list[int]]]
    result: dict[str, Any] = field(default_factory=dict)
    stages: list[dict[str, Any]] = field(default_factory=list)
    model: str = "vector"
    outcome: Outcome | None = None
    timings: dict[str, float] | None = None


def _lower_end(limb: Limb, lt: LimbTask, mid: np.ndarray, x2: np.ndarray) -> tuple[np.ndarray | None, np.ndarray]:
    """(The ankle, the end point) [m] of a limb whose middle joint is at `mid`: for a foot with an ankle height
    (`Limb.sole_height` > 0) the lower segment ends at the ankle, and the end point (the sole) lies that height
    below it along the surface normal when flat on a surface (a patch contact), else along the segment; the
    ankle is None for a limb without one (the end point is the lower segment's end)."""
    if limb.sole_height <= 0:
        return None, mid + limb.lower.length * x2
    ankle = mid + limb.lower.length * x2
    if lt.mode == "contact" and lt.contact_type == "patch":
        return ankle, ankle - limb.sole_height * np.asarray(lt.frame[2], dtype=float)
    return ankle, ankle + limb.sole_height * x2


def assemble_solution(robot: RobotModel, task: Task, state: StaticState, record: SolveRecord) -> Solution:
    """The `Solution` (SI units, world frame) of `state` for `task`, with the solver metadata of `record`; its
    limbs are worked out on first use (`solvers.solution.LazyLimbs`, `assemble_limbs`)."""
    base, E = state.base, state.torso_frame
    gvec = -UP * robot.gravity
    friction, nlp_layout = record.friction, record.nlp_layout  # what the limbs need of the record, not all of it
    result, stages, outcome = record.result, record.stages, record.outcome or Outcome(0)
    ok = all(s["success"] for s in stages) if stages else bool(result.get("success"))
    status = result.get("status", "not_solved")
    if len(stages) > 1 and not stages[0]["success"]:
        status = f"stage II: {stages[0]['status']}"
    return Solution(
        status=status if outcome.status is None else outcome.status,
        success=ok,
        objective=float(result.get("objective", math.nan)),
        iterations=sum(s["iterations"] for s in stages) if outcome.iterations is None else outcome.iterations,
        solve_time_s=sum(s["solve_time_s"] for s in stages) if outcome.solve_time_s is None else outcome.solve_time_s,
        variant=record.variant,
        friction_model=record.friction,
        weights=record.weights.to_dict(),
        robot=robot.name,
        task=task.name,
        gravity=gvec,
        base=base,
        torso_frame=E,
        torso_mass=robot.torso.mass,
        torso_com=base + E.T @ np.asarray(robot.torso.com_offset),
        limbs=LazyLimbs(lambda: assemble_limbs(robot, task, state, friction, nlp_layout)),
        max_residual=float(result.get("max_residual", math.nan)),
        residuals=result.get("residuals", {}),
        stages=stages,
        x=record.x.copy(),
        start=outcome.start or (stages[0]["start"] if stages else "random"),
        lam_g=result.get("lam_g"),
        lam_x=result.get("lam_x"),
        nlp_layout=record.nlp_layout,
        model=record.model,
        guess=outcome.guess,
        timings=record.timings,
    )


def assemble_limbs(
    robot: RobotModel,
    task: Task,
    state: StaticState,
    friction: FrictionModel,
    nlp_layout: dict[str, dict[str, list[int]]],
) -> dict[str, LimbSolution]:
    """Every limb of `state` as a `LimbSolution` (SI units, world frame): joints, segments, the contact's data,
    joint torques (by moment balance where the formulation has none) and joint angles (where it has the middle
    axis); `nlp_layout`: the solved stage's (whether it has the CoP polygon's rows)."""
    base, E = state.base, state.torso_frame
    gvec = -UP * robot.gravity
    mu_scale = friction_factor(friction)
    limbs: dict[str, LimbSolution] = {}
    for n in LIMB_NAMES:
        limb, lt, st = robot.limbs[n], task.limbs[n], state.limbs[n]
        x1, x2, force, torque = st.x1, st.x2, st.force, st.contact_torque
        root = base + E.T @ np.asarray(limb.root_offset)
        mid = root + limb.upper.length * x1
        ankle, end = _lower_end(limb, lt, mid, x2)
        c1 = root + limb.upper.com_ratio * limb.upper.length * x1
        c2 = mid + limb.lower.com_ratio * limb.lower.length * x2
        if st.joint_torques is not None:
            jt = st.joint_torques
        else:  # torques are not variables (Q_tau = 0): moment balance of the distal bodies
            t2 = -(cross3(c2 - mid, limb.lower.mass * gvec) + cross3(end - mid, force) + torque)
            t1 = -(
                cross3(c1 - root, limb.upper.mass * gvec)
                + cross3(c2 - root, limb.lower.mass * gvec)
                + cross3(end - root, force)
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
            torsion_limit=(torsion_coefficient(limb, lt.friction * mu_scale) if lt.contact_type == "patch" else 0.0),
        )
        if ankle is not None:
            ls.ankle = ankle
        # the polygon bounds the CoP where this stage's NLP has its rows (the joint-limited stage), not the square
        polygon_rows = f"{n}.cop_polygon" in nlp_layout.get("constraints", {})
        if polygon_rows and limb.sole_polygon is not None and limb.ankle is not None and st.middle_axis is not None:
            ls.cop_polygon = polygon_on_surface(limb, np.asarray(lt.frame), x2, st.middle_axis)
        if st.middle_axis is not None:
            ls.middle_axis = st.middle_axis
            ls.joint_angles = root_and_middle_angles(E, x1, st.middle_axis, x2, limb.root)
            ls.range_violations = range_violations(ls.joint_angles, limb)
        limbs[n] = ls
    return limbs
