"""Robot models: the molecule model's bodies (torso, four 3 + 1 DOF limbs), a name or a path loaded one way.

* `solvers.robots.model`: `RobotModel`, its parts, `coman()` (the embedded default), validation, fingerprint;
* `solvers.robots.kinematics`: joint angles of a posture's segment vectors (root and middle joints, ranges);
* `solvers.robots.catalog`: robots by name or URDF path (`load_robot`, `robot_names`);
* `solvers.robots.urdf`: a humanoid's URDF lumped into a `RobotModel` (`robot_from_urdf`, `UrdfRobot`), with
  its fidelity table and defects. Reading a URDF needs the `robots` extra (pinocchio, example-robot-data);
  importing this package does not.
"""

from __future__ import annotations

from typing import Any

from solvers.robots.catalog import (
    example_robot_data_dir,
    load_robot,
    load_urdf_robot,
    resolve_robot,
    robot_names,
)
from solvers.robots.model import (
    LIMB_NAMES,
    UP,
    JointRange,
    Limb,
    RobotModel,
    Segment,
    Torso,
    coman,
    robot_fingerprint,
    validate_robot,
)

__all__ = [
    "LIMB_NAMES",
    "UP",
    "JointRange",
    "Limb",
    "RobotModel",
    "Segment",
    "Torso",
    "UrdfRobot",
    "coman",
    "example_robot_data_dir",
    "load_robot",
    "load_urdf_robot",
    "resolve_robot",
    "robot_fingerprint",
    "robot_from_urdf",
    "robot_names",
    "validate_robot",
]


def __getattr__(name: str) -> Any:
    """`robot_from_urdf` and `UrdfRobot` (solvers.robots.urdf, pinocchio) are imported on first use."""
    if name in ("robot_from_urdf", "UrdfRobot"):
        from solvers.robots import urdf

        return getattr(urdf, name)
    raise AttributeError(f"module 'solvers.robots' has no attribute {name!r}")
