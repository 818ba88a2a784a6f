"""Output folders a tool owns: a marker file lists what the tool wrote, so that it deletes or overwrites only
that, and a lock file keeps a second run out for the whole run.

    folder = OwnedFolder("data/", "dataset", legacy=legacy_dataset_files)
    folder.check(force=False)        # before any work: a foreign non-empty folder raises ForeignFolderError
    with folder.locked():            # the whole run: check, solve, write, finalise (FolderBusyError if held)
        folder.claim()               # writes the marker; removes temporary files a killed run left of its files
        folder.will_write("standing.npz")   # recorded first; refused if a file of that name is not the tool's
        ...
        folder.remove("runs")        # only what the marker lists

The marker is `.mol_env-<tool>.json` = {"schema": OWNER_SCHEMA, "tool", "files": [names]}, written atomically
before each new file, so that a file of a killed run is still known to be the tool's. A folder is the tool's when
it is missing or empty, holds the marker, or holds what an earlier version of the tool wrote (`legacy`: the names
it owns, from files that only the tool writes, e.g. a dataset's `metadata.json` of schema `mol_env.dataset/1`).
Any other non-empty folder is foreign: refused unless `force`, and even then nothing in it is deleted or
overwritten (a file the tool would write that exists already is refused).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import shutil
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from solvers.atomic import write_text_atomic
from training.errors import FolderBusyError, ForeignFolderError

OWNER_SCHEMA = "mol_env.owned_folder/1"
Legacy = Callable[[Path], "list[str] | None"]


class OwnedFolder:
    """The folder `path` as tool `tool` ("dataset", "model", "policy") writes it; `option` names it in messages."""

    def __init__(self, path: str | os.PathLike[str], tool: str, legacy: Legacy | None = None, option: str = "--out"):
        self.path, self.tool, self.legacy, self.option = Path(path), tool, legacy, option
        self.marker = self.path / f".mol_env-{tool}.json"
        self.lock_file = self.path / f".mol_env-{tool}.lock"
        self.files: set[str] = set()
        self._fh: Any = None

    # -- ownership --------------------------------------------------------------------------------------------
    def owned(self) -> set[str] | None:
        """The names the tool wrote here (a missing or empty folder: none), or None when the folder is foreign."""
        if not self.path.exists():
            return set()
        if not self.path.is_dir():
            raise ForeignFolderError(f"{self.option} {self.path} is a file; give a folder (it is created when missing)")
        listed = self._read_marker()
        if listed is not None:
            return listed
        if self.legacy is not None and (found := self.legacy(self.path)) is not None:
            return set(found)
        own = {self.lock_file.name}
        return set() if all(p.name in own for p in self.path.iterdir()) else None

    def _read_marker(self) -> set[str] | None:
        try:
            doc = json.loads(self.marker.read_text())
        except (OSError, UnicodeDecodeError, ValueError):
            return None
        if not isinstance(doc, dict) or doc.get("schema") != OWNER_SCHEMA or doc.get("tool") != self.tool:
            return None
        files = doc.get("files")
        if not isinstance(files, list) or not all(isinstance(f, str) and _plain(f) for f in files):
            return None
        return set(files)

    def check(self, force: bool = False) -> None:
        """Raise `ForeignFolderError` for a non-empty folder the tool did not write, unless `force`."""
        owned = self.owned()
        if owned is None and not force:
            examples = ", ".join(sorted(p.name for p in self.path.iterdir())[:3])
            raise ForeignFolderError(
                f"{self.option} {self.path} is not empty ({examples}, ...) and holds no {self.marker.name}: it is "
                f"not a folder mol-env wrote; choose an empty or new folder, or pass --force to write beside its files "
                "(nothing mol-env did not write is deleted or overwritten)"
            )
        self.files = owned or set()

    @contextlib.contextmanager
    def locked(self) -> Iterator[None]:
        """Hold the folder's lock (flock on `.mol_env-<tool>.lock`); another run holding it: `FolderBusyError`."""
        self.path.mkdir(parents=True, exist_ok=True)
        with open(self.lock_file, "a") as fh:
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise FolderBusyError(
                    f"another mol-env run is writing {self.path} ({self.lock_file.name} is locked); wait for it to "
                    "finish, then rerun (a finished run is not redone)"
                ) from None
            try:
                yield
            finally:
                fcntl.flock(fh, fcntl.LOCK_UN)

    def claim(self) -> None:
        """Under the lock: re-read what is the tool's, write the marker, and remove the temporary files that a
        killed run left of the tool's files (`solvers.atomic.atomic_path` names them `.<stem>.<random><suffix>`)."""
        owned = self.owned()
        self.files = self.files if owned is None else owned | self.files
        self._write_marker()
        for name in sorted(self.files | {self.marker.name}):
            stem, suffix = Path(name).stem, Path(name).suffix
            if not suffix:
                continue
            for tmp in self.path.glob(f".{glob_escape(stem)}.*{suffix}"):
                if tmp.is_file() and tmp.name != name and len(tmp.name) == len(f".{stem}.") + 8 + len(suffix):
                    tmp.unlink(missing_ok=True)

    def _write_marker(self) -> None:
        doc = {"schema": OWNER_SCHEMA, "tool": self.tool, "files": sorted(self.files)}
        write_text_atomic(self.marker, json.dumps(doc, indent=1, allow_nan=False))

    def owns(self, name: str) -> bool:
        return name in self.files

    def will_write(self, name: str) -> Path:
        """Record `name` as the tool's before writing it; refuse one that exists and is not the tool's."""
        path = self.path / name
        if name not in self.files:
            if path.exists() or path.is_symlink():
                raise ForeignFolderError(
                    f"{path} exists and mol-env did not write it; move it away or choose another {self.option} "
                    "(nothing mol-env did not write is overwritten, even with --force)"
                )
            self.files.add(name)
            self._write_marker()
        return path

    def remove(self, name: str) -> None:
        """Delete `name` (file or folder) if the tool wrote it; anything else is left alone."""
        if name not in self.files:
            return
        path = self.path / name
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path, ignore_errors=True)
        else:
            path.unlink(missing_ok=True)
        self.files.discard(name)
        self._write_marker()


def _plain(name: str) -> bool:
    """A file name directly inside the folder (no separator, not '.' or '..')."""
    return bool(name) and name not in (".", "..") and "/" not in name and "\\" not in name and "\0" not in name


def glob_escape(text: str) -> str:
    return "".join(f"[{c}]" if c in "*?[" else c for c in text)
