"""The robot's own URDF in PyBullet (eval.verify.original): the file's masses, and a solved posture placed
where pinocchio puts the real robot."""

from __future__ import annotations

import math

import numpy as np
import pytest

from eval.verify._pybullet import connect, load_pybullet
from eval.verify.original import link_frame, load_flags, load_original, place_robot, prepare_urdf
from solvers import PostureProblem, canonical_task
from solvers.robots import load_urdf_robot

pin = pytest.importorskip("pinocchio")


@pytest.fixture
def client():
    c = connect()
    yield c
    load_pybullet().disconnect(c)


@pytest.mark.parametrize("name", ["g1", "talos"])
def test_pybullet_has_the_files_masses(client, tmp_path, name):
    """Without the zero inertials PyBullet gives the G1's four links without <inertial> 1 kg each."""
    lumped = load_urdf_robot(name)
    robot = load_original(client, lumped, tmp_path)
    assert robot.total_mass == pytest.approx(lumped.urdf_mass, rel=1e-9)
    assert set(robot.joints) == {j.name for info in lumped.limbs.values() for j in info.joints} | set(lumped.locked)


def test_prepared_copy_has_absolute_meshes(tmp_path):
    lumped = load_urdf_robot("g1")
    text = prepare_urdf(lumped.source, tmp_path).read_text()
    assert "package://" not in text and text.count('<mass value="0"') >= 4


def test_posture_placed_in_pybullet_is_pinocchios(client, tmp_path):
    """G1 stairs_walls, contacts placed: every PyBullet link frame where pinocchio's free-flyer model puts it."""
    from solvers.robots.posture import free_flyer_configuration, free_flyer_model, real_posture

    lumped = load_urdf_robot("g1")
    sol = PostureProblem(lumped.model, canonical_task("stairs_walls"), variant="III").solve(seed=0)
    posture = real_posture(lumped, sol, place_contacts=True)
    model = free_flyer_model(lumped.source)
    data = model.createData()
    q = free_flyer_configuration(model, lumped, sol, posture.q)
    pin.forwardKinematics(model, data, q)
    robot = load_original(client, lumped, tmp_path)
    place_robot(robot, data.oMi[1].translation, data.oMi[1].rotation, posture.q)
    for joint in robot.joints:
        position, rotation = link_frame(robot, joint)
        placement = data.oMi[model.getJointId(joint)]
        assert position == pytest.approx(placement.translation, abs=1e-6), joint
        assert rotation == pytest.approx(placement.rotation, abs=1e-6), joint


@pytest.mark.parametrize("name", ["g1", "talos"])
def test_pybullet_gravity_torques_are_pinocchios(client, tmp_path, name):
    """PyBullet's inverse dynamics of the loaded file, fixed base, at a random posture, against pinocchio's
    generalised gravity: the same robot (merging fixed links, PyBullet's masses moved by up to 20 N·m)."""
    lumped = load_urdf_robot(name)
    pb = load_pybullet()
    pb.setGravity(0, 0, -9.81, physicsClientId=client)
    path = prepare_urdf(lumped.source, tmp_path)
    body = pb.loadURDF(str(path), flags=load_flags(), useFixedBase=True, physicsClientId=client)
    model = pin.buildModelFromUrdf(lumped.source)
    data = model.createData()
    rng = np.random.default_rng(0)
    q = pin.neutral(model)
    movable = []
    for j in range(pb.getNumJoints(body, physicsClientId=client)):
        info = pb.getJointInfo(body, j, physicsClientId=client)
        if info[2] != pb.JOINT_FIXED:
            value = rng.uniform(-0.5, 0.5)
            q[model.joints[model.getJointId(info[1].decode())].idx_q] = value
            pb.resetJointState(body, j, value, physicsClientId=client)
            movable.append((info[1].decode(), value))
    zeros = [0.0] * len(movable)
    tau = pb.calculateInverseDynamics(body, [v for _, v in movable], zeros, zeros, physicsClientId=client)
    gravity = pin.computeGeneralizedGravity(model, data, q)
    expected = [gravity[model.joints[model.getJointId(n)].idx_v] for n, _ in movable]
    assert np.asarray(tau) == pytest.approx(np.asarray(expected), abs=1e-6)


def test_g1_single_support_holds_on_its_own_urdf_and_falls_without_feedforward():
    """The hold on the original file: with the real robot's feed-forward the G1 stands on one foot for 2 s;
    with none, the verifier's PD alone lets it fall; with 0.9 of it, the PD carries a larger share."""
    from eval.verify.original_hold import hold_on_original

    lumped = load_urdf_robot("g1")
    sol = PostureProblem(lumped.model, canonical_task("single_support"), variant="III").solve(seed=0)
    held = hold_on_original(lumped, sol)
    assert held.drift_m < 0.005 and held.rotation_rad < math.radians(1.0)
    weak = hold_on_original(lumped, sol, scale=0.9)
    assert weak.pd_share > 1.5 * held.pd_share
    fallen = hold_on_original(lumped, sol, scale=0.0)
    assert fallen.drift_m > 0.1


def test_hold_on_original_refuses_contacts_off_the_ground():
    from eval.verify.original_hold import hold_on_original
    from solvers.errors import InvalidSolutionError

    lumped = load_urdf_robot("g1")
    sol = PostureProblem(lumped.model, canonical_task("stairs_walls"), variant="III").solve(seed=0)
    with pytest.raises(InvalidSolutionError, match="ground"):
        hold_on_original(lumped, sol)
