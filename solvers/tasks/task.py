"""Posture tasks: per limb `free`, `reach` (a point to reach, no force) or `contact` (a point on a surface).

JSON vocabulary (the same as in the solution file)::

    {"schema": "mol_env.task/1", "name": "standing",
     "limbs": {"rleg": {"mode": "contact", "target": [x, y, z],
                        "surface_frame": [Nx, Ny, Nz], "friction": 0.8, "contact_type": "patch"},
               "lleg": {...}, "rarm": {"mode": "free"}, "larm": {"mode": "free"}}}

The surface frame rows are unit vectors in the world frame: Nz is the surface normal pointing out of the
surface (toward the robot), Nx the sagittal ("toe") direction and Ny = Nz × Nx. Targets are in [m].

Task files (`Task.from_dict`) are strict, because a typo there must not become another task:

* all four limbs (rleg, lleg, rarm, larm) must be given, each with an explicit "mode". The one shorthand is
  explicit too: a top-level "default_mode": "free" makes the limbs left out free;
* numbers must be JSON numbers: "0.8" (a string) or true (a boolean) is refused, never converted;
* "target" is 3 numbers, "surface_frame" 3 rows of 3 numbers, "friction" a number in (0, 10];
* "schema", when given, must be "mol_env.task/1"; "name" and "description", when given, are strings.

A contact without "contact_type" is a "patch" for the legs and a "point" for the arms. Other keys are
ignored. Built in Python, `Task(name, {"rleg": ..., "lleg": ...})` is an explicit API and still makes the
limbs it leaves out free (the canonical tasks and the tests use it); `Task.to_dict()` writes all four limbs,
so its output is always a valid task file.
"""

from __future__ import annotations

import itertools
import math
import numbers
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from solvers import jsonio
from solvers.errors import InvalidTaskError
from solvers.robots.model import LIMB_NAMES, RobotModel
from solvers.vectors import cross3

TASK_SCHEMA = "mol_env.task/1"
Mode = Literal["free", "reach", "contact"]
ContactType = Literal["point", "patch"]
FRAME_TOL = 1e-6
MAX_FRICTION = 10.0  # [-] an upper bound on μ: no physical pair of surfaces has more
MAX_COORDINATE = 1000.0  # [m] every target coordinate lies within ± this of the origin
# contact_type when a task file leaves it out: legs end in soles, arms in hands
DEFAULT_CONTACT_TYPE = {"rleg": "patch", "lleg": "patch", "rarm": "point", "larm": "point"}


@dataclass(frozen=True)
class LimbTask:
    """What one limb must do.

    Attributes:
        mode: "free", "reach" or "contact".
        target: end-effector point P [m] (reach and contact).
        surface_frame: 3x3, rows Nx, Ny, Nz (contact only).
        friction: Coulomb coefficient μ > 0 [-] (contact only).
        contact_type: "point" (force only) or "patch" (force and contact torque, CoP inside the sole).
    """

    mode: Mode = "free"
    target: tuple[float, float, float] | None = None
    surface_frame: tuple[tuple[float, ...], ...] | None = None
    friction: float | None = None
    contact_type: ContactType | None = None

    @property
    def frame(self) -> np.ndarray:
        """Surface frame as a 3x3 array with rows Nx, Ny, Nz."""
        if self.surface_frame is None:
            raise InvalidTaskError(f"a {self.mode!r} limb has no surface frame")
        return np.asarray(self.surface_frame, dtype=float)

    @property
    def point(self) -> np.ndarray:
        if self.target is None:
            raise InvalidTaskError(f"a {self.mode!r} limb has no target")
        return np.asarray(self.target, dtype=float)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"mode": self.mode}
        if self.target is not None:
            out["target"] = list(self.target)
        if self.surface_frame is not None:
            out["surface_frame"] = [list(r) for r in self.surface_frame]
            out["friction"] = self.friction
            out["contact_type"] = self.contact_type
        return out


def contact(
    target: Any,
    normal: Any = (0.0, 0.0, 1.0),
    sagittal: Any = (1.0, 0.0, 0.0),
    friction: float = 0.8,
    contact_type: ContactType = "point",
) -> LimbTask:
    """A contact at `target` [m] on a surface with outward `normal`; `sagittal` is projected onto the surface."""
    nz = np.asarray(normal, dtype=float)
    nz = nz / np.linalg.norm(nz)
    nx = np.asarray(sagittal, dtype=float)
    nx = nx - nz * float(nx @ nz)
    if np.linalg.norm(nx) < 1e-9:
        raise InvalidTaskError("sagittal direction is parallel to the normal")
    nx = nx / np.linalg.norm(nx)
    ny = cross3(nz, nx)
    frame = tuple(tuple(float(v) for v in row) for row in (nx, ny, nz))
    return LimbTask("contact", _vec3(target, "target"), frame, float(friction), contact_type)


def reach(target: Any) -> LimbTask:
    return LimbTask("reach", _vec3(target, "target"))


FREE = LimbTask("free")


@dataclass(frozen=True)
class Task:
    """A whole-body task: one `LimbTask` per limb (missing limbs are free)."""

    name: str
    limbs: dict[str, LimbTask]
    description: str = ""
    extra: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        full = {name: self.limbs.get(name, FREE) for name in LIMB_NAMES}
        unknown = set(self.limbs) - set(LIMB_NAMES)
        if unknown:
            raise InvalidTaskError(
                f"unknown limb(s) {sorted(unknown)}; limbs are {list(LIMB_NAMES)}", limb=sorted(unknown)[0]
            )
        object.__setattr__(self, "limbs", full)
        for name, lt in full.items():
            _check_limb_task(name, lt)
        if not any(lt.mode == "contact" for lt in full.values()):
            raise InvalidTaskError(
                "the task has no contact at all: a static posture needs at least one "
                "limb in 'contact' mode to carry the weight"
            )

    @property
    def structure(self) -> tuple[tuple[str, str, str | None], ...]:
        """What a built problem depends on: (limb, mode, contact_type) per limb."""
        return tuple((n, self.limbs[n].mode, self.limbs[n].contact_type) for n in LIMB_NAMES)

    def contacts(self) -> list[str]:
        return [n for n in LIMB_NAMES if self.limbs[n].mode == "contact"]

    def to_dict(self) -> dict[str, Any]:
        return {
            "schema": TASK_SCHEMA,
            "name": self.name,
            "description": self.description,
            "limbs": {n: lt.to_dict() for n, lt in self.limbs.items()},
            **self.extra,
        }

    @classmethod
    def from_dict(cls, data: Any) -> Task:
        """A task from its JSON object (a task file); strict, see the module docstring."""
        if not isinstance(data, dict) or not isinstance(data.get("limbs"), dict):
            raise InvalidTaskError('a task is a JSON object with a "limbs" object: {"limbs": {"rleg": {...}}}')
        if data.get("schema", TASK_SCHEMA) != TASK_SCHEMA:
            raise InvalidTaskError(
                f'"schema" is {jsonio.short(data["schema"])}, not "{TASK_SCHEMA}": '
                "give a task file (e.g. `mol-env tasks --json standing`)"
            )
        default_mode = data.get("default_mode")
        if default_mode not in (None, "free"):
            raise InvalidTaskError(
                f'"default_mode" may only be "free", got {jsonio.short(default_mode)}; '
                'give the other limbs their own "mode"'
            )
        given = data["limbs"]
        unknown = sorted(str(n) for n in set(given) - set(LIMB_NAMES))
        if unknown:
            raise InvalidTaskError(f"unknown limb(s) {unknown}; limbs are {list(LIMB_NAMES)}", limb=unknown[0])
        limbs = {}
        for name in LIMB_NAMES:
            if name in given:
                limbs[name] = _limb_from_dict(name, given[name])
            elif default_mode is None:
                raise InvalidTaskError(
                    f'limb {name!r} is missing from "limbs": give all four limbs ({", ".join(LIMB_NAMES)}) '
                    'each with a "mode", or set "default_mode": "free"',
                    limb=name,
                )
        texts = {
            k: jsonio.string(data.get(k, default), f'"{k}"', InvalidTaskError)
            for k, default in (("name", "custom"), ("description", ""))
        }
        known = {"schema", "name", "description", "limbs", "default_mode"}
        return cls(
            name=texts["name"],
            limbs=limbs,
            description=texts["description"],
            extra={k: v for k, v in data.items() if k not in known},
        )


def _limb_from_dict(name: str, d: Any) -> LimbTask:
    """One limb of a task file; types and shapes here, values (finite, unit frames, μ range) in
    `_check_limb_task`."""

    def bad(msg: str) -> InvalidTaskError:
        return InvalidTaskError(f"limb {name!r}: {msg}", limb=name)

    if not isinstance(d, dict):
        raise bad(f'expected an object such as {{"mode": "free"}}, got {jsonio.short(d)}')
    if "mode" not in d:
        raise InvalidTaskError(f'limb {name!r} has no "mode": give "mode": "free", "reach" or "contact"', limb=name)
    mode = d["mode"]
    if not isinstance(mode, str) or mode not in ("free", "reach", "contact"):
        raise bad(f"mode {jsonio.short(mode)} is not one of 'free', 'reach', 'contact'")
    if mode == "free":
        return FREE
    if d.get("target") is None:
        raise bad(f'mode {mode!r} needs a target: "target": [x, y, z] in metres')
    x, y, z = jsonio.nested(d["target"], (3,), f"limb {name!r}: target", InvalidTaskError, finite=False)
    target = (x, y, z)
    if mode == "reach":
        return LimbTask("reach", target)
    if d.get("surface_frame") is None:
        raise bad('a contact needs "surface_frame": [Nx, Ny, Nz] (rows, unit vectors, Nz the outward normal)')
    frame = jsonio.nested(d["surface_frame"], (3, 3), f"limb {name!r}: surface_frame", InvalidTaskError, finite=False)
    if d.get("friction") is None:
        raise bad(f'a contact needs "friction": μ, a number in (0, {MAX_FRICTION:g}]')
    friction = jsonio.number(d["friction"], f"limb {name!r}: friction", InvalidTaskError, finite=False)
    contact_type = d.get("contact_type", DEFAULT_CONTACT_TYPE[name])
    return LimbTask("contact", target, tuple(tuple(row) for row in frame), friction, contact_type)


def _vec3(v: Any, what: str) -> tuple[float, float, float]:
    try:
        arr = np.asarray(v, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise InvalidTaskError(f"{what} must be 3 numbers, got {v!r}") from exc
    if arr.shape != (3,):
        raise InvalidTaskError(f"{what} must be 3 numbers, got {v!r}")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


def _check_limb_task(name: str, lt: LimbTask) -> None:
    def bad(msg: str) -> InvalidTaskError:
        return InvalidTaskError(f"limb {name!r}: {msg}", limb=name)

    if lt.mode not in ("free", "reach", "contact"):
        raise bad(f"mode {lt.mode!r} is not one of 'free', 'reach', 'contact'")
    if lt.mode == "free":
        return
    if lt.target is None:
        raise bad(f"mode {lt.mode!r} needs a target [x, y, z] in metres")
    if not np.all(np.isfinite(lt.point)):
        raise bad(f"target {list(lt.target)} has NaN or inf")
    if np.max(np.abs(lt.point)) > MAX_COORDINATE:
        raise bad(
            f"target {[float(f'{x:.6g}') for x in lt.target]} is out of range: every coordinate must "
            f"lie within ±{MAX_COORDINATE:g} m of the origin"
        )
    if lt.mode == "reach":
        return
    if lt.surface_frame is None:
        raise bad('a contact needs "surface_frame": [Nx, Ny, Nz] (rows, unit vectors, Nz the outward normal)')
    try:
        frame = np.asarray(lt.surface_frame, dtype=float)
    except (TypeError, ValueError):
        raise bad("surface_frame must be 3 rows of 3 numbers") from None
    if frame.shape != (3, 3):
        raise bad(f"surface_frame must be 3 rows of 3 numbers, got shape {frame.shape}")
    if not np.all(np.isfinite(frame)):
        raise bad("surface_frame has NaN or inf")
    if np.max(np.abs(frame)) > 1.0 + FRAME_TOL:  # before any norm: 1e308 would overflow
        raise bad(f"surface_frame rows must be unit vectors, an entry is {np.max(np.abs(frame)):.6g}")
    norms = np.linalg.norm(frame, axis=1)
    if np.max(np.abs(norms - 1.0)) > FRAME_TOL:
        raise bad(f"surface_frame rows must be unit vectors, their norms are {np.round(norms, 6).tolist()}")
    gram = frame @ frame.T
    if np.max(np.abs(gram - np.eye(3))) > FRAME_TOL:
        raise bad("surface_frame rows must be mutually orthogonal (Nx·Ny = Nx·Nz = Ny·Nz = 0)")
    if np.linalg.det(frame) < 0:
        raise bad("surface_frame must be right-handed: Nz = Nx × Ny")
    mu = lt.friction
    if isinstance(mu, bool) or not isinstance(mu, numbers.Real) or not (math.isfinite(mu) and 0 < mu <= MAX_FRICTION):
        raise bad(f"friction must be a number in (0, {MAX_FRICTION:g}] (Coulomb's μ), got {jsonio.short(mu)}")
    if lt.contact_type not in ("point", "patch"):
        raise bad(f"contact_type must be 'point' or 'patch', got {jsonio.short(lt.contact_type)}")


def validate_task(task: Task, robot: RobotModel) -> None:
    """Checks that need the robot; raise `InvalidTaskError` before any solve.

    * a patch contact needs a foot (a sole); hands are points;
    * reachability: every pair of constrained end points must be closer than the two limbs' reaches plus
      the distance between their roots on the torso — a necessary condition for any posture.
    """
    for name, lt in task.limbs.items():
        if lt.mode == "contact" and lt.contact_type == "patch" and robot.limbs[name].patch_half_width <= 0:
            raise InvalidTaskError(
                f"limb {name!r}: a patch contact needs a sole (patch_half_width > 0); "
                "use contact_type 'point' for hands",
                limb=name,
            )
    placed = [n for n in LIMB_NAMES if task.limbs[n].mode != "free"]
    for a, b in itertools.combinations(placed, 2):
        la, lb = robot.limbs[a], robot.limbs[b]
        gap = float(np.linalg.norm(task.limbs[a].point - task.limbs[b].point))
        span = la.reach + lb.reach + float(np.linalg.norm(np.subtract(la.root_offset, lb.root_offset)))
        if gap > span:
            raise InvalidTaskError(
                f"limbs {a!r} and {b!r}: targets are {gap:.3f} m apart but the robot spans at most "
                f"{span:.3f} m between them; move the targets closer",
                limb=b,
            )
