"""`mol-env general train --structure-updates / --base` and `mol-env general evaluate --compare`: bad input is one
line and exit 2, before any work."""

from __future__ import annotations

import pytest

from tests.eval.cli_run import run_cli


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["train", "--structure-heads", "--structure-updates", "4"], "not both"),
        (["train", "--base", "nowhere"], "holds no general.pt"),
        (["train", "--structure-updates", "-1"], "--structure-updates"),
        (["evaluate", "--compare", "shipped"], "NAME=FOLDER"),
        (["evaluate", "--compare", "general=training/pretrained/general"], "NAME=FOLDER"),
        (["evaluate", "--compare", "a=x", "--compare", "a=y"], "NAME=FOLDER"),
        (["evaluate", "--compare", "=training/pretrained/general"], "NAME=FOLDER"),
        (["evaluate", "--compare", "other=nowhere"], "no general.pt"),
    ],
)
def test_bad_options_are_one_line(tmp_path, args, says):
    extra = ["--data", str(tmp_path / "data"), "--out", str(tmp_path / "model")] if args[0] == "train" else []
    r = run_cli("general", *args, *extra)
    assert r.returncode == 2, r.stdout + r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and says in lines[0], r.stderr
    assert not (tmp_path / "model").exists()
