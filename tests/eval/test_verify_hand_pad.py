"""A contact pad under each hand on the original URDF (`verify_on_original(..., hand_pad=...)`, a scene
addition): where it sits, what the loaded copy holds, and that with it the G1 on all fours passes the open loop
with its own feed-forward and still fails it with 0.9 of it."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from eval.verify.original import ContactPad, prepare_urdf
from eval.verify.original_verify import PAD_THICKNESS, hand_pads, verify_on_original
from solvers import PostureProblem
from solvers.robots import load_urdf_robot
from solvers.tasks import canonical_task

pytest.importorskip("pinocchio")


def _solution() -> SimpleNamespace:
    """What `hand_pads` reads of a solution: each contact limb's contact type."""
    limbs = {"lleg": SimpleNamespace(contact_type="patch"), "larm": SimpleNamespace(contact_type="point")}
    return SimpleNamespace(limbs=limbs)


def test_the_pad_lies_on_the_surface_plane_through_the_contact_point():
    normal = np.array([0.3, -0.2, 0.9])
    geometry = {
        "lleg": {"point": np.zeros(3), "normal_in_body": np.array([0.0, 0.0, 1.0]), "link": "foot"},
        "larm": {"point": np.array([0.01, 0.02, -0.03]), "normal_in_body": normal, "link": "hand"},
    }
    (pad,) = hand_pads(_solution(), geometry, 0.015)  # the sole gets none
    assert pad.link == "hand" and pad.size == pytest.approx((0.03, 0.03, PAD_THICKNESS))
    frame = Rotation.from_euler("xyz", pad.rpy).as_matrix()  # URDF rpy: extrinsic x, y, z
    n = normal / np.linalg.norm(normal)
    assert frame[:, 2] == pytest.approx(n, abs=1e-12)
    face = np.asarray(pad.xyz) - frame @ np.array([0.0, 0.0, PAD_THICKNESS / 2])
    assert face == pytest.approx([0.01, 0.02, -0.03], abs=1e-12)


def test_the_copy_holds_the_pad_and_nothing_else_changes(tmp_path):
    lumped = load_urdf_robot("g1")
    plain = ET.parse(prepare_urdf(lumped.source, tmp_path)).getroot()
    pad = ContactPad("left_wrist_yaw_link", (0.1, 0.0, 0.0), (0.0, 0.0, 0.0), (0.03, 0.03, 0.004))
    padded = ET.parse(prepare_urdf(lumped.source, tmp_path, (pad,))).getroot()
    links = {link.get("name"): link for link in padded.iter("link")}
    added = [c for c in links["left_wrist_yaw_link"].iter("collision") if c.get("name") == "mol_env_contact_pad"]
    assert len(added) == 1 and added[0].find("geometry/box").get("size") == "0.03 0.03 0.004"
    assert len(list(padded.iter("collision"))) == len(list(plain.iter("collision"))) + 1
    assert [m.get("value") for m in padded.iter("mass")] == [m.get("value") for m in plain.iter("mass")]
    with pytest.raises(ValueError, match="no such link"):
        prepare_urdf(lumped.source, tmp_path, (ContactPad("no_link", (0, 0, 0), (0, 0, 0), (1, 1, 1)),))


def test_with_hand_pads_the_g1_on_all_fours_passes_the_open_loop_and_0_9_still_fails():
    """Without pads the open loop reads 0.07 % (docs/robots-verify.md); the open-loop phase (40 ms) does not
    depend on the hold's duration."""
    g1 = load_urdf_robot("g1")
    sol = PostureProblem(g1.model, canonical_task("quadruped_sym", g1.model), variant="III").solve(seed=0)
    held = verify_on_original(g1, sol, hand_pad=0.015, duration_s=0.05)
    weak = verify_on_original(g1, sol, hand_pad=0.015, duration_s=0.05, feedforward_scale=0.9)
    assert held.criterion("open_loop").passed and held.settings["hand_pad_half_width_m"] == 0.015
    assert not weak.criterion("open_loop").passed
    assert weak.criterion("open_loop").value > 5 * held.criterion("open_loop").value
    assert "contact pad under each hand" in held.notes[-1]
