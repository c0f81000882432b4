"""Design-time gain selection: every returned design re-certifies; the search beats a brute-force
grid over the same decision variables and agrees with it on infeasibility; the LMI's peak bound
is never below the certified peak; conflicts named in explanations really conflict."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drmpc_verify import Reading, preset
from drmpc_verify.certify.certificate import certify
from drmpc_verify.certify.conditions import analyse
from drmpc_verify.cli.main import main
from drmpc_verify.design.search import (
    design,
    eta_map,
    lmi_search,
    model_margins,
    place_search,
    plot_eta_map,
    plot_peak_map,
    plot_region_map,
    region_map,
)
from drmpc_verify.errors import OptionError, ScenarioError

#: model against certificate, normalized margins: the model uses the upper ends of the
#: certified enclosures (sup|d_v|, sup|d_v'|, the transient peak: relative width <= 1e-8 at the
#: default rtol), the certificate their midpoints
NM_ATOL = 2e-8
#: brute-force comparison: the search must not lose against a grid point by more than this
BRUTE_TOL = 1e-9
#: LMI bound against the certified lower peak bound (relative)
LMI_RTOL = 1e-9

SYM = Reading(tightening="symmetric", lambda_r="tightened")
LIT = Reading(tightening="shift", lambda_r="literal")


def _bounded(sc, eta, rate):
    return sc.replace({"disturbance": {"model": "bounded", "eta": eta, "rate_bound": rate}})


# --------------------------------------------------------------------------- random problems
@st.composite
def problems(draw, observers=("dob14",), models=("bounded",)):
    """Admissible design problems: robot, reference, horizon, weights, disturbance, observer."""
    a = draw(st.sampled_from([0.13, 0.1, 0.2, 0.3]))
    vr = draw(st.sampled_from([0.015, 0.0, 0.03])) * a / 0.13
    T, delta = draw(st.sampled_from([(4.0, 0.05), (2.0, 0.1), (3.0, 0.1), (2.0, 0.05)]))
    p = draw(st.sampled_from([0.4, 0.2, 1.0]))
    q = draw(st.sampled_from([0.2, 0.1, 0.05])) if p < 1.0 else 0.1
    eta = draw(st.sampled_from([0.0042, 0.002, 0.01, 0.03, 0.06]))
    rate = draw(st.sampled_from([0.008, 0.0, 0.05, 0.5]))
    L1 = draw(st.sampled_from([15.0, 2.0, 60.0]))
    rd = draw(st.sampled_from([SYM, Reading(tightening="symmetric", lambda_r="literal"), LIT]))
    kind = draw(st.sampled_from(observers))
    model = draw(st.sampled_from(models))
    sc = preset("paper-dob14" if kind == "dob14" else "paper-dob19")
    if model == "bounded":
        sc = _bounded(sc, eta, rate)
    elif model == "constant":
        sc = sc.replace({"disturbance": {"model": "constant", "eta": eta, "value": -0.9 * eta}})
    else:  # the paper's harmonic disturbance (33), amplitudes scaled to the drawn eta
        f = eta / 0.0042
        sc = sc.replace(
            {
                "disturbance.eta": eta,
                "disturbance.terms": [
                    {"amplitude": 0.0024 * f, "frequency": 2.5, "phase": 1.0, "function": "sin"},
                    {"amplitude": 0.0019 * f, "frequency": 1.25, "phase": 0.0, "function": "cos"},
                ],
            }
        )
    ch = {
        "robot.a": a,
        "reference.vr": vr,
        "horizon.T": T,
        "horizon.delta": delta,
        "weights.P": [p, p],
        "weights.Q": [q, q],
        "design": {},
    }
    if kind == "dob14":
        ch["observer.L1"] = L1
    return sc.replace(ch), rd


def _brute(sc, rd, n=4):
    """Coarse brute force over (k1, k2) with the certificate's own witness for (varrho, eps)."""
    from drmpc_verify.paper.terminal import gain_interval

    lo, hi = gain_interval(sc.weights.P[0], sc.weights.Q[0])
    ks = lo * (hi / lo) ** ((np.arange(n) + 0.5) / n)
    best, any_holds = -math.inf, False
    for k1, k2 in itertools.product(ks, ks):
        an = analyse(sc.replace({"terminal.k1": float(k1), "terminal.k2": float(k2)}), reading=rd)
        if an.verdict == "holds":
            any_holds = True
            best = max(best, an.min_normalized_margin)
    return any_holds, best


# --------------------------------------------------------------------------- the model
@settings(max_examples=8)
@given(
    pr=problems(observers=("dob14", "dob19"), models=("bounded", "harmonic", "constant")),
    kf=st.floats(0.05, 0.95),
    vf=st.floats(0.0, 1.0),
    ef=st.floats(0.95, 0.999),
)
def test_model_matches_certificate(pr, kf, vf, ef):
    """The search's float model of each condition equals the certificate's (independent code)."""
    from drmpc_verify.paper.terminal import gain_interval, r_value

    sc, rd = pr
    lo, hi = gain_interval(sc.weights.P[0], sc.weights.Q[0])
    k = lo + kf * (hi - lo)
    v = vf * 0.1 * sc.robot.a
    sc = sc.replace({"terminal.k1": k, "terminal.k2": k})
    r = r_value(sc.robot.a, sc.reference.vr, k, k, v, rd.lambda_r)
    if not r > 0:
        return
    e = ef * r
    mm = model_margins(sc, reading=rd, varrho=v, eps=e)
    an = analyse(sc, reading=rd, varrho=v, eps=e)
    seen = 0
    for c in an.conditions:
        if c.id not in mm or not math.isfinite(c.normalized_margin):
            continue
        if max(abs(c.lhs), abs(c.rhs)) < 1e-12:
            continue  # 0/0: the normalized margin is the sign of rounding errors
        seen += 1
        assert mm[c.id][0] == pytest.approx(c.normalized_margin, abs=NM_ATOL), c.id
        if c.verdict != "inconclusive" and abs(c.normalized_margin) > NM_ATOL:
            assert mm[c.id][1] == (c.verdict == "holds"), c.id
    assert seen >= 10


def test_model_covers_every_certificate_condition():
    """A condition added to the certificate must be modelled (or known design-independent)."""
    from drmpc_verify.design.search import _build_pb

    for name in ("paper-dob14", "paper-dob19"):
        for rd in (SYM, LIT):
            sc = preset(name).with_reading(rd.tightening, rd.lambda_r)
            an = analyse(sc, reading=rd)
            pb = _build_pb(sc, rd, an, fixed=frozenset({"weights"}), bounds={}, observer_free=False)
            modelled = set(pb.design_ids()) | set(pb.eta_ids()) | set(pb.const)
            assert {c.id for c in an.conditions} <= modelled
            # the constants are exactly the conditions that no decision variable moves
            assert all(
                cid.startswith(("consistency.", "observer.")) or cid == "lemma1.eq11"
                for cid in pb.const
            ), sorted(pb.const)


# --------------------------------------------------------------------------- presets
def test_dob14_default_reading_explains_conflicts():
    res = design(preset("paper-dob14"))
    assert not res.success and res.certificate_verdict == "fails"
    inf = res.infeasibility
    assert inf is not None
    pairs = [set(cf["conditions"]) for cf in inf.conflicts]
    assert {"lemma1.eq11", "theorem1.1"} in pairs
    assert "assumption1" in {f["id"] for f in inf.fixed_failures}
    assert not inf.readings["shift/literal"]["design_feasible"]
    assert inf.readings["symmetric/tightened"]["design_feasible"]
    assert "lemma1.eq11 needs varrho <= 0" in inf.summary
    # the conflicts really conflict: brute force with the certificate, over gains, varrho, eps
    sc = preset("paper-dob14")
    seen_alone = {c: False for cf in inf.conflicts for c in cf["conditions"]}
    for k, v, ef in itertools.product([0.3, 1.2], [0.0, 0.002, 0.0045, 0.01, 0.03], [0.99, 0.995]):
        from drmpc_verify.paper.terminal import r_value

        e = ef * r_value(sc.robot.a, sc.reference.vr, k, k, v, "literal")
        an = analyse(sc.replace({"terminal.k1": k, "terminal.k2": k}), reading=LIT, varrho=v, eps=e)
        for cf in inf.conflicts:
            verdicts = [an.condition(c).verdict for c in cf["conditions"]]
            assert "fails" in verdicts, (cf["conditions"], k, v, e)
            for c, vd in zip(cf["conditions"], verdicts, strict=True):
                seen_alone[c] |= vd == "holds"
    assert all(seen_alone.values()), seen_alone  # each member can hold on its own


def test_dob14_symmetric_tightened_repair_and_leximin():
    sc = preset("paper-dob14")
    res = design(sc, reading=SYM)
    # the paper's eta is below its own disturbance's sup: no design can certify as given
    assert not res.success
    ff = {f["id"]: f for f in res.infeasibility.fixed_failures}
    assert set(ff) == {"assumption1"}
    S = analyse(sc).quantities["disturbance_sup"].lower
    assert S > sc.disturbance.eta
    # ... but every design-dependent condition holds
    bad = [c.id for c in res.certificate.conditions if c.in_verdict and c.verdict != "holds"]
    assert bad == ["assumption1"]
    rep = res.infeasibility.repair
    assert rep is not None and rep["changes"]["disturbance.eta"] >= S
    assert certify(rep["scenario"]).verdict == "holds"  # re-certified independently
    # leximin: stage 1 is the structural cap 1 - sqrt(1 - delta/T) of eps < r and Lemma 3 (2)
    st1 = res.margin_profile[0]
    cap = 1 - math.sqrt(1 - sc.horizon.delta / sc.horizon.T)
    assert st1["level"] == pytest.approx(cap, rel=1e-9)
    assert set(st1["binding"]) == {"eps_lt_r", "lemma3.2"}
    levels = [s["level"] for s in res.margin_profile]
    assert levels == sorted(levels) and len(levels) >= 2
    # with eta raised, the scenario's own reading recorded: certify --check would use it
    assert rep["scenario"].reading == SYM


def test_paper_dob19_gains_conflict_is_computed():
    """With the paper's k1 = k2 = 1.2 and poles, no eta works; the gap is the closed form."""
    sc = preset("paper-dob19")
    # under the held compensation the repaired (37)-(40) alone excludes every varrho above
    # sup|dhat|: a pair conflict with Remark 2 (the joint bound below is the paper's reading)
    held = design(sc, reading=SYM, fixed=("weights", "terminal", "observer"))
    assert not held.success
    assert any(
        "lemma3.2_held" in c["conditions"] and "remark2" in c["conditions"]
        for c in held.infeasibility.conflicts
    ), held.infeasibility.conflicts
    cont = Reading(tightening="symmetric", lambda_r="tightened", compensation="continuous")
    res = design(sc, reading=cont, fixed=("weights", "terminal", "observer"))
    assert not res.success
    cf = [c for c in res.infeasibility.conflicts if c.get("joint")]
    assert cf, res.infeasibility.conflicts
    j = cf[0]["joint"]
    assert set(j["upper_members"]) == {"lemma3.1", "lemma3.2"}
    assert j["lower_members"] == ["remark2"]
    # Lemma 3 (1) with eps >= r (T - delta)/T: varrho <= e^{-aT} r / T, r = (a - v - sqrt2 vr)/K
    a, vr, T = sc.robot.a, sc.reference.vr, sc.horizon.T
    K = math.hypot(sc.terminal.k1, sc.terminal.k2)
    x = math.exp(-a * T) * (a - math.sqrt(2) * vr) / (T * K + math.exp(-a * T))
    assert j["varrho_max"] == pytest.approx(x, rel=1e-6)
    q = analyse(sc, reading=cont).quantities
    y = q["disturbance_sup"].upper + q["estimation_error_bound"].upper  # sup|dhat| bound
    assert j["varrho_min"] == pytest.approx(y, rel=1e-6)
    assert res.infeasibility.critical["eta"]["sup"] is None


def test_max_eta_dob14_certifies_and_is_the_supremum():
    sc = preset("paper-dob14")
    res = design(sc, objective="max-eta", reading=SYM)
    assert res.success and res.certificate_verdict == "holds"
    assert certify(res.scenario).verdict == "holds"
    assert res.scenario.reading == SYM
    assert res.eta_max == pytest.approx(res.scenario.disturbance.eta, rel=1e-5)
    assert "theorem1.1" in res.margin_profile[0]["binding"]
    # above eta_max no design certifies: the search says so and a brute-force grid agrees
    above = sc.replace({"disturbance.eta": res.eta_max * 1.02})
    r2 = design(above, reading=SYM, explain=False)
    assert not r2.success
    any_holds, _ = _brute(above.replace({"design": {}}), SYM, n=3)
    assert not any_holds


def test_dob19_lmi_design_and_peak():
    res = design(preset("paper-dob19"), objective="max-eta", observer_method="lmi", reading=SYM)
    assert res.success and certify(res.scenario).verdict == "holds"
    sc = res.scenario
    assert sc.observer.L is not None and not sc.observer.poles
    tp = res.transient_peak
    assert tp["lower"] <= tp["upper"] and tp["lower"] >= 1.0
    # the chosen gain is the LMI's alpha = 0 solution L = lambda C^T: dissipative, peak 1
    L = np.asarray(sc.observer.L)
    C = np.asarray(sc.observer.C)
    lam = float(L @ C / (C @ C))
    np.testing.assert_allclose(L, lam * C, rtol=0, atol=0)
    assert tp["upper"] <= 1.0 + 1e-8
    # every certified LMI candidate: the bound sqrt(kappa) is never below the certified peak
    for c in res.observer_candidates:
        if c.kappa is not None:
            assert math.sqrt(c.kappa) >= c.peak_lower * (1 - LMI_RTOL), c.label


@settings(max_examples=3)
@given(
    freqs=st.sampled_from([(2.5, 1.25), (1.0,), (0.7, 3.0)]),
    cvals=st.lists(st.sampled_from([1.0, 0.5, -0.3, 2.0]), min_size=6, max_size=6),
)
def test_lmi_bound_never_below_certified_peak(freqs, cvals):
    m = len(freqs)
    C = cvals[: 2 * m]
    sc = preset("paper-dob19").replace(
        {
            "observer.frequencies": list(freqs),
            "observer.C": C,
            "observer.poles": None,
            "observer.printed_L": None,
            "observer.L": [1.0] * (2 * m),
        }
    )
    cands = lmi_search(sc, alphas=[0.05, 0.3, 1.0])
    assert cands
    for c in cands:
        assert c.peak_lower <= c.peak_upper
        assert math.sqrt(c.kappa) >= c.peak_lower * (1 - LMI_RTOL), c.label
        if c.alpha and c.alpha > 0 and c.kappa_checked is not None:
            assert c.decay_rate >= c.alpha * (1 - 1e-6)


def test_min_decay_trades_peak_for_speed():
    sc = preset("paper-dob19")
    free = design(sc, objective="max-eta", reading=SYM, observer_method="both", explain=False)
    fast = design(
        sc, objective="max-eta", reading=SYM, observer_method="both", min_decay=1.0, explain=False
    )
    assert free.success and fast.success
    assert certify(fast.scenario).verdict == "holds"
    A = np.asarray(fast.scenario.observer.L)
    from drmpc_verify.paper.observers import design_observer

    ev = np.linalg.eigvals(design_observer(fast.scenario.observer).A_err)
    assert -np.max(ev.real) >= 1.0 * (1 - 1e-9) and A.shape == (4,)
    # a faster observer pays in peak, and the peak in admissible eta (Theorem 1 (2))
    assert fast.transient_peak["lower"] > free.transient_peak["upper"]
    assert fast.eta_max < free.eta_max


def test_place_search_beats_the_scenarios_poles():
    sc = preset("paper-dob19")
    cands, sweep = place_search(sc, patterns=["scenario"], scales=[0.5, 1.0, 2.0])
    assert sweep
    own = certify(sc).analysis.quantities["transient_peak"].upper
    assert min(c.peak_upper for c in cands) <= own * (1 + 1e-9)


# --------------------------------------------------------------------------- brute force
def _brute_stage2(sc, rd, n_k=5, n_v=7):
    """Brute force of leximin's stage 2 when stage 1 is the structural pair (eps < r, Lemma 3 (2)).

    Stage 1 pins u = eps/r at sqrt((T - delta)/T); over a grid of k1 = k2 and varrho (with eps
    at that u) the certificate evaluates every other condition.  Returns the best smallest
    normalized margin of the others among the grid points where every condition holds.
    """
    from drmpc_verify.paper.terminal import gain_interval, r_value

    lo, hi = gain_interval(sc.weights.P[0], sc.weights.Q[0])
    u = math.sqrt((sc.horizon.T - sc.horizon.delta) / sc.horizon.T)
    best = -math.inf
    for k in lo * (hi / lo) ** ((np.arange(n_k) + 0.5) / n_k):
        sk = sc.replace({"terminal.k1": float(k), "terminal.k2": float(k)})
        for v in np.linspace(0.0, 0.5 * sc.robot.a, n_v + 1)[1:]:
            r = r_value(sc.robot.a, sc.reference.vr, k, k, v, rd.lambda_r)
            if not r > 0:
                continue
            an = analyse(sk, reading=rd, varrho=float(v), eps=float(u * r))
            if an.verdict != "holds":
                continue
            others = [
                c.normalized_margin
                for c in an.conditions
                if c.in_objective
                and c.id not in ("eps_lt_r", "lemma3.2")
                and math.isfinite(c.normalized_margin)
            ]
            best = max(best, min(others))
    return best


@settings(max_examples=4)
@given(pr=problems())
def test_search_beats_brute_force_and_agrees_on_infeasibility(pr):
    sc, rd = pr
    res = design(sc, reading=rd, fixed=("weights", "observer"), explain=False)
    any_holds, best = _brute(sc, rd, n=3)
    if res.success:
        assert certify(res.scenario).verdict == "holds"
        assert res.min_normalized_margin >= best - BRUTE_TOL
        st1 = res.margin_profile[0]
        if set(st1["binding"]) == {"eps_lt_r", "lemma3.2"}:
            # stage 1 is structural (every design reaches it): check stage 2 as well
            an = res.certificate.analysis
            mine = min(
                c.normalized_margin
                for c in an.conditions
                if c.in_objective
                and c.id not in ("eps_lt_r", "lemma3.2")
                and math.isfinite(c.normalized_margin)
            )
            assert mine >= _brute_stage2(sc, rd) - BRUTE_TOL
    else:
        assert not any_holds, "the brute-force grid found a certified design the search missed"


def test_free_weights_and_fixed_gains():
    sc = _bounded(preset("paper-dob14"), 0.004, 0.008).replace(
        {"weights.P": [1.0, 1.0], "weights.Q": [0.3, 0.3]}
    )
    # p q = 0.3 >= 1/4: Lemma 1's interval is empty with these weights
    fixed_w = design(sc, reading=SYM, explain=False)
    assert not fixed_w.success
    free_w = design(sc, reading=SYM, fixed=(), explain=False)
    assert free_w.success and certify(free_w.scenario).verdict == "holds"
    P, Q = free_w.scenario.weights.P, free_w.scenario.weights.Q
    assert all(p * q < 0.25 for p, q in zip(P, Q, strict=True))
    kept = design(
        sc.replace({"weights.Q": [0.2, 0.2], "weights.P": [0.4, 0.4]}),
        reading=SYM,
        fixed=("weights", "terminal"),
        explain=False,
    )
    assert kept.scenario.terminal.k1 == 1.2 and kept.scenario.terminal.k2 == 1.2


def test_bad_options_raise():
    sc = preset("paper-dob14")
    with pytest.raises(OptionError):
        design(sc, objective="min-cost")
    with pytest.raises(OptionError):
        design(sc, fixed=("gains",))
    with pytest.raises(ScenarioError):
        design(sc, fixed=("varrho",))  # the preset does not set varrho


# --------------------------------------------------------------------------- CLI
def test_cli_round_trip_certifies(tmp_path, capsys):
    out = tmp_path / "D.toml"
    rc = main(
        [
            "design",
            "--preset",
            "paper-dob14",
            "--objective",
            "max-eta",
            "--reading-tightening",
            "symmetric",
            "--reading-lambda-r",
            "tightened",
            "--format",
            "json",
            "-o",
            str(out),
        ]
    )
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    for key in (
        "certificate_verdict",
        "min_normalized_margin",
        "binding_conditions",
        "design",
        "eta_max",
        "transient_peak",
    ):
        assert key in d
    assert d["certificate_verdict"] == "holds" and d["eta_max"] > 0.0042
    assert "[reading]" in out.read_text()
    assert main(["certify", "--check", "--scenario", str(out), "-o", str(tmp_path / "c.json")]) == 0


def test_cli_infeasible_and_bad_input_write_nothing(tmp_path, capsys):
    out = tmp_path / "D.toml"
    rc = main(["design", "--preset", "paper-dob14", "--format", "json", "-o", str(out)])
    assert rc == 1 and not out.exists()
    d = json.loads(capsys.readouterr().out)
    assert d["infeasibility"]["conflicts"]
    for argv in (
        ["design", "--scenario", str(tmp_path / "missing.toml"), "-o", str(out)],
        ["design", "--preset", "paper-dob14", "--fix", "bogus", "-o", str(out)],
        ["design", "--preset", "paper-dob19", "--min-decay", "-1", "-o", str(out)],
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith("error:") and err.count("\n") == 1
        assert not out.exists()


# --------------------------------------------------------------------------- maps
def test_region_map_matches_certificate_and_plots():
    import matplotlib

    matplotlib.use("Agg")
    sc = _bounded(preset("paper-dob14"), 0.0042, 0.008)
    rm = region_map(sc, reading=SYM, n=41)
    assert rm.admissible.any() and (~rm.admissible).any()
    rng = np.random.default_rng(5)
    for want in (True, False):
        idx = np.argwhere(rm.admissible == want)
        for i, j in idx[rng.choice(len(idx), size=3, replace=False)]:
            an = analyse(sc, reading=SYM, varrho=float(rm.varrho[j]), eps=float(rm.eps[i]))
            assert (an.verdict == "holds") == want
    ax = plot_region_map(rm)
    assert "[m/s]" in ax.get_xlabel() and "[m]" in ax.get_ylabel()
    assert ax.get_legend() is not None
    em = eta_map(preset("paper-dob19"), reading=SYM, patterns=["scenario"], scales=[0.5, 1.0])
    assert np.all(np.isfinite(em.series["scenario poles"]))
    ax = plot_eta_map(em)
    assert "[m/s]" in ax.get_ylabel() and ax.get_legend() is not None
    from drmpc_verify.design.search import peak_map

    ax = plot_peak_map(peak_map(preset("paper-dob19"), patterns=["scenario"], scales=[1.0, 2.0]))
    assert "scaling" in ax.get_xlabel() and ax.get_legend() is not None
