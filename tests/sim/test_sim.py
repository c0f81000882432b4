"""Closed loop: plant integrator vs SciPy, observer error dynamics (15) and (22), the
recorded signals' own consistency, the failure path, short paper runs, the file format
and the CLI's handling of bad input."""

from __future__ import annotations

import argparse
import json
import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp
from scipy.linalg import expm

from drmpc_verify.paper import kinematics as model
from drmpc_verify.paper.disturbances import CallableSignal, signal_from_scenario
from drmpc_verify.paper.observers import design_observer, exosystem_state
from drmpc_verify.scenario import preset

ca = pytest.importorskip("casadi")

from drmpc_verify.cli.simulate import add_simulate_parser, run_simulate  # noqa: E402
from drmpc_verify.sim import load_result, simulate  # noqa: E402
from drmpc_verify.sim.plant import build_plant, plant_rhs_numpy  # noqa: E402

# tolerances of this module, in one place
ATOL_PLANT = 1e-9  # RK4 (40 substeps / 50 ms) vs DOP853 rtol 1e-10 over one interval
ATOL_ERRDYN = 1e-9  # observer error vs the linear error dynamics (15)/(22)
ATOL_INDEX = 1e-9  # constraint indices (dimensionless)

VARRHO14 = 0.0083
VARRHO19 = 0.00845
SC14 = preset("paper-dob14")
SC19 = preset("paper-dob19").with_reading(lambda_r="tightened")


def _one_interval(sc, X0, u, t0):
    plant = build_plant(sc)
    sig = signal_from_scenario(sc)
    X1, emax, dhat = plant.step(X0, u, sig.value(plant.sample_times(t0)))
    return plant, sig, np.array(X1).ravel(), float(emax), float(dhat)


@pytest.mark.parametrize("sc", [SC14, SC19], ids=["dob14", "dob19"])
def test_plant_and_observer_integrator_against_solve_ivp(sc):
    plant = build_plant(sc)
    X0 = np.zeros(plant.n)
    X0[:3] = [0.2, -0.2, -math.pi / 2]
    X0[3 : 3 + plant.nz] = plant.init_z(X0[:3]) + 0.01  # an observer error, so |e| is not small
    u = np.array([0.08, -2.5])
    t0 = 1.3
    _, sig, X1, emax, dhat = _one_interval(sc, X0, u, t0)
    f = plant_rhs_numpy(sc)
    sol = solve_ivp(
        lambda t, X: f(t, X, u, float(sig.value(t))),
        (t0, t0 + sc.horizon.delta),
        X0,
        method="DOP853",
        rtol=1e-10,
        atol=1e-13,
        dense_output=True,
    )
    np.testing.assert_allclose(X1, sol.y[:, -1], rtol=0, atol=ATOL_PLANT)
    # max |e_dv| over the interval: the recorded value is a max over 21 points of the true curve
    dense = np.linspace(t0, t0 + sc.horizon.delta, 2001)
    Xd = sol.sol(dense)
    dh = np.array([float(plant.dhat_fun(Xd[:, i])) for i in range(0, dense.size, 100)])
    e_true = np.abs(sig.value(dense[::100]) - dh)
    assert emax == pytest.approx(np.max(e_true), abs=ATOL_PLANT)
    assert dhat == pytest.approx(float(plant.dhat_fun(sol.y[:, -1])), abs=ATOL_PLANT)


def test_observer_initialisation_algorithm1():
    for sc in (SC14, SC19):
        plant = build_plant(sc)
        X = np.zeros(plant.n)
        X[:3] = sc.follower.pose0
        X[3 : 3 + plant.nz] = plant.init_z(X[:3])
        assert float(plant.dhat_fun(X)) == 0.0 or abs(float(plant.dhat_fun(X))) < 1e-16


@pytest.fixture(scope="module")
def run14():
    return simulate(SC14, controller="drmpc", duration=12.0, varrho=VARRHO14)


@pytest.fixture(scope="module")
def run19():
    return simulate(SC19, controller="drmpc", duration=12.0, varrho=VARRHO19)


def test_dob14_error_obeys_15(run14):
    """(15): e' = d' - L1 e, whatever the inputs: e(t_{k+1}) = e^{-L1 d} e(t_k) + int ..."""
    L1 = float(SC14.observer.L1)
    sig = signal_from_scenario(SC14)
    t, e = run14.t, run14.e_dv
    delta = SC14.horizon.delta

    def e_of(k, s):  # solution of (15) on [t_k, s] from the recorded e(t_k)
        forced = quad(
            lambda tau: math.exp(-L1 * (s - tau)) * sig.derivative(tau),
            t[k],
            s,
            epsabs=1e-15,
            epsrel=1e-13,
        )[0]
        return math.exp(-L1 * (s - t[k])) * e[k] + forced

    for k in range(0, 200, 7):
        assert e[k + 1] == pytest.approx(e_of(k, t[k] + delta), abs=ATOL_ERRDYN)
        # and the recorded int |e_dv| over the step is the integral of |(15)'s solution|; the
        # RK4 quadrature of |e| is second order at a sign change of e inside a substep h:
        # error <= h^2 max|e'| / 4 with |e'| <= |d'| + L1 |e|
        if k % 21 == 0:
            I = quad(lambda s, k=k: abs(e_of(k, s)), t[k], t[k + 1], epsabs=1e-14, limit=200)[0]
            h = delta / run14.metadata["plant"]["substeps"]
            slope = np.max(np.abs(sig.derivative(t[k : k + 2]))) + L1 * run14.max_abs_e_dv[k]
            assert run14.int_abs_e_dv[k] == pytest.approx(I, abs=h**2 * slope / 4 + 1e-14)


def test_dob19_error_obeys_22(run19):
    """(22): e_d' = (W - L C) e_d, so e_dv(t) = C e^{(W-LC)t} e_d(0) with e_d(0) = d(0)."""
    des = design_observer(SC19.observer)
    d0 = exosystem_state(SC19.disturbance, SC19.observer.frequencies, SC19.observer.C)
    assert d0 is not None
    A = des.W - np.outer(des.L, des.C)
    for k in range(0, 240, 11):
        pred = float(des.C @ expm(A * run19.t[k]) @ d0)
        assert run19.e_dv[k] == pytest.approx(pred, abs=ATOL_ERRDYN)
    assert abs(run19.e_dv[0] - run19.d[0]) <= 1e-15  # dhat(t0) = 0


def test_recorded_signals_are_consistent(run14):
    r = run14
    K = r.steps
    assert K == 240 and r.metadata["termination"] == "completed"
    assert r.t.shape == (K + 1,) and r.xi_f.shape == (K + 1, 3)
    assert r.pred_xi.shape == (K, 81, 3) and r.pred_u.shape == (K, 80, 2)
    # (30): applied = u* - [dhat_v(t_k), 0]
    np.testing.assert_array_equal(r.u_applied[:, 0], r.u_star[:, 0] - r.dhat[:K])
    np.testing.assert_array_equal(r.u_applied[:, 1], r.u_star[:, 1])
    np.testing.assert_array_equal(r.u_star, r.pred_u[:, 0, :])
    # predictions start at the measured state (24)
    np.testing.assert_allclose(r.pred_xi[:, 0, :], r.xi_f[:K], rtol=0, atol=1e-12)
    # p_fe = p_f(t_{k+1}) - p*_f(t_{k+1}|t_k)
    np.testing.assert_allclose(r.p_fe, r.xi_f[1:, :2] - r.pred_xi[:, 1, :2], rtol=0, atol=1e-15)
    # indices recomputed from the inputs
    a, rho = SC14.robot.a, SC14.robot.rho
    np.testing.assert_allclose(
        r.index_applied, model.constraint_index(r.u_applied, a, rho), rtol=0, atol=ATOL_INDEX
    )
    # the tightened set (26) holds for every u* (shift reading, tolerance of the solver)
    assert np.max(r.tightened_index_u_star) <= 1 + 1e-8
    assert np.all(r.max_abs_e_dv >= np.maximum(np.abs(r.e_dv[:-1]), np.abs(r.e_dv[1:])) - 1e-15)
    assert np.all(np.isfinite(r.V)) and np.all(r.solver_success)


def test_short_paper_run_estimation_and_tracking_errors_decrease(run14, run19):
    for r in (run14, r19 := run19):
        nrm = np.linalg.norm(r.p_rf, axis=1)
        t = r.t
        first, last = nrm[t <= 2.0], nrm[t >= 10.0]
        assert np.max(last) < 0.1 * np.max(first)
        assert nrm[-1] < 0.05 * nrm[0]
        # trend: the error envelope over consecutive 2 s windows decreases
        env = [np.max(nrm[(t >= a) & (t < a + 2.0)]) for a in np.arange(0.0, 12.0, 2.0)]
        assert all(env[i + 1] < env[i] for i in range(len(env) - 1))
        e = np.abs(r.e_dv)
        assert np.max(e[t >= 8.0]) < 0.5 * np.max(e[t <= 1.0])
    # DOB (19) reproduces a disturbance of its exosystem class exactly in the limit
    e19 = np.abs(r19.e_dv)
    assert np.max(e19[r19.t >= 10.0]) < 1e-3 * np.max(e19)


def test_symmetric_reading_keeps_the_applied_input_in_U_when_dhat_is_within_varrho():
    """Remark 2 under the symmetric reading: |dhat| <= varrho  =>  applied input in U."""
    sc = SC14.with_reading(tightening="symmetric")
    r = simulate(sc, duration=3.0, varrho=VARRHO14)
    K = r.steps
    ok = np.abs(r.dhat[:K]) <= VARRHO14
    assert ok.any()
    assert np.max(r.index_applied[ok]) <= 1 + 1e-8
    # the tightened set was active somewhere, so the check is not vacuous
    assert np.max(r.tightened_index_u_star) >= 1 - 1e-6


def test_save_and_load_round_trip(run14, tmp_path):
    p = tmp_path / "run.npz"
    run14.save(p)
    assert [x.name for x in tmp_path.iterdir()] == ["run.npz"]  # no temporary left behind
    back = load_result(p)
    for name in run14.ARRAY_FIELDS:
        np.testing.assert_array_equal(
            np.asarray(getattr(back, name)), np.asarray(getattr(run14, name)), err_msg=name
        )
    assert back.metadata == json.loads(json.dumps(run14.metadata))
    assert back.metadata["scenario"] == SC14.to_dict()
    assert back.summary().to_dict() == run14.summary().to_dict()


def test_summary_keys_and_values(run14):
    s = run14.summary().to_dict()
    for key in (
        "all_solves_succeeded",
        "failed_steps",
        "final_tracking_error",
        "max_tracking_error_after_settling",
        "max_estimation_error_after_settling",
        "max_applied_constraint_index",
        "tightened_constraint_active_interval",
        "solve_time_ms",
        "first_solve_time_ms",
        "wall_time_s",
    ):
        assert key in s
    assert s["all_solves_succeeded"] is True and s["failed_steps"] == []
    nrm = np.linalg.norm(run14.p_rf, axis=1)
    assert s["final_tracking_error"] == nrm[-1]
    assert s["max_tracking_error_after_settling"] == np.max(nrm[run14.t >= 4.0 - 1e-12])
    assert s["max_applied_constraint_index"] == np.max(run14.index_applied)
    lo, hi = s["tightened_constraint_active_interval"]
    act = np.abs(run14.tightened_index_u_star - 1) <= 1e-6
    assert lo == run14.t[np.flatnonzero(act)[0]] and hi > lo
    json.dumps(s, allow_nan=False)


def test_nominal_applies_u_star_and_infeasible_start_stops_cleanly():
    far = SC14.replace({"follower.pose0": [3.0, -3.0, -math.pi / 2]})
    r = simulate(far, controller="nominal", duration=1.0, varrho=VARRHO14)
    assert r.steps == 0
    assert r.metadata["termination"].startswith("stopped at t = 0")
    # the cold start's phase 1 says why (mpc.coldstart): the terminal set is out of reach
    st = r.metadata["failed_solve"]["status"]
    assert st.startswith("infeasible") and "terminal row (28)" in st
    # no warm solve: the summary's solve statistics are undefined ("nan" under the package's
    # one JSON rule, drmpc_verify.jsonio), and the JSON is valid
    d = r.summary().to_dict()
    assert d["solve_time_ms"]["median"] == "nan" and d["iterations"]["max"] == "nan"
    json.loads(json.dumps(d, allow_nan=False))
    s = r.summary()
    assert s.all_solves_succeeded is False and s.failed_steps == [0]


@pytest.mark.slow
def test_failed_solves_apply_the_candidate_and_are_flagged():
    """A 1 m/s pulse (far outside eta) with no compensation makes Problem 1 infeasible."""

    def d(t):
        t = np.asarray(t, dtype=float)
        return np.where((t >= 0.5) & (t < 1.0), -1.0, 0.0)

    r = simulate(
        SC14,
        controller="nominal",
        duration=0.8,
        varrho=VARRHO14,
        signal=CallableSignal(d, name="pulse"),
    )
    assert r.metadata["termination"] == "completed" and r.steps == 16
    bad = np.flatnonzero(r.candidate_applied)
    assert bad.size >= 1
    k = int(bad[0])
    assert not r.solver_success[k] and np.isnan(r.V[k]) and r.method[k] == "candidate(31)"
    assert "Infeasible" in r.solver_status[k] or "IPOPT" in r.solver_status[k]
    # the candidate (31): the previous plan's tail, applied without compensation
    np.testing.assert_array_equal(r.pred_u[k, :-1], r.pred_u[k - 1, 1:])
    np.testing.assert_array_equal(r.u_applied[k], r.pred_u[k - 1, 1])
    np.testing.assert_array_equal(r.u_applied[~r.candidate_applied], r.u_star[~r.candidate_applied])
    s = r.summary()
    assert not s.all_solves_succeeded and s.failed_steps == [int(x) for x in bad]
    assert s.candidate_steps == bad.size


@pytest.mark.slow
def test_fast_and_ipopt_closed_loops_agree():
    a = simulate(SC14, duration=2.0, varrho=VARRHO14, solver="fast")
    b = simulate(SC14, duration=2.0, varrho=VARRHO14, solver="ipopt")
    assert set(a.method[1:]) == {"newton"} and set(b.method[1:]) == {"ipopt"}
    np.testing.assert_allclose(a.u_applied, b.u_applied, rtol=0, atol=1e-6)


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["robust", "minmax"])
def test_baseline_runs_keep_the_input_in_U(controller):
    r = simulate(SC14, controller=controller, duration=1.0, varrho=VARRHO14)
    assert r.metadata["termination"] == "completed"
    np.testing.assert_array_equal(r.u_applied, r.u_star)  # no compensation
    assert np.max(r.index_applied) <= 1 + 1e-7


# ----------------------------------------------------------------------------- CLI
def _cli(argv):
    p = argparse.ArgumentParser()
    sub = p.add_subparsers(dest="command")
    add_simulate_parser(sub)
    return run_simulate(p.parse_args(["simulate", *argv]))


@pytest.mark.parametrize(
    "argv",
    [
        ["--controller", "lqr"],
        ["--solver", "cplex"],
        ["--duration", "0.07"],
        ["--duration", "-1"],
        ["--duration", "abc"],
        ["--varrho", "-0.001"],
        ["--varrho", "0.5"],
        ["--eps", "0"],
        ["--format", "xml"],
        ["--preset", "paper-dob99"],
    ],
)
def test_cli_bad_input_exits_2_and_writes_nothing(argv, tmp_path, capsys):
    out, png = tmp_path / "r.npz", tmp_path / "r.png"
    rc = _cli(
        [
            *argv,
            "--duration" if "--duration" not in argv else "--quiet",
            *(["0.1"] if "--duration" not in argv else []),
            "-o",
            str(out),
            "--plot",
            str(png),
        ]
    )
    assert rc == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err
    assert list(tmp_path.iterdir()) == []


def test_cli_broken_scenario_file_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    text = SC14.to_toml().replace('model = "harmonic"', 'model = "bounded"')
    bad.write_text(text)  # a bounded model with terms and no rate_bound
    rc = _cli(["--scenario", str(bad), "--duration", "0.1", "-o", str(tmp_path / "r.npz")])
    assert rc == 2
    assert not (tmp_path / "r.npz").exists()
    assert capsys.readouterr().err.startswith("error: ")


def test_cli_json_summary_and_files(tmp_path, capsys):
    out, png = tmp_path / "r.npz", tmp_path / "r.png"
    rc = _cli(
        [
            "--duration",
            "0.5",
            "--varrho",
            str(VARRHO14),
            "--format",
            "json",
            "-o",
            str(out),
            "--plot",
            str(png),
            "--quiet",
        ]
    )
    assert rc == 0
    s = json.loads(capsys.readouterr().out)
    assert s["steps"] == 10 and s["all_solves_succeeded"] is True
    assert set(s["solve_time_ms"]) == {"median", "p95", "max"}
    assert load_result(out).steps == 10
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_json_is_valid_when_the_run_stops_at_t0(tmp_path, capsys):
    """Problem 1 infeasible at t0: exit 1, the JSON summary (with --monitor) is still valid
    JSON (no NaN), and says why the run stopped."""
    sc = tmp_path / "short.toml"
    sc.write_text(SC14.replace({"horizon.T": 0.5}).to_toml())
    rc = _cli(["--scenario", str(sc), "--duration", "1", "--format", "json", "--monitor"])
    assert rc == 1
    s = json.loads(capsys.readouterr().out)  # json.loads refuses NaN only via parse_constant
    text = json.dumps(s, allow_nan=False)
    assert "NaN" not in text and s["steps"] == 0
    assert s["termination"].startswith("stopped at t = 0")
    assert s["monitors"]["failed"] == ["ocp.solved"]


def test_p_fe_is_bounded_by_the_residual_disturbance_of_the_held_compensation(run14, run19):
    """Under the same w, the heading of plant and prediction agree, so
    ||p_f - p~*_f||(t_{k+1}) <= int |d_v(tau) - dhat_v(t_k)| dtau exactly (30 held over the step).
    With DOB (19) e_dv -> 0 but d_v keeps moving inside each step: p_fe does not vanish and
    exceeds the bound e^{a delta} int |e_dv| of (34), which treats the compensation as continuous.
    """
    for r in (run14, run19):
        pfe = np.linalg.norm(r.p_fe, axis=1)
        assert np.all(pfe <= r.int_abs_residual_dv + ATOL_PLANT)
    K = run19.steps
    late = run19.t[:K] >= 8.0
    a, delta = SC19.robot.a, SC19.horizon.delta
    bound34 = math.exp(a * delta) * run19.int_abs_e_dv[late]
    pfe19 = np.linalg.norm(run19.p_fe[late], axis=1)
    assert np.median(pfe19 / run19.int_abs_residual_dv[late]) == pytest.approx(1.0, rel=1e-3)
    assert np.median(pfe19) > 100 * np.median(bound34)


def test_plant_without_disturbance_follows_the_ocp_prediction():
    """Model consistency: the true plant (3) with d_v = 0 under the optimal input sequence
    reproduces the OCP's predicted nominal trajectory (25) (RK4 vs the exact flow)."""
    from drmpc_verify.certify.constants import problem1_constants
    from drmpc_verify.mpc import build_ocp

    ocp = build_ocp(SC14, problem1_constants(SC14, varrho=VARRHO14))
    x0 = np.array(SC14.follower.pose0)
    sol = ocp.solve(x0, 0.0)
    assert sol.success
    plant = build_plant(SC14)
    X = np.zeros(plant.n)
    X[:3] = x0
    zero = np.zeros(2 * plant.substeps + 1)
    traj = [x0]
    for j in range(ocp.N):
        X, _, _ = plant.step(X, sol.u[j], zero)
        X = np.array(X).ravel()
        X[-1] = 0.0
        traj.append(X[:3].copy())
    np.testing.assert_allclose(np.array(traj), sol.xi, rtol=0, atol=ATOL_PLANT)
