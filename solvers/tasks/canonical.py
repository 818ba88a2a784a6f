"""The six tasks of the paper's Sec. IV (Fig. 5), placed for the `coman()` model. Positions [m].

The paper gives no coordinates; these are this project's choices, each reachable by `coman()`.
Feet are patch contacts (the robot has soles), hands are point contacts.
"""

from __future__ import annotations

from collections.abc import Callable

from solvers.errors import InvalidTaskError
from solvers.tasks.task import FREE, Task, contact, reach

GROUND_MU = 0.8
WALL_MU = 0.8


def _foot(x: float, y: float, z: float = 0.0) -> object:
    return contact((x, y, z), friction=GROUND_MU, contact_type="patch")


def _hand_on_ground(x: float, y: float) -> object:
    return contact((x, y, 0.0), friction=GROUND_MU, contact_type="point")


def quadruped_sym() -> Task:
    return Task(
        "quadruped_sym",
        {
            "rleg": _foot(-0.20, -0.09),
            "lleg": _foot(-0.20, 0.09),
            "rarm": _hand_on_ground(0.25, -0.17),
            "larm": _hand_on_ground(0.25, 0.17),
        },
        "symmetric quadruped posture: both feet and both hands on the ground",
    )


def quadruped_asym() -> Task:
    return Task(
        "quadruped_asym",
        {
            "rleg": _foot(-0.25, -0.11),
            "lleg": _foot(-0.12, 0.08),
            "rarm": _hand_on_ground(0.30, -0.20),
            "larm": _hand_on_ground(0.18, 0.14),
        },
        "asymmetric quadruped posture: feet and hands staggered",
    )


def standing() -> Task:
    return Task(
        "standing",
        {"rleg": _foot(0.0, -0.073), "lleg": _foot(0.0, 0.073), "rarm": FREE, "larm": FREE},
        "normal standing on both feet, arms free",
    )


def single_support() -> Task:
    return Task(
        "single_support",
        {"lleg": _foot(0.0, 0.073), "rleg": FREE, "rarm": FREE, "larm": FREE},
        "standing on the left foot, the other limbs free",
    )


def pick_object() -> Task:
    return Task(
        "pick_object",
        {"rleg": _foot(0.0, -0.09), "lleg": _foot(0.0, 0.09), "rarm": reach((0.22, -0.10, 0.10)), "larm": FREE},
        "picking an object near the ground with the right hand (reach, no force), both feet down",
    )


def stairs_walls() -> Task:
    return Task(
        "stairs_walls",
        {
            "rleg": _foot(0.0, -0.09, 0.0),
            "lleg": _foot(0.22, 0.09, 0.12),
            "rarm": contact((0.15, -0.32, 0.65), normal=(0.0, 1.0, 0.0), friction=WALL_MU, contact_type="point"),
            "larm": contact((0.15, 0.32, 0.65), normal=(0.0, -1.0, 0.0), friction=WALL_MU, contact_type="point"),
        },
        "stair climbing (left foot one 0.12 m step up) with both hands pressing on side walls",
    )


CANONICAL_TASKS: dict[str, Callable[[], Task]] = {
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


def canonical_task(name: str) -> Task:
    try:
        return CANONICAL_TASKS[name]()
    except KeyError:
        raise InvalidTaskError(f"unknown canonical task {name!r}; choose one of {canonical_task_names()}") from None
