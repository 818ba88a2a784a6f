"""Atomic output: a failed write leaves the old file and no temporary file; a good one has normal permissions.
Output paths are checked before any work."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from solvers.atomic import atomic_path, check_output_path, write_text_atomic
from solvers.errors import MolEnvError, OutputPathError


def test_write_replaces_and_is_readable(tmp_path):
    path = tmp_path / "a" / "out.json"
    write_text_atomic(path, "{}")
    write_text_atomic(path, '{"x": 1}')
    assert path.read_text() == '{"x": 1}'
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~mask
    assert [p.name for p in path.parent.iterdir()] == ["out.json"]


def test_failed_write_keeps_the_old_file(tmp_path):
    path = tmp_path / "out.png"
    path.write_text("old")
    with pytest.raises(RuntimeError, match="crash while writing"), atomic_path(path) as tmp:
        tmp.write_text("half")
        raise RuntimeError("crash while writing")
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["out.png"]


def test_output_path_check_accepts_new_files_in_new_folders(tmp_path):
    assert check_output_path(tmp_path / "new" / "deeper" / "out.json") == tmp_path / "new" / "deeper" / "out.json"
    (tmp_path / "old.json").write_text("{}")
    check_output_path(tmp_path / "old.json")
    assert [p.name for p in tmp_path.iterdir()] == ["old.json"], "the check creates nothing"


def test_output_path_check_refuses_what_cannot_be_written(tmp_path):
    (tmp_path / "afile").write_text("")
    cases = {
        tmp_path: "is a folder; give a file name",
        tmp_path / "afile" / "out.json": "is a file, not a folder",
        tmp_path / "afile" / "sub" / "out.json": "is a file, not a folder",
        "/dev/null": "is not a regular file",
    }
    for path, message in cases.items():
        with pytest.raises(OutputPathError, match=message) as info:
            check_output_path(path, "--json")
        assert isinstance(info.value, MolEnvError) and isinstance(info.value, OSError)
        assert str(info.value).startswith(f"--json {path}")


def test_output_path_check_refuses_a_folder_we_may_not_write(tmp_path, monkeypatch):
    locked = tmp_path / "locked"
    locked.mkdir()
    if os.geteuid() == 0:  # root may write anywhere: only the decision is testable, with os.access mocked
        monkeypatch.setattr(os, "access", lambda path, mode: Path(path) != locked)
    else:
        locked.chmod(0o500)
    with pytest.raises(OutputPathError, match=f"cannot create files in {locked} \\(not writable\\)"):
        check_output_path(locked / "sub" / "out.json", "--json")
