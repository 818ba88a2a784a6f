"""Helpers shared by the `mol-env` commands: the one-line error exit, objective-weight options, task loading
and output-path checks. Light imports only (`mol-env --help` must not load casadi, scipy, matplotlib, pybullet)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from solvers.atomic import check_output_path

if TYPE_CHECKING:
    from solvers import ObjectiveWeights, Task

PLOT_FORMATS = (".png", ".pdf", ".svg")  # `plot OUT` and `solve --plot`: the extension picks the format
MAX_DURATION_S = 60.0  # verify --duration: a longer hold test is a typo (1e6 s would run for hours)


def fail(message: str, code: int = 2) -> None:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code)


QTau = Annotated[float, typer.Option("--q-tau", help="weight of the joint-torque term (eq. 8)")]
QF = Annotated[float, typer.Option("--q-f", help="weight of the contact-force term")]
QLin = Annotated[float, typer.Option("--q-lin", help="weight of the linear terms (base height, β)")]
Beta = Annotated[float, typer.Option("--beta", help="β of the limb-orientation term")]


TorqueLimitsOpt = Annotated[
    str,
    typer.Option(
        "--torque-limits",
        help="off; limb: |t1|, |t2| <= each limb's limit; joints: each joint's torque about its own axis <= its "
        "URDF effort (docs/robots.md)",
    ),
]
TORQUE_LIMIT_OPTIONS = {"off": False, "limb": True, "joints": "joints"}


def torque_limits_option(value: str) -> bool | str:
    """`PostureProblem`'s `torque_limits` of `--torque-limits off|limb|joints` (else exit 2)."""
    if value not in TORQUE_LIMIT_OPTIONS:
        fail(f"--torque-limits must be one of {', '.join(TORQUE_LIMIT_OPTIONS)}, got {value!r}")
    return TORQUE_LIMIT_OPTIONS[value]


def objective_weights(q_tau: float, q_f: float, q_lin: float, beta: float) -> ObjectiveWeights:
    from solvers import ObjectiveWeights

    if not all(math.isfinite(w) and w >= 0 for w in (q_tau, q_f, q_lin, beta)):
        fail("objective weights must be finite and >= 0")
    return ObjectiveWeights(torque=q_tau, force=q_f, linear=q_lin, beta=beta)


def load_task(task: str | None, task_file: Path | None, robot: Any = None) -> Task:
    """The task of `--task NAME` (a canonical task placed for `robot`, a `RobotModel`; None: coman()'s) or of
    `--task-file FILE` (as written)."""
    from solvers import InvalidTaskError, Task, canonical_task
    from solvers.jsonio import read_json

    if (task is None) == (task_file is None):
        fail("give exactly one of --task NAME or --task-file FILE")
    if task_file is not None:
        return Task.from_dict(read_json(task_file, "task file", InvalidTaskError))
    return canonical_task(str(task), robot)


def check_output(path: Path | None, what: str, formats: Sequence[str] | None = None) -> None:
    """Refuse, before any work, an output path that cannot be written or (for images) has another extension."""
    if path is None:
        return
    if formats is not None and path.suffix.lower() not in formats:
        alternatives = formats[0] if len(formats) == 1 else f"{', '.join(formats[:-1])} or {formats[-1]}"
        fail(
            f"{what} {path}: the file name must end in {alternatives}"
            + (" (the extension picks the format)" if len(formats) > 1 else "")
        )
    check_output_path(path, what, example="out" + (formats[0] if formats else ".json"))


def pct(delta: float | None) -> str:
    return "not caught" if delta is None else f"{delta:.0%}"


def one_line(text: str) -> str:
    return " ".join(text.splitlines()).strip()
