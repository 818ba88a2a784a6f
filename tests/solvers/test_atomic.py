"""Atomic output: a failed write leaves the old file and no temporary file; a good one has normal permissions.
Output paths are checked before any work."""

from __future__ import annotations

import os
import re
import shutil
import stat
import subprocess
import sys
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


_UNPRIVILEGED_CHECK = """
import sys
from pathlib import Path
from solvers.atomic import check_output_path
locked, open_ = Path(sys.argv[1]), Path(sys.argv[2])
try:
    (locked / "probe").write_text("")
    print("write allowed")
except PermissionError:
    print("write denied")
check_output_path(open_ / "out.json", "--json")
print("open folder accepted")
check_output_path(locked / "sub" / "out.json", "--json")
"""


def test_output_path_check_refuses_a_folder_we_may_not_write(tmp_path):
    """A real unprivileged case, no mock: a folder without write permission (mode 0o555). The tests usually run
    as root, who may write anywhere; then the check runs in a subprocess whose capability bounding set lacks
    CAP_DAC_OVERRIDE (`setpriv`), so the kernel enforces the mode bits for it as for any user, and the test first
    shows that a real write there fails. Skipped only as root without `setpriv` (util-linux)."""
    locked, open_ = tmp_path / "locked", tmp_path / "open"
    locked.mkdir()
    open_.mkdir()
    locked.chmod(0o555)
    message = f"cannot create files in {locked} \\(not writable\\)"
    if os.geteuid() != 0:
        with pytest.raises(PermissionError):
            (locked / "probe").write_text("")
        check_output_path(open_ / "out.json", "--json")
        with pytest.raises(OutputPathError, match=message):
            check_output_path(locked / "sub" / "out.json", "--json")
        return
    setpriv = shutil.which("setpriv")
    if setpriv is None:
        pytest.skip("running as root without setpriv: no unprivileged process to test the check in")
    root = Path(__file__).resolve().parents[2]
    drop = "--bounding-set=-dac_override,-dac_read_search"
    res = subprocess.run(
        [setpriv, drop, "--", sys.executable, "-c", _UNPRIVILEGED_CHECK, str(locked), str(open_)],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": str(root)},
        timeout=60,
    )
    assert res.stdout.splitlines() == ["write denied", "open folder accepted"], res.stdout + res.stderr
    assert res.returncode == 1 and re.search(f"OutputPathError: --json .*{message}", res.stderr), res.stderr
