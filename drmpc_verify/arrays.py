"""Arrays held by result records: copied and made read-only (results are values).

:func:`readonly` is what :class:`~drmpc_verify.mpc.ocp.OCPSolution`,
:class:`~drmpc_verify.sim.SimulationResult` and the monitors' records store.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["readonly"]


def readonly(a: Any, dtype: Any = float) -> np.ndarray:
    """A read-only copy of ``a`` as an array of ``dtype`` (default float)."""
    out = np.array(a, dtype=dtype)
    out.setflags(write=False)
    return out
