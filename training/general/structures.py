"""Tasks of contact structures the six families do not have, built by hand for `coman()`: the general
warm-starter's training and test tasks until the general task generator lands (issue 20, item 1).

    task = sample_structure("wall_right", np.random.default_rng(0))    # feet + right hand on a side wall
    TRAIN_STRUCTURES, HELD_OUT_STRUCTURES                               # names; the held-out ones never train

Each structure draws its geometry uniformly (positions [m], angles [deg]):

* feet around a stance (±3 cm, yaw ±10°, tilt 0–5°, μ 0.6–1.0);
* hands on side walls (0.25–0.32 m from the sagittal plane, 0.6–0.85 m high, wall yaw ±15°), on a front wall
  (0.28–0.36 m ahead, 0.6–0.8 m high), on a table (0.25–0.32 m ahead, 0.40–0.55 m high), on the ground ahead;
* or reaching a ball of 8 cm around a point near the ground (at 0.45 m with the other hand on a wall).

A draw that fails `validate_task` is drawn again. `task.extra` holds {"structure": name} and no "family" key,
so the per-family models serve these tasks only by structure (they know none of them).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from solvers.errors import InvalidTaskError, MolEnvError
from solvers.robots.model import coman
from solvers.tasks.task import FREE, LimbTask, Task, contact, reach, validate_task

Draw = Callable[[np.random.Generator], dict[str, LimbTask]]


def _u(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi))


def _yawed(v: tuple[float, float, float], deg: float) -> np.ndarray:
    a = math.radians(deg)
    x, y, z = v
    return np.array([x * math.cos(a) - y * math.sin(a), x * math.sin(a) + y * math.cos(a), z])


def _foot(rng: np.random.Generator, x: float, y: float) -> LimbTask:
    """A sole on the ground near (x, y, 0): ±3 cm, yaw ±10°, tilt 0–5° about a random horizontal axis."""
    tilt, az = math.radians(_u(rng, 0.0, 5.0)), _u(rng, 0.0, 2 * math.pi)
    normal = np.array([math.sin(tilt) * math.cos(az), math.sin(tilt) * math.sin(az), math.cos(tilt)])
    point = (x + _u(rng, -0.03, 0.03), y + _u(rng, -0.03, 0.03), 0.0)
    return contact(point, normal, _yawed((1.0, 0.0, 0.0), _u(rng, -10, 10)), _u(rng, 0.6, 1.0), "patch")


def _feet(rng: np.random.Generator, x: float = 0.0) -> dict[str, LimbTask]:
    return {"rleg": _foot(rng, x, -0.09), "lleg": _foot(rng, x, 0.09)}


def _side_wall(rng: np.random.Generator, side: float) -> LimbTask:
    """A hand on a wall on the right (side −1) or left (+1), its normal towards the robot."""
    yaw = _u(rng, -15, 15)
    point = (_u(rng, 0.05, 0.25), side * _u(rng, 0.25, 0.32), _u(rng, 0.6, 0.85))
    return contact(point, _yawed((0.0, -side, 0.0), yaw), (1.0, 0.0, 0.0), _u(rng, 0.6, 1.0), "point")


def _front_wall(rng: np.random.Generator, y: float) -> LimbTask:
    point = (_u(rng, 0.28, 0.36), y + _u(rng, -0.04, 0.04), _u(rng, 0.6, 0.8))
    return contact(point, _yawed((-1.0, 0.0, 0.0), _u(rng, -15, 15)), (0.0, 0.0, 1.0), _u(rng, 0.6, 1.0), "point")


def _table(rng: np.random.Generator, y: float) -> LimbTask:
    point = (_u(rng, 0.25, 0.32), y + _u(rng, -0.04, 0.04), _u(rng, 0.40, 0.55))
    return contact(point, (0.0, 0.0, 1.0), _yawed((1.0, 0.0, 0.0), _u(rng, -10, 10)), _u(rng, 0.6, 1.0), "point")


def _ground_hand(rng: np.random.Generator, y: float) -> LimbTask:
    point = (_u(rng, 0.2, 0.3), y + _u(rng, -0.04, 0.04), 0.0)
    return contact(point, (0.0, 0.0, 1.0), _yawed((1.0, 0.0, 0.0), _u(rng, -10, 10)), _u(rng, 0.6, 1.0), "point")


def _reach(rng: np.random.Generator, y: float, z: float = 0.10) -> LimbTask:
    d = rng.normal(size=3)
    d *= _u(rng, 0.0, 0.08) / np.linalg.norm(d)
    return reach(np.array([0.22, y, z]) + d)


STRUCTURES: dict[str, tuple[str, Draw]] = {
    "wall_right": ("feet, right hand on a side wall", lambda r: _feet(r) | {"rarm": _side_wall(r, -1.0)}),
    "wall_left": ("feet, left hand on a side wall", lambda r: _feet(r) | {"larm": _side_wall(r, 1.0)}),
    "front_wall": (
        "feet, both hands on a wall ahead",
        lambda r: _feet(r) | {"rarm": _front_wall(r, -0.15), "larm": _front_wall(r, 0.15)},
    ),
    "table_right": (
        "left foot, right hand on a table",
        lambda r: {"lleg": _foot(r, 0.0, 0.073), "rarm": _table(r, -0.12)},
    ),
    "single_right": ("right foot only", lambda r: {"rleg": _foot(r, 0.0, -0.073)}),
    "pick_left": ("feet, left hand reaching near the ground", lambda r: _feet(r) | {"larm": _reach(r, 0.10)}),
    "tripod_right": (
        "feet, right hand on the ground ahead",
        lambda r: _feet(r, -0.15) | {"rarm": _ground_hand(r, -0.15)},
    ),
    # held out: never in the training data
    "foot_wall": (
        "left foot, right hand on a side wall",
        lambda r: {"lleg": _foot(r, 0.0, 0.073), "rarm": _side_wall(r, -1.0)},
    ),
    "table_both": (
        "feet, both hands on a table",
        lambda r: _feet(r, -0.05) | {"rarm": _table(r, -0.15), "larm": _table(r, 0.15)},
    ),
    "wall_pick": (
        "feet, right hand on a side wall, left hand reaching",
        lambda r: _feet(r) | {"rarm": _side_wall(r, -1.0), "larm": _reach(r, 0.15, 0.45)},
    ),
}
HELD_OUT_STRUCTURES: tuple[str, ...] = ("foot_wall", "table_both", "wall_pick")
TRAIN_STRUCTURES: tuple[str, ...] = tuple(s for s in STRUCTURES if s not in HELD_OUT_STRUCTURES)


def sample_structure(name: str, rng: np.random.Generator, max_tries: int = 100) -> Task:
    """A task of structure `name` (module docstring), reproducible under `rng`."""
    if name not in STRUCTURES:
        raise InvalidTaskError(f"unknown structure {name!r}; choose one of {list(STRUCTURES)}")
    text, draw = STRUCTURES[name]
    robot = coman()
    for _ in range(max_tries):
        limbs = {n: FREE for n in ("rleg", "lleg", "rarm", "larm")} | draw(rng)
        task = Task(name, limbs, text, {"structure": name})
        try:
            validate_task(task, robot)
        except InvalidTaskError:
            continue
        return task
    raise MolEnvError(f"structure {name!r}: no reachable task in {max_tries} draws")
