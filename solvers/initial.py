"""Compatibility shim: the vector model's initial guesses live in `solvers.vector.initial`."""

from __future__ import annotations

from solvers.vector.initial import random_initial_guess, vector_from_solution

__all__ = ["random_initial_guess", "vector_from_solution"]
