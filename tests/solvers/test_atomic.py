"""Atomic output: a failed write leaves the old file and no temporary file; a good one has normal permissions."""

from __future__ import annotations

import os
import stat

import pytest

from solvers.atomic import atomic_path, write_text_atomic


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
    with pytest.raises(RuntimeError), atomic_path(path) as tmp:
        tmp.write_text("half")
        raise RuntimeError("crash while writing")
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["out.png"]
