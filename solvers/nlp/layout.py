"""Named blocks of a flat vector: decision variables, parameters and constraints of the posture NLP."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass
class BlockLayout:
    """An ordered set of named blocks of a flat vector, e.g. "b" → slice(0, 3), "rleg.x1" → slice(12, 15)."""

    blocks: dict[str, slice] = field(default_factory=dict)
    size: int = 0

    def add(self, name: str, n: int) -> slice:
        if name in self.blocks:
            raise KeyError(f"block {name!r} added twice")
        sl = slice(self.size, self.size + n)
        self.blocks[name] = sl
        self.size += n
        return sl

    def __contains__(self, name: str) -> bool:
        return name in self.blocks

    def __getitem__(self, name: str) -> slice:
        return self.blocks[name]

    def names(self) -> list[str]:
        return list(self.blocks)

    def get(self, vector: np.ndarray, name: str) -> np.ndarray:
        return np.asarray(vector[self.blocks[name]], dtype=float)

    def put(self, vector: np.ndarray, name: str, value: np.ndarray) -> None:
        vector[self.blocks[name]] = np.asarray(value, dtype=float).reshape(-1)

    def rows(self, name: str) -> np.ndarray:
        """The indices of block `name` in the flat vector."""
        sl = self.blocks[name]
        return np.arange(sl.start, sl.stop)

    def memo(self, key: str, build: Callable[[BlockLayout], Any]) -> Any:
        """`build(self)`, computed once and kept on this layout under `key` (index tables of its blocks: a layout
        only grows while its NLP is built, so a table made for another size or block count is made again)."""
        cached = self.__dict__.get(f"_memo_{key}")
        if cached is None or cached[0] != (self.size, len(self.blocks)):
            cached = ((self.size, len(self.blocks)), build(self))
            self.__dict__[f"_memo_{key}"] = cached
        return cached[1]

    def to_dict(self) -> dict[str, list[int]]:
        return {k: [s.start, s.stop] for k, s in self.blocks.items()}
