"""Root joint limits in each of the six Tait–Bryan orders (solvers.robots.euler): the angles round-trip through
the segment vectors, the vector NLP's limit constraints (evaluated numerically on postures built from angles)
hold exactly inside the ranges, and the joint-space model turns the same angles into the same vectors."""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from solvers import PostureProblem, canonical_task, coman, make_problem
from solvers.joint.coordinates import N_BASE, N_LIMB, coordinates_from_vectors, limb_vectors
from solvers.robots.euler import DEFAULT_ORDER, TAIT_BRYAN_ORDERS, order_entries, root_angles, root_frame
from solvers.robots.kinematics import root_and_middle_angles
from solvers.robots.model import LIMB_NAMES, JointRange, RobotModel, robot_fingerprint
from solvers.vector.nlp import build_posture_nlp

ORDERS = list(TAIT_BRYAN_ORDERS)
IDS = ["-".join(o) for o in ORDERS]
# ranges by position in the order: first, middle (inside ±pi/2), last; all asymmetric about 0
FIRST, MIDDLE, LAST = (-1.0, 0.6), (-0.5, 0.8), (-0.9, 0.7)
OUTSIDE = 0.15  # [rad] beyond a bound


def robot_with_order(order: tuple[str, str, str]) -> RobotModel:
    """coman() with every limb's root in `order` and the test's ranges on its first, middle and last angle."""
    base = coman()
    limbs = {}
    for name, limb in base.limbs.items():
        ranges = {f"root_{r}": JointRange(*rng) for r, rng in zip(order, (FIRST, MIDDLE, LAST), strict=True)}
        limbs[name] = dataclasses.replace(limb, root_order=order, **ranges)
    return base.with_changes(limbs=limbs)


def random_angles(rng: np.random.Generator, order: tuple[str, str, str]) -> dict[str, float]:
    """Angles anywhere in the order's chart: first and last in (-pi, pi), middle in (-pi/2, pi/2)."""
    a, b, c = order
    return {
        f"root_{a}": rng.uniform(-3.1, 3.1),
        f"root_{b}": rng.uniform(-1.5, 1.5),
        f"root_{c}": rng.uniform(-3.1, 3.1),
    }


@pytest.mark.parametrize("order", ORDERS, ids=IDS)
def test_angles_round_trip_through_the_segment_vectors(order):
    rng = np.random.default_rng(0)
    torso = Rotation.random(random_state=1).as_matrix().T  # rows e1, e2, e3 in the world
    for _ in range(50):
        angles = random_angles(rng, order)
        B = root_frame(angles, order)  # columns z1, y1, -x1 in the torso frame
        assert np.allclose(B @ B.T, np.eye(3), atol=1e-12)
        z1, y1, x1 = torso.T @ B[:, 0], torso.T @ B[:, 1], -(torso.T @ B[:, 2])
        assert root_angles(torso, x1, y1, order) == pytest.approx(angles, abs=1e-9)
        x2 = np.cos(0.7) * x1 - np.sin(0.7) * z1
        back = root_and_middle_angles(torso, x1, y1, x2, order)
        assert back == pytest.approx({**angles, "middle": 0.7}, abs=1e-9)


def test_other_orders_read_other_angles_and_the_default_is_comans():
    """The decomposition depends on the order (a bug that ignored it would pass the round trip above)."""
    angles = {"root_pitch": 0.4, "root_roll": 0.3, "root_yaw": -0.5}
    frames = {order: root_frame(angles, order) for order in ORDERS}
    for a in ORDERS:
        for b in ORDERS:
            if a != b:
                assert not np.allclose(frames[a], frames[b], atol=1e-3)
    ry, rx, rz = (
        Rotation.from_euler(a, angles[f"root_{r}"]).as_matrix() for a, r in zip("yxz", DEFAULT_ORDER, strict=True)
    )
    assert frames[DEFAULT_ORDER] == pytest.approx(ry @ rx @ rz, abs=1e-12)
    talos = Rotation.from_euler("ZXY", [angles["root_yaw"], angles["root_roll"], angles["root_pitch"]])
    assert frames[("yaw", "roll", "pitch")] == pytest.approx(talos.as_matrix(), abs=1e-12)


def test_comans_entries_are_the_original_expressions():
    """pitch-roll-yaw: sin(roll) = e2·x1, pitch = atan2(-e1·x1, -e3·x1), yaw = atan2(e2·z1, e2·y1)."""
    ent = order_entries(DEFAULT_ORDER)
    as_tuple = (ent.middle, *ent.first, *ent.last)
    # Entry(row, column, sign): rows e1..e3, columns z1, y1, x1
    assert [(e.row, e.column, e.sign) for e in as_tuple] == [(1, 2, 1), (0, 2, -1), (2, 2, -1), (1, 0, 1), (1, 1, 1)]


def limit_values(nlp, x: np.ndarray) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Every limit block's (g, lbg, ubg) at x, from the NLP's own constraint expressions."""
    g = np.asarray(ca.Function("g", [nlp.w, nlp.p], [nlp.g])(x, np.zeros(nlp.p.numel()))).ravel()
    out = {}
    for name, sl in nlp.constraints.blocks.items():
        if name.split(".")[-1] in ("root_pitch", "root_roll", "root_yaw", "middle"):
            out[name] = (g[sl], nlp.lbg[sl], nlp.ubg[sl])
    return out


def posture_vector(nlp, torso: np.ndarray, limbs: dict[str, dict[str, float]], robot: RobotModel) -> np.ndarray:
    """The NLP's vector with the torso frame `torso` (rows e_i) and each limb at its angles (root and middle)."""
    V = nlp.variables
    x = np.zeros(V.size)
    for i in range(3):
        V.put(x, f"e{i + 1}", torso[i])
    for n, angles in limbs.items():
        B = torso.T @ root_frame(angles, robot.limbs[n].root)
        z1, y1, x1 = B[:, 0], B[:, 1], -B[:, 2]
        x2 = np.cos(angles["middle"]) * x1 - np.sin(angles["middle"]) * z1
        for block, v in (("x1", x1), ("x2", x2), ("y1", y1), ("z1", z1)):
            V.put(x, f"{n}.{block}", v)
    return x


def violation(values: tuple[np.ndarray, np.ndarray, np.ndarray]) -> float:
    g, lo, hi = values
    return float(max(np.max(lo - g), np.max(g - hi)))


@pytest.mark.parametrize("order", ORDERS, ids=IDS)
def test_limit_constraints_hold_inside_the_ranges_and_fail_outside(order):
    robot = robot_with_order(order)
    nlp = build_posture_nlp(robot, canonical_task("standing"), joint_limits=True)
    torso = Rotation.random(random_state=2).as_matrix().T
    assert_rows_hold_inside_and_fail_outside(nlp, torso, robot)


def assert_rows_hold_inside_and_fail_outside(nlp, torso: np.ndarray, robot: RobotModel) -> None:
    """Every limit row holds at 10 random postures inside the ranges (seed 3), and with one left-leg angle
    `OUTSIDE` a bound exactly that angle's block fails."""
    rng = np.random.default_rng(3)
    for _ in range(10):
        limbs = {}
        for n in LIMB_NAMES:
            limb = robot.limbs[n]
            limbs[n] = {k: rng.uniform(r.lower + 0.02, r.upper - 0.02) for k, r in limb.ranges.items()}
        values = limit_values(nlp, posture_vector(nlp, torso, limbs, robot))
        assert len(values) == 4 * len(LIMB_NAMES)
        assert max(violation(v) for v in values.values()) < -1e-4
    inside = {n: {k: 0.5 * (r.lower + r.upper) for k, r in robot.limbs[n].ranges.items()} for n in LIMB_NAMES}
    for key, rng_ in robot.limbs["lleg"].ranges.items():
        for angle in (rng_.lower - OUTSIDE, rng_.upper + OUTSIDE):
            limbs = {n: dict(inside[n]) for n in LIMB_NAMES}
            limbs["lleg"][key] = angle
            values = limit_values(nlp, posture_vector(nlp, torso, limbs, robot))
            bad = {name for name, v in values.items() if violation(v) > 1e-3}
            assert bad == {f"lleg.{key}"}, (key, angle, bad)


@pytest.mark.parametrize("order", ORDERS, ids=IDS)
def test_joint_model_turns_the_angles_into_the_same_vectors(order):
    """The joint-space model's forward kinematics and its inverse (scipy's Euler angles) in the limb's order."""
    robot = robot_with_order(order)
    rng = np.random.default_rng(4)
    R = Rotation.random(random_state=5).as_matrix()  # columns e1, e2, e3
    limbs, q = {}, []
    for n in LIMB_NAMES:
        angles = random_angles(rng, order) | {"middle": rng.uniform(-1.0, 1.0)}
        qn = np.array([angles[k] for k in ("root_pitch", "root_roll", "root_yaw", "middle")])
        x1, x2, y1 = limb_vectors(R, qn, np, order)
        B = R.T @ np.column_stack([np.cross(x1, y1), y1, -x1])
        assert np.allclose(B, root_frame(angles, order), atol=1e-12)
        limbs[n] = (x1, y1, x2)
        q += list(qn)
    orders = {n: robot.limbs[n].root_order for n in LIMB_NAMES}
    back = coordinates_from_vectors(R.T, limbs, orders)
    assert back[N_BASE - 3 :] == pytest.approx(np.array(q), abs=1e-9)
    assert N_LIMB == 4


def test_both_formulations_share_the_optimum_in_a_talos_like_order():
    """coman() with yaw-roll-pitch roots: the vector model's limits and the joint model's bounds are one set of
    postures, so variant I of both reaches one optimum, inside the ranges."""
    robot = robot_with_order(("yaw", "roll", "pitch"))
    task = canonical_task("single_support")
    vec = PostureProblem(robot, task, variant="III").solve(seed=0)
    joint = make_problem(robot, task, "III", model="joint").solve(init=vec)
    assert vec.success and joint.success
    assert joint.objective == pytest.approx(vec.objective, rel=1e-5)
    for ls in vec.limbs.values():
        assert ls.range_violations == {}
    at_bounds = [
        (n, k)
        for n in LIMB_NAMES
        for k, r in robot.limbs[n].ranges.items()
        if min(abs(vec.limbs[n].joint_angles[k] - r.lower), abs(vec.limbs[n].joint_angles[k] - r.upper)) < 1e-4
    ]
    assert at_bounds  # the test's narrow ranges bind somewhere: the limits are in force, not idle


def test_the_order_is_kept_in_json_and_the_fingerprint_but_not_for_the_default():
    robot = coman()
    assert all("root_order" not in d for d in robot.to_dict()["limbs"].values())
    talos_like = robot_with_order(("yaw", "roll", "pitch"))
    data = talos_like.to_dict()
    assert data["limbs"]["lleg"]["root_order"] == ["yaw", "roll", "pitch"]
    back = RobotModel.from_dict(data)
    assert back.limbs["lleg"].root_order == ("yaw", "roll", "pitch")
    assert robot_fingerprint(back) == robot_fingerprint(talos_like)
    default = {n: dataclasses.replace(limb, root_order=DEFAULT_ORDER) for n, limb in talos_like.limbs.items()}
    assert robot_fingerprint(talos_like.with_changes(limbs=default)) != robot_fingerprint(talos_like)


def test_the_middle_angle_of_the_order_must_lie_inside_a_quarter_turn():
    from solvers.errors import InvalidRobotError

    limb = coman().limbs["lleg"]
    with pytest.raises(InvalidRobotError, match=r"lleg.root_pitch must lie inside \(-pi/2, pi/2\)"):
        robot = coman()
        bad = dataclasses.replace(limb, root_order=("roll", "pitch", "yaw"))  # pitch [-2.0, 0.5] in the middle
        robot.with_changes(limbs={**robot.limbs, "lleg": bad})
    with pytest.raises(InvalidRobotError, match="root_order"):
        robot = coman()
        robot.with_changes(limbs={**robot.limbs, "lleg": dataclasses.replace(limb, root_order=("yaw", "yaw", "roll"))})
