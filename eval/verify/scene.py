"""The PyBullet scene of a solution: the ground plane and one thin slab per contact that is not on the ground.

Surfaces are derived from the contacts alone (no task-specific code). A contact whose target lies at z = 0
with Nz = +z is on the ground plane. Every other contact gets a slab `SLAB_THICKNESS` thick whose top face
contains its target, with the contact's surface frame (rows Nx, Ny, Nz; Nz the outward normal) and in-plane
half extents `SLAB_MARGIN` beyond the contact patches; contacts on one plane share a slab. A slab stops
`NEIGHBOUR_CLEARANCE` short of the footprint of any contact on another surface (two feet on separately tilted
stones, a hand beside a tilted foot), but always covers its own contacts' footprints: a single sole's slab
turns with the sole (given the posture's foot frames), other slabs cover their soles at any yaw. So the
`stairs_walls` left foot gets a step at z = 0.12 and the hands side walls at y = ±0.32.

The ground plane is always there (it would only be left out if a target lay below z = 0), so that any limb or
the torso touching the ground is seen. When one foot stands on the ground and another on a stone tilted through
z = 0, the stone's foot does not collide with the ground (`Surface.clear_of`; the report notes it). When no
contact is on the ground and a tilted slab reaches below z = 0 (a ramp through the origin), the ground is
lowered to just below the slab's lowest corner, so that the ramp does not cut through it.

Friction: PyBullet multiplies the lateral friction coefficients of the two bodies in contact. Surfaces get 1.0
and each contact's end-effector link gets μ·friction_scale, so each expected contact pair has exactly the
solution's μ (times `friction_scale`, 1 unless a test asks otherwise). Other robot links keep 1.0 (their
contacts are unexpected anyway). Restitution, rolling and spinning friction are zero; PyBullet's implicit
cone friction is enabled (Coulomb's cone, not a pyramid), so no friction inflation takes place.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from solvers.robots.model import LIMB_NAMES, RobotModel
from solvers.solution import Solution

GROUND_TOL = 1e-6  # [m] |target z| below this, with Nz = +z, is "on the ground"
SLAB_THICKNESS = 0.02  # [m]
SLAB_MARGIN = 0.05  # [m] slab half extent beyond the patch half-width (hands: beyond 0)
PLANE_TOL = 1e-6  # [m] contacts whose targets lie on one plane (same Nz) share one slab
GROUND_CLEARANCE = 0.001  # [m] gap between a ramp's lowest corner and the lowered ground
NEIGHBOUR_CLEARANCE = 0.01  # [m] a slab stops this far from the footprint of a contact on another surface
HAND_FOOTPRINT = 0.02  # [m] radius of a hand's footprint (its sphere and some roll)
NEIGHBOUR_PLANE_DISTANCE = 0.05  # [m] contacts farther than this from a slab's plane do not limit its size


@dataclass(frozen=True)
class Surface:
    """One static surface. Attributes: name; point on the top face [m]; frame rows Nx, Ny, Nz (world);
    half extents along Nx, Ny [m] (inf for the ground plane); limbs in contact with it; `clear_of`: limbs
    whose end effector does not collide with it (they stand on a slab that dips into it)."""

    name: str
    kind: str  # "ground" or "slab"
    point: tuple[float, float, float]
    frame: tuple[tuple[float, float, float], ...]
    half_extents: tuple[float, float]
    limbs: tuple[str, ...]
    clear_of: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, object]:
        return {
            "name": self.name,
            "kind": self.kind,
            "point": list(self.point),
            "frame": [list(r) for r in self.frame],
            "half_extents": list(self.half_extents),
            "limbs": list(self.limbs),
            "clear_of": list(self.clear_of),
        }


def _footprint(robot: RobotModel, sol: Solution, limb: str, foot_axes: dict[str, np.ndarray]) -> np.ndarray:
    """Corners [m] of the region a contact's end effector covers on its surface: the sole's square at its
    posture's yaw when known (`foot_axes`: limb → world x, y axes of the sole), else a square of the sole's
    half-diagonal (any yaw); a hand's small square of half-size `HAND_FOOTPRINT`."""
    ls = sol.limbs[limb]
    target, frame = np.asarray(ls.target, dtype=float), np.asarray(ls.surface_frame, dtype=float)
    hw = robot.limbs[limb].patch_half_width
    if hw > 0 and limb in foot_axes:
        ax, ay = foot_axes[limb][0] * hw, foot_axes[limb][1] * hw
    else:
        h = max(hw * math.sqrt(2.0), HAND_FOOTPRINT)
        ax, ay = frame[0] * h, frame[1] * h
    return np.array([target + sx * ax + sy * ay for sx in (-1, 1) for sy in (-1, 1)])


def on_ground(target: np.ndarray, frame: np.ndarray) -> bool:
    return abs(float(target[2])) <= GROUND_TOL and float(frame[2] @ np.array([0.0, 0.0, 1.0])) > 1 - 1e-9


def _lowest_corner(slab: Surface) -> float:
    """Lowest z [m] of a slab's top face."""
    nx, ny, _ = np.asarray(slab.frame, dtype=float)
    hx, hy = slab.half_extents
    return float(slab.point[2] - hx * abs(nx[2]) - hy * abs(ny[2]))


def scene_surfaces(sol: Solution, robot: RobotModel, foot_frames: dict[str, np.ndarray] | None = None) -> list[Surface]:
    """The ground and the contact slabs of `sol` (see the module docstring).

    `foot_frames`: limb → world rotation of the sole (columns x, y, z = Nz), e.g. `Posture.link_frames
    ["<limb>_foot"]`. A slab of one foot is then aligned with its sole, and the neighbours' soles are squares at
    their yaw; without it every sole counts at any yaw, which can leave close feet on overlapping slabs.
    """
    foot_axes = {k.removesuffix("_foot"): np.asarray(R, dtype=float).T[:2] for k, R in (foot_frames or {}).items()}
    ground_limbs: list[str] = []
    planes: list[tuple[np.ndarray, list[str]]] = []  # (frame, limbs) of contacts sharing one plane
    for name in LIMB_NAMES:
        ls = sol.limbs[name]
        if ls.mode != "contact":
            continue
        target, frame = np.asarray(ls.target, dtype=float), np.asarray(ls.surface_frame, dtype=float)
        if on_ground(target, frame):
            ground_limbs.append(name)
            continue
        for f, members in planes:
            first = np.asarray(sol.limbs[members[0]].target, dtype=float)
            if f[2] @ frame[2] > 1 - 1e-9 and abs(f[2] @ (target - first)) < PLANE_TOL:
                members.append(name)
                break
        else:
            planes.append((frame, [name]))
    contacts = [n for n in LIMB_NAMES if sol.limbs[n].mode == "contact"]
    slabs = []
    for frame, members in planes:
        targets = np.array([sol.limbs[n].target for n in members], dtype=float)
        centre = targets.mean(axis=0)
        reach = [max(abs(float((t - centre) @ frame[k])) for t in targets) for k in (0, 1)]
        if len(members) == 1 and members[0] in foot_axes:  # one sole: the slab turns with it
            nx = foot_axes[members[0]][0] - frame[2] * float(foot_axes[members[0]][0] @ frame[2])
            nx /= np.linalg.norm(nx)
            frame = np.stack([nx, np.cross(frame[2], nx), frame[2]])
        own = np.vstack([(_footprint(robot, sol, n, foot_axes) - centre) @ frame[:2].T for n in members])
        needed = max(float(np.abs(own[:, k]).max()) - reach[k] for k in (0, 1))  # its soles, at their yaw
        pad = max(robot.limbs[n].patch_half_width for n in members) + SLAB_MARGIN
        for other in contacts:  # stop short of the contacts on other surfaces (stepping stones, uneven ground)
            if other in members:
                continue
            corners = _footprint(robot, sol, other, foot_axes) - centre
            height = corners @ frame[2]
            if height.min() > NEIGHBOUR_PLANE_DISTANCE or height.max() < -NEIGHBOUR_PLANE_DISTANCE:
                continue  # wholly off this slab's plane (a foot below a wall): no conflict
            uv = corners @ frame[:2].T
            # separated along slab axis k when the neighbour's extent lies wholly beyond reach_k + pad
            gap = max(max(float(uv[:, k].min()), float(-uv[:, k].max())) - reach[k] for k in (0, 1))
            pad = min(pad, gap - NEIGHBOUR_CLEARANCE)
        pad = max(pad, needed)
        slabs.append(
            Surface(
                f"{members[0]}_surface" if len(members) == 1 else "_".join(members) + "_surface",
                "slab",
                tuple(map(float, centre)),
                tuple(tuple(map(float, r)) for r in frame),
                (reach[0] + pad, reach[1] + pad),
                tuple(members),
            )
        )
    out = []
    lowest = min((float(sol.limbs[n].target[2]) for n in LIMB_NAMES if sol.limbs[n].mode == "contact"), default=0.0)
    if ground_limbs or lowest >= -GROUND_TOL:
        eye = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
        ground_z = 0.0
        dip = min((_lowest_corner(sl) for sl in slabs), default=0.0)
        clear_of: tuple[str, ...] = ()
        if not ground_limbs and dip < 0.0:
            ground_z = dip - GROUND_CLEARANCE  # a ramp through z = 0: the ground lies just below the ramp
        elif ground_limbs:  # a stone tilted through z = 0 beside a foot on the ground: its foot ignores the ground
            clear_of = tuple(n for sl in slabs if _lowest_corner(sl) < GROUND_CLEARANCE for n in sl.limbs)
        out.append(
            Surface(
                "ground",
                "ground",
                (0.0, 0.0, ground_z),
                eye,
                (float("inf"), float("inf")),
                tuple(ground_limbs),
                clear_of,
            )
        )
    return out + slabs


def create_scene(pb: object, client: int, surfaces: list[Surface]) -> dict[str, int]:
    """Create the surfaces as static bodies in a PyBullet client; returns surface name → body id."""
    from scipy.spatial.transform import Rotation

    ids: dict[str, int] = {}
    for s in surfaces:
        frame = np.asarray(s.frame, dtype=float)
        quat = Rotation.from_matrix(frame.T).as_quat().tolist()  # columns Nx, Ny, Nz
        if s.kind == "ground":
            col = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=client)
            vis = pb.createVisualShape(
                pb.GEOM_BOX,
                halfExtents=[2.0, 2.0, 0.001],
                rgbaColor=[0.85, 0.85, 0.8, 1.0],
                physicsClientId=client,
            )
            body = pb.createMultiBody(0.0, col, vis, list(s.point), [0.0, 0.0, 0.0, 1.0], physicsClientId=client)
        else:
            half = [s.half_extents[0], s.half_extents[1], SLAB_THICKNESS / 2]
            centre = np.asarray(s.point) - frame[2] * SLAB_THICKNESS / 2
            col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=client)
            vis = pb.createVisualShape(
                pb.GEOM_BOX, halfExtents=half, rgbaColor=[0.6, 0.75, 0.6, 1.0], physicsClientId=client
            )
            body = pb.createMultiBody(0.0, col, vis, centre.tolist(), quat, physicsClientId=client)
        pb.changeDynamics(
            body,
            -1,
            lateralFriction=1.0,
            restitution=0.0,
            rollingFriction=0.0,
            spinningFriction=0.0,
            physicsClientId=client,
        )
        ids[s.name] = body
    return ids
