"""`mol-env verify`: the PyBullet hold test of a solution file or of solved canonical tasks."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated

import typer

from eval.cli.app import app
from eval.cli.common import MAX_DURATION_S, TorqueLimitsOpt, check_output, fail, torque_limits_option
from solvers.atomic import write_text_atomic


@app.command()
def verify(
    task: Annotated[str | None, typer.Option(help="canonical task to solve and verify, or 'all'")] = None,
    solution: Annotated[Path | None, typer.Option(help="solution JSON to verify")] = None,
    variant: Annotated[str, typer.Option(help="variant used with --task")] = "III",
    seed: Annotated[int, typer.Option(min=0, help="seed of the random start with --task")] = 0,
    duration: Annotated[float, typer.Option(help="simulated time [s], at most 60")] = 2.0,
    friction_scale: Annotated[float, typer.Option(help="scale the scene's friction (1 = the task's μ)")] = 1.0,
    no_feedforward: Annotated[bool, typer.Option("--no-feedforward", help="PD only (a negative control)")] = False,
    json_out: Annotated[Path | None, typer.Option("--json", help="write the report JSON here")] = None,
    image: Annotated[Path | None, typer.Option(help="offscreen render (.png) of the final state")] = None,
    gui: Annotated[bool, typer.Option(help="open PyBullet's GUI (needs a display)")] = False,
    robot: Annotated[
        str,
        typer.Option(help="coman (embedded) or a URDF robot (catalog name or path): verified on its own URDF"),
    ] = "coman",
    hand_pad: Annotated[
        float | None,
        typer.Option(help="URDF robots: half-width [m] of a square contact pad under each hand (a scene addition)"),
    ] = None,
    flat_soles: Annotated[
        bool,
        typer.Option("--flat-soles", help="URDF robots: each foot's collision replaced by a flat box over its sole"),
    ] = False,
    torque_limits: TorqueLimitsOpt = "off",
    effort_scale: Annotated[
        float,
        typer.Option(help="with --torque-limits joints: the URDF efforts times this in the solve (a margin, (0, 1])"),
    ] = 1.0,
    ankle: Annotated[
        bool | None,
        typer.Option(
            "--ankle/--folded-ankle",
            help="URDF robots: the legs end at the ankles, the sole's height below them along the surface normal "
            "(--ankle, the default for every URDF robot), or run to the soles (--folded-ankle)",
        ),
    ] = None,
) -> None:
    """Check in PyBullet that a posture holds statically; exit 0 only when every criterion passes.

    With a URDF robot (--robot g1, talos or a path), the task is placed in the robot's dimensions, solved on its
    lumped model and held on the robot's original URDF (eval.verify.original_verify; docs/robots.md)."""
    import os

    from solvers import PostureProblem, Solution, canonical_task, canonical_task_names
    from solvers.robots import load_robot, load_urdf_robot, resolve_robot

    if (task is None) == (solution is None):
        fail("give exactly one of --task NAME|all or --solution FILE")
    if gui and not os.environ.get("DISPLAY"):
        fail("--gui needs a display (DISPLAY is not set); use --image for an offscreen render")
    if not all(math.isfinite(x) and x > 0 for x in (duration, friction_scale)):
        fail("--duration and --friction-scale must be finite and positive")
    if duration > MAX_DURATION_S:
        fail(
            f"--duration {duration:g} s is longer than the {MAX_DURATION_S:g} s this hold test allows; "
            "give a shorter one (the default is 2 s)"
        )
    limits = torque_limits_option(torque_limits)
    if limits is not False and solution is not None:
        fail("--torque-limits applies to the solve of --task, not to a --solution file")
    if not 0 < effort_scale <= 1 or (effort_scale != 1 and limits != "joints"):
        fail(f"--effort-scale is in (0, 1] and needs --torque-limits joints, got {effort_scale:g} with {torque_limits}")
    names = [] if task is None else canonical_task_names() if task == "all" else [canonical_task(task).name]
    lumped = None if resolve_robot(robot).urdf is None else load_urdf_robot(robot, ankle=ankle)
    if ankle is not None and lumped is None:
        fail(f"--ankle/--folded-ankle is for a URDF robot, not --robot {robot} (coman()'s legs end at the soles)")
    if hand_pad is not None and (lumped is None or not (0 < hand_pad < 0.1)):
        fail(f"--hand-pad is a half-width in (0, 0.1) m for a URDF robot, got {hand_pad:g} with --robot {robot}")
    if effort_scale != 1 and lumped is None:
        fail(f"--effort-scale is for a URDF robot's efforts, not --robot {robot} (coman() has one 40 N·m limit)")
    if flat_soles and lumped is None:
        fail(f"--flat-soles is for a URDF robot, not --robot {robot}")
    if lumped is not None and gui:
        fail("--gui is for coman; a URDF robot is verified in DIRECT mode (use --image)")
    if lumped is not None:
        model = load_robot(robot, joint_efforts=limits == "joints", effort_scale=effort_scale, ankle=ankle)
    else:
        model = load_robot(robot)
    check_output(json_out, "--json")
    check_output(image, "--image", (".png",))
    if image is not None and len(names) > 1:
        for name in names:
            check_output(image.with_name(f"{image.stem}_{name}{image.suffix}"), "--image")
    if solution is not None:
        sols = {"solution": Solution.from_json(solution)}
        if lumped is not None and sols["solution"].robot != model.name:
            fail(f"--solution is for robot {sols['solution'].robot!r}, not --robot {robot!r}")
    else:
        sols = {}
        for name in names:
            task_ = canonical_task(name, model)
            problem = PostureProblem(model, task_, variant=variant, torque_limits=limits)  # type: ignore[arg-type]
            sol = problem.solve(seed=seed)
            if not sol.success and len(names) == 1:
                fail(f"solver failed on {name}: {sol.status}", code=1)
            sols[name] = sol  # with --task all, a failed solve is verified too: its report fails solver_success
    from eval.verify import format_report_table, verify_solution

    reports = {}
    for name, sol in sols.items():
        img = image
        if image is not None and len(sols) > 1:
            img = image.with_name(f"{image.stem}_{name}{image.suffix}")
        common = {"duration_s": duration, "feedforward": not no_feedforward, "friction_scale": friction_scale}
        if lumped is not None:
            from eval.verify.original_verify import verify_on_original

            report = verify_on_original(lumped, sol, **common, image=img, hand_pad=hand_pad, flat_soles=flat_soles)  # type: ignore[arg-type]
        else:
            report = verify_solution(sol, **common, image=img, gui=gui)  # type: ignore[arg-type]
        reports[sol.task if name == "solution" else name] = report
    typer.echo(format_report_table(reports))
    if json_out is not None:
        payload = (
            {k: r.to_dict() for k, r in reports.items()} if len(reports) > 1 else next(iter(reports.values())).to_dict()
        )
        write_text_atomic(json_out, json.dumps(payload, indent=2))
    failed = {k: r.failed for k, r in reports.items() if not r.passed}
    if failed:
        fail("posture does not hold: " + "; ".join(f"{k}: {', '.join(v)}" for k, v in failed.items()), code=1)
