"""`RobotModel` from a URDF (solvers.robots): the G1 and the Talos of example-robot-data, and a synthetic
humanoid whose numbers the test knows, with planted misfits and defects."""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from solvers.errors import InvalidRobotError
from solvers.robots import load_robot, load_urdf_robot, resolve_robot
from solvers.robots.model import coman, robot_fingerprint
from tests.solvers.robots import synthetic
from tests.solvers.robots.synthetic import Options, humanoid_urdf

pin = pytest.importorskip("pinocchio")


def urdf_mass_sum(path: Path) -> float:
    """The oracle: the sum of every link's <inertial><mass value>, read here with ElementTree."""
    return sum(float(m.get("value")) for m in ET.parse(path).getroot().findall("./link/inertial/mass"))


def write(tmp_path: Path, opt: Options | None = None, name: str = "robot.urdf") -> Path:
    path = tmp_path / name
    path.write_text(humanoid_urdf(opt))
    return path


@pytest.fixture(scope="module")
def g1():
    return load_urdf_robot("g1")


@pytest.fixture(scope="module")
def talos():
    return load_urdf_robot("talos")


@pytest.mark.parametrize("name", ["g1", "talos"])
def test_total_mass_is_the_urdf_sum_of_link_masses(name, g1, talos):
    lumped = {"g1": g1, "talos": talos}[name]
    oracle = urdf_mass_sum(Path(lumped.source))
    assert oracle > 30
    assert lumped.model.total_mass == pytest.approx(oracle, rel=1e-12)
    assert lumped.urdf_mass == pytest.approx(oracle, rel=1e-12)


@pytest.mark.parametrize("name", ["g1", "talos"])
def test_lumped_whole_body_com_is_pinocchios_at_the_reference(name, g1, talos):
    """The lumped model's CoM at the reference posture (segments along their vectors) lies within the lost
    off-axis parts of pinocchio's whole-body CoM; a forgotten or misplaced segment mass moves it further."""
    lumped = {"g1": g1, "talos": talos}[name]
    # with a free flyer: on a fixed base, pinocchio's centerOfMass leaves out the root link (13.5 kg of the Talos)
    model = pin.buildModelFromUrdf(lumped.source, pin.JointModelFreeFlyer())
    data = model.createData()
    true_com = np.asarray(lumped.torso_axes) @ pin.centerOfMass(model, data, pin.neutral(model))
    robot = lumped.model
    base = np.asarray(lumped.base_point)
    moment = robot.torso.mass * (base + np.asarray(robot.torso.com_offset))
    for name_, limb in robot.limbs.items():
        ref = lumped.limbs[name_].reference_angles
        root = base + np.asarray(limb.root_offset)
        x1, x2 = limb_vectors(ref)
        middle = root + limb.upper.length * x1
        moment += limb.upper.mass * (root + limb.upper.com_ratio * limb.upper.length * x1)
        moment += limb.lower.mass * (middle + limb.lower.com_ratio * limb.lower.length * x2)
    gap = np.linalg.norm(moment / robot.total_mass - true_com)
    lost = sum(r["com_off_axis"] * r["length_m"] * r["mass_kg"] for r in lumped.fidelity if "com_off_axis" in r)
    assert gap <= lost / robot.total_mass + 1e-3, (gap, lost / robot.total_mass)


def limb_vectors(ref: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """x1, x2 [unit] of the model at the model angles `ref` (solvers.robots.model's conventions)."""
    p, r, y, m = ref["root_pitch"], ref["root_roll"], ref["root_yaw"], ref["middle"]

    def rx(a):
        return np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])

    def ry(a):
        return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])

    def rz(a):
        return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])

    frame = ry(p) @ rx(r) @ rz(y)  # columns: z1, y1, -x1
    x1, y1 = -frame[:, 2], frame[:, 1]
    x2 = ry_about(y1, m) @ x1
    return x1, x2


def ry_about(axis: np.ndarray, angle: float) -> np.ndarray:
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


def test_structure_of_g1_and_talos(g1, talos):
    for limb in g1.limbs.values():
        assert limb.root_axes == ("pitch", "roll", "yaw")
    for leg in ("rleg", "lleg"):
        assert talos.limbs[leg].root_axes == ("yaw", "roll", "pitch")
        assert talos.limbs[leg].end_link.endswith("sole_link")
    g1_hip = next(r for r in g1.fidelity if r["segment"] == "lleg.upper")
    assert 0.02 < g1_hip["root_axis_offset_m"] < 0.05  # the G1's hip axes do not meet
    assert 5 < g1_hip["root_axis_tilt_deg"] < 15  # and two of them are tilted by about 10 deg
    talos_shoulder = next(r for r in talos.fidelity if r["segment"] == "larm.upper")
    assert talos_shoulder["root_axis_offset_m"] == pytest.approx(0.137, abs=0.002)
    talos_thigh = next(r for r in talos.fidelity if r["segment"] == "lleg.upper")
    assert 0.09 < talos_thigh["com_off_axis"] < 0.13
    assert g1.limbs["larm"].reference_angles["middle"] < -1.2  # the G1's elbows are bent at q = 0
    hip = g1.model.limbs["lleg"].root_pitch
    assert hip.lower < -2.4 and hip.upper < 0.6  # the URDF's [-2.53, 2.88] cut to what the NLP holds
    for lumped in (g1, talos):
        for name, limb in lumped.model.limbs.items():
            side = 1 if name[0] == "l" else -1
            assert side * limb.root_offset[1] > 0.05, name  # left limbs on the left


def test_g1_defects_are_its_links_without_inertial(g1):
    missing = {d.links[0] for d in g1.defects if d.kind == "missing_inertial"}
    root = ET.parse(g1.source).getroot()
    assert missing == {link.get("name") for link in root.findall("link") if link.find("inertial") is None}
    assert len(missing) == 4


def test_talos_arm_coms_copied_not_mirrored(talos):
    flagged = {d.links for d in talos.defects if d.kind == "com_not_mirrored"}
    assert ("arm_left_4_link", "arm_right_4_link") in flagged


def test_synthetic_humanoid_numbers(tmp_path):
    lumped = load_urdf_robot(write(tmp_path))
    robot = lumped.model
    assert robot.total_mass == pytest.approx(synthetic.total_mass(), rel=1e-12)
    leg, arm = robot.limbs["lleg"], robot.limbs["rarm"]
    assert leg.upper.length == pytest.approx(synthetic.THIGH)
    assert leg.lower.length == pytest.approx(synthetic.SHANK)  # a URDF path's legs end at the ankles
    assert leg.sole_height == pytest.approx(synthetic.ANKLE_TO_SOLE)
    assert leg.reach == pytest.approx(synthetic.THIGH + synthetic.SHANK + synthetic.ANKLE_TO_SOLE)
    folded = load_urdf_robot(write(tmp_path), ankle=False).model.limbs["lleg"]
    assert folded.lower.length == pytest.approx(synthetic.SHANK + synthetic.ANKLE_TO_SOLE)
    assert folded.sole_height == 0.0
    assert folded.lower.mass == leg.lower.mass and folded.reach == pytest.approx(leg.reach)
    assert arm.lower.length == pytest.approx(synthetic.FOREARM + synthetic.WRIST_TO_HAND)
    m = synthetic.MASSES
    assert leg.upper.mass == pytest.approx(m["hip_a"] + m["hip_b"] + m["thigh"])
    assert leg.upper.com_ratio == pytest.approx(m["thigh"] * 0.15 / (leg.upper.mass * synthetic.THIGH))
    assert robot.torso.mass == pytest.approx(m["pelvis"] + m["head"])
    assert leg.root_offset == pytest.approx((0.0, synthetic.HIP_Y, 0.0))
    assert arm.root_offset == pytest.approx((0.0, -synthetic.SHOULDER_Y, synthetic.SHOULDER_Z))
    assert leg.patch_half_width == pytest.approx(0.05)  # the 0.2 x 0.1 m box sole, 3 cm ahead of the ankle
    assert lumped.limbs["lleg"].sole == pytest.approx((-0.07, 0.13, -0.05, 0.05))
    assert leg.root_pitch.lower == pytest.approx(-1.2) and leg.root_pitch.upper == pytest.approx(0.8)
    assert lumped.locked == {"neck_joint": 0.0}
    assert lumped.defects == []


def test_a_sole_frame_off_the_collision_sole_keeps_the_end_on_the_collision_sole(tmp_path):
    """A file's sole frame 3 mm above (or below) its foot's collision box (the Talos box file's is 3.0 mm above):
    the leg ends at the frame's x, y and the box's bottom, so the ankle's height above the sole is the box's."""
    for frame_z in (synthetic.ANKLE_TO_SOLE - 0.003, synthetic.ANKLE_TO_SOLE + 0.003):
        lumped = load_urdf_robot(write(tmp_path, Options(sole_frame_z=frame_z), f"sole_{frame_z:.3f}.urdf"))
        leg = lumped.model.limbs["lleg"]
        assert lumped.limbs["lleg"].end_link == "left_sole_link"
        assert leg.sole_height == pytest.approx(synthetic.ANKLE_TO_SOLE, abs=1e-12)
        assert lumped.limbs["lleg"].sole == pytest.approx((-0.1, 0.1, -0.05, 0.05))  # around the frame's x, 3 cm on


def test_axis_order_and_signs_are_read(tmp_path):
    """A Talos-like yaw-roll-pitch hip keeps each joint's range on its own model angle."""
    lumped = load_urdf_robot(write(tmp_path, Options(hip_axes=("z", "x", "y"))))
    assert lumped.limbs["lleg"].root_axes == ("yaw", "roll", "pitch")
    leg = lumped.model.limbs["lleg"]
    assert (leg.root_yaw.lower, leg.root_yaw.upper) == pytest.approx((-1.2, 0.8))
    assert lumped.limbs["lleg"].range_method["root_pitch"] == "role:left_hip_c_joint"


def test_talos_legs_keep_their_yaw_roll_pitch_order_and_urdf_ranges(talos, g1):
    """The NLP reads the Talos hips in their own order with each joint's URDF range (no bounding box); the G1
    (pitch-roll-yaw, like coman) keeps the default; the Talos shoulders are read in their proper Euler order."""
    for leg in ("rleg", "lleg"):
        info, limb = talos.limbs[leg], talos.model.limbs[leg]
        assert limb.root_order == info.root_order == ("yaw", "roll", "pitch")
        assert "bounding_box" not in info.range_method.values()
        for joint, role in zip(info.joints[:3], limb.root_order, strict=True):
            assert joint.role == role and joint.sign == 1 and joint.reference == 0.0
            rng = limb.ranges[f"root_{role}"]
            assert (rng.lower, rng.upper) == pytest.approx(joint.urdf_range, abs=1e-12)
    for arm in ("rarm", "larm"):  # yaw-roll-yaw: first, middle and last angle are arm_1, arm_2, arm_3's turns
        info, limb = talos.limbs[arm], talos.model.limbs[arm]
        assert limb.root_order == info.root_order == ("yaw", "roll", "yaw")
        assert "bounding_box" not in info.range_method.values()
        assert limb.root.branch == (-1 if arm == "rarm" else 1)  # arm_2's range: [-2.88, 0] right, [0, 2.88] left
        for joint, key in zip(info.joints[:3], ("root_yaw", "root_roll", "root_pitch"), strict=True):
            assert joint.sign == 1 and info.range_method[key] == f"joint:{joint.name}"
            rng = limb.ranges[key]  # arm_3's ±2.44 too: wider than pi, one smooth row (`wide_sector`)
            assert (rng.lower, rng.upper) == pytest.approx(joint.urdf_range, abs=1e-12)
    assert all(limb.root_order == ("pitch", "roll", "yaw") for limb in g1.model.limbs.values())
    assert all("root_order" not in d for d in g1.model.to_dict()["limbs"].values())  # its fingerprint as before


def test_solved_talos_hips_are_reachable_by_the_real_joints(talos):
    """quadruped_asym: with the hips' per-axis box in coman's order the left thigh missed the real reach by
    54 deg; in the Talos's own order the solved thigh frames are reached within the URDF ranges."""
    from solvers import PostureProblem, canonical_task
    from solvers.robots.posture import joint_configuration

    sol = PostureProblem(talos.model, canonical_task("quadruped_asym", talos.model), variant="III").solve(seed=0)
    assert sol.success
    _, misses = joint_configuration(talos, sol)
    assert misses["rleg.root"] < 1e-6 and misses["lleg.root"] < 1e-6


def test_synthetic_legs_take_the_urdf_order_and_flipped_axes_keep_their_sign(tmp_path):
    """Every Tait-Bryan hip order is read as such; a flipped joint's range is negated on its own angle."""
    import itertools

    letters = {"x": "roll", "y": "pitch", "z": "yaw"}
    for k, axes in enumerate(itertools.permutations("xyz")):
        opt = Options(hip_axes=axes, flipped=["left_hip_a_joint"])
        leg = load_urdf_robot(write(tmp_path, opt, f"r{k}.urdf")).model.limbs["lleg"]
        order = tuple(letters[a] for a in axes)
        assert leg.root_order == order
        first = leg.ranges[f"root_{order[0]}"]
        assert (first.lower, first.upper) == pytest.approx((-0.8, 1.2))  # the URDF's [-1.2, 0.8], negated


def test_axis_signs_are_read(tmp_path):
    """A joint whose axis points the other way swings the other way: its range is negated in the model."""
    plain = load_urdf_robot(write(tmp_path)).model.limbs["lleg"]
    assert (plain.middle.lower, plain.middle.upper) == pytest.approx((-1.2, 0.8))
    assert (plain.root_roll.lower, plain.root_roll.upper) == pytest.approx((-1.2, 0.8))
    opt = Options(flipped=["left_knee_joint", "left_hip_b_joint"])
    flipped = load_urdf_robot(write(tmp_path, opt, "flipped.urdf")).model.limbs["lleg"]
    assert (flipped.middle.lower, flipped.middle.upper) == pytest.approx((-0.8, 1.2))
    assert (flipped.root_roll.lower, flipped.root_roll.upper) == pytest.approx((-0.8, 1.2))
    assert flipped.root_pitch == plain.root_pitch


def test_leg_with_two_knees_is_refused_naming_its_joints(tmp_path):
    with pytest.raises(InvalidRobotError) as err:
        load_urdf_robot(write(tmp_path, Options(extra_knee=True)))
    assert "left_knee_joint" in str(err.value) and "left_knee_lower_joint" in str(err.value)


def test_unplain_names_need_a_mapping_and_then_read_the_same(tmp_path):
    path = write(tmp_path, Options(numbered=True))
    with pytest.raises(InvalidRobotError, match="mapping"):
        load_urdf_robot(path)
    limbs = {}
    for limb, side in (("lleg", "l"), ("rleg", "r"), ("larm", "la"), ("rarm", "ra")):
        j = [f"j_{side}_{i}" for i in range(1, 7 if limb.endswith("leg") else 6)]
        limbs[limb] = {"root": j[:3], "middle": j[3], "end": j[4:]}
    mapping = tmp_path / "map.json"
    mapping.write_text(json.dumps({"schema": "mol_env.robot_mapping/1", "limbs": limbs}))
    mapped = load_robot(path, mapping=mapping)
    named = load_robot(write(tmp_path, name="named.urdf"))
    assert robot_fingerprint(mapped.with_changes(name="x")) == robot_fingerprint(named.with_changes(name="x"))


def test_mapping_with_a_broken_chain_is_refused(tmp_path):
    path = write(tmp_path)
    mapping = tmp_path / "map.json"
    chain = {"root": ["left_hip_a_joint", "left_hip_c_joint", "left_hip_b_joint"], "middle": "left_knee_joint"}
    mapping.write_text(json.dumps({"limbs": {"lleg": chain}}))
    with pytest.raises(InvalidRobotError, match="left_hip_c_joint"):
        load_urdf_robot(path, mapping)


def test_defects_zero_mass_and_copied_com(tmp_path):
    zero = load_urdf_robot(write(tmp_path, Options(zero_mass="right_shank_link"), "zero.urdf"))
    assert [(d.kind, d.links) for d in zero.defects if d.kind == "zero_mass"] == [("zero_mass", ("right_shank_link",))]
    assert zero.model.total_mass == pytest.approx(synthetic.total_mass() - synthetic.MASSES["shank"])
    copied = load_urdf_robot(write(tmp_path, Options(copied_thigh_com=True), "copied.urdf"))
    kinds = {(d.kind, d.links) for d in copied.defects}
    assert kinds == {("com_not_mirrored", ("left_thigh_link", "right_thigh_link"))}
    bare = load_urdf_robot(write(tmp_path, Options(no_inertial=["left_head_frame", "head"]), "bare.urdf"))
    assert [d.links for d in bare.defects if d.kind == "missing_inertial"] == [("head",)]


def test_a_sole_that_is_not_flat_is_a_defect(tmp_path):
    """A flat box sole is no defect; the same box turned by 4 mrad (its bottom corners 0.8 mm apart in height) is
    one on each foot, with the spread as its number; the Talos's foot mesh (0.94 mm) is one too."""
    flat = load_urdf_robot(write(tmp_path, Options(), "flat.urdf"))
    assert not [d for d in flat.defects if d.kind == "sole_not_flat"]
    tilted = load_urdf_robot(write(tmp_path, Options(sole_pitch=0.004), "tilted.urdf"))
    found = {d.links: d.value for d in tilted.defects if d.kind == "sole_not_flat"}
    assert found == {("left_foot_link",): pytest.approx(0.2 * math.sin(0.004), abs=1e-9),
                     ("right_foot_link",): pytest.approx(0.2 * math.sin(0.004), abs=1e-9)}  # fmt: skip
    assert np.allclose(tilted.limbs["lleg"].sole_polygon, flat.limbs["lleg"].sole_polygon, atol=1e-3)


def test_a_sole_band_rests_on_the_largest_face_of_its_lower_hull():
    """A 0.2 m square sole whose centre point is 0.5 mm lower: a rigid foot tilted onto one of the four triangles
    of its lower hull rests on a quarter of the sole; a plane band (the corners alone, tilted) on all of it."""
    from solvers.robots.soles import largest_lower_face, sole_flatness

    corners = np.array([[0.1, 0.1, 0.0], [-0.1, 0.1, 0.0], [-0.1, -0.1, 0.0], [0.1, -0.1, 0.0]])
    tent = np.vstack([corners, [0.0, 0.0, -0.0005]])
    assert largest_lower_face(tent) == pytest.approx(0.01, rel=1e-3)  # 0.04 m² / 4
    flatness = sole_flatness(tent)
    assert flatness.largest_face_share == pytest.approx(0.25, rel=1e-3) and flatness.resting_points == 1
    tilted = corners + np.array([[0.0, 0.0, 0.004 * x] for x in corners[:, 0]])
    assert sole_flatness(tilted).largest_face_share == pytest.approx(1.0)


def test_talos_feet_are_not_flat(talos):
    found = {d.links[0]: d for d in talos.defects if d.kind == "sole_not_flat"}
    assert set(found) == {"leg_left_6_link", "leg_right_6_link"}
    assert found["leg_left_6_link"].value == pytest.approx(0.000943, abs=1e-6)
    assert "rests on 3 of them" in found["leg_left_6_link"].detail
    assert "lower convex hull, on 12 %" in found["leg_left_6_link"].detail  # its largest face: 26 of 217 cm²


def test_names_resolve_and_coman_stays_embedded(tmp_path):
    assert load_robot("coman") == coman()
    assert robot_fingerprint(load_robot()) == robot_fingerprint(coman())
    assert resolve_robot("g1").urdf.name == "g1_29dof_rev_1_0.urdf"
    assert resolve_robot("talos").mapping.name == "talos.json"
    with pytest.raises(InvalidRobotError, match="unknown robot"):
        resolve_robot("no_such_robot")
    with pytest.raises(InvalidRobotError, match="does not exist"):
        resolve_robot(str(tmp_path / "missing.urdf"))


def test_missing_example_robot_data_says_how_to_install(tmp_path, monkeypatch):
    monkeypatch.setenv("EXAMPLE_ROBOT_DATA_DIR", str(tmp_path))
    with pytest.raises(InvalidRobotError, match="robots/"):
        resolve_robot("g1")
    monkeypatch.delenv("EXAMPLE_ROBOT_DATA_DIR")
    monkeypatch.setattr("solvers.robots.catalog._prefix_candidates", lambda: [tmp_path])
    with pytest.raises(InvalidRobotError, match=r"pip install -e '\.\[robots\]'"):
        resolve_robot("g1")


def test_a_published_robot_that_does_not_fit_is_refused_naming_its_joints():
    """The Romeo of example-robot-data: its `RElbowYaw` turns the upper arm but is named like an elbow, so the
    arm has 2 shoulder joints and 2 elbow joints; refused, never forced into 3 + 1."""
    with pytest.raises(InvalidRobotError) as err:
        load_urdf_robot("romeo")
    message = str(err.value)
    assert "does not fit a 3-DOF shoulder + 1-DOF elbow" in message
    assert all(j in message for j in ("RShoulderPitch", "RShoulderYaw", "RElbowRoll", "RElbowYaw"))


def test_robot_from_urdf_reads_the_model_load_urdf_robot_reads(tmp_path):
    """The exported reader's default is the catalog's: the legs end at the ankles (issue 16), so a model read
    with `robot_from_urdf(path)` has the fingerprint of `load_robot(path)` (and of a warm-start model trained on it)."""
    from solvers.robots import robot_from_urdf

    path = write(tmp_path)
    direct, loaded = robot_from_urdf(path).model, load_robot(path)
    assert direct.limbs["lleg"].sole_height == pytest.approx(synthetic.ANKLE_TO_SOLE)
    assert robot_fingerprint(direct) == robot_fingerprint(loaded)
    folded = robot_from_urdf(path, ankle=False).model
    assert robot_fingerprint(folded) == robot_fingerprint(load_robot(path, ankle=False)) != robot_fingerprint(direct)


def test_a_false_ankle_of_any_type_folds_the_legs(tmp_path):
    """`ankle` is read as a truth value, as before issue 16 (`bool(ankle)`): 0 and numpy's False fold the legs as
    False does; only None is the default (the ankle model)."""
    path = write(tmp_path)
    for falsy in (False, 0, np.False_):
        assert load_urdf_robot(path, ankle=falsy).model.limbs["lleg"].sole_height == 0.0, repr(falsy)
    for truthy in (None, True, 1, np.True_):
        assert load_urdf_robot(path, ankle=truthy).model.limbs["lleg"].sole_height > 0.0, repr(truthy)


def test_the_lower_hulls_coplanar_triangles_are_one_face():
    """A 0.2 m square sole (corners and edge midpoints in one plane) with a point 0.5 mm above its centre: the lower
    hull's face is the whole square, triangulated by Qhull into several triangles that must be summed as one face
    (not_flat by its spread, yet a foot rests on all of it)."""
    from solvers.robots.soles import largest_lower_face, sole_flatness

    rim = [(x, y, 0.0) for x in (-0.1, 0.0, 0.1) for y in (-0.1, 0.0, 0.1) if (x, y) != (0.0, 0.0)]
    band = np.array([*rim, (0.0, 0.0, 0.0005)])
    assert largest_lower_face(band) == pytest.approx(0.04, rel=1e-6)
    flatness = sole_flatness(band)
    assert not flatness.flat and flatness.largest_face_share == pytest.approx(1.0)


def test_talos_box_is_the_talos_on_flat_box_soles(talos):
    """`talos_box` (example-robot-data's talos_reduced_box.urdf): the Talos's tree and masses, a flat 210 × 130 mm
    box under each foot, no `sole_not_flat` defect, the leg ending on the box's bottom: the sole frame's 0.107 m
    below the ankle plus the 3.0 mm the frame lies above the box."""
    box = load_urdf_robot("talos_box")
    assert resolve_robot("talos_box").urdf.name == "talos_reduced_box.urdf"
    assert box.model.total_mass == pytest.approx(talos.model.total_mass, rel=1e-12)
    assert not [d for d in box.defects if d.kind == "sole_not_flat"]
    assert {d.kind for d in talos.defects} - {d.kind for d in box.defects} == {"sole_not_flat"}
    for n in ("lleg", "rleg"):
        assert box.limbs[n].end_link.endswith("_sole_link")
        assert box.model.limbs[n].sole_height == pytest.approx(0.110, abs=1e-6)
        assert box.limbs[n].sole == pytest.approx((-0.105, 0.105, -0.065, 0.065), abs=1e-6)
    assert box.model.limbs["lleg"].lower.length == talos.model.limbs["lleg"].lower.length
