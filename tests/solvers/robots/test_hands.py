"""The hand posed by its joint torques (solvers.robots.hands.place_hand) on the Talos stairs_walls walls: the
position fit alone needs 1.9x the left wrist's effort; posed, the same contact point stays on its target, no
collision shape of the hand lies lower than it, and every arm joint is within its effort."""

from __future__ import annotations

import numpy as np
import pytest

from solvers import PostureProblem, canonical_task
from solvers.robots import load_urdf_robot
from tests.robot_solutions import boxed_solution, boxed_talos

pin = pytest.importorskip("pinocchio")


@pytest.fixture(scope="module")
def talos():
    """The Talos with its shoulders boxed as before (`boxed_talos`): their solved frames are missed by the real
    shoulder, which leaves the wrist the error to take up; read in its own yaw-roll-yaw, the position fit of
    stairs_walls is within the arm's efforts already (0.91x at most)."""
    return boxed_talos()


@pytest.fixture(scope="module")
def stairs_walls(talos):
    return boxed_solution("stairs_walls")


def hand_state(talos, solution, posture, limb: str) -> tuple[np.ndarray, np.ndarray, float]:
    """(the hand's shape points' heights above its wall [m], the arm's |torque| / effort at the balanced
    wrenches, the contact point's distance to its target [m]) at `posture`."""
    from solvers.robots.hands import hand_shapes, lowest_points
    from solvers.robots.posture import free_flyer_configuration, free_flyer_model, real_statics

    model = free_flyer_model(talos.source)
    data = model.createData()
    pin.forwardKinematics(model, data, free_flyer_configuration(model, talos, solution, posture.q))
    body = model.getJointId(talos.limbs[limb].chain.joints[-1])
    ls = solution.limbs[limb]
    target, normal = np.asarray(ls.joints[2]), np.asarray(ls.surface_frame)[2]
    _, heights = lowest_points(data, hand_shapes(talos.source, body), target, normal)
    statics = real_statics(talos, solution, posture, balance=True)
    ratios = []
    for j in talos.limbs[limb].joints:
        effort = model.effortLimit[model.joints[model.getJointId(j.name)].idx_v]
        ratios.append(abs(statics.torques[j.name]) / effort)
    error = float(np.linalg.norm(data.oMi[body].act(np.asarray(posture.contact_points[limb])) - target))
    return heights, np.asarray(ratios), error


def lowest_shape_point(talos, solution, limb: str) -> tuple[float, float, float]:
    """The hand's lowest collision point towards its wall (pinocchio's model of the file) at the position fit,
    in its end body's frame [m]: a contact point taken from the geometry."""
    from solvers.robots.hands import hand_shapes, lowest_points
    from solvers.robots.posture import free_flyer_configuration, free_flyer_model, real_posture

    fit = real_posture(talos, solution, place_contacts=True)
    model = free_flyer_model(talos.source)
    data = model.createData()
    pin.forwardKinematics(model, data, free_flyer_configuration(model, talos, solution, fit.q))
    body = model.getJointId(talos.limbs[limb].chain.joints[-1])
    ls = solution.limbs[limb]
    points, heights = lowest_points(
        data, hand_shapes(talos.source, body), np.asarray(ls.joints[2]), ls.surface_frame[2]
    )
    local = data.oMi[body].actInv(points[int(np.argmin(heights))])
    return float(local[0]), float(local[1]), float(local[2])


def test_the_left_gripper_is_posed_within_its_efforts_on_the_same_contact_point(talos, stairs_walls, monkeypatch):
    import solvers.robots.hands as hands
    from solvers.robots.posture import real_posture

    assert stairs_walls.success
    point = {"larm": lowest_shape_point(talos, stairs_walls, "larm")}
    posed = real_posture(talos, stairs_walls, place_contacts=True, contact_points=point)
    heights, ratios, error = hand_state(talos, stairs_walls, posed, "larm")
    assert error < 1e-9
    assert heights.min() > -1e-9  # nothing lower than the contact point, which lies on the wall
    assert ratios.max() < 1.0, ratios
    # the posture of smallest sum of squared ratios, read by the test's own statics: 0.60 measured; place_hand
    # with the contact force's sign flipped in its torques still ends within the efforts (0.86x) but at 1.54
    assert ratios @ ratios < 0.75, ratios

    monkeypatch.setattr(hands, "place_hand", lambda *args: None)  # the position fit alone, same point
    fitted = real_posture(talos, stairs_walls, place_contacts=True, contact_points=point)
    heights, ratios, error = hand_state(talos, stairs_walls, fitted, "larm")
    assert error < 1e-9
    assert ratios.max() > 1.5  # the left wrist roll (arm_left_5_joint), about 1.9x its effort


def test_a_hand_without_collision_shapes_is_left_as_the_position_fit_put_it(talos, stairs_walls, monkeypatch):
    """No shape to keep clear of the wall (a file whose hand pinocchio loads no collision geometry for): no
    re-pose, the posture of the position fit alone."""
    import solvers.robots.hands as hands
    from solvers.robots.posture import real_posture

    point = {"larm": lowest_shape_point(talos, stairs_walls, "larm")}
    monkeypatch.setattr(hands, "hand_shapes", lambda path, body: [])
    fitted = real_posture(talos, stairs_walls, place_contacts=True, contact_points=point)
    monkeypatch.setattr(hands, "place_hand", lambda *args: None)
    alone = real_posture(talos, stairs_walls, place_contacts=True, contact_points=point)
    assert fitted.q == alone.q


def forearm_heights(urdf, solution, posture, limb: str) -> np.ndarray:
    """The heights [m] above its wall of every collision shape point of the forearm and what it carries."""
    from solvers.robots.hands import hand_shapes, lowest_points
    from solvers.robots.posture import free_flyer_configuration, free_flyer_model

    model = free_flyer_model(urdf.source)
    data = model.createData()
    pin.forwardKinematics(model, data, free_flyer_configuration(model, urdf, solution, posture.q))
    elbow = model.getJointId(urdf.limbs[limb].chain.middle)
    ls = solution.limbs[limb]
    return lowest_points(data, hand_shapes(urdf.source, elbow), np.asarray(ls.joints[2]), ls.surface_frame[2])[1]


def test_a_g1_wrist_link_through_its_wall_is_posed_clear_of_it(monkeypatch):
    """The G1 with its ankle model, stairs_walls: the position fit leaves the right wrist pitch link 1.9 mm in
    the wall, within every effort; the forearm is posed clear (the case that must fail: the fit alone)."""
    import solvers.robots.hands as hands
    from solvers.robots.posture import real_posture

    g1 = load_urdf_robot("g1", ankle=True)
    sol = PostureProblem(g1.model, canonical_task("stairs_walls", g1.model), variant="III").solve(seed=0)
    assert sol.success, sol.status
    point = {"rarm": lowest_shape_point(g1, sol, "rarm")}
    posed = real_posture(g1, sol, place_contacts=True, contact_points=point)
    assert forearm_heights(g1, sol, posed, "rarm").min() > -1e-6
    monkeypatch.setattr(hands, "place_hand", lambda *args: None)
    fitted = real_posture(g1, sol, place_contacts=True, contact_points=point)
    assert forearm_heights(g1, sol, fitted, "rarm").min() < -1e-3
