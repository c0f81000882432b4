"""Property tests of the paper's claims on closed-loop runs (run alone: ``pytest -m properties``).

Every test draws certified designs (the certificate's verdict is ``holds``) with a follower
initial state for which Problem 1 is feasible at ``t0`` (:mod:`drmpc_verify.falsify.strategies`),
simulates a short horizon, and evaluates one named claim of :mod:`drmpc_verify.falsify.search`
through the online monitors (:mod:`drmpc_verify.monitors.core`).

Where a claim is false for the scheme as printed, the property is kept, its counterexample
is stored under ``tests/counterexamples/`` (scenario TOML + JSON with the property and the
margin, written by ``drmpc-verify falsify``), given to the test as an explicit example, and
the test is ``xfail(strict=True)`` with the reason; where the theorem states less than the
naive property, the test is narrowed and says so.

Example counts scale with the Hypothesis profile (``tests/conftest.py``); the closed-loop
tests use a fraction of the profile's ``max_examples`` because one example costs about a
second of OCP construction.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from hypothesis import HealthCheck, example, given, settings

from drmpc_verify.falsify import strategies as S
from drmpc_verify.falsify.search import claim_strategy, evaluate_claim, get_claim
from drmpc_verify.scenario import load_scenario

#: Marks the property tests (``pytest -m properties`` runs them alone); the tests of the
#: falsification machinery at the end of the file are not marked.
PROPERTY = pytest.mark.properties

CX = Path(__file__).resolve().parents[1] / "counterexamples"


def counterexample(name: str):
    """The stored counterexample scenario of a claim."""
    return load_scenario(CX / f"{name}.toml")


def scaled(fraction: float, *, minimum: int = 2):
    """Settings with the profile's ``max_examples`` scaled by ``fraction``."""
    n = max(minimum, math.ceil(settings.default.max_examples * fraction))
    return settings(
        max_examples=n,
        deadline=None,
        suppress_health_check=[
            HealthCheck.too_slow,
            HealthCheck.filter_too_much,
            HealthCheck.data_too_large,
        ],
    )


#: Closed-loop search space: certified designs, horizons with 20 or 40 steps, 2 s of
#: simulated time, feasible initial states.
RUNS = S.with_feasible_start(
    S.certified_scenarios(horizon_choices=S.SHORT_HORIZONS[:2], duration=2.0)
)
#: Longer runs for the convergence statements of Theorem 2.
LONG_CONSTANT = S.with_feasible_start(
    S.certified_scenarios(
        horizon_choices=S.SHORT_HORIZONS[:1], duration=10.0, disturbance_models=("constant",)
    )
)

CLOSED_LOOP = 0.32  # 8 examples under ci (25), 160 under thorough (500), 4 under dev (10)
ANALYTIC = 0.6


def holds(name: str, sc) -> None:
    out = evaluate_claim(name, sc)
    assert not out.failed, (
        f"{name} ({get_claim(name).reference}) fails: margin {out.margin!r} at monitor "
        f"{out.monitor} (first failure t = {out.first_failure_time}); scenario:\n{sc.to_toml()}"
    )


# --------------------------------------------------------------------------- Theorem 1
@PROPERTY
@scaled(CLOSED_LOOP)
@given(RUNS)
def test_theorem1_recursive_feasibility(sc):
    """Every OCP solved and every candidate (31) satisfies (26), (27), (28)."""
    holds("recursive-feasibility", sc)


@PROPERTY
@scaled(CLOSED_LOOP)
@given(RUNS)
def test_remark2_applied_input_in_U(sc):
    holds("input-in-U", sc)


@PROPERTY
@scaled(CLOSED_LOOP)
@given(RUNS)
def test_observer_error_bounds(sc):
    """|e_dv| <= varrho (Lemma 3's hypothesis) and below the ISS bound of (15) / (32)."""
    holds("observer-bounds", sc)


# --------------------------------------------------------------------------- the promise (issue 10)
@PROPERTY
@scaled(CLOSED_LOOP)
@example(counterexample("lemma3-34"))
@example(
    load_scenario(
        Path(__file__).resolve().parents[1] / "data" / "certified-implies-monitors-rk4.toml"
    )
)
@given(RUNS)
def test_certified_implies_monitors(sc):
    """A design certified under the held compensation (the default reading: the repaired
    conditions are in the certificate), run as Algorithm 1 runs it, fails no monitor of kind
    theorem, proof or repaired."""
    holds("certified-implies-monitors", sc)


@pytest.mark.xfail(
    strict=True,
    reason=(
        "a certificate under the continuous reading (the paper's conditions only) does not "
        "cover the held loop: (34), (35) with int |e_dv| fail on it "
        "(tests/counterexamples/certified-implies-monitors-continuous.*)"
    ),
)
@PROPERTY
@scaled(CLOSED_LOOP)
@example(counterexample("certified-implies-monitors-continuous"))
@given(claim_strategy("certified-implies-monitors-continuous", duration=2.0))
def test_certified_under_continuous_does_not_cover_the_held_loop(sc):
    holds("certified-implies-monitors-continuous", sc)


# --------------------------------------------------------------------------- Lemma 3 / 4
@pytest.mark.xfail(
    strict=True,
    reason=(
        "(34) is false for (30) as printed: the compensation dhat_v(t_k) is held over the step, so "
        "the plant's mismatch is d_v(tau) - dhat_v(t_k), not e_dv(tau); while the DOB converges "
        "inside the step, int |e_dv| is smaller than the deviation it is meant to bound "
        "(tests/counterexamples/lemma3-34.*)"
    ),
)
@PROPERTY
@scaled(CLOSED_LOOP)
@example(counterexample("lemma3-34"))
@given(RUNS)
def test_lemma3_eq34_as_printed(sc):
    holds("lemma3-34", sc)


@PROPERTY
@scaled(CLOSED_LOOP)
@example(counterexample("lemma3-34"))
@given(RUNS)
def test_lemma3_eq34_with_the_held_compensation(sc):
    """Narrowed (34): the Gronwall bound holds with int |d_v - dhat_v(t_k)| for int |e_dv|."""
    holds("lemma3-34-held", sc)


@pytest.mark.xfail(
    strict=True,
    reason=(
        "(35) with the measured int |e_dv| inherits the flaw of (34) (the held compensation); "
        "tests/counterexamples/lemma3-35.*"
    ),
)
@PROPERTY
@scaled(CLOSED_LOOP)
@example(counterexample("lemma3-35"))
@given(RUNS)
def test_lemma3_eq35_with_measured_error(sc):
    holds("lemma3-35", sc)


@PROPERTY
@scaled(CLOSED_LOOP)
@example(counterexample("lemma3-35"))
@given(RUNS)
def test_lemma3_eq35_as_printed_and_eq36(sc):
    """(35) with varrho delta (as printed) and (36): the tail of (31) ends in Omega_r."""
    holds("lemma3-35-printed", sc)
    holds("lemma3-36", sc)


@PROPERTY
@scaled(CLOSED_LOOP)
@given(RUNS)
def test_lemma4_one_step_contraction(sc):
    holds("lemma4-41", sc)


# --------------------------------------------------------------------------- Theorem 2
@PROPERTY
@scaled(CLOSED_LOOP)
@given(RUNS)
def test_value_decrease_49(sc):
    """Delta V <= rhs of (49) with the measured int |e_dv| (q^2 = max Q; tolerance: quadrature)."""
    holds("value-decrease-49", sc)


@pytest.mark.xfail(
    strict=True,
    reason=(
        "the step (44)-(45) of the proof of (49) is false with int |e_dv| (it bounds the candidate's "
        "deviation through (34), which the held compensation (30) breaks); (49) itself survives on "
        "the slack of (48) (tests/counterexamples/value-proof-steps.*)"
    ),
)
@PROPERTY
@scaled(CLOSED_LOOP)
@example(counterexample("value-proof-steps"))
@given(RUNS)
def test_value_proof_steps_as_printed(sc):
    holds("value-proof-steps", sc)


@PROPERTY
@scaled(CLOSED_LOOP)
@example(counterexample("value-proof-steps"))
@given(RUNS)
def test_value_decrease_49_held_and_proof_steps(sc):
    """Narrowed: (49), (43), (45), (47) with int |d_v - dhat_v(t_k)| in place of int |e_dv|."""
    holds("value-decrease-49-held", sc)
    holds("value-proof-steps-held", sc)


@PROPERTY
@scaled(CLOSED_LOOP)
@given(RUNS.filter(lambda sc: sc.observer.kind == "dob14"))
def test_theorem2_1_iss_type_bound(sc):
    """Narrowed Theorem 2 (1): V_k <= V_0 + sum_j sigma(delta b_j), b the bound of (15) in sup|d'|.

    ISS itself (existence of beta, gamma) cannot be refuted by a finite run; this is the explicit
    ISS-Lyapunov consequence of (49) that the proof establishes, in terms of sup|d_v'|.
    """
    holds("iss-dob14", sc)


@PROPERTY
@scaled(CLOSED_LOOP / 2)
@given(LONG_CONSTANT)
def test_theorem2_1_constant_disturbance_converges(sc):
    """Narrowed Theorem 2 (1) at sup|d'| = 0: ISS with zero input implies convergence; a finite
    run tests a weak rate: ||p_rf|| over the last second of a 10 s run is below half its peak
    (+ 1e-4 m)."""
    holds("iss-constant-converges", sc)


@pytest.mark.skipif(
    not S.harmonic_certifiable(),
    reason=(
        "DOB (19) designs need a harmonic disturbance, which the certificate can analyse only with "
        "drmpc_verify.rigorous.harmonic (not in this build)"
    ),
)
@PROPERTY
@scaled(CLOSED_LOOP / 2)
@given(
    S.with_feasible_start(
        S.certified_scenarios(
            observers=("dob19",), horizon_choices=S.SHORT_HORIZONS[:1], duration=10.0
        )
    )
)
def test_theorem2_2_offset_free_with_dob19(sc):
    """Narrowed Theorem 2 (2): over a 10 s run, |e_dv| stays below (32) and decays 10x, and
    ||p_rf|| at least halves from its peak (+ 1e-4 m).  Asymptotic stability has no rate; a
    10x decay of ||p_rf|| was refuted by slow but converging designs, which says nothing
    against the theorem."""
    holds("offset-free-dob19", sc)


# --------------------------------------------------------------------------- analytic, (13) on (8)
@pytest.mark.xfail(
    strict=True,
    reason=(
        "Omega_f (a diamond k1|x| + k2|y| < level) is not invariant under (13): the rotation term "
        "w (y, -x) of (8) turns p towards the diagonal faster than ||p|| decays "
        "(tests/counterexamples/omega-f-invariant.*); the proof only needs the ball Omega_r, which is "
        "invariant (next test)"
    ),
)
@PROPERTY
@scaled(ANALYTIC)
@example(counterexample("omega-f-invariant"))
@given(claim_strategy("omega-f-invariant"))
def test_omega_f_invariant_under_terminal_controller(sc):
    holds("omega-f-invariant", sc)


@PROPERTY
@scaled(ANALYTIC)
@example(counterexample("omega-f-invariant"))
@given(claim_strategy("omega-r-invariant"))
def test_omega_r_invariant_under_terminal_controller(sc):
    """Narrowed: balls {||p|| <= c}, hence Omega_r, are invariant under (13) for (8)."""
    holds("omega-r-invariant", sc)


# --------------------------------------------------------------------------- stronger beliefs
@pytest.mark.xfail(
    strict=True,
    reason=(
        "stronger than Theorem 2: with e_dv != 0, (49) allows V to increase; "
        "tests/counterexamples/strict-decrease.*"
    ),
)
@PROPERTY
@scaled(CLOSED_LOOP)
@example(counterexample("strict-decrease"))
@given(RUNS)
def test_stronger_strict_decrease_of_V(sc):
    holds("strict-decrease", sc)


@pytest.mark.xfail(
    strict=True,
    reason=(
        "stronger than Theorem 2: the tracking error is not monotone (the disturbance pushes it "
        "before the DOB has converged); tests/counterexamples/tracking-monotone.*"
    ),
)
@PROPERTY
@scaled(CLOSED_LOOP)
@example(counterexample("tracking-monotone"))
@given(RUNS)
def test_stronger_monotone_tracking_error(sc):
    holds("tracking-monotone", sc)


@pytest.mark.xfail(
    strict=True,
    reason=(
        "Remark 2 fails under the printed tightening U minus {[varrho, 0]} (a shift of U): the "
        "applied input u* - [dhat_v, 0] leaves U; tests/counterexamples/input-in-U-shift.*"
    ),
)
@PROPERTY
@scaled(CLOSED_LOOP / 2)
@example(counterexample("input-in-U-shift"))
@given(claim_strategy("input-in-U-shift"))
def test_stronger_remark2_with_printed_tightening(sc):
    holds("input-in-U-shift", sc)


@pytest.mark.xfail(
    strict=True,
    reason=(
        "Sec. VI's 'the tightened constraint (26) is active over t in [0, 0.7 s]' does not hold for "
        "the paper's preset: it stays active until about 1.25 s (under the admissible readings and "
        "the certificate's varrho; tests/counterexamples/constraint-active-interval.*)"
    ),
)
@PROPERTY
@settings(max_examples=1, deadline=None)
@example(counterexample("constraint-active-interval"))
@given(claim_strategy("constraint-active-interval"))
def test_stronger_constraint_active_interval_of_sec6(sc):
    holds("constraint-active-interval", sc)


@PROPERTY
@scaled(CLOSED_LOOP)
@given(RUNS.filter(lambda sc: sc.observer.kind == "dob14"))
def test_dhat_within_varrho_for_dob14(sc):
    """|dhat_v| <= varrho: stronger than Remark 2 in general, but true for DOB (14), whose
    estimate is a first-order low-pass of d_v (|dhat_v| <= sup|d_v| <= eta <= varrho)."""
    holds("dhat-within-varrho", sc)


# --------------------------------------------------------------------------- stored counterexamples
@PROPERTY
@pytest.mark.parametrize("path", sorted(CX.glob("*.json")), ids=lambda p: p.stem)
def test_counterexample_replays(path):
    """Each stored counterexample still refutes its claim, with (about) the recorded margin.

    The margin is compared to 1 %: a change of the simulator's integrator (e.g. its number of
    RK4 substeps) moves it slightly without changing the finding."""
    rec = json.loads(path.read_text())
    sc = load_scenario(path.with_suffix(".toml"))
    out = evaluate_claim(rec["property"], sc)
    assert rec["found"] is True and rec["property"] == path.stem
    assert out.failed
    assert out.margin == pytest.approx(rec["margin"], rel=1e-2, abs=1e-12)


# --------------------------------------------------------------------------- the falsify machinery
def test_falsify_finds_minimal_reproducible_counterexample():
    from drmpc_verify.falsify.search import falsify

    a = falsify("omega-f-invariant", budget=5, seed=3)
    b = falsify("omega-f-invariant", budget=5, seed=3)
    assert a.found and b.found
    assert a.counterexample.digest() == b.counterexample.digest()  # same seed, same result
    assert a.margin < 0 and a.examples_tried >= 1
    d = a.to_dict()
    for key in ("property", "found", "examples_tried", "counterexample", "margin"):
        assert key in d
    json.dumps(d, allow_nan=False)
    # the shrunk counterexample uses the paper's gains and weights (simple-first shrinking)
    assert (a.counterexample.terminal.k1, a.counterexample.weights.P) == (1.2, (0.4, 0.4))


def test_falsify_reports_none_found_for_a_true_claim():
    from drmpc_verify.falsify.search import falsify

    r = falsify("omega-r-invariant", budget=3, seed=0)
    assert not r.found and r.counterexample is None and r.examples_tried == 3
    json.dumps(r.to_dict(), allow_nan=False)


def test_unknown_claim_is_an_option_error():
    from drmpc_verify.errors import OptionError
    from drmpc_verify.falsify.search import falsify

    with pytest.raises(OptionError, match="--property"):
        falsify("no-such-claim")
    with pytest.raises(OptionError, match="--budget"):
        falsify("omega-f-invariant", budget=0)


def _cli(*args):
    import subprocess
    import sys

    return subprocess.run(
        [sys.executable, "-m", "drmpc_verify", *args], capture_output=True, text=True, timeout=600
    )


def test_cli_falsify_list_and_bad_input(tmp_path):
    r = _cli("falsify", "--list")
    assert r.returncode == 0
    assert "omega-f-invariant" in r.stdout and "constraint-active-interval" in r.stdout
    out = tmp_path / "out"
    for bad in (
        ["--property", "nope"],
        ["--property", "omega-f-invariant", "--budget", "0"],
        [],
        ["--property", "omega-f-invariant", "--scenario", str(tmp_path / "no.toml")],
    ):
        r = _cli("falsify", *bad, "-o", str(out))
        assert r.returncode == 2, (bad, r.stderr)
        assert r.stderr.startswith("error:") and len(r.stderr.strip().splitlines()) == 1
        assert not out.exists()


def test_cli_falsify_writes_a_replayable_counterexample(tmp_path):
    out = tmp_path / "cx"
    r = _cli(
        "falsify", "--property", "omega-f-invariant", "--budget", "4", "--seed", "1", "-o", str(out)
    )
    assert r.returncode == 1, r.stderr
    toml_p, json_p = out / "omega-f-invariant.toml", out / "omega-f-invariant.json"
    rep = json.loads(json_p.read_text())
    assert rep["property"] == "omega-f-invariant" and rep["found"] is True
    assert rep["margin"] < 0 and rep["examples_tried"] >= 1
    sc = load_scenario(toml_p)
    assert sc.to_dict()["follower"] == rep["counterexample"]["follower"]
    r2 = _cli("falsify", "--property", "omega-f-invariant", "--scenario", str(toml_p), "--replay")
    assert r2.returncode == 1
    assert json.loads(r2.stdout)["margin"] == pytest.approx(rep["margin"], rel=1e-9)
    r3 = _cli(
        "falsify", "--property", "omega-r-invariant", "--budget", "2", "-o", str(tmp_path / "none")
    )
    assert r3.returncode == 0 and not (tmp_path / "none").exists()


@PROPERTY
def test_stored_counterexample_replays_with_simulate(tmp_path):
    """A closed-loop counterexample is a scenario that `drmpc-verify simulate` runs as is."""
    r = _cli("simulate", "--scenario", str(CX / "lemma3-34.toml"), "--format", "json", "-q")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["steps"] >= 1
