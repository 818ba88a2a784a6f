"""Feasibility of a task before and after a solve: the reach screen (geometry from the robot's limb lengths, no
solve) and the proof by a solve (`prove_feasible`), and the structure key of any task.

* `structure_key(task)`: two letters for the legs (rleg, lleg), two for the arms (rarm, larm): "p" a patch contact
  (a sole), "c" a point contact (a hand), "r" a reach target, "f" free; "pp_ff" is standing, "pp_rf" pick_object.
* `screen_reason(task, robot)` (`reach_screen`): `validate_task`; contacts apart (two soles' half-widths plus
  `MIN_CONTACT_GAP`); and a torso pose, a pelvis on a grid of `SCREEN_GRID`³ points with one of the orientations
  (yaws about the feet's heading, `SCREEN_PITCH_DEG`, `SCREEN_ROLL_DEG`), at which every placed end point is
  within `REACH_MARGIN` of its limb's reach from its root and beyond its shortest folded length
  (`folded_length`), every hip at least `MIN_HIP_HEIGHT` leg reaches above its sole along the sole's normal, and
  the torso's CoM (seen from above) at most `SUPPORT_MARGIN` leg reaches plus a sole's half-width outside the convex
  hull of the contact points (a static posture holds its whole CoM over its supports; the limbs may shift it).
  The reach and fold conditions are necessary for that torso pose; the hip height, the CoM margin and the pose grid
  are heuristics, so the screen may refuse a feasible task and pass one that fails to solve: `prove_feasible`
  measures the second.
* `prove_feasible(tasks, robot, starts)`: solves each task from random starts and keeps those some start solves.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from solvers.errors import InvalidTaskError, MolEnvError
from solvers.robots.model import LIMB_NAMES, RobotModel
from solvers.tasks.task import Task, validate_task

MIN_CONTACT_GAP = 0.03  # [m] between two soles (or hands), beyond the soles' half-widths
REACH_MARGIN = 0.97  # a placed end point at most this share of the limb's reach from its root
MIN_HIP_HEIGHT = 0.25  # [leg reach] a hip at least this far above its sole (along the sole's normal)
SUPPORT_MARGIN = 0.25  # [leg reach] the torso's CoM at most this (plus a sole's half-width) outside the contacts' hull


def structure_key(task: Task) -> str:
    """The structure key of any task (module docstring): e.g. "pp_rf" for pick_object."""

    def letter(name: str) -> str:
        lt = task.limbs[name]
        if lt.mode == "contact":
            return "p" if lt.contact_type == "patch" else "c"
        return lt.mode[0]

    legs, arms = (letter(n) for n in LIMB_NAMES[:2]), (letter(n) for n in LIMB_NAMES[2:])
    return "".join(legs) + "_" + "".join(arms)


def rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """The rotation matrix about the unit `axis` by `angle` [rad] (Rodrigues)."""
    x, y, z = axis
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


def rotation_z(angle: float) -> np.ndarray:
    return rotation(np.array([0.0, 0.0, 1.0]), angle)


# -- the reach screen ------------------------------------------------------------------------------------------
SCREEN_PITCH_DEG = (0.0, 20.0, 40.0, 60.0, 80.0)
SCREEN_ROLL_DEG = (-15.0, 0.0, 15.0)
SCREEN_YAW_DEG = (-25.0, 0.0, 25.0)  # about the feet's mean heading
SCREEN_GRID = 9  # pelvis candidates per axis, in the box every placed limb allows


def folded_length(robot: RobotModel, name: str) -> float:
    """The shortest root-to-end distance of a limb [m]: its middle joint at its largest flexion (|angle| ≤ π), a
    sole folded along the lower segment (`Limb.end_reach`: the screen is the same with and without an ankle)."""
    limb = robot.limbs[name]
    bend = min(max(abs(limb.middle.lower), abs(limb.middle.upper)), math.pi)
    u, low = limb.upper.length, limb.end_reach(False)
    return math.sqrt(max(u * u + low * low + 2.0 * u * low * math.cos(bend), 0.0))


def _pitch_roll() -> list[tuple[float, np.ndarray]]:
    """(|pitch| + |roll| [deg], Ry(pitch) Rx(roll)) of the screen's poses, the upright ones first."""
    poses = sorted(itertools.product(SCREEN_PITCH_DEG, SCREEN_ROLL_DEG), key=lambda p: (abs(p[0]) + abs(p[1]), p))
    return [
        (
            abs(p) + abs(r),
            rotation(np.array([0.0, 1.0, 0.0]), math.radians(p)) @ rotation(np.array([1.0, 0.0, 0.0]), math.radians(r)),
        )
        for p, r in poses
    ]


def _screen_orientations(task: Task) -> Iterator[np.ndarray]:
    """Torso orientations the screen tries, lazily, the upright ones first (most tasks pass there, and the screen
    stops): yaws about the feet's heading, pitches forward, rolls."""
    headings = [lt.frame[0][:2] for n, lt in task.limbs.items() if lt.mode == "contact" and n.endswith("leg")]
    mean = np.sum(headings, axis=0) if headings else np.zeros(2)
    if np.linalg.norm(mean) > 1e-9:
        heading = math.atan2(mean[1], mean[0])
        yaws = [rotation_z(heading + math.radians(d)) for d in sorted(SCREEN_YAW_DEG, key=abs)]
    else:
        yaws = [rotation_z(k * math.pi / 4) for k in range(8)]
    for _, tilt in _PITCH_ROLL:
        for yaw in yaws:
            yield yaw @ tilt


_PITCH_ROLL = _pitch_roll()


def _apart_reason(task: Task, robot: RobotModel) -> str | None:
    names = task.contacts()
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            need = robot.limbs[a].patch_half_width + robot.limbs[b].patch_half_width + MIN_CONTACT_GAP
            if float(np.linalg.norm(task.limbs[a].point - task.limbs[b].point)) < need:
                return f"contacts {a} and {b} closer than {need:.3f} m"
    return None


def screen_reason(task: Task, robot: RobotModel) -> str | None:
    """Why `task` fails the reach screen (module docstring), or None when it passes. Geometry only, no solve."""
    try:
        validate_task(task, robot)
    except InvalidTaskError as e:
        return str(e)
    if (reason := _apart_reason(task, robot)) is not None:
        return reason
    placed = [n for n in LIMB_NAMES if task.limbs[n].mode != "free"]
    targets = np.array([task.limbs[n].point for n in placed])  # (m, 3)
    offsets = np.array([robot.limbs[n].root_offset for n in placed])
    far = np.array([REACH_MARGIN * robot.limbs[n].reach for n in placed])
    near = np.array([folded_length(robot, n) for n in placed])
    feet = [
        (i, task.limbs[n].frame[2], MIN_HIP_HEIGHT * robot.limbs[n].reach)
        for i, n in enumerate(placed)
        if task.limbs[n].mode == "contact" and task.limbs[n].contact_type == "patch"
    ]
    support = np.array([task.limbs[n].point[:2] for n in task.contacts()])
    margin = SUPPORT_MARGIN * min(robot.limbs[n].reach for n in ("rleg", "lleg")) + max(
        robot.limbs[n].patch_half_width for n in LIMB_NAMES
    )
    steps = np.linspace(0.0, 1.0, SCREEN_GRID)
    for rot in _screen_orientations(task):
        centres = targets - offsets @ rot.T  # the pelvis lies in the shell [near, far] around each
        low, high = np.max(centres - far[:, None], axis=0), np.min(centres + far[:, None], axis=0)
        if np.any(low > high):
            continue
        grid = np.stack(np.meshgrid(*[low[k] + steps * (high[k] - low[k]) for k in range(3)]), -1).reshape(-1, 3)
        dist = np.linalg.norm(centres[None, :, :] - grid[:, None, :], axis=2)  # (candidates, m)
        ok = np.all((dist <= far) & (dist >= near), axis=1)
        for i, nz, height in feet:
            roots = grid + offsets[i] @ rot.T
            ok &= (roots - targets[i]) @ nz >= height
        if ok.any():
            com = grid[ok][:, :2] + (rot @ np.asarray(robot.torso.com_offset))[:2]
            if np.any(hull_distance(com, support) <= margin):
                return None
    return (
        f"no torso pose puts every placed end point within {REACH_MARGIN:.0%} of its limb's reach with the torso's "
        "CoM over the contacts"
    )


def _hull(points: np.ndarray) -> np.ndarray:
    """The convex hull of 2D points, counter-clockwise (Andrew's monotone chain); fewer points when degenerate."""
    pts = sorted(map(tuple, np.round(points, 12)))
    if len(pts) <= 2:
        return np.array(pts)

    def half(seq: list[tuple[float, ...]]) -> list[tuple[float, ...]]:
        out: list[tuple[float, ...]] = []
        for p in seq:
            while len(out) >= 2 and (
                (out[-1][0] - out[-2][0]) * (p[1] - out[-2][1]) - (out[-1][1] - out[-2][1]) * (p[0] - out[-2][0]) <= 0
            ):
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def hull_distance(points: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """The distance of each 2D point (n, 2) from the convex hull of `corners` (k, 2) [m]; 0 inside."""
    hull = _hull(corners)
    if len(hull) == 1:
        return np.linalg.norm(points - hull[0], axis=1)
    a, b = hull, np.roll(hull, -1, axis=0)
    if len(hull) == 2:
        a, b = hull[:1], hull[1:]
    ab = b - a  # (e, 2)
    ap = points[:, None, :] - a[None]  # (n, e, 2)
    t = np.clip(np.sum(ap * ab, axis=2) / np.maximum(np.sum(ab * ab, axis=1), 1e-18), 0.0, 1.0)
    dist = np.min(np.linalg.norm(ap - t[..., None] * ab, axis=2), axis=1)
    if len(hull) >= 3:
        inside = np.all(ab[None, :, 0] * ap[..., 1] - ab[None, :, 1] * ap[..., 0] >= 0.0, axis=1)
        dist = np.where(inside, 0.0, dist)
    return dist


def reach_screen(task: Task, robot: RobotModel) -> bool:
    """Whether `task` passes the reach screen (`screen_reason` is None)."""
    return screen_reason(task, robot) is None


# -- feasibility proven by a solve -----------------------------------------------------------------------------
@dataclass(frozen=True)
class FeasibilityReport:
    """What `prove_feasible` solved: per task whether some start succeeded, and the counts per structure."""

    kept: list[Task]
    rejected: list[Task]
    solved: list[bool]
    per_structure: dict[str, dict[str, int]]  # {structure: {"n": tasks, "solved": tasks some start solved}}
    iterations: list[int]  # per task, of its first start

    @property
    def rejection_rate(self) -> float:
        n = len(self.solved)
        return 1.0 - sum(self.solved) / n if n else 0.0

    def to_dict(self) -> dict[str, Any]:
        return {
            "n_tasks": len(self.solved),
            "n_kept": len(self.kept),
            "rejection_rate": self.rejection_rate,
            "per_structure": self.per_structure,
        }


def prove_feasible(
    tasks: Sequence[Task], robot: RobotModel, starts: int = 1, seed: int = 0, variant: str = "III"
) -> FeasibilityReport:
    """Solve each task from up to `starts` random starts (seeds seed, seed + 1, ...; stops at the first success)
    in this process, one built `PostureProblem` per structure; keep the tasks some start solves."""
    from solvers.problem import PostureProblem

    if starts < 1:
        raise MolEnvError(f"starts must be >= 1, got {starts}")
    problems: dict[Any, PostureProblem] = {}
    kept, rejected, solved, iterations = [], [], [], []
    per: dict[str, dict[str, int]] = {}
    for task in tasks:
        problem = problems.get(task.structure)
        if problem is None:
            problem = problems[task.structure] = PostureProblem(robot, task, variant=variant)  # type: ignore[arg-type]
        ok = False
        for k in range(starts):
            sol = problem.solve(task=task, seed=seed + k)
            if k == 0:
                iterations.append(int(sol.iterations))
            if sol.success:
                ok = True
                break
        (kept if ok else rejected).append(task)
        solved.append(ok)
        entry = per.setdefault(structure_key(task), {"n": 0, "solved": 0})
        entry["n"] += 1
        entry["solved"] += int(ok)
    return FeasibilityReport(kept, rejected, solved, dict(sorted(per.items())), iterations)
