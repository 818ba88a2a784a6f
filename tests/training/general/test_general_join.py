"""Several general datasets train one model (`mol-env general train --data A --data B`): their rows joined in
order, counts summed, configs kept; data of another robot or universal layout cannot be joined."""

from __future__ import annotations

import numpy as np
import pytest

from training.errors import DatasetMismatchError
from training.general.data import GeneralData


def part(n: int, group: str, fingerprint: str = "coman-fp", config: dict | None = None) -> GeneralData:
    arrays = {"encoding": np.full((n, 2), float(n)), "group": np.array([group] * n)}
    meta = {"robot_fingerprint": fingerprint, "universal": {"v": 1}, "counts": {group: n}, "config": config or {}}
    return GeneralData(arrays, meta)


def test_parts_join_in_order_with_summed_counts() -> None:
    joined = GeneralData.concat([part(2, "pp_ff", config={"seed": 0}), part(3, "pp_ff", config={"seed": 1})])
    assert len(joined) == 5 and joined.arrays["encoding"][:, 0].tolist() == [2.0, 2.0, 3.0, 3.0, 3.0]
    assert joined.meta["counts"] == {"pp_ff": 5} and joined.meta["config"] == [{"seed": 0}, {"seed": 1}]
    assert GeneralData.concat([part(2, "pp_ff")]).meta == part(2, "pp_ff").meta  # one part is itself


def test_parts_of_another_robot_are_refused() -> None:
    with pytest.raises(DatasetMismatchError, match="robot_fingerprint"):
        GeneralData.concat([part(2, "pp_ff"), part(2, "pp_ff", fingerprint="g1-fp")])
