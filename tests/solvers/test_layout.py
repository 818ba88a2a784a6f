"""`solvers.nlp.layout.BlockLayout`: block rows, and tables kept on a layout until it grows."""

from __future__ import annotations

import numpy as np

from solvers.nlp.layout import BlockLayout


def test_rows_are_the_blocks_indices():
    V = BlockLayout()
    V.add("b", 3)
    V.add("e1", 3)
    assert np.array_equal(V.rows("e1"), [3, 4, 5])
    x = np.arange(6.0)
    assert np.array_equal(x[V.rows("b")], V.get(x, "b"))


def test_memo_builds_once_and_again_after_the_layout_grows():
    V = BlockLayout()
    V.add("b", 3)
    calls = []

    def build(layout: BlockLayout) -> int:
        calls.append(layout.size)
        return layout.size

    assert V.memo("size", build) == 3 and V.memo("size", build) == 3
    assert calls == [3]
    V.add("e1", 3)
    assert V.memo("size", build) == 6 and calls == [3, 6]
    assert V.memo("other", build) == 6 and calls == [3, 6, 6]  # one table per key
    W = BlockLayout()
    W.add("b", 3)
    assert W.memo("size", build) == 3 and calls == [3, 6, 6, 3]  # kept per layout object
