# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Audit of the paper
#
# A ledger of every claim of *"Disturbance Rejection MPC for Tracking of Wheeled Mobile
# Robot"* that the toolkit can check: the printed numbers, the choices of Sec. VI against the
# paper's own conditions under each reading, the internal consistency of the equations and of
# the proof steps, Remark 2, and the qualitative statements of Sec. VI.  Each row has the
# claim, where it is in the paper, the evidence the toolkit computed (here, in this
# notebook) and a verdict:
#
# * **reproduced**: the computation agrees with the claim;
# * **refuted**: the computation contradicts the claim as printed;
# * **ambiguous**: the verdict depends on how an ambiguous passage is read (the readings are
#   named and each one's verdict is given);
# * **not checkable**: the toolkit cannot check it (the reason is given).
#
# The claims are about the paper's own design, so the audit always uses the presets
# `paper-dob14` and `paper-dob19` (Sec. VI *as printed*), whatever scenario the build was
# given.  Readings: ambiguity B (tightened input set (26)) `shift` / `symmetric`; ambiguity C
# ($\lambda_r$ inside $r$) `literal` / `tightened`.

# %% tags=["parameters"]
SCENARIO_FILES = {}
SOURCE = "presets"
QUICK = False
DURATION = None
CACHE_DIR = None

# %% tags=["remove-input"]
import math

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import display
from scipy.integrate import quad
from scipy.linalg import expm

from drmpc_verify.certify.certificate import certify
from drmpc_verify.certify.conditions import analyse
from drmpc_verify.paper import kinematics as model
from drmpc_verify.paper.observers import design_observer
from drmpc_verify.paper.terminal import terminal_control
from drmpc_verify.report.build import (
    cached_simulate,
    emit_summary,
    fmt,
    layer_status,
    md,
    md_table,
    minmax_duration,
    sec6_claims,
)
from drmpc_verify.report.notebook_support import start_notebook
from drmpc_verify.scenario import LAMBDA_R_READINGS, TIGHTENINGS, Reading, preset

start_notebook("audit")

PAPER = {n: preset(n) for n in ("paper-dob14", "paper-dob19")}
READINGS = [Reading(tightening=t, lambda_r=l) for t in TIGHTENINGS for l in LAMBDA_R_READINGS]


def rl(rd):
    return f"{rd.tightening}/{rd.lambda_r}"


CERTS = {n: {rl(rd): certify(sc, reading=rd) for rd in READINGS} for n, sc in PAPER.items()}
C14 = CERTS["paper-dob14"]["shift/literal"].analysis
C19 = CERTS["paper-dob19"]["shift/literal"].analysis
sc14, sc19 = PAPER["paper-dob14"], PAPER["paper-dob19"]
a, rho = sc14.robot.a, sc14.robot.rho
T, delta = sc14.horizon.T, sc14.horizon.delta
vr, wr = sc14.reference.vr, sc14.reference.wr

LEDGER = []
VERDICTS = ("reproduced", "refuted", "ambiguous", "not checkable")


def claim(section, text, where, evidence, verdict, readings=None):
    """One ledger row; ``readings`` maps a reading's name to its verdict (for ambiguous rows)."""
    if verdict not in VERDICTS:
        raise ValueError(f"verdict {verdict!r} not in {VERDICTS}")
    if verdict == "ambiguous" and not readings:
        raise ValueError(f"ambiguous claim without readings: {text}")
    LEDGER.append(
        {
            "section": section,
            "claim": text,
            "where": where,
            "evidence": evidence,
            "verdict": verdict,
            "readings": readings or {},
        }
    )


def _within_tol(tr):
    """' (worst margin m)' when every margin is >= 0; when the worst is negative, the tolerance
    that made the monitor hold there (a monitor holds where margin >= -tol)."""
    m = np.asarray(tr.margin, dtype=float)
    ok = np.isfinite(m)
    if not ok.any():
        return ""
    if tr.worst_margin >= 0:
        return f" (worst margin {tr.worst_margin:.3g})"
    i = int(np.nanargmin(np.where(ok, m, np.inf)))
    tol = float(np.asarray(tr.tol, dtype=float)[i])
    return (
        f" within its tolerance: worst margin {tr.worst_margin:.3g} at t = {float(tr.t[i]):.3g} s "
        f"is above −tol = {-tol:.3g} (the monitor's tolerance at that step; a float check, "
        "not a proof)"
    )


def verdict_cell(x):
    """The verdict of a ledger row in words, with the verdict per reading when ambiguous."""
    v = x["verdict"]
    if x["readings"]:
        v += "<br>" + "<br>".join(f"{k}: {w}" for k, w in x["readings"].items())
    return v


def show_section(sec):
    """The ledger rows of one section, under its heading (numbered as in the ledger)."""
    rows = [
        [str(i), x["claim"], x["where"], x["evidence"], verdict_cell(x)]
        for i, x in enumerate(LEDGER, start=1)
        if x["section"] == sec
    ]
    if rows:
        display(md(md_table(["#", "claim", "where", "evidence", "verdict"], rows)))
    else:
        display(md("No claim of this section could be evaluated in this build."))


def combine(per_reading):
    """reproduced / refuted when every reading agrees; ambiguous (with the readings) otherwise."""
    vals = set(per_reading.values())
    if vals == {"inconclusive"}:
        return "not checkable", None
    if vals == {"reproduced"}:
        return "reproduced", None
    if vals == {"refuted"}:
        return "refuted", None
    return "ambiguous", per_reading


def q(an, name):
    return an.quantities[name]


others = [n for n in (SCENARIO_FILES or {}) if n not in PAPER]
display(
    md(
        "This build was given "
        + (
            f"the scenario(s) {', '.join('`' + n + '`' for n in others)}; they are covered by "
            "the certificate and reproduction reports. "
            if others
            else f"{SOURCE}. "
        )
        + "The audit checks the paper's printed design (`paper-dob14`, `paper-dob19`)."
    )
)

# %% [markdown]
# ## A. Printed numbers

# %% tags=["remove-input"]
S = "A. printed numbers"

# A1: b = a / rho
b_true = a / rho
b_pr = sc14.robot.printed_b
rho_implied = a / b_pr
chk = {c.id: c for c in C14.checks}
claim(
    S,
    f"b = a/ρ = {b_pr} rad/s",
    "Sec. VI, (2)",
    f"a/ρ = {a}/{rho} = {b_true:.6f}; the printed value differs by {abs(b_true - b_pr):.2e} "
    f"(half a unit of its last digit is 5e-05). The printed b is a/ρ for ρ = a/b = "
    f"{rho_implied:.6f} m, not the printed ρ = {rho} m. The toolkit uses a/ρ.",
    "refuted" if chk["robot.printed_b"].verdict == "fails" else "reproduced",
)

# A2: the printed gain L
obs19 = design_observer(sc19.observer)
Lp = np.asarray(sc19.observer.printed_L)
ev_p = np.sort(np.linalg.eigvals(obs19.W - np.outer(Lp, obs19.C)).real)
rd_chk = {c.id: c for c in C19.checks}
claim(
    S,
    f"placing the poles of W − LC at {[p.real for p in sc19.observer.poles]} yields "
    f"L = {[float(x) for x in Lp]}",
    "Sec. VI",
    f"Ackermann placement gives L = [{', '.join(f'{x:.7f}' for x in obs19.L)}]; the printed L "
    f"is it rounded to 4 decimals (max deviation "
    f"{float(np.max(np.abs(Lp - obs19.L))):.2e}). With the printed, rounded L the poles move to "
    f"[{', '.join(f'{x:.5f}' for x in ev_p)}] (by up to "
    f"{rd_chk['observer.printed_gain_poles'].lhs:.2e}) and the transient peak to "
    f"{q(C19, 'transient_peak_printed_gain').value:.6f} (placed gain: "
    f"{q(C19, 'transient_peak').value:.6f}).",
    "reproduced" if rd_chk["observer.printed_gain_rounding"].verdict == "holds" else "refuted",
)

# A3: eta = 0.0042 bounds (33)
S33 = q(C14, "disturbance_sup")
eta = sc14.disturbance.eta
A1c = C14.condition("assumption1")
claim(
    S,
    f"the disturbance (33) is bounded by η = {eta}",
    "Sec. VI, (33), Assumption 1",
    f"sup_t |d_v(t)| is certified in [{S33.lower:.7f}, {S33.upper:.7f}] "
    f"({S33.note}); it exceeds η by {S33.value - eta:.2e} "
    f"({100 * (S33.value - eta) / eta:.2f} %). The crude bound 0.0024 + 0.0019 = "
    f"{0.0024 + 0.0019:.4f} also exceeds η.",
    "refuted" if A1c.verdict == "fails" else "reproduced",
)

# A4: Assumption 2 for the exosystem state
A2c = C19.condition("assumption2")
claim(
    S,
    "the exosystem state of (33) satisfies Assumption 2, ‖d‖ ≤ η/‖C‖",
    "Sec. IV-B, Assumption 2, Sec. VI",
    f"‖d(t)‖ = {A2c.lhs:.6f} (constant in t) against η/‖C‖ = {eta}/√2 = {A2c.rhs:.6f}: margin "
    f"{A2c.margin:.2e}.",
    "refuted" if A2c.verdict == "fails" else "reproduced",
)

# A5/A6: eps against Lemmas 3-4 under each reading (existence of a varrho)
for name, sc in PAPER.items():
    per_paper, per_all, ev = {}, {}, []
    for r_name, c in CERTS[name].items():
        an = c.analysis
        fp, fa = an.feasible_varrho_paper, an.feasible_varrho
        per_paper[r_name] = "reproduced" if fp else "refuted"
        per_all[r_name] = "reproduced" if fa else "refuted"
        sets = " ∪ ".join(f"[{x:.6f}, {y:.6f}]" for x, y in fp) or "∅"
        ev.append(f"{r_name}: ϱ ∈ {sets}")
        if not fp:
            cf = [
                x
                for x in an.conflicts
                if x.get("gap") is not None
                and all(an.condition(i).source == "paper" for i in x["conditions"])
            ]
            if cf:
                best = min(cf, key=lambda x: x["gap"])
                ev[-1] += f" (conflict {' vs '.join(best['conditions'])}, gap {best['gap']:.2e})"
    v, rd_ = combine(per_paper)
    claim(
        S,
        f"ε = {sc.eps} is admissible for `{name}` (Theorem 1: some ϱ satisfies Theorem 1, "
        f"Lemma 3 (1)-(2), Lemma 4 and ε < r)",
        "Sec. VI; Problem 1, Lemmas 3-4, Theorem 1",
        "sets of ϱ where every condition the paper states holds, at this ε, with the true "
        "sup|d_v|: " + "; ".join(ev),
        v,
        rd_,
    )
    v, rd_ = combine(per_all)
    claim(
        S,
        f"ε = {sc.eps} with some ϱ makes the proof of Theorem 1 go through for `{name}` "
        f"(also the proof obligations: (13) inside the tightened set, L_f = a on it, "
        f"sup|e_dv| ≤ ϱ; and Remark 2)",
        "Lemmas 1-4, Theorem 1, Remark 2",
        "sets of ϱ where every condition holds: "
        + "; ".join(
            f"{r}: "
            + (" ∪ ".join(f"[{x:.6f}, {y:.6f}]" for x, y in c.analysis.feasible_varrho) or "∅")
            for r, c in CERTS[name].items()
        ),
        v,
        rd_,
    )

# A7: r and lambda_r are not printed
ev = []
for r_name, c in CERTS["paper-dob14"].items():
    an = c.analysis
    ev.append(
        f"{r_name}: λ_r = {q(an, 'lambda_r').value:.5f}, r = {q(an, 'r').value:.5f} m at "
        f"ϱ = {an.varrho:.5f}"
    )
claim(
    S,
    "r and λ_r (Problem 1, Lemma 1)",
    "Problem 1, Lemma 1",
    "the paper prints neither; computed for paper-dob14 at the certificate's ϱ: " + "; ".join(ev),
    "not checkable",
)
claim(
    S,
    "ϱ (the design bound of (26) and Lemma 3)",
    "Sec. VI",
    "the paper never prints ϱ; the certificate searches it (witness: largest smallest "
    f"normalized margin), e.g. ϱ = {C14.varrho:.6f} for paper-dob14 and {C19.varrho:.6f} for "
    "paper-dob19 under shift/literal",
    "not checkable",
)

# A8-A10: Lemma 1 choices
ki = q(C14, "k1_interval")
claim(
    S,
    f'P = diag{sc14.weights.P}, Q = diag{sc14.weights.Q} are chosen "according to Lemma 1" '
    f"(p_i q_i < 1/4)",
    "Sec. VI, Lemma 1",
    f"p_i q_i = {sc14.weights.P[0] * sc14.weights.Q[0]:.3f} < 0.25 (margin "
    f"{C14.condition('lemma1.pq1').margin:.3f})",
    "reproduced" if C14.condition("lemma1.pq1").verdict == "holds" else "refuted",
)
claim(
    S,
    f"k̃1 = k̃2 = {sc14.terminal.k1} lie in Lemma 1's gain interval",
    "Sec. VI, Lemma 1",
    f"interval ({ki.value[0]:.5f}, {ki.value[1]:.5f}); margin to the nearer end "
    f"{C14.condition('lemma1.k1').margin:.5f}",
    "reproduced" if C14.condition("lemma1.k1").verdict == "holds" else "refuted",
)
# A11-A12: typos in printed values
claim(
    S,
    f"ω_r = {wr} m/s",
    "Sec. VI",
    f"ω_r enters (1) as θ̇_r, an angular rate: the unit is rad/s (the reference circle then has "
    f"radius v_r/ω_r = {vr / wr:.3f} m)",
    "refuted",
)
u_bad = np.array([-0.2, 0.0])
claim(
    S,
    f"U = {{v_f/0.13 + ω_f/{b_pr} ≤ 1}}",
    "Sec. VI",
    f"without the absolute values of (2) this is a half-plane: u = {u_bad.tolist()} satisfies it "
    f"({u_bad[0] / a + u_bad[1] / b_pr:.3f} ≤ 1) but has the index |v|/a + |ω|/b = "
    f"{float(model.constraint_index(u_bad, a, rho)):.3f} > 1 of (2)",
    "refuted",
)

# A13: DOB (14) gain against the error bound its proof uses
c = C14.condition("observer.dob14_error_bound")
eb = q(C14, "estimation_error_bound")
claim(
    S,
    f"with L1 = {sc14.observer.L1}, the DOB (14) error satisfies ‖e_dv‖ ≤ η (used in the "
    "proof of Theorem 1 (1))",
    "Sec. VI, proof of Theorem 1",
    f"from (15) with e_dv(t0) = d_v(t0) (Remark 3): sup|e_dv| ≤ max(|d_v(t0)|, sup|d_v'|/L1) = "
    f"{eb.value:.6f} ≤ η = {eta} (sup|d_v'|/L1 = {c.lhs:.2e}). The proof cites Lemma 1 for this "
    "bound, which is the terminal-region lemma; it follows from Proposition 1 and (15).",
    "reproduced" if (c.verdict == "holds" and eb.upper <= eta) else "refuted",
)

# A14: observer of (19)
c1, c2 = C19.condition("observer.detectable"), C19.condition("observer.hurwitz")
claim(
    S,
    "(C, W) is completely observable and W − LC is Hurwitz with the placed poles",
    "Sec. VI, Proposition 2",
    f"smallest PBH singular value {c1.lhs:.4f} > 0; largest real part of eig(W − LC) "
    f"certified at {c2.lhs:.6f}",
    "reproduced" if (c1.verdict == c2.verdict == "holds") else "refuted",
)

N = sc14.horizon.N
claim(
    S,
    "(29): the optimal sequence u*(t_k|t_k), …, u*(t_{k+N}|t_k) with T = Nδ",
    "(29)",
    f"T/δ = {T}/{delta} = {N} intervals on [t_k, t_k + T), so N = {N} piecewise-constant inputs; "
    f"(29) lists N + 1 = {N + 1}",
    "ambiguous",
    {
        "N inputs on [t_k, t_k+T) (the toolkit)": "refuted (off by one)",
        "N + 1 knots, the last unused": "reproduced",
    },
)

# %% [markdown]
# The disturbance (33) against the declared bound η, over one common period of its two
# harmonics:

# %% tags=["remove-input"]
ts = np.linspace(0, 2 * math.pi / 1.25, 4001)
dv = sum(
    h.amplitude * (np.sin if h.function == "sin" else np.cos)(h.frequency * ts + h.phase)
    for h in sc14.disturbance.terms
)
fig, ax = plt.subplots(figsize=(8, 3.6))
ax.plot(ts, 1e3 * dv, label="d_v(t) of (33)")
ax.axhline(1e3 * eta, color="C3", ls="--", label=f"declared η = {eta} m/s")
ax.axhline(-1e3 * eta, color="C3", ls="--")
ax.axhspan(
    1e3 * eta,
    1e3 * S33.upper,
    color="C3",
    alpha=0.25,
    label=f"excess: sup|d_v| = {S33.value:.6f} m/s",
)
ax.axhspan(-1e3 * S33.upper, -1e3 * eta, color="C3", alpha=0.25)
ax.set_xlabel("t (s)")
ax.set_ylabel("d_v (mm/s)")
ax.set_title("(33) exceeds the declared bound η")
ax.legend(loc="lower right")
plt.show()

# %% tags=["remove-input"]
show_section(S)

# %% [markdown]
# ## B. The design of Sec. VI against each condition, under each reading
#
# Each condition of the certificate that depends on the reading (through $\varrho$,
# $\varepsilon$, $r$ or $\lambda_r$), evaluated at the paper's $\varepsilon$ and the
# certificate's $\varrho$ for that reading (its witness), with the condition's own set of
# admissible $\varrho$; whether one $\varrho$ satisfies all of them together is in section A.  The reading-independent
# conditions are in sections A and C.  An `inconclusive` reading
# means that the toolkit's sufficient condition could not be proved there.  A condition that
# holds under every reading is *reproduced*, one that fails under every reading *refuted*,
# otherwise *ambiguous* (the verdict per reading is given).

# %% tags=["remove-input"]
S = "B. conditions under each reading"
MAP = {"holds": "reproduced", "fails": "refuted", "inconclusive": "inconclusive"}
COVERED = {"remark2"}  # in section D
for name in PAPER:
    first = next(iter(CERTS[name].values())).analysis
    for cond in first.conditions:
        if not cond.depends_on or cond.id in COVERED or cond.source == "repaired":
            continue  # reading-independent: sections A and C; repaired ones: section B2

        per, ev = {}, []
        for r_name, c in CERTS[name].items():
            x = c.analysis.condition(cond.id)
            per[r_name] = MAP[x.verdict]
            own = c.analysis.varrho_sets.get(cond.id)
            own_s = (
                ""
                if own is None
                else "; its own ϱ set "
                + (" ∪ ".join(f"[{lo:.5g}, {hi:.5g}]" for lo, hi in own) or "∅")
            )
            ev.append(
                f"{r_name}: {x.lhs:.6g} vs {x.rhs:.6g} at ϱ = {c.analysis.varrho:.6g}, "
                f"margin {x.margin:.3g} ({x.verdict}{own_s})"
            )
        vals = set(per.values())
        if vals == {"inconclusive"}:
            v, rd_ = "not checkable", None
        elif len(vals) == 1:
            v, rd_ = vals.pop(), None
        else:
            v, rd_ = "ambiguous", per
        claim(
            S,
            f"`{name}`: {cond.statement} [`{cond.id}`, source: {cond.source}]",
            cond.reference,
            "; ".join(ev) + f" (ε = {first.eps})",
            v,
            rd_,
        )

# %% tags=["remove-input"]
show_section(S)

# %% [markdown]
# ## B2. The compensation reading (ambiguity D): as printed / continuous / held / predictive
#
# The paper's proofs assume the compensation `dhat_v(t)` applied continuously (the mismatch of
# a sample is `int |e_dv|`); Algorithm 1 holds `dhat_v(t_k)` over the sample.  For the designs
# of Sec. VI (reading `symmetric / tightened`): the paper's own conditions (*as printed*),
# every condition under the continuous reading, under held (with the repaired conditions of
# `docs/derivations/held-compensation.md`) and, for DOB (19), under the predictive
# compensation `C e^{W(t - t_k)} dhat(t_k)`.  Cells: verdict (normalized margin).

# %% tags=["remove-input"]
from drmpc_verify.certify.compare import compare_compensations  # noqa: E402
from drmpc_verify.report.build import md  # noqa: E402

for name in PAPER:
    cmp_ = compare_compensations(preset(name), tightening="symmetric", lambda_r="tightened")
    summ = cmp_.summary()
    rows = cmp_.rows()
    rows.append(["**verdict**", ""] + [summ[c]["verdict"] for c in cmp_.columns])
    rows.append(
        ["varrho set", ""]
        + [
            " ∪ ".join(f"[{lo:.5g}, {hi:.5g}]" for lo, hi in summ[c]["varrho_set"]) or "∅"
            for c in cmp_.columns
        ]
    )
    display(
        md(
            f"#### `{name}` (symmetric / tightened)\n\n"
            + md_table(["condition", "source", *cmp_.columns], rows)
        )
    )

# %% [markdown]
# ## C. Internal consistency of the equations and of the proof steps

# %% tags=["remove-input"]
S = "C. consistency"
c = C14.condition("consistency.eq6")
claim(
    S,
    "(6) is the time derivative of (4)-(5) along (1), (3)",
    "(4)-(6), ambiguity A",
    c.note + " (AD at 40 random points).",
    "ambiguous",
    {
        "R(θ_f) as printed, + R B2 d_v": "refuted",
        "R(θ_f)ᵀ (body frame), − [d_v, 0] (the toolkit)": "reproduced"
        if c.verdict == "holds"
        else "refuted",
    },
)


def residual(x):
    return f"{x.note or x.relation}: residual {x.lhs:.1e}"


# the equations the certificate checks symbolically or by automatic differentiation (AD)
for an, cid, text, where, evidence in (
    (
        C14,
        "consistency.eq15",
        "(15) follows from (14), (16); −ℓ1 B2 = −L1 is Hurwitz regardless of ξ_f",
        "(14)-(17), Proposition 1",
        residual,
    ),
    (
        C14,
        "consistency.matched",
        "the disturbance is matched: B1(θ)[d, 0]ᵀ = B2(θ) d, so (30) cancels it",
        "(3), (30)",
        residual,
    ),
    (
        C19,
        "consistency.eq20",
        "(20) and (22) follow from (19), (21) along (3) with d_v = C d",
        "(18)-(22)",
        lambda x: f"{x.note} (AD)",
    ),
    (
        C14,
        "lemma1.eq12",
        "(12): ġ + L ≤ 0 under the terminal controller (13)",
        "Definition 1, Lemma 1",
        lambda x: x.note,
    ),
):
    x = an.condition(cid)
    claim(S, text, where, evidence(x), "reproduced" if x.verdict == "holds" else "refuted")

# (32): e^{-Lambda t}
A = obs19.A_err
lam, Theta = np.linalg.eig(A)
kappa = float(np.linalg.cond(Theta))
tp = q(C19, "transient_peak")
grow = {t: float(np.max(np.abs(np.exp(-lam * t)))) for t in (1.0, 5.0, 10.0)}
_tg = np.linspace(0, 8, 1601)
t_pk = float(_tg[int(np.argmax([np.linalg.norm(expm(A * t), 2) for t in _tg]))])
claim(
    S,
    "(32): ‖e_d(t)‖ ≤ ‖Θ‖ ‖e^{−Λ(t−t0)}‖ ‖Θ⁻¹‖ ‖e_d(t0)‖, hence a time that maximizes "
    "‖e^{(W−LC)(t−t0)}‖ exists",
    "proof of Theorem 1 (2), (32)",
    f"Λ = diag({', '.join(f'{z.real:.3g}' for z in lam)}): ‖e^{{−Λt}}‖ = "
    + ", ".join(f"{v:.3g} at t = {t:g}" for t, v in grow.items())
    + f", unbounded, so the printed bound gives no maximum. With e^{{+Λt}} it is "
    f"‖Θ‖‖Θ⁻¹‖ = {kappa:.4g} ≥ the certified peak [{tp.lower:.6f}, {tp.upper:.6f}] "
    f"(the float norm peaks near t = {t_pk:.3f} s).",
    "refuted",
)

# (45)/(49): Hoelder coefficient
qv = max(sc14.weights.Q)
integral, _ = quad(lambda s: math.exp(2 * a * s), delta, T)
holder = math.sqrt(integral)  # (int_delta^T e^{2as} ds)^{1/2}
printed = math.sqrt(math.exp(2 * a * T) - math.exp(2 * a * delta)) / (math.sqrt(2) * a)
correct = math.sqrt(math.exp(2 * a * T) - math.exp(2 * a * delta)) / math.sqrt(2 * a)
claim(
    S,
    "(45), (49): Hölder gives the coefficient 2q²/(√2 a) (e^{2aT} − e^{2aδ})^{1/2}",
    "(44)-(45), (49)",
    f"(∫_δ^T e^{{2as}} ds)^{{1/2}} = {holder:.6f} (quadrature) = "
    f"(e^{{2aT}} − e^{{2aδ}})^{{1/2}}/√(2a) = {correct:.6f}; the printed 1/(√2 a) factor gives "
    f"{printed:.6f}, {printed / correct:.4f} = "
    f"1/√a times too large. At a = {a} < 1 the printed bound stays an upper bound (weaker); "
    f"for a > 1 it would be smaller than the true one and (45) would fail.",
    "refuted" if abs(printed - holder) > 1e-9 * holder else "reproduced",
)
i2, _ = quad(lambda s: math.exp(2 * a * s), delta, T)
claim(
    S,
    "(44)-(45): the quadratic term (q²/2a)(e^{2aT} − e^{2aδ}) I_e²",
    "(44)-(45)",
    f"∫_δ^T e^{{2as}} ds = {i2:.6f} (quadrature) against (e^{{2aT}} − e^{{2aδ}})/(2a) = "
    f"{(math.exp(2 * a * T) - math.exp(2 * a * delta)) / (2 * a):.6f}",
    "reproduced"
    if abs(i2 - (math.exp(2 * a * T) - math.exp(2 * a * delta)) / (2 * a)) < 1e-9 * i2
    else "refuted",
)
rr = q(C14, "r").value
i3, _ = quad(lambda s: (rr * T / s) ** 2, delta, T)
claim(
    S,
    "(45): (27) gives (∫_{t_{k+1}}^{t_k+T} ‖p̃*‖² dτ)^{1/2} ≤ r (T²/δ − T)^{1/2}",
    "(45)",
    f"with ‖p̃*(τ)‖ = rT/(τ − t_k), r = {rr:.5f}: ∫ = {i3:.6e} (quadrature) against "
    f"r²(T²/δ − T) = {rr**2 * (T**2 / delta - T):.6e}",
    "reproduced" if abs(i3 - rr**2 * (T**2 / delta - T)) < 1e-8 * i3 else "refuted",
)

# the q^2 factor in (44)
Qm = np.diag(sc14.weights.Q)
x_, y_ = np.array([1.0, 0.0]), np.array([0.5, 0.0])
ratio = (x_ @ Qm @ x_ - y_ @ Qm @ y_) / (
    np.linalg.norm(x_ - y_) * (np.linalg.norm(x_) + np.linalg.norm(y_))
)
claim(
    S,
    "(44): ‖x‖²_Q − ‖y‖²_Q ≤ q² ‖x − y‖ (‖x‖ + ‖y‖), q the largest Q weight",
    "(44)",
    f"for x = {x_.tolist()}, y = {y_.tolist()} the ratio is {ratio:.4f} = λ_max(Q); "
    f"q = max Q_ii = {qv} gives q² = {qv**2:.4f} < {ratio:.4f}; q = √λ_max(Q) = "
    f"{math.sqrt(qv):.4f} gives q² = {qv:.4f}",
    "ambiguous",
    {
        "q = max Q_ii": "refuted" if qv**2 < ratio - 1e-12 else "reproduced",
        "q = √λ_max(Q) (‖x‖_Q ≤ q‖x‖)": "reproduced",
    },
)

# (39)-(40) algebra
r_, eps_ = rr, C14.eps
tau = np.linspace(delta * 1.000001, T * 0.999999, 20001)  # tau - t_{k+1}, t_k = -delta
lhs40 = r_ * T / (tau + delta) + delta * r_ * T / (tau * (tau + delta))
rhs40 = r_ * T / tau
ok39 = (r_ - r_ * (T - delta) / T) <= delta * r_ / (T - delta) + 1e-15
claim(
    S,
    "(38)-(40): with ε ≥ r(T−δ)/T, r − ε ≤ δr/(T−δ) ≤ δrT/((τ−t_{k+1})(τ−t_k)) and "
    "(38) + (39) give (40)",
    "Lemma 3 (2), (37)-(40)",
    f"r − r(T−δ)/T = {r_ * delta / T:.3e} ≤ δr/(T−δ) = {delta * r_ / (T - delta):.3e}; "
    f"rT/(τ−t_k) + δrT/((τ−t_{{k+1}})(τ−t_k)) − rT/(τ−t_{{k+1}}) has max |·| "
    f"{float(np.max(np.abs(lhs40 - rhs40))):.1e} over τ ∈ [t_{{k+1}}, t_k + T) (an identity)",
    "reproduced" if ok39 and float(np.max(np.abs(lhs40 - rhs40))) < 1e-9 else "refuted",
)

# Lemma 4 proof: d/dt ||p||^2 = -2(k1 x^2 + k2 y^2) under (13)
rng = np.random.default_rng(4)
worst = 0.0
k1, k2 = sc14.terminal.k1, sc14.terminal.k2
for _ in range(200):
    p = rng.uniform(-0.1, 0.1, 2)
    th = rng.uniform(-math.pi, math.pi)
    u = terminal_control(p, th, k1, k2, vr, rho)
    pdot = model.error_rhs_eq8(p, th, u, vr, rho)
    worst = max(worst, abs(2 * p @ pdot + 2 * (k1 * p[0] ** 2 + k2 * p[1] ** 2)))
claim(
    S,
    "Lemma 4's proof: under (13), d/dτ ‖p̃‖² = −2(k̃1 x̃² + k̃2 ỹ²) ≤ −2k̃‖p̃‖²",
    "proof of Lemma 4",
    f"(8) with (13) at 200 random points: max residual {worst:.1e}",
    "reproduced" if worst < 1e-12 else "refuted",
)

# Lemma 2 over U
vv = np.array([[a, 0], [-a, 0], [0, a / rho], [0, -a / rho]])
lip = float(np.max(np.hypot(vv[:, 0], rho * vv[:, 1])))
claim(
    S,
    "Lemma 2: (7) with u ∈ U is Lipschitz with L_f = a",
    "Lemma 2",
    f"‖∂(B1(θ)u)/∂θ‖ = √(v² + ρ²ω²) is convex, so its sup over the polytope U is at a vertex: "
    f"{lip:.6f} = a (the other partial derivatives vanish). For inputs in the tightened set "
    f"under the shift reading the sup is a + ϱ (see B, `lemma2.lipschitz`).",
    "reproduced" if abs(lip - a) < 1e-15 else "refuted",
)

# (35): ||p_rf difference|| <= ||xi difference||
th0 = 0.3
D = q(C14, "r").value
xi_r = np.array([0.0, 0.0, 0.0])
xi_f = np.array([-D * math.cos(0.7), -D * math.sin(0.7), th0])  # ||p_r - p_f|| = D
h = 1e-7
J = np.zeros((2, 3))
for j in range(3):
    e = np.zeros(3)
    e[j] = h
    J[:, j] = (
        model.tracking_error(xi_f + e, xi_r)[0] - model.tracking_error(xi_f - e, xi_r)[0]
    ) / (2 * h)
U_, s_, Vt = np.linalg.svd(J)
step = 1e-3 * Vt[0]
ratio35 = np.linalg.norm(
    model.tracking_error(xi_f + step, xi_r)[0] - model.tracking_error(xi_f, xi_r)[0]
) / np.linalg.norm(step)
claim(
    S,
    "(35): ‖p̃_rf(τ|t_{k+1}) − p̃*_rf(τ|t_k)‖ ≤ ‖ξ̃_f(τ|t_{k+1}) − ξ̃*_f(τ|t_k)‖",
    "proof of Lemma 3, before (35)",
    f"the Jacobian of (4) in ξ_f has largest singular value {s_[0]:.6f} = √(1 + ‖p_r − p_f‖²) "
    f"at ‖p_r − p_f‖ = r = {D:.4f} m; an explicit pair of follower states "
    f"{np.linalg.norm(step):.0e} "
    f"apart has ‖Δp_rf‖/‖Δξ_f‖ = {ratio35:.6f} > 1. The inequality needs the factor "
    f"√(1 + ‖p_rf‖²) (≤ {math.sqrt(1 + D**2):.5f} inside Ω_r): the heading error rotates p_rf.",
    "refuted" if ratio35 > 1 + 1e-9 else "reproduced",
)

# Omega_r subset Omega_f
lev = q(C14, "omega_f_level").value
kvec = np.array([k1, k2])
p_b = rr * kvec / np.linalg.norm(kvec)
claim(
    S,
    "Ω_r = {‖p̃‖ ≤ r} ⊂ Ω_f = {k̃1|x̃| + k̃2|ỹ| < (a − ϱ)(λ_f − λ_r)}",
    "Sec. V, before Lemma 4",
    f"r‖k̃‖ = {rr * np.linalg.norm(kvec):.8f} equals the level of Ω_f, {lev:.8f} (by the "
    f"definition of r): the boundary point p̃ = r k̃/‖k̃‖ = [{p_b[0]:.5f}, {p_b[1]:.5f}] of the "
    f"closed ball has k̃1|x̃| + k̃2|ỹ| = {float(kvec @ np.abs(p_b)):.8f}, not < the level. "
    "The open ball is inside; the closed one only touches the boundary.",
    "refuted" if float(kvec @ np.abs(p_b)) >= lev * (1 - 1e-12) else "reproduced",
)

# (26) prints rho where varrho is meant
an_rho = analyse(sc14, varrho=rho)
bad = [x.id for x in an_rho.conditions if x.verdict == "fails" and x.depends_on]
claim(
    S,
    "(26): ũ_f ∈ U ⊖ {[ρ, 0]ᵀ}",
    "(26)",
    f"read literally with ρ = {rho} m (the wheel base) as the tightening, the ϱ-dependent "
    f"conditions failing at ε = {sc14.eps} are {', '.join(bad) or 'none'}; Lemma 3 and Remark 2 "
    "use ϱ, so ρ is the OCR's (or the paper's) symbol for ϱ",
    "ambiguous",
    {
        "ρ = 0.0267 (literal symbol)": "refuted" if bad else "reproduced",
        "ϱ, a design parameter (the toolkit)": "reproduced",
    },
)

# Theorem 2 (1) proof: sigma is class K in ||d_v'||
L1 = sc14.observer.L1
dbar = 0.003
Ie0 = dbar * (1 - math.exp(-L1 * delta)) / L1
claim(
    S,
    "proof of Theorem 2 (1): ∫_{t_k}^{t_{k+1}} ‖e_dv‖ dτ, hence σ, is a class-K function of ‖ḋ_v‖",
    "(50)-(51)",
    f"for a constant disturbance d_v = {dbar} m/s (ḋ_v ≡ 0), (15) with e_dv(t0) = d_v gives "
    f"I_e = d_v (1 − e^{{−L1 δ}})/L1 = {Ie0:.3e} > 0 on the first interval, so σ(0) > 0: "
    "I_e also depends on the initial error through β of (50). ISS follows only after the "
    "decaying β term is accounted for.",
    "refuted",
)
claim(
    S,
    "(51): ΔV ≤ α(‖p_rf(t_k)‖) + σ(‖ḋ_v‖)",
    "(51)",
    "(49) gives ΔV < −α + σ; the printed + sign (OCR or typo) would not give a decrease",
    "ambiguous",
    {"as printed (+α)": "refuted", "−α, as (49) gives": "reproduced"},
)
claim(
    S,
    "(27): ‖p̃_rf(τ|t_k)‖ ≤ rT/(τ − t_k) for τ ∈ [t_k, t_k + T)",
    "(27)",
    "the bound is infinite at τ = t_k; in discrete time the toolkit enforces it at "
    f"τ = t_k + jδ, j = 1…{N}",
    "ambiguous",
    {
        "continuous τ including t_k": "not checkable (bound unbounded at τ = t_k)",
        "sampled, j ≥ 1 (the toolkit)": "reproduced",
    },
)

# Remark 3 / initial errors
dv0 = sum(
    h.amplitude * (math.sin if h.function == "sin" else math.cos)(h.phase)
    for h in sc14.disturbance.terms
)
claim(
    S,
    "Remark 3: z(t0) = −q(ξ_f(t0)) makes d̂(t0) = 0, so the initial estimation error is "
    "bounded by η (DOB (14))",
    "Remark 3, Algorithm 1",
    f"e_dv(t0) = d_v(t0) = {dv0:.6f} ≤ η = {eta}",
    "reproduced" if abs(dv0) <= eta else "refuted",
)
claim(
    S,
    "proof of Theorem 1 (2): ‖e_d(t0)‖ ≤ η/‖C‖ from z2(t0) = −q2 and Assumption 2",
    "proof of Theorem 1 (2)",
    f"e_d(t0) = d(t0) with ‖d(t0)‖ = {A2c.lhs:.6f} against η/‖C‖ = {A2c.rhs:.6f}",
    "refuted" if A2c.verdict == "fails" else "reproduced",
)

# %% tags=["remove-input"]
show_section(S)

# %% [markdown]
# ## D. Remark 2 and the proof steps that the online monitors test
#
# Remark 2 (the applied input stays in U) is checked offline by the certificate under each
# reading, and online on closed-loop runs; the proof steps (34), (36) and (49) are checked
# along the simulated trajectory by the monitors, when that layer of the toolkit exists.

# %% tags=["remove-input"]
S = "D. Remark 2 and monitored proof steps"
for name in PAPER:
    per, ev = {}, []
    for r_name, c in CERTS[name].items():
        x = c.analysis.condition("remark2")
        per[r_name] = MAP[x.verdict]
        ev.append(f"{r_name}: {x.statement.split(': ')[-1]}, margin {x.margin:.3g} ({x.verdict})")
    v, rd_ = combine(per)
    claim(
        S,
        f"Remark 2 for `{name}`: (26) guarantees that the applied input (30) is in U "
        "(offline, every admissible state)",
        "Remark 2, (26), (30)",
        "; ".join(ev),
        v,
        rd_,
    )

HAVE_SIM, MISSING_SIM = layer_status("drmpc_verify.sim:simulate")
HAVE_MON, MISSING_MON = layer_status(
    "drmpc_verify.monitors.core:monitor", "drmpc_verify.sim:simulate"
)
# The closed-loop runs: the paper's presets with DRMPC (the same runs as the reproduction
# report, shared through the build's cache), paper-dob14 also under the reading under which
# its design certifies (symmetric / tightened), and the baselines on paper-dob19.
SIM_RUNS, MON_RUNS, BASE = {}, {}, {}
if HAVE_SIM:
    for name, sc in PAPER.items():
        dur = float(DURATION) if DURATION else sc.simulation.duration
        SIM_RUNS[name] = (sc, cached_simulate(sc, CACHE_DIR, controller="drmpc", duration=dur))
    sc_alt = sc14.with_reading("symmetric", "tightened")
    dur = float(DURATION) if DURATION else sc_alt.simulation.duration
    MON_RUNS = dict(SIM_RUNS)
    MON_RUNS["paper-dob14 (symmetric/tightened)"] = (
        sc_alt,
        cached_simulate(sc_alt, CACHE_DIR, controller="drmpc", duration=dur),
    )
    bsc, brun = SIM_RUNS["paper-dob19"]
    bdur = float(brun.metadata["duration"])
    BASE["robust"] = cached_simulate(bsc, CACHE_DIR, controller="robust", duration=bdur)
    BASE["minmax"] = cached_simulate(
        bsc, CACHE_DIR, controller="minmax", duration=minmax_duration(bdur, QUICK)
    )

if HAVE_MON:
    from drmpc_verify.monitors.core import monitor

    REPORTS = {n: monitor(r, scenario=sc) for n, (sc, r) in MON_RUNS.items()}
    first = next(iter(REPORTS.values()))
    for mname in first.names:
        tr0 = first[mname]
        if tr0.kind not in ("theorem", "proof", "claim"):
            continue  # "stronger" monitors test beliefs the paper does not state
        per, ev = {}, []
        for run_name, rep in REPORTS.items():
            if mname not in rep:
                continue
            tr = rep[mname]
            sc_run = MON_RUNS[run_name][0]
            rdg = f"{sc_run.reading.tightening}/{sc_run.reading.lambda_r}"
            if tr.n_evaluated == 0:
                ev.append(f"{run_name}: not evaluated")
                continue
            v = "refuted" if tr.ever_failed else "reproduced"
            if per.get(rdg) != "refuted":
                per[rdg] = v
            ev.append(
                f"{run_name}: "
                + (
                    f"fails first at t = {tr.first_failure_time:.3g} s, {int(tr.failed.sum())} of "
                    f"{tr.n_evaluated} steps, worst margin {tr.worst_margin:.3g}"
                    if tr.ever_failed
                    else f"holds at all {tr.n_evaluated} steps" + _within_tol(tr)
                )
            )
        if not per:
            claim(
                S,
                f"{tr0.statement} [`{mname}`]",
                tr0.reference,
                "; ".join(ev) or "not evaluated on these runs",
                "not checkable",
            )
            continue
        v, rd_ = combine(per)
        qnote = (
            f"; q reading {first.settings.get('q_reading', 'sqrt')} (q² = max Q)"
            if mname.startswith("value.")
            else ""
        )
        claim(
            S,
            f"{tr0.statement} [`{mname}`, {tr0.kind}]",
            tr0.reference,
            "; ".join(ev)
            + (f". {tr0.note}" if tr0.note else "")
            + f" (online monitor on the runs of the presets{qnote})",
            v,
            rd_,
        )
else:
    for text, where in (
        ("(34): ‖ξ_f(t_{k+1}) − ξ̃*(t_{k+1}|t_k)‖ ≤ e^{aδ} ∫ ‖e_dv‖ along the closed loop", "(34)"),
        ("(36): the shifted candidate ends in Ω_r at every step", "(35)-(36)"),
        ("(49): the decrease bound of V along the closed loop", "(43)-(49)"),
    ):
        claim(
            S,
            text,
            where,
            f"the monitors layer ({'; '.join(MISSING_MON)}) is not in this build of the toolkit",
            "not checkable",
        )

# Counterexamples stored by the falsifier (drmpc_verify/falsify/counterexamples): searched over designs the
# certificate certifies, so a failure there refutes the paper's claim itself, not only the
# paper's design.  Replayed and plotted in the properties report.
import json as _json

from drmpc_verify.falsify import STORED_COUNTEREXAMPLES

CX_DIR = STORED_COUNTEREXAMPLES
if HAVE_MON and CX_DIR.is_dir():
    from drmpc_verify.falsify.search import CLAIMS as FCLAIMS
    from drmpc_verify.scenario import load_scenario

    for rp in sorted(CX_DIR.glob("*.json")):
        rep = _json.loads(rp.read_text(encoding="utf-8"))
        fc = FCLAIMS.get(rep.get("property", ""))
        if fc is None or fc.kind not in ("theorem", "proof", "claim") or not rep.get("found"):
            continue
        toml = rp.with_name(rep.get("scenario_file", rp.stem + ".toml"))
        cv = certify(load_scenario(toml)).verdict if toml.exists() else "missing scenario file"
        claim(
            S,
            f"{fc.statement} [falsifier: `{fc.name}`]",
            fc.reference,
            f"stored counterexample `{toml.name}`: monitor {rep.get('monitor')} fails first at "
            f"t = {fmt(rep.get('first_failure_time'))} s with margin {fmt(rep.get('margin'))} "
            f"(found after {rep.get('examples_tried')} examples, seed {rep.get('seed')}); the "
            f"counterexample design's certificate verdict: {cv}",
            "refuted",
        )

# %% tags=["remove-input"]
show_section(S)

# %% [markdown]
# ## E. Qualitative statements of Sec. VI
#
# From the closed-loop runs of the presets (the scenario's reading, shift / literal), with
# the criteria stated in each row; the reproduction report shows the figures.

# %% tags=["remove-input"]
S = "E. Sec. VI statements"
if HAVE_SIM:
    durs = sorted({float(r.metadata["duration"]) for _, r in SIM_RUNS.values()})
    for c in sec6_claims(SIM_RUNS, BASE, reference_run="paper-dob19"):
        claim(
            S,
            c["claim"],
            c["where"],
            c["evidence"] + f" (runs of {', '.join(f'{d:g}' for d in durs)} s)",
            c["verdict"],
        )
else:
    SEC6 = [
        (
            "Fig. 3: the DOB (14) estimation error is bounded and converges to a neighbourhood of "
            "the origin; the static error depends on the derivative of the disturbance",
            "Sec. VI, Fig. 3",
        ),
        (
            "Fig. 4: the tightened input constraint (26) is active over t ∈ [0, 0.7 s]",
            "Sec. VI, Fig. 4",
        ),
        ("Fig. 4: during that interval the applied input satisfies u_f ∈ U", "Sec. VI, Fig. 4"),
        ("Fig. 5: the closed loop with DOB (14) is stable", "Sec. VI, Fig. 5"),
        (
            "Fig. 6: the DOB (19) estimate approaches the disturbance asymptotically",
            "Sec. VI, Fig. 6",
        ),
        ("Fig. 7: (26) is active over t ∈ [0, 0.7 s] and u_f ∈ U (DOB (19))", "Sec. VI, Fig. 7"),
        ("Fig. 8: p_rf and p_fe converge to the origin (DOB (19))", "Sec. VI, Fig. 8"),
        (
            "Figs. 9-10: robust MPC [34] and min-max MPC [35] have smoother inputs and track worse",
            "Sec. VI, Figs. 9-10",
        ),
    ]
    for text, where in SEC6:
        claim(
            S,
            text,
            where,
            f"the closed-loop simulator ({'; '.join(MISSING_SIM)}) is not in "
            "this build of the toolkit",
            "not checkable",
        )
# %% [markdown]
# ### Sec. VI-B, the E-puck experiment, in simulation
#
# The hardware is out of reach; its effects are not: the presets `paper-experiment-dob14`
# / `-dob19` add motion-capture pose noise, a Wi-Fi delay, a DOB sampled on the robot and
# stepper wheels (plausible E-puck values, *inputs* with their sources, since the paper
# prints none; `drmpc_verify.implementation`).  Each claim is evaluated over seeded noise
# realisations with the metric and criterion stated in its row (`drmpc_verify.experiment`);
# the reproduction report draws the trajectories and the spread (Figs. 12-13).

# %% tags=["remove-input"]
if HAVE_SIM:
    from drmpc_verify.experiment import report_settings, run_experiment, sec6b_claims

    def _sim(sc, duration):
        return cached_simulate(sc, CACHE_DIR, controller="drmpc", duration=duration)

    EXPERIMENT = run_experiment(
        simulate=_sim, **report_settings(QUICK, float(DURATION) if DURATION else None)
    )
    for c in sec6b_claims(EXPERIMENT):
        claim(S, c["claim"], c["where"], c["evidence"], c["verdict"], c["readings"] or None)
else:
    claim(
        S,
        "Sec. VI-B: on the E-puck, DOB (19) tracks better than DOB (14); the residual error is "
        "due to positioning noise",
        "Sec. VI-B, Figs. 11-13",
        f"the closed-loop simulator ({'; '.join(MISSING_SIM)}) is not in this build",
        "not checkable",
    )

# %% tags=["remove-input"]
show_section(S)

# %% [markdown]
# ## The ledger

# %% tags=["remove-input"]
counts = {v: sum(1 for x in LEDGER if x["verdict"] == v) for v in VERDICTS}
display(md(f"**{len(LEDGER)} claims**: " + ", ".join(f"{counts[v]} {v}" for v in VERDICTS) + "."))
sections = list(dict.fromkeys(x["section"] for x in LEDGER))
# one line per section (the rows themselves are under each section's heading above)
display(
    md(
        md_table(
            ["section", "claims", *VERDICTS],
            [
                [
                    sec,
                    str(sum(1 for x in LEDGER if x["section"] == sec)),
                    *[
                        str(sum(1 for x in LEDGER if x["section"] == sec and x["verdict"] == v))
                        for v in VERDICTS
                    ],
                ]
                for sec in sections
            ],
        )
    )
)

# %% tags=["remove-input"]
fig, ax = plt.subplots(figsize=(8, 0.6 + 0.45 * len(sections)))
left = np.zeros(len(sections))
colors = {
    "reproduced": "#3c9a3c",
    "refuted": "#c0392b",
    "ambiguous": "#e0a800",
    "not checkable": "#999999",
}
for v in VERDICTS:
    n = np.array(
        [sum(1 for x in LEDGER if x["section"] == s and x["verdict"] == v) for s in sections]
    )
    ax.barh(sections, n, left=left, color=colors[v], label=v)
    left += n
ax.invert_yaxis()
ax.set_xlabel("number of claims")
ax.set_title("Verdicts per section of the ledger")
ax.legend(loc="lower right")
plt.show()

# %% tags=["remove-input"]
refuted = [x["claim"][:60] for x in LEDGER if x["verdict"] == "refuted"]
emit_summary(
    f"{len(LEDGER)} claims: {counts['reproduced']} reproduced, {counts['refuted']} "
    f"refuted, {counts['ambiguous']} ambiguous, {counts['not checkable']} not checkable",
    counts=counts,
    sections={
        s: {v: sum(1 for x in LEDGER if x["section"] == s and x["verdict"] == v) for v in VERDICTS}
        for s in sections
    },
    ledger=[
        {k: x[k] for k in ("section", "claim", "where", "verdict", "readings")} for x in LEDGER
    ],
)
