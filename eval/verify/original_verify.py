"""The verifier's hold test on the robot's own URDF: `verify_on_original(lumped, solution)` → `VerifyReport`.

The same test as `eval.verify.verify_solution` (scene, open-loop phase, hold run, criteria, report), with the
robot's original file in PyBullet instead of a URDF generated from the lumped model:

* **posture** (`solvers.robots.posture.real_posture`, contacts placed): the solution's segment orientations
  mapped onto the URDF's joints in its own axis order, then each contact limb moved (within its URDF ranges)
  to put its contact point on the target, a sole flat on its surface. The other joints sit at the reference;
* **contact points from the collision geometry** (`contact_geometry`): with the robot placed in PyBullet, the
  signed distance of each contact limb's collision shapes (the end body and everything fixed to it) to its
  surface (a slab by the plane of its top face). Where they reach through it or stop short of it by more than
  `GEOMETRY_TOL`, the contact point moves to the geometry: a sole along its normal by the distance, a hand to
  the point of its shapes nearest to the surface; the limb is placed again (at most `GEOMETRY_PASSES` times;
  a hand whose fit needs more than a joint's effort is posed by its torques, `solvers.robots.hands`);
* **feed-forward**: the real robot's inverse statics at that configuration with the solved contact wrenches
  applied at those points (`real_statics`: g(q) − Σ Jᵀ w, pinocchio), on every joint, locked ones too;
* **scene**: `eval.verify.scene` (ground, slabs for contacts off z = 0, walls), each sole's slab turned with
  the real foot; the expected contacts are any collision shape of the limb's end body or a link fixed to it;
* **torque limits**: each joint's own URDF effort (the hold clips to it, the report lists joints over it);
* **flat soles** (`flat_soles=True`, off by default): each foot's collision shapes replaced by a flat box over
  its sole polygon (`eval.verify.flat_soles`), for files whose soles are not flat (a `sole_not_flat` defect);
* **criteria and thresholds**: `eval.verify.criteria.hold_criteria`, `Thresholds()`, unchanged; the joint
  range check reads the real angles against the URDF's ranges.

The report's `figures["model_to_robot"]` is the model-to-robot gap at the verified posture: the real CoM's
distance from the solution's, the wrench the solved forces leave on the real floating base, the real joint
torques against the lumped model's along the same axes, the contact points' placement errors and geometry
shifts. Units: [m], [N], [N·m], [rad] unless a key says otherwise.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from eval.verify.criteria import hold_criteria
from eval.verify.hold import HoldSettings, run_hold, run_open_loop
from eval.verify.original import ContactPad
from eval.verify.original_sim import OriginalPosture, contact_geometry, original_simulation
from eval.verify.pipeline import Simulation, build_report
from eval.verify.report import Thresholds, VerifyReport
from eval.verify.scene import Surface, scene_surfaces

GEOMETRY_TOL = 1e-5  # [m] a contact's collision geometry may sit this far off its surface at the placement: a
# rigid contact that starts inside its surface is pushed out at release, one that starts above it falls onto it,
# and the impulse reads as unbalance (with 0.5 mm the G1's hands started 0.03-0.15 mm deep, open loop 2.1-7.2 %;
# within 0.01 mm, 0.02-0.07 %: docs/robots-verify.md)
GEOMETRY_PASSES = 3  # placements with the contact points moved to the geometry
KP_PER_GRAVITY_STIFFNESS = 4.0  # kp over M·g·h (coman(): 600 / 150, see `eval.verify.hold`)
OPEN_LOOP_S, OPEN_LOOP_FIT_FROM_S = 0.04, 0.02  # [s]


def _posture(lumped: Any, solution: Any, points: dict[str, tuple[float, float, float]] | None) -> OriginalPosture:
    """The placed real posture with contact points `points` (None: the model's), its statics and placements."""
    import pinocchio

    from solvers.robots.contacts import placement_at_reference
    from solvers.robots.posture import free_flyer_configuration, free_flyer_model, real_posture, real_statics

    real = real_posture(lumped, solution, place_contacts=True, contact_points=points)
    statics = real_statics(lumped, solution, real, balance=True)
    model = free_flyer_model(lumped.source)
    data = model.createData()
    pinocchio.forwardKinematics(model, data, free_flyer_configuration(model, lumped, solution, real.q))
    torso_axes = np.asarray(lumped.torso_axes).T  # columns e1, e2, e3 in the root link frame
    soles = {}
    for name, info in lumped.limbs.items():  # the sole's frame: the torso frame at the reference, carried by the foot
        if info.chain.limb.endswith("leg"):
            body = model.getJointId(info.chain.joints[-1])
            soles[name] = data.oMi[body].rotation @ placement_at_reference(model, lumped, body).rotation.T @ torso_axes
    violations = {}
    for info in lumped.limbs.values():
        for j in info.joints:
            lo, hi = j.urdf_range
            excess = max(lo - real.q[j.name], real.q[j.name] - hi, 0.0)
            if excess > 0:
                violations[j.name] = float(excess)
    return OriginalPosture(
        angles=dict(real.q),
        feedforward=dict(statics.torques),
        range_violations=violations,
        real=real,
        statics=statics,
        solution=solution,
        root_position=data.oMi[1].translation.copy(),
        root_rotation=data.oMi[1].rotation.copy(),
        sole_frames=soles,
    )


def scene_model(lumped: Any) -> Any:
    """The lumped model with each sole as large as the real one (the square of half-width the sole polygon's
    farthest x or y from the contact point): the scene's slabs are sized by it, so that a step carries the
    whole real foot (the G1's toes lie 0.12 m ahead of its contact point, its model square is 0.026 m)."""
    from dataclasses import replace

    limbs = dict(lumped.model.limbs)
    for name, info in lumped.limbs.items():
        if info.sole_polygon:
            extent = max(max(abs(x), abs(y)) for x, y in info.sole_polygon)
            limbs[name] = replace(limbs[name], patch_half_width=max(limbs[name].patch_half_width, extent))
    return replace(lumped.model, limbs=limbs)


def place_on_original(
    lumped: Any, solution: Any, settings: HoldSettings, pads: tuple[ContactPad, ...] = ()
) -> tuple[OriginalPosture, list[Surface], dict[str, dict[str, Any]]]:
    """The placed posture, its scene and the final contact geometry (module docstring): the contact points move
    to the collision geometry (with `pads`, e.g. flat soles) until every contact's shapes lie within
    `GEOMETRY_TOL` of its surface. Each geometry entry also names the link its point is on ("link", the end
    body's URDF link)."""
    points: dict[str, tuple[float, float, float]] | None = None
    for attempt in range(GEOMETRY_PASSES + 1):
        post = _posture(lumped, solution, points)
        surfaces = scene_surfaces(solution, scene_model(lumped), post.sole_frames)
        with original_simulation(
            lumped, solution, post, surfaces, feedforward_scale=1.0, friction_scale=1.0, settings=settings, pads=pads
        ) as sim:
            geometry = contact_geometry(sim, solution, surfaces)
            for n, g in geometry.items():
                g["link"] = sim.link_name[sim.contact_points[n][0]]
        off = {n: g for n, g in geometry.items() if g["point"] is not None and abs(g["distance_m"]) > GEOMETRY_TOL}
        if not off or attempt == GEOMETRY_PASSES:
            return post, surfaces, geometry
        points = dict(post.real.contact_points)
        for n, g in off.items():
            local = np.asarray(points[n])
            if solution.limbs[n].contact_type == "patch":  # the sole moves along its normal onto the geometry
                new = local + g["distance_m"] * np.asarray(g["normal_in_body"])
            else:  # a hand: the point of its shapes nearest to the surface
                new = np.asarray(g["point"])
            points[n] = (float(new[0]), float(new[1]), float(new[2]))
    raise AssertionError("unreachable")


PAD_THICKNESS = 0.004  # [m] a hand pad's thickness: it lies inside the hand, its face on the contact surface


def hand_pads(solution: Any, geometry: dict[str, dict[str, Any]], half_width: float) -> tuple[ContactPad, ...]:
    """A square contact pad of `half_width` [m] under each hand (a point contact) at its placed contact point:
    the face on the surface plane through the point, the box inside the hand (`PAD_THICKNESS`). The paper's hand
    is a point contact on a rigid forearm; the real hand has three wrist joints the model locks, and on one
    vertex of its mesh it turns about the line from the wrist to that vertex (docs/robots-verify.md)."""
    from scipy.spatial.transform import Rotation

    pads = []
    for n, g in geometry.items():
        if solution.limbs[n].contact_type == "patch" or g["point"] is None:
            continue  # a sole has its own geometry
        normal = np.asarray(g["normal_in_body"], dtype=float)
        normal /= np.linalg.norm(normal)
        helper = np.eye(3)[int(np.argmin(np.abs(normal)))]
        x = np.cross(helper, normal)
        x /= np.linalg.norm(x)
        frame = np.column_stack([x, np.cross(normal, x), normal])  # columns x, y, z = the surface normal
        centre = np.asarray(g["point"], dtype=float) + 0.5 * PAD_THICKNESS * normal
        rpy = Rotation.from_matrix(frame).as_euler("xyz")  # URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll)
        pads.append(
            ContactPad(
                str(g["link"]),
                (float(centre[0]), float(centre[1]), float(centre[2])),
                (float(rpy[0]), float(rpy[1]), float(rpy[2])),
                (2 * half_width, 2 * half_width, PAD_THICKNESS),
            )
        )
    return tuple(pads)


def model_to_robot_gap(lumped: Any, post: OriginalPosture, geometry: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The gap between the lumped model and the real robot at the verified posture (module docstring)."""
    from solvers.robots.posture import free_flyer_model, model_contact_points, real_statics

    real, statics = post.real, post.statics
    unbalanced = real_statics(lumped, post.solution, real)  # the solved wrenches as they are
    gaps = {j: unbalanced.torques[j] - unbalanced.model_torques[j] for j in unbalanced.model_torques}
    worst = max(gaps, key=lambda j: abs(gaps[j]))
    model = free_flyer_model(lumped.source)
    ratios = {}
    for j, tau in statics.torques.items():
        effort = float(model.effortLimit[model.joints[model.getJointId(j)].idx_v])
        if effort > 0:
            ratios[j] = abs(tau) / effort
    top = max(ratios, key=ratios.__getitem__)
    moment = np.asarray(unbalanced.base_moment)
    model_points = model_contact_points(lumped)
    return {
        "com_shift_m": real.com_shift,
        "base_force_n": list(unbalanced.base_force),
        "base_moment_nm": list(unbalanced.base_moment),
        "base_moment_as_com_offset_m": float(np.linalg.norm(moment)) / lumped.model.weight,
        "balancing_wrench_change": {
            n: {"force_over_weight": f, "torque_nm": m} for n, (f, m) in statics.wrench_change.items()
        },
        "balance_feasible": statics.balance_feasible,
        "cop_margin_m": statics.cop_margins,
        "torque_gap_nm": gaps,
        "largest_torque_gap": {
            "joint": worst,
            "real_nm": unbalanced.torques[worst],
            "model_nm": unbalanced.model_torques[worst],
        },
        "torque_gap_rms_nm": float(np.sqrt(np.mean(np.square(list(gaps.values()))))),
        "highest_torque_over_limit": {"joint": top, "ratio": ratios[top]},
        "joints_over_limit": {j: r for j, r in sorted(ratios.items(), key=lambda kv: -kv[1]) if r > 1.0},
        "orientation_miss_deg": {k: math.degrees(v) for k, v in real.misses.items()},  # root frames, soles
        "placement_error_m": real.placement_errors,
        "contact_geometry_distance_m": {n: g["distance_m"] for n, g in geometry.items()},
        "contact_point_shift_m": {
            n: float(np.linalg.norm(np.subtract(real.contact_points[n], model_points[n]))) for n in geometry
        },
    }


def settings_for(lumped: Any, solution: Any, settings: HoldSettings | None = None) -> HoldSettings:
    """The hold settings of `solution` on the original URDF: `settings` (default `HoldSettings()`) with

    * kp (and the contact ankles' kp) at least `KP_PER_GRAVITY_STIFFNESS` times the posture's gravitational
      stiffness M·g·h (h: the solved CoM's height above the lowest contact): the rule behind coman()'s
      600 N·m/rad (4 × its 150 N·m/rad standing on one foot, `eval.verify.hold`); the Talos (886 N, h ≈ 0.9 m)
      needs about 3200;
    * the open-loop phase `OPEN_LOOP_S` long, fitted from `OPEN_LOOP_FIT_FROM_S`: the same 20 ms fit window,
      after the contacts have engaged (chosen while the Talos's feet seemed to ring for 16 ms; that was its
      foot meshes' contact jumping between vertices, which does not settle at all: docs/robots-verify.md)."""
    from dataclasses import replace

    st = settings or HoldSettings()
    contacts = [ls for ls in solution.limbs.values() if ls.mode == "contact"]
    lowest = min((float(ls.target[2]) for ls in contacts), default=0.0)
    stiffness = lumped.model.weight * max(float(solution.com[2]) - lowest, 0.0)
    kp = max(st.kp, KP_PER_GRAVITY_STIFFNESS * stiffness)
    return replace(
        st,
        kp=kp,
        ankle_kp=max(st.ankle_kp, kp),
        open_loop_s=max(st.open_loop_s, OPEN_LOOP_S),
        open_loop_fit_from_s=max(st.open_loop_fit_from_s, OPEN_LOOP_FIT_FROM_S),
    )


def verify_on_original(
    lumped: Any,
    solution: Any,
    *,
    duration_s: float = 2.0,
    feedforward: bool = True,
    feedforward_scale: float = 1.0,
    friction_scale: float = 1.0,
    image: str | Path | None = None,
    thresholds: Thresholds | None = None,
    settings: HoldSettings | None = None,
    hand_pad: float | None = None,
    flat_soles: bool = False,
) -> VerifyReport:
    """Simulate `solution` (of `lumped.model`, a `solvers.robots.UrdfRobot`) on the robot's original URDF for
    `duration_s` [s] and check the hold criteria (module docstring). `feedforward_scale` multiplies the real
    feed-forward (a negative control: 0.9 must fail); `feedforward=False` is PD only. `hand_pad`: the
    half-width [m] of a square contact pad added under each hand contact (`hand_pads`, a scene addition: the
    file, its masses and inertias unchanged); None (default): the hands' own collision geometry only.
    `flat_soles`: each foot's collision shapes replaced by a flat box over its sole polygon
    (`eval.verify.flat_soles`, for a file whose soles are not flat: a `sole_not_flat` defect)."""
    from eval.verify.flat_soles import flat_sole_pads
    from solvers.errors import InvalidSolutionError

    if solution.robot != lumped.model.name:
        raise InvalidSolutionError(f"the solution is for robot {solution.robot!r}, not {lumped.model.name!r}")
    th, st = thresholds or Thresholds(), settings_for(lumped, solution, settings)
    if hand_pad is not None and not (0 < hand_pad < 0.1):
        raise InvalidSolutionError(f"hand_pad is a half-width in (0, 0.1) m, got {hand_pad}")
    soles = flat_sole_pads(lumped) if flat_soles else ()
    post, surfaces, geometry = place_on_original(lumped, solution, st, soles)
    hands = () if hand_pad is None else hand_pads(solution, geometry, hand_pad)
    pads = soles + hands
    common = {
        "feedforward_scale": feedforward_scale if feedforward else 0.0,
        "friction_scale": friction_scale,
        "settings": st,
        "pads": pads,
    }
    with original_simulation(lumped, solution, post, surfaces, **common) as sim:  # type: ignore[arg-type]
        open_loop = run_open_loop(sim, st)
    t_wall = time.perf_counter()
    with original_simulation(lumped, solution, post, surfaces, **common) as sim:  # type: ignore[arg-type]
        hold = run_hold(sim, solution, duration_s, st, image, th.unexpected_force_n, t_wall)
        file_damping = sim.file_damping
    simulation = Simulation(post, surfaces, hold, open_loop)  # type: ignore[arg-type]
    criteria = hold_criteria(solution, lumped.model, post, hold, open_loop, th)  # type: ignore[arg-type]
    run = {"duration_s": duration_s, "feedforward": feedforward, "friction_scale": friction_scale}
    report = build_report(solution, lumped.model, simulation, criteria, run, th, st, ())
    report.figures["model_to_robot"] = model_to_robot_gap(lumped, post, geometry)
    report.settings |= {"original_urdf": lumped.source, "feedforward_scale": common["feedforward_scale"]}
    if hands:
        report.settings["hand_pad_half_width_m"] = hand_pad
    report.settings["flat_soles"] = flat_soles
    report.settings["file_joint_damping_removed"] = file_damping
    shifted = {n: v for n, v in report.figures["model_to_robot"]["contact_point_shift_m"].items() if v > 1e-9}
    note = f"the robot's own URDF ({Path(lumped.source).name}); feed-forward: its inverse statics with the solved "
    note += "contact wrenches; torque limits: each joint's URDF effort"
    if shifted:
        note += "; contact points moved to the collision geometry by "
        note += ", ".join(f"{n} {v * 1e3:.1f} mm" for n, v in shifted.items())
    if hands:
        note += f"; a scene addition: a {2e3 * hand_pad:.0f} mm square contact pad under each hand ("  # type: ignore[operator]
        note += ", ".join(p.link for p in hands) + ")"
    if soles:
        note += "; flat soles: the collision shapes of " + ", ".join(n for p in soles for n in p.replaces)
        note += (
            " replaced by a box over each sole polygon ("
            + ", ".join(f"{p.size[0] * 1e3:.0f} x {p.size[1] * 1e3:.0f} mm" for p in soles)
            + ")"
        )
    if file_damping:
        values = sorted(set(file_damping.values()))
        note += f"; the file's joint damping ({', '.join(f'{v:g}' for v in values[:3])} N·m·s/rad on "
        note += f"{len(file_damping)} joints) set to 0, the PD's kd damping instead"
    report.notes.append(note)
    uneven = [d for d in getattr(lumped, "defects", []) if d.kind == "sole_not_flat"]
    if uneven and not flat_soles:
        report.notes.append(
            "the file's soles are not flat ("
            + "; ".join(f"{', '.join(d.links)}: {d.detail}" for d in uneven)
            + "): a foot placed flat rests on a few vertices and PyBullet's contact jumps between them; "
            "flat_soles=True (--flat-soles) replaces them by a flat box (docs/robots-verify.md)"
        )
    return report
