"""The equation-consistency checks (``consistency.*``) without CasADi: the complex-step
derivatives against derivatives written out by hand, checks that can fail, and verdicts that are
never ``holds`` (they are floating-point checks)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drmpc_verify.certify.consistency import (
    _eq6_residual,
    _eq20_residuals,
    complex_step,
    complex_step_jacobian,
    consistency_checks,
)
from drmpc_verify.paper.kinematics import rotation
from drmpc_verify.paper.observers import exosystem_W
from drmpc_verify.paper.observers.dob14 import ell1, q1
from drmpc_verify.paper.observers.dob19 import ell2, q2
from drmpc_verify.scenario import preset

RNG = np.random.default_rng(11)


@pytest.mark.parametrize("L1", [0.5, 15.0, 1e4])
def test_complex_step_jacobian_of_q1_is_the_written_out_l1(L1):
    for _ in range(20):
        xi = RNG.uniform(-3, 3, 3)
        got = complex_step_jacobian(lambda x: q1(x, L1), xi)
        want = ell1(xi, L1)  # (16), written out by hand
        assert np.allclose(got, want, rtol=4e-16, atol=4e-16 * L1 * 4), (got, want)


def test_complex_step_jacobian_of_q2_is_the_written_out_l2():
    L = np.array([3.0, -1.5, 0.25, 7.0])
    for _ in range(20):
        xi = RNG.uniform(-3, 3, 3)
        got = complex_step_jacobian(lambda x: q2(x, L), xi)
        assert got.shape == (4, 3)
        assert np.allclose(got, ell2(xi, L), rtol=1e-15, atol=1e-14)


def test_complex_step_directional_derivative_of_the_rotation():
    # d/dt R(theta(t)) p = R'(theta) p theta', R' written out
    for _ in range(10):
        th, p, w = RNG.uniform(-3, 3), RNG.uniform(-1, 1, 2), RNG.uniform(-2, 2)
        got = complex_step(lambda s, p=p: rotation(s[0], "body") @ p, np.array([th]), np.array([w]))
        c, s = math.cos(th), math.sin(th)
        want = np.array([[-s, c], [-c, -s]]) @ p * w
        assert np.allclose(got, want, rtol=0, atol=1e-15)


def test_a_wrong_equation_gives_a_large_residual():
    pts = [RNG.uniform(-1, 1, 12) for _ in range(10)]
    rho = preset("paper-dob19").robot.rho
    assert _eq6_residual(pts, rho, "body", -1.0) < 1e-14  # (6) with R^T, -[d_v, 0]
    assert _eq6_residual(pts, rho, "printed", 1.0) > 0.1  # (6) as printed does not follow
    assert _eq6_residual(pts, rho, "body", 1.0) > 0.1  # the printed sign of d_v is wrong
    # (20) and (22) at a DOB (19) with one frequency: both follow
    W = exosystem_W((0.5,))
    C, L = np.array([1.0, 0.0]), np.array([2.0, 1.5])
    r20, r22 = _eq20_residuals(RNG.uniform(-1, 1, 9), W, C, L, rho)
    assert max(r20, r22) < 1e-13


@pytest.mark.parametrize("name", ["paper-dob14", "paper-dob19"])
def test_consistency_checks_are_float_checks_that_never_hold(name):
    checks = consistency_checks(preset(name))
    assert [c.id for c in checks] == [
        "consistency.eq6",
        "consistency.eq15",
        "consistency.eq20",
        "consistency.matched",
    ]
    for c in checks:
        assert c.method == "float" and c.verdict == "inconclusive", (c.id, c.verdict)
        assert 0 <= c.lhs <= c.rhs / 100, (c.id, c.lhs, c.rhs)  # far below the tolerance
    assert "consistent: body R^T, -R B2 d_v" in checks[0].statement
