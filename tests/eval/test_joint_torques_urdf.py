"""The per-joint torques of `torque_limits="joints"` (solvers.nlp.joint_torques) against pinocchio's inverse
statics τ = g(q) − Σ Jᵀ w on the URDF generated from the model (eval.verify.urdf: the model's masses, root joints
chained in the limb's order), at solved postures of every root order and of the lumped Talos (legs yaw-roll-pitch):
both the numeric torques and the NLP's own constraint rows."""

from __future__ import annotations

import json

import casadi as ca
import numpy as np
import pytest

from eval.verify.angles import posture_from_solution
from eval.verify.urdf import build_urdf, end_link_name
from solvers import PostureProblem, canonical_task
from solvers.errors import InvalidRobotError
from solvers.nlp.base import parameter_vector
from solvers.nlp.joint_torques import joint_torques
from solvers.robots.euler import is_proper, order_keys
from solvers.robots.kinematics import root_and_middle_angles, solution_middle_axis
from solvers.robots.model import JOINT_KEYS, LIMB_NAMES, RobotModel
from solvers.vector.initial import vector_from_solution
from solvers.vector.nlp import build_posture_nlp
from tests.solvers.test_root_orders import IDS, ORDERS, robot_with_order

pin = pytest.importorskip("pinocchio")


def pinocchio_torques(robot: RobotModel, sol) -> dict[str, float]:
    """{"<limb>_<joint>": τ [N·m]} of the generated URDF at `sol`'s posture, holding `sol`'s contact wrenches."""
    model = pin.buildModelFromXML(build_urdf(robot), pin.JointModelFreeFlyer())
    data = model.createData()
    post = posture_from_solution(sol, robot)
    q = pin.neutral(model)
    q[:3] = post.base_position
    q[3:7] = pin.Quaternion(post.base_rotation).coeffs()  # x, y, z, w
    for name, angle in post.angles.items():
        q[model.joints[model.getJointId(name)].idx_q] = angle
    tau = pin.computeGeneralizedGravity(model, data, q)
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    for n in LIMB_NAMES:
        ls = sol.limbs[n]
        if ls.mode != "contact":
            continue
        fid = model.getFrameId(end_link_name(robot.limbs[n]), pin.FrameType.BODY)
        sole = data.oMf[fid].act(np.array([0.0, 0.0, -robot.limbs[n].sole_height]))  # the foot frame is the ankle
        assert np.allclose(sole, ls.joints[2], atol=1e-6)  # wrenches act at the end point, the sole
        J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)  # about the frame's origin
        moment = ls.contact_torque + np.cross(sole - data.oMf[fid].translation, ls.force)
        tau = tau - J.T @ np.concatenate([ls.force, moment])
    return {name: float(tau[model.joints[model.getJointId(name)].idx_v]) for name in post.angles}


def model_torques(robot: RobotModel, sol) -> dict[str, float]:
    out = {}
    for n in LIMB_NAMES:
        ls = sol.limbs[n]
        x1, x2 = ls.directions
        y1 = solution_middle_axis(sol.torso_frame, x1, x2, robot.limbs[n], ls.middle_axis)
        tau = joint_torques(robot.limbs[n], tuple(sol.torso_frame), x1, y1, *ls.joint_torques)
        out.update({f"{n}_{k}": v for k, v in tau.items()})
    return out


def constraint_rows(robot: RobotModel, task, sol) -> dict[str, float]:
    """The NLP's `<limb>.torque_*` rows at `sol` (a joint-limited vector NLP with torque_limits="joints")."""
    nlp = build_posture_nlp(robot, task, joint_limits=True, torque_limits="joints")
    g = ca.Function("g", [nlp.w, nlp.p], [nlp.g])
    values = np.asarray(g(vector_from_solution(nlp, robot, sol), parameter_vector(nlp, task))).ravel()
    return {name: float(values[sl][0]) for name, sl in nlp.constraints.blocks.items() if ".torque_" in name}


def solved(robot: RobotModel, task_name: str, variant: str = "III"):
    task = canonical_task(task_name, robot)
    sol = PostureProblem(robot, task, variant=variant).solve(seed=0)
    assert sol.success
    return task, sol


def check_against_pinocchio(robot: RobotModel, task, sol) -> None:
    real, ours = pinocchio_torques(robot, sol), model_torques(robot, sol)
    scale = max(abs(v) for v in real.values())
    assert scale > 1.0  # the postures carry load
    feedforward = posture_from_solution(sol, robot).feedforward  # the verifier's axes · moments, N included
    for key, value in ours.items():
        assert value == pytest.approx(real[key], abs=1e-4 * scale), key
        assert feedforward[key] == pytest.approx(real[key], abs=1e-4 * scale), key
    rows = constraint_rows(robot, task, sol)
    for n in LIMB_NAMES:
        limb = robot.limbs[n]
        middle = order_keys(limb.root_order)[1]
        x1, x2 = sol.limbs[n].directions
        y1 = solution_middle_axis(sol.torso_frame, x1, x2, limb, sol.limbs[n].middle_axis)
        beta = root_and_middle_angles(sol.torso_frame, x1, y1, x2, limb.root)[middle]
        cos_middle = np.sin(beta) if is_proper(limb.root_order) else np.cos(beta)  # |a1 × a3| (proper: |sin β|)
        for key in JOINT_KEYS:
            ratio = real[f"{n}_{key}"] / limb.joint_effort(key)
            row = rows[f"{n}.torque_{key.removeprefix('root_')}"]
            if key == middle:  # ((a1 × a3)·t1 / τ_max)² − |a1 × a3|² = cos²β ((τ/τ_max)² − 1)
                assert row == pytest.approx(cos_middle**2 * (ratio**2 - 1), abs=1e-4), (n, key)
            else:
                assert row == pytest.approx(ratio, abs=1e-4), (n, key)


@pytest.mark.parametrize("order", ORDERS, ids=IDS)
def test_joint_torques_match_pinocchio_in_every_root_order(order):
    robot = robot_with_order(order)
    task, sol = solved(robot, "quadruped_asym", "II")  # every limb in contact: loaded roots and middles
    check_against_pinocchio(robot, task, sol)


@pytest.mark.parametrize("ankle", [True, False], ids=["ankle", "folded"])
def test_joint_torques_match_pinocchio_on_the_lumped_talos(ankle):
    """Also with the legs ending at the ankles (`Limb.sole_height`, the default): the generated foot holds its
    sole 0.107 m below the ankle joints, where pinocchio applies the contact wrench. single_support as before
    (one foot: its force is the weight, along the normal), and pick_object, whose feet push outwards: the sole's
    moment arm is 7.9 N·m there on each foot."""
    from solvers.robots import load_robot

    robot = load_robot("talos", joint_efforts=True, ankle=ankle)  # legs yaw-roll-pitch, arms yaw-roll-yaw
    assert robot.limbs["lleg"].root_order == ("yaw", "roll", "pitch")
    assert (robot.limbs["lleg"].sole_height > 0.1) == ankle
    for name in ("single_support", "pick_object"):
        task, sol = solved(robot, name)
        check_against_pinocchio(robot, task, sol)


def test_urdf_efforts_by_joint_role():
    """The Talos efforts as its file writes them (ElementTree): legs per role, the shoulder (yaw-roll-yaw) per
    slot: arm_1 on the first yaw, arm_2 on the roll, arm_3 on the last angle's slot (root_pitch); the G1's
    default model keeps its fingerprint (its shipped warm-start model takes it), with efforts it has another."""
    import xml.etree.ElementTree as ET

    from solvers.robots import load_robot, resolve_robot
    from solvers.robots.model import robot_fingerprint

    tree = ET.parse(resolve_robot("talos").urdf)
    effort = {
        j.get("name"): float(j.find("limit").get("effort")) for j in tree.iter("joint") if j.find("limit") is not None
    }
    talos = load_robot("talos", joint_efforts=True)
    leg = [effort[f"leg_left_{i}_joint"] for i in (3, 2, 1, 4)]  # pitch, roll, yaw, knee
    arm = [effort[f"arm_right_{i}_joint"] for i in (1, 2, 3, 4)]
    assert talos.limbs["lleg"].joint_efforts == pytest.approx(leg)
    assert talos.limbs["rarm"].joint_efforts == pytest.approx([arm[2], arm[1], arm[0], arm[3]])  # yaw-roll-yaw
    assert load_robot("talos").limbs["lleg"].joint_efforts is None
    margin = load_robot("talos", joint_efforts=True, effort_scale=0.97)
    assert margin.limbs["lleg"].joint_efforts == pytest.approx([0.97 * e for e in leg])
    with pytest.raises(InvalidRobotError, match="effort scale"):
        load_robot("talos", joint_efforts=True, effort_scale=0.0)
    g1 = load_robot("g1")
    assert g1.limbs["lleg"].joint_efforts is None and "joint_efforts" not in str(g1.to_dict())
    assert robot_fingerprint(load_robot("g1", joint_efforts=True)) != robot_fingerprint(g1)


def test_verify_takes_per_joint_limits(tmp_path):
    """`verify --torque-limits joints` solves with the URDF's efforts: the Talos on one foot (flat soles) holds
    with them and a 3 % margin, and fails without them (its shoulder saturates); bad values are one-line errors."""
    from tests.eval.cli_run import run_cli

    common = ("verify", "--robot", "talos", "--task", "single_support", "--flat-soles")
    out = tmp_path / "r.json"
    res = run_cli(*common, "--torque-limits", "joints", "--effort-scale", "0.97", "--json", str(out))
    assert res.returncode == 0, res.stderr
    ratio = json.loads(out.read_text())["figures"]["model_to_robot"]["highest_torque_over_limit"]["ratio"]
    assert ratio < 1.0
    assert run_cli(*common).returncode == 1
    for args, what in (
        (("--torque-limits", "joint"), "--torque-limits"),
        (("--effort-scale", "0.9"), "--effort-scale"),
        (("--torque-limits", "joints", "--effort-scale", "1.5"), "--effort-scale"),
    ):
        bad = run_cli("verify", "--robot", "talos", "--task", "standing", *args)
        assert bad.returncode == 2 and bad.stderr.startswith("error: ") and what in bad.stderr
        assert len(bad.stderr.strip().splitlines()) == 1
