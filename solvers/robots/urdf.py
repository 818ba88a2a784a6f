"""`RobotModel` from a humanoid's URDF, read with pinocchio, and what the lumping loses.

At a reference configuration (every joint at 0 unless the mapping file says otherwise):

* each limb's chain is found (`solvers.robots.limbs`); its root point is where the two root axes next to the
  upper segment cross (the midpoint of their common perpendicular), its middle point is the root point's
  projection onto the middle joint's axis, its end point is the sole (legs: a frame named like a sole, at
  the height of the foot's lowest collision point, else that lowest point below the ankle) or the hand (arms: a
  frame named like a hand, else the wrist);
* the bodies moved by the root joints but not by the middle joint form the upper segment; the middle joint's
  whole subtree (ankle, foot, wrist, hand, gripper, locked) forms the lower segment; everything else (pelvis,
  waist, trunk, head, locked at the reference) forms the torso. Masses, CoMs and inertias are summed exactly
  (pinocchio's spatial inertias at the reference);
* the torso frame (x forward, y left, z up) is the URDF's root link frame with its axes renamed so that the
  left hip lies along +y and the hips above the ankles along +z (identity for REP 103 files); the base point
  is the midpoint of the two hip root points;
* joint ranges in the model's conventions (solvers.robots.model): a model angle (pitch, roll, yaw, middle) is the
  geometric angle at the reference plus the angle of the URDF joint whose axis is that one at the reference
  (with the axis's sign), so its range is the URDF range shifted; exact when the other root joints sit at the
  reference, whatever the URDF's axis order. A root axis that no joint has at the reference (the Talos
  shoulder is yaw-roll-yaw at q = 0) takes the bounding box of the model angles over the URDF's root ranges
  (sampled, in the URDF's own order). Then every range is fitted to the NLP (`geometry.fit_range`).

What the model cannot hold is kept as numbers in `UrdfRobot.fidelity` (one row per segment) and the file's
defects in `UrdfRobot.defects`. Units: [m], [kg], [kg·m²], [rad] unless a field name says deg.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from solvers.errors import InvalidRobotError
from solvers.robots.ankles import AnkleFit, fit_ankle, sole_axes
from solvers.robots.euler import is_proper, order_keys
from solvers.robots.geometry import axis_role, closest_point_of_lines, distance_to_line, fit_range
from solvers.robots.joints import UrdfLimb, urdf_limb
from solvers.robots.limbs import (
    END_LINK_WORDS,
    LimbChain,
    RobotMapping,
    chains_from_names,
    check_chain,
    limb_kind,
    read_mapping,
)
from solvers.robots.lumping import lump_segment, lump_torso
from solvers.robots.model import (
    LIMB_NAMES,
    MIN_SURFACE_ANGLE,
    JointRange,
    Limb,
    RobotModel,
    Segment,
    polygon_holds_origin,
)
from solvers.robots.soles import sole_defect_detail, sole_flatness
from solvers.robots.urdf_xml import Defect, find_defects, primitive_points, read_links

SOLE_BAND = 0.001  # [m] collision points this close above the lowest one make up the sole (a sphere's
# bottom point, not its equator: with 5 mm the G1's 5 mm corner spheres widened its sole by their radius)
DEFAULT_SOLE_HALF_WIDTH = 0.05  # [m] when the foot has no collision primitives (meshes are not read)
SEGMENT_RADIUS = {"leg": 0.03, "arm": 0.02}  # [m] capsule radii (not read from the URDF; coman()'s values)
REVOLUTE = ("RX", "RY", "RZ", "RevoluteUnaligned", "RUBX", "RUBY", "RUBZ", "RevoluteUnboundedUnaligned")


@dataclass(frozen=True)
class UrdfRobot:
    """A robot read from a URDF: the lumped `model`, per-limb facts, the fidelity table (one row per segment:
    what the lumping loses, as numbers), the file's defects, the reference configuration and the locked
    joints [rad], the URDF's own total mass [kg] (sum of its `<mass>` tags), the torso frame's axes e1, e2, e3
    (rows) in the URDF's root link frame, and the base point (the model's b) in the torso frame [m], whose
    origin is the root link's. Every position and axis here is in the torso frame."""

    model: RobotModel
    source: str
    limbs: dict[str, UrdfLimb]
    fidelity: list[dict[str, Any]]
    defects: list[Defect]
    reference: dict[str, float]
    locked: dict[str, float]
    urdf_mass: float
    torso_axes: tuple[tuple[float, float, float], ...] = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    base_point: tuple[float, float, float] = (0.0, 0.0, 0.0)
    notes: dict[str, str] = field(default_factory=dict)
    sole_polygons: dict[str, tuple[tuple[float, float], ...]] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out["model"] = self.model.to_dict()
        return {"schema": "mol_env.urdf_robot/1", **out}


def _pinocchio() -> Any:
    try:
        import pinocchio
    except ImportError:
        raise InvalidRobotError("reading a URDF needs pinocchio: pip install -e '.[robots]' (package pin)") from None
    return pinocchio


def _kind(joint: Any) -> str:
    return joint.shortname().removeprefix("JointModel")


def _local_axis(joint: Any) -> np.ndarray:
    kind = _kind(joint)
    if kind in ("RevoluteUnaligned", "RevoluteUnboundedUnaligned"):
        return np.asarray(joint.extract().axis, dtype=float)
    return np.eye(3)["XYZ".index(kind[-1])]


def _reference_q(pin: Any, model: Any, mapping: RobotMapping) -> tuple[np.ndarray, dict[str, float]]:
    q = pin.neutral(model)
    reference = {model.names[j]: 0.0 for j in range(1, model.njoints) if model.joints[j].nv == 1}
    for name, value in mapping.reference.items():
        if not model.existJointName(name) or model.joints[model.getJointId(name)].nv != 1:
            raise InvalidRobotError(f"mapping reference: {name!r} is not a 1-DOF joint of the URDF")
        joint = model.joints[model.getJointId(name)]
        if joint.nq == 1:
            q[joint.idx_q] = value
        else:
            q[joint.idx_q : joint.idx_q + 2] = (math.cos(value), math.sin(value))
        reference[name] = value
    return q, reference


def robot_from_urdf(
    path: str | Path, mapping: str | Path | None = None, name: str | None = None, ankle: bool = True
) -> UrdfRobot:
    """Read the URDF at `path` (and the limb mapping file, if any) into a lumped `UrdfRobot`.
    `InvalidRobotError` names the file, limb and joints when the robot does not fit the model.

    `ankle`: each leg's lower segment ends at its ankle (where its last two end axes cross) and the model
    carries the ankle's height above the sole (`Limb.sole_height`, along the sole's normal at the reference),
    so that a flat sole puts its ankle above the contact point (the default, as `load_urdf_robot`'s); False folds
    the ankle-to-sole height into the lower segment (it runs from the knee to the sole), as before the field
    existed."""
    pin = _pinocchio()
    path = Path(path)
    try:
        model = pin.buildModelFromUrdf(str(path))
    except (RuntimeError, ValueError) as exc:
        raise InvalidRobotError(f"pinocchio cannot read URDF {path}: {exc}") from None
    robot_mapping = read_mapping(Path(mapping) if mapping is not None else None)
    data = model.createData()
    q, reference = _reference_q(pin, model, robot_mapping)
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)

    chains = _find_chains(model, robot_mapping)
    torso_axes = _torso_axes(model, data, chains)
    to_torso = pin.SE3(torso_axes.T, np.zeros(3))  # every placement from here on is in the torso frame
    for j in range(model.njoints):
        data.oMi[j] = to_torso * data.oMi[j]
    for f in range(len(model.frames)):
        data.oMf[f] = to_torso * data.oMf[f]

    def inertia_of(joints: set[int]) -> Any:
        total = pin.Inertia.Zero()
        for j in sorted(joints):
            total = total + data.oMi[j].act(model.inertias[j])
        return total

    links = read_links(path)
    geo = {limb: _limb_geometry(pin, model, data, links, chain, ankle) for limb, chain in chains.items()}
    base = 0.5 * (geo["rleg"]["root"] + geo["lleg"]["root"])
    limbs, urdf_limbs, fidelity, in_limbs = {}, {}, [], set()
    ankle_notes: dict[str, str] = {}
    sole_polygons: dict[str, tuple[tuple[float, float], ...]] = {}
    for limb, chain in chains.items():
        jid = [model.getJointId(j) for j in chain.joints]
        lower_ids = set(model.subtrees[jid[3]])
        upper_ids = set(model.subtrees[jid[0]]) - lower_ids
        in_limbs |= set(model.subtrees[jid[0]])
        g = geo[limb]
        upper, fid_u = lump_segment(inertia_of(upper_ids), g["root"], g["middle"])
        lower, fid_l = lump_segment(inertia_of(lower_ids), g["middle"], g["lower_end"])
        urdf_limbs[limb] = urdf_limb(model, chain, g, robot_mapping.ranges.get(limb, {}), reference)
        fit = _ankle_fit(pin, model, q, torso_axes.T, chain, g) if g["sole_height"] > 0 else None
        limbs[limb] = _limb(model, limb, chain, g, base, upper, lower, urdf_limbs[limb], fit)
        fidelity.append({"segment": f"{limb}.upper", **fid_u, **g["fid_upper"]})
        ankle_row = {} if fit is None else {"ankle_fit_miss_rad": fit.miss_rad}
        fidelity.append({"segment": f"{limb}.lower", **fid_l, **g["fid_lower"], **ankle_row})
        if fit is not None and fit.reason:
            ankle_notes[limb] = fit.reason
        polygon = _foot_polygon(urdf_limbs[limb].sole_polygon, fit, g) if limb_kind(limb) == "leg" else None
        if polygon is not None:
            sole_polygons[limb] = polygon
    torso_ids = set(range(model.njoints)) - in_limbs
    torso, fid_t = lump_torso(inertia_of(torso_ids), base)
    locked = {model.names[j]: reference.get(model.names[j], 0.0) for j in sorted(torso_ids - {0})}
    locked |= {
        model.names[j]: reference.get(model.names[j], 0.0)
        for limb, chain in chains.items()
        for j in set(model.subtrees[model.getJointId(chain.joints[-1])]) - {model.getJointId(chain.joints[-1])}
    }
    fidelity.append({"segment": "torso", **fid_t, "locked_joints": len(locked)})

    tops = [data.oMf[f].translation[2] for f in range(len(model.frames))]
    tops += [data.oMi[j].act(model.inertias[j]).lever[2] for j in range(model.njoints)]
    bottom = min(geo["rleg"]["end"][2], geo["lleg"]["end"][2])
    robot_name = name or path.stem
    notes = _notes(path, urdf_limbs, locked, ankle)
    if ankle_notes:
        notes["ankles"] = "no ankle reach: " + "; ".join(f"{n}: {why}" for n, why in ankle_notes.items())
    robot = RobotModel(name=robot_name, torso=torso, limbs=limbs, height=float(max(tops) - bottom), notes=notes)

    def placement(link: str) -> tuple[np.ndarray, np.ndarray] | None:
        if not model.existFrame(link, pin.FrameType.BODY):
            return None
        oMf = data.oMf[model.getFrameId(link, pin.FrameType.BODY)]
        return oMf.rotation, oMf.translation

    defects = find_defects(links, placement) + sole_defects(pin, model, data, links, chains)
    axes = tuple(tuple(float(v) for v in row) for row in torso_axes.T)
    return UrdfRobot(
        robot,
        str(path),
        urdf_limbs,
        fidelity,
        defects,
        reference,
        locked,
        links.total_mass,
        axes,  # type: ignore[arg-type]
        (float(base[0]), float(base[1]), float(base[2])),
        notes,
        sole_polygons,
    )


def with_sole_polygons(urdf: UrdfRobot) -> RobotModel:
    """`urdf.model` with each leg's support polygon for the CoP (`Limb.sole_polygon`, from the file's sole in the
    foot's frame; legs with an ankle reach only). Off by default: measured on the Talos (docs/robots-ankle.md),
    the polygon's optimum puts a CoP at its edge and the model-to-robot gap then leaves the real robot's outside
    (pick_object on flat soles falls, 5 mm outside), where the square inscribed at any yaw holds."""
    limbs = dict(urdf.model.limbs)
    for name, polygon in urdf.sole_polygons.items():
        limbs[name] = replace(limbs[name], sole_polygon=polygon)
    return urdf.model.with_changes(limbs=limbs)


def _find_chains(model: Any, mapping: RobotMapping) -> dict[str, LimbChain]:
    """Each limb's chain, from the mapping or the joint names, checked against the kinematic tree."""
    movable = {model.names[j] for j in range(1, model.njoints) if _kind(model.joints[j]) in REVOLUTE}
    parent_of = {}
    for j in range(1, model.njoints):
        p = model.parents[j]
        while p > 0 and model.names[p] not in movable:
            p = model.parents[p]
        parent_of[model.names[j]] = model.names[p] if p > 0 else None
    ordered = [model.names[j] for j in range(1, model.njoints) if model.names[j] in movable]
    chains = {}
    for limb in LIMB_NAMES:
        chain = mapping.chains.get(limb) or chains_from_names(limb, ordered)
        check_chain(chain, parent_of, movable)
        chains[limb] = chain
    for (a, ca), (b, cb) in itertools.combinations(chains.items(), 2):
        sa = set(model.subtrees[model.getJointId(ca.root[0])])
        sb = set(model.subtrees[model.getJointId(cb.root[0])])
        if sa & sb:
            raise InvalidRobotError(f"limbs {a} and {b} share joints: {a} starts at {ca.root[0]}, {b} at {cb.root[0]}")
    return chains


def _torso_axes(model: Any, data: Any, chains: dict[str, LimbChain]) -> np.ndarray:
    """The torso frame's axes (columns e1 forward, e2 left, e3 up) in the root link's frame: e2 the root link
    axis nearest to the direction from the right hip to the left hip, e3 the one nearest to the direction from
    the ankles up to the hips, e1 = e2 × e3 (REP 103 frames give the identity; iCub's root link, x backward and
    y right, does not)."""

    def origin(name: str) -> np.ndarray:
        return data.oMi[model.getJointId(name)].translation

    hips = {leg: origin(chains[leg].root[0]) for leg in ("rleg", "lleg")}
    ankles = {leg: origin(chains[leg].joints[-1]) for leg in ("rleg", "lleg")}
    lateral = hips["lleg"] - hips["rleg"]
    up = hips["lleg"] + hips["rleg"] - ankles["lleg"] - ankles["rleg"]

    def snap(v: np.ndarray) -> np.ndarray:
        k = int(np.argmax(np.abs(v)))
        return np.eye(3)[k] * np.sign(v[k])

    e2, e3 = snap(lateral), snap(up)
    if abs(float(e2 @ e3)) > 0.5:
        raise InvalidRobotError(
            f"the hips ({chains['rleg'].root[0]}, {chains['lleg'].root[0]}) lie along the legs at the reference; "
            "cannot tell the torso's lateral axis from its vertical one"
        )
    return np.column_stack([np.cross(e2, e3), e2, e3])


def _axis_line(model: Any, data: Any, name: str) -> tuple[np.ndarray, np.ndarray]:
    j = model.getJointId(name)
    oMi = data.oMi[j]
    axis = oMi.rotation @ _local_axis(model.joints[j])
    return oMi.translation.copy(), axis / np.linalg.norm(axis)


def _limb_geometry(
    pin: Any, model: Any, data: Any, links: Any, chain: LimbChain, ankle_model: bool = False
) -> dict[str, Any]:
    """Root, middle and end points [m] in the torso frame, the lower segment's end (the ankle with
    `ankle_model`, for a leg with end joints, else the end point) and the sole's height below it along the
    sole's normal [m] (0 without), the model's y1, and the joint offsets it loses."""
    lines = {j: _axis_line(model, data, j) for j in chain.joints}
    (p1, d1), (p2, d2) = lines[chain.root[1]], lines[chain.root[2]]
    root = closest_point_of_lines(p1, d1, p2, d2)
    if root is None:
        root = p2
    pm, dm = lines[chain.middle]
    middle = pm + dm * float((root - pm) @ dm)
    y1 = dm * (1.0 if dm[1] >= 0 else -1.0)
    if abs(dm[1]) < math.cos(math.radians(45)):
        raise InvalidRobotError(
            f"{chain.limb}: the middle joint {chain.middle} turns about {np.round(dm, 3).tolist()} at the reference, "
            "not about the torso's lateral axis; a knee or elbow must be lateral"
        )
    ankle = _end_joint_point(lines, chain)
    end, end_link, sole, support = _end_point(pin, model, data, links, chain, ankle if ankle is not None else pm)
    if np.linalg.norm(middle - root) < 1e-3 or np.linalg.norm(end - middle) < 1e-3:
        raise InvalidRobotError(f"{chain.limb}: a segment of {list(chain.joints)} has no length at the reference")
    root_offsets = [distance_to_line(root, *lines[j]) for j in chain.root]
    end_offset = 0.0  # the last two end axes do not cross by twice the crossing point's distance from either
    if len(chain.end) >= 2 and ankle is not None:
        end_offset = 2 * distance_to_line(ankle, *lines[chain.end[-1]])
    out_of_plane = abs(float((end - middle) @ y1))
    fid_upper = {
        "root_axis_offset_m": max(root_offsets),
        "root_axis_tilt_deg": max(axis_role(lines[j][1])[2] for j in chain.root),
        "middle_joint_offset_m": float(np.linalg.norm(pm - middle)),
    }
    fid_lower = {
        "end_out_of_plane_m": out_of_plane,
        "end_axis_offset_m": end_offset,
        "middle_axis_tilt_deg": axis_role(dm)[2],
    }
    end_z = _end_z(pin, model, data, chain, end_link)
    lower_end, sole_height = end, 0.0
    if limb_kind(chain.limb) == "leg":
        fid_lower["sole_below_ankle_m"] = float(np.linalg.norm(end - (ankle if ankle is not None else pm)))
        if ankle_model and ankle is not None:
            drop = ankle - end
            sole_height = float(drop @ end_z)
            fid_lower["sole_offset_m"] = float(np.linalg.norm(drop - end_z * sole_height))  # dropped: not along n
            lower_end = ankle
            if sole_height <= 0:
                raise InvalidRobotError(f"{chain.limb}: the ankle of {list(chain.end)} is not above the sole")
    return {
        "root": root,
        "middle": middle,
        "end": end,
        "lower_end": lower_end,
        "sole_height": sole_height,
        "y1": y1,
        "lines": lines,
        "end_link": end_link,
        "sole": sole,
        "sole_support": support,
        "end_z": end_z,
        "fid_upper": fid_upper,
        "fid_lower": fid_lower,
    }


def _end_z(pin: Any, model: Any, data: Any, chain: LimbChain, end_link: str) -> np.ndarray:
    """The z axis of the end link (else of the last chain joint's body) in the torso frame: the sole's normal."""
    if end_link:
        return data.oMf[model.getFrameId(end_link)].rotation[:, 2].copy()
    return data.oMi[model.getJointId(chain.joints[-1])].rotation[:, 2].copy()


def _end_joint_point(lines: dict[str, tuple[np.ndarray, np.ndarray]], chain: LimbChain) -> np.ndarray | None:
    """The ankle or wrist centre: where the last two end axes cross, the last end joint's origin if they do not
    (or there is one), None without end joints."""
    if not chain.end:
        return None
    if len(chain.end) >= 2:
        (pa, da), (pb, db) = lines[chain.end[-2]], lines[chain.end[-1]]
        crossing = closest_point_of_lines(pa, da, pb, db)
        if crossing is not None:
            return crossing
    return lines[chain.end[-1]][0]


def sole_band(pin: Any, model: Any, data: Any, links: Any, chain: LimbChain) -> tuple[np.ndarray | None, list[str]]:
    """(The collision points of a leg's foot within `SOLE_BAND` of the lowest one, rows in the torso frame at
    the reference [m], None when the foot has none; the links they are on). The foot: the links fixed to the
    body of the chain's last joint."""
    last = model.getJointId(chain.joints[-1])
    points, names = [], []
    for f in model.frames:
        if f.type != pin.FrameType.BODY or f.parentJoint != last or not links.collisions.get(f.name):
            continue
        oMf = data.oMf[model.getFrameId(f.name, pin.FrameType.BODY)]
        names.append(f.name)
        for prim in links.collisions[f.name]:
            points.append(primitive_points(prim) @ oMf.rotation.T + oMf.translation)
    if not points:
        return None, names
    pts = np.vstack(points)
    return pts[pts[:, 2] <= pts[:, 2].min() + SOLE_BAND], names


def sole_defects(pin: Any, model: Any, data: Any, links: Any, chains: dict[str, LimbChain]) -> list[Defect]:
    """A `sole_not_flat` defect per foot whose sole band is not flat (`solvers.robots.soles`)."""
    out = []
    for limb, chain in chains.items():
        if limb_kind(limb) != "leg":
            continue
        band, names = sole_band(pin, model, data, links, chain)
        if band is None:
            continue
        flatness = sole_flatness(band)
        if not flatness.flat:
            out.append(Defect("sole_not_flat", tuple(names), flatness.spread_m, sole_defect_detail(flatness)))
    return out


def _end_point(
    pin: Any, model: Any, data: Any, links: Any, chain: LimbChain, ankle: np.ndarray
) -> tuple[np.ndarray, str, tuple[float, float, float, float] | None, tuple[Any, Any]]:
    """(end point, end link, sole rectangle, (half-width of the largest square around the end point inside the
    sole's support polygon, that polygon)) of a limb: see the module docstring."""
    last = model.getJointId(chain.joints[-1])
    subtree = set(model.subtrees[last])
    bodies = [f for f in model.frames if f.type == pin.FrameType.BODY and f.parentJoint in subtree]
    attached = [f for f in bodies if f.parentJoint == last]
    words = END_LINK_WORDS[limb_kind(chain.limb)]
    if chain.end_link:
        if not model.existFrame(chain.end_link):
            raise InvalidRobotError(f"{chain.limb}: end_link {chain.end_link!r} is not a link of the URDF")
        named = [model.frames[model.getFrameId(chain.end_link)]]
    else:
        named = [f for w in words for f in (attached + bodies) if w in f.name.lower()]
    sole, support = None, (None, None)
    if limb_kind(chain.limb) == "leg":
        band, _ = sole_band(pin, model, data, links, chain)
        if named:
            end = data.oMf[model.getFrameId(named[0].name)].translation.copy()
            if band is not None:  # the sole frame's x, y on the collision sole (the Talos box file's: 3.0 mm below)
                end[2] = float(band[:, 2].min())
        elif band is not None:
            end = np.array([ankle[0], ankle[1], float(band[:, 2].min())])
        else:
            end = ankle.copy()
        if band is not None:
            sole = (
                float(band[:, 0].min() - end[0]),
                float(band[:, 0].max() - end[0]),
                float(band[:, 1].min() - end[1]),
                float(band[:, 1].max() - end[1]),
            )
            support = (square_in_support(band[:, :2] - end[:2]), support_polygon(band[:, :2] - end[:2]))
        return end, named[0].name if named else "", sole, support
    if named:
        return data.oMf[model.getFrameId(named[0].name)].translation.copy(), named[0].name, None, (None, None)
    return ankle.copy(), "", None, (None, None)


def support_polygon(points: np.ndarray) -> tuple[tuple[float, float], ...] | None:
    """The convex hull of the 2-D `points` [m], counter-clockwise (None when they span no area)."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        hull = ConvexHull(points)
    except (QhullError, ValueError):
        return None
    return tuple((float(points[i, 0]), float(points[i, 1])) for i in hull.vertices)


def square_in_support(points: np.ndarray) -> float | None:
    """Half-width [m] of the largest axis-aligned square centred at the origin inside the convex hull of the
    2-D `points` (the sole's support polygon around the end point); None when they span no area. Each hull
    edge n·p + d ≤ 0 bounds the square's corners (±h, ±h): h ≤ −d / (|n_x| + |n_y|)."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        hull = ConvexHull(points)
    except (QhullError, ValueError):
        return None
    n, d = hull.equations[:, :2], hull.equations[:, 2]
    return float(max(0.0, np.min(-d / np.abs(n).sum(axis=1))))


def _limb(
    model: Any,
    limb: str,
    chain: LimbChain,
    g: dict[str, Any],
    base: np.ndarray,
    upper: Segment,
    lower: Segment,
    info: UrdfLimb,
    ankle: AnkleFit | None = None,
) -> Limb:
    kind = limb_kind(limb)
    fitted = {}
    for key, (lo, hi) in info.raw_ranges.items():
        # a Tait–Bryan order's middle angle (the roll in pitch-roll-yaw and yaw-roll-pitch) must lie inside ±pi/2;
        # a proper order's angles are its joints' turns: its middle range narrower than pi, the other two 2 pi
        fit_kind = "roll" if key == f"root_{info.root_order[1]}" else {"root_pitch": "pitch"}.get(key, "other")
        if is_proper(info.root_order) and key != "middle":
            fit_kind = "wide" if key in order_keys(info.root_order)[::2] else "other"
        lo2, hi2, _ = fit_range(lo, hi, info.reference_angles[key], fit_kind)
        if not lo2 < hi2:
            raise InvalidRobotError(f"{limb}.{key}: the range [{lo:.3f}, {hi:.3f}] rad from {chain.joints} is empty")
        fitted[key] = JointRange(lo2, hi2)
    efforts = [j.effort for j in info.joints[:4]]
    if min(efforts) <= 0 or not math.isfinite(min(efforts)):
        raise InvalidRobotError(f"{limb}: joints {list(chain.joints[:4])} need positive effort limits, got {efforts}")
    mid = fitted["middle"]
    half_width = DEFAULT_SOLE_HALF_WIDTH
    if kind == "leg" and info.sole_half_width is not None and info.sole_half_width > 0:
        half_width = info.sole_half_width  # the largest square around the end point inside the support polygon
    root = g["root"] - base
    return Limb(
        name=limb,
        root_offset=(float(root[0]), float(root[1]), float(root[2])),
        upper=upper,
        lower=lower,
        root_pitch=fitted["root_pitch"],
        root_roll=fitted["root_roll"],
        root_yaw=fitted["root_yaw"],
        middle=mid,
        torque_limit=min(efforts),
        end_effector="foot" if kind == "leg" else "hand",
        patch_half_width=half_width if kind == "leg" else 0.0,
        middle_joint_points="forward" if mid.upper > -mid.lower else "backward",
        segment_radius=SEGMENT_RADIUS[kind],
        min_surface_angle=MIN_SURFACE_ANGLE,
        root_order=info.root_order,
        root_reference=info.root_reference,  # type: ignore[arg-type]
        sole_height=g["sole_height"],
        ankle=None if ankle is None else ankle.reach(),
    )


def _ankle_fit(
    pin: Any, model: Any, q: np.ndarray, to_torso: np.ndarray, chain: LimbChain, g: dict[str, Any]
) -> AnkleFit:
    """The leg's ankle reach (`solvers.robots.ankles.fit_ankle`) with the model's x2 and y1 at the reference."""
    x2, y1 = _shank_axes(g)
    frame = g["end_link"] or chain.joints[-1]
    end_axes = tuple(g["lines"][j][1] for j in chain.end)
    return fit_ankle(pin, model, q, to_torso, tuple(chain.end), frame, x2, y1, end_axes)


def _shank_axes(g: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """The model's x2 and y1 at the reference (torso frame), as the model's reference angles define them
    (`solvers.robots.joints.urdf_limb`, which the real joints are mapped through): y1 the knee axis made orthogonal
    to x1, x2 the knee-to-ankle direction in the plane orthogonal to y1 (the model's lower segment at the
    reference's middle angle). Not y1 orthogonal to the file's x2 as well: on a nearly straight knee that plane
    normal turns far from the knee axis on a small offset (the G1: 4.8 deg on 2 mm), and the ankle's frame read in
    it would be turned from the one the NLP's y1 carries on the real robot."""
    x1 = (g["middle"] - g["root"]) / np.linalg.norm(g["middle"] - g["root"])
    y1 = np.asarray(g["y1"], dtype=float) - x1 * float(np.asarray(g["y1"], dtype=float) @ x1)
    y1 /= np.linalg.norm(y1)
    x2 = g["lower_end"] - g["middle"]
    x2 = x2 - y1 * float(x2 @ y1)
    return x2 / np.linalg.norm(x2), y1


def _foot_polygon(
    polygon: tuple[tuple[float, float], ...] | None, fit: AnkleFit | None, g: dict[str, Any]
) -> tuple[tuple[float, float], ...] | None:
    """The sole's support polygon (torso x, y around the end point at the reference [m]) in the foot's frame of
    `Limb.sole_polygon` (forward across the ankle's pitch axis, left), or None without an ankle reach or a
    polygon that holds the end point inside."""
    if polygon is None or fit is None or fit.axes is None:
        return None
    forward, left = sole_axes(fit.axes, np.asarray(g["end_z"], dtype=float), *_shank_axes(g))
    pts = tuple((float(p @ forward[:2]), float(p @ left[:2])) for p in np.asarray(polygon, dtype=float))
    return pts if polygon_holds_origin(pts) else None


def _notes(path: Path, limbs: dict[str, UrdfLimb], locked: dict[str, float], ankle: bool) -> dict[str, str]:
    return {
        "legs": "each lower leg ends at its ankle (where its last two end axes cross), the sole sole_height below it "
        "along the sole's normal"
        if ankle
        else "each lower leg runs from the knee to the sole, the ankle-to-sole height folded into it",
        "source": f"lumped from {path.name} with pinocchio at the reference configuration (solvers.robots.urdf)",
        "root_axes": "; ".join(f"{n}: {'-'.join(u.root_axes)}" for n, u in limbs.items()),
        "root_order": "; ".join(f"{n}: {'-'.join(u.root_order)}" for n, u in limbs.items()),
        "ranges": "each model angle (in the limb's root order) takes the range of the URDF joint of the same axis "
        "(pitch, roll, yaw at the reference) plus the angle at the reference; an axis no root joint has takes the "
        "bounding box of the "
        "URDF's root ranges; then fitted to widths below pi (solvers.robots.geometry.fit_range: a root pitch keeps "
        "0.5 rad of backward swing and gives the rest to the forward swing, other ranges shrink towards the "
        "reference)",
        "torque_limit": "per limb, the smallest effort limit of its root and middle joints",
        "locked": f"{len(locked)} joints outside the limb chains locked at the reference",
        "not_read": "segment capsule radii and the 20 deg surface clearance are coman()'s; foot soles from "
        "collision primitives only (meshes are not read)",
    }
