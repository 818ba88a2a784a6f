"""Canonical solutions of URDF robots, solved once per test session and shared by the modules that hold, place
or check them (treat them as read-only)."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from solvers import PostureProblem, canonical_task
from solvers.robots import load_urdf_robot
from solvers.robots.euler import DEFAULT_ORDER
from solvers.robots.kinematics import root_and_middle_angles
from solvers.robots.model import JointRange
from solvers.robots.posture import model_frame
from solvers.robots.urdf import UrdfRobot
from solvers.solution import Solution

# the Talos's shoulders as a pitch-roll-yaw box, as read before the proper Euler orders [rad]
BOX_SHOULDERS = {
    "rarm": {"root_pitch": (-2.6647, 0.4269), "root_roll": (-1.5208, 0.0), "root_yaw": (-1.5458, 1.5458)},
    "larm": {"root_pitch": (-2.6647, 0.4269), "root_roll": (0.0, 1.5208), "root_yaw": (-1.5458, 1.5458)},
}


@functools.lru_cache(maxsize=1)
def boxed_talos() -> UrdfRobot:
    """The Talos with its shoulders read as before the proper Euler orders: pitch-roll-yaw with the bounding box
    of their reach, the reference angles in that order (the model and its `UrdfLimb`s alike). Its solved arm
    frames are not all reachable by the real shoulder (stairs_walls: 7.9° / 9.4° misses), the cases the swivel
    turn and the hand's re-pose were built on."""
    lumped = load_urdf_robot("talos")
    limbs, infos = dict(lumped.model.limbs), dict(lumped.limbs)
    for n, ranges in BOX_SHOULDERS.items():
        box = {k: JointRange(*r) for k, r in ranges.items()}
        limbs[n] = dataclasses.replace(limbs[n], root_order=DEFAULT_ORDER, root_reference=None, **box)
        info = infos[n]
        F = model_frame(info.reference_angles, info.root)  # the real reference frame
        c, s = np.cos(info.reference_angles["middle"]), np.sin(info.reference_angles["middle"])
        x1, y1, z1 = -F[:, 2], F[:, 1], F[:, 0]
        ref = root_and_middle_angles(np.eye(3), x1, y1, c * x1 - s * z1, DEFAULT_ORDER)
        infos[n] = dataclasses.replace(info, root_order=DEFAULT_ORDER, root_reference=None, reference_angles=ref)
    return dataclasses.replace(lumped, model=lumped.model.with_changes(limbs=limbs), limbs=infos)


@functools.lru_cache(maxsize=8)
def boxed_solution(task: str) -> Solution:
    """`task` solved on `boxed_talos()`, variant III, seed 0."""
    model = boxed_talos().model
    return PostureProblem(model, canonical_task(task, model), variant="III").solve(seed=0)


@functools.lru_cache(maxsize=8)
def canonical_solution(robot: str, task: str) -> Solution:
    """`task` solved on the catalog robot `robot` (its default model), variant III, seed 0."""
    model = load_urdf_robot(robot).model
    return PostureProblem(model, canonical_task(task, model), variant="III").solve(seed=0)
