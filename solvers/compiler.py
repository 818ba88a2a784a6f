"""The system's C compiler, for CasADi's JIT (`solvers.ipopt`) and the project's LDLᵀ (`solvers.linear`)."""

from __future__ import annotations

import os
import shutil


def c_compiler() -> str | None:
    """The C compiler to call (`$CC`, else gcc, else cc), or None when there is none."""
    for name in (os.environ.get("CC"), "gcc", "cc"):
        if name and shutil.which(name):
            return name
    return None
