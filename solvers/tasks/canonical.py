"""The six tasks of the paper's Sec. IV (Fig. 5), placed for the `coman()` model, or scaled to another robot.

Positions [m]. The paper gives no coordinates; coman()'s are this project's choices, each reachable by
`coman()`. Feet are patch contacts (the robot has soles), hands are point contacts.

`canonical_task(name, robot)` places the same task in `robot`'s dimensions (`solvers.robots.dimensions`): each
coordinate is coman()'s times the ratio of the robot's dimension that sets it to coman()'s (`task_scales`):

| scale | ratio of | scales |
|---|---|---|
| stance | hip width | the feet's (and the picked object's) lateral positions |
| leg | leg length | the feet's sagittal positions, the step's height and depth, the object's position and height |
| shoulders | shoulder width | the hands' lateral positions on the ground |
| body | leg + torso + arm length | the hands' sagittal positions (ground and walls) |
| shoulder_height | leg length + torso height | the hands' heights on the walls |
| wall | half the shoulder width + arm length | the walls' distance from the sagittal plane |

For `coman()` (or no robot) every ratio is exactly 1.0, so its tasks are bit-identical to the unscaled ones.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

from solvers.errors import InvalidTaskError
from solvers.tasks.task import FREE, Task, contact, reach

if TYPE_CHECKING:
    from solvers.robots.model import RobotModel

GROUND_MU = 0.8
WALL_MU = 0.8
UNIT_SCALES = {"stance": 1.0, "leg": 1.0, "shoulders": 1.0, "body": 1.0, "shoulder_height": 1.0, "wall": 1.0}
Scales = dict[str, float]


def task_scales(robot: RobotModel | None) -> Scales:
    """The ratios of the module docstring's table for `robot` against `coman()` [-] (all 1.0 for None)."""
    if robot is None:
        return dict(UNIT_SCALES)
    from solvers.robots.dimensions import robot_dimensions
    from solvers.robots.model import coman

    d, c = robot_dimensions(robot), robot_dimensions(coman())
    return {
        "stance": d.hip_width / c.hip_width,
        "leg": d.leg_length / c.leg_length,
        "shoulders": d.shoulder_width / c.shoulder_width,
        "body": (d.leg_length + d.torso_height + d.arm_length) / (c.leg_length + c.torso_height + c.arm_length),
        "shoulder_height": (d.leg_length + d.torso_height) / (c.leg_length + c.torso_height),
        "wall": (0.5 * d.shoulder_width + d.arm_length) / (0.5 * c.shoulder_width + c.arm_length),
    }


def _foot(x: float, y: float, z: float = 0.0) -> object:
    return contact((x, y, z), friction=GROUND_MU, contact_type="patch")


def _hand_on_ground(x: float, y: float) -> object:
    return contact((x, y, 0.0), friction=GROUND_MU, contact_type="point")


def quadruped_sym(s: Scales = UNIT_SCALES) -> Task:
    return Task(
        "quadruped_sym",
        {
            "rleg": _foot(-0.20 * s["leg"], -0.09 * s["stance"]),
            "lleg": _foot(-0.20 * s["leg"], 0.09 * s["stance"]),
            "rarm": _hand_on_ground(0.25 * s["body"], -0.17 * s["shoulders"]),
            "larm": _hand_on_ground(0.25 * s["body"], 0.17 * s["shoulders"]),
        },
        "symmetric quadruped posture: both feet and both hands on the ground",
    )


def quadruped_asym(s: Scales = UNIT_SCALES) -> Task:
    return Task(
        "quadruped_asym",
        {
            "rleg": _foot(-0.25 * s["leg"], -0.11 * s["stance"]),
            "lleg": _foot(-0.12 * s["leg"], 0.08 * s["stance"]),
            "rarm": _hand_on_ground(0.30 * s["body"], -0.20 * s["shoulders"]),
            "larm": _hand_on_ground(0.18 * s["body"], 0.14 * s["shoulders"]),
        },
        "asymmetric quadruped posture: feet and hands staggered",
    )


def standing(s: Scales = UNIT_SCALES) -> Task:
    return Task(
        "standing",
        {"rleg": _foot(0.0, -0.073 * s["stance"]), "lleg": _foot(0.0, 0.073 * s["stance"]), "rarm": FREE, "larm": FREE},
        "normal standing on both feet, arms free",
    )


def single_support(s: Scales = UNIT_SCALES) -> Task:
    return Task(
        "single_support",
        {"lleg": _foot(0.0, 0.073 * s["stance"]), "rleg": FREE, "rarm": FREE, "larm": FREE},
        "standing on the left foot, the other limbs free",
    )


def pick_object(s: Scales = UNIT_SCALES) -> Task:
    return Task(
        "pick_object",
        {
            "rleg": _foot(0.0, -0.09 * s["stance"]),
            "lleg": _foot(0.0, 0.09 * s["stance"]),
            "rarm": reach((0.22 * s["leg"], -0.10 * s["stance"], 0.10 * s["leg"])),
            "larm": FREE,
        },
        "picking an object near the ground with the right hand (reach, no force), both feet down",
    )


def stairs_walls(s: Scales = UNIT_SCALES) -> Task:
    wall_y, wall_z = 0.32 * s["wall"], 0.65 * s["shoulder_height"]
    return Task(
        "stairs_walls",
        {
            "rleg": _foot(0.0, -0.09 * s["stance"], 0.0),
            "lleg": _foot(0.22 * s["leg"], 0.09 * s["stance"], 0.12 * s["leg"]),
            "rarm": contact(
                (0.15 * s["body"], -wall_y, wall_z), normal=(0.0, 1.0, 0.0), friction=WALL_MU, contact_type="point"
            ),
            "larm": contact(
                (0.15 * s["body"], wall_y, wall_z), normal=(0.0, -1.0, 0.0), friction=WALL_MU, contact_type="point"
            ),
        },
        f"stair climbing (left foot one {0.12 * s['leg']:.2f} m step up) with both hands pressing on side walls",
    )


CANONICAL_TASKS: dict[str, Callable[..., Task]] = {
    "quadruped_sym": quadruped_sym,
    "quadruped_asym": quadruped_asym,
    "standing": standing,
    "single_support": single_support,
    "pick_object": pick_object,
    "stairs_walls": stairs_walls,
}


def canonical_task_names() -> list[str]:
    """The six canonical task names, in the paper's order."""
    return list(CANONICAL_TASKS)


def canonical_task(name: str, robot: RobotModel | str | None = None) -> Task:
    """The canonical task `name`, placed for `robot` (a `RobotModel` or a name/path for `load_robot`; None or
    coman(): the unscaled task). See the module docstring for how each coordinate scales."""
    try:
        make = CANONICAL_TASKS[name]
    except KeyError:
        raise InvalidTaskError(f"unknown canonical task {name!r}; choose one of {canonical_task_names()}") from None
    if robot is None:
        return make()
    if isinstance(robot, str):
        from solvers.robots.catalog import load_robot

        robot = load_robot(robot)
    return make(task_scales(robot))
