"""Observer registry: lookup, table round trip, and each type's protocol against the paper.

Every registered type is checked against independent computations: the right-hand side
against (14)/(19) written from :func:`dob14_rhs`/:func:`dob19_rhs` (the kinematics' own
``B1``, ``B2``), the CasADi form against the NumPy form, ``z(t0)`` against
``dhat(t0) = 0`` (Algorithm 1), the error matrix against the placed poles, and the error
bound against the solution of the error dynamics (15)/(22) by SciPy.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from drmpc_verify import preset
from drmpc_verify.errors import OptionError, ScenarioError
from drmpc_verify.paper.kinematics import B1
from drmpc_verify.paper.observers import (
    ObserverType,
    design_observer,
    dob14_rhs,
    dob19_rhs,
    observer_names,
    observer_type,
    observer_types,
    register,
)
from drmpc_verify.scenario import Scenario
from tests.tolerances import RTOL_CROSS

PRESET_OF = {"dob14": "paper-dob14", "dob19": "paper-dob19"}


def _designs():
    return [design_observer(preset(PRESET_OF[n]).observer) for n in observer_names()]


def test_registry_lists_both_paper_observers_in_order():
    assert observer_names() == ["dob14", "dob19"]
    assert [t.name for t in observer_types()] == observer_names()
    # the case of Theorem 1 each one declares, and the readings of (30) it supports
    assert observer_type("dob14").applies("theorem1.1")
    assert not observer_type("dob14").applies("theorem1.2")
    assert observer_type("dob19").applies("theorem1.2") and observer_type("dob19").applies(
        "assumption2"
    )
    assert "predictive" in observer_type("dob19").compensations
    assert "predictive" not in observer_type("dob14").compensations


def test_unknown_name_lists_what_is_available():
    with pytest.raises(OptionError) as ei:
        observer_type("dob20")
    assert "dob20" in str(ei.value) and "['dob14', 'dob19']" in str(ei.value)
    with pytest.raises(ScenarioError, match=r"observer.type = 'luenberger'.*one of \['dob14'"):
        d = preset("paper-dob14").to_dict()
        d["observer"] = {"type": "luenberger"}
        Scenario.from_dict(d)


def test_duplicate_registration_is_refused():
    with pytest.raises(ValueError, match="registered twice"):

        @register
        class _Again(type(observer_type("dob14"))):  # type: ignore[misc]
            pass


@pytest.mark.parametrize("name", ["dob14", "dob19"])
def test_table_round_trip_and_foreign_keys(name):
    ot = observer_type(name)
    obs = ot.parse(ot.example_table(), "observer")
    assert obs.kind == name and obs.type is ot
    assert ot.parse(ot.to_table(obs), "observer") == obs
    d = preset("paper-dob14").to_dict()
    other = next(o for o in observer_types() if o is not ot)
    foreign = sorted(other.keys - ot.keys)[0]
    d["observer"] = {**ot.example_table(), foreign: other.example_table().get(foreign, 1.0)}
    with pytest.raises(ScenarioError, match=f"absent for observer type '{name}'"):
        Scenario.from_dict(d)


@pytest.mark.parametrize("design", _designs(), ids=observer_names())
def test_rhs_matches_the_paper_and_casadi(design):
    import casadi as ca

    ot = design.type
    rng = np.random.default_rng(3)
    rho = 0.0267
    for _ in range(5):
        xi = rng.normal(size=3)
        u = rng.normal(size=2)
        z = rng.normal(size=ot.state_size(design))
        c, s = np.cos(xi[2]), np.sin(xi[2])
        sig = xi[0] * c + xi[1] * s
        grad = np.array([c, s, xi[1] * c - xi[0] * s])
        b2 = np.array([c, s, 0.0])
        b1u = B1(xi[2], rho) @ u
        got = np.atleast_1d(ot.rhs(design, z, sig, grad, b2, b1u))
        if design.W is not None:  # an exosystem (18)
            ref = dob19_rhs(z, xi, u, design.W, design.L, design.C, rho)
        else:
            ref = np.array([dob14_rhs(float(z[0]), xi, u, float(design.L1), rho)])
        np.testing.assert_allclose(got, ref, rtol=RTOL_CROSS, atol=1e-12)
        symz = ca.SX.sym("z", z.size)
        sym = ca.Function(
            "f",
            [symz],
            [
                ot.casadi_rhs(design, symz, sig, ca.DM(grad).T, ca.DM(b2), ca.DM(b1u)),
                ot.casadi_estimate(design, symz, sig),
            ],
        )
        dz_ca, dh_ca = sym(z)
        np.testing.assert_allclose(np.asarray(dz_ca).ravel(), got, rtol=1e-12, atol=1e-14)
        assert float(dh_ca) == pytest.approx(ot.estimate(design, z, sig), rel=1e-12, abs=1e-14)


@pytest.mark.parametrize("design", _designs(), ids=observer_names())
def test_initial_state_zeroes_the_estimate(design):
    ot = design.type
    for sig in (-0.3, 0.0, 1.7):
        z0 = ot.initial_state(design, sig)
        assert z0.shape == (ot.state_size(design),)
        assert abs(ot.estimate(design, z0, sig)) <= 1e-12 * max(1.0, abs(sig))


@pytest.mark.parametrize("design", _designs(), ids=observer_names())
def test_error_matrix_has_the_achieved_poles(design):
    ev = np.sort_complex(np.linalg.eigvals(design.type.error_matrix(design)))
    np.testing.assert_allclose(ev, np.sort_complex(np.array(design.achieved_poles)), rtol=1e-9)
    assert np.max(ev.real) < 0


def test_dob14_bound_is_the_solution_of_15_for_a_constant_rate():
    design = design_observer(preset("paper-dob14").observer)
    L1, e0, D = float(design.L1), 0.003, 0.01
    sol = solve_ivp(
        lambda t, e: D - L1 * e, (0, 1), [e0], rtol=1e-12, atol=1e-15, dense_output=True
    )
    t = np.linspace(0, 1, 11)
    np.testing.assert_allclose(
        design.type.error_bound(design, t, e0, D), sol.sol(t)[0], rtol=1e-8, atol=1e-14
    )


def test_dob19_bound_dominates_every_initial_error_of_that_norm():
    design = design_observer(preset("paper-dob19").observer)
    A, C = design.A_err, np.asarray(design.C)
    t = np.linspace(0, 4, 21)
    bound = design.type.error_bound(design, t, 1.0, 0.0)
    rng = np.random.default_rng(0)
    worst = np.zeros_like(t)
    for _ in range(200):
        e0 = rng.normal(size=A.shape[0])
        e0 /= np.linalg.norm(e0)
        worst = np.maximum(worst, [abs(C @ expm(A * ti) @ e0) for ti in t])
    assert np.all(worst <= bound * (1 + 1e-12))
    # tight: at each t the error along (C e^{At})^T attains it
    for ti, b in zip(t, bound, strict=True):
        row = C @ expm(A * ti)
        assert abs(row @ (row / np.linalg.norm(row))) == pytest.approx(b, rel=1e-12)


class _Demo(ObserverType):
    """Not registered: an abstract method left out makes the class uninstantiable."""

    name = "demo"


def test_protocol_is_enforced():
    with pytest.raises(TypeError):
        _Demo()  # type: ignore[abstract]


def test_disturbance_class_of_each_observer():
    p14, p19 = preset("paper-dob14"), preset("paper-dob19")
    o14, o19 = p14.observer, p19.observer
    # (33) is generated by the exosystem (18) at 2.5 and 1.25 rad/s
    assert o19.type.disturbance_in_class(o19, p19.disturbance) is True
    d = p19.to_dict()
    d["disturbance"]["terms"][0]["frequency"] = 3.0
    assert o19.type.disturbance_in_class(o19, Scenario.from_dict(d).disturbance) is False
    const = Scenario.from_dict(
        {**p14.to_dict(), "disturbance": {"model": "constant", "eta": 0.004, "value": 0.002}}
    ).disturbance
    assert o14.type.disturbance_in_class(o14, const) is True
    assert o19.type.disturbance_in_class(o19, const) is None
    assert o14.type.disturbance_in_class(o14, p14.disturbance) is None


# --------------------------------------------------------------------------- a third observer
@pytest.fixture
def toy_observer():
    """A DOB (14) variant registered by this test only (one class plus ``@register``)."""
    from drmpc_verify.paper.observers import Dob14
    from drmpc_verify.paper.observers import registry as reg

    @register
    class ToyDob14(Dob14):
        """DOB (14) under another name: nothing outside the registry may need to know it."""

        name = "toy14"
        title = "toy DOB (14)"

    try:
        yield ToyDob14
    finally:
        del reg._TYPES["toy14"]


def _as_toy(sc: Scenario) -> Scenario:
    d = sc.to_dict()
    d["observer"]["type"] = "toy14"
    return Scenario.from_dict(d)


def _renamed(obj, old: str, new: str):
    """``obj`` (JSON-safe) with every string ``old`` replaced by ``new``."""
    import json

    return json.loads(json.dumps(obj).replace(old, new))


def test_a_registered_third_observer_flows_through_certify(toy_observer):
    from drmpc_verify.certify.certificate import certify

    sc = preset("paper-dob14")
    toy = _as_toy(sc)
    assert "toy14" in observer_names() and toy.observer.type.title == "toy DOB (14)"
    got = certify(toy).to_dict()
    ref = certify(sc).to_dict()
    assert got != ref  # it is the toy's certificate ...
    # ... and, names aside, the same one as DOB (14)'s: every condition and quantity
    got = _renamed(_renamed(got, "toy DOB (14)", "DOB (14)"), "toy14", "dob14")
    assert got.pop("input_hash") != ref.pop("input_hash")  # a hash of the scenario it read
    assert got == ref
    with pytest.raises(ScenarioError):  # 'predictive' is not among its compensations
        toy.with_reading(compensation="predictive")


def test_a_registered_third_observer_flows_through_design(toy_observer):
    from drmpc_verify.design.search import design
    from drmpc_verify.scenario import Reading

    rd = Reading(tightening="symmetric", lambda_r="tightened")
    sc = preset("paper-dob14")
    ref = design(sc, reading=rd, explain=False)
    got = design(_as_toy(sc), reading=rd, explain=False)
    assert got.scenario.observer.kind == "toy14"
    assert got.design == ref.design and got.certificate_verdict == ref.certificate_verdict
    assert got.min_normalized_margin == ref.min_normalized_margin
