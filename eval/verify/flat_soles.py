"""Flat soles in place of a foot's collision geometry (`flat_sole_pads`, `verify_on_original(..., flat_soles=True)`).

The model, the real robot's balance and the CoP constraint take a sole to be flat: its support polygon is the
hull of the foot's collision points within 1 mm of the lowest (`solvers.robots.urdf.sole_band`). A file whose
foot collision is not flat there (a `sole_not_flat` defect, `solvers.robots.soles`: the Talos's mesh spans
0.94 mm) rests on its few lowest vertices instead, and PyBullet's contact jumps between vertices from step to
step (docs/robots-verify.md). A flat sole replaces each foot's collision shapes by one box: the sole polygon's
bounding rectangle, its face in the sole plane through the model's end point (the file's sole frame where it
names one), `SOLE_BOX_HEIGHT` thick, inside the foot. The file's masses, inertias and kinematic tree are
unchanged; only what the foot collides with is. Off by default; the report says when it is on. Units: [m].
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from typing import Any

import numpy as np

from eval.verify.original import ContactPad

SOLE_BOX_HEIGHT = 0.01  # [m] the flat sole's thickness, above the sole plane (inside the foot)


def _child_link(source: str, joint: str) -> str:
    """The URDF child link of `joint`."""
    for elem in ET.parse(source).getroot().iter("joint"):
        if elem.get("name") == joint:
            child = elem.find("child")
            if child is not None and child.get("link"):
                return str(child.get("link"))
    raise ValueError(f"{source}: no joint {joint!r} with a child link")


def flat_sole_pads(lumped: Any) -> tuple[ContactPad, ...]:
    """One flat-sole box per leg with a sole polygon (module docstring), replacing the collision shapes of every
    link fixed to the foot (the body of the leg's last chain joint)."""
    import pinocchio
    from scipy.spatial.transform import Rotation

    from solvers.robots.contacts import placement_at_reference
    from solvers.robots.posture import free_flyer_model

    model = free_flyer_model(lumped.source)
    to_root = np.asarray(lumped.torso_axes).T  # torso frame -> root link frame
    pads = []
    for info in lumped.limbs.values():
        if not info.chain.limb.endswith("leg") or not info.sole_polygon:
            continue
        last = info.chain.joints[-1]
        body = model.getJointId(last)
        at_ref = placement_at_reference(model, lumped, body)  # the child link's frame in the root link frame
        foot = [
            f.name for f in model.frames if f.type == pinocchio.FrameType.BODY and f.parentJoint == body
        ]  # fmt: skip
        polygon = np.asarray(info.sole_polygon, dtype=float)
        (x0, y0), (x1, y1) = polygon.min(axis=0), polygon.max(axis=0)
        centre_torso = np.asarray(info.points[2]) + np.array([(x0 + x1) / 2, (y0 + y1) / 2, SOLE_BOX_HEIGHT / 2])
        centre = at_ref.actInv(to_root @ centre_torso)
        rotation = at_ref.rotation.T @ to_root  # the box's axes (the torso's at the reference) in the link frame
        rpy = Rotation.from_matrix(rotation).as_euler("xyz")  # URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll)
        pads.append(
            ContactPad(
                _child_link(lumped.source, last),
                (float(centre[0]), float(centre[1]), float(centre[2])),
                (float(rpy[0]), float(rpy[1]), float(rpy[2])),
                (float(x1 - x0), float(y1 - y0), SOLE_BOX_HEIGHT),
                replaces=tuple(foot),
            )
        )
    return tuple(pads)
