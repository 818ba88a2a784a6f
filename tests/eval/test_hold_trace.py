"""The raw measurements of the PyBullet hold (eval.verify.hold) on a posture whose answer is known: standing,
solved to a true static equilibrium, simulated at rest. Every figure of the trace has its expected value: the
contacts carry the solution's forces (the sum: the weight W = 294.3 N), nothing else touches, the posture
does not move (sub-millimetre), the feed-forward alone balances it (open loop), and without feed-forward
the PD applies all of the torque (its share is exactly 1)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from eval.verify import posture_from_solution, pybullet_joint_positions, scene_surfaces
from eval.verify.hold import HoldSettings, simulate_hold, simulate_open_loop
from eval.verify.urdf import joint_names
from solvers import PostureProblem, canonical_task, coman

ROBOT = coman()
W = ROBOT.weight


@pytest.fixture(scope="module")
def standing() -> tuple[Any, Any, list, dict, dict]:
    sol = PostureProblem(ROBOT, canonical_task("standing"), variant="III").solve(seed=0)
    assert sol.success, sol.status
    post = posture_from_solution(sol, ROBOT)
    surfaces = scene_surfaces(sol, ROBOT, {k: v for k, v in post.link_frames.items() if k.endswith("_foot")})
    st = HoldSettings()
    hold = simulate_hold(sol, ROBOT, post, surfaces, duration_s=1.0, feedforward=True, friction_scale=1.0, settings=st)
    ol = simulate_open_loop(sol, ROBOT, post, surfaces, friction_scale=1.0, settings=st)
    return sol, post, surfaces, hold, ol


def test_the_hold_trace_of_an_equilibrium(standing) -> None:
    sol, post, _, m, _ = standing
    names = joint_names(ROBOT)
    assert m["n_steps"] == 2000 and Path(m["urdf"]).is_file() and m["sim_wall_time_s"] > 0
    assert m["mu_used"] == {"rleg": 0.8, "lleg": 0.8}
    assert 0 < m["final_base_drift_m"] <= m["base_drift_m"] < 1e-3
    assert 0 < m["final_base_rotation_deg"] <= m["base_rotation_deg"] < 0.05
    assert set(m["slip_m"]) == {"rleg", "lleg"} and max(m["slip_m"].values()) < 1e-4
    assert m["contact_fraction"] == {"rleg": 1.0, "lleg": 1.0} and m["contact_lost_at_s"] == {}
    assert m["unexpected_contacts"] == [] and m["saturated_joints"] == []
    assert 0 < m["pd_share"] < 0.05
    for n in ("rleg", "lleg"):  # each sole carries the solution's force, about half the weight
        assert np.linalg.norm(np.asarray(m["pybullet_forces"][n]) - sol.limbs[n].force) < 0.02 * W
        assert m["pybullet_forces"][n][2] == pytest.approx(W / 2, rel=0.05)
    assert np.linalg.norm(np.asarray(m["total_force"]) - [0.0, 0.0, W]) < 0.01 * W
    assert m["normal_force_sum"] == pytest.approx(W, rel=0.01)
    assert list(m["final_angles"]) == names and list(m["final_pd_torques"]) == names
    for j in names:
        assert m["final_angles"][j] == pytest.approx(post.angles[j], abs=5e-3), j
        assert abs(m["final_pd_torques"][j]) < 3.0, j  # 600 N·m/rad × < 5 mrad


def test_the_open_loop_phase_of_an_equilibrium(standing) -> None:
    _, post, _, _, ol = standing
    names = joint_names(ROBOT)
    limits = {j: ROBOT.limbs[j.split("_")[0]].torque_limit for j in names}
    ff = sum(min(abs(post.feedforward[j]), limits[j]) for j in names)
    assert ol["feedforward_abs_sum_nm"] == pytest.approx(ff, rel=1e-12) and ff > 5.0  # 8.1 N·m
    assert list(ol["unbalanced_torques_nm"]) == names
    assert ol["unbalanced_share"] == pytest.approx(sum(abs(v) for v in ol["unbalanced_torques_nm"].values()) / ff)
    assert ol["unbalanced_share"] < 0.01
    assert ol["max_joint_excursion_rad"] < 1e-3 and ol["max_base_drift_m"] < 1e-4


def test_without_feedforward_the_pd_applies_all_of_the_torque(standing) -> None:
    sol, post, surfaces, _, _ = standing
    st = HoldSettings()
    m = simulate_hold(sol, ROBOT, post, surfaces, duration_s=0.3, feedforward=False, friction_scale=0.5, settings=st)
    assert m["pd_share"] == 1.0 and m["n_steps"] == 600
    assert m["mu_used"] == {"rleg": 0.4, "lleg": 0.4}
    ol = simulate_open_loop(sol, ROBOT, post, surfaces, feedforward=False, friction_scale=1.0, settings=st)
    assert ol["feedforward_abs_sum_nm"] == 0.0 and math.isinf(ol["unbalanced_share"])
    assert ol["max_joint_excursion_rad"] > 1e-3  # unpowered, the joints give way at once


def test_pybullet_places_the_joints_where_the_solution_has_them(standing) -> None:
    sol, post, _, _, _ = standing
    pos = pybullet_joint_positions(post, ROBOT)
    for limb, ls in sol.limbs.items():
        assert np.abs(pos[limb] - ls.joints).max() < 1e-3, limb


def test_an_image_of_the_final_state(standing, tmp_path: Path) -> None:
    sol, post, surfaces, _, _ = standing
    image = tmp_path / "final.png"
    m = simulate_hold(
        sol,
        ROBOT,
        post,
        surfaces,
        duration_s=0.01,
        feedforward=True,
        friction_scale=1.0,
        settings=HoldSettings(),
        image=image,
    )
    assert m["image"] == str(image) and image.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    from matplotlib import image as mpimg

    assert mpimg.imread(image).shape[:2] == (480, 640)


def test_rotation_angle_survives_rounding_at_0_and_180_degrees() -> None:
    """The angle of Ra⁻¹·Rb from its trace, (tr − 1) / 2 clamped to [−1, 1]: for Ra = Rb the rounded cosine often
    reads 1 + 2e-16 (and −1 − 2e-16 at a half turn), which acos refuses unclamped. Rotation.random's 6th, 13th
    and 14th draws (seed 1) are such cases."""
    from scipy.spatial.transform import Rotation

    from eval.verify.hold import _angle_between

    half_turn = Rotation.from_rotvec([0.0, 0.0, math.pi]).as_matrix()
    for R in Rotation.random(20, random_state=1).as_matrix():
        assert _angle_between(R, R) == pytest.approx(0.0, abs=1e-7)
        assert _angle_between(R, R @ half_turn) == pytest.approx(math.pi, abs=1e-7)
        tilt = Rotation.from_rotvec([0.0, 0.3, 0.0]).as_matrix()
        assert _angle_between(R, R @ tilt) == pytest.approx(0.3, abs=1e-12)


def _trace(robot, task_name: str, duration_s: float) -> tuple[Any, dict]:
    sol = PostureProblem(robot, canonical_task(task_name), variant="III").solve(seed=0)
    assert sol.success, sol.status
    post = posture_from_solution(sol, robot)
    surfaces = scene_surfaces(sol, robot, {k: v for k, v in post.link_frames.items() if k.endswith("_foot")})
    st = HoldSettings()
    return sol, simulate_hold(
        sol, robot, post, surfaces, duration_s=duration_s, feedforward=True, friction_scale=1.0, settings=st
    )


def test_every_contact_force_component_is_read_friction_included() -> None:
    """stairs_walls: the hands hold on the side walls by friction (tangential 7.7 N and 8.4 N on the left hand);
    each PyBullet contact force, normal and both friction directions summed, matches the solution's within 1 N,
    and their sum is the weight."""
    sol, m = _trace(ROBOT, "stairs_walls", 0.5)
    for n in ("rleg", "lleg", "rarm", "larm"):
        assert np.abs(np.asarray(m["pybullet_forces"][n]) - sol.limbs[n].force).max() < 1.0, n
    assert np.linalg.norm(sol.limbs["larm"].force[[0, 2]]) > 10.0  # a real friction load on the left hand
    assert np.linalg.norm(np.asarray(m["total_force"]) - [0.0, 0.0, W]) < 0.01 * W
    assert m["unexpected_contacts"] == [] and m["saturated_joints"] == [] and m["contact_lost_at_s"] == {}


def test_a_forearm_in_the_wall_is_recorded_as_an_unexpected_contact() -> None:
    """Without the 20° surface-angle margin the stairs forearm lies in its wall: from the first sample
    (t = 1 step = 0.5 ms) the forearm link `rarm_lower` touches `rarm_surface`, a contact no limb expects. The
    posture is then thrown off: the contacts are lost at the first sample after the 10 ms settling time
    (t = 21 steps = 10.5 ms, samples every 4 steps) and joints saturate."""
    from dataclasses import replace

    flat_robot = ROBOT.with_changes(limbs={n: replace(lb, min_surface_angle=0.0) for n, lb in ROBOT.limbs.items()})
    _, m = _trace(flat_robot, "stairs_walls", 0.5)
    wall = [u for u in m["unexpected_contacts"] if (u["link"], u["surface"]) == ("rarm_lower", "rarm_surface")]
    assert len(wall) == 1 and set(wall[0]) == {"link", "surface", "first_time_s", "max_normal_force"}
    assert wall[0]["first_time_s"] == pytest.approx(0.0005) and wall[0]["max_normal_force"] > 0.1
    assert m["unexpected_contacts"] == sorted(m["unexpected_contacts"], key=lambda u: (u["link"], u["surface"]))
    assert m["contact_lost_at_s"]["rleg"] == pytest.approx(0.0105)
    assert all(t > 0.01 for t in m["contact_lost_at_s"].values())
    assert m["saturated_joints"] and m["saturated_joints"] == sorted(set(m["saturated_joints"]))
    assert set(m["saturated_joints"]) <= set(joint_names(flat_robot))


def test_a_contact_deep_in_a_wall_is_unexpected_whatever_its_force() -> None:
    """A contact no limb expects counts from 0.1 N of normal force *or* from 1 mm of penetration: with the force
    threshold out of reach, the forearm that lies in its wall (above) is still recorded from the first sample, by
    its depth."""
    from dataclasses import replace

    flat_robot = ROBOT.with_changes(limbs={n: replace(lb, min_surface_angle=0.0) for n, lb in ROBOT.limbs.items()})
    sol = PostureProblem(flat_robot, canonical_task("stairs_walls"), variant="III").solve(seed=0)
    post = posture_from_solution(sol, flat_robot)
    surfaces = scene_surfaces(sol, flat_robot, {k: v for k, v in post.link_frames.items() if k.endswith("_foot")})
    m = simulate_hold(
        sol, flat_robot, post, surfaces, duration_s=0.01, feedforward=True, friction_scale=1.0,
        settings=HoldSettings(), unexpected_force_n=1e12,
    )  # fmt: skip
    wall = [u for u in m["unexpected_contacts"] if (u["link"], u["surface"]) == ("rarm_lower", "rarm_surface")]
    assert len(wall) == 1 and wall[0]["first_time_s"] == pytest.approx(0.0005)
    # the diagnostic filter: with the forearm/wall pair ignored, that contact is gone, from the hold and the open loop
    pair = (("rarm_lower", "rarm_surface"),)
    kw = {"feedforward": True, "friction_scale": 1.0, "settings": HoldSettings(), "ignore_collisions": pair}
    m = simulate_hold(sol, flat_robot, post, surfaces, duration_s=0.01, **kw)
    assert not [u for u in m["unexpected_contacts"] if u["link"] == "rarm_lower"]
    kw.pop("feedforward")
    filtered = simulate_open_loop(sol, flat_robot, post, surfaces, **kw)
    kw.pop("ignore_collisions")
    assert simulate_open_loop(sol, flat_robot, post, surfaces, **kw) != filtered


class _CameraSpy:
    """The real pybullet module, with the camera matrices and the image request of `_render` recorded."""

    def __init__(self, pb: Any) -> None:
        self._pb = pb
        self.view: np.ndarray | None = None
        self.proj: np.ndarray | None = None
        self.request: tuple[tuple, dict] | None = None

    def __getattr__(self, name: str) -> Any:
        return getattr(self._pb, name)

    def computeViewMatrixFromYawPitchRoll(self, *args: Any, **kwargs: Any) -> Any:
        out = self._pb.computeViewMatrixFromYawPitchRoll(*args, **kwargs)
        self.view = np.asarray(out).reshape(4, 4).T  # PyBullet's matrices are column-major
        return out

    def computeProjectionMatrixFOV(self, *args: Any, **kwargs: Any) -> Any:
        out = self._pb.computeProjectionMatrixFOV(*args, **kwargs)
        self.proj = np.asarray(out).reshape(4, 4).T
        return out

    def getCameraImage(self, *args: Any, **kwargs: Any) -> Any:
        self.request = (args, kwargs)
        return self._pb.getCameraImage(*args, **kwargs)


def test_the_picture_is_taken_by_the_documented_camera(standing, tmp_path: Path) -> None:
    """`_render` looks at the CoM's point at 0.8 of its height (at least 0.2 m up) from 1.5 m, at yaw 140° and
    pitch −20° (from above), with z up and no roll, through a 45° vertical field of view, 4:3, clipping at 0.05
    and 10 m, and writes a 640 × 480 opaque PNG with the robot in the middle. The expected matrices are derived by
    hand: the eye sits at target + d·(sin ψ cos θ, −cos ψ cos θ, −sin θ) (PyBullet's yaw ψ / pitch θ convention),
    and an OpenGL perspective matrix has f = 1/tan(fov/2) on its diagonal."""
    from matplotlib import image as mpimg

    from eval.verify._pybullet import load_pybullet
    from eval.verify.hold import _render, _simulation

    sol, post, surfaces, _, _ = standing
    spy = _CameraSpy(load_pybullet())
    path = tmp_path / "camera.png"
    settings = HoldSettings()
    with _simulation(sol, ROBOT, post, surfaces, feedforward=True, friction_scale=1.0, settings=settings) as sim:
        _render(spy, sim.client, sol, path)
        _render(spy, sim.client, sol, tmp_path / "no_suffix")  # a PNG whatever the file name says
    assert (tmp_path / "no_suffix").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    target = np.array([sol.com[0], sol.com[1], max(0.8 * sol.com[2], 0.2)])
    yaw, pitch = math.radians(140.0), math.radians(-20.0)
    eye = target + 1.5 * np.array([math.sin(yaw) * math.cos(pitch), -math.cos(yaw) * math.cos(pitch), -math.sin(pitch)])
    world_from_camera = np.linalg.inv(spy.view)
    np.testing.assert_allclose(world_from_camera[:3, 3], eye, atol=1e-6)
    forward = (target - eye) / 1.5  # the camera looks along its −z axis
    np.testing.assert_allclose(-world_from_camera[:3, 2], forward, atol=1e-6)
    assert world_from_camera[2, 0] == pytest.approx(0.0, abs=1e-7)  # no roll: the image's x axis is horizontal
    assert world_from_camera[2, 1] > 0.9  # and its y axis points up
    f, near, far = 1.0 / math.tan(math.radians(22.5)), 0.05, 10.0
    expected = np.zeros((4, 4))
    expected[0, 0], expected[1, 1] = f / (640 / 480), f
    expected[2, 2], expected[2, 3] = -(far + near) / (far - near), -2 * far * near / (far - near)
    expected[3, 2] = -1.0
    np.testing.assert_allclose(spy.proj, expected, rtol=1e-6, atol=1e-7)
    args, kwargs = spy.request
    assert args[:2] == (640, 480) and kwargs["renderer"] == spy.ER_TINY_RENDERER
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rgba = mpimg.imread(path)  # matplotlib writes RGBA; the picture is opaque
    assert rgba.shape == (480, 640, 4) and (rgba[:, :, 3] == 1.0).all()
    rgb = rgba[:, :, :3]
    # the robot is in the middle of the picture: pixels unlike both the sky (top corner) and the ground (bottom
    # corner) cover 8 % of it, centred (measured: 8.2 %, centroid at x 320, y 198 of 640 × 480)
    sky, ground = rgb[:20, :20].reshape(-1, 3).mean(axis=0), rgb[-20:, :20].reshape(-1, 3).mean(axis=0)
    robot = (np.abs(rgb - sky).max(axis=2) > 0.1) & (np.abs(rgb - ground).max(axis=2) > 0.1)
    rows, cols = np.nonzero(robot)
    assert 0.04 < robot.mean() < 0.2
    assert abs(cols.mean() - 320) < 30 and abs(rows.mean() - 240) < 80


def test_a_robot_too_weak_for_the_posture_saturates_and_sags(standing) -> None:
    """The same standing posture on a robot whose leg joints give at most 1.2 N·m: the ankle pitches need 1.58 N·m
    (every other joint ≤ 1.05 N·m), so their torque is clipped from the first step, they are listed as
    saturated, and the robot cannot keep the posture; the open loop applies the clipped feed-forward."""
    import dataclasses

    sol, post, surfaces, _, _ = standing
    legs = {n: dataclasses.replace(limb, torque_limit=1.2) for n, limb in ROBOT.limbs.items() if n.endswith("leg")}
    weak = dataclasses.replace(ROBOT, limbs=ROBOT.limbs | legs)
    over = sorted(j for j in joint_names(ROBOT) if j.split("_")[0].endswith("leg") and abs(post.feedforward[j]) > 1.2)
    assert over == ["lleg_end_pitch", "rleg_end_pitch"]
    st = HoldSettings()
    m = simulate_hold(sol, weak, post, surfaces, duration_s=0.5, feedforward=True, friction_scale=1.0, settings=st)
    assert set(over) <= set(m["saturated_joints"])
    assert m["base_rotation_deg"] > 5.0 and m["base_drift_m"] > 0.05  # it falls (10.9°, 0.23 m; coman: 0.05°, 1 mm)
    ol = simulate_open_loop(sol, weak, post, surfaces, friction_scale=1.0, settings=st)
    limit = {j: (1.2 if j.split("_")[0].endswith("leg") else 40.0) for j in joint_names(ROBOT)}
    clipped = sum(min(abs(post.feedforward[j]), limit[j]) for j in joint_names(ROBOT))
    assert ol["feedforward_abs_sum_nm"] == pytest.approx(clipped, rel=1e-12)
    assert clipped < sum(abs(v) for v in post.feedforward.values()) - 0.7  # 2 × 0.38 N·m clipped away
    assert ol["unbalanced_share"] > 0.1  # the clipped ankles leave their deficit unbalanced (15.5 %)


def test_the_hold_runs_in_its_own_client_beside_another(standing, tmp_path: Path) -> None:
    """Every PyBullet call of the hold names its own client: with another DIRECT client connected first (one box
    in its world), so that PyBullet's default client is not the simulation's, the trace, the open loop, the
    picture and the forward kinematics are the same, number for number and byte for byte, as without it, and the
    other world still holds its box. A call that fell back on the default client would load, step, read or reset
    the wrong world."""
    from eval.verify._pybullet import connect, load_pybullet

    sol, post, surfaces, _, _ = standing
    st = HoldSettings()

    def measure(tag: str) -> tuple[dict, dict, dict, bytes]:
        image = tmp_path / f"{tag}.png"
        hold = simulate_hold(
            sol, ROBOT, post, surfaces, duration_s=0.05, feedforward=True, friction_scale=1.0, settings=st, image=image
        )
        ol = simulate_open_loop(sol, ROBOT, post, surfaces, friction_scale=1.0, settings=st)
        fk = {n: v.tolist() for n, v in pybullet_joint_positions(post, ROBOT).items()}
        del hold["sim_wall_time_s"], hold["image"]
        return hold, ol, fk, image.read_bytes()

    alone = measure("alone")
    pb = load_pybullet()
    other = connect()
    try:
        box = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[0.1, 0.1, 0.1], physicsClientId=other)
        pb.createMultiBody(baseMass=1.0, baseCollisionShapeIndex=box, physicsClientId=other)
        beside = measure("beside")
        assert pb.getNumBodies(physicsClientId=other) == 1  # the other world was neither reset nor loaded into
    finally:
        pb.disconnect(physicsClientId=other)
    # a real trace: both soles carry load from the second sample on (25 of the 26 samples of 50 ms)
    assert alone[0]["contact_fraction"] == {"rleg": 25 / 26, "lleg": 25 / 26} and alone[0]["contact_lost_at_s"] == {}
    assert beside[0] == alone[0] and beside[1] == alone[1] and beside[2] == alone[2]
    assert beside[3] == alone[3]


def _short_hold(standing, settings: HoldSettings, duration_s: float = 0.05, **kwargs: Any) -> dict:
    sol, post, surfaces, _, _ = standing
    return simulate_hold(
        sol, ROBOT, post, surfaces, duration_s=duration_s, feedforward=True, friction_scale=1.0, settings=settings,
        **kwargs,
    )  # fmt: skip


def test_the_final_window_counts_the_samples_it_holds(standing) -> None:
    """50 ms = 100 steps, sampled at steps 0, 4, …, 96 and the last one, 99: 26 samples. At the first (0.5 ms)
    the soles do not yet carry load. A window of the whole run holds all 26 (25 loaded: 25/26); a window of one
    step holds the last sample alone, whose forces are the averages (the weight, to 5 %)."""
    dt = HoldSettings().dt
    whole = _short_hold(standing, HoldSettings(window=0.05))
    assert whole["n_steps"] == 100 and whole["contact_fraction"] == {"rleg": 25 / 26, "lleg": 25 / 26}
    assert whole["contact_lost_at_s"] == {}
    last = _short_hold(standing, HoldSettings(window=dt))
    assert last["contact_fraction"] == {"rleg": 1.0, "lleg": 1.0}
    assert last["normal_force_sum"] == pytest.approx(W, rel=0.05)
    assert last["total_force"][2] == pytest.approx(W, rel=0.05)
    assert sum(f[2] for f in last["pybullet_forces"].values()) == pytest.approx(W, rel=0.05)
    every_step = _short_hold(standing, HoldSettings(window=0.05, sample_every=1))  # 100 samples, 99 loaded
    assert every_step["contact_fraction"] == {"rleg": 0.99, "lleg": 0.99}
    for m in (whole, last):  # flat ground: the normals are vertical, so ΣF_z is the sum of the normal forces
        assert m["normal_force_sum"] == pytest.approx(m["total_force"][2], rel=1e-12)
    # the PD share of a one-step window: Σ|τ_pd| / Σ|τ_ff + τ_pd| of the last step, from its reported PD torques
    pd = np.array([last["final_pd_torques"][j] for j in joint_names(ROBOT)])
    ff = np.array([standing[1].feedforward[j] for j in joint_names(ROBOT)])
    assert np.abs(pd).max() > 1e-3  # the PD does act by then
    assert last["pd_share"] == pytest.approx(np.abs(pd).sum() / np.abs(ff + pd).sum(), rel=1e-12)


def test_the_first_steps_of_a_hold(standing) -> None:
    """One step from rest: the joints are at q* with q̇ = 0, so the PD applies nothing (its share 0, every
    final PD torque 0) and the soles, not yet loaded at 0.5 ms, report no force. Two steps, with a one-step
    window sampled every step: the second sample, alone in the window, is loaded."""
    dt = HoldSettings().dt
    one = _short_hold(standing, HoldSettings(window=dt, sample_every=1), duration_s=dt)
    assert one["n_steps"] == 1 and one["contact_fraction"] == {"rleg": 0.0, "lleg": 0.0}
    assert one["pd_share"] == 0.0 and set(one["final_pd_torques"].values()) == {0.0}
    assert one["normal_force_sum"] == 0.0 and one["total_force"] == [0.0, 0.0, 0.0]
    assert one["pybullet_forces"] == {"rleg": [0.0, 0.0, 0.0], "lleg": [0.0, 0.0, 0.0]}
    two = _short_hold(standing, HoldSettings(window=dt, sample_every=1), duration_s=2 * dt)
    assert two["n_steps"] == 2 and two["contact_fraction"] == {"rleg": 1.0, "lleg": 1.0}
    assert 0 < two["normal_force_sum"] < W  # the contacts are engaging
    # without feed-forward the PD applies all of the torque: its share is 1 once that torque is measurable (4
    # steps: 1.2 N·m); below 1e-12 N·m (2 steps: 1.5e-17 N·m) it is taken relative to 1e-12 N·m, not divided by ~0
    sol, post, surfaces, _, _ = standing
    st = HoldSettings(window=dt, sample_every=1)
    for n_steps in (2, 4):
        m = simulate_hold(
            sol, ROBOT, post, surfaces, duration_s=n_steps * dt, feedforward=False, friction_scale=1.0, settings=st
        )
        pd_abs = sum(abs(v) for v in m["final_pd_torques"].values())
        assert pd_abs > 0 and m["pd_share"] == pytest.approx(pd_abs / max(pd_abs, 1e-12), rel=1e-9), n_steps
        assert (pd_abs < 1e-12) == (n_steps == 2)
    # the unloaded first sample (t = dt) counts as a lost contact only after the settling time
    settled = _short_hold(standing, HoldSettings(sample_every=1, settle_s=dt), duration_s=2 * dt)
    assert settled["contact_lost_at_s"] == {}
    unsettled = _short_hold(standing, HoldSettings(sample_every=1, settle_s=0.0), duration_s=2 * dt)
    assert unsettled["contact_lost_at_s"] == {"rleg": dt, "lleg": dt}


def test_a_torque_exactly_at_its_limit_is_not_saturated(standing) -> None:
    """One step from rest applies the feed-forward alone; a joint saturates when it needs more than its limit:
    the right ankle pitch (1.58 N·m) on a right leg limited to exactly that is not listed, one limited to the
    next float below is."""
    import dataclasses

    sol, post, surfaces, _, _ = standing
    need = abs(post.feedforward["rleg_end_pitch"])
    dt = HoldSettings().dt
    for limit, expected in ((need, []), (float(np.nextafter(need, 0.0)), ["rleg_end_pitch"])):
        leg = dataclasses.replace(ROBOT.limbs["rleg"], torque_limit=limit)
        robot = dataclasses.replace(ROBOT, limbs=ROBOT.limbs | {"rleg": leg})
        st = HoldSettings(window=dt)
        m = simulate_hold(sol, robot, post, surfaces, duration_s=dt, feedforward=True, friction_scale=1.0, settings=st)
        assert m["saturated_joints"] == expected, limit


def test_contact_ankles_get_their_own_gains_and_a_damping_cap_applies(standing) -> None:
    """τ_pd = kp·(q* − q) − kd·q̇ per joint, with the ankle gains on the ankle joints of the contact feet
    (`*leg_end_*`) and the others elsewhere: with the ankle gains 0 the ankles' final PD torque is exactly 0,
    with the other gains 0 every other joint's is; a simulation that caps kd per joint (the original URDF's
    verifier) at 0, with kp 0, leaves no PD torque at all."""
    from eval.verify.hold import _simulation, run_hold

    sol, post, surfaces, _, _ = standing
    ankles = {j for j in joint_names(ROBOT) if j.split("_")[0].endswith("leg") and "_end_" in j}
    assert len(ankles) == 4
    m = _short_hold(standing, HoldSettings(ankle_kp=0.0, ankle_kd=0.0), duration_s=0.02)
    assert {j for j, v in m["final_pd_torques"].items() if v == 0.0} == ankles
    m = _short_hold(standing, HoldSettings(kp=0.0, kd=0.0), duration_s=0.02)
    assert {j for j, v in m["final_pd_torques"].items() if v != 0.0} == ankles
    st = HoldSettings(kp=0.0, ankle_kp=0.0)
    with _simulation(sol, ROBOT, post, surfaces, feedforward=True, friction_scale=1.0, settings=st) as sim:
        sim.kd_cap = np.zeros(len(sim.names))  # type: ignore[attr-defined]
        capped = run_hold(sim, sol, 0.02, st, None, 0.1, 0.0)
    assert set(capped["final_pd_torques"].values()) == {0.0}
    uncapped = _short_hold(standing, st, duration_s=0.02)
    assert all(v != 0.0 for v in uncapped["final_pd_torques"].values())


def test_the_wall_time_is_that_of_the_call(standing) -> None:
    import time

    t0 = time.perf_counter()
    m = _short_hold(standing, HoldSettings(), duration_s=0.01)
    assert 0 < m["sim_wall_time_s"] <= time.perf_counter() - t0


def test_the_simulation_starts_at_the_postures_base_pose(standing) -> None:
    """`_load_robot` places the torso link frame at the posture's base pose although PyBullet places a body by
    its CoM, which lies off that frame; `_Sim.base_pose` reads the link frame back (CoM − R·offset), and each
    end link sits where PyBullet's forward kinematics of the posture puts it."""
    from eval.verify.hold import _simulation

    sol, post, surfaces, _, _ = standing
    with _simulation(sol, ROBOT, post, surfaces, feedforward=True, friction_scale=1.0, settings=HoldSettings()) as sim:
        assert np.linalg.norm(sim.local_com) > 0.01  # the offset is real
        b, R = sim.base_pose()
        ends = sim.end_positions()
    np.testing.assert_allclose(b, post.base_position, atol=1e-6)
    np.testing.assert_allclose(R, post.base_rotation, atol=1e-6)
    fk = pybullet_joint_positions(post, ROBOT)
    assert set(ends) == set(fk)
    for n, p in ends.items():
        np.testing.assert_allclose(p, fk[n][2], atol=1e-9)


def test_reset_world_sets_the_time_step_solver_iterations_and_gravity() -> None:
    """On a fresh client, `reset_world` applies `HoldSettings`' time step and solver iterations (PyBullet's own
    defaults are 1/240 s and 50), no substeps, and gravity along −z; with no surfaces the world stays empty."""
    from eval.verify._pybullet import connect, load_pybullet
    from eval.verify.hold import reset_world

    pb = load_pybullet()
    client = connect()
    try:
        ids = reset_world(pb, client, 3.5, HoldSettings(dt=1.0 / 1000.0, solver_iterations=37), [])
        params = pb.getPhysicsEngineParameters(physicsClientId=client)
        assert ids == {} and pb.getNumBodies(physicsClientId=client) == 0
    finally:
        pb.disconnect(physicsClientId=client)
    assert params["fixedTimeStep"] == 1.0 / 1000.0 and params["numSolverIterations"] == 37
    assert params["numSubSteps"] == 0
    gravity = [params[f"gravityAcceleration{a}"] for a in "XYZ"]
    assert gravity == [0.0, 0.0, -3.5]


def test_the_open_loop_clips_the_feedforward_both_ways_and_keeps_a_small_share_finite(standing) -> None:
    """Every joint limited to 0.03 N·m: the open loop applies each feed-forward clipped to ±0.03 N·m (standing
    needs more than that both ways), in all less than 1 N·m, and its unbalanced share is still a finite ratio."""
    import dataclasses

    sol, post, surfaces, _, _ = standing
    limit = 0.03
    weak = dataclasses.replace(
        ROBOT, limbs={n: dataclasses.replace(lb, torque_limit=limit) for n, lb in ROBOT.limbs.items()}
    )
    ff = [post.feedforward[j] for j in joint_names(ROBOT)]
    assert min(ff) < -limit and max(ff) > limit
    ol = simulate_open_loop(sol, weak, post, surfaces, friction_scale=1.0, settings=HoldSettings())
    clipped = sum(min(abs(v), limit) for v in ff)
    assert clipped < 1.0 and ol["feedforward_abs_sum_nm"] == pytest.approx(clipped, rel=1e-12)
    assert math.isfinite(ol["unbalanced_share"]) and ol["unbalanced_share"] > 0


def test_the_shortest_open_loop_fits_its_line_through_two_steps(standing) -> None:
    """`open_loop_s` of one step still runs two (the fewest a line is fitted through), from the first sample
    on when `open_loop_fit_from_s` lies past the end."""
    sol, post, surfaces, _, _ = standing
    dt = HoldSettings().dt
    st = HoldSettings(open_loop_s=dt, open_loop_fit_from_s=1.0)
    ol = simulate_open_loop(sol, ROBOT, post, surfaces, friction_scale=1.0, settings=st)
    assert math.isfinite(ol["unbalanced_share"]) and all(math.isfinite(v) for v in ol["unbalanced_torques_nm"].values())
    assert ol["max_joint_excursion_rad"] < 1e-3


def test_the_gui_is_asked_for_when_wanted(standing, monkeypatch: pytest.MonkeyPatch) -> None:
    """`gui=True` asks `connect` for PyBullet's GUI (recorded here; the simulation itself runs headless)."""
    import eval.verify.hold as hold_module
    from eval.verify._pybullet import connect

    asked: list[bool] = []

    def headless(gui: bool = False) -> int:
        asked.append(gui)
        return connect(False)

    monkeypatch.setattr(hold_module, "connect", headless)
    _short_hold(standing, HoldSettings(), duration_s=0.001, gui=True)
    _short_hold(standing, HoldSettings(), duration_s=0.001)
    assert asked == [True, False]
