"""`mol-env`: one command line for the whole project.

Exit codes: 0 success, 1 the solver (or verifier) reports failure, 2 bad input (one line on stderr,
`error: ...`). Every input is checked before the work starts: task and solution files (strict, see
`solvers.tasks.task` and `solvers.solution`) and every output path (`solvers.atomic.check_output_path`).

The heavy modules (casadi, scipy, matplotlib, pybullet) are imported inside the commands that need them, so
that `mol-env --help` stays fast.

Commands live in one module per group: `eval.cli.info` (tasks, robot), `eval.cli.solve` (solve, plot, demo),
`eval.cli.verify` (verify), `eval.cli.bench` (bench ...), `eval.cli.study` (study ...), `eval.cli.data` (data
generate, data info), `eval.cli.train` (train), `eval.cli.evaluate` (evaluate) and `eval.cli.train_rl`
(train-rl); each is thin, the logic is in the library.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

import typer

from eval.cli import (  # noqa: F401  (registers the commands)
    bench,
    bench_tasks,
    data,
    evaluate,
    info,
    solve,
    study,
    train,
    train_rl,
    verify,
)
from eval.cli.app import app
from eval.cli.common import one_line
from solvers.errors import MolEnvError

__all__ = ["app", "main"]

# click's exception classes as this typer has them (typer >= 0.2x carries its own copy of click)
_CLICK_ERROR = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "ClickException")
_USAGE_ERROR = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "UsageError")


def main(argv: Sequence[str] | None = None) -> None:
    """The `mol-env` entry point; `argv` (without the program name) defaults to sys.argv[1:]."""
    try:
        # not standalone: click's usage errors come here, to be shown as one line, not as typer's box
        code = app(args=None if argv is None else list(argv), prog_name="mol-env", standalone_mode=False)
    except _CLICK_ERROR as exc:
        ctx = getattr(exc, "ctx", None)
        if type(exc).__name__ == "NoArgsIsHelpError":  # `mol-env` or `mol-env data` alone: the help
            typer.echo(ctx.get_help() if ctx is not None else exc.format_message())
            sys.exit(2)
        hint = f" (see `{ctx.command_path} --help`)" if isinstance(exc, _USAGE_ERROR) and ctx is not None else ""
        typer.echo(f"error: {one_line(exc.format_message())}{hint}", err=True)  # an option out of range, ...
        sys.exit(exc.exit_code)
    except typer.Abort:
        typer.echo("error: aborted", err=True)
        sys.exit(1)
    except MolEnvError as exc:
        typer.echo(f"error: {one_line(str(exc))}", err=True)
        sys.exit(2)
    except OSError as exc:  # an output path that cannot be written, a folder given as a file, …
        typer.echo(one_line(f"error: {exc.strerror or exc}: {exc.filename or ''}".rstrip(": ")), err=True)
        sys.exit(2)
    sys.exit(code if isinstance(code, int) else 0)
