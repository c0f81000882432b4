"""Conditions of Sec. V: margins against an independent 50-digit mpmath evaluation of the paper's
formulas, verdict soundness, the varrho sets, and closed-form findings."""

from __future__ import annotations

import math

import mpmath
import pytest
from hypothesis import given
from hypothesis import strategies as st

from drmpc_verify import Reading, preset
from drmpc_verify.certify.conditions import analyse, verdict_of
from tests.tolerances import MP_DPS


def _bounded(sc, eta, rate):
    return sc.replace({"disturbance": {"model": "bounded", "eta": eta, "rate_bound": rate}})


def mp_margins(sc, varrho, eps, reading):
    """The paper's formulas, written out independently, at 50 digits."""
    with mpmath.workdps(MP_DPS):
        f = mpmath.mpf
        a, vr = f(sc.robot.a), abs(f(sc.reference.vr))
        k1, k2 = f(sc.terminal.k1), f(sc.terminal.k2)
        T, d = f(sc.horizon.T), f(sc.horizon.delta)
        v, e = f(varrho), f(eps)
        base = a if reading.lambda_r == "literal" else a - v
        lam = mpmath.sqrt(2) * vr / base
        r = (a - v) * (1 - lam) / mpmath.sqrt(k1**2 + k2**2)
        out = {
            "eps_lt_r": r - e,
            "lemma3.1": mpmath.exp(-a * T) * (r - e) / d - v,
            "lemma3.2": e - r * (T - d) / T,
            "lemma1.vr": base / mpmath.sqrt(2) - vr
            if reading.lambda_r == "tightened"
            else a / mpmath.sqrt(2) - vr,
            "theorem1.1": v - f(sc.disturbance.eta),
        }
        if r > 0:
            out["lemma4"] = min(k1, k2) * d - mpmath.log(r / e)
        for i, (p, q, k) in enumerate(
            zip(sc.weights.P, sc.weights.Q, (sc.terminal.k1, sc.terminal.k2), strict=True), 1
        ):
            P, Q, K = f(p), f(q), f(k)
            out[f"lemma1.pq{i}"] = f(1) / 4 - P * Q
            if 1 - 4 * P * Q > 0:
                s = mpmath.sqrt(1 - 4 * P * Q)
                out[f"lemma1.k{i}"] = min(K - (1 - s) / (2 * P), (1 + s) / (2 * P) - K)
        return out


@given(
    a=st.floats(0.05, 0.5),
    vr=st.floats(0.0, 0.05),
    k1=st.floats(0.2, 3),
    k2=st.floats(0.2, 3),
    p=st.floats(0.05, 2),
    q=st.floats(0.05, 2),
    varrho_frac=st.floats(0, 0.2),
    eps_frac=st.floats(0.5, 1.2),
    eta=st.floats(1e-4, 0.02),
    tight=st.sampled_from(["shift", "symmetric"]),
    lam=st.sampled_from(["literal", "tightened"]),
)
def test_margins_enclose_mpmath_and_verdicts_are_sound(
    a, vr, k1, k2, p, q, varrho_frac, eps_frac, eta, tight, lam
):
    sc = _bounded(preset("paper-dob14"), eta, 0.001).replace(
        {
            "robot.a": a,
            "reference.vr": vr,
            "terminal.k1": k1,
            "terminal.k2": k2,
            "weights.P": [p, p * 1.1],
            "weights.Q": [q, q * 0.9],
        }
    )
    rd = Reading(tightening=tight, lambda_r=lam)
    varrho = varrho_frac * a
    r_guess = (a - varrho) * 0.9 / math.hypot(k1, k2)
    eps = max(1e-6, eps_frac * r_guess)
    an = analyse(sc, reading=rd, varrho=varrho, eps=eps)
    mp = mp_margins(sc, varrho, eps, rd)
    checked = 0
    for c in an.conditions:
        if c.id not in mp:
            continue
        m = mp[c.id]
        assert c.margin_lower <= m <= c.margin_upper, (c.id, c.margin_lower, m, c.margin_upper)
        if c.verdict == "holds":
            assert (m > 0) if c.strict else (m >= 0), c.id
        elif c.verdict == "fails":
            assert (m <= 0) if c.strict else (m < 0), c.id
        checked += 1
    assert checked >= 6  # lemma1.k* drop out when p q >= 1/4, lemma4 when r <= 0


def test_verdict_rules():
    assert verdict_of(0.0, 1.0, strict=False) == "holds"
    assert verdict_of(0.0, 1.0, strict=True) == "inconclusive"
    assert verdict_of(-1e-20, 1.0, strict=False) == "inconclusive"
    assert verdict_of(-2.0, -1.0, strict=False) == "fails"
    assert verdict_of(-1.0, 0.0, strict=True) == "fails"


def test_feasible_varrho_endpoints_are_condition_boundaries():
    sc = _bounded(preset("paper-dob14"), 0.003, 0.01)
    rd = Reading(tightening="symmetric", lambda_r="tightened")
    an = analyse(sc, reading=rd)
    assert an.verdict == "holds"
    [[lo, hi]] = an.feasible_varrho
    assert lo < an.varrho < hi
    # just outside the set, some varrho-dependent condition fails; just inside, all hold
    for v, expect in (
        (lo * (1 - 1e-6), "fails"),
        (hi * (1 + 1e-6), "fails"),
        (0.5 * (lo + hi), "holds"),
    ):
        got = analyse(sc, reading=rd, varrho=v, eps=an.eps).verdict
        assert got == expect, (v, got)


def test_literal_reading_terminal_inputs_leave_the_tightened_set():
    # Found by the toolkit: under lambda_r = literal, sup over Omega_r of the tightened-set index of
    # (13) is 1 + varrho sqrt(2)|vr|/a^2 > 1.  Check by brute force on the boundary of Omega_r.
    import numpy as np

    from drmpc_verify.paper.terminal import r_value, terminal_control

    sc = preset("paper-dob14")
    v = 0.008
    an = analyse(sc, varrho=v)
    c = an.condition("lemma1.eq11")
    assert c.verdict == "fails"
    a, rho, vr = sc.robot.a, sc.robot.rho, sc.reference.vr
    k1, k2 = sc.terminal.k1, sc.terminal.k2
    r = r_value(a, vr, k1, k2, v, "literal")
    worst = 0.0
    for phi in np.linspace(0, 2 * np.pi, 721):
        p = r * np.array([math.cos(phi), math.sin(phi)])
        for th in np.linspace(-np.pi, np.pi, 361):
            u = terminal_control(p, th, k1, k2, vr, rho)
            worst = max(worst, (abs(u[0]) + v) / a + abs(u[1]) * rho / a)
    assert worst > 1.0
    assert math.isclose(worst, c.lhs, rel_tol=1e-4)


def test_varrho_override_validation():
    from drmpc_verify import ScenarioError

    with pytest.raises(ScenarioError):
        analyse(preset("paper-dob14"), varrho=-1.0)
    with pytest.raises(ScenarioError):
        analyse(preset("paper-dob14"), eps=0.0)


def test_conflicts_are_reported_when_no_varrho_works():
    sc = _bounded(preset("paper-dob14"), 0.05, 0.01)  # eta far above what Lemma 3 allows
    an = analyse(sc, reading=Reading(tightening="symmetric", lambda_r="tightened"))
    assert an.feasible_varrho == []
    ids = {tuple(sorted(c["conditions"])) for c in an.conflicts}
    assert any("theorem1.1" in pair for pair in ids)
    assert an.verdict == "fails"


@pytest.mark.parametrize("compensation", ["continuous", "held"])
@pytest.mark.parametrize("name", ["paper-dob14", "paper-dob19"])
def test_condition_table_is_the_one_definition(name: str, compensation: str) -> None:
    """Every varrho/eps condition of a certificate is a row of the table (FORMULAS): its
    margin is the row's formula at the certificate's (varrho, eps), and its strictness the
    row's; the repaired rows appear only under the held reading."""
    from flint import arb

    from drmpc_verify.certify.context import _build_ctx
    from drmpc_verify.certify.table import FORMULAS

    sc = preset(name)
    rd = Reading(
        tightening=sc.reading.tightening, lambda_r=sc.reading.lambda_r, compensation=compensation
    )
    an = analyse(sc, reading=rd)
    dyn = [c for c in an.conditions if c.depends_on]
    assert dyn and all(c.id in FORMULAS for c in dyn)
    held = {c.id for c in dyn} & {"lemma3.1_held", "lemma3.2_held"}
    assert bool(held) == (compensation == "held")
    cx = _build_ctx(sc, rd)
    for c in dyn:
        fn, strict = FORMULAS[c.id]
        _, _, m = fn(cx, arb(an.varrho), arb(an.eps))
        assert c.strict == strict
        assert m.contains(arb(c.margin)) or not m.is_finite()
