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
# # Design trade-offs
#
# What the design API (`drmpc_verify.design.search`) finds for each scenario, next to the paper's own
# choices: the certified transient peak of the DOB (19) error system against the observer's
# speed, the largest disturbance bound `eta` for which a certified design exists, and the
# designs it proposes (gains, `varrho`, `eps`), each re-certified by the certificate.  When
# no design certifies, the design API's computed explanation is shown.

# %% tags=["parameters"]
SCENARIO_FILES = {}
SOURCE = "presets"
QUICK = False
DURATION = None
CACHE_DIR = None

# %% tags=["remove-input"]
import matplotlib.pyplot as plt
import numpy as np
from IPython.display import display

from drmpc_verify.report.build import emit_summary, fmt, md, md_table
from drmpc_verify.report.notebook_support import start_notebook
from drmpc_verify.scenario import Reading

SCENARIOS, LAYER_OK, MISSING = start_notebook("design", SCENARIO_FILES)

# Full mode designs under all four readings and maps the admissible eta under the printed
# reading and the one under which the paper's proofs go through; quick mode only under the
# latter (the printed reading admits no design for the paper's presets: see the certificate).
PROOF_READING = Reading(tightening="symmetric", lambda_r="tightened")
if QUICK:
    READINGS = [PROOF_READING]
    ETA_READINGS = [PROOF_READING]
else:
    READINGS = [
        Reading(tightening=t, lambda_r=lr)
        for t in ("shift", "symmetric")
        for lr in ("literal", "tightened")
    ]
    ETA_READINGS = [READINGS[0], PROOF_READING]


def rl(rd):
    return f"{rd.tightening}/{rd.lambda_r}"


# %% [markdown]
# ## Transient peak against observer speed (DOB (19))
#
# Theorem 1 (2) asks $\eta \leq \varrho \,/\, \sup_t \Vert e^{(W-LC)t} \Vert$: a faster observer reaches the
# disturbance sooner but, with placed poles, overshoots more.  Each point is a certified
# enclosure of the peak for poles of a given pattern, scaled by a common factor; the star is
# the paper's poles `[-1, -2, -1.5, -3]`.  Right: every gain the design search considered,
# peak against decay rate.

# %% tags=["remove-input"]
PEAKS = {}
if LAYER_OK:
    from drmpc_verify.design.search import design, eta_map, peak_map, plot_eta_map, plot_peak_map

    for name, sc in SCENARIOS.items():
        if sc.observer.type.applies("theorem1.1"):
            display(
                md(
                    f"`{name}` uses DOB (14): its error system (15) is scalar, "
                    f"`e' = d_v' - L1 e`, with transient peak 1 for every `L1`; the trade-off "
                    f"is the static error `sup|d_v'|/L1` against the gain (see the eta map)."
                )
            )
            continue
        scales = np.geomspace(0.125, 8.0, 5 if QUICK else 25)
        PEAKS[name] = peak_map(sc, scales=scales)

# %% tags=["remove-input"]
DESIGNS = {}
if LAYER_OK:
    for name, sc in SCENARIOS.items():
        DESIGNS[name] = {rl(rd): design(sc, reading=rd) for rd in READINGS}
    for name, pm in PEAKS.items():
        fig, axes = plt.subplots(1, 2, figsize=(13, 4.5))
        plot_peak_map(pm, ax=axes[0])
        for rname, res in DESIGNS[name].items():
            cands = res.observer_candidates
            if not cands:
                continue
            axes[1].loglog(
                [c.decay_rate for c in cands],
                [c.peak_upper for c in cands],
                ".",
                alpha=0.6,
                label=f"candidates ({rname})",
            )
            chosen = [
                c
                for c in cands
                if res.design.get("L") is not None
                and np.allclose(c.L, res.design["L"], rtol=1e-9, atol=1e-12)
            ]
            if chosen:
                axes[1].plot(
                    [chosen[0].decay_rate],
                    [chosen[0].peak_upper],
                    "r*",
                    ms=12,
                    label=f"chosen by the design ({chosen[0].label})",
                )
            break  # the candidates do not depend on the reading
        from drmpc_verify.certify.certificate import certify

        tp = certify(SCENARIOS[name]).analysis.quantities["transient_peak"]
        dec = -max(
            z[0] for z in certify(SCENARIOS[name]).analysis.quantities["observer_eigenvalues"].value
        )
        axes[1].plot([dec], [tp.upper], "k*", ms=12, label="the paper's poles")
        axes[1].set_xlabel("decay rate −max Re eig(W − LC) (1/s)")
        axes[1].set_ylabel(r"certified $\sup_t \Vert e^{(W-LC)t} \Vert$ (-)")
        axes[1].set_title(f"{name}: gains considered by the design search")
        axes[1].legend()
        axes[1].grid(True, which="both", alpha=0.3)
        # log axes over a few decades: label the decades only (the minor labels overlapped);
        # a log axis within one decade: plain numbers
        from matplotlib.ticker import FormatStrFormatter, LogLocator, NullFormatter, ScalarFormatter

        for axis in (axes[0].xaxis, axes[1].xaxis, axes[0].yaxis, axes[1].yaxis):
            lo, hi = axis.get_view_interval()
            if axis.get_scale() != "log" or not lo > 0:
                continue
            if hi / lo < 10:
                axis.set_major_formatter(ScalarFormatter())
                axis.set_minor_formatter(ScalarFormatter())
            elif hi / lo < 1000:
                axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
                axis.set_major_formatter(FormatStrFormatter("%g"))
                axis.set_minor_formatter(NullFormatter())
            else:
                axis.set_minor_formatter(NullFormatter())
        fig.tight_layout()
        plt.show()
        best = {
            p: (float(np.nanmin(d["upper"])), float(pm.scales[int(np.nanargmin(d["upper"]))]))
            for p, d in pm.patterns.items()
        }
        display(
            md(
                f"`{name}`: the paper's poles give a certified peak of {tp.upper:.6g} at decay "
                f"rate {dec:.3g} 1/s; over the scales tried, the smallest peak per pattern is "
                + "; ".join(f"{p}: {v:.4g} at scale {s:.3g}" for p, (v, s) in best.items())
                + ". The peak cannot be below 1 (its value at t = 0)."
            )
        )

# %% [markdown]
# ## The admissible disturbance bound
#
# The largest $\eta$ for which *some* certified design exists (gains, $\varrho$, $\varepsilon$ free),
# against the observer's speed, under the reading under which the proofs go through
# (symmetric / tightened) and, in the full report, the printed one (shift / literal); the
# dashed line is the paper's declared $\eta$, the dotted one the true $\sup|d_v|$ of (33).

# %% tags=["remove-input"]
ETA = {}
if LAYER_OK:
    for name, sc in SCENARIOS.items():
        fig, axes = plt.subplots(
            1, len(ETA_READINGS), figsize=(6.5 * len(ETA_READINGS), 4.3), squeeze=False
        )
        ETA[name] = {}
        for ax, rd in zip(axes[0], ETA_READINGS, strict=True):
            kw = {"peaks": PEAKS[name]} if name in PEAKS else {}
            if sc.observer.type.applies("theorem1.1"):
                kw["L1s"] = float(sc.observer.L1) * np.geomspace(1 / 32, 8, 5 if QUICK else 21)
            em = eta_map(sc, reading=rd, **kw)
            ETA[name][rl(rd)] = em
            plot_eta_map(em, ax=ax)
            if sc.observer.type.applies("theorem1.1"):
                ax.axvline(
                    sc.observer.L1, color="k", lw=0.8, label=f"paper's L1 = {sc.observer.L1:g}"
                )
                ax.legend(fontsize=7)
        fig.tight_layout()
        plt.show()
        lines = []
        for rname, em in ETA[name].items():
            for s, vals in em.series.items():
                ok = np.isfinite(vals)
                if ok.any():
                    j = int(np.nanargmax(vals))
                    lines.append(
                        f"{rname}, {s}: the largest admissible eta is {vals[j]:.4g} m/s "
                        f"at {em.speeds[j]:.3g} ({'L1' if 'DOB (14)' in s else 'scale'})"
                    )
                else:
                    lines.append(f"{rname}, {s}: no eta admits a certified design")
        display(md(f"`{name}`:\n\n" + "\n".join(f"- {x}" for x in lines)))

# %% [markdown]
# ## Proposed designs next to the paper's
#
# `design(scenario, reading=...)` maximises the smallest normalized margin of the certificate
# (weights `P`, `Q` kept); every proposal is re-certified.  The paper's column is the
# scenario as given (its `varrho` is the certificate's witness, the paper prints none).

# %% tags=["remove-input"]
SUMMARY = {}
if LAYER_OK:
    from drmpc_verify.certify.certificate import certify

    for name, sc in SCENARIOS.items():
        own = certify(sc).analysis
        gk = sc.observer.type.gain_key  # "L1" (DOB (14)) or "L" (DOB (19))
        keys = ["k1", "k2", gk, "varrho", "eps"]
        paper = {
            "k1": sc.terminal.k1,
            "k2": sc.terminal.k2,
            gk: own.quantities["observer_gain"].value,
            "varrho": own.varrho,
            "eps": own.eps,
        }
        rows = [
            [k, fmt(paper[k], 5)] + [fmt(res.design.get(k), 5) for res in DESIGNS[name].values()]
            for k in keys
        ]
        rows.append(
            ["certificate verdict", own.verdict]
            + [res.certificate_verdict for res in DESIGNS[name].values()]
        )
        rows.append(
            ["smallest normalized margin", fmt(own.min_normalized_margin, 4)]
            + [fmt(res.min_normalized_margin, 4) for res in DESIGNS[name].values()]
        )
        rows.append(
            ["binding", ", ".join(own.binding_conditions()[:3])]
            + [", ".join(res.binding_conditions[:3]) for res in DESIGNS[name].values()]
        )
        rows.append(
            ["eta_max (m/s)", "—"] + [fmt(res.eta_max, 5) for res in DESIGNS[name].values()]
        )
        display(
            md(
                f"### `{name}`\n\n"
                + md_table(
                    ["", f"paper ({rl(sc.reading)})"] + [f"proposed, {r}" for r in DESIGNS[name]],
                    rows,
                )
            )
        )
        for rname, res in DESIGNS[name].items():
            if res.infeasibility is not None:
                display(
                    md(
                        f"**{rname}, why no design certifies** (computed by the design API): "
                        + res.infeasibility.summary
                    )
                )
        reps = [
            (rname, res.infeasibility.repair)
            for rname, res in DESIGNS[name].items()
            if res.infeasibility is not None and res.infeasibility.repair is not None
        ]
        if reps:
            display(
                md(
                    "Verified repairs (the smallest change of a design-independent input "
                    "after which a design certifies, re-certified):\n\n"
                    + md_table(
                        [
                            "reading",
                            "change",
                            "k1",
                            "k2",
                            "varrho",
                            "eps",
                            "verdict",
                            "smallest normalized margin",
                        ],
                        [
                            [
                                r,
                                ", ".join(f"{k} = {v:.6g}" for k, v in rp["changes"].items()),
                                fmt(rp["design"]["k1"], 5),
                                fmt(rp["design"]["k2"], 5),
                                fmt(rp["design"]["varrho"], 5),
                                fmt(rp["design"]["eps"], 5),
                                rp["certificate_verdict"],
                                fmt(rp["min_normalized_margin"], 4),
                            ]
                            for r, rp in reps
                        ],
                    )
                )
            )
        SUMMARY[name] = {r: res.certificate_verdict for r, res in DESIGNS[name].items()}

# %% tags=["remove-input"]
if LAYER_OK:
    parts = []
    for name, d in DESIGNS.items():
        n_ok = sum(res.success for res in d.values())
        etas = [res.eta_max for res in d.values() if res.eta_max is not None]
        parts.append(
            (
                f"{name}: "
                + (
                    ("no certified design" if n_ok == 0 else "a certified design")
                    + f" under the reading {next(iter(d))}"
                    if len(d) == 1
                    else (
                        f"no certified design under any of the {len(d)} readings"
                        if n_ok == 0
                        else f"a certified design under {n_ok} of {len(d)} readings"
                    )
                )
            )
            + (f", eta_max up to {max(etas):.4g} m/s" if etas else "")
        )
    emit_summary("; ".join(parts), verdicts=SUMMARY)
