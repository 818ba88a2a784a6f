"""A solved posture on the real robot: the URDF joint angles of a `Solution` of a robot lumped from a URDF.

Orientation, not position, is matched. The root joints' rotation (product of exponentials about their axes at
the reference configuration, in the URDF's own axis order) must turn the upper segment's frame from its
reference into the solved one: Π Rot(a_i, q_i) = L(solved) L(reference)^T, with L = (z1, y1, -x1) =
Ry(pitch) Rx(roll) Rz(yaw) in the torso frame (the product in the limb's root order; solvers.robots.model).
The middle joint gives the middle angle's change from the reference, with its axis's sign. The end joints of a
foot in contact turn the sole's normal onto the surface normal; the others (free feet, hands) stay at the
reference. The joints outside the limbs stay locked. Joint positions differ from the model's by the offsets of
the fidelity table: that is the model-to-robot gap.
Angles [rad].
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from solvers.errors import InvalidSolutionError
from solvers.robots.contacts import placement_at_reference
from solvers.robots.euler import DEFAULT_ORDER, Convention, root_frame
from solvers.robots.geometry import rotations
from solvers.robots.kinematics import root_and_middle_angles, solution_middle_axis

SOLVED_TOL = 1e-10  # squared residual below which a joint solve counts as exact


def model_frame(angles: dict[str, float], order: Convention = DEFAULT_ORDER) -> np.ndarray:
    """L = Ry(pitch) Rx(roll) Rz(yaw) (the product in the limb's root `order`, or its `root` convention: times
    its reference frame): the upper segment's frame (columns z1, y1, -x1) in the torso frame."""
    return root_frame(angles, order)


def chain_rotation(axes: list[np.ndarray], q: np.ndarray) -> np.ndarray:
    """Π Rot(a_i, q_i), proximal first: the rotation a serial chain of revolute joints applies [-]."""
    out = np.eye(3)
    for axis, angle in zip(axes, q, strict=True):
        out = out @ rotations(axis, np.array([angle]))[0]
    return out


def solve_rotation(
    axes: list[np.ndarray], target: np.ndarray, bounds: list[tuple[float, float]]
) -> tuple[np.ndarray, float]:
    """Joint angles (within `bounds`) whose chain rotation is `target`, from a few starts; among the exact
    solutions the one nearest the reference (smallest norm). Returns (q, squared residual)."""

    def residual(q: np.ndarray) -> np.ndarray:
        return (chain_rotation(axes, q) - target).ravel()

    return _best(residual, bounds)


def _best(residual: Any, bounds: list[tuple[float, float]]) -> tuple[np.ndarray, float]:
    """Least squares within `bounds` from the reference (all zeros), then, if that is not exact, from the
    corners of ±pi/2; the exact solution of smallest norm, else the smallest residual."""
    lo = np.array([b[0] for b in bounds])
    hi = np.array([b[1] for b in bounds])
    found = []
    starts = [(0.0,) * len(bounds), *itertools.product((-math.pi / 2, math.pi / 2), repeat=len(bounds))]
    for start in starts:
        x0 = np.clip(np.asarray(start), lo + 1e-9, hi - 1e-9)
        fit = least_squares(residual, x0, bounds=(lo, hi), xtol=1e-14, ftol=1e-14, gtol=1e-14)
        found.append((float(fit.fun @ fit.fun), fit.x))
        if found[0][0] <= SOLVED_TOL:
            break
    cost = min(c for c, _ in found)
    near = [x for c, x in found if c <= max(cost, SOLVED_TOL)]
    return min(near, key=lambda x: float(x @ x)), cost


def limb_angles(solution: Any, limb: str, robot: Any) -> dict[str, float]:
    """The model angles of a solved limb (variant II: the middle axis is reconstructed)."""
    ls = solution.limbs[limb]
    if ls.joint_angles is not None:
        return dict(ls.joint_angles)
    x1, x2 = ls.directions
    y1 = solution_middle_axis(solution.torso_frame, x1, x2, robot.limbs[limb], ls.middle_axis)
    return root_and_middle_angles(solution.torso_frame, x1, y1, x2, robot.limbs[limb].root)


def joint_configuration(lumped: Any, solution: Any) -> tuple[dict[str, float], dict[str, float]]:
    """(URDF joint angles, misses) of `solution` on the robot `lumped` (a `UrdfRobot`): every limb joint and
    locked joint by name [rad]; per limb ("rleg.root", "rleg.end") the angle [rad] by which the real joints,
    within their URDF ranges, miss the solved upper segment's frame and the surface normal (0: reachable)."""
    if solution.robot != lumped.model.name:
        raise InvalidSolutionError(f"the solution is for robot {solution.robot!r}, not {lumped.model.name!r}")
    q = dict(lumped.locked)
    misses: dict[str, float] = {}
    E = np.asarray(solution.torso_frame, dtype=float)  # rows e1, e2, e3 in the world frame
    for name, info in lumped.limbs.items():
        limb_q, misses[f"{name}.root"] = root_and_middle_joints(info, limb_angles(solution, name, lumped.model))
        q |= limb_q
        ends = info.joints[4:]
        q_end = np.zeros(len(ends))
        ls = solution.limbs[name]
        if ends and ls.mode == "contact" and ls.contact_type == "patch":
            chain = info.joints[:4]
            turns = np.array([limb_q[j.name] - j.reference for j in chain])
            shank = chain_rotation([np.asarray(j.axis) for j in chain], turns)
            normal = E @ np.asarray(ls.surface_frame)[2]  # the surface normal in the torso frame
            q_end, misses[f"{name}.end"] = _sole_on_surface(info, ends, shank, normal)
        q |= {j.name: float(j.reference + v) for j, v in zip(ends, q_end, strict=True)}
    return q, misses


def root_and_middle_joints(info: Any, angles: dict[str, float]) -> tuple[dict[str, float], float]:
    """({joint: angle} of the 3 root joints and the middle joint [rad], miss [rad]) for the model angles
    `angles` of the limb `info` (a `UrdfLimb`): the root joints within their URDF ranges whose rotation is
    nearest to the solved one, and the angle by which it misses (0: reachable)."""
    root, middle = info.joints[:3], info.joints[3]
    order = getattr(info, "root", DEFAULT_ORDER)
    target = model_frame(angles, order) @ model_frame(info.reference_angles, order).T
    bounds = [(j.urdf_range[0] - j.reference, j.urdf_range[1] - j.reference) for j in root]
    turn, res = solve_rotation([np.asarray(j.axis) for j in root], target, bounds)  # from the reference
    out = {j.name: float(j.reference + v) for j, v in zip(root, turn, strict=True)}
    out[middle.name] = float(middle.reference + middle.sign * (angles["middle"] - info.reference_angles["middle"]))
    return out, math.acos(max(-1.0, 1.0 - res / 4))  # ‖R - R*‖² = 4 (1 - cos angle)


def _sole_on_surface(
    info: Any, ends: tuple[Any, ...], shank: np.ndarray, normal: np.ndarray
) -> tuple[np.ndarray, float]:
    """(End joint turns from the reference, miss [rad]) that turn the sole's normal (at the reference,
    `info.sole_normal`) onto `normal`: the smallest such turns (a small penalty picks them when the ankle has
    more freedom than needed)."""
    axes = [np.asarray(j.axis) for j in ends]
    n_ref = np.asarray(info.sole_normal)

    def residual(q: np.ndarray) -> np.ndarray:
        return np.append(shank @ chain_rotation(axes, q) @ n_ref - normal, 1e-4 * q)

    q, _ = _best(residual, [(j.urdf_range[0] - j.reference, j.urdf_range[1] - j.reference) for j in ends])
    miss = shank @ chain_rotation(axes, q) @ n_ref - normal
    return q, math.acos(max(-1.0, 1.0 - float(miss @ miss) / 2))  # ‖n - n*‖² = 2 (1 - cos angle)


@dataclass(frozen=True)
class RealPosture:
    """A solved posture on the real robot (pinocchio's model of the original URDF, the root link placed where
    the solution puts the torso). `q`: URDF joint angles [rad]; `misses`: see `joint_configuration`;
    `com`: the real whole-body CoM and `com_shift` its distance from the solution's [m]; `point_gaps`: per
    limb, how far the real middle and end points lie from the solution's [m] (world frame);
    `contact_points`: per limb, the contact point in the frame of the body that carries it (the last chain
    joint's) [m], the one `real_statics` applies the solved wrench at (None: the model's end point);
    `placement_errors`: with placed contacts, the distance [m] left between each placed point and its target."""

    q: dict[str, float]
    misses: dict[str, float]
    com: tuple[float, float, float]
    com_shift: float
    point_gaps: dict[str, tuple[float, float]]
    contact_points: dict[str, tuple[float, float, float]] | None = None
    placement_errors: dict[str, float] | None = None


@functools.lru_cache(maxsize=8)
def free_flyer_model(path: str) -> Any:
    """pinocchio's model of the URDF at `path` on a free flyer (joint 1), built once per path and shared:
    callers create their own `Data`; `real_statics` sets its gravity to the solution's."""
    import pinocchio

    return pinocchio.buildModelFromUrdf(path, pinocchio.JointModelFreeFlyer())


def model_contact_points(lumped: Any) -> dict[str, tuple[float, float, float]]:
    """Per limb, the model's end point (sole or hand) in the frame of the last chain joint's body [m]."""
    model = free_flyer_model(lumped.source)
    out = {}
    for name, info in lumped.limbs.items():
        body = model.getJointId(info.chain.joints[-1])
        at_ref = placement_at_reference(model, lumped, body)
        local = at_ref.actInv(np.asarray(lumped.torso_axes).T @ np.asarray(info.points[2]))
        out[name] = (float(local[0]), float(local[1]), float(local[2]))
    return out


def real_posture(
    lumped: Any,
    solution: Any,
    place_contacts: bool = False,
    contact_points: dict[str, tuple[float, float, float]] | None = None,
) -> RealPosture:
    """The real robot at the solved posture: joint angles, CoM and joint positions against the solution's.
    With `place_contacts`, each contact limb then moves to put its real contact point on the solution's
    (`solvers.robots.contacts`); the misses stay those of the orientation mapping. `contact_points` replaces
    the model's end points (`model_contact_points`) for the limbs it names, in the end bodies' frames [m]
    (e.g. the lowest point of a hand's collision geometry)."""
    import pinocchio

    from solvers.robots.contacts import place_contacts as place

    q_map, misses = joint_configuration(lumped, solution)
    model = free_flyer_model(lumped.source)
    data = model.createData()
    q = free_flyer_configuration(model, lumped, solution, q_map)
    points = model_contact_points(lumped) | (contact_points or {})
    errors = None
    if place_contacts:
        body_points = {
            name: (model.getJointId(info.chain.joints[-1]), np.asarray(points[name]))
            for name, info in lumped.limbs.items()
        }
        q, errors = place(model, lumped, solution, q, body_points, frozenset(contact_points or ()))
        q_map = {name: float(q[model.joints[model.getJointId(name)].idx_q]) for name in q_map}
    com = pinocchio.centerOfMass(model, data, q)  # also places every joint (data.oMi)
    gaps = {}
    for name, info in lumped.limbs.items():
        solved = np.asarray(solution.limbs[name].joints)
        knee = real_point(model, lumped, data, model.getJointId(info.chain.root[2]), info.points[1])
        end = real_point(model, lumped, data, model.getJointId(info.chain.joints[-1]), info.points[2])
        gaps[name] = (float(np.linalg.norm(knee - solved[1])), float(np.linalg.norm(end - solved[2])))
    shift = float(np.linalg.norm(com - np.asarray(solution.com)))
    return RealPosture(q_map, misses, (float(com[0]), float(com[1]), float(com[2])), shift, gaps, points, errors)


@dataclass(frozen=True)
class RealStatics:
    """The real robot's inverse statics at a solved posture with the solution's contact wrenches, applied at
    the real contact points: `torques[joint]` = g(q) - Σ J^T w [N·m] of every 1-DOF joint (locked ones too),
    the lumped model's torque on each limb joint (`model_torques`: the solution's Cartesian joint torque along
    the real axis, root and middle joints), and the wrench left on
    the floating base (`base_force` [N], `base_moment` [N·m] about the root link origin, world axes): zero when
    the solved forces hold the real robot, else the gap the model leaves; `wrenches`: per contact, the force [N]
    and the torque about the contact point [N·m] applied; `wrench_change`: their change from the solution's
    (force change / weight, torque change [N·m]), zero unless balanced; `balance_feasible`: whether wrenches
    within the friction pyramids and the soles' support polygons hold the real robot (None: not balanced);
    `cop_margins`: per sole, its CoP's distance inside its support polygon [m] (negative: outside)."""

    torques: dict[str, float]
    model_torques: dict[str, float]
    base_force: tuple[float, float, float]
    base_moment: tuple[float, float, float]
    wrenches: dict[str, tuple[float, ...]] | None = None
    wrench_change: dict[str, tuple[float, float]] | None = None
    balance_feasible: bool | None = None
    cop_margins: dict[str, float] | None = None


def real_statics(lumped: Any, solution: Any, posture: RealPosture | None = None, balance: bool = False) -> RealStatics:
    """Inverse statics of the original URDF (pinocchio) at `real_posture(lumped, solution)`.

    With `balance`, the solved contact wrenches are first changed as little as possible so that they hold the
    real robot within its contacts (`solvers.robots.balance`): its floating-base rows then vanish, and
    `wrench_change` says by how much each contact's wrench moved (force change over the weight, torque change
    [N·m]). Without it the base rows are the gap the model leaves."""
    import pinocchio

    posture = posture or real_posture(lumped, solution)
    model = free_flyer_model(lumped.source)
    data = model.createData()
    q = free_flyer_configuration(model, lumped, solution, posture.q)
    model.gravity.linear = np.asarray(solution.gravity, dtype=float)
    tau = pinocchio.computeGeneralizedGravity(model, data, q).copy()
    pinocchio.computeJointJacobians(model, data, q)
    pinocchio.updateFramePlacements(model, data)
    from solvers.robots.balance import balance_wrenches, cop_in_sole, polygon_margin

    maps, x0, patch, supports = {}, {}, {}, {}
    for name, info in lumped.limbs.items():
        ls = solution.limbs[name]
        if ls.mode != "contact":
            continue
        body = model.getJointId(info.chain.joints[-1])
        origin = data.oMi[body].translation
        if posture.contact_points is not None:
            point = data.oMi[body].act(np.asarray(posture.contact_points[name]))
        else:
            point = real_point(model, lumped, data, body, info.points[2])
        J = pinocchio.getJointJacobian(model, data, body, pinocchio.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        to_origin = np.eye(6)  # (force, torque about the point) -> (force, moment about the body origin)
        to_origin[3:, :3] = _skew(point - origin)
        maps[name] = J.T @ to_origin
        x0[name] = np.concatenate([np.asarray(ls.force, dtype=float), np.asarray(ls.contact_torque, dtype=float)])
        patch[name] = ls.contact_type == "patch"
        supports[name] = _support(model, lumped, data, name, body, ls)
    feasible = None
    applied = x0
    if balance and maps:
        applied, feasible = balance_wrenches(maps, x0, patch, supports, tau)
    margins = {
        n: polygon_margin(cop_in_sole(x, supports[n]), supports[n].polygon)  # type: ignore[arg-type]
        for n, x in applied.items()
        if patch[n] and supports[n].polygon is not None
    }
    for name, x in applied.items():
        tau -= maps[name] @ x
    weight = float(np.linalg.norm(solution.gravity)) * float(sum(i.mass for i in model.inertias))
    change = {
        name: (float(np.linalg.norm(x[:3] - x0[name][:3])) / weight, float(np.linalg.norm(x[3:] - x0[name][3:])))
        for name, x in applied.items()
    }
    torques = {
        model.names[j]: float(tau[model.joints[j].idx_v]) for j in range(2, model.njoints) if model.joints[j].nv == 1
    }
    model_torques = {}
    for name, info in lumped.limbs.items():
        cartesian = np.asarray(solution.limbs[name].joint_torques, dtype=float)  # rows: root, middle
        for i, joint in enumerate(info.joints[:4]):
            jid = model.getJointId(joint.name)
            axis = data.oMi[jid].rotation @ _local_axis_of(model.joints[jid])
            model_torques[joint.name] = float(axis @ cartesian[0 if i < 3 else 1])
    base_force = data.oMi[1].rotation @ tau[:3]
    base_moment = data.oMi[1].rotation @ tau[3:6]
    return RealStatics(
        torques,
        model_torques,
        tuple(float(v) for v in base_force),
        tuple(float(v) for v in base_moment),
        {n: tuple(float(v) for v in x) for n, x in applied.items()},
        change,
        feasible,
        margins,
    )


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _support(model: Any, lumped: Any, data: Any, name: str, body: int, ls: Any) -> Any:
    """The `solvers.robots.balance.Support` of a contact at the posture in `data`: a sole's frame (the torso
    frame at the reference, carried by the foot) and its polygon (the collision primitives' hull, else the
    model's square); a point contact's surface frame."""
    from solvers.robots.balance import Support

    info = lumped.limbs[name]
    if ls.contact_type != "patch":
        return Support(np.asarray(ls.surface_frame, dtype=float).T, float(ls.friction))
    at_ref = placement_at_reference(model, lumped, body)
    frame = data.oMi[body].rotation @ at_ref.rotation.T @ np.asarray(lumped.torso_axes).T
    h = lumped.model.limbs[name].patch_half_width
    polygon = info.sole_polygon or ((h, h), (-h, h), (-h, -h), (h, -h))
    return Support(frame, float(ls.friction), polygon)


def _local_axis_of(joint: Any) -> np.ndarray:
    from solvers.robots.urdf import _local_axis

    return _local_axis(joint)


def free_flyer_configuration(model: Any, lumped: Any, solution: Any, q_map: dict[str, float]) -> np.ndarray:
    """pinocchio's configuration of the free-flyer model: the root link where the solution puts the torso."""
    import pinocchio

    E = np.asarray(solution.torso_frame, dtype=float)
    q = pinocchio.neutral(model)
    q[:3] = np.asarray(solution.base) - E.T @ np.asarray(lumped.base_point)
    q[3:7] = pinocchio.Quaternion(E.T @ np.asarray(lumped.torso_axes)).coeffs()  # root link -> world; x y z w
    for name, value in q_map.items():
        q[model.joints[model.getJointId(name)].idx_q] = value
    return q


def real_point(model: Any, lumped: Any, data: Any, body: int, point: Any) -> np.ndarray:
    """A model point (torso frame at the reference) carried by `body` to its place in `data` (world) [m]."""
    at_ref = placement_at_reference(model, lumped, body)
    return data.oMi[body].act(at_ref.actInv(np.asarray(lumped.torso_axes).T @ np.asarray(point)))
