"""`mol-env study ...`: the paper's studies (logic in `eval.study`)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from eval.cli.app import app
from eval.cli.common import check_output, fail
from solvers.atomic import write_text_atomic

study_app = typer.Typer(
    no_args_is_help=True,
    help="The paper's studies: convergence (Fig. 5), perturbation (Fig. 6), objective (Fig. 7), sizes (Table I), "
    "the PyBullet hold test of the best optima, and the report.",
)
Workers = Annotated[int | None, typer.Option(min=1, help="worker processes (default: all cores)")]
Backend = Annotated[str, typer.Option(help="process, serial or ray")]
Out = Annotated[Path | None, typer.Option(help="folder for resumable per-chunk results")]
JsonOut = Annotated[Path | None, typer.Option("--json", help="write the summary JSON here")]


def _checked(
    tasks: list[str] | None, variants: list[str] | None, backend: str, default_variants: tuple[str, ...] = ("II", "III")
) -> tuple[list[str], list[str]]:
    """The task names (default: all six) and variants, checked; exit 2 on a bad one."""
    from solvers import canonical_task, canonical_task_names

    names = tasks or canonical_task_names()
    for n in names:
        canonical_task(n)
    chosen = variants or list(default_variants)
    if bad := [v for v in chosen if v not in ("I", "II", "III")]:
        fail(f"--variant must be I, II or III, got {bad}")
    if backend not in ("process", "serial", "ray"):
        fail(f"--backend must be process, serial or ray, got {backend!r}")
    return names, chosen


def _models(model: list[str] | None) -> list[str]:
    models = model or ["vector", "joint"]
    if bad := [m for m in models if m not in ("vector", "joint")]:
        fail(f"--model must be vector or joint, got {bad}")
    return models


app.add_typer(study_app, name="study")


def _emit(table: str, summary: object, json_out: Path | None) -> None:
    """Print a study's table and write its summary JSON (atomically) when asked."""
    typer.echo(table)
    if json_out is not None:
        write_text_atomic(json_out, json.dumps(summary, indent=2))


@study_app.command("convergence")
def convergence(
    trials: Annotated[int, typer.Option(min=1, help="random starts per task, model and variant")] = 1000,
    task: Annotated[list[str] | None, typer.Option(help="tasks (default: all six)")] = None,
    model: Annotated[list[str] | None, typer.Option(help="vector and/or joint (default: both)")] = None,
    variant: Annotated[list[str] | None, typer.Option(help="I, II, III (default: II and III)")] = None,
    workers: Workers = None,
    backend: Backend = "process",
    out: Out = None,
    json_out: JsonOut = None,
    from_chunks: Annotated[
        Path | None, typer.Option(help="summarise a finished run's --out folder instead of solving")
    ] = None,
) -> None:
    """Random starts per task × model × variant: success, best-objective rate, uniqueness, time, iterations."""
    check_output(json_out, "--json")
    from eval.study.convergence import format_convergence, run_convergence, summary_from_chunks

    if from_chunks is not None:
        summary = summary_from_chunks(from_chunks)
    else:
        names, variants = _checked(task, variant, backend)
        models = _models(model)
        summary = run_convergence(
            names, models=models, variants=variants, trials=trials, workers=workers, backend=backend, out_dir=out
        )
    _emit(format_convergence(summary), summary, json_out)


@study_app.command("perturbation")
def perturbation(
    trials: Annotated[int, typer.Option(min=1, help="perturbed starts per task, model and variant")] = 1000,
    task: Annotated[list[str] | None, typer.Option(help="tasks (default: all six)")] = None,
    model: Annotated[list[str] | None, typer.Option(help="vector and/or joint (default: both)")] = None,
    variant: Annotated[list[str] | None, typer.Option(help="I, II, III (default: II and III)")] = None,
    nominal_seed: Annotated[int, typer.Option(min=0, help="the nominal start: the random start of this seed")] = 0,
    scale: Annotated[float, typer.Option(min=0.0, max=1.0, help="perturbation size (0.1: the paper's 10 %)")] = 0.1,
    workers: Workers = None,
    backend: Backend = "process",
    out: Out = None,
    json_out: JsonOut = None,
) -> None:
    """One nominal start perturbed randomly by 10 % (Fig. 6): the convergence study's summary per task × model."""
    check_output(json_out, "--json")
    names, variants = _checked(task, variant, backend)
    models = _models(model)
    from eval.study.convergence import format_convergence
    from eval.study.perturbation import run_perturbation

    summary = run_perturbation(
        names,
        models=models,
        variants=variants,
        trials=trials,
        nominal_seed=nominal_seed,
        scale=scale,
        workers=workers,
        backend=backend,
        out_dir=out,
    )
    _emit(format_convergence(summary), summary, json_out)


@study_app.command("objective")
def objective(
    trials: Annotated[int, typer.Option(min=1, help="random starts per task, configuration and variant")] = 1000,
    task: Annotated[list[str] | None, typer.Option(help="tasks (default: all six)")] = None,
    config: Annotated[list[str] | None, typer.Option(help="configurations among A-F (default: all)")] = None,
    variant: Annotated[list[str] | None, typer.Option(help="I, II, III (default: II and III)")] = None,
    workers: Workers = None,
    backend: Backend = "process",
    out: Out = None,
    json_out: JsonOut = None,
) -> None:
    """The vector model under the objective configurations A-F (Fig. 7): success, uniqueness, time."""
    check_output(json_out, "--json")
    names, variants = _checked(task, variant, backend)
    from eval.study.objective import CONFIGS, format_objective, run_objective

    configs = config or list(CONFIGS)
    if bad := [c for c in configs if c not in CONFIGS]:
        fail(f"--config must be among {', '.join(CONFIGS)}, got {bad}")
    summary = run_objective(
        names, configs=configs, variants=variants, trials=trials, workers=workers, backend=backend, out_dir=out
    )
    _emit(format_objective(summary), summary, json_out)


@study_app.command("hold")
def hold(
    convergence: Annotated[Path, typer.Option(help="a convergence summary JSON (mol-env study convergence --json)")],
    variant: Annotated[str, typer.Option(help="the variant whose optima are tested")] = "III",
    workers: Workers = None,
    backend: Backend = "process",
    json_out: JsonOut = None,
) -> None:
    """The PyBullet hold test of the best optimum per task and model of a convergence study."""
    check_output(json_out, "--json")
    from eval.study.hold import format_hold, hold_study
    from solvers.errors import StudyInputError
    from solvers.jsonio import read_json

    summary = read_json(convergence, "convergence summary", StudyInputError)
    result = hold_study(summary, variant, workers=workers, backend=backend)
    _emit(format_hold(result), result, json_out)


@study_app.command("report")
def report(
    results: Annotated[
        Path, typer.Option(help="folder of the study JSONs (convergence, perturbation, objective, sizes)")
    ],
    out: Annotated[Path, typer.Option(help="folder for report.md, hold.json and the figures")] = Path("report"),
    workers: Workers = None,
    backend: Backend = "process",
) -> None:
    """A Markdown report from saved study results: the paper vs here per claim, tables, figures, PyBullet."""
    from eval.study.report import build_report

    paths = build_report(results, out, workers=workers, backend=backend)
    typer.echo("\n".join(f"{name}: {path}" for name, path in paths.items()))


@study_app.command("sizes")
def sizes(json_out: Annotated[Path | None, typer.Option("--json", help="write the table JSON here")] = None) -> None:
    """N and M per model and variant, with and without torques, next to the paper's Table I."""
    check_output(json_out, "--json")
    from eval.study.sizes import format_table_i, sizes_summary

    summary = sizes_summary()
    _emit(format_table_i(summary["rows"]), summary, json_out)
