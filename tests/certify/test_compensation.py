"""Ambiguity D, the compensation model: scenario field, CLI flags, and the simulator's modes."""

from __future__ import annotations

import numpy as np
import pytest

from drmpc_verify.cli.main import main
from drmpc_verify.errors import ScenarioError
from drmpc_verify.paper.observers import design_observer, exosystem_state
from drmpc_verify.scenario import COMPENSATIONS, Reading, Scenario, preset

#: slack of the simulator against exact error dynamics: RK4 (h = delta/40) on the observer,
#: Simpson on the residual integral
RTOL, ATOL = 1e-6, 1e-13


def test_default_is_held_and_round_trips():
    sc = preset("paper-dob19")
    assert sc.reading.compensation == "held" == Reading().compensation
    assert set(COMPENSATIONS) == {"held", "continuous", "predictive"}
    for comp in COMPENSATIONS:
        s2 = sc.with_reading(compensation=comp)
        assert Scenario.from_dict(s2.to_dict()) == s2
        assert s2.to_dict()["reading"]["compensation"] == comp


def test_bad_compensation_names_field_and_reference():
    d = preset("paper-dob14").to_dict()
    d["reading"]["compensation"] = "zoh"
    with pytest.raises(ScenarioError, match=r"reading\.compensation.*held"):
        Scenario.from_dict(d)
    d["reading"]["compensation"] = "predictive"  # needs the exosystem of DOB (19)
    with pytest.raises(ScenarioError, match=r"reading\.compensation.*DOB \(14\)"):
        Scenario.from_dict(d)


@pytest.mark.parametrize("cmd", ["certify", "simulate", "design"])
def test_cli_rejects_predictive_for_dob14(cmd, capsys):
    rc = main([cmd, "--preset", "paper-dob14", "--reading-compensation", "predictive"])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("error:") and err.count("\n") == 1


def test_certify_records_the_flag(capsys):
    import json

    assert (
        main(
            [
                "certify",
                "--preset",
                "paper-dob19",
                "--reading-compensation",
                "continuous",
                "--format",
                "json",
            ]
        )
        == 0
    )
    d = json.loads(capsys.readouterr().out)
    assert d["reading"]["compensation"] == "continuous"


def _run(comp: str, duration: float = 6.0):
    from drmpc_verify.sim import simulate

    sc = preset("paper-dob19").with_reading(compensation=comp)
    return sc, simulate(sc, duration=duration)


def test_continuous_mode_residual_is_the_observer_error():
    sc, r = _run("continuous")
    assert r.metadata["reading"]["compensation"] == "continuous"
    assert r.summary().reading["compensation"] == "continuous"
    # the plant's velocity mismatch is e_dv(t) itself: the two integrals are the same number
    np.testing.assert_array_equal(r.int_abs_residual_dv, r.int_abs_e_dv)


def test_held_residual_is_larger_than_the_observer_error_late():
    sc, r = _run("held", duration=20.0)
    K = r.int_abs_e_dv.size
    late = slice(K // 2, K)
    # held: |d_v(tau) - dhat_v(t_k)| >= | |d_v(tau) - d_v(t_k)| - |e_dv(t_k)| |, so once the
    # observer has converged the held mismatch is of order delta^2/2 |d_v'|, far above int|e_dv|
    assert np.all(r.int_abs_residual_dv[late] > 10 * r.int_abs_e_dv[late])


def test_predictive_residual_bounded_by_state_error():
    """|d_v(tau) - C e^{W s} dhat(t_k)| = |C e^{W s} e_d(t_k)| <= ||C|| ||e_d(t_k)|| (W skew)."""
    from scipy.linalg import expm

    sc, r = _run("predictive")
    obs = design_observer(sc.observer)
    Cn = float(np.linalg.norm(np.asarray(obs.C, dtype=float)))
    delta = sc.horizon.delta
    # e_d(t) = e^{(W - LC) t} e_d(0), e_d(0) = d(0) (dhat(0) = 0, Algorithm 1)
    ed0 = exosystem_state(sc.disturbance, sc.observer.frequencies, sc.observer.C, 0.0)
    for k in range(0, r.int_abs_residual_dv.size, 7):
        bound = delta * Cn * float(np.linalg.norm(expm(obs.A_err * r.t[k]) @ ed0))
        # slack: RK4 observer state and Simpson quadrature of the residual
        assert r.int_abs_residual_dv[k] <= bound * (1 + RTOL) + ATOL


@pytest.mark.slow
def test_predictive_restores_offset_free_tracking():
    """Held settles near 1e-4 m with DOB (19); continuous and predictive go to ~0."""
    out = {}
    for comp in COMPENSATIONS:
        _, r = _run(comp, duration=30.0)
        out[comp] = float(np.max(np.linalg.norm(r.p_rf[-100:], axis=1)))
    assert out["held"] > 1e-6
    assert out["continuous"] < 1e-3 * out["held"]
    assert out["predictive"] < 1e-3 * out["held"]


def test_predictive_monitors_use_the_recorded_residual():
    from drmpc_verify.monitors.core import monitor

    sc, r = _run("predictive")
    rep = monitor(r, scenario=sc)
    names = [n for n in rep.names if n.startswith("predictive.")]
    assert names == [
        "predictive.mismatch",
        "predictive.eq34",
        "predictive.eq35",
        "predictive.eq49",
    ]
    assert all(rep[n].kind == "repaired" and rep[n].n_evaluated > 0 for n in names)
    assert not rep.failed(kinds=("theorem", "proof", "repaired"))
    np.testing.assert_array_equal(rep["predictive.mismatch"].lhs, r.int_abs_residual_dv)
    # the held-compensation monitors do not apply to this run
    assert "held.mismatch" not in rep and "lemma3.1_held" not in rep
    sc_h, r_h = _run("held")
    rep_h = monitor(r_h, scenario=sc_h)
    assert "held.mismatch" in rep_h and not any(n.startswith("predictive.") for n in rep_h.names)
