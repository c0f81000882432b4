"""Cold starts (:mod:`drmpc_verify.mpc.coldstart`): the saturated terminal-controller guess
is dynamically consistent and inside the input set; from the paper's state the cold solve
reaches the same optimum as IPOPT from the plain guess, or reports Problem 1 infeasible with
the reason (a short horizon), in few iterations."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from drmpc_verify.certify.constants import problem1_constants
from drmpc_verify.paper.kinematics import follower_rhs
from drmpc_verify.paper.terminal import tightened_index
from drmpc_verify.scenario import preset

ca = pytest.importorskip("casadi")

from drmpc_verify.mpc import build_ocp  # noqa: E402
from drmpc_verify.mpc.backends import make_ipopt  # noqa: E402
from drmpc_verify.mpc.coldstart import saturated_terminal_rollout  # noqa: E402

ATOL_FLOW = 1e-10  # exact flow vs DOP853 (rtol 1e-12) over one 50 ms piece
ATOL_U0 = 1e-6  # two IPOPT solves (tol 1e-10 / 1e-12) of the same local optimum
SC = preset("paper-dob14")
VARRHO = 0.0083


def _ocp(N: int, tightening: str = "symmetric"):
    sc = SC.replace({"horizon.T": N * SC.horizon.delta, "reading.tightening": tightening})
    return sc, build_ocp(sc, problem1_constants(sc, varrho=VARRHO), solver="fast")


@pytest.mark.parametrize("tightening", ["symmetric", "shift"])
def test_guess_is_a_trajectory_of_7_inside_26(tightening):
    sc, ocp = _ocp(20, tightening)
    xi0 = np.array(sc.follower.pose0, float)
    U, X = saturated_terminal_rollout(ocp, xi0, 0.3)
    a, rho = sc.robot.a, sc.robot.rho
    idx = tightened_index(U, a, rho, VARRHO, tightening)
    assert np.all(idx <= 1.0 - 1e-3)  # strictly inside (26)
    assert np.any(idx > 0.98)  # and saturated somewhere: the initial error is large
    for j in range(U.shape[0]):
        sol = solve_ivp(
            lambda t, y, u=U[j]: follower_rhs(y, u, 0.0, rho),
            (0, sc.horizon.delta),
            X[j],
            method="DOP853",
            rtol=1e-12,
            atol=1e-14,
        )
        assert np.max(np.abs(sol.y[:, -1] - X[j + 1])) < ATOL_FLOW


def test_cold_solve_reaches_the_plain_guess_optimum_in_few_iterations():
    sc, ocp = _ocp(80)
    xi0 = np.array(sc.follower.pose0, float)
    sol = ocp.solve(xi0, 0.0)
    assert sol.success and sol.method == "ipopt-cold"
    assert sol.iterations <= 20
    # reference: tight IPOPT from the plain guess (x_j = xi0, u_j = 0)
    nlp, meta = ocp.prob.nlp()
    tight = make_ipopt(nlp, "tight")
    w0 = np.zeros(ocp._nw)
    for j in range(ocp.N + 1):
        w0[5 * j : 5 * j + 3] = xi0
    out = tight(x0=w0, p=np.r_[xi0, ocp.reference(0.0)], lbg=meta["lbg"], ubg=meta["ubg"])
    assert tight.stats()["success"]
    u_ref = np.array(out["x"]).ravel()[: 5 * ocp.N].reshape(ocp.N, 5)[:, 3:]
    assert np.max(np.abs(sol.u - u_ref)) < ATOL_U0
    assert sol.J == pytest.approx(float(out["f"]) / ocp.prob.sigma, rel=1e-8)


def test_short_horizon_is_reported_infeasible_with_the_reason():
    sc, ocp = _ocp(40)
    sol = ocp.solve(np.array(sc.follower.pose0, float), 0.0)
    assert not sol.success
    assert sol.method == "phase1"
    assert sol.status.startswith("infeasible") and "state(27)" in sol.status
    assert 0 < sol.iterations < 100
    # the reason holds up: a tight IPOPT from the plain guess agrees that there is no solution
    nlp, meta = ocp.prob.nlp()
    tight = make_ipopt(nlp, "cold")
    xi0 = np.array(sc.follower.pose0, float)
    w0 = np.zeros(ocp._nw)
    for j in range(ocp.N + 1):
        w0[5 * j : 5 * j + 3] = xi0
    tight(x0=w0, p=np.r_[xi0, ocp.reference(0.0)], lbg=meta["lbg"], ubg=meta["ubg"])
    assert tight.stats()["return_status"] == "Infeasible_Problem_Detected"


@pytest.mark.parametrize("name", ["dob14", "dob19", "nominal"])
def test_closed_loops_are_the_stored_ones(name):
    """The runs stored by the step-by-step monitors' reference (tests/data/monitor_runs/, written
    before the cold start changed) are reproduced: the first solve reaches the same optimum
    from the new guess, so the trajectories agree to the solvers' tolerance."""
    import importlib.util
    from pathlib import Path

    from drmpc_verify.sim import load_result, simulate

    data = Path(__file__).resolve().parents[1] / "data"
    spec = importlib.util.spec_from_file_location("_mkref", data / "make_monitor_reference.py")
    mk = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mk)
    old = load_result(data / "monitor_runs" / f"{name}.npz")
    new = simulate(mk.scenario_of(name), **mk.CASES[name][2])
    assert new.steps == old.steps and bool(np.all(new.solver_success))
    # the optimum at t0 is IPOPT's (tol 1e-10 on the scaled KKT conditions): two starts agree
    # to ~1e-7 in the inputs there (4e-8 measured); the difference of the applied input moves
    # the plant by ~1e-9 and the closed loop damps it (4e-11 after 2 s)
    du = np.max(np.abs(new.u_star - old.u_star), axis=1)
    assert du.max() < ATOL_U0 and du[-10:].max() < 1e-9
    assert np.max(np.abs(new.xi_f - old.xi_f)) < 1e-8
    np.testing.assert_allclose(new.V, old.V, rtol=1e-6, atol=1e-14)
    # and the monitors' verdicts on the new run are those of the stored report
    import gzip
    import json

    from drmpc_verify.monitors import monitor
    from drmpc_verify.monitors.records import MonitorReport

    blob = gzip.decompress((data / "monitor_runs" / f"{name}.monitors.json.gz").read_bytes())
    ref = MonitorReport.from_dict(json.loads(blob))
    got = monitor(new, scenario=mk.scenario_of(name))
    # (monitors registered since the reports were written are not compared)
    assert {n: got[n].verdict for n in ref.names} == {n: ref[n].verdict for n in ref.names}
