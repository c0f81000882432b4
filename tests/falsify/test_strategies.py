"""The public Hypothesis strategies: what they draw is inside the sets they promise, checked
independently of the code that computed the sets; and they shrink to readable cases."""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, find, given, settings
from hypothesis import strategies as st

from drmpc_verify.certify.conditions import analyse
from drmpc_verify.falsify import strategies as S
from drmpc_verify.paper.observers import exosystem_state
from drmpc_verify.scenario import preset
from tests.tolerances import MP_DPS, RTOL_FLOAT


def scaled(fraction: float, **kw):
    """Settings with the profile's example count scaled by ``fraction`` (at least 2)."""
    n = max(2, math.ceil(settings.default.max_examples * fraction))
    return settings(
        max_examples=n,
        deadline=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
        **kw,
    )


def FIND(n):
    # no explain phase: it re-runs the strategy ~100 times after shrinking
    # derandomized: the shrunk example is asserted, and a random run may stop shrinking elsewhere
    return settings(
        database=None, derandomize=True, max_examples=n, phases=[Phase.generate, Phase.shrink]
    )


def _inside(iv_list, x):
    return any(lo <= x <= hi for lo, hi in iv_list)


# --------------------------------------------------------------------------- building blocks
def test_round_values_are_inside_and_coarse_first():
    vals = S.round_values_in(0.21922, 2.2807, first=(1.2,))
    assert vals[0] == 1.2
    assert all(0.21922 < v < 2.2807 for v in vals)
    assert vals[1:3] == [1.0, 2.0]
    assert len(set(vals)) == len(vals)
    # an interval with no round value still yields a value inside
    assert S.round_values_in(0.1234, 0.1235, steps=(0.5,)) == [pytest.approx(0.12345)]


@given(p=st.sampled_from((0.4, 0.2, 1.0, 0.1)), q=st.sampled_from((0.2, 0.05, 0.1)), data=st.data())
def test_gains_are_inside_lemma1_interval(p, q, data):
    k = data.draw(S.gains(p, q))
    # independent check: p k^2 - k + q < 0 exactly (mpmath), i.e. k strictly between the roots
    with mpmath.workdps(MP_DPS):
        P, Q, K = mpmath.mpf(p), mpmath.mpf(q), mpmath.mpf(k)
        assert P * K * K - K + Q < 0


def test_gains_empty_when_pq_too_large():
    assert S.gains(1.0, 0.3).is_empty


@given(S.weights())
def test_weights_satisfy_lemma1(w):
    P, Q = w
    assert all(p * q < 0.25 for p, q in zip(P, Q, strict=True))


@given(data=st.data(), eta=st.sampled_from((0.003, 0.0042)))
def test_harmonic_dob19_disturbance_satisfies_assumption2(data, eta):
    o = preset("paper-dob19").observer
    dist = data.draw(S.harmonic_disturbances(eta=eta, frequencies=o.frequencies, C=o.C))
    sc = preset("paper-dob19").replace({"disturbance": dist})
    d0 = exosystem_state(sc.disturbance, o.frequencies, o.C)
    assert d0 is not None  # in the observer's class
    Cn = float(np.linalg.norm(o.C))
    assert float(np.linalg.norm(d0)) <= eta / Cn * (1 + RTOL_FLOAT)
    # Assumption 1 follows: sampled |d_v| <= eta
    t = np.linspace(0, 20, 4001)
    dv = sum(h.amplitude * np.sin(h.frequency * t + h.as_sine()[2]) for h in sc.disturbance.terms)
    assert np.max(np.abs(dv)) <= eta * (1 + RTOL_FLOAT)


@given(data=st.data())
def test_harmonic_dob14_disturbance_satisfies_assumption1(data):
    dist = data.draw(S.harmonic_disturbances(eta=0.004))
    assert sum(t["amplitude"] for t in dist["terms"]) <= 0.004 * (1 + RTOL_FLOAT)
    freqs = [t["frequency"] for t in dist["terms"]]
    assert len(set(freqs)) == len(freqs)


@given(data=st.data())
def test_bounded_and_constant_disturbances(data):
    b = data.draw(S.bounded_disturbances(eta=0.003, rate_max=0.02))
    assert 0 < b["rate_bound"] <= 0.02 and b["eta"] == 0.003
    c = data.draw(S.constant_disturbances(eta=0.003))
    assert abs(c["value"]) <= 0.003


def test_disturbances_respect_the_observer_class():
    sc = preset("paper-dob19")
    d = find(S.disturbances(sc), lambda x: True)
    assert d["model"] == "harmonic"
    assert sorted(t["frequency"] for t in d["terms"]) == sorted(sc.observer.frequencies)


# --------------------------------------------------------------------------- varrho ceiling
def _base():
    return preset("paper-dob14").replace(
        {
            "disturbance": {"model": "constant", "eta": 1e-6, "value": 0.0},
            "design": {},
            "reading.tightening": "symmetric",
            "reading.lambda_r": "tightened",
        }
    )


def test_varrho_ceiling_is_the_edge_of_lemmas_3_and_4():
    sc = _base()
    vmax = S.varrho_ceiling(sc)
    assert 0 < vmax < sc.robot.a
    below = analyse(sc, varrho=vmax * (1 - 1e-3))
    assert below.feasible_eps, "just below the ceiling some eps must satisfy Lemmas 3-4"
    above = analyse(sc, varrho=vmax * (1 + 1e-3))
    for lo, hi in above.feasible_eps:
        ch = analyse(sc, varrho=vmax * (1 + 1e-3), eps=0.5 * (lo + hi))
        assert ch.verdict != "holds"


# --------------------------------------------------------------------------- certified designs
@scaled(0.5)
@given(
    S.certified_scenarios(
        observers=("dob14",), disturbance_models=("constant", "bounded"), duration=1.0
    )
)
def test_certified_scenarios_are_certified(sc):
    an = analyse(sc)
    assert an.verdict == "holds"
    assert an.varrho_source == "scenario" and an.eps_source == "scenario"
    # the draws are where the brief says: gains in Lemma 1's interval, varrho in the feasible set
    from drmpc_verify.paper.terminal import gain_interval

    for k, p, q in (
        (sc.terminal.k1, sc.weights.P[0], sc.weights.Q[0]),
        (sc.terminal.k2, sc.weights.P[1], sc.weights.Q[1]),
    ):
        lo, hi = gain_interval(p, q)
        assert lo < k < hi
    assert _inside(an.feasible_varrho, sc.varrho)
    assert _inside(an.feasible_eps, sc.eps)
    assert sc.simulation.duration == pytest.approx(1.0)
    assert sc.disturbance.eta <= sc.varrho


@pytest.mark.skipif(not S.harmonic_certifiable(), reason="needs drmpc_verify.rigorous.harmonic")
@scaled(0.2)
@given(
    S.certified_scenarios(observers=("dob19",), horizon_choices=S.SHORT_HORIZONS[:1], duration=1.0)
)
def test_certified_dob19_scenarios_are_certified_and_in_class(sc):
    an = analyse(sc)
    assert an.verdict == "holds"
    assert _inside(an.feasible_varrho, sc.varrho) and _inside(an.feasible_eps, sc.eps)
    d0 = exosystem_state(sc.disturbance, sc.observer.frequencies, sc.observer.C)
    assert d0 is not None
    # Theorem 1 (2), recomputed from the certificate's own peak enclosure
    peak = an.quantities["transient_peak"].upper
    assert sc.disturbance.eta * peak <= sc.varrho


@pytest.mark.skipif(not S.harmonic_certifiable(), reason="needs drmpc_verify.rigorous.harmonic")
@scaled(0.2)
@given(
    S.certified_scenarios(
        observers=("dob14",),
        disturbance_models=("harmonic",),
        horizon_choices=S.SHORT_HORIZONS[:1],
        duration=1.0,
    )
)
def test_certified_harmonic_dob14_scenarios(sc):
    an = analyse(sc)
    assert an.verdict == "holds"
    assert sc.disturbance.model == "harmonic"
    # |d_v| <= sum |A_i| <= eta (Assumption 1) and sup|d'|/L1 < eta (what the strategy assumes)
    assert sum(h.amplitude for h in sc.disturbance.terms) <= sc.disturbance.eta * (1 + 1e-12)
    assert (
        sum(h.amplitude * h.frequency for h in sc.disturbance.terms) / sc.observer.L1
        < sc.disturbance.eta
    )


def test_certified_scenarios_shrink_to_the_paper_design():
    sc = find(
        S.certified_scenarios(observers=("dob14",), disturbance_models=("constant",)),
        lambda s: True,
        settings=FIND(5),
    )
    p = preset("paper-dob14")
    assert (sc.terminal.k1, sc.terminal.k2) == (p.terminal.k1, p.terminal.k2)
    assert sc.weights == p.weights
    assert sc.observer.L1 == p.observer.L1
    assert sc.horizon == p.horizon
    # fractions shrink to 1/2: eta is half the ceiling
    assert sc.disturbance.eta == pytest.approx(0.5 * S.varrho_ceiling(sc), rel=RTOL_FLOAT)
    # and the constant disturbance to its simplest value, d_v = eta
    assert sc.disturbance.value == sc.disturbance.eta


def test_certified_scenarios_reject_pairs_the_shrinker_cannot_fix():
    # a failing predicate still shrinks to a readable design: the gains that fail are round
    sc = find(
        S.certified_scenarios(observers=("dob14",), disturbance_models=("constant",)),
        lambda s: s.terminal.k1 > 1.9,
        settings=FIND(200),
    )
    assert sc.terminal.k1 == 2.0
    assert sc.terminal.k2 == 1.2


def test_error_state_pose_inverts_the_tracking_error():
    from drmpc_verify.falsify.evaluators import _initial_error, error_state_pose

    sc = preset("paper-dob14")
    for p, th in (((0.03, -0.01), 0.4), ((0.0, 0.05), -2.0)):
        pose = error_state_pose(sc, p, th)
        sc2 = sc.replace({"follower.pose0": pose})
        pe, the = _initial_error(sc2)
        np.testing.assert_allclose(pe, p, atol=1e-15)
        assert math.remainder(the - th, 2 * math.pi) == pytest.approx(0.0, abs=1e-15)
