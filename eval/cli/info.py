"""`mol-env tasks` and `mol-env robot`: the canonical tasks and the robot model."""

from __future__ import annotations

import json
from typing import Annotated, Any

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
def robot(
    as_json: Annotated[bool, typer.Option("--json", help="print the robot model as JSON")] = False,
    name: Annotated[
        str, typer.Option("--robot", help="coman (embedded), a catalog name (g1, talos, ...) or a URDF path")
    ] = "coman",
    urdf: Annotated[str | None, typer.Option("--urdf", help="a URDF file (the same as --robot PATH)")] = None,
    mapping: Annotated[
        str | None, typer.Option("--mapping", help="JSON naming each limb's joints, for robots whose names do not")
    ] = None,
    ankle: Annotated[
        bool | None,
        typer.Option(
            "--ankle/--folded-ankle",
            help="URDF robots: the legs end at the ankles (--ankle, the default) or run to the soles (--folded-ankle)",
        ),
    ] = None,
) -> None:
    """Show a robot model: the embedded COMAN-like default, or one lumped from a URDF with its fidelity table
    (what the lumping loses, per segment) and the file's defects."""
    from solvers.robots import resolve_robot

    spec = urdf if urdf is not None else name
    source = resolve_robot(spec, mapping)
    if source.urdf is None:
        from solvers import coman

        r = coman()
        if as_json:
            typer.echo(json.dumps(r.to_dict(), indent=2))
            return
        _echo_model(r)
        return
    from solvers.robots.urdf import robot_from_urdf

    use_ankle = ankle is None or bool(ankle)  # a URDF robot's legs end at their ankles unless --folded-ankle
    lumped = robot_from_urdf(source.urdf, mapping=source.mapping, name=source.name, ankle=use_ankle)
    if as_json:
        typer.echo(json.dumps(lumped.to_dict(), indent=2))
        return
    _echo_model(lumped.model)
    _echo_urdf_facts(lumped)


def _echo_model(r: Any) -> None:
    typer.echo(f"{r.name}: {r.total_mass:.1f} kg, height {r.height:.2f} m")
    for n, limb in r.limbs.items():
        typer.echo(
            f"  {n}: {limb.upper.length:.3f} m + {limb.lower.length:.3f} m"
            + (f" + an ankle {limb.sole_height:.3f} m above the sole" if limb.sole_height > 0 else "")
            + f", {limb.mass:.1f} kg, torque limit {limb.torque_limit:.0f} N·m"
        )


def _echo_urdf_facts(lumped: Any) -> None:
    m = lumped.model
    typer.echo(f"  torso: {m.torso.mass:.2f} kg, CoM {_fmt(m.torso.com_offset)} m from the base point")
    typer.echo(f"  source: {lumped.source} (URDF mass {lumped.urdf_mass:.3f} kg); {len(lumped.locked)} joints locked")
    typer.echo("")
    typer.echo(
        "limb  root axes           NLP order                root offset [m]         "
        "ranges [rad] pitch / roll / yaw / middle"
    )
    for n, info in lumped.limbs.items():
        limb = m.limbs[n]
        ranges = " / ".join(f"[{r.lower:+.2f}, {r.upper:+.2f}]" for r in limb.ranges.values())
        boxed = " (box)" if "bounding_box" in info.range_method.values() else ""
        order = "-".join(limb.root_order) + boxed
        typer.echo(f"{n:5s} {'-'.join(info.root_axes):19s} {order:24s} {_fmt(limb.root_offset):23s} {ranges}")
    if any(a == c for a, _, c in (limb.root_order for limb in m.limbs.values())):
        typer.echo("(a proper Euler order a-b-a: its last angle's range in the column of the axis it leaves out)")
    typer.echo("")
    typer.echo("fidelity (what the lumping loses):")
    typer.echo("segment      length [m]  mass [kg]  CoM ratio  CoM off axis [% L]  joint offsets [m]  axis tilt [deg]")
    for row in lumped.fidelity:
        if row["segment"] == "torso":
            typer.echo(
                f"torso        {'':10s}  {row['mass_kg']:9.3f}  {'':9s}  inertia off-diagonal "
                f"{100 * row['inertia_off_diagonal']:.0f} %, {row['locked_joints']} locked joints"
            )
            continue
        modelled = ("length_m", "sole_below_ankle_m") if "sole_offset_m" in row else ("length_m",)  # an ankle's
        offsets = [v for k, v in row.items() if k.endswith("_m") and k not in modelled]
        tilts = [v for k, v in row.items() if k.endswith("_deg")]
        typer.echo(
            f"{row['segment']:12s} {row['length_m']:10.3f}  {row['mass_kg']:9.3f}  {row['com_ratio']:9.3f}  "
            f"{100 * row['com_off_axis']:18.1f}  {max(offsets):17.3f}  {max(tilts):15.1f}"
        )
    typer.echo("")
    typer.echo(f"defects of the file: {len(lumped.defects) or 'none'}")
    for d in lumped.defects:
        typer.echo(f"  {d.kind}: {', '.join(d.links)}: {d.detail}")


def _fmt(v: Any) -> str:
    return "(" + ", ".join(f"{x:+.3f}" for x in v) + ")"
