"""Observers (14), (19): placement recomputed, exosystem state regenerates the disturbance."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.linalg import expm

from drmpc_verify import preset
from drmpc_verify.paper.observers import (
    design_observer,
    dob14_rhs,
    ell1,
    exosystem_state,
    exosystem_W,
    pbh_margin,
    place_gain,
    q1,
)
from tests.tolerances import RTOL_CROSS

pole_sets = st.lists(st.floats(-8, -0.2), min_size=4, max_size=4, unique=True).filter(
    lambda ps: min(abs(a - b) for i, a in enumerate(ps) for b in ps[i + 1 :]) > 0.05
)


@given(poles=pole_sets, c1=st.floats(0.3, 4), ratio=st.floats(0.2, 0.8))
def test_ackermann_matches_python_control_and_places(poles, c1, ratio):
    W = exosystem_W([c1, c1 * ratio])
    C = np.array([1.0, 0.0, 0.0, 1.0])
    La = place_gain(W, C, poles)
    Lc = place_gain(W, C, poles, method="control")
    assert np.allclose(La, Lc, rtol=1e-6, atol=1e-8)
    got = np.sort(np.linalg.eigvals(W - np.outer(La, C)).real)
    assert np.allclose(got, np.sort(poles), rtol=1e-5, atol=1e-6)


def test_pbh_detects_unobservable_pair():
    W = exosystem_W([1.0, 2.0])
    assert pbh_margin(W, np.array([1.0, 0, 0, 1.0])) > 1e-3
    assert pbh_margin(W, np.array([1.0, 0, 0, 0.0])) < 1e-12


def test_exosystem_state_regenerates_the_disturbance():
    sc = preset("paper-dob19")
    d0 = exosystem_state(sc.disturbance, sc.observer.frequencies, sc.observer.C)
    W = exosystem_W(sc.observer.frequencies)
    C = np.asarray(sc.observer.C)
    for t in np.linspace(0, 7, 15):
        direct = sum(
            h.amplitude * (math.sin if h.function == "sin" else math.cos)(h.frequency * t + h.phase)
            for h in sc.disturbance.terms
        )
        assert math.isclose(C @ expm(W * t) @ d0, direct, rel_tol=RTOL_CROSS, abs_tol=1e-15)


def test_out_of_class_disturbance_has_no_exosystem_state():
    sc = preset("paper-dob19").replace(
        {
            "disturbance.terms": [
                {"amplitude": 0.001, "frequency": 3.0, "phase": 0.0, "function": "sin"}
            ]
        }
    )
    assert exosystem_state(sc.disturbance, sc.observer.frequencies, sc.observer.C) is None


def test_design_reports_requested_and_achieved():
    obs = design_observer(preset("paper-dob19").observer)
    req = np.array(obs.requested_poles)
    ach = np.array(obs.achieved_poles)
    assert np.allclose(np.sort(req.real), np.sort(ach.real), atol=1e-9)
    with pytest.raises(ValueError):
        obs.L[0] = 1.0  # read-only


@given(
    x=st.floats(-1, 1),
    y=st.floats(-1, 1),
    th=st.floats(-3, 3),
    v=st.floats(-0.1, 0.1),
    w=st.floats(-3, 3),
    d=st.floats(-0.01, 0.01),
    z=st.floats(-1, 1),
)
def test_dob14_estimate_derivative_is_L1_times_error(x, y, th, v, w, d, z):
    # dhat = z1 + q1; dhat' = z1' + l1 xi' must equal L1 (d - dhat)   (from (14)-(16)).
    from drmpc_verify.paper.kinematics import follower_rhs

    L1, rho = 15.0, 0.0267
    xi = np.array([x, y, th])
    u = np.array([v, w])
    dhat = z + q1(xi, L1)
    rate = dob14_rhs(z, xi, u, L1, rho) + ell1(xi, L1) @ follower_rhs(xi, u, d, rho)
    assert math.isclose(rate, L1 * (d - dhat), rel_tol=1e-9, abs_tol=1e-11)
