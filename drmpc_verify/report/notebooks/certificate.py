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
# # Feasibility certificate
#
# Every offline condition of the paper (Lemma 1, Lemma 2 as used in (34), the observers,
# Assumptions 1-2, Lemmas 3-4, Theorem 1, Remark 2, the consistency of (6), (15), (20)) for
# each scenario, under each of the four readings of the paper's two ambiguous passages
# (ambiguity B: the tightened input set (26), `shift` or `symmetric`; ambiguity C: $\lambda_r$
# inside $r$, `literal` or `tightened`).  Margins are guaranteed enclosures (ball arithmetic);
# `holds` means the whole enclosure is on the right side of zero.  Where the scenario leaves
# $\varrho$ (and $\varepsilon$) free, the certificate evaluates at its *witness*: the value with the
# largest smallest normalized margin.

# %% tags=["parameters"]
# Defaults for running this notebook by hand; `drmpc-verify report` injects its own.
SCENARIO_FILES = {}  # name -> scenario TOML; empty: every preset
SOURCE = "presets"
QUICK = False
DURATION = None
CACHE_DIR = None

# %% tags=["remove-input"]

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import display
from matplotlib.lines import Line2D
from scipy.interpolate import RegularGridInterpolator

from drmpc_verify.certify.certificate import certify
from drmpc_verify.certify.conditions import analyse
from drmpc_verify.certify.tex import relation_math
from drmpc_verify.report.build import emit_summary, fmt, md, md_table
from drmpc_verify.report.notebook_support import start_notebook
from drmpc_verify.scenario import LAMBDA_R_READINGS, TIGHTENINGS, Reading

SCENARIOS, _, _ = start_notebook("certificate", SCENARIO_FILES)
READINGS = [Reading(tightening=t, lambda_r=l) for t in TIGHTENINGS for l in LAMBDA_R_READINGS]
MARK = {"holds": "holds", "fails": "fails", "inconclusive": "inconclusive"}


def rlabel(rd):
    return f"{rd.tightening} / {rd.lambda_r}"


CERTS = {
    name: {rlabel(rd): certify(sc, reading=rd) for rd in READINGS} for name, sc in SCENARIOS.items()
}
display(
    md(
        f"Report on **{SOURCE}**: {len(SCENARIOS)} scenario(s) "
        f"({', '.join(f'`{n}`' for n in SCENARIOS)}), {len(READINGS)} readings each."
    )
)

# %% [markdown]
# ## Verdicts at a glance
#
# One row per scenario and reading: the overall verdict (the worst condition verdict), the
# counts, the `varrho` and `eps` evaluated at and where they came from, and the set of
# `varrho` for which every `varrho`-dependent condition holds (all conditions, and those the
# paper states).


# %% tags=["remove-input"]
def intervals(xs):
    if not xs:
        return "∅"
    return " ∪ ".join(f"[{fmt(a, 5)}, {fmt(b, 5)}]" for a, b in xs)


rows = []
for name, certs in CERTS.items():
    for rl, c in certs.items():
        d = c.to_dict()
        bad = [x["id"] for x in d["conditions"] if x["verdict"] != "holds"]
        rows.append(
            [
                f"`{name}`",
                rl,
                MARK[d["verdict"]],
                f"{d['counts']['holds']} / {d['counts']['fails']} / {d['counts']['inconclusive']}",
                f"{fmt(d['varrho']['value'], 5)} ({d['varrho']['source']})",
                f"{fmt(d['eps']['value'], 5)} ({d['eps']['source']})",
                intervals(d["feasible_varrho"]),
                intervals(d["feasible_varrho_paper"]),
                ", ".join(f"`{b}`" for b in bad) or "—",
            ]
        )
display(
    md(
        md_table(
            [
                "scenario",
                "reading (B / C)",
                "verdict",
                "holds / fails / inconcl.",
                "varrho",
                "eps",
                "varrho set (all)",
                "varrho set (paper's)",
                "not holding",
            ],
            rows,
        )
    )
)

# %% [markdown]
# ## The compensation reading (ambiguity D): as printed / continuous / held / predictive
#
# The proofs of Lemma 3 and Theorem 2 bound the mismatch of a sample by `int |e_dv|`, which
# assumes `dhat_v(t)` applied continuously; Algorithm 1 holds `dhat_v(t_k)` over the sample.
# For each scenario (reading `symmetric / tightened`, the only one under which a design can
# certify): *as printed* is the paper's own conditions under the continuous compensation;
# *held* adds the repaired conditions (`docs/derivations/held-compensation.md`); *predictive*
# (DOB (19)) applies `C e^{W(t - t_k)} dhat(t_k)`.  Cells: verdict (normalized margin) at each
# reading's own witness; `—`: the condition does not belong to that reading.

# %% tags=["remove-input"]
from drmpc_verify.certify.compare import compare_compensations  # noqa: E402

for name, sc in SCENARIOS.items():
    cmp_ = compare_compensations(sc, tightening="symmetric", lambda_r="tightened")
    summ = cmp_.summary()
    rows = cmp_.rows()
    rows.append(["**verdict**", ""] + [summ[c]["verdict"] for c in cmp_.columns])
    rows.append(["varrho set", ""] + [intervals(summ[c]["varrho_set"]) for c in cmp_.columns])
    rows.append(
        ["ultimate radius (Theorem 2, held)", ""]
        + [
            "—"
            if summ[c]["radius"] is None
            else f"{fmt(summ[c]['radius'], 3)} m; limit {fmt(summ[c]['radius_limit'], 3)} m"
            for c in cmp_.columns
        ]
    )
    display(
        md(
            f"#### `{name}`, reading symmetric / tightened\n\n"
            + md_table(["condition", "source", *cmp_.columns], rows)
        )
    )

# %% [markdown]
# ## Condition tables
#
# For each scenario and reading: the relation checked (typeset; the certificate's plain-text
# `relation` says the same), the value (`lhs`), the bound (`rhs`), the margin with its
# guaranteed enclosure, the verdict and the paper reference.  *source* `proof` marks an
# obligation that the paper's proofs use without stating it; `claim` marks Remark 2.

# %% tags=["remove-input"]
for name, certs in CERTS.items():
    display(md(f"### `{name}`"))
    for rl, c in certs.items():
        d = c.to_dict()
        rows = []
        for x in d["conditions"]:
            rows.append(
                [
                    f"`{x['id']}`",
                    x["reference"],
                    relation_math(x),
                    fmt(x["lhs"], 6),
                    fmt(x["rhs"], 6),
                    f"{fmt(x['margin'], 4)} [{fmt(x['margin_lower'], 4)}, "
                    f"{fmt(x['margin_upper'], 4)}]",
                    x["source"],
                    MARK[x["verdict"]],
                ]
            )
        display(
            md(
                f"#### `{name}`, reading {rl}: {MARK[d['verdict']]} "
                f"({d['counts']['holds']} hold, {d['counts']['fails']} fail, "
                f"{d['counts']['inconclusive']} inconclusive; varrho = "
                f"{fmt(d['varrho']['value'], 6)} from {d['varrho']['source']}, eps = "
                f"{fmt(d['eps']['value'], 6)} from {d['eps']['source']})\n\n"
                + md_table(
                    [
                        "id",
                        "reference",
                        "relation",
                        "value",
                        "bound",
                        "margin [enclosure]",
                        "source",
                        "verdict",
                    ],
                    rows,
                )
            )
        )
    # printed numbers: reading-independent
    d = next(iter(certs.values())).to_dict()
    if d["checks"]:
        rows = [
            [
                f"`{x['id']}`",
                x["statement"],
                relation_math(x),
                fmt(x["lhs"], 6),
                fmt(x["rhs"], 6),
                MARK[x["verdict"]],
                x["note"],
            ]
            for x in d["checks"]
        ]
        display(
            md(
                f"#### `{name}`: printed numbers (informational, not in the verdict)\n\n"
                + md_table(
                    ["id", "statement", "relation", "value", "tolerance", "verdict", "note"], rows
                )
            )
        )

# %% [markdown]
# ## The admissible (varrho, eps) region
#
# For each reading, the margin of every condition that depends on (`varrho`, `eps`) is
# evaluated on a grid: with the design API's vectorised region map (a float transcription
# of the certificate's conditions, cross-checked here against the certificate itself), or,
# without it, on a coarse grid of certificates with the margins interpolated (they are
# nearly affine in `varrho` and `eps`, so their zero lines are accurate).  Light shading:
# every condition that the paper *states* holds; dark shading: every condition, including
# the proof obligations and Remark 2.  The dashed line is the
# paper's `eps`; the paper prints no `varrho`, so its choice is a line, not a point.  The
# star is the certificate's witness (largest smallest normalized margin, `eps` free; in
# quick mode at the scenario's `eps`).
# Conditions that do not depend on (`varrho`, `eps`) and fail exclude the whole plane; they
# are named in each panel's title.

# %% tags=["remove-input"]
try:
    from drmpc_verify.design.search import region_map

    HAVE_DESIGN_MAP = True
except ImportError:
    HAVE_DESIGN_MAP = False

NV = NE = 3 if QUICK else 6  # certificate grid when the design API's map is not available
COLORS = plt.rcParams["axes.prop_cycle"].by_key()["color"]


def margin_grid(sc, rd, vs, es):
    """Margins (mid) and verdicts of the (varrho, eps)-dependent conditions, certificate grid."""
    marg, verd, meta = {}, {}, {}
    static_fail = set()
    for i, v in enumerate(vs):
        for j, e in enumerate(es):
            an = analyse(sc, reading=rd, varrho=float(v), eps=float(e))
            for c in an.conditions:
                if not c.depends_on:
                    if c.verdict != "holds" and c.in_verdict:
                        static_fail.add(c.id)
                    continue
                marg.setdefault(c.id, np.full((len(vs), len(es)), np.nan))[i, j] = c.margin
                verd.setdefault(c.id, np.empty((len(vs), len(es)), dtype=object))[i, j] = c.verdict
                meta[c.id] = c.source
    return marg, verd, meta, sorted(static_fail)


def cross_check(sc, rd, fv, fe, margins, nodes):
    """Verdicts of the design map's margins against the certificate at grid nodes ``(i, j)``."""
    bad, n = [], 0
    for i, j in nodes:
        an = analyse(sc, reading=rd, varrho=float(fv[i]), eps=float(fe[j]))
        for c in an.conditions:
            if c.id not in margins or c.verdict == "inconclusive":
                continue
            m = margins[c.id][i, j]
            if not np.isfinite(m):
                continue
            n += 1
            if (m >= 0) != (c.verdict == "holds"):
                bad.append(c.id)
    return n, bad


def map_grids(sc, rd, v_range, e_range, witness):
    """Margins on the window from the design API's region map, cross-checked against the
    certificate at the witness (and, in full mode, six more grid nodes)."""
    rm = region_map(
        sc, reading=rd, n=161 if QUICK else 241, varrho_range=v_range, eps_range=e_range
    )
    fv, fe = rm.varrho, rm.eps
    grids = {cid: np.asarray(m).T for cid, m in rm.margins.items()}  # -> (varrho, eps)
    iw, jw = int(np.argmin(np.abs(fv - witness[0]))), int(np.argmin(np.abs(fe - witness[1])))
    pts = [(iw, jw)] + (
        []
        if QUICK
        else [(i, j) for i in (len(fv) // 2, len(fv) - 1) for j in (0, len(fe) // 2, len(fe) - 1)]
    )
    checked, mismatch = cross_check(sc, rd, fv, fe, grids, pts)
    source = (
        f"design API region map, {len(fv)}x{len(fe)} grid; cross-checked against "
        f"the certificate at {len(pts)} grid node(s): {checked} verdicts, "
        f"{len(mismatch)} mismatches"
        + (f" ({', '.join(sorted(set(mismatch)))})" if mismatch else "")
    )
    return fv, fe, grids, source, mismatch


def interpolated_grids(sc, rd, v_range, e_range):
    """Margins on the window interpolated from an ``NV`` x ``NE`` grid of certificates (a
    condition with one verdict on the whole window is drawn as that verdict)."""
    vs = np.linspace(*v_range, NV)
    es = np.linspace(*e_range, NE)
    marg, verd, _, _ = margin_grid(sc, rd, vs, es)
    fv, fe = np.linspace(*v_range, 241), np.linspace(*e_range, 241)
    FV0, FE0 = np.meshgrid(fv, fe, indexing="ij")
    pts = np.stack([FV0.ravel(), FE0.ravel()], axis=1)
    grids = {}
    for cid, M in marg.items():
        vals = set(verd[cid].ravel())
        if len(vals) == 1:  # same verdict everywhere on the window
            grids[cid] = np.full(FV0.shape, 1.0 if vals == {"holds"} else -1.0)
        else:
            f = RegularGridInterpolator((vs, es), np.where(np.isfinite(M), M, -1.0))
            grids[cid] = f(pts).reshape(FV0.shape)
    return fv, fe, grids, f"{NV}x{NE} grid of certificates, margins interpolated", []


def shade_region(ax, fv, fe, grids, meta):
    """Each condition's zero contour, and the window shaded where the paper's conditions /
    all conditions hold; returns ``(paper's hold, all hold, legend handles)``."""
    FV, FE = np.meshgrid(fv, fe, indexing="ij")
    ok_paper = np.ones(FV.shape, dtype=bool)
    ok_all = np.ones(FV.shape, dtype=bool)
    handles = []
    for k, (cid, M) in enumerate(grids.items()):
        M = np.where(np.isfinite(M), M, -1.0)
        good = M >= 0
        if np.nanmin(M) < 0 < np.nanmax(M):
            col = COLORS[k % len(COLORS)]
            ax.contour(FV, FE, M, levels=[0.0], colors=[col], linewidths=1.2)
            handles.append(Line2D([], [], color=col, label=f"{cid} = 0"))
        ok_all &= good
        if meta.get(cid) == "paper":
            ok_paper &= good
    shade = np.where(ok_all, 2, np.where(ok_paper, 1, 0)).astype(float)
    if shade.max() > 0:
        ax.contourf(FV, FE, shade, levels=[0.5, 1.5, 2.5], colors=["#b7e4b0", "#3c9a3c"], alpha=0.8)
    return ok_paper, ok_all, handles


def region(sc, rd, ax, witness, eps_paper, v_hi, cert):
    """The admissible (varrho, eps) region of ``sc`` under reading ``rd`` drawn on ``ax``,
    around the witness and the paper's eps; returns the shaded shares and the sources."""
    v_w, e_w = witness
    e_lo = min(e_w, eps_paper if eps_paper is not None else e_w)
    e_hi = max(e_w, eps_paper if eps_paper is not None else e_w)
    v_range = (0.0, 1.4 * max(v_w, v_hi, 0.005))
    e_range = (e_lo - 0.002, e_hi + 0.002)
    meta = {c.id: c.source for c in cert.conditions}
    static_fail = sorted(
        c.id for c in cert.conditions if not c.depends_on and c.verdict != "holds" and c.in_verdict
    )
    if HAVE_DESIGN_MAP:
        fv, fe, grids, source, mismatch = map_grids(sc, rd, v_range, e_range, witness)
    else:
        fv, fe, grids, source, mismatch = interpolated_grids(sc, rd, v_range, e_range)
    ok_paper, ok_all, handles = shade_region(ax, fv, fe, grids, meta)
    if eps_paper is not None:
        ax.axhline(eps_paper, color="k", ls="--", lw=1)
        handles.append(Line2D([], [], color="k", ls="--", label=f"paper eps = {eps_paper:g}"))
    ax.plot([v_w], [e_w], marker="*", color="k", ms=10, ls="none")
    handles.append(Line2D([], [], marker="*", color="k", ls="none", label="witness"))
    handles.append(plt.Rectangle((0, 0), 1, 1, color="#b7e4b0", label="paper's conditions hold"))
    handles.append(plt.Rectangle((0, 0), 1, 1, color="#3c9a3c", label="all conditions hold"))
    ax.set_xlim(*v_range)
    ax.set_ylim(*e_range)
    ax.set_xlabel("varrho (m/s)")
    ax.set_ylabel("eps (m)")
    title = rlabel(rd)
    if static_fail:
        title += "\nstatic failures: " + ", ".join(static_fail)
    ax.set_title(title)
    ax.legend(
        handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2, framealpha=0.9
    )
    return {
        "paper_area": float(ok_paper.mean()),
        "all_area": float(ok_all.mean()),
        "static_fail": static_fail,
        "source": source,
        "mismatch": sorted(set(mismatch)),
    }


REGION = {}
for name, sc in SCENARIOS.items():
    fig, axes = plt.subplots(
        1, len(READINGS), figsize=(5.0 * len(READINGS), 7.0), constrained_layout=True
    )
    REGION[name] = {}
    for ax, rd in zip(np.atleast_1d(axes), READINGS, strict=True):
        fixed = CERTS[name][rlabel(rd)].analysis
        # the witness with eps free too (quick mode: the witness at the scenario's eps)
        w = fixed if QUICK else certify(sc.replace({"design": {}}), reading=rd).analysis
        v_hi = max([b for _, b in fixed.feasible_varrho_paper] + [fixed.varrho])
        REGION[name][rlabel(rd)] = region(sc, rd, ax, (w.varrho, w.eps), sc.eps, v_hi, fixed)
    fig.suptitle(f"{name}: admissible (varrho, eps) region under each reading")
    plt.show()
    display(
        md(
            f"`{name}`: "
            + "; ".join(
                f"{r}: {v['source']}; shaded share of the window: paper's conditions "
                f"{100 * v['paper_area']:.2f} %, all {100 * v['all_area']:.2f} %"
                for r, v in REGION[name].items()
            )
        )
    )

# %% tags=["remove-input"]
rows = []
for name, certs in CERTS.items():
    for rl, c in certs.items():
        an = c.analysis
        rows.append(
            [
                f"`{name}`",
                rl,
                fmt(an.eps, 5),
                intervals(an.feasible_varrho_paper),
                intervals(an.feasible_varrho),
                intervals(an.feasible_eps),
            ]
        )
display(
    md(
        "At the scenario's own `eps` (the paper's), the exact sets of `varrho` computed by "
        "the certificate (bisection on the rigorous margins):\n\n"
        + md_table(
            [
                "scenario",
                "reading",
                "eps",
                "varrho: paper's conditions",
                "varrho: all conditions",
                "eps set at the witness varrho",
            ],
            rows,
        )
    )
)

# %% [markdown]
# ## The transient bound
#
# Theorem 1 (2) needs $\sup_{t \geq 0} \Vert e^{(W-LC)t} \Vert_2$.  The certificate encloses
# it rigorously (branch and bound with ball-arithmetic matrix exponentials, Lyapunov tail); the
# curve below is the floating-point $\Vert e^{(W-LC)t} \Vert_2$, the band the certified
# enclosure of its supremum.  For comparison: the bound $\Vert\Theta\Vert\,\Vert\Theta^{-1}\Vert$
# that (32) gives (with $e^{+\Lambda t}$, see the audit for the printed sign), and the peak with
# the gain printed in Sec. VI.  For DOB (14) the error system (15) is scalar,
# $\dot{e} = \dot{d}_v - L_1 e$, whose transient peak is 1.

# %% tags=["remove-input"]
from scipy.linalg import expm

from drmpc_verify.paper.observers import design_observer

TRANSIENT = {}
for name, sc in SCENARIOS.items():
    c = next(iter(CERTS[name].values()))
    q = c.analysis.quantities
    if sc.observer.type.applies("theorem1.1"):
        eb = q.get("estimation_error_bound")
        display(
            md(
                f"**`{name}`** uses DOB (14) with $L_1 = {fmt(sc.observer.L1)}$: the error pole "
                f"is {fmt(-sc.observer.L1)} (transient peak 1); the certified bound on "
                "$\\sup_t |e_{dv}(t)|$ is "
                + (
                    f"{fmt(eb.value, 6)} in [{fmt(eb.lower, 6)}, {fmt(eb.upper, 6)}] ({eb.note})."
                    if eb is not None
                    else "not available."
                )
            )
        )
        continue
    obs = design_observer(sc.observer)
    A = obs.A_err
    tp = q["transient_peak"]
    w, Theta = np.linalg.eig(A)
    kappa = float(np.linalg.cond(Theta))
    ts = np.linspace(0.0, 8.0, 801)
    nrm = np.array([np.linalg.norm(expm(A * t), 2) for t in ts])
    fig, ax = plt.subplots(figsize=(8, 4.2))
    ax.plot(ts, nrm, label=r"$\Vert e^{(W-LC)t} \Vert_2$ (float)")
    ax.axhspan(
        tp.lower,
        tp.upper,
        color="C1",
        alpha=0.4,
        label=f"certified sup in [{tp.lower:.8g}, {tp.upper:.8g}]",
    )
    ax.axhline(tp.lower, color="C1", lw=0.8)
    ax.axhline(
        kappa,
        color="C3",
        ls=":",
        label=rf"(32): $\Vert\Theta\Vert\,\Vert\Theta^{{-1}}\Vert$ = {kappa:.4g}",
    )
    if "transient_peak_printed_gain" in q:
        tq = q["transient_peak_printed_gain"]
        ax.axhline(
            tq.value, color="C2", ls="--", lw=1, label=f"peak with the printed gain: {tq.value:.6g}"
        )
    ax.set_yscale("log")
    ax.set_xlabel(r"$t - t_0$ (s)")
    ax.set_ylabel(r"$\Vert e^{(W-LC)(t-t_0)} \Vert_2$ (-, log scale)")
    ax.set_title(f"{name}: transient of the DOB (19) error system (22)")
    ax.legend()
    plt.show()
    TRANSIENT[name] = {"lower": tp.lower, "upper": tp.upper, "kappa": kappa}
    i = int(np.argmax(nrm))
    eb = q.get("estimation_error_bound")
    display(
        md(
            f"**`{name}`**: $\\sup_t \\Vert e^{{(W-LC)t}} \\Vert$ is certified in [{tp.lower:.10g}, "
            f"{tp.upper:.10g}] (relative width {(tp.upper - tp.lower) / tp.lower:.1e}); the float "
            f"curve peaks at {nrm[i]:.6g} near t = {ts[i]:.3g} s.  The eigenvector bound of (32), "
            f"{kappa:.4g}, is {kappa / tp.upper:.3g} times the true peak.  With it, Theorem 1 (2) "
            f"asks $\\varrho \\geq {fmt(q['eta_used'].value, 5)} \\times {tp.upper:.6g} = "
            f"{fmt(q['eta_used'].value * tp.upper, 5)}$ ({q['eta_used'].note})"
            + (
                f"; the bound on $\\sup |e_{{dv}}|$ from the actual initial error is {fmt(eb.value, 5)}."
                if eb is not None
                else "."
            )
        )
    )

# %% tags=["remove-input"]
parts = []
static_all = {}
for name, certs in CERTS.items():
    verdicts = [c.verdict for c in certs.values()]
    n_hold = sum(v == "holds" for v in verdicts)
    statics = sorted(
        {
            x.id
            for c in certs.values()
            for x in c.conditions
            if not x.depends_on and x.verdict != "holds" and x.in_verdict
        }
    )
    static_all[name] = statics
    parts.append(
        f"{name}: holds in {n_hold}/{len(verdicts)} readings"
        + (f" (static failures: {', '.join(statics)})" if statics else "")
    )
emit_summary(
    "; ".join(parts),
    verdicts={n: {rl: c.verdict for rl, c in certs.items()} for n, certs in CERTS.items()},
    static_failures=static_all,
    transient=TRANSIENT,
)
