"""mpc.kkt: the KKT expressions both Newton solvers use, checked against independent
numbers (central differences of the stage Lagrangian evaluated in floats, the NCP function
evaluated by hand) and the convergence test on its edge cases."""

from __future__ import annotations

import numpy as np
import pytest

from drmpc_verify.certify.constants import problem1_constants
from drmpc_verify.scenario import preset

ca = pytest.importorskip("casadi")

from drmpc_verify.mpc import kkt  # noqa: E402
from drmpc_verify.mpc.problem import problem1  # noqa: E402

RTOL_FD = 1e-6  # central differences (step 1e-6) of a smooth function of size ~1
SC = preset("paper-dob14")
PROB = problem1(SC, problem1_constants(SC, varrho=0.0083))


def _stage_numbers(z, lam, lamn, mu, s, xr):
    """stat, H and the NCP residual of stage_kkt at a point (bounds: the problem's)."""
    nh = PROB.nh
    zs, ls, lns, ms = ca.SX.sym("z", 5), ca.SX.sym("l", 3), ca.SX.sym("ln", 3), ca.SX.sym("m", nh)
    ss, xrs = ca.SX.sym("s"), ca.SX.sym("xr", 3)
    lb, ub = kkt.clipped(PROB.lbh[:, 0]), kkt.clipped(PROB.ubh[:, 0])
    k = kkt.stage_kkt(PROB, zs, ls, lns, ms, ss, lb, ub, xrs)
    f = ca.Function("f", [zs, ls, lns, ms, ss, xrs], [k.stat, k.H, k.rows.ncp])
    return [
        np.array(o).ravel() if o.shape[1] == 1 else np.array(o) for o in f(z, lam, lamn, mu, s, xr)
    ]


def _lagrangian(z, lam, lamn, mu, s, xr):
    """sigma L + lam' x - lamn' F + mu' h, from the stage function alone (floats)."""
    F, L, h = PROB.stage(z[:3], z[3:], xr, s)
    return float(
        PROB.sigma * float(L) + lam @ z[:3] - lamn @ F.full().ravel() + mu @ h.full().ravel()
    )


def test_stage_stationarity_and_hessian_are_the_derivatives_of_the_lagrangian():
    rng = np.random.default_rng(3)
    z = np.r_[0.1, -0.2, 0.3, 0.05, 0.4] + 0.01 * rng.standard_normal(5)
    lam, lamn = rng.standard_normal(3), rng.standard_normal(3)
    mu, s, xr = rng.standard_normal(PROB.nh), 0.35, np.array([0.2, -0.1, 0.5])
    stat, H, _ = _stage_numbers(z, lam, lamn, mu, s, xr)
    eps = 1e-6
    grad = np.zeros(5)
    for i in range(5):
        e = np.zeros(5)
        e[i] = eps
        grad[i] = (
            _lagrangian(z + e, lam, lamn, mu, s, xr) - _lagrangian(z - e, lam, lamn, mu, s, xr)
        ) / (2 * eps)
    np.testing.assert_allclose(stat, grad, rtol=RTOL_FD, atol=RTOL_FD * np.abs(grad).max())
    # the Hessian: central differences of the stationarity itself
    Hfd = np.zeros((5, 5))
    for i in range(5):
        e = np.zeros(5)
        e[i] = eps
        Hfd[:, i] = (
            _stage_numbers(z + e, lam, lamn, mu, s, xr)[0]
            - _stage_numbers(z - e, lam, lamn, mu, s, xr)[0]
        ) / (2 * eps)
    np.testing.assert_allclose(H, Hfd, rtol=RTOL_FD, atol=RTOL_FD * np.abs(Hfd).max())
    np.testing.assert_array_equal(H, H.T)


@pytest.mark.parametrize(
    ("mu", "h", "active", "bnd", "ncp"),
    [
        (0.5, 1.2, 1.0, -0.2, 0.5 - (0.5 + 1.2 - 1.0)),  # above ub: active at ub
        (0.0, 0.3, 0.0, 0.0, 0.0),  # strictly inside, mu = 0: inactive, complementary
        (0.2, 0.3, 0.0, 0.0, 0.2),  # inside with mu > 0 but mu + h - ub < 0: inactive
        (-0.5, -1.4, 1.0, 0.4, -0.5 - (-0.5 - 1.4 + 1.0)),  # below lb: active at lb
    ],
)
def test_row_activity_is_the_active_set_of_the_ncp_function(mu, h, active, bnd, ncp):
    ms, hs = ca.SX.sym("mu"), ca.SX.sym("h")
    r = kkt.row_activity(ms, hs, ca.SX(-1.0), ca.SX(1.0))
    f = ca.Function("r", [ms, hs], [r.act, r.bnd, r.ncp, r.up, r.lo])
    act, b, n, up, lo = (float(o) for o in f(mu, h))
    assert (act, b) == pytest.approx((active, bnd), abs=1e-15)
    assert n == pytest.approx(ncp, abs=1e-15)
    assert act == max(up, lo) and not (up and lo)


def test_verdict_edge_cases():
    assert kkt.verdict(1e-10, 1.0, 0, 1e-10, 10) == "converged"  # <= tol converges
    assert kkt.verdict(2e-10, 1.0, 3, 1e-10, 10) is None
    assert kkt.verdict(2e-10, 1.0, 10, 1e-10, 10) == "max_iter"
    assert kkt.verdict(1e6 + 1, 0.5, 1, 1e-10, 10) == "diverged"  # growth over max(r0, 1)
    assert kkt.verdict(1e6, 0.5, 1, 1e-10, 10) is None
    assert kkt.verdict(3e6 + 1, 3.0, 1, 1e-10, 10) == "diverged"
