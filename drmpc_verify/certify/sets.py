"""Set solving in one variable for Sec. V: the sets of ``varrho`` in ``[0, a)`` (Problem 1,
(26)) or of ``eps`` ((28)) where a condition of the table holds (grid + bisection), their
intersections and gaps, and the 1-D maximin of the certificate's witness.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from drmpc_verify.certify.context import _Ctx
from drmpc_verify.certify.records import _flint
from drmpc_verify.certify.table import _Spec


# --------------------------------------------------------------------------- interval sets
def _mid_margin(cx: _Ctx, s: _Spec, v: float, e: float) -> float:
    arb = _flint().arb
    _, _, m = s.fn(cx, arb(v), arb(e))
    if not m.is_finite():
        return math.nan
    return float(m.mid())


def _solve_set(
    f: Callable[[float], float], lo: float, hi: float, strict: bool, n: int = 96
) -> list[list[float]]:
    """Union of intervals of ``[lo, hi)`` where ``f >= 0`` (``> 0`` if strict), by grid + bisection."""
    xs = np.linspace(lo, hi, n + 1)
    xs[-1] = math.nextafter(hi, -math.inf)
    vals = [f(float(x)) for x in xs]

    def ok(val: float) -> bool:
        return (val > 0 if strict else val >= 0) if math.isfinite(val) else False

    def bisect(x0: float, x1: float, ok0: bool) -> float:
        for _ in range(60):
            xm = 0.5 * (x0 + x1)
            if xm in (x0, x1):
                break
            if ok(f(xm)) == ok0:
                x0 = xm
            else:
                x1 = xm
        return 0.5 * (x0 + x1)

    out: list[list[float]] = []
    start = float(xs[0]) if ok(vals[0]) else None
    for i in range(1, len(xs)):
        o0, o1 = ok(vals[i - 1]), ok(vals[i])
        if o0 != o1:
            xb = bisect(float(xs[i - 1]), float(xs[i]), o0)
            if o1:
                start = xb
            else:
                out.append([start, xb])  # type: ignore[list-item]
                start = None
    if start is not None:
        out.append([start, float(xs[-1])])
    return out


def _intersect(a: list[list[float]], b: list[list[float]]) -> list[list[float]]:
    out = []
    for x0, x1 in a:
        for y0, y1 in b:
            lo, hi = max(x0, y0), min(x1, y1)
            if lo <= hi:
                out.append([lo, hi])
    return out


def _maximise(
    f: Callable[[float], float], lo: float, hi: float, n: int = 48
) -> tuple[float, float]:
    """Maximise a 1-D function on ``[lo, hi]``: grid, then golden-section around the best point.

    (The maximin of margins is a kink; the grid finds its bracket and the golden
    section refines it to ~1e-13 of the interval.)  Returns ``(x, f(x))``.
    """
    if hi <= lo:
        return lo, f(lo)
    xs = np.linspace(lo, hi, n + 1)
    vals = [f(float(x)) for x in xs]
    i = int(np.argmax(vals))
    x0 = float(xs[max(i - 1, 0)])
    x1 = float(xs[min(i + 1, n)])
    g = (math.sqrt(5.0) - 1.0) / 2.0
    c, d = x1 - g * (x1 - x0), x0 + g * (x1 - x0)
    fc, fd = f(c), f(d)
    for _ in range(70):
        if x1 - x0 <= 1e-13 * max(abs(hi - lo), 1e-300):
            break
        if fc >= fd:
            x1, d, fd = d, c, fc
            c = x1 - g * (x1 - x0)
            fc = f(c)
        else:
            x0, c, fc = c, d, fd
            d = x0 + g * (x1 - x0)
            fd = f(d)
    cand = [(float(xs[i]), vals[i]), (c, fc), (d, fd)]
    return max(cand, key=lambda t: t[1])


def _gap(A: list[list[float]], B: list[list[float]]) -> float | None:
    if not A or not B:
        return None
    best = math.inf
    for a0, a1 in A:
        for b0, b1 in B:
            best = min(best, max(b0 - a1, a0 - b1))
    return best
