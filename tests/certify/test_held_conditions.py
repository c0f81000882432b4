"""The repaired conditions of the held compensation (docs/derivations/held-compensation.md)."""

from __future__ import annotations

import math

import mpmath as mp
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from drmpc_verify.certify import certify
from drmpc_verify.certify.conditions import analyse
from drmpc_verify.scenario import Reading, preset

SYM = Reading(tightening="symmetric", lambda_r="tightened")
HELD_IDS = {"lemma3.1_held", "lemma3.2_held"}
#: mpmath against the arb enclosures: relative
RTOL_MP = 1e-12


def _sc(name: str = "paper-dob14"):
    return preset(name).replace({"disturbance.eta": 0.0044})


@pytest.mark.parametrize("comp", ["held", "continuous"])
def test_repaired_conditions_only_under_held(comp):
    an = analyse(
        _sc(), reading=Reading(tightening="symmetric", lambda_r="tightened", compensation=comp)
    )
    ids = {c.id for c in an.conditions if c.source == "repaired"}
    assert ids == (HELD_IDS if comp == "held" else set())
    assert ("theorem2_held_radius" in an.quantities) == (comp == "held")


def test_predictive_certificate_equals_continuous_for_dob19():
    sc = _sc("paper-dob19")
    a = certify(sc, reading=Reading(compensation="continuous")).to_dict()
    b = certify(sc, reading=Reading(compensation="predictive")).to_dict()
    strip = ("input_hash", "reading")
    assert {k: v for k, v in a.items() if k not in strip} == {
        k: v for k, v in b.items() if k not in strip
    }


def _mp_rate_sup(sc) -> mp.mpf:
    """Lower bound of sup|d_v'| on a fine grid (mpmath, 50 digits): the harmonic (33) is periodic
    with period 2 pi / gcd of the frequencies (here 2 pi / 1.25)."""
    mp.mp.dps = 50
    terms = [t.as_sine() for t in sc.disturbance.terms]
    per = 2 * mp.pi / mp.mpf("1.25")
    best = mp.mpf(0)
    n = 4000
    for i in range(n):
        t = per * i / n
        v = sum(mp.mpf(A) * mp.mpf(c) * mp.cos(mp.mpf(c) * t + mp.mpf(ph)) for A, c, ph in terms)
        best = max(best, abs(v))
    return best


@pytest.mark.parametrize("name", ["paper-dob14", "paper-dob19"])
def test_lemma31_held_recomputed_in_mpmath(name):
    sc = _sc(name)
    an = analyse(sc, reading=SYM)
    c = an.condition("lemma3.1_held")
    mp.mp.dps = 50
    a, T, d = mp.mpf(sc.robot.a), mp.mpf(sc.horizon.T), mp.mpf(sc.horizon.delta)
    v, e = mp.mpf(an.varrho), mp.mpf(an.eps)
    vr = mp.mpf(abs(sc.reference.vr))
    K = mp.sqrt(mp.mpf(sc.terminal.k1) ** 2 + mp.mpf(sc.terminal.k2) ** 2)
    r = (a - v) * (1 - mp.sqrt(2) * vr / (a - v)) / K  # lambda_r "tightened"
    rhs = mp.e ** (-a * T) * (r - e) / d
    assert float(rhs) == pytest.approx(c.rhs, rel=RTOL_MP)
    # lhs = varrho + delta sup|d_v'| / 2: sup|d_v'| between a grid maximum and sum |A c|
    D_lo = _mp_rate_sup(sc)
    D_hi = sum(abs(mp.mpf(t.amplitude) * mp.mpf(t.frequency)) for t in sc.disturbance.terms)
    assert float(v + d * D_lo / 2) * (1 - RTOL_MP) <= c.lhs <= float(v + d * D_hi / 2)
    # the second repaired condition: varrho + delta D/2 <= e^{-aT} r / (T - delta)
    c2 = an.condition("lemma3.2_held")
    assert float(mp.e ** (-a * T) * r / (T - d)) == pytest.approx(c2.rhs, rel=RTOL_MP)
    assert c2.lhs == pytest.approx(c.lhs, rel=RTOL_MP)


def test_held_verdict_never_holds_when_the_repair_fails():
    sc = _sc()
    an = analyse(sc, reading=SYM)
    hi = an.varrho_sets["lemma3.1_held"][-1][1]
    # just above the repaired Lemma 3 (1)'s set: the paper's own Lemma 3 (1) still holds there
    v = hi * (1 + 1e-3)
    bad = analyse(sc, reading=SYM, varrho=v, eps=an.eps)
    assert bad.condition("lemma3.1_held").verdict == "fails"
    assert bad.verdict == "fails"
    cont = analyse(
        sc,
        reading=Reading(tightening="symmetric", lambda_r="tightened", compensation="continuous"),
        varrho=v,
        eps=an.eps,
    )
    assert cont.condition("lemma3.1").verdict == "holds"


def test_radius_solves_alpha_equals_sigma():
    """rho* = alpha^{-1}(sigma) recomputed with brentq on alpha(s) = min(Q) int_0^delta
    max(0, s - M tau)^2 dtau (numerical quadrature, not the closed form)."""
    sc = _sc()
    an = analyse(sc, reading=SYM)
    q = an.quantities
    d = sc.horizon.delta
    M = (sc.robot.a - an.varrho) + abs(sc.reference.vr)  # symmetric tightening
    qmin = min(sc.weights.Q)

    def alpha(s: float) -> float:
        return qmin * quad(lambda t: max(0.0, s - M * t) ** 2, 0.0, d, epsabs=1e-16)[0]

    for nm, sig in (
        ("theorem2_held_radius", "theorem2_held_sigma"),
        ("theorem2_held_radius_limit", "theorem2_held_sigma_limit"),
    ):
        s_val = q[sig].value
        root = brentq(lambda s, s_val=s_val: alpha(s) - s_val, 0.0, 10.0, xtol=1e-14)
        assert q[nm].lower <= root * (1 + 1e-9) and root * (1 - 1e-9) <= q[nm].upper


def test_held_mismatch_bound_against_quadrature():
    """Step 2 on a simulated held run: int |d_v - dhat_v(t_k)| <= delta |e_dv(t_k)| +
    delta^2/2 sup|d_v'| (scipy quad on the scenario's disturbance)."""
    from drmpc_verify.paper.disturbances import signal_from_scenario
    from drmpc_verify.sim import simulate

    sc = _sc()
    r = simulate(sc, duration=3.0)
    sig = signal_from_scenario(sc)
    d = sc.horizon.delta
    D = sum(abs(t.amplitude * t.frequency) for t in sc.disturbance.terms)
    for k in range(0, r.u_star.shape[0], 5):
        tk = float(r.t[k])
        ik = quad(
            lambda s, k=k: abs(float(sig.value(s)) - r.dhat[k]), tk, tk + d, epsabs=1e-15, limit=100
        )[0]
        assert ik <= d * abs(r.e_dv[k]) + 0.5 * d * d * D
        assert ik == pytest.approx(r.int_abs_residual_dv[k], rel=1e-6, abs=1e-13)


def test_design_under_held_certifies_both_presets():
    from drmpc_verify.design import design

    for name in ("paper-dob14", "paper-dob19"):
        res = design(_sc(name), reading=SYM)
        assert res.success, res.infeasibility and res.infeasibility.summary
        cert = certify(res.scenario)
        assert cert.verdict == "holds"
        assert {c.id for c in cert.conditions} >= HELD_IDS
        assert math.isfinite(cert.analysis.quantities["theorem2_held_radius"].upper)
        assert res.scenario.reading.compensation == "held"


def test_compensation_comparison_columns():
    from drmpc_verify.certify.compare import compare_compensations

    c14 = compare_compensations(_sc(), tightening="symmetric", lambda_r="tightened")
    assert c14.columns == ("as printed", "continuous", "held")
    c19 = compare_compensations(_sc("paper-dob19"), tightening="symmetric", lambda_r="tightened")
    assert c19.columns[-1] == "predictive"
    rows = {r[0]: r for r in c14.rows()}
    # the repaired conditions appear only in the held column; the paper's in every column
    assert rows["lemma3.1_held"][2:4] == ["—", "—"]
    assert rows["lemma3.1_held"][4].startswith(("holds", "fails", "inconclusive"))
    assert all(cell != "—" for cell in rows["lemma3.1"][2:])
    assert rows["remark2"][2] == "—"  # a claim, not a condition the paper states
    s = c14.summary()
    assert s["held"]["radius"] is not None and s["continuous"]["radius"] is None
    # as printed: the worst of the paper's own conditions of the continuous certificate
    cont = c14.certificates["continuous"]
    paper = [x.verdict for x in cont.conditions if x.source == "paper"]
    assert s["as printed"]["verdict"] == (
        "fails" if "fails" in paper else "inconclusive" if "inconclusive" in paper else "holds"
    )
