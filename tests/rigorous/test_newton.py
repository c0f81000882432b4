"""rigorous/_newton.py: the safeguarded Newton search shared by the harmonic and transient
enclosures, checked against maxima known in closed form and SciPy's bounded search."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.optimize import minimize_scalar

from drmpc_verify.rigorous._newton import newton_max


def _cos_derivs(c: float):
    """``f = cos(t - c)``: its maximum in ``[c - 1, c + 1]`` is at ``c``."""

    def fd(t: float) -> tuple[float, float, float]:
        return math.cos(t - c), -math.sin(t - c), -math.cos(t - c)

    return fd


def _never(t: float, tn: float, lo: float, hi: float) -> bool:
    return False


@given(c=st.floats(-50.0, 50.0), start=st.floats(-0.9, 0.9))
def test_finds_the_closed_form_maximum(c: float, start: float) -> None:
    best_t, best_f, _ = newton_max(_cos_derivs(c), c + start, c - 1.0, c + 1.0, 60, _never)
    assert abs(best_t - c) <= 1e-7 * max(1.0, abs(c))
    assert best_f == pytest.approx(1.0, abs=1e-14)


def test_bisects_where_the_newton_step_is_not_concave() -> None:
    """``f = -(t^2 - 1)^2`` has ``f'' > 0`` near 0: the steps there are bisections of the
    bracket; the search still ends at a maximum (``t = +-1``), as SciPy's does."""

    def fd(t: float) -> tuple[float, float, float]:
        return -((t * t - 1) ** 2), -4 * t * (t * t - 1), -(12 * t * t - 4)

    best_t, best_f, _ = newton_max(fd, 0.1, 0.0, 2.0, 80, _never)
    ref = minimize_scalar(lambda t: (t * t - 1) ** 2, bounds=(0.0, 2.0), method="bounded")
    assert abs(best_t - ref.x) <= 1e-4
    assert best_f >= -ref.fun - 1e-12


def test_stops_when_converged_and_returns_the_next_step() -> None:
    """On ``f = -t^2`` the first Newton step from 0.5 lands on the maximum 0; there ``f' = 0``
    shrinks the bracket to ``[-1, 0]`` and the next steps are bisections (a Newton step onto the
    bracket's end is replaced): the search stops once the bracket is narrow, with the best
    point 0 and the next proposed step inside the last bracket."""
    calls: list[float] = []
    seen: list[tuple[float, float]] = []

    def fd(t: float) -> tuple[float, float, float]:
        calls.append(t)
        return -(t * t), -2 * t, -2.0

    def converged(t: float, tn: float, lo: float, hi: float) -> bool:
        seen.append((lo, hi))
        return hi - lo <= 1e-3

    best_t, best_f, t_next = newton_max(fd, 0.5, -1.0, 1.0, 40, converged)
    assert calls[:3] == [0.5, 0.0, -0.5]
    assert (best_t, best_f) == (0.0, 0.0)
    assert len(calls) < 40  # stopped by the predicate, not by the iteration budget
    lo, hi = seen[-1]
    assert hi - lo <= 1e-3 and lo < t_next < hi
