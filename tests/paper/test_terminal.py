"""Lemma 1 helpers: interval endpoints solve p k^2 - k + q = 0; terminal controller (13)."""

from __future__ import annotations

import math

import mpmath
import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from drmpc_verify.paper.kinematics import error_rhs_eq8
from drmpc_verify.paper.terminal import gain_interval, lambda_r, r_value, terminal_control
from tests.tolerances import MP_DPS, RTOL_FLOAT


@given(p=st.floats(1e-3, 10), q=st.floats(1e-3, 10))
def test_interval_endpoints_solve_quadratic(p, q):
    iv = gain_interval(p, q)
    if p * q >= 0.25:
        assert iv is None or 1 - 4 * p * q > 0  # float rounding right at 1/4
        return
    lo, hi = iv
    assert 0 < lo < hi
    with mpmath.workdps(MP_DPS):
        P, Q = mpmath.mpf(p), mpmath.mpf(q)
        for k in (lo, hi):
            K = mpmath.mpf(k)
            # residual relative to the size of the terms
            res = abs(P * K * K - K + Q) / (P * K * K + K + Q)
            assert res < 1e3 * RTOL_FLOAT
        mid = mpmath.mpf((lo + hi) / 2)
        assert P * mid * mid - mid + Q < 0


@given(x=st.floats(-1, 1), y=st.floats(-1, 1), th=st.floats(-3.1, 3.1), vr=st.floats(-1, 1))
def test_terminal_controller_gives_linear_decay(x, y, th, vr):
    # Under (13), (8) becomes x' = w y - k1 x, y' = -w x - k2 y (proof of Lemma 4).
    k1, k2, rho = 1.2, 0.7, 0.0267
    p = np.array([x, y])
    u = terminal_control(p, th, k1, k2, vr, rho)
    pd = error_rhs_eq8(p, th, u, vr, rho)
    w = u[1]
    assert np.allclose(pd, [w * y - k1 * x, -w * x - k2 * y], atol=1e-12 * (1 + abs(w)))
    # d/dt ||p||^2 = -2 (k1 x^2 + k2 y^2)
    assert math.isclose(2 * p @ pd, -2 * (k1 * x * x + k2 * y * y), abs_tol=1e-12 * (1 + abs(w)))


def test_r_readings_differ_as_expected():
    a, vr, k1, k2, v = 0.13, 0.015, 1.2, 1.2, 0.008
    lit = r_value(a, vr, k1, k2, v, "literal")
    tig = r_value(a, vr, k1, k2, v, "tightened")
    # tightened: (a - v - sqrt2 |vr|)/||k||; literal: (a - v)(1 - sqrt2|vr|/a)/||k||
    assert math.isclose(tig, (a - v - math.sqrt(2) * vr) / math.hypot(k1, k2), rel_tol=RTOL_FLOAT)
    assert math.isclose(
        lit - tig, v * lambda_r(a, vr, 0, "literal") / math.hypot(k1, k2), rel_tol=1e-9
    )
