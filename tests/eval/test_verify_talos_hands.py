"""The Talos grippers on the stairs_walls walls (eval.verify.original_verify.place_on_original): after the
placement no collision shape of either hand lies deeper than `GEOMETRY_TOL` in its wall, and the nearest one
touches it. Each wall is probed here by a plane of its own through the slab's top face: a slab is 20 mm thin
and the grippers started up to 140 mm through it, where the slab's own closest points read its other faces."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from solvers.robots import load_urdf_robot
from tests.robot_solutions import canonical_solution

pin = pytest.importorskip("pinocchio")

HANDS = ("rarm", "larm")


@pytest.fixture(scope="module")
def talos():
    return load_urdf_robot("talos")


@pytest.fixture(scope="module")
def stairs_walls(talos):
    return canonical_solution("talos", "stairs_walls")


def hand_depths(talos, solution) -> dict[str, tuple[float, float]]:
    """Place the posture, then per hand (its shapes' smallest and largest signed distance to its wall's plane
    [m]) over the shapes within 0.3 m of it, PyBullet's closest points against a `GEOM_PLANE` on the wall."""
    from scipy.spatial.transform import Rotation

    from eval.verify import original_verify
    from eval.verify.original_sim import original_simulation

    settings = original_verify.settings_for(talos, solution)
    post, surfaces, _ = original_verify.place_on_original(talos, solution, settings)
    out = {}
    common = {"feedforward_scale": 1.0, "friction_scale": 1.0, "settings": settings}
    with original_simulation(talos, solution, post, surfaces, **common) as sim:
        pb, c = sim.pb, sim.client
        for wall in (s for s in surfaces if set(s.limbs) & set(HANDS)):
            shape = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c)
            quat = Rotation.from_matrix(np.asarray(wall.frame).T).as_quat().tolist()
            plane = pb.createMultiBody(0.0, shape, -1, list(wall.point), quat, physicsClientId=c)
            for n in wall.limbs:
                d = [p[8] for li in sim.contact_links[n] for p in pb.getClosestPoints(sim.body, plane, 0.3, li, -1)]
                out[n] = (min(d), max(d))
    return out


def test_the_grippers_touch_their_walls_within_the_tolerance_and_do_not_enter_them(talos, stairs_walls):
    from eval.verify.original_verify import GEOMETRY_TOL

    assert stairs_walls.success
    depths = hand_depths(talos, stairs_walls)
    assert set(depths) == set(HANDS)
    for n, (deepest, _) in depths.items():
        assert abs(deepest) <= GEOMETRY_TOL, (n, deepest)  # the nearest shape on the wall, none deeper


def test_probing_the_slab_itself_leaves_the_grippers_in_the_walls(talos, stairs_walls, monkeypatch):
    """The case that must fail: the placement measured against the slab (as before 2026-12-18) chases points
    on its far faces and leaves the grippers centimetres deep."""
    from eval.verify import original_sim, original_verify

    probe = original_sim.contact_geometry

    def slab_probe(sim, solution, surfaces):  # a "ground" surface is probed by its own body
        return probe(sim, solution, [replace(s, kind="ground") for s in surfaces])

    monkeypatch.setattr(original_verify, "contact_geometry", slab_probe)
    depths = hand_depths(talos, stairs_walls)
    assert min(deepest for deepest, _ in depths.values()) < -0.005


def test_stairs_walls_holds_on_flat_soles_with_the_grippers_on_the_walls_and_0_9_fails(talos, stairs_walls):
    """The grippers on the walls, the left arm posed within its efforts (solvers.robots.hands): on flat soles
    (the file's sole meshes are not flat, docs/robots-verify.md) the posture holds; 0.9 of the feed-forward
    fails the open loop."""
    from eval.verify.original_verify import verify_on_original

    held = verify_on_original(talos, stairs_walls, flat_soles=True)
    assert held.passed, held.failed
    assert held.figures["model_to_robot"]["highest_torque_over_limit"]["ratio"] < 1.0
    weak = verify_on_original(talos, stairs_walls, flat_soles=True, feedforward_scale=0.9, duration_s=0.3)
    assert "open_loop" in weak.failed
