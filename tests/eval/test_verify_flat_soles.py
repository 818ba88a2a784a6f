"""Flat soles on the original URDF (`verify_on_original(..., flat_soles=True)`, `eval.verify.flat_soles`): where
the box sits, what the loaded copy holds, and that the Talos standing on its own foot meshes (a `sole_not_flat`
defect) is reported as such, holds on flat soles, and with 0.9 of its feed-forward fails. (On its own meshes the
standing failed the open loop, 4.35 %, while its hips were read in coman's order; with their own yaw-roll-pitch
limits its optimum holds there too: docs/robots-verify.md.)"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from eval.verify.flat_soles import SOLE_BOX_HEIGHT, flat_sole_pads
from eval.verify.original import prepare_urdf
from eval.verify.original_verify import verify_on_original
from solvers import PostureProblem
from solvers.robots import load_urdf_robot
from solvers.tasks import canonical_task

pytest.importorskip("pinocchio")


@pytest.fixture(scope="module")
def talos():
    return load_urdf_robot("talos")


def test_the_box_covers_the_sole_polygon_in_the_sole_plane(talos):
    from solvers.robots.contacts import placement_at_reference
    from solvers.robots.posture import free_flyer_model

    pads = {p.link: p for p in flat_sole_pads(talos)}
    assert set(pads) == {"leg_left_6_link", "leg_right_6_link"}
    assert set(pads["leg_left_6_link"].replaces) == {"leg_left_6_link", "left_sole_link"}
    model = free_flyer_model(talos.source)
    for name, link in (("lleg", "leg_left_6_link"), ("rleg", "leg_right_6_link")):
        pad, info = pads[link], talos.limbs[name]
        at_ref = placement_at_reference(model, talos, model.getJointId(info.chain.joints[-1]))
        R = Rotation.from_euler("xyz", pad.rpy).as_matrix()
        face = np.asarray(pad.xyz) - R @ np.array([0.0, 0.0, SOLE_BOX_HEIGHT / 2])  # the bottom face's centre
        in_torso = np.asarray(talos.torso_axes) @ at_ref.act(face)  # root link frame -> torso frame
        polygon = np.asarray(info.sole_polygon)
        expected = np.asarray(info.points[2]) + np.r_[(polygon.min(axis=0) + polygon.max(axis=0)) / 2, 0.0]
        assert in_torso == pytest.approx(expected, abs=1e-9)
        assert pad.size[:2] == pytest.approx(polygon.max(axis=0) - polygon.min(axis=0), abs=1e-12)


def test_the_copy_has_one_box_per_foot_and_the_same_masses(tmp_path, talos):
    plain = ET.parse(prepare_urdf(talos.source, tmp_path)).getroot()
    flat = ET.parse(prepare_urdf(talos.source, tmp_path, flat_sole_pads(talos))).getroot()
    links = {link.get("name"): link for link in flat.iter("link")}
    for foot in ("leg_left_6_link", "leg_right_6_link"):
        (only,) = links[foot].findall("collision")
        assert only.find("geometry/box") is not None

    def shapes(root: ET.Element) -> dict[str, list[str]]:
        return {
            link.get("name"): [ET.tostring(c).decode() for c in link.findall("collision")] for link in root.iter("link")
        }

    before, after = shapes(plain), shapes(flat)
    assert {k for k in before if before[k] != after[k]} == {"leg_left_6_link", "leg_right_6_link"}
    assert [m.get("value") for m in flat.iter("mass")] == [m.get("value") for m in plain.iter("mass")]


def test_talos_standing_on_its_uneven_meshes_is_reported_holds_on_flat_soles_and_0_9_fails(talos):
    sol = PostureProblem(talos.model, canonical_task("standing", talos.model), variant="III").solve(seed=0)
    assert sol.success
    meshes = verify_on_original(talos, sol, duration_s=0.3)  # the open-loop phase does not depend on it
    assert any("soles are not flat" in n for n in meshes.notes)
    flat = verify_on_original(talos, sol, flat_soles=True)
    assert flat.passed, flat.failed
    assert flat.settings["flat_soles"] is True and any("flat soles" in n for n in flat.notes)
    assert flat.criterion("open_loop").value < 0.005
    scaled = verify_on_original(talos, sol, flat_soles=True, feedforward_scale=0.9, duration_s=0.3)
    assert "open_loop" in scaled.failed
