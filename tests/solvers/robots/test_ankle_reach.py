"""A flat sole's ankle reach (`Limb.ankle`, `solvers.robots.ankles`, `solvers.nlp.ankle_limits`).

The reach is read from the robot's own file (pinocchio moves its ankle joints), the NLP keeps the model's ankle
angles in it on a patch contact, and the check is the real robot's: `solvers.robots.posture.joint_configuration`
turns the real ankle joints, within their URDF ranges, to lay the sole on the surface by its own least squares
(no use of the model's ankle angles) and reports the angle by which it misses."""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np
import pytest

from solvers import PostureProblem, canonical_task
from solvers.errors import InvalidRobotError
from solvers.nlp.ankle_limits import ankle_expressions
from solvers.robots.ankles import model_ankle_angles
from solvers.robots.model import AnkleReach, JointRange, RobotModel, robot_fingerprint
from solvers.tasks.task import Task, contact

pytest.importorskip("pinocchio")

from solvers.robots import load_urdf_robot
from solvers.robots.posture import joint_configuration


@pytest.fixture(scope="module")
def talos():
    return load_urdf_robot("talos")


def without_reach(robot: RobotModel) -> RobotModel:
    return robot.with_changes(limbs={n: dataclasses.replace(leg, ankle=None) for n, leg in robot.limbs.items()})


def slope(robot: RobotModel, normal: np.ndarray) -> Task:
    """Standing with the left sole on a plane of unit `normal`."""
    base = canonical_task("standing", robot)
    lleg = contact(base.limbs["lleg"].point + np.array([0.0, 0.0, 0.02]), normal, contact_type="patch")
    return Task("slope", {**base.limbs, "lleg": lleg})


def sideways(deg: float) -> np.ndarray:
    a = math.radians(deg)
    return np.array([0.0, -math.sin(a), math.cos(a)])


def test_the_talos_reach_is_its_ankle_joints_ranges(talos):
    """The Talos ankle pitches about its knee axis, then rolls: the fit is exact and the model's ranges are the
    URDF joints' (leg_*_5 pitch, leg_*_6 roll) through the angles at the reference."""
    joints = {j.name: j for j in talos.limbs["lleg"].joints}
    for n, (pitch_joint, roll_joint) in {"lleg": ("leg_left_5_joint", "leg_left_6_joint")}.items():
        reach = talos.model.limbs[n].ankle
        assert reach is not None
        for rng, joint in ((reach.pitch, joints[pitch_joint]), (reach.roll, joints[roll_joint])):
            lo, hi = joint.urdf_range
            assert rng.upper - rng.lower == pytest.approx(hi - lo, abs=1e-9)
        assert np.allclose(reach.axes, np.eye(3), atol=1e-9)
    row = next(f for f in talos.fidelity if f["segment"] == "lleg.lower")
    assert row["ankle_fit_miss_rad"] < 1e-9


def test_the_g1_reach_is_what_its_real_ankle_reaches():
    """The G1's ankle frame is read in the shank frame the model's reference angles define (y1 its knee axis
    orthogonal to x1; `solvers.robots.joints.urdf_limb`): on a 25-degree side slope the optimum puts the model's
    roll at its bound and the real joints then lay the sole flat at the model's angles. The case that must fail:
    a frame read with y1 orthogonal to the file's x2 too was turned 4.8 deg about the shank (a 2 mm offset on a
    nearly straight knee) and left the real ankle 1.1 deg short there."""
    g1 = load_urdf_robot("g1", ankle=True)
    assert next(f for f in g1.fidelity if f["segment"] == "lleg.lower")["ankle_fit_miss_rad"] < 1e-9
    sol = PostureProblem(g1.model, slope(g1.model, sideways(25)), "III").solve(seed=0)
    assert sol.success, sol.status
    ls = sol.limbs["lleg"]
    reach = g1.model.limbs["lleg"].ankle
    pitch, roll = model_ankle_angles(np.asarray(ls.surface_frame)[2], ls.directions[1], ls.middle_axis, reach.axes)
    assert roll == pytest.approx(reach.roll.upper, abs=1e-6)
    q, misses = joint_configuration(g1, dataclasses.replace(sol, robot=g1.model.name))
    assert misses["lleg.end"] < 1e-4
    assert (q["left_ankle_pitch_joint"], q["left_ankle_roll_joint"]) == pytest.approx((pitch, roll), abs=1e-4)


def real_ankle_misses(talos, task: Task, others: dict[str, RobotModel]) -> dict[str, float]:
    """The real left ankle's miss [rad] (`joint_configuration`) at the optimum of `task` (variant III, seed 0)
    on the robot with its reach ("reach") and on each of `others`."""
    misses = {}
    for label, robot in {"reach": talos.model, **others}.items():
        sol = PostureProblem(robot, task, "III").solve(seed=0)
        assert sol.success, (label, sol.status)
        sol = dataclasses.replace(sol, robot=talos.model.name)
        misses[label] = joint_configuration(talos, sol)[1]["lleg.end"]
    return misses


def test_on_a_35_degree_side_slope_the_real_ankle_reaches_only_with_the_reach(talos):
    """The case that must fail: without the reach the optimum rolls the ankle past its 30 deg (7.6 deg short on
    the real joints); with it the real joints lay the sole flat."""
    misses = real_ankle_misses(talos, slope(talos.model, sideways(35)), {"none": without_reach(talos.model)})
    assert misses["reach"] < 1e-3
    assert misses["none"] > math.radians(5)


@pytest.mark.parametrize("turn", [0.0, 0.3])
def test_the_rows_hold_exactly_inside_the_reach(turn):
    """The NLP's rows at sole normals of known ankle angles: ≥ 0 (roll between its sines) inside, < 0 outside,
    for an ankle frame along the shank's and one turned by `turn` about w (a knee axis off the ankle's)."""
    c, s_ = math.cos(turn), math.sin(turn)
    axes = ((c, s_, 0.0), (-s_, c, 0.0), (0.0, 0.0, 1.0))
    reach = AnkleReach(JointRange(-0.8, 0.5), JointRange(-0.3, 0.2), axes)
    x2, y1 = ca.SX.sym("x2", 3), ca.SX.sym("y1", 3)
    n = ca.SX.sym("n", 3)
    f = ca.Function("ankle", [n, x2, y1], list(ankle_expressions(reach, n, x2, y1)))
    shank_x2, shank_y1 = np.array([0.0, 0.0, -1.0]), np.array([0.0, 1.0, 0.0])
    u, y, w = (np.array(row) for row in axes)  # the shank frame (u, y1, w) is the world's here
    for pitch in (-0.9, -0.79, 0.0, 0.49, 0.55):
        for roll in (-0.35, -0.29, 0.0, 0.19, 0.25):
            normal = math.cos(roll) * math.sin(pitch) * u - math.sin(roll) * y + math.cos(roll) * math.cos(pitch) * w
            angles = model_ankle_angles(normal, shank_x2, shank_y1, np.array(axes))
            assert angles == pytest.approx((pitch, roll), abs=1e-12)
            s, c, r = (float(v) for v in f(normal, shank_x2, shank_y1))
            pitch_rows = [s * math.cos(-0.8) - c * math.sin(-0.8), c * math.sin(0.5) - s * math.cos(0.5)]
            inside_pitch = -0.8 <= pitch <= 0.5
            assert (min(pitch_rows) >= 0) == inside_pitch, (pitch, roll)
            assert (math.sin(-0.3) <= r <= math.sin(0.2)) == (-0.3 <= roll <= 0.2), (pitch, roll)


def test_a_reach_is_a_foots_and_round_trips_through_json(talos):
    robot = talos.model
    data = robot.to_dict()
    assert RobotModel.from_dict(data).limbs["lleg"].ankle == robot.limbs["lleg"].ankle
    assert robot_fingerprint(RobotModel.from_dict(data)) == robot_fingerprint(robot)
    arm = robot.limbs["larm"]
    with pytest.raises(InvalidRobotError, match="foot"):
        robot.with_changes(limbs={**robot.limbs, "larm": dataclasses.replace(arm, ankle=robot.limbs["lleg"].ankle)})
    wide = dataclasses.replace(robot.limbs["lleg"].ankle, roll=JointRange(-2.0, 0.3))
    with pytest.raises(InvalidRobotError, match="roll"):
        robot.with_changes(limbs={**robot.limbs, "lleg": dataclasses.replace(robot.limbs["lleg"], ankle=wide)})


def forwards(deg: float) -> np.ndarray:
    a = math.radians(deg)
    return np.array([math.sin(a), 0.0, math.cos(a)])


def mirrored_pitch(robot: RobotModel) -> RobotModel:
    """The reach with each pitch range mirrored about 0 (a sign slip in the fit's range): as wide, the wrong way."""
    limbs = {}
    for n, limb in robot.limbs.items():
        if limb.ankle is not None:
            p = limb.ankle.pitch
            flipped = dataclasses.replace(limb.ankle, pitch=JointRange(-p.upper, -p.lower))
            limb = dataclasses.replace(limb, ankle=flipped)
        limbs[n] = limb
    return robot.with_changes(limbs=limbs)


def test_on_a_55_degree_fore_aft_slope_the_pitch_range_has_its_sign(talos):
    """The Talos ankle pitch range (-1.309, 0.768) is not symmetric: on a 55-degree slope the real ankle still
    lays the sole flat at the optimum. The case that must fail: the same range mirrored about 0 (its width
    unchanged, so the range-width test cannot see it) leaves the real ankle 10 deg short (at 50 degrees the
    mirrored optimum happens to stay within the real range since the leg ends on its collision sole)."""
    misses = real_ankle_misses(talos, slope(talos.model, forwards(55)), {"mirrored": mirrored_pitch(talos.model)})
    assert misses["reach"] < 1e-3
    assert misses["mirrored"] > math.radians(5)
