"""`Solution`: the result of a posture solve, in SI units in the world frame, with a JSON round-trip.

A reader can check static equilibrium from the JSON alone: gravity, every mass and CoM, every contact
point, force and contact torque, and every joint torque (parent on child) are in it.

`Solution.from_dict` / `from_json` is the one structural check of a solution file, shared by
`mol-env plot` and `mol-env verify` (which then checks the posture against the robot,
`eval.verify.angles.check_solution`). It refuses, with an `InvalidSolutionError` naming the field: a missing
limb or field, a string or boolean where a number belongs, an array of the wrong shape, a number that is not
finite or exceeds `MAX_ABS` in magnitude, a mass <= 0, zero gravity, an unknown mode, and a contact or reach
limb without its target (and a contact without surface_frame and friction).
"""

from __future__ import annotations

import json
import math
import os
import threading
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from solvers import jsonio
from solvers.atomic import write_text_atomic
from solvers.errors import InvalidSolutionError, NoSolutionFound
from solvers.robots.model import LIMB_NAMES
from solvers.vectors import cross3

SOLUTION_SCHEMA = "mol_env.solution/1"
MODELS = ("vector", "joint")  # the formulations that write solutions
MAX_ABS = 1e6  # largest magnitude of any number in a solution file ([m], [N], [N·m], [kg], [s], …)


_LAZY_LOCK = threading.Lock()  # the first read of any solution's LazyLimbs (a build takes ~0.5 ms)


class LazyLimbs(Mapping[str, "LimbSolution"]):
    """A solution's limbs, assembled on first use: `PostureProblem.solve` returns before it works out the joint
    positions, torques and angles of every limb (0.5-0.6 ms a solution), which a caller that reads only `x`, the
    objective and the status never needs. Read like the dict it stands for (`sol.limbs["rleg"]`, `.items()`);
    it is built once, on the first read; `copy()`, `|`, a copy or a pickle of it is a plain dict."""

    __slots__ = ("_build", "_limbs")

    def __init__(self, build: Callable[[], dict[str, LimbSolution]]) -> None:
        self._build: Callable[[], dict[str, LimbSolution]] | None = build
        self._limbs: dict[str, LimbSolution] | None = None

    def _data(self) -> dict[str, LimbSolution]:
        limbs = self._limbs
        if limbs is None:
            with _LAZY_LOCK:  # two threads reading at once: one builds, the other reads what it built
                limbs = self._limbs
                if limbs is None:
                    assert self._build is not None
                    limbs = self._build()
                    self._limbs, self._build = limbs, None
        return limbs

    @property
    def assembled(self) -> bool:
        """Whether the limbs have been worked out (read at least once)."""
        return self._limbs is not None

    def __getitem__(self, name: str) -> LimbSolution:
        return self._data()[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._data())

    def __len__(self) -> int:
        return len(self._data())

    def __repr__(self) -> str:
        return repr(self._data())

    def copy(self) -> dict[str, LimbSolution]:
        return dict(self._data())

    def __or__(self, other: Mapping[str, LimbSolution]) -> dict[str, LimbSolution]:
        return self._data() | dict(other)

    def __ror__(self, other: Mapping[str, LimbSolution]) -> dict[str, LimbSolution]:
        return dict(other) | self._data()

    def __reduce__(self) -> tuple[type[dict[str, LimbSolution]], tuple[dict[str, LimbSolution]]]:
        return dict, (self._data(),)


@dataclass
class LimbSolution:
    """One limb of a posture. Positions [m], forces [N], torques [N·m].

    Attributes:
        joints: 3x3, rows root, middle, end positions.
        segments: [{"length", "mass", "com"}] for the upper and lower segment.
        force, contact_torque: exerted by the environment on the robot at the end point (zeros off contact).
        joint_torques: 2x3, Cartesian torque the parent body exerts on the child at the root / middle joint.
        middle_axis: y1, the knee/elbow axis (variant I/III), else None.
        joint_angles: {"root_pitch", "root_roll", "root_yaw", "middle"} [rad] when middle_axis exists (the root's
            in the limb's `root_order`).
        cop_half_width: the CoP stays within ±this along Nx and Ny [m] (patches), unless `cop_polygon` is set.
        cop_polygon: (k, 2) vertices [m], counter-clockwise in (Nx, Ny) around the contact point, of the foot's
            support polygon that holds the CoP instead (a foot with `Limb.sole_polygon`, joint-limited stage).
        torsion_limit: |contact_torque·Nz| <= torsion_limit · fn [m] (patches).
        ankle: the lower segment's end [m] when it is not the end point: a foot with an ankle height
            (`Limb.sole_height`), whose end point (`joints[2]`, where the force acts) is its sole; else None.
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
    ankle: np.ndarray | None = None
    cop_polygon: np.ndarray | None = None

    @property
    def lower_end(self) -> np.ndarray:
        """The lower segment's end [m]: the ankle where the limb has one, else the end point."""
        return self.joints[2] if self.ankle is None else self.ankle

    @property
    def directions(self) -> tuple[np.ndarray, np.ndarray]:
        """Unit segment vectors x1, x2."""
        d1 = self.joints[1] - self.joints[0]
        d2 = self.lower_end - self.joints[1]
        return d1 / np.linalg.norm(d1), d2 / np.linalg.norm(d2)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "mode": self.mode,
            "joints": self.joints.tolist(),
            "segments": [
                {"length": s["length"], "mass": s["mass"], "com": list(map(float, s["com"]))} for s in self.segments
            ],
            "force": self.force.tolist(),
            "contact_torque": self.contact_torque.tolist(),
            "joint_torques": self.joint_torques.tolist(),
            "target": None if self.target is None else self.target.tolist(),
            "surface_frame": None if self.surface_frame is None else self.surface_frame.tolist(),
            "friction": self.friction,
            "contact_type": self.contact_type,
            "patch_half_width": self.patch_half_width,
            "cop_half_width": self.cop_half_width,
            "torsion_limit": self.torsion_limit,
        }
        if self.ankle is not None:
            out["ankle"] = self.ankle.tolist()
        if self.cop_polygon is not None:
            out["cop_polygon"] = self.cop_polygon.tolist()
        if self.middle_axis is not None:
            out["middle_axis"] = self.middle_axis.tolist()
            out["joint_angles"] = self.joint_angles
            out["range_violations"] = self.range_violations
        return out

    @classmethod
    def from_dict(cls, d: Any, name: str = "limb") -> LimbSolution:
        """One limb of a solution file (`name` is used in messages); see the module docstring."""
        where = f"limbs.{name}"
        if not isinstance(d, dict):
            raise InvalidSolutionError(f"{where} must be an object, got {jsonio.short(d)}")

        def need(key: str) -> Any:
            if d.get(key) is None:
                raise InvalidSolutionError(f"{where}.{key} is missing; a solution file has it for every limb")
            return d[key]

        def arr(key: str, shape: tuple[int, ...], required: bool = True) -> np.ndarray | None:
            if not required and d.get(key) is None:
                return None
            return _array(need(key), shape, f"{where}.{key}")

        def num(key: str, default: float | None = None) -> float | None:
            if d.get(key) is None:
                return default
            return _number(d[key], f"{where}.{key}")

        mode = need("mode")
        if mode not in ("free", "reach", "contact"):
            raise InvalidSolutionError(f"{where}.mode {jsonio.short(mode)} is not one of 'free', 'reach', 'contact'")
        contact_type = d.get("contact_type")
        if contact_type not in (None, "point", "patch"):
            raise InvalidSolutionError(f"{where}.contact_type {jsonio.short(contact_type)} is not 'point' or 'patch'")
        segments = _two(need("segments"), f"{where}.segments")
        out = cls(
            mode=mode,
            joints=arr("joints", (3, 3)),
            segments=[
                {
                    "length": _number(s.get("length"), f"{where}.segments[{k}].length"),
                    "mass": _positive(s.get("mass"), f"{where}.segments[{k}].mass"),
                    "com": _array(s.get("com"), (3,), f"{where}.segments[{k}].com"),
                }
                for k, s in enumerate(segments)
            ],
            force=arr("force", (3,)),
            contact_torque=arr("contact_torque", (3,)),
            joint_torques=arr("joint_torques", (2, 3)),
            target=arr("target", (3,), required=mode != "free"),
            surface_frame=arr("surface_frame", (3, 3), required=mode == "contact"),
            friction=num("friction"),
            contact_type=contact_type,
            patch_half_width=num("patch_half_width", 0.0),
            cop_half_width=num("cop_half_width", 0.0),
            torsion_limit=num("torsion_limit", 0.0),
            middle_axis=arr("middle_axis", (3,), required=False),
            joint_angles=_numbers(d.get("joint_angles"), f"{where}.joint_angles", optional=True),
            range_violations=_numbers(d.get("range_violations"), f"{where}.range_violations", optional=True) or {},
            ankle=arr("ankle", (3,), required=False),
            cop_polygon=_polygon(d.get("cop_polygon"), f"{where}.cop_polygon"),
        )
        if mode == "contact" and (out.friction is None or out.friction <= 0):
            raise InvalidSolutionError(
                f"{where}.friction must be a number > 0 for a contact limb, got {jsonio.short(d.get('friction'))}"
            )
        return out


@dataclass
class Solution:
    """Result of `PostureProblem.solve`. A failed solve is a status (`success=False`), not an exception.

    Attributes:
        status: IPOPT's return status (e.g. "Solve_Succeeded"), or the stage that failed for variant III.
        success: converged and every constraint holds within `residual_tol`.
        objective: final value of the normalised objective (eq. 8).
        iterations, solve_time_s: summed over stages; time is wall time inside the solver calls [s].
        limbs: limb name → `LimbSolution` (joints [m], forces [N], torques [N·m], joint angles [rad]); from a
            solve a `LazyLimbs`, worked out on its first read (0.5-0.6 ms), a dict from a file.
        max_residual: largest constraint violation, normalised units.
        residuals: largest violation per constraint group (e.g. "static.moment").
        stages: per-stage status, iterations and time (two entries for variant III).
        x: the normalised decision vector (for warm starts), None when loaded from JSON without "warm_start".
        start: how the solve started: "random", "cold" (a given point), "warm" (with multipliers),
            "warm_fallback" (the warm solve failed, the cold one ran; see `solvers.problem`) or
            "random_fallback" (a predicted start failed, a random one ran; see `solvers.starts`).
        lam_g, lam_x: IPOPT's multipliers of the constraints and of the variable bounds (normalised), for a
            warm start; None when loaded from JSON without "warm_start".
        nlp_layout: {"variables": ..., "constraints": ...} block names → [start, stop] of the final stage's NLP;
            `x` and the multipliers are used for a warm start only by a stage with the same layout.
        model: the formulation that solved it, one of `MODELS` ("vector", or "joint" for the joint-space
            baseline); a file without the field is "vector".
        guess: for a solve from predicted starts (`solvers.starts`): source, candidates, the one selected,
            their merits, predict_time_s [s], whether it fell back on a random start ("attempt": what the failed
            start cost), and "total" (iterations, solve_time_s, ipopt_time_s [s] over every solve it ran);
            None otherwise. With a fallback, `start` is "random_fallback".
        timings: wall times [s] in this process of the steps of the `solve` call that made it: "plan_s" (the
            task check and the starts; for predicted starts also "predict_s", the provider, and "select_s", the
            merits and the default start) and "stages_s" (every IPOPT run, with the Python around it); the rest
            of the call's wall time is the assembly of this `Solution`. None when loaded from a file without them.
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
    limbs: Mapping[str, LimbSolution]  # a `LazyLimbs` from a solve (a dict from a file)
    max_residual: float = 0.0
    residuals: dict[str, float] = field(default_factory=dict)
    stages: list[dict[str, Any]] = field(default_factory=list)
    x: np.ndarray | None = None
    start: str = "random"
    lam_g: np.ndarray | None = None
    lam_x: np.ndarray | None = None
    nlp_layout: dict[str, dict[str, list[int]]] | None = None
    model: str = "vector"
    guess: dict[str, Any] | None = None
    timings: dict[str, float] | None = None

    @property
    def ipopt_time_s(self) -> float:
        """IPOPT's time [s] of every solve behind this solution: its stages, plus for predicted starts the failed
        attempts (`guess["total"]`). Each stage's is the compiled solver call's wall time (IPOPT and CasADi's C++
        layer, no Python; about 1 % above IPOPT's own `t_wall_total`, docs/speed.md); NaN for a stage without it."""
        if self.guess is not None and self.guess.get("total", {}).get("ipopt_time_s") is not None:
            return float(self.guess["total"]["ipopt_time_s"])
        return float(sum(st.get("ipopt_time_s", math.nan) for st in self.stages))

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
        moment = cross3(self.com, weight)
        for limb in self.limbs.values():
            moment = moment + cross3(limb.joints[2], limb.force) + limb.contact_torque
        return force, moment

    def raise_if_failed(self) -> Solution:
        if not self.success:
            raise NoSolutionFound(f"posture solve failed: {self.status} (max residual {self.max_residual:.2e})", self)
        return self

    # -- JSON ---------------------------------------------------------------------------------------
    def to_dict(self, warm_start: bool = False) -> dict[str, Any]:
        """The JSON object; with `warm_start`, also "warm_start": x, lam_g, lam_x and the NLP layout."""
        out = {
            "schema": SOLUTION_SCHEMA,
            "status": self.status,
            "success": bool(self.success),
            "objective": float(self.objective),
            "iterations": int(self.iterations),
            "solve_time_s": float(self.solve_time_s),
            "model": self.model,
            "variant": self.variant,
            "friction_model": self.friction_model,
            "weights": self.weights,
            "robot": self.robot,
            "task": self.task,
            "gravity": self.gravity.tolist(),
            "total_mass": float(self.total_mass),
            "com": self.com.tolist(),
            "base": self.base.tolist(),
            "torso_frame": self.torso_frame.tolist(),
            "torso": {"mass": float(self.torso_mass), "com": self.torso_com.tolist()},
            "limbs": {n: limb.to_dict() for n, limb in self.limbs.items()},
            "max_residual": float(self.max_residual),
            "residuals": self.residuals,
            "stages": self.stages,
            "start": self.start,
        }
        if self.guess is not None:
            out["guess"] = self.guess
        if self.timings is not None:
            out["timings"] = self.timings
        if warm_start and self.x is not None and self.lam_g is not None and self.lam_x is not None:
            out["warm_start"] = {
                "x": self.x.tolist(),
                "lam_g": self.lam_g.tolist(),
                "lam_x": self.lam_x.tolist(),
                "layout": self.nlp_layout,
            }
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
        """A solution from its JSON object (a solution file); strict, see the module docstring."""
        if not isinstance(data, dict):
            raise InvalidSolutionError(f"a solution is a JSON object, got {jsonio.short(data)}")
        if data.get("schema") != SOLUTION_SCHEMA:
            raise InvalidSolutionError(
                f"schema {jsonio.short(data.get('schema'))} is not {SOLUTION_SCHEMA!r}: "
                "give a solution file written by `mol-env solve --json`"
            )

        def need(key: str) -> Any:
            if key not in data:
                raise InvalidSolutionError(f"field {key!r} is missing; a solution file has it at the top level")
            return data[key]

        def text(key: str) -> str:
            return jsonio.string(need(key), key, InvalidSolutionError)

        limbs_data = need("limbs")
        if not isinstance(limbs_data, dict):
            raise InvalidSolutionError(
                f"'limbs' must be an object with {list(LIMB_NAMES)}, got {jsonio.short(limbs_data)}"
            )
        for n in LIMB_NAMES:
            if n not in limbs_data:
                raise InvalidSolutionError(
                    f"limb {n!r} is missing from 'limbs': a solution has all four limbs ({', '.join(LIMB_NAMES)})"
                )
        unknown = sorted(str(n) for n in set(limbs_data) - set(LIMB_NAMES))
        if unknown:
            raise InvalidSolutionError(f"unknown limb(s) {unknown} in 'limbs'; limbs are {list(LIMB_NAMES)}")
        limbs = {n: LimbSolution.from_dict(limbs_data[n], n) for n in LIMB_NAMES}
        success = need("success")
        if not isinstance(success, bool):
            raise InvalidSolutionError(f"'success' must be true or false, got {jsonio.short(success)}")
        torso = need("torso")
        if not isinstance(torso, dict):
            raise InvalidSolutionError(f'\'torso\' must be an object {{"mass", "com"}}, got {jsonio.short(torso)}')
        gravity = _array(need("gravity"), (3,), "gravity")
        if not np.any(gravity):
            raise InvalidSolutionError("'gravity' is zero; a solution file has gravity [0, 0, -9.81] [m/s²]")
        iterations = jsonio.integer(need("iterations"), "iterations", InvalidSolutionError)
        if iterations < 0:
            raise InvalidSolutionError(f"'iterations' must be >= 0, got {iterations}")
        if need("variant") not in VARIANTS:
            found = jsonio.short(data["variant"])
            raise InvalidSolutionError(f"'variant' must be one of {list(VARIANTS)}, got {found}")
        return cls(
            status=text("status"),
            success=success,
            objective=_number(need("objective"), "objective", math.inf),
            iterations=iterations,
            solve_time_s=_number(need("solve_time_s"), "solve_time_s", math.inf),
            variant=text("variant"),
            friction_model=text("friction_model"),
            weights=_weights(need("weights")),
            robot=text("robot"),
            task=text("task"),
            gravity=gravity,
            base=_array(need("base"), (3,), "base"),
            torso_frame=_frame(need("torso_frame"), "torso_frame"),
            torso_mass=_positive(torso.get("mass"), "torso.mass"),
            torso_com=_array(torso.get("com"), (3,), "torso.com"),
            limbs=limbs,
            max_residual=_number(data.get("max_residual", 0.0), "max_residual", math.inf),
            residuals=_numbers(data.get("residuals", {}), "residuals", max_abs=math.inf),
            stages=_objects(data.get("stages", []), "stages"),
            start=jsonio.string(data.get("start", "unknown"), "start", InvalidSolutionError),
            model=_model(data.get("model", "vector")),
            guess=_object(data["guess"], "guess") if data.get("guess") is not None else None,
            timings=_numbers(data["timings"], "timings", max_abs=math.inf) if data.get("timings") is not None else None,
            **_warm_start_from_dict(data.get("warm_start")),
        )

    @classmethod
    def from_json(cls, text_or_path: str | os.PathLike[str]) -> Solution:
        """Parse JSON text, or read a file when given a path."""
        text = str(text_or_path)
        if isinstance(text_or_path, os.PathLike) or not text.lstrip().startswith("{"):
            return cls.from_dict(jsonio.read_json(text_or_path, "solution file", InvalidSolutionError))
        return cls.from_dict(jsonio.parse_json(text, "solution", InvalidSolutionError))


def _array(value: Any, shape: tuple[int, ...], what: str) -> np.ndarray:
    if value is None:
        raise InvalidSolutionError(f"{what} is missing; give {jsonio.shape_text(shape)}")
    return np.asarray(jsonio.nested(value, shape, what, InvalidSolutionError, max_abs=MAX_ABS), dtype=float)


def _polygon(value: Any, what: str) -> np.ndarray | None:
    """An optional (k, 2) array of k >= 3 polygon vertices [m]."""
    if value is None:
        return None
    if not isinstance(value, list) or len(value) < 3:
        raise InvalidSolutionError(f"{what} must be a list of 3 or more [x, y] vertices, got {jsonio.short(value)}")
    return _array(value, (len(value), 2), what)


VARIANTS = ("I", "II", "III")
FRAME_TOL = 1e-4  # [-] |R Rᵀ − I| of a stored frame: IPOPT meets the unit-norm constraints far tighter


def _frame(value: Any, what: str) -> np.ndarray:
    """A 3 × 3 frame (rows e1, e2, e3) that is orthonormal within `FRAME_TOL`."""
    frame = _array(value, (3, 3), what)
    err = float(np.max(np.abs(frame @ frame.T - np.eye(3))))
    if not err <= FRAME_TOL:
        raise InvalidSolutionError(f"{what} must be orthonormal (rows e1, e2, e3), but |R Rᵀ − I| = {err:.2g}")
    return frame


def _weights(value: Any) -> dict[str, Any]:
    """The objective weights: numbers, and "alpha" a list of numbers when present."""
    weights = _object(value, "weights")
    for key, v in weights.items():
        if key == "alpha":
            if not isinstance(v, list) or not v:
                raise InvalidSolutionError(f"weights.alpha must be a list of numbers, got {jsonio.short(v)}")
            for k, a in enumerate(v):
                _number(a, f"weights.alpha[{k}]")
        else:
            _number(v, f"weights.{key}")
    return weights


def _number(value: Any, what: str, max_abs: float = MAX_ABS) -> float:
    if value is None:
        raise InvalidSolutionError(f"{what} is missing; give a number")
    return jsonio.number(value, what, InvalidSolutionError, max_abs=max_abs)


def _positive(value: Any, what: str) -> float:
    x = _number(value, what)
    if x <= 0:
        raise InvalidSolutionError(f"{what} must be > 0, got {x:g}")
    return x


def _numbers(value: Any, what: str, optional: bool = False, max_abs: float = MAX_ABS) -> dict[str, float] | None:
    """An object of numbers (residuals, joint angles); None allowed when `optional`."""
    if value is None and optional:
        return None
    if not isinstance(value, dict):
        raise InvalidSolutionError(f"{what} must be an object of numbers, got {jsonio.short(value)}")
    return {str(k): _number(v, f"{what}.{k}", max_abs) for k, v in value.items()}


def _object(value: Any, what: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise InvalidSolutionError(f"{what} must be an object, got {jsonio.short(value)}")
    return value


def _objects(value: Any, what: str) -> list[dict[str, Any]]:
    if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
        raise InvalidSolutionError(f"{what} must be a list of objects, got {jsonio.short(value)}")
    return value


def _two(segments: Any, what: str = "segments") -> list[dict[str, Any]]:
    if not isinstance(segments, list) or len(segments) != 2 or not all(isinstance(s, dict) for s in segments):
        raise InvalidSolutionError(f"{what} must be a list of two objects (upper, lower), got {jsonio.short(segments)}")
    return segments


def _warm_start_from_dict(block: Any) -> dict[str, Any]:
    """x, lam_g, lam_x and nlp_layout from a solution file's optional "warm_start" object."""
    if block is None:
        return {}
    if not isinstance(block, dict):
        raise InvalidSolutionError("'warm_start' must be an object with x, lam_g, lam_x and layout")
    layout = block.get("layout")
    bad = InvalidSolutionError(
        "'warm_start.layout' must map 'variables' and 'constraints' to blocks {name: [start, stop]} of whole numbers"
    )
    if not isinstance(layout, dict) or not all(isinstance(layout.get(k), dict) for k in ("variables", "constraints")):
        raise bad
    sizes = {}
    for k in ("variables", "constraints"):
        spans = list(layout[k].values())
        if not all(isinstance(v, list) and len(v) == 2 and all(type(i) is int and i >= 0 for i in v) for v in spans):
            raise bad
        sizes[k] = max((v[1] for v in spans), default=0)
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


def _model(value: Any) -> str:
    model = jsonio.string(value, "model", InvalidSolutionError)
    if model not in MODELS:
        raise InvalidSolutionError(f"'model' must be one of {list(MODELS)}, got {jsonio.short(model)}")
    return model
