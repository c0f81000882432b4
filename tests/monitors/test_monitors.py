"""Monitor math on synthetic data: rollouts against an ODE solver, bounds against direct
computation, and the report machinery (failure detection, first failure time, round trip).

The closed-loop tests use a synthetic run (the "optimizer" is the terminal controller (13)
held piecewise constant, the plant is integrated exactly, the estimation error is chosen), so
that every monitor can be checked without the OCP.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.integrate import quad, solve_ivp

from drmpc_verify.certify.constants import problem1_constants
from drmpc_verify.monitors import core as M
from drmpc_verify.paper.kinematics import follower_rhs
from drmpc_verify.paper.terminal import terminal_control
from drmpc_verify.scenario import preset
from tests.tolerances import ATOL_ODE, RTOL_CROSS, RTOL_FLOAT

SC = preset("paper-dob14").replace(
    {
        "disturbance": {"model": "bounded", "eta": 0.003, "rate_bound": 0.01},
        "design": {},
        "reading.tightening": "symmetric",
        "reading.lambda_r": "tightened",
    }
)


# --------------------------------------------------------------------------- rollouts
@given(
    v=st.floats(-0.13, 0.13),
    w=st.floats(-4.8, 4.8),
    th=st.floats(-3.1, 3.1),
    dv=st.floats(-0.01, 0.01),
)
def test_zoh_rollout_matches_ode(v, w, th, dv):
    xi0 = np.array([0.2, -0.1, th])
    rho = SC.robot.rho
    exact = M._zoh_state(xi0, v, w, 0.05, rho, dv)
    sol = solve_ivp(
        lambda t, y: follower_rhs(y, (v, w), dv, rho), (0, 0.05), xi0, rtol=1e-12, atol=1e-14
    )
    assert np.max(np.abs(sol.y[:, -1] - exact)) < ATOL_ODE


def test_zoh_rollout_small_w_branch_is_continuous():
    xi0 = np.array([0.0, 0.0, 0.3])
    a = M._zoh_state(xi0, 0.1, 1e-9, 0.05, 0.0267)
    b = M._zoh_state(xi0, 0.1, 1e-5, 0.05, 0.0267)
    assert np.max(np.abs(a - b)) < 1e-6


def test_stage_cost_matches_quadrature():
    rng = np.random.default_rng(1)
    u = np.column_stack([rng.uniform(-0.1, 0.1, 4), rng.uniform(-3, 3, 4)])
    xi0 = np.array([0.2, -0.2, -math.pi / 2])
    total, qpart = M.stage_cost_exact(SC, xi0, u, 0.3)
    rho, vr = SC.robot.rho, SC.reference.vr
    Q, P = np.array(SC.weights.Q), np.array(SC.weights.P)
    xs = M.rollout_zoh(xi0, u, 0.05, rho)

    def L(s, j, only_q):
        xi = M._zoh_state(xs[j], u[j, 0], u[j, 1], s, rho)
        p, th = M._err(xi, M._ref(SC, 0.3 + 0.05 * j + s))
        urf = np.array([-u[j, 0] + vr * math.cos(th[0]), -rho * u[j, 1] + vr * math.sin(th[0])])
        return float(p[0] ** 2 @ Q) + (0.0 if only_q else float(urf**2 @ P))

    for j in range(4):
        ref_t = quad(L, 0, 0.05, args=(j, False), epsabs=1e-15, epsrel=1e-13)[0]
        ref_q = quad(L, 0, 0.05, args=(j, True), epsabs=1e-15, epsrel=1e-13)[0]
        assert total[j] == pytest.approx(ref_t, rel=RTOL_CROSS)
        assert qpart[j] == pytest.approx(ref_q, rel=RTOL_CROSS)


def test_terminal_rollout_matches_ode_and_contracts():
    xi0 = np.array([0.03, -0.02, 0.9])
    tr = M.rollout_terminal(SC, xi0, 1.0, 0.05, substeps=32)
    k1, k2, vr, rho = SC.terminal.k1, SC.terminal.k2, SC.reference.vr, SC.robot.rho

    def f(t, xi):
        p, th = M._err(xi, M._ref(SC, t))
        u = terminal_control(p[0], th[0], k1, k2, vr, rho)
        return follower_rhs(xi, u, 0.0, rho)

    sol = solve_ivp(f, (1.0, 1.05), xi0, rtol=1e-12, atol=1e-14)
    assert np.max(np.abs(sol.y[:, -1] - tr.xi[-1])) < ATOL_ODE
    # Lemma 4's proof: ||p|| decays at least like e^{-k t}
    n0, n1 = np.linalg.norm(tr.p[0]), np.linalg.norm(tr.p[-1])
    assert n1 <= n0 * math.exp(-SC.terminal.k_min * 0.05) * (1 + 1e-9)


# --------------------------------------------------------------------------- bounds
def test_bound_49_is_the_sum_of_45_47_48():
    kw = dict(a=0.13, T=4.0, delta=0.05, r=0.06, q2=0.2)
    I = np.array([0.0, 1e-4, 3e-4])
    s = np.array([1e-6, 2e-6, 0.0])
    tot = M.bound_49(I, s, eps=0.059, **kw)
    parts = -s + M.bound_47(I, a=0.13, T=4.0, eps=0.059, r=0.06) + M.bound_45(I, **kw)
    np.testing.assert_allclose(tot, parts, rtol=RTOL_FLOAT)
    # by hand at I = 1e-4
    E = math.exp(0.52 * 2) - math.exp(2 * 0.13 * 0.05)
    by_hand = (
        -2e-6
        + 0.5 * math.exp(0.52) * 0.119 * 1e-4
        + 2 * 0.2 * 0.06 / (math.sqrt(2) * 0.13) * 1e-4 * math.sqrt(16 / 0.05 - 4) * math.sqrt(E)
        + 0.2 / 0.26 * 1e-8 * E
    )
    assert tot[1] == pytest.approx(by_hand, rel=RTOL_FLOAT * 10)


def test_q_readings():
    assert M._q2((0.2, 0.1), "sqrt") == 0.2
    assert M._q2((0.2, 0.1), "max") == pytest.approx(0.04, rel=RTOL_FLOAT)
    with pytest.raises(ValueError, match="q_reading"):
        M._q2((0.2, 0.1), "other")


def test_sound_q_reading_bounds_the_weighted_norm():
    # ||x||_Q^2 <= q^2 ||x||^2 holds with q^2 = max(Q) and fails with q = max(Q) when max(Q) < 1
    x = np.array([1.0, 0.0])
    Q = np.array([0.2, 0.1])
    assert x**2 @ Q <= M._q2(Q, "sqrt") * (x @ x)
    assert x**2 @ Q > M._q2(Q, "max") * (x @ x)


@given(
    L1=st.floats(1.0, 30.0), A=st.floats(1e-4, 5e-3), c=st.floats(0.1, 5.0), phi=st.floats(0, 6.28)
)
def test_dob14_iss_bound_dominates_the_exact_error(L1, A, c, phi):
    # e' = d' - L1 e with d = A sin(c t + phi), e(0) = d(0): solve exactly, compare to the bound
    t = np.linspace(0, 3, 301)
    sol = solve_ivp(
        lambda s, e: [A * c * math.cos(c * s + phi) - L1 * e[0]],
        (0, 3),
        [A * math.sin(phi)],
        t_eval=t,
        rtol=1e-11,
        atol=1e-14,
    )
    bound = M.dob14_iss_bound(t, A * math.sin(phi), A * c, L1)
    assert np.all(np.abs(sol.y[0]) <= bound + 1e-12)


def test_dob19_transient_bound_is_attained_and_dominates():
    from scipy.linalg import expm

    from drmpc_verify.paper.observers import design_observer

    obs = design_observer(preset("paper-dob19").observer)
    A, C = obs.A_err, np.asarray(obs.C)
    rng = np.random.default_rng(3)
    ts = np.array([0.0, 0.3, 1.0, 2.5])
    b = M.dob19_transient_bound(ts, A, C, 1.0)
    for i, t in enumerate(ts):
        row = C @ expm(A * t)
        # attained by e0 = row / ||row|| ...
        assert abs(row @ (row / np.linalg.norm(row))) == pytest.approx(b[i], rel=RTOL_CROSS)
        # ... and dominates every other unit e0
        for _ in range(20):
            e0 = rng.normal(size=4)
            e0 /= np.linalg.norm(e0)
            assert abs(row @ e0) <= b[i] * (1 + RTOL_FLOAT)


def test_rate_sup_upper():
    d14 = preset("paper-dob14")
    assert M.rate_sup_upper(d14) == pytest.approx(0.0024 * 2.5 + 0.0019 * 1.25, rel=RTOL_FLOAT)
    assert M.rate_sup_upper(SC) == 0.01
    c = SC.replace({"disturbance": {"model": "constant", "eta": 0.003, "value": 0.001}})
    assert M.rate_sup_upper(c) == 0.0


# --------------------------------------------------------------------------- traces
def test_trace_failure_detection():
    tr = M.MonitorTrace.build(
        name="x",
        reference="(0)",
        statement="s",
        kind="proof",
        t=[0, 1, 2, 3, 4],
        lhs=[0, 2, 0.5, 3, np.nan],
        rhs=1.0,
        tol=0.1,
    )
    assert tr.ever_failed
    assert tr.first_failure_time == 1.0
    assert tr.worst_margin == -2.0 and tr.worst_time == 3.0
    assert tr.n_evaluated == 4
    assert list(tr.failed) == [False, True, False, True, False]
    assert tr.verdict == "fails"
    ok = M.MonitorTrace.build(
        name="y",
        reference="",
        statement="",
        kind="proof",
        t=[0, 1],
        lhs=[1.05, 0.0],
        rhs=1.0,
        tol=0.1,
    )
    assert not ok.ever_failed and ok.first_failure_time is None and ok.verdict == "holds"
    none = M.MonitorTrace.build(
        name="z", reference="", statement="", kind="proof", t=[0], lhs=[np.nan], rhs=1.0
    )
    assert none.verdict == "inconclusive" and math.isnan(none.worst_margin)


def test_strict_trace_fails_on_equality():
    tr = M.MonitorTrace.build(
        name="s",
        reference="",
        statement="",
        kind="stronger",
        t=[0, 1],
        lhs=[-1.0, 0.0],
        rhs=0.0,
        strict=True,
    )
    assert tr.ever_failed and tr.first_failure_time == 1.0


def test_trace_arrays_are_read_only():
    tr = M.MonitorTrace.build(
        name="x", reference="", statement="", kind="proof", t=[0, 1], lhs=[0, 0], rhs=1.0
    )
    with pytest.raises(ValueError):
        tr.margin[0] = 5.0


# --------------------------------------------------------------------------- synthetic run
def synthetic_run(sc, *, K=12, e_amp=0.002, bad_input_step=None, dhat=0.0):
    """A closed loop whose 'optimizer' holds (13) piecewise constant along its own prediction."""
    N, delta, rho = sc.horizon.N, sc.horizon.delta, sc.robot.rho
    k1, k2, vr = sc.terminal.k1, sc.terminal.k2, sc.reference.vr
    xi = [np.array([0.02, -0.01, sc.reference.pose0[2] + 0.1])]
    xi[0][:2] += np.array(sc.reference.pose0[:2])
    t = delta * np.arange(K)
    u_opt = np.zeros((K, N, 2))
    V = np.zeros(K)
    ua = np.zeros((K, 2))
    e_dv = np.zeros(K)
    for k in range(K):
        x = xi[k].copy()
        for j in range(N):
            p, th = M._err(x, M._ref(sc, t[k] + j * delta))
            u_opt[k, j] = terminal_control(p[0], th[0], k1, k2, vr, rho)
            x = M._zoh_state(x, u_opt[k, j, 0], u_opt[k, j, 1], delta, rho)
        V[k] = M.cost_exact(sc, xi[k], u_opt[k], t[k])
        e_dv[k] = e_amp * math.sin(3.0 * k)
        ua[k] = u_opt[k, 0] - np.array([dhat, 0.0])
        if k == bad_input_step:
            ua[k] = np.array([sc.robot.a * 1.2, 0.0])
        # plant: v + d = u_applied_v + d = u*_v + e_dv (matched); e_dv constant over the step
        xi.append(M._zoh_state(xi[k], u_opt[k, 0, 0], u_opt[k, 0, 1], delta, rho, e_dv[k]))
    return M.RunData(
        t=t,
        xi=np.array(xi),
        u_opt=u_opt,
        V=V,
        success=np.ones(K, bool),
        u_applied=ua,
        dhat=np.full(K, dhat),
        e_dv=e_dv,
        I_e=np.abs(e_dv) * delta,
        max_edv=np.abs(e_dv),
    )


@pytest.fixture(scope="module")
def fast_sc():
    return SC.replace({"horizon.T": 1.0, "horizon.delta": 0.1, "simulation.duration": 1.0})


def test_synthetic_run_monitors(fast_sc):
    pc = problem1_constants(fast_sc)
    run = synthetic_run(fast_sc)
    rep = M.monitor(run, scenario=fast_sc)
    # quadrature error is zero: V was computed exactly
    np.testing.assert_allclose(rep.series["quad_err"], 0.0, atol=1e-15)
    # (34) holds with room: theta is unaffected by a matched disturbance, so the gap is
    # |e int B2(theta)| = |e| delta sinc(w delta / 2) <= I_e
    tr = rep["lemma3.eq34"]
    assert not tr.ever_failed
    w = run.u_opt[:, 0, 1]
    np.testing.assert_allclose(
        tr.lhs, np.abs(run.e_dv) * 0.1 * np.sinc(w * 0.05 / np.pi), rtol=1e-9, atol=1e-15
    )
    # (35) measured: the deviation at t_k + T is <= e^{aT} I_e
    assert not rep["lemma3.eq35"].ever_failed
    # (41) holds for the continuous (13)
    assert not rep["lemma4.eq41"].ever_failed
    assert not rep["remark2.applied_in_U"].ever_failed
    assert rep.settings["varrho"] == pytest.approx(pc.varrho, rel=RTOL_FLOAT)
    # the candidate's inputs equal the previous optimum's tail
    cand = M.candidate_31(
        fast_sc, run.xi[1], 0.1, run.u_opt[0], varrho=pc.varrho, eps=pc.eps, r=pc.r
    )
    np.testing.assert_array_equal(cand.u_tail, run.u_opt[0, 1:])


def test_synthetic_run_without_disturbance_reproduces_the_prediction(fast_sc):
    pc = problem1_constants(fast_sc)
    run = synthetic_run(fast_sc, e_amp=0.0)
    rep = M.monitor(run, scenario=fast_sc)
    np.testing.assert_allclose(rep["lemma3.eq34"].lhs, 0.0, atol=1e-15)
    # with e_dv = 0 the candidate's tail is the previous prediction: (35) holds with equality
    tr = rep["lemma3.eq35"]
    np.testing.assert_allclose(tr.lhs, tr.rhs, rtol=1e-12, atol=1e-15)
    assert rep.settings["eps"] == pytest.approx(pc.eps, rel=RTOL_FLOAT)


def test_injected_input_violation_is_reported_at_its_time(fast_sc):
    run = synthetic_run(fast_sc, bad_input_step=5)
    rep = M.monitor(run, scenario=fast_sc)
    tr = rep["remark2.applied_in_U"]
    assert tr.ever_failed
    assert tr.first_failure_time == pytest.approx(0.5, rel=RTOL_FLOAT)
    assert tr.worst_margin == pytest.approx(-0.2, rel=1e-9)
    assert "remark2.applied_in_U" in rep.summary()["failed"]


def test_dhat_monitor_detects_large_estimate(fast_sc):
    pc = problem1_constants(fast_sc)
    run = synthetic_run(fast_sc, dhat=2 * pc.varrho)
    rep = M.monitor(run, scenario=fast_sc)
    assert rep["stronger.dhat_within_varrho"].ever_failed
    assert rep["stronger.dhat_within_varrho"].worst_margin == pytest.approx(-pc.varrho, rel=1e-9)


def test_value_decrease_monitor_uses_quadrature_tolerance(fast_sc):
    run = synthetic_run(fast_sc)
    # perturb the recorded values by a known 'quadrature error'
    V = run.V * (1 + 1e-3)
    import dataclasses

    rep = M.monitor(dataclasses.replace(run, V=V), scenario=fast_sc)
    np.testing.assert_allclose(rep.series["quad_err"], run.V * 1e-3, rtol=1e-9)
    tol = rep["value.eq49"].tol
    gap = np.fmax(rep.series["J_candidate_zoh_ocp"] - rep.series["J_candidate"], 0.0)
    np.testing.assert_allclose(tol, gap + run.V * 1e-3 + 1e-9 + 1e-6 * V, rtol=1e-9)
    # the ZOH form of (31) costs at least as much as (31) with (13) applied continuously:
    # (13) satisfies (12) exactly only in continuous time (small, non-negative gap)
    assert np.all(rep.series["zoh_gap"] >= 0)


def test_cost_quadrature_replicates_the_ocp_rule(fast_sc):
    # Simpson with many substeps converges to the exact cost (10); trapezoid with 2 differs
    rng = np.random.default_rng(5)
    u = np.column_stack([rng.uniform(-0.05, 0.05, 10), rng.uniform(-1, 1, 10)])
    xi0 = np.array([0.03, -0.02, 1.1])
    exact = M.cost_exact(fast_sc, xi0, u, 0.2)
    fine = M.cost_quadrature(fast_sc, xi0, u, 0.2, quadrature="simpson", substeps=64)
    coarse = M.cost_quadrature(fast_sc, xi0, u, 0.2, quadrature="trapezoid", substeps=2)
    assert fine == pytest.approx(exact, rel=1e-10)
    assert abs(coarse - exact) > 1e3 * abs(fine - exact)


def test_report_round_trip(tmp_path, fast_sc):
    run = synthetic_run(fast_sc, bad_input_step=3)
    rep = M.monitor(run, scenario=fast_sc)
    path = M.report_path_for(tmp_path / "run.npz")
    assert path.name == "run.npz.monitors.json"
    rep.save(path)
    back = M.load_report(path)
    assert back.names == rep.names
    for n in rep.names:
        a, b = rep[n], back[n]
        assert a.ever_failed == b.ever_failed and a.first_failure_time == b.first_failure_time
        np.testing.assert_array_equal(np.isnan(a.margin), np.isnan(b.margin))
        np.testing.assert_allclose(
            a.margin[np.isfinite(a.margin)], b.margin[np.isfinite(b.margin)], rtol=0, atol=0
        )
    d = json.loads(path.read_text())
    assert d["summary"]["failed"] == rep.summary()["failed"]
    assert "remark2.applied_in_U" in rep.summary_text()
    with pytest.raises(KeyError, match="no monitor"):
        rep["nope"]


def test_observer_iss_monitor_flags_an_error_above_the_bound(fast_sc):
    import dataclasses

    run = synthetic_run(fast_sc, e_amp=0.0)
    # e_dv(t0) = 0 and sup|d'| = 0.01: the bound is 0.01/15 (1 - e^{-15 t})
    mx = np.full(run.t.shape, 0.01 / 15 * 1.5)
    rep = M.monitor(dataclasses.replace(run, max_edv=mx), scenario=fast_sc)
    assert rep["observer.iss_15"].ever_failed
    assert rep["observer.iss_15"].first_failure_time == 0.0


def test_zoh_mismatch_matches_adaptive_quadrature_across_sign_changes():
    class Sig:
        def value(self, t):
            return 0.003 * np.sin(7.0 * np.asarray(t) + 0.3)

    t = 0.05 * np.arange(30)
    dhat = 0.002 * np.cos(np.arange(30))  # the integrand changes sign inside many steps
    got = M._zoh_mismatch(SC, t, dhat, 0.05, Sig())
    for k in range(30):
        ref = quad(
            lambda s, c=dhat[k]: abs(0.003 * math.sin(7.0 * s + 0.3) - c),
            t[k],
            t[k] + 0.05,
            epsabs=1e-16,
            epsrel=1e-12,
            limit=200,
        )[0]
        assert got[k] == pytest.approx(ref, rel=1e-9, abs=1e-16)


def test_held_compensation_explains_the_deviation(fast_sc):
    # The plant sees d_v(tau) - dhat_v(t_k) (dhat held by (30)).  Make that mismatch e_k over
    # step k, and let the observer's own error e_dv(tau) be smaller (it keeps converging
    # inside the step): (34) with int |e_dv| fails, (34) with int |d - dhat(t_k)| holds.
    import dataclasses

    run = synthetic_run(fast_sc, e_amp=0.002)
    delta = fast_sc.horizon.delta

    class Sig:  # d_v = dhat(t_k) + e_k on step k (dhat = 0 in the synthetic run)
        def value(self, t):
            k = np.clip(np.floor(np.asarray(t) / delta + 1e-9).astype(int), 0, len(run.e_dv) - 1)
            return run.e_dv[k]

    fake = dataclasses.replace(run, I_e=0.3 * run.I_e)
    rep = M.monitor(fake, scenario=fast_sc, signal=Sig())
    assert rep["lemma3.eq34"].ever_failed
    assert not rep["lemma3.eq34_zoh"].ever_failed
    np.testing.assert_allclose(rep.series["I_zoh"], np.abs(run.e_dv) * delta, rtol=1e-6, atol=1e-15)


def test_stopped_run_counts_as_unsolved(fast_sc):
    import dataclasses

    run = synthetic_run(fast_sc, K=3)
    stopped = dataclasses.replace(run, stopped_at=0.3)
    rep = M.monitor(stopped, scenario=fast_sc)
    tr = rep["ocp.solved"]
    assert tr.ever_failed and tr.first_failure_time == pytest.approx(0.3)
    assert not M.monitor(run, scenario=fast_sc)["ocp.solved"].ever_failed


@pytest.mark.slow
def test_monitors_on_a_closed_loop_run(tmp_path):
    """On a real run: the replicated quadrature reproduces the OCP's V; the report round-trips."""
    from drmpc_verify.sim import simulate

    sc = SC.replace(
        {
            "horizon.T": 2.0,
            "horizon.delta": 0.1,
            "simulation.duration": 1.0,
            "follower.pose0": [0.1, 0.0, SC.reference.pose0[2]],
        }
    )
    res = simulate(sc)
    assert res.steps == 10 and bool(np.all(res.solver_success))
    for k in range(res.steps):
        Jq = M.cost_quadrature(sc, res.xi_f[k], res.pred_u[k], float(res.t[k]))
        assert Jq == pytest.approx(float(res.V[k]), rel=1e-8)
    rep = M.monitor(res, scenario=sc)
    # V is a Simpson rule of (10): its error against the exact (10) is small but not zero
    qe = rep.series["quad_err"]
    assert np.all(qe < 1e-3 * np.abs(rep.series["V"])) and np.any(qe > 0)
    for name in (
        "ocp.solved",
        "candidate.input_26",
        "candidate.state_27",
        "candidate.terminal_28",
        "remark2.applied_in_U",
    ):
        assert not rep[name].ever_failed, name
    # the held-compensation integral agrees with the simulator's own (Simpson on RK4 stages)
    np.testing.assert_allclose(rep.series["I_zoh"], res.int_abs_residual_dv, rtol=1e-4, atol=1e-12)
    p = M.report_path_for(tmp_path / "run.npz")
    rep.save(p)
    assert M.load_report(p).summary() == rep.summary()
