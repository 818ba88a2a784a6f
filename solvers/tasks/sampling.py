"""Task families: random tasks around each of the six canonical tasks (pure numpy; no gym, no torch).

    sampler = TaskSampler("stairs_walls")                  # ranges="default" | "wide" | "held_out"
    task = sampler.sample(np.random.default_rng(0))         # reproducible under a seed
    task.extra["family"], task.extra["params"]              # what was drawn

A family keeps the structure of its canonical task (the same limbs in the same modes and contact types), so
one built `PostureProblem` serves all of its tasks. What varies, per family (magnitudes, `Band`s below):

| parameter | applies to | default | held_out | wide |
|---|---|---|---|---|
| contact jitter [m] | every contact point, in its surface plane | 0–0.03 | 0.03–0.05 | 0–0.05 |
| frame yaw [deg] | every contact frame, about its normal | 0–10 | 10–20 | 0–20 |
| surface tilt [deg] | every ground and step contact (random azimuth) | 0–5 | 5–10 | 0–10 |
| μ − 0.8 | every contact | ±(0–0.2) | ±(0.2–0.3) | ±(0–0.3) |
| step height − 0.12 [m] | stairs_walls, the upper foot | ±(0–0.03) | ±(0.03–0.05) | ±(0–0.05) |
| wall distance from the sagittal plane − 0.32 [m] | stairs_walls, both hands | ±(0–0.02) | ±(0.02–0.03) | ±(0–0.03) |
| object offset [m] | pick_object, the reach target (3D ball) | 0–0.05 | 0.05–0.08 | 0–0.08 |

Each magnitude is drawn uniformly in its band, with a random direction or sign (discs and balls are drawn
uniformly in area or volume), so "held_out" draws every parameter outside the default range: the two are
disjoint, and "wide" covers both. The six family names are the canonical task names (`family_names()`).

Feasibility: a sampled task must pass `validate_task` (a necessary reachability condition: pairs of targets
closer than the two limbs' reach plus the distance between their roots) and keep its end effectors apart (two
contact targets at least the two soles' half-widths plus `MIN_CONTACT_GAP` apart: the NLP has no collision
model between limbs, and two soles cannot overlap), else it is drawn again (at most `max_tries` times;
`sample` records the number of tries). The share that variant II then solves from a random
start is measured by `mol-env bench families`, and reported in the README.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from solvers.errors import InvalidTaskError, MolEnvError, TaskStructureError
from solvers.robots.model import LIMB_NAMES, RobotModel, coman
from solvers.tasks.canonical import canonical_task, canonical_task_names
from solvers.tasks.task import LimbTask, Task, contact, reach, validate_task
from solvers.vectors import cross3

RangeSetting = Literal["default", "wide", "held_out"]
RANGE_SETTINGS: tuple[str, ...] = ("default", "wide", "held_out")
NOMINAL_FRICTION = 0.8
NOMINAL_STEP = 0.12  # [m] stairs_walls: height of the upper step
NOMINAL_WALL = 0.32  # [m] stairs_walls: distance of each wall from the sagittal plane
MIN_CONTACT_GAP = 0.03  # [m] between the soles (or hands) of two contacts


@dataclass(frozen=True)
class Band:
    """A magnitude drawn uniformly in [inner, outer] (in its unit); a band with inner > 0 excludes [0, inner)."""

    inner: float
    outer: float

    def draw(self, rng: np.random.Generator, dim: int = 0) -> float | np.ndarray:
        """A signed scalar (dim 0) or a vector of `dim` components uniform in the shell inner ≤ |v| ≤ outer."""
        if dim == 0:
            return float(rng.choice((-1.0, 1.0)) * rng.uniform(self.inner, self.outer))
        direction = rng.normal(size=dim)
        direction /= np.linalg.norm(direction)
        radius = rng.uniform(self.inner**dim, self.outer**dim) ** (1.0 / dim)
        return radius * direction


@dataclass(frozen=True)
class FamilyRanges:
    """The bands of one range setting (see the table in the module docstring). Lengths [m], angles [deg]."""

    jitter: Band
    yaw_deg: Band
    tilt_deg: Band
    friction: Band
    step: Band
    wall: Band
    object_offset: Band

    def to_dict(self) -> dict[str, list[float]]:
        return {k: [v.inner, v.outer] for k, v in self.__dict__.items()}


RANGES: dict[str, FamilyRanges] = {
    "default": FamilyRanges(
        Band(0.0, 0.03),
        Band(0.0, 10.0),
        Band(0.0, 5.0),
        Band(0.0, 0.2),
        Band(0.0, 0.03),
        Band(0.0, 0.02),
        Band(0.0, 0.05),
    ),
    "held_out": FamilyRanges(
        Band(0.03, 0.05),
        Band(10.0, 20.0),
        Band(5.0, 10.0),
        Band(0.2, 0.3),
        Band(0.03, 0.05),
        Band(0.02, 0.03),
        Band(0.05, 0.08),
    ),
    "wide": FamilyRanges(
        Band(0.0, 0.05),
        Band(0.0, 20.0),
        Band(0.0, 10.0),
        Band(0.0, 0.3),
        Band(0.0, 0.05),
        Band(0.0, 0.03),
        Band(0.0, 0.08),
    ),
}


def family_names() -> list[str]:
    """The task families: one per canonical task, with its name."""
    return canonical_task_names()


def _rotate(v: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues' rotation of `v` about the unit `axis` by `angle` [rad]."""
    return v * math.cos(angle) + cross3(axis, v) * math.sin(angle) + axis * float(axis @ v) * (1.0 - math.cos(angle))


class TaskSampler:
    """Random tasks of one family (see the module docstring).

    Args:
        family: one of `family_names()`.
        ranges: "default", "wide" or "held_out".
        robot: the robot the family is placed for (`canonical_task(family, robot)`: the nominal task in the
            robot's dimensions, the step height and wall distance drawn around its own) and whose reach the
            feasibility filter uses (default `coman()`, whose families are unchanged). The bands stay in [m].
        max_tries: draws before `sample` gives up with `MolEnvError`.
    """

    def __init__(
        self, family: str, ranges: RangeSetting = "default", robot: RobotModel | None = None, max_tries: int = 100
    ) -> None:
        if family not in family_names():
            raise InvalidTaskError(f"unknown task family {family!r}; choose one of {family_names()}")
        if ranges not in RANGE_SETTINGS:
            raise MolEnvError(f"ranges must be one of {list(RANGE_SETTINGS)}, got {ranges!r}")
        if max_tries < 1:
            raise MolEnvError(f"max_tries must be >= 1, got {max_tries}")
        self.family, self.ranges = family, ranges
        self.bands = RANGES[ranges]
        self.robot = robot or coman()
        self.max_tries = max_tries
        self.nominal = canonical_task(family, self.robot)  # placed in the robot's dimensions
        self.nominal_step = float(self.nominal.limbs["lleg"].point[2]) if family == "stairs_walls" else None
        self.nominal_wall = abs(float(self.nominal.limbs["larm"].point[1])) if family == "stairs_walls" else None

    @property
    def structure(self) -> tuple[tuple[str, str, str | None], ...]:
        """The task structure every sample shares (that of the canonical task)."""
        return self.nominal.structure

    def sample(self, rng: np.random.Generator) -> Task:
        """A feasible random task of the family; `task.extra` holds the family, ranges, parameters and tries."""
        for tries in range(1, self.max_tries + 1):
            task, params = self._draw(rng)
            try:
                validate_task(task, self.robot)
            except InvalidTaskError:
                continue
            if not self._apart(task):
                continue
            extra = {"family": self.family, "ranges": self.ranges, "params": params, "tries": tries}
            return Task(task.name, task.limbs, task.description, extra)
        raise MolEnvError(
            f"{self.family}: no feasible task in {self.max_tries} draws with ranges "
            f"{self.ranges!r}; the robot cannot reach these targets"
        )

    def episode_task(self, rng: np.random.Generator, task: Any = None) -> Task:
        """`task` when one is given (a `Task` of the family's structure, else `TaskStructureError`; checked by
        `validate_task` for the robot), or a sample."""
        if task is None:
            return self.sample(rng)
        if not isinstance(task, Task) or task.structure != self.structure:
            raise TaskStructureError(
                f"the task must be a Task of the {self.family!r} family's structure {self.structure}"
            )
        validate_task(task, self.robot)
        return task

    def _apart(self, task: Task) -> bool:
        """Whether every two contacts are at least their half-widths plus `MIN_CONTACT_GAP` apart."""
        names = task.contacts()
        for i, a in enumerate(names):
            for b in names[i + 1 :]:
                need = self.robot.limbs[a].patch_half_width + self.robot.limbs[b].patch_half_width + MIN_CONTACT_GAP
                if float(np.linalg.norm(task.limbs[a].point - task.limbs[b].point)) < need:
                    return False
        return True

    def _draw(self, rng: np.random.Generator) -> tuple[Task, dict[str, Any]]:
        b = self.bands
        params: dict[str, Any] = {}
        step = self.nominal_step + float(b.step.draw(rng)) if self.nominal_step is not None else None
        wall = self.nominal_wall + float(b.wall.draw(rng)) if self.nominal_wall is not None else None
        if step is not None:
            params |= {"step_height": step, "wall_distance": wall}
        limbs: dict[str, LimbTask] = {}
        for name in LIMB_NAMES:
            lt = self.nominal.limbs[name]
            if lt.mode == "free":
                limbs[name] = lt
                continue
            point = lt.point.copy()
            if lt.mode == "reach":
                offset = np.asarray(b.object_offset.draw(rng, 3))
                limbs[name] = reach(point + offset)
                params[name] = {"offset": offset.tolist()}
                continue
            nx, _, nz = lt.frame
            if step is not None:  # stairs_walls: the raised foot sits on the step, the hands on the walls
                if point[2] > 0 and nz[2] > 0.5:
                    point[2] = step
                elif abs(nz[1]) > 0.5:
                    point[1] = -nz[1] * wall
            tangent = cross3(nz, nx)
            jitter = np.asarray(b.jitter.draw(rng, 2))
            point = point + jitter[0] * nx + jitter[1] * tangent
            yaw = math.radians(float(b.yaw_deg.draw(rng)))
            nx = _rotate(nx, nz, yaw)
            tilt = 0.0
            if nz[2] > 0.5:  # a ground or step surface tilts about a random horizontal axis through the target
                tilt = math.radians(abs(float(b.tilt_deg.draw(rng))))
                azimuth = rng.uniform(0.0, 2.0 * math.pi)
                axis = np.array([math.cos(azimuth), math.sin(azimuth), 0.0])
                nz, nx = _rotate(nz, axis, tilt), _rotate(nx, axis, tilt)
            mu = NOMINAL_FRICTION + float(b.friction.draw(rng))
            limbs[name] = contact(point, normal=nz, sagittal=nx, friction=mu, contact_type=lt.contact_type)
            params[name] = {
                "jitter": jitter.tolist(),
                "yaw_deg": math.degrees(yaw),
                "tilt_deg": math.degrees(tilt),
                "friction": mu,
            }
        return Task(f"{self.family}~{self.ranges}", limbs, self.nominal.description), params
