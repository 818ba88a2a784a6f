"""A posture's angles round-trip between the real robot's joints and the model, in every root axis order
(solvers.robots.posture); the forward direction is pinocchio's own kinematics."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from solvers import PostureProblem, canonical_task
from solvers.errors import InvalidRobotError
from solvers.robots import load_urdf_robot
from solvers.robots.euler import order_keys
from solvers.robots.kinematics import root_and_middle_angles
from solvers.robots.posture import joint_configuration, model_frame, root_and_middle_joints
from tests.solvers.robots import synthetic
from tests.solvers.robots.synthetic import Options, humanoid_urdf

pin = pytest.importorskip("pinocchio")

ORDERS = list(itertools.permutations("xyz"))


def model_angles_from_pinocchio(
    lumped, limb: str, q_urdf: dict[str, float], reference: dict[str, float] | None = None
) -> dict[str, float]:
    """The model angles the NLP would see for the real robot at `q_urdf` (joints of `limb`, the others at the
    `reference`, default 0): the thigh's rotation from the reference, by pinocchio's forward kinematics,
    applied to the reference limb frame."""
    info = lumped.limbs[limb]
    model = pin.buildModelFromUrdf(lumped.source)
    data = model.createData()
    axes = np.asarray(lumped.torso_axes)  # rows: e1, e2, e3 in the root link frame

    def rotation_of(joint: str, q: np.ndarray) -> np.ndarray:
        pin.forwardKinematics(model, data, q)
        return axes @ data.oMi[model.getJointId(joint)].rotation @ axes.T

    q = pin.neutral(model)
    for name, value in (reference or {}).items():
        q[model.joints[model.getJointId(name)].idx_q] = value
    ref_upper = rotation_of(info.chain.root[2], q)
    ref_lower = rotation_of(info.chain.middle, q)
    for name, value in q_urdf.items():
        q[model.joints[model.getJointId(name)].idx_q] = value
    turn_upper = rotation_of(info.chain.root[2], q) @ ref_upper.T
    turn_lower = rotation_of(info.chain.middle, q) @ ref_lower.T
    frame = model_frame(info.reference_angles, info.root)  # columns z1, y1, -x1 at the reference
    z1_ref, y1_ref, x1_ref = frame[:, 0], frame[:, 1], -frame[:, 2]
    c, s = np.cos(info.reference_angles["middle"]), np.sin(info.reference_angles["middle"])
    x2_ref = c * x1_ref - s * z1_ref  # x1 turned by the reference middle angle about y1
    x1, y1, x2 = turn_upper @ x1_ref, turn_upper @ y1_ref, turn_lower @ x2_ref
    return root_and_middle_angles(np.eye(3), x1, y1, x2, info.root)


def sample(info, rng: np.random.Generator, keep_away_from_zero: set[str] = frozenset()) -> dict[str, float]:
    out = {}
    for joint in info.joints[:4]:
        lo, hi = max(joint.urdf_range[0], -1.0), min(joint.urdf_range[1], 1.0)
        if joint.name in keep_away_from_zero:
            lo = max(lo, 0.3) if hi > 0.3 else lo
        out[joint.name] = float(rng.uniform(lo + 0.1 * (hi - lo), hi - 0.1 * (hi - lo)))
    return out


@pytest.mark.parametrize("order", ORDERS, ids=["".join(o) for o in ORDERS])
def test_root_angles_round_trip_in_every_axis_order(tmp_path, order):
    path = tmp_path / "robot.urdf"
    path.write_text(humanoid_urdf(Options(hip_axes=order)))
    lumped = load_urdf_robot(path)
    info = lumped.limbs["lleg"]
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = sample(info, rng)
        angles = model_angles_from_pinocchio(lumped, "lleg", q)
        back, miss = root_and_middle_joints(info, angles)
        assert miss < 1e-6
        assert back == pytest.approx(q, abs=1e-6)


LETTERS = {"x": "roll", "y": "pitch", "z": "yaw"}
PROPER = [(a, b, a) for a, b in itertools.permutations("xyz", 2)]


def proper_hips(axes: tuple[str, str, str], sign: int) -> Options:
    """Synthetic hips about a, b, a: the middle joint's range on one side of 0 (`sign`), away from the singular 0."""
    middle = (0.2, 1.4) if sign > 0 else (-1.4, -0.2)
    return Options(hip_axes=axes, limits={"left_hip_b_joint": middle, "right_hip_b_joint": middle})


@pytest.mark.parametrize("order", PROPER, ids=["".join(o) for o in PROPER])
def test_root_angles_round_trip_in_every_proper_euler_order(tmp_path, order):
    """The leg read in its proper order (a, b, a) with the URDF's ranges, on both sides of 0 for the middle joint;
    pinocchio's frame maps back to the same joint angles."""
    for sign in (1, -1):
        path = tmp_path / f"robot{sign}.urdf"
        path.write_text(humanoid_urdf(proper_hips(order, sign)))
        lumped = load_urdf_robot(path)
        info, leg = lumped.limbs["lleg"], lumped.model.limbs["lleg"]
        assert leg.root_order == tuple(LETTERS[a] for a in order) and leg.root.branch == sign
        for joint, key in zip(info.joints[:3], order_keys(leg.root_order), strict=True):
            assert (leg.ranges[key].lower, leg.ranges[key].upper) == pytest.approx(joint.urdf_range, abs=1e-12)
        rng = np.random.default_rng(0)
        for _ in range(5):
            q = sample(info, rng)
            angles = model_angles_from_pinocchio(lumped, "lleg", q)
            assert angles == pytest.approx(
                {k: q[j.name] for k, j in zip(order_keys(leg.root_order), info.joints[:3], strict=True)}
                | {"middle": angles["middle"]},
                abs=1e-9,
            )  # the model angles are the joints' turns
            back, miss = root_and_middle_joints(info, angles)
            assert miss < 1e-6
            assert back == pytest.approx(q, abs=1e-6)


def test_a_proper_middle_range_across_zero_is_refused_naming_the_joint(tmp_path):
    path = tmp_path / "robot.urdf"
    path.write_text(humanoid_urdf(Options(hip_axes=("z", "x", "z"))))  # every joint in [-1.2, 0.8] rad
    with pytest.raises(InvalidRobotError, match=r"hip_b_joint.*crosses its reference angle"):
        load_urdf_robot(path)


def test_a_proper_order_posture_beyond_the_real_ranges_is_a_miss(tmp_path):
    """A last angle past its range and a middle angle below its range: the real joints, within their ranges,
    miss those frames (the nearest reachable frame, all three joints free, is nearer than the one angle's
    excess); the same angles inside the ranges are reached."""
    path = tmp_path / "robot.urdf"
    path.write_text(humanoid_urdf(proper_hips(("z", "x", "z"), 1)))
    info = load_urdf_robot(path).limbs["lleg"]
    inside = {"root_yaw": 0.3, "root_roll": 0.8, "root_pitch": -0.4, "middle": 0.5}
    assert root_and_middle_joints(info, inside)[1] < 1e-6
    _, miss = root_and_middle_joints(info, inside | {"root_pitch": -1.6})  # the last yaw: range [-1.2, 0.8]
    assert 0.1 < miss <= 0.4 + 1e-9
    _, miss = root_and_middle_joints(info, inside | {"root_roll": 0.05})  # below the middle's 0.2
    assert 0.02 < miss <= 0.15 + 1e-9


@pytest.mark.parametrize(
    ("robot", "limb"),
    [("g1", "lleg"), ("g1", "rarm"), ("talos", "rleg"), ("talos", "larm"), ("talos", "rarm")],
)
def test_root_angles_round_trip_on_real_robots(robot, limb):
    lumped = load_urdf_robot(robot)
    info = lumped.limbs[limb]
    rng = np.random.default_rng(1)
    proper = info.root_axes == ("yaw", "roll", "yaw")  # the Talos shoulder
    root, middle = (np.asarray(p) for p in info.points[:2])
    x1_ref = (middle - root) / np.linalg.norm(middle - root)  # the real upper segment at the reference
    assert -model_frame(info.reference_angles, info.root)[:, 2] == pytest.approx(x1_ref, abs=1e-9)
    away = {info.joints[1].name} if proper else set()  # off the singularity
    for _ in range(5):
        q = sample(info, rng, away)
        angles = model_angles_from_pinocchio(lumped, limb, q)
        if proper:  # read from the reference frame, the model angles are the joints' turns exactly
            keys = order_keys(info.root_order)
            assert [angles[k] for k in keys] == pytest.approx([q[j.name] for j in info.joints[:3]], abs=1e-9)
        back, miss = root_and_middle_joints(info, angles)
        assert miss < 1e-6
        assert back == pytest.approx(q, abs=1e-6)


def test_a_rotation_beyond_the_real_ranges_is_a_miss(tmp_path):
    path = tmp_path / "robot.urdf"
    path.write_text(humanoid_urdf())  # every joint in [-1.2, 0.8] rad
    info = load_urdf_robot(path).limbs["lleg"]
    angles = {"root_pitch": -2.0, "root_roll": 0.0, "root_yaw": 0.0, "middle": 0.0}
    q, miss = root_and_middle_joints(info, angles)
    assert miss == pytest.approx(0.8, abs=1e-6)
    assert q["left_hip_a_joint"] == pytest.approx(-1.2)


def test_solved_feet_lie_flat_on_the_real_robot():
    """G1 stairs_walls: the real foot's sole normal, from pinocchio at the mapped configuration, is the step's
    normal in the solved torso frame."""
    lumped = load_urdf_robot("g1")
    sol = PostureProblem(lumped.model, canonical_task("stairs_walls", lumped.model), variant="III").solve(seed=0)
    assert sol.success
    q_map, misses = joint_configuration(lumped, sol)
    assert max(misses.values()) < 1e-6
    model = pin.buildModelFromUrdf(str(Path(lumped.source)))
    data = model.createData()
    q = pin.neutral(model)
    for name, value in q_map.items():
        q[model.joints[model.getJointId(name)].idx_q] = value
    axes = np.asarray(lumped.torso_axes)

    def foot_rotation(limb: str, config: np.ndarray) -> np.ndarray:
        pin.forwardKinematics(model, data, config)
        return axes @ data.oMi[model.getJointId(lumped.limbs[limb].chain.joints[-1])].rotation @ axes.T

    for limb in ("rleg", "lleg"):
        turn = foot_rotation(limb, q) @ foot_rotation(limb, pin.neutral(model)).T
        normal = np.asarray(sol.torso_frame) @ np.asarray(sol.limbs[limb].surface_frame)[2]
        assert turn @ np.asarray(lumped.limbs[limb].sole_normal) == pytest.approx(normal, abs=1e-6)


def test_real_posture_of_a_robot_without_offsets_is_the_solution(tmp_path):
    """The synthetic humanoid's axes meet at its joint points, so the real robot at the mapped joint angles puts
    its knees, elbows, soles and hands where the solution does, and its CoM within the off-axis CoM parts."""
    from solvers.robots.posture import real_posture

    path = tmp_path / "robot.urdf"
    path.write_text(humanoid_urdf())
    lumped = load_urdf_robot(path)
    sol = PostureProblem(lumped.model, canonical_task("standing"), variant="III").solve(seed=0)
    assert sol.success
    real = real_posture(lumped, sol)
    assert max(real.misses.values()) < 1e-6
    assert max(g[0] for g in real.point_gaps.values()) < 1e-6  # knees and elbows
    assert max(real.point_gaps[arm][1] for arm in ("rarm", "larm")) < 1e-6  # hands
    for leg, side in (("rleg", "right"), ("lleg", "left")):  # the sole turns about the ankle, 6 cm above it
        ankle = abs(real.q[f"{side}_ankle_pitch_joint"]) + abs(real.q[f"{side}_ankle_roll_joint"])
        assert real.point_gaps[leg][1] <= synthetic.ANKLE_TO_SOLE * ankle + 1e-6
    lost = sum(r["com_off_axis"] * r["length_m"] * r["mass_kg"] for r in lumped.fidelity if "com_off_axis" in r)
    assert real.com_shift <= lost / lumped.model.total_mass + 1e-9


def test_real_posture_shows_the_g1_hip_offsets():
    """The G1's hip axes miss each other by up to 36 mm: in a deep hip flexion the real knee moves off the
    model's by centimetres, which the gap must show (a mapping that ignored the offsets would report 0)."""
    from solvers.robots.posture import real_posture

    lumped = load_urdf_robot("g1")
    sol = PostureProblem(lumped.model, canonical_task("quadruped_sym"), variant="III").solve(seed=0)
    real = real_posture(lumped, sol)
    assert max(real.misses.values()) < 1e-3  # the hip pitch at its bound; the roll and yaw axes tilt by 10 deg
    assert 0.02 < real.point_gaps["lleg"][0] < 0.1


def test_real_statics_base_wrench_is_the_net_wrench_on_the_real_robot():
    """g(q) - Σ J^T w on the floating base is minus the net wrench of gravity at the real CoM and the solved
    contact wrenches at the real contact points (computed here by hand): the frames, signs and points agree.
    The force part is zero (the real mass is the model's); the moment part is the model-to-robot gap."""
    from solvers.robots.posture import (
        free_flyer_configuration,
        free_flyer_model,
        real_point,
        real_posture,
        real_statics,
    )

    lumped = load_urdf_robot("g1")
    sol = PostureProblem(lumped.model, canonical_task("stairs_walls", lumped.model), variant="III").solve(seed=0)
    posture = real_posture(lumped, sol)
    statics = real_statics(lumped, sol, posture)
    model = free_flyer_model(lumped.source)
    data = model.createData()
    q = free_flyer_configuration(model, lumped, sol, posture.q)
    pin.forwardKinematics(model, data, q)
    origin = data.oMi[1].translation
    weight = lumped.model.total_mass * np.asarray(sol.gravity)
    net_force = weight.copy()
    net_moment = np.cross(np.asarray(posture.com) - origin, weight)
    for name, info in lumped.limbs.items():
        ls = sol.limbs[name]
        if ls.mode != "contact":
            continue
        point = real_point(model, lumped, data, model.getJointId(info.chain.joints[-1]), info.points[2])
        net_force += ls.force
        net_moment += np.cross(point - origin, ls.force) + ls.contact_torque
    assert np.asarray(statics.base_force) == pytest.approx(-net_force, abs=1e-6)
    assert np.linalg.norm(statics.base_force) < 1e-6 * lumped.model.weight
    assert np.asarray(statics.base_moment) == pytest.approx(
        -net_moment, abs=1e-5
    )  # 1.4e-6 N·m apart at the 0.83 N·m of this solution
    assert np.linalg.norm(statics.base_moment) > 0.5  # the offsets leave a moment [N·m]
    knee = lumped.limbs["lleg"].chain.middle
    assert statics.torques[knee] == pytest.approx(statics.model_torques[knee], rel=0.5)


def test_placed_contacts_lie_on_their_targets_on_the_real_robot():
    """G1 stairs_walls: the mapped posture's soles and hands miss their targets by centimetres (hip offsets);
    placed, every contact point lies on its target and the soles lie flat (pinocchio's kinematics)."""
    from solvers.robots.posture import real_posture

    lumped = load_urdf_robot("g1")
    sol = PostureProblem(lumped.model, canonical_task("stairs_walls", lumped.model), variant="III").solve(seed=0)
    mapped, placed = real_posture(lumped, sol), real_posture(lumped, sol, place_contacts=True)
    assert max(mapped.point_gaps[leg][1] for leg in ("rleg", "lleg")) > 0.02
    assert max(g[1] for g in placed.point_gaps.values()) < 1e-4
    model = pin.buildModelFromUrdf(lumped.source)
    data = model.createData()
    axes = np.asarray(lumped.torso_axes)

    def foot_rotation(leg: str, q_map: dict[str, float]) -> np.ndarray:
        q = pin.neutral(model)
        for name, value in q_map.items():
            q[model.joints[model.getJointId(name)].idx_q] = value
        pin.forwardKinematics(model, data, q)
        return axes @ data.oMi[model.getJointId(lumped.limbs[leg].chain.joints[-1])].rotation @ axes.T

    for leg in ("rleg", "lleg"):
        turn = foot_rotation(leg, placed.q) @ foot_rotation(leg, {}).T
        normal = np.asarray(sol.torso_frame) @ np.asarray(sol.limbs[leg].surface_frame)[2]
        assert turn @ np.asarray(lumped.limbs[leg].sole_normal) == pytest.approx(normal, abs=1e-3)


def test_a_reference_off_zero_shifts_ranges_and_round_trips(tmp_path):
    """A mapping's reference configuration (left knee at 0.3 rad, left hip_a at 0.2 rad): the model's angles
    change with q - reference, so its ranges shift by the reference and the mapped angles come back."""
    import json

    path = tmp_path / "robot.urdf"
    path.write_text(humanoid_urdf())
    mapping = tmp_path / "map.json"
    mapping.write_text(json.dumps({"reference": {"left_knee_joint": 0.3, "left_hip_a_joint": 0.2}}))
    lumped = load_urdf_robot(path, mapping)
    info = lumped.limbs["lleg"]
    knee = lumped.model.limbs["lleg"].middle
    ref = info.reference_angles["middle"]
    assert (knee.lower, knee.upper) == pytest.approx((ref - 1.2 - 0.3, ref + 0.8 - 0.3))
    rng = np.random.default_rng(2)
    for _ in range(3):
        q = sample(info, rng)
        angles = model_angles_from_pinocchio(lumped, "lleg", q, reference=lumped.reference)
        back, miss = root_and_middle_joints(info, angles)
        assert miss < 1e-6
        assert back == pytest.approx(q, abs=1e-6)
