"""Robot model: a torso and four two-segment limbs, as in Fig. 2-3 of Faraji & Ijspeert (RA-L 2017).

Frames and conventions (used everywhere in the project):

* World frame: x forward, y left, z up; gravity along -z.
* Torso frame (e1, e2, e3): forward, left, up, attached at the base point b (the pelvis centre,
  midway between the hips). Limb roots (hips, shoulders) sit at b + s1 e1 + s2 e2 + s3 e3.
* Limb frame of the upper segment (thigh / upper arm): (z1, y1, -x1), where x1 is the unit segment
  vector from the root to the middle joint, y1 is the middle-joint axis (knee / elbow, "left" at zero)
  and z1 = x1 × y1 ("forward" at zero). In the zero posture every limb hangs straight down and the
  limb frame equals the torso frame.
* Root joint angles (3 DOF): R_torso→limb = Ry(pitch) · Rx(roll) · Rz(yaw) (the default `Limb.root_order`,
  pitch-roll-yaw; a limb may have any of the six Tait–Bryan orders, e.g. yaw-roll-pitch: Rz(yaw) · Rx(roll) ·
  Ry(pitch), `solvers.robots.euler`; its ranges are then those of the angles in that order). Positive pitch
  swings the limb backward, positive roll swings it to the left, yaw turns it about its own axis.
* Middle joint angle (1 DOF, about y1): theta with sin(theta) = -x2·z1, cos(theta) = x1·x2. Knees flex
  with theta > 0 (shank swings backward), elbows with theta < 0 (forearm swings forward).
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import Any, Literal

import numpy as np

from solvers.errors import InvalidRobotError
from solvers.robots.euler import DEFAULT_ORDER, RootConvention, is_proper, is_root_order, order_keys

LIMB_NAMES: tuple[str, ...] = ("rleg", "lleg", "rarm", "larm")
ROBOT_SCHEMA = "mol_env.robot/1"
GRAVITY = 9.81  # [m/s²]
UP = np.array([0.0, 0.0, 1.0])  # world up (unit); gravity acts along -UP
MIN_SURFACE_ANGLE = math.radians(20.0)  # coman(): lower segment vs contact surface [rad]
JOINT_KEYS: tuple[str, str, str, str] = ("root_pitch", "root_roll", "root_yaw", "middle")  # `Limb.joint_efforts`


@dataclass(frozen=True)
class Segment:
    """One rigid segment modelled as a vector (paper eq. 5-6).

    Attributes:
        length: joint-to-joint length L [m].
        mass: m [kg].
        com_ratio: u, the CoM sits at u·L from the proximal joint [-].
        inertia: I about any axis orthogonal to the segment, through its CoM [kg·m²].
    """

    length: float
    mass: float
    com_ratio: float
    inertia: float


@dataclass(frozen=True)
class JointRange:
    """Closed interval [lower, upper] of one joint angle [rad]."""

    lower: float
    upper: float

    def contains(self, angle: float, tol: float = 1e-6) -> bool:
        return self.lower - tol <= angle <= self.upper + tol


IDENTITY_AXES = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


@dataclass(frozen=True)
class AnkleReach:
    """The ankle's reach for a flat sole, in the model's angles of the surface normal n (`solvers.nlp.ankle_limits`).

    With the shank's frame (u, y1, w) = (x2 × y1, y1, −x2) (x2 along the lower segment, y1 the knee axis) and the
    ankle's frame (u', y', w') whose rows in it are `axes` (y' the ankle pitch axis, u' its roll axis at the
    reference; the identity when they are the knee axis and the shank's forward axis):
    pitch = atan2(n·u', n·w'), roll = asin(−n·y'); a pitch about y', then a roll, turns the sole onto n.

    Attributes:
        pitch, roll: their ranges [rad] (the URDF's ankle joints, through the angles at the reference).
        axes: rows u', y', w' in (u, y1, w) coordinates.
    """

    pitch: JointRange
    roll: JointRange
    axes: tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]] = IDENTITY_AXES


@dataclass(frozen=True)
class Limb:
    """A two-segment limb: a 3-DOF root joint (hip/shoulder), a 1-DOF middle joint (knee/elbow), an end effector.

    Attributes:
        name: one of LIMB_NAMES.
        root_offset: (s1, s2, s3), root position in the torso frame relative to the base [m].
        upper, lower: the two segments (thigh/shank, upper arm/forearm).
        root_pitch, root_roll, root_yaw: root joint ranges [rad] (see the module docstring).
        middle: middle joint range [rad].
        torque_limit: bound on each joint torque [N·m].
        end_effector: "foot" (flat rectangular sole, patch contact) or "hand" (point contact).
        patch_half_width: half-width of the square sole [m] (0 for hands).
        middle_joint_points: where the knee/elbow protrudes, used by the β term of the objective:
            "forward" (knees) or "backward" (elbows).
        segment_radius: radius of the segments' collision capsules [m] (the URDF uses it).
        min_surface_angle: smallest angle between the lower segment and a contact surface [rad]; eq. 15 of the
            paper is the case 0 (the segment may lie in the surface, which a segment of any thickness cannot).
        root_order: the root joint's axis order, proximal first (a permutation of "pitch", "roll", "yaw", or a
            proper Euler order (a, b, a) such as the Talos shoulder's yaw-roll-yaw; the module docstring). A
            Tait–Bryan order's middle range must lie inside (-pi/2, pi/2); a proper order's on one side of 0
            (inside [0, pi) or (-pi, 0]: the sign of its sine, `RootConvention.branch`), and its last angle's
            range is the slot of the role the order leaves out (`solvers.robots.euler.order_keys`: root_pitch of
            yaw-roll-yaw); its first and last ranges may be up to 2 pi wide (`solvers.vector.nlp`). Left out of
            `to_dict` when it is the default, so that a pitch-roll-yaw robot's JSON and fingerprint are as before
            the field.
        root_reference: a constant frame N (3 rows of a rotation, in the torso frame) the root angles are read
            from: those of B Nᵀ (`solvers.robots.euler.RootConvention`). A URDF limb in a proper order takes its
            upper segment's frame at the reference configuration, so that the angles are its joints' turns. None
            (every Tait–Bryan limb so far): the identity; left out of `to_dict` when None.
        joint_efforts: per-joint torque limits [N·m] about the root's pitch, roll and yaw axes (of `root_order`)
            and the middle joint, in that order (a URDF's `effort`s, `solvers.robots.urdf.with_joint_efforts`);
            None: every joint takes `torque_limit`. Read by `torque_limits="joints"`
            (`solvers.nlp.joint_torques`); left out of `to_dict` when None.
        sole_height: a foot's ankle height above its sole [m] (0: the sole is the lower segment's end, coman()).
            The lower segment then ends at the ankle: in a patch contact the sole lies flat on the surface, so the
            ankle sits `sole_height` above the contact point along the surface normal and the contact wrench acts
            at the sole; otherwise (free, reach, point contact) the sole hangs along the segment, `sole_height`
            beyond its end (`Limb.end_reach`). Left out of `to_dict` when 0.
        sole_polygon: a foot's support polygon for the CoP [m]: vertices (x, y), counter-clockwise, around the
            contact point in the foot's frame (x along the ankle's roll axis, y along its pitch axis), with the
            contact point inside. Needs `ankle` (the foot's frame follows the knee axis): the joint-limited stage
            then bounds the CoP by the polygon's edges instead of the square inscribed at any yaw
            (`solvers.nlp.sole_polygon`). None: the square. Left out of `to_dict` when None.
        ankle: a foot's ankle reach for a flat sole (`AnkleReach`; a leg read from a URDF with its ankle,
            `solvers.robots.ankles`): in a patch contact the joint-limited stage keeps the sole's angles in
            range (`solvers.nlp.ankle_limits`). None (coman()): not modelled. Left out of `to_dict` when None.
    """

    name: str
    root_offset: tuple[float, float, float]
    upper: Segment
    lower: Segment
    root_pitch: JointRange
    root_roll: JointRange
    root_yaw: JointRange
    middle: JointRange
    torque_limit: float
    end_effector: Literal["foot", "hand"]
    patch_half_width: float
    middle_joint_points: Literal["forward", "backward"]
    segment_radius: float = 0.0
    min_surface_angle: float = 0.0
    root_order: tuple[str, str, str] = DEFAULT_ORDER
    joint_efforts: tuple[float, float, float, float] | None = None
    sole_height: float = 0.0
    ankle: AnkleReach | None = None
    sole_polygon: tuple[tuple[float, float], ...] | None = None
    root_reference: tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]] | None = (
        None
    )

    @property
    def root(self) -> RootConvention:
        """How the root angles are read (`solvers.robots.euler`): order, branch of a proper order's middle angle
        (the side of 0 its range lies on), reference frame."""
        branch = 1
        if is_proper(self.root_order) and self.ranges[order_keys(self.root_order)[1]].upper <= 0:
            branch = -1
        return RootConvention(self.root_order, branch, self.root_reference)

    def joint_effort(self, joint: str) -> float:
        """The torque limit [N·m] of `joint` ("root_pitch", "root_roll", "root_yaw" or "middle")."""
        if self.joint_efforts is None:
            return self.torque_limit
        return self.joint_efforts[JOINT_KEYS.index(joint)]

    @property
    def reach(self) -> float:
        """Maximal root-to-end distance [m] (the sole folded along the lower segment, `sole_height` beyond it)."""
        return self.upper.length + self.lower.length + self.sole_height

    def end_reach(self, flat_sole: bool) -> float:
        """Distance [m] along the lower segment from the middle joint to the point the limb's task constraint
        places: the lower segment's end (the ankle) for a sole flat on a surface (a patch contact; the sole then
        lies `sole_height` below it along the surface normal), else the end point, the sole folded along the
        segment (`lower.length + sole_height`)."""
        return self.lower.length if flat_sole else self.lower.length + self.sole_height

    @property
    def mass(self) -> float:
        return self.upper.mass + self.lower.mass

    @property
    def ranges(self) -> dict[str, JointRange]:
        return {
            "root_pitch": self.root_pitch,
            "root_roll": self.root_roll,
            "root_yaw": self.root_yaw,
            "middle": self.middle,
        }


@dataclass(frozen=True)
class Torso:
    """The torso (pelvis, trunk and head as one rigid body).

    Attributes:
        mass: [kg].
        inertia: principal inertia about its CoM along e1, e2, e3 [kg·m²].
        com_offset: CoM in the torso frame relative to the base [m].
    """

    mass: float
    inertia: tuple[float, float, float]
    com_offset: tuple[float, float, float]


@dataclass(frozen=True)
class RobotModel:
    """The whole robot. `height` [m] is the body length used to normalise lengths (paper Sec. III-A.5)."""

    name: str
    torso: Torso
    limbs: dict[str, Limb]
    height: float
    gravity: float = GRAVITY
    notes: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        validate_robot(self)

    @property
    def total_mass(self) -> float:
        """[kg]"""
        return self.torso.mass + sum(limb.mass for limb in self.limbs.values())

    @property
    def weight(self) -> float:
        """M g [N]"""
        return self.total_mass * self.gravity

    def limb(self, name: str) -> Limb:
        try:
            return self.limbs[name]
        except KeyError:
            raise InvalidRobotError(f"unknown limb {name!r}; the robot has {sorted(self.limbs)}") from None

    def with_changes(self, **changes: Any) -> RobotModel:
        return replace(self, **changes)

    # -- JSON ---------------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        data = {"schema": ROBOT_SCHEMA, **asdict(self)}
        for limb in data["limbs"].values():
            if tuple(limb["root_order"]) == DEFAULT_ORDER:
                del limb["root_order"]
            else:
                limb["root_order"] = list(limb["root_order"])
            if limb["joint_efforts"] is None:
                del limb["joint_efforts"]
            else:
                limb["joint_efforts"] = list(limb["joint_efforts"])
            if limb["sole_height"] == 0.0:
                del limb["sole_height"]
            if limb["ankle"] is None:
                del limb["ankle"]
            else:
                limb["ankle"]["axes"] = [list(row) for row in limb["ankle"]["axes"]]
            if limb["sole_polygon"] is None:
                del limb["sole_polygon"]
            else:
                limb["sole_polygon"] = [list(v) for v in limb["sole_polygon"]]
            if limb["root_reference"] is None:
                del limb["root_reference"]
            else:
                limb["root_reference"] = [list(row) for row in limb["root_reference"]]
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RobotModel:
        try:
            if data.get("schema", ROBOT_SCHEMA) != ROBOT_SCHEMA:
                raise InvalidRobotError(f"robot schema {data.get('schema')!r} is not {ROBOT_SCHEMA!r}")
            t = data["torso"]
            torso = Torso(float(t["mass"]), _vec3(t["inertia"]), _vec3(t["com_offset"]))
            limbs = {}
            for name, d in data["limbs"].items():
                limbs[name] = Limb(
                    name=str(d["name"]),
                    root_offset=_vec3(d["root_offset"]),
                    upper=Segment(**{k: float(v) for k, v in d["upper"].items()}),
                    lower=Segment(**{k: float(v) for k, v in d["lower"].items()}),
                    root_pitch=JointRange(**d["root_pitch"]),
                    root_roll=JointRange(**d["root_roll"]),
                    root_yaw=JointRange(**d["root_yaw"]),
                    middle=JointRange(**d["middle"]),
                    torque_limit=float(d["torque_limit"]),
                    end_effector=d["end_effector"],
                    patch_half_width=float(d["patch_half_width"]),
                    middle_joint_points=d["middle_joint_points"],
                    segment_radius=float(d.get("segment_radius", 0.0)),
                    min_surface_angle=float(d.get("min_surface_angle", 0.0)),
                    root_order=tuple(str(r) for r in d.get("root_order", DEFAULT_ORDER)),  # type: ignore[arg-type]
                    joint_efforts=_efforts(d.get("joint_efforts")),
                    sole_height=float(d.get("sole_height", 0.0)),
                    ankle=_ankle_or_none(d.get("ankle")),
                    sole_polygon=_polygon_or_none(d.get("sole_polygon")),
                    root_reference=_rotation_or_none(d.get("root_reference")),
                )
            return cls(
                name=str(data["name"]),
                torso=torso,
                limbs=limbs,
                height=float(data["height"]),
                gravity=float(data.get("gravity", GRAVITY)),
                notes=dict(data.get("notes", {})),
            )
        except (KeyError, TypeError) as exc:
            raise InvalidRobotError(f"robot JSON is missing or mistypes a field: {exc!r}") from exc


def _validate_root(limb: Limb) -> None:
    """The root order is a Tait–Bryan order (its middle range inside ±pi/2) or a proper Euler order (its middle
    range on one side of 0, inside [-pi, pi]); the reference frame a rotation."""
    name, order = limb.name, limb.root_order
    if not is_root_order(order):
        raise InvalidRobotError(
            f"{name}.root_order {order!r} must be a permutation of ('pitch', 'roll', 'yaw') or a proper Euler "
            "order (a, b, a)"
        )
    middle = order_keys(order)[1]
    rng, text = limb.ranges[middle], "-".join(order)
    if is_proper(order):
        if rng.lower < 0 < rng.upper:
            raise InvalidRobotError(
                f"{name}.{middle} [{rng.lower:.3f}, {rng.upper:.3f}] crosses 0: the middle angle of the proper "
                f"Euler order {text} must keep one sign (0 is its singular configuration)"
            )
        if rng.lower < -math.pi or rng.upper > math.pi:
            raise InvalidRobotError(
                f"{name}.{middle} [{rng.lower:.3f}, {rng.upper:.3f}] leaves [-pi, pi]: the middle angle of the "
                f"proper Euler order {text} is read in (0, pi] or [-pi, 0) (its cosine and the sign of its sine)"
            )
    elif not -math.pi / 2 < rng.lower < rng.upper < math.pi / 2:
        raise InvalidRobotError(f"{name}.{middle} must lie inside (-pi/2, pi/2) (the middle angle of {text})")
    if limb.root_reference is not None:
        N = np.asarray(limb.root_reference, dtype=float)
        if N.shape != (3, 3) or not np.allclose(N @ N.T, np.eye(3), atol=1e-9) or np.linalg.det(N) < 0:
            raise InvalidRobotError(f"{name}.root_reference must be a rotation (3 orthonormal rows, right-handed)")


def _validate_ankle(limb: Limb) -> None:
    """A foot's ankle reach: a foot's, each range nonempty, the roll inside (-pi/2, pi/2) (its sine is bounded),
    the pitch narrower than pi (a half-plane pair), the axes a rotation."""
    ankle, name = limb.ankle, limb.name
    if ankle is None:
        return
    if limb.end_effector != "foot":
        raise InvalidRobotError(f"{name}: an ankle reach is a foot's")
    pitch, roll = ankle.pitch, ankle.roll
    if not (pitch.lower < pitch.upper and pitch.upper - pitch.lower < math.pi):
        raise InvalidRobotError(f"{name}.ankle.pitch must be a range narrower than pi [rad], got {pitch}")
    if not -math.pi / 2 < roll.lower < roll.upper < math.pi / 2:
        raise InvalidRobotError(f"{name}.ankle.roll must lie inside (-pi/2, pi/2) [rad], got {roll}")
    axes = np.asarray(ankle.axes, dtype=float)
    if axes.shape != (3, 3) or not np.allclose(axes @ axes.T, np.eye(3), atol=1e-9) or np.linalg.det(axes) < 0:
        raise InvalidRobotError(f"{name}.ankle.axes must be a rotation (3 orthonormal rows, right-handed)")


def _rotation_or_none(d: Any) -> tuple[tuple[float, float, float], ...] | None:
    return None if d is None else tuple(_vec3(row) for row in d)


def _polygon_or_none(d: Any) -> tuple[tuple[float, float], ...] | None:
    if d is None:
        return None
    return tuple((float(v[0]), float(v[1])) for v in d)


def polygon_holds_origin(vertices: Sequence[tuple[float, float]]) -> bool:
    """Whether the origin lies strictly left of every edge of the polygon `vertices` (3 or more, counter-clockwise
    (x, y)): inside a convex one."""
    p = np.asarray(vertices, dtype=float)
    e = np.roll(p, -1, axis=0) - p
    return len(p) >= 3 and bool(np.all(e[:, 0] * -p[:, 1] - e[:, 1] * -p[:, 0] > 0))


def _validate_sole_polygon(limb: Limb) -> None:
    """A foot's support polygon: with an ankle reach, 3 or more vertices, convex and counter-clockwise, the
    contact point strictly inside."""
    poly, name = limb.sole_polygon, limb.name
    if poly is None:
        return
    if limb.ankle is None:
        raise InvalidRobotError(f"{name}.sole_polygon needs the foot's frame: give the limb its ankle reach")
    pts = np.asarray(poly, dtype=float)
    if pts.ndim != 2 or pts.shape[0] < 3 or pts.shape[1] != 2 or not np.all(np.isfinite(pts)):
        raise InvalidRobotError(f"{name}.sole_polygon needs 3 or more finite (x, y) vertices [m]")
    edges = np.roll(pts, -1, axis=0) - pts
    turns = edges[:, 0] * np.roll(edges, -1, axis=0)[:, 1] - edges[:, 1] * np.roll(edges, -1, axis=0)[:, 0]
    if not (np.all(turns > 0) and polygon_holds_origin(poly)):
        raise InvalidRobotError(
            f"{name}.sole_polygon must be convex and counter-clockwise with the contact point strictly inside"
        )


def _ankle_or_none(d: Any) -> AnkleReach | None:
    if d is None:
        return None
    axes = tuple(_vec3(row) for row in d.get("axes", IDENTITY_AXES))
    return AnkleReach(JointRange(**d["pitch"]), JointRange(**d["roll"]), axes)  # type: ignore[arg-type]


def _vec3(v: Any) -> tuple[float, float, float]:
    arr = np.asarray(v, dtype=float).reshape(-1)
    if arr.shape != (3,):
        raise InvalidRobotError(f"expected 3 numbers, got {v!r}")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


def _efforts(v: Any) -> tuple[float, float, float, float] | None:
    if v is None:
        return None
    arr = np.asarray(v, dtype=float).reshape(-1)
    if arr.shape != (4,):
        raise InvalidRobotError(f"joint_efforts needs 4 numbers (root pitch, roll, yaw, middle), got {v!r}")
    return (float(arr[0]), float(arr[1]), float(arr[2]), float(arr[3]))


def validate_robot(robot: RobotModel) -> None:
    """Raise `InvalidRobotError` naming the field at fault."""
    if set(robot.limbs) != set(LIMB_NAMES):
        raise InvalidRobotError(f"a robot needs exactly the limbs {LIMB_NAMES}, got {sorted(robot.limbs)}")
    if not (robot.height > 0 and robot.gravity > 0):
        raise InvalidRobotError("height and gravity must be positive")
    if robot.torso.mass <= 0 or min(robot.torso.inertia) <= 0:
        raise InvalidRobotError("torso mass and inertia must be positive")
    for name, limb in robot.limbs.items():
        if limb.name != name:
            raise InvalidRobotError(f"limb stored under {name!r} is named {limb.name!r}")
        for seg_name, seg in (("upper", limb.upper), ("lower", limb.lower)):
            if seg.length <= 0 or seg.mass <= 0 or seg.inertia <= 0 or not 0 <= seg.com_ratio <= 1:
                raise InvalidRobotError(
                    f"{name}.{seg_name}: length, mass and inertia must be > 0 and com_ratio in [0, 1], got {seg}"
                )
        for jname, rng in limb.ranges.items():
            if not rng.lower < rng.upper:
                raise InvalidRobotError(f"{name}.{jname}: lower {rng.lower} must be below upper {rng.upper}")
            wide = is_proper(limb.root_order) and jname in order_keys(limb.root_order)[::2]
            if wide and rng.upper - rng.lower >= 2 * math.pi:
                raise InvalidRobotError(
                    f"{name}.{jname}: range width {rng.upper - rng.lower:.3f} rad must be below 2 pi"
                )
            if rng.upper - rng.lower >= math.pi and not wide:
                raise InvalidRobotError(
                    f"{name}.{jname}: range width {rng.upper - rng.lower:.3f} rad must be below pi; "
                    "joint limits are encoded as two half-plane constraints on (sin, cos)"
                )
        _validate_root(limb)
        if limb.torque_limit <= 0:
            raise InvalidRobotError(f"{name}.torque_limit must be positive")
        efforts = limb.joint_efforts
        if efforts is not None and (len(efforts) != 4 or not all(math.isfinite(e) and e > 0 for e in efforts)):
            raise InvalidRobotError(f"{name}.joint_efforts must be 4 positive finite numbers, got {efforts!r}")
        if limb.end_effector not in ("foot", "hand"):
            raise InvalidRobotError(f"{name}.end_effector must be 'foot' or 'hand'")
        if limb.end_effector == "foot" and limb.patch_half_width <= 0:
            raise InvalidRobotError(f"{name}: a foot needs patch_half_width > 0")
        if not (math.isfinite(limb.sole_height) and limb.sole_height >= 0):
            raise InvalidRobotError(f"{name}.sole_height must be >= 0 [m], got {limb.sole_height!r}")
        if limb.sole_height > 0 and limb.end_effector != "foot":
            raise InvalidRobotError(f"{name}: sole_height is a foot's ankle height; a hand has none")
        _validate_ankle(limb)
        _validate_sole_polygon(limb)
        if limb.segment_radius < 0 or not 0 <= limb.min_surface_angle < math.pi / 2:
            raise InvalidRobotError(f"{name}: segment_radius must be >= 0 and min_surface_angle in [0, pi/2)")
        if limb.middle_joint_points not in ("forward", "backward"):
            raise InvalidRobotError(f"{name}.middle_joint_points must be 'forward' or 'backward'")


def robot_fingerprint(robot: RobotModel) -> str:
    """SHA-256 (hex) of the robot's physical parameters: `to_dict()` without its free-text `notes`, as canonical
    JSON (sorted keys, floats as Python writes them). Equal fingerprints mean the same masses, lengths [m],
    ranges [rad] and limits; a dataset or a checkpoint records it to refuse another robot."""
    parts = (robot.name, robot.torso, tuple(robot.limbs.items()), robot.height, robot.gravity)
    cached = robot.__dict__.get("_fingerprint")  # a cache beside the fields: the parts are frozen but `limbs` is
    if cached is not None and _same_parts(cached[0], parts):  # a dict, whose entries could be swapped
        return cached[1]
    data = {k: v for k, v in robot.to_dict().items() if k != "notes"}
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)
    digest = hashlib.sha256(text.encode()).hexdigest()
    robot.__dict__["_fingerprint"] = (parts, digest)
    return digest


def _same_parts(a: tuple[Any, ...], b: tuple[Any, ...]) -> bool:
    """The same objects (the fingerprint's cache key): frozen parts, compared by identity."""
    (name_a, torso_a, limbs_a, *rest_a), (name_b, torso_b, limbs_b, *rest_b) = a, b
    return (
        name_a == name_b
        and torso_a is torso_b
        and rest_a == rest_b
        and len(limbs_a) == len(limbs_b)
        and all(na == nb and la is lb for (na, la), (nb, lb) in zip(limbs_a, limbs_b, strict=True))
    )


def coman() -> RobotModel:
    """A COMAN-like humanoid: 30.0 kg, 0.95 m, 40 N·m joint torque limits (the paper's Sec. III numbers).

    The paper gives only mass ≈ 30 kg, height ≈ 1 m and the 40 N·m torque limit. Everything else here is
    an approximation chosen for this project from COMAN's published overall proportions (≈ 0.95 m tall,
    thigh ≈ 0.226 m, shank ≈ 0.201 m, hip spacing ≈ 0.146 m) and human-like mass ratios; it is documented
    field by field in `notes`, not measured on the robot.
    """
    leg_upper = Segment(length=0.226, mass=2.6, com_ratio=0.40, inertia=0.012)
    leg_lower = Segment(length=0.201, mass=1.9, com_ratio=0.45, inertia=0.008)
    arm_upper = Segment(length=0.160, mass=1.1, com_ratio=0.45, inertia=0.0025)
    arm_lower = Segment(length=0.190, mass=0.8, com_ratio=0.45, inertia=0.0024)

    def leg(name: str, side: float) -> Limb:
        return Limb(
            name=name,
            root_offset=(0.0, side * 0.073, 0.0),
            upper=leg_upper,
            lower=leg_lower,
            root_pitch=JointRange(-2.0, 0.5),
            root_roll=JointRange(-0.6, 0.35) if side < 0 else JointRange(-0.35, 0.6),
            root_yaw=JointRange(-0.8, 0.8),
            middle=JointRange(0.0, 2.2),
            torque_limit=40.0,
            end_effector="foot",
            patch_half_width=0.05,
            middle_joint_points="forward",
            segment_radius=0.03,
            min_surface_angle=MIN_SURFACE_ANGLE,
        )

    def arm(name: str, side: float) -> Limb:
        return Limb(
            name=name,
            root_offset=(0.0, side * 0.155, 0.30),
            upper=arm_upper,
            lower=arm_lower,
            root_pitch=JointRange(-2.8, 0.3),
            root_roll=JointRange(-1.4, 0.3) if side < 0 else JointRange(-0.3, 1.4),
            root_yaw=JointRange(-1.5, 1.5),
            middle=JointRange(-2.2, 0.0),
            torque_limit=40.0,
            end_effector="hand",
            patch_half_width=0.0,
            middle_joint_points="backward",
            segment_radius=0.02,
            min_surface_angle=MIN_SURFACE_ANGLE,
        )

    notes = {
        "source": "Faraji & Ijspeert 2017 give only total mass ~30 kg, height ~1 m and 40 N·m torque limits; "
        "all other numbers are this project's approximations of COMAN (not measured).",
        "torso": "pelvis+trunk+head lumped: 17.2 kg, box-like inertia of 0.20x0.30x0.45 m, CoM 0.16 m above the "
        "pelvis centre",
        "legs": "thigh 0.226 m / 2.6 kg, shank 0.201 m / 1.9 kg (foot mass lumped into the shank), hip spacing 0.146 m",
        "arms": "upper arm 0.160 m / 1.1 kg, forearm+hand 0.190 m / 0.8 kg, shoulders 0.31 m apart, 0.30 m above "
        "the pelvis",
        "feet": "square sole of half-width 0.05 m (COMAN's sole is about 0.20 x 0.10 m)",
        "ranges": "approximate human-like ranges, each narrower than pi (see validate_robot)",
        "clearance": "segment capsules of radius 0.03 m (legs) / 0.02 m (arms); lower segments keep >= 20 deg from "
        "a contact surface, so that a segment of that thickness clears it (eq. 15 with a margin)",
    }
    return RobotModel(
        name="coman",
        torso=Torso(mass=17.2, inertia=(0.42, 0.35, 0.19), com_offset=(0.0, 0.0, 0.16)),
        limbs={
            "rleg": leg("rleg", -1.0),
            "lleg": leg("lleg", 1.0),
            "rarm": arm("rarm", -1.0),
            "larm": arm("larm", 1.0),
        },
        height=0.95,
        notes=notes,
    )
