"""Certified sup of harmonic signals (Assumption 1, (33)): checked against sampling and mpmath.

The enclosure must contain the dense float-sampled maximum and the 50-digit
mpmath optimum (root of the derivative near the reported ``t_at``).
"""

from __future__ import annotations

import json
import math

import mpmath as mp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drmpc_verify.errors import ScenarioError
from drmpc_verify.rigorous.harmonic import SupEnclosure, harmonic_sup
from tests.tolerances import MP_DPS, RTOL_FLOAT

#: disturbance (33) of Sec. VI as sine terms (an input): 0.0024 sin(2.5t + 1) + 0.0019 cos(1.25t)
TERMS_33 = [(0.0024, 2.5, 1.0), (0.0019, 1.25, math.pi / 2)]
RTOL = 1e-9  # the default rtol of harmonic_sup


def _float_signal(terms, t, derivative=0):
    t = np.asarray(t, dtype=float)
    v = np.zeros_like(t)
    for A, c, phi in terms:
        if derivative == 0:
            v += A * np.sin(c * t + phi)
        else:
            v += A * c * np.cos(c * t + phi)
    return v


def _mp_signal(terms, derivative=0):
    def f(t):
        acc = mp.mpf(0)
        for A, c, phi in terms:
            A, c, phi = mp.mpf(A), mp.mpf(c), mp.mpf(phi)
            acc += A * mp.sin(c * t + phi) if derivative == 0 else A * c * mp.cos(c * t + phi)
        return acc

    return f


def _mp_local_max(terms, t0, derivative=0):
    """|d^(m)| at the root of its derivative near t0, to MP_DPS digits."""
    with mp.workdps(MP_DPS):
        f = _mp_signal(terms, derivative)
        try:
            ts = mp.findroot(lambda t: mp.diff(f, t), mp.mpf(t0), verify=False)
            ok = abs(ts - t0) <= 1 and abs(mp.diff(f, ts)) <= mp.mpf(10) ** (-MP_DPS // 2) * (
                1 + abs(f(ts))
            )
        except (ZeroDivisionError, ValueError):
            ok = False
        if not ok:
            # Newton left the peak (high harmonics): golden section on |f| near t0 instead
            h = mp.mpf(0.05) * 2 * mp.pi / max(mp.mpf(c) for _, c, _ in terms)
            lo, hi = mp.mpf(t0) - h, mp.mpf(t0) + h
            g = (mp.sqrt(5) - 1) / 2
            for _ in range(200):
                c1, d1 = hi - g * (hi - lo), lo + g * (hi - lo)
                if abs(f(c1)) >= abs(f(d1)):
                    hi = d1
                else:
                    lo = c1
            ts = (lo + hi) / 2
        return abs(f(ts)), ts


def _sampled_max(terms, T, n=400001, derivative=0):
    t = np.linspace(0.0, T, n)
    v = np.abs(_float_signal(terms, t, derivative))
    i = int(np.argmax(v))
    return float(v[i]), float(t[i])


@pytest.mark.parametrize("derivative", [0, 1])
def test_disturbance_33_encloses_sampling_and_mpmath(derivative: int) -> None:
    enc = harmonic_sup(TERMS_33, derivative=derivative)
    assert enc.periodic and enc.t_at is not None and 0.0 <= enc.lower <= enc.upper
    assert (enc.upper - enc.lower) <= RTOL * enc.lower * 1.01
    period = 2 * math.pi / 1.25
    s, ts = _sampled_max(TERMS_33, period, derivative=derivative)
    assert s <= enc.upper * (1 + RTOL_FLOAT)
    # the 50-digit optimum near t_at is inside the enclosure, and so is the one near the
    # sampled argmax (the global maximum over a period)
    for t0 in (enc.t_at, ts):
        v, _ = _mp_local_max(TERMS_33, t0, derivative)
        assert v <= mp.mpf(enc.upper)
    v, tstar = _mp_local_max(TERMS_33, enc.t_at, derivative)
    assert mp.mpf(enc.lower) <= v
    assert abs(tstar - enc.t_at) < 1e-6
    # the certified lower bound holds at t_at itself (50 digits)
    with mp.workdps(MP_DPS):
        assert mp.mpf(enc.lower) <= abs(_mp_signal(TERMS_33, derivative)(mp.mpf(enc.t_at)))


def test_disturbance_33_exceeds_declared_eta() -> None:
    # a finding, computed: the sup of (33) is above the eta = 0.0042 declared in Sec. VI
    enc = harmonic_sup(TERMS_33)
    s, _ = _sampled_max(TERMS_33, 2 * math.pi / 1.25)
    assert enc.lower > 0.0042 and s > 0.0042


def test_derivative_of_single_sinusoid_scales_by_frequency() -> None:
    e0 = harmonic_sup([(0.7, 3.0, 0.4)])
    e1 = harmonic_sup([(0.7, 3.0, 0.4)], derivative=1)
    assert e1.lower <= 0.7 * 3.0 <= e1.upper
    assert e0.lower <= 0.7 <= e0.upper


@settings(max_examples=30, deadline=None)
@given(
    A=st.floats(-1e3, 1e3).filter(lambda a: abs(a) > 1e-12),
    c=st.floats(1e-3, 1e3),
    phi=st.floats(-10.0, 10.0),
)
def test_single_sinusoid_is_its_amplitude(A: float, c: float, phi: float) -> None:
    enc = harmonic_sup([(A, c, phi)])
    assert enc.lower <= abs(A) <= enc.upper
    assert enc.upper - enc.lower <= 1e-13 * abs(A)
    assert enc.t_at is not None and enc.t_at >= 0.0
    with mp.workdps(MP_DPS):
        v = abs(mp.mpf(A) * mp.sin(mp.mpf(c) * mp.mpf(enc.t_at) + mp.mpf(phi)))
        assert mp.mpf(enc.lower) <= v


def test_equal_frequencies_are_merged() -> None:
    terms = [(1.0, 2.0, 0.3), (0.8, 2.0, 2.1)]
    enc = harmonic_sup(terms)
    with mp.workdps(MP_DPS):
        z = mp.mpf(1.0) * mp.expj(mp.mpf(0.3)) + mp.mpf(0.8) * mp.expj(mp.mpf(2.1))
        R = abs(z)
    assert mp.mpf(enc.lower) <= R <= mp.mpf(enc.upper)
    assert R < 1.0 + 0.8 - 0.1  # the phases partly cancel: not the sum of the amplitudes


def test_incommensurate_gives_sum_of_amplitudes() -> None:
    terms = [(1.0, 1.0, 0.0), (0.5, math.sqrt(2.0), 0.2)]
    enc = harmonic_sup(terms)
    assert not enc.periodic and enc.t_at is None
    assert enc.lower <= 1.5 <= enc.upper
    assert enc.upper - enc.lower <= 1e-14
    # sampling over a long horizon approaches (never exceeds) the sum
    s, _ = _sampled_max(terms, 2000.0, n=2000001)
    assert 1.45 < s <= enc.upper


def test_incommensurate_class_with_two_harmonics() -> None:
    # {1, 2} is one class (periodic part), sqrt(2) another: sup = sup|class| + 0.3
    terms = [(1.0, 1.0, 0.0), (0.5, 2.0, 0.2), (0.3, math.sqrt(2.0), 0.0)]
    enc = harmonic_sup(terms)
    part = harmonic_sup(terms[:2])
    assert not enc.periodic
    assert enc.lower <= part.upper + 0.3 and part.lower + 0.3 <= enc.upper
    assert enc.upper - enc.lower <= 1e-8
    assert enc.upper < 1.8  # strictly below the sum of amplitudes


def test_rationally_dependent_classes_stay_sound() -> None:
    # 1, sqrt(2), 1 + sqrt(2): pairwise incommensurate but dependent; the enclosure
    # may be wide, but its lower bound must be attained
    terms = [(1.0, 1.0, 0.0), (0.5, math.sqrt(2.0), 0.2), (0.3, 1.0 + math.sqrt(2.0), 0.0)]
    enc = harmonic_sup(terms)
    assert enc.lower <= enc.upper <= 1.8 + 1e-12
    s, _ = _sampled_max(terms, 500.0, n=500001)
    assert s <= enc.upper
    if enc.t_at is not None:
        with mp.workdps(MP_DPS):
            assert mp.mpf(enc.lower) <= abs(_mp_signal(terms)(mp.mpf(enc.t_at)))


@st.composite
def commensurate_terms(draw):
    # a dyadic base frequency, so that every k * base is an exact float multiple
    base = draw(st.integers(4, 320)) / 64.0
    n = draw(st.integers(1, 3))
    ks = draw(st.lists(st.integers(1, 6), min_size=n, max_size=n))
    terms = []
    for k in ks:
        A = draw(st.floats(-2.0, 2.0).filter(lambda a: abs(a) > 1e-3))
        phi = draw(st.floats(-math.pi, math.pi))
        terms.append((A, k * base, phi))
    return terms, base


@settings(max_examples=30, deadline=None)
@given(tb=commensurate_terms(), derivative=st.sampled_from([0, 1]))
def test_random_commensurate(tb, derivative: int) -> None:
    terms, base = tb
    enc = harmonic_sup(terms, derivative=derivative)
    assert enc.periodic
    assert 0.0 <= enc.lower <= enc.upper
    s, ts = _sampled_max(terms, 2 * math.pi / base, n=20001, derivative=derivative)
    # the float samples carry an absolute round-off of a few ulps of sum |A c^m| (terms
    # that cancel, e.g. sin(x) + sin(x + pi), leave only that round-off)
    fl_err = 8 * 2.0**-52 * sum(abs(A) * (c if derivative else 1.0) for A, c, _ in terms)
    assert s <= enc.upper * (1 + RTOL_FLOAT) + fl_err
    if enc.periodic:
        assert enc.t_at is not None
        v, _ = _mp_local_max(terms, enc.t_at, derivative)
        assert mp.mpf(enc.lower) <= v * (1 + mp.mpf("1e-30"))
        assert enc.upper - enc.lower <= RTOL * enc.lower * 1.01 + 1e-300
        # the true maximum near the sampled argmax does not exceed the upper bound
        v2, _ = _mp_local_max(terms, ts, derivative)
        assert v2 <= mp.mpf(enc.upper)


def test_constant_and_zero_signals() -> None:
    e = harmonic_sup([(2.0, 0.0, 0.5)])
    assert e.lower <= 2.0 * math.sin(0.5) <= e.upper and e.upper - e.lower < 1e-15
    d = harmonic_sup([(2.0, 0.0, 0.5)], derivative=1)
    assert (d.lower, d.upper) == (0.0, 0.0)
    z = harmonic_sup([])
    assert (z.lower, z.upper) == (0.0, 0.0)
    offset = harmonic_sup([(1.0, 0.0, math.pi / 2), (0.5, 3.0, 0.0)])  # 1 + 0.5 sin(3t)
    assert offset.lower <= 1.5 <= offset.upper


def test_exact_cancellation_gives_zero_width_near_zero() -> None:
    e = harmonic_sup([(1.0, 1.0, 0.5), (-1.0, 1.0, 0.5)])
    assert e.lower == 0.0 and e.upper < 1e-30


@pytest.mark.parametrize(
    "terms",
    [
        [(1.0, -1.0, 0.0)],
        [(math.nan, 1.0, 0.0)],
        [(1.0, math.inf, 0.0)],
        [(1.0, 2.0)],
        [("a", 1.0, 0.0)],
        5,
    ],
)
def test_malformed_terms_raise(terms) -> None:
    with pytest.raises(ScenarioError) as info:
        harmonic_sup(terms)
    assert isinstance(info.value, ValueError) and "\n" not in str(info.value)


@pytest.mark.parametrize(
    "kw", [{"derivative": 2}, {"derivative": True}, {"rtol": 0.0}, {"rtol": math.nan}]
)
def test_bad_options_raise(kw) -> None:
    with pytest.raises(ScenarioError):
        harmonic_sup(TERMS_33, **kw)


def test_to_dict_is_json_safe() -> None:
    for enc in (harmonic_sup(TERMS_33), harmonic_sup([(1.0, 1.0, 0.0), (1.0, math.sqrt(3), 0)])):
        assert isinstance(enc, SupEnclosure)
        d = json.loads(json.dumps(enc.to_dict(), allow_nan=False))
        assert d["lower"] == enc.lower and d["upper"] == enc.upper
        assert d["t_at"] == enc.t_at and d["periodic"] == enc.periodic
