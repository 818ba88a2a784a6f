"""Contact wrenches that hold the real robot within its contacts (solvers.robots.balance), the soles read from
the feet's collision geometry (solvers.robots.urdf, urdf_xml)."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from solvers import PostureProblem
from solvers.robots.balance import Support, _rows, cop_in_sole, polygon_margin
from solvers.robots.urdf_xml import CollisionPrimitive, primitive_points, stl_vertices
from solvers.tasks import canonical_task

SQUARE = ((0.05, 0.05), (-0.05, 0.05), (-0.05, -0.05), (0.05, -0.05))


def test_cop_and_polygon_margin_by_hand():
    flat = Support(np.eye(3), 0.8, SQUARE)
    wrench = np.array([0.0, 0.0, 100.0, 2.0, -3.0, 0.0])  # τ = r × f: r = (0.03, 0.02)
    assert cop_in_sole(wrench, flat) == pytest.approx([0.03, 0.02])
    assert polygon_margin(np.array([0.03, 0.02]), SQUARE) == pytest.approx(0.02)
    assert polygon_margin(np.array([0.07, 0.0]), SQUARE) == pytest.approx(-0.02)


def test_inequality_rows_accept_inside_and_refuse_outside():
    flat = Support(np.eye(3), 0.8, SQUARE)
    G = _rows(flat, patch=True)
    inside = np.array([10.0, 0.0, 100.0, 2.0, -3.0, 0.0])  # CoP (0.03, 0.02), |f_t| / f_n = 0.1
    assert np.all(G @ inside >= 0)
    cop_out = np.array([0.0, 0.0, 100.0, 0.0, -7.0, 0.0])  # CoP x = 0.07
    slipping = np.array([60.0, 0.0, 100.0, 0.0, 0.0, 0.0])  # 0.6 > 0.8 / √2
    pulling = np.array([0.0, 0.0, -1.0, 0.0, 0.0, 0.0])
    for bad in (cop_out, slipping, pulling):
        assert np.any(G @ bad < 0)


def test_g1_sole_is_the_hull_of_its_corner_spheres():
    """Sphere centres at (-0.05, ±0.025) and (0.12, ±0.03) [m] around the contact point: the largest square
    inside their hull has its heel corners on the slanted sides, h = (0.025 + 0.05/34) · 34/35 = 0.025714."""
    pytest.importorskip("pinocchio")
    from solvers.robots import load_urdf_robot

    g1 = load_urdf_robot("g1")
    assert g1.model.limbs["lleg"].patch_half_width == pytest.approx((0.025 + 0.05 / 34) * 34 / 35, abs=1e-9)
    corners = sorted(((0.12, 0.03), (-0.05, 0.025), (-0.05, -0.025), (0.12, -0.03)))
    assert np.asarray(sorted(g1.limbs["lleg"].sole_polygon)) == pytest.approx(np.asarray(corners), abs=1e-9)


def test_talos_sole_is_read_from_its_stl_mesh():
    pytest.importorskip("pinocchio")
    from solvers.robots import load_urdf_robot

    talos = load_urdf_robot("talos")
    info = talos.limbs["lleg"]
    x_min, x_max, y_min, y_max = info.sole
    assert (x_min, x_max) == pytest.approx((-0.103, 0.092), abs=1e-3)  # the mesh's bottom face
    assert talos.model.limbs["lleg"].patch_half_width == pytest.approx(info.sole_half_width)
    assert 0.05 < info.sole_half_width <= min(-x_min, x_max, -y_min, y_max)


def test_stl_binary_and_ascii_vertices(tmp_path):
    tri = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 2.0, -1.0)]
    binary = tmp_path / "t.stl"
    body = struct.pack("<12fH", 0, 0, 1, *[c for v in tri for c in v], 0)
    binary.write_bytes(b"\0" * 80 + struct.pack("<I", 1) + body)
    ascii_ = tmp_path / "a.STL"
    facets = "".join(f"vertex {x} {y} {z}\n" for x, y, z in tri)
    ascii_.write_text(f"solid t\nfacet normal 0 0 1\nouter loop\n{facets}endloop\nendfacet\nendsolid t\n")
    for path in (binary, ascii_):
        assert sorted(map(tuple, stl_vertices(str(path)))) == sorted(tri)
    mesh = CollisionPrimitive("foot", "mesh", (0.0, 0.0, 0.5), (0.0, 0.0, 0.0), (2.0, 1.0, 1.0), str(binary))
    assert primitive_points(mesh)[:, 2].min() == pytest.approx(-0.5)  # scaled, then placed


def test_g1_pick_object_balances_inside_its_soles():
    """The real G1's CoM lies 29 mm from the model's, so the solved wrenches leave a moment on its base; the
    balanced ones leave none, and keep every CoP inside its sole."""
    pytest.importorskip("pinocchio")
    from solvers.robots import load_urdf_robot
    from solvers.robots.posture import real_posture, real_statics

    g1 = load_urdf_robot("g1")
    sol = PostureProblem(g1.model, canonical_task("pick_object", g1.model), variant="III").solve(seed=0)
    posture = real_posture(g1, sol, place_contacts=True)
    statics = real_statics(g1, sol, posture, balance=True)
    assert statics.balance_feasible
    assert np.linalg.norm(statics.base_force) < 1e-6 * g1.model.weight
    assert np.linalg.norm(statics.base_moment) < 1e-6 * g1.model.weight
    assert min(statics.cop_margins.values()) > -1e-9
    unbalanced = real_statics(g1, sol, posture)
    assert np.linalg.norm(unbalanced.base_moment) > 5.0  # [N·m] what the model leaves
