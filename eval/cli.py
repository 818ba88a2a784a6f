"""`mol-env`: one command line for the whole project.

Exit codes: 0 success, 1 the solver (or verifier) reports failure, 2 bad input (one line on stderr,
`error: ...`). Every input is checked before the work starts: task and solution files (strict, see
`solvers.tasks` and `solvers.solution`) and every output path (`solvers.atomic.check_output_path`).

The heavy modules (casadi, scipy, matplotlib, pybullet) are imported inside the commands that need them, so
that `mol-env --help` stays fast.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from solvers.atomic import check_output_path, write_text_atomic
from solvers.errors import MolEnvError

if TYPE_CHECKING:
    from solvers import ObjectiveWeights, Task

PLOT_FORMATS = (".png", ".pdf", ".svg")  # `plot OUT` and `solve --plot`: the extension picks the format
MAX_DURATION_S = 60.0  # verify --duration: a longer hold test is a typo (1e6 s would run for hours)

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="Molecule-inspired multi-contact posture planning for humanoids.",
)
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
    from solvers import ObjectiveWeights

    if not all(math.isfinite(w) and w >= 0 for w in (q_tau, q_f, q_lin, beta)):
        _fail("objective weights must be finite and >= 0")
    return ObjectiveWeights(torque=q_tau, force=q_f, linear=q_lin, beta=beta)


def _load_task(task: str | None, task_file: Path | None) -> Task:
    from solvers import InvalidTaskError, Task, canonical_task
    from solvers.jsonio import read_json

    if (task is None) == (task_file is None):
        _fail("give exactly one of --task NAME or --task-file FILE")
    if task_file is not None:
        return Task.from_dict(read_json(task_file, "task file", InvalidTaskError))
    return canonical_task(str(task))


def _output(path: Path | None, what: str, formats: Sequence[str] | None = None) -> None:
    """Refuse, before any work, an output path that cannot be written or (for images) has another extension."""
    if path is None:
        return
    if formats is not None and path.suffix.lower() not in formats:
        alternatives = formats[0] if len(formats) == 1 else f"{', '.join(formats[:-1])} or {formats[-1]}"
        _fail(
            f"{what} {path}: the file name must end in {alternatives}"
            + (" (the extension picks the format)" if len(formats) > 1 else "")
        )
    check_output_path(path, what, example="out" + (formats[0] if formats else ".json"))


@app.command()
def tasks(json_name: Annotated[str | None, typer.Option("--json", help="print this task's JSON")] = None) -> None:
    """List the canonical tasks, or print one as JSON (a valid --task-file)."""
    from solvers import canonical_task, canonical_task_names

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
    from solvers import coman

    r = coman()
    if as_json:
        typer.echo(json.dumps(r.to_dict(), indent=2))
        return
    typer.echo(f"{r.name}: {r.total_mass:.1f} kg, height {r.height:.2f} m")
    for n, limb in r.limbs.items():
        typer.echo(
            f"  {n}: {limb.upper.length:.3f} m + {limb.lower.length:.3f} m, {limb.mass:.1f} kg, "
            f"torque limit {limb.torque_limit:.0f} N·m"
        )


@app.command()
def solve(
    task: Annotated[str | None, typer.Option(help="canonical task name (see `mol-env tasks`)")] = None,
    task_file: Annotated[Path | None, typer.Option(help="task JSON file")] = None,
    variant: Annotated[str, typer.Option(help="I, II or III")] = "III",
    seed: Annotated[int, typer.Option(min=0, help="seed of the random start")] = 0,
    friction: Annotated[str, typer.Option(help="inscribed (physical) or paper (eq. 14)")] = "inscribed",
    json_out: Annotated[Path | None, typer.Option("--json", help="write the solution JSON here")] = None,
    plot: Annotated[Path | None, typer.Option(help="write a figure of the posture here (.png, .pdf or .svg)")] = None,
    q_tau: QTau = 1.0,
    q_f: QF = 0.0,
    q_lin: QLin = 1.0,
    beta: Beta = 0.01,
) -> None:
    """Solve one task from a random start."""
    from solvers import PostureProblem, coman

    _output(json_out, "--json")
    _output(plot, "--plot", PLOT_FORMATS)
    t = _load_task(task, task_file)
    problem = PostureProblem(
        coman(),
        t,
        variant=variant,
        friction=friction,  # type: ignore[arg-type]
        weights=_weights(q_tau, q_f, q_lin, beta),
    )
    sol = problem.solve(seed=seed)
    if json_out is not None:
        sol.to_json(json_out)
    if plot is not None:
        from eval.plot import plot_posture

        plot_posture(sol, plot)
    typer.echo(
        f"{t.name}: {sol.status}, objective {sol.objective:.6f}, {sol.iterations} iterations, "
        f"{sol.solve_time_s * 1e3:.1f} ms, max residual {sol.max_residual:.1e}"
    )
    if not sol.success:
        _fail(f"solver failed on {t.name}: {sol.status}", code=1)


@app.command()
def plot(
    files: Annotated[
        list[Path], typer.Argument(help="solution JSON file(s), then the figure to write (.png, .pdf or .svg)")
    ],
) -> None:
    """Draw solution files as 3D stick figures: one file gives one figure, several give a grid."""
    from solvers import Solution

    if len(files) < 2:
        _fail("usage: mol-env plot SOLUTION.json [MORE.json ...] OUT.png")
    *inputs, out = files
    if out.suffix.lower() == ".json":
        _fail(f"the last argument is the image to write, got {out}")
    _output(out, "the figure", PLOT_FORMATS)
    sols = [Solution.from_json(f) for f in inputs]
    from eval.plot import plot_posture, plot_postures

    if len(sols) == 1:
        plot_posture(sols[0], out)
    else:
        plot_postures({f"{f.stem}: {s.task}": s for f, s in zip(inputs, sols, strict=True)}, out)
    typer.echo(f"wrote {out}")


@app.command()
def demo(
    out: Annotated[Path, typer.Option(help="output folder")] = Path("out"),
    variant: Annotated[str, typer.Option(help="I, II or III")] = "III",
    seed: Annotated[int, typer.Option(min=0)] = 0,
    verify: Annotated[bool, typer.Option(help="also run the PyBullet hold test")] = True,
) -> None:
    """Solve the six canonical tasks and check them in PyBullet.

    Writes OUT/postures.png, OUT/solutions/<task>.json and (with --verify) OUT/verify.json.
    """
    from solvers import PostureProblem, canonical_task, canonical_task_names, coman

    if out.exists() and not out.is_dir():
        _fail(f"--out {out} is a file; give a folder (it is created when missing)")
    targets = [out / "solutions" / f"{n}.json" for n in canonical_task_names()] + [out / "postures.png"]
    for path in targets + ([out / "verify.json"] if verify else []):
        if path.is_dir():
            _fail(f"--out {out}: demo writes the file {path}, which is a folder; remove it or choose another --out")
        _output(path, "--out")
    from eval.plot import plot_postures

    sols = {}
    r = coman()
    for name in canonical_task_names():
        sol = PostureProblem(r, canonical_task(name), variant=variant).solve(seed=seed)  # type: ignore[arg-type]
        sol.to_json(out / "solutions" / f"{name}.json")
        sols[name] = sol
        typer.echo(
            f"{name:16s} {sol.status:24s} objective {sol.objective:9.5f} {sol.iterations:4d} it "
            f"{sol.solve_time_s * 1e3:7.1f} ms"
        )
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
    duration: Annotated[float, typer.Option(help="simulated time [s], at most 60")] = 2.0,
    friction_scale: Annotated[float, typer.Option(help="scale the scene's friction (1 = the task's μ)")] = 1.0,
    no_feedforward: Annotated[bool, typer.Option("--no-feedforward", help="PD only (a negative control)")] = False,
    json_out: Annotated[Path | None, typer.Option("--json", help="write the report JSON here")] = None,
    image: Annotated[Path | None, typer.Option(help="offscreen render (.png) of the final state")] = None,
    gui: Annotated[bool, typer.Option(help="open PyBullet's GUI (needs a display)")] = False,
) -> None:
    """Check in PyBullet that a posture holds statically; exit 0 only when every criterion passes."""
    import os

    from solvers import PostureProblem, Solution, canonical_task, canonical_task_names, coman

    if (task is None) == (solution is None):
        _fail("give exactly one of --task NAME|all or --solution FILE")
    if gui and not os.environ.get("DISPLAY"):
        _fail("--gui needs a display (DISPLAY is not set); use --image for an offscreen render")
    if not all(math.isfinite(x) and x > 0 for x in (duration, friction_scale)):
        _fail("--duration and --friction-scale must be finite and positive")
    if duration > MAX_DURATION_S:
        _fail(
            f"--duration {duration:g} s is longer than the {MAX_DURATION_S:g} s this hold test allows; "
            "give a shorter one (the default is 2 s)"
        )
    names = [] if task is None else canonical_task_names() if task == "all" else [canonical_task(task).name]
    _output(json_out, "--json")
    _output(image, "--image", (".png",))
    if image is not None and len(names) > 1:
        for name in names:
            _output(image.with_name(f"{image.stem}_{name}{image.suffix}"), "--image")
    if solution is not None:
        sols = {"solution": Solution.from_json(solution)}
    else:
        sols = {}
        for name in names:
            sol = PostureProblem(coman(), canonical_task(name), variant=variant).solve(seed=seed)  # type: ignore[arg-type]
            if not sol.success:
                _fail(f"solver failed on {name}: {sol.status}", code=1)
            sols[name] = sol
    from eval.verify import format_report_table, verify_solution

    reports = {}
    for name, sol in sols.items():
        img = image
        if image is not None and len(sols) > 1:
            img = image.with_name(f"{image.stem}_{name}{image.suffix}")
        reports[sol.task if name == "solution" else name] = verify_solution(
            sol, duration_s=duration, feedforward=not no_feedforward, friction_scale=friction_scale, image=img, gui=gui
        )
    typer.echo(format_report_table(reports))
    if json_out is not None:
        payload = (
            {k: r.to_dict() for k, r in reports.items()} if len(reports) > 1 else next(iter(reports.values())).to_dict()
        )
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
    import numpy as np

    from solvers import canonical_task, canonical_task_names, coman

    _output(json_out, "--json")
    names = task or canonical_task_names()
    for n in names:
        canonical_task(n)  # an unknown name fails here, not after the first tasks' trials
    weights = _weights(q_tau, q_f, q_lin, beta)
    from eval.bench import bench_task, format_bench_table, machine_info

    rows = [
        bench_task(
            coman(),
            canonical_task(n),
            variant,
            trials,
            friction=friction,  # type: ignore[arg-type]
            weights=weights,
        ).summary()
        for n in names
    ]
    allt = np.array([r["median_ms"] for r in rows])
    typer.echo(format_bench_table(rows))
    typer.echo(f"median over tasks of the per-task medians: {np.median(allt):.1f} ms")
    if json_out is not None:
        write_text_atomic(
            json_out,
            json.dumps(
                {
                    "schema": "mol_env.bench_solve/1",
                    "variant": variant,
                    "trials": trials,
                    "friction": friction,
                    "weights": weights.to_dict(),
                    "machine": machine_info(),
                    "tasks": rows,
                },
                indent=2,
            ),
        )


@bench_app.command("verify")
def bench_verify(
    task: Annotated[list[str] | None, typer.Option(help="tasks (default: all six)")] = None,
    variant: Annotated[str, typer.Option(help="I, II or III")] = "III",
    seed: Annotated[int, typer.Option(min=0, help="seed of the random start")] = 0,
    json_out: Annotated[Path | None, typer.Option("--json", help="write results JSON here")] = None,
) -> None:
    """The hold test's detection threshold: the smallest |scale − 1| of the joint torques that fails."""
    from solvers import PostureProblem, canonical_task, canonical_task_names, coman

    _output(json_out, "--json")
    names = task or canonical_task_names()
    for n in names:
        canonical_task(n)  # an unknown name fails here, not after the first tasks' scans
    from eval.verify.sensitivity import detection_threshold

    rows = []
    typer.echo(f"{'task':16s} {'×(1-δ) fails at':>16s} {'×(1+δ) fails at':>16s}  first failed criteria")
    for name in names:
        sol = PostureProblem(coman(), canonical_task(name), variant=variant).solve(seed=seed)  # type: ignore[arg-type]
        if not sol.success:
            _fail(f"solver failed on {name}: {sol.status}", code=1)
        res = detection_threshold(sol)
        rows.append(res.to_dict())

        def first(scale: float | None, trials: list = res.trials) -> str:
            return ",".join(next((t["failed"] for t in trials if t["scale"] == scale), [])) or "-"

        lo = None if res.under is None else 1 - res.under
        hi = None if res.over is None else 1 + res.over
        typer.echo(f"{name:16s} {_pct(res.under):>16s} {_pct(res.over):>16s}  {first(lo)} / {first(hi)}")
    if json_out is not None:
        write_text_atomic(
            json_out,
            json.dumps({"schema": "mol_env.bench_verify/1", "variant": variant, "seed": seed, "tasks": rows}, indent=2),
        )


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
    import numpy as np

    from solvers import canonical_task, canonical_task_names, coman

    _output(json_out, "--json")
    names = task or canonical_task_names()
    for n in names:
        canonical_task(n)  # an unknown name fails here, before any solve
    from eval.bench import WARM_SCENARIOS, bench_warm, format_warm_table, machine_info

    rows = [
        row
        for n in names
        for row in bench_warm(
            coman(),
            canonical_task(n),
            variant,
            trials,  # type: ignore[arg-type]
            friction=friction,
        ).summary()
    ]
    typer.echo(format_warm_table(rows))
    for scenario in WARM_SCENARIOS:
        for init in ("multipliers", "primal"):
            med = np.median([r["median_iterations"] for r in rows if r["scenario"] == scenario and r["init"] == init])
            typer.echo(f"{scenario:>6s} {init:>11s}: median over tasks of the median iterations {med:.1f}")
    if json_out is not None:
        write_text_atomic(
            json_out,
            json.dumps(
                {
                    "schema": "mol_env.bench_warm/1",
                    "variant": variant,
                    "trials": trials,
                    "friction": friction,
                    "scenarios": WARM_SCENARIOS,
                    "machine": machine_info(),
                    "rows": rows,
                },
                indent=2,
            ),
        )


@bench_app.command("env")
def bench_env(
    steps: Annotated[int, typer.Option(min=1, help="steps per measurement (WarmStart-v0: a tenth)")] = 2000,
    family: Annotated[str, typer.Option(help="task family")] = "quadruped_sym",
    json_out: Annotated[Path | None, typer.Option("--json", help="write results JSON here")] = None,
) -> None:
    """Steps per second of both envs, one env and an async vector env of 2 spawned workers."""
    from solvers.sampling import family_names

    _output(json_out, "--json")
    if family not in family_names():
        _fail(f"unknown family {family!r}; choose one of {family_names()}")
    from eval.bench_env import env_steps_per_second
    from mol_env import POSTURE_ID, WARM_START_ID

    rows = []
    for env_id, n in ((POSTURE_ID, steps), (WARM_START_ID, max(2, steps // 10))):
        for workers in (1, 2):
            r = env_steps_per_second(env_id, steps=n, workers=workers, family=family)
            rows.append(r)
            typer.echo(f"{env_id:22s} workers {workers}: {r['steps_per_second']:9.1f} steps/s ({r['steps']} steps)")
    if json_out is not None:
        write_text_atomic(json_out, json.dumps({"schema": "mol_env.bench_env/1", "rows": rows}, indent=2))


@bench_app.command("families")
def bench_families(
    n_tasks: Annotated[int, typer.Option(min=1, help="sampled tasks per family and range setting")] = 100,
    variant: Annotated[str, typer.Option(help="I, II or III")] = "II",
    seed: Annotated[int, typer.Option(min=0)] = 0,
    json_out: Annotated[Path | None, typer.Option("--json", help="write results JSON here")] = None,
) -> None:
    """The share of sampled family tasks the solver solves from one random start each."""
    _output(json_out, "--json")
    if variant not in ("I", "II", "III"):
        _fail(f"--variant must be I, II or III, got {variant!r}")
    from eval.bench_env import family_solve_rates

    rows = []
    for ranges in ("default", "wide", "held_out"):
        rows += family_solve_rates(n_tasks=n_tasks, ranges=ranges, variant=variant, seed=seed)
    typer.echo(f"{'family':16s} {'ranges':9s} {'solved':>9s} {'iters':>6s}  failures")
    for r in rows:
        typer.echo(
            f"{r['family']:16s} {r['ranges']:9s} {r['solved']:4d}/{r['tasks']:<4d} "
            f"{r['median_iterations']:6.0f}  {r['failures'] or ''}"
        )
    total = sum(r["solved"] for r in rows) / sum(r["tasks"] for r in rows)
    typer.echo(f"solved overall: {total:.1%}")
    if json_out is not None:
        write_text_atomic(
            json_out,
            json.dumps(
                {"schema": "mol_env.bench_families/1", "variant": variant, "seed": seed, "rows": rows}, indent=2
            ),
        )


def _pct(delta: float | None) -> str:
    return "not caught" if delta is None else f"{delta:.0%}"


def _one_line(text: str) -> str:
    return " ".join(text.splitlines()).strip()


def main(argv: Sequence[str] | None = None) -> None:
    """The `mol-env` entry point; `argv` (without the program name) defaults to sys.argv[1:]."""
    try:
        app(args=None if argv is None else list(argv), prog_name="mol-env")
    except MolEnvError as exc:
        typer.echo(f"error: {_one_line(str(exc))}", err=True)
        sys.exit(2)
    except OSError as exc:  # an output path that cannot be written, a folder given as a file, …
        typer.echo(_one_line(f"error: {exc.strerror or exc}: {exc.filename or ''}".rstrip(": ")), err=True)
        sys.exit(2)


if __name__ == "__main__":
    main()
