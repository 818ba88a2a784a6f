"""Run `mol-env` in this process (fast, for many cases) through `eval.cli.main`, the real entry point with its
exception mapping; `tests/eval/test_cli.py` also runs it as a subprocess, as a user does."""

from __future__ import annotations

import contextlib
import io
import warnings
from dataclasses import dataclass

from eval.cli import main


@dataclass
class Result:
    returncode: int
    stdout: str
    stderr: str
    warnings: list[str]


def run_cli(*args: str) -> Result:
    """`mol-env ARGS` in-process. An exception that `main` does not map escapes (a traceback for a user)."""
    out, err = io.StringIO(), io.StringIO()
    code: int | str | None = 0
    with (
        warnings.catch_warnings(record=True) as caught,
        contextlib.redirect_stdout(out),
        contextlib.redirect_stderr(err),
    ):
        warnings.simplefilter("always")
        try:
            main(list(args))
        except SystemExit as exc:
            code = exc.code
    if not isinstance(code, int):
        code = 0 if code is None else 1
    return Result(
        code,
        out.getvalue(),
        err.getvalue(),
        [f"{w.category.__name__}: {w.message}" for w in caught if issubclass(w.category, RuntimeWarning)],
    )


def assert_one_line_error(res: Result, code: int = 2) -> str:
    """Exit `code` with exactly one line `error: ...` on stderr and no runtime warning; returns the line."""
    lines = res.stderr.strip().splitlines()
    assert res.returncode == code, (res.returncode, res.stderr)
    assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
    assert res.warnings == [], res.warnings
    return lines[0]
