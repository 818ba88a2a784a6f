"""click's usage errors (a value out of range, an unknown option or command) are one `error:` line with exit 2,
not typer's boxed multi-line message (issue 14); --help and a group without a command still show the help."""

from __future__ import annotations

import pytest

from tests.eval.cli_run import assert_one_line_error, run_cli


@pytest.mark.parametrize(
    ("args", "names"),
    [
        (["train", "--data", "d", "--out", "m", "--weight-decay", "nan"], "--weight-decay"),
        (["train-rl", "--out", "m", "--timesteps", "0"], "--timesteps"),
        (["solve", "--seed", "-1", "--task", "standing"], "--seed"),
        (["solve", "--no-such-option"], "--no-such-option"),
        (["no-such-command"], "no-such-command"),
        (["train"], "--data"),
    ],
)
def test_usage_errors_are_one_line(args, names):
    line = assert_one_line_error(run_cli(*args))
    assert names in line and "╭" not in line


def test_help_still_works():
    res = run_cli("--help")
    assert res.returncode == 0 and "Usage: mol-env" in res.stdout
    res = run_cli("data")
    assert res.returncode == 2 and "generate" in res.stdout
