"""The Riccati-factorised Newton solver (mpc.riccati, solver "fast") against the sparse-QR
one (mpc.ssn, solver "ssn", the "fast" solver before the recursion):
the same Newton step on the same point, the same converged solutions from warm starts at
random states, the same closed loops on both presets, and the fallback where the
recursion does not apply."""

from __future__ import annotations

import numpy as np
import pytest

from drmpc_verify.certify.constants import problem1_constants
from drmpc_verify.scenario import preset

ca = pytest.importorskip("casadi")

from drmpc_verify.mpc import build_ocp  # noqa: E402
from drmpc_verify.mpc.riccati import RiccatiSolver  # noqa: E402
from drmpc_verify.mpc.solvers.riccati import ssn_solver  # noqa: E402
from drmpc_verify.sim import simulate  # noqa: E402

ATOL_U = 1e-8  # inputs: Riccati vs sparse QR (both converged to a KKT residual of 1e-10)
ATOL_STEP = 1e-9  # one Newton step: the same linear system solved two ways

VARRHO14 = 0.0083
VARRHO19 = 0.00845
SC14 = preset("paper-dob14")
SC19 = preset("paper-dob19").with_reading(lambda_r="tightened")
CASES = {"dob14": (SC14, VARRHO14), "dob19": (SC19, VARRHO19)}


@pytest.fixture(scope="module", params=sorted(CASES))
def ocp(request):
    sc, vr = CASES[request.param]
    return build_ocp(sc, problem1_constants(sc, varrho=vr), solver="fast")


def _walk(ocp, k_end, rng, scale):
    """Nominal closed loop to t_k with a perturbed state at each step; yields warm data."""
    x = np.array(ocp.scenario.follower.pose0, dtype=float)
    sol = ocp.solve(x, 0.0)
    assert sol.success
    for k in range(1, k_end + 1):
        x = np.array(sol.xi[1]) + scale * rng.standard_normal(3) * np.array([1.0, 1.0, 10.0])
        t = k * ocp.delta
        yield k, x, t, ocp._shift(sol, x, t)
        sol = ocp.solve(x, t, warm=sol)
        assert sol.success, sol.status


def test_one_newton_step_equals_the_sparse_qr_step(ocp):
    """The recursion solves the same KKT system as ssn's assembled matrix (QR)."""
    rng = np.random.default_rng(1)
    ssn, ric = ssn_solver(ocp), ocp.riccati
    n_active = 0
    for _k, x, t, wd in _walk(ocp, 12, rng, 1e-3):
        xr = ocp.reference(t)
        ins = [wd["Z"], wd["XN"], wd["LAM"], wd["MU"], wd["MUN"], x, xr]
        a = [np.array(v) for v in ssn._step(*ins)]
        b, _ = ric.step(*ins)
        for va, vb in zip(a, b, strict=True):
            va, vb = va.reshape(vb.shape), np.asarray(vb)
            np.testing.assert_allclose(vb, va, rtol=0, atol=ATOL_STEP * max(1.0, np.abs(va).max()))
        n_active += int(np.sum(np.abs(a[3]) > 0))
    assert n_active > 0  # some rows were active: the masked rows were exercised


@pytest.mark.parametrize("scale", [1e-4, 3e-3])
def test_warm_solves_agree_with_ssn_at_random_states(ocp, scale):
    rng = np.random.default_rng(7)
    n = 0
    for _k, x, t, wd in _walk(ocp, 25, rng, scale):
        xr = ocp.reference(t)
        args = (wd["Z"], wd["XN"], wd["LAM"], wd["MU"], wd["MUN"], x, xr)
        a = ssn_solver(ocp).solve(*args)
        b = ocp.riccati.solve(*args)
        if not a.converged:
            continue
        assert b.converged, b.status
        assert max(b.residual) <= ocp.riccati.tol
        np.testing.assert_allclose(b.Z[3:], a.Z[3:], rtol=0, atol=ATOL_U)
        np.testing.assert_allclose(b.Z[:3], a.Z[:3], rtol=0, atol=ATOL_U)
        assert b.J == pytest.approx(a.J, rel=1e-8, abs=1e-14)
        n += 1
    assert n >= 20


def test_solver_names():
    ocp = build_ocp(SC14, problem1_constants(SC14, varrho=VARRHO14), solver="ssn")
    assert ocp.riccati is None and ocp.newton is not None
    fast = build_ocp(SC14, problem1_constants(SC14, varrho=VARRHO14))
    assert fast.riccati is not None and fast.newton is None  # ssn: built on first use
    assert ssn_solver(fast) is ssn_solver(fast) is fast.newton


def test_an_active_state_row_at_stage_0_is_refused_and_the_solve_falls_back():
    """x_0 is fixed: an active pure state row there is outside the recursion (and makes
    ssn's KKT matrix singular): the Riccati solver says so, the OCP falls back."""
    ocp = build_ocp(SC14, problem1_constants(SC14, varrho=VARRHO14), solver="riccati")
    x = np.array(SC14.follower.pose0, dtype=float)
    s0 = ocp.solve(x, 0.0)
    x1 = np.array(s0.xi[1])
    wd = ocp._shift(s0, x1, ocp.delta)
    MU = wd["MU"].copy()
    MU[2, 0] = 5.0  # mu + h - ub = 5 + 0 - 1 > 0: row (27) at j = 0 taken as active
    res = ocp.riccati.solve(wd["Z"], wd["XN"], wd["LAM"], MU, wd["MUN"], x1, ocp.reference(0.05))
    assert not res.converged and res.status == "active state row at stage 0"
    s1 = ocp.solve(x1, ocp.delta, warm=s0)  # the ordinary warm start takes Riccati
    assert s1.success and s1.status == "Newton (Riccati): converged"
    # a Riccati failure inside OCP.solve: the step is redone with ssn's sparse QR
    ocp.riccati.max_iter = 0
    try:
        s2 = ocp.solve(x1, ocp.delta, warm=s0)
    finally:
        ocp.riccati.max_iter = 10
    assert s2.success and s2.method == "newton"
    assert s2.status == "Newton (Riccati: max_iter; sparse QR): converged"
    np.testing.assert_allclose(s2.u, s1.u, rtol=0, atol=ATOL_U)


def test_riccati_without_compilation_gives_the_same_step():
    ocp = build_ocp(SC14, problem1_constants(SC14, varrho=VARRHO14), solver="riccati")
    vm = RiccatiSolver(ocp.prob, compile=False)
    assert vm.compiled == "disabled" and ocp.riccati.compiled in ("cached", "compiled")
    x = np.array(SC14.follower.pose0, dtype=float)
    s0 = ocp.solve(x, 0.0)
    wd = ocp._shift(s0, np.array(s0.xi[1]), ocp.delta)
    ins = [wd["Z"], wd["XN"], wd["LAM"], wd["MU"], wd["MUN"], np.array(s0.xi[1])]
    ins.append(ocp.reference(ocp.delta))
    (wa, ia), (wb, ib) = ocp.riccati.step(*ins), vm.step(*ins)
    for va, vb in zip([*wa, ia], [*wb, ib], strict=True):
        np.testing.assert_allclose(vb, va, rtol=0, atol=1e-12)


def _closed_loops_agree(sc, vr, duration):
    a = simulate(sc, duration=duration, varrho=vr, solver="ssn")
    b = simulate(sc, duration=duration, varrho=vr, solver="fast")
    assert set(a.solver_status[1:]) == {"Newton: converged"}  # no Riccati in "ssn"
    assert a.steps == b.steps and b.summary().all_solves_succeeded
    assert set(b.method[1:]) == {"newton"}
    assert (b.solver_status[1:] == "Newton (Riccati): converged").mean() >= 0.99
    np.testing.assert_allclose(b.u_applied, a.u_applied, rtol=0, atol=ATOL_U)
    np.testing.assert_allclose(b.u_star, a.u_star, rtol=0, atol=ATOL_U)
    np.testing.assert_allclose(b.xi_f, a.xi_f, rtol=0, atol=ATOL_U)


@pytest.mark.parametrize("case", sorted(CASES))
def test_short_closed_loops_agree_with_the_sparse_qr_solver(case):
    sc, vr = CASES[case]
    _closed_loops_agree(sc, vr, 3.0)


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(CASES))
def test_full_closed_loops_agree_with_the_sparse_qr_solver(case):
    sc, vr = CASES[case]
    _closed_loops_agree(sc, vr, None)


@pytest.mark.parametrize("controller", ["robust", "nominal"])
def test_other_chain_controllers_take_the_recursion_too(controller):
    sc, vr = CASES["dob14"]
    a = simulate(sc, controller=controller, duration=1.0, varrho=vr, solver="ssn")
    b = simulate(sc, controller=controller, duration=1.0, varrho=vr, solver="fast")
    assert (b.solver_status[1:] == "Newton (Riccati): converged").all()
    np.testing.assert_allclose(b.u_applied, a.u_applied, rtol=0, atol=ATOL_U)


@pytest.mark.parametrize(
    "opts", [{"state_constraint": "substeps"}, {"integrator": "rk4", "substeps": 4}]
)
def test_other_transcriptions_take_the_recursion_too(opts):
    sc, vr = CASES["dob14"]
    a = simulate(sc, duration=1.0, varrho=vr, solver="ssn", ocp_options=opts)
    b = simulate(sc, duration=1.0, varrho=vr, solver="fast", ocp_options=opts)
    assert (b.solver_status[1:] == "Newton (Riccati): converged").all()
    np.testing.assert_allclose(b.u_applied, a.u_applied, rtol=0, atol=ATOL_U)
