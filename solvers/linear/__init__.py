"""Linear solvers for IPOPT's KKT systems besides the MUMPS of CasADi's build.

`solvers.linear.ldl`: the project's sparse LDLᵀ (`ldl.c`), compiled on first use and taken by IPOPT through
its HSL loader; the warm instances of `solvers.ipopt` use it when a C compiler is found (`warm_linear_options`).
"""

from solvers.linear.ldl import (
    LINEAR_SOLVERS,
    LinearSolverBuildError,
    build_ldl,
    ldl_library,
    ldl_options,
    warm_linear_options,
)

__all__ = ["LINEAR_SOLVERS", "LinearSolverBuildError", "build_ldl", "ldl_library", "ldl_options", "warm_linear_options"]
