"""How a robot's soles meet the ground on its own URDF in PyBullet (docs/robots-verify.md, "The Talos standing").

For one canonical task (variant III, seed 0): the sole defects of the file, then, on the file's own foot
geometry, on a copy of the file whose foot meshes have their sole band snapped flat (the binary-STL vertices
within 1 mm of the lowest moved onto it, nothing else changed: a control of the cause) and on flat soles
(`--flat-soles`): over the open-loop phase (feed-forward alone) each sole's normal force, its mean and spread
(standard deviation over the steps) in 20-40 ms against the planned (balanced) one, how many of its contact
points carry load, and the open-loop share; then the full verdict with the feed-forward and with 0.9 of it.
`--lift JOINT` lifts that joint's effort limit in the simulation (a diagnostic of a saturating joint, never a
verification). Needs the `robots` extra.

    python examples/sole_contact.py talos standing
    python examples/sole_contact.py talos single_support --lift arm_right_2_joint
"""

from __future__ import annotations

import argparse
import contextlib
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

import eval.verify.original_verify as original_verify
from eval.verify.flat_soles import flat_sole_pads
from eval.verify.hold import run_open_loop
from eval.verify.original import prepare_urdf
from eval.verify.original_sim import original_simulation
from solvers import PostureProblem, canonical_task
from solvers.robots import load_urdf_robot, resolve_robot
from solvers.robots.urdf import SOLE_BAND
from solvers.robots.urdf_xml import read_links, rpy_matrix

STL_RECORD = np.dtype([("normal", "<f4", 3), ("v", "<f4", 9), ("attr", "<u2")])

FIT = (0.02, 0.04)  # [s] the open-loop fit window (eval.verify.original_verify)


def sole_forces(sim: Any, limbs: list[str]) -> tuple[dict[str, float], dict[str, int]]:
    """Per sole: the normal force [N] PyBullet applies now and how many of its contact points carry load."""
    force, loaded = dict.fromkeys(limbs, 0.0), dict.fromkeys(limbs, 0)
    for c in sim.pb.getContactPoints(bodyA=sim.body, physicsClientId=sim.client):
        for n in limbs:
            if c[3] in sim.contact_links[n]:
                force[n] += c[9] * float(np.asarray(c[7])[2])
                loaded[n] += int(c[9] > 0)
    return force, loaded


def simulation_lifting(joints: list[str]) -> Any:
    """`original_simulation` with the effort limits of `joints` lifted."""

    @contextlib.contextmanager
    def factory(*args: Any, **kwargs: Any) -> Iterator[Any]:
        with original_simulation(*args, **kwargs) as sim:
            for j in joints:
                sim.limits[sim.names.index(j)] = np.inf
            yield sim

    return factory


def snapped_copy(lumped: Any, out_dir: Path) -> Path:
    """A copy of the robot's URDF whose feet's binary-STL collision meshes have the vertices within `SOLE_BAND`
    of the foot's lowest point (along the torso's z at the reference) moved onto it; everything else as the
    file has it (`prepare_urdf`: meshes by absolute path)."""
    import pinocchio

    from solvers.robots.contacts import placement_at_reference
    from solvers.robots.posture import free_flyer_model

    copy = prepare_urdf(lumped.source, out_dir)
    tree = ET.parse(copy)
    elements = {link.get("name"): link for link in tree.getroot().iter("link")}
    collisions = read_links(Path(lumped.source)).collisions
    model, to_torso = free_flyer_model(lumped.source), np.asarray(lumped.torso_axes)
    for info in lumped.limbs.values():
        if not info.chain.limb.endswith("leg"):
            continue
        body = model.getJointId(info.chain.joints[-1])
        for f in model.frames:
            if f.type != pinocchio.FrameType.BODY or f.parentJoint != body:
                continue
            place = placement_at_reference(model, lumped, body) * f.placement  # the link in the root frame
            meshes = [c for c in collisions.get(f.name, []) if c.kind == "mesh"]
            for k, (prim, elem) in enumerate(
                zip(meshes, elements[f.name].findall("collision/geometry/mesh"), strict=False)
            ):
                data = Path(prim.mesh).read_bytes()
                count = int.from_bytes(data[80:84], "little")
                if len(data) != 84 + 50 * count:
                    continue  # ASCII: PyBullet does not load it anyway
                tri = np.frombuffer(data, dtype=STL_RECORD, count=count, offset=84).copy()
                R, xyz, scale = rpy_matrix(prim.rpy), np.asarray(prim.xyz), np.asarray(prim.size)
                in_link = (tri["v"].reshape(-1, 3) * scale) @ R.T + xyz
                v = (in_link @ place.rotation.T + place.translation) @ to_torso.T
                low = v[:, 2].min()
                v[v[:, 2] <= low + SOLE_BAND, 2] = low
                in_link = (v @ to_torso - place.translation) @ place.rotation
                tri["v"] = (((in_link - xyz) @ R) / scale).reshape(-1, 9)
                out = out_dir / f"{f.name}_{k}_snapped.stl"
                out.write_bytes(data[:84] + tri.tobytes())
                elem.set("filename", str(out))
    tree.write(copy)
    return copy


def verdicts(lumped: Any, sol: Any, flat: bool) -> str:
    """The verifier's result with the feed-forward and with 0.9 of it."""
    out = []
    for scale in (1.0, 0.9):
        r = original_verify.verify_on_original(lumped, sol, flat_soles=flat, feedforward_scale=scale)
        c = {x.name: x.value for x in r.criteria}
        result = "holds" if r.passed else "fails " + ", ".join(r.failed)
        out.append(f"x{scale}: {result} (open loop {100 * c['open_loop']:.2f} %, PD share {100 * c['pd_share']:.1f} %)")
    return "; ".join(out)


def report(lumped: Any, sol: Any, flat: bool, lift: list[str]) -> None:
    st = original_verify.settings_for(lumped, sol)
    pads = flat_sole_pads(lumped) if flat else ()
    post, surfaces, _ = original_verify.place_on_original(lumped, sol, st, pads)
    soles = [n for n, ls in sol.limbs.items() if ls.mode == "contact" and ls.contact_type == "patch"]
    planned = {n: post.statics.wrenches[n][2] for n in soles}
    make = simulation_lifting(lift)
    common = {"feedforward_scale": 1.0, "friction_scale": 1.0, "settings": st, "pads": pads}
    with make(lumped, sol, post, surfaces, **common) as sim:
        tau = np.clip(sim.tau_ff, -sim.limits, sim.limits)
        rows, counts = [], []
        for step in range(round(FIT[1] / st.dt)):
            sim.apply(tau)
            if (step + 1) * st.dt > FIT[0]:
                force, loaded = sole_forces(sim, soles)
                rows.append([force[n] for n in soles])
                counts.append([loaded[n] for n in soles])
    with make(lumped, sol, post, surfaces, **common) as sim:
        share = run_open_loop(sim, st)["unbalanced_share"]
    f, k = np.asarray(rows), np.asarray(counts)
    print(f"open loop {100 * share:.2f} %")
    for i, n in enumerate(soles):
        print(
            f"  {n}: normal force {f[:, i].mean():.1f} N (sd {f[:, i].std():.1f} N over the steps), planned "
            f"{planned[n]:.1f} N; loaded contact points {k[:, i].min()}-{k[:, i].max()}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("robot")
    parser.add_argument("task")
    parser.add_argument("--lift", action="append", default=[], help="a joint whose effort limit is lifted")
    args = parser.parse_args()
    lumped = load_urdf_robot(args.robot)
    for d in lumped.defects:
        if d.kind == "sole_not_flat":
            print(f"defect: {', '.join(d.links)}: {d.detail}")
    with tempfile.TemporaryDirectory() as work:
        snapped = load_urdf_robot(snapped_copy(lumped, Path(work)), resolve_robot(args.robot).mapping)
        left = [d for d in snapped.defects if d.kind == "sole_not_flat"]
        print(f"the snapped copy's sole_not_flat defects: {len(left)}")
        for label, robot, flat in (("own geometry", lumped, False), ("sole band snapped flat", snapped, False),
                                   ("flat soles", lumped, True)):  # fmt: skip
            sol = PostureProblem(robot.model, canonical_task(args.task, robot.model), variant="III").solve(seed=0)
            print(f"{label}:", end=" ")
            report(robot, sol, flat, args.lift)
            if not args.lift:
                print("  " + verdicts(robot, sol, flat))


if __name__ == "__main__":
    main()
