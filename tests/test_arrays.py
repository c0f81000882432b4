"""drmpc_verify.arrays.readonly: a copy, read-only, of the requested dtype."""

from __future__ import annotations

import numpy as np
import pytest

from drmpc_verify.arrays import readonly


def test_readonly_copies_and_freezes():
    src = np.array([1, 2, 3])
    out = readonly(src)
    assert out.dtype == float and out.tolist() == [1.0, 2.0, 3.0]
    src[0] = 7
    assert out[0] == 1.0  # a copy, not a view
    with pytest.raises(ValueError, match="read-only"):
        out[0] = 5.0
    same = np.array([1.5, 2.5])
    assert readonly(same) is not same and not np.shares_memory(readonly(same), same)
    assert readonly([1, 0], dtype=bool).dtype == bool
