"""`mol-env tasks` and `mol-env robot`: the canonical tasks and the robot model."""

from __future__ import annotations

import json
from typing import Annotated

import typer

from eval.cli.app import app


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
