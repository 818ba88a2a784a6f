"""Robot models: the molecule model's bodies (torso, four 3 + 1 DOF limbs), a name or a path loaded one way.

* `solvers.robots.model`: `RobotModel`, its parts, `coman()` (the embedded default), validation, fingerprint;
* `solvers.robots.kinematics`: joint angles of a posture's segment vectors (root and middle joints, ranges).
"""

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
    "coman",
    "robot_fingerprint",
    "validate_robot",
]
