"""A foot's support polygon for the CoP (`Limb.sole_polygon`, `solvers.nlp.sole_polygon`; opt-in,
`solvers.robots.urdf.with_sole_polygons`): read from the file's sole, in the foot's frame; in the joint-limited
stage the CoP stays inside it (the independent statics check of tests/solvers/statics_check.py, which reads the CoP
from the solved contact moment), where the square inscribed at any yaw held it before."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from solvers import PostureProblem, canonical_task, make_problem
from solvers.errors import InvalidRobotError
from solvers.robots.model import RobotModel
from tests.solvers.statics_check import statics_failures

pytest.importorskip("pinocchio")

from solvers.robots import load_urdf_robot
from solvers.robots.urdf import with_sole_polygons


@pytest.fixture(scope="module")
def talos() -> RobotModel:
    urdf = load_urdf_robot("talos")
    assert all(leg.sole_polygon is None for leg in urdf.model.limbs.values())  # off by default
    return with_sole_polygons(urdf)


def cop_on_surface(limb_solution) -> np.ndarray:
    nx, ny, nz = np.asarray(limb_solution.surface_frame)
    fn = limb_solution.force @ nz
    c = np.cross(nz, limb_solution.contact_torque) / fn
    return np.array([c @ nx, c @ ny])


def test_the_talos_polygon_is_its_sole_and_wider_than_the_square(talos):
    leg = talos.limbs["lleg"]
    pts = np.asarray(leg.sole_polygon)
    assert pts.shape[0] >= 4
    assert pts[:, 0].max() - pts[:, 0].min() == pytest.approx(0.195, abs=0.01)  # the sole's length [m]
    square = leg.patch_half_width / np.sqrt(2.0)
    assert pts[:, 0].max() > 2 * square and pts[:, 1].max() > square  # more room than the square at any yaw


@pytest.mark.parametrize("task", ["single_support", "pick_object"])
def test_the_cop_stays_in_the_polygon_and_leaves_the_square(talos, task):
    """On one foot the polygon's optimum puts the CoP where the square would not allow it (the case the square
    must fail), inside the polygon by the statics check's own reading of the contact moment."""
    sol = PostureProblem(talos, canonical_task(task, talos), "III").solve(seed=0)
    assert sol.success, sol.status
    data = sol.to_dict()
    assert statics_failures(data) == []
    outside_square = []
    for n in ("rleg", "lleg"):
        ls = sol.limbs[n]
        if ls.mode != "contact" or ls.force @ np.asarray(ls.surface_frame)[2] < 1.0:
            continue
        assert ls.cop_polygon is not None
        outside_square.append(np.max(np.abs(cop_on_surface(ls))) > ls.cop_half_width + 1e-4)
    assert any(outside_square)
    planted = dict(data, limbs={**data["limbs"]})  # the same CoPs against the square: the check reads them out
    for n in ("rleg", "lleg"):
        planted["limbs"][n] = {k: v for k, v in data["limbs"][n].items() if k != "cop_polygon"}
    assert any("outside the sole" in f for f in statics_failures(planted))


def test_a_polygon_needs_the_feet_frame_and_the_contact_point_inside(talos):
    leg = talos.limbs["lleg"]
    with pytest.raises(InvalidRobotError, match="ankle"):
        talos.with_changes(limbs={**talos.limbs, "lleg": dataclasses.replace(leg, ankle=None)})
    shifted = tuple((x + 0.2, y) for x, y in leg.sole_polygon)
    with pytest.raises(InvalidRobotError, match="inside"):
        talos.with_changes(limbs={**talos.limbs, "lleg": dataclasses.replace(leg, sole_polygon=shifted)})
    round_trip = RobotModel.from_dict(talos.to_dict())
    assert round_trip.limbs["lleg"].sole_polygon == leg.sole_polygon


def test_only_a_stage_with_the_polygon_rows_reports_the_polygon(talos):
    """`LimbSolution.cop_polygon` says the polygon held the CoP: the joint-limited stage's posture has it, the
    first stage of variant III (the square) has none. The case that must fail: the joint formulation has its knee
    axes in every stage, and a variant-III check let its first stage report a polygon its rows never bounded."""
    task = canonical_task("single_support", talos)
    for variant, rows in (("I", True), ("III", False)):
        problem = make_problem(talos, task, variant, model="joint")
        posture = problem.posture_solution(problem.random_start(seed=0))
        feet = [ls for ls in posture.limbs.values() if ls.mode == "contact" and ls.contact_type == "patch"]
        assert feet and all((ls.cop_polygon is not None) == rows for ls in feet), variant
