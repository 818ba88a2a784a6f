"""`mol-env study ...`: the paper's studies (logic in `eval.study`)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from eval.cli.app import app
from eval.cli.common import check_output, fail
from solvers.atomic import write_text_atomic

study_app = typer.Typer(no_args_is_help=True, help="The paper's studies: convergence (Fig. 5), sizes (Table I).")
app.add_typer(study_app, name="study")


@study_app.command("convergence")
def convergence(
    trials: Annotated[int, typer.Option(min=1, help="random starts per task, model and variant")] = 1000,
    task: Annotated[list[str] | None, typer.Option(help="tasks (default: all six)")] = None,
    model: Annotated[list[str] | None, typer.Option(help="vector and/or joint (default: both)")] = None,
    variant: Annotated[list[str] | None, typer.Option(help="I, II, III (default: II and III)")] = None,
    workers: Annotated[int | None, typer.Option(min=1, help="worker processes (default: all cores)")] = None,
    backend: Annotated[str, typer.Option(help="process, serial or ray")] = "process",
    out: Annotated[Path | None, typer.Option(help="folder for resumable per-chunk results")] = None,
    json_out: Annotated[Path | None, typer.Option("--json", help="write the summary JSON here")] = None,
) -> None:
    """Random starts per task × model × variant: success, best-objective rate, uniqueness, time, iterations."""
    from solvers import canonical_task, canonical_task_names

    check_output(json_out, "--json")
    names = task or canonical_task_names()
    for n in names:
        canonical_task(n)
    models = model or ["vector", "joint"]
    variants = variant or ["II", "III"]
    if bad := [m for m in models if m not in ("vector", "joint")]:
        fail(f"--model must be vector or joint, got {bad}")
    if bad := [v for v in variants if v not in ("I", "II", "III")]:
        fail(f"--variant must be I, II or III, got {bad}")
    if backend not in ("process", "serial", "ray"):
        fail(f"--backend must be process, serial or ray, got {backend!r}")
    from eval.study.convergence import format_convergence, run_convergence

    summary = run_convergence(
        names, models=models, variants=variants, trials=trials, workers=workers, backend=backend, out_dir=out
    )
    typer.echo(format_convergence(summary))
    if json_out is not None:
        write_text_atomic(json_out, json.dumps(summary, indent=2))


@study_app.command("sizes")
def sizes(json_out: Annotated[Path | None, typer.Option("--json", help="write the table JSON here")] = None) -> None:
    """N and M per model and variant, with and without torques, next to the paper's Table I."""
    check_output(json_out, "--json")
    from eval.study.sizes import format_table_i, table_i

    rows = table_i()
    typer.echo(format_table_i(rows))
    if json_out is not None:
        write_text_atomic(json_out, json.dumps({"schema": "mol_env.study_sizes/1", "rows": rows}, indent=2))
