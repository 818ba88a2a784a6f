"""`mol-env bench ...`: solve, warm-start, verifier, env and task-family benchmarks (logic in `eval.bench*`)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from eval.cli.app import bench_app
from eval.cli.common import QF, Beta, QLin, QTau, check_output, fail, objective_weights, pct
from solvers.atomic import write_text_atomic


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
    robot: Annotated[
        list[str] | None,
        typer.Option(help="robots (repeat, or a,b): coman, a catalog name or a URDF path; several run interleaved"),
    ] = None,
) -> None:
    """Per task: median/p90 solve time, median iterations, success rate, share reaching the best optimum.

    With several robots (--robot coman,g1,talos), each task is placed in each robot's dimensions and the random
    starts run interleaved robot by robot; a table of ratios to the first robot follows (time, iterations, time
    per iteration)."""
    import numpy as np

    from solvers import canonical_task, canonical_task_names, coman

    check_output(json_out, "--json")
    names = task or canonical_task_names()
    for n in names:
        canonical_task(n)  # an unknown name fails here, not after the first tasks' trials
    weights = objective_weights(q_tau, q_f, q_lin, beta)
    robots = [r.strip() for item in robot or ["coman"] for r in item.split(",") if r.strip()]
    if len(set(robots)) != len(robots) or not robots:
        fail(f"--robot: give each robot once, got {robots}")
    from eval.bench.solve import bench_task, format_bench_table, machine_info

    if robots != ["coman"]:
        _bench_robots(robots, names, variant, trials, friction, weights, json_out)
        return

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


def _bench_robots(
    robots: list[str],
    names: list[str],
    variant: str,
    trials: int,
    friction: str,
    weights: object,
    json_out: Path | None,
) -> None:
    """`bench solve --robot A,B,...`: the robots interleaved (eval.bench.robots), with the ratios to the first."""
    import numpy as np

    from eval.bench.robots import bench_robots, format_ratios
    from eval.bench.solve import format_bench_table, machine_info
    from solvers.robots import load_robot

    models = [load_robot(r) for r in robots]  # an unknown robot: exit 2 before any solve
    result = bench_robots(models, names, variant, trials, weights=weights, friction=friction)  # type: ignore[arg-type]
    rows = result.rows()
    for m in models:
        mine = [r for r in rows if r["robot"] == m.name]
        typer.echo(f"robot {m.name}")
        typer.echo(format_bench_table(mine))
        typer.echo(f"median over tasks of the per-task medians: {np.median([r['median_ms'] for r in mine]):.1f} ms")
    ratios = result.ratios()
    typer.echo(format_ratios(ratios, models[0].name))
    if json_out is not None:
        doc = {
            "schema": "mol_env.bench_solve_robots/1",
            "robots": robots,
            "variant": variant,
            "trials": trials,
            "friction": friction,
            "weights": weights.to_dict(),  # type: ignore[attr-defined]
            "machine": machine_info(),
            "tasks": rows,
            "ratios": ratios,
        }
        write_text_atomic(json_out, json.dumps(doc, indent=2))


@bench_app.command("verify")
def bench_verify(
    task: Annotated[list[str] | None, typer.Option(help="tasks (default: all six)")] = None,
    variant: Annotated[str, typer.Option(help="I, II or III")] = "III",
    seed: Annotated[int, typer.Option(min=0, help="seed of the random start")] = 0,
    json_out: Annotated[Path | None, typer.Option("--json", help="write results JSON here")] = None,
) -> None:
    """The hold test's detection threshold: the smallest |scale − 1| of the joint torques that fails."""
    from solvers import PostureProblem, canonical_task, canonical_task_names, coman

    check_output(json_out, "--json")
    names = task or canonical_task_names()
    for n in names:
        canonical_task(n)  # an unknown name fails here, not after the first tasks' scans
    from eval.verify.sensitivity import UnscaledSolutionFails, detection_threshold

    rows = []
    typer.echo(f"{'task':16s} {'×(1-δ) fails at':>16s} {'×(1+δ) fails at':>16s}  first failed criteria")
    for name in names:
        sol = PostureProblem(coman(), canonical_task(name), variant=variant).solve(seed=seed)  # type: ignore[arg-type]
        if not sol.success:
            fail(f"solver failed on {name}: {sol.status}", code=1)
        try:
            res = detection_threshold(sol)
        except UnscaledSolutionFails as exc:  # a verifier failure (exit 1), not bad input
            fail(str(exc), code=1)
        rows.append(res.to_dict())

        def first(scale: float | None, trials: list = res.trials) -> str:
            return ",".join(next((t["failed"] for t in trials if t["scale"] == scale), [])) or "-"

        lo = None if res.under is None else 1 - res.under
        hi = None if res.over is None else 1 + res.over
        typer.echo(f"{name:16s} {pct(res.under):>16s} {pct(res.over):>16s}  {first(lo)} / {first(hi)}")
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

    check_output(json_out, "--json")
    names = task or canonical_task_names()
    for n in names:
        canonical_task(n)  # an unknown name fails here, before any solve
    from eval.bench.solve import WARM_SCENARIOS, bench_warm, format_warm_table, machine_info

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


@bench_app.command("wall")
def bench_wall_command(
    n_tasks: Annotated[int, typer.Option(min=1, help="fresh tasks per family and range setting")] = 20,
    ranges: Annotated[list[str] | None, typer.Option(help="range settings (default: default and held_out)")] = None,
    seed: Annotated[int, typer.Option(min=0)] = 11,
    batch: Annotated[int, typer.Option(min=0, help="tasks per family for solve_batch vs single calls (0: skip)")] = 0,
    linear_solvers: Annotated[
        str, typer.Option(help="warm linear solvers, comma-separated, interleaved task by task: auto, ldl, mumps")
    ] = "auto",
    json_out: Annotated[Path | None, typer.Option("--json", help="write records and summary JSON here")] = None,
) -> None:
    """The wall time of the public solve call per start (random, learned, knn, a 2 cm neighbour warm-started
    from the learned solution, and the floor: the optimum from itself), with IPOPT's own time beside it; per
    warm linear solver (`--linear-solvers mumps,ldl`: the two in one process)."""
    from solvers.tasks.sampling import RANGE_SETTINGS

    check_output(json_out, "--json")
    chosen = ranges or ["default", "held_out"]
    bad = [r for r in chosen if r not in RANGE_SETTINGS]
    if bad:
        fail(f"unknown --ranges {bad[0]!r}; choose among {list(RANGE_SETTINGS)}")
    from solvers.linear.ldl import LINEAR_SOLVERS

    solvers = [s.strip() for s in linear_solvers.split(",") if s.strip()]
    if not solvers or any(s not in LINEAR_SOLVERS for s in solvers) or len(set(solvers)) < len(solvers):
        fail(f"--linear-solvers {linear_solvers!r}: distinct names among {list(LINEAR_SOLVERS)}, comma-separated")
    from eval.bench.solve import machine_info
    from eval.bench.wall import bench_wall, format_wall_table

    out = bench_wall(n_tasks=n_tasks, ranges=chosen, seed=seed, linear_solvers=solvers)
    typer.echo(format_wall_table(out["summary"]))
    if batch:
        from eval.bench.wall import bench_batch

        out["batch"] = bench_batch(n_tasks=batch)
        for r in out["batch"]:
            typer.echo(
                f"{r['family']:16s} solve_batch {r['batch_ms_per_task']:6.2f} ms/task (predict "
                f"{r['batch_predict_ms']:.2f}), single calls {r['single_ms_per_task']:6.2f} ms/task (predict "
                f"{r['single_predict_ms']:.2f}); same iterations {r['same_iterations']:.0%}"
            )
    if json_out is not None:
        write_text_atomic(json_out, json.dumps({**out, "machine": machine_info()}, indent=2, allow_nan=False))


@bench_app.command("env")
def bench_env(
    steps: Annotated[int, typer.Option(min=1, help="steps per measurement (WarmStart-v0: a tenth)")] = 2000,
    family: Annotated[str, typer.Option(help="task family, or all")] = "quadruped_sym",
    action: Annotated[str, typer.Option(help="WarmStart-v0's action: posture, residual or full")] = "posture",
    only_warm_start: Annotated[bool, typer.Option(help="skip Posture-v0")] = False,
    json_out: Annotated[Path | None, typer.Option("--json", help="write results JSON here")] = None,
) -> None:
    """Steps per second of both envs, one env and an async vector env of 2 spawned workers."""
    from solvers.tasks.sampling import family_names

    check_output(json_out, "--json")
    if family not in (*family_names(), "all"):
        fail(f"unknown family {family!r}; choose one of {family_names()} or all")
    if action not in ("posture", "residual", "full"):
        fail(f"--action must be posture, residual or full, got {action!r}")
    from eval.bench.env import env_steps_per_second
    from mol_env import POSTURE_ID, WARM_START_ID

    rows = []
    runs = [(WARM_START_ID, max(2, steps // 10), {"action": action})]
    if not only_warm_start and family != "all":
        runs.insert(0, (POSTURE_ID, steps, {}))
    for env_id, n, kwargs in runs:
        for workers in (1, 2):
            r = env_steps_per_second(env_id, steps=n, workers=workers, family=family, env_kwargs=kwargs)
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
    check_output(json_out, "--json")
    if variant not in ("I", "II", "III"):
        fail(f"--variant must be I, II or III, got {variant!r}")
    from eval.bench.env import family_solve_rates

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
