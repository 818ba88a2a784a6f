"""The file's joint damping on the original URDF (`eval.verify.original_sim.remove_file_damping`): the iCub's
file gives every joint 1 N·m·s/rad, which PyBullet integrates explicitly. On a fixed base with its own gravity
torques, PyBullet's iCub stands still only without it (the case that must fail: with it, the wrists drift); and
the iCub standing, which fell with it (drift 641 mm), holds on its own file without it."""

from __future__ import annotations

import numpy as np
import pytest

from eval.verify._pybullet import connect, load_pybullet
from eval.verify.original_sim import remove_file_damping
from eval.verify.original_verify import verify_on_original
from solvers import PostureProblem
from solvers.robots import load_urdf_robot, resolve_robot
from solvers.tasks import canonical_task

pytest.importorskip("pinocchio")


def gravity_drift(remove: bool, steps: int = 80) -> tuple[float, dict[str, float]]:
    """The largest joint excursion [rad] of the iCub on a fixed base after `steps` steps of 0.5 ms with
    PyBullet's own gravity torques at q = 0 (motors off), and what `remove_file_damping` removed."""
    pb = load_pybullet()
    client = connect()
    try:
        pb.setGravity(0, 0, -9.81, physicsClientId=client)
        pb.setTimeStep(0.0005, physicsClientId=client)
        body = pb.loadURDF(
            str(resolve_robot("icub").urdf), useFixedBase=True, flags=pb.URDF_USE_INERTIA_FROM_FILE,
            physicsClientId=client,
        )  # fmt: skip
        joints = [
            j for j in range(pb.getNumJoints(body, physicsClientId=client))
            if pb.getJointInfo(body, j, physicsClientId=client)[2] == pb.JOINT_REVOLUTE
        ]  # fmt: skip
        names = [pb.getJointInfo(body, j, physicsClientId=client)[1].decode() for j in joints]
        removed = remove_file_damping(pb, client, body, names, joints) if remove else {}
        pb.setJointMotorControlArray(body, joints, pb.VELOCITY_CONTROL, forces=[0.0] * len(joints),
                                     physicsClientId=client)  # fmt: skip
        zeros = [0.0] * len(joints)
        tau = pb.calculateInverseDynamics(body, zeros, zeros, zeros, physicsClientId=client)
        for _ in range(steps):
            pb.setJointMotorControlArray(body, joints, pb.TORQUE_CONTROL, forces=tau, physicsClientId=client)
            pb.stepSimulation(physicsClientId=client)
        q = np.array([s[0] for s in pb.getJointStates(body, joints, physicsClientId=client)])
        return float(np.abs(q).max()), removed
    finally:
        pb.disconnect(physicsClientId=client)


def test_the_icub_stands_still_under_its_own_gravity_torques_only_without_the_files_damping():
    kept, _ = gravity_drift(remove=False)
    assert kept > 0.01  # the file's damping, integrated explicitly on light links: 0.03 rad in 40 ms
    removed_drift, removed = gravity_drift(remove=True)
    assert removed_drift < 1e-6
    assert len(removed) == 29 and set(removed.values()) == {1.0}


def test_the_icub_standing_holds_on_its_own_file():
    icub = load_urdf_robot("icub")
    sol = PostureProblem(icub.model, canonical_task("standing", icub.model), variant="III").solve(seed=0)
    assert sol.success
    report = verify_on_original(icub, sol)
    assert report.passed, report.failed
    assert len(report.settings["file_joint_damping_removed"]) == 29
    assert "joint damping (1 N·m·s/rad on 29 joints) set to 0" in report.notes[0]
