"""falsify/: the claims registry, the analytic evaluators against SciPy, counterexample files.

The closed-loop claims are exercised by the property suite (``-m properties``); here the
pieces that do not need a closed loop are checked independently: the inverse of the
tracking error (4)-(5), the terminal-region excursion under (13) against ``solve_ivp`` on
the paper's (8), the registry's lookup, and the written counterexample replaying as the
same scenario.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from drmpc_verify import preset
from drmpc_verify.errors import OptionError
from drmpc_verify.falsify import (
    CLAIMS,
    FalsifyResult,
    Outcome,
    claim_names,
    error_state_pose,
    evaluate_claim,
    get_claim,
    omega_f_excursion,
    write_counterexample,
)
from drmpc_verify.paper.kinematics import error_rhs_eq8, tracking_error
from drmpc_verify.paper.observers import observer_names
from drmpc_verify.paper.terminal import terminal_control
from drmpc_verify.scenario import load_scenario

KINDS = {"theorem", "proof", "claim", "stronger", "analytic"}


def test_registry_is_consistent():
    names = claim_names()
    assert len(names) == len(set(names)) == len(CLAIMS) > 10
    for n in names:
        c = get_claim(n)
        assert c.name == n and c.kind in KINDS and c.reference and c.statement
        assert set(c.observers) <= set(observer_names())
        assert c.evaluator is not None or c.monitors, n  # every claim can be decided


def test_unknown_claim_lists_the_registered_ones():
    with pytest.raises(OptionError) as ei:
        get_claim("no-such-claim")
    assert "recursive-feasibility" in str(ei.value)


@pytest.mark.parametrize("p, th", [((0.01, -0.02), 0.3), ((-0.05, 0.0), -1.0), ((0.0, 0.0), 0.0)])
def test_error_state_pose_inverts_the_tracking_error(p, th):
    sc = preset("paper-dob14")
    pose = error_state_pose(sc, p, th)
    got_p, got_th = tracking_error(np.array(pose), np.array(sc.reference.pose0), "body")
    np.testing.assert_allclose(got_p, p, atol=1e-15)
    assert math.remainder(float(got_th) - th, 2 * math.pi) == pytest.approx(0.0, abs=1e-15)


def test_omega_f_excursion_matches_solve_ivp_on_eq8_under_eq13():
    sc = preset("paper-dob14")
    sc = sc.replace({"follower.pose0": error_state_pose(sc, (0.02, -0.015), 0.4)})
    k1, k2, vr, wr, rho = (
        sc.terminal.k1,
        sc.terminal.k2,
        sc.reference.vr,
        sc.reference.wr,
        sc.robot.rho,
    )

    def f(t, s):
        u = terminal_control(s[:2], s[2], k1, k2, vr, rho)
        return [*error_rhs_eq8(s[:2], s[2], u, vr, rho), wr - u[1]]

    D = 3.0
    out = omega_f_excursion(sc, duration=D, varrho=0.001)
    sol = solve_ivp(f, (0, D), [0.02, -0.015, 0.4], rtol=1e-11, atol=1e-14, dense_output=True)
    ts = np.linspace(0, D, 3001)
    pn = np.hypot(*sol.sol(ts)[:2])
    assert out["p_norm_max_ratio"] == pytest.approx(pn.max() / pn[0], rel=1e-6)
    assert out["p_norm_max_ratio"] <= 1.0 + 1e-9  # balls are invariant under (13) (Lemma 4)


def test_analytic_claim_holds_on_the_paper_design():
    out = evaluate_claim("omega-f-invariant", preset("paper-dob14"))
    assert isinstance(out, Outcome) and out.claim == "omega-f-invariant"
    assert out.margin >= 0 and not out.failed


def test_written_counterexample_replays_as_the_same_scenario(tmp_path):
    sc = preset("paper-dob19")
    c = get_claim("omega-f-invariant")
    res = FalsifyResult(
        property=c.name,
        found=True,
        examples_tried=3,
        counterexample=sc,
        outcome=Outcome(claim=c.name, margin=-0.5, normalized=-0.5, failed=True, details={}),
        seed=1,
        budget=3,
        elapsed=0.0,
        base="paper-dob19",
        statement=c.statement,
        reference=c.reference,
        kind=c.kind,
    )
    toml_p, json_p = write_counterexample(res, tmp_path, stem="cx")
    again = load_scenario(toml_p)
    label = {"name": "", "description": ""}
    assert again.to_dict() | label == sc.to_dict() | label  # the design, state and disturbance
    assert c.name in again.description and "margin -0.5" in again.description
    rep = json.loads(json_p.read_text())
    assert rep["property"] == c.name and rep["found"] is True
    assert rep["scenario_file"] == toml_p.name
