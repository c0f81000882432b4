"""Implementation effects (Sec. VI-B): the ``[implementation]`` table and the loop that
simulates it.  Each effect off reproduces the paper's loop exactly; each effect on changes
it as its model says, checked by recomputation (SciPy integration of the recorded inputs,
the wheel grid, the DOB's own ODE)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from drmpc_verify.errors import ScenarioError
from drmpc_verify.implementation import Implementation
from drmpc_verify.paper.observers import exosystem_W, place_gain
from drmpc_verify.scenario import Scenario, preset

ca = pytest.importorskip("casadi")

from drmpc_verify.sim import load_result, simulate  # noqa: E402
from drmpc_verify.sim.effects import DiscreteDob, noise_frames, wheels  # noqa: E402
from drmpc_verify.sim.result import SimulationResult  # noqa: E402

# tolerances of this module, in one place
ATOL_PATH = 1e-10  # the effects loop (pieces, RK4) vs the paper's loop, no effect binding
ATOL_REPLAY = 2e-8  # SciPy DOP853 replay of the recorded plant inputs vs the run
RTOL_GRID = 1e-9  # wheel speeds on the quantisation grid, in units of the step
ATOL_ZOH = 1e-12  # the DOB's exact ZOH step vs solve_ivp of its ODE (rtol 1e-12)

SC14 = preset("paper-dob14")
SC19 = preset("paper-dob19")
DUR = 2.0


@pytest.fixture(scope="module")
def base14():
    return simulate(SC14, duration=DUR)


def _arrays_equal(r0: SimulationResult, r1: SimulationResult) -> list[str]:
    bad = []
    for name in SimulationResult.ARRAY_FIELDS:
        a, b = np.asarray(getattr(r0, name)), np.asarray(getattr(r1, name))
        if name == "solve_time":
            continue  # wall clock
        if a.shape != b.shape or not np.array_equal(a, b, equal_nan=a.dtype.kind == "f"):
            bad.append(name)
    return bad


# --------------------------------------------------------------------------- scenario
def test_default_is_off_and_absent_from_the_scenario_dict():
    assert not SC14.implementation.active
    assert "implementation" not in SC14.to_dict()  # digests of older scenarios unchanged
    assert SC14.implementation == Implementation()


def test_toml_round_trip_with_every_effect(tmp_path):
    sc = SC19.replace(
        {
            "implementation.seed": 7,
            "implementation.noise.std": [1e-4, 2e-4, 3e-3],
            "implementation.noise.model": "band-limited",
            "implementation.noise.cutoff": 4.0,
            "implementation.delay.tau": 0.03,
            "implementation.dob.discretization": "zoh",
            "implementation.dob.rate": 50.0,
            "implementation.wheels.limit": 0.12,
            "implementation.wheels.step": 1e-3,
        }
    )
    assert sc.implementation.effects == (
        "noise",
        "delay",
        "dob-rate",
        "saturation",
        "quantization",
    )
    p = tmp_path / "s.toml"
    sc.write_toml(p)
    from drmpc_verify.scenario import load_scenario

    back = load_scenario(p)
    assert back == sc and back.digest() == sc.digest()
    assert Scenario.from_dict(sc.to_dict()) == sc


@pytest.mark.parametrize(
    ("changes", "field", "needle"),
    [
        ({"implementation.delay.tau": -0.01}, "implementation.delay.tau", ">= 0"),
        ({"implementation.delay.tau": 5.0}, "implementation.delay.tau", "horizon.delta"),
        ({"implementation.noise.std": [0.1, 0.1]}, "implementation.noise.std", "3 numbers"),
        ({"implementation.noise.std": [0.1, -1, 0]}, "implementation.noise.std[1]", ">= 0"),
        ({"implementation.noise.model": "pink"}, "implementation.noise.model", "white"),
        (
            {"implementation.noise.model": "band-limited"},
            "implementation.noise.cutoff",
            "cut-off",
        ),
        ({"implementation.dob.discretization": "euler"}, "implementation.dob.rate", "rate"),
        ({"implementation.dob.discretization": "rk9"}, "implementation.dob.discretization", "zoh"),
        ({"implementation.wheels.limit": 0.0}, "implementation.wheels.limit", "> 0"),
        (
            {"implementation.wheels.limit": 0.1, "implementation.wheels.step": 0.2},
            "implementation.wheels.step",
            "limit",
        ),
        ({"implementation.lag": 1}, "implementation.lag", "no such key"),
        ({"implementation.seed": -1}, "implementation.seed", "non-negative"),
    ],
)
def test_validation_names_field_value_and_relation(changes, field, needle):
    with pytest.raises(ScenarioError) as ei:
        SC14.replace(changes)
    assert ei.value.field == field
    assert needle in ei.value.expected


# --------------------------------------------------------------------------- effects off
def test_effects_off_reproduce_the_paper_loop_bitwise(base14):
    explicit_off = SC14.replace(
        {
            "implementation.seed": 3,
            "implementation.noise.std": [0.0, 0.0, 0.0],
            "implementation.delay.tau": 0.0,
            "implementation.dob.discretization": "continuous",
        }
    )
    assert not explicit_off.implementation.active
    r = simulate(explicit_off, duration=DUR)
    assert _arrays_equal(base14, r) == []
    assert r.implementation == {}


def test_effects_loop_matches_the_paper_loop_when_no_effect_binds(base14):
    # a wheel limit far above every input: the effects loop runs, nothing changes the input
    sc = SC14.replace({"implementation.wheels.limit": 10.0})
    r = simulate(sc, duration=DUR)
    assert r.metadata["implementation"]["effects"] == ["saturation"]
    for name in ("xi_f", "dhat", "u_applied", "int_abs_e_dv", "max_abs_e_dv", "V"):
        np.testing.assert_allclose(getattr(r, name), getattr(base14, name), rtol=0, atol=ATOL_PATH)


# --------------------------------------------------------------------------- delay
def _replay(sc: Scenario, r: SimulationResult, piece_inputs) -> np.ndarray:
    """Integrate (3) with SciPy from the recorded plant inputs; returns xi at every t_k."""
    from drmpc_verify.paper.disturbances import signal_from_scenario

    sig = signal_from_scenario(sc)
    rho = sc.robot.rho
    xi = np.array(sc.follower.pose0, dtype=float)
    out = [xi.copy()]
    for k in range(r.steps):
        for t0, t1, u in piece_inputs(k):
            if t1 - t0 <= 0:
                continue

            def f(t, x, u=u):
                d = float(sig.value(t))
                c, s = math.cos(x[2]), math.sin(x[2])
                return [(u[0] + d) * c - rho * u[1] * s, (u[0] + d) * s + rho * u[1] * c, u[1]]

            xi = solve_ivp(f, (t0, t1), xi, method="DOP853", rtol=1e-11, atol=1e-13).y[:, -1]
        out.append(xi.copy())
    return np.array(out)


def test_delay_of_one_sample_shifts_the_applied_input_by_one_sample():
    sc = SC14.replace({"implementation.delay.tau": SC14.horizon.delta})
    r = simulate(sc, duration=DUR)
    im = r.implementation
    assert np.array_equal(im["u_plant_start"][0], [0.0, 0.0])  # nothing has arrived yet
    np.testing.assert_array_equal(im["u_plant_start"][1:], r.u_applied[:-1])
    np.testing.assert_array_equal(im["u_plant_end"], im["u_plant_start"])  # no mid-step switch
    # the plant really moved with the shifted inputs
    delta = sc.horizon.delta
    xi = _replay(sc, r, lambda k: [(k * delta, (k + 1) * delta, im["u_plant_start"][k])])
    np.testing.assert_allclose(xi, r.xi_f, rtol=0, atol=ATOL_REPLAY)


def test_fractional_delay_switches_the_input_inside_the_step():
    delta = SC14.horizon.delta
    tau = 0.4 * delta
    r = simulate(SC14.replace({"implementation.delay.tau": tau}), duration=1.0)
    im = r.implementation
    np.testing.assert_array_equal(
        im["u_plant_end"], r.u_applied
    )  # the command of t_k from t_k + tau
    np.testing.assert_array_equal(im["u_plant_start"][1:], r.u_applied[:-1])
    xi = _replay(
        SC14,
        r,
        lambda k: [
            (k * delta, k * delta + tau, im["u_plant_start"][k]),
            (k * delta + tau, (k + 1) * delta, im["u_plant_end"][k]),
        ],
    )
    np.testing.assert_allclose(xi, r.xi_f, rtol=0, atol=ATOL_REPLAY)


# --------------------------------------------------------------------------- wheels
def test_quantisation_leaves_the_wheel_speeds_on_the_grid():
    step, limit = 1e-3, 0.12
    sc = SC14.replace({"implementation.wheels.step": step, "implementation.wheels.limit": limit})
    r = simulate(sc, duration=DUR)
    rho = sc.robot.rho
    u = r.u_applied  # what reaches the plant (no delay)
    ws = np.column_stack([u[:, 0] + rho * u[:, 1], u[:, 0] - rho * u[:, 1]])
    units = ws / step
    np.testing.assert_allclose(units, np.round(units), rtol=0, atol=RTOL_GRID * 1e3)
    assert np.all(np.abs(ws) <= limit + 1e-15)
    np.testing.assert_allclose(r.implementation["wheel_speeds"], ws, rtol=0, atol=1e-15)
    # the first steps ask for more than the limit (the tightened set is active): it binds
    raw = r.implementation["u_command"]
    wraw = np.abs(np.column_stack([raw[:, 0] + rho * raw[:, 1], raw[:, 0] - rho * raw[:, 1]]))
    assert np.any(wraw > limit)


def test_wheels_function_saturates_then_rounds():
    u, ws = wheels([0.2, 0.0], 0.0267, 0.1288, 1e-3)
    assert np.allclose(ws, [0.128, 0.128])  # floor(0.1288/1e-3) steps: never beyond the limit
    u, ws = wheels([0.01234, 0.1], 0.0267, None, 1e-3)
    assert np.allclose(ws, [0.015, 0.010])
    assert u[0] == pytest.approx(0.0125) and u[1] == pytest.approx(0.005 / (2 * 0.0267))


# --------------------------------------------------------------------------- DOB sampled
def test_zoh_step_of_the_dob_solves_its_ode_with_pose_and_input_held():
    for sc in (SC14, SC19):
        dob = DiscreteDob(sc, 0.05, "zoh")
        y = np.array([0.21, -0.13, 0.7])
        u = np.array([0.05, -1.1])
        dob.init(y)
        dob.z = dob.z + 0.01
        z0 = dob.z.copy()
        dob.advance(y, u)
        sol = solve_ivp(
            lambda t, z, dob=dob, y=y, u=u: dob.f(z, y, u),
            (0, 0.05),
            z0,
            method="DOP853",
            rtol=1e-12,
            atol=1e-14,
        )
        np.testing.assert_allclose(dob.z, sol.y[:, -1], rtol=0, atol=ATOL_ZOH)
        # f is affine in z with the constant matrix of (15) / (22)
        if sc is SC14:
            A = np.array([[-SC14.observer.L1]])
        else:  # W - L C of (22), from the exosystem (18) and the placed gain
            o = sc.observer
            L = place_gain(exosystem_W(o.frequencies), np.asarray(o.C), o.poles)
            A = exosystem_W(o.frequencies) - np.outer(L, o.C)
        J = np.column_stack(
            [(dob.f(z0 + 1e-6 * e, y, u) - dob.f(z0, y, u)) / 1e-6 for e in np.eye(z0.size)]
        )
        np.testing.assert_allclose(J, A, atol=1e-6)
        np.testing.assert_allclose(dob.Phi, expm(A * 0.05), atol=1e-13)


@pytest.mark.parametrize("method", ["euler", "zoh"])
def test_sampled_dob_converges_to_the_continuous_one(base14, method):
    errs = []
    for rate in (200.0, 2000.0):
        sc = SC14.replace(
            {"implementation.dob.discretization": method, "implementation.dob.rate": rate}
        )
        r = simulate(sc, duration=1.0)
        n = r.dhat.size
        errs.append(float(np.max(np.abs(r.dhat - base14.dhat[:n]))))
    # first order in the period: ten times the rate, about a tenth of the error
    assert errs[1] < errs[0] / 5, errs
    assert errs[1] < 0.01


# --------------------------------------------------------------------------- noise
def test_noise_frames_have_the_stated_statistics():
    imp = SC14.replace({"implementation.noise.std": [1e-3, 2e-3, 1e-2]}).implementation
    n = noise_frames(imp, 2000.0)  # 200 001 frames at 100 Hz
    np.testing.assert_allclose(n.std(axis=0), [1e-3, 2e-3, 1e-2], rtol=0.01)
    assert abs(np.corrcoef(n[:-1, 0], n[1:, 0])[0, 1]) < 0.01  # white
    bl = SC14.replace(
        {
            "implementation.noise.std": [1e-3, 1e-3, 1e-2],
            "implementation.noise.model": "band-limited",
            "implementation.noise.cutoff": 5.0,
        }
    ).implementation
    m = noise_frames(bl, 2000.0)
    a = math.exp(-2 * math.pi * 5.0 / 100.0)
    assert np.corrcoef(m[:-1, 0], m[1:, 0])[0, 1] == pytest.approx(a, abs=0.01)
    np.testing.assert_allclose(m.std(axis=0), [1e-3, 1e-3, 1e-2], rtol=0.05)
    assert np.array_equal(noise_frames(imp, 10.0), noise_frames(imp, 10.0))  # seeded


def test_noise_reaches_the_ocp_and_is_recorded(tmp_path):
    sc = SC14.replace({"implementation.noise.std": [2e-4, 2e-4, 4e-3], "implementation.seed": 1})
    r = simulate(sc, duration=1.0)
    im = r.implementation
    np.testing.assert_array_equal(im["xi_measured"] - r.xi_f, im["noise"])
    n = noise_frames(sc.implementation, 1.0)
    frames = np.floor(r.t * 100.0 + 1e-9).astype(int)
    np.testing.assert_allclose(im["noise"], n[frames], rtol=0, atol=1e-15)
    np.testing.assert_allclose(r.pred_xi[:, 0, :], im["xi_measured"][:-1], atol=1e-12)  # (24)
    other = simulate(sc.replace({"implementation.seed": 2}), duration=1.0)
    assert not np.array_equal(other.xi_f, r.xi_f)
    p = tmp_path / "r.npz"
    r.save(p)
    back = load_result(p)
    assert set(back.implementation) == set(im)
    for k in im:
        np.testing.assert_array_equal(back.implementation[k], im[k])
    assert back.metadata["implementation"]["effects"] == ["noise"]


# --------------------------------------------------------------------------- presets
def test_experiment_presets_are_the_paper_presets_with_documented_effects():
    from drmpc_verify.implementation import EPUCK_IMPLEMENTATION
    from drmpc_verify.scenario import EXPERIMENT_PRESETS, preset_names

    assert preset_names() == ["paper-dob14", "paper-dob19"]  # unchanged default listing
    assert set(EXPERIMENT_PRESETS) <= set(preset_names(experiments=True))
    for obs in ("dob14", "dob19"):
        ex, base = preset(f"paper-experiment-{obs}"), preset(f"paper-{obs}")
        assert ex.implementation.effects == (
            "noise",
            "delay",
            "dob-rate",
            "saturation",
            "quantization",
        )
        assert "prints none" in ex.description
        d, b = ex.to_dict(), base.to_dict()
        for key in ("robot", "reference", "follower", "disturbance", "weights", "observer"):
            assert d[key] == b[key]
    w = EPUCK_IMPLEMENTATION["wheels"]
    # e-puck.org: 1000 steps per wheel revolution, wheel diameter 41 mm, 1000 steps/s at most
    assert w["step"] == pytest.approx(math.pi * 0.041 / 1000)
    assert w["limit"] == pytest.approx(1000 * w["step"])


def test_experiment_preset_runs_and_records_its_effects():
    sc = preset("paper-experiment-dob19")
    r = simulate(sc, duration=1.0)
    assert r.metadata["termination"] == "completed"
    assert r.metadata["implementation"]["effects"] == list(sc.implementation.effects)
    assert np.all(r.implementation["dob_updates"] == 5)  # 100 Hz DOB, delta = 50 ms


# --------------------------------------------------------------------------- hypotheses
def test_monitors_name_the_broken_hypothesis_instead_of_refuting(base14):
    from drmpc_verify.monitors import monitor
    from drmpc_verify.sim.hypotheses import violations

    rep0 = monitor(base14, scenario=SC14)
    assert all(not tr.hypothesis for tr in rep0.traces.values())  # the paper's loop: untouched
    assert "hypothesis-violated" not in {tr.verdict for tr in rep0.traces.values()}

    sc = SC14.replace({"implementation.delay.tau": 0.75 * SC14.horizon.delta})
    r = simulate(sc, duration=DUR)
    v = violations(r)
    assert v["input_30"] == 0.0 and v["state_24"] is None and v["dob_continuous"] is None
    rep = monitor(r, scenario=sc)
    failed = [tr for tr in rep.traces.values() if tr.ever_failed]
    assert failed  # the delay breaks some inequality
    for tr in failed:
        if tr.name.startswith(("value.", "lemma3.", "candidate.", "ocp.solved")):
            assert tr.verdict == "hypothesis-violated" and "(30)" in tr.hypothesis
        if tr.name.startswith("observer."):  # the DOB sees the applied input: (15) still holds
            assert tr.verdict == "fails"
    assert rep.settings["hypotheses_broken_from"]["input_30"] == 0.0

    # a wheel limit that never binds breaks nothing
    r2 = simulate(SC14.replace({"implementation.wheels.limit": 10.0}), duration=DUR)
    assert all(x is None for x in violations(r2).values())

    # noise: the OCP's state and the DOB's pose are not the true ones
    scn = SC14.replace({"implementation.noise.std": [2e-4, 2e-4, 5.7e-3]})
    rn = simulate(scn, duration=1.0)
    vn = violations(rn)
    assert vn["state_24"] == 0.0 and vn["dob_continuous"] == 0.0 and vn["input_30"] is None
    repn = monitor(rn, scenario=scn)
    obs = [tr for n, tr in repn.traces.items() if n.startswith("observer.") and tr.ever_failed]
    assert obs and all("(14)/(19)" in tr.hypothesis for tr in obs)
