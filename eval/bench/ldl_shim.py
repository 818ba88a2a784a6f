"""A sparse LDLᵀ for IPOPT through its HSL loader: the benchmark probe of docs/speed.md ("IPOPT's HSL loader").

IPOPT (in CasADi's build) loads the HSL solvers at run time: `linear_solver ma27` with `hsllib` naming a shared
library that exports MA27's four routines. `ldl_shim.c`, beside this file, is such a library of this project's
own: a minimum-degree order, an up-looking sparse LDLᵀ without pivoting (a static pivot for a tiny one) and the
inertia from D. `build_shim(folder)` compiles it with the system C compiler; `shim_options(path)` are the IPOPT
options that select it. `python -m eval.bench.warm_paths --ldl-shim --paths shipped,shipped+ldl` measures it
against MUMPS in one process. Not a product path: no solve uses it unless these options are given.
"""

from __future__ import annotations

import subprocess
from pathlib import Path
from typing import Any

from solvers.errors import MolEnvError
from solvers.ipopt import c_compiler

SOURCE = Path(__file__).with_name("ldl_shim.c")
LIBRARY = "libmol_env_ldl.so"


class ShimBuildError(MolEnvError):
    """No C compiler, or the shim did not compile (the compiler's message in `stderr`)."""

    def __init__(self, message: str, stderr: str = "") -> None:
        super().__init__(message)
        self.stderr = stderr


def build_shim(folder: Path, static_eps: float = 1e-12) -> Path:
    """The shim compiled into `folder` (created if missing) as `LIBRARY`; `static_eps`: the static pivot, relative
    to the matrix's largest entry [-]. Written to a temporary name, then renamed."""
    cc = c_compiler()
    if cc is None:
        raise ShimBuildError("the LDLᵀ shim needs a C compiler ($CC, gcc or cc) on PATH")
    folder.mkdir(parents=True, exist_ok=True)
    out, tmp = folder / LIBRARY, folder / f".{LIBRARY}.tmp"
    cmd = [cc, "-O2", "-shared", "-fPIC", f"-DSTATIC_EPS={static_eps!r}", "-o", str(tmp), str(SOURCE), "-lm"]
    run = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if run.returncode != 0:
        tmp.unlink(missing_ok=True)
        raise ShimBuildError(f"{cc} could not build {SOURCE.name}", run.stderr)
    tmp.replace(out)
    return out


def shim_options(library: Path) -> dict[str, Any]:
    """IPOPT's options that make it factor its KKT systems with the shim at `library`."""
    return {"linear_solver": "ma27", "hsllib": str(library)}
