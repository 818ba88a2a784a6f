"""A hand's posture on its contact surface on the real robot, chosen by its joint torques (pinocchio, coal).

The lumped model has no wrist: its hand is a point at the end of the forearm. The real hand's joints (the
forearm roll and the wrist) are then free, and a hand placed by position alone (`solvers.robots.contacts`)
takes whatever wrist angles the least-squares fit leaves: on the Talos stairs_walls walls the wrist turned
1.1 rad to put the left gripper's fingertip, 0.24 m from the wrist, on the wall, and its roll (arm_left_5)
then needs 1.9× its effort.

`place_hand` keeps the contact point (a point of the hand's collision geometry, in its end body's frame) on
the target and every collision shape of the forearm and all it carries (wrist links, hand) on or outside the
surface's plane, and among those postures within the URDF ranges takes the limb's joint angles with the
smallest Σ (τ_j / effort_j)², τ the real joints' static torques (gravity and the solved contact force at the
point). Only a hand whose position fit needs more than a joint's effort, or leaves a shape of its forearm or
wrist (not the hand's own) through the surface (the G1's right wrist pitch link 1.9 mm into its wall with its
ankle model; a hand's own vertices 0.02-0.14 mm below its contact vertex on the ground are its contact), is posed so
(the G1's hands otherwise, at most 0.65×, stay as fitted), and only if
the posture found has every joint of the limb within its effort (the Talos quadrupeds' elbows, 2.7-3.4×,
carry the weight whatever the wrist does: they stay as fitted). Collision
shapes: pinocchio's collision model of the file; a mesh's lowest point is its lowest vertex, a primitive's its
distance to the half-space (coal, or hpp-fcl with pin 3). Units: [m], [N], [N·m], [rad].
"""

from __future__ import annotations

import functools
import importlib
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import minimize

STAY_WEIGHT = 1e-6  # [1/rad²] a pull towards the position fit's angles, where the torques leave a direction free
FEASIBLE_TOL = 1e-9  # [m] the contact point's error and the shapes' depth an accepted posture may have
MAX_ITERATIONS = 200


@functools.lru_cache(maxsize=8)
def collision_model(path: str) -> tuple[Any, Any]:
    """(pinocchio free-flyer model, its collision `GeometryModel`) of the URDF at `path`, built once per path;
    joint ids are those of `solvers.robots.posture.free_flyer_model(path)`."""
    import pinocchio

    from solvers.robots.catalog import package_dirs_for

    model = pinocchio.buildModelFromUrdf(path, pinocchio.JointModelFreeFlyer())
    geometry = pinocchio.buildGeomFromUrdf(
        model, path, pinocchio.GeometryType.COLLISION, package_dirs=package_dirs_for(Path(path))
    )
    return model, geometry


def hand_shapes(path: str, body: int) -> list[tuple[int, Any, Any]]:
    """The collision shapes carried by joint `body` and the joints below it: (parent joint id, placement in
    that joint's frame, vertices (n, 3) [m] for a mesh, else the coal shape)."""
    model, geometry = collision_model(path)
    below = set()
    for j in range(model.njoints):
        k = j
        while k > 0 and k != body:
            k = model.parents[k]
        if k == body:
            below.add(j)
    out = []
    for g in geometry.geometryObjects:
        if g.parentJoint in below:
            shape = g.geometry
            vertices = np.asarray(shape.vertices()) * np.asarray(g.meshScale) if hasattr(shape, "vertices") else None
            out.append((g.parentJoint, g.placement, shape if vertices is None else vertices))
    return out


def lowest_points(
    data: Any, shapes: list[tuple[int, Any, Any]], point: np.ndarray, normal: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(points (m, 3) [m], their signed heights (m,) [m]) above the plane through `point` with outward `normal`
    (world), at the joint placements in `data`: every mesh vertex and each primitive's lowest point (its nearest
    point to the half-space below the plane, by the shape's own library: coal, or hpp-fcl with pin 3);
    negative: through the plane."""
    points, heights = [], []
    for joint, placement, shape in shapes:
        M = data.oMi[joint] * placement
        if isinstance(shape, np.ndarray):
            world = shape @ M.rotation.T + M.translation
            points.append(world)
            heights.append((world - point) @ normal)
            continue
        fcl = importlib.import_module(type(shape).__module__.split(".")[0])  # coal (pin 4) or hppfcl (pin 3)
        transform = getattr(fcl, "Transform3s", None) or fcl.Transform3f
        solid = fcl.Halfspace(normal, float(normal @ point))  # {x: n·x <= n·point}
        result = fcl.DistanceResult()
        depth = fcl.distance(
            shape, transform(M.rotation, M.translation), solid, transform(), fcl.DistanceRequest(), result
        )
        points.append(np.asarray(result.getNearestPoint1()).reshape(1, 3))
        heights.append(np.array([depth]))
    if not points:
        return np.zeros((0, 3)), np.zeros(0)
    return np.concatenate(points), np.concatenate(heights)


def _arm_through(
    data: Any, shapes: list[tuple[int, Any, Any]], path: str, body: int, target: Any, normal: Any, reference: float
) -> bool:
    """Whether a shape of the forearm or wrist (not the hand's own, carried by `body` and below: its points
    a little below the contact point are the hand's own contact with the surface) lies lower than the contact
    point's shape point (its height `reference` [m]) by more than `FEASIBLE_TOL`."""
    hand = {j for j, _, _ in hand_shapes(path, body)}
    arm = [s for s in shapes if s[0] not in hand]
    return bool(arm) and bool(lowest_points(data, arm, target, normal)[1].min() - reference < -FEASIBLE_TOL)


def place_hand(
    model: Any, info: Any, solution_limb: Any, q: np.ndarray, body: int, local: np.ndarray, path: str
) -> tuple[np.ndarray, float] | None:
    """The limb `info` (a `UrdfLimb`) of the free-flyer configuration `q` (modified in place on success) with its
    contact point `local` (in joint `body`'s frame) on `solution_limb`'s target, the shapes of the forearm and
    all it carries outside the surface and the smallest torque ratios (module docstring). Returns (q, the
    point's error [m]), or None (q unchanged) when the fit is within its efforts and clear of the surface
    already, or no such posture within the efforts was found."""
    import pinocchio

    data = model.createData()
    idx = [model.joints[model.getJointId(j.name)].idx_q for j in info.joints]
    iv = [model.joints[model.getJointId(j.name)].idx_v for j in info.joints]
    effort = np.array([model.effortLimit[i] for i in iv])
    effort = np.where(effort > 0, effort, np.inf)
    bounds = [tuple(j.urdf_range) for j in info.joints]
    target = np.asarray(solution_limb.joints[2], dtype=float)
    normal = np.asarray(solution_limb.surface_frame, dtype=float)[2]
    force = np.asarray(solution_limb.force, dtype=float)
    q_work = q.copy()
    x0 = np.clip(q[idx], [b[0] for b in bounds], [b[1] for b in bounds])

    def place(x: np.ndarray) -> None:
        q_work[idx] = x
        pinocchio.forwardKinematics(model, data, q_work)

    def ratios(x: np.ndarray) -> np.ndarray:
        place(x)
        gravity = pinocchio.computeGeneralizedGravity(model, data, q_work)
        jacobian = pinocchio.computeJointJacobian(model, data, q_work, body)  # in the body's frame
        M = data.oMi[body]
        linear = M.rotation @ (jacobian[:3] + np.cross(jacobian[3:].T, local).T)  # the point's, world axes
        return (gravity - linear.T @ force)[iv] / effort

    # the forearm and everything it carries (wrist links, hand): on or outside the surface's plane
    shapes = hand_shapes(path, model.getJointId(info.joints[3].name))
    if not shapes:  # no collision shapes on the arm in pinocchio's model: nothing to keep clear, no re-pose
        return None

    def objective(x: np.ndarray) -> float:
        return float(ratios(x) @ ratios(x) + STAY_WEIGHT * (x - x0) @ (x - x0))

    def on_target(x: np.ndarray) -> np.ndarray:
        place(x)
        return data.oMi[body].act(local) - target

    def clear(x: np.ndarray) -> np.ndarray:  # every shape point's height above the contact point's shape point
        place(x)
        h = lowest_points(data, shapes, target, normal)[1]
        return h - h[nearest]

    # the shape point the contact point stands for: PyBullet's lies on a mesh's hull inflated by its collision
    # margin (about 1 mm), below the vertex it comes from; the others must not lie lower than that vertex
    place(x0)
    points, heights = lowest_points(data, shapes, target, normal)
    nearest = int(np.argmin(np.linalg.norm(points - data.oMi[body].act(local), axis=1)))
    reference = float(heights[nearest])
    if np.abs(ratios(x0)).max() <= 1.0 and not _arm_through(data, shapes, path, body, target, normal, reference):
        return None  # within its efforts, and no link but the hand's own at the surface, as fitted

    fit = minimize(
        objective,
        x0,
        method="SLSQP",
        bounds=bounds,
        constraints=[{"type": "eq", "fun": on_target}, {"type": "ineq", "fun": clear}],
        options={"maxiter": MAX_ITERATIONS, "ftol": 1e-12},
    )
    error = float(np.linalg.norm(on_target(fit.x)))
    if error > FEASIBLE_TOL or clear(fit.x).min() < -FEASIBLE_TOL or np.abs(ratios(fit.x)).max() > 1.0:
        return None  # not within the efforts either (the Talos quadrupeds' elbows): the fit stays
    q[idx] = fit.x
    return q, error
