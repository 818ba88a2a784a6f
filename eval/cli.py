"""`mol-env`: one command line for the whole project.

Exit codes: 0 success, 1 the solver (or verifier) reports failure, 2 bad input.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from solvers import (
    MolEnvError,
    ObjectiveWeights,
    PostureProblem,
    Solution,
    Task,
    canonical_task,
    canonical_task_names,
    coman,
)
from solvers.atomic import write_text_atomic

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="Molecule-inspired multi-contact posture planning for humanoids.")
bench_app = typer.Typer(no_args_is_help=True, help="Benchmarks from random starts.")
app.add_typer(bench_app, name="bench")


def _fail(message: str, code: int = 2) -> None:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code)


QTau = Annotated[float, typer.Option("--q-tau", help="weight of the joint-torque term (eq. 8)")]
QF = Annotated[float, typer.Option("--q-f", help="weight of the contact-force term")]
QLin = Annotated[float, typer.Option("--q-lin", help="weight of the linear terms (base height, β)")]
Beta = Annotated[float, typer.Option("--beta", help="β of the limb-orientation term")]


def _weights(q_tau: float, q_f: float, q_lin: float, beta: float) -> ObjectiveWeights:
    if not all(math.isfinite(w) and w >= 0 for w in (q_tau, q_f, q_lin, beta)):
        _fail("objective weights must be finite and >= 0")
    return ObjectiveWeights(torque=q_tau, force=q_f, linear=q_lin, beta=beta)


def _load_task(task: str | None, task_file: Path | None) -> Task:
    if (task is None) == (task_file is None):
        _fail("give exactly one of --task NAME or --task-file FILE")
    if task_file is not None:
        try:
            return Task.from_dict(json.loads(task_file.read_text()))
        except OSError as exc:
            _fail(f"cannot read {task_file}: {exc}")
        except json.JSONDecodeError as exc:
            _fail(f"{task_file} is not valid JSON: {exc}")
    return canonical_task(str(task))


@app.command()
def tasks(json_name: Annotated[str | None, typer.Option("--json", help="print this task's JSON")] = None) -> None:
    """List the canonical tasks, or print one as JSON (a valid --task-file)."""
    if json_name is not None:
        typer.echo(json.dumps(canonical_task(json_name).to_dict(), indent=2))
        return
    for name in canonical_task_names():
        typer.echo(name)
    typer.echo("")
    for name in canonical_task_names():
        typer.echo(f"{name:16s} {canonical_task(name).description}")


@app.command()
def robot(as_json: Annotated[bool, typer.Option("--json", help="print the robot model as JSON")] = False) -> None:
    """Show the default robot model (COMAN-like)."""
    r = coman()
    if as_json:
        typer.echo(json.dumps(r.to_dict(), indent=2))
        return
    typer.echo(f"{r.name}: {r.total_mass:.1f} kg, height {r.height:.2f} m")
    for n, limb in r.limbs.items():
        typer.echo(f"  {n}: {limb.upper.length:.3f} m + {limb.lower.length:.3f} m, {limb.mass:.1f} kg, "
                   f"torque limit {limb.torque_limit:.0f} N·m")


@app.command()
def solve(
    task: Annotated[str | None, typer.Option(help="canonical task name (see `mol-env tasks`)")] = None,
    task_file: Annotated[Path | None, typer.Option(help="task JSON file")] = None,
    variant: Annotated[str, typer.Option(help="I, II or III")] = "III",
    seed: Annotated[int, typer.Option(min=0, help="seed of the random start")] = 0,
    friction: Annotated[str, typer.Option(help="inscribed (physical) or paper (eq. 14)")] = "inscribed",
    json_out: Annotated[Path | None, typer.Option("--json", help="write the solution JSON here")] = None,
    plot: Annotated[Path | None, typer.Option(help="write a PNG of the posture here")] = None,
    q_tau: QTau = 1.0,
    q_f: QF = 0.0,
    q_lin: QLin = 1.0,
    beta: Beta = 0.01,
) -> None:
    """Solve one task from a random start."""
    t = _load_task(task, task_file)
    problem = PostureProblem(coman(), t, variant=variant, friction=friction,  # type: ignore[arg-type]
                             weights=_weights(q_tau, q_f, q_lin, beta))
    sol = problem.solve(seed=seed)
    if json_out is not None:
        sol.to_json(json_out)
    if plot is not None:
        from eval.plot import plot_posture

        plot_posture(sol, plot)
    typer.echo(f"{t.name}: {sol.status}, objective {sol.objective:.6f}, {sol.iterations} iterations, "
               f"{sol.solve_time_s * 1e3:.1f} ms, max residual {sol.max_residual:.1e}")
    if not sol.success:
        _fail(f"solver failed on {t.name}: {sol.status}", code=1)


@app.command()
def plot(files: Annotated[list[Path], typer.Argument(help="solution JSON file(s), then the PNG to write")]) -> None:
    """Draw solution files as 3D stick figures: one file gives one figure, several give a grid."""
    from eval.plot import plot_posture, plot_postures

    if len(files) < 2:
        _fail("usage: mol-env plot SOLUTION.json [MORE.json ...] OUT.png")
    *inputs, out = files
    if out.suffix.lower() == ".json":
        _fail(f"the last argument is the image to write, got {out}")
    sols = [Solution.from_json(f) for f in inputs]
    if len(sols) == 1:
        plot_posture(sols[0], out)
    else:
        plot_postures({f"{f.stem}: {s.task}": s for f, s in zip(inputs, sols, strict=True)}, out)
    typer.echo(f"wrote {out}")


@app.command()
def demo(out: Annotated[Path, typer.Option(help="output folder")] = Path("out"),
         variant: Annotated[str, typer.Option(help="I, II or III")] = "III",
         seed: Annotated[int, typer.Option(min=0)] = 0,
         verify: Annotated[bool, typer.Option(help="also run the PyBullet hold test")] = True) -> None:
    """Solve the six canonical tasks and check them in PyBullet.

    Writes OUT/postures.png, OUT/solutions/<task>.json and (with --verify) OUT/verify.json.
    """
    from eval.plot import plot_postures

    sols = {}
    r = coman()
    for name in canonical_task_names():
        sol = PostureProblem(r, canonical_task(name), variant=variant).solve(seed=seed)  # type: ignore[arg-type]
        sol.to_json(out / "solutions" / f"{name}.json")
        sols[name] = sol
        typer.echo(f"{name:16s} {sol.status:24s} objective {sol.objective:9.5f} {sol.iterations:4d} it "
                   f"{sol.solve_time_s * 1e3:7.1f} ms")
    path = plot_postures(sols, out / "postures.png")
    typer.echo(f"wrote {path}")
    failed = [n for n, s in sols.items() if not s.success]
    if failed:
        _fail(f"solver failed on {failed}", code=1)
    if verify:
        from eval.verify import format_report_table, verify_solution

        reports = {n: verify_solution(s, r) for n, s in sols.items()}
        typer.echo(format_report_table(reports))
        write_text_atomic(out / "verify.json", json.dumps({n: rep.to_dict() for n, rep in reports.items()}, indent=2))
        typer.echo(f"wrote {out / 'verify.json'}")
        if not all(rep.passed for rep in reports.values()):
            _fail("some postures do not hold: " + ", ".join(n for n, rep in reports.items() if not rep.passed), 1)


@app.command()
def verify(
    task: Annotated[str | None, typer.Option(help="canonical task to solve and verify, or 'all'")] = None,
    solution: Annotated[Path | None, typer.Option(help="solution JSON to verify")] = None,
    variant: Annotated[str, typer.Option(help="variant used with --task")] = "III",
    seed: Annotated[int, typer.Option(min=0, help="seed of the random start with --task")] = 0,
    duration: Annotated[float, typer.Option(help="simulated time [s]")] = 2.0,
    friction_scale: Annotated[float, typer.Option(help="scale the scene's friction (1 = the task's μ)")] = 1.0,
    no_feedforward: Annotated[bool, typer.Option("--no-feedforward", help="PD only (a negative control)")] = False,
    json_out: Annotated[Path | None, typer.Option("--json", help="write the report JSON here")] = None,
    image: Annotated[Path | None, typer.Option(help="offscreen render (PNG) of the final state")] = None,
    gui: Annotated[bool, typer.Option(help="open PyBullet's GUI (needs a display)")] = False,
) -> None:
    """Check in PyBullet that a posture holds statically; exit 0 only when every criterion passes."""
    import os

    from eval.verify import format_report_table, verify_solution

    if (task is None) == (solution is None):
        _fail("give exactly one of --task NAME|all or --solution FILE")
    if gui and not os.environ.get("DISPLAY"):
        _fail("--gui needs a display (DISPLAY is not set); use --image for an offscreen render")
    if not all(math.isfinite(x) and x > 0 for x in (duration, friction_scale)):
        _fail("--duration and --friction-scale must be finite and positive")
    if solution is not None:
        sols = {"solution": Solution.from_json(solution)}
    else:
        names = canonical_task_names() if task == "all" else [str(task)]
        sols = {}
        for name in names:
            sol = PostureProblem(coman(), canonical_task(name), variant=variant).solve(seed=seed)  # type: ignore[arg-type]
            if not sol.success:
                _fail(f"solver failed on {name}: {sol.status}", code=1)
            sols[name] = sol
    reports = {}
    for name, sol in sols.items():
        img = image
        if image is not None and len(sols) > 1:
            img = image.with_name(f"{image.stem}_{name}{image.suffix or '.png'}")
        reports[sol.task if name == "solution" else name] = verify_solution(
            sol, duration_s=duration, feedforward=not no_feedforward, friction_scale=friction_scale,
            image=img, gui=gui)
    typer.echo(format_report_table(reports))
    if json_out is not None:
        payload = ({k: r.to_dict() for k, r in reports.items()} if len(reports) > 1
                   else next(iter(reports.values())).to_dict())
        write_text_atomic(json_out, json.dumps(payload, indent=2))
    failed = {k: r.failed for k, r in reports.items() if not r.passed}
    if failed:
        _fail("posture does not hold: " + "; ".join(f"{k}: {', '.join(v)}" for k, v in failed.items()), code=1)


@bench_app.command("solve")
def bench_solve(
    variant: Annotated[str, typer.Option(help="I, II or III")] = "II",
    trials: Annotated[int, typer.Option(min=1, help="random starts per task")] = 50,
    task: Annotated[list[str] | None, typer.Option(help="tasks (default: all six)")] = None,
    friction: Annotated[str, typer.Option(help="inscribed or paper")] = "inscribed",
    json_out: Annotated[Path | None, typer.Option("--json", help="write results JSON here")] = None,
    q_tau: QTau = 1.0,
    q_f: QF = 0.0,
    q_lin: QLin = 1.0,
    beta: Beta = 0.01,
) -> None:
    """Per task: median/p90 solve time, median iterations, success rate, share reaching the best optimum."""
    from eval.bench import bench_task, format_bench_table, machine_info

    names = task or canonical_task_names()
    weights = _weights(q_tau, q_f, q_lin, beta)
    rows = [bench_task(coman(), canonical_task(n), variant, trials, friction=friction,  # type: ignore[arg-type]
                       weights=weights).summary() for n in names]
    allt = np.array([r["median_ms"] for r in rows])
    typer.echo(format_bench_table(rows))
    typer.echo(f"median over tasks of the per-task medians: {np.median(allt):.1f} ms")
    if json_out is not None:
        write_text_atomic(json_out, json.dumps({"schema": "mol_env.bench_solve/1", "variant": variant,
                                                "trials": trials, "friction": friction,
                                                "weights": weights.to_dict(),
                                                "machine": machine_info(), "tasks": rows}, indent=2))


@bench_app.command("warm")
def bench_warm_cmd(
    variant: Annotated[str, typer.Option(help="I, II or III")] = "II",
    trials: Annotated[int, typer.Option(min=1, help="random-start optima per task, each re-solved")] = 50,
    task: Annotated[list[str] | None, typer.Option(help="tasks (default: all six)")] = None,
    friction: Annotated[str, typer.Option(help="inscribed or paper")] = "inscribed",
    json_out: Annotated[Path | None, typer.Option("--json", help="write results JSON here")] = None,
) -> None:
    """Warm starts: re-solve the same task, and neighbours with one target moved 2 cm and 5 cm, from
    random-start optima, with IPOPT's multipliers and from the primal point only."""
    from eval.bench import WARM_SCENARIOS, bench_warm, format_warm_table, machine_info

    names = task or canonical_task_names()
    rows = [row for n in names for row in bench_warm(coman(), canonical_task(n), variant, trials,  # type: ignore[arg-type]
                                                      friction=friction).summary()]
    typer.echo(format_warm_table(rows))
    for scenario in WARM_SCENARIOS:
        for init in ("multipliers", "primal"):
            med = np.median([r["median_iterations"] for r in rows if r["scenario"] == scenario and r["init"] == init])
            typer.echo(f"{scenario:>6s} {init:>11s}: median over tasks of the median iterations {med:.1f}")
    if json_out is not None:
        write_text_atomic(json_out, json.dumps({"schema": "mol_env.bench_warm/1", "variant": variant,
                                                "trials": trials, "friction": friction, "scenarios": WARM_SCENARIOS,
                                                "machine": machine_info(), "rows": rows}, indent=2))


def main() -> None:
    try:
        app()
    except MolEnvError as exc:
        typer.echo(f"error: {exc}", err=True)
        sys.exit(2)
    except OSError as exc:  # an output path that cannot be written, a folder given as a file, …
        typer.echo(f"error: {exc.strerror or exc}: {exc.filename or ''}".rstrip(": "), err=True)
        sys.exit(2)


if __name__ == "__main__":
    main()
