"""`Solution`: the result of a posture solve, in SI units in the world frame, with a JSON round-trip.

A reader can check static equilibrium from the JSON alone: gravity, every mass and CoM, every contact
point, force and contact torque, and every joint torque (parent on child) are in it.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from solvers.atomic import write_text_atomic
from solvers.errors import InvalidSolutionError, NoSolutionFound
from solvers.robot import LIMB_NAMES

SOLUTION_SCHEMA = "mol_env.solution/1"


@dataclass
class LimbSolution:
    """One limb of a posture. Positions [m], forces [N], torques [N·m].

    Attributes:
        joints: 3x3, rows root, middle, end positions.
        segments: [{"length", "mass", "com"}] for the upper and lower segment.
        force, contact_torque: exerted by the environment on the robot at the end point (zeros off contact).
        joint_torques: 2x3, Cartesian torque the parent body exerts on the child at the root / middle joint.
        middle_axis: y1, the knee/elbow axis (variant I/III), else None.
        joint_angles: {"root_pitch", "root_roll", "root_yaw", "middle"} [rad] when middle_axis exists.
        cop_half_width: the CoP stays within ±this along Nx and Ny [m] (patches).
        torsion_limit: |contact_torque·Nz| <= torsion_limit · fn [m] (patches).
    """

    mode: str
    joints: np.ndarray
    segments: list[dict[str, Any]]
    force: np.ndarray
    contact_torque: np.ndarray
    joint_torques: np.ndarray
    target: np.ndarray | None = None
    surface_frame: np.ndarray | None = None
    friction: float | None = None
    contact_type: str | None = None
    patch_half_width: float = 0.0
    cop_half_width: float = 0.0
    torsion_limit: float = 0.0
    middle_axis: np.ndarray | None = None
    joint_angles: dict[str, float] | None = None
    range_violations: dict[str, float] = field(default_factory=dict)

    @property
    def directions(self) -> tuple[np.ndarray, np.ndarray]:
        """Unit segment vectors x1, x2."""
        d1 = self.joints[1] - self.joints[0]
        d2 = self.joints[2] - self.joints[1]
        return d1 / np.linalg.norm(d1), d2 / np.linalg.norm(d2)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "mode": self.mode, "joints": self.joints.tolist(),
            "segments": [{"length": s["length"], "mass": s["mass"], "com": list(map(float, s["com"]))}
                         for s in self.segments],
            "force": self.force.tolist(), "contact_torque": self.contact_torque.tolist(),
            "joint_torques": self.joint_torques.tolist(),
            "target": None if self.target is None else self.target.tolist(),
            "surface_frame": None if self.surface_frame is None else self.surface_frame.tolist(),
            "friction": self.friction, "contact_type": self.contact_type,
            "patch_half_width": self.patch_half_width, "cop_half_width": self.cop_half_width,
            "torsion_limit": self.torsion_limit,
        }
        if self.middle_axis is not None:
            out["middle_axis"] = self.middle_axis.tolist()
            out["joint_angles"] = self.joint_angles
            out["range_violations"] = self.range_violations
        return out

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> LimbSolution:
        def arr(key: str, shape: tuple[int, ...]) -> np.ndarray | None:
            return None if d.get(key) is None else _array(d[key], shape, key)

        return cls(
            mode=d["mode"], joints=arr("joints", (3, 3)),
            segments=[{"length": _number(s["length"], "length"), "mass": _number(s["mass"], "mass"),
                       "com": _array(s["com"], (3,), "segment com")} for s in _two(d["segments"])],
            force=arr("force", (3,)), contact_torque=arr("contact_torque", (3,)),
            joint_torques=arr("joint_torques", (2, 3)), target=arr("target", (3,)),
            surface_frame=arr("surface_frame", (3, 3)),
            friction=None if d.get("friction") is None else _number(d["friction"], "friction"),
            contact_type=d.get("contact_type"), patch_half_width=float(d.get("patch_half_width", 0.0)),
            cop_half_width=float(d.get("cop_half_width", 0.0)), torsion_limit=float(d.get("torsion_limit", 0.0)),
            middle_axis=arr("middle_axis", (3,)),
            joint_angles=d.get("joint_angles"), range_violations=dict(d.get("range_violations") or {}))


@dataclass
class Solution:
    """Result of `PostureProblem.solve`. A failed solve is a status (`success=False`), not an exception.

    Attributes:
        status: IPOPT's return status (e.g. "Solve_Succeeded"), or the stage that failed for variant III.
        success: converged and every constraint holds within `residual_tol`.
        objective: final value of the normalised objective (eq. 8).
        iterations, solve_time_s: summed over stages; time is wall time inside the solver calls [s].
        max_residual: largest constraint violation, normalised units.
        residuals: largest violation per constraint group (e.g. "static.moment").
        stages: per-stage status, iterations and time (two entries for variant III).
        x: the normalised decision vector (for warm starts), None when loaded from JSON without "warm_start".
        start: how the solve started: "random", "cold" (a given point), "warm" (with multipliers) or
            "warm_fallback" (the warm solve failed, the cold one ran); see `solvers.problem`.
        lam_g, lam_x: IPOPT's multipliers of the constraints and of the variable bounds (normalised), for a
            warm start; None when loaded from JSON without "warm_start".
        nlp_layout: {"variables": ..., "constraints": ...} block names → [start, stop] of the final stage's NLP;
            `x` and the multipliers are used for a warm start only by a stage with the same layout.
    """

    status: str
    success: bool
    objective: float
    iterations: int
    solve_time_s: float
    variant: str
    friction_model: str
    weights: dict[str, Any]
    robot: str
    task: str
    gravity: np.ndarray
    base: np.ndarray
    torso_frame: np.ndarray
    torso_mass: float
    torso_com: np.ndarray
    limbs: dict[str, LimbSolution]
    max_residual: float = 0.0
    residuals: dict[str, float] = field(default_factory=dict)
    stages: list[dict[str, Any]] = field(default_factory=list)
    x: np.ndarray | None = None
    start: str = "random"
    lam_g: np.ndarray | None = None
    lam_x: np.ndarray | None = None
    nlp_layout: dict[str, dict[str, list[int]]] | None = None

    @property
    def total_mass(self) -> float:
        return self.torso_mass + sum(s["mass"] for limb in self.limbs.values() for s in limb.segments)

    @property
    def com(self) -> np.ndarray:
        acc = self.torso_mass * self.torso_com
        for limb in self.limbs.values():
            for s in limb.segments:
                acc = acc + s["mass"] * np.asarray(s["com"])
        return acc / self.total_mass

    def net_wrench(self) -> tuple[np.ndarray, np.ndarray]:
        """Net external force [N] and moment about the world origin [N·m] on the robot: gravity plus every
        contact force and torque. Both are zero for a static equilibrium."""
        weight = self.total_mass * self.gravity
        force = weight + sum((limb.force for limb in self.limbs.values()), np.zeros(3))
        moment = np.cross(self.com, weight)
        for limb in self.limbs.values():
            moment = moment + np.cross(limb.joints[2], limb.force) + limb.contact_torque
        return force, moment

    def raise_if_failed(self) -> Solution:
        if not self.success:
            raise NoSolutionFound(f"posture solve failed: {self.status} (max residual {self.max_residual:.2e})",
                                  self)
        return self

    # -- JSON ---------------------------------------------------------------------------------------
    def to_dict(self, warm_start: bool = False) -> dict[str, Any]:
        """The JSON object; with `warm_start`, also "warm_start": x, lam_g, lam_x and the NLP layout."""
        out = {
            "schema": SOLUTION_SCHEMA, "status": self.status, "success": bool(self.success),
            "objective": float(self.objective), "iterations": int(self.iterations),
            "solve_time_s": float(self.solve_time_s), "variant": self.variant,
            "friction_model": self.friction_model, "weights": self.weights, "robot": self.robot,
            "task": self.task, "gravity": self.gravity.tolist(), "total_mass": float(self.total_mass),
            "com": self.com.tolist(), "base": self.base.tolist(), "torso_frame": self.torso_frame.tolist(),
            "torso": {"mass": float(self.torso_mass), "com": self.torso_com.tolist()},
            "limbs": {n: limb.to_dict() for n, limb in self.limbs.items()},
            "max_residual": float(self.max_residual), "residuals": self.residuals, "stages": self.stages,
            "start": self.start,
        }
        if warm_start and self.x is not None and self.lam_g is not None and self.lam_x is not None:
            out["warm_start"] = {"x": self.x.tolist(), "lam_g": self.lam_g.tolist(), "lam_x": self.lam_x.tolist(),
                                 "layout": self.nlp_layout}
        return out

    def to_json(self, path: str | os.PathLike[str] | None = None, indent: int = 2, warm_start: bool = False) -> str:
        """The JSON text; also written atomically to `path` when given. `warm_start` adds the decision vector
        and IPOPT's multipliers, so that the file can warm-start a later solve."""
        text = json.dumps(self.to_dict(warm_start=warm_start), indent=indent, default=_json_default)
        if path is not None:
            write_text_atomic(Path(path), text)
        return text

    @classmethod
    def from_dict(cls, data: Any) -> Solution:
        if not isinstance(data, dict):
            raise InvalidSolutionError("a solution is a JSON object")
        if data.get("schema") != SOLUTION_SCHEMA:
            raise InvalidSolutionError(f"schema {data.get('schema')!r} is not {SOLUTION_SCHEMA!r}")
        try:
            limbs = {n: LimbSolution.from_dict(data["limbs"][n]) for n in LIMB_NAMES}
            return cls(
                status=str(data["status"]), success=bool(data["success"]), objective=float(data["objective"]),
                iterations=int(data["iterations"]), solve_time_s=float(data["solve_time_s"]),
                variant=str(data["variant"]), friction_model=str(data["friction_model"]),
                weights=dict(data["weights"]), robot=str(data["robot"]), task=str(data["task"]),
                gravity=_array(data["gravity"], (3,), "gravity"), base=_array(data["base"], (3,), "base"),
                torso_frame=_array(data["torso_frame"], (3, 3), "torso_frame"),
                torso_mass=_number(data["torso"]["mass"], "torso mass"),
                torso_com=_array(data["torso"]["com"], (3,), "torso com"),
                limbs=limbs, max_residual=float(data.get("max_residual", 0.0)),
                residuals=dict(data.get("residuals", {})), stages=list(data.get("stages", [])),
                start=str(data.get("start", "unknown")), **_warm_start_from_dict(data.get("warm_start")))
        except InvalidSolutionError:
            raise
        except (KeyError, TypeError, ValueError) as exc:
            raise InvalidSolutionError(f"solution JSON is missing or mistypes a field: {exc!r}") from exc

    @classmethod
    def from_json(cls, text_or_path: str | os.PathLike[str]) -> Solution:
        """Parse JSON text, or read a file when given a path."""
        text = str(text_or_path)
        if isinstance(text_or_path, os.PathLike) or not text.lstrip().startswith("{"):
            try:
                text = Path(text_or_path).read_text()
            except OSError as exc:
                raise InvalidSolutionError(f"cannot read solution file {text_or_path}: {exc}") from exc
        try:
            return cls.from_dict(json.loads(text))
        except json.JSONDecodeError as exc:
            raise InvalidSolutionError(f"solution is not valid JSON: {exc}") from exc


def _array(value: Any, shape: tuple[int, ...], what: str) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidSolutionError(f"{what!r} must be numbers of shape {shape}, got {value!r}") from None
    if a.shape != shape or not np.all(np.isfinite(a)):
        raise InvalidSolutionError(f"{what!r} must be finite numbers of shape {shape}, got shape {a.shape}")
    return a


def _number(value: Any, what: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InvalidSolutionError(f"{what!r} must be a number, got {value!r}") from None
    if not np.isfinite(x):
        raise InvalidSolutionError(f"{what!r} must be finite, got {value!r}")
    return x


def _two(segments: Any) -> list[dict[str, Any]]:
    if not isinstance(segments, list) or len(segments) != 2 or not all(isinstance(s, dict) for s in segments):
        raise InvalidSolutionError("'segments' must be a list of two objects (upper, lower)")
    return segments


def _warm_start_from_dict(block: Any) -> dict[str, Any]:
    """x, lam_g, lam_x and nlp_layout from a solution file's optional "warm_start" object."""
    if block is None:
        return {}
    if not isinstance(block, dict):
        raise InvalidSolutionError("'warm_start' must be an object with x, lam_g, lam_x and layout")
    layout = block.get("layout")
    try:
        sizes = {k: max((int(v[1]) for v in layout[k].values()), default=0) for k in ("variables", "constraints")}
    except (KeyError, TypeError, ValueError, IndexError, AttributeError):
        raise InvalidSolutionError("'warm_start.layout' must map 'variables' and 'constraints' to blocks") from None
    out: dict[str, Any] = {"nlp_layout": layout}
    for key, n in (("x", sizes["variables"]), ("lam_x", sizes["variables"]), ("lam_g", sizes["constraints"])):
        out[key] = _array(block.get(key), (n,), f"warm_start.{key}")
    return out


def _json_default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"{type(o).__name__} is not JSON serialisable")
