"""The output folder of a parallel run (`solvers.batch.solve_many(..., out_dir=...)`): a manifest and one JSON
file per chunk of jobs, each written atomically, so that a rerun resumes where the last run stopped.

Layout of `out_dir`:

* `manifest.json`: {"schema": "mol_env.batch/1", "n_jobs", "chunk_size", "n_chunks", "jobs_sha256", "keep"},
  written (atomically) before the first chunk;
* `chunk-00000.json`, `chunk-00001.json`, …: {"schema": "mol_env.batch_chunk/1", "chunk", "jobs_sha256",
  "results": [...]} with the results of jobs [k·chunk_size, (k+1)·chunk_size) in job order;
* `.lock`: held (flock) while a run writes, so that two runs cannot write the same folder at once.

A chunk file exists completely or not at all (temporary file + `os.replace`), so after a `kill -9` a rerun finds
every finished chunk whole and solves the others again: no trial is lost or written twice.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import warnings
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any, Literal

from solvers.atomic import write_text_atomic
from solvers.errors import BatchError, BatchMismatchError, CorruptChunkError

MANIFEST_SCHEMA = "mol_env.batch/1"
CHUNK_SCHEMA = "mol_env.batch_chunk/1"
OnCorrupt = Literal["redo", "raise"]


def jobs_hash(job_dicts: Sequence[dict[str, Any]]) -> str:
    """SHA-256 of the canonical JSON of a list of job dicts (key order and whitespace do not matter)."""
    text = json.dumps(list(job_dicts), sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


class ChunkStore:
    """The chunk files of one run in `folder`, for a job list split into chunks of `chunk_size` jobs.

    Args:
        folder: the output folder (created if missing).
        job_dicts: every job as `SolveJob.to_dict()`, in order.
        chunk_size: jobs per chunk.
        keep: the optional result fields kept (part of the manifest: a rerun must keep the same).
        on_corrupt: what a chunk file that cannot be read or does not match its jobs does: "redo" (default)
            renames it to `chunk-NNNNN.json.corrupt` with a warning and solves the chunk again; "raise" raises
            `CorruptChunkError`.
    Raises:
        BatchMismatchError: the folder holds another run (other jobs, chunk size or kept fields), or chunk
            files without a manifest.
    """

    def __init__(
        self,
        folder: str | os.PathLike[str],
        job_dicts: Sequence[dict[str, Any]],
        chunk_size: int,
        keep: Sequence[str],
        on_corrupt: OnCorrupt = "redo",
    ) -> None:
        if on_corrupt not in ("redo", "raise"):
            raise BatchError(f"on_corrupt must be 'redo' or 'raise', got {on_corrupt!r}")
        self.folder = Path(folder)
        if self.folder.exists() and not self.folder.is_dir():
            raise BatchError(f"out_dir {self.folder} is a file, not a folder")
        self.folder.mkdir(parents=True, exist_ok=True)
        self.chunk_size, self.on_corrupt = chunk_size, on_corrupt
        self.n_jobs = len(job_dicts)
        self.n_chunks = -(-self.n_jobs // chunk_size)
        self._chunk_ids = [
            [d["id"] for d in job_dicts[k * chunk_size : (k + 1) * chunk_size]] for k in range(self.n_chunks)
        ]
        self._chunk_hashes = [jobs_hash(job_dicts[k * chunk_size : (k + 1) * chunk_size]) for k in range(self.n_chunks)]
        self.manifest = {
            "schema": MANIFEST_SCHEMA,
            "n_jobs": self.n_jobs,
            "chunk_size": chunk_size,
            "n_chunks": self.n_chunks,
            "jobs_sha256": jobs_hash(job_dicts),
            "keep": sorted(keep),
        }

    @property
    def manifest_path(self) -> Path:
        return self.folder / "manifest.json"

    def chunk_path(self, k: int) -> Path:
        return self.folder / f"chunk-{k:05d}.json"

    @contextlib.contextmanager
    def locked(self) -> Iterator[None]:
        """Hold the folder's lock for a run; another run in the same folder raises `BatchError`."""
        with open(self.folder / ".lock", "a") as fh:
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise BatchError(f"another run is writing {self.folder} (its .lock is held); wait for it") from None
            try:
                yield
            finally:
                fcntl.flock(fh, fcntl.LOCK_UN)

    def open(self) -> dict[int, list[dict[str, Any]]]:
        """Check or write the manifest, remove stale temporary files, and return the finished chunks' results
        {chunk index: results}. Call while holding `locked()`."""
        if self.manifest_path.exists():
            self._check_manifest()
        else:
            stray = sorted(p.name for p in self.folder.glob("chunk-*.json"))
            if stray:
                raise BatchMismatchError(
                    f"{self.folder} holds chunk files ({stray[0]}, …) but no manifest.json: it is not a run of this "
                    "job list that can be resumed; choose another out_dir or empty this one"
                )
            write_text_atomic(self.manifest_path, json.dumps(self.manifest, indent=2))
        for tmp in self.folder.glob(".chunk-*"):  # temporary files of a run killed while writing
            tmp.unlink(missing_ok=True)
        done = {}
        for k in range(self.n_chunks):
            if self.chunk_path(k).exists():
                results = self._read_chunk(k)
                if results is not None:
                    done[k] = results
        return done

    def _check_manifest(self) -> None:
        try:
            found = json.loads(self.manifest_path.read_text())
        except (OSError, ValueError) as e:
            raise BatchMismatchError(f"{self.manifest_path} cannot be read ({e}); choose another out_dir") from None
        if not isinstance(found, dict) or found.get("schema") != MANIFEST_SCHEMA:
            raise BatchMismatchError(f"{self.manifest_path} is not a mol_env batch manifest; choose another out_dir")
        diffs = [
            f"{key}: folder {found.get(key)!r}, now {value!r}"
            for key, value in self.manifest.items()
            if found.get(key) != value and key != "schema"
        ]
        if diffs:
            raise BatchMismatchError(
                f"{self.folder} holds another run ({'; '.join(diffs)}); a rerun must give the same jobs, chunk_size "
                "and keep. Choose another out_dir for a new job list."
            )

    def _read_chunk(self, k: int) -> list[dict[str, Any]] | None:
        """The chunk's results, or None when it must be solved again (corrupt, with on_corrupt="redo")."""
        path = self.chunk_path(k)
        try:
            data = json.loads(path.read_text())
            problem = self._chunk_problem(k, data)
        except (OSError, ValueError) as e:
            problem = f"cannot be read as JSON ({e})"
        if problem is None:
            return data["results"]
        if self.on_corrupt == "raise":
            raise CorruptChunkError(f"{path} {problem}; delete it to solve its jobs again, or pass on_corrupt='redo'")
        os.replace(path, path.with_name(path.name + ".corrupt"))
        warnings.warn(f"{path} {problem}; moved aside to {path.name}.corrupt and solved again", stacklevel=3)
        return None

    def _chunk_problem(self, k: int, data: Any) -> str | None:
        if not isinstance(data, dict) or data.get("schema") != CHUNK_SCHEMA:
            return f"is not a {CHUNK_SCHEMA} file"
        if data.get("chunk") != k or data.get("jobs_sha256") != self._chunk_hashes[k]:
            return "belongs to other jobs (chunk index or job hash differ)"
        results = data.get("results")
        if not isinstance(results, list) or not all(isinstance(r, dict) for r in results):
            return "has no list of results"
        ids = [r.get("id") for r in results]
        if ids != self._chunk_ids[k]:
            return f"holds the results of jobs {ids[:3]}…, not of its jobs {self._chunk_ids[k][:3]}…"
        return None

    def write(self, k: int, results: list[dict[str, Any]]) -> None:
        """Write chunk `k`'s results atomically."""
        data = {"schema": CHUNK_SCHEMA, "chunk": k, "jobs_sha256": self._chunk_hashes[k], "results": results}
        write_text_atomic(self.chunk_path(k), json.dumps(data, allow_nan=False))
