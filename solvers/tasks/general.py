"""The general task generator: every contact structure that makes physical sense, on varied terrain, for a robot.

    gen = GeneralTaskSampler(coman(), split="train")       # or load_robot("g1"); split "train" | "held_out"
    task = gen.sample(np.random.default_rng(0))             # reproducible under a seed
    task = sample_general_task(np.random.default_rng(0), coman(), split="held_out", structure="fp_cc")
    task.extra["structure"], task.extra["kind"], task.extra["params"], task.extra["tries"]

A task is a plain `Task` (no new field): one `LimbTask` per limb. Its *structure key* (`structure_key`) names the
NLP layout it needs, two letters for the legs (rleg, lleg) and two for the arms (rarm, larm): "p" a patch contact
(a sole), "c" a point contact (a hand), "r" a reach target, "f" free. "pp_ff" is standing, "fp_ff" single support
on the left foot, "pp_cc" a quadruped or both hands on supports. Every structure has at least one foot down:
3 leg sets (both feet, the right or the left foot) × 3 modes per hand = 27 structures (`all_structures()`).

Half the draws take a structure uniformly, the other half a kind (`KINDS`) uniformly, then one of its structures
(the held-out split first draws a held-out structure with probability 1/2, see below):

| kind | legs | hands |
|---|---|---|
| both_feet | both feet | free or reaching |
| one_foot | one foot | free or reaching |
| feet_hand | both feet | one hand on a wall, table, handle or the ground; the other free or reaching |
| feet_two_hands | both feet | both hands on walls, tables or handles |
| quadruped | both feet | both hands on the ground |
| one_foot_hands | one foot | one or two hands on supports (the other free or reaching) |

Geometry, in units of the robot (`RobotScale`: leg reach L, arm reach A, hip and shoulder offsets), in a local
frame (x forward), then turned by a heading yaw about z:

* ground: a plane through the origin, tilted by a slope about a random horizontal axis; every foot and every
  hand on the ground lies on it, with its normal;
* feet: both feet at a lateral spacing, staggered fore and aft, each yawed; one of them on a step up or down
  (a surface parallel to the ground, `step` along the normal);
* walls: a plane at a horizontal distance from the shoulder, at an azimuth from straight ahead (0°) to beside the
  hand (90°) and a little behind, tilted from vertical; the hand presses on it at a height around the shoulder's;
* tables: a horizontal top below the shoulder, at a height such that the hand reaches it;
* handles: a grip anywhere in the arm's workspace; a grip can push the hand away from the handle within a cone
  (the contact's normal: upward and toward the body, perturbed) and holds with a higher friction (μ 1.0–1.5);
* hands on the ground: ahead of the feet by a gap that the trunk spans (quadruped-like), the robot bends over;
* reach targets: a point at 40–95 % of the arm's reach from its shoulder, anywhere but behind the body.

The ranges of every parameter are in `TRAIN` (a `GeneralRanges`); the held-out split is `HELD_OUT`.

**The held-out split** (`task_split` tells which split a task belongs to, from its geometry alone): a task is
held out when

* its structure is one of `HELD_OUT_STRUCTURES` (one foot with both hands on supports: "pf_cc", "fp_cc"; both feet
  with one hand on a support and the other reaching: "pp_cr", "pp_rc"), which the training split never draws; or
* its ground slope (the largest angle of a foot's normal from vertical) exceeds `TRAIN.slope_deg` (10°); held-out
  tasks draw 10–16°; or
* its step (both feet: the distance of one sole from the other's surface plane, along the normal) exceeds
  `TRAIN.step` (0.30 L); held-out tasks draw 0.30–0.50 L.

A held-out draw is, with equal chance, a held-out structure with training geometry, or a training structure
with one held-out parameter (the slope, or for both feet the step). Training tasks stay inside every training
range, so the two splits are disjoint by this criterion.

Feasibility (`solvers.tasks.feasibility`): every draw is first screened by reach (`screen_reason`: cheap geometry
from the limb lengths, no solve) and drawn again when it fails (`tries` counts the draws); `prove_feasible` then
solves tasks from random starts and keeps those that some start solves, with the rejection rate per structure.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Literal

import numpy as np

from solvers.errors import MolEnvError
from solvers.robots.dimensions import robot_dimensions
from solvers.robots.model import UP, RobotModel
from solvers.tasks.feasibility import rotation as _rot
from solvers.tasks.feasibility import rotation_z as _rz
from solvers.tasks.feasibility import screen_reason, structure_key
from solvers.tasks.task import FREE, LimbTask, Task, contact, reach

Split = Literal["train", "held_out"]
SPLITS: tuple[str, ...] = ("train", "held_out")
LEG_SETS: tuple[str, ...] = ("pp", "pf", "fp")  # (rleg, lleg): both feet, the right foot only, the left foot only
HAND_MODES: tuple[str, ...] = ("f", "r", "c")
HELD_OUT_STRUCTURES: frozenset[str] = frozenset({"pf_cc", "fp_cc", "pp_cr", "pp_rc"})
KINDS: tuple[str, ...] = ("both_feet", "one_foot", "feet_hand", "feet_two_hands", "quadruped", "one_foot_hands")
SUPPORTS: tuple[str, ...] = ("wall", "table", "handle")
MIN_FEET_SPACING = 2.8  # [sole half-widths] between the feet centres (coman(): 0.14 m, the soles 4 cm apart)


@dataclass(frozen=True)
class GeneralRanges:
    """The parameter ranges of one split: (low, high) pairs. Lengths in robot units (L leg reach, A arm reach),
    angles [deg], μ [-]."""

    slope_deg: float  # ground slope: drawn in [0, slope_deg] (train), or in [train, this] (held_out)
    step: float  # step height [L]: |step| in [0, step] (train) or in [train, this] (held_out)
    heading_deg: float = 30.0  # the whole task turned about z by ±this
    foot_yaw_deg: float = 20.0  # each foot's yaw about its normal, ±this
    feet_spacing: tuple[float, float] = (0.9, 2.0)  # lateral distance of the feet [hip spacings]
    feet_stagger: float = 0.35  # fore-aft offset of the feet, ±this [L]
    pelvis_height: tuple[float, float] = (0.75, 0.95)  # nominal pelvis height above the feet [L]
    torso_pitch_deg: tuple[float, float] = (0.0, 20.0)  # nominal forward lean of an upright stance
    wall_distance: tuple[float, float] = (0.4, 0.85)  # shoulder to wall, horizontal [A]
    wall_azimuth_deg: tuple[float, float] = (0.0, 110.0)  # from ahead (0) toward the hand's side
    wall_tilt_deg: float = 15.0  # wall normal from horizontal, ±this
    wall_height: tuple[float, float] = (-0.5, 0.3)  # contact point height above the shoulder [A]
    table_depth: tuple[float, float] = (0.3, 0.85)  # table top below the shoulder [A]
    handle_elevation_deg: tuple[float, float] = (-60.0, 40.0)
    support_distance: tuple[float, float] = (0.5, 0.92)  # shoulder to a table or handle point [A]
    reach_distance: tuple[float, float] = (0.4, 0.95)  # shoulder to a reach target [A]
    ground_gap: tuple[float, float] = (0.30, 0.55)  # feet to hands on the ground, fore-aft [L + A + shoulder height]
    ground_hand_spread: tuple[float, float] = (0.6, 1.6)  # lateral offset of a hand on the ground [shoulder offsets]
    friction: tuple[float, float] = (0.6, 1.0)
    handle_friction: tuple[float, float] = (1.0, 1.5)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


TRAIN = GeneralRanges(slope_deg=10.0, step=0.30)
HELD_OUT = GeneralRanges(slope_deg=16.0, step=0.50)
RANGES: dict[str, GeneralRanges] = {"train": TRAIN, "held_out": HELD_OUT}


@dataclass(frozen=True)
class RobotScale:
    """The robot's dimensions the generator scales by [m]."""

    leg: float  # leg reach L (thigh + shank)
    arm: float  # arm reach A
    hip_half: float  # half the hip spacing
    shoulder_half: float  # lateral offset of a shoulder from the base point
    shoulder_height: float  # height of the shoulders above the base point
    sole: float  # sole half-width

    @classmethod
    def of(cls, robot: RobotModel) -> RobotScale:
        """From the robot's overall dimensions (`solvers.robots.dimensions`, both sides averaged)."""
        dims = robot_dimensions(robot)
        return cls(
            leg=dims.leg_length,
            arm=dims.arm_length,
            hip_half=dims.hip_width / 2,
            shoulder_half=dims.shoulder_width / 2,
            shoulder_height=dims.torso_height,
            sole=dims.foot_half_width,
        )


# -- structures ------------------------------------------------------------------------------------------------
def kind_structures(kind: str) -> list[str]:
    """Every structure key of a kind (both splits)."""
    if kind not in KINDS:
        raise MolEnvError(f"unknown kind {kind!r}; choose one of {list(KINDS)}")
    legs = LEG_SETS[:1] if kind in ("both_feet", "feet_hand", "feet_two_hands", "quadruped") else LEG_SETS[1:]
    n_contacts = {"both_feet": {0}, "one_foot": {0}, "feet_hand": {1}, "one_foot_hands": {1, 2}}.get(kind, {2})
    return [
        f"{leg}_{a}{b}" for leg in legs for a in HAND_MODES for b in HAND_MODES if (a == "c") + (b == "c") in n_contacts
    ]


def all_structures() -> list[str]:
    """The 27 structure keys (at least one foot down; each hand free, reaching or in contact)."""
    return sorted({s for kind in KINDS for s in kind_structures(kind)})


def split_structures(split: Split) -> list[str]:
    """The structures a split draws: training excludes `HELD_OUT_STRUCTURES`; held-out draws all of them."""
    _check_split(split)
    return [s for s in all_structures() if split == "held_out" or s not in HELD_OUT_STRUCTURES]


def kind_of(structure: str) -> list[str]:
    """The kinds that draw `structure` (pp_cc is both feet_two_hands and quadruped)."""
    return [k for k in KINDS if structure in kind_structures(k)]


def _check_split(split: str) -> None:
    if split not in SPLITS:
        raise MolEnvError(f"split must be one of {list(SPLITS)}, got {split!r}")


# -- geometry helpers ------------------------------------------------------------------------------------------
def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _band(rng: np.random.Generator, pair: tuple[float, float]) -> float:
    return float(rng.uniform(*pair))


def _signed(rng: np.random.Generator, low: float, high: float) -> float:
    """A magnitude uniform in [low, high] with a random sign."""
    return float(rng.choice((-1.0, 1.0)) * rng.uniform(low, high))


def _direction(azimuth_deg: float, elevation_deg: float, side: float) -> np.ndarray:
    """A unit vector in the local frame: azimuth from ahead toward the hand's side (`side` +1 left, −1 right)."""
    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    return np.array([math.cos(el) * math.cos(az), side * math.cos(el) * math.sin(az), math.sin(el)])


def _on_plane(normal: np.ndarray, x: float, y: float) -> np.ndarray:
    """The point above (x, y) on the plane through the origin with unit `normal` [m]."""
    return np.array([x, y, -(normal[0] * x + normal[1] * y) / normal[2]])


# -- the generator ---------------------------------------------------------------------------------------------
class GeneralTaskSampler:
    """Random tasks of every structure for `robot` (see the module docstring).

    Args:
        robot: the robot; every length is scaled by its dimensions (`RobotScale`).
        split: "train" or "held_out".
        max_tries: draws of one task's geometry before `sample` gives up with `MolEnvError`.
    """

    def __init__(self, robot: RobotModel, split: Split = "train", max_tries: int = 200) -> None:
        _check_split(split)
        if max_tries < 1:
            raise MolEnvError(f"max_tries must be >= 1, got {max_tries}")
        self.robot, self.split, self.max_tries = robot, split, max_tries
        self.scale = RobotScale.of(robot)
        self.structures = split_structures(split)

    def sample(self, rng: np.random.Generator, structure: str | None = None, kind: str | None = None) -> Task:
        """A screened random task; `structure` and/or `kind` fix what is drawn (else as the module docstring says).
        `task.extra`: family "general", split, kind, structure, novelty (held-out: "structure", "slope" or "step";
        train: None), params (what was drawn, in robot units and degrees) and tries (draws until the screen passed)."""
        kind, structure, novelty = self._choose(rng, structure, kind)
        for tries in range(1, self.max_tries + 1):
            drawn = self._draw(rng, kind, structure, novelty)
            if drawn is None:
                continue
            task, params = drawn
            if screen_reason(task, self.robot) is not None:
                continue
            extra = {
                "family": "general",
                "split": self.split,
                "kind": kind,
                "structure": structure,
                "novelty": novelty,
                "params": params,
                "tries": tries,
            }
            return Task(f"general~{self.split}~{structure}", task.limbs, f"general {kind} task", extra)
        raise MolEnvError(
            f"general {kind} {structure} ({self.split}): no task passed the reach screen in {self.max_tries} draws"
        )

    # -- what to draw ----------------------------------------------------------------------------------------
    def _choose(self, rng: np.random.Generator, structure: str | None, kind: str | None) -> tuple[str, str, str | None]:
        """(kind, structure, novelty): novelty is None, "structure", "slope" or "step" (held-out only)."""
        if structure is not None and structure not in self.structures:
            raise MolEnvError(
                f"structure {structure!r} is not drawn by the {self.split!r} split; choose among {self.structures}"
            )
        if kind is not None and kind not in KINDS:
            raise MolEnvError(f"unknown kind {kind!r}; choose one of {list(KINDS)}")
        if structure is None and kind is None and self.split == "held_out" and rng.random() < 0.5:
            structure = sorted(HELD_OUT_STRUCTURES)[int(rng.integers(len(HELD_OUT_STRUCTURES)))]
        if structure is None and kind is None and rng.random() < 0.5:  # half the draws: a structure uniformly
            options = [s for s in self.structures if s not in HELD_OUT_STRUCTURES]
            structure = options[int(rng.integers(len(options)))]
        if structure is None:  # the other half: a kind uniformly, then one of its structures
            given = kind is not None  # a given kind draws among all of the split's structures of it
            kind = kind or KINDS[int(rng.integers(len(KINDS)))]
            options = [
                s for s in kind_structures(kind) if s in self.structures and (given or s not in HELD_OUT_STRUCTURES)
            ]
            structure = options[int(rng.integers(len(options)))]
        kinds = kind_of(structure)
        if kind is None:
            kind = kinds[int(rng.integers(len(kinds)))]
        elif kind not in kinds:
            raise MolEnvError(f"structure {structure!r} is not of kind {kind!r} (it is {kinds})")
        if self.split == "train":
            return kind, structure, None
        if structure in HELD_OUT_STRUCTURES:
            return kind, structure, "structure"
        novelties = ("slope", "step") if structure.startswith("pp") else ("slope",)
        return kind, structure, novelties[int(rng.integers(len(novelties)))]

    # -- geometry --------------------------------------------------------------------------------------------
    def _draw(
        self, rng: np.random.Generator, kind: str, structure: str, novelty: str | None
    ) -> tuple[Task, dict[str, Any]] | None:
        """One geometry draw, or None when it is not sane (a support under the ground)."""
        sc, tr, ho = self.scale, TRAIN, HELD_OUT
        heading = math.radians(_signed(rng, 0.0, tr.heading_deg))
        slope_deg = _band(rng, (tr.slope_deg, ho.slope_deg)) if novelty == "slope" else _band(rng, (0, tr.slope_deg))
        slope_az = float(rng.uniform(0.0, 2.0 * math.pi))
        normal = _rot(np.array([math.cos(slope_az), math.sin(slope_az), 0.0]), math.radians(slope_deg)) @ UP
        params: dict[str, Any] = {"heading_deg": math.degrees(heading), "slope_deg": slope_deg}
        params["slope_azimuth_deg"] = math.degrees(slope_az)
        limbs: dict[str, LimbTask] = {}
        feet = self._feet(rng, structure[:2], normal, novelty, params, limbs)
        bent = kind == "quadruped" or (kind in ("feet_hand", "one_foot_hands") and rng.random() < 0.3)
        params["stance"] = "bent" if bent else "upright"
        shoulders = self._shoulders(rng, structure[:2], feet, params)
        for arm, mode, side in (("rarm", structure[3], -1.0), ("larm", structure[4], 1.0)):
            if mode == "f":
                limbs[arm] = FREE
                continue
            if bent:
                point, hand_params = self._near_ground(rng, mode, side, feet, normal)
            else:
                point, hand_params = self._upright_hand(rng, mode, side, shoulders[arm])
                if point is None:
                    return None
            params[arm] = hand_params
            limbs[arm] = self._hand_limb(rng, mode, point, hand_params)
        if not bent and any(
            lt.mode != "free" and float(normal @ lt.point) < 0.1 * sc.leg
            for n, lt in limbs.items()
            if n.endswith("arm")
        ):
            return None  # a table, handle or reach target in the ground
        return self._world(limbs, heading), params

    def _feet(
        self,
        rng: np.random.Generator,
        legs: str,
        normal: np.ndarray,
        novelty: str | None,
        params: dict[str, Any],
        limbs: dict[str, LimbTask],
    ) -> dict[str, np.ndarray]:
        """Place the feet (local frame) into `limbs`; return their points."""
        sc, tr, ho = self.scale, TRAIN, HELD_OUT
        points: dict[str, np.ndarray] = {}
        if legs == "pp":
            spacing = max(_band(rng, tr.feet_spacing) * 2 * sc.hip_half, MIN_FEET_SPACING * sc.sole)
            stagger = _signed(rng, 0.0, tr.feet_stagger) * sc.leg
            step = _signed(rng, tr.step, ho.step) if novelty == "step" else _signed(rng, 0.0, tr.step)
            stepped = "rleg" if rng.random() < 0.5 else "lleg"
            for name, side in (("rleg", -1.0), ("lleg", 1.0)):
                points[name] = _on_plane(normal, side * stagger / 2, side * spacing / 2)
            points[stepped] = points[stepped] + step * sc.leg * normal
            params |= {"feet_spacing": spacing, "feet_stagger": stagger, "step": step, "stepped_foot": stepped}
        else:
            points["rleg" if legs == "pf" else "lleg"] = _on_plane(normal, 0.0, 0.0)
        for name, point in points.items():
            yaw = math.radians(_signed(rng, 0.0, tr.foot_yaw_deg))
            sagittal = np.array([math.cos(yaw), math.sin(yaw), 0.0])
            mu = _band(rng, tr.friction)
            limbs[name] = contact(point, normal=normal, sagittal=sagittal, friction=mu, contact_type="patch")
            params[name] = {"yaw_deg": math.degrees(yaw), "friction": mu}
        for name in ("rleg", "lleg"):
            limbs.setdefault(name, FREE)
        return points

    def _shoulders(
        self, rng: np.random.Generator, legs: str, feet: dict[str, np.ndarray], params: dict[str, Any]
    ) -> dict[str, np.ndarray]:
        """The nominal shoulders (local frame) of an upright stance over the feet."""
        sc, tr = self.scale, TRAIN
        height = _band(rng, tr.pelvis_height) * sc.leg
        pitch = math.radians(_band(rng, tr.torso_pitch_deg))
        base = np.mean(list(feet.values()), axis=0)
        if legs != "pp":  # one foot: the stance hip above the sole, the pelvis beside it
            base = base + np.array([0.0, sc.hip_half if legs == "pf" else -sc.hip_half, 0.0])
        base = base + height * UP
        torso = _rot(np.array([0.0, 1.0, 0.0]), pitch)
        params |= {"pelvis_height": height / sc.leg, "torso_pitch_deg": math.degrees(pitch)}
        return {
            arm: base + torso @ np.array([0.0, side * sc.shoulder_half, sc.shoulder_height])
            for arm, side in (("rarm", -1.0), ("larm", 1.0))
        }

    def _upright_hand(
        self, rng: np.random.Generator, mode: str, side: float, shoulder: np.ndarray
    ) -> tuple[np.ndarray | None, dict[str, Any]]:
        """A reach target or a support contact point (local frame) for an upright stance."""
        sc, tr = self.scale, TRAIN
        arm = sc.arm
        if mode == "r":
            r = _band(rng, tr.reach_distance) * arm
            d = _direction(float(rng.uniform(-45.0, 120.0)), float(rng.uniform(-75.0, 60.0)), side)
            return shoulder + r * d, {"target": "reach", "distance": r / arm}
        support = SUPPORTS[int(rng.integers(len(SUPPORTS)))]
        r_max = tr.support_distance[1] * arm
        if support == "wall":
            az = _band(rng, tr.wall_azimuth_deg)
            dist = _band(rng, tr.wall_distance) * arm
            u = _direction(az, 0.0, side)
            t = np.array([-u[1], u[0], 0.0])
            rest = math.sqrt(max(r_max**2 - dist**2, 0.0))
            dz = float(rng.uniform(max(tr.wall_height[0] * arm, -rest), min(tr.wall_height[1] * arm, rest)))
            lateral = _signed(rng, 0.0, 0.7 * math.sqrt(max(rest**2 - dz**2, 0.0)))
            tilt = _signed(rng, 0.0, tr.wall_tilt_deg)
            wall_normal = _rot(t, math.radians(tilt)) @ (-u)
            point = shoulder + dist * u + dz * UP + lateral * t
            return point, {
                "support": "wall",
                "azimuth_deg": az,
                "distance": dist / arm,
                "tilt_deg": tilt,
                "normal": wall_normal.tolist(),
            }
        if support == "table":
            depth = _band(rng, tr.table_depth) * arm
            low = max(tr.support_distance[0] * arm, depth + 0.05 * arm)
            if low >= r_max:
                return None, {}
            r = float(rng.uniform(low, r_max))
            az = float(rng.uniform(-30.0, 100.0))
            point = shoulder + math.sqrt(r**2 - depth**2) * _direction(az, 0.0, side) - depth * UP
            return point, {"support": "table", "depth": depth / arm, "distance": r / arm, "normal": UP.tolist()}
        r = _band(rng, tr.support_distance) * arm
        d = _direction(float(rng.uniform(-30.0, 110.0)), _band(rng, tr.handle_elevation_deg), side)
        point = shoulder + r * d
        grip = _unit(UP + float(rng.uniform(0.0, 1.5)) * (-d))
        wobble = _rot(_unit(np.cross(grip, rng.normal(size=3))), math.radians(float(rng.uniform(0.0, 25.0))))
        return point, {"support": "handle", "distance": r / arm, "normal": (wobble @ grip).tolist()}

    def _near_ground(
        self,
        rng: np.random.Generator,
        mode: str,
        side: float,
        feet: dict[str, np.ndarray],
        normal: np.ndarray,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """A hand on the ground ahead of the feet, or a reach target just above it (local frame)."""
        sc, tr = self.scale, TRAIN
        span = sc.leg + sc.arm + sc.shoulder_height
        centre = np.mean(list(feet.values()), axis=0)
        gap = _band(rng, tr.ground_gap) * span
        x = centre[0] + gap + _signed(rng, 0.0, 0.1 * span)
        y = centre[1] + side * _band(rng, tr.ground_hand_spread) * sc.shoulder_half
        point = _on_plane(normal, x, y)
        if mode == "r":
            lift = float(rng.uniform(0.05, 0.5)) * sc.leg
            return point + lift * normal, {"target": "reach", "gap": gap / span, "lift": lift / sc.leg}
        return point, {"support": "ground", "gap": gap / span, "normal": normal.tolist()}

    @staticmethod
    def _hand_limb(rng: np.random.Generator, mode: str, point: np.ndarray, hand_params: dict[str, Any]) -> LimbTask:
        """A reach, or a point contact on the drawn support (its normal in `hand_params`; μ drawn here)."""
        if mode == "r":
            return reach(point)
        support = hand_params["support"]
        band = TRAIN.handle_friction if support == "handle" else TRAIN.friction
        mu = _band(rng, band)
        hand_params["friction"] = mu
        n = np.asarray(hand_params["normal"])
        sagittal = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
        return contact(point, normal=n, sagittal=sagittal, friction=mu, contact_type="point")

    @staticmethod
    def _world(limbs: dict[str, LimbTask], heading: float) -> Task:
        """The local-frame limbs turned by `heading` about z."""
        turn = _rz(heading)
        out: dict[str, LimbTask] = {}
        for name, lt in limbs.items():
            if lt.mode == "free":
                out[name] = lt
            elif lt.mode == "reach":
                out[name] = reach(turn @ lt.point)
            else:
                nx, _, nz = lt.frame
                out[name] = contact(turn @ lt.point, turn @ nz, turn @ nx, lt.friction, lt.contact_type)
        return Task("general", out)


def sample_general_task(
    rng: np.random.Generator,
    robot: RobotModel,
    split: Split = "train",
    structure: str | None = None,
    kind: str | None = None,
    max_tries: int = 200,
) -> Task:
    """One task of the general generator (`GeneralTaskSampler(robot, split, max_tries).sample(rng, ...)`)."""
    return GeneralTaskSampler(robot, split, max_tries).sample(rng, structure=structure, kind=kind)


# -- the declared split criterion ------------------------------------------------------------------------------
def task_geometry(task: Task) -> dict[str, float]:
    """The split's geometry of a task: "slope_deg" (the largest angle of a foot's normal from vertical) and, with
    both feet down, "step" (the distance of one sole from the other's surface plane along its normal [m])."""
    feet = [task.limbs[n] for n in ("rleg", "lleg") if task.limbs[n].mode == "contact"]
    slope = max((math.degrees(math.acos(min(1.0, float(lt.frame[2] @ UP)))) for lt in feet), default=0.0)
    out = {"slope_deg": slope}
    if len(feet) == 2:
        out["step"] = abs(float(feet[0].frame[2] @ (feet[1].point - feet[0].point)))
    return out


def task_split(task: Task, robot: RobotModel, tol: float = 1e-6) -> Split:
    """The split `task` belongs to by the declared criterion (module docstring): "held_out" when its structure is
    held out, its slope exceeds `TRAIN.slope_deg` or its step `TRAIN.step` leg reaches; else "train"."""
    if structure_key(task) in HELD_OUT_STRUCTURES:
        return "held_out"
    geo = task_geometry(task)
    if geo["slope_deg"] > TRAIN.slope_deg + tol:
        return "held_out"
    if geo.get("step", 0.0) > TRAIN.step * RobotScale.of(robot).leg + tol:
        return "held_out"
    return "train"
