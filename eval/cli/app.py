"""The Typer applications of `mol-env`: the top level and the `bench` group (commands register on import)."""

from __future__ import annotations

import typer

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="Molecule-inspired multi-contact posture planning for humanoids.",
)
bench_app = typer.Typer(no_args_is_help=True, help="Benchmarks from random starts.")
app.add_typer(bench_app, name="bench")
