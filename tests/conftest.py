"""The whole suite: the project's compiled LDLᵀ (`solvers.linear`) goes into a cache folder of the run's own,
never the user's (`MOL_ENV_CACHE`), removed at the end; a run that sets it keeps its own."""

from __future__ import annotations

import os
import shutil
import tempfile

_made: list[str] = []


def pytest_configure(config) -> None:
    if not os.environ.get("MOL_ENV_CACHE"):
        folder = tempfile.mkdtemp(prefix="mol_env_test_cache_")
        _made.append(folder)
        os.environ["MOL_ENV_CACHE"] = folder


def pytest_unconfigure(config) -> None:
    for folder in _made:
        shutil.rmtree(folder, ignore_errors=True)
        if os.environ.get("MOL_ENV_CACHE") == folder:
            del os.environ["MOL_ENV_CACHE"]
