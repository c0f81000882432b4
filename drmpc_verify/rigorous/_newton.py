"""Float guesses shared by the enclosures (no proof: every point they return is certified
in arb by the caller): a safeguarded Newton search of a local maximum.
"""

from __future__ import annotations

import math
from collections.abc import Callable

__all__: list[str] = []


def newton_max(
    fderivs: Callable[[float], tuple[float, float, float]],
    t: float,
    lo: float,
    hi: float,
    iters: int,
    converged: Callable[[float, float, float, float], bool],
) -> tuple[float, float, float]:
    """Safeguarded Newton search of a local maximum of ``f`` in ``[lo, hi]`` from ``t``.

    ``fderivs(t) = (f, f', f'')`` in floats; the bracket shrinks on the sign of ``f'``, and a
    bisection step replaces every Newton step that is not uphill-concave (``f'' >= 0``) or
    leaves the bracket.  Stops after ``iters`` steps or when ``converged(t, t_next, lo, hi)``.

    Returns
    -------
    (best_t, best_f, t_next) : tuple of float
        The best point evaluated and its value, and the next step proposed (not evaluated).
    """
    best_t, best_f = t, -math.inf
    for _ in range(iters):
        f, d1, d2 = fderivs(t)
        if f > best_f:
            best_t, best_f = t, f
        if d1 > 0:
            lo = t
        else:
            hi = t
        tn = t - d1 / d2 if d2 < 0 else 0.5 * (lo + hi)
        if not lo < tn < hi:
            tn = 0.5 * (lo + hi)
        if converged(t, tn, lo, hi):
            return best_t, best_f, tn
        t = tn
    return best_t, best_f, t
