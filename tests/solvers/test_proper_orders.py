"""Root joint limits in the six proper Euler orders (a, b, a) (solvers.robots.euler): the angles round-trip
through the segment vectors on both branches of the middle angle and with a reference frame, the vector NLP's
limit constraints hold inside the ranges and fail outside, the joint model turns the angles into the same
vectors, and a middle range across 0 is refused."""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from solvers import canonical_task, coman
from solvers.errors import InvalidRobotError
from solvers.joint.coordinates import N_BASE, coordinates_from_vectors, limb_vectors
from solvers.nlp.angles import WIDE_SECTOR_EPS, wide_sector
from solvers.nlp.joint_torques import joint_torques
from solvers.robots.euler import PROPER_ORDERS, RootConvention, batch_root_angles, order_keys, root_angles, root_frame
from solvers.robots.model import LIMB_NAMES, JointRange, RobotModel, robot_fingerprint
from solvers.vector.nlp import build_posture_nlp
from tests.solvers.test_root_orders import (
    assert_rows_hold_inside_and_fail_outside,
    limit_values,
    posture_vector,
    violation,
)

ORDERS = list(PROPER_ORDERS)
IDS = ["-".join(o) for o in ORDERS]
FIRST, MIDDLE, LAST = (-1.0, 0.6), (0.3, 1.9), (-0.9, 0.7)  # the middle on one side of 0 (branch +1)
REFERENCE = tuple(tuple(float(v) for v in row) for row in Rotation.from_rotvec([0.1, -0.2, 0.15]).as_matrix())


WIDE_LAST = (-2.3, 2.1)  # wider than pi: one smooth row (`wide_sector`)


def robot_with_proper_order(
    order: tuple[str, str, str], branch: int = 1, reference=REFERENCE, last: tuple[float, float] = LAST
) -> RobotModel:
    """coman() with every limb's root in the proper `order`, the test's ranges by position (the middle negated
    for branch −1, the last `last`) and the reference frame `reference`."""
    base = coman()
    middle = MIDDLE if branch > 0 else (-MIDDLE[1], -MIDDLE[0])
    limbs = {}
    for name, limb in base.limbs.items():
        ranges = {k: JointRange(*r) for k, r in zip(order_keys(order), (FIRST, middle, last), strict=True)}
        limbs[name] = dataclasses.replace(limb, root_order=order, root_reference=reference, **ranges)
    return base.with_changes(limbs=limbs)


def random_angles(rng: np.random.Generator, order: tuple[str, str, str], branch: int) -> dict[str, float]:
    """First and last in (-pi, pi), the middle in (0, pi) times the branch, off the singular 0 and pi."""
    first, middle, last = order_keys(order)
    return {first: rng.uniform(-3.1, 3.1), middle: branch * rng.uniform(0.05, 3.09), last: rng.uniform(-3.1, 3.1)}


@pytest.mark.parametrize("order", ORDERS, ids=IDS)
@pytest.mark.parametrize("branch", [1, -1])
def test_angles_round_trip_through_the_segment_vectors(order, branch):
    rng = np.random.default_rng(0)
    torso = Rotation.random(random_state=1).as_matrix().T  # rows e1, e2, e3 in the world
    for reference in (None, REFERENCE):
        conv = RootConvention(order, branch, reference)
        X1, Y1, expected = [], [], []
        for _ in range(50):
            angles = random_angles(rng, order, branch)
            B = root_frame(angles, conv)
            y1, x1 = torso.T @ B[:, 1], -(torso.T @ B[:, 2])
            assert root_angles(torso, x1, y1, conv) == pytest.approx(angles, abs=1e-9)
            X1.append(torso @ x1)
            Y1.append(torso @ y1)
            expected.append(angles)
        batch = batch_root_angles(np.array(X1), np.array(Y1), conv)
        for k in order_keys(order):
            assert batch[k] == pytest.approx([a[k] for a in expected], abs=1e-9)


def test_the_frame_is_the_product_of_the_three_turns():
    """yaw-roll-yaw is scipy's intrinsic ZXZ, roll-pitch-roll XYX (a wrong slot or product order fails)."""
    angles = {"root_yaw": 0.4, "root_roll": 0.9, "root_pitch": -0.5}  # yaw-roll-yaw: the last yaw in root_pitch
    expect = Rotation.from_euler("ZXZ", [0.4, 0.9, -0.5]).as_matrix()
    assert root_frame(angles, ("yaw", "roll", "yaw")) == pytest.approx(expect, abs=1e-12)
    angles = {"root_roll": 0.4, "root_pitch": 0.9, "root_yaw": -0.5}
    expect = Rotation.from_euler("XYX", [0.4, 0.9, -0.5]).as_matrix()
    assert root_frame(angles, ("roll", "pitch", "roll")) == pytest.approx(expect, abs=1e-12)


@pytest.mark.parametrize("order", ORDERS[:2], ids=IDS[:2])
def test_the_singular_frame_is_one_turn_about_the_first_axis(order):
    """β = 0: only α + γ is defined; the numeric angles put it all on the last angle."""
    first, middle, last = order_keys(order)
    B = root_frame({first: 0.3, middle: 0.0, last: 0.4}, order)
    back = root_angles(np.eye(3), -B[:, 2], B[:, 1], order)
    assert back == pytest.approx({first: 0.0, middle: 0.0, last: 0.7}, abs=1e-12)


@pytest.mark.parametrize("order", ORDERS, ids=IDS)
@pytest.mark.parametrize("branch", [1, -1])
def test_the_frames_along_both_ends_of_the_first_axis_read_back_to_themselves(order, branch):
    """β = 0 (B = R_a(α + γ)) and β = ±pi (B = R_a(α − γ) R_b(pi)): the numeric and batch angles (α = 0) rebuild
    the same frame; at ±pi γ is −(α − γ), not α − γ."""
    first, middle, last = order_keys(order)
    for beta, expect_last in ((0.0, 0.3 + 0.4), (np.pi, -(0.3 - 0.4))):
        conv = RootConvention(order, branch, REFERENCE)
        B = root_frame({first: 0.3, middle: branch * beta, last: 0.4}, conv)
        y1, x1 = B[:, 1], -B[:, 2]
        back = root_angles(np.eye(3), x1, y1, conv)
        assert back[first] == 0.0 and back[last] == pytest.approx(expect_last, abs=1e-12)
        assert root_frame(back, conv) == pytest.approx(B, abs=1e-12)
        batch = batch_root_angles(x1[None], y1[None], conv)
        assert root_frame({k: float(v[0]) for k, v in batch.items()}, conv) == pytest.approx(B, abs=1e-12)


@pytest.mark.parametrize("branch", [1, -1])
def test_joint_torques_at_the_singular_frames_are_those_about_the_read_middle_axis(branch):
    """a1 × a3 = 0 at β = 0 and ±pi: the middle joint's torque is about its axis at the read α = 0 (the torso's
    axis b), finite, not 0 / 0; off the singular frame it is about R_a(α) e_b."""
    order = ("yaw", "roll", "yaw")
    limb = robot_with_proper_order(order, branch).limbs["larm"]
    first, middle, last = order_keys(order)
    torso = tuple(np.eye(3))
    t1, t2 = np.array([1.0, 2.0, 3.0]), np.zeros(3)
    for beta, alpha in ((0.0, 0.3), (np.pi, 0.3), (0.8, 0.3)):
        angles = {first: alpha, middle: branch * beta, last: 0.4}
        B = root_frame(angles, limb.root)
        tau = joint_torques(limb, torso, -B[:, 2], B[:, 1], t1, t2)
        read = root_angles(np.eye(3), -B[:, 2], B[:, 1], limb.root)
        a2 = root_frame({first: read[first], middle: 0.0, last: 0.0}, order)[:, 0]  # R_z(α) e_x
        assert np.isfinite(tau[middle]) and tau[middle] == pytest.approx(float(a2 @ t1), abs=1e-12)


@pytest.mark.parametrize("order", ORDERS, ids=IDS)
@pytest.mark.parametrize(("branch", "last"), [(1, LAST), (-1, LAST), (1, WIDE_LAST), (-1, WIDE_LAST)])
def test_limit_constraints_hold_inside_the_ranges_and_fail_outside(order, branch, last):
    robot = robot_with_proper_order(order, branch, last=last)
    assert robot.limbs["lleg"].root.branch == branch
    nlp = build_posture_nlp(robot, canonical_task("standing"), joint_limits=True)
    torso = Rotation.random(random_state=2).as_matrix().T
    assert_rows_hold_inside_and_fail_outside(nlp, torso, robot)
    inside = {n: {k: 0.5 * (r.lower + r.upper) for k, r in robot.limbs[n].ranges.items()} for n in LIMB_NAMES}

    def vector(limbs: dict[str, dict[str, float]]) -> np.ndarray:
        return posture_vector(nlp, torso, limbs, robot)

    # the other branch's frame (the middle angle's sign flipped) is outside too, in all three root blocks
    limbs = {n: dict(inside[n]) for n in LIMB_NAMES}
    limbs["lleg"][order_keys(order)[1]] *= -1
    bad = {name for name, v in limit_values(nlp, vector(limbs)).items() if violation(v) > 1e-3}
    assert bad and bad <= {f"lleg.{k}" for k in order_keys(order)}


@pytest.mark.parametrize("order", ORDERS, ids=IDS)
def test_joint_model_turns_the_angles_into_the_same_vectors(order):
    for branch in (1, -1):
        robot = robot_with_proper_order(order, branch)
        rng = np.random.default_rng(4)
        R = Rotation.random(random_state=5).as_matrix()  # columns e1, e2, e3
        limbs, q = {}, []
        for n in LIMB_NAMES:
            angles = random_angles(rng, order, branch) | {"middle": rng.uniform(-1.0, 1.0)}
            qn = np.array([angles[k] for k in ("root_pitch", "root_roll", "root_yaw", "middle")])
            x1, x2, y1 = limb_vectors(R, qn, np, robot.limbs[n].root)
            B = R.T @ np.column_stack([np.cross(x1, y1), y1, -x1])
            assert np.allclose(B, root_frame(angles, robot.limbs[n].root), atol=1e-12)
            limbs[n] = (x1, y1, x2)
            q += list(qn)
        back = coordinates_from_vectors(R.T, limbs, {n: robot.limbs[n].root for n in LIMB_NAMES})
        assert back[N_BASE - 3 :] == pytest.approx(np.array(q), abs=1e-9)


def test_a_middle_range_across_zero_is_refused_and_the_json_round_trips():
    order = ("yaw", "roll", "yaw")
    robot = robot_with_proper_order(order)
    back = RobotModel.from_dict(robot.to_dict())
    assert back.limbs["larm"].root == robot.limbs["larm"].root
    assert robot_fingerprint(back) == robot_fingerprint(robot)
    assert all("root_reference" not in d for d in coman().to_dict()["limbs"].values())
    limb = robot.limbs["larm"]
    with pytest.raises(InvalidRobotError, match=r"larm\.root_roll .* crosses 0"):
        robot.with_changes(limbs={**robot.limbs, "larm": dataclasses.replace(limb, root_roll=JointRange(-0.2, 1.0))})
    for beyond in (JointRange(2.0, 3.3), JointRange(-3.3, -2.0)):  # across ±pi: neither branch reads it
        with pytest.raises(InvalidRobotError, match=r"larm\.root_roll .* leaves \[-pi, pi\]"):
            robot.with_changes(limbs={**robot.limbs, "larm": dataclasses.replace(limb, root_roll=beyond)})
    for edge in (JointRange(0.5, np.pi), JointRange(-np.pi, -0.5)):  # ending at ±pi itself is allowed
        robot.with_changes(limbs={**robot.limbs, "larm": dataclasses.replace(limb, root_roll=edge)})
    with pytest.raises(InvalidRobotError, match="root_reference"):
        bad = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, -1.0))  # a reflection
        robot.with_changes(limbs={**robot.limbs, "larm": dataclasses.replace(limb, root_reference=bad)})


@pytest.mark.parametrize("half_width", [2.2, 2.44, 2.9])
def test_the_wide_sector_rows_conservative_band_is_cot_w_eps_over_r(half_width):
    """The smoothing moves each bound inwards by up to |cot w| ε / r (w the half-width): the row is ≥ 0 beyond
    that band and < 0 somewhere inside the band k ε / r, k = −cos w (which understates it for w > pi / 2)."""
    lo, hi = -half_width + 0.1, half_width + 0.1
    S, C = ca.SX.sym("S"), ca.SX.sym("C")
    row = ca.Function("row", [S, C], [wide_sector(S, C, lo, hi)])
    k, cot = -np.cos(half_width), abs(1.0 / np.tan(half_width))
    for r in (1.0, 0.1, 0.02):
        band = cot * WIDE_SECTOR_EPS / r
        for a in (lo + 1.001 * band, hi - 1.001 * band):
            assert float(row(r * np.sin(a), r * np.cos(a))) > 0, (r, a)
        a = hi - 0.99 * k * WIDE_SECTOR_EPS / r
        assert float(row(r * np.sin(a), r * np.cos(a))) < 0, r


def test_the_wide_sector_row_holds_exactly_inside_its_range():
    """atan2(S, C) ∈ [lo, hi] with hi − lo ≥ pi: the row is ≥ 0 inside (up to the smoothing's |cot w| ε / r) and < 0
    outside, for any scale r; 0 at r = 0 (the singular frame); a range narrower than pi is refused by the model
    on a Tait–Bryan root and by every angle but a proper root's first and last."""
    lo, hi = -2.3, 2.1
    S, C = ca.SX.sym("S"), ca.SX.sym("C")
    row = ca.Function("row", [S, C], [wide_sector(S, C, lo, hi)])
    angles = np.linspace(-np.pi, np.pi, 721)
    for r in (1.0, 0.3, 0.05):
        values = np.array([float(row(r * np.sin(a), r * np.cos(a))) for a in angles])
        inside = (angles >= lo) & (angles <= hi)
        margin = 2 * WIDE_SECTOR_EPS / r  # [rad] the smoothing's conservative band at the bounds
        clear_in = (angles >= lo + margin) & (angles <= hi - margin)
        assert np.all(values[clear_in] > 0) and np.all(values[~inside] < 0), r
    assert float(row(0.0, 0.0)) == pytest.approx(0.0, abs=1e-15)
    limb = coman().limbs["larm"]
    with pytest.raises(InvalidRobotError, match="below pi"):
        coman().with_changes(limbs={**coman().limbs, "larm": dataclasses.replace(limb, root_yaw=JointRange(-2.0, 2.0))})
    robot = robot_with_proper_order(("yaw", "roll", "yaw"))
    with pytest.raises(InvalidRobotError, match="below pi"):  # the middle of a proper root stays narrower
        larm = dataclasses.replace(robot.limbs["larm"], root_roll=JointRange(0.0, 3.2))
        robot.with_changes(limbs={**robot.limbs, "larm": larm})
