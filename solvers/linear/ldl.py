"""The project's sparse LDLᵀ for IPOPT's KKT systems, behind IPOPT's HSL loader.

CasADi's IPOPT loads the HSL solvers at run time (`linear_solver ma27`, `hsllib` naming a shared library that
exports MA27's four routines). `ldl.c`, beside this file, is such a library of this project's own: a
minimum-degree order cached per pattern, an up-looking sparse LDLᵀ with a static pivot for a tiny one, and the
inertia from D. On the KKT systems of a warm start (about 250 rows) it costs a fraction of MUMPS's per-call
set-up (docs/speed.md, "The project's LDLᵀ").

* `build_ldl(folder)`: compile it into `folder` with the system C compiler (a `LinearSolverBuildError` when
  there is none or it fails);
* `ldl_library()`: the library of this machine, compiled once into the user's cache folder (`MOL_ENV_CACHE`,
  else `$XDG_CACHE_HOME/mol_env`, else `~/.cache/mol_env`) and then found there; None when it cannot be built;
* `warm_linear_options(choice)`: the IPOPT options of a warm instance's linear solver: "auto" (the LDLᵀ when
  `ldl_library()` has one, else MUMPS), "ldl" (the LDLᵀ, or a `LinearSolverBuildError`), "mumps" (none added);
  `choice=None` reads `MOL_ENV_WARM_LINEAR_SOLVER`, else "auto".
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any

from solvers.compiler import c_compiler
from solvers.errors import MolEnvError

SOURCE = Path(__file__).with_name("ldl.c")
LIBRARY = "libmol_env_ldl.so"
STATIC_EPS = 1e-12  # a pivot below this times the matrix's largest entry is set to it (docs/speed.md) [-]
# -z nodelete: IPOPT closes the library after each solve; kept loaded, its cached orders survive the next solve
FLAGS = ("-O2", "-shared", "-fPIC", "-pthread", "-Wl,-z,nodelete")
LINEAR_SOLVERS = ("auto", "ldl", "mumps")
ENV_CHOICE = "MOL_ENV_WARM_LINEAR_SOLVER"
ENV_CACHE = "MOL_ENV_CACHE"


class LinearSolverBuildError(MolEnvError):
    """No C compiler, or `ldl.c` did not compile (the compiler's message in `stderr`)."""

    def __init__(self, message: str, stderr: str = "") -> None:
        super().__init__(message)
        self.stderr = stderr


def build_ldl(folder: Path, static_eps: float = STATIC_EPS, source: Path = SOURCE) -> Path:
    """`source` compiled into `folder` (created if missing) as `LIBRARY`: written under a name of this process's,
    then renamed, so that a reader never sees half a library; `static_eps`: the static pivot, relative to the
    matrix's largest entry [-]."""
    cc = c_compiler()
    if cc is None:
        raise LinearSolverBuildError("the LDLᵀ needs a C compiler ($CC, gcc or cc) on PATH")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise LinearSolverBuildError(f"{folder} could not be made: {err}") from None
    out, tmp = folder / LIBRARY, folder / f".{LIBRARY}.{os.getpid()}.{threading.get_ident()}.tmp"
    cmd = [cc, *FLAGS, f"-DSTATIC_EPS={static_eps!r}", "-o", str(tmp), str(source), "-lm"]
    try:
        run = subprocess.run(cmd, capture_output=True, text=True, check=False)
    except OSError as err:
        raise LinearSolverBuildError(f"{cc} could not be run: {err}") from None
    if run.returncode != 0:
        tmp.unlink(missing_ok=True)
        raise LinearSolverBuildError(f"{cc} could not build {source.name}", run.stderr)
    try:
        tmp.replace(out)
    except OSError as err:
        tmp.unlink(missing_ok=True)
        raise LinearSolverBuildError(f"{out} could not be written: {err}") from None
    return out


def cache_root() -> Path:
    """The user's cache folder of this package (`MOL_ENV_CACHE`, `$XDG_CACHE_HOME/mol_env`, `~/.cache/mol_env`)."""
    if os.environ.get(ENV_CACHE):
        return Path(os.environ[ENV_CACHE])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "mol_env"


def library_folder(static_eps: float = STATIC_EPS) -> Path:
    """The cache folder of this source, compiler, flags and machine (OS and architecture: a home shared by two
    machines keeps one library for each): a changed `ldl.c` is built anew, never loaded stale."""
    key = hashlib.sha256(SOURCE.read_bytes())
    key.update(repr((c_compiler(), FLAGS, static_eps, sys.platform, platform.machine())).encode())
    return cache_root() / f"ldl-{key.hexdigest()[:16]}"


ROUTINES = ("ma27id_", "ma27ad_", "ma27bd_", "ma27cd_")  # what IPOPT's HSL loader looks up


def loads(library: Path) -> str | None:
    """None when `library` loads in this process and exports MA27's four routines, else why not."""
    try:
        lib = ctypes.CDLL(str(library))
    except OSError as err:
        return f"{library} does not load: {err}"
    missing = [name for name in ROUTINES if not hasattr(lib, name)]
    return f"{library} does not load: no {', '.join(missing)}" if missing else None


_lock = threading.Lock()
_built: dict[Path, Path | None] = {}  # folder -> library, or None when it could not be built (once a process)
_why: dict[Path, str] = {}


def ldl_library() -> Path | None:
    """This machine's compiled LDLᵀ: found in, or built once into, `library_folder()` (a file found there that
    does not load is built anew); None when there is no C compiler, it fails or its library does not load
    (`ldl_unavailable()` says why). A process tries at most once per folder."""
    try:
        folder = library_folder()
    except OSError as err:  # ldl.c missing or unreadable (a broken install): MUMPS, and the reason kept
        _why[SOURCE] = f"{SOURCE} cannot be read: {err}"
        return None
    with _lock:
        if folder not in _built:
            path = folder / LIBRARY
            try:
                why = loads(path) if path.is_file() else "not built yet"
                if why is not None:
                    path = build_ldl(folder)
                    why = loads(path)
                if why is not None:
                    raise LinearSolverBuildError(why)
                _built[folder] = path
            except (LinearSolverBuildError, OSError) as err:
                _built[folder], _why[folder] = None, str(err)
        return _built[folder]


def ldl_unavailable() -> str | None:
    """Why `ldl_library()` gave None in this process (None when it gave a library or was not asked)."""
    try:
        return _why.get(library_folder())
    except OSError:
        return _why.get(SOURCE)


def ldl_options(library: Path) -> dict[str, Any]:
    """IPOPT's options that make it factor its KKT systems with the LDLᵀ at `library`."""
    return {"linear_solver": "ma27", "hsllib": str(library)}


def check_linear_solver(choice: str | None) -> str:
    """`choice`, or `MOL_ENV_WARM_LINEAR_SOLVER`, or "auto"; a `MolEnvError` naming the choices otherwise."""
    value = choice if choice is not None else os.environ.get(ENV_CHOICE) or "auto"
    if value not in LINEAR_SOLVERS:
        where = f"{ENV_CHOICE}=" if choice is None else "warm_linear_solver="
        raise MolEnvError(f"{where}{value!r}: the warm linear solver must be one of {LINEAR_SOLVERS}")
    return value


def warm_linear_options(choice: str | None = None) -> dict[str, Any]:
    """The IPOPT options of a warm instance's linear solver for `choice` ("auto", "ldl", "mumps"; None: see
    `check_linear_solver`): empty for MUMPS (the build's default)."""
    value = check_linear_solver(choice)
    if value == "mumps":
        return {}
    library = ldl_library()
    if library is None:
        if value == "ldl":
            raise LinearSolverBuildError(f"warm_linear_solver='ldl' is not available: {ldl_unavailable()}")
        return {}
    return ldl_options(library)
