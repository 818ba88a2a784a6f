"""How a robot's soles meet the ground on its own URDF in PyBullet (docs/robots-verify.md, "The Talos standing").

For one canonical task (variant III, seed 0) on the file's own foot geometry and on flat soles: the sole defects
of the file, then over the open-loop phase (feed-forward alone) each sole's normal force, its mean and spread
(standard deviation over the steps) in 20-40 ms against the planned (balanced) one, how many of its contact
points carry load, and the open-loop share. `--lift JOINT` lifts that joint's effort limit in the simulation
(a diagnostic of a saturating joint, never a verification). Needs the `robots` extra.

    python examples/sole_contact.py talos standing
    python examples/sole_contact.py talos single_support --lift arm_right_2_joint
"""

from __future__ import annotations

import argparse
import contextlib
from collections.abc import Iterator
from typing import Any

import numpy as np

import eval.verify.original_verify as original_verify
from eval.verify.flat_soles import flat_sole_pads
from eval.verify.hold import run_open_loop
from eval.verify.original_sim import original_simulation
from solvers import PostureProblem, canonical_task
from solvers.robots import load_urdf_robot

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
    print(f"{'flat soles' if flat else 'own geometry'}: open loop {100 * share:.2f} %")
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
    sol = PostureProblem(lumped.model, canonical_task(args.task, lumped.model), variant="III").solve(seed=0)
    for flat in (False, True):
        report(lumped, sol, flat, args.lift)


if __name__ == "__main__":
    main()
