"""Put a mapped posture's contacts back on their targets on the real robot (inverse kinematics, pinocchio).

The joint angles mapped from a solution (`solvers.robots.posture.joint_configuration`) match the segments'
orientations, but the real robot's joint offsets move its contact points off the targets (by up to 8 cm on the
G1). Here each contact limb's chain (root, middle and end joints), the torso held where the solution puts it,
moves to the nearest angles within the URDF ranges that put the real contact point on the solution's and, for
a sole, its normal on the surface normal. Units: [m], [rad].
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.optimize import least_squares

NORMAL_WEIGHT = 0.1  # [m] a unit of normal mismatch (about 1 rad) weighs like 10 cm of position error
STAY_WEIGHT = 1e-3  # [m/rad] pull towards the mapped angles, so that a redundant chain moves least


def place_contacts(
    model: Any,
    lumped: Any,
    solution: Any,
    q: np.ndarray,
    body_points: dict[str, tuple[int, np.ndarray]],
    geometry_points: frozenset[str] = frozenset(),
) -> tuple[np.ndarray, dict[str, float]]:
    """(pinocchio configuration with every contact or reach limb placed, remaining position error [m] per limb).

    `q`: the free-flyer configuration of the mapped posture; `body_points[limb]` = (joint id of the body
    carrying the contact point, the point in that body's frame). A point contact in `geometry_points` (its
    point taken from its collision geometry) is then posed by `solvers.robots.hands.place_hand`: its shapes
    outside the surface, its joints' torque ratios smallest (kept as placed here if no such posture is found)."""
    import pinocchio

    from solvers.robots.hands import place_hand

    data = model.createData()
    q = q.copy()
    errors = {}
    for name, info in lumped.limbs.items():
        ls = solution.limbs[name]
        if ls.mode not in ("contact", "reach"):
            continue
        idx = [model.joints[model.getJointId(j.name)].idx_q for j in info.joints]
        lo = np.array([j.urdf_range[0] for j in info.joints])
        hi = np.array([j.urdf_range[1] for j in info.joints])
        body, local = body_points[name]
        target = np.asarray(ls.joints[2], dtype=float)
        patch = ls.mode == "contact" and ls.contact_type == "patch"
        normal_target = np.asarray(ls.surface_frame, dtype=float)[2] if patch else None
        normal_body = _normal_in_body(model, lumped, body, np.asarray(info.sole_normal)) if patch else None
        x0 = np.clip(q[idx], lo, hi)

        def residual(x: np.ndarray, stay: float, idx=idx, body=body, local=local, target=target, nt=normal_target,
                     nb=normal_body, x0=x0) -> np.ndarray:  # fmt: skip
            q[idx] = x
            pinocchio.forwardKinematics(model, data, q)
            placement = data.oMi[body]
            parts = [placement.act(local) - target, stay * (x - x0)]
            if nt is not None:
                parts.insert(1, NORMAL_WEIGHT * (placement.rotation @ nb - nt))
            return np.concatenate(parts)

        bounds = (lo - 1e-12, hi + 1e-12)
        fit = least_squares(residual, x0, args=(STAY_WEIGHT,), bounds=bounds, xtol=1e-12, ftol=1e-12, gtol=1e-12)
        # then the contact alone from there: the pull towards x0 leaves up to 0.01 mm of position error (the Talos
        # grippers), as much as the verifier's placement tolerance; a redundant chain moves least from fit.x
        fit = least_squares(residual, fit.x, args=(0.0,), bounds=bounds, xtol=1e-15, ftol=1e-15, gtol=1e-15)
        q[idx] = fit.x
        pinocchio.forwardKinematics(model, data, q)
        errors[name] = float(np.linalg.norm(data.oMi[body].act(local) - target))
        if name in geometry_points and ls.mode == "contact" and not patch:
            posed = place_hand(model, info, ls, q, body, local, lumped.source)
            if posed is not None:
                errors[name] = posed[1]
    return q, errors


def _normal_in_body(model: Any, lumped: Any, body: int, normal_torso: np.ndarray) -> np.ndarray:
    """The sole normal (torso frame at the reference) in the body's own frame."""
    at_ref = placement_at_reference(model, lumped, body)
    return at_ref.rotation.T @ (np.asarray(lumped.torso_axes).T @ normal_torso)


def placement_at_reference(model: Any, lumped: Any, body: int) -> Any:
    """The body's placement in the root link frame at the reference configuration (free flyer at identity)."""
    import pinocchio

    data = model.createData()
    q = pinocchio.neutral(model)
    for name, value in lumped.reference.items():
        joint = model.joints[model.getJointId(name)]
        if joint.nq == 1:
            q[joint.idx_q] = value
    pinocchio.forwardKinematics(model, data, q)
    return data.oMi[body]
