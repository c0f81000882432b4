"""The steps both closed loops share (drmpc_verify.sim.steps): the OCP step with the candidate
(31) fallback, the interval record, Simpson weights and the buffered CasADi call; checked
against fakes and closed-form values."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from drmpc_verify.scenario import preset
from drmpc_verify.sim.steps import Buffered, Loop, Run, simpson_weights

SC = preset("paper-dob14")
N = SC.horizon.N


def _loop(K: int = 3) -> Loop:
    return Loop(
        scenario=SC,
        ocp=None,
        sig=None,
        constants=None,
        controller="drmpc",
        compensates=True,
        solver="fast",
        duration=K * SC.horizon.delta,
        K=K,
        substeps=4,
        compile=False,
        progress=None,
        t_wall0=0.0,
    )


def _plan(value: float, J: float) -> SimpleNamespace:
    return SimpleNamespace(
        u=np.full((N, 2), value), xi=np.full((N + 1, 3), value), J=J, success=True
    )


class _FakeOCP:
    """Succeeds at the steps listed, fails elsewhere; the candidate is recognisable."""

    def __init__(self, ok_steps: set[int]) -> None:
        self.ok, self.calls = ok_steps, []

    def solve(self, y, tk, warm=None):
        k = round(tk / SC.horizon.delta)
        self.calls.append(("solve", k, warm))
        if k in self.ok:
            sol = _plan(0.1 * (k + 1), J=float(k))
        else:
            sol = SimpleNamespace(success=False, J=np.nan)
        sol.status, sol.method, sol.iterations, sol.solve_time = f"s{k}", "m", k, 1e-3
        return sol

    def candidate_solution(self, plan, y, tk, status):
        self.calls.append(("candidate", status))
        return _plan(-1.0, J=99.0)


def test_solve_records_the_optimum_and_falls_back_on_the_candidate():
    run = Run(_loop(), build_time=0.0)
    ocp = _FakeOCP({0})
    y = np.zeros(3)
    assert run.solve(ocp, 0, y, 0.0)
    rec = run.rec
    assert rec["V"][0] == 0.0 and rec["success"][0] and not rec["cand"][0]
    np.testing.assert_array_equal(rec["u_star"][0], [0.1, 0.1])
    first = run.plan
    # step 1 fails: the candidate (31) from the plan of step 0, warm start from that plan
    assert run.solve(ocp, 1, y, SC.horizon.delta)
    assert ocp.calls[1] == ("solve", 1, first)
    assert ocp.calls[2] == ("candidate", "s1")
    assert rec["cand"][1] and rec["method"][1] == "candidate(31)" and not rec["success"][1]
    assert np.isnan(rec["V"][1]) and rec["J_plan"][1] == 99.0
    np.testing.assert_array_equal(rec["pred_u"][1], np.full((N, 2), -1.0))
    assert run.termination == "completed"


def test_a_failure_without_previous_plan_stops_the_run():
    run = Run(_loop(), build_time=0.0)
    assert not run.solve(_FakeOCP(set()), 0, np.zeros(3), 0.0)
    assert run.plan is None and run.k_done == 0
    assert run.termination.startswith("stopped at t = 0 s (step 0): the OCP has no solution (s0)")


def test_record_interval_counts_the_step_and_the_error_against_the_plan():
    run = Run(_loop(), build_time=0.0)
    run.solve(_FakeOCP({0}), 0, np.zeros(3), 0.0)
    run.record_interval(0, np.array([1.0, 2.0, 3.0]), int_e=0.5, int_res=0.25, max_e=0.75)
    assert run.k_done == 1
    np.testing.assert_array_equal(run.rec["p_fe"][0], [1.0 - 0.1, 2.0 - 0.1])
    assert (run.rec["int_e"][0], run.rec["int_res"][0], run.rec["max_e"][0]) == (0.5, 0.25, 0.75)
    assert np.isnan(run.rec["int_e"][1])


@pytest.mark.parametrize("n", [3, 5, 41])
def test_simpson_weights_integrate_a_cubic_exactly(n):
    a, b = 0.3, 1.7
    x = np.linspace(a, b, n)
    h = (b - a) / (n - 1)
    f = 2 * x**3 - x**2 + 0.5
    exact = 0.5 * (b**4 - a**4) - (b**3 - a**3) / 3 + 0.5 * (b - a)
    got = float(simpson_weights(n) @ f) * h / 3
    assert got == pytest.approx(exact, rel=1e-13, abs=0)


def test_buffered_call_reads_and_writes_the_bound_arrays():
    ca = pytest.importorskip("casadi")
    x = ca.SX.sym("x", 2)
    F = ca.Function("f", [x], [ca.vertcat(x[0] + x[1], x[0] * x[1]), ca.log(x[0])])
    call = Buffered(F)
    assert [a.size for a in call.args] == [2] and [r.size for r in call.res] == [2, 1]
    call.args[0][:] = [2.0, 3.0]
    assert call()
    np.testing.assert_array_equal(call.res[0], [5.0, 6.0])
    assert call.res[1][0] == pytest.approx(np.log(2.0), rel=1e-15)
    call.args[0][:] = [np.inf, 1.0]  # a non-finite first output is a failure
    assert not call()
