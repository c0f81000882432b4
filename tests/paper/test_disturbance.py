"""Disturbance signals: closed forms, derivatives, bounds by construction, reproducibility."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from drmpc_verify.errors import ScenarioError
from drmpc_verify.paper.disturbances import (
    CallableSignal,
    Signal,
    bounded_random_signal,
    check_disturbance,
    signal_from_scenario,
)
from drmpc_verify.scenario import Disturbance, preset

# tolerances of this module (absolute, on signals of size ~1e-3 m/s)
ATOL_CLOSED_FORM = 1e-15
RTOL_FD = 1e-6  # central difference with h = 1e-5 on smooth signals
GRID = np.linspace(0.0, 200.0, 400_001)  # dt = 5e-4 s


def test_harmonic_from_preset_is_eq33_independently_evaluated():
    sig = signal_from_scenario(preset("paper-dob14"))
    assert isinstance(sig, Signal)
    terms = preset("paper-dob14").disturbance.terms
    t = np.linspace(0.0, 30.0, 1001)
    expected = np.zeros_like(t)
    for h in terms:  # the scenario's own terms, each with its own function name
        f = np.sin if h.function == "sin" else np.cos
        expected += h.amplitude * f(h.frequency * t + h.phase)
    np.testing.assert_allclose(sig.value(t), expected, rtol=0, atol=ATOL_CLOSED_FORM)
    assert isinstance(sig.value(1.0), float)


def test_derivative_matches_central_difference():
    sig = signal_from_scenario(preset("paper-dob14"))
    t = np.linspace(0.0, 20.0, 201)
    h = 1e-5
    fd = (sig.value(t + h) - sig.value(t - h)) / (2 * h)
    scale = np.max(np.abs(fd))
    np.testing.assert_allclose(sig.derivative(t), fd, rtol=0, atol=RTOL_FD * scale)


def test_preset_disturbance_is_not_clipped_to_its_declared_bound():
    # The paper declares eta = 0.0042 for (33); the simulator must simulate (33) as printed,
    # not a clipped version, so the sampled peak is what the formula gives.
    sc = preset("paper-dob14")
    sig = signal_from_scenario(sc)
    peak = float(np.max(np.abs(sig.value(GRID))))
    assert peak <= sig.sup_abs + ATOL_CLOSED_FORM
    assert peak > sc.disturbance.eta  # the finding is preserved, not hidden
    check_disturbance(sc.disturbance)  # and it is not rejected as bad input


@given(eta=st.floats(1e-4, 0.1), rate=st.floats(0.0, 0.5), seed=st.integers(0, 2**31 - 1))
def test_bounded_random_signal_respects_both_bounds(eta, rate, seed):
    sc = preset("paper-dob14").replace(
        {"disturbance": {"model": "bounded", "eta": eta, "rate_bound": rate, "seed": seed}}
    )
    sig = signal_from_scenario(sc)
    d = sig.value(GRID[::10])
    dd = sig.derivative(GRID[::10])
    assert np.max(np.abs(d)) <= eta
    assert np.max(np.abs(dd)) <= rate
    assert sig.sup_abs <= eta and sig.sup_rate <= rate


def test_bounded_random_signal_is_reproducible_and_seed_dependent():
    a = bounded_random_signal(0.004, 0.01, 7)
    b = bounded_random_signal(0.004, 0.01, 7)
    c = bounded_random_signal(0.004, 0.01, 8)
    t = np.linspace(0, 50, 501)
    np.testing.assert_array_equal(a.value(t), b.value(t))
    assert np.max(np.abs(a.value(t) - c.value(t))) > 1e-5
    # a bound is attained up to the triangle inequality: not a vanishing signal
    assert max(a.sup_abs / 0.004, a.sup_rate / 0.01) == pytest.approx(1.0, rel=1e-9)


def test_zero_rate_gives_a_constant_inside_the_bound():
    sig = bounded_random_signal(0.003, 0.0, 3)
    v = sig.value(np.linspace(0, 10, 11))
    assert np.ptp(v) == 0.0 and abs(v[0]) <= 0.003
    np.testing.assert_array_equal(sig.derivative(np.linspace(0, 10, 11)), 0.0)


def test_constant_model():
    sc = preset("paper-dob14").replace(
        {"disturbance": {"model": "constant", "eta": 0.004, "value": -0.002}}
    )
    sig = signal_from_scenario(sc)
    np.testing.assert_array_equal(sig.value(np.arange(5.0)), -0.002)


@pytest.mark.parametrize(
    "dist, field",
    [
        (Disturbance(model="bounded", eta=-0.1, rate_bound=0.1), "disturbance.eta"),
        (Disturbance(model="bounded", eta=0.1, rate_bound=-1.0), "disturbance.rate_bound"),
        (Disturbance(model="bounded", eta=0.1, rate_bound=None), "disturbance.rate_bound"),
        (Disturbance(model="bounded", eta=math.nan, rate_bound=0.1), "disturbance.eta"),
        (Disturbance(model="constant", eta=0.1, value=math.inf), "disturbance.value"),
    ],
)
def test_broken_parameters_are_rejected(dist, field):
    with pytest.raises(ScenarioError) as ei:
        check_disturbance(dist)
    assert ei.value.field == field


def test_callable_signal_and_numerical_derivative():
    sig = CallableSignal(lambda t: 0.001 * np.sin(3.0 * np.asarray(t)), name="user")
    assert isinstance(sig, Signal)
    t = np.linspace(0, 4, 41)
    np.testing.assert_allclose(sig.derivative(t), 0.003 * np.cos(3.0 * t), rtol=0, atol=1e-9)
    exact = CallableSignal(lambda t: np.asarray(t) ** 2, lambda t: 2 * np.asarray(t))
    np.testing.assert_array_equal(exact.derivative(t), 2 * t)
